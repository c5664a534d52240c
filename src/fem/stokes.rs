//! Taylor–Hood (P2–P1) Stokes flow of the Oldroyd-B fluid for a given polymer stress,
//! eqs (11), (12), (16), with the global expansion rate as one extra unknown (docs/model.md §5).
//!
//! # The weak form
//!
//! With σ = −De P I + 2(1−β)E(u) + β(A − I), testing (12) with v and integrating by
//! parts over the fluid Ω gives
//!
//! ```text
//! ∫ 2(1−β) E(u):E(v) − ∫ De P ∇·v  =  −∫ β(A−I):∇v + ∫_∂Ω (σn)·v ds,     ∫ q ∇·u = 0,
//! ```
//!
//! and the boundary term is where the conditions enter:
//!
//! * on bubble i (eq 16): σn = −(De P_g,i − κ/Γ) n, with n out of the fluid; the
//!   curvature term is integrated by parts along the arc, `∫ κ n·v ds = −∫ t·∂_s v ds`
//!   plus end-point terms that vanish for every test function tangent to the mirrors;
//! * on a mirror, no tangential traction, and the normal traction does no work on
//!   `u′` (its normal component vanishes);
//! * the test function `x` (the expansion mode) does work against the normal traction
//!   on the mirror lines that do not pass through the origin. The condition there is
//!   the one of docs/model.md §5.1: the total normal force across the mirror, gas included, is
//!   zero. On the line O2A that force is the fluid's on AB plus the gas's on the
//!   segment B–O2 inside bubble 2, so the ε equation gains `offset·De P_g2·|BO2|`.
//!   (The surface tension pulling across the mirror at B is the end-point term of the
//!   curvature integral for `v = x`, which is why it is dropped together with it.)
//!
//! Tested with `v = x`, the ε equation is exactly the trace identity of docs/model.md §5.3,
//! `−2De∫P + β∫tr(A−I) = 2De Σ_i w_i a_i P_g,i − (1/Γ) Σ_i C_i`; tested with `v = u`
//! it is eq (22). Both are computed by [`StokesSolution`] checks.
//!
//! # The linear algebra
//!
//! The pressure unknown is `De·P`, so the matrix is the symmetric saddle point
//! `[K Bᵀ; B 0]` of a fluid of viscosity 1 − β, in the reduced velocity unknowns of
//! [`VelocityDofs`]. The expansion mode couples to every velocity node, so rather than
//! a dense row it is eliminated by bordering: with `M z₁ = f` and `M z₂ = k` (one
//! factorisation, two right-hand sides), `ε = (f_ε − kᵀz₁)/(k_εε − kᵀz₂)` and the rest
//! is `z₁ − ε z₂`. The symbolic factorisation is kept for as long as the mesh
//! connectivity is unchanged ([`StokesSystem`] is built once per mesh).

use super::basis::{ReferenceValues, edge_point};
use super::dofs::VelocityDofs;
use super::domain::{Point, SideKind};
use super::linsolve::{RefineOptions, SolveError, SymmetricIndefiniteSolver};
use super::mesh::{Connectivity, Mesh};
use super::quadrature::{self, Rule};
use super::sparse::SparsePattern;
use faer::sparse::SparseColMat;
use faer::sparse::linalg::SupernodalThreshold;
use rayon::prelude::*;

/// The material parameters the momentum balance needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StokesParams {
    /// Deborah number De (multiplies pressures, eq 12).
    pub de: f64,
    /// Polymer fraction of the zero-shear viscosity β (solvent viscosity 1 − β).
    pub beta: f64,
    /// 1/Γ (0 for Γ = ∞).
    pub inv_capillary: f64,
}

/// Manufactured data replacing the physical boundary conditions (for verification).
#[derive(Clone, Copy, Default)]
pub struct Forcing<'a> {
    /// Body force f added to the momentum balance, `∫ f·v`.
    pub body: Option<&'a (dyn Fn(Point) -> [f64; 2] + Sync)>,
    /// Prescribed divergence g: `∇·u = g`.
    pub divergence: Option<&'a (dyn Fn(Point) -> f64 + Sync)>,
    /// Traction σn on each side, `(side, x, n) ↦ σn`. When given it replaces the
    /// physical traction on every side, mirrors included (the test functions pick out
    /// the components that do work), and the gas term of the ε equation is dropped.
    pub traction: Option<&'a (dyn Fn(usize, Point, Point) -> [f64; 2] + Sync)>,
}

/// What the Stokes problem is given at one instant.
#[derive(Clone, Copy)]
pub struct StokesInput<'a> {
    /// Gas pressure P_g of each bubble.
    pub gas_pressure: &'a [f64],
    /// Polymer stress β(A − I) as (xx, xy, yy) at each quadrature point of each element,
    /// element-major, with the rule of [`StokesSystem::stress_rule`]; `None` for A = I.
    pub polymer_stress: Option<&'a [[f64; 3]]>,
    /// Manufactured data, for verification only.
    pub forcing: Forcing<'a>,
}

/// The solved flow.
#[derive(Debug, Clone, PartialEq)]
pub struct StokesSolution {
    /// Velocity at every node.
    pub velocity: Vec<[f64; 2]>,
    /// Pressure P at every vertex.
    pub pressure: Vec<f64>,
    /// Expansion rate ε = L̇/L (0 when the domain has no expansion mode).
    pub expansion_rate: f64,
    /// Relative residual of the linear solve.
    pub residual: f64,
    /// Where the time went.
    pub timings: PhaseTimes,
}

/// Wall-clock seconds spent in each phase of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PhaseTimes {
    /// Element loop and sparse matrix (pattern analysis included when it was rebuilt).
    pub assembly: f64,
    /// Factorisation (symbolic included when it was redone).
    pub factor: f64,
    /// Triangular solves and iterative refinement.
    pub solve: f64,
}

/// Errors of the Stokes solve.
#[derive(Debug, thiserror::Error)]
pub enum StokesError {
    /// Bad input.
    #[error("stokes: {0}")]
    Input(String),
    /// An element with non-positive Jacobian.
    #[error("stokes: element {element} is inverted (smallest det J = {det:e})")]
    Inverted {
        /// The element.
        element: usize,
        /// Its smallest Jacobian determinant.
        det: f64,
    },
    /// The linear solver failed.
    #[error("stokes: {0}")]
    Solve(#[from] SolveError),
    /// The bordered expansion equation is singular.
    #[error("stokes: the expansion equation is singular (Schur complement {0:e})")]
    SingularExpansion(f64),
}

/// The Stokes operator on one mesh: unknown numbering, sparsity pattern and the
/// symbolic factorisation, kept while the connectivity is unchanged.
///
/// Everything a solve needs besides the numbers is built on the first solve and kept
/// (`Layout`): each element's reduced unknowns, the CSC structure of the matrix and,
/// for every entry an element adds, its position in the CSC value array (the scatter
/// map of [`SparsePattern::slots`]). A solve then computes the element matrices into a
/// reused buffer and adds them straight into the kept matrix: no triplet list, no sort,
/// no allocation per element. The sums are taken in the same order as a triplet
/// assembly would, so the matrix is the same to the bit.
pub struct StokesSystem {
    /// Velocity unknowns.
    pub dofs: VelocityDofs,
    n_p: usize,
    rule: Rule<2>,
    reference: ReferenceValues,
    edge_rule: Rule<1>,
    layout: Option<Layout>,
    locals: Vec<Local>,
    solver: Option<SymmetricIndefiniteSolver>,
    factorization: SupernodalThreshold,
    /// Numeric factorisations and solves that reused the last one, so far.
    factorizations: usize,
    reused: usize,
    /// The border of the bordered system at the last factorisation (with the expansion
    /// unknown): with the factor, the preconditioner of [`Factor::Reuse`] solves.
    border: Option<Border>,
    /// Whether the last solve factorised (so that [`Border`] is that of the kept matrix).
    last_factorised: bool,
}

/// The expansion border of the matrix at the last factorisation F: `k_ε`, `z = K⁻¹ k_ε`
/// and the Schur complement `s = k_εε − k_εᵀ z`. The block factorisation
///
/// ```text
/// P = [F  k_ε; k_εᵀ  k_εε],   P⁻¹ (r, ρ) = (y − δ z, δ),   y = F⁻¹ r,  δ = (ρ − k_εᵀ y)/s,
/// ```
///
/// preconditions refinement of the whole bordered system of a moved mesh, one
/// right-hand side per step (the Schur route of a fresh solve needs two: the load and `k_ε`).
struct Border {
    k_eps: Vec<f64>,
    z: Vec<f64>,
    schur: f64,
}

/// Whether a solve factorises its matrix or first tries the factor of the last solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factor {
    /// Factorise the new matrix.
    Fresh,
    /// Solve with the last factorisation as the preconditioner of iterative refinement
    /// against the new matrix (same mesh connectivity, nodes moved a little: the stages of a
    /// time step); factorise afresh if that does not reach [`REUSE_REFINE`]'s `accept`.
    /// With the expansion unknown the whole bordered system is refined, one right-hand
    /// side per step (preconditioned by the last factor's block factorisation of the border).
    Reuse,
}

/// Refinement with a factor of an earlier matrix ([`Factor::Reuse`]): converged at a relative
/// residual of 1e-10, given up (and the matrix factorised) if 8 steps leave it above 1e-9
/// or a step gains less than a factor of 2. A fresh factor reaches 1e-13 in one or two steps.
pub const REUSE_REFINE: RefineOptions = RefineOptions {
    tol: 1e-10,
    max_steps: 8,
    accept: 1e-9,
};

/// Local matrices of one element: velocity block in Cartesian slots (2k + a), coupling
/// block, right-hand sides, and the smallest det J met (≤ 0: inverted).
#[derive(Clone, Copy)]
pub(crate) struct Local {
    pub(crate) k: [[f64; 12]; 12],
    pub(crate) b: [[f64; 12]; 3],
    pub(crate) f: [f64; 12],
    pub(crate) g: [f64; 3],
    pub(crate) min_det: f64,
}

impl Local {
    pub(crate) const ZERO: Self = Self {
        k: [[0.0; 12]; 12],
        b: [[0.0; 12]; 3],
        f: [0.0; 12],
        g: [0.0; 3],
        min_det: f64::INFINITY,
    };
}

/// The reduced velocity unknowns of one element: `len` entries of (node slot k of the
/// element, direction, global index).
#[derive(Clone, Copy)]
struct ElementDofs {
    len: usize,
    slot: [usize; 12],
    dir: [[f64; 2]; 12],
    global: [usize; 12],
}

/// What depends only on the connectivity of the mesh (see [`StokesSystem`]).
struct Layout {
    /// The connectivity the layout was built for (to detect a different mesh).
    connectivity: Connectivity,
    elements: Vec<ElementDofs>,
    /// Entries of element t are `slots[slot_start[t]..slot_start[t + 1]]`, in the order
    /// the assembly loop adds them.
    slot_start: Vec<usize>,
    slots: Vec<usize>,
    /// Boundary nodes with the sides they lie on, in node order.
    boundary_nodes: Vec<(usize, Vec<usize>)>,
    /// The matrix, refilled in place every solve.
    matrix: SparseColMat<usize, f64>,
    rhs: Vec<f64>,
    k_eps: Vec<f64>,
    /// `k_εε` of the last assembly (the corner of the bordered expansion system).
    k_ee: f64,
}

impl Layout {
    fn new(mesh: &Mesh, dofs: &VelocityDofs) -> Result<Self, StokesError> {
        let nu = dofs.n;
        let n = nu + mesh.n_vertices;
        let mut elements = Vec::with_capacity(mesh.triangles.len());
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        let mut slot_start = Vec::with_capacity(mesh.triangles.len() + 1);
        for tri in &mesh.triangles {
            slot_start.push(pairs.len());
            let mut e = ElementDofs {
                len: 0,
                slot: [0; 12],
                dir: [[0.0; 2]; 12],
                global: [0; 12],
            };
            for (k, &node) in tri.iter().enumerate() {
                for &(g, d) in &dofs.node_dofs[node] {
                    if e.len == 12 {
                        return Err(StokesError::Input(format!(
                            "node {node} has more than two velocity unknowns"
                        )));
                    }
                    e.slot[e.len] = k;
                    e.dir[e.len] = d;
                    e.global[e.len] = g;
                    e.len += 1;
                }
            }
            // The order of `assemble` below.
            for a in 0..e.len {
                let gk = e.global[a];
                for b in 0..e.len {
                    pairs.push((gk, e.global[b]));
                }
                for &p in &tri[..3] {
                    pairs.push((nu + p, gk));
                    pairs.push((gk, nu + p));
                }
            }
            // Keep the pressure diagonal in the pattern (the regularisation lives there).
            for &p in &tri[..3] {
                pairs.push((nu + p, nu + p));
            }
            elements.push(e);
        }
        slot_start.push(pairs.len());
        let pattern = SparsePattern::new(n, n, &pairs)?;
        let matrix = pattern.matrix(&vec![0.0; pairs.len()])?;
        let boundary_nodes = mesh
            .node_sides()
            .into_iter()
            .enumerate()
            .filter(|(_, s)| !s.is_empty())
            .collect();
        Ok(Self {
            connectivity: Connectivity::of(mesh),
            elements,
            slot_start,
            slots: pattern.slots().to_vec(),
            boundary_nodes,
            matrix,
            rhs: vec![0.0; n],
            k_eps: vec![0.0; n],
            k_ee: 0.0,
        })
    }

    /// Add the element matrices `locals` into the kept matrix through the scatter map, and
    /// the element parts of the right-hand sides into `rhs` and `k_eps` (the expansion
    /// column `K x`, `B x`); returns `k_εε = xᵀKx` and the element part of `f_ε = xᵀf`.
    fn assemble(&mut self, mesh: &Mesh, locals: &[Local], nu: usize) -> (f64, f64) {
        let val = self.matrix.val_mut();
        val.fill(0.0);
        self.rhs.fill(0.0);
        self.k_eps.fill(0.0);
        let (rhs, k_eps) = (&mut self.rhs, &mut self.k_eps);
        let mut k_ee = 0.0;
        let mut f_eps = 0.0;
        for (t, loc) in locals.iter().enumerate() {
            let tri = &mesh.triangles[t];
            let e = &self.elements[t];
            let mut slots = self.slots[self.slot_start[t]..self.slot_start[t + 1]].iter();
            let mut add = |v: f64| {
                if let Some(&s) = slots.next() {
                    val[s] += v;
                }
            };
            // x at the element's nodes, in slots.
            let xs: [f64; 12] = std::array::from_fn(|s| mesh.nodes[tri[s / 2]][s % 2]);
            let kx: [f64; 12] = std::array::from_fn(|r| (0..12).map(|s| loc.k[r][s] * xs[s]).sum());
            let proj = |v: &[f64; 12], k: usize, d: [f64; 2]| v[2 * k] * d[0] + v[2 * k + 1] * d[1];
            for a in 0..e.len {
                let (k, dk, gk) = (e.slot[a], e.dir[a], e.global[a]);
                for b in 0..e.len {
                    let (l, dl) = (e.slot[b], e.dir[b]);
                    let v = dk[0] * (loc.k[2 * k][2 * l] * dl[0] + loc.k[2 * k][2 * l + 1] * dl[1])
                        + dk[1] * (loc.k[2 * k + 1][2 * l] * dl[0] + loc.k[2 * k + 1][2 * l + 1] * dl[1]);
                    add(v);
                }
                for i in 0..3 {
                    let v = loc.b[i][2 * k] * dk[0] + loc.b[i][2 * k + 1] * dk[1];
                    add(v);
                    add(v);
                }
                rhs[gk] += proj(&loc.f, k, dk);
                k_eps[gk] += proj(&kx, k, dk);
            }
            for i in 0..3 {
                rhs[nu + tri[i]] += loc.g[i];
                k_eps[nu + tri[i]] += (0..12).map(|s| loc.b[i][s] * xs[s]).sum::<f64>();
                add(0.0);
            }
            k_ee += (0..12).map(|s| xs[s] * kx[s]).sum::<f64>();
            f_eps += (0..12).map(|s| xs[s] * loc.f[s]).sum::<f64>();
        }
        (k_ee, f_eps)
    }

    /// Whether `mesh` has the connectivity this layout was built for.
    fn fits(&self, mesh: &Mesh) -> bool {
        self.connectivity.matches(mesh)
    }
}

impl StokesSystem {
    /// Gauss–Legendre points per boundary edge for the traction integrals.
    pub const EDGE_POINTS: usize = 4;

    /// Set up the unknowns of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        Self::with_factorization(mesh, SupernodalThreshold::AUTO)
    }

    /// As [`StokesSystem::new`], with faer's choice between its simplicial and supernodal
    /// LDLᵀ set by `threshold` (`AUTO`, faer's flop-count rule, is what the models use:
    /// simplicial at h = 0.08, supernodal at h = 0.04 on the hex cell; docs/benchmarks.md).
    pub fn with_factorization(mesh: &Mesh, threshold: SupernodalThreshold) -> Self {
        let rule = Self::stress_rule();
        Self {
            dofs: VelocityDofs::new(mesh),
            n_p: mesh.n_vertices,
            reference: ReferenceValues::new(&rule),
            rule,
            edge_rule: quadrature::interval(Self::EDGE_POINTS),
            layout: None,
            locals: Vec::new(),
            solver: None,
            factorization: threshold,
            factorizations: 0,
            reused: 0,
            border: None,
            last_factorised: false,
        }
    }

    /// The quadrature rule at whose points the polymer stress is sampled (degree 4).
    pub fn stress_rule() -> Rule<2> {
        quadrature::triangle(4)
    }

    /// Number of unknowns of the sparse system (reduced velocity plus pressure).
    pub fn n_unknowns(&self) -> usize {
        self.dofs.n + self.n_p
    }

    /// Stored entries of the matrix and of its LDLᵀ factor (after a first solve).
    pub fn sizes(&self) -> Option<(usize, usize)> {
        let nnz = self.layout.as_ref()?.matrix.val().len();
        Some((nnz, self.solver.as_ref()?.factor_nnz()))
    }

    /// Assemble and solve (a fresh factorisation).
    pub fn solve(
        &mut self,
        mesh: &Mesh,
        params: &StokesParams,
        input: &StokesInput,
    ) -> Result<StokesSolution, StokesError> {
        self.solve_with(mesh, params, input, Factor::Fresh)
    }

    /// Numeric factorisations so far, and solves that reused an earlier one.
    pub fn factor_counts(&self) -> (usize, usize) {
        (self.factorizations, self.reused)
    }

    /// The flow driven by a unit gas pressure on each bubble in turn, with no polymer
    /// stress, surface tension or forcing: the columns `∂(u, ε)/∂P_g,j` of the (linear)
    /// response of the Stokes solution to the gas pressures, which a linearly implicit
    /// time step needs (docs/hex.md, "The bubbles' pressure–volume coupling"). The loads
    /// are assembled on `mesh` and solved with the matrix and factorisation of the last
    /// solve, which must have been a fresh factorisation of this geometry
    /// ([`Factor::Fresh`]); the pressures of the solutions are not needed and left empty.
    pub fn pressure_responses(
        &mut self,
        mesh: &Mesh,
        params: &StokesParams,
    ) -> Result<Vec<StokesSolution>, StokesError> {
        let nb = mesh.bubbles.len();
        let nu = self.dofs.n;
        let n = nu + self.n_p;
        let (Some(layout), Some(solver)) = (self.layout.as_ref(), self.solver.as_ref()) else {
            return Err(StokesError::Input(
                "pressure responses need a solve of this mesh first".into(),
            ));
        };
        if !layout.fits(mesh) || !solver.is_factored() {
            return Err(StokesError::Input(
                "pressure responses need a solve of this mesh first".into(),
            ));
        }
        let unit = StokesParams {
            inv_capillary: 0.0,
            ..*params
        };
        let mut loads = Vec::with_capacity(nb);
        for j in 0..nb {
            let pressure: Vec<f64> = (0..nb).map(|k| if k == j { 1.0 } else { 0.0 }).collect();
            let input = StokesInput {
                gas_pressure: &pressure,
                polymer_stress: None,
                forcing: Forcing::default(),
            };
            let mut rhs = vec![0.0; n];
            let mut f_eps = 0.0;
            boundary_loads(
                &self.dofs,
                &self.edge_rule,
                mesh,
                &unit,
                &input,
                &layout.boundary_nodes,
                &mut rhs,
                &mut f_eps,
            );
            loads.push((rhs, f_eps));
        }
        let expansion = self.dofs.expansion;
        // `K⁻¹ k_ε` and the Schur complement of the kept matrix are the factorising
        // solve's own when that was the last solve ([`Border`]); else solved here.
        let border = self.border.as_ref().filter(|_| expansion && self.last_factorised);
        let mut columns: Vec<&[f64]> = loads.iter().map(|(r, _)| r.as_slice()).collect();
        if expansion && border.is_none() {
            columns.push(layout.k_eps.as_slice());
        }
        let (sol, _) = solver.solve_many_with(&layout.matrix, &columns, &solver.options().refine)?;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        (0..nb)
            .map(|j| {
                let (w, eps) = if expansion {
                    let (z2, schur) = match border {
                        Some(b) => (&b.z, b.schur),
                        None => (&sol[nb], layout.k_ee - dot(&layout.k_eps, &sol[nb])),
                    };
                    if schur.abs() <= 1e-14 * layout.k_ee.abs() {
                        return Err(StokesError::SingularExpansion(schur));
                    }
                    let eps = (loads[j].1 - dot(&layout.k_eps, &sol[j])) / schur;
                    (sol[j].iter().zip(z2).map(|(a, b)| a - eps * b).collect::<Vec<_>>(), eps)
                } else {
                    (sol[j].clone(), 0.0)
                };
                if !eps.is_finite() || w.iter().any(|v| !v.is_finite()) {
                    return Err(StokesError::Input("a pressure response is not finite".into()));
                }
                Ok(StokesSolution {
                    velocity: self.dofs.expand(mesh, &w[..nu], eps),
                    pressure: Vec::new(),
                    expansion_rate: eps,
                    residual: 0.0,
                    timings: PhaseTimes::default(),
                })
            })
            .collect()
    }

    /// Assemble and solve, factorising as `factor` says.
    pub fn solve_with(
        &mut self,
        mesh: &Mesh,
        params: &StokesParams,
        input: &StokesInput,
        factor: Factor,
    ) -> Result<StokesSolution, StokesError> {
        if input.gas_pressure.len() != mesh.bubbles.len() {
            return Err(StokesError::Input(format!(
                "{} gas pressures given for {} bubbles",
                input.gas_pressure.len(),
                mesh.bubbles.len()
            )));
        }
        if let Some(tau) = input.polymer_stress
            && tau.len() != mesh.triangles.len() * self.rule.len()
        {
            return Err(StokesError::Input(format!(
                "polymer stress has {} values, expected {} ({} elements × {} points)",
                tau.len(),
                mesh.triangles.len() * self.rule.len(),
                mesh.triangles.len(),
                self.rule.len()
            )));
        }
        let clock = std::time::Instant::now();
        let mut layout = match self.layout.take() {
            Some(layout) if layout.fits(mesh) => layout,
            _ => {
                // A new connectivity: new unknowns, pattern and symbolic factorisation.
                self.dofs = VelocityDofs::new(mesh);
                self.n_p = mesh.n_vertices;
                self.solver = None;
                self.border = None;
                Layout::new(mesh, &self.dofs)?
            }
        };
        let result = self.solve_on(&mut layout, mesh, params, input, factor, clock);
        self.layout = Some(layout);
        result
    }

    /// [`StokesSystem::solve`] with the layout of `mesh` at hand.
    fn solve_on(
        &mut self,
        layout: &mut Layout,
        mesh: &Mesh,
        params: &StokesParams,
        input: &StokesInput,
        factor: Factor,
        clock: std::time::Instant,
    ) -> Result<StokesSolution, StokesError> {
        let nu = self.dofs.n;
        let n = nu + self.n_p;
        let expansion = self.dofs.expansion;
        // Element matrices, in parallel into the reused buffer.
        let rv = &self.reference;
        self.locals.resize(mesh.triangles.len(), Local::ZERO);
        self.locals
            .par_iter_mut()
            .enumerate()
            .for_each(|(t, loc)| local(rv, mesh, t, params, input, loc));
        if let Some((element, loc)) = self.locals.iter().enumerate().find(|(_, l)| l.min_det <= 0.0) {
            return Err(StokesError::Inverted {
                element,
                det: loc.min_det,
            });
        }
        let (k_ee, mut f_eps) = layout.assemble(mesh, &self.locals, nu);
        layout.k_ee = k_ee;
        boundary_loads(
            &self.dofs,
            &self.edge_rule,
            mesh,
            params,
            input,
            &layout.boundary_nodes,
            &mut layout.rhs,
            &mut f_eps,
        );
        let (matrix, rhs, k_eps) = (&layout.matrix, &layout.rhs, &layout.k_eps);
        let reuse = factor == Factor::Reuse && self.solver.as_ref().is_some_and(|s| s.is_factored());
        let solver = match &mut self.solver {
            Some(solver) => solver,
            none => {
                let signs: Vec<i8> = (0..n).map(|i| if i < nu { 1 } else { -1 }).collect();
                none.insert(SymmetricIndefiniteSolver::with_threshold(
                    matrix,
                    signs,
                    Default::default(),
                    self.factorization,
                )?)
            }
        };
        let assembly = clock.elapsed().as_secs_f64();
        // With the expansion unknown, the bordered system is solved through two solves with
        // the sparse matrix and its Schur complement k_εε − k_εᵀ K⁻¹ k_ε.
        let columns = |solver: &SymmetricIndefiniteSolver, refine: Option<&RefineOptions>| {
            let refine = refine.unwrap_or(&solver.options().refine);
            if expansion {
                let (sol, info) = solver.solve_many_with(matrix, &[rhs.as_slice(), k_eps.as_slice()], refine)?;
                let (z1, z2) = (&sol[0], &sol[1]);
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                let schur = k_ee - dot(k_eps, z2);
                if schur.abs() <= 1e-14 * k_ee.abs() {
                    return Err(StokesError::SingularExpansion(schur));
                }
                let eps = (f_eps - dot(k_eps, z1)) / schur;
                let w: Vec<f64> = z1.iter().zip(z2).map(|(a, b)| a - eps * b).collect();
                let border = Border {
                    k_eps: k_eps.clone(),
                    z: z2.clone(),
                    schur,
                };
                Ok((w, eps, info.residual, Some(border)))
            } else {
                let (mut sol, info) = solver.solve_many_with(matrix, &[rhs.as_slice()], refine)?;
                Ok((sol.swap_remove(0), 0.0, info.residual, None))
            }
        };
        let clock = std::time::Instant::now();
        // Stages after the first refine the whole bordered system with the first stage's
        // block factorisation (one solve with the factor per correction); without an
        // expansion unknown, or without that border, the columns are refined as they are.
        let border = &self.border;
        let stale = |solver: &SymmetricIndefiniteSolver| match border {
            Some(border) if expansion => {
                bordered_refine(solver, matrix, rhs, f_eps, k_eps, k_ee, border, &REUSE_REFINE)
                    .map(|(w, eps, res)| (w, eps, res, None))
            }
            _ => columns(solver, Some(&REUSE_REFINE)),
        };
        let fresh = |solver: &SymmetricIndefiniteSolver| columns(solver, None);
        let counts = (&mut self.factorizations, &mut self.reused);
        let ((w, eps, residual, border), factor_time, factorised) =
            solve_factored(solver, matrix, reuse, counts, stale, fresh)?;
        if factorised {
            self.border = border;
        }
        self.last_factorised = factorised;
        let solve_time = clock.elapsed().as_secs_f64() - factor_time;
        if !eps.is_finite() || w.iter().any(|v| !v.is_finite()) {
            return Err(StokesError::Input("the solution is not finite".into()));
        }
        let velocity = self.dofs.expand(mesh, &w[..nu], eps);
        let pressure = w[nu..].iter().map(|p| p / params.de).collect();
        Ok(StokesSolution {
            velocity,
            pressure,
            expansion_rate: eps,
            residual,
            timings: PhaseTimes {
                assembly,
                factor: factor_time,
                solve: solve_time,
            },
        })
    }
}

/// The factor-or-reuse step shared by [`StokesSystem`] and the periodic cell's system
/// (`fem::periodic_stokes`): with `reuse`, first `stale(solver)`, the solves of one step with
/// the factor of an earlier matrix refined against `matrix`; if that does not converge, or
/// without `reuse`, factorise `matrix` and `fresh(solver)` (the solver's own refinement).
/// Counts the numeric factorisations and the reuses in `counts`; returns the solves'
/// result, the seconds spent factorising, and whether it factorised.
pub(crate) fn solve_factored<T>(
    solver: &mut SymmetricIndefiniteSolver,
    matrix: &SparseColMat<usize, f64>,
    reuse: bool,
    counts: (&mut usize, &mut usize),
    stale: impl FnOnce(&SymmetricIndefiniteSolver) -> Result<T, StokesError>,
    fresh: impl FnOnce(&SymmetricIndefiniteSolver) -> Result<T, StokesError>,
) -> Result<(T, f64, bool), StokesError> {
    let stale = if reuse {
        match stale(solver) {
            Ok(x) => Some(x),
            // The old factor no longer preconditions well enough: factorise afresh.
            Err(StokesError::Solve(SolveError::NotConverged { .. })) => None,
            Err(e) => return Err(e),
        }
    } else {
        None
    };
    match stale {
        Some(x) => {
            *counts.1 += 1;
            Ok((x, 0.0, false))
        }
        None => {
            let c = std::time::Instant::now();
            solver.factor(matrix)?;
            let factor_time = c.elapsed().as_secs_f64();
            *counts.0 += 1;
            Ok((fresh(solver)?, factor_time, true))
        }
    }
}

/// Refinement of the bordered system `[K k_ε; k_εᵀ k_εε] (w, ε) = (b, f_ε)` of the current
/// matrix, preconditioned by the block factorisation of the last factor and its
/// [`Border`]; stops as [`RefineOptions`] says (a correction is kept only if it lowers the
/// relative residual of the whole system, and refinement continues only while each
/// correction gains at least a factor of 2). Returns `(w, ε, relative residual)`.
#[allow(clippy::too_many_arguments)]
fn bordered_refine(
    solver: &SymmetricIndefiniteSolver,
    matrix: &SparseColMat<usize, f64>,
    rhs: &[f64],
    f_eps: f64,
    k_eps: &[f64],
    k_ee: f64,
    border: &Border,
    opts: &RefineOptions,
) -> Result<(Vec<f64>, f64, f64), StokesError> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let norm = |a: &[f64]| dot(a, a).sqrt();
    let precondition = |r: &[f64], rho: f64| -> Result<(Vec<f64>, f64), StokesError> {
        let mut y = r.to_vec();
        solver.apply_factor(&mut y)?;
        let delta = (rho - dot(&border.k_eps, &y)) / border.schur;
        for (v, z) in y.iter_mut().zip(&border.z) {
            *v -= delta * z;
        }
        Ok((y, delta))
    };
    let a = matrix.as_ref();
    // r = b − K w − k_ε ε, ρ = f_ε − k_εᵀ w − k_εε ε; returns ρ and ‖(r, ρ)‖.
    let residual = |w: &[f64], eps: f64, r: &mut [f64]| {
        r.copy_from_slice(rhs);
        super::sparse::mul_acc_transpose(a, w, r, -1.0);
        for (v, k) in r.iter_mut().zip(k_eps) {
            *v -= eps * k;
        }
        let rho = f_eps - dot(k_eps, w) - k_ee * eps;
        (rho, norm(r).hypot(rho))
    };
    let scale = norm(rhs).hypot(f_eps);
    let rel = |x: f64| if scale > 0.0 { x / scale } else { x };
    let (mut w, mut eps) = precondition(rhs, f_eps)?;
    let mut r = vec![0.0; rhs.len()];
    let (mut rho, rn) = residual(&w, eps, &mut r);
    let mut res = rel(rn);
    let (mut steps, mut attempts) = (0, 0);
    let mut rt = vec![0.0; rhs.len()];
    while res > opts.tol && attempts < opts.max_steps {
        attempts += 1;
        let (d, delta) = precondition(&r, rho)?;
        let wt: Vec<f64> = w.iter().zip(&d).map(|(x, y)| x + y).collect();
        let et = eps + delta;
        let (rho_t, rn) = residual(&wt, et, &mut rt);
        let new = rel(rn);
        if new.is_nan() || new >= res {
            break;
        }
        let ratio = new / res;
        (w, eps, rho, res) = (wt, et, rho_t, new);
        std::mem::swap(&mut r, &mut rt);
        steps += 1;
        if ratio >= 0.5 {
            break;
        }
    }
    if res.is_nan() || res > opts.accept {
        return Err(StokesError::Solve(SolveError::NotConverged {
            column: 0,
            residual: res,
            steps,
        }));
    }
    Ok((w, eps, res))
}

/// The local matrices of element `t` into `loc` (every entry overwritten).
fn local(rv: &ReferenceValues, mesh: &Mesh, t: usize, params: &StokesParams, input: &StokesInput, loc: &mut Local) {
    let tri = &mesh.triangles[t];
    let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
    let nq = rv.len();
    let tau = input.polymer_stress.map(|s| &s[t * nq..(t + 1) * nq]);
    element_local(
        rv,
        &nodes,
        2.0 * (1.0 - params.beta),
        tau,
        input.forcing.body,
        input.forcing.divergence,
        loc,
    );
}

/// The Taylor–Hood element kernel: on the element with nodes `nodes`, into `loc` (every
/// entry overwritten), the velocity block `∫ 2μ E(φ):E(ψ)` (`mu2` = 2μ) in slots `2k + a`,
/// the coupling `−∫ q_i ∇·φ`, the loads `−∫ τ:∇φ + ∫ f·φ` (`tau` at the points of `rv`)
/// and `−∫ q_i g`, and the smallest det J. Shared by [`StokesSystem`] and the periodic
/// cell (`fem::periodic_stokes`), which calls it with the nodes in an element's unwrapped frame.
pub(crate) fn element_local(
    rv: &ReferenceValues,
    nodes: &[Point; 6],
    mu2: f64,
    tau: Option<&[[f64; 3]]>,
    body: Option<&(dyn Fn(Point) -> [f64; 2] + Sync)>,
    divergence: Option<&(dyn Fn(Point) -> f64 + Sync)>,
    loc: &mut Local,
) {
    *loc = Local::ZERO;
    let nq = rv.len();
    for q in 0..nq {
        let (m, w) = rv.point(nodes, q);
        loc.min_det = loc.min_det.min(m.det);
        let gr = &m.grad;
        // 2μ E(φ_k e_a):E(φ_l e_b) = μ (δ_ab ∇φ_k·∇φ_l + ∂_b φ_k ∂_a φ_l), symmetric in
        // (k, a) ↔ (l, b) to the bit (the same products in the same order), so only the
        // upper triangle of slots is summed here and mirrored after the loop.
        for k in 0..6 {
            for l in k..6 {
                let dot = gr[k][0] * gr[l][0] + gr[k][1] * gr[l][1];
                for a in 0..2 {
                    for b in 0..2 {
                        if l == k && b < a {
                            continue;
                        }
                        let mut v = gr[k][b] * gr[l][a];
                        if a == b {
                            v += dot;
                        }
                        loc.k[2 * k + a][2 * l + b] += w * 0.5 * mu2 * v;
                    }
                }
            }
        }
        // B: −∫ q_i ∇·(φ_k e_a)
        for i in 0..3 {
            for k in 0..6 {
                for a in 0..2 {
                    loc.b[i][2 * k + a] -= w * rv.p1[q][i] * gr[k][a];
                }
            }
        }
        if let Some(tau) = tau {
            let s = tau[q];
            // −∫ τ:∇v, τ = [[s0, s1], [s1, s2]]
            for k in 0..6 {
                loc.f[2 * k] -= w * (s[0] * gr[k][0] + s[1] * gr[k][1]);
                loc.f[2 * k + 1] -= w * (s[1] * gr[k][0] + s[2] * gr[k][1]);
            }
        }
        if let Some(body) = body {
            let fb = body(m.x);
            for k in 0..6 {
                loc.f[2 * k] += w * fb[0] * rv.p2[q][k];
                loc.f[2 * k + 1] += w * fb[1] * rv.p2[q][k];
            }
        }
        if let Some(div) = divergence {
            let gv = div(m.x);
            for i in 0..3 {
                loc.g[i] -= w * rv.p1[q][i] * gv;
            }
        }
    }
    for r in 0..12 {
        for c in 0..r {
            loc.k[r][c] = loc.k[c][r];
        }
    }
}

/// Boundary contributions (eq 16 on the bubbles, or the manufactured traction) added
/// to the momentum right-hand side `rhs` and to the ε equation `f_eps`, edge by edge,
/// then the gas work across offset mirrors (docs/model.md §5.1).
#[allow(clippy::too_many_arguments)]
fn boundary_loads(
    dofs: &VelocityDofs,
    edge_rule: &Rule<1>,
    mesh: &Mesh,
    params: &StokesParams,
    input: &StokesInput,
    boundary_nodes: &[(usize, Vec<usize>)],
    rhs: &mut [f64],
    f_eps: &mut f64,
) {
    for e in &mesh.boundary_edges {
        let nodes = [mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]], mesh.nodes[e.nodes[2]]];
        let mut load = [[0.0; 2]; 3];
        for (s, w) in edge_rule.points.iter().zip(&edge_rule.weights) {
            let ep = edge_point(&nodes, s[0], *w);
            let n = ep.normal;
            if let Some(tr) = input.forcing.traction {
                let t = tr(e.side, ep.x, n);
                for k in 0..3 {
                    load[k][0] += ep.ds * t[0] * ep.phi[k];
                    load[k][1] += ep.ds * t[1] * ep.phi[k];
                }
            } else if let SideKind::Bubble { index } = mesh.sides[e.side] {
                let p = params.de * input.gas_pressure[index];
                let tg = ep.tangent;
                for k in 0..3 {
                    for a in 0..2 {
                        // −De P_g n·v − (1/Γ) t·∂_s v
                        load[k][a] += ep.ds * (-p * n[a] * ep.phi[k] - params.inv_capillary * tg[a] * ep.dphi_ds[k]);
                    }
                }
            }
        }
        for k in 0..3 {
            let (node, l) = (e.nodes[k], load[k]);
            for &(g, d) in &dofs.node_dofs[node] {
                rhs[g] += l[0] * d[0] + l[1] * d[1];
            }
            let x = mesh.nodes[node];
            *f_eps += l[0] * x[0] + l[1] * x[1];
        }
    }
    // Gas pressure acting across offset mirrors (segments from an arc end to its bubble centre).
    let mut eps_force = 0.0;
    if input.forcing.traction.is_none() {
        for (node, sides) in boundary_nodes {
            let bubble = sides.iter().find_map(|&s| match mesh.sides[s] {
                SideKind::Bubble { index } => Some(index),
                _ => None,
            });
            let offset = sides.iter().find_map(|&s| match mesh.sides[s] {
                SideKind::Mirror { offset, .. } if offset != 0.0 => Some(offset),
                _ => None,
            });
            if let (Some(b), Some(h)) = (bubble, offset) {
                let c = mesh.bubbles[b].centre;
                let x = mesh.nodes[*node];
                let seg = (x[0] - c[0]).hypot(x[1] - c[1]);
                eps_force += h * params.de * input.gas_pressure[b] * seg;
            }
        }
    }
    *f_eps += eps_force;
}

/// The discrete identities a Stokes solution satisfies to solver tolerance (docs/model.md §5, §6).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Identities {
    /// Trace identity, left side: `−2De∫P + ∫tr β(A−I)`.
    pub trace_lhs: f64,
    /// Trace identity, right side: `2De Σ w_i a_i P_g,i − (1/Γ) Σ C_i`.
    pub trace_rhs: f64,
    /// Eq (22), left side: `∫ σ:E`.
    pub work_lhs: f64,
    /// Eq (22), right side: `De Σ w_i P_g,i ȧ_i − (1/Γ) Σ Ċ_i`.
    pub work_rhs: f64,
    /// Gas area rate `Σ w_i ȧ_i`.
    pub gas_rate: f64,
    /// Cell area rate `2ε (fluid area + Σ w_i a_i)`; equals `gas_rate` for a periodic cell.
    pub cell_rate: f64,
}

impl Identities {
    /// Largest relative defect of the trace identity and eq (22), scaled by the size of their terms.
    pub fn defect(&self) -> f64 {
        self.defect_above([0.0; 2])
    }

    /// The size of each identity's terms: `max(|lhs|, |rhs|)` of the trace identity and of eq (22).
    pub fn scales(&self) -> [f64; 2] {
        [
            self.trace_lhs.abs().max(self.trace_rhs.abs()),
            self.work_lhs.abs().max(self.work_rhs.abs()),
        ]
    }

    /// [`Identities::defect`] with each identity's defect scaled by at least `floor` (its
    /// own terms can vanish: at rest both sides of both identities tend to zero, and their
    /// difference, the solver's residual, stays at its absolute level).
    pub fn defect_above(&self, floor: [f64; 2]) -> f64 {
        let [s_trace, s_work] = self.scales();
        let rel = |a: f64, b: f64, s: f64, f: f64| (a - b).abs() / s.max(f).max(1e-300);
        rel(self.trace_lhs, self.trace_rhs, s_trace, floor[0]).max(rel(self.work_lhs, self.work_rhs, s_work, floor[1]))
    }
}

/// Evaluate the identities for a solution (physical problem, no manufactured forcing).
pub fn identities(mesh: &Mesh, params: &StokesParams, input: &StokesInput, sol: &StokesSolution) -> Identities {
    use super::measures;
    let rv = ReferenceValues::new(&StokesSystem::stress_rule());
    let nq = rv.len();
    let (mut int_p, mut int_tr, mut work) = (0.0, 0.0, 0.0);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        for q in 0..nq {
            let (m, dx) = rv.point(&nodes, q);
            let p: f64 = (0..3).map(|i| rv.p1[q][i] * sol.pressure[tri[i]]).sum();
            let mut gu = [[0.0; 2]; 2]; // gu[a][b] = ∂_b u_a
            for k in 0..6 {
                for a in 0..2 {
                    for b in 0..2 {
                        gu[a][b] += sol.velocity[tri[k]][a] * m.grad[k][b];
                    }
                }
            }
            let e = [gu[0][0], 0.5 * (gu[0][1] + gu[1][0]), gu[1][1]];
            let tau = input.polymer_stress.map_or([0.0; 3], |s| s[t * nq + q]);
            let div = gu[0][0] + gu[1][1];
            int_p += dx * p;
            int_tr += dx * (tau[0] + tau[2]);
            let ee = e[0] * e[0] + 2.0 * e[1] * e[1] + e[2] * e[2];
            let te = tau[0] * e[0] + 2.0 * tau[1] * e[1] + tau[2] * e[2];
            work += dx * (2.0 * (1.0 - params.beta) * ee + te - params.de * p * div);
        }
    }
    let nb = mesh.bubbles.len();
    let (mut trace_rhs, mut work_rhs, mut gas_rate, mut gas_area) = (0.0, 0.0, 0.0, 0.0);
    for b in 0..nb {
        let w = mesh.bubbles[b].weight;
        let a = measures::bubble_area(mesh, b);
        let a_dot = measures::bubble_area_rate(mesh, b, &sol.velocity, sol.expansion_rate);
        let pg = input.gas_pressure[b];
        trace_rhs += 2.0 * params.de * w * a * pg - params.inv_capillary * measures::arc_length(mesh, b);
        work_rhs +=
            params.de * w * pg * a_dot - params.inv_capillary * measures::arc_length_rate(mesh, b, &sol.velocity);
        gas_rate += w * a_dot;
        gas_area += w * a;
    }
    Identities {
        trace_lhs: -2.0 * params.de * int_p + int_tr,
        trace_rhs,
        work_lhs: work,
        work_rhs,
        gas_rate,
        cell_rate: 2.0 * sol.expansion_rate * (measures::fluid_area(mesh) + gas_area),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::domain::Domain;
    use crate::fem::measures;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::physics::geometry::{Configuration, HexCell};

    fn hex(conf: Configuration, h: f64) -> Mesh {
        mesh_domain(
            &Domain::hex_cell(&HexCell::paper(conf, 3.0)),
            &MeshOptions::with_h(h),
            None,
        )
        .unwrap()
    }

    fn solve(mesh: &Mesh, params: StokesParams, pg: &[f64], tau: Option<&[[f64; 3]]>) -> (StokesSolution, Identities) {
        let input = StokesInput {
            gas_pressure: pg,
            polymer_stress: tau,
            forcing: Forcing::default(),
        };
        let sol = StokesSystem::new(mesh).solve(mesh, &params, &input).unwrap();
        let id = identities(mesh, &params, &input, &sol);
        (sol, id)
    }

    #[test]
    fn trace_identity_eq22_and_incompressibility_hold_to_solver_tolerance() {
        for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
            let mesh = hex(conf, 0.15);
            let nq = StokesSystem::stress_rule().len();
            // A non-trivial polymer stress and unequal pressures, finite Γ.
            let tau: Vec<[f64; 3]> = (0..mesh.triangles.len() * nq)
                .map(|i| {
                    let s = (i as f64 * 0.37).sin();
                    [0.3 * s, 0.1 * s * s, -0.2 * s]
                })
                .collect();
            let params = StokesParams {
                de: 9.0,
                beta: 0.5,
                inv_capillary: 0.2,
            };
            let (sol, id) = solve(&mesh, params, &[1.0, 0.7], Some(&tau));
            assert!(sol.expansion_rate > 0.0);
            assert!(id.defect() < 1e-10, "{conf:?}: {id:?}");
            assert!((id.gas_rate - id.cell_rate).abs() < 1e-10 * id.gas_rate.abs(), "{id:?}");
        }
    }

    #[test]
    fn the_flow_is_the_pressure_free_flow_plus_the_pressure_responses() {
        // Linearity in the gas pressures: u(P) = u(0) + Σ_j P_j r_j, with r_j from
        // `pressure_responses` after a fresh solve of the same geometry.
        let mesh = hex(Configuration::OneLargeTwoSmall, 0.15);
        let nq = StokesSystem::stress_rule().len();
        let tau: Vec<[f64; 3]> = (0..mesh.triangles.len() * nq)
            .map(|i| [0.2 * (i as f64 * 0.29).cos(), 0.05, -0.1])
            .collect();
        let params = StokesParams {
            de: 9.0,
            beta: 0.5,
            inv_capillary: 0.3,
        };
        let pg = [0.8, -0.35];
        let mut system = StokesSystem::new(&mesh);
        let input = |p: &'static [f64; 2]| StokesInput {
            gas_pressure: p,
            polymer_stress: Some(&tau),
            forcing: Forcing::default(),
        };
        let full = system.solve(&mesh, &params, &input(&[0.8, -0.35])).unwrap();
        let free = system.solve(&mesh, &params, &input(&[0.0, 0.0])).unwrap();
        let responses = system.pressure_responses(&mesh, &params).unwrap();
        assert_eq!(responses.len(), 2);
        let scale = full.velocity.iter().fold(0.0f64, |m, v| m.max(v[0].hypot(v[1])));
        for (k, v) in full.velocity.iter().enumerate() {
            for a in 0..2 {
                let sum =
                    free.velocity[k][a] + pg[0] * responses[0].velocity[k][a] + pg[1] * responses[1].velocity[k][a];
                assert!((v[a] - sum).abs() < 1e-11 * scale, "node {k}: {} vs {sum}", v[a]);
            }
        }
        let eps = free.expansion_rate + pg[0] * responses[0].expansion_rate + pg[1] * responses[1].expansion_rate;
        assert!((full.expansion_rate - eps).abs() < 1e-11 * full.expansion_rate.abs());
        // Each response grows its own bubble most.
        for (j, r) in responses.iter().enumerate() {
            let own = measures::bubble_area_rate(&mesh, j, &r.velocity, r.expansion_rate);
            let other = measures::bubble_area_rate(&mesh, 1 - j, &r.velocity, r.expansion_rate);
            assert!(own > 0.0 && own > other.abs(), "bubble {j}: {own} vs {other}");
        }
        // Without a solve of the geometry first, the call is an error.
        assert!(StokesSystem::new(&mesh).pressure_responses(&mesh, &params).is_err());
    }

    #[test]
    fn initial_flow_scales_as_one_over_solvent_viscosity() {
        let mesh = hex(Configuration::TwoLargeOneSmall, 0.2);
        let run = |beta: f64| {
            solve(
                &mesh,
                StokesParams {
                    de: 9.0,
                    beta,
                    inv_capillary: 0.0,
                },
                &[1.0, 1.0],
                None,
            )
            .0
        };
        let (s0, s8) = (run(0.0), run(0.8));
        assert!((s8.expansion_rate * 0.2 - s0.expansion_rate).abs() < 1e-11 * s0.expansion_rate);
        for (a, b) in s0.velocity.iter().zip(&s8.velocity) {
            assert!((b[0] * 0.2 - a[0]).abs() < 1e-10 && (b[1] * 0.2 - a[1]).abs() < 1e-10);
        }
    }

    #[test]
    fn equal_bubbles_grow_alike_and_match_the_monodisperse_cell() {
        let cell = HexCell {
            spacing: 3.0,
            r1: 0.8,
            r2: 0.8,
        };
        let params = StokesParams {
            de: 9.0,
            beta: 0.0,
            inv_capillary: 0.0,
        };
        let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(0.08), None).unwrap();
        let (sol, _) = solve(&mesh, params, &[1.0, 1.0], None);
        let r1 = measures::bubble_area_rate(&mesh, 0, &sol.velocity, sol.expansion_rate);
        let r2 = measures::bubble_area_rate(&mesh, 1, &sol.velocity, sol.expansion_rate);
        assert!((r1 - r2).abs() < 1e-5 * r1, "{r1} vs {r2}");
        let mono = mesh_domain(&Domain::monodisperse_cell(3.0, 0.8), &MeshOptions::with_h(0.08), None).unwrap();
        let (ms, mid) = solve(&mono, params, &[1.0], None);
        let rm = measures::bubble_area_rate(&mono, 0, &ms.velocity, ms.expansion_rate);
        assert!((rm - r1).abs() < 1e-5 * r1, "{rm} vs {r1}");
        assert!((ms.expansion_rate - sol.expansion_rate).abs() < 1e-5 * sol.expansion_rate);
        assert!(mid.defect() < 1e-10, "{mid:?}");
    }

    fn wavy_stress(mesh: &Mesh) -> Vec<[f64; 3]> {
        let nq = StokesSystem::stress_rule().len();
        (0..mesh.triangles.len() * nq)
            .map(|i| {
                let s = (i as f64 * 0.37).sin();
                [0.3 * s, 0.1 * s * s, -0.2 * s]
            })
            .collect()
    }

    const PARAMS: StokesParams = StokesParams {
        de: 9.0,
        beta: 0.5,
        inv_capillary: 0.2,
    };

    #[test]
    fn the_kept_matrix_is_the_triplet_assembly_to_the_bit() {
        let mesh = hex(Configuration::TwoLargeOneSmall, 0.2);
        let tau = wavy_stress(&mesh);
        let input = StokesInput {
            gas_pressure: &[1.0, 0.7],
            polymer_stress: Some(&tau),
            forcing: Forcing::default(),
        };
        let mut sys = StokesSystem::new(&mesh);
        sys.solve(&mesh, &PARAMS, &input).unwrap();
        sys.solve(&mesh, &PARAMS, &input).unwrap();
        // Triplets pushed element by element from the same element matrices, summed by
        // SparsePattern in push order: the assembly the scatter map replaces.
        let nu = sys.dofs.n;
        let n = sys.n_unknowns();
        let (mut pairs, mut values) = (Vec::new(), Vec::new());
        for (t, loc) in sys.locals.iter().enumerate() {
            let tri = &mesh.triangles[t];
            let red: Vec<(usize, [f64; 2], usize)> = tri
                .iter()
                .enumerate()
                .flat_map(|(k, &node)| sys.dofs.node_dofs[node].iter().map(move |&(g, d)| (k, d, g)))
                .collect();
            for &(k, dk, gk) in &red {
                for &(l, dl, gl) in &red {
                    let v = dk[0] * (loc.k[2 * k][2 * l] * dl[0] + loc.k[2 * k][2 * l + 1] * dl[1])
                        + dk[1] * (loc.k[2 * k + 1][2 * l] * dl[0] + loc.k[2 * k + 1][2 * l + 1] * dl[1]);
                    pairs.push((gk, gl));
                    values.push(v);
                }
                for i in 0..3 {
                    let v = loc.b[i][2 * k] * dk[0] + loc.b[i][2 * k + 1] * dk[1];
                    pairs.extend([(nu + tri[i], gk), (gk, nu + tri[i])]);
                    values.extend([v, v]);
                }
            }
            for &p in &tri[..3] {
                pairs.push((nu + p, nu + p));
                values.push(0.0);
            }
        }
        let reference = SparsePattern::new(n, n, &pairs).unwrap().matrix(&values).unwrap();
        let kept = &sys.layout.as_ref().unwrap().matrix;
        assert!(crate::fem::sparse::same_structure(
            kept.symbolic(),
            reference.symbolic()
        ));
        let bits = |m: &SparseColMat<usize, f64>| m.val().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(kept), bits(&reference));
        // The velocity block is symmetric to the bit (the element matrices are mirrored).
        assert!(
            sys.locals
                .iter()
                .all(|l| (0..12).all(|r| (0..12).all(|c| l.k[r][c] == l.k[c][r])))
        );
    }

    #[test]
    fn a_system_reused_across_solves_and_meshes_gives_a_fresh_systems_answer() {
        let (a, b) = (
            hex(Configuration::TwoLargeOneSmall, 0.25),
            hex(Configuration::OneLargeTwoSmall, 0.2),
        );
        let (ta, tb) = (wavy_stress(&a), wavy_stress(&b));
        fn input(tau: &[[f64; 3]]) -> StokesInput<'_> {
            StokesInput {
                gas_pressure: &[1.0, 0.7],
                polymer_stress: Some(tau),
                forcing: Forcing::default(),
            }
        }
        let fresh = |mesh: &Mesh, tau: &[[f64; 3]]| StokesSystem::new(mesh).solve(mesh, &PARAMS, &input(tau)).unwrap();
        let (ta, tb) = (ta.as_slice(), tb.as_slice());
        let (fa, fb) = (fresh(&a, ta), fresh(&b, tb));
        let same = |x: &StokesSolution, y: &StokesSolution| {
            x.velocity == y.velocity && x.pressure == y.pressure && x.expansion_rate == y.expansion_rate
        };
        let mut sys = StokesSystem::new(&a);
        for (mesh, tau, expect) in [(&a, ta, &fa), (&a, ta, &fa), (&b, tb, &fb), (&a, ta, &fa)] {
            let got = sys.solve(mesh, &PARAMS, &input(tau)).unwrap();
            assert!(same(&got, expect), "reused system differs from a fresh one");
        }
        assert_eq!(sys.n_unknowns(), StokesSystem::new(&a).n_unknowns());
    }

    #[test]
    fn a_reused_factor_solves_a_moved_mesh_to_the_fresh_answer_or_refactorises() {
        let a = hex(Configuration::TwoLargeOneSmall, 0.25);
        let tau = wavy_stress(&a);
        let input = StokesInput {
            gas_pressure: &[1.0, 0.7],
            polymer_stress: Some(&tau),
            forcing: Forcing::default(),
        };
        // The nodes moved by a smooth field of amplitude `d` (the bubbles stay where they
        // are: this is a test of the algebra, not of the physics).
        let moved = |d: f64| {
            let mut m = a.clone();
            for p in &mut m.nodes {
                let (x, y) = (p[0], p[1]);
                *p = [x + d * (0.7 * x).sin() * (1.1 * y).cos(), y + d * (0.5 * x * y).sin()];
            }
            m
        };
        let relative = |x: &StokesSolution, y: &StokesSolution| {
            let num = x
                .velocity
                .iter()
                .zip(&y.velocity)
                .map(|(u, v)| (u[0] - v[0]).hypot(u[1] - v[1]))
                .fold(0.0, f64::max);
            let den = y.velocity.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
            (num / den).max(((x.expansion_rate - y.expansion_rate) / y.expansion_rate).abs())
        };
        let mut sys = StokesSystem::new(&a);
        sys.solve(&a, &PARAMS, &input).unwrap();
        assert_eq!(sys.factor_counts(), (1, 0));
        assert!(
            sys.dofs.expansion && sys.border.is_some(),
            "the bordered refinement is tested"
        );
        // A small move: the old factor preconditions refinement to the fresh answer.
        let small = moved(2e-3);
        let fresh = StokesSystem::new(&small).solve(&small, &PARAMS, &input).unwrap();
        let reused = sys.solve_with(&small, &PARAMS, &input, Factor::Reuse).unwrap();
        assert_eq!(sys.factor_counts(), (1, 1));
        let err = relative(&reused, &fresh);
        assert!(
            err < 1e-10 && reused.residual <= REUSE_REFINE.accept,
            "{err:e}, residual {:e}",
            reused.residual
        );
        assert_eq!(reused.timings.factor, 0.0);
        // A large move: refinement with the old factor does not converge, and the solve
        // falls back to a fresh factorisation (the same answer as a fresh system's, bit for bit).
        let large = moved(0.15);
        let fresh = StokesSystem::new(&large).solve(&large, &PARAMS, &input).unwrap();
        let fallback = sys.solve_with(&large, &PARAMS, &input, Factor::Reuse).unwrap();
        assert_eq!(sys.factor_counts(), (2, 1), "a refactorisation");
        assert_eq!(fallback.velocity, fresh.velocity);
        assert_eq!(fallback.expansion_rate, fresh.expansion_rate);
    }

    #[test]
    fn identity_defects_are_relative_to_their_terms_or_to_a_floor() {
        let ids = Identities {
            trace_lhs: 2.0,
            trace_rhs: 2.0 + 2e-12,
            work_lhs: -3.0,
            work_rhs: -3.0,
            gas_rate: 0.0,
            cell_rate: 0.0,
        };
        assert!((ids.defect() - 1e-12).abs() < 1e-15);
        assert_eq!(ids.scales(), [2.0 + 2e-12, 3.0]);
        // At rest: terms of 1e-15 with a residual-level difference read as a defect of
        // order 1 unless a floor (a fraction of the initial terms) scales them.
        let rest = Identities {
            trace_lhs: 1e-15,
            trace_rhs: -1e-15,
            work_lhs: 3e-16,
            work_rhs: 0.0,
            ..ids
        };
        assert!(rest.defect() > 0.5);
        assert!(
            (rest.defect_above([2e-6, 3e-6]) - 1e-9).abs() < 1e-12,
            "2e-15 against a floor of 2e-6"
        );
        // A floor below the terms changes nothing.
        assert_eq!(ids.defect_above([1e-6, 1e-6]), ids.defect());
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mesh = hex(Configuration::TwoLargeOneSmall, 0.4);
        let params = StokesParams {
            de: 9.0,
            beta: 0.0,
            inv_capillary: 0.0,
        };
        let mut sys = StokesSystem::new(&mesh);
        let input = StokesInput {
            gas_pressure: &[1.0],
            polymer_stress: None,
            forcing: Forcing::default(),
        };
        assert!(
            sys.solve(&mesh, &params, &input)
                .unwrap_err()
                .to_string()
                .contains("1 gas pressures")
        );
        let short = [[0.0; 3]; 3];
        let input = StokesInput {
            gas_pressure: &[1.0, 1.0],
            polymer_stress: Some(&short),
            forcing: Forcing::default(),
        };
        assert!(
            sys.solve(&mesh, &params, &input)
                .unwrap_err()
                .to_string()
                .contains("polymer stress")
        );
        // An inverted element is reported.
        let mut bad = mesh.clone();
        let t = bad.triangles[0];
        bad.nodes[t[3]] = bad.nodes[t[2]];
        let input = StokesInput {
            gas_pressure: &[1.0, 1.0],
            polymer_stress: None,
            forcing: Forcing::default(),
        };
        let err = StokesSystem::new(&bad).solve(&bad, &params, &input).unwrap_err();
        assert!(matches!(err, StokesError::Inverted { .. }), "{err}");
    }
}
