//! What a case's run directory says about it: nothing yet, a run to go on
//! from its checkpoint, done, failed, or a run of another configuration.
//!
//! Read from the files `softbead run` writes: `summary.json` (its `status`:
//! "running" at checkpoints, then "finished", "steady", "interrupted" or
//! "failed"), `checkpoint.json` and `config.toml`. A run killed without a
//! chance to write anything (SIGKILL, a lost node) says "running" and has a
//! checkpoint: it is resumed like an interrupted one.

use super::plan::Case;
use super::spec::render;
use crate::config::{self, Config};
use crate::run::RESUMABLE_KEYS;
use crate::rundir::{CHECKPOINT_FILE, CONFIG_FILE, SUMMARY_FILE};
use std::path::Path;

/// What to do with a case.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseState {
    /// No run yet, or one that stopped before its first checkpoint: run it.
    New,
    /// Stopped (interrupted or killed) after a checkpoint: resume it.
    Resumable,
    /// Finished, but the sweep now asks for a different `[run]` key that a
    /// resume may change (e.g. a longer `run.strain`): resume with these
    /// `--set` arguments.
    Extend { sets: Vec<String> },
    /// Finished or steady: nothing to do.
    Done { status: String },
    /// A step failed (summary.json's message); rerunning would fail again.
    Failed { message: String },
    /// The directory holds a run of another configuration.
    Stale { differences: Vec<String> },
}

impl CaseState {
    /// Whether a sweep session runs the case (new, to resume or to extend).
    pub fn is_to_run(&self) -> bool {
        matches!(
            self,
            CaseState::New | CaseState::Resumable | CaseState::Extend { .. }
        )
    }

    /// One word for tables and messages.
    pub fn word(&self) -> &str {
        match self {
            CaseState::New => "new",
            CaseState::Resumable => "interrupted",
            CaseState::Extend { .. } => "to-extend",
            CaseState::Done { status } => status,
            CaseState::Failed { .. } => "failed",
            CaseState::Stale { .. } => "stale",
        }
    }
}

/// `summary.json` of `dir`, if it parses.
pub fn read_summary(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The state of `case`, whose run directory is `dir`.
pub fn classify(case: &Case, dir: &Path) -> CaseState {
    let summary = read_summary(dir);
    let status = summary
        .as_ref()
        .and_then(|s| s["status"].as_str())
        .unwrap_or("")
        .to_string();
    let message = summary
        .as_ref()
        .and_then(|s| s["message"].as_str())
        .unwrap_or("")
        .to_string();
    let has_checkpoint = dir.join(CHECKPOINT_FILE).is_file();
    let saved = if dir.join(CONFIG_FILE).is_file() {
        Some(config::resolve_file(&dir.join(CONFIG_FILE), &[]))
    } else {
        None
    };
    let diffs: Vec<(String, String)> = match &saved {
        Some(Ok(c)) => key_differences(c, &case.config),
        Some(Err(e)) => vec![(String::new(), format!("its config.toml does not read: {e}"))],
        None => Vec::new(),
    };
    // A resume can change the resumable keys, but not go back in strain.
    let shorter = match &saved {
        Some(Ok(c)) => c.run.strain > case.config.run.strain,
        _ => false,
    };
    let fixed: Vec<String> = diffs
        .iter()
        .filter(|(k, _)| !RESUMABLE_KEYS.contains(&k.as_str()) || (shorter && k == "run.strain"))
        .map(|(_, d)| d.clone())
        .collect();
    if !has_checkpoint {
        // Nothing worth keeping (a set-up failure of the same config stays
        // failed: it would fail again).
        return if status == "failed" && diffs.is_empty() {
            CaseState::Failed { message }
        } else {
            CaseState::New
        };
    }
    if !fixed.is_empty() {
        return CaseState::Stale { differences: fixed };
    }
    if status == "failed" {
        return CaseState::Failed { message };
    }
    if !diffs.is_empty() {
        let sets = resumable_sets(&case.config);
        return CaseState::Extend { sets };
    }
    match status.as_str() {
        "finished" | "steady" => CaseState::Done { status },
        _ => CaseState::Resumable,
    }
}

/// The `--set` arguments that bring a run's resumable keys to `config`'s.
fn resumable_sets(config: &Config) -> Vec<String> {
    let table = toml::Table::try_from(config).unwrap_or_default();
    RESUMABLE_KEYS
        .iter()
        .filter_map(|key| {
            let (section, name) = key.split_once('.')?;
            let value = table.get(section)?.get(name)?;
            Some(format!("{key}={}", render(value)))
        })
        .collect()
}

/// Every key whose value differs: (key, "`key` = A in the run directory,
/// B in the sweep").
fn key_differences(saved: &Config, wanted: &Config) -> Vec<(String, String)> {
    let (a, b) = (
        toml::Table::try_from(saved).unwrap_or_default(),
        toml::Table::try_from(wanted).unwrap_or_default(),
    );
    let mut out = Vec::new();
    for spec in config::registry::KEYS {
        let get = |t: &toml::Table| t.get(spec.section).and_then(|s| s.get(spec.name)).cloned();
        let (x, y) = (get(&a), get(&b));
        if x != y {
            let show = |v: Option<toml::Value>| v.as_ref().map_or("nothing".to_string(), render);
            out.push((
                spec.path.to_string(),
                format!(
                    "`{}` = {} in the run directory, {} in the sweep",
                    spec.path,
                    show(x),
                    show(y)
                ),
            ));
        }
    }
    out
}
