//! Field maps of hex snapshots (Figs 11–12): grey-scale pictures of a scalar field of the
//! 2-D solution — by default the eigenvalue difference λ_max − λ_min of the configuration
//! tensor A — over a patch of the foam, with level lines and the bubble outlines.
//!
//! A [`FieldFrame`] is one snapshot `fields/field_NNNN.vtu` of a hex run read back
//! ([`FieldFrame::from_grid`], [`frames_from_run`]): the six-node triangles of the unit
//! cell, the element means of the field, and the data-set values that place the cell in
//! the foam (its three mirror lines and the bubble centres). [`write_field_maps`] draws
//! one panel per frame.
//!
//! # The foam
//!
//! The cell's three straight sides lie on mirror lines of the periodic foam; its images
//! under the reflection group they generate (p6mm) tile the plane. The group, the walk and
//! breadth-first search that find the images meeting a window, and the lattice they form
//! are in [`crate::geom::symmetry`]; a panel draws the cell under each of them.
//!
//! # The picture
//!
//! * **Nodal field.** A snapshot holds each element's mean of the field over its
//!   quadrature points. Each vertex gets the area-weighted mean of the elements around it,
//!   `u_v = Σ_e |e| ū_e / Σ_e |e|` (|e| the straight-sided area), and each midpoint node
//!   the mean of the two vertices of its edge ([`FieldFrame::nodal_values`]). A constant
//!   field is kept exactly, and the result is continuous, so level lines are well defined.
//! * **Interpolation.** Each six-node triangle `[v0, v1, v2, m01, m12, m20]` is split
//!   through its midpoint nodes into four straight triangles ([`SUB_TRIANGLES`]), on which
//!   the field is linear. On a bubble the midpoint node lies on the interface, so the
//!   sub-triangles follow the curved side by its two chords — the same polyline as the
//!   drawn outline; the parabolic element side lies within O(h²) of it, less than a pixel.
//! * **Raster.** For every image and sub-triangle, the pixels of its bounding box whose
//!   centres have barycentric coordinates `λ_i ≥ −10⁻⁹` get `Σ λ_i u_i` (the tolerance lets
//!   shared edges leave no seam). The grey level is `255 (1 − min(u / u_max, 1))`: white
//!   at 0, black at `u_max` and above. Pixels in no element are gas, drawn in a light tint.
//! * **Level lines** at every multiple `k·step`, k ≥ 1, by marching triangles on the
//!   sub-triangles: the level ℓ crosses edge (i, j) when one end has `u ≥ ℓ` and the other
//!   not, at `x_i + (ℓ − u_i)/(u_j − u_i) (x_j − x_i)`, so a sub-triangle holds at most one
//!   segment per level, exact for a linear field, and neighbours compute the same crossing
//!   on their common edge. The segments are joined into polylines once in the cell
//!   ([`FieldFrame::contours`]) and mapped to every image.
//!
//! The PNG is drawn pixel by pixel into an RGB buffer (plotters' filled polygons leave
//! hairline seams between triangles), with text by plotters in the embedded font. The SVG
//! embeds the same raster of the field as a PNG `<image>` and draws the level lines, the
//! outlines and the text as vectors over it.

use crate::fem::mesh::EDGE_VERTICES;
pub use crate::geom::Affine;
pub use crate::geom::symmetry::fundamental_triangle;
use crate::geom::symmetry::images;
use crate::geom::{bbox, cross3, dist};
use crate::io::plot::{PlotError, register_font};
use crate::io::vtu::{CellType, UnstructuredGrid, read_pvd, read_vtu};
use std::collections::{HashMap, VecDeque};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The cell field drawn in Figs 11–12.
pub const DEFAULT_FIELD: &str = "eigenvalue_difference_A";
/// Its label on the grey-scale bar.
pub const FIELD_LABEL: &str = "λ_max − λ_min of A";

/// The four straight sub-triangles of a six-node triangle `[v0, v1, v2, m01, m12, m20]`,
/// as local node slots: three at the corners and the middle one, counter-clockwise when
/// the element is.
pub const SUB_TRIANGLES: [[usize; 3]; 4] = [[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]];

/// Colour of the pixels in no element (gas).
pub const GAS: [u8; 3] = [225, 235, 245];
/// Colour of the level lines.
const CONTOUR: [u8; 3] = [170, 20, 20];
/// Colour of the bubble outlines.
const OUTLINE: [u8; 3] = [25, 55, 140];
/// Colour of panel frames and bar ticks.
const FRAME: [u8; 3] = [90, 90, 90];

// ---------------------------------------------------------------------------
// Frames.

/// One snapshot of a hex run: the unit cell's mesh and one cell field on it.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldFrame {
    /// Time of the snapshot (NaN if the file does not say).
    pub time: f64,
    /// Node coordinates (vertices and edge midpoints).
    pub nodes: Vec<[f64; 2]>,
    /// Six-node triangles `[v0, v1, v2, m01, m12, m20]`, as in [`crate::fem::mesh::Mesh`].
    pub triangles: Vec<[usize; 6]>,
    /// The field's value on each triangle (its element mean).
    pub cell_values: Vec<f64>,
    /// The mirror lines bounding the cell, `[n_x, n_y, h]` for `n·x = h`.
    pub mirrors: Vec<[f64; 3]>,
    /// The bubble centres, bubble 1 first.
    pub centres: Vec<[f64; 2]>,
}

/// Data-set values of a grid by name.
fn field_data<'a>(grid: &'a UnstructuredGrid, name: &str) -> Option<&'a [f64]> {
    grid.field_data
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_slice())
}

impl FieldFrame {
    /// The frame of cell field `field` of a hex snapshot: every cell must be a six-node
    /// triangle, the data set must hold `mirror_lines` (three lines bounding the cell);
    /// `TimeValue` and `bubble_centres` are read when present. See [`FieldFrame::check`].
    pub fn from_grid(grid: &UnstructuredGrid, field: &str) -> Result<Self, String> {
        let mut triangles = Vec::with_capacity(grid.cells.len());
        for (i, (kind, c)) in grid.cells.iter().enumerate() {
            match (kind, <[usize; 6]>::try_from(c.as_slice())) {
                (CellType::QuadraticTriangle, Ok(t)) => triangles.push(t),
                _ => {
                    return Err(format!(
                        "cell {i} is a {kind:?} of {} points, not a six-node triangle",
                        c.len()
                    ));
                }
            }
        }
        let cell_values = match grid.cell_data.iter().find(|(n, _)| n == field) {
            Some((_, v)) => v.clone(),
            None => {
                let names: Vec<&str> = grid.cell_data.iter().map(|(n, _)| n.as_str()).collect();
                return Err(format!(
                    "no cell field `{field}`; the cell fields are: {}",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                ));
            }
        };
        let mirrors =
            field_data(grid, "mirror_lines").ok_or("no `mirror_lines` in the data set: not a snapshot of a hex run")?;
        if mirrors.len() % 3 != 0 {
            return Err(format!("`mirror_lines` has {} values, not 3 per line", mirrors.len()));
        }
        let centres = field_data(grid, "bubble_centres").unwrap_or(&[]);
        if !centres.len().is_multiple_of(2) {
            return Err(format!(
                "`bubble_centres` has {} values, not 2 per bubble",
                centres.len()
            ));
        }
        let frame = FieldFrame {
            time: field_data(grid, "TimeValue")
                .and_then(|v| v.first().copied())
                .unwrap_or(f64::NAN),
            nodes: grid.points.iter().map(|p| [p[0], p[1]]).collect(),
            triangles,
            cell_values,
            mirrors: mirrors.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            centres: centres.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
        };
        frame.check()?;
        Ok(frame)
    }

    /// Check that the frame can be drawn: at least one triangle, node indices in range,
    /// finite coordinates, one finite value per triangle (a NaN names its element), and
    /// mirror lines bounding a kaleidoscopic triangle ([`fundamental_triangle`]).
    pub fn check(&self) -> Result<(), String> {
        if self.triangles.is_empty() {
            return Err("no elements".into());
        }
        if self.cell_values.len() != self.triangles.len() {
            return Err(format!(
                "{} values for {} elements",
                self.cell_values.len(),
                self.triangles.len()
            ));
        }
        if let Some(i) = self.nodes.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(format!("node {i} has non-finite coordinates {:?}", self.nodes[i]));
        }
        let n = self.nodes.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i >= n) {
                return Err(format!("element {t} refers to node {i}, but there are {n} nodes"));
            }
        }
        if let Some(t) = self.cell_values.iter().position(|v| !v.is_finite()) {
            let c = self.centroid(t);
            return Err(format!(
                "the value of element {t} (centroid ({:.4}, {:.4})) is {}",
                c[0], c[1], self.cell_values[t]
            ));
        }
        if self.centres.iter().flatten().any(|v| !v.is_finite()) {
            return Err("a bubble centre is not finite".into());
        }
        fundamental_triangle(&self.mirrors).map(|_| ())
    }

    /// Centroid of the corners of element `t`.
    fn centroid(&self, t: usize) -> [f64; 2] {
        let p = |k: usize| self.nodes.get(self.triangles[t][k]).copied().unwrap_or([f64::NAN; 2]);
        let (a, b, c) = (p(0), p(1), p(2));
        [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0]
    }

    /// Triangles whose node indices are all in range (the others are skipped everywhere).
    fn valid_triangles(&self) -> impl Iterator<Item = (usize, &[usize; 6])> {
        let n = self.nodes.len();
        self.triangles
            .iter()
            .enumerate()
            .filter(move |(_, t)| t.iter().all(|&i| i < n))
    }

    /// The nodal field: at each vertex the mean of the values of the elements around it
    /// weighted by their (straight-sided) areas, at each midpoint node the mean of its
    /// edge's two vertices (see the module docs). Nodes in no element get NaN.
    pub fn nodal_values(&self) -> Vec<f64> {
        let n = self.nodes.len();
        let (mut sum, mut weight) = (vec![0.0; n], vec![0.0; n]);
        let (mut plain, mut count) = (vec![0.0; n], vec![0usize; n]);
        for (t, tri) in self.valid_triangles() {
            let Some(&v) = self.cell_values.get(t) else { continue };
            let area = 0.5 * cross3(self.nodes[tri[0]], self.nodes[tri[1]], self.nodes[tri[2]]).abs();
            for &i in &tri[..3] {
                sum[i] += area * v;
                weight[i] += area;
                plain[i] += v;
                count[i] += 1;
            }
        }
        let mut out: Vec<f64> = (0..n)
            .map(|i| match (weight[i] > 0.0, count[i]) {
                (true, _) => sum[i] / weight[i],
                // Only degenerate elements around it: their plain mean.
                (false, c) if c > 0 => plain[i] / c as f64,
                _ => f64::NAN,
            })
            .collect();
        for (_, tri) in self.valid_triangles() {
            for (k, [p, q]) in EDGE_VERTICES.iter().enumerate() {
                out[tri[3 + k]] = 0.5 * (out[tri[*p]] + out[tri[*q]]);
            }
        }
        out
    }

    /// The cell triangle from the mirror lines ([`fundamental_triangle`]).
    pub fn cell_triangle(&self) -> Result<[[f64; 2]; 3], String> {
        fundamental_triangle(&self.mirrors)
    }

    /// The lattice length L of the foam now: the shortest distance between two bubble
    /// centres of the foam (the images of [`FieldFrame::centres`] by [`images`]), which is
    /// |O1O2| for the bidisperse cell and the spacing for the monodisperse one. Without
    /// bubble centres, the longest side of the cell triangle; NaN if there is none.
    pub fn lattice_length(&self) -> f64 {
        crate::geom::symmetry::lattice_length(&self.mirrors, &self.centres)
    }

    /// The interface of each bubble inside the cell (index as in
    /// [`FieldFrame::centres`]), as a polyline through the mesh's boundary nodes: the
    /// boundary edges (edges of exactly one triangle) that do not lie on a mirror line,
    /// chained ([`FieldFrame::interface_chains`]).
    ///
    /// Order: counter-clockwise about the bubble's centre (increasing polar angle), from
    /// its end on one mirror line to its end on the other; vertices at even positions and
    /// edge midpoints at odd ones, as in [`crate::fem::domain::Chain`], so piece k is the
    /// quadratic edge through points 2k, 2k+1, 2k+2. For bubble 1 of the paper's cell the
    /// arc runs from the x axis (0°) to the line O1A (30°), for bubble 2 from the line O2A
    /// (120° about O2) to the x axis (180°). A bubble whose surface is a closed loop inside
    /// the cell gets the loop with its first point repeated at the end; one with no
    /// interface edges an empty polyline. Should a bubble have several chains (not seen in
    /// practice), they follow each other, in the order of their first points' polar angles.
    pub fn bubble_outlines(&self) -> Vec<Vec<[f64; 2]>> {
        self.interface_chains().into_iter().map(|c| c.concat()).collect()
    }

    /// The chains of interface edges of each bubble (index as in [`FieldFrame::centres`]),
    /// each ordered as in [`FieldFrame::bubble_outlines`].
    ///
    /// The boundary edges not on a mirror line are first joined into chains, and a whole
    /// chain is then given to a bubble: an open chain to the centre closest to the mirror
    /// lines its two ends lie on (a sector's arc ends on the two mirror lines through its
    /// own centre), a closed one to a centre it winds around, else to the nearest on
    /// average. Giving each edge to its nearest centre would not do: by t = 0.3 in Fig. 11
    /// the large bubbles bulge into the film until parts of their surface are nearer to
    /// O1 than to O2.
    pub fn interface_chains(&self) -> Vec<Vec<Vec<[f64; 2]>>> {
        let nb = self.centres.len();
        let mut out: Vec<Vec<Vec<[f64; 2]>>> = vec![vec![]; nb];
        if nb == 0 {
            return out;
        }
        let (lo, hi) = bbox(self.nodes.iter().copied());
        let tol = 1e-8 * dist(lo, hi).max(f64::MIN_POSITIVE);
        let line_dist = |m: &[f64; 3], p: [f64; 2]| ((m[0] * p[0] + m[1] * p[1] - m[2]) / m[0].hypot(m[1])).abs();
        let on_mirror = |p: [f64; 2]| self.mirrors.iter().any(|m| line_dist(m, p) <= tol);
        // Edges [a, b, midpoint] in the orientation of their triangle, with their counts.
        let mut edges: HashMap<(usize, usize), (usize, [usize; 3])> = HashMap::new();
        for (_, tri) in self.valid_triangles() {
            for (k, [p, q]) in EDGE_VERTICES.iter().enumerate() {
                let (a, b) = (tri[*p], tri[*q]);
                let e = edges.entry((a.min(b), a.max(b))).or_insert((0, [a, b, tri[3 + k]]));
                e.0 += 1;
            }
        }
        let mut interface: Vec<[usize; 3]> = edges
            .into_values()
            .filter(|e| e.0 == 1 && !e.1.iter().all(|&i| on_mirror(self.nodes[i])))
            .map(|e| e.1)
            .collect();
        interface.sort_unstable();
        for (nodes, closed) in chain_edges(&interface) {
            let pts: Vec<[f64; 2]> = nodes.iter().map(|&i| self.nodes[i]).collect();
            let mean = |c: [f64; 2]| pts.iter().map(|&p| dist(p, c)).sum::<f64>() / pts.len() as f64;
            // How far centre c is from the mirror lines through the chain's two ends.
            let off_ends = |c: [f64; 2]| -> f64 {
                [pts[0], pts[pts.len() - 1]]
                    .iter()
                    .map(|&e| {
                        self.mirrors
                            .iter()
                            .filter(|m| line_dist(m, e) <= 1e3 * tol)
                            .map(|m| line_dist(m, c))
                            .fold(dist(e, c), f64::min)
                    })
                    .sum()
            };
            let winds = |c: [f64; 2]| {
                let turn: f64 = pts.windows(2).map(|w| turn_angle(c, w[0], w[1])).sum();
                turn.abs() > std::f64::consts::PI
            };
            let score = |c: [f64; 2]| match closed {
                true => (if winds(c) { 0.0 } else { 1.0 }, mean(c)),
                false => ((off_ends(c) / (1e3 * tol)).round(), mean(c)),
            };
            let owner = (0..nb).min_by(|&i, &j| {
                let (a, b) = (score(self.centres[i]), score(self.centres[j]));
                a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1))
            });
            if let Some(k) = owner {
                let c = self.centres[k];
                let mut pts = pts;
                let turn: f64 = pts.windows(2).map(|w| cross3(c, w[0], w[1])).sum();
                if turn < 0.0 {
                    pts.reverse();
                }
                out[k].push(pts);
            }
        }
        for (k, chains) in out.iter_mut().enumerate() {
            let c = self.centres[k];
            let angle = |p: &[f64; 2]| (p[1] - c[1]).atan2(p[0] - c[0]);
            chains.sort_by(|a, b| angle(&a[0]).total_cmp(&angle(&b[0])));
        }
        out
    }

    /// The level lines of a nodal field (e.g. [`FieldFrame::nodal_values`]) at `levels`,
    /// by marching triangles on the sub-triangles (module docs), joined into polylines:
    /// `(index into levels, points)`. Sub-triangles with a non-finite value are skipped.
    pub fn contours(&self, values: &[f64], levels: &[f64]) -> Vec<(usize, Vec<[f64; 2]>)> {
        type Key = (usize, usize, usize);
        let mut points: HashMap<Key, [f64; 2]> = HashMap::new();
        let mut segments: Vec<[Key; 2]> = vec![];
        let value = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        for (_, tri) in self.valid_triangles() {
            for sub in SUB_TRIANGLES {
                let v = sub.map(|k| tri[k]);
                let u = v.map(value);
                if u.iter().any(|x| !x.is_finite()) {
                    continue;
                }
                let (lo, hi) = (u[0].min(u[1]).min(u[2]), u[0].max(u[1]).max(u[2]));
                for (l, &level) in levels.iter().enumerate() {
                    if !(lo < level && level <= hi) {
                        continue;
                    }
                    let mut ends = vec![];
                    for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                        if (u[a] >= level) != (u[b] >= level) {
                            // The crossing computed from the edge's lower-numbered node, so
                            // both sub-triangles of the edge get the same point.
                            let (p, q) = if v[a] < v[b] { (v[a], v[b]) } else { (v[b], v[a]) };
                            let key = (l, p, q);
                            points.entry(key).or_insert_with(|| {
                                let (xp, xq) = (self.nodes[p], self.nodes[q]);
                                let s = (level - value(p)) / (value(q) - value(p));
                                [xp[0] + s * (xq[0] - xp[0]), xp[1] + s * (xq[1] - xp[1])]
                            });
                            ends.push(key);
                        }
                    }
                    if let [a, b] = ends[..] {
                        segments.push([a, b]);
                    }
                }
            }
        }
        let mut at: HashMap<Key, Vec<usize>> = HashMap::new();
        for (i, s) in segments.iter().enumerate() {
            for k in s {
                at.entry(*k).or_default().push(i);
            }
        }
        let mut used = vec![false; segments.len()];
        let mut out = vec![];
        for first in 0..segments.len() {
            if used[first] {
                continue;
            }
            used[first] = true;
            let mut line: VecDeque<Key> = segments[first].into_iter().collect();
            for forward in [true, false] {
                loop {
                    let end = if forward { line.back() } else { line.front() };
                    let Some(&end) = end else { break };
                    let Some(&next) = at[&end].iter().find(|&&i| !used[i]) else {
                        break;
                    };
                    used[next] = true;
                    let s = segments[next];
                    let other = if s[0] == end { s[1] } else { s[0] };
                    if forward {
                        line.push_back(other);
                    } else {
                        line.push_front(other);
                    }
                }
            }
            let level = line.front().map_or(0, |k| k.0);
            out.push((level, line.iter().map(|k| points[k]).collect()));
        }
        out
    }
}

/// Read the snapshots of a run: `run_dir/fields.pvd` and the files it lists, each as a
/// [`FieldFrame`] of cell field `field`, in time order (the time of each is the one the
/// collection gives). Errors name the file.
pub fn frames_from_run(run_dir: &Path, field: &str) -> Result<Vec<FieldFrame>, String> {
    let pvd = run_dir.join(crate::io::fields::FIELDS_PVD);
    let mut entries = read_pvd(&pvd).map_err(|e| e.to_string())?;
    if entries.is_empty() {
        return Err(format!("`{}` lists no snapshots", pvd.display()));
    }
    entries.sort_by(|a, b| a.0.total_cmp(&b.0));
    entries
        .iter()
        .map(|(t, path)| {
            let grid = read_vtu(path).map_err(|e| e.to_string())?;
            let mut frame = FieldFrame::from_grid(&grid, field).map_err(|e| format!("`{}`: {e}", path.display()))?;
            frame.time = *t;
            Ok(frame)
        })
        .collect()
}

/// Numbers about one frame's field, for reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameStats {
    /// Time of the frame.
    pub time: f64,
    /// Maximum of the nodal field ([`FieldFrame::nodal_values`]; NaN without elements).
    pub max_value: f64,
    /// The node where it is reached.
    pub argmax: [f64; 2],
    /// The bubble whose centre is nearest to `argmax`.
    pub nearest_bubble: Option<usize>,
    /// Minimum of the nodal field.
    pub min_value: f64,
    /// Largest element value.
    pub max_cell_value: f64,
    /// Mean of the element values weighted by element area: the mean over the fluid.
    pub mean_value: f64,
    /// The lattice length L ([`FieldFrame::lattice_length`]).
    pub lattice_length: f64,
}

/// The maximum of the nodal field and where it is, and other numbers of the frame.
pub fn frame_stats(frame: &FieldFrame) -> FrameStats {
    let values = frame.nodal_values();
    let (mut max_value, mut argmax, mut min_value) = (f64::NAN, [f64::NAN; 2], f64::NAN);
    for (i, &v) in values.iter().enumerate() {
        if v.is_finite() {
            if max_value.is_nan() || v > max_value {
                max_value = v;
                argmax = frame.nodes[i];
            }
            if min_value.is_nan() || v < min_value {
                min_value = v;
            }
        }
    }
    let (mut integral, mut area, mut max_cell_value) = (0.0, 0.0, f64::NAN);
    for (t, tri) in frame.valid_triangles() {
        let Some(&v) = frame.cell_values.get(t).filter(|v| v.is_finite()) else {
            continue;
        };
        let a = 0.5 * cross3(frame.nodes[tri[0]], frame.nodes[tri[1]], frame.nodes[tri[2]]).abs();
        integral += a * v;
        area += a;
        max_cell_value = max_cell_value.max(v);
    }
    let nearest_bubble = (0..frame.centres.len())
        .filter(|_| argmax[0].is_finite())
        .min_by(|&i, &j| dist(argmax, frame.centres[i]).total_cmp(&dist(argmax, frame.centres[j])));
    FrameStats {
        time: frame.time,
        max_value,
        argmax,
        nearest_bubble,
        min_value,
        max_cell_value,
        mean_value: if area > 0.0 { integral / area } else { f64::NAN },
        lattice_length: frame.lattice_length(),
    }
}

// ---------------------------------------------------------------------------
// Rasterising.

/// The square window of one panel and its `n × n` pixels: pixel (i, j) covers
/// `[i, i+1] × [j, j+1]` in pixel coordinates, which grow right and down from the
/// window's top-left corner.
#[derive(Debug, Clone, Copy)]
struct View {
    x0: f64,
    y1: f64,
    /// Size of a pixel.
    s: f64,
    n: usize,
}

impl View {
    fn new(centre: [f64; 2], half_width: f64, n: usize) -> Self {
        View {
            x0: centre[0] - half_width,
            y1: centre[1] + half_width,
            s: 2.0 * half_width / n as f64,
            n,
        }
    }

    fn window(&self) -> ([f64; 2], [f64; 2]) {
        let w = self.s * self.n as f64;
        ([self.x0, self.y1 - w], [self.x0 + w, self.y1])
    }

    fn pixel_of(&self, p: [f64; 2]) -> [f64; 2] {
        [(p[0] - self.x0) / self.s, (self.y1 - p[1]) / self.s]
    }
}

/// The nodal field `values` of `frame` under every map of `images`, sampled at the pixel
/// centres of `view` by linear interpolation on the sub-triangles (module docs): row-major,
/// NaN where no element is (gas).
fn rasterise(frame: &FieldFrame, values: &[f64], images: &[Affine], view: &View) -> Vec<f64> {
    let n = view.n;
    let mut out = vec![f64::NAN; n * n];
    let mut px = vec![[0.0; 2]; frame.nodes.len()];
    let value = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
    for g in images {
        for (p, &x) in px.iter_mut().zip(&frame.nodes) {
            *p = view.pixel_of(g.apply(x));
        }
        for (_, tri) in frame.valid_triangles() {
            for sub in SUB_TRIANGLES {
                let [a, b, c] = sub.map(|k| px[tri[k]]);
                let u = sub.map(|k| value(tri[k]));
                let d = cross3(a, b, c);
                if d.is_nan() || d.abs() <= 1e-12 {
                    continue;
                }
                let (lo, hi) = bbox([a, b, c].into_iter());
                // Pixels whose centres (i + ½, j + ½) lie in the bounding box.
                let i0 = (lo[0] - 0.5).ceil().max(0.0);
                let j0 = (lo[1] - 0.5).ceil().max(0.0);
                let i1 = (hi[0] - 0.5).floor().min(n as f64 - 1.0);
                let j1 = (hi[1] - 0.5).floor().min(n as f64 - 1.0);
                if !(i0 <= i1 && j0 <= j1) {
                    continue;
                }
                for j in j0 as usize..=j1 as usize {
                    for i in i0 as usize..=i1 as usize {
                        let p = [i as f64 + 0.5, j as f64 + 0.5];
                        let lb = cross3(a, p, c) / d;
                        let lc = cross3(a, b, p) / d;
                        let la = 1.0 - lb - lc;
                        if la >= -1e-9 && lb >= -1e-9 && lc >= -1e-9 {
                            out[j * n + i] = la * u[0] + lb * u[1] + lc * u[2];
                        }
                    }
                }
            }
        }
    }
    out
}

/// The grey of value `v` on a scale with black at `vmax`, or the gas tint for NaN.
fn grey(v: f64, vmax: f64) -> [u8; 3] {
    if v.is_nan() {
        return GAS;
    }
    let g = (255.0 * (1.0 - (v / vmax).clamp(0.0, 1.0))).round() as u8;
    [g, g, g]
}

// ---------------------------------------------------------------------------
// The figure.

/// How the field maps look.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMapStyle {
    /// Spacing of the level lines (at every multiple of it above 0); `f64::INFINITY`
    /// draws none.
    pub contour_step: f64,
    /// The value drawn black (larger ones too); `None`: the largest nodal value over all
    /// frames, so that the frames share one scale.
    pub value_max: Option<f64>,
    /// Side of a (square) panel in pixels.
    pub panel_px: u32,
    /// Half the side of the square of foam shown, in units of each frame's lattice length
    /// L ([`FieldFrame::lattice_length`]), so that the same part of the foam is shown as
    /// it grows.
    pub view_half_width: f64,
    /// Centre of the view in units of L, from the origin O1 (the centre of bubble 1).
    pub centre: [f64; 2],
    /// Panels per row; `None`: all in one row up to three, two rows of two for four,
    /// rows of three beyond (an incomplete last row centred).
    pub columns: Option<usize>,
}

impl Default for FieldMapStyle {
    /// Level lines every 2 as in the paper, one grey scale for all frames, 400-pixel
    /// panels of the square of half-width 1.1 L about bubble 1: the whole of bubble 1, the
    /// film between it and its six bubble-2 neighbours (at distance L) where the
    /// stretching is, and those neighbours cut by the frame — the two on the x axis in
    /// half, the four above and below mostly shown — so the six-fold symmetry about O1
    /// can be seen without the panel being mostly a repeat.
    fn default() -> Self {
        FieldMapStyle {
            contour_step: 2.0,
            value_max: None,
            panel_px: 400,
            view_half_width: 1.1,
            centre: [0.0, 0.0],
            columns: None,
        }
    }
}

const MARGIN: f64 = 16.0;
const TITLE_H: f64 = 40.0;
const PANEL_TITLE_H: f64 = 28.0;
const GAP: f64 = 16.0;
const BAR_AREA_H: f64 = 96.0;
const BAR_H: f64 = 16.0;

/// Text on the figure, anchored at its centre.
struct Label {
    x: f64,
    y: f64,
    size: f64,
    text: String,
}

/// Polylines of one colour and width, in figure pixel coordinates, clipped to `clip`
/// (x, y, w, h).
struct Layer {
    clip: [f64; 4],
    colour: [u8; 3],
    width: f64,
    lines: Vec<Vec<[f64; 2]>>,
}

/// Everything drawn: the raster (field, gas, bar), then lines, then text.
struct Figure {
    w: usize,
    h: usize,
    base: Vec<u8>,
    layers: Vec<Layer>,
    labels: Vec<Label>,
}

fn spec(message: String) -> PlotError {
    PlotError::Spec(message)
}

/// Tick spacing of the grey-scale bar: the level spacing if it gives 2 to 10 ticks, else
/// 1, 2 or 5 times a power of ten giving about 5.
fn tick_step(vmax: f64, contour_step: f64) -> f64 {
    let n = vmax / contour_step;
    if (2.0..=10.0).contains(&n) {
        return contour_step;
    }
    let raw = vmax / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

fn tick_label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
    format!("{v:.decimals$}")
}

/// Keep the points of a pixel-space polyline at least 0.5 px from the last kept one
/// (and always the last).
fn decimate(points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    let last = points.len().saturating_sub(1);
    for (i, p) in points.into_iter().enumerate() {
        match out.last() {
            Some(&q) if i != last && dist(p, q) < 0.5 => {}
            _ => out.push(p),
        }
    }
    out
}

fn build_figure(title: &str, frames: &[FieldFrame], style: &FieldMapStyle) -> Result<Figure, PlotError> {
    if frames.is_empty() {
        return Err(spec("field maps: no frames".into()));
    }
    if style.contour_step.is_nan() || style.contour_step <= 0.0 {
        return Err(spec(format!("contour_step = {} must be positive", style.contour_step)));
    }
    if !(16..=4096).contains(&style.panel_px) {
        return Err(spec(format!("panel_px = {} is not in 16..=4096", style.panel_px)));
    }
    if !(style.view_half_width > 0.0 && style.view_half_width < 1e3) {
        return Err(spec(format!(
            "view_half_width = {} (units of L) is not in (0, 1000)",
            style.view_half_width
        )));
    }
    if !style.centre.iter().all(|v| v.abs() < 1e6) {
        return Err(spec(format!("view centre {:?} is not finite", style.centre)));
    }
    if let Some(v) = style.value_max
        && !(v > 0.0 && v.is_finite())
    {
        return Err(spec(format!("value_max = {v} must be positive and finite")));
    }
    for (k, f) in frames.iter().enumerate() {
        f.check()
            .map_err(|e| spec(format!("frame {k} (t = {}): {e}", f.time)))?;
    }
    let values: Vec<Vec<f64>> = frames.iter().map(FieldFrame::nodal_values).collect();
    let frame_max = |v: &Vec<f64>| v.iter().copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let data_max = values.iter().map(frame_max).fold(0.0, f64::max);
    let vmax = style.value_max.unwrap_or(if data_max > 0.0 { data_max } else { 1.0 });
    if data_max / style.contour_step > 1000.0 {
        return Err(spec(format!(
            "contour_step = {} gives more than 1000 level lines up to {data_max}",
            style.contour_step
        )));
    }

    // Layout.
    let n = frames.len();
    let cols = style.columns.unwrap_or(match n {
        1..=3 => n,
        4 => 2,
        _ => 3,
    });
    let cols = cols.clamp(1, n);
    let rows = n.div_ceil(cols);
    let p = style.panel_px as f64;
    let w = (2.0 * MARGIN + cols as f64 * p + (cols - 1) as f64 * GAP).max(560.0);
    let h = MARGIN + TITLE_H + rows as f64 * (PANEL_TITLE_H + p) + (rows - 1) as f64 * GAP + BAR_AREA_H + MARGIN;
    let (wi, hi) = (w as usize, h as usize);
    let mut fig = Figure {
        w: wi,
        h: hi,
        base: vec![255; wi * hi * 3],
        layers: vec![],
        labels: vec![Label {
            x: w / 2.0,
            y: MARGIN + TITLE_H / 2.0,
            size: 22.0,
            text: title.to_string(),
        }],
    };
    let set = |buf: &mut Vec<u8>, x: usize, y: usize, c: [u8; 3]| {
        if x < wi && y < hi {
            buf[(y * wi + x) * 3..(y * wi + x) * 3 + 3].copy_from_slice(&c);
        }
    };

    for (k, (frame, values)) in frames.iter().zip(&values).enumerate() {
        let (row, col) = (k / cols, k % cols);
        let in_row = (n - row * cols).min(cols);
        let row_w = in_row as f64 * p + (in_row - 1) as f64 * GAP;
        let px0 = ((w - row_w) / 2.0).floor() + col as f64 * (p + GAP);
        let py0 = MARGIN + TITLE_H + row as f64 * (PANEL_TITLE_H + p + GAP) + PANEL_TITLE_H;
        let clip = [px0, py0, p, p];
        let l = frame.lattice_length();
        if !(l > 0.0 && l.is_finite()) {
            return Err(spec(format!("frame {k}: no lattice length")));
        }
        let view = View::new(
            [style.centre[0] * l, style.centre[1] * l],
            style.view_half_width * l,
            style.panel_px as usize,
        );
        let maps = images(&frame.mirrors, view.window());
        let raster = rasterise(frame, values, &maps, &view);
        for j in 0..view.n {
            for i in 0..view.n {
                let c = grey(raster[j * view.n + i], vmax);
                set(&mut fig.base, px0 as usize + i, py0 as usize + j, c);
            }
        }
        // Level lines and outlines, in the cell, then in every image.
        let top = frame_max(values);
        let levels: Vec<f64> = (1..)
            .map(|m| m as f64 * style.contour_step)
            .take_while(|&v| v <= top)
            .collect();
        let contours: Vec<Vec<[f64; 2]>> = frame.contours(values, &levels).into_iter().map(|c| c.1).collect();
        let outlines = frame.bubble_outlines();
        for (lines, colour, width) in [(&contours, CONTOUR, 1.0), (&outlines, OUTLINE, 1.2)] {
            let mut layer = Layer {
                clip,
                colour,
                width,
                lines: vec![],
            };
            for g in &maps {
                for line in lines.iter().filter(|l| l.len() >= 2) {
                    let pts: Vec<[f64; 2]> = line
                        .iter()
                        .map(|&x| {
                            let q = view.pixel_of(g.apply(x));
                            [q[0] + px0, q[1] + py0]
                        })
                        .collect();
                    let (lo, hi) = bbox(pts.iter().copied());
                    if hi[0] < px0 || lo[0] > px0 + p || hi[1] < py0 || lo[1] > py0 + p {
                        continue;
                    }
                    layer.lines.push(decimate(pts));
                }
            }
            fig.layers.push(layer);
        }
        // The frame just outside the panel's pixels.
        let (a, b) = (px0 - 0.5, py0 - 0.5);
        let border = vec![
            [a, b],
            [a + p + 1.0, b],
            [a + p + 1.0, b + p + 1.0],
            [a, b + p + 1.0],
            [a, b],
        ];
        fig.layers.push(Layer {
            clip: [px0 - 1.0, py0 - 1.0, p + 2.0, p + 2.0],
            colour: FRAME,
            width: 1.0,
            lines: vec![border],
        });
        let time = if frame.time.is_finite() {
            crate::io::output::format_f64(frame.time)
        } else {
            "?".into()
        };
        fig.labels.push(Label {
            x: px0 + p / 2.0,
            y: py0 - PANEL_TITLE_H / 2.0,
            size: 17.0,
            text: format!("t = {time}"),
        });
    }

    // The grey-scale bar, with its ticks and the level lines marked.
    let bar_w = (w * 0.5).max(240.0).min(w - 2.0 * MARGIN);
    let bx0 = ((w - bar_w) / 2.0).floor();
    let by0 = (h - MARGIN - BAR_AREA_H + 24.0).floor();
    for i in 0..bar_w as usize {
        let v = vmax * (i as f64 + 0.5) / bar_w;
        for j in 0..BAR_H as usize {
            set(&mut fig.base, bx0 as usize + i, by0 as usize + j, grey(v, vmax));
        }
    }
    let at = |v: f64| bx0 + bar_w * v / vmax;
    let whole = [bx0 - 2.0, by0 - 2.0, bar_w + 4.0, BAR_H + 12.0];
    let levels: Vec<Vec<[f64; 2]>> = (1..)
        .map(|m| m as f64 * style.contour_step)
        .take_while(|&v| v < vmax)
        .map(|v| vec![[at(v), by0], [at(v), by0 + BAR_H]])
        .collect();
    fig.layers.push(Layer {
        clip: whole,
        colour: CONTOUR,
        width: 1.0,
        lines: levels,
    });
    let step = tick_step(vmax, style.contour_step);
    let (a, b) = (bx0 - 0.5, by0 - 0.5);
    let frame = vec![
        [a, b],
        [a + bar_w + 1.0, b],
        [a + bar_w + 1.0, b + BAR_H + 1.0],
        [a, b + BAR_H + 1.0],
        [a, b],
    ];
    let mut ticks = vec![frame];
    for m in 0.. {
        let v = m as f64 * step;
        if v > vmax * (1.0 + 1e-9) || m > 100 {
            break;
        }
        ticks.push(vec![[at(v), by0 + BAR_H], [at(v), by0 + BAR_H + 5.0]]);
        fig.labels.push(Label {
            x: at(v),
            y: by0 + BAR_H + 16.0,
            size: 14.0,
            text: tick_label(v, step),
        });
    }
    fig.layers.push(Layer {
        clip: whole,
        colour: FRAME,
        width: 1.0,
        lines: ticks,
    });
    let saturated = style.value_max.is_some_and(|v| v < data_max);
    fig.labels.push(Label {
        x: w / 2.0,
        y: by0 + BAR_H + 42.0,
        size: 16.0,
        text: if saturated {
            format!("{FIELD_LABEL} (black: {} and above)", tick_label(vmax, step / 10.0))
        } else {
            FIELD_LABEL.to_string()
        },
    });
    Ok(fig)
}

/// Draw `layers` into the RGB buffer `buf` (`w × h` pixels): one-pixel lines, by
/// Bresenham's algorithm between the pixels holding the ends of each segment, inside the
/// layer's clip rectangle.
fn draw_layers(buf: &mut [u8], w: usize, h: usize, layers: &[Layer]) {
    for layer in layers {
        let [cx, cy, cw, ch] = layer.clip;
        let x0 = cx.floor().max(0.0) as i64;
        let y0 = cy.floor().max(0.0) as i64;
        let x1 = (cx + cw).ceil().min(w as f64) as i64;
        let y1 = (cy + ch).ceil().min(h as f64) as i64;
        let mut plot = |x: i64, y: i64| {
            if x >= x0 && x < x1 && y >= y0 && y < y1 {
                let at = (y as usize * w + x as usize) * 3;
                buf[at..at + 3].copy_from_slice(&layer.colour);
            }
        };
        for line in &layer.lines {
            for s in line.windows(2) {
                let far = |p: [f64; 2]| !(p[0].abs() < 1e6 && p[1].abs() < 1e6);
                if far(s[0]) || far(s[1]) {
                    continue;
                }
                let (mut x, mut y) = (s[0][0].floor() as i64, s[0][1].floor() as i64);
                let (xe, ye) = (s[1][0].floor() as i64, s[1][1].floor() as i64);
                let (dx, dy) = ((xe - x).abs(), -(ye - y).abs());
                let (sx, sy) = ((xe - x).signum(), (ye - y).signum());
                let mut err = dx + dy;
                loop {
                    plot(x, y);
                    if x == xe && y == ye {
                        break;
                    }
                    let e2 = 2 * err;
                    if e2 >= dy {
                        err += dy;
                        x += sx;
                    }
                    if e2 <= dx {
                        err += dx;
                        y += sy;
                    }
                }
            }
        }
    }
}

fn png_bytes(rgb: &[u8], w: usize, h: usize) -> Result<Vec<u8>, String> {
    use image::ImageEncoder as _;
    let mut out = vec![];
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, w as u32, h as u32, image::ColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

fn render_png(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let err = |m: String| PlotError::Draw {
        path: path.to_path_buf(),
        message: m,
    };
    register_font();
    let mut rgb = fig.base.clone();
    draw_layers(&mut rgb, fig.w, fig.h, &fig.layers);
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (fig.w as u32, fig.h as u32)).into_drawing_area();
        for l in &fig.labels {
            let style = ("sans-serif", l.size)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            root.draw(&Text::new(
                l.text.as_str(),
                (l.x.round() as i32, l.y.round() as i32),
                style,
            ))
            .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let bytes = png_bytes(&rgb, fig.w, fig.h).map_err(err)?;
    std::fs::write(path, bytes).map_err(|e| err(e.to_string()))
}

fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn xml_text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn render_svg(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    let err = |m: String| PlotError::Draw {
        path: path.to_path_buf(),
        message: m,
    };
    let (w, h) = (fig.w, fig.h);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" \
         width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">"
    );
    let png = png_bytes(&fig.base, w, h).map_err(err)?;
    let _ = writeln!(
        s,
        "<image x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" style=\"image-rendering:pixelated\" \
         xlink:href=\"data:image/png;base64,{}\"/>",
        base64(&png)
    );
    s.push_str("<defs>\n");
    for (k, l) in fig.layers.iter().enumerate() {
        let [x, y, cw, ch] = l.clip;
        let _ = writeln!(
            s,
            "<clipPath id=\"c{k}\"><rect x=\"{x}\" y=\"{y}\" width=\"{cw}\" height=\"{ch}\"/></clipPath>"
        );
    }
    s.push_str("</defs>\n");
    for (k, l) in fig.layers.iter().enumerate() {
        let [r, g, b] = l.colour;
        let _ = writeln!(
            s,
            "<g clip-path=\"url(#c{k})\" fill=\"none\" stroke=\"rgb({r},{g},{b})\" stroke-width=\"{}\" \
             stroke-linejoin=\"round\">",
            l.width
        );
        for line in &l.lines {
            s.push_str("<path d=\"M");
            for (i, p) in line.iter().enumerate() {
                let _ = write!(s, "{}{:.1} {:.1}", if i == 1 { " L" } else { " " }, p[0], p[1]);
            }
            s.push_str("\"/>\n");
        }
        s.push_str("</g>\n");
    }
    for l in &fig.labels {
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"{}\" text-anchor=\"middle\" \
             dominant-baseline=\"central\">{}</text>",
            l.x,
            l.y,
            l.size,
            xml_text(&l.text)
        );
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s).map_err(|e| err(e.to_string()))
}

/// Write `dir/<stem>.png` and `dir/<stem>.svg`: one panel per frame (titled `t = …`),
/// the grey scale of `style` shared by all, a bar of it labelled with the field's name
/// and tick values (the level lines marked on it in their colour), and `title` on top.
/// Returns the two paths. An empty `frames`, a frame that fails [`FieldFrame::check`] or
/// a style out of range is a [`PlotError::Spec`].
pub fn write_field_maps(
    dir: &Path,
    stem: &str,
    title: &str,
    frames: &[FieldFrame],
    style: &FieldMapStyle,
) -> Result<Vec<PathBuf>, PlotError> {
    let fig = build_figure(title, frames, style)?;
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    render_png(&fig, &png)?;
    render_svg(&fig, &svg)?;
    Ok(vec![png, svg])
}

/// The signed angle from `a` to `b` seen from `c`, in (−π, π].
fn turn_angle(c: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (u, v) = ([a[0] - c[0], a[1] - c[1]], [b[0] - c[0], b[1] - c[1]]);
    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
}

/// Join edges `[a, b, midpoint]` into chains of node indices `a, m, b, m', b', …`
/// (vertices at even positions), each with whether it closes on itself. Open chains
/// start at a vertex of one edge; a vertex of more than two edges ends a chain.
fn chain_edges(edges: &[[usize; 3]]) -> Vec<(Vec<usize>, bool)> {
    let mut at: HashMap<usize, Vec<usize>> = HashMap::new();
    for (i, e) in edges.iter().enumerate() {
        at.entry(e[0]).or_default().push(i);
        at.entry(e[1]).or_default().push(i);
    }
    let mut used = vec![false; edges.len()];
    let free = |v: usize, used: &[bool]| at[&v].iter().filter(|&&i| !used[i]).count();
    let mut out = vec![];
    loop {
        // Start at the end of an open chain if one is left, else anywhere.
        let remaining = || (0..edges.len()).filter(|&i| !used[i]);
        let start = remaining()
            .flat_map(|i| [edges[i][0], edges[i][1]])
            .find(|&v| free(v, &used) == 1)
            .or_else(|| remaining().next().map(|i| edges[i][0]));
        let Some(first) = start else { break };
        let mut v = first;
        let mut nodes = vec![v];
        while let Some(&i) = at[&v].iter().find(|&&i| !used[i]) {
            used[i] = true;
            let e = edges[i];
            v = if e[0] == v { e[1] } else { e[0] };
            nodes.extend([e[2], v]);
        }
        out.push((nodes, v == first));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::tests::temp_dir;
    use crate::io::vtu::{mesh_grid, write_pvd};

    /// The unit square as an `n × n` grid of squares, each cut into two six-node triangles.
    fn square(n: usize) -> FieldFrame {
        let mut nodes: Vec<[f64; 2]> = vec![];
        for j in 0..=n {
            for i in 0..=n {
                nodes.push([i as f64 / n as f64, j as f64 / n as f64]);
            }
        }
        let v = |i: usize, j: usize| j * (n + 1) + i;
        let mut mids: HashMap<(usize, usize), usize> = HashMap::new();
        let mut triangles = vec![];
        for j in 0..n {
            for i in 0..n {
                for c in [
                    [v(i, j), v(i + 1, j), v(i + 1, j + 1)],
                    [v(i, j), v(i + 1, j + 1), v(i, j + 1)],
                ] {
                    let mut t = [c[0], c[1], c[2], 0, 0, 0];
                    for (k, [p, q]) in EDGE_VERTICES.iter().enumerate() {
                        let (a, b) = (c[*p], c[*q]);
                        t[3 + k] = *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
                            nodes.push([0.5 * (nodes[a][0] + nodes[b][0]), 0.5 * (nodes[a][1] + nodes[b][1])]);
                            nodes.len() - 1
                        });
                    }
                    triangles.push(t);
                }
            }
        }
        FieldFrame {
            time: 0.0,
            cell_values: vec![0.0; triangles.len()],
            nodes,
            triangles,
            mirrors: vec![],
            centres: vec![],
        }
    }

    /// The mirror lines of the paper's cell at spacing `l`: the x axis, O2A, O1A.
    fn hex_mirrors(l: f64) -> Vec<[f64; 3]> {
        let s3 = 3f64.sqrt();
        vec![[0.0, -1.0, 0.0], [0.5 * s3, 0.5, 0.5 * s3 * l], [-0.5, 0.5 * s3, 0.0]]
    }

    /// A snapshot-like grid of the paper's 2L1S cell at spacing 3, meshed coarsely, with the
    /// cell field `f = 2 x + y` at the element centroids.
    fn hex_grid() -> UnstructuredGrid {
        use crate::fem::{domain::Domain, mesher};
        use crate::physics::geometry::{Configuration, HexCell};
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        let mesh = mesher::mesh_domain(&Domain::hex_cell(&cell), &mesher::MeshOptions::with_h(0.4), None).unwrap();
        let mut g = mesh_grid(&mesh);
        let f = (0..mesh.triangles.len())
            .map(|t| {
                let c = mesh.corner_points(t);
                2.0 * (c[0][0] + c[1][0] + c[2][0]) / 3.0 + (c[0][1] + c[1][1] + c[2][1]) / 3.0
            })
            .collect();
        g.cell_data.push((DEFAULT_FIELD.into(), f));
        g.field_data = vec![
            ("TimeValue".into(), vec![0.3]),
            ("mirror_lines".into(), hex_mirrors(3.0).concat()),
            ("bubble_centres".into(), vec![0.0, 0.0, 3.0, 0.0]),
            ("lattice_scale".into(), vec![1.0]),
        ];
        g
    }

    #[test]
    fn nodal_averaging_keeps_a_constant_and_weights_by_area() {
        let mut f = square(3);
        f.cell_values = vec![2.5; f.triangles.len()];
        assert!(f.nodal_values().iter().all(|&v| (v - 2.5).abs() < 1e-15));
        // Two triangles of areas 1/2 and 1 sharing the vertex 0 and the edge (0, 2).
        let f = FieldFrame {
            time: 0.0,
            nodes: vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [0.0, 1.0],
                [-2.0, 0.0],
                [0.5, 0.0],
                [0.5, 0.5],
                [0.0, 0.5],
                [-1.0, 0.5],
                [-1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2, 4, 5, 6], [0, 2, 3, 6, 7, 8]],
            cell_values: vec![3.0, 6.0],
            mirrors: vec![],
            centres: vec![],
        };
        let v = f.nodal_values();
        assert!((v[0] - (0.5 * 3.0 + 6.0) / 1.5).abs() < 1e-14);
        assert_eq!((v[1], v[3]), (3.0, 6.0));
        assert_eq!(v[6], 0.5 * (v[0] + v[2]));
        assert_eq!(v[4], 0.5 * (v[0] + v[1]));
        let s = frame_stats(&f);
        assert_eq!(
            (s.max_value, s.argmax, s.min_value, s.max_cell_value),
            (6.0, [-2.0, 0.0], 3.0, 6.0)
        );
        assert!((s.mean_value - 5.0).abs() < 1e-14);
    }

    #[test]
    fn a_linear_field_rasterises_to_its_grey_values() {
        let mut f = square(2);
        let x: Vec<f64> = f.nodes.iter().map(|p| p[0]).collect();
        let view = View::new([0.5, 0.5], 0.5, 10);
        let r = rasterise(&f, &x, &[Affine::IDENTITY], &view);
        for j in 0..10 {
            for i in 0..10 {
                let expected = (i as f64 + 0.5) / 10.0;
                assert!(
                    (r[j * 10 + i] - expected).abs() < 1e-12,
                    "pixel ({i}, {j}): {}",
                    r[j * 10 + i]
                );
            }
        }
        assert_eq!(grey(r[3], 1.0), [166; 3]); // x = 0.35: 255 · 0.65 = 165.75
        assert_eq!(grey(r[9], 0.5), [0; 3]); // saturated
        assert_eq!(grey(r[0], 0.5), [230; 3]); // x = 0.05: 255 · 0.9 = 229.5
        // A larger view: the pixels off the mesh are gas; reflected in x = 0, the same values.
        let wide = View::new([0.0, 0.5], 1.0, 20);
        let mirror = Affine::reflection([1.0, 0.0, 0.0]);
        let r = rasterise(&f, &x, &[Affine::IDENTITY, mirror], &wide);
        for j in 0..20 {
            for i in 0..20 {
                let (px, py) = (-1.0 + (i as f64 + 0.5) / 10.0, 1.5 - (j as f64 + 0.5) / 10.0);
                let v = r[j * 20 + i];
                if (0.0..=1.0).contains(&py) {
                    assert!((v - px.abs()).abs() < 1e-12, "({px}, {py}): {v}");
                } else {
                    assert!(v.is_nan() && grey(v, 1.0) == GAS);
                }
            }
        }
        // A curved side: the midpoint of the bottom edge of the first element pushed out
        // to y = −0.2 takes the pixels below the straight edge with it.
        let m = f.triangles[0][3];
        f.nodes[m][1] = -0.2;
        let low = View::new([0.25, 0.0], 0.25, 10);
        let r = rasterise(&f, &x, &[Affine::IDENTITY], &low);
        // (value, x of the pixel centre) at the pixel holding p.
        let at = |p: [f64; 2]| {
            let q = low.pixel_of(p).map(f64::floor);
            (r[q[1] as usize * 10 + q[0] as usize], low.x0 + (q[0] + 0.5) * low.s)
        };
        for p in [[0.25, -0.05], [0.2, -0.1], [0.3, -0.12]] {
            let (v, x) = at(p);
            assert!((v - x).abs() < 1e-12, "{p:?}: {v} at x = {x}");
        }
        assert!(at([0.0375, -0.1]).0.is_nan());
        assert!(at([0.45, -0.15]).0.is_nan());
    }

    #[test]
    fn contours_of_a_linear_field_lie_on_the_level_lines() {
        let f = square(4);
        let u: Vec<f64> = f.nodes.iter().map(|p| 2.0 * p[0] + p[1]).collect();
        let levels = [0.5, 1.0, 1.7, 2.5];
        let lines = f.contours(&u, &levels);
        assert_eq!(lines.len(), levels.len(), "one polyline per level");
        for (l, pts) in &lines {
            let level = levels[*l];
            assert!(pts.iter().all(|p| (2.0 * p[0] + p[1] - level).abs() < 1e-12));
            let length: f64 = pts.windows(2).map(|w| dist(w[0], w[1])).sum();
            // The level line clipped to the square, from end to end.
            let (a, b) = (pts[0], pts[pts.len() - 1]);
            assert!((length - dist(a, b)).abs() < 1e-12);
            let on_edge = |p: [f64; 2]| p.iter().any(|&c| c.abs() < 1e-12 || (c - 1.0).abs() < 1e-12);
            assert!(on_edge(a) && on_edge(b), "level {level}: {a:?} … {b:?}");
        }
        // No level line outside the field's range, none through a NaN.
        assert!(f.contours(&u, &[3.5, -1.0]).is_empty());
        assert!(f.contours(&vec![f64::NAN; u.len()], &levels).is_empty());
    }

    #[test]
    fn a_snapshot_gives_a_frame_its_lattice_and_its_bubble_outlines() {
        let f = FieldFrame::from_grid(&hex_grid(), DEFAULT_FIELD).unwrap();
        assert_eq!(f.time, 0.3);
        assert!((f.lattice_length() - 3.0).abs() < 1e-12);
        let outlines = f.bubble_outlines();
        assert_eq!(outlines.len(), 2);
        for (k, (radius, from, to)) in [(0.5, 0.0, 30.0), (1.0, 120.0, 180.0)].into_iter().enumerate() {
            let line = &outlines[k];
            let c = f.centres[k];
            assert!(
                line.len() >= 3 && line.len() % 2 == 1,
                "vertices and midpoints alternate"
            );
            assert!(
                line.iter().all(|&p| (dist(p, c) - radius).abs() < 1e-9),
                "on the circle"
            );
            let angle: Vec<f64> = line
                .iter()
                .map(|p| (p[1] - c[1]).atan2(p[0] - c[0]).to_degrees())
                .collect();
            assert!(angle.windows(2).all(|w| w[1] > w[0]), "counter-clockwise: {angle:?}");
            assert!((angle[0] - from).abs() < 1e-9 && (angle[angle.len() - 1] - to).abs() < 1e-9);
        }
        let s = frame_stats(&f);
        assert_eq!(s.nearest_bubble, Some(1));
        assert!((s.max_value - 2.0 * 2.25 - 0.75 * 3f64.sqrt()).abs() < 0.5, "{s:?}");
        // Errors, not panics.
        let mut g = hex_grid();
        g.cell_data[0].1[3] = f64::NAN;
        assert!(
            FieldFrame::from_grid(&g, DEFAULT_FIELD)
                .unwrap_err()
                .contains("element 3")
        );
        assert!(FieldFrame::from_grid(&g, "A_zz").unwrap_err().contains(DEFAULT_FIELD));
        g.field_data.retain(|(n, _)| n != "mirror_lines");
        assert!(
            FieldFrame::from_grid(&g, DEFAULT_FIELD)
                .unwrap_err()
                .contains("mirror_lines")
        );
        let mut g = hex_grid();
        g.cells[0] = (CellType::Triangle, vec![0, 1, 2]);
        assert!(FieldFrame::from_grid(&g, DEFAULT_FIELD).unwrap_err().contains("cell 0"));
    }

    #[test]
    fn field_maps_of_a_small_frame() {
        let dir = temp_dir("fieldmap");
        let f = FieldFrame::from_grid(&hex_grid(), DEFAULT_FIELD).unwrap();
        let mut late = f.clone();
        late.time = 3.0;
        late.cell_values.iter_mut().for_each(|v| *v *= 0.5);
        let style = FieldMapStyle {
            panel_px: 64,
            ..FieldMapStyle::default()
        };
        let files = write_field_maps(&dir, "map", "test map", &[f.clone(), late], &style).unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        for part in [
            "<svg",
            "<image",
            "data:image/png;base64,",
            "<path",
            "t = 0.3",
            "t = 3",
            FIELD_LABEL,
            "</svg>",
        ] {
            assert!(svg.contains(part), "no `{part}` in the SVG");
        }
        // The raster: the centre of bubble 1 (the middle of the first panel) is gas, a
        // point of the fluid is grey, the grey scale runs from white to black.
        let fig = build_figure("test", std::slice::from_ref(&f), &style).unwrap();
        let px = |x: usize, y: usize| {
            let at = (y * fig.w + x) * 3;
            [fig.base[at], fig.base[at + 1], fig.base[at + 2]]
        };
        let (x0, y0) = (((fig.w - 64) / 2), (MARGIN + TITLE_H + PANEL_TITLE_H) as usize);
        assert_eq!(px(x0 + 32, y0 + 32), GAS);
        // x = 0.5 L = 1.5 lies in the fluid between bubble 1 (r = 0.5) and bubble 2 (r = 1).
        let fluid = px(x0 + 32 + (64.0 * 0.5 / 2.2) as usize, y0 + 31);
        assert!(
            fluid[0] == fluid[1] && fluid[1] == fluid[2] && fluid[0] < 255,
            "{fluid:?}"
        );
        // Bad input is an error.
        let err = |frames: &[FieldFrame], style: &FieldMapStyle| {
            write_field_maps(&dir, "bad", "", frames, style)
                .unwrap_err()
                .to_string()
        };
        assert!(err(&[], &style).contains("no frames"));
        let mut nan = f.clone();
        nan.cell_values[5] = f64::NAN;
        assert!(err(&[nan], &style).contains("element 5"));
        let mut broken = f.clone();
        broken.triangles[2][4] = 1 << 40;
        assert!(err(&[broken], &style).contains("element 2"));
        for bad in [
            FieldMapStyle {
                contour_step: 0.0,
                ..style.clone()
            },
            FieldMapStyle {
                contour_step: 1e-9,
                ..style.clone()
            },
            FieldMapStyle {
                panel_px: 0,
                ..style.clone()
            },
            FieldMapStyle {
                value_max: Some(f64::NAN),
                ..style.clone()
            },
        ] {
            assert!(!err(std::slice::from_ref(&f), &bad).is_empty());
        }
        // No level lines at all, and a grey scale saturating below the data.
        let plain = FieldMapStyle {
            contour_step: f64::INFINITY,
            value_max: Some(1.0),
            ..style
        };
        write_field_maps(&dir, "plain", "", &[f], &plain).unwrap();
    }

    #[test]
    fn frames_are_read_from_a_run_directory_in_time_order() {
        let dir = temp_dir("fieldmap-run");
        std::fs::create_dir_all(dir.join("fields")).unwrap();
        let mut g = hex_grid();
        g.write(&dir.join("fields/field_0000.vtu")).unwrap();
        g.cell_data[0].1.iter_mut().for_each(|v| *v = 1.0);
        g.write(&dir.join("fields/field_0001.vtu")).unwrap();
        let pvd = dir.join("fields.pvd");
        write_pvd(
            &pvd,
            &[
                (2.0, "fields/field_0000.vtu".into()),
                (0.5, "fields/field_0001.vtu".into()),
            ],
        )
        .unwrap();
        let frames = frames_from_run(&dir, DEFAULT_FIELD).unwrap();
        assert_eq!(frames.iter().map(|f| f.time).collect::<Vec<_>>(), vec![0.5, 2.0]);
        assert!(frames[0].cell_values.iter().all(|&v| v == 1.0));
        assert_eq!(frames[1].cell_values, hex_grid().cell_data[0].1);
        assert!(
            frames_from_run(&dir, "nope")
                .unwrap_err()
                .contains("field_0001.vtu`: no cell field")
        );
        write_pvd(&pvd, &[(0.5, "fields/field_0009.vtu".into())]).unwrap();
        assert!(
            frames_from_run(&dir, DEFAULT_FIELD)
                .unwrap_err()
                .contains("field_0009.vtu")
        );
        write_pvd(&pvd, &[]).unwrap();
        assert!(
            frames_from_run(&dir, DEFAULT_FIELD)
                .unwrap_err()
                .contains("no snapshots")
        );
        assert!(frames_from_run(&dir.join("absent"), DEFAULT_FIELD).is_err());
    }
}
