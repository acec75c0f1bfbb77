//! Issue 22: a remesh whose mesher fails is tried again (the other volume
//! algorithm, other particle sizes, `REMESH_ATTEMPTS`), each failed attempt
//! logged through the `log` facade; when every attempt fails the remesh
//! reports a retryable error and keeps the mesh (the run goes on with it and
//! tries again after the next step). The failures are injected with
//! [`softbead::sim::faults`] (`mesher-failure`); the fault plan and the logger
//! are process-wide, so this file holds one test.

mod common;

use log::{LevelFilter, Log, Metadata, Record};
use softbead::sim::{faults, Simulation, SimulationError};
use std::sync::Mutex;

static LINES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Keeps every message of the library.
struct Capture;

impl Log for Capture {
    fn enabled(&self, metadata: &Metadata) -> bool {
        metadata.target().starts_with("softbead")
    }

    fn log(&self, record: &Record) {
        if self.enabled(record.metadata()) {
            let line = format!("{}: {}", record.level(), record.args());
            LINES.lock().unwrap().push(line);
        }
    }

    fn flush(&self) {}
}

static LOGGER: Capture = Capture;

/// The messages logged since the last call.
fn take() -> Vec<String> {
    std::mem::take(&mut *LINES.lock().unwrap())
}

#[test]
fn a_failing_mesher_is_tried_again_and_every_attempt_is_logged() {
    log::set_logger(&LOGGER).expect("the only logger");
    log::set_max_level(LevelFilter::Info);
    // The unsymmetric mesh: the attempts counted are those without the symmetry.
    let params = softbead::sim::Parameters {
        point_symmetric_mesh: false,
        ..common::tiny_case()
    };
    let mut sim = Simulation::new(params).expect("meshes");
    take();

    // The first two attempts fail (Delaunay, then HXT); the third passes.
    faults::install(&faults::parse_plan("mesher-failure@step=1,times=2").expect("a plan"));
    faults::set_current_step(1);
    sim.remesh().expect("the third attempt succeeds");
    assert_eq!(sim.state.num_remeshes, 1);
    let lines = take();
    let failed: Vec<&String> = lines.iter().filter(|l| l.contains("failed")).collect();
    assert_eq!(failed.len(), 2, "{lines:#?}");
    assert!(
        failed[0].starts_with("WARN: remesh at step 0: attempt 1 of 5 (Delaunay")
            && failed[0].contains("injected fault (mesher-failure)"),
        "{lines:#?}"
    );
    assert!(failed[1].contains("attempt 2 of 5 (Hxt"), "{lines:#?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("attempt 3 of 5") && l.ends_with("succeeded")),
        "{lines:#?}"
    );

    // Every attempt fails: a retryable error, and the mesh is kept.
    faults::install(&faults::parse_plan("mesher-failure@step=1,always").expect("a plan"));
    let nodes = sim.state.mesh.num_nodes();
    match sim.remesh() {
        Err(SimulationError::Remesh(e)) => assert!(e.is_retryable(), "{e}"),
        other => panic!("expected a remesh error, got {:?}", other.map(|_| ())),
    }
    assert_eq!(sim.state.num_remeshes, 1);
    assert_eq!(sim.state.mesh.num_nodes(), nodes);
    let lines = take();
    assert_eq!(
        lines.iter().filter(|l| l.contains("failed")).count(),
        5,
        "{lines:#?}"
    );
    faults::install(&[]);
}
