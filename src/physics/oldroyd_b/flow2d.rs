//! The exact Oldroyd-B update of a 2-D configuration tensor in closed form.
//!
//! With a constant velocity gradient `L` over a step `Δt`, eq (13) is the linear system
//! `Ȧ = L A + A Lᵀ − A + I`, whose exact solution is
//!
//! ```text
//! A(Δt) = e^{−Δt} F A Fᵀ + ∫₀^Δt e^{−s} F_s F_sᵀ ds,      F_s = exp(sL).
//! ```
//!
//! [`advance_sym2`] evaluates it with a few exponentials and no matrix exponential.
//!
//! **The flow map.** Split `L = τ I + N` with `τ = tr L / 2` and `N = [[p, q], [r, −p]]`
//! traceless. Cayley–Hamilton gives `N² = δ I` with `δ = −det N = p² + q r`, so every
//! power series in `sN` collapses to two terms:
//!
//! ```text
//! exp(sL) = e^{τ s} (C(s) I + S(s) N),   C = cosh(s√δ),  S = sinh(s√δ)/√δ
//! ```
//!
//! (`cos` and `sin(s√−δ)/√−δ` when `δ < 0`: rotation-dominated flow; `C = 1, S = s` for
//! `δ = 0`, simple shear). Both are entire functions of `δ s²`; near `δ s² = 0` they are
//! summed as power series, so no branch is needed on the sign of δ. The first term is then
//! `G A Gᵀ` with `G = e^{−Δt/2} F = e^{a}(C I + S N)`, `a = (τ − ½)Δt`.
//!
//! **The integral.** With `κ = tr L − 1`,
//! `e^{−s} F_s F_sᵀ = e^{κ s} (C² I + C S (N + Nᵀ) + S² N Nᵀ)`, and
//! `C² = 1 + (cosh 2s√δ − 1)/2`, `C S = sinh(2s√δ)/(2√δ)`, `S² = (cosh 2s√δ − 1)/(2δ)`.
//! Put `s = uΔt`, `z₀ = κΔt`, `h = 2√δ Δt`, `z± = z₀ ± h`, `φ(z) = (e^z − 1)/z`. The three
//! integrals are
//!
//! ```text
//! J_CC = ∫ e^{κs} C² ds = Δt (φ(z₀) + h² D₂/2),   J_CS = Δt² D₁,   J_SS = 2 Δt³ D₂,
//! D₁ = ∫₀¹ e^{z₀u} sinh(hu)/h du       = φ[z₋, z₊]      = (φ(z₊) − φ(z₋))/(2h),
//! D₂ = ∫₀¹ e^{z₀u} (cosh(hu) − 1)/h² du = φ[z₋, z₀, z₊] = (φ(z₊) − 2φ(z₀) + φ(z₋))/(2h²),
//! ```
//!
//! the first and second divided differences of φ, entire in `(z₀, h²)` and real for either
//! sign of `h² = 4δΔt²`. The update is
//!
//! ```text
//! J_xx = J_CC + 2p J_CS + (p² + q²) J_SS,   J_yy = J_CC − 2p J_CS + (p² + r²) J_SS,
//! J_xy = (q + r) J_CS + p (r − q) J_SS,     A(Δt) = G A Gᵀ + J,
//! ```
//!
//! stored as (xx, xy, yy) only, so the result is symmetric by construction.
//!
//! **Evaluating D₁ and D₂ without cancellation.** The difference quotients above cancel
//! when `h` is small, and also when `z₀ → −∞` (φ(z) ≈ −1/z varies slowly). So:
//!
//! * `|z₀| + |h| ≤ 3/2`: Taylor series. `φ(z) = Σ zⁿ/(n+1)!`, and the divided differences
//!   of `zⁿ` over `(z₋, z₊)` and `(z₋, z₀, z₊)` are the complete symmetric polynomials
//!   `Pₙ = h_{n−1}(z₋, z₊)`, `Qₙ = h_{n−2}(z₋, z₀, z₊)`, with the real recurrences
//!   `Pₙ₊₁ = 2z₀ Pₙ − (z₀² − h²) Pₙ₋₁` and `Qₙ = z₀ Qₙ₋₁ + Pₙ₋₁`: `D₁ = Σ Pₙ/(n+1)!`,
//!   `D₂ = Σ Qₙ/(n+1)!`, at most 23 terms, all three in one loop.
//! * otherwise the exact rational forms, in which the divided differences of the `−1/z`
//!   part of φ are done by hand:
//!   `D₁ = (1 + e^{z₀}(z₀ sinhc h − cosh h)) / (z₀² − h²)`,
//!   `D₂ = (e^{z₀}(z₀² sinhc²(h/2) − 2z₀ sinhc h + 2) − 2) / (2z₀(z₀² − h²))`
//!   (sinhc x = sinh x / x; `sinc` and `cos` of `|h|` when `δ < 0`; for real `h > 1` the
//!   `e^{z₀}cosh h` products are written with `e^{z±}` so that nothing overflows when
//!   `z₀ ≪ 0 ≪ h`). Their singularities at `z₀² = h²` and `z₀ = 0` are removable; near
//!   them (`|z±| < 1/2`, or `|z₀| < 1` for D₂) the plain quotients of φ are used, which
//!   there lose at most two digits because `h` is then not small.
//!
//! **Strong extension.** For `δ > 0` the basis `(C, S)` is nearly collinear once
//! `e^{2√δ s}` dominates: `C − S p = e^{−√δ s}` in planar extension is then computed as a
//! difference of two large numbers, and the small principal component of A would be
//! lost. Whenever `φ(z₊)/φ(z₋) ≥ 4` (the ratio by which the stretching direction outgrows
//! the compressing one over the step) the eigenprojections of N are used instead:
//! `N = √δ (P₊ − P₋)`, `exp(sN) = e^{√δ s} P₊ + e^{−√δ s} P₋`, `P± = (I ± N/√δ)/2`, so
//!
//! ```text
//! J = Δt [φ(z₊) P₊P₊ᵀ + φ(z₀) (P₊P₋ᵀ + P₋P₊ᵀ) + φ(z₋) P₋P₋ᵀ],
//! ```
//!
//! with the diagonal entries of P± formed as `(√δ + |p|)/(2√δ)` and
//! `q r / (2√δ (√δ + |p|))`, so that an axis-aligned extension gives `P₊ = diag(1, 0)`
//! exactly. Likewise the diagonal entry of `G` that is a difference (`C − S|p|`) is taken
//! from `det(C I + S N) = 1` as `(1 + q r S²)/(C + S|p|)` for `|√δ| Δt ≤ 1/2`, and from the
//! projections above beyond (directly for a rotation, δ < 0, where nothing grows). So the
//! entries that can be tiny against the others, the compressed diagonal ones, are sums of
//! terms of one sign whenever `q r ≥ 0` (every axis-aligned extension), and at the switch
//! both forms lose at most a factor of about four to cancellation.
//!
//! **Overflow.** `φ(z₊)` and `e^{a}` grow without bound in strong extension over long
//! steps. No `∞ − ∞` is ever formed from finite input: if the exact result is not
//! representable every component is returned as `+∞` (the caller tests `is_finite`).
//!
//! **Accuracy.** Against 60-digit arithmetic on the 6,000 flows of the tests (every regime
//! above, |L|Δt up to 30): within 8e-15 of `1 + |A|`, diagonal entries within 9e-15 of
//! themselves. The tests compare with the bordered 4 × 4 exponential of [`super::advance`]
//! (agreement 3.2e-13 of `1 + |A|`, the oracle's own error on strongly non-normal L), check
//! the semigroup property (2.6e-15), the divided differences against quadrature of their
//! integrals (2e-15), and planar extension and simple shear against their closed forms.

use crate::geom::sym2::{Sym2, congruence};

/// Below this `|z₀| + |h|` the divided differences are summed as Taylor series.
const SERIES_RADIUS: f64 = 1.5;

/// The ratio `φ(z₊)/φ(z₋)` above which the eigenprojections of N are used (δ > 0).
const PROJECTION_RATIO: f64 = 4.0;

/// Exact Oldroyd-B update of a 2-D configuration tensor `a` (packed `[xx, xy, yy]`) over a
/// step `dt ≥ 0` with the constant velocity gradient `l` (`l[i][j] = ∂u_i/∂x_j`): the
/// closed form of [`super::advance`]`::<2>` (module doc). The exact result is symmetric
/// positive definite whenever `a` is, and so is the computed one unless its condition
/// number is beyond what f64 entries in this frame resolve (~1e16); `[+∞; 3]` when the
/// exact result overflows.
pub fn advance_sym2(a: &Sym2, l: &[[f64; 2]; 2], dt: f64) -> Sym2 {
    let tau = 0.5 * (l[0][0] + l[1][1]);
    let p = 0.5 * (l[0][0] - l[1][1]);
    let (q, r) = (l[0][1], l[1][0]);
    let delta = p * p + q * r;
    let g = flow_matrix(tau, p, q, r, delta, dt);
    let j = integral(p, q, r, delta, dt, (2.0 * tau - 1.0) * dt);
    let m = congruence(&g, a);
    let out = [m[0] + j[0], m[1] + j[1], m[2] + j[2]];
    if out.iter().all(|v| v.is_finite()) {
        return out;
    }
    let input_finite = a.iter().chain(l.iter().flatten()).all(|v| v.is_finite()) && dt.is_finite();
    if input_finite { [f64::INFINITY; 3] } else { out }
}

/// The upper-convected part of the update alone: `F A Fᵀ` with `F = exp(Δt L)`, the exact
/// flow of `Ȧ = L A + A Lᵀ` for a constant `L` (no relaxation). Congruence keeps `A`
/// symmetric positive definite for any `dt`; the flow map is the one of [`advance_sym2`].
/// The nonlinear constitutive models compose it with their relaxation
/// ([`crate::physics::constitutive::update`]).
pub fn convect_sym2(a: &Sym2, l: &[[f64; 2]; 2], dt: f64) -> Sym2 {
    let tau = 0.5 * (l[0][0] + l[1][1]);
    let p = 0.5 * (l[0][0] - l[1][1]);
    let (q, r) = (l[0][1], l[1][0]);
    let delta = p * p + q * r;
    // `flow_matrix` returns e^{−Δt/2} exp(Δt L); shifting τ by ½ removes the factor.
    let f = flow_matrix(tau + 0.5, p, q, r, delta, dt);
    congruence(&f, a)
}

/// `G = e^{−Δt/2} exp(Δt L) = e^{a} (C I + S N)` at `s = Δt`.
fn flow_matrix(tau: f64, p: f64, q: f64, r: f64, delta: f64, dt: f64) -> [[f64; 2]; 2] {
    let a = (tau - 0.5) * dt;
    let w = delta * dt * dt; // (√δ Δt)², either sign
    // e^a S, and the diagonal entries e^a (C + S|p|) and e^a (C − S|p|).
    let (gs, big, small) = if w.abs() <= 0.25 {
        let (c, sc) = cosh_sinhc(w);
        let s = dt * sc;
        let ea = a.exp();
        let big = c + s * p.abs(); // C ≥ 0.87 and S ≥ 0 here
        (ea * s, ea * big, ea * ((1.0 + q * r * s * s) / big))
    } else if w > 0.0 {
        let mu = delta.sqrt();
        let x = mu * dt;
        let (ep, em) = ((a + x).exp(), (a - x).exp());
        let gc = 0.5 * (ep + em);
        let gs = -ep * (-2.0 * x).exp_m1() / (2.0 * mu);
        let m = mu + p.abs();
        (
            gs,
            gc + p.abs() * gs,
            ep * (q * r / (2.0 * mu * m)) + em * (m / (2.0 * mu)),
        )
    } else {
        let nu = (-delta).sqrt();
        let (sn, cs) = (nu * dt).sin_cos();
        let ea = a.exp();
        let (gc, gs) = (ea * cs, ea * sn / nu);
        (gs, gc + p.abs() * gs, gc - p.abs() * gs)
    };
    let (xx, yy) = if p >= 0.0 { (big, small) } else { (small, big) };
    [[xx, gs * q], [gs * r, yy]]
}

/// `J = ∫₀^Δt e^{κs} E_s E_sᵀ ds`, `E_s = exp(sN)`, `z₀ = κΔt`, packed.
fn integral(p: f64, q: f64, r: f64, delta: f64, dt: f64, z0: f64) -> Sym2 {
    let y = 4.0 * delta * dt * dt; // h²
    if y > 0.0 && z0.abs() + y.sqrt() > SERIES_RADIUS {
        let h = y.sqrt();
        let (fp, fm) = (phi(z0 + h), phi(z0 - h));
        // φ(z₊) ≥ φ(z₋) > 0, and φ(z₊) = +∞ passes.
        if fp >= PROJECTION_RATIO * fm {
            return projections(p, q, r, delta.sqrt(), dt, [fp, phi(z0), fm]);
        }
    }
    let (phi0, d1, d2) = divided_differences(z0, y);
    let jcc = dt * (phi0 + 0.5 * y * d2);
    let jcs = dt * dt * d1;
    let jss = 2.0 * dt * dt * dt * d2;
    [
        jcc + 2.0 * p * jcs + (p * p + q * q) * jss,
        (q + r) * jcs + p * (r - q) * jss,
        jcc - 2.0 * p * jcs + (p * p + r * r) * jss,
    ]
}

/// `(φ(z₀), D₁, D₂)` at `z₀` and `h² = y` (either sign): module doc.
fn divided_differences(z0: f64, y: f64) -> (f64, f64, f64) {
    let hh = y.abs().sqrt(); // |h|
    if z0.abs() + hh <= SERIES_RADIUS {
        return series(z0, y);
    }
    let f0 = phi(z0);
    if y >= 0.0 {
        let (zp, zm) = (z0 + hh, z0 - hh);
        let near_pole = zp.abs().min(zm.abs()) < 0.5;
        let d1 = if near_pole {
            (phi(zp) - phi(zm)) / (2.0 * hh)
        } else if hh <= 1.0 {
            let (ch, sh) = cosh_sinhc(y);
            (1.0 + z0.exp() * (z0 * sh - ch)) / (zp * zm)
        } else {
            (1.0 + (zm * zp.exp() - zp * zm.exp()) / (2.0 * hh)) / (zp * zm)
        };
        let d2 = if near_pole || z0.abs() < 1.0 {
            (phi(zp) - 2.0 * f0 + phi(zm)) / (2.0 * y)
        } else if hh <= 1.0 {
            let (_, sh) = cosh_sinhc(y);
            let (_, sh2) = cosh_sinhc(0.25 * y);
            (z0.exp() * (z0 * z0 * sh2 * sh2 - 2.0 * z0 * sh + 2.0) - 2.0) / (2.0 * z0 * zp * zm)
        } else {
            let e = (z0 * zm * zp.exp() + z0 * zp * zm.exp() - 2.0 * zp * zm * z0.exp()) / y;
            (e - 2.0) / (2.0 * z0 * zp * zm)
        };
        return (f0, d1, d2);
    }
    // δ < 0: h = i|h|, z± complex conjugates, z₀² − h² = z₀² + |h|² ≥ 9/8 here.
    let (ch, sh, sh2) = if hh <= 1.0 {
        let (ch, sh) = cosh_sinhc(y);
        (ch, sh, cosh_sinhc(0.25 * y).1)
    } else {
        let (s, c) = hh.sin_cos();
        (c, s / hh, (0.5 * hh).sin() / (0.5 * hh))
    };
    let ez = z0.exp();
    let den = z0 * z0 - y;
    let d1 = (1.0 + ez * (z0 * sh - ch)) / den;
    let d2 = if z0.abs() < 1.0 {
        // (φ(z₀) − Re φ(z₀ + i|h|)) / |h|²
        let re = (z0 * (ez * ch - 1.0) - ez * sh * y) / den;
        (f0 - re) / (-y)
    } else {
        (ez * (z0 * z0 * sh2 * sh2 - 2.0 * z0 * sh + 2.0) - 2.0) / (2.0 * z0 * den)
    };
    (f0, d1, d2)
}

/// `J` from the eigenprojections of `N` (δ = μ² > 0), given `φ(z₊), φ(z₀), φ(z₋)`.
fn projections(p: f64, q: f64, r: f64, mu: f64, dt: f64, f: [f64; 3]) -> Sym2 {
    let [fp, f0, fm] = f.map(|v| dt * v);
    // P₊ = [[β, q̂], [r̂, α]], P₋ = [[α, −q̂], [−r̂, β]], α + β = 1, αβ = q̂ r̂.
    let m = mu + p.abs();
    let (big, small) = (m / (2.0 * mu), q * r / (2.0 * mu * m));
    let (beta, alpha) = if p >= 0.0 { (big, small) } else { (small, big) };
    let (qh, rh) = (q / (2.0 * mu), r / (2.0 * mu));
    [
        fp * (beta * beta + qh * qh) + 2.0 * f0 * qh * (rh - qh) + fm * (alpha * alpha + qh * qh),
        fp * (beta * rh + alpha * qh) + f0 * (p / mu) * (qh - rh) - fm * (alpha * rh + beta * qh),
        fp * (alpha * alpha + rh * rh) + 2.0 * f0 * rh * (qh - rh) + fm * (beta * beta + rh * rh),
    ]
}

/// `φ(z) = (e^z − 1)/z`, accurate to a few ulps for every real z (`+∞` beyond ~716).
fn phi(z: f64) -> f64 {
    if z == 0.0 {
        1.0
    } else if z > 700.0 {
        (z - z.ln()).exp() // e^z/z; the −1/z is below an ulp
    } else {
        z.exp_m1() / z
    }
}

/// `(cosh √w, sinh √w / √w)` for `|w| ≤ 1` (`cos` and `sinc` of `√−w` for `w < 0`), by
/// their Taylor series in w (truncation below 2e-19).
fn cosh_sinhc(w: f64) -> (f64, f64) {
    // 1/(2k)! and 1/(2k+1)!, k = 0..=10.
    const C: [f64; 11] = [
        1.0,
        1.0 / 2.0,
        1.0 / 24.0,
        1.0 / 720.0,
        1.0 / 40320.0,
        1.0 / 3628800.0,
        1.0 / 479001600.0,
        1.0 / 87178291200.0,
        1.0 / 20922789888000.0,
        1.0 / 6402373705728000.0,
        1.0 / 2432902008176640000.0,
    ];
    const S: [f64; 11] = [
        1.0,
        1.0 / 6.0,
        1.0 / 120.0,
        1.0 / 5040.0,
        1.0 / 362880.0,
        1.0 / 39916800.0,
        1.0 / 6227020800.0,
        1.0 / 1307674368000.0,
        1.0 / 355687428096000.0,
        1.0 / 121645100408832000.0,
        1.0 / 51090942171709440000.0,
    ];
    // Estrin's scheme: a dependency chain of depth 4 instead of 10.
    let w2 = w * w;
    let w4 = w2 * w2;
    let est = |k: &[f64; 11]| {
        let lo = (k[0] + k[1] * w) + w2 * (k[2] + k[3] * w);
        let mid = (k[4] + k[5] * w) + w2 * (k[6] + k[7] * w);
        let hi = (k[8] + k[9] * w) + w2 * k[10];
        lo + w4 * (mid + w4 * hi)
    };
    (est(&C), est(&S))
}

/// `1/k!`, k = 0..=40 (each within 20 ulps; the terms that use the inexact ones are tiny).
const INV_FACTORIAL: [f64; 41] = {
    let mut t = [1.0; 41];
    let mut k = 1;
    while k < 41 {
        t[k] = t[k - 1] / k as f64;
        k += 1;
    }
    t
};

/// `(φ(z₀), D₁, D₂)` by their Taylor series (`|z₀| + |h| ≤ 3/2`, `y = h²`): module doc.
fn series(z0: f64, y: f64) -> (f64, f64, f64) {
    let rho = z0.abs() + y.abs().sqrt();
    let (sum, prod) = (2.0 * z0, z0 * z0 - y); // z₊ + z₋, z₊ z₋
    let mut zn = 1.0; // z₀ⁿ
    let (mut p_prev, mut p) = (0.0, 1.0); // P₀, P₁
    let mut qn = 0.0; // Q₁
    let (mut phi0, mut d1, mut d2) = (1.0, 0.0, 0.0);
    // |z₀ⁿ| ≤ ρⁿ, |Pₙ| ≤ n ρⁿ⁻¹, |Qₙ| ≤ n² ρⁿ⁻²/2, the last the largest for ρ ≤ 3/2, and
    // φ, D₁, D₂ > 0.05 here: stop once the next Q term is bounded by 1e-18 (the tail is at
    // most twice that).
    let mut rpow = 1.0; // ρⁿ⁻¹
    for n in 1..39 {
        let f = INV_FACTORIAL[n + 1];
        zn *= z0;
        qn = z0 * qn + p_prev;
        phi0 += zn * f;
        d1 += p * f;
        d2 += qn * f;
        (p_prev, p) = (p, sum * p - prod * p_prev);
        let m = (n + 1) as f64;
        if m * m * rpow * f < 2e-18 * (m + 1.0) {
            break;
        }
        rpow *= rho;
    }
    (phi0, d1, d2)
}

#[cfg(test)]
mod tests {
    use super::super::{advance, advance_principal};
    use super::*;
    use crate::geom::sym2::{IDENTITY, eigenvalues};

    /// `advance::<2>` on the packed tensor.
    fn oracle(a: &Sym2, l: &[[f64; 2]; 2], dt: f64) -> Sym2 {
        let m = advance::<2>(&[[a[0], a[1]], [a[1], a[2]]], l, dt);
        [m[0][0], 0.5 * (m[0][1] + m[1][0]), m[1][1]]
    }

    fn norm(a: &Sym2) -> f64 {
        a[0].abs().max(a[1].abs()).max(a[2].abs())
    }

    /// A deterministic generator (SplitMix64).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn sym(&mut self, s: f64) -> f64 {
            s * (2.0 * self.next() - 1.0)
        }
        /// An SPD tensor with eigenvalues in [1e-3, 1e3] at a random angle.
        fn spd(&mut self) -> Sym2 {
            let l1 = 10f64.powf(self.sym(3.0));
            let l2 = 10f64.powf(self.sym(3.0));
            let (s, c) = (self.sym(std::f64::consts::PI)).sin_cos();
            [c * c * l1 + s * s * l2, c * s * (l1 - l2), s * s * l1 + c * c * l2]
        }
    }

    #[test]
    fn the_divided_differences_match_their_integrals_in_every_regime() {
        // Reference: the defining integrals of (φ(z₀), D₁, D₂) by Gauss–Legendre quadrature
        // (40 panels × 8 points), on both sides of every switch of `divided_differences`.
        let gl = [
            (0.183_434_642_495_65, 0.362_683_783_378_362),
            (0.525_532_409_916_329, 0.313_706_645_877_887),
            (0.796_666_477_413_627, 0.222_381_034_453_374),
            (0.960_289_856_497_536, 0.101_228_536_290_376),
        ];
        // Returns the three integrals and the integrals of their absolute integrands.
        let quad = |z0: f64, y: f64| {
            let (mut v, mut s) = ([0.0; 3], [0.0; 3]);
            let panels = 40;
            for k in 0..panels {
                let (lo, hi) = (k as f64 / panels as f64, (k + 1) as f64 / panels as f64);
                let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                for &(x, wt) in &gl {
                    for u in [mid - half * x, mid + half * x] {
                        let e = (z0 * u).exp() * wt * half;
                        let (_, sc) = cosh_sinhc_any(y * u * u);
                        let (_, sc2) = cosh_sinhc_any(0.25 * y * u * u);
                        // 1, sinh(hu)/h, (cosh(hu) − 1)/h² = (u²/2) sinhc²(hu/2)
                        let f = [e, e * u * sc, e * 0.5 * u * u * sc2 * sc2];
                        for i in 0..3 {
                            v[i] += f[i];
                            s[i] += f[i].abs();
                        }
                    }
                }
            }
            (v, s)
        };
        let mut worst = 0.0f64;
        let zs = [
            -60.0, -6.0, -2.5, -1.6, -1.2, -1.0, -0.7, -0.3, 0.0, 0.2, 0.6, 0.9, 1.1, 1.3, 2.0, 5.0, 12.0,
        ];
        let hs = [0.0, 0.05, 0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.6, 2.0, 2.5, 4.0, 9.0];
        for &z0 in &zs {
            for &h in &hs {
                for y in [h * h, -h * h] {
                    let (want, scale) = quad(z0, y);
                    let (p0, p1, p2) = divided_differences(z0, y);
                    for (i, got) in [p0, p1, p2].into_iter().enumerate() {
                        // Relative error; against the integral of |integrand| where D₁
                        // oscillates through 0 (δ < 0).
                        let err = (got - want[i]).abs() / want[i].abs().max(1e-2 * scale[i]);
                        worst = worst.max(err);
                        assert!(
                            err < 2e-14,
                            "{i} at z0 = {z0}, h² = {y}: {got:e} vs {:e} ({err:e})",
                            want[i]
                        );
                    }
                }
                // Resonances κ ± 2√δ = 0: z₀ = ±h.
                for z in [h, -h, h + 1e-9, -h - 1e-9] {
                    let (want, _) = quad(z, h * h);
                    let (p0, p1, p2) = divided_differences(z, h * h);
                    for (i, got) in [p0, p1, p2].into_iter().enumerate() {
                        let err = (got - want[i]).abs() / want[i].abs();
                        worst = worst.max(err);
                        assert!(
                            err < 2e-14,
                            "{i} at z0 = {z}, h = {h}: {got:e} vs {:e} ({err:e})",
                            want[i]
                        );
                    }
                }
            }
        }
        eprintln!("divided differences: worst relative error {worst:e}");
    }

    /// `cosh_sinhc` for any w (reference use only).
    fn cosh_sinhc_any(w: f64) -> (f64, f64) {
        if w.abs() <= 1.0 {
            cosh_sinhc(w)
        } else if w > 0.0 {
            let x = w.sqrt();
            (x.cosh(), x.sinh() / x)
        } else {
            let x = (-w).sqrt();
            (x.cos(), x.sin() / x)
        }
    }

    /// Deterministic pseudo-random flows `(A, L, Δt)` covering every regime: pure rotation,
    /// simple shear (δ = 0 exactly), planar extension, general, nearly nilpotent N,
    /// near-rotation (δ ≈ 0), shear plus extension, rotation plus weak extension, and the
    /// resonances κ = ±2√δ; tr L = 0, small (the mesh is not exactly divergence-free) and
    /// large; |L|Δt from 1e-8 to 30 and Δt up to 50.
    fn flows(n: usize) -> Vec<(Sym2, [[f64; 2]; 2], f64)> {
        let mut rng = Rng(0x5EED);
        (0..n)
            .map(|case| {
                let g = 10f64.powf(rng.sym(1.5)); // rate scale 0.03 … 30
                let (p, q, r) = match case % 9 {
                    0 => (0.0, g, -g),
                    1 => (0.0, g, 0.0),
                    2 => (g, 0.0, 0.0),
                    3 => (rng.sym(g), rng.sym(g), rng.sym(g)),
                    4 => (g, rng.sym(g), -g * g / rng.sym(g).max(1e-3 * g)),
                    5 => (rng.sym(g), g, -g * (0.9 + 0.2 * rng.next())),
                    6 => (rng.sym(g), rng.sym(g), 0.0),
                    7 => (rng.sym(0.05 * g), g, -g),
                    _ => (g, rng.sym(g), 0.0), // δ = g², made resonant below
                };
                let tau = if case % 9 == 8 {
                    // κ = 2τ − 1 = ±2√δ
                    0.5 * (1.0 + if rng.next() < 0.5 { 2.0 } else { -2.0 } * g)
                } else {
                    match case % 3 {
                        0 => 0.0,
                        1 => rng.sym(0.05 * g),
                        _ => rng.sym(g),
                    }
                };
                let lnorm = p.abs() + q.abs().max(r.abs()) + tau.abs();
                let dt = if case % 11 == 0 {
                    50.0f64.min(30.0 / lnorm)
                } else {
                    (10f64.powf(-8.0 + 9.5 * rng.next()) / lnorm).min(50.0)
                };
                let a = if case % 5 == 0 { IDENTITY } else { rng.spd() };
                (a, [[tau + p, q], [r, tau - p]], dt)
            })
            .collect()
    }

    #[test]
    fn agrees_with_the_bordered_matrix_exponential_in_every_regime() {
        // The bound is the oracle's: against 60-digit arithmetic (mpmath) on these flows the
        // closed form is within 1.5e-14 of 1 + |A| and `advance::<2>` within 1.7e-12, its
        // scaling and squaring losing digits on strongly non-normal L (docs/hex.md).
        let mut worst = (0.0f64, 0);
        for (k, (a, l, dt)) in flows(6000).into_iter().enumerate() {
            let want = oracle(&a, &l, dt);
            let got = advance_sym2(&a, &l, dt);
            let err = (0..3).map(|i| (got[i] - want[i]).abs()).fold(0.0, f64::max) / (1.0 + norm(&want));
            assert!(
                err < 1e-12,
                "L = {l:?}, dt = {dt:e}, A = {a:?}: {got:?} vs {want:?} ({err:e})"
            );
            if err > worst.0 {
                worst = (err, k);
            }
        }
        eprintln!("6000 flows: worst |Δ|/(1 + |A|) = {:e} (flow {})", worst.0, worst.1);
    }

    #[test]
    fn two_half_steps_are_one_step() {
        let mut worst = 0.0f64;
        for (a, l, dt) in flows(3000) {
            let one = advance_sym2(&a, &l, dt);
            let two = advance_sym2(&advance_sym2(&a, &l, 0.5 * dt), &l, 0.5 * dt);
            let err = (0..3).map(|i| (one[i] - two[i]).abs()).fold(0.0, f64::max) / (1.0 + norm(&one));
            assert!(
                err < 2e-14,
                "L = {l:?}, dt = {dt:e}, A = {a:?}: {one:?} vs {two:?} ({err:e})"
            );
            worst = worst.max(err);
        }
        eprintln!("semigroup: worst |Δ|/(1 + |A|) = {worst:e}");
    }

    #[test]
    fn simple_shear_and_planar_extension_match_their_closed_forms() {
        // Simple shear u = (γ̇y, 0) from A = I: A_xy = γ̇(1 − e^{−t}), A_yy = 1,
        // A_xx = 1 + 2γ̇²(1 − e^{−t} − t e^{−t}); steady A_xy = γ̇, A_xx = 1 + 2γ̇².
        // 1 − (1 + t)e^{−t} = Σ_{k≥2} (k − 1)(−t)^k/k!, summed as a series below t = 1.
        let shear_xx = |t: f64| {
            if t >= 1.0 {
                1.0 - (1.0 + t) * (-t).exp()
            } else {
                let (mut term, mut sum) = (1.0, 0.0);
                for k in 1..40 {
                    term *= -t / k as f64;
                    sum += (k - 1) as f64 * term;
                }
                sum
            }
        };
        for &g in &[1e-3, 0.7, 1.5, 40.0, 1e3] {
            for &t in &[1e-8, 1e-3, 0.3, 2.0, 17.0, 80.0] {
                let a = advance_sym2(&IDENTITY, &[[0.0, g], [0.0, 0.0]], t);
                let want = [1.0 + 2.0 * g * g * shear_xx(t), g * -(-t).exp_m1(), 1.0];
                for i in 0..3 {
                    assert!(
                        (a[i] - want[i]).abs() <= 1e-15 * want[i].abs(),
                        "γ̇ = {g}, t = {t}: {a:?} vs {want:?}"
                    );
                }
            }
        }
        // Planar extension u = (ε̇x, −ε̇y): each component follows its principal closed form,
        // also the compressed one when the stretched one has grown by e^80; steady
        // A_xx = 1/(1 − 2ε̇) for ε̇ < 1/2, A_yy = 1/(1 + 2ε̇).
        for &e in &[1e-4, 0.2, 0.45, 2.0, 20.0] {
            for &t in &[1e-8, 0.01, 1.0, 4.0, 80.0 / (2.0 * e + 1.0)] {
                let a0 = [2.0, 0.0, 0.5];
                let a = advance_sym2(&a0, &[[e, 0.0], [0.0, -e]], t);
                let (xx, yy) = (advance_principal(2.0, e, t), advance_principal(0.5, -e, t));
                assert!((a[0] - xx).abs() <= 1e-14 * xx, "ε̇ = {e}, t = {t}: {} vs {xx}", a[0]);
                assert!((a[2] - yy).abs() <= 1e-14 * yy, "ε̇ = {e}, t = {t}: {} vs {yy}", a[2]);
                assert_eq!(a[1], 0.0);
            }
            if e < 0.5 {
                let a = advance_sym2(&IDENTITY, &[[e, 0.0], [0.0, -e]], 200.0 / (1.0 - 2.0 * e));
                assert!((a[0] - 1.0 / (1.0 - 2.0 * e)).abs() < 1e-13 * a[0], "{a:?}");
                assert!((a[2] - 1.0 / (1.0 + 2.0 * e)).abs() < 1e-15, "{a:?}");
            }
        }
    }

    #[test]
    fn stays_positive_definite_for_huge_steps() {
        // Strong extension plus rotation over long steps.
        let l = [[1.5, 1.0], [-0.5, -1.5]];
        let mut a = IDENTITY;
        for _ in 0..5 {
            a = advance_sym2(&a, &l, 1.0);
            assert!(eigenvalues(&a).0 > 0.0, "{a:?}");
        }
        // Steady shear at γ̇ = 1e3 reached in one step of 50: det = 1 + γ̇² exactly, so
        // λ_min ≈ 1/2 is resolved although λ_max/λ_min = 8e6.
        let g = 1e3;
        let a = advance_sym2(&[3.0, -1.0, 0.5], &[[0.0, g], [0.0, 0.0]], 50.0);
        let (lo, hi) = eigenvalues(&a);
        assert!((lo * hi - (1.0 + g * g)).abs() < 1e-9 * (1.0 + g * g), "{a:?}");
        // Every flow of the random set whose result is resolvable in f64 (condition below
        // 1e14 by the oracle) stays SPD, however long the step.
        let mut checked = 0;
        for (a, l, dt) in flows(6000) {
            let (lo, hi) = eigenvalues(&oracle(&a, &l, dt));
            if lo > 1e-14 * hi {
                let got = advance_sym2(&a, &l, dt);
                assert!(
                    got[0] > 0.0 && eigenvalues(&got).0 > 0.0,
                    "L = {l:?}, dt = {dt:e}: {got:?}"
                );
                checked += 1;
            }
        }
        assert!(checked > 5000, "{checked}");
    }

    #[test]
    fn overflow_is_reported_as_infinity_never_nan() {
        // Extension rate 10 over Δt = 40: e^{(2·10 − 1)·40} = e^{760} overflows.
        let l = [[10.0, 3.0], [0.0, -10.0]];
        let a = advance_sym2(&IDENTITY, &l, 40.0);
        assert_eq!(a, [f64::INFINITY; 3]);
        // Just below: finite, with the compressed component still accurate.
        let a = advance_sym2(&IDENTITY, &[[10.0, 0.0], [0.0, -10.0]], 30.0);
        assert!(a[0].is_finite() && a[0] > 1e240);
        assert!((a[2] - advance_principal(1.0, -10.0, 30.0)).abs() < 1e-15);
        // Long rotation-dominated and compressive steps never overflow.
        for l in [
            [[0.0, 30.0], [-30.0, 0.0]],
            [[-20.0, 5.0], [1.0, -20.0]],
            [[0.2, 40.0], [-39.0, -0.1]],
        ] {
            let a = advance_sym2(&[2.0, 0.3, 1.0], &l, 1e4);
            assert!(a.iter().all(|v| v.is_finite()), "{l:?}: {a:?}");
        }
        // Non-finite input propagates.
        assert!(advance_sym2(&[f64::NAN, 0.0, 1.0], &l, 1.0).iter().any(|v| v.is_nan()));
    }

    #[test]
    fn the_exact_flow_solves_the_constitutive_equation() {
        // d/dt A = L A + A Lᵀ − A + I (eq 13) at t = 0.7, by a centred difference.
        let l = [[0.8, 2.0], [-0.3, -0.5]];
        let a0 = [1.3, 0.4, 0.9];
        let (t, h) = (0.7, 1e-4);
        let a = advance_sym2(&a0, &l, t);
        let (ap, am) = (advance_sym2(&a0, &l, t + h), advance_sym2(&a0, &l, t - h));
        let m = [[a[0], a[1]], [a[1], a[2]]];
        for (k, (i, j)) in [(0, 0), (0, 1), (1, 1)].into_iter().enumerate() {
            let mut rate = -m[i][j] + if i == j { 1.0 } else { 0.0 };
            for c in 0..2 {
                rate += l[i][c] * m[c][j] + m[i][c] * l[j][c];
            }
            let fd = (ap[k] - am[k]) / (2.0 * h);
            assert!((fd - rate).abs() < 1e-7 * (1.0 + rate.abs()), "{k}: {fd} vs {rate}");
        }
    }
}
