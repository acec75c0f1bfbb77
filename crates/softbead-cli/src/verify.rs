//! `softbead verify [NAME] [--json]`: the verification suite.

use crate::CliError;
use clap::Args;
use std::process::ExitCode;

#[derive(Args)]
pub struct VerifyArgs {
    /// Run only the checks whose name contains this.
    name: Option<String>,
    /// One JSON object per check instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: VerifyArgs) -> Result<ExitCode, CliError> {
    let _ = (args.name, args.json);
    Err(CliError::Failed("verify: not wired yet".into()))
}
