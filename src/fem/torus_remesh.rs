//! Remeshing a moved mesh of the torus: the periodic counterpart of [`super::remesh`].
//!
//! In a foam the mesh of the periodic cell moves with the fluid and the cell deforms with
//! the macroscopic gradient, so its elements stretch and the films between bubbles thin
//! exactly as in the hex cell. [`remesh_torus`] builds a fresh mesh of the current foam:
//!
//! 1. **The current bubbles.** [`PeriodicMesh::bubble_curves`]: every bubble's P2 boundary
//!    as one closed chain `[v, m, v, m, …, v]` — exactly the mesh's quadratic edges —
//!    around the centroid of its area.
//! 2. **The size field** `h(x) = clamp(t(x)/n, h_min, h_max)` with `t` the film thickness of
//!    the periodic foam ([`FilmThickness::periodic`]: the bubbles and their lattice images,
//!    every image a wall of its own) and `n` = [`RemeshOptions::elements_across`].
//! 3. **A fresh mesh of the torus** with those curves as bubbles
//!    ([`mesh_torus_curves`]): points on each curve at equal steps of `∫ ds/h`, split at
//!    parameter midpoints, so every new boundary node lies on the old P2 curve.
//! 4. **Bubble areas restored** (with [`RemeshOptions::preserve_side_areas`], on by
//!    default): the new boundary midpoints of bubble `b` are moved along their chords'
//!    normals by one common distance `λ_b`. A midpoint moved by `λ` away from the bubble
//!    changes the area the quadratic edge encloses by `(2/3) λ |b − a|` (a parabolic
//!    segment: two thirds of chord times height), so
//!    `λ_b = (A_b^old − A_b^new) / ((2/3) Σ |b − a|)`, and each bubble area — hence the fluid
//!    area, `|Y| − Σ A_b` — equals the old one to rounding. Vertices do not move.
//!
//! [`needs_remesh_torus`] applies the four triggers of [`super::remesh::needs_remesh`] (smallest
//! angle, aspect ratio, curved Jacobians, elements too long for the film) to a periodic
//! mesh, on the elements' unwrapped frames. [`thinnest_film`] is the smallest distance
//! between two bubble surfaces of the foam (images included), where the run records a
//! thin-film event.

use super::domain::{Curve, Point};
use super::film::FilmThickness;
use super::mesher::MeshError;
use super::quality::quality_of;
use super::remesh::{RemeshOptions, remesh_reasons};
use super::torus_mesh::{BubbleCurve, PeriodicMesh, mesh_torus_curves};

/// The film thickness of the foam of `mesh` resolved up to `cap`, with its bubble curves.
pub fn film_thickness(mesh: &PeriodicMesh, cap: f64) -> Result<(FilmThickness, Vec<BubbleCurve>), MeshError> {
    film_thickness_of(mesh, mesh.bubble_curves()?, cap)
}

/// The film thickness of the bubbles `curves` on the lattice of `mesh`.
fn film_thickness_of(
    mesh: &PeriodicMesh,
    curves: Vec<BubbleCurve>,
    cap: f64,
) -> Result<(FilmThickness, Vec<BubbleCurve>), MeshError> {
    let walls: Vec<Curve> = curves.iter().map(|c| c.curve.clone()).collect();
    Ok((FilmThickness::periodic(&mesh.lattice, &walls, cap), curves))
}

/// A fresh mesh of the current foam of `mesh` (module docs, steps 1–4), with the same
/// lattice and bubbles (in the same order).
pub fn remesh_torus(mesh: &PeriodicMesh, options: &RemeshOptions) -> Result<PeriodicMesh, MeshError> {
    remesh_torus_dropping(mesh, options, None)
}

/// [`remesh_torus`] with bubble `dropped` left out (a dissolved bubble: its region becomes
/// fluid; the other bubbles keep their order, those after it one index lower).
pub fn remesh_torus_dropping(
    mesh: &PeriodicMesh,
    options: &RemeshOptions,
    dropped: Option<usize>,
) -> Result<PeriodicMesh, MeshError> {
    options.validate()?;
    let n = options.elements_across;
    let kept: Vec<usize> = (0..mesh.bubbles.len()).filter(|&b| Some(b) != dropped).collect();
    let curves: Vec<BubbleCurve> = mesh
        .bubble_curves()?
        .into_iter()
        .enumerate()
        .filter_map(|(b, c)| (Some(b) != dropped).then_some(c))
        .collect();
    let (film, curves) = film_thickness_of(mesh, curves, 1.01 * n * options.h_max)?;
    let (h_min, h_max) = (options.h_min, options.h_max);
    let size = move |x: Point| (film.at(x) / n).min(h_max).max(h_min);
    let mut new = mesh_torus_curves(&mesh.lattice, &curves, &options.mesh_options(), Some(&size))?;
    if options.preserve_side_areas {
        let old: Vec<f64> = kept.iter().map(|&b| mesh.bubble_area(b)).collect();
        restore_bubble_areas(&mut new, &old);
        new.validate().map_err(MeshError::InvalidMesh)?;
    }
    Ok(new)
}

/// Step 4: move the boundary midpoints of every bubble so that its area is `areas[b]`.
fn restore_bubble_areas(mesh: &mut PeriodicMesh, areas: &[f64]) {
    for (b, &target) in areas.iter().enumerate() {
        let edges: Vec<_> = mesh.boundary_edges.iter().filter(|e| e.bubble == b).copied().collect();
        let chords: f64 = edges
            .iter()
            .map(|e| {
                let x = mesh.edge_nodes(e);
                (x[1][0] - x[0][0]).hypot(x[1][1] - x[0][1])
            })
            .sum();
        let lambda = (target - mesh.bubble_area(b)) / (2.0 / 3.0 * chords);
        if !(lambda.is_finite() && lambda != 0.0) {
            continue;
        }
        for e in &edges {
            let x = mesh.edge_nodes(e);
            let d = [x[1][0] - x[0][0], x[1][1] - x[0][1]];
            let l = d[0].hypot(d[1]);
            // The fluid is on the left of the edge: away from the bubble is the left normal.
            let m = e.nodes[2];
            let p = mesh.nodes[m];
            let moved = [p[0] - lambda * d[1] / l, p[1] + lambda * d[0] / l];
            let (reduced, shift) = mesh.lattice.reduce(moved);
            mesh.nodes[m] = reduced;
            // A bubble edge's midpoint belongs to its one triangle: only that slot's shift
            // follows the reduction.
            let sh = &mut mesh.shifts[e.triangle][3 + e.local_edge];
            *sh = [sh[0] + shift[0], sh[1] + shift[1]];
        }
    }
}

/// Why `mesh` should be remeshed, or `None`: the criteria and thresholds of
/// [`super::remesh::needs_remesh`], on the elements' unwrapped frames and the foam's film
/// thickness.
pub fn needs_remesh_torus(mesh: &PeriodicMesh, options: &RemeshOptions) -> Option<String> {
    let element = |t: usize| mesh.element_nodes(t);
    let q = quality_of(
        (0..mesh.triangles.len()).map(|t| {
            let x = element(t);
            [x[0], x[1], x[2]]
        }),
        mesh.n_vertices,
        mesh.n_nodes(),
    );
    let film = film_thickness(mesh, 1.01 * options.elements_across * options.h_max)
        .map(|f| f.0)
        .map_err(|e| e.to_string());
    remesh_reasons(&q, mesh.triangles.len(), element, film, options)
}

/// The thinnest film of the foam: the smallest distance between two bubble surfaces
/// (a bubble and its own image included), with a point of the surface where it is reached;
/// `None` without two surfaces (no bubble).
pub fn thinnest_film(mesh: &PeriodicMesh) -> Result<Option<(f64, Point)>, MeshError> {
    let (film, curves) = film_thickness(mesh, f64::INFINITY)?;
    Ok(film.thinnest_on(|k, s| curves[k].curve.point(s)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fem::mesher::MeshOptions;
    use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use crate::geom::lattice::Lattice;
    use std::f64::consts::PI;

    pub(crate) fn skewed() -> Lattice {
        Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap()
    }

    pub(crate) fn foam() -> Vec<PeriodicBubble> {
        vec![
            PeriodicBubble {
                centre: [0.02, 0.5],
                radius: 0.18,
            },
            PeriodicBubble {
                centre: [0.97, 0.93],
                radius: 0.15,
            },
            PeriodicBubble {
                centre: [0.62, 0.42],
                radius: 0.2,
            },
        ]
    }

    fn areas(m: &PeriodicMesh) -> Vec<f64> {
        (0..m.bubbles.len()).map(|b| m.bubble_area(b)).collect()
    }

    /// The mesh moved by `φ(x) = A(x + δ(x))`: a smooth periodic displacement δ and the affine
    /// map `A = I + g` of the cell (the bubbles deform, the cell shears and stretches, as in a
    /// foam run). `φ(x + L) = φ(x) + A L`, so a node's frame position `p + s L` goes to
    /// `φ(p) + s A L`: reduce `φ(p)` in the new lattice and add its shift to every slot.
    pub(crate) fn deformed(m: &PeriodicMesh, strength: f64, g: [[f64; 2]; 2]) -> PeriodicMesh {
        let l = m.lattice;
        let affine = |p: Point| {
            [
                p[0] + g[0][0] * p[0] + g[0][1] * p[1],
                p[1] + g[1][0] * p[0] + g[1][1] * p[1],
            ]
        };
        let phi = |p: Point| {
            let c = l.coordinates(p);
            let (a, b) = (2.0 * PI * c[0], 2.0 * PI * c[1]);
            affine([
                p[0] + strength * (a.sin() * b.cos() + 0.5 * (2.0 * b).sin()),
                p[1] + strength * (0.7 * a.cos() * b.sin() - 0.4 * (a + b).sin()),
            ])
        };
        let lattice = Lattice::new(affine(l.l1), affine(l.l2)).unwrap();
        let nodes: Vec<(Point, [i32; 2])> = m.nodes.iter().map(|&p| lattice.reduce(phi(p))).collect();
        let centres: Vec<(Point, [i32; 2])> = m.bubbles.iter().map(|b| lattice.reduce(phi(b.centre))).collect();
        let mut out = m.clone();
        out.lattice = lattice;
        out.nodes = nodes.iter().map(|n| n.0).collect();
        for (tri, sh) in out.triangles.iter().zip(out.shifts.iter_mut()) {
            for k in 0..6 {
                sh[k] = [sh[k][0] + nodes[tri[k]].1[0], sh[k][1] + nodes[tri[k]].1[1]];
            }
        }
        for (b, c) in out.bubbles.iter_mut().zip(&centres) {
            b.centre = c.0;
        }
        for e in &mut out.boundary_edges {
            let o = centres[e.bubble].1;
            e.centre_shift = [e.centre_shift[0] + o[0], e.centre_shift[1] + o[1]];
        }
        out.validate().unwrap();
        out
    }

    #[test]
    fn bubble_curves_are_the_mesh_boundaries() {
        let m = mesh_torus(&skewed(), &foam(), &MeshOptions::with_h(0.05), None).unwrap();
        let curves = m.bubble_curves().unwrap();
        for (b, c) in curves.iter().enumerate() {
            // The chain's area is the mesh's (same quadratic pieces), counter-clockwise.
            let (a, am) = (c.area(), m.bubble_area(b));
            assert!((a - am).abs() < 1e-13 * am, "{b}: {a} vs {am}");
            // The centroid of a (P2) circle is its centre, to the geometric error of the
            // chords (5e-8 here).
            let e = m
                .lattice
                .nearest_image([
                    c.centre[0] - m.bubbles[b].centre[0],
                    c.centre[1] - m.bubbles[b].centre[1],
                ])
                .0;
            assert!(
                e[0].hypot(e[1]) < 1e-6 * m.bubbles[b].radius,
                "{b}: centroid off by {e:?}"
            );
            let Curve::Chain(ch) = &c.curve else { panic!() };
            assert_eq!(ch.n_pieces(), m.boundary_edges.iter().filter(|e| e.bubble == b).count());
        }
    }

    #[test]
    fn remeshing_an_unmoved_mesh_keeps_every_bubble_area() {
        let o = RemeshOptions::with_h(0.05);
        let m = mesh_torus(&skewed(), &foam(), &o.mesh_options(), None).unwrap();
        let new = remesh_torus(&m, &o).unwrap();
        new.validate().unwrap();
        assert_eq!(new.topology().euler_characteristic(), -3);
        assert!(new.min_angle_deg() >= 24.9, "{}", new.min_angle_deg());
        for (b, (a, a0)) in areas(&new).iter().zip(areas(&m)).enumerate() {
            assert!((a - a0).abs() < 1e-13 * a0, "bubble {b}: {a} vs {a0}");
        }
        assert!(
            (new.fluid_area() - m.fluid_area()).abs() < 1e-13,
            "{} {}",
            new.fluid_area(),
            m.fluid_area()
        );
        assert!(
            needs_remesh_torus(&new, &o).is_none(),
            "{:?}",
            needs_remesh_torus(&new, &o)
        );
        // Deterministic.
        assert_eq!(new, remesh_torus(&m, &o).unwrap());
    }

    #[test]
    fn a_deformed_foam_is_remeshed_on_its_own_curves_with_its_areas() {
        let o = RemeshOptions::with_h(0.05);
        let m0 = mesh_torus(&skewed(), &foam(), &o.mesh_options(), None).unwrap();
        let m = deformed(&m0, 0.025, [[0.2, 0.08], [0.08, 0.05]]);
        let reason = needs_remesh_torus(&m, &o);
        eprintln!("deformed: {reason:?}");
        let new = remesh_torus(&m, &o).unwrap();
        new.validate().unwrap();
        assert_eq!(new.lattice, m.lattice);
        assert!(new.min_angle_deg() >= 24.9, "{}", new.min_angle_deg());
        let old_curves = m.bubble_curves().unwrap();
        for (b, (a, a0)) in areas(&new).iter().zip(areas(&m)).enumerate() {
            assert!((a - a0).abs() < 1e-13 * a0, "bubble {b}: {a} vs {a0}");
            // Every new boundary vertex is on the old quadratic curve.
            let Curve::Chain(ch) = &old_curves[b].curve else {
                panic!()
            };
            for e in new.boundary_edges.iter().filter(|e| e.bubble == b) {
                let x = new.edge_nodes(e);
                let c = new.edge_centre(e);
                let back = [c[0] - old_curves[b].centre[0], c[1] - old_curves[b].centre[1]];
                let p = [x[0][0] - back[0], x[0][1] - back[1]];
                let (_, q) = ch.project(p);
                let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                assert!(d < 1e-10, "bubble {b}: a vertex {d:e} off the old curve");
            }
        }
        assert!((new.fluid_area() - m.fluid_area()).abs() < 1e-12);
        assert!(
            needs_remesh_torus(&new, &o).is_none(),
            "{:?}",
            needs_remesh_torus(&new, &o)
        );
    }

    #[test]
    fn a_thin_film_gets_elements_across_it() {
        // Two bubbles 0.02 apart: n = 4 elements across asks for h ≈ 0.005 in the film.
        let l = Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap();
        let (r, gap) = (0.2, 0.02);
        let b = [
            PeriodicBubble {
                centre: [0.5 - r - 0.5 * gap, 0.5],
                radius: r,
            },
            PeriodicBubble {
                centre: [0.5 + r + 0.5 * gap, 0.5],
                radius: r,
            },
        ];
        let o = RemeshOptions::with_h(0.08);
        let coarse = mesh_torus(&l, &b, &o.mesh_options(), None).unwrap();
        let why = needs_remesh_torus(&coarse, &o).expect("an unresolved film must trigger a remesh");
        assert!(why.contains("target size"), "{why}");
        let (t, at) = thinnest_film(&coarse).unwrap().unwrap();
        assert!((t - gap).abs() < 1e-3 * gap, "thinnest film {t} at {at:?}");
        let fine = remesh_torus(&coarse, &o).unwrap();
        assert!(needs_remesh_torus(&fine, &o).is_none());
        // The bubble edges facing the film are short enough for 4 across.
        let near: Vec<f64> = fine
            .boundary_edges
            .iter()
            .filter_map(|e| {
                let x = fine.edge_nodes(e);
                let p = fine.lattice.reduce(x[2]).0;
                ((p[0] - 0.5).abs() < 0.02 && (p[1] - 0.5).abs() < 0.02)
                    .then(|| (x[1][0] - x[0][0]).hypot(x[1][1] - x[0][1]))
            })
            .collect();
        assert!(!near.is_empty());
        let longest = near.iter().copied().fold(0.0, f64::max);
        assert!(longest <= 1.3 * gap / 4.0 * 1.05, "edges at the film up to {longest}");
        eprintln!(
            "thin film: {} vertices coarse, {} remeshed; film edges ≤ {longest:.4}",
            coarse.n_vertices, fine.n_vertices
        );
    }
}
