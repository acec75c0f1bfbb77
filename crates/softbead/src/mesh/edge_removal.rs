//! Topological improvement of the cells that span four particle-surface vertices.
//!
//! Under a convex particle surface a Delaunay mesher may join two neighbouring
//! surface triangles `abc`, `acd` by the tetrahedron `abcd`: its fourth edge `bd`
//! is a chord through the particle, and the cell is as thin as the surface's sag
//! between the two triangles (a sliver where they are nearly coplanar). Such a cell
//! folds as soon as a curved surface edge moves a fraction of its chord. **Edge
//! removal** (Shewchuk, "Two discrete optimization algorithms for the topological
//! improvement of tetrahedral meshes", 2002) deletes the chord: the `k` cells
//! around an edge `bd` are `b d r_i r_{i+1}` for its ring of vertices
//! `r_0 … r_{k−1}`; they are replaced by the cells `b t` and `d t` over the
//! triangles `t` of a triangulation of the ring polygon. The triangulation that
//! maximises the smallest radius ratio of the new cells is found by dynamic
//! programming over the polygon's sub-chains (Klincsek's algorithm),
//!
//! `Q(i, j) = max_{i<m<j} min(Q(i, m), Q(m, j), ρ(r_i r_m r_j d), ρ(r_j r_m r_i b))`,
//!
//! with `Q(i, i+1) = ∞`. The ring triangle on `ac` keeps the surface triangles
//! `abc` and `acd` as faces of the new cells, whose other vertex is now off the
//! surface. A removal is made only if every new cell is positively oriented, their
//! volumes add up to the old cells' (no overlap), and the smallest radius ratio
//! improves. No vertex moves and none is added, so the surface, the box faces and
//! the vertex numbering are unchanged.

use super::quality::cell_quality;
use super::{signed_volume, Subdomain, TetMesh, TET_EDGES};
use std::collections::{HashMap, HashSet};

/// Largest ring handled (edges with more cells around them are left alone).
const MAX_RING: usize = 8;
/// Passes over the mesh (a removal can expose another candidate).
const PASSES: usize = 3;

/// What [`remove_spanning_edges`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgeRemovalReport {
    /// Cells with four surface vertices before.
    pub spanning_before: usize,
    /// Cells with four surface vertices after.
    pub spanning_after: usize,
    /// Edges removed.
    pub removed: usize,
    /// Smallest radius ratio of a spanning cell before (1 if none).
    pub worst_before: f64,
    /// Smallest radius ratio of a spanning cell after (1 if none).
    pub worst_after: f64,
}

/// Removes, where that improves the cells, the edges between particle-surface
/// vertices that are not edges of the surface and belong to a cell whose four
/// vertices are all surface vertices. Surface vertices are `0..num_surface`;
/// `surface_edges` holds the surface's edges as sorted pairs.
pub fn remove_spanning_edges(
    mesh: &mut TetMesh,
    num_surface: usize,
    surface_edges: &HashSet<[u32; 2]>,
) -> EdgeRemovalReport {
    let on_surface = |v: u32| (v as usize) < num_surface;
    let spanning = |mesh: &TetMesh| -> (usize, f64) {
        mesh.cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.iter().all(|&v| on_surface(v)))
            .fold((0, 1.0f64), |(n, worst), (i, _)| {
                (
                    n + 1,
                    worst.min(cell_quality(mesh.cell_points(i)).radius_ratio),
                )
            })
    };
    let (spanning_before, worst_before) = spanning(mesh);
    let mut removed = 0;
    for _ in 0..PASSES {
        let mut cells_of_vertex: HashMap<u32, Vec<usize>> = HashMap::new();
        for (c, cell) in mesh.cells.iter().enumerate() {
            for &v in cell {
                if on_surface(v) {
                    cells_of_vertex.entry(v).or_default().push(c);
                }
            }
        }
        let mut candidates: Vec<[u32; 2]> = mesh
            .cells
            .iter()
            .filter(|c| c.iter().all(|&v| on_surface(v)))
            .flat_map(|c| TET_EDGES.map(|[i, j]| sorted([c[i], c[j]])))
            .filter(|e| !surface_edges.contains(e))
            .collect();
        candidates.sort_unstable();
        candidates.dedup();
        let mut dead = vec![false; mesh.cells.len()];
        let mut added: Vec<([u32; 4], Subdomain)> = Vec::new();
        let mut removed_this_pass = 0;
        for [b, d] in candidates {
            let around: Vec<usize> = cells_of_vertex[&b]
                .iter()
                .copied()
                .filter(|&c| mesh.cells[c].contains(&d))
                .collect();
            if around.iter().any(|&c| dead[c]) {
                continue;
            }
            if let Some(new_cells) = removal(mesh, b, d, &around) {
                let subdomain = mesh.cell_subdomain[around[0]];
                for &c in &around {
                    dead[c] = true;
                }
                added.extend(new_cells.into_iter().map(|c| (c, subdomain)));
                removed_this_pass += 1;
            }
        }
        if removed_this_pass == 0 {
            break;
        }
        removed += removed_this_pass;
        let mut cells = Vec::with_capacity(mesh.cells.len() + added.len());
        let mut subdomains = Vec::with_capacity(cells.capacity());
        for (c, &cell) in mesh.cells.iter().enumerate() {
            if !dead[c] {
                cells.push(cell);
                subdomains.push(mesh.cell_subdomain[c]);
            }
        }
        for (cell, s) in added {
            cells.push(cell);
            subdomains.push(s);
        }
        mesh.cells = cells;
        mesh.cell_subdomain = subdomains;
    }
    let (spanning_after, worst_after) = spanning(mesh);
    EdgeRemovalReport {
        spanning_before,
        spanning_after,
        removed,
        worst_before,
        worst_after,
    }
}

fn sorted([a, b]: [u32; 2]) -> [u32; 2] {
    if a < b {
        [a, b]
    } else {
        [b, a]
    }
}

/// The cells replacing `around` (the cells containing edge `bd`) without the edge,
/// if the removal is valid and improves the smallest radius ratio.
fn removal(mesh: &TetMesh, b: u32, d: u32, around: &[usize]) -> Option<Vec<[u32; 4]>> {
    let k = around.len();
    if !(3..=MAX_RING).contains(&k) {
        return None;
    }
    let subdomain = mesh.cell_subdomain[around[0]];
    if around.iter().any(|&c| mesh.cell_subdomain[c] != subdomain) {
        return None;
    }
    let x = |v: u32| mesh.vertices[v as usize];
    // Each cell gives an oriented ring edge (r, s) with b d r s positive.
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &c in around {
        let cell = mesh.cells[c];
        let others: Vec<u32> = cell.iter().copied().filter(|&v| v != b && v != d).collect();
        let (r, s) = (others[0], others[1]);
        let (r, s) = if signed_volume(x(b), x(d), x(r), x(s)) > 0.0 {
            (r, s)
        } else {
            (s, r)
        };
        if next.insert(r, s).is_some() {
            return None;
        }
    }
    // Walk the ring; it must close after k steps (else `bd` is on a boundary).
    let start = *next.keys().min()?;
    let mut ring = vec![start];
    let mut v = start;
    for _ in 1..k {
        v = *next.get(&v)?;
        ring.push(v);
    }
    if next.get(&v) != Some(&start) || ring.iter().collect::<HashSet<_>>().len() != k {
        return None;
    }
    let old_volume: f64 = around
        .iter()
        .map(|&c| {
            let p = mesh.cell_points(c);
            signed_volume(p[0], p[1], p[2], p[3])
        })
        .sum();
    let old_worst = around
        .iter()
        .map(|&c| cell_quality(mesh.cell_points(c)).radius_ratio)
        .fold(f64::INFINITY, f64::min);
    // With b d r_i r_{i+1} positive, the cells over a ring triangle (r_i, r_m, r_j),
    // i < m < j, are r_i r_m r_j d and r_j r_m r_i b (both positive when valid).
    let pair = |i: usize, m: usize, j: usize| -> ([[u32; 4]; 2], f64) {
        let (ri, rm, rj) = (ring[i], ring[m], ring[j]);
        let cells = [[ri, rm, rj, d], [rj, rm, ri, b]];
        let q = cells
            .iter()
            .map(|c| cell_quality(c.map(x)).radius_ratio)
            .fold(f64::INFINITY, f64::min);
        (cells, q)
    };
    // Q[i][j] and the best split m of the chain r_i … r_j.
    let mut best = vec![vec![f64::INFINITY; k]; k];
    let mut split = vec![vec![usize::MAX; k]; k];
    for len in 2..k {
        for i in 0..k - len {
            let j = i + len;
            let mut q_best = f64::NEG_INFINITY;
            for m in i + 1..j {
                let q = best[i][m].min(best[m][j]).min(pair(i, m, j).1);
                if q > q_best {
                    q_best = q;
                    split[i][j] = m;
                }
            }
            best[i][j] = q_best;
        }
    }
    if !(best[0][k - 1] > old_worst && best[0][k - 1] > 0.0) {
        return None;
    }
    let mut cells = Vec::with_capacity(2 * (k - 2));
    let mut stack = vec![(0, k - 1)];
    while let Some((i, j)) = stack.pop() {
        if j - i < 2 {
            continue;
        }
        let m = split[i][j];
        cells.extend(pair(i, m, j).0);
        stack.push((i, m));
        stack.push((m, j));
    }
    let new_volume: f64 = cells
        .iter()
        .map(|c| {
            let p = c.map(x);
            signed_volume(p[0], p[1], p[2], p[3])
        })
        .sum();
    if (new_volume - old_volume).abs() > 1e-9 * old_volume.abs() {
        return None;
    }
    Some(cells)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::gmsh::{Gmsh, VolumeAlgorithm};
    use crate::mesh::mesher::{verify_mesh, MeshSizes, Mesher};
    use crate::mesh::surface::SurfaceMesh;
    use crate::mesh::BoxDomain;

    fn total_volume(m: &TetMesh) -> f64 {
        (0..m.num_cells())
            .map(|c| {
                let p = m.cell_points(c);
                signed_volume(p[0], p[1], p[2], p[3])
            })
            .sum()
    }

    /// gmsh's (classic Delaunay) mesh around a strongly flattened ellipsoid (semi-axes
    /// 1.6, 0.5, 1.0, tilted in the flow–gradient plane, like a particle at Ca 0.5)
    /// has cells over pairs of surface triangles; removing their chords leaves a
    /// valid mesh of the same box and particle volumes with fewer such cells (14 → 3
    /// here with gmsh 4.8; the three left have rings that no triangulation of
    /// positive cells fills). gmsh's HXT makes none here.
    #[test]
    fn a_flattened_particle_mesh_loses_spanning_cells_and_stays_valid() {
        let mut surface = SurfaceMesh::sphere([0.0; 3], 1.0, 0.22).unwrap();
        let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        surface.map_points(|p| {
            let (x, y, z) = (1.6 * p[0], 0.5 * p[1], 1.0 * p[2]);
            [c * x - s * y, s * x + c * y, z]
        });
        let domain = BoxDomain::new(6.0, 3.0, 4.0);
        let sizes = MeshSizes {
            at_particle: 0.35,
            far: 1.0,
            grading_distance: 2.0,
        };
        let hxt = Gmsh {
            volume_algorithm: VolumeAlgorithm::Hxt,
            ..Gmsh::default()
        };
        let hxt = hxt.mesh(&domain, &surface, &sizes).unwrap();
        let mut mesh = Gmsh::default().mesh(&domain, &surface, &sizes).unwrap();
        let particle_volume = |m: &TetMesh| -> f64 {
            (0..m.num_cells())
                .filter(|&c| m.cell_subdomain[c] == Subdomain::Particle)
                .map(|c| {
                    let p = m.cell_points(c);
                    signed_volume(p[0], p[1], p[2], p[3])
                })
                .sum()
        };
        let (box_before, particle_before) = (total_volume(&mesh), particle_volume(&mesh));
        let edges: HashSet<[u32; 2]> = surface.edges().into_iter().map(sorted).collect();
        let hxt_report = remove_spanning_edges(&mut hxt.clone(), surface.num_points(), &edges);
        let report = remove_spanning_edges(&mut mesh, surface.num_points(), &edges);
        println!("Delaunay: {report:?}\nHXT: {hxt_report:?}");
        assert!(hxt_report.spanning_before < report.spanning_before);
        assert!(
            report.spanning_before > 0 && report.removed > 0,
            "{report:?}"
        );
        assert!(report.spanning_after < report.spanning_before);
        assert!(report.worst_after >= report.worst_before);
        verify_mesh(&mesh, &surface).unwrap();
        assert!((total_volume(&mesh) / box_before - 1.0).abs() < 1e-12);
        assert!((particle_volume(&mesh) / particle_before - 1.0).abs() < 1e-12);
    }

    /// A flat sliver `abcd` (two nearly coplanar "surface" triangles abc, acd) with
    /// three cells around its chord `bd` through an apex `e` below: removing `bd`
    /// leaves the two cells abce, acde.
    #[test]
    fn the_chord_of_a_sliver_is_removed_and_the_volume_kept() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, -1.0, -0.02];
        let c = [2.0, 0.0, 0.0];
        let d = [1.0, 1.0, -0.02];
        let e = [1.0, 0.0, -1.0];
        let vertices = vec![a, b, c, d, e];
        let cells = vec![[0, 1, 2, 3], [0, 1, 3, 4], [1, 2, 3, 4]];
        let domain = BoxDomain::new(4.0, 4.0, 4.0);
        let mut mesh = TetMesh::new(domain, vertices, cells, vec![Subdomain::Particle; 3]);
        let before = total_volume(&mesh);
        let surface: HashSet<[u32; 2]> = [[0, 1], [1, 2], [0, 2], [0, 3], [2, 3]]
            .into_iter()
            .collect();
        let report = remove_spanning_edges(&mut mesh, 4, &surface);
        assert_eq!(report.removed, 1, "{report:?}");
        assert_eq!(report.spanning_after, 0);
        assert_eq!(mesh.num_cells(), 2);
        assert!((total_volume(&mesh) - before).abs() < 1e-14);
        for c in 0..mesh.num_cells() {
            assert!(mesh.cells[c].contains(&4), "{:?}", mesh.cells[c]);
            assert!(cell_quality(mesh.cell_points(c)).radius_ratio > 0.3);
        }
    }
}
