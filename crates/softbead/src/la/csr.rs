//! Compressed sparse row (CSR) matrices with a separately built, reusable pattern.
//!
//! The pattern (row pointers and sorted column indices) depends only on the mesh
//! connectivity and is built once per mesh; values are refilled every step, so
//! assembly is a search in a sorted row plus an add.

use super::LinearOperator;
use rayon::prelude::*;
use std::sync::Arc;

/// The nonzero structure of a sparse matrix: sorted column indices per row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparsityPattern {
    nrows: usize,
    ncols: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<u32>,
}

impl SparsityPattern {
    /// A pattern from per-row column lists (sorted and deduplicated here).
    pub fn from_rows(ncols: usize, mut rows: Vec<Vec<u32>>) -> Self {
        rows.par_iter_mut().for_each(|r| {
            r.sort_unstable();
            r.dedup();
        });
        let mut row_ptr = Vec::with_capacity(rows.len() + 1);
        row_ptr.push(0);
        let mut total = 0;
        for r in &rows {
            total += r.len();
            row_ptr.push(total);
        }
        let mut col_idx = Vec::with_capacity(total);
        for r in rows {
            debug_assert!(r.last().is_none_or(|&c| (c as usize) < ncols));
            col_idx.extend_from_slice(&r);
        }
        SparsityPattern { nrows: row_ptr.len() - 1, ncols, row_ptr, col_idx }
    }

    /// A pattern from raw arrays (columns must be sorted and unique in each row).
    pub fn from_raw(nrows: usize, ncols: usize, row_ptr: Vec<usize>, col_idx: Vec<u32>) -> Self {
        assert_eq!(row_ptr.len(), nrows + 1);
        assert_eq!(*row_ptr.last().unwrap(), col_idx.len());
        SparsityPattern { nrows, ncols, row_ptr, col_idx }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// Row pointers (length `nrows + 1`).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }

    /// Column indices of all rows, concatenated.
    pub fn col_idx(&self) -> &[u32] {
        &self.col_idx
    }

    /// Column indices of row `i`.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.col_idx[self.row_ptr[i]..self.row_ptr[i + 1]]
    }

    /// Position of entry `(i, j)` in the value array, if stored.
    #[inline]
    pub fn position(&self, i: usize, j: u32) -> Option<usize> {
        let start = self.row_ptr[i];
        self.row(i).binary_search(&j).ok().map(|k| start + k)
    }
}

/// A CSR matrix: a shared pattern and its values.
#[derive(Clone, Debug)]
pub struct CsrMatrix {
    pattern: Arc<SparsityPattern>,
    values: Vec<f64>,
}

impl CsrMatrix {
    /// A zero matrix with the given pattern.
    pub fn zeros(pattern: Arc<SparsityPattern>) -> Self {
        let values = vec![0.0; pattern.nnz()];
        CsrMatrix { pattern, values }
    }

    /// A matrix from a pattern and matching values.
    pub fn from_parts(pattern: Arc<SparsityPattern>, values: Vec<f64>) -> Self {
        assert_eq!(pattern.nnz(), values.len());
        CsrMatrix { pattern, values }
    }

    /// A matrix from `(row, col, value)` triplets; duplicates are summed.
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(u32, u32, f64)]) -> Self {
        let mut rows = vec![Vec::new(); nrows];
        for &(i, j, _) in triplets {
            rows[i as usize].push(j);
        }
        let pattern = Arc::new(SparsityPattern::from_rows(ncols, rows));
        let mut m = CsrMatrix::zeros(pattern);
        for &(i, j, v) in triplets {
            m.add(i as usize, j, v);
        }
        m
    }

    /// The identity of size `n`.
    pub fn identity(n: usize) -> Self {
        let pattern = SparsityPattern::from_raw(n, n, (0..=n).collect(), (0..n as u32).collect());
        CsrMatrix { pattern: Arc::new(pattern), values: vec![1.0; n] }
    }

    /// The sparsity pattern.
    pub fn pattern(&self) -> &Arc<SparsityPattern> {
        &self.pattern
    }

    /// Stored values, in pattern order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Mutable stored values, in pattern order.
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.pattern.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.pattern.ncols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.pattern.nnz()
    }

    /// Columns and values of row `i`.
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.pattern.row_ptr[i], self.pattern.row_ptr[i + 1]);
        (&self.pattern.col_idx[a..b], &self.values[a..b])
    }

    /// Entry `(i, j)` (zero if not stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.pattern.position(i, j as u32).map_or(0.0, |k| self.values[k])
    }

    /// `A[i, j] += v`; panics if `(i, j)` is not in the pattern.
    #[inline]
    pub fn add(&mut self, i: usize, j: u32, v: f64) {
        let k = self.pattern.position(i, j).expect("entry outside the sparsity pattern");
        self.values[k] += v;
    }

    /// Sets every value to zero, keeping the pattern.
    pub fn fill_zero(&mut self) {
        self.values.par_iter_mut().for_each(|v| *v = 0.0);
    }

    /// The diagonal (zero where not stored).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows()).map(|i| self.get(i, i)).collect()
    }

    /// The transpose, as a new matrix.
    pub fn transpose(&self) -> CsrMatrix {
        let (m, n) = (self.nrows(), self.ncols());
        let mut counts = vec![0usize; n + 1];
        for &j in self.pattern.col_idx() {
            counts[j as usize + 1] += 1;
        }
        for j in 0..n {
            counts[j + 1] += counts[j];
        }
        let row_ptr = counts.clone();
        let mut next = counts;
        let mut col_idx = vec![0u32; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for i in 0..m {
            let (cols, vals) = self.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                let k = next[j as usize];
                col_idx[k] = i as u32;
                values[k] = v;
                next[j as usize] += 1;
            }
        }
        let pattern = SparsityPattern::from_raw(n, m, row_ptr, col_idx);
        CsrMatrix { pattern: Arc::new(pattern), values }
    }

    /// `y = A x`, threaded over rows.
    pub fn mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.ncols());
        assert_eq!(y.len(), self.nrows());
        let rp = &self.pattern.row_ptr;
        let ci = &self.pattern.col_idx;
        let va = &self.values;
        y.par_iter_mut().with_min_len(1024).enumerate().for_each(|(i, yi)| {
            let mut s = 0.0;
            for k in rp[i]..rp[i + 1] {
                s += va[k] * x[ci[k] as usize];
            }
            *yi = s;
        });
    }

    /// `A x` as a new vector.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.nrows()];
        self.mul_vec_into(x, &mut y);
        y
    }

    /// Bytes held by the pattern and values.
    pub fn memory_bytes(&self) -> usize {
        self.nnz() * (8 + 4) + (self.nrows() + 1) * 8
    }
}

impl LinearOperator for CsrMatrix {
    fn nrows(&self) -> usize {
        CsrMatrix::nrows(self)
    }
    fn ncols(&self) -> usize {
        CsrMatrix::ncols(self)
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        self.mul_vec_into(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_sum_and_transpose() {
        let a = CsrMatrix::from_triplets(2, 3, &[(0, 2, 1.0), (1, 0, 2.0), (0, 2, 3.0), (1, 1, -1.0)]);
        assert_eq!(a.get(0, 2), 4.0);
        assert_eq!(a.nnz(), 3);
        let t = a.transpose();
        assert_eq!(t.nrows(), 3);
        assert_eq!(t.get(2, 0), 4.0);
        assert_eq!(t.get(0, 1), 2.0);
        assert_eq!(a.mul_vec(&[1.0, 2.0, 3.0]), vec![12.0, 0.0]);
    }
}
