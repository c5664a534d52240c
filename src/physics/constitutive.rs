//! Constitutive models of the polymer: Oldroyd-B (the paper's, the default), Giesekus,
//! Phan-Thien–Tanner (linear and exponential), FENE-P and FENE-CR, each with any number
//! of modes and a Newtonian solvent. Written once for every model of the crate
//! (docs/rheology.md).
//!
//! **Units.** Everything is dimensionless as in [`super::params`]: times in a reference
//! time τ_ref (the τ of the Deborah number), stresses in η₀/τ_ref with
//! `η₀ = μ + Σ G_i λ_i` the zero-shear viscosity. Mode i is given by its fraction
//! `β_i = G_i λ_i/η₀` of the zero-shear viscosity and its time ratio `r_i = λ_i/τ_ref`;
//! its modulus is then `g_i = β_i/r_i`, the solvent fraction `1 − Σ β_i`. One mode with
//! `r = 1` is the paper's fluid with `β = β_1`.
//!
//! **Each mode** has a conformation tensor `A_i` (3 × 3 symmetric positive definite,
//! `A = I` at rest) with
//!
//! ```text
//! λ A∇ = −R(A),   σ_p = g (c_A(trA) A − c_I(trA) I),   R(A) = r_A A − r_I I + r_2 (A − I)²
//! ```
//!
//! | model | `r_A`, `r_I`, `r_2` | `c_A`, `c_I` |
//! |---|---|---|
//! | Oldroyd-B | 1, 1, 0 | 1, 1 |
//! | Giesekus (α) | 1, 1, α | 1, 1 |
//! | PTT linear (ε) | Y, Y, 0 with Y = 1 + ε(trA − 3) | 1, 1 |
//! | PTT exponential (ε) | Y, Y, 0 with Y = exp(ε(trA − 3)) | 1, 1 |
//! | FENE-P (L²) | f, 1, 0 with f = (L² − 3)/(L² − trA) | f, 1 |
//! | FENE-CR (L²) | f, f, 0 | f, f |
//!
//! The trace is always that of the full 3 × 3 tensor: a planar 2-D flow carries the
//! out-of-plane component `A_zz` (it stays 1 for every model but FENE-P, whose `f A_zz − 1`
//! relaxes it away from 1), an axisymmetric or radial flow its three principal values.
//!
//! The updates over a step, symmetric positive definite for any Δt, are in [`update`].

pub mod update;

use super::params::{ParamError, require};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which constitutive law every mode follows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "name", rename_all = "snake_case")]
pub enum Model {
    /// Upper-convected Maxwell modes (with the solvent: Oldroyd-B), eq (13) of the paper.
    #[default]
    OldroydB,
    /// Giesekus (1982) with mobility `alpha` in [0, 1].
    Giesekus {
        /// Mobility α: 0 is Oldroyd-B.
        alpha: f64,
    },
    /// Phan-Thien–Tanner (1977) with the linear stress function `Y = 1 + ε(trA − 3)`
    /// (no slip parameter: ξ = 0).
    PttLinear {
        /// Extensibility parameter ε ≥ 0: 0 is Oldroyd-B.
        epsilon: f64,
    },
    /// Phan-Thien (1978), the exponential form `Y = exp(ε(trA − 3))` (ξ = 0).
    PttExponential {
        /// Extensibility parameter ε ≥ 0: 0 is Oldroyd-B.
        epsilon: f64,
    },
    /// FENE-P (Bird, Dotson & Johnson 1980): Peterlin closure of finitely extensible dumbbells.
    FeneP {
        /// Extensibility L² > 3 (the largest trA): ∞ is Oldroyd-B.
        l2: f64,
    },
    /// FENE-CR (Chilcott & Rallison 1988): constant shear viscosity, bounded extension.
    FeneCr {
        /// Extensibility L² > 3: ∞ is Oldroyd-B.
        l2: f64,
    },
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::OldroydB => write!(f, "oldroyd_b"),
            Self::Giesekus { alpha } => write!(f, "giesekus (alpha = {alpha})"),
            Self::PttLinear { epsilon } => write!(f, "ptt_linear (epsilon = {epsilon})"),
            Self::PttExponential { epsilon } => write!(f, "ptt_exponential (epsilon = {epsilon})"),
            Self::FeneP { l2 } => write!(f, "fene_p (L2 = {l2})"),
            Self::FeneCr { l2 } => write!(f, "fene_cr (L2 = {l2})"),
        }
    }
}

/// The coefficients of the relaxation `R(A) = r_a A − r_i I + r_2 (A − I)²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxation {
    /// Coefficient of A.
    pub r_a: f64,
    /// Coefficient of −I.
    pub r_i: f64,
    /// Coefficient of (A − I)² (Giesekus).
    pub r_2: f64,
}

impl Model {
    /// The paper's model name in case files.
    pub fn name(&self) -> &'static str {
        match self {
            Self::OldroydB => "oldroyd_b",
            Self::Giesekus { .. } => "giesekus",
            Self::PttLinear { .. } => "ptt_linear",
            Self::PttExponential { .. } => "ptt_exponential",
            Self::FeneP { .. } => "fene_p",
            Self::FeneCr { .. } => "fene_cr",
        }
    }

    /// Check the model parameter; `prefix` names the table (`fluid`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        match *self {
            Self::OldroydB => Ok(()),
            Self::Giesekus { alpha } => require(
                &format!("{prefix}.alpha"),
                alpha,
                (0.0..=1.0).contains(&alpha),
                "0 <= alpha <= 1 (the Giesekus mobility)",
            ),
            Self::PttLinear { epsilon } | Self::PttExponential { epsilon } => require(
                &format!("{prefix}.epsilon"),
                epsilon,
                epsilon >= 0.0 && epsilon.is_finite(),
                "a finite number >= 0 (the PTT extensibility parameter)",
            ),
            Self::FeneP { l2 } | Self::FeneCr { l2 } => require(
                &format!("{prefix}.L2"),
                l2,
                l2 > 3.0,
                "a number > 3 (the largest trace of A), or inf for Oldroyd-B",
            ),
        }
    }

    /// FENE spring factor `f = (L² − 3)/(L² − trA)`: 1 at rest, `+∞` at or beyond `trA = L²`,
    /// exactly 1 for `L² = ∞`.
    pub fn spring(l2: f64, trace: f64) -> f64 {
        if l2.is_infinite() {
            return 1.0;
        }
        let room = l2 - trace;
        if room > 0.0 { (l2 - 3.0) / room } else { f64::INFINITY }
    }

    /// The coefficients of `R(A)` at the trace `trace` of the 3 × 3 tensor.
    pub fn relaxation(&self, trace: f64) -> Relaxation {
        let scalar = |y: f64| Relaxation {
            r_a: y,
            r_i: y,
            r_2: 0.0,
        };
        match *self {
            Self::OldroydB => scalar(1.0),
            Self::Giesekus { alpha } => Relaxation {
                r_a: 1.0,
                r_i: 1.0,
                r_2: alpha,
            },
            Self::PttLinear { epsilon } => scalar(1.0 + epsilon * (trace - 3.0)),
            Self::PttExponential { epsilon } => scalar((epsilon * (trace - 3.0)).exp()),
            Self::FeneP { l2 } => Relaxation {
                r_a: Self::spring(l2, trace),
                r_i: 1.0,
                r_2: 0.0,
            },
            Self::FeneCr { l2 } => scalar(Self::spring(l2, trace)),
        }
    }

    /// Stiffness of the relaxation at the trace `trace`: `|d r(T)/dT|` with `r(T)` the
    /// relaxation rate of the trace (`r_A T − 3 r_I` plus the Giesekus term), in 1/λ.
    /// The splitting error of an update of length h scales with `(h/λ · stiffness)²`.
    pub fn stiffness(&self, trace: f64) -> f64 {
        let u = (trace - 3.0).max(0.0);
        match *self {
            Self::OldroydB => 1.0,
            Self::Giesekus { alpha } => 1.0 + 2.0 * alpha * u,
            Self::PttLinear { epsilon } => (1.0 + epsilon * (trace - 3.0)).abs() + epsilon * u,
            Self::PttExponential { epsilon } => {
                let y = (epsilon * (trace - 3.0)).exp();
                y * (1.0 + epsilon * u)
            }
            Self::FeneP { l2 } | Self::FeneCr { l2 } => {
                let f = Self::spring(l2, trace);
                if l2.is_infinite() {
                    1.0
                } else {
                    f + trace * f * f / (l2 - 3.0)
                }
            }
        }
    }

    /// `(c_A, c_I)` of the stress `σ_p = g (c_A A − c_I I)` at the trace `trace`.
    pub fn stress_coefficients(&self, trace: f64) -> (f64, f64) {
        match *self {
            Self::FeneP { l2 } => (Self::spring(l2, trace), 1.0),
            Self::FeneCr { l2 } => {
                let f = Self::spring(l2, trace);
                (f, f)
            }
            _ => (1.0, 1.0),
        }
    }

    /// The rate `dA/dt = L A + A Lᵀ − R(A)/λ` of a full 3 × 3 tensor (`l[i][j] = ∂u_i/∂x_j`,
    /// `lambda` the mode's relaxation time): the reference form, used by tests and
    /// by explicit integrators.
    pub fn rate(&self, lambda: f64, a: &[[f64; 3]; 3], l: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let trace = a[0][0] + a[1][1] + a[2][2];
        let r = self.relaxation(trace);
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let id = if i == j { 1.0 } else { 0.0 };
                let mut sq = 0.0;
                let mut conv = 0.0;
                for k in 0..3 {
                    let kid = if i == k { 1.0 } else { 0.0 };
                    let kjd = if k == j { 1.0 } else { 0.0 };
                    sq += (a[i][k] - kid) * (a[k][j] - kjd);
                    conv += l[i][k] * a[k][j] + a[i][k] * l[j][k];
                }
                out[i][j] = conv - (r.r_a * a[i][j] - r.r_i * id + r.r_2 * sq) / lambda;
            }
        }
        out
    }

    /// The rate of principal values `a` under principal stretch rates `l` (axes fixed):
    /// `da_k/dt = 2 l_k a_k − R_k/λ`.
    pub fn principal_rate(&self, lambda: f64, a: &[f64; 3], l: &[f64; 3]) -> [f64; 3] {
        let r = self.relaxation(a[0] + a[1] + a[2]);
        std::array::from_fn(|k| {
            let u = a[k] - 1.0;
            2.0 * l[k] * a[k] - (r.r_a * a[k] - r.r_i + r.r_2 * u * u) / lambda
        })
    }
}

/// One relaxation mode, dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Fraction of the zero-shear viscosity, `β_i = G_i λ_i/η₀`, > 0.
    pub beta: f64,
    /// Relaxation time over the reference time, `λ_i/τ_ref`, > 0.
    pub ratio: f64,
}

impl Mode {
    /// Modulus in units of η₀/τ_ref: `g = β/r`.
    pub fn modulus(&self) -> f64 {
        self.beta / self.ratio
    }
}

/// A polymer fluid: one constitutive model, its modes and (implicitly) a Newtonian
/// solvent carrying the rest `1 − Σβ_i` of the zero-shear viscosity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Rheology {
    /// The law of every mode.
    pub model: Model,
    /// The modes (empty: Newtonian).
    pub modes: Vec<Mode>,
}

impl Rheology {
    /// The paper's fluid: one Oldroyd-B mode of fraction `beta` at the reference time
    /// (none when β = 0).
    pub fn oldroyd_b(beta: f64) -> Self {
        Self {
            model: Model::OldroydB,
            modes: if beta > 0.0 {
                vec![Mode { beta, ratio: 1.0 }]
            } else {
                vec![]
            },
        }
    }

    /// Total polymer fraction `Σβ_i` (the β of the groups).
    pub fn beta(&self) -> f64 {
        self.modes.iter().map(|m| m.beta).sum()
    }

    /// Solvent fraction `1 − Σβ_i`.
    pub fn solvent(&self) -> f64 {
        1.0 - self.beta()
    }

    /// True when this is the paper's fluid (Oldroyd-B, or a model at its exact Oldroyd-B
    /// limit, with at most one mode at the reference time), the fluid that every model runs.
    pub fn is_paper_fluid(&self) -> bool {
        self.model.effective() == Model::OldroydB && self.modes.iter().all(|m| m.ratio == 1.0) && self.modes.len() <= 1
    }

    /// Check the model, each mode and the total; `prefix` names the table (`fluid`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        self.model.validate(prefix)?;
        for (i, m) in self.modes.iter().enumerate() {
            require(
                &format!("{prefix}.modes[{i}].beta"),
                m.beta,
                m.beta > 0.0 && m.beta < 1.0,
                "0 < beta < 1 (the mode's fraction of the zero-shear viscosity)",
            )?;
            require(
                &format!("{prefix}.modes[{i}].ratio"),
                m.ratio,
                m.ratio > 0.0 && m.ratio.is_finite(),
                "a finite number > 0 (the mode's relaxation time over the reference time)",
            )?;
        }
        let total = self.beta();
        require(
            &format!("{prefix}.modes"),
            total,
            total < 1.0,
            "modes whose beta sum to less than 1 (the rest is the solvent, which the models need)",
        )
    }

    /// Longest relaxation time (in τ_ref), 0 without modes.
    pub fn longest(&self) -> f64 {
        self.modes.iter().map(|m| m.ratio).fold(0.0, f64::max)
    }

    /// Shortest relaxation time (in τ_ref), ∞ without modes.
    pub fn shortest(&self) -> f64 {
        self.modes.iter().map(|m| m.ratio).fold(f64::INFINITY, f64::min)
    }
}

/// Physical modes: moduli G_i (Pa) and relaxation times τ_i (s) with the solvent
/// viscosity μ (Pa s), and the reference time that makes them dimensionless.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhysicalSpectrum {
    /// `(G_i [Pa], τ_i [s])`.
    pub modes: Vec<(f64, f64)>,
    /// Solvent viscosity μ (Pa s).
    pub mu: f64,
}

impl PhysicalSpectrum {
    /// Zero-shear viscosity `η₀ = μ + Σ G_i τ_i` (Pa s).
    pub fn zero_shear_viscosity(&self) -> f64 {
        self.mu + self.modes.iter().map(|(g, t)| g * t).sum::<f64>()
    }

    /// The reference time: the viscosity-weighted mean relaxation time
    /// `τ_ref = Σ G_i τ_i² / Σ G_i τ_i` (τ itself for one mode); `None` without polymer.
    pub fn reference_time(&self) -> Option<f64> {
        let (num, den) = self
            .modes
            .iter()
            .fold((0.0, 0.0), |(n, d), (g, t)| (n + g * t * t, d + g * t));
        (den > 0.0).then(|| num / den)
    }

    /// Check every modulus and time; `prefix` names the table (`physical`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        for (i, &(g, t)) in self.modes.iter().enumerate() {
            require(
                &format!("{prefix}.modes[{i}].G"),
                g,
                g > 0.0 && g.is_finite(),
                "a finite modulus > 0 (Pa)",
            )?;
            require(
                &format!("{prefix}.modes[{i}].tau"),
                t,
                t > 0.0 && t.is_finite(),
                "a finite relaxation time > 0 (s)",
            )?;
        }
        Ok(())
    }

    /// The dimensionless modes against the reference time `tau_ref` (s).
    pub fn dimensionless(&self, tau_ref: f64) -> Vec<Mode> {
        let eta0 = self.zero_shear_viscosity();
        self.modes
            .iter()
            .map(|&(g, t)| Mode {
                beta: g * t / eta0,
                ratio: t / tau_ref,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_field_value_and_range() {
        let e = Model::Giesekus { alpha: 1.5 }.validate("fluid").unwrap_err();
        assert_eq!(e.field, "fluid.alpha");
        assert!(e.to_string().contains("1.5") && e.to_string().contains("0 <= alpha <= 1"));
        let e = Model::FeneP { l2: 3.0 }.validate("fluid").unwrap_err();
        assert_eq!(e.field, "fluid.L2");
        assert!(Model::FeneCr { l2: f64::INFINITY }.validate("fluid").is_ok());
        let e = Model::PttLinear { epsilon: -0.1 }.validate("fluid").unwrap_err();
        assert_eq!(e.field, "fluid.epsilon");
        let e = Model::PttExponential { epsilon: f64::NAN }
            .validate("fluid")
            .unwrap_err();
        assert_eq!(e.field, "fluid.epsilon");
        let r = Rheology {
            model: Model::OldroydB,
            modes: vec![Mode { beta: 0.6, ratio: 1.0 }, Mode { beta: 0.4, ratio: 0.1 }],
        };
        assert_eq!(r.validate("fluid").unwrap_err().field, "fluid.modes");
        let r = Rheology {
            model: Model::OldroydB,
            modes: vec![Mode { beta: 0.2, ratio: 0.0 }],
        };
        assert_eq!(r.validate("fluid").unwrap_err().field, "fluid.modes[0].ratio");
    }

    #[test]
    fn rest_is_an_equilibrium_of_every_model() {
        let i3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for m in [
            Model::OldroydB,
            Model::Giesekus { alpha: 0.3 },
            Model::PttLinear { epsilon: 0.2 },
            Model::PttExponential { epsilon: 0.2 },
            Model::FeneP { l2: 50.0 },
            Model::FeneCr { l2: 50.0 },
        ] {
            let r = m.rate(0.7, &i3, &[[0.0; 3]; 3]);
            assert!(r.iter().flatten().all(|v| *v == 0.0), "{m}");
            let (ca, ci) = m.stress_coefficients(3.0);
            assert_eq!(ca - ci, 0.0, "{m}: stress at rest");
        }
    }

    #[test]
    fn physical_spectrum_conversion() {
        // One mode: τ_ref = τ, β = Gτ/(μ + Gτ), ratio 1 — the paper's conversion.
        let s = PhysicalSpectrum {
            modes: vec![(1e5, 1.0)],
            mu: 1e5,
        };
        assert_eq!(s.reference_time(), Some(1.0));
        assert_eq!(s.dimensionless(1.0), vec![Mode { beta: 0.5, ratio: 1.0 }]);
        // Two modes: Σβ = Σ G τ / η0 and the weighted mean time.
        let s = PhysicalSpectrum {
            modes: vec![(1e4, 2.0), (1e5, 0.1)],
            mu: 1e3,
        };
        let t = s.reference_time().unwrap();
        assert!((t - (1e4 * 4.0 + 1e5 * 0.01) / (2e4 + 1e4)).abs() < 1e-15);
        let m = s.dimensionless(t);
        assert!((m[0].beta + m[1].beta - 3e4 / 3.1e4).abs() < 1e-15);
        assert!((m[0].ratio / m[1].ratio - 20.0).abs() < 1e-12);
        assert_eq!(s.validate("physical"), Ok(()));
        let bad = PhysicalSpectrum {
            modes: vec![(-1.0, 1.0)],
            mu: 1.0,
        };
        assert_eq!(bad.validate("physical").unwrap_err().field, "physical.modes[0].G");
    }
}
