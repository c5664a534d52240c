//! The hex model with the fluids of `physics::constitutive`: the Oldroyd-B limits of the
//! nonlinear models, identical modes, invariants, checkpoints, and the time order.

mod common;

use common::Crashing;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::model::{CheckpointSpec, Collect, RunOutcome, RunStatus};
use foamgrowth::physics::constitutive::{Mode, Model, Rheology};
use foamgrowth::physics::geometry::Configuration;
use foamgrowth::physics::params::Dimensionless;

const BETA: f64 = 0.5;

fn fluid(n: f64) -> Dimensionless {
    Dimensionless {
        de: 9.0,
        beta: BETA,
        n,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    }
}

/// One mode of `model` at the reference time with the whole β.
fn one(model: Model) -> Option<Rheology> {
    Some(Rheology {
        model,
        modes: vec![Mode { beta: BETA, ratio: 1.0 }],
    })
}

fn case(rheology: Option<Rheology>, n: f64, h: f64) -> HexCase {
    HexCase {
        fluid: fluid(n),
        cell: CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0),
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology,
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
    // The run-time checks of every run: A SPD, gas conserved, the identities.
    assert!(out.invariant("min_eig_a").unwrap() > 0.0, "{:?}", out.invariants);
    assert!(out.invariant("gas_defect").unwrap() < 1e-12, "{:?}", out.invariants);
    assert!(
        out.invariant("identity_defect").unwrap() < 1e-10,
        "{:?}",
        out.invariants
    );
    (out, obs)
}

/// The physical values at the end of a run (not the round-off defects, the step or the
/// element count).
fn finals(out: &RunOutcome) -> Vec<f64> {
    let cols = foamgrowth::hex::run::columns(2);
    [
        "area_1",
        "area_2",
        "area_ratio",
        "pg_1",
        "pg_2",
        "scale",
        "min_eig_a",
        "max_eig_diff",
    ]
    .iter()
    .map(|name| out.final_values[cols.iter().position(|c| c == name).unwrap()])
    .collect()
}

fn largest_relative_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((x - y) / y.abs().max(1e-300)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_oldroyd_b_limits_of_the_nonlinear_models_give_the_oldroyd_b_run() {
    let n = numerics(0.5, 5);
    let (reference, obs0) = go(&case(None, 10.0, 0.16), &n);
    let final0 = &finals(&reference);
    // The exact limits are Oldroyd-B (`Model::effective`): bit for bit.
    for m in [
        Model::Giesekus { alpha: 0.0 },
        Model::PttLinear { epsilon: 0.0 },
        Model::PttExponential { epsilon: 0.0 },
        Model::FeneP { l2: f64::INFINITY },
        Model::FeneCr { l2: f64::INFINITY },
    ] {
        let (out, _) = go(&case(one(m), 10.0, 0.16), &n);
        assert_eq!(out.final_values, reference.final_values, "{m}");
    }
    // Near the limits the nonlinear code paths (generic rate, approximate Jacobian, A_zz for
    // FENE-P) give the Oldroyd-B run to the size of the perturbation.
    for m in [
        Model::Giesekus { alpha: 1e-10 },
        Model::PttLinear { epsilon: 1e-10 },
        Model::PttExponential { epsilon: 1e-10 },
        Model::FeneP { l2: 1e12 },
        Model::FeneCr { l2: 1e12 },
    ] {
        let (out, obs) = go(&case(one(m), 10.0, 0.16), &n);
        let d = largest_relative_difference(&finals(&out), final0);
        eprintln!("{m}: largest relative difference to Oldroyd-B {d:e}");
        assert!(d < 1e-7, "{m}: {d:e}");
        assert_eq!(obs.t, obs0.t);
    }
    // And a real nonlinearity does change the run (the comparison can fail).
    let (out, _) = go(&case(one(Model::FeneP { l2: 10.0 }), 10.0, 0.16), &n);
    assert!(largest_relative_difference(&finals(&out), final0) > 1e-4);
}

#[test]
fn identical_modes_give_the_one_mode_run() {
    let n = numerics(0.5, 5);
    for model in [
        Model::OldroydB,
        Model::Giesekus { alpha: 0.1 },
        Model::FeneP { l2: 100.0 },
    ] {
        let (reference, _) = go(&case(one(model), 10.0, 0.16), &n);
        for k in [2usize, 3] {
            let modes = vec![
                Mode {
                    beta: BETA / k as f64,
                    ratio: 1.0
                };
                k
            ];
            // Their fractions must sum to β exactly for the case to validate.
            let mut c = case(Some(Rheology { model, modes }), 10.0, 0.16);
            c.fluid.beta = c.rheology.as_ref().unwrap().beta();
            let (out, _) = go(&c, &n);
            let d = largest_relative_difference(&finals(&out), &finals(&reference));
            eprintln!("{model}, {k} modes of beta/{k}: largest relative difference {d:e}");
            assert!(d < 1e-9, "{model}, {k} modes: {d:e}");
        }
    }
}

#[test]
fn spectra_and_nonlinear_models_run_with_their_invariants() {
    // Two modes a decade apart, every model, finite and instantaneous diffusion, with a
    // remesh on the way (a coarse mesh and a long enough run).
    let modes = vec![Mode { beta: 0.3, ratio: 1.5 }, Mode { beta: 0.2, ratio: 0.15 }];
    let n = numerics(1.0, 4);
    let (ob, _) = go(
        &case(
            Some(Rheology {
                model: Model::OldroydB,
                modes: modes.clone(),
            }),
            10.0,
            0.2,
        ),
        &n,
    );
    for model in [
        Model::Giesekus { alpha: 0.3 },
        Model::PttLinear { epsilon: 0.2 },
        Model::PttExponential { epsilon: 0.2 },
        Model::FeneP { l2: 20.0 },
        Model::FeneCr { l2: 20.0 },
    ] {
        for diffusion in [10.0, f64::INFINITY] {
            let (out, _) = go(
                &case(
                    Some(Rheology {
                        model,
                        modes: modes.clone(),
                    }),
                    diffusion,
                    0.2,
                ),
                &n,
            );
            eprintln!(
                "{model}, N = {diffusion}: final {:?}, min eig {:?}, peak {:?}",
                out.final_values,
                out.invariant("min_eig_a"),
                out.invariant("peak_eig_diff")
            );
            if diffusion == 10.0 {
                // The models bound the stretch that Oldroyd-B lets grow.
                assert!(out.final_values != ob.final_values, "{model}");
            }
        }
    }
}

#[test]
fn a_multimode_fene_p_run_resumes_from_its_checkpoint_to_the_same_result() {
    let dir = std::env::temp_dir().join(format!("foamgrowth-hex-rheology-cp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let c = case(
        Some(Rheology {
            model: Model::FeneP { l2: 30.0 },
            modes: vec![Mode { beta: 0.3, ratio: 1.0 }, Mode { beta: 0.2, ratio: 0.2 }],
        }),
        10.0,
        0.25,
    );
    let n = numerics(0.2, 5);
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
    let cp = foamgrowth::hex::checkpoint::load(&c, &n, &spec.path).expect("the checkpoint passes its checks");
    assert_eq!(cp.state.a.len(), cp.state.zz.len());
    assert!(!cp.state.zz.is_empty() && cp.state.zz.iter().any(|&z| z != 1.0));
    // The checkpoint belongs to its fluid: another L² is another input.
    let mut other = c.clone();
    other.rheology = Some(Rheology {
        model: Model::FeneP { l2: 40.0 },
        ..c.rheology.clone().unwrap()
    });
    assert!(foamgrowth::hex::checkpoint::load(&other, &n, &spec.path).is_err());
    let mut resumed = Crashing {
        inner: Collect::default(),
        stop_after: usize::MAX,
        spec: spec.clone(),
    };
    let out = run(&c, &n, &mut resumed, Some(cp)).unwrap();
    assert_eq!(
        out.final_values, reference.final_values,
        "the resumed run must end bit for bit the same"
    );
    assert_eq!(resumed.inner.rows, full.rows);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Final bubble areas and area ratio of a run with the fixed step `dt`, no remeshing.
fn fixed_step(rheology: Option<Rheology>, t_end: f64, dt: f64) -> Vec<f64> {
    let mut c = case(rheology, f64::INFINITY, 0.25);
    c.fluid.beta = 0.8;
    if let Some(r) = &mut c.rheology {
        r.modes = vec![Mode { beta: 0.8, ratio: 1.0 }];
    }
    c.mesh.dt_init = dt;
    c.mesh.dt_max = dt;
    c.mesh.remesh = false;
    let n = Numerics {
        rtol: 10.0,
        ..numerics(t_end, 1)
    };
    let (out, obs) = go(&c, &n);
    assert_eq!(out.solver.rejected, 0, "{:?}", out.solver);
    ["area_1", "area_2", "area_ratio"]
        .iter()
        .map(|c| *obs.column(c).unwrap().last().unwrap())
        .collect()
}

#[test]
fn the_time_integration_stays_third_order_for_giesekus_and_fene_p() {
    // The study of tests/hex.rs (β = 4/5, N = ∞) with the nonlinear models: the W-method's
    // order holds for any Jacobian, so the approximate relaxation Jacobian keeps it.
    let dts = [0.012, 0.006, 0.003];
    for model in [
        Model::OldroydB,
        Model::Giesekus { alpha: 0.1 },
        Model::FeneP { l2: 100.0 },
    ] {
        let exact = fixed_step(one(model), 0.12, 0.00075);
        let errors: Vec<f64> = dts
            .iter()
            .map(|&dt| largest_relative_difference(&fixed_step(one(model), 0.12, dt), &exact))
            .collect();
        let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!("{model}: Δt = {dts:?}, errors {errors:?}, observed orders {orders:?}");
        assert!(orders.iter().all(|&p| p > 2.7), "{model}: {orders:?}");
    }
}

#[test]
fn hex_case_files_accept_every_fluid_and_the_paper_fluid_stays_the_paper_run() {
    use foamgrowth::case::Case;
    use foamgrowth::io::case::parse_case;
    const HEX: &str = "model = \"hex\"\n[bubbles]\nlattice = \"2L1S\"\n";
    let hex = |fluid: &str| match parse_case(&format!("{HEX}[fluid]\nN = 10\n{fluid}")) {
        Ok(c) => match c.case {
            Case::Hex(h) => Ok(h),
            _ => panic!("not a hex case"),
        },
        Err(e) => Err(e.to_string()),
    };
    // The paper's fluid, and a model at its exact Oldroyd-B limit: no rheology recorded,
    // so the run (and its records and checkpoints) is the paper's.
    assert_eq!(hex("beta = 0.5\n").unwrap().rheology, None);
    assert_eq!(
        hex("beta = 0.5\nmodel = \"giesekus\"\nalpha = 0\n").unwrap().rheology,
        None
    );
    // A spectrum of a nonlinear model: recorded, with β the sum of the modes.
    let h =
        hex("model = \"fene_p\"\nL2 = 50\nmodes = [{ beta = 0.3, ratio = 1 }, { beta = 0.2, ratio = 0.1 }]\n").unwrap();
    assert_eq!(h.rheology.as_ref().unwrap().modes.len(), 2);
    assert!((h.fluid.beta - 0.5).abs() < 1e-15);
    // Bad input still names the field.
    let e = hex("model = \"fene_p\"\nL2 = 2\nbeta = 0.5\n").unwrap_err();
    assert!(e.contains("fluid.L2"), "{e}");
}
