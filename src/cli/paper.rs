//! `foamgrowth paper`: every figure of the paper, and the report.

use super::{Failure, INVALID, show_progress};
use crate::io::output;
use crate::io::sweep::MemberRun;
use crate::model::Observer;
use crate::paper::execute::Hooks;
use crate::paper::plan::PlannedRun;
use crate::paper::plan::{self, Figure, HexResolution};
use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;

/// Arguments of `foamgrowth paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output directory: one directory per figure, `runs/`, `runs.csv`, `report.md`.
    #[arg(short, long, value_name = "DIR", default_value = "out/paper")]
    pub out: PathBuf,
    /// Read the case files from DIR (`<stem>.toml` each) instead of the ones built into the
    /// binary (cases/paper/ of the source it was built from).
    #[arg(long, value_name = "DIR")]
    pub cases: Option<PathBuf>,
    /// Only these figures (numbers or ids, comma separated) [default: all].
    #[arg(long, value_delimiter = ',')]
    pub figures: Vec<String>,
    /// Resolution study: the element size of every hex run (instead of the case files' `numerics.h`).
    #[arg(long, value_name = "H")]
    pub hex_h: Option<f64>,
    /// Resolution study: the step tolerance of every hex run (instead of the case files' `numerics.rtol`).
    #[arg(long, value_name = "RTOL")]
    pub hex_rtol: Option<f64>,
    /// Compare each statement's numbers and verdict with another reproduction (its DIR/claims.json),
    /// e.g. one made with --hex-h 0.16 --hex-rtol 3e-3.
    /// (May be given several times.)
    #[arg(long, value_name = "DIR")]
    pub compare: Vec<PathBuf>,
    /// Also write the report here, with links relative to it (e.g. docs/reproduction.md).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// No progress display.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Progress: one bar for the runs, and one per hex run while it runs.
struct Progress {
    multi: MultiProgress,
    total: ProgressBar,
    bars: Mutex<HashMap<usize, ProgressBar>>,
    visible: bool,
}

/// Advances a run's bar with each sample.
struct RunBar(ProgressBar);

impl Observer for RunBar {
    fn start(&mut self, _columns: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn sample(&mut self, t: f64, _values: &[f64]) -> std::io::Result<()> {
        self.0.inc(1);
        self.0.set_message(format!("t = {}", output::format_f64(t)));
        Ok(())
    }
}

impl Hooks for Progress {
    fn planned(&self, runs: usize) {
        self.total.set_length(runs as u64);
    }

    fn started(&self, index: usize, run: &PlannedRun) -> Option<Box<dyn Observer + Send>> {
        if !self.visible || !run.is_hex() {
            return None;
        }
        let n = run
            .member
            .case
            .numerics
            .sampling
            .times(run.member.case.numerics.t_end)
            .len() as u64;
        let pb = self.multi.add(ProgressBar::new(n));
        pb.set_style(
            ProgressStyle::with_template("  {prefix:28} [{elapsed_precise}] {bar:30} {pos}/{len} samples, {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb.set_prefix(run.name.clone());
        if let Ok(mut bars) = self.bars.lock() {
            bars.insert(index, pb.clone());
        }
        Some(Box::new(RunBar(pb)))
    }

    fn finished(&self, index: usize, run: &PlannedRun, result: &MemberRun) {
        if let Some(pb) = self.bars.lock().ok().and_then(|mut b| b.remove(&index)) {
            pb.finish_and_clear();
            self.multi.remove(&pb);
        }
        self.total.inc(1);
        if result.status() != "completed" {
            let _ = self.multi.println(format!(
                "warning: run {} {}: {}",
                run.name,
                result.status(),
                result.message()
            ));
        }
    }
}

/// `foamgrowth paper`.
pub fn paper(args: &PaperArgs, command_line: &[String]) -> Result<ExitCode, Failure> {
    let mut figures: Vec<&'static Figure> = vec![];
    for name in &args.figures {
        let f = plan::figure(name).ok_or_else(|| Failure {
            message: format!(
                "--figures: `{name}` is not a figure this project draws; allowed: {}",
                plan::FIGURES
                    .iter()
                    .map(|f| f.number.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            code: INVALID,
        })?;
        if !figures.contains(&f) {
            figures.push(f);
        }
    }
    if let Some(dir) = &args.cases
        && !dir.is_dir()
    {
        return Err(Failure {
            message: format!("--cases: `{}` is not a directory of case files", dir.display()),
            code: INVALID,
        });
    }
    let visible = show_progress(args.quiet);
    let multi = MultiProgress::with_draw_target(if visible {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let total = multi.add(ProgressBar::new(0));
    total.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {bar:40} {pos}/{len} runs, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let hooks = Progress {
        multi,
        total,
        bars: Mutex::new(HashMap::new()),
        visible,
    };
    let options = crate::paper::Options {
        cases_dir: args.cases.clone(),
        figures,
        out: args.out.clone(),
        resolution: HexResolution {
            h: args.hex_h,
            rtol: args.hex_rtol,
        },
        compare: args.compare.clone(),
    };
    let result = crate::paper::reproduce(&options, command_line, &output::model_runner, &hooks);
    hooks.total.finish_and_clear();
    let rep = result.map_err(|e| match e {
        crate::paper::ReproduceError::Plan(p) => Failure {
            message: p.to_string(),
            code: INVALID,
        },
        crate::paper::ReproduceError::Compare(c) => Failure {
            message: format!("--compare: {c}"),
            code: INVALID,
        },
        other => Failure::new(other),
    })?;
    let reused = rep
        .executed
        .provenance
        .iter()
        .filter(|p| matches!(p, crate::paper::execute::Provenance::Reused))
        .count();
    let failed: Vec<&MemberRun> = rep.executed.runs.iter().filter(|r| r.status() != "completed").collect();
    for r in &failed {
        err!("warning: {}: {}: {}", r.dir.display(), r.status(), r.message());
    }
    for (f, d) in rep.plan.figures.iter().zip(&rep.drawn) {
        match d {
            Ok(d) => out!(
                "Fig. {:>2}: {} ({} curve files)",
                f.figure.number,
                d.images
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                d.data.len()
            ),
            Err(e) => err!("warning: Fig. {} not drawn: {e}", f.figure.number),
        }
    }
    out!(
        "paper: {} figures from {} runs ({} reused, {} run, {} not completed); runs {:.1} s, total {:.1} s",
        rep.plan.figures.len(),
        rep.plan.runs.len(),
        reused,
        rep.plan.runs.len() - reused,
        failed.len(),
        rep.wall_time_s.0,
        rep.wall_time_s.1
    );
    if let Some(path) = &args.report {
        crate::paper::write_report(&rep, &args.out, path).map_err(Failure::new)?;
        out!("report: {}", path.display());
    }
    out!(
        "output: {} (report.md, runs.csv, one directory per figure, runs/)",
        args.out.display()
    );
    let undrawn = rep.drawn.iter().filter(|d| d.is_err()).count();
    if failed.is_empty() && undrawn == 0 {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(Failure::new(format!(
            "{} runs did not complete and {} figures were not drawn (see runs.csv)",
            failed.len(),
            undrawn
        )))
    }
}
