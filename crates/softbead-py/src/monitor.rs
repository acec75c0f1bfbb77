//! The Python side of a run's [`Monitor`]: Ctrl-C and the progress display.
//!
//! A long call releases the GIL for its steps; between two steps the monitor
//! takes it back for a moment to run Python's signal handlers
//! (`Python::check_signals`: Ctrl-C in a terminal, or a notebook's interrupt,
//! raises `KeyboardInterrupt` there), and to update the progress object: a
//! Python object with `start(first, total)`, `update(position, text)`,
//! `note(text)` and `close()` (`softbead._progress`: tqdm when it can be
//! imported, else one line that updates). An interrupt asks the run to stop
//! after the current step; the run then writes its checkpoint, and the
//! caller raises the `KeyboardInterrupt` (see [`PythonMonitor::take_interrupt`]).

use pyo3::prelude::*;
use softbead_cli::run::Monitor;

/// Signals and progress of a run driven from Python.
pub struct PythonMonitor {
    /// The progress object (`None`: show nothing).
    progress: Option<Py<PyAny>>,
    /// The `KeyboardInterrupt` (or another error of a signal handler) caught
    /// between two steps.
    interrupt: Option<PyErr>,
}

impl PythonMonitor {
    /// A monitor that reports to `progress` (nothing when `None`).
    pub fn new(progress: Option<Py<PyAny>>) -> Self {
        PythonMonitor {
            progress,
            interrupt: None,
        }
    }

    /// The error raised by a signal handler while the run went on, if any
    /// (the run has stopped after a checkpoint); the caller raises it.
    pub fn take_interrupt(&mut self) -> Option<PyErr> {
        self.interrupt.take()
    }

    /// Calls `call` on the progress object with the GIL; an error of the
    /// progress object is reported as unraisable and never stops the run.
    fn call<F>(&self, call: F)
    where
        F: for<'a, 'py> FnOnce(&'a Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>>,
    {
        let Some(progress) = &self.progress else {
            return;
        };
        Python::attach(|py| {
            let progress = progress.bind(py);
            if let Err(e) = call(progress) {
                e.write_unraisable(py, Some(progress));
            }
        });
    }
}

/// The progress line of a step of a run.
pub fn step_text(strain: f64, d: f64, theta_deg: f64) -> String {
    format!("strain {strain:.3}  D {d:.5}  theta {theta_deg:.2}")
}

impl Monitor for PythonMonitor {
    fn start(&mut self, first: u64, total: u64) {
        self.call(|p| p.call_method1("start", (first, total)));
    }

    fn note(&self, text: &str) {
        self.call(|p| p.call_method1("note", (text,)));
    }

    fn step(&mut self, step: u64, strain: f64, d: f64, theta_deg: f64) {
        let text = step_text(strain, d, theta_deg);
        self.call(|p| p.call_method1("update", (step, text)));
    }

    fn stop_requested(&mut self) -> bool {
        if self.interrupt.is_none() {
            self.interrupt = Python::attach(|py| py.check_signals().err());
        }
        self.interrupt.is_some()
    }

    fn finish(&self) {
        self.call(|p| p.call_method0("close"));
    }
}

impl PythonMonitor {
    /// Moves the progress to `position` with the text `text` (a sweep's cases).
    pub fn update_position(&self, position: u64, text: &str) {
        self.call(|p| p.call_method1("update", (position, text)));
    }
}
