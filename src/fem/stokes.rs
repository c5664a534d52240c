//! Taylor–Hood (P2–P1) Stokes flow of the Oldroyd-B fluid for a given polymer stress,
//! eqs (11), (12), (16), with the global expansion rate as one extra unknown (docs/model.md §5).
//!
//! # The weak form
//!
//! With σ = −De P I + 2(1−β)E(u) + β(A − I), testing (12) with v and integrating by
//! parts over the fluid Ω gives
//!
//! ```text
//! ∫ 2(1−β) E(u):E(v) − ∫ De P ∇·v  =  −∫ β(A−I):∇v + ∫_∂Ω (σn)·v ds,     ∫ q ∇·u = 0,
//! ```
//!
//! and the boundary term is where the conditions enter:
//!
//! * on bubble i (eq 16): σn = −(De P_g,i − κ/Γ) n, with n out of the fluid; the
//!   curvature term is integrated by parts along the arc, `∫ κ n·v ds = −∫ t·∂_s v ds`
//!   plus end-point terms that vanish for every test function tangent to the mirrors;
//! * on a mirror, no tangential traction, and the normal traction does no work on
//!   `u′` (its normal component vanishes);
//! * the test function `x` (the expansion mode) does work against the normal traction
//!   on the mirror lines that do not pass through the origin. The condition there is
//!   the one of docs/model.md §5.1: the total normal force across the mirror, gas included, is
//!   zero. On the line O2A that force is the fluid's on AB plus the gas's on the
//!   segment B–O2 inside bubble 2, so the ε equation gains `offset·De P_g2·|BO2|`.
//!   (The surface tension pulling across the mirror at B is the end-point term of the
//!   curvature integral for `v = x`, which is why it is dropped together with it.)
//!
//! Tested with `v = x`, the ε equation is exactly the trace identity of docs/model.md §5.3,
//! `−2De∫P + β∫tr(A−I) = 2De Σ_i w_i a_i P_g,i − (1/Γ) Σ_i C_i`; tested with `v = u`
//! it is eq (22). Both are computed by [`StokesSolution`] checks.
//!
//! # The linear algebra
//!
//! The pressure unknown is `De·P`, so the matrix is the symmetric saddle point
//! `[K Bᵀ; B 0]` of a fluid of viscosity 1 − β, in the reduced velocity unknowns of
//! [`VelocityDofs`]. The expansion mode couples to every velocity node, so rather than
//! a dense row it is eliminated by bordering: with `M z₁ = f` and `M z₂ = k` (one
//! factorisation, two right-hand sides), `ε = (f_ε − kᵀz₁)/(k_εε − kᵀz₂)` and the rest
//! is `z₁ − ε z₂`. The symbolic factorisation is kept for as long as the mesh
//! connectivity is unchanged ([`StokesSystem`] is built once per mesh).

use super::basis::{EdgeValues, ElementValues};
use super::dofs::VelocityDofs;
use super::domain::{Point, SideKind};
use super::linsolve::{Solve, SolveError, SymmetricIndefiniteSolver};
use super::mesh::Mesh;
use super::quadrature::{self, Rule};
use super::sparse::PatternCache;
use rayon::prelude::*;

/// The material parameters the momentum balance needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StokesParams {
    /// Deborah number De (multiplies pressures, eq 12).
    pub de: f64,
    /// Polymer fraction of the zero-shear viscosity β (solvent viscosity 1 − β).
    pub beta: f64,
    /// 1/Γ (0 for Γ = ∞).
    pub inv_capillary: f64,
}

/// Manufactured data replacing the physical boundary conditions (for verification).
#[derive(Clone, Copy, Default)]
pub struct Forcing<'a> {
    /// Body force f added to the momentum balance, `∫ f·v`.
    pub body: Option<&'a (dyn Fn(Point) -> [f64; 2] + Sync)>,
    /// Prescribed divergence g: `∇·u = g`.
    pub divergence: Option<&'a (dyn Fn(Point) -> f64 + Sync)>,
    /// Traction σn on each side, `(side, x, n) ↦ σn`. When given it replaces the
    /// physical traction on every side, mirrors included (the test functions pick out
    /// the components that do work), and the gas term of the ε equation is dropped.
    pub traction: Option<&'a (dyn Fn(usize, Point, Point) -> [f64; 2] + Sync)>,
}

/// What the Stokes problem is given at one instant.
#[derive(Clone, Copy)]
pub struct StokesInput<'a> {
    /// Gas pressure P_g of each bubble.
    pub gas_pressure: &'a [f64],
    /// Polymer stress β(A − I) as (xx, xy, yy) at each quadrature point of each element,
    /// element-major, with the rule of [`StokesSystem::stress_rule`]; `None` for A = I.
    pub polymer_stress: Option<&'a [[f64; 3]]>,
    /// Manufactured data, for verification only.
    pub forcing: Forcing<'a>,
}

/// The solved flow.
#[derive(Debug, Clone, PartialEq)]
pub struct StokesSolution {
    /// Velocity at every node.
    pub velocity: Vec<[f64; 2]>,
    /// Pressure P at every vertex.
    pub pressure: Vec<f64>,
    /// Expansion rate ε = L̇/L (0 when the domain has no expansion mode).
    pub expansion_rate: f64,
    /// Relative residual of the linear solve.
    pub residual: f64,
    /// Where the time went.
    pub timings: PhaseTimes,
}

/// Wall-clock seconds spent in each phase of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PhaseTimes {
    /// Element loop and sparse matrix (pattern analysis included when it was rebuilt).
    pub assembly: f64,
    /// Factorisation (symbolic included when it was redone).
    pub factor: f64,
    /// Triangular solves and iterative refinement.
    pub solve: f64,
}

/// Errors of the Stokes solve.
#[derive(Debug, thiserror::Error)]
pub enum StokesError {
    /// Bad input.
    #[error("stokes: {0}")]
    Input(String),
    /// An element with non-positive Jacobian.
    #[error("stokes: element {element} is inverted (smallest det J = {det:e})")]
    Inverted {
        /// The element.
        element: usize,
        /// Its smallest Jacobian determinant.
        det: f64,
    },
    /// The linear solver failed.
    #[error("stokes: {0}")]
    Solve(#[from] SolveError),
    /// The bordered expansion equation is singular.
    #[error("stokes: the expansion equation is singular (Schur complement {0:e})")]
    SingularExpansion(f64),
}

/// The Stokes operator on one mesh: unknown numbering, sparsity pattern and the
/// symbolic factorisation, kept while the connectivity is unchanged.
pub struct StokesSystem {
    /// Velocity unknowns.
    pub dofs: VelocityDofs,
    n_p: usize,
    rule: Rule<2>,
    edge_rule: Rule<1>,
    pattern: PatternCache,
    solver: Option<SymmetricIndefiniteSolver>,
}

/// Local matrices of one element: velocity block in Cartesian slots (2k + a), coupling
/// block, right-hand sides.
struct Local {
    k: [[f64; 12]; 12],
    b: [[f64; 12]; 3],
    f: [f64; 12],
    g: [f64; 3],
}

impl StokesSystem {
    /// Gauss–Legendre points per boundary edge for the traction integrals.
    pub const EDGE_POINTS: usize = 4;

    /// Set up the unknowns of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        Self {
            dofs: VelocityDofs::new(mesh),
            n_p: mesh.n_vertices,
            rule: Self::stress_rule(),
            edge_rule: quadrature::interval(Self::EDGE_POINTS),
            pattern: PatternCache::default(),
            solver: None,
        }
    }

    /// The quadrature rule at whose points the polymer stress is sampled (degree 4).
    pub fn stress_rule() -> Rule<2> {
        quadrature::triangle(4)
    }

    /// Number of unknowns of the sparse system (reduced velocity plus pressure).
    pub fn n_unknowns(&self) -> usize {
        self.dofs.n + self.n_p
    }

    fn local(&self, mesh: &Mesh, t: usize, params: &StokesParams, input: &StokesInput) -> Result<Local, StokesError> {
        let tri = &mesh.triangles[t];
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &self.rule);
        if ev.min_det <= 0.0 {
            return Err(StokesError::Inverted {
                element: t,
                det: ev.min_det,
            });
        }
        let mu2 = 2.0 * (1.0 - params.beta);
        let mut loc = Local {
            k: [[0.0; 12]; 12],
            b: [[0.0; 12]; 3],
            f: [0.0; 12],
            g: [0.0; 3],
        };
        let nq = self.rule.len();
        for q in 0..nq {
            let w = ev.dx[q];
            let gr = &ev.grad[q];
            // 2μ E(φ_k e_a):E(φ_l e_b) = μ (δ_ab ∇φ_k·∇φ_l + ∂_b φ_k ∂_a φ_l)
            for k in 0..6 {
                for l in 0..6 {
                    let dot = gr[k][0] * gr[l][0] + gr[k][1] * gr[l][1];
                    for a in 0..2 {
                        for b in 0..2 {
                            let mut v = gr[k][b] * gr[l][a];
                            if a == b {
                                v += dot;
                            }
                            loc.k[2 * k + a][2 * l + b] += w * 0.5 * mu2 * v;
                        }
                    }
                }
            }
            // B: −∫ q_i ∇·(φ_k e_a)
            for i in 0..3 {
                for k in 0..6 {
                    for a in 0..2 {
                        loc.b[i][2 * k + a] -= w * ev.p1[q][i] * gr[k][a];
                    }
                }
            }
            if let Some(tau) = input.polymer_stress {
                let s = tau[t * nq + q];
                // −∫ τ:∇v, τ = [[s0, s1], [s1, s2]]
                for k in 0..6 {
                    loc.f[2 * k] -= w * (s[0] * gr[k][0] + s[1] * gr[k][1]);
                    loc.f[2 * k + 1] -= w * (s[1] * gr[k][0] + s[2] * gr[k][1]);
                }
            }
            if let Some(body) = input.forcing.body {
                let fb = body(ev.x[q]);
                for k in 0..6 {
                    loc.f[2 * k] += w * fb[0] * ev.p2[q][k];
                    loc.f[2 * k + 1] += w * fb[1] * ev.p2[q][k];
                }
            }
            if let Some(div) = input.forcing.divergence {
                let gv = div(ev.x[q]);
                for i in 0..3 {
                    loc.g[i] -= w * ev.p1[q][i] * gv;
                }
            }
        }
        Ok(loc)
    }

    /// Boundary contributions to the momentum right-hand side, as (node, component, value),
    /// and the gas work term of the ε equation.
    fn boundary_loads(&self, mesh: &Mesh, params: &StokesParams, input: &StokesInput) -> (Vec<(usize, [f64; 2])>, f64) {
        let mut out = Vec::new();
        for e in &mesh.boundary_edges {
            let nodes = [mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]], mesh.nodes[e.nodes[2]]];
            let ev = EdgeValues::new(&nodes, &self.edge_rule);
            let mut load = [[0.0; 2]; 3];
            for q in 0..ev.x.len() {
                let n = ev.normal[q];
                if let Some(tr) = input.forcing.traction {
                    let t = tr(e.side, ev.x[q], n);
                    for k in 0..3 {
                        load[k][0] += ev.ds[q] * t[0] * ev.phi[q][k];
                        load[k][1] += ev.ds[q] * t[1] * ev.phi[q][k];
                    }
                } else if let SideKind::Bubble { index } = mesh.sides[e.side] {
                    let p = params.de * input.gas_pressure[index];
                    let tg = ev.tangent[q];
                    for k in 0..3 {
                        for a in 0..2 {
                            // −De P_g n·v − (1/Γ) t·∂_s v
                            load[k][a] +=
                                ev.ds[q] * (-p * n[a] * ev.phi[q][k] - params.inv_capillary * tg[a] * ev.dphi_ds[q][k]);
                        }
                    }
                }
            }
            for k in 0..3 {
                out.push((e.nodes[k], load[k]));
            }
        }
        // Gas pressure acting across offset mirrors (segments from an arc end to its bubble centre).
        let mut eps_force = 0.0;
        if input.forcing.traction.is_none() {
            for (node, sides) in mesh.node_sides().iter().enumerate() {
                let bubble = sides.iter().find_map(|&s| match mesh.sides[s] {
                    SideKind::Bubble { index } => Some(index),
                    _ => None,
                });
                let offset = sides.iter().find_map(|&s| match mesh.sides[s] {
                    SideKind::Mirror { offset, .. } if offset != 0.0 => Some(offset),
                    _ => None,
                });
                if let (Some(b), Some(h)) = (bubble, offset) {
                    let c = mesh.bubbles[b].centre;
                    let x = mesh.nodes[node];
                    let seg = (x[0] - c[0]).hypot(x[1] - c[1]);
                    eps_force += h * params.de * input.gas_pressure[b] * seg;
                }
            }
        }
        (out, eps_force)
    }

    /// Assemble and solve.
    pub fn solve(
        &mut self,
        mesh: &Mesh,
        params: &StokesParams,
        input: &StokesInput,
    ) -> Result<StokesSolution, StokesError> {
        if input.gas_pressure.len() != mesh.bubbles.len() {
            return Err(StokesError::Input(format!(
                "{} gas pressures given for {} bubbles",
                input.gas_pressure.len(),
                mesh.bubbles.len()
            )));
        }
        if let Some(tau) = input.polymer_stress
            && tau.len() != mesh.triangles.len() * self.rule.len()
        {
            return Err(StokesError::Input(format!(
                "polymer stress has {} values, expected {} ({} elements × {} points)",
                tau.len(),
                mesh.triangles.len() * self.rule.len(),
                mesh.triangles.len(),
                self.rule.len()
            )));
        }
        let nu = self.dofs.n;
        let n = nu + self.n_p;
        let clock = std::time::Instant::now();
        let locals: Vec<Local> = (0..mesh.triangles.len())
            .into_par_iter()
            .map(|t| self.local(mesh, t, params, input))
            .collect::<Result<_, _>>()?;

        let mut pairs: Vec<(usize, usize)> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut rhs = vec![0.0; n];
        let mut k_eps = vec![0.0; n];
        let mut k_ee = 0.0;
        let mut f_eps = 0.0;
        let expansion = self.dofs.expansion;
        for (t, loc) in locals.iter().enumerate() {
            let tri = &mesh.triangles[t];
            // Reduced unknowns of the element: (local slot row of R, global index, weight).
            let mut red: Vec<(usize, [f64; 2], usize)> = Vec::with_capacity(12);
            for (k, &node) in tri.iter().enumerate() {
                for &(g, d) in &self.dofs.node_dofs[node] {
                    red.push((k, d, g));
                }
            }
            // x at the element's nodes, in slots.
            let xs: [f64; 12] = std::array::from_fn(|s| mesh.nodes[tri[s / 2]][s % 2]);
            let kx: [f64; 12] = std::array::from_fn(|r| (0..12).map(|s| loc.k[r][s] * xs[s]).sum());
            let proj = |v: &[f64; 12], k: usize, d: [f64; 2]| v[2 * k] * d[0] + v[2 * k + 1] * d[1];
            for &(k, dk, gk) in &red {
                for &(l, dl, gl) in &red {
                    let v = dk[0] * (loc.k[2 * k][2 * l] * dl[0] + loc.k[2 * k][2 * l + 1] * dl[1])
                        + dk[1] * (loc.k[2 * k + 1][2 * l] * dl[0] + loc.k[2 * k + 1][2 * l + 1] * dl[1]);
                    pairs.push((gk, gl));
                    values.push(v);
                }
                for i in 0..3 {
                    let v = loc.b[i][2 * k] * dk[0] + loc.b[i][2 * k + 1] * dk[1];
                    let gp = nu + tri[i];
                    pairs.push((gp, gk));
                    values.push(v);
                    pairs.push((gk, gp));
                    values.push(v);
                }
                rhs[gk] += proj(&loc.f, k, dk);
                k_eps[gk] += proj(&kx, k, dk);
            }
            for i in 0..3 {
                rhs[nu + tri[i]] += loc.g[i];
                k_eps[nu + tri[i]] += (0..12).map(|s| loc.b[i][s] * xs[s]).sum::<f64>();
                // Keep the pressure diagonal in the pattern (the regularisation lives there).
                pairs.push((nu + tri[i], nu + tri[i]));
                values.push(0.0);
            }
            k_ee += (0..12).map(|s| xs[s] * kx[s]).sum::<f64>();
            f_eps += (0..12).map(|s| xs[s] * loc.f[s]).sum::<f64>();
        }
        let (loads, eps_force) = self.boundary_loads(mesh, params, input);
        for (node, l) in loads {
            for &(g, d) in &self.dofs.node_dofs[node] {
                rhs[g] += l[0] * d[0] + l[1] * d[1];
            }
            let x = mesh.nodes[node];
            f_eps += l[0] * x[0] + l[1] * x[1];
        }
        f_eps += eps_force;

        let (matrix, rebuilt) = self.pattern.matrix(n, pairs, &values)?;
        if rebuilt {
            self.solver = None;
        }
        if self.solver.is_none() {
            let signs: Vec<i8> = (0..n).map(|i| if i < nu { 1 } else { -1 }).collect();
            self.solver = Some(SymmetricIndefiniteSolver::new(&matrix, signs)?);
        }
        let assembly = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let solver = self.solver.as_mut().expect("solver just built");
        solver.factor(&matrix)?;
        let factor = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let (w, eps, residual) = if expansion {
            let (sol, info) = solver.solve_many(&matrix, &[rhs.as_slice(), k_eps.as_slice()])?;
            let (z1, z2) = (&sol[0], &sol[1]);
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
            let schur = k_ee - dot(&k_eps, z2);
            if schur.abs() <= 1e-14 * k_ee.abs() {
                return Err(StokesError::SingularExpansion(schur));
            }
            let eps = (f_eps - dot(&k_eps, z1)) / schur;
            let w: Vec<f64> = z1.iter().zip(z2).map(|(a, b)| a - eps * b).collect();
            (w, eps, info.residual)
        } else {
            let (sol, info) = solver.solve(&matrix, &rhs)?;
            (sol, 0.0, info.residual)
        };
        if !eps.is_finite() || w.iter().any(|v| !v.is_finite()) {
            return Err(StokesError::Input("the solution is not finite".into()));
        }
        let velocity = self.dofs.expand(mesh, &w[..nu], eps);
        let pressure = w[nu..].iter().map(|p| p / params.de).collect();
        Ok(StokesSolution {
            velocity,
            pressure,
            expansion_rate: eps,
            residual,
            timings: PhaseTimes {
                assembly,
                factor,
                solve: clock.elapsed().as_secs_f64(),
            },
        })
    }
}

/// The discrete identities a Stokes solution satisfies to solver tolerance (docs/model.md §5, §6).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Identities {
    /// Trace identity, left side: `−2De∫P + ∫tr β(A−I)`.
    pub trace_lhs: f64,
    /// Trace identity, right side: `2De Σ w_i a_i P_g,i − (1/Γ) Σ C_i`.
    pub trace_rhs: f64,
    /// Eq (22), left side: `∫ σ:E`.
    pub work_lhs: f64,
    /// Eq (22), right side: `De Σ w_i P_g,i ȧ_i − (1/Γ) Σ Ċ_i`.
    pub work_rhs: f64,
    /// Gas area rate `Σ w_i ȧ_i`.
    pub gas_rate: f64,
    /// Cell area rate `2ε (fluid area + Σ w_i a_i)`; equals `gas_rate` for a periodic cell.
    pub cell_rate: f64,
}

impl Identities {
    /// Largest relative defect of the trace identity and eq (22), scaled by the size of their terms.
    pub fn defect(&self) -> f64 {
        let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs()).max(1e-300);
        rel(self.trace_lhs, self.trace_rhs).max(rel(self.work_lhs, self.work_rhs))
    }
}

/// Evaluate the identities for a solution (physical problem, no manufactured forcing).
pub fn identities(mesh: &Mesh, params: &StokesParams, input: &StokesInput, sol: &StokesSolution) -> Identities {
    use super::measures;
    let rule = StokesSystem::stress_rule();
    let nq = rule.len();
    let (mut int_p, mut int_tr, mut work) = (0.0, 0.0, 0.0);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let nodes: [Point; 6] = std::array::from_fn(|k| mesh.nodes[tri[k]]);
        let ev = ElementValues::new(&nodes, &rule);
        for q in 0..nq {
            let p: f64 = (0..3).map(|i| ev.p1[q][i] * sol.pressure[tri[i]]).sum();
            let mut gu = [[0.0; 2]; 2]; // gu[a][b] = ∂_b u_a
            for k in 0..6 {
                for a in 0..2 {
                    for b in 0..2 {
                        gu[a][b] += sol.velocity[tri[k]][a] * ev.grad[q][k][b];
                    }
                }
            }
            let e = [gu[0][0], 0.5 * (gu[0][1] + gu[1][0]), gu[1][1]];
            let tau = input.polymer_stress.map_or([0.0; 3], |s| s[t * nq + q]);
            let div = gu[0][0] + gu[1][1];
            int_p += ev.dx[q] * p;
            int_tr += ev.dx[q] * (tau[0] + tau[2]);
            let ee = e[0] * e[0] + 2.0 * e[1] * e[1] + e[2] * e[2];
            let te = tau[0] * e[0] + 2.0 * tau[1] * e[1] + tau[2] * e[2];
            work += ev.dx[q] * (2.0 * (1.0 - params.beta) * ee + te - params.de * p * div);
        }
    }
    let nb = mesh.bubbles.len();
    let (mut trace_rhs, mut work_rhs, mut gas_rate, mut gas_area) = (0.0, 0.0, 0.0, 0.0);
    for b in 0..nb {
        let w = mesh.bubbles[b].weight;
        let a = measures::bubble_area(mesh, b);
        let a_dot = measures::bubble_area_rate(mesh, b, &sol.velocity, sol.expansion_rate);
        let pg = input.gas_pressure[b];
        trace_rhs += 2.0 * params.de * w * a * pg - params.inv_capillary * measures::arc_length(mesh, b);
        work_rhs +=
            params.de * w * pg * a_dot - params.inv_capillary * measures::arc_length_rate(mesh, b, &sol.velocity);
        gas_rate += w * a_dot;
        gas_area += w * a;
    }
    Identities {
        trace_lhs: -2.0 * params.de * int_p + int_tr,
        trace_rhs,
        work_lhs: work,
        work_rhs,
        gas_rate,
        cell_rate: 2.0 * sol.expansion_rate * (measures::fluid_area(mesh) + gas_area),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::domain::Domain;
    use crate::fem::measures;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::physics::geometry::{Configuration, HexCell};

    fn hex(conf: Configuration, h: f64) -> Mesh {
        mesh_domain(
            &Domain::hex_cell(&HexCell::paper(conf, 3.0)),
            &MeshOptions::with_h(h),
            None,
        )
        .unwrap()
    }

    fn solve(mesh: &Mesh, params: StokesParams, pg: &[f64], tau: Option<&[[f64; 3]]>) -> (StokesSolution, Identities) {
        let input = StokesInput {
            gas_pressure: pg,
            polymer_stress: tau,
            forcing: Forcing::default(),
        };
        let sol = StokesSystem::new(mesh).solve(mesh, &params, &input).unwrap();
        let id = identities(mesh, &params, &input, &sol);
        (sol, id)
    }

    #[test]
    fn trace_identity_eq22_and_incompressibility_hold_to_solver_tolerance() {
        for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
            let mesh = hex(conf, 0.15);
            let nq = StokesSystem::stress_rule().len();
            // A non-trivial polymer stress and unequal pressures, finite Γ.
            let tau: Vec<[f64; 3]> = (0..mesh.triangles.len() * nq)
                .map(|i| {
                    let s = (i as f64 * 0.37).sin();
                    [0.3 * s, 0.1 * s * s, -0.2 * s]
                })
                .collect();
            let params = StokesParams {
                de: 9.0,
                beta: 0.5,
                inv_capillary: 0.2,
            };
            let (sol, id) = solve(&mesh, params, &[1.0, 0.7], Some(&tau));
            assert!(sol.expansion_rate > 0.0);
            assert!(id.defect() < 1e-10, "{conf:?}: {id:?}");
            assert!((id.gas_rate - id.cell_rate).abs() < 1e-10 * id.gas_rate.abs(), "{id:?}");
        }
    }

    #[test]
    fn initial_flow_scales_as_one_over_solvent_viscosity() {
        let mesh = hex(Configuration::TwoLargeOneSmall, 0.2);
        let run = |beta: f64| {
            solve(
                &mesh,
                StokesParams {
                    de: 9.0,
                    beta,
                    inv_capillary: 0.0,
                },
                &[1.0, 1.0],
                None,
            )
            .0
        };
        let (s0, s8) = (run(0.0), run(0.8));
        assert!((s8.expansion_rate * 0.2 - s0.expansion_rate).abs() < 1e-11 * s0.expansion_rate);
        for (a, b) in s0.velocity.iter().zip(&s8.velocity) {
            assert!((b[0] * 0.2 - a[0]).abs() < 1e-10 && (b[1] * 0.2 - a[1]).abs() < 1e-10);
        }
    }

    #[test]
    fn equal_bubbles_grow_alike_and_match_the_monodisperse_cell() {
        let cell = HexCell {
            spacing: 3.0,
            r1: 0.8,
            r2: 0.8,
        };
        let params = StokesParams {
            de: 9.0,
            beta: 0.0,
            inv_capillary: 0.0,
        };
        let mesh = mesh_domain(&Domain::hex_cell(&cell), &MeshOptions::with_h(0.08), None).unwrap();
        let (sol, _) = solve(&mesh, params, &[1.0, 1.0], None);
        let r1 = measures::bubble_area_rate(&mesh, 0, &sol.velocity, sol.expansion_rate);
        let r2 = measures::bubble_area_rate(&mesh, 1, &sol.velocity, sol.expansion_rate);
        assert!((r1 - r2).abs() < 1e-5 * r1, "{r1} vs {r2}");
        let mono = mesh_domain(&Domain::monodisperse_cell(3.0, 0.8), &MeshOptions::with_h(0.08), None).unwrap();
        let (ms, mid) = solve(&mono, params, &[1.0], None);
        let rm = measures::bubble_area_rate(&mono, 0, &ms.velocity, ms.expansion_rate);
        assert!((rm - r1).abs() < 1e-5 * r1, "{rm} vs {r1}");
        assert!((ms.expansion_rate - sol.expansion_rate).abs() < 1e-5 * sol.expansion_rate);
        assert!(mid.defect() < 1e-10, "{mid:?}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mesh = hex(Configuration::TwoLargeOneSmall, 0.4);
        let params = StokesParams {
            de: 9.0,
            beta: 0.0,
            inv_capillary: 0.0,
        };
        let mut sys = StokesSystem::new(&mesh);
        let input = StokesInput {
            gas_pressure: &[1.0],
            polymer_stress: None,
            forcing: Forcing::default(),
        };
        assert!(
            sys.solve(&mesh, &params, &input)
                .unwrap_err()
                .to_string()
                .contains("1 gas pressures")
        );
        let short = [[0.0; 3]; 3];
        let input = StokesInput {
            gas_pressure: &[1.0, 1.0],
            polymer_stress: Some(&short),
            forcing: Forcing::default(),
        };
        assert!(
            sys.solve(&mesh, &params, &input)
                .unwrap_err()
                .to_string()
                .contains("polymer stress")
        );
        // An inverted element is reported.
        let mut bad = mesh.clone();
        let t = bad.triangles[0];
        bad.nodes[t[3]] = bad.nodes[t[2]];
        let input = StokesInput {
            gas_pressure: &[1.0, 1.0],
            polymer_stress: None,
            forcing: Forcing::default(),
        };
        let err = StokesSystem::new(&bad).solve(&bad, &params, &input).unwrap_err();
        assert!(matches!(err, StokesError::Inverted { .. }), "{err}");
    }
}
