//! Reproduction of the paper: every figure from the case files under `cases/paper/`,
//! and the report that holds each statement of the paper against what the code computes.
//!
//! The pipeline, each step usable alone:
//!
//! 1. [`plan`] — which figures, which case files, and the distinct runs behind them
//!    (equal runs shared between figures are made once);
//! 2. [`execute`] — the runs, in parallel, longest first; finished runs of unchanged
//!    input are read back instead of recomputed, interrupted hex runs resume;
//! 3. [`figures`] and [`maps`] — PNG and SVG of each figure, the data of each curve as
//!    CSV; the field maps of Figs 11–12 are rasterised by [`fieldmap`];
//! 4. [`claims`] and [`report`] — each statement the paper makes about its figures,
//!    evaluated on the computed results, with the numbers and a verdict.
//!
//! [`reproduce`] runs them all: `foamgrowth paper --out DIR`.

pub mod claims;
pub mod execute;
pub mod fieldmap;
pub mod figures;
pub mod maps;
pub mod plan;
pub mod report;
pub mod results;
pub mod snapshots;

use crate::io::output::{OutputError, Runner};
use execute::{Executed, Hooks};
use plan::{Figure, HexResolution, Plan, PlanError};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What [`reproduce`] did.
#[derive(Debug)]
pub struct Reproduction {
    /// The plan.
    pub plan: Plan,
    /// The resolution overrides applied to the hex runs.
    pub resolution: HexResolution,
    /// The runs.
    pub executed: Executed,
    /// Each figure's files, or why it could not be drawn (plan order).
    pub drawn: Vec<Result<figures::Drawn, String>>,
    /// Each claim's evaluation, as written to `claims.json`.
    pub claims: claims::Stored,
    /// Other reproductions to compare with (their `claims.json`), e.g. at coarser and finer resolutions.
    pub compare: Vec<(PathBuf, claims::Stored)>,
    /// Wall-clock time of the runs, and of the whole reproduction, seconds.
    pub wall_time_s: (f64, f64),
}

/// A reproduction that could not be made at all (a case file is invalid, or the output
/// directory cannot be written). A run that fails or a figure that cannot be drawn is
/// not such an error: it is recorded in [`Reproduction`].
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// A case file could not be read or is invalid.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// Output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The reproduction to compare with cannot be read.
    #[error("--compare: {0}")]
    Compare(String),
}

/// What to reproduce, and how.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Where the case files are; `None`: those built into the binary
    /// ([`plan::EMBEDDED_CASES`], the `cases/paper/` of the build).
    pub cases_dir: Option<PathBuf>,
    /// The figures; all of [`plan::FIGURES`] when empty.
    pub figures: Vec<&'static Figure>,
    /// The output directory.
    pub out: PathBuf,
    /// Resolution overrides of the hex runs.
    pub resolution: HexResolution,
    /// Other reproductions' output directories, whose `claims.json` the report compares with.
    pub compare: Vec<PathBuf>,
}

/// Run the figures of `options` from their case files into `options.out`, draw them,
/// evaluate the claims and write `runs.csv`, `claims.json` and `report.md`.
pub fn reproduce(
    options: &Options,
    command_line: &[String],
    runner: Runner<'_>,
    hooks: &dyn Hooks,
) -> Result<Reproduction, ReproduceError> {
    let start = Instant::now();
    let out = options.out.as_path();
    let all: Vec<&'static Figure> = if options.figures.is_empty() {
        plan::FIGURES.iter().collect()
    } else {
        options.figures.clone()
    };
    options.resolution.validate().map_err(|message| PlanError {
        path: options.cases_dir.clone().unwrap_or_else(|| "cases/paper".into()),
        message,
    })?;
    let compare = options
        .compare
        .iter()
        .map(|dir| claims::Stored::read(dir).map(|c| (dir.clone(), c)))
        .collect::<Result<Vec<_>, String>>()
        .map_err(ReproduceError::Compare)?;
    let mut plan = match &options.cases_dir {
        Some(dir) => Plan::load(dir, &all)?,
        None => Plan::load_embedded(&all)?,
    };
    plan.override_hex(&options.resolution);
    std::fs::create_dir_all(out).map_err(OutputError::at(out))?;
    let executed = execute::execute(&plan, out, command_line, runner, hooks)?;
    let runs_s = start.elapsed().as_secs_f64();
    write_runs_table(&plan, &executed, &out.join(RUNS_TABLE))?;
    let results = results::Results {
        plan: &plan,
        executed: &executed,
    };
    let drawn = plan
        .figures
        .iter()
        .map(|f| figures::draw(&results, f, out).map_err(|e| e.to_string()))
        .collect();
    let ids: Vec<&str> = plan.figures.iter().map(|f| f.figure.id).collect();
    let stored = claims::Stored::new(options.resolution, &claims::evaluate(&results, &ids));
    stored.write(out)?;
    let rep = Reproduction {
        wall_time_s: (runs_s, start.elapsed().as_secs_f64()),
        resolution: options.resolution,
        claims: stored,
        compare,
        plan,
        executed,
        drawn,
    };
    write_report(&rep, out, &out.join(REPORT_FILE))?;
    Ok(rep)
}

/// The report in the output directory.
pub const REPORT_FILE: &str = "report.md";

/// Write the report of `rep` (outputs in `out`) to `path`, links relative to it.
pub fn write_report(rep: &Reproduction, out: &Path, path: &Path) -> Result<(), OutputError> {
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(base).map_err(OutputError::at(base))?;
    std::fs::write(path, report::render(rep, out, base)).map_err(OutputError::at(path))
}

/// The table of runs: `runs.csv` in the output directory.
pub const RUNS_TABLE: &str = "runs.csv";

/// Write one row per run: its directory, the figures using it, how it was obtained,
/// its status and wall time.
fn write_runs_table(plan: &Plan, executed: &Executed, path: &Path) -> Result<(), OutputError> {
    let io = |e: csv::Error| OutputError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    w.write_record([
        "run",
        "used_by",
        "model",
        "obtained",
        "status",
        "t_final",
        "wall_time_s",
        "message",
    ])
    .map_err(io)?;
    for (i, run) in plan.runs.iter().enumerate() {
        let r = &executed.runs[i];
        let (t_final, wall) = match &r.record {
            Ok(rec) => (
                rec.outcome
                    .as_ref()
                    .map_or(String::new(), |o| crate::io::output::format_f64(o.t_final)),
                format!("{:.2}", rec.wall_time_s),
            ),
            Err(_) => (String::new(), String::new()),
        };
        let obtained = match &executed.provenance[i] {
            execute::Provenance::Reused => "reused".to_string(),
            execute::Provenance::Resumed => "resumed from checkpoint".to_string(),
            execute::Provenance::Ran(why) => format!("ran ({why})"),
        };
        w.write_record([
            run.name.clone(),
            run.users.join(" "),
            run.member.case.case.name().to_string(),
            obtained,
            r.status().to_string(),
            t_final,
            wall,
            if r.status() == "completed" {
                String::new()
            } else {
                r.message()
            },
        ])
        .map_err(io)?;
    }
    w.flush().map_err(|e| OutputError::Write {
        path: path.to_path_buf(),
        source: e,
    })
}

/// The run directories of a reproduction in `out`.
pub fn runs_dir(out: &Path) -> PathBuf {
    out.join(plan::RUNS_DIR)
}
