//! P1 fields living in one subdomain (the particle's `B`, the liquid's
//! conformation, the velocity-gradient projection `G`), continuous inside it and
//! independent of the other side of the particle surface.
//!
//! A [`SubdomainSpace`] lists the cells of the subdomain and numbers the
//! (periodically identified) vertices they touch. It also carries the mass matrix
//! pattern and a cell colouring for threaded assembly of its operators.

use super::assembly::Colouring;
use super::dofmap::DofMap;
use crate::la::SparsityPattern;
use crate::mesh::{periodic::PeriodicMap, QuadraticMesh, Subdomain};
use std::sync::Arc;

/// P1 dofs on the cells of one subdomain.
pub struct SubdomainSpace {
    /// Which subdomain.
    pub subdomain: Subdomain,
    /// The mesh cells of the subdomain, in mesh order.
    pub cells: Vec<u32>,
    /// For each mesh cell, its index in `cells`, or `u32::MAX` outside the subdomain.
    pub local_cell: Vec<u32>,
    /// Cell-to-dof map over `cells` (local cell index `k` is mesh cell `cells[k]`).
    pub dofmap: DofMap,
    /// The master vertex of each dof.
    pub vertex: Vec<u32>,
    /// For each mesh vertex, its dof (through its periodic master), or `u32::MAX`.
    pub dof_of_vertex: Vec<u32>,
    /// Colouring of the local cells.
    pub colouring: Colouring,
    /// Pattern of P1–P1 operators (mass, transport).
    pub pattern: Arc<SparsityPattern>,
}

impl SubdomainSpace {
    /// The P1 space on the cells of `subdomain`.
    pub fn new(mesh: &QuadraticMesh, periodic: &PeriodicMap, subdomain: Subdomain) -> Self {
        let lin = &mesh.linear;
        let cells: Vec<u32> = (0..lin.num_cells() as u32)
            .filter(|&c| lin.cell_subdomain[c as usize] == subdomain)
            .collect();
        let mut local_cell = vec![u32::MAX; lin.num_cells()];
        for (k, &c) in cells.iter().enumerate() {
            local_cell[c as usize] = k as u32;
        }
        let mut dof_of_master = vec![u32::MAX; lin.num_vertices()];
        let mut used = vec![false; lin.num_vertices()];
        for &c in &cells {
            for &v in &lin.cells[c as usize] {
                used[periodic.master_vertex(v) as usize] = true;
            }
        }
        let mut vertex = Vec::new();
        for (v, &u) in used.iter().enumerate() {
            if u {
                dof_of_master[v] = vertex.len() as u32;
                vertex.push(v as u32);
            }
        }
        let dof_of_vertex: Vec<u32> = (0..lin.num_vertices() as u32)
            .map(|v| dof_of_master[periodic.master_vertex(v) as usize])
            .collect();
        let cell_dofs: Vec<u32> = cells
            .iter()
            .flat_map(|&c| lin.cells[c as usize].map(|v| dof_of_vertex[v as usize]))
            .collect();
        let dofmap = DofMap::from_parts(4, cell_dofs, vertex.len());
        let colouring = Colouring::new(dofmap.cell_dofs(), 4, dofmap.num_dofs());
        let mut rows = vec![Vec::new(); dofmap.num_dofs()];
        for k in 0..dofmap.num_cells() {
            let d = dofmap.cell(k);
            for &a in d {
                rows[a as usize].extend_from_slice(d);
            }
        }
        let pattern = Arc::new(SparsityPattern::from_rows(dofmap.num_dofs(), rows));
        SubdomainSpace {
            subdomain,
            cells,
            local_cell,
            dofmap,
            vertex,
            dof_of_vertex,
            colouring,
            pattern,
        }
    }

    /// Number of dofs.
    pub fn num_dofs(&self) -> usize {
        self.dofmap.num_dofs()
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.cells.len()
    }
}
