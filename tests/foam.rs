//! The foam model (the periodic cell of `hex::run`) end to end on coarse meshes: a patch of
//! the hex lattice follows the hex run, the invariants hold at every step, a killed run
//! resumes bit for bit (docs/foam.md).

mod common;

use common::Crashing;
use foamgrowth::hex::cell::SymmetryCell;
use foamgrowth::hex::periodic_cell::PeriodicCell;
use foamgrowth::hex::polymer::Polymer;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::hex::run_cell::RunCell;
use foamgrowth::hex::step::Stepper;
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::model::{CheckpointSpec, Collect, RunOutcome, RunStatus};
use foamgrowth::physics::gas::GasLaw;
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;

/// The fluid of Fig. 5 (β = 1/2).
fn fig5() -> Dimensionless {
    Dimensionless {
        de: 9.0,
        beta: 0.5,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    }
}

fn case(cell: CellChoice, h: f64) -> HexCase {
    HexCase {
        fluid: fig5(),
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

/// The primitive patch of the hex lattice of `conf` (one bubble 1, two bubbles 2).
fn patch(conf: Configuration) -> (CellChoice, HexCell) {
    let cell = HexCell::paper(conf, 3.0);
    let foam = Packing::hex_lattice(&cell, [1, 1]).expect("a valid patch");
    (CellChoice::Periodic { foam }, cell)
}

#[test]
fn a_patch_of_the_lattice_runs_as_the_hex_cell() {
    // A shortened run of the cross-check of docs/foam.md: the same fluid, element size and
    // tolerance; the foam's bubbles of radius r1 and r2 against the hex cell's bubbles 1, 2.
    for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
        let n = numerics(0.3, 6);
        let (foam_cell, cell) = patch(conf);
        let (out, foam) = go(&case(foam_cell, 0.2), &n);
        let (_, hex) = go(&case(CellChoice::paper(conf, 3.0), 0.2), &n);
        assert!(out.invariant("gas_defect").unwrap() < 1e-12, "{:?}", out.invariants);
        assert!(out.invariant("identity_defect").unwrap() < 1e-9, "{:?}", out.invariants);
        assert!(out.invariant("min_eig_a").unwrap() > 0.0);
        // Bubbles are listed largest first; the two copies of bubble 2 stay equal.
        let (one, two) = if cell.r1 > cell.r2 { (1, 2) } else { (3, 1) };
        let other_two = if cell.r1 > cell.r2 { 3 } else { 2 };
        let a1 = foam.column(&format!("area_{one}")).unwrap();
        let a2 = foam.column(&format!("area_{two}")).unwrap();
        let a2b = foam.column(&format!("area_{other_two}")).unwrap();
        let (h1, h2) = (hex.column("area_1").unwrap(), hex.column("area_2").unwrap());
        let mut worst = 0.0f64;
        for k in 0..a1.len() {
            let ratio = |x: f64, y: f64| if cell.r2 >= cell.r1 { y / x } else { x / y };
            let (f, h) = (ratio(a1[k], a2[k]), ratio(h1[k], h2[k]));
            worst = worst.max(((f - h) / h).abs());
            assert!(((a2[k] - a2b[k]) / a2[k]).abs() < 1e-3, "{k}: {} {}", a2[k], a2b[k]);
        }
        eprintln!("{conf:?}: largest relative difference of the area ratio {worst:.3e}");
        assert!(worst < 1e-3, "{conf:?}: {worst:e}");
        // The lattice is hexagonal: every bubble has six neighbours throughout.
        for b in 1..=3 {
            let nb = foam.column(&format!("neighbours_{b}")).unwrap();
            assert!(nb.iter().all(|&k| k == 6.0), "bubble {b}: {nb:?}");
        }
        // The statistics are those of the areas: two sizes in ratio 1 : 2.
        let pd = foam.column("size_polydispersity").unwrap();
        assert!(pd.iter().all(|&p| p > 0.0 && p.is_finite()), "{pd:?}");
    }
}

#[test]
fn a_killed_foam_run_resumes_from_its_checkpoint_to_the_same_result() {
    let dir = std::env::temp_dir().join(format!("foamgrowth-foam-cp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (cell, _) = patch(Configuration::TwoLargeOneSmall);
    let c = case(cell, 0.25);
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
    let cp = foamgrowth::hex::checkpoint::load(&c, &n, &spec.path).expect("the checkpoint passes its checks");
    let mut resumed = Crashing {
        inner: Collect::default(),
        stop_after: usize::MAX,
        spec: spec.clone(),
    };
    let out = run(&c, &n, &mut resumed, Some(cp)).unwrap();
    assert_eq!(out.final_values, reference.final_values, "bit for bit");
    assert_eq!(resumed.inner.rows, full.rows);
    // The foam's checkpoint is refused by the hex cell's case, and the other way round.
    let hex = case(CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0), 0.25);
    assert!(foamgrowth::hex::checkpoint::load(&hex, &n, &spec.path).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_small_bubble_dissolves_and_the_foam_goes_on_with_the_gas_conserved() {
    // Strong tension (Γ = 0.2): the small bubble's gas pressure, 1/(Γ r) above ambient at
    // r = 0.3 against De P_g = 9, pushes its gas into the fluid and on to the large bubble
    // (Ostwald ripening driven hard, so that it happens on a coarse mesh within t = 0.2).
    let dir = std::env::temp_dir().join(format!("foamgrowth-foam-dissolve-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let foam = Packing {
        lattice: [[4.0, 0.0], [0.0, 4.0]],
        centres: vec![[1.0, 1.0], [3.0, 3.0]],
        radii: vec![1.0, 0.3],
    };
    let mut c = case(CellChoice::Periodic { foam }, 0.2);
    c.fluid.gamma = 0.2;
    let n = numerics(0.2, 8);
    let spec = CheckpointSpec {
        path: dir.join("checkpoint.json"),
        every_seconds: 0.0,
    };
    let mut obs = Crashing {
        inner: Collect::default(),
        stop_after: usize::MAX,
        spec: spec.clone(),
    };
    let out = run(&c, &n, &mut obs, None).expect("the run starts");
    assert!(matches!(out.status, RunStatus::Completed), "{:?}", out.status);
    let event = out.events.iter().find(|e| e.what.starts_with("bubble 2 dissolved"));
    let event = event.unwrap_or_else(|| panic!("no dissolution: {:?}", out.events));
    assert!(
        event.what.contains("removed, its gas given to the dissolved field"),
        "{}",
        event.what
    );
    // The total gas (bubbles and the dissolved field) through the removal, at every step.
    assert!(out.invariant("gas_defect").unwrap() < 1e-10, "{:?}", out.invariants);
    let obs = obs.inner;
    let (a1, a2, nb2) = (
        obs.column("area_1").unwrap(),
        obs.column("area_2").unwrap(),
        obs.column("neighbours_2").unwrap(),
    );
    let after: Vec<usize> = (0..obs.t.len()).filter(|&k| obs.t[k] > event.t).collect();
    assert!(!after.is_empty());
    for &k in &after {
        assert_eq!((a2[k], nb2[k]), (0.0, 0.0), "t = {}", obs.t[k]);
        assert!(a1[k] > a1[0], "the large bubble took the gas");
    }
    // One bubble left: a monodisperse foam.
    let pd = obs.column("size_polydispersity").unwrap();
    assert!(after.iter().all(|&k| pd[k] == 0.0), "{pd:?}");
    // The final checkpoint, one bubble short of the case, passes its checks.
    foamgrowth::hex::checkpoint::load(&c, &n, &spec.path).expect("the checkpoint after a dissolution loads");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The error estimate of one step of `probe` from the state that a plain controller on the
/// step's own estimate (tolerance 1e-3, no remeshing) reaches at `t_probe`.
fn one_step_error<C: RunCell>(c: &HexCase, t_probe: f64, probe: f64) -> f64 {
    let gas = GasLaw::new(c.fluid.pa_over_pg0, c.fluid.phi);
    let mesh = C::initial_mesh(c).expect("a mesh");
    let polymer = Polymer::new(None, c.fluid.beta);
    let mut state = C::initial_state(&mesh, &gas, false).with_modes(&polymer);
    let mut stepper = Stepper::<C>::on(mesh, c.fluid, polymer, &state);
    let scales = stepper.identity_scales(&state).expect("the identities' scales");
    let (gas0, length) = (stepper.total_gas(), stepper.length_scale());
    stepper.set_reference(gas0, length, scales);
    let (mut dt, tol) = (1e-3, 1e-3);
    while state.t < t_probe {
        match stepper.step(&state, dt) {
            Ok((new, report)) => {
                if report.error <= tol {
                    state = new;
                    stepper.accept(state.t);
                }
                dt *= 0.9 * (tol / report.error.max(1e-30)).powf(1.0 / 3.0).clamp(0.2, 5.0);
            }
            Err(_) => dt *= 0.5,
        }
    }
    stepper.step(&state, probe).expect("the probe step").1.error
}

#[test]
fn the_foam_steps_like_the_hex_cell_once_its_films_stretch() {
    // docs/foam.md, "The step size of a foam": without the geometry's block in the step's
    // Jacobian the patch's films, free to turn, held the step at the edge of stability
    // once they stretched; at mesh h = 0.4 and t = 0.2 one step of 0.032 then had an error
    // estimate of 5.0e-2 against the hex cell's 3.5e-4 (with the block: 8.0e-4).
    let (foam, _) = patch(Configuration::TwoLargeOneSmall);
    let hex = one_step_error::<SymmetryCell>(
        &case(CellChoice::paper(Configuration::TwoLargeOneSmall, 3.0), 0.4),
        0.2,
        0.032,
    );
    let periodic = one_step_error::<PeriodicCell>(&case(foam, 0.4), 0.2, 0.032);
    eprintln!("one step of 0.032 at t = 0.2: hex {hex:.3e}, foam {periodic:.3e}");
    assert!(hex > 0.0 && periodic > 0.0);
    assert!(periodic < 5.0 * hex, "hex {hex:e}, foam {periodic:e}");
}
