use foamgrowth::hex::periodic_cell::PeriodicCell;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::hex::run_cell::{RunCell, remesh_options};
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::model::{CheckpointSpec, Collect, Observer};
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;

struct Obs(Collect, CheckpointSpec);
impl Observer for Obs {
    fn start(&mut self, c: &[String]) -> std::io::Result<()> {
        self.0.start(c)
    }
    fn sample(&mut self, t: f64, v: &[f64]) -> std::io::Result<()> {
        self.0.sample(t, v)
    }
    fn checkpoint(&self) -> Option<CheckpointSpec> {
        Some(self.1.clone())
    }
}

fn main() {
    let t_end: f64 = std::env::args().nth(1).map_or(0.097, |s| s.parse().unwrap());
    let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
    let foam = Packing::hex_lattice(&cell, [1, 1]).unwrap();
    let fluid = Dimensionless {
        de: 9.0,
        beta: 0.5,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let case = HexCase {
        fluid,
        cell: CellChoice::Periodic { foam },
        mesh: HexMesh {
            h: 0.25,
            remesh: std::env::var("RM").is_ok(),
            ..HexMesh::default()
        },
        rheology: None,
    };
    let n = Numerics {
        t_end,
        rtol: 1e-3,
        sampling: Sampling::Linear { n: 5 },
        ..Numerics::default()
    };
    let spec = CheckpointSpec {
        path: "/tmp/dbg_cp.json".into(),
        every_seconds: 1e9,
    };
    let mut obs = Obs(Collect::default(), spec.clone());
    let out = run(&case, &n, &mut obs, None).unwrap();
    eprintln!("{:?}", out.status);
    let cp = foamgrowth::hex::checkpoint::load(&case, &n, &spec.path).unwrap();
    let template = PeriodicCell::initial_mesh(&case).unwrap();
    let mesh = PeriodicCell::restore(&cp.mesh, &template, &cp.state).unwrap();
    eprintln!("min angle {}", mesh.min_angle_deg());
    eprintln!("needs {:?}", PeriodicCell::needs_remesh(&mesh, &remesh_options(&case)));
    eprintln!("initial min angle {}", template.min_angle_deg());
    let r = PeriodicCell::remesh(&mesh, &remesh_options(&case));
    eprintln!("remesh: {:?}", r.as_ref().map(|m| m.triangles.len()));
}
