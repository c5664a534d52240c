//! The Oldroyd-B update of a 2-D configuration tensor over a step whose deformation is
//! known: SPD for any step, third order, and consistent with the motion of the mesh.
//!
//! A linearly implicit time step (docs/hex.md, "The bubbles' pressure–volume coupling")
//! does not produce velocity gradients at known times, so the exact constant-gradient
//! flows of [`super::advance_sym2`] have nothing to be applied to. What it does produce is
//! the motion of every material point over the step, third-order accurate, and with it
//! the deformation gradient `F = ∂xⁿ⁺¹/∂xⁿ`; and the velocity gradient `L₀` at the start of
//! the step, from the step's first Stokes solve.
//!
//! **The exact solution in the frame of the start.** Write `A = F(s) B(s) F(s)ᵀ` with
//! `F(s)` the deformation from the start to time `s` of the step. Eq (13),
//! `Ȧ = L A + A Lᵀ − (A − I)`, becomes `Ḃ = C(s) − B` with `C = F⁻¹F⁻ᵀ` (the inverse of the
//! right Cauchy–Green tensor), so
//!
//! ```text
//! A(h) = F [ e^{−h} Aⁿ + ∫₀^h e^{−(h−s)} C(s) ds ] Fᵀ,      F = F(h).
//! ```
//!
//! **The approximation.** `C(s)` is SPD, `C(0) = I`, `C'(0) = −(L₀ + L₀ᵀ)`, and `C(h)` is
//! known from F. Its logarithm is interpolated by the quadratic with that value and slope
//! at 0 and that value at h (Hermite),
//!
//! ```text
//! log C(s) ≈ s D + (s/h)² (log C(h) − h D),      D = −(L₀ + L₀ᵀ),
//! ```
//!
//! an O(h³) error uniformly on the step, so the integral (its part `(1 − e^{−h}) I`
//! exactly, the rest, `∫ e^{−(h−s)} (C − I) ds`, by three-point Gauss–Legendre quadrature,
//! accurate far beyond that order) and A(h) are in error by O(h⁴)
//! per step: third order, as the motion that gives F. Each quadrature value is the
//! exponential of a symmetric tensor, SPD; the weights are positive; and the congruence
//! by an invertible F keeps SPD. So the update is SPD for every step length whenever
//! `det F > 0`, which an uninverted mesh guarantees.
//!
//! For a constant gradient in a homogeneous flow the update is not exact (log C is not
//! quadratic in s unless L is normal); the tests check its order against
//! [`super::advance_sym2`].

use crate::geom::sym2::{self, Sym2};

/// Gauss–Legendre nodes on [0, 1] and weights (three points).
const GAUSS3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_31, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

/// The update (module docs) of `a` over a step `h > 0` with deformation gradient `f`
/// (`f[i][j] = ∂xⁿ⁺¹_i/∂xⁿ_j`) and start-of-step velocity gradient `l0`
/// (`l0[i][j] = ∂u_i/∂x_j`). `None` when `det f ≤ 0` (an inverted element) or the result
/// is not finite.
pub fn advance_deformed(a: &Sym2, f: &[[f64; 2]; 2], l0: &[[f64; 2]; 2], h: f64) -> Option<Sym2> {
    if h == 0.0 {
        return Some(*a);
    }
    let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    // C(h) = F⁻¹F⁻ᵀ = (adj F)(adj F)ᵀ / det².
    let adj = [[f[1][1] / det, -f[0][1] / det], [-f[1][0] / det, f[0][0] / det]];
    let c_h = sym2::congruence(&adj, &sym2::IDENTITY);
    let log_c = sym2::log_spd(&c_h)?;
    let d = [-2.0 * l0[0][0], -(l0[0][1] + l0[1][0]), -2.0 * l0[1][1]];
    let e: Sym2 = std::array::from_fn(|k| log_c[k] - h * d[k]);
    let decay = (-h).exp();
    // ∫ e^{−(h−s)} C ds = (1 − e^{−h}) I + ∫ e^{−(h−s)} (C − I) ds: the first part exactly
    // (so that rest relaxes exactly), the small second part by quadrature.
    let relax = -(-h).exp_m1();
    let mut b: Sym2 = [decay * a[0] + relax, decay * a[1], decay * a[2] + relax];
    for (x, w) in GAUSS3 {
        let s = x * h;
        let c = sym2::exp(&std::array::from_fn(|k| s * d[k] + x * x * e[k]));
        let weight = h * w * (-(h - s)).exp();
        b[0] += weight * (c[0] - 1.0);
        b[1] += weight * c[1];
        b[2] += weight * (c[2] - 1.0);
    }
    let out = sym2::congruence(f, &b);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::oldroyd_b::advance_sym2;
    use crate::physics::oldroyd_b::expm2 as expm;

    fn diff(a: &Sym2, b: &Sym2) -> f64 {
        (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn third_order_against_the_exact_constant_gradient_flow() {
        // Non-normal gradients (shear plus extension plus rotation), an anisotropic A.
        let a = [2.0, 0.7, 0.9];
        for l in [
            [[0.4, 1.3], [-0.2, -0.4]],
            [[1.5, 0.0], [0.0, -1.5]],
            [[0.0, 2.0], [0.0, 0.0]],
        ] {
            let err = |h: f64| {
                diff(
                    &advance_deformed(&a, &expm(&l, h), &l, h).unwrap(),
                    &advance_sym2(&a, &l, h),
                )
            };
            let (e1, e2, e3) = (err(0.1), err(0.05), err(0.025));
            let (p1, p2) = ((e1 / e2).log2(), (e2 / e3).log2());
            // Local error O(h⁴): third order over a fixed interval.
            assert!(
                p1 > 3.7 && p2 > 3.8,
                "{l:?}: errors {e1:e} {e2:e} {e3:e}, orders {p1} {p2}"
            );
        }
        // A normal (symmetric) gradient: log C is linear in s and the update is exact
        // up to the quadrature of the relaxation integral.
        let l = [[0.8, 0.3], [0.3, -0.2]];
        let h = 0.7;
        let e = diff(
            &advance_deformed(&a, &expm(&l, h), &l, h).unwrap(),
            &advance_sym2(&a, &l, h),
        );
        assert!(e < 1e-6, "{e:e}");
    }

    #[test]
    fn positive_definite_for_huge_steps_and_refused_for_inverted_maps() {
        let a = [1.0, 0.0, 1.0];
        // A strong extension over a long step, with a start gradient that disagrees.
        // (The eigenvalues spread over 1e11: still resolved in f64.)
        let f = [[1e3, 3.0], [0.0, 1e-3]];
        let out = advance_deformed(&a, &f, &[[-1.0, 2.0], [1.0, 1.0]], 5.0).unwrap();
        assert!(sym2::min_eigenvalue(&out) > 0.0, "{out:?}");
        assert!(advance_deformed(&a, &[[1.0, 0.0], [0.0, -1.0]], &[[0.0; 2]; 2], 0.1).is_none());
        assert_eq!(advance_deformed(&a, &f, &[[0.0; 2]; 2], 0.0), Some(a));
        // At rest A relaxes to I exactly as e^{−h}.
        let rest = advance_deformed(&[3.0, 1.0, 2.0], &[[1.0, 0.0], [0.0, 1.0]], &[[0.0; 2]; 2], 2.0).unwrap();
        let want = [1.0 + 2.0 * (-2f64).exp(), (-2f64).exp(), 1.0 + (-2f64).exp()];
        assert!(diff(&rest, &want) < 1e-15, "{rest:?}");
    }
}
