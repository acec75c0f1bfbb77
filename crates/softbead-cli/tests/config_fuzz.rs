//! No input makes the config layer panic: random text, random bytes,
//! TOML-shaped documents built from real and misspelt keys and nasty values,
//! and random `--set` arguments (and fault-injection plans). Whatever
//! resolves must round-trip through the saved `config.toml`; whatever fails
//! must say something.
//!
//! Each property runs 3000 cases by default; a longer campaign sets
//! `SOFTBEAD_FUZZ_CASES` (cases per property) and optionally
//! `SOFTBEAD_FUZZ_SEED` (a fixed seed, to repeat a campaign), e.g.
//! `SOFTBEAD_FUZZ_CASES=500000 cargo test --release -p softbead-cli --test
//! config_fuzz -- --test-threads=1` (docs/RELIABILITY.md records the
//! campaigns run). A failing case is saved to `config_fuzz.proptest-regressions`
//! next to this file (kept in the repository) and replayed first on every
//! later run.

use softbead_cli::config;

use config::registry::{KEYS, SECTIONS};
use config::{resolve, resolve_bytes, Config, ConfigError};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, FileFailurePersistence, RngSeed};

fn check(result: Result<Config, ConfigError>) {
    match result {
        Ok(c) => {
            let text = c.to_toml_string();
            let back = resolve(&text, "config.toml", &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, c);
        }
        Err(e) => {
            assert!(!e.issues().is_empty());
            let msg = e.to_string();
            assert!(!msg.is_empty());
        }
    }
}

fn key_name() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(KEYS).prop_map(|k| k.name.to_string()),
        1 => prop::sample::select(KEYS).prop_map(|k| {
            let mut s = k.name.to_string();
            s.pop();
            s
        }),
        1 => "[a-z_]{1,12}",
        1 => "\"[a-z. ]{0,12}\"",
    ]
}

fn section_name() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(SECTIONS).prop_map(str::to_string),
        1 => "[a-z]{1,8}",
        1 => prop::sample::select(SECTIONS).prop_map(|s| format!("{s}.{s}")),
    ]
}

fn nasty_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (-2.0f64..2.0).prop_map(|x| format!("{x:?}")),
        2 => any::<f64>().prop_map(|x| format!("{x:?}")),
        2 => prop::sample::select(vec![
            "nan", "+nan", "-nan", "inf", "-inf", "-0.0", "0", "-0", "1e400", "-1e400",
            "9223372036854775807", "-9223372036854775808", "99999999999999999999",
            "0x7fffffff", "0o17", "0b101", "1_0.5", "true", "false", "\"\"", "\"ucm\"",
            "\"giesekus\"", "'oldroyd-b'", "\"newtonian\"", "\"auto\"", "\"direct\"",
            "\"iterative\"", "1979-05-27T07:32:00Z", "07:32:00", "[]", "[1, \"a\"]", "{}",
            "{ a = { b = 1 } }", "\"\\u0000\"", "\"\\uD800\"", "'''multi\nline'''",
        ]).prop_map(str::to_string),
        1 => (1usize..200).prop_map(|n| format!("{}1{}", "[".repeat(n), "]".repeat(n))),
        1 => (1usize..200).prop_map(|n| format!("{}1{}", "{a=".repeat(n), "}".repeat(n))),
        1 => any::<i64>().prop_map(|i| i.to_string()),
        1 => ".{0,20}",
    ]
}

fn toml_line() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => section_name().prop_map(|s| format!("[{s}]")),
        1 => section_name().prop_map(|s| format!("[[{s}]]")),
        6 => (key_name(), nasty_value()).prop_map(|(k, v)| format!("{k} = {v}")),
        1 => (section_name(), key_name(), nasty_value())
            .prop_map(|(s, k, v)| format!("{s}.{k} = {v}")),
        1 => "#.{0,20}",
        1 => ".{0,30}",
    ]
}

fn toml_document() -> impl Strategy<Value = String> {
    prop::collection::vec(toml_line(), 0..12).prop_map(|lines| lines.join("\n"))
}

fn set_arg() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (prop::sample::select(KEYS), nasty_value()).prop_map(|(k, v)| format!("{}={v}", k.path)),
        2 => (section_name(), key_name(), nasty_value())
            .prop_map(|(s, k, v)| format!("{s}.{k}={v}")),
        1 => ".{0,40}",
        1 => prop::sample::select(vec![
            "", "=", "==", ".", ".=", "a.=", ".b=", "a.b.c=1", "matrix.model=", "run.dt==0.1",
        ]).prop_map(str::to_string),
    ]
}

/// A value inside a key's own range (cross-key rules may still fail).
fn in_range_value(k: config::registry::KeySpec) -> BoxedStrategy<String> {
    use config::registry::{Bound, Kind};
    match k.kind {
        Kind::Float { lower, upper } => {
            let lo = match lower {
                Bound::None => -1.0,
                Bound::Open(a) | Bound::Closed(a) => a,
            };
            let hi = match upper {
                Bound::None => lo.abs().max(1.0) * 10.0,
                Bound::Open(b) | Bound::Closed(b) => b,
            };
            (0.0f64..=1.0)
                .prop_map(move |t| format!("{:?}", lo + t * (hi - lo)))
                .boxed()
        }
        Kind::Integer { min, max } => (min..=max.min(min + 1000))
            .prop_map(|i| i.to_string())
            .boxed(),
        Kind::Bool => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        Kind::Choice(choices) => prop::sample::select(choices)
            .prop_map(|c| format!("\"{c}\""))
            .boxed(),
    }
}

fn plausible_sets() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(
        prop::sample::select(KEYS)
            .prop_flat_map(|k| in_range_value(k).prop_map(move |v| format!("{}={v}", k.path))),
        0..8,
    )
}

/// `n` cases, or `SOFTBEAD_FUZZ_CASES`; a fixed seed from
/// `SOFTBEAD_FUZZ_SEED`; failures persisted beside this file.
fn cases(n: u32) -> ProptestConfig {
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<u64>().ok());
    ProptestConfig {
        cases: env("SOFTBEAD_FUZZ_CASES").map_or(n, |c| c.min(u64::from(u32::MAX)) as u32),
        rng_seed: env("SOFTBEAD_FUZZ_SEED").map_or(RngSeed::Random, RngSeed::Fixed),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(cases(3000))]

    #[test]
    fn random_text_never_panics(text in any::<String>(), sets in prop::collection::vec(any::<String>(), 0..3)) {
        check(resolve(&text, "fuzz.toml", &sets));
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check(resolve_bytes(&bytes, "fuzz.toml", &[]));
    }

    #[test]
    fn corrupted_documents_never_panic(
        text in toml_document(),
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4),
    ) {
        let mut bytes = text.into_bytes();
        if !bytes.is_empty() {
            for (at, byte) in flips {
                let i = at.index(bytes.len());
                bytes[i] = byte;
            }
        }
        check(resolve_bytes(&bytes, "fuzz.toml", &[]));
    }

    #[test]
    fn toml_shaped_documents_never_panic(text in toml_document(), sets in prop::collection::vec(set_arg(), 0..4)) {
        check(resolve(&text, "fuzz.toml", &sets));
    }

    #[test]
    fn random_set_arguments_never_panic(sets in prop::collection::vec(set_arg(), 0..6)) {
        check(resolve("", config::BUILT_IN_SOURCE, &sets));
    }

    #[test]
    fn override_values_parse_without_panicking(raw in any::<String>()) {
        // A bare word is a string; anything TOML reads stays what TOML read.
        let value = config::parse_override_value(&raw);
        if let toml::Value::String(s) = &value {
            prop_assert!(s == raw.trim() || raw.trim().parse::<toml::Value>().is_ok());
        }
    }

    #[test]
    fn fault_plans_parse_or_say_why(text in prop_oneof![
        any::<String>(),
        "(nan-velocity|solver-failure|nan-b|indefinite-b|invert-cell|volume-drift|x)@(step=[0-9]{1,25}|steps=1|)(,always|,times=[0-9]{1,12}|,x|)(;.{0,10})?",
    ]) {
        match softbead::sim::faults::parse_plan(&text) {
            Ok(plan) => prop_assert!(plan.iter().all(|f| f.step >= 1 && f.times >= 1)),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn in_range_values_resolve_or_name_a_rule(sets in plausible_sets()) {
        match resolve("", config::BUILT_IN_SOURCE, &sets) {
            Ok(c) => check(Ok(c)),
            Err(e) => {
                // Each key's own range holds, so only cross-key rules fail.
                for issue in e.issues() {
                    let cross = matches!(
                        issue.kind,
                        config::IssueKind::Relation { .. }
                            | config::IssueKind::TooCloseToWall { .. }
                            | config::IssueKind::NoRoomBetweenWalls { .. }
                            | config::IssueKind::ModelConflict { .. }
                    );
                    prop_assert!(cross, "{}", issue);
                }
            }
        }
    }
}

#[test]
fn deep_nesting_is_refused_without_overflowing_the_stack() {
    for n in [1_000, 100_000] {
        let arrays = format!(
            "[domain]\nconfinement = {}1{}\n",
            "[".repeat(n),
            "]".repeat(n)
        );
        check(resolve(&arrays, "deep.toml", &[]));
        let tables = format!("a = {}1{}\n", "{b=".repeat(n), "}".repeat(n));
        check(resolve(&tables, "deep.toml", &[]));
        let dotted = format!("{} = 1\n", vec!["k"; n].join("."));
        check(resolve(&dotted, "deep.toml", &[]));
        let header = format!("[{}]\n", vec!["k"; n].join("."));
        check(resolve(&header, "deep.toml", &[]));
        check(resolve("", "x", &[format!("run.dt={}", "[".repeat(n))]));
    }
}

#[test]
fn large_inputs_are_handled() {
    let many_keys: String = (0..20_000).map(|i| format!("k{i} = {i}\n")).collect();
    check(resolve(&many_keys, "big.toml", &[]));
    let long_line = format!("[matrix]\nmodel = \"{}\"\n", "x".repeat(1_000_000));
    check(resolve(&long_line, "big.toml", &[]));
    let garbage: Vec<u8> = (0..1_000_000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
        .collect();
    check(resolve_bytes(&garbage, "big.toml", &[]));
}
