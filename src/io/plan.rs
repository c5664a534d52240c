//! A sweep planned for a batch scheduler: one input per member, run one member per job
//! (a Slurm job array), collected afterwards into the sweep's own `sweep.csv`.
//!
//! `foamgrowth sweep plan CASE --out DIR` ([`write()`]) expands the sweep of `CASE` and
//! writes, without running anything:
//!
//! * `DIR/plan.sweep.toml` — the case file as given (the sweep is expanded from it again by
//!   every job, so member indices, labels and directories are the sweep's own);
//! * `DIR/members/<index>_<label>/case.toml` — each member as a case file of its own
//!   (the sweep's file without `[sweep]`, the swept keys set; a `[plot]` against a swept
//!   key is dropped), the directory being the one `foamgrowth run CASE --out DIR` uses
//!   ([`Sweep::member_dir`]);
//! * `DIR/plan.sbatch` — a job-array script ([`sbatch_script`]): task `K` runs
//!   `foamgrowth run DIR --member K`, its log going to `DIR/plan.logs/`;
//! * `DIR/plan.json` — the manifest ([`Manifest`]), written last: the members, their
//!   directories and the SHA-256 of every input file, so that a job refuses an input
//!   edited after planning instead of running something else than the plan says.
//!
//! `foamgrowth run DIR --member K` ([`Plan::open`], [`Plan::member`]) runs member `K`
//! into its directory with the same code as a sweep ([`sweep::run_member`]), resuming:
//! a finished run of the same input is reused, a hex run continues from its checkpoint,
//! anything else starts again. Only the member's directory is locked, so the tasks of an
//! array run side by side. `foamgrowth sweep collect DIR` reads the finished members back
//! ([`sweep::collect`]) and writes `sweep.csv` ([`sweep::write_table`]); as a sweep's rows
//! are built from the same records, the table is the one `foamgrowth run CASE --out DIR`
//! writes once every member has finished. A plan directory is also a sweep directory:
//! `foamgrowth run CASE --out DIR --resume` completes it on one machine.

use crate::io::case::{self, CaseError};
use crate::io::output::{self, GIT_REVISION, OutputError, sha256_hex};
use crate::io::rundir::{self, WriteMode};
use crate::io::sweep::{self, Member, Sweep};
use serde::{Deserialize, Serialize};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The manifest of a plan.
pub const PLAN_FILE: &str = "plan.json";
/// The sweep's case file, as given, in the plan directory.
pub const SWEEP_FILE: &str = "plan.sweep.toml";
/// The job-array script.
pub const SBATCH_FILE: &str = "plan.sbatch";
/// A member's own case file, in its directory.
pub const MEMBER_CASE_FILE: &str = "case.toml";
/// Where the job array's tasks write their logs.
pub const LOG_DIR: &str = "plan.logs";
/// The `format` of [`Manifest`].
pub const FORMAT: &str = "foamgrowth-plan/1";
/// The variable that carries a Slurm array task's index.
pub const TASK_ID_VAR: &str = "SLURM_ARRAY_TASK_ID";

/// The manifest `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// Version of the crate that wrote the plan.
    pub foamgrowth_version: String,
    /// Its git revision.
    pub git_revision: String,
    /// The sweep's title.
    pub title: Option<String>,
    /// The sweep file, relative to the plan directory ([`SWEEP_FILE`]).
    pub sweep_file: String,
    /// SHA-256 of the sweep file.
    pub sweep_sha256: String,
    /// The directory of the case file that was planned (absolute), against which the
    /// sweep file's relative paths (a spectrum file) are resolved; none for a case given
    /// as text (the working directory).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub case_dir: Option<PathBuf>,
    /// The files the members read besides their `case.toml` (spectrum files), by their
    /// resolved path, with the SHA-256 of what was planned: a job refuses a plan whose file
    /// has changed since, as it refuses an edited `case.toml`. (Absent in older plans.)
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub files: std::collections::BTreeMap<String, String>,
    /// The members, in index order.
    pub members: Vec<PlannedMember>,
}

/// One member of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedMember {
    /// Index in the sweep (the array task index).
    pub index: usize,
    /// Label.
    pub label: String,
    /// Its directory, relative to the plan directory.
    pub dir: String,
    /// SHA-256 of its `case.toml`.
    pub case_sha256: String,
}

/// The batch settings written into the job-array script.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// The `foamgrowth` program the tasks run (absolute).
    pub program: PathBuf,
    /// `--cpus-per-task`, also the `--threads` of each task.
    pub cpus_per_task: u16,
    /// `--time` (Slurm's time limit of a task), if given.
    pub time: Option<String>,
    /// `--partition`, if given.
    pub partition: Option<String>,
    /// At most this many tasks at once (`--array=0-N%M`), if given.
    pub max_parallel: Option<usize>,
    /// Further `#SBATCH` options, each as written (e.g. `--mem=2G`).
    pub options: Vec<String>,
}

/// Why a plan cannot be written, opened or run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The directory holds no `plan.json`.
    #[error(
        "`{}` is not a plan: it holds no {PLAN_FILE} (write one with `foamgrowth sweep plan CASE --out DIR`)",
        dir.display()
    )]
    NotAPlan {
        /// The directory.
        dir: PathBuf,
    },
    /// A file of the plan could not be read or written.
    #[error("`{}`: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file of the plan is not what the plan wrote.
    #[error("`{}` {why}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The case is not a sweep, or a member is invalid.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The directory could not be used (locked, holds results).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// No member index was given.
    #[error("no member given: pass --member K (0 to {}), or set {TASK_ID_VAR} (as Slurm does for each task of a job array)", total.saturating_sub(1))]
    NoMember {
        /// Number of members.
        total: usize,
    },
    /// The member index (from `--member` or the environment) is not a member.
    #[error("{source_name} = {value} is not a member: the plan has {total} members, 0 to {}", total.saturating_sub(1))]
    BadMember {
        /// `--member` or [`TASK_ID_VAR`].
        source_name: &'static str,
        /// The value given.
        value: String,
        /// Number of members.
        total: usize,
    },
    /// A batch setting that cannot be written into the script.
    #[error("invalid `{field}` = {value}: {allowed}")]
    Batch {
        /// The option.
        field: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl PlanError {
    /// True for errors of the input (a bad case, index or option; a directory that may
    /// not be used): exit code 2.
    pub fn is_invalid_input(&self) -> bool {
        match self {
            PlanError::Io { .. } => false,
            PlanError::Output(e) => e.is_refusal(),
            PlanError::Case(e) => e.is_invalid_input(),
            _ => true,
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> PlanError + '_ {
    move |source| PlanError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The case file of `member` of the sweep written as `text`: [`sweep::member_table`],
/// without the `[plot]` keys that only a sweep has (`x` other than `t`, `series`).
pub fn member_case_text(text: &str, member: &Member) -> Result<String, CaseError> {
    member_case_text_at(text, member, None)
}

/// [`member_case_text`] of a sweep whose case file is in `case_dir`: its relative file
/// paths (a spectrum file) are written resolved, so the member's `case.toml`, in its own
/// directory, names the same files.
pub fn member_case_text_at(text: &str, member: &Member, case_dir: Option<&Path>) -> Result<String, CaseError> {
    let mut table = sweep::member_table(text, &member.info.params)?;
    sweep::resolve_paths(&mut table, case_dir);
    if let Some(toml::Value::Table(plot)) = table.get_mut("plot") {
        if plot.get("x").and_then(toml::Value::as_str).is_some_and(|x| x != "t") {
            plot.remove("x");
        }
        plot.remove("series");
    }
    let mut out = format!(
        "# Member {} ({}) of a sweep planned by `foamgrowth sweep plan`.\n",
        member.info.index, member.info.label
    );
    out.push_str(&toml::to_string(&table).map_err(|e| CaseError::Sweep {
        key: String::new(),
        why: e.to_string(),
    })?);
    Ok(out)
}

/// The member's input as the plan checks it: its case and numerics (what
/// [`crate::io::reuse`] compares), not its plot.
fn same_input(a: &case::CaseFile, b: &case::CaseFile) -> bool {
    a.case == b.case && a.numerics == b.numerics
}

/// Quote `s` for a POSIX shell.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The job-array script of a plan of `total` members in `dir` (absolute).
pub fn sbatch_script(dir: &Path, title: Option<&str>, total: usize, batch: &Batch) -> String {
    let dir_s = dir.display().to_string();
    let mut s = String::from("#!/bin/bash\n");
    s += &format!(
        "# Written by `foamgrowth sweep plan`: the {total} members of the sweep{} as a Slurm job array.\n",
        title.map_or(String::new(), |t| format!(
            " \"{}\"",
            case::shorten(t, 60).replace('\n', " ")
        ))
    );
    s += "# Submit with `sbatch` on this file; task K runs member K into its directory (resumable:\n";
    s += "# a task submitted again reuses a finished member and continues an interrupted one).\n";
    s += &format!("# Afterwards `foamgrowth sweep collect {dir_s}` writes sweep.csv.\n");
    s += "#SBATCH --job-name=foamgrowth\n";
    let array = match batch.max_parallel {
        Some(m) => format!("0-{}%{m}", total - 1),
        None => format!("0-{}", total - 1),
    };
    s += &format!("#SBATCH --array={array}\n");
    s += &format!("#SBATCH --cpus-per-task={}\n", batch.cpus_per_task);
    s += "#SBATCH --ntasks=1\n";
    s += &format!("#SBATCH --output={}/%A_%a.out\n", dir.join(LOG_DIR).display());
    if let Some(t) = &batch.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    if let Some(p) = &batch.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    for o in &batch.options {
        s += &format!("#SBATCH {o}\n");
    }
    s += "set -euo pipefail\n";
    s += &format!(
        "exec {} --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\" run {} --member \"${{{TASK_ID_VAR}:?set by Slurm for each task of the array}}\" --quiet\n",
        shell_quote(&batch.program.display().to_string()),
        batch.cpus_per_task,
        shell_quote(&dir_s),
    );
    s
}

fn check_batch(dir: &Path, batch: &Batch) -> Result<(), PlanError> {
    let bad = |field, value: String, allowed: &str| PlanError::Batch {
        field,
        value,
        allowed: allowed.into(),
    };
    let plain = |s: &str| !s.is_empty() && !s.chars().any(|c| c.is_whitespace() || c.is_control());
    let d = dir.display().to_string();
    if d.chars().any(|c| c.is_whitespace() || c.is_control() || c == '%') {
        return Err(bad(
            "--out",
            format!("\"{d}\""),
            "a directory whose absolute path has no spaces, control characters or % (Slurm's #SBATCH --output cannot quote them)",
        ));
    }
    if batch.cpus_per_task == 0 {
        return Err(bad("--cpus-per-task", "0".into(), "an integer >= 1"));
    }
    if batch.max_parallel == Some(0) {
        return Err(bad("--max-parallel", "0".into(), "an integer >= 1"));
    }
    if let Some(t) = batch.time.as_deref().filter(|t| !plain(t)) {
        return Err(bad(
            "--time",
            format!("\"{t}\""),
            "a Slurm time limit without spaces, e.g. 30 or 1:00:00",
        ));
    }
    if let Some(p) = batch.partition.as_deref().filter(|p| !plain(p)) {
        return Err(bad(
            "--partition",
            format!("\"{p}\""),
            "a partition name without spaces",
        ));
    }
    if let Some(o) = batch
        .options
        .iter()
        .find(|o| !o.starts_with('-') || o.contains('\n') || o.contains('\r'))
    {
        return Err(bad(
            "--sbatch-option",
            format!("\"{}\"", case::shorten(o, 60)),
            "one sbatch option on one line, starting with - (e.g. --mem=2G)",
        ));
    }
    Ok(())
}

/// Write the plan of the sweep whose case file is `text` into `dir` (see the module
/// documentation). `mode` is [`WriteMode::Fresh`] (refuse a directory that holds results)
/// or [`WriteMode::Replace`] (`--force`: remove them first). The directory is locked while
/// it is written, every check is made before anything is written, and `plan.json` is
/// written last, so an interrupted plan is not one.
pub fn write(
    text: &str,
    dir: &Path,
    mode: WriteMode,
    command_line: &[String],
    batch: &Batch,
) -> Result<(Sweep, Manifest), PlanError> {
    write_at(text, None, dir, mode, command_line, batch)
}

/// [`write()`] of the sweep of a case file in `case_dir` (its relative paths are that
/// directory's; the manifest records it for the jobs).
pub fn write_at(
    text: &str,
    case_dir: Option<&Path>,
    dir: &Path,
    mode: WriteMode,
    command_line: &[String],
    batch: &Batch,
) -> Result<(Sweep, Manifest), PlanError> {
    let sweep = sweep::parse_sweep_at(text, case_dir)?;
    let cases = sweep
        .members
        .iter()
        .map(|m| {
            let t = member_case_text_at(text, m, case_dir)?;
            // The member file must read back as the member (the plan's promise).
            let back = case::parse_case(&t)?;
            if !same_input(&back, &m.case) {
                return Err(PlanError::Corrupt {
                    path: PathBuf::from(MEMBER_CASE_FILE),
                    why: format!(
                        "of member {} ({}) does not read back as the member (a bug: please report it)",
                        m.info.index, m.info.label
                    ),
                });
            }
            Ok(t)
        })
        .collect::<Result<Vec<String>, PlanError>>()?;
    let mut files = std::collections::BTreeMap::new();
    for t in &cases {
        for file in sweep::referenced_files(t) {
            if let std::collections::btree_map::Entry::Vacant(slot) = files.entry(file) {
                let path = Path::new(slot.key());
                let sha = sha256_hex(&std::fs::read(path).map_err(io_err(path))?);
                slot.insert(sha);
            }
        }
    }
    let _lock = rundir::lock(dir, command_line).map_err(OutputError::from)?;
    let dir = std::path::absolute(dir).map_err(io_err(dir))?;
    check_batch(&dir, batch)?;
    match mode {
        WriteMode::Replace => rundir::clear(&dir).map_err(OutputError::from)?,
        _ => rundir::require_empty(&dir, "").map_err(OutputError::from)?,
    }
    let mut members = Vec::with_capacity(sweep.members.len());
    for (m, t) in sweep.members.iter().zip(&cases) {
        let mdir = sweep.member_dir(&dir, m.info.index);
        std::fs::create_dir_all(&mdir).map_err(io_err(&mdir))?;
        let path = mdir.join(MEMBER_CASE_FILE);
        crate::model::write_atomically(&path, t.as_bytes()).map_err(io_err(&path))?;
        let rel = mdir.strip_prefix(&dir).unwrap_or(&mdir);
        members.push(PlannedMember {
            index: m.info.index,
            label: m.info.label.clone(),
            dir: rel.to_string_lossy().into_owned(),
            case_sha256: sha256_hex(t.as_bytes()),
        });
    }
    let sweep_path = dir.join(SWEEP_FILE);
    crate::model::write_atomically(&sweep_path, text.as_bytes()).map_err(io_err(&sweep_path))?;
    let logs = dir.join(LOG_DIR);
    std::fs::create_dir_all(&logs).map_err(io_err(&logs))?;
    let script = sbatch_script(&dir, sweep.title.as_deref(), sweep.members.len(), batch);
    let script_path = dir.join(SBATCH_FILE);
    crate::model::write_atomically(&script_path, script.as_bytes()).map_err(io_err(&script_path))?;
    let manifest = Manifest {
        format: FORMAT.into(),
        foamgrowth_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: GIT_REVISION.into(),
        title: sweep.title.clone(),
        sweep_file: SWEEP_FILE.into(),
        sweep_sha256: sha256_hex(text.as_bytes()),
        case_dir: case_dir.map(Path::to_path_buf),
        files,
        members,
    };
    let plan_path = dir.join(PLAN_FILE);
    output::write_json(&plan_path, &manifest).map_err(io_err(&plan_path))?;
    Ok((sweep, manifest))
}

/// An opened plan: its directory, the sweep expanded again from its `plan.sweep.toml`, and
/// its manifest.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The plan directory.
    pub dir: PathBuf,
    /// The sweep.
    pub sweep: Sweep,
    /// The manifest.
    pub manifest: Manifest,
}

/// True when `dir` holds a `plan.json`.
pub fn is_plan(dir: &Path) -> bool {
    dir.join(PLAN_FILE).is_file()
}

impl Plan {
    /// Open the plan in `dir`: read `plan.json`, check that `plan.sweep.toml` is the file
    /// planned (its SHA-256), expand it, and check that its members are the manifest's.
    pub fn open(dir: &Path) -> Result<Plan, PlanError> {
        let plan_path = dir.join(PLAN_FILE);
        if !plan_path.is_file() {
            return Err(PlanError::NotAPlan { dir: dir.to_path_buf() });
        }
        let text = std::fs::read_to_string(&plan_path).map_err(io_err(&plan_path))?;
        let corrupt = |path: &Path, why: String| PlanError::Corrupt {
            path: path.to_path_buf(),
            why,
        };
        let manifest: Manifest =
            serde_json::from_str(&text).map_err(|e| corrupt(&plan_path, format!("is not a plan manifest: {e}")))?;
        if manifest.format != FORMAT {
            return Err(corrupt(
                &plan_path,
                format!(
                    "has format \"{}\"; this foamgrowth reads \"{FORMAT}\" (plan again)",
                    manifest.format
                ),
            ));
        }
        let sweep_path = dir.join(&manifest.sweep_file);
        let bytes = std::fs::read(&sweep_path).map_err(io_err(&sweep_path))?;
        if sha256_hex(&bytes) != manifest.sweep_sha256 {
            return Err(corrupt(
                &sweep_path,
                "was changed after `foamgrowth sweep plan` wrote it: plan again (sweep plan --force)".into(),
            ));
        }
        let text = String::from_utf8(bytes).map_err(|e| corrupt(&sweep_path, format!("is not UTF-8: {e}")))?;
        for (file, sha) in &manifest.files {
            let path = Path::new(file);
            let same = std::fs::read(path).is_ok_and(|bytes| sha256_hex(&bytes) == *sha);
            if !same {
                return Err(corrupt(
                    path,
                    "(a file the plan's members read) is missing or was changed after `foamgrowth sweep plan` \
                     read it: plan again (sweep plan --force)"
                        .into(),
                ));
            }
        }
        let sweep = sweep::parse_sweep_at(&text, manifest.case_dir.as_deref())?;
        let plan = Plan {
            dir: dir.to_path_buf(),
            sweep,
            manifest,
        };
        let listed: Vec<(usize, &str)> = plan
            .manifest
            .members
            .iter()
            .map(|m| (m.index, m.label.as_str()))
            .collect();
        let expanded: Vec<(usize, &str)> = plan
            .sweep
            .members
            .iter()
            .map(|m| (m.info.index, m.info.label.as_str()))
            .collect();
        if listed != expanded {
            return Err(corrupt(
                &plan_path,
                format!(
                    "lists {} members that are not the {} of {SWEEP_FILE}: plan again",
                    listed.len(),
                    expanded.len()
                ),
            ));
        }
        Ok(plan)
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.sweep.members.len()
    }

    /// True when the plan has no member (never, for a plan that [`write()`] wrote).
    pub fn is_empty(&self) -> bool {
        self.sweep.members.is_empty()
    }

    /// The member to run: `--member` if given, else the index in [`TASK_ID_VAR`]
    /// (`env` is its value, if set); an error names where the index came from.
    pub fn task_index(&self, member: Option<usize>, env: Option<OsString>) -> Result<usize, PlanError> {
        let total = self.len();
        let (index, source_name, value) = match (member, env) {
            (Some(k), _) => (Some(k), "--member", k.to_string()),
            (None, Some(v)) => {
                let s = v.to_string_lossy().into_owned();
                (s.trim().parse::<usize>().ok(), TASK_ID_VAR, format!("\"{s}\""))
            }
            (None, None) => return Err(PlanError::NoMember { total }),
        };
        match index {
            Some(k) if k < total => Ok(k),
            _ => Err(PlanError::BadMember {
                source_name,
                value,
                total,
            }),
        }
    }

    /// Member `k` and its directory, after checking that its `case.toml` is the one
    /// planned and reads as the member.
    pub fn member(&self, k: usize) -> Result<(&Member, PathBuf), PlanError> {
        let m = self.sweep.members.get(k).ok_or(PlanError::BadMember {
            source_name: "--member",
            value: k.to_string(),
            total: self.len(),
        })?;
        let mdir = self.sweep.member_dir(&self.dir, k);
        let path = mdir.join(MEMBER_CASE_FILE);
        let bytes = std::fs::read(&path).map_err(io_err(&path))?;
        if sha256_hex(&bytes) != self.manifest.members[k].case_sha256 {
            return Err(PlanError::Corrupt {
                path,
                why: "was changed after `foamgrowth sweep plan` wrote it: change the sweep file and plan again".into(),
            });
        }
        Ok((m, mdir))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::tests::{fake_runner, temp_dir};

    const SWEEP: &str = "title = \"two\"\nmodel = \"spheres\"\n[fluid]\nDe = 1.5\n[bubbles]\nvolumes = [1.0, 0.5]\n\
                         reservoir = 10\n[numerics]\nsampling = { kind = \"linear\", n = 4 }\n[plot]\nx = \"fluid.beta\"\n\
                         [sweep]\n\"fluid.beta\" = [0.0, 0.5, 0.75]\n\"bubbles.volumes[1]\" = [0.25, 0.5]\n";

    fn batch() -> Batch {
        Batch {
            program: PathBuf::from("/opt/bin/foam growth"),
            cpus_per_task: 2,
            time: Some("10:00".into()),
            partition: None,
            max_parallel: Some(3),
            options: vec!["--mem=1G".into()],
        }
    }

    #[test]
    fn member_files_read_back_as_the_members() {
        let s = sweep::parse_sweep(SWEEP).unwrap();
        assert_eq!(s.members.len(), 6);
        for m in &s.members {
            let t = member_case_text(SWEEP, m).unwrap();
            assert!(!t.contains("[sweep]") && !t.contains("fluid.beta"), "{t}");
            let c = case::parse_case(&t).unwrap_or_else(|e| panic!("{e}\n{t}"));
            assert!(same_input(&c, &m.case), "{t}");
            assert_eq!(c.title.as_deref(), Some("two"));
        }
        // Different members give different files.
        let a = member_case_text(SWEEP, &s.members[0]).unwrap();
        let b = member_case_text(SWEEP, &s.members[1]).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn write_then_open_and_run_a_member() {
        let dir = temp_dir("plan-write");
        let (s, manifest) = write(SWEEP, &dir, WriteMode::Fresh, &[], &batch()).unwrap();
        assert_eq!(manifest.members.len(), 6);
        for (m, p) in s.members.iter().zip(&manifest.members) {
            let mdir = s.member_dir(&dir, m.info.index);
            assert_eq!(dir.join(&p.dir), mdir);
            assert!(mdir.join(MEMBER_CASE_FILE).is_file());
        }
        let script = std::fs::read_to_string(dir.join(SBATCH_FILE)).unwrap();
        assert!(script.contains("#SBATCH --array=0-5%3\n"), "{script}");
        assert!(script.contains("#SBATCH --cpus-per-task=2\n") && script.contains("#SBATCH --mem=1G\n"));
        assert!(script.contains("#SBATCH --time=10:00\n") && !script.contains("--partition"));
        assert!(script.contains("exec '/opt/bin/foam growth' --threads"), "{script}");
        assert!(dir.join(LOG_DIR).is_dir());
        let plan = Plan::open(&dir).unwrap();
        assert_eq!(plan.manifest, manifest);
        assert_eq!(plan.len(), 6);
        // The member's index: --member first, then the variable; errors name the source.
        assert_eq!(plan.task_index(Some(2), Some("4".into())).unwrap(), 2);
        assert_eq!(plan.task_index(None, Some("4".into())).unwrap(), 4);
        let e = plan.task_index(None, None).unwrap_err().to_string();
        assert!(
            e.contains(TASK_ID_VAR) && e.contains("--member") && e.contains("0 to 5"),
            "{e}"
        );
        let e = plan.task_index(None, Some("x1".into())).unwrap_err().to_string();
        assert!(
            e.contains(TASK_ID_VAR) && e.contains("\"x1\"") && e.contains("6 members"),
            "{e}"
        );
        let e = plan.task_index(Some(6), None).unwrap_err().to_string();
        assert!(e.contains("--member = 6"), "{e}");
        // A member runs into the sweep's member directory, recorded as the member.
        let (m, mdir) = plan.member(3).unwrap();
        let run = sweep::run_member(
            m,
            &mdir,
            &[],
            &fake_runner,
            WriteMode::Resume { or_replace: true },
            5.0,
            None,
        );
        assert_eq!(run.status(), "completed", "{}", run.message());
        assert!(mdir.join("summary.json").is_file() && mdir.join(MEMBER_CASE_FILE).is_file());
        // Collect: one finished member, five not.
        let got = sweep::collect(&plan.sweep, &dir, false);
        let finished: Vec<usize> = got
            .iter()
            .filter(|(_, why)| why.is_none())
            .map(|(r, _)| r.info.index)
            .collect();
        assert_eq!(finished, vec![3]);
        assert!(got[0].0.message().contains("summary.json"), "{}", got[0].0.message());
        // A second plan into the same directory is refused, leaving it as it was.
        let before = std::fs::read(dir.join(PLAN_FILE)).unwrap();
        let e = write(SWEEP, &dir, WriteMode::Fresh, &[], &batch()).unwrap_err();
        assert!(e.is_invalid_input() && e.to_string().contains("--force"), "{e}");
        assert_eq!(std::fs::read(dir.join(PLAN_FILE)).unwrap(), before);
        assert!(mdir.join("summary.json").is_file());
    }

    #[test]
    fn edited_inputs_are_refused() {
        let dir = temp_dir("plan-edited");
        write(SWEEP, &dir, WriteMode::Fresh, &[], &batch()).unwrap();
        let plan = Plan::open(&dir).unwrap();
        let path = plan.sweep.member_dir(&dir, 1).join(MEMBER_CASE_FILE);
        let t = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, t.replace("De = 1.5", "De = 2.5")).unwrap();
        let e = plan.member(1).unwrap_err().to_string();
        assert!(e.contains("case.toml") && e.contains("changed"), "{e}");
        assert!(plan.member(0).is_ok());
        std::fs::write(dir.join(SWEEP_FILE), SWEEP.replace("0.75", "0.7")).unwrap();
        let e = Plan::open(&dir).unwrap_err().to_string();
        assert!(e.contains("plan.sweep.toml") && e.contains("changed"), "{e}");
        std::fs::remove_file(dir.join(PLAN_FILE)).unwrap();
        let e = Plan::open(&dir).unwrap_err();
        assert!(matches!(e, PlanError::NotAPlan { .. }), "{e:?}");
    }

    #[test]
    fn bad_batch_settings_and_cases_are_refused_before_writing() {
        let dir = temp_dir("plan-bad");
        let mut b = batch();
        b.time = Some("1 h".into());
        let e = write(SWEEP, &dir, WriteMode::Fresh, &[], &b).unwrap_err().to_string();
        assert!(e.contains("--time") && e.contains("\"1 h\""), "{e}");
        let mut b = batch();
        b.options = vec!["mem=1G".into()];
        let e = write(SWEEP, &dir, WriteMode::Fresh, &[], &b).unwrap_err().to_string();
        assert!(e.contains("--sbatch-option"), "{e}");
        let spaced = temp_dir("plan bad dir");
        let e = write(SWEEP, &spaced, WriteMode::Fresh, &[], &batch())
            .unwrap_err()
            .to_string();
        assert!(e.contains("--out"), "{e}");
        let e = write(&SWEEP.replace("0.75", "1.5"), &dir, WriteMode::Fresh, &[], &batch())
            .unwrap_err()
            .to_string();
        assert!(e.contains("fluid.beta") && e.contains("1.5"), "{e}");
        let no_sweep = &SWEEP[..SWEEP.find("[plot]").unwrap()];
        let e = write(no_sweep, &dir, WriteMode::Fresh, &[], &batch())
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep"), "{e}");
        assert!(rundir::results_in(&dir).is_empty() && !is_plan(&dir));
    }
}
