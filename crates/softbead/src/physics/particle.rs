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

use crate::tensor::{cayley, congruence, sym_det, transpose, Mat3, Sym3, SYM_IDENTITY};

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

/// The particle's stretch of a step: [`upper_convected_stretch`] scaled back to
/// `det B = 1`, i.e. the congruence with the isochoric part `det(F)^(−1/3) F` of `F`
/// when `det B = 1` before. The particle is incompressible, but the discrete `G` is
/// not traceless pointwise, and the Cayley transform keeps `det F = 1` only where
/// `tr L = 0` and `det L = 0` (`det(I + A) − det(I − A) = 2 tr A + 2 det A`): without
/// the scaling `det B` drifts, by about 1e-5 over two strain units on a coarse mesh
/// (THEORY.md §4.4).
#[inline]
pub fn isochoric_stretch(b: &Sym3, grad_u: &Mat3, dt: f64) -> Sym3 {
    let s = upper_convected_stretch(b, grad_u, dt);
    let scale = sym_det(&s).cbrt().recip();
    s.map(|v| v * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_isochoric_stretch_keeps_det_b_one_for_any_gradient() {
        // Neither traceless nor of zero determinant (strain 1: B of order 10, whose
        // determinant is computed to about 1e-14).
        let grad_u = [[0.3, 1.0, -0.2], [0.1, -0.1, 0.4], [0.5, 0.2, 0.05]];
        let mut b = SYM_IDENTITY;
        for _ in 0..20 {
            b = isochoric_stretch(&b, &grad_u, 0.05);
        }
        assert!((sym_det(&b) - 1.0).abs() < 1e-13, "{}", sym_det(&b));
        let plain = (0..20).fold(SYM_IDENTITY, |b, _| {
            upper_convected_stretch(&b, &grad_u, 0.05)
        });
        assert!((sym_det(&plain) - 1.0).abs() > 1e-3);
        // Simple shear: the same as the plain congruence (det F = 1 there).
        let mut shear = [[0.0; 3]; 3];
        shear[1][0] = 1.0;
        let (a, b) = (
            isochoric_stretch(&SYM_IDENTITY, &shear, 0.05),
            upper_convected_stretch(&SYM_IDENTITY, &shear, 0.05),
        );
        for k in 0..6 {
            assert!((a[k] - b[k]).abs() < 1e-15);
        }
    }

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
