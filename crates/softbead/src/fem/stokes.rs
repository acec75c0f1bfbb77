//! Taylor–Hood P2–P1 discretisation of Stokes flow with piecewise-constant viscosity.
//!
//! Find `u ∈ [P2]³` (with `u = g` on the Dirichlet boundary) and `p ∈ P1` (continuous
//! in each subdomain, discontinuous across the particle surface) such that for all
//! `v` vanishing on the Dirichlet boundary and all `q`
//!
//! ```text
//!   ∫ 2μ ε(u):ε(v) − ∫ p ∇·v = ∫ f·v − ∫ s:∇v        (momentum)
//!                  − ∫ q ∇·u = 0                    (continuity)
//! ```
//!
//! `s` is an optional given tensor per quadrature point (an explicit stress, such
//! as the elastic or polymer stress of the time step); the surface terms vanish on
//! periodic faces and walls. The unknowns are ordered velocity first — three
//! interleaved components per free P2 node — then pressure, giving the symmetric
//! saddle-point matrix `[A Bᵀ; B 0]`. Dirichlet dofs are eliminated (their columns
//! move to the right-hand side). The pressure level is fixed by pinning one dof
//! when [`PressureLevel::Pin`] is requested; otherwise the system is singular
//! (constants) and the caller removes that null space.

use super::assembly::{assemble, Colouring, LocalBlock, SharedTarget};
use super::dofmap::{p1_dofmap, p2_dofmap, DofMap};
use super::element::{MapAtPoint, Tabulation, P2_NODES};
use super::quadrature::Quadrature;
use crate::la::{CsrMatrix, SparsityPattern};
use crate::mesh::{periodic::PeriodicMap, Point, QuadraticMesh, Subdomain};
use crate::tensor::Sym3;
use rayon::prelude::*;
use std::sync::Arc;

/// Marker for a velocity dof with a prescribed value.
pub const FIXED: u32 = u32::MAX;

/// How the pressure's additive constant is fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PressureLevel {
    /// Pressure dof 0 is set to zero (for direct solvers).
    Pin,
    /// Left free; the system has the constant pressure in its null space.
    Free,
}

/// The discrete spaces and the fixed structure of the Stokes system on one mesh.
pub struct StokesSpace {
    /// P2 scalar dofmap (one dof per node and component).
    pub velocity: DofMap,
    /// The velocity dof of every geometry node.
    pub node_dof: Vec<u32>,
    /// P1 pressure dofmap, split across the particle surface.
    pub pressure: DofMap,
    /// For each pressure dof: its master vertex and subdomain.
    pub pressure_keys: Vec<(u32, Subdomain)>,
    /// For each velocity node dof: its position (of the master node).
    pub velocity_position: Vec<Point>,
    /// For each velocity node dof: its block index in the system, or [`FIXED`].
    pub velocity_block: Vec<u32>,
    /// Number of free velocity nodes (the system has three unknowns per node).
    pub num_free_nodes: usize,
    /// How the pressure level is fixed.
    pub pressure_level: PressureLevel,
    /// Cell colouring for threaded assembly.
    pub colouring: Colouring,
    /// Sparsity of the saddle-point matrix.
    pub pattern: Arc<SparsityPattern>,
    /// Where each cell's local matrix lands in the pattern ([`CellScatter`]).
    scatter: Vec<CellScatter>,
}

/// Where one cell's local saddle-point matrix lands in the system's pattern,
/// found once per mesh by searching the pattern and used by every assembly.
///
/// The three rows of a velocity node share one column list, and the three columns
/// of a node are adjacent, so one offset per node pair locates nine entries.
/// [`NOT_ASSEMBLED`] marks a prescribed node or the pinned pressure.
#[derive(Clone)]
struct CellScatter {
    /// `[i][j]`: offset of node `j`'s first column within the rows of node `i`.
    velocity: [[u32; P2_NODES]; P2_NODES],
    /// `[i][k]`: offset of pressure `k`'s column within the rows of node `i`.
    gradient: [[u32; 4]; P2_NODES],
    /// `[i][k]`: position of the entry (pressure `k`, node `i`'s first column).
    divergence: [[u32; 4]; P2_NODES],
}

/// Marks an entry of [`CellScatter`] that is not assembled.
const NOT_ASSEMBLED: u32 = u32::MAX;

impl StokesSpace {
    /// Builds the spaces on `mesh`; velocity nodes at which `is_dirichlet(x)` holds
    /// are prescribed.
    pub fn new(
        mesh: &QuadraticMesh,
        periodic: &PeriodicMap,
        is_dirichlet: impl Fn(Point) -> bool,
        pressure_level: PressureLevel,
    ) -> Self {
        let (velocity, node_dof) = p2_dofmap(mesh, periodic);
        let (pressure, pressure_keys) = p1_dofmap(mesh, periodic, true);
        let mut velocity_position = vec![[0.0; 3]; velocity.num_dofs()];
        let mut seen = vec![false; velocity.num_dofs()];
        for (n, &d) in node_dof.iter().enumerate() {
            if !seen[d as usize] {
                seen[d as usize] = true;
                velocity_position[d as usize] = mesh.node(n as u32);
            }
        }
        let mut velocity_block = vec![FIXED; velocity.num_dofs()];
        let mut num_free_nodes = 0;
        for (d, x) in velocity_position.iter().enumerate() {
            if !is_dirichlet(*x) {
                velocity_block[d] = num_free_nodes as u32;
                num_free_nodes += 1;
            }
        }
        let colouring = Colouring::new(velocity.cell_dofs(), P2_NODES, velocity.num_dofs());
        let pattern = Arc::new(saddle_point_pattern(
            &velocity,
            &velocity_block,
            num_free_nodes,
            &pressure,
        ));
        let mut space = StokesSpace {
            velocity,
            node_dof,
            pressure,
            pressure_keys,
            velocity_position,
            velocity_block,
            num_free_nodes,
            pressure_level,
            colouring,
            pattern,
            scatter: Vec::new(),
        };
        space.scatter = space.cell_scatter();
        space
    }

    /// The [`CellScatter`] of every cell.
    fn cell_scatter(&self) -> Vec<CellScatter> {
        let pattern = self.pattern.as_ref();
        assert!(
            u32::try_from(pattern.nnz()).is_ok(),
            "matrix too large for u32 positions"
        );
        let row_ptr = pattern.row_ptr();
        let nu = self.num_velocity_unknowns();
        let pinned = self.pinned_unknown();
        let position = |i: usize, j: usize| {
            pattern.position(i, j as u32).expect("entry in the pattern") as u32
        };
        (0..self.velocity.num_cells())
            .into_par_iter()
            .map(|c| {
                let row = |i: usize| match self.velocity_block[self.velocity.cell(c)[i] as usize] {
                    FIXED => None,
                    b => Some(3 * b as usize),
                };
                let prow: [Option<usize>; 4] = std::array::from_fn(|k| {
                    Some(nu + self.pressure.cell(c)[k] as usize).filter(|&r| Some(r) != pinned)
                });
                let mut s = CellScatter {
                    velocity: [[NOT_ASSEMBLED; P2_NODES]; P2_NODES],
                    gradient: [[NOT_ASSEMBLED; 4]; P2_NODES],
                    divergence: [[NOT_ASSEMBLED; 4]; P2_NODES],
                };
                for i in 0..P2_NODES {
                    let Some(ri) = row(i) else { continue };
                    let in_row = |col: usize| position(ri, col) - row_ptr[ri] as u32;
                    for j in 0..P2_NODES {
                        if let Some(cj) = row(j) {
                            s.velocity[i][j] = in_row(cj);
                        }
                    }
                    for (k, pk) in prow.iter().enumerate() {
                        if let Some(pk) = *pk {
                            s.gradient[i][k] = in_row(pk);
                            s.divergence[i][k] = position(pk, ri);
                        }
                    }
                }
                s
            })
            .collect()
    }

    /// Number of velocity unknowns in the system.
    pub fn num_velocity_unknowns(&self) -> usize {
        3 * self.num_free_nodes
    }

    /// Total number of unknowns.
    pub fn num_unknowns(&self) -> usize {
        3 * self.num_free_nodes + self.pressure.num_dofs()
    }

    /// Total number of dofs including prescribed velocities (for reporting).
    pub fn num_dofs(&self) -> usize {
        3 * self.velocity.num_dofs() + self.pressure.num_dofs()
    }

    /// Largest nodal velocity error of `velocity` (per P2 node dof) against `exact`.
    pub fn max_nodal_error(&self, velocity: &[[f64; 3]], exact: impl Fn(Point) -> [f64; 3]) -> f64 {
        velocity
            .iter()
            .zip(&self.velocity_position)
            .map(|(u, p)| {
                let e = exact(*p);
                (0..3).map(|k| (u[k] - e[k]).abs()).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }

    /// Expected pivot signs of the saddle-point matrix (+ velocity, − pressure).
    pub fn pivot_signs(&self) -> Vec<i8> {
        let mut s = vec![1i8; self.num_unknowns()];
        let pinned = self.pinned_unknown();
        for (i, si) in s.iter_mut().enumerate().skip(self.num_velocity_unknowns()) {
            if Some(i) != pinned {
                *si = -1;
            }
        }
        s
    }

    /// Groups of unknowns with a common sparsity (the three components of a
    /// velocity node; each pressure dof alone), for graph orderings.
    pub fn unknown_groups(&self) -> (Vec<u32>, usize) {
        let nf = self.num_free_nodes;
        let groups = (0..self.num_unknowns())
            .map(|i| {
                if i < 3 * nf {
                    (i / 3) as u32
                } else {
                    (nf + i - 3 * nf) as u32
                }
            })
            .collect();
        (groups, nf + self.pressure.num_dofs())
    }

    /// The system index of the pinned pressure dof, if any.
    pub fn pinned_unknown(&self) -> Option<usize> {
        match self.pressure_level {
            PressureLevel::Pin => Some(self.num_velocity_unknowns()),
            PressureLevel::Free => None,
        }
    }

    /// Splits a system vector into velocities per node dof (prescribed values from
    /// `boundary`) and pressures per pressure dof.
    pub fn unpack(&self, x: &[f64], boundary: impl Fn(Point) -> [f64; 3]) -> StokesFields {
        let velocity = self
            .velocity_block
            .iter()
            .zip(&self.velocity_position)
            .map(|(&b, &pos)| {
                if b == FIXED {
                    boundary(pos)
                } else {
                    let k = 3 * b as usize;
                    [x[k], x[k + 1], x[k + 2]]
                }
            })
            .collect();
        let pressure = x[self.num_velocity_unknowns()..].to_vec();
        StokesFields { velocity, pressure }
    }
}

/// A velocity per P2 node dof and a pressure per P1 dof.
#[derive(Clone, Debug)]
pub struct StokesFields {
    /// Velocity at each P2 node dof.
    pub velocity: Vec<[f64; 3]>,
    /// Pressure at each P1 (split) dof.
    pub pressure: Vec<f64>,
}

fn saddle_point_pattern(
    velocity: &DofMap,
    velocity_block: &[u32],
    num_free_nodes: usize,
    pressure: &DofMap,
) -> SparsityPattern {
    let nu = 3 * num_free_nodes;
    let n = nu + pressure.num_dofs();
    // Node-level adjacency first (ten times fewer entries than dof-level).
    let mut node_adj: Vec<Vec<u32>> = vec![Vec::new(); num_free_nodes];
    let mut node_p: Vec<Vec<u32>> = vec![Vec::new(); num_free_nodes];
    let mut p_nodes: Vec<Vec<u32>> = vec![Vec::new(); pressure.num_dofs()];
    for c in 0..velocity.num_cells() {
        let vd = velocity.cell(c);
        let pd = pressure.cell(c);
        for &a in vd {
            let ba = velocity_block[a as usize];
            if ba == FIXED {
                continue;
            }
            for &b in vd {
                let bb = velocity_block[b as usize];
                if bb != FIXED {
                    node_adj[ba as usize].push(bb);
                }
            }
            node_p[ba as usize].extend_from_slice(pd);
            for &q in pd {
                p_nodes[q as usize].push(ba);
            }
        }
    }
    for list in node_adj
        .iter_mut()
        .chain(node_p.iter_mut())
        .chain(p_nodes.iter_mut())
    {
        list.sort_unstable();
        list.dedup();
    }
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0usize);
    let mut col_idx = Vec::new();
    for k in 0..num_free_nodes {
        for _ in 0..3 {
            for &m in &node_adj[k] {
                col_idx.extend_from_slice(&[3 * m, 3 * m + 1, 3 * m + 2]);
            }
            col_idx.extend(node_p[k].iter().map(|&q| nu as u32 + q));
            row_ptr.push(col_idx.len());
        }
    }
    for (q, nodes) in p_nodes.iter().enumerate() {
        for &m in nodes {
            col_idx.extend_from_slice(&[3 * m, 3 * m + 1, 3 * m + 2]);
        }
        col_idx.push((nu + q) as u32);
        row_ptr.push(col_idx.len());
    }
    SparsityPattern::from_raw(n, n, row_ptr, col_idx)
}

/// Inputs of one Stokes assembly.
pub struct StokesProblem<'a> {
    /// Viscosity of each cell.
    pub viscosity: &'a [f64],
    /// Prescribed velocity at a Dirichlet node position.
    pub boundary: &'a (dyn Fn(Point) -> [f64; 3] + Sync),
    /// Body force, if any.
    pub body_force: Option<&'a (dyn Fn(Point) -> [f64; 3] + Sync)>,
    /// A given (explicit) stress `s`, linear in each cell: its values at the four
    /// vertices of a cell, or `None` where it vanishes. Enters as `−∫ s:∇v`.
    pub stress: Option<&'a (dyn Fn(usize) -> Option<[Sym3; 4]> + Sync)>,
}

/// Quadrature for the Stokes forms: degree 2 is exact on affine cells (the
/// integrands are quadratic); curved (isoparametric) cells and body forces use a
/// degree-5 rule.
pub struct StokesQuadrature {
    affine: Tabulation,
    curved: Tabulation,
}

impl Default for StokesQuadrature {
    fn default() -> Self {
        StokesQuadrature {
            affine: Tabulation::new(Quadrature::tetrahedron(2)),
            curved: Tabulation::new(Quadrature::tetrahedron(5)),
        }
    }
}

/// The local Stokes matrices of one cell, with its dofs.
pub struct LocalStokes {
    /// Viscous block, rows/columns `3·node + component`.
    pub a: [[f64; 3 * P2_NODES]; 3 * P2_NODES],
    /// Divergence block `B[q][3j+b] = −∫ ψq ∂b φj`.
    pub b: [[f64; 3 * P2_NODES]; 4],
    /// Body-force load.
    pub f: [f64; 3 * P2_NODES],
    /// The velocity node dof of each local node.
    pub velocity_dofs: [u32; P2_NODES],
    /// The pressure dof of each vertex.
    pub pressure_dofs: [u32; 4],
}

impl Default for LocalStokes {
    fn default() -> Self {
        LocalStokes {
            a: [[0.0; 30]; 30],
            b: [[0.0; 30]; 4],
            f: [0.0; 30],
            velocity_dofs: [0; P2_NODES],
            pressure_dofs: [0; 4],
        }
    }
}

impl LocalBlock for LocalStokes {
    fn clear(&mut self) {
        self.a = [[0.0; 30]; 30];
        self.b = [[0.0; 30]; 4];
        self.f = [0.0; 30];
    }
}

/// Computes the local Stokes matrices of a cell with geometry `x` and viscosity `mu`.
pub fn stokes_cell_into(
    x: &[Point; P2_NODES],
    mu: f64,
    tab: &Tabulation,
    body_force: Option<&(dyn Fn(Point) -> [f64; 3] + Sync)>,
    stress: Option<&[Sym3; 4]>,
    out: &mut LocalStokes,
) {
    let mut grads = [[0.0; 3]; P2_NODES];
    for q in 0..tab.len() {
        let map = MapAtPoint::new(x, &tab.p2_grad[q]);
        debug_assert!(map.det_j > 0.0, "inverted element");
        let w = tab.rule.weights[q] * map.det_j;
        for (g, rg) in grads.iter_mut().zip(&tab.p2_grad[q]) {
            *g = map.gradient(*rg);
        }
        let wmu = w * mu;
        for i in 0..P2_NODES {
            for j in i..P2_NODES {
                let gij = wmu
                    * (grads[i][0] * grads[j][0]
                        + grads[i][1] * grads[j][1]
                        + grads[i][2] * grads[j][2]);
                for a in 0..3 {
                    for b in 0..3 {
                        let mut v = wmu * grads[j][a] * grads[i][b];
                        if a == b {
                            v += gij;
                        }
                        out.a[3 * i + a][3 * j + b] += v;
                    }
                }
            }
        }
        let psi = &tab.p1[q];
        for k in 0..4 {
            let wk = w * psi[k];
            for j in 0..P2_NODES {
                for b in 0..3 {
                    out.b[k][3 * j + b] -= wk * grads[j][b];
                }
            }
        }
        if let Some(nodal) = stress {
            let mut sq = [0.0; 6];
            for k in 0..4 {
                for m in 0..6 {
                    sq[m] += psi[k] * nodal[k][m];
                }
            }
            let sm = crate::tensor::sym_to_mat(&sq);
            for i in 0..P2_NODES {
                for a in 0..3 {
                    out.f[3 * i + a] -= w
                        * (sm[a][0] * grads[i][0]
                            + sm[a][1] * grads[i][1]
                            + sm[a][2] * grads[i][2]);
                }
            }
        }
        if let Some(f) = body_force {
            let xq = super::element::map_point(x, &tab.p2[q]);
            let fq = f(xq);
            for i in 0..P2_NODES {
                for a in 0..3 {
                    out.f[3 * i + a] += w * tab.p2[q][i] * fq[a];
                }
            }
        }
    }
    // Mirror the upper node-block triangle.
    for i in 0..P2_NODES {
        for j in 0..i {
            for a in 0..3 {
                for b in 0..3 {
                    out.a[3 * i + a][3 * j + b] = out.a[3 * j + b][3 * i + a];
                }
            }
        }
    }
}

/// Assembles the saddle-point matrix (if `matrix` is given) and the right-hand side.
pub fn assemble_stokes(
    space: &StokesSpace,
    mesh: &QuadraticMesh,
    problem: &StokesProblem<'_>,
    quadrature: &StokesQuadrature,
    matrix: Option<&mut CsrMatrix>,
    rhs: &mut [f64],
) {
    assert_eq!(rhs.len(), space.num_unknowns());
    rhs.iter_mut().for_each(|r| *r = 0.0);
    let mut matrix = matrix;
    if let Some(m) = matrix.as_deref_mut() {
        assert!(Arc::ptr_eq(m.pattern(), &space.pattern));
        m.fill_zero();
    }
    let pinned = space.pinned_unknown();
    let target = SharedTarget::new(matrix, Some(rhs));
    let kernel = |c: usize, local: &mut LocalStokes| {
        let x = mesh.cell_geometry(c);
        let stress = problem.stress.and_then(|s| s(c));
        let tab = if problem.body_force.is_none() && mesh.is_affine(c) {
            &quadrature.affine
        } else {
            &quadrature.curved
        };
        local.velocity_dofs.copy_from_slice(space.velocity.cell(c));
        local.pressure_dofs.copy_from_slice(space.pressure.cell(c));
        stokes_cell_into(
            &x,
            problem.viscosity[c],
            tab,
            problem.body_force,
            stress.as_ref(),
            local,
        );
    };
    assemble(
        &space.colouring,
        LocalStokes::default,
        kernel,
        |c, local| {
            lift_and_scatter(space, problem.boundary, &target, c, local);
        },
    );
    if let Some(p) = pinned {
        target.add_matrix(p, p as u32, 1.0);
    }
}

/// The sink of [`assemble_stokes`]: lifts the prescribed velocities of cell `c`'s
/// block `local` (their columns times `boundary` move to the right-hand side) and
/// adds the rest at the positions of the cell's [`CellScatter`].
fn lift_and_scatter(
    space: &StokesSpace,
    boundary: &(dyn Fn(Point) -> [f64; 3] + Sync),
    target: &SharedTarget<'_>,
    c: usize,
    local: &LocalStokes,
) {
    let nu = space.num_velocity_unknowns();
    let pinned = space.pinned_unknown();
    let vd = &local.velocity_dofs;
    let pd = &local.pressure_dofs;
    // System row of each local velocity unknown, or the prescribed value.
    let mut rows = [usize::MAX; 30];
    let mut fixed = [0.0; 30];
    for (i, &d) in vd.iter().enumerate() {
        let blk = space.velocity_block[d as usize];
        if blk == FIXED {
            let g = boundary(space.velocity_position[d as usize]);
            fixed[3 * i..3 * i + 3].copy_from_slice(&g);
        } else {
            for a in 0..3 {
                rows[3 * i + a] = 3 * blk as usize + a;
            }
        }
    }
    let prow: [usize; 4] = std::array::from_fn(|k| nu + pd[k] as usize);
    // Right-hand side, with the prescribed velocities (of cells at a wall)
    // lifted.
    let at_wall = rows.contains(&usize::MAX);
    for i in 0..30 {
        if rows[i] == usize::MAX {
            continue;
        }
        let mut lifted = local.f[i];
        if at_wall {
            for j in 0..30 {
                if rows[j] == usize::MAX {
                    lifted -= local.a[i][j] * fixed[j];
                }
            }
        }
        target.add_vector(rows[i], lifted);
    }
    if at_wall {
        for k in 0..4 {
            if Some(prow[k]) == pinned {
                continue;
            }
            let mut lifted = 0.0;
            for j in 0..30 {
                if rows[j] == usize::MAX {
                    lifted -= local.b[k][j] * fixed[j];
                }
            }
            target.add_vector(prow[k], lifted);
        }
    }
    if !target.has_matrix() {
        return;
    }
    let scatter = &space.scatter[c];
    let row_ptr = space.pattern.row_ptr();
    for i in 0..P2_NODES {
        let ri = rows[3 * i];
        if ri == usize::MAX {
            continue;
        }
        for j in 0..P2_NODES {
            let offset = scatter.velocity[i][j];
            if offset == NOT_ASSEMBLED {
                continue;
            }
            for a in 0..3 {
                let row = &local.a[3 * i + a];
                target.add_at(
                    row_ptr[ri + a] + offset as usize,
                    [row[3 * j], row[3 * j + 1], row[3 * j + 2]],
                );
            }
        }
        for k in 0..4 {
            let offset = scatter.gradient[i][k];
            if offset == NOT_ASSEMBLED {
                continue;
            }
            let column = [
                local.b[k][3 * i],
                local.b[k][3 * i + 1],
                local.b[k][3 * i + 2],
            ];
            for (a, v) in column.into_iter().enumerate() {
                target.add_at(row_ptr[ri + a] + offset as usize, [v]);
            }
            target.add_at(scatter.divergence[i][k] as usize, column);
        }
    }
}
