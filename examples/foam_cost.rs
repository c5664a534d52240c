//! The cost of a foam's step against its number of bubbles (docs/benchmarks.md, "The cost
//! of a foam's step").
//!
//! ```text
//! cargo run --release --example foam_cost -- [h] [steps] [n1 n2 ...]
//! ```
//!
//! Defaults: h = 0.2, 5 steps, 8 16 32 64 bubbles. Each foam is packed as
//! `cases/foam/lognormal32.toml` packs its 32 (log-normal radii, mean 1, cv 0.3, gas
//! fraction 0.4, films of at least 0.2, a square cell, seed 1) in Fig. 5's fluid
//! (β = 1/2, De = 9, N = 10), meshed at h, then stepped `steps` times at a fixed
//! Δt = 1e-3 from t = 0, every step accepted whatever its error estimate: the work of one
//! step (four Stokes stages, the pressure responses, the polymer, the gas), not the
//! number of steps a run needs. One CSV row per foam: bubbles, triangles, the mesh's
//! wall time, the first step's (which also builds the kept systems) and the median of
//! the others.

use foamgrowth::hex::periodic_cell::PeriodicCell;
use foamgrowth::hex::polymer::Polymer;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh};
use foamgrowth::hex::run_cell::RunCell;
use foamgrowth::hex::step::Stepper;
use foamgrowth::physics::gas::GasLaw;
use foamgrowth::physics::packing::{PackingSpec, SizeDistribution};
use foamgrowth::physics::params::Dimensionless;
use std::time::Instant;

type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let h: f64 = args.first().map_or(Ok(0.2), |s| s.parse())?;
    let steps: usize = args.get(1).map_or(Ok(5), |s| s.parse())?;
    let counts: Vec<usize> = if args.len() > 2 {
        args[2..].iter().map(|s| s.parse()).collect::<Result<_, _>>()?
    } else {
        vec![8, 16, 32, 64]
    };
    if steps < 2 {
        return Err("at least two steps (the first is timed apart)".into());
    }
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.5,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    println!("bubbles,triangles,mesh_s,first_step_s,median_step_s");
    for n in counts {
        let foam = PackingSpec {
            bubbles: n,
            sizes: SizeDistribution::LogNormal { mean: 1.0, cv: 0.3 },
            gas_fraction: 0.4,
            min_film: 0.2,
            angle: std::f64::consts::FRAC_PI_2,
            aspect: 1.0,
            seed: 1,
            attempts: 100_000,
        }
        .pack("bubbles")?;
        let case = HexCase {
            fluid,
            cell: CellChoice::Periodic { foam },
            mesh: HexMesh {
                h,
                ..HexMesh::default()
            },
            rheology: None,
        };
        let clock = Instant::now();
        let mesh = PeriodicCell::initial_mesh(&case)?;
        let mesh_s = clock.elapsed().as_secs_f64();
        let triangles = mesh.triangles.len();
        let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
        let polymer = Polymer::new(None, fluid.beta);
        let mut state = PeriodicCell::initial_state(&mesh, &gas, false).with_modes(&polymer);
        let mut stepper = Stepper::<PeriodicCell>::on(mesh, fluid, polymer, &state);
        let scales = stepper.identity_scales(&state)?;
        let (gas0, length) = (stepper.total_gas(), stepper.length_scale());
        stepper.set_reference(gas0, length, scales);
        let mut times = Vec::with_capacity(steps);
        for _ in 0..steps {
            let clock = Instant::now();
            let (next, _) = stepper.step(&state, 1e-3)?;
            stepper.accept(next.t);
            state = next;
            times.push(clock.elapsed().as_secs_f64());
        }
        let first = times[0];
        let mut rest = times[1..].to_vec();
        rest.sort_by(f64::total_cmp);
        let median = rest[rest.len() / 2];
        println!("{n},{triangles},{mesh_s:.3},{first:.3},{median:.3}");
        eprintln!("{n} bubbles: {triangles} triangles, mesh {mesh_s:.2} s, step {first:.2} s then {median:.2} s");
    }
    Ok(())
}
