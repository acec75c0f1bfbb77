//! Degree-of-freedom maps: a flat `num_cells × dofs_per_cell` array of global
//! scalar dof indices.
//!
//! - P2 (velocity, per component): one dof per geometry node, with the nodes of
//!   the `x = +Lx/2` and `z = +Lz/2` faces identified with their periodic masters
//!   ([`PeriodicMap`]).
//! - P1 (pressure, stress): one dof per vertex, identified periodically; with
//!   `split_by_subdomain`, vertices on the particle surface carry one dof per
//!   subdomain, so the field is continuous inside each subdomain and may jump
//!   across the surface (the normal extra stress jumps there, and so does the
//!   pressure).
//!
//! Dofs are numbered in increasing order of their master node, which keeps the
//! mesh's locality in the matrices.

use crate::mesh::{periodic::PeriodicMap, QuadraticMesh, Subdomain};
use std::collections::HashMap;

/// Cell-to-dof map of one scalar field.
#[derive(Clone, Debug)]
pub struct DofMap {
    dofs_per_cell: usize,
    cell_dofs: Vec<u32>,
    num_dofs: usize,
}

impl DofMap {
    /// A dofmap from a flat cell-dof array.
    pub fn from_parts(dofs_per_cell: usize, cell_dofs: Vec<u32>, num_dofs: usize) -> Self {
        assert_eq!(cell_dofs.len() % dofs_per_cell, 0);
        debug_assert!(cell_dofs.iter().all(|&d| (d as usize) < num_dofs));
        DofMap {
            dofs_per_cell,
            cell_dofs,
            num_dofs,
        }
    }

    /// Dofs per cell.
    pub fn dofs_per_cell(&self) -> usize {
        self.dofs_per_cell
    }

    /// Total number of dofs.
    pub fn num_dofs(&self) -> usize {
        self.num_dofs
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.cell_dofs.len() / self.dofs_per_cell
    }

    /// The dofs of cell `c`, in local node order.
    #[inline]
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.cell_dofs[c * self.dofs_per_cell..(c + 1) * self.dofs_per_cell]
    }

    /// The flat cell-dof array.
    pub fn cell_dofs(&self) -> &[u32] {
        &self.cell_dofs
    }
}

/// The P2 scalar dofmap and, for every geometry node, its dof.
pub fn p2_dofmap(mesh: &QuadraticMesh, periodic: &PeriodicMap) -> (DofMap, Vec<u32>) {
    let nv = mesh.num_vertices();
    let edge_index: HashMap<[u32; 2], u32> = mesh
        .edges
        .iter()
        .enumerate()
        .map(|(e, &k)| (k, e as u32))
        .collect();
    // Master node of every geometry node.
    let master: Vec<u32> = (0..mesh.num_nodes())
        .map(|n| {
            if n < nv {
                periodic.master_vertex(n as u32)
            } else {
                let [a, b] = mesh.edges[n - nv];
                let key = periodic.master_edge(a, b);
                nv as u32 + edge_index[&key]
            }
        })
        .collect();
    let node_dof = number_masters(&master);
    let num_dofs = node_dof.iter().map(|&d| d as usize + 1).max().unwrap_or(0);
    let cell_dofs = mesh
        .cell_nodes
        .iter()
        .flat_map(|nodes| nodes.map(|n| node_dof[n as usize]))
        .collect();
    (
        DofMap {
            dofs_per_cell: 10,
            cell_dofs,
            num_dofs,
        },
        node_dof,
    )
}

/// The P1 scalar dofmap; with `split_by_subdomain` the dofs of surface vertices
/// are doubled (one per subdomain). Also returns, per dof, its master vertex and
/// subdomain.
pub fn p1_dofmap(
    mesh: &QuadraticMesh,
    periodic: &PeriodicMap,
    split_by_subdomain: bool,
) -> (DofMap, Vec<(u32, Subdomain)>) {
    let lin = &mesh.linear;
    let mut index: HashMap<(u32, Subdomain), u32> = HashMap::new();
    let mut keys: Vec<(u32, Subdomain)> = Vec::new();
    for (c, cell) in lin.cells.iter().enumerate() {
        let s = if split_by_subdomain {
            lin.cell_subdomain[c]
        } else {
            Subdomain::Matrix
        };
        for &v in cell {
            let key = (periodic.master_vertex(v), s);
            index.entry(key).or_insert_with(|| {
                keys.push(key);
                0
            });
        }
    }
    keys.sort_unstable();
    for (d, k) in keys.iter().enumerate() {
        index.insert(*k, d as u32);
    }
    let cell_dofs = lin
        .cells
        .iter()
        .enumerate()
        .flat_map(|(c, cell)| {
            let s = if split_by_subdomain {
                lin.cell_subdomain[c]
            } else {
                Subdomain::Matrix
            };
            let index = &index;
            cell.map(move |v| index[&(periodic.master_vertex(v), s)])
        })
        .collect();
    let num_dofs = keys.len();
    (
        DofMap {
            dofs_per_cell: 4,
            cell_dofs,
            num_dofs,
        },
        keys,
    )
}

/// Numbers the distinct masters 0, 1, … in increasing order of master index.
fn number_masters(master: &[u32]) -> Vec<u32> {
    let mut is_master = vec![false; master.len()];
    for &m in master {
        is_master[m as usize] = true;
    }
    let mut dof_of_master = vec![u32::MAX; master.len()];
    let mut next = 0u32;
    for (n, &flag) in is_master.iter().enumerate() {
        if flag {
            dof_of_master[n] = next;
            next += 1;
        }
    }
    master.iter().map(|&m| dof_of_master[m as usize]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{structured::box_mesh, BoxDomain};

    #[test]
    fn periodic_counts_on_a_box() {
        let (nx, ny, nz) = (3, 2, 4);
        let lin = box_mesh(BoxDomain::new(3.0, 2.0, 4.0), [nx, ny, nz], |p| {
            p[0].abs() < 0.5 && p[2].abs() < 0.5
        });
        let mesh = QuadraticMesh::straight(lin);
        let per = PeriodicMap::new(&mesh.linear).unwrap();
        let (p2, _) = p2_dofmap(&mesh, &per);
        // P2 nodes of a periodic grid = nodes of the refined grid with x, z periodic.
        assert_eq!(p2.num_dofs(), (2 * nx) * (2 * ny + 1) * (2 * nz));
        let (p1, _) = p1_dofmap(&mesh, &per, false);
        assert_eq!(p1.num_dofs(), nx * (ny + 1) * nz);
        let (p1s, keys) = p1_dofmap(&mesh, &per, true);
        let doubled = keys.iter().filter(|k| k.1 == Subdomain::Particle).count();
        let interface = keys
            .iter()
            .filter(|k| k.1 == Subdomain::Particle && keys.contains(&(k.0, Subdomain::Matrix)))
            .count();
        assert!(doubled > 0 && interface > 0 && p1s.num_dofs() == p1.num_dofs() + interface);
    }
}
