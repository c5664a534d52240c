//! The method-of-lines system shared by the three 1-D models, and the run loop.
//!
//! Unknowns, in this order (so that `∂φ/∂y|_g` is tridiagonal):
//!
//! ```text
//! y = [ ln s_1 … ln s_n | the stretches at each cell, bubble by bubble | m, c_0 … c_{M−1} ]
//! ```
//!
//! the last block only with gas diffusion (`shell`): `m = π(P_g) s` is the gas
//! in the bubble and `c_j` the dissolved concentration of cell j. The global
//! couplings are `g = [s_1 … s_n, σ_1 … σ_n, P_g]` with `σ_k = ṡ_k/s_k` from
//! the growth law of [`RadialCell`] and P_g from the gas balance: eq (26) for
//! instantaneous diffusion, `P_g = (m/s − r_a)/(1 − r_a)` otherwise.
//!
//! Diffusion is a finite-volume scheme in the Lagrangian coordinate,
//! `d(c_j Δx_j)/dt = J_{j−½} − J_{j+½}`, `J = −N K ∂c/∂x`, with Henry's law (17)
//! at the bubble face and no flux at the outer face, and `dm/dt = −J_½`; the
//! total `m + Σ c_j Δx_j` is then a linear invariant of the semi-discrete
//! system, which the Rosenbrock integrator keeps to round-off.
//!
//! **The polymer** ([`crate::physics::constitutive`], docs/rheology.md): each of the
//! fluid's modes carries, at each cell, the logarithms of the principal values of its
//! conformation tensor, `(ln A_rr, ln A_θθ)` — the axes are fixed by the symmetry. The third
//! principal value is `A_φφ = A_θθ` for spheres; for circles it is `A_zz` (`L_zz = 0`), which
//! stays exactly 1 for every model whose relaxation of a component is proportional to
//! `A_zz − 1` (all but FENE-P), and is a third unknown `ln A_zz` for FENE-P. With
//! `P_k = Model::principal_rate` the unknowns obey `d ln A_k/dt = P_k(A, L)/A_k` (the
//! upper-convected derivative is the time derivative at fixed x, eq 35); for Oldroyd-B
//! this is `2L_k − (1 − 1/A_k)/λ_i`, evaluated as
//! `oldroyd_b::principal_log_rate(ln A_k, λ_i L_k)/λ_i` (for one mode at λ = 1 the very
//! expression of the paper's model, bit for bit). A mode's components are neighbours
//! (`rr, θθ[, zz]`), so the trace coupling `rr ↔ θθ` and `θθ ↔ zz` lies in the
//! tridiagonal band and its Jacobian is exact; the `rr ↔ zz` entries of FENE-P circles
//! (both values near or below 1, while `A_θθ`, which they do couple to exactly, is the
//! stretched one) lie outside the band and are left out of the iteration matrix: the
//! integrator is a W-method (its order does not rest on an exact Jacobian).
//!
//! The growth law of [`RadialCell`] sees the polymer through `β I` with
//! `I = Σ_i (g_i/β) ∫ c_A(trA_i) (A_rr,i − A_θθ,i)/(x + s) dx`, `g_i = β_i/λ_i` the mode's
//! modulus: `σ_rr − σ_θθ` of the polymer (the isotropic `c_I` part cancels). For the
//! paper's fluid `g/β = 1`, `c_A = 1`.

use super::cell::RadialCell;
use super::{ModelError, Numerics};
use crate::model::{InvariantReport, ModelEvent, Observer, Profile, RunOutcome, RunStatus};
use crate::ode::{Integrator, Options, StructuredSystem, Tridiagonal};
use crate::physics::constitutive::{Mode, Model, Rheology};
use crate::physics::gas::GasLaw;
use crate::physics::oldroyd_b::{principal_log_rate, principal_log_rate_derivative};
use crate::physics::params::Dimensionless;
use crate::radial::Dimension;

/// Where the bubbles get their gas.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GasSupply {
    /// Instantaneous diffusion: one P_g for all, from the gas balance with
    /// `total` gas and a reservoir of fluid size `reservoir`.
    Instant { total: f64, reservoir: f64 },
    /// Diffusion through the single bubble's shell with diffusivity N.
    Diffusive,
}

/// Where the third principal value of a mode's conformation tensor comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Third {
    /// Spheres: `A_φφ = A_θθ`.
    Tangential,
    /// Circles, every model but FENE-P: `A_zz = 1` exactly.
    Unit,
    /// Circles with FENE-P: `ln A_zz` is an unknown.
    Stored,
}

/// The polymer as the 1-D models integrate it.
#[derive(Debug, Clone)]
struct Polymer {
    /// The law of every mode ([`Model::effective`]: exact limits run Oldroyd-B).
    model: Model,
    /// The modes (the paper's fluid: one mode of β at λ = 1, also for β = 0).
    modes: Vec<Mode>,
    /// `g_i/β` of each mode: its weight in the stress integral (0 for β = 0).
    weights: Vec<f64>,
    /// Unknowns per mode and cell: 2, or 3 with a stored `A_zz`.
    comps: usize,
    third: Third,
}

impl Polymer {
    fn new(fluid: &Dimensionless, rheology: &Rheology, dimension: Dimension) -> Self {
        let paper = rheology.is_paper_fluid() || rheology.modes.is_empty();
        let (model, modes) = if paper {
            (
                Model::OldroydB,
                vec![Mode {
                    beta: fluid.beta,
                    ratio: 1.0,
                }],
            )
        } else {
            (rheology.model.effective(), rheology.modes.clone())
        };
        let weights = modes
            .iter()
            .map(|m| {
                if fluid.beta > 0.0 {
                    m.modulus() / fluid.beta
                } else {
                    0.0
                }
            })
            .collect();
        let third = match (dimension, model) {
            (Dimension::Sphere, _) => Third::Tangential,
            (Dimension::Circle, Model::FeneP { .. }) => Third::Stored,
            (Dimension::Circle, _) => Third::Unit,
        };
        let comps = if third == Third::Stored { 3 } else { 2 };
        Self {
            model,
            modes,
            weights,
            comps,
            third,
        }
    }

    /// Unknowns per cell.
    fn per_cell(&self) -> usize {
        self.comps * self.modes.len()
    }

    /// The three principal values of the mode whose `ln A_rr` is `y[0]`.
    fn principal(&self, y: &[f64]) -> [f64; 3] {
        let (rr, tt) = (y[0].exp(), y[1].exp());
        let third = match self.third {
            Third::Tangential => tt,
            Third::Unit => 1.0,
            Third::Stored => y[2].exp(),
        };
        [rr, tt, third]
    }

    /// The principal stretch rates, the third from the in-plane two.
    fn rates(&self, l_rr: f64, l_tt: f64) -> [f64; 3] {
        [l_rr, l_tt, if self.third == Third::Tangential { l_tt } else { 0.0 }]
    }

    /// `d ln A_k/dt` of mode `mode` (unknowns `y[..comps]`) under stretch rates `(l_rr, l_tt)`.
    fn log_rates(&self, mode: &Mode, y: &[f64], l_rr: f64, l_tt: f64, out: &mut [f64]) {
        let r = mode.ratio;
        if self.model == Model::OldroydB {
            out[0] = principal_log_rate(y[0], l_rr * r) / r;
            out[1] = principal_log_rate(y[1], l_tt * r) / r;
        } else {
            let a = self.principal(y);
            let p = self.model.principal_rate(r, &a, &self.rates(l_rr, l_tt));
            for c in 0..self.comps {
                out[c] = p[c] / a[c];
            }
        }
    }

    /// The exact block `∂(d ln A_c/dt)/∂ ln A_m` of mode `mode`, `block[c][m]` for
    /// `c, m < comps` (with `A_φφ = A_θθ` for spheres).
    fn log_jacobian(&self, mode: &Mode, y: &[f64], l_rr: f64, l_tt: f64) -> [[f64; 3]; 3] {
        let r = mode.ratio;
        let mut block = [[0.0; 3]; 3];
        if self.model == Model::OldroydB {
            block[0][0] = principal_log_rate_derivative(y[0]) / r;
            block[1][1] = principal_log_rate_derivative(y[1]) / r;
            return block;
        }
        let a = self.principal(y);
        let l = self.rates(l_rr, l_tt);
        let p = self.model.principal_rate(r, &a, &l);
        let jac = self.model.principal_rate_jacobian(r, &a, &l);
        for (c, row) in block.iter_mut().enumerate().take(self.comps) {
            for (m, v) in row.iter_mut().enumerate().take(self.comps) {
                let mut dp = jac[c][m] * a[m];
                if m == 1 && self.third == Third::Tangential {
                    dp += jac[c][2] * a[2];
                }
                *v = dp / a[c] - if c == m { p[c] / a[c] } else { 0.0 };
            }
        }
        block
    }

    /// `c_A (A_rr − A_θθ)` of the mode whose `ln A_rr` is `y[0]`: its stress difference
    /// over its modulus.
    fn stress_difference(&self, y: &[f64]) -> f64 {
        if self.model == Model::OldroydB {
            return y[0].exp() - y[1].exp();
        }
        let a = self.principal(y);
        let (c_a, _) = self.model.stress_coefficients(a[0] + a[1] + a[2]);
        c_a * (a[0] - a[1])
    }

    /// `∂/∂ ln A_m` of [`Polymer::stress_difference`], `m < comps`.
    fn stress_difference_gradient(&self, y: &[f64]) -> [f64; 3] {
        if self.model == Model::OldroydB {
            return [y[0].exp(), -y[1].exp(), 0.0];
        }
        let a = self.principal(y);
        let trace = a[0] + a[1] + a[2];
        let (c_a, _) = self.model.stress_coefficients(trace);
        let (dc_a, _) = self.model.stress_slope(trace);
        let diff = dc_a * (a[0] - a[1]);
        let tangential = if self.third == Third::Tangential { 2.0 } else { 1.0 };
        [
            c_a * a[0] + diff * a[0],
            -c_a * a[1] + diff * tangential * a[1],
            if self.comps == 3 { diff * a[2] } else { 0.0 },
        ]
    }
}

/// A bubble whose size falls below this fraction of its initial size has dissolved.
pub(crate) const VANISHED: f64 = 1e-6;

/// The semi-discrete 1-D model.
#[derive(Debug, Clone)]
pub(crate) struct RadialSystem {
    pub fluid: Dimensionless,
    pub gas: GasLaw,
    pub cells: Vec<RadialCell>,
    /// Weight of each bubble in the gas balance.
    pub weights: Vec<f64>,
    pub alive: Vec<bool>,
    pub supply: GasSupply,
    m: usize,
    polymer: Polymer,
}

impl RadialSystem {
    /// The system of `cells` in the fluid of groups `fluid` and polymer `rheology` (a paper
    /// fluid, or no modes, is one Oldroyd-B mode of `fluid.beta` at λ = 1).
    pub fn new(
        fluid: Dimensionless,
        rheology: &Rheology,
        cells: Vec<RadialCell>,
        weights: Vec<f64>,
        supply: GasSupply,
    ) -> Self {
        let m = cells[0].grid.len();
        assert!(
            cells
                .iter()
                .all(|c| c.grid.len() == m && c.dimension == cells[0].dimension)
        );
        let alive = vec![true; cells.len()];
        let polymer = Polymer::new(&fluid, rheology, cells[0].dimension);
        Self {
            fluid,
            gas: GasLaw::new(fluid.pa_over_pg0, fluid.phi),
            cells,
            weights,
            alive,
            supply,
            m,
            polymer,
        }
    }

    fn bubbles(&self) -> usize {
        self.cells.len()
    }

    /// Index of `ln A_rr` of the first mode at cell j of bubble k (`ln A_θθ` follows, then
    /// `ln A_zz` when stored; mode q starts `q · comps` further).
    fn stretch_index(&self, k: usize, j: usize) -> usize {
        self.bubbles() + self.polymer.per_cell() * (k * self.m + j)
    }

    /// Index of the bubble gas content m (diffusive supply only).
    fn gas_index(&self) -> usize {
        self.bubbles() * (1 + self.polymer.per_cell() * self.m)
    }

    /// The initial state: A = I, P_g = 1, c = Φ.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.len()];
        for (k, c) in self.cells.iter().enumerate() {
            y[k] = c.initial_size.ln();
        }
        if self.supply == GasSupply::Diffusive {
            let i = self.gas_index();
            y[i] = self.gas.bubble_content(1.0, self.cells[0].initial_size);
            let c0 = self.gas.henry_concentration(1.0);
            y[i + 1..].iter_mut().for_each(|c| *c = c0);
        }
        y
    }

    /// Bubble size s_k (0 once dissolved).
    pub fn size(&self, y: &[f64], k: usize) -> f64 {
        if self.alive[k] { y[k].exp() } else { 0.0 }
    }

    /// Gas pressure P_g for the sizes `s`.
    fn pressure(&self, y: &[f64], s: &[f64]) -> f64 {
        match self.supply {
            GasSupply::Instant { total, reservoir } => {
                let bubbles: f64 = s.iter().zip(&self.weights).map(|(s, w)| s * w).sum();
                self.gas.equilibrium_pressure(total, bubbles, reservoir)
            }
            GasSupply::Diffusive => self.gas.excess(y[self.gas_index()] / s[0]),
        }
    }

    /// `Σ_i (g_i/β) ∫ c_A (A_rr − A_θθ)/(x + s) dx` for bubble k (the paper's fluid:
    /// `∫ (A_rr − A_θθ)/(x + s) dx`), calling `each(j, w_j)` with the quadrature weights.
    fn stretch_integral(&self, y: &[f64], k: usize, s: f64, mut each: impl FnMut(usize, f64)) -> f64 {
        let grid = &self.cells[k].grid;
        let mut lo = s.ln();
        let mut total = 0.0;
        let last = grid.len() - 1;
        for j in 0..grid.len() {
            let hi = (grid.faces[j + 1] + s).ln();
            let mut w = hi - lo;
            lo = hi;
            if grid.unbounded && j == last {
                w += (grid.centres[j] + s) / (grid.faces[j + 1] + s);
            }
            let i = self.stretch_index(k, j);
            let p = &self.polymer;
            let mut difference = 0.0;
            for (q, weight) in p.weights.iter().enumerate() {
                difference += weight * p.stress_difference(&y[i + q * p.comps..]);
            }
            total += w * difference;
            each(j, w);
        }
        total
    }

    /// Total gas (bubbles plus solution), in units of `p_g0/(RT)` × size.
    pub fn gas_total(&self, y: &[f64]) -> f64 {
        let s: Vec<f64> = (0..self.bubbles()).map(|k| self.size(y, k)).collect();
        match self.supply {
            GasSupply::Instant { reservoir, .. } => {
                let pg = self.pressure(y, &s);
                let bubbles: f64 = s.iter().zip(&self.weights).map(|(s, w)| s * w).sum();
                self.gas.equilibrium_total(pg, bubbles, reservoir)
            }
            GasSupply::Diffusive => {
                let i = self.gas_index();
                let widths = self.cells[0].grid.widths();
                y[i] + y[i + 1..].iter().zip(&widths).map(|(c, w)| c * w).sum::<f64>()
            }
        }
    }

    /// Smallest eigenvalue of A over every cell (A is diagonal in these flows).
    pub fn min_eigenvalue(&self, y: &[f64]) -> f64 {
        let a = &y[self.bubbles()..self.gas_index()];
        a.iter().fold(f64::INFINITY, |m, v| m.min(*v)).exp()
    }

    /// Absolute tolerances: the logarithmic unknowns (sizes, stretches) get
    /// `rtol`, since an absolute error δ in `ln A` is a relative error δ in A;
    /// gas content and concentrations get `atol`.
    fn absolute_tolerances(&self, numerics: &Numerics) -> Vec<f64> {
        let mut a = vec![numerics.rtol; self.len()];
        a[self.gas_index()..].iter_mut().for_each(|v| *v = numerics.atol);
        a
    }

    /// Indices of the unknowns that enter the couplings non-locally.
    fn global_columns(&self) -> Vec<usize> {
        let mut c: Vec<usize> = (0..self.bubbles()).collect();
        if self.supply == GasSupply::Diffusive {
            c.push(self.gas_index());
        }
        c
    }
}

impl StructuredSystem for RadialSystem {
    fn len(&self) -> usize {
        self.gas_index()
            + if self.supply == GasSupply::Diffusive {
                1 + self.m
            } else {
                0
            }
    }

    fn couplings_len(&self) -> usize {
        2 * self.bubbles() + 1
    }

    fn couplings(&self, y: &[f64], g: &mut [f64]) {
        let n = self.bubbles();
        for k in 0..n {
            g[k] = self.size(y, k);
        }
        let pg = self.pressure(y, &g[..n]);
        g[2 * n] = pg;
        for k in 0..n {
            g[n + k] = if self.alive[k] {
                let s = g[k];
                let integral = if self.fluid.beta > 0.0 {
                    self.stretch_integral(y, k, s, |_, _| {})
                } else {
                    0.0
                };
                self.cells[k].relative_growth_rate(s, pg, integral, &self.fluid)
            } else {
                0.0
            };
        }
    }

    fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
        let n = self.bubbles();
        for k in 0..n {
            let (s, sigma) = (g[k], g[n + k]);
            dy[k] = sigma;
            let cell = &self.cells[k];
            let p = &self.polymer;
            for (j, &x) in cell.grid.centres.iter().enumerate() {
                let i = self.stretch_index(k, j);
                let (l_rr, l_tt) = if self.alive[k] {
                    cell.stretch_rates(s, sigma * s, x)
                } else {
                    (0.0, 0.0)
                };
                for (q, mode) in p.modes.iter().enumerate() {
                    let iq = i + q * p.comps;
                    p.log_rates(mode, &y[iq..], l_rr, l_tt, &mut dy[iq..iq + p.comps]);
                }
            }
        }
        if self.supply == GasSupply::Diffusive {
            let cell = &self.cells[0];
            let (s, pg) = (g[0], g[2 * n]);
            let grid = &cell.grid;
            let i0 = self.gas_index();
            let c = &y[i0 + 1..];
            let nd = self.fluid.n;
            let surface = self.gas.henry_concentration(pg);
            // Flux J_{j−½} through the inner face of cell j (positive outward).
            let mut j_in = -nd * cell.dimension.diffusion_kernel(s) * (c[0] - surface) / grid.centres[0];
            dy[i0] = -j_in;
            for j in 0..self.m {
                let j_out = if j + 1 < self.m {
                    -nd * cell.dimension.diffusion_kernel(s + grid.faces[j + 1]) * (c[j + 1] - c[j])
                        / (grid.centres[j + 1] - grid.centres[j])
                } else {
                    0.0
                };
                dy[i0 + 1 + j] = (j_in - j_out) / (grid.faces[j + 1] - grid.faces[j]);
                j_in = j_out;
            }
        }
    }

    /// Exact but for the `rr ↔ zz` entries of FENE-P circles (module doc): the stretch
    /// rows are a 2 × 2 (or banded 3 × 3) block per mode and cell, the concentrations
    /// tridiagonal.
    fn local_jacobian(&self, y: &[f64], g: &[f64], _f: &[f64], t: &mut Tridiagonal, u: &mut [f64]) -> usize {
        let n = self.bubbles();
        let len = self.len();
        u.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            u[(n + k) * len + k] = 1.0;
            let (s, sigma) = (g[k], g[n + k]);
            let cell = &self.cells[k];
            let d = cell.dimension.d();
            let p = &self.polymer;
            for (j, &x) in cell.grid.centres.iter().enumerate() {
                let i0 = self.stretch_index(k, j);
                let (l_rr, l_tt) = if self.alive[k] {
                    cell.stretch_rates(s, sigma * s, x)
                } else {
                    (0.0, 0.0)
                };
                for (q, mode) in p.modes.iter().enumerate() {
                    let i = i0 + q * p.comps;
                    let block = p.log_jacobian(mode, &y[i..], l_rr, l_tt);
                    for c in 0..p.comps {
                        t.diag[i + c] = block[c][c];
                        t.lower[i + c] = if c > 0 { block[c][c - 1] } else { 0.0 };
                        t.upper[i + c] = if c + 1 < p.comps { block[c][c + 1] } else { 0.0 };
                    }
                    if self.alive[k] {
                        // 2 L = 2 c σ s/(x + s): c = −(d−1)/d for rr, 1/d for θθ; every
                        // model's log rate is 2 L_k plus a function of A.
                        let ds = 2.0 * sigma * x / ((x + s) * (x + s));
                        let dsigma = 2.0 * s / (x + s);
                        let (c_rr, c_tt) = (-(d - 1.0) / d, 1.0 / d);
                        u[k * len + i] = c_rr * ds;
                        u[k * len + i + 1] = c_tt * ds;
                        u[(n + k) * len + i] = c_rr * dsigma;
                        u[(n + k) * len + i + 1] = c_tt * dsigma;
                    }
                }
            }
        }
        if self.supply == GasSupply::Diffusive {
            let cell = &self.cells[0];
            let dim = cell.dimension;
            let grid = &cell.grid;
            let (s, pg) = (g[0], g[2 * n]);
            let i0 = self.gas_index();
            let c = &y[i0 + 1..];
            let nd = self.fluid.n;
            let m = self.m;
            // Conductances G_i of face i (G_0 at the bubble) and their s-derivatives.
            let conductance = |i: usize| -> (f64, f64) {
                if i == 0 {
                    (
                        nd * dim.diffusion_kernel(s) / grid.centres[0],
                        nd * dim.diffusion_kernel_derivative(s) / grid.centres[0],
                    )
                } else if i < m {
                    let h = grid.centres[i] - grid.centres[i - 1];
                    let x = s + grid.faces[i];
                    (
                        nd * dim.diffusion_kernel(x) / h,
                        nd * dim.diffusion_kernel_derivative(x) / h,
                    )
                } else {
                    (0.0, 0.0)
                }
            };
            let surface = self.gas.henry_concentration(pg);
            let dsurface = self.gas.phi * (1.0 - self.gas.pa_over_pg0);
            let (g0, g0s) = conductance(0);
            // J_0 = −G_0 (c_0 − c_s): dm/dt = −J_0.
            t.upper[i0] = g0;
            u[i0] = g0s * (c[0] - surface);
            u[2 * n * len + i0] = -g0 * dsurface;
            let mut dj_in_ds = -g0s * (c[0] - surface);
            let mut g_in = g0;
            for j in 0..m {
                let row = i0 + 1 + j;
                let dx = grid.faces[j + 1] - grid.faces[j];
                let (g_out, g_out_s) = conductance(j + 1);
                let dj_out_ds = if j + 1 < m { -g_out_s * (c[j + 1] - c[j]) } else { 0.0 };
                t.diag[row] = -(g_in + g_out) / dx;
                if j > 0 {
                    t.lower[row] = g_in / dx;
                }
                if j + 1 < m {
                    t.upper[row] = g_out / dx;
                }
                u[row] = (dj_in_ds - dj_out_ds) / dx;
                if j == 0 {
                    u[2 * n * len + row] = g0 * dsurface / dx;
                }
                dj_in_ds = dj_out_ds;
                g_in = g_out;
            }
        }
        0
    }

    /// Exact in the stretches; differenced in the few global unknowns (sizes, m).
    fn coupling_gradient(&self, y: &[f64], g: &[f64], grad: &mut [f64]) {
        let n = self.bubbles();
        let len = self.len();
        grad.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            if !self.alive[k] {
                continue;
            }
            let s = g[k];
            grad[k * len + k] = s;
            if self.fluid.beta > 0.0 {
                let cell = &self.cells[k];
                let d = cell.dimension.d();
                let coef = (d - 1.0) / d * self.fluid.beta / cell.resistance(s, self.fluid.beta);
                let row = (n + k) * len;
                let p = &self.polymer;
                self.stretch_integral(y, k, s, |j, w| {
                    let i0 = self.stretch_index(k, j);
                    for (q, weight) in p.weights.iter().enumerate() {
                        let i = i0 + q * p.comps;
                        let cw = coef * w * weight;
                        let dd = p.stress_difference_gradient(&y[i..]);
                        for c in 0..p.comps {
                            grad[row + i + c] = cw * dd[c];
                        }
                    }
                });
            }
        }
        let r = self.couplings_len();
        let mut yp = y.to_vec();
        let mut gp = vec![0.0; r];
        for col in self.global_columns() {
            let h = f64::EPSILON.sqrt() * y[col].abs().max(1.0);
            yp[col] = y[col] + h;
            self.couplings(&yp, &mut gp);
            yp[col] = y[col];
            for q in 0..r {
                grad[q * len + col] = (gp[q] - g[q]) / h;
            }
        }
    }
}

/// Column names of a run: sizes, pressures, radii, relative ratios, residuals.
pub(crate) fn columns(n: usize, diffusive: bool) -> Vec<String> {
    let mut c = vec![];
    for k in 1..=n {
        c.push(format!("size_{k}"));
    }
    for k in 1..=n {
        c.push(format!("pg_{k}"));
    }
    for k in 1..=n {
        c.push(format!("radius_{k}"));
    }
    for k in 2..=n {
        c.push(format!("rel_ratio_{k}"));
    }
    if diffusive {
        c.push("c_surface".into());
        c.push("dissolved_gas".into());
    }
    c.push("gas_defect".into());
    c.push("min_eig_a".into());
    c
}

impl RadialSystem {
    /// The radial fields of every bubble for state `y`: `A_rr`, `A_tt` of the first mode, their
    /// difference `N1 = A_rr − A_tt` (the first normal stretch difference of eq 35),
    /// `A_rr_q`, `A_tt_q` of mode q ≥ 2, `A_zz` (FENE-P circles), and `c` with diffusion.
    pub fn profiles(&self, y: &[f64]) -> Vec<Profile> {
        (0..self.bubbles())
            .map(|k| {
                let cell = &self.cells[k];
                let s = self.size(y, k);
                let x = cell.grid.centres.clone();
                let r = x.iter().map(|&x| cell.dimension.radius_of_point(s, x)).collect();
                let p = &self.polymer;
                let component = |q: usize, c: usize| -> Vec<f64> {
                    (0..self.m)
                        .map(|j| y[self.stretch_index(k, j) + q * p.comps + c].exp())
                        .collect()
                };
                let (a_rr, a_tt) = (component(0, 0), component(0, 1));
                let n1 = a_rr.iter().zip(&a_tt).map(|(a, b)| a - b).collect();
                let mut fields = vec![
                    ("A_rr".to_string(), a_rr),
                    ("A_tt".to_string(), a_tt),
                    ("N1".to_string(), n1),
                ];
                // Further modes, and A_zz where it is an unknown: suffixed by the mode's number.
                for q in 0..p.modes.len() {
                    let tag = if q == 0 { String::new() } else { format!("_{}", q + 1) };
                    if q > 0 {
                        fields.push((format!("A_rr{tag}"), component(q, 0)));
                        fields.push((format!("A_tt{tag}"), component(q, 1)));
                    }
                    if p.comps == 3 {
                        fields.push((format!("A_zz{tag}"), component(q, 2)));
                    }
                }
                if self.supply == GasSupply::Diffusive {
                    fields.push(("c".to_string(), y[self.gas_index() + 1..].to_vec()));
                }
                Profile {
                    bubble: k + 1,
                    x,
                    r,
                    fields,
                }
            })
            .collect()
    }

    /// One sample row for state `y`.
    fn row(&self, y: &[f64], total0: f64) -> Vec<f64> {
        let n = self.bubbles();
        let mut g = vec![0.0; self.couplings_len()];
        self.couplings(y, &mut g);
        // The gas pressure of a bubble that has dissolved to nothing is undefined (NaN, an
        // empty cell), not infinite.
        let pg = if g[2 * n].is_finite() { g[2 * n] } else { f64::NAN };
        let mut row: Vec<f64> = g[..n].to_vec();
        row.extend(std::iter::repeat_n(pg, n));
        row.extend((0..n).map(|k| self.cells[k].dimension.radius(g[k])));
        let s10 = self.cells[0].initial_size;
        for k in 1..n {
            // Undefined (NaN, an empty cell in the CSV) once bubble 1 has dissolved.
            let ratio = if g[0] > 0.0 {
                (g[k] / g[0]) / (self.cells[k].initial_size / s10)
            } else {
                f64::NAN
            };
            row.push(ratio);
        }
        if self.supply == GasSupply::Diffusive {
            let i = self.gas_index();
            row.push(self.gas.henry_concentration(pg));
            row.push(self.gas_total(y) - y[i]);
        }
        row.push((self.gas_total(y) - total0) / total0);
        row.push(self.min_eigenvalue(y));
        row
    }
}

/// Integrate a model from its initial state to `numerics.t_end`, streaming
/// samples, checking invariants at every step and handling dissolving bubbles.
pub(crate) fn integrate(
    mut sys: RadialSystem,
    numerics: &Numerics,
    observer: &mut dyn Observer,
) -> Result<RunOutcome, ModelError> {
    let n = sys.bubbles();
    let diffusive = sys.supply == GasSupply::Diffusive;
    let cols = columns(n, diffusive);
    observer.start(&cols)?;
    let y0 = sys.initial_state();
    let total0 = sys.gas_total(&y0);
    let times = numerics.sampling.times(numerics.t_end);
    let opts = Options {
        rtol: numerics.rtol,
        atol: numerics.atol,
        max_steps: numerics.max_steps,
        atol_per_component: Some(sys.absolute_tolerances(numerics)),
        ..Options::default()
    };
    let mut events = vec![];
    let mut gas_error: f64 = 0.0;
    let mut min_eig = f64::INFINITY;
    let mut last_row = sys.row(&y0, total0);
    observer.sample(0.0, &last_row)?;
    let mut t_last = 0.0;
    let mut status = RunStatus::Completed;
    let mut it = match Integrator::new(&sys, 0.0, &y0, opts) {
        Ok(it) => Some(it),
        Err(e) => {
            status = RunStatus::Failed {
                t: 0.0,
                message: e.to_string(),
            };
            None
        }
    };
    let mut next = 1;
    let mut buf = vec![0.0; y0.len()];
    let mut profile_times: Vec<f64> = numerics
        .profile_times
        .iter()
        .copied()
        .filter(|&t| t < numerics.t_end)
        .collect();
    profile_times.sort_by(f64::total_cmp);
    let mut next_profile = 0;
    while next_profile < profile_times.len() && profile_times[next_profile] <= 0.0 {
        observer.profiles(0.0, &sys.profiles(&y0))?;
        next_profile += 1;
    }
    let gas_tolerance = 1e-9;
    while let Some(integ) = it.as_mut() {
        if integ.t() >= numerics.t_end {
            break;
        }
        if crate::model::interrupt::requested() {
            status = RunStatus::Interrupted { t: integ.t() };
            break;
        }
        if let Err(e) = integ.step(&sys, numerics.t_end) {
            status = RunStatus::Failed {
                t: integ.t(),
                message: e.to_string(),
            };
            break;
        }
        let t = integ.t();
        while next < times.len() && times[next] <= t {
            integ.interpolate(times[next], &mut buf);
            last_row = sys.row(&buf, total0);
            observer.sample(times[next], &last_row)?;
            t_last = times[next];
            next += 1;
        }
        while next_profile < profile_times.len() && profile_times[next_profile] <= t {
            integ.interpolate(profile_times[next_profile], &mut buf);
            observer.profiles(profile_times[next_profile], &sys.profiles(&buf))?;
            next_profile += 1;
        }
        // Run-time invariants on the step state.
        let y = integ.y().to_vec();
        let err = ((sys.gas_total(&y) - total0) / total0).abs();
        gas_error = gas_error.max(err);
        min_eig = min_eig.min(sys.min_eigenvalue(&y));
        if err.is_nan() || err > gas_tolerance {
            status = RunStatus::Failed {
                t,
                message: format!("gas conservation violated: relative error {err:e} exceeds {gas_tolerance:e}"),
            };
            break;
        }
        // Dissolving bubbles (Ostwald ripening with finite Γ).
        let mut changed = false;
        for k in 0..n {
            let threshold = (VANISHED * sys.cells[k].initial_size).ln();
            if sys.alive[k] && y[k] < threshold {
                sys.alive[k] = false;
                changed = true;
                // When, within the step: bisect the dense output for ln s_k = threshold.
                let (mut lo, mut hi) = (integ.t_prev(), t);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    integ.interpolate(mid, &mut buf);
                    if buf[k] < threshold { hi = mid } else { lo = mid }
                }
                events.push(ModelEvent {
                    t: hi,
                    what: format!(
                        "bubble {} dissolved (size below {VANISHED:e} of its initial size); its gas stays in the system",
                        k + 1
                    ),
                });
            }
        }
        if changed {
            if sys.alive.iter().all(|a| !a) || diffusive {
                // Nothing left to grow: stop here, recording the final state.
                last_row = sys.row(&y, total0);
                observer.sample(t, &last_row)?;
                t_last = t;
                status = RunStatus::Dissolved {
                    t,
                    message: if n == 1 {
                        "the bubble dissolved".into()
                    } else {
                        "every bubble dissolved".into()
                    },
                };
                break;
            }
            if let Err(e) = integ.reset(&sys, &y) {
                status = RunStatus::Failed {
                    t,
                    message: e.to_string(),
                };
                break;
            }
        }
    }
    // A run that failed keeps its last accepted state as the final sample, so the
    // time series shows where it went wrong.
    if let (RunStatus::Failed { .. } | RunStatus::Interrupted { .. }, Some(integ)) = (&status, it.as_ref())
        && integ.t() > t_last
    {
        last_row = sys.row(integ.y(), total0);
        observer.sample(integ.t(), &last_row)?;
        t_last = integ.t();
    }
    let y_final = it.as_ref().map_or(y0.clone(), |i| i.y().to_vec());
    observer.profiles(it.as_ref().map_or(0.0, |i| i.t()), &sys.profiles(&y_final))?;
    let solver = it.map(|i| i.stats().clone()).unwrap_or_default();
    let invariants = vec![
        InvariantReport {
            name: "gas_defect".into(),
            description: "max over steps of |total gas − initial| / initial (bubbles + solution)".into(),
            max_abs: gas_error,
        },
        InvariantReport {
            name: "min_eig_a".into(),
            description: "smallest eigenvalue of A over all cells and steps (must stay > 0)".into(),
            max_abs: min_eig,
        },
    ];
    Ok(RunOutcome {
        size_label: sys.cells[0].dimension.size_label().into(),
        columns: cols,
        t_final: t_last,
        final_values: last_row,
        invariants,
        events,
        solver,
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::finite_difference_gradient;
    use crate::radial::grid::LagrangianGrid;

    fn cell(dim: Dimension, s0: f64, fluid: Option<f64>, m: usize) -> RadialCell {
        let extent = fluid.unwrap_or(1e4 * 50.0);
        RadialCell {
            dimension: dim,
            initial_size: s0,
            fluid,
            grid: LagrangianGrid::new(m, s0, extent, fluid.is_none()),
        }
    }

    /// The paper's fluid and two modes (β 0.5 at λ 1, 0.2 at λ 0.3) of every other model.
    fn rheologies() -> Vec<Rheology> {
        let modes = vec![Mode { beta: 0.5, ratio: 1.0 }, Mode { beta: 0.2, ratio: 0.3 }];
        let mut out = vec![Rheology::default()];
        for model in [
            Model::OldroydB,
            Model::Giesekus { alpha: 0.3 },
            Model::PttLinear { epsilon: 0.2 },
            Model::PttExponential { epsilon: 0.2 },
            Model::FeneP { l2: 30.0 },
            Model::FeneCr { l2: 30.0 },
        ] {
            out.push(Rheology {
                model,
                modes: modes.clone(),
            });
        }
        out
    }

    #[test]
    fn analytic_local_jacobian_matches_differences() {
        let fluid = Dimensionless {
            beta: 0.7,
            de: 2.0,
            gamma: 5.0,
            n: 0.5,
            ..Dimensionless::default()
        };
        for rheology in rheologies() {
            for dim in [Dimension::Sphere, Dimension::Circle] {
                for diffusive in [false, true] {
                    let (cells, supply) = if diffusive {
                        (vec![cell(dim, 1.0, Some(20.0), 7)], GasSupply::Diffusive)
                    } else {
                        (
                            vec![cell(dim, 1.0, None, 7), cell(dim, 0.3, None, 7)],
                            GasSupply::Instant {
                                total: 4.5,
                                reservoir: 10.0,
                            },
                        )
                    };
                    let nb = cells.len();
                    let sys = RadialSystem::new(fluid, &rheology, cells, vec![1.0; nb], supply);
                    let mut y = sys.initial_state();
                    for (i, v) in y.iter_mut().enumerate() {
                        *v += 0.2 * ((i as f64) * 1.3).sin();
                    }
                    let (n, r) = (sys.len(), sys.couplings_len());
                    let mut g = vec![0.0; r];
                    let mut f = vec![0.0; n];
                    sys.rhs(&y, &mut g, &mut f);
                    let (mut t1, mut t2) = (Tridiagonal::zeros(n), Tridiagonal::zeros(n));
                    let (mut u1, mut u2) = (vec![0.0; n * r], vec![0.0; n * r]);
                    sys.local_jacobian(&y, &g, &f, &mut t1, &mut u1);
                    crate::ode::finite_difference_local_jacobian(&sys, &y, &g, &f, &mut t2, &mut u2);
                    // The colored differences assume a band of width one; FENE-P circles
                    // reach two further (rr ↔ zz, left out by design): difference column by
                    // column there.
                    if sys.polymer.comps == 3 {
                        let mut yp = y.clone();
                        let mut fp = vec![0.0; n];
                        for col in 0..n {
                            let h = f64::EPSILON.sqrt() * y[col].abs().max(1.0);
                            yp[col] = y[col] + h;
                            sys.local_rhs(&yp, &g, &mut fp);
                            yp[col] = y[col];
                            let d = |row: usize| (fp[row] - f[row]) / h;
                            t2.diag[col] = d(col);
                            if col > 0 {
                                t2.upper[col - 1] = d(col - 1);
                            }
                            if col + 1 < n {
                                t2.lower[col + 1] = d(col + 1);
                            }
                        }
                    }
                    let close = |a: f64, b: f64| (a - b).abs() < 1e-5 * (1.0 + b.abs());
                    let what = format!("{} {dim:?} {diffusive}", rheology.model);
                    for i in 0..n {
                        assert!(
                            close(t1.diag[i], t2.diag[i]),
                            "{what} diag {i}: {} vs {}",
                            t1.diag[i],
                            t2.diag[i]
                        );
                        assert!(
                            i == 0 || close(t1.lower[i], t2.lower[i]),
                            "{what} lower {i}: {} vs {}",
                            t1.lower[i],
                            t2.lower[i]
                        );
                        assert!(
                            i + 1 == n || close(t1.upper[i], t2.upper[i]),
                            "{what} upper {i}: {} vs {}",
                            t1.upper[i],
                            t2.upper[i]
                        );
                    }
                    for (q, (a, b)) in u1.iter().zip(&u2).enumerate() {
                        assert!(close(*a, *b), "{what} U[{}][{}]: {a} vs {b}", q / n, q % n);
                    }
                }
            }
        }
    }

    #[test]
    fn analytic_coupling_gradient_matches_differences() {
        let fluid = Dimensionless {
            beta: 0.7,
            de: 2.0,
            gamma: 5.0,
            ..Dimensionless::default()
        };
        for (rheology, dim, diffusive) in rheologies().into_iter().flat_map(|r| {
            [Dimension::Sphere, Dimension::Circle]
                .into_iter()
                .flat_map(move |d| [(r.clone(), d, false), (r.clone(), d, true)])
        }) {
            let (cells, supply) = if diffusive {
                (vec![cell(dim, 1.0, Some(20.0), 8)], GasSupply::Diffusive)
            } else {
                (
                    vec![cell(dim, 1.0, None, 8), cell(dim, 0.3, None, 8)],
                    GasSupply::Instant {
                        total: 1.3 + 0.32 * 10.0,
                        reservoir: 10.0,
                    },
                )
            };
            let nb = cells.len();
            let sys = RadialSystem::new(
                Dimensionless { n: 0.5, ..fluid },
                &rheology,
                cells,
                vec![1.0; nb],
                supply,
            );
            let mut y = sys.initial_state();
            for (i, v) in y.iter_mut().enumerate().skip(nb) {
                *v += 0.3 * ((i as f64) * 0.7).sin();
            }
            let r = sys.couplings_len();
            let mut g = vec![0.0; r];
            sys.couplings(&y, &mut g);
            let mut exact = vec![0.0; r * sys.len()];
            let mut fd = vec![0.0; r * sys.len()];
            sys.coupling_gradient(&y, &g, &mut exact);
            finite_difference_gradient(&sys, &y, &g, &mut fd);
            for (a, b) in exact.iter().zip(&fd) {
                assert!(
                    (a - b).abs() < 1e-5 * (1.0 + b.abs()),
                    "{} {dim:?} {diffusive}: {a} vs {b}",
                    rheology.model
                );
            }
        }
    }
}
