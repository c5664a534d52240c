use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::model::Collect;
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;

fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (gamma, r, h, t_end) = (a[0], a[1], a[2], a[3]);
    let foam = Packing {
        lattice: [[4.0, 0.0], [0.0, 4.0]],
        centres: vec![[1.0, 1.0], [3.0, 3.0]],
        radii: vec![1.0, r],
    };
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.5,
        n: 10.0,
        gamma,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let case = HexCase {
        fluid,
        cell: CellChoice::Periodic { foam },
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology: None,
    };
    let n = Numerics {
        t_end,
        rtol: 1e-3,
        sampling: Sampling::Linear { n: 20 },
        ..Numerics::default()
    };
    let mut obs = Collect::default();
    let t0 = std::time::Instant::now();
    let out = run(&case, &n, &mut obs, None).unwrap();
    eprintln!(
        "{:?} {:.1} s steps {}",
        out.status,
        t0.elapsed().as_secs_f64(),
        out.solver.steps
    );
    for e in &out.events {
        eprintln!("  {:.4} {}", e.t, e.what);
    }
    eprintln!(
        "{:?}",
        out.invariants
            .iter()
            .map(|i| (i.name.clone(), i.max_abs))
            .collect::<Vec<_>>()
    );
    let (a1, a2, p2) = (
        obs.column("area_1").unwrap(),
        obs.column("area_2").unwrap(),
        obs.column("pg_2").unwrap(),
    );
    for k in 0..obs.t.len() {
        eprintln!("t {:.3} a1 {:.5} a2 {:.5} pg2 {:.4}", obs.t[k], a1[k], a2[k], p2[k]);
    }
}
