//! The time-dependent simulation: its parameters, its serialisable state, and one
//! time step.
//!
//! Dimensionless units: lengths in the particle radius R, time in 1/γ̇, stresses
//! in η_m γ̇. The walls at `y = ±H/2` (`H = 2/confinement`) move with `±H/2`, so the
//! undisturbed shear rate is 1; the particle's modulus is `G_p = 1/Ca`.
//!
//! One step from `tⁿ` to `tⁿ⁺¹ = tⁿ + Δt` (first order, Lie splitting):
//!
//! 1. **Stokes** on the current mesh. In the particle the momentum balance uses
//!    the predicted stress `τⁿ + η_e (2D(uⁿ⁺¹) − Gⁿ − Gⁿᵀ)` with `η_e = G_p Δt + η_a`:
//!    the implicit part is the elastic response to the step's deformation (a
//!    viscosity `G_p Δt`, so Δt is not bounded by Ca), the explicit part removes it
//!    again at the lagged velocity gradient `Gⁿ` (DEVSS-G), so that the scheme is
//!    consistent whenever the flow is steady. `η_a ≥ 0` is an optional extra
//!    DEVSS viscosity.
//! 2. **Gradient projection** `Gⁿ⁺¹ = Π_P1(∇uⁿ⁺¹)` in the particle.
//! 3. **Mesh velocity** (see [`crate::ale::motion`]).
//! 4. **Transport** of `B` along `uⁿ⁺¹ − u_m` (SUPG, implicit), then the local
//!    **stretch** `B ← F B Fᵀ`, `F = cay(Δt Gⁿ⁺¹ᵀ)` ([`crate::physics::particle`]).
//! 5. **Move** the mesh and translate the box; remesh when the quality drops.
//!
//! A viscoelastic liquid ([`Liquid::Viscoelastic`], [`crate::physics::giesekus`])
//! is treated like the particle, on the matrix subdomain: in step 1 its cells
//! carry the viscosity `μ_m + η_e,m`, `η_e,m = G_m Δt`, and the explicit stress
//! `τ_mⁿ − η_e,m (Gⁿ + Gⁿᵀ)` (so a liquid without solvent, UCM, still has an
//! elliptic momentum equation, and Δt is not bounded by the polymer's
//! stiffness); step 2 projects `G` on the matrix too; step 4 transports the
//! log-conformation `Ψ` along `u − u_m` with the same SUPG operator and then
//! integrates the local Fattal–Kupferman equation with `Gⁿ⁺¹` held constant.
//!
//! The files: `simulation.rs` (the [`Simulation`] object and how it is made,
//! from a mesh or a saved state), `mesh_data.rs` (what is derived from one
//! mesh and rebuilt at a remesh), `step.rs` (the step, its stages as
//! methods), `remesh.rs` (when and how the mesh is rebuilt, the fields
//! transferred), `output.rs` (spaces, shape, stresses and nodal values for
//! the writers), `trace.rs` (a diagnostic of the remesh trace), [`safety`]
//! (the checks and retries of every step) and [`faults`] (fault injection).

pub mod faults;
mod mesh_data;
mod output;
mod remesh;
pub mod safety;
mod simulation;
mod step;
mod trace;

pub use remesh::{quality_floor, REMESH_ATTEMPTS, REMESH_HYSTERESIS};
pub use safety::{Cause, Recovery, SafeStep, SafetyPolicy, StepFailure};
pub use simulation::{Simulation, SimulationError, StageTimes, StepReport};
pub use step::{ITERATIVE_RENEW_EVERY, STARTUP_STRAIN, STARTUP_SUBSTEPS};

use crate::fem::stokes_solver::{SolverMemory, StokesSolverKind};
use crate::fem::transport::SupgParameter;
use crate::la::direct::FactorPrecision;
use crate::mesh::gmsh::Gmsh;
use crate::mesh::mesher::MeshSizes;
use crate::mesh::{Point, QuadraticMesh};
use crate::physics::giesekus::Giesekus;
use crate::tensor::{Mat3, Sym3};

/// The suspending liquid.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Liquid {
    /// Newtonian with unit viscosity.
    Newtonian,
    /// Giesekus (Oldroyd-B for mobility 0, UCM also without solvent), zero-shear
    /// viscosity 1; its conformation lives on the matrix subdomain.
    Viscoelastic(Giesekus),
}

impl Liquid {
    /// The viscoelastic law, if any.
    pub fn viscoelastic(&self) -> Option<&Giesekus> {
        match self {
            Liquid::Newtonian => None,
            Liquid::Viscoelastic(law) => Some(law),
        }
    }
}

/// Everything that defines a run (physics and numerics).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Parameters {
    /// Confinement ratio `2R/H`, in (0, 1).
    pub confinement: f64,
    /// Periodic box length along the flow, `Lx/R`.
    pub length_x: f64,
    /// Periodic box length along the vorticity, `Lz/R`.
    pub length_z: f64,
    /// Elastic capillary number `Ca = η_m γ̇ / G_p`.
    pub capillary: f64,
    /// Initial centre height above the mid-plane, as a fraction of `H`.
    pub initial_y: f64,
    /// The liquid.
    pub liquid: Liquid,
    /// Time step, in strain units.
    pub dt: f64,
    /// Extra DEVSS-G viscosity `η_a` in the particle (units of `η_m`).
    pub devss_viscosity: f64,
    /// The SUPG parameter of the liquid's conformation transport (transient in
    /// checkpoints written before the choice existed; the particle's `B` is
    /// always transported with the transient one).
    #[serde(default)]
    pub liquid_supg: SupgParameter,
    /// The least viscosity `c` the liquid's momentum balance takes implicitly:
    /// below it (a solvent fraction under `c`, UCM) a DEVSS-G viscosity
    /// `η_a = c − μ_m` is added and removed again at the lagged projected
    /// gradient, which keeps the explicit coupling of the polymer stress
    /// stable (0 in checkpoints written before the choice existed).
    #[serde(default)]
    pub liquid_implicit_viscosity: f64,
    /// Target mesh sizes.
    pub mesh: MeshSizes,
    /// Whether a particle that starts on the mid-plane gets an initial mesh that
    /// is point-symmetric about its centre ([`crate::mesh::symmetric`]), so
    /// that it cannot drift off the mid-plane (false in checkpoints written
    /// before the choice existed; it only matters at the start).
    #[serde(default)]
    pub point_symmetric_mesh: bool,
    /// The mesher's random seed (gmsh's `Mesh.RandomSeed`; 1 in checkpoints
    /// written before the choice existed): another seed, another mesh of the
    /// same sizes.
    #[serde(default = "default_mesh_seed")]
    pub mesh_seed: u32,
    /// Radius ratio below which the mesh is rebuilt.
    pub remesh_quality: f64,
    /// Radius ratio below which a new mesh is refused.
    pub min_quality: f64,
    /// Linear solver of the Stokes systems.
    pub stokes_solver: StokesSolverKind,
    /// Precision of the direct Stokes solver's factors (double in checkpoints
    /// written before the choice existed).
    #[serde(default)]
    pub factor_precision: FactorPrecision,
    /// Relative residual of the Stokes solves.
    pub rtol: f64,
}

fn default_mesh_seed() -> u32 {
    1
}

impl Parameters {
    /// The mesher these parameters ask for.
    pub fn mesher(&self) -> Gmsh {
        Gmsh {
            random_seed: self.mesh_seed,
            ..Gmsh::default()
        }
    }

    /// Wall separation `H = 2/confinement`.
    pub fn height(&self) -> f64 {
        2.0 / self.confinement
    }

    /// Wall speed `u_w = H/2` (so the shear rate is 1).
    pub fn wall_speed(&self) -> f64 {
        0.5 * self.height()
    }

    /// The liquid's DEVSS-G viscosity `η_a = max(0, c − μ_m)` (field doc of
    /// `liquid_implicit_viscosity`); 0 for a Newtonian liquid.
    pub fn liquid_devss_viscosity(&self) -> f64 {
        self.liquid.viscoelastic().map_or(0.0, |l| {
            (self.liquid_implicit_viscosity - l.solvent_viscosity).max(0.0)
        })
    }

    /// Particle modulus `G_p = 1/Ca`.
    pub fn modulus(&self) -> f64 {
        1.0 / self.capillary
    }
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            confinement: 0.5,
            length_x: 8.0,
            length_z: 8.0,
            capillary: 0.1,
            initial_y: 0.0,
            liquid: Liquid::Newtonian,
            dt: 0.04,
            devss_viscosity: 0.0,
            liquid_supg: SupgParameter::Transient,
            liquid_implicit_viscosity: 0.5,
            mesh: MeshSizes {
                at_particle: 0.2,
                far: 0.8,
                grading_distance: 2.0,
            },
            point_symmetric_mesh: true,
            mesh_seed: 1,
            remesh_quality: 0.15,
            min_quality: 0.05,
            stokes_solver: StokesSolverKind::Auto,
            factor_precision: FactorPrecision::Single,
            rtol: 1e-7,
        }
    }
}

/// The evolving state: all a checkpoint needs to continue bit for bit.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct State {
    /// The current mesh (topology, P2 geometry, box position).
    pub mesh: QuadraticMesh,
    /// Left Cauchy–Green tensor `B` at each particle P1 dof.
    pub left_cauchy_green: Vec<Sym3>,
    /// Lagged velocity-gradient projection `G` at each particle P1 dof.
    pub velocity_gradient: Vec<Mat3>,
    /// Log-conformation `Ψ = ln C` of a viscoelastic liquid at each matrix P1
    /// dof (empty for a Newtonian liquid).
    #[serde(default)]
    pub matrix_log_conformation: Vec<Sym3>,
    /// Lagged velocity-gradient projection `G` at each matrix P1 dof (empty for
    /// a Newtonian liquid).
    #[serde(default)]
    pub matrix_velocity_gradient: Vec<Mat3>,
    /// Steps taken.
    pub step: u64,
    /// Strain `γ̇t`.
    pub strain: f64,
    /// Remeshes so far.
    pub num_remeshes: u64,
    /// Particle volume at `t = 0`.
    pub initial_volume: f64,
    /// Vertex positions at the last remesh (the mesh-motion operator's geometry).
    pub reference_vertices: Vec<Point>,
    /// Smallest `det J / mean det J` of the curved cells at the last remesh (the
    /// remesh trigger's hysteresis; `None` in checkpoints written before it was
    /// kept, which then use `mesh.remesh_quality` alone).
    #[serde(default)]
    pub fresh_relative_det_j: Option<f64>,
    /// What the Stokes solver carries from step to step on the current mesh
    /// (`None` at the start, after a remesh, and in checkpoints written before
    /// it was kept: the next solve then starts afresh).
    #[serde(default)]
    pub stokes_history: Option<StokesHistory>,
}

/// The Stokes solver's past on the current mesh: the last solutions (the next
/// step's initial guess) and the geometry and step length its factors were made
/// from, so that a simulation rebuilt from a saved state
/// ([`Simulation::from_state`]) refactorises the same matrix and goes on bit
/// for bit, whichever step it was saved at.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StokesHistory {
    /// The last solution.
    pub last_solution: Vec<f64>,
    /// The one before it.
    pub previous_solution: Option<Vec<f64>>,
    /// The direct solver's counts and precision (`None` for the iterative path).
    pub solver: Option<SolverMemory>,
    /// Positions of the geometry nodes (vertices, then edge nodes) when the
    /// factors or the preconditioner were made.
    pub factorised_nodes: Vec<Point>,
    /// The (sub-)step length then (the particle's viscosity is `G_p Δt + η_a`).
    pub factorised_dt: f64,
}
