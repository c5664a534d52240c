//! The domain of a 2-D run: what the time step ([`super::step`]) needs from the cell it
//! runs on, and the hex symmetry cell that implements it.
//!
//! One step, one run loop and one polymer update serve two domains (docs/foam.md, "One
//! model, two cells"):
//!
//! * [`SymmetryCell`] — the triangle of the p6mm lattice of the paper (§3, Fig. 1): mirror
//!   sides, bubbles cut by them (weights 1/12 and 1/6), and one expansion unknown ε, the
//!   macroscopic velocity gradient εI;
//! * [`super::periodic_cell::PeriodicCell`] — the doubly periodic parallelogram of a foam
//!   with any bubbles, whole (weight 1), and the symmetric macroscopic gradient G fixed by
//!   free expansion.
//!
//! The two differ only in the kinematics of the frame and in how a flow is solved; the
//! trait collects exactly those pieces.
//!
//! # A flow in either cell
//!
//! A [`Flow`] is the velocity at the nodes, at the nodes' own stored positions, the
//! pressure, and the macroscopic velocity gradient `G` (εI in the hex cell). On the torus a
//! node is stored once, reduced to the cell, and an element sees it through a lattice shift
//! `s·L`: there the velocity is `u(x + s·L) = u(x) + G s·L`, so a nodal field and the
//! *jump matrix* J of its affine part (G for a velocity; `L_new L_old⁻¹` for the new
//! positions of a deformation) give the value in any element's frame,
//! `u_frame = u_node + J (x_frame − x_node)` ([`gradients`], [`Cell::area_rate`]).
//! A flow remembers the frame it was solved in ([`Flow::frame`]): a stage's flow evaluated
//! on the step's start mesh (the W-method's `B f(Yᵢ)`) must jump by its own `G s·L`, not
//! by G times the start mesh's shifts — otherwise the result depends, at the order of the
//! step's truncation error, on which image each node is stored through (docs/foam.md).
//! In the hex cell every element's frame is the stored positions, and J plays no part.
//!
//! # The frame
//!
//! The cell's frame is a list of numbers linear in the positions ([`CellState::frame`]):
//! the hex cell's mirror offsets `d` (rates `ε d`), the periodic cell's lattice vectors
//! `L1, L2` (rates `G L`). Linear combinations of flows give linear combinations of frame
//! rates, so the W-method's stage slopes carry them like the nodes.

use super::state::{CellState, Sym2};
use crate::fem::basis::ElementValues;
use crate::fem::diffusion::DiffusionMesh;
use crate::fem::domain::{Point, SideKind};
use crate::fem::measures;
use crate::fem::mesh::Mesh;
use crate::fem::stokes::{
    Factor, Forcing, StokesError, StokesInput, StokesParams, StokesSolution, StokesSystem, identities,
};

/// A velocity gradient `L[i][j] = ∂u_i/∂x_j`.
pub type Grad = [[f64; 2]; 2];

/// A solved flow of a cell (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// Velocity at every node (at the node's stored position).
    pub velocity: Vec<[f64; 2]>,
    /// Pressure `P` at every vertex (in the units of the paper's eq 12: `p/De`).
    pub pressure: Vec<f64>,
    /// The macroscopic velocity gradient: εI in the hex cell, G on the torus.
    pub gradient: Grad,
    /// The frame of the geometry the flow was solved on (on the torus the lattice the jumps
    /// `G s·L` of the velocity refer to; empty in the hex cell, where nothing wraps).
    pub frame: Vec<f64>,
}

impl Flow {
    /// The expansion rate `½ tr G` (ε in the hex cell: `L̇/L` of an isotropic expansion).
    pub fn expansion_rate(&self) -> f64 {
        0.5 * (self.gradient[0][0] + self.gradient[1][1])
    }

    /// The hex cell's flow of a Stokes solution (G = εI).
    pub fn of_symmetric(sol: StokesSolution) -> Self {
        let e = sol.expansion_rate;
        Self {
            velocity: sol.velocity,
            pressure: sol.pressure,
            gradient: [[e, 0.0], [0.0, e]],
            frame: Vec::new(),
        }
    }
}

/// What the time step needs from its domain (module docs). A cell owns its mesh, whose
/// geometry the step overwrites from each stage state ([`Cell::apply`]), and the Stokes
/// operator of that mesh's connectivity.
pub trait Cell {
    /// The mesh of the cell.
    type Mesh: DiffusionMesh + Clone;
    /// Whether the cell's films are free to turn and its bubbles to leave their lattice
    /// sites (no mirrors hold them): then the step's Jacobian holds the geometry's own
    /// block, the stiff response of the stretched films, and the step integrates A in the
    /// frame of the step's start, `A = F Ã Fᵀ` with F the deformation gradient of the
    /// mesh's motion since the start, so that the stage stresses move with the stage
    /// geometry ([`super::step`]; docs/foam.md, "The step size of a foam"). The periodic
    /// cell is; the hex cell, whose mirrors forbid that mode, keeps the spatial A and the
    /// pressure–volume Jacobian alone (its results unchanged).
    const FREE_FILMS: bool = false;

    /// The cell on `mesh` for a fluid of `params`.
    fn new(mesh: Self::Mesh, params: StokesParams) -> Self;
    /// The mesh (its geometry is that of the last [`Cell::apply`]).
    fn mesh(&self) -> &Self::Mesh;
    /// The mesh, to move.
    fn mesh_mut(&mut self) -> &mut Self::Mesh;
    /// Put `state`'s geometry (nodes, frame, bubble centres) into `mesh`, which must have
    /// the state's connectivity.
    fn apply(state: &CellState, mesh: &mut Self::Mesh);
    /// Node positions of `mesh`, as stored.
    fn nodes(mesh: &Self::Mesh) -> &[Point];
    /// Area of bubble `b` (the whole bubble, cut or not).
    fn bubble_area(mesh: &Self::Mesh, b: usize) -> f64;
    /// Weight of bubble `b` in the cell's gas balance (the fraction of it in the cell).
    fn weight(mesh: &Self::Mesh, b: usize) -> f64 {
        mesh.bubble_weight(b)
    }
    /// Area of the fluid.
    fn fluid_area(mesh: &Self::Mesh) -> f64;
    /// `∫ c` of a P2 field over the fluid.
    fn integrate_p2(mesh: &Self::Mesh, values: &[f64]) -> f64;
    /// The whole-area rate `ȧ_b` of bubble `b` on `mesh` under `flow`, which may have been
    /// solved on another geometry of the same connectivity (a stage's flow on the step's
    /// start mesh: the W-method's `B f(Yᵢ)`): its velocity jumps are those of its own frame
    /// (module docs).
    fn area_rate(mesh: &Self::Mesh, b: usize, flow: &Flow) -> f64;
    /// The rates of the frame values `frame` under the macroscopic gradient `g`.
    fn frame_rates(g: &Grad, frame: &[f64]) -> Vec<f64>;
    /// After the frame of `state` moved from `old` (the nodes moved with it): update what
    /// follows from the frame, the bubble centres and the lattice scale.
    fn follow_frame(state: &mut CellState, old: &[f64]);
    /// The jump matrix of the new positions `new` of a deformation from frame `old`
    /// (`L_new L_old⁻¹`; `None` where the frame does not wrap elements, the hex cell).
    fn deformation_jump(old: &[f64], new: &[f64]) -> Option<Grad>;
    /// The jump matrix of a velocity field of macroscopic gradient `g` (`None` in the hex cell).
    fn velocity_jump(g: &Grad) -> Option<Grad>;
    /// Solve the Stokes problem on the current geometry with bubble gas pressures `pg` and
    /// polymer stress `tau` at the material points, factorising as `factor` says. Returns
    /// the flow, the relative defect of the cell's identities (each scaled by at least
    /// `floor`) and the size of their terms; with `floor = None` the identities are not
    /// evaluated (defect and sizes 0: a stage solve, whose defect the step does not use).
    fn solve(
        &mut self,
        pg: &[f64],
        tau: &[Sym2],
        factor: Factor,
        floor: Option<[f64; 2]>,
    ) -> Result<(Flow, f64, [f64; 2]), StokesError>;
    /// The flow of a unit gas pressure on each bubble in turn, with the factor of the last
    /// (fresh) solve of this geometry.
    fn responses(&mut self) -> Result<Vec<Flow>, StokesError>;
    /// Numeric factorisations so far, and solves that reused one.
    fn factor_counts(&self) -> (usize, usize);
}

/// The velocity gradient at every material point (the points of
/// [`StokesSystem::stress_rule`], element-major) of the nodal field `u` on `mesh`, with
/// jump matrix `jump` (module docs; `None`: the elements see the stored values).
pub fn gradients<C: Cell>(mesh: &C::Mesh, u: &[[f64; 2]], jump: Option<&Grad>) -> Vec<Grad> {
    let rule = StokesSystem::stress_rule();
    let nodes = C::nodes(mesh);
    let triangles = mesh.triangles();
    let mut out = Vec::with_capacity(triangles.len() * rule.len());
    for (t, tri) in triangles.iter().enumerate() {
        let x = mesh.element_nodes(t);
        let ev = ElementValues::new(&x, &rule);
        let v: [[f64; 2]; 6] = std::array::from_fn(|k| match jump {
            None => u[tri[k]],
            Some(j) => {
                let d = [x[k][0] - nodes[tri[k]][0], x[k][1] - nodes[tri[k]][1]];
                let w = u[tri[k]];
                [
                    w[0] + j[0][0] * d[0] + j[0][1] * d[1],
                    w[1] + j[1][0] * d[0] + j[1][1] * d[1],
                ]
            }
        });
        for q in 0..rule.len() {
            let mut l = [[0.0; 2]; 2];
            for k in 0..6 {
                for i in 0..2 {
                    for j in 0..2 {
                        l[i][j] += v[k][i] * ev.grad[q][k][j];
                    }
                }
            }
            out.push(l);
        }
    }
    out
}

/// The first element of `mesh` with a non-positive Jacobian determinant at a point of the
/// degree-4 rule, and that determinant.
pub fn min_det<M: DiffusionMesh + ?Sized>(mesh: &M) -> Option<(usize, f64)> {
    let rule = crate::fem::quadrature::triangle(4);
    (0..mesh.triangles().len()).find_map(|t| {
        let ev = ElementValues::new(&mesh.element_nodes(t), &rule);
        (ev.min_det <= 0.0).then_some((t, ev.min_det))
    })
}

/// The hex symmetry cell (module docs): the paper's domain.
pub struct SymmetryCell {
    mesh: Mesh,
    stokes: StokesSystem,
    params: StokesParams,
}

impl Cell for SymmetryCell {
    type Mesh = Mesh;

    fn new(mesh: Mesh, params: StokesParams) -> Self {
        Self {
            stokes: StokesSystem::new(&mesh),
            mesh,
            params,
        }
    }

    fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    fn mesh_mut(&mut self) -> &mut Mesh {
        &mut self.mesh
    }

    fn apply(state: &CellState, mesh: &mut Mesh) {
        mesh.nodes.clone_from(&state.nodes);
        for (side, off) in mesh.sides.iter_mut().zip(&state.frame) {
            if let SideKind::Mirror { offset, .. } = side {
                *offset = *off;
            }
        }
        for (b, c) in mesh.bubbles.iter_mut().zip(&state.centres) {
            b.centre = *c;
        }
    }

    fn nodes(mesh: &Mesh) -> &[Point] {
        &mesh.nodes
    }

    fn bubble_area(mesh: &Mesh, b: usize) -> f64 {
        measures::bubble_area(mesh, b)
    }

    fn fluid_area(mesh: &Mesh) -> f64 {
        measures::fluid_area(mesh)
    }

    fn integrate_p2(mesh: &Mesh, values: &[f64]) -> f64 {
        measures::integrate_p2(mesh, values)
    }

    fn area_rate(mesh: &Mesh, b: usize, flow: &Flow) -> f64 {
        measures::bubble_area_rate(mesh, b, &flow.velocity, flow.gradient[0][0])
    }

    fn frame_rates(g: &Grad, frame: &[f64]) -> Vec<f64> {
        frame.iter().map(|o| g[0][0] * o).collect()
    }

    fn follow_frame(state: &mut CellState, old: &[f64]) {
        // The lattice scales with any mirror's offset (all scale alike: the responses and
        // flows are isotropic expansions of the frame).
        let mut factor = 1.0;
        for (new, old) in state.frame.iter().zip(old) {
            if *old != 0.0 {
                factor = new / old;
            }
        }
        for c in &mut state.centres {
            c[0] *= factor;
            c[1] *= factor;
        }
        state.scale *= factor;
    }

    fn deformation_jump(_old: &[f64], _new: &[f64]) -> Option<Grad> {
        None
    }

    fn velocity_jump(_g: &Grad) -> Option<Grad> {
        None
    }

    fn solve(
        &mut self,
        pg: &[f64],
        tau: &[Sym2],
        factor: Factor,
        floor: Option<[f64; 2]>,
    ) -> Result<(Flow, f64, [f64; 2]), StokesError> {
        let input = StokesInput {
            gas_pressure: pg,
            polymer_stress: Some(tau),
            forcing: Forcing::default(),
        };
        let sol = self.stokes.solve_with(&self.mesh, &self.params, &input, factor)?;
        let Some(floor) = floor else {
            return Ok((Flow::of_symmetric(sol), 0.0, [0.0; 2]));
        };
        let ids = identities(&self.mesh, &self.params, &input, &sol);
        Ok((Flow::of_symmetric(sol), ids.defect_above(floor), ids.scales()))
    }

    fn responses(&mut self) -> Result<Vec<Flow>, StokesError> {
        Ok(self
            .stokes
            .pressure_responses(&self.mesh, &self.params)?
            .into_iter()
            .map(Flow::of_symmetric)
            .collect())
    }

    fn factor_counts(&self) -> (usize, usize) {
        self.stokes.factor_counts()
    }
}
