//! Known answers of the 1-D models (docs/model.md §7), used by the tests and the report.

use super::cell::Dimension;
use crate::physics::gas::GasLaw;
use crate::physics::params::Dimensionless;

/// Newtonian spheres with Γ = ∞: every bubble has `v̇/v = (3/4) De P_g`, so the
/// total volume V obeys one ODE with P_g from (26), whose solution is
///
/// ```text
/// t(V) = 4(1 − r_a) / (3 De r_a V∞) · [ Y ln(V/V₀) − (V∞ + Y) ln((V∞ − V)/(V∞ − V₀)) ],   Y = ΦX.
/// ```
///
/// Returns the time at which the total volume reaches `v` (`v0 ≤ v < V∞`).
pub fn spheres_newtonian_time(v: f64, v0: f64, reservoir: f64, fluid: &Dimensionless) -> f64 {
    let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
    let ra = fluid.pa_over_pg0;
    let y = fluid.phi * reservoir;
    let v_inf = gas.final_size(gas.equilibrium_total(1.0, v0, reservoir), reservoir);
    4.0 * (1.0 - ra) / (3.0 * fluid.de * ra * v_inf)
        * (y * (v / v0).ln() - (v_inf + y) * ((v_inf - v) / (v_inf - v0)).ln())
}

/// Newtonian circles with Γ = ∞ in annuli of fluid area X_i: with
/// `τ′ = ∫ De P_g dt`, `a_i = X_i K_i e^{τ′} / (1 − K_i e^{τ′})`, `K_i = a_i⁰/(X_i + a_i⁰)`.
pub fn circles_newtonian_areas(tau: f64, areas: &[f64], fluid_areas: &[f64]) -> Vec<f64> {
    areas
        .iter()
        .zip(fluid_areas)
        .map(|(&a0, &x)| {
            let k = a0 / (x + a0) * tau.exp();
            x * k / (1.0 - k)
        })
        .collect()
}

/// τ′ at which bubble `i` reaches area `a` (inverse of [`circles_newtonian_areas`]).
pub fn circles_newtonian_tau(a: f64, a0: f64, x: f64) -> f64 {
    ((a / (x + a)) / (a0 / (x + a0))).ln()
}

/// Final areas of Newtonian circles (Γ = ∞): the τ′ at which the gas balance
/// gives P_g = 0, found by bisection (the weighted total area increases with τ′).
pub fn circles_newtonian_final(areas: &[f64], fluid_areas: &[f64], weights: &[f64], fluid: &Dimensionless) -> Vec<f64> {
    let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
    let bubbles: f64 = areas.iter().zip(weights).map(|(a, w)| a * w).sum();
    let reservoir: f64 = fluid_areas.iter().zip(weights).map(|(x, w)| x * w).sum();
    let target = gas.final_size(gas.equilibrium_total(1.0, bubbles, reservoir), reservoir);
    let total = |tau: f64| {
        circles_newtonian_areas(tau, areas, fluid_areas)
            .iter()
            .zip(weights)
            .map(|(a, w)| a * w)
            .sum::<f64>()
    };
    // τ′ is bounded by the first bubble to fill its annulus: K_i e^{τ′} < 1.
    let tau_max = areas
        .iter()
        .zip(fluid_areas)
        .map(|(&a0, &x)| ((x + a0) / a0).ln())
        .fold(f64::INFINITY, f64::min);
    let (mut lo, mut hi) = (0.0, tau_max);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if total(mid) < target { lo = mid } else { hi = mid }
    }
    circles_newtonian_areas(0.5 * (lo + hi), areas, fluid_areas)
}

/// Relative growth rate `ṡ/s` at t = 0⁺ (A = I, P_g = 1): only the solvent
/// resists. Spheres in unbounded fluid (`fluid = None`): `(3/(4(1−β)))(De − 2/(ΓR))`;
/// circles in an annulus X: `(De − 1/(ΓR))(1 + a₀/X)/(1−β)`.
pub fn initial_relative_rate(dimension: Dimension, fluid: &Dimensionless, radius: f64, fluid_size: Option<f64>) -> f64 {
    let d = dimension.d();
    let s0 = dimension.size(radius);
    let drive = fluid.de - (d - 1.0) * fluid.inv_capillary() / radius;
    let geometric = fluid_size.map_or(1.0, |x| 1.0 + s0 / x);
    drive * geometric / (dimension.viscous_coefficient() * (1.0 - fluid.beta))
}

/// The exact configuration tensor along a material line for prescribed
/// kinematics `λ(t) = r/r₀` (docs/model.md §7.4): with `p = −2(d−1)` for `A_rr` and
/// `p = 2` for `A_θθ`,
///
/// ```text
/// A(t) = e^{−t} λ(t)^p + ∫₀ᵗ e^{−(t−t′)} (λ(t)/λ(t′))^p dt′,
/// ```
///
/// evaluated with composite Simpson quadrature on `n` (even) intervals.
pub fn prescribed_stretch(dimension: Dimension, lambda: impl Fn(f64) -> f64, t: f64, n: usize) -> (f64, f64) {
    let n = n + n % 2;
    let d = dimension.d();
    let lt = lambda(t);
    let a = |p: f64| {
        let f = |tp: f64| (-(t - tp)).exp() * (lt / lambda(tp)).powf(p);
        let h = t / n as f64;
        let mut s = f(0.0) + f(t);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        (-t).exp() * lt.powf(p) + s * h / 3.0
    };
    (a(-2.0 * (d - 1.0)), a(2.0))
}
