//! Per-solve cost of the hex model's finite-element operators on the 2L:1S cell at the
//! resolutions the runs use (h = 0.08, the default case, and h = 0.04), split into the
//! phases the solvers report. Used for the before/after tables of docs/benchmarks.md:
//!
//! ```text
//! cargo run --release --example fem_timing -- [repeats] [h ...] [simplicial|supernodal] [seq] [FRAME.vtu ...]
//! ```
//!
//! Each operator is solved once first (pattern analysis and symbolic factorisation),
//! then `repeats` times on the same mesh as a time step does; the median and the
//! smallest time of the repeats are printed (on a shared machine the smallest is the
//! one least disturbed). The polymer stress is a smooth non-trivial field so that the
//! Stokes right-hand side has all its terms. `simplicial`/`supernodal` force faer's
//! factorisation (default: faer's own choice, as the models use), `seq` runs faer
//! sequentially. A `.vtu` argument times writing that frame (and, for a hex cell
//! snapshot, building and writing its foam patch) and compares zlib levels on its arrays.

use foamgrowth::fem::diffusion::{ArcCondition, DiffusionForcing, DiffusionStep, DiffusionSystem, mass_action};
use foamgrowth::fem::domain::Domain;
use foamgrowth::fem::measures;
use foamgrowth::fem::mesher::{MeshOptions, mesh_domain};
use foamgrowth::fem::stokes::{Forcing, StokesInput, StokesParams, StokesSystem, identities};
use foamgrowth::physics::geometry::{Configuration, HexCell};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Time writing the frame `path` (any `.vtu`, e.g. a frame of a run) as the run does,
/// zlib-compressed in blocks of `ZLIB_BLOCK` bytes, and compare the zlib levels on the
/// raw bytes of its arrays.
fn vtu_frame(path: &str) {
    use foamgrowth::io::vtu::{Encoding, ZLIB_BLOCK, read_vtu};
    use std::io::Write as _;
    let grid = read_vtu(std::path::Path::new(path)).expect("a readable .vtu");
    let clock = Instant::now();
    let xml = grid.to_xml_with(Encoding::BinaryZlib);
    let write_ms = 1e3 * clock.elapsed().as_secs_f64();
    let raw = grid.to_xml_with(Encoding::Binary).len();
    println!(
        "{path}: {} points, {} cells; written zlib {} bytes in {write_ms:.1} ms (uncompressed binary {} bytes)",
        grid.points.len(),
        grid.cells.len(),
        xml.len(),
        raw
    );
    if grid.field_data.iter().any(|(n, _)| n == "mirror_lines") {
        let clock = Instant::now();
        let patch = foamgrowth::io::foam::foam_patch(&grid, foamgrowth::io::foam::PATCH_RADIUS).expect("a hex cell");
        let patch_ms = 1e3 * clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let xml = patch.grid.to_xml_with(Encoding::BinaryZlib);
        println!(
            "  its foam patch: {} points, {} cells, built in {patch_ms:.1} ms, written zlib {} bytes in {:.1} ms",
            patch.grid.points.len(),
            patch.grid.cells.len(),
            xml.len(),
            1e3 * clock.elapsed().as_secs_f64()
        );
    }
    let mut bytes: Vec<u8> = grid.points.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    for (_, v) in grid.point_data.iter().chain(&grid.cell_data).chain(&grid.field_data) {
        bytes.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    for (_, v) in &grid.point_vectors {
        bytes.extend(v.iter().flatten().flat_map(|x| x.to_le_bytes()));
    }
    for (name, level) in [
        ("default (6)", flate2::Compression::default()),
        ("fast (1)", flate2::Compression::fast()),
    ] {
        let clock = Instant::now();
        let size: usize = bytes
            .chunks(ZLIB_BLOCK)
            .map(|c| {
                let mut z = flate2::write::ZlibEncoder::new(Vec::new(), level);
                z.write_all(c).expect("write to a Vec");
                z.finish().expect("finish").len()
            })
            .sum();
        println!(
            "  f64 arrays, {} bytes: zlib {name} {size} bytes ({:.1} %) in {:.1} ms",
            bytes.len(),
            100.0 * size as f64 / bytes.len() as f64,
            1e3 * clock.elapsed().as_secs_f64()
        );
    }
}

fn main() {
    use faer::sparse::linalg::SupernodalThreshold;
    let mut all: Vec<String> = std::env::args().skip(1).collect();
    let mut factorization = SupernodalThreshold::AUTO;
    all.retain(|a| match a.as_str() {
        "simplicial" => {
            factorization = SupernodalThreshold::FORCE_SIMPLICIAL;
            false
        }
        "supernodal" => {
            factorization = SupernodalThreshold::FORCE_SUPERNODAL;
            false
        }
        "seq" => {
            faer::set_global_parallelism(faer::Par::Seq);
            false
        }
        _ => true,
    });
    let (frames, args): (Vec<String>, Vec<String>) = all.into_iter().partition(|a| a.ends_with(".vtu"));
    for f in &frames {
        vtu_frame(f);
    }
    if !frames.is_empty() && args.is_empty() {
        return;
    }
    let repeats: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(50);
    let sizes: Vec<f64> = if args.len() > 1 {
        args[1..].iter().filter_map(|a| a.parse().ok()).collect()
    } else {
        vec![0.08, 0.04]
    };
    let params = StokesParams {
        de: 9.0,
        beta: 0.5,
        inv_capillary: 0.0,
    };
    for h in sizes {
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None).expect("mesh");
        let nq = StokesSystem::stress_rule().len();
        let tau: Vec<[f64; 3]> = (0..mesh.triangles.len() * nq)
            .map(|i| {
                let s = (i as f64 * 0.37).sin();
                [0.3 * s, 0.1 * s * s, -0.2 * s]
            })
            .collect();
        let input = StokesInput {
            gas_pressure: &[1.0, 0.8],
            polymer_stress: Some(&tau),
            forcing: Forcing::default(),
        };
        let mut sys = StokesSystem::with_factorization(&mesh, factorization);
        let clock = Instant::now();
        let first = sys.solve(&mesh, &params, &input).expect("stokes");
        let first_ms = 1e3 * clock.elapsed().as_secs_f64();
        let (mut total, mut asm, mut fac, mut sol, mut ids) = (vec![], vec![], vec![], vec![], vec![]);
        let mut eps = 0.0;
        for _ in 0..repeats {
            let clock = Instant::now();
            let s = sys.solve(&mesh, &params, &input).expect("stokes");
            total.push(1e3 * clock.elapsed().as_secs_f64());
            asm.push(1e3 * s.timings.assembly);
            fac.push(1e3 * s.timings.factor);
            sol.push(1e3 * s.timings.solve);
            let clock = Instant::now();
            let id = identities(&mesh, &params, &input, &s);
            ids.push(1e3 * clock.elapsed().as_secs_f64());
            assert!(id.defect() < 1e-9, "identity defect {}", id.defect());
            eps = s.expansion_rate;
        }
        println!(
            "h = {h}: {} triangles, {} Stokes unknowns (+ε), first solve {first_ms:.2} ms, eps = {eps:.15e} (first {:.15e})",
            mesh.triangles.len(),
            sys.n_unknowns(),
            first.expansion_rate
        );
        if let Some((nnz, lnnz)) = sys.sizes() {
            println!("  matrix entries {nnz}, factor entries {lnnz}");
        }
        println!(
            "  stokes again: median {:.3} ms, min {:.3} ms (medians: assembly {:.3}, factor {:.3}, solve {:.3}); identities {:.3} ms",
            median(total.clone()),
            min(&total),
            median(asm),
            median(fac),
            median(sol),
            median(ids)
        );

        let c: Vec<f64> = mesh.nodes.iter().map(|p| 0.32 * (0.5 + 0.3 * p[0].sin())).collect();
        let areas: Vec<f64> = (0..2).map(|b| measures::bubble_area(&mesh, b)).collect();
        let hist_f: Vec<f64> = mass_action(&mesh, &c).iter().map(|v| -v).collect();
        let hist_g: Vec<f64> = (0..2).map(|b| -mesh.bubbles[b].weight * areas[b]).collect();
        let step = DiffusionStep {
            a0: 1.0,
            dt: 0.05,
            diffusivity: 10.0,
            history_fluid: &hist_f,
            history_gas: &hist_g,
            arcs: ArcCondition::Coupled { phi: 0.32, areas },
            forcing: DiffusionForcing::default(),
        };
        let mut dsys = DiffusionSystem::with_factorization(&mesh, factorization);
        dsys.step(&mesh, &step).expect("diffusion");
        let (mut total, mut asm, mut fac, mut sol, mut mass) = (vec![], vec![], vec![], vec![], vec![]);
        let mut pi = 0.0;
        for _ in 0..repeats {
            let clock = Instant::now();
            let r = dsys.step(&mesh, &step).expect("diffusion");
            total.push(1e3 * clock.elapsed().as_secs_f64());
            asm.push(1e3 * r.timings.assembly);
            fac.push(1e3 * r.timings.factor);
            sol.push(1e3 * r.timings.solve);
            pi = r.absolute_pressure[0];
            let clock = Instant::now();
            std::hint::black_box(mass_action(&mesh, &c));
            mass.push(1e3 * clock.elapsed().as_secs_f64());
        }
        println!(
            "  diffusion again: median {:.3} ms, min {:.3} ms (medians: assembly {:.3}, factor {:.3}, solve {:.3}), {} unknowns, pi_1 = {pi:.15e}; mass_action {:.3} ms",
            median(total.clone()),
            min(&total),
            median(asm),
            median(fac),
            median(sol),
            dsys.n_unknowns(),
            median(mass)
        );
    }
}
