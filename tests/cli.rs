//! Integration tests of the `foamgrowth` binary: `check` and `run` on case
//! files in temporary directories.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::foamgrowth;

/// A fresh empty directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

/// Run the binary in `dir` (without `CI`-dependent behaviour mattering: stderr is a pipe).
fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Write `text` to `dir/name` and return the file name.
fn case(dir: &Path, name: &str, text: &str) -> String {
    std::fs::write(dir.join(name), text).expect("write case");
    name.to_string()
}

const SPHERES: &str = "model = \"spheres\"\n[fluid]\nDe = 1.5\n[bubbles]\nradii = [1.0, 0.6]\nreservoir = 20\n";

#[test]
fn check_default_case() {
    let dir = temp_dir("check_default_case");
    let o = foamgrowth(&dir, &["check"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("model: hex") && out.contains("De") && out.contains("beta        = 0.5"),
        "{out}"
    );
    assert!(out.contains("lattice") || out.contains("bidisperse"), "{out}");
}

#[test]
fn check_default_case_file() {
    let dir = temp_dir("check_default_case_file");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/default.toml");
    let o = foamgrowth(&dir, &["check", file.to_str().expect("utf-8 path")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("valid case"));
}

/// `check` on the foam examples: each is accepted and printed as the foam model, with the
/// foam and how it was made; `check --json` names the model and records the origin.
#[test]
fn check_foam_cases_print_the_model_as_foam() {
    let dir = temp_dir("check_foam");
    let foam = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/foam");
    for (stem, made) in [
        ("lattice_2L1S", "patch of the paper's 2L1S hex lattice"),
        ("lattice_1L2S", "patch of the paper's 1L2S hex lattice"),
        ("lognormal32", "random sequential addition of 32 bubbles"),
    ] {
        let file = foam.join(format!("{stem}.toml"));
        let o = foamgrowth(&dir, &["check", file.to_str().expect("utf-8 path")]);
        assert!(o.status.success(), "{stem}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(out.contains("valid case") && out.contains("model: foam"), "{out}");
        assert!(out.contains("cell: periodic foam") && out.contains(made), "{out}");
        let o = foamgrowth(&dir, &["check", "--json", file.to_str().expect("utf-8 path")]);
        assert!(o.status.success(), "{stem}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
        assert_eq!(v["model"], "foam", "{v}");
        assert!(v["input"]["foam"]["way"].is_string(), "{v}");
    }
    let f = case(
        &dir,
        "mixed.toml",
        "model = \"foam\"\n[bubbles]\nlattice = \"2L1S\"\nsizes = \"monodisperse\"\n",
    );
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bubbles.lattice") && stderr(&o).contains("bubbles.sizes"),
        "{}",
        stderr(&o)
    );
}

/// A foam's sizes file is the case file's directory's, in a sweep (over the seed) too, and a
/// sweep plan writes it resolved, so each member's `case.toml` checks in its own directory.
#[test]
fn a_foam_sizes_file_is_found_from_anywhere_and_in_plans() {
    let dir = temp_dir("foam_sizes_file");
    std::fs::create_dir_all(dir.join("cases")).unwrap();
    std::fs::write(dir.join("cases/sizes.csv"), "radius\n1.0\n0.8\n0.7\n0.5\n").unwrap();
    let text = "model = \"foam\"\n[bubbles]\nsizes = \"file\"\nfile = \"sizes.csv\"\ngas_fraction = 0.2\n\
                min_film = 0.2\n[sweep]\n\"bubbles.seed\" = [1, 2]\n";
    std::fs::write(dir.join("cases/foam.toml"), text).unwrap();
    let o = foamgrowth(&dir, &["check", "cases/foam.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("model: foam") || stdout(&o).contains("2 members"),
        "{}",
        stdout(&o)
    );
    let o = foamgrowth(&dir, &["sweep", "plan", "cases/foam.toml", "--out", "plan"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let members: Vec<PathBuf> = std::fs::read_dir(dir.join("plan/members"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(members.len(), 2);
    let mut cells = vec![];
    for m in &members {
        let o = foamgrowth(m, &["check", "case.toml"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = stdout(&o);
        assert!(
            out.contains("model: foam") && out.contains("sizes file, 4 radii"),
            "{out}"
        );
        cells.push(
            out.lines()
                .find(|l| l.starts_with("cell:"))
                .unwrap_or_default()
                .to_string(),
        );
    }
    // The radii and so the cell are the file's; the seeds, and so the placements, differ.
    let split = |c: &str| {
        c.split_once(", thinnest film")
            .map(|(a, b)| (a.to_string(), b.to_string()))
    };
    let (a, b) = (
        split(&cells[0]).expect("cell line"),
        split(&cells[1]).expect("cell line"),
    );
    assert_eq!(a.0, b.0);
    assert_ne!(a.1, b.1, "{cells:?}");
}

#[test]
fn check_bad_value_exits_2_naming_field_and_value() {
    let dir = temp_dir("check_bad_value");
    let f = case(&dir, "bad.toml", &SPHERES.replace("De = 1.5", "De = 1.5\nbeta = 1.5"));
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("fluid.beta") && err.contains("1.5") && err.contains("bad.toml"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn check_typo_key_is_rejected_with_position() {
    let dir = temp_dir("check_typo");
    let f = case(&dir, "typo.toml", &SPHERES.replace("De = 1.5", "Dee = 1.5"));
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("Dee") && err.contains("line 3"), "{err}");
}

#[test]
fn check_syntax_error_keeps_line_and_column() {
    let dir = temp_dir("check_syntax");
    let f = case(&dir, "syntax.toml", "model = \"spheres\"\n[bubbles\n");
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("line 2") && err.contains("column"), "{err}");
}

#[test]
fn check_fluid_and_physical_conflict() {
    let dir = temp_dir("check_conflict");
    let f = case(&dir, "both.toml", &format!("{SPHERES}[physical]\nG = 1e5\n"));
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("`fluid`") && err.contains("`physical`"), "{err}");
}

#[test]
fn check_physical_prints_conversion() {
    let dir = temp_dir("check_physical");
    let f = case(
        &dir,
        "phys.toml",
        &SPHERES.replace("[fluid]\nDe = 1.5\n", "[physical]\nG = 1e5\nD = 1e-11\n"),
    );
    let o = foamgrowth(&dir, &["check", &f]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("physical input") && out.contains("scales") && out.contains("converted"),
        "{out}"
    );
    assert!(out.contains("4.5"), "De = 4.5 expected: {out}");
}

#[test]
fn check_sweep_lists_members() {
    let dir = temp_dir("check_sweep");
    let f = case(
        &dir,
        "sweep.toml",
        &format!(
            "{SPHERES}[sweep]\n\"fluid.beta,fluid.De\" = [[0.0, 9.0], [0.5, 1.5]]\n\"bubbles.reservoir\" = [5, 10, 20]\n"
        ),
    );
    let o = foamgrowth(&dir, &["check", &f]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("6 members") && out.contains("beta=0.5_De=1.5_reservoir=20"),
        "{out}"
    );
}

#[test]
fn check_sweep_bad_member_names_member_and_field() {
    let dir = temp_dir("check_sweep_bad");
    let f = case(
        &dir,
        "sweep.toml",
        &format!("{SPHERES}[sweep]\n\"fluid.beta\" = [0.5, 1.5]\n"),
    );
    let o = foamgrowth(&dir, &["check", &f]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("member 1") && err.contains("fluid.beta") && err.contains("1.5"),
        "{err}"
    );
}

#[test]
fn missing_file_exits_1() {
    let dir = temp_dir("missing_file");
    let o = foamgrowth(&dir, &["check", "nope.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.toml"));
}

#[test]
fn bad_command_line_exits_2() {
    let dir = temp_dir("bad_command_line");
    assert_eq!(foamgrowth(&dir, &["frobnicate"]).status.code(), Some(2));
    assert_eq!(foamgrowth(&dir, &["run", "--bogus"]).status.code(), Some(2));
    assert_eq!(foamgrowth(&dir, &["--version"]).status.code(), Some(0));
}

#[test]
fn run_invalid_case_exits_2_without_output() {
    let dir = temp_dir("run_invalid");
    let f = case(&dir, "bad.toml", &SPHERES.replace("reservoir = 20", "reservoir = -1"));
    let o = foamgrowth(&dir, &["run", &f, "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bubbles.reservoir"));
    assert!(!dir.join("out").exists());
}

// The tests below run the models.

#[test]
fn run_spheres_example_writes_outputs() {
    let dir = temp_dir("run_default");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/examples/two_spheres.toml");
    let o = foamgrowth(&dir, &["run", file.to_str().expect("utf-8 path"), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out_dir = dir.join("out/two_spheres");
    for f in [
        "timeseries.csv",
        "summary.json",
        "plot.png",
        "plot.svg",
        "profiles.csv",
        "profiles.pvd",
    ] {
        assert!(out_dir.join(f).exists(), "{f} missing");
    }
    // Radial fields at the default case's profile_times (0.1, 1, 10) and at the end, 64 cells × 2 bubbles each.
    let prof = std::fs::read_to_string(out_dir.join("profiles.csv")).expect("profiles");
    assert!(
        prof.starts_with("t,bubble,cell,x,r,A_rr,A_tt,N1\n"),
        "{}",
        &prof[..prof.len().min(100)]
    );
    assert_eq!(prof.lines().count(), 1 + 4 * 2 * 64);
    let pvd = std::fs::read_to_string(out_dir.join("profiles.pvd")).expect("pvd");
    assert_eq!(pvd.matches("<DataSet").count(), 4);
    assert!(out_dir.join("profiles/profile_0003.vtu").exists());
    let csv = std::fs::read_to_string(out_dir.join("timeseries.csv")).expect("csv");
    assert!(csv.starts_with("t,size_1,size_2,"), "{}", &csv[..csv.len().min(200)]);
    assert_eq!(csv.lines().count(), 202, "header + 201 samples");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).expect("json"))
            .expect("valid JSON");
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["command_line"][1], "run");
    assert_eq!(summary["input"]["dimensionless"]["N"], "inf");
    assert_eq!(&std::fs::read(out_dir.join("plot.png")).expect("png")[..4], b"\x89PNG");
    let line = stdout(&o);
    assert!(
        line.contains("completed") && line.contains("size_1") && line.contains("out/two_spheres"),
        "{line}"
    );
}

#[test]
fn run_hex_case_writes_series_plots_and_field_snapshots() {
    let dir = temp_dir("run_hex");
    let f = case(
        &dir,
        "hex.toml",
        "model = \"hex\"\n[fluid]\nDe = 9\nbeta = 0.5\nN = 10\n[bubbles]\nlattice = \"1L2S\"\n\
         [numerics]\nh = 0.3\nt_end = 0.05\nsampling = { kind = \"linear\", n = 5 }\nprofile_times = [0.02]\n",
    );
    let o = foamgrowth(&dir, &["run", &f, "--quiet", "--out", "hexout"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("hexout");
    for f in [
        "timeseries.csv",
        "summary.json",
        "plot.png",
        "fields.pvd",
        "checkpoint.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let pvd = std::fs::read_to_string(out.join("fields.pvd")).expect("pvd");
    assert_eq!(
        pvd.matches("<DataSet").count(),
        2,
        "a snapshot at t = 0.02 and the final one"
    );
    let vtu = std::fs::read_to_string(out.join("fields/field_0001.vtu")).expect("vtu");
    assert!(vtu.contains("eigenvalue_difference_A") && vtu.contains("Name=\"velocity\""));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).expect("csv");
    assert!(
        csv.starts_with("t,area_1,area_2,area_ratio,pg_1,pg_2,"),
        "{}",
        &csv[..100]
    );
    assert_eq!(csv.lines().count(), 7);
    // --resume from the finished run's checkpoint reproduces it.
    let again = foamgrowth(&dir, &["run", &f, "--quiet", "--out", "hexout", "--resume"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(std::fs::read_to_string(out.join("timeseries.csv")).expect("csv"), csv);
}

#[test]
fn run_case_file_to_chosen_dir() {
    let dir = temp_dir("run_chosen_dir");
    let f = case(
        &dir,
        "two.toml",
        &format!("{SPHERES}[numerics]\nt_end = 5\nsampling = {{ kind = \"linear\", n = 10 }}\n"),
    );
    let o = foamgrowth(&dir, &["run", &f, "--out", "results", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("results/timeseries.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 12);
    // Default directory from the file stem.
    let o = foamgrowth(&dir, &["run", &f, "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("out/two/summary.json").exists());
}

#[test]
fn run_sweep_writes_table_and_members() {
    let dir = temp_dir("run_sweep");
    let f = case(
        &dir,
        "sweep.toml",
        &format!(
            "{SPHERES}[numerics]\nt_end = 10\n[sweep]\n\"fluid.beta\" = [0.0, 0.5]\n\"bubbles.volumes[1]\" = {{ from = 0.1, to = 0.5, n = 3 }}\n"
        )
        .replace("radii = [1.0, 0.6]", "volumes = [1.0, 0.216]"),
    );
    let o = foamgrowth(&dir, &["run", &f, "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out_dir = dir.join("out/sweep");
    let table = std::fs::read_to_string(out_dir.join("sweep.csv")).expect("sweep.csv");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 7, "{table}");
    assert!(
        lines[0].starts_with("index,label,fluid.beta,bubbles.volumes[1],status,message,t_final,size_1"),
        "{}",
        lines[0]
    );
    assert!(lines[1..].iter().all(|l| l.contains(",completed,")), "{table}");
    let members: Vec<_> = std::fs::read_dir(out_dir.join("members")).expect("members").collect();
    assert_eq!(members.len(), 6);
    assert!(out_dir.join("members/0_beta=0_volumes[1]=0.1/summary.json").exists());
    assert!(
        out_dir
            .join("members/5_beta=0.5_volumes[1]=0.5/timeseries.csv")
            .exists()
    );
    assert!(out_dir.join("sweep.png").exists() && out_dir.join("sweep.svg").exists());
    assert!(stdout(&o).contains("6 completed"));
}

#[test]
fn run_sweep_records_a_failing_member() {
    let dir = temp_dir("run_sweep_failing");
    // One step is not enough to reach t_end: that member stops early, the other completes.
    let f = case(
        &dir,
        "fail.toml",
        &format!("{SPHERES}[numerics]\nt_end = 10\n[sweep]\n\"numerics.max_steps\" = [1, 200000]\n"),
    );
    let o = foamgrowth(&dir, &["run", &f, "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("member 0"), "{}", stderr(&o));
    let table = std::fs::read_to_string(dir.join("out/fail/sweep.csv")).expect("sweep.csv");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 3, "{table}");
    assert!(!lines[1].contains(",completed,"), "{table}");
    assert!(lines[2].contains(",completed,"), "{table}");
}

/// The cells of `sweep.csv` without the `wall_time_s` column, row by row (header first).
fn table_without_wall_time(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .expect("sweep.csv");
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| rec.expect("csv row").iter().map(String::from).collect())
        .collect();
    let wall = rows[0]
        .iter()
        .position(|h| h == "wall_time_s")
        .expect("wall_time_s column");
    rows.into_iter()
        .map(|mut row| {
            row.remove(wall);
            row
        })
        .collect()
}

#[test]
fn run_sweep_resume_reuses_completed_members() {
    let dir = temp_dir("run_sweep_resume");
    let text = format!(
        "{SPHERES}[numerics]\nt_end = 0.5\ncells = 8\nsampling = {{ kind = \"linear\", n = 4 }}\n\
         [sweep]\n\"fluid.beta\" = [0.0, 0.5, 0.8]\n[plot]\nx = \"t\"\ny = \"size_1\"\n"
    );
    let f = case(&dir, "resume.toml", &text);
    let args = ["run", f.as_str(), "--out", "o", "--quiet"];
    let resume = ["run", f.as_str(), "--out", "o", "--quiet", "--resume"];
    let out = dir.join("o");
    let members: Vec<PathBuf> = ["0_beta=0", "1_beta=0.5", "2_beta=0.8"]
        .iter()
        .map(|m| out.join("members").join(m))
        .collect();
    let summaries = || -> Vec<String> {
        members
            .iter()
            .map(|m| std::fs::read_to_string(m.join("summary.json")).expect("summary.json"))
            .collect()
    };

    let o = foamgrowth(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stdout(&o).contains("resume"), "{}", stdout(&o));
    let table = table_without_wall_time(&out.join("sweep.csv"));
    assert_eq!(table.len(), 4);
    let first = summaries();

    // (a) Everything is reused; (b) the table is the same.
    let o = foamgrowth(&dir, &resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("resume: reused 3 of 3 members, ran none"),
        "{}",
        stdout(&o)
    );
    assert_eq!(table_without_wall_time(&out.join("sweep.csv")), table);
    assert_eq!(summaries(), first, "reused members are not rewritten");
    assert!(out.join("sweep.png").exists());

    // (c) A member without summary.json, and only that one, runs again.
    std::fs::remove_file(members[1].join("summary.json")).expect("remove summary");
    let o = foamgrowth(&dir, &resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("resume: reused 2 of 3 members, ran 1 (1 no summary.json)"),
        "{}",
        stdout(&o)
    );
    let now = summaries();
    assert_eq!((&now[0], &now[2]), (&first[0], &first[2]));
    assert_ne!(now[1], first[1]);
    assert!(
        now[1].contains("--resume"),
        "re-run member records the new command line"
    );
    assert_eq!(table_without_wall_time(&out.join("sweep.csv")), table);

    // (d) A changed case file: every member's input differs, all run again.
    std::fs::write(dir.join(&f), text.replace("t_end = 0.5", "t_end = 0.25")).expect("edit case");
    let o = foamgrowth(&dir, &resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("resume: reused 0 of 3 members, ran 3 (3 input changed)"),
        "{}",
        stdout(&o)
    );
    let edited = summaries();
    for (new, old) in edited.iter().zip(&now) {
        assert_ne!(new, old);
        assert!(new.contains("\"t_end\": 0.25"), "{new}");
    }
    let t_final = table[0].iter().position(|h| h == "t_final").expect("t_final column");
    let new_table = table_without_wall_time(&out.join("sweep.csv"));
    assert!(new_table[1..].iter().all(|r| r[t_final] == "0.25"), "{new_table:?}");
    // And a second resume reuses the new runs.
    let o = foamgrowth(&dir, &resume);
    assert!(stdout(&o).contains("reused 3 of 3"), "{}", stdout(&o));
    assert_eq!(table_without_wall_time(&out.join("sweep.csv")), new_table);

    // (e) A member made by other numerical methods (an older program) runs again.
    let path = members[2].join("summary.json");
    let text = std::fs::read_to_string(&path).expect("summary.json");
    let here = format!("\"numerics_revision\": \"{}\"", foamgrowth::model::NUMERICS_REVISION);
    assert!(text.contains(&here), "{text}");
    std::fs::write(&path, text.replace(&here, "\"numerics_revision\": \"an older one\"")).expect("edit");
    let o = foamgrowth(&dir, &resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("resume: reused 2 of 3 members, ran 1 (1 other numerics)"),
        "{}",
        stdout(&o)
    );
    assert!(std::fs::read_to_string(&path).expect("summary.json").contains(&here));
}

#[test]
fn run_single_case_with_resume_runs_it() {
    let dir = temp_dir("run_single_resume");
    let f = case(
        &dir,
        "one.toml",
        &format!("{SPHERES}[numerics]\nt_end = 0.5\ncells = 8\nsampling = {{ kind = \"linear\", n = 4 }}\n"),
    );
    let o = foamgrowth(&dir, &["run", &f, "--out", "o", "-q", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("held nothing to continue"), "{}", stdout(&o));
    let summary = std::fs::read(dir.join("o/summary.json")).unwrap();
    // Resumed again: the finished run of the same input is reused, and nothing is rewritten.
    let o = foamgrowth(&dir, &["run", &f, "--out", "o", "-q", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("nothing to do"), "{}", stdout(&o));
    assert_eq!(std::fs::read(dir.join("o/summary.json")).unwrap(), summary);
}

#[test]
fn converge_reports_second_order_for_a_viscoelastic_sphere() {
    let dir = temp_dir("converge");
    let path = case(
        &dir,
        "c.toml",
        "model = \"spheres\"\n[fluid]\nDe = 1.5\nbeta = 0.8333333333333334\n[bubbles]\nvolumes = [1.0]\nreservoir = 10.0\n\
         [numerics]\nt_end = 1.0\nsampling = { kind = \"times\", times = [] }\n",
    );
    let o = foamgrowth(
        &dir,
        &[
            "converge",
            &path,
            "--cells",
            "16,32,64",
            "--rtols",
            "1e-6,1e-9",
            "--out",
            "r.md",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(dir.join("r.md")).expect("report");
    assert!(
        report.contains("Grid study of `size_1`") && report.contains("Tolerance study"),
        "{report}"
    );
    // The third grid row carries the observed order, which must be close to 2.
    let row = report.lines().find(|l| l.starts_with("| 64 |")).expect("64-cell row");
    let order: f64 = row
        .split('|')
        .nth(4)
        .and_then(|c| c.trim().parse().ok())
        .expect("an order");
    assert!((order - 2.0).abs() < 0.2, "{row}");
    let bad = foamgrowth(&dir, &["converge", &path, "--cells", "16,30,64"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("--cells"), "{}", stderr(&bad));
}

#[test]
fn verify_holds_every_check() {
    let dir = temp_dir("verify");
    let o = foamgrowth(&dir, &["verify"]);
    assert!(o.status.success(), "{}", stdout(&o));
    assert!(stdout(&o).contains(" 0 fail."), "{}", stdout(&o));
}

/// `foamgrowth paper` end to end on Fig. 14 (hex and circles), with the case files of
/// `cases/paper/` shortened to t = 0.05 at a coarse mesh so it takes seconds: the figure,
/// its curve data, the claims and the report are written, and a second run reuses every run.
#[test]
fn paper_draws_a_figure_writes_the_report_and_reuses_runs() {
    let dir = temp_dir("paper-fig14");
    let cases = dir.join("cases");
    std::fs::create_dir_all(&cases).unwrap();
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper");
    for stem in ["fig14_hex", "fig14_circles", "fig14_circles_sqrt15"] {
        let text = std::fs::read_to_string(paper.join(format!("{stem}.toml"))).unwrap();
        let text = text
            .replace("t_end = 4.0", "t_end = 0.05")
            .replace("h = 0.08", "h = 0.25")
            .replace("n = 400", "n = 20")
            .replace("n = 120", "n = 20");
        std::fs::write(cases.join(format!("{stem}.toml")), text).unwrap();
    }
    let args = [
        "paper",
        "--cases",
        "cases",
        "--out",
        "out",
        "--figures",
        "14",
        "--quiet",
    ];
    let o = foamgrowth(&dir, &args);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let out = dir.join("out");
    for f in [
        "fig14/fig14.png",
        "fig14/fig14.svg",
        "report.md",
        "claims.json",
        "runs.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let data: Vec<_> = std::fs::read_dir(out.join("fig14/data")).unwrap().collect();
    assert!(data.len() >= 10, "one CSV per curve: {}", data.len());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Fig. 14") && report.contains("**14.3**"), "{report}");
    // 3 hex runs and 6 circles runs (the 1L:2S circles members of the two circles files are equal).
    assert!(stdout(&o).contains("from 9 runs (0 reused, 9 run"), "{}", stdout(&o));
    let again = foamgrowth(&dir, &args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(stdout(&again).contains("9 reused, 0 run"), "{}", stdout(&again));
}

#[test]
fn paper_refuses_unknown_figures_and_bad_resolutions() {
    let dir = temp_dir("paper-bad");
    let o = foamgrowth(&dir, &["paper", "--figures", "6", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`6` is not a figure"), "{}", stderr(&o));
    let o = foamgrowth(&dir, &["paper", "--hex-h=-0.1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--hex-h = -0.1"), "{}", stderr(&o));
    assert!(!dir.join("out").exists(), "nothing is written for bad input");
}

/// `foamgrowth paper` takes its case files from the binary: from a directory without
/// `cases/`, Fig. 13 (1-D runs only) is drawn; `--cases` with a missing directory is
/// refused, naming it.
#[test]
fn paper_uses_the_embedded_cases_anywhere_and_refuses_a_missing_cases_dir() {
    let dir = temp_dir("paper-embedded");
    assert!(!dir.join("cases").exists());
    let o = foamgrowth(&dir, &["paper", "--figures", "13", "--out", "X", "--quiet"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(dir.join("X/fig13/fig13.png").is_file());
    assert!(dir.join("X/report.md").is_file());
    assert!(stdout(&o).contains("Fig. 13"), "{}", stdout(&o));
    let o = foamgrowth(&dir, &["paper", "--figures", "13", "--cases", "no/such/dir", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--cases: `no/such/dir` is not a directory"),
        "{}",
        stderr(&o)
    );
}

/// The global options: `--threads` sizes the pool and is recorded with the build's
/// revision, the time stamp and the host's cores in summary.json.
#[test]
fn summary_records_threads_revision_time_and_cores() {
    let dir = temp_dir("provenance");
    let f = case(
        &dir,
        "two.toml",
        &format!("{SPHERES}[numerics]\nt_end = 1\nsampling = {{ kind = \"linear\", n = 4 }}\n"),
    );
    let o = foamgrowth(&dir, &["--threads", "1", "run", &f, "-q", "--out", "one"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = foamgrowth(&dir, &["run", &f, "-q", "--out", "two", "--threads=2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |d: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(d).join("summary.json")).unwrap()).unwrap()
    };
    let (one, two) = (read("one"), read("two"));
    assert_eq!(one["threads"], 1);
    assert_eq!(two["threads"], 2);
    let cores = one["host_cores"].as_u64().unwrap();
    assert_eq!(cores as usize, std::thread::available_parallelism().unwrap().get());
    let rev = one["git_revision"].as_str().unwrap();
    let hex = rev.trim_end_matches("-dirty");
    assert!(
        rev == "unknown" || (hex.len() == 40 && hex.chars().all(|c| c.is_ascii_hexdigit())),
        "{rev}"
    );
    let t = one["written_utc"].as_str().unwrap();
    let b = t.as_bytes();
    assert!(
        t.len() == 20 && t.ends_with('Z') && b[4] == b'-' && b[7] == b'-' && b[10] == b'T' && b[13] == b':',
        "{t}"
    );
    assert!(t[..4].parse::<i32>().unwrap() >= 2024, "{t}");
    let o = foamgrowth(&dir, &["--threads", "0", "check"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--threads"), "{}", stderr(&o));
}

#[test]
fn completions_for_three_shells() {
    let dir = temp_dir("completions");
    for (shell, mark) in [
        ("bash", "_foamgrowth()"),
        ("zsh", "#compdef foamgrowth"),
        ("fish", "complete -c foamgrowth"),
    ] {
        let o = foamgrowth(&dir, &["completions", shell]);
        assert!(o.status.success(), "{}", stderr(&o));
        let s = stdout(&o);
        assert!(
            s.contains(mark) && s.contains("fem-export") && s.contains("threads"),
            "{shell}: {}",
            &s[..s.len().min(300)]
        );
    }
    assert_eq!(foamgrowth(&dir, &["completions", "tcsh"]).status.code(), Some(2));
}

#[test]
fn check_json_prints_the_case_as_understood() {
    let dir = temp_dir("check_json");
    let o = foamgrowth(&dir, &["check", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    assert_eq!(v["model"], "hex");
    assert_eq!(v["input"]["dimensionless"]["De"], 9.0);
    assert_eq!(v["input"]["dimensionless"]["beta"], 0.5);
    assert_eq!(v["input"]["numerics"]["t_end"], 10.0);
    // The same `input` as a run's summary.json records.
    let f = case(
        &dir,
        "two.toml",
        &format!("{SPHERES}[numerics]\nt_end = 1\nsampling = {{ kind = \"linear\", n = 4 }}\n"),
    );
    let o = foamgrowth(&dir, &["check", &f, "--json"]);
    let checked: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    assert!(foamgrowth(&dir, &["run", &f, "-q", "--out", "r"]).status.success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(checked["input"], summary["input"]);
    assert_eq!(checked["input"]["dimensionless"]["N"], "inf");
    let s = case(
        &dir,
        "sweep.toml",
        &format!(
            "{SPHERES}[sweep]\n\"fluid.beta,fluid.De\" = [[0.0, 9.0], [0.5, 1.5]]\n\"bubbles.reservoir\" = [5, 10, 20]\n"
        ),
    );
    let o = foamgrowth(&dir, &["check", &s, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    let members = v["sweep"]["members"].as_array().unwrap();
    assert_eq!(members.len(), 6);
    assert_eq!(members[5]["label"], "beta=0.5_De=1.5_reservoir=20");
    assert_eq!(members[5]["parameters"]["bubbles.reservoir"], 20);
    assert_eq!(members[5]["input"]["dimensionless"]["beta"], 0.5);
    // Invalid input still exits 2.
    let bad = case(&dir, "bad.toml", &SPHERES.replace("De = 1.5", "De = -1"));
    assert_eq!(foamgrowth(&dir, &["check", &bad, "--json"]).status.code(), Some(2));
}

/// `fem-export` writes where `scripts/crosscheck_fem.py` reads: `target/fem-export`.
#[test]
fn fem_export_writes_to_target_fem_export() {
    let dir = temp_dir("fem_export");
    let o = foamgrowth(&dir, &["fem-export", "--h", "0.4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("target/fem-export/hex_h0.4.json").is_file());
    let script =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/crosscheck_fem.py")).unwrap();
    assert!(script.contains("ROOT / \"target\" / \"fem-export\""));
}

/// A hex run writes its frames as binary + zlib by default, ASCII with `--vtu-format
/// ascii`, and a foam patch beside every field frame; both read back the same.
#[test]
fn hex_frames_in_each_vtu_format_with_foam_patches() {
    let dir = temp_dir("vtu_formats");
    let f = case(
        &dir,
        "hex.toml",
        "model = \"hex\"\n[fluid]\nDe = 9\nbeta = 0.5\nN = 10\n[bubbles]\nlattice = \"2L1S\"\n\
         [numerics]\nh = 0.25\nt_end = 0.02\nsampling = { kind = \"linear\", n = 2 }\n",
    );
    let mut sizes = vec![];
    for (format, marker) in [
        ("zlib", "vtkZLibDataCompressor"),
        ("ascii", "format=\"ascii\""),
        ("binary", "format=\"binary\""),
    ] {
        let o = foamgrowth(&dir, &["--vtu-format", format, "run", &f, "-q", "--out", format]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = dir.join(format);
        for file in ["fields/field_0000.vtu", "foam/foam_0000.vtu"] {
            let text = std::fs::read_to_string(out.join(file)).unwrap();
            assert!(text.contains(marker), "{format}: {file}");
            sizes.push((format, file, text.len()));
        }
        let pvd = std::fs::read_to_string(out.join("foam.pvd")).unwrap();
        assert!(pvd.contains("file=\"foam/foam_0000.vtu\""), "{pvd}");
    }
    // The compressed frames are the smallest, the ASCII ones the largest.
    let size = |fmt: &str, file: &str| sizes.iter().find(|s| s.0 == fmt && s.1 == file).unwrap().2;
    for file in ["fields/field_0000.vtu", "foam/foam_0000.vtu"] {
        assert!(
            size("zlib", file) < size("binary", file) && size("binary", file) < size("ascii", file),
            "{sizes:?}"
        );
    }
}
