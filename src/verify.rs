//! Known answers (docs/model.md §6–7) checked against what the code computes.
//!
//! Each function runs one check and returns a [`Check`]: what was measured, the
//! criterion, and whether it holds. The test suite asserts every check
//! (`tests/verification.rs`); `foamgrowth verify` prints them all as the
//! table recorded in `docs/verification.md`, so the documented numbers and the
//! asserted ones come from the same code.
//!
//! [`manufactured`] holds the verification problems of the FEM core (manufactured
//! solutions, the radial bubble) and their refinement tables (`foamgrowth fem-convergence`).

pub mod manufactured;

use crate::case::Case;
use crate::model::numerics::{Numerics, Sampling};
use crate::model::{Collect, RunOutcome, RunStatus};
use crate::ode::{Integrator, Options, StructuredSystem};
use crate::physics::gas::GasLaw;
use crate::physics::geometry::{Configuration, DOMAIN_WEIGHTS, HexCell};
use crate::physics::oldroyd_b::principal_log_rate;
use crate::physics::params::{Dimensionless, Physical};
use crate::radial::cell::RadialCell;
use crate::radial::grid::LagrangianGrid;
use crate::radial::{CirclesCase, Dimension, ShellCase, SpheresCase, closed_form};
use crate::study::observed_order;
use serde::Serialize;

/// The outcome of one check.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Short identifier (also the test name).
    pub id: &'static str,
    /// Where the known answer comes from.
    pub source: &'static str,
    /// What is compared.
    pub what: String,
    /// The measured value (an error, an order, …).
    pub measured: f64,
    /// The criterion, in words (e.g. `< 1e-6`).
    pub criterion: String,
    /// Whether the criterion holds.
    pub passed: bool,
}

impl Check {
    fn below(id: &'static str, source: &'static str, what: impl Into<String>, measured: f64, limit: f64) -> Self {
        Self {
            id,
            source,
            what: what.into(),
            measured,
            criterion: format!("< {limit:e}"),
            passed: measured < limit,
        }
    }
    fn above(id: &'static str, source: &'static str, what: impl Into<String>, measured: f64, limit: f64) -> Self {
        Self {
            id,
            source,
            what: what.into(),
            measured,
            criterion: format!("> {limit}"),
            passed: measured > limit,
        }
    }
}

fn numerics(cells: usize, rtol: f64, t_end: f64) -> Numerics {
    Numerics {
        cells,
        rtol,
        atol: rtol * 1e-3,
        t_end,
        sampling: Sampling::Log { n: 60, t_first: 1e-4 },
        ..Numerics::default()
    }
}

fn run(case: &Case, num: &Numerics) -> (Collect, RunOutcome) {
    let mut c = Collect::default();
    let out = case.run(num, &mut c).expect("a valid case");
    assert!(matches!(out.status, RunStatus::Completed), "{:?}", out.status);
    (c, out)
}

fn spheres(fluid: Dimensionless, volumes: Vec<f64>, reservoir: f64) -> Case {
    Case::Spheres(SpheresCase {
        rheology: Default::default(),
        fluid,
        volumes,
        reservoir,
        elastic_extent: None,
    })
}

/// Table 2 converts to the groups of Table 1 (De = 9, Φ ≈ 0.32; Fig. 10's β = 1/2 gives De = 4.5).
pub fn table1_from_table2() -> Check {
    let p = Physical {
        diffusivity: 10e-12,
        ..Physical::default()
    };
    let d = p.to_dimensionless();
    let d2 = Physical { g: 1e5, ..p }.to_dimensionless();
    let err = [
        (d.de - 9.0).abs(),
        (d.n - 10.0).abs(),
        (d.phi - 8.3 * 370.0 * 10.5e-5).abs(),
        (d2.de - 4.5).abs(),
        (d2.beta - 0.5).abs(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    Check::below(
        "table1_from_table2",
        "Tables 1–2",
        "largest |group − expected| (De, N, Φ; β, De at G τ = μ)",
        err,
        1e-12,
    )
}

/// The unit cell of docs/model.md §4 and the table of final gas areas in docs/model.md §6.
#[allow(clippy::approx_constant)] // 0.3927 is the table's value, not π/8
pub fn unit_cell_table() -> Check {
    let gas = GasLaw::new(0.1, 0.32);
    let mut err: f64 = 0.0;
    for (cfg, table) in [
        (Configuration::TwoLargeOneSmall, [0.5890, 0.3023, 1.3595, 9.8059]),
        (Configuration::OneLargeTwoSmall, [0.3927, 0.2015, 1.5559, 8.4079]),
    ] {
        let c = HexCell::paper(cfg, 3.0);
        let total = gas.equilibrium_total(1.0, c.gas_area(), c.fluid_area());
        let got = [
            c.gas_area(),
            c.gas_fraction(),
            c.fluid_area(),
            gas.final_size(total, c.fluid_area()),
        ];
        for (g, t) in got.iter().zip(table) {
            err = err.max((g - t).abs());
        }
    }
    Check::below(
        "unit_cell_table",
        "docs/model.md §4, §6",
        "largest |computed − tabulated| (gas area, fraction, fluid area, final gas area)",
        err,
        1e-4,
    )
}

/// Newtonian spheres follow the closed form t(V) and end at V∞ = 10 V₀ + 9ΦX.
pub fn newtonian_spheres_closed_form() -> Check {
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.0,
        ..Dimensionless::default()
    };
    let volumes = vec![1.0, 0.4, 0.05];
    let x = 5.0;
    let (c, out) = run(&spheres(fluid, volumes.clone(), x), &numerics(16, 1e-9, 60.0));
    let v0: f64 = volumes.iter().sum();
    let v_inf = 10.0 * v0 + 9.0 * 0.32 * x;
    let mut err: f64 = 0.0;
    for (t, row) in c.t.iter().zip(&c.rows) {
        let v: f64 = row[..3].iter().sum();
        for k in 0..3 {
            err = err.max((row[k] / v - volumes[k] / v0).abs());
        }
        if *t > 0.0 && v_inf - v > 1e-3 * v_inf {
            let t_exact = closed_form::spheres_newtonian_time(v, v0, x, &fluid);
            err = err.max((t_exact - t).abs() / t.max(1e-2));
        }
    }
    let v_end: f64 = out.final_values[..3].iter().sum();
    err = err.max((v_end - v_inf).abs() / v_inf);
    Check::below(
        "newtonian_spheres_closed_form",
        "docs/model.md §7.3",
        "3 spheres, β = 0: largest relative error of t(V), of the volume shares and of V∞ (rtol 1e-9)",
        err,
        1e-6,
    )
}

/// Newtonian circles with the fluid split by circumference follow
/// `a_i = X_i K_i e^τ′/(1 − K_i e^τ′)` and end at the gas-balance state.
pub fn newtonian_circles_closed_form() -> Check {
    let cell = HexCell::paper(Configuration::OneLargeTwoSmall, 3.0);
    let areas = cell.bubble_areas().to_vec();
    let xs = cell.partition_by_circumference().to_vec();
    let weights = DOMAIN_WEIGHTS.to_vec();
    let fluid = Dimensionless {
        de: 9.0,
        ..Dimensionless::default()
    };
    let case = Case::Circles(CirclesCase {
        rheology: Default::default(),
        fluid,
        areas: areas.clone(),
        fluid_areas: xs.clone(),
        weights: weights.clone(),
    });
    let (c, out) = run(&case, &numerics(16, 1e-9, 50.0));
    let mut err: f64 = 0.0;
    for row in &c.rows {
        let tau = closed_form::circles_newtonian_tau(row[0], areas[0], xs[0]);
        let predicted = closed_form::circles_newtonian_areas(tau, &areas, &xs);
        err = err.max((predicted[1] - row[1]).abs() / row[1]);
    }
    let fin = closed_form::circles_newtonian_final(&areas, &xs, &weights, &fluid);
    for k in 0..2 {
        err = err.max((out.final_values[k] - fin[k]).abs() / fin[k]);
    }
    let total = weights[0] * out.final_values[0] + weights[1] * out.final_values[1];
    let a_inf = 10.0 * cell.gas_area() + 9.0 * fluid.phi * cell.fluid_area(); // 8.4079 (docs/model.md §6)
    err = err.max((total - a_inf).abs() / a_inf);
    Check::below(
        "newtonian_circles_closed_form",
        "docs/model.md §6, §7.3",
        "1L:2S circles split by circumference: largest relative error of a_2(a_1), final areas, final gas area 10 a0 + 9ΦA_f = 8.4079",
        err,
        1e-6,
    )
}

/// With the fluid split by area the circles are self-similar: the area ratio never changes.
pub fn circles_split_by_area_self_similar() -> Check {
    let mut err: f64 = 0.0;
    for config in [Configuration::OneLargeTwoSmall, Configuration::TwoLargeOneSmall] {
        let cell = HexCell::paper(config, 3.0);
        let areas = cell.bubble_areas().to_vec();
        let case = Case::Circles(CirclesCase {
            rheology: Default::default(),
            fluid: Dimensionless::default(),
            areas: areas.clone(),
            fluid_areas: cell.partition_by_area().to_vec(),
            weights: DOMAIN_WEIGHTS.to_vec(),
        });
        let (c, _) = run(&case, &numerics(16, 1e-8, 20.0));
        for row in &c.rows {
            err = err.max((row[0] / row[1] - areas[0] / areas[1]).abs() / (areas[0] / areas[1]));
        }
    }
    Check::below(
        "circles_split_by_area_self_similar",
        "paper §4.2, docs/model.md §7.3",
        "largest relative change of a1/a2 (both configurations)",
        err,
        1e-10,
    )
}

/// At t = 0⁺ only the solvent resists (spheres and circles; finite Γ subtracts the capillary term).
pub fn early_growth_rates() -> Check {
    let mut err: f64 = 0.0;
    for &(beta, gamma) in &[(0.0, f64::INFINITY), (0.5, f64::INFINITY), (0.8, 4.0)] {
        let fluid = Dimensionless {
            de: 3.0,
            beta,
            gamma,
            ..Dimensionless::default()
        };
        let t = 1e-6;
        let num = Numerics {
            sampling: Sampling::Times { times: vec![t] },
            ..numerics(32, 1e-10, 2.0 * t)
        };
        let (c, _) = run(&spheres(fluid, vec![1.0, 0.3], 10.0), &num);
        let (c2, _) = run(
            &Case::Circles(CirclesCase {
                rheology: Default::default(),
                fluid,
                areas: vec![3.0],
                fluid_areas: vec![5.0],
                weights: vec![1.0],
            }),
            &num,
        );
        let i = c.t.iter().position(|&x| x == t).expect("sample at t");
        for (k, s0) in [1.0f64, 0.3].into_iter().enumerate() {
            let rate = (c.rows[i][k] / s0).ln() / t;
            let exact = closed_form::initial_relative_rate(Dimension::Sphere, &fluid, s0.cbrt(), None);
            err = err.max((rate - exact).abs() / exact.abs());
        }
        let rate = (c2.rows[i][0] / 3.0).ln() / t;
        let exact = closed_form::initial_relative_rate(
            Dimension::Circle,
            &fluid,
            (3.0 / std::f64::consts::PI).sqrt(),
            Some(5.0),
        );
        err = err.max((rate - exact).abs() / exact.abs());
    }
    Check::below(
        "early_growth_rates",
        "docs/model.md §7.1",
        "largest relative error of ln(s/s0)/t at t = 1e-6 against v̇/v = 3De/(4(1−β)), ȧ/a = De(1 + a0/X)/(1−β) (β = 0, 1/2, 4/5 with Γ = 4)",
        err,
        1e-4,
    )
}

/// The second-order early-time expansion `ln(s/s₀) = σ₀t + ½σ̇₀t² + O(t³)`,
/// which tests the coupling of the polymer stress into the growth law (its
/// sign and its factor) and of the gas balance, independently of the grid
/// tests. At t = 0, A = I, so `d(A_rr − A_θθ)/dt = 2(L_rr − L_θθ) = −2ṡ/(x + s)`
/// and `İ = −2σ₀ ∫ s dx/(x+s)² = −2σ₀ X/(X+s)` (X = ∞ for spheres);
/// `π̇ = −Σ w σ₀ s₀ / (Σ w s₀ + Φ Σ w X)`.
pub fn early_growth_acceleration() -> Check {
    let mut err: f64 = 0.0;
    let (t1, t2) = (5e-3, 1e-2);
    let gas = |fluid: &Dimensionless| GasLaw::new(fluid.pa_over_pg0, fluid.phi);
    // Spheres in unbounded fluid, finite Γ.
    let fluid = Dimensionless {
        de: 3.0,
        beta: 0.5,
        gamma: 20.0,
        ..Dimensionless::default()
    };
    let (v0, x) = ([1.0, 0.3], 10.0);
    let sphere_sigma0: Vec<f64> = v0
        .iter()
        .map(|&v: &f64| closed_form::initial_relative_rate(Dimension::Sphere, &fluid, v.cbrt(), None))
        .collect();
    let pi_dot = -(sphere_sigma0[0] * v0[0] + sphere_sigma0[1] * v0[1]) / (v0[0] + v0[1] + fluid.phi * x);
    let pg_dot = pi_dot / (1.0 - gas(&fluid).pa_over_pg0);
    let num = Numerics {
        cells: 256,
        sampling: Sampling::Times { times: vec![t1, t2] },
        ..numerics(256, 1e-12, t2)
    };
    let (c, _) = run(&spheres(fluid, v0.to_vec(), x), &num);
    for k in 0..2 {
        let (s0, r0) = (v0[k], v0[k].cbrt());
        let resistance = 4.0 / 3.0 * (1.0 - fluid.beta);
        let sigma_dot = (fluid.de * pg_dot
            + 2.0 / 3.0 * fluid.beta * (-2.0 * sphere_sigma0[k])
            + 2.0 / (3.0 * fluid.gamma * r0) * sphere_sigma0[k])
            / resistance;
        let g = |t: f64| {
            let i = c.t.iter().position(|&x| x == t).expect("sample");
            ((c.rows[i][k] / s0).ln() / t - sphere_sigma0[k]) / t
        };
        let a = 2.0 * g(t1) - g(t2); // Richardson: removes the O(t³) term
        err = err.max((a - 0.5 * sigma_dot).abs() / (0.5 * sigma_dot).abs());
    }
    // Circles in annuli, Γ = ∞: the resistance X/(X+a) changes with a too.
    let fluid = Dimensionless {
        de: 3.0,
        beta: 0.6,
        ..Dimensionless::default()
    };
    let (a0, xs, w) = ([3.0, 1.0], [5.0, 4.0], [1.0, 2.0]);
    let sigma0: Vec<f64> = (0..2)
        .map(|k| {
            closed_form::initial_relative_rate(
                Dimension::Circle,
                &fluid,
                (a0[k] / std::f64::consts::PI).sqrt(),
                Some(xs[k]),
            )
        })
        .collect();
    let reservoir = w[0] * xs[0] + w[1] * xs[1];
    let pi_dot =
        -(w[0] * sigma0[0] * a0[0] + w[1] * sigma0[1] * a0[1]) / (w[0] * a0[0] + w[1] * a0[1] + fluid.phi * reservoir);
    let pg_dot = pi_dot / (1.0 - fluid.pa_over_pg0);
    let case = Case::Circles(CirclesCase {
        rheology: Default::default(),
        fluid,
        areas: a0.to_vec(),
        fluid_areas: xs.to_vec(),
        weights: w.to_vec(),
    });
    let (c, _) = run(&case, &num);
    for k in 0..2 {
        let (a, x) = (a0[k], xs[k]);
        let rf = (1.0 - fluid.beta) * x / (x + a);
        let drive = fluid.de; // De P_g at t = 0, Γ = ∞
        let drive_dot = fluid.de * pg_dot + fluid.beta / 2.0 * (-2.0 * sigma0[k] * x / (x + a));
        let rf_dot = -(1.0 - fluid.beta) * x * sigma0[k] * a / ((x + a) * (x + a));
        let sigma_dot = drive_dot / rf - drive * rf_dot / (rf * rf);
        let g = |t: f64| {
            let i = c.t.iter().position(|&x| x == t).expect("sample");
            ((c.rows[i][k] / a).ln() / t - sigma0[k]) / t
        };
        let a2 = 2.0 * g(t1) - g(t2);
        err = err.max((a2 - 0.5 * sigma_dot).abs() / (0.5 * sigma_dot).abs());
    }
    Check::below(
        "early_growth_acceleration",
        "eqs (26), (33)–(35); docs/model.md §7.1",
        "relative error of ½ d(ṡ/s)/dt at t = 0 (from ln(s/s0) at t = 5e-3, 1e-2) against the expansion of the growth law: spheres β = 1/2, Γ = 20; circles β = 0.6",
        err,
        2e-3,
    )
}

/// The models' rate law (shared `principal_log_rate` with `RadialCell`
/// kinematics) integrated for a prescribed bubble history `s = s₀(1 + κt)`.
struct Prescribed {
    cell: RadialCell,
    rate: f64,
}

impl Prescribed {
    fn size(&self, t: f64) -> f64 {
        self.cell.initial_size * (1.0 + self.rate * t)
    }
}

impl StructuredSystem for Prescribed {
    fn len(&self) -> usize {
        1 + 2 * self.cell.grid.len()
    }
    fn couplings_len(&self) -> usize {
        1
    }
    fn couplings(&self, y: &[f64], g: &mut [f64]) {
        g[0] = y[0]; // the clock
    }
    fn local_rhs(&self, y: &[f64], g: &[f64], dy: &mut [f64]) {
        dy[0] = 1.0;
        let s = self.size(g[0]);
        let s_dot = self.cell.initial_size * self.rate;
        for (j, &x) in self.cell.grid.centres.iter().enumerate() {
            let (l_rr, l_tt) = self.cell.stretch_rates(s, s_dot, x);
            dy[1 + 2 * j] = principal_log_rate(y[1 + 2 * j], l_rr);
            dy[2 + 2 * j] = principal_log_rate(y[2 + 2 * j], l_tt);
        }
    }
}

/// The exact A along material lines for prescribed kinematics.
pub fn prescribed_kinematics_stretch() -> Check {
    let mut err: f64 = 0.0;
    for dim in [Dimension::Sphere, Dimension::Circle] {
        let s0 = dim.size(1.0);
        let cell = RadialCell {
            dimension: dim,
            initial_size: s0,
            fluid: Some(10.0),
            grid: LagrangianGrid::new(12, s0, 10.0, false),
        };
        let sys = Prescribed { cell, rate: 4.0 };
        let y0 = vec![0.0; sys.len()];
        let t_end = 2.5;
        let mut it = Integrator::new(
            &sys,
            0.0,
            &y0,
            Options {
                rtol: 1e-10,
                atol: 1e-12,
                ..Options::default()
            },
        )
        .expect("finite");
        while it.t() < t_end {
            it.step(&sys, t_end).expect("step");
        }
        for (j, &x) in sys.cell.grid.centres.iter().enumerate() {
            let lambda = |t: f64| ((sys.size(t) + x) / (s0 + x)).powf(1.0 / dim.d());
            let (a_rr, a_tt) = closed_form::prescribed_stretch(dim, lambda, t_end, 4000);
            err = err.max((it.y()[1 + 2 * j].exp() - a_rr).abs() / a_rr.max(1.0));
            err = err.max((it.y()[2 + 2 * j].exp() - a_tt).abs() / a_tt);
        }
    }
    Check::below(
        "prescribed_kinematics_stretch",
        "docs/model.md §7.4",
        "largest relative error of A_rr, A_θθ against the exact memory integral (s = s0(1 + 4t), t = 2.5, spheres and circles)",
        err,
        1e-8,
    )
}

/// The shell conserves gas to round-off and reaches the gas-only limit.
pub fn shell_gas_conservation_and_limit() -> Vec<Check> {
    let mut gas_err: f64 = 0.0;
    let mut limit_err: f64 = 0.0;
    let mut min_eig = f64::INFINITY;
    for dimension in [Dimension::Sphere, Dimension::Circle] {
        let fluid = Dimensionless {
            de: 4.5,
            beta: 0.5,
            n: 2.0,
            ..Dimensionless::default()
        };
        let x = 8.0;
        let case = Case::Shell(ShellCase {
            rheology: Default::default(),
            fluid,
            dimension,
            radius: 1.0,
            fluid_size: x,
        });
        let (_, out) = run(&case, &numerics(48, 1e-7, 400.0));
        gas_err = gas_err.max(out.invariant("gas_defect").unwrap_or(f64::INFINITY));
        min_eig = min_eig.min(out.invariant("min_eig_a").unwrap_or(f64::NAN));
        let s_inf = 10.0 * dimension.size(1.0) + 9.0 * 0.32 * x;
        let s = out.final_value("size_1").unwrap_or(f64::NAN);
        limit_err = limit_err.max((s - s_inf).abs() / s_inf);
    }
    vec![
        Check::below(
            "shell_gas_conservation",
            "docs/model.md §6",
            "shell (sphere, circle; N = 2, β = 1/2): largest relative error of total gas over all steps",
            gas_err,
            1e-13,
        ),
        Check::above(
            "shell_positive_definite",
            "docs/model.md §6",
            "shell: smallest eigenvalue of A over all cells and steps",
            min_eig,
            0.0,
        ),
        Check::below(
            "shell_gas_limit",
            "docs/model.md §6",
            "shell at t = 400: relative error of s against 10 s0 + 9ΦX",
            limit_err,
            1e-4,
        ),
    ]
}

/// Γ = ∞ spheres are scale-invariant: the volume ratio never changes, for any β.
pub fn spheres_scale_invariance() -> Check {
    let mut err: f64 = 0.0;
    for &(beta, de) in &[(5.0 / 6.0, 1.5), (10.0 / 11.0, 9.0 / 11.0)] {
        let fluid = Dimensionless {
            de,
            beta,
            ..Dimensionless::default()
        };
        let (_, out) = run(&spheres(fluid, vec![1.0, 0.05], 10.0), &numerics(32, 1e-7, 200.0));
        err = err.max((out.final_value("rel_ratio_2").unwrap_or(f64::NAN) - 1.0).abs());
    }
    Check::below(
        "spheres_scale_invariance",
        "docs/fig13.md",
        "|(v2/v1)/(v2⁰/v1⁰) − 1| at t = 200 for v2⁰/v1⁰ = 0.05, β = 5/6 and 10/11",
        err,
        1e-9,
    )
}

/// Finite Γ: the small bubble dissolves (Ostwald ripening), its gas is kept,
/// and the survivor ends in capillary equilibrium De P_g = 2/(ΓR).
pub fn ostwald_ripening() -> Check {
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.0,
        gamma: 2.0,
        ..Dimensionless::default()
    };
    let (_, out) = run(&spheres(fluid, vec![1.0, 0.2], 2.0), &numerics(16, 1e-7, 400.0));
    let dissolved =
        out.events.len() == 1 && out.events[0].what.contains("bubble 2") && out.final_value("size_2") == Some(0.0);
    let pg = out.final_value("pg_1").unwrap_or(f64::NAN);
    let r = out.final_value("radius_1").unwrap_or(f64::NAN);
    let err = (9.0 * pg - 2.0 / (2.0 * r))
        .abs()
        .max(out.invariant("gas_defect").unwrap_or(f64::INFINITY));
    let t = out.events.first().map_or(f64::NAN, |e| e.t);
    let mut c = Check::below(
        "ostwald_ripening",
        "paper §3.3",
        format!(
            "Γ = 2: bubble 2 dissolves (at t = {t:.3}); largest of |De P_g − 2/(ΓR)| of the survivor and the gas error"
        ),
        err,
        1e-4,
    );
    c.passed &= dissolved;
    c
}

/// Equal bubbles stay equal (the monodisperse limit).
pub fn monodisperse_limit() -> Check {
    let fluid = Dimensionless {
        de: 4.5,
        beta: 0.5,
        gamma: 20.0,
        ..Dimensionless::default()
    };
    let (c, _) = run(&spheres(fluid, vec![0.7, 0.7, 0.7], 3.0), &numerics(16, 1e-7, 50.0));
    let err = c
        .rows
        .iter()
        .map(|r| ((r[0] - r[1]).abs().max((r[1] - r[2]).abs())) / r[0])
        .fold(0.0, f64::max);
    Check::below(
        "monodisperse_limit",
        "docs/model.md §6",
        "largest relative difference of the sizes of three equal spheres (β = 1/2, Γ = 20)",
        err,
        1e-13,
    )
}

/// Grid convergence of the large bubble's size at t = 1 (β = 5/6): observed order.
pub fn grid_convergence_order() -> Check {
    let fluid = Dimensionless {
        de: 1.5,
        beta: 5.0 / 6.0,
        ..Dimensionless::default()
    };
    let q = |cells| {
        let num = Numerics {
            sampling: Sampling::Times { times: vec![1.0] },
            ..numerics(cells, 1e-11, 1.0)
        };
        run(&spheres(fluid, vec![1.0, 0.3], 10.0), &num)
            .1
            .final_value("size_1")
            .unwrap_or(f64::NAN)
    };
    let v: Vec<f64> = [16, 32, 64, 128].iter().map(|&m| q(m)).collect();
    let p = [
        observed_order(v[0], v[1], v[2], 2.0),
        observed_order(v[1], v[2], v[3], 2.0),
    ];
    let worst = p.iter().map(|p| p.unwrap_or(0.0)).fold(f64::INFINITY, f64::min);
    Check::above(
        "grid_convergence_order",
        "docs/model.md §7.8",
        format!(
            "spheres, β = 5/6: observed orders of v1(t = 1) from 16–32–64–128 cells: {:.2}, {:.2}",
            p[0].unwrap_or(f64::NAN),
            p[1].unwrap_or(f64::NAN)
        ),
        worst,
        1.8,
    )
}

/// Tolerance convergence: the error falls with rtol and stays within 100 rtol.
pub fn tolerance_convergence() -> Check {
    let fluid = Dimensionless {
        de: 1.5,
        beta: 5.0 / 6.0,
        ..Dimensionless::default()
    };
    let q = |rtol| {
        let num = Numerics {
            sampling: Sampling::Times { times: vec![2.0] },
            ..numerics(24, rtol, 2.0)
        };
        run(&spheres(fluid, vec![1.0, 0.3], 10.0), &num)
            .1
            .final_value("size_1")
            .unwrap_or(f64::NAN)
    };
    let reference = q(1e-12);
    let rtols = [1e-4, 1e-6, 1e-8];
    let errs: Vec<f64> = rtols.iter().map(|&r| ((q(r) - reference) / reference).abs()).collect();
    let ratio = errs.iter().zip(rtols).map(|(e, r)| e / r).fold(0.0, f64::max);
    let mut c = Check::below(
        "tolerance_convergence",
        "docs/model.md §7.8",
        format!(
            "spheres, β = 5/6, v1(t = 2): relative errors {:.1e}, {:.1e}, {:.1e} at rtol 1e-4, 1e-6, 1e-8; largest error/rtol",
            errs[0], errs[1], errs[2]
        ),
        ratio,
        100.0,
    );
    c.passed &= errs[0] > errs[1] && errs[1] > errs[2];
    c
}

/// Run `f`; a check whose run panics (a model that stopped with a diagnostic,
/// for instance) becomes a failed check carrying the message.
fn guarded(id: &'static str, f: impl FnOnce() -> Vec<Check> + std::panic::UnwindSafe) -> Vec<Check> {
    std::panic::catch_unwind(f).unwrap_or_else(|p| {
        let msg = crate::io::output::panic_message(p.as_ref());
        vec![Check {
            id,
            source: "",
            what: format!("the check could not run: {msg}"),
            measured: f64::NAN,
            criterion: "runs".into(),
            passed: false,
        }]
    })
}

/// Every check, in the order of `docs/verification.md`.
pub fn all() -> Vec<Check> {
    let one = |f: fn() -> Check| move || vec![f()];
    let mut v = vec![];
    v.extend(guarded("table1_from_table2", one(table1_from_table2)));
    v.extend(guarded("unit_cell_table", one(unit_cell_table)));
    v.extend(guarded(
        "newtonian_spheres_closed_form",
        one(newtonian_spheres_closed_form),
    ));
    v.extend(guarded(
        "newtonian_circles_closed_form",
        one(newtonian_circles_closed_form),
    ));
    v.extend(guarded(
        "circles_split_by_area_self_similar",
        one(circles_split_by_area_self_similar),
    ));
    v.extend(guarded("early_growth_rates", one(early_growth_rates)));
    v.extend(guarded("early_growth_acceleration", one(early_growth_acceleration)));
    v.extend(guarded(
        "prescribed_kinematics_stretch",
        one(prescribed_kinematics_stretch),
    ));
    v.extend(guarded(
        "shell_gas_conservation_and_limit",
        shell_gas_conservation_and_limit,
    ));
    v.extend(guarded("spheres_scale_invariance", one(spheres_scale_invariance)));
    v.extend(guarded("ostwald_ripening", one(ostwald_ripening)));
    v.extend(guarded("monodisperse_limit", one(monodisperse_limit)));
    v.extend(guarded("grid_convergence_order", one(grid_convergence_order)));
    v.extend(guarded("tolerance_convergence", one(tolerance_convergence)));
    v
}

/// The checks as a Markdown table.
pub fn to_markdown(checks: &[Check]) -> String {
    let mut s = String::from("| check | source | what | measured | criterion | holds |\n|---|---|---|---:|---|---|\n");
    for c in checks {
        s += &format!(
            "| `{}` | {} | {} | {:.3e} | {} | {} |\n",
            c.id,
            c.source,
            c.what.replace('|', "\\|"),
            c.measured,
            c.criterion,
            if c.passed { "yes" } else { "**NO**" }
        );
    }
    s
}
