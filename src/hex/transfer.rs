//! Moving the fields of a simulation from an old mesh to a new mesh of the same domain (a remesh).
//!
//! Three fields travel, each with the property that must survive the move:
//!
//! * **Per-bubble gas** ([`transfer_gas`]): the gas content `G_i = w_i a_i π_i` of each bubble is
//!   kept exactly, so `π_i` changes by the ratio of the old and new discrete bubble areas (the
//!   new boundary is a different parabolic interpolant of the same circle).
//! * **Concentration** ([`transfer_concentration`]): P2 interpolation of the old field at the
//!   new nodes, Henry's law `c = Φ π_i` imposed on the arcs with the *new* `π_i`, then one
//!   global additive correction `λ ψ`, with ψ the P2 function equal to 1 at every node off the
//!   bubbles and 0 on them, so that `∫_new c = ∫_old c` to round-off while Henry's values stay
//!   untouched. With the gas transfer this conserves the total gas `∫c + Σ G_i` exactly.
//! * **Configuration tensor** ([`transfer_tensor`]): each new quadrature value is a *convex*
//!   combination of old quadrature values, so it stays symmetric positive definite exactly (SPD
//!   matrices form a convex cone) and its smallest eigenvalue is at least the smallest one of
//!   the values combined (λ_min is concave). The weights are local maximum-entropy (LME)
//!   coordinates over the old quadrature points of the vertex star of the old element that
//!   contains the point (see [`QuadratureCloud`]): non-negative, summing to one, smooth, and
//!   reproducing linear fields exactly wherever the point lies inside the hull of those points.
//!
//! Points are found in the old mesh by a [`Locator`] (bucket grid, Newton inversion of the
//! isoparametric map, nearest-element fallback for the points a hair outside the old domain).
//! [`transfer_fields`] does everything with one locator and returns a [`TransferReport`].

use crate::fem::basis::{edge_derivatives, edge_values, p2_gradients, p2_values};
use crate::fem::domain::{Point, SideKind};
use crate::fem::mesh::{EDGE_VERTICES, Mesh};
use crate::fem::{measures, quadrature};
use crate::physics::oldroyd_b::min_eigenvalue_2;
use rayon::prelude::*;

/// Tolerance on the reference coordinates for a point to count as inside an element:
/// `ξ, η ≥ −tol` and `ξ + η ≤ 1 + tol`.
pub const LOCATE_TOL: f64 = 1e-10;

/// Degree of the triangle rule whose points carry the configuration tensor (6 points).
pub const TENSOR_RULE_DEGREE: usize = 4;

/// Locality γ of the maximum-entropy weights: the prior is `exp(−γ |x − x_j|² / area_e)`, with
/// `area_e` the area of the old element containing the point. With the 6-point rule the
/// nearest-neighbour spacing of quadrature points is about `0.53 √area_e`, so γ = 12 gives
/// `β·spacing² ≈ 3.4`: local (close to piecewise-linear interpolation on the Delaunay
/// triangulation of the points, the γ → ∞ limit) but smooth.
pub const LME_LOCALITY: f64 = 12.0;

/// Prior exponents beyond this are dropped from a stencil (weight below e⁻⁴⁰ relative).
const LME_CUTOFF: f64 = 40.0;
/// Newton iterations of the LME dual problem.
const LME_MAX_ITERATIONS: usize = 40;
/// Convergence of the LME first-moment condition `|Σ p_j (x_j − x)| / √area_e`.
const LME_TOL: f64 = 1e-13;
/// Newton iterations of the inversion of the element map.
const NEWTON_MAX_ITERATIONS: usize = 30;

// ---------------------------------------------------------------------------------------------
// Geometry of one element
// ---------------------------------------------------------------------------------------------

fn element_nodes(mesh: &Mesh, t: usize) -> [Point; 6] {
    std::array::from_fn(|k| mesh.nodes[mesh.triangles[t][k]])
}

/// `x(ξ)` and `J = ∂x/∂ξ` (`j[a][b] = ∂x_a/∂ξ_b`) of the isoparametric map.
fn map_and_jacobian(nodes: &[Point; 6], xi: [f64; 2]) -> (Point, [[f64; 2]; 2]) {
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
fn invert(nodes: &[Point; 6], p: Point) -> Option<[f64; 2]> {
    let mut xi = straight_guess(nodes, p);
    if !(xi[0].is_finite() && xi[1].is_finite()) {
        return None;
    }
    for _ in 0..NEWTON_MAX_ITERATIONS {
        let (x, j) = map_and_jacobian(nodes, xi);
        let r = [x[0] - p[0], x[1] - p[1]];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !(det > 0.0) {
            return None;
        }
        let d = [(j[1][1] * r[0] - j[0][1] * r[1]) / det, (-j[1][0] * r[0] + j[0][0] * r[1]) / det];
        xi = [xi[0] - d[0], xi[1] - d[1]];
        if xi[0].abs().max(xi[1].abs()) > 4.0 {
            return None;
        }
        if d[0].abs().max(d[1].abs()) <= 1e-14 {
            return Some(xi);
        }
    }
    None
}

fn inside_reference(xi: [f64; 2], tol: f64) -> bool {
    xi[0] >= -tol && xi[1] >= -tol && xi[0] + xi[1] <= 1.0 + tol
}

const REFERENCE_VERTICES: [[f64; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

/// Closest point to `p` on the quadratic curve through `a` (s = 0), `b` (s = 1), `m` (s = ½):
/// (squared distance, s).
fn closest_on_edge(a: Point, b: Point, m: Point, p: Point) -> (f64, f64) {
    let q = |s: f64| {
        let n = edge_values(s);
        [n[0] * a[0] + n[1] * b[0] + n[2] * m[0], n[0] * a[1] + n[1] * b[1] + n[2] * m[1]]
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
        let qp = [dn[0] * a[0] + dn[1] * b[0] + dn[2] * m[0], dn[0] * a[1] + dn[1] * b[1] + dn[2] * m[1]];
        let r = [x[0] - p[0], x[1] - p[1]];
        let g = r[0] * qp[0] + r[1] * qp[1];
        let gp = qp[0] * qp[0] + qp[1] * qp[1] + r[0] * qpp[0] + r[1] * qpp[1];
        if !(gp > 0.0) {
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
fn closest_on_element(nodes: &[Point; 6], p: Point) -> (f64, [f64; 2]) {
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
fn element_box(nodes: &[Point; 6]) -> [f64; 4] {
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

/// Point location in a six-node mesh: a uniform bucket grid over element bounding boxes and
/// Newton inversion of the isoparametric map. The locator copies the element coordinates, so
/// it does not borrow the mesh.
#[derive(Debug, Clone)]
pub struct Locator {
    elements: Vec<[Point; 6]>,
    boxes: Vec<[f64; 4]>,
    origin: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: elements whose box overlaps cell `i + nx j` are `items[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    items: Vec<u32>,
    tol: f64,
}

impl Locator {
    /// Build the locator of `mesh` (which must have at least one triangle).
    pub fn new(mesh: &Mesh) -> Self {
        assert!(!mesh.triangles.is_empty(), "cannot locate points in a mesh without triangles");
        let elements: Vec<[Point; 6]> = (0..mesh.triangles.len()).map(|t| element_nodes(mesh, t)).collect();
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
        let mut loc = Self {
            elements,
            boxes,
            origin: [bounds[0], bounds[1]],
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
            tol: LOCATE_TOL,
        };
        for b in &loc.boxes {
            let (i0, j0) = loc.cell_of([b[0], b[1]]);
            let (i1, j1) = loc.cell_of([b[2], b[3]]);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    loc.start[i + nx * j + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            loc.start[c + 1] += loc.start[c];
        }
        let mut fill = loc.start.clone();
        loc.items = vec![0; loc.start[nx * ny]];
        for (e, b) in loc.boxes.iter().enumerate() {
            let (i0, j0) = loc.cell_of([b[0], b[1]]);
            let (i1, j1) = loc.cell_of([b[2], b[3]]);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = i + nx * j;
                    loc.items[fill[c]] = e as u32;
                    fill[c] += 1;
                }
            }
        }
        loc
    }

    /// Number of elements of the mesh located in.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// The cell holding `p`, clamped to the grid.
    fn cell_of(&self, p: Point) -> (usize, usize) {
        let f = |v: f64, o: f64, n: usize| (((v - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        (f(p[0], self.origin[0], self.nx), f(p[1], self.origin[1], self.ny))
    }

    fn cell_items(&self, i: usize, j: usize) -> &[u32] {
        let c = i + self.nx * j;
        &self.items[self.start[c]..self.start[c + 1]]
    }

    /// The element containing `p` and the reference coordinates (ξ, η) of `p` in it, found by
    /// inverting the isoparametric map; `None` if `p` lies in no element (within [`LOCATE_TOL`]).
    pub fn locate(&self, p: Point) -> Option<(usize, [f64; 2])> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (i, j) = self.cell_of(p);
        for &e in self.cell_items(i, j) {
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
            return Location {
                element,
                xi,
                distance: 0.0,
            };
        }
        // A NaN point cannot be measured: give it element 0's centroid rather than fail.
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Location {
                element: 0,
                xi: [1.0 / 3.0; 2],
                distance: f64::INFINITY,
            };
        }
        let (ci, cj) = self.cell_of(p);
        let mut best = Location {
            element: 0,
            xi: [0.0; 2],
            distance: f64::INFINITY,
        };
        let max_ring = self.nx.max(self.ny);
        for r in 0..=max_ring {
            // The cells at Chebyshev distance r from (ci, cj).
            let (i0, i1) = (ci as isize - r as isize, ci as isize + r as isize);
            let (j0, j1) = (cj as isize - r as isize, cj as isize + r as isize);
            for j in j0..=j1 {
                if j < 0 || j >= self.ny as isize {
                    continue;
                }
                let on_edge_row = j == j0 || j == j1;
                let mut i = i0;
                while i <= i1 {
                    if i >= 0 && i < self.nx as isize {
                        for &e in self.cell_items(i as usize, j as usize) {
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
                    }
                    i = if on_edge_row || i == i1 { i + 1 } else { i1 };
                }
            }
            // Elements not yet seen lie outside the block of rings 0..=r: at least r cells away.
            if best.distance <= r as f64 * self.cell {
                break;
            }
        }
        best
    }
}

// ---------------------------------------------------------------------------------------------
// Gas and concentration
// ---------------------------------------------------------------------------------------------

/// The bubble whose surface each node lies on (Henry's law nodes), `None` elsewhere.
pub fn bubble_of_node(mesh: &Mesh) -> Vec<Option<usize>> {
    let mut out = vec![None; mesh.n_nodes()];
    for e in &mesh.boundary_edges {
        if let SideKind::Bubble { index } = mesh.sides[e.side] {
            for &n in &e.nodes {
                out[n] = Some(index);
            }
        }
    }
    out
}

/// Gas content `G_i = w_i a_i π_i` of each bubble.
pub fn bubble_gas(mesh: &Mesh, pi: &[f64]) -> Vec<f64> {
    assert_eq!(pi.len(), mesh.bubbles.len(), "one pressure ratio per bubble");
    (0..mesh.bubbles.len())
        .map(|i| mesh.bubbles[i].weight * measures::bubble_area(mesh, i) * pi[i])
        .collect()
}

/// New bubble pressure ratios keeping each bubble's gas content `w_i a_i π_i` exactly:
/// `π_i^new = w_i a_i^old π_i^old / (w_i a_i^new)`.
pub fn transfer_gas(old: &Mesh, pi_old: &[f64], new: &Mesh) -> Vec<f64> {
    assert_eq!(old.bubbles.len(), new.bubbles.len(), "the meshes must cut the same bubbles");
    let g = bubble_gas(old, pi_old);
    (0..new.bubbles.len())
        .map(|i| g[i] / (new.bubbles[i].weight * measures::bubble_area(new, i)))
        .collect()
}

/// The transferred concentration and what the transfer did.
#[derive(Debug, Clone, PartialEq)]
pub struct ConcentrationTransfer {
    /// Nodal values on the new mesh.
    pub values: Vec<f64>,
    /// `∫ c` on the old mesh.
    pub integral_old: f64,
    /// `∫ c` on the new mesh (equal to `integral_old` to round-off).
    pub integral_new: f64,
    /// `∫ c_old − ∫ I(c)`, with `I(c)` the interpolant with Henry's values imposed: what the
    /// correction puts back.
    pub interpolation_defect: f64,
    /// The correction multiplier λ (c += λ ψ).
    pub lambda: f64,
    /// Largest nodal correction, `|λ|` (0 if every node is on a bubble).
    pub max_correction: f64,
    /// Largest change made by imposing `Φ π_i^new` at the bubble nodes, `max |I(c) − Φ π_i|`.
    pub henry_adjustment: f64,
    /// Largest distance of a new node outside the old mesh (fallback points).
    pub max_outside_distance: f64,
    /// Number of new nodes located by the nearest-element fallback.
    pub fallback_nodes: usize,
    /// Nodes the correction made negative (they were ≥ 0 before it): the guard. Non-zero means
    /// the correction is too large for the field, a sign the meshes or the field are too coarse.
    pub negative_nodes: usize,
    /// Smallest nodal value after the transfer.
    pub min_value: f64,
}

/// Concentration on the new mesh (see [`transfer_concentration_with`]).
pub fn transfer_concentration(old: &Mesh, c_old: &[f64], new: &Mesh, phi: f64, pi_new: &[f64]) -> Vec<f64> {
    transfer_concentration_with(&Locator::new(old), old, c_old, new, phi, pi_new).values
}

/// Concentration on the new mesh with diagnostics, locating in `locator` (built from `old`).
///
/// 1. `I(c)`: the old P2 field evaluated at each new node (nearest point of the old mesh for
///    nodes a hair outside it);
/// 2. Henry's law at the bubble nodes of bubble i: `c = Φ π_new[i]`;
/// 3. `c += λ ψ`, ψ = 1 at the nodes off the bubbles and 0 on them, `λ = (∫c_old − ∫I(c))/∫ψ`,
///    so `∫_new c = ∫_old c` to round-off (both integrals with [`measures::integrate_p2`],
///    exact for P2 fields on the isoparametric geometry).
pub fn transfer_concentration_with(
    locator: &Locator,
    old: &Mesh,
    c_old: &[f64],
    new: &Mesh,
    phi: f64,
    pi_new: &[f64],
) -> ConcentrationTransfer {
    assert_eq!(c_old.len(), old.n_nodes(), "one concentration per old node");
    assert_eq!(pi_new.len(), new.bubbles.len(), "one pressure ratio per bubble");
    assert_eq!(locator.n_elements(), old.triangles.len(), "the locator is not the old mesh's");
    let locations: Vec<Location> = new.nodes.par_iter().map(|&p| locator.locate_nearest(p)).collect();
    let mut c: Vec<f64> = locations
        .iter()
        .map(|l| {
            let tri = &old.triangles[l.element];
            let v = p2_values(l.xi);
            (0..6).map(|k| v[k] * c_old[tri[k]]).sum()
        })
        .collect();
    let bubble = bubble_of_node(new);
    let mut henry_adjustment: f64 = 0.0;
    for (n, b) in bubble.iter().enumerate() {
        if let Some(i) = *b {
            let h = phi * pi_new[i];
            henry_adjustment = henry_adjustment.max((c[n] - h).abs());
            c[n] = h;
        }
    }
    let psi: Vec<f64> = bubble.iter().map(|b| if b.is_some() { 0.0 } else { 1.0 }).collect();
    let integral_old = measures::integrate_p2(old, c_old);
    let integral_interp = measures::integrate_p2(new, &c);
    let psi_integral = measures::integrate_p2(new, &psi);
    let interpolation_defect = integral_old - integral_interp;
    let before = c.clone();
    let mut lambda = 0.0;
    if psi_integral > 0.0 {
        lambda = interpolation_defect / psi_integral;
        for (v, s) in c.iter_mut().zip(&psi) {
            *v += lambda * s;
        }
        // One polishing pass takes out the rounding of the first (it changes λ by ~1e-16 relative).
        let residual = integral_old - measures::integrate_p2(new, &c);
        let extra = residual / psi_integral;
        for (v, s) in c.iter_mut().zip(&psi) {
            *v += extra * s;
        }
        lambda += extra;
    }
    let negative_nodes = before.iter().zip(&c).filter(|(b, a)| **b >= 0.0 && **a < 0.0).count();
    let integral_new = measures::integrate_p2(new, &c);
    ConcentrationTransfer {
        min_value: c.iter().copied().fold(f64::INFINITY, f64::min),
        values: c,
        integral_old,
        integral_new,
        interpolation_defect,
        lambda,
        max_correction: if psi.iter().any(|&s| s > 0.0) { lambda.abs() } else { 0.0 },
        henry_adjustment,
        max_outside_distance: locations.iter().map(|l| l.distance).fold(0.0, f64::max),
        fallback_nodes: locations.iter().filter(|l| l.distance > 0.0).count(),
        negative_nodes,
    }
}

// ---------------------------------------------------------------------------------------------
// Configuration tensor
// ---------------------------------------------------------------------------------------------

/// Smallest eigenvalue of a symmetric 2×2 tensor stored as `[xx, xy, yy]`.
pub fn min_eigenvalue(a: &[f64; 3]) -> f64 {
    min_eigenvalue_2(&[[a[0], a[1]], [a[1], a[2]]])
}

/// The old quadrature points as a cloud for convex (maximum-entropy) interpolation.
///
/// For a point `x` in old element `e`, the candidates are the quadrature points of the vertex
/// star of `e` (every element sharing a vertex with it; for an interior element their hull
/// covers `e`). The weights are the local maximum-entropy coordinates of Arroyo & Ortiz (2006):
///
/// `p_j ∝ exp(−γ |x_j − x|²/area_e + μ·(x_j − x)/√area_e)`,
///
/// with μ ∈ ℝ² found by Newton's method on the convex dual `log Σ_j exp(…)` so that
/// `Σ p_j x_j = x`. The weights are positive and sum to one (a convex combination), reproduce
/// constants exactly and linear fields exactly where `x` is inside the hull of the candidates;
/// outside that hull (the thin layers next to the domain boundary that no convex scheme on
/// quadrature points can reach) the iteration drives the weights onto the nearest face of the
/// hull, a first-order but still convex approximation.
#[derive(Debug, Clone)]
pub struct QuadratureCloud {
    points: Vec<Point>,
    area: Vec<f64>,
    star_start: Vec<usize>,
    star: Vec<usize>,
    per_element: usize,
}

impl QuadratureCloud {
    /// The cloud of the points of `quadrature::triangle(TENSOR_RULE_DEGREE)` on `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
        let per_element = rule.len();
        let mut points = Vec::with_capacity(per_element * mesh.triangles.len());
        let mut area = Vec::with_capacity(mesh.triangles.len());
        for t in 0..mesh.triangles.len() {
            let nodes = element_nodes(mesh, t);
            let mut a = 0.0;
            for (xi, w) in rule.points.iter().zip(&rule.weights) {
                let (x, j) = map_and_jacobian(&nodes, *xi);
                points.push(x);
                a += w * (j[0][0] * j[1][1] - j[0][1] * j[1][0]);
            }
            area.push(a);
        }
        // Vertex -> elements, then the vertex star of each element.
        let mut v_start = vec![0usize; mesh.n_vertices + 1];
        for tri in &mesh.triangles {
            for &v in &tri[..3] {
                v_start[v + 1] += 1;
            }
        }
        for v in 0..mesh.n_vertices {
            v_start[v + 1] += v_start[v];
        }
        let mut fill = v_start.clone();
        let mut v_elems = vec![0usize; v_start[mesh.n_vertices]];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in &tri[..3] {
                v_elems[fill[v]] = t;
                fill[v] += 1;
            }
        }
        let mut star_start = Vec::with_capacity(mesh.triangles.len() + 1);
        let mut star = Vec::new();
        star_start.push(0);
        let mut buf = Vec::new();
        for tri in &mesh.triangles {
            buf.clear();
            for &v in &tri[..3] {
                buf.extend_from_slice(&v_elems[v_start[v]..v_start[v + 1]]);
            }
            buf.sort_unstable();
            buf.dedup();
            star.extend_from_slice(&buf);
            star_start.push(star.len());
        }
        Self {
            points,
            area,
            star_start,
            star,
            per_element,
        }
    }

    /// Number of quadrature points per element.
    pub fn per_element(&self) -> usize {
        self.per_element
    }

    /// Convex weights for the value at `x`, located in old element `element`: the pairs
    /// (old quadrature point index `6e + q`, weight) are written to `out`, weights ≥ 0 summing
    /// to 1. Returns whether the first-moment condition `Σ p_j x_j = x` was met (linear fields
    /// reproduced), false for points outside the hull of the candidates.
    pub fn stencil(&self, element: usize, x: Point, out: &mut Vec<(usize, f64)>) -> bool {
        out.clear();
        let scale = self.area[element].sqrt();
        let mut u: Vec<[f64; 2]> = Vec::with_capacity(96);
        let mut prior: Vec<f64> = Vec::with_capacity(96);
        let gamma = LME_LOCALITY;
        for &f in &self.star[self.star_start[element]..self.star_start[element + 1]] {
            for q in 0..self.per_element {
                let j = f * self.per_element + q;
                let d = [(self.points[j][0] - x[0]) / scale, (self.points[j][1] - x[1]) / scale];
                let a = -gamma * (d[0] * d[0] + d[1] * d[1]);
                if a >= -LME_CUTOFF || f == element {
                    out.push((j, 0.0));
                    u.push(d);
                    prior.push(a);
                }
            }
        }
        // F(μ) = log Σ exp(a_j + μ·u_j); ∇F = Σ p_j u_j = r; ∇²F = Σ p_j u_j u_jᵀ − r rᵀ.
        let eval = |mu: [f64; 2], p: &mut [(usize, f64)]| -> (f64, [f64; 2], [f64; 3]) {
            let mut m = f64::NEG_INFINITY;
            for (a, d) in prior.iter().zip(&u) {
                m = m.max(a + mu[0] * d[0] + mu[1] * d[1]);
            }
            let mut z = 0.0;
            let (mut r, mut s) = ([0.0; 2], [0.0; 3]);
            for ((a, d), pj) in prior.iter().zip(&u).zip(p.iter_mut()) {
                let e = (a + mu[0] * d[0] + mu[1] * d[1] - m).exp();
                pj.1 = e;
                z += e;
                r[0] += e * d[0];
                r[1] += e * d[1];
                s[0] += e * d[0] * d[0];
                s[1] += e * d[0] * d[1];
                s[2] += e * d[1] * d[1];
            }
            for pj in p.iter_mut() {
                pj.1 /= z;
            }
            let r = [r[0] / z, r[1] / z];
            let h = [s[0] / z - r[0] * r[0], s[1] / z - r[0] * r[1], s[2] / z - r[1] * r[1]];
            (m + z.ln(), r, h)
        };
        let mut mu = [0.0; 2];
        let (mut f, mut r, mut h) = eval(mu, out);
        let mut converged = false;
        for _ in 0..LME_MAX_ITERATIONS {
            if r[0].hypot(r[1]) <= LME_TOL {
                converged = true;
                break;
            }
            let det = h[0] * h[2] - h[1] * h[1];
            if !(det > 1e-300) {
                break;
            }
            let mut d = [-(h[2] * r[0] - h[1] * r[1]) / det, -(-h[1] * r[0] + h[0] * r[1]) / det];
            let len = d[0].hypot(d[1]);
            if len > 50.0 {
                d = [d[0] * 50.0 / len, d[1] * 50.0 / len];
            }
            let slope = r[0] * d[0] + r[1] * d[1];
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                let trial = [mu[0] + t * d[0], mu[1] + t * d[1]];
                let (ft, rt, ht) = eval(trial, out);
                if ft <= f + 1e-4 * t * slope {
                    (mu, f, r, h) = (trial, ft, rt, ht);
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                // Restore the weights of the current μ and stop (no further decrease possible).
                (f, r, h) = eval(mu, out);
                break;
            }
        }
        let _ = (f, h);
        converged || r[0].hypot(r[1]) <= LME_TOL
    }
}

/// The transferred configuration tensor and what the transfer did.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorTransfer {
    /// `[xx, xy, yy]` at each point of each new element (element-major).
    pub values: Vec<[f64; 3]>,
    /// Smallest eigenvalue over the old values.
    pub min_eigenvalue_old: f64,
    /// Smallest eigenvalue over the new values (≥ `min_eigenvalue_old` up to rounding).
    pub min_eigenvalue_new: f64,
    /// New points outside the hull of their candidate old points (linear fields not reproduced
    /// there: next to the domain boundary).
    pub outside_hull: usize,
    /// Largest distance of a new point outside the old mesh.
    pub max_outside_distance: f64,
    /// Number of new points located by the nearest-element fallback.
    pub fallback_points: usize,
}

/// Configuration tensor on the new mesh (see [`transfer_tensor_with`]).
pub fn transfer_tensor(old: &Mesh, a_old: &[[f64; 3]], new: &Mesh) -> Vec<[f64; 3]> {
    transfer_tensor_with(&Locator::new(old), &QuadratureCloud::new(old), a_old, new).values
}

/// Configuration tensor on the new mesh: each new quadrature point is located in the old mesh
/// and given the convex combination of old quadrature values of [`QuadratureCloud::stencil`].
pub fn transfer_tensor_with(
    locator: &Locator,
    cloud: &QuadratureCloud,
    a_old: &[[f64; 3]],
    new: &Mesh,
) -> TensorTransfer {
    let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
    let nq = rule.len();
    assert_eq!(nq, cloud.per_element(), "the cloud and the rule disagree");
    assert_eq!(
        a_old.len(),
        nq * locator.n_elements(),
        "one tensor per quadrature point of each old element"
    );
    struct Point6 {
        a: Vec<[f64; 3]>,
        outside_hull: usize,
        distance: f64,
        fallback: usize,
    }
    let per_element: Vec<Point6> = (0..new.triangles.len())
        .into_par_iter()
        .map_init(Vec::new, |stencil, t| {
            let nodes = element_nodes(new, t);
            let mut out = Point6 {
                a: Vec::with_capacity(nq),
                outside_hull: 0,
                distance: 0.0,
                fallback: 0,
            };
            for xi in &rule.points {
                let (x, _) = map_and_jacobian(&nodes, *xi);
                let loc = locator.locate_nearest(x);
                if loc.distance > 0.0 {
                    out.fallback += 1;
                    out.distance = out.distance.max(loc.distance);
                }
                if !cloud.stencil(loc.element, x, stencil) {
                    out.outside_hull += 1;
                }
                let mut v = [0.0; 3];
                for &(j, w) in stencil.iter() {
                    for c in 0..3 {
                        v[c] += w * a_old[j][c];
                    }
                }
                out.a.push(v);
            }
            out
        })
        .collect();
    let mut values = Vec::with_capacity(nq * new.triangles.len());
    let (mut outside_hull, mut max_outside_distance, mut fallback_points) = (0, 0.0f64, 0);
    for p in per_element {
        values.extend_from_slice(&p.a);
        outside_hull += p.outside_hull;
        max_outside_distance = max_outside_distance.max(p.distance);
        fallback_points += p.fallback;
    }
    let min_of = |v: &[[f64; 3]]| v.iter().map(min_eigenvalue).fold(f64::INFINITY, f64::min);
    TensorTransfer {
        min_eigenvalue_old: min_of(a_old),
        min_eigenvalue_new: min_of(&values),
        values,
        outside_hull,
        max_outside_distance,
        fallback_points,
    }
}

// ---------------------------------------------------------------------------------------------
// Everything at once
// ---------------------------------------------------------------------------------------------

/// The fields a remesh carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Fields {
    /// Gas concentration, one value per node.
    pub c: Vec<f64>,
    /// Configuration tensor `[xx, xy, yy]` per quadrature point (rule of degree
    /// [`TENSOR_RULE_DEGREE`]), element-major.
    pub a: Vec<[f64; 3]>,
    /// Bubble pressure ratios π_i.
    pub pi: Vec<f64>,
}

/// Diagnostics of [`transfer_fields`].
#[derive(Debug, Clone, PartialEq)]
pub struct TransferReport {
    /// Largest distance outside the old mesh of a new node or quadrature point.
    pub max_outside_distance: f64,
    /// New nodes and quadrature points located by the nearest-element fallback.
    pub fallback_points: usize,
    /// Concentration correction multiplier λ.
    pub lambda: f64,
    /// Largest nodal correction |λ|.
    pub max_correction: f64,
    /// `∫ c_old − ∫ I(c)` before the correction.
    pub interpolation_defect: f64,
    /// Largest change made by imposing Henry's law with the new π at the bubble nodes.
    pub henry_adjustment: f64,
    /// Nodes made negative by the correction (should be 0).
    pub negative_nodes: usize,
    /// `∫ c` old and new.
    pub c_integral: [f64; 2],
    /// Per-bubble gas content `w_i a_i π_i`, old and new.
    pub bubble_gas_old: Vec<f64>,
    /// See `bubble_gas_old`.
    pub bubble_gas_new: Vec<f64>,
    /// Total gas `∫ c + Σ G_i`, old and new.
    pub gas: [f64; 2],
    /// Smallest eigenvalue of A, old and new.
    pub min_eigenvalue: [f64; 2],
    /// New quadrature points where linear fields are not reproduced (next to the boundary).
    pub tensor_outside_hull: usize,
}

/// Move all the fields from `old` to `new`, with Henry's constant `phi`: gas first (the new π
/// fix Henry's values on the arcs), then the concentration, then the tensor.
pub fn transfer_fields(old: &Mesh, fields: &Fields, new: &Mesh, phi: f64) -> (Fields, TransferReport) {
    let locator = Locator::new(old);
    let cloud = QuadratureCloud::new(old);
    let pi = transfer_gas(old, &fields.pi, new);
    let conc = transfer_concentration_with(&locator, old, &fields.c, new, phi, &pi);
    let tensor = transfer_tensor_with(&locator, &cloud, &fields.a, new);
    let bubble_gas_old = bubble_gas(old, &fields.pi);
    let bubble_gas_new = bubble_gas(new, &pi);
    let report = TransferReport {
        max_outside_distance: conc.max_outside_distance.max(tensor.max_outside_distance),
        fallback_points: conc.fallback_nodes + tensor.fallback_points,
        lambda: conc.lambda,
        max_correction: conc.max_correction,
        interpolation_defect: conc.interpolation_defect,
        henry_adjustment: conc.henry_adjustment,
        negative_nodes: conc.negative_nodes,
        c_integral: [conc.integral_old, conc.integral_new],
        gas: [
            conc.integral_old + bubble_gas_old.iter().sum::<f64>(),
            conc.integral_new + bubble_gas_new.iter().sum::<f64>(),
        ],
        bubble_gas_old,
        bubble_gas_new,
        min_eigenvalue: [tensor.min_eigenvalue_old, tensor.min_eigenvalue_new],
        tensor_outside_hull: tensor.outside_hull,
    };
    (
        Fields {
            c: conc.values,
            a: tensor.values,
            pi,
        },
        report,
    )
}
