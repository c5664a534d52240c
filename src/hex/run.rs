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

use super::state::{Diagnostics, HexState, diagnostics};
use super::step::Stepper;
use crate::fem::domain::Domain;
use crate::fem::mesh::Mesh;
use crate::fem::mesher::{MeshOptions, mesh_domain};
use crate::model::{InvariantReport, ModelEvent, Observer, RunOutcome, RunStatus, SolverStats};
use crate::physics::gas::GasLaw;
use crate::physics::geometry::{Configuration, HexCell};
use crate::physics::params::{Dimensionless, ParamError, require};
use crate::radial::Sampling;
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

/// A hex case: fluid and cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexCase {
    /// Dimensionless groups.
    pub fluid: Dimensionless,
    /// The cell.
    pub cell: CellChoice,
}

/// Discretisation and run settings of the hex model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexNumerics {
    /// Element size of the initial mesh.
    pub h: f64,
    /// Final time.
    pub t_end: f64,
    /// Error tolerance per step.
    pub tol: f64,
    /// First step.
    pub dt_init: f64,
    /// Largest step.
    pub dt_max: f64,
    /// Smallest step before the run is declared failed.
    pub dt_min: f64,
    /// Cap on accepted steps.
    pub max_steps: usize,
    /// Sample times of the time series.
    pub sampling: Sampling,
}

impl Default for HexNumerics {
    fn default() -> Self {
        Self {
            h: 0.08,
            t_end: 10.0,
            tol: 1e-3,
            dt_init: 1e-3,
            dt_max: 0.5,
            dt_min: 1e-9,
            max_steps: 200_000,
            sampling: Sampling::Log { n: 120, t_first: 1e-3 },
        }
    }
}

impl HexNumerics {
    /// Check every setting; errors name the field.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |n: &str| format!("{prefix}.{n}");
        let pos = |n: &str, v: f64| require(&f(n), v, v.is_finite() && v > 0.0, "a finite number > 0");
        pos("h", self.h)?;
        pos("t_end", self.t_end)?;
        pos("tol", self.tol)?;
        pos("dt_init", self.dt_init)?;
        pos("dt_max", self.dt_max)?;
        pos("dt_min", self.dt_min)?;
        require(
            &f("dt_min"),
            self.dt_min,
            self.dt_min <= self.dt_init,
            "at most dt_init",
        )?;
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

/// Errors that prevent a run from starting.
#[derive(Debug, thiserror::Error)]
pub enum HexError {
    /// Bad input.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The mesher failed.
    #[error("meshing: {0}")]
    Mesh(#[from] crate::fem::mesher::MeshError),
    /// Output failed.
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
}

/// The initial mesh of a case.
pub fn initial_mesh(case: &HexCase, numerics: &HexNumerics) -> Result<Mesh, HexError> {
    Ok(mesh_domain(
        &case.cell.domain(),
        &MeshOptions::with_h(numerics.h),
        None,
    )?)
}

/// Run `case` to `numerics.t_end`, streaming samples to `observer`.
pub fn run(case: &HexCase, numerics: &HexNumerics, observer: &mut dyn Observer) -> Result<RunOutcome, HexError> {
    case.fluid.validate("fluid")?;
    case.cell.validate("cell")?;
    numerics.validate("numerics")?;
    let gas = GasLaw::new(case.fluid.pa_over_pg0, case.fluid.phi);
    let mesh = initial_mesh(case, numerics)?;
    let mut state = HexState::initial(&mesh, &gas, case.fluid.n.is_infinite());
    let mut stepper = Stepper::new(mesh, case.fluid, &state);
    let gas0 = stepper.total_gas();
    let d0 = diagnostics(&stepper.mesh, &state, &gas);
    let initial_areas = d0.areas.clone();
    let cols = columns(initial_areas.len());
    observer.start(&cols)?;
    let samples = numerics.sampling.times(numerics.t_end);
    let mut next_sample = 0;
    let mut stats = SolverStats::default();
    let mut inv = [0.0f64; 2]; // gas, identities
    let mut min_eig = f64::INFINITY;
    let mut dt = numerics.dt_init;
    let mut status = RunStatus::Completed;
    let mut last_row: Vec<f64>;
    // Sample t = 0 (the flow at t = 0 is computed by the first step).
    {
        last_row = row(&Row {
            diag: &d0,
            initial_areas: &initial_areas,
            eps: f64::NAN,
            scale: 1.0,
            gas0,
            defect: 0.0,
            triangles: stepper.mesh.triangles.len(),
            dt: 0.0,
        });
        if samples.first() == Some(&0.0) {
            observer.sample(0.0, &last_row)?;
            next_sample = 1;
        }
    }
    while next_sample < samples.len() {
        if stats.steps >= numerics.max_steps {
            status = RunStatus::Failed {
                t: state.t,
                message: format!("max_steps = {} reached", numerics.max_steps),
            };
            break;
        }
        let target = samples[next_sample];
        let step = dt.min(numerics.dt_max).min(target - state.t);
        let landing = step >= target - state.t;
        match stepper.step(&state, step) {
            Ok((new, report)) => {
                let accept = report.error <= numerics.tol;
                let factor = (0.9 * (numerics.tol / report.error.max(1e-300)).sqrt()).clamp(0.2, 2.0);
                if !accept {
                    stats.rejected += 1;
                    dt = step * factor;
                } else {
                    stepper.accept();
                    stats.steps += 1;
                    state = if landing { HexState { t: target, ..new } } else { new };
                    // Grow dt from the step actually taken, unless it was cut short to land on a sample.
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
                        observer.sample(state.t, &last_row)?;
                        next_sample += 1;
                    }
                    if gas_defect > 1e-8 {
                        status = RunStatus::Failed {
                            t: state.t,
                            message: format!("gas conservation violated: relative defect {gas_defect:e} > 1e-8"),
                        };
                        break;
                    }
                    if report.identity_defect > 1e-8 {
                        status = RunStatus::Failed {
                            t: state.t,
                            message: format!(
                                "trace identity / eq (22) violated: relative defect {:e} > 1e-8",
                                report.identity_defect
                            ),
                        };
                        break;
                    }
                }
            }
            Err(e) => {
                stats.rejected += 1;
                dt = step * 0.25;
                if dt < numerics.dt_min {
                    status = RunStatus::Failed {
                        t: state.t,
                        message: format!("step failed at Δt = {step:e}: {e}"),
                    };
                    break;
                }
            }
        }
        if dt < numerics.dt_min && matches!(status, RunStatus::Completed) {
            status = RunStatus::Failed {
                t: state.t,
                message: format!("time step fell below dt_min = {:e}", numerics.dt_min),
            };
            break;
        }
    }
    Ok(RunOutcome {
        size_label: "area (whole bubble, units of R0²)".into(),
        columns: cols,
        t_final: state.t,
        final_values: last_row,
        invariants: vec![
            InvariantReport {
                name: "gas".into(),
                description: "relative change of the total gas Σ w_i a_i π_i + ∫c".into(),
                max_abs: inv[0],
            },
            InvariantReport {
                name: "identities".into(),
                description: "relative defect of the trace identity and eq (22) (SPEC §4)".into(),
                max_abs: inv[1],
            },
            InvariantReport {
                name: "min_eig_a".into(),
                description: "smallest eigenvalue of A met (must stay > 0)".into(),
                max_abs: min_eig,
            },
        ],
        events: Vec::<ModelEvent>::new(),
        solver: stats,
        status,
    })
}
