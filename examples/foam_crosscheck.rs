//! The cross-check of docs/foam.md, "Cross-check with the hex cell": a periodic cell holding
//! `copies` primitive patches of the bidisperse hex lattice, run as a foam, against the hex
//! symmetry cell of the same lattice, with the same fluid, element size, tolerance and
//! samples; the largest relative difference of the area ratio over the samples.
//!
//! ```text
//! cargo run --release --example foam_crosscheck -- 2L1S|1L2S [h] [t_end] [beta] [out.csv] [rtol]
//! ```
//!
//! Defaults: h = 0.08 (the paper runs' element size), t_end = 10, β = 1/2 (Fig. 5, De = 9,
//! N = 10, Φ = 0.32, p_a/p_g0 = 0.1, Γ = ∞), rtol = 1e-3, 60 log-spaced samples from
//! t = 0.01. The two runs go on two threads. The CSV holds, per sample, t, the hex and the
//! foam area ratio, their relative difference and both runs' bubble areas.

use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh, run};
use foamgrowth::model::numerics::{Numerics, Sampling};
use foamgrowth::model::{Collect, RunStatus};
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let conf = match args.first().map(String::as_str) {
        Some("2L1S") => Configuration::TwoLargeOneSmall,
        Some("1L2S") => Configuration::OneLargeTwoSmall,
        other => return Err(format!("the first argument is 2L1S or 1L2S, not {other:?}").into()),
    };
    let num = |k: usize, default: f64| -> Result<f64, String> {
        args.get(k).map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("argument {k} = {s}: {e}"))
        })
    };
    let (h, t_end, beta, rtol) = (num(1, 0.08)?, num(2, 10.0)?, num(3, 0.5)?, num(5, 1e-3)?);
    let out = args
        .get(4)
        .cloned()
        .unwrap_or_else(|| format!("foam_crosscheck_{}_{h}.csv", args[0]));
    let cell = HexCell::paper(conf, 3.0);
    let fluid = Dimensionless {
        de: 9.0,
        beta,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let numerics = Numerics {
        t_end,
        rtol,
        sampling: Sampling::Log { n: 60, t_first: 1e-2 },
        ..Numerics::default()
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
    let foam = case(CellChoice::Periodic {
        foam: Packing::hex_lattice(&cell, [1, 1])?,
    });
    let hex = case(CellChoice::paper(conf, 3.0));
    let go = |c: HexCase| {
        let numerics = numerics.clone();
        std::thread::spawn(move || {
            let mut obs = Collect::default();
            let clock = std::time::Instant::now();
            let out = run(&c, &numerics, &mut obs, None).map_err(|e| e.to_string());
            (out, obs, clock.elapsed().as_secs_f64())
        })
    };
    let (foam_run, hex_run) = (go(foam), go(hex));
    let (foam_out, foam_obs, foam_s) = foam_run.join().map_err(|_| "the foam run panicked")?;
    let (hex_out, hex_obs, hex_s) = hex_run.join().map_err(|_| "the hex run panicked")?;
    let (foam_out, hex_out) = (foam_out?, hex_out?);
    for (name, o, s) in [("hex", &hex_out, hex_s), ("foam", &foam_out, foam_s)] {
        let remeshes = o.events.iter().filter(|e| e.what.starts_with("remeshed")).count();
        println!(
            "{name}: {:?}, {s:.1} s, {} steps ({} rejected), {remeshes} remeshes, gas defect {:.1e}, identity defect {:.1e}",
            o.status,
            o.solver.steps,
            o.solver.rejected,
            o.invariant("gas_defect").unwrap_or(f64::NAN),
            o.invariant("identity_defect").unwrap_or(f64::NAN)
        );
    }
    if !matches!(foam_out.status, RunStatus::Completed) || !matches!(hex_out.status, RunStatus::Completed) {
        return Err("a run did not complete".into());
    }
    // The foam lists its bubbles largest first: bubble 1 of the hex cell is the foam's
    // third bubble when it is the small one (2L:1S), its first when it is the large one.
    let (one, two) = if cell.r1 > cell.r2 {
        ("area_1", "area_2")
    } else {
        ("area_3", "area_1")
    };
    let col = |o: &Collect, c: &str| o.column(c).ok_or(format!("no column {c}"));
    let (f1, f2) = (col(&foam_obs, one)?, col(&foam_obs, two)?);
    let (h1, h2) = (col(&hex_obs, "area_1")?, col(&hex_obs, "area_2")?);
    let ratio = |a1: f64, a2: f64| if cell.r2 >= cell.r1 { a2 / a1 } else { a1 / a2 };
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&out)?);
    writeln!(
        csv,
        "t,hex_ratio,foam_ratio,rel_diff,hex_area_1,hex_area_2,foam_area_1,foam_area_2"
    )?;
    let (mut worst, mut at) = (0.0f64, 0.0);
    for k in 0..hex_obs.t.len().min(foam_obs.t.len()) {
        let (rh, rf) = (ratio(h1[k], h2[k]), ratio(f1[k], f2[k]));
        let d = (rf - rh) / rh;
        if d.abs() > worst {
            (worst, at) = (d.abs(), hex_obs.t[k]);
        }
        writeln!(
            csv,
            "{},{rh},{rf},{d:e},{},{},{},{}",
            hex_obs.t[k], h1[k], h2[k], f1[k], f2[k]
        )?;
    }
    let last = hex_obs.t.len().min(foam_obs.t.len()) - 1;
    println!(
        "final area ratio at t = {}: hex {}, foam {}; largest relative difference {worst:.3e} at t = {at} ({out})",
        hex_obs.t[last],
        ratio(h1[last], h2[last]),
        ratio(f1[last], f2[last])
    );
    Ok(())
}
