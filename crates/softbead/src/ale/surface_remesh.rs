//! Remeshing the curved particle surface itself, at a remesh of the box.
//!
//! The particle surface is a closed mesh of six-node triangles
//! `X(λ) = Σ_v λ_v(2λ_v − 1) x_v + Σ_{vw} 4λ_vλ_w e_vw` (barycentric `λ`, vertices
//! `x_v`, edge nodes `e_vw`). The ALE motion moves its nodes with the material's
//! normal velocity, so a strongly deformed particle stretches the triangles at its
//! tips (long, strongly curved edges: the edge node far off its chord) and
//! compresses them elsewhere. Keeping such a triangulation forces the volume
//! mesher to put thin cells against strongly curved faces, which fold. So before
//! the box is meshed again the surface triangulation is improved, *on the surface
//! as it is* (the reference surface `S`, frozen at the start):
//!
//! - **split** an edge longer than `1.5 h` (`h` the target size), or whose node is
//!   off the chord's middle by more than `0.08` of the chord (curvature `κ h ≳ 0.65`)
//!   while longer than `0.35 h`. The split is exact: the new vertex is the edge node,
//!   the halves take the edge curve's points at `s = ¼, ¾`, the new edge to the
//!   opposite vertex `c` takes `X(¼, ¼, ½)`, so the refined surface is the same
//!   quadratic surface.
//! - **collapse** an edge shorter than `0.5 h` into one of its end points, when the
//!   link condition holds (the two end points share exactly the two opposite
//!   vertices), the opposite vertices keep at least three edges, no triangle turns by
//!   more than 30°, and no new edge is longer than the split length.
//! - **flip** an edge whose two opposite angles add up to more than π (Delaunay on the
//!   surface), when its two triangles fold by less than 30° and the flipped pair faces
//!   the same way.
//! - **smooth** the vertices of the changed region: move each halfway to the mean of
//!   its neighbours and back onto `S` (closest point), unless a triangle would turn
//!   by more than 30°.
//!
//! Every new edge node that is not given exactly by a split is the closest point of
//! `S` to its chord's middle; every moved vertex is on `S`. The closest point on a
//! six-node patch minimises `|X(s, t) − p|²` by Gauss–Newton steps clamped to the
//! triangle, over the patches whose (padded) boxes contain `p`. The new surface
//! interpolates `S` at its nodes, so it differs from `S` by the quadratic
//! interpolation error; a last uniform normal shift `λ n̂` of all nodes
//! (`λ = (V_S − V)/A`, twice) restores the enclosed volume to round-off. A surface
//! that needs none of these operations is returned unchanged, bit for bit.

use crate::analysis::shape::enclosed_volume;
use crate::fem::element::{p2_triangle, p2_triangle_tangents};
use crate::mesh::bins::BinGrid;
use crate::mesh::surface::SurfaceMesh;
use crate::mesh::{cross, dot, norm, sub, Point};
use std::collections::{HashMap, HashSet};

/// Edges longer than this times the target size are split.
pub const SPLIT_LENGTH: f64 = 1.5;
/// Edges shorter than this times the target size are collapsed.
pub const COLLAPSE_LENGTH: f64 = 0.5;
/// Edges whose node is farther than this (relative to the chord) off the chord's
/// middle are split…
pub const SPLIT_BULGE: f64 = 0.08;
/// …if they are longer than this times the target size.
pub const BULGE_MIN_LENGTH: f64 = 0.35;
/// A surface asks for a remesh when an edge exceeds the split thresholds by this factor.
pub const TRIGGER_FACTOR: f64 = 1.25;
/// A collapse may not create an edge beyond this fraction of the split thresholds.
const COLLAPSE_MARGIN: f64 = 0.8;
/// Largest turn of a triangle's normal a collapse, flip or smoothing move may cause.
const MAX_TURN_DEG: f64 = 30.0;
/// Passes of split, collapse, flip and smoothing.
const PASSES: usize = 6;
/// Most normal shifts restoring the volume (each gains about three digits).
const VOLUME_ITERATIONS: usize = 6;
/// Gauss–Newton iterations of a closest-point projection.
const PROJECTION_ITERATIONS: usize = 12;

/// A closed surface of six-node triangles: vertices, outward triangles over them,
/// and the node of each edge (keyed by the sorted vertex pair).
#[derive(Clone, Debug)]
pub struct CurvedSurface {
    /// Vertices.
    pub points: Vec<Point>,
    /// Outward-oriented triangles.
    pub triangles: Vec<[u32; 3]>,
    /// The node of each edge.
    pub edge_nodes: HashMap<[u32; 2], Point>,
}

/// What [`CurvedSurface::remesh`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceRemeshReport {
    /// Edges split.
    pub splits: usize,
    /// Edges collapsed.
    pub collapses: usize,
    /// Edges flipped.
    pub flips: usize,
    /// Vertex moves.
    pub moves: usize,
    /// Relative change of the enclosed volume before the final correction.
    pub volume_change: f64,
    /// Largest distance of a new node from the old surface after the correction
    /// (an upper bound on how far the two surfaces are apart at the nodes).
    pub max_shift: f64,
}

impl SurfaceRemeshReport {
    /// Whether the surface was changed at all.
    pub fn changed(&self) -> bool {
        self.splits + self.collapses + self.flips + self.moves > 0
    }
}

fn key(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

fn lerp3(a: Point, b: Point, t: f64) -> Point {
    std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
}

/// Distance of the edge node `node` from the middle of the chord `pa`–`pb`.
fn sagitta(pa: Point, pb: Point, node: Point) -> f64 {
    norm(sub(node, lerp3(pa, pb, 0.5)))
}

fn flat_normal(p: [Point; 3]) -> Point {
    cross(sub(p[1], p[0]), sub(p[2], p[0]))
}

/// Whether two (unnormalised) normals differ by at most [`MAX_TURN_DEG`].
fn within_turn(n1: Point, n2: Point) -> bool {
    let (m1, m2) = (norm(n1), norm(n2));
    m1 > 0.0 && m2 > 0.0 && dot(n1, n2) >= MAX_TURN_DEG.to_radians().cos() * m1 * m2
}

/// Interior angle at `p` of the triangle `p, q, r`.
fn angle(p: Point, q: Point, r: Point) -> f64 {
    let (u, v) = (sub(q, p), sub(r, p));
    (dot(u, v) / (norm(u) * norm(v))).clamp(-1.0, 1.0).acos()
}

/// The six-node map at `(s, t)` (vertex 0 at the origin of the parameters).
fn patch_point(x: &[Point; 6], s: f64, t: f64) -> Point {
    let (v, _, _) = p2_triangle(s, t);
    std::array::from_fn(|k| (0..6).map(|i| v[i] * x[i][k]).sum())
}

/// Closest point of a six-node patch to `p`, and its distance.
fn closest_on_patch(x: &[Point; 6], p: Point) -> (Point, f64) {
    // Start from the flat triangle's projection.
    let (e1, e2, w) = (sub(x[1], x[0]), sub(x[2], x[0]), sub(p, x[0]));
    let (a, b, c) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    let (r1, r2) = (dot(w, e1), dot(w, e2));
    let det = a * c - b * b;
    let (mut s, mut t) = if det > 0.0 {
        ((c * r1 - b * r2) / det, (a * r2 - b * r1) / det)
    } else {
        (1.0 / 3.0, 1.0 / 3.0)
    };
    let clamp = |s: f64, t: f64| {
        let (s, t) = (s.max(0.0), t.max(0.0));
        let sum = s + t;
        if sum > 1.0 {
            (s / sum, t / sum)
        } else {
            (s, t)
        }
    };
    (s, t) = clamp(s, t);
    for _ in 0..PROJECTION_ITERATIONS {
        let (v, ds, dt) = p2_triangle(s, t);
        let xs: Point = std::array::from_fn(|k| (0..6).map(|i| v[i] * x[i][k]).sum());
        let (ts, tt) = p2_triangle_tangents(x, &ds, &dt);
        let r = sub(xs, p);
        let (a, b, c) = (dot(ts, ts), dot(ts, tt), dot(tt, tt));
        let (g1, g2) = (dot(ts, r), dot(tt, r));
        let det = a * c - b * b;
        if det.is_nan() || det <= 0.0 {
            break;
        }
        let (ds_, dt_) = ((c * g1 - b * g2) / det, (a * g2 - b * g1) / det);
        let (ns, nt) = clamp(s - ds_, t - dt_);
        let step = (ns - s).abs() + (nt - t).abs();
        (s, t) = (ns, nt);
        if step < 1e-14 {
            break;
        }
    }
    let q = patch_point(x, s, t);
    (q, norm(sub(q, p)))
}

/// The surface before remeshing, frozen, with a closest-point query.
pub(crate) struct ReferenceSurface {
    patches: Vec<[Point; 6]>,
    grid: BinGrid,
}

impl ReferenceSurface {
    pub(crate) fn new(patches: Vec<[Point; 6]>, pad: f64) -> Self {
        let boxes: Vec<(Point, Point)> = patches
            .iter()
            .map(|x| {
                let mut lo = [f64::INFINITY; 3];
                let mut hi = [f64::NEG_INFINITY; 3];
                for p in x {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k] - pad);
                        hi[k] = hi[k].max(p[k] + pad);
                    }
                }
                (lo, hi)
            })
            .collect();
        let grid = BinGrid::new(&boxes);
        ReferenceSurface { patches, grid }
    }

    /// The closest point of the surface to `p` (searched among the patches within
    /// the padding, or all of them if there are none).
    pub(crate) fn closest_point(&self, p: Point) -> Point {
        let best = |ids: &mut dyn Iterator<Item = usize>| {
            ids.map(|i| closest_on_patch(&self.patches[i], p))
                .min_by(|x, y| x.1.total_cmp(&y.1))
        };
        let near = self.grid.candidates(p);
        let found = if near.is_empty() {
            best(&mut (0..self.patches.len()))
        } else {
            best(&mut near.iter().map(|&i| i as usize))
        };
        found.map_or(p, |(q, _)| q)
    }
}

/// The target edge length over the surface: `h`, and less where the particle is
/// thin or strongly curved. At each vertex the thickness `t` is the distance along
/// the inward vertex normal to the opposite side (a ray cast through the flat
/// triangles) and `κ` the largest curvature of its edges; the local size is
/// `min(clamp(t, `[`MIN_SIZE_FRACTION`]` h, h), clamp(`[`CURVATURE_SIZE`]`/κ,
/// `[`MIN_CURVATURE_SIZE_FRACTION`]` h, h))`, graded so that it grows by at most
/// [`SIZE_GRADING`] per unit distance. So the flattened tips of a strongly
/// deformed particle get surface edges about as long as they are thick, and the
/// cells the volume mesher puts across them are not slivers of four surface
/// vertices; and a sharp tip gets edges that bend by at most about 30°, so the
/// cells of four surface vertices there do not start nearly folded (at Ca 0.5,
/// confinement 0.7 without the curvature limit every fresh mesh at strain 5.6
/// started at `det J` ratio 0.06–0.14 and folded within a step; with it the run
/// went on, docs/DEVELOPMENT.md §2.3). A query point takes the size of the nearest vertex
/// (of the surface as it was when the field was made).
struct SizeField {
    h: f64,
    vertices: Vec<Point>,
    sizes: Vec<f64>,
    grid: Option<BinGrid>,
}

/// Smallest local size from the thickness, relative to `h`.
pub const MIN_SIZE_FRACTION: f64 = 0.4;
/// The local size is at most this over the largest curvature of the vertex's edges
/// (`κ = 8 · sagitta / length²`)…
pub const CURVATURE_SIZE: f64 = 0.5;
/// …but not less than this fraction of `h`.
pub const MIN_CURVATURE_SIZE_FRACTION: f64 = 0.15;
/// Largest growth of the local size per unit distance.
pub const SIZE_GRADING: f64 = 0.5;

impl SizeField {
    /// The field of the surface `s` for target size `h`.
    fn new(s: &CurvedSurface, h: f64) -> Self {
        let live: Vec<[u32; 3]> = s
            .triangles
            .iter()
            .copied()
            .filter(|t| t[0] != u32::MAX)
            .collect();
        let mut normals = vec![[0.0; 3]; s.points.len()];
        for t in &live {
            let n = cross(
                sub(s.points[t[1] as usize], s.points[t[0] as usize]),
                sub(s.points[t[2] as usize], s.points[t[0] as usize]),
            );
            for &v in t {
                let m = &mut normals[v as usize];
                *m = [m[0] + n[0], m[1] + n[1], m[2] + n[2]];
            }
        }
        let thickness: Vec<f64> = (0..s.points.len())
            .map(|v| {
                let n = normals[v];
                let l = norm(n);
                if l == 0.0 {
                    return h;
                }
                let inward = [-n[0] / l, -n[1] / l, -n[2] / l];
                live.iter()
                    .filter(|t| !t.contains(&(v as u32)))
                    .filter_map(|t| {
                        crate::mesh::ray_triangle(
                            s.points[v],
                            inward,
                            t.map(|w| s.points[w as usize]),
                        )
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        // Largest curvature of each vertex's edges, κ = 8 · sagitta / length².
        let mut curvature = vec![0.0f64; s.points.len()];
        for t in &live {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (pa, pb) = (s.points[a as usize], s.points[b as usize]);
                let l = norm(sub(pb, pa));
                let sag = sagitta(pa, pb, s.edge_nodes[&key(a, b)]);
                let k = 8.0 * sag / (l * l);
                curvature[a as usize] = curvature[a as usize].max(k);
                curvature[b as usize] = curvature[b as usize].max(k);
            }
        }
        let raw: Vec<f64> = thickness
            .iter()
            .zip(&curvature)
            .map(|(&t, &k)| {
                let by_thickness = t.clamp(MIN_SIZE_FRACTION * h, h);
                let by_curvature = if k > 0.0 {
                    (CURVATURE_SIZE / k).clamp(MIN_CURVATURE_SIZE_FRACTION * h, h)
                } else {
                    h
                };
                by_thickness.min(by_curvature)
            })
            .collect();
        let thin: Vec<usize> = (0..raw.len()).filter(|&v| raw[v] < h).collect();
        let sizes: Vec<f64> = s
            .points
            .iter()
            .enumerate()
            .map(|(v, &p)| {
                thin.iter()
                    .map(|&w| raw[w] + SIZE_GRADING * norm(sub(p, s.points[w])))
                    .fold(raw[v], f64::min)
            })
            .collect();
        let grid = (!thin.is_empty()).then(|| {
            let boxes: Vec<(Point, Point)> = s
                .points
                .iter()
                .map(|p| (p.map(|x| x - h), p.map(|x| x + h)))
                .collect();
            BinGrid::new(&boxes)
        });
        SizeField {
            h,
            vertices: s.points.clone(),
            sizes,
            grid,
        }
    }

    /// The target size at `p`.
    fn at(&self, p: Point) -> f64 {
        let Some(grid) = &self.grid else {
            return self.h;
        };
        grid.candidates(p)
            .iter()
            .map(|&v| {
                (
                    norm(sub(p, self.vertices[v as usize])),
                    self.sizes[v as usize],
                )
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(self.h, |(_, size)| size)
    }

    /// [`exceeds_split_thresholds`] with the size at the edge's middle.
    fn exceeds(&self, pa: Point, pb: Point, node: Point, factor: f64) -> bool {
        exceeds_split_thresholds(self.at(lerp3(pa, pb, 0.5)), pa, pb, node, factor)
    }
}

/// Directed edge → triangle, and vertex → triangles.
struct Adjacency {
    owner: HashMap<(u32, u32), usize>,
    around: Vec<Vec<usize>>,
}

impl Adjacency {
    fn new(s: &CurvedSurface) -> Self {
        let mut owner = HashMap::with_capacity(3 * s.triangles.len());
        let mut around = vec![Vec::new(); s.points.len()];
        for (t, tri) in s.triangles.iter().enumerate() {
            if tri[0] == u32::MAX {
                continue;
            }
            for i in 0..3 {
                owner.insert((tri[i], tri[(i + 1) % 3]), t);
                around[tri[i] as usize].push(t);
            }
        }
        Adjacency { owner, around }
    }

    /// The vertices joined to `v` by an edge.
    fn neighbours(&self, s: &CurvedSurface, v: u32) -> Vec<u32> {
        let mut n: Vec<u32> = self.around[v as usize]
            .iter()
            .flat_map(|&t| s.triangles[t])
            .filter(|&w| w != v)
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    }
}

/// Whether vertex `v` is marked in `locked` (vertices beyond it are not).
fn is_locked(locked: &[bool], v: u32) -> bool {
    locked.get(v as usize).copied().unwrap_or(false)
}

/// The vertex of `t` that is neither `a` nor `b`.
fn third(t: [u32; 3], a: u32, b: u32) -> u32 {
    t.into_iter().find(|&v| v != a && v != b).unwrap_or(t[0])
}

/// Whether an edge from `pa` to `pb` with node `node` exceeds the split
/// thresholds scaled by `factor`: longer than `factor·`[`SPLIT_LENGTH`]`·h`, or
/// longer than [`BULGE_MIN_LENGTH`]`·h` with its node off the chord's middle by
/// more than `factor·`[`SPLIT_BULGE`] of the chord. Collapses and moves may not
/// create an edge beyond [`COLLAPSE_MARGIN`] of them, flips none beyond them, so
/// that the next split pass does not undo them.
fn exceeds_split_thresholds(h: f64, pa: Point, pb: Point, node: Point, factor: f64) -> bool {
    let l = norm(sub(pb, pa));
    l > factor * SPLIT_LENGTH * h
        || (l > BULGE_MIN_LENGTH * h && sagitta(pa, pb, node) / l > factor * SPLIT_BULGE)
}

/// Why the six-node `triangles` need [`CurvedSurface::remesh`] with target size
/// `h`, if they do: an edge that exceeds the split thresholds by
/// [`TRIGGER_FACTOR`] (so that a freshly remeshed surface does not ask again at
/// once; collapses alone never ask for a remesh).
pub fn needs_remesh(triangles: &[[Point; 6]], h: f64) -> Option<String> {
    triangles.iter().find_map(|x| {
        [(0, 1, 3), (1, 2, 4), (2, 0, 5)]
            .iter()
            .find_map(|&(a, b, e)| {
                exceeds_split_thresholds(h, x[a], x[b], x[e], TRIGGER_FACTOR).then(|| {
                    let l = norm(sub(x[b], x[a]));
                    let bulge = sagitta(x[a], x[b], x[e]) / l;
                    format!("surface edge of length {l:.3} (target {h}) with bulge {bulge:.3}")
                })
            })
    })
}

impl CurvedSurface {
    /// The surface of vertices `points` and outward `triangles`, with
    /// `edge_points[t]` the nodes of triangle `t`'s edges (0,1), (1,2), (2,0).
    pub fn from_six_node(
        points: Vec<Point>,
        triangles: Vec<[u32; 3]>,
        edge_points: &[[Point; 3]],
    ) -> Self {
        let mut edge_nodes = HashMap::with_capacity(3 * triangles.len());
        for (tri, e) in triangles.iter().zip(edge_points) {
            for i in 0..3 {
                edge_nodes.insert(key(tri[i], tri[(i + 1) % 3]), e[i]);
            }
        }
        CurvedSurface {
            points,
            triangles,
            edge_nodes,
        }
    }

    /// The node of edge `(a, b)`.
    pub fn edge_node(&self, a: u32, b: u32) -> Option<Point> {
        self.edge_nodes.get(&key(a, b)).copied()
    }

    /// The flat triangulation (vertices and triangles).
    pub fn flat(&self) -> SurfaceMesh {
        SurfaceMesh {
            points: self.points.clone(),
            triangles: self.triangles.clone(),
        }
    }

    /// The six-node triangles.
    pub fn six_node(&self) -> Vec<[Point; 6]> {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let p = |v: u32| self.points[v as usize];
                let e = |v: u32, w: u32| self.edge_nodes[&key(v, w)];
                [p(a), p(b), p(c), e(a, b), e(b, c), e(c, a)]
            })
            .collect()
    }

    fn length(&self, a: u32, b: u32) -> f64 {
        norm(sub(self.points[b as usize], self.points[a as usize]))
    }

    /// Whether edge `(a, b)` is to be split, with the thresholds scaled by `factor`.
    fn wants_split(&self, size: &SizeField, a: u32, b: u32, factor: f64) -> bool {
        let (pa, pb) = (self.points[a as usize], self.points[b as usize]);
        size.exceeds(pa, pb, self.edge_nodes[&key(a, b)], factor)
    }

    /// Why the surface needs [`Self::remesh`] with target size `h`, if it does
    /// (see [`needs_remesh`]).
    pub fn needs_remesh(&self, h: f64) -> Option<String> {
        needs_remesh(&self.six_node(), h)
    }

    /// Point of edge `(a, b)`'s quadratic curve at `s` (0 at `a`, 1 at `b`).
    pub fn edge_curve(&self, a: u32, b: u32, s: f64) -> Point {
        let (pa, pb) = (self.points[a as usize], self.points[b as usize]);
        let e = self.edge_nodes[&key(a, b)];
        std::array::from_fn(|k| {
            pa[k] * (1.0 - s) * (1.0 - 2.0 * s)
                + pb[k] * s * (2.0 * s - 1.0)
                + e[k] * 4.0 * s * (1.0 - s)
        })
    }

    /// The six-node map of triangle `t` at barycentric `l`.
    fn triangle_map(&self, t: [u32; 3], l: [f64; 3]) -> Point {
        let x = t.map(|v| self.points[v as usize]);
        let e = [(0, 1), (1, 2), (2, 0)].map(|(i, j)| self.edge_nodes[&key(t[i], t[j])]);
        std::array::from_fn(|k| {
            (0..3)
                .map(|v| l[v] * (2.0 * l[v] - 1.0) * x[v][k])
                .sum::<f64>()
                + 4.0 * l[0] * l[1] * e[0][k]
                + 4.0 * l[1] * l[2] * e[1][k]
                + 4.0 * l[2] * l[0] * e[2][k]
        })
    }

    /// Improves the triangulation towards edge length `h` (module docs), on the
    /// surface as it is; returns what was done.
    pub fn remesh(&mut self, h: f64) -> SurfaceRemeshReport {
        let before = self.six_node();
        let volume_before = enclosed_volume(&before);
        let size = SizeField::new(self, h);
        let reference = ReferenceSurface::new(before, h);
        let mut report = self.improve(&size, &reference, &[]);
        if !report.changed() {
            return report;
        }
        self.compact();
        let volume = enclosed_volume(&self.six_node());
        report.volume_change = volume / volume_before - 1.0;
        self.restore_volume(volume_before);
        report.max_shift = self.max_distance_from(&reference);
        report
    }

    /// [`Self::remesh`] of an open part of a closed surface `whole` (whose
    /// thickness and curvature set the target sizes): the vertices marked in
    /// `locked` (the part's boundary among them) neither move nor go, and no edge
    /// joins two of them anew. The enclosed volume is not restored (the part
    /// encloses none), nor are unused points dropped: vertex `v` stays `v`, new
    /// ones come after the old.
    pub fn remesh_part(
        &mut self,
        whole: &CurvedSurface,
        h: f64,
        locked: &[bool],
    ) -> SurfaceRemeshReport {
        let size = SizeField::new(whole, h);
        let reference = ReferenceSurface::new(self.six_node(), h);
        let mut report = self.improve(&size, &reference, locked);
        if report.changed() {
            self.triangles.retain(|t| t[0] != u32::MAX);
            report.max_shift = self.max_distance_from(&reference);
        }
        report
    }

    /// Passes of split, collapse, flip and smoothing (module docs), `locked`
    /// vertices kept.
    fn improve(
        &mut self,
        size: &SizeField,
        reference: &ReferenceSurface,
        locked: &[bool],
    ) -> SurfaceRemeshReport {
        let mut report = SurfaceRemeshReport::default();
        let mut touched: HashSet<u32> = HashSet::new();
        for _ in 0..PASSES {
            let splits = self.split_pass(size, &mut touched);
            let collapses = self.collapse_pass(size, reference, locked, &mut touched);
            let flips = self.flip_pass(size, reference, locked, &mut touched);
            touched.retain(|&v| !is_locked(locked, v));
            let moves = self.smooth_pass(size, reference, &touched);
            report.splits += splits;
            report.collapses += collapses;
            report.flips += flips;
            report.moves += moves;
            if splits + collapses + flips == 0 {
                break;
            }
        }
        // End Delaunay: smoothing may have left a pair to flip.
        report.flips += self.flip_pass(size, reference, locked, &mut touched);
        report
    }

    /// Largest distance of a node of the triangles from `reference`.
    fn max_distance_from(&self, reference: &ReferenceSurface) -> f64 {
        self.six_node()
            .iter()
            .flatten()
            .map(|&p| norm(sub(reference.closest_point(p), p)))
            .fold(0.0, f64::max)
    }

    /// Splits the edges that [`Self::wants_split`], longest first, at most one per
    /// triangle.
    fn split_pass(&mut self, size: &SizeField, touched: &mut HashSet<u32>) -> usize {
        let adj = Adjacency::new(self);
        let mut candidates: Vec<(f64, u32, u32)> = adj
            .owner
            .keys()
            .filter(|(a, b)| a < b && self.wants_split(size, *a, *b, 1.0))
            .map(|&(a, b)| (self.length(a, b), a, b))
            .collect();
        candidates.sort_by(|x, y| y.0.total_cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        let mut used = vec![false; self.triangles.len()];
        let mut splits = 0;
        for (_, a, b) in candidates {
            let (Some(&t1), Some(&t2)) = (adj.owner.get(&(a, b)), adj.owner.get(&(b, a))) else {
                continue;
            };
            if used[t1] || used[t2] {
                continue;
            }
            used[t1] = true;
            used[t2] = true;
            let m = self.split(a, b, t1, t2);
            touched.extend([a, b, m]);
            splits += 1;
        }
        splits
    }

    /// Splits edge `(a, b)` (running `a → b` in `t1`, `b → a` in `t2`) exactly at
    /// its node; returns the new vertex.
    fn split(&mut self, a: u32, b: u32, t1: usize, t2: usize) -> u32 {
        self.split_at(a, b, t1, t2, 0.5)
    }

    /// Splits edge `(a, b)` at the point `s` of its curve (0 at `a`), exactly: a
    /// sub-triangle of a six-node triangle cut from a vertex to a point of the
    /// opposite edge is an affine image of the reference triangle, so its nodes
    /// (the curve at `s/2` and `(1 + s)/2`, the triangle's map at the middle of
    /// the new edge) give the same quadratic surface. `None` if the edge is not
    /// between two triangles.
    pub fn split_edge_at(&mut self, a: u32, b: u32, s: f64) -> Option<u32> {
        let owner = |p: u32, q: u32| {
            self.triangles
                .iter()
                .position(|t| (0..3).any(|i| t[i] == p && t[(i + 1) % 3] == q))
        };
        let (t1, t2) = (owner(a, b)?, owner(b, a)?);
        Some(self.split_at(a, b, t1, t2, s))
    }

    fn split_at(&mut self, a: u32, b: u32, t1: usize, t2: usize, s: f64) -> u32 {
        let m = self.points.len() as u32;
        let first_half = self.edge_curve(a, b, 0.5 * s);
        let second_half = self.edge_curve(a, b, 0.5 * (1.0 + s));
        let point = if s == 0.5 {
            self.edge_nodes[&key(a, b)]
        } else {
            self.edge_curve(a, b, s)
        };
        let halves: Vec<(usize, [u32; 3], Point)> = [t1, t2]
            .into_iter()
            .map(|t| {
                let tri = self.triangles[t];
                let i = (0..3)
                    .find(|&i| key(tri[i], tri[(i + 1) % 3]) == key(a, b))
                    .expect("the split edge is in the triangle");
                let r = [tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]];
                // The new vertex's weight on r[0] and r[1].
                let (w0, w1) = if r[0] == a {
                    (1.0 - s, s)
                } else {
                    (s, 1.0 - s)
                };
                (t, r, self.triangle_map(r, [0.5 * w0, 0.5 * w1, 0.5]))
            })
            .collect();
        self.points.push(point);
        self.edge_nodes.remove(&key(a, b));
        self.edge_nodes.insert(key(a, m), first_half);
        self.edge_nodes.insert(key(m, b), second_half);
        for (t, [p, q, c], towards_c) in halves {
            self.edge_nodes.insert(key(m, c), towards_c);
            self.triangles[t] = [p, m, c];
            self.triangles.push([m, q, c]);
        }
        m
    }

    /// Collapses edges shorter than [`COLLAPSE_LENGTH`]` h`, shortest first, with
    /// the checks of the module docs, one per neighbourhood per pass.
    fn collapse_pass(
        &mut self,
        size: &SizeField,
        reference: &ReferenceSurface,
        fixed: &[bool],
        touched: &mut HashSet<u32>,
    ) -> usize {
        let adj = Adjacency::new(self);
        let mut candidates: Vec<(f64, u32, u32)> = adj
            .owner
            .keys()
            .filter(|(a, b)| a < b)
            .map(|&(a, b)| (self.length(a, b), a, b))
            .filter(|(l, a, b)| {
                let mid = lerp3(self.points[*a as usize], self.points[*b as usize], 0.5);
                *l < COLLAPSE_LENGTH * size.at(mid)
            })
            .collect();
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        let mut locked = vec![false; self.points.len()];
        let mut collapses = 0;
        for (_, a, b) in candidates {
            if locked[a as usize] || locked[b as usize] {
                continue;
            }
            let (na, nb) = (adj.neighbours(self, a), adj.neighbours(self, b));
            // Keep the end point with more neighbours (or the fixed one), remove
            // the other; a fixed vertex never goes, nor is it joined to another.
            let (fa, fb) = (is_locked(fixed, a), is_locked(fixed, b));
            if fa && fb {
                continue;
            }
            let (keep, gone, n_keep, n_gone) = if fa || (!fb && na.len() >= nb.len()) {
                (a, b, &na, &nb)
            } else {
                (b, a, &nb, &na)
            };
            if is_locked(fixed, keep) && n_gone.iter().any(|&w| w != keep && is_locked(fixed, w)) {
                continue;
            }
            if self
                .try_collapse(size, &adj, keep, gone, n_keep, n_gone, reference)
                .is_some()
            {
                for v in n_keep.iter().chain(n_gone).chain([&keep, &gone]) {
                    locked[*v as usize] = true;
                }
                touched.extend(n_gone.iter().copied().chain([keep]));
                touched.remove(&gone);
                collapses += 1;
            }
        }
        collapses
    }

    #[allow(clippy::too_many_arguments)]
    fn try_collapse(
        &mut self,
        size: &SizeField,
        adj: &Adjacency,
        keep: u32,
        gone: u32,
        n_keep: &[u32],
        n_gone: &[u32],
        reference: &ReferenceSurface,
    ) -> Option<()> {
        let (t1, t2) = (
            *adj.owner.get(&(keep, gone))?,
            *adj.owner.get(&(gone, keep))?,
        );
        let c = third(self.triangles[t1], keep, gone);
        let d = third(self.triangles[t2], keep, gone);
        // Link condition: the end points share exactly the two opposite vertices.
        let common = n_keep
            .iter()
            .filter(|v| n_gone.binary_search(v).is_ok())
            .count();
        if common != 2 {
            return None;
        }
        for v in [c, d] {
            if adj.neighbours(self, v).len() <= 3 {
                return None;
            }
        }
        let pk = self.points[keep as usize];
        let mut renamed = Vec::new();
        for &t in &adj.around[gone as usize] {
            if t == t1 || t == t2 {
                continue;
            }
            let tri = self.triangles[t];
            let new = tri.map(|v| if v == gone { keep } else { v });
            let old_n = flat_normal(tri.map(|v| self.points[v as usize]));
            let new_n = flat_normal(new.map(|v| self.points[v as usize]));
            if !within_turn(old_n, new_n) {
                return None;
            }
            renamed.push((t, new));
        }
        // The new edges, with their nodes on the surface: none may want a split
        // (with some margin), or the next pass would undo the collapse.
        let mut new_edges = Vec::new();
        for &w in n_gone {
            if w == keep || w == c || w == d {
                continue;
            }
            let pw = self.points[w as usize];
            let node = reference.closest_point(lerp3(pk, pw, 0.5));
            if size.exceeds(pk, pw, node, COLLAPSE_MARGIN) {
                return None;
            }
            new_edges.push((key(keep, w), node));
        }
        for (t, new) in renamed {
            self.triangles[t] = new;
        }
        self.triangles[t1] = [u32::MAX; 3];
        self.triangles[t2] = [u32::MAX; 3];
        for &w in n_gone {
            self.edge_nodes.remove(&key(w, gone));
        }
        self.edge_nodes.extend(new_edges);
        Some(())
    }

    /// Flips edges to the Delaunay criterion (module docs), until none is left.
    fn flip_pass(
        &mut self,
        size: &SizeField,
        reference: &ReferenceSurface,
        fixed: &[bool],
        touched: &mut HashSet<u32>,
    ) -> usize {
        let mut adj = Adjacency::new(self);
        let mut queue: Vec<(u32, u32)> = adj.owner.keys().filter(|(a, b)| a < b).copied().collect();
        queue.sort_unstable();
        let max_flips = 4 * queue.len() + 10;
        let mut flips = 0;
        while let Some((a, b)) = queue.pop() {
            let (Some(&t1), Some(&t2)) = (adj.owner.get(&(a, b)), adj.owner.get(&(b, a))) else {
                continue;
            };
            let c = third(self.triangles[t1], a, b);
            let d = third(self.triangles[t2], b, a);
            if c == d
                || adj.owner.contains_key(&(c, d))
                || adj.owner.contains_key(&(d, c))
                || (is_locked(fixed, c) && is_locked(fixed, d))
            {
                continue;
            }
            let [pa, pb, pc, pd] = [a, b, c, d].map(|v| self.points[v as usize]);
            if angle(pc, pa, pb) + angle(pd, pb, pa) <= std::f64::consts::PI * (1.0 + 1e-9) {
                continue;
            }
            let (n1, n2) = (flat_normal([pa, pb, pc]), flat_normal([pb, pa, pd]));
            let (n3, n4) = (flat_normal([pa, pd, pc]), flat_normal([pd, pb, pc]));
            let keeps_side = [n3, n4]
                .iter()
                .all(|n| within_turn(*n, n1) && within_turn(*n, n2));
            if !within_turn(n1, n2) || !keeps_side {
                continue;
            }
            // A flip may make an edge up to the split thresholds (not beyond, or
            // the next split pass would undo it).
            let node = reference.closest_point(lerp3(pc, pd, 0.5));
            if size.exceeds(pc, pd, node, 1.0) {
                continue;
            }
            self.triangles[t1] = [a, d, c];
            self.triangles[t2] = [d, b, c];
            self.edge_nodes.remove(&key(a, b));
            self.edge_nodes.insert(key(c, d), node);
            adj.owner.remove(&(a, b));
            adj.owner.remove(&(b, a));
            for (e, t) in [
                ((a, d), t1),
                ((d, c), t1),
                ((c, a), t1),
                ((d, b), t2),
                ((b, c), t2),
                ((c, d), t2),
            ] {
                adj.owner.insert(e, t);
            }
            touched.extend([a, b, c, d]);
            flips += 1;
            if flips >= max_flips {
                break;
            }
            queue.extend([(a, d), (d, b), (b, c), (c, a)]);
        }
        flips
    }

    /// Moves each touched vertex halfway to the mean of its neighbours, back onto
    /// the reference surface; the nodes of its edges follow.
    fn smooth_pass(
        &mut self,
        size: &SizeField,
        reference: &ReferenceSurface,
        touched: &HashSet<u32>,
    ) -> usize {
        let adj = Adjacency::new(self);
        let mut order: Vec<u32> = touched.iter().copied().collect();
        order.sort_unstable();
        let mut moves = 0;
        for v in order {
            let ring = adj.neighbours(self, v);
            if ring.is_empty() {
                continue;
            }
            let p = self.points[v as usize];
            let mean: Point = std::array::from_fn(|k| {
                ring.iter()
                    .map(|&w| self.points[w as usize][k])
                    .sum::<f64>()
                    / ring.len() as f64
            });
            let target = reference.closest_point(lerp3(p, mean, 0.5));
            let keeps_shape = adj.around[v as usize].iter().all(|&t| {
                let tri = self.triangles[t];
                let at = |w: u32| {
                    if w == v {
                        target
                    } else {
                        self.points[w as usize]
                    }
                };
                within_turn(
                    flat_normal(tri.map(|w| self.points[w as usize])),
                    flat_normal(tri.map(at)),
                )
            });
            if !keeps_shape || norm(sub(target, p)) < 1e-12 {
                continue;
            }
            let nodes: Vec<Point> = ring
                .iter()
                .map(|&w| reference.closest_point(lerp3(target, self.points[w as usize], 0.5)))
                .collect();
            let acceptable = ring.iter().zip(&nodes).all(|(&w, &node)| {
                let pw = self.points[w as usize];
                // An edge already beyond the thresholds may stay so.
                !size.exceeds(target, pw, node, COLLAPSE_MARGIN)
                    || size.exceeds(p, pw, self.edge_nodes[&key(v, w)], COLLAPSE_MARGIN)
            });
            if !acceptable {
                continue;
            }
            self.points[v as usize] = target;
            for (&w, node) in ring.iter().zip(nodes) {
                self.edge_nodes.insert(key(v, w), node);
            }
            moves += 1;
        }
        moves
    }

    /// Drops removed triangles and unused points, renumbering the rest in order.
    fn compact(&mut self) {
        self.triangles.retain(|t| t[0] != u32::MAX);
        let mut used = vec![false; self.points.len()];
        for t in &self.triangles {
            for &v in t {
                used[v as usize] = true;
            }
        }
        let mut new_index = vec![u32::MAX; self.points.len()];
        let mut points = Vec::with_capacity(self.points.len());
        for (v, p) in self.points.iter().enumerate() {
            if used[v] {
                new_index[v] = points.len() as u32;
                points.push(*p);
            }
        }
        for t in &mut self.triangles {
            *t = t.map(|v| new_index[v as usize]);
        }
        self.edge_nodes = self
            .edge_nodes
            .iter()
            .filter(|([a, b], _)| used[*a as usize] && used[*b as usize])
            .map(|(&[a, b], &p)| (key(new_index[a as usize], new_index[b as usize]), p))
            .collect();
        self.points = points;
    }

    /// Shifts every node along its normal until the enclosed volume is `target`
    /// (to round-off; each shift gains about three digits).
    pub fn restore_volume(&mut self, target: f64) {
        self.restore_volume_fixing(target, &[]);
    }

    /// [`Self::restore_volume`] with the vertices marked in `fixed`, and the
    /// nodes of the edges between two of them, left where they are.
    pub fn restore_volume_fixing(&mut self, target: f64, fixed: &[bool]) {
        for _ in 0..VOLUME_ITERATIONS {
            if self.shift_to_volume(target, fixed) < 1e-14 {
                break;
            }
        }
    }

    /// Moves every node along its normal by `(V_target − V)/A` (`A` the area);
    /// returns `|V_target − V|/V_target` before the move.
    fn shift_to_volume(&mut self, target: f64, fixed: &[bool]) -> f64 {
        let mut vertex_normal = vec![[0.0; 3]; self.points.len()];
        let mut edge_normal: HashMap<[u32; 2], Point> = HashMap::new();
        let mut area = 0.0;
        for t in &self.triangles {
            let n = flat_normal(t.map(|v| self.points[v as usize]));
            area += 0.5 * norm(n);
            for i in 0..3 {
                let vn = &mut vertex_normal[t[i] as usize];
                let en = edge_normal
                    .entry(key(t[i], t[(i + 1) % 3]))
                    .or_insert([0.0; 3]);
                for k in 0..3 {
                    vn[k] += n[k];
                    en[k] += n[k];
                }
            }
        }
        let volume = enclosed_volume(&self.six_node());
        let miss = ((target - volume) / target).abs();
        if miss < 1e-14 {
            return miss;
        }
        let lambda = (target - volume) / area;
        let shift = |p: &mut Point, n: Point| {
            let m = norm(n);
            if m > 0.0 {
                for k in 0..3 {
                    p[k] += lambda * n[k] / m;
                }
            }
        };
        for (v, (p, n)) in self.points.iter_mut().zip(&vertex_normal).enumerate() {
            if !is_locked(fixed, v as u32) {
                shift(p, *n);
            }
        }
        for (e, p) in self.edge_nodes.iter_mut() {
            if !(is_locked(fixed, e[0]) && is_locked(fixed, e[1])) {
                shift(p, edge_normal[e]);
            }
        }
        miss
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::shape::shape_metrics;

    /// A sphere's icosahedral surface with edge nodes on the sphere, mapped by `f`.
    fn curved(edge: f64, f: impl Fn(Point) -> Point) -> CurvedSurface {
        let flat = SurfaceMesh::sphere([0.0; 3], 1.0, edge).expect("sphere");
        let edge_points: Vec<[Point; 3]> = flat
            .triangles
            .iter()
            .map(|t| {
                [(0, 1), (1, 2), (2, 0)].map(|(i, j)| {
                    let mid = lerp3(flat.points[t[i] as usize], flat.points[t[j] as usize], 0.5);
                    let r = norm(mid);
                    f(mid.map(|c| c / r))
                })
            })
            .collect();
        let points = flat.points.iter().map(|&p| f(p)).collect();
        CurvedSurface::from_six_node(points, flat.triangles, &edge_points)
    }

    fn check_closed_outward(s: &CurvedSurface) {
        let mut directed = HashSet::new();
        for t in &s.triangles {
            for i in 0..3 {
                assert!(directed.insert((t[i], t[(i + 1) % 3])), "edge used twice");
                assert!(
                    s.edge_node(t[i], t[(i + 1) % 3]).is_some(),
                    "edge without node"
                );
            }
        }
        assert!(
            directed.iter().all(|&(a, b)| directed.contains(&(b, a))),
            "not closed"
        );
        s.flat().check_closed_outward().expect("closed and outward");
    }

    #[test]
    fn a_fine_sphere_is_left_unchanged() {
        let mut s = curved(0.3, |p| p);
        let before = s.six_node();
        let report = s.remesh(0.3);
        assert!(!report.changed(), "{report:?}");
        assert_eq!(s.six_node(), before);
    }

    #[test]
    fn exact_splits_keep_the_surface() {
        // A target half the sphere's edge: only splits (all exact), no smoothing
        // counted as a change of the shape beyond the volume correction.
        let mut s = curved(0.5, |p| p);
        let m0 = shape_metrics(&s.six_node());
        let n0 = s.triangles.len();
        let report = s.remesh(0.25);
        check_closed_outward(&s);
        assert!(
            report.splits > 0 && s.triangles.len() > 2 * n0,
            "{report:?}"
        );
        let m1 = shape_metrics(&s.six_node());
        assert!(
            (m1.volume / m0.volume - 1.0).abs() < 1e-12,
            "{} {}",
            m0.volume,
            m1.volume
        );
        // Nodes stay on the old surface to the quadratic interpolation error.
        assert!(report.max_shift < 2e-3, "{report:?}");
        assert!(report.volume_change.abs() < 1e-3, "{report:?}");
    }

    #[test]
    fn a_stretched_ellipsoid_is_refined_at_its_tips() {
        // The sphere's triangulation stretched 2.5× along x: long, curved edges at
        // the tips, short ones round the waist.
        let stretch = |p: Point| [2.5 * p[0], p[1] / 2.5f64.sqrt(), p[2] / 2.5f64.sqrt()];
        let mut s = curved(0.3, stretch);
        let exact_volume = 4.0 / 3.0 * std::f64::consts::PI;
        let v0 = shape_metrics(&s.six_node()).volume;
        let h = 0.3;
        assert!(s.needs_remesh(h).is_some());
        let report = s.remesh(h);
        check_closed_outward(&s);
        assert!(report.splits > 0 && report.collapses > 0, "{report:?}");
        assert!(s.needs_remesh(h).is_none(), "{:?}", s.needs_remesh(h));
        let m = shape_metrics(&s.six_node());
        assert!((m.volume / v0 - 1.0).abs() < 1e-12);
        // Nodes on the ellipsoid: |q|² = 1 for q = stretch⁻¹(x).
        let on_ellipsoid = |p: Point| {
            let q = [p[0] / 2.5, p[1] * 2.5f64.sqrt(), p[2] * 2.5f64.sqrt()];
            (dot(q, q).sqrt() - 1.0).abs()
        };
        let worst = s
            .points
            .iter()
            .chain(s.edge_nodes.values())
            .map(|&p| on_ellipsoid(p))
            .fold(0.0, f64::max);
        assert!(worst < 5e-3, "worst distance from the ellipsoid {worst}");
        assert!((m.volume / exact_volume - 1.0).abs() < 2e-3);
        assert!(
            s.flat().min_angle_deg() > 15.0,
            "{}",
            s.flat().min_angle_deg()
        );
    }
}
