//! Fault injection: a testing hook that makes a chosen step fail in a chosen
//! way, so that the recovery and the diagnostics of [`super::safety`] can be
//! tested on demand (real breakdowns are rare and hard to provoke on a tiny
//! mesh).
//!
//! A plan is a list of `KIND@step=N` items separated by `;`, each optionally
//! followed by `,times=K` (fire at the first `K` attempts of step `N`; default
//! 1) or `,always` (every attempt, including the retries with a smaller Δt):
//!
//! ```text
//! nan-velocity@step=3            the Stokes solution of step 3 gets a NaN
//! solver-failure@step=3,always   every Stokes solve of step 3 reports failure
//! nan-b@step=2;invert-cell@step=5
//! ```
//!
//! | kind | what happens at step N | what it tests |
//! | --- | --- | --- |
//! | `nan-velocity` | one unknown of the Stokes solution becomes NaN (inside the step) | the step's non-finite check, retry |
//! | `solver-failure` | the step fails as if the Stokes solver had not converged | linear-solver failure, retry |
//! | `nan-b` | after the step, one value of B becomes NaN | non-finite state check, retry |
//! | `indefinite-b` | after the step, one B becomes diag(−0.5, 1, 1) | positive-definiteness check, retry |
//! | `invert-cell` | after the step, one interior vertex of the liquid is reflected through a face, inverting its cells | inverted-element check, remesh |
//! | `volume-drift` | after the step, the particle surface is scaled by 1.02 about its centroid (+6 % volume) | volume-drift check, stop |
//! | `nan-c` | after the step, one value of the viscoelastic liquid's ln C becomes NaN (no effect for a Newtonian liquid) | non-finite state check, retry |
//! | `mesher-failure` | an attempt of a remesh during the step fails as if gmsh had failed (`times=K`: the first `K` attempts) | the remesh's further attempts, their log |
//!
//! The library never reads the environment: the program installs a plan with
//! [`install`] (the `softbead` binary reads `SOFTBEAD_INJECT_FAULT`). The plan
//! is process-wide, so tests that install one run in their own process.
//! Steps are numbered from 1, as in `series.csv`; the step being attempted is
//! set by [`super::safety`] with [`set_current_step`] (substeps of a retried
//! step count as that step).
//!
//! The faults that corrupt a finished step (`nan-b`, `indefinite-b`, `nan-c`,
//! `invert-cell`, `volume-drift`) are applied here, by
//! `Simulation::inject_after_step`; the others fire at their hooks in the
//! step (`nan-velocity`, `solver-failure`: `sim/step.rs` and
//! [`super::safety`]; `mesher-failure`: `sim/remesh.rs`).

use super::{Simulation, State};
use crate::mesh::{signed_volume, Subdomain, TET_FACES};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A way to make a step fail (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// A NaN in the Stokes solution.
    NanVelocity,
    /// The Stokes solve reports failure.
    SolverFailure,
    /// A NaN in B after the step.
    NanB,
    /// An indefinite B after the step.
    IndefiniteB,
    /// An inverted liquid cell after the step.
    InvertCell,
    /// The particle volume changed by 6 % after the step.
    VolumeDrift,
    /// A NaN in the liquid's log-conformation after the step.
    NanC,
    /// A remesh attempt fails as the mesher would.
    MesherFailure,
}

/// Every kind, with its name in a plan.
pub const FAULT_KINDS: [(FaultKind, &str); 8] = [
    (FaultKind::NanVelocity, "nan-velocity"),
    (FaultKind::SolverFailure, "solver-failure"),
    (FaultKind::NanB, "nan-b"),
    (FaultKind::IndefiniteB, "indefinite-b"),
    (FaultKind::InvertCell, "invert-cell"),
    (FaultKind::VolumeDrift, "volume-drift"),
    (FaultKind::NanC, "nan-c"),
    (FaultKind::MesherFailure, "mesher-failure"),
];

impl FaultKind {
    /// The name used in plans.
    pub fn name(self) -> &'static str {
        FAULT_KINDS
            .iter()
            .find(|(k, _)| *k == self)
            .map_or("?", |(_, n)| n)
    }
}

/// One planned fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// The step (1-based) at which it goes wrong.
    pub step: u64,
    /// How many attempts of that step it hits (`u32::MAX`: all).
    pub times: u32,
}

/// A plan that could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("fault plan {item:?}: {reason}; expected KIND@step=N[,times=K|,always] with KIND one of {kinds}")]
pub struct FaultPlanError {
    /// The offending item.
    pub item: String,
    /// What is wrong with it.
    pub reason: String,
    /// The known kinds, for the message.
    pub kinds: String,
}

/// Reads a plan (module docs). An empty text is an empty plan.
pub fn parse_plan(text: &str) -> Result<Vec<Fault>, FaultPlanError> {
    let kinds = FAULT_KINDS
        .iter()
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(", ");
    let fail = |item: &str, reason: &str| FaultPlanError {
        item: item.to_string(),
        reason: reason.to_string(),
        kinds: kinds.clone(),
    };
    let mut plan = Vec::new();
    for item in text.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        let (kind_name, rest) = item.split_once('@').ok_or_else(|| fail(item, "no `@`"))?;
        let kind = FAULT_KINDS
            .iter()
            .find(|(_, n)| *n == kind_name.trim())
            .map(|(k, _)| *k)
            .ok_or_else(|| fail(item, "unknown kind"))?;
        let mut parts = rest.split(',').map(str::trim);
        let step = parts
            .next()
            .and_then(|s| s.strip_prefix("step="))
            .and_then(|n| n.parse::<u64>().ok())
            .filter(|&n| n >= 1)
            .ok_or_else(|| fail(item, "no `step=N` with N >= 1"))?;
        let mut times = 1;
        for part in parts {
            times = match part {
                "always" => u32::MAX,
                p => p
                    .strip_prefix("times=")
                    .and_then(|n| n.parse::<u32>().ok())
                    .filter(|&n| n >= 1)
                    .ok_or_else(|| fail(item, "expected `times=K` (K >= 1) or `always`"))?,
            };
        }
        plan.push(Fault { kind, step, times });
    }
    Ok(plan)
}

/// The installed plan: each fault with the firings it has left.
static PLAN: Mutex<Vec<(Fault, u32)>> = Mutex::new(Vec::new());
/// The step being attempted (1-based; 0 = none).
static CURRENT_STEP: AtomicU64 = AtomicU64::new(0);

/// Installs `plan` for this process (replacing any earlier one).
pub fn install(plan: &[Fault]) {
    let mut armed = PLAN.lock().unwrap_or_else(|e| e.into_inner());
    *armed = plan.iter().map(|f| (*f, f.times)).collect();
}

/// Sets the step being attempted (1-based).
pub fn set_current_step(step: u64) {
    CURRENT_STEP.store(step, Ordering::SeqCst);
}

/// Whether a fault of `kind` is planned for the current step and has firings
/// left; if so, uses one.
pub fn fires(kind: FaultKind) -> bool {
    let step = CURRENT_STEP.load(Ordering::SeqCst);
    let mut armed = PLAN.lock().unwrap_or_else(|e| e.into_inner());
    for (fault, left) in armed.iter_mut() {
        if fault.kind == kind && fault.step == step && *left > 0 {
            if *left != u32::MAX {
                *left -= 1;
            }
            return true;
        }
    }
    false
}

/// The hook inside the time step: a NaN in the Stokes solution `x` when a
/// `nan-velocity` fault fires.
pub fn corrupt_stokes_solution(x: &mut [f64]) {
    if !x.is_empty() && fires(FaultKind::NanVelocity) {
        x[x.len() / 2] = f64::NAN;
    }
}

impl Simulation {
    /// Applies the faults planned after the current step; whether the
    /// particle surface moved (the shape must be measured again).
    pub(super) fn inject_after_step(&mut self) -> bool {
        let b = &mut self.state.left_cauchy_green;
        if !b.is_empty() && fires(FaultKind::NanB) {
            b[0][0] = f64::NAN;
        }
        if !b.is_empty() && fires(FaultKind::IndefiniteB) {
            b[0] = [-0.5, 1.0, 1.0, 0.0, 0.0, 0.0];
        }
        let psi = &mut self.state.matrix_log_conformation;
        if !psi.is_empty() && fires(FaultKind::NanC) {
            psi[0][3] = f64::NAN;
        }
        if fires(FaultKind::InvertCell) {
            invert_an_interior_cell(&mut self.state);
        }
        if fires(FaultKind::VolumeDrift) {
            self.scale_particle_surface(1.02);
            return true;
        }
        false
    }

    /// Moves the particle surface nodes away from the centroid by `factor`.
    fn scale_particle_surface(&mut self, factor: f64) {
        let centre = self.shape().centroid;
        let mesh = &mut self.state.mesh;
        let mut nodes: Vec<u32> = mesh
            .interface_faces()
            .iter()
            .flat_map(|f| mesh.face_nodes(f))
            .collect();
        nodes.sort_unstable();
        nodes.dedup();
        for n in nodes {
            let p = mesh.node_mut(n);
            for a in 0..3 {
                p[a] = centre[a] + factor * (p[a] - centre[a]);
            }
        }
    }
}

/// Reflects the first interior vertex of the liquid (away from the box faces
/// and the particle) through the opposite face of one of its cells, which
/// inverts that cell. For fault injection only.
fn invert_an_interior_cell(state: &mut State) {
    let lin = &state.mesh.linear;
    let (lo, hi, tol) = (lin.domain.min(), lin.domain.max(), 1e-6);
    let mut touches_particle = vec![false; lin.num_vertices()];
    for (cell, s) in lin.cells.iter().zip(&lin.cell_subdomain) {
        if *s == Subdomain::Particle {
            for &v in cell {
                touches_particle[v as usize] = true;
            }
        }
    }
    let interior = |v: usize| {
        let p = lin.vertices[v];
        !touches_particle[v] && (0..3).all(|a| p[a] > lo[a] + tol && p[a] < hi[a] - tol)
    };
    let Some((cell, k)) = lin.cells.iter().enumerate().find_map(|(c, cell)| {
        cell.iter()
            .position(|&v| interior(v as usize))
            .map(|k| (c, k))
    }) else {
        return;
    };
    let v = lin.cells[cell][k];
    let p = lin.cell_points(cell);
    let [i, j, l] = TET_FACES[k];
    let (a, b, c) = (p[i], p[j], p[l]);
    let n = crate::mesh::cross(crate::mesh::sub(b, a), crate::mesh::sub(c, a));
    let nn = crate::mesh::dot(n, n);
    let d = crate::mesh::dot(crate::mesh::sub(p[k], a), n) / nn;
    let reflected: [f64; 3] = std::array::from_fn(|m| p[k][m] - 2.0 * d * n[m]);
    debug_assert!(signed_volume(p[0], p[1], p[2], p[3]) != 0.0);
    *state.mesh.node_mut(v) = reflected;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_parse_and_bad_ones_are_named() {
        let plan =
            parse_plan("nan-velocity@step=3; volume-drift@step=7,times=2;nan-b@step=1,always")
                .unwrap();
        assert_eq!(
            plan,
            vec![
                Fault {
                    kind: FaultKind::NanVelocity,
                    step: 3,
                    times: 1
                },
                Fault {
                    kind: FaultKind::VolumeDrift,
                    step: 7,
                    times: 2
                },
                Fault {
                    kind: FaultKind::NanB,
                    step: 1,
                    times: u32::MAX
                },
            ]
        );
        assert_eq!(parse_plan("  ").unwrap(), vec![]);
        for bad in [
            "nan-velocity",
            "nan@step=3",
            "nan-b@step=0",
            "nan-b@step=x",
            "nan-b@steps=3",
            "nan-b@step=3,times=0",
            "nan-b@step=3,sometimes",
        ] {
            let e = parse_plan(bad).unwrap_err();
            assert_eq!(e.item, bad);
            assert!(
                e.to_string().contains("nan-velocity, solver-failure"),
                "{e}"
            );
        }
        for (kind, name) in FAULT_KINDS {
            assert_eq!(kind.name(), name);
        }
    }
}
