//! Input and output: case files, sweeps, time series, summaries, plots.
//!
//! * [`case`] — the TOML case file of one run ([`case::CaseFile`]).
//! * [`schema`] — the JSON Schema of the case file and the reference `docs/cases.md`.
//! * [`sweep`] — a case with a `[sweep]` table: many members, run in parallel,
//!   tabulated in `sweep.csv`.
//! * [`plan`] — a sweep planned for a batch scheduler (a Slurm job array): one input per
//!   member, one member per job, collected into the sweep's `sweep.csv`.
//! * [`output`] — the files of one run: `timeseries.csv` (streamed by
//!   [`output::CsvObserver`]) and `summary.json`.
//! * [`rundir`] — the output directory: one writer at a time, no silent overwrite.
//! * [`reuse`] — a finished run read back instead of run again (`--resume`).
//! * [`plot`] — PNG and SVG plots of runs and sweeps.
//! * [`vtu`] — VTK XML files (`.vtu`, `.pvd`) of fields for ParaView.
//! * [`foam`] — each snapshot's cell repeated over a patch of the foam (`foam.pvd`): the hex
//!   cell reflected through its mirrors, the periodic cell translated by its lattice.
//! * [`histogram`] — the bubble-size histograms of a periodic run (`histogram.csv`, its plot).
//! * [`rheometry`] — `foamgrowth rheometry`: material functions of a fluid as CSV and plots.
//! * [`units`] — SI columns for cases given with `[physical]` inputs.
//!
//! [`parse_input`] and [`load_input`] read either kind of case file.

pub mod case;
pub mod fields;
pub mod foam;
pub mod histogram;
pub mod output;
pub mod plan;
pub mod plot;
pub mod profiles;
pub mod reuse;
pub mod rheometry;
pub mod rundir;
pub mod schema;
pub mod sweep;
pub mod units;
pub mod vtu;

pub use case::{CaseError, CaseFile, DEFAULT_CASE, load_case, parse_case};
pub use sweep::Sweep;

use std::path::Path;

/// A case file: one run, or a sweep of many.
#[derive(Debug, Clone)]
pub enum Input {
    /// A file without `[sweep]`.
    Single(Box<CaseFile>),
    /// A file with `[sweep]`, expanded into its members.
    Sweep(Box<Sweep>),
}

/// Parse and validate a case file, with or without `[sweep]` (every member is validated);
/// relative paths in it (a spectrum file) are the working directory's.
pub fn parse_input(text: &str) -> Result<Input, CaseError> {
    parse_input_at(text, None)
}

/// [`parse_input`] with relative paths resolved against `base` (the case file's directory).
pub fn parse_input_at(text: &str, base: Option<&Path>) -> Result<Input, CaseError> {
    let mut raw = case::parse_raw(text)?;
    raw.base_dir = base.map(Path::to_path_buf);
    if raw.sweep.is_some() {
        Ok(Input::Sweep(Box::new(sweep::expand(text, raw)?)))
    } else {
        Ok(Input::Single(Box::new(case::build_single(raw)?)))
    }
}

/// Read, parse and validate a case file, with or without `[sweep]`; relative paths in it
/// are the case file's directory's.
pub fn load_input(path: impl AsRef<Path>) -> Result<Input, CaseError> {
    let path = path.as_ref();
    parse_input_at(&case::read_text(path)?, Some(&case::case_dir(path)))
}
