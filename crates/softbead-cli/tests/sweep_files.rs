//! Sweep files: a bad one is refused with exit code 2 before anything runs
//! or is written, naming the file, the line, the key and what is allowed
//! (the config layer's own checks on every case's config); a good one lists
//! its cases, in order, under stable names.

mod run_support;
mod sweep_support;

use run_support::{expect_code, scratch, stderr};
use sweep_support::*;

struct Bad {
    name: &'static str,
    text: &'static str,
    expect: &'static [&'static str],
}

const BAD: &[Bad] = &[
    Bad {
        name: "unknown top-level key",
        text: "[grids]\n\"particle.capillary\" = [0.1]\n",
        expect: &[
            "s.toml, line 1: unknown key `grids` in the sweep file; did you mean `grid`?",
            "no `[grid]`",
        ],
    },
    Bad {
        name: "config section at the top",
        text: "[particle]\ncapillary = 0.1\n[grid]\n\"domain.confinement\" = [0.2]\n",
        expect: &["s.toml, line 1: unknown key `particle`", "`[base.particle]`"],
    },
    Bad {
        name: "unknown swept key",
        text: "[grid]\n\"particle.capilary\" = [0.1, 0.2]\n",
        expect: &[
            "s.toml, line 2: `grid`: unknown config key `particle.capilary`; did you mean \
             `particle.capillary`?",
        ],
    },
    Bad {
        name: "value out of range, on its own line",
        text: "[grid]\n\"particle.capillary\" = [\n  0.1,\n  7.5,\n]\n",
        expect: &[
            "s.toml, line 4: `particle.capillary` = 7.5 is out of range; allowed: > 0 and <= 5",
            "(in case capillary=7.5)",
        ],
    },
    Bad {
        name: "wrong type",
        text: "[grid]\n\"matrix.model\" = [\"newtonian\", 3]\n",
        expect: &[
            "s.toml, line 2: `matrix.model` expects a string, got the integer 3; allowed: one of \
             \"newtonian\", \"giesekus\", \"oldroyd-b\", \"ucm\"",
        ],
    },
    Bad {
        name: "unknown key in [set]",
        text: "[set]\n\"run.strian\" = 1\n[grid]\n\"particle.capillary\" = [0.1]\n",
        expect: &["s.toml, line 2: unknown key `run.strian`; did you mean `run.strain`?"],
    },
    Bad {
        name: "unknown key in an inline base",
        text: "[base.particle]\ncapilary = 0.1\n[grid]\n\"domain.confinement\" = [0.2]\n",
        expect: &["s.toml, line 2: unknown key `particle.capilary`; did you mean `particle.capillary`?"],
    },
    Bad {
        name: "a combination that breaks a rule",
        text: "[grid]\n\"domain.confinement\" = [0.2, 0.5]\n\"particle.initial_y\" = [0.3]\n",
        expect: &[
            "s.toml, line 3: `particle.initial_y` = 0.3 puts the particle too close to a wall",
            "(in case confinement=0.5_initial_y=0.3)",
        ],
    },
    Bad {
        name: "a relation with a [set] value",
        text: "[set]\n\"run.strain\" = 0.01\n[grid]\n\"run.dt\" = [0.005, 0.02]\n",
        expect: &["`run.dt` = 0.02 must be < `run.strain` = 0.01 (from s.toml, line 2)"],
    },
    Bad {
        name: "bad base file",
        text: "base = \"base.toml\"\n[grid]\n\"particle.capillary\" = [0.1]\n",
        expect: &["base.toml, line 2: `domain.confinement` = 2 is out of range"],
    },
    Bad {
        name: "syntax error",
        text: "[grid]\n\"particle.capillary\" = [0.1, 0.2\n",
        expect: &["s.toml, line", "TOML syntax error"],
    },
    Bad {
        name: "a model whose parameters conflict with it",
        text: "[grid]\n\"matrix.model\" = [\"ucm\"]\n",
        expect: &["s.toml, line 2", "must be 0 for \"ucm\"", "(in every case)"],
    },
    Bad {
        name: "slurm options",
        text: "[grid]\n\"particle.capillary\" = [0.1]\n[slurm]\ncpus_per_task = 0\nextra = [\"qos=x\"]\n",
        expect: &[
            "s.toml, line 4: `slurm.cpus_per_task` must be an integer >= 1",
            "s.toml, line 5: `slurm.extra` must be a list of one-line sbatch options",
        ],
    },
];

#[test]
fn bad_sweep_files_exit_two_naming_file_line_key_and_range() {
    let dir = scratch("sweep-bad");
    write_file(&dir, "base.toml", "[domain]\nconfinement = 2\n");
    let mut failures = Vec::new();
    for bad in BAD {
        let file = write_file(&dir, "s.toml", bad.text);
        let out = dir.join("out");
        let result = sweep_command()
            .current_dir(&dir)
            .arg("s.toml")
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let message = stderr(&result);
        if result.status.code() != Some(2) {
            failures.push(format!("{}: exit {:?}\n{message}", bad.name, result.status));
        }
        for e in bad.expect {
            if !message.contains(e) {
                failures.push(format!("{}: missing {e:?} in\n{message}", bad.name));
            }
        }
        if out.exists() {
            failures.push(format!("{}: wrote {}", bad.name, out.display()));
        }
        assert!(file.exists());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn list_shows_every_case_in_order_under_stable_names() {
    let dir = scratch("sweep-list");
    let file = write_file(
        &dir,
        "s.toml",
        "base = \"base.toml\"\n[set]\n\"run.strain\" = 0.5\n[grid]\n\
         \"domain.confinement\" = [0.2, 0.5]\nparticle.capillary = [0.05, 0.1, 0.2]\n",
    );
    write_file(&dir, "base.toml", "[mesh]\nsize_far = 1.5\n");
    let result = sweep_command()
        .arg(&file)
        .arg("--list")
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    expect_code(&result, 0);
    let text = String::from_utf8_lossy(&result.stdout).to_string();
    let names: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "confinement=0.2_capillary=0.05",
            "confinement=0.2_capillary=0.1",
            "confinement=0.2_capillary=0.2",
            "confinement=0.5_capillary=0.05",
            "confinement=0.5_capillary=0.1",
            "confinement=0.5_capillary=0.2",
        ]
    );
    assert!(text
        .lines()
        .skip(1)
        .all(|l| l.trim_start().starts_with("new")));
    assert!(!dir.join("out").exists(), "--list wrote files");

    // A bad --emit format or two directories are bad input too.
    for args in [
        vec!["--emit", "pbs"],
        vec!["--emit", "slurm", "a", "--out", "b"],
    ] {
        let result = sweep_command().arg(&file).args(&args).output().unwrap();
        expect_code(&result, 2);
    }
    let result = sweep_command()
        .arg(&file)
        .args(["--jobs", "0"])
        .output()
        .unwrap();
    expect_code(&result, 2);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_shipped_sweep_file_lists_its_cases() {
    // The sweep files in sweeps/ (the commands in the docs) plan without error.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("sweeps/") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_softbead"))
            .args(["sweep", path.to_str().unwrap(), "--list"])
            .output()
            .expect("softbead runs");
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        checked += 1;
    }
    assert!(checked >= 3, "{checked} sweep files");
}
