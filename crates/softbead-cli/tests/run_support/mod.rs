//! Shared helpers of the `run_*` integration tests: the built binary, scratch
//! directories and the tiny case (coarse mesh, a few steps, about a second).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `softbead` binary under test.
pub fn softbead() -> Command {
    Command::new(env!("CARGO_BIN_EXE_softbead"))
}

/// A fresh, empty scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("softbead-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The tiny case: a coarse mesh (about 1500 cells) and steps of 0.02.
pub const TINY: &[&str] = &[
    "--set",
    "mesh.size_particle=0.5",
    "--set",
    "mesh.size_far=1.5",
    "--set",
    "run.dt=0.02",
    "--set",
    "run.checkpoint_every=4",
    "--set",
    "run.output_every=0.1",
];

/// `softbead run --quiet --out OUT` on the tiny case with `extra` arguments.
pub fn run_tiny(out: &Path, extra: &[&str]) -> Output {
    tiny_command(out, extra).output().unwrap()
}

/// The command of [`run_tiny`], to add to (e.g. the environment).
pub fn tiny_command(out: &Path, extra: &[&str]) -> Command {
    let mut command = softbead();
    command
        .arg("run")
        .arg("--quiet")
        .arg("--out")
        .arg(out)
        .args(TINY)
        .args(extra);
    command
}

/// `softbead resume --quiet DIR` with `extra` arguments, to add to.
pub fn resume_command(dir: &Path, extra: &[&str]) -> Command {
    let mut command = softbead();
    command.args(["resume", "--quiet"]).arg(dir).args(extra);
    command
}

/// Panics unless the run directories `a` and `b` hold the same `series.csv`,
/// byte for byte.
pub fn assert_same_series(a: &Path, b: &Path) {
    assert_eq!(read(&a.join("series.csv")), read(&b.join("series.csv")));
}

/// Panics with the program's output unless it exited with `code`.
pub fn expect_code(out: &Output, code: i32) {
    assert_eq!(
        out.status.code(),
        Some(code),
        "exit status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&read(&dir.join("summary.json"))).unwrap()
}

/// The rows of `series.csv` as fields (header excluded).
pub fn series_rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = read(&dir.join("series.csv"));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}
