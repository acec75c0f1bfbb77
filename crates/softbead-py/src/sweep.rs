//! `softbead.sweep`: a grid of cases run in this process, into the sweep
//! directory that `softbead sweep` lays out (docs/SWEEPS.md): the case
//! configs, `sweep.json`, one run directory per case, `summary.csv` and the
//! plots. Rerunning into the same directory skips finished cases and resumes
//! interrupted ones, as the program does, and a case is locked while it runs
//! (a sweep of the program over the same directory skips it).
//!
//! The cases run `jobs` at a time on threads of this process, each one as
//! `softbead run` / `softbead resume` would (its notes go to
//! `logs/NAME.log`). The calling thread releases the GIL and, every tenth of
//! a second, takes it back to run Python's signal handlers and update the
//! progress: on Ctrl-C every running case stops after its current step with
//! a checkpoint, the summary is written, and the interrupt is raised.

use crate::monitor::PythonMonitor;
use crate::to_py_error;
use pyo3::prelude::*;
use softbead_cli::run::{Monitor, RunOutcome};
use softbead_cli::sweep::runner::{lock_case, run_case_in_process, LOGS_DIR};
use softbead_cli::sweep::state::CaseState;
use softbead_cli::sweep::{self as cli_sweep, spec, summary};
use softbead_cli::CliError;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The name of the sweep "file" in messages (and the directory `base` is
/// found from: the working directory).
const SOURCE: &str = "softbead.sweep";

/// The monitor of one case: its notes appended to its log, the sweep's stop flag.
struct CaseMonitor<'a> {
    log: File,
    stop: &'a AtomicBool,
}

impl Monitor for CaseMonitor<'_> {
    fn start(&mut self, _first: u64, _total: u64) {}

    fn note(&self, text: &str) {
        let _ = writeln!(&self.log, "{text}");
    }

    fn step(&mut self, _step: u64, _strain: f64, _d: f64, _theta_deg: f64) {}

    fn stop_requested(&mut self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    fn finish(&self) {}
}

/// What the case threads share with the calling thread.
struct Shared<'a> {
    dir: &'a Path,
    cases: &'a [cli_sweep::plan::Case],
    states: &'a [CaseState],
    /// Indexes of the cases to run, taken in order.
    queue: Vec<usize>,
    next: AtomicUsize,
    /// Cases ended (run, stopped, failed or skipped as busy).
    ended: AtomicUsize,
    stop: AtomicBool,
    /// Lines for people, from the case threads.
    lines: Mutex<Vec<String>>,
    /// Threads of each case's own pool.
    threads_per_case: usize,
}

impl Shared<'_> {
    fn say(&self, line: String) {
        self.lines
            .lock()
            .expect("no thread panics holding it")
            .push(line);
    }

    /// Takes cases from the queue until it is empty or the sweep stops, each
    /// on a thread pool of its own (`cores / jobs` threads), as `softbead
    /// sweep`'s child processes are: the cases share the cores without
    /// stealing each other's work.
    fn work(&self) {
        let logs = self.dir.join(LOGS_DIR);
        let pool = match rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads_per_case)
            .build()
        {
            Ok(pool) => pool,
            Err(e) => {
                self.say(format!("  FAILED to start a case's threads: {e}"));
                return;
            }
        };
        while !self.stop.load(Ordering::SeqCst) {
            let k = self.next.fetch_add(1, Ordering::SeqCst);
            let Some(&index) = self.queue.get(k) else {
                break;
            };
            let case = &self.cases[index];
            let line = match pool.install(|| self.run_case(&logs, index)) {
                Ok(line) => line,
                Err(e) => format!("  FAILED {}: {}", case.name, e.message()),
            };
            self.say(line);
            self.ended.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// Runs case `index` under its lock; the line that says how it ended.
    fn run_case(&self, logs: &Path, index: usize) -> Result<String, CliError> {
        let case = &self.cases[index];
        let Some(_lock) = lock_case(logs, &case.name)? else {
            return Ok(format!(
                "  busy   {}: another process is running it; skipped",
                case.name
            ));
        };
        let log_path = logs.join(format!("{}.log", case.name));
        let log = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(|e| CliError::Failed(format!("cannot open {}: {e}", log_path.display())))?;
        let mut monitor = CaseMonitor {
            log,
            stop: &self.stop,
        };
        let started = Instant::now();
        let outcome = run_case_in_process(self.dir, case, &self.states[index], &mut monitor);
        let seconds = started.elapsed().as_secs_f64();
        Ok(match outcome {
            Ok(RunOutcome { status, .. }) => {
                format!("  {:<8} {} in {seconds:.1} s", status.as_str(), case.name)
            }
            Err(e) => {
                monitor.note(&format!("error: {}", e.message()));
                format!(
                    "  FAILED {} after {seconds:.1} s: {} (log: {})",
                    case.name,
                    e.message(),
                    log_path.display()
                )
            }
        })
    }
}

/// Runs the sweep of `sweep_text` (a sweep file's TOML: `base`, `[set]`,
/// `[grid]`) with the `--set` overrides `sets` into `out`, `jobs` cases at a
/// time (default: the number of cores); returns the path of `summary.csv`.
#[pyfunction]
#[pyo3(signature = (sweep_text, sets, out, jobs=None, progress=None))]
pub fn sweep(
    py: Python<'_>,
    sweep_text: String,
    sets: Vec<String>,
    out: PathBuf,
    jobs: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let source = Path::new(SOURCE);
    let spec = spec::parse(&sweep_text, source)
        .map_err(|e| to_py_error(CliError::Input(e.to_string())))?;
    let plan = cli_sweep::plan_cases(&spec, &sets).map_err(to_py_error)?;
    if out.exists() && !out.is_dir() {
        return Err(to_py_error(CliError::Input(format!(
            "out={}: exists and is not a directory",
            out.display()
        ))));
    }
    let states = cli_sweep::case_states(&out, &plan);
    let record = cli_sweep::lay_out(&out, &plan, &states, source).map_err(to_py_error)?;
    let queue: Vec<usize> = states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_to_run())
        .map(|(i, _)| i)
        .collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(cores).clamp(1, queue.len().max(1));
    let mut monitor = PythonMonitor::new(progress);
    monitor.start(0, queue.len() as u64);
    monitor.note(&format!(
        "softbead sweep: {} cases in {}, {} to run, {jobs} at a time",
        plan.cases.len(),
        out.display(),
        queue.len()
    ));
    let shared = Shared {
        dir: &out,
        cases: &plan.cases,
        states: &states,
        queue,
        next: AtomicUsize::new(0),
        ended: AtomicUsize::new(0),
        stop: AtomicBool::new(false),
        lines: Mutex::new(Vec::new()),
        threads_per_case: (cores / jobs).max(1),
    };
    py.detach(|| {
        std::thread::scope(|scope| {
            let workers: Vec<_> = (0..jobs).map(|_| scope.spawn(|| shared.work())).collect();
            let mut reported = 0;
            loop {
                let all_ended = workers.iter().all(|w| w.is_finished());
                if monitor.stop_requested() {
                    shared.stop.store(true, Ordering::SeqCst);
                }
                let lines = std::mem::take(&mut *shared.lines.lock().expect("no panics"));
                for line in lines {
                    monitor.note(&line);
                }
                let ended = shared.ended.load(Ordering::SeqCst);
                if ended != reported {
                    reported = ended;
                    monitor.update_position(
                        ended as u64,
                        &format!("{ended} of {} cases", shared.queue.len()),
                    );
                }
                if all_ended {
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        });
    });
    monitor.finish();
    let say = |text: &str| monitor.note(text);
    let results = cli_sweep::collect(&out, &record, &say).map_err(to_py_error)?;
    let not_done: Vec<String> = results
        .iter()
        .filter(|r| !r.is_done())
        .map(|r| format!("{} ({})", r.name, r.status))
        .collect();
    if !not_done.is_empty() {
        monitor.note(&format!(
            "{} of {} cases are not finished: {}",
            not_done.len(),
            results.len(),
            not_done.join(", ")
        ));
    }
    if let Some(interrupt) = monitor.take_interrupt() {
        return Err(interrupt);
    }
    Ok(out.join(summary::SUMMARY_CSV).display().to_string())
}
