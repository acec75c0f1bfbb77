//! `softbead bench …`: timed reference problems.
//!
//! - `stokes`: the reference Stokes problem (Couette flow in the 8×4×8 box);
//! - `step`: the per-step cost of a case (the built-in default case unless a
//!   config is given), by stage, over a number of steps;
//! - `run`: the time to steady state of a case (Ca = 0.1, confinement 0.5 at
//!   the default numerics unless a config is given), with the steady test of
//!   `softbead run`.

use crate::config::{self, Config, BUILT_IN_SOURCE};
use crate::{resources::peak_rss_mb, run, CliError};
use clap::{Args, Subcommand};
use softbead::analysis::steady::{Sample, SteadyTest};
use softbead::bench::stokes;
use softbead::fem::stokes_solver::StokesSolverKind;
use softbead::sim::{Simulation, StageTimes};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// The reference Stokes problem: Couette flow in the 8×4×8 periodic box.
    Stokes(StokesArgs),
    /// Per-step cost of a case by stage (the built-in default case by default).
    Step(StepArgs),
    /// Time to steady state of a case (Ca 0.1, confinement 0.5, default numerics by default).
    Run(RunBenchArgs),
}

#[derive(Args)]
pub struct StepArgs {
    /// The case (TOML); the built-in default case when omitted.
    config: Option<PathBuf>,
    /// Steps to time (after the first, which is reported apart).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=100000))]
    steps: u64,
    /// Override a config key (`section.key=value`), repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct RunBenchArgs {
    /// The case (TOML); the library defaults (Ca 0.1, confinement 0.5) when omitted.
    config: Option<PathBuf>,
    /// Give up (exit 1) if not steady by this strain.
    #[arg(long, default_value_t = 60.0)]
    max_strain: f64,
    /// Override a config key (`section.key=value`), repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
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
        BenchCommand::Step(a) => step_bench(a),
        BenchCommand::Run(a) => run_bench(a),
    }
}

/// The case of a bench: `path`, or the given built-in text.
fn bench_config(
    path: Option<&PathBuf>,
    built_in: &str,
    set: &[String],
) -> Result<Config, CliError> {
    match path {
        Some(p) => config::resolve_file(p, set),
        None => config::resolve(built_in, BUILT_IN_SOURCE, set),
    }
    .map_err(|e| CliError::Input(e.to_string()))
}

/// Meshes the case and returns the simulation with its set-up time.
fn start(config: &Config) -> Result<(Simulation, f64), CliError> {
    let params = run::parameters(config)?;
    let t = Instant::now();
    let sim = Simulation::new(params).map_err(|e| CliError::Failed(format!("set-up: {e}")))?;
    Ok((sim, t.elapsed().as_secs_f64()))
}

/// Per-stage seconds as (name, seconds) pairs, in the order of the step.
fn stages(t: &StageTimes, factorisation_s: f64) -> [(&'static str, f64); 8] {
    [
        ("assembly", t.assembly),
        ("factorisation/preconditioner", factorisation_s),
        ("stokes solve", t.stokes_solve - factorisation_s),
        ("gradient projection", t.projection),
        ("stress transport", t.transport),
        ("mesh motion", t.mesh_motion),
        ("remeshing", t.remesh),
        ("diagnostics", t.diagnostics),
    ]
}

fn step_bench(a: StepArgs) -> Result<ExitCode, CliError> {
    let config = bench_config(a.config.as_ref(), run::DEFAULT_CASE, &a.set)?;
    let (mut sim, setup_s) = start(&config)?;
    let failed = |e| CliError::Failed(format!("bench step: {e}"));
    // The first step carries the symbolic analysis and first factorisation.
    let t = Instant::now();
    let first = sim.step().map_err(failed)?;
    let first_s = t.elapsed().as_secs_f64();
    let before = sim.times;
    let mut factorisation_s = 0.0;
    let mut iterations = 0;
    let t = Instant::now();
    for _ in 0..a.steps {
        let r = sim.step().map_err(failed)?;
        factorisation_s += r.stokes.analysis_s + r.stokes.setup_s;
        iterations += r.stokes.iterations;
    }
    let loop_s = t.elapsed().as_secs_f64();
    let per = sim.times - before;
    let rss = peak_rss_mb().unwrap_or(f64::NAN);
    let n = a.steps as f64;
    if a.json {
        let stages: serde_json::Map<String, serde_json::Value> = stages(&per, factorisation_s)
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v / n)))
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "dofs": sim.num_dofs(),
                "unknowns": sim.num_unknowns(),
                "cells": sim.state.mesh.num_cells(),
                "steps": a.steps,
                "setup_s": setup_s,
                "first_step_s": first_s,
                "step_s": loop_s / n,
                "stage_s_per_step": stages,
                "stokes_iterations_per_step": iterations as f64 / n,
                "factorisations": sim.num_factorisations(),
                "remeshes": sim.state.num_remeshes,
                "peak_rss_mb": rss,
                "D": first.shape.deformation,
            })
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "softbead bench step: {} steps of dt {} ({} cells, {} dofs, {} unknowns)",
        a.steps,
        sim.params.dt,
        sim.state.mesh.num_cells(),
        sim.num_dofs(),
        sim.num_unknowns()
    );
    println!("  meshing and set-up {setup_s:.2} s; first step {first_s:.2} s");
    println!(
        "  per step {:.3} s (Stokes: {:.1} refinement/Krylov iterations, {} factorisations over the run)",
        loop_s / n,
        iterations as f64 / n,
        sim.num_factorisations()
    );
    for (name, s) in stages(&per, factorisation_s) {
        println!(
            "    {name:<30} {:>8.4} s  {:>5.1} %",
            s / n,
            100.0 * s / loop_s
        );
    }
    println!(
        "  remeshes {}  peak RSS {rss:.0} MB",
        sim.state.num_remeshes
    );
    Ok(ExitCode::SUCCESS)
}

fn run_bench(a: RunBenchArgs) -> Result<ExitCode, CliError> {
    if !(a.max_strain.is_finite() && a.max_strain > 0.0) {
        return Err(CliError::Input(format!(
            "--max-strain must be a positive number, got {}",
            a.max_strain
        )));
    }
    let config = bench_config(a.config.as_ref(), "", &a.set)?;
    let (mut sim, setup_s) = start(&config)?;
    // Steps of run.dt, the last one reaching past --max-strain if need be.
    let dt = sim.params.dt;
    let max_steps = (a.max_strain / dt).ceil() as u64;
    let test = SteadyTest {
        tolerance: config.run.steady_tolerance,
        ..SteadyTest::default()
    };
    let mut samples = Vec::new();
    let t = Instant::now();
    let mut steady = None;
    for _ in 0..max_steps {
        let r = sim
            .step()
            .map_err(|e| CliError::Failed(format!("bench run: {e}")))?;
        samples.push(Sample {
            strain: sim.state.strain,
            deformation: r.shape.deformation,
            theta_deg: r.shape.theta_deg,
        });
        steady = test.check(&samples);
        if steady.is_some() {
            break;
        }
    }
    let wall_s = t.elapsed().as_secs_f64();
    let rss = peak_rss_mb().unwrap_or(f64::NAN);
    let Some(v) = steady else {
        return Err(CliError::Failed(format!(
            "bench run: not steady by strain {} ({wall_s:.1} s)",
            a.max_strain
        )));
    };
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "dofs": sim.num_dofs(),
                "unknowns": sim.num_unknowns(),
                "dt": dt,
                "setup_s": setup_s,
                "time_to_steady_s": setup_s + wall_s,
                "steady_strain": v.strain,
                "steps": sim.state.step,
                "D": v.deformation,
                "D_ripple": v.deformation_ripple,
                "theta_deg": v.theta_deg,
                "theta_ripple_deg": v.theta_ripple_deg,
                "remeshes": sim.state.num_remeshes,
                "factorisations": sim.num_factorisations(),
                "stage_times_s": sim.times,
                "peak_rss_mb": rss,
            })
        );
    } else {
        println!(
            "softbead bench run: Ca {}, confinement {}, dt {dt}, {} dofs",
            config.particle.capillary,
            config.domain.confinement,
            sim.num_dofs()
        );
        println!(
            "  steady at strain {:.2} (step {}): D = {:.5} ± {:.5}, theta = {:.3} ± {:.3} deg",
            v.strain,
            sim.state.step,
            v.deformation,
            v.deformation_ripple,
            v.theta_deg,
            v.theta_ripple_deg
        );
        println!(
            "  time to steady state {:.1} s (set-up {setup_s:.1} s, {:.3} s per step); remeshes {}; \
             Stokes factorisations {}; peak RSS {rss:.0} MB",
            setup_s + wall_s,
            wall_s / sim.state.step as f64,
            sim.state.num_remeshes,
            sim.num_factorisations()
        );
    }
    Ok(ExitCode::SUCCESS)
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
