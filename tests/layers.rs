//! The layering of the crate (ARCHITECTURE.md, "Layers") as a test: a module of `src/` may
//! name (`crate::…`, in code, not in comments) only the modules of the layers below its
//! own. Peers of one layer do not use each other either (no model knows another model).
//! A new top-level module must be given a layer here before the test passes.

use std::path::Path;

/// Top-level modules of `src/` and their layer, bottom (0) to top.
const LAYERS: &[(&str, u8)] = &[
    ("geom", 0),
    ("physics", 1),
    ("ode", 1),
    ("fem", 2),
    ("model", 3),
    ("radial", 4),
    ("hex", 4),
    ("case", 5),
    ("io", 6),
    ("study", 6),
    ("verify", 7),
    ("paper", 7),
    ("cli", 8),
];

fn layer(module: &str) -> Option<u8> {
    LAYERS.iter().find(|(m, _)| *m == module).map(|&(_, l)| l)
}

/// The violations in the text of one file of module `module`: `(line, used module)`.
fn violations(module: &str, text: &str) -> Vec<(usize, String)> {
    let own = layer(module).unwrap_or_else(|| panic!("module `{module}` has no layer in tests/layers.rs"));
    let mut out = vec![];
    for (n, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (i, _) in code.match_indices("crate::") {
            let used: String = code[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if used == module {
                continue;
            }
            match layer(&used) {
                Some(l) if l < own => {}
                Some(_) => out.push((n + 1, used)),
                None => {} // an item of lib.rs itself, or a macro path
            }
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_module_uses_only_the_layers_below_its_own() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    rust_files(&src, &mut files);
    files.sort();
    let mut found = vec![];
    let mut seen = std::collections::BTreeSet::new();
    for path in &files {
        let rel = path.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .into_owned();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        seen.insert(module.clone());
        let text = std::fs::read_to_string(path).unwrap();
        for (line, used) in violations(&module, &text) {
            found.push(format!("{}:{line}: `{module}` uses `{used}`", rel.display()));
        }
    }
    assert!(found.is_empty(), "layer violations:\n{}", found.join("\n"));
    // The table names every module there is (a stale entry would hide nothing, but is noise).
    for (m, _) in LAYERS {
        assert!(
            seen.contains(*m),
            "tests/layers.rs names `{m}`, which src/ does not have"
        );
    }
}

#[test]
fn the_scan_finds_an_upward_or_sideways_use_and_ignores_comments() {
    let text = "use crate::fem::mesh::Mesh;\n\
                let g = crate::io::vtu::mesh_grid(&m); // writes\n\
                // a comment naming crate::paper is fine\n\
                use crate::radial::Numerics;\n";
    let v = violations("hex", text);
    assert_eq!(v, vec![(2, "io".to_string()), (4, "radial".to_string())]);
    assert!(violations("cli", text).is_empty());
}
