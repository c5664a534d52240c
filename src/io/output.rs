//! The files of one run, in its output directory.
//!
//! * `timeseries.csv` — header `t,<columns>`, then one row per sample, written
//!   and flushed as the samples arrive ([`CsvObserver`]), so that a run that
//!   stops early keeps everything computed. Numbers are written in the shortest
//!   form that reads back to the same `f64` ([`format_f64`]); non-finite values
//!   are `inf`, `-inf` and `nan`.
//! * `summary.json` — the inputs as understood (the case, numerics, dimensionless
//!   groups, physical inputs and conversion scales when given), the outcome
//!   (final state, invariants, events, solver statistics, status), the wall time,
//!   the foamgrowth version and the command line ([`Summary`]). Non-finite
//!   numbers are written as the strings `"inf"`, `"-inf"` and `"nan"`, so the
//!   file is always valid JSON ([`JsonSafe`]); [`de_f64`] reads them back.
//!   It is written last, through a temporary file and a rename, and an old one
//!   is removed before a run starts, so a `summary.json` is always the record
//!   of a run that ended and of the `timeseries.csv` beside it (which
//!   `run --resume` relies on).
//!
//! [`run_to_dir`] runs a case and writes both files.

use crate::case::Case;
use crate::case::Resume;
use crate::io::case::{CaseFile, FoamOrigin, PhysicalInput, PlotSpec, group_entries, model_name, physical_entries};
use crate::io::rundir::{self, RunDirError, WriteMode};
use crate::io::units::SiColumns;
use crate::model::ModelError;
use crate::model::numerics::Numerics;
use crate::model::{Collect, Observer, RunOutcome, Tee};
use crate::physics::geometry::HexCell;
use crate::physics::params::Scales;
use serde::ser::{Serialize, SerializeMap, Serializer};
use std::fs::File;
use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Name of the time-series file in a run's directory.
pub const TIMESERIES_FILE: &str = "timeseries.csv";
/// Name of the summary file in a run's directory.
pub const SUMMARY_FILE: &str = "summary.json";

/// The shortest decimal form of `x` that parses back to the same `f64`: plain
/// notation for moderate magnitudes, `1.5e-7` style otherwise, and `inf`,
/// `-inf`, `nan` for non-finite values.
pub fn format_f64(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A number as a CSV cell: [`format_f64`], and empty for NaN (a value that is undefined,
/// e.g. a ratio to a bubble that has dissolved; CSV readers read it as missing).
pub fn csv_cell(x: f64) -> String {
    if x.is_nan() { String::new() } else { format_f64(x) }
}

/// The SHA-256 of `bytes`, as lowercase hex (recorded in `summary.json` for the files it
/// describes, so that `--resume` can tell a changed file).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// An [`Observer`] that writes the time series as CSV, flushing every row. Undefined
/// values (NaN) are written as empty cells; an infinite value is refused (an error).
pub struct CsvObserver<W: Write> {
    out: csv::Writer<W>,
    columns: usize,
}

impl CsvObserver<File> {
    /// Create (or truncate) the file at `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self::new(File::create(path)?))
    }
}

impl<W: Write> CsvObserver<W> {
    /// Write to `w`.
    pub fn new(w: W) -> Self {
        Self {
            out: csv::WriterBuilder::new().flexible(false).from_writer(w),
            columns: 0,
        }
    }

    /// Flush and return the underlying writer.
    pub fn into_inner(self) -> std::io::Result<W> {
        self.out.into_inner().map_err(|e| std::io::Error::other(e.to_string()))
    }
}

fn csv_err(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        k => std::io::Error::other(format!("{k:?}")),
    }
}

impl<W: Write> Observer for CsvObserver<W> {
    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.columns = columns.len();
        let header = std::iter::once("t").chain(columns.iter().map(String::as_str));
        self.out.write_record(header).map_err(csv_err)?;
        self.out.flush()
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        if values.len() != self.columns {
            return Err(std::io::Error::other(format!(
                "time series row at t = {t} has {} values for {} columns",
                values.len(),
                self.columns
            )));
        }
        if let Some(i) = std::iter::once(t)
            .chain(values.iter().copied())
            .position(f64::is_infinite)
        {
            return Err(std::io::Error::other(format!(
                "time series row at t = {t}: column {i} is not finite; a run never writes an infinite value"
            )));
        }
        let row = std::iter::once(t).chain(values.iter().copied()).map(csv_cell);
        self.out.write_record(row).map_err(csv_err)?;
        self.out.flush()
    }
}

// ---------------------------------------------------------------------------
// JSON with non-finite numbers (the codec is `model::json`).

pub use crate::model::json::{JsonSafe, de_f64, de_f64_vec, to_json_pretty};

/// Write `value` to `path` as pretty-printed JSON, non-finite numbers as strings.
///
/// The text goes to `<path>.tmp` first and is then renamed to `path`, so that a
/// run killed while writing never leaves a truncated file at `path`; if writing fails
/// (a full disk) the temporary file is removed ([`crate::model::write_atomically`]).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> std::io::Result<()> {
    let mut text = to_json_pretty(value).map_err(std::io::Error::other)?;
    text.push('\n');
    crate::model::write_atomically(path, text.as_bytes())
}

// ---------------------------------------------------------------------------
// Runs and their summaries.

/// Which member of a sweep a run is.
#[derive(Debug, Clone, PartialEq)]
pub struct MemberInfo {
    /// Index in the sweep (from 0).
    pub index: usize,
    /// Label, e.g. `beta=0.8333_De=1.5`.
    pub label: String,
    /// The swept parameters (dotted paths) and their values for this member.
    pub params: Vec<(String, toml::Value)>,
}

/// Where a run comes from, recorded in its summary, and what it may do with the results
/// already in its directory.
#[derive(Debug, Clone, Copy)]
pub struct RunContext<'a> {
    /// The command line that started the program.
    pub command_line: &'a [String],
    /// The sweep member, if the run is one.
    pub member: Option<&'a MemberInfo>,
    /// Fresh, replace or resume ([`WriteMode`]).
    pub mode: WriteMode,
    /// Seconds of wall time between checkpoints of a long run.
    pub checkpoint_every: f64,
}

impl Default for RunContext<'_> {
    fn default() -> Self {
        Self {
            command_line: &[],
            member: None,
            mode: WriteMode::Fresh,
            checkpoint_every: crate::model::DEFAULT_CHECKPOINT_SECONDS,
        }
    }
}

/// Runs a case, streaming to the observer, continuing from a verified checkpoint when
/// given: [`model_runner`], or a fake in tests.
pub type Runner<'a> =
    &'a (dyn Fn(&CaseFile, &mut dyn Observer, Option<Resume>) -> Result<RunOutcome, ModelError> + Sync);

/// The real runner: [`Case::run_from`] with the case's numerics.
pub fn model_runner(
    case: &CaseFile,
    observer: &mut dyn Observer,
    resume: Option<Resume>,
) -> Result<RunOutcome, ModelError> {
    case.case.run_from(&case.numerics, observer, resume)
}

/// How a run's record came about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Origin {
    /// Run from t = 0.
    Ran,
    /// Continued from the checkpoint, which was at time `t`.
    Resumed {
        /// Time of the checkpoint.
        t: f64,
    },
    /// Not run: the directory held a finished run of the same input (`--resume`).
    Reused,
}

/// Why a run produced no outcome.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The model returned an error.
    #[error("{0}")]
    Model(String),
    /// The model panicked (a bug): the panic message.
    #[error("panic: {0}")]
    Panic(String),
}

/// The result of [`run_to_dir`].
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The outcome, or why there is none.
    pub outcome: Result<RunOutcome, RunError>,
    /// Every sample delivered (also written to `timeseries.csv`).
    pub series: Collect,
    /// Wall-clock time of the run, seconds.
    pub wall_time_s: f64,
    /// The output directory.
    pub dir: PathBuf,
    /// Run, resumed or reused.
    pub origin: Origin,
}

impl RunRecord {
    /// `completed`, `dissolved`, `interrupted`, `failed` (see [`crate::model::RunStatus`]), `error` (no
    /// outcome) or `panic`.
    pub fn status(&self) -> &'static str {
        match &self.outcome {
            Ok(o) => o.status.name(),
            Err(RunError::Model(_)) => "error",
            Err(RunError::Panic(_)) => "panic",
        }
    }

    /// The diagnostic of a run that did not complete (empty otherwise).
    pub fn message(&self) -> String {
        match &self.outcome {
            Ok(o) => o.status.message(),
            Err(e) => e.to_string(),
        }
    }

    /// True when the run reached its final time.
    pub fn completed(&self) -> bool {
        self.status() == "completed"
    }

    /// True when the run's result stands: completed, or a stated physical end.
    pub fn finished(&self) -> bool {
        self.outcome.as_ref().is_ok_and(|o| o.status.finished())
    }
}

/// Output that could not be written, or a directory the run may not write.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written.
    #[error("writing `{}`: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The directory is locked by another process, or holds results this run may not
    /// overwrite ([`crate::io::rundir`]). Nothing was written.
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// `--resume` was refused: the checkpoint cannot be used. Nothing was written.
    #[error("cannot resume: {0}")]
    Resume(String),
}

impl OutputError {
    /// Attach `path` to an I/O error.
    pub fn at(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
        move |source| OutputError::Write {
            path: path.to_path_buf(),
            source,
        }
    }

    /// True when the run was refused before it wrote anything (a locked directory, results
    /// it may not overwrite, a checkpoint it may not use): invalid input rather than a failure.
    pub fn is_refusal(&self) -> bool {
        !matches!(self, OutputError::Write { .. })
    }
}

/// Named numbers, serialized as a JSON object in order.
#[derive(Debug, Clone)]
pub struct Entries(pub Vec<(&'static str, f64)>);

impl Serialize for Entries {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// Swept parameters, serialized as a JSON object in order.
struct Params<'a>(&'a [(String, toml::Value)]);

impl Serialize for Params<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// The physical input of a summary.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PhysicalSummary {
    /// `[physical]` as understood, case-file names, SI units.
    pub input: Entries,
    /// The scales of the conversion.
    pub scales: Scales,
}

impl From<&PhysicalInput> for PhysicalSummary {
    fn from(p: &PhysicalInput) -> Self {
        Self {
            input: Entries(physical_entries(&p.input)),
            scales: p.scales,
        }
    }
}

/// The inputs of a run as understood.
#[derive(serde::Serialize)]
pub struct InputSummary<'a> {
    /// The model input, under `model` = [`Case::name`] ([`crate::case::NamedCase`]).
    #[serde(serialize_with = "named_case")]
    pub case: &'a Case,
    /// The numerics.
    pub numerics: &'a Numerics,
    /// The dimensionless groups, case-file names.
    pub dimensionless: Entries,
    /// The physical input and scales, when given.
    pub physical: Option<PhysicalSummary>,
    /// The hexagonal cell of a `circles` lattice case.
    pub hex_cell: Option<&'a HexCell>,
    /// How the bubbles of a `foam` case were made (given, packed from a seed, a lattice patch).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foam: Option<&'a FoamOrigin>,
    /// The `[plot]` table.
    pub plot: &'a PlotSpec,
}

fn named_case<S: serde::Serializer>(case: &&Case, serializer: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&crate::case::NamedCase(case), serializer)
}

impl<'a> InputSummary<'a> {
    /// The inputs of `case` as understood.
    pub fn of(case: &'a CaseFile) -> Self {
        InputSummary {
            case: &case.case,
            numerics: &case.numerics,
            dimensionless: Entries(group_entries(&case.groups)),
            physical: case.physical.as_ref().map(PhysicalSummary::from),
            hex_cell: case.cell.as_ref(),
            foam: case.foam.as_ref(),
            plot: &case.plot,
        }
    }
}

/// The git revision of the build: `git rev-parse HEAD`, with `-dirty` if tracked files
/// had changes, or `unknown` when not built from a git checkout (see `build.rs`).
pub const GIT_REVISION: &str = env!("FOAMGROWTH_GIT_REVISION");

/// `t` as an RFC 3339 UTC time stamp to the second, `2024-02-29T12:34:56Z` (times before
/// 1970 as 1970-01-01T00:00:00Z). The calendar date of day `z` since 1970-01-01 is
/// found by the era arithmetic of the proleptic Gregorian calendar (400-year eras of
/// 146097 days, years starting on 1 March so that the leap day comes last).
pub fn utc_timestamp(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// A sweep member, as recorded in its summary.
#[derive(serde::Serialize)]
pub struct MemberSummary<'a> {
    /// Index in the sweep.
    pub index: usize,
    /// Label.
    pub label: &'a str,
    /// Swept parameters and values.
    #[serde(serialize_with = "ser_params")]
    pub parameters: &'a [(String, toml::Value)],
}

fn ser_params<S: Serializer>(p: &&[(String, toml::Value)], s: S) -> Result<S::Ok, S::Error> {
    Params(p).serialize(s)
}

/// The contents of `summary.json`.
#[derive(serde::Serialize)]
pub struct Summary<'a> {
    /// Version of the crate that wrote the file.
    pub foamgrowth_version: &'static str,
    /// The git revision the binary was built from ([`GIT_REVISION`]).
    pub git_revision: &'static str,
    /// [`crate::model::NUMERICS_REVISION`] of the program that made the results.
    pub numerics_revision: &'static str,
    /// When the summary was written, UTC, RFC 3339 ([`utc_timestamp`]).
    pub written_utc: String,
    /// Cores of the host (`std::thread::available_parallelism`; 0 if unknown).
    pub host_cores: usize,
    /// Worker threads of the run's parallel parts (rayon's pool, which faer also uses).
    pub threads: usize,
    /// The command line.
    pub command_line: &'a [String],
    /// The case title.
    pub title: Option<&'a str>,
    /// Model name.
    pub model: &'static str,
    /// The sweep member, if the run is one.
    pub sweep_member: Option<MemberSummary<'a>>,
    /// The inputs as understood.
    pub input: InputSummary<'a>,
    /// See [`RunRecord::status`].
    pub status: &'static str,
    /// Diagnostic of a run that did not complete.
    pub message: Option<String>,
    /// The outcome, if the model returned one.
    pub outcome: Option<&'a RunOutcome>,
    /// With `[physical]`: the final values in SI units, by SI column name (`io::units`).
    pub final_si: Option<Named>,
    /// Wall-clock time of the run, seconds.
    pub wall_time_s: f64,
    /// How the run came about: `ran`, `resumed` (from a checkpoint), or `reused`.
    pub origin: &'static str,
    /// The files of the run, with their digests.
    pub files: FileDigests,
}

/// Named numbers with owned names, serialized as a JSON object in order.
#[derive(Debug, Clone)]
pub struct Named(pub Vec<(String, f64)>);

impl Serialize for Named {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'a> Summary<'a> {
    /// The summary of `record`, a run of `case`.
    pub fn new(case: &'a CaseFile, ctx: &RunContext<'a>, record: &'a RunRecord, files: FileDigests) -> Self {
        let message = record.message();
        Summary {
            foamgrowth_version: env!("CARGO_PKG_VERSION"),
            git_revision: GIT_REVISION,
            numerics_revision: crate::model::NUMERICS_REVISION,
            written_utc: utc_timestamp(std::time::SystemTime::now()),
            host_cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
            threads: rayon::current_num_threads(),
            command_line: ctx.command_line,
            title: case.title.as_deref(),
            model: model_name(&case.case),
            sweep_member: ctx.member.map(|m| MemberSummary {
                index: m.index,
                label: &m.label,
                parameters: &m.params,
            }),
            input: InputSummary::of(case),
            status: record.status(),
            message: (!message.is_empty()).then_some(message),
            outcome: record.outcome.as_ref().ok(),
            final_si: record
                .outcome
                .as_ref()
                .ok()
                .and_then(|o| crate::io::units::si_final(case, o))
                .map(Named),
            wall_time_s: record.wall_time_s,
            origin: match record.origin {
                Origin::Ran => "ran",
                Origin::Resumed { .. } => "resumed",
                Origin::Reused => "reused",
            },
            files,
        }
    }
}

/// The message of a caught panic.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

/// What a run does with its directory, decided before anything is written.
enum Plan {
    /// Nothing to run: the directory holds a finished run of the same input.
    Reuse(Box<RunRecord>),
    /// Run, from the start or from a verified checkpoint.
    Run(Option<Resume>),
}

/// Decide, from what `dir` holds and `mode`, whether to reuse, resume, start, or refuse
/// ([`crate::io::rundir`]). Nothing is written; with [`WriteMode::Replace`] the old run
/// files are removed.
fn plan(case: &CaseFile, dir: &Path, mode: WriteMode) -> Result<Plan, OutputError> {
    match mode {
        WriteMode::Fresh => {
            rundir::require_empty(dir, "")?;
            Ok(Plan::Run(None))
        }
        WriteMode::Replace => {
            rundir::clear(dir)?;
            Ok(Plan::Run(None))
        }
        WriteMode::Resume { or_replace } => {
            if let Ok(record) = crate::io::reuse::load_completed(case, dir, true) {
                return Ok(Plan::Reuse(Box::new(record)));
            }
            let checkpoint = dir.join(crate::io::fields::CHECKPOINT_FILE);
            match case.case.load_checkpoint(&case.numerics, &checkpoint) {
                Ok(Some(resume)) => return Ok(Plan::Run(Some(resume))),
                Ok(None) => {}
                Err(e) if !or_replace => return Err(OutputError::Resume(e.to_string())),
                Err(_) => {}
            }
            if or_replace {
                rundir::clear(dir)?;
            } else {
                let why = if case.case.checkpoints() {
                    " but no checkpoint.json to continue from"
                } else {
                    " that are not a finished run of this input, and this model does not checkpoint"
                };
                rundir::require_empty(dir, why)?;
            }
            Ok(Plan::Run(None))
        }
    }
}

/// Run `case` with `runner` in `dir`, writing `dir/timeseries.csv` as samples arrive and
/// `dir/summary.json` at the end; `extra` also receives the samples (e.g. a progress
/// bar). A model error or panic is recorded in the summary and the returned record; only
/// failures to write output, and refusals, are errors.
///
/// Before anything is written, `dir` is locked against other processes and `ctx.mode`
/// decides what happens to what it already holds ([`crate::io::rundir`]): a refusal (the
/// directory is busy, holds results a fresh run would overwrite, or a `--resume` whose
/// checkpoint fails its checks) leaves every file as it was.
pub fn run_to_dir(
    case: &CaseFile,
    dir: &Path,
    ctx: &RunContext<'_>,
    runner: Runner<'_>,
    extra: Option<&mut dyn Observer>,
) -> Result<RunRecord, OutputError> {
    let _lock = rundir::lock(dir, ctx.command_line)?;
    let resume = match plan(case, dir, ctx.mode)? {
        Plan::Reuse(record) => return Ok(*record),
        Plan::Run(resume) => resume,
    };
    let origin = match &resume {
        Some(Resume::Hex(cp)) => Origin::Resumed { t: cp.state.t },
        None => Origin::Ran,
    };
    // A summary left by an earlier run must not outlive the time series it
    // describes: remove it before that is overwritten.
    let summary_path = dir.join(SUMMARY_FILE);
    match std::fs::remove_file(&summary_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(OutputError::at(&summary_path)(e)),
        _ => {}
    }
    let csv_path = dir.join(TIMESERIES_FILE);
    let mut csv = CsvObserver::create(&csv_path).map_err(OutputError::at(&csv_path))?;
    let mut series = Collect::default();
    let mut profiles = crate::io::profiles::ProfileWriter::new(dir);
    let snapshots_kept = match &resume {
        Some(Resume::Hex(cp)) => cp.progress.snapshots,
        None => 0,
    };
    let mut fields =
        crate::io::fields::FieldWriter::new(dir, snapshots_kept, ctx.checkpoint_every).map_err(OutputError::at(dir))?;
    let start = Instant::now();
    let result = {
        let mut observers: Vec<&mut dyn Observer> = vec![&mut csv, &mut series, &mut profiles, &mut fields];
        if let Some(e) = extra {
            observers.push(e);
        }
        let mut tee = SiColumns::new(case, Tee(observers));
        catch_unwind(AssertUnwindSafe(|| runner(case, &mut tee, resume)))
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    let outcome = match result {
        Ok(Ok(o)) => Ok(o),
        Ok(Err(e)) => Err(RunError::Model(e.to_string())),
        Err(p) => Err(RunError::Panic(panic_message(p.as_ref()))),
    };
    csv.into_inner().map_err(OutputError::at(&csv_path))?;
    let record = RunRecord {
        outcome,
        series,
        wall_time_s,
        dir: dir.to_path_buf(),
        origin,
    };
    let digest = std::fs::read(&csv_path).map_err(OutputError::at(&csv_path))?;
    let files = FileDigests {
        timeseries: FileDigest {
            sha256: sha256_hex(&digest),
        },
    };
    write_json(&summary_path, &Summary::new(case, ctx, &record, files)).map_err(OutputError::at(&summary_path))?;
    Ok(record)
}

/// The SHA-256 of a file the summary describes.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FileDigest {
    /// Lowercase hex.
    pub sha256: String,
}

/// The files `summary.json` describes, with their digests (checked by `--resume`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct FileDigests {
    /// `timeseries.csv`.
    #[serde(rename = "timeseries.csv")]
    pub timeseries: FileDigest,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::RunStatus;
    use crate::model::{InvariantReport, ModelEvent, SolverStats};

    /// A fresh empty directory under the system temp dir.
    pub(crate) fn temp_dir(name: &str) -> PathBuf {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let d = std::env::temp_dir().join(format!(
            "foamgrowth-test-{}-{}-{name}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    /// A fake model: two bubbles growing as 1 + t and 1 + t/2, pressures 1/(1+t) and 2/(2+t).
    pub(crate) fn fake_runner(
        case: &CaseFile,
        o: &mut dyn Observer,
        _: Option<crate::case::Resume>,
    ) -> Result<RunOutcome, ModelError> {
        let columns: Vec<String> = ["size_1", "size_2", "pg_1", "pg_2"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        o.start(&columns)?;
        let mut last = vec![];
        let times = case.numerics.sampling.times(case.numerics.t_end);
        for &t in &times {
            last = vec![1.0 + t, 1.0 + t / 2.0, 1.0 / (1.0 + t), 2.0 / (2.0 + t)];
            o.sample(t, &last)?;
        }
        Ok(RunOutcome {
            size_label: "volume / (4π/3 R0³)".into(),
            columns,
            t_final: *times.last().unwrap_or(&0.0),
            final_values: last,
            invariants: vec![InvariantReport {
                name: "gas_defect".into(),
                description: "relative change of total gas".into(),
                max_abs: 1e-12,
            }],
            events: vec![ModelEvent {
                t: 1.0,
                what: "nothing".into(),
            }],
            solver: SolverStats {
                steps: 10,
                rejected: 1,
                rhs_evaluations: 40,
                jacobians: 10,
            },
            status: RunStatus::Completed,
        })
    }

    #[test]
    fn utc_time_stamps() {
        use std::time::{Duration, UNIX_EPOCH};
        let at = |s: u64| utc_timestamp(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_000_000_000), "2001-09-09T01:46:40Z");
        assert_eq!(at(1_709_210_096), "2024-02-29T12:34:56Z");
        assert_eq!(at(4_102_444_799), "2099-12-31T23:59:59Z");
        // Day by day over four centuries, each date follows the previous one.
        let mut last = (1969, 12, 31);
        for d in 0..146_097u64 {
            let s = at(d * 86_400 + 86_399);
            let ymd = (
                s[..4].parse::<i32>().unwrap(),
                s[5..7].parse::<u32>().unwrap(),
                s[8..10].parse::<u32>().unwrap(),
            );
            let leap = |y: i32| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
            let len = |y: i32, m: u32| match m {
                2 => 28 + u32::from(leap(y)),
                4 | 6 | 9 | 11 => 30,
                _ => 31,
            };
            let next = if last.2 < len(last.0, last.1) {
                (last.0, last.1, last.2 + 1)
            } else if last.1 < 12 {
                (last.0, last.1 + 1, 1)
            } else {
                (last.0 + 1, 1, 1)
            };
            assert_eq!(ymd, next, "{s}");
            assert!(s.ends_with("T23:59:59Z"));
            last = ymd;
        }
    }

    #[test]
    fn format_roundtrips() {
        for x in [
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            1e-300,
            2.5e-5,
            1e15,
            123456.789,
            -7.25e22,
            f64::MIN_POSITIVE,
        ] {
            let s = format_f64(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(format_f64(0.5), "0.5");
        assert_eq!(format_f64(1e-7), "1e-7");
        assert_eq!(format_f64(f64::INFINITY), "inf");
        assert_eq!(format_f64(f64::NEG_INFINITY), "-inf");
        assert_eq!(format_f64(f64::NAN), "nan");
    }

    #[test]
    fn csv_observer_writes_rows() {
        let mut o = CsvObserver::new(Vec::new());
        o.start(&["size_1".into(), "pg_1".into()]).unwrap();
        o.sample(0.0, &[1.0, 0.25]).unwrap();
        o.sample(1e-3, &[1.5, f64::NAN]).unwrap();
        assert!(o.sample(2.0, &[1.0]).is_err());
        // An undefined value is an empty cell; an infinite one is refused, not written.
        let e = o.sample(3.0, &[1.0, f64::INFINITY]).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let text = String::from_utf8(o.into_inner().unwrap()).unwrap();
        assert_eq!(text, "t,size_1,pg_1\n0,1,0.25\n0.001,1.5,\n");
    }

    #[test]
    fn csv_observer_flushes_each_row() {
        let dir = temp_dir("csv");
        let path = dir.join("t.csv");
        let mut o = CsvObserver::create(&path).unwrap();
        o.start(&["a".into()]).unwrap();
        o.sample(0.5, &[2.0]).unwrap();
        // Still open: everything so far is on disk.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,a\n0.5,2\n");
    }

    #[test]
    fn json_with_non_finite_values() {
        #[derive(serde::Serialize)]
        struct S {
            a: f64,
            b: Vec<f64>,
            c: Option<f64>,
            d: (f32, f64),
            e: std::collections::BTreeMap<String, f64>,
        }
        let mut e = std::collections::BTreeMap::new();
        e.insert("x".to_string(), f64::NAN);
        let s = S {
            a: f64::INFINITY,
            b: vec![1.5, f64::NEG_INFINITY],
            c: Some(f64::NAN),
            d: (f32::INFINITY, 2.0),
            e,
        };
        let text = to_json_pretty(&s).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["a"], "inf");
        assert_eq!(v["b"][0], 1.5);
        assert_eq!(v["b"][1], "-inf");
        assert!(v["c"].is_null(), "NaN (undefined) is null");
        assert_eq!(v["d"][0], "inf");
        assert!(v["e"]["x"].is_null());
    }

    #[test]
    fn json_reads_back_non_finite_values() {
        #[derive(serde::Deserialize)]
        struct S {
            #[serde(deserialize_with = "de_f64")]
            a: f64,
            #[serde(deserialize_with = "de_f64_vec")]
            b: Vec<f64>,
        }
        let s: S = serde_json::from_str(r#"{"a": "-inf", "b": [1, -2, 0.5, "inf", "nan", 1e300]}"#).unwrap();
        assert_eq!(s.a, f64::NEG_INFINITY);
        assert_eq!(s.b[..4], [1.0, -2.0, 0.5, f64::INFINITY]);
        assert!(s.b[4].is_nan());
        let s: S = serde_json::from_str(r#"{"a": null, "b": [null]}"#).unwrap();
        assert!(s.a.is_nan() && s.b[0].is_nan());
        for bad in [r#"{"a": "infinity", "b": []}"#, r#"{"a": 1, "b": [true]}"#] {
            assert!(serde_json::from_str::<S>(bad).is_err(), "{bad}");
        }
        // A whole outcome survives the round trip through summary.json's JSON.
        let case = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        let mut outcome = fake_runner(&case, &mut Collect::default(), None).unwrap();
        outcome.invariants[0].max_abs = f64::NAN;
        outcome.final_values[3] = f64::NAN;
        outcome.status = RunStatus::Failed {
            t: 0.1 + 0.2,
            message: "x".into(),
        };
        let back: RunOutcome = serde_json::from_str(&to_json_pretty(&outcome).unwrap()).unwrap();
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x == y || (x.is_nan() && y.is_nan()));
        assert!(same(&back.final_values, &outcome.final_values));
        assert!(back.invariants[0].max_abs.is_nan());
        assert!(matches!(back.status, RunStatus::Failed { t, .. } if t == 0.1 + 0.2));
        assert_eq!(back.events[0].what, "nothing");
    }

    #[test]
    fn a_fresh_run_refuses_earlier_results_and_leaves_them_intact() {
        let dir = temp_dir("occupied");
        let case = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        std::fs::write(dir.join(SUMMARY_FILE), "{\"status\": \"completed\"}").unwrap();
        std::fs::write(dir.join(TIMESERIES_FILE), "t,a\n0,1\n").unwrap();
        let e = run_to_dir(&case, &dir, &RunContext::default(), &fake_runner, None).unwrap_err();
        assert!(e.is_refusal(), "{e}");
        assert!(e.to_string().contains("--force"), "{e}");
        assert_eq!(
            std::fs::read_to_string(dir.join(TIMESERIES_FILE)).unwrap(),
            "t,a\n0,1\n"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap(),
            "{\"status\": \"completed\"}"
        );
    }

    #[test]
    fn run_to_dir_removes_an_old_summary_first() {
        let dir = temp_dir("stale");
        let case = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        std::fs::write(dir.join(SUMMARY_FILE), "{\"status\": \"completed\"}").unwrap();
        let summary = dir.join(SUMMARY_FILE);
        let replace = RunContext {
            mode: WriteMode::Replace,
            ..RunContext::default()
        };
        // While the model runs (and could be killed), no summary describes the new time series.
        let runner =
            |c: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| -> Result<RunOutcome, ModelError> {
                assert!(!summary.exists(), "stale summary during the run");
                fake_runner(c, o, None)
            };
        let rec = run_to_dir(&case, &dir, &replace, &runner, None).unwrap();
        assert!(rec.completed());
        assert!(std::fs::read_to_string(&summary).unwrap().contains("\"outcome\""));
        assert!(!dir.join("summary.json.tmp").exists());
    }

    #[test]
    fn run_to_dir_writes_files() {
        let dir = temp_dir("run");
        let mut case = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        case.numerics.sampling = crate::model::numerics::Sampling::Linear { n: 4 };
        let cl = vec!["foamgrowth".to_string(), "run".to_string()];
        let ctx = RunContext {
            command_line: &cl,
            ..RunContext::default()
        };
        let mut extra = Collect::default();
        let rec = run_to_dir(&case, &dir, &ctx, &fake_runner, Some(&mut extra)).unwrap();
        assert_eq!(rec.status(), "completed");
        assert_eq!(rec.series.t.len(), 5);
        assert_eq!(extra.t.len(), 5);
        let csv = std::fs::read_to_string(dir.join(TIMESERIES_FILE)).unwrap();
        assert_eq!(csv.lines().count(), 6);
        assert!(csv.starts_with("t,size_1,size_2,pg_1,pg_2\n0,1,1,1,1\n"), "{csv}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap()).unwrap();
        assert_eq!(v["status"], "completed");
        assert_eq!(v["model"], "spheres");
        assert_eq!(v["command_line"][1], "run");
        assert_eq!(v["foamgrowth_version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(v["input"]["dimensionless"]["De"], 1.5);
        assert_eq!(v["input"]["dimensionless"]["N"], "inf");
        assert_eq!(v["input"]["case"]["model"], "spheres");
        assert_eq!(v["outcome"]["final_values"][3], 2.0 / 202.0);
        let digest = sha256_hex(&std::fs::read(dir.join(TIMESERIES_FILE)).unwrap());
        assert_eq!(v["files"]["timeseries.csv"]["sha256"], digest.as_str());
        assert_eq!(v["outcome"]["invariants"][0]["name"], "gas_defect");
        assert!(v["wall_time_s"].as_f64().is_some());
        assert!(v["input"]["physical"].is_null());
    }

    #[test]
    fn run_to_dir_records_panics_and_errors() {
        let dir = temp_dir("panic");
        let case = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        let ctx = RunContext::default();
        let panicking =
            |_: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| -> Result<RunOutcome, ModelError> {
                o.start(&["size_1".into()])?;
                o.sample(0.0, &[1.0])?;
                panic!("model bug")
            };
        let rec = run_to_dir(&case, &dir, &ctx, &panicking, None).unwrap();
        assert_eq!(rec.status(), "panic");
        assert_eq!(rec.message(), "panic: model bug");
        assert_eq!(
            std::fs::read_to_string(dir.join(TIMESERIES_FILE)).unwrap(),
            "t,size_1\n0,1\n"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap()).unwrap();
        assert_eq!(v["status"], "panic");
        assert!(v["outcome"].is_null());

        let failing =
            |_: &CaseFile, _: &mut dyn Observer, _: Option<crate::case::Resume>| -> Result<RunOutcome, ModelError> {
                Err(crate::physics::params::ParamError::new("bubbles.volumes", 3, "less").into())
            };
        let replace = RunContext {
            mode: WriteMode::Replace,
            ..ctx
        };
        let rec = run_to_dir(&case, &dir, &replace, &failing, None).unwrap();
        assert_eq!(rec.status(), "error");
        assert!(rec.message().contains("bubbles.volumes"));
    }

    #[test]
    fn summary_of_physical_input() {
        let dir = temp_dir("phys");
        let text = "model = \"spheres\"\n[physical]\nG = 1e5\n[bubbles]\nvolumes = [1]\nreservoir = 3\n";
        let case = crate::io::parse_case(text).unwrap();
        let rec = run_to_dir(&case, &dir, &RunContext::default(), &fake_runner, None).unwrap();
        assert!(rec.completed());
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap()).unwrap();
        assert_eq!(v["input"]["physical"]["input"]["G"], 1e5);
        assert_eq!(v["input"]["physical"]["input"]["D"], "inf");
        assert_eq!(v["input"]["physical"]["scales"]["time"], 1.0);
        assert_eq!(v["input"]["dimensionless"]["beta"], 0.5);
    }

    #[test]
    fn the_summary_names_a_foam_foam_and_a_hex_case_hex() {
        for (model, name) in [("foam", "foam"), ("hex", "hex")] {
            let text =
                format!("model = \"{model}\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = 3.0\n[numerics]\nh = 0.2\n");
            let case = crate::io::parse_case(&text).unwrap();
            let v = serde_json::to_value(JsonSafe(&InputSummary::of(&case))).unwrap();
            assert_eq!(v["case"]["model"], name, "{text}");
            // The rest is the model input's serde form (Γ = ∞ written as "inf").
            assert_eq!(v["case"]["fluid"]["Gamma"], "inf");
            assert!(v["case"]["mesh"]["h"] == 0.2 && v["case"]["cell"].is_object());
        }
    }
}
