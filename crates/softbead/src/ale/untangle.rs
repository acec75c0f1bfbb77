//! Untangling a fresh mesh against the kept curved surface by moving interior
//! vertices only.
//!
//! A remesh keeps the particle surface exactly, curved edge nodes included; the
//! new volume mesh may put a cell whose fourth vertex lies close to a curved
//! surface face, and the face's bulge then folds the quadratic map
//! (`min det J / mean det J ≤ 0`). The particle's geometry is not at fault, the
//! placement of the interior vertex is: so the vertex is pushed away from the
//! cell's other three vertices (along `x_v − centroid`, by a half, quarter or eighth
//! of that distance) and the move is kept only if
//! - the folded cell's relative Jacobian grows,
//! - no other cell around the vertex falls below the repair threshold (or below
//!   its own earlier value, if it was already there) or below the straight-cell
//!   quality `min_quality`.
//!
//! Interior edges stay straight (their nodes follow to the new midpoints).
//! Vertices on the particle surface and on the box faces (walls and periodic
//! faces, whose triangulations must keep matching) never move, so the surface,
//! its volume and the periodic structure are unchanged.

use super::jacobian::JacobianSamples;
use crate::mesh::quality::cell_quality;
use crate::mesh::{norm, sub, Point, QuadraticMesh, TET_EDGES};

/// Fractions of the distance from the other three vertices tried per move.
const STEPS: [f64; 3] = [0.5, 0.25, 0.125];

/// Passes over the folded cells.
const PASSES: usize = 8;

/// Moves interior vertices of `mesh` (vertices from `first_movable` on that are
/// not on the box) to lift cells with relative Jacobian below `threshold`.
/// Returns the number of moves made.
pub(crate) fn relocate_interior_vertices(
    mesh: &mut QuadraticMesh,
    first_movable: usize,
    threshold: f64,
    min_quality: f64,
) -> usize {
    let samples = JacobianSamples::new();
    let nv = mesh.num_vertices();
    let mut cells_of: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (c, cell) in mesh.linear.cells.iter().enumerate() {
        for &v in cell {
            cells_of[v as usize].push(c);
        }
    }
    let (lo, hi) = (mesh.linear.domain.min(), mesh.linear.domain.max());
    let tol = mesh.linear.domain.tolerance();
    let on_box =
        |p: Point| (0..3).any(|a| (p[a] - lo[a]).abs() < tol || (p[a] - hi[a]).abs() < tol);
    let relative = |mesh: &QuadraticMesh, c: usize| {
        if mesh.is_affine(c) {
            1.0
        } else {
            samples.relative_det_j(&mesh.cell_geometry(c))
        }
    };
    let mut moves = 0;
    for _ in 0..PASSES {
        let folded: Vec<usize> = (0..mesh.num_cells())
            .filter(|&c| relative(mesh, c) < threshold)
            .collect();
        if folded.is_empty() {
            break;
        }
        let mut moved_any = false;
        for c in folded {
            for &v in &mesh.linear.cells[c].clone() {
                let before = relative(mesh, c);
                if before >= threshold {
                    break;
                }
                let v = v as usize;
                if v < first_movable || on_box(mesh.linear.vertices[v]) {
                    continue;
                }
                if try_move(mesh, v, c, &cells_of[v], &relative, threshold, min_quality) {
                    moves += 1;
                    moved_any = true;
                }
            }
        }
        if !moved_any {
            break;
        }
    }
    moves
}

/// Tries the steps of one move of vertex `v` for the folded cell `c`; keeps the
/// first acceptable one.
fn try_move(
    mesh: &mut QuadraticMesh,
    v: usize,
    c: usize,
    around: &[usize],
    relative: &impl Fn(&QuadraticMesh, usize) -> f64,
    threshold: f64,
    min_quality: f64,
) -> bool {
    let old = mesh.linear.vertices[v];
    let others: Vec<Point> = mesh.linear.cells[c]
        .iter()
        .filter(|&&w| w as usize != v)
        .map(|&w| mesh.linear.vertices[w as usize])
        .collect();
    let centre: Point = std::array::from_fn(|a| others.iter().map(|p| p[a]).sum::<f64>() / 3.0);
    let away = sub(old, centre);
    let distance = norm(away);
    if distance == 0.0 {
        return false;
    }
    let before: Vec<f64> = around.iter().map(|&k| relative(mesh, k)).collect();
    let folded_before = relative(mesh, c);
    for step in STEPS {
        let new: Point = std::array::from_fn(|a| old[a] + step * away[a]);
        place(mesh, v, new, around);
        let acceptable = around.iter().zip(&before).all(|(&k, &b)| {
            let r = relative(mesh, k);
            let straight = cell_quality(mesh.linear.cell_points(k)).radius_ratio;
            let jacobian_ok = if k == c {
                r > folded_before
            } else {
                r >= threshold.min(b)
            };
            jacobian_ok && straight >= min_quality
        });
        if acceptable {
            return true;
        }
    }
    place(mesh, v, old, around);
    false
}

/// Puts vertex `v` at `x` and the nodes of its (straight) edges at their midpoints.
fn place(mesh: &mut QuadraticMesh, v: usize, x: Point, around: &[usize]) {
    mesh.linear.vertices[v] = x;
    for &k in around {
        let cell = mesh.linear.cells[k];
        for (e, [a, b]) in TET_EDGES.iter().enumerate() {
            if cell[*a] as usize == v || cell[*b] as usize == v {
                let (pa, pb) = (
                    mesh.linear.vertices[cell[*a] as usize],
                    mesh.linear.vertices[cell[*b] as usize],
                );
                let node = mesh.cell_nodes[k][4 + e];
                *mesh.node_mut(node) = std::array::from_fn(|d| 0.5 * (pa[d] + pb[d]));
            }
        }
    }
}
