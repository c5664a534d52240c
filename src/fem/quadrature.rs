//! Quadrature rules on the reference triangle and the unit interval.
//!
//! The reference triangle has vertices (0,0), (1,0), (0,1) and area 1/2; the weights
//! below sum to 1/2. Points are (ξ, η). The rules are Dunavant's symmetric rules
//! (degree 2: 3 points, degree 4: 6 points, degree 5: 7 points, degree 6: 12
//! points); on the interval [0, 1], Gauss–Legendre with 2 to 5 points.
//!
//! What needs which: P2 stiffness and the P2–P1 coupling are exact with degree 2 on
//! straight elements and need degree 4 to keep the optimal rate on curved
//! (isoparametric) ones; error norms of manufactured solutions use degree 6.

/// A quadrature rule: points and weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule<const D: usize> {
    /// Quadrature points.
    pub points: Vec<[f64; D]>,
    /// Weights.
    pub weights: Vec<f64>,
}

impl<const D: usize> Rule<D> {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the rule has no points.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }
}

/// Symmetric orbits of barycentric points: (a, a, 1−2a) style triples with a weight
/// (weights normalised to sum 1 over the triangle, scaled to area 1/2 at the end).
fn from_orbits(centroid: Option<f64>, orbits3: &[(f64, f64)], orbits6: &[(f64, f64, f64)]) -> Rule<2> {
    let mut points = Vec::new();
    let mut weights = Vec::new();
    if let Some(w) = centroid {
        points.push([1.0 / 3.0, 1.0 / 3.0]);
        weights.push(0.5 * w);
    }
    for &(a, w) in orbits3 {
        let b = 1.0 - 2.0 * a;
        for p in [[a, a], [b, a], [a, b]] {
            points.push(p);
            weights.push(0.5 * w);
        }
    }
    for &(a, b, w) in orbits6 {
        let c = 1.0 - a - b;
        for p in [[a, b], [b, a], [b, c], [c, b], [a, c], [c, a]] {
            points.push(p);
            weights.push(0.5 * w);
        }
    }
    Rule { points, weights }
}

/// A rule on the reference triangle exact for polynomials of degree `degree` (≤ 6).
pub fn triangle(degree: usize) -> Rule<2> {
    match degree {
        0 | 1 => from_orbits(Some(1.0), &[], &[]),
        2 => from_orbits(None, &[(1.0 / 6.0, 1.0 / 3.0)], &[]),
        3 | 4 => from_orbits(
            None,
            &[
                (0.445_948_490_915_965, 0.223_381_589_678_011),
                (0.091_576_213_509_771, 0.109_951_743_655_322),
            ],
            &[],
        ),
        5 => from_orbits(
            Some(0.225),
            &[
                (0.470_142_064_105_115, 0.132_394_152_788_506),
                (0.101_286_507_323_456, 0.125_939_180_544_827),
            ],
            &[],
        ),
        _ => {
            assert!(
                degree <= 6,
                "triangle rules are tabulated up to degree 6, asked for {degree}"
            );
            from_orbits(
                None,
                &[
                    (0.249_286_745_170_910, 0.116_786_275_726_379),
                    (0.063_089_014_491_502, 0.050_844_906_370_207),
                ],
                &[(0.053_145_049_844_817, 0.310_352_451_033_784, 0.082_851_075_618_374)],
            )
        }
    }
}

/// Gauss–Legendre rule with `n` points (2 ≤ n ≤ 5) on [0, 1], exact to degree 2n − 1.
pub fn interval(n: usize) -> Rule<1> {
    let (x, w): (&[f64], &[f64]) = match n {
        0..=2 => (&[-0.577_350_269_189_625_8, 0.577_350_269_189_625_8], &[1.0, 1.0]),
        3 => (
            &[-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4],
            &[5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
        ),
        4 => (
            &[
                -0.861_136_311_594_052_6,
                -0.339_981_043_584_856_3,
                0.339_981_043_584_856_3,
                0.861_136_311_594_052_6,
            ],
            &[
                0.347_854_845_137_453_9,
                0.652_145_154_862_546_1,
                0.652_145_154_862_546_1,
                0.347_854_845_137_453_9,
            ],
        ),
        _ => (
            &[
                -0.906_179_845_938_664,
                -0.538_469_310_105_683,
                0.0,
                0.538_469_310_105_683,
                0.906_179_845_938_664,
            ],
            &[
                0.236_926_885_056_189_1,
                0.478_628_670_499_366_5,
                0.568_888_888_888_888_9,
                0.478_628_670_499_366_5,
                0.236_926_885_056_189_1,
            ],
        ),
    };
    Rule {
        points: x.iter().map(|&t| [0.5 * (t + 1.0)]).collect(),
        weights: w.iter().map(|&v| 0.5 * v).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ ξ^p η^q over the reference triangle = p! q! / (p + q + 2)!.
    fn exact(p: u32, q: u32) -> f64 {
        let f = |n: u32| (1..=n).map(f64::from).product::<f64>();
        f(p) * f(q) / f(p + q + 2)
    }

    #[test]
    fn triangle_rules_integrate_their_degree_exactly() {
        for degree in [1, 2, 4, 5, 6] {
            let rule = triangle(degree);
            for p in 0..=degree as u32 {
                for q in 0..=(degree as u32 - p) {
                    let s: f64 = rule
                        .points
                        .iter()
                        .zip(&rule.weights)
                        .map(|(x, w)| w * x[0].powi(p as i32) * x[1].powi(q as i32))
                        .sum();
                    assert!(
                        (s - exact(p, q)).abs() < 1e-14,
                        "degree {degree}, x^{p} y^{q}: {s} vs {}",
                        exact(p, q)
                    );
                }
            }
            // and not one degree more, for the rules that are not exact beyond (sanity of the test)
            if degree == 2 {
                let s: f64 = rule
                    .points
                    .iter()
                    .zip(&rule.weights)
                    .map(|(x, w)| w * x[0].powi(4))
                    .sum();
                assert!((s - exact(4, 0)).abs() > 1e-6);
            }
        }
    }

    #[test]
    fn interval_rules_integrate_degree_2n_minus_1() {
        for n in 2..=5 {
            let rule = interval(n);
            for p in 0..(2 * n) as i32 {
                let s: f64 = rule
                    .points
                    .iter()
                    .zip(&rule.weights)
                    .map(|(x, w)| w * x[0].powi(p))
                    .sum();
                assert!((s - 1.0 / f64::from(p + 1)).abs() < 1e-14, "n = {n}, p = {p}");
            }
        }
    }
}
