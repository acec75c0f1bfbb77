//! `--set section.key=value`: value parsing, precedence and messages.

use softbead_cli::config;

use config::{parse_override_value, resolve, Config, IssueKind, MatrixModel, StokesMethod};
use toml::Value;

fn sets(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn with(list: &[&str]) -> Config {
    resolve("", config::BUILT_IN_SOURCE, &sets(list)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn values_are_toml_and_bare_words_are_strings() {
    let s = |x: &str| Value::String(x.to_string());
    let cases: Vec<(&str, Value)> = vec![
        ("giesekus", s("giesekus")),
        ("oldroyd-b", s("oldroyd-b")),
        ("\"quoted\"", s("quoted")),
        ("'literal'", s("literal")),
        ("0.1", Value::Float(0.1)),
        ("  0.5  ", Value::Float(0.5)),
        ("1e-9", Value::Float(1e-9)),
        ("3", Value::Integer(3)),
        ("-2", Value::Integer(-2)),
        ("1_000", Value::Integer(1000)),
        ("true", Value::Boolean(true)),
        ("false", Value::Boolean(false)),
        ("", s("")),
        ("a=b", s("a=b")),
        ("0.1.2", s("0.1.2")),
        ("yes please", s("yes please")),
        ("\"unterminated", s("\"unterminated")),
        (
            "[1, 2]",
            Value::Array(vec![Value::Integer(1), Value::Integer(2)]),
        ),
    ];
    for (raw, want) in cases {
        assert_eq!(parse_override_value(raw), want, "{raw:?}");
    }
    assert!(matches!(parse_override_value("nan"), Value::Float(x) if x.is_nan()));
    assert!(matches!(parse_override_value("-inf"), Value::Float(x) if x == f64::NEG_INFINITY));
    assert!(matches!(
        parse_override_value("1979-05-27"),
        Value::Datetime(_)
    ));
}

#[test]
fn overrides_set_every_type() {
    let c = with(&[
        "matrix.model=giesekus",
        "matrix.mobility=0.2",
        "particle.capillary=0.05",
        "run.stop_when_steady=true",
        "run.checkpoint_every=10",
        "domain.length_x=12",
        "solver.stokes=\"direct\"",
    ]);
    assert_eq!(c.matrix.model, MatrixModel::Giesekus);
    assert_eq!(c.matrix.mobility, 0.2);
    assert_eq!(c.particle.capillary, 0.05);
    assert!(c.run.stop_when_steady);
    assert_eq!(c.run.checkpoint_every, 10);
    assert_eq!(c.domain.length_x, 12.0);
    assert_eq!(c.solver.stokes, StokesMethod::Direct);
    // Everything else keeps its default.
    let mut expected = Config::default();
    expected.matrix.model = MatrixModel::Giesekus;
    expected.matrix.mobility = 0.2;
    expected.particle.capillary = 0.05;
    expected.run.stop_when_steady = true;
    expected.run.checkpoint_every = 10;
    expected.domain.length_x = 12.0;
    expected.solver.stokes = StokesMethod::Direct;
    assert_eq!(c, expected);
}

#[test]
fn overrides_beat_the_file_and_later_ones_win() {
    let text = "[particle]\ncapillary = 0.2\n[run]\nstrain = 4.0\n";
    let c = resolve(
        text,
        "case.toml",
        &sets(&["particle.capillary=0.3", "particle.capillary=0.4"]),
    )
    .unwrap();
    assert_eq!(c.particle.capillary, 0.4);
    assert_eq!(c.run.strain, 4.0);
}

#[test]
fn an_override_replaces_a_bad_file_value() {
    let text = "[particle]\ncapillary = \"oops\"\n";
    let c = resolve(text, "case.toml", &sets(&["particle.capillary=0.3"])).unwrap();
    assert_eq!(c.particle.capillary, 0.3);
}

#[test]
fn an_override_resolves_a_conflict_in_the_file() {
    let text = "[matrix]\nmodel = \"ucm\"\n";
    assert!(resolve(text, "case.toml", &[]).is_err());
    let c = resolve(text, "case.toml", &sets(&["matrix.solvent_fraction=0"])).unwrap();
    assert_eq!(c.matrix.model, MatrixModel::Ucm);
    assert_eq!(c.matrix.solvent_fraction, 0.0);
}

#[test]
fn whitespace_around_key_and_value_is_ignored() {
    let c = with(&[
        " particle.capillary = 0.3 ",
        "matrix . model=ucm",
        "matrix.solvent_fraction=0",
    ]);
    assert_eq!(c.particle.capillary, 0.3);
    assert_eq!(c.matrix.model, MatrixModel::Ucm);
}

#[test]
fn unknown_keys_get_the_nearest_suggestion() {
    let cases = [
        ("particle.capilary=0.1", Some("particle.capillary")),
        ("partcle.capillary=0.1", Some("particle.capillary")),
        ("capillary=0.1", Some("particle.capillary")),
        ("domain.confinment=0.3", Some("domain.confinement")),
        ("run.checkpoint=3", Some("run.checkpoint_every")),
        ("mesh.size=0.2", None),
        ("solver.tol=1e-8", Some("solver.rtol")),
        ("zzz.qqq=1", None),
    ];
    for (arg, want) in cases {
        let e = resolve("", "x", &sets(&[arg])).unwrap_err();
        match &e.issues()[0].kind {
            IssueKind::UnknownKey { suggestion, .. } => {
                assert_eq!(*suggestion, want, "{arg}: {e}")
            }
            other => panic!("{arg}: {other:?}"),
        }
        let msg = e.to_string();
        assert!(msg.contains(&format!("--set {arg}")), "{msg}");
        if let Some(want) = want {
            assert!(msg.contains(&format!("did you mean `{want}`?")), "{msg}");
        }
    }
}

#[test]
fn wrong_types_name_key_expected_type_and_value() {
    let cases = [
        (
            "particle.capillary=small",
            "expects a number",
            "the string \"small\"",
        ),
        (
            "run.stop_when_steady=1",
            "expects true or false",
            "the integer 1",
        ),
        (
            "run.checkpoint_every=2.0",
            "expects an integer",
            "the number 2.0",
        ),
        ("matrix.model=1", "expects a string", "the integer 1"),
        ("run.dt={a=1}", "expects a number", "the table { a = 1 }"),
        ("run.strain=", "expects a number", "the string \"\""),
    ];
    for (arg, expected, found) in cases {
        let msg = resolve("", "x", &sets(&[arg])).unwrap_err().to_string();
        let key = arg.split('=').next().unwrap();
        for want in [&format!("`{key}`"), expected, found, "allowed: "] {
            assert!(msg.contains(want), "{arg}: {want:?} missing from {msg}");
        }
    }
}

#[test]
fn malformed_overrides_are_reported() {
    for arg in ["particle.capillary", "", "=1", " = 1"] {
        let e = resolve("", "x", &sets(&[arg])).unwrap_err();
        assert!(
            matches!(e.issues()[0].kind, IssueKind::MalformedSet { .. }),
            "{arg:?}: {e}"
        );
        assert!(e.to_string().contains("section.key=value"));
    }
}

#[test]
fn the_value_may_contain_equals_signs() {
    let e = resolve("", "x", &sets(&["matrix.model=a=b"])).unwrap_err();
    assert!(e.to_string().contains("`matrix.model` = \"a=b\""), "{e}");
}
