//! The initial bubbles of a disordered foam: sizes drawn from a distribution, placed in a
//! doubly periodic parallelogram cell by random sequential addition, and the statistics of
//! a size distribution.
//!
//! # The cell
//!
//! The cell is spanned by the lattice vectors `L1 = a (1, 0)` and `L2 = a ρ (cos θ, sin θ)`
//! (aspect ρ = |L2|/|L1|, angle θ between them). Its area `ρ a² sin θ` is set by the
//! gas fraction φ asked for: with bubble radii `r_i`,
//!
//! ```text
//! φ = Σ π r_i² / |cell|,    so    a = √( Σ π r_i² / (φ ρ sin θ) ).
//! ```
//!
//! A bubble may cross the sides of the cell: the foam is the cell repeated over the lattice,
//! and every distance between bubbles is the distance between the nearest of their images.
//!
//! # Random sequential addition
//!
//! The bubbles are placed largest first. For each, trial centres are drawn uniformly over
//! the cell (`u1 L1 + u2 L2`, u uniform on [0, 1)²) until one keeps a film of at least
//! `min_film` to every bubble placed before, and to its own images:
//!
//! ```text
//! |c_i − c_j − k1 L1 − k2 L2| ≥ r_i + r_j + min_film   for all placed j and all (k1, k2),
//! ```
//!
//! After `attempts` failed trials for one bubble the packing is refused, naming the gas
//! fraction (RSA jams near φ ≈ 0.55 for equal discs with no film; a film lowers that); so
//! is a packing that has used up [`PACKING_TESTS`] overlap tests in all (some fifteen seconds here),
//! so that `check` of a hopeless foam answers instead of hanging. The
//! nearest image is found by reducing the difference to the cell in lattice coordinates and
//! then looking at the 5 × 5 images around it, which holds every nearest image for the cells
//! allowed (θ in [60°, 120°], ρ in [1/2, 2]; the tests check it against 9 × 9).
//!
//! # Reproducibility
//!
//! Every random number comes from one ChaCha8 stream seeded by `seed` (`rand`'s `ChaCha8Rng`,
//! from `chacha20`, whose output for a seed is fixed across releases; the log-normal radii go through
//! `rand_distr` as pinned in `Cargo.lock`), drawn in a fixed order: the radii first, then
//! the trial centres. The same specification and seed give the same foam, bit for bit.

use crate::geom::Point;
use crate::physics::params::{ParamError, require};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, LogNormal};
use std::f64::consts::PI;

/// The distribution of the initial bubble radii.
#[derive(Debug, Clone, PartialEq)]
pub enum SizeDistribution {
    /// Every bubble of this radius.
    Monodisperse {
        /// The radius.
        radius: f64,
    },
    /// Given radii in given number fractions (summing to 1); the counts are `n f_i`
    /// rounded by largest remainder, so they add up to n.
    Fractions {
        /// The radii.
        radii: Vec<f64>,
        /// The number fraction of each radius.
        fractions: Vec<f64>,
    },
    /// Log-normal radii of this mean and coefficient of variation (std/mean).
    LogNormal {
        /// Mean radius.
        mean: f64,
        /// Coefficient of variation of the radius, std/mean.
        cv: f64,
    },
    /// Exactly these radii (a list from a file); the number of bubbles is their number.
    Given(Vec<f64>),
}

/// What to pack.
#[derive(Debug, Clone, PartialEq)]
pub struct PackingSpec {
    /// Number of bubbles (ignored for [`SizeDistribution::Given`]).
    pub bubbles: usize,
    /// Their radii.
    pub sizes: SizeDistribution,
    /// Area fraction of gas in the cell, φ.
    pub gas_fraction: f64,
    /// Smallest film between two bubble surfaces, images included.
    pub min_film: f64,
    /// Angle θ between the lattice vectors, radians, in [π/3, 2π/3].
    pub angle: f64,
    /// Aspect ρ = |L2|/|L1|, in [1/2, 2].
    pub aspect: f64,
    /// Seed of the random stream.
    pub seed: u64,
    /// Trial centres per bubble before the packing is refused.
    pub attempts: usize,
}

/// A packed foam: the cell and its bubbles (largest first).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Packing {
    /// The lattice vectors L1, L2.
    pub lattice: [Point; 2],
    /// Bubble centres, in the cell.
    pub centres: Vec<Point>,
    /// Bubble radii, in the order of `centres`.
    pub radii: Vec<f64>,
}

impl Packing {
    /// The area of the cell, |L1 × L2|.
    pub fn cell_area(&self) -> f64 {
        let [l1, l2] = self.lattice;
        (l1[0] * l2[1] - l1[1] * l2[0]).abs()
    }

    /// The gas (area) fraction of the cell.
    pub fn gas_fraction(&self) -> f64 {
        self.radii.iter().map(|r| PI * r * r).sum::<f64>() / self.cell_area()
    }

    /// The distance between the centres of bubbles `i` and `j` through their nearest
    /// images (for i = j: the distance to the nearest image of itself, the shortest
    /// lattice vector).
    pub fn centre_distance(&self, i: usize, j: usize) -> f64 {
        nearest_image(self.lattice, self.centres[i], self.centres[j], i == j)
    }

    /// The thinnest film between two bubbles (or a bubble and its own image).
    pub fn min_film(&self) -> f64 {
        let n = self.radii.len();
        let mut film = f64::INFINITY;
        for i in 0..n {
            for j in i..n {
                film = film.min(self.centre_distance(i, j) - self.radii[i] - self.radii[j]);
            }
        }
        film
    }
}

/// The distance from `a` to the nearest image of `b` (excluding `b` itself when `self_image`).
fn nearest_image(lattice: [Point; 2], a: Point, b: Point, self_image: bool) -> f64 {
    let [l1, l2] = lattice;
    let det = l1[0] * l2[1] - l1[1] * l2[0];
    let d = [a[0] - b[0], a[1] - b[1]];
    // Lattice coordinates of d, reduced to [−1/2, 1/2].
    let s1 = ((d[0] * l2[1] - d[1] * l2[0]) / det).round();
    let s2 = ((l1[0] * d[1] - l1[1] * d[0]) / det).round();
    let mut best = f64::INFINITY;
    for k1 in -2..=2 {
        for k2 in -2..=2 {
            let (m1, m2) = (s1 + k1 as f64, s2 + k2 as f64);
            if self_image && m1 == 0.0 && m2 == 0.0 {
                continue;
            }
            let e = [d[0] - m1 * l1[0] - m2 * l2[0], d[1] - m1 * l1[1] - m2 * l2[1]];
            best = best.min(e[0].hypot(e[1]));
        }
    }
    best
}

fn positive(field: &str, x: f64) -> Result<(), ParamError> {
    require(field, x, x > 0.0 && x.is_finite(), "a finite number > 0")
}

/// The most overlap tests (a trial centre against a placed bubble) a packing may take:
/// some fifteen seconds on the 2-core machine of docs/benchmarks.md, where a test (the
/// lattice reduction and 5 × 5 images of the nearest image) costs about 100 ns. A
/// packing of 4096 bubbles at gas fraction 0.4 takes a fraction of it; random
/// sequential addition that has not finished by then is jammed or nearly so, and is
/// refused.
pub const PACKING_TESTS: u64 = 150_000_000;

impl PackingSpec {
    /// Check every field; errors name it (`prefix.field`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |n: &str| format!("{prefix}.{n}");
        if !matches!(self.sizes, SizeDistribution::Given(_)) && !(1..=100_000).contains(&self.bubbles) {
            return Err(ParamError::new(
                f("bubbles"),
                self.bubbles,
                "an integer from 1 to 100000",
            ));
        }
        match &self.sizes {
            SizeDistribution::Monodisperse { radius } => positive(&f("radius"), *radius)?,
            SizeDistribution::Fractions { radii, fractions } => {
                if radii.is_empty() || radii.len() != fractions.len() {
                    return Err(ParamError::new(
                        f("fractions"),
                        format!("{} fractions for {} radii", fractions.len(), radii.len()),
                        "one fraction per radius, at least one",
                    ));
                }
                for (i, (&r, &x)) in radii.iter().zip(fractions).enumerate() {
                    positive(&format!("{prefix}.radii[{i}]"), r)?;
                    require(
                        &format!("{prefix}.fractions[{i}]"),
                        x,
                        (0.0..=1.0).contains(&x),
                        "a fraction in [0, 1]",
                    )?;
                }
                let sum: f64 = fractions.iter().sum();
                require(
                    &f("fractions"),
                    sum,
                    (sum - 1.0).abs() <= 1e-9,
                    "fractions summing to 1",
                )?;
            }
            SizeDistribution::LogNormal { mean, cv } => {
                positive(&f("mean"), *mean)?;
                require(
                    &f("cv"),
                    *cv,
                    (0.0..=2.0).contains(cv),
                    "a coefficient of variation in [0, 2]",
                )?;
            }
            SizeDistribution::Given(radii) => {
                if radii.is_empty() || radii.len() > 100_000 {
                    return Err(ParamError::new(f("radii"), radii.len(), "from 1 to 100000 radii"));
                }
                for (i, &r) in radii.iter().enumerate() {
                    positive(&format!("{prefix}.radii[{i}]"), r)?;
                }
            }
        }
        require(
            &f("gas_fraction"),
            self.gas_fraction,
            self.gas_fraction > 0.0 && self.gas_fraction < 0.9,
            "a gas fraction in (0, 0.9)",
        )?;
        require(
            &f("min_film"),
            self.min_film,
            self.min_film >= 0.0 && self.min_film.is_finite(),
            "a finite film thickness >= 0",
        )?;
        require(
            &f("angle"),
            self.angle,
            (PI / 3.0 - 1e-12..=2.0 * PI / 3.0 + 1e-12).contains(&self.angle),
            "an angle in [60°, 120°] (in radians, [π/3, 2π/3])",
        )?;
        require(
            &f("aspect"),
            self.aspect,
            (0.5..=2.0).contains(&self.aspect),
            "an aspect in [0.5, 2]",
        )?;
        if self.attempts == 0 || self.attempts > 100_000_000 {
            return Err(ParamError::new(
                f("attempts"),
                self.attempts,
                "an integer from 1 to 1e8",
            ));
        }
        Ok(())
    }

    /// The radii of the bubbles, in the order drawn (the first draws of the stream).
    fn radii(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let n = self.bubbles;
        match &self.sizes {
            SizeDistribution::Monodisperse { radius } => vec![*radius; n],
            SizeDistribution::Fractions { radii, fractions } => {
                let counts = largest_remainder(n, fractions);
                radii
                    .iter()
                    .zip(counts)
                    .flat_map(|(&r, k)| std::iter::repeat_n(r, k))
                    .collect()
            }
            SizeDistribution::LogNormal { mean, cv } => {
                // from_mean_cv accepts mean > 0, cv ≥ 0 (checked by validate).
                let d = LogNormal::from_mean_cv(*mean, *cv).expect("validated log-normal parameters");
                (0..n).map(|_| d.sample(rng)).collect()
            }
            SizeDistribution::Given(radii) => radii.clone(),
        }
    }

    /// Pack the foam (see the [module documentation](self)), within [`PACKING_TESTS`].
    pub fn pack(&self, prefix: &str) -> Result<Packing, ParamError> {
        self.pack_within(prefix, PACKING_TESTS)
    }

    /// [`PackingSpec::pack`] with at most `budget` overlap tests.
    fn pack_within(&self, prefix: &str, budget: u64) -> Result<Packing, ParamError> {
        self.validate(prefix)?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut radii = self.radii(&mut rng);
        radii.sort_by(|a, b| b.total_cmp(a));
        let gas: f64 = radii.iter().map(|r| PI * r * r).sum();
        let a = (gas / (self.gas_fraction * self.aspect * self.angle.sin())).sqrt();
        let lattice = [
            [a, 0.0],
            [a * self.aspect * self.angle.cos(), a * self.aspect * self.angle.sin()],
        ];
        // A bubble must not touch its own images.
        let shortest = nearest_image(lattice, [0.0; 2], [0.0; 2], true);
        if 2.0 * radii[0] + self.min_film > shortest {
            return Err(ParamError::new(
                format!("{prefix}.gas_fraction"),
                self.gas_fraction,
                format!(
                    "a cell large enough for its largest bubble (radius {}) and the film: the cell's shortest lattice \
                     vector is {shortest:.4}; lower the gas fraction or add bubbles",
                    radii[0]
                ),
            ));
        }
        let mut centres: Vec<Point> = Vec::with_capacity(radii.len());
        // Overlap tests so far: bounded, so that a packing that cannot succeed (or would
        // take hours) is refused in seconds rather than hanging `check` or a run.
        let mut tests: u64 = 0;
        for (i, &r) in radii.iter().enumerate() {
            let mut placed = None;
            for _ in 0..self.attempts {
                tests += centres.len() as u64;
                if tests > budget {
                    return Err(ParamError::new(
                        format!("{prefix}.gas_fraction"),
                        self.gas_fraction,
                        format!(
                            "a packing random sequential addition finds within {budget:e} overlap tests: it \
                             had placed {i} of {} bubbles (min_film = {}, attempts = {}); lower the gas fraction, \
                             the film or the number of bubbles",
                            radii.len(),
                            self.min_film,
                            self.attempts
                        ),
                    ));
                }
                let (u1, u2): (f64, f64) = (rng.random(), rng.random());
                let c = [
                    u1 * lattice[0][0] + u2 * lattice[1][0],
                    u1 * lattice[0][1] + u2 * lattice[1][1],
                ];
                let free = centres
                    .iter()
                    .zip(&radii)
                    .all(|(&q, &s)| nearest_image(lattice, c, q, false) >= r + s + self.min_film);
                if free {
                    placed = Some(c);
                    break;
                }
            }
            match placed {
                Some(c) => centres.push(c),
                None => {
                    return Err(ParamError::new(
                        format!("{prefix}.gas_fraction"),
                        self.gas_fraction,
                        format!(
                            "a gas fraction random sequential addition reaches with min_film = {}: bubble {} of {} \
                             (radius {r}) found no place in {} trials; lower the gas fraction or the film, or raise \
                             attempts",
                            self.min_film,
                            i + 1,
                            radii.len(),
                            self.attempts
                        ),
                    ));
                }
            }
        }
        Ok(Packing {
            lattice,
            centres,
            radii,
        })
    }
}

/// Integer counts `k_i` with `Σ k_i = n`, closest to `n f_i`: the floors, then one more for
/// the largest remainders (ties to the lower index).
fn largest_remainder(n: usize, fractions: &[f64]) -> Vec<usize> {
    let exact: Vec<f64> = fractions.iter().map(|f| f * n as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
    let short = n.saturating_sub(counts.iter().sum());
    let mut order: Vec<usize> = (0..fractions.len()).collect();
    order.sort_by(|&i, &j| {
        (exact[j] - exact[j].floor())
            .total_cmp(&(exact[i] - exact[i].floor()))
            .then(i.cmp(&j))
    });
    for &i in order.iter().cycle().take(short) {
        counts[i] += 1;
    }
    counts
}

/// Statistics of a size distribution (of radii, or of areas: whatever is given).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeStatistics {
    /// Number of sizes.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Polydispersity: the (population) standard deviation over the mean.
    pub polydispersity: f64,
    /// Skewness, the third standardised moment (0 when all sizes are equal).
    pub skewness: f64,
    /// Largest over smallest.
    pub max_over_min: f64,
}

impl SizeStatistics {
    /// The statistics of `sizes` (`None` if empty).
    pub fn of(sizes: &[f64]) -> Option<Self> {
        if sizes.is_empty() {
            return None;
        }
        let n = sizes.len() as f64;
        let mean = sizes.iter().sum::<f64>() / n;
        let m2 = sizes.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
        let m3 = sizes.iter().map(|s| (s - mean).powi(3)).sum::<f64>() / n;
        let std = m2.sqrt();
        let (lo, hi) = sizes.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
        Some(Self {
            count: sizes.len(),
            mean,
            polydispersity: std / mean,
            skewness: if m2 > 0.0 { m3 / m2.powf(1.5) } else { 0.0 },
            max_over_min: hi / lo,
        })
    }
}

impl Packing {
    /// A periodic patch of the bidisperse hex lattice of `cell` (paper Fig. 1): `copies[0] ×
    /// copies[1]` of its primitive cell, in the hex model's own frame, with no symmetry
    /// imposed — what the foam model runs to cross-check the hex cell.
    ///
    /// The sites are the triangular lattice of spacing d, `i a1 + j a2` with `a1 = d (1, 0)`
    /// and `a2 = d (1/2, √3/2)`; bubble 1 (the less frequent) sits on the sites with
    /// `i − j ≡ 0 (mod 3)` (O1 = 0), bubble 2 on the others (O2 = a1). The primitive cell
    /// of that pattern is spanned by `L1 = a1 + a2` and `L2 = 2 a2 − a1` (length √3 d, at 60°)
    /// and holds bubble 1 at 0 and bubble 2 at a1 and a2: its area `(3√3/2) d²` is twelve of
    /// the hex model's triangles, and it holds one bubble 1 and two bubbles 2, as twelve
    /// triangles hold 12 · 1/12 and 12 · 1/6 of them. Bubbles are listed largest first
    /// (bubble 2 before bubble 1 for 2L:1S), each copy in the order of its sites.
    pub fn hex_lattice(cell: &crate::physics::geometry::HexCell, copies: [usize; 2]) -> Result<Packing, ParamError> {
        cell.validate("bubbles")?;
        for (k, c) in copies.iter().enumerate() {
            if !(1..=64).contains(c) {
                return Err(ParamError::new(
                    format!("bubbles.copies[{k}]"),
                    *c,
                    "an integer from 1 to 64",
                ));
            }
        }
        let d = cell.spacing;
        let s3 = 3f64.sqrt();
        let (a1, a2) = ([d, 0.0], [0.5 * d, 0.5 * s3 * d]);
        let (l1, l2) = (
            [a1[0] + a2[0], a1[1] + a2[1]],
            [2.0 * a2[0] - a1[0], 2.0 * a2[1] - a1[1]],
        );
        let mut sites: Vec<(Point, f64)> = Vec::new();
        for j in 0..copies[1] {
            for i in 0..copies[0] {
                let o = [i as f64 * l1[0] + j as f64 * l2[0], i as f64 * l1[1] + j as f64 * l2[1]];
                sites.push((o, cell.r1));
                sites.push(([o[0] + a1[0], o[1] + a1[1]], cell.r2));
                sites.push(([o[0] + a2[0], o[1] + a2[1]], cell.r2));
            }
        }
        // Largest first; a stable sort keeps the site order within one size.
        sites.sort_by(|a, b| b.1.total_cmp(&a.1));
        let (n1, n2) = (copies[0] as f64, copies[1] as f64);
        Ok(Packing {
            lattice: [[n1 * l1[0], n1 * l1[1]], [n2 * l2[0], n2 * l2[1]]],
            centres: sites.iter().map(|s| s.0).collect(),
            radii: sites.iter().map(|s| s.1).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(sizes: SizeDistribution, bubbles: usize, phi: f64) -> PackingSpec {
        PackingSpec {
            bubbles,
            sizes,
            gas_fraction: phi,
            min_film: 0.05,
            angle: PI / 2.0,
            aspect: 1.0,
            seed: 7,
            attempts: 100_000,
        }
    }

    /// Brute force over 9 × 9 images, independent of the reduction in `nearest_image`.
    fn brute_min_film(p: &Packing) -> f64 {
        let [l1, l2] = p.lattice;
        let n = p.radii.len();
        let mut film = f64::INFINITY;
        for i in 0..n {
            for j in 0..n {
                for k1 in -4..=4 {
                    for k2 in -4..=4 {
                        if i == j && k1 == 0 && k2 == 0 {
                            continue;
                        }
                        let (k1, k2) = (k1 as f64, k2 as f64);
                        let d = [
                            p.centres[i][0] - p.centres[j][0] - k1 * l1[0] - k2 * l2[0],
                            p.centres[i][1] - p.centres[j][1] - k1 * l1[1] - k2 * l2[1],
                        ];
                        film = film.min(d[0].hypot(d[1]) - p.radii[i] - p.radii[j]);
                    }
                }
            }
        }
        film
    }

    #[test]
    fn a_packing_has_the_gas_fraction_asked_for_and_keeps_the_film_through_the_images() {
        for (angle, aspect) in [(PI / 2.0, 1.0), (PI / 3.0, 1.0), (2.0 * PI / 3.0, 2.0), (1.2, 0.5)] {
            let s = PackingSpec {
                angle,
                aspect,
                ..spec(SizeDistribution::LogNormal { mean: 1.0, cv: 0.3 }, 32, 0.4)
            };
            let p = s.pack("foam").unwrap();
            assert_eq!(p.radii.len(), 32);
            assert!((p.gas_fraction() - 0.4).abs() < 1e-12, "{}", p.gas_fraction());
            let (film, brute) = (p.min_film(), brute_min_film(&p));
            assert!(
                (film - brute).abs() < 1e-12,
                "the 5 × 5 images hold the nearest one (θ = {angle}, ρ = {aspect}): {film} against {brute}"
            );
            assert!(film >= 0.05 - 1e-12, "film {film}");
            // Centres lie in the cell (lattice coordinates in [0, 1)).
            let [l1, l2] = p.lattice;
            let det = l1[0] * l2[1] - l1[1] * l2[0];
            for c in &p.centres {
                let s1 = (c[0] * l2[1] - c[1] * l2[0]) / det;
                let s2 = (l1[0] * c[1] - l1[1] * c[0]) / det;
                assert!((-1e-12..1.0 + 1e-12).contains(&s1) && (-1e-12..1.0 + 1e-12).contains(&s2));
            }
            // Largest first.
            assert!(p.radii.windows(2).all(|w| w[0] >= w[1]));
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_foam_and_another_seed_another() {
        let s = spec(SizeDistribution::LogNormal { mean: 1.0, cv: 0.5 }, 24, 0.35);
        let (a, b) = (s.pack("foam").unwrap(), s.pack("foam").unwrap());
        assert_eq!(a, b);
        let c = PackingSpec { seed: 8, ..s }.pack("foam").unwrap();
        assert_ne!(a.centres, c.centres);
        assert_ne!(a.radii, c.radii);
    }

    #[test]
    fn fractions_are_counted_by_largest_remainder_and_given_radii_are_kept() {
        assert_eq!(largest_remainder(10, &[0.25, 0.25, 0.5]), vec![3, 2, 5]);
        assert_eq!(largest_remainder(3, &[1.0 / 3.0; 3]), vec![1, 1, 1]);
        assert_eq!(largest_remainder(7, &[0.0, 1.0]), vec![0, 7]);
        let s = spec(
            SizeDistribution::Fractions {
                radii: vec![1.0, 2.0_f64.sqrt()],
                fractions: vec![2.0 / 3.0, 1.0 / 3.0],
            },
            30,
            0.3,
        );
        let p = s.pack("foam").unwrap();
        assert_eq!(p.radii.iter().filter(|&&r| r == 1.0).count(), 20);
        assert_eq!(p.radii.iter().filter(|&&r| r > 1.0).count(), 10);
        let given = vec![0.5, 1.5, 1.0, 0.75];
        let p = spec(SizeDistribution::Given(given.clone()), 0, 0.2)
            .pack("foam")
            .unwrap();
        let mut sorted = given;
        sorted.sort_by(|a, b| b.total_cmp(a));
        assert_eq!(p.radii, sorted);
    }

    #[test]
    fn log_normal_radii_have_the_mean_and_spread_asked_for() {
        let s = spec(SizeDistribution::LogNormal { mean: 2.0, cv: 0.4 }, 20_000, 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = s.radii(&mut rng);
        let st = SizeStatistics::of(&r).unwrap();
        // Standard errors: mean 2·0.4/√n ≈ 0.0057; the cv's is of order cv/√(2n) ≈ 0.002 (more
        // for a skewed law). Four standard errors.
        assert!((st.mean - 2.0).abs() < 0.023, "mean {}", st.mean);
        assert!((st.polydispersity - 0.4).abs() < 0.02, "cv {}", st.polydispersity);
        // The skewness of a log-normal is (e^{σ²} + 2)√(e^{σ²} − 1) = cv³ + 3 cv = 1.264.
        assert!((st.skewness - 1.264).abs() < 0.2, "skewness {}", st.skewness);
    }

    #[test]
    fn statistics_of_known_samples() {
        let st = SizeStatistics::of(&[1.0, 2.0, 3.0, 6.0]).unwrap();
        assert_eq!(st.count, 4);
        assert_eq!(st.mean, 3.0);
        // Population variance (4 + 1 + 0 + 9)/4 = 3.5.
        assert!((st.polydispersity - 3.5_f64.sqrt() / 3.0).abs() < 1e-15);
        // Third moment (−8 − 1 + 0 + 27)/4 = 4.5.
        assert!((st.skewness - 4.5 / 3.5_f64.powf(1.5)).abs() < 1e-15);
        assert_eq!(st.max_over_min, 6.0);
        let flat = SizeStatistics::of(&[2.0; 5]).unwrap();
        assert_eq!((flat.polydispersity, flat.skewness, flat.max_over_min), (0.0, 0.0, 1.0));
        assert!(SizeStatistics::of(&[]).is_none());
    }

    #[test]
    fn impossible_packings_and_bad_fields_are_refused_by_name() {
        // Jammed: equal discs at φ = 0.8 with a film.
        let e = spec(SizeDistribution::Monodisperse { radius: 1.0 }, 20, 0.8)
            .pack("foam")
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains("foam.gas_fraction") && e.contains("no place"), "{e}");
        // The same with so many attempts per bubble that it would run for hours: refused
        // when its overlap tests run out (here a budget of 1e6, PACKING_TESTS in `pack`).
        let hopeless = PackingSpec {
            attempts: 100_000_000,
            ..spec(SizeDistribution::Monodisperse { radius: 1.0 }, 20, 0.8)
        };
        let e = hopeless
            .pack_within("foam", 1_000_000)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("foam.gas_fraction") && e.contains("1e6 overlap tests"),
            "{e}"
        );
        // One bubble too large for its own cell.
        // (Cell side √(π/0.8) = 1.98 < 2 r + film = 2.05.)
        let e = spec(SizeDistribution::Monodisperse { radius: 1.0 }, 1, 0.8)
            .pack("foam")
            .unwrap_err()
            .to_string();
        assert!(e.contains("foam.gas_fraction") && e.contains("shortest lattice"), "{e}");
        for (s, field) in [
            (
                spec(SizeDistribution::Monodisperse { radius: -1.0 }, 4, 0.3),
                "foam.radius",
            ),
            (
                spec(SizeDistribution::Monodisperse { radius: 1.0 }, 0, 0.3),
                "foam.bubbles",
            ),
            (
                spec(SizeDistribution::Monodisperse { radius: 1.0 }, 4, 0.95),
                "foam.gas_fraction",
            ),
            (
                spec(
                    SizeDistribution::LogNormal {
                        mean: 1.0,
                        cv: f64::NAN,
                    },
                    4,
                    0.3,
                ),
                "foam.cv",
            ),
            (
                spec(
                    SizeDistribution::Fractions {
                        radii: vec![1.0, 2.0],
                        fractions: vec![0.5, 0.6],
                    },
                    4,
                    0.3,
                ),
                "foam.fractions",
            ),
            (
                spec(SizeDistribution::Given(vec![1.0, f64::INFINITY]), 0, 0.3),
                "foam.radii[1]",
            ),
            (
                PackingSpec {
                    angle: 0.5,
                    ..spec(SizeDistribution::Monodisperse { radius: 1.0 }, 4, 0.3)
                },
                "foam.angle",
            ),
        ] {
            let e = s.pack("foam").unwrap_err().to_string();
            assert!(e.contains(field), "expected {field}: {e}");
        }
    }

    #[test]
    fn a_hex_lattice_patch_is_twelve_hex_triangles_per_copy() {
        use crate::physics::geometry::{Configuration, HexCell};
        for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
            let cell = HexCell::paper(conf, 3.0);
            for copies in [[1, 1], [2, 1], [2, 2]] {
                let p = Packing::hex_lattice(&cell, copies).unwrap();
                let n = (copies[0] * copies[1]) as f64;
                // Twelve triangles per copy: the same area and gas fraction as the hex cell.
                assert!((p.cell_area() - 12.0 * n * cell.domain_area()).abs() < 1e-12 * p.cell_area());
                assert!((p.gas_fraction() - cell.gas_fraction()).abs() < 1e-14);
                assert_eq!(p.radii.len(), 3 * copies[0] * copies[1]);
                assert!(p.radii.windows(2).all(|w| w[0] >= w[1]), "largest first");
                // Films: between neighbouring bubbles 1 and 2, and between neighbouring bubbles 2.
                let film = (cell.spacing - cell.r1 - cell.r2).min(cell.spacing - 2.0 * cell.r2);
                assert!((p.min_film() - film).abs() < 1e-12, "{} vs {film}", p.min_film());
                if copies != [2, 2] {
                    continue;
                }
                // In a 2 × 2 patch every bubble has six distinct neighbours at the spacing:
                // bubble 1 only bubbles 2, bubble 2 three of each (the honeycomb).
                for i in 0..p.radii.len() {
                    let near: Vec<usize> = (0..p.radii.len())
                        .filter(|&j| j != i && (p.centre_distance(i, j) - cell.spacing).abs() < 1e-9)
                        .collect();
                    let unlike = near.iter().filter(|&&j| p.radii[j] != p.radii[i]).count();
                    assert_eq!(near.len(), 6, "bubble {i}: {near:?}");
                    assert_eq!(
                        unlike,
                        if p.radii[i] == cell.r1 { 6 } else { 3 },
                        "bubble {i}: {near:?}"
                    );
                }
            }
        }
        let bad = Packing::hex_lattice(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0), [0, 1]).unwrap_err();
        assert!(bad.to_string().contains("bubbles.copies[0]"), "{bad}");
    }
}
