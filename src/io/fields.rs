//! 2-D field snapshots of a run for ParaView: `fields/field_NNNN.vtu` collected in
//! `fields.pvd`, written by [`FieldWriter`] as they arrive ([`Observer::fields`]).
//! The same observer tells the run where its checkpoint lives ([`Observer::checkpoint`]).

use super::vtu::{UnstructuredGrid, write_pvd};
use crate::model::{CheckpointSpec, Observer};
use std::path::{Path, PathBuf};

/// Name of the ParaView collection of field snapshots.
pub const FIELDS_PVD: &str = "fields.pvd";
/// Sub-directory of the snapshot `.vtu` files.
pub const FIELDS_DIR: &str = "fields";
/// Name of the checkpoint file of a long run.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

/// Writes field snapshots; carries the checkpoint settings of the run.
pub struct FieldWriter {
    dir: PathBuf,
    entries: Vec<(f64, String)>,
    checkpoint: Option<CheckpointSpec>,
}

impl FieldWriter {
    /// Write into `dir`; `resume` asks a long run to continue from `dir/checkpoint.json`.
    pub fn new(dir: &Path, resume: bool) -> Self {
        // A resumed run continues the collection written before it stopped.
        let entries = if resume {
            read_pvd(&dir.join(FIELDS_PVD))
        } else {
            vec![]
        };
        Self {
            dir: dir.to_path_buf(),
            entries,
            checkpoint: Some(CheckpointSpec {
                path: dir.join(CHECKPOINT_FILE),
                resume,
                every_seconds: 30.0,
            }),
        }
    }

    /// Files written so far, relative to the output directory.
    pub fn files(&self) -> Vec<String> {
        if self.entries.is_empty() {
            vec![]
        } else {
            vec![FIELDS_PVD.into(), format!("{FIELDS_DIR}/")]
        }
    }
}

impl Observer for FieldWriter {
    fn start(&mut self, _columns: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn sample(&mut self, _t: f64, _values: &[f64]) -> std::io::Result<()> {
        Ok(())
    }
    fn fields(&mut self, index: usize, t: f64, grid: &UnstructuredGrid) -> std::io::Result<()> {
        std::fs::create_dir_all(self.dir.join(FIELDS_DIR))?;
        let name = format!("{FIELDS_DIR}/field_{index:04}.vtu");
        grid.write(&self.dir.join(&name))?;
        self.entries.truncate(index);
        self.entries.push((t, name));
        super::foam::write_frame(&self.dir, index, t, grid)?;
        write_pvd(&self.dir.join(FIELDS_PVD), &self.entries)
    }
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        self.checkpoint.clone()
    }
}

/// The `(time, file)` entries of a `.pvd` written by [`write_pvd`] (empty if absent or
/// unreadable: a resumed run then starts a new collection).
fn read_pvd(path: &Path) -> Vec<(f64, String)> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|text| super::vtu::parse_pvd(&text).ok())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_writer_continues_the_collection() {
        let dir = std::env::temp_dir().join(format!("foamgrowth-fields-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let g = UnstructuredGrid {
            points: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            cells: vec![(super::super::vtu::CellType::Triangle, vec![0, 1, 2])],
            ..Default::default()
        };
        let mut w = FieldWriter::new(&dir, false);
        for (i, t) in [0.5, 1.0, 2.0].iter().enumerate() {
            w.fields(i, *t, &g).unwrap();
        }
        // Resume after the second snapshot: the third is written again.
        let mut r = FieldWriter::new(&dir, true);
        assert_eq!(r.entries.len(), 3);
        r.fields(2, 2.5, &g).unwrap();
        let e = read_pvd(&dir.join(FIELDS_PVD));
        assert_eq!(e.len(), 3);
        assert_eq!(e[2], (2.5, "fields/field_0002.vtu".to_string()));
        assert_eq!(e[0].0, 0.5);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
