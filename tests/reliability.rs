//! Fault injection: for each way a run can be hurt (a refused resume, a second writer, a
//! damaged or edited checkpoint, an input too large to run, a dissolving bubble, a full
//! disk, bad bytes), make the fault and assert the outcome the program promises
//! (docs/reliability.md). Every output directory these tests write is also checked for
//! non-finite numbers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{BIN, foamgrowth};

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reliability").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Every file under `dir`, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n != ".foamgrowth.lock") {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// No result in `dir` is a non-finite number: no `inf`/`nan` cell in a CSV, no such token
/// in a VTU array, no non-finite value in summary.json's outcome.
fn assert_finite_outputs(dir: &Path) {
    for (path, bytes) in files(dir) {
        let name = path.to_string_lossy().into_owned();
        let body = text(&bytes);
        let bad = |tok: &str| {
            matches!(
                tok.trim().to_ascii_lowercase().as_str(),
                "inf" | "-inf" | "nan" | "+inf"
            )
        };
        if name.ends_with(".csv") {
            for (i, line) in body.lines().enumerate().skip(1) {
                assert!(!line.split(',').any(bad), "{name}, line {}: {line}", i + 1);
            }
        } else if name.ends_with(".vtu") && body.contains("format=\"ascii\"") {
            assert!(
                !body.split_ascii_whitespace().any(bad),
                "{name} holds a non-finite value"
            );
        } else if name.ends_with("summary.json") {
            let v: serde_json::Value = serde_json::from_str(&body).unwrap();
            let outcome = v["outcome"].to_string();
            assert!(
                !outcome.contains("\"inf\"") && !outcome.contains("\"nan\"") && !outcome.contains("\"-inf\""),
                "{name}: {outcome}"
            );
        }
    }
}

/// A short hex run: the paper's 2L:1S cell at a coarse mesh, long enough to interrupt.
const HEX: &str = "model = \"hex\"\n[fluid]\nDe = 9.0\nbeta = 0.5\nN = 10.0\n[bubbles]\nlattice = \"2L1S\"\n\
[numerics]\nh = 0.2\nt_end = 1.5\nsampling = { kind = \"linear\", n = 30 }\n";

fn rows(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count().saturating_sub(1))
}

/// Start a hex run in `dir/out` and stop it with SIGTERM once it has written `after`
/// samples; the exit status and what the second writer said meanwhile.
fn interrupted_run(dir: &Path, after: usize) -> (std::process::ExitStatus, Output) {
    let mut child = Command::new(BIN)
        .args(["run", "hex.toml", "--out", "out", "-q", "--checkpoint-every", "1000"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let csv = dir.join("out/timeseries.csv");
    let start = Instant::now();
    while rows(&csv) < after {
        assert!(start.elapsed() < Duration::from_secs(300), "the run never got going");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be interrupted"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // A second process asks for the same directory while the first writes it.
    let second = foamgrowth(dir, &["run", "hex.toml", "--out", "out", "--force"]);
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    (child.wait().unwrap(), second)
}

#[test]
fn an_interrupted_run_keeps_its_results_refuses_damaged_checkpoints_and_resumes_bit_for_bit() {
    // The uninterrupted reference.
    let reference = temp_dir("reference");
    std::fs::write(reference.join("hex.toml"), HEX).unwrap();
    let o = foamgrowth(&reference, &["run", "hex.toml", "--out", "out", "-q"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let full = std::fs::read(reference.join("out/timeseries.csv")).unwrap();

    let dir = temp_dir("interrupted");
    std::fs::write(dir.join("hex.toml"), HEX).unwrap();
    let (status, second) = interrupted_run(&dir, 5);
    // The second writer was refused with a clear error and changed nothing.
    assert_eq!(second.status.code(), Some(2), "{}", text(&second.stderr));
    assert!(
        text(&second.stderr).contains("being written by another foamgrowth process"),
        "{}",
        text(&second.stderr)
    );
    assert_eq!(
        status.code(),
        Some(130),
        "SIGTERM ends the run with the interrupted status"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    assert!(
        dir.join("out/checkpoint.json").exists(),
        "a checkpoint is written at the signal"
    );
    assert_finite_outputs(&dir.join("out"));
    let before = files(&dir.join("out"));

    // Each damaged or edited checkpoint is refused, and every file stays byte for byte.
    let cp_path = dir.join("out/checkpoint.json");
    let cp = std::fs::read(&cp_path).unwrap();
    let sealed: serde_json::Value = serde_json::from_slice(&cp).unwrap();
    let reseal = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut body = sealed["body"].clone();
        edit(&mut body);
        foamgrowth::model::checkpoint::seal(&body).unwrap().into_bytes()
    };
    let mut flipped = cp.clone();
    let digit = flipped.len() / 2
        + flipped[flipped.len() / 2..]
            .iter()
            .position(u8::is_ascii_digit)
            .unwrap();
    flipped[digit] = if flipped[digit] == b'9' {
        b'1'
    } else {
        flipped[digit] + 1
    };
    let variants: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", cp[..cp.len() / 2].to_vec(), "truncated"),
        ("empty", vec![], "not a foamgrowth checkpoint"),
        ("a flipped digit", flipped, "integrity check"),
        (
            "an edited next target, resealed",
            reseal(&|b| b["progress"]["next_target"] = serde_json::json!(30)),
            "next target",
        ),
        (
            "a scaled concentration, resealed",
            reseal(&|b| {
                for c in b["state"]["c"].as_array_mut().unwrap() {
                    *c = serde_json::json!(c.as_f64().unwrap() * 1.5);
                }
            }),
            "total gas",
        ),
        (
            "a stretched A, resealed",
            reseal(&|b| b["state"]["a"][0] = serde_json::json!([1.0, 2.0, 1.0])),
            "positive definite",
        ),
    ];
    for (what, bytes, expected) in &variants {
        std::fs::write(&cp_path, bytes).unwrap();
        let o = foamgrowth(&dir, &["run", "hex.toml", "--out", "out", "--resume"]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", text(&o.stderr));
        assert!(text(&o.stderr).contains(expected), "{what}: {}", text(&o.stderr));
        let mut after = files(&dir.join("out"));
        after.insert("checkpoint.json".into(), before[Path::new("checkpoint.json")].clone());
        assert!(after == before, "{what}: a refused resume changed the results");
        std::fs::write(&cp_path, &cp).unwrap();
    }
    // A changed input is refused the same way.
    std::fs::write(dir.join("other.toml"), HEX.replace("t_end = 1.5", "t_end = 1.25")).unwrap();
    let o = foamgrowth(&dir, &["run", "other.toml", "--out", "out", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("different input"), "{}", text(&o.stderr));
    assert!(files(&dir.join("out")) == before);
    // A fresh run refuses the directory too.
    let o = foamgrowth(&dir, &["run", "hex.toml", "--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(files(&dir.join("out")) == before);

    // The intact checkpoint resumes, to the uninterrupted result bit for bit.
    let o = foamgrowth(&dir, &["run", "hex.toml", "--out", "out", "-q", "--resume"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("continued from the checkpoint"),
        "{}",
        text(&o.stdout)
    );
    assert_eq!(std::fs::read(dir.join("out/timeseries.csv")).unwrap(), full);
    assert_finite_outputs(&dir.join("out"));
    // Frames are those of the uninterrupted run: no stale frame beyond the collection.
    let frames = std::fs::read_dir(dir.join("out/fields")).unwrap().count();
    let reference_frames = std::fs::read_dir(reference.join("out/fields")).unwrap().count();
    assert_eq!(frames, reference_frames);
    // And a completed run is never touched by a further --resume.
    let done = files(&dir.join("out"));
    let o = foamgrowth(&dir, &["run", "hex.toml", "--out", "out", "--resume"]);
    assert!(o.status.success() && text(&o.stdout).contains("nothing to do"));
    assert!(files(&dir.join("out")) == done);
}

/// Cases `check` must refuse by their size estimate, quickly and without allocating
/// (the process runs under a 1 GB address-space limit).
#[test]
fn oversized_inputs_are_refused_within_a_second_without_large_allocations() {
    let dir = temp_dir("oversized");
    let thousand: Vec<String> = (0..1000).map(|i| format!("{}", 0.5 + 0.001 * i as f64)).collect();
    let cases = [
        ("tiny_h.toml", HEX.replace("h = 0.2", "h = 1e-6"), "numerics.h"),
        (
            "spheres.toml",
            format!(
                "model = \"spheres\"\n[bubbles]\nradii = [{}]\nreservoir = 100\n",
                thousand.join(", ")
            ),
            "bubbles",
        ),
        (
            "across.toml",
            HEX.replace("h = 0.2", "h = 0.2\nelements_across = 1e6"),
            "numerics.elements_across",
        ),
    ];
    for (name, body, field) in &cases {
        std::fs::write(dir.join(name), body).unwrap();
        for cmd in ["check", "run"] {
            let start = Instant::now();
            let out = if cmd == "run" {
                format!("--out o_{name}")
            } else {
                String::new()
            };
            let o = Command::new("bash")
                .args(["-c", &format!("ulimit -v 1000000; exec '{BIN}' {cmd} {name} {out}")])
                .current_dir(&dir)
                .output()
                .unwrap();
            let took = start.elapsed();
            let err = text(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{cmd} {name}: {err}");
            assert!(err.contains(field), "{cmd} {name}: {err}");
            assert!(took < Duration::from_secs(1), "{cmd} {name} took {took:?}");
        }
    }
    let err = text(&foamgrowth(&dir, &["check", "tiny_h.toml"]).stderr);
    assert!(err.contains("MiB") && err.contains("memory_limit_mb"), "{err}");
}

#[test]
fn a_dissolving_hex_bubble_ends_the_run_with_its_event_in_under_a_minute() {
    let dir = temp_dir("dissolving");
    std::fs::write(
        dir.join("gamma.toml"),
        HEX.replace("N = 10.0", "N = 10.0\nGamma = 0.01")
            .replace("h = 0.2", "h = 0.12"),
    )
    .unwrap();
    let start = Instant::now();
    let o = foamgrowth(&dir, &["run", "gamma.toml", "--out", "out", "-q"]);
    assert!(start.elapsed() < Duration::from_secs(60), "took {:?}", start.elapsed());
    assert!(o.status.success(), "a physical end is a result: {}", text(&o.stderr));
    assert!(text(&o.stdout).starts_with("dissolved at t = "), "{}", text(&o.stdout));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "dissolved");
    let events = s["outcome"]["events"].to_string();
    assert!(events.contains("bubble 1 dissolved"), "{events}");
    // Gas was conserved to the end.
    assert!(s["outcome"]["invariants"][0]["max_abs"].as_f64().unwrap() < 1e-8);
    assert_finite_outputs(&dir.join("out"));
}

#[test]
fn a_dissolving_shell_bubble_reports_it_and_writes_only_finite_numbers() {
    let dir = temp_dir("shell-dissolves");
    std::fs::write(
        dir.join("shell.toml"),
        "model = \"shell\"\n[fluid]\nDe = 1.0\nbeta = 0.5\nN = 1.0\nGamma = 0.05\n[bubbles]\nradius = 1.0\nfluid_size = 20\n\
         [numerics]\nt_end = 50\n",
    )
    .unwrap();
    let o = foamgrowth(&dir, &["run", "shell.toml", "--out", "out", "-q"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).starts_with("dissolved at t = "), "{}", text(&o.stdout));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "dissolved");
    assert!(s["outcome"]["t_final"].as_f64().unwrap() < 50.0);
    assert_finite_outputs(&dir.join("out"));
}

/// A full disk, made with a file-size limit: writes past it fail (SIGXFSZ ignored, so
/// they return EFBIG). The run stops with a diagnostic, leaves no temporary file and no
/// frame its collection does not list.
#[test]
fn a_full_disk_stops_the_run_cleanly() {
    let dir = temp_dir("full-disk");
    std::fs::write(dir.join("hex.toml"), HEX).unwrap();
    let o = Command::new("bash")
        .args([
            "-c",
            &format!("trap '' XFSZ; ulimit -f 64; exec '{BIN}' --vtu-format ascii run hex.toml --out out -q"),
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("error: "), "{}", text(&o.stderr));
    let out = files(&dir.join("out"));
    assert!(
        !out.keys().any(|p| p.to_string_lossy().ends_with(".tmp")),
        "{:?}",
        out.keys().collect::<Vec<_>>()
    );
    if let Some(pvd) = out.get(Path::new("fields.pvd")) {
        let listed = text(pvd).matches("file=").count();
        let frames = out.keys().filter(|p| p.starts_with("fields")).count();
        assert_eq!(listed, frames, "every frame is listed, and only those");
    }
}

#[test]
fn bad_bytes_and_huge_values_are_refused_with_short_messages() {
    let dir = temp_dir("bad-bytes");
    let mut latin1 = b"model = \"spheres\"\ntitle = \"caf".to_vec();
    latin1.extend([0xe9, b'"', b'\n']);
    std::fs::write(dir.join("latin1.toml"), &latin1).unwrap();
    let o = foamgrowth(&dir, &["check", "latin1.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("offset 30"), "{}", text(&o.stderr));
    // A megabyte line is not echoed back, and no internal type name is shown.
    let long = format!("model = \"spheres\"\nbubbles = \"{}\"\n", "x".repeat(1 << 20));
    std::fs::write(dir.join("long.toml"), long).unwrap();
    let o = foamgrowth(&dir, &["check", "long.toml"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.len() < 2000, "{} bytes of error", err.len());
    assert!(!err.contains("Raw"), "{err}");
    // A 50 MB title is refused at once.
    let title = format!(
        "model = \"spheres\"\ntitle = \"{}\"\n[bubbles]\nradii = [1]\nreservoir = 2\n",
        "t".repeat(50 << 20)
    );
    std::fs::write(dir.join("title.toml"), title).unwrap();
    let start = Instant::now();
    let o = foamgrowth(&dir, &["check", "title.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("at most 200 characters"),
        "{}",
        text(&o.stderr)
    );
    assert!(start.elapsed() < Duration::from_secs(10));
}

#[test]
fn check_refuses_what_would_fail_later() {
    let dir = temp_dir("check-refuses");
    let spheres = "model = \"spheres\"\n[bubbles]\nradii = [1.0, 0.5]\nreservoir = 10\n";
    let cases = [
        (
            HEX.replace("h = 0.2", "h = 0.2\nelements_across = 0.5"),
            "numerics.elements_across",
        ),
        (HEX.replace("h = 0.2", "h = 0.2\ndt_max = 1e-10"), "numerics.dt_max"),
        (HEX.replace("N = 10.0", "N = 10.0\nPhi = 0"), "fluid.Phi"),
        (HEX.replace("h = 0.2", "h = 5"), "numerics.h"),
        (format!("{spheres}[plot]\nymin = 2\nymax = 1\n"), "plot.ymax"),
        (format!("{spheres}[plot]\nymin = nan\n"), "plot.ymin"),
        (format!("{spheres}[plot]\ny = \"no_such_column\"\n"), "plot.y"),
    ];
    for (i, (body, field)) in cases.iter().enumerate() {
        let name = format!("c{i}.toml");
        std::fs::write(dir.join(&name), body).unwrap();
        let o = foamgrowth(&dir, &["check", &name]);
        assert_eq!(o.status.code(), Some(2), "{field}: {}", text(&o.stdout));
        assert!(text(&o.stderr).contains(field), "{field}: {}", text(&o.stderr));
    }
    // A study must vary a setting the model uses.
    std::fs::write(dir.join("hex.toml"), HEX).unwrap();
    let o = foamgrowth(&dir, &["converge", "hex.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("does not use"), "{}", text(&o.stderr));
}
