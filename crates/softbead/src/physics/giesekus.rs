//! The viscoelastic liquid: Giesekus (Oldroyd-B for `α = 0`, UCM without solvent)
//! in the log-conformation representation.
//!
//! Extra stress `T = 2μ_m D + τ`, `τ = G_m (C − I)`, with the conformation `C`
//! obeying
//!
//! ```text
//!   λ C^∇ + (C − I) + α (C − I)² = 0,     C^∇ = Ċ − L C − C Lᵀ,   L = (∇u)ᵀ,
//! ```
//!
//! (`Ċ` the material derivative). In the config's units (docs/THEORY.md §2.1) `λ = Wi`,
//! `μ_m` = solvent fraction and `G_m = (1 − solvent fraction)/Wi`, so the
//! zero-shear viscosity `μ_m + G_m λ` is 1.
//!
//! **Log-conformation** (Fattal & Kupferman, J. Non-Newt. Fluid Mech. 123, 2004):
//! the field stored and transported is `Ψ = ln C`, so `C = e^Ψ` is symmetric
//! positive definite whatever the discretisation does to `Ψ`. With
//! `C = R diag(c₁, c₂, c₃) Rᵀ` and `M = Rᵀ L R`, the velocity gradient splits as
//! `L = Ω + B + N C⁻¹`: `B = R diag(mᵢᵢ) Rᵀ` (extension along the principal axes),
//! `Ω` antisymmetric (rotation of the axes), `N` antisymmetric (no effect on `C`),
//! and
//!
//! ```text
//!   Ψ̇ = Ω Ψ − Ψ Ω + 2B + (1/λ) e^{−Ψ} P(e^Ψ),    P(C) = −(C − I) − α (C − I)².
//! ```
//!
//! In the eigenbasis the right-hand side is the symmetric matrix with diagonal
//! `2mᵢᵢ − (1/λ)(1 − 1/cᵢ)(1 + α(cᵢ − 1))` and off-diagonal
//! `ωᵢⱼ(ψⱼ − ψᵢ) = mᵢⱼ φ(−d) + mⱼᵢ φ(d)`, `d = ψⱼ − ψᵢ`, `φ(d) = d/(eᵈ − 1)`. This
//! form is the Fattal–Kupferman rotation term with its `1/(cⱼ − cᵢ)` singularity
//! removed: it is smooth through repeated eigenvalues (at `C = I` it is `2D`) and
//! never overflows.
//!
//! The time step integrates this local equation over a step with `L` held
//! constant by the classical Runge–Kutta method, in enough sub-steps that
//! `Δt_sub` times the local rate stays below 1/2 ([`log_conformation_step`]).
//! Any one-step method leaves the fixed points of an autonomous equation where
//! they are, so a steady homogeneous flow has exactly the closed-form stress at
//! any `Δt`; the start-up is accurate to `O(Δt⁴)`.

use crate::tensor::spectral::{sym_eigen, sym_exp, SymEigen};
use crate::tensor::{transpose, Mat3, Sym3, SYM_IDENTITY};

/// The liquid's constitutive parameters, in units of `η_m` and `1/γ̇`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Giesekus {
    /// Relaxation time `λ_m` (= Wi), > 0.
    pub relaxation_time: f64,
    /// Mobility `α` in [0, 1) (0: Oldroyd-B or UCM).
    pub mobility: f64,
    /// Solvent viscosity `μ_m` in [0, 1) (0: UCM or pure Giesekus).
    pub solvent_viscosity: f64,
}

impl Giesekus {
    /// The law for `Wi`, `α` and the solvent fraction `μ_m/η_m` (with `η_m = 1`).
    pub fn new(weissenberg: f64, mobility: f64, solvent_fraction: f64) -> Self {
        assert!(weissenberg > 0.0, "a viscoelastic liquid needs Wi > 0");
        assert!((0.0..1.0).contains(&mobility), "mobility in [0, 1)");
        assert!(
            (0.0..1.0).contains(&solvent_fraction),
            "solvent fraction in [0, 1)"
        );
        Giesekus {
            relaxation_time: weissenberg,
            mobility,
            solvent_viscosity: solvent_fraction,
        }
    }

    /// Polymer modulus `G_m = (1 − μ_m)/λ`.
    pub fn modulus(&self) -> f64 {
        (1.0 - self.solvent_viscosity) / self.relaxation_time
    }

    /// Polymer viscosity `η_p = G_m λ`.
    pub fn polymer_viscosity(&self) -> f64 {
        1.0 - self.solvent_viscosity
    }

    /// Polymer stress `τ = G_m (e^Ψ − I)` from the log-conformation.
    pub fn stress_from_log(&self, psi: &Sym3) -> Sym3 {
        let c = sym_exp(psi);
        let g = self.modulus();
        std::array::from_fn(|k| g * (c[k] - SYM_IDENTITY[k]))
    }

    /// The relaxation term of the `Ψ` equation on one principal axis,
    /// `(1/λ) P(c)/c` with `c = e^ψ`.
    #[inline]
    fn relaxation(&self, psi: f64) -> f64 {
        let c = psi.exp();
        -(1.0 - 1.0 / c) * (1.0 + self.mobility * (c - 1.0)) / self.relaxation_time
    }

    /// `dΨ/dt` for the velocity gradient `l = L = (∇u)ᵀ`, given the
    /// eigen-decomposition of `Ψ`.
    fn rate(&self, e: &SymEigen, l: &Mat3) -> Sym3 {
        let m = e.to_eigenbasis(l);
        let psi = e.values;
        let mut p = [[0.0; 3]; 3];
        for i in 0..3 {
            p[i][i] = 2.0 * m[i][i] + self.relaxation(psi[i]);
        }
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let d = psi[j] - psi[i];
            let v = m[i][j] * phi(-d) + m[j][i] * phi(d);
            p[i][j] = v;
            p[j][i] = v;
        }
        e.to_lab(&p)
    }

    /// A bound of the local rate (the RK4 sub-step is chosen from it).
    fn stiffness(&self, e: &SymEigen, l: &Mat3) -> f64 {
        let lmax = l.iter().flatten().fold(0.0f64, |a, &v| a.max(v.abs()));
        let (lo, hi) = e
            .values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let spread = (hi - lo).abs();
        3.0 * lmax * (1.0 + spread)
            + ((-lo).exp() + self.mobility * hi.exp() + 1.0) / self.relaxation_time
    }
}

/// `φ(d) = d/(eᵈ − 1)`, with `φ(0) = 1` (a series below 1e-5).
#[inline]
fn phi(d: f64) -> f64 {
    if d.abs() < 1e-5 {
        1.0 - 0.5 * d + d * d / 12.0
    } else {
        d / d.exp_m1()
    }
}

/// Most RK4 sub-steps per step (a bound against runaway rates; a step that
/// would need more is not resolved and the caller's checks catch the result).
pub const MAX_SUBSTEPS: usize = 10_000;

/// Integrates `dΨ/dt` (module doc) over `dt` with the velocity gradient
/// `grad_u` (`grad_u[i][j] = ∂u_j/∂x_i`) held constant: classical RK4 in
/// `n` equal sub-steps, `n` the smallest with `n ≥ 2 dt·κ`, `κ` a bound of the
/// local rate at the start. Returns the new `Ψ` and the number of sub-steps.
pub fn log_conformation_step(law: &Giesekus, psi: &Sym3, grad_u: &Mat3, dt: f64) -> (Sym3, usize) {
    let l = transpose(grad_u);
    let e0 = sym_eigen(psi);
    let kappa = law.stiffness(&e0, &l);
    let n = ((2.0 * dt * kappa).ceil() as usize).clamp(1, MAX_SUBSTEPS);
    let h = dt / n as f64;
    let mut y = *psi;
    let mut first = Some(e0);
    let axpy = |y: &Sym3, a: f64, k: &Sym3| -> Sym3 { std::array::from_fn(|m| y[m] + a * k[m]) };
    for _ in 0..n {
        let e = first.take().unwrap_or_else(|| sym_eigen(&y));
        let k1 = law.rate(&e, &l);
        let k2 = law.rate(&sym_eigen(&axpy(&y, 0.5 * h, &k1)), &l);
        let k3 = law.rate(&sym_eigen(&axpy(&y, 0.5 * h, &k2)), &l);
        let k4 = law.rate(&sym_eigen(&axpy(&y, h, &k3)), &l);
        y = std::array::from_fn(|m| y[m] + h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m]));
    }
    (y, n)
}

/// Steady simple shear of the polymer part in closed form (Bird, Armstrong &
/// Hassager; docs/THEORY.md §2.5): `(η/η_p, Ψ1/(η_p λ), Ψ2/(η_p λ))` at `Wi = λγ̇`.
pub fn steady_shear_closed_form(mobility: f64, weissenberg: f64) -> [f64; 3] {
    let (a, wi) = (mobility, weissenberg);
    if a == 0.0 {
        // Oldroyd-B / UCM: η = η_p, Ψ1 = 2η_p λ, Ψ2 = 0.
        return [1.0, 2.0, 0.0];
    }
    let s = 16.0 * a * (1.0 - a) * wi * wi;
    let chi = ((((1.0 + s).sqrt() - 1.0) / (0.5 * s)).max(0.0)).sqrt();
    let f = (1.0 - chi) / (1.0 + (1.0 - 2.0 * a) * chi);
    [
        (1.0 - f) * (1.0 - f) / (1.0 + (1.0 - 2.0 * a) * f),
        2.0 * f * (1.0 - a * f) / (a * wi * wi * (1.0 - f)),
        -f / (wi * wi),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::spectral::sym_log;

    #[test]
    fn closed_form_matches_the_design_example() {
        let [eta, psi1, psi2] = steady_shear_closed_form(0.2, 1.0);
        assert!((eta - 0.7392871).abs() < 5e-8, "{eta}");
        assert!((psi1 - 1.2306939).abs() < 5e-8, "{psi1}");
        assert!((psi2 + 0.1118094).abs() < 5e-8, "{psi2}");
    }

    /// `dΨ/dt` agrees with `d/dt ln C` for `Ċ = LC + CLᵀ + P(C)/λ` by finite
    /// differences, including at `C = I` (repeated eigenvalues).
    #[test]
    fn log_rate_is_the_derivative_of_the_log_of_the_conformation_rate() {
        let law = Giesekus::new(0.7, 0.3, 0.2);
        let l = [[0.1, 0.9, -0.2], [0.3, -0.4, 0.5], [-0.6, 0.2, 0.3]];
        for c in [
            [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            [2.0, 0.7, 1.3, 0.4, -0.2, 0.1],
            [5.0, 0.3, 1.0, 1.1, 0.0, 0.0],
        ] {
            let cm = crate::tensor::sym_to_mat(&c);
            let lc = crate::tensor::mat_mul(&l, &cm);
            let mut cdot = [[0.0; 3]; 3];
            let cmi = [
                [cm[0][0] - 1.0, cm[0][1], cm[0][2]],
                [cm[1][0], cm[1][1] - 1.0, cm[1][2]],
                [cm[2][0], cm[2][1], cm[2][2] - 1.0],
            ];
            let sq = crate::tensor::mat_mul(&cmi, &cmi);
            for i in 0..3 {
                for j in 0..3 {
                    cdot[i][j] = lc[i][j] + lc[j][i]
                        - (cmi[i][j] + law.mobility * sq[i][j]) / law.relaxation_time;
                }
            }
            let cdot = crate::tensor::mat_to_sym(&cdot);
            let eps = 1e-6;
            let plus = sym_log(&std::array::from_fn(|k| c[k] + eps * cdot[k]));
            let minus = sym_log(&std::array::from_fn(|k| c[k] - eps * cdot[k]));
            let fd: Sym3 = std::array::from_fn(|k| (plus[k] - minus[k]) / (2.0 * eps));
            let rate = law.rate(&sym_eigen(&sym_log(&c)), &l);
            for k in 0..6 {
                assert!(
                    (rate[k] - fd[k]).abs() < 1e-7,
                    "C = {c:?}: {rate:?} vs {fd:?}"
                );
            }
        }
    }

    /// The RK4 step holds the closed-form steady state of simple shear fixed.
    #[test]
    fn steady_shear_is_a_fixed_point() {
        let (a, wi) = (0.2, 1.0);
        let law = Giesekus::new(wi, a, 0.0);
        let mut grad_u = [[0.0; 3]; 3];
        grad_u[1][0] = 1.0;
        let mut psi = [0.0; 6];
        for _ in 0..2000 {
            psi = log_conformation_step(&law, &psi, &grad_u, 0.05).0;
        }
        let tau = law.stress_from_log(&psi);
        let eta_p = law.polymer_viscosity();
        let [eta, psi1, psi2] = steady_shear_closed_form(a, wi);
        assert!((tau[3] / eta_p - eta).abs() < 1e-9);
        assert!(((tau[0] - tau[1]) / (eta_p * wi) - psi1).abs() < 1e-9);
        assert!(((tau[1] - tau[2]) / (eta_p * wi) - psi2).abs() < 1e-9);
    }
}
