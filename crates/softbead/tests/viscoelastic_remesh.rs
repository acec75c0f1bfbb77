//! Remeshing a particle in a viscoelastic liquid transfers the liquid's
//! log-conformation with the mesh (like the particle's B): the new field has
//! one value per new matrix dof, lies within the range of the old one (P1
//! interpolation is a convex combination of old values), and the simulation
//! goes on from it with a positive definite conformation.

use softbead::mesh::mesher::MeshSizes;
use softbead::physics::giesekus::Giesekus;
use softbead::sim::{Liquid, Parameters, Simulation};

fn component_range(values: &[[f64; 6]]) -> [(f64, f64); 6] {
    std::array::from_fn(|k| {
        values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v[k]), hi.max(v[k]))
            })
    })
}

#[test]
fn remeshing_transfers_the_log_conformation() {
    let params = Parameters {
        liquid: Liquid::Viscoelastic(Giesekus::new(1.0, 0.2, 0.5)),
        mesh: MeshSizes {
            at_particle: 0.5,
            far: 1.5,
            grading_distance: 2.0,
        },
        ..Parameters::default()
    };
    let mut sim = Simulation::new(params).expect("meshes");
    for _ in 0..3 {
        sim.step().expect("steps");
    }
    let old = sim.state.matrix_log_conformation.clone();
    let old_range = component_range(&old);
    sim.remesh().expect("remeshes");
    let new = &sim.state.matrix_log_conformation;
    let dofs = sim
        .matrix_space()
        .expect("a viscoelastic liquid")
        .num_dofs();
    assert_eq!(new.len(), dofs);
    assert_eq!(sim.state.matrix_velocity_gradient.len(), dofs);
    assert_eq!(sim.state.num_remeshes, 1);
    let new_range = component_range(new);
    for k in 0..6 {
        let (lo, hi) = old_range[k];
        let slack = 1e-12 * (hi - lo).abs().max(1.0);
        assert!(
            new_range[k].0 >= lo - slack && new_range[k].1 <= hi + slack,
            "component {k}: {:?} outside {:?}",
            new_range[k],
            old_range[k]
        );
    }
    // Not a trivial field: the shear has built up a conformation.
    assert!(old_range[3].1 > 0.05, "{old_range:?}");
    let report = sim.step().expect("steps after the remesh");
    assert!(report.min_eig_c > 0.0 && report.min_eig_c < 1.0);
}
