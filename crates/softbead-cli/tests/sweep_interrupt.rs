//! The sweep's must-show: a 2 x 2 sweep of tiny cases is killed mid-way (the
//! sweep and its child runs, SIGKILL, as a crash or a lost node would), run
//! again, and completes, with a correct `summary.csv` and plots; a case
//! resumed from its checkpoint repeats an uninterrupted run bit for bit.
//! And: SIGTERM to the sweep stops every running case cleanly (exit 130,
//! each with a checkpoint), and the rerun finishes them.

mod run_support;
mod sweep_support;

use run_support::{expect_code, read, scratch, softbead};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use sweep_support::*;

/// The two tests time their signals against running cases: they take turns, so
/// that neither's cases are starved of the cores by the other's.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const CASES: [&str; 4] = [
    "capillary=0.05_confinement=0.4",
    "capillary=0.05_confinement=0.5",
    "capillary=0.1_confinement=0.4",
    "capillary=0.1_confinement=0.5",
];

#[test]
fn a_killed_sweep_is_rerun_and_completes_with_summary_and_plots() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("sweep-kill");
    let sweep_file = write_file(
        &dir,
        "grid.toml",
        &format!(
            "# 2 x 2 tiny cases, 20 steps each\n{}[grid]\nparticle.capillary = [0.05, 0.1]\n\
             \"domain.confinement\" = [0.4, 0.5]\n",
            tiny_set(1.0)
        ),
    );
    let out = dir.join("sweep");
    let mut child = sweep_command()
        .arg(&sweep_file)
        .args(["--jobs", "2", "--quiet", "--out"])
        .arg(&out)
        .spawn()
        .unwrap();
    // Kill it once a case has taken some steps and before all are done.
    let started = Instant::now();
    loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before the kill"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        let rows: Vec<usize> = CASES.iter().map(|c| rows_so_far(&out.join(c))).collect();
        if rows.iter().any(|&r| r >= 7) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Stop the sweep first, so that it starts nothing new and its death does
    // not warn the children (PR_SET_PDEATHSIG), then kill everything.
    let pid = child.id();
    signal(pid, "STOP");
    let children = children_of(pid);
    assert!(!children.is_empty(), "no child runs");
    for c in &children {
        signal(*c, "KILL");
    }
    signal(pid, "KILL");
    let _ = child.wait();
    std::thread::sleep(Duration::from_millis(200));
    let unfinished: Vec<&str> = CASES
        .iter()
        .copied()
        .filter(|c| status_of(&out.join(c)).as_deref() != Some("finished"))
        .collect();
    assert!(
        !unfinished.is_empty(),
        "every case finished before the kill"
    );
    // A killed case says "running" and has a checkpoint: the rerun resumes it.
    let killed: Vec<&str> = unfinished
        .iter()
        .copied()
        .filter(|c| out.join(c).join("checkpoint.json").is_file() && rows_so_far(&out.join(c)) > 2)
        .collect();
    assert!(!killed.is_empty(), "no case was killed after a checkpoint");
    let list = sweep_command()
        .arg(&sweep_file)
        .arg("--list")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&list, 0);
    let listed = String::from_utf8_lossy(&list.stdout).to_string();
    for c in &killed {
        assert!(listed.contains(&format!("interrupted  {c}")), "{listed}");
    }

    let rerun = sweep_command()
        .arg(&sweep_file)
        .args(["--jobs", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&rerun, 0);
    let progress = String::from_utf8_lossy(&rerun.stderr).to_string();
    assert!(progress.contains("to resume"), "{progress}");
    assert!(progress.contains("4 of 4 cases finished"), "{progress}");

    let (header, rows) = summary_csv(&out);
    assert_eq!(
        header[..3],
        ["case", "particle.capillary", "domain.confinement"]
    );
    assert_eq!(rows.len(), 4);
    for (row, name) in rows.iter().zip(CASES) {
        assert_eq!(field(&header, row, "case"), name);
        let (ca, conf) = name
            .strip_prefix("capillary=")
            .and_then(|r| r.split_once("_confinement="))
            .unwrap();
        assert_eq!(field(&header, row, "particle.capillary"), ca);
        assert_eq!(field(&header, row, "domain.confinement"), conf);
        assert_eq!(field(&header, row, "status"), "finished");
        assert_eq!(field(&header, row, "steps"), "20");
        assert_eq!(field(&header, row, "strain"), "1");
        // The values are those of the case's own summary.json.
        let s: serde_json::Value =
            serde_json::from_str(&read(&out.join(name).join("summary.json"))).unwrap();
        for (column, key) in [
            ("D_final", "D"),
            ("theta_final_deg", "theta_deg"),
            ("y_c_over_H_final", "y_c_over_H"),
        ] {
            let got: f64 = field(&header, row, column).parse().unwrap();
            assert_eq!(got, s["final"][key].as_f64().unwrap(), "{name} {column}");
        }
        let d: f64 = field(&header, row, "D_final").parse().unwrap();
        assert!(d > 0.02 && d < 0.3, "{name}: D = {d}");
        let sessions = field(&header, row, "sessions");
        if killed.contains(&name) {
            assert_eq!(sessions, "2", "{name}");
        }
    }
    // The larger Ca deforms more, at either confinement.
    let d = |i: usize| -> f64 { field(&header, &rows[i], "D_final").parse().unwrap() };
    assert!(d(2) > d(0) && d(3) > d(1));

    // A resumed case repeats the uninterrupted run bit for bit.
    let name = killed[0];
    let straight = dir.join("straight");
    let result = softbead()
        .env("RAYON_NUM_THREADS", "1")
        .arg("run")
        .arg(out.join("cases").join(format!("{name}.toml")))
        .args(["--quiet", "--out"])
        .arg(&straight)
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_eq!(
        read(&straight.join("series.csv")),
        read(&out.join(name).join("series.csv")),
        "{name}: the resumed series differs from the straight run"
    );

    for plot in ["D.png", "theta.png", "yc.png"] {
        assert_eq!(png_size(&out.join(plot)), (900, 560), "{plot}");
    }
    // `softbead plot` draws the sweep's plots again.
    for plot in ["D.png", "theta.png", "yc.png"] {
        std::fs::remove_file(out.join(plot)).unwrap();
    }
    let again = softbead().arg("plot").arg(&out).output().unwrap();
    expect_code(&again, 0);
    for plot in ["D.png", "theta.png", "yc.png"] {
        assert_eq!(png_size(&out.join(plot)), (900, 560), "{plot}");
    }
    // A third run has nothing to do.
    let third = sweep_command()
        .arg(&sweep_file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&third, 0);
    assert!(
        String::from_utf8_lossy(&third.stderr).contains("(4 finished, 0 to resume, 0 to run)"),
        "{}",
        String::from_utf8_lossy(&third.stderr)
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sigterm_stops_every_running_case_with_a_checkpoint_and_the_rerun_finishes() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("sweep-term");
    // 400 steps a case: long enough that they are both running at the signal
    // even on a loaded machine, where one case's start (meshing) may lag behind.
    let sweep_file = write_file(
        &dir,
        "pair.toml",
        &format!(
            "{}[grid]\n\"particle.capillary\" = [0.05, 0.1]\n",
            tiny_set(20.0)
        ),
    );
    let out = dir.join("sweep");
    let names = ["capillary=0.05", "capillary=0.1"];
    let mut child = sweep_command()
        .arg(&sweep_file)
        .args(["--jobs", "2", "--quiet", "--out"])
        .arg(&out)
        .spawn()
        .unwrap();
    let started = Instant::now();
    while names.iter().any(|n| rows_so_far(&out.join(n)) < 3) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before the signal"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(child.id(), "TERM");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    // Every case still running when the signal arrives stops with a checkpoint; a
    // case may have finished first on a quiet machine (the cases are tiny), but
    // not both, since the sweep was still running.
    let (header, rows) = summary_csv(&out);
    let mut was_interrupted = Vec::new();
    for (row, name) in rows.iter().zip(names) {
        let steps: u64 = field(&header, row, "steps").parse().unwrap();
        match field(&header, row, "status") {
            "interrupted" => {
                assert_eq!(status_of(&out.join(name)).as_deref(), Some("interrupted"));
                assert!((3..400).contains(&steps), "{name}: {steps} steps");
                was_interrupted.push(true);
            }
            "finished" => {
                assert_eq!(steps, 400, "{name}");
                was_interrupted.push(false);
            }
            other => panic!("{name}: status {other}"),
        }
    }
    assert!(was_interrupted.contains(&true), "no case was interrupted");
    let rerun = sweep_command()
        .arg(&sweep_file)
        .args(["--jobs", "2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&rerun, 0);
    let (header, rows) = summary_csv(&out);
    for (row, interrupted) in rows.iter().zip(was_interrupted) {
        assert_eq!(field(&header, row, "status"), "finished");
        assert_eq!(field(&header, row, "steps"), "400");
        let sessions = if interrupted { "2" } else { "1" };
        assert_eq!(field(&header, row, "sessions"), sessions);
    }
    std::fs::remove_dir_all(dir).unwrap();
}
