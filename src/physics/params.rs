//! Material and process parameters and their nondimensionalisation (paper §2.1,
//! Tables 1 and 2).
//!
//! All models work in the dimensionless variables of §2.1: times are scaled
//! with the relaxation time τ, lengths with R0 (the initial radius of the
//! largest bubble), pressures as `P = (p − p_a)/(p_g0 − p_a)` and gas
//! concentrations with `p_g0/(RT)`. The groups are
//!
//! | group | definition (Table 1) |
//! |---|---|
//! | De | (p_g0 − p_a) τ / (μ + G τ) |
//! | β  | G τ / (μ + G τ) |
//! | N  | 𝒟 τ / R0² |
//! | Γ  | R0 (μ + G τ) / (S τ)   (∞ when S = 0) |
//! | Φ  | R T H |
//!
//! plus the pressure ratio `p_a/p_g0` that enters the gas law (17).

use serde::{Deserialize, Serialize};
use std::fmt;

/// A parameter outside its allowed range: names the field, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid `{field}` = {value}: {allowed}")]
pub struct ParamError {
    /// Dotted name of the offending field, as written in a case file.
    pub field: String,
    /// The value given, formatted.
    pub value: String,
    /// What would have been accepted.
    pub allowed: String,
}

impl ParamError {
    /// Build an error for `field` with the offending `value`.
    pub fn new(field: impl Into<String>, value: impl fmt::Display, allowed: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Check that `value` is finite and satisfies `ok`; otherwise a [`ParamError`].
pub fn require(field: &str, value: f64, ok: bool, allowed: &str) -> Result<(), ParamError> {
    if value.is_nan() || !ok {
        Err(ParamError::new(field, value, allowed))
    } else {
        Ok(())
    }
}

/// The dimensionless groups of Table 1, the form in which every model takes its fluid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dimensionless {
    /// Deborah number De = (p_g0 − p_a)τ/(μ + Gτ).
    #[serde(rename = "De")]
    pub de: f64,
    /// Polymer fraction of the zero-shear viscosity, β = Gτ/(μ + Gτ); 0 is Newtonian.
    pub beta: f64,
    /// Dimensionless diffusivity N = 𝒟τ/R0² (∞ = instantaneous diffusion).
    #[serde(rename = "N")]
    pub n: f64,
    /// Capillary number Γ = R0(μ + Gτ)/(Sτ) (∞ = no surface tension).
    #[serde(rename = "Gamma")]
    pub gamma: f64,
    /// Dimensionless solubility Φ = RTH.
    #[serde(rename = "Phi")]
    pub phi: f64,
    /// Ambient over initial gas pressure, p_a/p_g0 (0.1 in Table 2).
    pub pa_over_pg0: f64,
}

impl Default for Dimensionless {
    /// The paper's defaults: De = 9, Newtonian, N = ∞, Γ = ∞, Φ = 0.32, p_a/p_g0 = 0.1.
    fn default() -> Self {
        Self {
            de: 9.0,
            beta: 0.0,
            n: f64::INFINITY,
            gamma: f64::INFINITY,
            phi: 0.32,
            pa_over_pg0: 0.1,
        }
    }
}

impl Dimensionless {
    /// Check every group against its physical range. `prefix` names the table in
    /// the case file (e.g. `"fluid"`), so errors read `fluid.beta`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |name: &str| format!("{prefix}.{name}");
        require(
            &f("De"),
            self.de,
            self.de > 0.0 && self.de.is_finite(),
            "a finite number > 0",
        )?;
        require(
            &f("beta"),
            self.beta,
            (0.0..1.0).contains(&self.beta),
            "0 <= beta < 1 (beta = 1 leaves no solvent viscosity)",
        )?;
        require(
            &f("N"),
            self.n,
            self.n > 0.0,
            "a number > 0, or inf for instantaneous diffusion",
        )?;
        require(
            &f("Gamma"),
            self.gamma,
            self.gamma > 0.0,
            "a number > 0, or inf for no surface tension",
        )?;
        require(
            &f("Phi"),
            self.phi,
            self.phi >= 0.0 && self.phi.is_finite(),
            "a finite number >= 0",
        )?;
        require(
            &f("pa_over_pg0"),
            self.pa_over_pg0,
            self.pa_over_pg0 > 0.0 && self.pa_over_pg0 < 1.0,
            "0 < p_a/p_g0 < 1 (the bubbles must start over-pressured)",
        )?;
        Ok(())
    }

    /// Péclet number Pe = De/N (paper §3.3): with β = 0 and Γ = ∞ the
    /// dynamics depend on De and N only through it.
    pub fn peclet(&self) -> f64 {
        self.de / self.n
    }

    /// `1/Γ`, zero for Γ = ∞: the coefficient of the capillary terms.
    pub fn inv_capillary(&self) -> f64 {
        if self.gamma.is_infinite() {
            0.0
        } else {
            1.0 / self.gamma
        }
    }
}

/// The physical parameters of Table 2, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Physical {
    /// Elastic modulus G (Pa).
    #[serde(rename = "G")]
    pub g: f64,
    /// Polymer relaxation time τ (s).
    pub tau: f64,
    /// Solvent viscosity μ (Pa s).
    pub mu: f64,
    /// Gas diffusivity 𝒟 [m²/s] (∞ allowed).
    #[serde(rename = "D")]
    pub diffusivity: f64,
    /// Initial radius of the largest bubble R0 (m).
    #[serde(rename = "R0")]
    pub r0: f64,
    /// Surface tension S (N/m).
    #[serde(rename = "S")]
    pub surface_tension: f64,
    /// Ambient pressure p_a (Pa).
    pub pa: f64,
    /// Initial gas pressure p_g0 (Pa).
    pub pg0: f64,
    /// Henry's law constant H (mol N⁻¹ m⁻¹).
    #[serde(rename = "H")]
    pub henry: f64,
    /// Temperature T (K).
    #[serde(rename = "T")]
    pub temperature: f64,
    /// Gas constant R [J mol⁻¹ K⁻¹] (the paper uses 8.3).
    #[serde(rename = "R")]
    pub gas_constant: f64,
}

impl Default for Physical {
    /// Table 2, with G = 0, μ = 1e5 Pa s, 𝒟 = ∞ and the misprinted units corrected (docs/model.md §3.4).
    fn default() -> Self {
        Self {
            g: 0.0,
            tau: 1.0,
            mu: 1e5,
            diffusivity: f64::INFINITY,
            r0: 1e-6,
            surface_tension: 0.0,
            pa: 1e5,
            pg0: 1e6,
            henry: 10.5e-5,
            temperature: 370.0,
            gas_constant: 8.3,
        }
    }
}

impl Physical {
    /// Check ranges; `prefix` names the case-file table.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |name: &str| format!("{prefix}.{name}");
        let pos = "a finite number > 0";
        require(
            &f("G"),
            self.g,
            self.g >= 0.0 && self.g.is_finite(),
            "a finite number >= 0",
        )?;
        require(&f("tau"), self.tau, self.tau > 0.0 && self.tau.is_finite(), pos)?;
        require(
            &f("mu"),
            self.mu,
            self.mu > 0.0 && self.mu.is_finite(),
            "a finite number > 0 (the models need solvent viscosity)",
        )?;
        require(
            &f("D"),
            self.diffusivity,
            self.diffusivity > 0.0,
            "a number > 0, or inf",
        )?;
        require(&f("R0"), self.r0, self.r0 > 0.0 && self.r0.is_finite(), pos)?;
        require(
            &f("S"),
            self.surface_tension,
            self.surface_tension >= 0.0 && self.surface_tension.is_finite(),
            "a finite number >= 0",
        )?;
        require(&f("pa"), self.pa, self.pa > 0.0 && self.pa.is_finite(), pos)?;
        require(
            &f("pg0"),
            self.pg0,
            self.pg0 > self.pa && self.pg0.is_finite(),
            "a finite pressure above pa",
        )?;
        require(
            &f("H"),
            self.henry,
            self.henry >= 0.0 && self.henry.is_finite(),
            "a finite number >= 0",
        )?;
        require(
            &f("T"),
            self.temperature,
            self.temperature > 0.0 && self.temperature.is_finite(),
            pos,
        )?;
        require(
            &f("R"),
            self.gas_constant,
            self.gas_constant > 0.0 && self.gas_constant.is_finite(),
            pos,
        )?;
        Ok(())
    }

    /// Zero-shear-rate viscosity μ + Gτ.
    pub fn zero_shear_viscosity(&self) -> f64 {
        self.mu + self.g * self.tau
    }

    /// The dimensionless groups of Table 1.
    pub fn to_dimensionless(&self) -> Dimensionless {
        let eta0 = self.zero_shear_viscosity();
        let gamma = if self.surface_tension == 0.0 {
            f64::INFINITY
        } else {
            self.r0 * eta0 / (self.surface_tension * self.tau)
        };
        Dimensionless {
            de: (self.pg0 - self.pa) * self.tau / eta0,
            beta: self.g * self.tau / eta0,
            n: self.diffusivity * self.tau / (self.r0 * self.r0),
            gamma,
            phi: self.gas_constant * self.temperature * self.henry,
            pa_over_pg0: self.pa / self.pg0,
        }
    }

    /// Scales to turn dimensionless results back into physical ones.
    pub fn scales(&self) -> Scales {
        Scales {
            time: self.tau,
            length: self.r0,
            pressure: self.pg0 - self.pa,
            ambient: self.pa,
        }
    }
}

/// Units of the dimensionless variables: `t_phys = t · time`, `r_phys = r · length`,
/// `p_phys = ambient + P · pressure`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// τ (s).
    pub time: f64,
    /// R0 (m).
    pub length: f64,
    /// p_g0 − p_a (Pa).
    pub pressure: f64,
    /// p_a (Pa).
    pub ambient: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table2_gives_table1() {
        // Table 2 with G = 0, μ = 1e5: De = 9e5·1/1e5 = 9, β = 0, Φ = 8.3·370·10.5e-5 ≈ 0.3225.
        let p = Physical {
            diffusivity: 10e-12,
            ..Physical::default()
        };
        let d = p.to_dimensionless();
        assert!((d.de - 9.0).abs() < 1e-12);
        assert_eq!(d.beta, 0.0);
        assert!((d.n - 10.0).abs() < 1e-9);
        assert!(d.gamma.is_infinite());
        assert!((d.phi - 0.322455).abs() < 1e-6);
        assert!((d.pa_over_pg0 - 0.1).abs() < 1e-15);
        // Fig. 10: the same μ, β = 1/2 needs Gτ = μ, giving De = 4.5.
        let p2 = Physical { g: 1e5, ..p };
        let d2 = p2.to_dimensionless();
        assert!((d2.beta - 0.5).abs() < 1e-15 && (d2.de - 4.5).abs() < 1e-12);
        assert!((d2.peclet() - 0.45).abs() < 1e-12);
    }

    #[test]
    fn validation_names_field_and_range() {
        let d = Dimensionless {
            beta: 1.0,
            ..Dimensionless::default()
        };
        let e = d.validate("fluid").unwrap_err();
        assert_eq!(e.field, "fluid.beta");
        assert!(e.to_string().contains("0 <= beta < 1"));
        let d = Dimensionless {
            de: f64::NAN,
            ..Dimensionless::default()
        };
        assert_eq!(d.validate("fluid").unwrap_err().field, "fluid.De");
        let p = Physical {
            pg0: 0.5e5,
            ..Physical::default()
        };
        assert_eq!(p.validate("physical").unwrap_err().field, "physical.pg0");
    }
}
