//! The stiff mode that held a foam's step (docs/foam.md, "The step size of a foam"): the
//! largest eigenvalue of the Jacobian of the step's explicit right-hand side at the state
//! the 2L:1S patch reaches, by power iteration on difference quotients of the flow.
//!
//! ```text
//! cargo run --release --example foam_stiff_mode -- [beta] [h] [t_probe] [block]
//! ```
//!
//! Defaults: β = 1/2 (Fig. 5's fluid, N = 10, De = 9), mesh h = 0.2, t_probe = 0.2. The
//! patch is stepped to t_probe with a plain controller (tol 1e-3), then the power iteration
//! runs on one block of the Jacobian of `(ẋ, Ȧ) = (u, L A + A Lᵀ − (A − I))` (the gas
//! pressures held): `full`, `a` (A in and out, the flow-mediated stretching), `x` (node
//! positions in and out, A held at the material points) or `x-carried` (the same with A
//! carried by the deformation, `A → F A Fᵀ`: the block the periodic cell's step now holds
//! in its Jacobian). Positions are weighted by 1/10 (the cell size), A by 1/(1 + |A|), as
//! in the step's error estimate. Prints the Rayleigh quotient per iteration, then the
//! elements where the converged mode deforms most, with their A and the mode's gradient.

use foamgrowth::geom::sym2::congruence;
use foamgrowth::hex::cell::{self, Cell};
use foamgrowth::hex::periodic_cell::PeriodicCell;
use foamgrowth::hex::polymer::Polymer;
use foamgrowth::hex::run::{CellChoice, HexCase, HexMesh};
use foamgrowth::hex::run_cell::RunCell;
use foamgrowth::hex::state::CellState;
use foamgrowth::hex::step::Stepper;
use foamgrowth::physics::gas::GasLaw;
use foamgrowth::physics::geometry::{Configuration, HexCell};
use foamgrowth::physics::packing::Packing;
use foamgrowth::physics::params::Dimensionless;

type Failure = Box<dyn std::error::Error>;

/// The right-hand side `(u at the nodes, A rates at the material points)` at `s`.
fn rhs(stepper: &mut Stepper<PeriodicCell>, s: &CellState) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let flow = stepper.flow(s)?;
    let jump = PeriodicCell::velocity_jump(&flow.gradient);
    let g = cell::gradients::<PeriodicCell>(stepper.mesh(), &flow.velocity, jump.as_ref());
    let n = g.len();
    let mut fa = Vec::with_capacity(3 * s.a.len());
    for (k, a) in s.a.iter().enumerate() {
        let l = g[k % n];
        let la = [
            [l[0][0] * a[0] + l[0][1] * a[1], l[0][0] * a[1] + l[0][1] * a[2]],
            [l[1][0] * a[0] + l[1][1] * a[1], l[1][0] * a[1] + l[1][1] * a[2]],
        ];
        fa.extend([
            2.0 * la[0][0] - (a[0] - 1.0),
            la[0][1] + la[1][0] - a[1],
            2.0 * la[1][1] - (a[2] - 1.0),
        ]);
    }
    Ok((flow.velocity.iter().flat_map(|v| *v).collect(), fa))
}

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: f64| -> Result<f64, String> {
        args.get(k).map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("argument {} = {s}: {e}", k + 1))
        })
    };
    let (beta, h, t_probe) = (arg(0, 0.5)?, arg(1, 0.2)?, arg(2, 0.2)?);
    let block = args.get(3).map_or("full", String::as_str);
    let (x_in, a_in, carried) = match block {
        "full" => (true, true, false),
        "a" => (false, true, false),
        "x" => (true, false, false),
        "x-carried" => (true, false, true),
        other => return Err(format!("block = {other}: one of full, a, x, x-carried").into()),
    };
    let fluid = Dimensionless {
        de: 9.0,
        beta,
        n: 10.0,
        gamma: f64::INFINITY,
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let patch = Packing::hex_lattice(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0), [1, 1])?;
    let case = HexCase {
        fluid,
        cell: CellChoice::Periodic { foam: patch },
        mesh: HexMesh {
            h,
            ..HexMesh::default()
        },
        rheology: None,
    };
    let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
    let mesh = PeriodicCell::initial_mesh(&case)?;
    let polymer = Polymer::new(None, fluid.beta);
    let mut state = PeriodicCell::initial_state(&mesh, &gas, false).with_modes(&polymer);
    let mut stepper = Stepper::<PeriodicCell>::on(mesh, fluid, polymer, &state);
    let scales = stepper.identity_scales(&state)?;
    let (gas0, length) = (stepper.total_gas(), stepper.length_scale());
    stepper.set_reference(gas0, length, scales);
    let (mut dt, tol) = (1e-3, 1e-3);
    while state.t < t_probe {
        match stepper.step(&state, dt) {
            Ok((new, report)) => {
                if report.error <= tol {
                    state = new;
                    stepper.accept(state.t);
                }
                dt *= 0.9 * (tol / report.error.max(1e-30)).powf(1.0 / 3.0).clamp(0.2, 5.0);
            }
            Err(_) => dt *= 0.5,
        }
    }
    let (f0x, f0a) = rhs(&mut stepper, &state)?;
    let start_mesh = stepper.mesh().clone();
    let (nx, na) = (f0x.len(), f0a.len());
    let wx = 0.1;
    let wa: Vec<f64> = state
        .a
        .iter()
        .flat_map(|a| [1.0 / (1.0 + a[0].abs().max(a[2].abs())); 3])
        .collect();
    let norm = |v: &[f64]| -> f64 {
        let x: f64 = v[..nx].iter().map(|x| (x * wx).powi(2)).sum();
        let a: f64 = v[nx..].iter().zip(&wa).map(|(x, w)| (x * w).powi(2)).sum();
        (x + a).sqrt()
    };
    let mask = |v: &mut [f64]| {
        if !x_in {
            v[..nx].fill(0.0);
        }
        if !a_in {
            v[nx..].fill(0.0);
        }
    };
    println!(
        "block {block}, t = {:.4}, the step's controller at Δt = {dt:.3e}",
        state.t
    );
    // A start vector with every component.
    let mut v: Vec<f64> = (0..nx + na)
        .map(|i| ((i as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5)
        .collect();
    mask(&mut v);
    for it in 0..30 {
        let nv = norm(&v);
        v.iter_mut().for_each(|e| *e /= nv);
        let eps = 1e-6;
        let mut s = state.clone();
        for (k, p) in s.nodes.iter_mut().enumerate() {
            p[0] += eps * v[2 * k];
            p[1] += eps * v[2 * k + 1];
        }
        for (k, a) in s.a.iter_mut().enumerate() {
            for c in 0..3 {
                a[c] += eps * v[nx + 3 * k + c];
            }
        }
        if carried {
            let jump = PeriodicCell::deformation_jump(&state.frame, &s.frame);
            let f = cell::gradients::<PeriodicCell>(&start_mesh, &s.nodes, jump.as_ref());
            let n = f.len();
            for (k, a) in s.a.iter_mut().enumerate() {
                *a = congruence(&f[k % n], a);
            }
        }
        let (fx, fa) = rhs(&mut stepper, &s)?;
        let mut jv: Vec<f64> = fx
            .iter()
            .zip(&f0x)
            .chain(fa.iter().zip(&f0a))
            .map(|(a, b)| (a - b) / eps)
            .collect();
        mask(&mut jv);
        let dot: f64 = v[..nx].iter().zip(&jv[..nx]).map(|(a, b)| a * b * wx * wx).sum::<f64>()
            + v[nx..]
                .iter()
                .zip(&jv[nx..])
                .zip(&wa)
                .map(|((a, b), w)| a * b * w * w)
                .sum::<f64>();
        println!("iteration {it}: |Jv| = {:.4e}, Rayleigh quotient {dot:.4e}", norm(&jv));
        v = jv;
    }
    if x_in {
        let velocity: Vec<[f64; 2]> = v[..nx].chunks(2).map(|c| [c[0], c[1]]).collect();
        let grads = cell::gradients::<PeriodicCell>(&start_mesh, &velocity, None);
        let points = grads.len() / start_mesh.triangles.len();
        let size = |g: &[[f64; 2]; 2]| g.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        let mut elements: Vec<(f64, usize)> = (0..start_mesh.triangles.len())
            .map(|t| (size(&grads[t * points]), t))
            .collect();
        elements.sort_by(|a, b| b.0.total_cmp(&a.0));
        let top = elements[0].0;
        println!("where the mode deforms most (gradient relative to the largest; A at the element's first point):");
        for &(g, t) in elements.iter().take(8) {
            let tri = start_mesh.triangles[t];
            let c = |d: usize| (0..3).map(|k| state.nodes[tri[k]][d]).sum::<f64>() / 3.0;
            let l = grads[t * points].map(|r| r.map(|x| (x / top * 100.0).round() / 100.0));
            let a = state.a[t * points].map(|x| (x * 100.0).round() / 100.0);
            println!(
                "  element {t} at ({:.2}, {:.2}): |∇ξ| {:.2}, ∇ξ {l:?}, A {a:?}",
                c(0),
                c(1),
                g / top
            );
        }
    }
    Ok(())
}
