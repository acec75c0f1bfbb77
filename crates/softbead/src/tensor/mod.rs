//! Small dense tensors: 3×3 matrices and symmetric tensors stored as
//! `[xx, yy, zz, xy, xz, yz]`, with their algebra (products, congruence, the
//! inverse, the Cayley transform, closed-form eigenvalues).
//!
//! On the lowest floor of the crate (beside `la` and `mesh`): the element maps of
//! `fem`, the constitutive models of `physics`, the field transfer of `ale` and the
//! shape metrics of `analysis` all use it, so it imports nothing from the crate.

pub mod spectral;

/// A 3×3 matrix, row-major: `m[i][j]`.
pub type Mat3 = [[f64; 3]; 3];

/// A symmetric tensor `[xx, yy, zz, xy, xz, yz]`.
pub type Sym3 = [f64; 6];

/// The identity as a symmetric tensor.
pub const SYM_IDENTITY: Sym3 = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];

/// Index pairs of the six symmetric components.
pub const SYM_INDEX: [[usize; 2]; 6] = [[0, 0], [1, 1], [2, 2], [0, 1], [0, 2], [1, 2]];

/// Full matrix of a symmetric tensor.
#[inline]
pub fn sym_to_mat(s: &Sym3) -> Mat3 {
    [[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]]
}

/// Symmetric part of a matrix as a symmetric tensor.
#[inline]
pub fn mat_to_sym(m: &Mat3) -> Sym3 {
    [
        m[0][0],
        m[1][1],
        m[2][2],
        0.5 * (m[0][1] + m[1][0]),
        0.5 * (m[0][2] + m[2][0]),
        0.5 * (m[1][2] + m[2][1]),
    ]
}

/// `a · b`.
#[inline]
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

/// `m v`.
#[inline]
pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|a| m[a][0] * v[0] + m[a][1] * v[1] + m[a][2] * v[2])
}

/// `aᵀ`.
#[inline]
pub fn transpose(a: &Mat3) -> Mat3 {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

/// `F S Fᵀ` for symmetric `S`.
#[inline]
pub fn congruence(f: &Mat3, s: &Sym3) -> Sym3 {
    let fs = mat_mul(f, &sym_to_mat(s));
    mat_to_sym(&mat_mul(&fs, &transpose(f)))
}

/// `a : b` for symmetric tensors.
#[inline]
pub fn sym_double_dot(a: &Sym3, b: &Sym3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + 2.0 * (a[3] * b[3] + a[4] * b[4] + a[5] * b[5])
}

/// Determinant and inverse of a 3×3 matrix.
#[inline]
pub fn invert3(m: [[f64; 3]; 3]) -> (f64, [[f64; 3]; 3]) {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    let r = 1.0 / det;
    let inv = [
        [
            c00 * r,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * r,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * r,
        ],
        [
            c01 * r,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * r,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * r,
        ],
        [
            c02 * r,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * r,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * r,
        ],
    ];
    (det, inv)
}

/// The Cayley transform `(I − A/2)⁻¹ (I + A/2)`: a second-order approximation of
/// `exp(A)` that is exactly orthogonal for antisymmetric `A` (pure rotation
/// preserves the eigenvalues of `F S Fᵀ`).
pub fn cayley(a: &Mat3) -> Mat3 {
    let mut minus = [[0.0; 3]; 3];
    let mut plus = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let d = if i == j { 1.0 } else { 0.0 };
            minus[i][j] = d - 0.5 * a[i][j];
            plus[i][j] = d + 0.5 * a[i][j];
        }
    }
    let (_, inv) = invert3(minus);
    mat_mul(&inv, &plus)
}

/// `det S` of a symmetric tensor.
#[inline]
pub fn sym_det(s: &Sym3) -> f64 {
    let [xx, yy, zz, xy, xz, yz] = *s;
    xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz)
}

/// Smallest eigenvalue of a symmetric tensor (for positive-definiteness checks).
pub fn sym_min_eigenvalue(s: &Sym3) -> f64 {
    let e = symmetric_eigenvalues3(sym_to_mat(s));
    e.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Eigenvalues of a symmetric 3×3 matrix (trigonometric closed form).
pub fn symmetric_eigenvalues3(m: [[f64; 3]; 3]) -> [f64; 3] {
    let p1 = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    let p2 = (m[0][0] - q).powi(2) + (m[1][1] - q).powi(2) + (m[2][2] - q).powi(2) + 2.0 * p1;
    if p2 <= 1e-300 {
        return [q; 3];
    }
    let p = (p2 / 6.0).sqrt();
    let mut bm = m;
    for (i, row) in bm.iter_mut().enumerate() {
        row[i] -= q;
        for v in row.iter_mut() {
            *v /= p;
        }
    }
    let det = bm[0][0] * (bm[1][1] * bm[2][2] - bm[1][2] * bm[2][1])
        - bm[0][1] * (bm[1][0] * bm[2][2] - bm[1][2] * bm[2][0])
        + bm[0][2] * (bm[1][0] * bm[2][1] - bm[1][1] * bm[2][0]);
    let r = (0.5 * det).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    [e1, 3.0 * q - e1 - e3, e3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cayley_of_a_rotation_generator_is_orthogonal_and_shear_is_exact() {
        let w = [[0.0, 0.3, 0.0], [-0.3, 0.0, 0.1], [0.0, -0.1, 0.0]];
        let q = cayley(&w);
        let qqt = mat_mul(&q, &transpose(&q));
        for i in 0..3 {
            for j in 0..3 {
                assert!((qqt[i][j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        // A nilpotent simple shear: exp(A) = I + A exactly, and so is Cayley.
        let a = [[0.0, 0.2, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let f = cayley(&a);
        assert!((f[0][1] - 0.2).abs() < 1e-15 && (f[0][0] - 1.0).abs() < 1e-15);
        let b = congruence(&f, &SYM_IDENTITY);
        assert!((b[0] - 1.04).abs() < 1e-14 && (b[3] - 0.2).abs() < 1e-14);
    }

    #[test]
    fn inverse_is_inverse() {
        let m = [[2.0, 0.3, -0.1], [0.4, 1.5, 0.2], [-0.3, 0.1, 1.1]];
        let (det, inv) = invert3(m);
        assert!(det > 0.0);
        for a in 0..3 {
            for b in 0..3 {
                let s: f64 = (0..3).map(|k| m[a][k] * inv[k][b]).sum();
                assert!((s - if a == b { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
