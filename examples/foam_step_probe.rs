//! Why a foam takes more steps than the hex cell: the step sizes, the macroscopic shear and
//! the one-step error of the 2L:1S lattice run in both cells (docs/foam.md, "The step size
//! of a foam").
//!
//! ```text
//! cargo run --release --example foam_step_probe -- [beta] [h] [t_probe] [tol] [bubbles]
//! ```
//!
//! Defaults: beta = 0.5 (Fig. 5's fluid, N = 10, De = 9), mesh size h = 0.2, t_probe =
//! 0.5, tol = 1e-3. Each cell is stepped from t = 0 to t_probe with a plain controller on
//! the step's own error estimate (no remeshing, no sampling, so that nothing but the
//! estimate chooses the steps), printing one line per accepted step (`step` rows: t, Δt,
//! G12 and G11 − G22 of the flow at the new state), then the error estimate of a single
//! step of Δt = 1e-3 · 2^k, k = 0..7, from the state reached (`probe` rows). With
//! `bubbles` > 0 the foam is instead the log-normal one of `examples/foam_cost.rs` with
//! that many bubbles (the periodic cell alone). Each `step` row also has the Stokes solves
//! the step took (stages, responses and the geometry block's Krylov applications) and its
//! wall time.

use foamgrowth::hex::cell::SymmetryCell;
use foamgrowth::hex::periodic_cell::PeriodicCell;
use foamgrowth::hex::polymer::Polymer;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh};
use foamgrowth::hex::run_cell::RunCell;
use foamgrowth::hex::step::Stepper;
use foamgrowth::physics::gas::GasLaw;
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::{Packing, PackingSpec, SizeDistribution};
use foamgrowth::physics::params::Dimensionless;

type Failure = Box<dyn std::error::Error>;

fn probe<C: RunCell>(name: &str, case: &HexCase, t_probe: f64, tol: f64) -> Result<(), Failure> {
    let gas = GasLaw::new(case.fluid.pa_over_pg0, case.fluid.phi);
    let mesh = C::initial_mesh(case)?;
    let polymer = Polymer::new(None, case.fluid.beta);
    let mut state = C::initial_state(&mesh, &gas, false).with_modes(&polymer);
    let mut stepper = Stepper::<C>::on(mesh, case.fluid, polymer, &state);
    let scales = stepper.identity_scales(&state)?;
    let (gas0, length) = (stepper.total_gas(), stepper.length_scale());
    stepper.set_reference(gas0, length, scales);
    let (mut dt, mut steps, mut rejected) = (1e-3, 0, 0);
    println!("cell,kind,t,dt,g12,g11_minus_g22,error,solves,seconds");
    let _ = stepper.take_solves();
    while state.t < t_probe {
        let clock = std::time::Instant::now();
        match stepper.step(&state, dt) {
            Ok((new, report)) => {
                let seconds = clock.elapsed().as_secs_f64();
                let solves = stepper.take_solves();
                let factor = 0.9 * (tol / report.error.max(1e-30)).powf(1.0 / 3.0).clamp(0.2, 5.0);
                if report.error <= tol {
                    state = new;
                    stepper.accept(state.t);
                    steps += 1;
                    let g = stepper.flow(&state)?.gradient;
                    let _ = stepper.take_solves();
                    println!(
                        "{name},step,{},{dt:e},{:e},{:e},{:e},{solves},{seconds:.3}",
                        state.t,
                        g[0][1],
                        g[0][0] - g[1][1],
                        report.error
                    );
                } else {
                    rejected += 1;
                }
                dt *= factor;
            }
            Err(_) => {
                rejected += 1;
                dt *= 0.5;
            }
        }
    }
    eprintln!(
        "{name}: t = {:.4} after {steps} steps ({rejected} rejected), next dt {dt:.3e}",
        state.t
    );
    for k in 0..8 {
        let h = 1e-3 * 2f64.powi(k);
        match stepper.step(&state, h) {
            Ok((_, report)) => println!("{name},probe,{},{h:e},,,{:e},,", state.t, report.error),
            Err(e) => eprintln!("{name}: a step of {h:e} fails: {e}"),
        }
    }
    Ok(())
}

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: f64| -> Result<f64, String> {
        args.get(k).map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("argument {} = {s}: {e}", k + 1))
        })
    };
    let (beta, h, t_probe, tol) = (arg(0, 0.5)?, arg(1, 0.2)?, arg(2, 0.5)?, arg(3, 1e-3)?);
    let bubbles = arg(4, 0.0)? as usize;
    let conf = Configuration::TwoLargeOneSmall;
    let fluid = Dimensionless {
        de: 9.0,
        beta,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let case = |cell: CellChoice| HexCase {
        fluid,
        cell,
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology: None,
    };
    if bubbles > 0 {
        let foam = PackingSpec {
            bubbles,
            sizes: SizeDistribution::LogNormal { mean: 1.0, cv: 0.3 },
            gas_fraction: 0.4,
            min_film: 0.2,
            angle: std::f64::consts::FRAC_PI_2,
            aspect: 1.0,
            seed: 1,
            attempts: 100_000,
        }
        .pack("bubbles")?;
        return probe::<PeriodicCell>("lognormal", &case(CellChoice::Periodic { foam }), t_probe, tol);
    }
    probe::<SymmetryCell>("hex", &case(CellChoice::paper(conf, 3.0)), t_probe, tol)?;
    let patch = Packing::hex_lattice(&HexCell::paper(conf, 3.0), [1, 1])?;
    probe::<PeriodicCell>("foam", &case(CellChoice::Periodic { foam: patch }), t_probe, tol)?;
    Ok(())
}
