//! `det B` through many remeshes: the particle is incompressible, so `det B = 1`
//! exactly, and a field transfer that does not keep it shows as a growing
//! `max |det B − 1|` (docs/VALIDATION.md, "det B through remeshing").
//!
//! ```text
//! cargo run --release -p softbead --example det_b_remesh -- [CA [STEPS [EVERY [H]]]]
//! cargo run --release -p softbead --example det_b_remesh -- 0.3 100 4 0.5
//! ```
//!
//! Ca 0.3 at confinement 0.5, mesh h H / 3H (default 0.5), Δt 0.04, `STEPS` steps (each
//! retried with smaller Δt if it fails, as `softbead run` does) with a
//! remesh forced after every `EVERY`-th (0: none; besides those the quality triggers).
//! Prints, after every step, the strain, the remesh count, whether the step ended with a
//! remesh, the largest `|det B − 1|` over the particle and D, then the largest over the run.

use softbead::mesh::mesher::MeshSizes;
use softbead::sim::safety::SafetyPolicy;
use softbead::sim::{Parameters, Simulation};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers"))
        .collect();
    let arg = |k: usize, default: f64| args.get(k).copied().unwrap_or(default);
    let (ca, steps, every, h) = (
        arg(0, 0.3),
        arg(1, 100.0) as usize,
        arg(2, 4.0) as usize,
        arg(3, 0.5),
    );
    let params = Parameters {
        capillary: ca,
        mesh: MeshSizes {
            at_particle: h,
            far: 3.0 * h,
            grading_distance: 2.0,
        },
        ..Parameters::default()
    };
    let mut sim = Simulation::new(params).expect("meshes");
    let mut worst: f64 = 0.0;
    println!("strain,remeshes,remeshed,max_det_b_error,D");
    for step in 1..=steps {
        // As `softbead run` steps: a failed step is retried with smaller Δt.
        let safe = sim.safe_step(&SafetyPolicy::default()).expect("steps");
        for r in &safe.recoveries {
            eprintln!("step {step}: {r:?}");
        }
        let report = safe.report;
        let mut remeshed = report.remeshed;
        if every > 0 && step % every == 0 {
            sim.remesh().expect("remeshes");
            remeshed = true;
        }
        let err = sim.max_det_b_error();
        worst = worst.max(err);
        println!(
            "{:.2},{},{},{:.3e},{:.5}",
            sim.state.strain,
            sim.state.num_remeshes,
            u8::from(remeshed),
            err,
            report.shape.deformation
        );
    }
    println!("# largest max_det_b_error over the run: {worst:.3e}");
}
