//! Bad config inputs: each must be refused with a message that names where
//! the value came from, the key and what is allowed.

use softbead_cli::config;

use config::{resolve, resolve_bytes, IssueKind};

struct Case {
    name: &'static str,
    text: &'static str,
    sets: &'static [&'static str],
    /// Every one of these must appear in the message.
    expect: &'static [&'static str],
}

const CASES: &[Case] = &[
    Case {
        name: "confinement zero",
        text: "[domain]\nconfinement = 0.0\n",
        sets: &[],
        expect: &[
            "case.toml, line 2",
            "`domain.confinement`",
            "= 0.0",
            "> 0 and < 1",
        ],
    },
    Case {
        name: "confinement one",
        text: "[domain]\nconfinement = 1\n",
        sets: &[],
        expect: &["`domain.confinement`", "= 1", "> 0 and < 1"],
    },
    Case {
        name: "confinement leaves no room",
        text: "[domain]\nconfinement = 0.95\n",
        sets: &[],
        expect: &["`domain.confinement` = 0.95", "no room", "<= 0.90909"],
    },
    Case {
        name: "box too short",
        text: "[domain]\nlength_x = 3.5\n",
        sets: &[],
        expect: &["`domain.length_x`", "3.5", ">= 4 and <= 100"],
    },
    Case {
        name: "box too wide",
        text: "[domain]\nlength_z = 101\n",
        sets: &[],
        expect: &["`domain.length_z`", "101", ">= 4 and <= 100"],
    },
    Case {
        name: "capillary negative",
        text: "[particle]\ncapillary = -0.1\n",
        sets: &[],
        expect: &["`particle.capillary`", "-0.1", "> 0 and <= 5"],
    },
    Case {
        name: "capillary negative zero",
        text: "[particle]\ncapillary = -0.0\n",
        sets: &[],
        expect: &["`particle.capillary`", "-0.0", "> 0 and <= 5"],
    },
    Case {
        name: "capillary too large",
        text: "[particle]\ncapillary = 5.5\n",
        sets: &[],
        expect: &["`particle.capillary`", "5.5", "> 0 and <= 5"],
    },
    Case {
        name: "capillary nan",
        text: "[particle]\ncapillary = nan\n",
        sets: &[],
        expect: &[
            "`particle.capillary`",
            "nan",
            "not a finite number",
            "> 0 and <= 5",
        ],
    },
    Case {
        name: "capillary inf by --set",
        text: "",
        sets: &["particle.capillary=inf"],
        expect: &[
            "--set particle.capillary=inf",
            "`particle.capillary`",
            "inf",
            "finite",
        ],
    },
    Case {
        name: "capillary minus inf",
        text: "[particle]\ncapillary = -inf\n",
        sets: &[],
        expect: &["`particle.capillary`", "-inf", "finite", "> 0 and <= 5"],
    },
    Case {
        name: "capillary a string",
        text: "[particle]\ncapillary = \"small\"\n",
        sets: &[],
        expect: &[
            "`particle.capillary`",
            "expects a number",
            "\"small\"",
            "> 0 and <= 5",
        ],
    },
    Case {
        name: "capillary misspelt",
        text: "[particle]\ncapilary = 0.1\n",
        sets: &[],
        expect: &[
            "line 2",
            "`particle.capilary`",
            "did you mean `particle.capillary`?",
        ],
    },
    Case {
        name: "initial_y too close to the wall",
        text: "[particle]\ninitial_y = 0.3\n",
        sets: &[],
        expect: &[
            "`particle.initial_y` = 0.3",
            "`domain.confinement` = 0.5",
            "-0.225 <= initial_y <= 0.225",
        ],
    },
    Case {
        name: "initial_y fine until confinement is raised",
        text: "[particle]\ninitial_y = -0.1\n",
        sets: &["domain.confinement=0.8"],
        expect: &[
            "`particle.initial_y` = -0.1",
            "`domain.confinement` = 0.8",
            "0.06",
        ],
    },
    Case {
        name: "model unknown",
        text: "[matrix]\nmodel = \"maxwell\"\n",
        sets: &[],
        expect: &[
            "`matrix.model`",
            "\"maxwell\"",
            "\"newtonian\", \"giesekus\", \"oldroyd-b\", \"ucm\"",
        ],
    },
    Case {
        name: "model misspelt by --set",
        text: "",
        sets: &["matrix.model=Giesekuss"],
        expect: &[
            "--set matrix.model=Giesekuss",
            "`matrix.model`",
            "did you mean \"giesekus\"?",
        ],
    },
    Case {
        name: "model not a string",
        text: "[matrix]\nmodel = 3\n",
        sets: &[],
        expect: &[
            "`matrix.model`",
            "expects a string",
            "the integer 3",
            "\"ucm\"",
        ],
    },
    Case {
        name: "ucm with solvent",
        text: "[matrix]\nmodel = \"ucm\"\nsolvent_fraction = 0.3\n",
        sets: &[],
        expect: &[
            "`matrix.solvent_fraction` = 0.3",
            "`matrix.model` = \"ucm\"",
            "must be 0",
        ],
    },
    Case {
        name: "ucm with default solvent",
        text: "",
        sets: &["matrix.model=ucm"],
        expect: &[
            "`matrix.solvent_fraction` = 0.5 (the default)",
            "\"ucm\"",
            "must be 0",
        ],
    },
    Case {
        name: "oldroyd-b with mobility",
        text: "[matrix]\nmodel = \"oldroyd-b\"\nmobility = 0.2\n",
        sets: &[],
        expect: &[
            "`matrix.mobility` = 0.2",
            "`matrix.model` = \"oldroyd-b\"",
            "must be 0",
        ],
    },
    Case {
        name: "giesekus without mobility",
        text: "[matrix]\nmodel = \"giesekus\"\n",
        sets: &[],
        expect: &["`matrix.mobility` = 0.0", "\"giesekus\"", "must be > 0"],
    },
    Case {
        name: "giesekus with zero weissenberg",
        text: "[matrix]\nmodel = \"giesekus\"\nmobility = 0.2\nweissenberg = 0\n",
        sets: &[],
        expect: &["`matrix.weissenberg` = 0.0", "\"giesekus\"", "must be > 0"],
    },
    Case {
        name: "newtonian with mobility",
        text: "",
        sets: &["matrix.mobility=0.3"],
        expect: &["`matrix.mobility` = 0.3", "\"newtonian\"", "must be 0"],
    },
    Case {
        name: "mobility one",
        text: "[matrix]\nmodel = \"giesekus\"\nmobility = 1.0\n",
        sets: &[],
        expect: &["`matrix.mobility`", "1.0", ">= 0 and < 1"],
    },
    Case {
        name: "weissenberg too large",
        text: "[matrix]\nweissenberg = 1e3\n",
        sets: &[],
        expect: &["`matrix.weissenberg`", "1000.0", ">= 0 and <= 100"],
    },
    Case {
        name: "solvent fraction one",
        text: "[matrix]\nsolvent_fraction = 1\n",
        sets: &[],
        expect: &["`matrix.solvent_fraction`", "= 1", ">= 0 and < 1"],
    },
    Case {
        name: "strain zero",
        text: "[run]\nstrain = 0\n",
        sets: &[],
        expect: &["`run.strain`", "= 0", "> 0 and <= 10000"],
    },
    Case {
        name: "strain huge",
        text: "[run]\nstrain = 1e300\n",
        sets: &[],
        expect: &["`run.strain`", "1e300", "> 0 and <= 10000"],
    },
    Case {
        name: "dt too large",
        text: "[run]\ndt = 0.6\n",
        sets: &[],
        expect: &["`run.dt`", "0.6", "> 0 and <= 0.5"],
    },
    Case {
        name: "dt not below strain",
        text: "[run]\nstrain = 0.2\ndt = 0.2\n",
        sets: &[],
        expect: &["line 3", "`run.dt` = 0.2", "< `run.strain` = 0.2"],
    },
    Case {
        name: "output_every zero",
        text: "[run]\noutput_every = 0.0\n",
        sets: &[],
        expect: &["`run.output_every`", "0.0", "> 0"],
    },
    Case {
        name: "checkpoint_every zero",
        text: "[run]\ncheckpoint_every = 0\n",
        sets: &[],
        expect: &["`run.checkpoint_every`", "= 0", ">= 1"],
    },
    Case {
        name: "checkpoint_every fractional",
        text: "[run]\ncheckpoint_every = 2.5\n",
        sets: &[],
        expect: &[
            "`run.checkpoint_every`",
            "expects an integer",
            "2.5",
            ">= 1",
        ],
    },
    Case {
        name: "checkpoint_every beyond u32",
        text: "[run]\ncheckpoint_every = 9_000_000_000\n",
        sets: &[],
        expect: &["`run.checkpoint_every`", "9000000000", "<= 4294967295"],
    },
    Case {
        name: "steady tolerance negative",
        text: "[run]\nsteady_tolerance = -1e-3\n",
        sets: &[],
        expect: &["`run.steady_tolerance`", "-0.001", "> 0"],
    },
    Case {
        name: "stop_when_steady a string",
        text: "",
        sets: &["run.stop_when_steady=yes"],
        expect: &["`run.stop_when_steady`", "expects true or false", "\"yes\""],
    },
    Case {
        name: "size_particle at the open bound",
        text: "[mesh]\nsize_particle = 0.02\n",
        sets: &[],
        expect: &["`mesh.size_particle`", "0.02", "> 0.02 and <= 1"],
    },
    Case {
        name: "size_far below size_particle",
        text: "[mesh]\nsize_particle = 0.5\nsize_far = 0.4\n",
        sets: &[],
        expect: &["`mesh.size_far` = 0.4", ">= `mesh.size_particle` = 0.5"],
    },
    Case {
        name: "size_far too large",
        text: "[mesh]\nsize_far = 3\n",
        sets: &[],
        expect: &["`mesh.size_far`", "3", "> 0 and <= 2"],
    },
    Case {
        name: "grading distance negative",
        text: "[mesh]\ngrading_distance = -2\n",
        sets: &[],
        expect: &["`mesh.grading_distance`", "-2", "> 0"],
    },
    Case {
        name: "remesh quality one",
        text: "[mesh]\nremesh_quality = 1.0\n",
        sets: &[],
        expect: &["`mesh.remesh_quality`", "1.0", "> 0 and < 1"],
    },
    Case {
        name: "min quality above remesh quality",
        text: "[mesh]\nmin_quality = 0.2\n",
        sets: &[],
        expect: &[
            "`mesh.min_quality` = 0.2",
            "<= `mesh.remesh_quality` = 0.15 (the default)",
        ],
    },
    Case {
        name: "stokes solver unknown",
        text: "[solver]\nstokes = \"lu\"\n",
        sets: &[],
        expect: &[
            "`solver.stokes`",
            "\"lu\"",
            "\"auto\", \"direct\", \"iterative\"",
        ],
    },
    Case {
        name: "rtol too loose",
        text: "[solver]\nrtol = 0.1\n",
        sets: &[],
        expect: &["`solver.rtol`", "0.1", "> 0 and <= 0.01"],
    },
    Case {
        name: "rtol a date",
        text: "[solver]\nrtol = 1979-05-27\n",
        sets: &[],
        expect: &["`solver.rtol`", "expects a number", "date-time 1979-05-27"],
    },
    Case {
        name: "unknown section",
        text: "[particles]\ncapillary = 0.1\n",
        sets: &[],
        expect: &[
            "line 1",
            "unknown section `[particles]`",
            "did you mean `[particle]`?",
        ],
    },
    Case {
        name: "key in the wrong section",
        text: "[domain]\ncapillary = 0.1\n",
        sets: &[],
        expect: &["`domain.capillary`", "did you mean `particle.capillary`?"],
    },
    Case {
        name: "key outside any section",
        text: "capillary = 0.1\n",
        sets: &[],
        expect: &[
            "unknown key `capillary`",
            "did you mean `particle.capillary`?",
        ],
    },
    Case {
        name: "section that is not a table",
        text: "mesh = 0.2\n",
        sets: &[],
        expect: &["`mesh` must be a section", "the number 0.2"],
    },
    Case {
        name: "unknown key by --set",
        text: "",
        sets: &["run.strian=5"],
        expect: &[
            "--set run.strian=5",
            "unknown key `run.strian`",
            "did you mean `run.strain`?",
        ],
    },
    Case {
        name: "--set without a section",
        text: "",
        sets: &["weissenberg=2"],
        expect: &[
            "unknown key `weissenberg`",
            "did you mean `matrix.weissenberg`?",
        ],
    },
    Case {
        name: "--set of a whole section",
        text: "",
        sets: &["particle={ capillary = 0.2 }"],
        expect: &["`particle` is a section", "section.key=value"],
    },
    Case {
        name: "--set without '='",
        text: "",
        sets: &["particle.capillary"],
        expect: &["--set particle.capillary", "no `=`", "section.key=value"],
    },
    Case {
        name: "--set value of the wrong type",
        text: "",
        sets: &["domain.length_x=[8, 8]"],
        expect: &[
            "`domain.length_x`",
            "expects a number",
            "the array [8, 8]",
            ">= 4 and <= 100",
        ],
    },
    Case {
        name: "--set wins, and is the one blamed",
        text: "[particle]\ncapillary = 0.2\n",
        sets: &["particle.capillary=7"],
        expect: &[
            "--set particle.capillary=7",
            "`particle.capillary` = 7",
            "<= 5",
        ],
    },
    Case {
        name: "nested table for a number",
        text: "[domain.confinement]\nvalue = 0.5\n",
        sets: &[],
        expect: &[
            "`domain.confinement`",
            "expects a number",
            "the table",
            "> 0 and < 1",
        ],
    },
    Case {
        name: "syntax error",
        text: "[particle]\ncapillary = 0.1.2\n",
        sets: &[],
        expect: &[
            "case.toml, line 2, column 16",
            "TOML syntax error",
            "capillary = 0.1.2",
        ],
    },
    Case {
        name: "unterminated string",
        text: "[matrix]\nmodel = \"ucm\n",
        sets: &[],
        expect: &["case.toml, line 2", "TOML syntax error"],
    },
    Case {
        name: "duplicate key",
        text: "[run]\ndt = 0.01\ndt = 0.02\n",
        sets: &[],
        expect: &["case.toml, line 3", "TOML syntax error"],
    },
    Case {
        name: "integer overflow",
        text: "[domain]\nlength_x = 99999999999999999999\n",
        sets: &[],
        expect: &["case.toml, line 2, column 12", "TOML syntax error"],
    },
    Case {
        name: "float overflow",
        text: "[domain]\nlength_x = 1e400\n",
        sets: &[],
        expect: &["case.toml, line 2, column 12", "TOML syntax error"],
    },
];

#[test]
fn every_bad_input_is_refused_with_key_and_range() {
    assert!(CASES.len() >= 25, "only {} cases", CASES.len());
    let mut failures = Vec::new();
    for case in CASES {
        let sets: Vec<String> = case.sets.iter().map(|s| s.to_string()).collect();
        match resolve(case.text, "case.toml", &sets) {
            Ok(_) => failures.push(format!("{}: accepted", case.name)),
            Err(e) => {
                let msg = e.to_string();
                if std::env::var_os("SHOW_CONFIG_MESSAGES").is_some() {
                    println!("--- {}\n{msg}", case.name);
                }
                for want in case.expect {
                    if !msg.contains(want) {
                        failures.push(format!("{}: {want:?} missing from:\n{msg}", case.name));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = "[particle]\ncapillary = 9\ncapilary = 0.1\n[mesh]\nsize_far = 5\n";
    let e = resolve(text, "many.toml", &["run.dt=1".to_string()]).unwrap_err();
    assert_eq!(e.issues().len(), 4, "{e}");
    let msg = e.to_string();
    assert!(msg.starts_with("4 problems in the configuration:"), "{msg}");
    for want in [
        "particle.capillary",
        "particle.capilary",
        "mesh.size_far",
        "run.dt",
    ] {
        assert!(msg.contains(want), "{want} missing from {msg}");
    }
}

#[test]
fn long_lists_of_problems_are_cut() {
    let text: String = (0..100).map(|i| format!("bogus_{i} = {i}\n")).collect();
    let e = resolve(&text, "bogus.toml", &[]).unwrap_err();
    assert_eq!(e.issues().len(), 100);
    let msg = e.to_string();
    assert!(msg.contains("... and 80 more"), "{msg}");
    assert!(msg.lines().count() < 30);
}

#[test]
fn invalid_utf8_names_the_position() {
    let e = resolve_bytes(b"[domain]\nconf\xffinement = 0.5\n", "bin.toml", &[]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("bin.toml, line 2, column 5"), "{msg}");
    assert!(msg.contains("not UTF-8"), "{msg}");
    assert!(matches!(
        e.issues()[0].kind,
        IssueKind::NotUtf8 {
            byte_offset: 13,
            column: 5
        }
    ));
}

#[test]
fn syntax_error_has_line_and_column() {
    let e = resolve("\n\n[run]\nstrain = = 3\n", "s.toml", &[]).unwrap_err();
    let issue = &e.issues()[0];
    assert_eq!(
        issue.origin,
        config::Origin::File {
            name: "s.toml".into(),
            line: Some(4)
        }
    );
    assert!(
        matches!(issue.kind, IssueKind::Syntax { column: 10, .. }),
        "{e}"
    );
}

#[test]
fn huge_values_and_arguments_are_shortened_in_messages() {
    let long = "x".repeat(10_000);
    let text = format!("[matrix]\nmodel = \"{long}\"\n");
    let e = resolve(&text, "long.toml", &[format!("{long}={long}")]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.len() < 1_000, "{} bytes", msg.len());
    assert!(msg.contains("..."));
}

#[test]
fn control_characters_are_escaped_in_messages() {
    let e = resolve("", "c.toml", &["run.\u{1b}[31mdt=1".to_string()]).unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains('\u{1b}'), "{msg:?}");
}

#[test]
fn unreadable_files_are_named() {
    let dir = std::env::temp_dir().join(format!("softbead-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing.toml");
    let msg = config::resolve_file(&missing, &[]).unwrap_err().to_string();
    assert!(msg.contains("missing.toml"), "{msg}");
    assert!(msg.contains("cannot read the config file"), "{msg}");
    // A directory is not a file either.
    let msg = config::resolve_file(&dir, &[]).unwrap_err().to_string();
    assert!(msg.contains("cannot read the config file"), "{msg}");
    // A readable file resolves, with overrides.
    let file = dir.join("ok.toml");
    std::fs::write(&file, "[particle]\ncapillary = 0.2\n").unwrap();
    let c = config::resolve_file(&file, &["run.strain=3".to_string()]).unwrap();
    assert_eq!((c.particle.capillary, c.run.strain), (0.2, 3.0));
    std::fs::write(&file, "[particle]\ncapillary = 9\n").unwrap();
    let msg = config::resolve_file(&file, &[]).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!("{}, line 2:", file.display())),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
