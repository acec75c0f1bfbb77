//! `softbead plot DIR`: draws the PNG plots again from the files on disk.
//!
//! - A run directory (it has `series.csv`): `D.png`, `theta.png`, `yc.png`
//!   against strain, as the run draws them ([`crate::plots`]), and `shape.png`,
//!   the particle's section by the shear plane, from the last particle surface
//!   written (`fields/surface_NNNN.vtu`, the highest NNNN) when there is one.
//! - A sweep directory (it has `sweep.json`): the sweep plots
//!   ([`crate::sweep::plots`]) from each case's `summary.json` and
//!   `series.csv`; `summary.csv` is left alone (`softbead sweep --collect`
//!   writes it).

use crate::rundir::{FIELDS_DIR, PLOT_FILES, SERIES_FILE, SUMMARY_FILE};
use crate::series_read::read_series;
use crate::sweep::plots::{write_sweep_plots, SWEEP_PLOTS};
use crate::sweep::record::{Record, RECORD_FILE};
use crate::sweep::summary;
use crate::CliError;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct PlotArgs {
    /// A run directory (with series.csv) or a sweep directory (with sweep.json).
    dir: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

/// `softbead plot`.
pub fn run(args: PlotArgs) -> Result<ExitCode, CliError> {
    let dir = &args.dir;
    if !dir.is_dir() {
        return Err(CliError::Input(format!(
            "{}: no such directory",
            dir.display()
        )));
    }
    let written: Vec<PathBuf> = if dir.join(RECORD_FILE).is_file() {
        let record = Record::read(dir)?;
        let results = summary::collect(dir, &record);
        write_sweep_plots(dir, &record, &results).map_err(CliError::Failed)?;
        SWEEP_PLOTS.iter().map(|p| dir.join(p)).collect()
    } else if dir.join(SERIES_FILE).is_file() {
        let rows = read_series(dir)?;
        if rows.is_empty() {
            return Err(CliError::Input(format!(
                "{}: no rows yet (the run has not completed a step)",
                dir.join(SERIES_FILE).display()
            )));
        }
        crate::plots::write_plots(dir, &rows).map_err(CliError::Failed)?;
        let mut written: Vec<PathBuf> = PLOT_FILES.iter().map(|p| dir.join(p)).collect();
        let z_c = rows.last().map_or(0.0, |r| r.centroid[2]);
        if let Some(shape) = redraw_shape(dir, z_c)? {
            written.push(shape);
        }
        written
    } else {
        return Err(CliError::Input(format!(
            "{}: neither a run directory (no {SERIES_FILE}) nor a sweep directory (no \
             {RECORD_FILE})",
            dir.display()
        )));
    };
    if !args.quiet {
        for path in written {
            println!("{}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Draws `shape.png` again from the last particle surface file of the run
/// directory `dir` (the section by `z = z_c`); `None` if the run wrote none.
fn redraw_shape(dir: &std::path::Path, z_c: f64) -> Result<Option<PathBuf>, CliError> {
    use softbead::io::vtu_read::VtuFile;
    /// VTK's six-node (quadratic) triangle.
    const VTK_QUADRATIC_TRIANGLE: u8 = 22;
    let last = std::fs::read_dir(dir.join(FIELDS_DIR))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("surface_") && n.ends_with(".vtu"))
        })
        .max();
    let Some(path) = last else {
        return Ok(None);
    };
    let bad = |why: String| CliError::Input(format!("{}: {why}", path.display()));
    let text = std::fs::read_to_string(&path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let vtu = VtuFile::parse(&text).map_err(|e| bad(e.to_string()))?;
    let mut surface = Vec::with_capacity(vtu.num_cells());
    for c in 0..vtu.num_cells() {
        let ids = vtu.cell(c);
        if vtu.types[c] != VTK_QUADRATIC_TRIANGLE || ids.len() != 6 {
            return Err(bad(format!("cell {c} is not a six-node triangle")));
        }
        let mut triangle = [[0.0; 3]; 6];
        for (node, &id) in triangle.iter_mut().zip(ids) {
            *node = *usize::try_from(id)
                .ok()
                .and_then(|i| vtu.points.get(i))
                .ok_or_else(|| bad(format!("cell {c} names point {id}, which does not exist")))?;
        }
        surface.push(triangle);
    }
    let height = crate::sweep::state::read_summary(dir)
        .and_then(|v| v["wall_separation_H"].as_f64())
        .ok_or_else(|| {
            CliError::Input(format!(
                "{}: no wall_separation_H (needed to draw the walls in shape.png)",
                dir.join(SUMMARY_FILE).display()
            ))
        })?;
    let strain = vtu.time().unwrap_or(f64::NAN);
    crate::plots::write_particle_section(dir, &surface, z_c, height, strain)
        .map_err(CliError::Failed)?;
    Ok(Some(dir.join(crate::plots::SHAPE_FILE)))
}
