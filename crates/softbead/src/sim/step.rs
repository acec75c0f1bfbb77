//! The simulation object: the state plus everything derived from its mesh
//! (dofmaps, patterns, symbolic factorisations), and the time step.

use super::{Liquid, Parameters, State, StokesHistory};
use crate::ale::motion::{advance_mesh, MeshMotion};
use crate::ale::remesh::MeshHealth;
use crate::analysis::shape::{shape_metrics, ShapeMetrics};
use crate::fem::element::{p2_gradient, p2_value, P2_NODES};
use crate::fem::functionals::volume;
use crate::fem::projection::Projector;
use crate::fem::stokes::{
    assemble_stokes, PressureLevel, StokesFields, StokesProblem, StokesQuadrature, StokesSpace,
};
use crate::fem::stokes_solver::{
    StokesSolveError, StokesSolveStats, StokesSolver, StokesSolverKind,
};
use crate::fem::subdomain::SubdomainSpace;
use crate::fem::transport::{SupgParameter, Transport};
use crate::la::direct::DirectError;
use crate::la::CsrMatrix;
use crate::mesh::gmsh::{Gmsh, VolumeAlgorithm};
use crate::mesh::mesher::{MeshError, Mesher};
use crate::mesh::periodic::{PeriodicError, PeriodicMap};
use crate::mesh::surface::SurfaceMesh;
use crate::mesh::{BoxDomain, Point, QuadraticMesh, Subdomain};
use crate::physics::giesekus::log_conformation_step;
use crate::physics::particle::{upper_convected_stretch, NeoHookean};
use crate::physics::spectral::{sym_exp, sym_log};
use crate::physics::tensor::{sym_min_eigenvalue, Mat3, Sym3, SYM_IDENTITY};
use rayon::prelude::*;
use std::time::Instant;

/// Why a simulation could not start or continue.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// Meshing failed.
    #[error("meshing failed: {0}")]
    Mesh(#[from] MeshError),
    /// The mesh's periodic faces do not match.
    #[error(transparent)]
    Periodic(#[from] PeriodicError),
    /// A Stokes solve failed.
    #[error("Stokes solve failed: {0}")]
    Stokes(#[from] StokesSolveError),
    /// An auxiliary linear solve (projection, transport, mesh motion) failed.
    #[error("linear solve failed: {0}")]
    Linear(#[from] DirectError),
    /// Remeshing failed.
    #[error("remeshing failed: {0}")]
    Remesh(#[from] crate::ale::remesh::RemeshError),
    /// Field transfer onto a new mesh failed.
    #[error("field transfer failed: {0}")]
    Transfer(#[from] crate::ale::transfer::TransferError),
    /// The mesh motion of the step would fold a curved cell or push a cell below
    /// the quality floor (the step is then taken on a fresh mesh).
    #[error("the mesh motion of this step would leave {what}")]
    MeshWouldFold {
        /// The worst cell after the motion.
        what: String,
    },
    /// A field became non-finite or lost positive definiteness.
    #[error("{what} at step {step} (strain {strain:.4})")]
    Breakdown {
        /// What went wrong.
        what: String,
        /// The step.
        step: u64,
        /// The strain.
        strain: f64,
    },
}

/// Seconds spent per stage, accumulated over the run.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Stokes assembly.
    pub assembly: f64,
    /// Stokes factorisation / preconditioner set-up and solve.
    pub stokes_solve: f64,
    /// Velocity-gradient projection.
    pub projection: f64,
    /// Transport and stretch of `B`.
    pub transport: f64,
    /// Mesh motion.
    pub mesh_motion: f64,
    /// Remeshing and field transfer.
    pub remesh: f64,
    /// Shape metrics and checks.
    pub diagnostics: f64,
}

impl std::ops::Sub for StageTimes {
    type Output = StageTimes;

    /// The time spent between two readings, stage by stage.
    fn sub(self, earlier: StageTimes) -> StageTimes {
        StageTimes {
            assembly: self.assembly - earlier.assembly,
            stokes_solve: self.stokes_solve - earlier.stokes_solve,
            projection: self.projection - earlier.projection,
            transport: self.transport - earlier.transport,
            mesh_motion: self.mesh_motion - earlier.mesh_motion,
            remesh: self.remesh - earlier.remesh,
            diagnostics: self.diagnostics - earlier.diagnostics,
        }
    }
}

/// What one step produced.
#[derive(Clone, Debug)]
pub struct StepReport {
    /// Shape of the particle after the step.
    pub shape: ShapeMetrics,
    /// Stokes solver statistics.
    pub stokes: StokesSolveStats,
    /// Smallest eigenvalue of `B` over the particle.
    pub min_eig_b: f64,
    /// Smallest eigenvalue of the liquid's conformation `C = e^Ψ` over the
    /// matrix (1 for a Newtonian liquid, whose `C` is `I`).
    pub min_eig_c: f64,
    /// Whether the mesh was rebuilt after this step.
    pub remeshed: bool,
}

/// Strain over which steps are split into [`STARTUP_SUBSTEPS`] sub-steps.
pub const STARTUP_STRAIN: f64 = 1.0;

/// Sub-steps per step during the start-up.
pub const STARTUP_SUBSTEPS: u32 = 4;

/// Steps between renewals of the iterative Stokes path's preconditioner (the
/// direct path renews its factors by its own rule,
/// [`StokesSolver::refactor_after_extra_iterations`]).
pub const ITERATIVE_RENEW_EVERY: u64 = 25;

/// Fraction of a fresh mesh's smallest radius ratio below which it is rebuilt
/// (when that is below `remesh_quality`).
pub const REMESH_HYSTERESIS: f64 = 0.6;

/// The successive attempts of a remesh: gmsh's volume algorithm, and factors on
/// the particle mesh size and on `min_quality`. HXT comes second: where the
/// Delaunay mesh of a thin rim fails the quality check, HXT's usually passes.
pub const REMESH_ATTEMPTS: [(VolumeAlgorithm, f64, f64); 5] = [
    (VolumeAlgorithm::Delaunay, 1.0, 1.0),
    (VolumeAlgorithm::Hxt, 1.0, 1.0),
    (VolumeAlgorithm::Delaunay, 0.9, 1.0),
    (VolumeAlgorithm::Delaunay, 1.1, 1.0),
    (VolumeAlgorithm::Hxt, 1.0, 0.2),
];

/// At a remesh, new particle vertices may lie this fraction of the particle mesh
/// size outside the old particle and still take the closest old value (the
/// surface remesh and the fold repair move the surface by much less).
const SURFACE_SLACK: f64 = 0.25;

/// Fixed data of one mesh, rebuilt after remeshing.
struct MeshData {
    /// Smallest radius ratio of the straight cells at the last remesh.
    fresh_radius_ratio: f64,
    periodic: PeriodicMap,
    interface: Vec<crate::mesh::TaggedFace>,
    stokes: StokesSpace,
    particle: SubdomainSpace,
    matrix: CsrMatrix,
    solver: StokesSolver,
    /// Projection and transport on the particle (`None` for a mesh without one).
    particle_operators: Option<FieldOperators>,
    /// The matrix subdomain's space and operators, for a viscoelastic liquid.
    liquid: Option<(SubdomainSpace, FieldOperators)>,
    motion: MeshMotion,
    viscosity: Vec<f64>,
}

/// The operators that advance a P1 field of one subdomain: the gradient
/// projection `G = Π(∇u)` and the SUPG transport.
struct FieldOperators {
    projector: Projector,
    transport: Transport,
}

impl FieldOperators {
    /// The operators of `space`, or `None` when it has no dofs.
    fn new(space: &SubdomainSpace) -> Result<Option<Self>, DirectError> {
        if space.num_dofs() == 0 {
            return Ok(None);
        }
        Ok(Some(FieldOperators {
            projector: Projector::new(space)?,
            transport: Transport::new(space)?,
        }))
    }

    /// `G = Π_P1(∇u)` on `space` for the P2 velocity `u`.
    fn project_gradient(
        &mut self,
        space: &SubdomainSpace,
        mesh: &QuadraticMesh,
        stokes: &StokesSpace,
        u: &[[f64; 3]],
    ) -> Result<Vec<Mat3>, DirectError> {
        let vdofs = &stokes.velocity;
        self.projector.update_geometry(space, mesh)?;
        let grad: Vec<[f64; 9]> = self.projector.project(space, mesh, |q| {
            let gu = p2_gradient(u, vdofs.cell(q.cell), q.p2_grad);
            std::array::from_fn(|k| gu[k / 3][k % 3])
        })?;
        Ok(grad.iter().map(unflatten).collect())
    }
}

/// A 3×3 matrix from its nine entries, row-major.
fn unflatten(v: &[f64; 9]) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| v[3 * i + j]))
}

/// The nine entries of a 3×3 matrix, row-major.
fn flatten(m: &Mat3) -> [f64; 9] {
    std::array::from_fn(|k| m[k / 3][k % 3])
}

/// `G + Gᵀ` as a symmetric tensor.
fn twice_symmetric_part(g: &Mat3) -> Sym3 {
    [
        2.0 * g[0][0],
        2.0 * g[1][1],
        2.0 * g[2][2],
        g[0][1] + g[1][0],
        g[0][2] + g[2][0],
        g[1][2] + g[2][1],
    ]
}

/// A running simulation.
pub struct Simulation {
    /// Its parameters.
    pub params: Parameters,
    /// Its state.
    pub state: State,
    /// Accumulated stage times.
    pub times: StageTimes,
    /// The last velocity and pressure (for output).
    pub fields: Option<StokesFields>,
    data: MeshData,
    quadrature: StokesQuadrature,
}

impl Simulation {
    /// Meshes the initial sphere and sets `B = I`.
    pub fn new(params: Parameters) -> Result<Self, SimulationError> {
        let height = params.height();
        let domain = BoxDomain::new(params.length_x, height, params.length_z);
        let centre = [0.0, params.initial_y * height, 0.0];
        // A mid-plane particle starts on the point-symmetric mesh unless gmsh
        // cannot make one at the quality floor (its cut plane constrains the
        // cells: at confinement 0.7 with coarse sizes a sliver can remain);
        // then, as off the mid-plane, on the unsymmetric one.
        let symmetric = if params.point_symmetric_mesh && params.initial_y == 0.0 {
            params
                .mesher()
                .point_symmetric_sphere(&domain, 1.0, &params.mesh)
                .ok()
                .map(|(lin, _)| lin)
                .filter(|lin| crate::mesh::quality::check_quality(lin, params.min_quality).is_ok())
        } else {
            None
        };
        let lin = match symmetric {
            Some(lin) => lin,
            None => {
                let surface = SurfaceMesh::sphere(centre, 1.0, params.mesh.at_particle)?;
                let lin = params.mesher().mesh(&domain, &surface, &params.mesh)?;
                crate::mesh::quality::check_quality(&lin, params.min_quality)?;
                lin
            }
        };
        let mesh = QuadraticMesh::curved(lin, move |p: Point| {
            let d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            [
                centre[0] + d[0] / n,
                centre[1] + d[1] / n,
                centre[2] + d[2] / n,
            ]
        });
        Self::with_mesh(params, mesh)
    }

    /// Starts from a given mesh with `B = I` everywhere in the particle.
    pub fn with_mesh(params: Parameters, mesh: QuadraticMesh) -> Result<Self, SimulationError> {
        let initial_volume = volume(&mesh, |c| {
            mesh.linear.cell_subdomain[c] == Subdomain::Particle
        });
        let mesh_vertices = mesh.linear.vertices.clone();
        let state = State {
            mesh,
            left_cauchy_green: Vec::new(),
            velocity_gradient: Vec::new(),
            matrix_log_conformation: Vec::new(),
            matrix_velocity_gradient: Vec::new(),
            step: 0,
            strain: 0.0,
            num_remeshes: 0,
            initial_volume,
            reference_vertices: mesh_vertices,
            fresh_relative_det_j: None,
            stokes_history: None,
        };
        let mut sim = Self::from_state(params, state)?;
        sim.state.fresh_relative_det_j =
            Some(crate::ale::remesh::mesh_health(&sim.state.mesh).min_relative_det_j);
        let n = sim.data.particle.num_dofs();
        sim.state.left_cauchy_green = vec![SYM_IDENTITY; n];
        sim.state.velocity_gradient = vec![[[0.0; 3]; 3]; n];
        if let Some((space, _)) = &sim.data.liquid {
            // C = I: Ψ = 0.
            let n = space.num_dofs();
            sim.state.matrix_log_conformation = vec![[0.0; 6]; n];
            sim.state.matrix_velocity_gradient = vec![[[0.0; 3]; 3]; n];
        }
        Ok(sim)
    }

    /// Rebuilds the derived data of a saved state.
    pub fn from_state(params: Parameters, state: State) -> Result<Self, SimulationError> {
        let data = MeshData::new(&params, &state.mesh, &state.reference_vertices)?;
        let matrix_dofs = data.liquid.as_ref().map_or(0, |(s, _)| s.num_dofs());
        if state.step > 0
            && (state.matrix_log_conformation.len() != matrix_dofs
                || state.matrix_velocity_gradient.len() != matrix_dofs)
        {
            return Err(SimulationError::Breakdown {
                what: format!(
                    "the state holds {} liquid conformation values for {matrix_dofs} matrix \
                     dofs (a checkpoint of a different liquid model?)",
                    state.matrix_log_conformation.len()
                ),
                step: state.step,
                strain: state.strain,
            });
        }
        let mut sim = Simulation {
            params,
            state,
            times: StageTimes::default(),
            fields: None,
            data,
            quadrature: StokesQuadrature::default(),
        };
        sim.rebuild_stokes_solver()?;
        Ok(sim)
    }

    /// Puts the fresh Stokes solver of a saved state where the saved one stood
    /// ([`StokesHistory`]): the matrix of the remembered geometry and step
    /// length, factorised (or its preconditioner built) anew. No-op without a
    /// history.
    fn rebuild_stokes_solver(&mut self) -> Result<(), SimulationError> {
        let Some(history) = &self.state.stokes_history else {
            return Ok(());
        };
        let mesh = &self.state.mesh;
        let unknowns = self.data.stokes.num_unknowns();
        if history.factorised_nodes.len() != mesh.num_nodes()
            || history.last_solution.len() != unknowns
            || history
                .previous_solution
                .as_ref()
                .is_some_and(|x| x.len() != unknowns)
        {
            return Err(SimulationError::Breakdown {
                what: format!(
                    "the state's Stokes history ({} nodes, {} unknowns) does not fit its mesh \
                     ({} nodes, {unknowns} unknowns)",
                    history.factorised_nodes.len(),
                    history.last_solution.len(),
                    mesh.num_nodes()
                ),
                step: self.state.step,
                strain: self.state.strain,
            });
        }
        let mut then = mesh.clone();
        for (n, p) in history.factorised_nodes.iter().enumerate() {
            *then.node_mut(n as u32) = *p;
        }
        let data = &mut self.data;
        fill_viscosity(
            &self.params,
            &then,
            history.factorised_dt,
            &mut data.viscosity,
        );
        let t = Instant::now();
        let problem = StokesProblem {
            viscosity: &data.viscosity,
            boundary: &|_| [0.0; 3],
            body_force: None,
            stress: None,
        };
        let mut rhs = vec![0.0; unknowns];
        assemble_stokes(
            &data.stokes,
            &then,
            &problem,
            &self.quadrature,
            Some(&mut data.matrix),
            &mut rhs,
        );
        self.times.assembly += t.elapsed().as_secs_f64();
        let t = Instant::now();
        match &history.solver {
            Some(memory) => {
                data.solver.rebuild(&data.stokes, &data.matrix, memory)?;
            }
            None => {
                data.solver
                    .update_preconditioner(&data.stokes, &then, &data.viscosity);
            }
        }
        self.times.stokes_solve += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Number of Stokes unknowns.
    pub fn num_unknowns(&self) -> usize {
        self.data.stokes.num_unknowns()
    }

    /// Number of Stokes dofs (including prescribed wall velocities).
    pub fn num_dofs(&self) -> usize {
        self.data.stokes.num_dofs()
    }

    /// The Stokes space of the current mesh.
    pub fn stokes_space(&self) -> &StokesSpace {
        &self.data.stokes
    }

    /// The particle P1 space of the current mesh.
    pub fn particle_space(&self) -> &SubdomainSpace {
        &self.data.particle
    }

    /// The current particle surface as six-node triangles, outward oriented.
    pub fn surface_triangles(&self) -> Vec<[Point; 6]> {
        let mesh = &self.state.mesh;
        self.data
            .interface
            .iter()
            .map(|f| mesh.face_nodes(f).map(|n| mesh.node(n)))
            .collect()
    }

    /// Shape metrics of the current particle surface.
    pub fn shape(&self) -> ShapeMetrics {
        shape_metrics(&self.surface_triangles())
    }

    /// The matrix P1 space of the current mesh (a viscoelastic liquid only).
    pub fn matrix_space(&self) -> Option<&SubdomainSpace> {
        self.data.liquid.as_ref().map(|(s, _)| s)
    }

    /// The liquid's polymer stress `G_m (C − I)` at each matrix dof (empty for a
    /// Newtonian liquid).
    pub fn matrix_stress(&self) -> Vec<Sym3> {
        match self.params.liquid.viscoelastic() {
            Some(law) => self
                .state
                .matrix_log_conformation
                .par_iter()
                .map(|psi| law.stress_from_log(psi))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The particle's extra stress `G_p (B − I)` at each particle dof.
    pub fn particle_stress(&self) -> Vec<Sym3> {
        let law = NeoHookean {
            modulus: self.params.modulus(),
        };
        self.state
            .left_cauchy_green
            .iter()
            .map(|b| law.stress(b))
            .collect()
    }

    /// Advances one time step of `params.dt`. A step that starts within the
    /// first [`STARTUP_STRAIN`] strain units is taken as [`STARTUP_SUBSTEPS`]
    /// sub-steps: the particle's fast initial deformation leaves a part of its
    /// time-discretisation error behind as a residual stress that the elastic
    /// material never forgets (the ripple of D and θ, docs/VALIDATION.md), and
    /// resolving the start-up in time shrinks it in proportion (measured: a
    /// quarter of the step cuts the ripple of D from ±0.00244 to ±0.00059 at
    /// Ca 0.1, with the steady mean unchanged to 1e-4).
    pub fn step(&mut self) -> Result<StepReport, SimulationError> {
        let dt = self.params.dt;
        let report = if self.state.strain + 0.5 * dt < STARTUP_STRAIN {
            let n = STARTUP_SUBSTEPS;
            let mut last = None;
            for k in 0..n {
                last = Some(self.advance_on_a_usable_mesh(dt / f64::from(n), k == 0)?);
            }
            last.expect("at least one sub-step")
        } else {
            self.advance_on_a_usable_mesh(dt, true)?
        };
        self.state.step += 1;
        Ok(report)
    }

    /// [`Self::advance`], on a fresh mesh if the current one would fold during
    /// the (sub-)step: at strongly curved tips a curved cell can go from a good
    /// `det J` ratio to a folded one within a single step, faster than the
    /// end-of-step trigger can see coming. If even the fresh mesh would fold, the
    /// step fails as a breakdown (a smaller step moves the mesh less).
    fn advance_on_a_usable_mesh(
        &mut self,
        dt: f64,
        may_refactor: bool,
    ) -> Result<StepReport, SimulationError> {
        match self.advance(dt, may_refactor) {
            Err(SimulationError::MeshWouldFold { what }) => {
                if crate::ale::trace_remesh() {
                    log::info!(
                        "remesh trace: step {}: remesh before the step: its motion would \
                         leave {what}",
                        self.state.step
                    );
                }
                self.remesh()?;
                let mut report = match self.advance(dt, may_refactor) {
                    Err(SimulationError::MeshWouldFold { what }) => {
                        return Err(self.breakdown(&format!(
                            "the mesh motion would leave {what}, even on a fresh mesh"
                        )))
                    }
                    r => r?,
                };
                report.remeshed = true;
                Ok(report)
            }
            r => r,
        }
    }

    /// One (sub-)step of length `dt`; the iterative Stokes path's preconditioner
    /// may be renewed (every [`ITERATIVE_RENEW_EVERY`] steps) only if
    /// `may_refactor`.
    fn advance(&mut self, dt: f64, may_refactor: bool) -> Result<StepReport, SimulationError> {
        let p = &self.params;
        let law = NeoHookean {
            modulus: p.modulus(),
        };
        let eta_e = p.modulus() * dt + p.devss_viscosity;
        let liquid_law = p.liquid.viscoelastic().copied();
        // The liquid's implicit elastic response, a viscosity G_m Δt, and its
        // DEVSS-G viscosity; both removed again at the lagged projected gradient.
        let eta_em = liquid_law.map_or(0.0, |l| l.modulus() * dt) + p.liquid_devss_viscosity();
        let mesh = &self.state.mesh;
        let data = &mut self.data;

        // 1. Stokes with the predicted particle (and polymer) stress.
        let t = Instant::now();
        let wall = p.wall_speed();
        let height = p.height();
        let boundary = move |x: Point| [wall * 2.0 * x[1] / height, 0.0, 0.0];
        let b = &self.state.left_cauchy_green;
        let g = &self.state.velocity_gradient;
        let particle = &data.particle;
        let cell_local = &particle.local_cell;
        let psi = &self.state.matrix_log_conformation;
        let g_matrix = &self.state.matrix_velocity_gradient;
        let polymer_stress: Vec<Sym3> = match &liquid_law {
            Some(l) => psi.par_iter().map(|x| l.stress_from_log(x)).collect(),
            None => Vec::new(),
        };
        let liquid_space = data.liquid.as_ref().map(|(s, _)| s);
        let explicit = |c: usize| -> Option<[Sym3; 4]> {
            let k = cell_local[c];
            if k != u32::MAX {
                let d = particle.dofmap.cell(k as usize);
                return Some(std::array::from_fn(|i| {
                    let dof = d[i] as usize;
                    let tau = law.stress(&b[dof]);
                    let sym2 = twice_symmetric_part(&g[dof]);
                    std::array::from_fn(|m| tau[m] - eta_e * sym2[m])
                }));
            }
            let space = liquid_space?;
            let k = space.local_cell[c];
            if k == u32::MAX {
                return None;
            }
            let d = space.dofmap.cell(k as usize);
            Some(std::array::from_fn(|i| {
                let dof = d[i] as usize;
                let tau = &polymer_stress[dof];
                let sym2 = twice_symmetric_part(&g_matrix[dof]);
                std::array::from_fn(|m| tau[m] - eta_em * sym2[m])
            }))
        };
        fill_viscosity(p, mesh, dt, &mut data.viscosity);
        let problem = StokesProblem {
            viscosity: &data.viscosity,
            boundary: &boundary,
            body_force: None,
            stress: Some(&explicit),
        };
        let mut rhs = vec![0.0; data.stokes.num_unknowns()];
        assemble_stokes(
            &data.stokes,
            mesh,
            &problem,
            &self.quadrature,
            Some(&mut data.matrix),
            &mut rhs,
        );
        self.times.assembly += t.elapsed().as_secs_f64();
        let t = Instant::now();
        // Factors (or a preconditioner) made for another step length (the
        // start-up's sub-steps, a retry's shorter steps) are renewed at once;
        // otherwise the iterative path renews its preconditioner every
        // `ITERATIVE_RENEW_EVERY` steps, and the direct path its factors by its
        // own rule, inside the solve.
        let history = self.state.stokes_history.take();
        let other_dt = history.as_ref().is_some_and(|h| h.factorised_dt != dt);
        let iterative = data.solver.kind() == StokesSolverKind::Iterative;
        let renew = data.solver.needs_preconditioner()
            || (iterative
                && (other_dt || (may_refactor && self.state.step % ITERATIVE_RENEW_EVERY == 0)));
        if renew {
            data.solver
                .update_preconditioner(&data.stokes, mesh, &data.viscosity);
        }
        // Start from the extrapolation of the last two steps' solutions
        // (`extrapolated_guess`), from `xⁿ` alone on a mesh's second step, and
        // from zero on its first.
        let mut x = match &history {
            Some(StokesHistory {
                last_solution: last,
                previous_solution: Some(before),
                ..
            }) => crate::fem::stokes_solver::extrapolated_guess(&data.matrix, &rhs, last, before),
            Some(h) => h.last_solution.clone(),
            None => vec![0.0; rhs.len()],
        };
        let factorisations = data.solver.num_factorisations;
        let stokes = data
            .solver
            .solve(&data.stokes, &data.matrix, &rhs, &mut x, other_dt)?;
        // Testing hook (sim::faults): no effect unless a fault plan is installed.
        super::faults::corrupt_stokes_solution(&mut x);
        let fields = data.stokes.unpack(&x, boundary);
        let renewed = renew || data.solver.num_factorisations != factorisations;
        let nodes_now = || (0..mesh.num_nodes() as u32).map(|n| mesh.node(n)).collect();
        let (factorised_nodes, factorised_dt, previous_solution) = match history {
            Some(h) if !renewed => (h.factorised_nodes, h.factorised_dt, Some(h.last_solution)),
            Some(h) => (nodes_now(), dt, Some(h.last_solution)),
            None => (nodes_now(), dt, None),
        };
        self.state.stokes_history = Some(StokesHistory {
            last_solution: x.clone(),
            previous_solution,
            solver: data.solver.memory(),
            factorised_nodes,
            factorised_dt,
        });
        self.times.stokes_solve += t.elapsed().as_secs_f64();
        if !x.iter().all(|v| v.is_finite()) {
            return Err(self.breakdown("non-finite velocity or pressure"));
        }

        // 2. G = Π(∇u) in the particle and, for a viscoelastic liquid, in the matrix.
        let t = Instant::now();
        let vdofs = &data.stokes.velocity;
        let u = &fields.velocity;
        let new_g: Vec<Mat3> = match &mut data.particle_operators {
            Some(ops) => ops.project_gradient(particle, mesh, &data.stokes, u)?,
            None => Vec::new(),
        };
        let new_g_matrix: Vec<Mat3> = match &mut data.liquid {
            Some((space, ops)) => ops.project_gradient(space, mesh, &data.stokes, u)?,
            None => Vec::new(),
        };
        self.times.projection += t.elapsed().as_secs_f64();

        // 3. Mesh velocity.
        let t = Instant::now();
        let particle_volume = volume(mesh, |c| cell_local[c] != u32::MAX);
        let mean_u = mean_particle_velocity(mesh, &data.stokes, u, cell_local, particle_volume);
        let node_dof = &data.stokes.node_dof;
        let mesh_velocity =
            data.motion
                .velocity(mesh, |n| u[node_dof[n as usize] as usize], mean_u, dt)?;
        // The moved mesh must stay usable (nothing of the state has changed yet).
        let mut moved = mesh.clone();
        advance_mesh(&mut moved, &mesh_velocity, dt);
        let health = crate::ale::remesh::mesh_health(&moved);
        if let Some(what) = unusable(&health, quality_floor(p)) {
            if crate::ale::trace_remesh() {
                if let Some(c) = health.worst_curved_cell {
                    trace_fold(mesh, &moved, &mesh_velocity, &data.motion, c, dt);
                }
            }
            return Err(SimulationError::MeshWouldFold { what });
        }
        self.times.mesh_motion += t.elapsed().as_secs_f64();

        // 4. Transport along u − u_m, then the local stretch (particle) or the
        //    local log-conformation equation (liquid).
        let t = Instant::now();
        let um = &mesh_velocity.nodes;
        let relative = |c: usize, phi: &[f64; P2_NODES]| -> [f64; 3] {
            let uu = p2_value(u, vdofs.cell(c), phi);
            let mut w = uu;
            for (k, &node) in mesh.cell_nodes[c].iter().enumerate() {
                for a in 0..3 {
                    w[a] -= phi[k] * um[node as usize][a];
                }
            }
            w
        };
        // The particle's B is transported as ln B (SUPG is not monotone: near a
        // thin, strongly stretched tip, transporting B itself can undershoot to a
        // tensor that is not positive definite; e^(ln B) always is, and the
        // stretch's congruence keeps it so).
        let new_b: Vec<Sym3> = match &mut data.particle_operators {
            Some(ops) => {
                let log_b: Vec<Sym3> = b.par_iter().map(sym_log).collect();
                let transported = ops.transport.step(
                    particle,
                    mesh,
                    dt,
                    SupgParameter::Transient,
                    &log_b,
                    relative,
                )?;
                transported
                    .par_iter()
                    .zip(&new_g)
                    .map(|(x, gg)| upper_convected_stretch(&sym_exp(x), gg, dt))
                    .collect()
            }
            None => Vec::new(),
        };
        let new_psi: Vec<Sym3> = match (&mut data.liquid, &liquid_law) {
            (Some((space, ops)), Some(l)) => {
                let transported =
                    ops.transport
                        .step(space, mesh, dt, p.liquid_supg, psi, relative)?;
                transported
                    .par_iter()
                    .zip(&new_g_matrix)
                    .map(|(x, gg)| log_conformation_step(l, x, gg, dt).0)
                    .collect()
            }
            _ => Vec::new(),
        };
        self.times.transport += t.elapsed().as_secs_f64();

        // 5. Move.
        self.state.mesh = moved;
        self.state.left_cauchy_green = new_b;
        self.state.velocity_gradient = new_g;
        self.state.matrix_log_conformation = new_psi;
        self.state.matrix_velocity_gradient = new_g_matrix;
        self.state.strain += dt;
        self.fields = Some(fields);

        let t = Instant::now();
        let min_eig_b = self
            .state
            .left_cauchy_green
            .iter()
            .map(sym_min_eigenvalue)
            .fold(f64::INFINITY, f64::min);
        if min_eig_b.is_nan() || min_eig_b <= 0.0 {
            return Err(self.breakdown(&format!(
                "B lost positive definiteness (smallest eigenvalue {min_eig_b:.3e})"
            )));
        }
        let min_eig_c = self.min_conformation_eigenvalue();
        if !min_eig_c.is_finite() || min_eig_c <= 0.0 {
            return Err(self.breakdown(&format!(
                "the liquid's conformation broke down (smallest eigenvalue of C {min_eig_c:.3e})"
            )));
        }
        let shape = self.shape();
        self.times.diagnostics += t.elapsed().as_secs_f64();
        let remeshed = self.remesh_if_needed(&health)?;
        Ok(StepReport {
            shape,
            stokes,
            min_eig_b,
            min_eig_c,
            remeshed,
        })
    }

    /// Smallest eigenvalue of the liquid's conformation `C = e^Ψ` over the
    /// matrix dofs: `exp` of the smallest eigenvalue of `Ψ` (positive by
    /// construction; NaN or 0 only if `Ψ` is not finite). 1 for a Newtonian
    /// liquid.
    pub fn min_conformation_eigenvalue(&self) -> f64 {
        if self.params.liquid.viscoelastic().is_none() {
            return 1.0;
        }
        let min_psi = self
            .state
            .matrix_log_conformation
            .iter()
            .map(|psi| {
                if psi.iter().all(|v| v.is_finite()) {
                    sym_min_eigenvalue(psi)
                } else {
                    f64::NAN
                }
            })
            .fold(f64::INFINITY, |a, v| {
                if v.is_nan() || a.is_nan() {
                    f64::NAN
                } else {
                    a.min(v)
                }
            });
        min_psi.exp()
    }

    /// Rebuilds the mesh around the current particle surface when the quality
    /// has dropped below `remesh_quality`, transferring `B` and `G`. For the
    /// straight cells the trigger is the smaller of `remesh_quality` and
    /// [`REMESH_HYSTERESIS`] times the mesh's radius ratio when it was made: a
    /// fresh mesh that starts near the threshold is not rebuilt within a few steps.
    /// The curved cells' `det J / mean det J` has the same hysteresis on its value
    /// at the last remesh (a fresh mesh against a strongly curved surface may start
    /// at 0.05–0.15, the floor of the fold repair; without it such a mesh was
    /// rebuilt at every step). The mesh is also rebuilt when the particle surface has an edge grown too
    /// long or too curved for the target size
    /// ([`crate::ale::surface_remesh::needs_remesh`]).
    ///
    /// `health` is the current mesh's ([`crate::ale::remesh::mesh_health`]), which
    /// the step has already checked to be usable for the next one.
    fn remesh_if_needed(&mut self, health: &MeshHealth) -> Result<bool, SimulationError> {
        let q = self.params.remesh_quality;
        let ratio_trigger = q.min(REMESH_HYSTERESIS * self.data.fresh_radius_ratio);
        let det_j_trigger = self
            .state
            .fresh_relative_det_j
            .map_or(q, |fresh| q.min(REMESH_HYSTERESIS * fresh));
        let cells = (!health.meets(ratio_trigger, det_j_trigger)).then_some(health);
        let surface = if cells.is_some() {
            None
        } else {
            let h = self.params.mesh.at_particle;
            crate::ale::surface_remesh::needs_remesh(&self.surface_triangles(), h)
        };
        if cells.is_none() && surface.is_none() {
            return Ok(false);
        }
        if crate::ale::trace_remesh() {
            log::info!(
                "remesh trace: step {}: cells {cells:?} (triggers: radius ratio \
                 {ratio_trigger:.4}, det J ratio {det_j_trigger:.4}), surface {surface:?}",
                self.state.step
            );
        }
        match self.remesh() {
            Ok(()) => Ok(true),
            // Every attempt failed, but the moving mesh is still usable (the step
            // checked it): keep it for the next step and try again after it (the
            // surface will have moved a little, and the mesher makes another
            // triangulation).
            Err(SimulationError::Remesh(e)) if e.is_retryable() => {
                log::warn!(
                    "remesh at step {}: every attempt failed ({e}); the current mesh is still \
                     above the quality floor, so the run goes on with it and remeshes after \
                     the next step",
                    self.state.step
                );
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// [`quality_floor`] of this simulation's parameters.
    pub fn quality_floor(&self) -> f64 {
        quality_floor(&self.params)
    }

    /// Rebuilds the mesh around the current particle surface (kept exactly) and
    /// transfers the particle fields by interpolation.
    pub fn remesh(&mut self) -> Result<(), SimulationError> {
        use crate::ale::transfer::{TransferOptions, TransferPlan};
        let t = Instant::now();
        // A remesh that fails (a sliver, a fold the repair cannot undo) is tried
        // again with HXT, then with slightly different particle sizes (another
        // triangulation), and last with a lower quality bar. A mesh that passes
        // but starts with a curved cell below `remesh_quality` (which the next
        // steps' motion may fold at once) is kept only if no later attempt does
        // better.
        let good_det_j = self.params.remesh_quality;
        let mut best: Option<(f64, crate::ale::remesh::Remeshed)> = None;
        let mut last_error = None;
        for (attempt, &(volume_algorithm, size_factor, quality_factor)) in
            REMESH_ATTEMPTS.iter().enumerate()
        {
            if quality_factor < 1.0 && best.is_some() {
                break; // the lowered bar is for when nothing else passed
            }
            let mut sizes = self.params.mesh;
            sizes.at_particle *= size_factor;
            let mesher = Gmsh {
                volume_algorithm,
                ..self.params.mesher()
            };
            let outcome = if super::faults::fires(super::faults::FaultKind::MesherFailure) {
                Err(injected_mesher_failure(&mesher))
            } else {
                crate::ale::remesh::remesh(
                    &self.state.mesh,
                    &mesher,
                    &sizes,
                    quality_factor * self.params.min_quality,
                )
            };
            let what = format!(
                "remesh at step {}: attempt {} of {} ({volume_algorithm:?}, particle size \
                 x{size_factor}, quality floor x{quality_factor})",
                self.state.step,
                attempt + 1,
                REMESH_ATTEMPTS.len()
            );
            if let Err(e) = &outcome {
                log::warn!("{what} failed: {e}");
            } else if attempt > 0 {
                log::info!("{what} succeeded");
            }
            match outcome {
                Ok(r) => {
                    let det_j = crate::ale::remesh::mesh_health(&r.mesh).min_relative_det_j;
                    if crate::ale::trace_remesh() && det_j < good_det_j {
                        log::info!(
                            "remesh trace: attempt {attempt} ({volume_algorithm:?}) starts at det J ratio {det_j:.3}"
                        );
                    }
                    if best.as_ref().is_none_or(|(b, _)| det_j > *b) {
                        best = Some((det_j, r));
                    }
                    if det_j >= good_det_j {
                        break;
                    }
                }
                Err(e) if attempt + 1 < REMESH_ATTEMPTS.len() && e.is_retryable() => {
                    last_error = Some(e);
                }
                Err(e) => {
                    last_error = Some(e);
                    break;
                }
            }
        }
        let (fresh_det_j, remeshed) = match (best, last_error) {
            (Some(best), _) => best,
            (None, Some(e)) => return Err(e.into()),
            (None, None) => return Err(crate::ale::remesh::RemeshError::NoParticleSurface.into()),
        };
        let new_mesh = remeshed.mesh;
        // A remeshed (or repaired) surface is the old one to within a small
        // fraction of the mesh size: new particle vertices just outside the old
        // particle take the closest old value.
        let domain = &self.state.mesh.linear.domain;
        let longest = domain.length_x.max(domain.height).max(domain.length_z);
        let options = TransferOptions {
            relative_tolerance: TransferOptions::default().relative_tolerance
                + SURFACE_SLACK * self.params.mesh.at_particle / longest,
            ..TransferOptions::default()
        };
        let new_periodic = PeriodicMap::new(&new_mesh.linear)?;
        let new_particle = SubdomainSpace::new(&new_mesh, &new_periodic, Subdomain::Particle);
        let plan = TransferPlan::p1(
            &self.state.mesh,
            &self.data.particle,
            &new_mesh,
            &new_particle,
            &options,
        )?;
        let b = plan.apply(&self.state.left_cauchy_green)?;
        let g_flat: Vec<[f64; 9]> = self.state.velocity_gradient.iter().map(flatten).collect();
        let g = plan.apply(&g_flat)?;
        self.state.velocity_gradient = g.iter().map(unflatten).collect();
        self.state.left_cauchy_green = b;
        if let Some((old_space, _)) = &self.data.liquid {
            // The liquid's log-conformation and gradient, by the same
            // interpolation on the matrix subdomain (interpolating Ψ keeps
            // C = e^Ψ positive definite).
            let new_space = SubdomainSpace::new(&new_mesh, &new_periodic, Subdomain::Matrix);
            let plan =
                TransferPlan::p1(&self.state.mesh, old_space, &new_mesh, &new_space, &options)?;
            self.state.matrix_log_conformation = plan.apply(&self.state.matrix_log_conformation)?;
            let g_flat: Vec<[f64; 9]> = self
                .state
                .matrix_velocity_gradient
                .iter()
                .map(flatten)
                .collect();
            self.state.matrix_velocity_gradient =
                plan.apply(&g_flat)?.iter().map(unflatten).collect();
        }
        self.state.reference_vertices = new_mesh.linear.vertices.clone();
        self.state.fresh_relative_det_j = Some(fresh_det_j);
        self.state.mesh = new_mesh;
        self.state.num_remeshes += 1;
        self.state.stokes_history = None;
        self.data = MeshData::new(
            &self.params,
            &self.state.mesh,
            &self.state.reference_vertices,
        )?;
        self.fields = None;
        self.times.remesh += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Velocity at every geometry node (from the last step; zero before it).
    pub fn node_velocity(&self) -> Vec<Point> {
        let n = self.state.mesh.num_nodes();
        match &self.fields {
            Some(f) => (0..n)
                .map(|k| f.velocity[self.data.stokes.node_dof[k] as usize])
                .collect(),
            None => vec![[0.0; 3]; n],
        }
    }

    /// Pressure at geometry node `node` seen from `subdomain` (P1: edge nodes take
    /// the mean of their end vertices); zero before the first step.
    pub fn node_pressure(&self, node: u32, subdomain: Subdomain) -> f64 {
        let Some(f) = &self.fields else { return 0.0 };
        let mesh = &self.state.mesh;
        let nv = mesh.num_vertices();
        let at = |v: u32| -> f64 {
            let key = (self.data.periodic.master_vertex(v), subdomain);
            match self.data.stokes.pressure_keys.binary_search(&key) {
                Ok(d) => f.pressure[d],
                Err(_) => 0.0,
            }
        };
        if (node as usize) < nv {
            at(node)
        } else {
            let [a, b] = mesh.edges[node as usize - nv];
            0.5 * (at(a) + at(b))
        }
    }

    /// A particle P1 field (one value per particle dof) at geometry node `node`
    /// (edge nodes: mean of the end vertices); `None` off the particle.
    pub fn particle_node_value<const N: usize>(
        &self,
        values: &[[f64; N]],
        node: u32,
    ) -> Option<[f64; N]> {
        subdomain_node_value(&self.state.mesh, &self.data.particle, values, node)
    }

    /// A matrix P1 field (one value per matrix dof, e.g. [`Self::matrix_stress`])
    /// at geometry node `node` (edge nodes: mean of the end vertices); `None`
    /// off the matrix or for a Newtonian liquid.
    pub fn matrix_node_value<const N: usize>(
        &self,
        values: &[[f64; N]],
        node: u32,
    ) -> Option<[f64; N]> {
        subdomain_node_value(&self.state.mesh, self.matrix_space()?, values, node)
    }

    /// Stokes factorisations so far on the current mesh.
    pub fn num_factorisations(&self) -> usize {
        self.data.solver.num_factorisations
    }

    fn breakdown(&self, what: &str) -> SimulationError {
        SimulationError::Breakdown {
            what: what.to_string(),
            step: self.state.step,
            strain: self.state.strain,
        }
    }
}

impl MeshData {
    fn new(
        params: &Parameters,
        mesh: &QuadraticMesh,
        reference: &[Point],
    ) -> Result<Self, SimulationError> {
        let periodic = PeriodicMap::new(&mesh.linear)?;
        let half = 0.5 * params.height();
        let tol = mesh.linear.domain.tolerance();
        let is_wall = move |x: Point| (x[1].abs() - half).abs() < tol;
        let stokes = StokesSpace::new(mesh, &periodic, is_wall, PressureLevel::Pin);
        let particle = SubdomainSpace::new(mesh, &periodic, Subdomain::Particle);
        let matrix = CsrMatrix::zeros(stokes.pattern.clone());
        let mut solver = StokesSolver::new(&stokes, params.stokes_solver, params.rtol);
        solver.factor_precision = params.factor_precision;
        let particle_operators = FieldOperators::new(&particle)?;
        let liquid = match params.liquid {
            Liquid::Newtonian => None,
            Liquid::Viscoelastic(_) => {
                let space = SubdomainSpace::new(mesh, &periodic, Subdomain::Matrix);
                FieldOperators::new(&space)?.map(|ops| (space, ops))
            }
        };
        let motion = MeshMotion::new(mesh, &periodic, reference)?;
        let viscosity = vec![1.0; mesh.num_cells()];
        let interface = mesh.interface_faces();
        let fresh_radius_ratio = crate::ale::remesh::min_radius_ratio(&mesh.linear, reference);
        Ok(MeshData {
            fresh_radius_ratio,
            periodic,
            interface,
            stokes,
            particle,
            matrix,
            solver,
            particle_operators,
            liquid,
            motion,
            viscosity,
        })
    }
}

/// The Stokes viscosity of each cell for a (sub-)step of length `dt`: the
/// particle's `G_p Δt + η_a` (its implicit elastic response plus the DEVSS
/// viscosity), the liquid's 1, or `μ_s + G_m Δt` for a viscoelastic one.
fn fill_viscosity(params: &Parameters, mesh: &QuadraticMesh, dt: f64, viscosity: &mut [f64]) {
    let particle = params.modulus() * dt + params.devss_viscosity;
    let liquid = params.liquid.viscoelastic().map_or(1.0, |l| {
        l.solvent_viscosity + l.modulus() * dt + params.liquid_devss_viscosity()
    });
    for (mu, s) in viscosity.iter_mut().zip(&mesh.linear.cell_subdomain) {
        *mu = if *s == Subdomain::Particle {
            particle
        } else {
            liquid
        };
    }
}

/// `(1/V) ∫_particle u dV`, the velocity of the particle's centroid.
fn mean_particle_velocity(
    mesh: &QuadraticMesh,
    stokes: &StokesSpace,
    u: &[[f64; 3]],
    cell_local: &[u32],
    particle_volume: f64,
) -> Point {
    use crate::fem::element::{MapAtPoint, Tabulation};
    use crate::fem::quadrature::Quadrature;
    let tab = Tabulation::new(Quadrature::tetrahedron(3));
    let mut sum = [0.0; 3];
    for (c, &k) in cell_local.iter().enumerate() {
        if k == u32::MAX {
            continue;
        }
        let x = mesh.cell_geometry(c);
        for q in 0..tab.len() {
            let w = tab.rule.weights[q] * MapAtPoint::new(&x, &tab.p2_grad[q]).det_j;
            let v = p2_value(u, stokes.velocity.cell(c), &tab.p2[q]);
            for a in 0..3 {
                sum[a] += w * v[a];
            }
        }
    }
    if particle_volume > 0.0 {
        sum.map(|s| s / particle_volume)
    } else {
        // No particle (a box of liquid, as in the rheology checks): the box stays.
        [0.0; 3]
    }
}

/// A P1 field of one subdomain (one value per dof of `space`) at geometry node
/// `node` (edge nodes: mean of the end vertices); `None` off the subdomain.
fn subdomain_node_value<const N: usize>(
    mesh: &QuadraticMesh,
    space: &SubdomainSpace,
    values: &[[f64; N]],
    node: u32,
) -> Option<[f64; N]> {
    let nv = mesh.num_vertices();
    let at = |v: u32| -> Option<[f64; N]> {
        let d = space.dof_of_vertex[v as usize];
        (d != u32::MAX).then(|| values[d as usize])
    };
    if (node as usize) < nv {
        at(node)
    } else {
        let [a, b] = mesh.edges[node as usize - nv];
        let (va, vb) = (at(a)?, at(b)?);
        Some(std::array::from_fn(|k| 0.5 * (va[k] + vb[k])))
    }
}

/// The error of a remesh attempt that the `mesher-failure` fault makes fail.
fn injected_mesher_failure(mesher: &Gmsh) -> crate::ale::remesh::RemeshError {
    crate::ale::remesh::RemeshError::Mesher(MeshError::MesherFailed {
        program: mesher.program.clone(),
        status: "injected fault (mesher-failure)".to_string(),
        output_tail: String::new(),
    })
}

/// The lowest radius ratio ever accepted: that of a fresh mesh on the last remesh
/// attempt, [`REMESH_ATTEMPTS`]' last quality factor times `min_quality`.
pub fn quality_floor(params: &Parameters) -> f64 {
    REMESH_ATTEMPTS[REMESH_ATTEMPTS.len() - 1].2 * params.min_quality
}

/// Why a mesh of health `health` may not be stepped on, if it may not: a curved
/// cell folded, or a straight cell below the quality `floor`.
fn unusable(health: &MeshHealth, floor: f64) -> Option<String> {
    let (det_j, ratio) = (health.min_relative_det_j, health.min_radius_ratio);
    if det_j.is_nan() || det_j <= 0.0 {
        return Some(format!(
            "curved cell {} folded (det J ratio {:.3})",
            health.worst_curved_cell.unwrap_or(0),
            det_j
        ));
    }
    if ratio.is_nan() || ratio < floor {
        return Some(format!(
            "cell {} at radius ratio {ratio:.2e}, below the quality floor {floor:.2e}",
            health.worst_cell.unwrap_or(0)
        ));
    }
    None
}

/// Diagnostic (with `SOFTBEAD_TRACE_REMESH`): how each of the ten nodes of the
/// curved cell `c` changes its `det J` ratio when it alone takes the step from
/// `mesh` to `moved`, with each edge node's sagitta and its move relative to its
/// vertices' mean, as a fraction of its chord.
fn trace_fold(
    mesh: &QuadraticMesh,
    moved: &QuadraticMesh,
    velocity: &crate::ale::motion::MeshVelocity,
    motion: &MeshMotion,
    c: usize,
    dt: f64,
) {
    use crate::mesh::{norm, sub, TET_EDGES};
    let samples = crate::ale::remesh::JacobianSamples::new();
    let (before, after) = (mesh.cell_geometry(c), moved.cell_geometry(c));
    let nodes = mesh.cell_nodes[c];
    let on_surface = |n: u32| motion.surface_nodes().binary_search(&n).is_ok();
    let mid = |a: Point, b: Point| -> Point { std::array::from_fn(|i| 0.5 * (a[i] + b[i])) };
    let centre = mid(mid(before[0], before[1]), mid(before[2], before[3]));
    let det_j = samples.relative_det_j(&before);
    log::info!(
        "fold trace: cell {c} at {centre:.3?}, radius ratio {:.3}, det J ratio {det_j:.3} -> {:.3}, {} surface vertices",
        crate::mesh::quality::cell_quality(mesh.linear.cell_points(c)).radius_ratio,
        samples.relative_det_j(&after),
        nodes[..4].iter().filter(|&&n| on_surface(n)).count(),
    );
    for k in 0..10 {
        let mut x = before;
        x[k] = after[k];
        let change = samples.relative_det_j(&x) - det_j;
        let v = velocity.nodes[nodes[k] as usize];
        let edge = if k >= 4 {
            let [a, b] = TET_EDGES[k - 4];
            let vm = mid(
                velocity.nodes[nodes[a] as usize],
                velocity.nodes[nodes[b] as usize],
            );
            let chord = norm(sub(before[a], before[b]));
            format!(
                ", edge {a}{b}: chord {chord:.3}, sagitta/chord {:.3}, relative move/chord {:.4}",
                norm(sub(before[k], mid(before[a], before[b]))) / chord,
                dt * norm(sub(v, vm)) / chord
            )
        } else {
            String::new()
        };
        log::info!(
            "  node {k}{}: moves {:.4}, det J ratio {change:+.3}{edge}",
            if on_surface(nodes[k]) {
                " (surface)"
            } else {
                ""
            },
            dt * norm(sub(v, velocity.box_velocity)),
        );
    }
}
