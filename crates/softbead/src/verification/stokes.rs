//! Stokes checks: Couette flow to round-off, and a manufactured solution with a
//! viscosity jump across a conforming sphere, with observed convergence rates.
//!
//! Manufactured solution (box `[−1.5, 1.5]³`, unit sphere, viscosity `μ_out = 1`
//! outside and `μ_in = 10` inside): with `s = r² − 1` and
//! `w = (4ys, 4(z−x)s, −4ys)` (divergence-free, zero on the sphere),
//! `u = w/μ` in each phase is continuous with a kink across the sphere,
//! the traction `−pI + 2μ ε(u) = −pI + 2ε(w)` is continuous, and with
//! `p = xyz` the body force `f = ∇p − Δw = (yz − 40y, xz − 40(z − x), xy + 40y)`
//! is the same smooth field in both phases.

use super::{observed_rate, Check};
use crate::fem::functionals::{scalar_error_modulo_constant, vector_errors};
use crate::fem::stokes::{PressureLevel, StokesSpace};
use crate::fem::stokes_solver::{solve_stokes, StokesSolverKind};
use crate::mesh::gmsh::Gmsh;
use crate::mesh::mesher::{MeshSizes, Mesher};
use crate::mesh::periodic::PeriodicMap;
use crate::mesh::surface::SurfaceMesh;
use crate::mesh::{structured::box_mesh, BoxDomain, Point, QuadraticMesh};

/// Radial projection onto the sphere of radius `r` about `c`.
pub fn onto_sphere(c: Point, r: f64) -> impl Fn(Point) -> Point {
    move |p: Point| {
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [
            c[0] + r * d[0] / n,
            c[1] + r * d[1] / n,
            c[2] + r * d[2] / n,
        ]
    }
}

/// A particle mesh of the box with a sphere of radius 1 at the origin, curved P2 geometry.
pub fn sphere_in_box(
    domain: BoxDomain,
    at_particle: f64,
    far: f64,
) -> Result<QuadraticMesh, String> {
    let surface = SurfaceMesh::sphere([0.0; 3], 1.0, at_particle).map_err(|e| e.to_string())?;
    let sizes = MeshSizes {
        at_particle,
        far,
        grading_distance: 1.5,
    };
    let lin = Gmsh::default()
        .mesh(&domain, &surface, &sizes)
        .map_err(|e| e.to_string())?;
    Ok(QuadraticMesh::curved(lin, onto_sphere([0.0; 3], 1.0)))
}

/// Couette flow: on the structured reference box, on the unstructured
/// sphere-conforming periodic mesh (viscosity ratio 1, the pressure split across
/// the surface), and two-layer Couette flow with a viscosity ratio of 100 (the
/// only viscosity jump for which a linear-in-layers shear flow is exact).
pub fn couette() -> Vec<Check> {
    let mut out = Vec::new();
    let couette = |x: Point| [0.5 * x[1], 0.0, 0.0];
    let is_wall = |h: f64| move |x: Point| (x[1].abs() - 0.5 * h).abs() < 1e-9;

    // Structured reference box.
    match crate::bench::stokes::run(4, None, StokesSolverKind::Direct, 1e-12) {
        Ok(r) => out.push(
            Check::below("couette/structured-box", r.couette_error, 1e-11)
                .with_detail(format!("{} dofs", r.dofs)),
        ),
        Err(e) => out.push(failed("couette/structured-box", e)),
    }

    // Unstructured, sphere-conforming, periodic mesh.
    let domain = BoxDomain::new(8.0, 4.0, 8.0);
    match sphere_in_box(domain, 0.35, 1.0) {
        Ok(mesh) => {
            let periodic =
                PeriodicMap::new(&mesh.linear).expect("mesher guarantees matching faces");
            let space = StokesSpace::new(&mesh, &periodic, is_wall(4.0), PressureLevel::Pin);
            // Both phases at the same viscosity, 1 and 100 (the split pressure and the
            // curved cells must not disturb the exact linear flow at any scale).
            for (name, level) in [
                ("couette/sphere-mesh-ratio-1", 1.0),
                ("couette/sphere-mesh-both-phases-100", 100.0),
            ] {
                let mu = vec![level; mesh.num_cells()];
                match solve_stokes(
                    &space,
                    &mesh,
                    &mu,
                    &couette,
                    None,
                    StokesSolverKind::Direct,
                    1e-12,
                ) {
                    Ok((f, _)) => out.push(
                        Check::below(name, space.max_nodal_error(&f.velocity, couette), 1e-10)
                            .with_detail(format!(
                                "{} cells, {} dofs",
                                mesh.num_cells(),
                                space.num_dofs()
                            )),
                    ),
                    Err(e) => out.push(failed(name, e)),
                }
            }
        }
        Err(e) => out.push(failed("couette/sphere-mesh-ratio-1", e)),
    }

    // Two layers, ratio 100, interface on the mesh plane y = 0.
    let (mesh, space) = two_layer_box();
    let mu = mesh.linear.per_subdomain([1.0, 100.0]);
    let layered = two_layer_couette(100.0);
    match solve_stokes(
        &space,
        &mesh,
        &mu,
        &layered,
        None,
        StokesSolverKind::Direct,
        1e-13,
    ) {
        Ok((f, _)) => out.push(Check::below(
            "couette/two-layer-ratio-100",
            space.max_nodal_error(&f.velocity, layered),
            1e-10,
        )),
        Err(e) => out.push(failed("couette/two-layer-ratio-100", e)),
    }
    out
}

/// A 4 × 2 × 4 box of 4 × 4 × 4 hexahedra (6 tetrahedra each) between walls at
/// y = ±1, its upper half subdomain 2, and its Stokes space.
pub(crate) fn two_layer_box() -> (QuadraticMesh, StokesSpace) {
    let d = BoxDomain::new(4.0, 2.0, 4.0);
    let mesh = QuadraticMesh::straight(box_mesh(d, [4, 4, 4], |p| p[1] > 0.0));
    let periodic = PeriodicMap::new(&mesh.linear).expect("structured faces match");
    let is_wall = |x: Point| (x[1].abs() - 1.0).abs() < 1e-9;
    let space = StokesSpace::new(&mesh, &periodic, is_wall, PressureLevel::Pin);
    (mesh, space)
}

/// Couette flow in [`two_layer_box`] (walls moving at ∓1), viscosity 1 below
/// y = 0 and `mu_high` above: piecewise linear, exact in P2. The shear stress
/// `τ = 2/(1 + 1/mu_high)` is continuous across the interface.
pub(crate) fn two_layer_couette(mu_high: f64) -> impl Fn(Point) -> [f64; 3] + Copy + Sync {
    let tau = 2.0 / (1.0 + 1.0 / mu_high);
    move |x: Point| {
        let ux = if x[1] < 0.0 {
            -1.0 + tau * (x[1] + 1.0)
        } else {
            1.0 - tau / mu_high * (1.0 - x[1])
        };
        [ux, 0.0, 0.0]
    }
}

/// A check that could not be computed.
pub(crate) fn failed(name: &str, e: impl std::fmt::Display) -> Check {
    Check {
        name: name.into(),
        value: f64::NAN,
        expected: "runs".into(),
        passed: false,
        detail: e.to_string(),
    }
}

const MU_OUT: f64 = 1.0;
const MU_IN: f64 = 10.0;

fn mms_w(x: Point) -> [f64; 3] {
    let s = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 1.0;
    [4.0 * x[1] * s, 4.0 * (x[2] - x[0]) * s, -4.0 * x[1] * s]
}

/// `[i][j] = ∂w_j/∂x_i`.
fn mms_grad_w(x: Point) -> [[f64; 3]; 3] {
    let (px, py, pz) = (x[0], x[1], x[2]);
    let s = px * px + py * py + pz * pz - 1.0;
    let zx = pz - px;
    [
        [8.0 * px * py, -4.0 * s + 8.0 * px * zx, -8.0 * px * py],
        [
            4.0 * s + 8.0 * py * py,
            8.0 * py * zx,
            -4.0 * s - 8.0 * py * py,
        ],
        [8.0 * py * pz, 4.0 * s + 8.0 * pz * zx, -8.0 * py * pz],
    ]
}

fn mms_force(x: Point) -> [f64; 3] {
    let (px, py, pz) = (x[0], x[1], x[2]);
    [
        py * pz - 40.0 * py,
        px * pz - 40.0 * (pz - px),
        px * py + 40.0 * py,
    ]
}

/// The manufactured solution on three or more meshes; observed L2 rates.
pub fn manufactured_viscosity_jump() -> Vec<Check> {
    let domain = BoxDomain::new(3.0, 3.0, 3.0);
    let mut levels = Vec::new();
    let mut out = Vec::new();
    for (k, h) in [0.5, 0.35, 0.25].into_iter().enumerate() {
        let mesh = match sphere_in_box(domain, h, h) {
            Ok(m) => m,
            Err(e) => return vec![failed("mms-viscosity-jump/mesh", e)],
        };
        let mu = mesh.linear.per_subdomain([MU_OUT, MU_IN]);
        let periodic = PeriodicMap::none(mesh.num_vertices());
        let (lo, hi) = (domain.min(), domain.max());
        let on_boundary = move |x: Point| {
            (0..3).any(|a| (x[a] - lo[a]).abs() < 1e-9 || (x[a] - hi[a]).abs() < 1e-9)
        };
        let space = StokesSpace::new(&mesh, &periodic, on_boundary, PressureLevel::Pin);
        let boundary = |x: Point| mms_w(x).map(|v| v / MU_OUT);
        let (fields, _) = match solve_stokes(
            &space,
            &mesh,
            &mu,
            &boundary,
            Some(&mms_force),
            StokesSolverKind::Direct,
            1e-12,
        ) {
            Ok(r) => r,
            Err(e) => return vec![failed("mms-viscosity-jump/solve", e)],
        };
        let mu_of = |c: usize| mu[c];
        let (eu, eh1) = vector_errors(
            &mesh,
            &space.velocity,
            &fields.velocity,
            |c, x| mms_w(x).map(|v| v / mu_of(c)),
            |c, x| mms_grad_w(x).map(|r| r.map(|v| v / mu_of(c))),
        );
        let ep = scalar_error_modulo_constant(&mesh, &space.pressure, &fields.pressure, |_, x| {
            x[0] * x[1] * x[2]
        });
        let hsize = (domain.volume() / mesh.num_cells() as f64).cbrt();
        out.push(
            Check {
                name: format!("mms-viscosity-jump/level-{k}-velocity-L2"),
                value: eu,
                expected: "reported".into(),
                passed: eu.is_finite(),
                detail: String::new(),
            }
            .with_detail(format!(
                "h = {hsize:.4}, {} cells, {} dofs, |e|_H1 = {eh1:.3e}, pressure L2 = {ep:.3e}",
                mesh.num_cells(),
                space.num_dofs()
            )),
        );
        levels.push((hsize, eu, eh1, ep));
    }
    let n = levels.len();
    let (a, b) = (levels[0], levels[n - 1]);
    let mut rate_u = f64::INFINITY;
    let mut rate_p = f64::INFINITY;
    for w in levels.windows(2) {
        rate_u = rate_u.min(observed_rate(w[0].0, w[0].1, w[1].0, w[1].1));
        rate_p = rate_p.min(observed_rate(w[0].0, w[0].3, w[1].0, w[1].3));
    }
    let overall_h1 = observed_rate(a.0, a.2, b.0, b.2);
    out.push(
        Check::at_least("mms-viscosity-jump/velocity-L2-rate", rate_u, 2.8)
            .with_detail("smallest rate between successive levels"),
    );
    out.push(
        Check::at_least("mms-viscosity-jump/pressure-L2-rate", rate_p, 1.8)
            .with_detail("smallest rate between successive levels"),
    );
    out.push(
        Check::at_least("mms-viscosity-jump/velocity-H1-rate", overall_h1, 1.8)
            .with_detail("first to last level"),
    );
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn couette_checks_pass() {
        for c in super::couette() {
            assert!(c.passed, "{c:?}");
        }
    }
}
