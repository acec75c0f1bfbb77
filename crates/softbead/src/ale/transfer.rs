//! Transfer of fields from an old mesh to a new one (after a remesh), by
//! interpolation at the new nodes.
//!
//! A new node at `y` is located in a cell `K` of the old mesh (for a P1 field of
//! one subdomain, only that subdomain's cells are searched: the fields jump across
//! the particle surface), i.e. its reference point `ξ` with `x_K(ξ) = y` is found,
//! and the new value is the old field there:
//!
//! ```text
//!   P2 (velocity):  u_new(y) = Σ_{i<10} u_i φ_i(ξ),        φ_i the P2 basis, x_K isoparametric;
//!   P1, affine:     u_new(y) = Σ_{i<4}  u_i λ_i^K(y),      λ^K the barycentric coordinates of
//!                                                          the straight tetrahedron of K's vertices;
//!   P1, isoparametric: u_new(y) = Σ_{i<4} u_i λ_i(ξ),      λ(ξ) = (1 − ξ1 − ξ2 − ξ3, ξ1, ξ2, ξ3).
//! ```
//!
//! Both P1 variants agree at the vertices and differ by `O(δ |∇u|)` inside a curved
//! cell, `δ` the displacement of its edge nodes from the edge midpoints (`O(h²)`),
//! the same order as the interpolation error. The default
//! ([`P1Evaluation::Affine`]) is exact for linear fields (`λ^K` reproduces linear
//! functions, also slightly outside K); the isoparametric variant evaluates the old
//! discrete field exactly as the solver defines it (`P1` in reference coordinates on
//! curved cells), but is not exact for linear fields in curved cells. P2 on the
//! isoparametric map reproduces linear fields in every cell, and quadratics in
//! affine ones.
//!
//! Location: the cells' bounding boxes are sorted into a uniform grid of bins (about
//! one bin per cell), built once per old mesh. A curved cell's image lies in the
//! convex hull of its Bézier control points (the vertices and `2 m_e − (x_a + x_b)/2`
//! for the edge node `m_e` of edge `(a, b)`), whose box is used. Within a bin's
//! candidates the reference point is the affine inverse for straight cells and, for
//! curved ones, Newton's method on `x_K(ξ) = y` started from the affine inverse. A
//! point that coincides bit for bit with a node of a candidate cell takes that
//! node's value unchanged, so transfer onto an unchanged mesh is the identity and
//! the particle surface's values (its vertices and edge nodes are kept by
//! [`super::remesh::remesh`]) carry over exactly. A point that lies in no cell (off
//! by round-off, or between two slightly different discrete surfaces) is given the
//! closest point of the nearest candidate (the reference point projected onto the
//! reference tetrahedron) if its distance is within the tolerance; the largest such
//! miss is reported. Points outside the old box in `x` or `z` are first wrapped
//! periodically into it.

use crate::fem::element::{
    affine_jacobian, barycentric, map_point, p2_ref_gradients, p2_reference_nodes, p2_values,
    MapAtPoint, P2_NODES,
};
use crate::fem::subdomain::SubdomainSpace;
use crate::mesh::bins::BinGrid;
use crate::mesh::{sub, BoxDomain, Point, QuadraticMesh, Subdomain, TET_EDGES};
use crate::tensor::{invert3, mat_vec};
use rayon::prelude::*;

/// How a P1 field is evaluated inside an old cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum P1Evaluation {
    /// Barycentric coordinates of the straight tetrahedron of the cell's four
    /// vertices: exact for linear fields (the default).
    #[default]
    Affine,
    /// The P1 basis at the inverse isoparametric image `ξ`: the old discrete field
    /// exactly as assembled on curved cells.
    Isoparametric,
}

/// Options of a transfer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferOptions {
    /// Largest distance a new node may lie outside the searched old cells, relative
    /// to the longest side of the old box. Default 1e-8 (round-off); two meshes of
    /// slightly different particle surfaces need about the distance between them.
    pub relative_tolerance: f64,
    /// Evaluation of P1 fields. Default [`P1Evaluation::Affine`].
    pub p1_evaluation: P1Evaluation,
}

impl Default for TransferOptions {
    fn default() -> Self {
        TransferOptions {
            relative_tolerance: 1e-8,
            p1_evaluation: P1Evaluation::Affine,
        }
    }
}

/// Why a transfer failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransferError {
    /// A new node lies outside every searched old cell by more than the tolerance.
    #[error("new node {index} at {point:?} is not in any old {subdomain} cell: the closest is {closest:.3e} away (tolerance {tolerance:.3e})", subdomain = subdomain_name(*.subdomain))]
    PointNotFound {
        /// The new dof (P1) or geometry node (P2).
        index: usize,
        /// Its position (wrapped into the old box).
        point: Point,
        /// Distance to the closest candidate cell found (∞ if none is near).
        closest: f64,
        /// The tolerance.
        tolerance: f64,
        /// The subdomain searched (`None`: all cells).
        subdomain: Option<Subdomain>,
    },
    /// An array has the wrong length.
    #[error("{what} has {found} entries, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// A space does not belong to the mesh it is given with.
    #[error("the {which} space does not belong to the {which} mesh: {reason}")]
    SpaceNotOnMesh {
        /// `"old"` or `"new"`.
        which: &'static str,
        /// What does not match.
        reason: &'static str,
    },
    /// The old and new spaces belong to different subdomains.
    #[error("cannot transfer a field of the {old:?} subdomain to the {new:?} subdomain")]
    SubdomainMismatch {
        /// Subdomain of the old space.
        old: Subdomain,
        /// Subdomain of the new space.
        new: Subdomain,
    },
}

fn subdomain_name(s: Option<Subdomain>) -> &'static str {
    match s {
        Some(Subdomain::Matrix) => "matrix",
        Some(Subdomain::Particle) => "particle",
        None => "mesh",
    }
}

/// Where a point was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Location {
    /// The mesh cell.
    pub cell: u32,
    /// Reference coordinates in the cell (projected onto the reference tetrahedron
    /// when the point is outside by `miss`).
    pub xi: [f64; 3],
    /// The local geometry node (0..10) the point coincides with bit for bit, if any.
    pub node: Option<u8>,
    /// Distance from the point to the cell (0 when inside).
    pub miss: f64,
    /// The point, wrapped periodically into the box.
    pub point: Point,
}

/// Why a point could not be located.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("point {point:?} is in no searched cell: the closest is {closest:.3e} away")]
pub struct LocateError {
    /// The point (wrapped into the box).
    pub point: Point,
    /// Distance to the closest candidate cell (∞ if none is near).
    pub closest: f64,
}

/// Reference-coordinate slack within which a point counts as inside a cell.
const INSIDE_SLACK: f64 = 1e-12;
/// Candidates whose affine barycentric coordinates of the point fall below this
/// are not considered (too far outside to be the closest cell).
const FAR_OUTSIDE: f64 = -0.5;
/// Newton iterations of the inverse isoparametric map.
const MAX_NEWTON: usize = 30;

/// Per searched cell: padded bounding box and the straight tetrahedron's inverse map.
#[derive(Clone, Copy, Debug)]
struct CellData {
    lo: Point,
    hi: Point,
    /// Vertex 0 and `[x1−x0, x2−x0, x3−x0]⁻¹` (`None` if the straight cell is degenerate).
    affine: Option<(Point, [[f64; 3]; 3])>,
    curved: bool,
}

impl CellData {
    #[inline]
    fn contains(&self, p: Point) -> bool {
        (0..3).all(|a| p[a] >= self.lo[a] && p[a] <= self.hi[a])
    }
}

/// Point location in a set of cells of a [`QuadraticMesh`] (one subdomain, or all).
pub struct CellLocator<'m> {
    mesh: &'m QuadraticMesh,
    cells: Vec<u32>,
    data: Vec<CellData>,
    grid: BinGrid,
    tolerance: f64,
    domain: BoxDomain,
}

impl<'m> CellLocator<'m> {
    /// A locator over the cells of `subdomain` (all cells for `None`), accepting
    /// points up to `tolerance` (a length) outside them.
    pub fn new(mesh: &'m QuadraticMesh, subdomain: Option<Subdomain>, tolerance: f64) -> Self {
        let cells: Vec<u32> = (0..mesh.num_cells() as u32)
            .filter(|&c| subdomain.is_none_or(|s| mesh.linear.cell_subdomain[c as usize] == s))
            .collect();
        Self::over_cells(mesh, cells, tolerance)
    }

    /// A locator over the given mesh cells.
    pub fn over_cells(mesh: &'m QuadraticMesh, cells: Vec<u32>, tolerance: f64) -> Self {
        let tolerance = if tolerance.is_finite() {
            tolerance.max(0.0)
        } else {
            0.0
        };
        let data: Vec<CellData> = cells
            .par_iter()
            .map(|&c| cell_data(mesh, c as usize, tolerance))
            .collect();
        let boxes: Vec<(Point, Point)> = data.iter().map(|d| (d.lo, d.hi)).collect();
        let grid = BinGrid::new(&boxes);
        CellLocator {
            mesh,
            cells,
            data,
            grid,
            tolerance,
            domain: mesh.linear.domain,
        }
    }

    /// The acceptance tolerance (a length).
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// The searched mesh cells.
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// `p` moved by whole periods in x and z into the box (unchanged if it is
    /// within the tolerance of the box already).
    pub fn wrap(&self, mut p: Point) -> Point {
        let d = &self.domain;
        for (a, centre, length) in [
            (0, d.centre_xz[0], d.length_x),
            (2, d.centre_xz[1], d.length_z),
        ] {
            let offset = p[a] - centre;
            if length > 0.0 && offset.abs() > 0.5 * length + self.tolerance {
                p[a] -= length * (offset / length).round();
            }
        }
        p
    }

    /// Finds the cell containing `p` (after periodic wrapping) and its reference
    /// point, or the closest cell within the tolerance.
    pub fn locate(&self, p: Point) -> Result<Location, LocateError> {
        let p = self.wrap(p);
        let candidates = self.grid.candidates(p);
        // A node of some candidate coinciding with `p` wins: exact copies.
        for &k in candidates {
            let k = k as usize;
            if !self.data[k].contains(p) {
                continue;
            }
            let c = self.cells[k];
            for (i, &n) in self.mesh.cell_nodes[c as usize].iter().enumerate() {
                if self.mesh.node(n) == p {
                    return Ok(Location {
                        cell: c,
                        xi: p2_reference_nodes()[i],
                        node: Some(i as u8),
                        miss: 0.0,
                        point: p,
                    });
                }
            }
        }
        let mut best: Option<(u32, [f64; 3], f64)> = None;
        for &k in candidates {
            let k = k as usize;
            let data = &self.data[k];
            if !data.contains(p) {
                continue;
            }
            let c = self.cells[k];
            let Some(xi) = self.reference_point(c as usize, data, p) else {
                continue;
            };
            let lowest = barycentric(xi).into_iter().fold(f64::INFINITY, f64::min);
            if lowest >= -INSIDE_SLACK {
                return Ok(Location {
                    cell: c,
                    xi,
                    node: None,
                    miss: 0.0,
                    point: p,
                });
            }
            let projected = project_to_reference(xi);
            let x = map_point(&self.mesh.cell_geometry(c as usize), &p2_values(projected));
            let d = crate::mesh::norm(sub(x, p));
            if best.is_none_or(|(_, _, bd)| d < bd) {
                best = Some((c, projected, d));
            }
        }
        match best {
            Some((cell, xi, miss)) if miss <= self.tolerance => Ok(Location {
                cell,
                xi,
                node: None,
                miss,
                point: p,
            }),
            other => Err(LocateError {
                point: p,
                closest: other.map_or(f64::INFINITY, |b| b.2),
            }),
        }
    }

    /// The reference point of `p` in cell `c` (`None` if the map cannot be inverted
    /// there, or the point is far outside).
    fn reference_point(&self, c: usize, data: &CellData, p: Point) -> Option<[f64; 3]> {
        let guess = data.affine.map(|(x0, inv)| mat_vec(&inv, sub(p, x0)));
        if !data.curved {
            return guess;
        }
        let xi0 = match guess {
            Some(xi) => {
                if barycentric(xi).into_iter().fold(f64::INFINITY, f64::min) < FAR_OUTSIDE {
                    return None;
                }
                xi
            }
            None => [0.25; 3],
        };
        newton(&self.mesh.cell_geometry(c), p, xi0)
    }
}

/// Bounding box (of the Bézier control points, padded) and affine inverse of a cell.
fn cell_data(mesh: &QuadraticMesh, c: usize, tolerance: f64) -> CellData {
    let x = mesh.cell_geometry(c);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut include = |q: Point| {
        for a in 0..3 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    };
    let mut curved = false;
    for v in &x[..4] {
        include(*v);
    }
    let scale = crate::mesh::norm(sub(x[1], x[0]));
    for (k, [a, b]) in TET_EDGES.iter().enumerate() {
        let mid = [0, 1, 2].map(|d| 0.5 * (x[*a][d] + x[*b][d]));
        let m = x[4 + k];
        let control = [0, 1, 2].map(|d| 2.0 * m[d] - mid[d]);
        include(control);
        if crate::mesh::norm(sub(m, mid)) > 1e-12 * scale {
            curved = true;
        }
    }
    // A little more than the tolerance, so a point within it of the cell is in the box.
    let pad = 2.0 * tolerance + 1e-12 * (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    for a in 0..3 {
        lo[a] -= pad;
        hi[a] += pad;
    }
    let j = affine_jacobian([x[0], x[1], x[2], x[3]]);
    let (det, inv) = invert3(j);
    let ok = det.is_finite() && det > 0.0 && inv.iter().flatten().all(|v| v.is_finite());
    CellData {
        lo,
        hi,
        affine: ok.then_some((x[0], inv)),
        curved,
    }
}

/// Newton's method for `x(ξ) = p` on a P2 cell; `None` if the Jacobian degenerates
/// or the iteration does not converge.
fn newton(nodes: &[Point; P2_NODES], p: Point, mut xi: [f64; 3]) -> Option<[f64; 3]> {
    let mut last_step = f64::INFINITY;
    for _ in 0..MAX_NEWTON {
        let r = sub(map_point(nodes, &p2_values(xi)), p);
        let map = MapAtPoint::new(nodes, &p2_ref_gradients(xi));
        if !(map.det_j.is_finite() && map.det_j > 0.0) {
            return None;
        }
        let step = mat_vec(&map.inv_j, r);
        for a in 0..3 {
            xi[a] -= step[a];
        }
        last_step = step.iter().fold(0.0, |m, s| m.max(s.abs()));
        if !last_step.is_finite() {
            return None;
        }
        if last_step <= 1e-15 {
            return Some(xi);
        }
    }
    (last_step <= 1e-10).then_some(xi)
}

/// Euclidean projection of `xi` onto the reference tetrahedron `{ξ ≥ 0, Σξ ≤ 1}`.
pub fn project_to_reference(xi: [f64; 3]) -> [f64; 3] {
    let clamped = xi.map(|v| v.max(0.0));
    if clamped.iter().sum::<f64>() <= 1.0 {
        return clamped;
    }
    // Otherwise Σξ = 1 is active: project onto the triangle {ξ ≥ 0, Σξ = 1}
    // (threshold θ from the sorted coordinates).
    let mut u = xi;
    u.sort_unstable_by(|a, b| b.total_cmp(a));
    let mut cumulative = 0.0;
    let mut theta = 0.0;
    for (j, &uj) in u.iter().enumerate() {
        cumulative += uj;
        let t = (cumulative - 1.0) / (j + 1) as f64;
        if uj - t > 0.0 {
            theta = t;
        }
    }
    xi.map(|v| (v - theta).max(0.0))
}

/// Barycentric coordinates of `p` in the straight tetrahedron `x` (`None` if degenerate).
fn affine_barycentric(x: [Point; 4], p: Point) -> Option<[f64; 4]> {
    let j = affine_jacobian(x);
    let (det, inv) = invert3(j);
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    Some(barycentric(mat_vec(&inv, sub(p, x[0]))))
}

/// Statistics of the location of the new nodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransferReport {
    /// Number of new nodes (dofs).
    pub num_points: usize,
    /// Nodes that coincide bit for bit with an old node (values copied).
    pub num_coincident: usize,
    /// Nodes outside every searched cell, given the closest point of the nearest one.
    pub num_outside: usize,
    /// The largest distance of such a node from the old cells (0 if none).
    pub max_miss: f64,
    /// The new node with the largest miss.
    pub worst_point: Option<usize>,
}

/// A transfer operator: each new value as a weighted sum of old values. Built once
/// per (old mesh, new mesh) pair and applied to any number of fields.
#[derive(Clone, Debug)]
pub struct TransferPlan {
    offsets: Vec<u32>,
    sources: Vec<u32>,
    weights: Vec<f64>,
    num_sources: usize,
    report: TransferReport,
}

/// One new value's weighted sources (up to ten) and how its node was located.
struct Row {
    sources: [u32; P2_NODES],
    weights: [f64; P2_NODES],
    len: usize,
    miss: f64,
    coincident: bool,
}

impl Row {
    /// The value of one old dof or node, unchanged.
    fn copy(source: u32) -> Self {
        let mut row = Row::weighted(&[source], &[1.0], 0.0);
        row.coincident = true;
        row
    }

    /// `Σ weights[i] · old[sources[i]]`.
    fn weighted(sources: &[u32], weights: &[f64], miss: f64) -> Self {
        let len = sources.len().min(weights.len()).min(P2_NODES);
        let mut row = Row {
            sources: [0; P2_NODES],
            weights: [0.0; P2_NODES],
            len,
            miss,
            coincident: false,
        };
        row.sources[..len].copy_from_slice(&sources[..len]);
        row.weights[..len].copy_from_slice(&weights[..len]);
        row
    }
}

impl TransferPlan {
    /// The interpolation of P1 fields of `old_space` at the dofs of `new_space`
    /// (same subdomain), searching only the old subdomain's cells.
    pub fn p1(
        old_mesh: &QuadraticMesh,
        old_space: &SubdomainSpace,
        new_mesh: &QuadraticMesh,
        new_space: &SubdomainSpace,
        options: &TransferOptions,
    ) -> Result<Self, TransferError> {
        if old_space.subdomain != new_space.subdomain {
            return Err(TransferError::SubdomainMismatch {
                old: old_space.subdomain,
                new: new_space.subdomain,
            });
        }
        for (which, mesh, space) in [("old", old_mesh, old_space), ("new", new_mesh, new_space)] {
            let reason = if space.dof_of_vertex.len() != mesh.num_vertices() {
                Some("its vertex map has another length than the mesh's vertices")
            } else if space.cells.iter().any(|&c| c as usize >= mesh.num_cells()) {
                Some("it lists cells the mesh does not have")
            } else if space
                .vertex
                .iter()
                .any(|&v| v as usize >= mesh.num_vertices())
            {
                Some("its dofs refer to vertices the mesh does not have")
            } else if space.dofmap.num_cells() != space.cells.len() {
                Some("its dofmap and cell list differ in length")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(TransferError::SpaceNotOnMesh { which, reason });
            }
        }
        let mut local = vec![u32::MAX; old_mesh.num_cells()];
        for (k, &c) in old_space.cells.iter().enumerate() {
            if let Some(slot) = local.get_mut(c as usize) {
                *slot = k as u32;
            }
        }
        let tolerance = absolute_tolerance(old_mesh, options);
        let locator = CellLocator::over_cells(old_mesh, old_space.cells.clone(), tolerance);
        let subdomain = Some(old_space.subdomain);
        let rows: Vec<Result<Row, TransferError>> = new_space
            .vertex
            .par_iter()
            .enumerate()
            .map(|(d, &v)| {
                let p = new_mesh.linear.vertices[v as usize];
                let loc = locator
                    .locate(p)
                    .map_err(|e| not_found(d, e, tolerance, subdomain))?;
                let k = local[loc.cell as usize] as usize;
                let dofs = old_space.dofmap.cell(k);
                if let Some(i) = loc.node.filter(|&i| i < 4) {
                    return Ok(Row::copy(dofs[i as usize]));
                }
                let lambda = match options.p1_evaluation {
                    P1Evaluation::Affine => affine_barycentric(
                        old_mesh.linear.cell_points(loc.cell as usize),
                        loc.point,
                    )
                    .unwrap_or_else(|| barycentric(loc.xi)),
                    P1Evaluation::Isoparametric => barycentric(loc.xi),
                };
                Ok(Row::weighted(dofs, &lambda, loc.miss))
            })
            .collect();
        Self::from_rows(rows, old_space.num_dofs())
    }

    /// The interpolation of P2 fields given per geometry node of `old_mesh` at the
    /// geometry nodes of `new_mesh`, searching all cells (the velocity is continuous).
    pub fn p2(
        old_mesh: &QuadraticMesh,
        new_mesh: &QuadraticMesh,
        options: &TransferOptions,
    ) -> Result<Self, TransferError> {
        let tolerance = absolute_tolerance(old_mesh, options);
        let locator = CellLocator::new(old_mesh, None, tolerance);
        let rows: Vec<Result<Row, TransferError>> = (0..new_mesh.num_nodes() as u32)
            .into_par_iter()
            .map(|n| {
                let p = new_mesh.node(n);
                let loc = locator
                    .locate(p)
                    .map_err(|e| not_found(n as usize, e, tolerance, None))?;
                let nodes = &old_mesh.cell_nodes[loc.cell as usize];
                Ok(match loc.node {
                    Some(i) => Row::copy(nodes[i as usize]),
                    None => Row::weighted(nodes, &p2_values(loc.xi), loc.miss),
                })
            })
            .collect();
        Self::from_rows(rows, old_mesh.num_nodes())
    }

    fn from_rows(
        rows: Vec<Result<Row, TransferError>>,
        num_sources: usize,
    ) -> Result<Self, TransferError> {
        let mut plan = TransferPlan {
            offsets: Vec::with_capacity(rows.len() + 1),
            sources: Vec::with_capacity(4 * rows.len()),
            weights: Vec::with_capacity(4 * rows.len()),
            num_sources,
            report: TransferReport {
                num_points: rows.len(),
                ..TransferReport::default()
            },
        };
        plan.offsets.push(0);
        for (i, row) in rows.into_iter().enumerate() {
            let Row {
                sources,
                weights,
                len,
                miss,
                coincident,
            } = row?;
            plan.sources.extend_from_slice(&sources[..len]);
            plan.weights.extend_from_slice(&weights[..len]);
            plan.offsets.push(plan.sources.len() as u32);
            if coincident {
                plan.report.num_coincident += 1;
            }
            if miss > 0.0 {
                plan.report.num_outside += 1;
                if miss > plan.report.max_miss {
                    plan.report.max_miss = miss;
                    plan.report.worst_point = Some(i);
                }
            }
        }
        Ok(plan)
    }

    /// Location statistics.
    pub fn report(&self) -> &TransferReport {
        &self.report
    }

    /// Number of new values.
    pub fn num_targets(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of old values expected by [`TransferPlan::apply`].
    pub fn num_sources(&self) -> usize {
        self.num_sources
    }

    /// The new values of a field with `N` components per old dof or node.
    pub fn apply<const N: usize>(&self, old: &[[f64; N]]) -> Result<Vec<[f64; N]>, TransferError> {
        check_len("the old field", self.num_sources, old.len())?;
        Ok(self
            .offsets
            .par_windows(2)
            .map(|w| {
                let (a, b) = (w[0] as usize, w[1] as usize);
                let mut out = [0.0; N];
                for (&s, &wt) in self.sources[a..b].iter().zip(&self.weights[a..b]) {
                    let v = &old[s as usize];
                    for m in 0..N {
                        out[m] += wt * v[m];
                    }
                }
                out
            })
            .collect())
    }
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), TransferError> {
    if expected == found {
        Ok(())
    } else {
        Err(TransferError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

fn absolute_tolerance(mesh: &QuadraticMesh, options: &TransferOptions) -> f64 {
    let d = &mesh.linear.domain;
    options.relative_tolerance * d.length_x.max(d.height).max(d.length_z)
}

fn not_found(
    index: usize,
    e: LocateError,
    tolerance: f64,
    subdomain: Option<Subdomain>,
) -> TransferError {
    TransferError::PointNotFound {
        index,
        point: e.point,
        closest: e.closest,
        tolerance,
        subdomain,
    }
}

/// Interpolates the P1 field `old_values` (`N` components per dof of `old_space`)
/// at the dofs of `new_space` (same subdomain), with the default
/// [`TransferOptions`]. For several fields, build one [`TransferPlan::p1`] and apply it.
pub fn transfer_p1<const N: usize>(
    old_mesh: &QuadraticMesh,
    old_space: &SubdomainSpace,
    old_values: &[[f64; N]],
    new_mesh: &QuadraticMesh,
    new_space: &SubdomainSpace,
) -> Result<Vec<[f64; N]>, TransferError> {
    check_len("the old field", old_space.num_dofs(), old_values.len())?;
    TransferPlan::p1(
        old_mesh,
        old_space,
        new_mesh,
        new_space,
        &TransferOptions::default(),
    )?
    .apply(old_values)
}

/// Interpolates a P2 vector field given per geometry node of `old_mesh` (e.g. the
/// velocity, as an initial guess) at the geometry nodes of `new_mesh`, with the
/// default [`TransferOptions`].
pub fn transfer_p2_vector(
    old_mesh: &QuadraticMesh,
    old_node_values: &[[f64; 3]],
    new_mesh: &QuadraticMesh,
) -> Result<Vec<[f64; 3]>, TransferError> {
    check_len("the old field", old_mesh.num_nodes(), old_node_values.len())?;
    TransferPlan::p2(old_mesh, new_mesh, &TransferOptions::default())?.apply(old_node_values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ale::remesh::fixtures::*;
    use crate::ale::remesh::{mesh_health, remesh};
    use crate::fem::element::p2_triangle;
    use crate::mesh::gmsh::Gmsh;
    use crate::mesh::{norm, FaceTag};
    use std::time::Instant;

    fn linear(p: Point) -> [f64; 3] {
        [
            1.0 + 2.0 * p[0] - 3.0 * p[1] + 0.5 * p[2],
            -p[0] + 4.0 * p[2] + 0.25,
            0.3 * p[1] - 0.7,
        ]
    }

    /// Linear and compatible with the periodic identification (no x, z dependence).
    fn linear_in_y(p: Point) -> [f64; 2] {
        [2.0 - 3.0 * p[1], 0.5 * p[1] + 1.0]
    }

    fn smooth(p: Point) -> [f64; 2] {
        [
            (1.3 * p[0]).sin() * (0.7 * p[1]).cos() + p[2],
            (p[0] * p[2]).exp(),
        ]
    }

    fn quadratic(p: Point) -> [f64; 3] {
        [
            p[0] * p[1] + p[2] * p[2],
            1.0 - p[0] * p[0],
            p[1] * p[2] + p[0],
        ]
    }

    fn dof_values<const N: usize>(
        mesh: &QuadraticMesh,
        space: &SubdomainSpace,
        f: impl Fn(Point) -> [f64; N],
    ) -> Vec<[f64; N]> {
        space
            .vertex
            .iter()
            .map(|&v| f(mesh.linear.vertices[v as usize]))
            .collect()
    }

    fn max_error<const N: usize>(values: &[[f64; N]], exact: &[[f64; N]]) -> f64 {
        values
            .iter()
            .zip(exact)
            .flat_map(|(a, b)| (0..N).map(move |m| (a[m] - b[m]).abs()))
            .fold(0.0, f64::max)
    }

    #[test]
    fn linear_p1_fields_transfer_exactly_between_remeshes() {
        for (name, old, new) in [
            ("base → remeshed", base(), remeshed()),
            ("remeshed → base", remeshed(), base()),
        ] {
            for s in Subdomain::ALL {
                // Without periodic identification every linear field is in the space.
                let (os, ns) = (space(old, s, false), space(new, s, false));
                let start = Instant::now();
                let plan =
                    TransferPlan::p1(old, &os, new, &ns, &TransferOptions::default()).unwrap();
                let built = start.elapsed();
                let out = plan.apply(&dof_values(old, &os, linear)).unwrap();
                let error = max_error(&out, &dof_values(new, &ns, linear));
                println!(
                    "{name}, {s:?}: {} dofs, plan {:.1} ms, linear error {error:.2e}, {:?}",
                    ns.num_dofs(),
                    built.as_secs_f64() * 1e3,
                    plan.report()
                );
                assert!(error < 1e-12, "{name} {s:?}: {error:e}");
                // Surface vertices are kept by the remesh: their values are copied.
                let surface_points = crate::ale::remesh::particle_surface_mesh(new)
                    .0
                    .num_points();
                assert!(plan.report().num_coincident >= surface_points);
                assert!(plan.report().max_miss <= 1e-12);
                // With periodic identification: a periodic linear field.
                let (os, ns) = (space(old, s, true), space(new, s, true));
                let out =
                    transfer_p1(old, &os, &dof_values(old, &os, linear_in_y), new, &ns).unwrap();
                let error = max_error(&out, &dof_values(new, &ns, linear_in_y));
                assert!(error < 1e-12, "{name} {s:?} periodic: {error:e}");
            }
        }
    }

    #[test]
    fn isoparametric_p1_evaluation_differs_in_curved_cells() {
        let (old, new) = (base(), remeshed());
        let options = TransferOptions {
            p1_evaluation: P1Evaluation::Isoparametric,
            ..TransferOptions::default()
        };
        for s in Subdomain::ALL {
            let (os, ns) = (space(old, s, false), space(new, s, false));
            let plan = TransferPlan::p1(old, &os, new, &ns, &options).unwrap();
            let out = plan.apply(&dof_values(old, &os, linear)).unwrap();
            let error = max_error(&out, &dof_values(new, &ns, linear));
            // O(δ |∇f|), δ ≈ h²/8 the edge nodes' offset: not exact, but small.
            println!("isoparametric P1 evaluation, {s:?}: linear-field error {error:.2e}");
            assert!(error > 1e-8 && error < 0.1, "{s:?}: {error:e}");
        }
    }

    #[test]
    fn transfer_onto_an_unchanged_mesh_is_the_identity() {
        let mesh = base();
        for s in Subdomain::ALL {
            let sp = space(mesh, s, true);
            let old = dof_values(mesh, &sp, smooth);
            for evaluation in [P1Evaluation::Affine, P1Evaluation::Isoparametric] {
                let options = TransferOptions {
                    p1_evaluation: evaluation,
                    ..TransferOptions::default()
                };
                let plan = TransferPlan::p1(mesh, &sp, mesh, &sp, &options).unwrap();
                assert_eq!(plan.report().num_coincident, sp.num_dofs());
                assert_eq!(plan.apply(&old).unwrap(), old, "{s:?} {evaluation:?}");
            }
        }
        let nodes: Vec<[f64; 3]> = (0..mesh.num_nodes() as u32)
            .map(|n| {
                let v = smooth(mesh.node(n));
                [v[0], v[1], -v[0]]
            })
            .collect();
        assert_eq!(transfer_p2_vector(mesh, &nodes, mesh).unwrap(), nodes);
    }

    #[test]
    fn p2_transfer_is_exact_for_linear_fields() {
        for (name, old, new) in [
            ("base → remeshed", base(), remeshed()),
            ("base → finer sphere", base(), finer_sphere()),
        ] {
            let at = |mesh: &QuadraticMesh, f: fn(Point) -> [f64; 3]| -> Vec<[f64; 3]> {
                (0..mesh.num_nodes() as u32)
                    .map(|n| f(mesh.node(n)))
                    .collect()
            };
            let start = Instant::now();
            let plan = TransferPlan::p2(old, new, &TransferOptions::default()).unwrap();
            let built = start.elapsed();
            let error = max_error(&plan.apply(&at(old, linear)).unwrap(), &at(new, linear));
            let quadratic_error = max_error(
                &plan.apply(&at(old, quadratic)).unwrap(),
                &at(new, quadratic),
            );
            println!(
                "P2 {name}: {} nodes, plan {:.1} ms, linear error {error:.2e}, quadratic error {quadratic_error:.2e}, {:?}",
                new.num_nodes(),
                built.as_secs_f64() * 1e3,
                plan.report()
            );
            assert!(error < 1e-12, "{name}: {error:e}");
            // Quadratics are exact in affine cells only.
            assert!(quadratic_error < 1e-2, "{name}: {quadratic_error:e}");
        }
    }

    #[test]
    fn different_surfaces_need_a_tolerance() {
        // Two triangulations of the sphere: their curved surfaces differ by O(h³), so
        // new surface vertices lie slightly outside the old subdomains.
        let (old, new) = (base(), finer_sphere());
        let (os, ns) = (
            space(old, Subdomain::Particle, false),
            space(new, Subdomain::Particle, false),
        );
        let strict = TransferPlan::p1(old, &os, new, &ns, &TransferOptions::default());
        assert!(
            matches!(strict, Err(TransferError::PointNotFound { closest, tolerance, .. }) if closest > tolerance),
            "{strict:?}"
        );
        println!("{}", strict.unwrap_err());
        let loose = TransferOptions {
            relative_tolerance: 1e-3,
            ..TransferOptions::default()
        };
        let mut max_miss: f64 = 0.0;
        for s in Subdomain::ALL {
            let (os, ns) = (space(old, s, false), space(new, s, false));
            let plan = TransferPlan::p1(old, &os, new, &ns, &loose).unwrap();
            let out = plan.apply(&dof_values(old, &os, linear)).unwrap();
            let error = max_error(&out, &dof_values(new, &ns, linear));
            println!(
                "different surfaces, {s:?}: linear error {error:.2e}, {:?}",
                plan.report()
            );
            max_miss = max_miss.max(plan.report().max_miss);
            // Affine evaluation extrapolates linear fields exactly.
            assert!(error < 1e-12, "{s:?}: {error:e}");
        }
        assert!(max_miss > 1e-6 && max_miss < 5e-3, "{max_miss:e}");
    }

    #[test]
    fn fields_of_a_deformed_mesh_follow_the_remesh() {
        // A smooth shear of the particle and its surroundings that leaves the box
        // faces in place; then a remesh around the sheared surface.
        let old = mapped(base(), shear(0.3, 1.05, 1.95));
        let health = mesh_health(&old);
        println!("deformed: {health:?}");
        assert!(health.min_radius_ratio > 0.0 && health.min_relative_det_j > 0.0);
        let new = remesh(&old, &Gmsh::default(), &base_sizes(), 0.05)
            .unwrap()
            .mesh;
        for s in Subdomain::ALL {
            let (os, ns) = (space(&old, s, false), space(&new, s, false));
            let out = transfer_p1(&old, &os, &dof_values(&old, &os, linear), &new, &ns).unwrap();
            let error = max_error(&out, &dof_values(&new, &ns, linear));
            println!("deformed → remeshed, {s:?}: linear error {error:.2e}");
            assert!(error < 1e-12, "{s:?}: {error:e}");
        }
        let at = |mesh: &QuadraticMesh| -> Vec<[f64; 3]> {
            (0..mesh.num_nodes() as u32)
                .map(|n| linear(mesh.node(n)))
                .collect()
        };
        let out = transfer_p2_vector(&old, &at(&old), &new).unwrap();
        assert!(max_error(&out, &at(&new)) < 1e-12);
    }

    #[test]
    fn points_on_periodic_faces_and_the_surface_are_located() {
        let mesh = base();
        let tol = 1e-8 * 5.0;
        let all = CellLocator::new(mesh, None, tol);
        let matrix = CellLocator::new(mesh, Some(Subdomain::Matrix), tol);
        let particle = CellLocator::new(mesh, Some(Subdomain::Particle), tol);
        let back =
            |loc: &Location| map_point(&mesh.cell_geometry(loc.cell as usize), &p2_values(loc.xi));
        let mut seen = std::collections::HashSet::new();
        let mut worst: f64 = 0.0;
        for face in mesh.linear.tagged_faces() {
            let x = face.vertices.map(|v| mesh.node(v));
            if face.tag == FaceTag::Interface {
                // Points on the curved six-node triangle.
                let nodes = mesh.face_nodes(&face).map(|n| mesh.node(n));
                for (s, t) in [(1.0 / 3.0, 1.0 / 3.0), (0.2, 0.5)] {
                    let (v, _, _) = p2_triangle(s, t);
                    let mut p = [0.0; 3];
                    for k in 0..6 {
                        for a in 0..3 {
                            p[a] += v[k] * nodes[k][a];
                        }
                    }
                    let inside = particle.locate(p).unwrap();
                    assert_eq!(inside.cell, face.cell);
                    for loc in [inside, matrix.locate(p).unwrap(), all.locate(p).unwrap()] {
                        assert!(loc.miss <= tol);
                        worst = worst.max(norm(sub(back(&loc), p)));
                    }
                }
            } else {
                for w in [[1.0 / 3.0; 3], [0.6, 0.3, 0.1]] {
                    let p = [0, 1, 2].map(|a| w[0] * x[0][a] + w[1] * x[1][a] + w[2] * x[2][a]);
                    for loc in [matrix.locate(p).unwrap(), all.locate(p).unwrap()] {
                        assert!(loc.miss <= tol);
                        worst = worst.max(norm(sub(back(&loc), p)));
                    }
                    assert!(particle.locate(p).is_err());
                }
            }
            seen.insert(format!("{:?}", face.tag));
        }
        println!("faces located, largest |x(ξ) − p| = {worst:.2e}");
        assert_eq!(seen.len(), 7);
        assert!(worst < 1e-12);
        // A point one period beyond the box in x and z is wrapped into it.
        let d = mesh.linear.domain;
        let q = [d.min()[0] + 0.15, 0.3, d.max()[2] - 0.2];
        let loc = matrix
            .locate([q[0] + d.length_x, q[1], q[2] - 2.0 * d.length_z])
            .unwrap();
        assert!(norm(sub(loc.point, q)) < 1e-12 && norm(sub(back(&loc), q)) < 1e-12);
        // Outside the walls, or in the other subdomain: not found.
        assert!(
            matches!(all.locate([0.0, 2.5, 0.0]), Err(LocateError { closest, .. }) if closest.is_infinite())
        );
        assert!(matrix.locate(CENTRE).is_err());
        assert!(particle.locate(CENTRE).is_ok());
    }

    #[test]
    fn errors_are_typed() {
        let mesh = base();
        let (m, p) = (
            space(mesh, Subdomain::Matrix, true),
            space(mesh, Subdomain::Particle, true),
        );
        assert!(matches!(
            TransferPlan::p1(mesh, &m, mesh, &p, &TransferOptions::default()),
            Err(TransferError::SubdomainMismatch { .. })
        ));
        assert!(matches!(
            transfer_p1(mesh, &m, &[[0.0; 2]; 3], mesh, &m),
            Err(TransferError::LengthMismatch { expected, found: 3, .. }) if expected == m.num_dofs()
        ));
        assert!(matches!(
            transfer_p2_vector(mesh, &[[0.0; 3]; 3], mesh),
            Err(TransferError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn projection_onto_the_reference_tetrahedron() {
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-15);
        assert_eq!(project_to_reference([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]);
        assert!(close(
            project_to_reference([-0.1, 0.2, 0.3]),
            [0.0, 0.2, 0.3]
        ));
        assert!(close(project_to_reference([1.0, 1.0, 1.0]), [1.0 / 3.0; 3]));
        assert!(close(
            project_to_reference([2.0, 0.0, -1.0]),
            [1.0, 0.0, 0.0]
        ));
        assert!(close(
            project_to_reference([0.6, 0.6, -1.0]),
            [0.5, 0.5, 0.0]
        ));
        // The projection is the closest point: no sampled point of the tetrahedron is closer.
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let xi = [0, 1, 2].map(|_| 3.0 * rand() - 1.0);
            let p = project_to_reference(xi);
            assert!(p.iter().all(|&v| v >= 0.0) && p.iter().sum::<f64>() <= 1.0 + 1e-15);
            let d = norm(sub(xi, p));
            for _ in 0..50 {
                let mut q = [rand(), rand(), rand()];
                if q.iter().sum::<f64>() > 1.0 {
                    q = q.map(|v| v / 3.0);
                }
                assert!(norm(sub(xi, q)) >= d - 1e-14);
            }
        }
    }
}

/// Timing at the default mesh sizes (run with `--ignored --nocapture`).
#[cfg(test)]
mod timing {
    use super::*;
    use crate::ale::remesh::fixtures::{space, sphere_mesh};
    use crate::ale::remesh::{mesh_health, remesh};
    use crate::mesh::gmsh::Gmsh;
    use crate::mesh::mesher::MeshSizes;
    use std::time::Instant;

    #[test]
    #[ignore = "timing only: prints the cost of remesh and transfer at the default sizes"]
    fn remesh_and_transfer_at_default_sizes() {
        let sizes = MeshSizes::default();
        let start = Instant::now();
        let old = sphere_mesh(sizes.at_particle, &sizes);
        println!(
            "mesh: {} cells, {:.2} s",
            old.num_cells(),
            start.elapsed().as_secs_f64()
        );
        let start = Instant::now();
        let health = mesh_health(&old);
        println!(
            "health: {:.1} ms, {health:?}",
            start.elapsed().as_secs_f64() * 1e3
        );
        let start = Instant::now();
        // Other far-field sizes: gmsh would reproduce the same mesh for the same sizes.
        let other = MeshSizes {
            far: 0.5,
            grading_distance: 1.5,
            ..sizes
        };
        let new = remesh(&old, &Gmsh::default(), &other, 0.05).unwrap().mesh;
        println!(
            "remesh: {} cells, {:.2} s",
            new.num_cells(),
            start.elapsed().as_secs_f64()
        );
        for s in Subdomain::ALL {
            let (os, ns) = (space(&old, s, true), space(&new, s, true));
            let start = Instant::now();
            let plan = TransferPlan::p1(&old, &os, &new, &ns, &TransferOptions::default()).unwrap();
            println!(
                "P1 {s:?}: {} dofs, {:.1} ms, {:?}",
                ns.num_dofs(),
                start.elapsed().as_secs_f64() * 1e3,
                plan.report()
            );
        }
        let start = Instant::now();
        let plan = TransferPlan::p2(&old, &new, &TransferOptions::default()).unwrap();
        println!(
            "P2: {} nodes, {:.1} ms, {:?}",
            new.num_nodes(),
            start.elapsed().as_secs_f64() * 1e3,
            plan.report()
        );
    }
}
