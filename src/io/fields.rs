//! 2-D field snapshots of a run for ParaView: `fields/field_NNNN.vtu` collected in
//! `fields.pvd`, written by [`FieldWriter`] as they arrive ([`Observer::fields`]).
//! With each snapshot it writes the foam patch of the cell (`foam/foam_NNNN.vtu` in
//! `foam.pvd`, [`super::foam`]: the hex cell reflected, the periodic cell translated) and,
//! for a snapshot of the periodic cell (`lattice` in its data set), appends the bubble-size
//! histogram to `histogram.csv` ([`super::histogram`]). A hex snapshot's files are those
//! of before the periodic cell existed, byte for byte.
//!
//! A snapshot that `fields.pvd` cannot list leaves neither its field frame nor its
//! histogram rows behind, so the histogram holds no row of a snapshot the collection does
//! not list. A resumed run keeps the first `kept` snapshots of each file
//! ([`FieldWriter::new`]).
//!
//! The same observer tells the run where its checkpoint lives ([`Observer::checkpoint`]).

use super::histogram::{HISTOGRAM_CSV, HistogramWriter};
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
    histogram: HistogramWriter,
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
    /// The foam patches and the histogram's blocks follow the same rule.
    pub fn new(dir: &Path, kept: usize, every_seconds: f64) -> std::io::Result<Self> {
        let entries = prune(dir, FIELDS_PVD, FIELDS_DIR, kept)?;
        prune(dir, super::foam::FOAM_PVD, super::foam::FOAM_DIR, kept)?;
        let histogram = HistogramWriter::new(dir, kept)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            entries,
            histogram,
            checkpoint: Some(CheckpointSpec {
                path: dir.join(CHECKPOINT_FILE),
                every_seconds,
            }),
        })
    }

    /// Files written so far, relative to the output directory.
    pub fn files(&self) -> Vec<String> {
        let mut files = vec![];
        if !self.entries.is_empty() {
            files.extend([FIELDS_PVD.into(), format!("{FIELDS_DIR}/")]);
        }
        if self.dir.join(super::foam::FOAM_PVD).exists() {
            files.extend([super::foam::FOAM_PVD.into(), format!("{}/", super::foam::FOAM_DIR)]);
        }
        if !self.histogram.is_empty() {
            files.push(HISTOGRAM_CSV.into());
        }
        files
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
        // The histogram first: a periodic snapshot whose sizes cannot be read writes nothing.
        let block = self.histogram.block(index, t, grid).map_err(|e| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("the size histogram of snapshot {index} (t = {t}): {e}"),
            )
        })?;
        std::fs::create_dir_all(self.dir.join(FIELDS_DIR))?;
        let name = frame_name(index);
        let path = self.dir.join(&name);
        grid.write(&path)?;
        let mut entries = self.entries[..index.min(self.entries.len())].to_vec();
        entries.push((t, name));
        // A frame the collection cannot list is not kept (a full disk leaves no orphan).
        let mut appended = false;
        let listed = super::foam::write_frame(&self.dir, index, t, grid)
            .and_then(|()| match &block {
                Some(b) => self.histogram.append(index, b).map(|()| appended = true),
                None => Ok(()),
            })
            .and_then(|()| write_pvd(&self.dir.join(FIELDS_PVD), &entries));
        if let Err(e) = listed {
            let _ = std::fs::remove_file(&path);
            if appended {
                let _ = self.histogram.undo_last();
            }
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

    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::fem::torus_mesh::{PeriodicBubble, PeriodicMesh, mesh_torus};
    use crate::geom::lattice::Lattice;
    use crate::hex::cell::{Flow, SymmetryCell};
    use crate::hex::periodic_cell::PeriodicCell;
    use crate::hex::run_cell::RunCell;
    use crate::hex::state::CellState;
    use crate::io::histogram::{BINS, HEADER, HISTOGRAM_CSV, read_histogram_csv};
    use crate::physics::gas::GasLaw;

    /// The macroscopic velocity gradient of the synthetic flow.
    const G: [[f64; 2]; 2] = [[0.11, 0.03], [-0.02, 0.05]];

    /// A tiny periodic cell (two bubbles, one across a side) and its snapshot at `t` with a
    /// synthetic flow: `u = ũ(node) + G (x − x_node)` on every unwrapped point.
    fn periodic_snapshot(t: f64) -> (PeriodicMesh, UnstructuredGrid) {
        let l = Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap();
        let b = [
            PeriodicBubble {
                centre: [0.02, 0.5],
                radius: 0.18,
            },
            PeriodicBubble {
                centre: [0.6, 0.3],
                radius: 0.12,
            },
        ];
        let mesh = mesh_torus(&l, &b, &MeshOptions::with_h(0.12), None).unwrap();
        let mut state = CellState::initial_periodic(&mesh, &GasLaw::new(0.1, 1.0), false);
        state.t = t;
        let flow = Flow {
            velocity: mesh.nodes.iter().map(|x| [x[1].sin(), 0.5 * x[0].cos()]).collect(),
            pressure: (0..mesh.n_vertices).map(|v| v as f64 * 0.01).collect(),
            gradient: G,
            frame: state.frame.clone(),
        };
        let g = PeriodicCell::snapshot(&mesh, &state, Some(&flow));
        (mesh, g)
    }

    fn field_of<'a>(g: &'a UnstructuredGrid, name: &str) -> &'a [f64] {
        &g.field_data.iter().find(|(n, _)| n == name).unwrap().1
    }

    fn set_field(g: &mut UnstructuredGrid, name: &str, v: Vec<f64>) {
        g.field_data.iter_mut().find(|(n, _)| n == name).unwrap().1 = v;
    }

    #[test]
    fn a_periodic_snapshot_writes_a_patch_of_nine_translates() {
        let dir = crate::io::output::tests::temp_dir("fields-periodic-patch");
        let (mesh, g) = periodic_snapshot(0.25);
        let mut w = FieldWriter::new(&dir, 0, 5.0).unwrap();
        w.fields(0, 0.25, &g).unwrap();
        let entries = crate::io::vtu::read_pvd(&dir.join(super::super::foam::FOAM_PVD)).unwrap();
        assert_eq!(entries, vec![(0.25, dir.join("foam/foam_0000.vtu"))]);
        let patch = crate::io::vtu::read_vtu(&entries[0].1).unwrap();
        patch.validate().unwrap();
        let (np, nc) = (g.points.len(), g.cells.len());
        assert_eq!(nc, mesh.triangles.len());
        assert_eq!(patch.cells.len(), 9 * nc);
        assert_eq!(patch.points.len(), 9 * np);
        let lattice = field_of(&g, "lattice");
        let (l1, l2) = ([lattice[0], lattice[1]], [lattice[2], lattice[3]]);
        let shifts = field_of(&patch, "patch_shifts");
        assert_eq!(field_of(&patch, "patch_images"), &[9.0]);
        assert_eq!(&shifts[..2], &[0.0, 0.0], "image 0 is the cell itself");
        let vector =
            |grid: &UnstructuredGrid, name: &str| grid.point_vectors.iter().find(|(n, _)| n == name).unwrap().1.clone();
        let scalar =
            |grid: &UnstructuredGrid, name: &str| grid.point_data.iter().find(|(n, _)| n == name).unwrap().1.clone();
        let cells =
            |grid: &UnstructuredGrid, name: &str| grid.cell_data.iter().find(|(n, _)| n == name).unwrap().1.clone();
        let (u, pu) = (vector(&g, "velocity"), vector(&patch, "velocity"));
        let (p, pp) = (scalar(&g, "P"), scalar(&patch, "P"));
        let (c, pc) = (scalar(&g, "c"), scalar(&patch, "c"));
        let (a, pa) = (cells(&g, "A_xy"), cells(&patch, "A_xy"));
        let image = cells(&patch, "image");
        let mut seen = std::collections::BTreeSet::new();
        for k in 0..9 {
            let (i, j) = (shifts[2 * k], shifts[2 * k + 1]);
            assert!([-1.0, 0.0, 1.0].contains(&i) && [-1.0, 0.0, 1.0].contains(&j));
            assert!(seen.insert((i as i32, j as i32)), "image {k} repeats a shift");
            let t = [i * l1[0] + j * l2[0], i * l1[1] + j * l2[1]];
            for q in 0..np {
                let (x, y) = (g.points[q], patch.points[k * np + q]);
                assert_eq!(
                    [y[0], y[1], y[2]],
                    [x[0] + t[0], x[1] + t[1], x[2]],
                    "image {k} point {q}"
                );
                // The velocity is periodic up to G: the image moved by t carries u + G t.
                let du = [G[0][0] * t[0] + G[0][1] * t[1], G[1][0] * t[0] + G[1][1] * t[1]];
                assert_eq!(pu[k * np + q], [u[q][0] + du[0], u[q][1] + du[1], u[q][2]]);
                assert_eq!((pp[k * np + q], pc[k * np + q]), (p[q], c[q]));
            }
            for e in 0..nc {
                assert_eq!(image[k * nc + e], k as f64);
                assert_eq!(pa[k * nc + e], a[e]);
                let shifted: Vec<usize> = g.cells[e].1.iter().map(|&v| v + k * np).collect();
                assert_eq!(patch.cells[k * nc + e].1, shifted);
            }
        }
        assert_eq!(field_of(&patch, "TimeValue"), &[0.25]);
        assert_eq!(
            field_of(&patch, "velocity_gradient"),
            &[G[0][0], G[0][1], G[1][0], G[1][1]]
        );
        // A velocity without its gradient cannot be carried to the images: an error naming it.
        let mut bad = g.clone();
        bad.field_data.retain(|(n, _)| n != "velocity_gradient");
        let e = FieldWriter::new(&dir, 1, 5.0)
            .unwrap()
            .fields(1, 0.5, &bad)
            .unwrap_err();
        assert!(e.to_string().contains("velocity_gradient"), "{e}");
        let mut bad = g.clone();
        set_field(&mut bad, "lattice", vec![1.0, 0.0, f64::NAN, 1.0]);
        let e = FieldWriter::new(&dir, 1, 5.0)
            .unwrap()
            .fields(1, 0.5, &bad)
            .unwrap_err();
        assert!(e.to_string().contains("`lattice`"), "{e}");
        // Neither failed snapshot left a frame or a histogram row behind.
        assert!(!dir.join("fields/field_0001.vtu").exists());
        assert_eq!(read_histogram_csv(&dir.join(HISTOGRAM_CSV)).unwrap().len(), 1);
    }

    /// The radii of each snapshot of the histogram test: bubble areas set directly.
    fn radii_at(step: usize) -> Vec<f64> {
        match step {
            0 => vec![0.18, 0.12],
            1 => vec![0.2, 0.1],
            // Beyond 2 × the largest initial radius: the bins widen.
            2 => vec![0.5, 0.0],
            _ => vec![0.3, 0.05],
        }
    }

    fn snapshot_with_radii(g: &UnstructuredGrid, t: f64, radii: &[f64]) -> UnstructuredGrid {
        let mut g = g.clone();
        let areas = radii.iter().map(|r| std::f64::consts::PI * r * r).collect();
        set_field(&mut g, "bubble_areas", areas);
        set_field(&mut g, "TimeValue", vec![t]);
        g
    }

    #[test]
    fn periodic_snapshots_append_size_histograms_and_a_resume_does_not_repeat_them() {
        let dir = crate::io::output::tests::temp_dir("fields-histogram");
        let (_, g) = periodic_snapshot(0.0);
        // The snapshot's own areas are the mesh's bubbles.
        assert_eq!(field_of(&g, "bubble_areas").len(), 2);
        let times = [0.0, 0.5, 1.0, 2.0];
        let mut w = FieldWriter::new(&dir, 0, 5.0).unwrap();
        for (k, &t) in times.iter().enumerate() {
            w.fields(k, t, &snapshot_with_radii(&g, t, &radii_at(k))).unwrap();
        }
        assert!(w.files().contains(&HISTOGRAM_CSV.to_string()));
        let path = dir.join(HISTOGRAM_CSV);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(&format!("{HEADER}\n")));
        let h = read_histogram_csv(&path).unwrap();
        assert_eq!(h.iter().map(|(t, _)| *t).collect::<Vec<_>>(), times);
        // Rows in the file: every bin of every snapshot, nothing else.
        let rows: usize = h.iter().map(|(_, b)| b.len()).sum();
        assert_eq!(text.lines().count(), 1 + rows);
        let initial = radii_at(0).iter().copied().fold(0.0, f64::max);
        for (k, (t, bins)) in h.iter().enumerate() {
            // The equivalent radii of the areas written, √(a/π).
            let pi = std::f64::consts::PI;
            let radii: Vec<f64> = radii_at(k).iter().map(|r| (pi * r * r / pi).sqrt()).collect();
            assert_eq!(bins.iter().map(|b| b.2).sum::<usize>(), radii.len(), "t = {t}");
            // Bins from 0, contiguous, of one width fixed at the first snapshot.
            assert_eq!(bins[0].0, 0.0);
            for (b, w) in bins.iter().zip(bins.iter().skip(1)) {
                assert_eq!(b.1, w.0);
            }
            assert!(bins.len() >= BINS);
            for &(lo, hi, _) in bins {
                assert!(((hi - lo) - 2.0 * initial / BINS as f64).abs() < 1e-15);
            }
            // Every radius lies in a bin, and each bin counts the radii in it.
            for &r in &radii {
                assert!(bins.iter().any(|b| b.0 <= r && r < b.1), "t = {t}: r = {r} uncovered");
            }
            for &(lo, hi, n) in bins {
                assert_eq!(
                    n,
                    radii.iter().filter(|&&r| lo <= r && r < hi).count(),
                    "t = {t}, [{lo}, {hi})"
                );
            }
        }
        assert_eq!(h[0].1.len(), BINS);
        assert!((h[0].1[BINS - 1].1 - 2.0 * initial).abs() < 1e-12);
        assert!(
            h[2].1.len() > BINS && h[3].1.len() == h[2].1.len(),
            "widened and kept wide"
        );
        // Resumed from a checkpoint after the second snapshot: the rows of the third and
        // fourth are removed, the third is written again once, in the initial bins.
        let mut r = FieldWriter::new(&dir, 2, 5.0).unwrap();
        let kept = read_histogram_csv(&path).unwrap();
        assert_eq!(kept, h[..2].to_vec());
        r.fields(2, 1.5, &snapshot_with_radii(&g, 1.5, &radii_at(3))).unwrap();
        let again = read_histogram_csv(&path).unwrap();
        assert_eq!(again.iter().map(|(t, _)| *t).collect::<Vec<_>>(), [0.0, 0.5, 1.5]);
        assert_eq!(again[2].1.len(), BINS, "bins of the run before the resume");
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("\n0,0,").count(), 1);
        assert_eq!(text.lines().filter(|l| l.starts_with("0.5,")).count(), BINS);
        assert_eq!(text.lines().count(), 1 + 3 * BINS);
        // A fresh writer keeps nothing.
        FieldWriter::new(&dir, 0, 5.0).unwrap();
        assert!(!path.exists());
        // A periodic snapshot without its bubble areas is an error, and writes nothing.
        let mut w = FieldWriter::new(&dir, 0, 5.0).unwrap();
        let mut bad = g.clone();
        bad.field_data.retain(|(n, _)| n != "bubble_areas");
        let e = w.fields(0, 0.0, &bad).unwrap_err();
        assert!(e.to_string().contains("bubble_areas"), "{e}");
        let mut bad = g.clone();
        set_field(&mut bad, "bubble_areas", vec![f64::NAN, 1.0]);
        assert!(w.fields(0, 0.0, &bad).is_err());
        assert!(!path.exists() && !dir.join(FIELDS_PVD).exists());
    }

    #[test]
    fn a_hex_snapshot_writes_no_histogram() {
        let dir = crate::io::output::tests::temp_dir("fields-hex-histogram");
        let hex =
            crate::physics::geometry::HexCell::paper(crate::physics::geometry::Configuration::TwoLargeOneSmall, 3.0);
        let mesh = mesh_domain(
            &crate::fem::domain::Domain::hex_cell(&hex),
            &MeshOptions::with_h(0.5),
            None,
        )
        .unwrap();
        let state = CellState::initial(&mesh, &GasLaw::new(0.1, 1.0), false);
        let g = SymmetryCell::snapshot(&mesh, &state, None);
        let mut w = FieldWriter::new(&dir, 0, 5.0).unwrap();
        w.fields(0, 0.0, &g).unwrap();
        assert!(dir.join("fields/field_0000.vtu").exists());
        assert!(dir.join("foam/foam_0000.vtu").exists(), "the hex patch is written");
        assert!(!dir.join(HISTOGRAM_CSV).exists());
        assert!(!w.files().contains(&HISTOGRAM_CSV.to_string()));
    }
}
