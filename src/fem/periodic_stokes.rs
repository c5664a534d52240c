//! Taylor–Hood Stokes flow in a doubly periodic cell with bubbles, driven by a macroscopic
//! velocity gradient G that is either prescribed or fixed by free expansion.
//!
//! # Velocity periodic up to G
//!
//! In a periodic foam the velocity is not periodic: the cell deforms, and
//! `u(x + L) = u(x) + G L` for every lattice vector L, with G the macroscopic velocity
//! gradient. Writing
//!
//! ```text
//! u = G x + ũ,        ũ periodic (P2 on the torus),    p periodic (P1),
//! ```
//!
//! the affine part is exact in the discrete space (x is P2 on an isoparametric mesh), and
//! `x` is the position in each element's unwrapped frame ([`PeriodicMesh::element_nodes`]):
//! constants (the lattice shifts) do not matter, since the element matrices annihilate them.
//! G is taken symmetric, three unknowns `(G11, G12 = G21, G22)` in the basis
//! `E1 = e1e1, E2 = e1e2 + e2e1, E3 = e2e2`: a mean rotation does no work and is left out.
//!
//! # The weak form
//!
//! With σ = −p I + 2μ E(u) + τ (τ a given extra stress at quadrature points, the slot where a
//! polymer stress plugs in, like `fem::stokes`), testing the momentum balance with periodic
//! v and the continuity equation with periodic q gives
//!
//! ```text
//! ∫ 2μ E(ũ):E(v) − ∫ p ∇·v + ∫ 2μ G:E(v) = −∫ τ:∇v + ∫ f·v − Σ_b P_b ∫_Γb n·v ds,
//! ∫ q ∇·ũ + tr G ∫ q = ∫ q g,
//! ```
//!
//! the integrals over the cell sides cancelling between opposite sides (σ and v are
//! periodic, the normals opposite). On bubble b the traction is `−P_b n + (1/Ca) κ n`
//! (n out of the fluid; see *Surface tension* below for the tension term). The kernels are
//! those of `fem::stokes`: the element matrices come from the same function, evaluated on
//! the element's unwrapped nodes.
//!
//! # Surface tension
//!
//! With tension γ = 1/Ca (`inv_capillary`) the bubble traction gains the Laplace term
//! `γ κ n`, κ the curvature (positive for a bubble seen from the fluid). As in
//! `fem::stokes` it is integrated by parts along the curve, with `∂_s t = −κ n` for the
//! unit tangent t of the boundary (fluid on the left):
//!
//! ```text
//! ∫_Γb γ κ n·v ds = −γ ∫_Γb t·∂_s v ds,
//! ```
//!
//! with no end-point terms: on the torus every bubble boundary is a closed curve. Only
//! first derivatives along the edge appear, which the P2 edges have (`dphi_ds`), and the
//! curvature of the discrete curve is never formed.
//!
//! **Its term in the free-expansion equations.** The mean-stress equations are the
//! momentum balance tested with the affine fields `v = E_k x` (below), so the tension
//! enters them as the line term evaluated at `v = E_k x`: `∂_s(E_k x) = E_k t`, and
//!
//! ```text
//! −γ ∮_Γb t·∂_s(E_k x) ds = −γ ∮_Γb t·E_k t ds,
//! ```
//!
//! i.e. `−γ ∮ t₁²`, `−2γ ∮ t₁t₂`, `−γ ∮ t₂²` for E1, E2, E3 (the lattice shifts of x in
//! an element's frame are constants, which ∂_s removes). For `E = I`, `t·t = 1` and the
//! term is `−γ·(arc length)`: the `− inv_capillary · arc_length` of the trace equation of
//! `fem::stokes`, where the expansion mode is `v = x`. In the mean stress it is the
//! interfaces' membrane stress, `Σ̄ ∋ (γ/|Y|) Σ_b ∮ t ⊗ t ds`, tensile; for a circle of
//! radius r, `∮ t⊗t ds = π r I`, which cancels the gas term `−P_b π r² I` exactly at the
//! Laplace pressure `P_b = γ/r`: a bubble at Laplace equilibrium is a solution at rest,
//! u = 0, p = 0, G = 0. The discrete solution is not exactly at rest (the P2 curve is
//! not a circle): the spurious currents vanish with h, at the order the tests measure.
//!
//! # The free-expansion condition
//!
//! When G is unknown it is fixed by the mean Cauchy stress of the cell (fluid and gas):
//!
//! ```text
//! |Y| Σ̄ = ∫_Ω σ dA − Σ_b P_b A_b I = |Y| Σ̄_given      (Σ̄_given = 0 for free expansion),
//! ```
//!
//! (plus the tension term `γ Σ_b ∮ t⊗t ds` of the section above), three equations,
//! `Σ̄:E_k` for the three symmetric E_k. Without body force this is the
//! momentum balance tested with the affine fields `v = E_k x` (Hill–Mandel): `∫ σ:E_k` is
//! `∫ σ:∇(E_k x)`, and the gas term is the bubble traction's work on `E_k (x − c_b)`,
//! `P_b ∮ n_B·E_k(x − c_b) ds = P_b A_b tr E_k`. In the unknowns the equations read
//! `Σ_l (∫2μ E_k:E_l) G_l + ∫ 2μ E_k:E(ũ) − tr E_k ∫ p = −∫ τ:E_k + Σ_b P_b A_b tr E_k + |Y| Σ̄_given:E_k`,
//! whose coefficients are exactly the column of G (the momentum and continuity equations
//! applied to the trial field `E_k x`): the system stays symmetric. It is solved by
//! bordering, as the expansion unknown of `fem::stokes` is: with M the periodic saddle-point
//! matrix, `M z₀ = f`, `M Z = C` (one factorisation, four right-hand sides), the 3 × 3 Schur
//! complement `S = D − Cᵀ Z` gives `G = S⁻¹ (f_G − Cᵀ z₀)` and `w = z₀ − Z G`.
//!
//! Tested with q = 1 the continuity equation gives, with `ȧ_b = ∮ u·n_B ds` the area rate of
//! bubble b (on the closed curve around one image of its centre),
//!
//! ```text
//! tr G · |Y| = Σ_b ȧ_b        (|Y| = |Ω_h| + Σ_b A_b exactly for the P2 curves),
//! ```
//!
//! the cell grows as fast as its gas: [`PeriodicFlow::area_rate`] checks it to solver
//! tolerance. For a lattice with p6mm symmetry (one bubble per hexagonal cell) symmetry makes
//! G = εI, and the three conditions reduce to the single trace equation of the expansion
//! unknown ε of `fem::stokes`: `2μ·2|Ω| ε + … = Σ P_b A_b·2 + …` is `Σ̄:I = 0`.
//!
//! # The null modes, and what is done with them
//!
//! * **Rigid translation.** A constant ũ changes nothing (E and ∇· vanish): both components
//!   of ũ at node 0 are eliminated (ũ = 0 there) and, after the solve, the constant that
//!   makes `∫_Ω ũ = 0` is added. The velocity returned has zero mean periodic part.
//! * **The pressure constant.** With bubbles, their tractions fix it (a constant p does work
//!   `−p Σ_b ∮ n·v` on the bubbles). Without bubbles it is undetermined by the momentum
//!   equation: with G prescribed it is arbitrary, p at vertex 0 is eliminated and the
//!   pressure returned has zero mean; with G free it is fixed by the mean-stress condition,
//!   and is carried as a fourth bordered unknown c (p = p̂ + c, p̂ = 0 at vertex 0, tested
//!   with q = 1), since M alone would be singular.
//!
//! The body force f (for manufactured solutions) enters the momentum equation only; the
//! mean-stress condition is the one stated above, whatever f.
//!
//! # The kept system and the pressure responses
//!
//! A time step solves the same connectivity many times with the nodes moved a little, so
//! [`PeriodicStokesSystem`] keeps what depends only on the connectivity: the numbering, the
//! sparsity pattern with the position of every element entry in the CSC values, and the
//! symbolic LDLᵀ factorisation; a solve refills the values and factorises numerically.
//! With [`Factor::Reuse`] it first tries the last numeric factor as the preconditioner of
//! iterative refinement against the new matrix and factorises only if that does not
//! converge — the loop `fem::stokes` uses, shared (`stokes::solve_factored`).
//!
//! The solution is linear in the bubble pressures: writing the loads of a unit pressure on
//! bubble b alone (`−∮_Γb n·v ds` in the momentum rows, `A_b tr E_k` in the mean-stress
//! equations), the flow of pressures P is the flow of zero pressures (tension, extra stress,
//! forcing, mean stress) plus `Σ_b P_b R_b` with `R_b = ∂(ũ, p, G)/∂P_b` the flow of that
//! unit load. [`PeriodicStokesSystem::pressure_responses`] solves the unit loads with the kept
//! factor and eliminates G with the bordered columns `Z = M⁻¹C` and the Schur complement kept
//! from the last solve: one solve per bubble, what a linearly implicit step (the bubbles'
//! pressure–volume coupling of docs/hex.md) needs.

use super::basis::{ReferenceValues, edge_point};
use super::domain::Point;
use super::linsolve::{RefineOptions, SymmetricIndefiniteSolver};
use super::mesh::Connectivity;
use super::quadrature;
use super::sparse::SparsePattern;
use super::stokes::{Factor, Local, REUSE_REFINE, StokesError, StokesSystem, element_local, solve_factored};
use super::torus_mesh::PeriodicMesh;
use faer::sparse::SparseColMat;
use faer::sparse::linalg::SupernodalThreshold;
use rayon::prelude::*;

/// The macroscopic velocity gradient: prescribed, or fixed by the mean stress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gradient {
    /// G given as (G11, G12, G22).
    Prescribed([f64; 3]),
    /// G unknown, fixed by the mean Cauchy stress of the cell (xx, xy, yy); zeros for free expansion.
    Free {
        /// The mean stress Σ̄ the cell must carry.
        mean_stress: [f64; 3],
    },
}

impl Gradient {
    /// Free expansion: G unknown, the mean stress zero.
    pub const FREE: Gradient = Gradient::Free { mean_stress: [0.0; 3] };
}

/// What the periodic Stokes problem is given.
#[derive(Clone, Copy)]
pub struct PeriodicInput<'a> {
    /// Viscosity μ (the total one for a Newtonian fluid).
    pub viscosity: f64,
    /// Pressure P_b of each bubble.
    pub bubble_pressure: &'a [f64],
    /// Surface tension 1/Ca (0 for none), the same on every bubble.
    pub inv_capillary: f64,
    /// Extra stress τ as (xx, xy, yy) at each point of [`stress_rule`] of each element,
    /// element-major; `None` for τ = 0.
    pub extra_stress: Option<&'a [[f64; 3]]>,
    /// Prescribed or free G.
    pub gradient: Gradient,
    /// Body force f (manufactured solutions), `∫ f·v`.
    pub body: Option<&'a (dyn Fn(Point) -> [f64; 2] + Sync)>,
    /// Prescribed divergence g (manufactured solutions): `∇·u = g`.
    pub divergence: Option<&'a (dyn Fn(Point) -> f64 + Sync)>,
}

impl<'a> PeriodicInput<'a> {
    /// Viscosity 1, the given bubble pressures, no extra stress or forcing, free expansion.
    pub fn free_expansion(bubble_pressure: &'a [f64]) -> Self {
        Self {
            viscosity: 1.0,
            bubble_pressure,
            inv_capillary: 0.0,
            extra_stress: None,
            gradient: Gradient::FREE,
            body: None,
            divergence: None,
        }
    }
}

/// The solved flow.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicFlow {
    /// The periodic part ũ at every node (zero mean over the fluid).
    pub periodic_velocity: Vec<[f64; 2]>,
    /// Pressure at every vertex.
    pub pressure: Vec<f64>,
    /// G as (G11, G12, G22) (the prescribed one, or the solved one).
    pub gradient: [f64; 3],
    /// Relative residual of the sparse solve.
    pub residual: f64,
}

/// The rule at whose points the extra stress is sampled: that of `fem::stokes`.
pub fn stress_rule() -> quadrature::Rule<2> {
    StokesSystem::stress_rule()
}

/// `E_k x` for the three basis tensors, at a point.
fn affine(k: usize, x: Point) -> [f64; 2] {
    match k {
        0 => [x[0], 0.0],
        1 => [x[1], x[0]],
        _ => [0.0, x[1]],
    }
}

/// `tr E_k`.
const TRACE: [f64; 3] = [1.0, 0.0, 1.0];

/// `∮ t ⊗ t ds` over the boundary of bubble b, as (xx, xy, yy): the interface's membrane
/// stress per unit tension (its trace is the arc length; `π r I` for a circle of radius r).
pub fn tangent_tensor(mesh: &PeriodicMesh, b: usize) -> [f64; 3] {
    let rule = quadrature::interval(StokesSystem::EDGE_POINTS);
    let mut s = [0.0; 3];
    for e in mesh.boundary_edges.iter().filter(|e| e.bubble == b) {
        let x = mesh.edge_nodes(e);
        for (q, w) in rule.points.iter().zip(&rule.weights) {
            let ep = edge_point(&x, q[0], *w);
            let t = ep.tangent;
            s[0] += ep.ds * t[0] * t[0];
            s[1] += ep.ds * t[0] * t[1];
            s[2] += ep.ds * t[1] * t[1];
        }
    }
    s
}

impl PeriodicFlow {
    /// G as a matrix.
    pub fn gradient_matrix(&self) -> [[f64; 2]; 2] {
        let g = self.gradient;
        [[g[0], g[1]], [g[1], g[2]]]
    }

    /// The velocity `G x + ũ` at the six nodes of triangle `t`, in its frame.
    pub fn element_velocity(&self, mesh: &PeriodicMesh, t: usize) -> [[f64; 2]; 6] {
        let x = mesh.element_nodes(t);
        let g = self.gradient_matrix();
        std::array::from_fn(|k| {
            let u = self.periodic_velocity[mesh.triangles[t][k]];
            [
                g[0][0] * x[k][0] + g[0][1] * x[k][1] + u[0],
                g[1][0] * x[k][0] + g[1][1] * x[k][1] + u[1],
            ]
        })
    }

    /// The area rate of bubble b, `ȧ_b = ∮ u·n_B ds` with `u = G (x − c_b) + ũ` on the closed
    /// curve around one image of its centre.
    pub fn area_rate(&self, mesh: &PeriodicMesh, b: usize) -> f64 {
        let rule = quadrature::interval(StokesSystem::EDGE_POINTS);
        let g = self.gradient_matrix();
        let mut rate = 0.0;
        for e in mesh.boundary_edges.iter().filter(|e| e.bubble == b) {
            let (x, c) = (mesh.edge_nodes(e), mesh.edge_centre(e));
            let u: [[f64; 2]; 3] = std::array::from_fn(|k| self.periodic_velocity[e.nodes[k]]);
            for (s, w) in rule.points.iter().zip(&rule.weights) {
                let ep = edge_point(&x, s[0], *w);
                let y = [ep.x[0] - c[0], ep.x[1] - c[1]];
                let mut v = [g[0][0] * y[0] + g[0][1] * y[1], g[1][0] * y[0] + g[1][1] * y[1]];
                for k in 0..3 {
                    v[0] += ep.phi[k] * u[k][0];
                    v[1] += ep.phi[k] * u[k][1];
                }
                // n_B = −n (n out of the fluid).
                rate -= ep.ds * (v[0] * ep.normal[0] + v[1] * ep.normal[1]);
            }
        }
        rate
    }

    /// `∫_Ω ∇·u dA`.
    pub fn divergence_integral(&self, mesh: &PeriodicMesh) -> f64 {
        let rv = ReferenceValues::new(&stress_rule());
        let mut total = 0.0;
        for t in 0..mesh.triangles.len() {
            let x = mesh.element_nodes(t);
            let u = self.element_velocity(mesh, t);
            for q in 0..rv.len() {
                let (m, dx) = rv.point(&x, q);
                let div: f64 = (0..6).map(|k| u[k][0] * m.grad[k][0] + u[k][1] * m.grad[k][1]).sum();
                total += dx * div;
            }
        }
        total
    }

    /// The mean Cauchy stress of the cell (xx, xy, yy),
    /// `(1/|Y|) (∫_Ω (−p I + 2μ E(u) + τ) dA − Σ_b P_b A_b I + (1/Ca) Σ_b ∮ t⊗t ds)`.
    pub fn mean_stress(&self, mesh: &PeriodicMesh, input: &PeriodicInput) -> [f64; 3] {
        let rv = ReferenceValues::new(&stress_rule());
        let nq = rv.len();
        let mut s = [0.0; 3];
        for t in 0..mesh.triangles.len() {
            let x = mesh.element_nodes(t);
            let u = self.element_velocity(mesh, t);
            let tri = &mesh.triangles[t];
            for q in 0..nq {
                let (m, dx) = rv.point(&x, q);
                let mut gu = [[0.0; 2]; 2];
                for k in 0..6 {
                    for a in 0..2 {
                        for b in 0..2 {
                            gu[a][b] += u[k][a] * m.grad[k][b];
                        }
                    }
                }
                let p: f64 = (0..3).map(|i| rv.p1[q][i] * self.pressure[tri[i]]).sum();
                let tau = input.extra_stress.map_or([0.0; 3], |v| v[t * nq + q]);
                let mu = input.viscosity;
                s[0] += dx * (-p + 2.0 * mu * gu[0][0] + tau[0]);
                s[1] += dx * (mu * (gu[0][1] + gu[1][0]) + tau[1]);
                s[2] += dx * (-p + 2.0 * mu * gu[1][1] + tau[2]);
            }
        }
        for (b, pb) in input.bubble_pressure.iter().enumerate() {
            let a = mesh.bubble_area(b);
            s[0] -= pb * a;
            s[2] -= pb * a;
            if input.inv_capillary != 0.0 {
                let tt = tangent_tensor(mesh, b);
                for k in 0..3 {
                    s[k] += input.inv_capillary * tt[k];
                }
            }
        }
        let area = mesh.cell_area();
        s.map(|v| v / area)
    }
}

/// Solve `m x = r` for a small dense matrix (Gaussian elimination with partial pivoting);
/// `None` if a pivot is below `1e-13` times the largest entry.
fn dense_solve(mut m: Vec<Vec<f64>>, mut r: Vec<f64>) -> Option<Vec<f64>> {
    let n = r.len();
    let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].is_nan() || m[p][c].abs() <= 1e-13 * scale {
            return None;
        }
        m.swap(c, p);
        r.swap(c, p);
        for i in c + 1..n {
            let f = m[i][c] / m[c][c];
            for j in c..n {
                m[i][j] -= f * m[c][j];
            }
            r[i] -= f * r[c];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| m[i][j] * x[j]).sum();
        x[i] = (r[i] - s) / m[i][i];
    }
    Some(x)
}

/// Solve the periodic Stokes problem on `mesh` (see the [module documentation](self)) with
/// a system built for it and dropped after (a fresh factorisation).
pub fn solve_periodic(mesh: &PeriodicMesh, input: &PeriodicInput) -> Result<PeriodicFlow, StokesError> {
    PeriodicStokesSystem::new().solve(mesh, input)
}

/// The periodic Stokes operator on one mesh connectivity: unknown numbering, sparsity
/// pattern, scatter map and the (symbolic and numeric) LDLᵀ factorisation, kept while the
/// connectivity is unchanged, as [`StokesSystem`] keeps them for the symmetry cell.
///
/// A solve adds the element matrices straight into the kept matrix (the same sums, in the
/// same order, as a triplet assembly: the same matrix to the bit). With [`Factor::Reuse`]
/// the factor of the last solve preconditions iterative refinement against the new matrix
/// (a mesh moved a little: the stages of a time step), and the matrix is factorised afresh
/// only if that fails to converge — the loop shared with [`StokesSystem`]. The bordered
/// columns of the last solve are kept too, so that [`PeriodicStokesSystem::pressure_responses`]
/// costs one solve per bubble with the kept factor.
pub struct PeriodicStokesSystem {
    reference: ReferenceValues,
    layout: Option<Layout>,
    locals: Vec<Local>,
    solver: Option<SymmetricIndefiniteSolver>,
    factorization: SupernodalThreshold,
    /// What the bordered elimination of the last solve computed (`None` before one).
    bordered: Option<Bordered>,
    factorizations: usize,
    reused: usize,
}

/// The numbering and the matrix of one connectivity.
struct Layout {
    connectivity: Connectivity,
    /// No bubbles: p at vertex 0 is eliminated.
    pin_p: bool,
    /// Reduced velocity unknowns, `2 (n_nodes − 1)`.
    nu: usize,
    /// All sparse unknowns.
    n: usize,
    /// Entries of element t are `slots[slot_start[t]..slot_start[t + 1]]`, in assembly order.
    slot_start: Vec<usize>,
    slots: Vec<usize>,
    matrix: SparseColMat<usize, f64>,
}

impl Layout {
    /// ũ at node 0 is eliminated: the first reduced index of node i.
    fn vdof(i: usize) -> Option<usize> {
        if i == 0 { None } else { Some(2 * (i - 1)) }
    }

    /// The reduced index of the pressure at vertex j.
    fn pdof(&self, j: usize) -> Option<usize> {
        Self::pressure_dof(self.pin_p, self.nu, j)
    }

    fn pressure_dof(pin_p: bool, nu: usize, j: usize) -> Option<usize> {
        if pin_p {
            if j == 0 { None } else { Some(nu + j - 1) }
        } else {
            Some(nu + j)
        }
    }

    fn connectivity_of(mesh: &PeriodicMesh) -> Connectivity {
        Connectivity::from_parts(
            mesh.triangles.clone(),
            mesh.boundary_edges.iter().map(|e| (e.nodes, e.bubble)).collect(),
            mesh.n_nodes(),
            mesh.bubbles.len(),
        )
    }

    fn fits(&self, mesh: &PeriodicMesh) -> bool {
        self.connectivity.matches_parts(
            &mesh.triangles,
            mesh.boundary_edges.iter().map(|e| (e.nodes, e.bubble)),
            mesh.boundary_edges.len(),
            mesh.n_nodes(),
            mesh.bubbles.len(),
        )
    }

    /// The pattern, in the order of the assembly loop of [`PeriodicStokesSystem::solve_with`].
    fn new(mesh: &PeriodicMesh) -> Result<Self, StokesError> {
        let nn = mesh.n_nodes();
        let pin_p = mesh.bubbles.is_empty();
        let nu = 2 * (nn - 1);
        let n = nu + mesh.n_vertices - usize::from(pin_p);
        let pdof = |j: usize| Self::pressure_dof(pin_p, nu, j);
        let mut slot_start = Vec::with_capacity(mesh.triangles.len() + 1);
        let mut pairs = Vec::new();
        for tri in &mesh.triangles {
            slot_start.push(pairs.len());
            let slot = |s: usize| Self::vdof(tri[s / 2]).map(|g| g + s % 2);
            for r in 0..12 {
                let Some(gr) = slot(r) else { continue };
                for c in 0..12 {
                    if let Some(gc) = slot(c) {
                        pairs.push((gr, gc));
                    }
                }
                for &j in &tri[..3] {
                    if let Some(p) = pdof(j) {
                        pairs.push((p, gr));
                        pairs.push((gr, p));
                    }
                }
            }
            for &j in &tri[..3] {
                if let Some(p) = pdof(j) {
                    pairs.push((p, p));
                }
            }
        }
        slot_start.push(pairs.len());
        let pattern = SparsePattern::new(n, n, &pairs)?;
        Ok(Self {
            connectivity: Self::connectivity_of(mesh),
            pin_p,
            nu,
            n,
            slot_start,
            slots: pattern.slots().to_vec(),
            matrix: pattern.matrix(&vec![0.0; pairs.len()])?,
        })
    }
}

/// The bordered elimination of the last solve.
struct Bordered {
    /// G was free (else prescribed: the responses have G = 0).
    free: bool,
    /// The pressure constant was a bordered unknown (free G, no bubbles).
    with_c: bool,
    /// The columns C of G_k (and c) in the rows of M.
    cols: Vec<Vec<f64>>,
    /// `Z = M⁻¹ C` for the bordered unknowns.
    z: Vec<Vec<f64>>,
    /// The Schur complement `D − Cᵀ Z`.
    schur: Vec<Vec<f64>>,
}

/// What one assembly gives besides the matrix.
struct Loads {
    rhs: Vec<f64>,
    cols: Vec<Vec<f64>>,
    d: [[f64; 4]; 4],
    f_border: [f64; 4],
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Default for PeriodicStokesSystem {
    fn default() -> Self {
        Self::new()
    }
}

impl PeriodicStokesSystem {
    /// A system with nothing built yet (the first solve builds it for its mesh).
    pub fn new() -> Self {
        Self::with_factorization(SupernodalThreshold::AUTO)
    }

    /// As [`PeriodicStokesSystem::new`], with faer's simplicial/supernodal choice set by `threshold`.
    pub fn with_factorization(threshold: SupernodalThreshold) -> Self {
        Self {
            reference: ReferenceValues::new(&stress_rule()),
            layout: None,
            locals: Vec::new(),
            solver: None,
            factorization: threshold,
            bordered: None,
            factorizations: 0,
            reused: 0,
        }
    }

    /// Numeric factorisations so far, and solves that reused an earlier one.
    pub fn factor_counts(&self) -> (usize, usize) {
        (self.factorizations, self.reused)
    }

    /// Assemble and solve with a fresh factorisation.
    pub fn solve(&mut self, mesh: &PeriodicMesh, input: &PeriodicInput) -> Result<PeriodicFlow, StokesError> {
        self.solve_with(mesh, input, Factor::Fresh)
    }

    /// Check the input against the mesh: (prescribed G, the mean stress to carry).
    fn check(
        mesh: &PeriodicMesh,
        input: &PeriodicInput,
        ne_nq: usize,
    ) -> Result<(Option<[f64; 3]>, [f64; 3]), StokesError> {
        if mesh.triangles.is_empty() {
            return Err(StokesError::Input("the periodic mesh has no triangles".into()));
        }
        let nb = mesh.bubbles.len();
        if input.bubble_pressure.len() != nb {
            return Err(StokesError::Input(format!(
                "bubble_pressure has {} values for {nb} bubbles",
                input.bubble_pressure.len()
            )));
        }
        if let Some((b, p)) = input.bubble_pressure.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(StokesError::Input(format!(
                "bubble_pressure[{b}] = {p}: allowed is a finite number"
            )));
        }
        if !input.inv_capillary.is_finite() {
            return Err(StokesError::Input(format!(
                "inv_capillary = {}: allowed is a finite number",
                input.inv_capillary
            )));
        }
        if !(input.viscosity.is_finite() && input.viscosity > 0.0) {
            return Err(StokesError::Input(format!(
                "viscosity = {}: allowed is a finite number > 0",
                input.viscosity
            )));
        }
        let given = match input.gradient {
            Gradient::Prescribed(g) => Some(g),
            Gradient::Free { .. } => None,
        };
        let sigma_given = match input.gradient {
            Gradient::Free { mean_stress } => mean_stress,
            Gradient::Prescribed(_) => [0.0; 3],
        };
        for (name, v) in [("gradient", given.unwrap_or([0.0; 3])), ("mean_stress", sigma_given)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(StokesError::Input(format!(
                    "{name} = {v:?}: allowed are finite numbers"
                )));
            }
        }
        if let Some(tau) = input.extra_stress
            && tau.len() != ne_nq
        {
            return Err(StokesError::Input(format!(
                "extra stress has {} values, expected {ne_nq} ({} elements × {} points)",
                tau.len(),
                mesh.triangles.len(),
                ne_nq / mesh.triangles.len()
            )));
        }
        Ok((given, sigma_given))
    }

    /// Assemble, factorise as `factor` says, and solve. A new connectivity (or the first
    /// solve) validates the mesh and builds the layout; [`Factor::Reuse`] on a mesh of the
    /// same connectivity refines with the last factor (see the type's documentation).
    pub fn solve_with(
        &mut self,
        mesh: &PeriodicMesh,
        input: &PeriodicInput,
        factor: Factor,
    ) -> Result<PeriodicFlow, StokesError> {
        let nq = self.reference.len();
        let ne = mesh.triangles.len();
        let mut layout = match self.layout.take() {
            Some(layout) if layout.fits(mesh) => layout,
            _ => {
                mesh.validate()
                    .map_err(|e| StokesError::Input(format!("the periodic mesh is inconsistent: {e}")))?;
                Self::check(mesh, input, ne * nq)?;
                self.solver = None;
                self.bordered = None;
                Layout::new(mesh)?
            }
        };
        let result = self.solve_on(&mut layout, mesh, input, factor);
        self.layout = Some(layout);
        result
    }

    fn solve_on(
        &mut self,
        layout: &mut Layout,
        mesh: &PeriodicMesh,
        input: &PeriodicInput,
        factor: Factor,
    ) -> Result<PeriodicFlow, StokesError> {
        let rv = &self.reference;
        let nq = rv.len();
        let ne = mesh.triangles.len();
        let (given, sigma_given) = Self::check(mesh, input, ne * nq)?;
        let n = layout.n;
        // Bordered unknowns: the three G_k when free, and the pressure constant c when free without bubbles.
        let free = given.is_none();
        let with_c = free && layout.pin_p;
        let m = if free { 3 + usize::from(with_c) } else { 0 };

        let mu2 = 2.0 * input.viscosity;
        self.locals.resize(ne, Local::ZERO);
        self.locals.par_iter_mut().enumerate().for_each(|(t, loc)| {
            let x = mesh.element_nodes(t);
            let tau = input.extra_stress.map(|s| &s[t * nq..(t + 1) * nq]);
            element_local(rv, &x, mu2, tau, input.body, input.divergence, loc);
        });
        if let Some((element, loc)) = self.locals.iter().enumerate().find(|(_, l)| l.min_det <= 0.0) {
            return Err(StokesError::Inverted {
                element,
                det: loc.min_det,
            });
        }
        let mut loads = assemble(layout, mesh, &self.locals, rv, input.extra_stress);
        bubble_loads(mesh, input, &mut loads.rhs, &mut loads.f_border);
        let area = mesh.cell_area();
        let sg = sigma_given;
        loads.f_border[0] += area * sg[0];
        loads.f_border[1] += area * 2.0 * sg[1];
        loads.f_border[2] += area * sg[2];

        let matrix = &layout.matrix;
        let reuse = factor == Factor::Reuse && self.solver.as_ref().is_some_and(|s| s.is_factored());
        let solver = match &mut self.solver {
            Some(solver) => solver,
            none => {
                let signs: Vec<i8> = (0..n).map(|i| if i < layout.nu { 1 } else { -1 }).collect();
                none.insert(SymmetricIndefiniteSolver::with_threshold(
                    matrix,
                    signs,
                    Default::default(),
                    self.factorization,
                )?)
            }
        };
        let Loads {
            mut rhs,
            cols,
            d,
            f_border,
        } = loads;
        if let Some(g) = given {
            for (k, gk) in g.iter().enumerate() {
                for (r, c) in rhs.iter_mut().zip(&cols[k]) {
                    *r -= gk * c;
                }
            }
        }
        let columns = |solver: &SymmetricIndefiniteSolver, refine: Option<&RefineOptions>| {
            let refine = refine.unwrap_or(&solver.options().refine);
            let mut columns: Vec<&[f64]> = vec![rhs.as_slice()];
            columns.extend(cols[..m].iter().map(Vec::as_slice));
            let (sol, info) = solver.solve_many_with(matrix, &columns, refine)?;
            Ok((sol, info.residual))
        };
        let counts = (&mut self.factorizations, &mut self.reused);
        let stale = |solver: &SymmetricIndefiniteSolver| columns(solver, Some(&REUSE_REFINE));
        let fresh = |solver: &SymmetricIndefiniteSolver| columns(solver, None);
        let ((mut sol, residual), _, _) = solve_factored(solver, matrix, reuse, counts, stale, fresh)?;
        let z: Vec<Vec<f64>> = sol.drain(1..).collect();
        let z0 = sol.swap_remove(0);
        let schur: Vec<Vec<f64>> = (0..m)
            .map(|k| (0..m).map(|l| d[k][l] - dot(&cols[k], &z[l])).collect())
            .collect();
        let bordered = Bordered {
            free,
            with_c,
            cols,
            z,
            schur,
        };
        let (w, gradient) = match given {
            Some(g) => (z0, [g[0], g[1], g[2], 0.0]),
            None => bordered.eliminate(z0, &f_border)?,
        };
        self.bordered = Some(bordered);
        finish(layout, mesh, rv, w, gradient, free, residual)
    }

    /// The flow driven by a unit pressure on each bubble in turn, with no extra stress,
    /// tension, forcing or mean stress: the columns `∂(ũ, p, G)/∂P_b` of the (linear)
    /// response of the solution to the bubble pressures, with G free or prescribed (then
    /// its response is zero) as in the last solve. The loads are assembled on `mesh` and
    /// solved with the matrix, factor and bordered columns of the last solve, which must
    /// have been a fresh factorisation ([`Factor::Fresh`]) of this geometry; one solve per
    /// bubble. The flow of any pressures is the flow of zero pressures plus
    /// `Σ_b P_b R_b`.
    pub fn pressure_responses(&mut self, mesh: &PeriodicMesh) -> Result<Vec<PeriodicFlow>, StokesError> {
        let not_ready = || StokesError::Input("pressure responses need a solve of this mesh first".into());
        let (Some(layout), Some(solver), Some(bordered)) =
            (self.layout.as_ref(), self.solver.as_ref(), self.bordered.as_ref())
        else {
            return Err(not_ready());
        };
        if !layout.fits(mesh) || !solver.is_factored() {
            return Err(not_ready());
        }
        let nb = mesh.bubbles.len();
        let mut rhs = vec![vec![0.0; layout.n]; nb];
        let mut f_border = vec![[0.0; 4]; nb];
        for j in 0..nb {
            let pressure: Vec<f64> = (0..nb).map(|k| if k == j { 1.0 } else { 0.0 }).collect();
            let input = PeriodicInput {
                inv_capillary: 0.0,
                ..PeriodicInput::free_expansion(&pressure)
            };
            bubble_loads(mesh, &input, &mut rhs[j], &mut f_border[j]);
        }
        let columns: Vec<&[f64]> = rhs.iter().map(Vec::as_slice).collect();
        let (sol, info) = solver.solve_many_with(&layout.matrix, &columns, &solver.options().refine)?;
        sol.into_iter()
            .zip(&f_border)
            .map(|(z0, fb)| {
                let (w, gradient) = if bordered.free {
                    bordered.eliminate(z0, fb)?
                } else {
                    (z0, [0.0; 4])
                };
                finish(layout, mesh, &self.reference, w, gradient, bordered.free, info.residual)
            })
            .collect()
    }
}

impl Bordered {
    /// The bordered unknowns `y = S⁻¹ (f_border − Cᵀ z₀)` and the rest `w = z₀ − Z y`.
    fn eliminate(&self, z0: Vec<f64>, f_border: &[f64; 4]) -> Result<(Vec<f64>, [f64; 4]), StokesError> {
        let m = self.z.len();
        let r: Vec<f64> = (0..m).map(|k| f_border[k] - dot(&self.cols[k], &z0)).collect();
        let y = dense_solve(self.schur.clone(), r).ok_or(StokesError::SingularExpansion(f64::NAN))?;
        let mut w = z0;
        for (l, yl) in y.iter().enumerate() {
            for (wi, z) in w.iter_mut().zip(&self.z[l]) {
                *wi -= yl * z;
            }
        }
        let c = if self.with_c { y[3] } else { 0.0 };
        Ok((w, [y[0], y[1], y[2], c]))
    }
}

/// Add the element matrices into the kept matrix (through the scatter map) and build the
/// right-hand side, the columns C of G_k and c, the corner D and the element part of the
/// bordered right-hand sides.
fn assemble(
    layout: &mut Layout,
    mesh: &PeriodicMesh,
    locals: &[Local],
    rv: &ReferenceValues,
    extra_stress: Option<&[[f64; 3]]>,
) -> Loads {
    let nq = rv.len();
    let n = layout.n;
    let mut rhs = vec![0.0; n];
    let mut cols = vec![vec![0.0; n]; 4];
    let mut d = [[0.0; 4]; 4];
    let mut f_border = [0.0; 4];
    let pdofs: Vec<Option<usize>> = (0..mesh.n_vertices).map(|j| layout.pdof(j)).collect();
    let val = layout.matrix.val_mut();
    val.fill(0.0);
    for (t, loc) in locals.iter().enumerate() {
        let tri = &mesh.triangles[t];
        let x = mesh.element_nodes(t);
        let slot = |s: usize| Layout::vdof(tri[s / 2]).map(|g| g + s % 2);
        let ex: [[f64; 12]; 3] = std::array::from_fn(|k| std::array::from_fn(|s| affine(k, x[s / 2])[s % 2]));
        let mut slots = layout.slots[layout.slot_start[t]..layout.slot_start[t + 1]].iter();
        let mut add = |v: f64| {
            if let Some(&s) = slots.next() {
                val[s] += v;
            }
        };
        for r in 0..12 {
            let Some(gr) = slot(r) else { continue };
            for c in 0..12 {
                if slot(c).is_some() {
                    add(loc.k[r][c]);
                }
            }
            for i in 0..3 {
                if pdofs[tri[i]].is_some() {
                    add(loc.b[i][r]);
                    add(loc.b[i][r]);
                }
            }
            rhs[gr] += loc.f[r];
            for k in 0..3 {
                cols[k][gr] += (0..12).map(|c| loc.k[r][c] * ex[k][c]).sum::<f64>();
            }
            // c: the momentum rows of p = 1.
            cols[3][gr] += (0..3).map(|i| loc.b[i][r]).sum::<f64>();
        }
        for i in 0..3 {
            let bx: [f64; 3] = std::array::from_fn(|k| (0..12).map(|c| loc.b[i][c] * ex[k][c]).sum());
            if let Some(p) = pdofs[tri[i]] {
                add(0.0);
                rhs[p] += loc.g[i];
                for k in 0..3 {
                    cols[k][p] += bx[k];
                }
            }
            // The c row (q = 1) against G_l, and its load.
            for l in 0..3 {
                d[3][l] += bx[l];
                d[l][3] += bx[l];
            }
            f_border[3] += loc.g[i];
        }
        for k in 0..3 {
            for l in 0..3 {
                d[k][l] += (0..12)
                    .map(|r| ex[k][r] * (0..12).map(|c| loc.k[r][c] * ex[l][c]).sum::<f64>())
                    .sum::<f64>();
            }
        }
        // −∫ τ:E_k.
        if let Some(tau) = extra_stress {
            for q in 0..nq {
                let (_, dx) = rv.point(&x, q);
                let s = tau[t * nq + q];
                f_border[0] -= dx * s[0];
                f_border[1] -= dx * 2.0 * s[1];
                f_border[2] -= dx * s[2];
            }
        }
    }
    Loads { rhs, cols, d, f_border }
}

/// The bubble loads: tractions `−P_b n − γ t·∂_s v` into the momentum rows of `rhs`, and the
/// gas and tension terms of the mean-stress equations into `f_border`.
fn bubble_loads(mesh: &PeriodicMesh, input: &PeriodicInput, rhs: &mut [f64], f_border: &mut [f64; 4]) {
    let edge_rule = quadrature::interval(StokesSystem::EDGE_POINTS);
    let gamma = input.inv_capillary;
    for e in &mesh.boundary_edges {
        let x = mesh.edge_nodes(e);
        let pb = input.bubble_pressure[e.bubble];
        let mut load = [[0.0; 2]; 3];
        for (s, w) in edge_rule.points.iter().zip(&edge_rule.weights) {
            let ep = edge_point(&x, s[0], *w);
            let t = ep.tangent;
            for (k, l) in load.iter_mut().enumerate() {
                l[0] -= ep.ds * (pb * ep.normal[0] * ep.phi[k] + gamma * t[0] * ep.dphi_ds[k]);
                l[1] -= ep.ds * (pb * ep.normal[1] * ep.phi[k] + gamma * t[1] * ep.dphi_ds[k]);
            }
            // −γ ∮ t·E_k t ds.
            f_border[0] -= ep.ds * gamma * t[0] * t[0];
            f_border[1] -= ep.ds * gamma * 2.0 * t[0] * t[1];
            f_border[2] -= ep.ds * gamma * t[1] * t[1];
        }
        for k in 0..3 {
            if let Some(g) = Layout::vdof(e.nodes[k]) {
                rhs[g] += load[k][0];
                rhs[g + 1] += load[k][1];
            }
        }
    }
    for (b, pb) in input.bubble_pressure.iter().enumerate() {
        let a = mesh.bubble_area(b);
        for k in 0..3 {
            f_border[k] += pb * a * TRACE[k];
        }
    }
}

/// The flow from the reduced solution `w` and the bordered unknowns: ũ with zero mean,
/// p with zero mean when its constant is arbitrary (no bubbles, G prescribed).
fn finish(
    layout: &Layout,
    mesh: &PeriodicMesh,
    rv: &ReferenceValues,
    w: Vec<f64>,
    gradient: [f64; 4],
    free: bool,
    residual: f64,
) -> Result<PeriodicFlow, StokesError> {
    if w.iter().any(|v| !v.is_finite()) || gradient.iter().any(|v| !v.is_finite()) {
        return Err(StokesError::Input("the solution is not finite".into()));
    }
    let nn = mesh.n_nodes();
    let nq = rv.len();
    let mut periodic_velocity: Vec<[f64; 2]> = (0..nn)
        .map(|i| Layout::vdof(i).map_or([0.0; 2], |g| [w[g], w[g + 1]]))
        .collect();
    let mut pressure: Vec<f64> = (0..mesh.n_vertices)
        .map(|j| layout.pdof(j).map_or(0.0, |p| w[p]) + gradient[3])
        .collect();
    let fluid = mesh.fluid_area();
    let mut mean_u = [0.0; 2];
    let mut mean_p = 0.0;
    for t in 0..mesh.triangles.len() {
        let x = mesh.element_nodes(t);
        let tri = &mesh.triangles[t];
        for q in 0..nq {
            let (_, dx) = rv.point(&x, q);
            for k in 0..6 {
                mean_u[0] += dx * rv.p2[q][k] * periodic_velocity[tri[k]][0];
                mean_u[1] += dx * rv.p2[q][k] * periodic_velocity[tri[k]][1];
            }
            mean_p += dx * (0..3).map(|i| rv.p1[q][i] * pressure[tri[i]]).sum::<f64>();
        }
    }
    for u in &mut periodic_velocity {
        u[0] -= mean_u[0] / fluid;
        u[1] -= mean_u[1] / fluid;
    }
    if layout.pin_p && !free {
        for p in &mut pressure {
            *p -= mean_p / fluid;
        }
    }
    Ok(PeriodicFlow {
        periodic_velocity,
        pressure,
        gradient: [gradient[0], gradient[1], gradient[2]],
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::jet::Jet;
    use crate::fem::mesher::MeshOptions;
    use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use crate::geom::lattice::Lattice;
    use std::f64::consts::PI;

    fn skewed() -> Lattice {
        Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap()
    }

    /// A manufactured flow on a periodic cell: ũ, p, τ periodic, G given.
    struct Manufactured {
        k: [Point; 2],
        g: [f64; 3],
        mu: f64,
    }

    impl Manufactured {
        fn new(l: &Lattice, g: [f64; 3], mu: f64) -> Self {
            let c = l.cross();
            // The dual basis: k_i · L_j = δ_ij.
            let k = [[l.l2[1] / c, -l.l2[0] / c], [-l.l1[1] / c, l.l1[0] / c]];
            Self { k, g, mu }
        }

        fn phases(&self, p: Point) -> (Jet, Jet) {
            let (x, y) = Jet::variables(p);
            let t = |k: Point| (x * k[0] + y * k[1]) * (2.0 * PI);
            (t(self.k[0]), t(self.k[1]))
        }

        fn velocity(&self, p: Point) -> [Jet; 2] {
            let (a, b) = self.phases(p);
            [a.sin() * b.cos() + a.cos() * 0.3, (a + b).cos() * 0.7 - b.sin() * 0.4]
        }

        fn pressure(&self, p: Point) -> Jet {
            let (a, b) = self.phases(p);
            a.sin() * b.sin() + (a - b).cos() * 0.5
        }

        fn tau(&self, p: Point) -> [Jet; 3] {
            let (a, b) = self.phases(p);
            [a.cos() * 0.2, b.sin() * 0.1, (a + b).sin() * 0.3]
        }

        fn body(&self, p: Point) -> [f64; 2] {
            let u = self.velocity(p);
            let pr = self.pressure(p);
            let t = self.tau(p);
            let grad_div = |a: usize| u[0].h[a][0] + u[1].h[a][1];
            [
                pr.g[0] - self.mu * (u[0].laplacian() + grad_div(0)) - (t[0].g[0] + t[1].g[1]),
                pr.g[1] - self.mu * (u[1].laplacian() + grad_div(1)) - (t[1].g[0] + t[2].g[1]),
            ]
        }

        fn divergence(&self, p: Point) -> f64 {
            let u = self.velocity(p);
            self.g[0] + self.g[2] + u[0].g[0] + u[1].g[1]
        }

        fn tau_at_points(&self, mesh: &PeriodicMesh) -> Vec<[f64; 3]> {
            let rv = ReferenceValues::new(&stress_rule());
            let mut out = Vec::new();
            for t in 0..mesh.triangles.len() {
                let x = mesh.element_nodes(t);
                for q in 0..rv.len() {
                    let (m, _) = rv.point(&x, q);
                    out.push(self.tau(m.x).map(|j| j.v));
                }
            }
            out
        }

        /// L² errors of ũ and p and the H¹ seminorm error of ũ.
        fn errors(&self, mesh: &PeriodicMesh, flow: &PeriodicFlow) -> (f64, f64, f64) {
            let rv = ReferenceValues::new(&quadrature::triangle(6));
            let (mut eu, mut ep, mut eg) = (0.0, 0.0, 0.0);
            for t in 0..mesh.triangles.len() {
                let x = mesh.element_nodes(t);
                let tri = &mesh.triangles[t];
                for q in 0..rv.len() {
                    let (m, dx) = rv.point(&x, q);
                    let exact = self.velocity(m.x);
                    for a in 0..2 {
                        let uh: f64 = (0..6).map(|k| rv.p2[q][k] * flow.periodic_velocity[tri[k]][a]).sum();
                        eu += dx * (uh - exact[a].v).powi(2);
                        for b in 0..2 {
                            let gh: f64 = (0..6).map(|k| m.grad[k][b] * flow.periodic_velocity[tri[k]][a]).sum();
                            eg += dx * (gh - exact[a].g[b]).powi(2);
                        }
                    }
                    let ph: f64 = (0..3).map(|i| rv.p1[q][i] * flow.pressure[tri[i]]).sum();
                    ep += dx * (ph - self.pressure(m.x).v).powi(2);
                }
            }
            (eu.sqrt(), ep.sqrt(), eg.sqrt())
        }
    }

    /// Observed orders below which the spurious-current test fails (measured: docs/foam.md).
    const ORDER_U: f64 = 3.2;
    const ORDER_G: f64 = 3.7;
    const ORDER_P: f64 = 2.2;

    fn orders(e: &[f64]) -> Vec<f64> {
        e.windows(2).map(|w| (w[0] / w[1]).ln() / 2f64.ln()).collect()
    }

    /// Solve the manufactured problem at h with G prescribed or free; (errors, G error).
    fn manufactured(h: f64, free: bool) -> ((f64, f64, f64), f64) {
        let l = skewed();
        let g = [0.3, -0.2, 0.1];
        let mu = 1.3;
        let ms = Manufactured::new(&l, g, mu);
        let mesh = mesh_torus(&l, &[], &MeshOptions::with_h(h), None).unwrap();
        let tau = ms.tau_at_points(&mesh);
        let body = |p: Point| ms.body(p);
        let div = |p: Point| ms.divergence(p);
        // The exact mean stress: 2μG (p, E(ũ) and τ have zero mean over the cell).
        let gradient = if free {
            Gradient::Free {
                mean_stress: [2.0 * mu * g[0], 2.0 * mu * g[1], 2.0 * mu * g[2]],
            }
        } else {
            Gradient::Prescribed(g)
        };
        let input = PeriodicInput {
            viscosity: mu,
            bubble_pressure: &[],
            inv_capillary: 0.0,
            extra_stress: Some(&tau),
            gradient,
            body: Some(&body),
            divergence: Some(&div),
        };
        let flow = solve_periodic(&mesh, &input).unwrap();
        let ge = (0..3).map(|k| (flow.gradient[k] - g[k]).abs()).fold(0.0, f64::max);
        (ms.errors(&mesh, &flow), ge)
    }

    #[test]
    fn manufactured_flow_with_prescribed_gradient_converges_at_taylor_hood_rates() {
        let hs = [0.2, 0.1, 0.05];
        let e: Vec<(f64, f64, f64)> = hs.iter().map(|&h| manufactured(h, false).0).collect();
        let (u, p, g): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            e.iter().map(|e| e.0).collect(),
            e.iter().map(|e| e.1).collect(),
            e.iter().map(|e| e.2).collect(),
        );
        let (ou, op, og) = (orders(&u), orders(&p), orders(&g));
        eprintln!("prescribed G: |u|_L2 {u:?} orders {ou:?}; |p|_L2 {p:?} orders {op:?}; |u|_H1 {g:?} orders {og:?}");
        assert!(ou.iter().all(|&o| o > 2.7), "{ou:?}");
        assert!(og.iter().all(|&o| o > 1.8), "{og:?}");
        assert!(op.iter().all(|&o| o > 1.7), "{op:?}");
    }

    #[test]
    fn manufactured_flow_with_free_gradient_recovers_g_and_the_pressure_constant() {
        let hs = [0.2, 0.1, 0.05];
        let e: Vec<((f64, f64, f64), f64)> = hs.iter().map(|&h| manufactured(h, true)).collect();
        let u: Vec<f64> = e.iter().map(|e| e.0.0).collect();
        let p: Vec<f64> = e.iter().map(|e| e.0.1).collect();
        let g: Vec<f64> = e.iter().map(|e| e.1).collect();
        let (ou, op, og) = (orders(&u), orders(&p), orders(&g));
        eprintln!("free G: |u|_L2 {u:?} orders {ou:?}; |p|_L2 {p:?} orders {op:?}; |G - G_exact| {g:?} orders {og:?}");
        assert!(ou.iter().all(|&o| o > 2.7), "{ou:?}");
        // The pressure with its constant (fixed by the mean stress, not normalised).
        assert!(op.iter().all(|&o| o > 1.7), "{op:?}");
        assert!(og.iter().all(|&o| o > 1.8) && g[2] < 1e-3, "{g:?} {og:?}");
    }

    fn one_bubble(l: &Lattice, c: Point, r: f64, h: f64) -> PeriodicMesh {
        mesh_torus(
            l,
            &[PeriodicBubble { centre: c, radius: r }],
            &MeshOptions::with_h(h),
            None,
        )
        .unwrap()
    }

    #[test]
    fn free_expansion_of_one_bubble_keeps_the_cell_and_gas_rates_equal_and_the_mean_stress_zero() {
        let l = Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap();
        let pb = [1.0];
        let input = PeriodicInput::free_expansion(&pb);
        let mut aniso = Vec::new();
        for h in [0.1, 0.05, 0.025] {
            let mesh = one_bubble(&l, [0.4, 0.55], 0.25, h);
            let flow = solve_periodic(&mesh, &input).unwrap();
            let g = flow.gradient;
            let rate = flow.area_rate(&mesh, 0);
            let cell = (g[0] + g[2]) * mesh.cell_area();
            assert!(
                rate > 0.0 && (cell - rate).abs() < 1e-10 * rate,
                "tr G |Y| = {cell}, ȧ = {rate}"
            );
            let div = flow.divergence_integral(&mesh);
            assert!(div.abs() < 1e-11 * rate, "∫∇·u = {div:e}");
            let s = flow.mean_stress(&mesh, &input);
            assert!(s.iter().all(|v| v.abs() < 1e-11), "mean stress {s:?}");
            // The square lattice makes G isotropic, up to the mesh's lack of symmetry.
            let a = (g[1].abs()).max((g[0] - g[2]).abs()) / g[0];
            aniso.push(a);
            eprintln!("h = {h}: G = {g:?}, anisotropy {a:e}, ȧ = {rate}");
            // Translating the mesh (the same mesh of the torus) gives the same G to round-off.
            let moved = mesh.translated([0.3137, -0.71]);
            let fm = solve_periodic(&moved, &input).unwrap();
            for k in 0..3 {
                assert!(
                    (fm.gradient[k] - g[k]).abs() < 1e-11 * g[0],
                    "{:?} vs {g:?}",
                    fm.gradient
                );
            }
        }
        let o = orders(&aniso);
        eprintln!("anisotropy {aniso:?}, orders {o:?}");
        assert!(aniso[2] < 1e-4 && aniso[2] < aniso[0], "{aniso:?}");
        // A bubble meshed afresh elsewhere (crossing a corner) grows the cell alike.
        let h = 0.025;
        let here = solve_periodic(&one_bubble(&l, [0.4, 0.55], 0.25, h), &input).unwrap();
        let corner = solve_periodic(&one_bubble(&l, [0.97, 0.04], 0.25, h), &input).unwrap();
        let d = (here.gradient[0] - corner.gradient[0]).abs() / here.gradient[0];
        assert!(d < 1e-4, "G11 {} vs {}", here.gradient[0], corner.gradient[0]);
    }

    #[test]
    fn a_hexagonal_array_expands_isotropically_at_the_rate_of_the_symmetric_cell() {
        use crate::fem::domain::Domain;
        use crate::fem::mesher::mesh_domain;
        use crate::fem::stokes::{Forcing, StokesInput, StokesParams};
        let (d, r) = (3.0, 0.8);
        let l = Lattice::new([d, 0.0], [0.5 * d, 0.5 * 3f64.sqrt() * d]).unwrap();
        let h = 0.08;
        let mesh = one_bubble(&l, [1.3, 0.9], r, h);
        let pb = [1.0];
        let flow = solve_periodic(&mesh, &PeriodicInput::free_expansion(&pb)).unwrap();
        let g = flow.gradient;
        // The 1/12 wedge of fem::stokes with De = 1, β = 0: viscosity 1, gas pressure 1.
        let wedge = mesh_domain(&Domain::monodisperse_cell(d, r), &MeshOptions::with_h(h), None).unwrap();
        let params = StokesParams {
            de: 1.0,
            beta: 0.0,
            inv_capillary: 0.0,
        };
        let sol = StokesSystem::new(&wedge)
            .solve(
                &wedge,
                &params,
                &StokesInput {
                    gas_pressure: &[1.0],
                    polymer_stress: None,
                    forcing: Forcing::default(),
                },
            )
            .unwrap();
        let eps = sol.expansion_rate;
        eprintln!("hexagonal array: G = {g:?}, ε of the wedge = {eps}");
        assert!(
            (g[0] - eps).abs() < 1e-4 * eps && (g[2] - eps).abs() < 1e-4 * eps,
            "{g:?} vs {eps}"
        );
        assert!(g[1].abs() < 1e-5 * eps, "{g:?}");
    }

    #[test]
    fn a_dilute_bubble_grows_at_the_unbounded_rate_with_the_far_pressure_of_free_expansion() {
        // Unbounded: u_r = Q/(2πr), p = p∞, σ_rr(a) = −p∞ − μQ/(πa²) = −P ⇒ Q = πa²(P − p∞)/μ.
        // Free expansion, mean stress zero: ∫_Ω 2μE(u) = 0 to leading order (G = Q/(2|Y|) I
        // cancels the bubble's surface term), so p∞|Ω| = −P A: p∞ = −P φ/(1 − φ) and
        // Q = π a² P / (μ (1 − φ)), φ = πa²/|Y|.
        let (a, pb, mu) = (0.5, 1.0, 2.0);
        let (mut diffs, mut phis) = (Vec::new(), Vec::new());
        for side in [1.6, 2.0, 2.8] {
            let l = Lattice::new([side, 0.0], [0.0, side]).unwrap();
            let c = [0.5 * side, 0.5 * side];
            let size = move |p: Point| {
                let (d, _) = l.nearest_image([p[0] - c[0], p[1] - c[1]]);
                0.015 + 0.1 * (d[0].hypot(d[1]) - a).max(0.0)
            };
            let mesh = mesh_torus(
                &l,
                &[PeriodicBubble { centre: c, radius: a }],
                &MeshOptions::with_h((side / 3.0).min(0.4)),
                Some(&size),
            )
            .unwrap();
            let p = [pb];
            let input = PeriodicInput {
                viscosity: mu,
                ..PeriodicInput::free_expansion(&p)
            };
            let flow = solve_periodic(&mesh, &input).unwrap();
            let phi = PI * a * a / l.area();
            let q = flow.area_rate(&mesh, 0);
            let predicted = PI * a * a * pb / (mu * (1.0 - phi));
            let diff = (q / predicted - 1.0).abs();
            eprintln!(
                "cell side {side}: φ = {phi:.5}, ȧ = {q:.10}, predicted {predicted:.10}, relative difference {diff:e}"
            );
            diffs.push(diff);
            phis.push(phi);
        }
        // The difference falls like φ⁴ on the square lattice: the images' flow at the bubble is
        // isotropic to O(φ) by symmetry, its first anisotropic (4-fold) part does not change the
        // area rate at first order, and the area rate changes at second order, O(φ⁴).
        let o: Vec<f64> = (1..3)
            .map(|i| (diffs[i - 1] / diffs[i]).ln() / (phis[i - 1] / phis[i]).ln())
            .collect();
        eprintln!("dilute differences {diffs:?}, orders in φ {o:?}");
        assert!(o.iter().all(|&o| o > 3.3 && o < 5.0), "{diffs:?} {o:?}");
        assert!(diffs[2] < 1e-4, "{diffs:?}");
    }

    /// `(∫_Ω |ũ|² / |Ω|)^½` and `(∫_Ω p² / |Ω|)^½`.
    fn rms(mesh: &PeriodicMesh, flow: &PeriodicFlow) -> (f64, f64) {
        let rv = ReferenceValues::new(&stress_rule());
        let (mut e, mut ep) = (0.0, 0.0);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let x = mesh.element_nodes(t);
            for q in 0..rv.len() {
                let (_, dx) = rv.point(&x, q);
                for a in 0..2 {
                    let u: f64 = (0..6).map(|k| rv.p2[q][k] * flow.periodic_velocity[tri[k]][a]).sum();
                    e += dx * u * u;
                }
                let p: f64 = (0..3).map(|i| rv.p1[q][i] * flow.pressure[tri[i]]).sum();
                ep += dx * p * p;
            }
        }
        let area = mesh.fluid_area();
        ((e / area).sqrt(), (ep / area).sqrt())
    }

    #[test]
    fn a_bubble_at_laplace_pressure_is_at_rest_up_to_spurious_currents_that_vanish_with_h() {
        let l = skewed();
        let (r, gamma) = (0.3, 0.5);
        let pb = [gamma / r];
        let input = PeriodicInput {
            inv_capillary: gamma,
            ..PeriodicInput::free_expansion(&pb)
        };
        let (mut us, mut gs, mut ps) = (Vec::new(), Vec::new(), Vec::new());
        for h in [0.08, 0.04, 0.02] {
            let mesh = one_bubble(&l, [0.45, 0.5], r, h);
            let flow = solve_periodic(&mesh, &input).unwrap();
            // ∮ t⊗t ds → π r I; its trace is the arc length, the E = I term of fem::stokes.
            let tt = tangent_tensor(&mesh, 0);
            assert!(
                (tt[0] - PI * r).abs() < 1e-3 * r && (tt[2] - PI * r).abs() < 1e-3 * r && tt[1].abs() < 1e-3 * r,
                "{tt:?}"
            );
            let (u, p) = rms(&mesh, &flow);
            let g = flow.gradient.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let pmax = flow.pressure.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            // Even at rest, the discrete identities hold to solver tolerance.
            let rate = flow.area_rate(&mesh, 0);
            let cell = (flow.gradient[0] + flow.gradient[2]) * mesh.cell_area();
            assert!((cell - rate).abs() < 1e-10 * gamma, "tr G |Y| = {cell:e}, ȧ = {rate:e}");
            let s = flow.mean_stress(&mesh, &input);
            assert!(s.iter().all(|v| v.abs() < 1e-11), "mean stress {s:?}");
            eprintln!("Laplace bubble, h = {h}: rms ũ {u:e}, max |G| {g:e}, rms p {p:e} (max {pmax:e}), ∮t⊗t {tt:?}");
            us.push(u);
            gs.push(g);
            ps.push(p);
        }
        let (ou, og, op) = (orders(&us), orders(&gs), orders(&ps));
        eprintln!("spurious currents: ũ {us:?} orders {ou:?}; G {gs:?} orders {og:?}; p {ps:?} orders {op:?}");
        // Measured (docs/foam.md): rms ũ at about h^3.5, G at h⁴, rms p at h^2.4–3 (the
        // pressure error sits in the elements along the curve, where the P2 curve's
        // curvature differs from 1/r at O(h)).
        assert!(ou.iter().all(|&o| o > ORDER_U), "{ou:?}");
        assert!(og.iter().all(|&o| o > ORDER_G), "{og:?}");
        assert!(op.iter().all(|&o| o > ORDER_P), "{op:?}");
        assert!(us[2] < 1e-5 * gamma && gs[2] < 1e-5 * gamma, "{us:?} {gs:?}");
    }

    #[test]
    fn surface_tension_keeps_the_area_rate_identity_and_the_mean_stress_condition() {
        let l = skewed();
        let bubbles = [
            PeriodicBubble {
                centre: [0.25, 0.3],
                radius: 0.18,
            },
            PeriodicBubble {
                centre: [0.95, 0.75],
                radius: 0.12,
            },
        ];
        let mesh = mesh_torus(&l, &bubbles, &MeshOptions::with_h(0.04), None).unwrap();
        let pb = [2.0, 0.5];
        for gamma in [0.0, 0.3] {
            let input = PeriodicInput {
                inv_capillary: gamma,
                viscosity: 1.7,
                ..PeriodicInput::free_expansion(&pb)
            };
            let flow = solve_periodic(&mesh, &input).unwrap();
            let rates: Vec<f64> = (0..2).map(|b| flow.area_rate(&mesh, b)).collect();
            let total: f64 = rates.iter().sum();
            let cell = (flow.gradient[0] + flow.gradient[2]) * mesh.cell_area();
            let scale = rates.iter().fold(0.0f64, |a, r| a.max(r.abs()));
            eprintln!(
                "γ = {gamma}: G = {:?}, ȧ = {rates:?}, tr G |Y| − Σȧ = {:e}",
                flow.gradient,
                cell - total
            );
            assert!((cell - total).abs() < 1e-10 * scale, "{cell} vs {total}");
            let s = flow.mean_stress(&mesh, &input);
            assert!(s.iter().all(|v| v.abs() < 1e-11), "mean stress {s:?}");
            // The small bubble, above its gas pressure without tension, is below it with:
            // 0.5 < 0.3/0.12 = 2.5 (and the big one at 2 − 0.3/0.18 still grows).
            if gamma > 0.0 {
                assert!(rates[1] < 0.0 && rates[0] > 0.0, "{rates:?}");
            } else {
                assert!(rates[0] > 0.0, "{rates:?}");
            }
        }
    }

    #[test]
    fn a_dilute_bubble_with_tension_grows_or_shrinks_at_the_rate_of_its_excess_over_laplace() {
        // As the dilute test above, with P replaced by P − γ/a (the tension term of the
        // traction and of the mean stress both shift the gas pressure by the Laplace one).
        let (a, mu, gamma, side) = (0.5, 2.0, 0.6, 2.8);
        let l = Lattice::new([side, 0.0], [0.0, side]).unwrap();
        let c = [0.5 * side, 0.5 * side];
        let size = move |p: Point| {
            let (d, _) = l.nearest_image([p[0] - c[0], p[1] - c[1]]);
            0.015 + 0.1 * (d[0].hypot(d[1]) - a).max(0.0)
        };
        let mesh = mesh_torus(
            &l,
            &[PeriodicBubble { centre: c, radius: a }],
            &MeshOptions::with_h(0.4),
            Some(&size),
        )
        .unwrap();
        let phi = PI * a * a / l.area();
        for pb in [2.0, 0.5] {
            let p = [pb];
            let input = PeriodicInput {
                viscosity: mu,
                inv_capillary: gamma,
                ..PeriodicInput::free_expansion(&p)
            };
            let q = solve_periodic(&mesh, &input).unwrap().area_rate(&mesh, 0);
            let predicted = PI * a * a * (pb - gamma / a) / (mu * (1.0 - phi));
            let diff = (q / predicted - 1.0).abs();
            eprintln!(
                "dilute with tension, P = {pb}: ȧ = {q:.10}, predicted {predicted:.10}, relative difference {diff:e}"
            );
            assert!(q * predicted > 0.0 && diff < 1e-4, "{q} vs {predicted}");
        }
    }

    /// The mesh moved by `x ↦ (I + εA) x + ε d(x)`, d periodic, the lattice carried along.
    fn deformed(base: &PeriodicMesh, eps: f64) -> PeriodicMesh {
        let f = [[1.0 + 0.4 * eps, 0.25 * eps], [-0.1 * eps, 1.0 + 0.3 * eps]];
        let l = &base.lattice;
        let c = l.cross();
        let k = [[l.l2[1] / c, -l.l2[0] / c], [-l.l1[1] / c, l.l1[0] / c]];
        let map = |p: Point| {
            let a = 2.0 * PI * (k[0][0] * p[0] + k[0][1] * p[1]);
            let b = 2.0 * PI * (k[1][0] * p[0] + k[1][1] * p[1]);
            let d = [0.02 * eps * (a + b).sin(), 0.015 * eps * (a - 2.0 * b).cos()];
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

    fn two_bubbles(h: f64) -> PeriodicMesh {
        let bubbles = [
            PeriodicBubble {
                centre: [0.25, 0.3],
                radius: 0.18,
            },
            PeriodicBubble {
                centre: [0.95, 0.75],
                radius: 0.12,
            },
        ];
        mesh_torus(&skewed(), &bubbles, &MeshOptions::with_h(h), None).unwrap()
    }

    /// A smooth periodic extra stress at the stress points of `mesh`.
    fn wavy_tau(mesh: &PeriodicMesh) -> Vec<[f64; 3]> {
        let rv = ReferenceValues::new(&stress_rule());
        let mut out = Vec::new();
        for t in 0..mesh.triangles.len() {
            let x = mesh.element_nodes(t);
            for q in 0..rv.len() {
                let c = mesh.lattice.coordinates(rv.point(&x, q).0.x);
                let (a, b) = (2.0 * PI * c[0], 2.0 * PI * c[1]);
                out.push([0.2 * a.cos(), 0.1 * (a + b).sin(), 0.3 * b.sin()]);
            }
        }
        out
    }

    /// Largest difference of two flows, relative to the largest entry of `b`.
    fn flow_difference(a: &PeriodicFlow, b: &PeriodicFlow) -> f64 {
        let mut diff = 0.0f64;
        let mut scale = 0.0f64;
        for (u, v) in a.periodic_velocity.iter().zip(&b.periodic_velocity) {
            diff = diff.max((u[0] - v[0]).abs()).max((u[1] - v[1]).abs());
            scale = scale.max(v[0].abs()).max(v[1].abs());
        }
        for (p, q) in a.pressure.iter().zip(&b.pressure) {
            diff = diff.max((p - q).abs());
            scale = scale.max(q.abs());
        }
        for k in 0..3 {
            diff = diff.max((a.gradient[k] - b.gradient[k]).abs());
            scale = scale.max(b.gradient[k].abs());
        }
        diff / scale
    }

    #[test]
    fn a_kept_factor_solves_a_moved_mesh_to_the_fresh_answer_or_refactorises() {
        let base = two_bubbles(0.05);
        let pb = [1.3, 0.4];
        for gradient in [Gradient::FREE, Gradient::Prescribed([0.1, -0.05, 0.2])] {
            let mut sys = PeriodicStokesSystem::new();
            let run = |sys: &mut PeriodicStokesSystem, mesh: &PeriodicMesh, factor: Factor| {
                let tau = wavy_tau(mesh);
                let input = PeriodicInput {
                    inv_capillary: 0.2,
                    extra_stress: Some(&tau),
                    gradient,
                    ..PeriodicInput::free_expansion(&pb)
                };
                sys.solve_with(mesh, &input, factor).unwrap()
            };
            let first = run(&mut sys, &base, Factor::Fresh);
            assert_eq!(
                first,
                solve_periodic(
                    &base,
                    &PeriodicInput {
                        inv_capillary: 0.2,
                        extra_stress: Some(&wavy_tau(&base)),
                        gradient,
                        ..PeriodicInput::free_expansion(&pb)
                    }
                )
                .unwrap()
            );
            // A small move: the old factor preconditions refinement to the fresh answer.
            let small = deformed(&base, 2e-3);
            let reused = run(&mut sys, &small, Factor::Reuse);
            let fresh = run(&mut PeriodicStokesSystem::new(), &small, Factor::Fresh);
            let d = flow_difference(&reused, &fresh);
            eprintln!(
                "{gradient:?}: reused vs fresh on a moved mesh {d:e}, residual {:e}, counts {:?}",
                reused.residual,
                sys.factor_counts()
            );
            assert_eq!(sys.factor_counts(), (1, 1));
            assert!(d < 1e-8 && reused.residual < REUSE_REFINE.accept, "{d:e}");
            assert!(flow_difference(&first, &fresh) > 1e3 * d, "the move changed the flow");
            // A large move: refinement with the old factor fails, the matrix is factorised.
            let large = deformed(&base, 0.3);
            let fallback = run(&mut sys, &large, Factor::Reuse);
            let fresh = run(&mut PeriodicStokesSystem::new(), &large, Factor::Fresh);
            assert_eq!(sys.factor_counts(), (2, 1));
            assert!(flow_difference(&fallback, &fresh) < 1e-11);
        }
    }

    #[test]
    fn pressure_responses_superpose_to_the_direct_solve() {
        let mesh = two_bubbles(0.05);
        let tau = wavy_tau(&mesh);
        let pb = [1.3, 0.4];
        for gradient in [
            Gradient::Free {
                mean_stress: [0.1, 0.02, -0.05],
            },
            Gradient::Prescribed([0.1, -0.05, 0.2]),
        ] {
            let input = |p: &'static [f64]| PeriodicInput {
                inv_capillary: 0.2,
                viscosity: 1.4,
                extra_stress: Some(&tau),
                gradient,
                ..PeriodicInput::free_expansion(p)
            };
            let direct = solve_periodic(&mesh, &input(&[1.3, 0.4])).unwrap();
            let mut sys = PeriodicStokesSystem::new();
            let zero = sys.solve(&mesh, &input(&[0.0, 0.0])).unwrap();
            let responses = sys.pressure_responses(&mesh).unwrap();
            assert_eq!(responses.len(), 2);
            let mut sum = zero.clone();
            for (r, p) in responses.iter().zip(pb) {
                for (s, u) in sum.periodic_velocity.iter_mut().zip(&r.periodic_velocity) {
                    s[0] += p * u[0];
                    s[1] += p * u[1];
                }
                for (s, q) in sum.pressure.iter_mut().zip(&r.pressure) {
                    *s += p * q;
                }
                for k in 0..3 {
                    sum.gradient[k] += p * r.gradient[k];
                }
            }
            let d = flow_difference(&sum, &direct);
            eprintln!(
                "{gradient:?}: Σ P_b R_b + flow(P = 0) vs direct {d:e}; ∂G/∂P = {:?}, {:?}",
                responses[0].gradient, responses[1].gradient
            );
            assert!(d < 1e-12, "{d:e}");
            // A unit pressure in a bubble expands the cell (free G) at the rate of its area.
            if matches!(gradient, Gradient::Free { .. }) {
                for (b, r) in responses.iter().enumerate() {
                    let cell = (r.gradient[0] + r.gradient[2]) * mesh.cell_area();
                    let rates: f64 = (0..2).map(|k| r.area_rate(&mesh, k)).sum();
                    assert!(
                        cell > 0.0 && (cell - rates).abs() < 1e-10 * cell,
                        "bubble {b}: {cell} vs {rates}"
                    );
                }
            } else {
                assert!(responses.iter().all(|r| r.gradient == [0.0; 3]));
            }
        }
        // Without a solve of this mesh there is nothing to respond with.
        assert!(PeriodicStokesSystem::new().pressure_responses(&mesh).is_err());
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let l = Lattice::new([1.0, 0.0], [0.0, 1.0]).unwrap();
        let mesh = one_bubble(&l, [0.5, 0.5], 0.2, 0.2);
        let e = solve_periodic(&mesh, &PeriodicInput::free_expansion(&[]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bubble_pressure has 0 values for 1 bubbles"), "{e}");
        let e = solve_periodic(&mesh, &PeriodicInput::free_expansion(&[f64::NAN]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bubble_pressure[0] = NaN"), "{e}");
        let p = [1.0];
        let bad = PeriodicInput {
            viscosity: 0.0,
            ..PeriodicInput::free_expansion(&p)
        };
        assert!(
            solve_periodic(&mesh, &bad)
                .unwrap_err()
                .to_string()
                .contains("viscosity = 0")
        );
        let bad = PeriodicInput {
            gradient: Gradient::Prescribed([f64::INFINITY, 0.0, 0.0]),
            ..PeriodicInput::free_expansion(&p)
        };
        assert!(
            solve_periodic(&mesh, &bad)
                .unwrap_err()
                .to_string()
                .contains("gradient")
        );
        let short = [[0.0; 3]; 2];
        let bad = PeriodicInput {
            extra_stress: Some(&short),
            ..PeriodicInput::free_expansion(&p)
        };
        assert!(
            solve_periodic(&mesh, &bad)
                .unwrap_err()
                .to_string()
                .contains("extra stress")
        );
        // A hand-made inconsistent mesh is refused.
        let mut broken = mesh.clone();
        broken.shifts.pop();
        let e = solve_periodic(&broken, &PeriodicInput::free_expansion(&p))
            .unwrap_err()
            .to_string();
        assert!(e.contains("inconsistent"), "{e}");
        let mut inverted = mesh.clone();
        inverted.triangles[0].swap(1, 2);
        let e = solve_periodic(&inverted, &PeriodicInput::free_expansion(&p))
            .unwrap_err()
            .to_string();
        assert!(e.contains("inconsistent"), "{e}");
    }
}
