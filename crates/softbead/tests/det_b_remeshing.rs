//! Issue 20 item 3: `det B = 1` (the incompressible particle) through many remeshes.
//! `B` is transferred as `ln B` with its trace removed, and the stretch is scaled
//! back to `det B = 1`, so `max |det B − 1|` stays at round-off through more than
//! 20 remeshes; interpolating `B` itself gave 1.3e-2 after 21 remeshes of this case
//! with a remesh after every fourth step (docs/VALIDATION.md, "det B through
//! remeshing"). About 30 s in release.

mod common;

use softbead::sim::{Parameters, SafetyPolicy, Simulation};

#[test]
fn det_b_stays_one_through_more_than_twenty_remeshes() {
    let params = Parameters {
        capillary: 0.3,
        ..common::tiny_case()
    };
    let mut sim = Simulation::new(params).expect("meshes");
    let mut worst: f64 = 0.0;
    for step in 1..=44 {
        let safe = sim.safe_step(&SafetyPolicy::default()).expect("steps");
        worst = worst.max(safe.report.max_det_b_error);
        if step % 2 == 0 {
            sim.remesh().expect("remeshes");
            worst = worst.max(sim.max_det_b_error());
        }
    }
    assert!(
        sim.state.num_remeshes > 20,
        "{} remeshes",
        sim.state.num_remeshes
    );
    // Strained enough that interpolating B would show (D about 0.37 at strain 1.76).
    let d = sim.shape().deformation;
    assert!(d > 0.3, "D = {d}");
    assert!(worst < 1e-10, "max |det B - 1| = {worst:e}");
}
