//! Running a hex case: adaptive time steps, run-time invariants, samples, snapshots,
//! checkpoints, and remeshing.
//!
//! The loop takes embedded W-method steps ([`Stepper::step`]) with the step size
//! controlled by the O(h³) error estimate (`Δt ← Δt·clamp(0.9 (tol/err)^{1/3}, 0.2, 2)`),
//! lands exactly on every field-snapshot time and the end, and after every accepted step checks
//! the invariants of docs/model.md §6: total gas (relative to its initial value), the trace
//! identity and eq (22) of the step's first Stokes solve, positive definiteness of A. A violated
//! invariant or a failed step stops the run with [`RunStatus::Failed`], after the samples
//! so far have been delivered and the last accepted state written.
//!
//! The samples of the time series between steps are *dense output*: each column is the
//! cubic through the rows of the last four accepted steps, evaluated at the sample time
//! (the columns that describe a step, its defects, mesh size and Δt, are the covering
//! step's). Landing on every sample instead, as the loop did before, forced about one
//! step in four of the default run (docs/hex.md, "Dense output").

// The checks are written `!(x <= limit)` on purpose: they are true for NaN, so a
// defect that is not a number never passes.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub use super::case::{CellChoice, HexCase, HexMesh};
use super::cell::SymmetryCell;
use super::checkpoint::{Checkpoint, Progress, input_json};
use super::periodic_cell::PeriodicCell;
use super::polymer::Polymer;
use super::run_cell::{RunCell, remesh_options};
use super::state::{CellState, Diagnostics, Sym2, diagnostics_of};
use super::step::{StepReport, Stepper};
use super::transfer::nodal_peak;
use crate::fem::diffusion::DiffusionMesh;
use crate::fem::mesh::Mesh;
use crate::model::frame::UnstructuredGrid;
use crate::model::numerics::Numerics;
use crate::model::{
    CheckpointSpec, InvariantReport, ModelError, ModelEvent, Observer, RunOutcome, RunStatus, SolverStats, interrupt,
};
use crate::physics::gas::GasLaw;

/// The columns of a cell's time series (after `t`): per bubble its area and gas pressure
/// (with two bubbles their area ratio); in the periodic cell also each bubble's number of
/// neighbours and the statistics of the size distribution; then the columns of the cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of bubbles.
    pub bubbles: usize,
    /// The periodic cell of a foam.
    pub periodic: bool,
}

/// The statistics of the size distribution in the periodic cell's rows, of the equivalent
/// radii `√(a/π)` (docs/foam.md, "Outputs").
const SIZE_COLUMNS: [&str; 4] = ["size_mean", "size_polydispersity", "size_skewness", "size_max_over_min"];

impl Layout {
    /// The layout of a run of `cell`.
    pub fn of(cell: &CellChoice) -> Self {
        Self {
            bubbles: cell.bubbles(),
            periodic: cell.is_periodic(),
        }
    }

    /// True when the rows carry the area ratio (two bubbles in the hex cell).
    fn ratio(&self) -> bool {
        self.bubbles == 2 && !self.periodic
    }

    /// The column names.
    pub fn columns(&self) -> Vec<String> {
        let n = self.bubbles;
        let mut c: Vec<String> = (1..=n).map(|b| format!("area_{b}")).collect();
        if self.ratio() {
            c.push("area_ratio".into());
        }
        c.extend((1..=n).map(|b| format!("pg_{b}")));
        if self.periodic {
            c.extend((1..=n).map(|b| format!("neighbours_{b}")));
            c.extend(SIZE_COLUMNS.iter().map(|s| s.to_string()));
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

    /// The columns that follow from the areas (the ratio, the size statistics), from the
    /// areas `row[..bubbles]`; an interpolated row takes the neighbours from `covering`, the
    /// row of the step that covers it (a count belongs to a step, not to a time).
    fn derive(&self, row: &mut [f64], covering: Option<&[f64]>, initial_areas: &[f64]) {
        let n = self.bubbles;
        if self.ratio() {
            row[2] = area_ratio(&row[..2], initial_areas);
        }
        if self.periodic {
            if let Some(c) = covering {
                row[2 * n..3 * n].copy_from_slice(&c[2 * n..3 * n]);
            }
            // The bubbles present (a dissolved one has area 0).
            let radii: Vec<f64> = row[..n]
                .iter()
                .filter(|&&a| a > 0.0)
                .map(|a| (a / std::f64::consts::PI).sqrt())
                .collect();
            let stats = crate::physics::packing::SizeStatistics::of(&radii);
            let values = stats.map_or([f64::NAN; 4], |s| {
                [s.mean, s.polydispersity, s.skewness, s.max_over_min]
            });
            row[3 * n..3 * n + 4].copy_from_slice(&values);
        }
    }
}

/// Column names of the time series of a hex cell of `n_bubbles` bubbles.
pub fn columns(n_bubbles: usize) -> Vec<String> {
    Layout {
        bubbles: n_bubbles,
        periodic: false,
    }
    .columns()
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
    layout: Layout,
    diag: &'a Diagnostics,
    /// Each bubble's number of neighbours (the periodic cell).
    neighbours: &'a [usize],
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
    let l = r.layout;
    let mut v = d.areas.clone();
    if l.ratio() {
        v.push(0.0);
    }
    v.extend(&d.pg);
    if l.periodic {
        v.extend(r.neighbours.iter().map(|&k| k as f64));
        v.extend([0.0; SIZE_COLUMNS.len()]);
    }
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
    l.derive(&mut v, None, r.initial_areas);
    v
}

/// Accepted rows the samples between steps are interpolated from: a cubic through the
/// last four, so the interpolation error, O(Δt⁴), is below the third-order step's own.
pub const DENSE_POINTS: usize = 4;

/// The columns of a row that belong to a step rather than to a time (the defects of its
/// solves, the mesh size, the step size): a sample between steps takes the values of the
/// step that covers it; every other column is interpolated.
const STEP_COLUMNS: usize = 4;

/// The row at `t` from the rows of the last accepted steps (`recent`, oldest first, the
/// last at or after `t`): Lagrange interpolation through them in every column but the last
/// [`STEP_COLUMNS`], which are the covering step's; the columns that follow from the areas
/// are those of the interpolated areas ([`Layout::derive`]).
fn dense_row(recent: &[(f64, Vec<f64>)], t: f64, layout: Layout, initial_areas: &[f64]) -> Vec<f64> {
    let (t_last, last) = recent.last().expect("at least the row of the step just accepted");
    if t == *t_last || recent.len() == 1 {
        return last.clone();
    }
    let weights: Vec<f64> = (0..recent.len())
        .map(|i| {
            (0..recent.len())
                .filter(|&j| j != i)
                .map(|j| (t - recent[j].0) / (recent[i].0 - recent[j].0))
                .product()
        })
        .collect();
    let smooth = last.len() - STEP_COLUMNS;
    let mut row: Vec<f64> = (0..smooth)
        .map(|c| recent.iter().zip(&weights).map(|((_, r), w)| w * r[c]).sum())
        .collect();
    row.extend_from_slice(&last[smooth..]);
    layout.derive(&mut row, Some(last), initial_areas);
    row
}

/// The initial mesh of a hex case.
pub fn initial_mesh(case: &HexCase) -> Result<Mesh, ModelError> {
    SymmetryCell::initial_mesh(case)
}

/// The field snapshot of `state` on the hex cell's `mesh` (geometry applied) with its flow.
pub fn snapshot(mesh: &Mesh, state: &CellState, flow: Option<&super::cell::Flow>) -> UnstructuredGrid {
    SymmetryCell::snapshot(mesh, state, flow)
}

/// Remesh the current state: a new mesh of the deformed domain sized by the local film
/// thickness ([`RunCell::remesh`]), and the fields moved onto it ([`transfer_state`]).
fn remesh_state<C: RunCell>(
    mesh: &C::Mesh,
    state: &CellState,
    case: &HexCase,
    gas: &GasLaw,
    total_gas: f64,
) -> Result<(C::Mesh, CellState, String), String> {
    let new_mesh = C::remesh(mesh, &remesh_options(case))?;
    let (next, note) = transfer_state::<C>(mesh, state, &new_mesh, case, gas, total_gas, None);
    Ok((new_mesh, next, note))
}

/// The state on `new_mesh` of `state` on `mesh`, with gas conserved exactly and A kept SPD
/// ([`crate::fem::transfer`]): each bubble's gas content (π from it), the concentration
/// conservatively with Henry's values on the bubbles, every mode of A (and A_zz) by the P2
/// logarithmic transfer. With `dropped = Some((b, reach))`, `new_mesh` lacks bubble b
/// (dissolved): its gas goes to the dissolved field around where it was, within `reach`
/// ([`RunCell::dissolution_weights`], off the bubbles; everywhere off them if no node is
/// that near), with N = ∞ to the common π, so the total is unchanged (docs/foam.md, "Events").
fn transfer_state<C: RunCell>(
    mesh: &C::Mesh,
    state: &CellState,
    new_mesh: &C::Mesh,
    case: &HexCase,
    gas: &GasLaw,
    total_gas: f64,
    dropped: Option<(usize, f64)>,
) -> (CellState, String) {
    use super::transfer::{QuadratureCloud, TensorScheme, transfer_tensor_with};
    use crate::fem::transfer::TransferMesh;
    let mut next = state.clone();
    next.nodes = C::nodes(new_mesh).to_vec();
    if let Some((b, _)) = dropped {
        next.centres.remove(b);
        if next.alive.is_empty() {
            next.alive = (0..state.pi.len()).collect();
        }
        next.alive.remove(b);
    }
    let old_len = mesh.triangles().len();
    // One mode's entries on the old mesh; the first mode travels with the other fields
    // (the paper's fluid has only it), the others and A_zz below.
    let per_mode = old_len * crate::fem::stokes::StokesSystem::stress_rule().len();
    let polymer = Polymer::new(case.rheology.as_ref(), case.fluid.beta);
    let scheme = TensorScheme::default();
    let first = &state.a[..per_mode];
    let mut fallbacks = if state.c.is_empty() {
        // N = ∞: A moves; π follows from the total gas on the new geometry.
        let tensor = transfer_tensor_with(&mesh.locator(), &QuadratureCloud::new(mesh), first, new_mesh, scheme);
        next.a = tensor.values;
        let nb = new_mesh.n_bubbles();
        let bubbles: f64 = (0..nb)
            .map(|b| C::weight(new_mesh, b) * C::bubble_area(new_mesh, b))
            .sum();
        let pi = total_gas / (bubbles + gas.phi * C::fluid_area(new_mesh));
        next.pi = vec![pi; nb];
        tensor.convex_fallbacks
    } else if let Some((b, reach)) = dropped {
        let locator = mesh.locator();
        let content = crate::fem::transfer::bubble_gas(mesh, &state.pi);
        let kept: Vec<f64> = (0..content.len()).filter(|&k| k != b).map(|k| content[k]).collect();
        next.pi = (0..new_mesh.n_bubbles())
            .map(|i| kept[i] / (C::weight(new_mesh, i) * C::bubble_area(new_mesh, i)))
            .collect();
        let conc =
            crate::fem::transfer::transfer_concentration_with(&locator, mesh, &state.c, new_mesh, gas.phi, &next.pi);
        next.c = conc.values;
        // The dissolved bubble's gas, with weights ψ around it and 0 on the bubbles (Henry's
        // nodes); ∫ψ is the integral of the weights' P2 interpolant.
        let on_bubble = crate::fem::transfer::bubble_of_node(new_mesh);
        let near = C::dissolution_weights(mesh, b, new_mesh, reach);
        let weights = |w: &dyn Fn(usize) -> f64| -> Vec<f64> {
            (0..on_bubble.len())
                .map(|n| if on_bubble[n].is_some() { 0.0 } else { w(n) })
                .collect()
        };
        let mut psi = weights(&|n| near[n]);
        if !(C::integrate_p2(new_mesh, &psi) > 0.0) {
            psi = weights(&|_| 1.0);
        }
        let spread = content[b] / C::integrate_p2(new_mesh, &psi);
        for (c, s) in next.c.iter_mut().zip(&psi) {
            *c += spread * s;
        }
        let tensor = transfer_tensor_with(&locator, &QuadratureCloud::new(mesh), first, new_mesh, scheme);
        next.a = tensor.values;
        tensor.convex_fallbacks
    } else {
        let (fields, report) = super::transfer::transfer_fields(
            mesh,
            &super::transfer::Fields {
                c: state.c.clone(),
                a: first.to_vec(),
                pi: state.pi.clone(),
            },
            new_mesh,
            gas.phi,
        );
        next.c = fields.c;
        next.a = fields.a;
        next.pi = fields.pi;
        report.tensor_convex_fallbacks
    };
    let mut how = "the P2 logarithmic transfer";
    if polymer.n_modes() > 1 || !state.zz.is_empty() {
        // Every further mode by the same scheme (SPD per mode), and A_zz as the diagonal
        // tensor diag(A_zz, 1) (positive: its transfer keeps it diagonal and SPD).
        let (locator, cloud) = (mesh.locator(), QuadratureCloud::new(mesh));
        let modes = |scheme: TensorScheme, from: usize, a: &mut Vec<Sym2>, zz: &mut Vec<f64>| {
            let mut fallbacks = 0;
            for m in from..polymer.n_modes() {
                let t = transfer_tensor_with(
                    &locator,
                    &cloud,
                    &state.a[m * per_mode..(m + 1) * per_mode],
                    new_mesh,
                    scheme,
                );
                a.extend_from_slice(&t.values);
                fallbacks += t.convex_fallbacks;
            }
            zz.clear();
            for m in (0..polymer.n_modes()).filter(|_| !state.zz.is_empty()) {
                let diag: Vec<Sym2> = state.zz[m * per_mode..(m + 1) * per_mode]
                    .iter()
                    .map(|&z| [z, 0.0, 1.0])
                    .collect();
                let t = transfer_tensor_with(&locator, &cloud, &diag, new_mesh, scheme);
                zz.extend(t.values.iter().map(|v| v[0]));
            }
            fallbacks
        };
        fallbacks += modes(scheme, 1, &mut next.a, &mut next.zz);
        // A FENE model's bound trA < L² is not kept by the logarithmic transfer where a film
        // is stretched to near it; a convex combination of admissible states is admissible
        // (the convex weights are those of the in-plane tensor and of A_zz alike), so then
        // every mode moves by the convex transfer.
        if (0..next.a.len()).any(|k| !polymer.admissible(&next.a[k], Polymer::zz(&next.zz, k))) {
            next.a.clear();
            fallbacks = modes(TensorScheme::Convex, 0, &mut next.a, &mut next.zz);
            how = "the convex transfer (a logarithmic value beyond the FENE bound)";
        }
    }
    let note = format!(
        "{old_len} → {} triangles, A by {how} ({fallbacks} convex fallbacks)",
        new_mesh.triangles().len()
    );
    (next, note)
}

/// The step-size factor after a step with error estimate `err` (O(h^(order+1))) against
/// the tolerance `tol`: `0.9 (tol/err)^(1/(order+1))` within [0.2, 2]. (A PI controller,
/// `0.9 (tol/err)^(0.7/k) (err_prev/tol)^(0.4/k)`, cut the rejections of the β = 4/5 runs
/// from 20 % to 3 % but took more steps in all: 273 attempts against 256 on a coarse
/// Fig. 8 run, 213 against 169 on the default run; docs/hex.md.)
fn step_factor(err: f64, tol: f64, order: u32) -> f64 {
    let f = 0.9 * (tol / err.max(1e-300)).powf(1.0 / f64::from(order + 1));
    if f.is_finite() { f.clamp(0.2, 2.0) } else { 0.2 }
}

/// One time the loop must land on: a sample of the time series, a field snapshot, or both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Target {
    pub(crate) t: f64,
    pub(crate) sample: bool,
    pub(crate) snapshot: bool,
}

/// The times a run lands on, in order; the last (t_end) is always a snapshot.
pub(crate) fn targets(numerics: &Numerics) -> Vec<Target> {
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

/// True when the checkpoint at `path` exists and passes every check of
/// [`super::checkpoint::load`] for this input, so that a run of it can continue from it.
pub fn checkpoint_matches(case: &HexCase, numerics: &Numerics, path: &std::path::Path) -> bool {
    path.exists() && super::checkpoint::load(case, numerics, path).is_ok()
}

/// A bubble whose area falls below this fraction of its initial area has dissolved: the
/// cell's geometry (a sector of every bubble at a corner) cannot continue without it.
pub const DISSOLVED_FRACTION: f64 = 1e-2;

/// A film between two bubbles of the periodic cell thinner than this (in units of R0) is an
/// event: the foam model does not rupture films (coalescence is outside the model), so the
/// run continues with the film resolved by the remeshing down to `h/20`, and the event
/// says where the model's assumption of intact films is being tested (docs/foam.md).
pub const THIN_FILM: f64 = 0.02;

/// Largest relative gas and identity defects a step may leave (run-time invariants).
const DEFECT_LIMIT: f64 = 1e-8;

/// The loop of one run: the fixed data of the run, and the evolving state.
struct Run<'a, C: RunCell> {
    case: &'a HexCase,
    layout: Layout,
    observer: &'a mut dyn Observer,
    gas: GasLaw,
    targets: Vec<Target>,
    initial_areas: Vec<f64>,
    gas0: f64,
    /// The total gas and the error length scale, fixed at t = 0 (a remesh or a resume
    /// must not re-evaluate them, or a resumed run would differ in the last bits).
    reference: (f64, f64, [f64; 2]),
    spec: Option<CheckpointSpec>,
    input: serde_json::Value,
    state: CellState,
    stepper: Stepper<C>,
    progress: Progress,
    /// Seconds in Stokes, diffusion, the rest of the steps, remeshing (this session of the run).
    cost: [f64; 4],
    /// Stokes factorisations and reuses of earlier steppers (before the last remesh).
    factors: (usize, usize),
    /// Material points whose A came from the deformation update (`Stepper::spd_fallbacks`), of earlier steppers.
    fallbacks: usize,
}

/// Run `case` to `numerics.t_end`, streaming samples to `observer`, from the start or
/// from `resume` (a checkpoint verified by [`super::checkpoint::load`]); field snapshots
/// at `numerics.profile_times` and at the end; checkpoints where the observer asks, and
/// on interruption.
pub fn run(
    case: &HexCase,
    numerics: &Numerics,
    observer: &mut dyn Observer,
    resume: Option<Checkpoint>,
) -> Result<RunOutcome, ModelError> {
    case.validate()?;
    if case.cell.is_periodic() {
        run_on::<PeriodicCell>(case, numerics, observer, resume)
    } else {
        run_on::<SymmetryCell>(case, numerics, observer, resume)
    }
}

/// [`run`] on cell `C`.
fn run_on<C: RunCell>(
    case: &HexCase,
    numerics: &Numerics,
    observer: &mut dyn Observer,
    resume: Option<Checkpoint>,
) -> Result<RunOutcome, ModelError> {
    let wall = std::time::Instant::now();
    let mut run = Run::<C>::start(case, numerics, observer, resume)?;
    let status = run.steps(numerics);
    run.finish(status, wall.elapsed().as_secs_f64())
}

impl<'a, C: RunCell> Run<'a, C> {
    /// Set up the run: the initial mesh and state (or those of the checkpoint), the
    /// samples written so far.
    fn start(
        case: &'a HexCase,
        numerics: &Numerics,
        observer: &'a mut dyn Observer,
        resume: Option<Checkpoint>,
    ) -> Result<Self, ModelError> {
        let gas = GasLaw::new(case.fluid.pa_over_pg0, case.fluid.phi);
        let template = C::initial_mesh(case)?;
        let polymer = Polymer::new(case.rheology.as_ref(), case.fluid.beta);
        let initial = C::initial_state(&template, &gas, case.fluid.n.is_infinite()).with_modes(&polymer);
        let d0 = diagnostics_of::<C>(&template, &initial, &gas);
        let reference = {
            let mut s = Stepper::<C>::on(template.clone(), case.fluid, polymer.clone(), &initial);
            let scales = s
                .identity_scales(&initial)
                .map_err(|e| ModelError::Mesh(format!("the flow at t = 0 cannot be solved: {e}")))?;
            (s.total_gas(), s.length_scale(), scales)
        };
        let layout = Layout::of(&case.cell);
        let cols = layout.columns();
        observer.start(&cols)?;
        let targets = targets(numerics);
        let (state, stepper, progress) = match resume {
            Some(cp) => {
                let mesh = C::restore(&cp.mesh, &template, &cp.state).map_err(ModelError::Checkpoint)?;
                let mut stepper = Stepper::<C>::on(mesh, case.fluid, polymer.clone(), &cp.state);
                stepper.set_reference(reference.0, reference.1, reference.2);
                stepper.set_history(cp.history);
                stepper.set_gas_rates(cp.gas_rates);
                for (t, r) in &cp.progress.rows {
                    observer.sample(*t, r)?;
                }
                (cp.state, stepper, cp.progress)
            }
            None => {
                let mut stepper = Stepper::<C>::on(template.clone(), case.fluid, polymer.clone(), &initial);
                stepper.set_reference(reference.0, reference.1, reference.2);
                let eps0 = stepper
                    .flow(&initial)
                    .map_err(|e| ModelError::Mesh(format!("the flow at t = 0 cannot be solved: {e}")))?
                    .expansion_rate();
                let last_row = row(&Row {
                    layout,
                    diag: &d0,
                    neighbours: &C::neighbours(&template, &initial),
                    initial_areas: &d0.areas,
                    eps: eps0,
                    scale: 1.0,
                    gas0: d0.gas,
                    defect: 0.0,
                    triangles: template.triangles().len(),
                    dt: 0.0,
                });
                let mut progress = Progress {
                    dt: case.mesh.dt_init,
                    next_target: 0,
                    snapshots: 0,
                    stats: SolverStats::default(),
                    invariants: [0.0; 2],
                    min_eig: d0.min_eig_a,
                    remesh_peak_loss: 0.0,
                    thin_film: false,
                    peak_eig_diff: 0.0,
                    time_error: vec![0.0; d0.areas.len()],
                    rows: vec![],
                    recent: vec![(0.0, last_row.clone())],
                    last_row,
                    events: vec![],
                };
                if targets.first().is_some_and(|t| t.t == 0.0) {
                    observer.sample(0.0, &progress.last_row)?;
                    progress.rows.push((0.0, progress.last_row.clone()));
                    progress.next_target = 1;
                }
                (initial, stepper, progress)
            }
        };
        Ok(Run {
            case,
            layout,
            spec: observer.checkpoint(),
            observer,
            gas,
            targets,
            initial_areas: d0.areas,
            gas0: d0.gas,
            reference,
            input: input_json(case, numerics),
            state,
            stepper,
            progress,
            cost: [0.0; 4],
            factors: (0, 0),
            fallbacks: 0,
        })
    }

    /// Take steps until the last target is reached or the run has to stop; the status.
    fn steps(&mut self, numerics: &Numerics) -> Result<RunStatus, ModelError> {
        let mut last_checkpoint = std::time::Instant::now();
        let every = self.spec.as_ref().map_or(f64::INFINITY, |s| s.every_seconds);
        while self.progress.next_target < self.targets.len() {
            if interrupt::requested() {
                return Ok(RunStatus::Interrupted { t: self.state.t });
            }
            if self.progress.stats.steps >= numerics.max_steps {
                return Ok(self.failed(format!("numerics.max_steps = {} reached", numerics.max_steps)));
            }
            // Steps land on snapshot times (and the end); samples between are interpolated
            // ([`dense_row`]). Land when the step would reach the snapshot or leave a sliver
            // of under 10 % of a step (slivers make the variable-step BDF2 history useless).
            let Some(target) = self.targets[self.progress.next_target..]
                .iter()
                .find(|t| t.snapshot)
                .copied()
            else {
                break;
            };
            let remaining = target.t - self.state.t;
            let wanted = self.progress.dt.min(self.case.mesh.dt_max);
            let landing = wanted >= 0.9 * remaining;
            let step = if landing { remaining } else { wanted };
            let result = self.stepper.step(&self.state, step);
            self.progress.stats.rhs_evaluations += self.stepper.take_solves();
            match result {
                Ok((new, report)) => {
                    for k in 0..3 {
                        self.cost[k] += report.seconds[k];
                    }
                    let accepted = report.error <= numerics.rtol;
                    let factor = step_factor(report.error, numerics.rtol, report.order);
                    if !accepted {
                        self.progress.stats.rejected += 1;
                        self.progress.dt = step * factor;
                    } else {
                        let state = if landing { CellState { t: target.t, ..new } } else { new };
                        // Grow dt from the step actually taken, unless it was cut short to land.
                        if !landing || factor < 1.0 {
                            self.progress.dt = step * factor;
                        }
                        if let Some(status) = self.accept(state, &report, step, landing.then_some(target))? {
                            return Ok(status);
                        }
                        if last_checkpoint.elapsed().as_secs_f64() >= every {
                            self.save()?;
                            last_checkpoint = std::time::Instant::now();
                        }
                    }
                }
                Err(e) => {
                    self.progress.stats.rejected += 1;
                    self.progress.dt = step * 0.25;
                    if self.progress.dt < self.case.mesh.dt_min {
                        return Ok(self.stalled(format!("step failed at Δt = {step:e}: {e}")));
                    }
                }
            }
            if self.progress.dt < self.case.mesh.dt_min {
                return Ok(self.stalled(format!(
                    "time step fell below numerics.dt_min = {:e}",
                    self.case.mesh.dt_min
                )));
            }
        }
        Ok(RunStatus::Completed)
    }

    /// Keep an accepted step: its row and invariants, the sample or snapshot it lands
    /// on, a remesh if the mesh asks for one. `Some(status)` ends the run.
    fn accept(
        &mut self,
        state: CellState,
        report: &StepReport,
        step: f64,
        landed: Option<Target>,
    ) -> Result<Option<RunStatus>, ModelError> {
        self.stepper.accept(state.t);
        self.state = state;
        let p = &mut self.progress;
        p.stats.steps += 1;
        for (b, de) in report.area_error.iter().enumerate() {
            p.time_error[self.state.case_index(b)] += de;
        }
        let d = diagnostics_of::<C>(self.stepper.mesh(), &self.state, &self.gas);
        let gas_defect = ((d.gas - self.gas0) / self.gas0).abs();
        p.invariants[0] = p.invariants[0].max(gas_defect);
        p.invariants[1] = p.invariants[1].max(report.identity_defect);
        p.min_eig = p.min_eig.min(d.min_eig_a);
        p.peak_eig_diff = p.peak_eig_diff.max(nodal_peak(&self.state.a));
        self.progress.last_row = self.row_of(&d, report.expansion_rate, report.identity_defect, step);
        // Invariants first: a row that breaks them is not written as a result.
        // (`!(x <= limit)` also catches NaN.)
        if !(gas_defect <= DEFECT_LIMIT) {
            return Ok(Some(self.failed(format!(
                "gas conservation violated: relative defect {gas_defect:e} > {DEFECT_LIMIT:e}"
            ))));
        }
        if !(report.identity_defect <= DEFECT_LIMIT) {
            return Ok(Some(self.failed(format!(
                "trace identity / eq (22) violated: relative defect {:e} > {DEFECT_LIMIT:e}",
                report.identity_defect
            ))));
        }
        if !self.progress.last_row.iter().all(|v| v.is_finite()) {
            return Ok(Some(self.failed("a value of the time series is not finite".into())));
        }
        let p = &mut self.progress;
        if p.recent.len() == DENSE_POINTS {
            p.recent.remove(0);
        }
        p.recent.push((self.state.t, p.last_row.clone()));
        // The samples this step passed, interpolated (the one it landed on, if any, is its own row).
        while let Some(target) = self.targets.get(self.progress.next_target).copied()
            && !target.snapshot
            && target.t <= self.state.t
        {
            let row = dense_row(&self.progress.recent, target.t, self.layout, &self.initial_areas);
            self.observer.sample(target.t, &row)?;
            self.progress.rows.push((target.t, row));
            self.progress.next_target += 1;
        }
        if let Some(target) = landed {
            if target.sample {
                self.observer.sample(self.state.t, &self.progress.last_row)?;
                self.progress.rows.push((self.state.t, self.progress.last_row.clone()));
            }
            if target.snapshot {
                self.write_snapshot()?;
            }
            self.progress.next_target += 1;
        }
        if let Some(b) = self.dissolving(&d.areas, DISSOLVED_FRACTION) {
            return Ok(self.dissolve(b, &d.areas, report, step).err());
        }
        self.watch_films();
        // Mesh quality: checked every few steps; a poor mesh is replaced.
        if self.case.mesh.remesh
            && self.progress.stats.steps.is_multiple_of(10)
            && let Some(reason) = C::needs_remesh(self.stepper.mesh(), &remesh_options(self.case))
        {
            return Ok(self.remesh(&reason).err());
        }
        Ok(None)
    }

    /// Record a film falling below [`THIN_FILM`] (once, until it grows back above twice that).
    fn watch_films(&mut self) {
        let Some((film, at)) = C::thinnest_film(self.stepper.mesh()) else {
            return;
        };
        let p = &mut self.progress;
        if !p.thin_film && film < THIN_FILM {
            p.thin_film = true;
            p.events.push(ModelEvent {
                t: self.state.t,
                what: format!(
                    "thin film: the thinnest film is {film:.3e} < {THIN_FILM} at ({:.4}, {:.4}); films do not \
                     rupture in this model (no coalescence), the run continues with the film resolved",
                    at[0], at[1]
                ),
            });
        } else if p.thin_film && film > 2.0 * THIN_FILM {
            p.thin_film = false;
        }
    }

    /// The row of the time series of the current state, whose diagnostics are `d` (the
    /// state's bubbles; a dissolved bubble of the case has area, pressure and neighbours 0).
    fn row_of(&self, d: &Diagnostics, eps: f64, defect: f64, dt: f64) -> Vec<f64> {
        let n = self.initial_areas.len();
        let mut neighbours = C::neighbours(self.stepper.mesh(), &self.state);
        let mut full = d.clone();
        if !self.state.alive.is_empty() {
            full.areas = vec![0.0; n];
            full.pg = vec![0.0; n];
            let mut count = vec![0; n];
            for (b, &k) in self.state.alive.iter().enumerate() {
                full.areas[k] = d.areas[b];
                full.pg[k] = d.pg[b];
                if let Some(c) = neighbours.get(b) {
                    count[k] = *c;
                }
            }
            neighbours = count;
        }
        row(&Row {
            layout: self.layout,
            diag: &full,
            neighbours: &neighbours,
            initial_areas: &self.initial_areas,
            eps,
            scale: self.state.scale,
            gas0: self.gas0,
            defect,
            triangles: self.stepper.mesh().triangles().len(),
            dt,
        })
    }

    /// The state's bubble whose area `areas[b]` fell below `fraction` of its initial area.
    fn dissolving(&self, areas: &[f64], fraction: f64) -> Option<usize> {
        (0..areas.len()).find(|&b| areas[b] < fraction * self.initial_areas[self.state.case_index(b)])
    }

    /// Bubble `b` of the state has dissolved: the periodic cell goes on without it (its gas
    /// to the dissolved field, a fresh mesh without it, the event recorded, the dense-output
    /// history restarted at the new row); the hex cell, whose geometry needs both bubbles,
    /// stops with [`RunStatus::Dissolved`] (`Err`).
    fn dissolve(&mut self, b: usize, areas: &[f64], report: &StepReport, step: f64) -> Result<(), RunStatus> {
        let k = self.state.case_index(b);
        let what = format!(
            "bubble {} dissolved: its area {:.3e} fell below {DISSOLVED_FRACTION} of its initial area {:.4}",
            k + 1,
            areas[b],
            self.initial_areas[k]
        );
        let last = areas.len() == 1;
        let removed = (!last)
            .then(|| C::remesh_without(self.stepper.mesh(), &remesh_options(self.case), b))
            .flatten();
        let Some(remeshed) = removed else {
            let message = format!(
                "{what}; the cell cannot continue without it, and its gas is in the fluid{}",
                if last { "" } else { " and the other bubble" }
            );
            self.progress.events.push(ModelEvent {
                t: self.state.t,
                what: message.clone(),
            });
            return Err(RunStatus::Dissolved {
                t: self.state.t,
                message,
            });
        };
        let clock = std::time::Instant::now();
        let mesh =
            remeshed.map_err(|e| self.failed(format!("remeshing without dissolved bubble {} failed: {e}", k + 1)))?;
        // The gas goes to the fluid within two initial radii of the bubble.
        let reach = 2.0 * (self.initial_areas[k] / std::f64::consts::PI).sqrt();
        let (next, note) = transfer_state::<C>(
            self.stepper.mesh(),
            &self.state,
            &mesh,
            self.case,
            &self.gas,
            self.reference.0,
            Some((b, reach)),
        );
        self.cost[3] += clock.elapsed().as_secs_f64();
        self.progress.events.push(ModelEvent {
            t: self.state.t,
            what: format!("{what}; removed, its gas given to the dissolved field, and remeshed: {note}"),
        });
        let mut rates = self.stepper.gas_rates().clone();
        for (_, f) in &mut rates.points {
            f.remove(b);
        }
        self.replace_stepper(mesh, next, rates);
        let d = diagnostics_of::<C>(self.stepper.mesh(), &self.state, &self.gas);
        let row = self.row_of(&d, report.expansion_rate, report.identity_defect, step);
        self.progress.recent = vec![(self.state.t, row.clone())];
        self.progress.last_row = row;
        Ok(())
    }

    /// A run whose step size collapsed: a dissolving bubble if one is shrinking towards
    /// zero (the end of Ostwald ripening at small Γ), a failure otherwise.
    fn stalled(&mut self, why: String) -> RunStatus {
        let d = diagnostics_of::<C>(self.stepper.mesh(), &self.state, &self.gas);
        let shrinking = (0..d.areas.len())
            .map(|b| (self.state.case_index(b), d.areas[b], d.pg[b]))
            .find(|&(k, a, pg)| a < 0.5 * self.initial_areas[k] && pg < 0.0)
            .map(|(k, a, _)| (k, a));
        match shrinking {
            Some((k, area)) => {
                let message = format!(
                    "bubble {} is dissolving: its area fell to {:.3e} of its initial {:.4} with its gas pressure below \
                     ambient, and the step size collapsed ({why}); the cell cannot continue without it",
                    k + 1,
                    area / self.initial_areas[k],
                    self.initial_areas[k]
                );
                self.progress.events.push(ModelEvent {
                    t: self.state.t,
                    what: message.clone(),
                });
                RunStatus::Dissolved {
                    t: self.state.t,
                    message,
                }
            }
            None => self.failed(why),
        }
    }

    fn failed(&self, message: String) -> RunStatus {
        RunStatus::Failed {
            t: self.state.t,
            message,
        }
    }

    /// Replace the mesh; `Err(status)` if that fails.
    fn remesh(&mut self, reason: &str) -> Result<(), RunStatus> {
        let clock = std::time::Instant::now();
        let remeshed = remesh_state::<C>(self.stepper.mesh(), &self.state, self.case, &self.gas, self.reference.0);
        self.cost[3] += clock.elapsed().as_secs_f64();
        let (mesh, next_state, note) =
            remeshed.map_err(|e| self.failed(format!("remeshing failed ({reason}): {e}")))?;
        let (before, after) = (nodal_peak(&self.state.a), nodal_peak(&next_state.a));
        let loss = if before > 0.0 {
            (1.0 - after / before).max(0.0)
        } else {
            0.0
        };
        self.progress.remesh_peak_loss = self.progress.remesh_peak_loss.max(loss);
        self.progress.events.push(ModelEvent {
            t: self.state.t,
            what: format!(
                "remeshed ({reason}): {note}; peak λ_max − λ_min {before:.6} → {after:.6} (loss {:.3} %)",
                100.0 * loss
            ),
        });
        let rates = self.stepper.gas_rates().clone();
        self.replace_stepper(mesh, next_state, rates);
        Ok(())
    }

    /// Continue on a new mesh with `state`: a fresh stepper (the counts of the old one kept)
    /// with the run's reference values and the bubbles' gas `rates`.
    fn replace_stepper(&mut self, mesh: C::Mesh, state: CellState, rates: super::step::GasRates) {
        self.state = state;
        let (f, r) = self.stepper.factor_counts();
        self.factors = (self.factors.0 + f, self.factors.1 + r);
        self.fallbacks += self.stepper.spd_fallbacks();
        self.stepper = Stepper::on(
            mesh,
            self.case.fluid,
            Polymer::new(self.case.rheology.as_ref(), self.case.fluid.beta),
            &self.state,
        );
        self.stepper
            .set_reference(self.reference.0, self.reference.1, self.reference.2);
        self.stepper.set_gas_rates(rates);
    }

    fn write_snapshot(&mut self) -> Result<(), ModelError> {
        let flow = self.stepper.flow(&self.state).ok();
        let grid = C::snapshot(self.stepper.mesh(), &self.state, flow.as_ref());
        self.observer.fields(self.progress.snapshots, self.state.t, &grid)?;
        self.progress.snapshots += 1;
        Ok(())
    }

    /// Write the checkpoint, if the observer asked for them.
    fn save(&self) -> std::io::Result<()> {
        let Some(spec) = &self.spec else { return Ok(()) };
        super::checkpoint::save(
            &spec.path,
            &Checkpoint {
                input: self.input.clone(),
                state: self.state.clone(),
                mesh: C::record(self.stepper.mesh()),
                history: self.stepper.history().cloned(),
                gas_rates: self.stepper.gas_rates().clone(),
                progress: self.progress.clone(),
            },
        )
    }

    /// End the run: keep the last state (a snapshot of a run that stopped early, and the
    /// checkpoint), and the outcome.
    fn finish(mut self, status: Result<RunStatus, ModelError>, wall: f64) -> Result<RunOutcome, ModelError> {
        // Output failed (a full disk): the last checkpoint written stays as it was (the
        // state after the failed write is not one the outputs describe).
        let status = status?;
        if !matches!(status, RunStatus::Completed | RunStatus::Interrupted { .. }) {
            self.write_snapshot()?;
        }
        self.save()?;
        let p = &mut self.progress;
        p.events.push(ModelEvent {
            t: self.state.t,
            what: format!(
                "cost: {} steps ({} rejected), {:.2} s: Stokes {:.2} s ({} factorisations, {} solves reusing one), \
                 diffusion {:.2} s, A update and checks {:.2} s ({} material-point updates from the deformation), \
                 remeshing {:.2} s, output and diagnostics {:.2} s",
                p.stats.steps,
                p.stats.rejected,
                wall,
                self.cost[0],
                self.factors.0 + self.stepper.factor_counts().0,
                self.factors.1 + self.stepper.factor_counts().1,
                self.cost[1],
                self.cost[2],
                self.fallbacks + self.stepper.spd_fallbacks(),
                self.cost[3],
                wall - self.cost.iter().sum::<f64>()
            ),
        });
        let p = self.progress;
        Ok(RunOutcome {
            size_label: "area (whole bubble, units of R0²)".into(),
            columns: self.layout.columns(),
            t_final: self.state.t,
            final_values: p.last_row,
            invariants: vec![
                InvariantReport {
                    name: "gas_defect".into(),
                    description: "relative change of the total gas Σ w_i a_i π_i + ∫c".into(),
                    max_abs: p.invariants[0],
                },
                InvariantReport {
                    name: "identity_defect".into(),
                    description: "relative defect of the trace identity and eq (22) (docs/model.md §5)".into(),
                    max_abs: p.invariants[1],
                },
                InvariantReport {
                    name: "min_eig_a".into(),
                    description: "smallest eigenvalue of A met (must stay > 0)".into(),
                    max_abs: p.min_eig,
                },
                InvariantReport {
                    name: "time_error_area_ratio".into(),
                    description: "estimated time-integration error of the area ratio (relative): the sum over the steps of the embedded estimates of both areas".into(),
                    max_abs: p.time_error.iter().sum(),
                },
                InvariantReport {
                    name: "remesh_peak_loss".into(),
                    description: "largest relative loss of the peak of λ_max − λ_min over one remesh".into(),
                    max_abs: p.remesh_peak_loss,
                },
                InvariantReport {
                    name: "peak_eig_diff".into(),
                    description: "largest λ_max − λ_min of A over the accepted steps, at the nodes of its interpolant (the stress peak)".into(),
                    max_abs: p.peak_eig_diff,
                },
            ],
            events: p.events,
            solver: p.stats,
            status,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEX2: Layout = Layout {
        bubbles: 2,
        periodic: false,
    };

    /// A row of the two-bubble layout whose smooth columns are cubics in t and whose step
    /// columns mark the row they came from.
    fn row_at(t: f64, step: f64) -> Vec<f64> {
        let n = columns(2).len();
        let mut r: Vec<f64> = (0..n)
            .map(|c| 1.0 + c as f64 * t - 0.5 * t * t + 0.25 * t.powi(3))
            .collect();
        r[0] = 1.0 + t * t;
        r[1] = 4.0 + t.powi(3);
        r[2] = r[1] / r[0];
        for v in &mut r[n - STEP_COLUMNS..] {
            *v = step;
        }
        r
    }

    #[test]
    fn dense_rows_are_exact_for_cubics_and_keep_the_covering_steps_columns() {
        let times = [0.0, 0.3, 0.45, 1.0];
        let recent: Vec<(f64, Vec<f64>)> = times
            .iter()
            .enumerate()
            .map(|(k, &t)| (t, row_at(t, k as f64)))
            .collect();
        let initial = [1.0, 4.0];
        let n = columns(2).len();
        for t in [0.5, 0.77, 0.999] {
            let got = dense_row(&recent, t, HEX2, &initial);
            let want = row_at(t, 3.0);
            for c in 0..n {
                assert!(
                    (got[c] - want[c]).abs() <= 1e-13 * (1.0 + want[c].abs()),
                    "column {c} at t = {t}"
                );
            }
            // The ratio is that of the interpolated areas, not an interpolated ratio.
            assert_eq!(got[2], got[1] / got[0]);
        }
        // At a step's own time its row is returned as it is.
        assert_eq!(dense_row(&recent, 1.0, HEX2, &initial), recent[3].1);
        // With one row only (the first sample before a second step), that row.
        assert_eq!(dense_row(&recent[..1], 0.0, HEX2, &initial), recent[0].1);
        // And a quartic is not reproduced: the test can tell an interpolant from the truth.
        let quartic: Vec<(f64, Vec<f64>)> = times
            .iter()
            .map(|&t| {
                let mut r = row_at(t, 0.0);
                r[3] = t.powi(4);
                (t, r)
            })
            .collect();
        assert!((dense_row(&quartic, 0.77, HEX2, &initial)[3] - 0.77f64.powi(4)).abs() > 1e-3);
    }
}
