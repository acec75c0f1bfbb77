//! Remeshing the box around the current particle surface.
//!
//! The ALE motion distorts the cells; when their quality falls below a threshold
//! ([`needs_remesh`]) the box is meshed again around the particle surface as it is
//! now. The surface is *kept*: its triangles (the interface faces, flat, over the
//! surface vertices) are handed to the [`Mesher`] unchanged, and the mesher contract
//! puts its points first among the new vertices, bit for bit. The P2 geometry is
//! then rebuilt with straight interior edges (nodes at the midpoints) and every
//! particle-surface edge node copied from the old mesh: the surface edges are the
//! same vertex pairs, so the curved (quadratic) surface, its enclosed volume and
//! every surface node are exactly the old ones, and no geometric information is
//! lost at a remesh. Only the interior changes; the fields follow by
//! [`super::transfer`].
//!
//! Quality is measured on both levels of the geometry:
//! - the straight cells' normalised radius ratio `ρ = 3 r_in / r_circ`
//!   ([`crate::mesh::quality`]; 1 regular, 0 degenerate, < 0 inverted);
//! - on curved cells, `det J(ξ) / mean_K det J` at the sample points: the points of
//!   the degree-5 rule the curved cells are assembled with, and the ten nodes. `det J`
//!   is a cubic in `ξ`, so the rule gives its mean exactly; the ratio is 1 for an
//!   affine cell and reaches 0 where the curved map folds over.

use crate::fem::element::{p2_ref_gradients, p2_reference_nodes, MapAtPoint, P2_NODES};
use crate::fem::quadrature::Quadrature;
use crate::mesh::mesher::{MeshError, MeshSizes, Mesher};
use crate::mesh::quality::cell_quality;
use crate::mesh::surface::SurfaceMesh;
use crate::mesh::{Point, QuadraticMesh, Subdomain, TetMesh, TET_EDGES, TET_FACES};
use rayon::prelude::*;
use std::collections::HashMap;

/// Why a remesh failed.
#[derive(Debug, thiserror::Error)]
pub enum RemeshError {
    /// No face of the old mesh separates a particle cell from a matrix cell.
    #[error("the old mesh has no particle surface (no face between a particle and a matrix cell)")]
    NoParticleSurface,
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
}

/// The faces between a particle and a matrix cell, as (particle cell, local face);
/// their vertex order `TET_FACES[local]` makes the normal point out of the particle.
fn interface_faces(mesh: &TetMesh) -> Vec<(u32, u8)> {
    let mut open: HashMap<[u32; 3], (u32, u8)> = HashMap::with_capacity(2 * mesh.num_cells());
    let mut out = Vec::new();
    for (c, cell) in mesh.cells.iter().enumerate() {
        for (l, f) in TET_FACES.iter().enumerate() {
            let mut key = [cell[f[0]], cell[f[1]], cell[f[2]]];
            key.sort_unstable();
            match open.remove(&key) {
                None => {
                    open.insert(key, (c as u32, l as u8));
                }
                Some((other, lo)) => {
                    let (mine, theirs) = (mesh.cell_subdomain[c], mesh.cell_subdomain[other as usize]);
                    if mine != theirs {
                        out.push(if mine == Subdomain::Particle {
                            (c as u32, l as u8)
                        } else {
                            (other, lo)
                        });
                    }
                }
            }
        }
    }
    out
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
    let mut old_vertex: Vec<u32> = faces
        .iter()
        .flat_map(|&f| face_vertices(mesh, f))
        .collect();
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
) -> Result<QuadraticMesh, RemeshError> {
    let old_faces = interface_faces(&old.linear);
    if old_faces.is_empty() {
        return Err(RemeshError::NoParticleSurface);
    }
    let (surface, old_vertex) = surface_from_faces(&old.linear, &old_faces);
    let mut old_edge_node: HashMap<[u32; 2], u32> = HashMap::with_capacity(3 * old_faces.len());
    for &f in &old_faces {
        for ([a, b], node) in face_edge_nodes(old, f) {
            old_edge_node.insert([a.min(b), a.max(b)], node);
        }
    }
    let lin = mesher.mesh(&old.linear.domain, &surface, sizes)?;
    let changed = |reason: String| RemeshError::SurfaceChanged { reason };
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
            let (oa, ob) = (old_vertex[a as usize], old_vertex[b as usize]);
            let Some(&old_node) = old_edge_node.get(&[oa.min(ob), oa.max(ob)]) else {
                return Err(changed(format!(
                    "interface edge ({a}, {b}) is no edge of the old surface"
                )));
            };
            *mesh.node_mut(node) = old.node(old_node);
        }
    }
    let health = mesh_health(&mesh);
    if let Some(cell) = health.worst_cell {
        if !(health.min_radius_ratio >= min_quality) {
            return Err(RemeshError::LowQuality {
                radius_ratio: health.min_radius_ratio,
                threshold: min_quality,
                cell,
                centroid: centroid(&mesh.linear, cell),
            });
        }
    }
    if let Some(cell) = health.worst_curved_cell {
        if !(health.min_relative_det_j > 0.0) {
            return Err(RemeshError::InvertedCurvedCell {
                cell,
                relative_det_j: health.min_relative_det_j,
                centroid: centroid(&mesh.linear, cell),
            });
        }
    }
    Ok(mesh)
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

/// `p2_ref_gradients` at the Jacobian sample points: the degree-5 rule (weighted,
/// for the mean), then the ten nodes.
struct JacobianSamples {
    gradients: Vec<[[f64; 3]; P2_NODES]>,
    weights: Vec<f64>,
}

impl JacobianSamples {
    fn new() -> Self {
        let rule = Quadrature::tetrahedron(5);
        let gradients = rule
            .points
            .iter()
            .chain(p2_reference_nodes().iter())
            .map(|&xi| p2_ref_gradients(xi))
            .collect();
        JacobianSamples {
            gradients,
            weights: rule.weights,
        }
    }

    /// `min det J / mean det J` of a cell with nodes `x`.
    fn relative_det_j(&self, x: &[Point; P2_NODES]) -> f64 {
        let mut mean = 0.0;
        let mut total_weight = 0.0;
        let mut min = f64::INFINITY;
        for (q, g) in self.gradients.iter().enumerate() {
            let det = MapAtPoint::new(x, g).det_j;
            if let Some(w) = self.weights.get(q) {
                mean += w * det;
                total_weight += w;
            }
            min = min.min(det);
        }
        mean /= total_weight;
        let ratio = min / mean;
        if mean > 0.0 && !ratio.is_nan() {
            ratio
        } else {
            f64::NEG_INFINITY
        }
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
    let health = mesh_health(mesh);
    let ok = health.min_radius_ratio >= threshold && health.min_relative_det_j >= threshold;
    (!ok).then_some(health)
}
