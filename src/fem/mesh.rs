//! Quadratic (six-node) triangle meshes with tagged boundary edges.
//!
//! Nodes are numbered vertices first (`0..n_vertices`, the P1 nodes that carry the
//! pressure), then edge midpoints (the extra P2 nodes). On a curved side the midpoint
//! lies on the curve, so elements touching a bubble are isoparametric: the map from the
//! reference triangle is quadratic and the discrete bubble boundary is a chain of
//! parabolic arcs that converges to the circle at O(h³).
//!
//! Every boundary edge carries the index of the [`Side`](super::domain::Side) of the
//! domain it lies on, so boundary conditions are looked up by side, and stay attached
//! to the edge as the mesh moves with the fluid.

use super::domain::{BubbleSector, Point, SideKind};

/// A boundary edge: two vertices, its midpoint node, and the side it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundaryEdge {
    /// The end nodes (vertices), in the counter-clockwise order of the boundary
    /// (the fluid lies to the left going from `nodes[0]` to `nodes[1]`), and the
    /// midpoint node `nodes[2]`.
    pub nodes: [usize; 3],
    /// Index into [`Mesh::sides`].
    pub side: usize,
    /// The triangle the edge belongs to.
    pub triangle: usize,
    /// Which edge of that triangle: 0 = (v0, v1), 1 = (v1, v2), 2 = (v2, v0).
    pub local_edge: usize,
}

/// A six-node triangle mesh of a fluid domain.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Node coordinates: vertices first, then edge midpoints.
    pub nodes: Vec<Point>,
    /// Number of vertices (P1 nodes); they are `nodes[..n_vertices]`.
    pub n_vertices: usize,
    /// Triangles `[v0, v1, v2, m01, m12, m20]`, vertices counter-clockwise.
    pub triangles: Vec<[usize; 6]>,
    /// Edges on the boundary of the domain.
    pub boundary_edges: Vec<BoundaryEdge>,
    /// Boundary condition of each side (from the [`Domain`](super::domain::Domain)).
    pub sides: Vec<SideKind>,
    /// The bubbles the domain cuts.
    pub bubbles: Vec<BubbleSector>,
}

/// Triangle `t`'s node indices are below `n` and of the right kind: vertices
/// (`< n_vertices`) in slots 0–2, midpoints in slots 3–5. Shared by [`Mesh::validate`]
/// and the periodic mesh's check.
pub(crate) fn check_triangle_nodes(t: usize, tri: &[usize; 6], n: usize, n_vertices: usize) -> Result<(), String> {
    for (k, &i) in tri.iter().enumerate() {
        if i >= n {
            return Err(format!("triangle {t} refers to node {i}, but there are {n} nodes"));
        }
        if (k < 3) != (i < n_vertices) {
            return Err(format!("triangle {t}: node slot {k} holds node {i} of the wrong kind"));
        }
    }
    Ok(())
}

/// Node `k` of the reference triangle, as vertex pairs: the midpoint nodes 3, 4, 5
/// sit on edges (0,1), (1,2), (2,0).
pub const EDGE_VERTICES: [[usize; 2]; 3] = [[0, 1], [1, 2], [2, 0]];

/// The connectivity of a mesh (its triangles, boundary edges and counts), without the node
/// positions: what an operator's kept sparsity pattern depends on. A mesh whose nodes moved
/// still [`Connectivity::matches`]; a remeshed one does not.
#[derive(Debug, Clone, PartialEq)]
pub struct Connectivity {
    triangles: Vec<[usize; 6]>,
    edges: Vec<([usize; 3], usize)>,
    n_nodes: usize,
    n_sides: usize,
}

impl Connectivity {
    /// The connectivity of `mesh`.
    pub fn of(mesh: &Mesh) -> Self {
        Self {
            triangles: mesh.triangles.clone(),
            edges: mesh.boundary_edges.iter().map(|e| (e.nodes, e.side)).collect(),
            n_nodes: mesh.n_nodes(),
            n_sides: mesh.sides.len(),
        }
    }

    /// A connectivity from its parts: the triangles, the boundary edges as (nodes, side or
    /// bubble), and the numbers of nodes and of sides (for meshes other than [`Mesh`]).
    pub(crate) fn from_parts(
        triangles: Vec<[usize; 6]>,
        edges: Vec<([usize; 3], usize)>,
        n_nodes: usize,
        n_sides: usize,
    ) -> Self {
        Self {
            triangles,
            edges,
            n_nodes,
            n_sides,
        }
    }

    /// Whether the parts (as for [`Connectivity::from_parts`], the edges as an iterator of
    /// `n_edges` items) are this connectivity.
    pub(crate) fn matches_parts(
        &self,
        triangles: &[[usize; 6]],
        edges: impl Iterator<Item = ([usize; 3], usize)>,
        n_edges: usize,
        n_nodes: usize,
        n_sides: usize,
    ) -> bool {
        self.n_nodes == n_nodes
            && self.n_sides == n_sides
            && self.triangles == triangles
            && self.edges.len() == n_edges
            && self.edges.iter().zip(edges).all(|(a, e)| *a == e)
    }

    /// Whether `mesh` has this connectivity.
    pub fn matches(&self, mesh: &Mesh) -> bool {
        self.n_nodes == mesh.n_nodes()
            && self.n_sides == mesh.sides.len()
            && self.triangles == mesh.triangles
            && self.edges.len() == mesh.boundary_edges.len()
            && self
                .edges
                .iter()
                .zip(&mesh.boundary_edges)
                .all(|(a, e)| a.0 == e.nodes && a.1 == e.side)
    }
}

impl Mesh {
    /// Number of nodes (P2 unknowns per scalar field).
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// The sides each node lies on (up to two: corners lie on two sides).
    pub fn node_sides(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.nodes.len()];
        for e in &self.boundary_edges {
            for &n in &e.nodes {
                if !out[n].contains(&e.side) {
                    out[n].push(e.side);
                }
            }
        }
        out
    }

    /// Boundary edges on side `side`, in boundary order.
    pub fn edges_on_side(&self, side: usize) -> impl Iterator<Item = &BoundaryEdge> {
        self.boundary_edges.iter().filter(move |e| e.side == side)
    }

    /// Sides that are the surface of bubble `bubble`.
    pub fn bubble_sides(&self, bubble: usize) -> Vec<usize> {
        self.sides
            .iter()
            .enumerate()
            .filter(|(_, k)| matches!(k, SideKind::Bubble { index } if *index == bubble))
            .map(|(i, _)| i)
            .collect()
    }

    /// Vertex coordinates of triangle `t`.
    pub fn corner_points(&self, t: usize) -> [Point; 3] {
        let tri = &self.triangles[t];
        [self.nodes[tri[0]], self.nodes[tri[1]], self.nodes[tri[2]]]
    }

    /// Check the mesh is consistent: indices in range, vertices before midpoints,
    /// straight-sided (vertex) triangles counter-clockwise, boundary edges matching their triangles.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.nodes.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            check_triangle_nodes(t, tri, n, self.n_vertices)?;
            let [a, b, c] = self.corner_points(t);
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            if area2 <= 0.0 {
                return Err(format!("triangle {t} is not counter-clockwise (2·area = {area2:e})"));
            }
        }
        for (i, e) in self.boundary_edges.iter().enumerate() {
            if e.side >= self.sides.len() || e.triangle >= self.triangles.len() || e.local_edge > 2 {
                return Err(format!("boundary edge {i} has an index out of range"));
            }
            let tri = &self.triangles[e.triangle];
            let [p, q] = EDGE_VERTICES[e.local_edge];
            if [tri[p], tri[q], tri[3 + e.local_edge]] != e.nodes {
                return Err(format!(
                    "boundary edge {i} does not match edge {} of triangle {}",
                    e.local_edge, e.triangle
                ));
            }
        }
        Ok(())
    }
}
