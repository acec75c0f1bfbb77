//! What a run tells the person watching it.
//!
//! - standard error is a terminal: an indicatif bar (step, strain, D, ETA),
//!   with notes printed above it;
//! - otherwise (a log file, CI): one plain line on standard output every ~5 %
//!   of the run, with an ETA;
//! - `--quiet`: nothing (errors are still printed, by `main`).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How the run reports.
pub enum Progress {
    Quiet,
    Plain {
        total: u64,
        first: u64,
        started: Instant,
        /// The last twentieth reported.
        reported: u64,
    },
    Bar(ProgressBar),
}

impl Progress {
    /// Chooses the reporter for steps `first+1 ..= total`.
    pub fn new(quiet: bool, first: u64, total: u64) -> Self {
        if quiet {
            Progress::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            // The bar takes the width left, so the line never wraps.
            let style = ProgressStyle::with_template(
                "step {pos}/{len}  {msg}  [{wide_bar}]  {elapsed} ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            bar.set_style(style);
            bar.set_position(first);
            bar.reset_eta();
            bar.enable_steady_tick(Duration::from_millis(500));
            Progress::Bar(bar)
        } else {
            Progress::Plain {
                total,
                first,
                started: Instant::now(),
                reported: twentieth(first, total),
            }
        }
    }

    /// A line for people on standard output (above the bar, if any).
    pub fn note(&self, text: &str) {
        match self {
            Progress::Quiet => {}
            Progress::Plain { .. } => say(text),
            Progress::Bar(bar) => bar.suspend(|| say(text)),
        }
    }

    /// After step `step` (at `strain`, deformation `d`).
    pub fn step(&mut self, step: u64, strain: f64, d: f64, theta_deg: f64) {
        match self {
            Progress::Quiet => {}
            Progress::Bar(bar) => {
                bar.set_position(step);
                bar.set_message(format!(
                    "strain {strain:.3}  D {d:.5}  theta {theta_deg:.2}"
                ));
            }
            Progress::Plain {
                total,
                first,
                started,
                reported,
            } => {
                let k = twentieth(step, *total);
                if k > *reported || step == *total {
                    *reported = k;
                    let done = step.saturating_sub(*first).max(1) as f64;
                    let elapsed = started.elapsed().as_secs_f64();
                    let eta = elapsed / done * total.saturating_sub(step) as f64;
                    say(&format!(
                        "step {step}/{total}  strain {strain:.3}  D {d:.5}  theta {theta_deg:.2}  \
                         elapsed {}  ETA {}",
                        clock(elapsed),
                        clock(eta)
                    ));
                }
            }
        }
    }

    /// Removes the bar (before the final report or an error).
    pub fn finish(&self) {
        if let Progress::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }
}

/// One line on standard output; a closed pipe (`softbead run | head`) must
/// not stop the run, so write errors are ignored.
fn say(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}

/// Which twentieth of the run `step` completes.
fn twentieth(step: u64, total: u64) -> u64 {
    (step * 20).checked_div(total).unwrap_or(20)
}

/// Seconds as `1h02m03s`, `2m03s` or `3.4s`.
pub fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m{:02}s", s / 3600, s / 60 % 60, s % 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{seconds:.1}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_and_twentieths() {
        assert_eq!(clock(3.44), "3.4s");
        assert_eq!(clock(123.0), "2m03s");
        assert_eq!(clock(3723.0), "1h02m03s");
        assert_eq!(twentieth(0, 100), 0);
        assert_eq!(twentieth(5, 100), 1);
        assert_eq!(twentieth(99, 100), 19);
        assert_eq!(twentieth(3, 0), 20);
    }
}
