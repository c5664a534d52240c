//! The `foamgrowth` command line.
//!
//! ```text
//! foamgrowth run [CASE.toml] [--out DIR] [--resume] [--quiet]
//! foamgrowth run PLAN_DIR [--member K]
//! foamgrowth sweep plan CASE.toml [--out DIR] [--cpus-per-task N] [--time LIMIT] [--partition P]
//! foamgrowth sweep collect PLAN_DIR
//! foamgrowth check [CASE.toml]
//! foamgrowth converge CASE.toml [--quantity COL] [--cells 16,32,..] [--rtols 1e-4,..] [--out FILE]
//! foamgrowth verify [--out FILE]
//! foamgrowth paper [--out DIR] [--cases DIR] [--figures 2,5,..] [--quiet]
//! foamgrowth completions bash|zsh|fish|elvish|powershell
//! global options: [--threads N] [--vtu-format zlib|binary|ascii]
//! foamgrowth schema [--markdown] [--out FILE]
//! ```
//!
//! * `run` runs a case (the embedded [`DEFAULT_CASE`] without `CASE`) into `DIR`
//!   (default `out/<case file stem>`, or `out/default`): `timeseries.csv`,
//!   `summary.json`, `plot.png`, `plot.svg`; a sweep writes `sweep.csv`,
//!   `sweep.png`, `sweep.svg` and `members/<index>_<label>/`. With `--resume`,
//!   a sweep reuses every member whose directory already holds a completed run
//!   of the same member input (its `summary.json`) and runs only the others, so
//!   an interrupted sweep loses nothing already computed
//!   ([`sweep::load_finished`]); it prints how many members were reused. A
//!   single case is always run.
//! * `sweep plan` writes a sweep as a batch job array without running it: one case file
//!   per member in the member directories above, a manifest and a Slurm script;
//!   `run PLAN_DIR --member K` (K defaulting to `SLURM_ARRAY_TASK_ID`) runs one member,
//!   resumably; `sweep collect` writes `sweep.csv` and its plot from the finished members
//!   and lists the others (exit 1 if any) ([`crate::io::plan`], `cli/plan.rs`).
//! * `check` parses and validates the case (every sweep member too) and prints
//!   it as understood, without running; with `--json`, as the `input` of
//!   `summary.json` (every member of a sweep).
//! * `converge` runs a grid study (cells doubling) and a tolerance study of one
//!   final value of a case (of every member of a sweep) and prints Markdown
//!   tables with observed orders ([`crate::study`]).
//! * `paper` regenerates the paper's figures and the report on its statements
//!   ([`crate::paper`]): the distinct runs behind them in parallel (finished runs of
//!   unchanged input are reused, interrupted hex runs resume), each figure as PNG,
//!   SVG and one CSV per curve, `runs.csv` and `report.md`.
//! * `verify` runs every known-answer check of docs/model.md §6–7 ([`crate::verify`])
//!   and prints them as a Markdown table; exit code 1 if one fails.
//! * `completions SHELL` prints a completion script for the shell (clap_complete).
//! * `--threads N` (any command) sizes rayon's global pool, which runs sweep members,
//!   figures' runs and faer's parallel solves; `summary.json` records it. `--vtu-format`
//!   chooses how `.vtu` arrays are stored ([`crate::io::vtu::Encoding`]).
//!
//! Exit codes: 0 success; 1 an error (unreadable file, unwritable output, or a
//! run or sweep member that did not complete); 2 invalid input (the case file,
//! or the command line). Errors are printed to stderr as `error: <message>`.
//! Progress bars go to stderr and are hidden when stderr is not a terminal,
//! when `CI` is set, or with `--quiet`.

use crate::io::case::{CaseError, CaseFile};
use crate::io::output::{self, Origin, OutputError, RunContext, RunRecord, format_f64};
use crate::io::plot::{self, RunPlot};
use crate::io::rundir::WriteMode;
use crate::io::sweep::{self, MemberRun, Sweep};
use crate::io::{DEFAULT_CASE, Input, load_input, parse_input};
use crate::model::{Collect, Observer};
use clap::{Args, CommandFactory, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Bubble growth in viscoelastic polymer foams (Everitt, Harlen & Wilson 2006).
#[derive(Debug, Parser)]
#[command(name = "foamgrowth", version, about)]
pub struct Cli {
    /// Worker threads for the parallel parts (sweep members, the paper's runs, faer's
    /// solvers) [default: one per core].
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// How the arrays of .vtu files are written [default: zlib].
    #[arg(long, global = true, value_enum, value_name = "FORMAT")]
    pub vtu_format: Option<VtuFormat>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// `--vtu-format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VtuFormat {
    /// Base64 binary, zlib-compressed (ParaView's own default).
    Zlib,
    /// Base64 binary, uncompressed.
    Binary,
    /// Text, for reading and diffing.
    Ascii,
}

impl From<VtuFormat> for crate::io::vtu::Encoding {
    fn from(f: VtuFormat) -> Self {
        match f {
            VtuFormat::Zlib => Self::BinaryZlib,
            VtuFormat::Binary => Self::Binary,
            VtuFormat::Ascii => Self::Ascii,
        }
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a case (or a sweep) and write its outputs.
    Run(RunArgs),
    /// Parse and validate a case (every sweep member too) and print it as understood.
    Check(CheckArgs),
    /// Grid and tolerance refinement study of one final value of a case (or of every sweep member).
    Converge(ConvergeArgs),
    /// Run every known-answer check (docs/model.md §6–7) and print the table of docs/verification.md.
    Verify(VerifyArgs),
    /// Refinement study of the 2-D finite-element core (manufactured solutions, radial bubble).
    FemConvergence(FemConvergenceArgs),
    /// Export meshes, data and solutions of the hex cell for the scikit-fem cross-check.
    FemExport(FemExportArgs),
    /// Regenerate every figure of the paper from cases/paper/ and the report on its statements.
    Paper(paper::PaperArgs),
    /// Print a shell completion script (e.g. `foamgrowth completions bash > /etc/bash_completion.d/foamgrowth`).
    Completions(CompletionsArgs),
    /// Print the JSON Schema of the case file (with --markdown, the reference docs/cases.md).
    Schema(SchemaArgs),
    /// The case's fluid in start-up and steady shear, uniaxial and planar extension:
    /// material functions as CSV and plots (docs/rheology.md).
    Rheometry(rheometry::RheometryArgs),
    /// Fit a discrete relaxation spectrum (non-negative least squares) to G'(omega), G''(omega)
    /// from a CSV; print it as `[physical] modes` with the fit error, plot it against the data.
    FitSpectrum(rheometry::FitSpectrumArgs),
    /// A sweep as a batch job array: `plan` writes one input per member and an sbatch
    /// script, `run DIR --member K` runs one member, `collect` writes sweep.csv.
    #[command(subcommand)]
    Sweep(plan::SweepCommand),
}

/// Arguments of `foamgrowth completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Arguments of `foamgrowth fem-convergence`.
#[derive(Debug, Args)]
pub struct FemConvergenceArgs {
    /// Element sizes, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "0.2,0.1,0.05,0.025")]
    pub h: Vec<f64>,
    /// Also write the tables to this file.
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Arguments of `foamgrowth fem-export`.
#[derive(Debug, Args)]
pub struct FemExportArgs {
    /// Element sizes, comma separated (one JSON file each).
    #[arg(long, value_delimiter = ',', default_value = "0.1")]
    pub h: Vec<f64>,
    /// Output directory (where scripts/crosscheck_fem.py looks).
    #[arg(short, long, value_name = "DIR", default_value = "target/fem-export")]
    pub out: PathBuf,
}

/// Arguments of `foamgrowth converge`.
#[derive(Debug, Args)]
pub struct ConvergeArgs {
    /// The case file (TOML), with or without `[sweep]`.
    pub case: PathBuf,
    /// The final column to study [default: rel_ratio_2 with two or more bubbles, else size_1].
    #[arg(short = 'y', long)]
    pub quantity: Option<String>,
    /// Cells per bubble of the grid study (each twice the previous).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64,128,256")]
    pub cells: Vec<usize>,
    /// Relative tolerance of the grid study.
    #[arg(long, default_value_t = 1e-10)]
    pub grid_rtol: f64,
    /// Relative tolerances of the tolerance study (the last is the reference).
    #[arg(long, value_delimiter = ',', default_value = "1e-4,1e-6,1e-8,1e-10")]
    pub rtols: Vec<f64>,
    /// Cells of the tolerance study [default: the case's numerics.cells].
    #[arg(long)]
    pub tol_cells: Option<usize>,
    /// Also write the Markdown report to this file.
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Arguments of `foamgrowth verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Also write the Markdown table to this file.
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Arguments of `foamgrowth run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The case file (TOML); without it, the built-in default case.
    pub case: Option<PathBuf>,
    /// Output directory [default: out/STEM, STEM being the case file's name without extension].
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
    /// Continue what DIR holds: a finished run of the same input is reused, a hex run
    /// continues from DIR/checkpoint.json (after checking it), a sweep reuses its finished
    /// members and resumes the others. Refused, with nothing written, if DIR holds results
    /// that cannot be continued.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace the results already in DIR (only the files a run writes are removed).
    /// Without it, a run refuses a DIR that holds results.
    #[arg(long)]
    pub force: bool,
    /// Seconds of wall time between checkpoints of long (hex) runs; one is also written
    /// at the end and on SIGINT/SIGTERM.
    #[arg(long, value_name = "SECONDS", default_value_t = crate::model::DEFAULT_CHECKPOINT_SECONDS)]
    pub checkpoint_every: f64,
    /// With a plan directory (`foamgrowth sweep plan`) instead of a case file: the member
    /// to run [default: the value of SLURM_ARRAY_TASK_ID].
    #[arg(long, value_name = "K")]
    pub member: Option<usize>,
}

impl RunArgs {
    fn mode(&self) -> WriteMode {
        if self.resume {
            WriteMode::Resume { or_replace: false }
        } else if self.force {
            WriteMode::Replace
        } else {
            WriteMode::Fresh
        }
    }
}

/// Arguments of `foamgrowth check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The case file (TOML); without it, the built-in default case.
    pub case: Option<PathBuf>,
    /// Print the case as understood as JSON (the `input` of summary.json; every member of a sweep).
    #[arg(long)]
    pub json: bool,
}

/// `println!` that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that ignores a closed stdout.
macro_rules! out_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

/// `eprintln!` that ignores a closed stderr.
macro_rules! err {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// Arguments of `foamgrowth schema`.
#[derive(Debug, Args)]
pub struct SchemaArgs {
    /// Print the Markdown reference of the case file (docs/cases.md) instead of the JSON Schema.
    #[arg(long)]
    pub markdown: bool,
    /// Write to this file instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `foamgrowth schema`: the case file's JSON Schema (for editors with TOML schema
/// support, e.g. taplo) or its Markdown reference.
fn schema(args: &SchemaArgs) -> Result<ExitCode, Failure> {
    let mut text = if args.markdown {
        crate::io::schema::case_markdown()
    } else {
        serde_json::to_string_pretty(&crate::io::schema::case_schema()).map_err(Failure::new)?
    };
    if !text.ends_with('\n') {
        text.push('\n');
    }
    match &args.out {
        Some(p) => std::fs::write(p, &text).map_err(|e| Failure::new(format!("writing `{}`: {e}", p.display())))?,
        None => out_raw!("{text}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// Exit code for invalid input.
const INVALID: u8 = 2;

mod paper;
mod plan;
mod rheometry;

/// Exit code of a run stopped by SIGINT or SIGTERM (after writing its checkpoint).
const INTERRUPTED: u8 = 130;

/// Entry point: parse `std::env::args_os()` and run. SIGINT and SIGTERM ask running
/// loops to stop at their next step, writing their checkpoints ([`crate::model::interrupt`]).
pub fn main() -> ExitCode {
    let _ = ctrlc::set_handler(crate::model::interrupt::request);
    run_cli(std::env::args_os())
}

/// Parse `args` (including the program name) and run the command.
pub fn run_cli<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    let command_line: Vec<String> = args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
    let cli = match Cli::try_parse_from(&args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { INVALID } else { 0 });
        }
    };
    if let Some(n) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n.into()).build_global()
    {
        err!("warning: --threads {n}: {e}");
    }
    if let Some(f) = cli.vtu_format {
        crate::io::vtu::set_default_encoding(f.into());
    }
    let result = match cli.command {
        Command::Run(a) => run(&a, &command_line),
        Command::Check(a) => check(&a),
        Command::Converge(a) => converge(&a),
        Command::Verify(a) => verify(&a),
        Command::FemConvergence(a) => fem_convergence(&a),
        Command::FemExport(a) => fem_export(&a),
        Command::Paper(a) => paper::paper(&a, &command_line),
        Command::Completions(a) => {
            use std::io::Write as _;
            let mut stdout = std::io::stdout();
            clap_complete::generate(a.shell, &mut Cli::command(), "foamgrowth", &mut stdout);
            let _ = stdout.flush();
            Ok(ExitCode::SUCCESS)
        }
        Command::Schema(a) => schema(&a),
        Command::Rheometry(a) => rheometry::rheometry(&a),
        Command::FitSpectrum(a) => rheometry::fit_spectrum(&a),
        Command::Sweep(c) => plan::sweep(&c, &command_line),
    };
    match result {
        Ok(code) => code,
        Err(Failure { message, code }) => {
            err!("error: {message}");
            ExitCode::from(code)
        }
    }
}

/// An error to report, with its exit code.
struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    fn new(message: impl std::fmt::Display) -> Self {
        Self {
            message: message.to_string(),
            code: 1,
        }
    }
}

/// Read the case named on the command line (or the default case): the input and
/// the name used for the default output directory.
fn read_input(case: Option<&Path>) -> Result<(Input, String), Failure> {
    match case {
        None => parse_input(DEFAULT_CASE)
            .map(|i| (i, "default".to_string()))
            .map_err(|e| input_failure("default case", &e)),
        Some(p) => {
            let stem = p
                .file_stem()
                .map_or("case".into(), |s| s.to_string_lossy().into_owned());
            load_input(p)
                .map(|i| (i, stem))
                .map_err(|e| input_failure(&p.display().to_string(), &e))
        }
    }
}

fn input_failure(what: &str, e: &CaseError) -> Failure {
    let code = if e.is_invalid_input() { INVALID } else { 1 };
    let message = match e {
        CaseError::Read { .. } => e.to_string(),
        _ => format!("{what}: {e}"),
    };
    Failure { message, code }
}

fn check(args: &CheckArgs) -> Result<ExitCode, Failure> {
    let (input, _) = match read_input(args.case.as_deref()) {
        Ok(v) => v,
        Err(f) => {
            // A fluid the bubble models do not run yet: still show it and its scales.
            if let Some(p) = &args.case
                && !args.json
                && let Ok(fluid) = crate::io::case::load_fluid(p)
                && !fluid.rheology.is_paper_fluid()
            {
                out!("the fluid as understood (it runs in `foamgrowth rheometry`):");
                out_raw!("{fluid}");
            }
            return Err(f);
        }
    };
    if args.json {
        return check_json(&input);
    }
    let name = args
        .case
        .as_ref()
        .map_or("the default case".to_string(), |p| p.display().to_string());
    match input {
        Input::Single(c) => {
            out!("{name}: valid case");
            out_raw!("{c}");
        }
        Input::Sweep(s) => {
            out!("{name}: valid sweep of {} members", s.members.len());
            for k in &s.keys {
                let values: Vec<String> = k
                    .values
                    .iter()
                    .map(|t| {
                        let v: Vec<String> = t.iter().map(sweep::label_value).collect();
                        if v.len() == 1 {
                            v[0].clone()
                        } else {
                            format!("({})", v.join(", "))
                        }
                    })
                    .collect();
                out!("  {} ({} values): {}", k.key, k.values.len(), values.join(", "));
            }
            out!("members:");
            for m in &s.members {
                out!("  {} {}", m.info.index, m.info.label);
            }
            if let Some(m) = s.members.first() {
                out!("member 0 as understood:");
                out_raw!("{}", m.case);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `check --json`: `{title, model, input}` of a single case, `{title, sweep: {keys,
/// members: [{index, label, parameters, title, model, input}]}}` of a sweep, `input` being
/// that of `summary.json` ([`output::InputSummary`]).
fn check_json(input: &Input) -> Result<ExitCode, Failure> {
    use crate::io::case::model_name;
    use serde_json::json;
    let case_json = |c: &CaseFile| -> Result<serde_json::Value, Failure> {
        let input = serde_json::to_value(output::JsonSafe(&output::InputSummary::of(c))).map_err(Failure::new)?;
        Ok(json!({ "title": c.title, "model": model_name(&c.case), "input": input }))
    };
    let value = match input {
        Input::Single(c) => case_json(c)?,
        Input::Sweep(s) => {
            let mut members = vec![];
            for m in &s.members {
                let mut v = case_json(&m.case)?;
                let params: serde_json::Map<String, serde_json::Value> = m
                    .info
                    .params
                    .iter()
                    .map(|(k, v)| {
                        (
                            k.clone(),
                            serde_json::to_value(output::JsonSafe(v)).unwrap_or(serde_json::Value::Null),
                        )
                    })
                    .collect();
                if let Some(o) = v.as_object_mut() {
                    o.insert("index".into(), m.info.index.into());
                    o.insert("label".into(), m.info.label.clone().into());
                    o.insert("parameters".into(), params.into());
                }
                members.push(v);
            }
            let keys: Vec<&str> = s.keys.iter().map(|k| k.key.as_str()).collect();
            json!({ "title": s.title, "sweep": { "keys": keys, "members": members } })
        }
    };
    out!("{}", serde_json::to_string_pretty(&value).map_err(Failure::new)?);
    Ok(ExitCode::SUCCESS)
}

fn write_report(path: Option<&Path>, text: &str) -> Result<(), Failure> {
    out_raw!("{text}");
    if let Some(p) = path {
        std::fs::write(p, text).map_err(|e| Failure::new(format!("writing `{}`: {e}", p.display())))?;
    }
    Ok(())
}

fn converge(args: &ConvergeArgs) -> Result<ExitCode, Failure> {
    use crate::study::ConvergenceReport;
    use rayon::prelude::*;
    let (input, _) = read_input(Some(&args.case))?;
    let members: Vec<(String, CaseFile)> = match input {
        Input::Single(c) => vec![("case".to_string(), *c)],
        Input::Sweep(s) => s.members.into_iter().map(|m| (m.info.label, m.case)).collect(),
    };
    let bad = |field: &str, v: String, allowed: &str| Failure {
        message: format!("invalid `{field}` = {v}: {allowed}"),
        code: INVALID,
    };
    // The study varies numerics.cells and numerics.rtol; a model that does not use cells
    // would report a "converged grid" that nothing varied.
    if let Some((_, c)) = members
        .iter()
        .find(|(_, c)| matches!(c.case, crate::case::Case::Hex(_)))
    {
        return Err(Failure {
            message: format!(
                "`converge` varies numerics.cells, which the {} model does not use: study its resolution with a \
                 [sweep] over numerics.h and numerics.rtol (cases/studies/fig5_beta05_refine_h.toml and \
                 fig5_beta05_refine_rtol.toml, scripts/hex_refinement.py)",
                c.case.name()
            ),
            code: INVALID,
        });
    }
    if args.cells.len() < 3 || args.cells.windows(2).any(|w| w[1] != 2 * w[0]) || args.cells[0] < 4 {
        return Err(bad(
            "--cells",
            format!("{:?}", args.cells),
            "three or more cell counts from 4, each twice the previous",
        ));
    }
    if args.rtols.len() < 2 || args.rtols.iter().any(|r| !(*r > 1e-14 && *r < 1.0)) {
        return Err(bad(
            "--rtols",
            format!("{:?}", args.rtols),
            "two or more tolerances in (1e-14, 1)",
        ));
    }
    if !(args.grid_rtol > 1e-14 && args.grid_rtol < 1.0) {
        return Err(bad(
            "--grid-rtol",
            args.grid_rtol.to_string(),
            "a tolerance in (1e-14, 1)",
        ));
    }
    let quantity = |c: &CaseFile| args.quantity.clone().unwrap_or_else(|| c.case.headline_column().into());
    let pb = progress_bar(
        members.len() as u64,
        show_progress(false),
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} members",
    );
    let reports: Vec<Result<ConvergenceReport, String>> = members
        .par_iter()
        .map(|(_, c)| {
            let tol_cells = args.tol_cells.unwrap_or(c.numerics.cells);
            let r = ConvergenceReport::run(
                &c.case,
                &c.numerics,
                &quantity(c),
                &args.cells,
                args.grid_rtol,
                &args.rtols,
                tol_cells,
            );
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    let mut text = format!("# Convergence study of `{}`\n\n", args.case.display());
    if members.len() == 1 {
        text += &reports[0].as_ref().map_err(Failure::new)?.to_markdown();
    } else {
        let labels: Vec<&str> = members.iter().map(|(l, _)| l.as_str()).collect();
        text += &crate::study::sweep_markdown(&labels, &reports);
    }
    write_report(args.out.as_deref(), &text)?;
    if reports.iter().all(|r| r.is_ok()) {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(Failure::new("some members failed"))
    }
}

fn verify(args: &VerifyArgs) -> Result<ExitCode, Failure> {
    let checks = crate::verify::all();
    let failed = checks.iter().filter(|c| !c.passed).count();
    let text = format!(
        "{}\n{} checks, {} hold, {} fail.\n",
        crate::verify::to_markdown(&checks),
        checks.len(),
        checks.len() - failed,
        failed
    );
    write_report(args.out.as_deref(), &text)?;
    if failed == 0 {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(Failure::new(format!("{failed} checks fail")))
    }
}

fn valid_sizes(h: &[f64]) -> Result<(), Failure> {
    match h.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        Some(v) => Err(Failure {
            message: format!("--h: {v} is not allowed: element sizes must be finite and > 0"),
            code: INVALID,
        }),
        None if h.is_empty() => Err(Failure {
            message: "--h: no element size given".into(),
            code: INVALID,
        }),
        None => Ok(()),
    }
}

fn fem_convergence(args: &FemConvergenceArgs) -> Result<ExitCode, Failure> {
    valid_sizes(&args.h)?;
    let text = crate::verify::manufactured::convergence_report(&args.h);
    write_report(args.out.as_deref(), &text)?;
    Ok(ExitCode::SUCCESS)
}

fn fem_export(args: &FemExportArgs) -> Result<ExitCode, Failure> {
    valid_sizes(&args.h)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Failure::new(format!("{}: {e}", args.out.display())))?;
    for &h in &args.h {
        let export = crate::fem::crosscheck::export(h).map_err(Failure::new)?;
        let path = args.out.join(format!("hex_h{h}.json"));
        let json = serde_json::to_string(&export).map_err(Failure::new)?;
        std::fs::write(&path, json).map_err(|e| Failure::new(format!("{}: {e}", path.display())))?;
        let t = &export.timings;
        out!(
            "h = {h}: {} Stokes unknowns (+ε), {} diffusion unknowns; mesh {:.3} s; Stokes {:.3} s first, {:.3} s again \
             (assembly {:.3}, factor {:.3}, solve {:.3}); diffusion {:.3} s first, {:.3} s again (assembly {:.3}, \
             factor {:.3}, solve {:.3}); identity defect {:.1e} -> {}",
            export.stokes_unknowns,
            export.diffusion_unknowns,
            t.mesh,
            t.stokes_first,
            t.stokes_again,
            t.stokes_phases.assembly,
            t.stokes_phases.factor,
            t.stokes_phases.solve,
            t.diffusion_first,
            t.diffusion_again,
            t.diffusion_phases.assembly,
            t.diffusion_phases.factor,
            t.diffusion_phases.solve,
            export.identity_defect,
            path.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// True when progress should be drawn.
fn show_progress(quiet: bool) -> bool {
    !quiet && std::env::var_os("CI").is_none() && std::io::stderr().is_terminal()
}

fn progress_bar(len: u64, visible: bool, template: &str) -> ProgressBar {
    if !visible {
        return ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
    }
    let pb = ProgressBar::new(len);
    pb.set_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()));
    pb
}

/// Advances a progress bar with each sample.
struct Progress<'a>(&'a ProgressBar);

impl Observer for Progress<'_> {
    fn start(&mut self, _columns: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn sample(&mut self, t: f64, _values: &[f64]) -> std::io::Result<()> {
        self.0.inc(1);
        self.0.set_message(format!("t = {}", short(t)));
        Ok(())
    }
}

fn short(x: f64) -> String {
    sweep::label_value(&toml::Value::Float(x))
}

fn run(args: &RunArgs, command_line: &[String]) -> Result<ExitCode, Failure> {
    if let Some(dir) = args.case.as_deref().filter(|p| p.is_dir()) {
        return plan::run_member(dir, args, command_line);
    }
    if let Some(k) = args.member {
        return Err(Failure {
            message: format!(
                "--member {k}: a member is run from a plan directory written by `foamgrowth sweep plan` \
                 (`foamgrowth run DIR --member K`), not from a case file"
            ),
            code: INVALID,
        });
    }
    let (input, stem) = read_input(args.case.as_deref())?;
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every > 0.0) {
        return Err(Failure {
            message: format!(
                "invalid `--checkpoint-every` = {}: a finite number of seconds > 0",
                args.checkpoint_every
            ),
            code: INVALID,
        });
    }
    let out = args.out.clone().unwrap_or_else(|| Path::new("out").join(&stem));
    let visible = show_progress(args.quiet);
    match input {
        Input::Single(case) => run_single(&case, &out, command_line, visible, args),
        Input::Sweep(s) => run_many(&s, &out, command_line, visible, args),
    }
}

/// A failure to write, or a refusal (exit code 2: nothing was written).
fn output_failure(e: OutputError) -> Failure {
    Failure {
        code: if e.is_refusal() { INVALID } else { 1 },
        message: e.to_string(),
    }
}

fn run_single(
    case: &CaseFile,
    out: &Path,
    command_line: &[String],
    visible: bool,
    args: &RunArgs,
) -> Result<ExitCode, Failure> {
    let samples = case.numerics.sampling.times(case.numerics.t_end).len() as u64;
    let pb = progress_bar(
        samples,
        visible,
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} samples, {msg}",
    );
    let ctx = RunContext {
        command_line,
        member: None,
        mode: args.mode(),
        checkpoint_every: args.checkpoint_every,
    };
    let record = output::run_to_dir(case, out, &ctx, &output::model_runner, Some(&mut Progress(&pb)));
    pb.finish_and_clear();
    let record = record.map_err(output_failure)?;
    match record.origin {
        Origin::Reused => {
            out!(
                "resume: `{}` already holds a finished run of this input; nothing to do",
                out.display()
            );
            out!("{}", result_line(&record));
            return Ok(ExitCode::SUCCESS);
        }
        Origin::Resumed { t } => out!("resume: continued from the checkpoint at t = {}", format_f64(t)),
        Origin::Ran if args.resume => {
            out!(
                "resume: `{}` held nothing to continue; the run started from t = 0",
                out.display()
            )
        }
        Origin::Ran => {}
    }
    let mut files = vec![output::TIMESERIES_FILE.to_string(), output::SUMMARY_FILE.to_string()];
    let profiles_csv = out.join(crate::io::profiles::PROFILES_CSV);
    if profiles_csv.exists() {
        files.extend([
            crate::io::profiles::PROFILES_CSV.into(),
            crate::io::profiles::PROFILES_PVD.into(),
        ]);
        let title = format!("{}: radial fields", case.title.as_deref().unwrap_or("run"));
        match crate::io::profiles::read_profiles_csv(&profiles_csv)
            .map_err(plot::PlotError::Spec)
            .map(|snaps| plot::profile_panels(&title, &snaps))
            .and_then(|p| plot::write_plots(out, "profiles", &p))
        {
            Ok(_) => files.extend(["profiles.png".to_string(), "profiles.svg".to_string()]),
            Err(e) => err!("warning: {e}"),
        }
    }
    if out.join(crate::io::fields::FIELDS_PVD).exists() {
        files.push(crate::io::fields::FIELDS_PVD.into());
    }
    if out.join(crate::io::histogram::HISTOGRAM_CSV).exists() {
        files.push(crate::io::histogram::HISTOGRAM_CSV.into());
        let title = format!("{}: bubble sizes", case.title.as_deref().unwrap_or("run"));
        match crate::io::histogram::write_plot(out, &title) {
            Ok(_) => files.extend(["histogram.png".to_string(), "histogram.svg".to_string()]),
            Err(e) => err!("warning: {e}"),
        }
    }
    if !record.series.t.is_empty() {
        let size_label = record.outcome.as_ref().map_or("size", |o| o.size_label.as_str());
        let plot = RunPlot::for_case(case, size_label);
        let s = &record.series;
        match plot::run_panels(&plot, &s.t, &s.columns, &s.rows).and_then(|p| plot::write_plots(out, "plot", &p)) {
            Ok(_) => files.extend(["plot.png".to_string(), "plot.svg".to_string()]),
            Err(e) => err!("warning: {e}"),
        }
    }
    out!("{}", result_line(&record));
    out!("output: {} ({})", out.display(), files.join(", "));
    if record.finished() {
        Ok(ExitCode::SUCCESS)
    } else if record.status() == "interrupted" {
        Err(Failure {
            message: format!(
                "{}; `foamgrowth run ... --out {} --resume` continues it",
                record.message(),
                out.display()
            ),
            code: INTERRUPTED,
        })
    } else {
        Err(Failure::new(format!("the run did not complete: {}", record.message())))
    }
}

/// `completed at t = 200: size_1 = 3.2, size_2 = 0.4 (1.23 s)`.
fn result_line(record: &RunRecord) -> String {
    match &record.outcome {
        Ok(o) => {
            let sizes: Vec<String> = o
                .columns
                .iter()
                .zip(&o.final_values)
                .filter(|(c, _)| c.starts_with("size_") || c.starts_with("area_"))
                .map(|(c, v)| format!("{c} = {}", format_f64(*v)))
                .collect();
            format!(
                "{} at t = {}: {} ({:.2} s)",
                record.status(),
                format_f64(o.t_final),
                sizes.join(", "),
                record.wall_time_s
            )
        }
        Err(e) => format!("{}: {e} ({:.2} s)", record.status(), record.wall_time_s),
    }
}

fn run_many(
    s: &Sweep,
    out: &Path,
    command_line: &[String],
    visible: bool,
    args: &RunArgs,
) -> Result<ExitCode, Failure> {
    let resume = args.resume;
    let pb = progress_bar(
        s.members.len() as u64,
        visible,
        "[{elapsed_precise}] {bar:40} {pos}/{len} members, eta {eta}",
    );
    let on_done = |_: &MemberRun| pb.inc(1);
    let options = sweep::SweepOptions {
        mode: args.mode(),
        reused_series: s.plot.x.as_deref() == Some("t"),
        checkpoint_every: args.checkpoint_every,
    };
    let result = sweep::run_sweep_with(s, out, command_line, &output::model_runner, &on_done, options);
    pb.finish_and_clear();
    let run = result.map_err(output_failure)?;
    if resume {
        report_resume(&run);
    }
    let time_plot = s.plot.x.as_deref() == Some("t");
    let (bad, files) = write_sweep_outputs(s, out, &run.members, &run.table, time_plot);
    out!(
        "sweep: {} members, {} completed, {} not ({:.2} s)",
        run.members.len(),
        run.members.len() - bad,
        bad,
        run.wall_time_s
    );
    out!("output: {} ({})", out.display(), files.join(", "));
    if bad == 0 {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(Failure::new(format!(
            "{bad} of {} sweep members did not complete",
            run.members.len()
        )))
    }
}

/// After `sweep.csv` is written: the sweep's plot (`sweep.png`, `sweep.svg`), a warning
/// for each member that did not finish; the number of those and the files written. The
/// one copy of `run CASE_WITH_SWEEP` and `sweep collect`.
fn write_sweep_outputs(
    s: &Sweep,
    out: &Path,
    members: &[MemberRun],
    table: &sweep::SweepTable,
    time_plot: bool,
) -> (usize, Vec<String>) {
    let mut files = vec![sweep::TABLE_FILE.to_string(), format!("{}/", sweep::MEMBERS_DIR)];
    let panel = if time_plot {
        let members: Vec<(&str, &Collect)> = members
            .iter()
            .filter_map(|m| m.record.as_ref().ok().map(|r| (m.info.label.as_str(), &r.series)))
            .collect();
        plot::sweep_time_panel(s, &members)
    } else {
        plot::sweep_panel(s, table)
    };
    match panel.and_then(|p| plot::write_plots(out, "sweep", &[p])) {
        Ok(_) => files.extend(["sweep.png".to_string(), "sweep.svg".to_string()]),
        Err(e) => err!("warning: {e}"),
    }
    let bad: Vec<&MemberRun> = members
        .iter()
        .filter(|m| !m.record.as_ref().is_ok_and(RunRecord::finished))
        .collect();
    const SHOWN: usize = 10;
    for m in bad.iter().take(SHOWN) {
        err!(
            "warning: member {} ({}): {}: {}",
            m.info.index,
            m.info.label,
            m.status(),
            m.message()
        );
    }
    if bad.len() > SHOWN {
        err!(
            "warning: ... and {} more members that did not complete (see sweep.csv)",
            bad.len() - SHOWN
        );
    }
    (bad.len(), files)
}

/// With `--resume`: how many members were reused, and why the others were run.
fn report_resume(run: &sweep::SweepRun) {
    let total = run.members.len();
    let reused = run.reused();
    let mut kinds: Vec<(&str, usize)> = vec![];
    for (_, why) in &run.not_reused {
        match kinds.iter_mut().find(|(k, _)| *k == why.kind()) {
            Some((_, n)) => *n += 1,
            None => kinds.push((why.kind(), 1)),
        }
    }
    let reasons: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let ran = total - reused;
    if ran == 0 {
        out!("resume: reused {reused} of {total} members, ran none");
    } else {
        out!(
            "resume: reused {reused} of {total} members, ran {ran} ({})",
            reasons.join(", ")
        );
    }
    // Reasons that point at damaged files are worth a look; the others are expected.
    const SHOWN: usize = 10;
    let odd: Vec<_> = run
        .not_reused
        .iter()
        .filter(|(_, why)| {
            matches!(
                why,
                sweep::NotReusable::Unreadable { .. }
                    | sweep::NotReusable::Corrupt { .. }
                    | sweep::NotReusable::Series { .. }
            )
        })
        .collect();
    for (index, why) in odd.iter().take(SHOWN) {
        err!("warning: member {index} not reused: {why}");
    }
    if odd.len() > SHOWN {
        err!(
            "warning: ... and {} more members not reused because of damaged files",
            odd.len() - SHOWN
        );
    }
}
