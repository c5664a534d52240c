//! `docs/outputs.md` against what `foamgrowth run` writes: one short case of each
//! model (and a small sweep) is run, and every CSV column, VTU array and
//! `summary.json` key met must be named in the document (in backticks); the outputs of
//! the periodic cell, which no case file reaches yet, are written by the run's field
//! writer from a snapshot of a small periodic cell and checked the same way. Bubble
//! numbers are collapsed to `k` (`size_2` → `size_k`, `radius_1 [m]` →
//! `radius_k [m]`), array indices to `[]` (`outcome.invariants[].name`).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_foamgrowth");

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("outputs-doc").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

/// Run `foamgrowth run <case> --out <out> --quiet` in `dir`; panics with stderr on failure.
fn run(dir: &Path, case: &str, out: &str) {
    let o = Command::new(BIN)
        .args(["run", case, "--out", out, "--quiet"])
        .current_dir(dir)
        .output()
        .expect("run foamgrowth");
    assert!(
        o.status.success(),
        "foamgrowth run {case}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `name` with every `_<digits>` that ends a word replaced by `_k`.
fn collapse(name: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = name.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if chars[i] == '_' && i + 1 < chars.len() && chars[i + 1].is_ascii_digit() {
            let mut j = i + 1;
            while j < chars.len() && chars[j].is_ascii_digit() {
                j += 1;
            }
            if j == chars.len() || !chars[j].is_alphanumeric() {
                out.push_str("_k");
                i = j;
                continue;
            }
        }
        out.push(chars[i]);
        i += 1;
    }
    out
}

/// The header of a CSV file.
fn csv_header(path: &Path) -> Vec<String> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    r.headers().expect("header").iter().map(String::from).collect()
}

/// The `Name="…"` attributes of a VTU file: its arrays.
fn vtu_arrays(path: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.split("Name=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .map(String::from)
        .collect()
}

/// Every key path of `v`, dotted, arrays of objects as `[]`. The keys of `final_si`
/// are column names: they go to `columns`; those of `sweep_member.parameters` are the
/// swept keys of the case, not names of the program.
fn json_keys(v: &serde_json::Value, path: &str, out: &mut BTreeSet<String>, columns: &mut BTreeSet<String>) {
    if !path.is_empty() {
        out.insert(path.to_string());
    }
    match v {
        serde_json::Value::Object(m) if path == "final_si" => columns.extend(m.keys().map(|k| collapse(k))),
        serde_json::Value::Object(_) if path == "sweep_member.parameters" => {}
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                json_keys(x, &p, out, columns);
            }
        }
        serde_json::Value::Array(a) => {
            for x in a.iter().filter(|x| x.is_object()) {
                json_keys(x, &format!("{path}[]"), out, columns);
            }
            out.remove(&format!("{path}[]"));
        }
        _ => {}
    }
}

fn files_with_ext(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|e| e == ext));
    v.sort();
    v
}

/// What one output directory contains, by kind.
#[derive(Default)]
struct Found {
    /// (file, collapsed name) of every CSV column.
    columns: BTreeSet<(String, String)>,
    /// (file, name) of every VTU array.
    arrays: BTreeSet<(String, String)>,
    /// Every summary.json key path.
    keys: BTreeSet<String>,
}

impl Found {
    fn run_dir(&mut self, what: &str, dir: &Path) {
        for csv in ["timeseries.csv", "profiles.csv"] {
            let p = dir.join(csv);
            if p.exists() {
                for c in csv_header(&p) {
                    self.columns.insert((format!("{what}/{csv}"), collapse(&c)));
                }
            }
        }
        for sub in ["profiles", "fields"] {
            for vtu in files_with_ext(&dir.join(sub), "vtu") {
                for a in vtu_arrays(&vtu) {
                    self.arrays.insert((format!("{what}/{sub}/*.vtu"), a));
                }
            }
        }
        let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
        let v: serde_json::Value = serde_json::from_str(&text).expect("summary.json is JSON");
        let mut si = BTreeSet::new();
        json_keys(&v, "", &mut self.keys, &mut si);
        for c in si {
            self.columns.insert((format!("{what}/summary.json final_si"), c));
        }
    }
}

const CASES: [(&str, &str); 6] = [
    (
        "spheres",
        "model = \"spheres\"\n[fluid]\nDe = 1.5\nbeta = 0.5\n[bubbles]\nradii = [1.0, 0.6]\nreservoir = 20\n\
         [numerics]\nt_end = 2\nsampling = { kind = \"linear\", n = 4 }\nprofile_times = [0.5]\n",
    ),
    (
        "circles",
        "model = \"circles\"\n[fluid]\nDe = 9\nbeta = 0.5\n[bubbles]\nlattice = \"2L1S\"\n\
         [numerics]\nt_end = 1\nsampling = { kind = \"linear\", n = 4 }\n",
    ),
    (
        "shell",
        "model = \"shell\"\n[fluid]\nDe = 4.5\nbeta = 0.5\nN = 1\n[bubbles]\nfluid_size = 10\n\
         [numerics]\nt_end = 1\nsampling = { kind = \"linear\", n = 4 }\nprofile_times = [0.5]\n",
    ),
    (
        "hex",
        "model = \"hex\"\n[fluid]\nDe = 9\nbeta = 0.5\nN = 10\n[bubbles]\nlattice = \"2L1S\"\n\
         [numerics]\nh = 0.25\nt_end = 0.05\nsampling = { kind = \"linear\", n = 3 }\nprofile_times = [0.02]\n",
    ),
    (
        "physical_shell",
        "model = \"shell\"\n[physical]\nG = 1e5\ntau = 2.0\nmu = 1e5\nD = 1e-12\nR0 = 1e-6\n[bubbles]\n\
         fluid_size = 10\n[numerics]\nt_end_s = 2\nsampling = { kind = \"linear\", n = 4 }\nprofile_times_s = [1.0]\n",
    ),
    (
        "physical_hex",
        "model = \"hex\"\n[physical]\nG = 1e5\nmu = 1e5\nD = 1e-11\n[bubbles]\nlattice = \"2L1S\"\n\
         [numerics]\nh = 0.25\nt_end = 0.05\nsampling = { kind = \"linear\", n = 3 }\nprofile_times = [0.02]\n",
    ),
];

const SWEEP: &str = "model = \"spheres\"\n[fluid]\nDe = 1.5\n[bubbles]\nradii = [1.0, 0.6]\nreservoir = 20\n\
     [numerics]\nt_end = 1\nsampling = { kind = \"linear\", n = 2 }\n[sweep]\n\"fluid.beta\" = [0.0, 0.5]\n";

#[test]
fn every_output_column_array_and_summary_key_is_documented() {
    let doc_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/outputs.md");
    let doc = std::fs::read_to_string(&doc_path).expect("docs/outputs.md");
    let documented = |name: &str| doc.contains(&format!("`{name}`"));
    let dir = temp_dir("every_output");
    let mut found = Found::default();
    for (name, text) in CASES {
        std::fs::write(dir.join(format!("{name}.toml")), text).expect("write case");
        run(&dir, &format!("{name}.toml"), name);
        found.run_dir(name, &dir.join(name));
    }
    std::fs::write(dir.join("sweep.toml"), SWEEP).expect("write sweep");
    run(&dir, "sweep.toml", "sweep");
    let swept = ["fluid.beta"];
    for c in csv_header(&dir.join("sweep/sweep.csv")) {
        if !swept.contains(&c.as_str()) {
            found.columns.insert(("sweep/sweep.csv".into(), collapse(&c)));
        }
    }
    let members = dir.join("sweep/members");
    let mut member_dirs: Vec<PathBuf> = std::fs::read_dir(&members)
        .expect("members/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    member_dirs.sort();
    assert_eq!(member_dirs.len(), 2, "two sweep members");
    found.run_dir("sweep/members/*", &member_dirs[0]);

    // The physical cases did produce the things the document promises.
    for (file, column) in [
        ("physical_shell/timeseries.csv", "t [s]"),
        ("physical_shell/timeseries.csv", "volume_k [m^3]"),
        ("physical_hex/timeseries.csv", "area_k [m^2]"),
        ("physical_hex/summary.json final_si", "pg_k [Pa]"),
    ] {
        assert!(
            found.columns.contains(&(file.into(), column.into())),
            "no `{column}` in {file}"
        );
    }
    for file in ["physical_shell/profiles/*.vtu", "physical_hex/fields/*.vtu"] {
        assert!(found.arrays.contains(&(file.into(), "length_scale_m".into())), "{file}");
    }
    assert!(found.keys.contains("sweep_member.parameters"));

    let mut missing: Vec<String> = vec![];
    for (file, c) in &found.columns {
        if !documented(c) {
            missing.push(format!("column `{c}` of {file}"));
        }
    }
    for (file, a) in &found.arrays {
        if !documented(a) {
            missing.push(format!("array `{a}` of {file}"));
        }
    }
    for k in &found.keys {
        if !documented(k) {
            missing.push(format!("summary.json key `{k}`"));
        }
    }
    assert!(
        missing.is_empty(),
        "{} names written by foamgrowth are not documented in docs/outputs.md:\n  {}",
        missing.len(),
        missing.join("\n  ")
    );
    // And the check can fail: a bubble's own name is absent, only its collapsed form is there.
    assert_eq!(collapse("rel_ratio_2"), "rel_ratio_k");
    assert_eq!(collapse("radius_12 [m]"), "radius_k [m]");
    assert!(!documented("rel_ratio_2") && documented("rel_ratio_k"));
}

/// The periodic cell's snapshot of a small foam (two bubbles) with a flow, as the run
/// loop hands it to the field writer.
fn periodic_snapshot() -> foamgrowth::model::frame::UnstructuredGrid {
    use foamgrowth::fem::mesher::MeshOptions;
    use foamgrowth::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use foamgrowth::hex::cell::Flow;
    use foamgrowth::hex::periodic_cell::PeriodicCell;
    use foamgrowth::hex::run_cell::RunCell;
    use foamgrowth::hex::state::CellState;
    let l = foamgrowth::geom::lattice::Lattice::new([1.0, 0.0], [0.35, 0.95]).expect("lattice");
    let bubbles = [
        PeriodicBubble {
            centre: [0.02, 0.5],
            radius: 0.18,
        },
        PeriodicBubble {
            centre: [0.6, 0.3],
            radius: 0.12,
        },
    ];
    let mesh = mesh_torus(&l, &bubbles, &MeshOptions::with_h(0.15), None).expect("mesh");
    let gas = foamgrowth::physics::gas::GasLaw::new(0.1, 1.0);
    let state = CellState::initial_periodic(&mesh, &gas, false);
    let flow = Flow {
        velocity: vec![[0.0; 2]; mesh.nodes.len()],
        pressure: vec![0.0; mesh.n_vertices],
        gradient: [[0.1, 0.0], [0.0, 0.1]],
        frame: state.frame.clone(),
    };
    PeriodicCell::snapshot(&mesh, &state, Some(&flow))
}

#[test]
fn the_periodic_cell_outputs_are_documented() {
    use foamgrowth::model::Observer;
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/outputs.md"))
        .expect("docs/outputs.md");
    let documented = |name: &str| doc.contains(&format!("`{name}`"));
    let dir = temp_dir("periodic");
    let g = periodic_snapshot();
    let mut w = foamgrowth::io::fields::FieldWriter::new(&dir, 0, 30.0).expect("writer");
    for (k, t) in [0.0, 0.5].into_iter().enumerate() {
        w.fields(k, t, &g).expect("snapshot written");
    }
    foamgrowth::io::histogram::write_plot(&dir, "sizes").expect("histogram plot");
    let mut missing = vec![];
    for file in [
        "fields.pvd",
        "foam.pvd",
        "histogram.csv",
        "histogram.png",
        "histogram.svg",
    ] {
        assert!(dir.join(file).exists(), "no {file}");
        if !documented(file) {
            missing.push(format!("file `{file}`"));
        }
    }
    for sub in ["fields", "foam"] {
        let frames = files_with_ext(&dir.join(sub), "vtu");
        assert_eq!(frames.len(), 2, "{sub}/");
        for a in vtu_arrays(&frames[0]) {
            if !documented(&a) {
                missing.push(format!("array `{a}` of the periodic {sub}/*.vtu"));
            }
        }
    }
    for c in csv_header(&dir.join("histogram.csv")) {
        if !documented(&c) {
            missing.push(format!("column `{c}` of histogram.csv"));
        }
    }
    assert!(
        missing.is_empty(),
        "{} names of the periodic cell's outputs are not documented in docs/outputs.md:\n  {}",
        missing.len(),
        missing.join("\n  ")
    );
}
