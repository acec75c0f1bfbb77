//! Tetrahedral meshes of the sheared periodic box.
//!
//! A mesh is *topology* (cells as vertex quadruples, fixed between remeshes) plus
//! *geometry* (vertex coordinates, moved by the ALE step). The box is
//! `[-Lx/2, Lx/2] × [-H/2, H/2] × [-Lz/2, Lz/2]`; walls at `y = ±H/2`, periodic in
//! `x` and `z`. Opposite periodic faces carry identical triangulations, but their
//! vertices are stored twice (once on each face); [`periodic`] identifies them.
//!
//! Reference tetrahedron and its local numbering (vertices, then edges, VTK order):
//!
//! ```text
//!            3                     edges (P2 nodes 4..9):
//!           /|\                      4: (0,1)   5: (1,2)   6: (0,2)
//!          / | \                     7: (0,3)   8: (1,3)   9: (2,3)
//!         7  |  9
//!        /   8   \                 reference coordinates ξ ∈ {ξ1,ξ2,ξ3 ≥ 0, Σ ≤ 1}:
//!       0 ---|6-- 2                  0 = (0,0,0), 1 = (1,0,0), 2 = (0,1,0), 3 = (0,0,1)
//!        \   |   /
//!         4  |  5
//!          \ | /
//!            1
//! ```
//!
//! Cells are stored positively oriented: `det[x1−x0, x2−x0, x3−x0] > 0`.

pub mod bins;
pub mod edge_removal;
mod error;
pub mod gmsh;
pub mod inversion;
pub mod mesher;
pub mod periodic;
pub mod quadratic;
pub mod quality;
pub mod structured;
pub mod surface;
pub mod symmetric;
pub mod symmetric_remesh;

pub use quadratic::QuadraticMesh;

use std::collections::HashMap;

/// Faces seen once so far, keyed by their sorted vertices, as (cell, local face).
type OpenFaces = HashMap<[u32; 3], (u32, u8)>;

/// A point in 3D space.
pub type Point = [f64; 3];

/// Local vertex pairs of the six edges, in the P2/VTK node order 4..9.
pub const TET_EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]];

/// Local vertex triples of the four faces; face `i` is opposite vertex `i`, ordered
/// so that its normal by the right-hand rule points out of the cell.
pub const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Which phase a cell belongs to.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum Subdomain {
    /// The suspending liquid.
    Matrix = 0,
    /// The elastic particle.
    Particle = 1,
}

impl Subdomain {
    /// Both subdomains, in index order.
    pub const ALL: [Subdomain; 2] = [Subdomain::Matrix, Subdomain::Particle];

    /// Index 0 (matrix) or 1 (particle).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What a boundary or interface face is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaceTag {
    /// `y = -H/2`, moving with velocity `-u_w` along x.
    LowerWall,
    /// `y = +H/2`, moving with velocity `+u_w` along x.
    UpperWall,
    /// `x = -Lx/2` (periodic partner of [`FaceTag::XMax`]).
    XMin,
    /// `x = +Lx/2`.
    XMax,
    /// `z = -Lz/2` (periodic partner of [`FaceTag::ZMax`]).
    ZMin,
    /// `z = +Lz/2`.
    ZMax,
    /// The particle surface: shared by a matrix cell and a particle cell.
    Interface,
}

/// The sheared box: centred at the origin in y; its x and z extent may be
/// translated with the particle (ALE), so the centre is stored.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoxDomain {
    /// Periodic length along the flow, Lx (in particle radii).
    pub length_x: f64,
    /// Wall separation H (in particle radii).
    pub height: f64,
    /// Periodic length along the vorticity, Lz (in particle radii).
    pub length_z: f64,
    /// Centre of the box in x and z (y is always 0).
    pub centre_xz: [f64; 2],
}

impl BoxDomain {
    /// A box centred at the origin.
    pub fn new(length_x: f64, height: f64, length_z: f64) -> Self {
        BoxDomain {
            length_x,
            height,
            length_z,
            centre_xz: [0.0, 0.0],
        }
    }

    /// Lower corner.
    pub fn min(&self) -> Point {
        [
            self.centre_xz[0] - 0.5 * self.length_x,
            -0.5 * self.height,
            self.centre_xz[1] - 0.5 * self.length_z,
        ]
    }

    /// Upper corner.
    pub fn max(&self) -> Point {
        [
            self.centre_xz[0] + 0.5 * self.length_x,
            0.5 * self.height,
            self.centre_xz[1] + 0.5 * self.length_z,
        ]
    }

    /// Volume Lx·H·Lz.
    pub fn volume(&self) -> f64 {
        self.length_x * self.height * self.length_z
    }

    /// A length scale for geometric tolerances.
    pub fn tolerance(&self) -> f64 {
        1e-9 * self.length_x.max(self.height).max(self.length_z)
    }

    /// The boundary plane a face with these vertices lies on, if any.
    pub fn classify_face(&self, pts: [Point; 3]) -> Option<FaceTag> {
        let (lo, hi, tol) = (self.min(), self.max(), self.tolerance());
        let all = |axis: usize, value: f64| pts.iter().all(|p| (p[axis] - value).abs() < tol);
        if all(1, lo[1]) {
            Some(FaceTag::LowerWall)
        } else if all(1, hi[1]) {
            Some(FaceTag::UpperWall)
        } else if all(0, lo[0]) {
            Some(FaceTag::XMin)
        } else if all(0, hi[0]) {
            Some(FaceTag::XMax)
        } else if all(2, lo[2]) {
            Some(FaceTag::ZMin)
        } else if all(2, hi[2]) {
            Some(FaceTag::ZMax)
        } else {
            None
        }
    }
}

/// A tagged face of the mesh: three vertices and the cell it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaggedFace {
    /// Global vertex indices, ordered so the normal points out of `cell`.
    pub vertices: [u32; 3],
    /// The cell owning the face (for the interface: the particle cell).
    pub cell: u32,
    /// Which local face of `cell` this is (opposite local vertex `local`).
    pub local: u8,
    /// What the face is.
    pub tag: FaceTag,
}

/// A linear (P1) tetrahedral mesh of the box with subdomain tags.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TetMesh {
    /// The box the mesh fills.
    pub domain: BoxDomain,
    /// Vertex coordinates.
    pub vertices: Vec<Point>,
    /// Cells as four vertex indices, positively oriented.
    pub cells: Vec<[u32; 4]>,
    /// Subdomain of each cell.
    pub cell_subdomain: Vec<Subdomain>,
}

impl TetMesh {
    /// Builds a mesh, reorienting negatively oriented cells.
    pub fn new(
        domain: BoxDomain,
        vertices: Vec<Point>,
        mut cells: Vec<[u32; 4]>,
        cell_subdomain: Vec<Subdomain>,
    ) -> Self {
        assert_eq!(cells.len(), cell_subdomain.len());
        for c in cells.iter_mut() {
            let p = c.map(|v| vertices[v as usize]);
            if signed_volume(p[0], p[1], p[2], p[3]) < 0.0 {
                c.swap(2, 3);
            }
        }
        TetMesh {
            domain,
            vertices,
            cells,
            cell_subdomain,
        }
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.cells.len()
    }

    /// The four vertex coordinates of cell `c`.
    pub fn cell_points(&self, c: usize) -> [Point; 4] {
        self.cells[c].map(|v| self.vertices[v as usize])
    }

    /// A per-cell value from a per-subdomain one (`[matrix, particle]`).
    pub fn per_subdomain(&self, values: [f64; 2]) -> Vec<f64> {
        self.cell_subdomain
            .iter()
            .map(|s| values[s.index()])
            .collect()
    }

    /// Number of cells in each subdomain.
    pub fn num_cells_per_subdomain(&self) -> [usize; 2] {
        let mut n = [0; 2];
        for s in &self.cell_subdomain {
            n[s.index()] += 1;
        }
        n
    }

    /// All boundary faces (walls, periodic faces) and the interface faces, tagged.
    ///
    /// Interface faces are listed once, owned by the particle cell, with the normal
    /// pointing out of the particle. Tags are derived from geometry (the planes of
    /// the box) and from the subdomain tags, so no mesher has to carry them.
    pub fn tagged_faces(&self) -> Vec<TaggedFace> {
        let (mut out, unmatched) = self.match_faces();
        let mut rest: Vec<_> = unmatched.into_iter().collect();
        rest.sort_unstable_by_key(|(k, _)| *k);
        for (_, (c, l)) in rest {
            let face = self.face_of(c, l, FaceTag::Interface);
            let pts = face.vertices.map(|v| self.vertices[v as usize]);
            let tag = self.domain.classify_face(pts).unwrap_or_else(|| {
                panic!("mesh has a boundary face off the box: {pts:?} (cell {c})")
            });
            out.push(TaggedFace { tag, ..face });
        }
        out
    }

    /// The interface faces alone, as in [`Self::tagged_faces`] (once each, owned
    /// by the particle cell, normal out of the particle, in the same order).
    pub fn interface_faces(&self) -> Vec<TaggedFace> {
        self.match_faces().0
    }

    /// Pairs the cells' faces: the interface faces (in the order of their
    /// second cell), and the faces without a partner (the box's), keyed by
    /// their sorted vertices, as (cell, local face).
    fn match_faces(&self) -> (Vec<TaggedFace>, OpenFaces) {
        let mut map = OpenFaces::with_capacity(2 * self.cells.len());
        let mut out = Vec::new();
        for (c, cell) in self.cells.iter().enumerate() {
            for (l, f) in TET_FACES.iter().enumerate() {
                let mut key = [cell[f[0]], cell[f[1]], cell[f[2]]];
                key.sort_unstable();
                match map.remove(&key) {
                    None => {
                        map.insert(key, (c as u32, l as u8));
                    }
                    Some((other, lo)) => {
                        let (sa, sb) =
                            (self.cell_subdomain[c], self.cell_subdomain[other as usize]);
                        if sa != sb {
                            let (pc, pl) = if sa == Subdomain::Particle {
                                (c as u32, l as u8)
                            } else {
                                (other, lo)
                            };
                            out.push(self.face_of(pc, pl, FaceTag::Interface));
                        }
                    }
                }
            }
        }
        (out, map)
    }

    fn face_of(&self, c: u32, l: u8, tag: FaceTag) -> TaggedFace {
        let cell = self.cells[c as usize];
        let f = TET_FACES[l as usize];
        TaggedFace {
            vertices: [cell[f[0]], cell[f[1]], cell[f[2]]],
            cell: c,
            local: l,
            tag,
        }
    }
}

/// Signed volume of a tetrahedron (positive when `(p1−p0, p2−p0, p3−p0)` is right-handed).
pub fn signed_volume(p0: Point, p1: Point, p2: Point, p3: Point) -> f64 {
    let a = sub(p1, p0);
    let b = sub(p2, p0);
    let c = sub(p3, p0);
    dot(a, cross(b, c)) / 6.0
}

/// `a − b`.
#[inline]
pub fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a · b`.
#[inline]
pub fn dot(a: Point, b: Point) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
#[inline]
pub fn cross(a: Point, b: Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm.
#[inline]
pub fn norm(a: Point) -> f64 {
    dot(a, a).sqrt()
}

/// Distance `t > 0` along the ray `origin + t·direction` to the triangle `x`
/// (Möller–Trumbore), if the ray hits it.
pub fn ray_triangle(origin: Point, direction: Point, x: [Point; 3]) -> Option<f64> {
    let (e1, e2) = (sub(x[1], x[0]), sub(x[2], x[0]));
    let p = cross(direction, e2);
    let det = dot(e1, p);
    if det.abs() < 1e-300 {
        return None;
    }
    let s = sub(origin, x[0]);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let v = dot(direction, q) / det;
    let t = dot(e2, q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}
