//! `softbead bench …`: timed reference problems.

use crate::{resources::peak_rss_mb, CliError};
use clap::{Args, Subcommand};
use softbead::bench::stokes;
use softbead::fem::stokes_solver::StokesSolverKind;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// The reference Stokes problem: Couette flow in the 8×4×8 periodic box.
    Stokes(StokesArgs),
}

#[derive(Args)]
pub struct StokesArgs {
    /// Cells across the gap N (the mesh has 2N × N × 2N hexahedra, six tetrahedra each).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=64))]
    ny: u64,
    /// Viscosity inside the unit sphere (relative to the liquid's); uniform when omitted.
    #[arg(long)]
    viscosity_ratio: Option<f64>,
    /// Linear solver: auto, direct or iterative.
    #[arg(long, default_value = "auto", value_parser = parse_solver)]
    solver: StokesSolverKind,
    /// Relative residual to reach.
    #[arg(long, default_value_t = 1e-8)]
    rtol: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

fn parse_solver(s: &str) -> Result<StokesSolverKind, String> {
    match s {
        "auto" => Ok(StokesSolverKind::Auto),
        "direct" => Ok(StokesSolverKind::Direct),
        "iterative" => Ok(StokesSolverKind::Iterative),
        _ => Err(format!(
            "unknown solver '{s}' (allowed: auto, direct, iterative)"
        )),
    }
}

pub fn run(cmd: BenchCommand) -> Result<ExitCode, CliError> {
    match cmd {
        BenchCommand::Stokes(a) => stokes_bench(a),
    }
}

fn stokes_bench(a: StokesArgs) -> Result<ExitCode, CliError> {
    if let Some(k) = a.viscosity_ratio {
        if !(k.is_finite() && k > 0.0) {
            return Err(CliError::Input(format!(
                "--viscosity-ratio must be a positive number, got {k}"
            )));
        }
    }
    if !(a.rtol > 0.0 && a.rtol < 1.0) {
        return Err(CliError::Input(format!(
            "--rtol must lie in (0, 1), got {}",
            a.rtol
        )));
    }
    let r = stokes::run(a.ny as usize, a.viscosity_ratio, a.solver, a.rtol)
        .map_err(|e| CliError::Failed(format!("bench stokes --ny {}: {e}", a.ny)))?;
    let rss = peak_rss_mb().unwrap_or(f64::NAN);
    if a.json {
        let mut v = serde_json::to_value(&r).expect("serialisable");
        v["peak_rss_mb"] = serde_json::json!(rss);
        println!("{v}");
    } else {
        println!(
            "softbead bench stokes: N = {}, viscosity ratio {}",
            r.ny, r.viscosity_ratio
        );
        println!(
            "  cells {}  dofs {}  unknowns {}  matrix nnz {}",
            r.num_cells, r.dofs, r.unknowns, r.matrix_nnz
        );
        println!("  setup {:.3} s  assembly {:.3} s  solve {:.3} s ({:?}, {} iterations, residual {:.2e})",
            r.setup_s, r.assembly_s, r.solve_s, r.solver_kind, r.iterations, r.solver.relative_residual);
        println!(
            "  couette error {:.3e}  effective viscosity {:.10}  peak RSS {:.0} MB",
            r.couette_error, r.effective_viscosity, rss
        );
    }
    Ok(ExitCode::SUCCESS)
}
