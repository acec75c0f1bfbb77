//! Sparse linear algebra: compressed-row matrices, their sparsity patterns, and the
//! solvers (direct factorisations and preconditioned Krylov methods) behind one
//! [`LinearOperator`] trait.

pub mod amg;
pub mod csr;
pub mod direct;
pub mod krylov;
pub mod ordering;

pub use csr::{CsrMatrix, SparsityPattern};

#[cfg(test)]
mod bench;
mod kernels;
pub mod ops;
mod spgemm;
#[cfg(test)]
mod test_problems;
mod vec_ops;

pub use amg::{Amg, AmgParams, NearNullSpace};
pub use krylov::{KrylovWorkspace, SolveError, SolveStats, SolverControl};

/// Anything that maps a vector to a vector: matrices, preconditioners, solvers.
pub trait LinearOperator: Sync {
    /// Number of rows (length of the output).
    fn nrows(&self) -> usize;
    /// Number of columns (length of the input).
    fn ncols(&self) -> usize;
    /// `y = A x` (`y` is overwritten).
    fn apply_into(&self, x: &[f64], y: &mut [f64]);
}

/// Euclidean inner product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm.
pub fn norm2(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y += alpha x`.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    debug_assert_eq!(x.len(), y.len());
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}
