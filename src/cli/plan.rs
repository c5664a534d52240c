//! `foamgrowth sweep plan|collect` and `foamgrowth run DIR --member K`: a sweep as a batch
//! job array ([`crate::io::plan`]).

use super::{
    Failure, INTERRUPTED, INVALID, Progress, RunArgs, output_failure, progress_bar, result_line, show_progress,
};
use crate::io::plan::{self, Batch, Plan, PlanError};
use crate::io::rundir::{self, WriteMode};
use crate::io::sweep;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `foamgrowth sweep ...`.
#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Write one input per member of a sweep, a manifest and a Slurm job-array script
    /// (nothing is run); each task then runs `foamgrowth run DIR --member K`.
    Plan(PlanArgs),
    /// Read the members of a plan back and write sweep.csv
    /// and its plot; lists the members that are missing or did not finish (exit 1).
    Collect(CollectArgs),
}

/// Arguments of `foamgrowth sweep plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The case file, with a `[sweep]` table.
    pub case: PathBuf,
    /// The plan directory [default: out/STEM, STEM being the case file's name without extension].
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace what DIR holds (only the files a plan or a run writes are removed).
    #[arg(long)]
    pub force: bool,
    /// CPUs of each task (Slurm's --cpus-per-task), also the task's --threads.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub cpus_per_task: u16,
    /// Time limit of each task (Slurm's --time, e.g. 30 or 2:00:00).
    #[arg(long, value_name = "LIMIT")]
    pub time: Option<String>,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// At most this many tasks at once (the array's %M).
    #[arg(long, value_name = "M")]
    pub max_parallel: Option<usize>,
    /// A further #SBATCH option, as written (e.g. --mem=2G); may be given several times.
    #[arg(long, value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_option: Vec<String>,
}

/// Arguments of `foamgrowth sweep collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// The plan directory.
    pub dir: PathBuf,
}

fn plan_failure(e: PlanError) -> Failure {
    Failure {
        code: if e.is_invalid_input() { INVALID } else { 1 },
        message: e.to_string(),
    }
}

/// `foamgrowth sweep plan|collect`.
pub fn sweep(command: &SweepCommand, command_line: &[String]) -> Result<ExitCode, Failure> {
    match command {
        SweepCommand::Plan(a) => plan_sweep(a, command_line),
        SweepCommand::Collect(a) => collect(a, command_line),
    }
}

fn plan_sweep(args: &PlanArgs, command_line: &[String]) -> Result<ExitCode, Failure> {
    let text = crate::io::case::read_text(&args.case).map_err(|e| super::input_failure("", &e))?;
    let stem = args
        .case
        .file_stem()
        .map_or("case".into(), |s| s.to_string_lossy().into_owned());
    let out = args.out.clone().unwrap_or_else(|| Path::new("out").join(&stem));
    let program = std::env::current_exe().map_err(|e| Failure::new(format!("the path of this program: {e}")))?;
    let batch = Batch {
        program,
        cpus_per_task: args.cpus_per_task,
        time: args.time.clone(),
        partition: args.partition.clone(),
        max_parallel: args.max_parallel,
        options: args.sbatch_option.clone(),
    };
    let mode = if args.force {
        WriteMode::Replace
    } else {
        WriteMode::Fresh
    };
    let case_dir = crate::io::case::case_dir(&args.case);
    let (s, _) = plan::write_at(&text, Some(&case_dir), &out, mode, command_line, &batch).map_err(|e| match e {
        PlanError::Case(c) => super::input_failure(&args.case.display().to_string(), &c),
        e => plan_failure(e),
    })?;
    let n = s.members.len();
    out!(
        "plan: {n} members in {} ({}, {}, {}/<index>_<label>/{})",
        out.display(),
        plan::PLAN_FILE,
        plan::SBATCH_FILE,
        sweep::MEMBERS_DIR,
        plan::MEMBER_CASE_FILE
    );
    out!("submit: sbatch {}", out.join(plan::SBATCH_FILE).display());
    out!(
        "or run one member: foamgrowth run {} --member K   (K = 0 to {})",
        out.display(),
        n - 1
    );
    out!("then: foamgrowth sweep collect {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `foamgrowth run DIR [--member K]`: member K of the plan in DIR, resumed.
pub fn run_member(dir: &Path, args: &RunArgs, command_line: &[String]) -> Result<ExitCode, Failure> {
    if let Some(o) = &args.out {
        return Err(Failure {
            message: format!(
                "--out {}: a planned member runs into its own directory under `{}`; leave --out out",
                o.display(),
                dir.display()
            ),
            code: INVALID,
        });
    }
    let plan = Plan::open(dir).map_err(plan_failure)?;
    let k = plan
        .task_index(args.member, std::env::var_os(plan::TASK_ID_VAR))
        .map_err(plan_failure)?;
    let (member, mdir) = plan.member(k).map_err(plan_failure)?;
    // A task submitted again continues its member: the plan owns its members' directories.
    let mode = if args.force {
        WriteMode::Replace
    } else {
        WriteMode::Resume { or_replace: true }
    };
    let samples = member.case.numerics.sampling.times(member.case.numerics.t_end).len() as u64;
    let pb = progress_bar(
        samples,
        show_progress(args.quiet),
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} samples, {msg}",
    );
    let run = sweep::run_member(
        member,
        &mdir,
        command_line,
        &crate::io::output::model_runner,
        mode,
        args.checkpoint_every,
        Some(&mut Progress(&pb)),
    );
    pb.finish_and_clear();
    out!(
        "member {k} of {} ({}): {}",
        plan.len(),
        member.info.label,
        mdir.display()
    );
    let record = match run.record {
        Ok(r) => r,
        Err(message) => return Err(Failure::new(format!("member {k}: {message}"))),
    };
    if record.origin == crate::io::output::Origin::Reused {
        out!("resume: the member's directory already holds its finished run; nothing to do");
    }
    out!("{}", result_line(&record));
    if record.finished() {
        Ok(ExitCode::SUCCESS)
    } else if record.status() == "interrupted" {
        Err(Failure {
            message: format!(
                "{}; `foamgrowth run {} --member {k}` continues it",
                record.message(),
                dir.display()
            ),
            code: INTERRUPTED,
        })
    } else {
        Err(Failure::new(format!(
            "member {k} did not complete: {}",
            record.message()
        )))
    }
}

fn collect(args: &CollectArgs, command_line: &[String]) -> Result<ExitCode, Failure> {
    let dir = &args.dir;
    let plan = Plan::open(dir).map_err(plan_failure)?;
    let s = &plan.sweep;
    // One writer of sweep.csv at a time; the members' own runs lock their directories.
    let _lock = rundir::lock(dir, command_line).map_err(|e| output_failure(e.into()))?;
    let time_plot = s.plot.x.as_deref() == Some("t");
    let got = sweep::collect(s, dir, time_plot);
    let members: Vec<sweep::MemberRun> = got.iter().map(|(r, _)| r.clone()).collect();
    let table = sweep::write_table(s, dir, &members).map_err(output_failure)?;
    let missing: Vec<usize> = got
        .iter()
        .filter(|(_, why)| matches!(why, Some(sweep::NotReusable::Missing { .. })))
        .map(|(r, _)| r.info.index)
        .collect();
    // Members with a run that did not finish (failed, interrupted, of other input, ...).
    let unfinished: Vec<usize> = got
        .iter()
        .filter(|(_, why)| why.is_some() && !matches!(why, Some(sweep::NotReusable::Missing { .. })))
        .map(|(r, _)| r.info.index)
        .collect();
    let (bad, files) = super::write_sweep_outputs(s, dir, &members, &table, time_plot);
    let failed = bad - missing.len();
    out!(
        "collect: {} members, {} finished, {} missing (no run), {failed} not finished",
        members.len(),
        members.len() - bad,
        missing.len()
    );
    if !missing.is_empty() {
        out!("missing: {}", ranges(&missing));
    }
    if !unfinished.is_empty() {
        out!("not finished: {}", ranges(&unfinished));
    }
    out!("output: {} ({})", dir.display(), files.join(", "));
    if bad == 0 {
        Ok(ExitCode::SUCCESS)
    } else {
        let mut again: Vec<usize> = missing.iter().chain(&unfinished).copied().collect();
        again.sort_unstable();
        Err(Failure::new(format!(
            "{bad} of {} members have no finished run (sweep.csv lists them); run them again with \
             `foamgrowth run {} --member K` or resubmit the array with `sbatch --array={} {}`",
            members.len(),
            dir.display(),
            ranges(&again),
            dir.join(plan::SBATCH_FILE).display()
        )))
    }
}

/// `0-3,7,9-10`: indices as Slurm's --array takes them.
fn ranges(indices: &[usize]) -> String {
    let mut parts: Vec<String> = vec![];
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            indices[i].to_string()
        } else {
            format!("{}-{}", indices[i], indices[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    #[test]
    fn ranges_as_slurm_writes_them() {
        assert_eq!(super::ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(super::ranges(&[5]), "5");
        assert_eq!(super::ranges(&[]), "");
    }
}
