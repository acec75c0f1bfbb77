//! The bad-input table of docs/RELIABILITY.md: one test per row. Each test
//! runs `softbead` on one bad input (in a scratch directory, so the messages
//! hold short relative paths) and checks the exit code and the exact message
//! against that row of the document; `the_table_lists_every_case` checks
//! that the document has one row per case and no other.
//!
//! After a deliberate change of a message, regenerate the table with
//! `UPDATE_DOCS=1 cargo test --release -p softbead-cli --test
//! reliability_inputs the_table_lists_every_case`.

mod run_support;

use run_support::*;
use std::path::Path;

/// Something to create in the scratch directory before the command runs.
enum Setup {
    /// A file with the given bytes.
    File(&'static str, &'static [u8]),
    /// An empty directory.
    Dir(&'static str),
    /// A finished tiny run in the directory, of the given strain (checkpoints
    /// every 4 steps of 0.02).
    TinyRun(&'static str, &'static str),
    /// Replace text in a file written by an earlier setup.
    Edit(&'static str, &'static str, &'static str),
    /// Cut a file to half its length.
    Truncate(&'static str),
}

struct Case {
    /// The test's name and the row's key.
    id: &'static str,
    /// What is wrong, for the table.
    input: &'static str,
    setup: &'static [Setup],
    /// Arguments of `softbead`.
    args: &'static [&'static str],
    /// Environment variables.
    env: &'static [(&'static str, &'static str)],
}

/// 256 bytes of a fixed pseudo-random sequence (not UTF-8).
const GARBAGE: &[u8] = &{
    let mut bytes = [0u8; 256];
    let mut x: u32 = 2463534242;
    let mut i = 0;
    while i < 256 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        bytes[i] = (x >> 24) as u8;
        i += 1;
    }
    bytes
};

use Setup::*;

const CASES: &[Case] = &[
    Case {
        id: "missing_config_file",
        input: "a config file that does not exist",
        setup: &[],
        args: &["run", "missing.toml"],
        env: &[],
    },
    Case {
        id: "directory_instead_of_config_file",
        input: "a directory instead of a config file",
        setup: &[Dir("cases")],
        args: &["run", "cases"],
        env: &[],
    },
    Case {
        id: "empty_config_file",
        input: "an empty config file",
        setup: &[File("empty.toml", b"")],
        args: &["run", "empty.toml"],
        env: &[],
    },
    Case {
        id: "binary_garbage_config_file",
        input: "binary garbage as the config file",
        setup: &[File("garbage.toml", GARBAGE)],
        args: &["run", "garbage.toml"],
        env: &[],
    },
    Case {
        id: "toml_syntax_error",
        input: "a TOML syntax error",
        setup: &[File("case.toml", b"[particle]\ncapillary = 0.1.2\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "string_for_a_number",
        input: "wrong type: a string for a number",
        setup: &[File("case.toml", b"[particle]\ncapillary = \"small\"\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "fraction_for_an_integer",
        input: "wrong type: a fraction for an integer (`--set`)",
        setup: &[],
        args: &["run", "--set", "run.checkpoint_every=2.5"],
        env: &[],
    },
    Case {
        id: "integer_too_large",
        input: "an integer beyond its type",
        setup: &[File(
            "case.toml",
            b"[run]\ncheckpoint_every = 9_000_000_000\n",
        )],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "confinement_out_of_range",
        input: "out of range: confinement above 1",
        setup: &[File("case.toml", b"[domain]\nconfinement = 1.2\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "capillary_nan",
        input: "NaN for a number",
        setup: &[],
        args: &["run", "--set", "particle.capillary=nan"],
        env: &[],
    },
    Case {
        id: "negative_time_step",
        input: "a negative time step",
        setup: &[],
        args: &["run", "--set", "run.dt=-0.01"],
        env: &[],
    },
    Case {
        id: "time_step_not_below_strain",
        input: "a time step not below the strain",
        setup: &[],
        args: &["run", "--set", "run.strain=0.01", "--set", "run.dt=0.02"],
        env: &[],
    },
    Case {
        id: "particle_touching_a_wall",
        input: "a particle touching a wall at its initial height",
        setup: &[File("case.toml", b"[particle]\ninitial_y = 0.25\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "no_room_between_the_walls",
        input: "walls too close for the particle",
        setup: &[],
        args: &["run", "--set", "domain.confinement=0.95"],
        env: &[],
    },
    Case {
        id: "box_too_short",
        input: "a periodic box shorter than 4 radii",
        setup: &[],
        args: &["run", "--set", "domain.length_x=2"],
        env: &[],
    },
    Case {
        id: "mobility_one",
        input: "Giesekus mobility 1 (allowed [0, 1))",
        setup: &[],
        args: &[
            "run",
            "--set",
            "matrix.model=giesekus",
            "--set",
            "matrix.mobility=1",
        ],
        env: &[],
    },
    Case {
        id: "solvent_fraction_one",
        input: "solvent fraction 1 (allowed [0, 1))",
        setup: &[],
        args: &["run", "--set", "matrix.solvent_fraction=1"],
        env: &[],
    },
    Case {
        id: "volume_drift_limit_zero",
        input: "a volume-drift limit of 0",
        setup: &[],
        args: &["run", "--set", "run.max_volume_drift=0"],
        env: &[],
    },
    Case {
        id: "unknown_key_with_suggestion",
        input: "a misspelt key",
        setup: &[File("case.toml", b"[particle]\ncapilary = 0.1\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "unknown_section_with_suggestion",
        input: "a misspelt section",
        setup: &[File("case.toml", b"[particles]\ncapillary = 0.1\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "key_in_the_wrong_section",
        input: "a key in the wrong section",
        setup: &[File("case.toml", b"[domain]\ncapillary = 0.1\n")],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "conflicting_mesh_sizes",
        input: "conflicting keys: far size below particle size",
        setup: &[File(
            "case.toml",
            b"[mesh]\nsize_particle = 0.5\nsize_far = 0.4\n",
        )],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "conflicting_model_keys",
        input: "conflicting keys: UCM with the default solvent fraction",
        setup: &[],
        args: &["run", "--set", "matrix.model=ucm"],
        env: &[],
    },
    Case {
        id: "several_problems_at_once",
        input: "several problems in one file",
        setup: &[File(
            "case.toml",
            b"[particle]\ncapillary = 9\ncapilary = 0.1\n[mesh]\nsize_far = 5\n",
        )],
        args: &["run", "case.toml"],
        env: &[],
    },
    Case {
        id: "set_without_equals",
        input: "a bad `--set`: no `=`",
        setup: &[],
        args: &["run", "--set", "particle.capillary"],
        env: &[],
    },
    Case {
        id: "set_unknown_key",
        input: "a bad `--set`: unknown key",
        setup: &[],
        args: &["run", "--set", "run.dtt=0.1"],
        env: &[],
    },
    Case {
        id: "set_whole_section",
        input: "a bad `--set`: a whole section",
        setup: &[],
        args: &["run", "--set", "particle={ capillary = 0.2 }"],
        env: &[],
    },
    Case {
        id: "oldroyd_b_with_mobility",
        input: "conflicting keys: Oldroyd-B with a mobility",
        setup: &[],
        args: &[
            "run",
            "--set",
            "matrix.model=oldroyd-b",
            "--set",
            "matrix.mobility=0.2",
        ],
        env: &[],
    },
    Case {
        id: "unknown_command_line_option",
        input: "an unknown command-line option",
        setup: &[],
        args: &["run", "--strain", "3"],
        env: &[],
    },
    Case {
        id: "out_is_a_file",
        input: "`--out` naming a file",
        setup: &[File("taken.txt", b"notes\n")],
        args: &["run", "--out", "taken.txt"],
        env: &[],
    },
    Case {
        id: "out_not_empty_without_force",
        input: "an existing non-empty run directory without `--force`",
        setup: &[Dir("old"), File("old/series.csv", b"an earlier run\n")],
        args: &["run", "--out", "old"],
        env: &[],
    },
    Case {
        id: "memory_limit_exceeded",
        input: "a run that needs more memory than allowed",
        setup: &[],
        args: &["run", "--set", "run.max_memory_gb=0.01"],
        env: &[],
    },
    Case {
        id: "bad_fault_plan",
        input: "a malformed fault-injection plan (testing hook)",
        setup: &[],
        args: &["run"],
        env: &[("SOFTBEAD_INJECT_FAULT", "nan-velocity@3")],
    },
    Case {
        id: "gmsh_missing",
        input: "gmsh not installed (not on PATH)",
        setup: &[],
        args: &["run"],
        env: &[("PATH", "/nonexistent")],
    },
    Case {
        id: "resume_missing_directory",
        input: "resume: a directory that does not exist",
        setup: &[],
        args: &["resume", "nowhere"],
        env: &[],
    },
    Case {
        id: "resume_a_file",
        input: "resume: a file instead of a directory",
        setup: &[File("notes.txt", b"notes\n")],
        args: &["resume", "notes.txt"],
        env: &[],
    },
    Case {
        id: "resume_not_a_run_directory",
        input: "resume: a directory that is not a run directory",
        setup: &[Dir("photos")],
        args: &["resume", "photos"],
        env: &[],
    },
    Case {
        id: "resume_without_checkpoint",
        input: "resume: a run stopped before its first checkpoint",
        setup: &[
            Dir("run"),
            File("run/config.toml", b"[run]\nstrain = 1.0\n"),
        ],
        args: &["resume", "run"],
        env: &[],
    },
    Case {
        id: "resume_garbage_checkpoint",
        input: "resume: a checkpoint that is not JSON",
        setup: &[
            Dir("run"),
            File("run/config.toml", b"[run]\nstrain = 1.0\n"),
            File("run/checkpoint.json", GARBAGE),
        ],
        args: &["resume", "run"],
        env: &[],
    },
    Case {
        id: "resume_truncated_checkpoint",
        input: "resume: a checkpoint cut in half",
        setup: &[TinyRun("run", "0.04"), Truncate("run/checkpoint.json")],
        args: &["resume", "run"],
        env: &[],
    },
    Case {
        id: "resume_edited_config",
        input: "resume: config.toml edited after the run",
        setup: &[
            TinyRun("run", "0.04"),
            Edit("run/config.toml", "capillary = 0.1", "capillary = 0.3"),
        ],
        args: &["resume", "run"],
        env: &[],
    },
    Case {
        id: "resume_changing_a_physical_key",
        input: "resume: `--set` of a key that changes the computed steps",
        setup: &[TinyRun("run", "0.04")],
        args: &["resume", "run", "--set", "particle.capillary=0.2"],
        env: &[],
    },
    Case {
        id: "resume_going_backwards",
        input: "resume: a strain before the checkpoint",
        setup: &[TinyRun("run", "0.2")],
        args: &["resume", "run", "--set", "run.strain=0.1"],
        env: &[],
    },
];

/// Creates the case's files in `dir`.
fn prepare(dir: &Path, setup: &[Setup]) {
    for s in setup {
        match s {
            File(name, bytes) => std::fs::write(dir.join(name), bytes).unwrap(),
            Dir(name) => std::fs::create_dir_all(dir.join(name)).unwrap(),
            TinyRun(name, strain) => {
                let result = softbead()
                    .current_dir(dir)
                    .args(["run", "--quiet", "--out", name])
                    .args(TINY)
                    .args(["--set", &format!("run.strain={strain}")])
                    .output()
                    .unwrap();
                expect_code(&result, 0);
            }
            Edit(name, from, to) => {
                let path = dir.join(name);
                let text = read(&path);
                assert!(text.contains(from), "{name} lacks {from:?}");
                std::fs::write(&path, text.replace(from, to)).unwrap();
            }
            Truncate(name) => {
                let path = dir.join(name);
                let bytes = std::fs::read(&path).unwrap();
                std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
            }
        }
    }
}

/// Runs a case: (exit code, stderr without trailing white space).
fn run_case(case: &Case) -> (i32, String) {
    let dir = scratch(&format!("bad-{}", case.id));
    prepare(&dir, case.setup);
    let mut command = softbead();
    command
        .current_dir(&dir)
        .args(case.args)
        .env_remove("SOFTBEAD_INJECT_FAULT");
    for (k, v) in case.env {
        command.env(k, v);
    }
    let out = command.output().unwrap();
    let message = stderr(&out).trim_end().to_string();
    let code = out.status.code().unwrap_or(-1);
    assert!(
        !message.contains("panicked") && !message.contains("RUST_BACKTRACE"),
        "{}: a panic:\n{message}",
        case.id
    );
    std::fs::remove_dir_all(&dir).unwrap();
    (code, message)
}

const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/RELIABILITY.md");
const BEGIN: &str = "<!-- bad-inputs:begin (generated by tests/reliability_inputs.rs) -->";
const END: &str = "<!-- bad-inputs:end -->";

/// Text for a Markdown table cell (and back).
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('|', "\\|")
        .replace('\n', "<br>")
}

fn unescape(s: &str) -> String {
    s.replace("<br>", "\n")
        .replace("\\|", "|")
        .replace("&gt;", ">")
        .replace("&lt;", "<")
        .replace("&amp;", "&")
}

/// The command as typed in a shell.
fn command_line(case: &Case) -> String {
    let mut parts: Vec<String> = case.env.iter().map(|(k, v)| format!("{k}={v}")).collect();
    parts.push("softbead".to_string());
    for a in case.args {
        if a.contains([' ', '{', '}', '"']) {
            parts.push(format!("'{a}'"));
        } else {
            parts.push(a.to_string());
        }
    }
    parts.join(" ")
}

fn setup_text(case: &Case) -> String {
    let items: Vec<String> = case
        .setup
        .iter()
        .map(|s| match s {
            File(name, bytes) => match std::str::from_utf8(bytes) {
                Ok("") => format!("`{name}`: empty"),
                Ok(t) => format!("`{name}`: `{}`", t.trim_end().replace('\n', "⏎")),
                Err(_) => format!("`{name}`: {} random bytes", bytes.len()),
            },
            Dir(name) => format!("directory `{name}`"),
            TinyRun(name, strain) => format!("a finished tiny run `{name}` (strain {strain})"),
            Edit(name, from, to) => format!("`{name}`: `{from}` → `{to}`"),
            Truncate(name) => format!("`{name}` cut in half"),
        })
        .collect();
    if items.is_empty() {
        "-".to_string()
    } else {
        items.join("; ")
    }
}

/// The table row of a case with its outcome.
fn row(case: &Case, code: i32, message: &str) -> String {
    format!(
        "| `{}` | {} | {} | `{}` | {} | {} |",
        case.id,
        escape(case.input),
        escape(&setup_text(case)),
        command_line(case).replace('|', "\\|"),
        code,
        escape(message)
    )
}

/// The rows of the document's table: id → (exit code, message).
fn documented() -> Vec<(String, i32, String)> {
    let doc = read(Path::new(DOC));
    let Some((_, rest)) = doc.split_once(BEGIN) else {
        panic!("{DOC} lacks {BEGIN}")
    };
    let table = rest.split_once(END).map_or(rest, |(t, _)| t);
    table
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            // Split on unescaped '|'.
            let mut cells = Vec::new();
            let mut cell = String::new();
            let mut chars = l.trim().trim_start_matches('|').chars().peekable();
            while let Some(c) = chars.next() {
                if c == '\\' && chars.peek() == Some(&'|') {
                    cell.push_str("\\|");
                    chars.next();
                } else if c == '|' {
                    cells.push(std::mem::take(&mut cell));
                } else {
                    cell.push(c);
                }
            }
            let id = cells[0].trim().trim_matches('`').to_string();
            let code = cells[4].trim().parse().unwrap_or(-1);
            (id, code, unescape(cells[5].trim()))
        })
        .collect()
}

fn check_case(id: &str) {
    let case = CASES.iter().find(|c| c.id == id).expect("a case per test");
    let (code, message) = run_case(case);
    assert_eq!(code, 2, "{id}: exit code {code}, message:\n{message}");
    let rows = documented();
    let Some((_, doc_code, doc_message)) = rows.iter().find(|(i, _, _)| i == id) else {
        panic!("{id}: no row in {DOC}; the message is:\n{message}")
    };
    assert_eq!(
        (code, message.as_str()),
        (*doc_code, doc_message.as_str()),
        "{id}: the message differs from {DOC} (after a deliberate change, regenerate with \
         UPDATE_DOCS=1, see the module docs)"
    );
}

macro_rules! bad_input_tests {
    ($($id:ident),* $(,)?) => {
        const TEST_IDS: &[&str] = &[$(stringify!($id)),*];
        $(
            #[test]
            fn $id() {
                check_case(stringify!($id));
            }
        )*
    };
}

bad_input_tests!(
    missing_config_file,
    directory_instead_of_config_file,
    empty_config_file,
    binary_garbage_config_file,
    toml_syntax_error,
    string_for_a_number,
    fraction_for_an_integer,
    integer_too_large,
    confinement_out_of_range,
    capillary_nan,
    negative_time_step,
    time_step_not_below_strain,
    particle_touching_a_wall,
    no_room_between_the_walls,
    box_too_short,
    mobility_one,
    solvent_fraction_one,
    volume_drift_limit_zero,
    unknown_key_with_suggestion,
    unknown_section_with_suggestion,
    key_in_the_wrong_section,
    conflicting_mesh_sizes,
    conflicting_model_keys,
    several_problems_at_once,
    set_without_equals,
    set_unknown_key,
    set_whole_section,
    oldroyd_b_with_mobility,
    unknown_command_line_option,
    out_is_a_file,
    out_not_empty_without_force,
    memory_limit_exceeded,
    bad_fault_plan,
    gmsh_missing,
    resume_missing_directory,
    resume_a_file,
    resume_not_a_run_directory,
    resume_without_checkpoint,
    resume_garbage_checkpoint,
    resume_truncated_checkpoint,
    resume_edited_config,
    resume_changing_a_physical_key,
    resume_going_backwards,
);

#[test]
fn the_table_lists_every_case() {
    let ids: Vec<&str> = CASES.iter().map(|c| c.id).collect();
    assert_eq!(ids, TEST_IDS, "CASES and the tests disagree");
    assert!(ids.len() >= 20);
    if std::env::var_os("UPDATE_DOCS").is_some() {
        let mut table = String::from(
            "| id (test) | bad input | files | command | exit | message (stderr) |\n\
             | --- | --- | --- | --- | --- | --- |\n",
        );
        for case in CASES {
            let (code, message) = run_case(case);
            table.push_str(&row(case, code, &message));
            table.push('\n');
        }
        let doc = read(Path::new(DOC));
        let (head, rest) = doc.split_once(BEGIN).expect("begin marker");
        let (_, tail) = rest.split_once(END).expect("end marker");
        std::fs::write(DOC, format!("{head}{BEGIN}\n{table}{END}{tail}")).unwrap();
    }
    let rows = documented();
    let documented_ids: Vec<&str> = rows.iter().map(|(i, _, _)| i.as_str()).collect();
    assert_eq!(documented_ids, ids, "{DOC} and CASES disagree");
    // The descriptive cells too (the codes and messages are checked by the
    // case tests).
    let doc = read(Path::new(DOC));
    for (case, (_, code, message)) in CASES.iter().zip(&rows) {
        let expected = row(case, *code, message);
        assert!(
            doc.lines().any(|l| l == expected),
            "{DOC}: the row of {} is not\n{expected}",
            case.id
        );
    }
}
