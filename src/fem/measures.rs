//! Integrals over the discrete (curved) geometry: areas, arc lengths, their rates of
//! change under a velocity field, and integrals of finite-element fields.
//!
//! Everything is computed on the isoparametric geometry, the same one the assembly
//! sees, so the discrete identities (fluid incompressibility, gas conservation, the
//! trace identity and eq (22)) hold to round-off rather than to discretisation error.
//!
//! * Bubble sector area: `w_i a_i = −½ ∫_arc (x − c_i) × dx` (the radial sides of the
//!   sector, through the centre, contribute nothing).
//! * Sector area rate (docs/model.md §5.6): `w_i ȧ_i = −∫_arc u·n ds + ε·h·|segment|` for a
//!   bubble whose sector has a side on a mirror at offset h (bubble 2 on O2A).
//! * Arc length rate: `Ċ = ∫ t·∂_s u ds` (the arc is a material curve).
//!
//! The integrals of fields ([`integrate`], [`integrate_p1`], [`integrate_p2`]) need only the
//! elements, so they take any [`DiffusionMesh`]: the symmetry cell's [`Mesh`] or the
//! torus's, whose elements are integrated in their unwrapped frames.

use super::basis::{ReferenceValues, edge_point};
use super::diffusion::DiffusionMesh;
use super::domain::{Point, SideKind};
use super::mesh::Mesh;
use super::quadrature;

fn edge_nodes(mesh: &Mesh, nodes: [usize; 3]) -> [Point; 3] {
    [mesh.nodes[nodes[0]], mesh.nodes[nodes[1]], mesh.nodes[nodes[2]]]
}

/// The points of `rule` on the edge through `nodes` (evaluated on the stack).
fn edge_points(nodes: [Point; 3], rule: &quadrature::Rule<1>) -> impl Iterator<Item = super::basis::EdgePoint> + '_ {
    rule.points
        .iter()
        .zip(&rule.weights)
        .map(move |(s, w)| edge_point(&nodes, s[0], *w))
}

/// Whole-bubble area a_i (the sector inside the domain divided by its weight).
pub fn bubble_area(mesh: &Mesh, bubble: usize) -> f64 {
    let c = mesh.bubbles[bubble].centre;
    let rule = quadrature::interval(3);
    let sides = mesh.bubble_sides(bubble);
    let mut s = 0.0;
    for e in mesh.boundary_edges.iter().filter(|e| sides.contains(&e.side)) {
        for p in edge_points(edge_nodes(mesh, e.nodes), &rule) {
            let r = [p.x[0] - c[0], p.x[1] - c[1]];
            s += p.ds * (r[0] * p.tangent[1] - r[1] * p.tangent[0]);
        }
    }
    -0.5 * s / mesh.bubbles[bubble].weight
}

/// Length of the part of bubble `bubble`'s surface inside the domain (C_i of eq 22).
pub fn arc_length(mesh: &Mesh, bubble: usize) -> f64 {
    let rule = quadrature::interval(5);
    let sides = mesh.bubble_sides(bubble);
    mesh.boundary_edges
        .iter()
        .filter(|e| sides.contains(&e.side))
        .map(|e| edge_points(edge_nodes(mesh, e.nodes), &rule).map(|p| p.ds).sum::<f64>())
        .sum()
}

/// Segments of offset mirrors inside bubble `bubble`: (offset h, length |node − centre|).
pub fn mirror_segments(mesh: &Mesh, bubble: usize) -> Vec<(f64, f64)> {
    let c = mesh.bubbles[bubble].centre;
    let mut out = Vec::new();
    for (node, sides) in mesh.node_sides().iter().enumerate() {
        let on_bubble = sides
            .iter()
            .any(|&s| matches!(mesh.sides[s], SideKind::Bubble { index } if index == bubble));
        let offset = sides.iter().find_map(|&s| match mesh.sides[s] {
            SideKind::Mirror { offset, .. } if offset != 0.0 => Some(offset),
            _ => None,
        });
        if let (true, Some(h)) = (on_bubble, offset) {
            let x = mesh.nodes[node];
            out.push((h, (x[0] - c[0]).hypot(x[1] - c[1])));
        }
    }
    out
}

/// Whole-bubble area rate ȧ_i for nodal velocities `u` and expansion rate `eps`.
pub fn bubble_area_rate(mesh: &Mesh, bubble: usize, u: &[[f64; 2]], eps: f64) -> f64 {
    let rule = quadrature::interval(3);
    let sides = mesh.bubble_sides(bubble);
    let mut flux = 0.0;
    for e in mesh.boundary_edges.iter().filter(|e| sides.contains(&e.side)) {
        for p in edge_points(edge_nodes(mesh, e.nodes), &rule) {
            let mut uq = [0.0; 2];
            for k in 0..3 {
                uq[0] += p.phi[k] * u[e.nodes[k]][0];
                uq[1] += p.phi[k] * u[e.nodes[k]][1];
            }
            flux += p.ds * (uq[0] * p.normal[0] + uq[1] * p.normal[1]);
        }
    }
    let segments: f64 = mirror_segments(mesh, bubble).iter().map(|(h, l)| eps * h * l).sum();
    (-flux + segments) / mesh.bubbles[bubble].weight
}

/// Rate of change of the arc length of bubble `bubble` (Ċ_i of eq 22).
pub fn arc_length_rate(mesh: &Mesh, bubble: usize, u: &[[f64; 2]]) -> f64 {
    let rule = quadrature::interval(4);
    let sides = mesh.bubble_sides(bubble);
    let mut s = 0.0;
    for e in mesh.boundary_edges.iter().filter(|e| sides.contains(&e.side)) {
        for p in edge_points(edge_nodes(mesh, e.nodes), &rule) {
            for k in 0..3 {
                let du = u[e.nodes[k]];
                s += p.ds * p.dphi_ds[k] * (du[0] * p.tangent[0] + du[1] * p.tangent[1]);
            }
        }
    }
    s
}

/// Fluid area of the discrete domain (on the torus, `PeriodicMesh::fluid_area` computes the
/// same with a rule of its own).
pub fn fluid_area<M: DiffusionMesh + ?Sized>(mesh: &M) -> f64 {
    integrate(mesh, 2, |_, _, _| 1.0)
}

/// `∫ f dA` where `f(element, point index, x)` is evaluated at the points of the
/// triangle rule of degree `degree`, `x` in the element's frame (its unwrapped frame on the
/// torus, so the integral is over the fluid of one cell).
pub fn integrate<M: DiffusionMesh + ?Sized>(mesh: &M, degree: usize, f: impl Fn(usize, usize, Point) -> f64) -> f64 {
    let rv = ReferenceValues::new(&quadrature::triangle(degree));
    let mut s = 0.0;
    for t in 0..mesh.triangles().len() {
        let nodes = mesh.element_nodes(t);
        for q in 0..rv.len() {
            let (m, dx) = rv.point(&nodes, q);
            s += dx * f(t, q, m.x);
        }
    }
    s
}

/// `∫ u_h dA` of a P1 field given at the vertices.
pub fn integrate_p1<M: DiffusionMesh + ?Sized>(mesh: &M, values: &[f64]) -> f64 {
    let rule = quadrature::triangle(4);
    let p1: Vec<[f64; 3]> = rule.points.iter().map(|x| super::basis::p1_values(*x)).collect();
    integrate(mesh, 4, |t, q, _| {
        let tri = &mesh.triangles()[t];
        (0..3).map(|i| p1[q][i] * values[tri[i]]).sum()
    })
}

/// `∫ u_h dA` of a P2 field given at the nodes (on the symmetry cell's [`Mesh`] or the
/// torus's mesh: any [`DiffusionMesh`]), exact on the isoparametric geometry.
pub fn integrate_p2<M: DiffusionMesh + ?Sized>(mesh: &M, values: &[f64]) -> f64 {
    let rule = quadrature::triangle(4);
    let p2: Vec<[f64; 6]> = rule.points.iter().map(|x| super::basis::p2_values(*x)).collect();
    integrate(mesh, 4, |t, q, _| {
        let tri = &mesh.triangles()[t];
        (0..6).map(|k| p2[q][k] * values[tri[k]]).sum()
    })
}

/// `½ ∫ x dy − y dx` along the quadratic edge from `a` through `m` to `b` (2-point Gauss: exact).
pub fn quadratic_area_term(a: Point, m: Point, b: Point) -> f64 {
    let g = 0.5 / 3f64.sqrt();
    let mut sum = 0.0;
    for u in [0.5 - g, 0.5 + g] {
        let (la, lb, lm) = ((1.0 - u) * (1.0 - 2.0 * u), u * (2.0 * u - 1.0), 4.0 * u * (1.0 - u));
        let (da, db, dm) = (4.0 * u - 3.0, 4.0 * u - 1.0, 4.0 - 8.0 * u);
        let x = [la * a[0] + lb * b[0] + lm * m[0], la * a[1] + lb * b[1] + lm * m[1]];
        let d = [da * a[0] + db * b[0] + dm * m[0], da * a[1] + db * b[1] + dm * m[1]];
        sum += 0.25 * (x[0] * d[1] - x[1] * d[0]);
    }
    sum
}
