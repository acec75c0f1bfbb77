//! What a simulation derives from one mesh and rebuilds at a remesh: the
//! periodic map, the Stokes space, matrix and solver, the subdomains' P1
//! spaces with their projection and transport operators, the mesh motion;
//! and the per-cell viscosity of a step.

use super::{Liquid, Parameters};
use crate::ale::motion::MeshMotion;
use crate::fem::element::p2_gradient;
use crate::fem::projection::Projector;
use crate::fem::stokes::{PressureLevel, StokesSpace};
use crate::fem::stokes_solver::StokesSolver;
use crate::fem::subdomain::SubdomainSpace;
use crate::fem::transport::Transport;
use crate::la::direct::DirectError;
use crate::la::CsrMatrix;
use crate::mesh::periodic::PeriodicMap;
use crate::mesh::{Point, QuadraticMesh, Subdomain};
use crate::tensor::{Mat3, Sym3};

use super::simulation::SimulationError;

/// Fixed data of one mesh, rebuilt after remeshing.
pub(super) struct MeshData {
    /// Smallest radius ratio of the straight cells at the last remesh.
    pub(super) fresh_radius_ratio: f64,
    /// The periodic identification of the box faces.
    pub(super) periodic: PeriodicMap,
    /// The faces between particle and matrix cells (the particle surface).
    pub(super) interface: Vec<crate::mesh::TaggedFace>,
    /// The Taylor–Hood velocity–pressure space.
    pub(super) stokes: StokesSpace,
    /// The particle's P1 space (of `B` and `G`).
    pub(super) particle: SubdomainSpace,
    /// The Stokes matrix of the last assembly.
    pub(super) matrix: CsrMatrix,
    /// The Stokes solver with its factors or preconditioner.
    pub(super) solver: StokesSolver,
    /// Projection and transport on the particle (`None` for a mesh without one).
    pub(super) particle_operators: Option<FieldOperators>,
    /// The matrix subdomain's space and operators, for a viscoelastic liquid.
    pub(super) liquid: Option<(SubdomainSpace, FieldOperators)>,
    /// The mesh-motion operator (factorised once per mesh).
    pub(super) motion: MeshMotion,
    /// The Stokes viscosity of each cell for the current step length.
    pub(super) viscosity: Vec<f64>,
}

/// The operators that advance a P1 field of one subdomain: the gradient
/// projection `G = Π(∇u)` and the SUPG transport.
pub(super) struct FieldOperators {
    /// The consistent-mass projection onto P1.
    pub(super) projector: Projector,
    /// The SUPG transport operator.
    pub(super) transport: Transport,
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
    pub(super) fn project_gradient(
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
pub(super) fn unflatten(v: &[f64; 9]) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| v[3 * i + j]))
}

/// The nine entries of a 3×3 matrix, row-major.
pub(super) fn flatten(m: &Mat3) -> [f64; 9] {
    std::array::from_fn(|k| m[k / 3][k % 3])
}

/// `G + Gᵀ` as a symmetric tensor.
pub(super) fn twice_symmetric_part(g: &Mat3) -> Sym3 {
    [
        2.0 * g[0][0],
        2.0 * g[1][1],
        2.0 * g[2][2],
        g[0][1] + g[1][0],
        g[0][2] + g[2][0],
        g[1][2] + g[2][1],
    ]
}

impl MeshData {
    /// The data of `mesh`, whose mesh motion is built on the geometry
    /// `reference` (the vertices at the last remesh).
    pub(super) fn new(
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
pub(super) fn fill_viscosity(
    params: &Parameters,
    mesh: &QuadraticMesh,
    dt: f64,
    viscosity: &mut [f64],
) {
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
