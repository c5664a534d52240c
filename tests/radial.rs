//! Verification of the 1-D models against known answers (SPEC §5–6).

use foamgrowth::model::{Collect, RunStatus};
use foamgrowth::ode::{Integrator, Options, StructuredSystem};
use foamgrowth::physics::geometry::{Configuration, DOMAIN_WEIGHTS, HexCell};
use foamgrowth::physics::oldroyd_b::principal_log_rate;
use foamgrowth::physics::params::Dimensionless;
use foamgrowth::radial::cell::RadialCell;
use foamgrowth::radial::closed_form;
use foamgrowth::radial::grid::LagrangianGrid;
use foamgrowth::radial::*;

fn numerics(cells: usize, rtol: f64, t_end: f64) -> Numerics {
    Numerics { cells, rtol, atol: rtol * 1e-3, t_end, sampling: Sampling::Log { n: 60, t_first: 1e-4 }, ..Numerics::default() }
}

fn run(case: Case, num: &Numerics) -> (Collect, foamgrowth::model::RunOutcome) {
    let mut c = Collect::default();
    let out = case.run(num, &mut c).expect("run");
    assert!(matches!(out.status, RunStatus::Completed), "{:?}", out.status);
    (c, out)
}

fn spheres(fluid: Dimensionless, volumes: Vec<f64>, reservoir: f64) -> Case {
    Case::Spheres(SpheresCase { fluid, volumes, reservoir, elastic_extent: None })
}

#[test]
fn newtonian_spheres_follow_the_closed_form() {
    let fluid = Dimensionless { de: 9.0, beta: 0.0, ..Dimensionless::default() };
    let volumes = vec![1.0, 0.4, 0.05];
    let x = 5.0;
    let (c, out) = run(spheres(fluid, volumes.clone(), x), &numerics(16, 1e-9, 60.0));
    let v0: f64 = volumes.iter().sum();
    let v_inf = 10.0 * v0 + 9.0 * 0.32 * x;
    let mut checked = 0;
    for (t, row) in c.t.iter().zip(&c.rows) {
        let v: f64 = row[..3].iter().sum();
        // every bubble keeps its share (v̇/v is size independent)
        for k in 0..3 {
            assert!((row[k] / v - volumes[k] / v0).abs() < 1e-10);
        }
        if *t > 0.0 && v_inf - v > 1e-3 * v_inf {
            let t_exact = closed_form::spheres_newtonian_time(v, v0, x, &fluid);
            assert!((t_exact - t).abs() < 1e-6 * t.max(1e-2), "t = {t}: closed form {t_exact}");
            checked += 1;
        }
    }
    assert!(checked > 30);
    // Γ = ∞: all the excess gas comes out, P_g → 0, V → 10 V0 + 9ΦX.
    let v_end: f64 = out.final_values[..3].iter().sum();
    assert!((v_end - v_inf).abs() < 1e-6 * v_inf, "{v_end} vs {v_inf}");
    assert!(out.invariant("gas_conservation").unwrap() < 1e-13);
}

#[test]
fn newtonian_circles_with_unequal_split_follow_the_closed_form() {
    // Fluid split by circumference is not self-similar: a_i(τ′) = X_i K_i e^τ′/(1 − K_i e^τ′).
    let cell = HexCell::paper(Configuration::OneLargeTwoSmall, 3.0);
    let areas = cell.bubble_areas().to_vec();
    let xs = cell.partition_by_circumference().to_vec();
    let weights = DOMAIN_WEIGHTS.to_vec();
    let fluid = Dimensionless { de: 9.0, ..Dimensionless::default() };
    let case = Case::Circles(CirclesCase { fluid, areas: areas.clone(), fluid_areas: xs.clone(), weights: weights.clone() });
    let (c, out) = run(case, &numerics(16, 1e-9, 50.0));
    for row in &c.rows {
        let tau = closed_form::circles_newtonian_tau(row[0], areas[0], xs[0]);
        let predicted = closed_form::circles_newtonian_areas(tau, &areas, &xs);
        assert!((predicted[1] - row[1]).abs() < 1e-7 * row[1], "{} vs {}", predicted[1], row[1]);
    }
    let fin = closed_form::circles_newtonian_final(&areas, &xs, &weights, &fluid);
    for k in 0..2 {
        assert!((out.final_values[k] - fin[k]).abs() < 1e-6 * fin[k], "bubble {k}: {} vs {}", out.final_values[k], fin[k]);
    }
    // SPEC §5: the total gas area per domain tends to a∞ = 10 a0 + 9 Φ A_f = 8.4079.
    let total = weights[0] * out.final_values[0] + weights[1] * out.final_values[1];
    assert!((total - 8.4079).abs() < 1e-4, "{total}");
}

#[test]
fn circles_split_by_area_are_self_similar() {
    for config in [Configuration::OneLargeTwoSmall, Configuration::TwoLargeOneSmall] {
        let cell = HexCell::paper(config, 3.0);
        let areas = cell.bubble_areas().to_vec();
        let case = Case::Circles(CirclesCase {
            fluid: Dimensionless::default(),
            areas: areas.clone(),
            fluid_areas: cell.partition_by_area().to_vec(),
            weights: DOMAIN_WEIGHTS.to_vec(),
        });
        let (c, _) = run(case, &numerics(16, 1e-8, 20.0));
        for row in &c.rows {
            assert!((row[0] / row[1] - areas[0] / areas[1]).abs() < 1e-9);
        }
    }
}

#[test]
fn early_growth_rates_are_solvent_limited() {
    // SPEC §6: at t = 0⁺ only the solvent resists; finite Γ subtracts the capillary term.
    for &(beta, gamma) in &[(0.0, f64::INFINITY), (0.5, f64::INFINITY), (0.8, 4.0)] {
        let fluid = Dimensionless { de: 3.0, beta, gamma, ..Dimensionless::default() };
        let t = 1e-6;
        let num = Numerics { sampling: Sampling::Times { times: vec![t] }, ..numerics(32, 1e-10, 2.0 * t) };
        let (c, _) = run(spheres(fluid, vec![1.0, 0.3], 10.0), &num);
        let (c2, _) = run(
            Case::Circles(CirclesCase { fluid, areas: vec![3.0], fluid_areas: vec![5.0], weights: vec![1.0] }),
            &num,
        );
        let i = c.t.iter().position(|&x| x == t).unwrap();
        for k in 0..2 {
            let s0 = [1.0, 0.3][k];
            let rate = (c.rows[i][k] / s0).ln() / t;
            let exact = closed_form::initial_relative_rate(Dimension::Sphere, &fluid, f64::cbrt(s0), None);
            assert!((rate - exact).abs() < 1e-4 * exact.abs(), "sphere β={beta}: {rate} vs {exact}");
        }
        let rate = (c2.rows[i][0] / 3.0).ln() / t;
        let exact = closed_form::initial_relative_rate(Dimension::Circle, &fluid, (3.0 / std::f64::consts::PI).sqrt(), Some(5.0));
        assert!((rate - exact).abs() < 1e-4 * exact.abs(), "circle β={beta}: {rate} vs {exact}");
    }
}

/// The rate law of the models (shared `principal_log_rate` with the kinematics
/// of `RadialCell`) integrated for a prescribed bubble history.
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

#[test]
fn stretch_matches_the_exact_solution_for_prescribed_kinematics() {
    for dim in [Dimension::Sphere, Dimension::Circle] {
        let s0 = dim.size(1.0);
        let cell = RadialCell { dimension: dim, initial_size: s0, fluid: Some(10.0), grid: LagrangianGrid::new(12, s0, 10.0, false) };
        let sys = Prescribed { cell, rate: 4.0 };
        let y0 = vec![0.0; sys.len()];
        let t_end = 2.5;
        let mut it = Integrator::new(&sys, 0.0, &y0, Options { rtol: 1e-10, atol: 1e-12, ..Options::default() }).unwrap();
        while it.t() < t_end {
            it.step(&sys, t_end).unwrap();
        }
        for (j, &x) in sys.cell.grid.centres.iter().enumerate() {
            let lambda = |t: f64| ((sys.size(t) + x) / (s0 + x)).powf(1.0 / dim.d());
            let (a_rr, a_tt) = closed_form::prescribed_stretch(dim, lambda, t_end, 4000);
            let (n_rr, n_tt) = (it.y()[1 + 2 * j].exp(), it.y()[2 + 2 * j].exp());
            assert!((n_rr - a_rr).abs() < 1e-8 * a_rr.max(1.0), "{dim:?} x={x}: A_rr {n_rr} vs {a_rr}");
            assert!((n_tt - a_tt).abs() < 1e-8 * a_tt, "{dim:?} x={x}: A_tt {n_tt} vs {a_tt}");
        }
    }
}

#[test]
fn shell_conserves_gas_to_round_off_and_reaches_the_gas_limit() {
    for dimension in [Dimension::Sphere, Dimension::Circle] {
        let fluid = Dimensionless { de: 4.5, beta: 0.5, n: 2.0, ..Dimensionless::default() };
        let x = 8.0;
        let case = Case::Shell(ShellCase { fluid, dimension, radius: 1.0, fluid_size: x });
        let (_, out) = run(case, &numerics(48, 1e-7, 400.0));
        assert!(out.invariant("gas_conservation").unwrap() < 1e-13, "{:?}", out.invariants);
        assert!(out.invariant("min_eigenvalue_A").unwrap() > 0.0);
        // Γ = ∞: P_g → 0 and s → 10 s0 + 9 Φ X, independent of rheology and diffusivity.
        let s0 = dimension.size(1.0);
        let s_inf = 10.0 * s0 + 9.0 * 0.32 * x;
        let s = out.final_value("size_1").unwrap();
        assert!((s - s_inf).abs() < 1e-4 * s_inf, "{dimension:?}: {s} vs {s_inf}");
    }
}

#[test]
fn infinite_capillary_number_spheres_are_scale_invariant() {
    // With Γ = ∞, eqs (33)–(35) are invariant under x → λx, v → λv: the volume
    // ratio of two bubbles stays at its initial value for any β (docs/fig13.md).
    for &(beta, de) in &[(5.0 / 6.0, 1.5), (10.0 / 11.0, 9.0 / 11.0)] {
        let fluid = Dimensionless { de, beta, ..Dimensionless::default() };
        let (_, out) = run(spheres(fluid, vec![1.0, 0.05], 10.0), &numerics(32, 1e-7, 200.0));
        let r = out.final_value("rel_ratio_2").unwrap();
        assert!((r - 1.0).abs() < 1e-9, "β={beta}: relative ratio {r}");
    }
}

#[test]
fn finite_capillary_number_dissolves_the_small_bubble_and_keeps_its_gas() {
    // Ostwald ripening: with Γ = 2 the small bubble's Laplace pressure exceeds the
    // shared gas pressure once the gas runs down, and it shrinks away.
    let fluid = Dimensionless { de: 9.0, beta: 0.0, gamma: 2.0, ..Dimensionless::default() };
    let (_, out) = run(spheres(fluid, vec![1.0, 0.2], 2.0), &numerics(16, 1e-7, 400.0));
    assert_eq!(out.events.len(), 1, "{:?}", out.events);
    assert!(out.events[0].what.contains("bubble 2"));
    assert_eq!(out.final_value("size_2").unwrap(), 0.0);
    assert!(out.invariant("gas_conservation").unwrap() < 1e-12);
    // Γ finite: equilibrium of the survivor, De P_g = 2/(Γ R).
    let pg = out.final_value("pg_1").unwrap();
    let r = out.final_value("radius_1").unwrap();
    assert!((9.0 * pg - 2.0 / (2.0 * r)).abs() < 1e-4, "P_g {pg}, R {r}");
}

#[test]
fn monodisperse_bubbles_stay_identical() {
    let fluid = Dimensionless { de: 4.5, beta: 0.5, gamma: 20.0, ..Dimensionless::default() };
    let (c, _) = run(spheres(fluid, vec![0.7, 0.7, 0.7], 3.0), &numerics(16, 1e-7, 50.0));
    // Identical to round-off (the difference Jacobian perturbs each bubble's unknowns separately).
    for row in &c.rows {
        assert!((row[0] - row[1]).abs() < 1e-13 * row[0] && (row[1] - row[2]).abs() < 1e-13 * row[0]);
        assert!((row[3] - row[4]).abs() < 1e-13);
    }
}

/// Size of the large bubble at t = 1 for a strongly elastic fluid, where the
/// stress integral controls growth: converges at second order in the grid.
#[test]
fn grid_refinement_converges_at_second_order() {
    let fluid = Dimensionless { de: 1.5, beta: 5.0 / 6.0, ..Dimensionless::default() };
    let q = |cells| {
        let num = Numerics { sampling: Sampling::Times { times: vec![1.0] }, ..numerics(cells, 1e-11, 1.0) };
        let (_, out) = run(spheres(fluid, vec![1.0, 0.3], 10.0), &num);
        out.final_value("size_1").unwrap()
    };
    let v: Vec<f64> = [16, 32, 64, 128].iter().map(|&m| q(m)).collect();
    let e1 = (v[0] - v[1]).abs();
    let e2 = (v[1] - v[2]).abs();
    let e3 = (v[2] - v[3]).abs();
    let (p1, p2) = ((e1 / e2).log2(), (e2 / e3).log2());
    assert!(p1 > 1.7 && p2 > 1.8, "observed orders {p1:.2}, {p2:.2} from {v:?}");
}

#[test]
fn tolerance_refinement_converges() {
    let fluid = Dimensionless { de: 1.5, beta: 5.0 / 6.0, ..Dimensionless::default() };
    let q = |rtol| {
        let num = Numerics { sampling: Sampling::Times { times: vec![2.0] }, ..numerics(24, rtol, 2.0) };
        run(spheres(fluid, vec![1.0, 0.3], 10.0), &num).1.final_value("size_1").unwrap()
    };
    let reference = q(1e-12);
    let errs: Vec<f64> = [1e-4, 1e-6, 1e-8].iter().map(|&r| ((q(r) - reference) / reference).abs()).collect();
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    for (e, r) in errs.iter().zip([1e-4, 1e-6, 1e-8]) {
        assert!(*e < 100.0 * r, "rtol {r}: error {e:e}");
    }
}
