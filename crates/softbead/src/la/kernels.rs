//! Threaded sparse kernels shared by the smoothers and the multigrid cycle.
//!
//! Vectors may hold `K` interleaved components (`x[K i + c]` is component `c` at
//! row `i`) that see the same scalar matrix: one sweep over the matrix then serves
//! all components, which is how the three velocity components share one scalar
//! multigrid hierarchy.
//!
//! Chebyshev smoothing follows Saad, *Iterative Methods for Sparse Linear
//! Systems* (2nd ed.), Alg. 12.1, applied to `D⁻¹A`: with `θ = (β+α)/2`,
//! `δ = (β−α)/2`, `σ = θ/δ`, `ρ₀ = 1/σ`,
//! ```text
//! d₀ = D⁻¹r₀ / θ,   r_{k} = r_{k−1} − A d_{k−1},
//! ρ_k = 1 / (2σ − ρ_{k−1}),   d_k = ρ_k ρ_{k−1} d_{k−1} + (2ρ_k/δ) D⁻¹ r_k,
//! x_{k+1} = x_k + d_k.
//! ```
//! The update of `x` is applied one pass late so that each step is a single fused
//! sweep over the matrix (it reads `d` everywhere and writes `r`, `d'`, `x` only
//! in its own rows).

use super::vec_ops as vo;
use super::{CsrMatrix, SparsityPattern};
use rayon::prelude::*;
use std::sync::Arc;

/// Row access to a sparse matrix whose values are `f64` or `f32` (the multigrid
/// hierarchy may be stored in single precision: sweeps are memory-bound and the
/// values are most of the traffic; vectors and arithmetic stay `f64`).
pub(crate) trait SparseRows: Sync {
    /// Stored value type.
    type Value: Copy + Into<f64> + Sync;
    fn nrows(&self) -> usize;
    fn ncols(&self) -> usize;
    fn nnz(&self) -> usize;
    fn row(&self, i: usize) -> (&[u32], &[Self::Value]);
}

impl SparseRows for CsrMatrix {
    type Value = f64;
    fn nrows(&self) -> usize {
        CsrMatrix::nrows(self)
    }
    fn ncols(&self) -> usize {
        CsrMatrix::ncols(self)
    }
    fn nnz(&self) -> usize {
        CsrMatrix::nnz(self)
    }
    #[inline(always)]
    fn row(&self, i: usize) -> (&[u32], &[f64]) {
        CsrMatrix::row(self, i)
    }
}

/// A CSR matrix with single-precision values (shares the pattern).
pub(crate) struct CsrF32 {
    pattern: Arc<SparsityPattern>,
    values: Vec<f32>,
}

impl CsrF32 {
    /// `a` with its values rounded to `f32`.
    pub(crate) fn from_f64(a: &CsrMatrix) -> Self {
        CsrF32 {
            pattern: a.pattern().clone(),
            values: a.values().par_iter().map(|&v| v as f32).collect(),
        }
    }
}

impl SparseRows for CsrF32 {
    type Value = f32;
    fn nrows(&self) -> usize {
        self.pattern.nrows()
    }
    fn ncols(&self) -> usize {
        self.pattern.ncols()
    }
    fn nnz(&self) -> usize {
        self.values.len()
    }
    #[inline(always)]
    fn row(&self, i: usize) -> (&[u32], &[f32]) {
        let rp = self.pattern.row_ptr();
        let (a, b) = (rp[i], rp[i + 1]);
        (&self.pattern.col_idx()[a..b], &self.values[a..b])
    }
}

/// Rows per parallel task.
const ROWS_PER_TASK: usize = 512;
/// Below this many stored entries a sweep runs on the calling thread.
const SERIAL_NNZ: usize = 40_000;

/// Rows per task for a matrix (all rows in one task when small).
#[inline]
fn rows_per_task<M: SparseRows>(a: &M) -> usize {
    if a.nnz() < SERIAL_NNZ {
        a.nrows().max(1)
    } else {
        ROWS_PER_TASK
    }
}

/// `1 / a_ii`, or `zero_value` where the diagonal is zero or missing.
pub(crate) fn inverse_diagonal_or(a: &CsrMatrix, zero_value: f64) -> Vec<f64> {
    let p = a.pattern();
    let v = a.values();
    (0..a.nrows())
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| match p.position(i, i as u32) {
            Some(k) if v[k] != 0.0 => 1.0 / v[k],
            _ => zero_value,
        })
        .collect()
}

/// `1 / a_ii`, with zero where the diagonal is zero (such rows are left alone).
pub(crate) fn inverse_diagonal(a: &CsrMatrix) -> Vec<f64> {
    inverse_diagonal_or(a, 0.0)
}

/// `Σ_j a_ij x_j` for the `K` components of row `i`.
#[inline(always)]
fn row_dot<const K: usize, V: Copy + Into<f64>>(cols: &[u32], vals: &[V], x: &[f64]) -> [f64; K] {
    let mut s = [0.0; K];
    for (&j, &a) in cols.iter().zip(vals) {
        let a: f64 = a.into();
        let xj = &x[K * j as usize..K * j as usize + K];
        for c in 0..K {
            s[c] += a * xj[c];
        }
    }
    s
}

/// `y = A x` (`K` interleaved components).
pub(crate) fn spmv<const K: usize, M: SparseRows>(a: &M, x: &[f64], y: &mut [f64]) {
    assert_eq!(x.len(), K * a.ncols());
    assert_eq!(y.len(), K * a.nrows());
    let rpt = rows_per_task(a);
    y.par_chunks_mut(K * rpt).enumerate().for_each(|(t, y)| {
        let i0 = t * rpt;
        for (li, yi) in y.chunks_exact_mut(K).enumerate() {
            let (c, v) = a.row(i0 + li);
            yi.copy_from_slice(&row_dot::<K, _>(c, v, x));
        }
    });
}

/// `y += A x` (`K` interleaved components).
pub(crate) fn spmv_add<const K: usize, M: SparseRows>(a: &M, x: &[f64], y: &mut [f64]) {
    assert_eq!(x.len(), K * a.ncols());
    assert_eq!(y.len(), K * a.nrows());
    let rpt = rows_per_task(a);
    y.par_chunks_mut(K * rpt).enumerate().for_each(|(t, y)| {
        let i0 = t * rpt;
        for (li, yi) in y.chunks_exact_mut(K).enumerate() {
            let (c, v) = a.row(i0 + li);
            let s = row_dot::<K, _>(c, v, x);
            for k in 0..K {
                yi[k] += s[k];
            }
        }
    });
}

/// Coefficients of a Chebyshev smoother of fixed degree on `[lambda_min, lambda_max]`.
#[derive(Clone, Debug)]
pub(crate) struct Chebyshev {
    /// Upper end of the damped interval (at least `λ_max(D⁻¹A)`).
    pub lambda_max: f64,
    inv_theta: f64,
    /// `(ρ_k ρ_{k−1}, 2ρ_k/δ)` for steps `k = 1 … degree−1`.
    steps: Vec<(f64, f64)>,
}

impl Chebyshev {
    pub(crate) fn new(degree: usize, lambda_min: f64, lambda_max: f64) -> Self {
        assert!(degree >= 1);
        assert!(lambda_min > 0.0 && lambda_max > lambda_min);
        let theta = 0.5 * (lambda_max + lambda_min);
        let delta = 0.5 * (lambda_max - lambda_min);
        let sigma = theta / delta;
        let mut rho_prev = 1.0 / sigma;
        let mut steps = Vec::with_capacity(degree - 1);
        for _ in 1..degree {
            let rho = 1.0 / (2.0 * sigma - rho_prev);
            steps.push((rho * rho_prev, 2.0 * rho / delta));
            rho_prev = rho;
        }
        Chebyshev {
            lambda_max,
            inv_theta: 1.0 / theta,
            steps,
        }
    }
}

/// Work vectors of one Chebyshev application (`K n` each).
pub(crate) struct ChebyshevScratch {
    pub r: Vec<f64>,
    pub d: Vec<f64>,
    pub d_next: Vec<f64>,
}

impl ChebyshevScratch {
    pub(crate) fn new(len: usize) -> Self {
        ChebyshevScratch {
            r: vec![0.0; len],
            d: vec![0.0; len],
            d_next: vec![0.0; len],
        }
    }
}

/// One fused Chebyshev step: `r −= A d`, `d' = c₁ d + c₂ D⁻¹ r`, `x += d`.
#[allow(clippy::too_many_arguments)]
fn chebyshev_step<const K: usize, M: SparseRows>(
    a: &M,
    inv_diag: &[f64],
    (c1, c2): (f64, f64),
    d: &[f64],
    r: &mut [f64],
    d_next: &mut [f64],
    x: &mut [f64],
) {
    let rpt = rows_per_task(a);
    let w = K * rpt;
    r.par_chunks_mut(w)
        .zip(d_next.par_chunks_mut(w))
        .zip(x.par_chunks_mut(w))
        .enumerate()
        .for_each(|(t, ((r, dn), x))| {
            let i0 = t * rpt;
            for li in 0..r.len() / K {
                let i = i0 + li;
                let (c, v) = a.row(i);
                let s = row_dot::<K, _>(c, v, d);
                let di = inv_diag[i];
                for k in 0..K {
                    let g = K * li + k;
                    let rk = r[g] - s[k];
                    r[g] = rk;
                    dn[g] = c1 * d[K * i + k] + c2 * di * rk;
                    x[g] += d[K * i + k];
                }
            }
        });
}

/// Last pass: `x += d`, and `r −= A d` if the residual is wanted.
fn chebyshev_finish<const K: usize, M: SparseRows>(
    a: &M,
    d: &[f64],
    r: &mut [f64],
    x: &mut [f64],
    want_residual: bool,
) {
    if !want_residual {
        vo::axpby(1.0, d, 1.0, x);
        return;
    }
    let rpt = rows_per_task(a);
    let w = K * rpt;
    r.par_chunks_mut(w)
        .zip(x.par_chunks_mut(w))
        .enumerate()
        .for_each(|(t, (r, x))| {
            let i0 = t * rpt;
            for li in 0..r.len() / K {
                let i = i0 + li;
                let (c, v) = a.row(i);
                let s = row_dot::<K, _>(c, v, d);
                for k in 0..K {
                    let g = K * li + k;
                    r[g] -= s[k];
                    x[g] += d[K * i + k];
                }
            }
        });
}

fn chebyshev_steps<const K: usize, M: SparseRows>(
    a: &M,
    inv_diag: &[f64],
    coeffs: &Chebyshev,
    x: &mut [f64],
    s: (&mut [f64], &mut [f64], &mut [f64]),
    want_residual: bool,
) {
    let (r, mut d, mut d_next) = s;
    for &c in &coeffs.steps {
        chebyshev_step::<K, M>(a, inv_diag, c, d, r, d_next, x);
        std::mem::swap(&mut d, &mut d_next);
    }
    chebyshev_finish::<K, M>(a, d, r, x, want_residual);
}

/// Chebyshev smoothing of `A x = b` from `x = 0`. With `want_residual`, `s.r`
/// holds `b − A x` afterwards. Costs `degree` matrix sweeps (`degree − 1` without).
pub(crate) fn chebyshev_from_zero<const K: usize, M: SparseRows>(
    a: &M,
    inv_diag: &[f64],
    coeffs: &Chebyshev,
    b: &[f64],
    x: &mut [f64],
    s: &mut ChebyshevScratch,
    want_residual: bool,
) {
    chebyshev_from_zero_slices::<K, M>(
        a,
        inv_diag,
        coeffs,
        b,
        x,
        (&mut s.r, &mut s.d, &mut s.d_next),
        want_residual,
    )
}

/// [`chebyshev_from_zero`] on borrowed work slices `(r, d, d_next)`.
pub(crate) fn chebyshev_from_zero_slices<const K: usize, M: SparseRows>(
    a: &M,
    inv_diag: &[f64],
    coeffs: &Chebyshev,
    b: &[f64],
    x: &mut [f64],
    s: (&mut [f64], &mut [f64], &mut [f64]),
    want_residual: bool,
) {
    let n = a.nrows();
    assert!(b.len() == K * n && x.len() == K * n && s.0.len() == K * n);
    let it = coeffs.inv_theta;
    let cl = K * 4096;
    s.0.par_chunks_mut(cl)
        .zip(s.1.par_chunks_mut(cl))
        .zip(x.par_chunks_mut(cl))
        .zip(b.par_chunks(cl))
        .enumerate()
        .for_each(|(t, (((r, d), x), b))| {
            for g in 0..r.len() {
                let i = (t * cl + g) / K;
                r[g] = b[g];
                d[g] = it * inv_diag[i] * b[g];
                x[g] = 0.0;
            }
        });
    chebyshev_steps::<K, M>(a, inv_diag, coeffs, x, s, want_residual);
}

/// Chebyshev smoothing of `A x = b` from the given `x` (`degree` matrix sweeps).
pub(crate) fn chebyshev_smooth_slices<const K: usize, M: SparseRows>(
    a: &M,
    inv_diag: &[f64],
    coeffs: &Chebyshev,
    b: &[f64],
    x: &mut [f64],
    s: (&mut [f64], &mut [f64], &mut [f64]),
) {
    let n = a.nrows();
    assert!(b.len() == K * n && x.len() == K * n && s.0.len() == K * n);
    let it = coeffs.inv_theta;
    let rpt = rows_per_task(a);
    let w = K * rpt;
    {
        let xr: &[f64] = x;
        s.0.par_chunks_mut(w)
            .zip(s.1.par_chunks_mut(w))
            .enumerate()
            .for_each(|(t, (r, d))| {
                let i0 = t * rpt;
                for li in 0..r.len() / K {
                    let i = i0 + li;
                    let (c, v) = a.row(i);
                    let ax = row_dot::<K, _>(c, v, xr);
                    for k in 0..K {
                        let g = K * li + k;
                        let rk = b[K * i + k] - ax[k];
                        r[g] = rk;
                        d[g] = it * inv_diag[i] * rk;
                    }
                }
            });
    }
    chebyshev_steps::<K, M>(a, inv_diag, coeffs, x, s, false);
}

/// Largest eigenvalue of `D⁻¹A` (`inv_diag` = `D⁻¹`, SPD `A`) estimated by `steps`
/// Lanczos steps on `D^{-1/2} A D^{-1/2}` from a reproducible random start. The
/// Ritz value is a lower bound that is typically within a few percent.
pub(crate) fn estimate_lambda_max(a: &CsrMatrix, inv_diag: &[f64], steps: usize) -> f64 {
    let n = a.nrows();
    if n == 0 {
        return 1.0;
    }
    let sq: Vec<f64> = inv_diag.iter().map(|&d| d.max(0.0).sqrt()).collect();
    let mut u = vec![0.0; n];
    vo::fill_pseudo_random(&mut u, 0x5eed);
    let nu = vo::norm(&u);
    vo::scale(1.0 / nu, &mut u);
    let mut u_prev = vec![0.0; n];
    let mut t = vec![0.0; n];
    let mut w = vec![0.0; n];
    let mut alphas = Vec::with_capacity(steps);
    let mut betas: Vec<f64> = Vec::with_capacity(steps);
    let mut beta = 0.0;
    for _ in 0..steps.min(n) {
        t.par_iter_mut()
            .with_min_len(4096)
            .zip(&u)
            .zip(&sq)
            .for_each(|((t, u), s)| *t = u * s);
        a.mul_vec_into(&t, &mut w);
        w.par_iter_mut()
            .with_min_len(4096)
            .zip(&sq)
            .for_each(|(w, s)| *w *= s);
        let alpha = vo::dot(&w, &u);
        let b_old = beta;
        w.par_iter_mut()
            .with_min_len(4096)
            .zip(&u)
            .zip(&u_prev)
            .for_each(|((w, u), up)| *w -= alpha * u + b_old * up);
        beta = vo::norm(&w);
        alphas.push(alpha);
        if beta.is_nan() || beta <= 1e-12 * alpha.abs() {
            break;
        }
        betas.push(beta);
        std::mem::swap(&mut u_prev, &mut u);
        u.par_iter_mut()
            .with_min_len(4096)
            .zip(&w)
            .for_each(|(u, w)| *u = w / beta);
    }
    betas.truncate(alphas.len().saturating_sub(1));
    tridiagonal_lambda_max(&alphas, &betas)
}

/// Largest eigenvalue of the symmetric tridiagonal matrix with diagonal `alpha`
/// and off-diagonal `beta`, by Sturm-sequence bisection.
pub(crate) fn tridiagonal_lambda_max(alpha: &[f64], beta: &[f64]) -> f64 {
    let m = alpha.len();
    if m == 0 {
        return 1.0;
    }
    let off = |i: usize| if i < beta.len() { beta[i].abs() } else { 0.0 };
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (i, &a) in alpha.iter().enumerate() {
        let r = off(i) + if i > 0 { off(i - 1) } else { 0.0 };
        lo = lo.min(a - r);
        hi = hi.max(a + r);
    }
    // Number of eigenvalues below x.
    let count_below = |x: f64| {
        let mut q = alpha[0] - x;
        let mut c = usize::from(q < 0.0);
        for i in 1..m {
            let q_prev = if q == 0.0 {
                f64::EPSILON * (x.abs() + 1.0)
            } else {
                q
            };
            q = alpha[i] - x - beta[i - 1] * beta[i - 1] / q_prev;
            c += usize::from(q < 0.0);
        }
        c
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if count_below(mid) == m {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    fn laplace_1d(n: usize) -> CsrMatrix {
        let mut t = Vec::new();
        for i in 0..n as u32 {
            t.push((i, i, 2.0));
            if i + 1 < n as u32 {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        CsrMatrix::from_triplets(n, n, &t)
    }

    #[test]
    fn lanczos_estimates_jacobi_spectrum() {
        // D⁻¹A for tridiag(−1, 2, −1): eigenvalues 1 − cos(kπ/(n+1)), max ≈ 2.
        let n = 2000;
        let a = laplace_1d(n);
        let est = estimate_lambda_max(&a, &inverse_diagonal(&a), 20);
        let exact = 1.0 - (n as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos();
        assert!(
            est <= exact * (1.0 + 1e-12) && est > 0.95 * exact,
            "{est} vs {exact}"
        );
        assert!((tridiagonal_lambda_max(&[2.0, 2.0], &[1.0]) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn interleaved_spmv_and_chebyshev_match_scalar() {
        let n = 30_000; // large enough for the threaded path
        let a = laplace_1d(n);
        let dinv = inverse_diagonal(&a);
        let coeffs = Chebyshev::new(3, 0.1, 2.1);
        let b: Vec<f64> = (0..3 * n)
            .map(|g| ((g * 37) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mut x3 = vec![0.0; 3 * n];
        let mut s3 = ChebyshevScratch::new(3 * n);
        chebyshev_from_zero::<3, CsrMatrix>(&a, &dinv, &coeffs, &b, &mut x3, &mut s3, true);
        let mut y3 = vec![0.0; 3 * n];
        spmv::<3, CsrMatrix>(&a, &x3, &mut y3);
        for c in 0..3 {
            let bc: Vec<f64> = (0..n).map(|i| b[3 * i + c]).collect();
            let mut x = vec![0.0; n];
            let mut s = ChebyshevScratch::new(n);
            chebyshev_from_zero::<1, CsrMatrix>(&a, &dinv, &coeffs, &bc, &mut x, &mut s, true);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), x3[3 * i + c].to_bits());
                assert!((s.r[i] - (bc[i] - y3[3 * i + c])).abs() < 1e-12);
            }
            // Smoothing from a guess equals smoothing the error equation.
            let mut x2 = x.clone();
            let sl = (&mut s.r[..], &mut s.d[..], &mut s.d_next[..]);
            chebyshev_smooth_slices::<1, CsrMatrix>(&a, &dinv, &coeffs, &bc, &mut x2, sl);
            let ax = a.mul_vec(&x);
            let rc: Vec<f64> = bc.iter().zip(&ax).map(|(b, a)| b - a).collect();
            let mut e = vec![0.0; n];
            let mut s2 = ChebyshevScratch::new(n);
            chebyshev_from_zero::<1, CsrMatrix>(&a, &dinv, &coeffs, &rc, &mut e, &mut s2, false);
            for i in 0..n {
                assert!((x2[i] - x[i] - e[i]).abs() < 1e-12);
            }
        }
    }
}
