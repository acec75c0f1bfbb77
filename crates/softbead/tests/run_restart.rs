//! The library's run driver ([`softbead::run::Run`]) restarts from its
//! checkpoint bit for bit, and a checkpoint of another format version is
//! refused by name. A tiny coarse case, written to memory (no files).

mod common;

use softbead::run::{
    read_checkpoint, write_checkpoint, Bookkeeping, CheckpointError, Observer, OutputEntry, Run,
    RunSettings, SeriesRow, Status, CHECKPOINT_VERSION,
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
    let mut run = Run::new(sim, settings(total), rows, book, Instant::now());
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

    // A checkpoint without the version fields (today's layout) is read as
    // the current version.
    let map = doc.as_object_mut().unwrap();
    map.remove("format");
    map.remove("version");
    let text = serde_json::to_vec(&doc).unwrap();
    let checkpoint = read_checkpoint(&text[..]).expect("reads as the current version");
    assert_eq!(checkpoint.version(), CHECKPOINT_VERSION);
    assert_eq!(checkpoint.state.step, 0);

    // Cut short.
    assert!(matches!(
        read_checkpoint(&bytes[..bytes.len() / 2]),
        Err(CheckpointError::Truncated)
    ));
}
