//! Smoothed-aggregation algebraic multigrid for symmetric positive definite matrices.
//!
//! The method of Vaněk, Mandel & Brezina (*Computing* 56, 1996), for the matrices
//! of P1/P2 Laplace-like operators `−∇·(μ∇u)` with possibly large jumps in `μ`:
//!
//! 1. **Strength of connection** (symmetric, scaled): `j` is a strong neighbour of
//!    `i` if `|a_ij| ≥ θ_l √(|a_ii a_jj|)` (for blocks, Frobenius norms of the node
//!    blocks), with `θ_l = θ 2^{-l}` on level `l` as in the paper (coarse
//!    operators have wider, weaker-looking stencils). Weak entries are dropped from the *filtered matrix* `A_F` and added
//!    to its diagonal, which keeps the row sums (so `A_F 1 = A 1`).
//! 2. **Aggregation** of the strong graph, greedily in three phases: (1) a node
//!    whose strong neighbours are all free forms an aggregate with them; (2) free
//!    nodes join the phase-1 aggregate they are most strongly connected to;
//!    (3) what is left forms aggregates with its free strong neighbours. Nodes
//!    without strong neighbours (Dirichlet rows) are not aggregated.
//! 3. **Tentative prolongator** `P₀`: per aggregate, a QR factorisation of the
//!    near-null-space vectors restricted to it (`P₀` has orthonormal columns and
//!    reproduces the near null space; the `R` factors form the coarse one).
//! 4. **Prolongator smoothing** by damped Jacobi: `P = (I − ω D_F⁻¹ A_F) P₀` with
//!    `ω = (4/3) / ρ(D_F⁻¹ A_F)`, the spectral radius estimated by Lanczos.
//! 5. **Galerkin** coarse operator `A_c = Pᵀ A P` (threaded sparse products).
//!
//! Levels are built until at most `max_coarse_size` unknowns remain; that level
//! is solved exactly by a dense Cholesky inverse. The cycle is a V-cycle with
//! Chebyshev smoothing on `D⁻¹A` (degree `smoother_degree`, interval
//! `[λ/eig_ratio, λ]` with `λ = 1.1 λ_max` estimated by Lanczos), the same
//! polynomial before and after the coarse correction; the cycle is therefore a
//! fixed symmetric positive definite operator, fit as a CG or MINRES
//! preconditioner. A cycle allocates nothing: per-level work vectors are built on
//! first use and kept in a pool. The level matrices are kept in single precision
//! by default (vectors and arithmetic in double): the cycle is memory-bound.
//!
//! **Several right-hand sides.** [`Amg::interleaved`] applies the same scalar
//! hierarchy to `K` interleaved components (`x₀, y₀, z₀, x₁, …`): the matrices are
//! swept once for all components, which is how the three velocity components of a
//! Stokes problem share the scalar viscous Laplacian's hierarchy.
//!
//! **User levels.** [`Amg::from_matrix_with_prolongator`] puts a given fine level
//! and prolongator on top of the algebraic hierarchy, e.g. the P2 → P1
//! interpolation of a p-multigrid built by [`p2_to_p1_prolongator`] (vertex nodes
//! take the vertex value, edge nodes the mean of their two vertices). For P2
//! matrices this is the better choice: the P1 Galerkin level is four times
//! sparser than the first aggregation level, and fewer iterations are needed.
//!
//! Measured (PCG to `1e-8`, defaults): 7-point Laplacian 20³/40³/60³: 8/9/10
//! iterations; P1/P2 Laplacians on Kuhn grids: 8–9; P2 with a viscosity ratio of
//! 1000 in a ball: 14; see the tests and `la::bench`.

use super::kernels::{self, Chebyshev, CsrF32, SparseRows};
use super::{CsrMatrix, LinearOperator, SparsityPattern};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Setup parameters of [`Amg`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmgParams {
    /// Strength threshold `θ`: `j` is a strong neighbour of `i` if
    /// `|a_ij| ≥ θ √(|a_ii a_jj|)`; default `0.08`, range `[0, 1)`.
    pub strength_threshold: f64,
    /// Factor applied to `θ` per level, `θ_l = θ · decay^l` (Vaněk et al. halve it,
    /// since coarse operators have wider, weaker-looking stencils); default `0.5`,
    /// range `(0, 1]`.
    pub strength_decay: f64,
    /// Smooth the prolongator with the filtered matrix (weak entries lumped onto
    /// the diagonal) rather than `A`; sparser coarse levels. Default `true`.
    pub filter_weak_connections: bool,
    /// Damping of the prolongator smoother, `ω ρ(D⁻¹A)`; default `4/3`, range `(0, 2)`.
    pub prolongator_damping: f64,
    /// A level with at most this many unknowns is the coarsest, solved by a dense
    /// factorisation; default `1000`, range `[1, 6000]`.
    pub max_coarse_size: usize,
    /// Maximum number of levels including the coarsest; default `25`.
    pub max_levels: usize,
    /// Degree of the Chebyshev smoother (matrix sweeps per smoothing); default `2`.
    pub smoother_degree: usize,
    /// Ratio `λ_max / λ_min` of the interval the Chebyshev smoother damps;
    /// default `10`, range `> 1`.
    pub smoother_eig_ratio: f64,
    /// Lanczos steps to estimate `λ_max(D⁻¹A)` per level; default `12`.
    pub lanczos_steps: usize,
    /// Store the level operators and transfers in single precision (the setup
    /// and all vector arithmetic stay double): the cycle is memory-bound and
    /// the values are most of its traffic. The cycle is then an exact V-cycle
    /// of the `f32`-rounded operator, still symmetric positive definite. Default
    /// `true`.
    pub single_precision: bool,
}

impl Default for AmgParams {
    fn default() -> Self {
        AmgParams {
            strength_threshold: 0.08,
            strength_decay: 0.5,
            filter_weak_connections: true,
            prolongator_damping: 4.0 / 3.0,
            max_coarse_size: 1000,
            max_levels: 25,
            smoother_degree: 2,
            smoother_eig_ratio: 10.0,
            lanczos_steps: 12,
            single_precision: true,
        }
    }
}

/// Vectors that the matrix nearly annihilates and that the coarse levels must
/// represent exactly.
#[derive(Clone, Debug, PartialEq)]
pub enum NearNullSpace {
    /// The constant vector (scalar Laplace-like problems).
    Constant,
    /// General vectors (each of the matrix size) with `block_size` interleaved
    /// unknowns per node, aggregated together: e.g. `block_size = 3` and the six
    /// rigid-body modes for a vector (elasticity-like) operator.
    Vectors {
        /// Unknowns per node, interleaved (`3 i + c` for three components).
        block_size: usize,
        /// The vectors; at most `2 block_size` of them.
        vectors: Vec<Vec<f64>>,
    },
}

/// Size of one level of the hierarchy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelStats {
    /// Unknowns.
    pub rows: usize,
    /// Stored entries of the level operator.
    pub nnz: usize,
    /// Stored entries of the prolongator to this level from the next coarser one
    /// (zero on the coarsest level).
    pub prolongator_nnz: usize,
    /// Upper end of the smoother's interval, `1.1 λ_max(D⁻¹A)` estimated (zero
    /// on the coarsest level).
    pub smoother_lambda_max: f64,
}

/// Wall-clock time of the setup stages, summed over levels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetupTimings {
    /// Strength graph, filtered matrix and aggregation.
    pub aggregation: Duration,
    /// Tentative prolongator and its Jacobi smoothing (including `ρ` estimates).
    pub prolongator: Duration,
    /// Galerkin products `Pᵀ A P`.
    pub galerkin: Duration,
    /// Smoother setup (diagonals, Lanczos estimates of `λ_max(D⁻¹A)`).
    pub smoother: Duration,
    /// Dense factorisation and inverse of the coarsest level.
    pub coarse_solver: Duration,
    /// Whole setup.
    pub total: Duration,
}

/// What the setup built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AmgStats {
    /// Per level, finest first.
    pub levels: Vec<LevelStats>,
    /// `Σ nnz(A_l) / nnz(A_0)`.
    pub operator_complexity: f64,
    /// `Σ rows(A_l) / rows(A_0)`.
    pub grid_complexity: f64,
    /// Setup time per stage.
    pub timings: SetupTimings,
    /// Bytes held by the hierarchy (matrices, prolongators, coarse inverse,
    /// diagonals); the finest matrix's pattern is shared with the caller's and
    /// not counted, its values are.
    pub memory_bytes: usize,
}

impl std::fmt::Display for AmgStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "AMG: {} levels, operator complexity {:.3}, grid complexity {:.3}, {:.1} MB, setup {:.3} s",
            self.levels.len(),
            self.operator_complexity,
            self.grid_complexity,
            self.memory_bytes as f64 / 1e6,
            self.timings.total.as_secs_f64()
        )?;
        for (l, s) in self.levels.iter().enumerate() {
            writeln!(
                f,
                "  level {l:2}: {:>9} rows {:>11} nnz ({:5.1}/row)",
                s.rows,
                s.nnz,
                s.nnz as f64 / s.rows.max(1) as f64
            )?;
        }
        let t = &self.timings;
        write!(
            f,
            "  setup: aggregation {:.3} s, prolongator {:.3} s, galerkin {:.3} s, smoother {:.3} s, coarse {:.3} s",
            t.aggregation.as_secs_f64(),
            t.prolongator.as_secs_f64(),
            t.galerkin.as_secs_f64(),
            t.smoother.as_secs_f64(),
            t.coarse_solver.as_secs_f64()
        )
    }
}

/// One non-coarsest level: operator, smoother and transfer to the next coarser.
struct Level {
    matrices: LevelMatrices,
    inv_diag: Vec<f64>,
    smoother: Chebyshev,
    stats: LevelStats,
    /// Rows of the next coarser level.
    coarse_rows: usize,
    memory_bytes: usize,
}

/// The operator `a`, the prolongator `p` from the next coarser level
/// (`rows × coarse rows`) and its transpose, the restriction `r`.
struct Transfer<M> {
    a: M,
    p: M,
    r: M,
}

/// A level's matrices in double or single precision.
enum LevelMatrices {
    Double(Transfer<CsrMatrix>),
    Single(Transfer<CsrF32>),
}

impl Level {
    /// `shares_pattern`: `a`'s pattern is the caller's (not counted in memory).
    fn new(
        a: CsrMatrix,
        inv_diag: Vec<f64>,
        smoother: Chebyshev,
        p: CsrMatrix,
        r: CsrMatrix,
        single: bool,
        shares_pattern: bool,
    ) -> Level {
        let stats = LevelStats {
            rows: a.nrows(),
            nnz: a.nnz(),
            prolongator_nnz: p.nnz(),
            smoother_lambda_max: smoother.lambda_max,
        };
        let coarse_rows = p.ncols();
        let value_bytes = if single { 4 } else { 8 };
        let pattern_bytes = |m: &CsrMatrix| m.nnz() * 4 + (m.nrows() + 1) * 8;
        let mut memory_bytes = (a.nnz() + p.nnz() + r.nnz()) * value_bytes
            + pattern_bytes(&p)
            + pattern_bytes(&r)
            + inv_diag.len() * 8;
        if !shares_pattern {
            memory_bytes += pattern_bytes(&a);
        }
        let matrices = if single {
            LevelMatrices::Single(Transfer {
                a: CsrF32::from_f64(&a),
                p: CsrF32::from_f64(&p),
                r: CsrF32::from_f64(&r),
            })
        } else {
            LevelMatrices::Double(Transfer { a, p, r })
        };
        Level {
            matrices,
            inv_diag,
            smoother,
            stats,
            coarse_rows,
            memory_bytes,
        }
    }
}

/// The solver of the coarsest level.
enum CoarseSolver {
    /// Dense symmetric (pseudo-)inverse, row-major.
    Dense { n: usize, inv: Vec<f64> },
    /// A level too large to invert: smoothed instead (only when coarsening stalls).
    Smoother {
        a: CsrMatrix,
        inv_diag: Vec<f64>,
        smoother: Chebyshev,
    },
}

/// Work vectors of one level for `k` components.
struct LevelWork {
    r: Vec<f64>,
    d: Vec<f64>,
    d_next: Vec<f64>,
    /// Right-hand side and solution on the next coarser level.
    b_coarse: Vec<f64>,
    x_coarse: Vec<f64>,
}

struct Workspace {
    k: usize,
    levels: Vec<LevelWork>,
}

/// A smoothed-aggregation AMG hierarchy; applying it is one V-cycle.
pub struct Amg {
    levels: Vec<Level>,
    coarse: CoarseSolver,
    coarse_rows: usize,
    stats: AmgStats,
    pool: Mutex<Vec<Workspace>>,
}

/// A hierarchy applied to `k` interleaved components at once (see [`Amg::interleaved`]).
#[derive(Clone, Copy)]
pub struct Interleaved<'a> {
    amg: &'a Amg,
    k: usize,
}

impl Amg {
    /// Builds the hierarchy of an SPD matrix with the constant near null space.
    pub fn from_matrix(a: &CsrMatrix, params: &AmgParams) -> Amg {
        Self::with_near_nullspace(a, params, &NearNullSpace::Constant)
    }

    /// Builds the hierarchy with a given near null space.
    pub fn with_near_nullspace(
        a: &CsrMatrix,
        params: &AmgParams,
        nullspace: &NearNullSpace,
    ) -> Amg {
        Builder::new(params).build(a.clone(), None, nullspace)
    }

    /// A user-defined finest level on top of an algebraic hierarchy: level 0 is
    /// `a` with prolongator `p` (`a.nrows() × n_c`), level 1 is `pᵀ a p`, and the
    /// smoothed-aggregation levels below it use `coarse_nullspace` (constants
    /// for P2 → P1).
    pub fn from_matrix_with_prolongator(
        a: &CsrMatrix,
        p: CsrMatrix,
        params: &AmgParams,
        coarse_nullspace: &NearNullSpace,
    ) -> Amg {
        assert_eq!(
            p.nrows(),
            a.nrows(),
            "prolongator rows must match the fine matrix"
        );
        Builder::new(params).build(a.clone(), Some(p), coarse_nullspace)
    }

    /// Size, complexity, memory and setup time of the hierarchy.
    pub fn stats(&self) -> &AmgStats {
        &self.stats
    }

    /// Number of levels, including the coarsest.
    pub fn num_levels(&self) -> usize {
        self.levels.len() + 1
    }

    /// Unknowns of the finest level.
    pub fn size(&self) -> usize {
        self.levels
            .first()
            .map_or(self.coarse_rows, |l| l.stats.rows)
    }

    /// The operator applying one V-cycle to each of `k` interleaved components
    /// (`x[k i + c]`); `k` must be 1, 2 or 3.
    pub fn interleaved(&self, k: usize) -> Interleaved<'_> {
        assert!(
            (1..=3).contains(&k),
            "interleaved AMG supports 1 to 3 components, not {k}"
        );
        Interleaved { amg: self, k }
    }

    /// One V-cycle for `k` interleaved components: `x ≈ A⁻¹ b` (`x` overwritten).
    pub fn vcycle_into(&self, b: &[f64], x: &mut [f64], k: usize) {
        let n = self.size();
        assert_eq!(b.len(), k * n, "rhs length");
        assert_eq!(x.len(), k * n, "solution length");
        let mut ws = self.take_workspace(k);
        match k {
            1 => self.cycle::<1>(0, b, x, &mut ws.levels),
            2 => self.cycle::<2>(0, b, x, &mut ws.levels),
            3 => self.cycle::<3>(0, b, x, &mut ws.levels),
            _ => panic!("interleaved AMG supports 1 to 3 components, not {k}"),
        }
        self.pool.lock().unwrap().push(ws);
    }

    fn take_workspace(&self, k: usize) -> Workspace {
        {
            let mut pool = self.pool.lock().unwrap();
            if let Some(pos) = pool.iter().position(|w| w.k == k) {
                return pool.swap_remove(pos);
            }
        }
        let levels = self
            .levels
            .iter()
            .map(|l| {
                let (n, nc) = (k * l.stats.rows, k * l.coarse_rows);
                LevelWork {
                    r: vec![0.0; n],
                    d: vec![0.0; n],
                    d_next: vec![0.0; n],
                    b_coarse: vec![0.0; nc],
                    x_coarse: vec![0.0; nc],
                }
            })
            .collect();
        Workspace { k, levels }
    }

    fn cycle<const K: usize>(&self, l: usize, b: &[f64], x: &mut [f64], work: &mut [LevelWork]) {
        if l == self.levels.len() {
            self.coarse_solve::<K>(b, x);
            return;
        }
        match &self.levels[l].matrices {
            LevelMatrices::Double(t) => self.cycle_level::<K, _>(l, t, b, x, work),
            LevelMatrices::Single(t) => self.cycle_level::<K, _>(l, t, b, x, work),
        }
    }

    /// Smoothing, restriction, coarse correction and smoothing on level `l`.
    fn cycle_level<const K: usize, M: SparseRows>(
        &self,
        l: usize,
        t: &Transfer<M>,
        b: &[f64],
        x: &mut [f64],
        work: &mut [LevelWork],
    ) {
        let lev = &self.levels[l];
        let (w, rest) = work.split_first_mut().expect("one work set per level");
        kernels::chebyshev_from_zero_slices::<K, M>(
            &t.a,
            &lev.inv_diag,
            &lev.smoother,
            b,
            x,
            (&mut w.r, &mut w.d, &mut w.d_next),
            true,
        );
        kernels::spmv::<K, M>(&t.r, &w.r, &mut w.b_coarse);
        self.cycle::<K>(l + 1, &w.b_coarse, &mut w.x_coarse, rest);
        kernels::spmv_add::<K, M>(&t.p, &w.x_coarse, x);
        kernels::chebyshev_smooth_slices::<K, M>(
            &t.a,
            &lev.inv_diag,
            &lev.smoother,
            b,
            x,
            (&mut w.r, &mut w.d, &mut w.d_next),
        );
    }

    fn coarse_solve<const K: usize>(&self, b: &[f64], x: &mut [f64]) {
        match &self.coarse {
            CoarseSolver::Dense { n, inv } => {
                let n = *n;
                let rows = if n * n < 200_000 { n.max(1) } else { 32 };
                x.par_chunks_mut(K * rows).enumerate().for_each(|(t, xs)| {
                    for (li, xi) in xs.chunks_exact_mut(K).enumerate() {
                        let row = &inv[(t * rows + li) * n..(t * rows + li + 1) * n];
                        let mut s = [0.0; K];
                        for (j, &v) in row.iter().enumerate() {
                            for c in 0..K {
                                s[c] += v * b[K * j + c];
                            }
                        }
                        xi.copy_from_slice(&s);
                    }
                });
            }
            CoarseSolver::Smoother {
                a,
                inv_diag,
                smoother,
            } => {
                let len = K * a.nrows();
                let (mut r, mut d, mut dn) = (vec![0.0; len], vec![0.0; len], vec![0.0; len]);
                kernels::chebyshev_from_zero_slices::<K, CsrMatrix>(
                    a,
                    inv_diag,
                    smoother,
                    b,
                    x,
                    (&mut r, &mut d, &mut dn),
                    false,
                );
            }
        }
    }
}

/// Marks a missing P1 vertex in [`p2_to_p1_prolongator`].
pub const NO_VERTEX: u32 = u32::MAX;

/// The P2 → P1 interpolation that makes a p-multigrid level on top of the
/// algebraic hierarchy (see [`Amg::from_matrix_with_prolongator`]).
///
/// `parents[i] = [v, w]` names the P1 vertices of unknown `i` of the P2 matrix `a`:
/// `v == w` for a vertex node (interpolation weight 1), the two ends of its edge
/// for an edge node (weights ½); vertex indices are any numbering below
/// `num_vertices` (e.g. all mesh vertices), or [`NO_VERTEX`]. The coarse unknowns
/// are the vertices that are unknowns of `a` themselves (some row has parents
/// `[v, v]`), in increasing vertex order: vertices whose P2 unknown was
/// eliminated (Dirichlet) drop out, and so do those whose row has no
/// off-diagonal entries (a Dirichlet row kept as an identity row; such rows get
/// no interpolation either). The coarse problem thus keeps the Dirichlet
/// condition. Returns the `a.nrows() × n_c` prolongator.
pub fn p2_to_p1_prolongator(a: &CsrMatrix, parents: &[[u32; 2]], num_vertices: usize) -> CsrMatrix {
    let n = a.nrows();
    assert_eq!(parents.len(), n, "one parent pair per row");
    let constrained: Vec<bool> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            let (c, v) = a.row(i);
            c.iter().zip(v).all(|(&j, &x)| j as usize == i || x == 0.0)
        })
        .collect();
    let mut coarse = vec![0u32; num_vertices]; // 0: absent, 1: present, then index + 1
    for (i, pr) in parents.iter().enumerate() {
        if pr[0] == pr[1] && pr[0] != NO_VERTEX {
            assert!((pr[0] as usize) < num_vertices, "vertex index out of range");
            coarse[pr[0] as usize] = if constrained[i] { 0 } else { 1 };
        }
    }
    let mut nc = 0u32;
    for c in coarse.iter_mut() {
        if *c == 1 {
            nc += 1;
            *c = nc;
        }
    }
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0);
    let mut col_idx = Vec::with_capacity(2 * n);
    let mut values = Vec::with_capacity(2 * n);
    for (i, &[v, w]) in parents.iter().enumerate() {
        if !constrained[i] {
            let id = |u: u32| {
                if u == NO_VERTEX {
                    0
                } else {
                    coarse[u as usize]
                }
            };
            if v == w {
                if id(v) > 0 {
                    col_idx.push(id(v) - 1);
                    values.push(1.0);
                }
            } else {
                let (mut a, mut b) = (id(v), id(w));
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                for c in [a, b] {
                    if c > 0 {
                        col_idx.push(c - 1);
                        values.push(0.5);
                    }
                }
            }
        }
        row_ptr.push(col_idx.len());
    }
    let pattern = Arc::new(SparsityPattern::from_raw(n, nc as usize, row_ptr, col_idx));
    CsrMatrix::from_parts(pattern, values)
}

impl LinearOperator for Amg {
    fn nrows(&self) -> usize {
        self.size()
    }
    fn ncols(&self) -> usize {
        self.size()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        self.vcycle_into(x, y, 1);
    }
}

impl LinearOperator for Interleaved<'_> {
    fn nrows(&self) -> usize {
        self.k * self.amg.size()
    }
    fn ncols(&self) -> usize {
        self.nrows()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        self.amg.vcycle_into(x, y, self.k);
    }
}

/// Strength graph of the nodes (strong neighbours, sorted, diagonal excluded).
struct StrengthGraph {
    ptr: Vec<usize>,
    adj: Vec<u32>,
    /// `|A_ij|²` (Frobenius norm of the node block, squared) per strong edge.
    weight: Vec<f64>,
}

impl StrengthGraph {
    fn num_nodes(&self) -> usize {
        self.ptr.len() - 1
    }
    fn neighbours(&self, i: usize) -> (&[u32], &[f64]) {
        let r = self.ptr[i]..self.ptr[i + 1];
        (&self.adj[r.clone()], &self.weight[r])
    }
}

const UNAGGREGATED: u32 = u32::MAX;

/// The hierarchy under construction.
struct Builder<'p> {
    params: &'p AmgParams,
    timings: SetupTimings,
}

impl<'p> Builder<'p> {
    fn new(params: &'p AmgParams) -> Self {
        assert!(
            params.smoother_degree >= 1,
            "smoother_degree must be at least 1"
        );
        assert!(
            params.smoother_eig_ratio > 1.0,
            "smoother_eig_ratio must exceed 1"
        );
        assert!(params.max_levels >= 1 && params.max_coarse_size >= 1);
        Builder {
            params,
            timings: SetupTimings::default(),
        }
    }

    fn build(mut self, a0: CsrMatrix, fine_p: Option<CsrMatrix>, nullspace: &NearNullSpace) -> Amg {
        let t_total = Instant::now();
        assert_eq!(a0.nrows(), a0.ncols(), "AMG needs a square matrix");
        let mut levels = Vec::new();
        let single = self.params.single_precision;
        let mut a = a0;
        if let Some(p) = fine_p {
            let (inv_diag, smoother) = self.smoother_for(&a);
            let t = Instant::now();
            let r = p.transpose();
            let ac = galerkin(&r, &a, &p);
            self.timings.galerkin += t.elapsed();
            let first = levels.is_empty();
            levels.push(Level::new(a, inv_diag, smoother, p, r, single, first));
            a = ac;
        }
        let n = a.nrows();
        let (mut block, mut b) = match nullspace {
            NearNullSpace::Constant => (1, vec![1.0; n]),
            NearNullSpace::Vectors {
                block_size,
                vectors,
            } => {
                assert!(
                    *block_size >= 1 && n % block_size == 0,
                    "size must be a multiple of block_size"
                );
                assert!(
                    !vectors.is_empty() && vectors.len() <= 2 * block_size,
                    "1 to 2·block_size vectors"
                );
                let m = vectors.len();
                let mut b = vec![0.0; n * m];
                for (c, v) in vectors.iter().enumerate() {
                    assert_eq!(v.len(), n, "near-null-space vector length");
                    for i in 0..n {
                        b[i * m + c] = v[i];
                    }
                }
                (*block_size, b)
            }
        };
        let mut m = b.len() / n.max(1);
        let mut theta = self.params.strength_threshold;
        while levels.len() + 1 < self.params.max_levels && a.nrows() > self.params.max_coarse_size {
            let t = Instant::now();
            let (graph, filtered) = strength(&a, block, theta, self.params.filter_weak_connections);
            theta *= self.params.strength_decay;
            let (agg, num_agg) = aggregate(&graph);
            self.timings.aggregation += t.elapsed();
            if num_agg == 0 || num_agg * m >= a.nrows() {
                break; // nothing to coarsen
            }
            let (inv_diag, smoother) = self.smoother_for(&a);
            let t = Instant::now();
            let (p0, b_coarse) = tentative_prolongator(&agg, num_agg, block, &b, m);
            let p = match &filtered {
                Some(af) => {
                    smooth_prolongator(af, &kernels::inverse_diagonal(af), &p0, self.params)
                }
                None => smooth_prolongator(&a, &inv_diag, &p0, self.params),
            };
            drop(filtered);
            self.timings.prolongator += t.elapsed();
            let t = Instant::now();
            let r = p.transpose();
            let ac = galerkin(&r, &a, &p);
            self.timings.galerkin += t.elapsed();
            let first = levels.is_empty();
            levels.push(Level::new(a, inv_diag, smoother, p, r, single, first));
            a = ac;
            b = b_coarse;
            block = m;
            m = b.len() / a.nrows().max(1);
        }
        let t = Instant::now();
        let coarse_rows = a.nrows();
        let coarse_nnz = a.nnz();
        let coarse = if a.nrows() <= DENSE_LIMIT.max(self.params.max_coarse_size) {
            CoarseSolver::Dense {
                n: a.nrows(),
                inv: dense_inverse(&a),
            }
        } else {
            let (inv_diag, _) = self.smoother_for(&a);
            let lmax = 1.1 * kernels::estimate_lambda_max(&a, &inv_diag, self.params.lanczos_steps);
            let smoother = Chebyshev::new(10, lmax / 30.0, lmax);
            CoarseSolver::Smoother {
                a,
                inv_diag,
                smoother,
            }
        };
        self.timings.coarse_solver += t.elapsed();
        self.timings.total = t_total.elapsed();

        let mut lstats: Vec<LevelStats> = levels.iter().map(|l| l.stats).collect();
        lstats.push(LevelStats {
            rows: coarse_rows,
            nnz: coarse_nnz,
            prolongator_nnz: 0,
            smoother_lambda_max: 0.0,
        });
        let (n0, nnz0) = (lstats[0].rows.max(1) as f64, lstats[0].nnz.max(1) as f64);
        let mut memory: usize = levels.iter().map(|l| l.memory_bytes).sum();
        memory += match &coarse {
            CoarseSolver::Dense { inv, .. } => inv.len() * 8,
            CoarseSolver::Smoother { a, inv_diag, .. } => a.memory_bytes() + inv_diag.len() * 8,
        };
        let stats = AmgStats {
            operator_complexity: lstats.iter().map(|s| s.nnz as f64).sum::<f64>() / nnz0,
            grid_complexity: lstats.iter().map(|s| s.rows as f64).sum::<f64>() / n0,
            levels: lstats,
            timings: self.timings,
            memory_bytes: memory,
        };
        Amg {
            levels,
            coarse,
            coarse_rows,
            stats,
            pool: Mutex::new(Vec::new()),
        }
    }

    /// Inverse diagonal and Chebyshev coefficients for a level operator.
    fn smoother_for(&mut self, a: &CsrMatrix) -> (Vec<f64>, Chebyshev) {
        let t = Instant::now();
        let inv_diag = kernels::inverse_diagonal(a);
        let lmax = 1.1 * kernels::estimate_lambda_max(a, &inv_diag, self.params.lanczos_steps);
        let lmax = if lmax > 0.0 && lmax.is_finite() {
            lmax
        } else {
            2.0
        };
        let smoother = Chebyshev::new(
            self.params.smoother_degree,
            lmax / self.params.smoother_eig_ratio,
            lmax,
        );
        self.timings.smoother += t.elapsed();
        (inv_diag, smoother)
    }
}

/// Largest coarsest level that is inverted densely.
const DENSE_LIMIT: usize = 6000;

/// `R A P` by two threaded sparse products.
fn galerkin(r: &CsrMatrix, a: &CsrMatrix, p: &CsrMatrix) -> CsrMatrix {
    r.matmul(&a.matmul(p))
}

/// The strength graph of the nodes (`block` unknowns each) and, if weak entries
/// exist and `filter` is set, the filtered matrix.
fn strength(
    a: &CsrMatrix,
    block: usize,
    theta: f64,
    filter: bool,
) -> (StrengthGraph, Option<CsrMatrix>) {
    if block == 1 {
        return strength_scalar(a, theta, filter);
    }
    let n = a.nrows();
    let num_nodes = n / block;
    let theta2 = theta * theta;
    // Node matrix of squared block norms: rows of sorted (node, |A_IJ|²).
    let node_rows: Vec<Vec<(u32, f64)>> = (0..num_nodes)
        .into_par_iter()
        .with_min_len(256)
        .map(|ni| {
            let mut e: Vec<(u32, f64)> = Vec::new();
            for i in ni * block..(ni + 1) * block {
                let (c, v) = a.row(i);
                e.extend(c.iter().zip(v).map(|(&j, &x)| (j / block as u32, x * x)));
            }
            e.sort_unstable_by_key(|p| p.0);
            let mut out: Vec<(u32, f64)> = Vec::with_capacity(e.len() / block);
            for (j, x) in e {
                match out.last_mut() {
                    Some(l) if l.0 == j => l.1 += x,
                    _ => out.push((j, x)),
                }
            }
            out
        })
        .collect();
    let node_diag: Vec<f64> = node_rows
        .par_iter()
        .enumerate()
        .map(|(i, r)| {
            r.iter()
                .find(|p| p.0 as usize == i)
                .map_or(0.0, |p| p.1.sqrt())
        })
        .collect();
    let strong_rows: Vec<(Vec<u32>, Vec<f64>)> = node_rows
        .par_iter()
        .enumerate()
        .with_min_len(256)
        .map(|(i, r)| {
            let di = node_diag[i];
            r.iter()
                .filter(|&&(j, x)| {
                    j as usize != i && x > 0.0 && x >= theta2 * di * node_diag[j as usize]
                })
                .map(|&(j, x)| (j, x))
                .unzip()
        })
        .collect();
    drop(node_rows);
    let mut ptr = Vec::with_capacity(num_nodes + 1);
    ptr.push(0);
    for (c, _) in &strong_rows {
        ptr.push(ptr.last().unwrap() + c.len());
    }
    let mut adj = Vec::with_capacity(*ptr.last().unwrap());
    let mut weight = Vec::with_capacity(*ptr.last().unwrap());
    for (c, w) in strong_rows {
        adj.extend_from_slice(&c);
        weight.extend_from_slice(&w);
    }
    let graph = StrengthGraph { ptr, adj, weight };
    if !filter {
        return (graph, None);
    }
    let keep: Vec<bool> = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .flat_map_iter(|i| {
            let ni = i / block;
            let strong = graph.neighbours(ni).0;
            a.row(i).0.iter().map(move |&j| {
                let nj = j / block as u32;
                ni == nj as usize || strong.binary_search(&nj).is_ok()
            })
        })
        .collect();
    let filtered = filtered_matrix(a, &keep);
    (graph, filtered)
}

/// [`strength`] for scalar problems: one pass over the matrix, no node matrix.
fn strength_scalar(a: &CsrMatrix, theta: f64, filter: bool) -> (StrengthGraph, Option<CsrMatrix>) {
    let n = a.nrows();
    let theta2 = theta * theta;
    let diag: Vec<f64> = kernels::inverse_diagonal_or(a, 0.0)
        .iter()
        .map(|&d| if d != 0.0 { (1.0 / d).abs() } else { 0.0 })
        .collect();
    let is_strong = |i: usize, j: u32, x: f64| {
        j as usize != i && x != 0.0 && x * x >= theta2 * diag[i] * diag[j as usize]
    };
    let counts: Vec<usize> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            let (c, v) = a.row(i);
            c.iter()
                .zip(v)
                .filter(|(&j, &x)| is_strong(i, j, x))
                .count()
        })
        .collect();
    let mut ptr = Vec::with_capacity(n + 1);
    ptr.push(0);
    for &c in &counts {
        ptr.push(ptr.last().unwrap() + c);
    }
    drop(counts);
    let m = *ptr.last().unwrap();
    let mut adj = vec![0u32; m];
    let mut weight = vec![0.0f64; m];
    {
        let mut rows: Vec<(&mut [u32], &mut [f64])> = Vec::with_capacity(n);
        let (mut ra, mut rw) = (&mut adj[..], &mut weight[..]);
        for i in 0..n {
            let len = ptr[i + 1] - ptr[i];
            let (ha, ta) = ra.split_at_mut(len);
            let (hw, tw) = rw.split_at_mut(len);
            rows.push((ha, hw));
            ra = ta;
            rw = tw;
        }
        rows.into_par_iter()
            .with_min_len(4096)
            .enumerate()
            .for_each(|(i, (ra, rw))| {
                let (c, v) = a.row(i);
                let mut k = 0;
                for (&j, &x) in c.iter().zip(v) {
                    if is_strong(i, j, x) {
                        ra[k] = j;
                        rw[k] = x * x;
                        k += 1;
                    }
                }
            });
    }
    let graph = StrengthGraph { ptr, adj, weight };
    if !filter || m + n >= a.nnz() {
        return (graph, None);
    }
    let keep: Vec<bool> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .flat_map_iter(|i| {
            let (c, v) = a.row(i);
            c.iter()
                .zip(v)
                .map(move |(&j, &x)| j as usize == i || is_strong(i, j, x))
        })
        .collect();
    (graph, filtered_matrix(a, &keep))
}

/// `A` without the entries not marked in `keep` (one flag per stored entry),
/// which are added to the diagonal instead; `None` if nothing is dropped.
fn filtered_matrix(a: &CsrMatrix, keep: &[bool]) -> Option<CsrMatrix> {
    let n = a.nrows();
    let rp = a.pattern().row_ptr();
    let kept_per_row: Vec<usize> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            let has_diag = a.pattern().position(i, i as u32).is_some();
            keep[rp[i]..rp[i + 1]].iter().filter(|&&k| k).count() + usize::from(!has_diag)
        })
        .collect();
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0);
    for &c in &kept_per_row {
        row_ptr.push(row_ptr.last().unwrap() + c);
    }
    drop(kept_per_row);
    let nnz = *row_ptr.last().unwrap();
    if nnz == a.nnz() {
        return None;
    }
    let mut col_idx = vec![0u32; nnz];
    let mut values = vec![0.0f64; nnz];
    {
        let mut rows: Vec<(&mut [u32], &mut [f64])> = Vec::with_capacity(n);
        let (mut rc, mut rv) = (&mut col_idx[..], &mut values[..]);
        for i in 0..n {
            let len = row_ptr[i + 1] - row_ptr[i];
            let (hc, tc) = rc.split_at_mut(len);
            let (hv, tv) = rv.split_at_mut(len);
            rows.push((hc, hv));
            rc = tc;
            rv = tv;
        }
        rows.into_par_iter()
            .with_min_len(4096)
            .enumerate()
            .for_each(|(i, (oc, ov))| {
                let (c, v) = a.row(i);
                let flags = &keep[rp[i]..rp[i + 1]];
                let mut lumped = 0.0;
                let mut k = 0;
                let mut diag_pos = None;
                for ((&j, &x), &f) in c.iter().zip(v).zip(flags) {
                    if !f {
                        lumped += x;
                        continue;
                    }
                    if diag_pos.is_none() && j as usize > i {
                        // Missing diagonal: insert it before the first column past i.
                        oc[k] = i as u32;
                        ov[k] = 0.0;
                        diag_pos = Some(k);
                        k += 1;
                    }
                    if j as usize == i {
                        diag_pos = Some(k);
                    }
                    oc[k] = j;
                    ov[k] = x;
                    k += 1;
                }
                if k < oc.len() {
                    // Missing diagonal after every kept column.
                    oc[k] = i as u32;
                    ov[k] = 0.0;
                    diag_pos = Some(k);
                }
                ov[diag_pos.expect("diagonal placed")] += lumped;
            });
    }
    let pattern = Arc::new(SparsityPattern::from_raw(n, a.ncols(), row_ptr, col_idx));
    Some(CsrMatrix::from_parts(pattern, values))
}

/// Three-phase greedy aggregation; returns the aggregate of every node
/// ([`UNAGGREGATED`] for isolated ones) and the number of aggregates.
fn aggregate(g: &StrengthGraph) -> (Vec<u32>, usize) {
    let n = g.num_nodes();
    let mut agg = vec![UNAGGREGATED; n];
    let mut num_agg: u32 = 0;
    // Phase 1: whole free neighbourhoods.
    for i in 0..n {
        let (nb, _) = g.neighbours(i);
        if nb.is_empty()
            || agg[i] != UNAGGREGATED
            || nb.iter().any(|&j| agg[j as usize] != UNAGGREGATED)
        {
            continue;
        }
        agg[i] = num_agg;
        for &j in nb {
            agg[j as usize] = num_agg;
        }
        num_agg += 1;
    }
    // Phase 2: free nodes join the phase-1 aggregate they are most strongly tied to.
    let phase1 = agg.clone();
    for (i, ai) in agg.iter_mut().enumerate() {
        if *ai != UNAGGREGATED {
            continue;
        }
        let (nb, w) = g.neighbours(i);
        let mut best = (UNAGGREGATED, f64::NEG_INFINITY);
        for (&j, &wij) in nb.iter().zip(w) {
            let a = phase1[j as usize];
            if a != UNAGGREGATED && wij > best.1 {
                best = (a, wij);
            }
        }
        *ai = best.0;
    }
    // Phase 3: the rest aggregate with their free neighbours; a node left alone
    // joins its strongest neighbour's aggregate instead of staying a singleton.
    for i in 0..n {
        let (nb, w) = g.neighbours(i);
        if agg[i] != UNAGGREGATED || nb.is_empty() {
            continue;
        }
        let free: Vec<u32> = nb
            .iter()
            .copied()
            .filter(|&j| agg[j as usize] == UNAGGREGATED)
            .collect();
        if free.is_empty() {
            let k = (0..nb.len())
                .max_by(|&p, &q| w[p].total_cmp(&w[q]))
                .unwrap();
            agg[i] = agg[nb[k] as usize];
            continue;
        }
        agg[i] = num_agg;
        for j in free {
            agg[j as usize] = num_agg;
        }
        num_agg += 1;
    }
    (agg, num_agg as usize)
}

/// The tentative prolongator (`n × num_agg·m`, orthonormal columns) and the
/// coarse near null space (`num_agg·m × m`, row-major), from the aggregates of the
/// nodes (`block` unknowns each) and the near null space `b` (`n × m`, row-major).
fn tentative_prolongator(
    agg: &[u32],
    num_agg: usize,
    block: usize,
    b: &[f64],
    m: usize,
) -> (CsrMatrix, Vec<f64>) {
    let n = agg.len() * block;
    // Members of each aggregate, by counting sort (ascending node order).
    let mut start = vec![0usize; num_agg + 1];
    for &a in agg {
        if a != UNAGGREGATED {
            start[a as usize + 1] += 1;
        }
    }
    for k in 0..num_agg {
        start[k + 1] += start[k];
    }
    let mut members = vec![0u32; start[num_agg]];
    let mut next = start.clone();
    for (i, &a) in agg.iter().enumerate() {
        if a != UNAGGREGATED {
            members[next[a as usize]] = i as u32;
            next[a as usize] += 1;
        }
    }
    // Per aggregate: Q (dofs × m, row-major) and R (m × m) by modified Gram–Schmidt,
    // twice for orthogonality; dependent columns become zero.
    let qr: Vec<(Vec<f64>, Vec<f64>)> = (0..num_agg)
        .into_par_iter()
        .with_min_len(256)
        .map(|k| {
            let nodes = &members[start[k]..start[k + 1]];
            let rows = nodes.len() * block;
            let mut q = vec![0.0; rows * m];
            for (ln, &node) in nodes.iter().enumerate() {
                for c in 0..block {
                    let g = node as usize * block + c;
                    q[(ln * block + c) * m..(ln * block + c + 1) * m]
                        .copy_from_slice(&b[g * m..(g + 1) * m]);
                }
            }
            let mut r = vec![0.0; m * m];
            for c in 0..m {
                let norm0 = (0..rows)
                    .map(|i| q[i * m + c] * q[i * m + c])
                    .sum::<f64>()
                    .sqrt();
                for _pass in 0..2 {
                    for c2 in 0..c {
                        let s: f64 = (0..rows).map(|i| q[i * m + c2] * q[i * m + c]).sum();
                        r[c2 * m + c] += s;
                        for i in 0..rows {
                            q[i * m + c] -= s * q[i * m + c2];
                        }
                    }
                }
                let norm = (0..rows)
                    .map(|i| q[i * m + c] * q[i * m + c])
                    .sum::<f64>()
                    .sqrt();
                if norm > 1e-10 * norm0 && norm > 0.0 {
                    r[c * m + c] = norm;
                    for i in 0..rows {
                        q[i * m + c] /= norm;
                    }
                } else {
                    for i in 0..rows {
                        q[i * m + c] = 0.0;
                    }
                }
            }
            (q, r)
        })
        .collect();
    // Rows of P₀: dof g of node i in aggregate k gets Q's row at (k*m .. k*m + m).
    let mut local_row = vec![0usize; agg.len()];
    for k in 0..num_agg {
        for (ln, &node) in members[start[k]..start[k + 1]].iter().enumerate() {
            local_row[node as usize] = ln;
        }
    }
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0usize);
    let mut col_idx = Vec::with_capacity(n * m);
    let mut values = Vec::with_capacity(n * m);
    for (node, &a) in agg.iter().enumerate() {
        for c in 0..block {
            if a != UNAGGREGATED {
                let q = &qr[a as usize].0;
                let lr = local_row[node] * block + c;
                for cc in 0..m {
                    let v = q[lr * m + cc];
                    if v != 0.0 {
                        col_idx.push((a as usize * m + cc) as u32);
                        values.push(v);
                    }
                }
            }
            row_ptr.push(col_idx.len());
        }
    }
    let pattern = Arc::new(SparsityPattern::from_raw(n, num_agg * m, row_ptr, col_idx));
    let mut b_coarse = vec![0.0; num_agg * m * m];
    for (k, (_, r)) in qr.iter().enumerate() {
        b_coarse[k * m * m..(k + 1) * m * m].copy_from_slice(r);
    }
    (CsrMatrix::from_parts(pattern, values), b_coarse)
}

/// `P = (I − ω D⁻¹ A) P₀` with `ω = damping / ρ(D⁻¹A)`.
fn smooth_prolongator(
    a: &CsrMatrix,
    inv_diag: &[f64],
    p0: &CsrMatrix,
    params: &AmgParams,
) -> CsrMatrix {
    let rho = kernels::estimate_lambda_max(a, inv_diag, params.lanczos_steps);
    let omega = params.prolongator_damping
        / if rho > 0.0 && rho.is_finite() {
            rho
        } else {
            1.0
        };
    let mut ap = a.matmul(p0);
    let pattern = ap.pattern().clone();
    let vals = ap.values_mut();
    let rp = pattern.row_ptr();
    // Split the value array by rows for a threaded update.
    let mut rows: Vec<&mut [f64]> = Vec::with_capacity(pattern.nrows());
    let mut rest = vals;
    for i in 0..pattern.nrows() {
        let (h, t) = rest.split_at_mut(rp[i + 1] - rp[i]);
        rows.push(h);
        rest = t;
    }
    rows.into_par_iter()
        .with_min_len(1024)
        .enumerate()
        .for_each(|(i, row)| {
            let s = -omega * inv_diag[i];
            row.iter_mut().for_each(|v| *v *= s);
            let cols = pattern.row(i);
            let (pc, pv) = p0.row(i);
            for (&j, &v) in pc.iter().zip(pv) {
                let k = cols
                    .binary_search(&j)
                    .expect("A P₀ holds the pattern of P₀ (A has its diagonal)");
                row[k] += v;
            }
        });
    ap
}

/// Dense (pseudo-)inverse of a small symmetric positive semidefinite matrix,
/// row-major. Zero rows get a unit diagonal (their right-hand side is zero).
fn dense_inverse(a: &CsrMatrix) -> Vec<f64> {
    use faer::linalg::solvers::DenseSolveCore;
    let n = a.nrows();
    if n == 0 {
        return Vec::new();
    }
    let mut m = faer::Mat::<f64>::zeros(n, n);
    let mut max_diag: f64 = 0.0;
    for i in 0..n {
        let (c, v) = a.row(i);
        for (&j, &x) in c.iter().zip(v) {
            // Symmetrise: Galerkin products are symmetric up to rounding.
            m[(i, j as usize)] += 0.5 * x;
            m[(j as usize, i)] += 0.5 * x;
        }
    }
    for i in 0..n {
        max_diag = max_diag.max(m[(i, i)]);
    }
    for i in 0..n {
        if m[(i, i)] == 0.0 && (0..n).all(|j| m[(i, j)] == 0.0) {
            m[(i, i)] = 1.0;
        }
    }
    // Cholesky, unless a pivot is tiny (singular, e.g. a pure Neumann problem).
    if let Ok(llt) = m.llt(faer::Side::Lower) {
        let l = llt.L();
        let min_pivot = (0..n)
            .map(|i| l[(i, i)] * l[(i, i)])
            .fold(f64::INFINITY, f64::min);
        if min_pivot > 1e-10 * max_diag.max(1.0e-300) {
            let inv = llt.inverse();
            return (0..n * n).map(|g| inv[(g / n, g % n)]).collect();
        }
    }
    let evd = m
        .self_adjoint_eigen(faer::Side::Lower)
        .expect("symmetric eigendecomposition");
    let (u, s) = (evd.U(), evd.S());
    let smax = (0..n).map(|i| s[i].abs()).fold(0.0, f64::max);
    let u_scaled = faer::Mat::<f64>::from_fn(n, n, |i, j| {
        let sj = s[j];
        if sj > 1e-10 * smax {
            u[(i, j)] / sj
        } else {
            0.0
        }
    });
    let inv = &u_scaled * u.transpose();
    (0..n * n).map(|g| inv[(g / n, g % n)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::la::krylov::{KrylovWorkspace, SolverControl};
    use crate::la::test_problems::{laplace_7pt, sphere_jump, KuhnGrid};
    use crate::la::vec_ops as vo;

    fn pcg_iterations(a: &CsrMatrix, amg: &Amg, tol: f64) -> usize {
        let n = a.nrows();
        let mut b = vec![0.0; n];
        vo::fill_pseudo_random(&mut b, 7);
        let mut x = vec![0.0; n];
        let control = SolverControl {
            rel_tol: tol,
            abs_tol: 0.0,
            max_iter: 500,
        };
        let st = KrylovWorkspace::new()
            .cg(a, amg, &b, &mut x, &control, None)
            .expect("AMG-PCG converges");
        st.iterations
    }

    #[test]
    fn tentative_prolongator_is_orthonormal_and_reproduces_nullspace() {
        // Two nodes per aggregate, block 3, six random near-null vectors: rank ≤ 6.
        let agg = vec![0, 0, 1, 1, 2, UNAGGREGATED, 2];
        let block = 3;
        let m = 4;
        let n = agg.len() * block;
        let mut b = vec![0.0; n * m];
        vo::fill_pseudo_random(&mut b, 3);
        let (p0, bc) = tentative_prolongator(&agg, 3, block, &b, m);
        assert_eq!((p0.nrows(), p0.ncols()), (n, 12));
        let ptp = p0.transpose().matmul(&p0);
        for i in 0..12 {
            for j in 0..12 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((ptp.get(i, j) - e).abs() < 1e-12);
            }
        }
        // P₀ B_c = B on aggregated rows, 0 on the unaggregated node.
        for c in 0..m {
            let col: Vec<f64> = (0..12).map(|r| bc[r * m + c]).collect();
            let pb = p0.mul_vec(&col);
            for g in 0..n {
                let e = if agg[g / block] == UNAGGREGATED {
                    0.0
                } else {
                    b[g * m + c]
                };
                assert!((pb[g] - e).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn amg_pcg_iterations_flat_on_7pt_laplacian() {
        let mut its = Vec::new();
        for n in [20, 40, 60] {
            let a = laplace_7pt(n, |_| 1.0);
            let amg = Amg::from_matrix(&a, &AmgParams::default());
            let s = amg.stats();
            assert!(s.operator_complexity < 1.8, "{s}");
            its.push(pcg_iterations(&a, &amg, 1e-8));
            println!("n = {n}³: {} iterations\n{s}", its.last().unwrap());
        }
        assert!(its.iter().all(|&k| k <= 15), "{its:?}");
        assert!(its[2] <= its[0] + 4, "{its:?}");
    }

    #[test]
    fn amg_pcg_on_p1_and_p2_finite_element_laplacians() {
        let mut its = Vec::new();
        for (p2, n) in [(false, 16), (false, 32), (true, 8), (true, 16)] {
            let g = KuhnGrid { n };
            let a = if p2 {
                g.p2_laplacian(|_| 1.0)
            } else {
                g.p1_laplacian(|_| 1.0)
            };
            let amg = Amg::from_matrix(&a, &AmgParams::default());
            its.push(pcg_iterations(&a, &amg, 1e-8));
        }
        println!("P1 16, 32; P2 8, 16: {its:?}");
        assert!(its.iter().all(|&k| k <= 15), "{its:?}");
        // Viscosity ratio 1000 inside a ball, P2.
        let a = KuhnGrid { n: 16 }.p2_laplacian(sphere_jump(1000.0, 0.3));
        let amg = Amg::from_matrix(&a, &AmgParams::default());
        let k = pcg_iterations(&a, &amg, 1e-8);
        println!("P2 16, jump 1000: {k}");
        assert!(k <= 20, "{k}");
    }

    #[test]
    fn p_multigrid_level_on_top_of_aggregation() {
        let g = KuhnGrid { n: 16 };
        let a = g.p2_laplacian(sphere_jump(100.0, 0.3));
        let p = g.p2_to_p1_prolongator();
        let amg = Amg::from_matrix_with_prolongator(
            &a,
            p,
            &AmgParams::default(),
            &NearNullSpace::Constant,
        );
        let s = amg.stats();
        assert_eq!(s.levels[1].rows, g.num_p1());
        assert!(amg.num_levels() >= 3, "{s}");
        let k = pcg_iterations(&a, &amg, 1e-8);
        println!("p-multigrid P2 16, jump 100: {k}\n{s}");
        assert!(k <= 15, "{k}");
    }

    #[test]
    fn p_multigrid_with_identity_dirichlet_rows() {
        // All P2 nodes are unknowns; boundary rows are identity rows.
        let g = KuhnGrid { n: 12 };
        let (a, parents) = g.p2_laplacian_identity_dirichlet(sphere_jump(100.0, 0.3));
        let p = p2_to_p1_prolongator(&a, &parents, g.num_vertices());
        assert_eq!(p.ncols(), g.num_p1(), "boundary vertices are left out");
        let amg = Amg::from_matrix_with_prolongator(
            &a,
            p,
            &AmgParams::default(),
            &NearNullSpace::Constant,
        );
        let k = pcg_iterations(&a, &amg, 1e-8);
        let sa = Amg::from_matrix(&a, &AmgParams::default());
        let k_sa = pcg_iterations(&a, &sa, 1e-8);
        println!("identity Dirichlet rows: p-multigrid {k}, aggregation only {k_sa}");
        assert!(k <= 15 && k_sa <= 18, "{k} {k_sa}");
        // Eliminated boundary: the helper reproduces the grid's own interpolation.
        let ae = g.p2_laplacian(|_| 1.0);
        let w = 2 * g.n - 1;
        let parents: Vec<[u32; 2]> = (0..g.num_p2())
            .map(|i| {
                let d = [i % w + 1, (i / w) % w + 1, i / (w * w) + 1];
                let lo = d.map(|v| v - v % 2);
                let hi = d.map(|v| v + v % 2);
                let vid = |e: [usize; 3]| {
                    let v = e.map(|t| t / 2);
                    if v.iter().any(|&t| t == 0 || t == g.n) {
                        NO_VERTEX
                    } else {
                        ((v[0] - 1) + (g.n - 1) * ((v[1] - 1) + (g.n - 1) * (v[2] - 1))) as u32
                    }
                };
                [vid(lo), vid(hi)]
            })
            .collect();
        let p1 = p2_to_p1_prolongator(&ae, &parents, g.num_p1());
        let p2 = g.p2_to_p1_prolongator();
        assert_eq!(p1.pattern(), p2.pattern());
        assert_eq!(p1.values(), p2.values());
    }

    #[test]
    fn vector_problem_with_rigid_body_modes() {
        // The viscous block ∫ 2μ ε(u):ε(v) of the Stokes system (elasticity-like):
        // aggregate nodes of 3 unknowns, near null space = 6 rigid-body modes.
        let g = KuhnGrid { n: 8 };
        let (k, _, _, _) = g.stokes(|_| 1.0, true);
        let nu = 3 * g.num_p2();
        let mut t = Vec::new();
        for i in 0..nu {
            let (c, v) = k.row(i);
            for (&j, &x) in c.iter().zip(v) {
                if (j as usize) < nu {
                    t.push((i as u32, j, x));
                }
            }
        }
        let a = CsrMatrix::from_triplets(nu, nu, &t);
        let coords = g.p2_coordinates();
        let mut modes = vec![vec![0.0; nu]; 6];
        for (i, x) in coords.iter().enumerate() {
            for c in 0..3 {
                modes[c][3 * i + c] = 1.0;
            }
            let rot = [[-x[1], x[0], 0.0], [0.0, -x[2], x[1]], [x[2], 0.0, -x[0]]];
            for (r, v) in rot.iter().enumerate() {
                for c in 0..3 {
                    modes[3 + r][3 * i + c] = v[c];
                }
            }
        }
        let params = AmgParams {
            max_coarse_size: 500,
            ..Default::default()
        };
        let ns = NearNullSpace::Vectors {
            block_size: 3,
            vectors: modes,
        };
        let amg = Amg::with_near_nullspace(&a, &params, &ns);
        assert!(amg.num_levels() >= 2);
        assert_eq!(amg.stats().levels[1].rows % 6, 0);
        let k = pcg_iterations(&a, &amg, 1e-8);
        println!("rigid-body modes: {k}\n{}", amg.stats());
        assert!(k <= 25, "{k}\n{}", amg.stats());
    }

    /// Test matrix selected by `TUNE_KIND` (`7pt`, `p1`, `p2`) and `TUNE_N`, with
    /// viscosity ratio `TUNE_JUMP` inside a ball.
    fn tune_matrix() -> (CsrMatrix, String) {
        let kind = std::env::var("TUNE_KIND").unwrap_or_else(|_| "7pt".into());
        let n: usize = std::env::var("TUNE_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(40);
        let jump: f64 = std::env::var("TUNE_JUMP")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1.0);
        let mu = sphere_jump(jump, 0.3);
        let a = match kind.as_str() {
            "7pt" => laplace_7pt(n, mu),
            "p1" => KuhnGrid { n }.p1_laplacian(mu),
            "p2" => KuhnGrid { n }.p2_laplacian(mu),
            k => panic!("unknown TUNE_KIND {k}"),
        };
        (a, format!("{kind} n={n} jump={jump}"))
    }

    fn report(name: &str, a: &CsrMatrix, build: impl Fn() -> Amg) {
        let t = Instant::now();
        let amg = build();
        let ts = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let it = pcg_iterations(a, &amg, 1e-8);
        let s = amg.stats();
        let rows: Vec<usize> = s.levels.iter().map(|l| l.rows).collect();
        println!(
            "{name:12} its {it:3} setup {ts:.3}s solve {:.3}s op {:.3} grid {:.3} rows {rows:?}",
            t.elapsed().as_secs_f64(),
            s.operator_complexity,
            s.grid_complexity,
        );
    }

    #[test]
    #[ignore = "parameter study; prints iteration counts"]
    fn tune_parameters() {
        let (a, what) = tune_matrix();
        println!("{what}: {} rows, {} nnz", a.nrows(), a.nnz());
        type Variant = (&'static str, fn(&mut AmgParams));
        let variants: Vec<Variant> = vec![
            ("default", |_| {}),
            ("deg3", |p| p.smoother_degree = 3),
            ("deg4", |p| p.smoother_degree = 4),
            ("ratio30", |p| p.smoother_eig_ratio = 30.0),
            ("ratio10", |p| p.smoother_eig_ratio = 10.0),
            ("nofilter", |p| p.filter_weak_connections = false),
            ("theta0", |p| p.strength_threshold = 0.0),
            ("theta0.04", |p| p.strength_threshold = 0.04),
            ("theta0.15", |p| p.strength_threshold = 0.15),
            ("nodecay", |p| p.strength_decay = 1.0),
            ("nodecay-deg3", |p| {
                p.strength_decay = 1.0;
                p.smoother_degree = 3
            }),
            ("damp1", |p| p.prolongator_damping = 1.0),
            ("ratio10-deg3", |p| {
                p.smoother_eig_ratio = 10.0;
                p.smoother_degree = 3
            }),
            ("ratio5", |p| p.smoother_eig_ratio = 5.0),
            ("ratio7", |p| p.smoother_eig_ratio = 7.0),
        ];
        for (name, set) in variants {
            let mut p = AmgParams::default();
            set(&mut p);
            report(name, &a, || Amg::from_matrix(&a, &p));
        }
    }

    #[test]
    #[ignore = "profiling; prints the time of each setup stage on the finest level"]
    fn profile_setup_stages() {
        let n: usize = std::env::var("SETUP_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(39);
        let a = KuhnGrid { n }.p2_laplacian(|_| 1.0);
        let params = AmgParams::default();
        let time = |what: &str, t: Instant| {
            println!("{what:28} {:7.1} ms", 1e3 * t.elapsed().as_secs_f64())
        };
        for _ in 0..2 {
            let t = Instant::now();
            let (g, f) = strength(&a, 1, params.strength_threshold, true);
            time("strength + filter", t);
            let t = Instant::now();
            let (agg, na) = aggregate(&g);
            time("aggregate", t);
            let t = Instant::now();
            let (p0, _) = tentative_prolongator(&agg, na, 1, &vec![1.0; a.nrows()], 1);
            time("tentative", t);
            let af = f.as_ref().unwrap_or(&a);
            let t = Instant::now();
            let dinv = kernels::inverse_diagonal(af);
            let rho = kernels::estimate_lambda_max(af, &dinv, params.lanczos_steps);
            time("diag + lanczos", t);
            let t = Instant::now();
            let p = smooth_prolongator(af, &dinv, &p0, &params);
            time("smooth P (incl. lanczos)", t);
            let t = Instant::now();
            let r = p.transpose();
            time("transpose", t);
            let t = Instant::now();
            let ap = a.matmul(&p);
            time("A P", t);
            let t = Instant::now();
            let ac = r.matmul(&ap);
            time("R (A P)", t);
            println!(
                "rho {rho:.3}, P nnz {}, AP nnz {}, Ac {} rows {} nnz",
                p.nnz(),
                ap.nnz(),
                ac.nrows(),
                ac.nnz()
            );
        }
    }

    #[test]
    fn amg_pcg_robust_to_coefficient_jump_in_sphere() {
        let n = 40;
        let mut its = Vec::new();
        for jump in [1.0, 1000.0] {
            let a = laplace_7pt(n, sphere_jump(jump, 0.3));
            let amg = Amg::from_matrix(&a, &AmgParams::default());
            its.push(pcg_iterations(&a, &amg, 1e-8));
        }
        println!("7-point 40³, jump 1 and 1000: {its:?}");
        assert!(its[1] <= 20 && its[1] <= its[0] + 6, "{its:?}");
    }

    #[test]
    fn interleaved_cycle_equals_three_scalar_cycles() {
        let a = laplace_7pt(24, |p| 1.0 + p[0]);
        let amg = Amg::from_matrix(&a, &AmgParams::default());
        let n = a.nrows();
        let mut b3 = vec![0.0; 3 * n];
        vo::fill_pseudo_random(&mut b3, 11);
        let mut x3 = vec![0.0; 3 * n];
        amg.interleaved(3).apply_into(&b3, &mut x3);
        for c in 0..3 {
            let b: Vec<f64> = (0..n).map(|i| b3[3 * i + c]).collect();
            let mut x = vec![0.0; n];
            amg.apply_into(&b, &mut x);
            for i in 0..n {
                assert!(
                    (x[i] - x3[3 * i + c]).abs() <= 1e-14 * x[i].abs().max(1e-300) + 1e-300,
                    "{i}"
                );
            }
        }
        // Applying twice gives bitwise the same result (work vectors reused).
        let mut y3 = vec![0.0; 3 * n];
        amg.interleaved(3).apply_into(&b3, &mut y3);
        assert!(x3.iter().zip(&y3).all(|(p, q)| p.to_bits() == q.to_bits()));
    }

    #[test]
    fn vcycle_is_symmetric() {
        let a = laplace_7pt(16, |p| if p[0] + p[1] > 1.0 { 100.0 } else { 1.0 });
        let amg = Amg::from_matrix(
            &a,
            &AmgParams {
                max_coarse_size: 50,
                ..Default::default()
            },
        );
        assert!(amg.num_levels() >= 3);
        let n = a.nrows();
        let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
        vo::fill_pseudo_random(&mut u, 1);
        vo::fill_pseudo_random(&mut v, 2);
        let (mut mu, mut mv) = (vec![0.0; n], vec![0.0; n]);
        amg.apply_into(&u, &mut mu);
        amg.apply_into(&v, &mut mv);
        let (a1, a2) = (vo::dot(&v, &mu), vo::dot(&u, &mv));
        assert!((a1 - a2).abs() < 1e-10 * a1.abs(), "{a1} vs {a2}");
        assert!(vo::dot(&u, &mu) > 0.0);
    }

    #[test]
    fn singular_neumann_problem_with_pseudo_inverse_coarse_solve() {
        // Neumann 7-point Laplacian (row sums zero); CG with the mean removed.
        let n = 12;
        let ad = laplace_7pt(n, |_| 1.0);
        let nn = ad.nrows();
        let mut t = Vec::new();
        for i in 0..nn {
            let (c, v) = ad.row(i);
            let mut diag = 0.0;
            for (&j, &x) in c.iter().zip(v) {
                if j as usize != i {
                    t.push((i as u32, j, x));
                    diag -= x;
                }
            }
            t.push((i as u32, i as u32, diag));
        }
        let a = CsrMatrix::from_triplets(nn, nn, &t);
        let amg = Amg::from_matrix(
            &a,
            &AmgParams {
                max_coarse_size: 100,
                ..Default::default()
            },
        );
        let mut b = vec![0.0; nn];
        vo::fill_pseudo_random(&mut b, 5);
        let mean = b.iter().sum::<f64>() / nn as f64;
        b.iter_mut().for_each(|v| *v -= mean);
        let remove_mean = |v: &mut [f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            v.iter_mut().for_each(|x| *x -= m);
        };
        let mut x = vec![0.0; nn];
        let control = SolverControl {
            rel_tol: 1e-8,
            ..Default::default()
        };
        let st = KrylovWorkspace::new()
            .cg(&a, &amg, &b, &mut x, &control, Some(&remove_mean))
            .unwrap();
        assert!(st.iterations <= 20, "{}", st.iterations);
    }
}
