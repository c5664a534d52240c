//! The case-file reference `docs/cases.md` is what `foamgrowth schema --markdown`
//! prints (so it cannot drift from the code), and every case file under `cases/`
//! validates against the JSON Schema that `foamgrowth schema` prints.

use foamgrowth::io::schema::{case_markdown, case_schema, toml_to_json};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_foamgrowth");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").path())
    {
        if e.is_dir() {
            toml_files(&e, out);
        } else if e.extension().is_some_and(|x| x == "toml") {
            out.push(e);
        }
    }
}

fn validator() -> jsonschema::Validator {
    jsonschema::validator_for(&case_schema()).expect("the schema is a valid JSON Schema")
}

fn errors(v: &jsonschema::Validator, text: &str) -> Vec<String> {
    let doc: toml::Value = toml::from_str(text).expect("TOML");
    v.iter_errors(&toml_to_json(&doc))
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect()
}

#[test]
fn docs_cases_md_is_the_generated_reference() {
    let committed = std::fs::read_to_string(root().join("docs/cases.md")).expect("docs/cases.md");
    let generated = case_markdown();
    if committed.trim_end() != generated.trim_end() {
        let first = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(committed.lines().count().min(generated.lines().count()));
        panic!(
            "docs/cases.md is stale (first difference at line {}); regenerate it with\n  \
             cargo run --release -- schema --markdown --out docs/cases.md\ncommitted: {:?}\ngenerated: {:?}",
            first + 1,
            committed.lines().nth(first),
            generated.lines().nth(first)
        );
    }
    // The binary prints the same.
    let o = Command::new(BIN).args(["schema", "--markdown"]).output().expect("run");
    assert!(o.status.success());
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim_end(), generated.trim_end());
}

#[test]
fn every_case_file_validates_against_the_schema() {
    let v = validator();
    let mut files = vec![];
    toml_files(&root().join("cases"), &mut files);
    files.sort();
    assert!(files.len() >= 20, "{} case files", files.len());
    let mut bad = vec![];
    for f in &files {
        let e = errors(&v, &std::fs::read_to_string(f).expect("read"));
        if !e.is_empty() {
            bad.push(format!("{}: {}", f.display(), e.join("; ")));
        }
    }
    assert!(bad.is_empty(), "case files the schema refuses:\n{}", bad.join("\n"));
}

#[test]
fn the_schema_refuses_what_the_reader_refuses() {
    let v = validator();
    for (text, what) in [
        ("model = \"sphere\"\n", "an unknown model"),
        ("model = \"spheres\"\ncolour = 3\n", "an unknown top-level key"),
        ("model = \"spheres\"\n[fluid]\nbta = 0.5\n", "a typo in [fluid]"),
        ("model = \"spheres\"\n[fluid]\nDe = \"fast\"\n", "a string for a number"),
        ("model = \"hex\"\n[bubbles]\nlattice = \"3L\"\n", "an unknown lattice"),
        ("model = \"foams\"\n", "an unknown model"),
        (
            "model = \"foam\"\n[bubbles]\nsizes = \"gaussian\"\n",
            "an unknown size distribution",
        ),
        (
            "model = \"foam\"\n[bubbles]\nlattice = [[6.0, 0.0]]\n",
            "one lattice vector",
        ),
        (
            "model = \"spheres\"\n[numerics]\nsampling = { kind = \"cubic\" }\n",
            "an unknown sampling kind",
        ),
        (
            "model = \"spheres\"\n[numerics]\nsampling = { kind = \"log\", m = 3 }\n",
            "a typo in sampling",
        ),
        ("model = \"spheres\"\n[plot]\nlogz = true\n", "a typo in [plot]"),
    ] {
        assert!(!errors(&v, text).is_empty(), "the schema accepts {what}: {text}");
        assert!(foamgrowth::io::parse_input(text).is_err(), "the reader accepts {what}");
    }
    // ... and accepts what it accepts, infinities written either way included.
    let ok = "model = \"spheres\"\n[fluid]\nN = \"inf\"\nGamma = inf\n[bubbles]\nradii = [1.0]\nreservoir = 2\n\
              [sweep]\n\"fluid.beta\" = { from = 0.0, to = 0.5, n = 3 }\n";
    assert_eq!(errors(&v, ok), Vec::<String>::new());
    assert!(foamgrowth::io::parse_input(ok).is_ok());
    let foam = "model = \"foam\"\n[bubbles]\nlattice = [[6.0, 0.0], [0.0, \"inf\"]]\ncentres = [[1, 1]]\nradii = [1]\n";
    assert_eq!(errors(&v, foam), Vec::<String>::new());
    let foam = "model = \"foam\"\n[bubbles]\nlattice = [[6.0, 0.0], [0.0, 6.0]]\ncentres = [[1, 1]]\nradii = [1]\n";
    assert_eq!(errors(&v, foam), Vec::<String>::new());
    assert!(foamgrowth::io::parse_input(foam).is_ok());
}

#[test]
fn schema_subcommand_writes_the_json_schema() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("schema-test");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("case.schema.json");
    let o = Command::new(BIN)
        .args(["schema", "--out", path.to_str().expect("utf-8")])
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("written")).expect("JSON");
    assert_eq!(v, case_schema());
    assert_eq!(v["$schema"], "https://json-schema.org/draft/2020-12/schema");
}
