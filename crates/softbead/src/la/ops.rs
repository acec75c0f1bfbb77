//! Small operators to build preconditioners from: the identity, point Jacobi, a
//! Chebyshev–Jacobi polynomial approximate inverse, and a block-diagonal
//! combination (e.g. the Stokes preconditioner `diag(Â⁻¹, M̂_p⁻¹)`).

use super::kernels::{self, Chebyshev as ChebyshevCoeffs, ChebyshevScratch};
use super::{CsrMatrix, LinearOperator};
use rayon::prelude::*;
use std::sync::Mutex;

/// The identity of size `n`.
#[derive(Clone, Copy, Debug)]
pub struct Identity {
    n: usize,
}

impl Identity {
    /// The identity of size `n`.
    pub fn new(n: usize) -> Self {
        Identity { n }
    }
}

impl LinearOperator for Identity {
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }
}

/// Point Jacobi: `y = D⁻¹ x` with `D = diag(A)`; rows with a zero diagonal pass
/// through unchanged.
#[derive(Clone, Debug)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
}

impl Jacobi {
    /// Jacobi for the diagonal of `a`.
    pub fn new(a: &CsrMatrix) -> Self {
        Jacobi {
            inv_diag: kernels::inverse_diagonal_or(a, 1.0),
        }
    }

    /// Jacobi from a given diagonal (e.g. a lumped mass matrix).
    pub fn from_diagonal(diag: &[f64]) -> Self {
        Jacobi {
            inv_diag: diag
                .iter()
                .map(|&d| if d != 0.0 { 1.0 / d } else { 1.0 })
                .collect(),
        }
    }
}

impl LinearOperator for Jacobi {
    fn nrows(&self) -> usize {
        self.inv_diag.len()
    }
    fn ncols(&self) -> usize {
        self.inv_diag.len()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        let d = &self.inv_diag;
        y.par_iter_mut()
            .with_min_len(4096)
            .zip(x)
            .zip(d)
            .for_each(|((y, x), d)| *y = d * x);
    }
}

/// A fixed Chebyshev polynomial in `D⁻¹A`, started from zero: a linear, SPD
/// approximation of `A⁻¹` when `[lambda_min, lambda_max]` encloses the spectrum of
/// `D⁻¹A` (Wathen & Rees 2009 use it for the pressure mass matrix, where the bounds
/// are known: `[1/2, 5/2]` for P1 tetrahedra).
pub struct ChebyshevJacobi {
    a: CsrMatrix,
    inv_diag: Vec<f64>,
    coeffs: ChebyshevCoeffs,
    scratch: Mutex<Vec<ChebyshevScratch>>,
}

impl ChebyshevJacobi {
    /// `degree` applications of `a` per use; `0 < lambda_min < lambda_max` bound
    /// the eigenvalues of `D⁻¹A`.
    pub fn new(a: &CsrMatrix, degree: usize, lambda_min: f64, lambda_max: f64) -> Self {
        assert!(degree >= 1, "Chebyshev degree must be at least 1");
        assert!(
            0.0 < lambda_min && lambda_min < lambda_max,
            "need 0 < lambda_min < lambda_max"
        );
        ChebyshevJacobi {
            a: a.clone(),
            inv_diag: kernels::inverse_diagonal(a),
            coeffs: ChebyshevCoeffs::new(degree, lambda_min, lambda_max),
            scratch: Mutex::new(Vec::new()),
        }
    }

    /// As [`ChebyshevJacobi::new`] with the upper bound estimated by Lanczos (times
    /// 1.1) and the lower bound `lambda_max / ratio`.
    pub fn with_estimated_bounds(a: &CsrMatrix, degree: usize, ratio: f64) -> Self {
        let inv_diag = kernels::inverse_diagonal(a);
        let lmax = 1.1 * kernels::estimate_lambda_max(a, &inv_diag, 12);
        Self::new(a, degree, lmax / ratio, lmax)
    }
}

impl LinearOperator for ChebyshevJacobi {
    fn nrows(&self) -> usize {
        self.a.nrows()
    }
    fn ncols(&self) -> usize {
        self.a.ncols()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        let n = self.a.nrows();
        let mut s = self
            .scratch
            .lock()
            .unwrap()
            .pop()
            .unwrap_or_else(|| ChebyshevScratch::new(n));
        kernels::chebyshev_from_zero::<1, CsrMatrix>(
            &self.a,
            &self.inv_diag,
            &self.coeffs,
            x,
            y,
            &mut s,
            false,
        );
        self.scratch.lock().unwrap().push(s);
    }
}

/// A preconditioner plus an exact correction on a small subspace:
/// `y = B x + Z (Zᵀ A Z)⁻¹ Zᵀ x` for an SPD preconditioner `B` and a few vectors
/// `Z` (a two-level additive method with a hand-picked coarse space). Use it for
/// the handful of modes `B` gets badly wrong, e.g. the rigid rotations of a stiff,
/// highly viscous inclusion when `B` is a component-wise Laplacian preconditioner
/// of `∫ 2μ ε(u):ε(v)` (rotations have `ε = 0` but `∇u ≠ 0`). The vectors are
/// stored on the union of their supports, so local modes cost little.
pub struct SubspaceCorrection<'a> {
    base: &'a dyn LinearOperator,
    /// Indices where some vector is nonzero.
    support: Vec<u32>,
    /// The vectors on `support`, row-major (`support.len() × k`).
    z: Vec<f64>,
    k: usize,
    /// `(Zᵀ A Z)⁻¹`, row-major `k × k`.
    coarse_inv: Vec<f64>,
}

/// Most vectors a [`SubspaceCorrection`] takes.
pub const MAX_SUBSPACE: usize = 32;

impl<'a> SubspaceCorrection<'a> {
    /// Wraps `base`; `a` is the operator being preconditioned and `vectors` span
    /// the correction space (linearly independent, at most [`MAX_SUBSPACE`]).
    pub fn new(base: &'a dyn LinearOperator, a: &dyn LinearOperator, vectors: &[Vec<f64>]) -> Self {
        let n = base.nrows();
        let k = vectors.len();
        assert!(
            k <= MAX_SUBSPACE,
            "at most {MAX_SUBSPACE} correction vectors"
        );
        assert!(
            vectors.iter().all(|v| v.len() == n),
            "correction vectors must have the operator size"
        );
        let support: Vec<u32> = (0..n)
            .filter(|&i| vectors.iter().any(|v| v[i] != 0.0))
            .map(|i| i as u32)
            .collect();
        let mut z = vec![0.0; support.len() * k];
        for (s, &i) in support.iter().enumerate() {
            for (c, v) in vectors.iter().enumerate() {
                z[s * k + c] = v[i as usize];
            }
        }
        // Zᵀ A Z, then its inverse by Gauss–Jordan (k is tiny; SPD, no pivoting needed).
        let mut az = vec![0.0; n];
        let mut m = vec![0.0; k * k];
        for (c, v) in vectors.iter().enumerate() {
            a.apply_into(v, &mut az);
            for (r, w) in vectors.iter().enumerate() {
                m[r * k + c] = super::vec_ops::dot(w, &az);
            }
        }
        let coarse_inv = invert_spd(&m, k);
        SubspaceCorrection {
            base,
            support,
            z,
            k,
            coarse_inv,
        }
    }
}

/// Inverse of a small SPD matrix (row-major) by Gauss–Jordan elimination.
fn invert_spd(m: &[f64], k: usize) -> Vec<f64> {
    let mut a = m.to_vec();
    let mut inv = vec![0.0; k * k];
    for i in 0..k {
        inv[i * k + i] = 1.0;
    }
    for p in 0..k {
        let d = a[p * k + p];
        assert!(
            d > 0.0,
            "Zᵀ A Z is not positive definite (dependent vectors?)"
        );
        for j in 0..k {
            a[p * k + j] /= d;
            inv[p * k + j] /= d;
        }
        for r in 0..k {
            if r != p {
                let f = a[r * k + p];
                for j in 0..k {
                    a[r * k + j] -= f * a[p * k + j];
                    inv[r * k + j] -= f * inv[p * k + j];
                }
            }
        }
    }
    inv
}

impl LinearOperator for SubspaceCorrection<'_> {
    fn nrows(&self) -> usize {
        self.base.nrows()
    }
    fn ncols(&self) -> usize {
        self.base.ncols()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        self.base.apply_into(x, y);
        let k = self.k;
        if k == 0 {
            return;
        }
        // c = (ZᵀAZ)⁻¹ Zᵀ x, in a fixed order (reproducible).
        let mut zx = [0.0f64; MAX_SUBSPACE];
        for (zs, &i) in self.z.chunks_exact(k).zip(&self.support) {
            let xi = x[i as usize];
            for (acc, z) in zx.iter_mut().zip(zs) {
                *acc += z * xi;
            }
        }
        let mut coef = [0.0f64; MAX_SUBSPACE];
        for (cr, row) in coef.iter_mut().zip(self.coarse_inv.chunks_exact(k)) {
            *cr = row.iter().zip(&zx[..k]).map(|(a, b)| a * b).sum();
        }
        for (s, &i) in self.support.iter().enumerate() {
            let zs = &self.z[s * k..(s + 1) * k];
            y[i as usize] += zs.iter().zip(&coef[..k]).map(|(a, b)| a * b).sum::<f64>();
        }
    }
}

/// `diag(B₀, B₁, …)` acting on the concatenation of the blocks' vectors.
pub struct BlockDiagonal<'a> {
    blocks: Vec<&'a dyn LinearOperator>,
    offsets: Vec<usize>,
}

impl<'a> BlockDiagonal<'a> {
    /// The block-diagonal operator of square `blocks`, in order.
    pub fn new(blocks: Vec<&'a dyn LinearOperator>) -> Self {
        let mut offsets = vec![0];
        for b in &blocks {
            assert_eq!(b.nrows(), b.ncols(), "diagonal blocks must be square");
            offsets.push(offsets.last().unwrap() + b.nrows());
        }
        BlockDiagonal { blocks, offsets }
    }

    /// Start of each block in the global vector (length `num_blocks + 1`).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }
}

impl LinearOperator for BlockDiagonal<'_> {
    fn nrows(&self) -> usize {
        *self.offsets.last().unwrap()
    }
    fn ncols(&self) -> usize {
        self.nrows()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        for (k, b) in self.blocks.iter().enumerate() {
            let r = self.offsets[k]..self.offsets[k + 1];
            b.apply_into(&x[r.clone()], &mut y[r]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chebyshev_jacobi_approximates_inverse_of_mass_matrix() {
        // 1D P1 mass matrix h/6 tridiag(1, 4, 1): D⁻¹M has spectrum in (1/2, 3/2).
        let n = 100;
        let mut t = Vec::new();
        for i in 0..n as u32 {
            t.push((i, i, 4.0));
            if i + 1 < n as u32 {
                t.push((i, i + 1, 1.0));
                t.push((i + 1, i, 1.0));
            }
        }
        let m = CsrMatrix::from_triplets(n, n, &t);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        let mut errs = Vec::new();
        for degree in [1, 3, 6] {
            let c = ChebyshevJacobi::new(&m, degree, 0.5, 1.5);
            let mut x = vec![0.0; n];
            c.apply_into(&b, &mut x);
            let r: Vec<f64> = m.mul_vec(&x).iter().zip(&b).map(|(a, b)| a - b).collect();
            errs.push(crate::la::norm2(&r) / crate::la::norm2(&b));
        }
        // Error bound 2 / (T_k(σ) + …) with σ = 2: ≈ 0.54, 0.037, 7e-4.
        assert!(
            errs[0] < 0.6 && errs[1] < 0.05 && errs[2] < 1.5e-3,
            "{errs:?}"
        );
        let est = ChebyshevJacobi::with_estimated_bounds(&m, 3, 3.0);
        assert!(
            (est.coeffs.lambda_max - 1.65).abs() < 0.02,
            "{}",
            est.coeffs.lambda_max
        );
    }

    #[test]
    fn subspace_correction_is_exact_on_its_span() {
        let n = 50;
        let mut t = Vec::new();
        for i in 0..n as u32 {
            t.push((i, i, 2.0 + 0.1 * i as f64));
            if i + 1 < n as u32 {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let a = CsrMatrix::from_triplets(n, n, &t);
        let j = Jacobi::new(&a);
        // Two local vectors: a hat on 10..20 and a ramp on 30..40.
        let z1: Vec<f64> = (0..n)
            .map(|i| {
                if (10..20).contains(&i) {
                    (i - 9) as f64
                } else {
                    0.0
                }
            })
            .collect();
        let z2: Vec<f64> = (0..n)
            .map(|i| if (30..40).contains(&i) { 1.0 } else { 0.0 })
            .collect();
        let c = SubspaceCorrection::new(&j, &a, &[z1.clone(), z2.clone()]);
        // M (A z) = B A z + z for z in span Z.
        let z: Vec<f64> = z1.iter().zip(&z2).map(|(p, q)| 2.0 * p - q).collect();
        let az = a.mul_vec(&z);
        let mut y = vec![0.0; n];
        c.apply_into(&az, &mut y);
        let mut bz = vec![0.0; n];
        j.apply_into(&az, &mut bz);
        for i in 0..n {
            assert!((y[i] - bz[i] - z[i]).abs() < 1e-12, "{i}");
        }
    }

    #[test]
    fn block_diagonal_applies_each_block() {
        let a = Jacobi::from_diagonal(&[2.0, 4.0]);
        let i = Identity::new(1);
        let p = BlockDiagonal::new(vec![&a, &i]);
        let mut y = vec![0.0; 3];
        p.apply_into(&[1.0, 1.0, 5.0], &mut y);
        assert_eq!(y, vec![0.5, 0.25, 5.0]);
        assert_eq!(p.offsets(), &[0, 2, 3]);
    }
}
