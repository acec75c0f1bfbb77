//! Numerical safety around the time step: checks after every step, recovery
//! where it makes sense, and a typed failure naming the step, the strain and
//! the cause otherwise.
//!
//! [`Simulation::safe_step`] takes one step of the configured Δt and then
//! checks the new state:
//!
//! | check | on failure |
//! | --- | --- |
//! | every value of B, G, the liquid's ln C, the mesh and the flow is finite | retry with a smaller Δt |
//! | B positive definite at every particle dof | retry with a smaller Δt |
//! | the liquid's C = e^Ψ positive definite (by construction; checked inside the step, its smallest eigenvalue reported in [`StepReport::min_eig_c`]) | retry with a smaller Δt |
//! | no straight cell inverted or below `min_quality`, no curved cell folded | remesh; if that fails, retry |
//! | `|V/V(0) − 1| <= max_volume_drift` | stop (the drift has accumulated over many steps; a smaller step now would not undo it) |
//! | the step itself failed: a linear solve, or a non-finite / indefinite field inside it | retry with a smaller Δt |
//! | meshing, remeshing or field transfer failed | stop |
//!
//! **Retry**: the step is taken again from the state before it (kept as a
//! clone; the simulation is rebuilt with [`Simulation::from_state`], costly
//! but only on this path) as 2 steps of Δt/2, then 4 of Δt/4, … up to
//! `2^max_dt_halvings` substeps. The step that succeeds ends on the configured
//! time grid (its step counter advances by one, its strain by Δt), and the
//! simulation is rebuilt at the configured Δt for the steps after it. Every
//! recovery is returned as a [`Recovery`] for the log and the run summary.
//! A run repeated (or resumed from a checkpoint before the retry) retries in
//! the same way, so restarts stay exact.
//!
//! **Failure**: a [`StepFailure`]; the simulation is then left holding the
//! state of the last failed attempt (NaNs and all, with the configured
//! parameters), for writing out and inspecting. The caller keeps its last
//! checkpoint.
//!
//! Faults can be injected for tests through [`super::faults`].

use super::faults::{self, FaultKind};
use super::{Simulation, SimulationError, State, StepReport};
use crate::ale::remesh::mesh_health;
use crate::tensor::sym_min_eigenvalue;
use std::fmt;

/// Limits of the checks and of the recovery.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyPolicy {
    /// Largest allowed `|V/V(0) − 1|` of the particle.
    pub max_volume_drift: f64,
    /// Most halvings of Δt when retrying a step (0: no retry).
    pub max_dt_halvings: u32,
}

impl Default for SafetyPolicy {
    fn default() -> Self {
        SafetyPolicy {
            max_volume_drift: 0.01,
            max_dt_halvings: 3,
        }
    }
}

/// A problem that was detected and overcome.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recovery {
    /// The step (1-based).
    pub step: u64,
    /// Strain at the start of the step.
    pub strain: f64,
    /// What went wrong.
    pub cause: String,
    /// What was done about it.
    pub action: String,
}

/// Why a step could not be taken.
#[derive(Clone, Debug, PartialEq)]
pub enum Cause {
    /// A value of a field or of the mesh is NaN or infinite.
    NonFinite {
        /// Which field.
        what: String,
    },
    /// B has a non-positive eigenvalue at some particle dof.
    IndefiniteB {
        /// The dof.
        dof: usize,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// A cell is inverted or degenerate (remeshing did not help).
    BadCell {
        /// The cell.
        cell: usize,
        /// What is wrong with it.
        what: String,
    },
    /// The particle volume drifted past the limit.
    VolumeDrift {
        /// `V/V(0)`.
        volume_ratio: f64,
        /// The allowed `|V/V(0) − 1|`.
        limit: f64,
    },
    /// A linear solve failed.
    LinearSolver {
        /// The solver's message.
        detail: String,
    },
    /// A breakdown found inside the step (non-finite flow, indefinite B).
    Breakdown {
        /// The step's message.
        detail: String,
    },
    /// Meshing, remeshing or field transfer failed (not retried).
    Other {
        /// The error's message.
        detail: String,
    },
}

impl Cause {
    /// Whether a smaller time step may avoid it.
    pub fn is_retryable(&self) -> bool {
        !matches!(self, Cause::VolumeDrift { .. } | Cause::Other { .. })
    }

    fn from_error(e: SimulationError) -> Self {
        match e {
            SimulationError::Stokes(_) | SimulationError::Linear(_) => Cause::LinearSolver {
                detail: e.to_string(),
            },
            SimulationError::Breakdown { what, .. } => Cause::Breakdown { detail: what },
            other => Cause::Other {
                detail: other.to_string(),
            },
        }
    }
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cause::NonFinite { what } => write!(f, "non-finite values in {what}"),
            Cause::IndefiniteB {
                dof,
                min_eigenvalue,
            } => write!(
                f,
                "B lost positive definiteness (particle dof {dof}, smallest eigenvalue \
                 {min_eigenvalue:.3e})"
            ),
            Cause::BadCell { cell, what } => write!(f, "cell {cell} is {what}"),
            Cause::VolumeDrift {
                volume_ratio,
                limit,
            } => write!(
                f,
                "the particle volume drifted to V/V(0) = {volume_ratio:.6}, past the limit \
                 |V/V(0) - 1| <= {limit} (run.max_volume_drift); refine the mesh or reduce run.dt"
            ),
            Cause::LinearSolver { detail }
            | Cause::Breakdown { detail }
            | Cause::Other { detail } => {
                write!(f, "{detail}")
            }
        }
    }
}

/// A step that failed for good.
#[derive(Clone, Debug, PartialEq)]
pub struct StepFailure {
    /// The step (1-based).
    pub step: u64,
    /// Strain at its start.
    pub strain: f64,
    /// The configured time step.
    pub dt: f64,
    /// Why the first attempt failed.
    pub cause: Cause,
    /// Why each retry failed, as (substeps, cause).
    pub retries: Vec<(u64, Cause)>,
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.cause)?;
        if self.retries.is_empty() {
            return if self.cause.is_retryable() {
                write!(f, " (not retried: no retries allowed)")
            } else {
                write!(f, " (not retried: a smaller step would not help)")
            };
        }
        write!(f, "; retried with a smaller step:")?;
        for (n, cause) in &self.retries {
            write!(f, " {n} steps of dt/{n}: {cause};")?;
        }
        write!(f, " giving up")
    }
}

/// What [`Simulation::safe_step`] did.
#[derive(Clone, Debug)]
pub struct SafeStep {
    /// The step's report (of its last substep, if it was retried).
    pub report: StepReport,
    /// Problems overcome during the step.
    pub recoveries: Vec<Recovery>,
}

impl Simulation {
    /// One step of the configured Δt with the checks and recovery of the
    /// module docs.
    pub fn safe_step(&mut self, policy: &SafetyPolicy) -> Result<SafeStep, StepFailure> {
        let saved = self.state.clone();
        let step = saved.step + 1;
        let mut recoveries = Vec::new();
        let cause = match self.checked_step(step, policy, &mut recoveries) {
            Ok(report) => return Ok(SafeStep { report, recoveries }),
            Err(cause) => cause,
        };
        let mut failure = StepFailure {
            step,
            strain: saved.strain,
            dt: self.params.dt,
            cause,
            retries: Vec::new(),
        };
        if !failure.cause.is_retryable() {
            return Err(failure);
        }
        let configured = self.params.clone();
        for k in 1..=policy.max_dt_halvings.min(20) {
            let n = 1u64 << k;
            let (mut sub, outcome) = match self.substeps(&saved, n, step, policy, &mut recoveries) {
                Ok(s) => s,
                Err(e) => {
                    failure.retries.push((n, Cause::from_error(e)));
                    break;
                }
            };
            match outcome {
                Ok(report) => {
                    // Back on the configured time grid and step.
                    sub.state.step = saved.step + 1;
                    sub.state.strain = saved.strain + configured.dt;
                    let (times, fields) = (sub.times, sub.fields.take());
                    let mut back = match Simulation::from_state(configured.clone(), sub.state) {
                        Ok(s) => s,
                        Err(e) => {
                            failure.retries.push((n, Cause::from_error(e)));
                            return Err(failure);
                        }
                    };
                    back.times = times;
                    back.fields = fields;
                    *self = back;
                    let tried: Vec<String> = failure
                        .retries
                        .iter()
                        .map(|(m, c)| format!("{m} steps of dt/{m} failed too ({c}); "))
                        .collect();
                    recoveries.push(Recovery {
                        step,
                        strain: saved.strain,
                        cause: failure.cause.to_string(),
                        action: format!(
                            "{}retried as {n} steps of dt/{n}, then back to dt = {}",
                            tried.concat(),
                            configured.dt
                        ),
                    });
                    return Ok(SafeStep { report, recoveries });
                }
                Err(cause) => {
                    let stop = !cause.is_retryable();
                    failure.retries.push((n, cause));
                    sub.params = configured.clone();
                    sub.times = self.times;
                    *self = sub;
                    if stop {
                        break;
                    }
                }
            }
        }
        Err(failure)
    }

    /// A simulation rebuilt from `saved` for steps of `Δt/n`, with the outcome
    /// of `n` such steps (counted as step `step`; they stop at the first that
    /// fails); an error if it cannot be rebuilt.
    fn substeps(
        &self,
        saved: &State,
        n: u64,
        step: u64,
        policy: &SafetyPolicy,
        recoveries: &mut Vec<Recovery>,
    ) -> Result<(Simulation, Result<StepReport, Cause>), SimulationError> {
        let mut params = self.params.clone();
        params.dt = self.params.dt / n as f64;
        let mut sub = Simulation::from_state(params, saved.clone())?;
        sub.times = self.times;
        let mut outcome = sub.checked_step(step, policy, recoveries);
        for _ in 1..n {
            if outcome.is_err() {
                break;
            }
            outcome = sub.checked_step(step, policy, recoveries);
        }
        Ok((sub, outcome))
    }

    /// One step of the current Δt, counted as step `step`, with the injected
    /// faults and the checks; an inverted cell is remeshed away.
    fn checked_step(
        &mut self,
        step: u64,
        policy: &SafetyPolicy,
        recoveries: &mut Vec<Recovery>,
    ) -> Result<StepReport, Cause> {
        faults::set_current_step(step);
        let strain = self.state.strain;
        if faults::fires(FaultKind::SolverFailure) {
            return Err(Cause::LinearSolver {
                detail: "Stokes solve failed: injected fault (solver-failure)".to_string(),
            });
        }
        let mut report = self.step().map_err(Cause::from_error)?;
        if self.inject_after_step() {
            report.shape = self.shape();
        }
        self.check_finite()?;
        self.check_positive_b()?;
        if let Err(cause) = self.check_cells() {
            self.remesh().map_err(|e| {
                let detail = format!("{cause}, and remeshing failed: {e}");
                Cause::BadCell {
                    cell: match cause {
                        Cause::BadCell { cell, .. } => cell,
                        _ => 0,
                    },
                    what: detail,
                }
            })?;
            self.check_cells()?;
            recoveries.push(Recovery {
                step,
                strain,
                cause: cause.to_string(),
                action: "remeshed around the particle surface".to_string(),
            });
        }
        let volume_ratio = report.shape.volume / self.state.initial_volume;
        if !volume_ratio.is_finite() {
            return Err(Cause::NonFinite {
                what: "the particle volume".to_string(),
            });
        }
        if (volume_ratio - 1.0).abs() > policy.max_volume_drift {
            return Err(Cause::VolumeDrift {
                volume_ratio,
                limit: policy.max_volume_drift,
            });
        }
        Ok(report)
    }

    fn check_finite(&self) -> Result<(), Cause> {
        let non_finite = |what: &str| {
            Err(Cause::NonFinite {
                what: what.to_string(),
            })
        };
        let state = &self.state;
        if !state
            .left_cauchy_green
            .iter()
            .flatten()
            .all(|v| v.is_finite())
        {
            return non_finite("B (left Cauchy-Green tensor)");
        }
        if !state
            .matrix_log_conformation
            .iter()
            .flatten()
            .all(|v| v.is_finite())
        {
            return non_finite("the liquid's log-conformation (ln C)");
        }
        if !state
            .velocity_gradient
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.is_finite())
        {
            return non_finite("G (projected velocity gradient)");
        }
        let mesh = &state.mesh;
        if !mesh
            .linear
            .vertices
            .iter()
            .chain(&mesh.edge_points)
            .flatten()
            .all(|v| v.is_finite())
        {
            return non_finite("the mesh node positions");
        }
        if let Some(f) = &self.fields {
            if !f.velocity.iter().flatten().all(|v| v.is_finite())
                || !f.pressure.iter().all(|v| v.is_finite())
            {
                return non_finite("the velocity or pressure");
            }
        }
        Ok(())
    }

    fn check_positive_b(&self) -> Result<(), Cause> {
        for (dof, b) in self.state.left_cauchy_green.iter().enumerate() {
            let min_eigenvalue = sym_min_eigenvalue(b);
            if min_eigenvalue.is_nan() || min_eigenvalue <= 0.0 {
                return Err(Cause::IndefiniteB {
                    dof,
                    min_eigenvalue,
                });
            }
        }
        Ok(())
    }

    /// No straight cell inverted or below the quality floor
    /// ([`Simulation::quality_floor`], the lowest quality a fresh mesh is ever
    /// accepted with, and below which a failed remesh is not deferred), no curved
    /// cell folded: the step remeshes before a cell falls below it, so such a cell
    /// means something went wrong.
    fn check_cells(&self) -> Result<(), Cause> {
        let health = mesh_health(&self.state.mesh);
        let bar = self.quality_floor();
        if health.min_radius_ratio < bar || health.min_radius_ratio.is_nan() {
            let what = if health.min_radius_ratio <= 0.0 {
                "inverted".to_string()
            } else {
                format!(
                    "degenerate (radius ratio {:.3e} < {bar:.3e}, the quality floor \
                     below mesh.min_quality = {})",
                    health.min_radius_ratio, self.params.min_quality
                )
            };
            return Err(Cause::BadCell {
                cell: health.worst_cell.unwrap_or(0),
                what,
            });
        }
        if health.min_relative_det_j <= 0.0 || health.min_relative_det_j.is_nan() {
            return Err(Cause::BadCell {
                cell: health.worst_curved_cell.unwrap_or(0),
                what: "folded (curved cell with det J <= 0)".to_string(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_drift_and_meshing_failures_are_final() {
        let retryable = [
            Cause::NonFinite { what: "B".into() },
            Cause::IndefiniteB {
                dof: 0,
                min_eigenvalue: -1.0,
            },
            Cause::BadCell {
                cell: 3,
                what: "inverted".into(),
            },
            Cause::LinearSolver {
                detail: "MINRES".into(),
            },
            Cause::Breakdown {
                detail: "NaN".into(),
            },
        ];
        assert!(retryable.iter().all(Cause::is_retryable));
        let drift = Cause::VolumeDrift {
            volume_ratio: 1.02,
            limit: 0.01,
        };
        let other = Cause::Other {
            detail: "gmsh".into(),
        };
        assert!(!drift.is_retryable() && !other.is_retryable());
    }

    #[test]
    fn failures_say_what_was_tried() {
        let cause = Cause::LinearSolver {
            detail: "Stokes solve failed".into(),
        };
        let mut failure = StepFailure {
            step: 6,
            strain: 0.1,
            dt: 0.02,
            cause: cause.clone(),
            retries: vec![],
        };
        assert_eq!(
            failure.to_string(),
            "Stokes solve failed (not retried: no retries allowed)"
        );
        failure.retries = vec![(2, cause.clone()), (4, cause)];
        assert_eq!(
            failure.to_string(),
            "Stokes solve failed; retried with a smaller step: 2 steps of dt/2: Stokes solve \
             failed; 4 steps of dt/4: Stokes solve failed; giving up"
        );
        failure.cause = Cause::VolumeDrift {
            volume_ratio: 1.0213,
            limit: 0.01,
        };
        failure.retries.clear();
        assert!(failure
            .to_string()
            .ends_with("(not retried: a smaller step would not help)"));
    }
}
