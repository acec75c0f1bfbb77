//! Choosing the run directory (never losing an earlier run) and refusing bad
//! input with exit code 2.

mod run_support;

use run_support::*;

#[test]
fn an_existing_non_empty_out_is_refused_unless_forced() {
    let dir = scratch("refuse");
    let out = dir.join("taken");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("series.csv"), "an earlier run\n").unwrap();
    std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
    let result = run_tiny(&out, &["--set", "run.strain=0.04"]);
    expect_code(&result, 2);
    let message = stderr(&result);
    assert!(message.contains("not empty"), "{message}");
    assert!(message.contains("--force"), "{message}");
    assert_eq!(read(&out.join("series.csv")), "an earlier run\n");

    // An empty directory is fine.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    expect_code(&run_tiny(&empty, &["--set", "run.strain=0.04"]), 0);

    // --force replaces the run's files and leaves the others alone.
    let result = run_tiny(&out, &["--set", "run.strain=0.04", "--force"]);
    expect_code(&result, 0);
    assert!(read(&out.join("series.csv")).starts_with("step,strain,"));
    assert_eq!(read(&out.join("notes.txt")), "mine\n");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn default_directories_are_numbered_after_the_config_file() {
    let dir = scratch("default-dirs");
    std::fs::write(dir.join("my-case.toml"), "[run]\nstrain = 0.04\n").unwrap();
    for _ in 0..2 {
        let result = softbead()
            .current_dir(&dir)
            .args(["run", "--quiet", "my-case.toml"])
            .args(TINY)
            .output()
            .unwrap();
        expect_code(&result, 0);
    }
    assert!(dir.join("runs/my-case/series.csv").is_file());
    assert!(dir.join("runs/my-case-2/series.csv").is_file());
    assert!(!dir.join("runs/my-case-3").exists());
    // Without a config file: runs/default.
    let result = softbead()
        .current_dir(&dir)
        .args(["run", "--quiet"])
        .args(TINY)
        .args(["--set", "run.strain=0.04"])
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert!(dir.join("runs/default/summary.json").is_file());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn config_errors_exit_with_code_two_and_write_nothing() {
    let dir = scratch("config-errors");
    let out = dir.join("never");
    std::fs::write(dir.join("bad.toml"), "[particle]\ncapillary = -1\n").unwrap();
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            vec![dir.join("bad.toml").display().to_string()],
            &["bad.toml, line 2", "`particle.capillary`", "> 0 and <= 5"],
        ),
        (
            vec![dir.join("missing.toml").display().to_string()],
            &["missing.toml", "cannot read"],
        ),
        (
            vec!["--set".into(), "run.dtt=0.1".into()],
            &["unknown key `run.dtt`", "did you mean `run.dt`?"],
        ),
        (
            vec![
                "--set".into(),
                "matrix.model=oldroyd-b".into(),
                "--set".into(),
                "matrix.mobility=0.2".into(),
            ],
            &[
                "`matrix.mobility` must be 0 for \"oldroyd-b\"",
                "Oldroyd-B has no mobility",
            ],
        ),
    ];
    for (args, expected) in cases {
        let result = softbead()
            .args(["run", "--out"])
            .arg(&out)
            .args(&args)
            .output()
            .unwrap();
        expect_code(&result, 2);
        let message = stderr(&result);
        for e in expected {
            assert!(message.contains(e), "{args:?}: {message:?} lacks {e:?}");
        }
        assert!(!out.exists(), "{args:?} created the run directory");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn resume_refuses_bad_directories_and_keys() {
    let dir = scratch("resume-errors");
    let result = softbead()
        .args(["resume"])
        .arg(dir.join("nothing-here"))
        .output()
        .unwrap();
    expect_code(&result, 2);
    assert!(stderr(&result).contains("no such run directory"));

    let out = dir.join("run");
    // 10 steps; the last checkpoint at step 8 (strain 0.16).
    expect_code(&run_tiny(&out, &["--set", "run.strain=0.2"]), 0);
    let result = softbead()
        .arg("resume")
        .arg(&out)
        .args(["--set", "particle.capillary=0.2"])
        .output()
        .unwrap();
    expect_code(&result, 2);
    let message = stderr(&result);
    assert!(
        message.contains("cannot be changed when resuming"),
        "{message}"
    );
    let result = softbead()
        .arg("resume")
        .arg(&out)
        .args(["--set", "run.strain=0.1"])
        .output()
        .unwrap();
    expect_code(&result, 2);
    assert!(stderr(&result).contains("can only go on"));
    // An edited config that no longer matches the checkpoint.
    let config = read(&out.join("config.toml")).replace("capillary = 0.1", "capillary = 0.3");
    std::fs::write(out.join("config.toml"), config).unwrap();
    let result = softbead().arg("resume").arg(&out).output().unwrap();
    expect_code(&result, 2);
    assert!(stderr(&result).contains("no longer matches the checkpoint"));
    std::fs::remove_dir_all(dir).unwrap();
}
