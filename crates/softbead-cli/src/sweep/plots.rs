//! The sweep's plots (PNG, drawn like a run's in [`crate::plots`]):
//!
//! - `D.png`, `theta.png`: D and θ against the first swept key, one curve per
//!   value of the other keys (per combination, with three or more). A filled
//!   marker is a steady value; an open one is the final value of a run that
//!   did not become steady; failed runs are left out. A non-numeric first key (`matrix.model`) is
//!   spaced evenly, labelled with its values.
//! - `yc.png`: every case's y_c/H against strain, overlaid.

use super::record::{as_number, Record};
use super::spec::value_token;
use super::summary::CaseResult;
use crate::plots::{frame, have_font, label_axes, partial_name, range_of, FAMILY, HEIGHT, WIDTH};
use plotters::prelude::*;
use std::path::Path;

pub const SWEEP_PLOTS: [&str; 3] = ["D.png", "theta.png", "yc.png"];

/// Draws the three plots into `dir`.
pub fn write_sweep_plots(
    dir: &Path,
    record: &Record,
    results: &[CaseResult],
) -> Result<(), String> {
    let text = have_font();
    let by_param = [
        (
            "D.png",
            "D",
            "Deformation D (filled: steady; open: final, not steady)",
            CaseResult::d as fn(&CaseResult) -> Option<f64>,
        ),
        (
            "theta.png",
            "theta [deg]",
            "Orientation theta (filled: steady; open: final, not steady)",
            CaseResult::theta,
        ),
    ];
    for (file, y_desc, title, value) in by_param {
        let target = dir.join(file);
        let partial = dir.join(partial_name(file));
        draw_against_param(&partial, record, results, title, y_desc, value, text)
            .map_err(|e| format!("cannot draw {}: {e}", target.display()))?;
        std::fs::rename(&partial, &target)
            .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
    }
    let target = dir.join("yc.png");
    let partial = dir.join(partial_name("yc.png"));
    draw_trajectories(&partial, record, results, text)
        .map_err(|e| format!("cannot draw {}: {e}", target.display()))?;
    std::fs::rename(&partial, &target)
        .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
    Ok(())
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A point of a curve: x, y, and whether the value is steady.
type Marker = (f64, f64, bool);

/// Ten colours that stay apart on white (matplotlib's "tab10"), then repeats.
fn colour(i: usize) -> RGBAColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[i % TAB10.len()];
    RGBColor(r, g, b).to_rgba()
}

/// The label of a case by all but its first swept value ("" for one key).
fn curve_label(record: &Record, values: &[toml::Value]) -> String {
    record
        .keys
        .iter()
        .zip(values)
        .skip(1)
        .map(|(k, v)| format!("{} = {}", short(k), value_token(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn short(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

#[allow(clippy::too_many_arguments)]
fn draw_against_param(
    path: &Path,
    record: &Record,
    results: &[CaseResult],
    title: &str,
    y_desc: &str,
    value: fn(&CaseResult) -> Option<f64>,
    text: bool,
) -> DrawResult {
    // The first key's values, in order of first appearance.
    let mut firsts: Vec<toml::Value> = Vec::new();
    for r in results {
        if let Some(v) = r.values.first() {
            if !firsts.iter().any(|f| value_token(f) == value_token(v)) {
                firsts.push(v.clone());
            }
        }
    }
    let numeric = firsts.iter().all(|v| as_number(v).is_some());
    let x_of = |v: &toml::Value| -> f64 {
        if numeric {
            as_number(v).unwrap_or(0.0)
        } else {
            firsts
                .iter()
                .position(|f| value_token(f) == value_token(v))
                .unwrap_or(0) as f64
        }
    };
    // Curves: one per label of the other keys, in order of appearance.
    let mut curves: Vec<(String, Vec<Marker>)> = Vec::new();
    for r in results {
        // A failed run's last value is no result.
        if r.status == "failed" {
            continue;
        }
        let (Some(first), Some(y)) = (r.values.first(), value(r)) else {
            continue;
        };
        let label = curve_label(record, &r.values);
        let point = (x_of(first), y, r.steady);
        match curves.iter_mut().find(|(l, _)| *l == label) {
            Some((_, pts)) => pts.push(point),
            None => curves.push((label, vec![point])),
        }
    }
    for (_, pts) in &mut curves {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let all = || curves.iter().flat_map(|(_, p)| p.iter());
    let (x_lo, x_hi) = if numeric {
        range_of(firsts.iter().filter_map(as_number))
    } else {
        (-0.5, firsts.len() as f64 - 0.5)
    };
    let (y_lo, y_hi) = range_of(all().map(|p| p.1));

    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    frame(&mut builder, text, title, 20, 80);
    let mut chart = builder.build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
    let first_key = record.keys.first().map_or("", |k| k.as_str());
    let labels: Vec<String> = firsts.iter().map(value_token).collect();
    let categorical = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
            labels[i as usize].clone()
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    label_axes(&mut mesh, first_key, y_desc, text);
    if text && !numeric {
        mesh.x_labels(labels.len() * 2 + 1)
            .x_label_formatter(&categorical);
    }
    mesh.draw()?;
    for (i, (label, pts)) in curves.iter().enumerate() {
        let color = colour(i);
        let series = chart.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0, p.1)),
            color.stroke_width(2),
        ))?;
        if text && !label.is_empty() {
            series.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        chart.draw_series(pts.iter().map(|p| {
            let style = if p.2 {
                color.filled()
            } else {
                color.stroke_width(2)
            };
            Circle::new((p.0, p.1), 5, style)
        }))?;
    }
    if text && curves.iter().any(|(l, _)| !l.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn draw_trajectories(
    path: &Path,
    record: &Record,
    results: &[CaseResult],
    text: bool,
) -> DrawResult {
    let traces: Vec<(String, Vec<(f64, f64)>)> = results
        .iter()
        .map(|r| {
            let label = record
                .keys
                .iter()
                .zip(&r.values)
                .map(|(k, v)| format!("{} = {}", short(k), value_token(v)))
                .collect::<Vec<_>>()
                .join(", ");
            let pts = r
                .series
                .iter()
                .map(|s| (s.strain, s.y_c_over_h))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            (label, pts)
        })
        .collect();
    let all = || traces.iter().flat_map(|(_, p)| p.iter());
    let x_hi = all().map(|p| p.0).fold(0.0, f64::max).max(1e-6);
    let (y_lo, y_hi) = range_of(all().map(|p| p.1));

    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    frame(
        &mut builder,
        text,
        "Height of the particle centre, every case",
        20,
        90,
    );
    let mut chart = builder.build_cartesian_2d(0.0..x_hi, y_lo..y_hi)?;
    let mut mesh = chart.configure_mesh();
    label_axes(&mut mesh, "strain", "y_c / H", text);
    mesh.draw()?;
    for (i, (label, pts)) in traces.iter().enumerate() {
        if pts.is_empty() {
            continue;
        }
        let color = colour(i);
        let series =
            chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?;
        if text {
            series.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
    }
    if text && traces.iter().any(|(_, p)| !p.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 13))
            .draw()?;
    }
    root.present()?;
    Ok(())
}
