//! Checks of the discretisation building blocks: quadrature exactness and P2
//! interpolation of quadratics.

use super::Check;
use crate::fem::element::{map_point, p2_values};
use crate::fem::quadrature::{tetrahedron_exactness_error, triangle_exactness_error, Quadrature};
use crate::mesh::{structured::box_mesh, BoxDomain, Point, QuadraticMesh};

/// Every tabulated and generated rule integrates all monomials of its degree exactly.
pub fn quadrature() -> Vec<Check> {
    let mut out = Vec::new();
    for d in 1..=8 {
        let q = Quadrature::tetrahedron(d);
        let e = tetrahedron_exactness_error(&q, q.degree as u32);
        out.push(
            Check::below(format!("quadrature/tetrahedron-degree-{d}"), e, 1e-13)
                .with_detail(format!("{} points", q.len())),
        );
    }
    for d in 1..=8 {
        let q = Quadrature::triangle(d);
        let e = triangle_exactness_error(&q, q.degree as u32);
        out.push(
            Check::below(format!("quadrature/triangle-degree-{d}"), e, 1e-12)
                .with_detail(format!("{} points", q.len())),
        );
    }
    out
}

/// A quadratic sampled at the P2 nodes of an irregular (randomly perturbed,
/// straight-sided) mesh is reproduced exactly everywhere inside the cells.
pub fn p2_interpolation() -> Vec<Check> {
    let domain = BoxDomain::new(2.0, 2.0, 2.0);
    let mut lin = box_mesh(domain, [4, 4, 4], |_| false);
    let mut seed = 12345u64;
    let mut random = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let (lo, hi) = (domain.min(), domain.max());
    for p in lin.vertices.iter_mut() {
        let interior = (0..3).all(|a| p[a] > lo[a] + 1e-9 && p[a] < hi[a] - 1e-9);
        if interior {
            for a in 0..3 {
                p[a] += 0.15 * random();
            }
        }
    }
    let mesh = QuadraticMesh::straight(lin);
    let q = |x: Point| {
        1.0 + x[0] - 2.0 * x[1] + 3.0 * x[2] + x[0] * x[0] - x[0] * x[1] + 2.0 * x[1] * x[2]
            - x[2] * x[2]
            + 0.5 * x[0] * x[2]
    };
    let rule = Quadrature::tetrahedron(5);
    let mut worst: f64 = 0.0;
    for c in 0..mesh.num_cells() {
        let x = mesh.cell_geometry(c);
        let nodal: Vec<f64> = x.iter().map(|&p| q(p)).collect();
        for xi in &rule.points {
            let phi = p2_values(*xi);
            let value: f64 = phi.iter().zip(&nodal).map(|(a, b)| a * b).sum();
            worst = worst.max((value - q(map_point(&x, &phi))).abs());
        }
    }
    vec![Check::below("p2-interpolation/max-error", worst, 1e-12)
        .with_detail(format!("{} cells", mesh.num_cells()))]
}
