//! Numerical safety, tested by injecting each fault (the testing hook
//! `SOFTBEAD_INJECT_FAULT`, `softbead::sim::faults`) into a tiny run: a
//! fault that a smaller step or a remesh can overcome is overcome, logged and
//! counted in `summary.json`; one that cannot stops the run with exit code 1,
//! a message naming the step, the strain and the cause, the last checkpoint
//! kept and the failing state's fields written to `failure/`.

mod run_support;

use run_support::*;
use std::path::Path;
use std::process::Output;

/// The tiny case to `strain` with the fault plan `plan` (and `extra` args).
fn run_with_fault(out: &Path, strain: &str, plan: &str, extra: &[&str]) -> Output {
    softbead()
        .args(["run", "--quiet", "--out"])
        .arg(out)
        .args(TINY)
        .args(["--set", &format!("run.strain={strain}")])
        .args(extra)
        .env("SOFTBEAD_INJECT_FAULT", plan)
        .output()
        .unwrap()
}

/// The summary's recoveries as (step, cause, action).
fn recoveries(dir: &Path) -> Vec<(u64, String, String)> {
    summary(dir)["recoveries"]
        .as_array()
        .expect("recoveries listed")
        .iter()
        .map(|r| {
            (
                r["step"].as_u64().unwrap(),
                r["cause"].as_str().unwrap().to_string(),
                r["action"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// Column `name` of `series.csv` as numbers.
fn column(dir: &Path, name: &str) -> Vec<f64> {
    let (header, rows) = series_rows(dir);
    let c = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[c].parse().unwrap()).collect()
}

/// A fault retried once with two half steps: the run finishes on the
/// configured grid and stays close to the run without the fault.
fn check_retried(name: &str, plan: &str, step: u64, cause: &str) {
    check_retried_with(name, plan, step, cause, &[]);
}

/// [`check_retried`] with extra arguments for both runs.
fn check_retried_with(name: &str, plan: &str, step: u64, cause: &str, extra: &[&str]) {
    let dir = scratch(name);
    let clean = dir.join("clean");
    let faulty = dir.join("faulty");
    let mut clean_args = vec!["--set", "run.strain=0.16"];
    clean_args.extend_from_slice(extra);
    expect_code(&run_tiny(&clean, &clean_args), 0);
    expect_code(&run_with_fault(&faulty, "0.16", plan, extra), 0);
    let found = recoveries(&faulty);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].0, step);
    assert!(found[0].1.contains(cause), "{found:?}");
    assert!(
        found[0].2.contains("retried as 2 steps of dt/2"),
        "{found:?}"
    );
    let s = summary(&faulty);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["dt_retries"], 1);
    assert_eq!(s["steps"], 8);
    assert_eq!(column(&faulty, "strain"), column(&clean, "strain"));
    let (d_clean, d_faulty) = (column(&clean, "D"), column(&faulty, "D"));
    assert_eq!(
        &d_clean[..step as usize - 1],
        &d_faulty[..step as usize - 1]
    );
    for (a, b) in d_clean.iter().zip(&d_faulty) {
        assert!((a - b).abs() < 0.02 * a.abs().max(1e-3), "D {a} vs {b}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn nan_velocity_is_retried_with_half_steps() {
    check_retried(
        "nan-velocity",
        "nan-velocity@step=3",
        3,
        "non-finite velocity",
    );
}

#[test]
fn solver_failure_is_retried_with_half_steps() {
    check_retried(
        "solver-failure",
        "solver-failure@step=2",
        2,
        "injected fault (solver-failure)",
    );
}

#[test]
fn nan_in_b_is_retried_with_half_steps() {
    check_retried("nan-b", "nan-b@step=5", 5, "non-finite values in B");
}

#[test]
fn nan_in_the_liquid_conformation_is_retried_with_half_steps() {
    check_retried_with(
        "nan-c",
        "nan-c@step=4",
        4,
        "non-finite values in the liquid's log-conformation",
        &[
            "--set",
            "matrix.model=giesekus",
            "--set",
            "matrix.mobility=0.2",
        ],
    );
}

#[test]
fn indefinite_b_is_retried_with_half_steps() {
    check_retried(
        "indefinite-b",
        "indefinite-b@step=4",
        4,
        "B lost positive definiteness",
    );
}

#[test]
fn an_inverted_cell_is_remeshed_away() {
    let dir = scratch("invert-cell");
    let out = dir.join("run");
    expect_code(&run_with_fault(&out, "0.12", "invert-cell@step=2", &[]), 0);
    let found = recoveries(&out);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].0, 2);
    assert!(found[0].1.contains("is inverted"), "{found:?}");
    assert_eq!(found[0].2, "remeshed around the particle surface");
    let s = summary(&out);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["dt_retries"], 0);
    assert!(s["remeshes"].as_u64().unwrap() >= 1);
    // The remesh keeps the particle surface: no jump in the volume (it grows
    // by about 1e-4 per step here anyway).
    let volume = column(&out, "volume");
    assert!((volume[1] - volume[0]).abs() < 3e-4, "{volume:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// Checks a failed run: exit 1, the message, the kept checkpoint, the
/// failing fields, the summary; returns the message.
fn check_failed(out: &Path, result: &Output, step: u64, checkpoint: u64) -> String {
    expect_code(result, 1);
    let message = stderr(result);
    let strain_from = (step - 1) as f64 * 0.02;
    let head = format!("step {step} (strain {strain_from} to ");
    assert!(message.contains(&head), "{head:?} missing from {message}");
    assert!(
        message.contains(&format!("checkpoint.json (step {checkpoint}) is kept")),
        "{message}"
    );
    assert!(
        message.contains("failure/fields.vtu and failure/surface.vtu hold the failing state"),
        "{message}"
    );
    let ck: serde_json::Value = serde_json::from_str(&read(&out.join("checkpoint.json"))).unwrap();
    assert_eq!(ck["progress"]["step"].as_u64(), Some(checkpoint));
    assert_eq!(series_rows(out).1.len() as u64, step - 1);
    let s = summary(out);
    assert_eq!(s["status"], "failed");
    assert!(s["message"].as_str().unwrap().starts_with(&head));
    for file in ["failure/fields.vtu", "failure/surface.vtu"] {
        let vtu = softbead::io::vtu_read::VtuFile::parse(&read(&out.join(file)))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(vtu.point_array("particle_stress").is_some(), "{file}");
    }
    message
}

#[test]
fn a_persistent_solver_failure_stops_after_three_halvings_and_resume_goes_on() {
    let dir = scratch("solver-failure-always");
    let out = dir.join("run");
    let result = run_with_fault(&out, "0.2", "solver-failure@step=6,always", &[]);
    let message = check_failed(&out, &result, 6, 4);
    assert!(
        message.contains(
            "step 6 (strain 0.1 to 0.12) failed: Stokes solve failed: injected fault \
             (solver-failure); retried with a smaller step: 2 steps of dt/2: Stokes solve failed: \
             injected fault (solver-failure); 4 steps of dt/4:"
        ),
        "{message}"
    );
    assert!(message.contains("8 steps of dt/8"), "{message}");
    assert!(message.contains("giving up"), "{message}");
    // Without the fault, the run resumes from the kept checkpoint and ends.
    let result = softbead()
        .args(["resume", "--quiet"])
        .arg(&out)
        .env_remove("SOFTBEAD_INJECT_FAULT")
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_eq!(summary(&out)["status"], "finished");
    assert_eq!(series_rows(&out).1.len(), 10);
    assert!(!out.join("failure").exists(), "stale failure files kept");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_persistent_nan_writes_the_failing_fields_with_the_nan() {
    let dir = scratch("nan-b-always");
    let out = dir.join("run");
    let result = run_with_fault(&out, "0.2", "nan-b@step=3,always", &[]);
    let message = check_failed(&out, &result, 3, 0);
    assert!(message.contains("non-finite values in B"), "{message}");
    let vtu =
        softbead::io::vtu_read::VtuFile::parse(&read(&out.join("failure/fields.vtu"))).unwrap();
    let b = vtu.point_array("left_cauchy_green").unwrap();
    assert!(
        b.values.iter().any(|v| v.is_nan()),
        "no NaN in the failing B"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn volume_drift_past_the_limit_stops_without_retry() {
    let dir = scratch("volume-drift");
    let out = dir.join("run");
    let result = run_with_fault(&out, "0.2", "volume-drift@step=7", &[]);
    let message = check_failed(&out, &result, 7, 4);
    assert!(
        message.contains("the particle volume drifted to V/V(0) = 1.06"),
        "{message}"
    );
    assert!(message.contains("run.max_volume_drift"), "{message}");
    assert!(
        message.contains("(not retried: a smaller step would not help)"),
        "{message}"
    );
    // A looser limit lets the same fault pass.
    let loose = dir.join("loose");
    let result = run_with_fault(
        &loose,
        "0.16",
        "volume-drift@step=7",
        &["--set", "run.max_volume_drift=0.1"],
    );
    expect_code(&result, 0);
    let volume = column(&loose, "volume");
    assert!((volume[6] - 1.06).abs() < 0.01, "{volume:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn no_retry_when_max_dt_halvings_is_zero() {
    let dir = scratch("no-retry");
    let out = dir.join("run");
    let result = run_with_fault(
        &out,
        "0.1",
        "nan-velocity@step=2",
        &["--set", "run.max_dt_halvings=0"],
    );
    let message = check_failed(&out, &result, 2, 0);
    assert!(
        message
            .contains("failed: non-finite velocity or pressure (not retried: no retries allowed)"),
        "{message}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// A run that recovered from a fault, stopped and resumed from a checkpoint
/// before the fault, recovers in the same way: the same series, bit for bit.
#[test]
fn a_recovered_run_resumes_bit_for_bit() {
    let dir = scratch("recovered-resume");
    let (straight, resumed) = (dir.join("straight"), dir.join("resumed"));
    let plan = "nan-velocity@step=6";
    expect_code(&run_with_fault(&straight, "0.2", plan, &[]), 0);
    expect_code(&run_with_fault(&resumed, "0.12", plan, &[]), 0);
    let result = resume_command(&resumed, &["--set", "run.strain=0.2"])
        .env("SOFTBEAD_INJECT_FAULT", plan)
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_same_series(&straight, &resumed);
    assert_eq!(recoveries(&straight), recoveries(&resumed));
    assert_eq!(summary(&resumed)["dt_retries"], 1);
    std::fs::remove_dir_all(dir).unwrap();
}
