//! Benchmarks of the iterative solvers (ignored tests; run in release):
//!
//! ```text
//! cargo test --release -p softbead --lib la::bench -- --ignored --nocapture --test-threads 1
//! STOKES_N=39 STOKES_PMG=1 cargo test --release -p softbead --lib la::bench::stokes -- --ignored --nocapture
//! LAPLACE_N=100 cargo test --release -p softbead --lib la::bench::laplace_1m -- --ignored --nocapture
//! ```
//!
//! `stokes` solves the P2–P1 Taylor–Hood Stokes system of a unit cube with
//! no-slip walls (`STOKES_N³` cubes of six tetrahedra) by MINRES preconditioned
//! with `diag(AMG(L) per velocity component, Chebyshev–Jacobi(M_p/μ))`, `L` the
//! scalar P2 viscous Laplacian. Options (environment):
//! - `STOKES_JUMP` viscosity inside the inclusion (default 1), a ball of radius
//!   0.3 or, with `STOKES_BOX=1`, the cube `[0.3, 0.7]³`;
//! - `STOKES_SYM=0` for the `∫ μ ∇u:∇v` form instead of `∫ 2μ ε(u):ε(v)`;
//! - `STOKES_PMG=1` puts a P2 → P1 level on top of the aggregation hierarchy;
//! - `STOKES_RTOL` (default 1e-8), `STOKES_MP_DEGREE` (default 3);
//! - `AMG_DEGREE`, `AMG_THETA`, `AMG_DECAY`, `AMG_RATIO`, `AMG_COARSE`,
//!   `AMG_FILTER` override [`AmgParams`] fields;
//! - diagnostics: `STOKES_ROT=1` adds an exact correction on the inclusion's rigid
//!   rotations ([`super::ops::SubspaceCorrection`]), `STOKES_VAMG=3|6` uses AMG on
//!   the vector block with translations / rigid-body modes instead,
//!   `STOKES_SDC=1` one AMG per diagonal block `A_cc` of the vector operator,
//!   `STOKES_VELOCITY_CG=1` first runs CG on the velocity block alone.
//!
//! Times are wall clock and CPU (both threads); on a shared machine the CPU
//! time is the steadier number.

use super::amg::{Amg, AmgParams};
use super::krylov::{KrylovWorkspace, SolverControl};
use super::ops::{BlockDiagonal, ChebyshevJacobi};
use super::test_problems::{laplace_7pt, sphere_jump, KuhnGrid};
use super::vec_ops as vo;
use super::{CsrMatrix, LinearOperator};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// An operator that accumulates the time spent applying it.
struct Timed<'a, O: LinearOperator + ?Sized> {
    op: &'a O,
    time: Mutex<Duration>,
}

impl<'a, O: LinearOperator + ?Sized> Timed<'a, O> {
    fn new(op: &'a O) -> Self {
        Timed {
            op,
            time: Mutex::new(Duration::ZERO),
        }
    }
    fn seconds(&self) -> f64 {
        self.time.lock().unwrap().as_secs_f64()
    }
}

impl<O: LinearOperator + ?Sized> LinearOperator for Timed<'_, O> {
    fn nrows(&self) -> usize {
        self.op.nrows()
    }
    fn ncols(&self) -> usize {
        self.op.ncols()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        let t = Instant::now();
        self.op.apply_into(x, y);
        *self.time.lock().unwrap() += t.elapsed();
    }
}

fn env<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Peak resident memory of the process, in MB (Linux).
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// CPU time of the process (all threads), in seconds (Linux, 10 ms resolution).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are 14 and 15.
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn amg_params_from_env() -> AmgParams {
    let d = AmgParams::default();
    AmgParams {
        smoother_degree: env("AMG_DEGREE", d.smoother_degree),
        strength_threshold: env("AMG_THETA", d.strength_threshold),
        strength_decay: env("AMG_DECAY", d.strength_decay),
        smoother_eig_ratio: env("AMG_RATIO", d.smoother_eig_ratio),
        max_coarse_size: env("AMG_COARSE", d.max_coarse_size),
        filter_weak_connections: env("AMG_FILTER", d.filter_weak_connections),
        single_precision: env("AMG_SINGLE", d.single_precision),
        ..d
    }
}

/// Separate scalar operators for the interleaved components of a vector.
struct Components(Vec<Amg>);

impl LinearOperator for Components {
    fn nrows(&self) -> usize {
        self.0.iter().map(|a| a.size()).sum()
    }
    fn ncols(&self) -> usize {
        self.nrows()
    }
    fn apply_into(&self, x: &[f64], y: &mut [f64]) {
        let k = self.0.len();
        let n = x.len() / k;
        let mut xc = vec![0.0; n];
        let mut yc = vec![0.0; n];
        for (c, a) in self.0.iter().enumerate() {
            for i in 0..n {
                xc[i] = x[k * i + c];
            }
            a.apply_into(&xc, &mut yc);
            for i in 0..n {
                y[k * i + c] = yc[i];
            }
        }
    }
}

#[test]
#[ignore = "benchmark"]
fn laplace_1m() {
    let n: usize = env("LAPLACE_N", 100);
    let t = Instant::now();
    let a = laplace_7pt(n, |_| 1.0);
    println!(
        "7-point Laplacian {n}³ = {} unknowns, assembled in {:.2} s",
        a.nrows(),
        t.elapsed().as_secs_f64()
    );
    let amg = Amg::from_matrix(&a, &amg_params_from_env());
    println!("{}", amg.stats());
    let mut b = vec![0.0; a.nrows()];
    vo::fill_pseudo_random(&mut b, 1);
    let mut x = vec![0.0; a.nrows()];
    let t = Instant::now();
    let st = KrylovWorkspace::new()
        .cg(
            &a,
            &amg,
            &b,
            &mut x,
            &SolverControl {
                rel_tol: 1e-8,
                ..Default::default()
            },
            None,
        )
        .unwrap();
    let ts = t.elapsed().as_secs_f64();
    println!(
        "CG+AMG: {} iterations, {ts:.2} s ({:.1} ms/iteration), ‖r‖/‖b‖ = {:.2e}, peak RSS {:.0} MB",
        st.iterations,
        1e3 * ts / st.iterations as f64,
        st.final_residual / vo::norm(&b),
        peak_rss_mb()
    );
    let t = Instant::now();
    for _ in 0..10 {
        amg.apply_into(&b, &mut x);
    }
    println!("V-cycle: {:.1} ms", 100.0 * t.elapsed().as_secs_f64());
}

#[test]
#[ignore = "benchmark"]
fn stokes() {
    let n: usize = env("STOKES_N", 20);
    let jump: f64 = env("STOKES_JUMP", 1.0);
    let sym: bool = env::<u8>("STOKES_SYM", 1) == 1;
    let rtol: f64 = env("STOKES_RTOL", 1e-8);
    let mp_degree: usize = env("STOKES_MP_DEGREE", 3);
    let grid = KuhnGrid { n };
    let t = Instant::now();
    let boxed = env::<u8>("STOKES_BOX", 0) == 1;
    let ball = sphere_jump(jump, 0.3);
    let in_box = |p: [f64; 3], m: f64| p.iter().all(|&t| t > 0.3 - m && t < 0.7 + m);
    let mu = move |p: [f64; 3]| {
        if boxed {
            if in_box(p, 0.0) {
                jump
            } else {
                1.0
            }
        } else {
            ball(p)
        }
    };
    let (k, rhs, lap, mp) = grid.stokes(mu, sym);
    let nu = 3 * grid.num_p2();
    println!(
        "Stokes P2–P1 {n}³ cubes: {} dofs ({} velocity), nnz(K) = {}, μ jump {jump}, {} form; assembled in {:.2} s",
        k.nrows(),
        nu,
        k.nnz(),
        if sym { "ε:ε" } else { "∇:∇" },
        t.elapsed().as_secs_f64()
    );
    let t_setup = Instant::now();
    let cpu0 = cpu_seconds();
    let amg = if env::<u8>("STOKES_PMG", 0) == 1 {
        let p = grid.p2_to_p1_prolongator();
        Amg::from_matrix_with_prolongator(
            &lap,
            p,
            &amg_params_from_env(),
            &super::amg::NearNullSpace::Constant,
        )
    } else {
        Amg::from_matrix(&lap, &amg_params_from_env())
    };
    let mp_inv = ChebyshevJacobi::new(&mp, mp_degree, 0.5, 2.5);
    let setup = t_setup.elapsed().as_secs_f64();
    println!("{}", amg.stats());
    let velocity_scalar = amg.interleaved(3);
    // STOKES_VAMG = 3 or 6: AMG on the vector block itself, with the 3
    // translations or the 6 rigid-body modes as near null space.
    let vamg: usize = env("STOKES_VAMG", 0);
    let vector_amg = (vamg > 0).then(|| {
        let coords = grid.p2_coordinates();
        let modes: Vec<Vec<f64>> = (0..vamg)
            .map(|m| {
                let mut v = vec![0.0; nu];
                for (i, x) in coords.iter().enumerate() {
                    let u = match m {
                        0..=2 => {
                            let mut e = [0.0; 3];
                            e[m] = 1.0;
                            e
                        }
                        3 => [0.0, -x[2], x[1]],
                        4 => [x[2], 0.0, -x[0]],
                        _ => [-x[1], x[0], 0.0],
                    };
                    v[3 * i..3 * i + 3].copy_from_slice(&u);
                }
                v
            })
            .collect();
        let t = Instant::now();
        let a_block = super::test_problems::leading_block(&k, nu);
        let ns = super::amg::NearNullSpace::Vectors {
            block_size: 3,
            vectors: modes,
        };
        let v = Amg::with_near_nullspace(&a_block, &amg_params_from_env(), &ns);
        println!(
            "vector AMG ({vamg} modes) in {:.2} s\n{}",
            t.elapsed().as_secs_f64(),
            v.stats()
        );
        v
    });
    // STOKES_SDC=1: separate displacement components, an AMG for each diagonal
    // block A_cc of the vector operator.
    let sdc = (env::<u8>("STOKES_SDC", 0) == 1).then(|| {
        let a_block = super::test_problems::leading_block(&k, nu);
        let blocks: Vec<Amg> = (0..3)
            .map(|c| {
                let rows: Vec<Vec<(u32, f64)>> = (0..nu / 3)
                    .map(|i| {
                        let (cols, vals) = a_block.row(3 * i + c);
                        cols.iter()
                            .zip(vals)
                            .filter(|(&j, _)| j as usize % 3 == c)
                            .map(|(&j, &v)| (j / 3, v))
                            .collect()
                    })
                    .collect();
                Amg::from_matrix(
                    &super::test_problems::from_rows(nu / 3, rows),
                    &amg_params_from_env(),
                )
            })
            .collect();
        Components(blocks)
    });
    let velocity: &dyn LinearOperator = match (&vector_amg, &sdc) {
        (Some(v), _) => v,
        (None, Some(s)) => s,
        _ => &velocity_scalar,
    };
    // Optional exact correction on the rigid rotations of the ball (STOKES_ROT=1).
    let rot = env::<u8>("STOKES_ROT", 0);
    let a_block = super::test_problems::leading_block(&k, nu);
    let modes: Vec<Vec<f64>> = if rot > 0 {
        let coords = grid.p2_coordinates();
        let num = if rot >= 2 { 6 } else { 3 };
        (0..num)
            .map(|m| {
                let mut v = vec![0.0; nu];
                for (i, x) in coords.iter().enumerate() {
                    let d = [x[0] - 0.5, x[1] - 0.5, x[2] - 0.5];
                    // Every node of an element of the inclusion (centroid inside).
                    let r = 0.3 + 1.0 / n as f64;
                    let inside = if boxed {
                        in_box(*x, 1.0 / n as f64)
                    } else {
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r * r
                    };
                    if inside {
                        let u = match m {
                            0 => [0.0, -d[2], d[1]],
                            1 => [d[2], 0.0, -d[0]],
                            2 => [-d[1], d[0], 0.0],
                            t => {
                                let mut e = [0.0; 3];
                                e[t - 3] = 1.0;
                                e
                            }
                        };
                        v[3 * i..3 * i + 3].copy_from_slice(&u);
                    }
                }
                v
            })
            .collect()
    } else {
        Vec::new()
    };
    let corrected = super::ops::SubspaceCorrection::new(velocity, &a_block, &modes);
    let velocity_op: &dyn LinearOperator = if rot > 0 { &corrected } else { velocity };
    let precond = BlockDiagonal::new(vec![velocity_op, &mp_inv]);
    if env::<u8>("STOKES_VELOCITY_CG", 0) == 1 {
        // Diagnostic: CG on the velocity block alone with the velocity preconditioner.
        let mut xv = vec![0.0; nu];
        let c = SolverControl {
            rel_tol: 1e-8,
            abs_tol: 0.0,
            max_iter: 3000,
        };
        let st = KrylovWorkspace::new().cg(&a_block, velocity_op, &rhs[..nu], &mut xv, &c, None);
        println!("velocity block CG: {:?}", st.map(|s| s.iterations));
    }
    let remove_mean_pressure = |v: &mut [f64]| {
        let p = &mut v[nu..];
        let m = p.iter().sum::<f64>() / p.len() as f64;
        p.iter_mut().for_each(|x| *x -= m);
    };
    let mut x = vec![0.0; k.nrows()];
    let control = SolverControl {
        rel_tol: rtol,
        abs_tol: 0.0,
        max_iter: 2000,
    };
    let t = Instant::now();
    let cpu1 = cpu_seconds();
    let (tk, tp) = (Timed::new(&k), Timed::new(&precond));
    let st = KrylovWorkspace::new().minres(
        &tk,
        &tp,
        &rhs,
        &mut x,
        &control,
        Some(&remove_mean_pressure),
    );
    let solve = t.elapsed().as_secs_f64();
    let cpu2 = cpu_seconds();
    let st = st.unwrap_or_else(|e| panic!("{e}"));
    let per = |s: f64| 1e3 * s / st.iterations as f64;
    println!(
        "MINRES: {} iterations, ‖r‖/‖b‖ = {:.2e}; setup {setup:.2} s, solve {solve:.2} s, total {:.2} s; \
         per iteration: K {:.1} ms, preconditioner {:.1} ms, rest {:.1} ms; peak RSS {:.0} MB",
        st.iterations,
        st.final_residual / vo::norm(&rhs),
        setup + solve,
        per(tk.seconds()),
        per(tp.seconds()),
        per(solve - tk.seconds() - tp.seconds()),
        peak_rss_mb()
    );
    println!(
        "CPU time (both threads): setup {:.2} s, solve {:.2} s",
        cpu1 - cpu0,
        cpu2 - cpu1
    );
}

#[test]
#[ignore = "benchmark"]
fn spmv_throughput() {
    let n: usize = env("SPMV_N", 39);
    let a = if env::<u8>("SPMV_STOKES", 0) == 1 {
        KuhnGrid { n }.stokes(|_| 1.0, true).0
    } else {
        KuhnGrid { n }.p2_laplacian(|_| 1.0)
    };
    let rows = a.nrows();
    let reps = 20;
    let mut x = vec![0.0; 3 * rows];
    vo::fill_pseudo_random(&mut x, 3);
    let mut y = vec![0.0; 3 * rows];
    let gb = |bytes: f64, s: f64| bytes / s / 1e9;
    let mbytes = a.nnz() as f64 * 12.0;
    let t = Instant::now();
    let c0 = cpu_seconds();
    for _ in 0..reps {
        a.mul_vec_into(&x[..rows], &mut y[..rows]);
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "P2 {n}: {rows} rows, {} nnz; CsrMatrix::mul_vec_into {:.2} ms ({:.1} GB/s matrix), cpu {:.2} ms",
        a.nnz(),
        1e3 * s,
        gb(mbytes, s),
        1e3 * (cpu_seconds() - c0) / reps as f64
    );
    let t = Instant::now();
    let c0 = cpu_seconds();
    for _ in 0..reps {
        super::kernels::spmv::<1, CsrMatrix>(&a, &x[..rows], &mut y[..rows]);
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "kernels::spmv::<1> {:.2} ms ({:.1} GB/s), cpu {:.2} ms",
        1e3 * s,
        gb(mbytes, s),
        1e3 * (cpu_seconds() - c0) / reps as f64
    );
    let t = Instant::now();
    let c0 = cpu_seconds();
    for _ in 0..reps {
        super::kernels::spmv::<3, CsrMatrix>(&a, &x, &mut y);
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "kernels::spmv::<3> {:.2} ms ({:.1} GB/s matrix), cpu {:.2} ms",
        1e3 * s,
        gb(mbytes, s),
        1e3 * (cpu_seconds() - c0) / reps as f64
    );
}

#[test]
#[ignore = "benchmark"]
fn amg_setup_p2() {
    let n: usize = env("SETUP_N", 39);
    let g = KuhnGrid { n };
    let a = g.p2_laplacian(sphere_jump(env("SETUP_JUMP", 1.0), 0.3));
    println!(
        "P2 Laplacian {n}³ cubes: {} rows, {} nnz",
        a.nrows(),
        a.nnz()
    );
    let params = amg_params_from_env();
    for _ in 0..env("SETUP_REPS", 2) {
        let c0 = cpu_seconds();
        let amg = if env::<u8>("SETUP_PMG", 0) == 1 {
            Amg::from_matrix_with_prolongator(
                &a,
                g.p2_to_p1_prolongator(),
                &params,
                &super::amg::NearNullSpace::Constant,
            )
        } else {
            Amg::from_matrix(&a, &params)
        };
        println!("{}\ncpu {:.2} s", amg.stats(), cpu_seconds() - c0);
        let mut b = vec![0.0; 3 * a.nrows()];
        vo::fill_pseudo_random(&mut b, 1);
        let mut x = vec![0.0; 3 * a.nrows()];
        let v = amg.interleaved(3);
        v.apply_into(&b, &mut x);
        let t = Instant::now();
        let c0 = cpu_seconds();
        for _ in 0..10 {
            v.apply_into(&b, &mut x);
        }
        println!(
            "V-cycle (3 components): {:.1} ms, cpu {:.1} ms",
            100.0 * t.elapsed().as_secs_f64(),
            100.0 * (cpu_seconds() - c0)
        );
    }
}
