//! `softbead migration`: a tiny Newtonian case at three heights gives the files
//! and signs its contract promises (docs/SWEEPS.md, "Migration velocity against
//! height"), a rerun has nothing to run, and bad input exits 2.

mod run_support;
mod sweep_support;

use run_support::scratch;
use std::path::Path;
use std::process::Command;
use sweep_support::png_size;

/// The tiny case: coarse mesh, 40 steps of 0.025 (the mid-plane start does not
/// remesh before strain 1, so it keeps the symmetric mesh).
const TINY: [&str; 5] = [
    "mesh.size_particle=0.5",
    "mesh.size_far=1.5",
    "run.dt=0.025",
    "run.strain=1.0",
    "run.output_every=10",
];

fn migration(out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_softbead"));
    c.arg("migration")
        .arg("--out")
        .arg(out)
        .args(["--jobs", "2", "--quiet"])
        .env("RAYON_NUM_THREADS", "1");
    for s in TINY {
        c.args(["--set", s]);
    }
    c.args(extra);
    c
}

/// `migration.csv` as rows of (column → field).
fn rows(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("migration.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        [
            "y_over_H",
            "velocity",
            "velocity_error",
            "D",
            "theta_deg",
            "strain",
            "status"
        ]
    );
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, f)| (h.to_string(), f.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn three_heights_give_a_still_mid_plane_a_downward_speed_above_it_and_a_stable_mid_plane() {
    let out = scratch("migration-heights").join("m");
    let o = migration(&out, &["--heights", "0,0.1,0.2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&out);
    assert_eq!(rows.len(), 3);
    let num = |r: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
    };
    // On the mid-plane the point-symmetric mesh keeps y_c at round-off.
    assert!(num(&rows[0], "y_over_H").abs() < 1e-6);
    assert!(num(&rows[0], "velocity").abs() <= 1e-5, "{:?}", rows[0]);
    assert_eq!(rows[0]["status"], "mid-plane");
    for r in &rows[1..] {
        assert!(num(r, "velocity") < 0.0, "{r:?}");
        assert!(num(r, "velocity_error") >= 0.0);
        assert!(num(r, "D") > 0.0 && num(r, "strain") >= 1.0 - 1e-9);
        assert!(["resolved", "unresolved"].contains(&r["status"].as_str()));
    }
    assert!(num(&rows[1], "y_over_H") < num(&rows[2], "y_over_H"));
    let eq: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("equilibria.json")).unwrap())
            .unwrap();
    let first = &eq.as_array().unwrap()[0];
    assert_eq!(first["y_over_H"], 0.0);
    assert_eq!(first["by_symmetry"], true);
    // Newtonian: towards the mid-plane above it, where resolved.
    let resolved_above = rows[1..].iter().any(|r| r["status"] == "resolved");
    if resolved_above {
        assert_eq!(first["stable"], true, "{eq}");
    }
    assert!(png_size(&out.join("migration.png")).0 > 0);
    assert!(out.join("summary.csv").is_file());

    // Again: nothing to run, the same curve.
    let before = std::fs::read(out.join("migration.csv")).unwrap();
    let o = migration(&out, &["--heights", "0,0.1,0.2"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read(out.join("migration.csv")).unwrap(), before);
}

#[test]
fn bad_heights_and_windows_exit_2_and_write_nothing() {
    let tmp = scratch("migration-bad");
    for (args, says) in [
        (vec!["--heights", "0.1,0.1"], "repeated"),
        (vec!["--heights", "0.1", "--from", "1"], "--from 1"),
        (vec!["--heights", "0.6"], "particle.initial_y"),
        (vec!["--heights", "x"], "invalid"),
    ] {
        let out = tmp.join("bad");
        let o = migration(&out, &args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

#[test]
fn two_meshes_of_one_height_make_one_row_whose_error_holds_their_scatter() {
    let out = scratch("migration-seeds").join("m");
    let o = migration(&out, &["--heights", "0.1", "--seeds", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&out);
    assert_eq!(rows.len(), 1);
    let (_, cases) = sweep_support::summary_csv(&out);
    assert_eq!(cases.len(), 2, "one case per mesh seed");
    // The two runs' own velocities, from their series.
    let v_of = |name: &str| -> f64 {
        let text = std::fs::read_to_string(out.join(name).join("series.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let (s, y) = (
            header.iter().position(|h| *h == "strain").unwrap(),
            header.iter().position(|h| *h == "y_c_over_H").unwrap(),
        );
        let pts: Vec<(f64, f64)> = lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[s].parse().unwrap(), f[y].parse().unwrap())
            })
            .collect();
        softbead::analysis::migration::fit_velocity(&pts, 0.5, 1.0 + 1e-9)
            .unwrap()
            .velocity
    };
    let (a, b) = (v_of("initial_y=0.1_seed=1"), v_of("initial_y=0.1_seed=2"));
    assert_ne!(a, b, "two meshes");
    let v: f64 = rows[0]["velocity"].parse().unwrap();
    let e: f64 = rows[0]["velocity_error"].parse().unwrap();
    assert!((v - 0.5 * (a + b)).abs() < 1e-12 * v.abs().max(1e-12));
    // error ≥ the standard error of the mean of two: |a − b|/2.
    assert!(e >= 0.5 * (a - b).abs() * (1.0 - 1e-9), "{e} vs {a}, {b}");
}
