//! The doubly periodic cell of a foam as a domain of the 2-D step ([`super::cell::Cell`]).
//!
//! The mesh is a mesh of the torus ([`PeriodicMesh`]): every bubble whole (weight 1), nodes
//! stored once and reduced to the cell, elements seeing them through lattice shifts. The
//! flow is [`crate::fem::periodic_stokes`]'s: `u = G x + ũ` with ũ periodic and the
//! symmetric macroscopic gradient G fixed by free expansion (the mean Cauchy stress of the
//! cell, fluid and gas and tension, is zero; docs/foam.md, "The free-expansion
//! condition"). The frame is the lattice `[L1x, L1y, L2x, L2y]`, moving as `L̇ = G L`.
//!
//! **Units.** The step works in the paper's scaling (eq 12): solvent viscosity `1 − β`,
//! bubble traction `De P_g`, tension `1/Γ`, pressure reported as `P = p/De` — exactly the
//! scaling of [`crate::fem::stokes`] for the hex cell, so one [`super::step::Stepper`]
//! serves both and a p6mm patch of the hex lattice must reproduce the hex run (the
//! cross-check of docs/foam.md).
//!
//! **Identities checked on every factorised solve** (the analogues of the hex cell's
//! trace identity and eq 22): the cell grows as fast as its gas, `tr G |Y| = Σ_b ȧ_b`
//! (the continuity equation tested with q = 1), and the mean stress the solve imposed is
//! zero, `Σ̄ = 0`, relative to the gas term `De Σ_b P_b A_b / |Y|`.

use super::cell::{Cell, Flow, Grad};
use super::state::{CellState, Sym2};
use crate::fem::basis::edge_point;
use crate::fem::diffusion::mass_action;
use crate::fem::domain::Point;
use crate::fem::periodic_stokes::{Gradient, PeriodicFlow, PeriodicInput, PeriodicStokesSystem};
use crate::fem::quadrature;
use crate::fem::stokes::{Factor, StokesError, StokesParams, StokesSystem};
use crate::fem::torus_mesh::PeriodicMesh;
use crate::geom::lattice::Lattice;

/// The periodic cell of a foam (module docs).
pub struct PeriodicCell {
    mesh: PeriodicMesh,
    stokes: PeriodicStokesSystem,
    params: StokesParams,
}

/// `[L1, L2]` of a frame.
fn lattice_of(frame: &[f64]) -> (Point, Point) {
    ([frame[0], frame[1]], [frame[2], frame[3]])
}

/// `M = L_new L_old⁻¹`, the columns of L the lattice vectors.
fn lattice_map(old: &[f64], new: &[f64]) -> Grad {
    let ((a1, a2), (b1, b2)) = (lattice_of(old), lattice_of(new));
    let det = a1[0] * a2[1] - a2[0] * a1[1];
    // L_old⁻¹ = [[a2y, −a2x], [−a1y, a1x]] / det.
    let inv = [[a2[1] / det, -a2[0] / det], [-a1[1] / det, a1[0] / det]];
    let l = [[b1[0], b2[0]], [b1[1], b2[1]]];
    std::array::from_fn(|i| std::array::from_fn(|j| l[i][0] * inv[0][j] + l[i][1] * inv[1][j]))
}

fn apply_grad(g: &Grad, x: Point) -> Point {
    [g[0][0] * x[0] + g[0][1] * x[1], g[1][0] * x[0] + g[1][1] * x[1]]
}

impl PeriodicCell {
    /// The step's flow of a periodic solution: the nodal velocity `G x + ũ` at the stored
    /// nodes, the pressure in units of De, G as a matrix; `scale` multiplies the whole
    /// solution (De for the pressure responses, whose unit load is `P_b = 1`, not `P_g = 1`).
    fn flow(&self, f: PeriodicFlow, scale: f64) -> Flow {
        let g = f.gradient_matrix();
        let velocity = self
            .mesh
            .nodes
            .iter()
            .zip(&f.periodic_velocity)
            .map(|(x, u)| {
                let a = apply_grad(&g, *x);
                [scale * (a[0] + u[0]), scale * (a[1] + u[1])]
            })
            .collect();
        Flow {
            velocity,
            pressure: f.pressure.iter().map(|p| scale * p / self.params.de).collect(),
            gradient: g.map(|r| r.map(|v| scale * v)),
            frame: self.mesh.lattice.components().to_vec(),
        }
    }
}

impl Cell for PeriodicCell {
    type Mesh = PeriodicMesh;
    const FREE_FILMS: bool = true;

    fn new(mesh: PeriodicMesh, params: StokesParams) -> Self {
        Self {
            mesh,
            stokes: PeriodicStokesSystem::new(),
            params,
        }
    }

    fn mesh(&self) -> &PeriodicMesh {
        &self.mesh
    }

    fn mesh_mut(&mut self) -> &mut PeriodicMesh {
        &mut self.mesh
    }

    fn apply(state: &CellState, mesh: &mut PeriodicMesh) {
        mesh.nodes.clone_from(&state.nodes);
        let (l1, l2) = lattice_of(&state.frame);
        mesh.lattice = Lattice { l1, l2 };
        for (b, c) in mesh.bubbles.iter_mut().zip(&state.centres) {
            b.centre = *c;
        }
    }

    fn nodes(mesh: &PeriodicMesh) -> &[Point] {
        &mesh.nodes
    }

    fn bubble_area(mesh: &PeriodicMesh, b: usize) -> f64 {
        mesh.bubble_area(b)
    }

    fn fluid_area(mesh: &PeriodicMesh) -> f64 {
        mesh.fluid_area()
    }

    fn integrate_p2(mesh: &PeriodicMesh, values: &[f64]) -> f64 {
        // Σ_i (M c)_i = ∫ c Σ_i φ_i = ∫ c: the P2 basis is a partition of unity.
        mass_action(mesh, values).iter().sum()
    }

    fn area_rate(mesh: &PeriodicMesh, b: usize, flow: &Flow) -> f64 {
        let rule = quadrature::interval(StokesSystem::EDGE_POINTS);
        let (u, g) = (&flow.velocity, &flow.gradient);
        // Shifts s·L of this mesh, as the flow's own lattice vectors: M = L_flow L_mesh⁻¹.
        let m = lattice_map(&mesh.lattice.components(), &flow.frame);
        let c = mesh.bubbles[b].centre;
        let mut rate = 0.0;
        for e in mesh.boundary_edges.iter().filter(|e| e.bubble == b) {
            let (x, ce) = (mesh.edge_nodes(e), mesh.edge_centre(e));
            // The velocity on the image of the bubble around its stored centre c: the edge's
            // point x (in its triangle's frame, around the image ce of the centre) is
            // y = x − ce + c there, and u(y) = u_node + G (y − x_node) (module docs of
            // `super::cell`), the offset y − x_node a lattice shift, taken in the flow's
            // lattice. The edges of one bubble lie in different frames, so the velocity must
            // be taken in one image for the flux of the constant part to cancel around the
            // curve.
            let v: [[f64; 2]; 3] = std::array::from_fn(|k| {
                let node = e.nodes[k];
                let s = mesh.nodes[node];
                let shift = apply_grad(&m, [x[k][0] - ce[0] + c[0] - s[0], x[k][1] - ce[1] + c[1] - s[1]]);
                let d = apply_grad(g, shift);
                [u[node][0] + d[0], u[node][1] + d[1]]
            });
            for (s, w) in rule.points.iter().zip(&rule.weights) {
                let ep = edge_point(&x, s[0], *w);
                let mut w = [0.0; 2];
                for k in 0..3 {
                    w[0] += ep.phi[k] * v[k][0];
                    w[1] += ep.phi[k] * v[k][1];
                }
                // n points out of the fluid, into the bubble: the bubble's outward normal is −n.
                rate -= ep.ds * (w[0] * ep.normal[0] + w[1] * ep.normal[1]);
            }
        }
        rate
    }

    fn frame_rates(g: &Grad, frame: &[f64]) -> Vec<f64> {
        let (l1, l2) = lattice_of(frame);
        let (r1, r2) = (apply_grad(g, l1), apply_grad(g, l2));
        vec![r1[0], r1[1], r2[0], r2[1]]
    }

    fn follow_frame(state: &mut CellState, old: &[f64]) {
        let m = lattice_map(old, &state.frame);
        for c in &mut state.centres {
            *c = apply_grad(&m, *c);
        }
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        state.scale *= det.abs().sqrt();
    }

    fn deformation_jump(old: &[f64], new: &[f64]) -> Option<Grad> {
        Some(lattice_map(old, new))
    }

    fn velocity_jump(g: &Grad) -> Option<Grad> {
        Some(*g)
    }

    fn solve(
        &mut self,
        pg: &[f64],
        tau: &[Sym2],
        factor: Factor,
        floor: Option<[f64; 2]>,
    ) -> Result<(Flow, f64, [f64; 2]), StokesError> {
        let pressure: Vec<f64> = pg.iter().map(|p| self.params.de * p).collect();
        let input = PeriodicInput {
            viscosity: 1.0 - self.params.beta,
            bubble_pressure: &pressure,
            inv_capillary: self.params.inv_capillary,
            extra_stress: Some(tau),
            gradient: Gradient::FREE,
            body: None,
            divergence: None,
        };
        let raw = self.stokes.solve_with(&self.mesh, &input, factor)?;
        let Some(floor) = floor else {
            return Ok((self.flow(raw, 1.0), 0.0, [0.0; 2]));
        };
        let sigma = raw.mean_stress(&self.mesh, &input);
        let flow = self.flow(raw, 1.0);
        let mesh = &self.mesh;
        let cell_area = mesh.cell_area();
        let gas_rate: f64 = (0..pg.len()).map(|b| Self::area_rate(mesh, b, &flow)).sum();
        let cell_rate = (flow.gradient[0][0] + flow.gradient[1][1]) * cell_area;
        let gas_stress: f64 = pressure
            .iter()
            .enumerate()
            .map(|(b, p)| p * mesh.bubble_area(b))
            .sum::<f64>()
            / cell_area;
        let scales = [cell_rate.abs().max(gas_rate.abs()), gas_stress.abs()];
        let defects = [
            (cell_rate - gas_rate).abs() / scales[0].max(floor[0]).max(f64::MIN_POSITIVE),
            sigma.iter().fold(0.0f64, |m, s| m.max(s.abs())) / scales[1].max(floor[1]).max(f64::MIN_POSITIVE),
        ];
        Ok((flow, defects[0].max(defects[1]), scales))
    }

    fn responses(&mut self) -> Result<Vec<Flow>, StokesError> {
        let de = self.params.de;
        let raw = self.stokes.pressure_responses(&self.mesh)?;
        Ok(raw.into_iter().map(|f| self.flow(f, de)).collect())
    }

    fn factor_counts(&self) -> (usize, usize) {
        self.stokes.factor_counts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesher::{MeshOptions, mesh_domain};
    use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use crate::hex::cell::SymmetryCell;
    use crate::hex::polymer::Polymer;
    use crate::hex::state::diagnostics_of;
    use crate::hex::step::Stepper;
    use crate::physics::gas::GasLaw;
    use crate::physics::geometry::{Configuration, HexCell};
    use crate::physics::packing::Packing;
    use crate::physics::params::Dimensionless;

    /// The Fig. 5 β = 1/2 fluid (De = 9, N = 10), with tension `gamma`.
    fn fluid(gamma: f64, n: f64) -> Dimensionless {
        Dimensionless {
            beta: 0.5,
            n,
            gamma,
            ..Dimensionless::default()
        }
    }

    fn patch(cell: &HexCell, copies: [usize; 2], h: f64) -> PeriodicMesh {
        let p = Packing::hex_lattice(cell, copies).unwrap();
        let lattice = Lattice::new(p.lattice[0], p.lattice[1]).unwrap();
        let bubbles: Vec<PeriodicBubble> = p
            .centres
            .iter()
            .zip(&p.radii)
            .map(|(&centre, &radius)| PeriodicBubble { centre, radius })
            .collect();
        mesh_torus(&lattice, &bubbles, &MeshOptions::with_h(h), None).unwrap()
    }

    /// One accepted foam step of `dt`, its identities checked.
    fn foam_step(foam: &mut Stepper<PeriodicCell>, state: &mut CellState, dt: f64) {
        let (next, report) = foam.step(state, dt).unwrap();
        assert!(
            report.identity_defect < 1e-9,
            "identity defect {}",
            report.identity_defect
        );
        foam.accept(next.t);
        *state = next;
    }

    /// Fixed steps of `dt` to `steps · dt` on both cells; the bubble areas at every step
    /// (hex: bubble 1, bubble 2; foam: the patch's mean area of each size).
    fn run_both(cell: &HexCell, fluid: Dimensionless, h: f64, dt: f64, steps: usize) -> Vec<([f64; 2], [f64; 2])> {
        let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
        let instantaneous = fluid.n.is_infinite();
        let hex_mesh = mesh_domain(
            &crate::fem::domain::Domain::hex_cell(cell),
            &MeshOptions::with_h(h),
            None,
        )
        .unwrap();
        let mut hs = CellState::initial(&hex_mesh, &gas, instantaneous);
        let mut hex: Stepper<SymmetryCell> = Stepper::on(hex_mesh, fluid, Polymer::paper(fluid.beta), &hs);
        let torus = patch(cell, [1, 1], h);
        // Sizes of the patch's bubbles (largest first): which is bubble 1 (radius r1).
        let is_one: Vec<bool> = torus
            .bubbles
            .iter()
            .map(|b| (b.radius - cell.r1).abs() < 1e-12)
            .collect();
        let mut fs = CellState::initial_periodic(&torus, &gas, instantaneous);
        let mut foam: Stepper<PeriodicCell> = Stepper::on(torus, fluid, Polymer::paper(fluid.beta), &fs);
        let scales = hex.identity_scales(&hs).unwrap();
        hex.set_reference(hex.total_gas(), hex.length_scale(), scales);
        let scales = foam.identity_scales(&fs).unwrap();
        foam.set_reference(foam.total_gas(), foam.length_scale(), scales);
        let mut out = Vec::new();
        for _ in 0..steps {
            let (next, _) = hex.step(&hs, dt).unwrap();
            hex.accept(next.t);
            hs = next;
            foam_step(&mut foam, &mut fs, dt);
            let dh = diagnostics_of::<SymmetryCell>(hex.mesh(), &hs, &gas);
            let df = diagnostics_of::<PeriodicCell>(foam.mesh(), &fs, &gas);
            let mean = |one: bool| {
                let v: Vec<f64> = (0..is_one.len())
                    .filter(|&b| is_one[b] == one)
                    .map(|b| df.areas[b])
                    .collect();
                v.iter().sum::<f64>() / v.len() as f64
            };
            out.push(([dh.areas[0], dh.areas[1]], [mean(true), mean(false)]));
        }
        out
    }

    /// A patch of the 2L:1S lattice run as a periodic foam follows the hex cell: the
    /// same area ratio to the discretisation error of two different meshes at the same h.
    #[test]
    fn lattice_patch_follows_the_hex_cell() {
        for (configuration, tol) in [
            (Configuration::TwoLargeOneSmall, 1e-3),
            (Configuration::OneLargeTwoSmall, 1e-3),
        ] {
            let cell = HexCell::paper(configuration, 3.0);
            let areas = run_both(&cell, fluid(f64::INFINITY, 10.0), 0.15, 0.01, 10);
            let mut worst: f64 = 0.0;
            for (hex, foam) in &areas {
                let (rh, rf) = (hex[1] / hex[0], foam[1] / foam[0]);
                worst = worst.max((rf - rh).abs() / rh);
            }
            let (hex, foam) = areas.last().unwrap();
            eprintln!("{configuration:?}: hex {hex:?} foam {foam:?}: largest relative ratio difference {worst:e}");
            assert!(worst < tol, "{configuration:?}: {worst}");
            // And the areas grew (the test would pass trivially at rest).
            assert!(foam[0] > 1.1 * std::f64::consts::PI * cell.r1 * cell.r1);
        }
    }

    /// Steps of `dt` of the foam on `mesh`; per step the bubble areas and the gas defect
    /// `|gas − gas₀| / gas₀`.
    fn run_foam(mesh: PeriodicMesh, fluid: Dimensionless, dt: f64, steps: usize) -> Vec<(Vec<f64>, f64)> {
        let gas = GasLaw::new(fluid.pa_over_pg0, fluid.phi);
        let mut s = CellState::initial_periodic(&mesh, &gas, fluid.n.is_infinite());
        let mut foam: Stepper<PeriodicCell> = Stepper::on(mesh, fluid, Polymer::paper(fluid.beta), &s);
        let scales = foam.identity_scales(&s).unwrap();
        foam.set_reference(foam.total_gas(), foam.length_scale(), scales);
        let g0 = foam.total_gas();
        (0..steps)
            .map(|_| {
                foam_step(&mut foam, &mut s, dt);
                let d = diagnostics_of::<PeriodicCell>(foam.mesh(), &s, &gas);
                assert!(d.min_eig_a > 0.0);
                (d.areas, ((d.gas - g0) / g0).abs())
            })
            .collect()
    }

    /// Renumbering the bubbles, or moving every bubble by a lattice vector, gives the same
    /// sizes to round-off; the gas is conserved to round-off at every step (finite N, with
    /// tension). A translation by a vector that is not a lattice vector moves nodes across
    /// the cell's sides, so that they are stored through other lattice images: the test of
    /// the step's frame bookkeeping (docs/foam.md, "Area rates across frames"). Its sizes
    /// agree to the geometry block of the step's Jacobian (`super::step`): the difference
    /// quotients that apply it see the nodes' stored positions through a truncation error
    /// of 1e-5 of J, which moves a step's result by about 1e-9 (6e-10 here, 1.6e-14 before
    /// the block), a millionth of the time error; the bound is the block's Krylov
    /// tolerance, 1e-8.
    #[test]
    fn translation_relabelling_and_gas() {
        let cell = HexCell::paper(Configuration::OneLargeTwoSmall, 3.0);
        let mesh = patch(&cell, [1, 1], 0.2);
        let f = fluid(20.0, 1.0);
        let base = run_foam(mesh.clone(), f, 0.01, 6);
        let l1 = mesh.lattice.l1;
        let by_lattice = run_foam(
            mesh.translated([l1[0] - mesh.lattice.l2[0], l1[1] - mesh.lattice.l2[1]]),
            f,
            0.01,
            6,
        );
        let moved = run_foam(mesh.translated([0.37, -1.21]), f, 0.01, 6);
        // Renumber the bubbles: bubble k of the new mesh is bubble perm[k] of the old.
        let perm = [2, 0, 1];
        let mut relabelled = mesh.clone();
        relabelled.bubbles = perm.iter().map(|&k| mesh.bubbles[k]).collect();
        for e in &mut relabelled.boundary_edges {
            e.bubble = perm.iter().position(|&k| k == e.bubble).unwrap();
        }
        let renumbered = run_foam(relabelled, f, 0.01, 6);
        let (mut dl, mut dt, mut dr, mut gas): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
        for (((a, b), c), l) in base.iter().zip(&moved).zip(&renumbered).zip(&by_lattice) {
            for k in 0..3 {
                dl = dl.max((a.0[k] - l.0[k]).abs() / a.0[k]);
                dt = dt.max((a.0[k] - b.0[k]).abs() / a.0[k]);
                dr = dr.max((c.0[k] - a.0[perm[k]]).abs() / a.0[perm[k]]);
            }
            gas = gas.max(a.1).max(b.1).max(c.1).max(l.1);
        }
        eprintln!(
            "lattice translation {dl:e}, other translation {dt:e}, relabelling {dr:e}, gas defect {gas:e}; areas {:?}",
            base.last().unwrap().0
        );
        assert!(dl < 1e-12 && dr < 1e-12, "{dl} {dr}");
        assert!(dt < 1e-8, "{dt}");
        assert!(gas < 1e-12, "{gas}");
        assert!(base.last().unwrap().0[0] > 1.2 * base[0].0[0].min(std::f64::consts::PI));
    }

    /// One bubble in a growing cell tends to the circle in an annulus of the same fluid
    /// area: at t = 0⁺ (A = I, Γ = ∞, P_g = 1) `ȧ/a = De (1 + a/X)/(1 − β)` (docs/model.md),
    /// the difference falling as the cell grows.
    #[test]
    fn dilute_limit_is_the_circle_in_an_annulus() {
        let f = fluid(f64::INFINITY, f64::INFINITY);
        let params = StokesParams {
            de: f.de,
            beta: f.beta,
            inv_capillary: 0.0,
        };
        let mut errors = Vec::new();
        for side in [3.0, 3.6, 4.5] {
            let s3 = 3f64.sqrt();
            let lattice = Lattice::new([side, 0.0], [0.5 * side, 0.5 * s3 * side]).unwrap();
            let bubble = PeriodicBubble {
                centre: [0.3 * side, 0.2 * side],
                radius: 1.0,
            };
            let mesh = mesh_torus(&lattice, &[bubble], &MeshOptions::with_h(0.1), None).unwrap();
            let gas = GasLaw::new(f.pa_over_pg0, f.phi);
            let state = CellState::initial_periodic(&mesh, &gas, true);
            let mut cell = PeriodicCell::new(mesh, params);
            let tau = vec![crate::hex::state::IDENTITY.map(|_| 0.0); state.a.len()];
            let (flow, _, _) = cell.solve(&[1.0], &tau, Factor::Fresh, Some([0.0; 2])).unwrap();
            let m = cell.mesh();
            let a = m.bubble_area(0);
            let x = m.fluid_area();
            let rate = PeriodicCell::area_rate(m, 0, &flow) / a;
            let annulus = f.de * (1.0 + a / x) / (1.0 - f.beta);
            errors.push((x, (rate - annulus).abs() / annulus));
        }
        let orders: Vec<f64> = errors
            .windows(2)
            .map(|w| (w[0].1 / w[1].1).ln() / (w[1].0 / w[0].0).ln())
            .collect();
        eprintln!("dilute limit: (fluid area, relative difference) {errors:?}, orders in 1/X {orders:?}");
        assert!(errors[2].1 < errors[1].1 && errors[1].1 < errors[0].1);
        assert!(orders.iter().all(|&p| p > 1.5), "{orders:?}");
    }
}
