//! The reference Stokes problem of `softbead bench stokes`.
//!
//! Box `[−4,4] × [−2,2] × [−4,4]`, walls `y = ±2` moving with `(±1, 0, 0)`,
//! periodic in x and z; a structured mesh of `2N × N × 2N` hexahedra cut into six
//! tetrahedra each; P2–P1 Taylor–Hood; viscosity 1, and `K` in the cells whose
//! centroid lies inside the unit sphere when a viscosity ratio is given. With
//! uniform viscosity the exact solution is Couette flow `u = (y/2, 0, 0)`, `p = 0`,
//! which P2 reproduces to round-off. Reported: dofs, assembly and solve times, the
//! nodal error against Couette flow, and the effective viscosity
//! `∫ 2μ ε(u):ε(u) dV / (γ̇² V_box)` with `γ̇ = 0.5`.

use crate::fem::functionals::dissipation;
use crate::fem::stokes::{
    assemble_stokes, PressureLevel, StokesProblem, StokesQuadrature, StokesSpace,
};
use crate::fem::stokes_solver::{
    StokesSolveError, StokesSolveStats, StokesSolver, StokesSolverKind,
};
use crate::la::CsrMatrix;
use crate::mesh::{periodic::PeriodicMap, structured::box_mesh, BoxDomain, Point, QuadraticMesh};
use std::time::Instant;

/// Shear rate of the reference problem.
pub const SHEAR_RATE: f64 = 0.5;

/// Result of one reference solve.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StokesBenchResult {
    /// `N`: cells across the gap.
    pub ny: usize,
    /// Viscosity inside the unit sphere (1 when uniform).
    pub viscosity_ratio: f64,
    /// Number of cells.
    pub num_cells: usize,
    /// Degrees of freedom counted as FEniCSx does (all P2 and P1 nodes of the
    /// non-periodic mesh, three velocity components each).
    pub dofs: usize,
    /// Unknowns in our system (periodic nodes identified, wall values eliminated).
    pub unknowns: usize,
    /// Stored entries of the saddle-point matrix.
    pub matrix_nnz: usize,
    /// Mesh and dofmap construction, seconds.
    pub setup_s: f64,
    /// Matrix and right-hand-side assembly, seconds.
    pub assembly_s: f64,
    /// Linear-solver timings.
    pub solver: StokesSolveStats,
    /// Wall-clock of the whole linear solve (analysis + set-up + iterations), seconds.
    pub solve_s: f64,
    /// The solver path taken.
    pub solver_kind: StokesSolverKind,
    /// Iterations (Krylov) or refinement steps (direct).
    pub iterations: usize,
    /// Largest nodal velocity error against Couette flow (meaningful for K = 1).
    pub couette_error: f64,
    /// `∫ 2μ ε:ε dV / (γ̇² V)`.
    pub effective_viscosity: f64,
}

/// Solves the reference problem.
pub fn run(
    ny: usize,
    viscosity_ratio: Option<f64>,
    kind: StokesSolverKind,
    tolerance: f64,
) -> Result<StokesBenchResult, StokesSolveError> {
    let t0 = Instant::now();
    let domain = BoxDomain::new(8.0, 4.0, 8.0);
    let k = viscosity_ratio.unwrap_or(1.0);
    // Tag the sphere only when its viscosity differs (a tag splits the pressure).
    let tag_sphere = viscosity_ratio.is_some();
    let inside = |p: Point| tag_sphere && p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0;
    let lin = box_mesh(domain, [2 * ny, ny, 2 * ny], inside);
    let mesh = QuadraticMesh::straight(lin);
    let periodic = PeriodicMap::new(&mesh.linear).expect("structured faces match");
    let is_wall = |x: Point| (x[1].abs() - 2.0).abs() < 1e-9;
    let space = StokesSpace::new(&mesh, &periodic, is_wall, PressureLevel::Pin);
    let viscosity = mesh.linear.per_subdomain([1.0, k]);
    let setup_s = t0.elapsed().as_secs_f64();

    let couette = |x: Point| [SHEAR_RATE * x[1], 0.0, 0.0];
    let problem = StokesProblem {
        viscosity: &viscosity,
        boundary: &couette,
        body_force: None,
        stress: None,
    };
    let t = Instant::now();
    let mut a = CsrMatrix::zeros(space.pattern.clone());
    let mut b = vec![0.0; space.num_unknowns()];
    assemble_stokes(
        &space,
        &mesh,
        &problem,
        &StokesQuadrature::default(),
        Some(&mut a),
        &mut b,
    );
    let assembly_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut solver = StokesSolver::new(&space, kind, tolerance);
    let preconditioner_s = solver.update_preconditioner(&space, &mesh, &viscosity);
    let mut x = vec![0.0; space.num_unknowns()];
    let mut stats = solver.solve(&space, &a, &b, &mut x, true)?;
    stats.setup_s += preconditioner_s;
    let solve_s = t.elapsed().as_secs_f64();

    let fields = space.unpack(&x, couette);
    let couette_error = space.max_nodal_error(&fields.velocity, couette);
    let diss = dissipation(&mesh, &space.velocity, &fields.velocity, &viscosity);
    let nodes = (4 * ny + 1) * (2 * ny + 1) * (4 * ny + 1);
    let vertices = (2 * ny + 1) * (ny + 1) * (2 * ny + 1);
    Ok(StokesBenchResult {
        ny,
        viscosity_ratio: k,
        num_cells: mesh.num_cells(),
        dofs: 3 * nodes + vertices,
        unknowns: space.num_unknowns(),
        matrix_nnz: a.nnz(),
        setup_s,
        assembly_s,
        solver: stats,
        solve_s,
        solver_kind: solver.kind(),
        iterations: stats.iterations,
        couette_error,
        effective_viscosity: diss / (SHEAR_RATE * SHEAR_RATE * domain.volume()),
    })
}
