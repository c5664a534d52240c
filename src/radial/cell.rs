//! One bubble and its fluid in radial symmetry: kinematics, the integrated
//! momentum balance and the diffusion kernel, for spheres and circles alike.
//!
//! With size `s` (`v = R³` for a sphere, `a = πR²` for a circle) and the
//! Lagrangian coordinate `x` (`r³ = v + x`, or `πr² = a + x`), incompressible
//! radial flow gives the principal stretch rates at a material point
//!
//! ```text
//! L_rr = −((d−1)/d) ṡ/(x + s),    L_θθ = (1/d) ṡ/(x + s)          (d = 3: eqs 27, 34–35)
//! ```
//!
//! and integrating the radial momentum balance (12) from the bubble surface
//! (traction (16)) to the outer edge of the fluid (ambient traction, or decay
//! at infinity) gives the growth law
//!
//! ```text
//! c_d (1−β) (ṡ/s) X/(X+s) = De P_g − (d−1)/(Γ R) + ((d−1)/d) β ∫₀^X (A_rr − A_θθ)/(x + s) dx
//! ```
//!
//! with `c_3 = 4/3`, `c_2 = 1`: eq (33) for spheres in unbounded fluid
//! (X → ∞), and the corrected eqs (23)–(24) for circles (docs/model.md §3.1, §7.2).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::grid::LagrangianGrid;
use crate::physics::params::Dimensionless;

/// Space dimension of a radial cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dimension {
    /// Circular bubble (2-D), size = area `πR²`.
    Circle,
    /// Spherical bubble (3-D), size = `R³` (volume over 4π/3).
    Sphere,
}

impl Dimension {
    /// d.
    pub fn d(self) -> f64 {
        match self {
            Dimension::Circle => 2.0,
            Dimension::Sphere => 3.0,
        }
    }

    /// Radius of a bubble of size `s`.
    pub fn radius(self, s: f64) -> f64 {
        match self {
            Dimension::Circle => (s / PI).sqrt(),
            Dimension::Sphere => s.cbrt(),
        }
    }

    /// Radius of the material point at volume coordinate `x` around a bubble of size `s`.
    pub fn radius_of_point(self, s: f64, x: f64) -> f64 {
        self.radius(s + x)
    }

    /// Size of a bubble of radius `r`.
    pub fn size(self, r: f64) -> f64 {
        match self {
            Dimension::Circle => PI * r * r,
            Dimension::Sphere => r * r * r,
        }
    }

    /// `c_d = 2(d−1)/d`: coefficient of the viscous resistance.
    pub fn viscous_coefficient(self) -> f64 {
        2.0 * (self.d() - 1.0) / self.d()
    }

    /// Diffusion kernel `K(s + x)` of `∂c/∂t = N ∂/∂x (K ∂c/∂x)`: the
    /// Laplacian in the volume coordinate (`9 r⁴` for spheres, `4π r²·π` = `4π(a+x)` for circles).
    pub fn diffusion_kernel(self, s_plus_x: f64) -> f64 {
        match self {
            Dimension::Circle => 4.0 * PI * s_plus_x,
            Dimension::Sphere => 9.0 * s_plus_x.powf(4.0 / 3.0),
        }
    }

    /// `dK/d(s + x)`.
    pub fn diffusion_kernel_derivative(self, s_plus_x: f64) -> f64 {
        match self {
            Dimension::Circle => 4.0 * PI,
            Dimension::Sphere => 12.0 * s_plus_x.cbrt(),
        }
    }

    /// Name used in column labels and summaries.
    pub fn size_label(self) -> &'static str {
        match self {
            Dimension::Circle => "area (units of R0^2)",
            Dimension::Sphere => "volume / (4 pi R0^3 / 3) = R^3",
        }
    }
}

/// A bubble with its fluid: geometry, grid and initial size.
#[derive(Debug, Clone, PartialEq)]
pub struct RadialCell {
    /// Sphere or circle.
    pub dimension: Dimension,
    /// Initial size s₀.
    pub initial_size: f64,
    /// Fluid size X of the momentum balance; `None` for unbounded fluid.
    pub fluid: Option<f64>,
    /// Lagrangian grid of the fluid.
    pub grid: LagrangianGrid,
}

impl RadialCell {
    /// Principal stretch rates `(L_rr, L_θθ)` at `x` for growth rate `ṡ`.
    #[inline]
    pub fn stretch_rates(&self, s: f64, s_dot: f64, x: f64) -> (f64, f64) {
        let d = self.dimension.d();
        let q = s_dot / (x + s);
        (-(d - 1.0) / d * q, q / d)
    }

    /// Coefficient of `ṡ/s` in the growth law: `c_d (1−β) X/(X+s)`.
    pub fn resistance(&self, s: f64, beta: f64) -> f64 {
        let geometric = self.fluid.map_or(1.0, |x| x / (x + s));
        self.dimension.viscous_coefficient() * (1.0 - beta) * geometric
    }

    /// Relative growth rate `ṡ/s` from the growth law, given P_g and the
    /// stretch integral `I = ∫ (A_rr − A_θθ)/(x + s) dx` of the paper's fluid (for any
    /// other, the polymer's `σ_rr − σ_θθ` over β in place of `A_rr − A_θθ`: see
    /// `radial::system`; β is then `Σβ_i` and the solvent `1 − Σβ_i`).
    pub fn relative_growth_rate(&self, s: f64, pg: f64, stretch_integral: f64, fluid: &Dimensionless) -> f64 {
        let d = self.dimension.d();
        let capillary = (d - 1.0) * fluid.inv_capillary() / self.dimension.radius(s);
        let drive = fluid.de * pg - capillary + (d - 1.0) / d * fluid.beta * stretch_integral;
        drive / self.resistance(s, fluid.beta)
    }
}
