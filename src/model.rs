//! What every model run produces, independent of the model: a stream of
//! samples (the time series), and an outcome (final state, invariant errors,
//! events, solver statistics).

use crate::hex::run::HexCase;
use crate::io::output::{de_f64, de_f64_vec};
use crate::physics::params::ParamError;
use crate::radial::{CirclesCase, Numerics, ShellCase, SpheresCase, circles, shell, spheres};
use serde::{Deserialize, Serialize};

pub mod checkpoint;

/// The numerical methods whose results a run records, as a name that every change altering
/// results (an integrator, a tolerance's meaning, a default of the numerics) replaces. It is
/// written into `summary.json`; a finished run is reused instead of run again only by a
/// program with the same value (`io::reuse`), so a new method never silently inherits the
/// numbers of an old one.
pub const NUMERICS_REVISION: &str = "2026-12-17 hex W-method";

/// Write `bytes` to `path` through `<path>.tmp` and a rename, so that `path` is always
/// either the old file or the whole new one. If writing fails (a full disk), the
/// temporary file is removed and `path` is untouched.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Receives the time series as it is computed, so that nothing is lost when a
/// run stops early: the CSV writer and in-memory collectors implement it.
pub trait Observer {
    /// Called once, before the first sample, with the column names (after `t`).
    fn start(&mut self, columns: &[String]) -> std::io::Result<()>;
    /// One row: time and the values of the columns.
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()>;

    /// Spatial fields at time `t` (at `[numerics] profile_times` and at the end
    /// of a run), one [`Profile`] per bubble. Ignored unless overridden.
    fn profiles(&mut self, _t: f64, _profiles: &[Profile]) -> std::io::Result<()> {
        Ok(())
    }

    /// The `index`-th 2-D field snapshot, at time `t` (the hex model, at `[numerics]
    /// profile_times` and at the end; a resumed run continues the numbering). Ignored
    /// unless overridden.
    fn fields(&mut self, _index: usize, _t: f64, _grid: &crate::io::vtu::UnstructuredGrid) -> std::io::Result<()> {
        Ok(())
    }

    /// Where a long run keeps its checkpoint, and whether to resume from it. `None`
    /// (the default): no checkpoints.
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        None
    }

    /// Values that hold for the whole run and that every frame (`.vtu` file) written
    /// from now on carries as field data, such as `length_scale_m` (R0 in metres, see
    /// `io::units`). Given before the first sample. Ignored unless overridden.
    fn run_constants(&mut self, _constants: &[(String, f64)]) -> std::io::Result<()> {
        Ok(())
    }
}

/// Checkpointing of a long run (where, and how often); resuming is decided before the
/// run starts ([`Case::load_checkpoint`], [`Case::run_from`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointSpec {
    /// The checkpoint file.
    pub path: std::path::PathBuf,
    /// Seconds of wall time between checkpoints (one is also written at the end, and on
    /// interruption).
    pub every_seconds: f64,
}

/// Default of [`CheckpointSpec::every_seconds`].
pub const DEFAULT_CHECKPOINT_SECONDS: f64 = 5.0;

/// The fields around one bubble of a radially symmetric model at one time:
/// values at the Lagrangian cell centres, in order of distance from the bubble.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Bubble number (1-based, as in the column names).
    pub bubble: usize,
    /// Lagrangian coordinate x (fluid volume or area between surface and point).
    pub x: Vec<f64>,
    /// Radius r of each point.
    pub r: Vec<f64>,
    /// Named fields at the points (e.g. `A_rr`, `A_tt`, `c`).
    pub fields: Vec<(String, Vec<f64>)>,
}

/// An observer that keeps every sample in memory.
#[derive(Debug, Clone, Default)]
pub struct Collect {
    /// Column names (excluding `t`).
    pub columns: Vec<String>,
    /// Sample times.
    pub t: Vec<f64>,
    /// Rows, one per sample.
    pub rows: Vec<Vec<f64>>,
}

impl Collect {
    /// The time series of column `name`, if present.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

impl Observer for Collect {
    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.columns = columns.to_vec();
        Ok(())
    }
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        self.rows.push(values.to_vec());
        Ok(())
    }
}

/// Several observers fed the same samples.
pub struct Tee<'a>(pub Vec<&'a mut dyn Observer>);

impl Observer for Tee<'_> {
    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.start(columns))
    }
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.sample(t, values))
    }
    fn profiles(&mut self, t: f64, profiles: &[Profile]) -> std::io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.profiles(t, profiles))
    }
    fn fields(&mut self, index: usize, t: f64, grid: &crate::io::vtu::UnstructuredGrid) -> std::io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.fields(index, t, grid))
    }
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        self.0.iter().find_map(|o| o.checkpoint())
    }
    fn run_constants(&mut self, constants: &[(String, f64)]) -> std::io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.run_constants(constants))
    }
}

/// The largest violation seen of one invariant over a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InvariantReport {
    /// Name, e.g. `gas_defect` (the vocabulary is in `docs/outputs.md`).
    pub name: String,
    /// What is measured, in words.
    pub description: String,
    /// Largest absolute residual over all samples and steps.
    #[serde(deserialize_with = "de_f64")]
    pub max_abs: f64,
}

/// Something that happened during a run, such as a bubble dissolving away.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelEvent {
    /// Time of the event.
    #[serde(deserialize_with = "de_f64")]
    pub t: f64,
    /// Description.
    pub what: String,
}

/// Integrator statistics.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobians: usize,
}

/// How a run ended.
///
/// Only [`RunStatus::Completed`] says the run reached `t_end`; a physical end before it
/// ([`RunStatus::Dissolved`]) says what happened instead. Every variant but `Completed`
/// carries the time reached: all samples up to it were delivered.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum RunStatus {
    /// Reached the final time.
    Completed,
    /// A physical end before the final time: every bubble dissolved (the 1-D models), or a
    /// bubble of the 2-D cell dissolved, which the cell cannot continue without.
    Dissolved {
        /// Time reached.
        #[serde(deserialize_with = "de_f64")]
        t: f64,
        /// What dissolved.
        message: String,
    },
    /// Stopped by SIGINT or SIGTERM ([`interrupt`]); a long run wrote its checkpoint first.
    Interrupted {
        /// Time reached.
        #[serde(deserialize_with = "de_f64")]
        t: f64,
    },
    /// Stopped early, with a diagnostic.
    Failed {
        /// Time reached.
        #[serde(deserialize_with = "de_f64")]
        t: f64,
        /// What went wrong.
        message: String,
    },
}

impl RunStatus {
    /// `completed`, `dissolved`, `interrupted` or `failed`.
    pub fn name(&self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Dissolved { .. } => "dissolved",
            RunStatus::Interrupted { .. } => "interrupted",
            RunStatus::Failed { .. } => "failed",
        }
    }

    /// True for a run whose result stands: it reached `t_end`, or a stated physical end.
    pub fn finished(&self) -> bool {
        matches!(self, RunStatus::Completed | RunStatus::Dissolved { .. })
    }

    /// What happened, for a run that did not complete (empty otherwise).
    pub fn message(&self) -> String {
        match self {
            RunStatus::Completed => String::new(),
            RunStatus::Dissolved { t, message } => format!("ended at t = {t}: {message}"),
            RunStatus::Interrupted { t } => format!("interrupted at t = {t} (SIGINT or SIGTERM)"),
            RunStatus::Failed { t, message } => format!("stopped at t = {t}: {message}"),
        }
    }
}

/// Interruption by SIGINT or SIGTERM: the program sets the flag ([`interrupt::request`]),
/// and every run loop polls it between steps, ends with [`RunStatus::Interrupted`] and,
/// if it checkpoints, writes its checkpoint first.
pub mod interrupt {
    use std::sync::atomic::{AtomicBool, Ordering};

    static REQUESTED: AtomicBool = AtomicBool::new(false);

    /// Ask every running loop to stop at its next step.
    pub fn request() {
        REQUESTED.store(true, Ordering::SeqCst);
    }

    /// True once an interruption was requested.
    pub fn requested() -> bool {
        REQUESTED.load(Ordering::SeqCst)
    }

    /// Withdraw the request, once the loops it stopped have returned: a process that
    /// goes on after an interrupted run (the Python module) can run again.
    pub fn clear() {
        REQUESTED.store(false, Ordering::SeqCst);
    }
}

/// The outcome of one run.
///
/// Serialized into `summary.json`; deserializing accepts the strings `"inf"`,
/// `"-inf"` and `"nan"` that [`crate::io::output::JsonSafe`] writes for
/// non-finite numbers.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunOutcome {
    /// What the `size_i` columns measure, e.g. `volume / (4π/3 R0³)`.
    pub size_label: String,
    /// Column names of the time series (after `t`).
    pub columns: Vec<String>,
    /// Time of the last sample.
    #[serde(deserialize_with = "de_f64")]
    pub t_final: f64,
    /// Last sample.
    #[serde(deserialize_with = "de_f64_vec")]
    pub final_values: Vec<f64>,
    /// Invariant residuals over the run.
    pub invariants: Vec<InvariantReport>,
    /// Events such as a bubble vanishing.
    pub events: Vec<ModelEvent>,
    /// Integrator statistics.
    pub solver: SolverStats,
    /// Completed or failed.
    pub status: RunStatus,
}

impl RunOutcome {
    /// Final value of column `name`.
    pub fn final_value(&self, name: &str) -> Option<f64> {
        self.columns
            .iter()
            .position(|c| c == name)
            .and_then(|i| self.final_values.get(i).copied())
    }
    /// Largest residual of invariant `name`.
    pub fn invariant(&self, name: &str) -> Option<f64> {
        self.invariants.iter().find(|i| i.name == name).map(|i| i.max_abs)
    }
}

/// Any case: the three 1-D models and the 2-D hexagonal array.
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

/// A case that cannot be run, or output that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Bad input.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The observer failed (e.g. disk full).
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
    /// The initial mesh could not be made.
    #[error("meshing: {0}")]
    Mesh(String),
    /// A checkpoint cannot be used.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

impl Case {
    /// The model's name as in the case file (`model = "hex"`).
    pub fn name(&self) -> &'static str {
        match self {
            Case::Spheres(_) => "spheres",
            Case::Circles(_) => "circles",
            Case::Shell(_) => "shell",
            Case::Hex(_) => "hex",
        }
    }

    /// The columns of the time series a run of this case writes (after `t`).
    pub fn columns(&self) -> Vec<String> {
        match self {
            Case::Spheres(c) => crate::radial::system::columns(c.volumes.len(), false),
            Case::Circles(c) => crate::radial::system::columns(c.areas.len(), false),
            Case::Shell(_) => crate::radial::system::columns(1, true),
            Case::Hex(c) => crate::hex::run::columns(c.cell.bubbles()),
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

/// The size of a run, estimated before it allocates ([`Case::estimate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeEstimate {
    /// Unknowns of the discrete problem.
    pub unknowns: f64,
    /// Memory of the dominant allocations, bytes.
    pub bytes: f64,
    /// The case-file fields that set the size.
    pub fields: &'static str,
}
