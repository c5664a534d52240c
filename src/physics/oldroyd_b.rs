//! The Oldroyd-B constitutive law in dimensionless form (eqs 11–13).
//!
//! The extra stress is `σ = 2(1 − β) E + β (A − I)` (eq 12, and eq 29 corrected,
//! docs/model.md §3.2), and the configuration tensor obeys, with time scaled by τ,
//!
//! ```text
//! A∇ = −(A − I),    A∇ = DA/Dt − L A − A Lᵀ,    L_ij = ∂u_i/∂x_j       (13), (6)
//! ```
//!
//! The rate itself in 2-D is [`rate_sym2`]. Four update forms are provided; the first,
//! second and fourth are exact statements of (13):
//!
//! * [`principal_log_rate`]: the rate of `ln A_ii` along a material point whose
//!   principal axes are fixed (radial flows: the 1-D models). Integrating the
//!   logarithm keeps every eigenvalue of A positive whatever the time step or
//!   error of the integrator.
//! * [`advance_sym2`]: the exact update over a step with a constant velocity gradient,
//!   `A ← e^{−Δt} F A Fᵀ + ∫₀^Δt e^{−s} F_s F_sᵀ ds`, `F_s = exp(sL)`, in 2-D, in closed
//!   form (a handful of exponentials, no allocation): the update of the 2-D model. It is
//!   symmetric positive definite for any Δt. The derivation and how each regime (rotation,
//!   shear, strong extension, long and short steps) is evaluated without cancellation are
//!   in [`flow2d`] and docs/hex.md ("The exact update of A in 2-D").
//! * [`advance_deformed`]: the update over a step whose deformation gradient is known
//!   (and the velocity gradient at its start): third order, SPD for any step with an
//!   uninverted deformation; the update of the 2-D model's linearly implicit step
//!   ([`deformed`]).
//! * [`advance`]: the same update in any dimension through the exponential of a bordered
//!   matrix (scaling and squaring). It is the test oracle of [`advance_sym2`] and the
//!   form for 3-D; 2-D code uses [`advance_sym2`], about 50 times cheaper.

use crate::geom::sym2::Sym2;

pub mod deformed;
pub mod flow2d;

pub use deformed::advance_deformed;
pub use flow2d::{advance_sym2, convect_sym2};

/// The right-hand side of (13) for a 2-D configuration tensor (packed `[xx, xy, yy]`) in
/// the velocity gradient `l` (`l[i][j] = ∂u_i/∂x_j`): `L A + A Lᵀ − (A − I)`.
pub fn rate_sym2(a: &Sym2, l: &[[f64; 2]; 2]) -> Sym2 {
    let (xx, xy, yy) = (a[0], a[1], a[2]);
    [
        2.0 * (l[0][0] * xx + l[0][1] * xy) - (xx - 1.0),
        l[0][0] * xy + l[0][1] * yy + xx * l[1][0] + xy * l[1][1] - xy,
        2.0 * (l[1][0] * xy + l[1][1] * yy) - (yy - 1.0),
    ]
}

/// Rate of `ln A_ii` for a principal component under a stretch rate `l = L_ii`:
/// `d(ln A)/dt = 2 l − (1 − 1/A)` (eq 13 divided by A).
#[inline]
pub fn principal_log_rate(ln_a: f64, l: f64) -> f64 {
    2.0 * l - 1.0 + (-ln_a).exp()
}

/// Derivative of [`principal_log_rate`] with respect to `ln A`.
#[inline]
pub fn principal_log_rate_derivative(ln_a: f64) -> f64 {
    -(-ln_a).exp()
}

/// Exact principal component after a time `dt` at constant stretch rate `l`:
/// `A(dt) = e^{(2l−1)dt} A0 + (1 − e^{(2l−1)dt})/(1 − 2l)`.
pub fn advance_principal(a0: f64, l: f64, dt: f64) -> f64 {
    let k = 2.0 * l - 1.0;
    let e = (k * dt).exp();
    // (e − 1)/k, computed stably for small |k dt|.
    let phi = if (k * dt).abs() < 1e-8 {
        dt * (1.0 + 0.5 * k * dt)
    } else {
        (e - 1.0) / k
    };
    e * a0 + phi
}

/// Number of independent components of a symmetric `d × d` tensor.
const fn sym_len(d: usize) -> usize {
    d * (d + 1) / 2
}

/// Index pairs of the packed symmetric storage (row-major upper triangle).
fn sym_pairs(d: usize) -> Vec<(usize, usize)> {
    let mut p = Vec::with_capacity(sym_len(d));
    for i in 0..d {
        for j in i..d {
            p.push((i, j));
        }
    }
    p
}

/// Exact Oldroyd-B update over `dt` for a constant velocity gradient `l`
/// (`l[i][j] = ∂u_i/∂x_j`, `d` = 2 or 3), acting on the symmetric tensor `a`
/// (full `d × d`, row-major). The linear system `ȧ = K a + vec(I)` of the packed
/// components is solved exactly through the exponential of the bordered matrix
/// `[[K, vec I], [0, 0]]`, so the result is the exact flow of (13). It allocates and
/// costs a dense matrix exponential: in 2-D use [`advance_sym2`] (this is its oracle).
pub fn advance<const D: usize>(a: &[[f64; D]; D], l: &[[f64; D]; D], dt: f64) -> [[f64; D]; D] {
    let pairs = sym_pairs(D);
    let m = pairs.len();
    let n = m + 1;
    let idx = |i: usize, j: usize| pairs.iter().position(|&(p, q)| (p, q) == (i.min(j), i.max(j))).unwrap();
    // K: d/dt A_ij = Σ_k L_ik A_kj + A_ik L_jk − A_ij.
    let mut aug = vec![0.0; n * n];
    for (r, &(i, j)) in pairs.iter().enumerate() {
        for k in 0..D {
            aug[r * n + idx(k, j)] += l[i][k] * dt;
            aug[r * n + idx(i, k)] += l[j][k] * dt;
        }
        aug[r * n + r] -= dt;
        if i == j {
            aug[r * n + m] = dt;
        }
    }
    let e = expm(&aug, n);
    let mut out = [[0.0; D]; D];
    for (r, &(i, j)) in pairs.iter().enumerate() {
        let mut v = e[r * n + m];
        for (c, &(p, q)) in pairs.iter().enumerate() {
            v += e[r * n + c] * a[p][q];
        }
        out[i][j] = v;
        out[j][i] = v;
    }
    out
}

/// Matrix exponential of a small dense `n × n` matrix (row-major) by scaling and
/// squaring with a degree-18 Taylor polynomial: accurate to round-off for the
/// bordered constitutive matrices (`n ≤ 7`).
fn expm(a: &[f64], n: usize) -> Vec<f64> {
    let norm = (0..n)
        .map(|i| (0..n).map(|j| a[i * n + j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(s);
    let x: Vec<f64> = a.iter().map(|v| v * scale).collect();
    let mul = |p: &[f64], q: &[f64]| {
        let mut r = vec![0.0; n * n];
        for i in 0..n {
            for k in 0..n {
                let pik = p[i * n + k];
                if pik != 0.0 {
                    for j in 0..n {
                        r[i * n + j] += pik * q[k * n + j];
                    }
                }
            }
        }
        r
    };
    let mut result = vec![0.0; n * n];
    let mut term = vec![0.0; n * n];
    for i in 0..n {
        result[i * n + i] = 1.0;
        term[i * n + i] = 1.0;
    }
    for k in 1..=18 {
        term = mul(&term, &x);
        let inv = 1.0 / k as f64;
        for v in term.iter_mut() {
            *v *= inv;
        }
        for (r, t) in result.iter_mut().zip(&term) {
            *r += t;
        }
    }
    for _ in 0..s {
        result = mul(&result, &result);
    }
    result
}

/// `exp(hL)` of a 2 × 2 matrix by a long Taylor series: the test oracle of the updates
/// from a known deformation (test matrices are small, so 60 terms are exact to round-off).
#[cfg(test)]
pub(crate) fn expm2(l: &[[f64; 2]; 2], h: f64) -> [[f64; 2]; 2] {
    let mut out = [[1.0, 0.0], [0.0, 1.0]];
    let mut term = [[1.0, 0.0], [0.0, 1.0]];
    for n in 1..60 {
        let t = term;
        term = std::array::from_fn(|i| {
            std::array::from_fn(|j| (0..2).map(|k| t[i][k] * l[k][j]).sum::<f64>() * h / n as f64)
        });
        for i in 0..2 {
            for j in 0..2 {
                out[i][j] += term[i][j];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::sym2::min_eigenvalue;

    #[test]
    fn principal_update_solves_the_ode() {
        // d A/dt = 2 l A − (A − 1): the exact update agrees with the rate form.
        for &(a0, l) in &[(1.0, 3.0), (5.0, -2.0), (0.2, 0.5), (2.0, 0.0)] {
            let h = 1e-6;
            let numeric = (advance_principal(a0, l, h) - a0) / h;
            let rate = a0 * principal_log_rate(f64::ln(a0), l);
            assert!((numeric - rate).abs() < 1e-4 * (1.0 + rate.abs()), "{a0} {l}");
            // Semigroup property: two half steps equal one step.
            let one = advance_principal(a0, l, 0.8);
            let two = advance_principal(advance_principal(a0, l, 0.4), l, 0.4);
            assert!((one - two).abs() < 1e-12 * one.abs().max(1.0));
        }
    }

    #[test]
    fn tensor_update_matches_principal_for_diagonal_flow() {
        let a = [[1.3, 0.0], [0.0, 0.7]];
        let l = [[0.9, 0.0], [0.0, -0.9]];
        let out = advance(&a, &l, 1.7);
        assert!((out[0][0] - advance_principal(1.3, 0.9, 1.7)).abs() < 1e-12 * out[0][0]);
        assert!((out[1][1] - advance_principal(0.7, -0.9, 1.7)).abs() < 1e-12);
        assert_eq!(out[0][1], 0.0);
    }

    #[test]
    fn tensor_update_simple_shear_steady_state() {
        // Steady simple shear u = (γ̇ y, 0): A_xy = γ̇, A_xx = 1 + 2γ̇², A_yy = 1.
        let g = 1.5;
        let l = [[0.0, g], [0.0, 0.0]];
        let a = advance(&[[1.0, 0.0], [0.0, 1.0]], &l, 60.0);
        assert!((a[0][1] - g).abs() < 1e-10);
        assert!((a[0][0] - (1.0 + 2.0 * g * g)).abs() < 1e-9);
        assert!((a[1][1] - 1.0).abs() < 1e-12);
        // Transient: compare with many small exact steps (semigroup) and RK4.
        let mut rk = [[1.0, 0.0], [0.0, 1.0]];
        let f = |a: &[[f64; 2]; 2]| {
            let mut r = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    let mut v = -(a[i][j] - if i == j { 1.0 } else { 0.0 });
                    for k in 0..2 {
                        v += l[i][k] * a[k][j] + a[i][k] * l[j][k];
                    }
                    r[i][j] = v;
                }
            }
            r
        };
        let h = 1e-3;
        for _ in 0..2000 {
            let add = |a: &[[f64; 2]; 2], k: &[[f64; 2]; 2], s: f64| {
                let mut r = *a;
                for i in 0..2 {
                    for j in 0..2 {
                        r[i][j] += s * k[i][j];
                    }
                }
                r
            };
            let k1 = f(&rk);
            let k2 = f(&add(&rk, &k1, h / 2.0));
            let k3 = f(&add(&rk, &k2, h / 2.0));
            let k4 = f(&add(&rk, &k3, h));
            for i in 0..2 {
                for j in 0..2 {
                    rk[i][j] += h / 6.0 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j]);
                }
            }
        }
        let ex = advance(&[[1.0, 0.0], [0.0, 1.0]], &l, 2.0);
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    (ex[i][j] - rk[i][j]).abs() < 1e-10,
                    "{i}{j}: {} vs {}",
                    ex[i][j],
                    rk[i][j]
                );
            }
        }
    }

    #[test]
    fn tensor_update_stays_positive_definite_for_huge_steps() {
        // Strong extension plus rotation over a long step: A remains SPD.
        let l = [[1.5, 1.0], [-0.5, -1.5]];
        let mut a = [[1.0, 0.0], [0.0, 1.0]];
        for _ in 0..5 {
            a = advance(&a, &l, 1.0);
            assert!(min_eigenvalue(&[a[0][0], a[0][1], a[1][1]]) > 0.0, "{a:?}");
            assert!((a[0][1] - a[1][0]).abs() <= 1e-12 * a[0][0].abs());
        }
        // 3-D: uniaxial extension along x, check against the principal closed form.
        let l3 = [[1.0, 0.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, -0.5]];
        let i3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let a3 = advance(&i3, &l3, 3.0);
        assert!((a3[0][0] - advance_principal(1.0, 1.0, 3.0)).abs() < 1e-10 * a3[0][0]);
        assert!((a3[2][2] - advance_principal(1.0, -0.5, 3.0)).abs() < 1e-13);
    }
}
