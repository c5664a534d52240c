//! Verification problems for the FEM core: manufactured solutions and the radial bubble.
//! (Here, above the models, because the radial bubble is checked against the 1-D
//! `circles` growth law of `radial::cell`.)
//!
//! Each function meshes a domain at element size `h`, solves, and returns error norms
//! against the exact solution, so that [`crate::study`]-style tables give observed orders.
//!
//! * [`stokes_manufactured`] — the hex cell (2L:1S, d = 3) with an exact flow
//!   `u = ε₀ x + ∇⊥ψ`, `ψ = ℓ_CD ℓ_EA ℓ_AB s(x)` (each ℓ vanishes on one mirror line, so
//!   `u − ε₀x` is tangent to all three), a smooth pressure and polymer stress. Body
//!   force, divergence and the traction on every side come from the exact fields
//!   through [`Jet`]s. Exercises the slip elimination on the 0°, 30° and 120° lines,
//!   the curved traction arcs and the expansion unknown. Taylor–Hood expects O(h³) in
//!   the velocity L² norm, O(h²) in its H¹ seminorm and in the pressure L² norm.
//! * [`diffusion_manufactured`] — the same cell, `c = 1 + g(x) q₁(x) q₂(x)` with
//!   `q_i = |x − O_i|² − R_i²` zero on the arcs (so the arc values are the constants
//!   Henry's law imposes), a source and mirror fluxes; P2 expects O(h³) and O(h²).
//! * [`radial_bubble`] — a bubble in a wedge of an annulus with a free outer arc and a
//!   radial polymer stress: the growth rate against the 1-D `circles` growth law
//!   ([`RadialCell::relative_growth_rate`]), which is exact for this flow.

use crate::fem::basis::ElementValues;
use crate::fem::diffusion::{ArcCondition, DiffusionForcing, DiffusionStep, DiffusionSystem};
use crate::fem::domain::{Domain, Point};
use crate::fem::jet::Jet;
use crate::fem::measures;
use crate::fem::mesh::Mesh;
use crate::fem::mesher::{MeshOptions, mesh_domain};
use crate::fem::quadrature;
use crate::fem::stokes::{Forcing, StokesInput, StokesParams, StokesSystem};
use crate::physics::geometry::{Configuration, HexCell};
use crate::physics::params::Dimensionless;
use crate::radial::cell::{Dimension, RadialCell};
use crate::radial::grid::LagrangianGrid;
use std::f64::consts::PI;

/// Errors of one manufactured-solution solve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Errors {
    /// Requested element size.
    pub h: f64,
    /// Unknowns of the linear system.
    pub unknowns: usize,
    /// ‖u − u_h‖ in L².
    pub l2: f64,
    /// |u − u_h| in the H¹ seminorm.
    pub h1: f64,
    /// ‖P − P_h‖ in L² (Stokes), or 0.
    pub pressure_l2: f64,
    /// |ε − ε_h| (Stokes), or 0.
    pub expansion: f64,
}

fn hex_mesh(h: f64) -> Mesh {
    let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
    mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None).expect("the hex cell meshes")
}

/// Exact Stokes fields of the manufactured problem.
struct StokesExact {
    eps: f64,
    de: f64,
    beta: f64,
}

impl StokesExact {
    fn lines(&self) -> [([f64; 2], f64); 3] {
        let s3 = 3f64.sqrt();
        // ℓ = g·x − c on the lines CD (y = 0), EA (through O1 at 30°), AB.
        [([0.0, 1.0], 0.0), ([-0.5, 0.5 * s3], 0.0), ([0.5 * s3, 0.5], 1.5 * s3)]
    }

    /// Velocity components as jets.
    fn velocity(&self, p: Point) -> [Jet; 2] {
        let (x, y) = Jet::variables(p);
        let l: Vec<Jet> = self.lines().iter().map(|(g, c)| x * g[0] + y * g[1] - *c).collect();
        let e = (y * 0.3).exp() * 0.2;
        let s = x.cos() * e;
        let sx = -(x.sin() * e);
        let sy = s * 0.3;
        let prod = l[0] * l[1] * l[2];
        let mut psi_x = prod * sx;
        let mut psi_y = prod * sy;
        for k in 0..3 {
            let others = l[(k + 1) % 3] * l[(k + 2) % 3] * s;
            let g = self.lines()[k].0;
            psi_x = psi_x + others * g[0];
            psi_y = psi_y + others * g[1];
        }
        [x * self.eps + psi_y, y * self.eps - psi_x]
    }

    fn pressure(&self, p: Point) -> Jet {
        let (x, y) = Jet::variables(p);
        x.sin() * (y * 0.5).cos() + 0.3
    }

    /// Polymer stress β(A − I) as jets (xx, xy, yy).
    fn polymer(&self, p: Point) -> [Jet; 3] {
        let (x, y) = Jet::variables(p);
        [
            (x + y).sin() * (0.3 * self.beta),
            x.cos() * (0.2 * self.beta),
            (y * 2.0).sin() * (0.1 * self.beta),
        ]
    }

    fn stress(&self, p: Point) -> [[f64; 2]; 2] {
        let u = self.velocity(p);
        let pr = self.pressure(p).v;
        let t = self.polymer(p);
        let mu = 1.0 - self.beta;
        let exx = u[0].g[0];
        let eyy = u[1].g[1];
        let exy = 0.5 * (u[0].g[1] + u[1].g[0]);
        [
            [-self.de * pr + 2.0 * mu * exx + t[0].v, 2.0 * mu * exy + t[1].v],
            [2.0 * mu * exy + t[1].v, -self.de * pr + 2.0 * mu * eyy + t[2].v],
        ]
    }

    /// f = −∇·σ.
    fn body_force(&self, p: Point) -> [f64; 2] {
        let u = self.velocity(p);
        let pr = self.pressure(p);
        let t = self.polymer(p);
        let mu = 1.0 - self.beta;
        // ∇·(2μE) = μ(Δu + ∇(∇·u))
        let div_grad = [
            u[0].h[0][0] + u[1].h[1][0], // ∂x(∇·u)
            u[0].h[0][1] + u[1].h[1][1], // ∂y(∇·u)
        ];
        let div_sigma = [
            -self.de * pr.g[0] + mu * (u[0].laplacian() + div_grad[0]) + t[0].g[0] + t[1].g[1],
            -self.de * pr.g[1] + mu * (u[1].laplacian() + div_grad[1]) + t[1].g[0] + t[2].g[1],
        ];
        [-div_sigma[0], -div_sigma[1]]
    }
}

/// L² and H¹ errors of a P2 field (`values` at the nodes) against `exact` (value and gradient).
fn p2_errors(mesh: &Mesh, values: &[f64], exact: &dyn Fn(Point) -> (f64, [f64; 2])) -> (f64, f64) {
    let rule = quadrature::triangle(6);
    let (mut l2, mut h1) = (0.0, 0.0);
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for q in 0..rule.len() {
            let (mut v, mut g) = (0.0, [0.0; 2]);
            for k in 0..6 {
                v += ev.p2[q][k] * values[tri[k]];
                g[0] += ev.grad[q][k][0] * values[tri[k]];
                g[1] += ev.grad[q][k][1] * values[tri[k]];
            }
            let (ve, ge) = exact(ev.x[q]);
            l2 += ev.dx[q] * (v - ve).powi(2);
            h1 += ev.dx[q] * ((g[0] - ge[0]).powi(2) + (g[1] - ge[1]).powi(2));
        }
    }
    (l2.sqrt(), h1.sqrt())
}

fn p1_error(mesh: &Mesh, values: &[f64], exact: &dyn Fn(Point) -> f64) -> f64 {
    let rule = quadrature::triangle(6);
    let mut l2 = 0.0;
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for q in 0..rule.len() {
            let v: f64 = (0..3).map(|i| ev.p1[q][i] * values[tri[i]]).sum();
            l2 += ev.dx[q] * (v - exact(ev.x[q])).powi(2);
        }
    }
    l2.sqrt()
}

/// Solve the manufactured Stokes problem on the hex cell at element size `h`.
pub fn stokes_manufactured(h: f64, beta: f64) -> Errors {
    let mesh = hex_mesh(h);
    let ex = StokesExact {
        eps: 0.3,
        de: 2.0,
        beta,
    };
    let params = StokesParams {
        de: ex.de,
        beta,
        inv_capillary: 0.0,
    };
    let rule = StokesSystem::stress_rule();
    let mut tau = Vec::with_capacity(mesh.triangles.len() * rule.len());
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for x in &ev.x {
            let t = ex.polymer(*x);
            tau.push([t[0].v, t[1].v, t[2].v]);
        }
    }
    let body = |p: Point| ex.body_force(p);
    let div = |_: Point| 2.0 * ex.eps;
    let traction = |_: usize, p: Point, n: Point| {
        let s = ex.stress(p);
        [s[0][0] * n[0] + s[0][1] * n[1], s[1][0] * n[0] + s[1][1] * n[1]]
    };
    let mut sys = StokesSystem::new(&mesh);
    let sol = sys
        .solve(
            &mesh,
            &params,
            &StokesInput {
                gas_pressure: &[0.0, 0.0],
                polymer_stress: Some(&tau),
                forcing: Forcing {
                    body: Some(&body),
                    divergence: Some(&div),
                    traction: Some(&traction),
                },
            },
        )
        .expect("the manufactured Stokes problem solves");
    let (mut l2, mut h1) = (0.0f64, 0.0f64);
    for a in 0..2 {
        let comp: Vec<f64> = sol.velocity.iter().map(|u| u[a]).collect();
        let (e0, e1) = p2_errors(&mesh, &comp, &|p| {
            let u = ex.velocity(p);
            (u[a].v, u[a].g)
        });
        l2 += e0 * e0;
        h1 += e1 * e1;
    }
    Errors {
        h,
        unknowns: sys.n_unknowns() + 1,
        l2: l2.sqrt(),
        h1: h1.sqrt(),
        pressure_l2: p1_error(&mesh, &sol.pressure, &|p| ex.pressure(p).v),
        expansion: (sol.expansion_rate - ex.eps).abs(),
    }
}

/// Solve the manufactured steady diffusion problem on the hex cell at element size `h`.
pub fn diffusion_manufactured(h: f64) -> Errors {
    let mesh = hex_mesh(h);
    let o2 = mesh.bubbles[1].centre;
    let (r1, r2) = (mesh.bubbles[0].radius, mesh.bubbles[1].radius);
    let n_diff = 0.7;
    let exact = move |p: Point| {
        let (x, y) = Jet::variables(p);
        let q1 = x * x + y * y - r1 * r1;
        let q2 = (x - o2[0]) * (x - o2[0]) + (y - o2[1]) * (y - o2[1]) - r2 * r2;
        (x.sin() * (y * 0.7).cos() * 0.1 + 0.05) * q1 * q2 + 1.0
    };
    let source = move |p: Point| -n_diff * exact(p).laplacian();
    let flux = move |_: usize, p: Point, n: Point| {
        let c = exact(p);
        n_diff * (c.g[0] * n[0] + c.g[1] * n[1])
    };
    let mut sys = DiffusionSystem::new(&mesh);
    let zeros = vec![0.0; mesh.n_nodes()];
    let res = sys
        .step(
            &mesh,
            &DiffusionStep {
                a0: 0.0,
                dt: 1.0,
                diffusivity: n_diff,
                history_fluid: &zeros,
                history_gas: &[0.0, 0.0],
                arcs: ArcCondition::Prescribed(vec![1.0, 1.0]),
                forcing: DiffusionForcing {
                    source: Some(&source),
                    flux: Some(&flux),
                },
            },
        )
        .expect("the manufactured diffusion problem solves");
    let (l2, h1) = p2_errors(&mesh, &res.concentration, &|p| {
        let c = exact(p);
        (c.v, c.g)
    });
    Errors {
        h,
        unknowns: sys.n_unknowns(),
        l2,
        h1,
        pressure_l2: 0.0,
        expansion: 0.0,
    }
}

/// The radial bubble: result of one solve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RadialErrors {
    /// Requested element size.
    pub h: f64,
    /// Unknowns of the linear system.
    pub unknowns: usize,
    /// ȧ/a from the 2-D solve.
    pub rate_2d: f64,
    /// ȧ/a from the 1-D growth law.
    pub rate_1d: f64,
    /// Largest relative deviation of the nodal velocity from radial `u = (ȧ/2π) x/|x|²`.
    pub radial_deviation: f64,
}

/// A bubble of radius 1 in a 30° wedge of the annulus 1 < r < 2 (free outer arc), with
/// P_g = 1, De = 2, β and 1/Γ given, and the polymer stress `A_rr = 1 + γ/r²`,
/// `A_θθ = 1 − γ/(2r²)`, γ = 0.4: the 2-D growth rate against the 1-D growth law.
pub fn radial_bubble(h: f64, beta: f64, inv_capillary: f64) -> RadialErrors {
    let (r_in, r_out, angle, gamma) = (1.0, 2.0, PI / 6.0, 0.4);
    let domain = Domain::annular_sector(r_in, r_out, angle);
    let mesh = mesh_domain(&domain, &MeshOptions::with_h(h), None).expect("the sector meshes");
    let fluid = Dimensionless {
        de: 2.0,
        beta,
        n: f64::INFINITY,
        gamma: if inv_capillary > 0.0 {
            1.0 / inv_capillary
        } else {
            f64::INFINITY
        },
        phi: 0.32,
        pa_over_pg0: 0.1,
    };
    let rule = StokesSystem::stress_rule();
    let mut tau = Vec::with_capacity(mesh.triangles.len() * rule.len());
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for x in &ev.x {
            let r2 = x[0] * x[0] + x[1] * x[1];
            let (arr, att) = (gamma / r2, -0.5 * gamma / r2);
            let (c, s) = (x[0] / r2.sqrt(), x[1] / r2.sqrt());
            // A − I = arr e_r e_rᵀ + att e_θ e_θᵀ, e_r = (c, s), e_θ = (−s, c)
            tau.push([
                beta * (arr * c * c + att * s * s),
                beta * (arr - att) * c * s,
                beta * (arr * s * s + att * c * c),
            ]);
        }
    }
    let params = StokesParams {
        de: fluid.de,
        beta,
        inv_capillary,
    };
    let mut sys = StokesSystem::new(&mesh);
    let sol = sys
        .solve(
            &mesh,
            &params,
            &StokesInput {
                gas_pressure: &[1.0],
                polymer_stress: Some(&tau),
                forcing: Forcing::default(),
            },
        )
        .expect("the radial problem solves");
    let a = PI * r_in * r_in;
    let rate_2d = measures::bubble_area_rate(&mesh, 0, &sol.velocity, sol.expansion_rate) / a;
    let x_fluid = PI * (r_out * r_out - r_in * r_in);
    // ∫₀^X (A_rr − A_θθ)/(a + x) dx with πr² = a + x: (3γ/2)·π·(1/a − 1/(a + X)).
    let stretch = 1.5 * gamma * PI * (1.0 / a - 1.0 / (a + x_fluid));
    let cell = RadialCell {
        dimension: Dimension::Circle,
        initial_size: a,
        fluid: Some(x_fluid),
        grid: LagrangianGrid::new(4, a, x_fluid, false),
    };
    let rate_1d = cell.relative_growth_rate(a, 1.0, stretch, &fluid);
    let q = rate_1d * a / (2.0 * PI);
    let mut dev: f64 = 0.0;
    for (x, u) in mesh.nodes.iter().zip(&sol.velocity) {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let ue = [q * x[0] / r2, q * x[1] / r2];
        dev = dev.max((u[0] - ue[0]).hypot(u[1] - ue[1]) / (q / r2.sqrt()));
    }
    RadialErrors {
        h,
        unknowns: sys.n_unknowns(),
        rate_2d,
        rate_1d,
        radial_deviation: dev,
    }
}

fn orders(values: &[f64], hs: &[f64]) -> Vec<Option<f64>> {
    std::iter::once(None)
        .chain(
            values
                .windows(2)
                .zip(hs.windows(2))
                .map(|(e, h)| Some((e[0] / e[1]).ln() / (h[0] / h[1]).ln())),
        )
        .collect()
}

fn fmt_order(o: Option<f64>) -> String {
    o.map_or("–".into(), |v| format!("{v:.2}"))
}

/// The refinement study of all three problems at element sizes `hs`, as Markdown tables
/// with observed orders between successive sizes.
pub fn convergence_report(hs: &[f64]) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let s: Vec<Errors> = hs.iter().map(|&h| stokes_manufactured(h, 0.5)).collect();
    let _ = writeln!(
        out,
        "### Stokes, manufactured solution on the hex cell (β = 1/2, De = 2, ε₀ = 0.3)\n\n\
         | h | unknowns | ‖u−u_h‖ | order | \\|u−u_h\\|₁ | order | ‖P−P_h‖ | order | \\|ε−ε_h\\| |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    let (o0, o1, o2) = (
        orders(&s.iter().map(|e| e.l2).collect::<Vec<_>>(), hs),
        orders(&s.iter().map(|e| e.h1).collect::<Vec<_>>(), hs),
        orders(&s.iter().map(|e| e.pressure_l2).collect::<Vec<_>>(), hs),
    );
    for (k, e) in s.iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {} | {:.3e} | {} | {:.3e} | {} | {:.3e} | {} | {:.2e} |",
            e.h,
            e.unknowns,
            e.l2,
            fmt_order(o0[k]),
            e.h1,
            fmt_order(o1[k]),
            e.pressure_l2,
            fmt_order(o2[k]),
            e.expansion
        );
    }
    let d: Vec<Errors> = hs.iter().map(|&h| diffusion_manufactured(h)).collect();
    let _ = writeln!(
        out,
        "\n### Diffusion, manufactured solution on the hex cell (steady, N = 0.7)\n\n\
         | h | unknowns | ‖c−c_h‖ | order | \\|c−c_h\\|₁ | order |\n|---|---|---|---|---|---|"
    );
    let (o0, o1) = (
        orders(&d.iter().map(|e| e.l2).collect::<Vec<_>>(), hs),
        orders(&d.iter().map(|e| e.h1).collect::<Vec<_>>(), hs),
    );
    for (k, e) in d.iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {} | {:.3e} | {} | {:.3e} | {} |",
            e.h,
            e.unknowns,
            e.l2,
            fmt_order(o0[k]),
            e.h1,
            fmt_order(o1[k])
        );
    }
    for (beta, inv_cap) in [(0.5, 0.0), (0.0, 0.5)] {
        let r: Vec<RadialErrors> = hs.iter().map(|&h| radial_bubble(h, beta, inv_cap)).collect();
        let rel: Vec<f64> = r.iter().map(|e| (e.rate_2d - e.rate_1d).abs() / e.rate_1d).collect();
        let o = orders(&rel, hs);
        let _ = writeln!(
            out,
            "\n### Radial bubble against the 1-D `circles` growth law (β = {beta}, 1/Γ = {inv_cap})\n\n\
             | h | unknowns | ȧ/a (2-D) | ȧ/a (1-D) | relative difference | order | max deviation from radial flow |\n\
             |---|---|---|---|---|---|---|"
        );
        for (k, e) in r.iter().enumerate() {
            let _ = writeln!(
                out,
                "| {} | {} | {:.10} | {:.10} | {:.2e} | {} | {:.2e} |",
                e.h,
                e.unknowns,
                e.rate_2d,
                e.rate_1d,
                rel[k],
                fmt_order(o[k]),
                e.radial_deviation
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order(e: &[f64], h: &[f64]) -> Vec<f64> {
        e.windows(2)
            .zip(h.windows(2))
            .map(|(e, h)| (e[0] / e[1]).ln() / (h[0] / h[1]).ln())
            .collect()
    }

    #[test]
    fn stokes_manufactured_solution_converges_at_taylor_hood_rates() {
        let hs = [0.2, 0.1, 0.05];
        let e: Vec<Errors> = hs.iter().map(|&h| stokes_manufactured(h, 0.5)).collect();
        let l2 = order(&e.iter().map(|e| e.l2).collect::<Vec<_>>(), &hs);
        let h1 = order(&e.iter().map(|e| e.h1).collect::<Vec<_>>(), &hs);
        let p = order(&e.iter().map(|e| e.pressure_l2).collect::<Vec<_>>(), &hs);
        assert!(l2[1] > 2.7, "velocity L2 orders {l2:?}");
        assert!(h1[1] > 1.8, "velocity H1 orders {h1:?}");
        assert!(p[1] > 1.8, "pressure L2 orders {p:?}");
        assert!(e[2].expansion < e[1].expansion / 4.0 && e[2].expansion < 1e-7, "{e:?}");
    }

    #[test]
    fn diffusion_manufactured_solution_converges_at_p2_rates() {
        let hs = [0.2, 0.1, 0.05];
        let e: Vec<Errors> = hs.iter().map(|&h| diffusion_manufactured(h)).collect();
        let l2 = order(&e.iter().map(|e| e.l2).collect::<Vec<_>>(), &hs);
        let h1 = order(&e.iter().map(|e| e.h1).collect::<Vec<_>>(), &hs);
        assert!(l2[1] > 2.7, "L2 orders {l2:?}");
        assert!(h1[1] > 1.8, "H1 orders {h1:?}");
    }

    #[test]
    fn radial_bubble_matches_the_one_dimensional_growth_law() {
        for (beta, inv_cap) in [(0.5, 0.0), (0.0, 0.5), (0.8, 0.3)] {
            let e: Vec<RadialErrors> = [0.2, 0.1].iter().map(|&h| radial_bubble(h, beta, inv_cap)).collect();
            let rel: Vec<f64> = e.iter().map(|e| (e.rate_2d - e.rate_1d).abs() / e.rate_1d).collect();
            assert!(
                rel[1] < 1e-5 && rel[1] < rel[0] / 4.0,
                "β = {beta}, 1/Γ = {inv_cap}: {e:?}"
            );
            assert!(
                e[1].radial_deviation < 1e-3 && e[1].radial_deviation < e[0].radial_deviation,
                "{e:?}"
            );
        }
    }
}
