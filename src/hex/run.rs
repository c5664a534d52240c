//! Running a hex case: adaptive time steps, run-time invariants, samples, snapshots,
//! checkpoints, and remeshing.
//!
//! The loop takes predictor–corrector steps ([`Stepper::step`]) with the step size
//! controlled by the embedded error estimate (`Δt ← Δt·clamp(0.9 √(tol/err), 0.2, 2)`),
//! lands exactly on every sample and snapshot time, and after every accepted step checks
//! the invariants of SPEC §5: total gas (relative to its initial value), the trace
//! identity and eq (22) of both Stokes solves, positive definiteness of A. A violated
//! invariant or a failed step stops the run with [`RunStatus::Failed`], after the samples
//! so far have been delivered and the last accepted state written.

use super::state::{Diagnostics, HexState, diagnostics, eigenvalues};
use super::step::{History, Stepper};
use crate::fem::domain::Domain;
use crate::fem::mesh::Mesh;
use crate::fem::mesher::{MeshOptions, mesh_domain};
use crate::io::vtu::{UnstructuredGrid, mesh_grid};
use crate::model::{InvariantReport, ModelError, ModelEvent, Observer, RunOutcome, RunStatus, SolverStats};
use crate::physics::gas::GasLaw;
use crate::physics::geometry::{Configuration, HexCell};
use crate::physics::params::{Dimensionless, ParamError, require};
use crate::radial::Numerics;
use serde::{Deserialize, Serialize};

/// Which cell is simulated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CellChoice {
    /// The bidisperse triangle of Fig. 1 with radii r1 (bubble 1, less frequent) and r2.
    Bidisperse {
        /// The cell.
        #[serde(flatten)]
        cell: HexCell,
    },
    /// The monodisperse cell of ref. \[5\]: one bubble of `radius` at spacing `spacing`.
    Monodisperse {
        /// Lattice spacing.
        spacing: f64,
        /// Initial radius.
        radius: f64,
    },
}

impl CellChoice {
    /// The paper's cell in `configuration` at spacing `spacing`.
    pub fn paper(configuration: Configuration, spacing: f64) -> Self {
        CellChoice::Bidisperse {
            cell: HexCell::paper(configuration, spacing),
        }
    }

    /// The fluid domain.
    pub fn domain(&self) -> Domain {
        match self {
            CellChoice::Bidisperse { cell } => Domain::hex_cell(cell),
            CellChoice::Monodisperse { spacing, radius } => Domain::monodisperse_cell(*spacing, *radius),
        }
    }

    /// Number of bubbles in the cell.
    pub fn bubbles(&self) -> usize {
        match self {
            CellChoice::Bidisperse { .. } => 2,
            CellChoice::Monodisperse { .. } => 1,
        }
    }

    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        match self {
            CellChoice::Bidisperse { cell } => cell.validate(prefix),
            CellChoice::Monodisperse { spacing, radius } => {
                require(&format!("{prefix}.radius"), *radius, *radius > 0.0, "a number > 0")?;
                require(
                    &format!("{prefix}.spacing"),
                    *spacing,
                    spacing.is_finite() && *spacing > 2.0 * radius,
                    "a finite spacing above twice the radius",
                )
            }
        }
    }
}

/// A hex case: fluid, cell and the space–time discretisation. The time span, the
/// sampling, the step budget, the error tolerance (`rtol`) and the snapshot times
/// (`profile_times`) come from the shared [`Numerics`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexCase {
    /// Dimensionless groups.
    pub fluid: Dimensionless,
    /// The cell.
    pub cell: CellChoice,
    /// Mesh and time-step settings.
    pub mesh: HexMesh,
}

/// Mesh and time-step settings of the hex model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HexMesh {
    /// Element size of the initial mesh.
    pub h: f64,
    /// Elements across the thinnest film when remeshing.
    pub elements_across: f64,
    /// First time step.
    pub dt_init: f64,
    /// Largest time step.
    pub dt_max: f64,
    /// Smallest time step before the run is declared failed.
    pub dt_min: f64,
}

impl Default for HexMesh {
    fn default() -> Self {
        Self {
            h: 0.08,
            elements_across: 4.0,
            dt_init: 1e-3,
            dt_max: 0.1,
            dt_min: 1e-9,
        }
    }
}

impl HexCase {
    /// Check every input; errors name the case-file field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.fluid.validate("fluid")?;
        self.cell.validate("bubbles")?;
        let m = &self.mesh;
        let pos = |n: &str, v: f64| {
            require(
                &format!("numerics.{n}"),
                v,
                v.is_finite() && v > 0.0,
                "a finite number > 0",
            )
        };
        pos("h", m.h)?;
        pos("elements_across", m.elements_across)?;
        pos("dt_init", m.dt_init)?;
        pos("dt_max", m.dt_max)?;
        pos("dt_min", m.dt_min)?;
        require("numerics.dt_min", m.dt_min, m.dt_min <= m.dt_init, "at most dt_init")?;
        Ok(())
    }
}

/// Column names of the time series.
pub fn columns(n_bubbles: usize) -> Vec<String> {
    let mut c = Vec::new();
    for b in 1..=n_bubbles {
        c.push(format!("area_{b}"));
    }
    if n_bubbles == 2 {
        c.push("area_ratio".into());
    }
    for b in 1..=n_bubbles {
        c.push(format!("pg_{b}"));
    }
    for name in [
        "expansion_rate",
        "scale",
        "gas_area",
        "fluid_area",
        "min_eig_a",
        "max_eig_diff",
        "gas_defect",
        "identity_defect",
        "triangles",
        "dt",
    ] {
        c.push(name.into());
    }
    c
}

/// Ratio of the initially larger bubble's area to the smaller's.
fn area_ratio(areas: &[f64], initial: &[f64]) -> f64 {
    if initial[1] >= initial[0] {
        areas[1] / areas[0]
    } else {
        areas[0] / areas[1]
    }
}

struct Row<'a> {
    diag: &'a Diagnostics,
    initial_areas: &'a [f64],
    eps: f64,
    scale: f64,
    gas0: f64,
    defect: f64,
    triangles: usize,
    dt: f64,
}

fn row(r: &Row) -> Vec<f64> {
    let d = r.diag;
    let mut v = d.areas.clone();
    if d.areas.len() == 2 {
        v.push(area_ratio(&d.areas, r.initial_areas));
    }
    v.extend(&d.pg);
    let gas_area: f64 = d.gas_area;
    v.extend([
        r.eps,
        r.scale,
        gas_area,
        d.fluid_area,
        d.min_eig_a,
        d.max_eig_diff,
        (d.gas - r.gas0) / r.gas0,
        r.defect,
        r.triangles as f64,
        r.dt,
    ]);
    v
}

/// The initial mesh of a case.
pub fn initial_mesh(case: &HexCase) -> Result<Mesh, ModelError> {
    mesh_domain(&case.cell.domain(), &MeshOptions::with_h(case.mesh.h), None)
        .map_err(|e| ModelError::Mesh(e.to_string()))
}

/// The field snapshot of `state` on `mesh` (geometry applied) with its flow.
pub fn snapshot(mesh: &Mesh, state: &HexState, flow: Option<&crate::fem::stokes::StokesSolution>) -> UnstructuredGrid {
    let mut g = mesh_grid(mesh);
    let nq = crate::fem::stokes::StokesSystem::stress_rule().len();
    let mut diff = Vec::with_capacity(mesh.triangles.len());
    let mut comps = [Vec::new(), Vec::new(), Vec::new()];
    for t in 0..mesh.triangles.len() {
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
    g.cell_data.push(("eigenvalue_difference_A".into(), diff));
    // Data-set values: the time (ParaView reads `TimeValue`), and what is needed to draw
    // the foam around the cell: each mirror side as (n_x, n_y, offset) with n·x = offset
    // on the line, the bubble centres, and the lattice scale L/L0.
    g.field_data.push(("TimeValue".into(), vec![state.t]));
    let mirrors = mesh.sides.iter().enumerate().filter_map(|(k, side)| match side {
        crate::fem::domain::SideKind::Mirror { normal, .. } => Some([normal[0], normal[1], state.offsets[k]]),
        _ => None,
    });
    g.field_data.push(("mirror_lines".into(), mirrors.flatten().collect()));
    g.field_data.push((
        "bubble_centres".into(),
        state.centres.iter().flatten().copied().collect(),
    ));
    g.field_data.push(("lattice_scale".into(), vec![state.scale]));
    for (k, name) in ["A_xx", "A_xy", "A_yy"].iter().enumerate() {
        g.cell_data.push(((*name).into(), std::mem::take(&mut comps[k])));
    }
    if !state.c.is_empty() {
        g.point_data.push(("c".into(), state.c.clone()));
    }
    if let Some(f) = flow {
        g.point_vectors.push((
            "velocity".into(),
            f.velocity.iter().map(|u| [u[0], u[1], 0.0]).collect(),
        ));
        // P1 pressure at the vertices, its linear interpolant at the midpoints.
        let mut p = vec![0.0; mesh.n_nodes()];
        p[..mesh.n_vertices].copy_from_slice(&f.pressure);
        for tri in &mesh.triangles {
            for (m, [i, j]) in crate::fem::mesh::EDGE_VERTICES.iter().enumerate() {
                p[tri[3 + m]] = 0.5 * (f.pressure[tri[*i]] + f.pressure[tri[*j]]);
            }
        }
        g.point_data.push(("P".into(), p));
    }
    g
}

/// Remesh the current state: a new mesh of the deformed domain sized by the local film
/// thickness (`fem::remesh`), and the fields moved onto it with gas conserved exactly and
/// A kept SPD (`hex::transfer`). `h` stays the element size in units of R0 as the cell
/// grows (so the element count grows with the cell area), and films get
/// `elements_across` elements however thin they become (down to `h/20`).
fn remesh_state(
    mesh: &Mesh,
    state: &HexState,
    case: &HexCase,
    gas: &GasLaw,
    total_gas: f64,
) -> Result<(Mesh, HexState, String), String> {
    use crate::fem::remesh::{RemeshOptions, remesh};
    let opts = RemeshOptions {
        elements_across: case.mesh.elements_across,
        ..RemeshOptions::with_h(case.mesh.h)
    };
    let new_mesh = remesh(mesh, &opts).map_err(|e| e.to_string())?;
    let mut next = state.clone();
    next.nodes.clone_from(&new_mesh.nodes);
    let old_len = mesh.triangles.len();
    if state.c.is_empty() {
        // N = ∞: A moves; π follows from the total gas on the new geometry.
        next.a = super::transfer::transfer_tensor(mesh, &state.a, &new_mesh);
        let nb = new_mesh.bubbles.len();
        let bubbles: f64 = (0..nb)
            .map(|b| new_mesh.bubbles[b].weight * crate::fem::measures::bubble_area(&new_mesh, b))
            .sum();
        let pi = total_gas / (bubbles + gas.phi * crate::fem::measures::fluid_area(&new_mesh));
        next.pi = vec![pi; nb];
    } else {
        let (fields, _report) = super::transfer::transfer_fields(
            mesh,
            &super::transfer::Fields {
                c: state.c.clone(),
                a: state.a.clone(),
                pi: state.pi.clone(),
            },
            &new_mesh,
            gas.phi,
        );
        next.c = fields.c;
        next.a = fields.a;
        next.pi = fields.pi;
    }
    let note = format!("{old_len} → {} triangles", new_mesh.triangles.len());
    Ok((new_mesh, next, note))
}

/// The remesh triggers.
fn remesh_check(case: &HexCase, _state: &HexState) -> crate::fem::remesh::RemeshOptions {
    crate::fem::remesh::RemeshOptions {
        elements_across: case.mesh.elements_across,
        ..crate::fem::remesh::RemeshOptions::with_h(case.mesh.h)
    }
}

/// Node arrays of a mesh, for a checkpoint (sides and bubbles come from the case).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct MeshRecord {
    n_vertices: usize,
    triangles: Vec<[usize; 6]>,
    boundary_edges: Vec<[usize; 6]>,
}

impl MeshRecord {
    fn of(mesh: &Mesh) -> Self {
        Self {
            n_vertices: mesh.n_vertices,
            triangles: mesh.triangles.clone(),
            boundary_edges: mesh
                .boundary_edges
                .iter()
                .map(|e| [e.nodes[0], e.nodes[1], e.nodes[2], e.side, e.triangle, e.local_edge])
                .collect(),
        }
    }

    fn mesh(&self, template: &Mesh, state: &HexState) -> Mesh {
        let mut m = Mesh {
            nodes: state.nodes.clone(),
            n_vertices: self.n_vertices,
            triangles: self.triangles.clone(),
            boundary_edges: self
                .boundary_edges
                .iter()
                .map(|e| crate::fem::mesh::BoundaryEdge {
                    nodes: [e[0], e[1], e[2]],
                    side: e[3],
                    triangle: e[4],
                    local_edge: e[5],
                })
                .collect(),
            sides: template.sides.clone(),
            bubbles: template.bubbles.clone(),
        };
        state.apply_geometry(&mut m);
        m
    }
}

/// Everything needed to continue a run exactly where it was.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    /// The input (case and numerics) as JSON: a checkpoint is only used for the same input.
    input: serde_json::Value,
    state: HexState,
    mesh: MeshRecord,
    history: Option<History>,
    dt: f64,
    next_target: usize,
    snapshots: usize,
    stats: SolverStats,
    invariants: [f64; 2],
    min_eig: f64,
    rows: Vec<(f64, Vec<f64>)>,
    last_row: Vec<f64>,
    events: Vec<ModelEvent>,
}

fn write_checkpoint(path: &std::path::Path, cp: &Checkpoint) -> std::io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec(cp).map_err(std::io::Error::other)?)?;
    std::fs::rename(&tmp, path)
}

/// One time the loop must land on: a sample of the time series, a field snapshot, or both.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Target {
    t: f64,
    sample: bool,
    snapshot: bool,
}

fn targets(numerics: &Numerics) -> Vec<Target> {
    let mut v: Vec<Target> = numerics
        .sampling
        .times(numerics.t_end)
        .into_iter()
        .map(|t| Target {
            t,
            sample: true,
            snapshot: false,
        })
        .collect();
    for &t in numerics
        .profile_times
        .iter()
        .filter(|&&t| t > 0.0 && t <= numerics.t_end)
    {
        match v.iter_mut().find(|x| (x.t - t).abs() <= 1e-12 * t.max(1.0)) {
            Some(x) => x.snapshot = true,
            None => v.push(Target {
                t,
                sample: false,
                snapshot: true,
            }),
        }
    }
    v.sort_by(|a, b| a.t.total_cmp(&b.t));
    if let Some(last) = v.last_mut() {
        last.snapshot = true; // the final state is always written
    }
    v
}

/// True when the checkpoint at `path` exists and belongs to this input (case and
/// numerics), so that a run of it with `resume` continues from there instead of
/// refusing it.
pub fn checkpoint_matches(case: &HexCase, numerics: &Numerics, path: &std::path::Path) -> bool {
    #[derive(Deserialize)]
    struct InputOnly {
        input: serde_json::Value,
    }
    let input = serde_json::json!({ "case": case, "numerics": numerics });
    std::fs::read(path)
        .ok()
        .and_then(|text| serde_json::from_slice::<InputOnly>(&text).ok())
        .is_some_and(|cp| cp.input == input)
}

/// Run `case` to `numerics.t_end`, streaming samples to `observer`; field snapshots at
/// `numerics.profile_times` and at the end; checkpoints where the observer asks.
pub fn run(case: &HexCase, numerics: &Numerics, observer: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    case.validate()?;
    let tol = numerics.rtol;
    let gas = GasLaw::new(case.fluid.pa_over_pg0, case.fluid.phi);
    let template = initial_mesh(case)?;
    let initial = HexState::initial(&template, &gas, case.fluid.n.is_infinite());
    let d0 = diagnostics(&template, &initial, &gas);
    let initial_areas = d0.areas.clone();
    let gas0 = d0.gas;
    let cols = columns(initial_areas.len());
    let targets = targets(numerics);
    // The total gas and the error length scale of the run, fixed at t = 0 (a remesh or a
    // resume must not re-evaluate them, or a resumed run would differ in the last bits).
    let reference = {
        let s = Stepper::new(template.clone(), case.fluid, &initial);
        (s.total_gas(), s.length_scale())
    };
    let spec = observer.checkpoint();
    let input = serde_json::json!({ "case": case, "numerics": numerics });
    let resumed: Option<Checkpoint> = match &spec {
        Some(s) if s.resume && s.path.exists() => {
            let text = std::fs::read(&s.path)?;
            let cp: Checkpoint = serde_json::from_slice(&text)
                .map_err(|e| ModelError::Checkpoint(format!("{}: {e}", s.path.display())))?;
            if cp.input != input {
                return Err(ModelError::Checkpoint(format!(
                    "{} belongs to a different input (case or numerics changed); remove it or run without --resume",
                    s.path.display()
                )));
            }
            Some(cp)
        }
        _ => None,
    };
    observer.start(&cols)?;
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut resumed_events: Vec<ModelEvent> = Vec::new();
    let (mut state, mut stepper, mut dt, mut next, mut snapshots, mut stats, mut inv, mut min_eig, mut last_row);
    match resumed {
        Some(cp) => {
            let mesh = cp.mesh.mesh(&template, &cp.state);
            stepper = Stepper::new(mesh, case.fluid, &cp.state);
            stepper.set_reference(reference.0, reference.1);
            stepper.set_history(cp.history);
            for (t, r) in &cp.rows {
                observer.sample(*t, r)?;
            }
            rows = cp.rows;
            state = cp.state;
            dt = cp.dt;
            next = cp.next_target;
            snapshots = cp.snapshots;
            stats = cp.stats;
            inv = cp.invariants;
            min_eig = cp.min_eig;
            last_row = cp.last_row;
            resumed_events = cp.events;
        }
        None => {
            state = initial.clone();
            stepper = Stepper::new(template.clone(), case.fluid, &state);
            dt = case.mesh.dt_init;
            next = 0;
            snapshots = 0;
            stats = SolverStats::default();
            inv = [0.0; 2];
            min_eig = d0.min_eig_a;
            let eps0 = stepper.flow(&state).map(|f| f.expansion_rate).unwrap_or(f64::NAN);
            last_row = row(&Row {
                diag: &d0,
                initial_areas: &initial_areas,
                eps: eps0,
                scale: 1.0,
                gas0,
                defect: 0.0,
                triangles: template.triangles.len(),
                dt: 0.0,
            });
            if targets.first().is_some_and(|t| t.t == 0.0) {
                observer.sample(0.0, &last_row)?;
                rows.push((0.0, last_row.clone()));
                next = 1;
            }
        }
    }
    let mut status = RunStatus::Completed;
    let mut events: Vec<ModelEvent> = resumed_events;
    let mut last_checkpoint = std::time::Instant::now();
    let wall = std::time::Instant::now();
    // Seconds in Stokes, diffusion, the rest of the steps, remeshing (this session of the run).
    let mut cost = [0.0f64; 4];
    let save = |stepper: &Stepper,
                state: &HexState,
                dt: f64,
                next: usize,
                snapshots: usize,
                stats: &SolverStats,
                inv: [f64; 2],
                min_eig: f64,
                rows: &[(f64, Vec<f64>)],
                last_row: &[f64],
                events: &[ModelEvent]|
     -> std::io::Result<()> {
        if let Some(s) = &spec {
            write_checkpoint(
                &s.path,
                &Checkpoint {
                    input: input.clone(),
                    state: state.clone(),
                    mesh: MeshRecord::of(&stepper.mesh),
                    history: stepper.history().cloned(),
                    dt,
                    next_target: next,
                    snapshots,
                    stats: stats.clone(),
                    invariants: inv,
                    min_eig,
                    rows: rows.to_vec(),
                    last_row: last_row.to_vec(),
                    events: events.to_vec(),
                },
            )?;
        }
        Ok(())
    };
    while next < targets.len() {
        if stats.steps >= numerics.max_steps {
            status = RunStatus::Failed {
                t: state.t,
                message: format!("numerics.max_steps = {} reached", numerics.max_steps),
            };
            break;
        }
        let target = targets[next];
        // Land on the target when the step would reach it or leave a sliver of under 10 %
        // of a step (slivers make the variable-step BDF2 history useless).
        let remaining = target.t - state.t;
        let wanted = dt.min(case.mesh.dt_max);
        let landing = wanted >= 0.9 * remaining;
        let step = if landing { remaining } else { wanted };
        match stepper.step(&state, step) {
            Ok((new, report)) => {
                for k in 0..3 {
                    cost[k] += report.seconds[k];
                }
                let factor = (0.9 * (tol / report.error.max(1e-300)).sqrt()).clamp(0.2, 2.0);
                if report.error > tol {
                    stats.rejected += 1;
                    dt = step * factor;
                } else {
                    stepper.accept();
                    stats.steps += 1;
                    state = if landing { HexState { t: target.t, ..new } } else { new };
                    // Grow dt from the step actually taken, unless it was cut short to land.
                    if !landing || factor < 1.0 {
                        dt = step * factor;
                    }
                    let d = diagnostics(&stepper.mesh, &state, &gas);
                    let gas_defect = ((d.gas - gas0) / gas0).abs();
                    inv[0] = inv[0].max(gas_defect);
                    inv[1] = inv[1].max(report.identity_defect);
                    min_eig = min_eig.min(d.min_eig_a);
                    last_row = row(&Row {
                        diag: &d,
                        initial_areas: &initial_areas,
                        eps: report.expansion_rate,
                        scale: state.scale,
                        gas0,
                        defect: report.identity_defect,
                        triangles: stepper.mesh.triangles.len(),
                        dt: step,
                    });
                    if landing {
                        if target.sample {
                            observer.sample(state.t, &last_row)?;
                            rows.push((state.t, last_row.clone()));
                        }
                        if target.snapshot {
                            let flow = stepper.flow(&state).ok();
                            observer.fields(snapshots, state.t, &snapshot(&stepper.mesh, &state, flow.as_ref()))?;
                            snapshots += 1;
                        }
                        next += 1;
                    }
                    let failure = if gas_defect > 1e-8 {
                        Some(format!(
                            "gas conservation violated: relative defect {gas_defect:e} > 1e-8"
                        ))
                    } else if report.identity_defect > 1e-8 {
                        Some(format!(
                            "trace identity / eq (22) violated: relative defect {:e} > 1e-8",
                            report.identity_defect
                        ))
                    } else {
                        None
                    };
                    if let Some(message) = failure {
                        status = RunStatus::Failed { t: state.t, message };
                        break;
                    }
                    // Mesh quality: checked every few steps; a poor mesh is replaced.
                    if stats.steps % 10 == 0
                        && let Some(reason) =
                            crate::fem::remesh::needs_remesh(&stepper.mesh, &remesh_check(case, &state))
                    {
                        let clock = std::time::Instant::now();
                        let remeshed = remesh_state(&stepper.mesh, &state, case, &gas, reference.0);
                        cost[3] += clock.elapsed().as_secs_f64();
                        match remeshed {
                            Ok((mesh, next_state, note)) => {
                                events.push(ModelEvent {
                                    t: state.t,
                                    what: format!("remeshed ({reason}): {note}"),
                                });
                                state = next_state;
                                stepper = Stepper::new(mesh, case.fluid, &state);
                                stepper.set_reference(reference.0, reference.1);
                            }
                            Err(e) => {
                                status = RunStatus::Failed {
                                    t: state.t,
                                    message: format!("remeshing failed ({reason}): {e}"),
                                };
                                break;
                            }
                        }
                    }
                    let every = spec.as_ref().map_or(f64::INFINITY, |s| s.every_seconds);
                    if last_checkpoint.elapsed().as_secs_f64() >= every {
                        save(
                            &stepper, &state, dt, next, snapshots, &stats, inv, min_eig, &rows, &last_row, &events,
                        )?;
                        last_checkpoint = std::time::Instant::now();
                    }
                }
            }
            Err(e) => {
                stats.rejected += 1;
                dt = step * 0.25;
                if dt < case.mesh.dt_min {
                    status = RunStatus::Failed {
                        t: state.t,
                        message: format!("step failed at Δt = {step:e}: {e}"),
                    };
                    break;
                }
            }
        }
        if dt < case.mesh.dt_min && matches!(status, RunStatus::Completed) {
            status = RunStatus::Failed {
                t: state.t,
                message: format!("time step fell below numerics.dt_min = {:e}", case.mesh.dt_min),
            };
            break;
        }
    }
    if let RunStatus::Failed { .. } = status {
        // Keep the last accepted state: a snapshot of it, and the checkpoint.
        let flow = stepper.flow(&state).ok();
        observer.fields(snapshots, state.t, &snapshot(&stepper.mesh, &state, flow.as_ref()))?;
    }
    save(
        &stepper, &state, dt, next, snapshots, &stats, inv, min_eig, &rows, &last_row, &events,
    )?;
    let total = wall.elapsed().as_secs_f64();
    events.push(ModelEvent {
        t: state.t,
        what: format!(
            "cost: {} steps ({} rejected), {:.2} s: Stokes {:.2} s, diffusion {:.2} s, A update and checks {:.2} s, \
             remeshing {:.2} s, output and diagnostics {:.2} s",
            stats.steps,
            stats.rejected,
            total,
            cost[0],
            cost[1],
            cost[2],
            cost[3],
            total - cost.iter().sum::<f64>()
        ),
    });
    Ok(RunOutcome {
        size_label: "area (whole bubble, units of R0²)".into(),
        columns: cols,
        t_final: state.t,
        final_values: last_row,
        invariants: vec![
            InvariantReport {
                name: "gas_defect".into(),
                description: "relative change of the total gas Σ w_i a_i π_i + ∫c".into(),
                max_abs: inv[0],
            },
            InvariantReport {
                name: "identity_defect".into(),
                description: "relative defect of the trace identity and eq (22) (SPEC §4)".into(),
                max_abs: inv[1],
            },
            InvariantReport {
                name: "min_eig_a".into(),
                description: "smallest eigenvalue of A met (must stay > 0)".into(),
                max_abs: min_eig,
            },
        ],
        events,
        solver: stats,
        status,
    })
}
