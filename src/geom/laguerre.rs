//! The Laguerre (radical Voronoi) tessellation of a periodic foam of discs: each bubble's
//! cell, its neighbours, and their number — the topological side of a foam's disorder.
//!
//! # The cells
//!
//! The power of a point `x` with respect to a disc (c, r) is `|x − c|² − r²`. The Laguerre
//! cell of bubble i is the set of points whose power with respect to bubble i is the
//! smallest among all bubbles and all their lattice images:
//!
//! ```text
//! C_i = { x : |x − c_i|² − r_i² ≤ |x − c_j − L|² − r_j²   for all j and lattice vectors L,
//!                                                           (j, L) ≠ (i, 0) }.
//! ```
//!
//! Each condition is a half-plane bounded by the radical axis of the two discs,
//! `2 x·(c_j' − c_i) ≤ |c_j'|² − |c_i|² − r_j² + r_i²` with `c_j' = c_j + L`, so a cell is a
//! convex polygon; for equal radii it is the Voronoi cell of the centre. The cells tile the
//! plane, and for discs that do not overlap each disc lies inside its own cell (on the
//! radical axis of two disjoint discs the powers are equal and positive, so it passes
//! between them): the tessellation is the standard partition of a wet foam or a packing
//! into bubbles' shares of the fluid (Laguerre, or radical, tessellation).
//!
//! # Computation
//!
//! A cell starts as the parallelogram of lattice coordinates `[−2, 2]²` about the centre
//! (the cell lies within the Wigner–Seitz cell of the bubble's own images, since against its
//! own images a bubble's radical axes are the perpendicular bisectors, and that is well inside
//! two lattice cells of the centre) and is clipped by the half-plane of every disc image
//! within two cells of the given centres (Sutherland–Hodgman, one half-plane at a time). An edge of the final polygon that came from the half-plane of `(j, L)` makes
//! `(j, L)` a neighbour. Cost: `25 n` clips per cell, `O(n²)` for the foam — nothing for
//! the foams simulated (tens to hundreds of bubbles).
//!
//! # Invariants (tested)
//!
//! The cell areas add up to the cell's area; neighbour relations are symmetric; and on the
//! torus a tessellation whose vertices all have three cells has mean number of neighbours
//! exactly six (Euler: `V − E + F = 0` with `2E = 3V`).

use super::Point;
use super::lattice::Lattice;

/// One bubble's Laguerre cell.
#[derive(Debug, Clone, PartialEq)]
pub struct LaguerreCell {
    /// The polygon, counter-clockwise, around the bubble's centre (in the centre's frame).
    pub polygon: Vec<Point>,
    /// The neighbours `(j, shift)`, one per edge of the polygon: bubble j's image
    /// `c_j + shift·L` shares that edge.
    pub neighbours: Vec<(usize, [i32; 2])>,
}

impl LaguerreCell {
    /// Area of the polygon.
    pub fn area(&self) -> f64 {
        let p = &self.polygon;
        let n = p.len();
        0.5 * (0..n)
            .map(|k| {
                let (a, b) = (p[k], p[(k + 1) % n]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
    }

    /// The number of distinct neighbouring bubbles (an image of the same bubble across two
    /// edges counts once per edge: those are different bubbles of the foam).
    pub fn n_neighbours(&self) -> usize {
        self.neighbours.len()
    }
}

/// A vertex of a polygon being clipped, with the neighbour (bubble, shift) whose radical
/// axis its outgoing edge lies on (`None` for an edge of the starting box).
type Vertex = (Point, Option<(usize, [i32; 2])>);

/// Edges shorter than this fraction of the cell size are dropped as degenerate (a vertex
/// where four cells meet, split by rounding).
const EDGE_TOLERANCE: f64 = 1e-9;

/// The Laguerre cell of every disc `(centres[i], radii[i])` of the periodic foam on `lattice`.
pub fn laguerre_cells(lattice: &Lattice, centres: &[Point], radii: &[f64]) -> Vec<LaguerreCell> {
    let scale = lattice.l1[0]
        .hypot(lattice.l1[1])
        .max(lattice.l2[0].hypot(lattice.l2[1]));
    (0..centres.len())
        .map(|i| {
            let c = centres[i];
            // The start: lattice coordinates [−2, 2]² about c, counter-clockwise, no neighbour.
            let mut poly: Vec<Vertex> = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]
                .iter()
                .map(|&s| {
                    let v = lattice.at(s);
                    ([c[0] + v[0], c[1] + v[1]], None)
                })
                .collect();
            if lattice.cross() < 0.0 {
                poly.reverse();
            }
            for (j, (&cj, &rj)) in centres.iter().zip(radii).enumerate() {
                for a in -2..=2 {
                    for b in -2..=2 {
                        if j == i && a == 0 && b == 0 {
                            continue;
                        }
                        let q = lattice.shifted(cj, [a, b]);
                        // Half-plane n·x ≤ h with n = q − c: the radical axis of the two discs.
                        let n = [q[0] - c[0], q[1] - c[1]];
                        let h = 0.5
                            * ((q[0] * q[0] + q[1] * q[1]) - (c[0] * c[0] + c[1] * c[1]) - rj * rj
                                + radii[i] * radii[i]);
                        poly = clip(&poly, n, h, (j, [a, b]));
                        if poly.is_empty() {
                            break;
                        }
                    }
                }
            }
            // Drop degenerate edges (rounding at four-cell vertices).
            let n = poly.len();
            let mut polygon = Vec::with_capacity(n);
            let mut neighbours = Vec::with_capacity(n);
            for k in 0..n {
                let (a, tag) = poly[k];
                let b = poly[(k + 1) % n].0;
                if (b[0] - a[0]).hypot(b[1] - a[1]) > EDGE_TOLERANCE * scale {
                    polygon.push(a);
                    if let Some(t) = tag {
                        neighbours.push(t);
                    }
                }
            }
            LaguerreCell { polygon, neighbours }
        })
        .collect()
}

/// Clip the polygon (vertices, each tagged with the half-plane whose line its outgoing edge
/// lies on) by `n·x ≤ h`, tagging the new edge along the line with `tag`.
fn clip(poly: &[Vertex], n: Point, h: f64, tag: (usize, [i32; 2])) -> Vec<Vertex> {
    let side = |p: Point| n[0] * p[0] + n[1] * p[1] - h;
    let m = poly.len();
    if poly.iter().all(|&(p, _)| side(p) <= 0.0) {
        return poly.to_vec();
    }
    let mut out = Vec::with_capacity(m + 1);
    for k in 0..m {
        let (a, ta) = poly[k];
        let b = poly[(k + 1) % m].0;
        let (sa, sb) = (side(a), side(b));
        if sa <= 0.0 {
            out.push((a, ta));
            if sb > 0.0 {
                // Leaving: the edge a→x keeps a's tag, the new edge x→(entry) is on the line.
                let t = sa / (sa - sb);
                out.push(([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], Some(tag)));
            }
        } else if sb <= 0.0 {
            // Entering: the edge from x to b continues a's edge.
            let t = sa / (sa - sb);
            out.push(([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], ta));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn check_tessellation(lattice: &Lattice, centres: &[Point], radii: &[f64]) -> Vec<LaguerreCell> {
        let cells = laguerre_cells(lattice, centres, radii);
        let total: f64 = cells.iter().map(LaguerreCell::area).sum();
        assert!(
            (total - lattice.area()).abs() < 1e-10 * lattice.area(),
            "{total} vs {}",
            lattice.area()
        );
        for (i, cell) in cells.iter().enumerate() {
            // Each disc inside its cell: every edge's line at least r from the centre.
            let p = &cell.polygon;
            for k in 0..p.len() {
                let (a, b) = (p[k], p[(k + 1) % p.len()]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l = d[0].hypot(d[1]);
                let dist = ((centres[i][0] - a[0]) * d[1] - (centres[i][1] - a[1]) * d[0]).abs() / l;
                assert!(
                    dist >= radii[i] - 1e-12,
                    "bubble {i}: an edge {dist} from the centre, radius {}",
                    radii[i]
                );
            }
            // Symmetric: i's neighbour (j, s) has (i, −s) among its own.
            for &(j, s) in &cell.neighbours {
                assert!(
                    cells[j].neighbours.contains(&(i, [-s[0], -s[1]])),
                    "{i} → ({j}, {s:?}) not mutual"
                );
            }
        }
        cells
    }

    #[test]
    fn lattices_have_their_coordination_numbers() {
        let hex = Lattice::new([1.0, 0.0], [0.5, 0.75f64.sqrt()]).unwrap();
        let cells = check_tessellation(&hex, &[[0.3, 0.2]], &[0.4]);
        assert_eq!(cells[0].n_neighbours(), 6);
        let square = Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap();
        // The square lattice: four neighbours (the diagonal images meet the cell only at its
        // corners, where four cells meet; those zero-length edges are dropped).
        let cells = check_tessellation(&square, &[[0.5, 0.5]], &[0.3]);
        assert_eq!(cells[0].n_neighbours(), 4, "{:?}", cells[0]);
        // The bidisperse hex lattice: every bubble has six neighbours.
        let d = 3.0;
        let s3 = 3f64.sqrt();
        let l = Lattice::new([1.5 * d, 0.5 * s3 * d], [0.0, s3 * d]).unwrap();
        let centres = [[0.0, 0.0], [d, 0.0], [0.5 * d, 0.5 * s3 * d]];
        let cells = check_tessellation(&l, &centres, &[0.5, 1.0, 1.0]);
        for c in &cells {
            assert_eq!(c.n_neighbours(), 6);
        }
        // The larger bubbles get the larger cells.
        assert!(cells[1].area() > cells[0].area());
    }

    #[test]
    fn a_random_foam_is_tiled_with_mean_coordination_six() {
        // A reproducible disordered foam: 40 discs by random sequential addition.
        let l = Lattice::new([1.0, 0.0], [0.3, 0.9]).unwrap();
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut centres, mut radii): (Vec<Point>, Vec<f64>) = (Vec::new(), Vec::new());
        while centres.len() < 40 {
            let r = 0.02 + 0.04 * uniform();
            let c = l.at([uniform(), uniform()]);
            let clear = centres.iter().zip(&radii).all(|(q, rq)| {
                let (d, _) = l.nearest_image([c[0] - q[0], c[1] - q[1]]);
                d[0].hypot(d[1]) > r + rq + 0.005
            });
            if clear {
                centres.push(c);
                radii.push(r);
            }
        }
        let cells = check_tessellation(&l, &centres, &radii);
        let mean = cells.iter().map(|c| c.n_neighbours() as f64).sum::<f64>() / cells.len() as f64;
        assert!((mean - 6.0).abs() < 1e-12, "mean coordination {mean}");
        // Gas fraction well below 1: every disc's area below its cell's.
        for (c, r) in cells.iter().zip(&radii) {
            assert!(c.area() > PI * r * r);
        }
    }
}
