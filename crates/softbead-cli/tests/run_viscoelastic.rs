//! A particle in a viscoelastic liquid through `softbead run`: the ready case
//! runs (in reduced form) and writes the liquid's fields; a Giesekus liquid at
//! Wi = 3 runs a few strain units on a coarse mesh without breakdown, its
//! conformation positive definite at every step; a resumed viscoelastic run
//! repeats the uninterrupted one bit for bit (the conformation is part of the
//! checkpoint).

mod run_support;

use run_support::*;

const CASE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/giesekus.toml");

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

#[test]
fn the_giesekus_case_runs_in_reduced_form() {
    let dir = scratch("giesekus-case");
    let out = dir.join("case");
    let result = softbead()
        .args(["run", "--quiet", CASE, "--out"])
        .arg(&out)
        .args(TINY)
        .args(["--set", "run.strain=0.2"])
        .output()
        .unwrap();
    expect_code(&result, 0);
    let config = read(&out.join("config.toml"));
    assert!(config.contains("model = \"giesekus\""), "{config}");
    let (header, rows) = series_rows(&out);
    assert_eq!(rows.len(), 10);
    let c = column(&header, "min_eig_c");
    for r in &rows {
        let v: f64 = r[c].parse().unwrap();
        assert!(v > 0.0 && v < 1.0, "min_eig_c {v}");
    }
    let fields = read(&out.join("fields/fields_0001.vtu"));
    assert!(fields.contains("Name=\"polymer_stress\""));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn giesekus_at_weissenberg_3_runs_without_breakdown() {
    // Measured 2026-12-12 (release, one thread): 100 steps in 10.4 s, D 0.1042,
    // θ 35.6°, smallest eigenvalue of C 0.167, volume within 4e-9, no retries.
    let dir = scratch("giesekus-wi3");
    let out = dir.join("wi3");
    let result = softbead()
        .args(["run", "--quiet", CASE, "--out"])
        .arg(&out)
        .args([
            "--set",
            "matrix.weissenberg=3",
            "--set",
            "mesh.size_particle=0.5",
            "--set",
            "mesh.size_far=1.5",
            "--set",
            "run.strain=4",
            "--set",
            "run.stop_when_steady=false",
        ])
        .output()
        .unwrap();
    expect_code(&result, 0);
    let (header, rows) = series_rows(&out);
    assert_eq!(rows.len(), 100);
    let (d, c, vol) = (
        column(&header, "D"),
        column(&header, "min_eig_c"),
        column(&header, "volume"),
    );
    for r in &rows {
        let min_eig_c: f64 = r[c].parse().unwrap();
        assert!(min_eig_c > 0.0 && min_eig_c.is_finite(), "{r:?}");
        let volume: f64 = r[vol].parse().unwrap();
        assert!((volume - 1.0).abs() < 1e-5, "{r:?}");
    }
    let last_d: f64 = rows.last().unwrap()[d].parse().unwrap();
    assert!(last_d > 0.08 && last_d < 0.13, "D = {last_d}");
    let s = summary(&out);
    assert_eq!(s["status"], "finished");
    assert_eq!(s["dt_retries"], 0);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_resumed_viscoelastic_run_repeats_the_uninterrupted_one() {
    let dir = scratch("giesekus-resume");
    let straight = dir.join("straight");
    let resumed = dir.join("resumed");
    let run = |out: &std::path::Path, strain: &str| {
        softbead()
            .args(["run", "--quiet", CASE, "--out"])
            .arg(out)
            .args(TINY)
            .args(["--set", strain])
            .output()
            .unwrap()
    };
    expect_code(&run(&straight, "run.strain=0.2"), 0);
    expect_code(&run(&resumed, "run.strain=0.1"), 0);
    let result = resume_command(&resumed, &["--set", "run.strain=0.2"])
        .output()
        .unwrap();
    expect_code(&result, 0);
    assert_same_series(&straight, &resumed);
    std::fs::remove_dir_all(dir).unwrap();
}
