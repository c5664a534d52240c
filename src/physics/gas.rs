//! The gas: ideal-gas content of a bubble and Henry's law at its surface (eqs 15, 17).
//!
//! In the variables of §2.1 the gas pressure enters only through
//!
//! ```text
//! π(P_g) = (p_a + (p_g0 − p_a) P_g) / p_g0 = r_a + (1 − r_a) P_g,     r_a = p_a/p_g0,
//! ```
//!
//! the absolute gas pressure relative to its initial value. With concentrations
//! scaled by `p_g0/(RT)`, a bubble of (scaled) volume `v` holds `π v` of gas
//! (the integrand of eq 15), and Henry's law (17) fixes the dissolved
//! concentration at its surface to `c = Φ π`. The paper's r_a = 0.1 gives
//! `π = 0.1 + 0.9 P_g` (docs/model.md §1.4).

use serde::{Deserialize, Serialize};

/// Gas law and Henry's law for one gas/polymer pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GasLaw {
    /// p_a/p_g0.
    pub pa_over_pg0: f64,
    /// Dimensionless solubility Φ = RTH.
    pub phi: f64,
}

impl GasLaw {
    /// Gas law for ambient/initial pressure ratio `pa_over_pg0` and solubility `phi`.
    pub fn new(pa_over_pg0: f64, phi: f64) -> Self {
        Self { pa_over_pg0, phi }
    }

    /// π(P_g) = p_g/p_g0, the absolute gas pressure over its initial value.
    pub fn absolute(&self, pg: f64) -> f64 {
        self.pa_over_pg0 + (1.0 - self.pa_over_pg0) * pg
    }

    /// Inverse of [`GasLaw::absolute`]: the dimensionless excess pressure P_g for π.
    pub fn excess(&self, absolute: f64) -> f64 {
        (absolute - self.pa_over_pg0) / (1.0 - self.pa_over_pg0)
    }

    /// Henry's law (17): the dissolved concentration in equilibrium with P_g.
    pub fn henry_concentration(&self, pg: f64) -> f64 {
        self.phi * self.absolute(pg)
    }

    /// Gas held by a bubble of scaled volume (or area) `size` at pressure P_g: `π size`.
    pub fn bubble_content(&self, pg: f64, size: f64) -> f64 {
        self.absolute(pg) * size
    }

    /// Instantaneous diffusion: the one gas pressure P_g at which bubbles of
    /// total size `bubbles` and a fluid reservoir of size `fluid`, all in
    /// equilibrium (uniform c = Φπ), hold `total` gas:
    /// `total = π (bubbles + Φ fluid)`. This is eq (26) solved for P_g.
    pub fn equilibrium_pressure(&self, total: f64, bubbles: f64, fluid: f64) -> f64 {
        self.excess(total / (bubbles + self.phi * fluid))
    }

    /// Total gas of bubbles of total size `bubbles` and reservoir `fluid` at pressure P_g.
    pub fn equilibrium_total(&self, pg: f64, bubbles: f64, fluid: f64) -> f64 {
        self.absolute(pg) * (bubbles + self.phi * fluid)
    }

    /// Total bubble size once all excess gas has come out of solution (P_g → 0, Γ = ∞):
    /// `(total − Φ r_a fluid)/r_a`; for bubbles starting at P_g = 1 this is
    /// `a∞ = a0/r_a + Φ (1/r_a − 1) fluid`, i.e. `10 a0 + 9 Φ A_f` (docs/model.md §6).
    pub fn final_size(&self, total: f64, fluid: f64) -> f64 {
        (total - self.phi * self.pa_over_pg0 * fluid) / self.pa_over_pg0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gas_law_and_final_area() {
        let g = GasLaw::new(0.1, 0.32);
        assert!((g.absolute(1.0) - 1.0).abs() < 1e-15);
        assert!((g.absolute(0.0) - 0.1).abs() < 1e-15);
        assert!((g.excess(g.absolute(0.37)) - 0.37).abs() < 1e-15);
        // docs/model.md §6: bubble 2 larger, gas 0.5890 and fluid 1.3595 per domain → 9.8059.
        let (a0, af) = (0.5890486225480862, 1.3595);
        let total = g.equilibrium_total(1.0, a0, af);
        assert!((g.final_size(total, af) - (10.0 * a0 + 9.0 * 0.32 * af)).abs() < 1e-12);
        assert!((g.final_size(total, af) - 9.8059).abs() < 2e-4);
        // Consistency: the equilibrium pressure of the final state is zero.
        assert!(g.equilibrium_pressure(total, g.final_size(total, af), af).abs() < 1e-14);
    }
}
