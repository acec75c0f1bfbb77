//! Quadratic (P2, isoparametric) geometry on a tetrahedral mesh.
//!
//! Each cell has ten geometry nodes: its four vertices and its six edge nodes, in
//! the order drawn in [`crate::mesh`] (VTK's quadratic-tetrahedron order). Node
//! indices run over vertices first (`0..num_vertices`), then edges
//! (`num_vertices + e`). An edge node starts at the edge midpoint; on the particle
//! surface it is moved onto the exact surface (for the initial sphere, projected
//! radially), so the interface is represented to O(h³) and the element map
//! `x(ξ) = Σᵢ Nᵢ(ξ) xᵢ` is curved only in cells touching the surface.

use super::{Point, TaggedFace, TetMesh, TET_EDGES};
use std::collections::HashMap;

/// A tetrahedral mesh with P2 geometry.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct QuadraticMesh {
    /// Topology and vertex positions.
    pub linear: TetMesh,
    /// The mesh edges as vertex pairs (smaller index first).
    pub edges: Vec<[u32; 2]>,
    /// Positions of the edge nodes, one per edge.
    pub edge_points: Vec<Point>,
    /// The ten geometry nodes of each cell (vertices, then edges).
    pub cell_nodes: Vec<[u32; 10]>,
}

impl QuadraticMesh {
    /// P2 geometry with straight edges (every edge node at its midpoint).
    pub fn straight(linear: TetMesh) -> Self {
        let nv = linear.num_vertices() as u32;
        let mut edge_index: HashMap<[u32; 2], u32> = HashMap::with_capacity(linear.num_cells() * 2);
        let mut edges = Vec::new();
        let mut cell_nodes = Vec::with_capacity(linear.num_cells());
        for cell in &linear.cells {
            let mut nodes = [0u32; 10];
            nodes[..4].copy_from_slice(cell);
            for (k, [a, b]) in TET_EDGES.iter().enumerate() {
                let (va, vb) = (cell[*a], cell[*b]);
                let key = if va < vb { [va, vb] } else { [vb, va] };
                let e = *edge_index.entry(key).or_insert_with(|| {
                    edges.push(key);
                    (edges.len() - 1) as u32
                });
                nodes[4 + k] = nv + e;
            }
            cell_nodes.push(nodes);
        }
        let edge_points = edges
            .iter()
            .map(|&[a, b]| midpoint(linear.vertices[a as usize], linear.vertices[b as usize]))
            .collect();
        QuadraticMesh {
            linear,
            edges,
            edge_points,
            cell_nodes,
        }
    }

    /// P2 geometry whose particle-surface edge nodes are mapped by `onto_surface`
    /// (e.g. the radial projection onto the sphere) from the edge midpoints.
    pub fn curved(linear: TetMesh, onto_surface: impl Fn(Point) -> Point) -> Self {
        let mut m = QuadraticMesh::straight(linear);
        let mut moved = vec![false; m.edges.len()];
        for face in m.interface_faces() {
            for node in &m.face_nodes(&face)[3..] {
                let e = *node as usize - m.num_vertices();
                // An edge is shared by two interface faces: map it once.
                if !std::mem::replace(&mut moved[e], true) {
                    m.edge_points[e] = onto_surface(m.edge_points[e]);
                }
            }
        }
        m
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.linear.num_vertices()
    }

    /// Number of geometry nodes (vertices + edges).
    pub fn num_nodes(&self) -> usize {
        self.linear.num_vertices() + self.edges.len()
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.linear.num_cells()
    }

    /// Position of geometry node `n`.
    #[inline]
    pub fn node(&self, n: u32) -> Point {
        let nv = self.num_vertices();
        let n = n as usize;
        if n < nv {
            self.linear.vertices[n]
        } else {
            self.edge_points[n - nv]
        }
    }

    /// Mutable position of geometry node `n`.
    #[inline]
    pub fn node_mut(&mut self, n: u32) -> &mut Point {
        let nv = self.num_vertices();
        let n = n as usize;
        if n < nv {
            &mut self.linear.vertices[n]
        } else {
            &mut self.edge_points[n - nv]
        }
    }

    /// The ten node positions of cell `c`.
    #[inline]
    pub fn cell_geometry(&self, c: usize) -> [Point; 10] {
        self.cell_nodes[c].map(|n| self.node(n))
    }

    /// Whether cell `c` has all its edge nodes at the edge midpoints (affine map).
    pub fn is_affine(&self, c: usize) -> bool {
        let x = self.cell_geometry(c);
        let scale = super::norm(super::sub(x[1], x[0]));
        TET_EDGES.iter().enumerate().all(|(k, [a, b])| {
            super::norm(super::sub(x[4 + k], midpoint(x[*a], x[*b]))) <= 1e-12 * scale
        })
    }

    /// The interface faces (normal out of the particle).
    pub fn interface_faces(&self) -> Vec<TaggedFace> {
        self.linear.interface_faces()
    }

    /// The six-node triangles of `faces` ([`Self::face_nodes`]' positions), in
    /// their order.
    pub fn face_triangles(&self, faces: &[TaggedFace]) -> Vec<[Point; 6]> {
        faces
            .iter()
            .map(|f| self.face_nodes(f).map(|n| self.node(n)))
            .collect()
    }

    /// The six geometry nodes of a face: its three vertices, then the edge nodes of
    /// the edges (0,1), (1,2), (2,0) of the triangle (VTK's quadratic-triangle order).
    pub fn face_nodes(&self, face: &TaggedFace) -> [u32; 6] {
        let cell = self.linear.cells[face.cell as usize];
        let nodes = &self.cell_nodes[face.cell as usize];
        let local = face
            .vertices
            .map(|v| cell.iter().position(|&w| w == v).unwrap());
        let edge = |a: usize, b: usize| {
            let k = TET_EDGES
                .iter()
                .position(|e| (e[0] == a && e[1] == b) || (e[0] == b && e[1] == a))
                .unwrap();
            nodes[4 + k]
        };
        [
            face.vertices[0],
            face.vertices[1],
            face.vertices[2],
            edge(local[0], local[1]),
            edge(local[1], local[2]),
            edge(local[2], local[0]),
        ]
    }
}

fn midpoint(a: Point, b: Point) -> Point {
    [
        0.5 * (a[0] + b[0]),
        0.5 * (a[1] + b[1]),
        0.5 * (a[2] + b[2]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{structured::box_mesh, BoxDomain};

    #[test]
    fn edges_are_shared_and_counted_once() {
        let m = QuadraticMesh::straight(box_mesh(BoxDomain::new(1.0, 1.0, 1.0), [1, 1, 1], |_| {
            false
        }));
        // A Kuhn-cut cube: 12 cube edges + 6 face diagonals + 1 main diagonal.
        assert_eq!(m.edges.len(), 19);
        assert!((0..m.num_cells()).all(|c| m.is_affine(c)));
    }
}
