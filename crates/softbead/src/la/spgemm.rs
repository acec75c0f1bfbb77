//! Sparse matrix–matrix products (for the Galerkin operators of multigrid).

use super::{CsrMatrix, SparsityPattern};
use rayon::prelude::*;
use std::sync::Arc;

impl CsrMatrix {
    /// The product `A B`, threaded over the rows of `A` (Gustavson's row-by-row
    /// algorithm with a dense accumulator per thread; columns sorted).
    pub fn matmul(&self, b: &CsrMatrix) -> CsrMatrix {
        assert_eq!(self.ncols(), b.nrows(), "inner dimensions differ");
        let (m, n) = (self.nrows(), b.ncols());
        assert!(m < u32::MAX as usize && n <= u32::MAX as usize);
        const ROWS: usize = 256;
        let num_tasks = m.div_ceil(ROWS);
        struct Accumulator {
            marker: Vec<u32>,
            acc: Vec<f64>,
            cols: Vec<u32>,
        }
        // Each task yields (row lengths, columns, values) for its rows, in order.
        let parts: Vec<(Vec<usize>, Vec<u32>, Vec<f64>)> = (0..num_tasks)
            .into_par_iter()
            .map_init(
                || Accumulator {
                    marker: vec![u32::MAX; n],
                    acc: vec![0.0; n],
                    cols: Vec::new(),
                },
                |st, t| {
                    let rows = t * ROWS..((t + 1) * ROWS).min(m);
                    let mut lens = Vec::with_capacity(rows.len());
                    let mut out_c = Vec::new();
                    let mut out_v = Vec::new();
                    for i in rows {
                        st.cols.clear();
                        let (ac, av) = self.row(i);
                        for (&k, &aik) in ac.iter().zip(av) {
                            let (bc, bv) = b.row(k as usize);
                            for (&j, &bkj) in bc.iter().zip(bv) {
                                let ju = j as usize;
                                if st.marker[ju] != i as u32 {
                                    st.marker[ju] = i as u32;
                                    st.acc[ju] = aik * bkj;
                                    st.cols.push(j);
                                } else {
                                    st.acc[ju] += aik * bkj;
                                }
                            }
                        }
                        st.cols.sort_unstable();
                        lens.push(st.cols.len());
                        out_c.extend_from_slice(&st.cols);
                        out_v.extend(st.cols.iter().map(|&j| st.acc[j as usize]));
                    }
                    (lens, out_c, out_v)
                },
            )
            .collect();
        let mut row_ptr = Vec::with_capacity(m + 1);
        row_ptr.push(0);
        for (lens, _, _) in &parts {
            for &l in lens {
                row_ptr.push(row_ptr.last().unwrap() + l);
            }
        }
        let nnz = *row_ptr.last().unwrap();
        let mut col_idx = vec![0u32; nnz];
        let mut values = vec![0.0; nnz];
        let mut slices = Vec::with_capacity(parts.len());
        let (mut rc, mut rv) = (&mut col_idx[..], &mut values[..]);
        for (_, c, _) in &parts {
            let (hc, tc) = rc.split_at_mut(c.len());
            let (hv, tv) = rv.split_at_mut(c.len());
            slices.push((hc, hv));
            rc = tc;
            rv = tv;
        }
        slices
            .into_par_iter()
            .zip(parts.par_iter())
            .for_each(|((hc, hv), (_, c, v))| {
                hc.copy_from_slice(c);
                hv.copy_from_slice(v);
            });
        let pattern = SparsityPattern::from_raw(m, n, row_ptr, col_idx);
        CsrMatrix::from_parts(Arc::new(pattern), values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_matches_dense_product() {
        let a = CsrMatrix::from_triplets(
            3,
            4,
            &[
                (0, 0, 1.0),
                (0, 3, 2.0),
                (1, 1, -1.0),
                (2, 0, 3.0),
                (2, 2, 4.0),
            ],
        );
        let b = CsrMatrix::from_triplets(
            4,
            2,
            &[
                (0, 1, 5.0),
                (1, 0, 2.0),
                (2, 0, 1.0),
                (3, 0, -1.0),
                (3, 1, 1.0),
            ],
        );
        let c = a.matmul(&b);
        let dense = |m: &CsrMatrix| {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m.get(i, j)).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        let (da, db) = (dense(&a), dense(&b));
        for (i, row) in da.iter().enumerate() {
            for j in 0..2 {
                let e: f64 = row.iter().zip(&db).map(|(x, brow)| x * brow[j]).sum();
                assert_eq!(c.get(i, j), e);
            }
            assert!(c.pattern().row(i).windows(2).all(|w| w[0] < w[1]));
        }
        assert_eq!(c.nnz(), 5); // row 1 has one entry: (1, 0)
    }
}
