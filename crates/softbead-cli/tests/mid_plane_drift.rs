//! The reproducer of the mid-plane drift in a viscoelastic liquid, as a regression
//! check (docs/VALIDATION.md, "Mid-plane drift in a viscoelastic liquid"): the
//! particle of `cases/migration-giesekus.toml` in an Oldroyd-B liquid (Wi 2, Ca
//! 0.02) started on the mid-plane moved at −1.3e-3 H per strain unit on the
//! unsymmetric mesh; on the point-symmetric initial mesh it must stay within
//! 1e-5 H per strain unit between strain 6 and 12 (recorded: 3.0e-10). The UCM
//! variant, which broke down at strain 2.4 before the liquid's DEVSS-G viscosity,
//! must run to strain 12 as well, and stay on the mid-plane through its two
//! remeshes (at strain 6.2 and 9.8), which keep the mesh point-symmetric
//! (recorded: 2.5e-9 H per strain unit). About 3 minutes on 2 cores.

mod run_support;

use run_support::*;

/// Runs the reproducer with `extra` settings and returns `(strain, y_c/H,
/// remeshes)` per step.
fn trajectory(dir: &std::path::Path, name: &str, extra: &[&str]) -> Vec<(f64, f64, u64)> {
    let case = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/migration-giesekus.toml"
    );
    let out = dir.join(name);
    let mut command = softbead();
    command.args(["run", case, "--quiet", "--out"]).arg(&out);
    for setting in [
        "matrix.model=oldroyd-b",
        "matrix.mobility=0",
        "matrix.weissenberg=2",
        "particle.capillary=0.02",
        "particle.initial_y=0",
        "run.strain=12",
        "run.output_every=12",
    ]
    .iter()
    .chain(extra)
    {
        command.args(["--set", setting]);
    }
    let result = command.env("RAYON_NUM_THREADS", "1").output().unwrap();
    expect_code(&result, 0);
    let (header, rows) = series_rows(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (s, y, m) = (col("strain"), col("y_c_over_H"), col("remeshes"));
    rows.iter()
        .map(|r| {
            (
                r[s].parse().unwrap(),
                r[y].parse().unwrap(),
                r[m].parse().unwrap(),
            )
        })
        .collect()
}

/// `y_c/H` at the row nearest to `strain`.
fn height_at(rows: &[(f64, f64, u64)], strain: f64) -> f64 {
    rows.iter()
        .min_by(|a, b| (a.0 - strain).abs().total_cmp(&(b.0 - strain).abs()))
        .unwrap()
        .1
}

/// The bounds on one run of the reproducer (`extra` settings on top): to strain
/// 12 with `remeshes` remeshes, within 1e-5 H per strain unit of the mid-plane
/// between strain 6 and 12, and `|y_c/H| ≤ 1e-5·strain` throughout.
fn check_stays(name: &str, extra: &[&str], remeshes: u64) {
    let dir = scratch(&format!("mid-plane-drift-{name}"));
    let rows = trajectory(&dir, name, extra);
    let last = rows.last().unwrap();
    assert!(
        (last.0 - 12.0).abs() < 1e-9,
        "{name}: ended at strain {}",
        last.0
    );
    assert_eq!(last.2, remeshes, "{name}: remeshes");
    let speed = (height_at(&rows, 12.0) - height_at(&rows, 6.0)) / 6.0;
    assert!(speed.abs() <= 1e-5, "{name}: {speed:e} H per strain unit");
    for (strain, y, _) in &rows {
        assert!(
            y.abs() <= 1e-5 * strain.max(1.0),
            "{name}: y_c/H {y:e} at {strain}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_reproducer_stays_on_the_mid_plane() {
    check_stays("oldroyd-b", &[], 0);
}

#[test]
fn its_ucm_variant_stays_on_the_mid_plane_through_two_remeshes() {
    check_stays("ucm", &["matrix.model=ucm", "matrix.solvent_fraction=0"], 2);
}
