//! Bubble-size histograms of a run of the periodic cell: `histogram.csv`, appended and
//! flushed at every field snapshot as it arrives ([`HistogramWriter`], driven by
//! [`super::fields::FieldWriter`]), and drawn at the end as `histogram.png`,
//! `histogram.svg` ([`write_plot`]).
//!
//! # What is counted
//!
//! A snapshot of the periodic cell (one with `lattice` in its data set; a hex snapshot
//! writes no histogram) lists its whole-bubble areas as `bubble_areas`. Each bubble counts
//! once, by its equivalent radius `r = √(a/π)` (in R0); a bubble of non-positive area (one
//! that has dissolved) counts with r = 0. A snapshot without `bubble_areas`, or with an
//! area that is not a finite number, is an error naming it.
//!
//! # The bins
//!
//! The bins are fixed for the run, so that the histograms of successive times compare bin
//! by bin: bin k is `[k w, (k + 1) w)`, with the width w chosen at the first snapshot as
//! [`RANGE_FACTOR`] times its largest radius over [`BINS`] bins (20 bins over
//! [0, 2 r_max(0)]). A later radius beyond the last bin adds bins of the same width above
//! it until it is covered: the existing bins never change, and a snapshot lists every bin
//! of the run so far (zero counts too), so its counts add up to the number of bubbles.
//! If no bubble has a positive radius at the first snapshot, w is taken from the radius
//! of the disc of the cell's area, `√(|L1 × L2|/π)`, instead of the largest radius.
//!
//! # The file
//!
//! `histogram.csv` has the header `t,bin,lo,hi,count` and, per snapshot, one row per bin
//! (`t` the snapshot's time, `bin` = k from 0, `lo`, `hi` its edges in R0, `count` the
//! bubbles in it), numbers in the shortest form that reads back to the same `f64`
//! ([`super::output::format_f64`]). A snapshot's rows are one block starting at bin 0.
//!
//! A run resumed from a checkpoint that had written `kept` snapshots keeps the first
//! `kept` blocks and removes the rest (written after the checkpoint, before the run
//! stopped), as `fields.pvd` keeps its first `kept` frames; the bins continue from the
//! last block kept. A snapshot written again under an index already in the file replaces
//! that block and those after it. A file that cannot be read as written here keeps the
//! blocks that end before the first row it cannot read (the block of that row, which may
//! have been cut short, is dropped; none kept: the histogram starts again).

use super::output::format_f64;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Name of the histogram file in a run's directory.
pub const HISTOGRAM_CSV: &str = "histogram.csv";
/// Stem of the histogram plot (`histogram.png`, `histogram.svg`).
pub const HISTOGRAM_PLOT: &str = "histogram";
/// Number of bins chosen at the first snapshot.
pub const BINS: usize = 20;
/// The first bins span `[0, RANGE_FACTOR × the largest radius]` of the first snapshot.
pub const RANGE_FACTOR: f64 = 2.0;
/// The header of `histogram.csv`.
pub const HEADER: &str = "t,bin,lo,hi,count";

/// The bins of a run: `count` bins of width `width` from 0 (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bins {
    /// Width of every bin, R0.
    pub width: f64,
    /// Number of bins.
    pub count: usize,
}

impl Bins {
    /// The lower edge of bin `k`.
    pub fn lo(&self, k: usize) -> f64 {
        k as f64 * self.width
    }

    /// The upper edge of bin `k`.
    pub fn hi(&self, k: usize) -> f64 {
        (k + 1) as f64 * self.width
    }

    /// The bin of radius `r ≥ 0`: `lo(k) ≤ r < hi(k)` (possibly beyond `count`).
    pub fn index(&self, r: f64) -> usize {
        let mut k = (r / self.width).floor().max(0.0) as usize;
        while k > 0 && r < self.lo(k) {
            k -= 1;
        }
        while r >= self.hi(k) {
            k += 1;
        }
        k
    }

    /// These bins with bins added above until every radius of `radii` is covered.
    pub fn covering(self, radii: &[f64]) -> Self {
        let top = radii.iter().map(|&r| self.index(r) + 1).max().unwrap_or(0);
        Bins {
            count: self.count.max(top),
            ..self
        }
    }
}

/// The histogram of one snapshot: the bins after it and its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Time of the snapshot.
    pub t: f64,
    /// The bins (those of the run, widened to this snapshot's radii).
    pub bins: Bins,
    /// Bubbles in each bin.
    pub counts: Vec<usize>,
}

impl Block {
    /// The CSV rows of the block (module docs, "The file").
    fn rows(&self) -> String {
        let t = format_f64(self.t);
        let mut text = String::new();
        for (k, n) in self.counts.iter().enumerate() {
            let (lo, hi) = (format_f64(self.bins.lo(k)), format_f64(self.bins.hi(k)));
            text.push_str(&format!("{t},{k},{lo},{hi},{n}\n"));
        }
        text
    }
}

fn field<'a>(grid: &'a super::vtu::UnstructuredGrid, name: &str) -> Option<&'a [f64]> {
    grid.field_data
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_slice())
}

/// The equivalent radii `√(a/π)` of the snapshot's `bubble_areas` (module docs), or
/// `None` for a snapshot that is not of the periodic cell (no `lattice`).
pub fn radii(grid: &super::vtu::UnstructuredGrid) -> Result<Option<Vec<f64>>, String> {
    if field(grid, "lattice").is_none() {
        return Ok(None);
    }
    let areas = field(grid, "bubble_areas")
        .ok_or("a snapshot of the periodic cell without `bubble_areas`: no size histogram")?;
    if let Some(a) = areas.iter().find(|a| !a.is_finite()) {
        return Err(format!("`bubble_areas` holds {a}: no size histogram"));
    }
    Ok(Some(
        areas
            .iter()
            .map(|&a| (a.max(0.0) / std::f64::consts::PI).sqrt())
            .collect(),
    ))
}

/// The bins of a run chosen at its first snapshot (module docs, "The bins").
fn first_bins(grid: &super::vtu::UnstructuredGrid, radii: &[f64]) -> Result<Bins, String> {
    let largest = radii.iter().copied().fold(0.0, f64::max);
    let reference = if largest > 0.0 {
        largest
    } else {
        match field(grid, "lattice") {
            Some(&[ax, ay, bx, by]) => ((ax * by - ay * bx).abs() / std::f64::consts::PI).sqrt(),
            _ => 0.0,
        }
    };
    let width = RANGE_FACTOR * reference / BINS as f64;
    if !(width.is_finite() && width > 0.0) {
        return Err(format!(
            "no bubble has a positive radius and the `lattice` gives no cell area (bin width {width})"
        ));
    }
    Ok(Bins { width, count: BINS })
}

/// One block in the file: where its rows start, and the bins after it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Stored {
    /// Offset of its first row in the file.
    start: u64,
    /// The bins after it.
    bins: Bins,
}

/// The blocks of `text` (a `histogram.csv`) that read back as written here, in order:
/// each as its time, bins and counts, with the byte offset just past it.
fn parse(text: &str) -> Vec<(u64, Block)> {
    let mut out: Vec<(u64, Block)> = vec![];
    let Some(body) = text.strip_prefix(HEADER).and_then(|b| b.strip_prefix('\n')) else {
        return out;
    };
    let mut offset = (HEADER.len() + 1) as u64;
    let mut current: Option<Block> = None;
    let mut width = None;
    let close = |current: &mut Option<Block>, out: &mut Vec<(u64, Block)>, at: u64| {
        if let Some(b) = current.take() {
            // Bins only ever grow; a block with fewer was cut short.
            if out.last().is_none_or(|(_, p)| p.bins.count <= b.bins.count) {
                out.push((at, b));
                return true;
            }
            return false;
        }
        true
    };
    for line in body.split_inclusive('\n') {
        let Some(row) = line.strip_suffix('\n') else { break };
        let cells: Vec<&str> = row.split(',').collect();
        let parsed = match cells[..] {
            [t, k, lo, hi, n] => (|| {
                Some((
                    t.parse::<f64>().ok()?,
                    k.parse::<usize>().ok()?,
                    lo.parse::<f64>().ok()?,
                    hi.parse::<f64>().ok()?,
                    n.parse::<usize>().ok()?,
                ))
            })(),
            _ => None,
        };
        let Some((t, k, lo, hi, n)) = parsed else { break };
        if k == 0 {
            if !close(&mut current, &mut out, offset) {
                return out;
            }
            let w = *width.get_or_insert(hi);
            current = Some(Block {
                t,
                bins: Bins { width: w, count: 0 },
                counts: vec![],
            });
        }
        let Some(b) = current.as_mut() else { break };
        if k != b.counts.len() || t.to_bits() != b.t.to_bits() {
            break;
        }
        let bins = Bins { count: k + 1, ..b.bins };
        if !(bins.width > 0.0 && lo == bins.lo(k) && hi == bins.hi(k)) {
            break;
        }
        b.bins = bins;
        b.counts.push(n);
        offset += line.len() as u64;
    }
    // The last block is whole only if every row up to here read back.
    if offset as usize == text.len() {
        close(&mut current, &mut out, offset);
    }
    out
}

/// One snapshot's histogram as read back: its time and each bin as `(lo, hi, count)`.
pub type Snapshot = (f64, Vec<(f64, f64, usize)>);

/// Read `histogram.csv`: the snapshots it holds, in order.
/// An error if the file cannot be read or holds no block as written here.
pub fn read_histogram_csv(path: &Path) -> Result<Vec<Snapshot>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("`{}`: {e}", path.display()))?;
    let blocks = parse(&text);
    if blocks.is_empty() {
        return Err(format!("`{}`: no histogram rows", path.display()));
    }
    Ok(blocks
        .into_iter()
        .map(|(_, b)| {
            let bins: Vec<(f64, f64, usize)> = b
                .counts
                .iter()
                .enumerate()
                .map(|(k, &n)| (b.bins.lo(k), b.bins.hi(k), n))
                .collect();
            (b.t, bins)
        })
        .collect())
}

/// Draw `dir/histogram.csv` as `dir/histogram.png` and `dir/histogram.svg`
/// ([`super::plot::histogram_panel`]); returns their paths.
pub fn write_plot(dir: &Path, title: &str) -> Result<Vec<PathBuf>, super::plot::PlotError> {
    let snapshots = read_histogram_csv(&dir.join(HISTOGRAM_CSV)).map_err(super::plot::PlotError::Spec)?;
    let panel = super::plot::histogram_panel(title, &snapshots);
    super::plot::write_plots(dir, HISTOGRAM_PLOT, &[panel])
}

/// Appends the size histogram of each periodic snapshot to `histogram.csv` (module docs).
#[derive(Debug)]
pub struct HistogramWriter {
    path: PathBuf,
    /// The blocks in the file, in snapshot order.
    blocks: Vec<Stored>,
}

impl HistogramWriter {
    /// Write `dir/histogram.csv`, keeping the first `kept` blocks of one already there
    /// (a run resumed after `kept` snapshots); the file is removed when none is kept.
    pub fn new(dir: &Path, kept: usize) -> std::io::Result<Self> {
        let path = dir.join(HISTOGRAM_CSV);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => Some(text),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            // Not text as written here: nothing of it is kept.
            Err(e) if e.kind() == std::io::ErrorKind::InvalidData => Some(String::new()),
            Err(e) => return Err(e),
        };
        let mut blocks = vec![];
        if let Some(text) = text {
            let mut start = (HEADER.len() + 1) as u64;
            for (end, b) in parse(&text).into_iter().take(kept) {
                blocks.push(Stored { start, bins: b.bins });
                start = end;
            }
            if blocks.is_empty() {
                std::fs::remove_file(&path)?;
            } else if start as usize != text.len() {
                crate::model::write_atomically(&path, &text.as_bytes()[..start as usize])?;
            }
        }
        Ok(Self { path, blocks })
    }

    /// Number of snapshots in the file.
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// True when the file holds no snapshot (and does not exist).
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// The histogram of snapshot `index` (time `t`), in the bins of the snapshots before
    /// it: `None` for a snapshot that is not of the periodic cell; an error naming what is
    /// missing for one whose sizes cannot be read (module docs).
    pub fn block(&self, index: usize, t: f64, grid: &super::vtu::UnstructuredGrid) -> Result<Option<Block>, String> {
        let Some(radii) = radii(grid)? else {
            return Ok(None);
        };
        let bins = match self.blocks[..index.min(self.blocks.len())].last() {
            Some(b) => b.bins,
            None => first_bins(grid, &radii)?,
        }
        .covering(&radii);
        let mut counts = vec![0; bins.count];
        for &r in &radii {
            counts[bins.index(r)] += 1;
        }
        Ok(Some(Block { t, bins, counts }))
    }

    /// Append `block` as snapshot `index` and flush: a block already in the file under
    /// that index is replaced, with those after it (index 0 starts the file again). On
    /// failure nothing of `block` is left in the file.
    pub fn append(&mut self, index: usize, block: &Block) -> std::io::Result<()> {
        let index = index.min(self.blocks.len());
        let header = (HEADER.len() + 1) as u64;
        let start = if index == 0 {
            header
        } else {
            match self.blocks.get(index) {
                Some(b) => b.start,
                None => std::fs::metadata(&self.path)?.len(),
            }
        };
        self.blocks.truncate(index);
        let written = (|| {
            use std::io::Seek as _;
            let mut file = if index == 0 {
                let mut f = std::fs::File::create(&self.path)?;
                f.write_all(format!("{HEADER}\n").as_bytes())?;
                f
            } else {
                std::fs::OpenOptions::new().write(true).open(&self.path)?
            };
            file.set_len(start)?;
            file.seek(std::io::SeekFrom::Start(start))?;
            file.write_all(block.rows().as_bytes())?;
            file.flush()
        })();
        if let Err(e) = written {
            if index == 0 {
                let _ = std::fs::remove_file(&self.path);
            } else if let Ok(f) = std::fs::OpenOptions::new().write(true).open(&self.path) {
                let _ = f.set_len(start);
            }
            return Err(e);
        }
        self.blocks.push(Stored {
            start,
            bins: block.bins,
        });
        Ok(())
    }

    /// Remove the last block appended (its snapshot could not be listed).
    pub fn undo_last(&mut self) -> std::io::Result<()> {
        let Some(last) = self.blocks.pop() else {
            return Ok(());
        };
        if self.blocks.is_empty() {
            std::fs::remove_file(&self.path)
        } else {
            std::fs::OpenOptions::new()
                .write(true)
                .open(&self.path)?
                .set_len(last.start)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_radius_falls_in_the_bin_whose_edges_hold_it() {
        let bins = Bins { width: 0.1, count: 3 };
        for k in 0..200 {
            for r in [k as f64 * 0.1, k as f64 * 0.1 * (1.0 + 1e-16), k as f64 / 30.0] {
                let i = bins.index(r);
                assert!(bins.lo(i) <= r && r < bins.hi(i), "r = {r}: bin {i}");
            }
        }
        assert_eq!(bins.covering(&[0.05, 0.25]).count, 3);
        assert_eq!(bins.covering(&[0.31]).count, 4);
        assert_eq!(bins.covering(&[]).count, 3);
    }

    #[test]
    fn a_torn_file_keeps_its_whole_blocks_and_is_drawn() {
        let dir = crate::io::output::tests::temp_dir("histogram-torn");
        let mut w = HistogramWriter::new(&dir, 0).unwrap();
        let bins = Bins { width: 0.5, count: 2 };
        for (k, t) in [0.0, 1.0].into_iter().enumerate() {
            let b = Block {
                t,
                bins,
                counts: vec![1, k],
            };
            w.append(k, &b).unwrap();
        }
        let path = dir.join(HISTOGRAM_CSV);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "t,bin,lo,hi,count\n0,0,0,0.5,1\n0,1,0.5,1,0\n1,0,0,0.5,1\n1,1,0.5,1,1\n"
        );
        // Killed while the second block was written: only the first is whole.
        std::fs::write(&path, &text[..text.len() - 6]).unwrap();
        let w = HistogramWriter::new(&dir, 5).unwrap();
        assert_eq!(w.len(), 1);
        assert_eq!(
            read_histogram_csv(&path).unwrap(),
            vec![(0.0, vec![(0.0, 0.5, 1), (0.5, 1.0, 0)])]
        );
        let files = write_plot(&dir, "sizes").unwrap();
        assert!(files.iter().all(|f| f.exists()));
        assert_eq!(&std::fs::read(&files[0]).unwrap()[..4], b"\x89PNG");
        // Not a histogram at all: nothing is kept, and there is nothing to draw.
        std::fs::write(&path, "a,b\n1,2\n").unwrap();
        assert!(HistogramWriter::new(&dir, 5).unwrap().is_empty());
        assert!(!path.exists());
        assert!(write_plot(&dir, "sizes").is_err());
    }
}
