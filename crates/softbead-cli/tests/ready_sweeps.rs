//! The deformation studies in `sweeps/` in a reduced form: each sweep runs whole
//! (every case of its grid) on a coarse mesh for its first 0.4 strain units, and its
//! `summary.csv` must reproduce the numbers recorded from this code (D within 0.5 %,
//! θ within 0.2° of `tests/data/reduced-sweeps/NAME.csv`) and show the trend the
//! study is about: at every confinement D grows with Ca. About 2 minutes on 2 cores.
//! After a deliberate change of the numerics, record again with
//! `UPDATE_REDUCED=1 cargo test --release -p softbead-cli --test ready_sweeps`.

mod run_support;
mod sweep_support;

use run_support::{expect_code, scratch};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use sweep_support::{field, summary_csv, sweep_command};

/// The reduced form: a coarse mesh, the first 0.4 strain units (all of it start-up).
const REDUCED: [&str; 6] = [
    "mesh.size_particle=0.5",
    "mesh.size_far=1.5",
    "run.dt=0.05",
    "run.strain=0.4",
    "run.stop_when_steady=false",
    "run.output_every=0.4",
];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `sweeps/NAME.toml` reduced; (case → (Ca, confinement, D, θ)).
fn reduced_sweep(name: &str) -> BTreeMap<String, (f64, f64, f64, f64)> {
    let dir = scratch(&format!("reduced-{name}"));
    let out = dir.join("sweep");
    let mut command = sweep_command();
    command
        .arg(repo().join(format!("sweeps/{name}.toml")))
        .args(["--jobs", "2", "--quiet", "--out"])
        .arg(&out);
    for set in REDUCED {
        command.args(["--set", set]);
    }
    expect_code(&command.output().unwrap(), 0);
    let (header, rows) = summary_csv(&out);
    let number = |row: &[String], key: &str| -> f64 {
        let text = field(&header, row, key);
        text.parse()
            .unwrap_or_else(|_| panic!("{name}: {key} = {text:?}"))
    };
    let cases = rows
        .iter()
        .map(|row| {
            assert_eq!(field(&header, row, "status"), "finished", "{name}: {row:?}");
            let case = field(&header, row, "case").to_string();
            let values = (
                number(row, "particle.capillary"),
                number(row, "domain.confinement"),
                number(row, "D_final"),
                number(row, "theta_final_deg"),
            );
            (case, values)
        })
        .collect();
    std::fs::remove_dir_all(dir).unwrap();
    cases
}

/// Checks `cases` against `tests/data/reduced-sweeps/NAME.csv` (or records it).
fn check_recorded(name: &str, cases: &BTreeMap<String, (f64, f64, f64, f64)>) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/reduced-sweeps/{name}.csv"));
    if std::env::var_os("UPDATE_REDUCED").is_some() {
        let mut text = String::from("case,D_final,theta_final_deg\n");
        for (case, (_, _, d, theta)) in cases {
            text.push_str(&format!("{case},{d:.6},{theta:.3}\n"));
        }
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (record it with UPDATE_REDUCED=1)", path.display()));
    let recorded: BTreeMap<&str, (f64, f64)> = text
        .lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            (f[0], (f[1].parse().unwrap(), f[2].parse().unwrap()))
        })
        .collect();
    assert_eq!(
        recorded.keys().copied().collect::<Vec<_>>(),
        cases.keys().map(String::as_str).collect::<Vec<_>>(),
        "{name}: the recorded cases"
    );
    for (case, (_, _, d, theta)) in cases {
        let (d0, theta0) = recorded[case.as_str()];
        assert!(
            (d / d0 - 1.0).abs() < 0.005,
            "{name} {case}: D = {d}, recorded {d0}"
        );
        assert!(
            (theta - theta0).abs() < 0.2,
            "{name} {case}: theta = {theta}, recorded {theta0}"
        );
    }
}

/// At every confinement, D grows with Ca.
fn check_trend(name: &str, cases: &BTreeMap<String, (f64, f64, f64, f64)>) {
    let mut by_confinement: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for &(ca, confinement, d, _) in cases.values() {
        by_confinement
            .entry(format!("{confinement}"))
            .or_default()
            .push((ca, d));
    }
    for (confinement, mut curve) in by_confinement {
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(
            curve.windows(2).all(|w| w[1].1 > w[0].1),
            "{name}: D not rising with Ca at confinement {confinement}: {curve:?}"
        );
    }
}

/// The whole reduced check of `sweeps/NAME.toml`, a grid of `num_cases`.
fn check_reduced_sweep(name: &str, num_cases: usize) {
    let cases = reduced_sweep(name);
    assert_eq!(cases.len(), num_cases, "{name}");
    check_trend(name, &cases);
    check_recorded(name, &cases);
}

#[test]
fn the_newtonian_deformation_sweep_reproduces_its_reduced_numbers() {
    check_reduced_sweep("deformation-vs-ca", 15);
}

#[test]
fn the_giesekus_deformation_sweep_reproduces_its_reduced_numbers() {
    check_reduced_sweep("giesekus-deformation-vs-ca", 12);
}
