//! The output directory of a run: one writer at a time, and nothing of an earlier run
//! lost to a new one.
//!
//! Two rules protect what a directory holds:
//!
//! 1. **One writer.** A run (or sweep, or each run of `paper`) takes an exclusive lock on
//!    `DIR/.foamgrowth.lock` for as long as it writes (an advisory `flock`, released by
//!    the kernel when the process ends, however it ends). A second process that wants
//!    the same directory gets [`RunDirError::Busy`], naming the holder's pid and command,
//!    instead of interleaving its rows with the first one's.
//! 2. **No silent overwrite.** What a run may do with the results already there is its
//!    [`WriteMode`]: a fresh run refuses a directory that holds results
//!    ([`RunDirError::Occupied`]); `--resume` continues them from a verified checkpoint or
//!    reuses a completed run of the same input, and checks all of that *before* any file
//!    is opened for writing; only `--force` (or a sweep or reproduction replacing a
//!    member it owns) removes them, and then only the files a run writes
//!    ([`RUN_FILES`]), never anything else in the directory.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The lock file of an output directory.
pub const LOCK_FILE: &str = ".foamgrowth.lock";

/// Every file and directory a run or a sweep writes in its output directory.
pub const RUN_FILES: &[&str] = &[
    "summary.json",
    "timeseries.csv",
    "checkpoint.json",
    "fields.pvd",
    "fields",
    "foam.pvd",
    "foam",
    "histogram.csv",
    "histogram.png",
    "histogram.svg",
    "profiles.csv",
    "profiles.pvd",
    "profiles",
    "plot.png",
    "plot.svg",
    "profiles.png",
    "profiles.svg",
    "sweep.csv",
    "sweep.png",
    "sweep.svg",
    "members",
    "plan.json",
    "plan.sweep.toml",
    "plan.sbatch",
    "plan.logs",
];

/// What a run may do with the results already in its directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WriteMode {
    /// Refuse a directory that holds results.
    #[default]
    Fresh,
    /// Remove the results of an earlier run first (`--force`).
    Replace,
    /// Continue: reuse a completed run of the same input, resume from a verified
    /// checkpoint, or start in a directory without results. Anything else is refused,
    /// unless `or_replace` (a sweep member the sweep owns), which starts again.
    Resume {
        /// Start again (replacing) where there is nothing to continue from.
        or_replace: bool,
    },
}

/// Why a directory cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The directory or its lock file could not be created or removed from.
    #[error("`{}`: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Another process holds the lock.
    #[error(
        "`{}` is being written by another foamgrowth process ({holder}); wait for it to finish or choose another --out",
        dir.display()
    )]
    Busy {
        /// The directory.
        dir: PathBuf,
        /// Who holds it, as the lock file says (`pid 123: foamgrowth run ...`).
        holder: String,
    },
    /// The directory holds results a new run would overwrite.
    #[error(
        "`{}` already holds results ({}){why}: a new run would overwrite them. Use --resume to continue or reuse \
         them, --force to replace them, or another --out",
        dir.display(), files.join(", ")
    )]
    Occupied {
        /// The directory.
        dir: PathBuf,
        /// The run files found.
        files: Vec<String>,
        /// More on why they cannot be continued (may be empty).
        why: String,
    },
}

/// An exclusive hold on an output directory, released when dropped (or when the process ends).
#[derive(Debug)]
pub struct DirLock {
    _file: File,
}

/// Create `dir` if needed and take its lock, recording this process in the lock file.
pub fn lock(dir: &Path, command_line: &[String]) -> Result<DirLock, RunDirError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RunDirError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join(LOCK_FILE);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io(&path))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let holder = std::fs::read_to_string(&path).unwrap_or_default();
            let holder = holder.trim();
            return Err(RunDirError::Busy {
                dir: dir.to_path_buf(),
                holder: if holder.is_empty() {
                    "unknown process".into()
                } else {
                    crate::io::case::shorten(holder, 200)
                },
            });
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io(&path)(e)),
    }
    let me = format!("pid {}: {}\n", std::process::id(), command_line.join(" "));
    file.set_len(0)
        .and_then(|()| file.write_all(me.as_bytes()))
        .map_err(io(&path))?;
    Ok(DirLock { _file: file })
}

/// The run files ([`RUN_FILES`]) present in `dir`.
pub fn results_in(dir: &Path) -> Vec<String> {
    RUN_FILES
        .iter()
        .filter(|f| dir.join(f).symlink_metadata().is_ok())
        .map(|f| f.to_string())
        .collect()
}

/// Remove the run files of `dir` (and nothing else).
pub fn clear(dir: &Path) -> Result<(), RunDirError> {
    for f in results_in(dir) {
        let path = dir.join(&f);
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.map_err(|source| RunDirError::Io { path, source })?;
    }
    Ok(())
}

/// Refuse `dir` if it holds run files: the check of [`WriteMode::Fresh`].
pub fn require_empty(dir: &Path, why: &str) -> Result<(), RunDirError> {
    let files = results_in(dir);
    if files.is_empty() {
        Ok(())
    } else {
        Err(RunDirError::Occupied {
            dir: dir.to_path_buf(),
            files,
            why: why.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::tests::temp_dir;

    #[test]
    fn a_second_lock_on_the_same_directory_is_refused_with_the_holder() {
        let dir = temp_dir("rundir-lock");
        let first = lock(&dir, &["foamgrowth".into(), "run".into(), "a.toml".into()]).unwrap();
        let e = lock(&dir, &["foamgrowth".into()]).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, RunDirError::Busy { .. }), "{e:?}");
        assert!(text.contains(&format!("pid {}", std::process::id())), "{text}");
        assert!(text.contains("run a.toml"), "{text}");
        drop(first);
        lock(&dir, &[]).unwrap();
    }

    #[test]
    fn clear_removes_run_files_only() {
        let dir = temp_dir("rundir-clear");
        std::fs::write(dir.join("summary.json"), "{}").unwrap();
        std::fs::create_dir_all(dir.join("fields")).unwrap();
        std::fs::write(dir.join("fields/field_0000.vtu"), "x").unwrap();
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        assert_eq!(results_in(&dir), vec!["summary.json", "fields"]);
        assert!(require_empty(&dir, "").is_err());
        clear(&dir).unwrap();
        assert!(results_in(&dir).is_empty());
        assert_eq!(std::fs::read_to_string(dir.join("notes.txt")).unwrap(), "mine");
        require_empty(&dir, "").unwrap();
    }
}
