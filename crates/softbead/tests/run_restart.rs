//! The library's run driver ([`softbead::run::Run`]) restarts from its
//! checkpoint bit for bit, a run to a strain off the grid of steps resumed to
//! a larger one repeats the straight run, and a checkpoint of another format
//! version is refused by name. A tiny coarse case, written to memory (no
//! files).

mod common;

use softbead::run::{
    read_checkpoint, step_plan, write_checkpoint, Bookkeeping, CheckpointError, Observer,
    OutputEntry, Run, RunSettings, SeriesRow, Status, CHECKPOINT_VERSION, UNVERSIONED_CHECKPOINT,
};
use softbead::sim::{Parameters, Simulation};
use std::time::Instant;

fn params() -> Parameters {
    common::tiny_case()
}

fn settings(total_steps: u64) -> RunSettings {
    common::run_settings(total_steps, 0.08)
}

/// Keeps everything in memory: the rows, the checkpoints (as written) and
/// the strains of the outputs.
#[derive(Default)]
struct Memory {
    rows: Vec<SeriesRow>,
    checkpoints: Vec<(u64, Vec<u8>)>,
    outputs: Vec<f64>,
}

impl Observer for Memory {
    type Error = CheckpointError;

    fn row(&mut self, row: &SeriesRow) -> Result<(), Self::Error> {
        self.rows.push(*row);
        Ok(())
    }

    fn output(&mut self, run: &Run) -> Result<(OutputEntry, OutputEntry), Self::Error> {
        let strain = run.strain();
        self.outputs.push(strain);
        let entry = |kind: &str| OutputEntry {
            strain,
            file: format!("{kind}_{:04}", run.outputs.fields.len()),
        };
        Ok((entry("fields"), entry("surface")))
    }

    fn checkpoint(&mut self, run: &Run, book: &Bookkeeping) -> Result<(), Self::Error> {
        let mut bytes = Vec::new();
        write_checkpoint(&mut bytes, book, &run.sim.params, &run.sim.state)?;
        self.checkpoints.push((book.step, bytes));
        Ok(())
    }
}

fn bits(rows: &[SeriesRow]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.values().iter().map(|v| v.to_bits()).collect())
        .collect()
}

/// A run from `book` (and `rows`, the rows up to its step) to `total` steps.
fn run_from(sim: Simulation, rows: Vec<SeriesRow>, book: Bookkeeping, total: u64) -> (Run, Memory) {
    run_with(sim, rows, book, settings(total))
}

/// A run from `book` (and `rows`, the rows up to its step) with `settings`.
fn run_with(
    sim: Simulation,
    rows: Vec<SeriesRow>,
    book: Bookkeeping,
    settings: RunSettings,
) -> (Run, Memory) {
    let mut run = Run::new(sim, settings, rows, book, Instant::now());
    let mut memory = Memory::default();
    if run.step_number() == 0 {
        run.checkpoint(&mut memory).expect("writes to memory");
    }
    let status = run.run(&mut memory).expect("runs");
    assert_eq!(status, Status::Finished);
    (run, memory)
}

#[test]
fn a_run_restarted_from_its_checkpoint_repeats_the_straight_run_bit_for_bit() {
    let sim = Simulation::new(params()).expect("meshes");
    let (straight, memory) = run_from(sim, Vec::new(), Bookkeeping::new_run(), 4);
    assert_eq!(straight.step_number(), 4);
    assert_eq!(memory.rows.len(), 4);
    assert_eq!(
        memory.checkpoints.iter().map(|c| c.0).collect::<Vec<_>>(),
        vec![0, 2, 4]
    );
    assert_eq!(memory.outputs.len(), 2, "{:?}", memory.outputs);

    // From the checkpoint at step 2, as `softbead resume` does.
    let checkpoint = read_checkpoint(&memory.checkpoints[1].1[..]).expect("reads back");
    assert_eq!(checkpoint.version(), CHECKPOINT_VERSION);
    let book = checkpoint.progress;
    assert_eq!(book.step, 2);
    assert_eq!(book.fields.len(), 1);
    let mut sim = Simulation::from_state(checkpoint.params, checkpoint.state).expect("rebuilds");
    sim.times = serde_json::from_value(book.times.clone()).expect("stage times");
    let (resumed, again) = run_from(sim, memory.rows[..2].to_vec(), book, 4);

    assert_eq!(bits(&again.rows), bits(&memory.rows[2..]));
    assert_eq!(bits(resumed.rows()), bits(straight.rows()));
    assert_eq!(resumed.outputs, straight.outputs);
    assert_eq!(resumed.sessions(), 2);
    let state = |run: &Run| serde_json::to_string(&run.sim.state).expect("serialises");
    assert!(state(&resumed) == state(&straight), "final states differ");
}

/// The settings of a run to `strain` at the tiny case's Δt.
fn settings_to(strain: f64) -> RunSettings {
    let (total_steps, last_step) = step_plan(strain, params().dt);
    RunSettings {
        total_steps,
        last_step,
        ..settings(total_steps)
    }
}

/// Issue 22: Δt is kept for every step, the last one is shorter, and a
/// resume takes that step again at the full Δt.
#[test]
fn a_run_to_a_strain_off_the_step_grid_resumed_further_repeats_the_straight_run() {
    // Δt 0.04: strain 0.54 is 13 steps and one of 0.02 (checkpoints every two
    // steps, so the one at step 13 is the one written before the short step).
    assert_eq!(params().dt, 0.04);
    let short = settings_to(0.54);
    assert_eq!(short.total_steps, 14);
    let sim = Simulation::new(params()).expect("meshes");
    let (first, memory) = run_with(sim, Vec::new(), Bookkeeping::new_run(), short);
    assert_eq!(first.strain(), 0.54);
    assert_eq!(memory.rows.last().map(|r| r.strain), Some(0.54));
    let steps: Vec<u64> = memory.checkpoints.iter().map(|c| c.0).collect();
    assert_eq!(
        steps,
        vec![0, 2, 4, 6, 8, 10, 12, 13],
        "no checkpoint after the short step"
    );
    assert_eq!(memory.outputs.last(), Some(&0.54));

    let sim = Simulation::new(params()).expect("meshes");
    let (straight, all) = run_with(sim, Vec::new(), Bookkeeping::new_run(), settings_to(1.0));
    assert_eq!(straight.step_number(), 25);

    let checkpoint = read_checkpoint(&memory.checkpoints[7].1[..]).expect("reads back");
    assert_eq!(checkpoint.params.dt, 0.04, "the configured Δt is kept");
    let book = checkpoint.progress;
    let mut sim = Simulation::from_state(checkpoint.params, checkpoint.state).expect("rebuilds");
    sim.times = serde_json::from_value(book.times.clone()).expect("stage times");
    let (resumed, _) = run_with(sim, memory.rows[..13].to_vec(), book, settings_to(1.0));
    assert_eq!(bits(resumed.rows()), bits(straight.rows()));
    assert_eq!(bits(&memory.rows[..13]), bits(&all.rows[..13]));
    let strains = |o: &[OutputEntry]| o.iter().map(|e| e.strain).collect::<Vec<_>>();
    assert_eq!(
        strains(&resumed.outputs.fields),
        strains(&straight.outputs.fields)
    );
}

#[test]
fn a_checkpoint_of_another_format_version_is_refused_by_name() {
    let sim = Simulation::new(params()).expect("meshes");
    let mut bytes = Vec::new();
    write_checkpoint(&mut bytes, &Bookkeeping::new_run(), &sim.params, &sim.state).expect("writes");
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes).expect("JSON");
    assert_eq!(doc["version"], CHECKPOINT_VERSION);

    let other = CHECKPOINT_VERSION + 1;
    doc["version"] = other.into();
    let text = serde_json::to_vec(&doc).unwrap();
    let err = read_checkpoint(&text[..]).err().expect("refused");
    assert!(
        matches!(err, CheckpointError::Version { found, .. } if found == other),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(
        message.contains(&format!("version {other}"))
            && message.contains(&format!("version {CHECKPOINT_VERSION}")),
        "{message}"
    );

    // Another version is refused by its version even if its layout differs.
    let text = format!(r#"{{"format":"softbead-checkpoint","version":{other},"new":[1]}}"#);
    assert!(matches!(
        read_checkpoint(text.as_bytes()),
        Err(CheckpointError::Version { .. })
    ));

    // Version 1, and a checkpoint without the version fields (version 1
    // too), are refused by name: their Δt may have been shrunk to the strain.
    doc["version"] = UNVERSIONED_CHECKPOINT.into();
    let text = serde_json::to_vec(&doc).unwrap();
    let message = read_checkpoint(&text[..])
        .err()
        .expect("refused")
        .to_string();
    assert!(message.contains("version 1,"), "{message}");
    let map = doc.as_object_mut().unwrap();
    map.remove("format");
    map.remove("version");
    let text = serde_json::to_vec(&doc).unwrap();
    let err = read_checkpoint(&text[..]).err().expect("refused");
    assert!(
        matches!(err, CheckpointError::Version { found, .. } if found == UNVERSIONED_CHECKPOINT),
        "{err:?}"
    );

    // The current version reads back.
    let checkpoint = read_checkpoint(&bytes[..]).expect("reads");
    assert_eq!(checkpoint.version(), CHECKPOINT_VERSION);
    assert_eq!(checkpoint.state.step, 0);

    // Cut short.
    assert!(matches!(
        read_checkpoint(&bytes[..bytes.len() / 2]),
        Err(CheckpointError::Truncated)
    ));
}
