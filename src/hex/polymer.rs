//! The polymer of a hex run: the constitutive model and its modes at the material points.
//!
//! The physics is [`crate::physics::constitutive`], written once for the crate; this module
//! only lays it out over the material points (docs/hex.md, "Real polymers").
//!
//! **State.** Each mode i carries an in-plane conformation tensor `A_i` at every material
//! point, stored mode-major (`a[i·n + p]`, `n` points), so one mode is exactly the layout
//! of the paper's fluid. The out-of-plane component `A_zz` of planar kinematics (L_zz = 0)
//! obeys `λ_i Ȧ_zz = −R_zz(A)`: for Oldroyd-B, Giesekus, PTT and FENE-CR `R_zz` is
//! proportional to `A_zz − 1` (Giesekus: `(A_zz − 1)(1 + α(A_zz − 1))`), so from rest
//! `A_zz = 1` for all time and it is not stored; FENE-P's `R_zz = f A_zz − 1` moves it
//! as soon as `f ≠ 1`, and then `zz[i·n + p]` is stored beside A.
//!
//! **Stress.** The in-plane polymer stress handed to Stokes is
//! `τ = Σ_i g_i (c_A(trA_i) A_i − c_I(trA_i) I)` with `g_i = β_i/λ_i` and the 3-D trace
//! (`trA = A_xx + A_yy + A_zz`); for one Oldroyd-B mode at λ = 1 it is `β (A − I)`.
//!
//! **Rate and Jacobian.** The W-method needs the rate `L A + A Lᵀ − R(A)/λ_i`
//! ([`Model::rate_planar`]) and the A rows of its Jacobian. Only the relaxation part is
//! taken, and only approximately: `J_AA ≈ −(s_i/λ_i) I` per point and mode, with
//! `s_i = Model::stiffness(trA)` at the start of the step, the derivative of the trace's
//! relaxation rate (1 for Oldroyd-B, where it is exact: `−I`). A W-method keeps its order
//! with any J, so the approximation costs only stability margin, never accuracy.
//!
//! **SPD fallback.** Where the method's combination is not admissible (not SPD, or
//! `trA ≥ L²` for the FENE models), the point takes its model's own update from the step's
//! deformation gradient F: Oldroyd-B's exact-in-the-start-frame update
//! [`crate::physics::oldroyd_b::advance_deformed`], the other models the Strang update
//! [`Model::advance_planar_deformed`] (relaxation, `A ← F A Fᵀ`, relaxation), each SPD for
//! any step.

use super::state::Sym2;
use crate::physics::constitutive::{Mode, Model, Rheology};
use crate::physics::oldroyd_b::advance_deformed;

/// The polymer of a hex run (always at least one mode: a Newtonian fluid is one Oldroyd-B
/// mode of modulus 0, as the paper's runs have always carried it).
#[derive(Debug, Clone, PartialEq)]
pub struct Polymer {
    /// The model every mode follows, at its exact Oldroyd-B limit mapped to Oldroyd-B.
    pub model: Model,
    /// The modes.
    pub modes: Vec<Mode>,
}

impl Polymer {
    /// The paper's fluid: one Oldroyd-B mode of fraction `beta` at the reference time.
    pub fn paper(beta: f64) -> Self {
        Self {
            model: Model::OldroydB,
            modes: vec![Mode { beta, ratio: 1.0 }],
        }
    }

    /// The polymer of `rheology` (`None`: the paper's fluid of fraction `beta`).
    pub fn new(rheology: Option<&Rheology>, beta: f64) -> Self {
        match rheology {
            Some(r) if !r.modes.is_empty() => Self {
                model: r.model.effective(),
                modes: r.modes.clone(),
            },
            _ => Self::paper(beta),
        }
    }

    /// Number of modes.
    pub fn n_modes(&self) -> usize {
        self.modes.len()
    }

    /// Whether `A_zz` moves (FENE-P) and is stored.
    pub fn carries_zz(&self) -> bool {
        matches!(self.model, Model::FeneP { .. })
    }

    /// Whether the trace is bounded (FENE): the remesh transfer is then the convex one,
    /// which keeps `trA < L²` (a convex combination of admissible states is admissible).
    pub fn bounded(&self) -> bool {
        matches!(self.model, Model::FeneP { .. } | Model::FeneCr { .. })
    }

    /// `A_zz` of entry `k` of a state (1 when not stored).
    #[inline]
    pub fn zz(zz: &[f64], k: usize) -> f64 {
        zz.get(k).copied().unwrap_or(1.0)
    }

    /// The in-plane polymer stress at each of `n` material points, `Σ_i g_i (c_A A_i − c_I I)`.
    pub fn stress(&self, a: &[Sym2], zz: &[f64]) -> Vec<Sym2> {
        let n = a.len() / self.modes.len();
        let mut out: Vec<Sym2> = Vec::with_capacity(n);
        for (i, m) in self.modes.iter().enumerate() {
            let g = m.modulus();
            for p in 0..n {
                let k = i * n + p;
                let (s, _) = self.model.stress_planar(g, &a[k], Self::zz(zz, k));
                if i == 0 {
                    out.push(s);
                } else {
                    for c in 0..3 {
                        out[p][c] += s[c];
                    }
                }
            }
        }
        out
    }

    /// The relaxation time of entry `k` of a state of `n` points per mode.
    #[inline]
    pub fn lambda(&self, k: usize, n: usize) -> f64 {
        self.modes[k / n].ratio
    }

    /// The A rows' Jacobian of entry `k` at the start state: `−s/λ` (module docs), as `s/λ`.
    pub fn stiffness(&self, k: usize, n: usize, a: &Sym2, zz: f64) -> f64 {
        self.model.stiffness(a[0] + a[2] + zz) / self.lambda(k, n)
    }

    /// Whether a state of entry `k` is admissible ([`Model::admissible_planar`]).
    pub fn admissible(&self, a: &Sym2, zz: f64) -> bool {
        self.model.admissible_planar(a, zz)
    }

    /// The SPD update of entry `k` over a step `h` with deformation gradient `f` and start
    /// gradient `l0` (module docs).
    pub fn fallback(
        &self,
        lambda: f64,
        a: &Sym2,
        zz: f64,
        f: &[[f64; 2]; 2],
        l0: &[[f64; 2]; 2],
        h: f64,
    ) -> Option<(Sym2, f64)> {
        if self.model == Model::OldroydB {
            // In the mode's own time s = t/λ: gradients times λ, the step over λ.
            let ls = [
                [l0[0][0] * lambda, l0[0][1] * lambda],
                [l0[1][0] * lambda, l0[1][1] * lambda],
            ];
            let x = h / lambda;
            return advance_deformed(a, f, &ls, x).map(|v| (v, 1.0 + (zz - 1.0) * (-x).exp()));
        }
        self.model.advance_planar_deformed(lambda, a, zz, f, h)
    }
}
