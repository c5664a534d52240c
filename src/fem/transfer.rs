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
//! * **Configuration tensor** ([`transfer_tensor`]): it must stay symmetric positive definite
//!   and its stress peaks must not be smeared. The default ([`TensorScheme::P2Log`]) locates
//!   each new quadrature point in an old element and evaluates there the quadratic through
//!   that element's six old values of `log A` (the degree-4 rule has six points, unisolvent
//!   for P2), then takes `exp`: SPD for any weights, exact for fields whose logarithm is
//!   quadratic, and third-order accurate for smooth fields, so a peak keeps its height (on a
//!   Gaussian peak four elements wide it loses 0.04 % where the convex transfer loses
//!   3–5 %). A value whose eigenvalues leave the band of its element's old eigenvalues
//!   (widened by [`BAND_WIDENING`] of the band and by [`PEAK_OVERSHOOT`]) is replaced by the
//!   convex value below and counted. The convex transfer ([`TensorScheme::Convex`]) makes each
//!   new value a *convex* combination of old values, so it stays SPD exactly (SPD matrices
//!   form a convex cone) and its smallest eigenvalue is at least the smallest one of the
//!   values combined (λ_min is concave). Its weights are local maximum-entropy (LME)
//!   coordinates over the old quadrature points of the vertex star of the old element that
//!   contains the point (see [`QuadratureCloud`]): non-negative, summing to one, smooth, and
//!   reproducing linear fields exactly wherever the point lies inside the hull of those
//!   points. Being an average over about a star, it lowers every peak by a few per cent.
//!
//! Points are found in the old mesh by a [`Locator`] (bucket grid, Newton inversion of the
//! isoparametric map, nearest-element fallback for the points a hair outside the old domain).
//! [`transfer_fields`] does everything with one locator and returns a [`TransferReport`].
//!
//! # Which meshes
//!
//! The transfer is written once for the symmetry cell's [`Mesh`] and the torus of a periodic
//! foam ([`PeriodicMesh`]). What it asks of a mesh is [`TransferMesh`] on top of
//! [`DiffusionMesh`] (elements, their node positions in the element's frame, the nodes of
//! each bubble, bubble weights): node positions, vertices, the whole area of each bubble, and
//! the frame of each node slot; what it asks of a locator is [`PointLocator`] ([`Locator`] on
//! the plane, [`TorusLocator`] on the torus). On the torus:
//!
//! * **Gas.** Every bubble is whole, `w_i = 1`, and `a_i` is the area enclosed by its P2
//!   boundary ([`PeriodicMesh::bubble_area`]), so `π_i^new = π_i^old a_i^old / a_i^new`.
//! * **Integrals** of a P2 field ([`measures::integrate_p2`], generic over [`DiffusionMesh`])
//!   are sums over the elements in their unwrapped frames: the integral over the fluid of
//!   one cell, which the correction `λ ψ` keeps as on the plane.
//! * **Evaluation through any image.** An element `e` of the old mesh sits in its unwrapped
//!   frame, `x_e(ξ) = Σ_k φ_k(ξ) (X_{n_k} + s_k·L)`. A new point `p` (a node reduced to the
//!   cell, or a quadrature point of a new element in that element's frame) is found through
//!   the image `p + kL` that lies in some `x_e(T̂)`: `x_e(ξ) = p + kL`. Every old field is
//!   periodic and indexed on the torus (nodal values `c_{n_k}`, six tensors per element), so
//!   its value at `p` is its value at `p + kL`, `Σ_k φ_k(ξ) c_{n_k}` or the quadratic through
//!   the element's six tensors at ξ: it depends on `(e, ξ)` alone, never on `k`. The P2
//!   transfers of `c` and of `A` are therefore the plane's, unchanged.
//! * **Convex weights measure positions**, `|x_j − x|` between the new point and old
//!   quadrature points, so both must be in one frame: the locator returns the image
//!   `p + kL` with the location ([`PointLocator::locate_nearest_in_frame`]), and the
//!   [`QuadratureCloud`] stores the star of `e` in `e`'s frame: a neighbour `f` sharing vertex
//!   `v` (at shift `s_e` in `e`'s frame and `s_f` in `f`'s) enters with its points moved by
//!   `(s_e − s_f)·L`, the move that makes the two frames agree about `v`. (On a cell so small
//!   that `f` touches `e` through two different images, it enters twice, once per image: two
//!   different sets of points of the plane.) The weights depend on differences of positions
//!   only, so they are the same for any translate of the two meshes, to rounding; a
//!   test on translated meshes ([`PeriodicMesh::translated`]) checks exactly that.

use super::basis::p2_values;
use super::diffusion::DiffusionMesh;
use super::domain::Point;
use super::locate::map_and_jacobian;
pub use super::locate::{LOCATE_TOL, Location, Locator, PointLocator, TorusLocator};
use super::mesh::Mesh;
use super::torus_mesh::PeriodicMesh;
use super::{measures, quadrature};
use crate::geom::sym2::{self, min_eigenvalue};
use rayon::prelude::*;

/// Degree of the triangle rule whose points carry the configuration tensor (6 points).
pub const TENSOR_RULE_DEGREE: usize = 4;

/// Locality γ of the maximum-entropy weights: the prior is `exp(−γ |x − x_j|² / ā(x))`, with
/// `ā` the local element area (P1 interpolant of the mean area of the elements around each
/// vertex, so the weights are continuous across elements). With the 6-point rule the
/// nearest-neighbour spacing of quadrature points is about `0.5 √ā`, so γ = 40 gives
/// `β·spacing² ≈ 10`: local, close to piecewise-linear interpolation on the Delaunay
/// triangulation of the points (the γ → ∞ limit), so that a transfer onto the same mesh changes
/// a smooth field by only ~1e-5 of its second differences (less smearing per remesh); smaller γ
/// is smoother but more diffusive (γ = 8: ten times the identity error).
pub const LME_LOCALITY: f64 = 40.0;

/// Prior exponents beyond this are dropped from a stencil (weight below e⁻⁴⁰ relative).
const LME_CUTOFF: f64 = 40.0;
/// Newton iterations of the LME dual problem.
const LME_MAX_ITERATIONS: usize = 40;
/// Convergence of the LME first-moment condition `|Σ p_j (x_j − x)| / √ā`.
const LME_TOL: f64 = 1e-13;
/// Size of the LME tilt |μ| taken to mean the point is outside the hull of its candidates.
const LME_MAX_TILT: f64 = 500.0;

// ---------------------------------------------------------------------------------------------
// What the transfer needs of a mesh
// ---------------------------------------------------------------------------------------------

/// What the transfer needs of a mesh, beyond the elements and bubble nodes of
/// [`DiffusionMesh`] (see the [module documentation](self), "Which meshes").
pub trait TransferMesh: DiffusionMesh + Sync {
    /// The point locator of the mesh.
    type Locator: PointLocator;
    /// A locator of this mesh's elements.
    fn locator(&self) -> Self::Locator;
    /// Node positions (on the torus reduced to the fundamental cell: each is the position of
    /// one image of the node).
    fn nodes(&self) -> &[Point];
    /// Number of vertices (the nodes `0..n_vertices`, the corners of the elements).
    fn n_vertices(&self) -> usize;
    /// The whole area `a_b` of bubble `b` enclosed by its discrete boundary (so that its gas
    /// content is `w_b a_b π_b`, `w_b` = [`DiffusionMesh::bubble_weight`]).
    fn bubble_area(&self, b: usize) -> f64;
    /// The lattice shift of node slot `k` of element `t` in the element's frame: the element
    /// uses the node at `nodes[tri[k]] + shift_vector(shift)`. Always `[0, 0]` on the plane.
    fn frame_shift(&self, t: usize, k: usize) -> [i32; 2];
    /// The lattice vector `i L1 + j L2` of a shift `[i, j]` (only asked for shifts that
    /// [`TransferMesh::frame_shift`] can make non-zero).
    fn shift_vector(&self, s: [i32; 2]) -> Point;
}

impl TransferMesh for Mesh {
    type Locator = Locator;

    fn locator(&self) -> Locator {
        Locator::new(self)
    }

    fn nodes(&self) -> &[Point] {
        &self.nodes
    }

    fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    fn bubble_area(&self, b: usize) -> f64 {
        measures::bubble_area(self, b)
    }

    fn frame_shift(&self, _: usize, _: usize) -> [i32; 2] {
        [0, 0]
    }

    fn shift_vector(&self, _: [i32; 2]) -> Point {
        [0.0, 0.0]
    }
}

impl TransferMesh for PeriodicMesh {
    type Locator = TorusLocator;

    fn locator(&self) -> TorusLocator {
        TorusLocator::new(self)
    }

    fn nodes(&self) -> &[Point] {
        &self.nodes
    }

    fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    fn bubble_area(&self, b: usize) -> f64 {
        PeriodicMesh::bubble_area(self, b)
    }

    fn frame_shift(&self, t: usize, k: usize) -> [i32; 2] {
        self.shifts[t][k]
    }

    fn shift_vector(&self, s: [i32; 2]) -> Point {
        self.lattice.shift(s)
    }
}

// ---------------------------------------------------------------------------------------------
// Gas and concentration
// ---------------------------------------------------------------------------------------------

/// The bubble whose surface each node lies on (Henry's law nodes), `None` elsewhere.
pub fn bubble_of_node<M: DiffusionMesh + ?Sized>(mesh: &M) -> Vec<Option<usize>> {
    let mut out = vec![None; mesh.n_nodes()];
    mesh.for_each_bubble_edge(&mut |b, nodes| {
        for n in nodes {
            out[n] = Some(b);
        }
    });
    out
}

/// Gas content `G_i = w_i a_i π_i` of each bubble.
pub fn bubble_gas<M: TransferMesh + ?Sized>(mesh: &M, pi: &[f64]) -> Vec<f64> {
    assert_eq!(pi.len(), mesh.n_bubbles(), "one pressure ratio per bubble");
    (0..mesh.n_bubbles())
        .map(|i| mesh.bubble_weight(i) * mesh.bubble_area(i) * pi[i])
        .collect()
}

/// New bubble pressure ratios keeping each bubble's gas content `w_i a_i π_i` exactly:
/// `π_i^new = w_i a_i^old π_i^old / (w_i a_i^new)`.
pub fn transfer_gas<M: TransferMesh + ?Sized>(old: &M, pi_old: &[f64], new: &M) -> Vec<f64> {
    assert_eq!(old.n_bubbles(), new.n_bubbles(), "the meshes must cut the same bubbles");
    let g = bubble_gas(old, pi_old);
    (0..new.n_bubbles())
        .map(|i| g[i] / (new.bubble_weight(i) * new.bubble_area(i)))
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
pub fn transfer_concentration<M: TransferMesh + ?Sized>(
    old: &M,
    c_old: &[f64],
    new: &M,
    phi: f64,
    pi_new: &[f64],
) -> Vec<f64> {
    transfer_concentration_with(&old.locator(), old, c_old, new, phi, pi_new).values
}

/// Concentration on the new mesh with diagnostics, locating in `locator` (built from `old`).
///
/// 1. `I(c)`: the old P2 field evaluated at each new node (nearest point of the old mesh for
///    nodes a hair outside it);
/// 2. Henry's law at the bubble nodes of bubble i: `c = Φ π_new[i]`;
/// 3. `c += λ ψ`, ψ = 1 at the nodes off the bubbles and 0 on them, `λ = (∫c_old − ∫I(c))/∫ψ`,
///    so `∫_new c = ∫_old c` to round-off (both integrals with [`measures::integrate_p2`],
///    exact for P2 fields on the isoparametric geometry).
pub fn transfer_concentration_with<L: PointLocator + ?Sized, M: TransferMesh + ?Sized>(
    locator: &L,
    old: &M,
    c_old: &[f64],
    new: &M,
    phi: f64,
    pi_new: &[f64],
) -> ConcentrationTransfer {
    assert_eq!(c_old.len(), old.n_nodes(), "one concentration per old node");
    assert_eq!(pi_new.len(), new.n_bubbles(), "one pressure ratio per bubble");
    assert_eq!(
        locator.n_elements(),
        old.triangles().len(),
        "the locator is not the old mesh's"
    );
    let locations: Vec<Location> = new.nodes().par_iter().map(|&p| locator.locate_nearest(p)).collect();
    let mut c: Vec<f64> = locations
        .iter()
        .map(|l| {
            let tri = &old.triangles()[l.element];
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
        // One polishing pass takes out the rounding left by the first (a change of c ~ 1e-16).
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
        max_correction: if psi.iter().any(|&s| s > 0.0) {
            lambda.abs()
        } else {
            0.0
        },
        henry_adjustment,
        max_outside_distance: locations.iter().map(|l| l.distance).fold(0.0, f64::max),
        fallback_nodes: locations.iter().filter(|l| l.distance > 0.0).count(),
        negative_nodes,
    }
}

// ---------------------------------------------------------------------------------------------
// Configuration tensor
// ---------------------------------------------------------------------------------------------

/// The old quadrature points as a cloud for convex (maximum-entropy) interpolation.
///
/// For a point `x` in old element `e`, the candidates are the quadrature points of the vertex
/// star of `e` (every element sharing a vertex with it; for an interior element their hull
/// covers `e`). The weights are the local maximum-entropy coordinates of Arroyo & Ortiz (2006):
///
/// `p_j ∝ exp(−γ |x_j − x|²/ā + μ·(x_j − x)/√ā)`, ā the local element area,
///
/// with μ ∈ ℝ² found by Newton's method on the convex dual `log Σ_j exp(…)` so that
/// `Σ p_j x_j = x`. The weights are positive and sum to one (a convex combination), reproduce
/// constants exactly and linear fields exactly where `x` is inside the hull of the candidates.
///
/// Where Newton's method stops (|μ| unbounded: `x` outside the hull, or inside it only through
/// far candidates, e.g. across the chord of a bubble arc), the limits of the LME weights are
/// taken instead: the barycentric weights of the Delaunay triangle of candidates containing
/// `x` (found by brute force, at most three non-zero weights, linear fields still exact), or,
/// outside the hull, the linear weights on the nearest hull edge at the projection of `x`.
/// That last case is the thin layer next to the domain boundary (within ≈ 0.1 h of it, a few
/// per cent of the points) that no convex combination of quadrature values can reach; there a
/// linear field is off by |∇A| times the distance to the hull.
#[derive(Debug, Clone)]
pub struct QuadratureCloud {
    points: Vec<Point>,
    /// Vertices of each element, and the mean area of the elements around each vertex: the
    /// P1 interpolant of the latter is the (continuous) local length scale squared.
    corners: Vec<[usize; 3]>,
    vertex_area: Vec<f64>,
    star_start: Vec<usize>,
    /// The star of each element: (element, the vector that moves its frame onto the frame of
    /// the element whose star it is; zero on the plane).
    star: Vec<(usize, Point)>,
    per_element: usize,
    locality: f64,
}

impl QuadratureCloud {
    /// The cloud of the points of `quadrature::triangle(TENSOR_RULE_DEGREE)` on `mesh`, with
    /// the default locality [`LME_LOCALITY`].
    pub fn new<M: TransferMesh + ?Sized>(mesh: &M) -> Self {
        Self::with_locality(mesh, LME_LOCALITY)
    }

    /// As [`new`](Self::new) with locality γ (> 0; larger is more local, γ → ∞ is piecewise
    /// linear interpolation on the Delaunay triangulation of the points).
    ///
    /// The points are in their elements' frames; on the torus the star of an element holds
    /// each neighbour with the lattice vector that moves it into the element's frame (the
    /// difference of the shifts of a vertex they share), so a star is one connected patch of
    /// the plane.
    pub fn with_locality<M: TransferMesh + ?Sized>(mesh: &M, locality: f64) -> Self {
        assert!(
            locality > 0.0 && locality.is_finite(),
            "locality must be positive, got {locality}"
        );
        let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
        let per_element = rule.len();
        let triangles = mesh.triangles();
        let n_vertices = mesh.n_vertices();
        let mut points = Vec::with_capacity(per_element * triangles.len());
        let mut area = Vec::with_capacity(triangles.len());
        for t in 0..triangles.len() {
            let nodes = mesh.element_nodes(t);
            let mut a = 0.0;
            for (xi, w) in rule.points.iter().zip(&rule.weights) {
                let (x, j) = map_and_jacobian(&nodes, *xi);
                points.push(x);
                a += w * (j[0][0] * j[1][1] - j[0][1] * j[1][0]);
            }
            area.push(a);
        }
        // Vertex -> (element, slot), then the vertex star of each element.
        let mut v_start = vec![0usize; n_vertices + 1];
        for tri in triangles {
            for &v in &tri[..3] {
                v_start[v + 1] += 1;
            }
        }
        for v in 0..n_vertices {
            v_start[v + 1] += v_start[v];
        }
        let mut vertex_area = vec![0.0; n_vertices];
        for (tri, a) in triangles.iter().zip(&area) {
            for &v in &tri[..3] {
                vertex_area[v] += a;
            }
        }
        for v in 0..n_vertices {
            let n = v_start[v + 1] - v_start[v];
            if n > 0 {
                vertex_area[v] /= n as f64;
            }
        }
        let mut fill = v_start.clone();
        let mut v_elems = vec![(0usize, 0usize); v_start[n_vertices]];
        for (t, tri) in triangles.iter().enumerate() {
            for (k, &v) in tri[..3].iter().enumerate() {
                v_elems[fill[v]] = (t, k);
                fill[v] += 1;
            }
        }
        let mut star_start = Vec::with_capacity(triangles.len() + 1);
        let mut star = Vec::new();
        star_start.push(0);
        let mut buf: Vec<(usize, [i32; 2])> = Vec::new();
        for (e, tri) in triangles.iter().enumerate() {
            buf.clear();
            for k in 0..3 {
                // Vertex tri[k] sits at shift s_e in e's frame and s_f in f's, so f's frame
                // moved by s_e − s_f is e's frame about that vertex.
                let s_e = mesh.frame_shift(e, k);
                for &(f, j) in &v_elems[v_start[tri[k]]..v_start[tri[k] + 1]] {
                    let s_f = mesh.frame_shift(f, j);
                    buf.push((f, [s_e[0] - s_f[0], s_e[1] - s_f[1]]));
                }
            }
            buf.sort_unstable();
            buf.dedup();
            star.extend(buf.iter().map(|&(f, s)| {
                let offset = if s == [0, 0] { [0.0, 0.0] } else { mesh.shift_vector(s) };
                (f, offset)
            }));
            star_start.push(star.len());
        }
        Self {
            points,
            corners: triangles.iter().map(|t| [t[0], t[1], t[2]]).collect(),
            vertex_area,
            star_start,
            star,
            per_element,
            locality,
        }
    }

    /// Number of quadrature points per element.
    pub fn per_element(&self) -> usize {
        self.per_element
    }

    /// Convex weights for the value at `x`, located in the old mesh at `at` (from
    /// [`PointLocator::locate_nearest_in_frame`], `x` in the frame of `at.element`): the pairs
    /// (old quadrature point index `6e + q`, weight) are written to `out`, weights ≥ 0 summing
    /// to 1. Returns whether the first-moment condition `Σ p_j x_j = x` holds (linear fields
    /// reproduced): false only for points outside the hull of the candidates, which get the
    /// nearest point of the hull.
    pub fn stencil(&self, at: &Location, x: Point, out: &mut Vec<(usize, f64)>) -> bool {
        out.clear();
        let element = at.element;
        let l = [1.0 - at.xi[0] - at.xi[1], at.xi[0], at.xi[1]];
        let c = &self.corners[element];
        let scale = (0..3).map(|k| l[k] * self.vertex_area[c[k]]).sum::<f64>().sqrt();
        let mut u: Vec<[f64; 2]> = Vec::with_capacity(96);
        let mut prior: Vec<f64> = Vec::with_capacity(96);
        let gamma = self.locality;
        for &(f, offset) in &self.star[self.star_start[element]..self.star_start[element + 1]] {
            for q in 0..self.per_element {
                let j = f * self.per_element + q;
                let p = if offset == [0.0, 0.0] {
                    self.points[j]
                } else {
                    [self.points[j][0] + offset[0], self.points[j][1] + offset[1]]
                };
                let d = [(p[0] - x[0]) / scale, (p[1] - x[1]) / scale];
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
            if det.is_nan() || det <= 1e-300 {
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
                // Armijo on F, or (near the solution, where F's decrease is below its rounding)
                // a smaller first-moment residual.
                if ft <= f + 1e-4 * t * slope || rt[0].hypot(rt[1]) < 0.5 * r[0].hypot(r[1]) {
                    (mu, f, r, h) = (trial, ft, rt, ht);
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            // μ grows without bound only when x is outside the hull (or within ~1/|μ| of it).
            if accepted && mu[0].hypot(mu[1]) > LME_MAX_TILT {
                break;
            }
            if !accepted {
                // Restore the weights of the current μ and stop (no further decrease possible).
                r = eval(mu, out).1;
                break;
            }
        }
        if converged || r[0].hypot(r[1]) <= LME_TOL {
            return true;
        }
        // Newton stopped: x is outside the hull of the candidates, or inside it only thanks to
        // far candidates (next to a bubble, across it) that the prior all but excludes. Take the
        // limits of the LME weights instead: the Delaunay triangle containing x if there is one
        // (linear fields still reproduced), else the nearest face of the hull at the projection
        // of x (where the LME weights tend as x approaches the hull from inside).
        let fallback = fallback_weights(&u);
        for o in out.iter_mut() {
            o.1 = 0.0;
        }
        let inside = fallback.len() == 3;
        for (k, w) in fallback {
            out[k].1 += w;
        }
        inside
    }
}

/// The fallback of the LME weights, for the origin relative to the points `u`: if it lies in
/// the hull, the barycentric weights of the triangle of points containing it that minimise
/// `Σ w_j |u_j|²` (the Delaunay triangle, Rajan's characterisation: the γ → ∞ limit of the
/// LME weights); otherwise the linear weights on the nearest segment at the projection of the
/// origin (the face of the hull nearest to it). At most three (index, weight) pairs, weights
/// ≥ 0 summing to one. `O(n³)`, used only for the few points where Newton's method stops.
fn fallback_weights(u: &[[f64; 2]]) -> Vec<(usize, f64)> {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let n2: Vec<f64> = u.iter().map(|p| p[0] * p[0] + p[1] * p[1]).collect();
    let o = [0.0, 0.0];
    let mut best: Option<(f64, [(usize, f64); 3])> = None;
    for a in 0..u.len() {
        for b in a + 1..u.len() {
            for c in b + 1..u.len() {
                let area = cross(u[a], u[b], u[c]);
                if area.abs() <= 1e-14 * (n2[a] + n2[b] + n2[c]) {
                    continue;
                }
                let w = [
                    cross(o, u[b], u[c]) / area,
                    cross(u[a], o, u[c]) / area,
                    cross(u[a], u[b], o) / area,
                ];
                if w.iter().any(|&x| x < -1e-14) {
                    continue;
                }
                let w = w.map(|x| x.max(0.0));
                let sum = w[0] + w[1] + w[2];
                let w = w.map(|x| x / sum);
                let cost = w[0] * n2[a] + w[1] * n2[b] + w[2] * n2[c];
                if best.is_none_or(|(bc, _)| cost < bc) {
                    best = Some((cost, [(a, w[0]), (b, w[1]), (c, w[2])]));
                }
            }
        }
    }
    if let Some((_, w)) = best {
        return w.to_vec();
    }
    // Outside the hull: the nearest point of all segments is the nearest point of the hull.
    let mut near = (f64::INFINITY, 0, 0, 0.0);
    for a in 0..u.len() {
        for b in a..u.len() {
            let d = [u[b][0] - u[a][0], u[b][1] - u[a][1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = if l2 > 0.0 {
                (-(u[a][0] * d[0] + u[a][1] * d[1]) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [u[a][0] + t * d[0], u[a][1] + t * d[1]];
            let dist = q[0] * q[0] + q[1] * q[1];
            if dist < near.0 {
                near = (dist, a, b, t);
            }
        }
    }
    vec![(near.1, 1.0 - near.3), (near.2, near.3)]
}

// ---------------------------------------------------------------------------------------------
// Peak-keeping transfer: the P2 polynomial through an element's six values
// ---------------------------------------------------------------------------------------------

/// How the configuration tensor is moved to the new mesh (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TensorScheme {
    /// Convex local maximum-entropy weights of old values ([`QuadratureCloud::stencil`]):
    /// SPD and no new extremes for any field, but it smears peaks.
    Convex,
    /// The quadratic through the six old values of the containing element, component-wise on
    /// `(xx, xy, yy)`; checked, with the convex value as fallback.
    P2Components,
    /// The quadratic through the six old `log A` of the containing element, then `exp`: SPD for
    /// any weights; checked, with the convex value as fallback. The default.
    #[default]
    P2Log,
}

/// Widening of the eigenvalue band of a polynomial transfer, as a fraction of the band's width
/// (in `log λ`, separately for `λ_min` and `λ_max`). The quadratic through six values reaches
/// the element's vertices by extrapolation from the hull of the points (which stops at
/// barycentric 0.816): a linear field goes beyond the range of the six values by 0.254 of that
/// range there, so a band that did not widen would reject exact values; the worst quadratic
/// through six values in a band goes beyond it by 1.27 of its width (Lebesgue constant 3.55).
pub const BAND_WIDENING: f64 = 0.5;

/// Relative slack of that band (on top of [`BAND_WIDENING`]): 1 %, for the rounding of nearly
/// equal values and for the top of a resolved peak that falls between the old points.
pub const PEAK_OVERSHOOT: f64 = 0.01;

/// `[1, ξ, η, ξ², ξη, η²]`, the monomial basis of P2 in reference coordinates.
fn p2_monomials(xi: [f64; 2]) -> [f64; 6] {
    let (x, y) = (xi[0], xi[1]);
    [1.0, x, y, x * x, x * y, y * y]
}

/// The Vandermonde matrix `V[q][k] = m_k(ξ_q)` of the P2 monomials at the points of the
/// degree-[`TENSOR_RULE_DEGREE`] rule, its determinant, and its inverse, by Gauss–Jordan
/// elimination with partial pivoting. `None` if the points are not P2-unisolvent (a zero pivot).
fn quadrature_vandermonde() -> Option<(f64, [[f64; 6]; 6])> {
    let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
    if rule.len() != 6 {
        return None;
    }
    let mut m = [[0.0; 12]; 6];
    for (q, xi) in rule.points.iter().enumerate() {
        m[q][..6].copy_from_slice(&p2_monomials(*xi));
        m[q][6 + q] = 1.0;
    }
    let mut det = 1.0;
    for c in 0..6 {
        let p = (c..6).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        if m[p][c].abs() < 1e-12 {
            return None;
        }
        if p != c {
            m.swap(p, c);
            det = -det;
        }
        let pivot = m[c][c];
        det *= pivot;
        for v in &mut m[c] {
            *v /= pivot;
        }
        for r in 0..6 {
            if r != c {
                let f = m[r][c];
                let row_c = m[c];
                for (v, w) in m[r].iter_mut().zip(row_c) {
                    *v -= f * w;
                }
            }
        }
    }
    Some((det, std::array::from_fn(|k| std::array::from_fn(|q| m[k][6 + q]))))
}

/// `V⁻¹` of [`quadrature_vandermonde`], computed once.
fn vandermonde_inverse() -> &'static [[f64; 6]; 6] {
    static INVERSE: std::sync::OnceLock<[[f64; 6]; 6]> = std::sync::OnceLock::new();
    INVERSE.get_or_init(|| {
        quadrature_vandermonde()
            .expect("the points of the degree-4 triangle rule are P2-unisolvent")
            .1
    })
}

/// Weights `w_q(ξ)` of the quadratic interpolating six values given at the quadrature points
/// (the Lagrange basis of P2 on those points): `p(ξ) = Σ_q w_q(ξ) v_q`, `w_q(ξ_r) = δ_qr`,
/// `Σ_q w_q = 1`. Not all non-negative (`Σ |w_q|` reaches 3.55 at the vertices).
pub fn quadrature_lagrange_weights(xi: [f64; 2]) -> [f64; 6] {
    let m = p2_monomials(xi);
    let inv = vandermonde_inverse();
    std::array::from_fn(|q| (0..6).map(|k| m[k] * inv[k][q]).sum())
}

/// The height of the stress peak of a field of A given at the six quadrature points of
/// each element: the largest `λ_max − λ_min` of the quadratic-in-`log A` interpolant of
/// each element ([`TensorScheme::P2Log`]'s) at the element's six nodes (vertices and edge
/// midpoints), and at the quadrature points themselves.
///
/// The peak of λ_max − λ_min sits on the bubble surface early in a run; the quadrature
/// points stay a fraction of an element inside, so their largest value depends on the
/// shape of the elements there and falls when a remesh replaces flattened elements by
/// round ones, even if the field is moved exactly. The interpolant at the nodes reaches the
/// surface: on both meshes it converges to the field's maximum as the elements shrink
/// (third order for a smooth field, against first order for the largest quadrature
/// value), so the loss over a remesh is measured with it (docs/hex.md, "Mesh care").
pub fn nodal_peak(a: &[[f64; 3]]) -> f64 {
    static WEIGHTS: std::sync::OnceLock<[[f64; 6]; 6]> = std::sync::OnceLock::new();
    let weights = WEIGHTS.get_or_init(|| {
        [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]].map(quadrature_lagrange_weights)
    });
    let element = |values: &[[f64; 3]]| {
        let mut logs = [[0.0; 3]; 6];
        for (l, v) in logs.iter_mut().zip(values) {
            match sym2::log_spd(v) {
                Some(x) => *l = x,
                // Not SPD: the quadrature values alone.
                None => return sym2::peak_eigenvalue_difference(values),
            }
        }
        let at_nodes = weights.iter().map(|w| {
            let mut l = [0.0; 3];
            for (wq, lq) in w.iter().zip(&logs) {
                for c in 0..3 {
                    l[c] += wq * lq[c];
                }
            }
            // λ_max − λ_min of exp L, eigenvalues e^{mean ± r}.
            let (mean, r) = (0.5 * l[0] + 0.5 * l[2], (0.5 * l[0] - 0.5 * l[2]).hypot(l[1]));
            2.0 * mean.exp() * r.sinh()
        });
        at_nodes.fold(sym2::peak_eigenvalue_difference(values), f64::max)
    };
    a.par_chunks(6).map(element).reduce(|| 0.0, f64::max)
}

/// Eigenvalues `(λ_min, λ_max)` of a tensor if it is positive definite, else `None`.
fn spd_eigenvalues(a: &[f64; 3]) -> Option<(f64, f64)> {
    let (lo, hi) = sym2::eigenvalues(a);
    (lo > 0.0 && hi.is_finite()).then_some((lo, hi))
}

/// Why a polynomial value was replaced by the convex one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rejected {
    /// Not SPD (only possible component-wise, or through rounding at extreme anisotropy).
    NotSpd,
    /// An eigenvalue outside the band of the element's old values widened by [`PEAK_OVERSHOOT`].
    Overshoot,
}

/// The old values prepared for a polynomial transfer: for each old element the admissible
/// band of `(log λ_min, log λ_max)` of a new value (the range over its six old values,
/// widened by [`BAND_WIDENING`] of its width and by [`PEAK_OVERSHOOT`]), and for
/// [`TensorScheme::P2Log`] the logarithms of all old values.
struct PolynomialData {
    /// `[lo, hi]` of `log λ_min`, then of `log λ_max`; empty (lo > hi) where an old value is
    /// not SPD.
    band: Vec<[[f64; 2]; 2]>,
    logs: Vec<[f64; 3]>,
}

impl PolynomialData {
    fn new(a_old: &[[f64; 3]], nq: usize, scheme: TensorScheme) -> Self {
        let slack = PEAK_OVERSHOOT.ln_1p();
        let band = a_old
            .par_chunks(nq)
            .map(|values| {
                let mut b = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
                for v in values {
                    let Some((lo, hi)) = spd_eigenvalues(v) else {
                        return [[f64::INFINITY, f64::NEG_INFINITY]; 2];
                    };
                    for (r, l) in b.iter_mut().zip([lo.ln(), hi.ln()]) {
                        *r = [r[0].min(l), r[1].max(l)];
                    }
                }
                b.map(|[lo, hi]| {
                    let w = BAND_WIDENING * (hi - lo) + slack;
                    [lo - w, hi + w]
                })
            })
            .collect();
        let logs = if scheme == TensorScheme::P2Log {
            a_old
                .par_iter()
                .map(|v| sym2::log_spd(v).unwrap_or([f64::NAN; 3]))
                .collect()
        } else {
            Vec::new()
        };
        Self { band, logs }
    }

    /// The polynomial value at `xi` of old element `e`, or why it was rejected.
    fn value(&self, a_old: &[[f64; 3]], e: usize, xi: [f64; 2], scheme: TensorScheme) -> Result<[f64; 3], Rejected> {
        let w = quadrature_lagrange_weights(xi);
        let nq = w.len();
        let [b_min, b_max] = self.band[e];
        if !(b_min[0] <= b_min[1] && b_max[0] <= b_max[1]) {
            return Err(Rejected::NotSpd);
        }
        let inside = |log_min: f64, log_max: f64| {
            (b_min[0]..=b_min[1]).contains(&log_min) && (b_max[0]..=b_max[1]).contains(&log_max)
        };
        let combine = |vals: &[[f64; 3]]| {
            let mut v = [0.0; 3];
            for (wq, a) in w.iter().zip(&vals[nq * e..nq * (e + 1)]) {
                for c in 0..3 {
                    v[c] += wq * a[c];
                }
            }
            v
        };
        let v = if scheme == TensorScheme::P2Log {
            let l = combine(&self.logs);
            // The eigenvalues of exp L are e^{mean ± d}: test the band before exponentiating.
            let (mean, d) = (0.5 * (l[0] + l[2]), (0.5 * (l[0] - l[2])).hypot(l[1]));
            if !inside(mean - d, mean + d) {
                return Err(if (mean + d).is_finite() {
                    Rejected::Overshoot
                } else {
                    Rejected::NotSpd
                });
            }
            sym2::exp(&l)
        } else {
            combine(a_old)
        };
        let (l_min, l_max) = spd_eigenvalues(&v).ok_or(Rejected::NotSpd)?;
        if inside(l_min.ln(), l_max.ln()) {
            Ok(v)
        } else {
            Err(Rejected::Overshoot)
        }
    }
}

/// The transferred configuration tensor and what the transfer did.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorTransfer {
    /// `[xx, xy, yy]` at each point of each new element (element-major).
    pub values: Vec<[f64; 3]>,
    /// The scheme used.
    pub scheme: TensorScheme,
    /// Smallest eigenvalue over the old values.
    pub min_eigenvalue_old: f64,
    /// Smallest eigenvalue over the new values (≥ `min_eigenvalue_old` up to rounding with
    /// [`TensorScheme::Convex`]; otherwise it may go below an element's old values by the
    /// band of [`BAND_WIDENING`] and [`PEAK_OVERSHOOT`]).
    pub min_eigenvalue_new: f64,
    /// Peak of `λ_max − λ_min`, old and new ([`sym2::peak_eigenvalue_difference`]).
    pub peak: [f64; 2],
    /// New points that got a polynomial value rejected (not SPD, or an eigenvalue outside the
    /// band of its element's old values) and the convex value instead; 0 with
    /// [`TensorScheme::Convex`].
    pub convex_fallbacks: usize,
    /// Of `convex_fallbacks`, those whose polynomial value was not SPD.
    pub not_spd_fallbacks: usize,
    /// New points given a convex value while outside the hull of their candidate old points
    /// (linear fields not reproduced there: next to the domain boundary).
    pub outside_hull: usize,
    /// Largest distance of a new point outside the old mesh.
    pub max_outside_distance: f64,
    /// Number of new points located by the nearest-element fallback.
    pub fallback_points: usize,
}

/// Configuration tensor on the new mesh by the default [`TensorScheme`] (see
/// [`transfer_tensor_with`]).
pub fn transfer_tensor<M: TransferMesh + ?Sized>(old: &M, a_old: &[[f64; 3]], new: &M) -> Vec<[f64; 3]> {
    transfer_tensor_with(
        &old.locator(),
        &QuadratureCloud::new(old),
        a_old,
        new,
        TensorScheme::default(),
    )
    .values
}

/// Configuration tensor on the new mesh: each new quadrature point is located in the old mesh
/// (element `e`, reference coordinates ξ) and given, by `scheme`,
///
/// * [`TensorScheme::Convex`]: the convex combination of old values of
///   [`QuadratureCloud::stencil`];
/// * [`TensorScheme::P2Components`] / [`TensorScheme::P2Log`]: `Σ_q w_q(ξ) A_{6e+q}` or
///   `exp Σ_q w_q(ξ) log A_{6e+q}` with the weights of [`quadrature_lagrange_weights`], kept if
///   it is SPD with its eigenvalues in the band of [`PEAK_OVERSHOOT`], else the convex value
///   (counted in `convex_fallbacks`).
pub fn transfer_tensor_with<L: PointLocator + ?Sized, M: TransferMesh + ?Sized>(
    locator: &L,
    cloud: &QuadratureCloud,
    a_old: &[[f64; 3]],
    new: &M,
    scheme: TensorScheme,
) -> TensorTransfer {
    let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
    let nq = rule.len();
    assert_eq!(nq, cloud.per_element(), "the cloud and the rule disagree");
    assert_eq!(
        a_old.len(),
        nq * locator.n_elements(),
        "one tensor per quadrature point of each old element"
    );
    let poly = (scheme != TensorScheme::Convex).then(|| PolynomialData::new(a_old, nq, scheme));
    #[derive(Default)]
    struct Point6 {
        a: Vec<[f64; 3]>,
        outside_hull: usize,
        distance: f64,
        fallback: usize,
        convex: usize,
        not_spd: usize,
    }
    let per_element: Vec<Point6> = (0..new.triangles().len())
        .into_par_iter()
        .map_init(Vec::new, |stencil, t| {
            let nodes = new.element_nodes(t);
            let mut out = Point6 {
                a: Vec::with_capacity(nq),
                ..Point6::default()
            };
            for xi in &rule.points {
                let (x, _) = map_and_jacobian(&nodes, *xi);
                // `x` in the frame of the old element found (on the torus, the image of the
                // new point through which it was found): what the convex weights measure from.
                let (loc, x) = locator.locate_nearest_in_frame(x);
                if loc.distance > 0.0 {
                    out.fallback += 1;
                    out.distance = out.distance.max(loc.distance);
                }
                if let Some(p) = &poly {
                    match p.value(a_old, loc.element, loc.xi, scheme) {
                        Ok(v) => {
                            out.a.push(v);
                            continue;
                        }
                        Err(why) => {
                            out.convex += 1;
                            out.not_spd += usize::from(why == Rejected::NotSpd);
                        }
                    }
                }
                if !cloud.stencil(&loc, x, stencil) {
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
    let mut values = Vec::with_capacity(nq * new.triangles().len());
    let mut total = Point6::default();
    for p in per_element {
        values.extend_from_slice(&p.a);
        total.outside_hull += p.outside_hull;
        total.distance = total.distance.max(p.distance);
        total.fallback += p.fallback;
        total.convex += p.convex;
        total.not_spd += p.not_spd;
    }
    let min_of = |v: &[[f64; 3]]| v.iter().map(min_eigenvalue).fold(f64::INFINITY, f64::min);
    TensorTransfer {
        scheme,
        min_eigenvalue_old: min_of(a_old),
        min_eigenvalue_new: min_of(&values),
        peak: [
            sym2::peak_eigenvalue_difference(a_old),
            sym2::peak_eigenvalue_difference(&values),
        ],
        values,
        convex_fallbacks: total.convex,
        not_spd_fallbacks: total.not_spd,
        outside_hull: total.outside_hull,
        max_outside_distance: total.distance,
        fallback_points: total.fallback,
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
    /// New quadrature points given a convex value outside the hull of its candidates (linear
    /// fields not reproduced there: next to the boundary).
    pub tensor_outside_hull: usize,
    /// The scheme that moved A.
    pub tensor_scheme: TensorScheme,
    /// New quadrature points whose polynomial value of A was rejected (not SPD or outside the
    /// eigenvalue band) and replaced by the convex value.
    pub tensor_convex_fallbacks: usize,
    /// Peak of `λ_max − λ_min` of A, old and new.
    pub peak: [f64; 2],
}

/// Move all the fields from `old` to `new` with the default [`TensorScheme`] (see
/// [`transfer_fields_with`]).
pub fn transfer_fields<M: TransferMesh + ?Sized>(
    old: &M,
    fields: &Fields,
    new: &M,
    phi: f64,
) -> (Fields, TransferReport) {
    transfer_fields_with(old, fields, new, phi, TensorScheme::default())
}

/// Move all the fields from `old` to `new`, with Henry's constant `phi`: gas first (the new π
/// fix Henry's values on the arcs), then the concentration, then the tensor by `scheme` (the
/// gas and the concentration do not depend on it).
pub fn transfer_fields_with<M: TransferMesh + ?Sized>(
    old: &M,
    fields: &Fields,
    new: &M,
    phi: f64,
    scheme: TensorScheme,
) -> (Fields, TransferReport) {
    let locator = old.locator();
    let cloud = QuadratureCloud::new(old);
    let pi = transfer_gas(old, &fields.pi, new);
    let conc = transfer_concentration_with(&locator, old, &fields.c, new, phi, &pi);
    let tensor = transfer_tensor_with(&locator, &cloud, &fields.a, new, scheme);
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
        tensor_scheme: tensor.scheme,
        tensor_convex_fallbacks: tensor.convex_fallbacks,
        peak: tensor.peak,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::basis::edge_values;
    use crate::fem::basis::map_point;
    use crate::fem::domain::{Domain, SideKind};
    use crate::fem::locate::{closest_on_element, inside_reference};
    use crate::fem::mesh::EDGE_VERTICES;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::physics::geometry::{Configuration, HexCell};
    use std::sync::OnceLock;

    fn domain() -> Domain {
        Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0))
    }

    /// Meshes of the same domain with h = 0.1, 0.07 and 0.05 (built once).
    fn meshes() -> &'static [Mesh; 3] {
        static M: OnceLock<[Mesh; 3]> = OnceLock::new();
        M.get_or_init(|| {
            let d = domain();
            [0.1, 0.07, 0.05].map(|h| mesh_domain(&d, &MeshOptions::with_h(h), None).unwrap())
        })
    }

    /// A small deterministic generator (xorshift64*), uniform on [0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn located_points_map_back_and_outside_points_get_the_nearest_element() {
        let mesh = &meshes()[0];
        let loc = Locator::new(mesh);
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut worst: f64 = 0.0;
        for k in 0..4000 {
            let t = (rng.next() * mesh.triangles.len() as f64) as usize;
            let (mut a, mut b) = (rng.next(), rng.next());
            if a + b > 1.0 {
                (a, b) = (1.0 - a, 1.0 - b);
            }
            // Every tenth point on an edge or at a vertex (shared by several elements).
            match k % 20 {
                0 => b = 0.0,
                10 => (a, b) = (0.0, 0.0),
                _ => {}
            }
            let nodes = mesh.element_nodes(t);
            let p = map_point(&nodes, [a, b]).x;
            let (e, xi) = loc
                .locate(p)
                .unwrap_or_else(|| panic!("point {p:?} of element {t} not found"));
            assert!(inside_reference(xi, LOCATE_TOL));
            let q = map_point(&mesh.element_nodes(e), xi).x;
            worst = worst.max((q[0] - p[0]).hypot(q[1] - p[1]));
        }
        assert!(worst < 1e-12, "mapped back with error {worst:e}");
        // Points outside (inside the bubbles, beyond the mirrors, far away): the fallback finds
        // the same distance as a brute-force search over every element.
        for p in [
            [0.2, 0.05],
            [2.9, 0.3],
            [1.5, -0.01],
            [2.3, 1.5],
            [-1.0, -1.0],
            [10.0, 7.0],
            [0.3, 0.3],
        ] {
            assert!(loc.locate(p).is_none(), "{p:?} is outside the domain");
            let l = loc.locate_nearest(p);
            let brute = (0..mesh.triangles.len())
                .map(|t| closest_on_element(&mesh.element_nodes(t), p).0)
                .fold(f64::INFINITY, f64::min);
            assert!(
                l.distance > 0.0 && (l.distance - brute).abs() <= 1e-12 * brute,
                "{p:?}: {l:?} vs {brute}"
            );
            assert!(inside_reference(l.xi, 1e-15));
            let q = map_point(&mesh.element_nodes(l.element), l.xi).x;
            assert!(((q[0] - p[0]).hypot(q[1] - p[1]) - l.distance).abs() < 1e-12);
        }
    }

    #[test]
    fn every_node_of_one_mesh_is_located_in_the_other() {
        let [a, b, _] = meshes();
        for (from, to) in [(a, b), (b, a)] {
            let loc = Locator::new(to);
            let on_boundary: Vec<bool> = {
                let mut v = vec![false; from.n_nodes()];
                for e in &from.boundary_edges {
                    for &n in &e.nodes {
                        v[n] = true;
                    }
                }
                v
            };
            let (mut fallback, mut worst) = (0, 0.0f64);
            for (n, &p) in from.nodes.iter().enumerate() {
                if !on_boundary[n] {
                    assert!(loc.locate(p).is_some(), "interior node {n} at {p:?} not found");
                }
                let l = loc.locate_nearest(p);
                assert!(l.xi[0].is_finite() && l.xi[1].is_finite());
                if l.distance > 0.0 {
                    fallback += 1;
                    assert!(on_boundary[n], "interior node {n} needed the fallback");
                }
                worst = worst.max(l.distance);
            }
            // Arc nodes lie on their circle, and the old P2 arcs lie just inside it (the radial
            // error of the parabolic interpolant has one sign), so here even the boundary nodes
            // are found inside; the fallback is exercised by `nodes_a_hair_outside_…` below.
            assert!(worst < 1e-5, "boundary node {worst:e} outside");
            eprintln!(
                "{} nodes, {fallback} by fallback, max distance {worst:e}",
                from.n_nodes()
            );
        }
    }

    const PHI: f64 = 0.8;
    const PI_OLD: [f64; 2] = [1.3, 0.9];

    /// A smooth concentration equal to Φ π_i on bubble i's circle.
    fn smooth_c(p: Point) -> f64 {
        let d = domain();
        let q: Vec<f64> = d
            .bubbles
            .iter()
            .map(|b| (p[0] - b.centre[0]).powi(2) + (p[1] - b.centre[1]).powi(2) - b.radius * b.radius)
            .collect();
        let s = q[0] / (q[0] + q[1]);
        PHI * (PI_OLD[0] + (PI_OLD[1] - PI_OLD[0]) * s + 0.2 * p[0].sin() * p[1].cos() * q[0] * q[1])
    }

    fn total_gas(mesh: &Mesh, c: &[f64], pi: &[f64]) -> f64 {
        measures::integrate_p2(mesh, c) + bubble_gas(mesh, pi).iter().sum::<f64>()
    }

    #[test]
    fn concentration_transfer_converges_conserves_and_keeps_henry() {
        let [m10, m07, m05] = meshes();
        let new = m07;
        let bubble = bubble_of_node(new);
        let mut errors = Vec::new();
        for old in [m10, m05] {
            let c_old: Vec<f64> = old.nodes.iter().map(|&p| smooth_c(p)).collect();
            // The old arc values are Henry's (the arc nodes lie on the circles).
            for (n, b) in bubble_of_node(old).iter().enumerate() {
                if let Some(i) = b {
                    assert!((c_old[n] - PHI * PI_OLD[*i]).abs() < 1e-13);
                }
            }
            let pi_new = transfer_gas(old, &PI_OLD, new);
            let r = transfer_concentration_with(&Locator::new(old), old, &c_old, new, PHI, &pi_new);
            // Conservation, Henry, total gas.
            let rel = (r.integral_new - r.integral_old).abs() / r.integral_old;
            assert!(rel < 1e-14, "∫c changed by {rel:e}");
            let recomputed = measures::integrate_p2(new, &r.values);
            assert!((recomputed - r.integral_old).abs() < 1e-14 * r.integral_old);
            for (n, b) in bubble.iter().enumerate() {
                if let Some(i) = b {
                    assert_eq!(r.values[n], PHI * pi_new[*i], "Henry's value at node {n}");
                }
            }
            let (g_old, g_new) = (total_gas(old, &c_old, &PI_OLD), total_gas(new, &r.values, &pi_new));
            assert!((g_new - g_old).abs() < 1e-14 * g_old, "total gas {g_old} -> {g_new}");
            assert_eq!(r.negative_nodes, 0);
            assert!(r.min_value > 0.0);
            // Error against the exact field at the new nodes off the arcs.
            let err = new
                .nodes
                .iter()
                .zip(&r.values)
                .zip(&bubble)
                .filter(|(_, b)| b.is_none())
                .map(|((p, v), _)| (v - smooth_c(*p)).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "old h: err {err:.3e}, λ {:.3e}, defect {:.3e}, henry adj {:.3e}, outside {:.3e} ({} nodes)",
                r.lambda, r.interpolation_defect, r.henry_adjustment, r.max_outside_distance, r.fallback_nodes
            );
            assert!(r.lambda.abs() < 1e-4 && r.henry_adjustment < 1e-5);
            errors.push(err);
        }
        // h 0.1 -> 0.05: O(h³) means a factor 8; ask for a rate above 2.5.
        let rate = (errors[0] / errors[1]).log2();
        eprintln!("nodal interpolation errors {errors:?}, rate {rate:.2}");
        assert!(rate > 2.5, "rate {rate}");
        assert!(errors[1] < 1e-4);
    }

    #[test]
    fn gas_transfer_keeps_each_bubble_content() {
        let [old, new, _] = meshes();
        let pi_new = transfer_gas(old, &PI_OLD, new);
        let (g_old, g_new) = (bubble_gas(old, &PI_OLD), bubble_gas(new, &pi_new));
        for i in 0..2 {
            assert!((g_new[i] - g_old[i]).abs() <= 2e-16 * g_old[i], "bubble {i}");
            // The discrete areas differ by O(h⁴), so π barely moves.
            assert!(pi_new[i] != PI_OLD[i] && (pi_new[i] / PI_OLD[i] - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn correction_that_would_make_c_negative_is_reported() {
        // c = 0 off the arcs, and the new π doubled: the arc values add gas, λ < 0 takes it away
        // from nodes that hold none.
        let [old, new, _] = meshes();
        let c_old: Vec<f64> = bubble_of_node(old)
            .iter()
            .map(|b| b.map_or(0.0, |i| PHI * PI_OLD[i]))
            .collect();
        let pi_new = [2.0 * PI_OLD[0], 2.0 * PI_OLD[1]];
        let r = transfer_concentration_with(&Locator::new(old), old, &c_old, new, PHI, &pi_new);
        assert!(r.lambda < 0.0 && r.negative_nodes > 0 && r.min_value < 0.0, "{r:?}");
        assert!((r.integral_new - r.integral_old).abs() < 1e-14 * r.integral_old);
    }

    /// Old values of a tensor field at the quadrature points of `mesh`.
    fn sample(mesh: &Mesh, f: impl Fn(Point) -> [f64; 3]) -> Vec<[f64; 3]> {
        QuadratureCloud::new(mesh).points.iter().map(|&p| f(p)).collect()
    }

    fn new_points(mesh: &Mesh) -> Vec<Point> {
        QuadratureCloud::new(mesh).points
    }

    /// Eigenvalues 1e3 and 1e-3, the principal direction turning with position.
    fn anisotropic(p: Point) -> [f64; 3] {
        let th = 2.0 * p[0] + 3.0 * p[1];
        let (c, s) = (th.cos(), th.sin());
        let (l1, l2) = (1e3, 1e-3);
        [l1 * c * c + l2 * s * s, (l1 - l2) * c * s, l1 * s * s + l2 * c * c]
    }

    #[test]
    fn tensor_transfer_is_convex_and_keeps_spd() {
        let [old, new, _] = meshes();
        let a_old = sample(old, anisotropic);
        let loc = Locator::new(old);
        let cloud = QuadratureCloud::new(old);
        let r = transfer_tensor_with(&loc, &cloud, &a_old, new, TensorScheme::Convex);
        assert_eq!(r.values.len(), 6 * new.triangles.len());
        let lam_old: Vec<f64> = a_old.iter().map(min_eigenvalue).collect();
        // Accurate smallest eigenvalue: det / λ_max (the closed form m − d cancels at 1e6 condition).
        let lmin = |a: &[f64; 3]| {
            let m = 0.5 * (a[0] + a[2]);
            let d = (0.25 * (a[0] - a[2]).powi(2) + a[1] * a[1]).sqrt();
            (a[0] * a[2] - a[1] * a[1]) / (m + d)
        };
        let min_old = a_old.iter().map(lmin).fold(f64::INFINITY, f64::min);
        let mut stencil = Vec::new();
        let mut min_new = f64::INFINITY;
        for (j, (x, a)) in new_points(new).iter().zip(&r.values).enumerate() {
            let l = loc.locate_nearest(*x);
            cloud.stencil(&l, *x, &mut stencil);
            let wsum: f64 = stencil.iter().map(|s| s.1).sum();
            assert!(
                stencil.iter().all(|s| s.1 >= 0.0) && (wsum - 1.0).abs() < 1e-14,
                "point {j}"
            );
            // Concavity of λ_min: at least the smallest of the values combined (a relative 1e-9
            // of the largest eigenvalue, 1e3, covers the rounding of the 2×2 eigenvalue).
            let local_min = stencil.iter().map(|s| lam_old[s.0]).fold(f64::INFINITY, f64::min);
            let lm = lmin(a);
            assert!(lm > 0.0 && lm >= local_min - 1e-12, "point {j}: {lm:e} < {local_min:e}");
            min_new = min_new.min(lm);
        }
        eprintln!(
            "anisotropic: λ_min old {min_old:.6e} new {min_new:.6e}; outside hull {} of {}, fallback {}",
            r.outside_hull,
            r.values.len(),
            r.fallback_points
        );
        assert!(min_new >= min_old * (1.0 - 1e-9));
        assert!(r.min_eigenvalue_new > 0.0);
    }

    #[test]
    fn tensor_transfer_reproduces_constants_and_linear_fields() {
        let [old, new, _] = meshes();
        let loc = Locator::new(old);
        let cloud = QuadratureCloud::new(old);
        let constant = [2.5, -0.3, 0.7];
        let r = transfer_tensor_with(&loc, &cloud, &sample(old, |_| constant), new, TensorScheme::Convex);
        for v in &r.values {
            for c in 0..3 {
                assert!((v[c] - constant[c]).abs() <= 1e-14 * constant[c].abs(), "{v:?}");
            }
        }
        let linear = |p: Point| {
            [
                2.0 + 0.3 * p[0] - 0.2 * p[1],
                0.1 * p[0] + 0.4 * p[1],
                1.5 - 0.1 * p[0] + 0.3 * p[1],
            ]
        };
        let r = transfer_tensor_with(&loc, &cloud, &sample(old, linear), new, TensorScheme::Convex);
        let pts = new_points(new);
        let mut stencil = Vec::new();
        let (mut err_in, mut err_all) = (0.0f64, 0.0f64);
        for (x, v) in pts.iter().zip(&r.values) {
            let e = linear(*x);
            let err = (0..3).map(|c| (v[c] - e[c]).abs()).fold(0.0, f64::max);
            err_all = err_all.max(err);
            if cloud.stencil(&loc.locate_nearest(*x), *x, &mut stencil) {
                err_in = err_in.max(err);
            }
        }
        eprintln!(
            "linear: max error inside hulls {err_in:.2e}, everywhere {err_all:.2e}; {} of {} points outside",
            r.outside_hull,
            pts.len()
        );
        // Inside the hulls the reproduction is exact up to the Newton tolerance; in the boundary
        // layer outside them the error is |∇A| times the distance to the hull (≤ 0.1 h).
        assert!(err_in < 1e-11, "{err_in:e}");
        // |∇A| ≤ 0.42 per component; the layer is at most 0.2 h_old = 0.02 thick.
        assert!(err_all < 0.42 * 0.02, "{err_all:e}");
        assert!(r.outside_hull < pts.len() / 10);
    }

    #[test]
    fn transfer_fields_conserves_gas_and_reports() {
        let [old, new, _] = meshes();
        let fields = Fields {
            c: old.nodes.iter().map(|&p| smooth_c(p)).collect(),
            a: sample(old, anisotropic),
            pi: PI_OLD.to_vec(),
        };
        let (out, rep) = transfer_fields(old, &fields, new, PHI);
        assert_eq!(out.c.len(), new.n_nodes());
        assert_eq!(out.a.len(), 6 * new.triangles.len());
        assert!((rep.gas[1] - rep.gas[0]).abs() < 1e-14 * rep.gas[0], "{rep:?}");
        assert!((total_gas(new, &out.c, &out.pi) - rep.gas[0]).abs() < 1e-14 * rep.gas[0]);
        // The polynomial transfer may leave an element's range of eigenvalues by the band's
        // widening: here λ_min is the same (1e-3) everywhere, so only by PEAK_OVERSHOOT
        // (measured: 0.77 % below).
        eprintln!("λ_min old {:e} new {:e}", rep.min_eigenvalue[0], rep.min_eigenvalue[1]);
        assert!(rep.min_eigenvalue[1] >= rep.min_eigenvalue[0] / (1.0 + PEAK_OVERSHOOT) * (1.0 - 1e-9));
        assert!(rep.max_outside_distance < 1e-5 && rep.negative_nodes == 0);
        eprintln!("{rep:#?}");
    }

    /// `mesh` with its bubble nodes moved radially into their bubble by `delta`: a new boundary
    /// a hair outside the old discrete domain (the P2 arcs lie just inside their circles, so an
    /// unperturbed remesh of these domains never needs the fallback).
    fn pushed_into_bubbles(mesh: &Mesh, delta: f64) -> Mesh {
        let mut m = mesh.clone();
        for (n, b) in bubble_of_node(mesh).iter().enumerate() {
            if let Some(i) = b {
                let c = mesh.bubbles[*i].centre;
                let p = mesh.nodes[n];
                let r = (p[0] - c[0]).hypot(p[1] - c[1]);
                let f = (r - delta) / r;
                m.nodes[n] = [c[0] + f * (p[0] - c[0]), c[1] + f * (p[1] - c[1])];
            }
        }
        m.validate().unwrap();
        m
    }

    #[test]
    fn nodes_a_hair_outside_use_the_fallback_and_still_conserve() {
        let [old, b, _] = meshes();
        let delta = 1e-5;
        let new = pushed_into_bubbles(b, delta);
        let loc = Locator::new(old);
        let bubble = bubble_of_node(&new);
        // How far inside its circle the old P2 arc goes (≈ R θ⁴/128 for pieces of angle θ).
        let mut sag: f64 = 0.0;
        for e in &old.boundary_edges {
            if let SideKind::Bubble { index } = old.sides[e.side] {
                let (c, r) = (old.bubbles[index].centre, old.bubbles[index].radius);
                for k in 0..=64 {
                    let n = edge_values(f64::from(k) / 64.0);
                    let x: [f64; 2] = std::array::from_fn(|a| (0..3).map(|m| n[m] * old.nodes[e.nodes[m]][a]).sum());
                    sag = sag.max(r - (x[0] - c[0]).hypot(x[1] - c[1]));
                }
            }
        }
        eprintln!("old arcs at most {sag:.2e} inside their circles");
        assert!(sag > 0.0 && sag < 0.5 * delta);
        let mut fallback = 0;
        for (n, &p) in new.nodes.iter().enumerate() {
            let l = loc.locate_nearest(p);
            if bubble[n].is_some() {
                assert!(loc.locate(p).is_none(), "node {n} should be outside");
                assert!(
                    l.distance >= delta - sag - 1e-12 && l.distance <= delta + 1e-12,
                    "node {n}: {l:?}"
                );
                assert!(inside_reference(l.xi, 1e-15));
                fallback += 1;
            } else {
                assert_eq!(l.distance, 0.0, "node {n}");
            }
        }
        assert!(fallback > 20);
        let fields = Fields {
            c: old.nodes.iter().map(|&p| smooth_c(p)).collect(),
            a: sample(old, anisotropic),
            pi: PI_OLD.to_vec(),
        };
        let (out, rep) = transfer_fields(old, &fields, &new, PHI);
        assert!(out.c.iter().all(|v| v.is_finite()) && out.a.iter().all(|v| v.iter().all(|x| x.is_finite())));
        assert!((rep.gas[1] - rep.gas[0]).abs() < 1e-14 * rep.gas[0], "{rep:?}");
        assert!((rep.c_integral[1] - rep.c_integral[0]).abs() < 1e-14 * rep.c_integral[0]);
        assert!(rep.max_outside_distance <= delta + 1e-12 && rep.fallback_points >= fallback);
        assert!(rep.min_eigenvalue[1] > 0.0 && rep.negative_nodes == 0);
        // π moves by the relative area change of a bubble whose radius shrank by δ, about 2δ/R,
        // give or take the change of discretisation of the arc (a few sag/R).
        for i in 0..2 {
            let r = new.bubbles[i].radius;
            let expected = 1.0 + 2.0 * delta / r;
            assert!(
                (out.pi[i] / PI_OLD[i] / expected - 1.0).abs() < 4.0 * sag / r,
                "bubble {i}: {}",
                out.pi[i]
            );
        }
    }

    #[test]
    fn tensor_transfer_onto_the_same_mesh_barely_smears() {
        // The weights are not interpolatory (finite γ), so a remesh onto identical points
        // smears a field by a little: second differences times ~1e-5 here.
        let [old, _, _] = meshes();
        let smooth = |p: Point| [2.0 + (2.0 * p[0]).sin(), (p[0] * p[1]).cos(), 3.0 + p[1] * p[1]];
        let a_old = sample(old, smooth);
        let r = transfer_tensor(old, &a_old, old);
        let err = r
            .iter()
            .zip(&a_old)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        eprintln!("identity transfer error {err:.2e}");
        assert!(err < 1e-4, "{err:e}");
    }

    /// A stress peak: λ_max = 1 + 19 g (g a Gaussian of width `sigma` about `x0`),
    /// λ_min = 1/(1 + 0.3(λ_max − 1)), principal direction turning across the cell.
    fn peak_field(x0: Point, sigma: f64) -> impl Fn(Point) -> [f64; 3] {
        move |p: Point| {
            let r2 = (p[0] - x0[0]).powi(2) + (p[1] - x0[1]).powi(2);
            let g = (-r2 / (2.0 * sigma * sigma)).exp();
            let l1 = 1.0 + 19.0 * g;
            let l2 = 1.0 / (1.0 + 0.3 * (l1 - 1.0));
            let th = 0.7 + 1.5 * p[0] - 0.8 * p[1];
            let (c, s) = (th.cos(), th.sin());
            [l1 * c * c + l2 * s * s, (l1 - l2) * c * s, l1 * s * s + l2 * c * c]
        }
    }

    #[test]
    fn the_logarithmic_p2_transfer_reproduces_exponentials_of_quadratics() {
        // A = exp Q(x) with Q quadratic in x: log A is in P2 on every old element, so the
        // quadratic through the six old log A is log A itself, wherever the new point lies.
        let [old, new, _] = meshes();
        let q = |p: Point| {
            let (x, y) = (p[0] - 1.5, p[1] - 0.4);
            [
                0.4 * x - 0.3 * y * y + 0.2 * x * y,
                0.25 * x * x - 0.1 * y,
                -0.2 * x + 0.3 * y + 0.1 * x * x,
            ]
        };
        let f = |p: Point| sym2::exp(&q(p));
        let r = transfer_tensor_with(
            &Locator::new(old),
            &QuadratureCloud::new(old),
            &sample(old, f),
            new,
            TensorScheme::P2Log,
        );
        // Exact (to rounding) where the old element is straight: on a curved one the map
        // from ξ is quadratic and Q is not a polynomial of degree 2 in ξ.
        let loc = Locator::new(old);
        let straight = |e: usize| {
            let n = old.element_nodes(e);
            EDGE_VERTICES.iter().enumerate().all(|(k, &[i, j])| {
                let m = [0.5 * (n[i][0] + n[j][0]), 0.5 * (n[i][1] + n[j][1])];
                (n[3 + k][0] - m[0]).hypot(n[3 + k][1] - m[1]) < 1e-14
            })
        };
        let (mut worst_straight, mut worst) = (0.0f64, 0.0f64);
        for (x, v) in new_points(new).iter().zip(&r.values) {
            let e = f(*x);
            let err = (0..3).map(|c| (v[c] - e[c]).abs()).fold(0.0, f64::max);
            worst = worst.max(err);
            if straight(loc.locate_nearest(*x).element) {
                worst_straight = worst_straight.max(err);
            }
        }
        eprintln!(
            "exp of quadratic: max error {worst_straight:.2e} in straight old elements, {worst:.2e} everywhere; {} convex fallbacks of {}",
            r.convex_fallbacks,
            r.values.len()
        );
        assert_eq!(r.convex_fallbacks, 0);
        assert!(worst_straight < 1e-12, "{worst_straight:e}");
        // On curved elements: the interpolation error of a smooth field, O(h³).
        assert!(worst < 1e-4, "{worst:e}");
    }

    #[test]
    fn the_logarithmic_p2_transfer_keeps_a_peak_the_convex_one_smears() {
        let [coarse, fine, _] = meshes();
        for (old, new) in [(coarse, fine), (fine, coarse)] {
            let loc = Locator::new(old);
            let cloud = QuadratureCloud::new(old);
            for (x0, sigma) in [([1.6, 0.35], 0.06), ([2.0, 0.6], 0.08), ([1.9, 0.45], 0.05)] {
                let f = peak_field(x0, sigma);
                let a_old = sample(old, &f);
                let exact = sym2::peak_eigenvalue_difference(&sample(new, &f));
                let loss = |scheme| {
                    let r = transfer_tensor_with(&loc, &cloud, &a_old, new, scheme);
                    assert!(r.min_eigenvalue_new > 0.0, "{scheme:?}: not SPD");
                    (1.0 - r.peak[1] / exact, r)
                };
                let (convex, _) = loss(TensorScheme::Convex);
                let (p2log, r) = loss(TensorScheme::P2Log);
                eprintln!(
                    "peak σ = {sigma} at {x0:?}: loss against the exact new peak, convex {:.3} %, P2 log {:.3} % ({} fallbacks)",
                    100.0 * convex,
                    100.0 * p2log,
                    r.convex_fallbacks
                );
                assert!(p2log.abs() < 0.005, "P2 log loses {:.3} %", 100.0 * p2log);
                assert!(convex > p2log.abs(), "convex {convex} against P2 log {p2log}");
            }
        }
    }

    #[test]
    fn the_logarithmic_p2_transfer_keeps_spd_at_extreme_anisotropy() {
        let [old, new, _] = meshes();
        let a_old = sample(old, anisotropic);
        let r = transfer_tensor_with(
            &Locator::new(old),
            &QuadratureCloud::new(old),
            &a_old,
            new,
            TensorScheme::P2Log,
        );
        let min_old = a_old.iter().map(min_eigenvalue).fold(f64::INFINITY, f64::min);
        assert!(r.values.iter().all(|v| min_eigenvalue(v) > 0.0));
        assert!(
            r.min_eigenvalue_new >= min_old / (1.0 + PEAK_OVERSHOOT) * (1.0 - 1e-12),
            "{:e} vs {min_old:e}",
            r.min_eigenvalue_new
        );
        eprintln!(
            "anisotropic, P2 log: {} convex fallbacks of {}",
            r.convex_fallbacks,
            r.values.len()
        );
    }
}

/// The transfer on the torus: a deformed foam remeshed by `remesh_torus`.
#[cfg(test)]
mod torus_tests {
    use super::*;
    use crate::fem::remesh::RemeshOptions;
    use crate::fem::torus_mesh::mesh_torus;
    use crate::fem::torus_remesh::remesh_torus;
    use crate::fem::torus_remesh::tests::{deformed, foam, skewed};
    use crate::geom::lattice::Lattice;
    use std::f64::consts::PI;

    const PHI: f64 = 0.8;
    const PI_OLD: [f64; 3] = [1.3, 0.9, 1.1];

    /// The fresh mesh of the skewed three-bubble foam at `h`, moved by a smooth periodic
    /// displacement and an affine stretch and shear of the cell (as in `fem::torus_remesh`),
    /// and its remesh: (old, new).
    fn remeshed(h: f64, elements_across: f64, preserve_areas: bool) -> (PeriodicMesh, PeriodicMesh) {
        let o = RemeshOptions {
            elements_across,
            preserve_side_areas: preserve_areas,
            ..RemeshOptions::with_h(h)
        };
        let m0 = mesh_torus(&skewed(), &foam(), &o.mesh_options(), None).unwrap();
        let old = deformed(&m0, 0.025, [[0.2, 0.08], [0.08, 0.05]]);
        let new = remesh_torus(&old, &o).unwrap();
        (old, new)
    }

    /// The phases `2π (s, t)` of the lattice coordinates: periodic functions of them are
    /// periodic fields of the foam.
    fn phases(l: &Lattice, p: Point) -> [f64; 2] {
        let c = l.coordinates(p);
        [2.0 * PI * c[0], 2.0 * PI * c[1]]
    }

    /// A smooth periodic concentration, Henry's values `Φ π_b` at the nodes of bubble b.
    fn concentration(mesh: &PeriodicMesh, pi: &[f64]) -> Vec<f64> {
        let bubble = bubble_of_node(mesh);
        mesh.nodes
            .iter()
            .zip(&bubble)
            .map(|(&p, b)| match b {
                Some(i) => PHI * pi[*i],
                None => {
                    let [a, c] = phases(&mesh.lattice, p);
                    PHI * (1.0 + 0.3 * a.sin() * c.cos() + 0.2 * (a + 2.0 * c).cos())
                }
            })
            .collect()
    }

    /// A smooth periodic log A.
    fn log_a(l: &Lattice, p: Point) -> [f64; 3] {
        let [a, b] = phases(l, p);
        [
            0.5 * a.sin() + 0.2 * b.cos(),
            0.3 * (a + b).sin(),
            -0.4 * a.cos() + 0.25 * (2.0 * b).sin(),
        ]
    }

    /// A periodic stress peak: λ_max = 1 + 19 g, g a Gaussian of width `sigma` about the
    /// nearest image of `x0`, λ_min = 1/(1 + 0.3(λ_max − 1)), the direction turning with the
    /// phases.
    fn peak(l: Lattice, x0: Point, sigma: f64) -> impl Fn(Point) -> [f64; 3] {
        move |p: Point| {
            let d = l.nearest_image([p[0] - x0[0], p[1] - x0[1]]).0;
            let g = (-(d[0] * d[0] + d[1] * d[1]) / (2.0 * sigma * sigma)).exp();
            let l1 = 1.0 + 19.0 * g;
            let l2 = 1.0 / (1.0 + 0.3 * (l1 - 1.0));
            let [a, b] = phases(&l, p);
            let th = 0.7 + a.sin() - 0.5 * b.cos();
            let (c, s) = (th.cos(), th.sin());
            [l1 * c * c + l2 * s * s, (l1 - l2) * c * s, l1 * s * s + l2 * c * c]
        }
    }

    /// A tensor field at the points of the tensor rule of every element of `mesh` (in the
    /// element's frame; the field is periodic).
    fn sample(mesh: &PeriodicMesh, f: impl Fn(Point) -> [f64; 3]) -> Vec<[f64; 3]> {
        QuadratureCloud::new(mesh).points.iter().map(|&p| f(p)).collect()
    }

    fn max_difference(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max)
    }

    /// `(∫ |a − b|² dA)^½` (Frobenius norm of the difference of the tensors) over the points
    /// of the tensor rule of `mesh`.
    fn l2_difference(mesh: &PeriodicMesh, a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        let rule = quadrature::triangle(TENSOR_RULE_DEGREE);
        let mut s = 0.0;
        for t in 0..mesh.triangles.len() {
            let nodes = mesh.element_nodes(t);
            for (q, (xi, w)) in rule.points.iter().zip(&rule.weights).enumerate() {
                let j = map_and_jacobian(&nodes, *xi).1;
                let (x, y) = (a[6 * t + q], b[6 * t + q]);
                let d2 = (x[0] - y[0]).powi(2) + 2.0 * (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2);
                s += w * (j[0][0] * j[1][1] - j[0][1] * j[1][0]) * d2;
            }
        }
        s.sqrt()
    }

    fn total_gas(mesh: &PeriodicMesh, c: &[f64], pi: &[f64]) -> f64 {
        measures::integrate_p2(mesh, c) + bubble_gas(mesh, pi).iter().sum::<f64>()
    }

    #[test]
    fn torus_transfer_conserves_the_total_gas_and_scales_pi_by_the_area_ratio() {
        for preserve in [true, false] {
            let (old, new) = remeshed(0.05, 4.0, preserve);
            let fields = Fields {
                c: concentration(&old, &PI_OLD),
                a: sample(&old, |p| sym2::exp(&log_a(&old.lattice, p))),
                pi: PI_OLD.to_vec(),
            };
            let (out, rep) = transfer_fields(&old, &fields, &new, PHI);
            assert_eq!(out.c.len(), new.n_nodes());
            assert_eq!(out.a.len(), 6 * new.triangles.len());
            let g = [total_gas(&old, &fields.c, &fields.pi), total_gas(&new, &out.c, &out.pi)];
            let rel = (g[1] - g[0]).abs() / g[0];
            let rel_c = (rep.c_integral[1] - rep.c_integral[0]).abs() / rep.c_integral[0];
            // π changes by the ratio of the discrete areas only, and each bubble keeps its gas.
            let mut worst_ratio: f64 = 0.0;
            let mut area_change: f64 = 0.0;
            for b in 0..3 {
                let (a0, a1) = (old.bubble_area(b), new.bubble_area(b));
                let expected = PI_OLD[b] * a0 / a1;
                worst_ratio = worst_ratio.max((out.pi[b] / expected - 1.0).abs());
                area_change = area_change.max((a1 / a0 - 1.0).abs());
                let gb = [rep.bubble_gas_old[b], rep.bubble_gas_new[b]];
                assert!((gb[1] - gb[0]).abs() <= 4e-16 * gb[0], "bubble {b}: {gb:?}");
            }
            // Henry's law with the new π at the new bubble nodes, exactly.
            for (n, b) in bubble_of_node(&new).iter().enumerate() {
                if let Some(i) = b {
                    assert_eq!(out.c[n], PHI * out.pi[*i], "node {n}");
                }
            }
            eprintln!(
                "torus, areas restored {preserve}: total gas {:.15} -> {:.15} (relative {rel:.2e}), ∫c relative {rel_c:.2e}; \
                 π/(π_old a_old/a_new) − 1 at most {worst_ratio:.1e} (areas changed by up to {area_change:.2e}); \
                 λ {:.2e}, defect {:.2e}, henry adjustment {:.2e}, fallback points {} (max distance {:.1e}), negative nodes {}",
                g[0],
                g[1],
                rep.lambda,
                rep.interpolation_defect,
                rep.henry_adjustment,
                rep.fallback_points,
                rep.max_outside_distance,
                rep.negative_nodes
            );
            assert!(rel < 1e-13 && rel_c < 1e-13, "total gas {rel:e}, ∫c {rel_c:e}");
            assert!((rep.gas[1] - rep.gas[0]).abs() < 1e-13 * rep.gas[0]);
            assert!(worst_ratio < 1e-15, "{worst_ratio:e}");
            if preserve {
                assert!(area_change < 1e-13, "{area_change:e}");
            } else {
                // The new boundary is another P2 interpolant of the old curve: areas move by
                // O(h⁴), and π with them.
                assert!(area_change > 1e-9 && area_change < 1e-4, "{area_change:e}");
            }
            assert_eq!(rep.negative_nodes, 0);
            assert!(rep.lambda.abs() < 1e-3 && rep.max_outside_distance < 1e-4, "{rep:?}");
            assert!(out.a.iter().all(|a| min_eigenvalue(a) > 0.0));
        }
    }

    #[test]
    fn torus_p2_log_transfer_converges_at_third_order() {
        // elements_across = 1: the film term of the size field is inactive, so the old and
        // new meshes are (nearly) uniform of size h and halving h halves the elements.
        let hs = [0.08, 0.04, 0.02];
        let mut errors = Vec::new();
        let mut c_errors = Vec::new();
        for &h in &hs {
            let (old, new) = remeshed(h, 1.0, true);
            let l = old.lattice;
            let f = |p: Point| sym2::exp(&log_a(&l, p));
            let r = transfer_tensor_with(
                &old.locator(),
                &QuadratureCloud::new(&old),
                &sample(&old, f),
                &new,
                TensorScheme::P2Log,
            );
            let exact = sample(&new, f);
            let err = l2_difference(&new, &r.values, &exact);
            let err_max = max_difference(&r.values, &exact);
            assert!(r.values.iter().all(|a| min_eigenvalue(a) > 0.0));
            // The concentration: the old P2 field of a smooth periodic function at the new
            // nodes (no Henry's values here: the nodal interpolation error itself).
            let g = |p: Point| {
                let [a, b] = phases(&l, p);
                1.0 + 0.3 * a.sin() * b.cos() + 0.2 * (a + 2.0 * b).cos()
            };
            let c_old: Vec<f64> = old.nodes.iter().map(|&p| g(p)).collect();
            let loc = old.locator();
            let c_err = new
                .nodes
                .iter()
                .map(|&p| {
                    let at = loc.locate_nearest(p);
                    let tri = &old.triangles[at.element];
                    let v = p2_values(at.xi);
                    ((0..6).map(|k| v[k] * c_old[tri[k]]).sum::<f64>() - g(p)).abs()
                })
                .fold(0.0, f64::max);
            eprintln!(
                "h = {h}: {} → {} triangles, A error L2 {err:.3e} max {err_max:.3e} ({} convex fallbacks), c error max {c_err:.3e}",
                old.triangles.len(),
                new.triangles.len(),
                r.convex_fallbacks
            );
            errors.push(err);
            c_errors.push(c_err);
        }
        let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        let c_orders: Vec<f64> = c_errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!(
            "observed orders of the P2 log transfer (L2): {orders:.2?}; of the concentration (max): {c_orders:.2?}"
        );
        for o in orders.iter().chain(&c_orders) {
            assert!(*o >= 2.5, "order {o}");
        }
    }

    /// Old-mesh positions (in the fluid) for the peaks: inside the cell, next to a side and
    /// across a corner, so that the peak straddles the frames of the elements there.
    fn peak_centres(l: &Lattice) -> [Point; 3] {
        [l.at([0.45, 0.75]), l.at([0.2, 0.01]), l.at([0.995, 0.985])]
    }

    #[test]
    fn torus_transfer_keeps_a_gaussian_peak_and_spd() {
        let (old, new) = remeshed(0.05, 4.0, true);
        let l = old.lattice;
        let (loc, cloud) = (old.locator(), QuadratureCloud::new(&old));
        for x0 in peak_centres(&l) {
            assert!(loc.locate(x0).is_some(), "{x0:?} is not in the fluid");
            for sigma in [0.06, 0.08] {
                let f = peak(l, x0, sigma);
                let a_old = sample(&old, &f);
                let exact = sym2::peak_eigenvalue_difference(&sample(&new, &f));
                let mut losses = Vec::new();
                for scheme in [TensorScheme::P2Log, TensorScheme::Convex] {
                    let r = transfer_tensor_with(&loc, &cloud, &a_old, &new, scheme);
                    assert!(r.values.iter().all(|a| min_eigenvalue(a) > 0.0), "{scheme:?}: not SPD");
                    losses.push((1.0 - r.peak[1] / exact, r.convex_fallbacks));
                }
                eprintln!(
                    "peak σ = {sigma} at {x0:.3?}: exact new {exact:.4}, loss P2 log {:.3} % ({} fallbacks), convex {:.3} %",
                    100.0 * losses[0].0,
                    losses[0].1,
                    100.0 * losses[1].0
                );
                assert!(losses[0].0.abs() < 0.01, "P2 log loses {:.3} %", 100.0 * losses[0].0);
                assert!(losses[1].0 > losses[0].0.abs(), "convex {:?}", losses);
            }
        }
        // Extreme anisotropy (eigenvalues 1e3 and 1e-3, direction turning periodically): SPD
        // by both schemes, the convex one with λ_min never below the old smallest one.
        let aniso = |p: Point| {
            let [a, b] = phases(&l, p);
            let th = a + 2.0 * b;
            let (c, s) = (th.cos(), th.sin());
            let (l1, l2) = (1e3, 1e-3);
            [l1 * c * c + l2 * s * s, (l1 - l2) * c * s, l1 * s * s + l2 * c * c]
        };
        let a_old = sample(&old, aniso);
        for scheme in [TensorScheme::P2Log, TensorScheme::Convex] {
            let r = transfer_tensor_with(&loc, &cloud, &a_old, &new, scheme);
            // det/λ_max: the accurate smallest eigenvalue at condition 1e6.
            let lmin = |a: &[f64; 3]| {
                let m = 0.5 * (a[0] + a[2]);
                let d = (0.25 * (a[0] - a[2]).powi(2) + a[1] * a[1]).sqrt();
                (a[0] * a[2] - a[1] * a[1]) / (m + d)
            };
            let min_new = r.values.iter().map(lmin).fold(f64::INFINITY, f64::min);
            eprintln!(
                "anisotropic, {scheme:?}: smallest eigenvalue {min_new:.4e}, {} convex fallbacks",
                r.convex_fallbacks
            );
            assert!(min_new > 0.0);
            assert!(min_new >= 1e-3 / (1.0 + PEAK_OVERSHOOT) * (1.0 - 1e-6), "{min_new:e}");
        }
    }

    #[test]
    fn torus_transfer_onto_the_same_mesh_reproduces_the_fields() {
        let (old, _) = remeshed(0.05, 4.0, true);
        let l = old.lattice;
        let fields = Fields {
            c: concentration(&old, &PI_OLD),
            a: sample(&old, |p| sym2::exp(&log_a(&l, p))),
            pi: PI_OLD.to_vec(),
        };
        let (out, rep) = transfer_fields(&old, &fields, &old, PHI);
        assert_eq!(out.pi, fields.pi);
        let c_err = out
            .c
            .iter()
            .zip(&fields.c)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let a_err = max_difference(&out.a, &fields.a);
        let (_, convex) = transfer_fields_with(&old, &fields, &old, PHI, TensorScheme::Convex);
        let convex_out = transfer_tensor_with(
            &old.locator(),
            &QuadratureCloud::new(&old),
            &fields.a,
            &old,
            TensorScheme::Convex,
        );
        let convex_err = max_difference(&convex_out.values, &fields.a);
        eprintln!(
            "identity on the torus: c {c_err:.2e} (λ {:.1e}), A by P2 log {a_err:.2e} ({} fallbacks), by convex weights \
             {convex_err:.2e}; fallback points {}",
            rep.lambda, rep.tensor_convex_fallbacks, rep.fallback_points
        );
        assert!(c_err < 1e-13, "{c_err:e}");
        assert!(a_err < 1e-12, "{a_err:e}");
        assert_eq!(rep.tensor_convex_fallbacks, 0);
        assert!((convex.gas[1] - convex.gas[0]).abs() < 1e-14 * convex.gas[0]);
        // Finite locality: the convex weights smooth a little even onto the same points.
        assert!(convex_err < 1e-3, "{convex_err:e}");
    }

    /// The same mesh of the torus with the frames of its elements moved: element t by
    /// `L1` if t ≡ 0, by `−L2` if t ≡ 1 (mod 3), the others kept. So nearly every vertex
    /// star mixes frames.
    fn reframed(m: &PeriodicMesh) -> PeriodicMesh {
        let mut out = m.clone();
        let moved = |t: usize| match t % 3 {
            0 => [1, 0],
            1 => [0, -1],
            _ => [0, 0],
        };
        for (t, sh) in out.shifts.iter_mut().enumerate() {
            let d = moved(t);
            for s in sh.iter_mut() {
                *s = [s[0] + d[0], s[1] + d[1]];
            }
        }
        for e in &mut out.boundary_edges {
            let d = moved(e.triangle);
            e.centre_shift = [e.centre_shift[0] + d[0], e.centre_shift[1] + d[1]];
        }
        out.validate().unwrap();
        out
    }

    #[test]
    fn torus_transfer_does_not_depend_on_the_frames_of_the_elements() {
        // Moving an element's frame by a lattice vector changes no field on the torus, so the
        // transfer must give the same values: the convex weights see each star in one frame.
        let (old, new) = remeshed(0.05, 4.0, true);
        let l = old.lattice;
        let fields = Fields {
            c: concentration(&old, &PI_OLD),
            a: sample(&old, peak(l, peak_centres(&l)[0], 0.08)),
            pi: PI_OLD.to_vec(),
        };
        let (old_f, new_f) = (reframed(&old), reframed(&new));
        assert!((old_f.fluid_area() - old.fluid_area()).abs() < 1e-12);
        let mut worst = [0.0f64; 2];
        for scheme in [TensorScheme::P2Log, TensorScheme::Convex] {
            let (a, ra) = transfer_fields_with(&old, &fields, &new, PHI, scheme);
            let (b, rb) = transfer_fields_with(&old_f, &fields, &new_f, PHI, scheme);
            let k = usize::from(scheme == TensorScheme::Convex);
            worst[k] = max_difference(&a.a, &b.a);
            let c_diff = a.c.iter().zip(&b.c).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(c_diff < 1e-12, "{c_diff:e}");
            assert_eq!(ra.tensor_outside_hull, rb.tensor_outside_hull, "{scheme:?}");
            assert_eq!(ra.fallback_points, rb.fallback_points);
            eprintln!(
                "reframed, {scheme:?}: {} points outside the hulls",
                ra.tensor_outside_hull
            );
        }
        eprintln!(
            "reframed meshes: A differs by {:.2e} (P2 log), {:.2e} (convex)",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1e-11 && worst[1] < 1e-11, "{worst:?}");
    }

    #[test]
    fn torus_transfer_is_the_same_on_translated_meshes() {
        let (old, new) = remeshed(0.05, 4.0, true);
        let l = old.lattice;
        let fields = Fields {
            c: concentration(&old, &PI_OLD),
            a: sample(&old, peak(l, peak_centres(&l)[1], 0.08)),
            pi: PI_OLD.to_vec(),
        };
        let mut worst = [0.0f64; 4];
        for d in [[0.37, -0.21], l.at([0.5, 0.5]), [-1.3, 2.05]] {
            let (old_d, new_d) = (old.translated(d), new.translated(d));
            for scheme in [TensorScheme::P2Log, TensorScheme::Convex] {
                let (a, ra) = transfer_fields_with(&old, &fields, &new, PHI, scheme);
                let (b, rb) = transfer_fields_with(&old_d, &fields, &new_d, PHI, scheme);
                let c_diff = a.c.iter().zip(&b.c).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
                let pi_diff =
                    a.pi.iter()
                        .zip(&b.pi)
                        .map(|(x, y)| (x / y - 1.0).abs())
                        .fold(0.0, f64::max);
                let a_diff = max_difference(&a.a, &b.a);
                let k = usize::from(scheme == TensorScheme::Convex);
                worst[k] = worst[k].max(a_diff);
                worst[2] = worst[2].max(c_diff);
                worst[3] = worst[3].max(pi_diff);
                assert_eq!(ra.tensor_convex_fallbacks, rb.tensor_convex_fallbacks);
                assert_eq!(ra.tensor_outside_hull, rb.tensor_outside_hull);
            }
        }
        eprintln!(
            "translated meshes: A differs by {:.2e} (P2 log), {:.2e} (convex), c by {:.2e}, π by {:.2e} relative",
            worst[0], worst[1], worst[2], worst[3]
        );
        // The peak is 20: differences of rounding only.
        assert!(worst[0] < 1e-11 && worst[1] < 1e-11, "{worst:?}");
        assert!(worst[2] < 1e-12 && worst[3] < 1e-13, "{worst:?}");
    }
}
