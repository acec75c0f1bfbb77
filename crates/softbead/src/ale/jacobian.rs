//! The Jacobian of a curved (P2) tetrahedron sampled where its sign is
//! checked: `min det J / mean det J` over the degree-5 quadrature points
//! (weighted, for the mean) and the ten nodes. Used by the remesher's health
//! checks and fold repair and by the untangling of fresh meshes.

use crate::fem::element::{p2_ref_gradients, p2_reference_nodes, MapAtPoint, P2_NODES};
use crate::fem::quadrature::Quadrature;
use crate::mesh::Point;

/// `p2_ref_gradients` at the Jacobian sample points: the degree-5 rule (weighted,
/// for the mean), then the ten nodes.
pub(crate) struct JacobianSamples {
    gradients: Vec<[[f64; 3]; P2_NODES]>,
    weights: Vec<f64>,
}

impl JacobianSamples {
    pub(crate) fn new() -> Self {
        let rule = Quadrature::tetrahedron(5);
        let gradients = rule
            .points
            .iter()
            .chain(p2_reference_nodes().iter())
            .map(|&xi| p2_ref_gradients(xi))
            .collect();
        JacobianSamples {
            gradients,
            weights: rule.weights,
        }
    }

    /// `min det J / mean det J` of a cell with nodes `x`.
    pub(crate) fn relative_det_j(&self, x: &[Point; P2_NODES]) -> f64 {
        let mut mean = 0.0;
        let mut total_weight = 0.0;
        let mut min = f64::INFINITY;
        for (q, g) in self.gradients.iter().enumerate() {
            let det = MapAtPoint::new(x, g).det_j;
            if let Some(w) = self.weights.get(q) {
                mean += w * det;
                total_weight += w;
            }
            min = min.min(det);
        }
        mean /= total_weight;
        let ratio = min / mean;
        if mean > 0.0 && !ratio.is_nan() {
            ratio
        } else {
            f64::NEG_INFINITY
        }
    }
}
