//! One time step of the hex problem: Stokes, mesh motion, the polymer update on
//! material points (any model and spectrum of [`crate::physics::constitutive`], through
//! [`super::polymer`]; the paper's Oldroyd-B fluid below), and conservative gas diffusion, as a linearly implicit Rosenbrock-type
//! (W-) method of order 3 with an embedded order-2 solution whose difference is the error
//! estimate.
//!
//! The step is written once for both domains of the 2-D model ([`super::cell`]): the hex
//! symmetry cell (below, in its terms: mirror offsets, ε, the trace identity and eq 22) and
//! the foam's periodic cell ([`super::periodic_cell`]: the lattice vectors, G, its own
//! identities). Where the text says ε and offsets, read G and the cell's frame.
//!
//! # The system
//!
//! The state y = (node positions x, mirror offsets, A at the material points, the gas)
//! evolves by
//!
//! ```text
//! ẋ = u(y),    Ȧ = L A + A Lᵀ − (A − I)  (eq 13, L = ∇uᵀ at the material point),
//! d/dt (M c) = −N K c + (bubble exchange),    d/dt (w_i a_i π_i) = F_i  (eqs 14, 17–19)
//! ```
//!
//! where u (and the expansion rate ε) is the Stokes solution for the current geometry,
//! A and gas pressures (eqs 12, 16 and the ε equation of docs/model.md §5,
//! [`crate::fem::stokes::StokesSystem`], [`Cell::solve`]): the velocity is an instantaneous function of the state, so the
//! kinematics and A form an ODE whose right-hand side costs one Stokes solve; the gas is
//! stiff and is integrated implicitly.
//!
//! # The stiff part: the bubbles' pressure–volume coupling
//!
//! A bubble's gas pressure depends on its own area, `π_i = G_i/(w_i a_i)` (or the global
//! balance when N = ∞), and its area grows with the pressure through the Stokes flow. Taken
//! explicitly this loop is a relaxation of rate `λ ≈ De π/(1 − β)` that caps the step near
//! rest at about `2.5/λ`, whatever the tolerance (docs/hex.md, "The bubbles'
//! pressure–volume coupling"). Its Jacobian is small and known: with `R_k` the flow of a unit
//! gas pressure on bubble k ([`Cell::responses`]), `Q = ∂P_g/∂a` and `B`
//! the bubbles' area rates of a flow ([`Cell::area_rate`]),
//!
//! ```text
//! J = R Q B          (rank = number of bubbles; in area space Λ = B R Q, nb × nb).
//! ```
//!
//! # The periodic cell's second stiff part: the geometry's own Jacobian
//!
//! In the periodic cell the films between bubbles can turn and the bubbles can move off
//! their lattice sites, which the hex cell's mirrors forbid. A stretched film carries a
//! polymer tension `β A_∥` and, between two inviscid bubbles, little viscous resistance
//! to being turned, so the network of films is a stiff elastic structure in a weak
//! viscous one: a displacement ξ of the geometry (A carried with it) is answered by a
//! velocity `J_xx ξ = ∂u/∂x · ξ` whose largest eigenvalue is large and negative (−430 at
//! t = 0.2 of the 2L:1S patch, mesh h = 0.2, where the A–flow loop's is −7). Left out of J
//! it held the step at the edge of stability, Δt ≈ 2.5/430, whatever the tolerance
//! (docs/foam.md, "The step size of a foam"). So the periodic cell's J is
//!
//! ```text
//! J = J_pv + J_xx,    J_pv = R Q B (above),    J_xx ξ = (u(x + εξ, Ã) − u(x, Ã))/ε,
//! ```
//!
//! the second applied without being formed: each application is a Stokes solve on the
//! geometry moved by εξ (ε a displacement of 1e-5 of the cell), with the stresses carried
//! by the deformation, refined from the step's factor. The stage equation
//! `(I − γhJ) Kᵢ = f(Yᵢ) + hJ Σⱼ γᵢⱼ Kⱼ` is written for `Mᵢ = γKᵢ + Pᵢ`, `Pᵢ = Σⱼ γᵢⱼ Kⱼ`,
//! as `(I − γhJ) Mᵢ = γ f(Yᵢ) + Pᵢ`, and solved by GCR ([`crate::ode::krylov`]) to a
//! relative residual of 1e-8; the four stages share the operator, so the later ones start
//! from the directions the first found (the large eigenvalues of J are few: 6–32
//! applications per step for the 2L:1S patch at h = 0.2, 9–44 for a 32-bubble foam at
//! h = 0.25). The W-method keeps its order with this J as with
//! any other. A step whose stage equation GCR cannot solve fails and is retried shorter.
//!
//! For the same reason the periodic cell integrates A in the frame of the step's start
//! ([`Cell::FREE_FILMS`]): the stage values are `Ã = F⁻¹ A F⁻ᵀ`, F the deformation
//! gradient of the mesh since the start, whose rate is the relaxation alone pulled back,
//! `F⁻¹ (−R(A)/λ) F⁻ᵀ`, and the stage stress is `F Ã Fᵀ`: it moves with the stage
//! geometry, so `J_xx` at fixed Ã is the objective response of the films. The hex cell
//! keeps the spatial A and J_pv alone (its results are unchanged to the bit).
//!
//! # The step from tⁿ to tⁿ + h
//!
//! **Kinematics: ROS34PW2 as a W-method** (Rang and Angermann; the tableau of
//! [`crate::ode::rosenbrock`], whose order conditions hold for any J), with J above frozen
//! at the start of the step and acting on the geometry only:
//!
//! ```text
//! Yᵢ = yⁿ + h Σⱼ aᵢⱼ Kⱼ,    (I − γhJ) Kᵢ = f(Yᵢ) + hJ Σⱼ γᵢⱼ Kⱼ,
//! yⁿ⁺¹ = yⁿ + h Σ bᵢ Kᵢ,     ŷ = yⁿ + h Σ b̂ᵢ Kᵢ   (second order).
//! ```
//!
//! Because J = R Q B, the stage equation is solved in area space: `ζᵢ = B Kᵢ` from
//! `(I − γhΛ) ζᵢ = B f(Yᵢ) + hΛ Σ γᵢⱼ ζⱼ` (nb × nb), then
//! `Kᵢ = f(Yᵢ) + Σₖ cₖ Rₖ` with the pressure increments `c = h Q (γ ζᵢ + Σ γᵢⱼ ζⱼ)`. Each stage
//! costs one Stokes solve (the first factorises; the others refine with that factor,
//! [`Factor::Reuse`]) and the responses R cost nb more right-hand sides of the first.
//!
//! **The stage solves.** The Stokes system is bordered by the expansion unknown ε:
//!
//! ```text
//! [K  k_ε; k_εᵀ  k_εε] (w, ε) = (b, f_ε).
//! ```
//!
//! The first stage factorises `K = F` and eliminates ε through two solves with F (b and
//! `k_ε`) and the Schur complement `s = k_εε − k_εᵀ F⁻¹ k_ε`. A later stage has the matrix
//! of its own geometry; it is solved by refinement `x ← x + P⁻¹ (rhs − A x)` on the whole
//! bordered system A, with P the block factorisation of the first stage's bordered matrix
//! (F, its `k_ε`, `z = F⁻¹ k_ε` and s, kept): `P⁻¹ (r, ρ) = (y − δ z, δ)`, `y = F⁻¹ r`,
//! `δ = (ρ − k_εᵀ y)/s`. One solve with F per correction, where refining the two columns of
//! the Schur route needs two; the rate, `‖I − P⁻¹A‖`, is the stage's strain, as before.
//! Refinement stops at a relative residual of 1e-10 of the bordered system.
//!
//! **Why every step factorises.** The order conditions of a W-method hold for any J, so a
//! step could start from an earlier step's factor and responses (same connectivity), with
//! stage 1 refined like the others. Measured on the default run, it does not pay: a factor
//! one or more steps old preconditions slowly (its error is a whole step's strain, not a
//! stage's), so a step that reused took 30–36 corrections over its four solves, where one
//! that factorised took 15–25 (the first stage, which the identity check needs refined
//! to 1e-12 or below, 1–2 of them); a factorisation costs about twelve corrections of
//! two columns (measured before the bordered refinement above, with the Schur route). Kept
//! R moreover moves the step's result by the size of the time error (the default run's
//! area ratio by 3e-5), not of the solver tolerance, and R recomputed by refinement
//! against the current matrix would cost three more columns of corrections (docs/hex.md).
//!
//! **A.** The relaxation `−(A − I)` is the A rows' part of J (`−I`), so the stage rates
//! are `Kᴬᵢ = (f_A(Yᵢ) − h Σ γᵢⱼ Kᴬⱼ)/(1 + γh)` with `f_A = L A + A Lᵀ − (A − I)` at the
//! stage's own flow; stage values of A only feed the stage Stokes solves. (Another fluid:
//! one A per mode, `f_A = L A + A Lᵀ − R(A)/λ_i`, A_zz for FENE-P, and the A rows'
//! Jacobian the approximation `−(s_i/λ_i) I` of [`super::polymer`], so the division is by
//! `1 + γh s_i/λ_i`; the SPD safeguard is the model's own update from the deformation,
//! [`Polymer::fallback`], and a stage beyond a FENE bound refuses the step.) The propagated A
//! is the method's combination `Aⁿ + h Σ bᵢ Kᴬᵢ` at every material point where that is SPD;
//! where it is not (a step too long for a polynomial to follow an exponential stretch) the
//! point takes [`advance_deformed`](crate::physics::oldroyd_b::advance_deformed), the exact solution in the frame of the step's start
//! with the deformation gradient `F = ∂xⁿ⁺¹/∂xⁿ` of the mesh's motion and the start
//! gradient: third order and SPD for any h, so Aⁿ⁺¹ is SPD for any h (an inverted element
//! stops the step). The embedded A is the `b̂` combination.
//!
//! **The fluid area** is an invariant of the semi-discrete flow but not of a finite step
//! (the cell's area is nonlinear in the nodes, and the frozen responses are
//! divergence-free on the start mesh only): the step ends with the dilation of the cell
//! about its lattice centre that restores it exactly, an O(h⁴) projection. The error
//! estimate uses the positions before it.
//!
//! **Gas.** The stage Stokes solves need only the bubbles' gas pressures. With N finite each
//! bubble's gas content `G_i = w_i a_i π_i` is extrapolated from its rate (`F = dG/dt`,
//! known exactly from the previous implicit steps, linear in t when two are known) and
//! divided by the stage's bubble area, so the stage pressure sees the bubble's expansion
//! exactly; with N = ∞ the pressure is the instantaneous balance on the stage geometry. The
//! propagated gas is one variable-step BDF2 step (backward Euler on the first step and after a
//! remesh) on the final mesh, in conservative form, so total gas is conserved to round-off
//! whatever the step (see [`crate::fem::diffusion`]). Its error estimate is the difference
//! between the implicit π and the extrapolated one (Milne's device).
//!
//! **Error estimate**: the largest of the differences between the third- and second-order
//! node positions (relative to the cell size), A (relative to 1 + |A|), and π. It is
//! O(h³), so the run loop scales the step by (tol/err)^{1/3} ([`StepReport::order`]).

use super::cell::{self, Cell, Flow, Grad, SymmetryCell};
use super::polymer::Polymer;
use super::state::{CellState, Sym2};
use crate::fem::diffusion::{
    ArcCondition, DiffusionError, DiffusionForcing, DiffusionStep, DiffusionSystem, mass_action,
};
use crate::fem::mesh::Mesh;
use crate::fem::stokes::{Factor, StokesError, StokesParams, StokesSystem};
use crate::geom::sym2::{self, congruence};
use crate::ode::krylov::{Gcr, KrylovVector};
use crate::ode::linalg::DenseLu;
use crate::ode::rosenbrock as ros;
use crate::physics::gas::GasLaw;
use crate::physics::params::Dimensionless;

/// Stages of the W-method (ROS34PW2).
const STAGES: usize = 4;

/// Stage time of stage `i`, in units of the step: `Σⱼ aᵢⱼ`.
fn stage_time(i: usize) -> f64 {
    ros::A[i].iter().sum()
}
/// The identity defects are relative to the size of their terms, but at least this fraction
/// of their size at the initial state: near rest (Fig. 4 to t = 100) both sides of both
/// identities fall to 1e-15 of their initial size, and their difference, the solver's
/// relative residual (1e-12 with a reused factor) times the initial size, would read as
/// a relative defect of order 1.
pub const IDENTITY_FLOOR: f64 = 1e-6;

/// Order of the error estimate: err = O(h^(ORDER + 1)).
pub const ORDER: u32 = 2;

/// Errors of a step.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// The Stokes solve failed (including an inverted element).
    #[error(transparent)]
    Stokes(#[from] StokesError),
    /// The diffusion solve failed.
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
    /// The moved mesh has an inverted element.
    #[error("element {element} inverted during the step (det J = {det:e})")]
    Inverted {
        /// Element.
        element: usize,
        /// Smallest det J.
        det: f64,
    },
    /// A lost positive definiteness (cannot happen with the exact update unless the input was bad).
    #[error("A is not positive definite at material point {point} (smallest eigenvalue {value:e})")]
    NotPositiveDefinite {
        /// Index of the quadrature point.
        point: usize,
        /// Its smallest eigenvalue.
        value: f64,
    },
    /// The step changed the fluid area so much that restoring it would scale the cell by
    /// more than 10 % (a step far too long; the run loop retries a shorter one).
    #[error("the step changed the fluid area so much that restoring it scales the cell by {dilation}")]
    FluidArea {
        /// The dilation that would restore the fluid area.
        dilation: f64,
    },
    /// A state of A the model cannot hold (`trA ≥ L²` for the FENE models, or A_zz ≤ 0)
    /// at a stage or after the step: the run loop retries a shorter step.
    #[error("A leaves the states the model can hold at entry {point} (point and mode)")]
    Inadmissible {
        /// Index of the entry (mode × points + point).
        point: usize,
    },
    /// A non-finite value appeared.
    #[error("non-finite {0} after the step")]
    NonFinite(&'static str),
    /// The Krylov solve of a stage equation did not converge (the periodic cell's
    /// geometry block; the run loop retries a shorter step).
    #[error("the stage equation's Krylov solve reached a relative residual of {residual:e} only")]
    Krylov {
        /// The relative residual reached.
        residual: f64,
    },
}

/// History of the previous accepted step (for BDF2 diffusion); part of a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct History {
    /// `M c` at the start of the previous step, on its mesh.
    pub mc: Vec<f64>,
    /// Bubble gas contents at the start of the previous step.
    pub gas: Vec<f64>,
    /// The previous step's Δt.
    pub dt: f64,
}

/// The rates `F_i = dG_i/dt` of the bubbles' gas contents at the ends of the last (up to
/// two) accepted steps, newest last, from the implicit gas equations themselves: what the
/// stage pressures are extrapolated from. Unlike [`History`] they survive a remesh (the
/// transfer keeps every bubble's gas content), and they are part of a checkpoint.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GasRates {
    /// `(t, F)` pairs.
    pub points: Vec<(f64, Vec<f64>)>,
}

impl GasRates {
    /// Gas content of bubble `b` at `t0 + s` from its content `g0` at `t0`: the rate
    /// integrated, linear in t when two rates are known and not too far apart.
    fn extrapolate(&self, b: usize, g0: f64, t0: f64, s: f64) -> f64 {
        match self.points.as_slice() {
            [] => g0,
            [.., (t1, f1)] if (t1 - t0).abs() > 1e-12 * t0.abs().max(1.0) => {
                // The newest rate is not at the start of this step (cannot happen in a
                // run; be safe): use no rate at all.
                let _ = f1;
                g0
            }
            [(ta, fa), (tb, fb)] if usable_spacing(tb - ta, s) => {
                let slope = (fb[b] - fa[b]) / (tb - ta);
                g0 + s * fb[b] + 0.5 * s * s * slope
            }
            [.., (_, f)] => g0 + s * f[b],
        }
    }

    fn push(&mut self, t: f64, f: Vec<f64>) {
        self.points.push((t, f));
        if self.points.len() > 2 {
            self.points.remove(0);
        }
    }
}

/// A slope from points `dt_prev` apart is used over `s` only when the two are comparable:
/// far outside, the extrapolation amplifies the rates' own errors.
fn usable_spacing(dt_prev: f64, s: f64) -> bool {
    dt_prev > 0.0 && s <= 5.0 * dt_prev
}

/// What one step reports besides the new state.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Error estimate (dimensionless, compare with the tolerance); O(h^(order+1)).
    pub error: f64,
    /// Order of the embedded solution the estimate compares with ([`ORDER`]).
    pub order: u32,
    /// Expansion rate at the start of the step.
    pub expansion_rate: f64,
    /// Velocity at the start of the step (for output).
    pub velocity: Vec<[f64; 2]>,
    /// Pressure at the start of the step.
    pub pressure: Vec<f64>,
    /// Relative defect of the trace identity and eq (22) of the step's first (factorised) Stokes solve.
    pub identity_defect: f64,
    /// Per bubble, the relative difference `|ã_i − â_i|/ã_i` between its area in the
    /// third-order and in the embedded second-order geometry: the step's contribution to
    /// the run's time-error estimate of the areas.
    pub area_error: Vec<f64>,
    /// Seconds in Stokes, diffusion, and the rest.
    pub seconds: [f64; 3],
}

/// The time stepper of a cell `C`: the operators of one mesh connectivity.
pub struct Stepper<C: Cell = SymmetryCell> {
    /// The cell: its mesh (whose geometry is overwritten from the state at each stage) and
    /// Stokes operator.
    cell: C,
    diffusion: Option<DiffusionSystem>,
    history: Option<History>,
    rates: GasRates,
    pending: Option<(Option<History>, Option<Vec<f64>>)>,
    fluid: Dimensionless,
    gas: GasLaw,
    /// Total gas at the start (N = ∞ mode keeps it exactly).
    total_gas: f64,
    /// [`Stepper::identity_scales`] of the initial state (0 until set).
    identity_scales: [f64; 2],
    /// Length scale of the error estimate on node positions (the initial cell size).
    mesh_size: f64,
    /// Stokes solves since the last [`Stepper::take_solves`].
    solves: usize,
    /// Material points (and modes) whose A came from the SPD update of the deformation
    /// ([`Polymer::fallback`], module docs), so far.
    spd_fallbacks: usize,
    /// The polymer: model and modes.
    polymer: Polymer,
}

/// One stage of the W-method: the Stokes solution at the stage, `f(Yᵢ)`, and the stage
/// slope `Kᵢ` of the geometry it gives (module docs).
struct Stage {
    /// The flow at the stage state (velocity, pressure, G): `f(Yᵢ)`.
    solution: Flow,
    /// Velocity gradients of that flow at the material points.
    grads: Vec<Grad>,
    /// `L A + A Lᵀ − R(A)/λ` at the stage's A and those gradients, per mode and point
    /// (for the paper's fluid `L A + A Lᵀ − (A − I)`).
    a_rates: Vec<Sym2>,
    /// `−R_zz/λ` of each entry, when A_zz is stored (FENE-P).
    zz_rates: Vec<f64>,
    /// The slope `Kᵢ` of the nodes: the flow plus the pressure responses `Σ cₖ Rₖ`.
    velocity: Vec<[f64; 2]>,
    /// The frame's rates of the slope (hex: the mirror offsets' `ε·offset`).
    frame_rates: Vec<f64>,
    /// `ζᵢ = B Kᵢ`: the bubbles' area rates of the slope (at the start geometry).
    area_rates: Vec<f64>,
}

/// The frozen Jacobian of the pressure–volume coupling over one step (module docs).
struct Coupling<C: Cell> {
    /// `Rₖ`: the flow of a unit gas pressure on bubble k at the start geometry.
    responses: Vec<Flow>,
    /// `Q = ∂P_g/∂a` (row-major, nb × nb).
    q: Vec<f64>,
    /// `Λ = B R Q` (row-major, nb × nb).
    lambda: Vec<f64>,
    /// `I − γhΛ`, factorised once: the same stage matrix for every stage of the step.
    stage_matrix: DenseLu,
    /// The A rows' Jacobian `−s/λ` of each entry (point and mode) at the start of the
    /// step, as `s/λ` ([`Polymer::stiffness`]).
    stiffness: Vec<f64>,
    /// The start geometry, on which `B` (the area rates) is evaluated, and its frame.
    mesh: C::Mesh,
    start_frame: Vec<f64>,
}

impl<C: Cell> Coupling<C> {
    /// `B` of `flow`: the bubbles' whole-area rates at the start geometry.
    fn area_rates(&self, flow: &Flow) -> Vec<f64> {
        (0..self.responses.len())
            .map(|b| C::area_rate(&self.mesh, b, flow))
            .collect()
    }
}

/// `A ← F A Fᵀ` at every entry of `a` (modes after modes), F of its material point.
fn push_forward(a: &mut [Sym2], f: &[Grad]) {
    let n = f.len();
    for (k, a) in a.iter_mut().enumerate() {
        *a = congruence(&f[k % n], a);
    }
}

/// `m v` for a row-major square matrix.
fn mat_vec(m: &[f64], v: &[f64]) -> Vec<f64> {
    let n = v.len();
    (0..n).map(|i| (0..n).map(|j| m[i * n + j] * v[j]).sum()).collect()
}

impl Stepper<SymmetryCell> {
    /// The stepper of the hex cell on `mesh` ([`Stepper::on`]).
    pub fn new(mesh: Mesh, fluid: Dimensionless, polymer: Polymer, state: &CellState) -> Self {
        Self::on(mesh, fluid, polymer, state)
    }
}

impl<C: Cell> Stepper<C> {
    /// Operators for `mesh` of cell `C`, fluid `fluid`, at `state`. The total gas to
    /// conserve and the length scale of the error estimate are taken from `state` (call
    /// [`Stepper::set_reference`] to carry a run's values across a remesh or a resume).
    pub fn on(mesh: C::Mesh, fluid: Dimensionless, polymer: Polymer, state: &CellState) -> Self {
        let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
        let diffusion = (!state.c.is_empty()).then(|| DiffusionSystem::new(&mesh));
        let params = StokesParams {
            de: fluid.de,
            beta: fluid.beta,
            inv_capillary: fluid.inv_capillary(),
        };
        let mut s = Self {
            cell: C::new(mesh, params),
            diffusion,
            history: None,
            rates: GasRates::default(),
            pending: None,
            fluid,
            gas,
            total_gas: 0.0,
            identity_scales: [0.0; 2],
            mesh_size: 1.0,
            solves: 0,
            spd_fallbacks: 0,
            polymer,
        };
        C::apply(state, s.cell.mesh_mut());
        s.total_gas = super::state::diagnostics_of::<C>(s.cell.mesh(), state, &gas).gas;
        let (lo, hi) = C::nodes(s.cell.mesh())
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
        s.mesh_size = ((hi[0] - lo[0]).hypot(hi[1] - lo[1]) / state.scale).max(1e-300);
        s
    }

    /// The mesh, with the geometry of the last state the stepper looked at.
    pub fn mesh(&self) -> &C::Mesh {
        self.cell.mesh()
    }

    /// Total gas the run conserves.
    pub fn total_gas(&self) -> f64 {
        self.total_gas
    }

    /// Length scale of the error estimate on node positions.
    pub fn length_scale(&self) -> f64 {
        self.mesh_size
    }

    /// Use the run's total gas, length scale and identity scales ([`Stepper::identity_scales`]
    /// of the initial state; after a remesh or on resume).
    pub fn set_reference(&mut self, total_gas: f64, length_scale: f64, identity_scales: [f64; 2]) {
        self.total_gas = total_gas;
        self.mesh_size = length_scale;
        self.identity_scales = identity_scales;
    }

    /// The size of the terms of the trace identity and of eq (22) for the flow at `state`
    /// ([`Cell::solve`]; the hex cell's [`crate::fem::stokes::Identities::scales`]): taken at the initial state, they scale the run's identity
    /// defects once the terms themselves fade (at rest, [`IDENTITY_FLOOR`]).
    pub fn identity_scales(&mut self, state: &CellState) -> Result<[f64; 2], StepError> {
        Ok(self.stokes(state, Factor::Fresh, true)?.2)
    }

    /// The fluid parameters.
    pub fn fluid(&self) -> &Dimensionless {
        &self.fluid
    }

    /// Forget the BDF history (after a remesh or a rejected step that changed Δt a lot).
    pub fn reset_history(&mut self) {
        self.history = None;
    }

    /// The flow at `state`, and with `check` the defect of the cell's identities and the
    /// size of their terms (0 without).
    fn stokes(&mut self, state: &CellState, factor: Factor, check: bool) -> Result<(Flow, f64, [f64; 2]), StepError> {
        C::apply(state, self.cell.mesh_mut());
        if let Some((element, det)) = cell::min_det(self.cell.mesh()) {
            return Err(StepError::Inverted { element, det });
        }
        let pg: Vec<f64> = state.pi.iter().map(|&p| self.gas.excess(p)).collect();
        let tau = self.polymer.stress(&state.a, &state.zz);
        self.solves += 1;
        let floor = self.identity_scales.map(|s| IDENTITY_FLOOR * s);
        Ok(self.cell.solve(&pg, &tau, factor, check.then_some(floor))?)
    }

    /// The flow at the stage state `state`: a stage whose slope is that flow until
    /// [`Stepper::couple`] adds the pressure responses; the identities are checked on the
    /// first stage's solve only (a fresh factorisation: the step's `identity_defect`).
    fn solve_stage(
        &mut self,
        state: &CellState,
        factor: Factor,
        pull_back: Option<&[Grad]>,
    ) -> Result<(Stage, f64), StepError> {
        let check = matches!(factor, Factor::Fresh);
        let (solution, defect, _) = self.stokes(state, factor, check)?;
        let grads = cell::gradients::<C>(
            self.cell.mesh(),
            &solution.velocity,
            C::velocity_jump(&solution.gradient).as_ref(),
        );
        let n = grads.len();
        let (a_rates, zz_rates) = self.rates(state, &grads, pull_back);
        debug_assert_eq!(state.a.len(), n * self.polymer.n_modes());
        let velocity = solution.velocity.clone();
        let frame_rates = C::frame_rates(&solution.gradient, &state.frame);
        Ok((
            Stage {
                solution,
                grads,
                a_rates,
                zz_rates,
                velocity,
                frame_rates,
                area_rates: Vec::new(),
            },
            defect,
        ))
    }

    /// Complete stage `i` (0-based; `stages` are the earlier ones): solve the area-space
    /// stage equation `(I − γhΛ) ζᵢ = B f(Yᵢ) + hΛ Σⱼ γᵢⱼ ζⱼ` and add the pressure responses
    /// `Σₖ cₖ Rₖ`, `c = h Q (γ ζᵢ + Σⱼ γᵢⱼ ζⱼ)`, to the slope (module docs).
    fn couple(stage: &mut Stage, stages: &[Stage], coupling: &Coupling<C>, h: f64) {
        let i = stages.len();
        let nb = coupling.responses.len();
        let gamma = ros::GAMMA;
        let past: Vec<f64> = (0..nb)
            .map(|b| {
                stages
                    .iter()
                    .enumerate()
                    .map(|(j, s)| ros::G[i][j] * s.area_rates[b])
                    .sum()
            })
            .collect();
        let lp = mat_vec(&coupling.lambda, &past);
        let mut zeta: Vec<f64> = coupling
            .area_rates(&stage.solution)
            .iter()
            .zip(&lp)
            .map(|(z, l)| z + h * l)
            .collect();
        coupling.stage_matrix.solve(&mut zeta);
        let increments: Vec<f64> = (0..nb).map(|b| h * (gamma * zeta[b] + past[b])).collect();
        let dp = mat_vec(&coupling.q, &increments);
        let mut g = [[0.0; 2]; 2];
        for (r, p) in coupling.responses.iter().zip(&dp) {
            for (v, rv) in stage.velocity.iter_mut().zip(&r.velocity) {
                v[0] += p * rv[0];
                v[1] += p * rv[1];
            }
            for (gi, ri) in g.iter_mut().zip(&r.gradient) {
                gi[0] += p * ri[0];
                gi[1] += p * ri[1];
            }
        }
        // The responses move the frame as it was at the start (the hex cell's boundary
        // condition is u·n = ε d on the start geometry, so the nodes stay on the mirrors;
        // the torus's jump is G L with the start L).
        for (rate, d) in stage
            .frame_rates
            .iter_mut()
            .zip(C::frame_rates(&g, &coupling.start_frame))
        {
            *rate += d;
        }
        stage.area_rates = zeta;
        Self::relax(stage, stages, coupling, h);
    }

    /// The A rows of stage `i` (`stages` the earlier ones). The relaxation of A is the A
    /// rows' part of J, `−(s/λ) I` per point and mode (exactly −I for the paper's fluid,
    /// approximately otherwise: [`Polymer`]): linearly implicit, so the step is not limited
    /// by it near rest. `Kᴬᵢ = (f_A(Yᵢ) − h (s/λ) Σⱼ γᵢⱼ Kᴬⱼ)/(1 + γh s/λ)`.
    fn relax(stage: &mut Stage, stages: &[Stage], coupling: &Coupling<C>, h: f64) {
        let stiffness = &coupling.stiffness;
        let i = stages.len();
        let gamma = ros::GAMMA;
        for (q, r) in stage.a_rates.iter_mut().enumerate() {
            let scale = 1.0 / (1.0 + gamma * h * stiffness[q]);
            for k in 0..3 {
                let past: f64 = stages
                    .iter()
                    .enumerate()
                    .map(|(j, s)| ros::G[i][j] * s.a_rates[q][k])
                    .sum();
                r[k] = scale * (r[k] - h * stiffness[q] * past);
            }
        }
        for (q, r) in stage.zz_rates.iter_mut().enumerate() {
            let scale = 1.0 / (1.0 + gamma * h * stiffness[q]);
            let past: f64 = stages
                .iter()
                .enumerate()
                .map(|(j, s)| ros::G[i][j] * s.zz_rates[q])
                .sum();
            *r = scale * (*r - h * stiffness[q] * past);
        }
    }

    /// The rates of every mode at every material point of `state` in the gradients `grads`
    /// (one per point): `(A rates, A_zz rates)`, the second empty unless A_zz is stored.
    /// In a cell that integrates A in the frame of the step's start ([`Cell::FREE_FILMS`])
    /// they are the rates of `Ã = F⁻¹ A F⁻ᵀ`, the relaxation alone pulled back,
    /// `F⁻¹ (−R(A)/λ) F⁻ᵀ`, with `pull_back` the `F⁻¹` of the stage (none at the start,
    /// where F = I).
    fn rates(&self, state: &CellState, grads: &[Grad], pull_back: Option<&[Grad]>) -> (Vec<Sym2>, Vec<f64>) {
        let n = grads.len();
        let p = &self.polymer;
        let mut a_rates = Vec::with_capacity(state.a.len());
        let mut zz_rates = Vec::with_capacity(state.zz.len());
        let still = [[0.0; 2]; 2];
        for (k, a) in state.a.iter().enumerate() {
            let l = if C::FREE_FILMS { &still } else { &grads[k % n] };
            let (mut r, rz) = p.model.rate_planar(p.lambda(k, n), a, Polymer::zz(&state.zz, k), l);
            if let Some(f) = pull_back {
                r = congruence(&f[k % n], &r);
            }
            a_rates.push(r);
            if !state.zz.is_empty() {
                zz_rates.push(rz);
            }
        }
        (a_rates, zz_rates)
    }

    /// The frozen Jacobian of the pressure–volume coupling at `state` (whose flow was just
    /// solved with a fresh factorisation, so the responses reuse it exactly), and the stage
    /// matrix `I − γhΛ` of a step of `h`.
    fn coupling(&mut self, state: &CellState, h: f64) -> Result<Coupling<C>, StepError> {
        C::apply(state, self.cell.mesh_mut());
        let responses = self.cell.responses()?;
        let nb = responses.len();
        let mesh = self.cell.mesh();
        let areas: Vec<f64> = (0..nb).map(|b| C::bubble_area(mesh, b)).collect();
        // dP_g/dπ of the gas law (P_g is affine in the absolute pressure π).
        let slope = self.gas.excess(1.0) - self.gas.excess(0.0);
        let mut q = vec![0.0; nb * nb];
        if self.diffusion.is_none() {
            // π = G / (Σ w_j a_j + Φ A_f) for every bubble.
            let weights: Vec<f64> = (0..nb).map(|b| C::weight(mesh, b)).collect();
            let d: f64 = (0..nb).map(|b| weights[b] * areas[b]).sum::<f64>() + self.gas.phi * C::fluid_area(mesh);
            for i in 0..nb {
                for j in 0..nb {
                    q[i * nb + j] = -slope * state.pi[i] * weights[j] / d;
                }
            }
        } else {
            // π_i = G_i / (w_i a_i).
            for b in 0..nb {
                q[b * nb + b] = -slope * state.pi[b] / areas[b];
            }
        }
        let n = state.a.len() / self.polymer.n_modes();
        let stiffness = state
            .a
            .iter()
            .enumerate()
            .map(|(k, a)| self.polymer.stiffness(k, n, a, Polymer::zz(&state.zz, k)))
            .collect();
        let coupling = Coupling {
            q,
            lambda: Vec::new(),
            stage_matrix: DenseLu::default(),
            stiffness,
            mesh: mesh.clone(),
            start_frame: state.frame.clone(),
            responses,
        };
        // Λ = (B R) Q.
        let mut br = vec![0.0; nb * nb];
        for (k, r) in coupling.responses.iter().enumerate() {
            for (j, z) in coupling.area_rates(r).into_iter().enumerate() {
                br[j * nb + k] = z;
            }
        }
        let lambda: Vec<f64> = (0..nb * nb)
            .map(|k| {
                let (i, j) = (k / nb, k % nb);
                (0..nb).map(|m| br[i * nb + m] * coupling.q[m * nb + j]).sum()
            })
            .collect();
        if coupling.q.iter().chain(&lambda).any(|v| !v.is_finite()) {
            return Err(StepError::NonFinite("pressure–volume coupling"));
        }
        let w = (0..nb * nb)
            .map(|k| f64::from(u8::from(k / nb == k % nb)) - h * ros::GAMMA * lambda[k])
            .collect();
        let stage_matrix = DenseLu::factor(w, nb).ok_or(StepError::NonFinite("pressure–volume coupling matrix"))?;
        Ok(Coupling {
            lambda,
            stage_matrix,
            ..coupling
        })
    }

    /// The geometry `xⁿ + h Σ w_k K_k` (nodes, frame, and with them the lattice scale and
    /// the bubble centres, [`Cell::follow_frame`]); A and the gas as in `start`.
    fn moved(&self, start: &CellState, stages: &[Stage], w: &[f64], h: f64) -> CellState {
        let mut s = start.clone();
        for (k, x) in s.nodes.iter_mut().enumerate() {
            for (sl, wk) in stages.iter().zip(w) {
                let v = sl.velocity[k];
                x[0] += h * wk * v[0];
                x[1] += h * wk * v[1];
            }
        }
        for (k, f) in s.frame.iter_mut().enumerate() {
            // (A hex side that is not a mirror has the value 0 and the rates 0: it stays 0.)
            *f += h * stages.iter().zip(w).map(|(sl, wk)| wk * sl.frame_rates[k]).sum::<f64>();
        }
        C::follow_frame(&mut s, &start.frame);
        s
    }

    /// `Aⁿ + h Σ w_k (rate of A)_k` at every material point (the stage and embedded A).
    fn combined_a(start: &CellState, stages: &[Stage], w: &[f64], h: f64) -> Vec<Sym2> {
        let mut a = start.a.clone();
        for (q, a) in a.iter_mut().enumerate() {
            for (sl, wk) in stages.iter().zip(w) {
                let r = sl.a_rates[q];
                for i in 0..3 {
                    a[i] += h * wk * r[i];
                }
            }
        }
        a
    }

    /// The same combination of A_zz (empty when it is not stored).
    fn combined_zz(start: &CellState, stages: &[Stage], w: &[f64], h: f64) -> Vec<f64> {
        let mut zz = start.zz.clone();
        for (q, z) in zz.iter_mut().enumerate() {
            for (sl, wk) in stages.iter().zip(w) {
                *z += h * wk * sl.zz_rates[q];
            }
        }
        zz
    }

    /// Stage state `Yᵢ = yⁿ + h Σ aᵢⱼ Kⱼ` in the geometry and in A, with the gas pressures
    /// the stage's Stokes solve needs (module docs).
    ///
    /// In a cell that integrates A in the frame of the step's start ([`Cell::FREE_FILMS`])
    /// the combination is `Ã`, and the stage's A is `F Ã Fᵀ` with F the deformation
    /// gradient of the stage geometry from the start; the second value is then `F⁻¹` at
    /// every material point, for the stage's rates.
    fn stage(
        &mut self,
        start: &CellState,
        gas0: &[f64],
        stages: &[Stage],
        mesh: &C::Mesh,
        h: f64,
    ) -> Result<(CellState, Option<Vec<Grad>>), StepError> {
        let i = stages.len();
        let c = stage_time(i);
        let w = &ros::A[i][..i];
        let mut s = self.moved(start, stages, w, h);
        s.t = start.t + c * h;
        s.a = Self::combined_a(start, stages, w, h);
        s.zz = Self::combined_zz(start, stages, w, h);
        let pull_back = if C::FREE_FILMS {
            let f = Self::deformation(mesh, start, &s);
            push_forward(&mut s.a, &f);
            let inverse = f
                .iter()
                .enumerate()
                .map(|(element, f)| {
                    sym2::inverse(f).ok_or(StepError::Inverted {
                        element: element / StokesSystem::stress_rule().len(),
                        det: f[0][0] * f[1][1] - f[0][1] * f[1][0],
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            Some(inverse)
        } else {
            None
        };
        if self.polymer.bounded()
            && let Some(point) = (0..s.a.len()).find(|&k| !self.polymer.admissible(&s.a[k], Polymer::zz(&s.zz, k)))
        {
            // A stage beyond the FENE bound has no finite stress: a shorter step.
            return Err(StepError::Inadmissible { point });
        }
        C::apply(&s, self.cell.mesh_mut());
        let nb = s.pi.len();
        let areas: Vec<f64> = (0..nb).map(|b| C::bubble_area(self.cell.mesh(), b)).collect();
        if self.diffusion.is_none() {
            let bubbles: f64 = (0..nb).map(|b| C::weight(self.cell.mesh(), b) * areas[b]).sum();
            let pi = self.total_gas / (bubbles + self.gas.phi * C::fluid_area(self.cell.mesh()));
            s.pi = vec![pi; nb];
        } else {
            s.pi = (0..nb)
                .map(|b| {
                    self.rates.extrapolate(b, gas0[b], start.t, c * h) / (C::weight(self.cell.mesh(), b) * areas[b])
                })
                .collect();
        }
        Ok((s, pull_back))
    }

    /// The deformation gradient `F = ∂x/∂xⁿ` of the geometry of `moved` from that of
    /// `start` at every material point of `mesh` (the start geometry).
    fn deformation(mesh: &C::Mesh, start: &CellState, moved: &CellState) -> Vec<Grad> {
        let jump = C::deformation_jump(&start.frame, &moved.frame);
        cell::gradients::<C>(mesh, &moved.nodes, jump.as_ref())
    }

    /// What the gas step needs from the start of the step, on its mesh: `M c` and the
    /// bubble gas contents (computed once per step).
    fn start_of_step(&mut self, state: &CellState) -> (Vec<f64>, Vec<f64>) {
        C::apply(state, self.cell.mesh_mut());
        let nb = state.pi.len();
        let gas = (0..nb)
            .map(|b| C::weight(self.cell.mesh(), b) * C::bubble_area(self.cell.mesh(), b) * state.pi[b])
            .collect();
        let mc = if self.diffusion.is_some() {
            mass_action(self.cell.mesh(), &state.c)
        } else {
            Vec::new()
        };
        (mc, gas)
    }

    /// Gas on the mesh of `new` (geometry already moved) from the start of the step
    /// `(mc_old, g_old)` ([`Stepper::start_of_step`]) over `dt`: variable-step BDF2 when the
    /// history allows, else backward Euler. Returns the history this step leaves and the
    /// bubbles' gas rates `F = (a₀ Gⁿ⁺¹ + Σ a_k Gⁿ⁺¹⁻ᵏ)/Δt` at the new time (`None` for N = ∞).
    #[allow(clippy::type_complexity)]
    fn gas_step(
        &mut self,
        (mc_old, g_old): &(Vec<f64>, Vec<f64>),
        new: &mut CellState,
        dt: f64,
    ) -> Result<(Option<History>, Option<Vec<f64>>), StepError> {
        let nb = new.pi.len();
        C::apply(new, self.cell.mesh_mut());
        let areas: Vec<f64> = (0..nb).map(|b| C::bubble_area(self.cell.mesh(), b)).collect();
        let Some(diffusion) = self.diffusion.as_mut() else {
            // N = ∞: one uniform π with c = Φπ, fixed by the total gas.
            let bubbles: f64 = (0..nb).map(|b| C::weight(self.cell.mesh(), b) * areas[b]).sum();
            let pi = self.total_gas / (bubbles + self.gas.phi * C::fluid_area(self.cell.mesh()));
            new.pi = vec![pi; nb];
            return Ok((None, None));
        };
        // Variable-step BDF2 is used for step ratios in [1/5, 5]; outside (after a landing
        // on a sample time, say) its coefficients grow like the ratio and cancel badly,
        // so the step falls back to backward Euler.
        let usable = |h: &History| (0.2..=5.0).contains(&(dt / h.dt));
        let (a0, hist_f, hist_g) = match &self.history {
            Some(h) if usable(h) => {
                let w = dt / h.dt;
                let (a0, a1, a2) = ((1.0 + 2.0 * w) / (1.0 + w), -(1.0 + w), w * w / (1.0 + w));
                (
                    a0,
                    mc_old
                        .iter()
                        .zip(&h.mc)
                        .map(|(x, y)| a1 * x + a2 * y)
                        .collect::<Vec<_>>(),
                    g_old
                        .iter()
                        .zip(&h.gas)
                        .map(|(x, y)| a1 * x + a2 * y)
                        .collect::<Vec<_>>(),
                )
            }
            _ => (
                1.0,
                mc_old.iter().map(|x| -x).collect(),
                g_old.iter().map(|x| -x).collect(),
            ),
        };
        let res = diffusion.step(
            self.cell.mesh(),
            &DiffusionStep {
                a0,
                dt,
                diffusivity: self.fluid.n,
                history_fluid: &hist_f,
                history_gas: &hist_g,
                arcs: ArcCondition::Coupled {
                    phi: self.gas.phi,
                    areas: areas.clone(),
                },
                forcing: DiffusionForcing::default(),
            },
        )?;
        new.c = res.concentration;
        new.pi = res.absolute_pressure;
        let rates = (0..nb)
            .map(|b| (a0 * C::weight(self.cell.mesh(), b) * areas[b] * new.pi[b] + hist_g[b]) / dt)
            .collect();
        Ok((
            Some(History {
                mc: mc_old.clone(),
                gas: g_old.clone(),
                dt,
            }),
            Some(rates),
        ))
    }

    /// Take one step of `h` from `state`. The result is a candidate: call
    /// [`Stepper::accept`] if the run loop keeps it.
    pub fn step(&mut self, state: &CellState, h: f64) -> Result<(CellState, StepReport), StepError> {
        let clock = std::time::Instant::now();
        let mut seconds = [0.0; 3];
        let start = self.start_of_step(state);
        // Stage 1 at the start state (a fresh factorisation), the frozen coupling, then the
        // other stages.
        let t = std::time::Instant::now();
        let mut stages: Vec<Stage> = Vec::with_capacity(STAGES);
        let (mut first, defect) = self.solve_stage(state, Factor::Fresh, None)?;
        let coupling = self.coupling(state, h)?;
        // The periodic cell's J also holds the geometry's own block (module docs, "The
        // periodic cell's second stiff part"): its stage equations are solved by GCR.
        let mut geometry = C::FREE_FILMS.then(|| GeometryCoupling::new::<C>(state, &first, &coupling));
        match geometry.as_mut() {
            Some(g) => self.couple_krylov(state, &mut first, &stages, &coupling, g, h)?,
            None => Self::couple(&mut first, &stages, &coupling, h),
        }
        stages.push(first);
        for _ in 1..STAGES {
            let (y, pull_back) = self.stage(state, &start.1, &stages, &coupling.mesh, h)?;
            // The identities are checked on the first solve only: the stage solves stop at a
            // residual of 1e-10 (`fem::stokes::REUSE_REFINE`), and their defects are of that
            // size, while the first is factorised and refined to round-off (docs/hex.md).
            let (mut k, _) = self.solve_stage(&y, Factor::Reuse, pull_back.as_deref())?;
            match geometry.as_mut() {
                Some(g) => self.couple_krylov(state, &mut k, &stages, &coupling, g, h)?,
                None => Self::couple(&mut k, &stages, &coupling, h),
            }
            stages.push(k);
        }
        seconds[0] += t.elapsed().as_secs_f64();
        // Third-order geometry; A from its deformation.
        let mut next = self.moved(state, &stages, &ros::B, h);
        next.t = state.t + h;
        let unprojected = next.nodes.clone();
        // The deformation of the step (before the projection below), by which a cell that
        // integrates A in the frame of the step's start carries Ã to A.
        let mut deformation: Option<Vec<Grad>> = C::FREE_FILMS.then(|| Self::deformation(&coupling.mesh, state, &next));
        C::apply(&next, self.cell.mesh_mut());
        if let Some((element, det)) = cell::min_det(self.cell.mesh()) {
            return Err(StepError::Inverted { element, det });
        }
        // The fluid area is an invariant of the semi-discrete flow (the pressure space holds
        // the constants, so ∫ div u = 0 exactly); the step keeps it by a dilation of the
        // cell about the origin (its lattice centre), an O(h⁴) projection (docs/hex.md).
        let dilation = (C::fluid_area(&coupling.mesh) / C::fluid_area(self.cell.mesh())).sqrt();
        if !dilation.is_finite() || (dilation - 1.0).abs() > 0.1 {
            return Err(StepError::FluidArea { dilation });
        }
        next.dilate(dilation);
        C::apply(&next, self.cell.mesh_mut());
        // A: the W-method's third-order value where it is SPD; where it is not (a step
        // too long for a polynomial to follow an exponential stretch), the update from
        // the deformation of the mesh, SPD for any step.
        next.a = Self::combined_a(state, &stages, &ros::B, h);
        if let Some(f) = &deformation {
            push_forward(&mut next.a, f);
        }
        next.zz = Self::combined_zz(state, &stages, &ros::B, h);
        let n = stages[0].grads.len();
        for (k, a) in next.a.iter_mut().enumerate() {
            let zz = Polymer::zz(&next.zz, k);
            if !self.polymer.admissible(a, zz) {
                let point = k % n;
                let f = deformation.get_or_insert_with(|| {
                    let jump = C::deformation_jump(&state.frame, &next.frame);
                    cell::gradients::<C>(&coupling.mesh, &next.nodes, jump.as_ref())
                });
                let (v, vz) = self
                    .polymer
                    .fallback(
                        self.polymer.lambda(k, n),
                        &state.a[k],
                        Polymer::zz(&state.zz, k),
                        &f[point],
                        &stages[0].grads[point],
                        h,
                    )
                    .ok_or(StepError::NotPositiveDefinite { point, value: f64::NAN })?;
                *a = v;
                if let Some(z) = next.zz.get_mut(k) {
                    *z = vz;
                }
                self.spd_fallbacks += 1;
            }
        }
        let t = std::time::Instant::now();
        let (history, rates) = self.gas_step(&start, &mut next, h)?;
        seconds[1] += t.elapsed().as_secs_f64();
        // Checks.
        if let Some((point, a)) = next
            .a
            .iter()
            .enumerate()
            .find(|(_, a)| !(a[0] > 0.0 && a[0] * a[2] - a[1] * a[1] > 0.0))
        {
            if a.iter().any(|v| !v.is_finite()) {
                return Err(StepError::NonFinite("configuration tensor A"));
            }
            return Err(StepError::NotPositiveDefinite {
                point,
                value: super::state::eigenvalues(a).0,
            });
        }
        if (self.polymer.bounded() || !next.zz.is_empty())
            && let Some(point) =
                (0..next.a.len()).find(|&k| !self.polymer.admissible(&next.a[k], Polymer::zz(&next.zz, k)))
        {
            // A_zz ≤ 0 or trA ≥ L² after the update (cannot happen with the SPD update).
            return Err(StepError::Inadmissible { point });
        }
        if next.pi.iter().chain(&next.c).any(|v| !v.is_finite()) {
            return Err(StepError::NonFinite("gas pressure or concentration"));
        }
        // Error estimate against the embedded second-order solution.
        let size = state.scale * self.mesh_size;
        let embedded = self.moved(state, &stages, &ros::BHAT, h);
        let mut err: f64 = 0.0;
        for (x, e) in unprojected.iter().zip(&embedded.nodes) {
            err = err.max((x[0] - e[0]).hypot(x[1] - e[1]) / size);
        }
        let nb = next.pi.len();
        let areas: Vec<f64> = (0..nb).map(|b| C::bubble_area(self.cell.mesh(), b)).collect();
        C::apply(&embedded, self.cell.mesh_mut());
        let area_error = (0..nb)
            .map(|b| ((areas[b] - C::bubble_area(self.cell.mesh(), b)) / areas[b]).abs())
            .collect();
        C::apply(&next, self.cell.mesh_mut());
        let mut embedded_a = Self::combined_a(state, &stages, &ros::BHAT, h);
        if C::FREE_FILMS {
            push_forward(&mut embedded_a, &Self::deformation(&coupling.mesh, state, &embedded));
        }
        for (a, e) in next.a.iter().zip(embedded_a) {
            let d = (a[0] - e[0]).abs().max((a[1] - e[1]).abs()).max((a[2] - e[2]).abs());
            err = err.max(d / (1.0 + a[0].abs().max(a[2].abs())));
        }
        for (z, e) in next.zz.iter().zip(Self::combined_zz(state, &stages, &ros::BHAT, h)) {
            err = err.max((z - e).abs() / (1.0 + z.abs()));
        }
        if self.diffusion.is_some() {
            // Milne's device: the implicit π against the one extrapolated from the rates.
            for (b, area) in areas.iter().enumerate() {
                let area = area * C::weight(self.cell.mesh(), b);
                let predicted = self.rates.extrapolate(b, start.1[b], state.t, h) / area;
                err = err.max((next.pi[b] - predicted).abs());
            }
        }
        self.pending = Some((history, rates));
        seconds[2] = clock.elapsed().as_secs_f64() - seconds[0] - seconds[1];
        let Stage { solution, .. } = stages.swap_remove(0);
        Ok((
            next,
            StepReport {
                error: err,
                order: ORDER,
                expansion_rate: solution.expansion_rate(),
                velocity: solution.velocity,
                pressure: solution.pressure,
                identity_defect: defect,
                area_error,
                seconds,
            },
        ))
    }

    /// The number of Stokes solves since the last call (the right-hand-side evaluations of
    /// the run's statistics).
    pub fn take_solves(&mut self) -> usize {
        std::mem::take(&mut self.solves)
    }

    /// Numeric factorisations of the Stokes matrix by this stepper, and Stokes solves that
    /// reused the step's first factorisation ([`Factor::Reuse`]).
    pub fn factor_counts(&self) -> (usize, usize) {
        self.cell.factor_counts()
    }

    /// Material points whose A was taken from [`advance_deformed`](crate::physics::oldroyd_b::advance_deformed) because the method's
    /// combination was not SPD (module docs), by this stepper.
    pub fn spd_fallbacks(&self) -> usize {
        self.spd_fallbacks
    }

    /// The BDF2 history (for a checkpoint).
    pub fn history(&self) -> Option<&History> {
        self.history.as_ref()
    }

    /// Restore the BDF2 history (from a checkpoint).
    pub fn set_history(&mut self, history: Option<History>) {
        self.history = history;
    }

    /// The bubbles' gas rates (for a checkpoint, and to carry across a remesh).
    pub fn gas_rates(&self) -> &GasRates {
        &self.rates
    }

    /// Restore the gas rates.
    pub fn set_gas_rates(&mut self, rates: GasRates) {
        self.rates = rates;
    }

    /// The flow of `state` (velocity, pressure, G), for output.
    pub fn flow(&mut self, state: &CellState) -> Result<Flow, StepError> {
        Ok(self.stokes(state, Factor::Fresh, false)?.0)
    }

    /// Keep the last candidate step, which ends at `t`: its start becomes the BDF2
    /// history, its end rates the newest gas rates.
    pub fn accept(&mut self, t: f64) {
        if let Some((history, rates)) = self.pending.take() {
            if let Some(h) = history {
                self.history = Some(h);
            }
            if let Some(f) = rates {
                self.rates.push(t, f);
            }
        }
    }
}

/// A rate of the geometry, the x rows of the W-method: node velocities and frame rates.
#[derive(Debug, Clone, PartialEq)]
struct Motion {
    velocity: Vec<[f64; 2]>,
    frame: Vec<f64>,
}

impl KrylovVector for Motion {
    fn dot(&self, other: &Self) -> f64 {
        let v: f64 = self
            .velocity
            .iter()
            .zip(&other.velocity)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
            .sum();
        v + self.frame.iter().zip(&other.frame).map(|(a, b)| a * b).sum::<f64>()
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, o) in self.velocity.iter_mut().zip(&x.velocity) {
            s[0] += a * o[0];
            s[1] += a * o[1];
        }
        for (s, o) in self.frame.iter_mut().zip(&x.frame) {
            *s += a * o;
        }
    }
    fn scale(&mut self, a: f64) {
        for s in &mut self.velocity {
            s[0] *= a;
            s[1] *= a;
        }
        for s in &mut self.frame {
            *s *= a;
        }
    }
    fn zero_like(&self) -> Self {
        Self {
            velocity: vec![[0.0; 2]; self.velocity.len()],
            frame: vec![0.0; self.frame.len()],
        }
    }
}

impl Motion {
    /// The geometry rate of `flow` in a frame `frame`: its velocity, and `G L`.
    fn of<C: Cell>(flow: &Flow, frame: &[f64]) -> Self {
        Self {
            velocity: flow.velocity.clone(),
            frame: C::frame_rates(&flow.gradient, frame),
        }
    }

    /// The slope of a stage (after coupling).
    fn slope(stage: &Stage) -> Self {
        Self {
            velocity: stage.velocity.clone(),
            frame: stage.frame_rates.clone(),
        }
    }

    /// As a flow on the start geometry (frame `start`), for the area rates `B`: the
    /// macroscopic gradient is `L̇ L⁻¹`.
    fn flow<C: Cell>(&self, start: &[f64]) -> Flow {
        Flow {
            velocity: self.velocity.clone(),
            pressure: Vec::new(),
            gradient: C::deformation_jump(start, &self.frame).unwrap_or([[0.0; 2]; 2]),
            frame: start.to_vec(),
        }
    }
}

/// The stage equations of a cell whose J holds the geometry's own block (module docs,
/// "The periodic cell's second stiff part"), over one step: the start's flow the difference quotients
/// are taken from, the pressure responses as geometry rates, and the GCR directions of
/// the step's `I − γhJ`.
struct GeometryCoupling {
    base: Motion,
    responses: Vec<Motion>,
    gcr: Gcr<Motion>,
}

impl GeometryCoupling {
    fn new<C: Cell>(start: &CellState, first: &Stage, coupling: &Coupling<C>) -> Self {
        Self {
            base: Motion::of::<C>(&first.solution, &start.frame),
            responses: coupling
                .responses
                .iter()
                .map(|r| Motion::of::<C>(r, &start.frame))
                .collect(),
            gcr: Gcr::default(),
        }
    }
}

/// GCR stops at this relative residual of a stage equation...
const KRYLOV_TOL: f64 = 1e-8;
/// ...and a step whose stage equation it cannot bring below this in
/// [`KRYLOV_APPLICATIONS`] applications of the operator fails (the run loop retries a
/// shorter one, whose `I − γhJ` is nearer the identity).
const KRYLOV_ACCEPT: f64 = 1e-6;
/// New applications of the operator allowed per stage equation.
const KRYLOV_APPLICATIONS: usize = 200;

impl<C: Cell> Stepper<C> {
    /// `J_xx ξ = ∂u/∂x · ξ` at the start state, Ã fixed: the difference quotient of the
    /// flow of the geometry moved by `ε ξ` (the frame with it, A carried by the
    /// deformation, the gas pressures fixed) against `base`, the start's flow.
    fn geometry_jacobian(
        &mut self,
        start: &CellState,
        mesh: &C::Mesh,
        base: &Motion,
        xi: &Motion,
    ) -> Result<Motion, StepError> {
        let largest = xi.velocity.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
        if largest == 0.0 && xi.frame.iter().all(|f| *f == 0.0) {
            return Ok(xi.zero_like());
        }
        // A displacement of 1e-5 of the cell size: the difference quotient's truncation
        // (∝ ε) and the stage solves' tolerance (1e-10 of the flow, divided by ε) are
        // both about 1e-5 of J ξ.
        let eps = 1e-5 * start.scale * self.mesh_size / largest.max(f64::MIN_POSITIVE);
        let mut s = start.clone();
        for (x, v) in s.nodes.iter_mut().zip(&xi.velocity) {
            x[0] += eps * v[0];
            x[1] += eps * v[1];
        }
        for (f, r) in s.frame.iter_mut().zip(&xi.frame) {
            *f += eps * r;
        }
        C::follow_frame(&mut s, &start.frame);
        let f = Self::deformation(mesh, start, &s);
        push_forward(&mut s.a, &f);
        let (flow, _, _) = self.stokes(&s, Factor::Reuse, false)?;
        let mut out = Motion::of::<C>(&flow, &s.frame);
        out.axpy(-1.0, base);
        out.scale(1.0 / eps);
        Ok(out)
    }

    /// Complete stage `i` of a cell whose J is `J_pv + J_xx` (the pressure–volume coupling
    /// and the geometry's block; module docs): with `Pᵢ = Σⱼ γᵢⱼ Kⱼ`, solve
    /// `(I − γhJ) Mᵢ = γ f(Yᵢ) + Pᵢ` by GCR, then `Kᵢ = (Mᵢ − Pᵢ)/γ`; the A rows as in
    /// [`Stepper::couple`].
    fn couple_krylov(
        &mut self,
        start: &CellState,
        stage: &mut Stage,
        stages: &[Stage],
        coupling: &Coupling<C>,
        geometry: &mut GeometryCoupling,
        h: f64,
    ) -> Result<(), StepError> {
        let i = stages.len();
        let gamma = ros::GAMMA;
        let gh = gamma * h;
        let mut past = Motion::slope(stage).zero_like();
        for (j, s) in stages.iter().enumerate() {
            past.axpy(ros::G[i][j], &Motion::slope(s));
        }
        let mut rhs = Motion::slope(stage);
        rhs.scale(gamma);
        rhs.axpy(1.0, &past);
        let GeometryCoupling { base, responses, gcr } = geometry;
        let mut apply = |v: &Motion| -> Result<Motion, StepError> {
            let mut jv = self.geometry_jacobian(start, &coupling.mesh, base, v)?;
            let dp = mat_vec(&coupling.q, &coupling.area_rates(&v.flow::<C>(&start.frame)));
            for (r, p) in responses.iter().zip(&dp) {
                jv.axpy(*p, r);
            }
            let mut out = v.clone();
            out.axpy(-gh, &jv);
            Ok(out)
        };
        // Every application is a Stokes solve, counted with the others (`take_solves`).
        let (mut m, outcome) = gcr.solve(&rhs, KRYLOV_TOL, KRYLOV_APPLICATIONS, &mut apply)?;
        if outcome.residual.is_nan() || outcome.residual > KRYLOV_ACCEPT {
            return Err(StepError::Krylov {
                residual: outcome.residual,
            });
        }
        m.axpy(-1.0, &past);
        m.scale(1.0 / gamma);
        stage.area_rates = coupling.area_rates(&m.flow::<C>(&start.frame));
        stage.velocity = m.velocity;
        stage.frame_rates = m.frame;
        Self::relax(stage, stages, coupling, h);
        Ok(())
    }
}
