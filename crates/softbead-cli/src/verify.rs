//! `softbead verify [NAME] [--json]`: the verification suite.
//!
//! Prints a table (or one JSON object per check with `--json`); the exit code is 0
//! only if every selected check passes.

use crate::CliError;
use clap::Args;
use softbead::verification::{groups, Check};
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args)]
pub struct VerifyArgs {
    /// Run only the groups whose name contains this (e.g. `couette`, `mms`).
    name: Option<String>,
    /// One JSON object per check, `{"name", "value", "expected", "passed", ...}`, one per line.
    #[arg(long)]
    json: bool,
    /// List the groups and exit.
    #[arg(long)]
    list: bool,
}

pub fn run(args: VerifyArgs) -> Result<ExitCode, CliError> {
    let all = groups();
    if args.list {
        for g in &all {
            println!("{:<24} {}", g.name, g.about);
        }
        return Ok(ExitCode::SUCCESS);
    }
    let selected: Vec<_> = all
        .into_iter()
        .filter(|g| args.name.as_deref().is_none_or(|n| g.name.contains(n)))
        .collect();
    if selected.is_empty() {
        let names: Vec<_> = groups().iter().map(|g| g.name).collect();
        return Err(CliError::Input(format!(
            "no verification group matches '{}' (groups: {})",
            args.name.unwrap_or_default(),
            names.join(", ")
        )));
    }
    let mut checks: Vec<Check> = Vec::new();
    let stdout = std::io::stdout();
    if !args.json {
        println!(
            "{:<46} {:>12}  {:<18} {:<6} detail",
            "check", "value", "expected", "result"
        );
    }
    for g in selected {
        let t = Instant::now();
        let results = (g.run)();
        let secs = t.elapsed().as_secs_f64();
        for c in results {
            let mut out = stdout.lock();
            if args.json {
                let _ = writeln!(out, "{}", serde_json::to_string(&c).expect("serialisable"));
            } else {
                let _ = writeln!(
                    out,
                    "{:<46} {:>12.4e}  {:<18} {:<6} {}",
                    c.name,
                    c.value,
                    c.expected,
                    if c.passed { "pass" } else { "FAIL" },
                    c.detail
                );
            }
            checks.push(c);
        }
        if !args.json {
            println!("  ({} took {:.1} s)", g.name, secs);
        }
    }
    let failed = checks.iter().filter(|c| !c.passed).count();
    if !args.json {
        println!("{} passed, {} failed", checks.len() - failed, failed);
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
