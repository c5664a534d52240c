//! A matrix-free Krylov solver for several right-hand sides of one operator: the
//! generalized conjugate residual method (GCR; Eisenstat, Elman and Schultz, SIAM J.
//! Numer. Anal. 20, 1983) with its search directions kept from one right-hand side to
//! the next.
//!
//! # The method
//!
//! GCR solves `A x = b` for any nonsingular A (no symmetry needed) by building pairs
//! `(pⱼ, qⱼ = A pⱼ)` whose images `qⱼ` are orthonormal. The best solution in the span of the
//! `pⱼ` is then explicit,
//!
//! ```text
//! x = Σⱼ (qⱼ·b) pⱼ,     r = b − A x = b − Σⱼ (qⱼ·b) qⱼ,
//! ```
//!
//! and each iteration adds the pair of the current residual (`p = r`, `q = A r`,
//! orthogonalised against the kept `qⱼ` by modified Gram–Schmidt, twice), which minimises
//! the residual over the grown space as GMRES does. Because the pairs do not depend on b, a
//! second right-hand side of the same operator starts from the projection on the space the
//! first one built and adds only what it lacks. That is the case this module serves: the
//! four stages of a W-method step solve with the same `I − γhJ` ([`super::rosenbrock`]),
//! and when J has a few large eigenvalues (the stiff modes) the first stage finds their
//! directions and the later stages need a few more iterations each.
//!
//! The operator is a fallible closure: in the foam's step one application is a Stokes
//! solve on a perturbed geometry (a difference quotient of the flow), which can fail like
//! any solve. Hand-written rather than taken from a crate because the crates at hand
//! (`faer`'s sparse solvers, `faer_gmres`) want a matrix or an infallible linear operator
//! on their own vector type, and none keeps its directions across right-hand sides.

/// What the solver needs of a vector: an inner product and the level-1 operations.
pub trait KrylovVector: Clone {
    /// The Euclidean inner product.
    fn dot(&self, other: &Self) -> f64;
    /// `self += a x`.
    fn axpy(&mut self, a: f64, x: &Self);
    /// `self *= a`.
    fn scale(&mut self, a: f64);
    /// The zero vector of the same shape.
    fn zero_like(&self) -> Self;
}

impl KrylovVector for Vec<f64> {
    fn dot(&self, other: &Self) -> f64 {
        self.iter().zip(other).map(|(a, b)| a * b).sum()
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, o) in self.iter_mut().zip(x) {
            *s += a * o;
        }
    }
    fn scale(&mut self, a: f64) {
        for s in self.iter_mut() {
            *s *= a;
        }
    }
    fn zero_like(&self) -> Self {
        vec![0.0; self.len()]
    }
}

/// The outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GcrOutcome {
    /// `‖b − A x‖ / ‖b‖` reached (0 for b = 0).
    pub residual: f64,
    /// Applications of the operator this solve made.
    pub applications: usize,
}

/// GCR with the pairs `(pⱼ, A pⱼ)` kept across solves (module docs). Keep one per operator:
/// a solve with another operator must start from [`Gcr::default`].
#[derive(Debug, Clone)]
pub struct Gcr<V> {
    p: Vec<V>,
    q: Vec<V>,
}

impl<V> Default for Gcr<V> {
    fn default() -> Self {
        Self {
            p: Vec::new(),
            q: Vec::new(),
        }
    }
}

impl<V: KrylovVector> Gcr<V> {
    /// The number of kept directions.
    pub fn directions(&self) -> usize {
        self.p.len()
    }

    /// Solve `A x = b` to `‖b − A x‖ ≤ tol ‖b‖` with at most `max_new` new applications of
    /// `apply` (A). Returns the best x found and how far it got; the caller decides what a
    /// residual above `tol` means.
    pub fn solve<E>(
        &mut self,
        b: &V,
        tol: f64,
        max_new: usize,
        apply: &mut dyn FnMut(&V) -> Result<V, E>,
    ) -> Result<(V, GcrOutcome), E> {
        let mut x = b.zero_like();
        let norm_b = b.dot(b).sqrt();
        if norm_b == 0.0 {
            return Ok((
                x,
                GcrOutcome {
                    residual: 0.0,
                    applications: 0,
                },
            ));
        }
        let mut r = b.clone();
        for (p, q) in self.p.iter().zip(&self.q) {
            let a = q.dot(&r);
            x.axpy(a, p);
            r.axpy(-a, q);
        }
        let mut applications = 0;
        let mut residual = r.dot(&r).sqrt() / norm_b;
        while residual > tol && applications < max_new {
            let mut p = r.clone();
            let mut q = apply(&p)?;
            applications += 1;
            // Modified Gram–Schmidt, twice (the kept images must stay orthonormal over
            // many solves).
            for _ in 0..2 {
                for (pj, qj) in self.p.iter().zip(&self.q) {
                    let beta = qj.dot(&q);
                    q.axpy(-beta, qj);
                    p.axpy(-beta, pj);
                }
            }
            let norm_q = q.dot(&q).sqrt();
            if !(norm_q > 0.0 && norm_q.is_finite()) {
                break;
            }
            p.scale(1.0 / norm_q);
            q.scale(1.0 / norm_q);
            let a = q.dot(&r);
            x.axpy(a, &p);
            r.axpy(-a, &q);
            self.p.push(p);
            self.q.push(q);
            residual = r.dot(&r).sqrt() / norm_b;
        }
        Ok((x, GcrOutcome { residual, applications }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::linalg::DenseLu;

    /// A nonsymmetric n × n matrix: the identity plus a few large (stiff) directions plus a
    /// small nonsymmetric coupling, the shape of `I − γhJ` with a few stiff modes.
    fn operator(n: usize) -> Vec<f64> {
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = 1.0;
            if i + 1 < n {
                a[i * n + i + 1] = 0.05;
                a[(i + 1) * n + i] = -0.03;
            }
        }
        for (k, lambda) in [300.0, 80.0, 25.0].iter().enumerate() {
            // λ u uᵀ with u smooth and different per mode.
            let u: Vec<f64> = (0..n)
                .map(|i| ((k + 1) as f64 * (i as f64 + 0.5) / n as f64 * 3.0).sin())
                .collect();
            let norm: f64 = u.iter().map(|v| v * v).sum();
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] += lambda * u[i] * u[j] / norm;
                }
            }
        }
        a
    }

    fn mat_vec(a: &[f64], x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n).map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum()).collect()
    }

    /// GCR solves a nonsymmetric system to its tolerance and matches dense LU; a second
    /// right-hand side reuses the directions of the first and needs fewer new ones.
    #[test]
    fn gcr_matches_lu_and_reuses_its_directions() {
        let n = 60;
        let a = operator(n);
        let lu = DenseLu::factor(a.clone(), n).unwrap();
        let mut gcr = Gcr::<Vec<f64>>::default();
        let mut apply = |v: &Vec<f64>| -> Result<Vec<f64>, ()> { Ok(mat_vec(&a, v)) };
        let mut outcomes = Vec::new();
        for s in 0..3 {
            let b: Vec<f64> = (0..n).map(|i| ((i * (s + 2)) as f64 * 0.37).cos()).collect();
            let (x, out) = gcr.solve(&b, 1e-12, 200, &mut apply).unwrap();
            let mut exact = b.clone();
            lu.solve(&mut exact);
            let err = x.iter().zip(&exact).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max);
            let scale = exact.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(out.residual <= 1e-12, "residual {}", out.residual);
            assert!(err <= 1e-10 * scale, "rhs {s}: error {err:e} of {scale:e}");
            outcomes.push(out);
        }
        assert!(
            outcomes[1].applications < outcomes[0].applications && outcomes[2].applications < outcomes[0].applications,
            "no reuse: {outcomes:?}"
        );
        assert_eq!(gcr.directions(), outcomes.iter().map(|o| o.applications).sum::<usize>());
    }

    /// The budget of applications is kept, and a residual above the tolerance is reported.
    #[test]
    fn gcr_reports_what_it_reached_within_its_budget() {
        let n = 60;
        let a = operator(n);
        let mut gcr = Gcr::<Vec<f64>>::default();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let count = std::cell::Cell::new(0);
        let mut apply = |v: &Vec<f64>| -> Result<Vec<f64>, ()> {
            count.set(count.get() + 1);
            Ok(mat_vec(&a, v))
        };
        let (_, out) = gcr.solve(&b, 1e-14, 3, &mut apply).unwrap();
        assert_eq!(out.applications, 3);
        assert!(out.residual > 1e-14 && out.residual < 1.0, "{out:?}");
        assert_eq!(count.get(), 3);
        let zero = vec![0.0; n];
        let (x, out) = gcr.solve(&zero, 1e-12, 10, &mut apply).unwrap();
        assert_eq!(
            out,
            GcrOutcome {
                residual: 0.0,
                applications: 0
            }
        );
        assert!(x.iter().all(|v| *v == 0.0));
    }
}
