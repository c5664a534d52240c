//! Velocity degrees of freedom with mirror (slip) constraints and the expansion mode.
//!
//! On a mirror line the velocity relative to the line's own motion has no normal
//! component (docs/model.md §4). Following docs/model.md §5.2 the velocity is written
//!
//! ```text
//! u = ε x + u′,      u′·n = 0 on every mirror,
//! ```
//!
//! with `x` the position from the expansion centre (the origin) and ε = L̇/L the global
//! expansion rate. `ε x` has exactly the normal speed `ε·offset` of each mirror line, so
//! `u′` only has to be tangent to them. The constraint is imposed by elimination in a
//! rotated basis: a node on one mirror keeps one unknown, along the line; a node where
//! two mirrors meet (the corner A) keeps none; every other node keeps two. The discrete
//! space is then `{Σ_i φ_i (ε x_i + Σ_k γ_ik e_ik)}`, and with the same space for test
//! functions the matrix stays symmetric (so `fem::linsolve` can use LDLᵀ). Because `x` is itself P2 on an
//! isoparametric mesh, `ε x` is represented exactly.

use super::domain::SideKind;
use super::mesh::Mesh;

/// The free directions of each node and the numbering of the reduced unknowns.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityDofs {
    /// For each node: its unknowns, as (global index, unit direction).
    pub node_dofs: Vec<Vec<(usize, [f64; 2])>>,
    /// Number of reduced velocity unknowns (ε excluded).
    pub n: usize,
    /// Whether the expansion mode ε is an unknown: true when some mirror line does not
    /// pass through the origin (a periodic array), false otherwise (e.g. a bubble in an
    /// annulus with a free outer boundary, where ε x would duplicate other unknowns).
    pub expansion: bool,
}

impl VelocityDofs {
    /// Number the unknowns of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let node_sides = mesh.node_sides();
        let mut node_dofs = Vec::with_capacity(mesh.n_nodes());
        let mut n = 0;
        for sides in &node_sides {
            let normals: Vec<[f64; 2]> = sides
                .iter()
                .filter_map(|&s| match mesh.sides[s] {
                    SideKind::Mirror { normal, .. } => Some(normal),
                    _ => None,
                })
                .collect();
            let dirs: Vec<[f64; 2]> = match normals.as_slice() {
                [] => vec![[1.0, 0.0], [0.0, 1.0]],
                [nrm] => vec![[-nrm[1], nrm[0]]],
                [a, b, ..] => {
                    let cross = a[0] * b[1] - a[1] * b[0];
                    if cross.abs() < 1e-8 {
                        vec![[-a[1], a[0]]]
                    } else {
                        vec![]
                    }
                }
            };
            node_dofs.push(
                dirs.into_iter()
                    .map(|d| {
                        n += 1;
                        (n - 1, d)
                    })
                    .collect(),
            );
        }
        let expansion = mesh
            .sides
            .iter()
            .any(|s| matches!(s, SideKind::Mirror { offset, .. } if *offset != 0.0));
        Self {
            node_dofs,
            n,
            expansion,
        }
    }

    /// Full nodal velocities from reduced unknowns `w` and expansion rate `eps`.
    pub fn expand(&self, mesh: &Mesh, w: &[f64], eps: f64) -> Vec<[f64; 2]> {
        mesh.nodes
            .iter()
            .zip(&self.node_dofs)
            .map(|(x, dofs)| {
                let mut u = [eps * x[0], eps * x[1]];
                for &(g, d) in dofs {
                    u[0] += w[g] * d[0];
                    u[1] += w[g] * d[1];
                }
                u
            })
            .collect()
    }
}
