//! Problems exported for an independent solution by another FEM code (scikit-fem).
//!
//! [`export`] meshes the 2L:1S hex cell at element size `h`, solves one Stokes problem
//! (P_g = (1, 0.7), De = 9, β = 1/2, 1/Γ = 0.2, a polymer stress given at the quadrature
//! points) and one coupled backward-Euler diffusion step (N = 2, Δt = 0.05, Φ = 0.32,
//! from a non-uniform concentration), and returns everything another code needs to
//! repeat both on the same mesh with the same quadrature rule — nodes, six-node
//! triangles, tagged boundary edges, side kinds, the data — together with our
//! solutions and how long each phase took. `scripts/crosscheck_fem.py` reads it.

use super::basis::ElementValues;
use super::diffusion::{ArcCondition, DiffusionForcing, DiffusionStep, DiffusionSystem, mass_action};
use super::domain::{Domain, Point, SideKind};
use super::measures;
use super::mesher::{MeshOptions, mesh_domain};
use super::stokes::{Forcing, PhaseTimes, StokesInput, StokesParams, StokesSystem, identities};
use crate::physics::geometry::{Configuration, HexCell};
use serde::Serialize;
use std::time::Instant;

/// One side of the domain, as exported.
#[derive(Debug, Clone, Serialize)]
pub struct SideRecord {
    /// "mirror", "bubble" or "free".
    pub kind: &'static str,
    /// Outward unit normal (mirrors).
    pub normal: Option<[f64; 2]>,
    /// `normal·x` on the line (mirrors).
    pub offset: Option<f64>,
    /// Bubble index (bubble sides).
    pub bubble: Option<usize>,
}

/// Wall-clock times of one solve, seconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timings {
    /// Meshing.
    pub mesh: f64,
    /// Stokes: assembly, factorisation and solve (first solve on the mesh: symbolic included).
    pub stokes_first: f64,
    /// Stokes again on the same mesh (symbolic factorisation reused).
    pub stokes_again: f64,
    /// Diffusion step (first on the mesh).
    pub diffusion_first: f64,
    /// Diffusion step again (symbolic reused).
    pub diffusion_again: f64,
    /// Phases of the repeated Stokes solve.
    pub stokes_phases: PhaseTimes,
    /// Phases of the repeated diffusion step.
    pub diffusion_phases: PhaseTimes,
}

/// Everything exported for one mesh size.
#[derive(Debug, Clone, Serialize)]
pub struct Export {
    /// Element size asked for.
    pub h: f64,
    /// Node coordinates (vertices first).
    pub nodes: Vec<Point>,
    /// Number of vertices.
    pub n_vertices: usize,
    /// Six-node triangles.
    pub triangles: Vec<[usize; 6]>,
    /// Boundary edges: start, end, middle node and side index.
    pub boundary_edges: Vec<[usize; 4]>,
    /// Side kinds.
    pub sides: Vec<SideRecord>,
    /// Bubble centres.
    pub bubble_centres: Vec<Point>,
    /// Bubble weights (fraction inside the domain).
    pub bubble_weights: Vec<f64>,
    /// Quadrature points on the reference triangle used for the polymer stress.
    pub quadrature_points: Vec<[f64; 2]>,
    /// Their weights (sum 1/2).
    pub quadrature_weights: Vec<f64>,
    /// Number of Gauss–Legendre points per boundary edge (the surface-tension integrand
    /// is rational on a curved edge, so the rule matters at round-off level).
    pub edge_quadrature_points: usize,
    /// De, β, 1/Γ of the Stokes problem.
    pub stokes_params: [f64; 3],
    /// Gas pressures of the Stokes problem.
    pub gas_pressure: Vec<f64>,
    /// β(A − I) (xx, xy, yy) at each quadrature point of each element, element-major.
    pub polymer_stress: Vec<[f64; 3]>,
    /// Our velocity at the nodes.
    pub velocity: Vec<[f64; 2]>,
    /// Our pressure at the vertices.
    pub pressure: Vec<f64>,
    /// Our expansion rate.
    pub expansion_rate: f64,
    /// Trace identity and eq (22) defect.
    pub identity_defect: f64,
    /// Unknowns of the Stokes system (reduced velocity + pressure; ε separately).
    pub stokes_unknowns: usize,
    /// Diffusion: N, Δt, Φ.
    pub diffusion_params: [f64; 3],
    /// Concentration before the step, at the nodes.
    pub c_old: Vec<f64>,
    /// π of each bubble before the step.
    pub pi_old: Vec<f64>,
    /// Whole-bubble areas (on this fixed mesh).
    pub bubble_areas: Vec<f64>,
    /// Our concentration after the step.
    pub c_new: Vec<f64>,
    /// Our π after the step.
    pub pi_new: Vec<f64>,
    /// Unknowns of the diffusion system.
    pub diffusion_unknowns: usize,
    /// Our timings.
    pub timings: Timings,
}

/// Mesh, solve and export at element size `h`.
pub fn export(h: f64) -> anyhow::Result<Export> {
    let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
    let t0 = Instant::now();
    let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(h), None)?;
    let t_mesh = t0.elapsed().as_secs_f64();
    let rule = StokesSystem::stress_rule();
    let mut tau = Vec::with_capacity(mesh.triangles.len() * rule.len());
    for tri in &mesh.triangles {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        for x in ElementValues::new(&nodes, &rule).x {
            tau.push([0.3 * (x[0] + x[1]).sin(), 0.1 * x[0].cos(), 0.2 * (2.0 * x[1]).sin()]);
        }
    }
    let params = StokesParams {
        de: 9.0,
        beta: 0.5,
        inv_capillary: 0.2,
    };
    let pg = vec![1.0, 0.7];
    let input = StokesInput {
        gas_pressure: &pg,
        polymer_stress: Some(&tau),
        forcing: Forcing::default(),
    };
    let mut stokes = StokesSystem::new(&mesh);
    let t1 = Instant::now();
    let sol = stokes.solve(&mesh, &params, &input)?;
    let stokes_first = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let again = stokes.solve(&mesh, &params, &input)?;
    let stokes_again = t2.elapsed().as_secs_f64();
    anyhow::ensure!(
        again.velocity == sol.velocity,
        "a repeated solve gave a different velocity"
    );
    let id = identities(&mesh, &params, &input, &sol);

    let (n_diff, dt, phi) = (2.0, 0.05, 0.32);
    let c_old: Vec<f64> = mesh
        .nodes
        .iter()
        .map(|p| phi * (0.5 + 0.3 * p[0].sin() * p[1].cos()))
        .collect();
    let pi_old = vec![1.0, 0.9];
    let areas: Vec<f64> = (0..2).map(|b| measures::bubble_area(&mesh, b)).collect();
    let hist_f: Vec<f64> = mass_action(&mesh, &c_old).iter().map(|v| -v).collect();
    let hist_g: Vec<f64> = (0..2).map(|b| -mesh.bubbles[b].weight * areas[b] * pi_old[b]).collect();
    let step = DiffusionStep {
        a0: 1.0,
        dt,
        diffusivity: n_diff,
        history_fluid: &hist_f,
        history_gas: &hist_g,
        arcs: ArcCondition::Coupled {
            phi,
            areas: areas.clone(),
        },
        forcing: DiffusionForcing::default(),
    };
    let mut diffusion = DiffusionSystem::new(&mesh);
    let t3 = Instant::now();
    let res = diffusion.step(&mesh, &step)?;
    let diffusion_first = t3.elapsed().as_secs_f64();
    let t4 = Instant::now();
    let res_again = diffusion.step(&mesh, &step)?;
    let diffusion_again = t4.elapsed().as_secs_f64();

    Ok(Export {
        h,
        nodes: mesh.nodes.clone(),
        n_vertices: mesh.n_vertices,
        triangles: mesh.triangles.clone(),
        boundary_edges: mesh
            .boundary_edges
            .iter()
            .map(|e| [e.nodes[0], e.nodes[1], e.nodes[2], e.side])
            .collect(),
        sides: mesh
            .sides
            .iter()
            .map(|s| match *s {
                SideKind::Mirror { normal, offset } => SideRecord {
                    kind: "mirror",
                    normal: Some(normal),
                    offset: Some(offset),
                    bubble: None,
                },
                SideKind::Bubble { index } => SideRecord {
                    kind: "bubble",
                    normal: None,
                    offset: None,
                    bubble: Some(index),
                },
                SideKind::Free => SideRecord {
                    kind: "free",
                    normal: None,
                    offset: None,
                    bubble: None,
                },
            })
            .collect(),
        bubble_centres: mesh.bubbles.iter().map(|b| b.centre).collect(),
        bubble_weights: mesh.bubbles.iter().map(|b| b.weight).collect(),
        quadrature_points: rule.points.clone(),
        quadrature_weights: rule.weights.clone(),
        edge_quadrature_points: StokesSystem::EDGE_POINTS,
        stokes_params: [params.de, params.beta, params.inv_capillary],
        gas_pressure: pg,
        polymer_stress: tau,
        velocity: sol.velocity,
        pressure: sol.pressure,
        expansion_rate: sol.expansion_rate,
        identity_defect: id.defect(),
        stokes_unknowns: stokes.n_unknowns(),
        diffusion_params: [n_diff, dt, phi],
        c_old,
        pi_old,
        bubble_areas: areas,
        c_new: res.concentration,
        pi_new: res.absolute_pressure,
        diffusion_unknowns: diffusion.n_unknowns(),
        timings: Timings {
            mesh: t_mesh,
            stokes_first,
            stokes_again,
            diffusion_first,
            diffusion_again,
            stokes_phases: again.timings,
            diffusion_phases: res_again.timings,
        },
    })
}
