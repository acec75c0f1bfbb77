//! Rheology of the viscoelastic liquid through the full time-dependent code.
//!
//! A box of liquid without a particle between the moving walls is sheared
//! homogeneously (`u = (y, 0, 0)`, rate 1): the stress is uniform, the flow is
//! exact on any mesh, and every step goes through the production path (Stokes
//! with the predicted polymer stress, gradient projection, SUPG transport of
//! `Ψ = ln C`, the local Fattal–Kupferman equation). The polymer stress
//! `τ = G_m (C − I)` at the matrix dofs is compared with
//!
//! - **steady shear**: the closed form of Bird, Armstrong & Hassager
//!   (docs/THEORY.md §2.5, [`steady_shear_closed_form`]) for `η/η_p`, `Ψ1/(η_p λ)`,
//!   `Ψ2/(η_p λ)`, after `15 λ` (perturbations decay at least as `e^{−t/λ}`);
//!   the time step is `λ/8` within [0.05, 0.5] — a one-step method keeps the
//!   steady state exact at any `Δt`, so only the cost depends on it;
//! - **start-up of shear** (Giesekus, α = 0.2): an independent RK4 integration
//!   of the homogeneous ODEs in the conformation itself,
//!   `Ċ = L C + C Lᵀ − ((C − I) + α (C − I)²)/λ`, with steps of at most 1e-4,
//!   sampled at the simulation's times; error = largest deviation over the
//!   history divided by the largest value of the reference history; the run
//!   uses the default `Δt` (0.04, with the start-up sub-steps of
//!   [`crate::sim::STARTUP_STRAIN`]);
//! - **UCM start-up**: `τ_xy = η_p (1 − e^{−t/λ})`,
//!   `N1 = 2 η_p λ (1 − (1 + t/λ) e^{−t/λ})`, same error measure.

use super::Check;
use crate::mesh::{structured::box_mesh, BoxDomain, QuadraticMesh};
use crate::physics::giesekus::{steady_shear_closed_form, Giesekus};
use crate::sim::{Liquid, Parameters, Simulation, SimulationError};
use crate::tensor::{mat_mul, sym_to_mat, Mat3, Sym3};

/// The (α, Wi) grid of the steady-shear checks.
pub const STEADY_CASES: [(f64, f64); 9] = [
    (0.1, 0.1),
    (0.1, 1.0),
    (0.1, 5.0),
    (0.2, 0.1),
    (0.2, 1.0),
    (0.2, 5.0),
    (0.5, 0.1),
    (0.5, 1.0),
    (0.5, 5.0),
];

/// Tolerance of the steady-shear checks (relative).
pub const STEADY_TOLERANCE: f64 = 5e-3;

/// Tolerance of the start-up checks (relative to the peak of the history).
pub const STARTUP_TOLERANCE: f64 = 1e-2;

/// A box of liquid (no particle) sheared at rate 1, time step `dt`.
fn liquid_box(law: Giesekus, dt: f64) -> Result<Simulation, SimulationError> {
    let params = Parameters {
        liquid: Liquid::Viscoelastic(law),
        dt,
        confinement: 0.5,
        ..Parameters::default()
    };
    let domain = BoxDomain::new(4.0, params.height(), 4.0);
    let mesh = QuadraticMesh::straight(box_mesh(domain, [2, 2, 2], |_| false));
    Simulation::with_mesh(params, mesh)
}

/// The polymer stress of the box: the dof mean and the largest deviation
/// from it (homogeneity, relative to the largest mean component).
fn box_stress(sim: &Simulation) -> (Sym3, f64) {
    let stress = sim.matrix_stress();
    let n = stress.len().max(1) as f64;
    let mean: Sym3 = std::array::from_fn(|k| stress.iter().map(|t| t[k]).sum::<f64>() / n);
    let scale = mean.iter().fold(1e-300f64, |a, v| a.max(v.abs()));
    let spread = stress
        .iter()
        .flat_map(|t| (0..6).map(move |k| (t[k] - mean[k]).abs()))
        .fold(0.0, f64::max);
    (mean, spread / scale)
}

/// Steady simple shear against the closed form for every case in
/// [`STEADY_CASES`] (solvent fraction 0.5).
pub fn steady_shear() -> Vec<Check> {
    let mut checks = Vec::new();
    for (alpha, wi) in STEADY_CASES {
        let name = format!("giesekus-steady/a{alpha}-wi{wi}");
        let law = Giesekus::new(wi, alpha, 0.5);
        let dt = (wi / 8.0).clamp(0.05, 0.5);
        let steps = (15.0 * wi / dt).ceil() as usize;
        let mut sim = match liquid_box(law, dt) {
            Ok(s) => s,
            Err(e) => {
                checks.push(super::stokes::failed(&format!("{name}/run"), e));
                continue;
            }
        };
        if let Some(e) = (0..steps).find_map(|_| sim.step().err()) {
            checks.push(super::stokes::failed(&format!("{name}/run"), e));
            continue;
        }
        let (tau, spread) = box_stress(&sim);
        let eta_p = law.polymer_viscosity();
        let [eta, psi1, psi2] = steady_shear_closed_form(alpha, wi);
        let detail = format!(
            "dt {dt}, strain {:.1}, {steps} steps, stress spread over dofs {spread:.1e}",
            sim.state.strain
        );
        checks.push(
            Check::relative(
                format!("{name}/viscosity"),
                tau[3] / eta_p,
                eta,
                STEADY_TOLERANCE,
            )
            .with_detail(detail.clone()),
        );
        checks.push(
            Check::relative(
                format!("{name}/psi1"),
                (tau[0] - tau[1]) / (eta_p * wi),
                psi1,
                STEADY_TOLERANCE,
            )
            .with_detail(detail.clone()),
        );
        checks.push(
            Check::relative(
                format!("{name}/psi2"),
                (tau[1] - tau[2]) / (eta_p * wi),
                psi2,
                STEADY_TOLERANCE,
            )
            .with_detail(detail),
        );
    }
    checks
}

/// `(strain, τ_xy, N1)` after every step of a start-up at the default Δt.
fn startup_history(law: Giesekus, strain: f64) -> Result<Vec<[f64; 3]>, SimulationError> {
    let dt = Parameters::default().dt;
    let mut sim = liquid_box(law, dt)?;
    let steps = (strain / dt).round() as usize;
    let mut history = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.step()?;
        let (tau, _) = box_stress(&sim);
        history.push([sim.state.strain, tau[3], tau[0] - tau[1]]);
    }
    Ok(history)
}

/// `Ċ = L C + C Lᵀ − ((C − I) + α (C − I)²)/λ` for simple shear at rate 1.
fn conformation_rate(law: &Giesekus, c: &Mat3) -> Mat3 {
    let l = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let lc = mat_mul(&l, c);
    let mut cmi = *c;
    for (i, row) in cmi.iter_mut().enumerate() {
        row[i] -= 1.0;
    }
    let sq = mat_mul(&cmi, &cmi);
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            lc[i][j] + lc[j][i] - (cmi[i][j] + law.mobility * sq[i][j]) / law.relaxation_time
        })
    })
}

/// The reference start-up: RK4 on the conformation ODE with steps of at most
/// 1e-4, sampled at `times`; returns `(τ_xy, N1)` there.
pub fn reference_startup(law: &Giesekus, times: &[f64]) -> Vec<[f64; 2]> {
    let mut c = sym_to_mat(&crate::tensor::SYM_IDENTITY);
    let mut t = 0.0;
    let g = law.modulus();
    let combine = |c: &Mat3, a: f64, k: &Mat3| -> Mat3 {
        std::array::from_fn(|i| std::array::from_fn(|j| c[i][j] + a * k[i][j]))
    };
    times
        .iter()
        .map(|&target| {
            let n = ((target - t) / 1e-4).ceil().max(1.0) as usize;
            let h = (target - t) / n as f64;
            for _ in 0..n {
                let k1 = conformation_rate(law, &c);
                let k2 = conformation_rate(law, &combine(&c, 0.5 * h, &k1));
                let k3 = conformation_rate(law, &combine(&c, 0.5 * h, &k2));
                let k4 = conformation_rate(law, &combine(&c, h, &k3));
                c = std::array::from_fn(|i| {
                    std::array::from_fn(|j| {
                        c[i][j] + h / 6.0 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j])
                    })
                });
            }
            t = target;
            [g * c[0][1], g * (c[0][0] - c[1][1])]
        })
        .collect()
}

/// Largest `|a − b|` over the history divided by the largest `|b|`.
fn history_error(computed: impl Iterator<Item = f64>, reference: &[f64]) -> f64 {
    let peak = reference.iter().fold(1e-300f64, |a, v| a.max(v.abs()));
    computed
        .zip(reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / peak
}

/// Start-up of shear of Giesekus liquids (α = 0.2, Wi = 1 and 3, no solvent)
/// against the accurate integration of the homogeneous equations.
pub fn giesekus_startup() -> Vec<Check> {
    let mut checks = Vec::new();
    for (alpha, wi, strain) in [(0.2, 1.0, 8.0), (0.2, 3.0, 12.0)] {
        let name = format!("giesekus-startup/a{alpha}-wi{wi}");
        let law = Giesekus::new(wi, alpha, 0.0);
        let history = match startup_history(law, strain) {
            Ok(h) => h,
            Err(e) => {
                checks.push(super::stokes::failed(&format!("{name}/run"), e));
                continue;
            }
        };
        let times: Vec<f64> = history.iter().map(|h| h[0]).collect();
        let reference = reference_startup(&law, &times);
        let ref_shear: Vec<f64> = reference.iter().map(|r| r[0]).collect();
        let ref_n1: Vec<f64> = reference.iter().map(|r| r[1]).collect();
        let e_shear = history_error(history.iter().map(|h| h[1]), &ref_shear);
        let e_n1 = history_error(history.iter().map(|h| h[2]), &ref_n1);
        // The overshoot: the peak of τ_xy above its final value.
        let (k_peak, peak) = ref_shear
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
        let overshoot = peak / ref_shear.last().copied().unwrap_or(peak) - 1.0;
        let computed_peak = history.iter().map(|h| h[1]).fold(f64::MIN, f64::max);
        let detail = format!(
            "dt 0.04, {} steps to strain {strain}; reference overshoot {:.2}% at strain {:.2}",
            history.len(),
            100.0 * overshoot,
            times[k_peak]
        );
        checks.push(
            Check::below(
                format!("{name}/shear-stress-error"),
                e_shear,
                STARTUP_TOLERANCE,
            )
            .with_detail(detail.clone()),
        );
        checks.push(
            Check::below(format!("{name}/N1-error"), e_n1, STARTUP_TOLERANCE)
                .with_detail(detail.clone()),
        );
        checks.push(
            Check::relative(
                format!("{name}/shear-stress-peak"),
                computed_peak,
                peak,
                STARTUP_TOLERANCE,
            )
            .with_detail(detail),
        );
    }
    checks
}

/// UCM start-up (Wi = 1) against `η⁺ = η_p (1 − e^{−t/λ})` and its N1.
pub fn ucm_startup() -> Vec<Check> {
    let name = "ucm-startup/wi1";
    let law = Giesekus::new(1.0, 0.0, 0.0);
    let history = match startup_history(law, 6.0) {
        Ok(h) => h,
        Err(e) => return vec![super::stokes::failed(&format!("{name}/run"), e)],
    };
    let (lambda, eta_p) = (law.relaxation_time, law.polymer_viscosity());
    let eta_plus: Vec<f64> = history
        .iter()
        .map(|h| eta_p * (1.0 - (-h[0] / lambda).exp()))
        .collect();
    let n1_plus: Vec<f64> = history
        .iter()
        .map(|h| {
            let s = h[0] / lambda;
            2.0 * eta_p * lambda * (1.0 - (1.0 + s) * (-s).exp())
        })
        .collect();
    let e_shear = history_error(history.iter().map(|h| h[1]), &eta_plus);
    let e_n1 = history_error(history.iter().map(|h| h[2]), &n1_plus);
    let detail = format!("dt 0.04, {} steps to strain 6, no solvent", history.len());
    vec![
        Check::below(format!("{name}/eta-plus-error"), e_shear, STARTUP_TOLERANCE)
            .with_detail(detail.clone()),
        Check::below(format!("{name}/N1-error"), e_n1, STARTUP_TOLERANCE).with_detail(detail),
    ]
}

#[cfg(test)]
mod tests {
    fn assert_all_pass(checks: Vec<super::Check>) {
        assert!(!checks.is_empty());
        for c in checks {
            assert!(c.passed, "{c:?}");
        }
    }

    #[test]
    fn steady_shear_matches_the_closed_form() {
        assert_all_pass(super::steady_shear());
    }

    #[test]
    fn giesekus_startup_matches_the_reference_integration() {
        assert_all_pass(super::giesekus_startup());
    }

    #[test]
    fn ucm_startup_matches_the_closed_form() {
        assert_all_pass(super::ucm_startup());
    }

    #[test]
    fn reference_integration_reaches_the_closed_form_steady_state() {
        let law = crate::physics::giesekus::Giesekus::new(1.0, 0.2, 0.0);
        let r = super::reference_startup(&law, &[30.0]);
        let [eta, psi1, _] = crate::physics::giesekus::steady_shear_closed_form(0.2, 1.0);
        assert!((r[0][0] - eta).abs() < 1e-8);
        assert!((r[0][1] - psi1).abs() < 1e-8);
    }
}
