//! `softbead._core`: the extension module behind the Python package
//! `softbead` (`python/softbead/__init__.py`, which turns settings dicts into
//! `--set` overrides and series into DataFrames).
//!
//! Everything here drives the `softbead` program's own library
//! (`softbead_cli`): a run writes the run directory `softbead run` writes and
//! `softbead resume` continues, bad settings are refused with the program's
//! exit-2 message (as `ValueError`), a sweep lays out its directory as
//! `softbead sweep` does. The long calls release the GIL and stop cleanly on
//! Ctrl-C ([`monitor`]).
//!
//! - [`run`], [`resume`]: one case into its run directory;
//! - [`read_series`]: a run directory's `series.csv` as numpy arrays;
//! - [`simulation::PySimulation`]: a simulation stepped from Python;
//! - [`sweep::sweep`]: a grid of cases, run in this process.

mod monitor;
mod simulation;
mod sweep;

use monitor::PythonMonitor;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use softbead::run::{SeriesRow, SERIES_COLUMNS};
use softbead_cli::run::{resume_run, start_run, RunOutcome, RunRequest};
use softbead_cli::CliError;
use std::path::{Path, PathBuf};

/// Bad input (the program's exit code 2) as `ValueError`, a failed
/// computation (exit code 1) as `RuntimeError`, each with the program's message.
pub(crate) fn to_py_error(e: CliError) -> PyErr {
    match e {
        CliError::Input(m) => PyValueError::new_err(m),
        CliError::Failed(m) => PyRuntimeError::new_err(m),
    }
}

/// The run directory and the status (`"finished"`, `"steady"`) of a run
/// that ended; an interrupted one raises the interrupt once its checkpoint
/// is written.
fn ended(
    monitor: &mut PythonMonitor,
    outcome: Result<RunOutcome, CliError>,
) -> PyResult<(String, &'static str)> {
    // The interrupt first: a run stopped by it may also have failed to write.
    if let Some(interrupt) = monitor.take_interrupt() {
        return Err(interrupt);
    }
    let outcome = outcome.map_err(to_py_error)?;
    Ok((outcome.dir.display().to_string(), outcome.status.as_str()))
}

/// A new run, as `softbead run [CONFIG] [--out OUT] [--set S]...`; returns
/// the run directory and the status.
#[pyfunction]
#[pyo3(signature = (config, sets, out=None, force=false, progress=None))]
fn run(
    py: Python<'_>,
    config: Option<PathBuf>,
    sets: Vec<String>,
    out: Option<PathBuf>,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, &'static str)> {
    let request = RunRequest {
        config,
        sets,
        out,
        force,
    };
    let mut monitor = PythonMonitor::new(progress);
    let outcome = py.detach(|| start_run(&request, &mut monitor));
    ended(&mut monitor, outcome)
}

/// Continues the run in `dir`, as `softbead resume DIR [--set S]...`;
/// returns the run directory and the status.
#[pyfunction]
#[pyo3(signature = (dir, sets, progress=None))]
fn resume(
    py: Python<'_>,
    dir: PathBuf,
    sets: Vec<String>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, &'static str)> {
    let mut monitor = PythonMonitor::new(progress);
    let outcome = py.detach(|| resume_run(&dir, &sets, &mut monitor));
    ended(&mut monitor, outcome)
}

/// Rows of `series.csv` as a dict of numpy arrays, one per column of
/// [`SERIES_COLUMNS`].
pub(crate) fn series_arrays<'py>(
    py: Python<'py>,
    rows: &[SeriesRow],
) -> PyResult<Bound<'py, PyDict>> {
    let table: Vec<[f64; SERIES_COLUMNS.len()]> = rows.iter().map(SeriesRow::values).collect();
    let dict = PyDict::new(py);
    for (k, name) in SERIES_COLUMNS.iter().enumerate() {
        let column: Vec<f64> = table.iter().map(|values| values[k]).collect();
        dict.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    Ok(dict)
}

/// `DIR/series.csv` as a dict of numpy arrays (one per column).
#[pyfunction]
fn read_series<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let rows = softbead_cli::series_read::read_series(Path::new(&dir)).map_err(to_py_error)?;
    series_arrays(py, &rows)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(read_series, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_class::<simulation::PySimulation>()?;
    m.add("SERIES_COLUMNS", SERIES_COLUMNS.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
