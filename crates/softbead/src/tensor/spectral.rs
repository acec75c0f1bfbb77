//! Spectral decomposition of symmetric 3×3 tensors and functions of them.
//!
//! `S = R diag(s₁, s₂, s₃) Rᵀ` with `R` orthogonal (its columns the eigenvectors),
//! computed by the cyclic Jacobi method: each rotation `Pᵀ S P` in the plane
//! `(p, q)` zeroes `S_pq`; the sum of squares of the off-diagonal entries falls
//! quadratically, so a few sweeps reach round-off (Golub & Van Loan, §8.5).
//! Jacobi is chosen over the closed-form eigenvalues of
//! [`super::symmetric_eigenvalues3`] because it also gives accurate
//! eigenvectors for (nearly) repeated eigenvalues, as at `C = I`.
//!
//! A function of a symmetric tensor is `f(S) = R diag(f(sᵢ)) Rᵀ`: `exp` maps the
//! log-conformation `Ψ` to the conformation `C = e^Ψ`, `ln` back.

use super::{mat_to_sym, sym_to_mat, Mat3, Sym3};

/// Eigenvalues and eigenvectors of a symmetric tensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymEigen {
    /// The eigenvalues (unordered).
    pub values: [f64; 3],
    /// The eigenvectors as columns: `vectors[i][k]` is component `i` of vector `k`.
    pub vectors: Mat3,
}

impl SymEigen {
    /// `R diag(d) Rᵀ` for the eigenvectors `R`.
    #[inline]
    pub fn compose(&self, d: [f64; 3]) -> Sym3 {
        let r = &self.vectors;
        let mut s = [0.0; 6];
        for (k, &[i, j]) in super::SYM_INDEX.iter().enumerate() {
            s[k] = r[i][0] * d[0] * r[j][0] + r[i][1] * d[1] * r[j][1] + r[i][2] * d[2] * r[j][2];
        }
        s
    }

    /// `R M Rᵀ` for a symmetric matrix `M` given in the eigenbasis.
    #[inline]
    pub fn to_lab(&self, m: &Mat3) -> Sym3 {
        let r = &self.vectors;
        let mut rm = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rm[i][j] = r[i][0] * m[0][j] + r[i][1] * m[1][j] + r[i][2] * m[2][j];
            }
        }
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = rm[i][0] * r[j][0] + rm[i][1] * r[j][1] + rm[i][2] * r[j][2];
            }
        }
        mat_to_sym(&out)
    }

    /// `Rᵀ A R`: a matrix in the eigenbasis.
    #[inline]
    pub fn to_eigenbasis(&self, a: &Mat3) -> Mat3 {
        let r = &self.vectors;
        let mut ar = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                ar[i][j] = a[i][0] * r[0][j] + a[i][1] * r[1][j] + a[i][2] * r[2][j];
            }
        }
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = r[0][i] * ar[0][j] + r[1][i] * ar[1][j] + r[2][i] * ar[2][j];
            }
        }
        out
    }
}

/// Most Jacobi sweeps (convergence is quadratic; three or four suffice).
const MAX_SWEEPS: usize = 30;

/// Eigen-decomposition of a symmetric tensor by cyclic Jacobi rotations.
pub fn sym_eigen(s: &Sym3) -> SymEigen {
    let mut a = sym_to_mat(s);
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale = s.iter().map(|x| x * x).sum::<f64>();
    for _ in 0..MAX_SWEEPS {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * c;
            // A ← Pᵀ A P with P = I except P_pp = P_qq = c, P_pq = s, P_qp = −s.
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - sn * akq;
                row[q] = sn * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - sn * aqk;
                a[q][k] = sn * apk + c * aqk;
            }
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            for row in v.iter_mut() {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - sn * vkq;
                row[q] = sn * vkp + c * vkq;
            }
        }
    }
    SymEigen {
        values: [a[0][0], a[1][1], a[2][2]],
        vectors: v,
    }
}

/// `e^S` of a symmetric tensor.
pub fn sym_exp(s: &Sym3) -> Sym3 {
    let e = sym_eigen(s);
    e.compose(e.values.map(f64::exp))
}

/// `ln S` of a symmetric positive definite tensor (NaN entries otherwise).
pub fn sym_log(s: &Sym3) -> Sym3 {
    let e = sym_eigen(s);
    e.compose(e.values.map(f64::ln))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::{mat_mul, transpose, SYM_IDENTITY};

    fn check_decomposition(s: Sym3) {
        let e = sym_eigen(&s);
        let back = e.compose(e.values);
        let norm = s.iter().map(|x| x.abs()).fold(1e-300, f64::max);
        for k in 0..6 {
            assert!((back[k] - s[k]).abs() < 1e-14 * norm, "{s:?} → {back:?}");
        }
        let rrt = mat_mul(&e.vectors, &transpose(&e.vectors));
        for i in 0..3 {
            for j in 0..3 {
                let d = if i == j { 1.0 } else { 0.0 };
                assert!((rrt[i][j] - d).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn jacobi_reconstructs_general_repeated_and_diagonal_tensors() {
        check_decomposition([2.0, -1.0, 0.5, 0.3, -0.7, 1.1]);
        check_decomposition([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        check_decomposition([1.0, 1.0, 4.0, 1e-9, 0.0, 0.0]);
        check_decomposition([3.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        check_decomposition([1e6, 1e-6, 1.0, 1e2, -3.0, 1e-3]);
        check_decomposition([0.0; 6]);
    }

    #[test]
    fn exp_and_log_are_inverse_and_exp_of_zero_is_identity() {
        let psi = [0.4, -1.2, 0.1, 0.8, -0.3, 0.25];
        let c = sym_exp(&psi);
        let back = sym_log(&c);
        for k in 0..6 {
            assert!((back[k] - psi[k]).abs() < 1e-13);
        }
        assert_eq!(sym_exp(&[0.0; 6]), SYM_IDENTITY);
        // A simple-shear conformation: eigenvalues from the 2×2 block.
        let c = [1.0 + 0.25, 1.0, 1.0, 0.5, 0.0, 0.0];
        let back = sym_exp(&sym_log(&c));
        for k in 0..6 {
            assert!((back[k] - c[k]).abs() < 1e-14);
        }
    }
}
