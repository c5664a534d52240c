//! The constitutive models from the command line: the `[fluid]`/`[physical]` keys of
//! issue 13 in `check`, their errors, the schema, and `foamgrowth rheometry`.

use std::path::{Path, PathBuf};

mod common;

use common::foamgrowth;

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rheology-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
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
    // A three-mode Giesekus spectrum: shown with its scales; the shell model runs it.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/examples/polystyrene_3mode.toml");
    let o = foamgrowth(&dir, &["check", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("giesekus (alpha = 0.3), 3 mode(s)"), "{out}");
    // τ_ref = Σ G τ² / Σ G τ = (2e6 + 5e4 + 1e3)/(2e5 + 5e4 + 1e4).
    let tau_ref = (2e6 + 5e4 + 1e3) / (2e5 + 5e4 + 1e4);
    assert!(out.contains(&format!("tau_ref = {} s", format_g(tau_ref))), "{out}");
    // hex runs the same fluid: `check` accepts it there too, with the same modes.
    let hex = std::fs::read_to_string(&file)
        .unwrap()
        .replace("model = \"shell\"", "model = \"hex\"")
        .replace(
            "[bubbles]\ngeometry = \"sphere\"\nfluid_size = 20",
            "[bubbles]\nlattice = \"2L1S\"\nspacing = 3",
        );
    std::fs::write(dir.join("hex.toml"), hex).unwrap();
    let o = foamgrowth(&dir, &["check", "hex.toml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("giesekus (alpha = 0.3), 3 mode(s)"),
        "{}",
        text(&o.stdout)
    );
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
    // α = 0 is Oldroyd-B exactly: hex's case is the paper fluid's; α > 0 is a fluid of its
    // own there, as in the 1-D models.
    const HEX: &str = "model = \"hex\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = 3\n";
    let ob = parse_case(&format!("{HEX}[fluid]\nN = 1\nbeta = 0.5\n")).unwrap();
    let g0 = parse_case(&format!(
        "{HEX}[fluid]\nN = 1\nbeta = 0.5\nmodel = \"giesekus\"\nalpha = 0\n"
    ))
    .unwrap();
    assert_eq!(ob.groups, g0.groups);
    assert_eq!(ob.case, g0.case);
    let g1 = parse_case(&format!(
        "{HEX}[fluid]\nN = 1\nbeta = 0.5\nmodel = \"giesekus\"\nalpha = 0.1\n"
    ))
    .unwrap();
    assert_ne!(ob.case, g1.case);
    assert!(
        parse_case(&format!(
            "{SHELL}[fluid]\nN = 1\nbeta = 0.5\nmodel = \"giesekus\"\nalpha = 0.1\n"
        ))
        .is_ok()
    );
}

// ---------------------------------------------------------------------------
// The 1-D bubble models with these fluids (issue 13, item 3).

use foamgrowth::io::{CaseFile, parse_case};
use foamgrowth::model::{Collect, RunOutcome, RunStatus};

/// The three 1-D models (shell in both geometries), each with an Oldroyd-B fluid of
/// β = 0.5 unless `fluid` says otherwise; short runs at tight tolerances.
fn one_d_cases(fluid: &str) -> Vec<(&'static str, String)> {
    let numerics = "[numerics]\ncells = 24\nrtol = 1e-9\natol = 1e-12\nsampling = { kind = \"linear\", n = 20 }\n";
    vec![
        (
            "spheres",
            format!(
                "model = \"spheres\"\n[fluid]\nDe = 4.5\n{fluid}\n[bubbles]\nvolumes = [1.0, 0.4]\nreservoir = 10\n\
                 {numerics}t_end = 6\n"
            ),
        ),
        (
            "circles",
            format!(
                "model = \"circles\"\n[fluid]\nDe = 4.5\n{fluid}\n[bubbles]\nlattice = \"1L2S\"\nspacing = 3\n\
                 {numerics}t_end = 6\n"
            ),
        ),
        (
            "shell sphere",
            format!(
                "model = \"shell\"\n[fluid]\nDe = 4.5\nN = 1\nGamma = 20\n{fluid}\n[bubbles]\ngeometry = \"sphere\"\n\
                 fluid_size = 10\n{numerics}t_end = 6\n"
            ),
        ),
        (
            "shell circle",
            format!(
                "model = \"shell\"\n[fluid]\nDe = 4.5\nN = 1\n{fluid}\n[bubbles]\ngeometry = \"circle\"\n\
                 fluid_size = 10\n{numerics}t_end = 6\n"
            ),
        ),
    ]
}

fn run(text: &str) -> (CaseFile, RunOutcome, Collect) {
    let case = parse_case(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let mut series = Collect::default();
    let out = case.case.run(&case.numerics, &mut series).expect("run");
    assert!(matches!(out.status, RunStatus::Completed), "{:?}\n{text}", out.status);
    // The run-time invariants: gas conserved, A positive definite.
    for inv in &out.invariants {
        match inv.name.as_str() {
            "gas_defect" => assert!(inv.max_abs < 1e-9, "{text}: gas defect {}", inv.max_abs),
            "min_eig_a" => assert!(inv.max_abs > 0.0, "{text}: min eig {}", inv.max_abs),
            _ => {}
        }
    }
    (case, out, series)
}

/// Largest relative difference of the bubble sizes of two runs over every sample.
fn size_difference(a: &Collect, b: &Collect) -> f64 {
    assert_eq!(a.t, b.t);
    let sizes: Vec<&String> = a.columns.iter().filter(|c| c.starts_with("size_")).collect();
    let mut worst: f64 = 0.0;
    for c in sizes {
        let (x, y) = (a.column(c).unwrap(), b.column(c).unwrap());
        for (u, v) in x.iter().zip(&y) {
            worst = worst.max((u - v).abs() / v.abs().max(1e-300));
        }
    }
    worst
}

#[test]
fn near_limits_of_every_model_are_oldroyd_b_in_the_1d_models() {
    let reference: Vec<Collect> = one_d_cases("beta = 0.5").into_iter().map(|(_, t)| run(&t).2).collect();
    for (fluid, tol) in [
        ("beta = 0.5\nmodel = \"giesekus\"\nalpha = 1e-9", 1e-7),
        ("beta = 0.5\nmodel = \"ptt_linear\"\nepsilon = 1e-9", 1e-7),
        ("beta = 0.5\nmodel = \"ptt_exponential\"\nepsilon = 1e-9", 1e-7),
        ("beta = 0.5\nmodel = \"fene_p\"\nL2 = 1e12", 1e-7),
        ("beta = 0.5\nmodel = \"fene_cr\"\nL2 = 1e12", 1e-7),
        // The exact limits run Oldroyd-B itself: bit for bit.
        ("beta = 0.5\nmodel = \"fene_p\"\nL2 = \"inf\"", 0.0),
        ("beta = 0.5\nmodel = \"giesekus\"\nalpha = 0", 0.0),
    ] {
        for ((name, text), reference) in one_d_cases(fluid).into_iter().zip(&reference) {
            let (case, _, series) = run(&text);
            let d = size_difference(&series, reference);
            assert!(
                d <= tol,
                "{name}, {fluid}: sizes differ from Oldroyd-B by {d:e} (tolerance {tol:e})"
            );
            if tol > 0.0 {
                assert!(!case.rheology.is_paper_fluid(), "{fluid}: the nonlinear path is tested");
            }
        }
    }
}

#[test]
fn identical_modes_are_one_mode_in_the_1d_models() {
    for (model, one, three) in [
        (
            "model = \"oldroyd_b\"",
            "beta = 0.6",
            "modes = [{ beta = 0.2, ratio = 1 }, { beta = 0.2, ratio = 1 }, { beta = 0.2, ratio = 1 }]",
        ),
        (
            "model = \"giesekus\"\nalpha = 0.3",
            "modes = [{ beta = 0.6, ratio = 0.5 }]",
            "modes = [{ beta = 0.2, ratio = 0.5 }, { beta = 0.2, ratio = 0.5 }, { beta = 0.2, ratio = 0.5 }]",
        ),
        (
            "model = \"fene_p\"\nL2 = 20",
            "modes = [{ beta = 0.6, ratio = 1 }]",
            "modes = [{ beta = 0.3, ratio = 1 }, { beta = 0.3, ratio = 1 }]",
        ),
    ] {
        let a = one_d_cases(&format!("{model}\n{one}"));
        let b = one_d_cases(&format!("{model}\n{three}"));
        for ((name, a), (_, b)) in a.iter().zip(&b) {
            let d = size_difference(&run(a).2, &run(b).2);
            // The same equations; the error norm weights the stretches differently
            // (more of them), so the step sequences differ at the tolerance's level.
            assert!(d < 1e-7, "{name}, {model}: {d:e}");
        }
    }
}

#[test]
fn nonlinear_models_differ_from_oldroyd_b_and_fast_modes_are_a_viscosity() {
    let reference: Vec<Collect> = one_d_cases("beta = 0.5").into_iter().map(|(_, t)| run(&t).2).collect();
    // A strongly nonlinear fluid is not Oldroyd-B (so the limits above are not vacuous).
    for fluid in [
        "beta = 0.5\nmodel = \"giesekus\"\nalpha = 0.5",
        "beta = 0.5\nmodel = \"fene_p\"\nL2 = 10",
        "beta = 0.5\nmodel = \"ptt_exponential\"\nepsilon = 0.5",
    ] {
        for ((name, text), reference) in one_d_cases(fluid).into_iter().zip(&reference) {
            let d = size_difference(&run(&text).2, reference);
            assert!(d > 1e-3, "{name}, {fluid}: only {d:e} from Oldroyd-B");
        }
    }
    // A mode much faster than the growth (λ = 1e-5 τ) relaxes to the viscous stress
    // 2 β_i E: the fluid is the Newtonian one of the same zero-shear viscosity (β = 0),
    // whatever the model (A − I = 2λE + O(λ²E²): the nonlinear terms vanish). The grid's
    // quadrature of that stress is second order in the cells while the Newtonian solvent
    // is exact, so (a) the nonlinear models agree with the fast Oldroyd-B mode to
    // O(λ ṡ/s), and (b) the fast Oldroyd-B mode converges to the Newtonian run as the grid
    // is refined.
    let fast = "modes = [{ beta = 0.5, ratio = 1e-5 }]";
    let fast_ob: Vec<Collect> = one_d_cases(fast).into_iter().map(|(_, t)| run(&t).2).collect();
    for fluid in [
        format!("model = \"giesekus\"\nalpha = 0.5\n{fast}"),
        format!("model = \"fene_p\"\nL2 = 10\n{fast}"),
        format!("model = \"ptt_exponential\"\nepsilon = 0.5\n{fast}"),
    ] {
        for ((name, text), reference) in one_d_cases(&fluid).into_iter().zip(&fast_ob) {
            let d = size_difference(&run(&text).2, reference);
            assert!(d < 1e-5, "{name}, {fluid}: {d:e} from the fast Oldroyd-B mode");
        }
    }
    let newtonian = |cells: &str| -> Vec<Collect> {
        one_d_cases("beta = 0")
            .into_iter()
            .map(|(_, t)| run(&t.replace("cells = 24", cells)).2)
            .collect()
    };
    let (n24, n96) = (newtonian("cells = 24"), newtonian("cells = 96"));
    for (((name, text), a), b) in one_d_cases(fast).into_iter().zip(&n24).zip(&n96) {
        let coarse = size_difference(&run(&text).2, a);
        let fine = size_difference(&run(&text.replace("cells = 24", "cells = 96")).2, b);
        eprintln!("{name}: fast mode against Newtonian, 24 cells {coarse:e}, 96 cells {fine:e}");
        // Second order in the grid down to the O(λ ṡ/s) ~ 5e-5 of the limit itself.
        assert!(
            fine < 2e-4 && (fine < coarse / 8.0 || fine < 5e-5),
            "{name}: {coarse:e} -> {fine:e}"
        );
    }
}

// ---------------------------------------------------------------------------
// `spectrum = "file.csv"` (issue 13, item 4).

#[test]
fn a_spectrum_file_is_the_modes_it_lists() {
    let dir = temp_dir("spectrum_file");
    std::fs::create_dir_all(dir.join("case/data")).unwrap();
    std::fs::write(
        dir.join("case/data/ps.csv"),
        "# three modes\nbeta,ratio\n0.3, 1.0\n0.2,0.1\n\n0.05,0.01\n",
    )
    .unwrap();
    let head =
        "model = \"shell\"\n[bubbles]\ngeometry = \"sphere\"\nfluid_size = 10\n[numerics]\ncells = 8\nt_end = 0.5\n";
    let inline = format!(
        "{head}[fluid]\nN = 1\nmodel = \"giesekus\"\nalpha = 0.2\n\
         modes = [{{ beta = 0.3, ratio = 1.0 }}, {{ beta = 0.2, ratio = 0.1 }}, {{ beta = 0.05, ratio = 0.01 }}]\n"
    );
    let file = format!("{head}[fluid]\nN = 1\nmodel = \"giesekus\"\nalpha = 0.2\nspectrum = \"data/ps.csv\"\n");
    std::fs::write(dir.join("case/inline.toml"), &inline).unwrap();
    std::fs::write(dir.join("case/file.toml"), &file).unwrap();
    // The path is the case file's directory's, wherever foamgrowth runs.
    let a = foamgrowth::io::load_case(dir.join("case/inline.toml")).unwrap();
    let b = foamgrowth::io::load_case(dir.join("case/file.toml")).unwrap();
    assert_eq!(a.rheology, b.rheology);
    assert_eq!(a.case, b.case, "the same input, so the same reuse key");
    let o = foamgrowth(&dir, &["check", "case/file.toml"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("3 mode(s)"), "{}", text(&o.stdout));
    let o = foamgrowth(&dir.join("case"), &["run", "file.toml", "--quiet", "--out", "o"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // A case given as text resolves against the working directory.
    assert!(foamgrowth::io::parse_case(&file).is_err());

    // [physical]: G in Pa, tau in s.
    std::fs::write(dir.join("case/data/si.csv"), "G,tau\n2e4,10\n5e4,1\n1e5,0.1\n").unwrap();
    let si = format!(
        "{head}[physical]\nmodel = \"giesekus\"\nalpha = 0.3\nspectrum = \"data/si.csv\"\nmu = 1e3\nD = 1e-11\n"
    );
    std::fs::write(dir.join("case/si.toml"), si).unwrap();
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/examples/polystyrene_3mode.toml");
    let c = foamgrowth::io::load_case(dir.join("case/si.toml")).unwrap();
    let e = foamgrowth::io::load_case(example).unwrap();
    assert_eq!(c.rheology, e.rheology);
    assert_eq!(c.groups.de, e.groups.de);
}

#[test]
fn bad_spectrum_files_name_field_file_line_and_value() {
    let dir = temp_dir("spectrum_errors");
    let head = "model = \"shell\"\n[bubbles]\ngeometry = \"sphere\"\nfluid_size = 10\n[fluid]\nN = 1\n";
    for (csv, what) in [
        ("G,tau\n1,1\n", "line 1"),
        ("beta,ratio\n0.3,1\n0.2\n", "line 3"),
        ("beta,ratio\n0.3,x1\n", "\"x1\" is not a number"),
        ("beta,ratio\n0.3,1\n1.5,1\n", "beta = 1.5"),
        ("beta,ratio\n0.3,0\n", "ratio = 0"),
        ("beta,ratio\n0.6,1\n0.6,0.1\n", "sum to less than 1"),
        ("# nothing\n", "header line \"beta,ratio\""),
        ("beta,ratio\n", "no mode"),
    ] {
        std::fs::write(dir.join("s.csv"), csv).unwrap();
        std::fs::write(dir.join("c.toml"), format!("{head}spectrum = \"s.csv\"\n")).unwrap();
        let o = foamgrowth(&dir, &["check", "c.toml"]);
        assert_eq!(o.status.code(), Some(2), "{csv}");
        let err = text(&o.stderr);
        assert!(err.contains("fluid.spectrum") && err.contains(what), "{csv}: {err}");
        assert!(err.contains("s.csv"), "{csv}: {err}");
    }
    std::fs::write(dir.join("c.toml"), format!("{head}spectrum = \"missing.csv\"\n")).unwrap();
    let err = text(&foamgrowth(&dir, &["check", "c.toml"]).stderr);
    assert!(err.contains("fluid.spectrum") && err.contains("missing.csv"), "{err}");
    std::fs::write(
        dir.join("c.toml"),
        format!("{head}spectrum = \"s.csv\"\nmodes = [{{ beta = 0.2, ratio = 1 }}]\n"),
    )
    .unwrap();
    let err = text(&foamgrowth(&dir, &["check", "c.toml"]).stderr);
    assert!(err.contains("fluid.modes") && err.contains("fluid.spectrum"), "{err}");
}

#[test]
fn a_spectrum_file_in_sweeps_plans_and_reuse() {
    let dir = temp_dir("spectrum_sweep");
    std::fs::create_dir_all(dir.join("cases")).unwrap();
    let csv = dir.join("cases/modes.csv");
    std::fs::write(&csv, "beta,ratio\n0.3,1\n0.2,0.1\n").unwrap();
    let case = "model = \"shell\"\n[bubbles]\ngeometry = \"sphere\"\nfluid_size = 10\n\
                [fluid]\nN = 1\nmodel = \"fene_cr\"\nL2 = 50\nspectrum = \"modes.csv\"\n\
                [numerics]\ncells = 8\nt_end = 0.3\nsampling = { kind = \"linear\", n = 3 }\n\
                [sweep]\n\"fluid.De\" = [2.0, 4.0]\n[plot]\nx = \"t\"\ny = \"size_1\"\n";
    std::fs::write(dir.join("cases/sweep.toml"), case).unwrap();
    // A sweep run from another directory finds the file.
    let run = ["run", "cases/sweep.toml", "--quiet", "--out", "o"];
    let o = foamgrowth(&dir, &run);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let resume = ["run", "cases/sweep.toml", "--quiet", "--out", "o", "--resume"];
    let o = foamgrowth(&dir, &resume);
    assert!(text(&o.stdout).contains("reused 2 of 2"), "{}", text(&o.stdout));
    // A changed spectrum file is a changed input: nothing is reused.
    std::fs::write(&csv, "beta,ratio\n0.3,1\n0.2,0.2\n").unwrap();
    let o = foamgrowth(&dir, &resume);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("reused 0 of 2"), "{}", text(&o.stdout));
    // A plan: each member's case.toml, in its own directory, names the same file.
    let o = foamgrowth(&dir, &["sweep", "plan", "cases/sweep.toml", "--out", "plan"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let members: Vec<PathBuf> = std::fs::read_dir(dir.join("plan/members"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(members.len(), 2);
    for m in &members {
        let o = foamgrowth(m, &["check", "case.toml"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    let o = foamgrowth(&dir.join("plan"), &["run", ".", "--member", "1"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The plan holds the file's digest: a job refuses it once the file has changed, and
    // leaves the finished member as it was.
    let finished_summary = || {
        std::fs::read(
            members
                .iter()
                .find(|m| m.join("summary.json").exists())
                .unwrap()
                .join("summary.json"),
        )
        .unwrap()
    };
    let summary = finished_summary();
    std::fs::write(&csv, "beta,ratio\n0.3,1\n0.2,0.3\n").unwrap();
    let o = foamgrowth(&dir.join("plan"), &["run", ".", "--member", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stdout));
    let err = text(&o.stderr);
    assert!(err.contains("modes.csv") && err.contains("plan again"), "{err}");
    let after = finished_summary();
    assert_eq!(summary, after);
}
