//! Integrals of discrete fields: error norms against exact solutions, the
//! viscous dissipation `∫ 2μ ε(u):ε(u) dV`, volumes and means.
//!
//! All integrals use a degree-6 collapsed rule on the (possibly curved) cells, so
//! for P2 fields on affine cells the squared-norm integrands are integrated
//! exactly, and quadrature error stays far below discretisation error otherwise.

use super::dofmap::DofMap;
use super::element::{map_point, p2_gradient, p2_value, MapAtPoint, Tabulation, P2_NODES};
use super::quadrature::Quadrature;
use crate::mesh::{Point, QuadraticMesh};
use rayon::prelude::*;

/// Sums `f(cell, x_q, w_q, φ, ∇φ, ψ)` over all quadrature points of all cells, in parallel.
fn integrate<F>(mesh: &QuadraticMesh, tab: &Tabulation, f: F) -> f64
where
    F: Fn(usize, Point, f64, &[f64; P2_NODES], &[[f64; 3]; P2_NODES], &[f64; 4]) -> f64 + Sync,
{
    // Per-cell values in parallel, summed in cell order: the result does not
    // depend on the thread count (restarts continue bit for bit).
    let per_cell: Vec<f64> = (0..mesh.num_cells())
        .into_par_iter()
        .with_min_len(256)
        .map(|c| {
            let x = mesh.cell_geometry(c);
            let mut s = 0.0;
            let mut grads = [[0.0; 3]; P2_NODES];
            for q in 0..tab.len() {
                let map = MapAtPoint::new(&x, &tab.p2_grad[q]);
                for (g, rg) in grads.iter_mut().zip(&tab.p2_grad[q]) {
                    *g = map.gradient(*rg);
                }
                let w = tab.rule.weights[q] * map.det_j;
                s += f(
                    c,
                    map_point(&x, &tab.p2[q]),
                    w,
                    &tab.p2[q],
                    &grads,
                    &tab.p1[q],
                );
            }
            s
        })
        .collect();
    per_cell.iter().sum()
}

fn default_tabulation() -> Tabulation {
    Tabulation::new(Quadrature::tetrahedron(6))
}

/// Squared L2 and H1-seminorm errors of a P2 vector field against `exact` and its
/// gradient `exact_grad` (`[i][j] = ∂u_j/∂x_i`): returns `(‖e‖₀, |e|₁)`.
pub fn vector_errors(
    mesh: &QuadraticMesh,
    dofmap: &DofMap,
    values: &[[f64; 3]],
    exact: impl Fn(usize, Point) -> [f64; 3] + Sync,
    exact_grad: impl Fn(usize, Point) -> [[f64; 3]; 3] + Sync,
) -> (f64, f64) {
    let tab = default_tabulation();
    let l2 = integrate(mesh, &tab, |c, x, w, phi, _, _| {
        let u = p2_value(values, dofmap.cell(c), phi);
        let e = exact(c, x);
        w * (0..3).map(|j| (u[j] - e[j]).powi(2)).sum::<f64>()
    });
    let h1 = integrate(mesh, &tab, |c, x, w, _, grads, _| {
        let gu = p2_gradient(values, dofmap.cell(c), grads);
        let ge = exact_grad(c, x);
        w * (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| (gu[i][j] - ge[i][j]).powi(2))
            .sum::<f64>()
    });
    (l2.sqrt(), h1.sqrt())
}

/// L2 error of a P1 scalar field against `exact`, after removing from each its
/// mean over the domain (the pressure is defined up to a constant).
pub fn scalar_error_modulo_constant(
    mesh: &QuadraticMesh,
    dofmap: &DofMap,
    values: &[f64],
    exact: impl Fn(usize, Point) -> f64 + Sync,
) -> f64 {
    let tab = default_tabulation();
    let p_at = |c: usize, psi: &[f64; 4]| -> f64 {
        dofmap
            .cell(c)
            .iter()
            .zip(psi)
            .map(|(&d, s)| s * values[d as usize])
            .sum()
    };
    let vol = integrate(mesh, &tab, |_, _, w, _, _, _| w);
    let mean_h = integrate(mesh, &tab, |c, _, w, _, _, psi| w * p_at(c, psi)) / vol;
    let mean_e = integrate(mesh, &tab, |c, x, w, _, _, _| w * exact(c, x)) / vol;
    integrate(mesh, &tab, |c, x, w, _, _, psi| {
        w * ((p_at(c, psi) - mean_h) - (exact(c, x) - mean_e)).powi(2)
    })
    .sqrt()
}

/// Viscous dissipation `∫ 2μ ε(u):ε(u) dV` of a P2 velocity.
pub fn dissipation(
    mesh: &QuadraticMesh,
    dofmap: &DofMap,
    values: &[[f64; 3]],
    viscosity: &[f64],
) -> f64 {
    let tab = default_tabulation();
    integrate(mesh, &tab, |c, _, w, _, grads, _| {
        let gu = p2_gradient(values, dofmap.cell(c), grads);
        let mut ee = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let e = 0.5 * (gu[i][j] + gu[j][i]);
                ee += e * e;
            }
        }
        w * 2.0 * viscosity[c] * ee
    })
}

/// Volume of the mesh (of the cells for which `select(cell)` holds).
pub fn volume(mesh: &QuadraticMesh, select: impl Fn(usize) -> bool + Sync) -> f64 {
    let tab = Tabulation::new(Quadrature::tetrahedron(5));
    integrate(
        mesh,
        &tab,
        |c, _, w, _, _, _| if select(c) { w } else { 0.0 },
    )
}
