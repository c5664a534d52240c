//! Gas diffusion in the fluid on a mesh that moves with it (eq 14), coupled to the gas
//! balance of each bubble through Henry's law on its surface (eqs 17–19).
//!
//! # Discretisation
//!
//! P2 on the same isoparametric mesh as the velocity. In the Lagrangian frame the basis
//! functions move with the fluid, so `d/dt ∫ c φ_j = −N ∫ ∇c·∇φ_j + (boundary flux)`
//! with no advection term. A BDF step of order 1 or 2 in conservative form reads
//!
//! ```text
//! a₀ M⁽ⁿ⁺¹⁾ cⁿ⁺¹ + Σ_k a_k M⁽ⁿ⁺¹⁻ᵏ⁾ cⁿ⁺¹⁻ᵏ + Δt N K⁽ⁿ⁺¹⁾ cⁿ⁺¹ = Δt ℓ + r,
//! a₀ G_iⁿ⁺¹ + Σ_k a_k G_iⁿ⁺¹⁻ᵏ = −Σ_{j on arc i} r_j,          G_i = w_i a_i π_i,
//! ```
//!
//! where `r` are the reactions at the Dirichlet nodes of the arcs — the gas the fluid
//! receives from each bubble, computed from the discrete equations themselves — and
//! Henry's law sets `c_j = Φ π_i` on arc i. Summing all the equations, the rows of K sum
//! to zero (constants are in the P2 space) and `a₀ + Σ a_k = 0`, so the total gas
//! `∫c + Σ_i G_i` is the same at every step, to round-off, whatever Δt and the mesh motion.
//!
//! # The linear system
//!
//! With unknowns `y = (c at free nodes, π_1, π_2, …)` and `c = Z y` (Z copies free
//! values and puts `Φ π_i` on arc i), eliminating the reactions gives
//!
//! ```text
//! (Zᵀ S Z + diag(0, Φ a₀ w_i a_i)) y = Zᵀ(Δt ℓ − b) − Φ h,     S = a₀ M + Δt N K,
//! ```
//!
//! with `b` and `h` the history terms. It is symmetric positive definite: a sparse
//! Cholesky factorisation whose symbolic part is kept while the connectivity is unchanged.
//! The columns of the bubble unknowns are the sums of the arc columns of S, so they are
//! as sparse as a row of nodes along the arc.
//!
//! # Which meshes
//!
//! Nothing above depends on the shape of the domain: the operator needs the node count,
//! each element's node indices and node positions, and which nodes lie on which bubble.
//! That is the [`DiffusionMesh`] trait, implemented by the symmetry cell's [`Mesh`] and by
//! the torus mesh of a periodic foam ([`PeriodicMesh`]). For the torus:
//!
//! * an element's positions are its **unwrapped** nodes
//!   ([`PeriodicMesh::element_nodes`]), so the element matrices are those of the element
//!   as it sits in the plane, while the unknowns are indexed on the torus: a node on one
//!   side of the cell and its image on the opposite side are one unknown. The concentration
//!   is periodic, and no boundary term appears on the cell sides (the fluxes through
//!   opposite sides cancel — there are no cell sides in the mesh at all);
//! * every bubble is whole, its weight `w_i` is 1;
//! * the mesh moves with the fluid, `x ↦ F x + (periodic displacement)` with the lattice
//!   carried along (`L ↦ F L`), so a moved mesh keeps its connectivity and the kept
//!   layout and symbolic factorisation are reused, exactly as for the symmetry cell.
//!
//! The conservation argument is unchanged: the rows of K sum to zero because constants
//! are in the periodic P2 space, so `∫c + Σ_i G_i` is kept to round-off on the torus too.

use super::basis::{EdgeValues, ReferenceValues};
use super::domain::{Point, SideKind};
use super::linsolve::{Solve, SolveError, SpdSolver};
use super::mesh::{Connectivity, Mesh};
use super::quadrature::{self, Rule};
use super::sparse::SparsePattern;
use super::stokes::PhaseTimes;
use super::torus_mesh::PeriodicMesh;
use faer::sparse::SparseColMat;
use faer::sparse::linalg::SupernodalThreshold;

/// What the diffusion operator needs of a mesh (see the [module documentation](self)).
pub trait DiffusionMesh {
    /// Number of nodes (P2 unknowns).
    fn n_nodes(&self) -> usize;
    /// Number of bubbles.
    fn n_bubbles(&self) -> usize;
    /// The six node indices of every element.
    fn triangles(&self) -> &[[usize; 6]];
    /// The six node positions of element `t` (in its unwrapped frame on the torus).
    fn element_nodes(&self, t: usize) -> [Point; 6];
    /// Call `f(bubble, nodes)` for every boundary edge on a bubble, in the mesh's order.
    fn for_each_bubble_edge(&self, f: &mut dyn FnMut(usize, [usize; 3]));
    /// The weight of bubble `b` in the gas balance (the fraction of it in the domain).
    fn bubble_weight(&self, b: usize) -> f64;
    /// Call `f(side, positions, nodes)` for every boundary edge where a manufactured flux
    /// may be prescribed (none on the torus).
    fn for_each_flux_edge(&self, f: &mut dyn FnMut(usize, [Point; 3], [usize; 3]));
    /// The connectivity a kept layout depends on.
    fn connectivity(&self) -> Connectivity;
    /// Whether the mesh has connectivity `c`.
    fn has_connectivity(&self, c: &Connectivity) -> bool;
}

impl DiffusionMesh for Mesh {
    fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    fn n_bubbles(&self) -> usize {
        self.bubbles.len()
    }

    fn triangles(&self) -> &[[usize; 6]] {
        &self.triangles
    }

    fn element_nodes(&self, t: usize) -> [Point; 6] {
        let tri = &self.triangles[t];
        std::array::from_fn(|k| self.nodes[tri[k]])
    }

    fn for_each_bubble_edge(&self, f: &mut dyn FnMut(usize, [usize; 3])) {
        for e in &self.boundary_edges {
            if let SideKind::Bubble { index } = self.sides[e.side] {
                f(index, e.nodes);
            }
        }
    }

    fn bubble_weight(&self, b: usize) -> f64 {
        self.bubbles[b].weight
    }

    fn for_each_flux_edge(&self, f: &mut dyn FnMut(usize, [Point; 3], [usize; 3])) {
        for e in &self.boundary_edges {
            if matches!(self.sides[e.side], SideKind::Bubble { .. }) {
                continue;
            }
            let nodes = [self.nodes[e.nodes[0]], self.nodes[e.nodes[1]], self.nodes[e.nodes[2]]];
            f(e.side, nodes, e.nodes);
        }
    }

    fn connectivity(&self) -> Connectivity {
        Connectivity::of(self)
    }

    fn has_connectivity(&self, c: &Connectivity) -> bool {
        c.matches(self)
    }
}

impl DiffusionMesh for PeriodicMesh {
    fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    fn n_bubbles(&self) -> usize {
        self.bubbles.len()
    }

    fn triangles(&self) -> &[[usize; 6]] {
        &self.triangles
    }

    fn element_nodes(&self, t: usize) -> [Point; 6] {
        PeriodicMesh::element_nodes(self, t)
    }

    fn for_each_bubble_edge(&self, f: &mut dyn FnMut(usize, [usize; 3])) {
        for e in &self.boundary_edges {
            f(e.bubble, e.nodes);
        }
    }

    fn bubble_weight(&self, _: usize) -> f64 {
        1.0
    }

    fn for_each_flux_edge(&self, _: &mut dyn FnMut(usize, [Point; 3], [usize; 3])) {}

    fn connectivity(&self) -> Connectivity {
        Connectivity::from_parts(
            self.triangles.clone(),
            self.boundary_edges.iter().map(|e| (e.nodes, e.bubble)).collect(),
            self.nodes.len(),
            self.bubbles.len(),
        )
    }

    fn has_connectivity(&self, c: &Connectivity) -> bool {
        c.matches_parts(
            &self.triangles,
            self.boundary_edges.iter().map(|e| (e.nodes, e.bubble)),
            self.boundary_edges.len(),
            self.nodes.len(),
            self.bubbles.len(),
        )
    }
}

/// How the values on the bubble arcs are set.
#[derive(Debug, Clone, PartialEq)]
pub enum ArcCondition {
    /// Henry's law `c = Φ π_i` with π_i an unknown tied to the bubble's gas balance.
    Coupled {
        /// Solubility Φ.
        phi: f64,
        /// Whole-bubble areas a_i at the new time.
        areas: Vec<f64>,
    },
    /// Fixed values on each arc (for verification).
    Prescribed(Vec<f64>),
}

/// Manufactured data (verification only).
#[derive(Clone, Copy, Default)]
pub struct DiffusionForcing<'a> {
    /// Volume source s: `∫ s φ`.
    pub source: Option<&'a (dyn Fn(Point) -> f64 + Sync)>,
    /// Flux N ∂c/∂n prescribed on the mirror and free sides, `(side, x, n) ↦ value`.
    pub flux: Option<&'a (dyn Fn(usize, Point, Point) -> f64 + Sync)>,
}

/// One implicit step.
#[derive(Clone)]
pub struct DiffusionStep<'a> {
    /// Leading BDF coefficient a₀ (1 for backward Euler; 0 for a steady solve).
    pub a0: f64,
    /// Time step Δt (1 for a steady solve).
    pub dt: f64,
    /// Dimensionless diffusivity N.
    pub diffusivity: f64,
    /// History of the fluid, `b = Σ_k a_k M⁽ⁿ⁺¹⁻ᵏ⁾cⁿ⁺¹⁻ᵏ` (per node); see [`mass_action`].
    pub history_fluid: &'a [f64],
    /// History of the bubbles, `h_i = Σ_k a_k G_iⁿ⁺¹⁻ᵏ`.
    pub history_gas: &'a [f64],
    /// The arc condition.
    pub arcs: ArcCondition,
    /// Manufactured data.
    pub forcing: DiffusionForcing<'a>,
}

/// Result of a step.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffusionResult {
    /// Concentration at every node.
    pub concentration: Vec<f64>,
    /// π_i of each bubble (the given values in prescribed mode).
    pub absolute_pressure: Vec<f64>,
    /// Gas received by the fluid from each bubble over the step, `Σ_{arc i} r_j`.
    pub transfer: Vec<f64>,
    /// Relative residual of the linear solve.
    pub residual: f64,
    /// Where the time went.
    pub timings: PhaseTimes,
}

/// Errors of a diffusion step.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// Bad input.
    #[error("diffusion: {0}")]
    Input(String),
    /// An inverted element.
    #[error("diffusion: element {element} is inverted (smallest det J = {det:e})")]
    Inverted {
        /// The element.
        element: usize,
        /// Its smallest det J.
        det: f64,
    },
    /// The linear solver failed.
    #[error("diffusion: {0}")]
    Solve(#[from] SolveError),
}

/// The diffusion operator on one mesh connectivity.
///
/// As for [`super::stokes::StokesSystem`], the sparsity pattern, the position in the CSC
/// value array of every entry an element adds, and the symbolic factorisation are built
/// on the first step and kept while the connectivity (and the kind of arc condition) is
/// unchanged; a step adds the element matrices straight into the kept matrix, in the
/// order a triplet assembly would (the same matrix to the bit).
pub struct DiffusionSystem {
    /// Bubble of each node on an arc (`None` elsewhere).
    arc_of: Vec<Option<usize>>,
    /// Reduced index of each free node.
    free_index: Vec<Option<usize>>,
    n_free: usize,
    n_bubbles: usize,
    reference: ReferenceValues,
    layout: Option<Layout>,
    /// Element matrices `S = a₀M + Δt N K` of the last step (for the reactions).
    s_rows: Vec<ElementMatrix>,
    solver: Option<SpdSolver>,
    factorization: SupernodalThreshold,
}

/// What depends only on the connectivity and on whether the arcs are coupled.
struct Layout {
    connectivity: Connectivity,
    coupled: bool,
    /// Entries element t adds (its (i, j) pairs with both columns unknown, row-major) are
    /// `slots[slot_start[t]..slot_start[t + 1]]`.
    slot_start: Vec<usize>,
    slots: Vec<usize>,
    /// Slot of the diagonal entry of each bubble unknown (coupled arcs only).
    bubble_slots: Vec<usize>,
    matrix: SparseColMat<usize, f64>,
}

impl Layout {
    fn fits<M: DiffusionMesh + ?Sized>(&self, mesh: &M, coupled: bool) -> bool {
        self.coupled == coupled && mesh.has_connectivity(&self.connectivity)
    }
}

/// A 6 × 6 element matrix.
pub type ElementMatrix = [[f64; 6]; 6];

/// Element mass and stiffness matrices of the P2 triangle with nodes `nodes`, or the
/// smallest det J if the element is inverted.
pub fn element_matrices(nodes: &[Point; 6], rule: &Rule<2>) -> Result<(ElementMatrix, ElementMatrix), f64> {
    element_matrices_tabulated(nodes, &ReferenceValues::new(rule))
}

/// [`element_matrices`] with the rule tabulated once (no allocation).
fn element_matrices_tabulated(nodes: &[Point; 6], rv: &ReferenceValues) -> Result<(ElementMatrix, ElementMatrix), f64> {
    let mut m = [[0.0; 6]; 6];
    let mut k = [[0.0; 6]; 6];
    let mut min_det = f64::INFINITY;
    for q in 0..rv.len() {
        let (mp, dx) = rv.point(nodes, q);
        min_det = min_det.min(mp.det);
        let (p2, grad) = (&rv.p2[q], &mp.grad);
        for i in 0..6 {
            for j in 0..6 {
                m[i][j] += dx * p2[i] * p2[j];
                k[i][j] += dx * (grad[i][0] * grad[j][0] + grad[i][1] * grad[j][1]);
            }
        }
    }
    if min_det <= 0.0 {
        return Err(min_det);
    }
    Ok((m, k))
}

/// `M c` on the mesh as it is: `(∫ c φ_j)_j` for the P2 field `c`.
pub fn mass_action<M: DiffusionMesh + ?Sized>(mesh: &M, c: &[f64]) -> Vec<f64> {
    let rv = ReferenceValues::new(&quadrature::triangle(4));
    let mut out = vec![0.0; mesh.n_nodes()];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let nodes = mesh.element_nodes(t);
        for q in 0..rv.len() {
            let (_, dx) = rv.point(&nodes, q);
            let p2 = &rv.p2[q];
            let cq: f64 = (0..6).map(|k| p2[k] * c[tri[k]]).sum();
            for k in 0..6 {
                out[tri[k]] += dx * cq * p2[k];
            }
        }
    }
    out
}

impl DiffusionSystem {
    /// Set up the unknowns of `mesh`.
    pub fn new<M: DiffusionMesh + ?Sized>(mesh: &M) -> Self {
        Self::with_factorization(mesh, SupernodalThreshold::AUTO)
    }

    /// As [`DiffusionSystem::new`], with faer's choice between its simplicial and
    /// supernodal Cholesky set by `threshold` (`AUTO` is what the models use).
    pub fn with_factorization<M: DiffusionMesh + ?Sized>(mesh: &M, threshold: SupernodalThreshold) -> Self {
        let (arc_of, free_index, n_free) = Self::numbering(mesh);
        Self {
            arc_of,
            free_index,
            n_free,
            n_bubbles: mesh.n_bubbles(),
            reference: ReferenceValues::new(&quadrature::triangle(4)),
            layout: None,
            s_rows: Vec::new(),
            solver: None,
            factorization: threshold,
        }
    }

    /// The arc of each node, the reduced index of each free node, and their number.
    #[allow(clippy::type_complexity)]
    fn numbering<M: DiffusionMesh + ?Sized>(mesh: &M) -> (Vec<Option<usize>>, Vec<Option<usize>>, usize) {
        let mut arc_of = vec![None; mesh.n_nodes()];
        mesh.for_each_bubble_edge(&mut |index, nodes| {
            for n in nodes {
                arc_of[n] = Some(index);
            }
        });
        let mut free_index = vec![None; mesh.n_nodes()];
        let mut n_free = 0;
        for (i, a) in arc_of.iter().enumerate() {
            if a.is_none() {
                free_index[i] = Some(n_free);
                n_free += 1;
            }
        }
        (arc_of, free_index, n_free)
    }

    /// Number of unknowns (free nodes plus one per bubble).
    pub fn n_unknowns(&self) -> usize {
        self.n_free + self.n_bubbles
    }

    /// Take one step on `mesh` (the mesh at the new time).
    pub fn step<M: DiffusionMesh + ?Sized>(
        &mut self,
        mesh: &M,
        step: &DiffusionStep,
    ) -> Result<DiffusionResult, DiffusionError> {
        let coupled = matches!(step.arcs, ArcCondition::Coupled { .. });
        let layout = match self.layout.take() {
            Some(layout) if layout.fits(mesh, coupled) => Some(layout),
            _ => {
                // A new connectivity (or arc condition): renumber, new pattern and solver.
                (self.arc_of, self.free_index, self.n_free) = Self::numbering(mesh);
                self.n_bubbles = mesh.n_bubbles();
                self.solver = None;
                None
            }
        };
        let mut layout = layout;
        let result = self.step_on(&mut layout, mesh, step);
        self.layout = layout;
        result
    }

    /// [`DiffusionSystem::step`] with the layout kept so far (`None`: build it).
    fn step_on<M: DiffusionMesh + ?Sized>(
        &mut self,
        layout: &mut Option<Layout>,
        mesh: &M,
        step: &DiffusionStep,
    ) -> Result<DiffusionResult, DiffusionError> {
        let nn = mesh.n_nodes();
        let nb = self.n_bubbles;
        if step.history_fluid.len() != nn || step.history_gas.len() != nb {
            return Err(DiffusionError::Input(format!(
                "history has {} node values and {} bubble values, expected {nn} and {nb}",
                step.history_fluid.len(),
                step.history_gas.len()
            )));
        }
        let (coupled, phi, fixed): (bool, f64, Vec<f64>) = match &step.arcs {
            ArcCondition::Coupled { phi, areas } => {
                if areas.len() != nb {
                    return Err(DiffusionError::Input(format!(
                        "{} bubble areas for {nb} bubbles",
                        areas.len()
                    )));
                }
                (true, *phi, vec![0.0; nb])
            }
            ArcCondition::Prescribed(v) => {
                if v.len() != nb {
                    return Err(DiffusionError::Input(format!(
                        "{} arc values for {nb} bubbles",
                        v.len()
                    )));
                }
                (false, 1.0, v.clone())
            }
        };
        let n = self.n_free + if coupled { nb } else { 0 };
        let clock = std::time::Instant::now();
        let (free_index, arc_of, n_free) = (&self.free_index, &self.arc_of, self.n_free);
        // Reduced column of a node: (index, factor), or None with a fixed value.
        let column = |node: usize| -> (Option<usize>, f64) {
            match (free_index[node], arc_of[node]) {
                (Some(i), _) => (Some(i), 1.0),
                (None, Some(b)) if coupled => (Some(n_free + b), phi),
                (None, Some(b)) => (None, fixed[b]),
                (None, None) => unreachable!("every node is free or on an arc"),
            }
        };
        let layout = match layout {
            Some(layout) => layout,
            none => none.insert(self.build_layout(mesh, coupled, &column)?),
        };
        let val = layout.matrix.val_mut();
        val.fill(0.0);
        // Full-node load vector Δt ℓ − b (then reduced with Zᵀ).
        let mut load: Vec<f64> = step.history_fluid.iter().map(|b| -b).collect();
        // S c for fixed values (moved to the right-hand side), per node.
        let mut s_fixed = vec![0.0; nn];
        let rv = &self.reference;
        self.s_rows.resize(mesh.triangles().len(), [[0.0; 6]; 6]);
        for (t, tri) in mesh.triangles().iter().enumerate() {
            let nodes = mesh.element_nodes(t);
            let (m, k) =
                element_matrices_tabulated(&nodes, rv).map_err(|det| DiffusionError::Inverted { element: t, det })?;
            let s = &mut self.s_rows[t];
            for i in 0..6 {
                for j in 0..6 {
                    s[i][j] = step.a0 * m[i][j] + step.dt * step.diffusivity * k[i][j];
                }
            }
            if let Some(src) = step.forcing.source {
                for q in 0..rv.len() {
                    let (mp, dx) = rv.point(&nodes, q);
                    let sv = src(mp.x);
                    for i in 0..6 {
                        load[tri[i]] += step.dt * dx * sv * rv.p2[q][i];
                    }
                }
            }
            let mut slots = layout.slots[layout.slot_start[t]..layout.slot_start[t + 1]].iter();
            for i in 0..6 {
                let (ri, fi) = column(tri[i]);
                for j in 0..6 {
                    let (rj, fj) = column(tri[j]);
                    match (ri, rj) {
                        (Some(_), Some(_)) => {
                            if let Some(&slot) = slots.next() {
                                val[slot] += fi * s[i][j] * fj;
                            }
                        }
                        (_, None) => s_fixed[tri[i]] += s[i][j] * fj,
                        _ => {}
                    }
                }
            }
        }
        if let Some(flux) = step.forcing.flux {
            let rule = quadrature::interval(4);
            mesh.for_each_flux_edge(&mut |side, nodes, index| {
                let ev = EdgeValues::new(&nodes, &rule);
                for q in 0..ev.x.len() {
                    let g = flux(side, ev.x[q], ev.normal[q]);
                    for k in 0..3 {
                        load[index[k]] += step.dt * ev.ds[q] * g * ev.phi[q][k];
                    }
                }
            });
        }
        let mut rhs = vec![0.0; n];
        for node in 0..nn {
            if let (Some(r), f) = column(node) {
                rhs[r] += f * (load[node] - s_fixed[node]);
            }
        }
        if let ArcCondition::Coupled { areas, .. } = &step.arcs {
            for b in 0..nb {
                let r = self.n_free + b;
                val[layout.bubble_slots[b]] += phi * step.a0 * mesh.bubble_weight(b) * areas[b];
                rhs[r] -= phi * step.history_gas[b];
            }
        }
        let matrix = &layout.matrix;
        let solver = match &mut self.solver {
            Some(solver) => solver,
            none => none.insert(SpdSolver::with_threshold(
                matrix,
                Default::default(),
                self.factorization,
            )?),
        };
        let assembly = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        solver.factor(matrix)?;
        let factor = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let (y, info) = solver.solve(matrix, &rhs)?;
        let solve = clock.elapsed().as_secs_f64();
        let concentration: Vec<f64> = (0..nn)
            .map(|node| match column(node) {
                (Some(r), f) => f * y[r],
                (None, v) => v,
            })
            .collect();
        let absolute_pressure: Vec<f64> = if coupled {
            (0..nb).map(|b| y[self.n_free + b]).collect()
        } else {
            fixed.clone()
        };
        // Reactions: r = S c − (Δt ℓ − b) at the arc nodes, summed per bubble.
        let mut sc = vec![0.0; nn];
        for (tri, s) in mesh.triangles().iter().zip(&self.s_rows) {
            for i in 0..6 {
                sc[tri[i]] += (0..6).map(|j| s[i][j] * concentration[tri[j]]).sum::<f64>();
            }
        }
        let mut transfer = vec![0.0; nb];
        for node in 0..nn {
            if let Some(b) = self.arc_of[node] {
                transfer[b] += sc[node] - load[node];
            }
        }
        Ok(DiffusionResult {
            concentration,
            absolute_pressure,
            transfer,
            residual: info.residual,
            timings: PhaseTimes {
                assembly,
                factor,
                solve,
            },
        })
    }

    /// The pattern of the step's matrix and the scatter map of its entries, in the order
    /// of the assembly loop of [`DiffusionSystem::step_on`].
    fn build_layout<M: DiffusionMesh + ?Sized>(
        &self,
        mesh: &M,
        coupled: bool,
        column: &dyn Fn(usize) -> (Option<usize>, f64),
    ) -> Result<Layout, DiffusionError> {
        let n = self.n_free + if coupled { self.n_bubbles } else { 0 };
        let mut pairs = Vec::new();
        let mut slot_start = Vec::with_capacity(mesh.triangles().len() + 1);
        for tri in mesh.triangles() {
            slot_start.push(pairs.len());
            for i in 0..6 {
                for j in 0..6 {
                    if let ((Some(a), _), (Some(b), _)) = (column(tri[i]), column(tri[j])) {
                        pairs.push((a, b));
                    }
                }
            }
        }
        slot_start.push(pairs.len());
        let bubble_start = pairs.len();
        if coupled {
            for b in 0..self.n_bubbles {
                let r = self.n_free + b;
                pairs.push((r, r));
            }
        }
        let pattern = SparsePattern::new(n, n, &pairs)?;
        let matrix = pattern.matrix(&vec![0.0; pairs.len()])?;
        let slots = pattern.slots();
        Ok(Layout {
            connectivity: mesh.connectivity(),
            coupled,
            slot_start,
            bubble_slots: slots[bubble_start..].to_vec(),
            slots: slots[..bubble_start].to_vec(),
            matrix,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::domain::Domain;
    use crate::fem::measures;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::physics::geometry::{Configuration, HexCell};

    const PHI: f64 = 0.32;

    fn hex(h: f64) -> Mesh {
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None).unwrap()
    }

    /// Run `steps` steps of order `order` (1 or 2) with step `dt`, the mesh dilated by
    /// `1 + growth·t` about the origin; return the total gas at every step and the final π.
    fn run(order: usize, dt: f64, steps: usize, growth: f64) -> (Vec<f64>, Vec<f64>) {
        let base = hex(0.25);
        let moved = |t: f64| {
            let mut m = base.clone();
            for p in &mut m.nodes {
                // A non-uniform motion: the conservation must not depend on it.
                let s = 1.0 + growth * t * (1.0 + 0.1 * p[1]);
                *p = [p[0] * s, p[1] * s];
            }
            m
        };
        let mut mesh = moved(0.0);
        let mut c: Vec<f64> = mesh.nodes.iter().map(|p| PHI * (0.5 + 0.3 * p[0].sin())).collect();
        let nb = mesh.bubbles.len();
        let gas = |m: &Mesh, pi: &[f64]| -> Vec<f64> {
            (0..nb)
                .map(|b| m.bubbles[b].weight * measures::bubble_area(m, b) * pi[b])
                .collect()
        };
        let mut pi = vec![1.0; nb];
        let mut g = gas(&mesh, &pi);
        let total = |m: &Mesh, c: &[f64], g: &[f64]| measures::integrate_p2(m, c) + g.iter().sum::<f64>();
        let mut totals = vec![total(&mesh, &c, &g)];
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None; // (M c, G) one level back
        let mut sys = DiffusionSystem::new(&mesh);
        for k in 0..steps {
            let mc = mass_action(&mesh, &c);
            let new_mesh = moved((k + 1) as f64 * dt);
            let areas: Vec<f64> = (0..nb).map(|b| measures::bubble_area(&new_mesh, b)).collect();
            let (a0, hist_f, hist_g) = match (&prev, order) {
                (Some((mc1, g1)), 2) => {
                    let (a0, a1, a2) = (1.5, -2.0, 0.5);
                    let hf: Vec<f64> = mc.iter().zip(mc1).map(|(x, y)| a1 * x + a2 * y).collect();
                    let hg: Vec<f64> = g.iter().zip(g1).map(|(x, y)| a1 * x + a2 * y).collect();
                    (a0, hf, hg)
                }
                _ => (1.0, mc.iter().map(|x| -x).collect(), g.iter().map(|x| -x).collect()),
            };
            let res = sys
                .step(
                    &new_mesh,
                    &DiffusionStep {
                        a0,
                        dt,
                        diffusivity: 1.0,
                        history_fluid: &hist_f,
                        history_gas: &hist_g,
                        arcs: ArcCondition::Coupled { phi: PHI, areas },
                        forcing: DiffusionForcing::default(),
                    },
                )
                .unwrap();
            prev = Some((mc, g.clone()));
            mesh = new_mesh;
            c = res.concentration;
            pi = res.absolute_pressure;
            g = gas(&mesh, &pi);
            totals.push(total(&mesh, &c, &g));
        }
        (totals, pi)
    }

    #[test]
    fn total_gas_is_conserved_to_round_off_on_a_moving_mesh() {
        for order in [1, 2] {
            let (totals, pi) = run(order, 0.05, 20, 0.5);
            let t0 = totals[0];
            for t in &totals {
                assert!((t - t0).abs() < 1e-13 * t0, "order {order}: {t} vs {t0}");
            }
            // Gas left the bubbles (the fluid started under-saturated), and Henry's law holds.
            assert!(pi.iter().all(|&p| p < 1.0 && p > 0.0), "{pi:?}");
        }
    }

    #[test]
    fn backward_euler_and_bdf2_converge_at_orders_one_and_two() {
        let reference = run(2, 0.4 / 128.0, 128, 0.0).1[0];
        for (order, expect) in [(1, 0.9), (2, 1.8)] {
            let errs: Vec<f64> = [8, 16, 32]
                .iter()
                .map(|&n| (run(order, 0.4 / n as f64, n, 0.0).1[0] - reference).abs())
                .collect();
            let p = (errs[1] / errs[2]).log2();
            assert!(
                p > expect && p < expect + 0.5,
                "order {order}: errors {errs:?}, observed {p}"
            );
        }
    }

    #[test]
    fn a_system_reused_across_steps_meshes_and_arc_conditions_gives_a_fresh_systems_answer() {
        let (a, b) = (hex(0.25), hex(0.3));
        let run = |sys: &mut DiffusionSystem, mesh: &Mesh, coupled: bool| {
            let c: Vec<f64> = mesh.nodes.iter().map(|p| PHI * (0.5 + 0.3 * p[0].sin())).collect();
            let hist: Vec<f64> = mass_action(mesh, &c).iter().map(|v| -v).collect();
            let areas: Vec<f64> = (0..2).map(|k| measures::bubble_area(mesh, k)).collect();
            let hist_g: Vec<f64> = (0..2).map(|k| -mesh.bubbles[k].weight * areas[k]).collect();
            let arcs = if coupled {
                ArcCondition::Coupled { phi: PHI, areas }
            } else {
                ArcCondition::Prescribed(vec![0.3, 0.2])
            };
            let step = DiffusionStep {
                a0: 1.0,
                dt: 0.05,
                diffusivity: 1.0,
                history_fluid: &hist,
                history_gas: &hist_g,
                arcs,
                forcing: DiffusionForcing::default(),
            };
            let r = sys.step(mesh, &step).unwrap();
            (r.concentration, r.absolute_pressure, r.transfer)
        };
        let mut sys = DiffusionSystem::new(&a);
        for (mesh, coupled) in [(&a, true), (&a, true), (&a, false), (&b, true), (&b, false), (&a, true)] {
            let fresh = run(&mut DiffusionSystem::new(mesh), mesh, coupled);
            assert_eq!(run(&mut sys, mesh, coupled), fresh, "coupled {coupled}");
        }
        assert_eq!(sys.n_unknowns(), DiffusionSystem::new(&a).n_unknowns());
    }

    mod torus {
        use super::*;
        use crate::fem::jet::Jet;
        use crate::fem::mesher::MeshOptions;
        use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
        use crate::geom::lattice::Lattice;
        use std::f64::consts::PI;

        fn skewed() -> Lattice {
            Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap()
        }

        fn two_bubbles(h: f64) -> PeriodicMesh {
            let bubbles = [
                PeriodicBubble {
                    centre: [0.25, 0.3],
                    radius: 0.15,
                },
                PeriodicBubble {
                    centre: [0.95, 0.75],
                    radius: 0.12,
                },
            ];
            mesh_torus(&skewed(), &bubbles, &MeshOptions::with_h(h), None).unwrap()
        }

        /// `∫ c` over the fluid (quadrature on the unwrapped elements, independent of
        /// [`mass_action`]).
        fn integral(mesh: &PeriodicMesh, c: &[f64]) -> f64 {
            let rv = ReferenceValues::new(&quadrature::triangle(4));
            let mut total = 0.0;
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let x = mesh.element_nodes(t);
                for q in 0..rv.len() {
                    let (_, dx) = rv.point(&x, q);
                    total += dx * (0..6).map(|k| rv.p2[q][k] * c[tri[k]]).sum::<f64>();
                }
            }
            total
        }

        /// The mesh moved by `x ↦ F x + d(x)`, F = I + t A and d periodic (of size t), the
        /// lattice carried along: the cell deforms, the connectivity is kept.
        fn deformed(base: &PeriodicMesh, t: f64) -> PeriodicMesh {
            let f = [[1.0 + 0.4 * t, 0.25 * t], [-0.1 * t, 1.0 + 0.3 * t]];
            let l = &base.lattice;
            let c = l.cross();
            let k = [[l.l2[1] / c, -l.l2[0] / c], [-l.l1[1] / c, l.l1[0] / c]];
            let map = |p: Point| {
                let (a, b) = (
                    2.0 * PI * (k[0][0] * p[0] + k[0][1] * p[1]),
                    2.0 * PI * (k[1][0] * p[0] + k[1][1] * p[1]),
                );
                let d = [0.02 * t * (a + b).sin(), 0.015 * t * (a - 2.0 * b).cos()];
                [
                    f[0][0] * p[0] + f[0][1] * p[1] + d[0],
                    f[1][0] * p[0] + f[1][1] * p[1] + d[1],
                ]
            };
            let lin = |v: Point| [f[0][0] * v[0] + f[0][1] * v[1], f[1][0] * v[0] + f[1][1] * v[1]];
            let mut m = base.clone();
            m.lattice = Lattice::new(lin(l.l1), lin(l.l2)).unwrap();
            for p in &mut m.nodes {
                *p = map(*p);
            }
            for b in &mut m.bubbles {
                b.centre = map(b.centre);
            }
            m
        }

        struct Run {
            totals: Vec<f64>,
            pi: Vec<f64>,
            steps_reused: bool,
        }

        /// BDF2 (BDF1 first step) with Henry's law, `steps` steps of `dt`, the mesh at time
        /// t given by `mesh_at`, starting from c = Φ (0.5 + 0.3 sin 2πx) and π = `pi0`.
        fn run(mesh_at: &dyn Fn(f64) -> PeriodicMesh, dt: f64, steps: usize, pi0: &[f64], c0: f64) -> Run {
            let mut mesh = mesh_at(0.0);
            let nb = mesh.bubbles.len();
            let mut c: Vec<f64> = mesh
                .nodes
                .iter()
                .map(|p| PHI * (c0 + 0.3 * (2.0 * PI * p[0]).sin()))
                .collect();
            let gas =
                |m: &PeriodicMesh, pi: &[f64]| -> Vec<f64> { (0..nb).map(|b| m.bubble_area(b) * pi[b]).collect() };
            let mut pi = pi0.to_vec();
            let mut g = gas(&mesh, &pi);
            let total = |m: &PeriodicMesh, c: &[f64], g: &[f64]| integral(m, c) + g.iter().sum::<f64>();
            let mut totals = vec![total(&mesh, &c, &g)];
            let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
            let mut sys = DiffusionSystem::new(&mesh);
            let unknowns = sys.n_unknowns();
            for k in 0..steps {
                let mc = mass_action(&mesh, &c);
                let new_mesh = mesh_at((k + 1) as f64 * dt);
                let areas: Vec<f64> = (0..nb).map(|b| new_mesh.bubble_area(b)).collect();
                let (a0, hist_f, hist_g) = match &prev {
                    Some((mc1, g1)) => {
                        let hf: Vec<f64> = mc.iter().zip(mc1).map(|(x, y)| -2.0 * x + 0.5 * y).collect();
                        let hg: Vec<f64> = g.iter().zip(g1).map(|(x, y)| -2.0 * x + 0.5 * y).collect();
                        (1.5, hf, hg)
                    }
                    None => (1.0, mc.iter().map(|x| -x).collect(), g.iter().map(|x| -x).collect()),
                };
                let res = sys
                    .step(
                        &new_mesh,
                        &DiffusionStep {
                            a0,
                            dt,
                            diffusivity: 1.0,
                            history_fluid: &hist_f,
                            history_gas: &hist_g,
                            arcs: ArcCondition::Coupled { phi: PHI, areas },
                            forcing: DiffusionForcing::default(),
                        },
                    )
                    .unwrap();
                prev = Some((mc, g.clone()));
                mesh = new_mesh;
                c = res.concentration;
                pi = res.absolute_pressure;
                g = gas(&mesh, &pi);
                totals.push(total(&mesh, &c, &g));
            }
            Run {
                totals,
                pi,
                steps_reused: sys.solver.as_ref().is_some_and(|s| s.symbolic_factorizations() == 1)
                    && sys.n_unknowns() == unknowns,
            }
        }

        #[test]
        fn total_gas_is_conserved_to_round_off_on_a_deforming_torus() {
            let base = two_bubbles(0.1);
            let r = run(&|t| deformed(&base, t), 0.05, 12, &[1.0, 1.0], 0.5);
            let t0 = r.totals[0];
            let worst = r.totals.iter().map(|t| (t - t0).abs() / t0).fold(0.0, f64::max);
            eprintln!(
                "torus, BDF2 on a deforming cell: totals {:?}, worst relative change {worst:e}, π {:?}",
                r.totals, r.pi
            );
            assert!(worst < 1e-13, "{worst:e}");
            // The cell grew (so the test moved the mesh), the symbolic factorisation was kept.
            let grown = deformed(&base, 0.6);
            assert!(grown.lattice.area() > 1.3 * base.lattice.area());
            assert!(r.steps_reused);
            // Gas left the bubbles into the under-saturated fluid.
            assert!(r.pi.iter().all(|&p| p < 1.0 && p > 0.0), "{:?}", r.pi);
        }

        #[test]
        fn two_bubbles_at_different_pressures_relax_to_one_common_pressure() {
            let mesh = two_bubbles(0.1);
            let pi0 = [1.3, 0.7];
            let r = run(&|_| mesh.clone(), 0.1, 100, &pi0, 1.0);
            let t0 = r.totals[0];
            let worst = r.totals.iter().map(|t| (t - t0).abs() / t0).fold(0.0, f64::max);
            // At equilibrium c = Φπ everywhere: ∫c + Σ a_i π = π (Φ|Ω| + Σ a_i).
            let capacity = PHI * mesh.fluid_area() + mesh.bubble_area(0) + mesh.bubble_area(1);
            let common = t0 / capacity;
            let spread = (r.pi[0] - r.pi[1]).abs();
            let off = r.pi.iter().map(|p| (p - common).abs() / common).fold(0.0, f64::max);
            eprintln!(
                "relaxation: π {:?}, expected {common}, spread {spread:e}, off {off:e}, conservation {worst:e}",
                r.pi
            );
            // 100 steps: the round-off of each step's sums adds up, a few ulp a step in one
            // direction (5e-14 and 1.5e-13 measured on two meshes of this foam); a
            // conservation error of the scheme would be of the size of the step's change.
            assert!(worst < 1e-12, "{worst:e}");
            assert!(spread < 1e-8 && off < 1e-8, "{:?} vs {common}", r.pi);
        }

        /// The exact steady solution: `V` on the bubble, a bump of support ρ < R0 around it.
        struct Bump {
            lattice: Lattice,
            centre: Point,
            r: f64,
            r0: f64,
            value: f64,
        }

        impl Bump {
            fn jet(&self, p: Point) -> Jet {
                let (d, _) = self
                    .lattice
                    .nearest_image([p[0] - self.centre[0], p[1] - self.centre[1]]);
                let (x, y) = Jet::variables(p);
                let (dx, dy) = (x - (p[0] - d[0]), y - (p[1] - d[1]));
                let rho2 = dx * dx + dy * dy;
                if rho2.v >= self.r0 * self.r0 {
                    return Jet::constant(self.value);
                }
                let s = (rho2 * -1.0 + self.r0 * self.r0) * (1.0 / (self.r0 * self.r0));
                let l = &self.lattice;
                let c = l.cross();
                let k = [[l.l2[1] / c, -l.l2[0] / c], [-l.l1[1] / c, l.l1[0] / c]];
                let a = (x * k[0][0] + y * k[0][1]) * (2.0 * PI);
                let b = (x * k[1][0] + y * k[1][1]) * (2.0 * PI);
                let wave = a.sin() * b.cos() * 0.5 + 1.0;
                (rho2 - self.r * self.r) * s * s * s * wave * 4.0 + self.value
            }
        }

        /// L² and H¹-seminorm errors of the steady solve at h.
        fn steady(h: f64) -> (f64, f64) {
            let lattice = skewed();
            let bump = Bump {
                lattice,
                centre: [0.6, 0.45],
                r: 0.2,
                r0: 0.49,
                value: 0.7,
            };
            let mesh = mesh_torus(
                &lattice,
                &[PeriodicBubble {
                    centre: bump.centre,
                    radius: bump.r,
                }],
                &MeshOptions::with_h(h),
                None,
            )
            .unwrap();
            let src = |p: Point| -bump.jet(p).laplacian();
            let zeros = vec![0.0; mesh.n_nodes()];
            let res = DiffusionSystem::new(&mesh)
                .step(
                    &mesh,
                    &DiffusionStep {
                        a0: 0.0,
                        dt: 1.0,
                        diffusivity: 1.0,
                        history_fluid: &zeros,
                        history_gas: &[0.0],
                        arcs: ArcCondition::Prescribed(vec![bump.value]),
                        forcing: DiffusionForcing {
                            source: Some(&src),
                            flux: None,
                        },
                    },
                )
                .unwrap();
            let rv = ReferenceValues::new(&quadrature::triangle(6));
            let (mut e0, mut e1) = (0.0, 0.0);
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let x = mesh.element_nodes(t);
                for q in 0..rv.len() {
                    let (m, dx) = rv.point(&x, q);
                    let exact = bump.jet(m.x);
                    let ch: f64 = (0..6).map(|k| rv.p2[q][k] * res.concentration[tri[k]]).sum();
                    e0 += dx * (ch - exact.v).powi(2);
                    for a in 0..2 {
                        let g: f64 = (0..6).map(|k| m.grad[k][a] * res.concentration[tri[k]]).sum();
                        e1 += dx * (g - exact.g[a]).powi(2);
                    }
                }
            }
            (e0.sqrt(), e1.sqrt())
        }

        #[test]
        fn a_manufactured_steady_solution_around_a_bubble_converges_at_p2_rates() {
            let e: Vec<(f64, f64)> = [0.06, 0.03, 0.015].iter().map(|&h| steady(h)).collect();
            let order = |a: f64, b: f64| (a / b).log2();
            let o0: Vec<f64> = e.windows(2).map(|w| order(w[0].0, w[1].0)).collect();
            let o1: Vec<f64> = e.windows(2).map(|w| order(w[0].1, w[1].1)).collect();
            eprintln!("torus steady diffusion: errors (L2, H1) {e:?}, orders L2 {o0:?}, H1 {o1:?}");
            assert!(o0.iter().all(|&o| o > 2.7), "{o0:?}");
            assert!(o1.iter().all(|&o| o > 1.8), "{o1:?}");
        }
    }

    #[test]
    fn mismatched_input_is_an_error() {
        let mesh = hex(0.5);
        let mut sys = DiffusionSystem::new(&mesh);
        let zeros = vec![0.0; mesh.n_nodes()];
        let step = DiffusionStep {
            a0: 1.0,
            dt: 0.1,
            diffusivity: 1.0,
            history_fluid: &zeros,
            history_gas: &[0.0, 0.0],
            arcs: ArcCondition::Coupled {
                phi: PHI,
                areas: vec![1.0],
            },
            forcing: DiffusionForcing::default(),
        };
        assert!(
            sys.step(&mesh, &step)
                .unwrap_err()
                .to_string()
                .contains("1 bubble areas")
        );
        let step = DiffusionStep {
            history_fluid: &zeros[1..],
            ..step
        };
        assert!(sys.step(&mesh, &step).unwrap_err().to_string().contains("history"));
    }
}
