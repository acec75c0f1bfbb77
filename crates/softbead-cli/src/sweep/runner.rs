//! Runs a sweep's cases as child processes of the same `softbead` binary,
//! `jobs` at a time: `softbead run DIR/cases/NAME.toml --out DIR/NAME
//! --force --quiet` for a new case, `softbead resume DIR/NAME --quiet` for
//! an interrupted one. Each child's output goes to `DIR/logs/NAME.log`.
//!
//! - Threads: a child gets `RAYON_NUM_THREADS = max(1, cores / jobs)` unless
//!   the variable is already set.
//! - A case is locked (`flock` on `DIR/logs/NAME.lock`) while its child runs,
//!   so two sweeps over the same directory never run the same case twice.
//! - SIGINT/SIGTERM to the sweep: no new cases start, every child gets one
//!   SIGTERM (it finishes its step and writes a checkpoint) and the sweep
//!   waits for them; a second signal is passed on too (the children stop at
//!   once, keeping their last regular checkpoint). Children run in their own
//!   process groups, so a Ctrl-C in the terminal reaches them only through
//!   the sweep, once.
//! - If the sweep itself dies (SIGKILL, say), Linux sends each child SIGTERM
//!   (`PR_SET_PDEATHSIG`), which stops it cleanly after a checkpoint.

use super::plan::Case;
use super::state::{classify, read_summary, CaseState};
use crate::run::{resume_run, start_run, Monitor, RunOutcome, RunRequest};
use crate::CliError;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub const CASES_DIR: &str = "cases";
pub const LOGS_DIR: &str = "logs";

/// How a case ended in this sweep session.
#[derive(Debug, Clone, PartialEq)]
pub enum Ended {
    /// Finished or steady.
    Done,
    /// Stopped by the sweep's interrupt (resumable).
    Interrupted,
    /// Failed: the child's last error line.
    Failed(String),
    /// Locked by another process: not run.
    Busy,
}

/// One child run.
struct Running {
    index: usize,
    child: Child,
    started: Instant,
    /// Held while the child runs.
    _lock: File,
    /// SIGTERMs sent to it.
    signals_sent: usize,
}

/// The options of a sweep session.
pub struct RunOptions {
    pub jobs: usize,
    pub quiet: bool,
    /// The `softbead` binary to run.
    pub exe: PathBuf,
}

/// Runs the cases of `cases` whose `states` ask for it. Returns how each
/// run case ended (by index) and whether the session was interrupted.
pub fn run_cases(
    dir: &Path,
    cases: &[Case],
    states: &[CaseState],
    options: &RunOptions,
) -> Result<(Vec<(usize, Ended)>, bool), CliError> {
    let logs = dir.join(LOGS_DIR);
    std::fs::create_dir_all(&logs)
        .map_err(|e| CliError::Failed(format!("cannot create {}: {e}", logs.display())))?;
    let mut queue: std::collections::VecDeque<usize> = states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_to_run())
        .map(|(i, _)| i)
        .collect();
    let total = queue.len();
    let signals = install_handler();
    let threads = threads_per_child(options.jobs);
    let say = |text: &str| {
        if !options.quiet {
            let _ = writeln!(std::io::stderr(), "{text}");
        }
    };
    let mut running: Vec<Running> = Vec::new();
    let mut ended: Vec<(usize, Ended)> = Vec::new();
    let mut started_count = 0;
    let mut forwarded = 0;
    loop {
        let received = signals.load(Ordering::SeqCst);
        if received > forwarded {
            if forwarded == 0 {
                say(&format!(
                    "softbead sweep: interrupt: stopping {} running case(s) after their current \
                     step (interrupt again to stop them at once)",
                    running.len()
                ));
            }
            for r in &mut running {
                if r.signals_sent < received.min(2) {
                    terminate(&r.child);
                    r.signals_sent += 1;
                }
            }
            forwarded = received;
        }
        while received == 0 && running.len() < options.jobs {
            let Some(index) = queue.pop_front() else {
                break;
            };
            let case = &cases[index];
            let Some(lock) = lock_case(&logs, &case.name)? else {
                say(&format!(
                    "  busy   {}: another process is running it; skipped",
                    case.name
                ));
                ended.push((index, Ended::Busy));
                continue;
            };
            started_count += 1;
            let (verb, child) = spawn(dir, case, &states[index], options, threads)?;
            say(&format!("  [{started_count}/{total}] {verb} {}", case.name));
            running.push(Running {
                index,
                child,
                started: Instant::now(),
                _lock: lock,
                signals_sent: 0,
            });
        }
        let mut k = 0;
        while k < running.len() {
            let status = running[k]
                .child
                .try_wait()
                .map_err(|e| CliError::Failed(format!("cannot wait for a case's process: {e}")))?;
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let r = running.swap_remove(k);
            let case = &cases[r.index];
            let seconds = r.started.elapsed().as_secs_f64();
            let case_dir = dir.join(&case.name);
            let outcome = match status.code() {
                Some(0) => match classify(case, &case_dir) {
                    CaseState::Done { .. } => Ended::Done,
                    other => Ended::Failed(format!(
                        "the run exited 0 but its directory says {:?}",
                        other.word()
                    )),
                },
                Some(130) => Ended::Interrupted,
                Some(code) => Ended::Failed(format!(
                    "exit code {code}: {}",
                    last_error_line(&logs.join(format!("{}.log", case.name)))
                )),
                None => Ended::Failed(format!("ended by a signal ({status})")),
            };
            let line = match &outcome {
                Ended::Done => {
                    let values = read_summary(&case_dir)
                        .map(|s| {
                            let f = |k: &str| s["final"][k].as_f64().unwrap_or(f64::NAN);
                            format!(
                                ": D = {:.5}, theta = {:.3} deg, y_c/H = {:.5}",
                                f("D"),
                                f("theta_deg"),
                                f("y_c_over_H")
                            )
                        })
                        .unwrap_or_default();
                    format!("  done   {} in {seconds:.1} s{values}", case.name)
                }
                Ended::Interrupted => format!(
                    "  interrupted {} after {seconds:.1} s (checkpoint written)",
                    case.name
                ),
                Ended::Failed(why) => format!(
                    "  FAILED {} after {seconds:.1} s: {why} (log: {})",
                    case.name,
                    logs.join(format!("{}.log", case.name)).display()
                ),
                Ended::Busy => String::new(),
            };
            say(&line);
            ended.push((r.index, outcome));
        }
        if running.is_empty() && (queue.is_empty() || signals.load(Ordering::SeqCst) > 0) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok((ended, signals.load(Ordering::SeqCst) > 0))
}

/// Cores for each child's thread pool.
fn threads_per_child(jobs: usize) -> Option<usize> {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return None;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    Some((cores / jobs.max(1)).max(1))
}

/// The number of SIGINT/SIGTERM received so far.
fn install_handler() -> Arc<AtomicUsize> {
    let count = Arc::new(AtomicUsize::new(0));
    let handler = Arc::clone(&count);
    // Fails only if a handler is already installed (not in this program).
    let _ = ctrlc::set_handler(move || {
        handler.fetch_add(1, Ordering::SeqCst);
    });
    count
}

fn terminate(child: &Child) {
    if let Ok(pid) = libc::pid_t::try_from(child.id()) {
        // SAFETY: kill(2) with a pid we spawned and have not yet reaped, so
        // it cannot have been reused.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
    }
}

/// Takes the case's lock without waiting; `None` if another process holds it.
/// Locks a case (`flock` on `LOGS/NAME.lock`) for as long as the file is
/// held; `None` if another process holds it.
pub fn lock_case(logs: &Path, name: &str) -> Result<Option<File>, CliError> {
    use std::os::unix::io::AsRawFd;
    let path = logs.join(format!("{name}.lock"));
    let file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| CliError::Failed(format!("cannot open {}: {e}", path.display())))?;
    // SAFETY: flock(2) on a file descriptor we own for the call's duration.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if rc == 0 {
        Ok(Some(file))
    } else {
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            Ok(None)
        } else {
            Err(CliError::Failed(format!(
                "cannot lock {}: {e}",
                path.display()
            )))
        }
    }
}

/// What running a case means, by its state: a new run of its config into
/// its run directory, or a resume of that directory (with `--set` overrides
/// for a finished run to extend).
#[derive(Clone, Debug, PartialEq)]
pub enum CaseAction {
    /// `softbead run CONFIG --out DIR --force`.
    Run { config: PathBuf, out: PathBuf },
    /// `softbead resume DIR [--set ...]`.
    Resume { dir: PathBuf, sets: Vec<String> },
}

/// The action of a case in `state` (with the verb that the sweep prints).
pub fn case_action(dir: &Path, case: &Case, state: &CaseState) -> (&'static str, CaseAction) {
    let run_dir = dir.join(&case.name);
    match state {
        CaseState::Resumable => (
            "resume",
            CaseAction::Resume {
                dir: run_dir,
                sets: Vec::new(),
            },
        ),
        CaseState::Extend { sets } => (
            "extend",
            CaseAction::Resume {
                dir: run_dir,
                sets: sets.clone(),
            },
        ),
        _ => (
            "run   ",
            CaseAction::Run {
                config: dir.join(CASES_DIR).join(format!("{}.toml", case.name)),
                out: run_dir,
            },
        ),
    }
}

/// The command line of a case, as arguments after the binary.
pub fn case_arguments(dir: &Path, case: &Case, state: &CaseState) -> (&'static str, Vec<String>) {
    let (verb, action) = case_action(dir, case, state);
    let args = match action {
        CaseAction::Resume { dir, sets } => {
            let mut args = vec!["resume".into(), dir.display().to_string(), "--quiet".into()];
            for s in sets {
                args.push("--set".into());
                args.push(s);
            }
            args
        }
        CaseAction::Run { config, out } => vec![
            "run".into(),
            config.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--force".into(),
            "--quiet".into(),
        ],
    };
    (verb, args)
}

/// Runs a case in this process (the Python module's sweep), as its child
/// process would, reported to `monitor`.
pub fn run_case_in_process(
    dir: &Path,
    case: &Case,
    state: &CaseState,
    monitor: &mut dyn Monitor,
) -> Result<RunOutcome, CliError> {
    match case_action(dir, case, state).1 {
        CaseAction::Run { config, out } => {
            let request = RunRequest {
                config: Some(config),
                sets: Vec::new(),
                out: Some(out),
                force: true,
            };
            start_run(&request, monitor)
        }
        CaseAction::Resume { dir, sets } => resume_run(&dir, &sets, monitor),
    }
}

fn spawn(
    dir: &Path,
    case: &Case,
    state: &CaseState,
    options: &RunOptions,
    threads: Option<usize>,
) -> Result<(&'static str, Child), CliError> {
    let (verb, args) = case_arguments(dir, case, state);
    let log_path = dir.join(LOGS_DIR).join(format!("{}.log", case.name));
    let mut log = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| CliError::Failed(format!("cannot open {}: {e}", log_path.display())))?;
    let _ = writeln!(
        log,
        "== softbead {} (sweep session, pid {})",
        args.join(" "),
        std::process::id()
    );
    let err_log = log
        .try_clone()
        .map_err(|e| CliError::Failed(format!("cannot open {}: {e}", log_path.display())))?;
    let mut command = Command::new(&options.exe);
    command
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(err_log));
    if let Some(n) = threads {
        command.env("RAYON_NUM_THREADS", n.to_string());
    }
    {
        use std::os::unix::process::CommandExt;
        command.process_group(0);
        #[cfg(target_os = "linux")]
        {
            // SAFETY: getpid before the fork; in the child, only prctl,
            // getppid and _exit, which are async-signal-safe.
            let parent = unsafe { libc::getpid() };
            unsafe {
                command.pre_exec(move || {
                    if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) == -1 {
                        return Err(std::io::Error::last_os_error());
                    }
                    // The sweep died between fork and prctl.
                    if libc::getppid() != parent {
                        libc::_exit(1);
                    }
                    Ok(())
                });
            }
        }
    }
    let child = command.spawn().map_err(|e| {
        CliError::Failed(format!(
            "cannot start {} for case {}: {e}",
            options.exe.display(),
            case.name
        ))
    })?;
    Ok((verb, child))
}

/// The last line starting with "error:" in a log (or its last line).
fn last_error_line(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines
        .iter()
        .rev()
        .find(|l| l.starts_with("error:"))
        .or(lines.last())
        .map_or("no output".to_string(), |l| l.trim().to_string())
}
