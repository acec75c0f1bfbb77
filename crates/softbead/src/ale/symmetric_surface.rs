//! The particle surface improved for a remesh that keeps the point symmetry.
//!
//! On a mesh that the inversion `P: x ↦ 2c − x` about the box centre maps onto
//! itself, a mid-plane particle's surface stays symmetric to round-off
//! ([`crate::mesh::inversion`]). [`super::surface_remesh`] improves a surface by
//! greedy local operations, whose order follows the vertex numbering, so the
//! surface it returns is not symmetric. Here it works on one half instead, and the
//! other half is its image:
//!
//! 1. the vertices are paired with their images (within `10⁻⁴ h`: the
//!    solvers' tolerances leave a symmetric run's surface symmetric to about
//!    `10⁻⁶ h`) and the surface is made exactly symmetric;
//! 2. the cut plane `x = c_x`: a vertex whose crossing edges it would cut within
//!    a quarter of their length from it is moved onto the plane (the closest point
//!    of the surface to its projection, then `x = c_x` exactly; two neighbours
//!    only if their edge separates triangles on either side), and every edge
//!    still crossing it is split exactly at the crossing
//!    point ([`CurvedSurface::split_edge_at`]); the cut curve is then a closed
//!    loop of surface edges in the plane, mapped onto itself by `P`;
//! 3. the half `x ≥ c_x` is improved with the cut curve's vertices locked
//!    ([`CurvedSurface::remesh_part`]);
//! 4. the whole surface is that half and its image; the enclosed volume is
//!    restored by a normal shift of every node off the cut curve, and the
//!    symmetry made exact again.
//!
//! Every step but the moves onto the plane keeps the quadratic surface exactly;
//! those move a vertex along the surface by at most a quarter of an edge.

use super::surface_remesh::{CurvedSurface, ReferenceSurface, SurfaceRemeshReport};
use crate::analysis::shape::enclosed_volume;
use crate::mesh::inversion::Inversion;
use crate::mesh::symmetric_remesh::half_and_cut;
use crate::mesh::{norm, sub, Point};
use std::collections::{HashMap, HashSet};

/// Pairing tolerance, relative to the target size.
const PAIR_TOLERANCE: f64 = 1e-4;
/// A vertex is moved onto the cut plane if the plane cuts one of its edges within
/// this fraction of the edge's length from it.
const SNAP_FRACTION: f64 = 0.25;

/// Why the surface cannot be made symmetric.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the particle surface cannot be remeshed point-symmetrically: {0}")]
pub struct SymmetricSurfaceError(pub String);

fn fail<T>(reason: impl Into<String>) -> Result<T, SymmetricSurfaceError> {
    Err(SymmetricSurfaceError(reason.into()))
}

fn key(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

/// The surface `curved`, improved towards edge length `h` as in
/// [`CurvedSurface::remesh`] but symmetric under `inversion` (module docs), with
/// what was done. Fails if `curved` is not symmetric or the cut is degenerate.
pub fn remesh_symmetric(
    curved: &CurvedSurface,
    inversion: &Inversion,
    h: f64,
) -> Result<(CurvedSurface, SurfaceRemeshReport), SymmetricSurfaceError> {
    let tolerance = PAIR_TOLERANCE * h;
    let mut s = curved.clone();
    let image = symmetrize(&mut s, inversion, tolerance)?;
    let volume = enclosed_volume(&s.six_node());
    let cx = inversion.centre[0];
    let mut report = SurfaceRemeshReport {
        moves: snap_to_plane(&mut s, &image, inversion, h),
        ..SurfaceRemeshReport::default()
    };
    // The snap set each moved edge node's image from its own side; pairing
    // again makes the smaller edge of each pair the master, as everywhere else.
    let image = symmetrize(&mut s, inversion, tolerance)?;
    report.splits += split_at_plane(&mut s, &image, inversion)?;
    symmetrize(&mut s, inversion, tolerance)?;
    let (mut half, locked) = half_surface(&s, cx)?;
    let part = half.remesh_part(&s, h, &locked);
    report.splits += part.splits;
    report.collapses += part.collapses;
    report.flips += part.flips;
    report.moves += part.moves;
    report.max_shift = part.max_shift;
    if let Some(p) = half
        .triangles
        .iter()
        .flatten()
        .map(|&v| half.points[v as usize])
        .find(|p| p[0] < cx)
    {
        return fail(format!(
            "the improved half has a vertex at {p:?} across the cut"
        ));
    }
    let mut whole = mirror(&half, &locked, inversion, tolerance)?;
    let on_plane: Vec<bool> = whole.points.iter().map(|p| p[0] == cx).collect();
    report.volume_change = enclosed_volume(&whole.six_node()) / volume - 1.0;
    whole.restore_volume_fixing(volume, &on_plane);
    symmetrize(&mut whole, inversion, tolerance)?;
    whole
        .flat()
        .check_closed_outward()
        .map_err(|e| SymmetricSurfaceError(format!("the mirrored surface is not closed: {e}")))?;
    Ok((whole, report))
}

/// Pairs the vertices of `s` with their images and makes the surface exactly
/// symmetric (the smaller index of each pair is kept, its partner set to its
/// image); returns the image of each vertex.
fn symmetrize(
    s: &mut CurvedSurface,
    inversion: &Inversion,
    tolerance: f64,
) -> Result<Vec<u32>, SymmetricSurfaceError> {
    let image = inversion
        .images(&s.points, tolerance)
        .map_err(|e| SymmetricSurfaceError(e.to_string()))?;
    if let Some(v) = (0..image.len()).find(|&v| image[v] as usize == v) {
        return fail(format!("vertex {v} is its own image"));
    }
    let sorted = |mut t: [u32; 3]| {
        t.sort_unstable();
        t
    };
    let triangles: HashSet<[u32; 3]> = s.triangles.iter().map(|&t| sorted(t)).collect();
    if let Some(t) = s
        .triangles
        .iter()
        .find(|t| !triangles.contains(&sorted(t.map(|v| image[v as usize]))))
    {
        return fail(format!("the image of triangle {t:?} is not a triangle"));
    }
    for v in 0..image.len() {
        let w = image[v] as usize;
        if v < w {
            s.points[w] = inversion.apply(s.points[v]);
        }
    }
    let edges: Vec<[u32; 2]> = s.edge_nodes.keys().copied().collect();
    for e in edges {
        let f = key(image[e[0] as usize], image[e[1] as usize]);
        if e < f {
            let Some(&node) = s.edge_nodes.get(&e) else {
                continue;
            };
            match s.edge_nodes.get_mut(&f) {
                Some(q) if norm(sub(*q, inversion.apply(node))) <= 2.0 * tolerance => {
                    *q = inversion.apply(node);
                }
                _ => return fail(format!("the node of edge {e:?} has no image")),
            }
        }
    }
    Ok(image)
}

/// The vertices joined to each vertex by an edge.
fn neighbours(s: &CurvedSurface) -> Vec<Vec<u32>> {
    let mut n = vec![Vec::new(); s.points.len()];
    for t in &s.triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            n[a as usize].push(b);
            n[b as usize].push(a);
        }
    }
    for list in &mut n {
        list.sort_unstable();
        list.dedup();
    }
    n
}

/// Moves the vertices close to the cut plane onto it (module docs), each with its
/// image; returns how many were moved.
/// `image` is each vertex's image, `s` exactly symmetric.
fn snap_to_plane(s: &mut CurvedSurface, image: &[u32], inversion: &Inversion, h: f64) -> usize {
    let cx = inversion.centre[0];
    let reference = ReferenceSurface::new(s.six_node(), h);
    let near = neighbours(s);
    let side = |p: Point| p[0] - cx;
    let mut candidates: Vec<(f64, u32)> = (0..s.points.len())
        .filter_map(|v| {
            let d = side(s.points[v]);
            near[v]
                .iter()
                .filter(|&&w| side(s.points[w as usize]) * d < 0.0)
                .map(|&w| d.abs() / (s.points[v][0] - s.points[w as usize][0]).abs())
                .fold(None, |m: Option<f64>, f| Some(m.map_or(f, |m| m.min(f))))
                .filter(|&f| f < SNAP_FRACTION)
                .map(|f| (f, v as u32))
        })
        .collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut on_plane: Vec<bool> = s.points.iter().map(|&p| side(p) == 0.0).collect();
    let mut moved = 0;
    for (_, v) in candidates {
        let w = image[v as usize];
        if v > w || on_plane[v as usize] {
            continue;
        }
        // A snapped neighbour `u` makes `(u, v)` an edge in the plane: it must
        // be an edge of the cut, between triangles on either side.
        let across = |u: u32| {
            let mut thirds = s.triangles.iter().filter_map(|t| {
                (t.contains(&u) && t.contains(&v))
                    .then(|| t.iter().copied().find(|&x| x != u && x != v))
                    .flatten()
            });
            match (thirds.next(), thirds.next()) {
                (Some(c), Some(d)) => side(s.points[c as usize]) * side(s.points[d as usize]) < 0.0,
                _ => false,
            }
        };
        if near[v as usize]
            .iter()
            .any(|&u| on_plane[u as usize] && !across(u))
        {
            continue;
        }
        let p = s.points[v as usize];
        let mut q = [cx, p[1], p[2]];
        for _ in 0..4 {
            q = reference.closest_point(q);
            q[0] = cx;
        }
        s.points[v as usize] = q;
        s.points[w as usize] = inversion.apply(q);
        for &u in &near[v as usize] {
            let pu = s.points[u as usize];
            let mid: Point = std::array::from_fn(|k| 0.5 * (q[k] + pu[k]));
            let node = reference.closest_point(mid);
            s.edge_nodes.insert(key(v, u), node);
            let (iv, iu) = (w, image[u as usize]);
            s.edge_nodes.insert(key(iv, iu), inversion.apply(node));
        }
        on_plane[v as usize] = true;
        on_plane[w as usize] = true;
        moved += 2;
    }
    moved
}

/// Splits every edge that crosses the cut plane at the crossing (module docs);
/// returns how many were split.
/// `image` is each vertex's image; the new vertices are symmetric to round-off
/// (the caller makes them exactly so).
fn split_at_plane(
    s: &mut CurvedSurface,
    image: &[u32],
    inversion: &Inversion,
) -> Result<usize, SymmetricSurfaceError> {
    let cx = inversion.centre[0];
    let mut crossing: Vec<[u32; 2]> = s
        .edge_nodes
        .keys()
        .filter(|e| (s.points[e[0] as usize][0] - cx) * (s.points[e[1] as usize][0] - cx) < 0.0)
        .copied()
        .collect();
    crossing.sort_unstable();
    let mut splits = 0;
    for [a, b] in crossing {
        let (ia, ib) = (image[a as usize], image[b as usize]);
        if key(ia, ib) < [a, b] {
            continue; // split with its image
        }
        let t = crossing_parameter(s, a, b, cx);
        for (p, q) in [(a, b), (ia, ib)] {
            let m = s
                .split_edge_at(p, q, t)
                .ok_or_else(|| SymmetricSurfaceError(format!("edge ({p}, {q}) is open")))?;
            s.points[m as usize][0] = cx;
        }
        splits += 2;
    }
    Ok(splits)
}

/// The parameter `t ∈ (0, 1)` where the curve of edge `(a, b)` (0 at `a`) meets
/// `x = cx` (its ends on either side), by bisection.
fn crossing_parameter(s: &CurvedSurface, a: u32, b: u32, cx: f64) -> f64 {
    let f = |t: f64| s.edge_curve(a, b, t)[0] - cx;
    let (mut lo, mut hi) = (0.0, 1.0);
    let below = f(lo) < 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) < 0.0) == below {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The half `x ≥ cx` of the cut surface `s` (the triangles on that side; all
/// points kept) and its locked vertices (those on the plane), after the checks of
/// [`half_and_cut`].
fn half_surface(
    s: &CurvedSurface,
    cx: f64,
) -> Result<(CurvedSurface, Vec<bool>), SymmetricSurfaceError> {
    let (triangles, _) = half_and_cut(&s.flat(), cx).map_err(SymmetricSurfaceError)?;
    let locked = s.points.iter().map(|p| p[0] == cx).collect();
    let half = CurvedSurface {
        points: s.points.clone(),
        triangles,
        edge_nodes: s.edge_nodes.clone(),
    };
    Ok((half, locked))
}

/// The closed surface of `half` (its used vertices, in order) and its image; the
/// locked vertices (the cut) are shared with the image's.
fn mirror(
    half: &CurvedSurface,
    locked: &[bool],
    inversion: &Inversion,
    tolerance: f64,
) -> Result<CurvedSurface, SymmetricSurfaceError> {
    let mut used = vec![false; half.points.len()];
    for &v in half.triangles.iter().flatten() {
        used[v as usize] = true;
    }
    let mut index = vec![u32::MAX; half.points.len()];
    let mut points = Vec::new();
    let mut cut = Vec::new();
    for (v, &p) in half.points.iter().enumerate() {
        if used[v] {
            index[v] = points.len() as u32;
            if locked.get(v).copied().unwrap_or(false) {
                cut.push(index[v]);
            }
            points.push(p);
        }
    }
    let cut_points: Vec<Point> = cut.iter().map(|&v| points[v as usize]).collect();
    let cut_image = inversion
        .images(&cut_points, tolerance)
        .map_err(|e| SymmetricSurfaceError(format!("the cut is not symmetric: {e}")))?;
    let mut image = vec![u32::MAX; points.len()];
    for (k, &v) in cut.iter().enumerate() {
        image[v as usize] = cut[cut_image[k] as usize];
    }
    let n = points.len();
    for v in 0..n {
        if image[v] == u32::MAX {
            image[v] = points.len() as u32;
            points.push(inversion.apply(points[v]));
        }
    }
    let own: Vec<[u32; 3]> = half
        .triangles
        .iter()
        .map(|t| t.map(|v| index[v as usize]))
        .collect();
    let mut triangles = own.clone();
    triangles.extend(
        own.iter()
            .map(|t| [t[0], t[2], t[1]].map(|v| image[v as usize])),
    );
    let mut edge_nodes = HashMap::with_capacity(3 * triangles.len());
    for (t, old) in own.iter().zip(&half.triangles) {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let node = half
                .edge_node(old[i], old[(i + 1) % 3])
                .ok_or_else(|| SymmetricSurfaceError(format!("edge ({a}, {b}) has no node")))?;
            edge_nodes.insert(key(a, b), node);
            edge_nodes
                .entry(key(image[a as usize], image[b as usize]))
                .or_insert(inversion.apply(node));
        }
    }
    Ok(CurvedSurface {
        points,
        triangles,
        edge_nodes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::surface::SurfaceMesh;

    /// The geodesic sphere about `c` (point-symmetric), edge nodes on the sphere,
    /// mapped by the linear map `a` about `c` (which commutes with the inversion).
    fn deformed_sphere(c: Point, edge: f64, a: [[f64; 3]; 3]) -> CurvedSurface {
        let flat = SurfaceMesh::sphere([0.0; 3], 1.0, edge).expect("sphere");
        let f = |p: Point| -> Point {
            std::array::from_fn(|i| c[i] + (0..3).map(|j| a[i][j] * p[j]).sum::<f64>())
        };
        let edge_points: Vec<[Point; 3]> = flat
            .triangles
            .iter()
            .map(|t| {
                [(0, 1), (1, 2), (2, 0)].map(|(i, j)| {
                    let (p, q) = (flat.points[t[i] as usize], flat.points[t[j] as usize]);
                    let mid: Point = std::array::from_fn(|k| 0.5 * (p[k] + q[k]));
                    let r = norm(mid);
                    f(mid.map(|x| x / r))
                })
            })
            .collect();
        let points = flat.points.iter().map(|&p| f(p)).collect();
        CurvedSurface::from_six_node(points, flat.triangles, &edge_points)
    }

    #[test]
    fn a_sheared_sphere_is_remeshed_into_a_symmetric_surface_cut_by_the_plane() {
        let c = [0.4, 0.0, -0.3];
        // Stretched along the diagonal of the shear plane, volume kept.
        let a = [[1.25, 0.35, 0.0], [0.35, 0.9, 0.0], [0.0, 0.0, 1.0]];
        let s = deformed_sphere(c, 0.25, a);
        let inversion = Inversion { centre: c };
        let volume = enclosed_volume(&s.six_node());
        let (whole, report) =
            remesh_symmetric(&s, &inversion, 0.25).unwrap_or_else(|e| panic!("{e}"));
        assert!(report.changed(), "{report:?}");
        whole.flat().check_closed_outward().unwrap();
        assert!((enclosed_volume(&whole.six_node()) / volume - 1.0).abs() < 1e-12);
        // Symmetric to round-off: every vertex and edge node has its image.
        let image = inversion.images(&whole.points, 1e-12).unwrap();
        for (&[a, b], &node) in &whole.edge_nodes {
            let f = key(image[a as usize], image[b as usize]);
            let q = whole.edge_nodes[&f];
            assert!(
                norm(sub(q, inversion.apply(node))) < 1e-12,
                "edge ({a}, {b})"
            );
        }
        // The cut: vertices on the plane, and no triangle across it.
        let on_plane = whole.points.iter().filter(|p| p[0] == c[0]).count();
        assert!(on_plane >= 8, "{on_plane} vertices on the cut");
        for t in &whole.triangles {
            let d: Vec<f64> = t
                .iter()
                .map(|&v| whole.points[v as usize][0] - c[0])
                .collect();
            assert!(
                d.iter().all(|&x| x >= 0.0) || d.iter().all(|&x| x <= 0.0),
                "{t:?}"
            );
        }
        // The nodes stay on the quadratic surface they came from.
        assert!(report.max_shift < 2e-3, "{report:?}");
    }

    #[test]
    fn an_unsymmetric_surface_is_refused() {
        let c = [0.0; 3];
        let mut s = deformed_sphere(c, 0.3, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        s.points[0][1] += 1e-3;
        let e = remesh_symmetric(&s, &Inversion { centre: c }, 0.3).unwrap_err();
        assert!(e.0.contains("no image"), "{e}");
    }
}
