//! What the run loop ([`super::run`]) needs from a cell beyond the step's [`Cell`]: the
//! initial mesh and state of a case, remeshing, the field snapshot, and the mesh record of a
//! checkpoint. One loop serves the hex symmetry cell and the periodic cell of a foam
//! (docs/foam.md, "One model, two cells"); the field transfer of a remesh is the one of
//! [`crate::fem::transfer`], generic over the mesh.

use super::case::{CellChoice, HexCase};
use super::cell::{Cell, Flow, SymmetryCell};
use super::checkpoint::{MeshRecord, SymmetryRecord};
use super::periodic_cell::PeriodicCell;
use super::state::{CellState, eigenvalues};
use crate::fem::domain::Point;
use crate::fem::mesh::{EDGE_VERTICES, Mesh};
use crate::fem::mesher::{MeshOptions, mesh_domain};
use crate::fem::remesh::RemeshOptions;
use crate::fem::stokes::StokesSystem;
use crate::fem::torus_mesh::{PeriodicMesh, mesh_torus};
use crate::fem::transfer::TransferMesh;
use crate::geom::laguerre::laguerre_cells;
use crate::model::ModelError;
use crate::model::frame::{UnstructuredGrid, mesh_grid, periodic_grid};
use crate::physics::gas::GasLaw;

/// A cell the run loop can run (module docs).
pub trait RunCell: Cell<Mesh: TransferMesh> + Sized {
    /// The mesh of `case` at t = 0.
    fn initial_mesh(case: &HexCase) -> Result<Self::Mesh, ModelError>;
    /// The state at rest on `mesh` (P_g = 1, c = Φ, A = I in one mode).
    fn initial_state(mesh: &Self::Mesh, gas: &GasLaw, instantaneous: bool) -> CellState;
    /// A fresh mesh as [`RunCell::remesh`] without bubble `b` (dissolved; the others keep
    /// their order), or `None` where the cell cannot lose a bubble (the hex cell's geometry
    /// is that of both bubbles).
    fn remesh_without(mesh: &Self::Mesh, options: &RemeshOptions, b: usize) -> Option<Result<Self::Mesh, String>>;
    /// Nodal weights on `new` of where the gas of bubble `b` of `old`, dissolved, goes into
    /// the fluid: `(1 − d/reach)²` at distance d < `reach` from the bubble's centroid
    /// (nearest images), 0 beyond (the caller keeps Henry's nodes out and normalises).
    fn dissolution_weights(old: &Self::Mesh, b: usize, new: &Self::Mesh, reach: f64) -> Vec<f64>;
    /// Why `mesh` should be replaced, or `None`.
    fn needs_remesh(mesh: &Self::Mesh, options: &RemeshOptions) -> Option<String>;
    /// A fresh mesh of the deformed domain of `mesh`, sized by its film thickness, with the
    /// same bubbles (in the same order) and each bubble's area kept.
    fn remesh(mesh: &Self::Mesh, options: &RemeshOptions) -> Result<Self::Mesh, String>;
    /// The field snapshot of `state` on `mesh` (its geometry applied) with its flow.
    fn snapshot(mesh: &Self::Mesh, state: &CellState, flow: Option<&Flow>) -> UnstructuredGrid;
    /// The connectivity of `mesh`, for a checkpoint (the nodes and frame are the state's).
    fn record(mesh: &Self::Mesh) -> MeshRecord;
    /// The mesh of a checkpoint: `record` with the geometry of `state`, checked against the
    /// case's initial mesh `template` (an error says what does not fit).
    fn restore(record: &MeshRecord, template: &Self::Mesh, state: &CellState) -> Result<Self::Mesh, String>;
    /// Number of values of the frame on `mesh`.
    fn frame_len(mesh: &Self::Mesh) -> usize;
    /// Each bubble's number of neighbours in the state of `mesh` (empty where the layout
    /// has no such columns, the hex cell).
    fn neighbours(mesh: &Self::Mesh, state: &CellState) -> Vec<usize>;
    /// The thinnest film between two bubbles and a point on it, where the cell watches its
    /// films (`None` in the hex cell, whose films are fixed by symmetry).
    fn thinnest_film(mesh: &Self::Mesh) -> Option<(f64, Point)>;
}

/// The remesh settings of a case: `h` the element size in units of R0 as the cell grows (so
/// the element count grows with the cell area), and films get `elements_across` elements
/// however thin they become (down to `h/20`).
pub fn remesh_options(case: &HexCase) -> RemeshOptions {
    RemeshOptions {
        elements_across: case.mesh.elements_across,
        ..RemeshOptions::with_h(case.mesh.h)
    }
}

/// The cell data both cells write: the mean over each element's material points of
/// λ_max − λ_min of A (first mode) and of its components.
fn tensor_cells(elements: usize, state: &CellState, grid: &mut UnstructuredGrid) {
    let nq = StokesSystem::stress_rule().len();
    let mut diff = Vec::with_capacity(elements);
    let mut comps = [Vec::new(), Vec::new(), Vec::new()];
    for t in 0..elements {
        let a = &state.a[t * nq..(t + 1) * nq];
        let mean: [f64; 3] = std::array::from_fn(|k| a.iter().map(|v| v[k]).sum::<f64>() / nq as f64);
        let d = a.iter().map(|v| {
            let (l1, l2) = eigenvalues(v);
            l2 - l1
        });
        diff.push(d.sum::<f64>() / nq as f64);
        for k in 0..3 {
            comps[k].push(mean[k]);
        }
    }
    grid.cell_data.push(("eigenvalue_difference_A".into(), diff));
    for (k, name) in ["A_xx", "A_xy", "A_yy"].iter().enumerate() {
        grid.cell_data.push(((*name).into(), std::mem::take(&mut comps[k])));
    }
}

/// The P1 pressure at the vertices as a P2 nodal field: its linear interpolant at the midpoints.
fn nodal_pressure(triangles: &[[usize; 6]], n_nodes: usize, pressure: &[f64]) -> Vec<f64> {
    let mut p = vec![0.0; n_nodes];
    p[..pressure.len()].copy_from_slice(pressure);
    for tri in triangles {
        for (m, [i, j]) in EDGE_VERTICES.iter().enumerate() {
            p[tri[3 + m]] = 0.5 * (pressure[tri[*i]] + pressure[tri[*j]]);
        }
    }
    p
}

impl RunCell for SymmetryCell {
    fn initial_mesh(case: &HexCase) -> Result<Mesh, ModelError> {
        let domain = case
            .cell
            .domain()
            .ok_or_else(|| ModelError::Mesh("the periodic cell is not a symmetry cell".into()))?;
        mesh_domain(&domain, &MeshOptions::with_h(case.mesh.h), None).map_err(|e| ModelError::Mesh(e.to_string()))
    }

    fn initial_state(mesh: &Mesh, gas: &GasLaw, instantaneous: bool) -> CellState {
        CellState::initial(mesh, gas, instantaneous)
    }

    fn needs_remesh(mesh: &Mesh, options: &RemeshOptions) -> Option<String> {
        crate::fem::remesh::needs_remesh(mesh, options)
    }

    fn remesh(mesh: &Mesh, options: &RemeshOptions) -> Result<Mesh, String> {
        crate::fem::remesh::remesh(mesh, options).map_err(|e| e.to_string())
    }

    fn remesh_without(_mesh: &Mesh, _options: &RemeshOptions, _b: usize) -> Option<Result<Mesh, String>> {
        None
    }

    /// (Never asked: the hex cell does not lose a bubble.) Uniform.
    fn dissolution_weights(_old: &Mesh, _b: usize, new: &Mesh, _reach: f64) -> Vec<f64> {
        vec![1.0; new.n_nodes()]
    }

    fn snapshot(mesh: &Mesh, state: &CellState, flow: Option<&Flow>) -> UnstructuredGrid {
        let mut g = mesh_grid(mesh);
        tensor_cells(mesh.triangles.len(), state, &mut g);
        // Data-set values: the time (ParaView reads `TimeValue`), and what is needed to draw
        // the foam around the cell: each mirror side as (n_x, n_y, offset) with n·x = offset
        // on the line, the bubble centres, and the lattice scale L/L0.
        g.field_data.push(("TimeValue".into(), vec![state.t]));
        let mirrors = mesh.sides.iter().enumerate().filter_map(|(k, side)| match side {
            crate::fem::domain::SideKind::Mirror { normal, .. } => Some([normal[0], normal[1], state.frame[k]]),
            _ => None,
        });
        g.field_data.push(("mirror_lines".into(), mirrors.flatten().collect()));
        g.field_data.push((
            "bubble_centres".into(),
            state.centres.iter().flatten().copied().collect(),
        ));
        g.field_data.push(("lattice_scale".into(), vec![state.scale]));
        if !state.c.is_empty() {
            g.point_data.push(("c".into(), state.c.clone()));
        }
        if let Some(f) = flow {
            g.field_data.push(("expansion_rate".into(), vec![f.expansion_rate()])); // ε = L̇/L (io::foam)
            g.point_vectors.push((
                "velocity".into(),
                f.velocity.iter().map(|u| [u[0], u[1], 0.0]).collect(),
            ));
            g.point_data
                .push(("P".into(), nodal_pressure(&mesh.triangles, mesh.n_nodes(), &f.pressure)));
        }
        g
    }

    fn record(mesh: &Mesh) -> MeshRecord {
        MeshRecord::Symmetry(SymmetryRecord::of(mesh))
    }

    fn restore(record: &MeshRecord, template: &Mesh, state: &CellState) -> Result<Mesh, String> {
        let MeshRecord::Symmetry(r) = record else {
            return Err("it holds the mesh of a periodic cell, not of the hex cell".into());
        };
        r.check(state.nodes.len(), template.sides.len())?;
        Ok(r.mesh(template, state))
    }

    fn frame_len(mesh: &Mesh) -> usize {
        mesh.sides.len()
    }

    fn neighbours(_mesh: &Mesh, _state: &CellState) -> Vec<usize> {
        Vec::new()
    }

    fn thinnest_film(_mesh: &Mesh) -> Option<(f64, Point)> {
        None
    }
}

impl RunCell for PeriodicCell {
    fn initial_mesh(case: &HexCase) -> Result<PeriodicMesh, ModelError> {
        let CellChoice::Periodic { .. } = &case.cell else {
            return Err(ModelError::Mesh("a symmetry cell is not the periodic cell".into()));
        };
        let (lattice, bubbles) = case
            .cell
            .periodic_bubbles()
            .ok_or_else(|| ModelError::Mesh("the lattice of the periodic cell is degenerate".into()))?;
        let mesh = mesh_torus(&lattice, &bubbles, &MeshOptions::with_h(case.mesh.h), None)
            .map_err(|e| ModelError::Mesh(e.to_string()))?;
        // Films thinner than `elements_across · h` get their elements across from the
        // start, as a remesh would give them after the first steps.
        let options = remesh_options(case);
        match Self::needs_remesh(&mesh, &options) {
            Some(_) => Self::remesh(&mesh, &options).map_err(ModelError::Mesh),
            None => Ok(mesh),
        }
    }

    fn initial_state(mesh: &PeriodicMesh, gas: &GasLaw, instantaneous: bool) -> CellState {
        CellState::initial_periodic(mesh, gas, instantaneous)
    }

    fn needs_remesh(mesh: &PeriodicMesh, options: &RemeshOptions) -> Option<String> {
        crate::fem::torus_remesh::needs_remesh_torus(mesh, options)
    }

    fn remesh(mesh: &PeriodicMesh, options: &RemeshOptions) -> Result<PeriodicMesh, String> {
        crate::fem::torus_remesh::remesh_torus(mesh, options).map_err(|e| e.to_string())
    }

    fn remesh_without(mesh: &PeriodicMesh, options: &RemeshOptions, b: usize) -> Option<Result<PeriodicMesh, String>> {
        Some(crate::fem::torus_remesh::remesh_torus_dropping(mesh, options, Some(b)).map_err(|e| e.to_string()))
    }

    fn dissolution_weights(old: &PeriodicMesh, b: usize, new: &PeriodicMesh, reach: f64) -> Vec<f64> {
        let centre = old
            .bubble_curves()
            .ok()
            .and_then(|c| c.get(b).map(|c| c.centre))
            .unwrap_or(old.bubbles[b].centre);
        new.nodes
            .iter()
            .map(|x| {
                let (d, _) = new.lattice.nearest_image([x[0] - centre[0], x[1] - centre[1]]);
                (1.0 - d[0].hypot(d[1]) / reach).max(0.0).powi(2)
            })
            .collect()
    }

    fn snapshot(mesh: &PeriodicMesh, state: &CellState, flow: Option<&Flow>) -> UnstructuredGrid {
        let mut pg = periodic_grid(mesh);
        tensor_cells(mesh.triangles.len(), state, &mut pg.grid);
        let g = &mut pg.grid.field_data;
        g.push(("TimeValue".into(), vec![state.t]));
        g.push(("lattice".into(), state.frame.clone()));
        g.push((
            "bubble_centres".into(),
            state.centres.iter().flatten().copied().collect(),
        ));
        g.push((
            "bubble_areas".into(),
            (0..mesh.bubbles.len()).map(|b| mesh.bubble_area(b)).collect(),
        ));
        g.push(("lattice_scale".into(), vec![state.scale]));
        if !state.c.is_empty() {
            pg.add_nodal("c", &state.c);
        }
        if let Some(f) = flow {
            let gr = f.gradient;
            pg.grid
                .field_data
                .push(("velocity_gradient".into(), vec![gr[0][0], gr[0][1], gr[1][0], gr[1][1]]));
            // u(x) = u_node + G (x − x_node) at each unwrapped point (crate::hex::cell).
            let (u, nodes) = (&f.velocity, &mesh.nodes);
            pg.add_vector("velocity", |n, x| {
                let d = [x[0] - nodes[n][0], x[1] - nodes[n][1]];
                [
                    u[n][0] + gr[0][0] * d[0] + gr[0][1] * d[1],
                    u[n][1] + gr[1][0] * d[0] + gr[1][1] * d[1],
                ]
            });
            pg.add_nodal("P", &nodal_pressure(&mesh.triangles, mesh.n_nodes(), &f.pressure));
        }
        pg.grid
    }

    fn record(mesh: &PeriodicMesh) -> MeshRecord {
        MeshRecord::Periodic {
            periodic: PeriodicMesh {
                nodes: Vec::new(),
                ..mesh.clone()
            },
        }
    }

    fn restore(record: &MeshRecord, template: &PeriodicMesh, state: &CellState) -> Result<PeriodicMesh, String> {
        let MeshRecord::Periodic { periodic } = record else {
            return Err("it holds the mesh of the hex cell, not of a periodic cell".into());
        };
        let live = if state.alive.is_empty() {
            template.bubbles.len()
        } else {
            state.alive.len()
        };
        let ordered = state.alive.windows(2).all(|w| w[0] < w[1])
            && state.alive.last().is_none_or(|&b| b < template.bubbles.len());
        if periodic.bubbles.len() != live || !ordered || state.frame.len() != 4 {
            return Err(format!(
                "its mesh has {} bubbles and a frame of {} values where the case has {live} bubbles left (of {}) and a \
                 lattice of 4",
                periodic.bubbles.len(),
                state.frame.len(),
                template.bubbles.len()
            ));
        }
        if periodic.shifts.len() != periodic.triangles.len() || periodic.n_vertices > state.nodes.len() {
            return Err("its mesh record is inconsistent (shifts, triangles and vertices)".into());
        }
        let nodes = state.nodes.len();
        if let Some(t) = periodic.triangles.iter().position(|t| t.iter().any(|&i| i >= nodes)) {
            return Err(format!("triangle {t} names a node beyond the {nodes} nodes"));
        }
        let nt = periodic.triangles.len();
        if let Some(k) = periodic.boundary_edges.iter().position(|e| {
            e.nodes.iter().any(|&i| i >= nodes)
                || e.triangle >= nt
                || e.local_edge >= 3
                || e.bubble >= periodic.bubbles.len()
        }) {
            return Err(format!("bubble edge {k} is out of range"));
        }
        let mut mesh = PeriodicMesh {
            nodes: state.nodes.clone(),
            ..periodic.clone()
        };
        PeriodicCell::apply(state, &mut mesh);
        Ok(mesh)
    }

    fn frame_len(_mesh: &PeriodicMesh) -> usize {
        4
    }

    fn thinnest_film(mesh: &PeriodicMesh) -> Option<(f64, Point)> {
        crate::fem::torus_remesh::thinnest_film(mesh).ok().flatten()
    }

    /// The edges of each bubble's Laguerre cell (radical Voronoi, [`laguerre_cells`]) of the
    /// discs at the bubbles' centroids with their areas: a neighbour met through two images
    /// counts twice, as two films. A mesh whose bubble boundaries cannot be traced (never
    /// after [`PeriodicMesh::validate`]) gives the discs at the stored centres.
    fn neighbours(mesh: &PeriodicMesh, state: &CellState) -> Vec<usize> {
        let n = mesh.bubbles.len();
        let radii: Vec<f64> = (0..n)
            .map(|b| (mesh.bubble_area(b).max(0.0) / std::f64::consts::PI).sqrt())
            .collect();
        let centres: Vec<Point> = match mesh.bubble_curves() {
            Ok(curves) => curves.iter().map(|c| c.centre).collect(),
            Err(_) => state.centres.clone(),
        };
        laguerre_cells(&mesh.lattice, &centres, &radii)
            .iter()
            .map(|c| c.n_neighbours())
            .collect()
    }
}
