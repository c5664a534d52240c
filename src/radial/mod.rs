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

pub use crate::model::{Case, ModelError};
use crate::physics::constitutive::Rheology;
use crate::physics::params::{Dimensionless, ParamError, require};
use serde::{Deserialize, Serialize};

pub use cell::Dimension;

/// When samples of the time series are taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sampling {
    /// `n` + 1 equally spaced times from 0 to `t_end`.
    Linear {
        /// Number of intervals.
        n: usize,
    },
    /// 0, then `n` logarithmically spaced times from `t_first` to `t_end`.
    Log {
        /// Number of logarithmic samples.
        n: usize,
        /// First positive sample time.
        t_first: f64,
    },
    /// Exactly these times (ascending, within `[0, t_end]`).
    Times {
        /// The times.
        times: Vec<f64>,
    },
}

impl Sampling {
    /// The sample times for a run to `t_end`, always starting at 0 and ending at `t_end`.
    pub fn times(&self, t_end: f64) -> Vec<f64> {
        let mut t: Vec<f64> = match self {
            Sampling::Linear { n } => (0..=*n).map(|i| t_end * i as f64 / *n as f64).collect(),
            Sampling::Log { n, t_first } => {
                let mut v = vec![0.0];
                let (a, b) = (t_first.ln(), t_end.ln());
                let m = (*n).max(2);
                v.extend((0..m).map(|i| (a + (b - a) * i as f64 / (m - 1) as f64).exp()));
                v
            }
            Sampling::Times { times } => {
                let mut v = vec![0.0];
                v.extend(times.iter().copied().filter(|&x| x > 0.0 && x < t_end));
                v
            }
        };
        t.retain(|&x| x <= t_end);
        if t.last().is_none_or(|&l| l < t_end) {
            t.push(t_end);
        }
        t.dedup();
        t
    }
}

/// Discretisation and integration settings shared by the 1-D models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Numerics {
    /// Lagrangian cells across the fluid around each bubble.
    pub cells: usize,
    /// Relative tolerance of the integrator's error control.
    pub rtol: f64,
    /// Absolute tolerance of the integrator's error control.
    pub atol: f64,
    /// Final time (dimensionless, in units of τ).
    pub t_end: f64,
    /// When samples are written.
    pub sampling: Sampling,
    /// Step budget; a run that exhausts it stops with a diagnostic.
    pub max_steps: usize,
    /// Unbounded fluid (spheres): the grid reaches this many times the largest
    /// size a bubble can reach, and the tail beyond is closed analytically.
    pub far_field: f64,
    /// Grid clustering at the bubble surface: cells grow geometrically from the
    /// surface, the first being about `cluster` × (uniform cell) wide. 1 = uniform
    /// in the logarithmic coordinate; smaller resolves thinner boundary layers.
    pub cluster: f64,
    /// Times at which the radial fields (A, c) are written, besides the end of
    /// the run (`profiles.csv`, and `profiles/*.vtu` for ParaView).
    pub profile_times: Vec<f64>,
    /// Largest memory a run may need, MiB: a case whose size estimate exceeds it is
    /// refused before anything is allocated (`Case::check_size`).
    pub memory_limit_mb: f64,
}

/// Default of [`Numerics::memory_limit_mb`]: 4 GiB.
pub const DEFAULT_MEMORY_LIMIT_MB: f64 = 4096.0;

impl Default for Numerics {
    fn default() -> Self {
        Self {
            cells: 64,
            rtol: 1e-6,
            atol: 1e-9,
            t_end: 200.0,
            sampling: Sampling::Log { n: 200, t_first: 1e-3 },
            max_steps: 200_000,
            far_field: 1e4,
            cluster: 1.0,
            profile_times: vec![],
            memory_limit_mb: DEFAULT_MEMORY_LIMIT_MB,
        }
    }
}

impl Numerics {
    /// Check ranges; `prefix` names the case-file table.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |n: &str| format!("{prefix}.{n}");
        if self.cells < 4 || self.cells > 100_000 {
            return Err(ParamError::new(f("cells"), self.cells, "an integer from 4 to 100000"));
        }
        require(
            &f("rtol"),
            self.rtol,
            self.rtol > 1e-14 && self.rtol < 1.0,
            "a number in (1e-14, 1)",
        )?;
        require(
            &f("atol"),
            self.atol,
            self.atol > 0.0 && self.atol < 1.0,
            "a number in (0, 1)",
        )?;
        require(
            &f("t_end"),
            self.t_end,
            self.t_end > 0.0 && self.t_end.is_finite(),
            "a finite time > 0",
        )?;
        require(
            &f("far_field"),
            self.far_field,
            self.far_field >= 10.0 && self.far_field.is_finite(),
            "a finite number >= 10",
        )?;
        require(
            &f("cluster"),
            self.cluster,
            self.cluster > 0.0 && self.cluster <= 1.0,
            "a number in (0, 1]",
        )?;
        for (i, &t) in self.profile_times.iter().enumerate() {
            require(
                &format!("{prefix}.profile_times[{i}]"),
                t,
                t >= 0.0 && t <= self.t_end,
                "times in [0, t_end]",
            )?;
        }
        require(
            &f("memory_limit_mb"),
            self.memory_limit_mb,
            self.memory_limit_mb >= 1.0 && self.memory_limit_mb.is_finite(),
            "a finite number of MiB >= 1",
        )?;
        if self.max_steps == 0 {
            return Err(ParamError::new(f("max_steps"), 0, "an integer >= 1"));
        }
        match &self.sampling {
            Sampling::Linear { n } | Sampling::Log { n, .. } if *n == 0 => {
                return Err(ParamError::new(f("sampling.n"), n, "an integer >= 1"));
            }
            Sampling::Log { t_first, .. } => require(
                &f("sampling.t_first"),
                *t_first,
                *t_first > 0.0 && *t_first < self.t_end,
                "a time in (0, t_end)",
            )?,
            Sampling::Times { times } => {
                for &t in times {
                    require(
                        &f("sampling.times"),
                        t,
                        t >= 0.0 && t <= self.t_end,
                        "times in [0, t_end]",
                    )?;
                }
            }
            _ => {}
        }
        Ok(())
    }
}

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
