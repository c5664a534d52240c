//! The numerics every run is given: the end time, the sampling of its time series, the
//! tolerances, the step and memory budgets, and the 1-D models' grid. Model-neutral: the
//! 1-D models read `cells`, `far_field` and `cluster`, the hex model its own mesh settings
//! besides these, and every model validates them through [`Numerics::validate`].

use crate::physics::params::{ParamError, require};
use serde::{Deserialize, Serialize};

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

/// Discretisation and integration settings shared by every model (the grid ones by the
/// 1-D models).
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
