//! Threaded, deterministic assembly of cell contributions into CSR matrices and vectors.
//!
//! Cells are greedily coloured so that no two cells of one colour share a node;
//! the cells of one colour are then processed in parallel, each adding its local
//! matrix into rows no other cell of that colour touches. Colours are processed in
//! a fixed order, so the floating-point sums (and the results) do not depend on
//! the number of threads — a restart continues bit for bit.

use crate::la::{CsrMatrix, SparsityPattern};
use rayon::prelude::*;
use std::sync::Arc;

/// Cells grouped by colour; cells in one group share no node.
#[derive(Clone, Debug)]
pub struct Colouring {
    groups: Vec<Vec<u32>>,
}

impl Colouring {
    /// Colours the cells of a dofmap-like array (`nodes_per_cell` node indices per
    /// cell, `num_nodes` nodes in all).
    pub fn new(cell_nodes: &[u32], nodes_per_cell: usize, num_nodes: usize) -> Self {
        const WORDS: usize = 8; // up to 512 colours
        let mut used = vec![[0u64; WORDS]; num_nodes];
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for (c, nodes) in cell_nodes.chunks_exact(nodes_per_cell).enumerate() {
            let mut mask = [0u64; WORDS];
            for &n in nodes {
                for w in 0..WORDS {
                    mask[w] |= used[n as usize][w];
                }
            }
            let colour = (0..WORDS * 64)
                .find(|&k| mask[k / 64] & (1 << (k % 64)) == 0)
                .expect("more than 512 colours needed: the mesh has a node in too many cells");
            for &n in nodes {
                used[n as usize][colour / 64] |= 1 << (colour % 64);
            }
            if colour == groups.len() {
                groups.push(Vec::new());
            }
            groups[colour].push(c as u32);
        }
        Colouring { groups }
    }

    /// Number of colours.
    pub fn num_colours(&self) -> usize {
        self.groups.len()
    }

    /// The cell groups, one per colour.
    pub fn groups(&self) -> &[Vec<u32>] {
        &self.groups
    }

    /// Runs `f(cell)` for every cell, colour by colour, in parallel within a colour.
    pub fn for_each(&self, f: impl Fn(usize) + Sync) {
        for g in &self.groups {
            g.par_iter().with_min_len(64).for_each(|&c| f(c as usize));
        }
    }
}

/// A view through which cells of one colour add into a matrix and a vector concurrently.
///
/// Safety contract: while [`Colouring::for_each`] runs, each cell writes only rows
/// that belong to its own nodes, and cells of one colour share no node, so no two
/// threads write the same entry.
pub struct SharedSink<'a> {
    matrix: Option<(Arc<SparsityPattern>, *mut f64)>,
    vector: Option<*mut f64>,
    vector_len: usize,
    _borrow: std::marker::PhantomData<&'a mut f64>,
}

unsafe impl Sync for SharedSink<'_> {}

impl<'a> SharedSink<'a> {
    /// A sink over an optional matrix and an optional vector.
    pub fn new(matrix: Option<&'a mut CsrMatrix>, vector: Option<&'a mut [f64]>) -> Self {
        let vector_len = vector.as_ref().map_or(0, |v| v.len());
        let vector = vector.map(|v| v.as_mut_ptr());
        let matrix = matrix.map(|m| (m.pattern().clone(), m.values_mut().as_mut_ptr()));
        SharedSink {
            matrix,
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

    /// Adds `v` to the matrix value stored at `position` (from the pattern).
    #[inline]
    pub fn add_at(&self, position: usize, v: f64) {
        if let Some((pattern, ptr)) = &self.matrix {
            assert!(position < pattern.nnz());
            // SAFETY: see the type's contract.
            unsafe { *ptr.add(position) += v };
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
