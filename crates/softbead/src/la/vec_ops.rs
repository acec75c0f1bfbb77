//! Threaded vector kernels for the iterative solvers.
//!
//! Reductions split a vector into chunks whose length depends only on the vector
//! length, sum each chunk in parallel and add the partial sums in order, so results
//! are bitwise reproducible whatever the thread count or scheduling (a restart must
//! continue bit for bit). Partial sums live on the stack: no allocation.

use rayon::prelude::*;

/// Vectors shorter than this are processed on the calling thread.
pub(crate) const SERIAL_LEN: usize = 8192;
/// Upper bound on the number of chunks of a reduction (size of the partial-sum array).
const MAX_PARTS: usize = 256;

/// Chunk length for a vector of length `n` (a function of `n` only).
#[inline]
pub(crate) fn chunk_len(n: usize) -> usize {
    SERIAL_LEN.max(n.div_ceil(MAX_PARTS))
}

/// Serial dot product with independent accumulators (vectorises; fixed order).
#[inline]
pub(crate) fn dot_serial(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Deterministic threaded dot product.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a.len();
    if n <= SERIAL_LEN {
        return dot_serial(a, b);
    }
    let cl = chunk_len(n);
    let mut parts = [0.0f64; MAX_PARTS];
    parts
        .par_iter_mut()
        .zip(a.par_chunks(cl).zip(b.par_chunks(cl)))
        .for_each(|(p, (x, y))| *p = dot_serial(x, y));
    parts.iter().sum()
}

/// Deterministic threaded Euclidean norm.
pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y = x`, threaded.
pub(crate) fn copy(x: &[f64], y: &mut [f64]) {
    assert_eq!(x.len(), y.len());
    let cl = chunk_len(x.len());
    y.par_chunks_mut(cl)
        .zip(x.par_chunks(cl))
        .for_each(|(y, x)| y.copy_from_slice(x));
}

/// `y = a x + b y`, threaded.
pub(crate) fn axpby(a: f64, x: &[f64], b: f64, y: &mut [f64]) {
    assert_eq!(x.len(), y.len());
    let cl = chunk_len(x.len());
    y.par_chunks_mut(cl)
        .zip(x.par_chunks(cl))
        .for_each(|(y, x)| {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi = a * xi + b * *yi;
            }
        });
}

/// `x *= a`, threaded.
pub(crate) fn scale(a: f64, x: &mut [f64]) {
    let cl = chunk_len(x.len());
    x.par_chunks_mut(cl)
        .for_each(|x| x.iter_mut().for_each(|v| *v *= a));
}

/// Fills `x` with a reproducible pseudo-random vector with entries in (−1, 1).
pub(crate) fn fill_pseudo_random(x: &mut [f64], seed: u64) {
    let cl = chunk_len(x.len());
    x.par_chunks_mut(cl).enumerate().for_each(|(c, x)| {
        for (k, v) in x.iter_mut().enumerate() {
            // splitmix64 of the global index: independent of the chunking.
            let mut z = seed
                .wrapping_add(((c * cl + k) as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
                .wrapping_add(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            *v = (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threaded_dot_matches_serial_and_is_reproducible() {
        let n = 1_000_003;
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        fill_pseudo_random(&mut a, 1);
        fill_pseudo_random(&mut b, 2);
        let s = dot(&a, &b);
        let serial: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((s - serial).abs() < 1e-9 * n as f64);
        for _ in 0..5 {
            assert_eq!(dot(&a, &b).to_bits(), s.to_bits());
        }
        assert!(a.iter().all(|v| v.abs() < 1.0));
    }
}
