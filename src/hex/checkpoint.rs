//! The checkpoint of a hex run: everything needed to continue it bit for bit, sealed
//! with a digest (`model::checkpoint`), and verified before it is used.
//!
//! A checkpoint holds the input it belongs to (case and numerics, as JSON), the state
//! (nodes, A, c, π, the lattice offsets), the mesh connectivity, the BDF2 history and the
//! run's [`Progress`] (step size, which target comes next, the rows so far, statistics).
//! The digest proves the file is what a run wrote; [`load`] then asks whether it is a
//! state *this* input's run could have reached, and refuses it otherwise:
//!
//! * **bookkeeping** — every index in range, every array of the length the mesh implies,
//!   every number finite; the next target consistent with the state's time (an edited
//!   `next_target` would otherwise end a run "completed" early); the rows so far exactly
//!   the sample targets before it; the snapshot count that of the snapshot targets;
//! * **invariants** — the total gas equals the initial total to 1e-8 (a scaled
//!   concentration fails this), the fluid area is the one the last row recorded (to
//!   round-off) and within 1e-3 of the initial one, A is positive definite at every
//!   material point (every mode; with A_zz > 0 and trA < L² where the model requires
//!   it), and every triangle has positive area.
//!
//! The layout of the state is that of format 4 for the paper's fluid (one A per material
//! point, no A_zz); another fluid stores one A per point and mode and, for FENE-P, A_zz
//! (an optional field): a format-4 file of a paper run reads unchanged, and a checkpoint
//! belongs to its case's fluid through the input it records.

// The checks are written `!(x <= limit)` on purpose: they are true for NaN, so a
// number that is not a number never passes.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::case::HexCase;
use super::run::{Target, targets};
use super::run_cell::RunCell;
use super::state::{CellState, diagnostics_of};
use super::step::{GasRates, History};
use crate::fem::diffusion::DiffusionMesh;
use crate::fem::mesh::Mesh;
use crate::fem::quality::signed_area;
use crate::model::checkpoint::{read_sealed, write_sealed};
use crate::model::numerics::Numerics;
use crate::model::{ModelEvent, SolverStats};
use crate::physics::gas::GasLaw;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The connectivity of a run's mesh (its nodes and frame are the state's): the hex cell's
/// (written as in format 4, so older checkpoints read unchanged) or the periodic cell's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MeshRecord {
    /// The mesh of the torus with its nodes left out (a record without the key `periodic`
    /// is a hex record).
    Periodic {
        /// The mesh, `nodes` empty.
        periodic: crate::fem::torus_mesh::PeriodicMesh,
    },
    /// The hex cell's node arrays.
    Symmetry(SymmetryRecord),
}

impl MeshRecord {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        match self {
            MeshRecord::Periodic { periodic } => periodic.triangles.len(),
            MeshRecord::Symmetry(r) => r.triangles.len(),
        }
    }
}

/// Node arrays of a hex mesh (sides and bubbles come from the case).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SymmetryRecord {
    n_vertices: usize,
    triangles: Vec<[usize; 6]>,
    boundary_edges: Vec<[usize; 6]>,
}

impl SymmetryRecord {
    /// The record of `mesh`.
    pub fn of(mesh: &Mesh) -> Self {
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

    /// The mesh, with the nodes and geometry of `state` and the sides and bubbles of `template`.
    pub fn mesh(&self, template: &Mesh, state: &CellState) -> Mesh {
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

    /// Every index in range for `nodes` nodes and `sides` sides.
    pub(crate) fn check(&self, nodes: usize, sides: usize) -> Result<(), String> {
        if self.n_vertices > nodes || self.triangles.is_empty() {
            return Err(format!(
                "the mesh has {} vertices and {} triangles for {nodes} nodes",
                self.n_vertices,
                self.triangles.len()
            ));
        }
        if let Some(t) = self.triangles.iter().position(|t| t.iter().any(|&i| i >= nodes)) {
            return Err(format!("triangle {t} names a node beyond the {nodes} nodes"));
        }
        let nt = self.triangles.len();
        if let Some(k) = self
            .boundary_edges
            .iter()
            .position(|e| e[..3].iter().any(|&i| i >= nodes) || e[3] >= sides || e[4] >= nt || e[5] >= 3)
        {
            return Err(format!("boundary edge {k} is out of range"));
        }
        Ok(())
    }
}

/// Where a run is: everything of the loop besides the state and the mesh.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Progress {
    /// The next step size to try.
    pub dt: f64,
    /// Index of the next target (sample or snapshot time) to land on.
    pub next_target: usize,
    /// Field snapshots written.
    pub snapshots: usize,
    /// Steps taken and rejected.
    pub stats: SolverStats,
    /// Largest gas defect and identity defect so far.
    pub invariants: [f64; 2],
    /// Smallest eigenvalue of A so far.
    pub min_eig: f64,
    /// Largest relative loss of the peak of λ_max − λ_min of A over one remesh so far.
    pub remesh_peak_loss: f64,
    /// Largest λ_max − λ_min of A over the accepted steps so far (the stress peak).
    pub peak_eig_diff: f64,
    /// The run's time-error estimate of each bubble's area so far (relative): the sum of
    /// the steps' embedded estimates ([`super::step::StepReport::area_error`]).
    pub time_error: Vec<f64>,
    /// The samples so far, `(t, row)`.
    pub rows: Vec<(f64, Vec<f64>)>,
    /// The row of the last accepted step.
    pub last_row: Vec<f64>,
    /// The rows of the last accepted steps `(t, row)`, oldest first, at most
    /// [`super::run::DENSE_POINTS`]: the samples between steps are interpolated from them.
    pub recent: Vec<(f64, Vec<f64>)>,
    /// Events so far (remeshes).
    pub events: Vec<ModelEvent>,
    /// The thinnest film is below [`super::run::THIN_FILM`] (an event was recorded when it
    /// fell below, and is again only after it has grown back above twice that).
    #[serde(default)]
    pub thin_film: bool,
}

/// Everything needed to continue a run exactly where it was.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The input (case and numerics) as JSON: a checkpoint is only used for the same input.
    pub input: serde_json::Value,
    /// The state.
    pub state: CellState,
    /// The mesh connectivity.
    pub mesh: MeshRecord,
    /// The BDF2 history.
    pub history: Option<History>,
    /// The bubbles' gas rates the stage pressures are extrapolated from.
    pub gas_rates: GasRates,
    /// Where the run is.
    pub progress: Progress,
}

/// The input of a run as a checkpoint records it.
pub fn input_json(case: &HexCase, numerics: &Numerics) -> serde_json::Value {
    serde_json::json!({ "case": case, "numerics": numerics })
}

/// Write `cp` sealed to `path` (atomically).
pub fn save(path: &Path, cp: &Checkpoint) -> std::io::Result<()> {
    write_sealed(path, cp)
}

/// Read the checkpoint at `path` and verify it (module doc) for a run of `case` with
/// `numerics`. Errors say what is wrong and name the file.
pub fn load(case: &HexCase, numerics: &Numerics, path: &Path) -> Result<Checkpoint, String> {
    if case.cell.is_periodic() {
        load_for::<super::periodic_cell::PeriodicCell>(case, numerics, path)
    } else {
        load_for::<super::cell::SymmetryCell>(case, numerics, path)
    }
}

/// [`load`] for a run on cell `C`.
fn load_for<C: RunCell>(case: &HexCase, numerics: &Numerics, path: &Path) -> Result<Checkpoint, String> {
    let cp: Checkpoint = read_sealed(path).map_err(|e| e.to_string())?;
    if cp.input != input_json(case, numerics) {
        return Err(format!(
            "`{}` belongs to a different input (case or numerics changed); remove it, run without --resume, \
             or use --force to start again",
            path.display()
        ));
    }
    verify::<C>(case, numerics, &cp).map_err(|why| {
        format!(
            "`{}` holds a state this run cannot have reached ({why}); it was not used",
            path.display()
        )
    })?;
    Ok(cp)
}

fn all_finite<'a>(mut xs: impl Iterator<Item = &'a f64>) -> bool {
    xs.all(|x| x.is_finite())
}

fn verify<C: RunCell>(case: &HexCase, numerics: &Numerics, cp: &Checkpoint) -> Result<(), String> {
    let template = C::initial_mesh(case).map_err(|e| e.to_string())?;
    let gas = GasLaw::new(case.fluid.pa_over_pg0, case.fluid.phi);
    let s = &cp.state;
    let p = &cp.progress;
    let mesh = C::restore(&cp.mesh, &template, s)?;
    // The bubbles left (the periodic cell goes on without a dissolved one).
    let nb = mesh.n_bubbles();
    let nq = crate::fem::stokes::StokesSystem::stress_rule().len();
    let expect = |what: &str, got: usize, want: usize| {
        if got == want {
            Ok(())
        } else {
            Err(format!("{what} has {got} entries, the mesh implies {want}"))
        }
    };
    let polymer = super::polymer::Polymer::new(case.rheology.as_ref(), case.fluid.beta);
    let entries = cp.mesh.triangles() * nq * polymer.n_modes();
    expect("A", s.a.len(), entries)?;
    expect("A_zz", s.zz.len(), if polymer.carries_zz() { entries } else { 0 })?;
    expect("π", s.pi.len(), nb)?;
    expect("the bubble centres", s.centres.len(), nb)?;
    expect("the frame", s.frame.len(), C::frame_len(&template))?;
    if case.fluid.n.is_finite() {
        expect("c", s.c.len(), s.nodes.len())?;
    } else {
        expect("c", s.c.len(), 0)?;
    }
    let numbers = all_finite(s.nodes.iter().flatten())
        && all_finite(s.a.iter().flatten())
        && all_finite(s.zz.iter())
        && all_finite(s.c.iter())
        && all_finite(s.pi.iter())
        && all_finite(s.frame.iter())
        && all_finite(s.centres.iter().flatten())
        && all_finite([s.t, s.scale, p.dt, p.min_eig, p.remesh_peak_loss, p.peak_eig_diff].iter())
        && cp
            .gas_rates
            .points
            .iter()
            .all(|(t, f)| t.is_finite() && all_finite(f.iter()))
        && all_finite(p.invariants.iter())
        && all_finite(p.last_row.iter())
        && p.rows.iter().all(|(t, r)| t.is_finite() && all_finite(r.iter()))
        && p.recent.iter().all(|(t, r)| t.is_finite() && all_finite(r.iter()));
    if !numbers {
        return Err("it holds a number that is not finite".into());
    }
    let rates = &cp.gas_rates.points;
    if rates.len() > 2 || rates.iter().any(|(t, f)| f.len() != nb || !(*t <= s.t)) {
        return Err(format!(
            "its gas rates ({} points) are not at most two rates of the {nb} bubbles at times up to t = {}",
            rates.len(),
            s.t
        ));
    }
    if !(p.dt > 0.0) || !(s.scale > 0.0) {
        return Err(format!("step {} or lattice scale {} is not positive", p.dt, s.scale));
    }
    // Bookkeeping: the next target must follow from the time reached.
    let targets: Vec<Target> = targets(numerics);
    let next = p.next_target;
    if next == 0 || next > targets.len() {
        return Err(format!("next target {next} is not in 1..={}", targets.len()));
    }
    let reached = targets[next - 1].t;
    let before_next = targets.get(next).is_none_or(|t| s.t < t.t);
    if !(s.t >= reached && before_next) {
        return Err(format!(
            "the state is at t = {} but the next target {next} says the run reached t = {reached}",
            s.t
        ));
    }
    let done = &targets[..next];
    let sample_times: Vec<f64> = done.iter().filter(|t| t.sample).map(|t| t.t).collect();
    if p.rows.len() != sample_times.len() || p.rows.iter().zip(&sample_times).any(|((t, _), s)| t != s) {
        return Err(format!(
            "it holds {} samples where the run writes {} by t = {reached}",
            p.rows.len(),
            sample_times.len()
        ));
    }
    let width = super::run::Layout::of(&case.cell).columns().len();
    if p.last_row.len() != width || p.rows.iter().chain(&p.recent).any(|(_, r)| r.len() != width) {
        return Err(format!("a row does not have the {width} columns of the time series"));
    }
    let ordered = p.recent.windows(2).all(|w| w[0].0 < w[1].0);
    if p.recent.is_empty()
        || p.recent.len() > super::run::DENSE_POINTS
        || !ordered
        || p.recent.last().is_some_and(|(t, _)| *t != s.t)
    {
        return Err(format!(
            "its {} recent rows are not at most {} rows at increasing times ending at t = {}",
            p.recent.len(),
            super::run::DENSE_POINTS,
            s.t
        ));
    }
    let snapshots = done.iter().filter(|t| t.snapshot).count();
    if p.snapshots != snapshots {
        return Err(format!(
            "it counts {} field snapshots where the run writes {snapshots} by t = {reached}",
            p.snapshots
        ));
    }
    // Invariants of the state against the run's start.
    let corners = |t: usize| {
        let x = mesh.element_nodes(t);
        [x[0], x[1], x[2]]
    };
    if let Some(t) = (0..mesh.triangles().len()).find(|&t| !(signed_area(corners(t)) > 0.0)) {
        return Err(format!("triangle {t} is inverted or degenerate"));
    }
    let initial = C::initial_state(&template, &gas, case.fluid.n.is_infinite());
    let d0 = diagnostics_of::<C>(&template, &initial, &gas);
    let d = diagnostics_of::<C>(&mesh, s, &gas);
    let gas_defect = ((d.gas - d0.gas) / d0.gas).abs();
    if !(gas_defect <= 1e-8) {
        return Err(format!(
            "its total gas differs from the initial total by {gas_defect:.3e} (relative), over 1e-8"
        ));
    }
    // The fluid area is conserved up to the discretisation error (1e-6 over a run at the
    // default resolution): the state's own must be the one its last row recorded, and
    // near the initial one (moved or scaled nodes are neither).
    let cols = super::run::Layout::of(&case.cell).columns();
    let recorded = cols.iter().position(|c| c == "fluid_area").map(|i| p.last_row[i]);
    if recorded.is_some_and(|a| !(((d.fluid_area - a) / a).abs() <= 1e-12)) {
        return Err(format!(
            "its fluid area {} is not the {} its last row recorded",
            d.fluid_area,
            recorded.unwrap_or(f64::NAN)
        ));
    }
    let area_defect = ((d.fluid_area - d0.fluid_area) / d0.fluid_area).abs();
    // (A dissolved bubble's last area became fluid.)
    if s.alive.is_empty() && !(area_defect <= 1e-3) {
        return Err(format!(
            "its fluid area differs from the initial one by {area_defect:.3e} (relative), over 1e-3"
        ));
    }
    if !(d.min_eig_a > 0.0) {
        return Err(format!(
            "A is not positive definite (smallest eigenvalue {:e})",
            d.min_eig_a
        ));
    }
    if let Some(k) = (0..s.a.len()).find(|&k| !polymer.admissible(&s.a[k], super::polymer::Polymer::zz(&s.zz, k))) {
        return Err(format!(
            "A at entry {k} is not a state of the {} model (A_zz ≤ 0 or trA ≥ L²)",
            polymer.model.name()
        ));
    }
    Ok(())
}
