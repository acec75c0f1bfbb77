//! `softbead`: the command-line program.
//!
//! Subcommands: `run`, `verify`, `bench`. Exit codes: 0 success, 1 the
//! computation failed, 2 bad input.

mod bench;
// Not yet used by a subcommand: `run`, `resume` and `sweep` will call
// `config::resolve` and save `Config::to_toml_string` in the run directory.
#[allow(dead_code, unused_imports)]
mod config;
mod resources;
mod verify;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "softbead",
    version,
    about = "A neo-Hookean particle in a sheared Newtonian or Giesekus liquid (3D ALE FEM)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the verification suite (exactness, convergence rates) and print a table.
    Verify(verify::VerifyArgs),
    /// Benchmarks timed against reference codes.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// An error for people: what went wrong and the exit code it maps to.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (exit code 2).
    Input(String),
    /// The computation failed (exit code 1).
    Failed(String),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Verify(args) => verify::run(args),
        Command::Bench(cmd) => bench::run(cmd),
    };
    match result {
        Ok(code) => code,
        Err(CliError::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(CliError::Failed(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}
