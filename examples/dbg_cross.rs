use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::model::Collect;
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;
use std::io::Write;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let conf = if a[1] == "2L1S" {
        Configuration::TwoLargeOneSmall
    } else {
        Configuration::OneLargeTwoSmall
    };
    let h: f64 = a[2].parse().unwrap();
    let t_end: f64 = a[3].parse().unwrap();
    let which = &a[4];
    let cell = HexCell::paper(conf, 3.0);
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.5,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let n = Numerics {
        t_end,
        rtol: 1e-3,
        sampling: Sampling::Log { n: 60, t_first: 1e-2 },
        ..Numerics::default()
    };
    let choice = if which == "foam" {
        CellChoice::Periodic {
            foam: Packing::hex_lattice(&cell, [1, 1]).unwrap(),
        }
    } else {
        CellChoice::paper(conf, 3.0)
    };
    let case = HexCase {
        fluid,
        cell: choice,
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology: None,
    };
    let mut obs = Collect::default();
    let t0 = std::time::Instant::now();
    let out = run(&case, &n, &mut obs, None).unwrap();
    eprintln!(
        "{which} {:?} {:.1} s steps {} rejected {}",
        out.status,
        t0.elapsed().as_secs_f64(),
        out.solver.steps,
        out.solver.rejected
    );
    for e in &out.events {
        eprintln!("  {}", e.what);
    }
    let mut f = std::fs::File::create(format!("/tmp/cross_{}_{}_{}.csv", a[1], a[2], which)).unwrap();
    writeln!(f, "t,{}", obs.columns.join(",")).unwrap();
    for (t, r) in obs.t.iter().zip(&obs.rows) {
        writeln!(
            f,
            "{t},{}",
            r.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
        )
        .unwrap();
    }
}
