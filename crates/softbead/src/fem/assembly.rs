//! Threaded, deterministic assembly of cell contributions into CSR matrices and vectors.
//!
//! Every assembler (Stokes, its preconditioner, the subdomain projection and
//! transport, the mesh motion's extension) runs the one loop [`assemble`], in the
//! manner of dolfinx: per cell, a *kernel* fills a local block (element matrices
//! and vectors with the global indices of their dofs) in a buffer the loop owns,
//! made once per parallel task and cleared per cell, so the loop does not
//! allocate; a *sink* then lifts the block's prescribed dofs and scatters it
//! through a [`SharedTarget`], without knowing what matrix lies behind it.
//!
//! The cells are cut into small *blocks* of neighbouring cells (grown breadth-first
//! through shared nodes, [`BLOCK_CELLS`] cells each), and the blocks are greedily
//! coloured so that no two blocks of one colour share a node. The blocks of one
//! colour are processed in parallel, the cells of a block one after the other, each
//! adding its local matrix into rows no other block of that colour touches.
//! Consecutive cells of a block share most of their nodes, so the rows they add into
//! are still in cache (colouring single cells instead spreads each colour over the
//! whole mesh, and the scattered additions then wait on memory). Colours, blocks
//! within a colour and cells within a block are processed in a fixed order, so the
//! floating-point sums (and the results) do not depend on the number of threads — a
//! restart continues bit for bit.

use crate::la::{CsrMatrix, SparsityPattern};
use rayon::prelude::*;
use std::sync::Arc;

/// Cells per block.
pub const BLOCK_CELLS: usize = 32;

/// Blocks of neighbouring cells, grouped by colour; blocks of one colour share no node.
#[derive(Clone, Debug)]
pub struct Colouring {
    /// `blocks[b]` lists the cells of block `b`, in processing order.
    blocks: Vec<Vec<u32>>,
    /// `groups[k]` lists the blocks of colour `k`.
    groups: Vec<Vec<u32>>,
}

impl Colouring {
    /// Colours the cells of a dofmap-like array (`nodes_per_cell` node indices per
    /// cell, `num_nodes` nodes in all).
    pub fn new(cell_nodes: &[u32], nodes_per_cell: usize, num_nodes: usize) -> Self {
        let blocks = cell_blocks(cell_nodes, nodes_per_cell, num_nodes, BLOCK_CELLS);
        const WORDS: usize = 8; // up to 512 colours
        let mut used = vec![[0u64; WORDS]; num_nodes];
        let mut groups: Vec<Vec<u32>> = Vec::new();
        let nodes_of = |c: u32| {
            let c = c as usize;
            &cell_nodes[c * nodes_per_cell..(c + 1) * nodes_per_cell]
        };
        for (b, cells) in blocks.iter().enumerate() {
            let mut mask = [0u64; WORDS];
            for &n in cells.iter().flat_map(|&c| nodes_of(c)) {
                for w in 0..WORDS {
                    mask[w] |= used[n as usize][w];
                }
            }
            let colour = (0..WORDS * 64)
                .find(|&k| mask[k / 64] & (1 << (k % 64)) == 0)
                .expect("more than 512 colours needed: the mesh has a node in too many blocks");
            for &n in cells.iter().flat_map(|&c| nodes_of(c)) {
                used[n as usize][colour / 64] |= 1 << (colour % 64);
            }
            if colour == groups.len() {
                groups.push(Vec::new());
            }
            groups[colour].push(b as u32);
        }
        Colouring { blocks, groups }
    }

    /// Number of colours.
    pub fn num_colours(&self) -> usize {
        self.groups.len()
    }

    /// The cells of each colour (the cells of its blocks, in processing order).
    #[cfg(test)]
    fn cells_by_colour(&self) -> Vec<Vec<u32>> {
        self.groups
            .iter()
            .map(|g| {
                g.iter()
                    .flat_map(|&b| self.blocks[b as usize].iter().copied())
                    .collect()
            })
            .collect()
    }

    /// Runs `f(scratch, cell)` for every cell, colour by colour, the blocks of a
    /// colour in parallel, the cells of a block in order; `scratch` is made by
    /// `init` once per parallel task (not per cell).
    pub fn for_each_with<T>(&self, init: impl Fn() -> T + Sync, f: impl Fn(&mut T, usize) + Sync) {
        for g in &self.groups {
            g.par_iter().for_each_init(&init, |scratch, &b| {
                for &c in &self.blocks[b as usize] {
                    f(scratch, c as usize);
                }
            });
        }
    }
}

/// A cell's local block: element tensors and the global indices of their dofs.
pub trait LocalBlock: Send {
    /// Sets the element tensors to zero (before a kernel adds into them).
    fn clear(&mut self);
}

impl<A: LocalBlock, B: LocalBlock> LocalBlock for (A, B) {
    fn clear(&mut self) {
        self.0.clear();
        self.1.clear();
    }
}

/// The generic cell loop: for every cell of `colouring` (in its deterministic
/// order, blocks of one colour in parallel), `kernel(cell, block)` fills the
/// cleared local block, and `sink(cell, block)` lifts and scatters it. `new_block`
/// makes one buffer per parallel task. Cells of one colour share no node, so a
/// sink adding only into rows of its cell's nodes through a [`SharedTarget`] is
/// race-free.
pub fn assemble<L: LocalBlock>(
    colouring: &Colouring,
    new_block: impl Fn() -> L + Sync,
    kernel: impl Fn(usize, &mut L) + Sync,
    sink: impl Fn(usize, &L) + Sync,
) {
    colouring.for_each_with(new_block, |block, c| {
        block.clear();
        kernel(c, block);
        sink(c, block);
    });
}

/// The local block of a cell with `N` dofs: an `N × N` matrix and a load of `V`
/// components per dof.
#[derive(Clone, Copy, Debug)]
pub struct ElementBlock<const N: usize, const V: usize> {
    /// Global index of each local dof.
    pub dofs: [u32; N],
    /// `matrix[i][j]`: row of local dof `i`, column of local dof `j`.
    pub matrix: [[f64; N]; N],
    /// `vector[i][m]`: component `m` at local dof `i`.
    pub vector: [[f64; V]; N],
}

impl<const N: usize, const V: usize> Default for ElementBlock<N, V> {
    fn default() -> Self {
        ElementBlock {
            dofs: [0; N],
            matrix: [[0.0; N]; N],
            vector: [[0.0; V]; N],
        }
    }
}

impl<const N: usize, const V: usize> LocalBlock for ElementBlock<N, V> {
    fn clear(&mut self) {
        self.matrix = [[0.0; N]; N];
        self.vector = [[0.0; V]; N];
    }
}

impl<const N: usize, const V: usize> ElementBlock<N, V> {
    /// Adds the whole matrix into `target` (every dof free).
    #[inline]
    pub fn scatter_matrix(&self, target: &SharedTarget<'_>) {
        for i in 0..N {
            for j in 0..N {
                target.add_matrix(self.dofs[i] as usize, self.dofs[j], self.matrix[i][j]);
            }
        }
    }

    /// Adds the load into `target`'s vector, component-major: component `m` of dof
    /// `d` at `m · stride + d`.
    #[inline]
    pub fn scatter_vector(&self, target: &SharedTarget<'_>, stride: usize) {
        for i in 0..N {
            for m in 0..V {
                target.add_vector(m * stride + self.dofs[i] as usize, self.vector[i][m]);
            }
        }
    }
}

/// Cuts the cells into blocks of at most `size` cells, each grown breadth-first
/// (through shared nodes) from the lowest-numbered cell not yet taken.
fn cell_blocks(
    cell_nodes: &[u32],
    nodes_per_cell: usize,
    num_nodes: usize,
    size: usize,
) -> Vec<Vec<u32>> {
    let num_cells = cell_nodes.len() / nodes_per_cell;
    // Node → cells, compressed.
    let mut start = vec![0usize; num_nodes + 1];
    for &n in cell_nodes {
        start[n as usize + 1] += 1;
    }
    for i in 0..num_nodes {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut cells_of_node = vec![0u32; cell_nodes.len()];
    for (k, &n) in cell_nodes.iter().enumerate() {
        cells_of_node[fill[n as usize]] = (k / nodes_per_cell) as u32;
        fill[n as usize] += 1;
    }
    let mut taken = vec![false; num_cells];
    // The block that last queued a cell (so a cell is queued once per block).
    let mut queued_by = vec![usize::MAX; num_cells];
    let mut blocks = Vec::with_capacity(num_cells.div_ceil(size));
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..num_cells {
        if taken[seed] {
            continue;
        }
        let id = blocks.len();
        let mut block = Vec::with_capacity(size);
        queue.clear();
        queue.push_back(seed as u32);
        queued_by[seed] = id;
        while let Some(c) = queue.pop_front() {
            if block.len() == size {
                break;
            }
            let cu = c as usize;
            taken[cu] = true;
            block.push(c);
            for &n in &cell_nodes[cu * nodes_per_cell..(cu + 1) * nodes_per_cell] {
                for &d in &cells_of_node[start[n as usize]..start[n as usize + 1]] {
                    let du = d as usize;
                    if !taken[du] && queued_by[du] != id {
                        queued_by[du] = id;
                        queue.push_back(d);
                    }
                }
            }
        }
        blocks.push(block);
    }
    blocks
}

/// A view through which cells of one colour add into a matrix and a vector
/// concurrently: what a sink of [`assemble`] writes through.
///
/// Safety contract: while [`Colouring::for_each_with`] runs, each cell writes only rows
/// that belong to its own nodes, and cells of one colour share no node, so no two
/// threads write the same entry.
pub struct SharedTarget<'a> {
    matrix: Option<(Arc<SparsityPattern>, *mut f64)>,
    /// Stored entries of the matrix (0 without one).
    matrix_len: usize,
    vector: Option<*mut f64>,
    vector_len: usize,
    _borrow: std::marker::PhantomData<&'a mut f64>,
}

unsafe impl Sync for SharedTarget<'_> {}

impl<'a> SharedTarget<'a> {
    /// A sink over an optional matrix and an optional vector.
    pub fn new(matrix: Option<&'a mut CsrMatrix>, vector: Option<&'a mut [f64]>) -> Self {
        let vector_len = vector.as_ref().map_or(0, |v| v.len());
        let vector = vector.map(|v| v.as_mut_ptr());
        let matrix_len = matrix.as_ref().map_or(0, |m| m.nnz());
        let matrix = matrix.map(|m| (m.pattern().clone(), m.values_mut().as_mut_ptr()));
        SharedTarget {
            matrix,
            matrix_len,
            vector,
            vector_len,
            _borrow: std::marker::PhantomData,
        }
    }

    /// `A[i, j] += v` (must be in the pattern).
    #[inline]
    pub fn add_matrix(&self, i: usize, j: u32, v: f64) {
        if let Some((pattern, ptr)) = &self.matrix {
            let k = pattern
                .position(i, j)
                .expect("entry outside the sparsity pattern");
            // SAFETY: see the type's contract; k < nnz by construction.
            unsafe { *ptr.add(k) += v };
        }
    }

    /// Adds `values` to the `N` matrix values stored from `position` on (from the
    /// pattern: consecutive columns of one row).
    #[inline]
    pub fn add_at<const N: usize>(&self, position: usize, values: [f64; N]) {
        if let Some((_, ptr)) = &self.matrix {
            assert!(position + N <= self.matrix_len);
            for (k, v) in values.into_iter().enumerate() {
                // SAFETY: in bounds (above); no other thread writes these entries
                // (the type's contract).
                unsafe { *ptr.add(position + k) += v };
            }
        }
    }

    /// `b[i] += v`.
    #[inline]
    pub fn add_vector(&self, i: usize, v: f64) {
        if let Some(ptr) = self.vector {
            assert!(i < self.vector_len);
            // SAFETY: see the type's contract.
            unsafe { *ptr.add(i) += v };
        }
    }

    /// Whether a matrix is being assembled.
    pub fn has_matrix(&self) -> bool {
        self.matrix.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of triangles (cell `c` on nodes `c, c+1, c+2`): every cell is taken
    /// once, and the blocks of one colour share no node.
    #[test]
    fn blocks_of_one_colour_share_no_node_and_every_cell_is_taken_once() {
        for n in [1usize, 5, 31, 32, 33, 100, 1000] {
            let cells: Vec<u32> = (0..n as u32).flat_map(|c| [c, c + 1, c + 2]).collect();
            let colouring = Colouring::new(&cells, 3, n + 2);
            let mut seen = vec![0; n];
            for c in colouring.cells_by_colour().into_iter().flatten() {
                seen[c as usize] += 1;
            }
            assert!(seen.iter().all(|&k| k == 1), "n = {n}");
            // Nodes per colour: blocks of one colour are disjoint in nodes.
            for g in &colouring.groups {
                let mut used = vec![usize::MAX; n + 2];
                for &b in g {
                    for &c in &colouring.blocks[b as usize] {
                        for &v in &cells[3 * c as usize..3 * c as usize + 3] {
                            assert!(
                                used[v as usize] == usize::MAX || used[v as usize] == b as usize,
                                "n = {n}: node {v} in two blocks of one colour"
                            );
                            used[v as usize] = b as usize;
                        }
                    }
                }
            }
            assert!(colouring
                .blocks
                .iter()
                .all(|b| !b.is_empty() && b.len() <= BLOCK_CELLS));
        }
    }
}
