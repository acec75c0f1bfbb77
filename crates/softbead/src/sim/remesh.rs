//! Remesh orchestration: when to rebuild the mesh (the triggers and their
//! hysteresis), the successive attempts of the mesher, each logged, and the
//! transfer of the fields onto the new mesh.

use super::mesh_data::{flatten, unflatten, MeshData};
use super::simulation::{Simulation, SimulationError};
use super::Parameters;
use crate::ale::remesh::{MeshHealth, RemeshError, Remeshed};
use crate::ale::transfer::{TransferOptions, TransferPlan};
use crate::fem::subdomain::SubdomainSpace;
use crate::mesh::gmsh::{Gmsh, VolumeAlgorithm};
use crate::mesh::mesher::MeshError;
use crate::mesh::periodic::PeriodicMap;
use crate::mesh::{QuadraticMesh, Subdomain};
use crate::tensor::spectral::{sym_exp, sym_log};
use crate::tensor::{Mat3, Sym3};
use rayon::prelude::*;
use std::time::Instant;

/// Fraction of a fresh mesh's smallest radius ratio below which it is rebuilt
/// (when that is below `remesh_quality`).
pub const REMESH_HYSTERESIS: f64 = 0.6;

/// The successive attempts of a remesh: gmsh's volume algorithm, and factors on
/// the particle mesh size and on `min_quality`. HXT comes second: where the
/// Delaunay mesh of a thin rim fails the quality check, HXT's usually passes.
pub const REMESH_ATTEMPTS: [(VolumeAlgorithm, f64, f64); 5] = [
    (VolumeAlgorithm::Delaunay, 1.0, 1.0),
    (VolumeAlgorithm::Hxt, 1.0, 1.0),
    (VolumeAlgorithm::Delaunay, 0.9, 1.0),
    (VolumeAlgorithm::Delaunay, 1.1, 1.0),
    (VolumeAlgorithm::Hxt, 1.0, 0.2),
];

/// The particle size factors of the point-symmetric remesh's attempts.
pub const SYMMETRIC_SIZE_FACTORS: [f64; 3] = [1.0, 0.9, 1.1];

/// The lowest `det J` ratio a fresh point-symmetric mesh is kept at (rather than
/// an unsymmetric one that starts better).
pub const SYMMETRIC_MIN_DET_J: f64 = 0.05;

/// At a remesh, new particle vertices may lie this fraction of the particle mesh
/// size outside the old particle and still take the closest old value (the
/// surface remesh and the fold repair move the surface by much less).
const SURFACE_SLACK: f64 = 0.25;

impl Simulation {
    /// Rebuilds the mesh around the current particle surface when the quality
    /// has dropped below `remesh_quality`, transferring `B` and `G`. For the
    /// straight cells the trigger is the smaller of `remesh_quality` and
    /// [`REMESH_HYSTERESIS`] times the mesh's radius ratio when it was made: a
    /// fresh mesh that starts near the threshold is not rebuilt within a few steps.
    /// The curved cells' `det J / mean det J` has the same hysteresis on its value
    /// at the last remesh (a fresh mesh against a strongly curved surface may start
    /// at 0.05–0.15, the floor of the fold repair; without it such a mesh was
    /// rebuilt at every step). The mesh is also rebuilt when the particle surface has an edge grown too
    /// long or too curved for the target size
    /// ([`crate::ale::surface_remesh::needs_remesh`]).
    ///
    /// `health` is the current mesh's ([`crate::ale::remesh::mesh_health`]), which
    /// the step has already checked to be usable for the next one.
    pub(super) fn remesh_if_needed(
        &mut self,
        health: &MeshHealth,
    ) -> Result<bool, SimulationError> {
        let q = self.params.remesh_quality;
        let ratio_trigger = q.min(REMESH_HYSTERESIS * self.data.fresh_radius_ratio);
        let det_j_trigger = self
            .state
            .fresh_relative_det_j
            .map_or(q, |fresh| q.min(REMESH_HYSTERESIS * fresh));
        let cells = (!health.meets(ratio_trigger, det_j_trigger)).then_some(health);
        let surface = if cells.is_some() {
            None
        } else {
            let h = self.params.mesh.at_particle;
            crate::ale::surface_remesh::needs_remesh(&self.surface_triangles(), h)
        };
        if cells.is_none() && surface.is_none() {
            return Ok(false);
        }
        if crate::ale::trace_remesh() {
            log::info!(
                "remesh trace: step {}: cells {cells:?} (triggers: radius ratio \
                 {ratio_trigger:.4}, det J ratio {det_j_trigger:.4}), surface {surface:?}",
                self.state.step
            );
        }
        match self.remesh() {
            Ok(()) => Ok(true),
            // Every attempt failed, but the moving mesh is still usable (the step
            // checked it): keep it for the next step and try again after it (the
            // surface will have moved a little, and the mesher makes another
            // triangulation).
            Err(SimulationError::Remesh(e)) if e.is_retryable() => {
                log::warn!(
                    "remesh at step {}: every attempt failed ({e}); the current mesh is still \
                     above the quality floor, so the run goes on with it and remeshes after \
                     the next step",
                    self.state.step
                );
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// [`quality_floor`] of this simulation's parameters.
    pub fn quality_floor(&self) -> f64 {
        quality_floor(&self.params)
    }

    /// Rebuilds the mesh around the current particle surface (kept exactly) and
    /// transfers the particle fields by interpolation.
    pub fn remesh(&mut self) -> Result<(), SimulationError> {
        let t = Instant::now();
        let (fresh_det_j, remeshed) = self.fresh_mesh()?;
        let new_mesh = remeshed.mesh;
        let vertex_images = remeshed.vertex_images;
        self.transfer_fields(&new_mesh)?;
        self.state.reference_vertices = new_mesh.linear.vertices.clone();
        self.state.fresh_relative_det_j = Some(fresh_det_j);
        self.state.mesh = new_mesh;
        self.state.num_remeshes += 1;
        self.state.stokes_history = None;
        self.data = MeshData::new(
            &self.params,
            &self.state.mesh,
            &self.state.reference_vertices,
        )?;
        self.fields = None;
        if let Some(image) = vertex_images {
            self.symmetrize_fields(&image);
        }
        self.times.remesh += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Makes the transferred fields exactly symmetric on a point-symmetric
    /// mesh (`image`: each vertex's image): each dof and its image's take their
    /// mean. The inversion's linear part is `−I`, so `B`, `Ψ` and the velocity
    /// gradients are their own images. Interpolation alone leaves them
    /// symmetric only to the accuracy of the point location (a point just outside
    /// the old phase takes the nearest cell's value, and which cell is found
    /// first depends on the numbering), enough to let a mid-plane particle drift
    /// by 1e-7 H a strain unit.
    fn symmetrize_fields(&mut self, image: &[u32]) {
        let pairs = |space: &SubdomainSpace| -> Vec<(usize, usize)> {
            (0..space.num_dofs())
                .filter_map(|d| {
                    let e = space.dof_of_vertex[image[space.vertex[d] as usize] as usize] as usize;
                    (d < e && e != u32::MAX as usize).then_some((d, e))
                })
                .collect()
        };
        let particle = pairs(&self.data.particle);
        if crate::ale::trace_remesh() {
            let b = &self.state.left_cauchy_green;
            let worst = particle
                .iter()
                .map(|&(d, e)| {
                    (0..6)
                        .map(|k| (b[d][k] - b[e][k]).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            log::info!(
                "remesh trace: {} particle dof pairs, largest difference of B {worst:.2e}",
                particle.len()
            );
        }
        mean_over_pairs(&mut self.state.left_cauchy_green, &particle, mean_b);
        mean_over_pairs(&mut self.state.velocity_gradient, &particle, mean_mat);
        if let Some((space, _)) = &self.data.liquid {
            let liquid = pairs(space);
            mean_over_pairs(&mut self.state.matrix_log_conformation, &liquid, mean_sym);
            mean_over_pairs(&mut self.state.matrix_velocity_gradient, &liquid, mean_mat);
        }
    }

    /// A new mesh around the current particle surface, from the attempts of
    /// [`REMESH_ATTEMPTS`], with its smallest curved-cell `det J` ratio.
    ///
    /// A remesh that fails (a sliver, a fold the repair cannot undo) is tried
    /// again with HXT, then with slightly different particle sizes (another
    /// triangulation), and last with a lower quality bar. A mesh that passes
    /// but starts with a curved cell below `remesh_quality` (which the next
    /// steps' motion may fold at once) is kept only if no later attempt does
    /// better.
    fn fresh_mesh(&self) -> Result<(f64, Remeshed), SimulationError> {
        let good_det_j = self.params.remesh_quality;
        let mut best: Option<(f64, Remeshed)> = None;
        if self.params.point_symmetric_mesh {
            if let Some(best_symmetric) = self.point_symmetric_attempts(good_det_j) {
                return Ok(best_symmetric);
            }
        }
        let mut last_error = None;
        for (attempt, &(volume_algorithm, _, quality_factor)) in REMESH_ATTEMPTS.iter().enumerate()
        {
            if quality_factor < 1.0 && best.is_some() {
                break; // the lowered bar is for when nothing else passed
            }
            match self.remesh_attempt(attempt) {
                Ok(r) => {
                    let det_j = crate::ale::remesh::mesh_health(&r.mesh).min_relative_det_j;
                    if crate::ale::trace_remesh() && det_j < good_det_j {
                        log::info!(
                            "remesh trace: attempt {attempt} ({volume_algorithm:?}) starts at det J ratio {det_j:.3}"
                        );
                    }
                    if best.as_ref().is_none_or(|(b, _)| det_j > *b) {
                        best = Some((det_j, r));
                    }
                    if det_j >= good_det_j {
                        break;
                    }
                }
                Err(e) if attempt + 1 < REMESH_ATTEMPTS.len() && e.is_retryable() => {
                    last_error = Some(e);
                }
                Err(e) => {
                    last_error = Some(e);
                    break;
                }
            }
        }
        match (best, last_error) {
            (Some(best), _) => Ok(best),
            (None, Some(e)) => Err(e.into()),
            (None, None) => Err(RemeshError::NoParticleSurface.into()),
        }
    }

    /// A remesh that keeps the point symmetry of a mid-plane particle's mesh
    /// ([`crate::ale::remesh::remesh_point_symmetric`]), if the mesh has it: the
    /// first of [`SYMMETRIC_SIZE_FACTORS`] whose curved cells start at a `det J`
    /// ratio of `good_det_j`, else the best of them if it starts at
    /// [`SYMMETRIC_MIN_DET_J`] (kept rather than an unsymmetric mesh that starts
    /// better). With its `det J` ratio; `None`, logged, if none does.
    fn point_symmetric_attempts(&self, good_det_j: f64) -> Option<(f64, Remeshed)> {
        let mut best: Option<(f64, Remeshed)> = None;
        let mut last_error = None;
        for size_factor in SYMMETRIC_SIZE_FACTORS {
            let mut sizes = self.params.mesh;
            sizes.at_particle *= size_factor;
            match crate::ale::remesh::remesh_point_symmetric(
                &self.state.mesh,
                &self.params.mesher(),
                &sizes,
                self.params.min_quality,
            ) {
                Ok(None) => return None,
                Ok(Some(r)) => {
                    let det_j = crate::ale::remesh::mesh_health(&r.mesh).min_relative_det_j;
                    if det_j >= good_det_j {
                        return Some((det_j, r));
                    }
                    if best.as_ref().is_none_or(|(b, _)| det_j > *b) {
                        best = Some((det_j, r));
                    }
                }
                Err(e) => last_error = Some(e.to_string()),
            }
        }
        match best {
            Some((det_j, r)) if det_j >= SYMMETRIC_MIN_DET_J => return Some((det_j, r)),
            Some((det_j, _)) => {
                last_error = Some(format!("its curved cells start at det J ratio {det_j:.3}"))
            }
            None => {}
        }
        log::warn!(
            "remesh at step {}: the point-symmetric mesh failed ({}); the new mesh is not \
             point-symmetric, so a mid-plane particle is no longer held there by the symmetry",
            self.state.step,
            last_error.unwrap_or_default()
        );
        None
    }

    /// Attempt `attempt` of [`REMESH_ATTEMPTS`] (0-based), logged if it fails
    /// or if it passes after others failed.
    fn remesh_attempt(&self, attempt: usize) -> Result<Remeshed, RemeshError> {
        let (volume_algorithm, size_factor, quality_factor) = REMESH_ATTEMPTS[attempt];
        let mut sizes = self.params.mesh;
        sizes.at_particle *= size_factor;
        let mesher = Gmsh {
            volume_algorithm,
            ..self.params.mesher()
        };
        let outcome = if super::faults::fires(super::faults::FaultKind::MesherFailure) {
            Err(injected_mesher_failure(&mesher))
        } else {
            crate::ale::remesh::remesh(
                &self.state.mesh,
                &mesher,
                &sizes,
                quality_factor * self.params.min_quality,
            )
        };
        let what = format!(
            "remesh at step {}: attempt {} of {} ({volume_algorithm:?}, particle size \
             x{size_factor}, quality floor x{quality_factor})",
            self.state.step,
            attempt + 1,
            REMESH_ATTEMPTS.len()
        );
        if let Err(e) = &outcome {
            log::warn!("{what} failed: {e}");
        } else if attempt > 0 {
            log::info!("{what} succeeded");
        }
        outcome
    }

    /// The particle's `B` and `G` and a viscoelastic liquid's `Ψ` and `G`
    /// interpolated onto `new_mesh` (into the state; the mesh is not changed).
    fn transfer_fields(&mut self, new_mesh: &QuadraticMesh) -> Result<(), SimulationError> {
        // A remeshed (or repaired) surface is the old one to within a small
        // fraction of the mesh size: new particle vertices just outside the old
        // particle take the closest old value.
        let domain = &self.state.mesh.linear.domain;
        let longest = domain.length_x.max(domain.height).max(domain.length_z);
        let options = TransferOptions {
            relative_tolerance: TransferOptions::default().relative_tolerance
                + SURFACE_SLACK * self.params.mesh.at_particle / longest,
            ..TransferOptions::default()
        };
        let new_periodic = PeriodicMap::new(&new_mesh.linear)?;
        let new_particle = SubdomainSpace::new(new_mesh, &new_periodic, Subdomain::Particle);
        let plan = TransferPlan::p1(
            &self.state.mesh,
            &self.data.particle,
            new_mesh,
            &new_particle,
            &options,
        )?;
        let b = transfer_left_cauchy_green(&plan, &self.state.left_cauchy_green)?;
        let g_flat: Vec<[f64; 9]> = self.state.velocity_gradient.iter().map(flatten).collect();
        let g = plan.apply(&g_flat)?;
        self.state.velocity_gradient = g.iter().map(unflatten).collect();
        self.state.left_cauchy_green = b;
        if let Some((old_space, _)) = &self.data.liquid {
            // The liquid's log-conformation and gradient, by the same
            // interpolation on the matrix subdomain (interpolating Ψ keeps
            // C = e^Ψ positive definite).
            let new_space = SubdomainSpace::new(new_mesh, &new_periodic, Subdomain::Matrix);
            let plan =
                TransferPlan::p1(&self.state.mesh, old_space, new_mesh, &new_space, &options)?;
            self.state.matrix_log_conformation = plan.apply(&self.state.matrix_log_conformation)?;
            let g_flat: Vec<[f64; 9]> = self
                .state
                .matrix_velocity_gradient
                .iter()
                .map(flatten)
                .collect();
            self.state.matrix_velocity_gradient =
                plan.apply(&g_flat)?.iter().map(unflatten).collect();
        }
        Ok(())
    }
}

/// Each pair `(d, e)` of `values` takes `mean` of the two.
fn mean_over_pairs<T: Copy>(values: &mut [T], pairs: &[(usize, usize)], mean: fn(T, T) -> T) {
    for &(d, e) in pairs {
        let m = mean(values[d], values[e]);
        values[d] = m;
        values[e] = m;
    }
}

fn mean_sym(a: Sym3, b: Sym3) -> Sym3 {
    std::array::from_fn(|k| 0.5 * (a[k] + b[k]))
}

fn mean_mat(a: Mat3, b: Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (a[i][j] + b[i][j])))
}

/// The mean of two `B` of determinant 1, in the logarithm: `exp(½(ln a + ln b))`, of
/// determinant 1 too.
fn mean_b(a: Sym3, b: Sym3) -> Sym3 {
    let (la, lb) = (sym_log(&a), sym_log(&b));
    sym_exp(&std::array::from_fn(|k| 0.5 * (la[k] + lb[k])))
}

/// The particle's `B` at the new dofs of `plan`: `ln B` interpolated, its trace
/// removed, and exponentiated (THEORY.md §6.6). The particle is incompressible,
/// `det B = e^{tr ln B} = 1`; interpolating `B` itself would give `det B > 1`
/// between old nodes whose `B` differ (the determinant is log-concave on the
/// positive definite tensors), a drift of the elastic law with every remesh.
/// Interpolating `ln B` keeps `B` positive definite as interpolating `B` did, and
/// the trace projection sets `det B = 1` to round-off.
pub(crate) fn transfer_left_cauchy_green(
    plan: &TransferPlan,
    b: &[Sym3],
) -> Result<Vec<Sym3>, crate::ale::transfer::TransferError> {
    let log_b: Vec<Sym3> = b.par_iter().map(sym_log).collect();
    let moved = plan.apply(&log_b)?;
    Ok(moved
        .par_iter()
        .map(|x| {
            let third = (x[0] + x[1] + x[2]) / 3.0;
            sym_exp(&[x[0] - third, x[1] - third, x[2] - third, x[3], x[4], x[5]])
        })
        .collect())
}

/// The error of a remesh attempt that the `mesher-failure` fault makes fail.
fn injected_mesher_failure(mesher: &Gmsh) -> RemeshError {
    RemeshError::Mesher(MeshError::MesherFailed {
        program: mesher.program.clone(),
        status: "injected fault (mesher-failure)".to_string(),
        output_tail: String::new(),
    })
}

/// The lowest radius ratio ever accepted: that of a fresh mesh on the last remesh
/// attempt, [`REMESH_ATTEMPTS`]' last quality factor times `min_quality`.
pub fn quality_floor(params: &Parameters) -> f64 {
    REMESH_ATTEMPTS[REMESH_ATTEMPTS.len() - 1].2 * params.min_quality
}
