//! Measures of one field snapshot of the bidisperse cell, for the statements the paper
//! makes about shapes, films and where the stresses are.
//!
//! * **Shape modes.** Bubble 1 sits on a six-fold axis with mirrors, bubble 2 on a
//!   three-fold one, so the radius about the centre, r(φ), can only hold the modes
//!   cos(6kφ) and cos(3kφ) respectively, φ measured from the line O1O2. The cell holds the
//!   arc over one mirror-to-mirror sector (30° for bubble 1, 60° for bubble 2), on which
//!   these modes are orthogonal; the relative amplitude of the first one,
//!   ε = (2/Δφ)∫ r cos(mφ) dφ / r̄ with r̄ = (1/Δφ)∫ r dφ, says how hexagonal (m = 6) or
//!   triangular (m = 3) the bubble is. For bubble 2, ε₃ > 0 points the corners of the
//!   triangle at the three bubble-1 neighbours, ε₃ < 0 at the three bubble-2 neighbours.
//! * **Films.** The film between bubbles 1 and 2 is cut in half by the line O1O2; its
//!   thickness is the smallest distance between the two interfaces. The film between
//!   bubble 2 and its neighbour bubble 2′ is cut in half by the mirror line through O1 that
//!   is not O1O2 (the line O1A), so it is twice the smallest distance from interface 2 to
//!   that line; likewise the film between bubble 1 and its neighbour 1′ across AB.
//! * **Where the stress is largest.** The two interfaces nearest to the maximum of the
//!   field, among bubbles 1 and 2 in the cell and their neighbours 1′ (across AB) and 2′
//!   (across O1A), name the window it lies in.

use super::fieldmap::{self, Affine, FieldFrame};

/// The measures of one snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotMeasures {
    /// Time.
    pub time: f64,
    /// Largest value of the field (the eigenvalue difference of A) and where.
    pub max_value: f64,
    /// Its position.
    pub argmax: [f64; 2],
    /// The two bubbles whose interfaces are nearest to `argmax` (`1`, `2`, `1′`, `2′`).
    pub window: [&'static str; 2],
    /// ε₆ of bubble 1 (hexagonal mode).
    pub eps6_bubble1: f64,
    /// ε₃ of bubble 2 (triangular mode).
    pub eps3_bubble2: f64,
    /// Thickness of the film between bubbles 1 and 2.
    pub film_12: f64,
    /// Thickness of the film between bubble 2 and its neighbour 2′.
    pub film_22: f64,
    /// Thickness of the film between bubble 1 and its neighbour 1′.
    pub film_11: f64,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Smallest distance from `p` to the polyline `line` (by its segments).
fn dist_to_polyline(p: [f64; 2], line: &[[f64; 2]]) -> f64 {
    if line.len() == 1 {
        return dist(p, line[0]);
    }
    line.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let ab = [b[0] - a[0], b[1] - a[1]];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let s = if len2 > 0.0 {
                (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            dist(p, [a[0] + s * ab[0], a[1] + s * ab[1]])
        })
        .fold(f64::INFINITY, f64::min)
}

/// Relative amplitude of the mode cos(mφ) of the arc `outline` about `centre`, φ from
/// the direction to the outline's end nearest the line O1O2 (y = 0).
pub fn shape_mode(outline: &[[f64; 2]], centre: [f64; 2], m: f64) -> f64 {
    if outline.len() < 3 {
        return f64::NAN;
    }
    let start = if outline[0][1].abs() <= outline[outline.len() - 1][1].abs() {
        outline[0]
    } else {
        outline[outline.len() - 1]
    };
    let axis = (start[1] - centre[1]).atan2(start[0] - centre[0]);
    let mut pts: Vec<(f64, f64)> = outline
        .iter()
        .map(|p| {
            let a = (p[1] - centre[1]).atan2(p[0] - centre[0]) - axis;
            let a = a.sin().atan2(a.cos()).abs(); // |φ| in [0, π]
            (a, dist(*p, centre))
        })
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let span = pts[pts.len() - 1].0 - pts[0].0;
    if span <= 0.0 {
        return f64::NAN;
    }
    let (mut mean, mut mode) = (0.0, 0.0);
    for w in pts.windows(2) {
        let ((a0, r0), (a1, r1)) = (w[0], w[1]);
        let da = a1 - a0;
        mean += 0.5 * (r0 + r1) * da;
        mode += 0.5 * (r0 * (m * a0).cos() + r1 * (m * a1).cos()) * da;
    }
    mean /= span;
    (2.0 / span) * mode / mean
}

/// A line n·x = c as (n_x, n_y, c).
type Line = [f64; 3];

/// The mirror lines of the frame: (O1O2, the other line through O1, AB).
fn mirror_lines(frame: &FieldFrame) -> Result<(Line, Line, Line), String> {
    let tol = 1e-9 * frame.lattice_length().max(1.0);
    let through_o1: Vec<[f64; 3]> = frame.mirrors.iter().copied().filter(|l| l[2].abs() < tol).collect();
    let ab = frame
        .mirrors
        .iter()
        .copied()
        .find(|l| l[2].abs() >= tol)
        .ok_or("no mirror line away from O1")?;
    let x_axis = through_o1
        .iter()
        .copied()
        .find(|l| l[0].abs() < 1e-9)
        .ok_or("no mirror line along O1O2")?;
    let other = through_o1
        .iter()
        .copied()
        .find(|l| l[0].abs() >= 1e-9)
        .ok_or("no second mirror line through O1")?;
    Ok((x_axis, other, ab))
}

fn line_dist(p: [f64; 2], l: [f64; 3]) -> f64 {
    (l[0] * p[0] + l[1] * p[1] - l[2]).abs()
}

/// The measures of `frame` (a snapshot of the two-bubble cell).
pub fn measure(frame: &FieldFrame) -> Result<SnapshotMeasures, String> {
    if frame.centres.len() != 2 {
        return Err(format!(
            "the cell has {} bubbles; the measures are for the two-bubble cell",
            frame.centres.len()
        ));
    }
    let outlines = frame.bubble_outlines();
    if outlines.iter().any(|o| o.len() < 3) {
        return Err("a bubble has no interface in the snapshot".into());
    }
    let (x_axis, o1a, ab) = mirror_lines(frame)?;
    let stats = fieldmap::frame_stats(frame);
    let reflect = |line: [f64; 3], pts: &[[f64; 2]]| -> Vec<[f64; 2]> {
        let r = Affine::reflection(line);
        pts.iter().map(|p| r.apply(*p)).collect()
    };
    // Bubble 1 and 2 in full near the cell (their images across the mirrors through their
    // own centres), and the neighbours 1′ and 2′.
    let one: Vec<[f64; 2]> = [
        outlines[0].clone(),
        reflect(x_axis, &outlines[0]),
        reflect(o1a, &outlines[0]),
    ]
    .concat();
    let two: Vec<[f64; 2]> = [
        outlines[1].clone(),
        reflect(x_axis, &outlines[1]),
        reflect(ab, &outlines[1]),
    ]
    .concat();
    let one_prime = reflect(ab, &outlines[0]);
    let two_prime = reflect(o1a, &outlines[1]);
    let p = stats.argmax;
    let mut near = [
        ("1", dist_to_polyline(p, &one)),
        ("2", dist_to_polyline(p, &two)),
        ("1′", dist_to_polyline(p, &one_prime)),
        ("2′", dist_to_polyline(p, &two_prime)),
    ];
    near.sort_by(|a, b| a.1.total_cmp(&b.1));
    let film_12 = outlines[0]
        .iter()
        .map(|q| dist_to_polyline(*q, &outlines[1]))
        .fold(f64::INFINITY, f64::min);
    let film_22 = 2.0
        * outlines[1]
            .iter()
            .map(|q| line_dist(*q, o1a))
            .fold(f64::INFINITY, f64::min);
    let film_11 = 2.0
        * outlines[0]
            .iter()
            .map(|q| line_dist(*q, ab))
            .fold(f64::INFINITY, f64::min);
    Ok(SnapshotMeasures {
        time: frame.time,
        max_value: stats.max_value,
        argmax: p,
        window: [near[0].0, near[1].0],
        eps6_bubble1: shape_mode(&outlines[0], frame.centres[0], 6.0),
        eps3_bubble2: shape_mode(&outlines[1], frame.centres[1], 3.0),
        film_12,
        film_22,
        film_11,
    })
}

/// The measures of every snapshot of the run in `dir`.
pub fn measure_run(dir: &std::path::Path) -> Result<Vec<SnapshotMeasures>, String> {
    fieldmap::frames_from_run(dir, fieldmap::DEFAULT_FIELD)?
        .iter()
        .map(measure)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc(centre: [f64; 2], from: f64, to: f64, r: impl Fn(f64) -> f64) -> Vec<[f64; 2]> {
        (0..=60)
            .map(|i| {
                let a = from + (to - from) * i as f64 / 60.0;
                let phi = (a - from).abs();
                [centre[0] + r(phi) * a.cos(), centre[1] + r(phi) * a.sin()]
            })
            .collect()
    }

    #[test]
    fn shape_modes_of_circles_vanish_and_of_triangles_are_their_amplitude() {
        use std::f64::consts::PI;
        // Bubble 2 of the cell: centre (3, 0), arc from 180° (towards O1) to 120°.
        let c = [3.0, 0.0];
        let circle = arc(c, PI, 2.0 * PI / 3.0, |_| 0.5);
        assert!(shape_mode(&circle, c, 3.0).abs() < 1e-12);
        let tri = arc(c, PI, 2.0 * PI / 3.0, |phi| 0.5 * (1.0 + 0.1 * (3.0 * phi).cos()));
        assert!(
            (shape_mode(&tri, c, 3.0) - 0.1).abs() < 1e-3,
            "{}",
            shape_mode(&tri, c, 3.0)
        );
        // Either orientation of the points along the arc gives the same answer.
        let rev: Vec<[f64; 2]> = tri.iter().rev().copied().collect();
        assert!((shape_mode(&rev, c, 3.0) - 0.1).abs() < 1e-3);
        // Bubble 1: centre O1, arc 0°..30°, hexagonal mode.
        let hex = arc([0.0, 0.0], 0.0, PI / 6.0, |phi| 1.0 - 0.05 * (6.0 * phi).cos());
        assert!((shape_mode(&hex, [0.0, 0.0], 6.0) + 0.05).abs() < 1e-3);
    }

    #[test]
    fn distances_to_polylines() {
        let line = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!((dist_to_polyline([0.5, 0.3], &line) - 0.3).abs() < 1e-15);
        assert!((dist_to_polyline([2.0, 0.5], &line) - 1.0).abs() < 1e-15);
        assert!((line_dist([1.0, 2.0], [0.0, 1.0, 0.5]) - 1.5).abs() < 1e-15);
    }

    #[test]
    fn the_initial_cell_measures_as_drawn() {
        // The t = 0 mesh of the paper's 2L:1S cell (radii 1/2 and 1, d = 3) as a frame.
        use crate::fem::domain::Domain;
        use crate::fem::mesher::{MeshOptions, mesh_domain};
        use crate::physics::geometry::{Configuration, HexCell};
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(0.2), None).unwrap();
        let state = crate::hex::state::CellState::initial(&mesh, &crate::physics::gas::GasLaw::new(0.1, 0.32), false);
        let grid = crate::hex::run::snapshot(&mesh, &state, None);
        let frame = FieldFrame::from_grid(&grid, fieldmap::DEFAULT_FIELD).unwrap();
        let m = measure(&frame).unwrap();
        // Circles: no shape modes (to the O(h³) of the curved edges).
        assert!(m.eps6_bubble1.abs() < 1e-3 && m.eps3_bubble2.abs() < 1e-3, "{m:?}");
        // Films: 3 − 1/2 − 1 between 1 and 2; 2·(|O2A| − 1) = 1 between 2 and 2′;
        // 2·(|O1A| − 1/2) = 3√3 − 1 between 1 and 1′.
        assert!((m.film_12 - 1.5).abs() < 1e-3, "{}", m.film_12);
        assert!((m.film_22 - 1.0).abs() < 1e-3, "{}", m.film_22);
        assert!((m.film_11 - (27f64.sqrt() - 1.0)).abs() < 1e-3, "{}", m.film_11);
    }
}
