//! Physical units end to end: times given in seconds, SI columns in the time series
//! and the summary, the length scale in the frames, `check` in both units.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::foamgrowth;

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("units-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The columns of a CSV file by name, every cell a number.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = r.headers().expect("header").iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            rec.expect("record")
                .iter()
                .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column `{name}` in {header:?}"));
    rows.iter().map(|r| r[i]).collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json")).expect("JSON")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs())
}

#[test]
fn physical_shell_has_si_columns_equal_to_the_scaled_dimensionless_ones() {
    let dir = temp_dir("physical_shell");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/examples/physical_shell.toml");
    let o = foamgrowth(&dir, &["run", file.to_str().expect("utf-8"), "--out", "out", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("out");
    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    let scales = &s["input"]["physical"]["scales"];
    let (tau, r0, dp) = (
        scales["time"].as_f64().unwrap(),
        scales["length"].as_f64().unwrap(),
        scales["pressure"].as_f64().unwrap(),
    );
    assert_eq!((r0, dp), (1e-6, 9e5), "the example's R0 and p_g0 − p_a");
    let t_end = s["input"]["numerics"]["t_end"].as_f64().unwrap();
    let (h, rows) = read_csv(&out.join("timeseries.csv"));
    let t = column(&h, &rows, "t");
    let t_s = column(&h, &rows, "t [s]");
    assert!(
        close(*t_s.last().unwrap(), t_end * tau),
        "last t [s] = {:?}",
        t_s.last()
    );
    for (a, b) in t.iter().zip(&t_s) {
        assert!(close(a * tau, *b), "{a} · τ != {b}");
    }
    for (dimless, si, scale) in [
        ("radius_1", "radius_1 [m]", r0),
        ("pg_1", "pg_1 [Pa]", dp),
        (
            "size_1",
            "volume_1 [m^3]",
            4.0 * std::f64::consts::PI / 3.0 * r0.powi(3),
        ),
    ] {
        let (a, b) = (column(&h, &rows, dimless), column(&h, &rows, si));
        for (x, y) in a.iter().zip(&b) {
            assert!(close(x * scale, *y), "{dimless} = {x} times {scale} is not {si} = {y}");
        }
    }
    // Henry's law in SI units, c = H p_g with the absolute pressure p_a + (p_g − p_a):
    // an independent check of the concentration scale p_g0/(RT) against the gauge pressure.
    let input = &s["input"]["physical"]["input"];
    let (henry, pa) = (input["H"].as_f64().unwrap(), input["pa"].as_f64().unwrap());
    let (c, pg) = (column(&h, &rows, "c_surface [mol/m^3]"), column(&h, &rows, "pg_1 [Pa]"));
    for (c, pg) in c.iter().zip(&pg) {
        let expected = henry * (pa + pg);
        assert!(
            (c - expected).abs() <= 1e-9 * expected,
            "c = {c} mol/m³, H p_g = {expected}"
        );
    }
    // The radius grew: the SI columns carry the run, not a constant.
    let r = column(&h, &rows, "radius_1 [m]");
    assert!(r.last().unwrap() > &(1.5 * r[0]), "{r:?}");
    // summary.json: the final values in SI units.
    let fin = &s["final_si"];
    assert!(close(fin["t [s]"].as_f64().unwrap(), t_end * tau));
    assert!(close(fin["radius_1 [m]"].as_f64().unwrap(), *r.last().unwrap()));
    // The frames carry R0 in metres; points stay in units of R0.
    let vtu = std::fs::read_to_string(out.join("profiles/profile_0000.vtu")).expect("vtu");
    assert!(vtu.contains("Name=\"length_scale_m\""), "no length_scale_m");
    let grid = foamgrowth::io::vtu::parse_vtu(&vtu).expect("vtu parses");
    let ls = grid
        .field_data
        .iter()
        .find(|(n, _)| n == "length_scale_m")
        .expect("field");
    assert_eq!(ls.1, vec![r0]);
    assert!(grid.points[0][0] >= 1.0, "points in units of R0, not metres");
}

const SPHERES_SI: &str = "model = \"spheres\"\n[physical]\nG = 1e5\ntau = 1.0\nmu = 1e5\n\
    [bubbles]\nradii = [1.0, 0.6]\nreservoir = 20\n[numerics]\nt_end_s = 3.0\n\
    sampling = { kind = \"linear\", n = 3 }\n";

#[test]
fn a_sweep_over_tau_with_t_end_in_seconds_ends_every_member_at_the_same_time() {
    let dir = temp_dir("sweep_tau");
    let text = format!("{SPHERES_SI}[sweep]\n\"physical.tau\" = [0.5, 1.0, 2.0]\n");
    std::fs::write(dir.join("tau.toml"), text).expect("write case");
    let o = foamgrowth(&dir, &["run", "tau.toml", "--out", "out", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&dir.join("out/sweep.csv"));
    let taus = column(&h, &rows, "physical.tau");
    let t_final = column(&h, &rows, "t_final");
    assert_eq!(taus, [0.5, 1.0, 2.0]);
    let mut members: Vec<PathBuf> = std::fs::read_dir(dir.join("out/members"))
        .expect("members")
        .map(|e| e.expect("entry").path())
        .collect();
    members.sort();
    assert_eq!(members.len(), 3);
    for ((tau, tf), m) in taus.iter().zip(&t_final).zip(&members) {
        // t_end = t_end_s/τ in units of τ: 6, 3, 1.5 ...
        assert!(close(*tf, 3.0 / tau), "member τ = {tau}: t_final = {tf}");
        // ... and every member ends at 3 s.
        let (mh, mrows) = read_csv(&m.join("timeseries.csv"));
        let last = *column(&mh, &mrows, "t [s]").last().unwrap();
        assert!(close(last, 3.0), "member τ = {tau} ends at {last} s");
        assert!(close(summary(m)["final_si"]["t [s]"].as_f64().unwrap(), 3.0));
    }
}

#[test]
fn times_in_seconds_need_physical_and_exclude_the_dimensionless_form() {
    let dir = temp_dir("si_time_errors");
    let both = SPHERES_SI.replace("t_end_s = 3.0", "t_end_s = 3.0\nt_end = 2");
    std::fs::write(dir.join("both.toml"), both).expect("write");
    let o = foamgrowth(&dir, &["check", "both.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("`numerics.t_end`") && e.contains("`numerics.t_end_s`"),
        "{e}"
    );

    let no_physical = "model = \"spheres\"\n[bubbles]\nradii = [1.0]\nreservoir = 20\n[numerics]\n\
        sampling = { kind = \"log\", t_first_s = 0.01 }\n";
    std::fs::write(dir.join("plain.toml"), no_physical).expect("write");
    let o = foamgrowth(&dir, &["check", "plain.toml"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("numerics.sampling.t_first_s") && e.contains("[physical]"),
        "{e}"
    );

    // A bad time in seconds is reported under the key that was given, in seconds.
    let bad = SPHERES_SI.replace("tau = 1.0", "tau = 2.0") + "profile_times_s = [1.0, 9.0]\n";
    std::fs::write(dir.join("bad.toml"), bad).expect("write");
    let o = foamgrowth(&dir, &["check", "bad.toml"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("numerics.profile_times_s[1]") && e.contains("9 s"), "{e}");
}

#[test]
fn check_prints_every_time_in_both_units() {
    let dir = temp_dir("check_times");
    let text = SPHERES_SI.replace("tau = 1.0", "tau = 2.0") + "profile_times_s = [1.0]\n";
    std::fs::write(dir.join("c.toml"), text).expect("write");
    let o = foamgrowth(&dir, &["check", "c.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    // t_end_s = 3 s with τ = 2 s is t_end = 1.5 τ; the first of 3 linear samples 0.5 τ = 1 s.
    for line in ["t_end = 1.5 = 3 s", "at t = 0.5 = 1 s", "profile times: 0.5 = 1 s"] {
        assert!(out.contains(line), "`{line}` not in\n{out}");
    }
}
