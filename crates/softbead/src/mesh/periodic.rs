//! Periodic identification of the box faces `x = ±Lx/2` and `z = ±Lz/2`.
//!
//! A vertex on the `x = +Lx/2` face is the image, under the translation by
//! `(Lx, 0, 0)`, of a vertex on `x = −Lx/2`; likewise in z. The *master* of a
//! vertex is found by undoing the x translation, then the z one (so the three
//! images of a corner line all land on the `x = −Lx/2, z = −Lz/2` one). An edge is
//! identified with another only when *both* its end points are images under the
//! same translation, i.e. when it lies in a periodic face; an edge merely touching
//! the face keeps its identity. This stays correct on meshes with only one or two
//! cells across the box, where identifying edges by their end points' masters
//! alone would merge distinct edges.

use super::{Point, TetMesh};
use std::collections::HashMap;

/// Errors found while pairing periodic faces.
#[derive(Debug, thiserror::Error)]
pub enum PeriodicError {
    /// A vertex on one periodic face has no partner on the opposite one.
    #[error("vertex {vertex} at {point:?} on the {face} face has no periodic partner: the opposite faces' triangulations differ")]
    Unmatched {
        /// The vertex without a partner.
        vertex: usize,
        /// Its coordinates.
        point: Point,
        /// Which face it lies on.
        face: &'static str,
    },
}

/// The periodic partner maps of a mesh's vertices.
#[derive(Clone, Debug)]
pub struct PeriodicMap {
    /// For a vertex on `x = +Lx/2`, its partner on `x = −Lx/2`; `u32::MAX` otherwise.
    x_partner: Vec<u32>,
    /// For a vertex on `z = +Lz/2`, its partner on `z = −Lz/2`; `u32::MAX` otherwise.
    z_partner: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl PeriodicMap {
    /// Pairs the vertices of opposite periodic faces of `mesh`.
    pub fn new(mesh: &TetMesh) -> Result<Self, PeriodicError> {
        let x_partner = partners(mesh, 0, 2, "x = +Lx/2")?;
        let z_partner = partners(mesh, 2, 0, "z = +Lz/2")?;
        Ok(PeriodicMap {
            x_partner,
            z_partner,
        })
    }

    /// A map with no identification (for meshes that are not periodic).
    pub fn none(num_vertices: usize) -> Self {
        PeriodicMap {
            x_partner: vec![NONE; num_vertices],
            z_partner: vec![NONE; num_vertices],
        }
    }

    /// The master of vertex `v`.
    pub fn master_vertex(&self, v: u32) -> u32 {
        let v = self.step(&self.x_partner, v);
        self.step(&self.z_partner, v)
    }

    /// The master of the edge `(a, b)` as an (unordered) vertex pair.
    pub fn master_edge(&self, a: u32, b: u32) -> [u32; 2] {
        let (mut a, mut b) = (a, b);
        for map in [&self.x_partner, &self.z_partner] {
            let (pa, pb) = (map[a as usize], map[b as usize]);
            if pa != NONE && pb != NONE {
                a = pa;
                b = pb;
            }
        }
        if a < b {
            [a, b]
        } else {
            [b, a]
        }
    }

    /// Number of vertices that are images of another one.
    pub fn num_slaves(&self) -> usize {
        (0..self.x_partner.len() as u32)
            .filter(|&v| self.master_vertex(v) != v)
            .count()
    }

    fn step(&self, map: &[u32], v: u32) -> u32 {
        match map[v as usize] {
            NONE => v,
            p => p,
        }
    }
}

/// Partners across the faces normal to `axis`; `other` is the second in-plane axis.
fn partners(
    mesh: &TetMesh,
    axis: usize,
    other: usize,
    face: &'static str,
) -> Result<Vec<u32>, PeriodicError> {
    let (lo, hi) = (mesh.domain.min(), mesh.domain.max());
    let tol = mesh.domain.tolerance() * 100.0;
    let quantum = 1e3 * tol;
    let key = |p: &Point| {
        [
            (p[1] / quantum).round() as i64,
            (p[other] / quantum).round() as i64,
        ]
    };
    let mut low: HashMap<[i64; 2], Vec<u32>> = HashMap::new();
    for (v, p) in mesh.vertices.iter().enumerate() {
        if (p[axis] - lo[axis]).abs() < tol {
            low.entry(key(p)).or_default().push(v as u32);
        }
    }
    let mut out = vec![NONE; mesh.vertices.len()];
    for (v, p) in mesh.vertices.iter().enumerate() {
        if (p[axis] - hi[axis]).abs() >= tol {
            continue;
        }
        let k = key(p);
        let found = (-1..=1)
            .flat_map(|di| (-1..=1).map(move |dj| [k[0] + di, k[1] + dj]))
            .filter_map(|kk| low.get(&kk))
            .flatten()
            .copied()
            .find(|&w| {
                let q = mesh.vertices[w as usize];
                (q[1] - p[1]).abs() < tol && (q[other] - p[other]).abs() < tol
            });
        match found {
            Some(w) => out[v] = w,
            None => {
                return Err(PeriodicError::Unmatched {
                    vertex: v,
                    point: *p,
                    face,
                })
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{structured::box_mesh, BoxDomain};

    #[test]
    fn corner_lands_on_lowest_corner_and_face_edges_pair() {
        let m = box_mesh(BoxDomain::new(2.0, 1.0, 2.0), [2, 1, 2], |_| false);
        let p = PeriodicMap::new(&m).unwrap();
        // (nx+1)(ny+1)(nz+1) = 18 vertices; masters: 2·2·2 = 8 distinct.
        let masters: std::collections::BTreeSet<_> = (0..m.num_vertices() as u32)
            .map(|v| p.master_vertex(v))
            .collect();
        assert_eq!(masters.len(), 2 * 2 * 2);
        for &v in &masters {
            let q = m.vertices[v as usize];
            assert!(q[0] < 0.999 && q[2] < 0.999);
        }
        // An edge from x = +1 to the interior is not merged with one from x = -1.
        let a = p.master_edge(1, 2); // (0,-.5,-1) — (1,-.5,-1)
        let b = p.master_edge(0, 1); // (-1,-.5,-1) — (0,-.5,-1)
        assert_ne!(a, b);
    }
}
