//! Checks of the particle model through the full time-dependent code.
//!
//! Homogeneous start-up of shear: a box filled with particle material between the
//! moving walls deforms homogeneously; the neo-Hookean law gives exactly
//! `τ_xy = G_p γ`, `N1 = τ_xx − τ_yy = G_p γ²`, `N2 = τ_yy − τ_zz = 0`.

use super::Check;
use crate::mesh::{structured::box_mesh, BoxDomain, QuadraticMesh};
use crate::sim::{Parameters, Simulation};

/// Start-up of shear of the particle material (Ca = 0.5, Δt = 0.05, 40 steps).
pub fn homogeneous_startup() -> Vec<Check> {
    let params = Parameters {
        capillary: 0.5,
        dt: 0.05,
        confinement: 0.5,
        ..Parameters::default()
    };
    let domain = BoxDomain::new(4.0, params.height(), 4.0);
    let mesh = QuadraticMesh::straight(box_mesh(domain, [3, 3, 3], |_| true));
    let mut sim = match Simulation::with_mesh(params.clone(), mesh) {
        Ok(s) => s,
        Err(e) => return vec![super::stokes::failed("particle-startup/run", e)],
    };
    for _ in 0..40 {
        if let Err(e) = sim.step() {
            return vec![super::stokes::failed("particle-startup/run", e)];
        }
    }
    let gamma = sim.state.strain;
    let gp = params.modulus();
    let (mut e_shear, mut e_n1, mut e_n2) = (0.0f64, 0.0f64, 0.0f64);
    for tau in sim.particle_stress() {
        e_shear = e_shear.max((tau[3] / (gp * gamma) - 1.0).abs());
        e_n1 = e_n1.max(((tau[0] - tau[1]) / (gp * gamma * gamma) - 1.0).abs());
        e_n2 = e_n2.max((tau[1] - tau[2]).abs() / (gp * gamma * gamma));
    }
    let detail = format!("strain {gamma:.2}, G_p = {gp}");
    vec![
        Check::below("particle-startup/shear-stress-rel-error", e_shear, 1e-9)
            .with_detail(detail.clone()),
        Check::below("particle-startup/N1-rel-error", e_n1, 1e-9).with_detail(detail.clone()),
        Check::below("particle-startup/N2-over-N1", e_n2, 1e-9).with_detail(detail),
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn homogeneous_startup_passes() {
        for c in super::homogeneous_startup() {
            assert!(c.passed, "{c:?}");
        }
    }
}
