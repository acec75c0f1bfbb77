//! Benchmarks of the iterative solvers (ignored tests; run in release):
//!
//! ```text
//! cargo test --release -p softbead --lib la::bench -- --ignored --nocapture --test-threads 1
//! STOKES_N=39 cargo test --release -p softbead --lib la::bench::stokes -- --ignored --nocapture
//! ```
//!
//! `stokes` solves the P2–P1 Taylor–Hood Stokes system of a unit cube with
//! no-slip walls (`STOKES_N³` cubes of six tetrahedra; `STOKES_JUMP` viscosity
//! inside a ball of radius 0.3; `STOKES_SYM=0` for the `∇u:∇v` form) by MINRES
//! preconditioned with `diag(AMG(L) per velocity component, Chebyshev–Jacobi(M_p/μ))`.

use super::amg::{Amg, AmgParams};
use super::krylov::{cg, minres, SolverControl};
use super::ops::{BlockDiagonal, ChebyshevJacobi};
use super::test_problems::{laplace_7pt, sphere_jump, KuhnGrid};
use super::vec_ops as vo;
use super::LinearOperator;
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
        ..d
    }
}

#[test]
#[ignore = "benchmark"]
fn laplace_1m() {
    let n: usize = env("LAPLACE_N", 100);
    let t = Instant::now();
    let a = laplace_7pt(n, |_| 1.0);
    eprintln!(
        "7-point Laplacian {n}³ = {} unknowns, assembled in {:.2} s",
        a.nrows(),
        t.elapsed().as_secs_f64()
    );
    let amg = Amg::from_matrix(&a, &amg_params_from_env());
    eprintln!("{}", amg.stats());
    let mut b = vec![0.0; a.nrows()];
    vo::fill_pseudo_random(&mut b, 1);
    let mut x = vec![0.0; a.nrows()];
    let t = Instant::now();
    let st = cg(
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
    eprintln!(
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
    eprintln!("V-cycle: {:.1} ms", 100.0 * t.elapsed().as_secs_f64());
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
    let mu = sphere_jump(jump, 0.3);
    let (k, rhs, lap, mp) = grid.stokes(mu, sym);
    let nu = 3 * grid.num_p2();
    eprintln!(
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
    eprintln!("{}", amg.stats());
    let velocity = amg.interleaved(3);
    let precond = BlockDiagonal::new(vec![&velocity, &mp_inv]);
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
    let st = minres(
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
    eprintln!(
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
    eprintln!(
        "CPU time (both threads): setup {:.2} s, solve {:.2} s",
        cpu1 - cpu0,
        cpu2 - cpu1
    );
}

#[test]
#[ignore = "benchmark"]
fn spmv_throughput() {
    let n: usize = env("SPMV_N", 39);
    let a = KuhnGrid { n }.p2_laplacian(|_| 1.0);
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
    eprintln!(
        "P2 {n}: {rows} rows, {} nnz; CsrMatrix::mul_vec_into {:.2} ms ({:.1} GB/s matrix), cpu {:.2} ms",
        a.nnz(),
        1e3 * s,
        gb(mbytes, s),
        1e3 * (cpu_seconds() - c0) / reps as f64
    );
    let t = Instant::now();
    let c0 = cpu_seconds();
    for _ in 0..reps {
        super::kernels::spmv::<1>(&a, &x[..rows], &mut y[..rows]);
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    eprintln!(
        "kernels::spmv::<1> {:.2} ms ({:.1} GB/s), cpu {:.2} ms",
        1e3 * s,
        gb(mbytes, s),
        1e3 * (cpu_seconds() - c0) / reps as f64
    );
    let t = Instant::now();
    let c0 = cpu_seconds();
    for _ in 0..reps {
        super::kernels::spmv::<3>(&a, &x, &mut y);
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    eprintln!(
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
    eprintln!(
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
        eprintln!("{}\ncpu {:.2} s", amg.stats(), cpu_seconds() - c0);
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
        eprintln!(
            "V-cycle (3 components): {:.1} ms, cpu {:.1} ms",
            100.0 * t.elapsed().as_secs_f64(),
            100.0 * (cpu_seconds() - c0)
        );
    }
}
