//! # softbead
//!
//! Arbitrary-Lagrangian–Eulerian finite elements for an initially spherical
//! neo-Hookean particle in a Newtonian or Giesekus liquid sheared between two walls.
//! The mathematics it implements, with references: docs/THEORY.md.
//!
//! Layers, from the ground up (an import may only run down this list):
//! - [`la`], [`mesh`], [`tensor`]: sparse linear algebra; tetrahedral meshes,
//!   periodicity, meshers; small 3×3 and symmetric tensors;
//! - [`fem`]: quadrature, P1/P2 elements, dofmaps, assembly, element kernels;
//! - [`physics`], [`ale`], [`analysis`]: constitutive models; mesh motion,
//!   remeshing and field transfer; particle shape metrics;
//! - [`sim`]: the serialisable state and one time step, with its safety checks and
//!   recovery (`sim::safety`) and a fault-injection hook for tests (`sim::faults`);
//! - [`io`]: VTU/PVD and CSV writers over `std::io::Write`;
//! - [`run`]: a whole run: the time loop's driver with an observer, the
//!   versioned checkpoint over `Read`/`Write`, the row recorded per step;
//! - [`verification`], [`bench`]: the checks of `softbead verify` and the timed
//!   reference problems of `softbead bench`.

// Element kernels index small fixed-size arrays in the tensor notation of their
// weak forms (`a[3i + a][3j + b]`); iterator rewrites would hide that.
#![allow(clippy::needless_range_loop)]

pub mod ale;
pub mod analysis;
pub mod bench;
pub mod fem;
pub mod io;
pub mod la;
pub mod mesh;
pub mod physics;
pub mod run;
pub mod sim;
pub mod tensor;
pub mod verification;
