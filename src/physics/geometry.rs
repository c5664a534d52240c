//! Geometry of the bidisperse hexagonal unit cell (paper Fig. 1, docs/model.md §4).
//!
//! Bubbles sit on a triangular lattice of spacing `d`. One site in three holds
//! bubble 1 (the less frequent); the other two, a honeycomb, hold bubble 2. The
//! computational domain is the fundamental region of the p6mm pattern, a
//! 30°–60°–90° triangle O1–O2–A of area `d²√3/8`, holding 1/12 of bubble 1 and
//! 1/6 of bubble 2. Those fractions are the weights of the gas balance; the 1-D
//! `circles` model uses them to split the fluid of the array between bubbles.

use super::params::{ParamError, require};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which bubble is the larger (initial radius 1; the other has radius 1/2 in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Configuration {
    /// "2L:1S": bubble 2 (twice as frequent) is the larger.
    #[serde(rename = "2L1S")]
    TwoLargeOneSmall,
    /// "1L:2S": bubble 1 (less frequent) is the larger.
    #[serde(rename = "1L2S")]
    OneLargeTwoSmall,
}

/// Fraction of each bubble inside the triangular domain: 1/12 of bubble 1, 1/6 of bubble 2.
pub const DOMAIN_WEIGHTS: [f64; 2] = [1.0 / 12.0, 1.0 / 6.0];

/// The bidisperse unit cell: lattice spacing and the two initial radii.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HexCell {
    /// Centre-to-centre distance |O1O2| = d.
    pub spacing: f64,
    /// Initial radius of bubble 1 (the less frequent).
    pub r1: f64,
    /// Initial radius of bubble 2 (the more frequent).
    pub r2: f64,
}

impl HexCell {
    /// The paper's cell: radii 1 and 1/2 in the given configuration, spacing `d`.
    pub fn paper(configuration: Configuration, spacing: f64) -> Self {
        match configuration {
            Configuration::TwoLargeOneSmall => Self {
                spacing,
                r1: 0.5,
                r2: 1.0,
            },
            Configuration::OneLargeTwoSmall => Self {
                spacing,
                r1: 1.0,
                r2: 0.5,
            },
        }
    }

    /// Check the bubbles fit: each radius positive and `r1 + r2 < d`, `2 r2 < d`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |n: &str| format!("{prefix}.{n}");
        require(
            &f("spacing"),
            self.spacing,
            self.spacing > 0.0 && self.spacing.is_finite(),
            "a finite number > 0",
        )?;
        require(&f("r1"), self.r1, self.r1 > 0.0, "a number > 0")?;
        require(&f("r2"), self.r2, self.r2 > 0.0, "a number > 0")?;
        require(
            &f("spacing"),
            self.spacing,
            self.r1 + self.r2 < self.spacing && 2.0 * self.r2 < self.spacing,
            &format!(
                "a spacing above r1 + r2 = {} and 2 r2 = {} so that bubbles do not overlap",
                self.r1 + self.r2,
                2.0 * self.r2
            ),
        )?;
        Ok(())
    }

    /// Area of the triangular domain, `d²√3/8`.
    pub fn domain_area(&self) -> f64 {
        self.spacing * self.spacing * 3f64.sqrt() / 8.0
    }

    /// Initial bubble areas `(π r1², π r2²)`.
    pub fn bubble_areas(&self) -> [f64; 2] {
        [PI * self.r1 * self.r1, PI * self.r2 * self.r2]
    }

    /// Gas area inside the domain: `a1/12 + a2/6`.
    pub fn gas_area(&self) -> f64 {
        let a = self.bubble_areas();
        DOMAIN_WEIGHTS[0] * a[0] + DOMAIN_WEIGHTS[1] * a[1]
    }

    /// Fluid area A_f inside the domain.
    pub fn fluid_area(&self) -> f64 {
        self.domain_area() - self.gas_area()
    }

    /// Initial gas area fraction.
    pub fn gas_fraction(&self) -> f64 {
        self.gas_area() / self.domain_area()
    }

    /// Split the fluid between the bubbles with weights `k` (docs/model.md §8):
    /// `X_i = A_f k_i / Σ_j w_j k_j`, so that `Σ w_i X_i = A_f`.
    pub fn partition(&self, k: [f64; 2]) -> [f64; 2] {
        let s = DOMAIN_WEIGHTS[0] * k[0] + DOMAIN_WEIGHTS[1] * k[1];
        let af = self.fluid_area();
        [af * k[0] / s, af * k[1] / s]
    }

    /// Fluid split in proportion to initial bubble area (Fig. 14, thick dashed).
    pub fn partition_by_area(&self) -> [f64; 2] {
        self.partition(self.bubble_areas())
    }

    /// Fluid split in proportion to initial circumference, i.e. radius (Fig. 14, thin dashed).
    pub fn partition_by_circumference(&self) -> [f64; 2] {
        self.partition([self.r1, self.r2])
    }

    /// The spacing that gives this cell the gas fraction `fraction` (used for the
    /// 2L:1S runs of Fig. 14, docs/model.md §3.5).
    pub fn spacing_for_gas_fraction(r1: f64, r2: f64, fraction: f64) -> f64 {
        let gas = PI * (r1 * r1 / 12.0 + r2 * r2 / 6.0);
        (8.0 * gas / (fraction * 3f64.sqrt())).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::approx_constant)] // 0.3927 is the table's value, not π/8
    fn spec_table_of_section5() {
        let s = 3f64.sqrt();
        let a = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        assert!((a.gas_area() - 0.5890).abs() < 1e-4);
        assert!((a.gas_fraction() - PI / (6.0 * s)).abs() < 1e-14);
        assert!((a.fluid_area() - 1.3595).abs() < 1e-4);
        let b = HexCell::paper(Configuration::OneLargeTwoSmall, 3.0);
        assert!((b.gas_area() - 0.3927).abs() < 1e-4);
        assert!((b.gas_fraction() - PI / (9.0 * s)).abs() < 1e-14);
        assert!((b.fluid_area() - 1.5559).abs() < 1e-4);
    }

    #[test]
    fn fig14_spacing_correction() {
        // docs/model.md §3.5: √15 gives π/(10√3), √13.5 gives π/(9√3).
        let s = 3f64.sqrt();
        let c15 = HexCell::paper(Configuration::TwoLargeOneSmall, 15f64.sqrt());
        assert!((c15.gas_fraction() - PI / (10.0 * s)).abs() < 1e-14);
        let d = HexCell::spacing_for_gas_fraction(0.5, 1.0, PI / (9.0 * s));
        assert!((d - 13.5f64.sqrt()).abs() < 1e-13);
    }

    #[test]
    fn partitions_conserve_fluid() {
        for cfg in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
            let c = HexCell::paper(cfg, 3.0);
            for x in [c.partition_by_area(), c.partition_by_circumference()] {
                let total = DOMAIN_WEIGHTS[0] * x[0] + DOMAIN_WEIGHTS[1] * x[1];
                assert!((total - c.fluid_area()).abs() < 1e-14);
            }
            // By area: X_i/a_i is the same for both bubbles.
            let x = c.partition_by_area();
            let a = c.bubble_areas();
            assert!((x[0] / a[0] - x[1] / a[1]).abs() < 1e-13);
        }
    }
}
