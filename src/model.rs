//! What every model run produces, independent of the model: a stream of
//! samples (the time series), and an outcome (final state, invariant errors,
//! events, solver statistics).
//!
//! These are the contracts every model shares, and nothing here knows a model
//! (ARCHITECTURE.md, "Layers"): the [`Observer`] a run streams to, its [`RunOutcome`],
//! the [`numerics`] it is given, the [`frame`]s of its fields, the [`json`] codec of its
//! records and the sealed [`checkpoint`] files. Which model a case runs, and the dispatch
//! to it, is `crate::case`.

use crate::physics::params::ParamError;
use json::{de_f64, de_f64_vec};
use serde::{Deserialize, Serialize};

pub mod checkpoint;
pub mod frame;
pub mod json;
pub mod numerics;

/// The numerical methods whose results a run records, as a name that every change altering
/// results (an integrator, a tolerance's meaning, a default of the numerics) replaces. It is
/// written into `summary.json`; a finished run is reused instead of run again only by a
/// program with the same value (`io::reuse`), so a new method never silently inherits the
/// numbers of an old one.
pub const NUMERICS_REVISION: &str = "2026-12-18 hex W-method, dense output, bordered stage refinement";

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
    fn fields(&mut self, _index: usize, _t: f64, _grid: &frame::UnstructuredGrid) -> std::io::Result<()> {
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
/// run starts (`case::Case::load_checkpoint`, `case::Case::run_from`).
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
    fn fields(&mut self, index: usize, t: f64, grid: &frame::UnstructuredGrid) -> std::io::Result<()> {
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

/// Integrator statistics (defined with the integrators, in [`crate::ode`]).
pub use crate::ode::SolverStats;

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
/// `"-inf"` and `"nan"` that [`json::JsonSafe`] writes for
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

/// The size of a run, estimated before it allocates (`case::Case::estimate`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeEstimate {
    /// Unknowns of the discrete problem.
    pub unknowns: f64,
    /// Memory of the dominant allocations, bytes.
    pub bytes: f64,
    /// The case-file fields that set the size.
    pub fields: &'static str,
}
