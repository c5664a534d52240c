//! Meshing a doubly periodic parallelogram cell with circular holes (a 2-D foam's
//! bubbles) into six-node triangles: a mesh of the torus.
//!
//! # What is meshed
//!
//! The foam is a lattice `{i L1 + j L2}` of copies of one cell, the parallelogram spanned
//! by L1 and L2 ([`Lattice`]); the bubbles are discs of given centres and radii, anywhere
//! in the plane, repeated over the lattice. The fluid is the plane minus the discs, and
//! since it is periodic it is a domain on the torus `ℝ² / lattice`. A mesh of the torus
//! has one index per node; the triangle that uses a node near one side of the cell and a
//! node near the opposite side needs one of them moved by a lattice vector. So every
//! triangle stores, per node slot, an integer shift (i, j): its nodes lie at
//!
//! ```text
//! x_k = nodes[tri[k]] + i_k L1 + j_k L2        (the element's unwrapped frame),
//! ```
//!
//! and all element computations (maps, Jacobians, quadrature) use these positions. The node
//! coordinates themselves are reduced to the half-open fundamental cell.
//!
//! # The method: periodic Delaunay refinement by image replication
//!
//! 1. **Points.** Each bubble circle gets `n = max(24, ⌈2πr / h⌉)` equally spaced points
//!    (so that an arc piece turns by at most 15°, as in [`mesh_domain`](super::mesher::mesh_domain));
//!    the fluid gets a sheared triangular lattice of points of spacing about `h_max` that is
//!    itself periodic (`n1` points along L1 per row, an even number `n2` of rows along L2, odd
//!    rows offset by half a spacing), minus the points within `r + 0.7·chord` of a bubble.
//! 2. **Images.** Every point is inserted into one spade constrained Delaunay triangulation
//!    together with its 8 images `p + i L1 + j L2`, `i, j ∈ {−1, 0, 1}`; each chord between
//!    consecutive points of a bubble is a constraint edge in every image where both of its
//!    ends exist. Around the central cell this is the Delaunay triangulation of the infinite
//!    periodic point set (the circumcircles of its triangles are far smaller than the margin
//!    of one cell, which `h_max ≤ height/3` guarantees). A bubble's diameter must be below
//!    the cell's smaller height: then every image of a bubble that meets the fundamental
//!    cell lies within one cell of it, inside the 3 × 3 block, with all its chords; the
//!    chords missing at the rim of the block (one end beyond it) are a cell away from the
//!    triangles kept.
//! 3. **One triangle per class.** A face with vertices `(p_a + s_a L)` is kept in the image
//!    whose centroid lies in the half-open fundamental cell. The test is done in integers so
//!    that exactly one image of every class passes: with `S` the sum of the reduced lattice
//!    coordinates of the three points (summed in the order of their indices, so the same in
//!    every image) and `T = s_a + s_b + s_c`, the image is kept iff `T + ⌊S⌋ ∈ {0, 1, 2}²`.
//! 4. **Bubble interiors** are the faces whose three vertices lie on the same image of the
//!    same bubble (three points of a circle span a triangle inside its chord polygon, and no
//!    point is ever placed inside a disc); they are dropped.
//! 5. **Refinement** (Ruppert's algorithm on the torus). A kept triangle is *bad* when its
//!    smallest angle is below `min_angle_deg` or its longest edge is above `1.3 h(centroid)`;
//!    a chord is to be split when it is longer than `1.3 h(midpoint)` or the opposite vertex
//!    of its fluid triangle lies inside its diametral circle. A bad triangle proposes its
//!    circumcentre (angle) or centroid (size only); a proposal inside a disc, or inside the
//!    diametral circle of a chord, splits that chord instead (a circumcentre always; a
//!    centroid only when the chord is itself too long, as the planar mesher does). A split
//!    puts a new point on the circle at the mid-angle. Proposals closer than `0.3 R` (R the
//!    circumradius of the triangle) to an accepted one of the same round are dropped (a
//!    bucket grid finds them, through their 3 × 3 images). The triangulation is rebuilt from
//!    the point set after each round, so the result depends only on the points — never on
//!    insertion history — and is deterministic.
//! 6. **P2 nodes.** One midpoint node per edge of the torus (an edge is the pair of its end
//!    indices with their relative shift); on a bubble chord it is the point of the circle at
//!    the mid-angle, so the elements along bubbles are isoparametric, elsewhere it is
//!    straight. Its shift in every triangle follows from the shift in the first triangle
//!    that met the edge and the difference of frames, in integers.
//! 7. **Checks.** [`PeriodicMesh::validate`]: indices, orientation and Jacobians; every edge of
//!    the torus in exactly two triangles, bubble edges in one; the same midpoint node and
//!    unwrapped position for both uses of an edge.
//!
//! # Ties
//!
//! The images of a point are computed in floating point, `p + i L1 + j L2`, so they are
//! translates of each other only up to rounding. Where four points are (nearly) cocircular
//! the Delaunay choice of diagonal can then differ between two images of the same place,
//! and the one-image-per-class rule of step 3 would keep triangles that do not fit together
//! (an edge of the torus in one triangle or three). Regular point patterns are full of such
//! ties (the initial lattice, centroids of its triangles), so every interior point is moved
//! by a small deterministic offset (±8% of `h_max` for the initial points, ±2% of the
//! circumradius for refinement points, from a hash of the point's index): the incircle tests
//! of the images are then decided far above rounding, and the same way in every image. Points
//! on one circle are cocircular by construction, but only the bubble's own (dropped) interior
//! faces depend on how those ties are broken, since the chords are constraints. The
//! validation of step 7 would report any remaining mismatch as an error, never a wrong mesh.
//!
//! The size field (a closure like [`SizeField`]) is evaluated at points reduced to the
//! fundamental cell, so it should be periodic; `min(h_max, h(x))` is used.
//!
//! Bubble boundary edges keep the bubble they lie on and the lattice shift of that bubble's
//! centre in their element's frame, so bubble areas and their rates are computed on a closed
//! curve around one image of the centre. The fluid is on the left of a boundary edge, as in
//! [`Mesh`](super::mesh::Mesh).

use super::basis::{ReferenceValues, edge_point, map_point};
use super::domain::{Curve, Point};
use super::mesher::{MeshError, MeshOptions, SizeField};
use super::quadrature;
use super::quality::triangle_angles;
use crate::geom::buckets::BucketGrid;
use crate::geom::lattice::Lattice;
use spade::handles::FixedVertexHandle;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::{BTreeSet, HashMap};
use std::f64::consts::PI;

/// A triangle is too big if its longest edge exceeds this times `h(centroid)`.
const SIZE_TOLERANCE: f64 = 1.3;
/// Fewest points on a bubble circle (pieces of at most 15°).
const MIN_ARC_POINTS: usize = 24;
/// Cap on refinement rounds.
const MAX_ROUNDS: usize = 400;
/// Offsets of the initial interior points, as a fraction of `h_max` (each component in ±this).
const GRID_JITTER: f64 = 0.08;
/// Offsets of refinement points, as a fraction of the circumradius of the triangle that asked.
const PROPOSAL_JITTER: f64 = 0.02;
/// The 3 × 3 images, in insertion order.
const IMAGES: [[i32; 2]; 9] = crate::geom::lattice::IMAGES_3X3;

/// A bubble of the periodic foam: a disc, repeated over the lattice.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeriodicBubble {
    /// Centre (anywhere; the mesh stores it reduced to the fundamental cell).
    pub centre: Point,
    /// Radius.
    pub radius: f64,
}

/// The boundary of a bubble to mesh, of any shape: a full circle, or a closed chain of
/// quadratic pieces (the P2 boundary of a moved mesh, [`PeriodicMesh::bubble_curves`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BubbleCurve {
    /// A point inside the bubble, in the frame of `curve` (its images are the bubble's).
    pub centre: Point,
    /// The closed curve, counter-clockwise around the bubble; the parameter `s ∈ [0, 1]` is
    /// uniform in arc length, `s = 0` and `s = 1` the same point.
    pub curve: Curve,
}

impl BubbleCurve {
    /// The circle of a disc.
    pub fn circle(b: &PeriodicBubble) -> Self {
        Self {
            centre: b.centre,
            curve: Curve::Arc {
                centre: b.centre,
                radius: b.radius,
                from: 0.0,
                to: 2.0 * PI,
            },
        }
    }

    /// The area it encloses (for a chain, of its quadratic pieces, exactly).
    pub fn area(&self) -> f64 {
        match &self.curve {
            Curve::Arc { radius, .. } => PI * radius * radius,
            Curve::Chain(c) => {
                let p = c.points();
                (0..c.n_pieces())
                    .map(|k| crate::fem::measures::quadratic_area_term(p[2 * k], p[2 * k + 1], p[2 * k + 2]))
                    .sum()
            }
            Curve::Line { .. } => 0.0,
        }
    }
}

/// A bubble as the mesher sees it: its curve moved so that its centre is in the cell.
#[derive(Debug, Clone)]
struct Shape {
    centre: Point,
    curve: Curve,
    /// The largest distance from the centre to the curve.
    reach: f64,
    /// For a circle, its radius (the exact tests); `None` for a chain.
    radius: Option<f64>,
    /// For a chain, its points (vertices and midpoints) as one closed polyline, for the
    /// winding-number test.
    polyline: Vec<Point>,
}

impl Shape {
    fn point(&self, s: f64) -> Point {
        self.curve.point(s.rem_euclid(1.0))
    }

    /// The parameter of the point of the curve nearest to `p` (a point near this image).
    fn nearest_parameter(&self, p: Point) -> f64 {
        match (&self.curve, self.radius) {
            (Curve::Chain(c), _) => c.project(p).0,
            _ => {
                let mut phi = (p[1] - self.centre[1]).atan2(p[0] - self.centre[0]);
                if phi < 0.0 {
                    phi += 2.0 * PI;
                }
                phi / (2.0 * PI)
            }
        }
    }

    /// Whether `p` (a point near this image) is inside the bubble.
    fn contains(&self, p: Point) -> bool {
        match self.radius {
            Some(r) => (p[0] - self.centre[0]).hypot(p[1] - self.centre[1]) < r,
            None => winding(&self.polyline, p) != 0,
        }
    }

    /// Distance from `p` (near this image, outside) to the curve.
    fn distance(&self, p: Point) -> f64 {
        match self.radius {
            Some(r) => (p[0] - self.centre[0]).hypot(p[1] - self.centre[1]) - r,
            None => {
                let q = self.point(self.nearest_parameter(p));
                (p[0] - q[0]).hypot(p[1] - q[1])
            }
        }
    }
}

/// The winding number of the closed polyline `poly` (first point repeated at the end) about `p`.
fn winding(poly: &[Point], p: Point) -> i32 {
    let mut w = 0;
    for e in poly.windows(2) {
        let (a, b) = (e[0], e[1]);
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1]);
        if a[1] <= p[1] {
            if b[1] > p[1] && cross > 0.0 {
                w += 1;
            }
        } else if b[1] <= p[1] && cross < 0.0 {
            w -= 1;
        }
    }
    w
}

/// An edge of the mesh on a bubble.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BubbleEdge {
    /// The end vertices, fluid on the left going from `nodes[0]` to `nodes[1]`, and the
    /// midpoint node `nodes[2]`.
    pub nodes: [usize; 3],
    /// The bubble.
    pub bubble: usize,
    /// The triangle the edge belongs to (its positions are in this triangle's frame).
    pub triangle: usize,
    /// Which edge of that triangle: 0 = (v0, v1), 1 = (v1, v2), 2 = (v2, v0).
    pub local_edge: usize,
    /// The bubble's centre in the triangle's frame is `centre + i L1 + j L2`.
    pub centre_shift: [i32; 2],
}

/// A six-node triangle mesh of a doubly periodic cell with circular holes (see the
/// [module documentation](self)).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeriodicMesh {
    /// The lattice of the cell.
    pub lattice: Lattice,
    /// Node coordinates, reduced to the fundamental cell: vertices first, then edge midpoints.
    pub nodes: Vec<Point>,
    /// Number of vertices (the P1 nodes); they are `nodes[..n_vertices]`.
    pub n_vertices: usize,
    /// Triangles `[v0, v1, v2, m01, m12, m20]`, counter-clockwise in their frame.
    pub triangles: Vec<[usize; 6]>,
    /// Per triangle and node slot, the lattice shift of the node in the triangle's frame.
    pub shifts: Vec<[[i32; 2]; 6]>,
    /// The edges on the bubbles.
    pub boundary_edges: Vec<BubbleEdge>,
    /// The bubbles, centres reduced to the fundamental cell.
    pub bubbles: Vec<PeriodicBubble>,
}

/// Counts of the P1 skeleton of a mesh of the torus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topology {
    /// Vertices.
    pub vertices: usize,
    /// Edges of the torus (each counted once).
    pub edges: usize,
    /// Triangles.
    pub faces: usize,
    /// Edges on bubbles.
    pub boundary_edges: usize,
}

impl Topology {
    /// `V − E + F`: `−k` for the torus with `k` holes.
    pub fn euler_characteristic(&self) -> i64 {
        self.vertices as i64 - self.edges as i64 + self.faces as i64
    }
}

/// An edge of the torus: its end vertices in increasing order and the shift of the second
/// relative to the first.
type EdgeKey = (usize, usize, [i32; 2]);

/// The key of the edge from `a` to `b` (vertex, shift), and whether the key reverses it.
fn edge_key(a: (usize, [i32; 2]), b: (usize, [i32; 2])) -> (EdgeKey, bool) {
    if a.0 <= b.0 {
        ((a.0, b.0, [b.1[0] - a.1[0], b.1[1] - a.1[1]]), false)
    } else {
        ((b.0, a.0, [a.1[0] - b.1[0], a.1[1] - b.1[1]]), true)
    }
}

fn sub(a: [i32; 2], b: [i32; 2]) -> [i32; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn add(a: [i32; 2], b: [i32; 2]) -> [i32; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

impl PeriodicMesh {
    /// Number of nodes (P2 unknowns per scalar field).
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Area of the cell, `|L1 × L2|`.
    pub fn cell_area(&self) -> f64 {
        self.lattice.area()
    }

    /// The six nodes of triangle `t` in its unwrapped frame.
    pub fn element_nodes(&self, t: usize) -> [Point; 6] {
        let (tri, sh) = (&self.triangles[t], &self.shifts[t]);
        std::array::from_fn(|k| self.lattice.shifted(self.nodes[tri[k]], sh[k]))
    }

    /// The nodes `[start, end, middle]` of a bubble edge in its triangle's frame.
    pub fn edge_nodes(&self, e: &BubbleEdge) -> [Point; 3] {
        let x = self.element_nodes(e.triangle);
        let l = e.local_edge;
        [x[l], x[(l + 1) % 3], x[3 + l]]
    }

    /// The centre of the bubble of edge `e` in its triangle's frame.
    pub fn edge_centre(&self, e: &BubbleEdge) -> Point {
        self.lattice.shifted(self.bubbles[e.bubble].centre, e.centre_shift)
    }

    /// The area of the fluid, `Σ ∫ det J` over the curved elements (exact for the P2 map).
    pub fn fluid_area(&self) -> f64 {
        let rv = ReferenceValues::new(&quadrature::triangle(2));
        (0..self.triangles.len())
            .map(|t| {
                let x = self.element_nodes(t);
                (0..rv.len()).map(|q| rv.point(&x, q).1).sum::<f64>()
            })
            .sum()
    }

    /// The area enclosed by the discrete (P2) boundary of bubble `b`, `½ ∮ (x − c)·n_B ds`.
    pub fn bubble_area(&self, b: usize) -> f64 {
        let rule = quadrature::interval(3);
        let mut a = 0.0;
        for e in self.boundary_edges.iter().filter(|e| e.bubble == b) {
            let (x, c) = (self.edge_nodes(e), self.edge_centre(e));
            for (s, w) in rule.points.iter().zip(&rule.weights) {
                let ep = edge_point(&x, s[0], *w);
                // n points out of the fluid, into the bubble: n_B = −n.
                a -= 0.5 * ep.ds * ((ep.x[0] - c[0]) * ep.normal[0] + (ep.x[1] - c[1]) * ep.normal[1]);
            }
        }
        a
    }

    /// The current boundary of every bubble as a closed chain of its quadratic edges
    /// (vertex, midpoint, vertex, …, back to the first vertex), counter-clockwise around the
    /// bubble, in the frame of the bubble's centre `bubbles[b].centre`; the centre given with
    /// it is the centroid of the enclosed area (so it stays inside a bubble that has moved
    /// and deformed with the fluid). What [`mesh_torus_curves`] takes to remesh.
    pub fn bubble_curves(&self) -> Result<Vec<BubbleCurve>, MeshError> {
        let mut out = Vec::with_capacity(self.bubbles.len());
        for b in 0..self.bubbles.len() {
            let broken = |what: &str| MeshError::InvalidMesh(format!("the edges of bubble {b} {what}"));
            let edges: Vec<&BubbleEdge> = self.boundary_edges.iter().filter(|e| e.bubble == b).collect();
            if edges.is_empty() {
                return Err(broken("are missing"));
            }
            let by_start: HashMap<usize, usize> = edges.iter().enumerate().map(|(i, e)| (e.nodes[0], i)).collect();
            if by_start.len() != edges.len() {
                return Err(broken("branch"));
            }
            // Start at the edge with the smallest start vertex: the same curve for the same mesh.
            let first = (0..edges.len()).min_by_key(|&i| edges[i].nodes[0]).unwrap_or(0);
            let mut points = Vec::with_capacity(2 * edges.len() + 1);
            let mut i = first;
            for _ in 0..edges.len() {
                let e = edges[i];
                let back = self.lattice.shift(e.centre_shift);
                let [a, z, m] = self.edge_nodes(e).map(|p| [p[0] - back[0], p[1] - back[1]]);
                if points.is_empty() {
                    points.push(a);
                }
                points.push(m);
                points.push(z);
                i = *by_start.get(&e.nodes[1]).ok_or_else(|| broken("do not close"))?;
            }
            if i != first {
                return Err(broken("form more than one loop"));
            }
            // The fluid is on the left of the edges, so they run clockwise around the bubble.
            points.reverse();
            let curve = Curve::chain(points).map_err(|e| broken(&e))?;
            let Curve::Chain(chain) = &curve else { unreachable!() };
            let centre = chain_centroid(chain).ok_or_else(|| broken("enclose no area"))?;
            out.push(BubbleCurve { centre, curve });
        }
        Ok(out)
    }

    /// The smallest interior angle (degrees) of the straight-sided (vertex) triangles.
    pub fn min_angle_deg(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let x = self.element_nodes(t);
                let a = triangle_angles([x[0], x[1], x[2]]);
                a[0].min(a[1]).min(a[2])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The mesh with every node and bubble moved by `d` (and reduced back into the cell):
    /// the same triangulation, the shifts adjusted so that every element's frame is the old
    /// one moved by `d`.
    pub fn translated(&self, d: Point) -> PeriodicMesh {
        let mut out = self.clone();
        let moved: Vec<(Point, [i32; 2])> = self
            .nodes
            .iter()
            .map(|p| self.lattice.reduce([p[0] + d[0], p[1] + d[1]]))
            .collect();
        out.nodes = moved.iter().map(|m| m.0).collect();
        for (tri, sh) in out.triangles.iter().zip(out.shifts.iter_mut()) {
            for k in 0..6 {
                sh[k] = add(sh[k], moved[tri[k]].1);
            }
        }
        let centres: Vec<(Point, [i32; 2])> = self
            .bubbles
            .iter()
            .map(|b| self.lattice.reduce([b.centre[0] + d[0], b.centre[1] + d[1]]))
            .collect();
        for (b, c) in out.bubbles.iter_mut().zip(&centres) {
            b.centre = c.0;
        }
        for e in &mut out.boundary_edges {
            e.centre_shift = add(e.centre_shift, centres[e.bubble].1);
        }
        out
    }

    /// Counts of vertices, edges of the torus and faces.
    pub fn topology(&self) -> Topology {
        let mut edges = BTreeSet::new();
        for (tri, sh) in self.triangles.iter().zip(&self.shifts) {
            for k in 0..3 {
                let l = (k + 1) % 3;
                edges.insert(edge_key((tri[k], sh[k]), (tri[l], sh[l])).0);
            }
        }
        Topology {
            vertices: self.n_vertices,
            edges: edges.len(),
            faces: self.triangles.len(),
            boundary_edges: self.boundary_edges.len(),
        }
    }

    /// Check the mesh is a consistent mesh of the torus (see the module docs, step 7).
    pub fn validate(&self) -> Result<(), String> {
        let n = self.nodes.len();
        if self.shifts.len() != self.triangles.len() {
            return Err(format!(
                "{} shift rows for {} triangles",
                self.shifts.len(),
                self.triangles.len()
            ));
        }
        // Each edge of the torus: (uses, midpoint node, unwrapped midpoint relative to its first end).
        let mut uses: HashMap<EdgeKey, (usize, usize, Point)> = HashMap::new();
        let corners: [[f64; 2]; 7] = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [0.5, 0.5],
            [0.0, 0.5],
            [1.0 / 3.0, 1.0 / 3.0],
        ];
        for (t, tri) in self.triangles.iter().enumerate() {
            super::mesh::check_triangle_nodes(t, tri, n, self.n_vertices)?;
            let x = self.element_nodes(t);
            for xi in corners {
                let det = map_point(&x, xi).det;
                if det.is_nan() || det <= 0.0 {
                    return Err(format!("triangle {t} has det J = {det:e} at {xi:?}"));
                }
            }
            for k in 0..3 {
                let l = (k + 1) % 3;
                let (key, flipped) = edge_key((tri[k], self.shifts[t][k]), (tri[l], self.shifts[t][l]));
                if key.0 == key.1 && key.2 == [0, 0] {
                    return Err(format!("triangle {t} has a degenerate edge"));
                }
                let start = if flipped { x[l] } else { x[k] };
                let rel = [x[3 + k][0] - start[0], x[3 + k][1] - start[1]];
                let entry = uses.entry(key).or_insert((0, tri[3 + k], rel));
                entry.0 += 1;
                let scale = (x[k][0] - x[l][0]).hypot(x[k][1] - x[l][1]);
                if entry.1 != tri[3 + k] || (entry.2[0] - rel[0]).hypot(entry.2[1] - rel[1]) > 1e-9 * scale {
                    return Err(format!("edge {key:?} has two different midpoints"));
                }
            }
        }
        let mut boundary = BTreeSet::new();
        for (i, e) in self.boundary_edges.iter().enumerate() {
            if e.triangle >= self.triangles.len() || e.local_edge > 2 || e.bubble >= self.bubbles.len() {
                return Err(format!("boundary edge {i} has an index out of range"));
            }
            let (tri, sh) = (&self.triangles[e.triangle], &self.shifts[e.triangle]);
            let (k, l) = (e.local_edge, (e.local_edge + 1) % 3);
            if [tri[k], tri[l], tri[3 + k]] != e.nodes {
                return Err(format!("boundary edge {i} does not match its triangle"));
            }
            boundary.insert(edge_key((tri[k], sh[k]), (tri[l], sh[l])).0);
        }
        if boundary.len() != self.boundary_edges.len() {
            return Err("a bubble edge is listed twice".into());
        }
        for (key, (count, _, _)) in &uses {
            let expected = if boundary.contains(key) { 1 } else { 2 };
            if *count != expected {
                return Err(format!(
                    "edge {key:?} of the torus is in {count} triangles, expected {expected}"
                ));
            }
        }
        Ok(())
    }
}

/// The centroid of the area enclosed by a closed counter-clockwise chain:
/// `(∮ x²/2 dy, −∮ y²/2 dx) / A` with Gauss–Legendre rules exact for the quadratic pieces.
fn chain_centroid(chain: &super::domain::Chain) -> Option<Point> {
    let rule = quadrature::interval(5);
    let (mut a, mut mx, mut my) = (0.0, 0.0, 0.0);
    for k in 0..chain.n_pieces() {
        for (u, w) in rule.points.iter().zip(&rule.weights) {
            let x = chain.piece_point(k, u[0]);
            let d = chain.piece_derivative(k, u[0]);
            a += w * 0.5 * (x[0] * d[1] - x[1] * d[0]);
            mx += w * 0.5 * x[0] * x[0] * d[1];
            my -= w * 0.5 * x[1] * x[1] * d[0];
        }
    }
    (a > 0.0).then(|| [mx / a, my / a])
}

/// Where a refinement round stands: the torus points and the kept triangles.
struct Round {
    /// Reduced positions of the torus points: bubble points first (bubble by bubble, in
    /// angle order), then interior points.
    pos: Vec<Point>,
    /// Lattice coordinates of `pos`.
    lat: Vec<[f64; 2]>,
    /// For a bubble point: (bubble, angle, shift o with `c_b + r e(θ) = pos + o L`).
    arc: Vec<Option<(usize, f64, [i32; 2])>>,
    /// Index of the first point of each bubble.
    arc_start: Vec<usize>,
    /// Kept fluid triangles: (torus index, shift) of the vertices, counter-clockwise.
    triangles: Vec<[(usize, [i32; 2]); 3]>,
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// The target size `min(h_max, size(x))` at a reduced point, with the value checked.
fn size_at(lattice: &Lattice, h_max: f64, size: Option<SizeField>, p: Point) -> Result<f64, MeshError> {
    match size {
        None => Ok(h_max),
        Some(f) => {
            let q = lattice.reduce(p).0;
            let h = f(q);
            if h.is_nan() || h <= 0.0 {
                Err(MeshError::InvalidSizeField { at: q, value: h })
            } else {
                Ok(h.min(h_max))
            }
        }
    }
}

/// Check the lattice and the options.
fn check_cell(lattice: &Lattice, options: &MeshOptions) -> Result<(), MeshError> {
    options.validate()?;
    Lattice::new(lattice.l1, lattice.l2).map_err(MeshError::InvalidDomain)?;
    let height = lattice.min_height();
    if options.h_max > height / 3.0 {
        return Err(MeshError::InvalidOption {
            field: "h_max",
            value: options.h_max.to_string(),
            allowed: "at most a third of the smaller height of the cell (the image replication needs a margin)",
        });
    }
    Ok(())
}

/// Check the discs; the shapes of their circles, reduced to the cell.
fn check_discs(lattice: &Lattice, bubbles: &[PeriodicBubble]) -> Result<Vec<Shape>, MeshError> {
    let height = lattice.min_height();
    let mut out = Vec::with_capacity(bubbles.len());
    for (i, b) in bubbles.iter().enumerate() {
        if !(b.centre[0].is_finite() && b.centre[1].is_finite()) {
            return Err(MeshError::InvalidDomain(format!(
                "bubbles[{i}].centre = {:?}: allowed is a finite point",
                b.centre
            )));
        }
        if !(b.radius.is_finite() && b.radius > 0.0) {
            return Err(MeshError::InvalidDomain(format!(
                "bubbles[{i}].radius = {}: allowed is a finite length > 0",
                b.radius
            )));
        }
        if 2.0 * b.radius >= lattice.shortest() {
            return Err(MeshError::InvalidDomain(format!(
                "bubbles[{i}].radius = {}: allowed is less than half the shortest lattice vector ({}), \
                 or the bubble overlaps its own image",
                b.radius,
                lattice.shortest()
            )));
        }
        if 2.0 * b.radius >= height {
            return Err(MeshError::InvalidDomain(format!(
                "bubbles[{i}].radius = {}: allowed is less than half the smaller height of the cell ({height})",
                b.radius
            )));
        }
        let centre = lattice.reduce(b.centre).0;
        out.push(Shape {
            centre,
            curve: Curve::Arc {
                centre,
                radius: b.radius,
                from: 0.0,
                to: 2.0 * PI,
            },
            reach: b.radius,
            radius: Some(b.radius),
            polyline: Vec::new(),
        });
    }
    for i in 0..out.len() {
        for j in i + 1..out.len() {
            let d = [out[j].centre[0] - out[i].centre[0], out[j].centre[1] - out[i].centre[1]];
            let (e, _) = lattice.nearest_image(d);
            let dist = e[0].hypot(e[1]);
            let (ri, rj) = (out[i].reach, out[j].reach);
            if dist <= ri + rj {
                return Err(MeshError::InvalidDomain(format!(
                    "bubbles[{i}] and bubbles[{j}] overlap: their centres are {dist} apart (nearest images), \
                     allowed is more than the sum of their radii {}",
                    ri + rj
                )));
            }
        }
    }
    Ok(out)
}

/// Check general bubble curves; their shapes, each moved by the lattice vector that brings
/// its centre into the cell. (Overlaps of curves are found by the triangulation: a chord
/// that crosses another bubble's boundary is an error.)
fn check_curves(lattice: &Lattice, bubbles: &[BubbleCurve]) -> Result<Vec<Shape>, MeshError> {
    let height = lattice.min_height();
    let mut out = Vec::with_capacity(bubbles.len());
    for (i, b) in bubbles.iter().enumerate() {
        let bad = |what: String| Err(MeshError::InvalidDomain(format!("bubbles[{i}]: {what}")));
        if !(b.centre[0].is_finite() && b.centre[1].is_finite()) {
            return bad(format!("centre = {:?}: allowed is a finite point", b.centre));
        }
        let centre = lattice.reduce(b.centre).0;
        let d = [centre[0] - b.centre[0], centre[1] - b.centre[1]];
        let (curve, radius, polyline) = match &b.curve {
            Curve::Arc { radius, from, to, .. } => {
                if !(radius.is_finite() && *radius > 0.0 && ((to - from).abs() - 2.0 * PI).abs() < 1e-12) {
                    return bad(format!(
                        "a circle of radius {radius} from {from} to {to}: allowed is a full circle of finite radius > 0"
                    ));
                }
                (
                    Curve::Arc {
                        centre,
                        radius: *radius,
                        from: 0.0,
                        to: 2.0 * PI,
                    },
                    Some(*radius),
                    Vec::new(),
                )
            }
            Curve::Chain(c) => {
                let p = c.points();
                let (first, last) = (p[0], p[p.len() - 1]);
                if (first[0] - last[0]).hypot(first[1] - last[1]) > 1e-12 * c.length() {
                    return bad(format!(
                        "the chain ends at {last:?}, not at its start {first:?}: allowed is a closed curve"
                    ));
                }
                let moved: Vec<Point> = p.iter().map(|q| [q[0] + d[0], q[1] + d[1]]).collect();
                let chain =
                    Curve::chain(moved.clone()).map_err(|e| MeshError::InvalidDomain(format!("bubbles[{i}]: {e}")))?;
                (chain, None, moved)
            }
            Curve::Line { .. } => return bad("a line: allowed is a closed curve".into()),
        };
        let shape = Shape {
            centre,
            reach: 0.0,
            curve,
            radius,
            polyline,
        };
        let reach = match radius {
            Some(r) => r,
            None => shape
                .polyline
                .iter()
                .map(|q| (q[0] - centre[0]).hypot(q[1] - centre[1]))
                .fold(0.0, f64::max),
        };
        if radius.is_none() {
            let area = BubbleCurve {
                centre,
                curve: shape.curve.clone(),
            }
            .area();
            if area.is_nan() || area <= 0.0 {
                return bad(format!(
                    "the curve encloses the area {area}: allowed is a counter-clockwise curve around the bubble"
                ));
            }
            if !shape.contains(centre) {
                return bad(format!("the centre {:?} is not inside the curve", b.centre));
            }
        }
        if 2.0 * reach >= lattice.shortest() || 2.0 * reach >= height {
            return bad(format!(
                "reaches {reach} from its centre: allowed is less than half the shortest lattice vector ({}) \
                 and half the smaller height of the cell ({height})",
                lattice.shortest()
            ));
        }
        out.push(Shape { reach, ..shape });
    }
    Ok(out)
}

/// Mesh the periodic cell of `lattice` with holes `bubbles` (see the [module documentation](self)).
///
/// `options` are those of the planar mesher (`h_max`, `min_angle_deg`, `max_vertices`, the
/// budget of torus vertices); `size`, if given, is the target edge length `h(x)`, evaluated
/// at points of the fundamental cell and capped by `h_max`. Bad input (non-finite numbers,
/// a degenerate lattice, a bubble too large for the cell, overlapping bubbles) is an error
/// naming the value. The result has passed [`PeriodicMesh::validate`].
pub fn mesh_torus(
    lattice: &Lattice,
    bubbles: &[PeriodicBubble],
    options: &MeshOptions,
    size: Option<SizeField>,
) -> Result<PeriodicMesh, MeshError> {
    check_cell(lattice, options)?;
    let shapes = check_discs(lattice, bubbles)?;
    mesh_shapes(lattice, shapes, options, size)
}

/// Mesh the periodic cell of `lattice` with bubbles of any shape (closed curves, see
/// [`BubbleCurve`]): [`mesh_torus`] with the circles replaced by the given curves. The
/// points on a curve are placed at equal steps of `∫ ds/h` and refined by splitting at the
/// middle of the parameter, so every boundary node of the mesh lies on the given curve; the
/// mesh's bubble `b` has the centre `bubbles[b].centre` (reduced to the cell) and, as its
/// radius, that of the disc of the curve's area.
pub fn mesh_torus_curves(
    lattice: &Lattice,
    bubbles: &[BubbleCurve],
    options: &MeshOptions,
    size: Option<SizeField>,
) -> Result<PeriodicMesh, MeshError> {
    check_cell(lattice, options)?;
    let shapes = check_curves(lattice, bubbles)?;
    mesh_shapes(lattice, shapes, options, size)
}

/// The parameters of `n` points on `shape` at equal steps of `∫ ds/h`, from samples of the
/// size at `m` points: `n = max(MIN_ARC_POINTS, ⌈∮ ds/h⌉)`.
fn curve_parameters(shape: &Shape, sz: &dyn Fn(Point) -> Result<f64, MeshError>) -> Result<Vec<f64>, MeshError> {
    let m = match &shape.curve {
        Curve::Chain(c) => (4 * c.n_pieces()).max(64),
        _ => 64,
    };
    let length = shape.curve.length();
    let mut cumulative = Vec::with_capacity(m + 1);
    cumulative.push(0.0);
    for k in 0..m {
        let s = (k as f64 + 0.5) / m as f64;
        cumulative.push(cumulative[k] + length / m as f64 / sz(shape.point(s))?);
    }
    let total = cumulative[m];
    let n = (total.ceil() as usize).max(MIN_ARC_POINTS);
    let mut out = Vec::with_capacity(n);
    let mut k = 0;
    for j in 0..n {
        let target = total * j as f64 / n as f64;
        while k + 1 < m && cumulative[k + 1] <= target {
            k += 1;
        }
        let frac = ((target - cumulative[k]) / (cumulative[k + 1] - cumulative[k])).clamp(0.0, 1.0);
        out.push((k as f64 + frac) / m as f64);
    }
    Ok(out)
}

/// The length of the chords of `shape` when it has `n` points (for the clearance of the
/// initial interior points).
fn chord_length(shape: &Shape, n: usize) -> f64 {
    match shape.radius {
        Some(r) => 2.0 * r * (PI / n as f64).sin(),
        None => shape.curve.length() / n as f64,
    }
}

/// [`mesh_torus`] and [`mesh_torus_curves`] after their checks.
fn mesh_shapes(
    lattice: &Lattice,
    bubbles: Vec<Shape>,
    options: &MeshOptions,
    size: Option<SizeField>,
) -> Result<PeriodicMesh, MeshError> {
    let h_max = options.h_max;
    let sz = |p: Point| size_at(lattice, h_max, size, p);
    // (1) Points on the curves and a periodic sheared lattice of interior points.
    let mut angles: Vec<Vec<f64>> = Vec::with_capacity(bubbles.len());
    for b in &bubbles {
        let params = curve_parameters(b, &sz)?;
        if params.len() > options.max_vertices {
            return Err(MeshError::BudgetExceeded {
                stage: "boundary discretisation",
                max_vertices: options.max_vertices,
                reached: params.len(),
            });
        }
        angles.push(params);
    }
    let len1 = lattice.l1[0].hypot(lattice.l1[1]);
    let row_gap = lattice.area() / len1;
    let n1 = (len1 / h_max).ceil().max(1.0) as usize;
    let mut n2 = (row_gap / (0.5 * 3f64.sqrt() * h_max)).ceil().max(2.0) as usize;
    n2 += n2 % 2;
    if n1 * n2 > options.max_vertices {
        return Err(MeshError::BudgetExceeded {
            stage: "interior points",
            max_vertices: options.max_vertices,
            reached: n1 * n2,
        });
    }
    let mut interior: Vec<Point> = Vec::new();
    for j in 0..n2 {
        for i in 0..n1 {
            let s = (i as f64 + 0.5 * (j % 2) as f64) / n1 as f64;
            let (u, v) = jitter((j * n1 + i) as u64);
            let p = lattice.at([s, j as f64 / n2 as f64]);
            let p = [p[0] + GRID_JITTER * h_max * u, p[1] + GRID_JITTER * h_max * v];
            let clear = bubbles.iter().zip(&angles).all(|(b, a)| {
                let margin = 0.7 * chord_length(b, a.len()).max(0.5 * h_max);
                let (d, _) = lattice.nearest_image([p[0] - b.centre[0], p[1] - b.centre[1]]);
                if d[0].hypot(d[1]) >= b.reach + margin {
                    return true;
                }
                let q = [b.centre[0] + d[0], b.centre[1] + d[1]];
                !b.contains(q) && b.distance(q) >= margin
            });
            if clear {
                interior.push(lattice.reduce(p).0);
            }
        }
    }

    // (2)–(5) Triangulate, check, refine, until nothing is bad.
    let mut rounds = 0;
    loop {
        let round = triangulate(lattice, &bubbles, &angles, &interior)?;
        let mut splits: BTreeSet<(usize, usize)> = BTreeSet::new();
        // Proposals: (reduced point, exclusion radius).
        let mut proposals: Vec<(Point, f64)> = Vec::new();
        for tri in &round.triangles {
            let x: [Point; 3] = std::array::from_fn(|k| lattice.shifted(round.pos[tri[k].0], tri[k].1));
            // Chords of this triangle: split when too long or encroached by the third vertex.
            for k in 0..3 {
                let l = (k + 1) % 3;
                if let Some((b, chord)) = chord_of(&round, tri[k], tri[l])? {
                    let m = [0.5 * (x[k][0] + x[l][0]), 0.5 * (x[k][1] + x[l][1])];
                    let half = 0.5 * (x[k][0] - x[l][0]).hypot(x[k][1] - x[l][1]);
                    let o = x[(k + 2) % 3];
                    if 2.0 * half > SIZE_TOLERANCE * sz(m)? || (o[0] - m[0]).hypot(o[1] - m[1]) < half * (1.0 - 1e-9) {
                        splits.insert((b, chord));
                    }
                }
            }
            let ang = triangle_angles(x);
            let min_angle = ang[0].min(ang[1]).min(ang[2]);
            let c = [(x[0][0] + x[1][0] + x[2][0]) / 3.0, (x[0][1] + x[1][1] + x[2][1]) / 3.0];
            let longest = (0..3)
                .map(|k| {
                    let l = (k + 1) % 3;
                    (x[k][0] - x[l][0]).hypot(x[k][1] - x[l][1])
                })
                .fold(0.0, f64::max);
            let small_angle = min_angle < options.min_angle_deg;
            if !small_angle && longest <= SIZE_TOLERANCE * sz(c)? {
                continue;
            }
            let (cc, radius) = circumcentre(x);
            let p = if small_angle { cc } else { c };
            // A small deterministic offset keeps the point set free of exact cocircularities
            // (see the module docs on ties). The point tested is the one that would be
            // inserted: a point clear before its offset but blocked after it was proposed
            // again every round, and the refinement never ended.
            let (u, v) = jitter((1 << 40) + (interior.len() + proposals.len()) as u64);
            let q = [p[0] + PROPOSAL_JITTER * radius * u, p[1] + PROPOSAL_JITTER * radius * v];
            // A proposal inside a disc or a chord's diametral circle splits the chord instead.
            match blocking_chord(lattice, &bubbles, &angles, q) {
                Some((b, chord, inside)) => {
                    let (t0, t1) = chord_angles(&angles[b], chord);
                    let (e0, e1) = (bubbles[b].point(t0), bubbles[b].point(t1));
                    let half = 0.5 * (e0[0] - e1[0]).hypot(e0[1] - e1[1]);
                    let mid = bubbles[b].point(0.5 * (t0 + t1));
                    if small_angle || inside || 2.0 * half > SIZE_TOLERANCE * sz(mid)? {
                        splits.insert((b, chord));
                    }
                }
                None => proposals.push((lattice.reduce(q).0, 0.3 * radius)),
            }
        }
        let accepted = thin_out(lattice, &proposals);
        if splits.is_empty() && accepted.is_empty() {
            return finish(lattice, bubbles, &round);
        }
        rounds += 1;
        if rounds > MAX_ROUNDS {
            return Err(MeshError::RefinementIncomplete {
                rounds: MAX_ROUNDS,
                remaining: splits.len() + accepted.len(),
            });
        }
        // Apply the splits (highest chord first, so the indices of the others stay valid).
        for &(b, chord) in splits.iter().rev() {
            let (t0, t1) = chord_angles(&angles[b], chord);
            angles[b].insert(chord + 1, 0.5 * (t0 + t1));
        }
        // A proposal that a split circle now blocks is dropped (it is proposed again if needed).
        for p in accepted {
            if blocking_chord(lattice, &bubbles, &angles, p).is_none() {
                interior.push(p);
            }
        }
        let total = interior.len() + angles.iter().map(Vec::len).sum::<usize>();
        if total > options.max_vertices {
            return Err(MeshError::BudgetExceeded {
                stage: "refinement",
                max_vertices: options.max_vertices,
                reached: total,
            });
        }
    }
}

/// Two numbers in [−1, 1) from the integer `k` (splitmix64): the deterministic offsets.
fn jitter(k: u64) -> (f64, f64) {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let a = mix(k.wrapping_mul(2).wrapping_add(0x9e37_79b9_7f4a_7c15));
    let b = mix(k.wrapping_mul(2).wrapping_add(1).wrapping_add(0x9e37_79b9_7f4a_7c15));
    let unit = |z: u64| (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    (unit(a), unit(b))
}

/// The parameters `(s_k, s_{k+1})` of chord `k` of a bubble (the last one wraps past 1).
fn chord_angles(params: &[f64], k: usize) -> (f64, f64) {
    let n = params.len();
    let t1 = if k + 1 == n { params[0] + 1.0 } else { params[k + 1] };
    (params[k], t1)
}

/// The circumcentre and circumradius of a triangle.
fn circumcentre(x: [Point; 3]) -> (Point, f64) {
    let (b, c) = (
        [x[1][0] - x[0][0], x[1][1] - x[0][1]],
        [x[2][0] - x[0][0], x[2][1] - x[0][1]],
    );
    let d = 2.0 * (b[0] * c[1] - b[1] * c[0]);
    let (b2, c2) = (b[0] * b[0] + b[1] * b[1], c[0] * c[0] + c[1] * c[1]);
    let u = [(c[1] * b2 - b[1] * c2) / d, (b[0] * c2 - c[0] * b2) / d];
    ([x[0][0] + u[0], x[0][1] + u[1]], u[0].hypot(u[1]))
}

/// The chord (bubble, index) that a new point `p` would land inside of (its bubble, or its
/// diametral circle), with whether it is inside the bubble; `None` when `p` is clear.
fn blocking_chord(lattice: &Lattice, bubbles: &[Shape], params: &[Vec<f64>], p: Point) -> Option<(usize, usize, bool)> {
    for (b, (bub, ang)) in bubbles.iter().zip(params).enumerate() {
        let (d, _) = lattice.nearest_image([p[0] - bub.centre[0], p[1] - bub.centre[1]]);
        // Every chord's diametral circle lies within twice the reach of the centre.
        if d[0].hypot(d[1]) >= 2.0 * bub.reach {
            continue;
        }
        let q = [bub.centre[0] + d[0], bub.centre[1] + d[1]];
        let n = ang.len();
        let t = bub.nearest_parameter(q);
        // The chord whose parameter range holds t.
        let k = match ang.partition_point(|&s| s <= t) {
            0 => n - 1,
            i => i - 1,
        };
        if bub.contains(q) {
            return Some((b, k, true));
        }
        for kk in [(k + n - 1) % n, k, (k + 1) % n] {
            let (t0, t1) = chord_angles(ang, kk);
            let (e0, e1) = (bub.point(t0), bub.point(t1));
            let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
            let half = 0.5 * (e0[0] - e1[0]).hypot(e0[1] - e1[1]);
            if (q[0] - m[0]).hypot(q[1] - m[1]) < half {
                return Some((b, kk, false));
            }
        }
    }
    None
}

/// The proposals kept: each is dropped if an earlier kept one lies within the smaller of their
/// two radii (nearest images), found with a bucket grid over the cell.
fn thin_out(lattice: &Lattice, proposals: &[(Point, f64)]) -> Vec<Point> {
    if proposals.is_empty() {
        return Vec::new();
    }
    let rmax = proposals.iter().map(|p| p.1).fold(0.0, f64::max);
    let (lo, hi) = crate::geom::bbox(proposals.iter().map(|p| p.0));
    let cell = rmax
        .max(1e-12 * (hi[0] - lo[0]).max(hi[1] - lo[1]))
        .max(f64::MIN_POSITIVE);
    let nx = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, 4096);
    let ny = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, 4096);
    let cell = ((hi[0] - lo[0]) / nx as f64).max((hi[1] - lo[1]) / ny as f64).max(cell);
    let boxes: Vec<[f64; 4]> = proposals.iter().map(|p| [p.0[0], p.0[1], p.0[0], p.0[1]]).collect();
    let grid = BucketGrid::new(lo, cell, nx, ny, &boxes);
    let mut kept = vec![false; proposals.len()];
    let mut out = Vec::new();
    for (k, &(p, r)) in proposals.iter().enumerate() {
        let mut clear = true;
        for s in IMAGES {
            let q = lattice.shifted(p, s);
            if q[0] < lo[0] - cell || q[1] < lo[1] - cell || q[0] > hi[0] + cell || q[1] > hi[1] + cell {
                continue;
            }
            let (ci, cj) = grid.cell_of(q);
            for ring in 0..=1 {
                grid.ring(ci as i64, cj as i64, ring, |i, j| {
                    for &m in grid.items(i, j) {
                        let m = m as usize;
                        if m < k && kept[m] {
                            let (o, rm) = proposals[m];
                            if (o[0] - q[0]).hypot(o[1] - q[1]) < r.min(rm) {
                                clear = false;
                            }
                        }
                    }
                });
            }
        }
        if clear {
            kept[k] = true;
            out.push(p);
        }
    }
    out
}

/// If `a`–`b` is a chord of a bubble (both on the same image of one bubble), its
/// (bubble, chord index in angle order); an error if they are on one circle but not adjacent.
fn chord_of(round: &Round, a: (usize, [i32; 2]), b: (usize, [i32; 2])) -> Result<Option<(usize, usize)>, MeshError> {
    let (Some((ba, _, oa)), Some((bb, _, ob))) = (round.arc[a.0], round.arc[b.0]) else {
        return Ok(None);
    };
    if ba != bb || sub(a.1, oa) != sub(b.1, ob) {
        return Ok(None);
    }
    let start = round.arc_start[ba];
    let n = round.arc_start[ba + 1] - start;
    let (ka, kb) = (a.0 - start, b.0 - start);
    if (kb + 1) % n == ka {
        Ok(Some((ba, kb)))
    } else if (ka + 1) % n == kb {
        Ok(Some((ba, ka)))
    } else {
        Err(MeshError::Spade(format!(
            "points {ka} and {kb} of bubble {ba} are joined through the fluid (the cell is too small for h_max?)"
        )))
    }
}

/// Steps (2)–(4): the triangulation of the torus points with their images, one image of
/// each class of fluid triangles.
fn triangulate(
    lattice: &Lattice,
    bubbles: &[Shape],
    angles: &[Vec<f64>],
    interior: &[Point],
) -> Result<Round, MeshError> {
    let mut pos = Vec::new();
    let mut arc = Vec::new();
    let mut arc_start = Vec::with_capacity(bubbles.len() + 1);
    for (b, (bub, ang)) in bubbles.iter().zip(angles).enumerate() {
        arc_start.push(pos.len());
        for &t in ang {
            let q = bub.point(t);
            let (p, o) = lattice.reduce(q);
            if o[0].abs() > 1 || o[1].abs() > 1 {
                return Err(MeshError::InvalidDomain(format!(
                    "bubbles[{b}] reaches more than one cell beyond the fundamental cell (lattice too skewed)"
                )));
            }
            pos.push(p);
            arc.push(Some((b, t, o)));
        }
    }
    arc_start.push(pos.len());
    for &p in interior {
        pos.push(p);
        arc.push(None);
    }
    let lat: Vec<[f64; 2]> = pos.iter().map(|&p| lattice.coordinates(p)).collect();
    let np = pos.len();
    let mut cdt = Cdt::new();
    let mut handles: Vec<FixedVertexHandle> = Vec::with_capacity(9 * np);
    let mut owner: Vec<(usize, [i32; 2])> = Vec::with_capacity(9 * np);
    for s in IMAGES {
        for (i, &p) in pos.iter().enumerate() {
            let q = lattice.shifted(p, s);
            let h = cdt
                .insert(Point2::new(q[0], q[1]))
                .map_err(|e| MeshError::Spade(format!("cannot insert point {q:?}: {e}")))?;
            if h.index() != owner.len() {
                return Err(MeshError::InvalidDomain(format!(
                    "two points of the mesh coincide at {q:?} (a bubble touches another, or the size field is too small)"
                )));
            }
            handles.push(h);
            owner.push((i, s));
        }
    }
    let image_of = |s: [i32; 2]| IMAGES.iter().position(|&m| m == s);
    for (b, ang) in angles.iter().enumerate() {
        let n = ang.len();
        for k in 0..n {
            let (i, j) = (arc_start[b] + k, arc_start[b] + (k + 1) % n);
            let (oi, oj) = (arc[i].map_or([0; 2], |a| a.2), arc[j].map_or([0; 2], |a| a.2));
            for s in IMAGES {
                let (Some(mi), Some(mj)) = (image_of(add(oi, s)), image_of(add(oj, s))) else {
                    continue;
                };
                let (hi, hj) = (handles[mi * np + i], handles[mj * np + j]);
                if !cdt.can_add_constraint(hi, hj) {
                    return Err(MeshError::InvalidDomain(format!(
                        "chord {k} of bubbles[{b}] crosses another bubble's boundary (the bubbles are too close)"
                    )));
                }
                cdt.add_constraint(hi, hj);
                if !cdt.exists_constraint(hi, hj) {
                    return Err(MeshError::InvalidDomain(format!(
                        "chord {k} of bubbles[{b}] passes through a mesh point"
                    )));
                }
            }
        }
    }
    let mut round = Round {
        pos,
        lat,
        arc,
        arc_start,
        triangles: Vec::new(),
    };
    for face in cdt.inner_faces() {
        let v: [(usize, [i32; 2]); 3] = face.vertices().map(|h| owner[h.fix().index()]);
        let mut order = [0, 1, 2];
        order.sort_by_key(|&k| v[k].0);
        if v[order[0]].0 == v[order[1]].0 || v[order[1]].0 == v[order[2]].0 {
            // A triangle joining a point to its own image: only at the rim of the 3 × 3 block
            // or in a cell far too small for h; never kept.
            continue;
        }
        let mut s = [0.0; 2];
        for &k in &order {
            s[0] += round.lat[v[k].0][0];
            s[1] += round.lat[v[k].0][1];
        }
        let t = add(add(v[0].1, v[1].1), v[2].1);
        let c = [t[0] + s[0].floor() as i32, t[1] + s[1].floor() as i32];
        if !((0..3).contains(&c[0]) && (0..3).contains(&c[1])) {
            continue;
        }
        // Inside a bubble: three points on the same image of one bubble.
        let inside = match (round.arc[v[0].0], round.arc[v[1].0], round.arc[v[2].0]) {
            (Some(a), Some(b), Some(c)) => {
                a.0 == b.0 && b.0 == c.0 && sub(v[0].1, a.2) == sub(v[1].1, b.2) && sub(v[1].1, b.2) == sub(v[2].1, c.2)
            }
            _ => false,
        };
        if !inside {
            round.triangles.push(v);
        }
    }
    Ok(round)
}

/// Step (6)–(7): number the nodes, add the midpoints, collect the bubble edges, validate.
fn finish(lattice: &Lattice, bubbles: Vec<Shape>, round: &Round) -> Result<PeriodicMesh, MeshError> {
    let mut nodes: Vec<Point> = round.pos.clone();
    let n_vertices = nodes.len();
    let mut used = vec![false; n_vertices];
    for t in &round.triangles {
        for v in t {
            used[v.0] = true;
        }
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(MeshError::InvalidMesh(format!("vertex {i} is in no triangle")));
    }
    // Edge key -> (midpoint node, shift of the key's first end in the first triangle, midpoint shift there).
    let mut mids: HashMap<EdgeKey, (usize, [i32; 2], [i32; 2])> = HashMap::new();
    let mut triangles = Vec::with_capacity(round.triangles.len());
    let mut shifts = Vec::with_capacity(round.triangles.len());
    let mut boundary_edges = Vec::new();
    for (ti, v) in round.triangles.iter().enumerate() {
        let mut tri = [0; 6];
        let mut sh = [[0; 2]; 6];
        for k in 0..3 {
            tri[k] = v[k].0;
            sh[k] = v[k].1;
        }
        for k in 0..3 {
            let l = (k + 1) % 3;
            let (key, flipped) = edge_key(v[k], v[l]);
            let first_shift = if flipped { v[l].1 } else { v[k].1 };
            let chord = chord_of(round, v[k], v[l])?;
            let node = match mids.get(&key) {
                Some(&(node, s0, m0)) => {
                    sh[3 + k] = add(m0, sub(first_shift, s0));
                    node
                }
                None => {
                    let (a, b) = (
                        lattice.shifted(round.pos[v[k].0], v[k].1),
                        lattice.shifted(round.pos[v[l].0], v[l].1),
                    );
                    let mid = match chord {
                        Some((bub, _)) => {
                            let (Some((_, ta, oa)), Some((_, tb, _))) = (round.arc[v[k].0], round.arc[v[l].0]) else {
                                return Err(MeshError::InvalidMesh("a chord without two bubble points".into()));
                            };
                            let mut d = tb - ta;
                            if d > 0.5 {
                                d -= 1.0;
                            } else if d < -0.5 {
                                d += 1.0;
                            }
                            lattice.shifted(bubbles[bub].point(ta + 0.5 * d), sub(v[k].1, oa))
                        }
                        None => [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
                    };
                    let (red, m) = lattice.reduce(mid);
                    let node = nodes.len();
                    nodes.push(red);
                    mids.insert(key, (node, first_shift, m));
                    sh[3 + k] = m;
                    node
                }
            };
            tri[3 + k] = node;
            if let Some((bub, _)) = chord {
                let oa = round.arc[v[k].0].map_or([0; 2], |a| a.2);
                boundary_edges.push(BubbleEdge {
                    nodes: [v[k].0, v[l].0, node],
                    bubble: bub,
                    triangle: ti,
                    local_edge: k,
                    centre_shift: sub(v[k].1, oa),
                });
            }
        }
        triangles.push(tri);
        shifts.push(sh);
    }
    let mesh = PeriodicMesh {
        lattice: *lattice,
        nodes,
        n_vertices,
        triangles,
        shifts,
        boundary_edges,
        bubbles: bubbles
            .iter()
            .map(|b| PeriodicBubble {
                centre: b.centre,
                radius: b.radius.unwrap_or_else(|| {
                    (BubbleCurve {
                        centre: b.centre,
                        curve: b.curve.clone(),
                    }
                    .area()
                        / PI)
                        .sqrt()
                }),
            })
            .collect(),
    };
    mesh.validate().map_err(MeshError::InvalidMesh)?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Lattice {
        Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap()
    }

    fn skewed() -> Lattice {
        Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap()
    }

    fn bubble(c: Point, r: f64) -> PeriodicBubble {
        PeriodicBubble { centre: c, radius: r }
    }

    fn exact_fluid(l: &Lattice, b: &[PeriodicBubble]) -> f64 {
        l.area() - b.iter().map(|b| PI * b.radius * b.radius).sum::<f64>()
    }

    /// Bubbles crossing a side, a corner, and one inside, in a skewed cell.
    fn foam() -> (Lattice, Vec<PeriodicBubble>) {
        (
            skewed(),
            vec![
                bubble([0.02, 0.5], 0.18),  // crosses the L2 side
                bubble([0.97, 0.93], 0.15), // crosses a corner
                bubble([0.62, 0.42], 0.2),
            ],
        )
    }

    #[test]
    fn a_foam_cell_is_a_valid_mesh_of_the_torus_with_holes() {
        let (l, b) = foam();
        let mesh = mesh_torus(&l, &b, &MeshOptions::with_h(0.06), None).unwrap();
        mesh.validate().unwrap();
        let topo = mesh.topology();
        assert_eq!(topo.euler_characteristic(), -(b.len() as i64), "{topo:?}");
        // Every edge in two triangles (validate); bubble edges: as many as vertices on circles.
        for k in 0..b.len() {
            let edges = mesh.boundary_edges.iter().filter(|e| e.bubble == k).count();
            assert!(edges >= MIN_ARC_POINTS, "bubble {k}: {edges}");
        }
        // Angles bounded.
        let a = mesh.min_angle_deg();
        assert!(a >= 24.9, "smallest angle {a}");
        // Arc vertices and midpoints lie on their circles.
        for e in &mesh.boundary_edges {
            let (x, c) = (mesh.edge_nodes(e), mesh.edge_centre(e));
            for p in x {
                let r = (p[0] - c[0]).hypot(p[1] - c[1]);
                assert!((r - b[e.bubble].radius).abs() < 1e-12, "{r}");
            }
        }
        // The bubble areas and the fluid tile the cell exactly (same P2 curves).
        let gas: f64 = (0..b.len()).map(|k| mesh.bubble_area(k)).sum();
        assert!(
            (mesh.fluid_area() + gas - l.area()).abs() < 1e-12,
            "{} {gas}",
            mesh.fluid_area()
        );
        // And the node count is what the size asks for (about 2/√3 h⁻² per unit area).
        let expected = exact_fluid(&l, &b) / (0.25 * 3f64.sqrt() * 0.06 * 0.06) * 0.5;
        let nv = mesh.n_vertices as f64;
        assert!(
            nv > 0.5 * expected && nv < 2.5 * expected,
            "{nv} vertices, about {expected} expected"
        );
    }

    #[test]
    fn the_fluid_area_converges_at_fourth_order() {
        let (l, b) = foam();
        let exact = exact_fluid(&l, &b);
        let hs = [0.04, 0.02, 0.01];
        let errs: Vec<f64> = hs
            .iter()
            .map(|&h| {
                // A uniform arc spacing h on every circle (the 24-point floor not binding).
                let o = MeshOptions::with_h(h);
                (mesh_torus(&l, &b, &o, None).unwrap().fluid_area() - exact).abs()
            })
            .collect();
        let orders: Vec<f64> = (1..3).map(|i| (errs[i - 1] / errs[i]).ln() / 2f64.ln()).collect();
        eprintln!("fluid area errors {errs:?}, orders {orders:?}");
        assert!(orders.iter().all(|&o| o > 3.5), "{errs:?} {orders:?}");
    }

    #[test]
    fn translating_the_bubbles_keeps_the_fluid_area_and_meshing_is_deterministic() {
        let (l, b) = foam();
        let o = MeshOptions::with_h(0.05);
        let m0 = mesh_torus(&l, &b, &o, None).unwrap();
        assert_eq!(m0, mesh_torus(&l, &b, &o, None).unwrap(), "deterministic");
        let exact = exact_fluid(&l, &b);
        let err0 = (m0.fluid_area() - exact).abs();
        for d in [[0.31, -0.17], [0.5, 0.5], [-1.7, 2.3]] {
            let moved: Vec<PeriodicBubble> = b
                .iter()
                .map(|x| bubble([x.centre[0] + d[0], x.centre[1] + d[1]], x.radius))
                .collect();
            let m = mesh_torus(&l, &moved, &o, None).unwrap();
            let diff = (m.fluid_area() - m0.fluid_area()).abs();
            // The same area up to the geometric error of the P2 arcs (~1e-7 here), far below h².
            assert!(
                diff < 3.0 * err0.max(1e-12) && diff < 1e-6,
                "{d:?}: {diff:e} (error {err0:e})"
            );
            assert_eq!(m.topology().euler_characteristic(), -3);
        }
        // A translated mesh is the same mesh of the torus: same area to round-off, valid.
        let t = m0.translated([0.437, -0.291]);
        t.validate().unwrap();
        assert!((t.fluid_area() - m0.fluid_area()).abs() < 1e-12);
        assert!((t.bubble_area(1) - m0.bubble_area(1)).abs() < 1e-13);
    }

    #[test]
    fn a_size_field_refines_where_asked_and_holds_the_angle_bound() {
        let l = square();
        let b = [bubble([0.5, 0.5], 0.2)];
        // Fine near the bubble, coarse away (periodic through the nearest image).
        let size = move |p: Point| {
            let (d, _) = l.nearest_image([p[0] - 0.5, p[1] - 0.5]);
            0.015 + 0.3 * (d[0].hypot(d[1]) - 0.2).max(0.0)
        };
        let o = MeshOptions::with_h(0.1);
        let fine = mesh_torus(&l, &b, &o, Some(&size)).unwrap();
        let plain = mesh_torus(&l, &b, &o, None).unwrap();
        let on_bubble = |m: &PeriodicMesh| m.boundary_edges.len();
        assert!(
            on_bubble(&fine) > 3 * on_bubble(&plain),
            "{} vs {}",
            on_bubble(&fine),
            on_bubble(&plain)
        );
        assert!(fine.min_angle_deg() >= 24.9);
        assert_eq!(fine.topology().euler_characteristic(), -1);
        for e in &fine.boundary_edges {
            let x = fine.edge_nodes(e);
            let len = (x[0][0] - x[1][0]).hypot(x[0][1] - x[1][1]);
            assert!(len <= 1.3 * 0.015 * 1.01, "bubble edge of length {len}");
        }
        // A size field that is not a length is an error, not a panic.
        let bad = |_: Point| -1.0;
        assert!(matches!(
            mesh_torus(&l, &b, &o, Some(&bad)),
            Err(MeshError::InvalidSizeField { .. })
        ));
    }

    #[test]
    fn a_cell_without_bubbles_is_the_torus() {
        let mesh = mesh_torus(&skewed(), &[], &MeshOptions::with_h(0.1), None).unwrap();
        assert_eq!(mesh.topology().euler_characteristic(), 0);
        assert!((mesh.fluid_area() - skewed().area()).abs() < 1e-13);
        assert!(mesh.boundary_edges.is_empty());
    }

    #[test]
    fn bad_input_is_an_error_naming_the_field() {
        let l = square();
        let o = MeshOptions::with_h(0.1);
        let err = |b: &[PeriodicBubble], o: &MeshOptions| mesh_torus(&l, b, o, None).unwrap_err().to_string();
        let e = err(&[bubble([0.2, 0.2], 0.2), bubble([0.5, 0.2], 0.2)], &o);
        assert!(e.contains("bubbles[0] and bubbles[1] overlap"), "{e}");
        // Overlap through the periodic images.
        let e = err(&[bubble([0.05, 0.5], 0.2), bubble([0.8, 0.5], 0.2)], &o);
        assert!(e.contains("overlap"), "{e}");
        let e = err(&[bubble([0.5, 0.5], 0.6)], &o);
        assert!(e.contains("bubbles[0].radius = 0.6"), "{e}");
        let e = err(&[bubble([f64::NAN, 0.5], 0.1)], &o);
        assert!(e.contains("bubbles[0].centre"), "{e}");
        let e = err(&[bubble([0.5, 0.5], f64::INFINITY)], &o);
        assert!(e.contains("bubbles[0].radius = inf"), "{e}");
        let e = err(&[bubble([0.5, 0.5], -0.1)], &o);
        assert!(e.contains("bubbles[0].radius = -0.1"), "{e}");
        let e = err(&[], &MeshOptions::with_h(0.5));
        assert!(e.contains("h_max"), "{e}");
        let e = err(&[], &MeshOptions::with_h(f64::NAN));
        assert!(e.contains("h_max"), "{e}");
        let degenerate = Lattice {
            l1: [1.0, 0.0],
            l2: [2.0, 0.0],
        };
        let e = mesh_torus(&degenerate, &[], &o, None).unwrap_err().to_string();
        assert!(e.contains("degenerate"), "{e}");
        let nan = Lattice {
            l1: [1.0, f64::NAN],
            l2: [0.0, 1.0],
        };
        let e = mesh_torus(&nan, &[], &o, None).unwrap_err().to_string();
        assert!(e.contains("L1"), "{e}");
        // A budget too small is an error.
        let tiny = MeshOptions {
            max_vertices: 50,
            ..MeshOptions::with_h(0.05)
        };
        assert!(matches!(
            mesh_torus(&l, &[bubble([0.5, 0.5], 0.2)], &tiny, None),
            Err(MeshError::BudgetExceeded { .. })
        ));
    }

    #[test]
    fn bubbles_of_nearly_the_cell_height_are_meshed_at_full_order() {
        // A bubble image that meets the cell lies within its diameter of it, so with the
        // diameter below the cell's height it is whole in the 3 × 3 block: gas fractions
        // up to 0.64 here (r = 0.45 in the unit square).
        for (l, r, c) in [
            (square(), 0.45, [0.02, 0.97]),
            (
                Lattice::new([1.0, 0.0], [0.5, 0.75f64.sqrt()]).unwrap(),
                0.42,
                [0.1, 0.05],
            ),
            (skewed(), 0.44, [0.99, 0.5]),
        ] {
            let exact = l.area() - PI * r * r;
            let hs = [0.1, 0.05, 0.025];
            let errs: Vec<f64> = hs
                .iter()
                .map(|&h| {
                    let m = mesh_torus(&l, &[bubble(c, r)], &MeshOptions::with_h(h), None).unwrap();
                    assert_eq!(m.topology().euler_characteristic(), -1);
                    assert!(m.min_angle_deg() >= 24.9);
                    (m.fluid_area() - exact).abs()
                })
                .collect();
            let orders: Vec<f64> = (1..3).map(|i| (errs[i - 1] / errs[i]).log2()).collect();
            assert!(orders.iter().all(|&o| o > 3.5), "r = {r}: {errs:?} {orders:?}");
        }
        // Half the height and more is refused.
        let e = mesh_torus(&square(), &[bubble([0.5, 0.5], 0.5)], &MeshOptions::with_h(0.1), None).unwrap_err();
        assert!(e.to_string().contains("bubbles[0].radius = 0.5"), "{e}");
    }
}
