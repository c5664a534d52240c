//! Point location in six-node triangle meshes: which element holds a point, and where in
//! it (the reference coordinates that invert the isoparametric map).
//!
//! A uniform bucket grid ([`BucketGrid`]) over the elements' bounding boxes (the boxes of
//! their quadratic Bézier control points, which contain the curved elements) narrows the
//! candidates; Newton's method inverts the map of each candidate from the straight-triangle
//! guess. A point a hair outside the mesh (a new boundary node on a slightly different
//! parabola than the old one, after a remesh) gets the nearest point of the nearest
//! element ([`Locator::locate_nearest`]), so fields are evaluated there, never extrapolated.
//!
//! On the torus ([`TorusLocator`]) the elements are bucketed in their unwrapped frames, each
//! moved by the lattice vector that brings its first vertex into the fundamental cell (so
//! all lie within one cell of it, wherever the mesh's frames have gone); a point is reduced
//! to the cell and its 3 × 3 images are tried, the nearest-element search likewise over the
//! images. The image
//! found is returned with the location ([`TorusLocator::locate_image`]): the point in the
//! frame of its element, which a computation mixing the point's position with the
//! element's node positions needs (the convex transfer of `fem::transfer`). Both locators
//! implement [`PointLocator`], what the field transfer is written against.

use super::basis::{edge_derivatives, edge_values, p2_gradients, p2_values};
use super::domain::Point;
use super::mesh::{EDGE_VERTICES, Mesh};
use super::torus_mesh::PeriodicMesh;
use crate::geom::buckets::BucketGrid;

/// Tolerance on the reference coordinates for a point to count as inside an element:
/// `ξ, η ≥ −tol` and `ξ + η ≤ 1 + tol`.
pub const LOCATE_TOL: f64 = 1e-10;

/// Newton iterations of the inversion of the element map.
const NEWTON_MAX_ITERATIONS: usize = 30;

// ---------------------------------------------------------------------------------------------
// Geometry of one element
// ---------------------------------------------------------------------------------------------

fn element_nodes(mesh: &Mesh, t: usize) -> [Point; 6] {
    std::array::from_fn(|k| mesh.nodes[mesh.triangles[t][k]])
}

/// `x(ξ)` and `J = ∂x/∂ξ` (`j[a][b] = ∂x_a/∂ξ_b`) of the isoparametric map.
pub fn map_and_jacobian(nodes: &[Point; 6], xi: [f64; 2]) -> (Point, [[f64; 2]; 2]) {
    let phi = p2_values(xi);
    let dphi = p2_gradients(xi);
    let mut x = [0.0; 2];
    let mut j = [[0.0; 2]; 2];
    for k in 0..6 {
        for a in 0..2 {
            x[a] += phi[k] * nodes[k][a];
            j[a][0] += nodes[k][a] * dphi[k][0];
            j[a][1] += nodes[k][a] * dphi[k][1];
        }
    }
    (x, j)
}

/// Reference coordinates of `p` in the straight triangle of the vertices (the Newton start).
fn straight_guess(nodes: &[Point; 6], p: Point) -> [f64; 2] {
    let (a, b, c) = (nodes[0], nodes[1], nodes[2]);
    let d1 = [b[0] - a[0], b[1] - a[1]];
    let d2 = [c[0] - a[0], c[1] - a[1]];
    let r = [p[0] - a[0], p[1] - a[1]];
    let det = d1[0] * d2[1] - d1[1] * d2[0];
    [(r[0] * d2[1] - r[1] * d2[0]) / det, (d1[0] * r[1] - d1[1] * r[0]) / det]
}

/// Invert the element map at `p` by Newton's method from the straight-triangle guess.
/// `None` if the iteration leaves the neighbourhood of the element or does not converge.
pub fn invert(nodes: &[Point; 6], p: Point) -> Option<[f64; 2]> {
    let mut xi = straight_guess(nodes, p);
    if !(xi[0].is_finite() && xi[1].is_finite()) {
        return None;
    }
    for _ in 0..NEWTON_MAX_ITERATIONS {
        let (x, j) = map_and_jacobian(nodes, xi);
        let r = [x[0] - p[0], x[1] - p[1]];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.is_nan() || det <= 0.0 {
            return None;
        }
        let d = [
            (j[1][1] * r[0] - j[0][1] * r[1]) / det,
            (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
        ];
        xi = [xi[0] - d[0], xi[1] - d[1]];
        if xi[0].abs().max(xi[1].abs()) > 4.0 {
            return None;
        }
        if d[0].abs().max(d[1].abs()) <= 1e-9 {
            // Quadratic convergence: one more step reaches round-off.
            let (x, j) = map_and_jacobian(nodes, xi);
            let r = [x[0] - p[0], x[1] - p[1]];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let d = [
                (j[1][1] * r[0] - j[0][1] * r[1]) / det,
                (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
            ];
            return Some([xi[0] - d[0], xi[1] - d[1]]);
        }
    }
    None
}

pub fn inside_reference(xi: [f64; 2], tol: f64) -> bool {
    xi[0] >= -tol && xi[1] >= -tol && xi[0] + xi[1] <= 1.0 + tol
}

const REFERENCE_VERTICES: [[f64; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

/// Closest point to `p` on the quadratic curve through `a` (s = 0), `b` (s = 1), `m` (s = ½):
/// (squared distance, s).
fn closest_on_edge(a: Point, b: Point, m: Point, p: Point) -> (f64, f64) {
    let q = |s: f64| {
        let n = edge_values(s);
        [
            n[0] * a[0] + n[1] * b[0] + n[2] * m[0],
            n[0] * a[1] + n[1] * b[1] + n[2] * m[1],
        ]
    };
    let dist2 = |s: f64| {
        let x = q(s);
        (x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2)
    };
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..=8 {
        let s = f64::from(k) / 8.0;
        let d = dist2(s);
        if d < best.0 {
            best = (d, s);
        }
    }
    // Newton on g(s) = (q − p)·q', with q'' = 4a + 4b − 8m constant.
    let qpp = [4.0 * (a[0] + b[0]) - 8.0 * m[0], 4.0 * (a[1] + b[1]) - 8.0 * m[1]];
    let mut s = best.1;
    for _ in 0..12 {
        let x = q(s);
        let dn = edge_derivatives(s);
        let qp = [
            dn[0] * a[0] + dn[1] * b[0] + dn[2] * m[0],
            dn[0] * a[1] + dn[1] * b[1] + dn[2] * m[1],
        ];
        let r = [x[0] - p[0], x[1] - p[1]];
        let g = r[0] * qp[0] + r[1] * qp[1];
        let gp = qp[0] * qp[0] + qp[1] * qp[1] + r[0] * qpp[0] + r[1] * qpp[1];
        if gp.is_nan() || gp <= 0.0 {
            break;
        }
        let s_new = (s - g / gp).clamp(0.0, 1.0);
        let step = (s_new - s).abs();
        s = s_new;
        if step < 1e-15 {
            break;
        }
    }
    let d = dist2(s);
    if d < best.0 { (d, s) } else { best }
}

/// Closest point to `p` (outside the element) on the boundary of the curved element:
/// (distance, reference coordinates of that point, which lie on the reference triangle).
pub fn closest_on_element(nodes: &[Point; 6], p: Point) -> (f64, [f64; 2]) {
    let mut best = (f64::INFINITY, [0.0; 2]);
    for (k, [i, j]) in EDGE_VERTICES.iter().enumerate() {
        let (d2, s) = closest_on_edge(nodes[*i], nodes[*j], nodes[3 + k], p);
        if d2 < best.0 {
            let (ri, rj) = (REFERENCE_VERTICES[*i], REFERENCE_VERTICES[*j]);
            best = (d2, [(1.0 - s) * ri[0] + s * rj[0], (1.0 - s) * ri[1] + s * rj[1]]);
        }
    }
    (best.0.sqrt(), best.1)
}

/// Bounding box `[xmin, ymin, xmax, ymax]` of a curved element: the box of its Bézier control
/// points (vertices, and `2m − (a + b)/2` for each edge), which contain the element (convex
/// hull property), enlarged by a relative 1e-8.
pub fn element_box(nodes: &[Point; 6]) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    let mut add = |p: Point| {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    };
    for p in nodes {
        add(*p);
    }
    for (k, [i, j]) in EDGE_VERTICES.iter().enumerate() {
        let (a, c, m) = (nodes[*i], nodes[*j], nodes[3 + k]);
        add([2.0 * m[0] - 0.5 * (a[0] + c[0]), 2.0 * m[1] - 0.5 * (a[1] + c[1])]);
    }
    let margin = 1e-8 * (b[2] - b[0]).max(b[3] - b[1]);
    [b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin]
}

// ---------------------------------------------------------------------------------------------
// Point location
// ---------------------------------------------------------------------------------------------

/// Where a point was found in a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Location {
    /// Element index.
    pub element: usize,
    /// Reference coordinates (ξ, η) in that element.
    pub xi: [f64; 2],
    /// 0 if the point lies in the element (within [`LOCATE_TOL`]); otherwise the distance from
    /// the point to the nearest element, at whose nearest boundary point `xi` is.
    pub distance: f64,
}

impl Location {
    /// A point found inside `element` at reference coordinates `xi`.
    pub fn inside(element: usize, xi: [f64; 2]) -> Self {
        Self {
            element,
            xi,
            distance: 0.0,
        }
    }
}

/// Point location in a six-node mesh: a uniform bucket grid over element bounding boxes and
/// Newton inversion of the isoparametric map. The locator copies the element coordinates, so
/// it does not borrow the mesh.
#[derive(Debug, Clone)]
pub struct Locator {
    elements: Vec<[Point; 6]>,
    boxes: Vec<[f64; 4]>,
    /// The elements, bucketed by their boxes.
    grid: BucketGrid,
    tol: f64,
}

impl Locator {
    /// Build the locator of `mesh` (which must have at least one triangle).
    pub fn new(mesh: &Mesh) -> Self {
        Self::from_elements((0..mesh.triangles.len()).map(|t| element_nodes(mesh, t)).collect())
    }

    /// Build the locator of the six-node triangles `elements` (at least one; for a mesh of
    /// the torus, each in its unwrapped frame: [`TorusLocator`]).
    pub fn from_elements(elements: Vec<[Point; 6]>) -> Self {
        assert!(!elements.is_empty(), "cannot locate points in a mesh without triangles");
        let boxes: Vec<[f64; 4]> = elements.iter().map(element_box).collect();
        let mut bounds = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for b in &boxes {
            bounds[0] = bounds[0].min(b[0]);
            bounds[1] = bounds[1].min(b[1]);
            bounds[2] = bounds[2].max(b[2]);
            bounds[3] = bounds[3].max(b[3]);
        }
        let (w, h) = ((bounds[2] - bounds[0]).max(1e-300), (bounds[3] - bounds[1]).max(1e-300));
        // About one cell per element.
        let cell = (w * h / elements.len() as f64).sqrt().max(w.max(h) / 4096.0);
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);
        let grid = BucketGrid::new([bounds[0], bounds[1]], cell, nx, ny, &boxes);
        Self {
            elements,
            boxes,
            grid,
            tol: LOCATE_TOL,
        }
    }

    /// Number of elements of the mesh located in.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// The element containing `p` and the reference coordinates (ξ, η) of `p` in it, found by
    /// inverting the isoparametric map; `None` if `p` lies in no element (within [`LOCATE_TOL`]).
    pub fn locate(&self, p: Point) -> Option<(usize, [f64; 2])> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (i, j) = self.grid.cell_of(p);
        for &e in self.grid.items(i, j) {
            let e = e as usize;
            let b = &self.boxes[e];
            if p[0] < b[0] || p[0] > b[2] || p[1] < b[1] || p[1] > b[3] {
                continue;
            }
            if let Some(xi) = invert(&self.elements[e], p)
                && inside_reference(xi, self.tol)
            {
                return Some((e, xi));
            }
        }
        None
    }

    /// Like [`locate`](Self::locate), but never fails: a point in no element is given the
    /// nearest point of the nearest element (reference coordinates on its boundary, so the
    /// fields are evaluated, never extrapolated), with the distance reported.
    pub fn locate_nearest(&self, p: Point) -> Location {
        if let Some((element, xi)) = self.locate(p) {
            return Location::inside(element, xi);
        }
        // A NaN point cannot be measured: give it element 0's centroid rather than fail.
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Location {
                element: 0,
                xi: [1.0 / 3.0; 2],
                distance: f64::INFINITY,
            };
        }
        let (ci, cj) = self.grid.cell_of(p);
        let mut best = Location {
            element: 0,
            xi: [0.0; 2],
            distance: f64::INFINITY,
        };
        let (nx, ny) = self.grid.dims();
        for r in 0..=nx.max(ny) {
            self.grid.ring(ci as i64, cj as i64, r as i64, |i, j| {
                for &e in self.grid.items(i, j) {
                    let e = e as usize;
                    let b = &self.boxes[e];
                    let dx = (b[0] - p[0]).max(p[0] - b[2]).max(0.0);
                    let dy = (b[1] - p[1]).max(p[1] - b[3]).max(0.0);
                    if dx.hypot(dy) >= best.distance {
                        continue;
                    }
                    let (d, xi) = closest_on_element(&self.elements[e], p);
                    if d < best.distance {
                        best = Location {
                            element: e,
                            xi,
                            distance: d,
                        };
                    }
                }
            });
            // Elements not yet seen lie outside the block of rings 0..=r: at least r cells away.
            if best.distance <= r as f64 * self.grid.cell() {
                break;
            }
        }
        best
    }
}

/// Point location on a mesh of the torus: a [`Locator`] of the elements in their unwrapped
/// frames, asked at the images of a point.
///
/// An element's frame may lie anywhere in the plane (a mesh translated or carried along by a
/// flow keeps its frames wherever the material went), so each element is bucketed in its
/// frame moved by the lattice vector `−s₀ L` that brings its first vertex into the
/// fundamental cell (`s₀` the shift of that vertex): then every bucketed element lies within
/// one cell of the fundamental one and the 3 × 3 images of a reduced point are enough. An
/// image found is moved back by `+s₀ L`, into the element's own frame.
#[derive(Debug, Clone)]
pub struct TorusLocator {
    locator: Locator,
    lattice: crate::geom::lattice::Lattice,
    /// Per element, the shift `s₀` of its first vertex.
    frames: Vec<[i32; 2]>,
}

/// The images tried, nearest first: the point in the cell, then its 8 neighbours.
const IMAGES: [[i32; 2]; 9] = [
    [0, 0],
    [-1, 0],
    [1, 0],
    [0, -1],
    [0, 1],
    [-1, -1],
    [1, -1],
    [-1, 1],
    [1, 1],
];

impl TorusLocator {
    /// The locator of `mesh` (at least one triangle).
    pub fn new(mesh: &PeriodicMesh) -> Self {
        let frames: Vec<[i32; 2]> = mesh.shifts.iter().map(|s| s[0]).collect();
        let elements = (0..mesh.triangles.len())
            .map(|t| {
                let (tri, sh, s0) = (&mesh.triangles[t], &mesh.shifts[t], frames[t]);
                std::array::from_fn(|k| {
                    mesh.lattice
                        .shifted(mesh.nodes[tri[k]], [sh[k][0] - s0[0], sh[k][1] - s0[1]])
                })
            })
            .collect();
        Self {
            locator: Locator::from_elements(elements),
            lattice: mesh.lattice,
            frames,
        }
    }

    /// `x`, an image of a point in the bucketed frame of element `e`, in `e`'s own frame.
    fn to_frame(&self, e: usize, x: Point) -> Point {
        let s = self.frames[e];
        if s == [0, 0] { x } else { self.lattice.shifted(x, s) }
    }

    /// Number of elements of the mesh located in.
    pub fn n_elements(&self) -> usize {
        self.locator.n_elements()
    }

    /// The element holding `p` (any point of the plane: its images are tried) and the
    /// reference coordinates there; `None` if no image lies in an element (in a bubble).
    pub fn locate(&self, p: Point) -> Option<(usize, [f64; 2])> {
        self.locate_image(p).map(|(e, xi, _)| (e, xi))
    }

    /// As [`TorusLocator::locate`], with the image of `p` that was found: `p` moved by a
    /// lattice vector into the frame of the element (where `x_e(ξ)` is that image).
    pub fn locate_image(&self, p: Point) -> Option<(usize, [f64; 2], Point)> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let q = self.lattice.reduce(p).0;
        IMAGES.iter().find_map(|&s| {
            let x = self.lattice.shifted(q, s);
            self.locator.locate(x).map(|(e, xi)| (e, xi, self.to_frame(e, x)))
        })
    }

    /// Like [`TorusLocator::locate`], but never fails: the nearest point of the nearest
    /// element over the images ([`Locator::locate_nearest`]).
    pub fn locate_nearest(&self, p: Point) -> Location {
        self.locate_nearest_image(p).0
    }

    /// As [`TorusLocator::locate_nearest`], with the image of `p` in the frame of the element
    /// found (the image whose distance is reported).
    pub fn locate_nearest_image(&self, p: Point) -> (Location, Point) {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return (self.locator.locate_nearest(p), p);
        }
        if let Some((element, xi, x)) = self.locate_image(p) {
            return (Location::inside(element, xi), x);
        }
        let q = self.lattice.reduce(p).0;
        IMAGES
            .iter()
            .map(|&s| {
                let x = self.lattice.shifted(q, s);
                let l = self.locator.locate_nearest(x);
                (l, self.to_frame(l.element, x))
            })
            .fold(None, |best: Option<(Location, Point)>, l| match best {
                Some(b) if b.0.distance <= l.0.distance => Some(b),
                _ => Some(l),
            })
            .expect("nine images")
    }
}

/// What the field transfer asks of a point locator, on the plane ([`Locator`]) or on the
/// torus ([`TorusLocator`]).
///
/// A location is an element and reference coordinates ξ in it: a finite-element field is
/// evaluated from these alone, whatever the frame. What depends on the frame is the point
/// itself, so [`PointLocator::locate_nearest_in_frame`] also returns the point as it sits in
/// the element's frame: `x_e(ξ)` (to the Newton tolerance) when the point is inside, the
/// image whose distance is reported otherwise. On the plane that is the point given; on the
/// torus it is the point moved by the lattice vector through which it was found.
pub trait PointLocator: Sync {
    /// Number of elements of the mesh located in.
    fn n_elements(&self) -> usize;
    /// The element holding `p` and the reference coordinates there, `None` outside the mesh.
    fn locate(&self, p: Point) -> Option<(usize, [f64; 2])>;
    /// The location of `p`, or of its nearest point of the mesh (never fails).
    fn locate_nearest(&self, p: Point) -> Location {
        self.locate_nearest_in_frame(p).0
    }
    /// [`PointLocator::locate_nearest`], with `p` in the frame of the element found.
    fn locate_nearest_in_frame(&self, p: Point) -> (Location, Point);
}

impl PointLocator for Locator {
    fn n_elements(&self) -> usize {
        Locator::n_elements(self)
    }

    fn locate(&self, p: Point) -> Option<(usize, [f64; 2])> {
        Locator::locate(self, p)
    }

    fn locate_nearest(&self, p: Point) -> Location {
        Locator::locate_nearest(self, p)
    }

    fn locate_nearest_in_frame(&self, p: Point) -> (Location, Point) {
        (Locator::locate_nearest(self, p), p)
    }
}

impl PointLocator for TorusLocator {
    fn n_elements(&self) -> usize {
        TorusLocator::n_elements(self)
    }

    fn locate(&self, p: Point) -> Option<(usize, [f64; 2])> {
        TorusLocator::locate(self, p)
    }

    fn locate_nearest(&self, p: Point) -> Location {
        TorusLocator::locate_nearest(self, p)
    }

    fn locate_nearest_in_frame(&self, p: Point) -> (Location, Point) {
        self.locate_nearest_image(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::basis::map_point;
    use crate::fem::mesher::MeshOptions;
    use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use crate::geom::lattice::Lattice;

    #[test]
    fn points_of_the_torus_are_found_in_their_element_through_any_image() {
        let l = Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap();
        let b = [PeriodicBubble {
            centre: [0.02, 0.5],
            radius: 0.18,
        }];
        let mesh = mesh_torus(&l, &b, &MeshOptions::with_h(0.06), None).unwrap();
        let loc = TorusLocator::new(&mesh);
        let mut found = 0;
        for t in (0..mesh.triangles.len()).step_by(7) {
            let x = mesh.element_nodes(t);
            let xi = [0.21, 0.33];
            let p = map_point(&x, xi).x;
            for s in [[0, 0], [3, -2], [-1, 1]] {
                let (e, got) = loc.locate(l.shifted(p, s)).expect("a fluid point is found");
                // The same element (or a neighbour sharing the point, on an edge: not here).
                assert_eq!(e, t);
                assert!(
                    (got[0] - xi[0]).abs() < 1e-10 && (got[1] - xi[1]).abs() < 1e-10,
                    "{got:?}"
                );
                found += 1;
            }
        }
        assert!(found > 30);
        // Inside the bubble: not found; the nearest point is on its surface.
        let c = l.shifted(b[0].centre, [2, 1]);
        assert!(loc.locate(c).is_none());
        let near = loc.locate_nearest(c);
        assert!((near.distance - 0.18).abs() < 1e-3, "{}", near.distance);
    }
}
