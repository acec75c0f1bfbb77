//! A particle on the mid-plane cannot migrate: the inversion about its centre maps
//! the problem onto itself and reverses `y_c`. On the point-symmetric initial mesh
//! (`mesh::symmetric`) the discrete problem keeps that symmetry, so `y_c` and the
//! flow-direction drift of `x_c` stay at the solver's tolerance in a Newtonian, an
//! Oldroyd-B and a UCM liquid — where the unsymmetric mesh of the same sizes lets
//! the particle drift by the lift of its discretisation error (about 1e-3 H per
//! strain unit in the Oldroyd-B liquid, docs/VALIDATION.md, "Mid-plane drift").

mod common;

use softbead::physics::giesekus::Giesekus;
use softbead::sim::{Liquid, Parameters, Simulation};

/// `y_c/H` and `x_c` after `steps` steps from the mid-plane on the coarse mesh of
/// the migration cases (no remesh in that time).
fn drift(liquid: Liquid, point_symmetric_mesh: bool, steps: usize) -> (f64, f64) {
    let params = Parameters {
        liquid,
        capillary: 0.02,
        point_symmetric_mesh,
        mesh: common::migration_case_mesh(),
        ..Parameters::default()
    };
    let height = params.height();
    let mut sim = Simulation::new(params).expect("meshes");
    for _ in 0..steps {
        sim.step().expect("steps");
    }
    assert_eq!(sim.state.num_remeshes, 0);
    let shape = sim.shape();
    (shape.centroid[1] / height, shape.centroid[0])
}

#[test]
fn a_mid_plane_particle_stays_on_the_mid_plane_of_a_point_symmetric_mesh() {
    // 40 steps of 0.04: 1.6 strain units, the liquid's stress built up (Wi 2).
    let liquids = [
        ("newtonian", Liquid::Newtonian),
        (
            "oldroyd-b",
            Liquid::Viscoelastic(Giesekus::new(2.0, 0.0, 0.5)),
        ),
        ("ucm", Liquid::Viscoelastic(Giesekus::new(2.0, 0.0, 0.0))),
    ];
    for (name, liquid) in liquids {
        let (y, x) = drift(liquid, true, 40);
        // The bound of issue 18, 1e-5 H per strain unit, with a margin of 100.
        assert!(y.abs() < 1.6e-7, "{name}: y_c/H = {y:e}");
        assert!(x.abs() < 1e-6, "{name}: x_c = {x:e}");
    }
}

#[test]
fn the_unsymmetric_mesh_of_the_same_sizes_lets_it_drift() {
    // The check above is not vacuous: the same Oldroyd-B run on the mesh of the
    // unsymmetric mesher leaves the mid-plane by far more.
    let (y, _) = drift(
        Liquid::Viscoelastic(Giesekus::new(2.0, 0.0, 0.5)),
        false,
        40,
    );
    assert!(y.abs() > 1e-6, "y_c/H = {y:e}");
}

#[test]
fn a_remesh_keeps_the_point_symmetry() {
    use softbead::mesh::inversion::Inversion;
    // Oldroyd-B, Wi 2, with the mesh rebuilt twice by hand; each new mesh is
    // mapped onto itself by the inversion, and the particle stays put.
    let params = Parameters {
        liquid: Liquid::Viscoelastic(Giesekus::new(2.0, 0.0, 0.5)),
        capillary: 0.02,
        mesh: common::migration_case_mesh(),
        ..Parameters::default()
    };
    let height = params.height();
    let h = params.mesh.at_particle;
    let mut sim = Simulation::new(params).expect("meshes");
    for round in 0..2 {
        for _ in 0..15 {
            sim.step().expect("steps");
        }
        sim.remesh().expect("remeshes");
        let inversion = Inversion::of_box(&sim.state.mesh.linear.domain);
        inversion
            .vertex_images(&sim.state.mesh, 1e-9 * h)
            .unwrap_or_else(|e| panic!("remesh {round}: {e}"));
    }
    for _ in 0..10 {
        sim.step().expect("steps");
    }
    assert_eq!(sim.state.num_remeshes, 2);
    let y = sim.shape().centroid[1] / height;
    println!("y_c/H after two symmetric remeshes: {y:e}");
    assert!(y.abs() < 1.6e-7, "y_c/H = {y:e}");
}
