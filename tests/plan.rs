//! A sweep as a batch job array, end to end through the binary: `sweep plan`, each member
//! by `run DIR --member K` (or by `SLURM_ARRAY_TASK_ID`, or by the written sbatch script
//! run by bash as Slurm would), and `sweep collect`, against the one-process sweep.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_foamgrowth");
const TASK: &str = "SLURM_ARRAY_TASK_ID";

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("plan-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

/// Run the binary in `dir`, with `SLURM_ARRAY_TASK_ID` set to `task` (or unset).
fn foamgrowth_task(dir: &Path, args: &[&str], task: Option<&str>) -> Output {
    let mut c = Command::new(BIN);
    c.args(args).current_dir(dir).env_remove(TASK);
    if let Some(t) = task {
        c.env(TASK, t);
    }
    c.output().expect("run foamgrowth")
}

fn foamgrowth(dir: &Path, args: &[&str]) -> Output {
    foamgrowth_task(dir, args, None)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Four short spheres members (two values of beta, two of the small bubble's volume).
const SWEEP: &str = "title = \"plan test\"\nmodel = \"spheres\"\n[fluid]\nDe = 1.5\n[bubbles]\nvolumes = [1.0, 0.216]\n\
                     reservoir = 20\n[numerics]\nt_end = 10\n[sweep]\n\"fluid.beta\" = [0.0, 0.5]\n\
                     \"bubbles.volumes[1]\" = [0.1, 0.3]\n";

fn write_case(dir: &Path) -> String {
    std::fs::write(dir.join("study.toml"), SWEEP).expect("write case");
    "study.toml".into()
}

/// The cells of a CSV file without its `wall_time_s` column, row by row (header first).
fn without_wall_time(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .expect("csv");
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| rec.expect("csv row").iter().map(String::from).collect())
        .collect();
    let wall = rows[0].iter().position(|h| h == "wall_time_s").expect("wall_time_s");
    rows.into_iter()
        .map(|mut row| {
            row.remove(wall);
            row
        })
        .collect()
}

fn member_dirs(plan: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(plan.join("members"))
        .expect("members")
        .map(|e| e.expect("entry").path())
        .collect();
    v.sort();
    v
}

#[test]
fn plan_run_each_member_and_collect_gives_the_sweeps_table() {
    let dir = temp_dir("plan_collect");
    let f = write_case(&dir);
    // The one-process sweep.
    let o = foamgrowth(&dir, &["run", &f, "--out", "local", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The plan: nothing run, one case file per member in the sweep's member directories.
    let o = foamgrowth(&dir, &["sweep", "plan", &f, "--out", "plan", "--time", "5:00"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("plan: 4 members"), "{}", text(&o.stdout));
    let plan = dir.join("plan");
    let names = |d: &Path| -> Vec<String> {
        member_dirs(d)
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&plan), names(&dir.join("local")));
    for m in member_dirs(&plan) {
        assert!(
            m.join("case.toml").is_file() && !m.join("summary.json").exists(),
            "{m:?}"
        );
        // Each member file is a case of its own.
        let o = foamgrowth(&dir, &["check", m.join("case.toml").to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    let script = std::fs::read_to_string(plan.join("plan.sbatch")).expect("script");
    assert!(
        script.starts_with("#!/bin/bash\n") && script.contains("#SBATCH --array=0-3\n"),
        "{script}"
    );
    assert!(script.contains("#SBATCH --time=5:00\n"), "{script}");

    // Collect before any member ran: all four missing, listed; exit 1; a table of four error rows.
    let o = foamgrowth(&dir, &["sweep", "collect", "plan"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("missing: 0-3"), "{}", text(&o.stdout));
    let table = std::fs::read_to_string(plan.join("sweep.csv")).expect("sweep.csv");
    assert_eq!(table.lines().filter(|l| l.contains(",error,")).count(), 4, "{table}");

    // Member 0 by --member, 1 by the variable, 2 by the sbatch script run as Slurm would.
    let o = foamgrowth(&dir, &["run", "plan", "--member", "0"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = foamgrowth_task(&dir, &["run", "plan"], Some("1"));
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("member 1 of 4"), "{}", text(&o.stdout));
    let o = Command::new("bash")
        .arg(plan.join("plan.sbatch"))
        .env(TASK, "2")
        .env_remove("SLURM_CPUS_PER_TASK")
        .current_dir(&dir)
        .output()
        .expect("bash");
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    let o = foamgrowth(&dir, &["sweep", "collect", "plan"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stdout).contains("3 finished, 1 missing"), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("missing: 3\n"), "{}", text(&o.stdout));
    let o = foamgrowth(&dir, &["run", "plan", "--member", "3", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = foamgrowth(&dir, &["sweep", "collect", "plan"]);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    assert!(plan.join("sweep.png").is_file());
    // The same numbers as the one-process sweep (wall times differ, as runs do).
    assert_eq!(
        without_wall_time(&plan.join("sweep.csv")),
        without_wall_time(&dir.join("local/sweep.csv"))
    );
    // And the same bytes as the sweep's own table of these members: `run --resume` on the
    // plan directory reuses all four and writes sweep.csv from their summaries.
    let collected = std::fs::read(plan.join("sweep.csv")).unwrap();
    let o = foamgrowth(&dir, &["run", &f, "--out", "plan", "--resume", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("reused 4 of 4"), "{}", text(&o.stdout));
    assert_eq!(std::fs::read(plan.join("sweep.csv")).unwrap(), collected);
}

#[test]
fn collect_is_byte_identical_to_the_sweep_that_ran_the_members() {
    let dir = temp_dir("plan_bytes");
    let f = write_case(&dir);
    let o = foamgrowth(&dir, &["sweep", "plan", &f, "--out", "p"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The one-process sweep runs every member of the plan directory (none has finished).
    let o = foamgrowth(&dir, &["run", &f, "--out", "p", "--resume", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("reused 0 of 4"), "{}", text(&o.stdout));
    let written = std::fs::read(dir.join("p/sweep.csv")).unwrap();
    std::fs::remove_file(dir.join("p/sweep.csv")).unwrap();
    let o = foamgrowth(&dir, &["sweep", "collect", "p"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(text(&std::fs::read(dir.join("p/sweep.csv")).unwrap()), text(&written));
    // Running a finished member again is "nothing to do": its files stay as they were.
    let m = &member_dirs(&dir.join("p"))[1];
    let before = std::fs::read(m.join("summary.json")).unwrap();
    let o = foamgrowth(&dir, &["run", "p", "--member", "1"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("nothing to do"), "{}", text(&o.stdout));
    assert_eq!(std::fs::read(m.join("summary.json")).unwrap(), before);
}

#[test]
fn collect_lists_the_members_that_failed_and_the_array_to_resubmit() {
    let dir = temp_dir("plan_failed");
    // Members 1 and 3 fail (a step budget of 3); 0 and 2 complete; 4 and 5 never run.
    let case = SWEEP.replace("[0.0, 0.5]", "[0.0, 0.25, 0.5]").replace(
        "\"bubbles.volumes[1]\" = [0.1, 0.3]\n",
        "\"numerics.max_steps\" = [200000, 3]\n",
    );
    std::fs::write(dir.join("study.toml"), case).unwrap();
    let o = foamgrowth(&dir, &["sweep", "plan", "study.toml", "--out", "p"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("plan: 6 members"), "{}", text(&o.stdout));
    for k in ["0", "1", "2", "3"] {
        let o = foamgrowth(&dir, &["run", "p", "--member", k, "--quiet"]);
        assert_eq!(
            o.status.success(),
            k == "0" || k == "2",
            "member {k}: {}",
            text(&o.stderr)
        );
    }
    let o = foamgrowth(&dir, &["sweep", "collect", "p"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    let out = text(&o.stdout);
    assert!(out.contains("2 finished, 2 missing (no run), 2 not finished"), "{out}");
    assert!(
        out.contains("missing: 4-5\n") && out.contains("not finished: 1,3\n"),
        "{out}"
    );
    let e = text(&o.stderr);
    assert!(e.contains("--array=1,3-5") && e.contains("plan.sbatch"), "{e}");
    let table = std::fs::read_to_string(dir.join("p/sweep.csv")).unwrap();
    assert_eq!(table.lines().filter(|l| l.contains(",error,")).count(), 4, "{table}");
}

#[test]
fn a_member_run_names_what_is_wrong() {
    let dir = temp_dir("plan_errors");
    let f = write_case(&dir);
    let o = foamgrowth(&dir, &["sweep", "plan", &f, "--out", "p"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // No index at all: the error names both ways of giving one.
    let o = foamgrowth(&dir, &["run", "p"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains(TASK) && e.contains("--member") && e.contains("0 to 3"),
        "{e}"
    );
    let o = foamgrowth_task(&dir, &["run", "p"], Some("seven"));
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains(TASK) && e.contains("\"seven\""), "{e}");
    let o = foamgrowth(&dir, &["run", "p", "--member", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--member = 4") && text(&o.stderr).contains("4 members"));
    let o = foamgrowth(&dir, &["run", &f, "--member", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("plan directory"), "{}", text(&o.stderr));
    let o = foamgrowth(&dir, &["run", "p", "--member", "1", "--out", "x"]);
    assert_eq!(o.status.code(), Some(2));
    // A directory that is not a plan.
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let o = foamgrowth(&dir, &["run", "empty", "--member", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("plan.json"), "{}", text(&o.stderr));
    let o = foamgrowth(&dir, &["sweep", "collect", "empty"]);
    assert_eq!(o.status.code(), Some(2));
    // An edited member file is refused, nothing run.
    let m = &member_dirs(&dir.join("p"))[2];
    let t = std::fs::read_to_string(m.join("case.toml")).unwrap();
    std::fs::write(m.join("case.toml"), t.replace("De = 1.5", "De = 3.0")).unwrap();
    let o = foamgrowth(&dir, &["run", "p", "--member", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("case.toml") && text(&o.stderr).contains("changed"));
    assert!(!m.join("summary.json").exists());
    // A second plan into the same directory is refused; --force replaces it.
    let o = foamgrowth(&dir, &["sweep", "plan", &f, "--out", "p"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--force"), "{}", text(&o.stderr));
    let o = foamgrowth(&dir, &["sweep", "plan", &f, "--out", "p", "--force"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = foamgrowth(&dir, &["run", "p", "--member", "2", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // A bad sweep value is named, with the member.
    std::fs::write(dir.join("bad.toml"), SWEEP.replace("[0.0, 0.5]", "[0.0, 1.5]")).unwrap();
    let o = foamgrowth(&dir, &["sweep", "plan", "bad.toml", "--out", "b"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains("fluid.beta") && e.contains("1.5") && e.contains("member"),
        "{e}"
    );
    assert!(!dir.join("b/plan.json").exists());
}
