//! Quadrature on the reference tetrahedron `{ξ ≥ 0, ξ1+ξ2+ξ3 ≤ 1}` (volume 1/6) and
//! the reference triangle `{ξ ≥ 0, ξ1+ξ2 ≤ 1}` (area 1/2).
//!
//! Low degrees use symmetric rules with positive weights: the tetrahedron's
//! 1-point (degree 1), 4-point (degree 2) and Walkington's 14-point (degree 5)
//! rules; the triangle's 1-, 3-, 6- (Dunavant, degree 4) and 7-point (degree 5)
//! rules. Any other degree uses the collapsed (Duffy) tensor product of
//! Gauss–Legendre rules, `ξ1 = u, ξ2 = v(1−u), ξ3 = w(1−u)(1−v)` with Jacobian
//! `(1−u)²(1−v)`, exact for degree `2n − 3` with `n` points per direction.
//! Every rule is tested exact to its degree on all monomials.

/// A quadrature rule: reference points and weights (weights sum to the reference measure).
#[derive(Clone, Debug)]
pub struct Quadrature {
    /// Points in reference coordinates (the unused third coordinate of a
    /// triangle rule is zero).
    pub points: Vec<[f64; 3]>,
    /// Weights.
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly.
    pub degree: usize,
}

impl Quadrature {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the rule has no points.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// A rule on the reference tetrahedron exact for polynomials of `degree`.
    pub fn tetrahedron(degree: usize) -> Quadrature {
        match degree {
            0 | 1 => Quadrature {
                points: vec![[0.25; 3]],
                weights: vec![1.0 / 6.0],
                degree: 1,
            },
            2 => {
                let a = 0.585_410_196_624_968_5;
                let b = 0.138_196_601_125_010_5;
                let points = vec![[b, b, b], [a, b, b], [b, a, b], [b, b, a]];
                Quadrature {
                    points,
                    weights: vec![1.0 / 24.0; 4],
                    degree: 2,
                }
            }
            3..=5 => walkington14(),
            _ => collapsed_tetrahedron(degree),
        }
    }

    /// A rule on the reference triangle exact for polynomials of `degree`.
    pub fn triangle(degree: usize) -> Quadrature {
        let sym3 = |a: f64, w: f64, pts: &mut Vec<[f64; 3]>, ws: &mut Vec<f64>| {
            let b = 1.0 - 2.0 * a;
            for p in [[a, a, 0.0], [b, a, 0.0], [a, b, 0.0]] {
                pts.push(p);
                ws.push(0.5 * w);
            }
        };
        let (mut points, mut weights) = (Vec::new(), Vec::new());
        let degree = match degree {
            0 | 1 => {
                points.push([1.0 / 3.0, 1.0 / 3.0, 0.0]);
                weights.push(0.5);
                1
            }
            2 => {
                sym3(1.0 / 6.0, 1.0 / 3.0, &mut points, &mut weights);
                2
            }
            3 | 4 => {
                sym3(
                    0.445_948_490_915_965,
                    0.223_381_589_678_011,
                    &mut points,
                    &mut weights,
                );
                sym3(
                    0.091_576_213_509_771,
                    0.109_951_743_655_322,
                    &mut points,
                    &mut weights,
                );
                4
            }
            5 => {
                points.push([1.0 / 3.0, 1.0 / 3.0, 0.0]);
                weights.push(0.5 * 0.225);
                sym3(
                    0.470_142_064_105_115,
                    0.132_394_152_788_506,
                    &mut points,
                    &mut weights,
                );
                sym3(
                    0.101_286_507_323_456,
                    0.125_939_180_544_827,
                    &mut points,
                    &mut weights,
                );
                5
            }
            _ => return collapsed_triangle(degree),
        };
        Quadrature {
            points,
            weights,
            degree,
        }
    }
}

/// Walkington's 14-point, degree-5 rule with positive weights.
fn walkington14() -> Quadrature {
    let mut points = Vec::with_capacity(14);
    let mut weights = Vec::with_capacity(14);
    for (a, w) in [
        (0.092_735_250_310_891_2, 0.012_248_840_519_393_66),
        (0.310_885_919_263_300_6, 0.018_781_320_953_002_64),
    ] {
        let b = 1.0 - 3.0 * a;
        for p in [[a, a, a], [b, a, a], [a, b, a], [a, a, b]] {
            points.push(p);
            weights.push(w);
        }
    }
    let (a, w) = (0.045_503_704_125_649_6, 0.007_091_003_462_846_911);
    let b = 0.5 - a;
    for p in [
        [a, a, b],
        [a, b, a],
        [b, a, a],
        [b, b, a],
        [b, a, b],
        [a, b, b],
    ] {
        points.push(p);
        weights.push(w);
    }
    Quadrature {
        points,
        weights,
        degree: 5,
    }
}

/// Gauss–Legendre rule with `n` points on `[0, 1]`.
pub fn gauss_legendre_01(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    for i in 0..n {
        // Initial guess (Tricomi), then Newton on P_n.
        let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, t);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pnm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (t * pn - pnm1) / (t * t - 1.0);
            let dt = pn / dp;
            t -= dt;
            if dt.abs() < 1e-16 {
                break;
            }
        }
        x.push(0.5 * (1.0 - t));
        w.push(1.0 / ((1.0 - t * t) * dp * dp));
    }
    (x, w)
}

fn collapsed_tetrahedron(degree: usize) -> Quadrature {
    let n = degree.div_ceil(2) + 2;
    let (x, w) = gauss_legendre_01(n);
    let mut points = Vec::with_capacity(n * n * n);
    let mut weights = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let (u, v, s) = (x[i], x[j], x[k]);
                points.push([u, v * (1.0 - u), s * (1.0 - u) * (1.0 - v)]);
                weights.push(w[i] * w[j] * w[k] * (1.0 - u) * (1.0 - u) * (1.0 - v));
            }
        }
    }
    Quadrature {
        points,
        weights,
        degree,
    }
}

fn collapsed_triangle(degree: usize) -> Quadrature {
    let n = degree.div_ceil(2) + 1;
    let (x, w) = gauss_legendre_01(n);
    let mut points = Vec::with_capacity(n * n);
    let mut weights = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (x[i], x[j]);
            points.push([u, v * (1.0 - u), 0.0]);
            weights.push(w[i] * w[j] * (1.0 - u));
        }
    }
    Quadrature {
        points,
        weights,
        degree,
    }
}

/// Exact integral of `ξ1^a ξ2^b ξ3^c` over the reference tetrahedron: `a! b! c! / (a+b+c+3)!`.
pub fn tetrahedron_monomial(a: u32, b: u32, c: u32) -> f64 {
    factorial(a) * factorial(b) * factorial(c) / factorial(a + b + c + 3)
}

/// Exact integral of `ξ1^a ξ2^b` over the reference triangle: `a! b! / (a+b+2)!`.
pub fn triangle_monomial(a: u32, b: u32) -> f64 {
    factorial(a) * factorial(b) / factorial(a + b + 2)
}

fn factorial(n: u32) -> f64 {
    (1..=n).map(f64::from).product()
}

/// Largest relative error of a tetrahedron rule over all monomials of total degree ≤ `degree`.
pub fn tetrahedron_exactness_error(q: &Quadrature, degree: u32) -> f64 {
    let mut worst: f64 = 0.0;
    for a in 0..=degree {
        for b in 0..=degree - a {
            for c in 0..=degree - a - b {
                let num: f64 = q
                    .points
                    .iter()
                    .zip(&q.weights)
                    .map(|(p, w)| {
                        w * p[0].powi(a as i32) * p[1].powi(b as i32) * p[2].powi(c as i32)
                    })
                    .sum();
                let exact = tetrahedron_monomial(a, b, c);
                worst = worst.max((num - exact).abs() / exact);
            }
        }
    }
    worst
}

/// Largest relative error of a triangle rule over all monomials of total degree ≤ `degree`.
pub fn triangle_exactness_error(q: &Quadrature, degree: u32) -> f64 {
    let mut worst: f64 = 0.0;
    for a in 0..=degree {
        for b in 0..=degree - a {
            let num: f64 = q
                .points
                .iter()
                .zip(&q.weights)
                .map(|(p, w)| w * p[0].powi(a as i32) * p[1].powi(b as i32))
                .sum();
            let exact = triangle_monomial(a, b);
            worst = worst.max((num - exact).abs() / exact);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_rules_are_exact_to_their_degree() {
        for d in 1..=10 {
            let q = Quadrature::tetrahedron(d);
            assert!(q.degree >= d);
            let e = tetrahedron_exactness_error(&q, q.degree as u32);
            assert!(e < 1e-13, "degree {d}: error {e}");
            assert!(q.weights.iter().all(|&w| w > 0.0));
        }
    }

    #[test]
    fn triangle_rules_are_exact_to_their_degree() {
        for d in 1..=10 {
            let q = Quadrature::triangle(d);
            let e = triangle_exactness_error(&q, q.degree as u32);
            // Dunavant's tabulated abscissae carry 15 digits.
            assert!(e < 1e-12, "degree {d}: error {e}");
        }
    }

    #[test]
    fn rules_are_not_exact_beyond_their_degree() {
        let q = Quadrature::tetrahedron(2);
        assert!(tetrahedron_exactness_error(&q, 3) > 1e-6);
    }
}
