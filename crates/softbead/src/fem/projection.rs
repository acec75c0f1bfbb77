//! L2 projection onto the P1 space of one subdomain.
//!
//! Find `g ∈ P1(Ω_s)` with `∫ g ψ = ∫ f ψ` for every P1 basis function `ψ` of the
//! subdomain, for an integrand `f` evaluated at quadrature points (e.g. the
//! velocity gradient `∇u`: the DEVSS-G projection `G`, continuous inside each
//! subdomain, while `∇u` of a P2 velocity jumps across cell faces). The
//! consistent mass matrix is factorised once per geometry.

use super::assembly::{assemble, ElementBlock, SharedTarget};
use super::element::{map_point, MapAtPoint, Tabulation, P2_NODES};
use super::quadrature::Quadrature;
use super::subdomain::SubdomainSpace;
use crate::la::direct::{DirectError, DirectWorkspace, SymmetricDirectSolver};
use crate::la::CsrMatrix;
use crate::mesh::{Point, QuadraticMesh};

/// Data at one quadrature point handed to a projection integrand.
pub struct PointData<'a> {
    /// Mesh cell.
    pub cell: usize,
    /// Physical position.
    pub x: Point,
    /// P2 basis values.
    pub p2: &'a [f64; P2_NODES],
    /// P2 basis physical gradients.
    pub p2_grad: &'a [[f64; 3]; P2_NODES],
}

/// A reusable projector onto one subdomain's P1 space.
pub struct Projector {
    mass: CsrMatrix,
    solver: SymmetricDirectSolver,
    /// The solves' scratch.
    workspace: DirectWorkspace,
    affine: Tabulation,
    curved: Tabulation,
}

impl Projector {
    /// Analyses the mass-matrix pattern of `space` (once per mesh).
    pub fn new(space: &SubdomainSpace) -> Result<Self, DirectError> {
        let solver =
            SymmetricDirectSolver::analyse(space.pattern.clone(), vec![1; space.num_dofs()])?;
        Ok(Projector {
            mass: CsrMatrix::zeros(space.pattern.clone()),
            solver,
            workspace: DirectWorkspace::new(),
            affine: Tabulation::new(Quadrature::tetrahedron(2)),
            curved: Tabulation::new(Quadrature::tetrahedron(5)),
        })
    }

    /// Assembles and factorises the mass matrix for the current geometry.
    pub fn update_geometry(
        &mut self,
        space: &SubdomainSpace,
        mesh: &QuadraticMesh,
    ) -> Result<(), DirectError> {
        self.mass.fill_zero();
        {
            let target = SharedTarget::new(Some(&mut self.mass), None);
            let (affine, curved) = (&self.affine, &self.curved);
            let kernel = |k: usize, local: &mut ElementBlock<4, 0>| {
                let c = space.cells[k] as usize;
                let x = mesh.cell_geometry(c);
                let tab = if mesh.is_affine(c) { affine } else { curved };
                local.dofs.copy_from_slice(space.dofmap.cell(k));
                for q in 0..tab.len() {
                    let w = tab.rule.weights[q] * MapAtPoint::new(&x, &tab.p2_grad[q]).det_j;
                    let psi = &tab.p1[q];
                    for i in 0..4 {
                        for j in 0..4 {
                            local.matrix[i][j] += w * psi[i] * psi[j];
                        }
                    }
                }
            };
            assemble(&space.colouring, Default::default, kernel, |_, local| {
                local.scatter_matrix(&target)
            });
        }
        self.solver.tolerance = 1e-13;
        self.solver.factorize(&self.mass)
    }

    /// Projects the `N`-component integrand `f` (called at every quadrature point
    /// of every subdomain cell); returns `N` values per dof.
    pub fn project<const N: usize>(
        &mut self,
        space: &SubdomainSpace,
        mesh: &QuadraticMesh,
        f: impl Fn(&PointData<'_>) -> [f64; N] + Sync,
    ) -> Result<Vec<[f64; N]>, DirectError> {
        let n = space.num_dofs();
        let mut rhs = vec![0.0; N * n]; // component-major
        {
            let target = SharedTarget::new(None, Some(&mut rhs));
            let tab = &self.curved;
            let kernel = |k: usize, local: &mut ElementBlock<4, N>| {
                let c = space.cells[k] as usize;
                let x = mesh.cell_geometry(c);
                local.dofs.copy_from_slice(space.dofmap.cell(k));
                let mut grads = [[0.0; 3]; P2_NODES];
                for q in 0..tab.len() {
                    let map = MapAtPoint::new(&x, &tab.p2_grad[q]);
                    for (g, rg) in grads.iter_mut().zip(&tab.p2_grad[q]) {
                        *g = map.gradient(*rg);
                    }
                    let w = tab.rule.weights[q] * map.det_j;
                    let data = PointData {
                        cell: c,
                        x: map_point(&x, &tab.p2[q]),
                        p2: &tab.p2[q],
                        p2_grad: &grads,
                    };
                    let v = f(&data);
                    for i in 0..4 {
                        for m in 0..N {
                            local.vector[i][m] += w * tab.p1[q][i] * v[m];
                        }
                    }
                }
            };
            assemble(&space.colouring, Default::default, kernel, |_, local| {
                local.scatter_vector(&target, n)
            });
        }
        let mut out = vec![[0.0; N]; n];
        let mut x = vec![0.0; n];
        for m in 0..N {
            self.solver.solve_into(
                &self.mass,
                &rhs[m * n..(m + 1) * n],
                &mut x,
                &mut self.workspace,
            )?;
            for (o, v) in out.iter_mut().zip(&x) {
                o[m] = *v;
            }
        }
        Ok(out)
    }
}
