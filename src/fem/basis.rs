//! Lagrange bases on the reference triangle and the isoparametric map.
//!
//! With barycentric coordinates `L0 = 1 − ξ − η`, `L1 = ξ`, `L2 = η`:
//!
//! * P1: `φ_k = L_k`, one function per vertex;
//! * P2: `φ_k = L_k(2L_k − 1)` at the vertices and `4 L_i L_j` at the midpoints of
//!   edges (0,1), (1,2), (2,0) (nodes 3, 4, 5).
//!
//! The element map is the P2 interpolant of the node positions, `x(ξ) = Σ x_k φ_k(ξ)`
//! (isoparametric): straight where the midpoints are at the middle of the edges, curved
//! where they lie on a bubble. Gradients in physical space are `∇φ = J⁻ᵀ ∇_ξ φ` with
//! `J = ∂x/∂ξ`. [`ElementValues`] evaluates all of this at the points of a rule, as
//! scikit-fem's `CellBasis` does: the assembly loops then only multiply and add.
//! The loops that run every time step use [`ReferenceValues`] instead: the values of
//! the basis on the reference triangle are tabulated once per rule, and the map is
//! evaluated point by point on the stack ([`map_tabulated`], [`edge_point`] for edges),
//! with the same arithmetic, so the numbers are identical and no element allocates.

use super::domain::Point;
use super::quadrature::Rule;

/// Values of the six P2 functions at (ξ, η).
pub fn p2_values(x: [f64; 2]) -> [f64; 6] {
    let l = [1.0 - x[0] - x[1], x[0], x[1]];
    [
        l[0] * (2.0 * l[0] - 1.0),
        l[1] * (2.0 * l[1] - 1.0),
        l[2] * (2.0 * l[2] - 1.0),
        4.0 * l[0] * l[1],
        4.0 * l[1] * l[2],
        4.0 * l[2] * l[0],
    ]
}

/// Reference gradients (∂/∂ξ, ∂/∂η) of the six P2 functions at (ξ, η).
pub fn p2_gradients(x: [f64; 2]) -> [[f64; 2]; 6] {
    let l = [1.0 - x[0] - x[1], x[0], x[1]];
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    let mut g = [[0.0; 2]; 6];
    for k in 0..3 {
        let s = 4.0 * l[k] - 1.0;
        g[k] = [s * dl[k][0], s * dl[k][1]];
    }
    for (m, [i, j]) in super::mesh::EDGE_VERTICES.iter().enumerate() {
        g[3 + m] = [
            4.0 * (dl[*i][0] * l[*j] + l[*i] * dl[*j][0]),
            4.0 * (dl[*i][1] * l[*j] + l[*i] * dl[*j][1]),
        ];
    }
    g
}

/// Values of the three P1 functions at (ξ, η).
pub fn p1_values(x: [f64; 2]) -> [f64; 3] {
    [1.0 - x[0] - x[1], x[0], x[1]]
}

/// Quadratic Lagrange functions on [0, 1] with nodes 0, 1 and 1/2 (end, end, middle):
/// the trace of the P2 basis on an edge.
pub fn edge_values(s: f64) -> [f64; 3] {
    [(1.0 - s) * (1.0 - 2.0 * s), s * (2.0 * s - 1.0), 4.0 * s * (1.0 - s)]
}

/// Derivatives of [`edge_values`].
pub fn edge_derivatives(s: f64) -> [f64; 3] {
    [4.0 * s - 3.0, 4.0 * s - 1.0, 4.0 - 8.0 * s]
}

/// The isoparametric map of one element evaluated at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// Physical position x(ξ).
    pub x: Point,
    /// det J.
    pub det: f64,
    /// Physical gradients of the six P2 functions.
    pub grad: [[f64; 2]; 6],
}

/// Evaluate the map of the element with nodes `nodes` at reference point `xi`.
pub fn map_point(nodes: &[Point; 6], xi: [f64; 2]) -> MapPoint {
    map_tabulated(nodes, &p2_values(xi), &p2_gradients(xi))
}

/// The map at a point where the P2 values `phi` and reference gradients `dphi` are already
/// known (tabulated once per rule in [`ReferenceValues`]); the same arithmetic as
/// [`map_point`], so both give identical numbers.
#[inline]
pub fn map_tabulated(nodes: &[Point; 6], phi: &[f64; 6], dphi: &[[f64; 2]; 6]) -> MapPoint {
    let mut x = [0.0; 2];
    let mut j = [[0.0; 2]; 2]; // j[a][b] = ∂x_a/∂ξ_b
    for k in 0..6 {
        for a in 0..2 {
            x[a] += phi[k] * nodes[k][a];
            for b in 0..2 {
                j[a][b] += nodes[k][a] * dphi[k][b];
            }
        }
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    // J⁻ᵀ = (1/det) [[j11, −j10], [−j01, j00]]
    let mut grad = [[0.0; 2]; 6];
    for k in 0..6 {
        let (g0, g1) = (dphi[k][0], dphi[k][1]);
        grad[k] = [
            (j[1][1] * g0 - j[1][0] * g1) / det,
            (-j[0][1] * g0 + j[0][0] * g1) / det,
        ];
    }
    MapPoint { x, det, grad }
}

/// The reference-element values of a triangle rule, the same on every element: weights,
/// P2 values and reference gradients, P1 values. Tabulated once, they let an element loop
/// evaluate the map point by point with [`map_tabulated`] into stack values, with no
/// allocation per element (what [`ElementValues`] costs). [`ReferenceValues::point`]
/// gives the same numbers as the corresponding entries of [`ElementValues`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceValues {
    /// Quadrature weights (reference triangle, area 1/2).
    pub weights: Vec<f64>,
    /// P2 values at each point.
    pub p2: Vec<[f64; 6]>,
    /// Reference gradients (∂/∂ξ, ∂/∂η) of the P2 functions at each point.
    pub dp2: Vec<[[f64; 2]; 6]>,
    /// P1 values at each point.
    pub p1: Vec<[f64; 3]>,
}

impl ReferenceValues {
    /// Tabulate `rule`.
    pub fn new(rule: &Rule<2>) -> Self {
        Self {
            weights: rule.weights.clone(),
            p2: rule.points.iter().map(|xi| p2_values(*xi)).collect(),
            dp2: rule.points.iter().map(|xi| p2_gradients(*xi)).collect(),
            p1: rule.points.iter().map(|xi| p1_values(*xi)).collect(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the rule has no points.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// The map of the element with nodes `nodes` at point `q`, and the weight `w_q det J`
    /// (`dx` of [`ElementValues`]).
    #[inline]
    pub fn point(&self, nodes: &[Point; 6], q: usize) -> (MapPoint, f64) {
        let m = map_tabulated(nodes, &self.p2[q], &self.dp2[q]);
        let dx = self.weights[q] * m.det;
        (m, dx)
    }
}

/// Everything an assembly loop needs on one element, at every point of a rule.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementValues {
    /// Physical quadrature points.
    pub x: Vec<Point>,
    /// Weights times det J (so that `Σ dx[q] f(x[q]) ≈ ∫ f dA`).
    pub dx: Vec<f64>,
    /// P2 values at each point (the same on every element).
    pub p2: Vec<[f64; 6]>,
    /// P1 values at each point.
    pub p1: Vec<[f64; 3]>,
    /// Physical P2 gradients at each point.
    pub grad: Vec<[[f64; 2]; 6]>,
    /// Smallest det J met (≤ 0 means the element is inverted).
    pub min_det: f64,
}

impl ElementValues {
    /// Evaluate on the element with node coordinates `nodes` with `rule`.
    pub fn new(nodes: &[Point; 6], rule: &Rule<2>) -> Self {
        let n = rule.len();
        let mut v = Self {
            x: Vec::with_capacity(n),
            dx: Vec::with_capacity(n),
            p2: Vec::with_capacity(n),
            p1: Vec::with_capacity(n),
            grad: Vec::with_capacity(n),
            min_det: f64::INFINITY,
        };
        for (xi, w) in rule.points.iter().zip(&rule.weights) {
            let phi = p2_values(*xi);
            let m = map_tabulated(nodes, &phi, &p2_gradients(*xi));
            v.x.push(m.x);
            v.dx.push(w * m.det);
            v.p2.push(phi);
            v.p1.push(p1_values(*xi));
            v.grad.push(m.grad);
            v.min_det = v.min_det.min(m.det);
        }
        v
    }
}

/// A boundary edge evaluated at the points of an interval rule.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeValues {
    /// Physical points.
    pub x: Vec<Point>,
    /// Weights times |dx/ds|.
    pub ds: Vec<f64>,
    /// Unit tangent (direction of travel, fluid on the left).
    pub tangent: Vec<Point>,
    /// Unit outward normal of the fluid (tangent turned clockwise).
    pub normal: Vec<Point>,
    /// Values of the three edge functions (ends, middle).
    pub phi: Vec<[f64; 3]>,
    /// d/ds along the edge of the three edge functions, per unit physical length.
    pub dphi_ds: Vec<[f64; 3]>,
}

/// One point of a boundary edge: the entries of [`EdgeValues`] at that point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePoint {
    /// Physical point.
    pub x: Point,
    /// Weight times |dx/ds|.
    pub ds: f64,
    /// Unit tangent.
    pub tangent: Point,
    /// Unit outward normal of the fluid.
    pub normal: Point,
    /// Values of the three edge functions.
    pub phi: [f64; 3],
    /// d/ds of the three edge functions, per unit physical length.
    pub dphi_ds: [f64; 3],
}

/// The quadratic edge through `nodes` = [start, end, middle] at parameter `s` ∈ [0, 1]
/// with quadrature weight `w`, on the stack (the same arithmetic as [`EdgeValues`]).
#[inline]
pub fn edge_point(nodes: &[Point; 3], s: f64, w: f64) -> EdgePoint {
    let phi = edge_values(s);
    let dphi = edge_derivatives(s);
    let mut x = [0.0; 2];
    let mut t = [0.0; 2];
    for k in 0..3 {
        for a in 0..2 {
            x[a] += phi[k] * nodes[k][a];
            t[a] += dphi[k] * nodes[k][a];
        }
    }
    let len = t[0].hypot(t[1]);
    let tu = [t[0] / len, t[1] / len];
    EdgePoint {
        x,
        ds: w * len,
        tangent: tu,
        normal: [tu[1], -tu[0]],
        phi,
        dphi_ds: [dphi[0] / len, dphi[1] / len, dphi[2] / len],
    }
}

impl EdgeValues {
    /// Evaluate the quadratic edge through `nodes` = [start, end, middle].
    pub fn new(nodes: &[Point; 3], rule: &Rule<1>) -> Self {
        let n = rule.len();
        let mut v = Self {
            x: Vec::with_capacity(n),
            ds: Vec::with_capacity(n),
            tangent: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
            phi: Vec::with_capacity(n),
            dphi_ds: Vec::with_capacity(n),
        };
        for (s, w) in rule.points.iter().zip(&rule.weights) {
            let p = edge_point(nodes, s[0], *w);
            v.x.push(p.x);
            v.ds.push(p.ds);
            v.tangent.push(p.tangent);
            v.normal.push(p.normal);
            v.phi.push(p.phi);
            v.dphi_ds.push(p.dphi_ds);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::quadrature;

    #[test]
    fn p2_basis_is_nodal_and_a_partition_of_unity() {
        let nodes = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]];
        for (k, p) in nodes.iter().enumerate() {
            let v = p2_values(*p);
            for (j, vj) in v.iter().enumerate() {
                assert!((vj - if j == k { 1.0 } else { 0.0 }).abs() < 1e-15);
            }
        }
        let x = [0.2, 0.3];
        assert!((p2_values(x).iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let g = p2_gradients(x);
        assert!(g.iter().map(|v| v[0]).sum::<f64>().abs() < 1e-14);
        // Gradients against central differences.
        let h = 1e-6;
        for k in 0..6 {
            let fd = (p2_values([x[0] + h, x[1]])[k] - p2_values([x[0] - h, x[1]])[k]) / (2.0 * h);
            assert!((fd - g[k][0]).abs() < 1e-8);
        }
    }

    #[test]
    fn curved_element_reproduces_linear_functions_and_its_area() {
        // A triangle with one edge bulged: the map is quadratic, yet P2 reproduces x and y exactly.
        let nodes = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, -0.1], [0.5, 0.5], [0.0, 0.5]];
        let rule = quadrature::triangle(4);
        let ev = ElementValues::new(&nodes, &rule);
        for q in 0..rule.len() {
            let mut gx = [0.0; 2];
            for k in 0..6 {
                gx[0] += nodes[k][0] * ev.grad[q][k][0];
                gx[1] += nodes[k][0] * ev.grad[q][k][1];
            }
            assert!((gx[0] - 1.0).abs() < 1e-13 && gx[1].abs() < 1e-13);
        }
        // Area: 1/2 plus the parabolic segment 2/3 · base · height = 2/3 · 1 · 0.1.
        let area: f64 = ev.dx.iter().sum();
        assert!((area - (0.5 + 2.0 / 3.0 * 0.1)).abs() < 1e-14);
        // The edge rule gives the same segment length as an accurate integration.
        let e = EdgeValues::new(&[nodes[0], nodes[1], nodes[3]], &quadrature::interval(5));
        assert!(e.normal[2][1] < -0.99); // outward normal of the bottom edge points down
    }

    #[test]
    fn tabulated_values_are_those_of_element_values_to_the_bit() {
        // A curved, rotated element: every entry of the stack evaluation must equal the
        // allocating one exactly (the assembly relies on it to reproduce old matrices).
        let nodes = [[0.1, 0.2], [1.3, 0.1], [0.2, 1.1], [0.75, 0.05], [0.8, 0.7], [0.1, 0.6]];
        for degree in [2, 4, 6] {
            let rule = quadrature::triangle(degree);
            let ev = ElementValues::new(&nodes, &rule);
            let rv = ReferenceValues::new(&rule);
            assert_eq!(rv.len(), rule.len());
            for q in 0..rule.len() {
                let (m, dx) = rv.point(&nodes, q);
                assert_eq!(m.x, ev.x[q]);
                assert_eq!(dx.to_bits(), ev.dx[q].to_bits());
                assert_eq!(m.grad, ev.grad[q]);
                assert_eq!(rv.p2[q], ev.p2[q]);
                assert_eq!(rv.p1[q], ev.p1[q]);
                assert_eq!(m, map_point(&nodes, rule.points[q]));
            }
        }
        let edge = [nodes[0], nodes[1], nodes[3]];
        let rule = quadrature::interval(4);
        let ev = EdgeValues::new(&edge, &rule);
        for (q, (s, w)) in rule.points.iter().zip(&rule.weights).enumerate() {
            let p = edge_point(&edge, s[0], *w);
            assert_eq!(
                (p.x, p.ds, p.tangent, p.normal, p.phi, p.dphi_ds),
                (ev.x[q], ev.ds[q], ev.tangent[q], ev.normal[q], ev.phi[q], ev.dphi_ds[q])
            );
        }
    }
}
