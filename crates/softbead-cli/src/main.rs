//! `softbead`: the command-line program.
//!
//! Subcommands: `run`, `resume`, `sweep`, `migration`, `plot`, `verify`, `bench`. Exit codes: 0 success,
//! 1 the computation failed, 2 bad input, 130 a run stopped by SIGINT/SIGTERM
//! (after writing its checkpoint).

use clap::{Parser, Subcommand};
// Everything behind the subcommands is the crate's library target (for its
// tests and the Python module too).
use softbead_cli::{bench, logger, migration, plot_cmd, run, sweep, verify, CliError};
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
    /// Run one case: a config file (or the built-in default) into a run directory.
    Run(run::RunArgs),
    /// Continue a run from its last checkpoint (interrupted, failed or finished).
    Resume(run::ResumeArgs),
    /// Run a grid of cases (parallel processes), then summary.csv and plots.
    Sweep(sweep::SweepArgs),
    /// The migration velocity against height: one run per height (parallel,
    /// resumable), then migration.csv, equilibria.json and migration.png.
    Migration(migration::MigrationArgs),
    /// Draw the plots of a run or sweep directory again from its files.
    Plot(plot_cmd::PlotArgs),
    /// Run the verification suite (exactness, convergence rates) and print a table.
    Verify(verify::VerifyArgs),
    /// Benchmarks timed against reference codes.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

fn main() -> ExitCode {
    logger::install();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Resume(args) => run::resume(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Migration(args) => migration::run(args),
        Command::Plot(args) => plot_cmd::run(args),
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
