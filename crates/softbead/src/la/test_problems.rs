//! Matrices for the solver tests and benchmarks: finite differences and P1/P2
//! finite elements on a structured tetrahedral grid of the unit cube.
//!
//! The grid has `n³` cubes of side `h = 1/n`, each split into the six Kuhn
//! tetrahedra around the diagonal `(0,0,0)–(1,1,1)`. With that split every point
//! of the doubled grid `(2n+1)³` is a P2 node (vertices, and midpoints of the
//! axis edges, face diagonals and body diagonals), so P2 nodes are indexed by
//! their doubled coordinates. Dirichlet nodes (on the cube's boundary) are
//! eliminated: only interior nodes are unknowns.
//!
//! Element loops index the local node arrays directly; that reads as the math.
#![allow(clippy::needless_range_loop)]

use super::{CsrMatrix, SparsityPattern};
use rayon::prelude::*;
use std::sync::Arc;

/// Assembles per-row column/value lists (duplicates summed) into a matrix.
pub(crate) fn from_rows(ncols: usize, rows: Vec<Vec<(u32, f64)>>) -> CsrMatrix {
    let rows: Vec<Vec<(u32, f64)>> = rows
        .into_par_iter()
        .map(|mut r| {
            r.sort_unstable_by_key(|p| p.0);
            let mut out: Vec<(u32, f64)> = Vec::with_capacity(r.len());
            for (j, v) in r {
                match out.last_mut() {
                    Some(l) if l.0 == j => l.1 += v,
                    _ => out.push((j, v)),
                }
            }
            out
        })
        .collect();
    let mut row_ptr = vec![0];
    let mut col_idx = Vec::new();
    let mut values = Vec::new();
    for r in &rows {
        for &(c, v) in r {
            col_idx.push(c);
            values.push(v);
        }
        row_ptr.push(col_idx.len());
    }
    let nrows = rows.len();
    CsrMatrix::from_parts(
        Arc::new(SparsityPattern::from_raw(nrows, ncols, row_ptr, col_idx)),
        values,
    )
}

/// 7-point finite-difference Laplacian `−∇·(μ∇u)` on the interior nodes of an
/// `n³` grid with spacing `1/(n+1)` (Dirichlet boundary eliminated), `μ` taken at
/// face midpoints.
pub(crate) fn laplace_7pt(n: usize, mu: impl Fn([f64; 3]) -> f64 + Sync) -> CsrMatrix {
    let h = 1.0 / (n + 1) as f64;
    let idx = |i: usize, j: usize, k: usize| (i + n * (j + n * k)) as u32;
    let rows: Vec<Vec<(u32, f64)>> = (0..n * n * n)
        .into_par_iter()
        .map(|g| {
            let (i, j, k) = (g % n, (g / n) % n, g / (n * n));
            let p = [(i + 1) as f64 * h, (j + 1) as f64 * h, (k + 1) as f64 * h];
            let mut e = Vec::with_capacity(7);
            let mut diag = 0.0;
            for d in 0..3 {
                for s in [-1i64, 1] {
                    let mut q = p;
                    q[d] += 0.5 * s as f64 * h;
                    let c = mu(q);
                    diag += c;
                    let mut ijk = [i as i64, j as i64, k as i64];
                    ijk[d] += s;
                    if ijk.iter().all(|&t| t >= 0 && t < n as i64) {
                        e.push((idx(ijk[0] as usize, ijk[1] as usize, ijk[2] as usize), -c));
                    }
                }
            }
            e.push((g as u32, diag));
            e
        })
        .collect();
    from_rows(n * n * n, rows)
}

/// `μ` with value `inside` in the ball of radius `r` around the cube's centre, 1 outside.
pub(crate) fn sphere_jump(inside: f64, r: f64) -> impl Fn([f64; 3]) -> f64 + Sync + Copy {
    move |p: [f64; 3]| {
        let d2 = (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2) + (p[2] - 0.5).powi(2);
        if d2 < r * r {
            inside
        } else {
            1.0
        }
    }
}

/// The six Kuhn tetrahedra of the unit cube as corner indices `bit0 = x, bit1 = y,
/// bit2 = z`: paths 0 → 7 that add one axis at a time.
const KUHN: [[usize; 4]; 6] = {
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut t = [[0; 4]; 6];
    let mut p = 0;
    while p < 6 {
        let mut c = 0;
        let mut k = 0;
        while k < 3 {
            c |= 1 << perms[p][k];
            t[p][k + 1] = c;
            k += 1;
        }
        p += 1;
    }
    t
};

/// The structured Kuhn grid of the unit cube with `n³` cubes.
pub(crate) struct KuhnGrid {
    pub n: usize,
}

/// Local P2 node order: vertices 0–3, then edges 01, 02, 03, 12, 13, 23.
const P2_EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

/// Gradients of the barycentric coordinates and the volume of a tetrahedron.
fn barycentric_gradients(x: &[[f64; 3]; 4]) -> ([[f64; 3]; 4], f64) {
    let e = |k: usize| [x[k][0] - x[0][0], x[k][1] - x[0][1], x[k][2] - x[0][2]];
    let (a, b, c) = (e(1), e(2), e(3));
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0]);
    // Rows of J⁻¹ (J has columns a, b, c) are (b×c, c×a, a×b)/det.
    let g1 = cross(b, c).map(|v| v / det);
    let g2 = cross(c, a).map(|v| v / det);
    let g3 = cross(a, b).map(|v| v / det);
    let g0 = [
        -(g1[0] + g2[0] + g3[0]),
        -(g1[1] + g2[1] + g3[1]),
        -(g1[2] + g2[2] + g3[2]),
    ];
    ([g0, g1, g2, g3], det.abs() / 6.0)
}

/// The degree-2 four-point rule on a tetrahedron (barycentric points, weights sum 1).
const QUAD4: [[f64; 4]; 4] = {
    let a = 0.585_410_196_624_968_5;
    let b = 0.138_196_601_125_010_5;
    [[a, b, b, b], [b, a, b, b], [b, b, a, b], [b, b, b, a]]
};

/// Gradients of the ten P2 basis functions at barycentric point `l`.
fn p2_gradients(g: &[[f64; 3]; 4], l: &[f64; 4]) -> [[f64; 3]; 10] {
    let mut out = [[0.0; 3]; 10];
    for v in 0..4 {
        for d in 0..3 {
            out[v][d] = (4.0 * l[v] - 1.0) * g[v][d];
        }
    }
    for (e, &(a, b)) in P2_EDGES.iter().enumerate() {
        for d in 0..3 {
            out[4 + e][d] = 4.0 * (l[a] * g[b][d] + l[b] * g[a][d]);
        }
    }
    out
}

impl KuhnGrid {
    /// Doubled integer coordinates of the corners of the tetrahedra of cube `c`.
    fn tets(&self, c: usize) -> impl Iterator<Item = [[usize; 3]; 4]> {
        let n = self.n;
        let (i, j, k) = (c % n, (c / n) % n, c / (n * n));
        KUHN.iter().map(move |t| {
            t.map(|corner| {
                [
                    2 * (i + (corner & 1)),
                    2 * (j + ((corner >> 1) & 1)),
                    2 * (k + ((corner >> 2) & 1)),
                ]
            })
        })
    }

    fn coords(&self, d: [usize; 3]) -> [f64; 3] {
        let h2 = 0.5 / self.n as f64;
        d.map(|v| v as f64 * h2)
    }

    /// Unknown index of the P2 node at doubled coordinates (interior nodes only).
    fn p2_index(&self, d: [usize; 3]) -> Option<u32> {
        let m = 2 * self.n;
        if d.iter().any(|&v| v == 0 || v == m) {
            return None;
        }
        let w = m - 1;
        Some(((d[0] - 1) + w * ((d[1] - 1) + w * (d[2] - 1))) as u32)
    }

    /// Coordinates of the interior P2 nodes, in unknown order.
    pub fn p2_coordinates(&self) -> Vec<[f64; 3]> {
        let w = 2 * self.n - 1;
        (0..self.num_p2())
            .map(|i| self.coords([i % w + 1, (i / w) % w + 1, i / (w * w) + 1]))
            .collect()
    }

    /// Number of interior P2 nodes.
    pub fn num_p2(&self) -> usize {
        (2 * self.n - 1).pow(3)
    }

    /// Unknown index of an interior vertex (P1), from doubled coordinates.
    fn p1_index(&self, d: [usize; 3]) -> Option<u32> {
        let n = self.n;
        let v = [d[0] / 2, d[1] / 2, d[2] / 2];
        if v.iter().any(|&t| t == 0 || t == n) {
            return None;
        }
        let w = n - 1;
        Some(((v[0] - 1) + w * ((v[1] - 1) + w * (v[2] - 1))) as u32)
    }

    /// Number of interior vertices.
    pub fn num_p1(&self) -> usize {
        (self.n - 1).pow(3)
    }

    /// Index of any vertex (P1 pressure, no boundary condition).
    fn vertex_index(&self, d: [usize; 3]) -> u32 {
        let w = self.n + 1;
        (d[0] / 2 + w * (d[1] / 2 + w * (d[2] / 2))) as u32
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        (self.n + 1).pow(3)
    }

    /// Element-by-element assembly over cubes, in parallel by cube layers; `elem`
    /// adds `(row, col, value)` contributions of one tetrahedron.
    fn assemble(
        &self,
        nrows: usize,
        ncols: usize,
        elem: impl Fn(&[[usize; 3]; 4], &mut Vec<(u32, u32, f64)>) + Sync,
    ) -> CsrMatrix {
        let n = self.n;
        let trip: Vec<Vec<(u32, u32, f64)>> = (0..n)
            .into_par_iter()
            .map(|layer| {
                let mut t = Vec::new();
                for c in layer * n * n..(layer + 1) * n * n {
                    for tet in self.tets(c) {
                        elem(&tet, &mut t);
                    }
                }
                t
            })
            .collect();
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nrows];
        for t in trip {
            for (i, j, v) in t {
                rows[i as usize].push((j, v));
            }
        }
        from_rows(ncols, rows)
    }

    /// P1 stiffness `∫ μ ∇u·∇v` on interior vertices, `μ` at element centroids.
    pub fn p1_laplacian(&self, mu: impl Fn([f64; 3]) -> f64 + Sync) -> CsrMatrix {
        let np = self.num_p1();
        self.assemble(np, np, |tet, out| {
            let x = tet.map(|d| self.coords(d));
            let (g, vol) = barycentric_gradients(&x);
            let c = centroid(&x);
            let m = mu(c) * vol;
            for a in 0..4 {
                let Some(ia) = self.p1_index(tet[a]) else {
                    continue;
                };
                for b in 0..4 {
                    let Some(ib) = self.p1_index(tet[b]) else {
                        continue;
                    };
                    out.push((ia, ib, m * dot3(g[a], g[b])));
                }
            }
        })
    }

    /// Doubled coordinates of the ten P2 nodes of a tetrahedron.
    fn p2_nodes(tet: &[[usize; 3]; 4]) -> [[usize; 3]; 10] {
        let mut d = [[0; 3]; 10];
        d[..4].copy_from_slice(tet);
        for (e, &(a, b)) in P2_EDGES.iter().enumerate() {
            for k in 0..3 {
                d[4 + e][k] = (tet[a][k] + tet[b][k]) / 2;
            }
        }
        d
    }

    /// P2 stiffness `∫ μ ∇u·∇v` on interior P2 nodes.
    pub fn p2_laplacian(&self, mu: impl Fn([f64; 3]) -> f64 + Sync) -> CsrMatrix {
        let nu = self.num_p2();
        self.assemble(nu, nu, |tet, out| {
            let x = tet.map(|d| self.coords(d));
            let (g, vol) = barycentric_gradients(&x);
            let m = mu(centroid(&x)) * vol / 4.0;
            let nodes = Self::p2_nodes(tet).map(|d| self.p2_index(d));
            let mut k = [[0.0; 10]; 10];
            for l in &QUAD4 {
                let gp = p2_gradients(&g, l);
                for a in 0..10 {
                    for b in 0..10 {
                        k[a][b] += m * dot3(gp[a], gp[b]);
                    }
                }
            }
            for a in 0..10 {
                let Some(ia) = nodes[a] else { continue };
                for b in 0..10 {
                    let Some(ib) = nodes[b] else { continue };
                    out.push((ia, ib, k[a][b]));
                }
            }
        })
    }

    /// P2 stiffness on all `(2n+1)³` P2 nodes with the boundary rows and columns
    /// replaced by identity rows (symmetric Dirichlet elimination), and each
    /// node's P1 parents `[v, w]` among all vertices (`v == w` for vertices).
    pub fn p2_laplacian_identity_dirichlet(
        &self,
        mu: impl Fn([f64; 3]) -> f64 + Sync,
    ) -> (CsrMatrix, Vec<[u32; 2]>) {
        let m = 2 * self.n + 1;
        let all = |d: [usize; 3]| (d[0] + m * (d[1] + m * d[2])) as u32;
        let boundary = |d: [usize; 3]| d.iter().any(|&v| v == 0 || v == m - 1);
        let nn = m * m * m;
        let mut a = self.assemble(nn, nn, |tet, out| {
            let x = tet.map(|d| self.coords(d));
            let (g, vol) = barycentric_gradients(&x);
            let w = mu(centroid(&x)) * vol / 4.0;
            let nodes = Self::p2_nodes(tet);
            let mut k = [[0.0; 10]; 10];
            for l in &QUAD4 {
                let gp = p2_gradients(&g, l);
                for a in 0..10 {
                    for b in 0..10 {
                        k[a][b] += w * dot3(gp[a], gp[b]);
                    }
                }
            }
            for a in 0..10 {
                for b in 0..10 {
                    if !boundary(nodes[a]) && !boundary(nodes[b]) {
                        out.push((all(nodes[a]), all(nodes[b]), k[a][b]));
                    }
                }
            }
        });
        // Identity rows on the boundary (the assembly left them empty).
        let mut t: Vec<(u32, u32, f64)> = Vec::new();
        for i in 0..nn {
            let (c, v) = a.row(i);
            if c.is_empty() {
                t.push((i as u32, i as u32, 1.0));
            }
            for (&j, &x) in c.iter().zip(v) {
                t.push((i as u32, j, x));
            }
        }
        a = CsrMatrix::from_triplets(nn, nn, &t);
        let vid = |d: [usize; 3]| self.vertex_index(d);
        let parents = (0..nn)
            .map(|g| {
                let d = [g % m, (g / m) % m, g / (m * m)];
                let lo = d.map(|v| v - v % 2);
                let hi = d.map(|v| v + v % 2);
                [vid(lo), vid(hi)]
            })
            .collect();
        (a, parents)
    }

    /// The P2 → P1 prolongator on interior nodes: a P2 vertex node takes its
    /// vertex's value, an edge node the mean of its two end vertices.
    pub fn p2_to_p1_prolongator(&self) -> CsrMatrix {
        let m = 2 * self.n;
        let mut rows = vec![Vec::new(); self.num_p2()];
        for z in 1..m {
            for y in 1..m {
                for x in 1..m {
                    let d = [x, y, z];
                    let row = self.p2_index(d).unwrap() as usize;
                    // The odd coordinates are the edge direction (Kuhn: +1 in each).
                    let lo = d.map(|v| v - v % 2);
                    let hi = d.map(|v| v + v % 2);
                    if lo == hi {
                        rows[row].push((self.p1_index(d).unwrap(), 1.0));
                    } else {
                        for e in [lo, hi] {
                            if let Some(c) = self.p1_index(e) {
                                rows[row].push((c, 0.5));
                            }
                        }
                    }
                }
            }
        }
        from_rows(self.num_p1(), rows)
    }

    /// Taylor–Hood P2–P1 Stokes system on the unit cube with no-slip walls:
    /// velocity `3 i + c` for interior P2 node `i`, then all vertex pressures.
    /// The viscous form is `∫ 2μ ε(u):ε(v)` (`symmetric_gradient`) or
    /// `∫ μ ∇u:∇v`. Returns `(K, rhs, L, M_p)`: the saddle-point matrix, a
    /// buoyancy-like right-hand side, the scalar P2 viscous Laplacian `L` and the
    /// `1/μ`-weighted pressure mass matrix.
    pub fn stokes(
        &self,
        mu: impl Fn([f64; 3]) -> f64 + Sync,
        symmetric_gradient: bool,
    ) -> (CsrMatrix, Vec<f64>, CsrMatrix, CsrMatrix) {
        let nu = 3 * self.num_p2();
        let np = self.num_vertices();
        let n = nu + np;
        let k = self.assemble(n, n, |tet, out| {
            let x = tet.map(|d| self.coords(d));
            let (g, vol) = barycentric_gradients(&x);
            let mu_e = mu(centroid(&x));
            let w = vol / 4.0;
            let nodes = Self::p2_nodes(tet).map(|d| self.p2_index(d));
            let pres = tet.map(|d| self.vertex_index(d) as usize + nu);
            let mut a = [[[[0.0; 3]; 3]; 10]; 10]; // a[i][j][c][d]
            let mut b = [[[0.0; 3]; 10]; 4]; // b[p][j][d] = −∫ λ_p ∂_d φ_j
            for l in &QUAD4 {
                let gp = p2_gradients(&g, l);
                for i in 0..10 {
                    for j in 0..10 {
                        let gg = w * mu_e * dot3(gp[i], gp[j]);
                        for c in 0..3 {
                            a[i][j][c][c] += gg;
                            if symmetric_gradient {
                                for d in 0..3 {
                                    a[i][j][c][d] += w * mu_e * gp[i][d] * gp[j][c];
                                }
                            }
                        }
                    }
                }
                for p in 0..4 {
                    for j in 0..10 {
                        for d in 0..3 {
                            b[p][j][d] -= w * l[p] * gp[j][d];
                        }
                    }
                }
            }
            for i in 0..10 {
                let Some(ii) = nodes[i] else { continue };
                for j in 0..10 {
                    let Some(jj) = nodes[j] else { continue };
                    for c in 0..3 {
                        for d in 0..3 {
                            let v = a[i][j][c][d];
                            if v != 0.0 {
                                out.push((3 * ii + c as u32, 3 * jj + d as u32, v));
                            }
                        }
                    }
                }
            }
            for p in 0..4 {
                for j in 0..10 {
                    let Some(jj) = nodes[j] else { continue };
                    for d in 0..3 {
                        let v = b[p][j][d];
                        out.push((pres[p] as u32, 3 * jj + d as u32, v));
                        out.push((3 * jj + d as u32, pres[p] as u32, v));
                    }
                }
            }
        });
        // Right-hand side: ∫ f·v with f = (0, 0, 1) in a ball, a shear-like
        // x-force elsewhere; zero pressure part (consistent).
        let mut rhs = vec![0.0; n];
        for c in 0..self.n.pow(3) {
            for tet in self.tets(c) {
                let x = tet.map(|d| self.coords(d));
                let (_, vol) = barycentric_gradients(&x);
                let nodes = Self::p2_nodes(&tet).map(|d| self.p2_index(d));
                for l in &QUAD4 {
                    let p = bary_point(&x, l);
                    let inside = sphere_jump(2.0, 0.3)(p) > 1.0;
                    let f = if inside {
                        [0.0, 0.0, 1.0]
                    } else {
                        [(p[2] - 0.5), 0.0, 0.0]
                    };
                    let phi = p2_values(l);
                    for a in 0..10 {
                        let Some(ia) = nodes[a] else { continue };
                        for d in 0..3 {
                            rhs[3 * ia as usize + d] += vol / 4.0 * f[d] * phi[a];
                        }
                    }
                }
            }
        }
        let lap = self.p2_laplacian(&mu);
        let mp = self.assemble(np, np, |tet, out| {
            let x = tet.map(|d| self.coords(d));
            let (_, vol) = barycentric_gradients(&x);
            let s = vol / 20.0 / mu(centroid(&x));
            let ids = tet.map(|d| self.vertex_index(d));
            for a in 0..4 {
                for b in 0..4 {
                    out.push((ids[a], ids[b], if a == b { 2.0 * s } else { s }));
                }
            }
        });
        (k, rhs, lap, mp)
    }
}

/// The leading `n × n` block of `k` (e.g. the velocity block of a saddle point).
pub(crate) fn leading_block(k: &CsrMatrix, n: usize) -> CsrMatrix {
    let rows: Vec<Vec<(u32, f64)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (c, v) = k.row(i);
            c.iter()
                .zip(v)
                .filter(|(&j, _)| (j as usize) < n)
                .map(|(&j, &x)| (j, x))
                .collect()
        })
        .collect();
    from_rows(n, rows)
}

fn p2_values(l: &[f64; 4]) -> [f64; 10] {
    let mut v = [0.0; 10];
    for k in 0..4 {
        v[k] = l[k] * (2.0 * l[k] - 1.0);
    }
    for (e, &(a, b)) in P2_EDGES.iter().enumerate() {
        v[4 + e] = 4.0 * l[a] * l[b];
    }
    v
}

fn bary_point(x: &[[f64; 3]; 4], l: &[f64; 4]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for k in 0..4 {
        for d in 0..3 {
            p[d] += l[k] * x[k][d];
        }
    }
    p
}

fn centroid(x: &[[f64; 3]; 4]) -> [f64; 3] {
    bary_point(x, &[0.25; 4])
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kuhn_tets_fill_the_cube_and_p2_reproduces_quadratics() {
        let g = KuhnGrid { n: 3 };
        let mut vol = 0.0;
        for c in 0..27 {
            for t in g.tets(c) {
                vol += barycentric_gradients(&t.map(|d| g.coords(d))).1;
            }
        }
        assert!((vol - 1.0).abs() < 1e-12);
        // The P2 stiffness is symmetric with a positive diagonal.
        let k2 = g.p2_laplacian(|_| 1.0);
        let kt = k2.transpose();
        for i in 0..k2.nrows() {
            assert!(k2.get(i, i) > 0.0);
            let (c, v) = k2.row(i);
            for (&j, &x) in c.iter().zip(v) {
                assert!((kt.get(i, j as usize) - x).abs() < 1e-12);
            }
        }
        // The prolongated vertex values of a linear function are its P2 nodal values.
        let p = g.p2_to_p1_prolongator();
        let lin = |d: [usize; 3]| 1.0 + 2.0 * d[0] as f64 - d[1] as f64 + 0.5 * d[2] as f64;
        let m = 2 * g.n;
        let mut v1 = vec![0.0; g.num_p1()];
        for z in (2..m).step_by(2) {
            for y in (2..m).step_by(2) {
                for x in (2..m).step_by(2) {
                    v1[g.p1_index([x, y, z]).unwrap() as usize] = lin([x, y, z]);
                }
            }
        }
        let v2 = p.mul_vec(&v1);
        // Edge nodes next to the boundary miss the boundary vertex value (zero
        // Dirichlet data); interior-only edges match the linear function.
        for z in 1..m {
            for y in 1..m {
                for x in 1..m {
                    let d = [x, y, z];
                    let lo = d.map(|v| v - v % 2);
                    let hi = d.map(|v| v + v % 2);
                    if g.p1_index(lo).is_some() && g.p1_index(hi).is_some() {
                        assert!((v2[g.p2_index(d).unwrap() as usize] - lin(d)).abs() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn stokes_divergence_of_constant_pressure_vanishes() {
        let g = KuhnGrid { n: 3 };
        let (k, rhs, lap, mp) = g.stokes(|_| 1.0, true);
        let nu = 3 * g.num_p2();
        let mut x = vec![0.0; k.nrows()];
        x[nu..].iter_mut().for_each(|v| *v = 1.0);
        let y = k.mul_vec(&x);
        assert!(y[..nu].iter().all(|v| v.abs() < 1e-12), "Bᵀ 1 ≠ 0");
        assert!(rhs[nu..].iter().all(|&v| v == 0.0));
        assert_eq!(lap.nrows(), g.num_p2());
        let total: f64 = mp.values().iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "∫ 1 = {total}");
    }
}
