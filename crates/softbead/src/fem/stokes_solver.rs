//! Solution of the assembled Stokes saddle-point system.
//!
//! Two paths behind one type:
//! - **direct**: faer's supernodal `LDLᵀ` with prescribed pivot signs
//!   ([`crate::la::direct`]) as the preconditioner of FGMRES; the symbolic analysis is kept
//!   for as long as the sparsity pattern lives, so a new matrix on the same mesh
//!   costs one numeric factorisation; between factorisations the new matrices are
//!   solved by FGMRES from the caller's initial guess (in a time loop,
//!   [`extrapolated_guess`] from the last two solutions), preconditioned with the old factors
//!   (`M = L D Lᵀ` of a nearby matrix: `M⁻¹A = I + E` with `E` small, so GMRES
//!   needs fewer applications of `M⁻¹` than the stationary refinement
//!   `x ← x + M⁻¹(b − Ax)`, whose error falls only by `ρ(E)` per step); after
//!   a factorisation, FGMRES from zero with the new factors. The factors may be
//!   single precision ([`FactorPrecision`], the time loop's default): FGMRES in
//!   double precision then also removes their round-off, for a step or two more
//!   (should it not converge, that factorisation is redone in double precision);
//! - **iterative**: preconditioned MINRES (see [`crate::la::krylov`]) for systems
//!   too large to factorise.
//!
//! [`StokesSolverKind::Auto`] picks the direct path below a size threshold.

use super::stokes::StokesSpace;
use super::stokes_preconditioner::assemble_preconditioner_matrices;
use crate::la::amg::{Amg, AmgParams};
use crate::la::direct::{DirectError, DirectWorkspace, FactorPrecision, SymmetricDirectSolver};
use crate::la::krylov::{KrylovWorkspace, SolverControl};
use crate::la::ops::{BlockDiagonal, ChebyshevJacobi};
use crate::la::{CsrMatrix, LinearOperator};
use crate::mesh::QuadraticMesh;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Which linear solver to use for Stokes systems.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StokesSolverKind {
    /// Direct below [`AUTO_DIRECT_LIMIT`] unknowns, iterative above.
    Auto,
    /// Sparse `LDLᵀ`.
    Direct,
    /// Preconditioned MINRES.
    Iterative,
}

/// Largest system solved directly under [`StokesSolverKind::Auto`].
pub const AUTO_DIRECT_LIMIT: usize = 150_000;

/// Why a Stokes solve failed.
#[derive(Debug, thiserror::Error)]
pub enum StokesSolveError {
    /// The direct solver failed.
    #[error(transparent)]
    Direct(#[from] DirectError),
    /// The iterative path was asked to solve before its preconditioner was built.
    #[error(
        "the iterative Stokes solver has no preconditioner (call update_preconditioner first)"
    )]
    NoPreconditioner,
    /// The iterative solver did not converge.
    #[error(
        "MINRES did not converge: relative residual {residual:.3e} after {iterations} iterations"
    )]
    Iterative {
        /// Iterations taken.
        iterations: usize,
        /// Final relative residual.
        residual: f64,
    },
}

/// The block preconditioner of the iterative path.
struct IterativePreconditioner {
    amg: Amg,
    mass: ChebyshevJacobi,
}

/// Timings and counts of a solve.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct StokesSolveStats {
    /// Seconds spent in symbolic analysis (zero when reused).
    pub analysis_s: f64,
    /// Seconds in numeric factorisation or preconditioner set-up.
    pub setup_s: f64,
    /// Seconds in the solve proper.
    pub solve_s: f64,
    /// Krylov iterations, or refinement steps for the direct path.
    pub iterations: usize,
    /// Final relative residual `‖b − Ax‖/‖b‖`.
    pub relative_residual: f64,
}

/// Default of [`StokesSolver::refactor_after_extra_iterations`]. Renewing the
/// factors once the old ones have cost as many extra iterations as a
/// factorisation costs keeps the total within twice the best renewal
/// schedule's (the rent-or-buy bound); a single-precision factorisation costs
/// 10–20 FGMRES iterations with its factors (each a pair of triangular solves
/// and a product with the matrix) at 22k–123k dofs, and of the budgets 10 and
/// 20, 10 was the faster over the reference case's start-up (docs/DEVELOPMENT.md §2.4).
pub const DEFAULT_REFACTOR_AFTER_EXTRA_ITERATIONS: usize = 10;

/// What a direct solver carries from one solve to the next besides its factors:
/// with the matrix the factors were made from, enough to rebuild it exactly
/// ([`StokesSolver::rebuild`]), so that a time loop restarted from a checkpoint
/// repeats the same iterates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SolverMemory {
    /// Precision of the current factors (single-precision factors may have been
    /// redone in double).
    pub factor_precision: FactorPrecision,
    /// FGMRES iterations of the first solve with them.
    pub fresh_iterations: usize,
    /// Iterations beyond `fresh_iterations` summed over the solves since.
    pub extra_iterations: usize,
}

/// A Stokes solver bound to one [`StokesSpace`] (one sparsity pattern).
///
/// The direct path keeps its factorisation between solves: a new matrix of the
/// same pattern (the next time step on a slightly moved mesh) is first solved by
/// FGMRES preconditioned with the old factors (from the given `x`), and
/// refactorised when asked to, when the old factors have cost about a
/// factorisation's worth of extra iterations
/// ([`StokesSolver::refactor_after_extra_iterations`]), or when FGMRES does not
/// converge within [`StokesSolver::max_reuse_iterations`].
///
/// The solver owns the scratch of its solves (the Krylov vectors, the
/// triangular solves' workspace), grown on the first solve and reused by every
/// later one on the mesh.
pub struct StokesSolver {
    kind: StokesSolverKind,
    direct: Option<SymmetricDirectSolver>,
    iterative: Option<IterativePreconditioner>,
    /// The Krylov methods' work vectors.
    krylov: KrylovWorkspace,
    /// The factors' solves' scratch.
    direct_workspace: DirectWorkspace,
    /// Precision of the current factors (`None` before the first factorisation).
    factors: Option<FactorPrecision>,
    /// Relative residual requested.
    pub tolerance: f64,
    /// FGMRES iterations allowed with an old factorisation before refactorising.
    pub max_reuse_iterations: usize,
    /// FGMRES iterations allowed with fresh factors (beyond them, single-precision
    /// factors are redone in double precision, and double ones fail).
    pub max_fresh_iterations: usize,
    /// Renew the factorisation once the solves with the current factors have
    /// needed this many FGMRES iterations more than the first solve after it
    /// (see [`StokesSolver::solve`]); `usize::MAX` renews only on request or when
    /// a solve does not converge.
    pub refactor_after_extra_iterations: usize,
    /// Iterations of the first solve with the current factors.
    fresh_iterations: usize,
    /// Iterations beyond `fresh_iterations` summed over the solves since.
    extra_iterations: usize,
    /// Numeric factorisations so far.
    pub num_factorisations: usize,
    /// Precision of the direct path's factors.
    pub factor_precision: FactorPrecision,
}

impl StokesSolver {
    /// A solver of the given kind for `space`.
    pub fn new(space: &StokesSpace, kind: StokesSolverKind, tolerance: f64) -> Self {
        let kind = match kind {
            StokesSolverKind::Auto if space.num_unknowns() <= AUTO_DIRECT_LIMIT => {
                StokesSolverKind::Direct
            }
            StokesSolverKind::Auto => StokesSolverKind::Iterative,
            k => k,
        };
        StokesSolver {
            kind,
            direct: None,
            iterative: None,
            krylov: KrylovWorkspace::new(),
            direct_workspace: DirectWorkspace::new(),
            factors: None,
            tolerance,
            max_reuse_iterations: 12,
            max_fresh_iterations: 30,
            refactor_after_extra_iterations: DEFAULT_REFACTOR_AFTER_EXTRA_ITERATIONS,
            fresh_iterations: 0,
            extra_iterations: 0,
            num_factorisations: 0,
            factor_precision: FactorPrecision::Double,
        }
    }

    /// The resolved kind (never `Auto`).
    pub fn kind(&self) -> StokesSolverKind {
        self.kind
    }

    /// Whether the iterative path still lacks a preconditioner.
    pub fn needs_preconditioner(&self) -> bool {
        self.kind == StokesSolverKind::Iterative && self.iterative.is_none()
    }

    /// Builds the iterative path's preconditioner from the current geometry and
    /// viscosity (no-op for the direct path). Returns its set-up time in seconds.
    pub fn update_preconditioner(
        &mut self,
        space: &StokesSpace,
        mesh: &QuadraticMesh,
        viscosity: &[f64],
    ) -> f64 {
        if self.kind != StokesSolverKind::Iterative {
            return 0.0;
        }
        let t = Instant::now();
        let m = assemble_preconditioner_matrices(space, mesh, viscosity);
        let amg = Amg::from_matrix(&m.laplacian, &AmgParams::default());
        // The Jacobi-scaled P1 mass matrix has its spectrum in [1/2, 5/2] on tetrahedra.
        let mass = ChebyshevJacobi::new(&m.pressure_mass, 3, 0.45, 2.6);
        self.iterative = Some(IterativePreconditioner { amg, mass });
        t.elapsed().as_secs_f64()
    }

    /// The direct path's symbolic analysis of `space`'s pattern (once).
    fn analyse(&mut self, space: &StokesSpace) -> Result<(), DirectError> {
        if self.direct.is_none() {
            let (groups, num_groups) = space.unknown_groups();
            let perm = crate::la::ordering::nested_dissection(&space.pattern, &groups, num_groups);
            self.direct = Some(SymmetricDirectSolver::analyse_with_ordering(
                Arc::clone(&space.pattern),
                space.pivot_signs(),
                perm,
            )?);
        }
        Ok(())
    }

    /// The direct path's memory, once it has factors (`None` before, and always
    /// for the iterative path).
    pub fn memory(&self) -> Option<SolverMemory> {
        self.factors.map(|factor_precision| SolverMemory {
            factor_precision,
            fresh_iterations: self.fresh_iterations,
            extra_iterations: self.extra_iterations,
        })
    }

    /// Puts a fresh solver back where one with `memory` stood: factorises `a`
    /// (the matrix its factors were made from) in the remembered precision and
    /// takes over the iteration counts. Returns the set-up time in seconds.
    pub fn rebuild(
        &mut self,
        space: &StokesSpace,
        a: &CsrMatrix,
        memory: &SolverMemory,
    ) -> Result<f64, StokesSolveError> {
        if self.kind != StokesSolverKind::Direct {
            return Ok(0.0);
        }
        let t = Instant::now();
        self.analyse(space)?;
        let solver = self.direct.as_mut().expect("analysed above");
        solver.factorize_in(a, memory.factor_precision)?;
        self.factors = Some(memory.factor_precision);
        self.num_factorisations += 1;
        self.fresh_iterations = memory.fresh_iterations;
        self.extra_iterations = memory.extra_iterations;
        Ok(t.elapsed().as_secs_f64())
    }

    /// Solves `A x = b` for the saddle-point matrix `a` of `space`; with
    /// `refactorise` the direct path's factorisation is renewed whatever the
    /// reuse would give (the iterative path's preconditioner is renewed by
    /// [`StokesSolver::update_preconditioner`]).
    ///
    /// Otherwise the direct path renews it by an amortisation rule: the old
    /// factors of a slowly changing matrix need more FGMRES iterations from step
    /// to step, and once the iterations they needed beyond the first solve's
    /// add up to [`StokesSolver::refactor_after_extra_iterations`] (about what
    /// one factorisation costs in iterations), the next solve refactorises. The
    /// rule reads iteration counts only, so a solver rebuilt from its
    /// [`StokesSolver::memory`] ([`StokesSolver::rebuild`]) goes on as the
    /// original would have.
    pub fn solve(
        &mut self,
        space: &StokesSpace,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        refactorise: bool,
    ) -> Result<StokesSolveStats, StokesSolveError> {
        let mut stats = StokesSolveStats::default();
        if self.kind == StokesSolverKind::Iterative {
            let pre = self
                .iterative
                .as_ref()
                .ok_or(StokesSolveError::NoPreconditioner)?;
            let velocity = pre.amg.interleaved(3);
            let precond = BlockDiagonal::new(vec![&velocity, &pre.mass]);
            let control = SolverControl {
                rel_tol: self.tolerance,
                abs_tol: 0.0,
                max_iter: 2000,
            };
            let t = Instant::now();
            let result = self.krylov.minres(a, &precond, b, x, &control, None);
            stats.solve_s = t.elapsed().as_secs_f64();
            return match result {
                Ok(s) => {
                    stats.iterations = s.iterations;
                    stats.relative_residual = s.final_residual / crate::la::norm2(b).max(1e-300);
                    Ok(stats)
                }
                Err(e) => Err(StokesSolveError::Iterative {
                    iterations: e.stats().iterations,
                    residual: e.stats().final_residual / crate::la::norm2(b).max(1e-300),
                }),
            };
        }
        let t = Instant::now();
        self.analyse(space)?;
        stats.analysis_s = t.elapsed().as_secs_f64();
        let solver = self.direct.as_mut().expect("analysed above");
        let worn_out = self.extra_iterations >= self.refactor_after_extra_iterations;
        if self.factors.is_some() && !refactorise && !worn_out {
            let t = Instant::now();
            let control = SolverControl {
                rel_tol: self.tolerance,
                abs_tol: 0.0,
                max_iter: self.max_reuse_iterations,
            };
            let precond = Factors::new(solver, &mut self.direct_workspace);
            let restart = self.max_reuse_iterations;
            let reused = self
                .krylov
                .fgmres(a, &precond, b, x, &control, restart, None);
            stats.solve_s = t.elapsed().as_secs_f64();
            // Otherwise refactorise (the solve below starts afresh from zero).
            if let Ok(s) = reused {
                self.extra_iterations += s.iterations.saturating_sub(self.fresh_iterations);
                stats.iterations = s.iterations;
                stats.relative_residual = s.final_residual / crate::la::norm2(b).max(1e-300);
                return Ok(stats);
            }
        }
        let bnorm = crate::la::norm2(b).max(1e-300);
        let mut precision = self.factor_precision;
        loop {
            let t = Instant::now();
            solver.factorize_in(a, precision)?;
            self.factors = Some(precision);
            self.num_factorisations += 1;
            stats.setup_s += t.elapsed().as_secs_f64();
            // FGMRES from zero with the new factors: what it returns depends on `a`
            // and `b` only (a restart repeats it), and it converges in one or two
            // iterations with double-precision factors, a few more with single ones.
            let t = Instant::now();
            x.fill(0.0);
            let control = SolverControl {
                rel_tol: self.tolerance,
                abs_tol: 0.0,
                max_iter: self.max_fresh_iterations,
            };
            let fresh = self.krylov.fgmres(
                a,
                &Factors::new(solver, &mut self.direct_workspace),
                b,
                x,
                &control,
                self.max_fresh_iterations,
                None,
            );
            stats.solve_s += t.elapsed().as_secs_f64();
            match fresh {
                Ok(s) => {
                    self.fresh_iterations = s.iterations;
                    self.extra_iterations = 0;
                    stats.iterations += s.iterations;
                    stats.relative_residual = s.final_residual / bnorm;
                    return Ok(stats);
                }
                // Single-precision factors too far from the matrix (its condition
                // number near 1/ε₃₂): these factors, until the next factorisation,
                // are double precision.
                Err(e) if precision == FactorPrecision::Single => {
                    stats.iterations += e.stats().iterations;
                    precision = FactorPrecision::Double;
                }
                Err(e) => {
                    return Err(StokesSolveError::Direct(DirectError::NotConverged {
                        residual: e.stats().final_residual / bnorm,
                        refinements: e.stats().iterations,
                        tolerance: self.tolerance,
                    }))
                }
            }
        }
    }
}

/// Initial guess of a time step's solve from the last two steps' solutions: the
/// point `xⁿ + α (xⁿ − xⁿ⁻¹)` with the smallest residual `‖b − A x‖₂` (the norm the
/// Krylov solvers stop on), `α = (r·Ad)/(Ad·Ad)`, `r = b − A xⁿ`, `d = xⁿ − xⁿ⁻¹`.
/// `α = 1` is the linear extrapolation, `α = 0` the last solution; the flow changes
/// smoothly from step to step, so this starts about an order of Δt closer than `xⁿ`,
/// for two products with `A`.
pub fn extrapolated_guess(a: &CsrMatrix, b: &[f64], last: &[f64], before: &[f64]) -> Vec<f64> {
    let d: Vec<f64> = last.iter().zip(before).map(|(x, y)| x - y).collect();
    let ad = a.mul_vec(&d);
    let r: Vec<f64> = b
        .iter()
        .zip(a.mul_vec(last))
        .map(|(bi, ai)| bi - ai)
        .collect();
    let (num, den) = (crate::la::dot(&r, &ad), crate::la::dot(&ad, &ad));
    let alpha = if den > 0.0 { num / den } else { 0.0 };
    last.iter().zip(&d).map(|(x, di)| x + alpha * di).collect()
}

/// Assembles and solves one Stokes problem on `space`: the convenience path for
/// checks and one-off solves.
pub fn solve_stokes(
    space: &super::stokes::StokesSpace,
    mesh: &crate::mesh::QuadraticMesh,
    viscosity: &[f64],
    boundary: &(dyn Fn(crate::mesh::Point) -> [f64; 3] + Sync),
    body_force: Option<&(dyn Fn(crate::mesh::Point) -> [f64; 3] + Sync)>,
    kind: StokesSolverKind,
    tolerance: f64,
) -> Result<(super::stokes::StokesFields, StokesSolveStats), StokesSolveError> {
    let problem = super::stokes::StokesProblem {
        viscosity,
        boundary,
        body_force,
        stress: None,
    };
    let mut solver = StokesSolver::new(space, kind, tolerance);
    solve_with(&mut solver, space, mesh, &problem)
}

/// Assembles `problem` on `space` and solves it with `solver` (factorising anew).
fn solve_with(
    solver: &mut StokesSolver,
    space: &super::stokes::StokesSpace,
    mesh: &crate::mesh::QuadraticMesh,
    problem: &super::stokes::StokesProblem<'_>,
) -> Result<(super::stokes::StokesFields, StokesSolveStats), StokesSolveError> {
    use super::stokes::{assemble_stokes, StokesQuadrature};
    let mut a = CsrMatrix::zeros(space.pattern.clone());
    let mut b = vec![0.0; space.num_unknowns()];
    assemble_stokes(
        space,
        mesh,
        problem,
        &StokesQuadrature::default(),
        Some(&mut a),
        &mut b,
    );
    let setup = solver.update_preconditioner(space, mesh, problem.viscosity);
    let mut x = vec![0.0; space.num_unknowns()];
    let mut stats = solver.solve(space, &a, &b, &mut x, true)?;
    stats.setup_s += setup;
    Ok((space.unpack(&x, problem.boundary), stats))
}

/// An `LDLᵀ` factorisation (of this matrix or a nearby one) as a preconditioner:
/// `y = M⁻¹ x`, with the scratch lent by the solver's owner (behind a lock, as
/// [`LinearOperator`] applies through a shared reference; the Krylov methods apply
/// it from one thread, so the lock is never contended).
struct Factors<'a> {
    solver: &'a SymmetricDirectSolver,
    workspace: Mutex<&'a mut DirectWorkspace>,
}

impl<'a> Factors<'a> {
    fn new(solver: &'a SymmetricDirectSolver, workspace: &'a mut DirectWorkspace) -> Self {
        Factors {
            solver,
            workspace: Mutex::new(workspace),
        }
    }
}

impl LinearOperator for Factors<'_> {
    fn nrows(&self) -> usize {
        self.solver.num_rows()
    }

    fn ncols(&self) -> usize {
        self.solver.num_rows()
    }

    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
        let mut workspace = self.workspace.lock().unwrap_or_else(|e| e.into_inner());
        self.solver
            .apply_factor_in_place(y, &mut workspace)
            .expect("only used once factorised");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::stokes::StokesProblem;
    use crate::verification::stokes::{two_layer_box, two_layer_couette};

    /// Two-layer Couette flow (viscosities 1 and 100, interface on a mesh plane),
    /// exact in P2: single-precision factors reach the same accuracy as double
    /// ones through the double-precision FGMRES, and on a matrix that has moved
    /// on (a reused factorisation) as well.
    #[test]
    fn single_precision_factors_give_double_precision_solutions() {
        let (mesh, space) = two_layer_box();
        let mut errors = Vec::new();
        for precision in [FactorPrecision::Double, FactorPrecision::Single] {
            let mut solver = StokesSolver::new(&space, StokesSolverKind::Direct, 1e-13);
            solver.factor_precision = precision;
            for mu_high in [100.0, 120.0] {
                let mu = mesh.linear.per_subdomain([1.0, mu_high]);
                let boundary = two_layer_couette(mu_high);
                let problem = StokesProblem {
                    viscosity: &mu,
                    boundary: &boundary,
                    body_force: None,
                    stress: None,
                };
                let (fields, stats) = if mu_high == 100.0 {
                    solve_with(&mut solver, &space, &mesh, &problem).unwrap()
                } else {
                    // The second matrix reuses the first one's factors.
                    use crate::fem::stokes::{assemble_stokes, StokesQuadrature};
                    let mut a = CsrMatrix::zeros(space.pattern.clone());
                    let mut b = vec![0.0; space.num_unknowns()];
                    let q = StokesQuadrature::default();
                    assemble_stokes(&space, &mesh, &problem, &q, Some(&mut a), &mut b);
                    let mut x = vec![0.0; space.num_unknowns()];
                    let stats = solver.solve(&space, &a, &b, &mut x, false).unwrap();
                    (space.unpack(&x, boundary), stats)
                };
                assert!(stats.relative_residual <= 1e-13, "{precision:?}: {stats:?}");
                errors.push(space.max_nodal_error(&fields.velocity, boundary));
            }
            assert_eq!(solver.num_factorisations, 1, "{precision:?}");
        }
        assert!(errors.iter().all(|&e| e < 1e-10), "{errors:?}");
    }

    /// Single-precision factors that do not reach the tolerance within the
    /// iterations allowed (here one, where they need three or four) are redone in
    /// double precision, and the solution is as exact as with double factors.
    #[test]
    fn single_precision_factors_that_fall_short_are_redone_in_double() {
        let (mesh, space) = two_layer_box();
        let exact = two_layer_couette(100.0);
        let mu = mesh.linear.per_subdomain([1.0, 100.0]);
        let problem = StokesProblem {
            viscosity: &mu,
            boundary: &exact,
            body_force: None,
            stress: None,
        };
        let mut solver = StokesSolver::new(&space, StokesSolverKind::Direct, 1e-12);
        solver.factor_precision = FactorPrecision::Single;
        solver.max_fresh_iterations = 1;
        let (fields, stats) = solve_with(&mut solver, &space, &mesh, &problem).unwrap();
        assert!(stats.relative_residual <= 1e-12, "{stats:?}");
        assert_eq!(solver.num_factorisations, 2, "{stats:?}");
        assert!(space.max_nodal_error(&fields.velocity, exact) < 1e-8);
    }

    /// The amortisation rule: a matrix drifting away from its factorised one
    /// (two-layer Couette flow with the viscosity of each cell scaled by
    /// `1 + k·s_c/4`, `s_c` in [0, 1) fixed per cell, k = 0…8) costs the old
    /// factors more iterations from solve to solve; with a budget of 4 extra
    /// iterations they are renewed on the way, without one only the first
    /// factorisation is made, and every solve reaches its tolerance either way.
    #[test]
    fn worn_out_factors_are_renewed_after_their_budget_of_extra_iterations() {
        use crate::fem::stokes::{assemble_stokes, StokesQuadrature};
        let (mesh, space) = two_layer_box();
        let q = StokesQuadrature::default();
        let layers = mesh.linear.per_subdomain([1.0, 100.0]);
        let exact = two_layer_couette(100.0);
        let mut counts = Vec::new();
        for budget in [4, usize::MAX] {
            let mut solver = StokesSolver::new(&space, StokesSolverKind::Direct, 1e-10);
            solver.refactor_after_extra_iterations = budget;
            solver.max_reuse_iterations = 100;
            let mut iterations = Vec::new();
            for k in 0..9 {
                let mu: Vec<f64> = layers
                    .iter()
                    .enumerate()
                    .map(|(c, m)| {
                        let s = ((c * 2_654_435_761) % 1000) as f64 / 1000.0;
                        m * (1.0 + 0.25 * k as f64 * s)
                    })
                    .collect();
                let problem = StokesProblem {
                    viscosity: &mu,
                    boundary: &exact,
                    body_force: None,
                    stress: None,
                };
                let mut a = CsrMatrix::zeros(space.pattern.clone());
                let mut b = vec![0.0; space.num_unknowns()];
                assemble_stokes(&space, &mesh, &problem, &q, Some(&mut a), &mut b);
                let mut x = vec![0.0; space.num_unknowns()];
                let stats = solver.solve(&space, &a, &b, &mut x, false).unwrap();
                assert!(stats.relative_residual <= 1e-10, "{stats:?}");
                iterations.push(stats.iterations);
            }
            counts.push((solver.num_factorisations, iterations));
        }
        // Old factors cost more iterations as the matrix drifts.
        let kept = &counts[1].1;
        assert!(kept[8] >= kept[1] + 4, "{counts:?}");
        assert!(counts[0].0 > 1, "{counts:?}");
        assert_eq!(counts[1].0, 1, "{counts:?}");
    }
}
