//! Stiff ODE integration for systems whose Jacobian is *tridiagonal plus low rank*.
//!
//! Every 1-D model has this structure: each unknown (a stretch or a
//! concentration at a Lagrangian point) is driven by its neighbours and by a few
//! global quantities — the bubble growth rates and gas pressures — that depend on
//! all unknowns. We write the right-hand side as
//!
//! ```text
//! f(y) = φ(y, g(y)),     g ∈ ℝʳ, r small,
//! ```
//!
//! where ∂φ/∂y at fixed g is tridiagonal. Then `J = T + U Vᵀ` with
//! `T = ∂φ/∂y|_g`, `U = ∂φ/∂g`, `Vᵀ = ∂g/∂y`, and `I − γhJ` is solved by the
//! Woodbury identity in O(n r) ([`linalg`]). A general-purpose stiff solver sees
//! a dense Jacobian here (every stretch affects every growth rate); this one
//! makes a step cost a few sweeps over the grid.
//!
//! The integrator is ROS34PW2 ([`rosenbrock`]), an L-stable, stiffly accurate
//! Rosenbrock–Wanner method of order 3 with an embedded order-2 error estimate
//! (Rang & Angermann, BIT 45, 2005). Rosenbrock methods preserve linear
//! invariants exactly (up to round-off), so gas conservation written as a linear
//! invariant of the semi-discrete system holds to round-off.

pub mod krylov;
pub mod linalg;
pub mod rosenbrock;

pub use linalg::Tridiagonal;
pub use rosenbrock::{Integrator, Options, SolverError};

/// Integrator statistics, as every run reports them (`summary.json`).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobians: usize,
}

/// An autonomous ODE system `y' = φ(y, g(y))` with tridiagonal `∂φ/∂y|_g`.
pub trait StructuredSystem {
    /// Number of unknowns n.
    fn len(&self) -> usize;

    /// True for a system without unknowns.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of global couplings r.
    fn couplings_len(&self) -> usize;

    /// The global couplings `g(y)`.
    fn couplings(&self, y: &[f64], g: &mut [f64]);

    /// The local right-hand side `φ(y, g)`: component i may depend on
    /// `y[i-1], y[i], y[i+1]` and on any of `g`.
    fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]);

    /// `∂g/∂y` as an `r × n` row-major matrix. The default differences `g`
    /// column by column (O(n) evaluations of `g`); systems override it with the
    /// exact gradient, which the tests compare against this default.
    fn coupling_gradient(&self, y: &[f64], g: &[f64], grad: &mut [f64]) {
        finite_difference_gradient(self, y, g, grad);
    }

    /// The local Jacobian: `t = ∂φ/∂y|_g` (tridiagonal) and `u = ∂φ/∂g`
    /// (n × r, column k at `u[k n..]`), given `f = φ(y, g)`. Returns the number
    /// of evaluations of φ it made. The default differences φ (3 + r
    /// evaluations); systems override it with exact derivatives, which the
    /// tests compare against [`finite_difference_local_jacobian`].
    fn local_jacobian(&self, y: &[f64], g: &[f64], f: &[f64], t: &mut Tridiagonal, u: &mut [f64]) -> usize {
        finite_difference_local_jacobian(self, y, g, f, t, u)
    }

    /// The full right-hand side `f(y) = φ(y, g(y))`.
    fn rhs(&self, y: &[f64], g: &mut [f64], dy: &mut [f64]) {
        self.couplings(y, g);
        self.local_rhs(y, g, dy);
    }
}

/// Forward-difference local Jacobian (the default of
/// [`StructuredSystem::local_jacobian`]): T by three colored differences of
/// φ (columns three apart never share a row), U by one difference per coupling.
pub fn finite_difference_local_jacobian<S: StructuredSystem + ?Sized>(
    sys: &S,
    y: &[f64],
    g: &[f64],
    f0: &[f64],
    t: &mut Tridiagonal,
    u: &mut [f64],
) -> usize {
    let n = sys.len();
    let r = sys.couplings_len();
    let mut yp = y.to_vec();
    let mut fp = vec![0.0; n];
    let delta: Vec<f64> = y.iter().map(|v| f64::EPSILON.sqrt() * v.abs().max(1.0)).collect();
    for color in 0..3 {
        for j in (color..n).step_by(3) {
            yp[j] = y[j] + delta[j];
        }
        sys.local_rhs(&yp, g, &mut fp);
        for j in (color..n).step_by(3) {
            yp[j] = y[j];
            let inv = 1.0 / delta[j];
            if j > 0 {
                t.upper[j - 1] = (fp[j - 1] - f0[j - 1]) * inv;
            }
            t.diag[j] = (fp[j] - f0[j]) * inv;
            if j + 1 < n {
                t.lower[j + 1] = (fp[j + 1] - f0[j + 1]) * inv;
            }
        }
    }
    let mut gp = g.to_vec();
    for k in 0..r {
        let d = f64::EPSILON.sqrt() * g[k].abs().max(1.0);
        gp[k] = g[k] + d;
        sys.local_rhs(y, &gp, &mut fp);
        gp[k] = g[k];
        for m in 0..n {
            u[k * n + m] = (fp[m] - f0[m]) / d;
        }
    }
    3 + r
}

/// Forward-difference `∂g/∂y` (the default of [`StructuredSystem::coupling_gradient`]).
pub fn finite_difference_gradient<S: StructuredSystem + ?Sized>(sys: &S, y: &[f64], g: &[f64], grad: &mut [f64]) {
    let (n, r) = (sys.len(), sys.couplings_len());
    let mut yp = y.to_vec();
    let mut gp = vec![0.0; r];
    for j in 0..n {
        let h = f64::EPSILON.sqrt() * y[j].abs().max(1.0);
        yp[j] = y[j] + h;
        sys.couplings(&yp, &mut gp);
        yp[j] = y[j];
        for k in 0..r {
            grad[k * n + j] = (gp[k] - g[k]) / h;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Quadratic;
    impl StructuredSystem for Quadratic {
        fn len(&self) -> usize {
            3
        }
        fn couplings_len(&self) -> usize {
            2
        }
        fn couplings(&self, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] * y[1] + y[2];
            g[1] = y[2] * y[2];
        }
        fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
            dy.iter_mut().zip(y).for_each(|(d, v)| *d = -v + g[0] * g[1]);
        }
    }

    #[test]
    fn finite_difference_gradient_is_accurate() {
        let y = [1.5, -2.0, 0.5];
        let mut g = [0.0; 2];
        Quadratic.couplings(&y, &mut g);
        let mut grad = [0.0; 6];
        finite_difference_gradient(&Quadratic, &y, &g, &mut grad);
        let exact = [-2.0, 1.5, 1.0, 0.0, 0.0, 1.0];
        for (a, b) in grad.iter().zip(exact) {
            assert!((a - b).abs() < 1e-6);
        }
    }
}
