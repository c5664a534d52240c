//! Computational domains as closed loops of straight, circular and piecewise-quadratic sides.
//!
//! A [`Domain`] is the fluid region: one counter-clockwise loop of [`Side`]s, each a
//! [`Curve`] (a segment, a circular arc, or a [`Chain`] of quadratic pieces) with a
//! [`SideKind`] saying which boundary condition holds on it. The constructors build the
//! domains of the paper:
//!
//! * [`Domain::hex_cell`] — the bidisperse unit cell of Fig. 1 (docs/model.md §4): the
//!   30°–60°–90° triangle O1–O2–A minus 1/12 of bubble 1 (centre O1) and 1/6 of
//!   bubble 2 (centre O2). O1 is the origin, O2 = (d, 0), A = (3d/4, d√3/4). The loop
//!   runs D → C (mirror, on O1O2) → arc C → B (bubble 2) → B → A (mirror, on O2A) →
//!   A → E (mirror, on O1A) → arc E → D (bubble 1).
//! * [`Domain::monodisperse_cell`] — the cell of ref. \[5\], one third of the triangle:
//!   O (bubble, 30°), M = (d/2, 0) (90°), T = (d/2, d/(2√3)) (60°).
//! * [`Domain::annular_sector`] — a bubble in a wedge of an annulus with a free
//!   (ambient-traction) outer arc: the radially symmetric problem of the 1-D `circles`
//!   model, used to verify the 2-D solver against it.
//!
//! The lattice expands homogeneously about the origin (docs/model.md §4–5), so every mirror line
//! `n·x = h` moves with normal speed `ε h`; the lines through the origin (h = 0) stay put.
//!
//! # Chains: the deformed bubble surfaces
//!
//! Once the mesh has moved with the fluid, a bubble surface is no longer a circle: it is
//! the chain of the mesh's quadratic boundary edges. A [`Chain`] stores exactly that —
//! points `p0, p1, p2, …, p2n` with the vertices at even and the edge midpoints at odd
//! positions — and piece `k` is the P2 edge through `(p2k, p2k+1, p2k+2)`:
//!
//! ```text
//! x_k(u) = p2k (1−u)(1−2u) + p2k+2 u(2u−1) + p2k+1 4u(1−u),   u ∈ [0, 1]
//! ```
//!
//! (the trace of the six-node element, so the chain *is* the discrete boundary). Its
//! parameter `s ∈ [0, 1]` is uniform in arc length, as for the other curves:
//!
//! * the length of piece k up to `u` is `ℓ_k(u) = ∫_0^u |x_k'| du'`, by 8-point
//!   Gauss–Legendre on `[0, u]` (|x_k'| is the square root of a quadratic, smooth unless the
//!   piece nearly folds; for mesh edges it is nearly constant and the rule is exact to
//!   rounding); the cumulative lengths `L_k = Σ_{j<k} ℓ_j(1)` are stored;
//! * `point(s)`: the piece with `L_k ≤ s·L ≤ L_{k+1}` (binary search), then
//!   `ℓ_k(u) = s·L − L_k` solved for `u` by safeguarded Newton (`dℓ/du = |x_k'|`), bisection as fallback;
//! * `project(p)`: the pieces whose Bézier control hull (`p2k`, `2p2k+1 − (p2k + p2k+2)/2`,
//!   `p2k+2`) is closer than the best distance so far, each by Newton on `(x_k − p)·x_k' = 0`
//!   started from the best of five samples, with the ends as candidates;
//! * the area term `½ ∮ x dy − y dx` of a piece has a cubic integrand in `u`: 2-point Gauss is exact.

use crate::physics::geometry::HexCell;
use std::f64::consts::PI;

/// A point of the plane.
pub type Point = [f64; 2];

/// The geometry of one side.
#[derive(Debug, Clone, PartialEq)]
pub enum Curve {
    /// The segment from `from` to `to`.
    Line {
        /// Start point.
        from: Point,
        /// End point.
        to: Point,
    },
    /// The circular arc of `radius` about `centre` from angle `from` to angle `to`
    /// (radians; counter-clockwise if `to > from`, clockwise otherwise).
    Arc {
        /// Centre of the circle.
        centre: Point,
        /// Radius.
        radius: f64,
        /// Start angle.
        from: f64,
        /// End angle.
        to: f64,
    },
    /// A chain of quadratic pieces through vertices and midpoints alternately: the P2
    /// boundary of a (moved) mesh, see the [module documentation](self).
    Chain(Chain),
}

impl Curve {
    /// A [`Curve::Chain`] through `points` (vertex, midpoint, vertex, …, vertex); see [`Chain::new`].
    pub fn chain(points: Vec<Point>) -> Result<Self, String> {
        Chain::new(points).map(Curve::Chain)
    }

    /// The point at parameter `s ∈ [0, 1]` (uniform in arc length).
    pub fn point(&self, s: f64) -> Point {
        match self {
            Curve::Line { from, to } => [from[0] + s * (to[0] - from[0]), from[1] + s * (to[1] - from[1])],
            &Curve::Arc {
                centre,
                radius,
                from,
                to,
            } => {
                let t = from + s * (to - from);
                [centre[0] + radius * t.cos(), centre[1] + radius * t.sin()]
            }
            Curve::Chain(c) => c.point(s),
        }
    }

    /// Length of the side.
    pub fn length(&self) -> f64 {
        match self {
            Curve::Line { from, to } => (to[0] - from[0]).hypot(to[1] - from[1]),
            Curve::Arc { radius, from, to, .. } => radius * (to - from).abs(),
            Curve::Chain(c) => c.length(),
        }
    }

    /// Start point.
    pub fn start(&self) -> Point {
        self.point(0.0)
    }

    /// End point.
    pub fn end(&self) -> Point {
        self.point(1.0)
    }

    /// The parameter `s ∈ [0, 1]` of the point of the side nearest to `p`, and that point.
    pub fn project(&self, p: Point) -> (f64, Point) {
        let s = match self {
            Curve::Line { from, to } => {
                let d = [to[0] - from[0], to[1] - from[1]];
                let l2 = d[0] * d[0] + d[1] * d[1];
                (((p[0] - from[0]) * d[0] + (p[1] - from[1]) * d[1]) / l2).clamp(0.0, 1.0)
            }
            &Curve::Arc { centre, from, to, .. } => {
                let t = (p[1] - centre[1]).atan2(p[0] - centre[0]);
                // Bring t into the arc's angular range, then clamp.
                let mid = 0.5 * (from + to);
                let t = t + (2.0 * PI) * ((mid - t) / (2.0 * PI)).round();
                ((t - from) / (to - from)).clamp(0.0, 1.0)
            }
            Curve::Chain(c) => return c.project(p),
        };
        (s, self.point(s))
    }

    /// `½ ∫ x dy − y dx` along the side: its term of the shoelace formula for the area.
    pub fn area_term(&self) -> f64 {
        match self {
            Curve::Line { from, to } => 0.5 * (from[0] * to[1] - to[0] * from[1]),
            &Curve::Arc {
                centre,
                radius,
                from,
                to,
            } => {
                let (c0, c1) = (centre[0], centre[1]);
                let dt = to - from;
                0.5 * (radius * radius * dt
                    + c0 * radius * (to.sin() - from.sin())
                    + c1 * radius * (from.cos() - to.cos()))
            }
            Curve::Chain(c) => c.area_term(),
        }
    }
}

/// Gauss–Legendre points and weights with 8 points on [0, 1] (exact to degree 15).
const GAUSS8: [(f64, f64); 8] = {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    [
        (0.5 - 0.5 * X[3], 0.5 * W[3]),
        (0.5 - 0.5 * X[2], 0.5 * W[2]),
        (0.5 - 0.5 * X[1], 0.5 * W[1]),
        (0.5 - 0.5 * X[0], 0.5 * W[0]),
        (0.5 + 0.5 * X[0], 0.5 * W[0]),
        (0.5 + 0.5 * X[1], 0.5 * W[1]),
        (0.5 + 0.5 * X[2], 0.5 * W[2]),
        (0.5 + 0.5 * X[3], 0.5 * W[3]),
    ]
};

/// A chain of quadratic pieces: the P2 boundary of a mesh along one side (see the
/// [module documentation](self)). Piece `k` runs from `points[2k]` through `points[2k+1]`
/// (its midpoint, at `u = 1/2`) to `points[2k+2]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    points: Vec<Point>,
    /// Arc length from the start to each vertex: `cumulative[k]` at `points[2k]`.
    cumulative: Vec<f64>,
}

impl Chain {
    /// The chain through `points` = vertex, midpoint, vertex, …, vertex: an odd number,
    /// at least 3, all finite, and no piece of zero length.
    pub fn new(points: Vec<Point>) -> Result<Self, String> {
        if points.len() < 3 || points.len().is_multiple_of(2) {
            return Err(format!(
                "a chain needs an odd number (≥ 3) of points (vertex, midpoint, …, vertex), got {}",
                points.len()
            ));
        }
        if let Some(p) = points.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(format!("a chain point is not finite: {p:?}"));
        }
        let mut chain = Self {
            points,
            cumulative: Vec::new(),
        };
        let n = chain.n_pieces();
        // Lengths at rounding level of the coordinates count as zero.
        let scale = chain
            .points
            .iter()
            .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
        let mut cumulative = Vec::with_capacity(n + 1);
        cumulative.push(0.0);
        for k in 0..n {
            let l = chain.piece_length(k, 1.0);
            if l.is_nan() || l <= 1e-13 * scale {
                return Err(format!("piece {k} of a chain has length {l}"));
            }
            cumulative.push(cumulative[k] + l);
        }
        chain.cumulative = cumulative;
        Ok(chain)
    }

    /// The points: vertices at even, midpoints at odd positions.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Number of quadratic pieces.
    pub fn n_pieces(&self) -> usize {
        self.points.len() / 2
    }

    /// Total arc length.
    pub fn length(&self) -> f64 {
        self.cumulative[self.cumulative.len() - 1]
    }

    /// The parameter `s` of vertex `k` (`points[2k]`), `0 ≤ k ≤ n_pieces`.
    pub fn vertex_parameter(&self, k: usize) -> f64 {
        if k == self.n_pieces() {
            1.0
        } else {
            self.cumulative[k] / self.length()
        }
    }

    /// Position on piece `k` at local parameter `u ∈ [0, 1]`.
    pub fn piece_point(&self, k: usize, u: f64) -> Point {
        let [a, m, b] = self.piece(k);
        let (la, lb, lm) = ((1.0 - u) * (1.0 - 2.0 * u), u * (2.0 * u - 1.0), 4.0 * u * (1.0 - u));
        [la * a[0] + lb * b[0] + lm * m[0], la * a[1] + lb * b[1] + lm * m[1]]
    }

    /// `dx/du` on piece `k` at `u`.
    pub fn piece_derivative(&self, k: usize, u: f64) -> Point {
        let [a, m, b] = self.piece(k);
        let (da, db, dm) = (4.0 * u - 3.0, 4.0 * u - 1.0, 4.0 - 8.0 * u);
        [da * a[0] + db * b[0] + dm * m[0], da * a[1] + db * b[1] + dm * m[1]]
    }

    /// The piece `k` and local parameter `u` of the point at parameter `s`.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.n_pieces();
        if s.is_nan() || s <= 0.0 {
            return (0, 0.0);
        }
        if s >= 1.0 {
            return (n - 1, 1.0);
        }
        let target = s * self.length();
        // The piece k with cumulative[k] ≤ target < cumulative[k + 1].
        let k = (self.cumulative.partition_point(|&c| c <= target) - 1).min(n - 1);
        (k, self.invert(k, target - self.cumulative[k]))
    }

    /// The local parameter `u ∈ [0, 1]` on piece `k` of the point at parameter `s`
    /// (clamped to the piece).
    pub fn piece_parameter(&self, k: usize, s: f64) -> f64 {
        self.invert(k, s * self.length() - self.cumulative[k])
    }

    /// The parameter `s` of local parameter `u` of piece `k`.
    pub fn parameter(&self, k: usize, u: f64) -> f64 {
        if u >= 1.0 {
            return self.vertex_parameter(k + 1);
        }
        if u <= 0.0 {
            return self.vertex_parameter(k);
        }
        ((self.cumulative[k] + self.piece_length(k, u)) / self.length()).min(1.0)
    }

    /// The point at parameter `s ∈ [0, 1]` (uniform in arc length); the ends exactly.
    pub fn point(&self, s: f64) -> Point {
        if s.is_nan() || s <= 0.0 {
            return self.points[0];
        }
        if s >= 1.0 {
            return self.points[self.points.len() - 1];
        }
        let (k, u) = self.locate(s);
        self.piece_point(k, u)
    }

    /// Unit tangent (direction of increasing `s`) on piece `k` at `u`. Where the
    /// parametrisation stops (`dx/du = 0`, at an end whose midpoint sits a quarter of the
    /// way along a straight piece), the tangent is the limit, along `±d²x/du²`.
    pub fn tangent(&self, k: usize, u: f64) -> Point {
        let [a, m, b] = self.piece(k);
        let mut d = self.piece_derivative(k, u);
        let scale = (b[0] - a[0]).hypot(b[1] - a[1]) + (m[0] - a[0]).hypot(m[1] - a[1]);
        if d[0].hypot(d[1]) <= 1e-9 * scale {
            let sign = if u < 0.5 { 1.0 } else { -1.0 };
            d = [
                sign * (4.0 * (a[0] + b[0]) - 8.0 * m[0]),
                sign * (4.0 * (a[1] + b[1]) - 8.0 * m[1]),
            ];
        }
        let l = d[0].hypot(d[1]);
        [d[0] / l, d[1] / l]
    }

    /// The parameter of the point of the chain nearest to `p`, and that point.
    pub fn project(&self, p: Point) -> (f64, Point) {
        self.project_between(p, 0.0, 1.0)
    }

    /// The parameter in `[s_lo, s_hi]` of the point of that stretch of the chain nearest
    /// to `p`, and that point.
    pub fn project_between(&self, p: Point, s_lo: f64, s_hi: f64) -> (f64, Point) {
        let (k_lo, u_lo) = self.locate(s_lo.min(s_hi));
        let (k_hi, u_hi) = self.locate(s_hi.max(s_lo));
        let range = |k: usize| (if k == k_lo { u_lo } else { 0.0 }, if k == k_hi { u_hi } else { 1.0 });
        // Lower bounds on the distance to each piece: the distance to the bounding box of
        // its Bézier control points, which contain it.
        let mut order: Vec<(f64, usize)> = (k_lo..=k_hi)
            .map(|k| {
                let [a, m, b] = self.piece(k);
                let c = [2.0 * m[0] - 0.5 * (a[0] + b[0]), 2.0 * m[1] - 0.5 * (a[1] + b[1])];
                let lb = (0..2)
                    .map(|d| {
                        let lo = a[d].min(b[d]).min(c[d]);
                        let hi = a[d].max(b[d]).max(c[d]);
                        (lo - p[d]).max(p[d] - hi).max(0.0).powi(2)
                    })
                    .sum::<f64>();
                (lb, k)
            })
            .collect();
        order.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut best = (f64::INFINITY, k_lo, u_lo);
        for (lb, k) in order {
            if lb > best.0 {
                break;
            }
            let (ua, ub) = range(k);
            let (d2, u) = self.nearest_on_piece(k, p, ua, ub);
            if d2 < best.0 {
                best = (d2, k, u);
            }
        }
        let (_, k, u) = best;
        let s = self.parameter(k, u).clamp(s_lo.min(s_hi), s_hi.max(s_lo));
        let x = if u <= 0.0 || u >= 1.0 {
            self.point(s)
        } else {
            self.piece_point(k, u)
        };
        (s, x)
    }

    /// `½ ∫ x dy − y dx` along the chain (exact: the integrand is cubic on each piece).
    pub fn area_term(&self) -> f64 {
        let g = 0.5 / 3f64.sqrt();
        let mut sum = 0.0;
        for k in 0..self.n_pieces() {
            for u in [0.5 - g, 0.5 + g] {
                let x = self.piece_point(k, u);
                let d = self.piece_derivative(k, u);
                sum += 0.25 * (x[0] * d[1] - x[1] * d[0]);
            }
        }
        sum
    }

    /// `[start, mid, end]` of piece `k`.
    fn piece(&self, k: usize) -> [Point; 3] {
        [self.points[2 * k], self.points[2 * k + 1], self.points[2 * k + 2]]
    }

    /// Arc length of piece `k` from `u = 0` to `u`.
    fn piece_length(&self, k: usize, u: f64) -> f64 {
        let mut sum = 0.0;
        for (g, w) in GAUSS8 {
            let d = self.piece_derivative(k, g * u);
            sum += w * d[0].hypot(d[1]);
        }
        sum * u
    }

    /// The local parameter `u` of piece `k` at arc length `target` from its start.
    fn invert(&self, k: usize, target: f64) -> f64 {
        let total = self.cumulative[k + 1] - self.cumulative[k];
        if target.is_nan() || target <= 0.0 {
            return 0.0;
        }
        if target >= total {
            return 1.0;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut u = target / total;
        for _ in 0..60 {
            let f = self.piece_length(k, u) - target;
            if f > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let d = self.piece_derivative(k, u);
            let mut next = u - f / d[0].hypot(d[1]);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - u).abs() <= 1e-15 || hi - lo <= 1e-15;
            u = next;
            if done {
                break;
            }
        }
        u
    }

    /// Squared distance from `p` to piece `k` restricted to `[ua, ub]`, and where it is reached.
    fn nearest_on_piece(&self, k: usize, p: Point, ua: f64, ub: f64) -> (f64, f64) {
        let d2 = |u: f64| {
            let x = self.piece_point(k, u);
            (x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2)
        };
        let mut best = (d2(ua), ua);
        for i in 1..=6 {
            let u = if i == 6 { ub } else { ua + (ub - ua) * i as f64 / 6.0 };
            let d = d2(u);
            if d < best.0 {
                best = (d, u);
            }
        }
        // Newton on g(u) = (x − p)·x' = 0 from the best sample; g' = |x'|² + (x − p)·x''.
        let [a, m, b] = self.piece(k);
        let dd = [4.0 * (a[0] + b[0]) - 8.0 * m[0], 4.0 * (a[1] + b[1]) - 8.0 * m[1]];
        let mut u = best.1;
        for _ in 0..30 {
            let x = self.piece_point(k, u);
            let d = self.piece_derivative(k, u);
            let r = [x[0] - p[0], x[1] - p[1]];
            let g = r[0] * d[0] + r[1] * d[1];
            let gp = d[0] * d[0] + d[1] * d[1] + r[0] * dd[0] + r[1] * dd[1];
            if gp.is_nan() || gp <= 0.0 {
                break;
            }
            let next = (u - g / gp).clamp(ua, ub);
            let done = (next - u).abs() <= 1e-15;
            u = next;
            if done {
                break;
            }
        }
        let d = d2(u);
        if d < best.0 { (d, u) } else { best }
    }
}

/// The boundary condition on a side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SideKind {
    /// A mirror line of the periodic array: no flow across it relative to its own
    /// motion, no tangential traction, no gas flux. `normal` is the unit outward normal
    /// and `offset = normal·x` on the line (0 for lines through the expansion centre).
    Mirror {
        /// Unit outward normal.
        normal: Point,
        /// `normal · x` on the line.
        offset: f64,
    },
    /// The surface of bubble `index` (0-based): traction (16), Henry's law (17).
    Bubble {
        /// Which bubble.
        index: usize,
    },
    /// An outer boundary at ambient pressure: zero traction, no gas flux.
    Free,
}

/// One side of the loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Side {
    /// Its geometry.
    pub curve: Curve,
    /// Its boundary condition.
    pub kind: SideKind,
}

/// A bubble cut by the domain: the sector of it that lies inside the cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BubbleSector {
    /// Centre (a corner of the cell, on its mirror lines).
    pub centre: Point,
    /// Fraction of the bubble inside the domain (1/12, 1/6, ...): the weight of its gas balance.
    pub weight: f64,
    /// Initial radius.
    pub radius: f64,
}

/// A fluid domain: a counter-clockwise loop of sides, and the bubbles it cuts.
#[derive(Debug, Clone, PartialEq)]
pub struct Domain {
    /// Sides in counter-clockwise order; side k ends where side k+1 starts.
    pub sides: Vec<Side>,
    /// The bubbles, indexed by [`SideKind::Bubble::index`].
    pub bubbles: Vec<BubbleSector>,
    /// Area of the whole cell (fluid plus bubble sectors), for the expansion balance.
    pub cell_area: f64,
}

fn mirror(from: Point, to: Point) -> Side {
    let t = [to[0] - from[0], to[1] - from[1]];
    let l = t[0].hypot(t[1]);
    // Counter-clockwise loop: the outward normal is the tangent turned clockwise.
    let normal = [t[1] / l, -t[0] / l];
    let offset = normal[0] * from[0] + normal[1] * from[1];
    let offset = if offset.abs() < 1e-14 * l { 0.0 } else { offset };
    Side {
        curve: Curve::Line { from, to },
        kind: SideKind::Mirror { normal, offset },
    }
}

fn arc(centre: Point, radius: f64, from: f64, to: f64, index: usize) -> Side {
    Side {
        curve: Curve::Arc {
            centre,
            radius,
            from,
            to,
        },
        kind: SideKind::Bubble { index },
    }
}

impl Domain {
    /// The bidisperse hexagonal unit cell of Fig. 1 (docs/model.md §4).
    pub fn hex_cell(cell: &HexCell) -> Self {
        let d = cell.spacing;
        let s3 = 3f64.sqrt();
        let (r1, r2) = (cell.r1, cell.r2);
        let o1 = [0.0, 0.0];
        let o2 = [d, 0.0];
        let a = [0.75 * d, 0.25 * s3 * d];
        let d_pt = [r1, 0.0];
        let e_pt = [r1 * (PI / 6.0).cos(), r1 * (PI / 6.0).sin()];
        let c_pt = [d - r2, 0.0];
        let b_pt = [d - 0.5 * r2, 0.5 * s3 * r2];
        Self {
            sides: vec![
                mirror(d_pt, c_pt),
                // Around O2 clockwise (as seen from the fluid, which lies outside the bubble).
                arc(o2, r2, PI, 2.0 * PI / 3.0, 1),
                mirror(b_pt, a),
                mirror(a, e_pt),
                arc(o1, r1, PI / 6.0, 0.0, 0),
            ],
            bubbles: vec![
                BubbleSector {
                    centre: o1,
                    weight: 1.0 / 12.0,
                    radius: r1,
                },
                BubbleSector {
                    centre: o2,
                    weight: 1.0 / 6.0,
                    radius: r2,
                },
            ],
            cell_area: cell.domain_area(),
        }
    }

    /// The monodisperse cell of ref. \[5\]: one third of the bidisperse triangle, with 1/12
    /// of one bubble of `radius` at the 30° corner, lattice spacing `spacing`.
    pub fn monodisperse_cell(spacing: f64, radius: f64) -> Self {
        let d = spacing;
        let m = [0.5 * d, 0.0];
        let t = [0.5 * d, 0.5 * d / 3f64.sqrt()];
        let d_pt = [radius, 0.0];
        let e_pt = [radius * (PI / 6.0).cos(), radius * (PI / 6.0).sin()];
        Self {
            sides: vec![
                mirror(d_pt, m),
                mirror(m, t),
                mirror(t, e_pt),
                arc([0.0, 0.0], radius, PI / 6.0, 0.0, 0),
            ],
            bubbles: vec![BubbleSector {
                centre: [0.0, 0.0],
                weight: 1.0 / 12.0,
                radius,
            }],
            cell_area: 0.5 * m[0] * t[1],
        }
    }

    /// A wedge of angle `angle` of the annulus `r_in < r < r_out` about the origin: a
    /// bubble of radius `r_in` (side kind Bubble 0), mirrors on the two radii, a free
    /// outer arc. The weight of the bubble is `angle/2π`.
    pub fn annular_sector(r_in: f64, r_out: f64, angle: f64) -> Self {
        let (c, s) = (angle.cos(), angle.sin());
        Self {
            sides: vec![
                mirror([r_in, 0.0], [r_out, 0.0]),
                Side {
                    curve: Curve::Arc {
                        centre: [0.0, 0.0],
                        radius: r_out,
                        from: 0.0,
                        to: angle,
                    },
                    kind: SideKind::Free,
                },
                mirror([r_out * c, r_out * s], [r_in * c, r_in * s]),
                arc([0.0, 0.0], r_in, angle, 0.0, 0),
            ],
            bubbles: vec![BubbleSector {
                centre: [0.0, 0.0],
                weight: angle / (2.0 * PI),
                radius: r_in,
            }],
            cell_area: 0.5 * angle * r_out * r_out,
        }
    }

    /// Fluid area of the domain: the shoelace formula over the sides, with the circular
    /// segments of arcs and the quadratic pieces of chains, exactly.
    pub fn fluid_area(&self) -> f64 {
        self.sides.iter().map(|side| side.curve.area_term()).sum()
    }

    /// Check the loop closes and is counter-clockwise.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.sides.len();
        for k in 0..n {
            let e = self.sides[k].curve.end();
            let s = self.sides[(k + 1) % n].curve.start();
            if (e[0] - s[0]).hypot(e[1] - s[1]) > 1e-12 {
                return Err(format!(
                    "side {k} ends at {e:?} but side {} starts at {s:?}",
                    (k + 1) % n
                ));
            }
        }
        if self.fluid_area() <= 0.0 {
            return Err("the loop of sides is not counter-clockwise (non-positive area)".into());
        }
        Ok(())
    }
}

/// The four domains of the paper's problems, named (for tests across the FEM modules).
#[cfg(test)]
pub(crate) fn examples() -> Vec<(&'static str, Domain)> {
    use crate::physics::geometry::Configuration;
    vec![
        (
            "hex 2L1S",
            Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0)),
        ),
        (
            "hex 1L2S",
            Domain::hex_cell(&HexCell::paper(Configuration::OneLargeTwoSmall, 3.0)),
        ),
        ("monodisperse", Domain::monodisperse_cell(3.0, 1.0)),
        ("annulus", Domain::annular_sector(0.5, 2.0, PI / 6.0)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::geometry::Configuration;

    #[test]
    fn hex_cell_areas_match_spec_table() {
        for (conf, af) in [
            (Configuration::TwoLargeOneSmall, 1.3595),
            (Configuration::OneLargeTwoSmall, 1.5559),
        ] {
            let cell = HexCell::paper(conf, 3.0);
            let dom = Domain::hex_cell(&cell);
            dom.validate().unwrap();
            assert!((dom.fluid_area() - cell.fluid_area()).abs() < 1e-13);
            assert!((dom.fluid_area() - af).abs() < 1e-4);
        }
    }

    #[test]
    fn mirror_offsets_are_zero_through_the_origin() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let offsets: Vec<f64> = dom
            .sides
            .iter()
            .filter_map(|s| match s.kind {
                SideKind::Mirror { offset, .. } => Some(offset),
                _ => None,
            })
            .collect();
        // CD and EA pass through O1; AB lies at |O1A| = d√3/2.
        assert_eq!(offsets[0], 0.0);
        assert!((offsets[1] - 1.5 * 3f64.sqrt()).abs() < 1e-14);
        assert_eq!(offsets[2], 0.0);
    }

    #[test]
    fn other_domains_close_and_have_exact_areas() {
        let m = Domain::monodisperse_cell(3.0, 1.0);
        m.validate().unwrap();
        let tri = 3.0 * 3.0 * 3f64.sqrt() / 8.0 / 3.0;
        assert!((m.cell_area - tri).abs() < 1e-14);
        assert!((m.fluid_area() - (tri - PI / 12.0)).abs() < 1e-13);
        let s = Domain::annular_sector(0.5, 2.0, PI / 6.0);
        s.validate().unwrap();
        assert!((s.fluid_area() - (PI / 12.0) * (4.0 - 0.25)).abs() < 1e-13);
    }

    /// A chain through points of the circle of `radius` about `centre` at equal angle
    /// steps from `from` to `to`, with `n` pieces (midpoints at the mid-angles).
    fn circle_chain(centre: Point, radius: f64, from: f64, to: f64, n: usize) -> Chain {
        let points = (0..=2 * n)
            .map(|i| {
                let t = from + (to - from) * i as f64 / (2 * n) as f64;
                [centre[0] + radius * t.cos(), centre[1] + radius * t.sin()]
            })
            .collect();
        Chain::new(points).unwrap()
    }

    #[test]
    fn gauss8_is_exact_to_degree_15() {
        for p in 0..=15 {
            let sum: f64 = GAUSS8.iter().map(|&(x, w)| w * x.powi(p)).sum();
            assert!((sum - 1.0 / (p + 1) as f64).abs() < 1e-15, "degree {p}: {sum}");
        }
        let w: f64 = GAUSS8.iter().map(|g| g.1).sum();
        assert!((w - 1.0).abs() < 1e-15);
    }

    #[test]
    fn chain_on_a_circle_reproduces_the_arc() {
        let (centre, r, from, to) = ([0.3, -0.2], 1.3, 2.0, 0.4);
        let arc = Curve::Arc {
            centre,
            radius: r,
            from,
            to,
        };
        for (n, tol) in [(8, 1e-4), (40, 1e-6)] {
            let chain = Curve::Chain(circle_chain(centre, r, from, to, n));
            // The P2 interpolant of a circle is off it by O(θ⁴ r), θ the angle of a piece.
            let (el, ea) = ((chain.length() - arc.length()).abs(), 0.0f64);
            let mut ep = ea;
            let mut eproj = 0.0f64;
            for i in 0..=200 {
                let s = i as f64 / 200.0;
                let (p, q) = (chain.point(s), arc.point(s));
                ep = ep.max((p[0] - q[0]).hypot(p[1] - q[1]));
                // Project points off the circle, inside and outside: the arc's projection.
                for dr in [-0.2, 0.15] {
                    let t = from + s * (to - from);
                    let x = [centre[0] + (r + dr) * t.cos(), centre[1] + (r + dr) * t.sin()];
                    let (sc, pc) = chain.project(x);
                    let (sa, pa) = arc.project(x);
                    eproj = eproj.max((sc - sa).abs()).max((pc[0] - pa[0]).hypot(pc[1] - pa[1]));
                }
            }
            eprintln!("chain of {n} pieces on a circle: length error {el:.2e}, point {ep:.2e}, projection {eproj:.2e}");
            assert!(el < tol * r && ep < tol && eproj < tol, "n = {n}");
            // The ends exactly, and beyond the ends the projection clamps.
            assert_eq!(chain.start(), circle_chain(centre, r, from, to, n).points()[0]);
            assert_eq!(
                chain.end(),
                *circle_chain(centre, r, from, to, n).points().last().unwrap()
            );
            let beyond = [centre[0] + 2.0 * r * 2.5f64.cos(), centre[1] + 2.0 * r * 2.5f64.sin()];
            assert_eq!(chain.project(beyond).0, 0.0);
        }
    }

    #[test]
    fn chain_parameter_is_arc_length_and_project_inverts_point() {
        // A wiggly chain with uneven pieces.
        let points: Vec<Point> = (0..=14)
            .map(|i| {
                let x = (i as f64 / 14.0).powf(1.3) * 2.0;
                [x, 0.3 * (3.0 * x).sin() + 0.05 * (i % 2) as f64]
            })
            .collect();
        let chain = Chain::new(points).unwrap();
        // Arc length by a fine polyline, piece by piece.
        let m = 4000;
        let mut fine = vec![0.0];
        let mut prev = chain.piece_point(0, 0.0);
        for k in 0..chain.n_pieces() {
            for j in 1..=m {
                let x = chain.piece_point(k, j as f64 / m as f64);
                fine.push(fine[fine.len() - 1] + (x[0] - prev[0]).hypot(x[1] - prev[1]));
                prev = x;
            }
        }
        let total = fine[fine.len() - 1];
        assert!(
            (total - chain.length()).abs() < 1e-6 * total,
            "{total} vs {}",
            chain.length()
        );
        for k in 0..chain.n_pieces() {
            for j in [0, 1, 250, 1000, 3999] {
                let s = fine[k * m + j] / total;
                let x = chain.point(s);
                let y = chain.piece_point(k, j as f64 / m as f64);
                assert!((x[0] - y[0]).hypot(x[1] - y[1]) < 1e-6, "piece {k}, j {j}");
                let (ks, us) = chain.locate(s);
                assert!((chain.parameter(ks, us) - s).abs() < 1e-14);
                // Projecting a point of the chain gives it back.
                let (sp, xp) = chain.project(x);
                assert!(
                    (sp - s).abs() < 1e-12 && (xp[0] - x[0]).hypot(xp[1] - x[1]) < 1e-12,
                    "{sp} vs {s}"
                );
            }
        }
        // Restricted projection stays in its range.
        let (s, _) = chain.project_between(chain.point(0.9), 0.2, 0.5);
        assert!((0.2..=0.5).contains(&s));
        assert!(Chain::new(vec![[0.0, 0.0], [1.0, 0.0]]).is_err());
        assert!(Chain::new(vec![[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]).is_err());
        assert!(Chain::new(vec![[0.0, 0.0], [f64::NAN, 0.0], [1.0, 0.0]]).is_err());
    }

    #[test]
    fn fluid_area_with_chains() {
        // The annular sector with both arcs as chains: the area converges at O(θ⁴) to the exact one.
        let (r_in, r_out, angle) = (0.5, 2.0, PI / 6.0);
        let exact = Domain::annular_sector(r_in, r_out, angle);
        for (n, tol) in [(4, 1e-5), (16, 5e-8)] {
            let mut dom = exact.clone();
            dom.sides[1].curve = Curve::Chain(circle_chain([0.0, 0.0], r_out, 0.0, angle, n));
            dom.sides[3].curve = Curve::Chain(circle_chain([0.0, 0.0], r_in, angle, 0.0, n));
            dom.validate().unwrap();
            let err = (dom.fluid_area() - exact.fluid_area()).abs();
            eprintln!("annular sector with chains of {n} pieces: area error {err:.2e}");
            assert!(err < tol, "{err}");
        }
        // A parabolic side is exact: the triangle (0,0), (1,0), (0,1) with its hypotenuse
        // bulged outwards by a parabola through a midpoint moved by δ along the normal.
        let delta = 0.1;
        let mid = [0.5 + delta / 2f64.sqrt(), 0.5 + delta / 2f64.sqrt()];
        let line = |from: Point, to: Point| Side {
            curve: Curve::Line { from, to },
            kind: SideKind::Free,
        };
        let dom = Domain {
            sides: vec![
                line([0.0, 0.0], [1.0, 0.0]),
                Side {
                    curve: Curve::chain(vec![[1.0, 0.0], mid, [0.0, 1.0]]).unwrap(),
                    kind: SideKind::Free,
                },
                line([0.0, 1.0], [0.0, 0.0]),
            ],
            bubbles: vec![],
            cell_area: 0.0,
        };
        // Parabolic segment: 2/3 · chord · (height of the parabola's vertex = δ).
        let expected = 0.5 + 2.0 / 3.0 * 2f64.sqrt() * delta;
        assert!(
            (dom.fluid_area() - expected).abs() < 1e-15,
            "{}",
            dom.fluid_area() - expected
        );
    }
}
