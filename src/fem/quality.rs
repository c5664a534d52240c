//! Element quality of a mesh, measured on its straight (vertex) triangles.
//!
//! [`quality`] reports the extreme angles, the worst aspect ratio, the smallest area and
//! the extreme edge lengths over all triangles of a [`Mesh`], using only the three
//! vertices of each six-node triangle (the midpoints of curved edges are ignored here).
//!
//! The aspect ratio is the normalised ratio `longest edge / (2√3 · inradius)`, which is 1
//! for the equilateral triangle and grows without bound as a triangle degenerates (into
//! either a needle or a cap); the inradius is `2·area / perimeter`.

use super::domain::Point;
use super::mesh::Mesh;

/// Quality statistics of the straight (vertex) triangles of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityReport {
    /// Smallest interior angle, degrees.
    pub min_angle_deg: f64,
    /// Largest interior angle, degrees.
    pub max_angle_deg: f64,
    /// Largest `longest edge / (2√3 · inradius)`: 1 for equilateral triangles.
    pub max_aspect_ratio: f64,
    /// Smallest signed area (positive for a valid counter-clockwise mesh).
    pub min_area: f64,
    /// Shortest triangle edge.
    pub min_edge_length: f64,
    /// Longest triangle edge.
    pub max_edge_length: f64,
    /// Number of triangles.
    pub n_triangles: usize,
    /// Number of vertices (P1 nodes).
    pub n_vertices: usize,
    /// Number of nodes (vertices and edge midpoints).
    pub n_nodes: usize,
}

/// The interior angles (degrees) of the triangle `p` at its vertices `p[0]`, `p[1]`, `p[2]`.
///
/// Each angle is `atan2(|cross|, dot)` of the two edges leaving the vertex, which stays
/// accurate for angles near 0° and 180° (unlike `acos` of a normalised dot product).
pub fn triangle_angles(p: [Point; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
        let u = [b[0] - a[0], b[1] - a[1]];
        let v = [c[0] - a[0], c[1] - a[1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        let dot = u[0] * v[0] + u[1] * v[1];
        cross.abs().atan2(dot).to_degrees()
    })
}

/// Signed area of the triangle `p` (positive if counter-clockwise).
pub fn signed_area(p: [Point; 3]) -> f64 {
    0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
}

/// `longest edge / (2√3 · inradius)` of the triangle `p`: 1 if equilateral, `∞` if degenerate.
pub fn aspect_ratio(p: [Point; 3]) -> f64 {
    let l = edge_lengths(p);
    let perimeter = l[0] + l[1] + l[2];
    let area = signed_area(p).abs();
    if area == 0.0 {
        return f64::INFINITY;
    }
    let inradius = 2.0 * area / perimeter;
    l[0].max(l[1]).max(l[2]) / (2.0 * 3f64.sqrt() * inradius)
}

fn edge_lengths(p: [Point; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        (b[0] - a[0]).hypot(b[1] - a[1])
    })
}

/// The [`QualityReport`] of `mesh`, over the straight triangles of its vertices.
///
/// For an empty mesh the extremes are the identities of min/max (`+∞`, `−∞`, ...).
pub fn quality(mesh: &Mesh) -> QualityReport {
    quality_of(
        (0..mesh.triangles.len()).map(|t| mesh.corner_points(t)),
        mesh.n_vertices,
        mesh.n_nodes(),
    )
}

/// The [`QualityReport`] of the straight triangles `corners` (a mesh of `n_vertices`
/// vertices and `n_nodes` nodes): [`quality`] for any mesh, periodic ones included.
pub fn quality_of(corners: impl Iterator<Item = [Point; 3]>, n_vertices: usize, n_nodes: usize) -> QualityReport {
    let mut r = QualityReport {
        min_angle_deg: f64::INFINITY,
        max_angle_deg: f64::NEG_INFINITY,
        max_aspect_ratio: f64::NEG_INFINITY,
        min_area: f64::INFINITY,
        min_edge_length: f64::INFINITY,
        max_edge_length: f64::NEG_INFINITY,
        n_triangles: 0,
        n_vertices,
        n_nodes,
    };
    for p in corners {
        r.n_triangles += 1;
        for a in triangle_angles(p) {
            r.min_angle_deg = r.min_angle_deg.min(a);
            r.max_angle_deg = r.max_angle_deg.max(a);
        }
        for l in edge_lengths(p) {
            r.min_edge_length = r.min_edge_length.min(l);
            r.max_edge_length = r.max_edge_length.max(l);
        }
        r.max_aspect_ratio = r.max_aspect_ratio.max(aspect_ratio(p));
        r.min_area = r.min_area.min(signed_area(p));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::domain::Domain;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::physics::geometry::{Configuration, HexCell};

    #[test]
    fn angles_of_known_triangles() {
        let s3 = 3f64.sqrt();
        let eq = triangle_angles([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5 * s3]]);
        assert!(eq.iter().all(|a| (a - 60.0).abs() < 1e-12), "{eq:?}");
        let half = triangle_angles([[0.0, 0.0], [s3, 0.0], [s3, 1.0]]);
        for (a, e) in half.iter().zip([30.0, 90.0, 60.0]) {
            assert!((a - e).abs() < 1e-12, "{half:?}");
        }
        // Orientation does not matter, and the angles always sum to 180°.
        let cw = triangle_angles([[0.0, 0.0], [s3, 1.0], [s3, 0.0]]);
        assert!((cw[0] - 30.0).abs() < 1e-12 && (cw[1] - 60.0).abs() < 1e-12);
        let sliver = triangle_angles([[0.0, 0.0], [1.0, 0.0], [0.5, 1e-9]]);
        assert!((sliver.iter().sum::<f64>() - 180.0).abs() < 1e-9);
        assert!(sliver[0] < 1e-6 && sliver[2] > 179.9);
    }

    #[test]
    fn aspect_ratio_is_one_for_equilateral_and_grows_when_degenerate() {
        let s3 = 3f64.sqrt();
        assert!((aspect_ratio([[0.0, 0.0], [2.0, 0.0], [1.0, s3]]) - 1.0).abs() < 1e-12);
        // Right isosceles: legs 1, inradius (2 − √2)/2, ratio √2/(√3(2 − √2)).
        let ri = aspect_ratio([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert!((ri - 2f64.sqrt() / (s3 * (2.0 - 2f64.sqrt()))).abs() < 1e-12);
        assert!(aspect_ratio([[0.0, 0.0], [1.0, 0.0], [0.5, 1e-3]]) > 100.0);
        assert!(aspect_ratio([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).is_infinite());
        assert!(signed_area([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]) < 0.0);
    }

    #[test]
    fn report_of_a_mesh_is_consistent() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let mesh = mesh_domain(&dom, &MeshOptions::with_h(0.1), None).unwrap();
        let q = quality(&mesh);
        assert_eq!(q.n_triangles, mesh.triangles.len());
        assert_eq!(q.n_vertices, mesh.n_vertices);
        assert_eq!(q.n_nodes, mesh.nodes.len());
        assert!(q.min_angle_deg >= 24.0 && q.min_angle_deg <= 60.0, "{q:?}");
        assert!(q.max_angle_deg >= 60.0 && q.max_angle_deg <= 180.0 - 2.0 * q.min_angle_deg + 1e-9);
        assert!(q.max_aspect_ratio >= 1.0 && q.max_aspect_ratio < 3.0, "{q:?}");
        assert!(q.min_area > 0.0 && q.min_edge_length > 0.0 && q.max_edge_length < 0.13);
        // Brute force over the triangles agrees.
        let min = (0..mesh.triangles.len())
            .flat_map(|t| triangle_angles(mesh.corner_points(t)))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(min, q.min_angle_deg);
    }
}
