//! A fluid of [`Rheology`] in the homogeneous flows of rheometry: simple shear, uniaxial
//! and planar extension, started from rest at `t = 0` with a constant rate.
//!
//! Units are those of [`super::constitutive`]: rates in 1/τ_ref, times in τ_ref,
//! viscosities in η₀, stresses in η₀/τ_ref. Each mode is integrated by the SPD update of
//! [`super::constitutive::update`] with its own step, `Δt_i = λ_i · 0.005/max(1, λ_i γ̇)`
//! and at most `0.02 λ_i` over the relaxation's stiffness (`Model::stiffness`, large near
//! the FENE bound), the modes being independent when the flow is prescribed; the error is
//! that of the splitting, O(Δt²), and nothing for Oldroyd-B, whose update is exact.
//!
//! | flow | velocity gradient | material functions |
//! |---|---|---|
//! | shear | `L = γ̇ e_x e_y` | `η = σ_xy/γ̇`, `N1 = σ_xx − σ_yy`, `N2 = σ_yy − σ_zz` |
//! | uniaxial | `diag(ε̇, −ε̇/2, −ε̇/2)` | `η_E = (σ_xx − σ_yy)/ε̇` (Trouton: 3η for a Newtonian fluid) |
//! | planar | `diag(ε̇, −ε̇, 0)` | `η_P = (σ_xx − σ_yy)/ε̇` (4η for a Newtonian fluid) |

use super::constitutive::{Mode, Model, Rheology};
use crate::geom::sym2::{IDENTITY, Sym2};

/// A homogeneous flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Simple shear.
    Shear,
    /// Uniaxial extension.
    Uniaxial,
    /// Planar extension.
    Planar,
}

impl Flow {
    /// Every flow, in output order.
    pub const ALL: [Flow; 3] = [Flow::Shear, Flow::Uniaxial, Flow::Planar];

    /// The name in file names and headers.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Shear => "shear",
            Self::Uniaxial => "uniaxial",
            Self::Planar => "planar",
        }
    }

    /// The Newtonian (solvent) coefficient of the viscosity: 1, 3 or 4.
    pub fn trouton(&self) -> f64 {
        match self {
            Self::Shear => 1.0,
            Self::Uniaxial => 3.0,
            Self::Planar => 4.0,
        }
    }

    fn principal_rates(&self, rate: f64) -> [f64; 3] {
        match self {
            Self::Shear => unreachable!("shear has no fixed principal axes"),
            Self::Uniaxial => [rate, -0.5 * rate, -0.5 * rate],
            Self::Planar => [rate, -rate, 0.0],
        }
    }
}

/// The polymer stress of one mode as `[σ_xx, σ_yy, σ_zz, σ_xy]`.
type Stress = [f64; 4];

/// The state of one mode in one flow.
#[derive(Debug, Clone, Copy)]
enum State {
    Planar(Sym2, f64),
    Principal([f64; 3]),
}

struct ModeRun<'a> {
    model: &'a Model,
    mode: &'a Mode,
    flow: Flow,
    rate: f64,
    state: State,
    dt: f64,
}

impl<'a> ModeRun<'a> {
    fn new(model: &'a Model, mode: &'a Mode, flow: Flow, rate: f64) -> Self {
        let state = match flow {
            Flow::Shear => State::Planar(IDENTITY, 1.0),
            _ => State::Principal([1.0; 3]),
        };
        let dt = mode.ratio * 0.005 / (mode.ratio * rate.abs()).max(1.0);
        Self {
            model,
            mode,
            flow,
            rate,
            state,
            dt,
        }
    }

    /// The trace of the state (3 × 3).
    fn trace(&self) -> f64 {
        match self.state {
            State::Planar(a, zz) => a[0] + a[2] + zz,
            State::Principal(a) => a[0] + a[1] + a[2],
        }
    }

    /// Advance by `span` in steps no longer than `self.dt`, nor than `0.02 λ` over the
    /// relaxation's stiffness at the current state, the last one landing on `span`.
    fn advance(&mut self, span: f64) {
        let mut left = span;
        while left > 0.0 {
            let stiff = self.model.stiffness(self.trace()).max(1.0);
            let h = self.dt.min(0.02 * self.mode.ratio / stiff);
            let h = if h >= left { left } else { h };
            left -= h;
            self.state = match self.state {
                State::Planar(a, zz) => {
                    let l = [[0.0, self.rate], [0.0, 0.0]];
                    let (a, zz) = self.model.advance_planar(self.mode.ratio, &a, zz, &l, h);
                    State::Planar(a, zz)
                }
                State::Principal(a) => {
                    let l = self.flow.principal_rates(self.rate);
                    State::Principal(self.model.advance_principal(self.mode.ratio, &a, &l, h))
                }
            };
        }
    }

    fn stress(&self) -> Stress {
        let g = self.mode.modulus();
        match self.state {
            State::Planar(a, zz) => {
                let (s, szz) = self.model.stress_planar(g, &a, zz);
                [s[0], s[2], szz, s[1]]
            }
            State::Principal(a) => {
                let s = self.model.stress_principal(g, &a);
                [s[0], s[1], s[2], 0.0]
            }
        }
    }
}

/// The material functions of one flow at one instant (or at steady state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Viscosity of the flow: η (shear), η_E (uniaxial) or η_P (planar), solvent included.
    pub viscosity: f64,
    /// First normal stress difference σ_xx − σ_yy (shear only; extension: the tensile stress
    /// difference, `η_E ε̇` without the solvent).
    pub n1: f64,
    /// Second normal stress difference σ_yy − σ_zz.
    pub n2: f64,
}

fn response(rheo: &Rheology, flow: Flow, rate: f64, s: &Stress) -> Response {
    let polymer = match flow {
        Flow::Shear => s[3],
        _ => s[0] - s[1],
    };
    Response {
        viscosity: flow.trouton() * rheo.solvent() + polymer / rate,
        n1: s[0] - s[1],
        n2: s[1] - s[2],
    }
}

/// The steady state of `flow` at `rate > 0`, `None` when there is none (the stress still
/// grows after 400 relaxation times of a mode, as Oldroyd-B above the coil–stretch
/// transition `λ ε̇ = 1/2`) or it is not finite.
pub fn steady(rheo: &Rheology, flow: Flow, rate: f64) -> Option<Response> {
    let mut total = [0.0; 4];
    for mode in &rheo.modes {
        let mut run = ModeRun::new(&rheo.model, mode, flow, rate);
        let scale = mode.modulus();
        let mut last = run.stress();
        let mut settled = false;
        // Chunks of λ/max(1, λ γ̇), the time scale of the approach, up to 400 λ in all.
        let per = (mode.ratio * rate.abs()).max(1.0);
        let chunks = (400.0 * per).min(1e6) as usize;
        for _ in 0..chunks {
            run.advance(mode.ratio / per);
            let s = run.stress();
            if !s.iter().all(|v| v.is_finite()) {
                return None;
            }
            let change = s.iter().zip(&last).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let size = s.iter().fold(1e-300 * scale, |m, v| m.max(v.abs()));
            last = s;
            if change <= 1e-13 * size {
                settled = true;
                break;
            }
        }
        if !settled {
            return None;
        }
        for k in 0..4 {
            total[k] += last[k];
        }
    }
    Some(response(rheo, flow, rate, &total))
}

/// Start-up of `flow` at `rate` from rest: the response at each of `times` (increasing, ≥ 0).
pub fn startup(rheo: &Rheology, flow: Flow, rate: f64, times: &[f64]) -> Vec<Response> {
    let mut runs: Vec<ModeRun> = rheo
        .modes
        .iter()
        .map(|m| ModeRun::new(&rheo.model, m, flow, rate))
        .collect();
    let mut t = 0.0;
    times
        .iter()
        .map(|&ti| {
            let mut total = [0.0; 4];
            for run in runs.iter_mut() {
                run.advance(ti - t);
                let s = run.stress();
                for k in 0..4 {
                    total[k] += s[k];
                }
            }
            t = ti.max(t);
            response(rheo, flow, rate, &total)
        })
        .collect()
}

/// `n ≥ 2` logarithmically spaced values from `lo` to `hi`.
pub fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(model: Model, beta: f64, ratio: f64) -> Rheology {
        Rheology {
            model,
            modes: vec![Mode { beta, ratio }],
        }
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    /// Positive root of `y²(y − 1) = c` (c ≥ 0) by Newton from above.
    fn cubic_root(c: f64) -> f64 {
        let mut y = 1.0 + c.cbrt().max(c);
        for _ in 0..200 {
            let f = y * y * (y - 1.0) - c;
            let df = 3.0 * y * y - 2.0 * y;
            y -= f / df;
        }
        y
    }

    #[test]
    fn oldroyd_b_steady_shear_and_extension_closed_forms() {
        // η = η0, N1 = 2 G λ² γ̇², N2 = 0; η_E = 3 η_s + 3 G λ/((1 − 2Wi)(1 + Wi)).
        let r = one(Model::OldroydB, 0.6, 2.0);
        let g = 0.3;
        let s = steady(&r, Flow::Shear, 0.7).unwrap();
        assert!(close(s.viscosity, 1.0, 1e-12), "{s:?}");
        assert!(close(s.n1, 2.0 * g * 4.0 * 0.49, 1e-12) && s.n2.abs() < 1e-12);
        let wi = 0.2 * 2.0;
        let e = steady(&r, Flow::Uniaxial, 0.2).unwrap();
        let want = 3.0 * 0.4 + 3.0 * g * 2.0 / ((1.0 - 2.0 * wi) * (1.0 + wi));
        assert!(close(e.viscosity, want, 1e-11), "{} vs {want}", e.viscosity);
        // Above the coil–stretch transition there is no steady state.
        assert!(steady(&r, Flow::Uniaxial, 0.3).is_none());
    }

    #[test]
    fn oldroyd_b_startup_of_uniaxial_extension_is_exact() {
        // A_xx = (1 − 2Wi e^{(2Wi − 1)t/λ})/(1 − 2Wi), A_yy = (1 + Wi e^{−(1 + Wi)t/λ})/(1 + Wi).
        let (lambda, beta, rate) = (1.5, 0.8, 0.9);
        let r = one(Model::OldroydB, beta, lambda);
        let times = [0.1, 0.5, 1.0, 3.0];
        let wi = lambda * rate;
        for (t, resp) in times.iter().zip(startup(&r, Flow::Uniaxial, rate, &times)) {
            let axx = (1.0 - 2.0 * wi * ((2.0 * wi - 1.0) * t / lambda).exp()) / (1.0 - 2.0 * wi);
            let ayy = (1.0 + wi * (-(1.0 + wi) * t / lambda).exp()) / (1.0 + wi);
            let want = 3.0 * (1.0 - beta) + beta / lambda * (axx - ayy) / rate;
            assert!(
                close(resp.viscosity, want, 1e-12),
                "t {t}: {} vs {want}",
                resp.viscosity
            );
        }
    }

    #[test]
    fn giesekus_steady_shear_closed_form() {
        // Bird, Armstrong & Hassager (1987) §7.3: with χ² = (√(1 + 16α(1−α)Wi²) − 1)/(8α(1−α)Wi²),
        // f = (1 − χ)/(1 + (1 − 2α)χ): η_p/(Gλ) = (1 − f)²/(1 + (1 − 2α) f),
        // Ψ1/(2Gλ²) = f(1 − α f)/(α Wi² (1 − f)), Ψ2/(Gλ²) = −f/Wi².
        for &(alpha, wi) in &[(0.3, 2.0), (0.1, 0.5), (0.5, 7.0)] {
            let (beta, lambda) = (0.9, 1.0);
            let r = one(Model::Giesekus { alpha }, beta, lambda);
            let s = steady(&r, Flow::Shear, wi / lambda).unwrap();
            let w = 8.0 * alpha * (1.0 - alpha) * wi * wi;
            let chi = (((1.0 + 2.0 * w).sqrt() - 1.0) / w).sqrt();
            let f = (1.0 - chi) / (1.0 + (1.0 - 2.0 * alpha) * chi);
            let g = beta / lambda;
            let eta = (1.0 - beta) + g * lambda * (1.0 - f).powi(2) / (1.0 + (1.0 - 2.0 * alpha) * f);
            let psi1 = 2.0 * g * lambda * lambda * f * (1.0 - alpha * f) / (alpha * wi * wi * (1.0 - f));
            let psi2 = -g * lambda * lambda * f / (wi * wi);
            let rate2 = (wi / lambda).powi(2);
            assert!(
                close(s.viscosity, eta, 1e-4),
                "α {alpha} Wi {wi}: η {} vs {eta}",
                s.viscosity
            );
            assert!(close(s.n1, psi1 * rate2, 1e-4), "N1 {} vs {}", s.n1, psi1 * rate2);
            assert!(close(s.n2, psi2 * rate2, 1e-4), "N2 {} vs {}", s.n2, psi2 * rate2);
        }
    }

    #[test]
    fn linear_ptt_and_fene_p_steady_shear_closed_forms() {
        // Both: A_yy-equation gives the cubic y²(y − 1) = 2 c Wi² (c = ε for PTT, 1/L² for
        // FENE-P), η_p = Gλ/y, N1 = 2Gλ²γ̇²/y².
        for &(wi, c) in &[(0.5, 0.1), (3.0, 0.05), (20.0, 0.02)] {
            for model in [Model::PttLinear { epsilon: c }, Model::FeneP { l2: 1.0 / c }] {
                let r = one(model, 0.95, 1.0);
                let s = steady(&r, Flow::Shear, wi).unwrap();
                let y = cubic_root(2.0 * c * wi * wi);
                let g = 0.95;
                assert!(
                    close(s.viscosity, 0.05 + g / y, 1e-4),
                    "{model} Wi {wi}: {} vs {}",
                    s.viscosity,
                    0.05 + g / y
                );
                assert!(close(s.n1, 2.0 * g * wi * wi / (y * y), 1e-4), "{model} Wi {wi}: N1");
                assert!(s.n2.abs() < 1e-8 * s.n1, "{model}: N2 = {}", s.n2);
            }
        }
    }

    #[test]
    fn fene_steady_extension_closed_forms() {
        // FENE-P: A_xx = 1/(f − 2Wi), A_yy = 1/(f + Wi), f = (L² − 3)/(L² − trA);
        // FENE-CR: A_xx = f/(f − 2Wi), A_yy = f/(f + Wi). Solved for f by bisection.
        let l2 = 100.0;
        for &wi in &[0.3, 1.0, 10.0] {
            for cr in [false, true] {
                let trace = |f: f64| {
                    let k = if cr { f } else { 1.0 };
                    k / (f - 2.0 * wi) + 2.0 * k / (f + wi)
                };
                // g(f) = f (L² − tr(f)) − (L² − 3) is increasing on f > 2Wi (and f ≥ 1).
                let (mut lo, mut hi) = ((2.0 * wi).max(1.0) + 1e-14, 1e6);
                for _ in 0..300 {
                    let mid = 0.5 * (lo + hi);
                    let gm = mid * (l2 - trace(mid)) - (l2 - 3.0);
                    if gm > 0.0 { hi = mid } else { lo = mid }
                }
                let f = 0.5 * (lo + hi);
                let k = if cr { f } else { 1.0 };
                let (axx, ayy) = (k / (f - 2.0 * wi), k / (f + wi));
                let g = 0.5;
                let want = 3.0 * 0.5 + g * f * (axx - ayy) / wi;
                let model = if cr { Model::FeneCr { l2 } } else { Model::FeneP { l2 } };
                let e = steady(&one(model, 0.5, 1.0), Flow::Uniaxial, wi).unwrap();
                assert!(
                    close(e.viscosity, want, 2e-4),
                    "{model} Wi {wi}: {} vs {want}",
                    e.viscosity
                );
            }
        }
    }

    #[test]
    fn limits_and_identical_modes() {
        // α → 0, ε → 0, L² → ∞ approach Oldroyd-B; k identical modes of β/k are one mode.
        let ob = steady(&one(Model::OldroydB, 0.7, 1.0), Flow::Shear, 2.0).unwrap();
        let obe = steady(&one(Model::OldroydB, 0.7, 1.0), Flow::Planar, 0.3).unwrap();
        for (model, tol) in [
            (Model::Giesekus { alpha: 1e-7 }, 1e-5),
            (Model::PttLinear { epsilon: 1e-7 }, 1e-5),
            (Model::PttExponential { epsilon: 1e-7 }, 1e-5),
            (Model::FeneP { l2: 1e8 }, 1e-5),
            (Model::FeneCr { l2: 1e8 }, 1e-5),
        ] {
            let s = steady(&one(model, 0.7, 1.0), Flow::Shear, 2.0).unwrap();
            assert!(
                close(s.viscosity, ob.viscosity, tol) && close(s.n1, ob.n1, tol),
                "{model}: {s:?} {ob:?}"
            );
            let e = steady(&one(model, 0.7, 1.0), Flow::Planar, 0.3).unwrap();
            assert!(close(e.viscosity, obe.viscosity, tol), "{model}: {e:?} {obe:?}");
        }
        for model in [Model::Giesekus { alpha: 0.4 }, Model::FeneP { l2: 30.0 }] {
            let single = one(model, 0.6, 0.5);
            let triple = Rheology {
                model,
                modes: vec![Mode { beta: 0.2, ratio: 0.5 }; 3],
            };
            let times = [0.2, 1.0, 4.0];
            for flow in Flow::ALL {
                for (a, b) in startup(&single, flow, 3.0, &times)
                    .iter()
                    .zip(startup(&triple, flow, 3.0, &times))
                {
                    assert!(
                        close(b.viscosity, a.viscosity, 1e-13) && close(b.n1, a.n1, 1e-13),
                        "{model} {flow:?}"
                    );
                }
            }
        }
    }
}
