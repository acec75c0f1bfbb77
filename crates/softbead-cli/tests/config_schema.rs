//! The schema structs, the key registry, the generated reference and the
//! saved `config.toml` agree with each other, and the saved file reads back
//! to the same `Config`.

use softbead_cli::config;

use config::registry::{
    interval_notation, Bound, DefaultValue, Kind, KEYS, MATRIX_MODELS, MODEL_RULES, SECTIONS,
    STOKES_METHODS,
};
use config::{
    config_reference_markdown, resolve, Config, MatrixModel, StokesMethod, BUILT_IN_SOURCE,
};
use std::collections::BTreeSet;

fn sets(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// `section.key` of every field of the structs, found by serialising.
fn struct_keys(config: &Config) -> BTreeSet<String> {
    let table = toml::Table::try_from(config).unwrap();
    let mut keys = BTreeSet::new();
    for (section, value) in &table {
        for key in value.as_table().unwrap().keys() {
            keys.insert(format!("{section}.{key}"));
        }
    }
    keys
}

#[test]
fn every_struct_field_is_in_the_registry_and_vice_versa() {
    let from_structs = struct_keys(&Config::default());
    let from_registry: BTreeSet<String> = KEYS.iter().map(|k| k.path.to_string()).collect();
    assert_eq!(from_structs, from_registry);
    assert_eq!(
        KEYS.len(),
        from_registry.len(),
        "duplicate registry entries"
    );

    let table = toml::Table::try_from(Config::default()).unwrap();
    let sections: BTreeSet<&str> = table.keys().map(String::as_str).collect();
    assert_eq!(sections, SECTIONS.iter().copied().collect());
    for k in KEYS {
        assert_eq!(k.path, format!("{}.{}", k.section, k.name));
    }
    // Registry order is section order, so the saved file groups by section.
    let order: Vec<&str> = KEYS.iter().map(|k| k.section).collect();
    let mut grouped = order.clone();
    grouped.dedup();
    assert_eq!(grouped, SECTIONS);
}

#[test]
fn registry_defaults_are_the_struct_defaults() {
    let table = toml::Table::try_from(Config::default()).unwrap();
    for k in KEYS {
        let value = &table[k.section][k.name];
        let same = match (k.default, value) {
            (DefaultValue::Float(x), toml::Value::Float(y)) => x.to_bits() == y.to_bits(),
            (DefaultValue::Integer(i), toml::Value::Integer(j)) => i == *j,
            (DefaultValue::Bool(a), toml::Value::Boolean(b)) => a == *b,
            (DefaultValue::Str(a), toml::Value::String(b)) => a == b,
            _ => false,
        };
        assert!(same, "{}: registry {:?}, struct {value}", k.path, k.default);
    }
}

#[test]
fn empty_input_is_the_default_config() {
    assert_eq!(
        resolve("", BUILT_IN_SOURCE, &[]).unwrap(),
        Config::default()
    );
    assert_eq!(
        resolve("# nothing\n\n", "x.toml", &[]).unwrap(),
        Config::default()
    );
    assert_eq!(
        resolve("[domain]\n[matrix]\n", "x.toml", &[]).unwrap(),
        Config::default()
    );
}

#[test]
fn registry_rules_name_existing_keys_and_models() {
    for k in KEYS {
        for rel in k.relations {
            assert!(
                KEYS.iter().any(|o| o.path == rel.other_key()),
                "{}: {}",
                k.path,
                rel.other_key()
            );
        }
    }
    for r in MODEL_RULES {
        assert!(MATRIX_MODELS.contains(&r.model), "{}", r.model);
        assert!(KEYS.iter().any(|k| k.path == r.key), "{}", r.key);
    }
}

#[test]
fn every_choice_deserialises_to_its_enum() {
    for &model in MATRIX_MODELS {
        let mut s = vec![format!("matrix.model={model}")];
        match model {
            "giesekus" => s.push("matrix.mobility=0.2".into()),
            "ucm" => s.push("matrix.solvent_fraction=0".into()),
            _ => {}
        }
        let c = resolve("", "x", &s).unwrap_or_else(|e| panic!("{model}: {e}"));
        assert_eq!(c.matrix.model.as_str(), model);
    }
    for &method in STOKES_METHODS {
        let c = resolve("", "x", &[format!("solver.stokes={method}")]).unwrap();
        assert_eq!(c.solver.stokes.as_str(), method);
    }
}

#[test]
fn field_docs_state_the_registry_default_and_range() {
    let source = include_str!("../src/config/schema.rs");
    let lines: Vec<&str> = source.lines().collect();
    for k in KEYS {
        let decl = format!("pub {}:", k.name);
        let at = lines
            .iter()
            .position(|l| l.trim_start().starts_with(&decl))
            .unwrap_or_else(|| panic!("no field {}", k.name));
        let doc = lines[at - 1].trim_start();
        assert!(doc.starts_with("///"), "{} has no doc line", k.path);
        let default = format!("default {}", k.default_toml());
        assert!(
            doc.contains(&default),
            "{}: {doc:?} lacks {default:?}",
            k.path
        );
        let range = match k.kind {
            Kind::Float {
                lower: Bound::None,
                upper: Bound::None,
            } => None,
            Kind::Float {
                lower: Bound::None,
                upper,
            } => Some(config::registry::describe_interval(Bound::None, upper)),
            Kind::Float {
                lower,
                upper: Bound::None,
            } => Some(config::registry::describe_interval(lower, Bound::None)),
            Kind::Float { lower, upper } => Some(interval_notation(lower, upper)),
            Kind::Integer { min, max } => Some(format!("[{min}, {max}]")),
            Kind::Bool => None,
            Kind::Choice(choices) => {
                for c in choices {
                    assert!(
                        doc.contains(&format!("\"{c}\"")),
                        "{}: {doc:?} lacks {c}",
                        k.path
                    );
                }
                None
            }
        };
        if let Some(range) = range {
            assert!(doc.contains(&range), "{}: {doc:?} lacks {range:?}", k.path);
        }
    }
}

#[test]
fn reference_has_one_row_per_key() {
    let md = config_reference_markdown();
    for k in KEYS {
        let row = format!("| `{}` |", k.path);
        let rows = md.lines().filter(|l| l.starts_with(&row)).count();
        assert_eq!(rows, 1, "{}", k.path);
        let line = md.lines().find(|l| l.starts_with(&row)).unwrap();
        assert!(line.contains(&format!("`{}`", k.default_toml())), "{line}");
        assert!(line.contains(&k.allowed().replace('|', "\\|")), "{line}");
        assert!(line.contains(k.meaning), "{line}");
    }
    // The key table has exactly one row per key: header, rule, then rows.
    let table: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("| key |"))
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table.len(), KEYS.len() + 2);
    for r in MODEL_RULES {
        assert!(md.contains(&format!("| `\"{}\"` | `{}` |", r.model, r.key)));
    }
}

fn assert_round_trip(c: &Config) {
    let text = c.to_toml_string();
    let back = resolve(&text, "config.toml", &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(&back, c, "{text}");
    // Bit-identical floats, and a stable text.
    assert_eq!(back.to_toml_string(), text);
    // Plain serde (deny_unknown_fields) reads it too.
    let direct: Config = toml::from_str(&text).unwrap();
    assert_eq!(&direct, c);
}

#[test]
fn default_config_round_trips() {
    assert_round_trip(&Config::default());
}

#[test]
fn non_default_config_round_trips_bit_for_bit() {
    let text = "
        [domain]
        confinement = 0.30000000000000004
        length_x = 12
        [particle]
        capillary = 1e-7
        initial_y = -0.1234567890123
        [matrix]
        model = 'giesekus'
        weissenberg = 3.3333333333333335
        mobility = 0.2
        solvent_fraction = 0.0
        [run]
        strain = 10000
        dt = 0.0001
        checkpoint_every = 4294967295
        stop_when_steady = true
        steady_tolerance = 1e-300
        output_every = 1e200
        [mesh]
        size_particle = 0.020000000000000004
        size_far = 0.020000000000000004
        [solver]
        stokes = 'iterative'
        rtol = 5e-324
    ";
    let c = resolve(text, "odd.toml", &[]).unwrap();
    assert_eq!(c.matrix.model, MatrixModel::Giesekus);
    assert_eq!(c.solver.stokes, StokesMethod::Iterative);
    assert_eq!(c.domain.length_x, 12.0);
    assert_eq!(c.run.checkpoint_every, u32::MAX);
    assert_eq!(c.solver.rtol, 5e-324);
    assert_round_trip(&c);
}

#[test]
fn saved_file_is_comments_headers_and_assignments() {
    let text = Config::default().to_toml_string();
    let mut assignments = 0;
    for line in text.lines() {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if line.starts_with('[') {
            assert!(SECTIONS.contains(&line.trim_matches(|c| c == '[' || c == ']')));
            continue;
        }
        assert!(line.contains(" = "), "{line}");
        assignments += 1;
    }
    assert_eq!(assignments, KEYS.len());
}

#[test]
fn negative_zero_is_normalised() {
    let c = resolve("[particle]\ninitial_y = -0.0\n", "z.toml", &[]).unwrap();
    assert_eq!(c.particle.initial_y.to_bits(), 0.0f64.to_bits());
    assert!(c.to_toml_string().contains("\ninitial_y = 0.0\n"));
}

#[test]
fn other_toml_spellings_of_the_same_config_are_accepted() {
    let expected = resolve("[particle]\ncapillary = 0.3\n", "a", &[]).unwrap();
    for text in [
        "particle.capillary = 0.3",
        "particle = { capillary = 0.3 }",
        "\u{feff}[particle]\ncapillary = 0.3",
        "[particle]\r\ncapillary = 3e-1\r\n",
        "[particle]\ncapillary = 0.3 # comment\n",
    ] {
        assert_eq!(resolve(text, "b", &[]).unwrap(), expected, "{text:?}");
    }
}

#[test]
fn wall_gap_limits_quoted_in_messages_are_accepted() {
    // Exactly on the limit is allowed: |y| H + 1 = H/2 - 0.1.
    for (confinement, y) in [(0.5, 0.225), (0.2, 0.39), (0.8, 0.06)] {
        for y in [y, -y] {
            let s = sets(&[]);
            let text =
                format!("[domain]\nconfinement = {confinement}\n[particle]\ninitial_y = {y}\n");
            resolve(&text, "edge.toml", &s).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    // The limit quoted for a too-large value is itself accepted.
    for i in 1..1000 {
        let confinement = 0.909 * i as f64 / 1000.0;
        let text =
            format!("[domain]\nconfinement = {confinement:?}\n[particle]\ninitial_y = 0.6\n");
        let msg = resolve(&text, "edge.toml", &[]).unwrap_err().to_string();
        let limit = msg
            .split("<= initial_y <= ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .unwrap_or_else(|| panic!("{msg}"));
        let text =
            format!("[domain]\nconfinement = {confinement:?}\n[particle]\ninitial_y = {limit}\n");
        resolve(&text, "edge.toml", &[]).unwrap_or_else(|e| panic!("{e}"));
    }
    // And the largest confinement quoted when there is no room.
    let msg = resolve("[domain]\nconfinement = 0.95\n", "c.toml", &[])
        .unwrap_err()
        .to_string();
    let max = msg.rsplit("<= ").next().unwrap();
    resolve(&format!("[domain]\nconfinement = {max}\n"), "c.toml", &[]).unwrap();
}
