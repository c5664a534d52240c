//! One time step of the hex problem: Stokes, mesh motion, the exact Oldroyd-B update on
//! material points, and conservative gas diffusion, as a second-order
//! predictor–corrector whose two stages give the error estimate.
//!
//! # The step from tⁿ to tⁿ⁺¹ = tⁿ + Δt
//!
//! 1. **Stokes** on the mesh at tⁿ with Aⁿ and P_gⁿ: velocity uⁿ, expansion rate εⁿ
//!    (eqs 12, 16 and the ε equation of docs/model.md §5, [`StokesSystem`]).
//! 2. **Predictor.** Nodes `x* = xⁿ + Δt uⁿ` (the mesh moves with the fluid, so the
//!    upper-convected derivative of (13) is a time derivative at fixed reference
//!    coordinates); `A* = Φ_Δt(Aⁿ; Lⁿ)` with Φ the exact flow of (13) for a constant
//!    velocity gradient ([`advance`], SPD for any Δt); gas by one backward-Euler
//!    step on the mesh at x* ([`DiffusionSystem`]), or by the global balance when N = ∞.
//! 3. **Stokes** on the predicted state: u*, ε*.
//! 4. **Corrector.** Nodes `xⁿ⁺¹ = xⁿ + Δt (uⁿ + u*)/2`; `Aⁿ⁺¹ = Φ_Δt(Aⁿ; (Lⁿ + L*)/2)`;
//!    gas by a BDF2 step (backward Euler on the first step and after a remesh) on the
//!    corrected mesh. Mirror offsets follow the same average of ε, and the lattice (the
//!    bubble centres) scales with them about O1.
//! 5. **Error estimate**: the largest difference between predictor and corrector in node
//!    positions (relative to the cell size), in π_i, and in A (relative to 1 + |A|).
//!
//! Gas is conserved exactly whatever the step (see [`crate::fem::diffusion`]): both
//! stages start from the same conserved state and each diffusion step conserves
//! `∫c + Σ w_i a_i π_i` to round-off.

use super::state::{HexState, Sym2};
use crate::fem::basis::ElementValues;
use crate::fem::diffusion::{
    ArcCondition, DiffusionError, DiffusionForcing, DiffusionStep, DiffusionSystem, mass_action,
};
use crate::fem::domain::Point;
use crate::fem::measures;
use crate::fem::mesh::Mesh;
use crate::fem::stokes::{Forcing, StokesError, StokesInput, StokesParams, StokesSolution, StokesSystem, identities};
use crate::physics::gas::GasLaw;
use crate::physics::oldroyd_b::advance;
use crate::physics::params::Dimensionless;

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
    /// A non-finite value appeared.
    #[error("non-finite {0} after the step")]
    NonFinite(&'static str),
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

/// What one step reports besides the new state.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Error estimate (dimensionless, compare with the tolerance).
    pub error: f64,
    /// Expansion rate at the start of the step.
    pub expansion_rate: f64,
    /// Velocity at the start of the step (for output).
    pub velocity: Vec<[f64; 2]>,
    /// Pressure at the start of the step.
    pub pressure: Vec<f64>,
    /// Largest relative defect of the trace identity and eq (22) over both Stokes solves.
    pub identity_defect: f64,
    /// Seconds in Stokes, diffusion, and the rest.
    pub seconds: [f64; 3],
}

/// The time stepper: the operators of one mesh connectivity.
pub struct Stepper {
    /// The mesh (its geometry is overwritten from the state at each stage).
    pub mesh: Mesh,
    stokes: StokesSystem,
    diffusion: Option<DiffusionSystem>,
    history: Option<History>,
    pending: Option<History>,
    params: StokesParams,
    fluid: Dimensionless,
    gas: GasLaw,
    /// Total gas at the start (N = ∞ mode keeps it exactly).
    total_gas: f64,
    /// Length scale of the error estimate on node positions (the initial cell size).
    mesh_size: f64,
}

fn velocity_gradients(mesh: &Mesh, u: &[[f64; 2]]) -> Vec<[[f64; 2]; 2]> {
    let rule = StokesSystem::stress_rule();
    let mut out = Vec::with_capacity(mesh.triangles.len() * rule.len());
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for q in 0..rule.len() {
            let mut l = [[0.0; 2]; 2];
            for k in 0..6 {
                for i in 0..2 {
                    for j in 0..2 {
                        l[i][j] += u[tri[k]][i] * ev.grad[q][k][j];
                    }
                }
            }
            out.push(l);
        }
    }
    out
}

fn min_det(mesh: &Mesh) -> Option<(usize, f64)> {
    let rule = crate::fem::quadrature::triangle(4);
    mesh.triangles.iter().enumerate().find_map(|(t, tri)| {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        (ev.min_det <= 0.0).then_some((t, ev.min_det))
    })
}

fn advance_all(a: &[Sym2], l: &[[[f64; 2]; 2]], dt: f64) -> Vec<Sym2> {
    use rayon::prelude::*;
    a.par_iter()
        .zip(l.par_iter())
        .map(|(a, l)| {
            let m = advance::<2>(&[[a[0], a[1]], [a[1], a[2]]], l, dt);
            [m[0][0], 0.5 * (m[0][1] + m[1][0]), m[1][1]]
        })
        .collect()
}

impl Stepper {
    /// Operators for `mesh`, fluid `fluid`, at `state`. The total gas to conserve and the
    /// length scale of the error estimate are taken from `state` (call
    /// [`Stepper::set_reference`] to carry a run's values across a remesh or a resume).
    pub fn new(mesh: Mesh, fluid: Dimensionless, state: &HexState) -> Self {
        let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
        let diffusion = (!state.c.is_empty()).then(|| DiffusionSystem::new(&mesh));
        let mut s = Self {
            stokes: StokesSystem::new(&mesh),
            diffusion,
            history: None,
            pending: None,
            params: StokesParams {
                de: fluid.de,
                beta: fluid.beta,
                inv_capillary: fluid.inv_capillary(),
            },
            fluid,
            gas,
            total_gas: 0.0,
            mesh_size: 1.0,
            mesh,
        };
        state.apply_geometry(&mut s.mesh);
        s.total_gas = super::state::diagnostics(&s.mesh, state, &gas).gas;
        let (lo, hi) = s
            .mesh
            .nodes
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
        s.mesh_size = ((hi[0] - lo[0]).hypot(hi[1] - lo[1]) / state.scale).max(1e-300);
        s
    }

    /// Total gas the run conserves.
    pub fn total_gas(&self) -> f64 {
        self.total_gas
    }

    /// Length scale of the error estimate on node positions.
    pub fn length_scale(&self) -> f64 {
        self.mesh_size
    }

    /// Use the run's total gas and length scale (after a remesh or on resume).
    pub fn set_reference(&mut self, total_gas: f64, length_scale: f64) {
        self.total_gas = total_gas;
        self.mesh_size = length_scale;
    }

    /// The fluid parameters.
    pub fn fluid(&self) -> &Dimensionless {
        &self.fluid
    }

    /// Forget the BDF history (after a remesh or a rejected step that changed Δt a lot).
    pub fn reset_history(&mut self) {
        self.history = None;
    }

    fn stokes(&mut self, state: &HexState) -> Result<(StokesSolution, f64), StepError> {
        state.apply_geometry(&mut self.mesh);
        let pg: Vec<f64> = state.pi.iter().map(|&p| self.gas.excess(p)).collect();
        let beta = self.fluid.beta;
        let tau: Vec<Sym2> = state
            .a
            .iter()
            .map(|a| [beta * (a[0] - 1.0), beta * a[1], beta * (a[2] - 1.0)])
            .collect();
        let input = StokesInput {
            gas_pressure: &pg,
            polymer_stress: Some(&tau),
            forcing: Forcing::default(),
        };
        let sol = self.stokes.solve(&self.mesh, &self.params, &input)?;
        let defect = identities(&self.mesh, &self.params, &input, &sol).defect();
        Ok((sol, defect))
    }

    /// Geometry after moving `state` with the nodal velocity `u` and expansion rate `eps` over `dt`.
    fn moved(&self, state: &HexState, u: &[[f64; 2]], eps_times_offset: &[f64], dt: f64) -> HexState {
        let mut s = state.clone();
        for (x, v) in s.nodes.iter_mut().zip(u) {
            x[0] += dt * v[0];
            x[1] += dt * v[1];
        }
        let mut factor = 1.0;
        for (k, off) in s.offsets.iter_mut().enumerate() {
            if *off != 0.0 {
                let new = *off + dt * eps_times_offset[k];
                factor = new / *off;
                *off = new;
            }
        }
        for c in &mut s.centres {
            c[0] *= factor;
            c[1] *= factor;
        }
        s.scale *= factor;
        s
    }

    /// Gas on the mesh of `new` (geometry already moved) from `old` over `dt`; BDF2 when
    /// `history` is given.
    /// What the gas step needs from the start of the step, on its mesh: `M c` and the
    /// bubble gas contents (computed once per step, for both stages).
    fn start_of_step(&mut self, state: &HexState) -> (Vec<f64>, Vec<f64>) {
        state.apply_geometry(&mut self.mesh);
        let nb = state.pi.len();
        let gas = (0..nb)
            .map(|b| self.mesh.bubbles[b].weight * measures::bubble_area(&self.mesh, b) * state.pi[b])
            .collect();
        let mc = if self.diffusion.is_some() {
            mass_action(&self.mesh, &state.c)
        } else {
            Vec::new()
        };
        (mc, gas)
    }

    /// Gas on the mesh of `new` (geometry already moved) from the start of the step
    /// `(mc_old, g_old)` ([`Stepper::start_of_step`]) over `dt`; BDF2 when `bdf2` and
    /// the history allow.
    fn gas_step(
        &mut self,
        (mc_old, g_old): &(Vec<f64>, Vec<f64>),
        new: &mut HexState,
        dt: f64,
        bdf2: bool,
    ) -> Result<Option<History>, StepError> {
        let nb = new.pi.len();
        new.apply_geometry(&mut self.mesh);
        let areas: Vec<f64> = (0..nb).map(|b| measures::bubble_area(&self.mesh, b)).collect();
        let Some(diffusion) = self.diffusion.as_mut() else {
            // N = ∞: one uniform π with c = Φπ, fixed by the total gas.
            let bubbles: f64 = (0..nb).map(|b| self.mesh.bubbles[b].weight * areas[b]).sum();
            let pi = self.total_gas / (bubbles + self.gas.phi * measures::fluid_area(&self.mesh));
            new.pi = vec![pi; nb];
            return Ok(None);
        };
        // Variable-step BDF2 is used for step ratios in [1/5, 5]; outside (after a landing
        // on a sample time, say) its coefficients grow like the ratio and cancel badly,
        // so the step falls back to backward Euler.
        let usable = |h: &History| (0.2..=5.0).contains(&(dt / h.dt));
        let (a0, hist_f, hist_g) = match (&self.history, bdf2) {
            (Some(h), true) if usable(h) => {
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
            &self.mesh,
            &DiffusionStep {
                a0,
                dt,
                diffusivity: self.fluid.n,
                history_fluid: &hist_f,
                history_gas: &hist_g,
                arcs: ArcCondition::Coupled {
                    phi: self.gas.phi,
                    areas,
                },
                forcing: DiffusionForcing::default(),
            },
        )?;
        new.c = res.concentration;
        new.pi = res.absolute_pressure;
        Ok(Some(History {
            mc: mc_old.clone(),
            gas: g_old.clone(),
            dt,
        }))
    }

    /// Take one step of `dt` from `state`. The result is a candidate: call
    /// [`Stepper::accept`] if the run loop keeps it.
    pub fn step(&mut self, state: &HexState, dt: f64) -> Result<(HexState, StepReport), StepError> {
        let clock = std::time::Instant::now();
        let mut seconds = [0.0; 3];
        let eps_offsets = |sol: &StokesSolution, offsets: &[f64]| -> Vec<f64> {
            offsets.iter().map(|o| sol.expansion_rate * o).collect()
        };
        // 1. Stokes at tⁿ.
        let t = std::time::Instant::now();
        let (s0, d0) = self.stokes(state)?;
        seconds[0] += t.elapsed().as_secs_f64();
        let l0 = velocity_gradients(&self.mesh, &s0.velocity);
        let start = self.start_of_step(state);
        // 2. Predictor.
        let mut pred = self.moved(state, &s0.velocity, &eps_offsets(&s0, &state.offsets), dt);
        pred.apply_geometry(&mut self.mesh);
        if let Some((element, det)) = min_det(&self.mesh) {
            return Err(StepError::Inverted { element, det });
        }
        pred.a = advance_all(&state.a, &l0, dt);
        pred.t = state.t + dt;
        let t = std::time::Instant::now();
        self.gas_step(&start, &mut pred, dt, false)?;
        seconds[1] += t.elapsed().as_secs_f64();
        // 3. Stokes on the prediction.
        let t = std::time::Instant::now();
        let (s1, d1) = self.stokes(&pred)?;
        seconds[0] += t.elapsed().as_secs_f64();
        let l1 = velocity_gradients(&self.mesh, &s1.velocity);
        // 4. Corrector.
        let u_avg: Vec<[f64; 2]> = s0
            .velocity
            .iter()
            .zip(&s1.velocity)
            .map(|(a, b)| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
            .collect();
        let eo: Vec<f64> = state
            .offsets
            .iter()
            .zip(&pred.offsets)
            .map(|(o0, o1)| 0.5 * (s0.expansion_rate * o0 + s1.expansion_rate * o1))
            .collect();
        let mut next = self.moved(state, &u_avg, &eo, dt);
        next.apply_geometry(&mut self.mesh);
        if let Some((element, det)) = min_det(&self.mesh) {
            return Err(StepError::Inverted { element, det });
        }
        let l_avg: Vec<[[f64; 2]; 2]> = l0
            .iter()
            .zip(&l1)
            .map(|(a, b)| std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (a[i][j] + b[i][j]))))
            .collect();
        next.a = advance_all(&state.a, &l_avg, dt);
        next.t = state.t + dt;
        let t = std::time::Instant::now();
        self.pending = self.gas_step(&start, &mut next, dt, true)?;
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
        if next.pi.iter().chain(&next.c).any(|v| !v.is_finite()) {
            return Err(StepError::NonFinite("gas pressure or concentration"));
        }
        // 5. Error estimate.
        let size = state.scale * self.mesh_size;
        let mut err: f64 = 0.0;
        for (a, b) in next.nodes.iter().zip(&pred.nodes) {
            err = err.max((a[0] - b[0]).hypot(a[1] - b[1]) / size);
        }
        for (a, b) in next.pi.iter().zip(&pred.pi) {
            err = err.max((a - b).abs());
        }
        for (a, b) in next.a.iter().zip(&pred.a) {
            let d = (a[0] - b[0]).abs().max((a[1] - b[1]).abs()).max((a[2] - b[2]).abs());
            err = err.max(d / (1.0 + a[0].abs().max(a[2].abs())));
        }
        seconds[2] = clock.elapsed().as_secs_f64() - seconds[0] - seconds[1];
        Ok((
            next,
            StepReport {
                error: err,
                expansion_rate: s0.expansion_rate,
                velocity: s0.velocity,
                pressure: s0.pressure,
                identity_defect: d0.max(d1),
                seconds,
            },
        ))
    }

    /// The BDF2 history (for a checkpoint).
    pub fn history(&self) -> Option<&History> {
        self.history.as_ref()
    }

    /// Restore the BDF2 history (from a checkpoint).
    pub fn set_history(&mut self, history: Option<History>) {
        self.history = history;
    }

    /// The flow of `state` (velocity, pressure, ε), for output.
    pub fn flow(&mut self, state: &HexState) -> Result<StokesSolution, StepError> {
        Ok(self.stokes(state)?.0)
    }

    /// Keep the last candidate step: its start becomes the BDF2 history.
    pub fn accept(&mut self) {
        if let Some(h) = self.pending.take() {
            self.history = Some(h);
        }
    }
}
