//! Finite elements on tetrahedra: quadrature, P1/P2 bases, isoparametric geometry,
//! dofmaps with periodic identification, and the assembled operators.

pub mod assembly;
pub mod dofmap;
pub mod element;
pub mod functionals;
pub mod projection;
pub mod quadrature;
pub mod stokes;
pub mod stokes_preconditioner;
pub mod stokes_solver;
pub mod subdomain;
pub mod transport;
