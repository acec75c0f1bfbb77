//! Checkpoints and `softbead resume`: a run stopped and resumed writes the
//! same `series.csv` (byte for byte) and fields as an uninterrupted run; a
//! signal ends a run cleanly with a checkpoint, from which it also resumes bit
//! for bit; a failed step exits 1 with the step, the strain and the cause, and
//! keeps the last checkpoint.

mod run_support;

use run_support::*;
use std::time::{Duration, Instant};

#[test]
fn a_resumed_run_repeats_the_uninterrupted_one_bit_for_bit() {
    let dir = scratch("resume-exact");
    let straight = dir.join("straight");
    let resumed = dir.join("resumed");
    expect_code(&run_tiny(&straight, &["--set", "run.strain=0.2"]), 0);
    // Stop at strain 0.1 (step 5) with checkpoints every 3 steps (the last at
    // step 3, off the straight run's cadence of 4), then go on at that cadence.
    expect_code(
        &run_tiny(
            &resumed,
            &["--set", "run.strain=0.1", "--set", "run.checkpoint_every=3"],
        ),
        0,
    );
    assert_eq!(series_rows(&resumed).1.len(), 5);
    let result = resume_command(
        &resumed,
        &["--set", "run.strain=0.2", "--set", "run.checkpoint_every=4"],
    )
    .output()
    .unwrap();
    expect_code(&result, 0);

    assert_same_series(&straight, &resumed);
    for file in [
        "fields.pvd",
        "surface.pvd",
        "fields/fields_0000.vtu",
        "fields/fields_0001.vtu",
        "fields/surface_0001.vtu",
    ] {
        assert_eq!(
            std::fs::read(straight.join(file)).unwrap(),
            std::fs::read(resumed.join(file)).unwrap(),
            "{file} differs"
        );
    }
    assert!(!resumed.join("fields/fields_0002.vtu").exists());
    // The checkpoints agree in everything but the timings.
    let checkpoint = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&read(&d.join("checkpoint.json"))).unwrap()
    };
    let (a, b) = (checkpoint(&straight), checkpoint(&resumed));
    assert_eq!(a["state"], b["state"]);
    assert_eq!(a["params"], b["params"]);
    for key in ["step", "exact_restart", "fields", "surface"] {
        assert_eq!(a["progress"][key], b["progress"][key], "{key}");
    }
    let s = summary(&resumed);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["steps"], 10);
    assert_eq!(s["sessions"], 2);
    assert_eq!(s["final"], summary(&straight)["final"]);
    assert!(read(&resumed.join("config.toml")).contains("strain = 0.2"));

    // Resuming a finished run without changes recomputes the steps after the
    // last checkpoint and ends in the same place.
    let result = softbead()
        .args(["resume", "--quiet"])
        .arg(&resumed)
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_eq!(
        read(&straight.join("series.csv")),
        read(&resumed.join("series.csv"))
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sigint_finishes_the_step_writes_a_checkpoint_and_resume_completes() {
    let dir = scratch("sigint");
    let out = dir.join("run");
    // 50 steps of the tiny case (a few seconds); stop it after some steps.
    let mut child = softbead()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args(TINY)
        .args(["--set", "run.strain=1.0"])
        .spawn()
        .unwrap();
    let started = Instant::now();
    let rows_now = || {
        std::fs::read_to_string(out.join("series.csv"))
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0)
    };
    while rows_now() < 6 {
        assert!(started.elapsed() < Duration::from_secs(60), "no progress");
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before the signal"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");

    let s = summary(&out);
    assert_eq!(s["status"], "interrupted");
    let steps = s["steps"].as_u64().unwrap();
    assert!((6..50).contains(&steps), "stopped at step {steps}");
    assert_eq!(series_rows(&out).1.len() as u64, steps);
    let checkpoint: serde_json::Value =
        serde_json::from_str(&read(&out.join("checkpoint.json"))).unwrap();
    assert_eq!(checkpoint["progress"]["step"].as_u64(), Some(steps));
    assert_eq!(s["checkpoint"]["step"].as_u64(), Some(steps));
    // Every checkpoint is exact, also one between the regular ones (every 4
    // steps in the tiny case).
    assert_eq!(s["checkpoint"]["exact_restart"].as_bool(), Some(true));

    let result = softbead()
        .args(["resume", "--quiet"])
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&result, 0);
    let (_, rows) = series_rows(&out);
    assert_eq!(rows.len(), 50);
    let s = summary(&out);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["steps"], 50);
    let straight = dir.join("straight");
    expect_code(&run_tiny(&straight, &["--set", "run.strain=1.0"]), 0);
    assert_eq!(
        read(&straight.join("series.csv")),
        read(&out.join("series.csv")),
        "resumed from step {steps}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_failed_step_exits_one_naming_the_step_and_keeps_the_checkpoint() {
    let dir = scratch("failure");
    let out = dir.join("run");
    // No solver reaches a relative residual of 1e-300: the first step fails.
    let result = run_tiny(
        &out,
        &["--set", "run.strain=0.1", "--set", "solver.rtol=1e-300"],
    );
    expect_code(&result, 1);
    let message = stderr(&result);
    assert!(
        message.contains("step 1 (strain 0 to 0.02) failed"),
        "{message}"
    );
    assert!(message.contains("Stokes solve failed"), "{message}");
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["message"].as_str().unwrap().contains("step 1"));
    assert_eq!(s["steps"], 0);
    let checkpoint: serde_json::Value =
        serde_json::from_str(&read(&out.join("checkpoint.json"))).unwrap();
    assert_eq!(checkpoint["progress"]["step"], 0);
    assert_eq!(series_rows(&out).1.len(), 0);

    // A set-up failure (no mesh meets the quality bar) also exits 1.
    let out = dir.join("setup");
    let result = run_tiny(
        &out,
        &[
            "--set",
            "run.strain=0.1",
            "--set",
            "mesh.min_quality=0.9",
            "--set",
            "mesh.remesh_quality=0.9",
        ],
    );
    expect_code(&result, 1);
    assert!(stderr(&result).contains("step 0"));
    assert_eq!(summary(&out)["status"], "failed");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn resuming_a_run_complete_at_its_checkpoint_keeps_its_outputs() {
    let dir = scratch("complete");
    let out = dir.join("run");
    // 8 steps: the last checkpoint is the last step.
    expect_code(&run_tiny(&out, &["--set", "run.strain=0.16"]), 0);
    let before: Vec<Vec<u8>> = ["series.csv", "fields.pvd", "fields/fields_0001.vtu"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let result = softbead()
        .args(["resume", "--quiet"])
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&result, 0);
    for (f, bytes) in ["series.csv", "fields.pvd", "fields/fields_0001.vtu"]
        .iter()
        .zip(before)
    {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), bytes, "{f} changed");
    }
    let s = summary(&out);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["sessions"], 2);
    std::fs::remove_dir_all(dir).unwrap();
}

/// Every fields file carries the flow, even when the output falls on a step
/// that ended in a remesh (the new mesh has no velocity until the next step).
#[test]
fn an_output_due_at_a_remesh_still_has_the_velocity() {
    let dir = scratch("remesh-output");
    let probe = dir.join("probe");
    // The unsymmetric mesh: the tiny case's point-symmetric one does not remesh
    // this early.
    let unsymmetric = "mesh.point_symmetric=false";
    expect_code(
        &run_tiny(&probe, &["--set", "run.strain=1.0", "--set", unsymmetric]),
        0,
    );
    let (header, rows) = series_rows(&probe);
    let col = header.iter().position(|h| h == "remeshes").unwrap();
    let remesh_step = rows
        .iter()
        .position(|r| r[col] != "0")
        .expect("the tiny case no longer remeshes before strain 1: pick a case that does")
        + 1;
    let out = dir.join("run");
    let every = format!("run.output_every={}", remesh_step as f64 * 0.02);
    let end = format!("run.strain={}", (remesh_step + 3) as f64 * 0.02);
    expect_code(
        &run_tiny(
            &out,
            &["--set", &every, "--set", &end, "--set", unsymmetric],
        ),
        0,
    );
    let vtu =
        softbead::io::vtu_read::VtuFile::parse(&read(&out.join("fields/fields_0000.vtu"))).unwrap();
    let time = vtu.time().unwrap();
    let due = remesh_step as f64 * 0.02;
    assert!(
        time == due || time == (remesh_step + 1) as f64 * 0.02,
        "output at {time}, due at {due}"
    );
    let velocity = vtu.point_array("velocity").expect("no velocity");
    assert!(velocity.values.iter().any(|&u| u.abs() > 0.5));
    std::fs::remove_dir_all(dir).unwrap();
}

/// Issue 22: every step keeps `run.dt`, only the last may be shorter, and no
/// checkpoint is written after it, so a run to strain 0.5 at Δt 0.04 (12
/// steps and one of 0.02) resumed to strain 1.0 writes the series of a
/// straight run to 1.0.
#[test]
fn a_run_to_a_strain_off_the_step_grid_resumed_further_repeats_the_straight_run() {
    let dir = scratch("resume-off-grid");
    let (straight, resumed) = (dir.join("straight"), dir.join("resumed"));
    // Checkpoints every 5 steps: the one at step 12 is the one written before
    // the short step.
    let with = |strain: &str| -> Vec<String> {
        ["run.dt=0.04", "run.checkpoint_every=5", strain]
            .iter()
            .flat_map(|s| ["--set".to_string(), s.to_string()])
            .collect()
    };
    expect_code(&run_tiny(&straight, &strs(&with("run.strain=1.0"))), 0);
    let result = run_tiny(&resumed, &strs(&with("run.strain=0.5")));
    expect_code(&result, 0);
    let (header, rows) = series_rows(&resumed);
    assert_eq!(rows.len(), 13);
    let strain = header.iter().position(|h| h == "strain").unwrap();
    assert_eq!(rows[12][strain].parse::<f64>().unwrap(), 0.5);
    let s = summary(&resumed);
    assert_eq!(s["dt"], 0.04);
    assert_eq!(s["strain"], 0.5);
    assert_eq!(s["checkpoint"]["step"], 12);

    let result = resume_command(&resumed, &["--set", "run.strain=1.0"])
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_same_series(&straight, &resumed);
    assert_eq!(summary(&resumed)["steps"], 25);
    std::fs::remove_dir_all(dir).unwrap();
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}
