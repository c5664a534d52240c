//! The update of a mode's conformation tensor over a step with a constant velocity
//! gradient, symmetric positive definite for any Δt.
//!
//! **Oldroyd-B** keeps its exact update: [`advance_sym2`] in 2-D (bit for bit what the hex
//! model uses), [`advance_principal`](crate::physics::oldroyd_b::advance_principal) for
//! principal values.
//!
//! **Every other model** is split (Strang): half a step of relaxation `λ Ȧ = −R(A)`, the
//! exact upper-convected flow `A ← F A Fᵀ` (`F = exp(Δt L)`: [`convect_sym2`], or `a_k e^{2 l_k Δt}`
//! for principal values), half a step of relaxation; second order in Δt, in substeps with
//! `|L| h ≤ 1/2` (one for the usual steps). Convection is a
//! congruence, so SPD. `R(A)` is an isotropic function of A, so relaxation keeps the
//! eigenvectors, and for every model it is a map of the eigenvalues driven by the trace
//! alone, which is evaluated so that it maps SPD tensors to SPD tensors whatever the step:
//!
//! | model | relaxation over `x = h/λ` |
//! |---|---|
//! | Oldroyd-B | `A ← I + e^{−x}(A − I)` (exact) |
//! | Giesekus | `U ← e U (I + κ U)⁻¹`, `U = A − I`, `e = e^{−x}`, `κ = α(1 − e)` (exact; eigenvalues stay > 0 because `e + κ ≤ 1`) |
//! | PTT linear | `A ← I + g(A − I)`, `g = 1/(1 + Y₀ (e^x − 1))` (exact; Y₀ = Y at the start, clamped at 0) |
//! | PTT exponential | `A ← I + g(A − I)`, `ln g` by RK4 substeps limited so that `Y` changes little within each; `0 < g ≤ 1` |
//! | FENE-P | `A ← e A + w I`, `e, w > 0`: trapezoidal substeps whose implicit trace solves a quadratic in closed form (`trA < L²` after each); backward Euler when the start has `trA ≥ L²` (the convection may overshoot) |
//! | FENE-CR | `A ← I + g(A − I)`, `0 < g ≤ 1`, the same substeps on `trA − 3` |
//!
//! With `0 < g ≤ 1` (or `e, w > 0`) each eigenvalue is a convex combination of its old value
//! and 1 (or a positive multiple plus a positive shift), so A stays SPD.

use super::{Model, Rheology};
use crate::geom::sym2::{self, Sym2};
use crate::physics::oldroyd_b::{advance_principal as ob_principal, advance_sym2, convect_sym2, rate_sym2};

/// A relaxation over a step as a map of the eigenvalues.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Map {
    /// `A ← e A + w I`.
    Affine { e: f64, w: f64 },
    /// `U ← e U (I + κ U)⁻¹` with `U = A − I`.
    Giesekus { e: f64, kappa: f64 },
}

impl Map {
    fn scalar(&self, a: f64) -> f64 {
        match *self {
            Self::Affine { e, w } => e * a + w,
            Self::Giesekus { e, kappa } => {
                let u = a - 1.0;
                1.0 + e * u / (1.0 + kappa * u)
            }
        }
    }

    fn sym2(&self, a: &Sym2) -> Sym2 {
        match *self {
            Self::Affine { e, w } => [e * a[0] + w, e * a[1], e * a[2] + w],
            Self::Giesekus { e, kappa } => {
                // U (I + κU)⁻¹ = (U + κ det U · I)/det(I + κU) for 2 × 2 U.
                let u = [a[0] - 1.0, a[1], a[2] - 1.0];
                let d = sym2::det(&u);
                let den = 1.0 + kappa * (u[0] + u[2]) + kappa * kappa * d;
                let s = e / den;
                [1.0 + s * (u[0] + kappa * d), s * u[1], 1.0 + s * (u[2] + kappa * d)]
            }
        }
    }
}

/// `g = 1/(1 + y (e^x − 1))`, the exact linear-PTT factor (1 when `y ≤ 0`).
fn ptt_linear_factor(y0: f64, x: f64) -> f64 {
    if y0 <= 0.0 { 1.0 } else { 1.0 / (1.0 + y0 * x.exp_m1()) }
}

/// The root `X < M` of `X (1 + k/(M − X)) = Q` (`M > 0`, `k ≥ 0`): the smaller root of
/// `X² − (M + k + Q) X + Q M = 0`, without cancellation.
fn fene_root(m: f64, k: f64, q: f64) -> f64 {
    let s = m + k + q;
    let disc = if q * m > 0.0 {
        (m - q) * (m - q) + k * k + 2.0 * k * (m + q)
    } else {
        s * s - 4.0 * q * m
    };
    2.0 * q * m / (s + disc.max(0.0).sqrt())
}

/// Strang substeps of a step whose convection `|L| Δt` is `stretch`: `|L| h ≤ 1/2` (at
/// most [`MAX_SUBSTEPS`]; one for a finite step of moderate stretch).
fn substeps(stretch: f64) -> usize {
    if stretch.is_finite() {
        ((2.0 * stretch).ceil() as usize).clamp(1, MAX_SUBSTEPS)
    } else {
        1
    }
}

/// Most substeps of the relaxation of one step (PTT exponential, FENE).
const MAX_SUBSTEPS: usize = 100_000;

/// The relaxation map over `x = h/λ` of a state of trace `trace`.
fn relaxation(model: &Model, trace: f64, x: f64) -> Map {
    match *model {
        Model::OldroydB => Map::Affine {
            e: (-x).exp(),
            w: -(-x).exp_m1(),
        },
        Model::Giesekus { alpha } => Map::Giesekus {
            e: (-x).exp(),
            kappa: -alpha * (-x).exp_m1(),
        },
        Model::PttLinear { epsilon } => {
            let g = ptt_linear_factor(1.0 + epsilon * (trace - 3.0), x);
            Map::Affine { e: g, w: 1.0 - g }
        }
        Model::PttExponential { epsilon } => {
            let g = ptt_exponential_factor(epsilon * (trace - 3.0), x);
            Map::Affine { e: g, w: 1.0 - g }
        }
        Model::FeneP { l2 } => fene_p(l2, trace, x),
        Model::FeneCr { l2 } => {
            let g = fene_cr_factor(l2, trace, x);
            Map::Affine { e: g, w: 1.0 - g }
        }
    }
}

/// `g` with `d ln g/ds = −exp(z₀ g)` over `s ∈ [0, x]` (`z₀ = ε(trA − 3)`): RK4 in `ln g`,
/// each substep changing `ln g` by at most `0.05/max(1, |z|)`; once `|z| < 1e-9` the rest
/// is the linear-PTT closed form (exact to O(z²)).
fn ptt_exponential_factor(z0: f64, x: f64) -> f64 {
    let rate = |q: f64| -(z0 * q.exp()).exp();
    let (mut q, mut rem) = (0.0f64, x);
    for _ in 0..MAX_SUBSTEPS {
        if rem <= 0.0 || q < -745.0 {
            break;
        }
        let z = z0 * q.exp();
        if z.abs() < 1e-9 {
            return q.exp() * ptt_linear_factor(1.0 + z, rem);
        }
        let y = z.exp();
        let ds = rem.min(0.05 / (y * z.abs().max(1.0)));
        let k1 = rate(q);
        let k2 = rate(q + 0.5 * ds * k1);
        let k3 = rate(q + 0.5 * ds * k2);
        let k4 = rate(q + ds * k3);
        q += ds / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        rem -= ds;
    }
    if rem > 0.0 && q >= -745.0 {
        // Substeps exhausted: one backward-Euler step in ln g (monotone, 0 < g ≤ 1).
        let mut q1 = q;
        for _ in 0..60 {
            let y = (z0 * q1.exp()).exp();
            let f = q1 - q + rem * y;
            let df = 1.0 + rem * y * z0 * q1.exp();
            q1 = (q1 - f / df).min(q);
        }
        q = q1;
    }
    q.exp().clamp(0.0, 1.0)
}

/// FENE-P relaxation `Ȧ = −(f A − I)` over `x` (units of λ) as `A ← E A + W I`.
fn fene_p(l2: f64, trace: f64, x: f64) -> Map {
    let b = l2 - 3.0;
    let (mut e_tot, mut w_tot, mut t, mut rem) = (1.0, 0.0, trace, x);
    for _ in 0..MAX_SUBSTEPS {
        if rem <= 0.0 {
            break;
        }
        let f = Model::spring(l2, t);
        let (e, w, d) = if f.is_finite() {
            // Trapezoidal substep no longer than 1/f (keeps 1 − δf/2 ≥ 1/2).
            let d = rem.min(1.0 / f);
            let q = t * (1.0 - 0.5 * d * f) + 3.0 * d;
            let t1 = fene_root(l2, 0.5 * d * b, q);
            let den = 1.0 + 0.5 * d * Model::spring(l2, t1);
            ((1.0 - 0.5 * d * f) / den, d / den, d)
        } else {
            // trA ≥ L² (after convection): backward Euler of length ≤ the rest brings it back.
            let d = rem.min(1e-3);
            let t1 = fene_root(l2, d * b, t + 3.0 * d);
            let den = 1.0 + d * Model::spring(l2, t1);
            (1.0 / den, d / den, d)
        };
        e_tot *= e;
        w_tot = e * w_tot + w;
        t = e * t + 3.0 * w;
        rem -= d;
    }
    Map::Affine { e: e_tot, w: w_tot }
}

/// FENE-CR relaxation `d(A − I)/dt = −f (A − I)` over `x` as `A ← I + g(A − I)`.
fn fene_cr_factor(l2: f64, trace: f64, x: f64) -> f64 {
    let b = l2 - 3.0;
    let (mut g_tot, mut u, mut rem) = (1.0, trace - 3.0, x);
    for _ in 0..MAX_SUBSTEPS {
        if rem <= 0.0 {
            break;
        }
        let f = Model::spring(l2, u + 3.0);
        let (g, d) = if f.is_finite() {
            let d = rem.min(1.0 / f);
            let c = u * (1.0 - 0.5 * d * f);
            let u1 = fene_root(b, 0.5 * d * b, c);
            let den = 1.0 + 0.5 * d * Model::spring(l2, u1 + 3.0);
            ((1.0 - 0.5 * d * f) / den, d)
        } else {
            let d = rem.min(1e-3);
            let u1 = fene_root(b, d * b, u);
            (1.0 / (1.0 + d * Model::spring(l2, u1 + 3.0)), d)
        };
        g_tot *= g;
        u *= g;
        rem -= d;
    }
    g_tot
}

impl Model {
    /// The model to integrate: a nonlinear model at its Oldroyd-B limit (α = 0, ε = 0,
    /// L² = ∞) is Oldroyd-B exactly.
    pub fn effective(&self) -> Model {
        match *self {
            Self::Giesekus { alpha: 0.0 }
            | Self::PttLinear { epsilon: 0.0 }
            | Self::PttExponential { epsilon: 0.0 } => Self::OldroydB,
            Self::FeneP { l2 } | Self::FeneCr { l2 } if l2.is_infinite() => Self::OldroydB,
            m => m,
        }
    }

    /// One step of a planar 2-D flow: the in-plane tensor `a` and the out-of-plane
    /// component `zz` (`L_zz = 0`) of a mode of relaxation time `lambda`, velocity gradient
    /// `l` constant over `dt`. SPD for any `dt ≥ 0` (module doc).
    pub fn advance_planar(&self, lambda: f64, a: &Sym2, zz: f64, l: &[[f64; 2]; 2], dt: f64) -> (Sym2, f64) {
        let model = self.effective();
        if model == Model::OldroydB {
            let ls = [
                [l[0][0] * lambda, l[0][1] * lambda],
                [l[1][0] * lambda, l[1][1] * lambda],
            ];
            let x = dt / lambda;
            return (advance_sym2(a, &ls, x), 1.0 + (zz - 1.0) * (-x).exp());
        }
        // Substeps with |L| h ≤ 1/2, so that a long step does not convect a bounded model's
        // A out of range before its relaxation acts.
        let norm = (l[0][0].abs() + l[0][1].abs()).max(l[1][0].abs() + l[1][1].abs());
        let n = substeps(norm * dt);
        let h = dt / n as f64;
        let half = 0.5 * h / lambda;
        let relax = |a: &Sym2, zz: f64| {
            let m = relaxation(&model, a[0] + a[2] + zz, half);
            (m.sym2(a), m.scalar(zz))
        };
        let (mut a, mut zz) = (*a, zz);
        for _ in 0..n {
            let (b, bz) = relax(&a, zz);
            let c = convect_sym2(&b, l, h);
            (a, zz) = relax(&c, bz);
        }
        (a, zz)
    }

    /// One step of a flow with fixed principal axes: principal values `a` under principal
    /// stretch rates `l`, constant over `dt`. SPD for any `dt ≥ 0`.
    pub fn advance_principal(&self, lambda: f64, a: &[f64; 3], l: &[f64; 3], dt: f64) -> [f64; 3] {
        let model = self.effective();
        let x = dt / lambda;
        if model == Model::OldroydB {
            return std::array::from_fn(|k| ob_principal(a[k], l[k] * lambda, x));
        }
        let n = substeps(l.iter().fold(0.0f64, |m, v| m.max(v.abs())) * dt);
        let h = dt / n as f64;
        let relax = |a: &[f64; 3]| {
            let m = relaxation(&model, a[0] + a[1] + a[2], 0.5 * h / lambda);
            a.map(|v| m.scalar(v))
        };
        let mut a = *a;
        for _ in 0..n {
            let b = relax(&a);
            let c: [f64; 3] = std::array::from_fn(|k| b[k] * (2.0 * l[k] * h).exp());
            a = relax(&c);
        }
        a
    }

    /// The stress of one mode of modulus `g` in a planar state: in-plane `σ` and `σ_zz`.
    pub fn stress_planar(&self, g: f64, a: &Sym2, zz: f64) -> (Sym2, f64) {
        let (ca, ci) = self.stress_coefficients(a[0] + a[2] + zz);
        (
            [g * (ca * a[0] - ci), g * ca * a[1], g * (ca * a[2] - ci)],
            g * (ca * zz - ci),
        )
    }

    /// The principal stresses of one mode of modulus `g`.
    pub fn stress_principal(&self, g: f64, a: &[f64; 3]) -> [f64; 3] {
        let (ca, ci) = self.stress_coefficients(a[0] + a[1] + a[2]);
        a.map(|v| g * (ca * v - ci))
    }
}

impl Model {
    /// The rate of a planar state, `L A + A Lᵀ − R(A)/λ` in the plane and `−R_zz/λ` out of
    /// it (`L_zz = 0`): [`Model::rate`] restricted to planar kinematics, with the trace of
    /// the full tensor. For Oldroyd-B at `λ = 1` it is [`rate_sym2`] itself (the rate the
    /// hex model has always used, bit for bit).
    pub fn rate_planar(&self, lambda: f64, a: &Sym2, zz: f64, l: &[[f64; 2]; 2]) -> (Sym2, f64) {
        let model = self.effective();
        if model == Model::OldroydB && lambda == 1.0 {
            return (rate_sym2(a, l), -(zz - 1.0));
        }
        let r = model.relaxation(a[0] + a[2] + zz);
        let u = [a[0] - 1.0, a[1], a[2] - 1.0];
        let uz = zz - 1.0;
        // (A − I)² of the in-plane block and of zz.
        let sq = [
            u[0] * u[0] + u[1] * u[1],
            u[1] * (u[0] + u[2]),
            u[1] * u[1] + u[2] * u[2],
        ];
        let conv = [
            2.0 * (l[0][0] * a[0] + l[0][1] * a[1]),
            l[0][0] * a[1] + l[0][1] * a[2] + a[0] * l[1][0] + a[1] * l[1][1],
            2.0 * (l[1][0] * a[1] + l[1][1] * a[2]),
        ];
        let id = [1.0, 0.0, 1.0];
        let inv = 1.0 / lambda;
        (
            std::array::from_fn(|k| conv[k] - inv * (r.r_a * a[k] - r.r_i * id[k] + r.r_2 * sq[k])),
            -inv * (r.r_a * zz - r.r_i + r.r_2 * uz * uz),
        )
    }

    /// The relaxation alone, `λ Ȧ = −R(A)` with the flow frozen, over `dt` from a planar
    /// state: the eigenvalue map of the module docs, SPD for any `dt ≥ 0` (and below `L²`
    /// for the FENE models, from any positive start).
    pub fn relax_planar(&self, lambda: f64, a: &Sym2, zz: f64, dt: f64) -> (Sym2, f64) {
        let m = relaxation(&self.effective(), a[0] + a[2] + zz, dt / lambda);
        (m.sym2(a), m.scalar(zz))
    }

    /// One step of a planar flow whose deformation gradient over the step is `f`
    /// (`f[i][j] = ∂xⁿ⁺¹_i/∂xⁿ_j`, `F_zz = 1`), for a model other than Oldroyd-B (whose
    /// update from a deformation is [`crate::physics::oldroyd_b::advance_deformed`]):
    /// Strang, half the relaxation, the exact convection of the step `A ← F A Fᵀ` (a
    /// congruence, SPD when `det F > 0`; A_zz unchanged), half the relaxation. Second
    /// order and SPD for any `dt` (admissible for the FENE models, [`Model::admissible_planar`]);
    /// `None` when `det F ≤ 0` or the result is not finite.
    pub fn advance_planar_deformed(
        &self,
        lambda: f64,
        a: &Sym2,
        zz: f64,
        f: &[[f64; 2]; 2],
        dt: f64,
    ) -> Option<(Sym2, f64)> {
        let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
        if det.is_nan() || det <= 0.0 {
            return None;
        }
        let (b, bz) = self.relax_planar(lambda, a, zz, 0.5 * dt);
        let c = sym2::congruence(f, &b);
        let (out, oz) = self.relax_planar(lambda, &c, bz, 0.5 * dt);
        (out.iter().all(|v| v.is_finite()) && oz.is_finite()).then_some((out, oz))
    }

    /// Whether a planar state is one the model can hold: A SPD (and `A_zz > 0`), and for
    /// the FENE models `trA < L²`, where the spring force is finite.
    pub fn admissible_planar(&self, a: &Sym2, zz: f64) -> bool {
        let spd = a[0] > 0.0 && sym2::min_eigenvalue(a) > 0.0 && zz > 0.0;
        match self.effective() {
            Model::FeneP { l2 } | Model::FeneCr { l2 } => spd && a[0] + a[2] + zz < l2,
            _ => spd,
        }
    }
}

/// The conformation of every mode of a fluid in a planar flow.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarState {
    /// `(A_i in-plane, A_i,zz)` per mode.
    pub modes: Vec<(Sym2, f64)>,
}

impl Rheology {
    /// Every mode at rest.
    pub fn planar_rest(&self) -> PlanarState {
        PlanarState {
            modes: vec![(sym2::IDENTITY, 1.0); self.modes.len()],
        }
    }

    /// Advance every mode over `dt` with the velocity gradient `l`.
    pub fn advance_planar(&self, state: &mut PlanarState, l: &[[f64; 2]; 2], dt: f64) {
        for ((a, zz), m) in state.modes.iter_mut().zip(&self.modes) {
            (*a, *zz) = self.model.advance_planar(m.ratio, a, *zz, l, dt);
        }
    }

    /// The polymer stress `Σ_i σ_i` (in-plane, zz) of a planar state, without the solvent.
    pub fn polymer_stress_planar(&self, state: &PlanarState) -> (Sym2, f64) {
        let mut s = ([0.0; 3], 0.0);
        for ((a, zz), m) in state.modes.iter().zip(&self.modes) {
            let (si, szz) = self.model.stress_planar(m.modulus(), a, *zz);
            for k in 0..3 {
                s.0[k] += si[k];
            }
            s.1 += szz;
        }
        s
    }

    /// Advance the principal values of every mode (`a[i]` is mode i).
    pub fn advance_principal(&self, a: &mut [[f64; 3]], l: &[f64; 3], dt: f64) {
        for (ai, m) in a.iter_mut().zip(&self.modes) {
            *ai = self.model.advance_principal(m.ratio, ai, l, dt);
        }
    }

    /// The principal polymer stresses `Σ_i σ_i` of principal states `a`.
    pub fn polymer_stress_principal(&self, a: &[[f64; 3]]) -> [f64; 3] {
        let mut s = [0.0; 3];
        for (ai, m) in a.iter().zip(&self.modes) {
            let si = self.model.stress_principal(m.modulus(), ai);
            for k in 0..3 {
                s[k] += si[k];
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::sym2::min_eigenvalue;

    fn models() -> Vec<Model> {
        vec![
            Model::OldroydB,
            Model::Giesekus { alpha: 0.3 },
            Model::Giesekus { alpha: 1.0 },
            Model::PttLinear { epsilon: 0.25 },
            Model::PttExponential { epsilon: 0.25 },
            Model::FeneP { l2: 20.0 },
            Model::FeneCr { l2: 20.0 },
        ]
    }

    /// RK4 on the rate form of a planar state (3 × 3 with zz), `n` steps.
    fn rk4(model: &Model, lambda: f64, a0: &[[f64; 3]; 3], l2d: &[[f64; 2]; 2], t: f64, n: usize) -> [[f64; 3]; 3] {
        let mut l = [[0.0; 3]; 3];
        for i in 0..2 {
            for j in 0..2 {
                l[i][j] = l2d[i][j];
            }
        }
        let add = |a: &[[f64; 3]; 3], k: &[[f64; 3]; 3], s: f64| {
            let mut r = *a;
            for i in 0..3 {
                for j in 0..3 {
                    r[i][j] += s * k[i][j];
                }
            }
            r
        };
        let h = t / n as f64;
        let mut a = *a0;
        for _ in 0..n {
            let k1 = model.rate(lambda, &a, &l);
            let k2 = model.rate(lambda, &add(&a, &k1, h / 2.0), &l);
            let k3 = model.rate(lambda, &add(&a, &k2, h / 2.0), &l);
            let k4 = model.rate(lambda, &add(&a, &k3, h), &l);
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] += h / 6.0 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j]);
                }
            }
        }
        a
    }

    #[test]
    fn planar_update_converges_to_the_rate_form_at_second_order() {
        // A mixed flow (rotation, shear and extension) from a stretched start.
        let l = [[0.4, 1.1], [-0.3, -0.4]];
        let a0 = [1.8, 0.4, 0.9];
        let z0 = 1.2;
        let full = [[a0[0], a0[1], 0.0], [a0[1], a0[2], 0.0], [0.0, 0.0, z0]];
        let t = 1.5;
        for m in models() {
            let r = rk4(&m, 0.7, &full, &l, t, 4000);
            let err = |n: usize| {
                let (mut a, mut zz) = (a0, z0);
                for _ in 0..n {
                    (a, zz) = m.advance_planar(0.7, &a, zz, &l, t / n as f64);
                }
                [a[0] - r[0][0], a[1] - r[0][1], a[2] - r[1][1], zz - r[2][2]]
                    .iter()
                    .fold(0.0f64, |e, v| e.max(v.abs()))
            };
            let (e1, e2) = (err(40), err(80));
            if m == Model::OldroydB {
                assert!(e1 < 1e-11, "{m}: {e1}");
            } else {
                let order = (e1 / e2).log2();
                assert!(e2 < 2e-4 && order > 1.8, "{m}: errors {e1:e}, {e2:e}, order {order}");
            }
        }
    }

    #[test]
    fn principal_update_matches_planar_for_diagonal_flow() {
        let l = [[0.8, 0.0], [0.0, -0.3]];
        for m in models() {
            let (a, zz) = m.advance_planar(1.3, &[1.5, 0.0, 0.7], 1.1, &l, 0.37);
            let p = m.advance_principal(1.3, &[1.5, 0.7, 1.1], &[0.8, -0.3, 0.0], 0.37);
            for (x, y) in [a[0], a[2], zz].iter().zip(&p) {
                assert!((x - y).abs() < 1e-12 * x.abs(), "{m}: {x} vs {y}");
            }
            assert_eq!(a[1], 0.0);
        }
    }

    #[test]
    fn huge_steps_keep_a_spd_and_fene_below_its_bound() {
        // A strongly extensional flow with rotation (Oldroyd-B's stretch is unbounded here:
        // its exact update and the limits of f64 are the tests of `advance_sym2`).
        let l = [[3.0, 2.0], [-1.0, -3.0]];
        for m in models().into_iter().filter(|m| *m != Model::OldroydB) {
            for &dt in &[1e-3, 0.3, 5.0, 200.0] {
                let (mut a, mut zz) = (sym2::IDENTITY, 1.0);
                for _ in 0..5 {
                    (a, zz) = m.advance_planar(0.5, &a, zz, &l, dt);
                    let tr = a[0] + a[2] + zz;
                    assert!(
                        min_eigenvalue(&a) > 0.0 && zz > 0.0 && tr.is_finite(),
                        "{m} dt {dt}: {a:?} {zz}"
                    );
                    if let Model::FeneP { l2 } | Model::FeneCr { l2 } = m {
                        assert!(tr < l2, "{m} dt {dt}: trace {tr}");
                    }
                }
            }
        }
    }

    #[test]
    fn limits_are_oldroyd_b_exactly() {
        let l = [[0.3, 1.0], [0.0, -0.3]];
        let ob = Model::OldroydB.advance_planar(0.8, &[1.2, 0.3, 0.9], 1.0, &l, 0.4);
        for m in [
            Model::Giesekus { alpha: 0.0 },
            Model::PttLinear { epsilon: 0.0 },
            Model::PttExponential { epsilon: 0.0 },
            Model::FeneP { l2: f64::INFINITY },
            Model::FeneCr { l2: f64::INFINITY },
        ] {
            assert_eq!(m.advance_planar(0.8, &[1.2, 0.3, 0.9], 1.0, &l, 0.4), ob, "{m}");
        }
        // The Oldroyd-B planar update at λ = 1 is advance_sym2 bit for bit.
        let a = Model::OldroydB.advance_planar(1.0, &[1.2, 0.3, 0.9], 1.0, &l, 0.4).0;
        assert_eq!(a, advance_sym2(&[1.2, 0.3, 0.9], &l, 0.4));
    }

    #[test]
    fn the_planar_rate_is_the_rate_of_the_full_tensor() {
        let l = [[0.4, 1.1], [-0.3, -0.4]];
        let (a, zz) = ([1.8, 0.4, 0.9], 1.3);
        let full = [[a[0], a[1], 0.0], [a[1], a[2], 0.0], [0.0, 0.0, zz]];
        let l3 = [[l[0][0], l[0][1], 0.0], [l[1][0], l[1][1], 0.0], [0.0; 3]];
        for m in models() {
            for lambda in [1.0, 0.3] {
                let (r, rz) = m.rate_planar(lambda, &a, zz, &l);
                let want = m.rate(lambda, &full, &l3);
                let got = [r[0], r[1], r[2], rz];
                let exp = [want[0][0], want[0][1], want[1][1], want[2][2]];
                for (g, e) in got.iter().zip(&exp) {
                    assert!(
                        (g - e).abs() < 1e-13 * (1.0 + e.abs()),
                        "{m} λ {lambda}: {got:?} vs {exp:?}"
                    );
                }
            }
        }
        // The paper's fluid: rate_sym2 itself.
        assert_eq!(Model::OldroydB.rate_planar(1.0, &a, 1.0, &l).0, rate_sym2(&a, &l));
    }

    #[test]
    fn the_update_from_a_deformation_is_second_order_and_spd_for_any_step() {
        // A homogeneous constant-gradient flow: the deformation of a step is exp(h L).
        use crate::physics::oldroyd_b::expm2 as expm;
        let l = [[0.4, 1.1], [-0.3, -0.4]];
        let (a0, z0, t) = ([1.8, 0.4, 0.9], 1.2, 1.5);
        for m in models().into_iter().filter(|m| *m != Model::OldroydB) {
            let (mut r, mut rz) = (a0, z0);
            for _ in 0..4000 {
                (r, rz) = m.advance_planar(0.7, &r, rz, &l, t / 4000.0);
            }
            let err = |n: usize| {
                let f = expm(&l, t / n as f64);
                let (mut a, mut zz) = (a0, z0);
                for _ in 0..n {
                    (a, zz) = m.advance_planar_deformed(0.7, &a, zz, &f, t / n as f64).unwrap();
                }
                [a[0] - r[0], a[1] - r[1], a[2] - r[2], zz - rz]
                    .iter()
                    .fold(0.0f64, |e, v| e.max(v.abs()))
            };
            let (e1, e2) = (err(40), err(80));
            let order = (e1 / e2).log2();
            assert!(e2 < 1e-3 && order > 1.8, "{m}: errors {e1:e}, {e2:e}, order {order}");
            // Long steps (up to 400 λ) of a strong deformation with rotation: admissible.
            let lx = [[3.0, 2.0], [-1.0, -3.0]];
            let f = expm(&lx, 0.5);
            for dt in [0.3, 5.0, 200.0] {
                let (mut a, mut zz) = (sym2::IDENTITY, 1.0);
                for _ in 0..5 {
                    (a, zz) = m.advance_planar_deformed(0.5, &a, zz, &f, dt).unwrap();
                    assert!(m.admissible_planar(&a, zz), "{m} dt {dt}: {a:?} {zz}");
                }
            }
        }
        assert!(
            Model::Giesekus { alpha: 0.3 }
                .advance_planar_deformed(1.0, &sym2::IDENTITY, 1.0, &[[1.0, 0.0], [0.0, -1.0]], 0.1)
                .is_none()
        );
    }
}
