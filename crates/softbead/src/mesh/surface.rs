//! Closed triangulated surfaces: the particle boundary.
//!
//! A [`SurfaceMesh`] is a list of points and of triangles oriented so that the
//! right-hand-rule normal `(p1 − p0) × (p2 − p0)` points *out* of the enclosed body.
//! Volume and centroid follow from the divergence theorem applied to the polyhedron
//! (exact, up to round-off): with a reference point `o` (the first vertex, to avoid
//! cancellation far from the origin), every triangle `t` spans the signed tetrahedron
//! `(o, p0, p1, p2)` of volume `V_t = (p0−o)·((p1−o)×(p2−o))/6`, and
//!
//! ```text
//!   V = Σ_t V_t,        x_c = o + (1/V) Σ_t V_t (p0 + p1 + p2 − 3o)/4 .
//! ```
//!
//! The initial sphere is a geodesic icosahedron: each face of a regular icosahedron
//! is cut into `n²` triangles by the lattice `(i·B + j·C + (n−i−j)·A)/n`, and the
//! lattice points are projected radially onto the sphere (all vertices lie exactly
//! on it). `n` is chosen so the mean edge length is closest to the requested size.
//! The mesh has twelve valence-5 vertices, all others have valence 6; edge lengths
//! lie between about 0.8 and 1.1 times their mean and no triangle angle is below 54°.

use super::error::MeshError;
pub use super::error::SurfaceError;
use super::{cross, dot, norm, sub, Point};
use std::collections::HashMap;

/// A closed, outward-oriented triangulated surface.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex coordinates.
    pub points: Vec<Point>,
    /// Triangles as three indices into `points`, normals pointing outwards.
    pub triangles: Vec<[u32; 3]>,
}

/// Statistics of the lengths of a surface's (distinct) edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeLengthStats {
    /// Number of distinct edges.
    pub num_edges: usize,
    /// Shortest edge.
    pub min: f64,
    /// Longest edge.
    pub max: f64,
    /// Mean edge length.
    pub mean: f64,
}

impl SurfaceMesh {
    /// Number of points.
    pub fn num_points(&self) -> usize {
        self.points.len()
    }

    /// Number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// The enclosed volume (divergence theorem; positive for outward normals).
    ///
    /// Meaningful only for a closed surface (see [`SurfaceMesh::check_closed`]).
    ///
    /// # Panics
    /// If a triangle refers to a missing point ([`SurfaceMesh::check_closed`] reports
    /// that as an error); likewise [`SurfaceMesh::centroid`],
    /// [`SurfaceMesh::min_angle_deg`] and [`SurfaceMesh::flip_to_delaunay`].
    pub fn volume(&self) -> f64 {
        let Some(&o) = self.points.first() else {
            return 0.0;
        };
        self.triangles.iter().map(|t| self.cone_volume(o, t)).sum()
    }

    /// The centroid of the enclosed body (divergence theorem, exact for the polyhedron).
    ///
    /// Returns the first point if the volume vanishes (and the origin if there are no
    /// points), so that it never produces NaN.
    pub fn centroid(&self) -> Point {
        let Some(&o) = self.points.first() else {
            return [0.0; 3];
        };
        let mut volume = 0.0;
        let mut moment = [0.0; 3];
        for t in &self.triangles {
            let v = self.cone_volume(o, t);
            volume += v;
            for (axis, m) in moment.iter_mut().enumerate() {
                let s: f64 = t
                    .iter()
                    .map(|&i| self.points[i as usize][axis] - o[axis])
                    .sum();
                *m += v * 0.25 * s;
            }
        }
        if volume == 0.0 {
            return o;
        }
        [
            o[0] + moment[0] / volume,
            o[1] + moment[1] / volume,
            o[2] + moment[2] / volume,
        ]
    }

    /// Checks that every edge is shared by exactly two triangles that traverse it in
    /// opposite directions (a closed, consistently oriented 2-manifold), that every
    /// index is valid and that no triangle repeats a vertex. Does not check
    /// self-intersection or connectedness.
    pub fn check_closed(&self) -> Result<(), SurfaceError> {
        if self.triangles.is_empty() {
            return Err(SurfaceError::Empty);
        }
        let num_points = self.points.len();
        // Directed edge → number of triangles traversing it that way.
        let mut directed: HashMap<[u32; 2], usize> =
            HashMap::with_capacity(3 * self.triangles.len());
        for (triangle, t) in self.triangles.iter().enumerate() {
            for &vertex in t {
                if vertex as usize >= num_points {
                    return Err(SurfaceError::IndexOutOfRange {
                        triangle,
                        vertex,
                        num_points,
                    });
                }
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(SurfaceError::DegenerateTriangle {
                    triangle,
                    vertices: *t,
                });
            }
            for k in 0..3 {
                *directed.entry([t[k], t[(k + 1) % 3]]).or_insert(0) += 1;
            }
        }
        let mut keys: Vec<[u32; 2]> = directed.keys().copied().collect();
        keys.sort_unstable();
        for [a, b] in keys {
            let forward = directed[&[a, b]];
            let backward = directed.get(&[b, a]).copied().unwrap_or(0);
            let edge = [a.min(b), a.max(b)];
            if forward + backward > 2 {
                return Err(SurfaceError::NonManifoldEdge {
                    edge,
                    count: forward + backward,
                });
            }
            if forward == 2 {
                return Err(SurfaceError::InconsistentOrientation { edge });
            }
            if backward == 0 {
                return Err(SurfaceError::OpenEdge { edge });
            }
        }
        Ok(())
    }

    /// [`SurfaceMesh::check_closed`], and that the enclosed volume is positive
    /// (normals point outwards).
    pub fn check_closed_outward(&self) -> Result<(), SurfaceError> {
        self.check_closed()?;
        let volume = self.volume();
        if volume.is_nan() || volume <= 0.0 {
            return Err(SurfaceError::InwardNormals { volume });
        }
        Ok(())
    }

    /// Moves every point by `shift`.
    pub fn translate(&mut self, shift: Point) {
        for p in &mut self.points {
            for (x, s) in p.iter_mut().zip(shift) {
                *x += s;
            }
        }
    }

    /// Maps every point by `f` (e.g. an affine deformation); connectivity is kept.
    pub fn map_points(&mut self, f: impl Fn(Point) -> Point) {
        for p in &mut self.points {
            *p = f(*p);
        }
    }

    /// The distinct edges as vertex pairs (smaller index first), sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = self
            .triangles
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
            .map(|(a, b)| [a.min(b), a.max(b)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Shortest, longest and mean length of the distinct edges (all zero if there are
    /// none). Indices out of range are skipped.
    pub fn edge_length_stats(&self) -> EdgeLengthStats {
        let n = self.points.len();
        let lengths: Vec<f64> = self
            .edges()
            .into_iter()
            .filter(|[a, b]| (*a as usize) < n && (*b as usize) < n)
            .map(|[a, b]| norm(sub(self.points[a as usize], self.points[b as usize])))
            .collect();
        if lengths.is_empty() {
            return EdgeLengthStats {
                num_edges: 0,
                min: 0.0,
                max: 0.0,
                mean: 0.0,
            };
        }
        EdgeLengthStats {
            num_edges: lengths.len(),
            min: lengths.iter().copied().fold(f64::INFINITY, f64::min),
            max: lengths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mean: lengths.iter().sum::<f64>() / lengths.len() as f64,
        }
    }

    /// The smallest interior angle of any triangle, in degrees.
    pub fn min_angle_deg(&self) -> f64 {
        let mut worst = 180.0_f64;
        for t in &self.triangles {
            let p = t.map(|i| self.points[i as usize]);
            for k in 0..3 {
                let u = sub(p[(k + 1) % 3], p[k]);
                let v = sub(p[(k + 2) % 3], p[k]);
                let c = (dot(u, v) / (norm(u) * norm(v))).clamp(-1.0, 1.0);
                worst = worst.min(c.acos().to_degrees());
            }
        }
        worst
    }

    /// Flips edges until the triangulation is Delaunay on the surface (for every
    /// edge, the two angles opposite it add up to at most π), keeping the points.
    ///
    /// Only edges whose two triangles' normals differ by at most `max_fold_deg` are
    /// flipped, so the surface's shape changes by a small amount (a flip between
    /// faces at angle φ moves the polyhedron by O(h²·φ) locally); edges whose flip
    /// would duplicate an existing edge are left alone. A Delaunay surface
    /// triangulation is what a constrained volume mesher needs to avoid slivers
    /// with four surface vertices: anisotropic stretching of a triangulation (a
    /// sphere's deformed into an elongated ellipsoid) breaks this property. Returns
    /// the number of flips.
    pub fn flip_to_delaunay(&mut self, max_fold_deg: f64) -> usize {
        let max_fold = max_fold_deg.to_radians().cos();
        let mut owner: HashMap<[u32; 2], usize> = HashMap::with_capacity(3 * self.triangles.len());
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                owner.insert([tri[k], tri[(k + 1) % 3]], t);
            }
        }
        let mut queue: Vec<[u32; 2]> = self.edges();
        let max_flips = 10 * queue.len() + 10;
        let mut flips = 0;
        while let Some([a, b]) = queue.pop() {
            let (Some(&t1), Some(&t2)) = (owner.get(&[a, b]), owner.get(&[b, a])) else {
                continue;
            };
            let c = third(self.triangles[t1], a, b);
            let d = third(self.triangles[t2], b, a);
            if c == d || owner.contains_key(&[c, d]) || owner.contains_key(&[d, c]) {
                continue;
            }
            let [pa, pb, pc, pd] = [a, b, c, d].map(|v| self.points[v as usize]);
            let opposite = angle(pc, pa, pb) + angle(pd, pb, pa);
            let (n1, n2) = (
                cross(sub(pb, pa), sub(pc, pa)),
                cross(sub(pa, pb), sub(pd, pb)),
            );
            let (m1, m2) = (norm(n1), norm(n2));
            let (n3, n4) = (
                cross(sub(pd, pa), sub(pc, pa)),
                cross(sub(pb, pd), sub(pc, pd)),
            );
            // Flip only if the fold is mild and the new triangles face the same way.
            let mild = m1 > 0.0 && m2 > 0.0 && dot(n1, n2) >= max_fold * m1 * m2;
            let keeps_side =
                dot(n3, n1) > 0.0 && dot(n4, n1) > 0.0 && dot(n3, n2) > 0.0 && dot(n4, n2) > 0.0;
            if opposite <= std::f64::consts::PI * (1.0 + 1e-12) || !mild || !keeps_side {
                continue;
            }
            self.triangles[t1] = [a, d, c];
            self.triangles[t2] = [d, b, c];
            owner.remove(&[a, b]);
            owner.remove(&[b, a]);
            for (e, t) in [
                ([a, d], t1),
                ([d, c], t1),
                ([c, a], t1),
                ([d, b], t2),
                ([b, c], t2),
                ([c, d], t2),
            ] {
                owner.insert(e, t);
            }
            flips += 1;
            if flips >= max_flips {
                break;
            }
            queue.extend([[a, d], [d, b], [b, c], [c, a]]);
        }
        flips
    }

    /// A sphere of `radius` about `centre`, triangulated as a geodesic icosahedron
    /// with mean edge length close to `target_edge` (see the module docs). All
    /// vertices lie on the sphere, so the enclosed polyhedron is slightly smaller
    /// than the ball: relative volume deficit ≈ 0.38·(h/radius)² for mean edge h
    /// (0.86 % at h = 0.15·radius).
    pub fn sphere(centre: Point, radius: f64, target_edge: f64) -> Result<SurfaceMesh, MeshError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(MeshError::InvalidParameter {
                name: "radius",
                value: radius,
                expected: "a positive finite length",
            });
        }
        if !(target_edge.is_finite() && target_edge > 0.0) || target_edge > 2.0 * radius {
            return Err(MeshError::InvalidParameter {
                name: "target_edge",
                value: target_edge,
                expected: "a positive length at most the sphere's diameter",
            });
        }
        // Mean edge ≈ 1.2 R / n for a geodesic icosahedron of frequency n; refine the
        // guess by measuring its neighbours.
        let guess = (1.2 * radius / target_edge).round().max(1.0);
        if guess > MAX_FREQUENCY as f64 {
            return Err(MeshError::InvalidParameter {
                name: "target_edge",
                value: target_edge,
                expected: "at least radius/1000 (finer spheres are not supported)",
            });
        }
        let guess = guess as usize;
        let mut best: Option<(f64, SurfaceMesh)> = None;
        for n in guess.saturating_sub(1).max(1)..=(guess + 1).min(MAX_FREQUENCY) {
            let s = geodesic_sphere(n, centre, radius);
            let miss = (s.edge_length_stats().mean / target_edge).ln().abs();
            if best.as_ref().is_none_or(|(m, _)| miss < *m) {
                best = Some((miss, s));
            }
        }
        best.map(|(_, s)| s).ok_or(MeshError::InvalidParameter {
            name: "target_edge",
            value: target_edge,
            expected: "a positive length at most the sphere's diameter",
        })
    }

    fn cone_volume(&self, o: Point, t: &[u32; 3]) -> f64 {
        let [a, b, c] = t.map(|i| sub(self.points[i as usize], o));
        dot(a, cross(b, c)) / 6.0
    }
}

/// The vertex of triangle `t` that is neither `a` nor `b`.
fn third(t: [u32; 3], a: u32, b: u32) -> u32 {
    t.into_iter().find(|&v| v != a && v != b).unwrap_or(t[0])
}

/// The angle at `apex` of the triangle (`apex`, `p`, `q`), radians.
fn angle(apex: Point, p: Point, q: Point) -> f64 {
    let (u, v) = (sub(p, apex), sub(q, apex));
    let denominator = norm(u) * norm(v);
    if denominator == 0.0 {
        return 0.0;
    }
    (dot(u, v) / denominator).clamp(-1.0, 1.0).acos()
}

/// Largest supported subdivision frequency (20·n² triangles).
const MAX_FREQUENCY: usize = 1000;

/// The geodesic icosahedron of frequency `n` (20·n² triangles, 10·n² + 2 vertices).
fn geodesic_sphere(n: usize, centre: Point, radius: f64) -> SurfaceMesh {
    let t = 0.5 * (1.0 + 5.0_f64.sqrt());
    let corners: [Point; 12] = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut faces: [[u32; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for f in &mut faces {
        let [a, b, c] = f.map(|i| corners[i as usize]);
        let centre_dir = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
        if dot(cross(sub(b, a), sub(c, a)), centre_dir) < 0.0 {
            f.swap(1, 2);
        }
    }
    // A lattice point is identified by its (corner, weight) pairs with non-zero
    // weight, sorted by corner: shared edge and corner points get one index.
    let mut index: HashMap<[(u32, u32); 3], u32> = HashMap::with_capacity(10 * n * n + 2);
    let mut points: Vec<Point> = Vec::with_capacity(10 * n * n + 2);
    let mut triangles = Vec::with_capacity(20 * n * n);
    let nn = n as u32;
    for f in &faces {
        let mut point = |i: u32, j: u32| -> u32 {
            let mut key = [(u32::MAX, 0); 3];
            let weights = [(f[0], nn - i - j), (f[1], i), (f[2], j)];
            let mut k = 0;
            for (corner, w) in weights {
                if w > 0 {
                    key[k] = (corner, w);
                    k += 1;
                }
            }
            key.sort_unstable();
            *index.entry(key).or_insert_with(|| {
                let mut x = [0.0; 3];
                for (corner, w) in weights {
                    for (xa, ca) in x.iter_mut().zip(corners[corner as usize]) {
                        *xa += w as f64 * ca;
                    }
                }
                let r = norm(x);
                points.push([
                    centre[0] + radius * x[0] / r,
                    centre[1] + radius * x[1] / r,
                    centre[2] + radius * x[2] / r,
                ]);
                (points.len() - 1) as u32
            })
        };
        for i in 0..nn {
            for j in 0..nn - i {
                triangles.push([point(i, j), point(i + 1, j), point(i, j + 1)]);
                if i + j + 1 < nn {
                    triangles.push([point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]);
                }
            }
        }
    }
    SurfaceMesh { points, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn unit_cube() -> SurfaceMesh {
        let points = (0..8)
            .map(|k| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
            .collect();
        // Each face as a quad (counter-clockwise seen from outside), split in two.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        SurfaceMesh { points, triangles }
    }

    #[test]
    fn cube_volume_and_centroid_are_exact() {
        let mut cube = unit_cube();
        cube.check_closed_outward().unwrap();
        assert!((cube.volume() - 1.0).abs() < 1e-15);
        let c = cube.centroid();
        assert!(c.iter().all(|x| (x - 0.5).abs() < 1e-15), "{c:?}");
        cube.translate([1e6, -2.0, 3.0]);
        cube.map_points(|p| [p[0], 2.0 * p[1], p[2]]);
        assert!((cube.volume() - 2.0).abs() < 1e-9);
        let c = cube.centroid();
        assert!(
            (c[0] - (1e6 + 0.5)).abs() < 1e-8 && (c[1] + 3.0).abs() < 1e-12,
            "{c:?}"
        );
        let stats = cube.edge_length_stats();
        assert_eq!(stats.num_edges, 18);
    }

    #[test]
    fn defects_are_reported() {
        let cube = unit_cube();
        let mut open = cube.clone();
        open.triangles.pop();
        assert!(matches!(
            open.check_closed(),
            Err(SurfaceError::OpenEdge { .. })
        ));
        let mut flipped = cube.clone();
        flipped.triangles[0].swap(1, 2);
        assert!(matches!(
            flipped.check_closed(),
            Err(SurfaceError::InconsistentOrientation { .. })
        ));
        let mut inward = cube.clone();
        inward.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        inward.check_closed().unwrap();
        assert!(matches!(
            inward.check_closed_outward(),
            Err(SurfaceError::InwardNormals { .. })
        ));
        let mut bad = cube.clone();
        bad.triangles[3] = [0, 0, 1];
        assert!(matches!(
            bad.check_closed(),
            Err(SurfaceError::DegenerateTriangle { .. })
        ));
        bad.triangles[3] = [0, 1, 99];
        assert!(matches!(
            bad.check_closed(),
            Err(SurfaceError::IndexOutOfRange { .. })
        ));
        let mut doubled = cube.clone();
        doubled
            .triangles
            .extend(cube.triangles[..2].iter().map(|t| [t[0], t[2], t[1]]));
        assert!(matches!(
            doubled.check_closed(),
            Err(SurfaceError::NonManifoldEdge { .. })
        ));
        assert_eq!(
            SurfaceMesh::default().check_closed(),
            Err(SurfaceError::Empty)
        );
    }

    #[test]
    fn sphere_follows_target_edge_and_has_good_triangles() {
        for target in [0.5, 0.3, 0.15, 0.1, 0.07] {
            let s = SurfaceMesh::sphere([0.5, -0.2, 1.0], 1.0, target).unwrap();
            s.check_closed_outward().unwrap();
            let stats = s.edge_length_stats();
            println!(
                "target {target}: {stats:?}, min angle {:.1}°",
                s.min_angle_deg()
            );
            assert!(
                (stats.mean / target - 1.0).abs() < 0.2,
                "target {target}: {stats:?}"
            );
            assert!(stats.max / stats.min < 1.5, "target {target}: {stats:?}");
            assert!(
                s.min_angle_deg() > 45.0,
                "target {target}: {}",
                s.min_angle_deg()
            );
            for p in &s.points {
                let r = norm(sub(*p, [0.5, -0.2, 1.0]));
                assert!((r - 1.0).abs() < 1e-14);
            }
            let deficit = 1.0 - s.volume() / (4.0 * PI / 3.0);
            let h = stats.mean;
            println!(
                "  volume deficit {deficit:.5} = {:.3} (h/R)²",
                deficit / (h * h)
            );
            assert!(
                deficit > 0.0 && deficit < 0.4 * h * h,
                "{target}: {deficit}"
            );
            let c = s.centroid();
            assert!(norm(sub(c, [0.5, -0.2, 1.0])) < 1e-13, "{c:?}");
            // Euler characteristic of a sphere.
            assert_eq!(s.num_points() + s.num_triangles() - stats.num_edges, 2);
        }
    }

    #[test]
    fn flips_restore_the_delaunay_property_and_keep_the_points() {
        let sphere = SurfaceMesh::sphere([0.0; 3], 1.0, 0.2).unwrap();
        assert_eq!(sphere.clone().flip_to_delaunay(10.0), 0);
        let mut s = sphere.clone();
        s.map_points(|p| [3.0 * p[0], 0.6 * p[1], p[2]]);
        let volume = s.volume();
        let flips = s.flip_to_delaunay(10.0);
        assert!(flips > 0);
        s.check_closed_outward().unwrap();
        assert_eq!(s.points.len(), sphere.points.len());
        assert!((s.volume() / volume - 1.0).abs() < 0.01);
        assert_eq!(
            s.flip_to_delaunay(10.0),
            0,
            "a second pass finds nothing to flip"
        );
    }

    #[test]
    fn sphere_rejects_bad_parameters() {
        assert!(SurfaceMesh::sphere([0.0; 3], -1.0, 0.1).is_err());
        assert!(SurfaceMesh::sphere([0.0; 3], 1.0, 0.0).is_err());
        assert!(SurfaceMesh::sphere([0.0; 3], 1.0, f64::NAN).is_err());
        assert!(SurfaceMesh::sphere([0.0; 3], 1.0, 1e-9).is_err());
    }
}
