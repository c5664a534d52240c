//! Helpers shared by the integration tests (each test file is its own crate and takes
//! what it needs with `mod common;`).
#![allow(dead_code)]

use foamgrowth::model::{CheckpointSpec, Collect, Observer};
use std::path::Path;
use std::process::{Command, Output};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_foamgrowth");

/// Run the binary with `args` in `dir`.
pub fn foamgrowth(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run foamgrowth")
}

/// An observer that stops the run (as a kill would) after `stop_after` samples.
pub struct Crashing {
    pub inner: Collect,
    pub stop_after: usize,
    pub spec: CheckpointSpec,
}

impl Observer for Crashing {
    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.inner.start(columns)
    }
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        if self.inner.t.len() >= self.stop_after {
            return Err(std::io::Error::other("killed"));
        }
        self.inner.sample(t, values)
    }
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        Some(self.spec.clone())
    }
}
