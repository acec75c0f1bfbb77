//! Lagrange P1 and P2 bases on the reference tetrahedron, and the isoparametric map.
//!
//! With barycentric coordinates `λ0 = 1 − ξ1 − ξ2 − ξ3`, `λk = ξk`:
//! - P1: `φi = λi`;
//! - P2: vertex `i`: `φi = λi (2λi − 1)`; edge `(i, j)` (node order of
//!   [`crate::mesh::TET_EDGES`]): `φ = 4 λi λj`.
//!
//! The geometry of a cell is P2 as well: `x(ξ) = Σ φi(ξ) xi` over its ten nodes,
//! `J = ∂x/∂ξ`, and physical gradients are `∇φ = J⁻ᵀ ∇ξφ`.

use super::quadrature::Quadrature;
use crate::mesh::{Point, TET_EDGES};
use crate::tensor::invert3;

/// Number of P2 nodes of a tetrahedron.
pub const P2_NODES: usize = 10;

/// Barycentric coordinates of a reference point.
#[inline]
pub fn barycentric(xi: [f64; 3]) -> [f64; 4] {
    [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]]
}

/// Reference gradients of the barycentric coordinates.
pub const BARYCENTRIC_GRAD: [[f64; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// P1 basis values at `xi`.
#[inline]
pub fn p1_values(xi: [f64; 3]) -> [f64; 4] {
    barycentric(xi)
}

/// P2 basis values at `xi`.
#[inline]
pub fn p2_values(xi: [f64; 3]) -> [f64; P2_NODES] {
    let l = barycentric(xi);
    let mut v = [0.0; P2_NODES];
    for i in 0..4 {
        v[i] = l[i] * (2.0 * l[i] - 1.0);
    }
    for (k, [a, b]) in TET_EDGES.iter().enumerate() {
        v[4 + k] = 4.0 * l[*a] * l[*b];
    }
    v
}

/// P2 basis reference gradients at `xi`.
#[inline]
pub fn p2_ref_gradients(xi: [f64; 3]) -> [[f64; 3]; P2_NODES] {
    let l = barycentric(xi);
    let g = BARYCENTRIC_GRAD;
    let mut out = [[0.0; 3]; P2_NODES];
    for i in 0..4 {
        for d in 0..3 {
            out[i][d] = (4.0 * l[i] - 1.0) * g[i][d];
        }
    }
    for (k, [a, b]) in TET_EDGES.iter().enumerate() {
        for d in 0..3 {
            out[4 + k][d] = 4.0 * (l[*a] * g[*b][d] + l[*b] * g[*a][d]);
        }
    }
    out
}

/// P1 and P2 basis data of a quadrature rule, tabulated once.
#[derive(Clone, Debug)]
pub struct Tabulation {
    /// The rule.
    pub rule: Quadrature,
    /// P1 values per point.
    pub p1: Vec<[f64; 4]>,
    /// P2 values per point.
    pub p2: Vec<[f64; P2_NODES]>,
    /// P2 reference gradients per point.
    pub p2_grad: Vec<[[f64; 3]; P2_NODES]>,
}

impl Tabulation {
    /// Tabulates the bases at the points of `rule`.
    pub fn new(rule: Quadrature) -> Self {
        let p1 = rule.points.iter().map(|&x| p1_values(x)).collect();
        let p2 = rule.points.iter().map(|&x| p2_values(x)).collect();
        let p2_grad = rule.points.iter().map(|&x| p2_ref_gradients(x)).collect();
        Tabulation {
            rule,
            p1,
            p2,
            p2_grad,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.rule.len()
    }

    /// Whether the rule has no points.
    pub fn is_empty(&self) -> bool {
        self.rule.is_empty()
    }
}

/// The isoparametric map at one point: Jacobian determinant and inverse.
#[derive(Clone, Copy, Debug)]
pub struct MapAtPoint {
    /// `det J`.
    pub det_j: f64,
    /// `J⁻¹` (row `a` = ∂ξa/∂x).
    pub inv_j: [[f64; 3]; 3],
}

impl MapAtPoint {
    /// The map at a point from the cell's ten node positions and the P2 reference gradients there.
    #[inline]
    pub fn new(nodes: &[Point; P2_NODES], ref_grad: &[[f64; 3]; P2_NODES]) -> Self {
        // J[a][b] = ∂x_a/∂ξ_b = Σ_i x_i[a] ∂φ_i/∂ξ_b
        let mut j = [[0.0; 3]; 3];
        for (x, g) in nodes.iter().zip(ref_grad) {
            for a in 0..3 {
                for b in 0..3 {
                    j[a][b] += x[a] * g[b];
                }
            }
        }
        let (det_j, inv_j) = invert3(j);
        MapAtPoint { det_j, inv_j }
    }

    /// Physical gradient from a reference gradient: `∇φ = J⁻ᵀ ∇ξφ`.
    #[inline]
    pub fn gradient(&self, ref_grad: [f64; 3]) -> [f64; 3] {
        let k = &self.inv_j;
        [
            k[0][0] * ref_grad[0] + k[1][0] * ref_grad[1] + k[2][0] * ref_grad[2],
            k[0][1] * ref_grad[0] + k[1][1] * ref_grad[1] + k[2][1] * ref_grad[2],
            k[0][2] * ref_grad[0] + k[1][2] * ref_grad[1] + k[2][2] * ref_grad[2],
        ]
    }
}

/// Jacobian `J = [x1 − x0, x2 − x0, x3 − x0]` (columns) of the affine map of the
/// straight tetrahedron with vertices `x`.
#[inline]
pub fn affine_jacobian(x: [Point; 4]) -> [[f64; 3]; 3] {
    let mut j = [[0.0; 3]; 3];
    for (b, v) in x[1..].iter().enumerate() {
        for a in 0..3 {
            j[a][b] = v[a] - x[0][a];
        }
    }
    j
}

/// Physical position at a reference point.
#[inline]
pub fn map_point(nodes: &[Point; P2_NODES], values: &[f64; P2_NODES]) -> Point {
    let mut x = [0.0; 3];
    for (p, v) in nodes.iter().zip(values) {
        for a in 0..3 {
            x[a] += v * p[a];
        }
    }
    x
}

/// Six-node triangle shape functions and their `s`, `t` derivatives at `(s, t)`:
/// vertices, then edges (0,1), (1,2), (2,0) (VTK's quadratic-triangle order).
pub fn p2_triangle(s: f64, t: f64) -> ([f64; 6], [f64; 6], [f64; 6]) {
    let l = [1.0 - s - t, s, t];
    let dl_ds = [-1.0, 1.0, 0.0];
    let dl_dt = [-1.0, 0.0, 1.0];
    let mut v = [0.0; 6];
    let mut ds = [0.0; 6];
    let mut dt = [0.0; 6];
    for i in 0..3 {
        v[i] = l[i] * (2.0 * l[i] - 1.0);
        ds[i] = (4.0 * l[i] - 1.0) * dl_ds[i];
        dt[i] = (4.0 * l[i] - 1.0) * dl_dt[i];
    }
    for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
        v[3 + k] = 4.0 * l[a] * l[b];
        ds[3 + k] = 4.0 * (l[a] * dl_ds[b] + l[b] * dl_ds[a]);
        dt[3 + k] = 4.0 * (l[a] * dl_dt[b] + l[b] * dl_dt[a]);
    }
    (v, ds, dt)
}

/// Tangents `(∂x/∂s, ∂x/∂t)` of a six-node triangle with nodes `x`, from the
/// shape-function derivatives `ds`, `dt` of [`p2_triangle`] at a point.
pub fn p2_triangle_tangents(x: &[Point; 6], ds: &[f64; 6], dt: &[f64; 6]) -> (Point, Point) {
    let mut ts = [0.0; 3];
    let mut tt = [0.0; 3];
    for k in 0..6 {
        for a in 0..3 {
            ts[a] += ds[k] * x[k][a];
            tt[a] += dt[k] * x[k][a];
        }
    }
    (ts, tt)
}

/// The gradient `[i][j] = ∂u_j/∂x_i` of a P2 vector field at a quadrature point.
#[inline]
pub fn p2_gradient(
    values: &[[f64; 3]],
    dofs: &[u32],
    grads: &[[f64; 3]; P2_NODES],
) -> [[f64; 3]; 3] {
    let mut g = [[0.0; 3]; 3];
    for k in 0..P2_NODES {
        let u = values[dofs[k] as usize];
        for i in 0..3 {
            for j in 0..3 {
                g[i][j] += grads[k][i] * u[j];
            }
        }
    }
    g
}

/// A P2 vector field's value at a quadrature point.
#[inline]
pub fn p2_value(values: &[[f64; 3]], dofs: &[u32], phi: &[f64; P2_NODES]) -> [f64; 3] {
    let mut u = [0.0; 3];
    for k in 0..P2_NODES {
        let v = values[dofs[k] as usize];
        for j in 0..3 {
            u[j] += phi[k] * v[j];
        }
    }
    u
}

/// Reference coordinates of the ten P2 nodes.
pub fn p2_reference_nodes() -> [[f64; 3]; P2_NODES] {
    let v = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut out = [[0.0; 3]; P2_NODES];
    out[..4].copy_from_slice(&v);
    for (k, [a, b]) in TET_EDGES.iter().enumerate() {
        for d in 0..3 {
            out[4 + k][d] = 0.5 * (v[*a][d] + v[*b][d]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p2_is_nodal_and_gradients_match_finite_differences() {
        let nodes = p2_reference_nodes();
        for (i, x) in nodes.iter().enumerate() {
            let v = p2_values(*x);
            for (j, vj) in v.iter().enumerate() {
                assert!((vj - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let x = [0.21, 0.17, 0.33];
        let g = p2_ref_gradients(x);
        let h = 1e-6;
        for d in 0..3 {
            let mut xp = x;
            let mut xm = x;
            xp[d] += h;
            xm[d] -= h;
            let (vp, vm) = (p2_values(xp), p2_values(xm));
            for i in 0..P2_NODES {
                assert!(((vp[i] - vm[i]) / (2.0 * h) - g[i][d]).abs() < 1e-8);
            }
        }
    }
}
