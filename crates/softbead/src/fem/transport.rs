//! Implicit SUPG transport of P1 fields on one subdomain, in the ALE frame.
//!
//! One backward-Euler step of `∂c/∂t + w·∇c = 0` (for each component of `c`;
//! `w = u − u_m` is the velocity relative to the moving mesh): find `c ∈ P1(Ω_s)`
//! with
//!
//! ```text
//!   Σ_K ∫_K (c/Δt + w·∇c) (ψ + δ_K w·∇ψ) = Σ_K ∫_K (cⁿ/Δt) (ψ + δ_K w·∇ψ)    ∀ψ,
//!   δ_K = ((2/Δt)² + (2|w|/h_K)²)^(−1/2)    (transient, [`SupgParameter::Transient`])
//!   δ_K = h_K / (2|w|)                     (steady, [`SupgParameter::Steady`])
//!   h_K = (6√2 |K|)^(1/3)
//! ```
//!
//! (streamline-upwind Petrov–Galerkin, Brooks & Hughes 1982; the transient
//! parameter is Shakib & Hughes 1991's; `h_K` is the edge of the regular
//! tetrahedron of the cell's volume). At the usual steps `2/Δt` dominates
//! `2|w|/h` (50 against 3–6 in the liquid at Δt 0.04), so the transient
//! parameter is about `Δt/2` and leaves the transport nearly plain Galerkin,
//! whose dispersive error lifts a particle off the mid-plane on an unsymmetric
//! mesh (docs/VALIDATION.md, "Mid-plane drift"); the steady parameter
//! stabilises at every `Δt`, with an artificial streamline diffusion
//! `δ|w|² = h|w|/2`. No inflow boundary condition is
//! needed where `w·n = 0`, which holds on the particle surface (it moves with the
//! material's normal velocity) and on the walls. All components share one matrix,
//! factorised once per step.

use super::assembly::{assemble, ElementBlock, SharedTarget};
use super::element::{MapAtPoint, Tabulation, BARYCENTRIC_GRAD, P2_NODES};
use super::quadrature::Quadrature;
use super::subdomain::SubdomainSpace;
use crate::la::direct::{DirectError, SparseLu};
use crate::la::CsrMatrix;
use crate::mesh::QuadraticMesh;

/// The SUPG parameter `δ_K` (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupgParameter {
    /// `((2/Δt)² + (2|w|/h)²)^(−1/2)` (Shakib & Hughes).
    #[default]
    Transient,
    /// `h/(2|w|)`, independent of `Δt` (Brooks & Hughes).
    Steady,
}

impl SupgParameter {
    /// `δ` for the step `dt`, the speed `|w|` and the cell size `h`.
    #[inline]
    pub fn delta(self, dt: f64, speed: f64, h: f64) -> f64 {
        match self {
            SupgParameter::Transient => {
                1.0 / ((2.0 / dt).powi(2) + (2.0 * speed / h).powi(2)).sqrt()
            }
            SupgParameter::Steady if speed > 0.0 => h / (2.0 * speed),
            SupgParameter::Steady => 0.0,
        }
    }

    /// The name used in config files.
    pub fn as_str(self) -> &'static str {
        match self {
            SupgParameter::Transient => "transient",
            SupgParameter::Steady => "steady",
        }
    }
}

/// Most quadrature points of the transport's rule (its maps are kept on the stack).
const MAX_POINTS: usize = 16;

/// A reusable SUPG transport solver on one subdomain.
pub struct Transport {
    matrix: CsrMatrix,
    lu: SparseLu,
    tab: Tabulation,
}

impl Transport {
    /// Analyses the pattern of `space` (once per mesh).
    pub fn new(space: &SubdomainSpace) -> Result<Self, DirectError> {
        let tab = Tabulation::new(Quadrature::tetrahedron(3));
        assert!(tab.len() <= MAX_POINTS);
        Ok(Transport {
            matrix: CsrMatrix::zeros(space.pattern.clone()),
            lu: SparseLu::analyse(space.pattern.clone())?,
            tab,
        })
    }

    /// One step of length `dt`: `old` holds `N` components per dof; `relative_velocity(cell, p2_values)`
    /// gives `w` at a quadrature point. Returns the new values.
    #[allow(clippy::too_many_arguments)]
    pub fn step<const N: usize>(
        &mut self,
        space: &SubdomainSpace,
        mesh: &QuadraticMesh,
        dt: f64,
        parameter: SupgParameter,
        old: &[[f64; N]],
        relative_velocity: impl Fn(usize, &[f64; P2_NODES]) -> [f64; 3] + Sync,
    ) -> Result<Vec<[f64; N]>, DirectError> {
        let n = space.num_dofs();
        assert_eq!(old.len(), n);
        let mut rhs = vec![0.0; N * n];
        self.matrix.fill_zero();
        {
            let tab = &self.tab;
            let target = SharedTarget::new(Some(&mut self.matrix), Some(&mut rhs));
            let kernel = |k: usize, local: &mut ElementBlock<4, N>| {
                let c = space.cells[k] as usize;
                let x = mesh.cell_geometry(c);
                let d = space.dofmap.cell(k);
                local.dofs.copy_from_slice(d);
                // Cell size from its volume.
                let mut volume = 0.0;
                let mut maps = [MapAtPoint {
                    det_j: 0.0,
                    inv_j: [[0.0; 3]; 3],
                }; MAX_POINTS];
                let maps = &mut maps[..tab.len()];
                for (q, map) in maps.iter_mut().enumerate() {
                    *map = MapAtPoint::new(&x, &tab.p2_grad[q]);
                }
                for (q, map) in maps.iter().enumerate() {
                    volume += tab.rule.weights[q] * map.det_j;
                }
                let h = (6.0 * std::f64::consts::SQRT_2 * volume).cbrt();
                let (a, b) = (&mut local.matrix, &mut local.vector);
                for (q, map) in maps.iter().enumerate() {
                    let w_q = tab.rule.weights[q] * map.det_j;
                    let psi = &tab.p1[q];
                    let grad: [[f64; 3]; 4] =
                        std::array::from_fn(|i| map.gradient(BARYCENTRIC_GRAD[i]));
                    let w = relative_velocity(c, &tab.p2[q]);
                    let speed = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                    let delta = parameter.delta(dt, speed, h);
                    let w_grad: [f64; 4] = std::array::from_fn(|i| {
                        w[0] * grad[i][0] + w[1] * grad[i][1] + w[2] * grad[i][2]
                    });
                    let mut c_old = [0.0; N];
                    for j in 0..4 {
                        for m in 0..N {
                            c_old[m] += psi[j] * old[d[j] as usize][m];
                        }
                    }
                    for i in 0..4 {
                        let test = psi[i] + delta * w_grad[i];
                        for j in 0..4 {
                            a[i][j] += w_q * (psi[j] / dt + w_grad[j]) * test;
                        }
                        for m in 0..N {
                            b[i][m] += w_q * c_old[m] / dt * test;
                        }
                    }
                }
            };
            assemble(&space.colouring, Default::default, kernel, |_, local| {
                local.scatter_matrix(&target);
                local.scatter_vector(&target, n);
            });
        }
        self.lu.factorize(&self.matrix)?;
        self.lu.solve_in_place(&mut rhs, N)?;
        Ok((0..n)
            .map(|i| std::array::from_fn(|m| rhs[m * n + i]))
            .collect())
    }
}
