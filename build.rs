//! Build script: embeds the paper's case files and records the git revision.
//!
//! * `$OUT_DIR/paper_cases.rs` lists every `cases/paper/*.toml` as `(stem, contents)`
//!   through `include_str!`, so `foamgrowth paper` finds its cases wherever it is run
//!   (`paper::plan::EMBEDDED_CASES`).
//! * `FOAMGROWTH_GIT_REVISION` is `git rev-parse HEAD` of the checkout the crate is built
//!   from, with `-dirty` when `git status --porcelain --untracked-files=no` lists changes
//!   (as `git describe --dirty`: untracked files do not count), and `unknown` when there
//!   is no git or the crate is not the top of a work tree (a tarball, or a copy inside
//!   another repository). `summary.json` records it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    paper_cases(&root, &out);
    let revision = git_revision(&root).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=FOAMGROWTH_GIT_REVISION={revision}");
    // What the outputs depend on (listing any path turns off cargo's default of
    // re-running on every change in the package). Edits elsewhere (docs, tests) show in
    // the `-dirty` suffix from the next build that re-runs this script.
    for p in ["build.rs", "Cargo.toml", "Cargo.lock", "src", "cases", "assets"] {
        if root.join(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}

fn paper_cases(root: &Path, out: &Path) {
    let dir = root.join("cases").join("paper");
    let mut cases: Vec<(String, PathBuf)> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter_map(|p| Some((p.file_stem()?.to_str()?.to_string(), p)))
                .collect()
        })
        .unwrap_or_default();
    cases.sort();
    let mut code = String::from(
        "/// The case files of `cases/paper/` at build time: `(file stem, contents)`, by stem.\n\
         pub static EMBEDDED_CASES: &[(&str, &str)] = &[\n",
    );
    for (stem, path) in &cases {
        code.push_str(&format!(
            "    ({stem:?}, include_str!({:?})),\n",
            path.display().to_string()
        ));
    }
    code.push_str("];\n");
    std::fs::write(out.join("paper_cases.rs"), code).expect("write paper_cases.rs");
}

fn git(root: &Path, args: &[&str]) -> Option<String> {
    // No optional locks: `git status` must not refresh the index, which would look like a
    // change and run this script again on the next build.
    let o = Command::new("git")
        .env("GIT_OPTIONAL_LOCKS", "0")
        .arg("-C")
        .arg(root)
        .args(args)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn git_revision(root: &Path) -> Option<String> {
    let top = PathBuf::from(git(root, &["rev-parse", "--show-toplevel"])?);
    if top.canonicalize().ok()? != root.canonicalize().ok()? {
        return None;
    }
    // Re-run when HEAD moves (a commit, a checkout) or the index changes (an add).
    for path in ["HEAD", "index"] {
        if let Some(p) = git(root, &["rev-parse", "--git-path", path]) {
            let p = root.join(p);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    if let Some(r) = git(root, &["symbolic-ref", "-q", "HEAD"])
        && let Some(p) = git(root, &["rev-parse", "--git-path", &r])
        && root.join(&p).exists()
    {
        println!("cargo:rerun-if-changed={}", root.join(p).display());
    }
    let head = git(root, &["rev-parse", "HEAD"])?;
    let dirty = git(root, &["status", "--porcelain", "--untracked-files=no"])?;
    Some(if dirty.is_empty() {
        head
    } else {
        format!("{head}-dirty")
    })
}
