//! Remeshing a moved mesh: its current domain, a film-thickness size field, and a fresh mesh.
//!
//! In the time-dependent hex simulation the mesh moves with the fluid: bubble surfaces
//! deform, the films between bubbles thin, elements stretch, and boundary nodes slide
//! along the surfaces. [`remesh`] builds a fresh mesh of the *current* domain:
//!
//! 1. [`domain_of`]: the domain bounded by the mesh's P2 boundary. A mirror side becomes the
//!    [`Curve::Line`] between its current end nodes (mirror nodes stay on their lines); a
//!    bubble or free side becomes the [`Curve::Chain`] through its nodes
//!    `[v, m, v, m, …, v]`, i.e. exactly the mesh's quadratic boundary edges. Side kinds
//!    and bubbles are copied, so the new mesh has the same sides (indices and kinds) and
//!    bubbles as the old one; `cell_area` = fluid area + Σ weight·[`bubble_area`](measures::bubble_area).
//! 2. [`film_size_field`]: the target size `h(x) = clamp(t(x)/n, h_min, h_max)` from the local
//!    fluid thickness `t(x)` (below), with `n` = [`RemeshOptions::elements_across`].
//! 3. [`mesh_domain`] of that domain with that size field. Boundary vertices are placed along
//!    each chain at equal steps of `∫ ds/h` (and of turning angle), wherever the old nodes
//!    had bunched up: the tangential redistribution the surfaces need (their nodes drift
//!    along them with the fluid) comes for free.
//! 4. Optionally ([`RemeshOptions::preserve_side_areas`], on by default) the midpoints of the
//!    new boundary edges of every chain side are moved along their normals by one common
//!    distance `λ` so that the side's area term `½∫ x dy − y dx` equals the old one. The term
//!    is linear in an edge's midpoint `m`: moving `m` by `λ n` (n the outward unit normal of
//!    the chord `b − a`) changes it by exactly `(2/3) λ |b − a|`, so
//!    `λ = (I_old − I_new) / ((2/3) Σ |b − a|)`. Corners do not move, so the fluid area and
//!    every bubble area of the new mesh equal the old ones to rounding (without this they
//!    differ by the re-interpolation error, O(h⁴) per unit length). `λ` is of the size of
//!    that error, far below the mesh size.
//!
//! # The local thickness t(x)
//!
//! `t(x)` is the sum of the distances to the nearest and the second-nearest walls (bubble
//! surfaces and free sides, with their images in the mirror lines): the film thickness
//! inside a film. It and its evaluation are described in [`super::film`].
//!
//! # When to remesh
//!
//! [`needs_remesh`] says why a mesh should be replaced, or `None`: smallest angle below
//! [`RemeshOptions::trigger_min_angle_deg`] (15°), aspect ratio above
//! [`RemeshOptions::trigger_max_aspect`] (6), a curved element whose smallest `det J` falls
//! below [`RemeshOptions::trigger_min_jacobian_ratio`] (0.3) of its straight triangle's
//! (the minimum of the quadratic `det J` over the triangle, found exactly), or a triangle
//! whose longest edge exceeds [`RemeshOptions::trigger_size_factor`] (2) times the target
//! size `clamp(t/n, h_min, h_max)` at its centroid — fewer than about `n/2` elements across
//! a film, or elements twice `h_max` (the lattice expands and so does the mesh). A fresh
//! mesh from [`remesh`] passes all four with margin (its edges are at most 1.3 h).

use super::basis::p2_gradients;
use super::domain::{Curve, Domain, Point, Side, SideKind};
pub use super::film::FilmThickness;
use super::measures;
use super::mesh::Mesh;
use super::mesher::{MeshError, MeshOptions, mesh_domain};
use super::quality::{QualityReport, quality};
use std::collections::HashMap;

/// Options of [`remesh`] and [`needs_remesh`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RemeshOptions {
    /// Largest target edge length (default 0.1).
    pub h_max: f64,
    /// Elements across a film: `h = t/elements_across` where the film is thin (default 4).
    pub elements_across: f64,
    /// Smallest target edge length, however thin a film (default 0.005).
    pub h_min: f64,
    /// Angle limit of the mesher's Delaunay refinement, degrees (default 25).
    pub min_angle_deg: f64,
    /// Vertex budget of the mesher (default two million).
    pub max_vertices: usize,
    /// Restore the area term of every chain side after meshing (default true): see the
    /// [module documentation](self), step 4.
    pub preserve_side_areas: bool,
    /// [`needs_remesh`]: smallest acceptable angle, degrees (default 15).
    pub trigger_min_angle_deg: f64,
    /// [`needs_remesh`]: largest acceptable aspect ratio ([`quality`]'s measure, default 6).
    pub trigger_max_aspect: f64,
    /// [`needs_remesh`]: smallest acceptable `min det J / det J of the straight triangle` (default 0.3).
    pub trigger_min_jacobian_ratio: f64,
    /// [`needs_remesh`]: largest acceptable `longest edge / clamp(t/n, h_min, h_max)` (default 2).
    pub trigger_size_factor: f64,
}

impl Default for RemeshOptions {
    fn default() -> Self {
        Self {
            h_max: 0.1,
            elements_across: 4.0,
            h_min: 0.005,
            min_angle_deg: 25.0,
            max_vertices: 2_000_000,
            preserve_side_areas: true,
            trigger_min_angle_deg: 15.0,
            trigger_max_aspect: 6.0,
            trigger_min_jacobian_ratio: 0.3,
            trigger_size_factor: 2.0,
        }
    }
}

impl RemeshOptions {
    /// The default options with `h_max = h` and `h_min = h/20`.
    pub fn with_h(h: f64) -> Self {
        Self {
            h_max: h,
            h_min: h / 20.0,
            ..Self::default()
        }
    }

    /// The options of the mesher.
    pub fn mesh_options(&self) -> MeshOptions {
        MeshOptions {
            h_max: self.h_max,
            min_angle_deg: self.min_angle_deg,
            max_vertices: self.max_vertices,
        }
    }

    /// Check every option is in its allowed range; the error names the offending field.
    pub fn validate(&self) -> Result<(), MeshError> {
        self.mesh_options().validate()?;
        let invalid = |field: &'static str, value: f64, allowed: &'static str| {
            Err(MeshError::InvalidOption {
                field,
                value: value.to_string(),
                allowed,
            })
        };
        if !(self.h_min > 0.0 && self.h_min <= self.h_max) {
            return invalid("h_min", self.h_min, "a length in (0, h_max]");
        }
        if !(self.elements_across >= 1.0 && self.elements_across.is_finite()) {
            return invalid("elements_across", self.elements_across, "a finite number ≥ 1");
        }
        if !(self.trigger_min_angle_deg >= 0.0 && self.trigger_min_angle_deg < 60.0) {
            return invalid(
                "trigger_min_angle_deg",
                self.trigger_min_angle_deg,
                "an angle in [0, 60) degrees",
            );
        }
        if self.trigger_max_aspect.is_nan() || self.trigger_max_aspect < 1.0 {
            return invalid("trigger_max_aspect", self.trigger_max_aspect, "a ratio ≥ 1");
        }
        if !(self.trigger_min_jacobian_ratio >= 0.0 && self.trigger_min_jacobian_ratio < 1.0) {
            return invalid(
                "trigger_min_jacobian_ratio",
                self.trigger_min_jacobian_ratio,
                "a ratio in [0, 1)",
            );
        }
        if self.trigger_size_factor.is_nan() || self.trigger_size_factor < 1.0 {
            return invalid("trigger_size_factor", self.trigger_size_factor, "a factor ≥ 1");
        }
        Ok(())
    }
}

/// The current domain of a (moved) mesh: see the [module documentation](self), step 1.
///
/// Fails if the boundary edges of a side do not form one path, or the sides do not close
/// into a counter-clockwise loop.
pub fn domain_of(mesh: &Mesh) -> Result<Domain, MeshError> {
    let mut sides = Vec::with_capacity(mesh.sides.len());
    for (k, kind) in mesh.sides.iter().enumerate() {
        let edges = side_path(mesh, k)?;
        let first = mesh.nodes[edges[0][0]];
        let last = mesh.nodes[edges[edges.len() - 1][1]];
        let curve = match kind {
            SideKind::Mirror { .. } => Curve::Line { from: first, to: last },
            SideKind::Bubble { .. } | SideKind::Free => {
                let mut points = Vec::with_capacity(2 * edges.len() + 1);
                points.push(first);
                for e in &edges {
                    points.push(mesh.nodes[e[2]]);
                    points.push(mesh.nodes[e[1]]);
                }
                Curve::chain(points).map_err(|e| MeshError::InvalidDomain(format!("side {k}: {e}")))?
            }
        };
        sides.push(Side { curve, kind: *kind });
    }
    let mut domain = Domain {
        sides,
        bubbles: mesh.bubbles.clone(),
        cell_area: 0.0,
    };
    domain.validate().map_err(MeshError::InvalidDomain)?;
    domain.cell_area = domain.fluid_area()
        + (0..mesh.bubbles.len())
            .map(|i| mesh.bubbles[i].weight * measures::bubble_area(mesh, i))
            .sum::<f64>();
    Ok(domain)
}

/// The boundary edges of side `k` as `[start, end, mid]` node triples, in order along the side.
fn side_path(mesh: &Mesh, k: usize) -> Result<Vec<[usize; 3]>, MeshError> {
    let edges: Vec<[usize; 3]> = mesh.edges_on_side(k).map(|e| e.nodes).collect();
    let broken = |what: &str| MeshError::InvalidDomain(format!("the boundary edges of side {k} {what}"));
    if edges.is_empty() {
        return Err(broken("are missing"));
    }
    let by_start: HashMap<usize, usize> = edges.iter().enumerate().map(|(i, e)| (e[0], i)).collect();
    let ends: std::collections::HashSet<usize> = edges.iter().map(|e| e[1]).collect();
    if by_start.len() != edges.len() {
        return Err(broken("branch"));
    }
    let starts: Vec<usize> = (0..edges.len()).filter(|&i| !ends.contains(&edges[i][0])).collect();
    if starts.len() != 1 {
        return Err(broken("do not form one open path"));
    }
    let mut path = Vec::with_capacity(edges.len());
    let mut i = starts[0];
    loop {
        path.push(edges[i]);
        match by_start.get(&edges[i][1]) {
            Some(&j) if path.len() < edges.len() => i = j,
            Some(_) => return Err(broken("form a loop")),
            None => break,
        }
    }
    if path.len() != edges.len() {
        return Err(broken("do not form one path"));
    }
    Ok(path)
}

/// The film-thickness size field of `domain`: `h(x) = clamp(t(x)/elements_across, h_min,
/// h_max)`, with `t` the local thickness of the [module documentation](self).
pub fn film_size_field(
    domain: &Domain,
    h_max: f64,
    elements_across: f64,
    h_min: f64,
) -> impl Fn(Point) -> f64 + Send + Sync + use<> {
    // 1% over the cap so that thicknesses just below n·h_max are still resolved.
    let film = FilmThickness::new(domain, 1.01 * elements_across * h_max);
    move |x| (film.at(x) / elements_across).min(h_max).max(h_min)
}

/// A fresh mesh of the current domain of `mesh` (see the [module documentation](self)),
/// with the same sides and bubbles.
pub fn remesh(mesh: &Mesh, options: &RemeshOptions) -> Result<Mesh, MeshError> {
    options.validate()?;
    let domain = domain_of(mesh)?;
    remesh_domain(&domain, options)
}

/// Mesh `domain` with the film-thickness size field of `options` (steps 2–4 of [`remesh`]);
/// also a good first mesh of a domain with thin films.
pub fn remesh_domain(domain: &Domain, options: &RemeshOptions) -> Result<Mesh, MeshError> {
    options.validate()?;
    let field = film_size_field(domain, options.h_max, options.elements_across, options.h_min);
    let mut mesh = mesh_domain(domain, &options.mesh_options(), Some(&field))?;
    if options.preserve_side_areas {
        restore_side_areas(&mut mesh, domain);
    }
    Ok(mesh)
}

/// Step 4 of [`remesh`]: move the boundary midpoints of every chain side along the chord
/// normals so that the side's area term is the domain's.
fn restore_side_areas(mesh: &mut Mesh, domain: &Domain) {
    for (k, side) in domain.sides.iter().enumerate() {
        let Curve::Chain(chain) = &side.curve else { continue };
        let edges: Vec<[usize; 3]> = mesh.edges_on_side(k).map(|e| e.nodes).collect();
        let (mut current, mut chords) = (0.0, 0.0);
        for e in &edges {
            let [a, b, m] = e.map(|n| mesh.nodes[n]);
            current += measures::quadratic_area_term(a, m, b);
            chords += (b[0] - a[0]).hypot(b[1] - a[1]);
        }
        let lambda = (chain.area_term() - current) / (2.0 / 3.0 * chords);
        for e in &edges {
            let [a, b] = [mesh.nodes[e[0]], mesh.nodes[e[1]]];
            let t = [b[0] - a[0], b[1] - a[1]];
            let l = t[0].hypot(t[1]);
            let m = &mut mesh.nodes[e[2]];
            m[0] += lambda * t[1] / l;
            m[1] -= lambda * t[0] / l;
        }
    }
}

/// Smallest `det J` of the quadratic map of triangle `t` over the whole triangle, divided
/// by the `det J` of its straight triangle (1 for a straight element, ≤ 0 if inverted).
///
/// `det J` is a quadratic polynomial on the reference triangle, determined by its values at
/// the vertices and edge midpoints; its minimum is at a vertex, at an interior critical
/// point of an edge, or at the interior critical point, and all are checked.
pub fn jacobian_ratio(mesh: &Mesh, t: usize) -> f64 {
    let tri = &mesh.triangles[t];
    jacobian_ratio_of(&std::array::from_fn(|k| mesh.nodes[tri[k]]))
}

/// [`jacobian_ratio`] of the six-node triangle `x` (vertices, then the midpoints of
/// edges 01, 12, 20).
pub fn jacobian_ratio_of(x: &[Point; 6]) -> f64 {
    let det = |xi: [f64; 2]| {
        let g = p2_gradients(xi);
        let mut j = [[0.0; 2]; 2];
        for k in 0..6 {
            for a in 0..2 {
                for b in 0..2 {
                    j[a][b] += x[k][a] * g[k][b];
                }
            }
        }
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    };
    let f = [
        det([0.0, 0.0]),
        det([1.0, 0.0]),
        det([0.0, 1.0]),
        det([0.5, 0.0]),
        det([0.5, 0.5]),
        det([0.0, 0.5]),
    ];
    let mut min = f[0].min(f[1]).min(f[2]);
    // Edges: g(τ) = g0 + β τ + α τ² through (g0, gm, g1) at τ = 0, ½, 1.
    for (g0, gm, g1) in [(f[0], f[3], f[1]), (f[1], f[4], f[2]), (f[0], f[5], f[2])] {
        let alpha = 2.0 * (g0 - 2.0 * gm + g1);
        let beta = -3.0 * g0 + 4.0 * gm - g1;
        if alpha > 0.0 {
            let tau = -beta / (2.0 * alpha);
            if tau > 0.0 && tau < 1.0 {
                min = min.min(g0 + beta * tau + alpha * tau * tau);
            }
        }
    }
    // Interior: f = c0 + c1 ξ + c2 η + c3 ξ² + c4 ξη + c5 η².
    let c0 = f[0];
    let c3 = 2.0 * (f[1] - 2.0 * f[3] + f[0]);
    let c1 = f[1] - f[0] - c3;
    let c5 = 2.0 * (f[2] - 2.0 * f[5] + f[0]);
    let c2 = f[2] - f[0] - c5;
    let c4 = 4.0 * (f[4] - c0 - 0.5 * (c1 + c2)) - c3 - c5;
    let d = 4.0 * c3 * c5 - c4 * c4;
    if d != 0.0 {
        let xi = (-c1 * 2.0 * c5 + c2 * c4) / d;
        let eta = (-c2 * 2.0 * c3 + c1 * c4) / d;
        if xi > 0.0 && eta > 0.0 && xi + eta < 1.0 {
            min = min.min(c0 + c1 * xi + c2 * eta + c3 * xi * xi + c4 * xi * eta + c5 * eta * eta);
        }
    }
    let [a, b, c] = [x[0], x[1], x[2]];
    let straight = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    min / straight
}

/// Why `mesh` should be remeshed, or `None` if it is still good: see the [module
/// documentation](self) for the four criteria and [`RemeshOptions`] for their thresholds.
/// Every criterion that fails is named, with its worst value.
pub fn needs_remesh(mesh: &Mesh, options: &RemeshOptions) -> Option<String> {
    let film = domain_of(mesh)
        .map(|domain| FilmThickness::new(&domain, 1.01 * options.elements_across * options.h_max))
        .map_err(|e| e.to_string());
    let element = |t: usize| -> [Point; 6] {
        let tri = &mesh.triangles[t];
        std::array::from_fn(|k| mesh.nodes[tri[k]])
    };
    remesh_reasons(&quality(mesh), mesh.triangles.len(), element, film, options)
}

/// The four criteria of [`needs_remesh`] for any mesh: its [`quality`] report `q`, its
/// `n_elements` six-node triangles `element(t)` (in one frame each) and the film thickness of
/// its domain (or why the boundary could not be recovered).
pub fn remesh_reasons(
    q: &QualityReport,
    n_elements: usize,
    element: impl Fn(usize) -> [Point; 6],
    film: Result<FilmThickness, String>,
    options: &RemeshOptions,
) -> Option<String> {
    let mut reasons = Vec::new();
    if q.min_angle_deg < options.trigger_min_angle_deg {
        reasons.push(format!(
            "smallest angle {:.2}° < {}°",
            q.min_angle_deg, options.trigger_min_angle_deg
        ));
    }
    if q.max_aspect_ratio > options.trigger_max_aspect {
        reasons.push(format!(
            "aspect ratio {:.2} > {}",
            q.max_aspect_ratio, options.trigger_max_aspect
        ));
    }
    let (worst_j, worst_t) = (0..n_elements)
        .map(|t| (jacobian_ratio_of(&element(t)), t))
        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
    if worst_j < options.trigger_min_jacobian_ratio {
        reasons.push(format!(
            "curved triangle {worst_t} has min det J / straight det J = {worst_j:.3} < {}",
            options.trigger_min_jacobian_ratio
        ));
    }
    match film {
        Err(e) => reasons.push(format!("the boundary cannot be recovered: {e}")),
        Ok(film) => {
            let n = options.elements_across;
            let (mut count, mut worst) = (0usize, (0.0, 0.0, [0.0; 2]));
            for t in 0..n_elements {
                let x = element(t);
                let p = [x[0], x[1], x[2]];
                let c = [(p[0][0] + p[1][0] + p[2][0]) / 3.0, (p[0][1] + p[1][1] + p[2][1]) / 3.0];
                let thickness = film.at(c);
                let h = (thickness / n).min(options.h_max).max(options.h_min);
                let longest = (0..3)
                    .map(|k| (p[k][0] - p[(k + 1) % 3][0]).hypot(p[k][1] - p[(k + 1) % 3][1]))
                    .fold(0.0, f64::max);
                let ratio = longest / h;
                if ratio > options.trigger_size_factor {
                    count += 1;
                }
                if ratio > worst.0 {
                    worst = (ratio, thickness, c);
                }
            }
            if count > 0 {
                let there = if worst.1.is_finite() {
                    format!("where the film thickness t is {:.4}", worst.1)
                } else {
                    "where there is no film thinner than n·h_max".to_string()
                };
                reasons.push(format!(
                    "{count} triangles have an edge longer than {}× the target size clamp(t/{n}, {}, {}) \
                     (worst {:.2}× at {:?}, {there})",
                    options.trigger_size_factor, options.h_min, options.h_max, worst.0, worst.2
                ));
            }
        }
    }
    if reasons.is_empty() {
        None
    } else {
        Some(reasons.join("; "))
    }
}

/// The smallest film thickness of `mesh`: the least distance between two distinct bubble
/// (or free) surfaces, mirror images included (so a film across a mirror counts with
/// twice the distance to the mirror). `+∞` with fewer than two surfaces, NaN if the
/// mesh's boundary cannot be recovered ([`domain_of`] fails).
pub fn film_thickness_min(mesh: &Mesh) -> f64 {
    match domain_of(mesh) {
        Ok(domain) => FilmThickness::new(&domain, f64::INFINITY)
            .thinnest(&domain)
            .map_or(f64::INFINITY, |(t, _)| t),
        Err(_) => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::quality::triangle_angles;
    use crate::physics::geometry::{Configuration, HexCell};
    use std::f64::consts::PI;
    use std::time::Instant;

    fn domains() -> Vec<(&'static str, Domain)> {
        crate::fem::domain::examples()
    }

    /// The hex cell with radii 1.5 and 1.4 at d = 3: a film of 0.1 between bubbles 1 and 2
    /// (along CD), and one of 2·(1.5 − 1.4) = 0.2 between bubble 2 and its image across EA
    /// (along BA, half of it inside the cell).
    fn thin_film_domain() -> Domain {
        Domain::hex_cell(&HexCell {
            spacing: 3.0,
            r1: 1.5,
            r2: 1.4,
        })
    }

    fn dist(a: Point, b: Point) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    fn bubble_areas(mesh: &Mesh) -> Vec<f64> {
        (0..mesh.bubbles.len())
            .map(|i| measures::bubble_area(mesh, i))
            .collect()
    }

    fn circle_error(curve: &Curve, p: Point) -> f64 {
        match curve {
            Curve::Arc { centre, radius, .. } => (dist(p, *centre) - radius).abs(),
            _ => 0.0,
        }
    }

    /// Nodes on mirror lines stay on them, boundary vertices lie on the old boundary;
    /// returns the largest distance of a boundary midpoint from it.
    fn check_boundary(new: &Mesh, old_domain: &Domain, tol_mid: f64) -> f64 {
        let mut worst = 0.0f64;
        for e in &new.boundary_edges {
            let curve = &old_domain.sides[e.side].curve;
            for (j, &n) in e.nodes.iter().enumerate() {
                let x = new.nodes[n];
                let off = dist(curve.project(x).1, x);
                assert!(
                    off < if j < 2 { 1e-12 } else { tol_mid },
                    "side {}: node {n} ({j} of its edge) at {x:?} off by {off:e}, projection {:?}",
                    e.side,
                    curve.project(x)
                );
                if j == 2 {
                    worst = worst.max(off);
                }
                if let SideKind::Mirror { normal, offset } = new.sides[e.side] {
                    assert!((normal[0] * x[0] + normal[1] * x[1] - offset).abs() < 1e-12);
                }
            }
        }
        worst
    }

    #[test]
    fn domain_of_a_fresh_mesh_is_the_meshed_domain() {
        for (name, dom) in domains() {
            let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
            let got = domain_of(&mesh).unwrap();
            assert_eq!(got.sides.len(), dom.sides.len());
            assert_eq!(got.bubbles, dom.bubbles);
            for (k, (a, b)) in got.sides.iter().zip(&dom.sides).enumerate() {
                assert_eq!(a.kind, b.kind, "{name} side {k}");
                assert!(dist(a.curve.start(), b.curve.start()) < 1e-12 && dist(a.curve.end(), b.curve.end()) < 1e-12);
                match (&a.curve, &b.curve) {
                    (Curve::Line { .. }, Curve::Line { .. }) => {}
                    (Curve::Chain(c), arc @ Curve::Arc { .. }) => {
                        assert_eq!(c.n_pieces(), mesh.edges_on_side(k).count());
                        // Through the P2 nodes, which are on the circle; in between, the
                        // P2 interpolation error; the length to the same order.
                        assert!(c.points().iter().all(|&p| circle_error(arc, p) < 1e-12));
                        assert!((0..=100).all(|i| circle_error(arc, c.point(i as f64 / 100.0)) < 1e-6));
                        assert!((c.length() - arc.length()).abs() < 1e-6, "{name} side {k}");
                    }
                    other => panic!("{name} side {k}: unexpected curves {other:?}"),
                }
            }
            // The chains are the P2 boundary: the P2 area to rounding; the exact one to O(h⁴).
            let (p2, exact) = (measures::fluid_area(&mesh), dom.fluid_area());
            assert!(
                (got.fluid_area() - p2).abs() < 1e-12,
                "{name}: {:e}",
                got.fluid_area() - p2
            );
            assert!((got.fluid_area() - exact).abs() < 1e-6, "{name}");
            // Fluid plus P2 sectors is the straight cell exactly (the arcs cancel), except
            // in the annulus whose outer side is itself an arc.
            let tol = if name == "annulus" { 1e-6 } else { 1e-12 };
            assert!(
                (got.cell_area - dom.cell_area).abs() < tol,
                "{name}: {:e}",
                got.cell_area - dom.cell_area
            );
        }
    }

    #[test]
    fn domain_of_rejects_a_broken_boundary() {
        let dom = Domain::monodisperse_cell(3.0, 1.0);
        let mut mesh = mesh_domain(&dom, &MeshOptions::with_h(0.2), None).unwrap();
        let i = mesh.boundary_edges.iter().position(|e| e.side == 3).unwrap() + 1;
        mesh.boundary_edges.remove(i);
        assert!(matches!(domain_of(&mesh), Err(MeshError::InvalidDomain(_))));
        assert!(film_thickness_min(&mesh).is_nan());
        assert!(
            needs_remesh(&mesh, &RemeshOptions::default())
                .unwrap()
                .contains("boundary")
        );
    }

    #[test]
    fn remesh_of_an_unmoved_mesh_keeps_sides_bubbles_and_areas() {
        for (name, dom) in domains() {
            let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
            let options = RemeshOptions::with_h(0.1);
            let new = remesh(&mesh, &options).unwrap();
            new.validate().unwrap();
            assert_eq!(new.sides, mesh.sides);
            assert_eq!(new.bubbles, mesh.bubbles);
            let q = quality(&new);
            assert!(q.min_angle_deg > 24.0, "{name}: {}", q.min_angle_deg);
            let (a0, a1) = (measures::fluid_area(&mesh), measures::fluid_area(&new));
            let (b0, b1) = (bubble_areas(&mesh), bubble_areas(&new));
            let plain = remesh(
                &mesh,
                &RemeshOptions {
                    preserve_side_areas: false,
                    ..options
                },
            )
            .unwrap();
            let a2 = measures::fluid_area(&plain);
            eprintln!(
                "{name}: {} → {} vertices; fluid area change {:.2e} (without the area restoration {:.2e}); \
                 min angle {:.2}°",
                mesh.n_vertices,
                new.n_vertices,
                a1 - a0,
                a2 - a0,
                q.min_angle_deg
            );
            assert!((a1 - a0).abs() < 1e-12, "{name}");
            assert!((a2 - a0).abs() < 5e-8, "{name}");
            for (x, y) in b0.iter().zip(&b1) {
                assert!((x - y).abs() < 1e-12 * x.max(1.0), "{name}: bubble area {x} → {y}");
            }
            // Without the restoration the midpoints are exactly on the chains; with it,
            // within the tiny λ.
            let old = domain_of(&mesh).unwrap();
            check_boundary(&plain, &old, 1e-12);
            let lambda = check_boundary(&new, &old, 1e-6);
            eprintln!("{name}: largest boundary midpoint offset (area restoration) {lambda:.2e}");
            assert!(
                needs_remesh(&new, &options).is_none(),
                "{name}: {:?}",
                needs_remesh(&new, &options)
            );
        }
    }

    #[test]
    fn film_thickness_of_the_thin_film_cell() {
        let dom = thin_film_domain();
        let film = FilmThickness::new(&dom, f64::INFINITY);
        // Along CD between the bubbles (x from 1.5 to 1.6), anywhere across the film.
        for x in [1.5, 1.52, 1.55, 1.6] {
            let t = film.at([x, 0.0]);
            assert!((t - 0.1).abs() < 1e-4, "t({x}, 0) = {t}");
        }
        // Between B and A: twice the distance to the mirror EA, across the whole half film.
        let (b, a) = (dom.sides[2].curve.start(), dom.sides[2].curve.end());
        for s in [0.0, 0.5, 1.0] {
            let x = [b[0] + s * (a[0] - b[0]), b[1] + s * (a[1] - b[1])];
            let t = film.at(x);
            assert!((t - 0.2).abs() < 1e-4, "t at {s} of BA = {t}");
        }
        // Open regions are thick; the capped field says so with +∞.
        assert!(film.at([1.9, 0.6]) > 0.5);
        let capped = FilmThickness::new(&dom, 0.4);
        assert!(capped.at([1.9, 0.6]).is_infinite());
        assert!((capped.at([1.55, 0.0]) - film.at([1.55, 0.0])).abs() < 1e-14);
        // Near the corners where a bubble meets a mirror, the bubble and its image are one
        // wall: no spurious thin film there.
        let d = dom.sides[0].curve.start();
        assert!(film.at([d[0] + 0.01, 0.01]) > 0.05);
        let (t, at) = film.thinnest(&dom).unwrap();
        eprintln!("thinnest film {t:.6} at {at:?}");
        assert!((t - 0.1).abs() < 1e-6 && at[1].abs() < 1e-3, "{t} at {at:?}");
    }

    #[test]
    fn film_thickness_min_of_meshes() {
        // Paper 2L1S: 1.5 between bubbles 1 and 2, 2·(1.5 − 1) = 1 between neighbouring bubbles 2.
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
        let t = film_thickness_min(&mesh);
        assert!((t - 1.0).abs() < 1e-5, "{t}");
        let mesh = mesh_domain(&thin_film_domain(), &MeshOptions::with_h(0.2), None).unwrap();
        let t = film_thickness_min(&mesh);
        assert!((t - 0.1).abs() < 1e-4, "{t}");
        // The annulus: the shell between the bubble and the free boundary.
        let mesh = mesh_domain(
            &Domain::annular_sector(0.5, 2.0, PI / 6.0),
            &MeshOptions::with_h(0.1),
            None,
        )
        .unwrap();
        let t = film_thickness_min(&mesh);
        assert!((t - 1.5).abs() < 1e-5, "{t}");
    }

    #[test]
    fn film_size_field_values() {
        let dom = thin_film_domain();
        let t0 = Instant::now();
        let field = film_size_field(&dom, 0.1, 4.0, 0.005);
        let build = t0.elapsed();
        let n = 100_000;
        let t1 = Instant::now();
        let mut sum = 0.0;
        for i in 0..n {
            // Points over the bounding box of the triangle, inside or not.
            let (u, v) = ((i as f64 * 0.618_034) % 1.0, (i as f64 * 0.754_877_7) % 1.0);
            sum += field([3.0 * u, 1.3 * v]);
        }
        let eval = t1.elapsed();
        eprintln!(
            "film size field: built in {:.2} ms, {n} evaluations in {:.1} ms (mean h {:.4})",
            build.as_secs_f64() * 1e3,
            eval.as_secs_f64() * 1e3,
            sum / n as f64
        );
        // (Its speed is a benchmark's business, not a test's.)
        assert!((field([1.55, 0.0]) - 0.025).abs() < 1e-4);
        assert_eq!(field([1.9, 0.6]), 0.1);
    }

    /// Triangles crossed by the segment from `a` to `b` (those whose straight triangle it
    /// passes through the interior of), by sampling it finely.
    fn triangles_crossed(mesh: &Mesh, a: Point, b: Point) -> usize {
        let inside = |p: [Point; 3], x: Point| {
            let s = |u: Point, v: Point| (v[0] - u[0]) * (x[1] - u[1]) - (v[1] - u[1]) * (x[0] - u[0]);
            s(p[0], p[1]) > 0.0 && s(p[1], p[2]) > 0.0 && s(p[2], p[0]) > 0.0
        };
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..=2000 {
            let s = i as f64 / 2000.0;
            let x = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
            for t in 0..mesh.triangles.len() {
                if inside(mesh.corner_points(t), x) {
                    seen.insert(t);
                }
            }
        }
        seen.len()
    }

    #[test]
    fn remesh_resolves_a_thin_film() {
        let dom = thin_film_domain();
        let coarse = mesh_domain(&dom, &MeshOptions::with_h(0.2), None).unwrap();
        let options = RemeshOptions {
            h_max: 0.2,
            h_min: 0.005,
            ..RemeshOptions::default()
        };
        let reason = needs_remesh(&coarse, &options).expect("the coarse mesh under-resolves the film");
        eprintln!("coarse mesh: {reason}");
        assert!(reason.contains("film thickness"));
        let t0 = Instant::now();
        let fine = remesh(&coarse, &options).unwrap();
        let dt = t0.elapsed();
        fine.validate().unwrap();
        let q = quality(&fine);
        // Edges along the film's thinnest sections: CD (t = 0.1) and BA (half of t = 0.2).
        let across = |m: &Mesh, side: usize| m.edges_on_side(side).count();
        // Across the film off the axis: the segment joining the two surfaces along the
        // line of centres rotated by a few degrees about the film's middle is a chord of
        // the film too.
        let off_axis = {
            let (r1, r2) = (1.5, 1.4);
            let theta: f64 = 3f64.to_radians();
            let p1 = [r1 * theta.cos(), r1 * theta.sin()];
            let (tx, ty) = (3.0 - p1[0], -p1[1]);
            let l = tx.hypot(ty);
            let p2 = [3.0 - r2 * tx / l, -r2 * ty / l];
            (triangles_crossed(&fine, p1, p2), dist(p1, p2))
        };
        let uniform = mesh_domain(&dom, &MeshOptions::with_h(0.025), None).unwrap();
        eprintln!(
            "thin film 0.1: coarse {} vertices ({} edges on CD); film-remeshed {} vertices, {} triangles in {:.1} ms: \
             {} edges across CD (t = 0.1), {} along BA (half of t = 0.2), {} triangles crossed by an off-axis \
             chord of length {:.4}; min angle {:.2}°, max aspect {:.2}; a uniform mesh at t/4 = 0.025 has {} vertices",
            coarse.n_vertices,
            across(&coarse, 0),
            fine.n_vertices,
            fine.triangles.len(),
            dt.as_secs_f64() * 1e3,
            across(&fine, 0),
            across(&fine, 2),
            off_axis.0,
            off_axis.1,
            q.min_angle_deg,
            q.max_aspect_ratio,
            uniform.n_vertices
        );
        let n = options.elements_across as usize;
        assert!(across(&fine, 0) >= n - 1, "{}", across(&fine, 0));
        assert!(across(&fine, 2) >= n / 2, "{}", across(&fine, 2));
        assert!(off_axis.0 >= n - 1);
        assert!(q.min_angle_deg >= 20.0, "{}", q.min_angle_deg);
        // Edges near the film follow t/4, and the mesh stays far smaller than a uniform one.
        let film = FilmThickness::new(&dom, f64::INFINITY);
        for t in 0..fine.triangles.len() {
            let p = fine.corner_points(t);
            let c = [(p[0][0] + p[1][0] + p[2][0]) / 3.0, (p[0][1] + p[1][1] + p[2][1]) / 3.0];
            let thickness = film.at(c);
            if thickness < 0.3 {
                let longest = (0..3).map(|k| dist(p[k], p[(k + 1) % 3])).fold(0.0, f64::max);
                assert!(
                    longest <= 1.5 * thickness / 4.0,
                    "triangle {t}: {longest} for t = {thickness}"
                );
            }
        }
        assert!(
            fine.n_vertices < uniform.n_vertices / 4,
            "{} vs {}",
            fine.n_vertices,
            uniform.n_vertices
        );
        assert!(
            needs_remesh(&fine, &options).is_none(),
            "{:?}",
            needs_remesh(&fine, &options)
        );
        // The remesh keeps the areas of the coarse mesh.
        assert!((measures::fluid_area(&fine) - measures::fluid_area(&coarse)).abs() < 1e-12);
        for (x, y) in bubble_areas(&coarse).iter().zip(&bubble_areas(&fine)) {
            assert!((x - y).abs() < 1e-12 * x);
        }
        assert!((film_thickness_min(&fine) - 0.1).abs() < 1e-4);
    }

    /// A smooth deformation about a bubble centre `c` that keeps every mirror through `c` at
    /// which `cos kθ` is even on its line, and at right angles to the bubble: in polar
    /// coordinates about `c`,
    /// `r ↦ r + a ψ(r) cos(kθ)`, `θ ↦ θ + b ψ(r) sin(kθ)`, with the bump
    /// `ψ = (1 − σ²)²`, `σ = (r − r_b)/(r_max − r_b)`, equal to 1 on the bubble and 0 from `r_max` on.
    fn bubble_warp(x: Point, c: Point, k: f64, r_b: f64, r_max: f64, a: f64, b: f64) -> Point {
        let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
        let (r, theta) = (dx.hypot(dy), dy.atan2(dx));
        let sigma = ((r - r_b) / (r_max - r_b)).clamp(0.0, 1.0);
        let psi = (1.0 - sigma * sigma).powi(2);
        let (r1, t1) = (r + a * psi * (k * theta).cos(), theta + b * psi * (k * theta).sin());
        [c[0] + r1 * t1.cos(), c[1] + r1 * t1.sin()]
    }

    /// The paper's 2L1S cell deformed about both bubbles: bubble 1 (r = 1/2, mirrors at 0°
    /// and 30°, so k = 6) bulges along the axis and its surface nodes drift tangentially;
    /// bubble 2 (r = 1 about (3, 0), mirrors at 120° and 180°: `cos 3θ` is even about both,
    /// so k = 3 with a negative amplitude to bulge towards bubble 1) likewise. The
    /// supports (r < 1.7 about O1, r < 1.45 about O2) stay clear of the mirrors not
    /// through each centre, so every mirror node stays on its line.
    fn warp(x: Point, strength: f64) -> Point {
        let x = bubble_warp(x, [0.0, 0.0], 6.0, 0.5, 1.7, 0.03 * strength, 0.04 * strength);
        bubble_warp(x, [3.0, 0.0], 3.0, 1.0, 1.45, -0.12 * strength, 0.1 * strength)
    }

    #[test]
    fn remesh_of_a_deformed_mesh() {
        let d = 3.0;
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, d));
        let mut mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
        let fresh = mesh.clone();
        for x in mesh.nodes.iter_mut() {
            *x = warp(*x, 2.0);
        }
        if let Err(e) = mesh.validate() {
            let t: usize = e.split_whitespace().nth(1).unwrap().parse().unwrap();
            panic!("{e}: {:?} -> {:?}", fresh.corner_points(t), mesh.corner_points(t));
        }
        let options = RemeshOptions::with_h(0.1);
        let reason = needs_remesh(&mesh, &options);
        let q0 = quality(&mesh);
        let t0 = Instant::now();
        let new = remesh(&mesh, &options).unwrap();
        let dt = t0.elapsed();
        new.validate().unwrap();
        let q = quality(&new);
        eprintln!(
            "warped 2L1S: min angle {:.2}° → {:.2}°, max aspect {:.2} → {:.2}, {} → {} vertices in {:.1} ms; \
             needs_remesh said {reason:?}; thinnest film {:.4} → {:.4}",
            q0.min_angle_deg,
            q.min_angle_deg,
            q0.max_aspect_ratio,
            q.max_aspect_ratio,
            mesh.n_vertices,
            new.n_vertices,
            dt.as_secs_f64() * 1e3,
            film_thickness_min(&fresh),
            film_thickness_min(&mesh),
        );
        assert!(reason.is_some());
        assert!(q.min_angle_deg > 24.0);
        assert_eq!(new.sides, mesh.sides);
        assert!((measures::fluid_area(&new) - measures::fluid_area(&mesh)).abs() < 1e-12);
        for (x, y) in bubble_areas(&mesh).iter().zip(&bubble_areas(&new)) {
            assert!((x - y).abs() < 1e-12 * x, "{x} {y}");
        }
        // The midpoints move off the old chains by the area restoration's λ: of the size of
        // the re-interpolation error of the (kinked) old boundary.
        let lambda = check_boundary(&new, &domain_of(&mesh).unwrap(), 1e-4);
        eprintln!("largest boundary midpoint offset (area restoration) {lambda:.2e}");
        // Boundary vertices are redistributed along the bubbles: the warp's tangential drift
        // is gone; what is left is spade's halving of some boundary edges (as in a fresh
        // mesh) and refinement where the deformed surfaces turn fastest (≤ 15° a piece).
        for side in [1, 4] {
            let lengths = |m: &Mesh| {
                let l: Vec<f64> = m
                    .edges_on_side(side)
                    .map(|e| dist(m.nodes[e.nodes[0]], m.nodes[e.nodes[1]]))
                    .collect();
                (
                    l.iter().cloned().fold(f64::INFINITY, f64::min),
                    l.iter().cloned().fold(0.0, f64::max),
                )
            };
            let (old, new_, fresh_) = (lengths(&mesh), lengths(&new), lengths(&fresh));
            eprintln!(
                "side {side}: boundary edges from {:.4} to {:.4} → from {:.4} to {:.4} (fresh mesh {:.4} to {:.4})",
                old.0, old.1, new_.0, new_.1, fresh_.0, fresh_.1
            );
            assert!(new_.1 <= 1.3 * options.h_max && new_.0 >= 0.2 * options.h_max);
        }
        assert!(needs_remesh(&new, &options).is_none());
    }

    #[test]
    fn needs_remesh_flags_a_stretched_mesh_and_not_a_fresh_one() {
        let dom = Domain::monodisperse_cell(3.0, 1.0);
        let options = RemeshOptions::with_h(0.1);
        let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
        assert_eq!(needs_remesh(&mesh, &options), None);
        // A strong shear and stretch along y.
        let mut bad = mesh.clone();
        for x in bad.nodes.iter_mut() {
            *x = [x[0] + 0.5 * x[1] * x[1], 3.0 * x[1]];
        }
        let reason = needs_remesh(&bad, &options).expect("a stretched mesh must be remeshed");
        eprintln!("stretched: {reason}");
        assert!(reason.contains("angle"), "{reason}");
        // Elements grown past twice h_max (an expanded lattice) are flagged too.
        let mut big = mesh.clone();
        for x in big.nodes.iter_mut() {
            *x = [2.5 * x[0], 2.5 * x[1]];
        }
        let reason = needs_remesh(&big, &options).unwrap();
        assert!(
            reason.contains("target size") && !reason.contains("smallest angle"),
            "{reason}"
        );
        // A bent curved element: one boundary midpoint pushed far into its triangle.
        let mut bent = mesh.clone();
        let e = bent.boundary_edges.iter().find(|e| e.side == 3).copied().unwrap();
        let tri = bent.triangles[e.triangle];
        let opposite = bent.nodes[tri[(e.local_edge + 2) % 3]];
        let m = bent.nodes[e.nodes[2]];
        bent.nodes[e.nodes[2]] = [m[0] + 0.4 * (opposite[0] - m[0]), m[1] + 0.4 * (opposite[1] - m[1])];
        assert!(jacobian_ratio(&bent, e.triangle) < 0.3);
        let reason = needs_remesh(&bent, &options).unwrap();
        assert!(reason.contains("det J"), "{reason}");
    }

    #[test]
    fn jacobian_ratio_is_one_for_straight_elements_and_finds_the_minimum() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
        let curved: Vec<usize> = mesh
            .boundary_edges
            .iter()
            .filter(|e| matches!(mesh.sides[e.side], SideKind::Bubble { .. }))
            .map(|e| e.triangle)
            .collect();
        for t in 0..mesh.triangles.len() {
            let r = jacobian_ratio(&mesh, t);
            if curved.contains(&t) {
                assert!(r > 0.8 && r < 1.2, "{r}");
            } else {
                assert!((r - 1.0).abs() < 1e-12, "{r}");
            }
        }
        // Brute force on a strongly curved element.
        let mut m = mesh.clone();
        let t = curved[0];
        let tri = m.triangles[t];
        m.nodes[tri[4]] = [m.nodes[tri[4]][0] + 0.03, m.nodes[tri[4]][1] - 0.02];
        m.nodes[tri[3]] = [m.nodes[tri[3]][0] - 0.02, m.nodes[tri[3]][1] + 0.03];
        let x: [Point; 6] = std::array::from_fn(|k| m.nodes[tri[k]]);
        let [a, b, c] = m.corner_points(t);
        let straight = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        let mut brute = f64::INFINITY;
        for i in 0..=200 {
            for j in 0..=200 - i {
                let xi = [i as f64 / 200.0, j as f64 / 200.0];
                brute = brute.min(crate::fem::basis::map_point(&x, xi).det / straight);
            }
        }
        let r = jacobian_ratio(&m, t);
        assert!(r <= brute + 1e-12 && r > brute - 1e-3, "{r} vs {brute}");
        let _ = triangle_angles(m.corner_points(t));
    }

    #[test]
    fn invalid_options_are_named() {
        for (opts, field) in [
            (
                RemeshOptions {
                    h_min: 0.0,
                    ..Default::default()
                },
                "h_min",
            ),
            (
                RemeshOptions {
                    h_min: 1.0,
                    ..Default::default()
                },
                "h_min",
            ),
            (
                RemeshOptions {
                    elements_across: 0.5,
                    ..Default::default()
                },
                "elements_across",
            ),
            (
                RemeshOptions {
                    h_max: -1.0,
                    ..Default::default()
                },
                "h_max",
            ),
            (
                RemeshOptions {
                    trigger_size_factor: 0.5,
                    ..Default::default()
                },
                "trigger_size_factor",
            ),
        ] {
            match opts.validate() {
                Err(MeshError::InvalidOption { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(RemeshOptions::default().validate().is_ok());
    }
}
