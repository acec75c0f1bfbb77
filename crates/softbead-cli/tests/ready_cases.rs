//! The built-in default case's numbers, as a regression check: `softbead run` with
//! no config runs `cases/default.toml` (Ca 0.1, confinement 0.5, coarse mesh) until
//! steady, and its steady D and θ must stay where docs/VALIDATION.md records them
//! (D 0.1515, θ 38.8°, measured 2026-12-12), within a fraction of the ripple.
//! About 2 minutes on 2 cores.

mod run_support;

use run_support::*;

#[test]
fn the_default_case_reaches_its_recorded_steady_state() {
    let dir = scratch("default-case-numbers");
    let out = dir.join("run");
    let result = softbead()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    expect_code(&result, 0);
    let s = summary(&out);
    assert_eq!(s["status"], "steady", "{s}");
    let steady = &s["steady_values"];
    let d = steady["D"].as_f64().unwrap();
    let theta = steady["theta_deg"].as_f64().unwrap();
    assert!((d / 0.1515 - 1.0).abs() < 0.005, "D = {d}");
    assert!((theta - 38.8).abs() < 0.3, "theta = {theta}");
    let strain = steady["strain"].as_f64().unwrap();
    assert!(strain < 20.0, "steady at strain {strain}");
    // Volume and symmetry over the run.
    let (header, rows) = series_rows(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (v, y) = (col("volume"), col("y_c"));
    for r in &rows {
        let volume: f64 = r[v].parse().unwrap();
        assert!((volume - 1.0).abs() < 1e-4, "volume {volume}");
    }
    let y_end: f64 = rows.last().unwrap()[y].parse().unwrap();
    assert!(y_end.abs() < 3e-3, "y_c = {y_end}");
    std::fs::remove_dir_all(dir).unwrap();
}
