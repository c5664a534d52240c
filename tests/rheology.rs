//! The constitutive models from the command line: the `[fluid]`/`[physical]` keys of
//! issue 13 in `check`, their errors, the schema, and `foamgrowth rheometry`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_foamgrowth");

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rheology-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

fn foamgrowth(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run foamgrowth")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const SHELL: &str = "model = \"shell\"\n[bubbles]\ngeometry = \"sphere\"\nfluid_size = 10\n";

#[test]
fn check_prints_modes_and_reference_scales() {
    let dir = temp_dir("check_scales");
    // The paper's fluid, physical: one mode, tau_ref = tau, and the scales.
    let case = format!("{SHELL}[physical]\nG = 1e5\ntau = 2.0\nmu = 1e5\nD = 1e-12\n");
    std::fs::write(dir.join("a.toml"), case).unwrap();
    let o = foamgrowth(&dir, &["check", "a.toml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("rheology: oldroyd_b, 1 mode(s)"), "{out}");
    assert!(
        out.contains("tau_ref = 2 s") && out.contains("eta0 = 300000 Pa s"),
        "{out}"
    );
    // A three-mode Giesekus spectrum: shown with its scales, then refused for the run.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/examples/polystyrene_3mode.toml");
    let o = foamgrowth(&dir, &["check", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert!(out.contains("giesekus (alpha = 0.3), 3 mode(s)"), "{out}");
    // τ_ref = Σ G τ² / Σ G τ = (2e6 + 5e4 + 1e3)/(2e5 + 5e4 + 1e4).
    let tau_ref = (2e6 + 5e4 + 1e3) / (2e5 + 5e4 + 1e4);
    assert!(out.contains(&format!("tau_ref = {} s", format_g(tau_ref))), "{out}");
    assert!(err.contains("physical.modes") && err.contains("rheometry"), "{err}");
}

/// The crate's CSV number format for plain values.
fn format_g(x: f64) -> String {
    format!("{x}")
}

#[test]
fn bad_rheology_input_names_field_value_and_range() {
    let dir = temp_dir("bad_input");
    for (fluid, field, what) in [
        (
            "model = \"giesekus\"\nalpha = 1.5\nbeta = 0.5\n",
            "fluid.alpha",
            "0 <= alpha <= 1",
        ),
        ("model = \"fene_p\"\nL2 = 2\nbeta = 0.5\n", "fluid.L2", "> 3"),
        (
            "model = \"ptt_linear\"\nepsilon = -1\nbeta = 0.5\n",
            "fluid.epsilon",
            ">= 0",
        ),
        ("model = \"giesekus\"\nbeta = 0.5\n", "fluid.alpha", "missing"),
        ("model = \"fene_cr\"\nalpha = 0.2\nL2 = 10\n", "fluid.alpha", "giesekus"),
        (
            "modes = [{ beta = 0.6, ratio = 1 }, { beta = 0.5, ratio = 2 }]\n",
            "fluid.modes",
            "sum to less than 1",
        ),
        ("modes = [{ beta = 0.2, ratio = 0 }]\n", "fluid.modes[0].ratio", "> 0"),
        (
            "beta = 0.2\nmodes = [{ beta = 0.2, ratio = 1 }]\n",
            "fluid.beta",
            "one or the other",
        ),
    ] {
        std::fs::write(dir.join("c.toml"), format!("{SHELL}[fluid]\nN = 1\n{fluid}")).unwrap();
        let o = foamgrowth(&dir, &["rheometry", "c.toml", "-o", "out"]);
        assert_eq!(o.status.code(), Some(2), "{fluid}");
        let err = text(&o.stderr);
        assert!(err.contains(field) && err.contains(what), "{fluid}: {err}");
    }
}

#[test]
fn identical_modes_and_the_oldroyd_b_fluid_in_rheometry() {
    // Oldroyd-B: η = η0 at every rate (1 within round-off); two identical modes of
    // β/2 write the same steady table as one of β.
    let dir = temp_dir("rheometry");
    let one = format!("{SHELL}[fluid]\nN = 1\nmodel = \"fene_p\"\nL2 = 50\nbeta = 0.8\n");
    let two = format!(
        "{SHELL}[fluid]\nN = 1\nmodel = \"fene_p\"\nL2 = 50\nmodes = [{{ beta = 0.4, ratio = 1 }}, {{ beta = 0.4, ratio = 1 }}]\n"
    );
    let ob = format!("{SHELL}[fluid]\nN = 1\nbeta = 0.8\n");
    let mut tables = vec![];
    for (name, case) in [("one", &one), ("two", &two), ("ob", &ob)] {
        std::fs::write(dir.join(format!("{name}.toml")), case).unwrap();
        let o = foamgrowth(
            &dir,
            &[
                "rheometry",
                &format!("{name}.toml"),
                "-o",
                name,
                "--points",
                "5",
                "--rate-max",
                "20",
            ],
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        for f in [
            "steady.csv",
            "startup_shear.csv",
            "startup_uniaxial.csv",
            "steady.png",
            "startup.svg",
        ] {
            assert!(dir.join(name).join(f).exists(), "{name}/{f}");
        }
        let csv = std::fs::read_to_string(dir.join(name).join("steady.csv")).unwrap();
        let rows: Vec<Vec<Option<f64>>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().ok()).collect())
            .collect();
        tables.push(rows);
    }
    for (a, b) in tables[0].iter().zip(&tables[1]) {
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.unwrap(), y.unwrap());
            assert!((x - y).abs() <= 1e-9 * x.abs(), "{x} vs {y}");
        }
    }
    // FENE-P thins in shear; Oldroyd-B does not, and has no steady uniaxial state above
    // the coil–stretch transition (rate 0.5 for λ = 1): an empty cell.
    let (fene, ob) = (&tables[0], &tables[2]);
    assert!(fene.last().unwrap()[1].unwrap() < 0.9 * fene[0][1].unwrap());
    for row in ob {
        assert!((row[1].unwrap() - 1.0).abs() < 1e-12, "{row:?}");
        assert_eq!(row[4].is_none(), row[0].unwrap() >= 0.5, "{row:?}");
    }
}

#[test]
fn the_schema_knows_the_rheology_keys() {
    use foamgrowth::io::schema::{case_schema, toml_to_json};
    let v = jsonschema::validator_for(&case_schema()).expect("schema");
    let ok =
        "model = \"shell\"\n[physical]\nmodel = \"ptt_exponential\"\nepsilon = 0.1\nmodes = [{ G = 1e4, tau = 0.5 }]\n";
    let bad = "model = \"shell\"\n[fluid]\nmodel = \"maxwell\"\n";
    let typo = "model = \"shell\"\n[fluid]\nmodes = [{ beta = 0.1, ratoi = 1 }]\n";
    let errors = |t: &str| v.iter_errors(&toml_to_json(&toml::from_str(t).unwrap())).count();
    assert_eq!(errors(ok), 0);
    assert!(errors(bad) > 0 && errors(typo) > 0);
    assert!(foamgrowth::io::case::parse_fluid(bad).is_err());
    assert!(foamgrowth::io::case::parse_fluid(typo).is_err());
    assert!(foamgrowth::io::case::parse_fluid(ok).is_ok());
}

#[test]
fn fit_spectrum_recovers_synthetic_modes() {
    // G', G'' of three modes on the decade grid of the data window, 0.1 to 100 rad/s.
    let dir = temp_dir("fit_spectrum");
    let truth = [(1e5, 0.01), (2e4, 0.1), (5e3, 1.0), (1e3, 10.0)];
    let mut csv = String::from("omega,G',G''\n");
    for i in 0..=30 {
        let w = 10f64.powf(-1.0 + 0.1 * i as f64);
        let (s, l) = truth.iter().fold((0.0, 0.0), |(s, l), &(g, t)| {
            let x = w * t;
            (s + g * x * x / (1.0 + x * x), l + g * x / (1.0 + x * x))
        });
        csv.push_str(&format!("{w},{s},{l}\n"));
    }
    std::fs::write(dir.join("data.csv"), csv).unwrap();
    let o = foamgrowth(&dir, &["fit-spectrum", "data.csv", "-o", "fit"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.starts_with("4 modes"), "{out}");
    // The printed modes parse as [physical] modes and match the truth.
    let toml_part: String = out
        .lines()
        .skip(1)
        .take_while(|l| !l.starts_with("wrote"))
        .collect::<Vec<_>>()
        .join("\n");
    let v: toml::Value = toml::from_str(&toml_part).expect("TOML");
    let modes = v["physical"]["modes"].as_array().unwrap();
    for (m, (g, t)) in modes.iter().zip(truth) {
        // A TOML number: the printed values may be integers (`G = 100000`).
        let num = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
        let (gf, tf) = (num(&m["G"]), num(&m["tau"]));
        assert!((gf / g - 1.0).abs() < 1e-6 && (tf / t - 1.0).abs() < 1e-12, "{gf} {tf}");
    }
    assert!(dir.join("fit/fit.csv").exists() && dir.join("fit/fit.png").exists());
    // Bad data: named row and column.
    std::fs::write(dir.join("bad.csv"), "omega,G',G''\n1,2,x\n").unwrap();
    let o = foamgrowth(&dir, &["fit-spectrum", "bad.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("row 1") && text(&o.stderr).contains("`x`"));
}

#[test]
fn one_physical_mode_and_the_exact_limits_are_the_paper_fluid() {
    use foamgrowth::io::parse_case;
    // `modes = [{ G, tau }]` with one mode: τ_ref = τ, and the groups of `G`, `tau` exactly.
    let a = parse_case(&format!("{SHELL}[physical]\nG = 1e5\ntau = 2\nmu = 1e5\nD = 1e-12\n")).unwrap();
    let b = parse_case(&format!(
        "{SHELL}[physical]\nmodes = [{{ G = 1e5, tau = 2 }}]\nmu = 1e5\nD = 1e-12\n"
    ))
    .unwrap();
    assert_eq!(a.groups, b.groups);
    assert_eq!(a.physical.unwrap().scales, b.physical.unwrap().scales);
    assert!(b.rheology.is_paper_fluid());
    // α = 0 is Oldroyd-B exactly, so the bubble models run it; α > 0 is refused for them.
    let ob = parse_case(&format!("{SHELL}[fluid]\nN = 1\nbeta = 0.5\n")).unwrap();
    let g0 = parse_case(&format!(
        "{SHELL}[fluid]\nN = 1\nbeta = 0.5\nmodel = \"giesekus\"\nalpha = 0\n"
    ))
    .unwrap();
    assert_eq!(ob.groups, g0.groups);
    let e = parse_case(&format!(
        "{SHELL}[fluid]\nN = 1\nbeta = 0.5\nmodel = \"giesekus\"\nalpha = 0.1\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("fluid.model") && e.contains("rheometry"), "{e}");
}
