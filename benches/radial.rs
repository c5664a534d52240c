//! Benchmarks of the 1-D models (issue targets: a two-bubble spheres run to
//! t = 200 at rtol 1e-6 in under 20 ms; the Fig. 13 sweep, 3 fluids × 40
//! initial ratios, in under 2 s on the 2-core machine).
//!
//! Run with `cargo bench --bench radial`; results are recorded in docs/benchmarks.md.

use foamgrowth::case::Case;
use foamgrowth::model::Collect;
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::physics::params::Dimensionless;
use foamgrowth::radial::{ShellCase, SpheresCase};
use rayon::prelude::*;

fn main() {
    divan::main();
}

fn fluid(beta: f64, de: f64) -> Dimensionless {
    Dimensionless {
        de,
        beta,
        ..Dimensionless::default()
    }
}

fn numerics() -> Numerics {
    Numerics {
        t_end: 200.0,
        rtol: 1e-6,
        sampling: Sampling::Log { n: 200, t_first: 1e-3 },
        ..Numerics::default()
    }
}

fn two_spheres(beta: f64, de: f64, ratio: f64) -> Case {
    Case::Spheres(SpheresCase {
        rheology: Default::default(),
        fluid: fluid(beta, de),
        volumes: vec![1.0, ratio],
        reservoir: 10.0,
        elastic_extent: None,
    })
}

/// One two-bubble spheres run to t = 200 at rtol 1e-6, 64 cells per bubble, 200 samples.
#[divan::bench(args = [0.0, 5.0 / 6.0, 10.0 / 11.0])]
fn two_bubble_spheres(beta: f64) {
    let case = two_spheres(beta, 9.0 * (1.0 - beta), 0.3);
    let mut sink = Collect::default();
    divan::black_box(case.run(&numerics(), &mut sink).unwrap());
}

/// The whole Fig. 13 sweep: 3 fluids × 40 initial volume ratios, in parallel.
#[divan::bench(sample_count = 10)]
fn fig13_sweep() {
    let fluids = [(0.0, 9.0), (5.0 / 6.0, 1.5), (10.0 / 11.0, 9.0 / 11.0)];
    let members: Vec<Case> = fluids
        .iter()
        .flat_map(|&(b, d)| (1..=40).map(move |i| two_spheres(b, d, i as f64 / 40.0)))
        .collect();
    let n = numerics();
    let done: usize = members
        .par_iter()
        .map(|c| {
            let mut sink = Collect::default();
            c.run(&n, &mut sink).unwrap().solver.steps
        })
        .sum();
    divan::black_box(done);
}

/// `foamgrowth run cases/paper/fig13.toml`: the case file as shipped (120
/// members, rtol 1e-6, t = 400), with every member's CSV and JSON written.
#[divan::bench(sample_count = 5)]
fn fig13_case_file() {
    use foamgrowth::io::{Input, load_input, output, sweep};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/paper/fig13.toml");
    let Ok(Input::Sweep(s)) = load_input(path) else {
        panic!("fig13.toml is a sweep")
    };
    let dir = std::env::temp_dir().join("foamgrowth-bench-fig13");
    let run = sweep::run_sweep(&s, &dir, &[], &output::model_runner, &|_| {}).unwrap();
    assert!(run.members.iter().all(|m| m.status() == "completed"));
    divan::black_box(run);
}

/// A shell run with diffusion (N = 1, β = 1/2), 64 cells, to t = 200.
#[divan::bench]
fn shell_sphere() {
    let case = Case::Shell(ShellCase {
        rheology: Default::default(),
        fluid: Dimensionless {
            de: 4.5,
            beta: 0.5,
            n: 1.0,
            ..Dimensionless::default()
        },
        dimension: foamgrowth::radial::Dimension::Sphere,
        radius: 1.0,
        fluid_size: 10.0,
    });
    let mut sink = Collect::default();
    divan::black_box(case.run(&numerics(), &mut sink).unwrap());
}
