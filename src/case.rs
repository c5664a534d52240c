//! A case: the input of any one of the models, and the dispatch of everything a run does
//! (validation, the size estimate, running, resuming from a checkpoint) to its model.
//!
//! This is the one place that knows every model. It sits above them (`radial`, `hex`) and
//! below the readers and writers (`io`), so the contracts every model shares (`model`:
//! observer, outcome, events, numerics) know no model, and no model knows another
//! (ARCHITECTURE.md, "Layers").

use crate::hex::run::HexCase;
use crate::model::numerics::Numerics;
use crate::model::{ModelError, Observer, RunOutcome, RunStatus, SizeEstimate};
use crate::physics::params::ParamError;
use crate::radial::{CirclesCase, ShellCase, SpheresCase, circles, shell, spheres};
use serde::{Deserialize, Serialize};

/// Any case: the three 1-D models and the 2-D model, whose cell is the hexagonal array's
/// symmetry cell (`model = "hex"`) or a doubly periodic foam (`model = "foam"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum Case {
    /// See [`SpheresCase`].
    Spheres(SpheresCase),
    /// See [`CirclesCase`].
    Circles(CirclesCase),
    /// See [`ShellCase`].
    Shell(ShellCase),
    /// See [`HexCase`].
    Hex(HexCase),
}

/// A case as `summary.json` records it (`input.case`): the fields of its model's input
/// under `model` = [`Case::name`], so that a foam reads `"foam"` (the serde form of
/// [`Case`] itself is tagged by variant, and a foam is the 2-D model's variant, `"hex"`).
pub struct NamedCase<'a>(pub &'a Case);

impl Serialize for NamedCase<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Tagged<'a, T: Serialize> {
            model: &'static str,
            #[serde(flatten)]
            input: &'a T,
        }
        let model = self.0.name();
        match self.0 {
            Case::Spheres(c) => Tagged { model, input: c }.serialize(serializer),
            Case::Circles(c) => Tagged { model, input: c }.serialize(serializer),
            Case::Shell(c) => Tagged { model, input: c }.serialize(serializer),
            Case::Hex(c) => Tagged { model, input: c }.serialize(serializer),
        }
    }
}

impl Case {
    /// The model's name as in the case file (`model = "hex"`; `"foam"` for the 2-D model
    /// on a periodic cell).
    pub fn name(&self) -> &'static str {
        match self {
            Case::Spheres(_) => "spheres",
            Case::Circles(_) => "circles",
            Case::Shell(_) => "shell",
            Case::Hex(c) if c.cell.is_periodic() => "foam",
            Case::Hex(_) => "hex",
        }
    }

    /// The columns of the time series a run of this case writes (after `t`).
    pub fn columns(&self) -> Vec<String> {
        match self {
            Case::Spheres(c) => crate::radial::system::columns(c.volumes.len(), false),
            Case::Circles(c) => crate::radial::system::columns(c.areas.len(), false),
            Case::Shell(_) => crate::radial::system::columns(1, true),
            Case::Hex(c) => crate::hex::run::Layout::of(&c.cell).columns(),
        }
    }

    /// Validate every input; errors name the case-file field.
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            Case::Spheres(c) => spheres::validate(c),
            Case::Circles(c) => circles::validate(c),
            Case::Shell(c) => shell::validate(c),
            Case::Hex(c) => c.validate(),
        }
    }

    /// The column a study of this case looks at by default: the relative size
    /// ratio `rel_ratio_2` with two or more bubbles (the quantity of Fig. 13),
    /// else the bubble size.
    pub fn headline_column(&self) -> &'static str {
        let n = match self {
            Case::Spheres(c) => c.volumes.len(),
            Case::Circles(c) => c.areas.len(),
            Case::Shell(_) => 1,
            Case::Hex(c) if c.cell.is_periodic() => return "size_polydispersity",
            Case::Hex(c) => return if c.cell.bubbles() == 2 { "area_ratio" } else { "area_1" },
        };
        if n > 1 { "rel_ratio_2" } else { "size_1" }
    }

    /// The estimated size of a run, before anything is allocated: the memory of its
    /// dominant allocations, and the case-file fields that set it.
    pub fn estimate(&self, numerics: &Numerics) -> SizeEstimate {
        // The 1-D models: n bubbles of `cells` cells, two (FENE-P circles: three)
        // log-stretches per mode and cell, the concentration with diffusion; the integrator
        // keeps a few dense blocks of (unknowns × couplings) for the low-rank part of the
        // Jacobian (ode::linalg).
        let per_cell = |r: &crate::physics::constitutive::Rheology, circle: bool| {
            let three = circle && matches!(r.model.effective(), crate::physics::constitutive::Model::FeneP { .. });
            (if three { 3.0 } else { 2.0 }) * r.modes.len().max(1) as f64
        };
        let radial = |n: usize, diffusive: bool, per_cell: f64| {
            let (n, m) = (n as f64, numerics.cells as f64);
            let unknowns = n * (per_cell * m + 1.0) + if diffusive { m + 1.0 } else { 0.0 };
            let couplings = 2.0 * n + 1.0;
            SizeEstimate {
                unknowns,
                bytes: 8.0 * (5.0 * unknowns * couplings + couplings * couplings),
                fields: "bubbles (their number) and numerics.cells",
            }
        };
        match self {
            Case::Spheres(c) => radial(c.volumes.len(), false, per_cell(&c.rheology, false)),
            Case::Circles(c) => radial(c.areas.len(), false, per_cell(&c.rheology, true)),
            Case::Shell(c) => radial(
                1,
                true,
                per_cell(&c.rheology, c.dimension == crate::radial::Dimension::Circle),
            ),
            Case::Hex(c) => {
                let e = c.estimate();
                SizeEstimate {
                    unknowns: e.unknowns,
                    bytes: e.bytes,
                    fields: "numerics.h",
                }
            }
        }
    }

    /// Refuse a case whose [`Case::estimate`] exceeds `numerics.memory_limit_mb`, naming
    /// the fields that set its size and the estimate.
    pub fn check_size(&self, numerics: &Numerics) -> Result<(), ParamError> {
        let e = self.estimate(numerics);
        let mb = e.bytes / (1024.0 * 1024.0);
        if mb.is_finite() && mb <= numerics.memory_limit_mb {
            return Ok(());
        }
        Err(ParamError::new(
            e.fields,
            format!(
                "a problem of about {:.2e} unknowns needing about {mb:.3e} MiB",
                e.unknowns
            ),
            format!(
                "a problem within numerics.memory_limit_mb = {} MiB (make it smaller, or raise the limit \
                 if the machine has the memory)",
                numerics.memory_limit_mb
            ),
        ))
    }

    /// Everything a run checks before it allocates: [`Case::validate`], the numerics, and
    /// the size ([`Case::check_size`]). `foamgrowth check` calls it too, so a case it
    /// accepts is one that runs.
    pub fn preflight(&self, numerics: &Numerics) -> Result<(), ParamError> {
        self.validate()?;
        numerics.validate("numerics")?;
        self.check_size(numerics)
    }

    /// Run the case, streaming samples to `observer`. A run that goes wrong
    /// mid-way returns `Ok` with [`RunStatus::Failed`]: everything
    /// sampled before has been delivered.
    pub fn run(&self, numerics: &Numerics, observer: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
        self.run_from(numerics, observer, None)
    }

    /// [`Case::run`], continuing from `resume` (a checkpoint verified by
    /// [`Case::load_checkpoint`]) when given. A run reports
    /// [`RunStatus::Completed`] only if it reached `numerics.t_end`.
    pub fn run_from(
        &self,
        numerics: &Numerics,
        observer: &mut dyn Observer,
        resume: Option<Resume>,
    ) -> Result<RunOutcome, ModelError> {
        self.preflight(numerics)?;
        let mut out = match (self, resume) {
            (Case::Spheres(c), None) => spheres::run(c, numerics, observer),
            (Case::Circles(c), None) => circles::run(c, numerics, observer),
            (Case::Shell(c), None) => shell::run(c, numerics, observer),
            (Case::Hex(c), r) => crate::hex::run::run(c, numerics, observer, r.map(|Resume::Hex(cp)| *cp)),
            (_, Some(_)) => Err(ModelError::Checkpoint(format!(
                "the {} model does not checkpoint: it cannot resume",
                self.name()
            ))),
        }?;
        // (False for a NaN time too.)
        let reached = out.t_final >= numerics.t_end * (1.0 - 1e-12);
        if matches!(out.status, RunStatus::Completed) && !reached {
            out.status = RunStatus::Failed {
                t: out.t_final,
                message: format!(
                    "the run ended at t = {} before numerics.t_end = {}",
                    out.t_final, numerics.t_end
                ),
            };
        }
        Ok(out)
    }

    /// True for the models that write checkpoints (and can resume from one).
    pub fn checkpoints(&self) -> bool {
        matches!(self, Case::Hex(_))
    }

    /// Read the checkpoint at `path` and verify it belongs to this input and holds a
    /// state the run could have reached (integrity, bookkeeping, invariants), before any
    /// output is touched. `Ok(None)`: there is no checkpoint at `path`.
    pub fn load_checkpoint(&self, numerics: &Numerics, path: &std::path::Path) -> Result<Option<Resume>, ModelError> {
        match self {
            Case::Hex(c) if path.exists() => crate::hex::checkpoint::load(c, numerics, path)
                .map(|cp| Some(Resume::Hex(Box::new(cp))))
                .map_err(|e| ModelError::Checkpoint(e.to_string())),
            _ => Ok(None),
        }
    }
}

/// A verified checkpoint to continue a run from ([`Case::load_checkpoint`]).
#[derive(Debug)]
pub enum Resume {
    /// A hex run.
    Hex(Box<crate::hex::checkpoint::Checkpoint>),
}
