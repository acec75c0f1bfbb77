//! `softbead verify --json` passes every check and prints one JSON object per check.

use std::process::Command;

#[test]
fn verify_json_passes_every_check() {
    let out = Command::new(env!("CARGO_BIN_EXE_softbead"))
        .args(["verify", "--json"])
        .output()
        .expect("runs");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let checks: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert!(checks.len() >= 20, "only {} checks", checks.len());
    for c in &checks {
        for key in ["name", "value", "expected", "passed"] {
            assert!(c.get(key).is_some(), "{c} lacks {key}");
        }
        assert_eq!(c["passed"], serde_json::Value::Bool(true), "failed: {c}");
    }
    assert!(out.status.success());
}

#[test]
fn an_unknown_group_is_bad_input() {
    let out = Command::new(env!("CARGO_BIN_EXE_softbead"))
        .args(["verify", "no-such-check"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no verification group matches"));
}
