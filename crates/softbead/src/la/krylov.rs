//! Preconditioned Krylov methods: CG, MINRES and flexible GMRES(m).
//!
//! All three are methods of the [`KrylovWorkspace`] that holds their work vectors,
//! and solve `A x = b` from the initial guess in `x` with a preconditioner
//! `M ≈ A⁻¹` given as a [`LinearOperator`]:
//!
//! - [`KrylovWorkspace::cg`]: conjugate gradients for symmetric positive
//!   (semi)definite `A` and SPD `M`.
//! - [`KrylovWorkspace::minres`]: MINRES (Paige & Saunders 1975) for symmetric
//!   indefinite `A`, e.g. the Stokes saddle point `[A Bᵀ; B 0]`, with an SPD `M`,
//!   e.g. `diag(Â⁻¹, M̂_p⁻¹)` (Elman, Silvester & Wathen, *Finite Elements and Fast
//!   Iterative Solvers*, ch. 4). MINRES minimises the residual in the `M`-norm,
//!   `‖b − A x‖_M`; the recurrence gives that norm for free.
//! - [`KrylovWorkspace::fgmres`]: right-preconditioned flexible GMRES(m) (Saad
//!   1993) for nonsymmetric `A`, or a preconditioner that changes between
//!   iterations.
//!
//! **Convergence** is judged on the true Euclidean residual:
//! `‖b − A x‖ ≤ max(rel_tol ‖b‖, abs_tol)`. The cheap recurrence estimate decides
//! when to look; the true residual is then computed and, if it is not yet small
//! enough, the iteration continues (CG replaces its residual; MINRES tightens the
//! target of its estimate). The reported `final_residual` is always the true one.
//!
//! **Null space.** For a singular `A` with a known null space (constant pressure in
//! enclosed flow), pass a projection `P` that removes it in place; it is applied to
//! every preconditioned vector, which makes the effective preconditioner `P M Pᵀ`
//! and keeps the iterates from drifting along the null space. The right-hand side
//! must be consistent (orthogonal to the null space of `Aᵀ`); project it beforehand.
//!
//! Work vectors live in a [`KrylovWorkspace`] that the caller owns and lends to
//! every solve (faer's way with scratch memory), so a solve allocates nothing.
//! Vector kernels are threaded and bitwise reproducible (see `vec_ops`).

use super::vec_ops as vo;
use super::LinearOperator;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Stopping rule of an iterative solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverControl {
    /// Relative tolerance on `‖b − A x‖ / ‖b‖`; default `1e-8`, range `[0, 1)`.
    pub rel_tol: f64,
    /// Absolute tolerance on `‖b − A x‖` (same units as `b`); default `0`.
    pub abs_tol: f64,
    /// Maximum number of iterations (operator applications); default `1000`.
    pub max_iter: usize,
}

impl Default for SolverControl {
    fn default() -> Self {
        SolverControl {
            rel_tol: 1e-8,
            abs_tol: 0.0,
            max_iter: 1000,
        }
    }
}

impl SolverControl {
    /// The residual norm to reach for a right-hand side of norm `b_norm`.
    pub fn target(&self, b_norm: f64) -> f64 {
        (self.rel_tol * b_norm).max(self.abs_tol)
    }
}

/// What an iterative solve did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Iterations taken (one operator and one preconditioner application each).
    pub iterations: usize,
    /// `‖b − A x₀‖` for the initial guess.
    pub initial_residual: f64,
    /// True `‖b − A x‖` at the returned `x` (recomputed, not the recurrence estimate).
    pub final_residual: f64,
    /// Whether `final_residual` met the [`SolverControl`] target.
    pub converged: bool,
}

/// Which Krylov method produced an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KrylovMethod {
    /// Conjugate gradients.
    Cg,
    /// Minimal residual.
    Minres,
    /// Flexible GMRES(m).
    Fgmres,
}

impl std::fmt::Display for KrylovMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            KrylovMethod::Cg => "CG",
            KrylovMethod::Minres => "MINRES",
            KrylovMethod::Fgmres => "FGMRES",
        })
    }
}

/// An iterative solve that failed; `x` holds the last iterate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The iteration limit was reached before the residual target.
    #[error(
        "{method} did not converge in {} iterations: ‖b − Ax‖ = {:.3e} (target {target:.3e}, initial {:.3e})",
        stats.iterations, stats.final_residual, stats.initial_residual
    )]
    NotConverged {
        /// The method.
        method: KrylovMethod,
        /// Iterations and residuals at the last iterate.
        stats: SolveStats,
        /// The residual norm that was to be reached.
        target: f64,
    },
    /// The method cannot continue: an operator is not of the required kind (e.g. an
    /// indefinite preconditioner, or `pᵀAp ≤ 0` in CG), or a value became NaN/∞.
    #[error(
        "{method} broke down after {} iterations ({reason}); ‖b − Ax‖ = {:.3e}",
        stats.iterations, stats.final_residual
    )]
    Breakdown {
        /// The method.
        method: KrylovMethod,
        /// What went wrong.
        reason: &'static str,
        /// Iterations and residuals at the last iterate.
        stats: SolveStats,
    },
}

impl SolveError {
    /// Iterations and residuals at the last iterate.
    pub fn stats(&self) -> &SolveStats {
        match self {
            SolveError::NotConverged { stats, .. } | SolveError::Breakdown { stats, .. } => stats,
        }
    }
}

/// A projection that removes a known null space from a vector, in place.
pub type NullSpace<'a> = &'a (dyn Fn(&mut [f64]) + Sync);

fn check_dims<A, M>(a: &A, m: &M, b: &[f64], x: &[f64])
where
    A: LinearOperator + ?Sized,
    M: LinearOperator + ?Sized,
{
    let n = b.len();
    assert_eq!(x.len(), n, "x and b differ in length");
    assert!(
        a.nrows() == n && a.ncols() == n,
        "operator is {}×{}, b has {n}",
        a.nrows(),
        a.ncols()
    );
    assert!(
        m.nrows() == n && m.ncols() == n,
        "preconditioner is {}×{}, b has {n}",
        m.nrows(),
        m.ncols()
    );
}

/// `r = b − A x`; returns `‖r‖`.
fn residual_into<A: LinearOperator + ?Sized>(a: &A, b: &[f64], x: &[f64], r: &mut [f64]) -> f64 {
    a.apply_into(x, r);
    let cl = vo::chunk_len(r.len());
    r.par_chunks_mut(cl)
        .zip(b.par_chunks(cl))
        .for_each(|(r, b)| {
            for (ri, bi) in r.iter_mut().zip(b) {
                *ri = bi - *ri;
            }
        });
    vo::norm(r)
}

fn precondition<M: LinearOperator + ?Sized>(
    m: &M,
    r: &[f64],
    z: &mut [f64],
    ns: Option<NullSpace>,
) {
    m.apply_into(r, z);
    if let Some(p) = ns {
        p(z);
    }
}

/// The statistics before the first iteration: a breakdown if the initial residual
/// is not finite, converged if it already meets `target`.
fn initial_stats(method: KrylovMethod, r0: f64, target: f64) -> Result<SolveStats, SolveError> {
    let stats = SolveStats {
        iterations: 0,
        initial_residual: r0,
        final_residual: r0,
        converged: r0 <= target,
    };
    if !r0.is_finite() {
        return Err(SolveError::Breakdown {
            method,
            reason: "non-finite initial residual",
            stats,
        });
    }
    Ok(stats)
}

/// The work vectors of [`KrylovWorkspace::cg`], [`KrylovWorkspace::minres`] and
/// [`KrylovWorkspace::fgmres`], made once (by the owner of a solver, per mesh) and
/// lent to every solve, so that a solve allocates nothing. It grows to what the
/// largest solve so far needed and keeps that; the contents between solves are
/// of no meaning. A one-off solve may use a fresh one:
/// `KrylovWorkspace::new().cg(…)`.
#[derive(Debug, Default)]
pub struct KrylovWorkspace {
    vectors: Vec<Vec<f64>>,
    scalars: Vec<f64>,
}

impl KrylovWorkspace {
    /// An empty workspace (it grows on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        8 * (self.vectors.iter().map(Vec::capacity).sum::<usize>() + self.scalars.capacity())
    }

    /// `count` vectors of length `n` and `scalars` numbers, contents unspecified.
    fn parts(&mut self, count: usize, n: usize, scalars: usize) -> (&mut [Vec<f64>], &mut [f64]) {
        if self.vectors.len() < count {
            self.vectors.resize_with(count, Vec::new);
        }
        for v in &mut self.vectors[..count] {
            v.resize(n, 0.0);
        }
        if self.scalars.len() < scalars {
            self.scalars.resize(scalars, 0.0);
        }
        (&mut self.vectors[..count], &mut self.scalars[..scalars])
    }

    /// `K` vectors of length `n`, contents unspecified.
    fn vectors<const K: usize>(&mut self, n: usize) -> [&mut Vec<f64>; K] {
        let mut vectors = self.parts(K, n, 0).0.iter_mut();
        std::array::from_fn(|_| vectors.next().expect("K vectors"))
    }

    /// Preconditioned conjugate gradients for SPD `a` and SPD `precond`.
    ///
    /// Solves `a x = b` starting from the contents of `x`. Returns the statistics on
    /// success; on failure `x` holds the last iterate and the error carries the
    /// iteration count and the true residual.
    pub fn cg<A, M>(
        &mut self,
        a: &A,
        precond: &M,
        b: &[f64],
        x: &mut [f64],
        control: &SolverControl,
        nullspace: Option<NullSpace>,
    ) -> Result<SolveStats, SolveError>
    where
        A: LinearOperator + ?Sized,
        M: LinearOperator + ?Sized,
    {
        check_dims(a, precond, b, x);
        let n = b.len();
        let method = KrylovMethod::Cg;
        let target = control.target(vo::norm(b));
        let [r, z, p, q] = self.vectors(n);
        let r0 = residual_into(a, b, x, r);
        let mut stats = initial_stats(method, r0, target)?;
        if stats.converged {
            return Ok(stats);
        }
        let cl = vo::chunk_len(n);
        // (Re)start: p = z = M r.
        'restart: loop {
            precondition(precond, r, z, nullspace);
            vo::copy(z, p);
            let mut rz = vo::dot(r, z);
            loop {
                if stats.iterations >= control.max_iter {
                    stats.final_residual = residual_into(a, b, x, r);
                    stats.converged = stats.final_residual <= target;
                    return if stats.converged {
                        Ok(stats)
                    } else {
                        Err(SolveError::NotConverged {
                            method,
                            stats,
                            target,
                        })
                    };
                }
                if rz.is_nan() || rz <= 0.0 {
                    stats.final_residual = residual_into(a, b, x, r);
                    if stats.final_residual <= target {
                        stats.converged = true;
                        return Ok(stats);
                    }
                    let reason = if rz.is_finite() {
                        "preconditioner not positive definite"
                    } else {
                        "non-finite value"
                    };
                    return Err(SolveError::Breakdown {
                        method,
                        reason,
                        stats,
                    });
                }
                a.apply_into(p, q);
                let pq = vo::dot(p, q);
                stats.iterations += 1;
                if pq.is_nan() || pq <= 0.0 {
                    stats.final_residual = residual_into(a, b, x, r);
                    let reason = if pq.is_finite() {
                        "operator not positive definite"
                    } else {
                        "non-finite value"
                    };
                    return Err(SolveError::Breakdown {
                        method,
                        reason,
                        stats,
                    });
                }
                let alpha = rz / pq;
                // x += α p, r −= α q, and ‖r‖² in one pass.
                let mut parts = [0.0f64; 256];
                let nparts = n.div_ceil(cl);
                parts[..nparts]
                    .par_iter_mut()
                    .zip(x.par_chunks_mut(cl).zip(p.par_chunks(cl)))
                    .zip(r.par_chunks_mut(cl).zip(q.par_chunks(cl)))
                    .for_each(|((s, (x, p)), (r, q))| {
                        for (xi, pi) in x.iter_mut().zip(p) {
                            *xi += alpha * pi;
                        }
                        for (ri, qi) in r.iter_mut().zip(q) {
                            *ri -= alpha * qi;
                        }
                        *s = vo::dot_serial(r, r);
                    });
                let rnorm = parts[..nparts].iter().sum::<f64>().sqrt();
                if rnorm <= target {
                    // Confirm on the true residual; on drift, restart from it.
                    stats.final_residual = residual_into(a, b, x, r);
                    if stats.final_residual <= target {
                        stats.converged = true;
                        return Ok(stats);
                    }
                    continue 'restart;
                }
                precondition(precond, r, z, nullspace);
                let rz_new = vo::dot(r, z);
                let beta = rz_new / rz;
                rz = rz_new;
                vo::axpby(1.0, z, beta, p);
            }
        }
    }

    /// Preconditioned MINRES for symmetric (possibly indefinite) `a` and SPD `precond`.
    ///
    /// Solves `a x = b` starting from the contents of `x`. The recurrence tracks the
    /// preconditioned residual norm `‖r‖_M`; when it has dropped by the factor the
    /// Euclidean target asks for, the true residual is computed, and the iteration
    /// continues with a tightened estimate target if that is not yet enough.
    pub fn minres<A, M>(
        &mut self,
        a: &A,
        precond: &M,
        b: &[f64],
        x: &mut [f64],
        control: &SolverControl,
        nullspace: Option<NullSpace>,
    ) -> Result<SolveStats, SolveError>
    where
        A: LinearOperator + ?Sized,
        M: LinearOperator + ?Sized,
    {
        check_dims(a, precond, b, x);
        let n = b.len();
        let method = KrylovMethod::Minres;
        let target = control.target(vo::norm(b));
        // Lanczos vectors are stored unnormalised: v' = γ v with z' = M v' = γ z.
        let [mut v_prev, mut v, mut q, mut z, mut z_next, mut w_prev, mut w] = self.vectors(n);
        for start_at_zero in [&mut *v_prev, &mut *w_prev, &mut *w] {
            start_at_zero.fill(0.0);
        }

        let r0 = residual_into(a, b, x, v);
        let mut stats = initial_stats(method, r0, target)?;
        if stats.converged {
            return Ok(stats);
        }
        precondition(precond, v, z, nullspace);
        let vz = vo::dot(v, z);
        if vz.is_nan() || vz <= 0.0 {
            let reason = if vz.is_finite() {
                "preconditioner not positive definite"
            } else {
                "non-finite value"
            };
            return Err(SolveError::Breakdown {
                method,
                reason,
                stats,
            });
        }
        let mut gamma = vz.sqrt(); // γ_k, norm of the current Lanczos vector
        let mut gamma_prev = 1.0; // γ_{k−1} (v_prev is zero initially)
                                  // Givens rotations k−1 and k−2, and the rotated right-hand side η.
        let (mut c, mut s) = (1.0f64, 0.0f64);
        let (mut c_prev, mut s_prev) = (1.0f64, 0.0f64);
        let mut eta = gamma;
        // Relative reduction of ‖r‖_M that the Euclidean target suggests.
        let mut estimate_target = gamma * target / r0;
        let cl = vo::chunk_len(n);

        while stats.iterations < control.max_iter {
            // q = A z_k, z_k = z'/γ.
            a.apply_into(z, q);
            stats.iterations += 1;
            let inv_g = 1.0 / gamma;
            let delta = vo::dot(z, q) * inv_g * inv_g;
            // v'_{k+1} = A z_k − δ v_k − γ_k v_{k−1}, written over q.
            let (cq, cv, cvp) = (inv_g, delta * inv_g, gamma / gamma_prev);
            q.par_chunks_mut(cl)
                .zip(v.par_chunks(cl).zip(v_prev.par_chunks(cl)))
                .for_each(|(q, (v, vp))| {
                    for ((qi, vi), vpi) in q.iter_mut().zip(v).zip(vp) {
                        *qi = cq * *qi - cv * vi - cvp * vpi;
                    }
                });
            // Rotate: v_prev ← v, v ← v'_{k+1}, q ← (free).
            std::mem::swap(&mut v_prev, &mut v);
            std::mem::swap(&mut v, &mut q);
            precondition(precond, v, z_next, nullspace);
            let vz = vo::dot(v, z_next);
            if vz.is_nan() || vz < 0.0 {
                stats.final_residual = residual_into(a, b, x, q);
                let reason = if vz.is_finite() {
                    "preconditioner not positive definite"
                } else {
                    "non-finite value"
                };
                return Err(SolveError::Breakdown {
                    method,
                    reason,
                    stats,
                });
            }
            let gamma_next = vz.sqrt();
            // Apply the two previous rotations to column k of the tridiagonal matrix,
            // then a new one that annihilates γ_{k+1}.
            let eps = s_prev * gamma;
            let gamma_rot = c_prev * gamma;
            let beta = c * gamma_rot + s * delta;
            let alpha = -s * gamma_rot + c * delta;
            let rho = alpha.hypot(gamma_next);
            if rho.is_nan() || rho <= 0.0 {
                stats.final_residual = residual_into(a, b, x, q);
                stats.converged = stats.final_residual <= target;
                return if stats.converged {
                    Ok(stats)
                } else {
                    Err(SolveError::Breakdown {
                        method,
                        reason: "singular Lanczos matrix",
                        stats,
                    })
                };
            }
            c_prev = c;
            s_prev = s;
            c = alpha / rho;
            s = gamma_next / rho;
            // w_k = (z_k − β w_{k−1} − ε w_{k−2}) / ρ, written over w_{k−2}; x += c η w_k.
            let (cz, cw, cwp, cx) = (inv_g / rho, beta / rho, eps / rho, c * eta);
            w_prev
                .par_chunks_mut(cl)
                .zip(w.par_chunks(cl).zip(z.par_chunks(cl)))
                .zip(x.par_chunks_mut(cl))
                .for_each(|((wp, (w, z)), x)| {
                    for (((wpi, wi), zi), xi) in wp.iter_mut().zip(w).zip(z).zip(x.iter_mut()) {
                        *wpi = cz * zi - cw * wi - cwp * *wpi;
                        *xi += cx * *wpi;
                    }
                });
            std::mem::swap(&mut w_prev, &mut w);
            std::mem::swap(&mut z, &mut z_next);
            eta *= -s;
            gamma_prev = gamma;
            gamma = gamma_next;

            if eta.abs() <= estimate_target || gamma_next == 0.0 {
                stats.final_residual = residual_into(a, b, x, q);
                if stats.final_residual <= target {
                    stats.converged = true;
                    return Ok(stats);
                }
                if gamma_next == 0.0 {
                    return Err(SolveError::Breakdown {
                        method,
                        reason: "Krylov space exhausted",
                        stats,
                    });
                }
                // The M-norm and the Euclidean norm disagree: ask the estimate for the
                // missing factor (and a margin), and carry on with the same recurrence.
                estimate_target = eta.abs() * 0.5 * target / stats.final_residual;
            }
        }
        stats.final_residual = residual_into(a, b, x, q);
        stats.converged = stats.final_residual <= target;
        if stats.converged {
            Ok(stats)
        } else {
            Err(SolveError::NotConverged {
                method,
                stats,
                target,
            })
        }
    }

    /// Right-preconditioned flexible GMRES with restart length `restart`.
    ///
    /// The residual estimate of right-preconditioned GMRES is the Euclidean residual
    /// norm itself; the true residual is recomputed at every restart and at the end.
    /// `precond` may vary between applications (e.g. an inner iterative solve).
    #[allow(clippy::too_many_arguments)]
    pub fn fgmres<A, M>(
        &mut self,
        a: &A,
        precond: &M,
        b: &[f64],
        x: &mut [f64],
        control: &SolverControl,
        restart: usize,
        nullspace: Option<NullSpace>,
    ) -> Result<SolveStats, SolveError>
    where
        A: LinearOperator + ?Sized,
        M: LinearOperator + ?Sized,
    {
        check_dims(a, precond, b, x);
        assert!(restart >= 1, "restart length must be at least 1");
        let n = b.len();
        let m = restart;
        let method = KrylovMethod::Fgmres;
        let target = control.target(vo::norm(b));
        let (vectors, scalars) = self.parts(2 * m + 1, n, (m + 1) * m + 4 * m + 1);
        let (basis, zs) = vectors.split_at_mut(m + 1);
        // Hessenberg matrix, column-major (m+1) × m, Givens rotations, rotated rhs.
        let (h, scalars) = scalars.split_at_mut((m + 1) * m);
        let (cs, scalars) = scalars.split_at_mut(m);
        let (sn, scalars) = scalars.split_at_mut(m);
        let (g, y) = scalars.split_at_mut(m + 1);

        let r0 = residual_into(a, b, x, &mut basis[0]);
        let mut stats = initial_stats(method, r0, target)?;
        let mut beta = r0;
        loop {
            if beta <= target {
                stats.final_residual = beta;
                stats.converged = true;
                return Ok(stats);
            }
            if stats.iterations >= control.max_iter {
                stats.final_residual = beta;
                return Err(SolveError::NotConverged {
                    method,
                    stats,
                    target,
                });
            }
            vo::scale(1.0 / beta, &mut basis[0]);
            g.iter_mut().for_each(|v| *v = 0.0);
            g[0] = beta;
            let mut k = 0; // columns built in this cycle
            while k < m && stats.iterations < control.max_iter {
                precondition(precond, &basis[k], &mut zs[k], nullspace);
                let (head, tail) = basis.split_at_mut(k + 1);
                let wv = &mut tail[0];
                a.apply_into(&zs[k], wv);
                stats.iterations += 1;
                // Modified Gram–Schmidt.
                let col = &mut h[k * (m + 1)..(k + 1) * (m + 1)];
                for (i, vi) in head.iter().enumerate() {
                    let hik = vo::dot(wv, vi);
                    col[i] = hik;
                    vo::axpby(-hik, vi, 1.0, wv);
                }
                let hn = vo::norm(wv);
                col[k + 1] = hn;
                if !hn.is_finite() {
                    stats.final_residual = residual_into(a, b, x, &mut basis[0]);
                    return Err(SolveError::Breakdown {
                        method,
                        reason: "non-finite value",
                        stats,
                    });
                }
                if hn > 0.0 {
                    vo::scale(1.0 / hn, wv);
                }
                for i in 0..k {
                    let (hi, hi1) = (col[i], col[i + 1]);
                    col[i] = cs[i] * hi + sn[i] * hi1;
                    col[i + 1] = -sn[i] * hi + cs[i] * hi1;
                }
                let d = col[k].hypot(col[k + 1]);
                if d == 0.0 {
                    // A z_k = 0: the preconditioned operator is singular.
                    break;
                }
                cs[k] = col[k] / d;
                sn[k] = col[k + 1] / d;
                col[k] = d;
                col[k + 1] = 0.0;
                g[k + 1] = -sn[k] * g[k];
                g[k] *= cs[k];
                k += 1;
                if g[k].abs() <= target || hn == 0.0 {
                    break;
                }
            }
            if k == 0 {
                stats.final_residual = beta;
                return Err(SolveError::Breakdown {
                    method,
                    reason: "singular preconditioned operator",
                    stats,
                });
            }
            // Back substitution R y = g and x += Z y.
            for i in (0..k).rev() {
                let mut s = g[i];
                for j in i + 1..k {
                    s -= h[j * (m + 1) + i] * y[j];
                }
                y[i] = s / h[i * (m + 1) + i];
            }
            for (zj, &yj) in zs.iter().zip(&y[..k]) {
                vo::axpby(yj, zj, 1.0, x);
            }
            beta = residual_into(a, b, x, &mut basis[0]);
            stats.final_residual = beta;
            if !beta.is_finite() {
                return Err(SolveError::Breakdown {
                    method,
                    reason: "non-finite value",
                    stats,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::la::ops::{BlockDiagonal, Identity, Jacobi};
    use crate::la::CsrMatrix;

    /// 1D Laplacian tridiag(−1, 2, −1) of size n, scaled row-wise by `scale(i)`
    /// symmetrically (D A D) to make it badly scaled.
    fn laplace_1d(n: usize, scale: impl Fn(usize) -> f64) -> CsrMatrix {
        let mut t = Vec::new();
        for i in 0..n {
            let si = scale(i);
            t.push((i as u32, i as u32, 2.0 * si * si));
            if i + 1 < n {
                let v = -si * scale(i + 1);
                t.push((i as u32, i as u32 + 1, v));
                t.push((i as u32 + 1, i as u32, v));
            }
        }
        CsrMatrix::from_triplets(n, n, &t)
    }

    /// Dense Gaussian elimination with partial pivoting (reference solutions).
    fn dense_solve(a: &CsrMatrix, b: &[f64]) -> Vec<f64> {
        let n = b.len();
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                m[i * n + j as usize] = x;
            }
        }
        let mut x = b.to_vec();
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| m[i * n + k].abs().total_cmp(&m[j * n + k].abs()))
                .unwrap();
            for j in 0..n {
                m.swap(k * n + j, p * n + j);
            }
            x.swap(k, p);
            for i in k + 1..n {
                let f = m[i * n + k] / m[k * n + k];
                for j in k..n {
                    m[i * n + j] -= f * m[k * n + j];
                }
                x[i] -= f * x[k];
            }
        }
        for k in (0..n).rev() {
            for j in k + 1..n {
                x[k] -= m[k * n + j] * x[j];
            }
            x[k] /= m[k * n + k];
        }
        x
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    fn rhs(n: usize) -> Vec<f64> {
        (0..n).map(|i| ((i * 7 + 3) % 11) as f64 - 5.0).collect()
    }

    #[test]
    fn cg_matches_direct_solution() {
        let n = 60;
        let a = laplace_1d(n, |i| 1.0 + (i % 5) as f64);
        let b = rhs(n);
        let exact = dense_solve(&a, &b);
        let control = SolverControl {
            rel_tol: 1e-12,
            ..Default::default()
        };
        let mut x = vec![0.0; n];
        let st = KrylovWorkspace::new()
            .cg(&a, &Identity::new(n), &b, &mut x, &control, None)
            .unwrap();
        assert!(st.converged && st.final_residual <= 1e-12 * vo::norm(&b));
        assert!(max_diff(&x, &exact) < 1e-8 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
        // Jacobi removes the bad scaling: fewer iterations, same answer.
        let mut xj = vec![0.0; n];
        let sj = KrylovWorkspace::new()
            .cg(&a, &Jacobi::new(&a), &b, &mut xj, &control, None)
            .unwrap();
        assert!(
            sj.iterations <= st.iterations,
            "{} > {}",
            sj.iterations,
            st.iterations
        );
        assert!(max_diff(&xj, &exact) < 1e-8 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
        // A converged initial guess costs no iterations.
        let s0 = KrylovWorkspace::new()
            .cg(&a, &Jacobi::new(&a), &b, &mut xj, &control, None)
            .unwrap();
        assert_eq!(s0.iterations, 0);
    }

    #[test]
    fn cg_reports_non_convergence_with_residual() {
        let n = 200;
        let a = laplace_1d(n, |_| 1.0);
        let b = rhs(n);
        let mut x = vec![0.0; n];
        let control = SolverControl {
            rel_tol: 1e-12,
            abs_tol: 0.0,
            max_iter: 5,
        };
        let err = KrylovWorkspace::new()
            .cg(&a, &Identity::new(n), &b, &mut x, &control, None)
            .unwrap_err();
        match &err {
            SolveError::NotConverged { stats, target, .. } => {
                assert_eq!(stats.iterations, 5);
                assert!(stats.final_residual > *target);
                let mut r = vec![0.0; n];
                assert!((residual_into(&a, &b, &x, &mut r) - stats.final_residual).abs() < 1e-12);
            }
            e => panic!("unexpected {e}"),
        }
        assert!(err
            .to_string()
            .contains("CG did not converge in 5 iterations"));
    }

    #[test]
    fn cg_detects_indefinite_operator() {
        let n = 10;
        let a = CsrMatrix::from_triplets(
            n,
            n,
            &(0..n as u32)
                .map(|i| (i, i, if i == 3 { -1.0 } else { 1.0 + i as f64 }))
                .collect::<Vec<_>>(),
        );
        let b = vec![1.0; n];
        let mut x = vec![0.0; n];
        let err = KrylovWorkspace::new()
            .cg(
                &a,
                &Identity::new(n),
                &b,
                &mut x,
                &SolverControl::default(),
                None,
            )
            .unwrap_err();
        assert!(
            matches!(
                err,
                SolveError::Breakdown {
                    reason: "operator not positive definite",
                    ..
                }
            ),
            "{err}"
        );
    }

    /// A small Stokes-like saddle point `[A Bᵀ; B 0]` with a 1D-Laplacian `A` for
    /// `nu` unknowns and a full-rank `B` of `np` rows (discrete divergence-like).
    fn saddle_point(nu: usize, np: usize) -> (CsrMatrix, CsrMatrix, CsrMatrix) {
        let a = laplace_1d(nu, |i| 1.0 + 0.1 * i as f64);
        let mut t = Vec::new();
        let mut tb = Vec::new();
        for i in 0..nu {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                t.push((i as u32, j, x));
            }
        }
        for p in 0..np {
            // Each "pressure" couples a few consecutive "velocities".
            let base = p * nu / np;
            for (k, w) in [(0usize, 1.0), (1, -1.0), (2, 0.5)] {
                let u = (base + k).min(nu - 1);
                tb.push((p as u32, u as u32, w + 0.01 * p as f64));
            }
        }
        for &(p, u, w) in &tb {
            t.push((nu as u32 + p, u, w));
            t.push((u, nu as u32 + p, w));
        }
        let bmat = CsrMatrix::from_triplets(np, nu, &tb);
        (CsrMatrix::from_triplets(nu + np, nu + np, &t), a, bmat)
    }

    #[test]
    fn minres_solves_saddle_point_with_block_preconditioner() {
        let (nu, np) = (40, 12);
        let (k, a, bmat) = saddle_point(nu, np);
        let n = nu + np;
        let b = rhs(n);
        let exact = dense_solve(&k, &b);
        // Exact Schur complement S = B A⁻¹ Bᵀ as the pressure block: MINRES then
        // converges in at most 3 iterations in exact arithmetic (Murphy–Golub–Wathen).
        let bt = bmat.transpose();
        let mut s_trip = Vec::new();
        for j in 0..np {
            let col: Vec<f64> = (0..nu).map(|u| bt.get(u, j)).collect();
            let ainv_col = dense_solve(&a, &col);
            let s_col = bmat.mul_vec(&ainv_col);
            for (i, &v) in s_col.iter().enumerate() {
                s_trip.push((i as u32, j as u32, v));
            }
        }
        let s = CsrMatrix::from_triplets(np, np, &s_trip);
        let a_inv = DenseInverse::new(&a);
        let s_inv = DenseInverse::new(&s);
        let p = BlockDiagonal::new(vec![&a_inv, &s_inv]);
        let control = SolverControl {
            rel_tol: 1e-10,
            ..Default::default()
        };
        let mut x = vec![0.0; n];
        let st = KrylovWorkspace::new()
            .minres(&k, &p, &b, &mut x, &control, None)
            .unwrap();
        assert!(st.iterations <= 6, "{} iterations", st.iterations);
        assert!(max_diff(&x, &exact) < 1e-7 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
        // Cheap preconditioner diag(Jacobi(A), I): more iterations, same answer.
        let ja = Jacobi::new(&a);
        let ip = Identity::new(np);
        let p2 = BlockDiagonal::new(vec![&ja, &ip]);
        let mut x2 = vec![0.0; n];
        let st2 = KrylovWorkspace::new()
            .minres(&k, &p2, &b, &mut x2, &control, None)
            .unwrap();
        assert!(st2.final_residual <= 1e-10 * vo::norm(&b));
        assert!(max_diff(&x2, &exact) < 1e-6 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
        // Unpreconditioned as well.
        let mut x3 = vec![0.0; n];
        KrylovWorkspace::new()
            .minres(&k, &Identity::new(n), &b, &mut x3, &control, None)
            .unwrap();
        assert!(max_diff(&x3, &exact) < 1e-6 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
    }

    #[test]
    fn minres_and_fgmres_agree_on_indefinite_diagonal() {
        // Symmetric indefinite: eigenvalues on both sides of zero.
        let n = 50;
        let t: Vec<_> = (0..n as u32)
            .flat_map(|i| {
                let d = if i % 3 == 0 {
                    -(1.0 + i as f64)
                } else {
                    2.0 + i as f64
                };
                let mut v = vec![(i, i, d)];
                if i + 1 < n as u32 {
                    v.push((i, i + 1, 0.5));
                    v.push((i + 1, i, 0.5));
                }
                v
            })
            .collect();
        let a = CsrMatrix::from_triplets(n, n, &t);
        let b = rhs(n);
        let exact = dense_solve(&a, &b);
        let control = SolverControl {
            rel_tol: 1e-11,
            ..Default::default()
        };
        let mut x = vec![0.0; n];
        KrylovWorkspace::new()
            .minres(&a, &Identity::new(n), &b, &mut x, &control, None)
            .unwrap();
        assert!(max_diff(&x, &exact) < 1e-8);
        let mut y = vec![0.0; n];
        let st = KrylovWorkspace::new()
            .fgmres(&a, &Identity::new(n), &b, &mut y, &control, n, None)
            .unwrap();
        assert!(st.converged);
        assert!(max_diff(&y, &exact) < 1e-8);
    }

    #[test]
    fn fgmres_solves_nonsymmetric_system() {
        // Convection–diffusion tridiag(−1−c, 2, −1+c).
        let n = 80;
        let c = 0.6;
        let mut t = Vec::new();
        for i in 0..n as u32 {
            t.push((i, i, 2.0 + 0.01 * i as f64));
            if i > 0 {
                t.push((i, i - 1, -1.0 - c));
            }
            if i + 1 < n as u32 {
                t.push((i, i + 1, -1.0 + c));
            }
        }
        let a = CsrMatrix::from_triplets(n, n, &t);
        let b = rhs(n);
        let exact = dense_solve(&a, &b);
        let control = SolverControl {
            rel_tol: 1e-10,
            max_iter: 2000,
            ..Default::default()
        };
        let mut x = vec![0.0; n];
        let st = KrylovWorkspace::new()
            .fgmres(&a, &Jacobi::new(&a), &b, &mut x, &control, 20, None)
            .unwrap();
        assert!(st.final_residual <= 1e-10 * vo::norm(&b));
        assert!(max_diff(&x, &exact) < 1e-6 * exact.iter().map(|v| v.abs()).fold(0.0, f64::max));
    }

    #[test]
    fn nullspace_projection_on_singular_neumann_laplacian() {
        // Pure Neumann 1D Laplacian: null space = constants.
        let n = 64;
        let mut t = Vec::new();
        for i in 0..n as u32 {
            let d = if i == 0 || i + 1 == n as u32 {
                1.0
            } else {
                2.0
            };
            t.push((i, i, d));
            if i + 1 < n as u32 {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let a = CsrMatrix::from_triplets(n, n, &t);
        let mut b = rhs(n);
        let remove_mean = |v: &mut [f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            v.iter_mut().for_each(|x| *x -= m);
        };
        remove_mean(&mut b);
        let control = SolverControl {
            rel_tol: 1e-10,
            ..Default::default()
        };
        for method in 0..3 {
            let mut x = vec![0.0; n];
            let st = match method {
                0 => KrylovWorkspace::new().cg(
                    &a,
                    &Jacobi::new(&a),
                    &b,
                    &mut x,
                    &control,
                    Some(&remove_mean),
                ),
                1 => KrylovWorkspace::new().minres(
                    &a,
                    &Jacobi::new(&a),
                    &b,
                    &mut x,
                    &control,
                    Some(&remove_mean),
                ),
                _ => KrylovWorkspace::new().fgmres(
                    &a,
                    &Jacobi::new(&a),
                    &b,
                    &mut x,
                    &control,
                    30,
                    Some(&remove_mean),
                ),
            }
            .unwrap();
            assert!(st.converged);
            // Iterates stay mean-free.
            assert!(
                x.iter().sum::<f64>().abs() < 1e-9 * vo::norm(&x),
                "method {method}"
            );
        }
    }

    #[test]
    fn minres_on_taylor_hood_stokes_with_amg_block_preconditioner() {
        use crate::la::amg::{Amg, AmgParams, NearNullSpace};
        use crate::la::ops::ChebyshevJacobi;
        use crate::la::test_problems::KuhnGrid;
        let g = KuhnGrid { n: 8 };
        let (k, rhs, lap, mp) = g.stokes(|_| 1.0, true);
        let nu = 3 * g.num_p2();
        let p = g.p2_to_p1_prolongator();
        let amg = Amg::from_matrix_with_prolongator(
            &lap,
            p,
            &AmgParams::default(),
            &NearNullSpace::Constant,
        );
        let velocity = amg.interleaved(3);
        let pressure = ChebyshevJacobi::new(&mp, 3, 0.5, 2.5);
        let precond = BlockDiagonal::new(vec![&velocity, &pressure]);
        let remove_mean_pressure = |v: &mut [f64]| {
            let p = &mut v[nu..];
            let m = p.iter().sum::<f64>() / p.len() as f64;
            p.iter_mut().for_each(|x| *x -= m);
        };
        let mut x = vec![0.0; k.nrows()];
        let control = SolverControl {
            rel_tol: 1e-8,
            ..Default::default()
        };
        let st = KrylovWorkspace::new()
            .minres(
                &k,
                &precond,
                &rhs,
                &mut x,
                &control,
                Some(&remove_mean_pressure),
            )
            .unwrap();
        println!("Stokes 8³: {} MINRES iterations", st.iterations);
        // Measured 103; the count stays near 110 up to 1.4M unknowns (la::bench).
        assert!(st.iterations <= 120, "{}", st.iterations);
        let mut r = vec![0.0; k.nrows()];
        assert!(residual_into(&k, &rhs, &x, &mut r) <= 1e-8 * vo::norm(&rhs));
        // The pressure stays mean-free.
        assert!(
            x[nu..].iter().sum::<f64>().abs() < 1e-8 * vo::norm(&x[nu..]) * (x.len() as f64).sqrt()
        );
    }

    /// Dense inverse of a small SPD matrix, as an operator (test preconditioner).
    struct DenseInverse {
        n: usize,
        inv: Vec<f64>,
    }

    impl DenseInverse {
        fn new(a: &CsrMatrix) -> Self {
            let n = a.nrows();
            let mut inv = vec![0.0; n * n];
            for j in 0..n {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                let col = dense_solve(a, &e);
                for i in 0..n {
                    inv[i * n + j] = col[i];
                }
            }
            DenseInverse { n, inv }
        }
    }

    impl LinearOperator for DenseInverse {
        fn nrows(&self) -> usize {
            self.n
        }
        fn ncols(&self) -> usize {
            self.n
        }
        fn apply_into(&self, x: &[f64], y: &mut [f64]) {
            for (yi, row) in y.iter_mut().zip(self.inv.chunks_exact(self.n)) {
                *yi = vo::dot_serial(row, x);
            }
        }
    }
}
