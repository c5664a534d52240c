//! The local fluid thickness of a domain: the size field that keeps a few elements across
//! every film when a mesh is made or remade.
//!
//! # The thickness t(x)
//!
//! The *walls* are the surfaces that bound the fluid: bubble surfaces (and, in a symmetry
//! cell, its free sides). With `d_w(x)` the distance from `x` to wall `w`,
//!
//! ```text
//! t(x) = min over walls a ≠ b of  d_a(x) + d_b(x)  =  d_(1)(x) + d_(2)(x),
//! ```
//!
//! the sum of the distances to the nearest and the second-nearest walls. Inside a film
//! between two walls it is the film thickness (exactly so between parallel walls, at any
//! depth in the film), and it grows smoothly out of the film (|∇t| ≤ 2); in open regions it
//! is large. What counts as one wall depends on the domain:
//!
//! * **A symmetry cell** ([`FilmThickness::new`], the hex model): the walls are the cell's
//!   bubble and free sides and their images in the mirror lines (single and double
//!   reflections: the p6mm array around the cell). Images that are the same physical surface
//!   are one wall: two images of bubble `i` are the same bubble iff their images of the
//!   bubble centre are closer than half its initial radius (an image across a mirror
//!   through the centre is the bubble itself; distinct bubbles of the array are at least a
//!   diameter apart); all free sides and their images are one wall. Across a mirror, the
//!   film between a bubble and its image has thickness *twice* the distance to the mirror,
//!   as it should (the mirror is a symmetry line of the film).
//! * **A periodic cell** ([`FilmThickness::periodic`], the foam): the walls are the bubbles'
//!   closed curves and their lattice images `+ i L1 + j L2`, every image a wall of its own
//!   (a bubble and its image are two bubbles of the foam, and the film between them is a
//!   film like any other).
//!
//! # Evaluation
//!
//! Each wall is sampled by a polyline with pieces of at most `δ = cap/32` (`cap` below; the
//! chord sag `δ²κ/8` is far below the sizes asked for), and the pieces are bucketed in a
//! uniform grid ([`BucketGrid`]). A query visits rings of cells around `x`, keeping the two
//! nearest walls; after ring `r`, every piece not visited is at least `r·c` away (c the
//! cell size), so the search stops when the second distance is below `r·c`, or when `t` is
//! provably above `cap` — which a size field sets to `n·h_max`, since a thickness beyond
//! it gives `h_max` anyway; cells farther than the second-nearest wall found so far are
//! skipped. A query costs about half a microsecond (10⁵ in ~40 ms).

use super::domain::{Curve, Domain, Point, SideKind};
use crate::geom::Affine;
use crate::geom::buckets::BucketGrid;
use crate::geom::lattice::Lattice;
use crate::geom::symmetry::near_images;

/// The local fluid thickness `t(x)` of a domain (see the [module documentation](self)),
/// exact for the polyline walls up to the cap `cap`: larger thicknesses are reported as `+∞`.
#[derive(Debug, Clone)]
pub struct FilmThickness {
    cap: f64,
    /// The pieces, bucketed by their boxes.
    grid: BucketGrid,
    pieces: Vec<[Point; 2]>,
    piece_wall: Vec<u32>,
    /// Wall samples of the domain's own sides: (point, side, parameter, wall).
    samples: Vec<(Point, usize, f64, u32)>,
}

/// Which wall a piece belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum WallKey {
    Bubble { index: usize, centre: Point },
    Free,
}

impl FilmThickness {
    /// The thickness of `domain`, resolved up to `cap` (`+∞`: all of it).
    pub fn new(domain: &Domain, cap: f64) -> Self {
        let total: f64 = domain.sides.iter().map(|s| s.curve.length()).sum();
        let delta = if cap.is_finite() { cap / 32.0 } else { total / 1000.0 }.max(total / 20_000.0);

        // The domain's own walls, sampled.
        let mut own: Vec<(usize, Vec<(Point, f64)>)> = Vec::new();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut mirrors = Vec::new();
        for (k, side) in domain.sides.iter().enumerate() {
            for p in [side.curve.start(), side.curve.end()] {
                for d in 0..2 {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
            }
            match side.kind {
                SideKind::Mirror { .. } => {
                    mirrors.push(Affine::reflection_through(side.curve.start(), side.curve.end()))
                }
                SideKind::Bubble { .. } | SideKind::Free => {
                    let n = ((side.curve.length() / delta).ceil() as usize).max(2);
                    let pts: Vec<(Point, f64)> = (0..=n)
                        .map(|i| {
                            let s = i as f64 / n as f64;
                            (side.curve.point(s), s)
                        })
                        .collect();
                    for (p, _) in &pts {
                        for d in 0..2 {
                            lo[d] = lo[d].min(p[d]);
                            hi[d] = hi[d].max(p[d]);
                        }
                    }
                    own.push((k, pts));
                }
            }
        }
        let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        // Pieces farther than `reach` from the bounding box of the domain never matter.
        let reach = cap.min(diag);
        let (glo, ghi) = ([lo[0] - reach, lo[1] - reach], [hi[0] + reach, hi[1] + reach]);

        // Images: identity, single and double reflections.
        let images = near_images(&mirrors);

        let mut keys: Vec<WallKey> = Vec::new();
        let mut wall_of = |key: WallKey| -> u32 {
            let same = |k: &WallKey| match (k, &key) {
                (WallKey::Free, WallKey::Free) => true,
                (WallKey::Bubble { index: i, centre: c }, WallKey::Bubble { index: j, centre: d }) => {
                    let r = domain.bubbles.get(*i).map_or(0.0, |b| b.radius);
                    i == j && (c[0] - d[0]).hypot(c[1] - d[1]) < (0.5 * r).max(1e-9 * diag)
                }
                _ => false,
            };
            match keys.iter().position(same) {
                Some(w) => w as u32,
                None => {
                    keys.push(key);
                    (keys.len() - 1) as u32
                }
            }
        };
        let mut pieces = Vec::new();
        let mut piece_wall = Vec::new();
        let mut samples = Vec::new();
        for (g, image) in images.iter().enumerate() {
            for (k, pts) in &own {
                let key = match domain.sides[*k].kind {
                    SideKind::Bubble { index } => WallKey::Bubble {
                        index,
                        centre: image.apply(domain.bubbles.get(index).map_or([0.0, 0.0], |b| b.centre)),
                    },
                    _ => WallKey::Free,
                };
                let wall = wall_of(key);
                let mapped: Vec<Point> = pts.iter().map(|(p, _)| image.apply(*p)).collect();
                if g == 0 {
                    samples.extend(pts.iter().map(|&(p, s)| (p, *k, s, wall)));
                }
                push_pieces(&mapped, wall, (glo, ghi), &mut pieces, &mut piece_wall);
            }
        }

        Self::from_pieces(cap, delta, diag, (glo, ghi), pieces, piece_wall, samples)
    }

    /// The thickness of a periodic foam: the closed curves `bubbles` (each given in any one
    /// image, as a full circle or a closed chain) repeated over `lattice`, resolved up to
    /// `cap`. Every image of a bubble is a wall of its own (they are different bubbles of
    /// the foam), so a bubble and its own image bound a film like any two bubbles; the
    /// samples of [`FilmThickness::thinnest_on`] are those of `bubbles[k]` itself, side `k`.
    /// It is meant to be asked at points of the fundamental cell or on the given curves.
    pub fn periodic(lattice: &Lattice, bubbles: &[Curve], cap: f64) -> Self {
        let total: f64 = bubbles.iter().map(Curve::length).sum::<f64>().max(lattice.shortest());
        let delta = if cap.is_finite() { cap / 32.0 } else { total / 1000.0 }.max(total / 20_000.0);
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]].map(|c| lattice.at(c));
        let mut own: Vec<Vec<(Point, f64)>> = Vec::with_capacity(bubbles.len());
        for curve in bubbles {
            let n = ((curve.length() / delta).ceil() as usize).max(8);
            own.push(
                (0..=n)
                    .map(|i| {
                        let s = i as f64 / n as f64;
                        (curve.point(s), s)
                    })
                    .collect(),
            );
        }
        let (lo, hi) = crate::geom::bbox(corners.into_iter().chain(own.iter().flatten().map(|p| p.0)));
        let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        // Beyond one cell diagonal from a point every second-nearest wall has a nearer
        // image, so the reach never needs to exceed two diagonals.
        let reach = cap.min(2.0 * diag);
        // Points a little outside the cell (the centroid of an element across its side) are
        // asked too: a margin of half a diagonal for them.
        let margin = reach + 0.5 * diag;
        let (glo, ghi) = ([lo[0] - margin, lo[1] - margin], [hi[0] + margin, hi[1] + margin]);
        let reach = margin;
        let rings = ((reach + diag) / lattice.min_height()).ceil() as i32 + 1;
        let mut pieces = Vec::new();
        let mut piece_wall = Vec::new();
        let mut samples = Vec::new();
        // Wall of image (i, j) of bubble k: one number per image.
        let side = (2 * rings + 1) as u32;
        let wall_of = |k: usize, i: i32, j: i32| (k as u32 * side + (i + rings) as u32) * side + (j + rings) as u32;
        for (k, pts) in own.iter().enumerate() {
            samples.extend(pts.iter().map(|&(p, s)| (p, k, s, wall_of(k, 0, 0))));
            for i in -rings..=rings {
                for j in -rings..=rings {
                    let w = wall_of(k, i, j);
                    let mapped: Vec<Point> = pts.iter().map(|&(p, _)| lattice.shifted(p, [i, j])).collect();
                    push_pieces(&mapped, w, (glo, ghi), &mut pieces, &mut piece_wall);
                }
            }
        }
        Self::from_pieces(cap, delta, diag, (glo, ghi), pieces, piece_wall, samples)
    }

    /// Bucket the wall pieces (segments, each with its wall) in a grid over `bounds`
    /// (the region where pieces can matter) with cells of about `cap/4`: the shared part of
    /// every constructor.
    fn from_pieces(
        cap: f64,
        delta: f64,
        diag: f64,
        (glo, ghi): (Point, Point),
        pieces: Vec<[Point; 2]>,
        piece_wall: Vec<u32>,
        samples: Vec<(Point, usize, f64, u32)>,
    ) -> Self {
        // The grid: cells of about cap/4 (at most ~2.5e5 of them).
        let (wx, wy) = (ghi[0] - glo[0], ghi[1] - glo[1]);
        let mut cell = if cap.is_finite() { 0.25 * cap } else { diag / 32.0 };
        cell = cell.max((wx * wy / 250_000.0).sqrt()).max(delta).max(1e-300);
        let nx = ((wx / cell).ceil() as usize).max(1);
        let ny = ((wy / cell).ceil() as usize).max(1);
        let boxes: Vec<[f64; 4]> = pieces
            .iter()
            .map(|[a, b]| [a[0].min(b[0]), a[1].min(b[1]), a[0].max(b[0]), a[1].max(b[1])])
            .collect();
        let grid = BucketGrid::new(glo, cell, nx, ny, &boxes);
        Self {
            cap,
            grid,
            pieces,
            piece_wall,
            samples,
        }
    }

    /// The thickness `t(x)`, or `+∞` if it is at least the cap (or there are fewer than two walls).
    pub fn at(&self, x: Point) -> f64 {
        let [(d1, _), (d2, _)] = self.nearest_two(x, self.cap);
        let t = d1 + d2;
        if t < self.cap { t } else { f64::INFINITY }
    }

    /// The thinnest film: the smallest distance between two distinct walls (bubble
    /// surfaces and their images), with the point of the domain's own walls where it is
    /// reached; `None` if there are fewer than two walls within the cap.
    pub fn thinnest(&self, domain: &Domain) -> Option<(f64, Point)> {
        self.thinnest_on(|k, s| domain.sides[k].curve.point(s))
    }

    /// [`FilmThickness::thinnest`] for walls whose own curves are given by `point(k, s)`:
    /// the point at parameter `s` of the curve `k` the samples were taken on.
    pub fn thinnest_on(&self, point: impl Fn(usize, f64) -> Point) -> Option<(f64, Point)> {
        // Distance from x on wall `own` to the nearest other wall.
        let other = |x: Point, own: u32, cap: f64| {
            let [(d1, w1), (d2, _)] = self.nearest_two(x, cap);
            if w1 == own { d2 } else { d1 }
        };
        let mut best: Option<(f64, usize)> = None;
        for (i, &(x, _, _, wall)) in self.samples.iter().enumerate() {
            let cap = best.map_or(self.cap, |b| b.0);
            let d = other(x, wall, cap);
            if d < cap {
                best = Some((d, i));
            }
        }
        let (_, i) = best?;
        // Refine by golden-section search on the side parameter between the neighbouring samples.
        let (_, k, s, wall) = self.samples[i];
        let neighbour = |j: Option<usize>| j.and_then(|j| self.samples.get(j)).filter(|q| q.1 == k).map(|q| q.2);
        let (mut a, mut b) = (
            neighbour(i.checked_sub(1)).unwrap_or(s),
            neighbour(Some(i + 1)).unwrap_or(s),
        );
        let f = |s: f64| other(point(k, s), wall, f64::INFINITY);
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..40 {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - r * (b - a);
                fc = f(c);
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + r * (b - a);
                fd = f(d);
            }
        }
        let s = 0.5 * (a + b);
        let (t, x) = (f(s), point(k, s));
        let x_sample = self.samples[i].0;
        let t_sample = other(x_sample, wall, f64::INFINITY);
        Some(if t <= t_sample { (t, x) } else { (t_sample, x_sample) })
    }

    /// The two nearest distinct walls `[(d1, w1), (d2, w2)]`, `d1 ≤ d2`, exact when
    /// `d1 + d2 < cap` (otherwise `d1 + d2 ≥ cap` is all that is guaranteed).
    fn nearest_two(&self, x: Point, cap: f64) -> [(f64, u32); 2] {
        let none = u32::MAX;
        // Squared distances while searching.
        let mut best = [(f64::INFINITY, none), (f64::INFINITY, none)];
        let f = self.grid.position(x);
        let (ix, iy) = (f[0].floor() as i64, f[1].floor() as i64);
        let visit = |cx: usize, cy: usize, best: &mut [(f64, u32); 2]| {
            // Nothing in a cell farther than the second-best wall can change the answer.
            let [gx, gy] = self.grid.gap(f, cx, cy);
            if gx * gx + gy * gy >= best[1].0 {
                return;
            }
            for &p in self.grid.items(cx, cy) {
                let d = segment_distance2(x, self.pieces[p as usize]);
                if d >= best[1].0 {
                    continue;
                }
                let w = self.piece_wall[p as usize];
                if w == best[0].1 {
                    best[0].0 = best[0].0.min(d);
                } else if w == best[1].1 {
                    best[1].0 = d;
                    if best[1].0 < best[0].0 {
                        best.swap(0, 1);
                    }
                } else if d < best[0].0 {
                    best[1] = best[0];
                    best[0] = (d, w);
                } else {
                    best[1] = (d, w);
                }
            }
        };
        let mut r = 0i64;
        loop {
            self.grid.ring(ix, iy, r, |cx, cy| visit(cx, cy, &mut best));
            // Every piece not visited yet is at least `bound` away.
            let bound = r as f64 * self.grid.cell();
            let covered = self.grid.covered(ix, iy, r);
            let b2 = bound * bound;
            if covered || best[1].0 <= b2 || best[0].0.min(b2).sqrt() + best[1].0.min(b2).sqrt() >= cap {
                return best.map(|(d, w)| (d.sqrt(), w));
            }
            r += 1;
        }
    }
}

/// The segments of the polyline `points` that reach into the box `(glo, ghi)`, as pieces
/// of `wall`.
fn push_pieces(
    points: &[Point],
    wall: u32,
    (glo, ghi): (Point, Point),
    pieces: &mut Vec<[Point; 2]>,
    piece_wall: &mut Vec<u32>,
) {
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let out = (0..2).any(|d| a[d].max(b[d]) < glo[d] || a[d].min(b[d]) > ghi[d]);
        if !out {
            pieces.push([a, b]);
            piece_wall.push(wall);
        }
    }
}

/// Squared distance from `x` to the segment `s`.
fn segment_distance2(x: Point, s: [Point; 2]) -> f64 {
    let [a, b] = s;
    let d = [b[0] - a[0], b[1] - a[1]];
    let r = [x[0] - a[0], x[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        ((r[0] * d[0] + r[1] * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (r[0] - t * d[0], r[1] - t * d[1]);
    ex * ex + ey * ey
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn circle(c: Point, r: f64) -> Curve {
        Curve::Arc {
            centre: c,
            radius: r,
            from: 0.0,
            to: 2.0 * PI,
        }
    }

    #[test]
    fn a_periodic_bubble_and_its_own_image_bound_a_film() {
        // One bubble of radius 0.3 in the unit square: the film to its image across x = 1
        // is 0.4 thick; at (1, 0.5) both walls are 0.2 away.
        let l = Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap();
        let walls = [circle([0.5, 0.5], 0.3)];
        let film = FilmThickness::periodic(&l, &walls, f64::INFINITY);
        for (x, t) in [
            ([1.0, 0.5], 0.4),
            ([0.0, 0.5], 0.4),
            ([0.5, 0.0], 0.4),
            ([0.9, 0.5], 0.4),
        ] {
            let got = film.at(x);
            assert!((got - t).abs() < 1e-4, "t{x:?} = {got}, expected {t}");
        }
        let (t, at) = film.thinnest_on(|k, s| walls[k].point(s)).unwrap();
        assert!((t - 0.4).abs() < 1e-6, "thinnest {t} at {at:?}");
        // Capped: thicknesses at or beyond the cap are infinite.
        let capped = FilmThickness::periodic(&l, &walls, 0.3);
        assert!(capped.at([1.0, 0.5]).is_infinite());
    }

    #[test]
    fn two_periodic_bubbles_bound_the_film_between_them_in_a_skewed_cell() {
        let l = Lattice::new([1.0, 0.0], [0.4, 0.9]).unwrap();
        // Across the side of the cell: centres 0.5 apart through the images, radii 0.2 and 0.25.
        let c0 = [0.15, 0.3];
        let c1 = [c0[0] - 0.5 + 1.0, c0[1]];
        let walls = [circle(c0, 0.2), circle(c1, 0.25)];
        let film = FilmThickness::periodic(&l, &walls, f64::INFINITY);
        let gap = 0.5 - 0.45;
        // On the line of centres, inside the gap (left of c0 through the image of c1).
        let x = [c0[0] - 0.2 - 0.3 * gap, c0[1]];
        let got = film.at(l.reduce(x).0);
        // To the sag of the sampling polylines, δ²κ/8 with δ = length/1000: 5e-6 here.
        assert!((got - gap).abs() < 1e-5, "{got} vs {gap}");
        let (t, _) = film.thinnest_on(|k, s| walls[k].point(s)).unwrap();
        assert!((t - gap).abs() < 1e-8, "{t}");
    }
}
