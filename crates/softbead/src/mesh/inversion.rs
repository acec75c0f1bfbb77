//! The inversion `P: x ↦ 2c − x` about the centre `c` of the box, and meshes that
//! it maps onto themselves.
//!
//! With a particle centred in the box on the mid-plane `y = 0`, `P` maps the box,
//! the walls and the shear flow onto themselves (docs/THEORY.md §3.1), so on a mesh
//! that `P` maps onto itself the discrete solution keeps the symmetry and the
//! particle stays on the mid-plane ([`super::symmetric`]). This module finds the
//! image of every vertex of such a mesh ([`Inversion::vertex_images`]), checks that
//! cells map onto cells, and restores the symmetry of the coordinates exactly where
//! a step that does not commute with `P` bit for bit (a vertex moved by an
//! iterative repair, a coordinate printed and read back) has left it to round-off
//! ([`Inversion::symmetrize`]): each pair `(v, P v)` takes the mean
//! `½ (x_v + P x_{Pv})` and its image.

use super::{BoxDomain, Point, QuadraticMesh};
use std::collections::HashMap;

/// The inversion about `centre`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inversion {
    /// The fixed point `c`.
    pub centre: Point,
}

/// Why a mesh is not mapped onto itself.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AsymmetryError {
    /// A point has no image among the points.
    #[error("the point at {point:?} has no image (within {tolerance:.1e}) under the inversion")]
    NoImage {
        /// The point.
        point: Point,
        /// The tolerance of the search.
        tolerance: f64,
    },
    /// The image of a cell (or triangle) is not one.
    #[error("the image of cell {cell} under the inversion is not a cell")]
    CellWithoutImage {
        /// The cell (or triangle).
        cell: usize,
    },
}

impl Inversion {
    /// The inversion about the centre of `domain` (`y = 0`).
    pub fn of_box(domain: &BoxDomain) -> Self {
        Inversion {
            centre: [domain.centre_xz[0], 0.0, domain.centre_xz[1]],
        }
    }

    /// `P x = c − (x − c)`.
    pub fn apply(&self, p: Point) -> Point {
        std::array::from_fn(|k| self.centre[k] - (p[k] - self.centre[k]))
    }

    /// `P v` for each of `points`: the index of the point within `tolerance` (in
    /// every coordinate) of its image.
    pub fn images(&self, points: &[Point], tolerance: f64) -> Result<Vec<u32>, AsymmetryError> {
        let images: Vec<Point> = points.iter().map(|&p| self.apply(p)).collect();
        match_points(&images, points, tolerance).map_err(|q| AsymmetryError::NoImage {
            point: self.apply(q),
            tolerance,
        })
    }

    /// The image of every vertex of `mesh` (within `tolerance`), after checking
    /// that the image of every cell is a cell of the same subdomain.
    pub fn vertex_images(
        &self,
        mesh: &QuadraticMesh,
        tolerance: f64,
    ) -> Result<Vec<u32>, AsymmetryError> {
        let lin = &mesh.linear;
        let image = self.images(&lin.vertices, tolerance)?;
        let sorted = |mut c: [u32; 4]| {
            c.sort_unstable();
            c
        };
        let cells: HashMap<[u32; 4], usize> = lin
            .cells
            .iter()
            .enumerate()
            .map(|(c, &cell)| (sorted(cell), c))
            .collect();
        for (c, cell) in lin.cells.iter().enumerate() {
            match cells.get(&sorted(cell.map(|v| image[v as usize]))) {
                Some(&d) if lin.cell_subdomain[d] == lin.cell_subdomain[c] => {}
                _ => return Err(AsymmetryError::CellWithoutImage { cell: c }),
            }
        }
        Ok(image)
    }

    /// Makes the geometry of `mesh` exactly symmetric: every vertex and edge node
    /// and its image take the mean of the two (module docs). `image` is
    /// [`Self::vertex_images`]'s; returns the largest distance a node moved.
    pub fn symmetrize(&self, mesh: &mut QuadraticMesh, image: &[u32]) -> f64 {
        let nv = mesh.num_vertices() as u32;
        let edge_of: HashMap<[u32; 2], u32> = mesh
            .edges
            .iter()
            .enumerate()
            .map(|(e, &pair)| (pair, nv + e as u32))
            .collect();
        let node_image = |n: u32| -> u32 {
            if n < nv {
                image[n as usize]
            } else {
                let [a, b] = mesh.edges[(n - nv) as usize].map(|v| image[v as usize]);
                edge_of[&[a.min(b), a.max(b)]]
            }
        };
        let images: Vec<u32> = (0..mesh.num_nodes() as u32).map(node_image).collect();
        let mut moved = 0.0f64;
        for (n, &m) in images.iter().enumerate() {
            let n = n as u32;
            if m < n {
                continue;
            }
            let (p, q) = (mesh.node(n), mesh.node(m));
            let mean: Point = if m == n {
                self.centre
            } else {
                let pq = self.apply(q);
                std::array::from_fn(|k| 0.5 * (p[k] + pq[k]))
            };
            moved = moved.max(super::norm(super::sub(mean, p)));
            *mesh.node_mut(n) = mean;
            if m != n {
                *mesh.node_mut(m) = self.apply(mean);
            }
        }
        moved
    }
}

/// For each of `queries`, the index of the point of `points` within `tolerance`
/// of it (in every coordinate); the first query without one is the error.
pub fn match_points(
    queries: &[Point],
    points: &[Point],
    tolerance: f64,
) -> Result<Vec<u32>, Point> {
    let index = PointIndex::new(points, tolerance);
    queries
        .iter()
        .map(|&q| index.find(q, points).ok_or(q))
        .collect()
}

/// Points found again by their quantised coordinates.
struct PointIndex {
    quantum: f64,
    tolerance: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl PointIndex {
    fn new(points: &[Point], tolerance: f64) -> Self {
        let quantum = 4.0 * tolerance;
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            cells
                .entry(p.map(|x| (x / quantum).floor() as i64))
                .or_default()
                .push(i as u32);
        }
        PointIndex {
            quantum,
            tolerance,
            cells,
        }
    }

    /// The point within the tolerance of `p`, if any.
    fn find(&self, p: Point, points: &[Point]) -> Option<u32> {
        let k = p.map(|x| (x / self.quantum).floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(ids) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &i in ids {
                        let q = points[i as usize];
                        if (0..3).all(|a| (q[a] - p[a]).abs() <= self.tolerance) {
                            return Some(i);
                        }
                    }
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::structured::box_mesh;

    #[test]
    fn a_symmetric_structured_mesh_pairs_and_a_perturbed_one_is_restored() {
        let domain = BoxDomain {
            centre_xz: [0.3, -0.7],
            ..BoxDomain::new(2.0, 2.0, 2.0)
        };
        // Kuhn cells share the main diagonal, which the inversion reverses.
        let lin = box_mesh(domain, [2, 3, 2], |p| p[1].abs() < 0.3);
        let mut mesh = QuadraticMesh::straight(lin);
        let inversion = Inversion::of_box(&domain);
        let image = inversion
            .vertex_images(&mesh, 1e-9)
            .unwrap_or_else(|e| panic!("{e}"));
        for (v, &w) in image.iter().enumerate() {
            assert_eq!(image[w as usize] as usize, v);
        }
        let n = mesh.num_nodes() as u32;
        mesh.node_mut(n - 1)[0] += 1e-12;
        let moved = inversion.symmetrize(&mut mesh, &image);
        assert!(moved > 0.0 && moved < 1e-12, "{moved}");
        for (v, &w) in image.iter().enumerate().filter(|&(v, &w)| v < w as usize) {
            let (p, q) = (mesh.linear.vertices[v], mesh.linear.vertices[w as usize]);
            assert_eq!(inversion.apply(p), q);
        }
    }
}
