//! ROS34PW2: a 4-stage, order-3, L-stable, stiffly accurate Rosenbrock–Wanner
//! method with an embedded order-2 solution for error control
//! (J. Rang and L. Angermann, *New Rosenbrock W-methods of order 3 for partial
//! differential algebraic equations of index 1*, BIT 45 (2005) 761–787).
//!
//! In the form of Hairer & Wanner (*Solving ODEs II*, §IV.7), with `W = I − γhJ`,
//!
//! ```text
//! W k_i = h f(y_n + Σ_{j<i} a_ij k_j) + h J Σ_{j<i} γ_ij k_j,   i = 1..4
//! y_{n+1} = y_n + Σ b_i k_i,     error estimate  Σ (b_i − b̂_i) k_i.
//! ```
//!
//! W is factored once per step ([`super::linalg`]). Samples between steps come
//! from cubic Hermite interpolation, which is third order like the method and,
//! being linear in (y, f), keeps every linear invariant of the system.

use super::SolverStats;
use super::StructuredSystem;
use super::linalg::{ShiftedSolver, StructuredJacobian, Tridiagonal};

// Coefficients as published (17 significant digits). They are public so that the
// hex step (a W-method with the same tableau) uses this one copy.
/// The diagonal γ of ROS34PW2 (`W = I − γhJ`).
#[allow(clippy::excessive_precision)]
pub const GAMMA: f64 = 4.358_665_215_084_590e-1;
/// The stage coefficients a_ij (j < i) of ROS34PW2.
#[allow(clippy::excessive_precision)]
pub const A: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [8.717_330_430_169_180e-1, 0.0, 0.0],
    [8.445_706_001_536_942e-1, -1.129_906_423_639_798e-1, 0.0],
    [0.0, 0.0, 1.0],
];
/// The coupling coefficients γ_ij (j < i) of ROS34PW2.
#[allow(clippy::excessive_precision)]
pub const G: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [-8.717_330_430_169_180e-1, 0.0, 0.0],
    [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, 0.0],
    [
        2.421_238_070_609_535e-1,
        -1.223_250_583_904_515,
        5.452_602_553_351_021e-1,
    ],
];
/// The weights of the third-order solution.
#[allow(clippy::excessive_precision)]
pub const B: [f64; 4] = [
    2.421_238_070_609_535e-1,
    -1.223_250_583_904_515,
    1.545_260_255_335_102,
    4.358_665_215_084_590e-1,
];
/// The weights of the embedded second-order solution.
#[allow(clippy::excessive_precision)]
pub const BHAT: [f64; 4] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];

/// Error-control and step-size settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step (None: chosen from the initial rates).
    pub h_init: Option<f64>,
    /// Largest step.
    pub h_max: f64,
    /// Step budget (accepted + rejected).
    pub max_steps: usize,
    /// Per-component absolute tolerances replacing `atol` (e.g. `rtol` for
    /// logarithmic unknowns, whose absolute error is a relative error).
    pub atol_per_component: Option<Vec<f64>>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: 1e-9,
            h_init: None,
            h_max: f64::INFINITY,
            max_steps: 1_000_000,
            atol_per_component: None,
        }
    }
}

/// Why integration stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// The step size fell below round-off level.
    #[error("step size {h:e} too small at t = {t} (the solution is singular or the tolerances unreachable)")]
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// Step size attempted.
        h: f64,
    },
    /// The step budget ran out.
    #[error("step budget of {0} exhausted at t = {1}")]
    MaxSteps(usize, f64),
    /// The initial state gave a non-finite rate.
    #[error("the right-hand side is not finite at the initial state")]
    NonFiniteInitial,
}

/// A one-step integrator that owns the state and borrows the system at each call.
#[derive(Debug, Clone)]
pub struct Integrator {
    opts: Options,
    t: f64,
    y: Vec<f64>,
    f: Vec<f64>,
    h: f64,
    t_prev: f64,
    y_prev: Vec<f64>,
    f_prev: Vec<f64>,
    last_rejected: bool,
    stats: SolverStats,
    g: Vec<f64>,
    work: Workspace,
}

/// Buffers of a step, kept between steps so that stepping does not allocate.
#[derive(Debug, Clone, Default)]
struct Workspace {
    k: [Vec<f64>; 4],
    ys: Vec<f64>,
    fs: Vec<f64>,
    acc: Vec<f64>,
    jacc: Vec<f64>,
    y_new: Vec<f64>,
    err: Vec<f64>,
    f_new: Vec<f64>,
}

impl Workspace {
    fn resize(&mut self, n: usize) {
        let Workspace {
            k,
            ys,
            fs,
            acc,
            jacc,
            y_new,
            err,
            f_new,
        } = self;
        for v in k.iter_mut().chain([ys, fs, acc, jacc, y_new, err, f_new]) {
            v.resize(n, 0.0);
        }
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Integrator {
    /// Start at `(t0, y0)`.
    pub fn new<S: StructuredSystem + ?Sized>(sys: &S, t0: f64, y0: &[f64], opts: Options) -> Result<Self, SolverError> {
        let n = sys.len();
        let mut g = vec![0.0; sys.couplings_len()];
        let mut f = vec![0.0; n];
        sys.rhs(y0, &mut g, &mut f);
        if !finite(&f) {
            return Err(SolverError::NonFiniteInitial);
        }
        let h = opts.h_init.unwrap_or_else(|| {
            // Hairer's heuristic: a step over which the solution changes by ~1% of its scale.
            let d0 = rms(y0, y0, &opts);
            let d1 = rms(&f, y0, &opts);
            let h = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
            h.min(opts.h_max)
        });
        Ok(Self {
            opts,
            t: t0,
            y: y0.to_vec(),
            f: f.clone(),
            h,
            t_prev: t0,
            y_prev: y0.to_vec(),
            f_prev: f,
            last_rejected: false,
            stats: SolverStats {
                rhs_evaluations: 1,
                ..SolverStats::default()
            },
            g,
            work: Workspace::default(),
        })
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }

    /// Statistics so far.
    pub fn stats(&self) -> &SolverStats {
        &self.stats
    }

    /// Replace the state after a discontinuous change of the system (an event):
    /// the rate is recomputed and the next step restarts conservatively.
    pub fn reset<S: StructuredSystem + ?Sized>(&mut self, sys: &S, y: &[f64]) -> Result<(), SolverError> {
        self.y.copy_from_slice(y);
        sys.rhs(&self.y, &mut self.g, &mut self.f);
        self.stats.rhs_evaluations += 1;
        if !finite(&self.f) {
            return Err(SolverError::NonFiniteInitial);
        }
        self.t_prev = self.t;
        self.y_prev.copy_from_slice(y);
        self.f_prev.copy_from_slice(&self.f);
        self.h = (self.h * 0.1).max(1e-8);
        Ok(())
    }

    /// State at `t` in `[t_prev, t]` by cubic Hermite interpolation.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_prev;
        if h <= 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let s = ((t - self.t_prev) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        for i in 0..out.len() {
            out[i] = h00 * self.y_prev[i] + h10 * h * self.f_prev[i] + h01 * self.y[i] + h11 * h * self.f[i];
        }
    }

    /// Take one accepted step, not past `t_limit`.
    pub fn step<S: StructuredSystem + ?Sized>(&mut self, sys: &S, t_limit: f64) -> Result<(), SolverError> {
        let n = sys.len();
        let jac = self.jacobian(sys);
        let mut ws = std::mem::take(&mut self.work);
        ws.resize(n);
        let result = self.attempt(sys, t_limit, &jac, &mut ws);
        self.work = ws;
        result
    }

    /// Attempt steps from the current state with Jacobian `jac` until one is accepted.
    fn attempt<S: StructuredSystem + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        jac: &StructuredJacobian,
        ws: &mut Workspace,
    ) -> Result<(), SolverError> {
        let n = sys.len();
        let Workspace {
            k,
            ys,
            fs,
            acc,
            jacc,
            y_new,
            err,
            f_new,
        } = ws;
        loop {
            if self.stats.steps + self.stats.rejected >= self.opts.max_steps {
                return Err(SolverError::MaxSteps(self.opts.max_steps, self.t));
            }
            let mut h = self.h.min(self.opts.h_max);
            let remaining = t_limit - self.t;
            if h >= remaining {
                h = remaining;
            } else if h > 0.5 * remaining {
                h = 0.5 * remaining; // avoid a tiny last step
            }
            if h <= 1e-14 * self.t.abs().max(1.0) {
                return Err(SolverError::StepTooSmall { t: self.t, h });
            }
            let solver: Option<ShiftedSolver> = jac.factor_shifted(GAMMA * h);
            let Some(solver) = solver else {
                self.reject(4.0);
                continue;
            };
            let mut ok = true;
            for i in 0..4 {
                ys.copy_from_slice(&self.y);
                acc.iter_mut().for_each(|v| *v = 0.0);
                for j in 0..i {
                    if A[i][j] != 0.0 {
                        for (a, kj) in ys.iter_mut().zip(&k[j]) {
                            *a += A[i][j] * kj;
                        }
                    }
                    if G[i][j] != 0.0 {
                        for (a, kj) in acc.iter_mut().zip(&k[j]) {
                            *a += G[i][j] * kj;
                        }
                    }
                }
                if i == 0 {
                    fs.copy_from_slice(&self.f);
                } else {
                    sys.rhs(ys, &mut self.g, fs);
                    self.stats.rhs_evaluations += 1;
                }
                jac.mul(acc, jacc);
                for m in 0..n {
                    k[i][m] = h * (fs[m] + jacc[m]);
                }
                solver.solve(&jac.vt, &mut k[i]);
                if !finite(&k[i]) {
                    ok = false;
                    break;
                }
            }
            if !ok {
                self.reject(4.0);
                continue;
            }
            y_new.copy_from_slice(&self.y);
            err.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..4 {
                for m in 0..n {
                    y_new[m] += B[i] * k[i][m];
                    err[m] += (B[i] - BHAT[i]) * k[i][m];
                }
            }
            let e = rms_pair(err, &self.y, y_new, &self.opts);
            if !e.is_finite() || e > 1.0 {
                let fac = if e.is_finite() {
                    (0.9 * e.powf(-1.0 / 3.0)).max(0.2)
                } else {
                    0.25
                };
                self.reject(1.0 / fac);
                // the state did not change; the Jacobian can be reused
                continue;
            }
            // Accept.
            sys.rhs(y_new, &mut self.g, f_new);
            self.stats.rhs_evaluations += 1;
            if !finite(f_new) {
                self.reject(4.0);
                continue;
            }
            self.t_prev = self.t;
            std::mem::swap(&mut self.y_prev, &mut self.y);
            std::mem::swap(&mut self.f_prev, &mut self.f);
            std::mem::swap(&mut self.y, y_new);
            std::mem::swap(&mut self.f, f_new);
            self.t = if h == remaining { t_limit } else { self.t + h };
            self.stats.steps += 1;
            let mut fac = if e > 0.0 { 0.9 * e.powf(-1.0 / 3.0) } else { 5.0 };
            fac = fac.clamp(0.2, 5.0);
            if self.last_rejected {
                fac = fac.min(1.0);
            }
            self.last_rejected = false;
            // Keep the proposed step (not the clipped one) when the limit clipped it.
            self.h = (h * fac).max(if h < self.h { self.h.min(h * 5.0) } else { 0.0 });
            return Ok(());
        }
    }

    fn reject(&mut self, divide: f64) {
        self.stats.rejected += 1;
        self.h /= divide;
        self.last_rejected = true;
    }

    /// `J = T + U Vᵀ` at the current state, from the system's local Jacobian
    /// (by default: differences) and its coupling gradient.
    fn jacobian<S: StructuredSystem + ?Sized>(&mut self, sys: &S) -> StructuredJacobian {
        let n = sys.len();
        let r = sys.couplings_len();
        self.stats.jacobians += 1;
        sys.couplings(&self.y, &mut self.g);
        let mut t = Tridiagonal::zeros(n);
        let mut u = vec![0.0; n * r];
        self.stats.rhs_evaluations += sys.local_jacobian(&self.y, &self.g, &self.f, &mut t, &mut u);
        let mut vt = vec![0.0; n * r];
        sys.coupling_gradient(&self.y, &self.g, &mut vt);
        StructuredJacobian { t, u, vt, rank: r }
    }
}

fn atol(o: &Options, i: usize) -> f64 {
    o.atol_per_component.as_ref().map_or(o.atol, |a| a[i])
}

fn rms(v: &[f64], y: &[f64], o: &Options) -> f64 {
    let s: f64 = v
        .iter()
        .zip(y)
        .enumerate()
        .map(|(i, (a, b))| (a / (atol(o, i) + o.rtol * b.abs())).powi(2))
        .sum();
    (s / v.len().max(1) as f64).sqrt()
}

/// Weighted RMS norm of the error estimate `e` (Hairer's `err`).
fn rms_pair(e: &[f64], y0: &[f64], y1: &[f64], o: &Options) -> f64 {
    let s: f64 = e
        .iter()
        .zip(y0.iter().zip(y1))
        .enumerate()
        .map(|(i, (a, (b, c)))| (a / (atol(o, i) + o.rtol * b.abs().max(c.abs()))).powi(2))
        .sum();
    (s / e.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stiff linear system `y' = diag(λ) y + 0.1 (Σ y) 1`: diagonal plus rank one.
    struct Linear {
        lambda: Vec<f64>,
    }
    impl StructuredSystem for Linear {
        fn len(&self) -> usize {
            self.lambda.len()
        }
        fn couplings_len(&self) -> usize {
            1
        }
        fn couplings(&self, y: &[f64], g: &mut [f64]) {
            g[0] = y.iter().sum::<f64>();
        }
        fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
            for i in 0..y.len() {
                dy[i] = self.lambda[i] * y[i] + 0.1 * g[0];
            }
        }
    }

    /// Integrate to `t_end`, returning the state and stats.
    fn solve<S: StructuredSystem>(s: &S, y0: &[f64], t_end: f64, o: Options) -> (Vec<f64>, SolverStats) {
        let mut it = Integrator::new(s, 0.0, y0, o).unwrap();
        while it.t() < t_end {
            it.step(s, t_end).unwrap();
        }
        (it.y().to_vec(), it.stats().clone())
    }

    /// Nonlinear scalar system with known solution: y' = −y², y(0) = 1 → 1/(1+t);
    /// plus a stiff linear component z' = −1000 (z − cos t)… made autonomous with τ' = 1.
    struct Nonlinear;
    impl StructuredSystem for Nonlinear {
        fn len(&self) -> usize {
            3
        }
        fn couplings_len(&self) -> usize {
            1
        }
        fn couplings(&self, y: &[f64], g: &mut [f64]) {
            g[0] = y[2].cos(); // the clock y[2] drives the stiff component globally
        }
        fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0] * y[0];
            dy[1] = -1000.0 * (y[1] - g[0]);
            dy[2] = 1.0;
        }
    }

    #[test]
    fn linear_stiff_system_matches_matrix_exponential_solution() {
        // Eigen-decomposition free check: compare to a very tight run.
        let s = Linear {
            lambda: vec![-1.0, -10.0, -1000.0, -1e5, -0.5],
        };
        let y0 = vec![1.0, 2.0, 3.0, 4.0, 5.0];
        let (ya, st) = solve(
            &s,
            &y0,
            3.0,
            Options {
                rtol: 1e-6,
                atol: 1e-10,
                ..Options::default()
            },
        );
        let (yb, _) = solve(
            &s,
            &y0,
            3.0,
            Options {
                rtol: 1e-11,
                atol: 1e-14,
                ..Options::default()
            },
        );
        for i in 0..5 {
            assert!((ya[i] - yb[i]).abs() < 1e-5 * yb[i].abs().max(1e-3), "{i}");
        }
        // Stiffness must not dictate the step: an explicit method would need
        // more than 3/(2/1e5) = 1.5e5 steps; accuracy for the λ = −10 mode needs ~1e3.
        assert!(st.steps < 2000, "{} steps", st.steps);
    }

    #[test]
    fn observed_order_is_three_with_fixed_steps() {
        // Fixed steps (huge tolerance, h_max): error ∝ h³.
        let exact0 = 1.0 / (1.0 + 1.0);
        let mut errs = vec![];
        for &h in &[0.1, 0.05, 0.025] {
            let o = Options {
                rtol: 1e3,
                atol: 1e3,
                h_init: Some(h),
                h_max: h,
                ..Options::default()
            };
            let (y, _) = solve(&Nonlinear, &[1.0, 1.0, 0.0], 1.0, o);
            errs.push((y[0] - exact0).abs());
        }
        let p1 = (errs[0] / errs[1]).log2();
        let p2 = (errs[1] / errs[2]).log2();
        assert!(p1 > 2.8 && p2 > 2.8, "observed orders {p1:.3} {p2:.3} from {errs:?}");
    }

    #[test]
    fn error_control_meets_tolerance() {
        for &rtol in &[1e-4, 1e-6, 1e-8] {
            let o = Options {
                rtol,
                atol: rtol * 1e-3,
                ..Options::default()
            };
            let (y, _) = solve(&Nonlinear, &[1.0, 1.0, 0.0], 4.0, o);
            let err = (y[0] - 0.2).abs() / 0.2;
            assert!(err < 50.0 * rtol, "rtol {rtol}: error {err:e}");
        }
    }

    #[test]
    fn linear_invariant_is_kept_to_round_off() {
        // y0' = −y0 y1, y1' = +y0 y1 − y1 + y2... pairwise exchange keeps Σ y.
        struct Exchange;
        impl StructuredSystem for Exchange {
            fn len(&self) -> usize {
                4
            }
            fn couplings_len(&self) -> usize {
                1
            }
            fn couplings(&self, y: &[f64], g: &mut [f64]) {
                g[0] = y[0] * y[3]; // a global transfer between the ends
            }
            fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
                let f01 = 50.0 * (y[0] - y[1]);
                let f12 = 3.0 * (y[1] * y[1] - y[2]);
                let f23 = 0.5 * (y[2] - y[3]);
                dy[0] = -f01 - g[0];
                dy[1] = f01 - f12;
                dy[2] = f12 - f23;
                dy[3] = f23 + g[0];
            }
        }
        let mut it = Integrator::new(&Exchange, 0.0, &[1.0, 0.2, 0.1, 0.3], Options::default()).unwrap();
        let total0 = 1.6;
        let mut out = vec![0.0; 4];
        while it.t() < 10.0 {
            it.step(&Exchange, 10.0).unwrap();
            let s: f64 = it.y().iter().sum();
            assert!((s - total0).abs() < 1e-13, "{s}");
            it.interpolate(0.5 * (it.t_prev() + it.t()), &mut out);
            assert!((out.iter().sum::<f64>() - total0).abs() < 1e-13);
        }
    }
}
