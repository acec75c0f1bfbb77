//! The Newtonian limit of migration: by Stokes reversibility a rigid sphere does
//! not migrate across the streamlines of a Newtonian shear flow, so the migration
//! speed of an elastic particle must vanish with its deformation: `v/D` at a fixed
//! height tends to a finite limit as Ca → 0 (docs/VALIDATION.md, "The Newtonian
//! limit of migration", recorded on the migration cases' mesh h 0.35 / 1.0:
//! v/D = −0.0389 at Ca 0.005 and −0.0388 at Ca 0.01, from y_c = 0.1 H,
//! confinement 0.5, over strains 3–6).

mod common;

use softbead::sim::{Parameters, Simulation};

/// The least-squares slope of `y_c/H` against strain over strains 3–6 and the
/// mean D there, from `y_c(0) = 0.1 H`.
fn speed_and_deformation(capillary: f64) -> (f64, f64) {
    let params = Parameters {
        capillary,
        initial_y: 0.1,
        mesh: common::migration_case_mesh(),
        ..Parameters::default()
    };
    let height = params.height();
    let mut sim = Simulation::new(params).expect("meshes");
    let mut samples = Vec::new();
    while sim.state.strain < 6.0 - 1e-9 {
        let report = sim.step().expect("steps");
        if sim.state.strain > 3.0 - 1e-9 {
            let shape = report.shape;
            samples.push((
                sim.state.strain,
                shape.centroid[1] / height,
                shape.deformation,
            ));
        }
    }
    let n = samples.len() as f64;
    let mean = |f: fn(&(f64, f64, f64)) -> f64| samples.iter().map(f).sum::<f64>() / n;
    let (ms, my, md) = (mean(|s| s.0), mean(|s| s.1), mean(|s| s.2));
    let slope = samples.iter().map(|s| (s.0 - ms) * (s.1 - my)).sum::<f64>()
        / samples.iter().map(|s| (s.0 - ms).powi(2)).sum::<f64>();
    (slope, md)
}

#[test]
fn the_migration_speed_vanishes_with_the_deformation() {
    let (v1, d1) = speed_and_deformation(0.005);
    let (v2, d2) = speed_and_deformation(0.01);
    let (r1, r2) = (v1 / d1, v2 / d2);
    // Towards the mid-plane, proportional to D: halving Ca halves v.
    assert!(v1 < 0.0 && v2 < 0.0, "v = {v1:e}, {v2:e}");
    assert!((r1 / r2 - 1.0).abs() < 0.05, "v/D = {r1}, {r2}");
    assert!((r1 + 0.0389).abs() < 0.002, "v/D = {r1} at Ca 0.005");
}
