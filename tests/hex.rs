//! The hex model end to end on coarse meshes: invariants, symmetry, limits, checkpoints.

mod common;

use common::Crashing;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::model::{CheckpointSpec, Collect, RunOutcome, RunStatus};
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::params::Dimensionless;

fn fluid(de: f64, beta: f64, n: f64) -> Dimensionless {
    Dimensionless {
        de,
        beta,
        n,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    }
}

fn case(cell: CellChoice, fluid: Dimensionless, h: f64) -> HexCase {
    HexCase {
        fluid,
        cell,
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology: None,
    }
}

fn numerics(t_end: f64, n: usize) -> Numerics {
    Numerics {
        t_end,
        rtol: 1e-3,
        sampling: Sampling::Linear { n },
        ..Numerics::default()
    }
}

fn go(c: &HexCase, n: &Numerics) -> (RunOutcome, Collect) {
    let mut obs = Collect::default();
    let out = run(c, n, &mut obs, None).expect("the run starts");
    assert!(matches!(out.status, RunStatus::Completed), "{:?}", out.status);
    (out, obs)
}

#[test]
fn gas_and_the_identities_hold_at_every_step() {
    for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
        let c = case(CellChoice::paper(conf, 3.0), fluid(9.0, 0.5, 10.0), 0.2);
        let (out, obs) = go(&c, &numerics(0.3, 6));
        assert!(out.invariant("gas_defect").unwrap() < 1e-12, "{:?}", out.invariants);
        assert!(
            out.invariant("identity_defect").unwrap() < 1e-10,
            "{:?}",
            out.invariants
        );
        assert!(out.invariant("min_eig_a").unwrap() > 0.0);
        // The bubbles grew and the gas pressure fell.
        let a1 = obs.column("area_1").unwrap();
        let p1 = obs.column("pg_1").unwrap();
        assert!(
            a1.last().unwrap() > &(2.0 * a1[0]) && p1.last().unwrap() < &0.5,
            "{a1:?} {p1:?}"
        );
        // The fluid area is constant up to the time error of the mesh motion.
        let af = obs.column("fluid_area").unwrap();
        assert!(af.iter().all(|v| (v - af[0]).abs() < 1e-4 * af[0]), "{af:?}");
    }
}

#[test]
fn equal_radii_give_equal_bubbles() {
    let cell = CellChoice::Bidisperse {
        cell: HexCell {
            spacing: 3.0,
            r1: 0.7,
            r2: 0.7,
        },
    };
    let (_, obs) = go(&case(cell, fluid(9.0, 0.5, 1.0), 0.15), &numerics(0.2, 4));
    let (a1, a2) = (obs.column("area_1").unwrap(), obs.column("area_2").unwrap());
    let (p1, p2) = (obs.column("pg_1").unwrap(), obs.column("pg_2").unwrap());
    for k in 0..a1.len() {
        assert!(
            (a1[k] - a2[k]).abs() < 2e-3 * a1[k],
            "t index {k}: {} vs {}",
            a1[k],
            a2[k]
        );
        assert!((p1[k] - p2[k]).abs() < 2e-3, "t index {k}: {} vs {}", p1[k], p2[k]);
    }
}

#[test]
fn fast_diffusion_approaches_the_instantaneous_limit() {
    let cell = CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0);
    let (_, fast) = go(&case(cell.clone(), fluid(9.0, 0.0, 1e4), 0.2), &numerics(0.2, 4));
    let (_, inst) = go(&case(cell, fluid(9.0, 0.0, f64::INFINITY), 0.2), &numerics(0.2, 4));
    let (a, b) = (fast.column("area_2").unwrap(), inst.column("area_2").unwrap());
    let rel = (a.last().unwrap() - b.last().unwrap()).abs() / b.last().unwrap();
    assert!(rel < 1e-2, "N = 1e4: {a:?}, N = ∞: {b:?}");
}

#[test]
fn newtonian_runs_depend_on_de_and_n_only_through_the_peclet_number() {
    let cell = CellChoice::paper(Configuration::OneLargeTwoSmall, 3.0);
    let (_, r9) = go(&case(cell.clone(), fluid(9.0, 0.0, 10.0), 0.2), &numerics(0.1, 2));
    let (_, r45) = go(&case(cell, fluid(4.5, 0.0, 5.0), 0.2), &numerics(0.2, 2));
    // Same De·t at each sample.
    let (a, b) = (r9.column("area_ratio").unwrap(), r45.column("area_ratio").unwrap());
    for k in 0..a.len() {
        assert!((a[k] - b[k]).abs() < 1e-3 * a[k], "sample {k}: {} vs {}", a[k], b[k]);
    }
}

#[test]
fn a_killed_run_resumes_from_its_checkpoint_to_the_same_result() {
    let dir = std::env::temp_dir().join(format!("foamgrowth-hex-cp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let c = case(
        CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0),
        fluid(9.0, 0.5, 10.0),
        0.25,
    );
    let n = numerics(0.1, 5);
    let (reference, full) = go(&c, &n);
    let spec = CheckpointSpec {
        path: dir.join("checkpoint.json"),
        every_seconds: 0.0,
    };
    let mut killed = Crashing {
        inner: Collect::default(),
        stop_after: 3,
        spec: spec.clone(),
    };
    assert!(
        run(&c, &n, &mut killed, None).is_err(),
        "the run should have been killed"
    );
    assert!(spec.path.exists());
    let mut resumed = Crashing {
        inner: Collect::default(),
        stop_after: usize::MAX,
        spec: spec.clone(),
    };
    let cp = foamgrowth::hex::checkpoint::load(&c, &n, &spec.path).expect("the checkpoint passes its checks");
    let out = run(&c, &n, &mut resumed, Some(cp)).unwrap();
    assert_eq!(
        out.final_values, reference.final_values,
        "the resumed run must end bit for bit the same"
    );
    assert_eq!(resumed.inner.t, full.t);
    assert_eq!(resumed.inner.rows, full.rows);
    // A checkpoint of a different input is refused.
    let other = numerics(0.2, 5);
    let err = foamgrowth::hex::checkpoint::load(&c, &other, &spec.path).unwrap_err();
    assert!(err.contains("different input"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dense_sample_times_do_not_break_conservation() {
    // Log sampling lands on many close times: the step sequence then has extreme ratios,
    // which must not spoil the BDF2 history (it falls back to backward Euler).
    let c = case(
        CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0),
        fluid(9.0, 0.5, 10.0),
        0.25,
    );
    let n = Numerics {
        sampling: Sampling::Log { n: 40, t_first: 1e-3 },
        ..numerics(0.05, 1)
    };
    let (out, _) = go(&c, &n);
    assert!(out.invariant("gas_defect").unwrap() < 1e-12, "{:?}", out.invariants);
}

#[test]
fn the_monodisperse_cell_and_finite_capillary_numbers_run() {
    // The monodisperse array of ref. [5].
    let mono = CellChoice::Monodisperse {
        spacing: 3.0,
        radius: 1.0,
    };
    let (out, obs) = go(&case(mono, fluid(9.0, 0.5, 1.0), 0.2), &numerics(0.2, 4));
    assert!(out.invariant("gas_defect").unwrap() < 1e-12 && out.invariant("identity_defect").unwrap() < 1e-10);
    let a = obs.column("area_1").unwrap();
    assert!(a.last().unwrap() > &(1.5 * a[0]), "{a:?}");
    // Surface tension slows the small bubble most: with Γ = 2 its growth lags Γ = ∞.
    let cell = CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0);
    let capillary = Dimensionless {
        gamma: 2.0,
        ..fluid(9.0, 0.5, 1.0)
    };
    let (out, with_tension) = go(&case(cell.clone(), capillary, 0.2), &numerics(0.1, 2));
    assert!(out.invariant("gas_defect").unwrap() < 1e-12 && out.invariant("identity_defect").unwrap() < 1e-10);
    let (_, without) = go(&case(cell, fluid(9.0, 0.5, 1.0), 0.2), &numerics(0.1, 2));
    let (s, s0) = (
        with_tension.column("area_1").unwrap(),
        without.column("area_1").unwrap(),
    );
    assert!(s.last().unwrap() < s0.last().unwrap(), "{s:?} vs {s0:?}");
}

/// Final area ratio and bubble areas of a run with the fixed step `dt` (the error test never
/// rejects, and `dt_max = dt_init = dt`), and the number of remeshes.
fn fixed_step(fluid: Dimensionless, t_end: f64, dt: f64) -> (Vec<f64>, usize) {
    let mut c = case(CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0), fluid, 0.25);
    c.mesh.dt_init = dt;
    c.mesh.dt_max = dt;
    c.mesh.remesh = false;
    let n = Numerics {
        rtol: 10.0,
        ..numerics(t_end, 1)
    };
    let (out, obs) = go(&c, &n);
    assert_eq!(out.solver.rejected, 0, "{:?}", out.solver);
    let remeshes = out.events.iter().filter(|e| e.what.starts_with("remeshed")).count();
    let cols = ["area_1", "area_2", "area_ratio"];
    (
        cols.iter().map(|c| *obs.column(c).unwrap().last().unwrap()).collect(),
        remeshes,
    )
}

/// Observed orders `log2(e(2Δt)/e(Δt))` of the largest difference to a reference run.
fn observed_orders(fluid: Dimensionless, t_end: f64, dts: &[f64], reference: f64) -> Vec<f64> {
    let (exact, r0) = fixed_step(fluid, t_end, reference);
    let errors: Vec<f64> = dts
        .iter()
        .map(|&dt| {
            let (v, r) = fixed_step(fluid, t_end, dt);
            assert_eq!(r, r0, "the runs must remesh alike to compare");
            v.iter()
                .zip(&exact)
                .map(|(a, b)| ((a - b) / b).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    eprintln!("Δt = {dts:?}: errors {errors:?}");
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

#[test]
fn the_time_integration_is_third_order() {
    // Kinematics and A alone (N = ∞, the gas pressure follows the geometry): the
    // Runge–Kutta pair's third order, in the viscoelastic fluid whose stress builds up
    // over the run (β = 4/5, the paper's most elastic).
    let orders = observed_orders(fluid(9.0, 0.8, f64::INFINITY), 0.12, &[0.012, 0.006, 0.003], 0.00075);
    eprintln!("N = ∞: observed orders {orders:?}");
    assert!(orders.iter().all(|&p| p > 2.7), "{orders:?}");
    // With diffusion (N = 10): the implicit gas step and the extrapolated stage pressures.
    let orders = observed_orders(fluid(9.0, 0.8, 10.0), 0.12, &[0.012, 0.006, 0.003], 0.00075);
    eprintln!("N = 10: observed orders {orders:?}");
    assert!(orders.iter().all(|&p| p > 2.2), "{orders:?}");
}
