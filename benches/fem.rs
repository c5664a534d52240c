//! Benchmarks of the 2-D finite-element core: Stokes (Taylor–Hood, with the expansion
//! unknown) and one coupled diffusion step on the 2L:1S hex cell, at three mesh sizes
//! of about 10³, 10⁴ and 10⁵ Stokes unknowns. `first` includes the pattern analysis and
//! the symbolic factorisation; `again` is what a time step on an unchanged mesh costs.
//! Results and the comparison with scikit-fem are in docs/benchmarks.md.

use foamgrowth::fem::diffusion::{ArcCondition, DiffusionForcing, DiffusionStep, DiffusionSystem, mass_action};
use foamgrowth::fem::domain::Domain;
use foamgrowth::fem::measures;
use foamgrowth::fem::mesh::Mesh;
use foamgrowth::fem::mesher::{MeshOptions, mesh_domain};
use foamgrowth::fem::stokes::{Forcing, StokesInput, StokesParams, StokesSystem};
use foamgrowth::physics::geometry::{Configuration, HexCell};

fn main() {
    divan::main();
}

/// Element sizes giving about 1.1e3, 1.1e4 and 1.1e5 Stokes unknowns.
const SIZES: [f64; 3] = [0.15, 0.05, 0.016];

fn mesh(h: f64) -> Mesh {
    let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
    mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None).unwrap()
}

const PARAMS: StokesParams = StokesParams {
    de: 9.0,
    beta: 0.5,
    inv_capillary: 0.0,
};

fn input() -> StokesInput<'static> {
    StokesInput {
        gas_pressure: &[1.0, 0.8],
        polymer_stress: None,
        forcing: Forcing::default(),
    }
}

#[divan::bench(args = SIZES, sample_count = 3, sample_size = 1)]
fn meshing(bencher: divan::Bencher, h: f64) {
    bencher.bench(|| mesh(h));
}

#[divan::bench(args = SIZES, sample_count = 3, sample_size = 1)]
fn stokes_first(bencher: divan::Bencher, h: f64) {
    let m = mesh(h);
    bencher.bench(|| StokesSystem::new(&m).solve(&m, &PARAMS, &input()).unwrap());
}

#[divan::bench(args = SIZES, sample_count = 3, sample_size = 1)]
fn stokes_again(bencher: divan::Bencher, h: f64) {
    let m = mesh(h);
    let mut sys = StokesSystem::new(&m);
    sys.solve(&m, &PARAMS, &input()).unwrap();
    bencher.bench_local(|| sys.solve(&m, &PARAMS, &input()).unwrap());
}

#[divan::bench(args = SIZES, sample_count = 3, sample_size = 1)]
fn diffusion_again(bencher: divan::Bencher, h: f64) {
    let m = mesh(h);
    let c: Vec<f64> = m.nodes.iter().map(|p| 0.32 * (0.5 + 0.3 * p[0].sin())).collect();
    let areas: Vec<f64> = (0..2).map(|b| measures::bubble_area(&m, b)).collect();
    let hist_f: Vec<f64> = mass_action(&m, &c).iter().map(|v| -v).collect();
    let hist_g: Vec<f64> = (0..2).map(|b| -m.bubbles[b].weight * areas[b]).collect();
    let step = DiffusionStep {
        a0: 1.0,
        dt: 0.05,
        diffusivity: 1.0,
        history_fluid: &hist_f,
        history_gas: &hist_g,
        arcs: ArcCondition::Coupled { phi: 0.32, areas },
        forcing: DiffusionForcing::default(),
    };
    let mut sys = DiffusionSystem::new(&m);
    sys.step(&m, &step).unwrap();
    bencher.bench_local(|| sys.step(&m, &step).unwrap());
}
