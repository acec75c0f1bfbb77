//! How much memory a run will need, estimated before it starts, and the
//! refusal of a run that would not fit (exit code 2).
//!
//! Two estimates, both calibrated against the measured peak resident set of
//! runs of several mesh sizes (docs/RELIABILITY.md, "Memory"):
//!
//! 1. **From the config**, before meshing: the number of cells is about
//!    `C_cells ∫_box h(x)⁻³ dx`, with the mesher's size field `h` (the
//!    particle size inside the particle and on its surface, growing linearly
//!    to the far size over the grading distance, measured to the nearest
//!    periodic image of the particle), integrated on a grid; the number of
//!    Stokes unknowns is about `C_unknowns` per cell.
//! 2. **From the mesh**, once it exists: the exact number of unknowns.
//!
//! Memory from unknowns `n`: `base + a n^p` for the direct solver (the fill of
//! the sparse factorisation dominates and grows faster than `n`), and
//! `base + b n` for the iterative one. The run's solver is the one
//! `solver.stokes` picks for `n` (`auto`: direct up to 150 000 unknowns).
//! The direct fit depends on `solver.factor_precision`: single-precision factors
//! (the default) hold half the bytes, and the peak is 35–40 % lower.

use crate::config::{Config, StokesMethod};
use crate::resources::mem_available_mb;
use crate::CliError;
use softbead::fem::stokes_solver::AUTO_DIRECT_LIMIT;
use softbead::la::direct::FactorPrecision;

/// Cells per unit of `∫ h⁻³ dx` (calibrated: 8.3 to 9.3 over the runs measured).
const CELLS_PER_INVERSE_CUBE: f64 = 9.0;
/// Stokes unknowns per cell (calibrated: 3.7 on the coarsest mesh, 4.05 on the finest).
const UNKNOWNS_PER_CELL: f64 = 4.0;
/// Resident memory of the program before any mesh (MB).
const BASE_MB: f64 = 10.0;
/// Direct solver with double-precision factors: `DIRECT_MB_COEFFICIENT ·
/// n^DIRECT_EXPONENT` MB (fit within 3.5 % to 5.6k–116k unknowns).
const DIRECT_MB_COEFFICIENT: f64 = 2.447e-4;
const DIRECT_EXPONENT: f64 = 1.3675;
/// The same with single-precision factors (fit within 7 % to 19k–116k unknowns,
/// peaks 125, 384, 593 and 1225 MB at 19,030, 48,114, 66,166 and 116,171
/// unknowns; docs/RELIABILITY.md).
const SINGLE_DIRECT_MB_COEFFICIENT: f64 = 4.92e-4;
const SINGLE_DIRECT_EXPONENT: f64 = 1.262;
/// Iterative solver: MB per unknown (fit within 12 % to 48k–195k unknowns).
const ITERATIVE_MB_PER_UNKNOWN: f64 = 1.8e-3;
/// Safety factor applied to the estimate before comparing with the limit.
const MARGIN: f64 = 1.25;

/// An estimate of a run's needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Cells (estimated, or counted).
    pub cells: f64,
    /// Stokes unknowns (estimated, or counted).
    pub unknowns: f64,
    /// Whether the Stokes solver will be the direct one.
    pub direct: bool,
    /// Peak resident memory (MB).
    pub mb: f64,
}

impl MemoryEstimate {
    pub fn to_json(self) -> serde_json::Value {
        serde_json::json!({
            "cells": self.cells.round(),
            "unknowns": self.unknowns.round(),
            "solver": if self.direct { "direct" } else { "iterative" },
            "peak_mb": self.mb.round(),
        })
    }
}

/// Whether `solver.stokes` gives the direct solver for `unknowns`.
fn is_direct(config: &Config, unknowns: f64) -> bool {
    match config.solver.stokes {
        StokesMethod::Direct => true,
        StokesMethod::Iterative => false,
        StokesMethod::Auto => unknowns <= AUTO_DIRECT_LIMIT as f64,
    }
}

/// Peak memory (MB) for `unknowns` Stokes unknowns.
pub fn memory_mb(unknowns: f64, direct: bool, precision: FactorPrecision) -> f64 {
    let solver = match (direct, precision) {
        (true, FactorPrecision::Double) => DIRECT_MB_COEFFICIENT * unknowns.powf(DIRECT_EXPONENT),
        (true, FactorPrecision::Single) => {
            SINGLE_DIRECT_MB_COEFFICIENT * unknowns.powf(SINGLE_DIRECT_EXPONENT)
        }
        (false, _) => ITERATIVE_MB_PER_UNKNOWN * unknowns,
    };
    BASE_MB + solver
}

/// `∫_box h(x)⁻³ dx` for the config's mesh sizes (module docs), on a grid.
pub fn inverse_cube_integral(config: &Config) -> f64 {
    const N: usize = 48;
    let (lx, lz) = (config.domain.length_x, config.domain.length_z);
    let height = config.wall_separation();
    let y0 = config.particle.initial_y * height;
    let m = &config.mesh;
    let size = |d: f64| {
        if d <= 0.0 {
            m.size_particle
        } else {
            m.size_particle + (m.size_far - m.size_particle) * (d / m.grading_distance).min(1.0)
        }
    };
    let (dx, dy, dz) = (lx / N as f64, height / N as f64, lz / N as f64);
    let mut sum = 0.0;
    for i in 0..N {
        let x = -0.5 * lx + (i as f64 + 0.5) * dx;
        for j in 0..N {
            let y = -0.5 * height + (j as f64 + 0.5) * dy;
            for k in 0..N {
                let z = -0.5 * lz + (k as f64 + 0.5) * dz;
                let mut d = f64::INFINITY;
                for sx in [-1.0, 0.0, 1.0] {
                    for sz in [-1.0, 0.0, 1.0] {
                        let (ex, ey, ez) = (x - sx * lx, y - y0, z - sz * lz);
                        d = d.min((ex * ex + ey * ey + ez * ez).sqrt() - 1.0);
                    }
                }
                sum += size(d).powi(-3);
            }
        }
    }
    sum * dx * dy * dz
}

/// The estimate from the config alone (before meshing).
pub fn estimate_from_config(config: &Config) -> MemoryEstimate {
    let cells = CELLS_PER_INVERSE_CUBE * inverse_cube_integral(config);
    let unknowns = UNKNOWNS_PER_CELL * cells;
    let direct = is_direct(config, unknowns);
    MemoryEstimate {
        cells,
        unknowns,
        direct,
        mb: memory_mb(unknowns, direct, config.solver.factor_precision),
    }
}

/// The estimate for a mesh of `cells` cells and `unknowns` Stokes unknowns.
pub fn estimate_from_mesh(config: &Config, cells: usize, unknowns: usize) -> MemoryEstimate {
    let direct = is_direct(config, unknowns as f64);
    MemoryEstimate {
        cells: cells as f64,
        unknowns: unknowns as f64,
        direct,
        mb: memory_mb(unknowns as f64, direct, config.solver.factor_precision),
    }
}

/// The memory the run may use (MB) and where the limit comes from:
/// `run.max_memory_gb` if set, else MemAvailable; `None` if neither is known.
pub fn limit_mb(config: &Config) -> Option<(f64, &'static str)> {
    if config.run.max_memory_gb > 0.0 {
        Some((config.run.max_memory_gb * 1024.0, "run.max_memory_gb"))
    } else {
        mem_available_mb().map(|mb| (mb, "MemAvailable in /proc/meminfo"))
    }
}

/// Refuses (exit code 2) a run whose estimate, with a margin, exceeds the limit.
pub fn check(config: &Config, estimate: &MemoryEstimate, when: &str) -> Result<(), CliError> {
    let Some((limit, source)) = limit_mb(config) else {
        return Ok(());
    };
    let needed = MARGIN * estimate.mb;
    if needed <= limit {
        return Ok(());
    }
    Err(CliError::Input(format!(
        "the run would need about {} of memory ({when}: ~{:.0} cells, ~{:.0} Stokes unknowns, \
         {} solver; estimate {:.0} MB plus {:.0} % margin), more than the {} allowed ({source}); \
         coarsen the mesh (mesh.size_particle, mesh.size_far), shrink the box (domain.length_x, \
         domain.length_z), use solver.stokes = \"iterative\", or raise run.max_memory_gb",
        size_text(needed),
        estimate.cells,
        estimate.unknowns,
        if estimate.direct {
            "direct"
        } else {
            "iterative"
        },
        estimate.mb,
        (MARGIN - 1.0) * 100.0,
        size_text(limit),
    )))
}

/// `850 MB`, `3.2 GB`.
fn size_text(mb: f64) -> String {
    if mb >= 1024.0 {
        format!("{:.1} GB", mb / 1024.0)
    } else {
        format!("{mb:.0} MB")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct-solver models against the measured peaks they were fitted to
    /// (docs/RELIABILITY.md, "Memory").
    #[test]
    fn the_direct_models_match_their_calibration_runs() {
        let single = [
            (19_030.0, 125.0),
            (48_114.0, 384.0),
            (66_166.0, 593.0),
            (116_171.0, 1225.0),
        ];
        for (n, mb) in single {
            let model = memory_mb(n, true, FactorPrecision::Single);
            assert!(
                (model / mb - 1.0).abs() < 0.08,
                "single, {n} unknowns: {model} MB"
            );
        }
        let double = [(19_002.0, 185.0), (65_959.0, 989.0), (115_906.0, 2006.0)];
        for (n, mb) in double {
            let model = memory_mb(n, true, FactorPrecision::Double);
            assert!(
                (model / mb - 1.0).abs() < 0.04,
                "double, {n} unknowns: {model} MB"
            );
        }
    }
}
