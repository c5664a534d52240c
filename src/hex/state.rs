//! The state of a hex run at one instant, and the quantities derived from it.
//!
//! Material points move with the mesh, so the state is: node positions (the mesh), the
//! configuration tensor A at the quadrature points of every element (the points of
//! [`StokesSystem::stress_rule`], fixed in reference coordinates, hence material), the
//! gas concentration at the nodes (P2; absent when N = ∞), and each bubble's absolute
//! gas pressure ratio π_i = p_g,i/p_g0 (eq 17: P_g = (π − r_a)/(1 − r_a)). The lattice
//! scale L/L0 is carried by the mirror offsets and the bubble centres, which the step
//! updates from the moved nodes.

use crate::fem::domain::{Point, SideKind};
use crate::fem::measures;
use crate::fem::mesh::Mesh;
use crate::fem::stokes::StokesSystem;
use crate::physics::gas::GasLaw;
use serde::{Deserialize, Serialize};

pub use crate::geom::sym2::{IDENTITY, Sym2, eigenvalues, unpack};

/// Everything that evolves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexState {
    /// Time.
    pub t: f64,
    /// Node positions.
    pub nodes: Vec<Point>,
    /// Mirror offsets (`normal·x` of each mirror side), per side (0 for non-mirrors).
    pub offsets: Vec<f64>,
    /// Bubble centres.
    pub centres: Vec<Point>,
    /// A at each quadrature point of each element (element-major), mode after mode
    /// ([`super::polymer`]): one mode is `elements × points` entries.
    pub a: Vec<Sym2>,
    /// `A_zz` beside `a`, when the model moves it (FENE-P); empty otherwise (A_zz = 1).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zz: Vec<f64>,
    /// Concentration at the nodes (empty when N = ∞).
    pub c: Vec<f64>,
    /// π_i of each bubble.
    pub pi: Vec<f64>,
    /// Lattice scale L/L0.
    pub scale: f64,
}

impl HexState {
    /// The initial state on `mesh` (paper §3.1): P_g = 1, c = Φ, A = I.
    pub fn initial(mesh: &Mesh, gas: &GasLaw, instantaneous: bool) -> Self {
        let nq = StokesSystem::stress_rule().len();
        Self {
            t: 0.0,
            nodes: mesh.nodes.clone(),
            offsets: mesh
                .sides
                .iter()
                .map(|s| match s {
                    SideKind::Mirror { offset, .. } => *offset,
                    _ => 0.0,
                })
                .collect(),
            centres: mesh.bubbles.iter().map(|b| b.centre).collect(),
            a: vec![IDENTITY; mesh.triangles.len() * nq],
            zz: Vec::new(),
            c: if instantaneous {
                Vec::new()
            } else {
                vec![gas.henry_concentration(1.0); mesh.n_nodes()]
            },
            pi: vec![1.0; mesh.bubbles.len()],
            scale: 1.0,
        }
    }

    /// The initial state of a run of `polymer`: every mode at rest (and `A_zz = 1` where
    /// it is stored).
    pub fn initial_for(mesh: &Mesh, gas: &GasLaw, instantaneous: bool, polymer: &super::polymer::Polymer) -> Self {
        let mut s = Self::initial(mesh, gas, instantaneous);
        let n = s.a.len() * polymer.n_modes();
        s.a = vec![IDENTITY; n];
        if polymer.carries_zz() {
            s.zz = vec![1.0; n];
        }
        s
    }

    /// Scale the geometry (nodes, mirror offsets, bubble centres, lattice scale) by
    /// `factor` about the origin, the lattice point the cell's mirrors are offset from.
    pub fn dilate(&mut self, factor: f64) {
        for x in &mut self.nodes {
            x[0] *= factor;
            x[1] *= factor;
        }
        for o in &mut self.offsets {
            *o *= factor;
        }
        for c in &mut self.centres {
            c[0] *= factor;
            c[1] *= factor;
        }
        self.scale *= factor;
    }

    /// Put this state's geometry (nodes, mirror offsets, centres) into `mesh`, which must
    /// have the same connectivity.
    pub fn apply_geometry(&self, mesh: &mut Mesh) {
        mesh.nodes.clone_from(&self.nodes);
        for (side, off) in mesh.sides.iter_mut().zip(&self.offsets) {
            if let SideKind::Mirror { offset, .. } = side {
                *offset = *off;
            }
        }
        for (b, c) in mesh.bubbles.iter_mut().zip(&self.centres) {
            b.centre = *c;
        }
    }
}

/// The quantities reported at each sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Whole-bubble areas a_i.
    pub areas: Vec<f64>,
    /// Gas pressures P_g,i.
    pub pg: Vec<f64>,
    /// Gas area per domain `Σ w_i a_i`.
    pub gas_area: f64,
    /// Fluid area.
    pub fluid_area: f64,
    /// Total gas per domain: `Σ w_i a_i π_i + ∫c` (or `+ Φ π A_f` when N = ∞).
    pub gas: f64,
    /// Smallest eigenvalue of A over all material points.
    pub min_eig_a: f64,
    /// Largest eigenvalue difference of A.
    pub max_eig_diff: f64,
}

/// Compute the diagnostics of `state` on `mesh` (whose geometry is the state's).
pub fn diagnostics(mesh: &Mesh, state: &HexState, gas: &GasLaw) -> Diagnostics {
    let nb = mesh.bubbles.len();
    let areas: Vec<f64> = (0..nb).map(|b| measures::bubble_area(mesh, b)).collect();
    let fluid_area = measures::fluid_area(mesh);
    let in_bubbles: f64 = (0..nb).map(|b| mesh.bubbles[b].weight * areas[b] * state.pi[b]).sum();
    let dissolved = if state.c.is_empty() {
        gas.phi * state.pi[0] * fluid_area
    } else {
        measures::integrate_p2(mesh, &state.c)
    };
    let (mut lo, mut diff) = (f64::INFINITY, 0.0f64);
    for a in &state.a {
        let (l1, l2) = eigenvalues(a);
        lo = lo.min(l1);
        diff = diff.max(l2 - l1);
    }
    let gas_area = (0..nb).map(|b| mesh.bubbles[b].weight * areas[b]).sum();
    Diagnostics {
        areas,
        pg: state.pi.iter().map(|&p| gas.excess(p)).collect(),
        gas_area,
        fluid_area,
        gas: in_bubbles + dissolved,
        min_eig_a: lo,
        max_eig_diff: diff,
    }
}
