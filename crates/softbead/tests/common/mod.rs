//! Set-up shared by the library's integration tests (each test file uses part
//! of it).
#![allow(dead_code)]

use softbead::analysis::steady::SteadyTest;
use softbead::mesh::mesher::MeshSizes;
use softbead::run::RunSettings;
use softbead::sim::{Parameters, SafetyPolicy};

/// The coarse mesh of the migration cases (`cases/migration-*.toml`): h 0.35 at the
/// particle, 1.0 far from it.
pub fn migration_case_mesh() -> MeshSizes {
    MeshSizes {
        at_particle: 0.35,
        far: 1.0,
        grading_distance: 2.0,
    }
}

/// The default case on a tiny coarse mesh (h 0.5 / 1.5), for tests of the driver.
pub fn tiny_case() -> Parameters {
    Parameters {
        mesh: MeshSizes {
            at_particle: 0.5,
            far: 1.5,
            grading_distance: 2.0,
        },
        ..Parameters::default()
    }
}

/// `total_steps` steps of Δt, an output every `output_every`, a checkpoint
/// every two steps, no steady stop, the default safety policy.
pub fn run_settings(total_steps: u64, output_every: f64) -> RunSettings {
    RunSettings {
        total_steps,
        last_step: None,
        output_every,
        checkpoint_every: 2,
        stop_when_steady: false,
        steady_test: SteadyTest::default(),
        policy: SafetyPolicy::default(),
    }
}
