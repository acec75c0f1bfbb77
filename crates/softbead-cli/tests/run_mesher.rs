//! Issue 22: gmsh missing or too old is bad input: `softbead run` exits 2
//! with a message that says what to install, before it makes a run
//! directory, and without a panic.

mod run_support;

use run_support::*;
use std::path::{Path, PathBuf};
use std::process::Output;

/// `softbead run` on the tiny case with `PATH` set to `path` only.
fn run_with_path(out: &Path, path: &Path) -> Output {
    tiny_command(out, &[]).env("PATH", path).output().unwrap()
}

/// A scratch directory with an empty `bin` in it: (the directory, `bin`).
fn with_bin(name: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    (dir, bin)
}

fn expect_bad_input(result: &Output, out: &Path) -> String {
    expect_code(result, 2);
    let message = stderr(result);
    assert!(!message.contains("panicked"), "{message}");
    assert!(message.contains("apt-get install gmsh"), "{message}");
    assert!(!out.exists(), "a run directory was made");
    message
}

#[test]
fn a_missing_gmsh_is_bad_input_naming_the_package() {
    let (dir, bin) = with_bin("no-gmsh");
    let out = dir.join("run");
    let message = expect_bad_input(&run_with_path(&out, &bin), &out);
    assert!(message.contains("not found"), "{message}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn an_old_gmsh_is_bad_input_naming_the_version_needed() {
    use std::os::unix::fs::PermissionsExt;
    let (dir, bin) = with_bin("old-gmsh");
    let fake = bin.join("gmsh");
    std::fs::write(&fake, "#!/bin/sh\necho 4.6.0 >&2\n").unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.join("run");
    let message = expect_bad_input(&run_with_path(&out, &bin), &out);
    assert!(
        message.contains("\"4.6.0\"") && message.contains("4.8 or newer"),
        "{message}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
