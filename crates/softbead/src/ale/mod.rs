//! Arbitrary Lagrangian–Eulerian machinery: mesh motion, remeshing, field transfer.

pub mod motion;
pub mod remesh;
pub mod surface_remesh;
pub mod transfer;
pub mod untangle;
