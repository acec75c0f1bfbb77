//! Remeshing the box around the current particle surface.
//!
//! The ALE motion distorts the cells; when their quality falls below a threshold
//! ([`needs_remesh`]), or the particle surface has an edge grown too long or too
//! curved ([`super::surface_remesh::needs_remesh`]), the box is meshed again around the particle
//! surface as it is now:
//!
//! 1. the curved (P2) surface triangulation is improved on the surface itself
//!    ([`super::surface_remesh`]: exact splits, guarded collapses, Delaunay flips,
//!    smoothing by closest-point projection, enclosed volume restored); a surface
//!    that needs none of this is kept bit for bit;
//! 2. its flat triangles are handed to the [`Mesher`], whose contract puts their
//!    points first among the new vertices, bit for bit;
//! 3. chords of the particle joining surface vertices that are not surface edges
//!    (the fourth edge of a cell over two neighbouring surface triangles) are
//!    removed where that raises the cells' smallest radius ratio
//!    ([`crate::mesh::edge_removal`]; no vertex moves or is added);
//! 4. the P2 geometry is rebuilt with straight interior edges (nodes at the
//!    midpoints) and every particle-surface edge node from step 1, so the curved
//!    surface is exactly the improved one;
//! 5. where a fresh cell folds against the curved surface, its interior vertices are
//!    moved away first ([`super::untangle`]); only if that fails are the surface
//!    edges there straightened, within a volume budget, and the volume restored by
//!    a normal shift of the surface;
//! 6. a mesh with bad particle cells spanning four surface vertices (flat slivers
//!    under two nearly cocircular surface triangles, which a Delaunay mesher makes
//!    under a convex surface where no interior vertex is near, or cells filling a
//!    thin tip) is made once more with a vertex embedded below each such cell's
//!    surface faces; the second mesh is kept if the first failed or if it is
//!    better (larger smallest radius ratio or `det J` ratio).
//!
//! The fields follow by [`super::transfer`].
//!
//! Quality is measured on both levels of the geometry:
//! - the straight cells' normalised radius ratio `ρ = 3 r_in / r_circ`
//!   ([`crate::mesh::quality`]; 1 regular, 0 degenerate, < 0 inverted);
//! - on curved cells, `det J(ξ) / mean_K det J` at the sample points: the points of
//!   the degree-5 rule the curved cells are assembled with, and the ten nodes. `det J`
//!   is a cubic in `ξ`, so the rule gives its mean exactly; the ratio is 1 for an
//!   affine cell and reaches 0 where the curved map folds over.

use super::jacobian::JacobianSamples;
use super::surface_remesh::{CurvedSurface, SurfaceRemeshReport};
use super::symmetric_surface::remesh_symmetric;
use crate::mesh::gmsh::Gmsh;
use crate::mesh::inversion::Inversion;
use crate::mesh::mesher::{MeshError, MeshSizes, Mesher};
use crate::mesh::quality::cell_quality;
use crate::mesh::surface::SurfaceMesh;
use crate::mesh::symmetric_remesh::PointSymmetric;
use crate::mesh::{Point, QuadraticMesh, Subdomain, TetMesh, TET_EDGES, TET_FACES};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// Why a remesh failed.
#[derive(Debug, thiserror::Error)]
pub enum RemeshError {
    /// No face of the old mesh separates a particle cell from a matrix cell.
    #[error("the old mesh has no particle surface (no face between a particle and a matrix cell)")]
    NoParticleSurface,
    /// A remesh that was to keep the point symmetry could not.
    #[error("the remesh could not keep the point symmetry: {reason}")]
    Asymmetric {
        /// Why.
        reason: String,
    },
    /// The mesher failed (e.g. the deformed surface came too close to a wall, or
    /// intersects itself).
    #[error("meshing around the current particle surface failed: {0}")]
    Mesher(#[from] MeshError),
    /// The mesher did not keep the particle surface as given (a broken contract).
    #[error("the new mesh does not keep the particle surface: {reason}")]
    SurfaceChanged {
        /// What differs.
        reason: String,
    },
    /// Some straight cell's radius ratio is below the threshold.
    #[error("new mesh quality too low: cell {cell} at {centroid:?} has radius ratio {radius_ratio:.4} < {threshold}")]
    LowQuality {
        /// The worst radius ratio.
        radius_ratio: f64,
        /// The required minimum.
        threshold: f64,
        /// The worst cell.
        cell: usize,
        /// Its centroid.
        centroid: Point,
    },
    /// A curved cell's Jacobian determinant is not positive at some sample point.
    #[error("curved cell {cell} at {centroid:?} folds over: min det J / mean det J = {relative_det_j:.4}")]
    InvertedCurvedCell {
        /// The cell.
        cell: usize,
        /// Its smallest `det J / mean det J`.
        relative_det_j: f64,
        /// Its centroid (of the vertices).
        centroid: Point,
    },
    /// Unfolding the cells that the kept curved surface folds would change the
    /// particle volume by more than allowed: the surface is too distorted to keep.
    #[error("the new mesh folds against the particle surface, and straightening the folded edges would change the particle volume by {relative_change:.2e} (allowed {allowed:.0e})")]
    RepairChangesVolume {
        /// Relative volume change the repair would cause.
        relative_change: f64,
        /// The allowed change.
        allowed: f64,
    },
}

impl RemeshError {
    /// Whether another triangulation (other mesh sizes) may succeed: quality and
    /// fold failures, and the mesher's; not a missing particle surface, a
    /// broken mesher contract, or a mesher missing or too old.
    pub fn is_retryable(&self) -> bool {
        match self {
            RemeshError::Mesher(e) => !matches!(
                e,
                MeshError::ProgramNotFound { .. } | MeshError::ProgramTooOld { .. }
            ),
            RemeshError::LowQuality { .. }
            | RemeshError::InvertedCurvedCell { .. }
            | RemeshError::RepairChangesVolume { .. } => true,
            _ => false,
        }
    }
}

/// The faces between a particle and a matrix cell, as (particle cell, local face);
/// their vertex order `TET_FACES[local]` makes the normal point out of the particle
/// ([`TetMesh::interface_faces`]).
fn interface_faces(mesh: &TetMesh) -> Vec<(u32, u8)> {
    mesh.interface_faces()
        .iter()
        .map(|f| (f.cell, f.local))
        .collect()
}

/// Global vertices of a face, outward from the particle.
fn face_vertices(mesh: &TetMesh, (c, l): (u32, u8)) -> [u32; 3] {
    let cell = mesh.cells[c as usize];
    TET_FACES[l as usize].map(|i| cell[i])
}

/// Local edge index (into [`TET_EDGES`]) of the local vertex pair `(i, j)`.
fn local_edge(i: usize, j: usize) -> usize {
    TET_EDGES
        .iter()
        .position(|e| (e[0] == i && e[1] == j) || (e[0] == j && e[1] == i))
        .unwrap_or(0)
}

/// The three (global vertex pair, geometry node) of a face's edges.
fn face_edge_nodes(mesh: &QuadraticMesh, (c, l): (u32, u8)) -> [([u32; 2], u32); 3] {
    let cell = mesh.linear.cells[c as usize];
    let nodes = &mesh.cell_nodes[c as usize];
    let f = TET_FACES[l as usize];
    [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]
        .map(|(i, j)| ([cell[i], cell[j]], nodes[4 + local_edge(i, j)]))
}

/// The current particle surface as flat triangles over the surface vertices,
/// outward oriented, and the old vertex index of each surface point (increasing,
/// so a mesh whose surface vertices come first, as the mesher makes them, maps
/// point `i` to vertex `i`). Empty if the mesh has no particle.
pub fn particle_surface_mesh(mesh: &QuadraticMesh) -> (SurfaceMesh, Vec<u32>) {
    let faces = interface_faces(&mesh.linear);
    surface_from_faces(&mesh.linear, &faces)
}

fn surface_from_faces(mesh: &TetMesh, faces: &[(u32, u8)]) -> (SurfaceMesh, Vec<u32>) {
    let mut old_vertex: Vec<u32> = faces.iter().flat_map(|&f| face_vertices(mesh, f)).collect();
    old_vertex.sort_unstable();
    old_vertex.dedup();
    let mut point_of = HashMap::with_capacity(old_vertex.len());
    for (i, &v) in old_vertex.iter().enumerate() {
        point_of.insert(v, i as u32);
    }
    let triangles = faces
        .iter()
        .map(|&f| face_vertices(mesh, f).map(|v| point_of[&v]))
        .collect();
    let points = old_vertex
        .iter()
        .map(|&v| mesh.vertices[v as usize])
        .collect();
    (SurfaceMesh { points, triangles }, old_vertex)
}

/// Meshes `old.linear.domain` (the box where it is now) again around the
/// unchanged particle surface of `old`, with sizes `sizes`, and rebuilds the P2
/// geometry: particle-surface edge nodes copied bit for bit from `old`, all other
/// edge nodes at their midpoints. New vertex `i < n` (`n` surface points) is old
/// vertex `particle_surface_mesh(old).1[i]`, at the same position.
///
/// Fails if the mesher fails, if some straight cell has radius ratio below
/// `min_quality`, or if some curved cell's `det J` is not positive at a sample
/// point (module docs).
pub fn remesh(
    old: &QuadraticMesh,
    mesher: &dyn Mesher,
    sizes: &MeshSizes,
    min_quality: f64,
) -> Result<Remeshed, RemeshError> {
    let old_faces = interface_faces(&old.linear);
    if old_faces.is_empty() {
        return Err(RemeshError::NoParticleSurface);
    }
    let mut curved = curved_surface(old, &old_faces);
    let surface_report = curved.remesh(sizes.at_particle);
    mesh_around(old, &curved, surface_report, mesher, sizes, min_quality)
}

/// [`remesh`] keeping the point symmetry of a mid-plane particle: the surface is
/// improved symmetrically ([`super::symmetric_surface`]), gmsh meshes half the
/// box around it ([`PointSymmetric`]), and the repaired mesh is checked to be
/// mapped onto itself by the inversion and made so exactly
/// ([`Inversion::symmetrize`]). `Ok(None)` if the old particle surface is not
/// point-symmetric about the box centre (a particle off the mid-plane, a mesh
/// made without the symmetry); [`RemeshError::Asymmetric`] if the symmetry could
/// not be kept.
pub fn remesh_point_symmetric(
    old: &QuadraticMesh,
    gmsh: &Gmsh,
    sizes: &MeshSizes,
    min_quality: f64,
) -> Result<Option<Remeshed>, RemeshError> {
    let old_faces = interface_faces(&old.linear);
    if old_faces.is_empty() {
        return Err(RemeshError::NoParticleSurface);
    }
    let curved = curved_surface(old, &old_faces);
    let inversion = Inversion::of_box(&old.linear.domain);
    let h = sizes.at_particle;
    if inversion
        .images(&curved.points, SYMMETRY_TOLERANCE * h)
        .is_err()
    {
        // Nearly symmetric: a mid-plane particle whose symmetry has been lost.
        if let Ok(image) = inversion.images(&curved.points, 1e-2 * h) {
            let worst = image
                .iter()
                .enumerate()
                .map(|(v, &w)| {
                    let q = inversion.apply(curved.points[w as usize]);
                    crate::mesh::norm(crate::mesh::sub(q, curved.points[v]))
                })
                .fold(0.0, f64::max);
            log::warn!(
                "the particle surface is point-symmetric only to {worst:.2e} (pairing \
                 tolerance {:.1e}): remeshing without the symmetry",
                SYMMETRY_TOLERANCE * h
            );
        }
        return Ok(None);
    }
    let asymmetric = |reason: String| RemeshError::Asymmetric { reason };
    let (curved, surface_report) =
        remesh_symmetric(&curved, &inversion, h).map_err(|e| asymmetric(e.to_string()))?;
    let mut remeshed = mesh_around(
        old,
        &curved,
        surface_report,
        &PointSymmetric(gmsh),
        sizes,
        min_quality,
    )?;
    let image = inversion
        .vertex_images(&remeshed.mesh, SYMMETRY_TOLERANCE * h)
        .map_err(|e| asymmetric(format!("the repaired mesh: {e}")))?;
    let moved = inversion.symmetrize(&mut remeshed.mesh, &image);
    let health = mesh_health(&remeshed.mesh);
    if !(health.min_radius_ratio >= min_quality && health.min_relative_det_j > 0.0) {
        return Err(asymmetric(format!(
            "made symmetric (nodes moved by up to {moved:.2e}), the mesh falls to radius \
             ratio {:.4}, det J ratio {:.4}",
            health.min_radius_ratio, health.min_relative_det_j
        )));
    }
    remeshed.vertex_images = Some(image);
    Ok(Some(remeshed))
}

/// Tolerance of the vertex pairing of a point-symmetric remesh, relative to the
/// particle mesh size.
const SYMMETRY_TOLERANCE: f64 = 1e-4;

/// The volume mesh around the improved surface `curved` (module docs, steps 2–6).
fn mesh_around(
    old: &QuadraticMesh,
    curved: &CurvedSurface,
    surface_report: SurfaceRemeshReport,
    mesher: &dyn Mesher,
    sizes: &MeshSizes,
    min_quality: f64,
) -> Result<Remeshed, RemeshError> {
    let surface = curved.flat();
    // A first mesh with bad cells spanning four surface vertices (flat slivers
    // under a convex surface, the thin tips of a strongly deformed particle) is
    // made again with a vertex embedded below each; the second is kept if it
    // fails less or is better.
    let worst = |m: &QuadraticMesh| {
        let h = mesh_health(m);
        h.min_radius_ratio.min(h.min_relative_det_j)
    };
    let build =
        |inside: &[Point]| volume_mesh(old, curved, &surface, mesher, sizes, min_quality, inside);
    let (mesh, repair_volume_change) = match build(&[]) {
        Ok((mesh, change, inside)) if inside.is_empty() => (mesh, change),
        Ok((mesh, change, inside)) => match build(&inside) {
            Ok((better, better_change, _)) if worst(&better) > worst(&mesh) => {
                (better, better_change)
            }
            _ => (mesh, change),
        },
        Err((e, inside)) if !inside.is_empty() => match build(&inside) {
            Ok((mesh, change, _)) => (mesh, change),
            // The first error tells more than a mesher's refusal of the points.
            Err((RemeshError::Mesher(_), _)) => return Err(e),
            Err((e2, _)) => return Err(e2),
        },
        Err((e, _)) => return Err(e),
    };
    Ok(Remeshed {
        mesh,
        surface: surface_report,
        repair_volume_change,
        vertex_images: None,
    })
}

/// Cells spanning four surface vertices whose straight radius ratio is below
/// this, or whose curved `det J` ratio is below [`UNTANGLE_TARGET`], get a vertex
/// at their centroid on a second try.
const SPANNING_CELL_QUALITY: f64 = 0.2;

/// Meshes the box around `surface` (the flat triangulation of `curved`), with
/// `inside` embedded in the particle, and builds the P2 geometry with `curved`'s
/// edge nodes on the surface; untangles and repairs it (module docs). With the
/// mesh or the error, returns the [`embedded_points`] for its bad cells that span
/// four surface vertices (the points to embed on a second try; empty if none).
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn volume_mesh(
    old: &QuadraticMesh,
    curved: &CurvedSurface,
    surface: &SurfaceMesh,
    mesher: &dyn Mesher,
    sizes: &MeshSizes,
    min_quality: f64,
    inside: &[Point],
) -> Result<(QuadraticMesh, f64, Vec<Point>), (RemeshError, Vec<Point>)> {
    let no_hint = |e: RemeshError| (e, Vec::new());
    let mut lin = mesher
        .mesh_with_points(&old.linear.domain, surface, sizes, inside)
        .map_err(|e| no_hint(e.into()))?;
    // Chords between surface vertices that are not surface edges are removed
    // where that improves the cells (module docs of `edge_removal`).
    let surface_edges: HashSet<[u32; 2]> = surface.edges().into_iter().collect();
    let report = crate::mesh::edge_removal::remove_spanning_edges(
        &mut lin,
        surface.num_points(),
        &surface_edges,
    );
    if super::trace_remesh() {
        log::info!("remesh trace: edge removal {report:?}");
    }
    let changed = |reason: String| no_hint(RemeshError::SurfaceChanged { reason });
    let np = surface.num_points();
    if lin.num_vertices() < np {
        return Err(changed(format!(
            "{} vertices, fewer than the {np} surface points",
            lin.num_vertices()
        )));
    }
    if let Some(i) = (0..np).find(|&i| lin.vertices[i] != surface.points[i]) {
        return Err(changed(format!(
            "vertex {i} at {:?} is not surface point {i} at {:?}",
            lin.vertices[i], surface.points[i]
        )));
    }
    let mut mesh = QuadraticMesh::straight(lin);
    let new_faces = interface_faces(&mesh.linear);
    if new_faces.len() != surface.num_triangles() {
        return Err(changed(format!(
            "{} interface faces, the surface has {} triangles",
            new_faces.len(),
            surface.num_triangles()
        )));
    }
    for &f in &new_faces {
        for ([a, b], node) in face_edge_nodes(&mesh, f) {
            if a as usize >= np || b as usize >= np {
                return Err(changed(format!(
                    "interface edge ({a}, {b}) has a vertex that is not a surface point"
                )));
            }
            let Some(position) = curved.edge_node(a, b) else {
                return Err(changed(format!(
                    "interface edge ({a}, {b}) is no edge of the surface"
                )));
            };
            *mesh.node_mut(node) = position;
        }
    }
    let volume = |m: &QuadraticMesh| {
        crate::analysis::shape::shape_metrics(&crate::analysis::shape::particle_surface(m)).volume
    };
    let kept_volume = volume(&mesh);
    // First move interior vertices away from folding curved faces (no change of
    // the particle); straighten surface edges only where that is not enough.
    super::untangle::relocate_interior_vertices(&mut mesh, np, UNTANGLE_TARGET, min_quality);
    straighten_folded_cells(&mut mesh);
    let health = mesh_health(&mesh);
    let repaired_volume = volume(&mesh);
    let relative_change = (repaired_volume / kept_volume - 1.0).abs();
    let failed = |e: RemeshError, mesh: &QuadraticMesh| {
        if super::trace_remesh() {
            let h = mesh_health(mesh);
            for c in [h.worst_cell, h.worst_curved_cell].into_iter().flatten() {
                let points = mesh.linear.cell_points(c);
                let on_surface = mesh.linear.cells[c].iter().filter(|&&v| (v as usize) < np);
                log::info!(
                    "remesh trace: refused mesh: {e}; cell {c} ({:?}, {} surface vertices, \
                     radius ratio {:.4}) at {points:?}",
                    mesh.linear.cell_subdomain[c],
                    on_surface.count(),
                    cell_quality(points).radius_ratio,
                );
            }
        }
        Err((e, embedded_points(mesh, surface, sizes.at_particle)))
    };
    if relative_change > MAX_REPAIR_VOLUME_CHANGE {
        let e = RemeshError::RepairChangesVolume {
            relative_change,
            allowed: MAX_REPAIR_VOLUME_CHANGE,
        };
        return failed(e, &mesh);
    }
    if relative_change > 0.0 {
        restore_volume(&mut mesh, kept_volume);
    }
    // Written so that NaN fails.
    let good_ratio = health.min_radius_ratio >= min_quality;
    let positive_det_j = health.min_relative_det_j > 0.0;
    if let Some(cell) = health.worst_cell {
        if !good_ratio {
            let e = RemeshError::LowQuality {
                radius_ratio: health.min_radius_ratio,
                threshold: min_quality,
                cell,
                centroid: centroid(&mesh.linear, cell),
            };
            return failed(e, &mesh);
        }
    }
    if let Some(cell) = health.worst_curved_cell {
        if !positive_det_j {
            let e = RemeshError::InvertedCurvedCell {
                cell,
                relative_det_j: health.min_relative_det_j,
                centroid: centroid(&mesh.linear, cell),
            };
            return failed(e, &mesh);
        }
    }
    let inside = embedded_points(&mesh, surface, sizes.at_particle);
    Ok((mesh, relative_change, inside))
}

/// Points to embed in the particle on a second try of the volume mesh: one for
/// each bad particle cell whose four vertices are all surface vertices (the first
/// `np`): straight radius ratio below [`SPANNING_CELL_QUALITY`], or curved `det J`
/// ratio below [`UNTANGLE_TARGET`]. Such a cell is mostly a flat sliver under two
/// nearly cocircular surface triangles (a Delaunay mesher fills the space under a
/// convex surface with it when no interior vertex is near); its centroid lies
/// almost on the surface and would only make flat cells again. The point is
/// therefore put below the cell's surface faces, along the inward normal `−n̂`,
/// at depth `d = min(½ l̄, ½ t*)`: `l̄` the cell's mean edge length (the apex of
/// good cells on those faces), `t*` the distance along the ray to the opposite
/// side of the particle (so that in a thin tip the point stays inside, halfway).
/// A cell with no surface face (one spanning a thin tip) gets its centroid.
/// Of neighbouring points only the first is kept: no two are closer than
/// [`EMBEDDED_SPACING`] times `h` (close embedded vertices make slivers).
fn embedded_points(mesh: &QuadraticMesh, surface: &SurfaceMesh, h: f64) -> Vec<Point> {
    use crate::mesh::{cross, norm, sub};
    let add = |a: Point, b: Point| -> Point { std::array::from_fn(|k| a[k] + b[k]) };
    let scale = |a: Point, f: f64| -> Point { a.map(|x| x * f) };
    let np = surface.num_points();
    let samples = JacobianSamples::new();
    // The worst cells first, so that thinning never drops a sliver's point for
    // that of a merely curved neighbour.
    let mut candidates: Vec<(f64, usize)> = (0..mesh.num_cells())
        .filter(|&c| {
            mesh.linear.cell_subdomain[c] == Subdomain::Particle
                && mesh.linear.cells[c].iter().all(|&v| (v as usize) < np)
        })
        .filter_map(|c| {
            let ratio = cell_quality(mesh.linear.cell_points(c)).radius_ratio;
            let det_j = samples.relative_det_j(&mesh.cell_geometry(c));
            let bad = ratio < SPANNING_CELL_QUALITY || det_j < UNTANGLE_TARGET;
            // Scaled so that each measure is 1 at its threshold.
            let badness = (ratio / SPANNING_CELL_QUALITY).min(det_j / UNTANGLE_TARGET);
            bad.then_some((badness, c))
        })
        .collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    if candidates.is_empty() {
        return Vec::new();
    }
    let sorted = |mut t: [u32; 3]| {
        t.sort_unstable();
        t
    };
    let triangle_of: HashMap<[u32; 3], usize> = surface
        .triangles
        .iter()
        .enumerate()
        .map(|(i, &t)| (sorted(t), i))
        .collect();
    let area_normal = |t: [u32; 3]| {
        let [a, b, c] = t.map(|v| surface.points[v as usize]);
        cross(sub(b, a), sub(c, a))
    };
    let embedded_point = |c: usize| -> Point {
        let cell = mesh.linear.cells[c];
        let points = mesh.linear.cell_points(c);
        let centre = centroid(&mesh.linear, c);
        let own: Vec<usize> = TET_FACES
            .iter()
            .filter_map(|f| triangle_of.get(&sorted(f.map(|i| cell[i]))).copied())
            .collect();
        let normal = own
            .iter()
            .fold([0.0; 3], |n, &t| add(n, area_normal(surface.triangles[t])));
        let length = norm(normal);
        if own.is_empty() || length == 0.0 {
            return centre;
        }
        let inward = scale(normal, -1.0 / length);
        let mean_edge = TET_EDGES
            .iter()
            .map(|[a, b]| norm(sub(points[*a], points[*b])))
            .sum::<f64>()
            / TET_EDGES.len() as f64;
        let across = surface
            .triangles
            .iter()
            .enumerate()
            .filter(|(i, _)| !own.contains(i))
            .filter_map(|(_, &t)| {
                crate::mesh::ray_triangle(centre, inward, t.map(|v| surface.points[v as usize]))
            })
            .fold(f64::INFINITY, f64::min);
        let depth = (0.5 * mean_edge).min(0.5 * across);
        add(centre, scale(inward, depth))
    };
    let candidates: Vec<Point> = candidates
        .into_iter()
        .map(|(_, c)| embedded_point(c))
        .collect();
    let mut kept: Vec<Point> = Vec::new();
    for p in candidates {
        if kept
            .iter()
            .all(|q| crate::mesh::norm(crate::mesh::sub(p, *q)) >= EMBEDDED_SPACING * h)
        {
            kept.push(p);
        }
    }
    kept
}

/// Smallest distance between embedded vertices, relative to the particle size.
const EMBEDDED_SPACING: f64 = 0.6;
/// A new mesh, and what was done to the particle surface on the way.
#[derive(Clone, Debug)]
pub struct Remeshed {
    /// The new mesh.
    pub mesh: QuadraticMesh,
    /// The surface remesh ([`SurfaceRemeshReport::changed`] is false when the
    /// surface was kept exactly).
    pub surface: SurfaceRemeshReport,
    /// Relative change of the particle volume by the straightening of folded
    /// cells' surface edges, before the volume was restored (0 if none folded).
    pub repair_volume_change: f64,
    /// The image of each vertex under the inversion, for a mesh made
    /// point-symmetric ([`remesh_point_symmetric`]).
    pub vertex_images: Option<Vec<u32>>,
}

/// Shifts the particle surface nodes of `mesh` (whose surface vertices come
/// first) along their normals until the enclosed volume is `target`.
fn restore_volume(mesh: &mut QuadraticMesh, target: f64) {
    let faces = interface_faces(&mesh.linear);
    let mut curved = curved_surface(mesh, &faces);
    curved.restore_volume(target);
    for (v, p) in curved.points.iter().enumerate() {
        *mesh.node_mut(v as u32) = *p;
    }
    for &f in &faces {
        for ([a, b], node) in face_edge_nodes(mesh, f) {
            if let Some(p) = curved.edge_node(a, b) {
                *mesh.node_mut(node) = p;
            }
        }
    }
}

/// The particle surface of `mesh` (its interface faces `faces`) as a curved
/// surface: vertices in the order of [`particle_surface_mesh`], edge nodes copied.
fn curved_surface(mesh: &QuadraticMesh, faces: &[(u32, u8)]) -> CurvedSurface {
    let (surface, _) = surface_from_faces(&mesh.linear, faces);
    let edge_points: Vec<[Point; 3]> = faces
        .iter()
        .map(|&f| {
            let nodes = face_edge_nodes(mesh, f);
            // face_edge_nodes follows the face's edges (0,1), (1,2), (2,0).
            nodes.map(|(_, node)| mesh.node(node))
        })
        .collect();
    CurvedSurface::from_six_node(surface.points, surface.triangles, &edge_points)
}

/// Relative Jacobian to which interior-vertex moves lift a fresh curved cell,
/// well above the usual remesh trigger (0.15), so that a fresh mesh does not ask
/// for the next remesh within a few steps.
const UNTANGLE_TARGET: f64 = 0.3;

/// Relative Jacobian below which a fresh curved cell is straightened.
const REPAIR_RELATIVE_DET_J: f64 = 0.05;

/// Largest relative change of the particle volume the repair may cause (the
/// volume is then restored by a normal shift of the whole surface); a remesh
/// needing more fails (the surface is then too distorted to be kept).
const MAX_REPAIR_VOLUME_CHANGE: f64 = 2e-3;

/// Passes of the repair.
const REPAIR_PASSES: usize = 6;

/// A fresh volume mesh may put a thin cell against a strongly curved (or wrinkled)
/// piece of the kept surface, so that the curved face folds the cell (`relative_det_j`
/// maps a NaN or non-positive mean to −∞, so such cells count as folded). Such cells'
/// curved edge nodes are moved halfway to their chords' midpoints, pass after pass,
/// until every curved cell has `det J / mean det J ≥ 0.05` (the surface then
/// changes there by at most the edges' bulge; elsewhere it is kept exactly).
fn straighten_folded_cells(mesh: &mut QuadraticMesh) {
    let samples = JacobianSamples::new();
    for _ in 0..REPAIR_PASSES {
        let folded: Vec<usize> = (0..mesh.num_cells())
            .into_par_iter()
            .filter(|&c| {
                !mesh.is_affine(c)
                    && samples.relative_det_j(&mesh.cell_geometry(c)) < REPAIR_RELATIVE_DET_J
            })
            .collect();
        if folded.is_empty() {
            break;
        }
        for c in folded {
            let nodes = mesh.cell_nodes[c];
            for (k, [a, b]) in crate::mesh::TET_EDGES.iter().enumerate() {
                let (pa, pb) = (mesh.node(nodes[*a]), mesh.node(nodes[*b]));
                let p = mesh.node_mut(nodes[4 + k]);
                let mid = [
                    0.5 * (pa[0] + pb[0]),
                    0.5 * (pa[1] + pb[1]),
                    0.5 * (pa[2] + pb[2]),
                ];
                if *p != mid {
                    for d in 0..3 {
                        p[d] = 0.5 * (p[d] + mid[d]);
                    }
                }
            }
        }
    }
}

fn centroid(mesh: &TetMesh, c: usize) -> Point {
    let p = mesh.cell_points(c);
    [0, 1, 2].map(|a| 0.25 * (p[0][a] + p[1][a] + p[2][a] + p[3][a]))
}

/// Quality of the current geometry, for deciding when to remesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshHealth {
    /// Number of cells.
    pub num_cells: usize,
    /// Smallest radius ratio of the straight cells (+∞ for an empty mesh; < 0 if a
    /// cell is inverted).
    pub min_radius_ratio: f64,
    /// The cell with the smallest radius ratio.
    pub worst_cell: Option<usize>,
    /// Number of curved (non-affine) cells.
    pub num_curved_cells: usize,
    /// Smallest `det J / mean det J` over the curved cells' sample points (1 if no
    /// cell is curved; −∞ for a cell whose mean is not positive).
    pub min_relative_det_j: f64,
    /// The curved cell attaining it.
    pub worst_curved_cell: Option<usize>,
}

impl MeshHealth {
    /// Whether the straight cells' smallest radius ratio is at least
    /// `ratio_threshold` and the curved cells' smallest `det J` ratio at least
    /// `det_j_threshold` (NaN meets neither).
    pub fn meets(&self, ratio_threshold: f64, det_j_threshold: f64) -> bool {
        self.min_radius_ratio >= ratio_threshold && self.min_relative_det_j >= det_j_threshold
    }
}

/// The quality of `mesh` (module docs): straight cells' radius ratios and curved
/// cells' relative Jacobian determinants.
pub fn mesh_health(mesh: &QuadraticMesh) -> MeshHealth {
    let samples = JacobianSamples::new();
    // (value, cell) minima, ties to the lower cell index: deterministic in parallel.
    type Min = (f64, Option<usize>);
    let better = |a: Min, b: Min| -> Min {
        match (a.1, b.1) {
            (None, _) => b,
            (_, None) => a,
            (Some(ca), Some(cb)) => match a.0.total_cmp(&b.0) {
                std::cmp::Ordering::Less => a,
                std::cmp::Ordering::Greater => b,
                std::cmp::Ordering::Equal => {
                    if ca <= cb {
                        a
                    } else {
                        b
                    }
                }
            },
        }
    };
    let none: (Min, Min, usize) = ((f64::INFINITY, None), (1.0, None), 0);
    let (ratio, det, num_curved) = (0..mesh.num_cells())
        .into_par_iter()
        .map(|c| {
            let mut rr = cell_quality(mesh.linear.cell_points(c)).radius_ratio;
            if rr.is_nan() {
                rr = f64::NEG_INFINITY;
            }
            let curved = !mesh.is_affine(c);
            let det = if curved {
                (samples.relative_det_j(&mesh.cell_geometry(c)), Some(c))
            } else {
                (1.0, None)
            };
            ((rr, Some(c)), det, curved as usize)
        })
        .reduce(
            || none,
            |a, b| (better(a.0, b.0), better(a.1, b.1), a.2 + b.2),
        );
    MeshHealth {
        num_cells: mesh.num_cells(),
        min_radius_ratio: ratio.0,
        worst_cell: ratio.1,
        num_curved_cells: num_curved,
        min_relative_det_j: det.0,
        worst_curved_cell: det.1,
    }
}

/// The mesh's health if it calls for a remesh: some straight cell's radius ratio,
/// or some curved cell's `det J / mean det J`, below `threshold` (one threshold for
/// both: both are 1 for ideal cells and reach 0 at degeneration); `None` if the
/// mesh is still good.
pub fn needs_remesh(mesh: &QuadraticMesh, threshold: f64) -> Option<MeshHealth> {
    needs_remesh_with(mesh, threshold, threshold)
}

/// [`needs_remesh`] with separate thresholds for the straight cells' radius ratio
/// and the curved cells' relative Jacobian.
pub fn needs_remesh_with(
    mesh: &QuadraticMesh,
    ratio_threshold: f64,
    det_j_threshold: f64,
) -> Option<MeshHealth> {
    let health = mesh_health(mesh);
    (!health.meets(ratio_threshold, det_j_threshold)).then_some(health)
}

/// Smallest radius ratio of the straight cells with vertices at `vertices`
/// (e.g. the positions at the last remesh).
pub fn min_radius_ratio(mesh: &TetMesh, vertices: &[Point]) -> f64 {
    mesh.cells
        .par_iter()
        .map(|c| cell_quality(c.map(|v| vertices[v as usize])).radius_ratio)
        .reduce(|| f64::INFINITY, f64::min)
}

/// Meshes shared by the remesh and transfer tests (built once per test binary).
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;
    use crate::fem::subdomain::SubdomainSpace;
    use crate::mesh::gmsh::Gmsh;
    use crate::mesh::periodic::PeriodicMap;
    use crate::mesh::BoxDomain;
    use std::sync::OnceLock;

    /// The box's centre (x, z): translated, as after some ALE steps.
    pub const CENTRE_XZ: [f64; 2] = [0.7, -0.4];

    /// The particle's centre.
    pub const CENTRE: Point = [CENTRE_XZ[0], 0.0, CENTRE_XZ[1]];

    /// The box `5 × 4 × 5` about [`CENTRE_XZ`].
    pub fn domain() -> BoxDomain {
        BoxDomain {
            centre_xz: CENTRE_XZ,
            ..BoxDomain::new(5.0, 4.0, 5.0)
        }
    }

    /// The sizes of [`base`].
    pub fn base_sizes() -> MeshSizes {
        MeshSizes {
            at_particle: 0.3,
            far: 0.8,
            grading_distance: 1.5,
        }
    }

    /// Other sizes (same surface triangles, different volume cells).
    pub fn other_sizes() -> MeshSizes {
        MeshSizes {
            at_particle: 0.22,
            far: 0.6,
            grading_distance: 1.0,
        }
    }

    /// A unit sphere about [`CENTRE`] with surface edge `edge`, curved P2 geometry.
    pub fn sphere_mesh(edge: f64, sizes: &MeshSizes) -> QuadraticMesh {
        let surface = SurfaceMesh::sphere(CENTRE, 1.0, edge).expect("sphere");
        let lin = Gmsh::default()
            .mesh(&domain(), &surface, sizes)
            .expect("gmsh meshes the sphere");
        QuadraticMesh::curved(lin, |p| {
            let d = crate::mesh::sub(p, CENTRE);
            let r = crate::mesh::norm(d);
            [0, 1, 2].map(|a| CENTRE[a] + d[a] / r)
        })
    }

    /// The base mesh: surface edge 0.3.
    pub fn base() -> &'static QuadraticMesh {
        static MESH: OnceLock<QuadraticMesh> = OnceLock::new();
        MESH.get_or_init(|| sphere_mesh(0.3, &base_sizes()))
    }

    /// [`base`] remeshed with [`other_sizes`].
    pub fn remeshed() -> &'static QuadraticMesh {
        static MESH: OnceLock<QuadraticMesh> = OnceLock::new();
        MESH.get_or_init(|| {
            remesh(base(), &Gmsh::default(), &other_sizes(), 0.01)
                .expect("remesh of the base")
                .mesh
        })
    }

    /// A different discretisation of the same sphere: surface edge 0.22.
    pub fn finer_sphere() -> &'static QuadraticMesh {
        static MESH: OnceLock<QuadraticMesh> = OnceLock::new();
        MESH.get_or_init(|| sphere_mesh(0.22, &other_sizes()))
    }

    /// The P1 space of `subdomain`, with or without periodic identification.
    pub fn space(mesh: &QuadraticMesh, subdomain: Subdomain, periodic: bool) -> SubdomainSpace {
        let map = if periodic {
            PeriodicMap::new(&mesh.linear).expect("periodic faces match")
        } else {
            PeriodicMap::none(mesh.num_vertices())
        };
        SubdomainSpace::new(mesh, &map, subdomain)
    }

    /// A smooth shear `x += amplitude · y · w(r)` about [`CENTRE`], `w = 1` for
    /// `r ≤ inner`, falling smoothly to 0 at `r = outer` (`outer = ∞`: everywhere).
    pub fn shear(amplitude: f64, inner: f64, outer: f64) -> impl Fn(Point) -> Point {
        move |p: Point| {
            let r = crate::mesh::norm(crate::mesh::sub(p, CENTRE));
            let w = if r <= inner {
                1.0
            } else if r >= outer {
                0.0
            } else {
                let t = (r - inner) / (outer - inner);
                1.0 - t * t * (3.0 - 2.0 * t)
            };
            [p[0] + amplitude * p[1] * w, p[1], p[2]]
        }
    }

    /// `mesh` with every geometry node mapped by `f`.
    pub fn mapped(mesh: &QuadraticMesh, f: impl Fn(Point) -> Point) -> QuadraticMesh {
        let mut m = mesh.clone();
        for n in 0..m.num_nodes() as u32 {
            let p = m.node(n);
            *m.node_mut(n) = f(p);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use crate::analysis::shape::{particle_surface, shape_metrics};
    use crate::mesh::gmsh::Gmsh;
    use crate::mesh::periodic::PeriodicMap;
    use crate::mesh::structured::box_mesh;
    use crate::mesh::BoxDomain;

    /// The curved particle surface as six-node triangles (without
    /// `QuadraticMesh::interface_faces`, which needs the box faces on the box).
    fn curved_surface(mesh: &QuadraticMesh) -> Vec<[Point; 6]> {
        interface_faces(&mesh.linear)
            .into_iter()
            .map(|f| {
                let v = face_vertices(&mesh.linear, f).map(|v| mesh.node(v));
                let e = face_edge_nodes(mesh, f).map(|(_, n)| mesh.node(n));
                [v[0], v[1], v[2], e[0], e[1], e[2]]
            })
            .collect()
    }

    /// Sorted positions of the particle-surface geometry nodes (vertices and edge nodes).
    fn surface_nodes(mesh: &QuadraticMesh) -> Vec<Point> {
        let mut points: Vec<Point> = curved_surface(mesh).into_iter().flatten().collect();
        points.sort_unstable_by(|a, b| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        points.dedup();
        points
    }

    fn relative(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn surface_mesh_is_the_interface_and_outward() {
        let mesh = base();
        let (surface, old_vertex) = particle_surface_mesh(mesh);
        surface.check_closed_outward().unwrap();
        assert_eq!(surface.num_triangles(), mesh.interface_faces().len());
        // The mesher puts the particle's points first: the map is the identity.
        assert!(old_vertex.iter().enumerate().all(|(i, &v)| v as usize == i));
        for (p, &v) in surface.points.iter().zip(&old_vertex) {
            assert_eq!(*p, mesh.linear.vertices[v as usize]);
        }
        let empty =
            QuadraticMesh::straight(box_mesh(BoxDomain::new(1.0, 1.0, 1.0), [2, 2, 2], |_| {
                false
            }));
        let (s, v) = particle_surface_mesh(&empty);
        assert!(s.points.is_empty() && s.triangles.is_empty() && v.is_empty());
    }

    #[test]
    fn remesh_keeps_the_curved_surface_exactly() {
        let (old, new) = (base(), remeshed());
        let (v_old, v_new) = (
            shape_metrics(&particle_surface(old)).volume,
            shape_metrics(&particle_surface(new)).volume,
        );
        println!(
            "base {} cells, remeshed {} cells; volume {v_old:.15} → {v_new:.15} (rel {:.2e})",
            old.num_cells(),
            new.num_cells(),
            relative(v_new, v_old)
        );
        assert_ne!(old.num_cells(), new.num_cells());
        assert!(relative(v_new, v_old) < 1e-14);
        assert_eq!(surface_nodes(old), surface_nodes(new));
        assert_eq!(new.linear.domain, old.linear.domain);
        PeriodicMap::new(&new.linear).unwrap();
        // Interior edge nodes at midpoints: only cells touching the surface are curved.
        let h = mesh_health(new);
        println!("remeshed: {h:?}");
        assert!(h.min_relative_det_j > 0.0 && h.num_curved_cells > 0);
        let on_surface: std::collections::HashSet<u32> = new
            .interface_faces()
            .iter()
            .flat_map(|f| f.vertices)
            .collect();
        for c in 0..new.num_cells() {
            if !new.is_affine(c) {
                assert!(
                    new.linear.cells[c]
                        .iter()
                        .filter(|v| on_surface.contains(v))
                        .count()
                        >= 2
                );
            }
        }
    }

    #[test]
    fn health_of_fresh_and_sheared_meshes() {
        let fresh = mesh_health(base());
        println!("base: {fresh:?}");
        assert!(fresh.min_radius_ratio > 0.05 && fresh.min_relative_det_j > 0.5);
        assert!(needs_remesh(base(), 0.05).is_none());
        let sheared = mapped(base(), shear(0.5, 1.1, 1.95));
        let h = mesh_health(&sheared);
        println!("sheared: {h:?}");
        assert!(h.min_radius_ratio < fresh.min_radius_ratio);
        assert!(needs_remesh(&sheared, 0.9).is_some());
    }

    #[test]
    fn remesh_of_a_sheared_particle_keeps_surface_and_volume() {
        // x += 0.3 y on every node: a sheared ellipsoid (volume-preserving), distorted cells.
        let before = base();
        let sheared = mapped(before, shear(0.3, f64::INFINITY, f64::INFINITY));
        let m0 = shape_metrics(&particle_surface(before));
        let m1 = shape_metrics(&curved_surface(&sheared));
        let new = remesh(&sheared, &Gmsh::default(), &base_sizes(), 0.01)
            .unwrap()
            .mesh;
        let m2 = shape_metrics(&particle_surface(&new));
        // The same surface triangles, listed in the new mesh's order.
        assert_eq!(curved_surface(&new).len(), curved_surface(&sheared).len());
        println!(
            "sheared: D {:.4}, θ {:.2}°, volume {:.15} (sphere mesh {:.15}), remeshed {:.15}; {:?}",
            m1.deformation,
            m1.theta_deg,
            m1.volume,
            m0.volume,
            m2.volume,
            mesh_health(&new)
        );
        assert!(m1.deformation > 0.1);
        assert!(relative(m1.volume, m0.volume) < 1e-13);
        assert!(relative(m2.volume, m1.volume) < 1e-14);
        assert_eq!(surface_nodes(&sheared), surface_nodes(&new));
        PeriodicMap::new(&new.linear).unwrap();
    }

    #[test]
    fn translated_box_is_remeshed_in_place() {
        let shift = [1.3, 0.0, -0.9];
        let mut moved = mapped(base(), |p| [p[0] + shift[0], p[1], p[2] + shift[2]]);
        moved.linear.domain.centre_xz[0] += shift[0];
        moved.linear.domain.centre_xz[1] += shift[2];
        let new = remesh(&moved, &Gmsh::default(), &other_sizes(), 0.01)
            .unwrap()
            .mesh;
        assert_eq!(new.linear.domain.centre_xz, moved.linear.domain.centre_xz);
        let (lo, hi) = (new.linear.domain.min(), new.linear.domain.max());
        assert!(new
            .linear
            .vertices
            .iter()
            .all(|p| (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a])));
        PeriodicMap::new(&new.linear).unwrap();
        assert_eq!(surface_nodes(&moved), surface_nodes(&new));
    }

    #[test]
    fn failures_are_typed() {
        let empty =
            QuadraticMesh::straight(box_mesh(BoxDomain::new(1.0, 1.0, 1.0), [2, 2, 2], |_| {
                false
            }));
        assert!(matches!(
            remesh(&empty, &Gmsh::default(), &base_sizes(), 0.1),
            Err(RemeshError::NoParticleSurface)
        ));
        match remesh(base(), &Gmsh::default(), &base_sizes(), 0.99) {
            Err(RemeshError::LowQuality {
                radius_ratio,
                threshold,
                ..
            }) => assert!(radius_ratio < threshold),
            other => panic!("expected LowQuality, got {other:?}"),
        }
        // Pull one surface edge node far inwards: the curved cells on that edge fold.
        let mut bent = base().clone();
        let face = bent.interface_faces()[0];
        let node = bent.face_nodes(&face)[3];
        let [a, b] = [face.vertices[0], face.vertices[1]].map(|v| bent.node(v));
        let length = crate::mesh::norm(crate::mesh::sub(a, b));
        let p = bent.node(node);
        let d = crate::mesh::sub(p, CENTRE);
        let r = crate::mesh::norm(d);
        *bent.node_mut(node) = [0, 1, 2].map(|k| p[k] - 0.7 * length * d[k] / r);
        let h = mesh_health(&bent);
        println!("bent: {h:?}");
        assert!(h.min_relative_det_j < 0.0);
        assert!(needs_remesh(&bent, 0.01).is_some());
        // The surface remesh splits the bent edge at its node (exactly, so the
        // surface stays the same quadratic surface) and the new mesh does not fold
        // (where it still would, the bounded straightening repairs it).
        let repaired = remesh(&bent, &Gmsh::default(), &base_sizes(), 0.01).unwrap();
        assert!(repaired.surface.splits > 0, "{:?}", repaired.surface);
        assert!(mesh_health(&repaired.mesh).min_relative_det_j > 0.0);
        let v = |m: &QuadraticMesh| shape_metrics(&particle_surface(m)).volume;
        assert!(relative(v(&repaired.mesh), v(&bent)) <= MAX_REPAIR_VOLUME_CHANGE);
        // The mesher's own errors pass through: a wall too close.
        let mut tight = base().clone();
        tight.linear.domain.height = 2.05;
        assert!(matches!(
            remesh(&tight, &Gmsh::default(), &base_sizes(), 0.01),
            Err(RemeshError::Mesher(_))
        ));
    }
}
