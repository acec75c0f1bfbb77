//! A diagnostic of the remesh trace (`SOFTBEAD_TRACE_REMESH`): which nodes of
//! a curved cell fold it in the step's motion.

use crate::ale::motion::{MeshMotion, MeshVelocity};
use crate::mesh::{Point, QuadraticMesh};

/// Diagnostic (with `SOFTBEAD_TRACE_REMESH`): how each of the ten nodes of the
/// curved cell `c` changes its `det J` ratio when it alone takes the step from
/// `mesh` to `moved`, with each edge node's sagitta and its move relative to its
/// vertices' mean, as a fraction of its chord.
pub(super) fn trace_fold(
    mesh: &QuadraticMesh,
    moved: &QuadraticMesh,
    velocity: &MeshVelocity,
    motion: &MeshMotion,
    c: usize,
    dt: f64,
) {
    use crate::mesh::{norm, sub, TET_EDGES};
    let samples = crate::ale::jacobian::JacobianSamples::new();
    let (before, after) = (mesh.cell_geometry(c), moved.cell_geometry(c));
    let nodes = mesh.cell_nodes[c];
    let on_surface = |n: u32| motion.surface_nodes().binary_search(&n).is_ok();
    let mid = |a: Point, b: Point| -> Point { std::array::from_fn(|i| 0.5 * (a[i] + b[i])) };
    let centre = mid(mid(before[0], before[1]), mid(before[2], before[3]));
    let det_j = samples.relative_det_j(&before);
    log::info!(
        "fold trace: cell {c} at {centre:.3?}, radius ratio {:.3}, det J ratio {det_j:.3} -> {:.3}, {} surface vertices",
        crate::mesh::quality::cell_quality(mesh.linear.cell_points(c)).radius_ratio,
        samples.relative_det_j(&after),
        nodes[..4].iter().filter(|&&n| on_surface(n)).count(),
    );
    for k in 0..10 {
        let mut x = before;
        x[k] = after[k];
        let change = samples.relative_det_j(&x) - det_j;
        let v = velocity.nodes[nodes[k] as usize];
        let edge = if k >= 4 {
            let [a, b] = TET_EDGES[k - 4];
            let vm = mid(
                velocity.nodes[nodes[a] as usize],
                velocity.nodes[nodes[b] as usize],
            );
            let chord = norm(sub(before[a], before[b]));
            format!(
                ", edge {a}{b}: chord {chord:.3}, sagitta/chord {:.3}, relative move/chord {:.4}",
                norm(sub(before[k], mid(before[a], before[b]))) / chord,
                dt * norm(sub(v, vm)) / chord
            )
        } else {
            String::new()
        };
        log::info!(
            "  node {k}{}: moves {:.4}, det J ratio {change:+.3}{edge}",
            if on_surface(nodes[k]) {
                " (surface)"
            } else {
                ""
            },
            dt * norm(sub(v, velocity.box_velocity)),
        );
    }
}
