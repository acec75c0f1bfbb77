//! Cross-stream migration: the velocity `v = d(y_c/H)/dγ` of a trajectory over a
//! strain window, its error, and the equilibrium heights of a curve `v(y)`.
//!
//! **Velocity.** Over the window `[γ_a, γ_b]` the samples `(γ_i, y_i)` (y_c/H) give
//! the least-squares slope `v = Σ(γ_i − γ̄)(y_i − ȳ) / Σ(γ_i − γ̄)²`, attributed to the
//! window's mean height `ȳ`: for a smooth `v(y)` and a particle that moves by `Δy`
//! over the window, that is `v(ȳ)` to `O(Δy² v'')`, the first-order correction of the
//! drift (THEORY.md §7.7). Its error combines, in quadrature,
//! - the least-squares standard error `s / √Σ(γ_i − γ̄)²` (`s²` the residual variance,
//!   `n − 2` degrees of freedom), which is the error of white noise, and
//! - half the difference of the slopes of the window's two halves, which catches
//!   what white noise does not: the ripple of period ~2π, a trend (the shape or the
//!   liquid's stress still settling, or `v` changing along the way).
//!
//! A speed is **resolved** when `|v| ≥ 3 σ_v`; otherwise its direction is unknown.
//! Several meshes of one height (other mesher seeds) combine as the mean, with the
//! error `√(std² + mean σ_i²)/√N`: the mesh-to-mesh scatter enters as a noise.
//!
//! **Equilibria.** The mid-plane `y = 0` is an equilibrium by symmetry
//! (`v(−y) = −v(y)`, THEORY.md §3.1), stable when the lowest resolved speed above it
//! points down. Elsewhere, between two consecutive resolved speeds of opposite sign
//! (unresolved ones between them skipped), the zero of the linear interpolant
//! `y* = (y_i v_{i+1} − y_{i+1} v_i)/(v_{i+1} − v_i)`, with the error propagated
//! from `σ_i, σ_{i+1}` (`∂y*/∂v_i = v_{i+1}(y_i − y_{i+1})/Δv²`,
//! `∂y*/∂v_{i+1} = v_i(y_{i+1} − y_i)/Δv²`) and at least half the bracket when
//! unresolved speeds lie inside it. It is stable when `v` falls through zero
//! (`v_i > 0 > v_{i+1}` with `y_i < y_{i+1}`: the particle below moves up, above down).

use serde::{Deserialize, Serialize};

/// A speed is resolved when it is at least this many times its error.
pub const RESOLVED_SIGMAS: f64 = 3.0;
/// Heights within this of zero are the mid-plane.
pub const MID_PLANE_TOLERANCE: f64 = 1e-9;

/// The velocity of one trajectory over a window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityFit {
    /// Mean height y_c/H over the window (where `velocity` applies).
    pub height: f64,
    /// `d(y_c/H)/dγ`, the least-squares slope.
    pub velocity: f64,
    /// Its error (one standard deviation, see the module doc).
    pub error: f64,
    /// Samples in the window.
    pub samples: usize,
}

impl VelocityFit {
    /// `|v| ≥ 3 σ_v`.
    pub fn is_resolved(&self) -> bool {
        self.velocity.abs() >= RESOLVED_SIGMAS * self.error
    }
}

/// Why no velocity could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer than 6 samples in the window (3 a half).
    #[error("{found} samples in the strain window [{from}, {to}]; at least 6 are needed")]
    TooFewSamples { found: usize, from: f64, to: f64 },
}

fn slope(points: &[(f64, f64)]) -> Option<(f64, f64, f64, f64)> {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let sxx: f64 = points.iter().map(|&(x, _)| (x - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = points.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
    Some((sxy / sxx, mx, my, sxx))
}

/// The velocity of the samples `(strain, y_c/H)` with `from ≤ strain ≤ to`.
pub fn fit_velocity(samples: &[(f64, f64)], from: f64, to: f64) -> Result<VelocityFit, FitError> {
    let window: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|&(g, _)| g >= from && g <= to)
        .collect();
    let too_few = FitError::TooFewSamples {
        found: window.len(),
        from,
        to,
    };
    if window.len() < 6 {
        return Err(too_few);
    }
    let (v, mx, my, sxx) = slope(&window).ok_or(too_few.clone())?;
    let n = window.len();
    let residual: f64 = window
        .iter()
        .map(|&(x, y)| (y - my - v * (x - mx)).powi(2))
        .sum();
    let white = (residual / (n - 2) as f64 / sxx).sqrt();
    let half = n / 2;
    let (first, second) = window.split_at(half);
    let halves = match (slope(first), slope(second)) {
        (Some(a), Some(b)) => 0.5 * (a.0 - b.0).abs(),
        _ => return Err(too_few),
    };
    Ok(VelocityFit {
        height: my,
        velocity: v,
        error: white.hypot(halves),
        samples: n,
    })
}

/// Several fits of one height (other meshes) as one: the mean, with the scatter
/// and the fits' own errors as the error of the mean.
pub fn combine(fits: &[VelocityFit]) -> Option<VelocityFit> {
    let n = fits.len();
    if n == 0 {
        return None;
    }
    if n == 1 {
        return Some(fits[0]);
    }
    let nf = n as f64;
    let mean = |f: fn(&VelocityFit) -> f64| fits.iter().map(f).sum::<f64>() / nf;
    let v = mean(|f| f.velocity);
    let var = fits.iter().map(|f| (f.velocity - v).powi(2)).sum::<f64>() / (nf - 1.0);
    let own = mean(|f| f.error * f.error);
    Some(VelocityFit {
        height: mean(|f| f.height),
        velocity: v,
        error: ((var + own) / nf).sqrt(),
        samples: fits.iter().map(|f| f.samples).sum(),
    })
}

/// An equilibrium height of a `v(y)` curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Equilibrium {
    /// y/H.
    pub y_over_h: f64,
    /// Its error (0 for the mid-plane, an equilibrium by symmetry).
    pub error: f64,
    /// Stable (attracting), unstable, or unknown (no resolved speed beside it).
    pub stable: Option<bool>,
    /// The mid-plane, an equilibrium by symmetry rather than a measured zero.
    pub by_symmetry: bool,
}

/// The equilibria of the fits (any order; the mid-plane ones are used only for
/// their side's sign, not as zeros).
pub fn equilibria(fits: &[VelocityFit]) -> Vec<Equilibrium> {
    let mut points: Vec<VelocityFit> = fits
        .iter()
        .copied()
        .filter(|f| f.height.abs() > MID_PLANE_TOLERANCE && f.velocity.is_finite())
        .collect();
    points.sort_by(|a, b| a.height.total_cmp(&b.height));
    let mut found = Vec::new();
    // The mid-plane, if the curve reaches it or lies on one side of it.
    let above = points.iter().find(|f| f.height > 0.0 && f.is_resolved());
    let below = points
        .iter()
        .rev()
        .find(|f| f.height < 0.0 && f.is_resolved());
    let stable = match (above, below) {
        (Some(a), _) => Some(a.velocity < 0.0),
        (None, Some(b)) => Some(b.velocity > 0.0),
        (None, None) => None,
    };
    found.push(Equilibrium {
        y_over_h: 0.0,
        error: 0.0,
        stable,
        by_symmetry: true,
    });
    let mut previous: Option<(usize, VelocityFit)> = None;
    for (i, f) in points.iter().enumerate() {
        if !f.is_resolved() {
            continue;
        }
        if let Some((j, p)) = previous {
            // A zero between p and f, on one side of the mid-plane.
            if p.velocity.signum() != f.velocity.signum() && p.height * f.height > 0.0 {
                found.push(interpolated_zero(&p, f, i > j + 1));
            }
        }
        previous = Some((i, *f));
    }
    found.sort_by(|a, b| a.y_over_h.total_cmp(&b.y_over_h));
    found
}

fn interpolated_zero(p: &VelocityFit, f: &VelocityFit, gap: bool) -> Equilibrium {
    let (y0, v0, e0) = (p.height, p.velocity, p.error);
    let (y1, v1, e1) = (f.height, f.velocity, f.error);
    let dv = v1 - v0;
    let y = (y0 * v1 - y1 * v0) / dv;
    let d0 = v1 * (y0 - y1) / (dv * dv);
    let d1 = v0 * (y1 - y0) / (dv * dv);
    let mut error = (d0 * e0).hypot(d1 * e1);
    if gap {
        error = error.max(0.5 * (y1 - y0).abs());
    }
    Equilibrium {
        y_over_h: y,
        error,
        stable: Some(v0 > 0.0),
        by_symmetry: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(v: f64, y0: f64, ripple: f64, from: f64, to: f64) -> Vec<(f64, f64)> {
        (0..=250)
            .map(|i| {
                let g = from + (to - from) * i as f64 / 250.0;
                (g, y0 + v * g + ripple * (g).sin())
            })
            .collect()
    }

    #[test]
    fn a_straight_trajectory_gives_its_slope_exactly() {
        let s = line(-2e-3, 0.1, 0.0, 0.0, 12.0);
        let f = fit_velocity(&s, 6.0, 12.0).unwrap();
        assert!((f.velocity + 2e-3).abs() < 1e-15, "{f:?}");
        assert!(f.error < 1e-14);
        assert!((f.height - (0.1 - 2e-3 * 9.0)).abs() < 1e-12);
        assert!(f.is_resolved());
    }

    #[test]
    fn a_ripple_larger_than_the_drift_leaves_the_speed_unresolved() {
        // Drift 1e-5 over 6 strain units against a ripple of 1e-4.
        let s = line(1e-5, 0.05, 1e-4, 0.0, 12.0);
        let f = fit_velocity(&s, 6.0, 12.0).unwrap();
        assert!(f.error > 1e-5, "{f:?}");
        assert!(!f.is_resolved());
        // The same drift, with a tenth of the ripple over a longer window, is resolved.
        let s = line(1e-5, 0.05, 1e-6, 0.0, 60.0);
        let f = fit_velocity(&s, 12.0, 60.0).unwrap();
        assert!(f.is_resolved(), "{f:?}");
        assert!((f.velocity - 1e-5).abs() < 3.0 * f.error);
    }

    #[test]
    fn too_few_samples_is_an_error() {
        let s = line(1e-3, 0.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            fit_velocity(&s[..4], 0.0, 1.0),
            Err(FitError::TooFewSamples { found: 4, .. })
        ));
    }

    fn fit(height: f64, velocity: f64, error: f64) -> VelocityFit {
        VelocityFit {
            height,
            velocity,
            error,
            samples: 100,
        }
    }

    #[test]
    fn combining_meshes_takes_their_scatter_as_error() {
        let c = combine(&[fit(0.1, 1.0, 0.0), fit(0.1, 3.0, 0.0)]).unwrap();
        assert_eq!(c.velocity, 2.0);
        // std = √2, error of the mean √2/√2 = 1.
        assert!((c.error - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_newtonian_curve_has_the_stable_mid_plane_only() {
        let fits: Vec<_> = [0.0, 0.1, 0.2, 0.3]
            .iter()
            .map(|&y| fit(y, -0.01 * y, 1e-5))
            .collect();
        let e = equilibria(&fits);
        assert_eq!(e.len(), 1);
        assert!(e[0].by_symmetry && e[0].stable == Some(true));
    }

    #[test]
    fn a_zero_between_resolved_speeds_is_found_with_its_error_and_stability() {
        // v = −(y − 0.15)·0.01 above the mid-plane: pushed away from the mid-plane
        // below 0.15, towards it above: a stable height at 0.15, an unstable mid-plane.
        let fits: Vec<_> = [0.05, 0.1, 0.2, 0.25]
            .iter()
            .map(|&y| fit(y, -0.01 * (y - 0.15), 1e-5))
            .collect();
        let e = equilibria(&fits);
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!(e[0].stable, Some(false));
        assert!((e[1].y_over_h - 0.15).abs() < 1e-12);
        assert_eq!(e[1].stable, Some(true));
        // Bracket 0.1–0.2, v = ±5e-4: |∂y*/∂v| = 5e-4·0.1/(1e-3)² = 50; error 50·1e-5·√2.
        assert!(
            (e[1].error - 50.0 * 1e-5 * 2f64.sqrt()).abs() < 1e-9,
            "{e:?}"
        );
    }

    #[test]
    fn unresolved_speeds_inside_a_bracket_widen_its_error() {
        let fits = [
            fit(0.05, 1e-3, 1e-5),
            fit(0.1, 1e-6, 1e-5),
            fit(0.2, -1e-3, 1e-5),
        ];
        let e = equilibria(&fits);
        assert_eq!(e.len(), 2);
        assert!((e[1].y_over_h - 0.125).abs() < 1e-12);
        assert!((e[1].error - 0.075).abs() < 1e-12);
    }
}
