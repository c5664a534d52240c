//! The state of a 2-D run at one instant, in either cell ([`super::cell`]), and the
//! quantities derived from it.
//!
//! Material points move with the mesh, so the state is: node positions (the mesh), the
//! configuration tensor A at the quadrature points of every element (the points of
//! [`StokesSystem::stress_rule`], fixed in reference coordinates, hence material), the
//! gas concentration at the nodes (P2; absent when N = ∞), and each bubble's absolute
//! gas pressure ratio π_i = p_g,i/p_g0 (eq 17: P_g = (π − r_a)/(1 − r_a)). The cell's
//! own frame — the hex cell's mirror offsets, or the periodic cell's lattice vectors — is
//! `frame`, with the bubble centres and the lattice scale L/L0 that the step updates from
//! it.

use super::cell::{Cell, SymmetryCell};
use crate::fem::domain::{Point, SideKind};
use crate::fem::mesh::Mesh;
use crate::fem::stokes::StokesSystem;
use crate::fem::torus_mesh::PeriodicMesh;
use crate::physics::gas::GasLaw;
use serde::{Deserialize, Serialize};

pub use crate::geom::sym2::{IDENTITY, Sym2, eigenvalues, unpack};

/// Everything that evolves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellState {
    /// Time.
    pub t: f64,
    /// Node positions.
    pub nodes: Vec<Point>,
    /// The cell's frame, every value linear in the positions (a dilation about the origin
    /// scales it): the hex cell's mirror offsets (`normal·x` of each mirror side, per side,
    /// 0 for non-mirrors), or the periodic cell's lattice vectors `[L1x, L1y, L2x, L2y]`.
    #[serde(alias = "offsets")]
    pub frame: Vec<f64>,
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
    /// The case's index of each bubble of the state, once a bubble has dissolved (the
    /// periodic cell goes on without it); empty while every bubble of the case is there.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alive: Vec<usize>,
}

impl CellState {
    /// The initial state on the hex cell's `mesh` (paper §3.1): P_g = 1, c = Φ, A = I.
    pub fn initial(mesh: &Mesh, gas: &GasLaw, instantaneous: bool) -> Self {
        let frame = mesh
            .sides
            .iter()
            .map(|s| match s {
                SideKind::Mirror { offset, .. } => *offset,
                _ => 0.0,
            })
            .collect();
        let centres = mesh.bubbles.iter().map(|b| b.centre).collect();
        Self::at_rest(
            mesh.nodes.clone(),
            frame,
            centres,
            mesh.triangles.len(),
            gas,
            instantaneous,
        )
    }

    /// The initial state on the periodic cell's `mesh`: P_g = 1, c = Φ, A = I, the frame
    /// the lattice vectors.
    pub fn initial_periodic(mesh: &PeriodicMesh, gas: &GasLaw, instantaneous: bool) -> Self {
        let centres = mesh.bubbles.iter().map(|b| b.centre).collect();
        Self::at_rest(
            mesh.nodes.clone(),
            mesh.lattice.components().to_vec(),
            centres,
            mesh.triangles.len(),
            gas,
            instantaneous,
        )
    }

    fn at_rest(
        nodes: Vec<Point>,
        frame: Vec<f64>,
        centres: Vec<Point>,
        elements: usize,
        gas: &GasLaw,
        instantaneous: bool,
    ) -> Self {
        let nq = StokesSystem::stress_rule().len();
        let n_nodes = nodes.len();
        let nb = centres.len();
        Self {
            t: 0.0,
            nodes,
            frame,
            centres,
            a: vec![IDENTITY; elements * nq],
            zz: Vec::new(),
            c: if instantaneous {
                Vec::new()
            } else {
                vec![gas.henry_concentration(1.0); n_nodes]
            },
            pi: vec![1.0; nb],
            scale: 1.0,
            alive: Vec::new(),
        }
    }

    /// The initial state of a run of `polymer`: every mode at rest (and `A_zz = 1` where
    /// it is stored).
    pub fn initial_for(mesh: &Mesh, gas: &GasLaw, instantaneous: bool, polymer: &super::polymer::Polymer) -> Self {
        Self::initial(mesh, gas, instantaneous).with_modes(polymer)
    }

    /// This state at rest in every mode of `polymer` (and `A_zz = 1` where it is stored):
    /// a state of one mode, A = I, made a state of the polymer's modes.
    pub fn with_modes(mut self, polymer: &super::polymer::Polymer) -> Self {
        let n = self.a.len() * polymer.n_modes();
        self.a = vec![IDENTITY; n];
        if polymer.carries_zz() {
            self.zz = vec![1.0; n];
        }
        self
    }

    /// The case's index of the state's bubble `b`.
    pub fn case_index(&self, b: usize) -> usize {
        self.alive.get(b).copied().unwrap_or(b)
    }

    /// Scale the geometry (nodes, frame, bubble centres, lattice scale) by `factor` about
    /// the origin (for the hex cell the lattice point its mirrors are offset from; on the
    /// torus any point, the lattice vectors scaling with the nodes).
    pub fn dilate(&mut self, factor: f64) {
        for x in &mut self.nodes {
            x[0] *= factor;
            x[1] *= factor;
        }
        for o in &mut self.frame {
            *o *= factor;
        }
        for c in &mut self.centres {
            c[0] *= factor;
            c[1] *= factor;
        }
        self.scale *= factor;
    }

    /// Put this state's geometry into the hex cell's `mesh`, which must have the same
    /// connectivity ([`Cell::apply`] of [`SymmetryCell`]).
    pub fn apply_geometry(&self, mesh: &mut Mesh) {
        SymmetryCell::apply(self, mesh);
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

/// Compute the diagnostics of `state` on the hex cell's `mesh` (whose geometry is the state's).
pub fn diagnostics(mesh: &Mesh, state: &CellState, gas: &GasLaw) -> Diagnostics {
    diagnostics_of::<SymmetryCell>(mesh, state, gas)
}

/// Compute the diagnostics of `state` on `mesh` of cell `C` (whose geometry is the state's).
pub fn diagnostics_of<C: Cell>(mesh: &C::Mesh, state: &CellState, gas: &GasLaw) -> Diagnostics {
    let nb = state.pi.len();
    let areas: Vec<f64> = (0..nb).map(|b| C::bubble_area(mesh, b)).collect();
    let fluid_area = C::fluid_area(mesh);
    let in_bubbles: f64 = (0..nb).map(|b| C::weight(mesh, b) * areas[b] * state.pi[b]).sum();
    let dissolved = if state.c.is_empty() {
        gas.phi * state.pi[0] * fluid_area
    } else {
        C::integrate_p2(mesh, &state.c)
    };
    let (mut lo, mut diff) = (f64::INFINITY, 0.0f64);
    for a in &state.a {
        let (l1, l2) = eigenvalues(a);
        lo = lo.min(l1);
        diff = diff.max(l2 - l1);
    }
    let gas_area = (0..nb).map(|b| C::weight(mesh, b) * areas[b]).sum();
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
