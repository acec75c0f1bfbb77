//! # softbead
//!
//! Arbitrary-Lagrangian–Eulerian finite elements for an initially spherical
//! neo-Hookean particle in a Newtonian or Giesekus liquid sheared between two walls.
//!
//! Layers, from the ground up (an import may only run down this list):
//! - [`la`], [`mesh`]: sparse linear algebra; tetrahedral meshes, periodicity, meshers;
//! - [`fem`]: quadrature, P1/P2 elements, dofmaps, assembly, element kernels;
//! - [`physics`], [`analysis`]: constitutive models; particle shape metrics;
//! - [`io`]: VTU/PVD and CSV writers over `std::io::Write`.

pub mod ale;
pub mod analysis;
pub mod bench;
pub mod fem;
pub mod io;
pub mod la;
pub mod mesh;
pub mod physics;
pub mod sim;
pub mod verification;
