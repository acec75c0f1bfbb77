//! The library's run driver recovers from a failed step (a NaN in the Stokes
//! solution: the step is taken again with Δt halved, and the recovery is
//! reported, recorded and checkpointed) and gives up on one that keeps
//! failing (the step's failure, with the run left at the last good step).
//! Faults are injected with [`softbead::sim::faults`]; the plan is
//! process-wide, so this file holds one test.

mod common;

use softbead::run::{
    read_checkpoint, write_checkpoint, Bookkeeping, Observer, OutputEntry, Run, RunError,
    RunSettings, SeriesRow, Status,
};
use softbead::sim::{faults, Parameters, Recovery, SafetyPolicy, Simulation};
use std::convert::Infallible;
use std::time::Instant;

fn params() -> Parameters {
    common::tiny_case()
}

fn settings(total_steps: u64) -> RunSettings {
    common::run_settings(total_steps, 1.0)
}

#[derive(Default)]
struct Memory {
    rows: Vec<SeriesRow>,
    recoveries: Vec<Recovery>,
    checkpoints: Vec<(u64, Vec<u8>)>,
}

impl Observer for Memory {
    type Error = Infallible;

    fn recovery(&mut self, recovery: &Recovery) {
        self.recoveries.push(recovery.clone());
    }

    fn row(&mut self, row: &SeriesRow) -> Result<(), Infallible> {
        self.rows.push(*row);
        Ok(())
    }

    fn output(&mut self, run: &Run) -> Result<(OutputEntry, OutputEntry), Infallible> {
        let entry = OutputEntry {
            strain: run.strain(),
            file: String::new(),
        };
        Ok((entry.clone(), entry))
    }

    fn checkpoint(&mut self, run: &Run, book: &Bookkeeping) -> Result<(), Infallible> {
        let mut bytes = Vec::new();
        write_checkpoint(&mut bytes, book, &run.sim.params, &run.sim.state).expect("to memory");
        self.checkpoints.push((book.step, bytes));
        Ok(())
    }
}

fn new_run(total: u64) -> Run {
    let sim = Simulation::new(params()).expect("meshes");
    Run::new(
        sim,
        settings(total),
        Vec::new(),
        Bookkeeping::new_run(),
        Instant::now(),
    )
}

#[test]
fn a_failed_step_is_retried_and_a_persistent_failure_ends_the_run_at_the_last_good_step() {
    // Recovered: a NaN in step 2's Stokes solution, once.
    faults::install(&faults::parse_plan("nan-velocity@step=2").expect("a plan"));
    let mut run = new_run(3);
    let mut memory = Memory::default();
    run.checkpoint(&mut memory).unwrap();
    let status = run.run(&mut memory).expect("recovers");
    assert_eq!(status, Status::Finished);
    assert_eq!(
        memory.rows.iter().map(|r| r.step).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    assert!(memory.rows.iter().all(|r| r.deformation.is_finite()));
    assert_eq!(memory.recoveries.len(), 1, "{:?}", memory.recoveries);
    let recovery = &memory.recoveries[0];
    assert_eq!(recovery.step, 2);
    assert!(recovery.action.contains("retried"), "{recovery:?}");
    assert_eq!(run.recoveries(), &memory.recoveries[..]);
    // The checkpoint after the step keeps the recovery.
    let (step, bytes) = memory.checkpoints.last().expect("checkpoints");
    assert_eq!(*step, 2);
    let checkpoint = read_checkpoint(&bytes[..]).expect("reads back");
    assert_eq!(checkpoint.progress.recoveries, memory.recoveries);

    // Not recovered: every Stokes solve of step 2 fails.
    faults::install(&faults::parse_plan("solver-failure@step=2,always").expect("a plan"));
    let mut run = new_run(3);
    let mut memory = Memory::default();
    run.checkpoint(&mut memory).unwrap();
    match run.run(&mut memory) {
        Err(RunError::Step(failure)) => {
            assert_eq!(failure.step, 2);
            assert_eq!(
                failure.retries.len() as u32,
                SafetyPolicy::default().max_dt_halvings
            );
        }
        Ok(status) => panic!("ran on: {status:?}"),
        Err(RunError::Observer(e)) => match e {},
    }
    assert_eq!(run.step_number(), 1);
    assert_eq!(memory.rows.len(), 1);
    assert_eq!(run.last_checkpoint(), (0, true));
    faults::install(&[]);
}
