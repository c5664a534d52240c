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

/// The file of snapshot `index`, relative to the output directory.
fn frame_name(index: usize) -> String {
    format!("{FIELDS_DIR}/field_{index:04}.vtu")
}

impl FieldWriter {
    /// Write into `dir`, checkpointing every `every_seconds`. A run resumed from a
    /// checkpoint that had written `kept` snapshots continues the collection after them;
    /// frames beyond them (written after the checkpoint, before the run stopped) are
    /// removed, so the collection never lists a frame of a state the run did not continue.
    pub fn new(dir: &Path, kept: usize, every_seconds: f64) -> std::io::Result<Self> {
        let entries = prune(dir, FIELDS_PVD, FIELDS_DIR, kept)?;
        prune(dir, super::foam::FOAM_PVD, super::foam::FOAM_DIR, kept)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            entries,
            checkpoint: Some(CheckpointSpec {
                path: dir.join(CHECKPOINT_FILE),
                every_seconds,
            }),
        })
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
        let name = frame_name(index);
        let path = self.dir.join(&name);
        grid.write(&path)?;
        let mut entries = self.entries[..index.min(self.entries.len())].to_vec();
        entries.push((t, name));
        // A frame the collection cannot list is not kept (a full disk leaves no orphan).
        let listed = super::foam::write_frame(&self.dir, index, t, grid)
            .and_then(|()| write_pvd(&self.dir.join(FIELDS_PVD), &entries));
        if let Err(e) = listed {
            let _ = std::fs::remove_file(&path);
            return Err(e);
        }
        self.entries = entries;
        Ok(())
    }
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        self.checkpoint.clone()
    }
}

/// Keep the first `kept` entries of the collection `dir/pvd` and the frames they list
/// in `dir/frames`; remove every other frame (and the collection, if nothing is kept).
fn prune(dir: &Path, pvd: &str, frames: &str, kept: usize) -> std::io::Result<Vec<(f64, String)>> {
    let mut entries = read_pvd(&dir.join(pvd));
    entries.truncate(kept);
    if let Ok(list) = std::fs::read_dir(dir.join(frames)) {
        for f in list.flatten() {
            let name = format!("{frames}/{}", f.file_name().to_string_lossy());
            if !entries.iter().any(|(_, e)| *e == name) {
                std::fs::remove_file(f.path())?;
            }
        }
    }
    if entries.is_empty() {
        match std::fs::remove_file(dir.join(pvd)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    } else {
        write_pvd(&dir.join(pvd), &entries)?;
    }
    Ok(entries)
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
        let mut w = FieldWriter::new(&dir, 0, 5.0).unwrap();
        for (i, t) in [0.5, 1.0, 2.0, 3.0].iter().enumerate() {
            w.fields(i, *t, &g).unwrap();
        }
        // Resume from a checkpoint taken after the second snapshot: the third and fourth
        // frames (written after it) are removed, and the third is written again.
        let mut r = FieldWriter::new(&dir, 2, 5.0).unwrap();
        assert_eq!(r.entries.len(), 2);
        assert!(!dir.join("fields/field_0003.vtu").exists());
        assert!(!dir.join("fields/field_0002.vtu").exists());
        r.fields(2, 2.5, &g).unwrap();
        let e = read_pvd(&dir.join(FIELDS_PVD));
        assert_eq!(e.len(), 3);
        assert_eq!(e[2], (2.5, "fields/field_0002.vtu".to_string()));
        assert_eq!(e[0].0, 0.5);
        // A fresh writer keeps nothing.
        FieldWriter::new(&dir, 0, 5.0).unwrap();
        assert!(!dir.join(FIELDS_PVD).exists());
        assert_eq!(std::fs::read_dir(dir.join(FIELDS_DIR)).unwrap().count(), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
