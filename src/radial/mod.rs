//! The radially symmetric models (docs/model.md §2): `spheres`, `circles` and `shell`.
//!
//! Each bubble is followed in a Lagrangian "volume" coordinate `x`, the fluid
//! volume (or area) between the bubble surface and a material point, so that
//! `κ r^d = s + x` with `s` the bubble size (`v = R³` for spheres, `a = πR²` for
//! circles). In this coordinate the upper-convected derivative of (13) becomes
//! an ordinary time derivative at fixed `x` (eqs 34–35), and the method of lines
//! turns each model into a stiff ODE system whose Jacobian is tridiagonal plus
//! low rank, integrated by [`crate::ode`].

pub mod cell;
pub mod circles;
pub mod closed_form;
pub mod grid;
pub mod shell;
pub mod spheres;
pub(crate) mod system;

use crate::model::ModelError;
use crate::model::numerics::Numerics;
use crate::physics::constitutive::Rheology;
use crate::physics::params::{Dimensionless, ParamError, require};
use serde::{Deserialize, Serialize};

pub use cell::Dimension;

/// Check the polymer of a 1-D case: the model, the modes, and that the modes carry the
/// groups' β (`Σβ_i = fluid.beta`, as the case file makes them).
pub fn validate_polymer(fluid: &Dimensionless, rheology: &Rheology) -> Result<(), ParamError> {
    rheology.validate("fluid")?;
    if !rheology.modes.is_empty() {
        let total = rheology.beta();
        require(
            "fluid.modes",
            total,
            (total - fluid.beta).abs() <= 1e-12 * fluid.beta.max(1.0),
            &format!("modes whose beta sum to fluid.beta = {}", fluid.beta),
        )?;
    }
    Ok(())
}

/// `spheres`: N spherical bubbles, each in unbounded fluid for the momentum
/// balance, sharing one gas reservoir of fluid volume (4π/3)X (eqs 26–35).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpheresCase {
    /// Fluid groups (N is not used: diffusion is instantaneous).
    pub fluid: Dimensionless,
    /// The polymer: constitutive model and modes (docs/rheology.md). Absent (and not
    /// written to summaries) for the paper's fluid, one Oldroyd-B mode of `fluid.beta`
    /// at the reference time.
    #[serde(default, skip_serializing_if = "Rheology::is_paper_fluid")]
    pub rheology: Rheology,
    /// Initial volumes `v_i = R_i³` (lengths in units of R0).
    pub volumes: Vec<f64>,
    /// Fluid volume of the gas reservoir, X (in units of (4π/3) R0³).
    pub reservoir: f64,
    /// Not part of the paper's model: truncate the polymer stress integral of
    /// eq (33) at this fluid volume around every bubble (the viscous term stays
    /// that of unbounded fluid), i.e. polymer only within `x < elastic_extent`.
    /// This is what a finite Lagrangian grid of fixed extent computes; it is
    /// kept to study the paper's Fig. 13 (see docs/fig13.md). `None`: unbounded.
    #[serde(default)]
    pub elastic_extent: Option<f64>,
}

/// `circles`: N circular bubbles, each in an annulus of fluid area X_i, with
/// instantaneous diffusion (the 2-D analogue of `spheres`, eqs 23–24 corrected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CirclesCase {
    /// Fluid groups (N is not used).
    pub fluid: Dimensionless,
    /// The polymer: constitutive model and modes (docs/rheology.md). Absent (and not
    /// written to summaries) for the paper's fluid, one Oldroyd-B mode of `fluid.beta`
    /// at the reference time.
    #[serde(default, skip_serializing_if = "Rheology::is_paper_fluid")]
    pub rheology: Rheology,
    /// Initial bubble areas `a_i = π R_i²`.
    pub areas: Vec<f64>,
    /// Fluid area of each bubble's annulus, X_i.
    pub fluid_areas: Vec<f64>,
    /// Weight of each bubble in the gas balance (1/12, 1/6 for the hexagonal
    /// domain; 1 for free bubbles). Total gas is `Σ w_i (π a_i + Φ π X_i)`.
    pub weights: Vec<f64>,
}

/// `shell`: one bubble in a finite fluid shell with gas diffusion, polymer
/// stress and surface tension (the cell model of refs \[5\], \[6\]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShellCase {
    /// Fluid groups, with finite N.
    pub fluid: Dimensionless,
    /// The polymer: constitutive model and modes (docs/rheology.md). Absent (and not
    /// written to summaries) for the paper's fluid, one Oldroyd-B mode of `fluid.beta`
    /// at the reference time.
    #[serde(default, skip_serializing_if = "Rheology::is_paper_fluid")]
    pub rheology: Rheology,
    /// Sphere or circle.
    pub dimension: Dimension,
    /// Initial bubble radius (units of R0).
    pub radius: f64,
    /// Fluid volume of the shell (units of (4π/3)R0³ for a sphere; area for a circle).
    pub fluid_size: f64,
}
