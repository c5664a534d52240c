//! Running a [`Plan`]: every distinct run once, in parallel, reusing what is done.
//!
//! Each run goes to its own directory under `runs/`. Before a run starts, its
//! directory is looked at ([`sweep::load_finished`]): a `summary.json` of a completed
//! run of the same input (model and numerics equal as JSON) is read back with its time
//! series, and the run is not made again (a hex run also needs its field snapshots). A
//! hex run that was interrupted continues
//! from its `checkpoint.json` when that belongs to the same input; a checkpoint of
//! another input (the case file changed) is removed and the run starts afresh. So a
//! second `foamgrowth paper` recomputes only what changed, and one stopped half way
//! loses at most the time since each run's last checkpoint.
//!
//! The runs are taken longest first (by [`PlannedRun::cost`]) from one queue by as
//! many workers as the thread pool has threads; the hex model parallelises inside a
//! run on the same pool.

use super::plan::{Plan, PlannedRun};
use crate::case::Case;
use crate::io::fields::CHECKPOINT_FILE;
use crate::io::output::{self, OutputError, RunContext, Runner};
use crate::io::rundir::WriteMode;
use crate::io::sweep::{self, MemberRun, NotReusable};
use crate::model::Observer;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What the caller sees of the runs as they go (progress display).
pub trait Hooks: Sync {
    /// The plan has `runs` runs (called once, before any starts).
    fn planned(&self, _runs: usize) {}
    /// Run `index` starts (not called for reused runs); the observer, if any, receives
    /// its samples.
    fn started(&self, index: usize, run: &PlannedRun) -> Option<Box<dyn Observer + Send>>;
    /// Run `index` is done or was reused.
    fn finished(&self, index: usize, run: &PlannedRun, result: &MemberRun);
}

/// Hooks that show nothing.
pub struct Silent;

impl Hooks for Silent {
    fn started(&self, _: usize, _: &PlannedRun) -> Option<Box<dyn Observer + Send>> {
        None
    }
    fn finished(&self, _: usize, _: &PlannedRun, _: &MemberRun) {}
}

/// How a run was obtained.
#[derive(Debug, Clone, PartialEq)]
pub enum Provenance {
    /// Read back: its directory held a completed run of the same input.
    Reused,
    /// Run now from the start; the reason it could not be reused.
    Ran(String),
    /// Continued from its checkpoint.
    Resumed,
}

/// The result of every run of the plan, in [`Plan::runs`] order.
#[derive(Debug, Clone)]
pub struct Executed {
    /// Each run (its record holds the time series, read back for reused runs).
    pub runs: Vec<MemberRun>,
    /// How each was obtained.
    pub provenance: Vec<Provenance>,
}

/// Run every run of `plan` under `out/runs/` with `runner`.
pub fn execute(
    plan: &Plan,
    out: &Path,
    command_line: &[String],
    runner: Runner<'_>,
    hooks: &dyn Hooks,
) -> Result<Executed, OutputError> {
    hooks.planned(plan.runs.len());
    let mut order: Vec<usize> = (0..plan.runs.len()).collect();
    order.sort_by(|&a, &b| plan.runs[b].cost().total_cmp(&plan.runs[a].cost()));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RunResult>>> = Mutex::new((0..plan.runs.len()).map(|_| None).collect());
    let workers = rayon::current_num_threads().max(1);
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&i) = order.get(k) else { break };
                    let r = one(plan, i, out, command_line, runner, hooks);
                    if let Ok((run, _)) = &r {
                        hooks.finished(i, &plan.runs[i], run);
                    }
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut runs = Vec::with_capacity(results.len());
    let mut provenance = Vec::with_capacity(results.len());
    for (i, r) in results.into_iter().enumerate() {
        let (run, p) = match r {
            Some(r) => r?,
            None => {
                return Err(OutputError::Write {
                    path: plan.run_dir(out, i),
                    source: std::io::Error::other("the run was never taken (a worker stopped)"),
                });
            }
        };
        runs.push(run);
        provenance.push(p);
    }
    Ok(Executed { runs, provenance })
}

/// One run's result, or the output error that stopped it.
type RunResult = Result<(MemberRun, Provenance), OutputError>;

/// Run (or reuse) run `i`.
fn one(plan: &Plan, i: usize, out: &Path, command_line: &[String], runner: Runner<'_>, hooks: &dyn Hooks) -> RunResult {
    let run = &plan.runs[i];
    let dir = plan.run_dir(out, i);
    let why = match sweep::load_finished(&run.member, &dir, true) {
        Ok(reused) if snapshots_present(run, &dir) => return Ok((reused, Provenance::Reused)),
        Ok(_) => NotReusable::Missing {
            path: dir.join(crate::io::fields::FIELDS_PVD),
        },
        Err(why) => why,
    };
    let checkpoint = dir.join(CHECKPOINT_FILE);
    let resume = match &run.member.case.case {
        Case::Hex(h) => crate::hex::run::checkpoint_matches(h, &run.member.case.numerics, &checkpoint),
        _ => false,
    };
    // The reproduction owns its run directories: a run that cannot be continued from a
    // verified checkpoint starts again, replacing what is there.
    let ctx = RunContext {
        command_line,
        member: Some(&run.member.info),
        mode: if resume {
            WriteMode::Resume { or_replace: true }
        } else {
            WriteMode::Replace
        },
        ..RunContext::default()
    };
    let mut observer = hooks.started(i, run);
    let extra: Option<&mut dyn Observer> = match observer.as_mut() {
        Some(o) => Some(o.as_mut() as &mut dyn Observer),
        None => None,
    };
    let record = match catch_unwind(AssertUnwindSafe(|| {
        output::run_to_dir(&run.member.case, &dir, &ctx, runner, extra)
    })) {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => return Err(e),
        Err(p) => Err(format!("panic: {}", output::panic_message(p.as_ref()))),
    };
    let provenance = if resume {
        Provenance::Resumed
    } else {
        Provenance::Ran(reason(&why))
    };
    Ok((
        MemberRun {
            info: run.member.info.clone(),
            dir,
            record,
            reused: false,
        },
        provenance,
    ))
}

/// A finished hex run is reusable only with its field snapshots (the field maps and the
/// statements on shapes and films read them): `fields.pvd` and every file it lists.
fn snapshots_present(run: &PlannedRun, dir: &Path) -> bool {
    if !run.is_hex() {
        return true;
    }
    crate::io::vtu::read_pvd(&dir.join(crate::io::fields::FIELDS_PVD))
        .is_ok_and(|files| !files.is_empty() && files.iter().all(|(_, f)| f.is_file()))
}

fn reason(why: &NotReusable) -> String {
    why.kind().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::tests::{fake_runner, temp_dir};
    use crate::paper::plan::FIGURES;
    use std::sync::atomic::AtomicUsize;

    struct Count(AtomicUsize);
    impl Hooks for Count {
        fn started(&self, _: usize, _: &PlannedRun) -> Option<Box<dyn Observer + Send>> {
            self.0.fetch_add(1, Ordering::Relaxed);
            None
        }
        fn finished(&self, _: usize, _: &PlannedRun, _: &MemberRun) {}
    }

    /// A hex run whose summary is gone but whose checkpoint is of the same input is
    /// resumed, not rerun; a checkpoint of another input is removed and the run starts afresh.
    #[test]
    fn interrupted_hex_runs_resume_from_their_checkpoint() {
        let cases = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper");
        let fig11 = FIGURES.iter().find(|f| f.id == "fig11").unwrap();
        let mut plan = Plan::load(&cases, &[fig11]).unwrap();
        plan.override_hex(&crate::paper::plan::HexResolution {
            h: Some(0.25),
            rtol: None,
        });
        let numerics = &mut plan.runs[0].member.case.numerics;
        numerics.t_end = 0.02;
        numerics.profile_times = vec![0.01];
        let out = temp_dir("paper-resume");
        let runner = &crate::io::output::model_runner;
        let first = execute(&plan, &out, &[], runner, &Silent).unwrap();
        assert!(matches!(first.provenance[0], Provenance::Ran(_)));
        let dir = plan.run_dir(&out, 0);
        let Case::Hex(h) = &plan.runs[0].member.case.case else {
            panic!("fig11 is a hex case")
        };
        let checkpoint = dir.join(CHECKPOINT_FILE);
        assert!(crate::hex::run::checkpoint_matches(
            h,
            &plan.runs[0].member.case.numerics,
            &checkpoint
        ));
        // Interrupted: no summary. The checkpoint is used.
        std::fs::remove_file(dir.join(output::SUMMARY_FILE)).unwrap();
        let second = execute(&plan, &out, &[], runner, &Silent).unwrap();
        assert_eq!(second.provenance[0], Provenance::Resumed);
        let final_of = |e: &Executed| {
            e.runs[0]
                .record
                .as_ref()
                .unwrap()
                .outcome
                .as_ref()
                .unwrap()
                .final_values
                .clone()
        };
        assert_eq!(final_of(&first), final_of(&second));
        // Another input: the old checkpoint does not match, is removed, and the run starts afresh.
        let mut other = plan.clone();
        other.runs[0].member.case.numerics.t_end = 0.015;
        assert!(!crate::hex::run::checkpoint_matches(
            h,
            &other.runs[0].member.case.numerics,
            &checkpoint
        ));
        let third = execute(&other, &out, &[], runner, &Silent).unwrap();
        assert_eq!(third.provenance[0], Provenance::Ran("input changed".into()));
        assert_eq!(third.runs[0].status(), "completed");
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn a_second_execution_reuses_every_run_and_a_changed_input_runs_again() {
        let cases = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper");
        let fig13 = FIGURES.iter().find(|f| f.id == "fig13").unwrap();
        let plan = Plan::load(&cases, &[fig13]).unwrap();
        let out = temp_dir("paper-execute");
        let count = Count(AtomicUsize::new(0));
        let first = execute(&plan, &out, &[], &fake_runner, &count).unwrap();
        assert_eq!(count.0.load(Ordering::Relaxed), plan.runs.len());
        assert!(first.provenance.iter().all(|p| matches!(p, Provenance::Ran(_))));
        assert!(first.runs.iter().all(|r| r.status() == "completed"));
        let again = Count(AtomicUsize::new(0));
        let second = execute(&plan, &out, &[], &fake_runner, &again).unwrap();
        assert_eq!(again.0.load(Ordering::Relaxed), 0, "nothing is run twice");
        assert!(second.provenance.iter().all(|p| *p == Provenance::Reused));
        // The series come back with the reused runs, equal to the first ones.
        for (a, b) in first.runs.iter().zip(&second.runs) {
            let (a, b) = (a.record.as_ref().unwrap(), b.record.as_ref().unwrap());
            assert_eq!(a.series.t, b.series.t);
            assert_eq!(a.series.rows, b.series.rows);
        }
        // Change one run's input: only that one runs again.
        let mut changed = plan.clone();
        changed.runs[0].member.case.numerics.t_end *= 0.5;
        let third = Count(AtomicUsize::new(0));
        let r = execute(&changed, &out, &[], &fake_runner, &third).unwrap();
        assert_eq!(third.0.load(Ordering::Relaxed), 1);
        assert_eq!(r.provenance[0], Provenance::Ran("input changed".into()));
        let _ = std::fs::remove_dir_all(&out);
    }
}
