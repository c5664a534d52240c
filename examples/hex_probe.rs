use foamgrowth::fem::domain::Domain;
use foamgrowth::fem::mesher::{MeshOptions, mesh_domain};
use foamgrowth::hex::state::{HexState, diagnostics};
use foamgrowth::hex::step::Stepper;
use foamgrowth::physics::gas::GasLaw;
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::params::Dimensionless;

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (h, beta, n, t_end, tol) = (args[0], args[1], args[2], args[3], args[4]);
    let fluid = Dimensionless {
        de: 9.0,
        beta,
        n,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let gas = GasLaw::new(0.1, 0.32);
    let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
    let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None).unwrap();
    let mut state = HexState::initial(&mesh, &gas, n.is_infinite());
    let mut st = Stepper::new(mesh, fluid, &state);
    let g0 = st.total_gas();
    let mut dt: f64 = 1e-3;
    let clock = std::time::Instant::now();
    let mut steps = 0;
    let mut next_print = 0.0;
    while state.t < t_end {
        dt = dt.min(t_end - state.t);
        match st.step(&state, dt) {
            Ok((s, rep)) => {
                let fac = (0.9 * (tol / rep.error.max(1e-14)).sqrt()).clamp(0.2, 2.0);
                if rep.error <= tol {
                    st.accept();
                    state = s;
                    steps += 1;
                    if state.t >= next_print {
                        let d = diagnostics(&st.mesh, &state, &gas);
                        println!(
                            "t {:.4} dt {:.2e} a {:.4} {:.4} ratio {:.4} Pg {:.4} {:.4} eps {:.3e} gas {:.2e} minA {:.3e} maxdiff {:.2} defect {:.1e} fluid {:.8}",
                            state.t,
                            dt,
                            d.areas[0],
                            d.areas[1],
                            d.areas[1] / d.areas[0],
                            d.pg[0],
                            d.pg[1],
                            rep.expansion_rate,
                            (d.gas - g0) / g0,
                            d.min_eig_a,
                            d.max_eig_diff,
                            rep.identity_defect,
                            d.fluid_area
                        );
                        next_print = state.t * 1.5 + 0.01;
                    }
                }
                dt *= fac;
            }
            Err(e) => {
                println!("error at t {}: {e}", state.t);
                dt *= 0.25;
                if dt < 1e-10 {
                    break;
                }
            }
        }
    }
    println!("steps {steps} wall {:.2}s", clock.elapsed().as_secs_f64());
}
