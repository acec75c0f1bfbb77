//! The neo-Hookean particle as a UCM fluid with infinite relaxation time.
//!
//! The left Cauchy–Green tensor obeys `B^∇ = 0` (upper-convected derivative),
//! `B(0) = I`, and the extra stress is `τ = G_p (B − I)`. In a frame moving with the
//! mesh, `∂B/∂t + (u − u_m)·∇B = L B + B Lᵀ` with `L = (∇u)ᵀ`, `Lᵢⱼ = ∂uᵢ/∂xⱼ`.
//! The time step splits this into transport along `u − u_m` (see
//! [`crate::fem::transport`]; the simulation transports `ln B`, which the
//! advection carries like `B` itself, so that a non-monotone transport step cannot
//! make `B = e^(ln B)` indefinite) and the local stretch `Ḃ = L B + B Lᵀ`, integrated
//! over a step with constant `L` by `B ← F B Fᵀ`, `F = cay(Δt L) ≈ exp(Δt L)`.
//! The congruence keeps `B` symmetric positive definite, and for a homogeneous
//! simple shear (nilpotent `L`) it is exact: `B = I + γ(e_x e_yᵀ + e_y e_xᵀ) + γ² e_x e_xᵀ`,
//! so `τ_xy = G_p γ`, `N1 = G_p γ²`, `N2 = 0`.

use crate::tensor::{cayley, congruence, transpose, Mat3, Sym3, SYM_IDENTITY};

/// Material law of the particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeoHookean {
    /// Shear modulus `G_p` (in units of `η_m γ̇`, i.e. `1/Ca`).
    pub modulus: f64,
}

impl NeoHookean {
    /// Extra stress `τ = G_p (B − I)`.
    #[inline]
    pub fn stress(&self, b: &Sym3) -> Sym3 {
        let mut t = [0.0; 6];
        for k in 0..6 {
            t[k] = self.modulus * (b[k] - SYM_IDENTITY[k]);
        }
        t
    }
}

/// The stretch of a step: `B ← F B Fᵀ` with `F = cay(Δt (∇u)ᵀ)`, where
/// `grad_u[i][j] = ∂u_j/∂x_i`.
#[inline]
pub fn upper_convected_stretch(b: &Sym3, grad_u: &Mat3, dt: f64) -> Sym3 {
    let l = transpose(grad_u);
    let mut a = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] = dt * l[i][j];
        }
    }
    congruence(&cayley(&a), b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homogeneous_startup_of_shear_is_exact() {
        let law = NeoHookean { modulus: 2.5 };
        // u = (γ̇ y, 0, 0): ∂u_x/∂y = γ̇ → grad_u[1][0].
        let rate = 1.0;
        let mut grad_u = [[0.0; 3]; 3];
        grad_u[1][0] = rate;
        let dt = 0.05;
        let mut b = SYM_IDENTITY;
        for _ in 0..200 {
            b = upper_convected_stretch(&b, &grad_u, dt);
        }
        let gamma = 200.0 * dt;
        let t = law.stress(&b);
        assert!((t[3] - law.modulus * gamma).abs() < 1e-10 * gamma);
        assert!(((t[0] - t[1]) - law.modulus * gamma * gamma).abs() < 1e-9 * gamma * gamma);
        assert!((t[1] - t[2]).abs() < 1e-12);
    }
}
