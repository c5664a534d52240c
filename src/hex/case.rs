//! The input of a hex run: the fluid, the cell, and the mesh and time-step settings, with
//! the checks that make every accepted input runnable.
//!
//! Validation refuses, before anything is allocated, what could not run: sizes out of
//! range, step bounds in the wrong order, an element size that cannot resolve the cell's
//! shortest side, dissolved gas that cannot diffuse (Φ = 0 with finite N), and a problem
//! whose size estimate ([`HexCase::estimate`]) exceeds the memory limit. The estimate
//! comes from the fluid area and the element size alone (the mesher's triangles are close
//! to equilateral of side `h`, and the fluid area is constant during a run), so a case
//! with `h = 1e-6` is refused in microseconds instead of meshing for hours.

use crate::fem::domain::Domain;
use crate::fem::torus_mesh::PeriodicBubble;
use crate::geom::lattice::Lattice;
use crate::physics::constitutive::Rheology;
use crate::physics::geometry::{Configuration, HexCell};
use crate::physics::packing::Packing;
use crate::physics::params::{Dimensionless, ParamError, require};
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
    /// The doubly periodic cell of a foam (`model = "foam"`, docs/foam.md): any bubbles,
    /// whole, of any sizes, in the parallelogram of `foam.lattice`, with no symmetry imposed.
    Periodic {
        /// The cell and its bubbles (explicit, or packed from a seed by the reader).
        #[serde(flatten)]
        foam: Packing,
    },
}

impl CellChoice {
    /// The paper's cell in `configuration` at spacing `spacing`.
    pub fn paper(configuration: Configuration, spacing: f64) -> Self {
        CellChoice::Bidisperse {
            cell: HexCell::paper(configuration, spacing),
        }
    }

    /// The fluid domain of a symmetry cell (`None` for the periodic cell, whose domain is a
    /// torus: [`CellChoice::periodic_bubbles`]).
    pub fn domain(&self) -> Option<Domain> {
        match self {
            CellChoice::Bidisperse { cell } => Some(Domain::hex_cell(cell)),
            CellChoice::Monodisperse { spacing, radius } => Some(Domain::monodisperse_cell(*spacing, *radius)),
            CellChoice::Periodic { .. } => None,
        }
    }

    /// The lattice and bubbles of the periodic cell (`None` for a symmetry cell, or a
    /// degenerate lattice, which validation refuses).
    pub fn periodic_bubbles(&self) -> Option<(Lattice, Vec<PeriodicBubble>)> {
        let CellChoice::Periodic { foam } = self else {
            return None;
        };
        let lattice = Lattice::new(foam.lattice[0], foam.lattice[1]).ok()?;
        let bubbles = foam
            .centres
            .iter()
            .zip(&foam.radii)
            .map(|(&centre, &radius)| PeriodicBubble { centre, radius })
            .collect();
        Some((lattice, bubbles))
    }

    /// Number of bubbles in the cell.
    pub fn bubbles(&self) -> usize {
        match self {
            CellChoice::Bidisperse { .. } => 2,
            CellChoice::Monodisperse { .. } => 1,
            CellChoice::Periodic { foam } => foam.radii.len(),
        }
    }

    /// True for the periodic cell of a foam.
    pub fn is_periodic(&self) -> bool {
        matches!(self, CellChoice::Periodic { .. })
    }

    /// The fluid area at t = 0.
    pub fn fluid_area(&self) -> f64 {
        match self {
            CellChoice::Periodic { foam } => foam.cell_area() * (1.0 - foam.gas_fraction()),
            _ => self.domain().map_or(0.0, |d| d.fluid_area()),
        }
    }

    /// Length of the shortest side of the fluid domain; in the periodic cell the smallest
    /// radius (about a sixth of the smallest bubble's circumference) or the shortest
    /// lattice vector.
    pub fn shortest_side(&self) -> f64 {
        match self {
            CellChoice::Periodic { foam } => {
                let l = foam
                    .lattice
                    .iter()
                    .map(|v| v[0].hypot(v[1]))
                    .fold(f64::INFINITY, f64::min);
                foam.radii.iter().copied().fold(l, f64::min)
            }
            _ => self.domain().map_or(0.0, |d| {
                d.sides.iter().map(|s| s.curve.length()).fold(f64::INFINITY, f64::min)
            }),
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
            CellChoice::Periodic { foam } => validate_foam(foam, prefix),
        }
    }
}

/// Most bubbles of a periodic cell (the Laguerre neighbours and the nearest-image searches
/// are O(n²); beyond this a run would spend its time there).
pub const MAX_FOAM_BUBBLES: usize = 4096;

/// The checks of an explicit foam: a non-degenerate lattice, finite centres, radii > 0,
/// every bubble whole in the 3 × 3 block of cells the mesher uses (diameter below the
/// cell's smaller height), and no two bubbles (or a bubble and its image) touching.
fn validate_foam(foam: &Packing, prefix: &str) -> Result<(), ParamError> {
    let n = foam.radii.len();
    if n == 0 || n > MAX_FOAM_BUBBLES || foam.centres.len() != n {
        return Err(ParamError::new(
            format!("{prefix}.radii"),
            n,
            format!(
                "from 1 to {MAX_FOAM_BUBBLES} bubbles, one centre each ({} centres given)",
                foam.centres.len()
            ),
        ));
    }
    let lattice = Lattice::new(foam.lattice[0], foam.lattice[1])
        .map_err(|e| ParamError::new(format!("{prefix}.lattice"), format!("{:?}", foam.lattice), e))?;
    let height = lattice.min_height();
    for (i, (c, r)) in foam.centres.iter().zip(&foam.radii).enumerate() {
        if !(c[0].is_finite() && c[1].is_finite()) {
            return Err(ParamError::new(
                format!("{prefix}.centres[{i}]"),
                format!("{c:?}"),
                "a finite point",
            ));
        }
        require(
            &format!("{prefix}.radii[{i}]"),
            *r,
            r.is_finite() && *r > 0.0 && 2.0 * r < height,
            &format!(
                "a finite radius > 0 and below {:.6}, half the smaller height of the cell",
                0.5 * height
            ),
        )?;
    }
    let film = foam.min_film();
    require(
        &format!("{prefix}.centres"),
        film,
        film > 0.0,
        "bubbles that neither touch nor overlap (the value is the thinnest film between two bubbles, or a bubble \
         and its own image)",
    )
}

/// A hex case: fluid, cell and the space–time discretisation. The time span, the
/// sampling, the step budget, the error tolerance (`rtol`) and the snapshot times
/// (`profile_times`) come from the shared [`crate::model::numerics::Numerics`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexCase {
    /// Dimensionless groups.
    pub fluid: Dimensionless,
    /// The cell.
    pub cell: CellChoice,
    /// Mesh and time-step settings.
    pub mesh: HexMesh,
    /// The polymer, when it is not the paper's fluid (one Oldroyd-B mode of fraction
    /// `fluid.beta` at the reference time, `None`): any model of
    /// [`crate::physics::constitutive`] with any modes, whose fractions sum to `fluid.beta`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology: Option<Rheology>,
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
    /// Replace a poor mesh during the run (always, except in studies of the time
    /// integration, where remeshing at step-dependent times would mix spatial error into
    /// the comparison). Not a case-file field.
    #[serde(default = "remesh_default", skip_serializing_if = "is_true")]
    pub remesh: bool,
}

fn remesh_default() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

impl Default for HexMesh {
    fn default() -> Self {
        Self {
            h: 0.08,
            elements_across: 4.0,
            dt_init: 1e-3,
            dt_max: 1.0,
            dt_min: 1e-9,
            remesh: true,
        }
    }
}

impl HexCase {
    /// Check every input; errors name the case-file field. The size of the problem is
    /// checked separately, against `numerics.memory_limit_mb` ([`HexCase::estimate`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.fluid.validate("fluid")?;
        if let Some(r) = &self.rheology {
            r.validate("fluid")?;
            let total = r.beta();
            require(
                "fluid.modes",
                total,
                (total - self.fluid.beta).abs() <= 1e-12 * self.fluid.beta.max(1.0),
                &format!("modes whose beta sum to fluid.beta = {}", self.fluid.beta),
            )?;
        }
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
        pos("dt_init", m.dt_init)?;
        pos("dt_max", m.dt_max)?;
        pos("dt_min", m.dt_min)?;
        require(
            "numerics.elements_across",
            m.elements_across,
            (1.0..=MAX_ELEMENTS_ACROSS).contains(&m.elements_across),
            &format!("a number of elements from 1 to {MAX_ELEMENTS_ACROSS}"),
        )?;
        require("numerics.dt_min", m.dt_min, m.dt_min <= m.dt_init, "at most dt_init")?;
        require("numerics.dt_max", m.dt_max, m.dt_max >= m.dt_init, "at least dt_init")?;
        if self.fluid.n.is_finite() {
            require(
                "fluid.Phi",
                self.fluid.phi,
                self.fluid.phi > 0.0,
                "a number > 0 when N is finite (with Φ = 0 no gas dissolves, so there is nothing to diffuse; use N = \"inf\")",
            )?;
        }
        let shortest = self.shortest_side();
        require(
            "numerics.h",
            m.h,
            m.h <= shortest,
            &format!(
                "at most {shortest:.4}, the shortest side of the cell (a bubble arc or a film along a mirror line; in a \
                 periodic cell the smallest radius or lattice vector), or the mesh cannot resolve the bubbles"
            ),
        )?;
        Ok(())
    }

    /// Length of the shortest side of the cell's fluid domain ([`CellChoice::shortest_side`]).
    pub fn shortest_side(&self) -> f64 {
        self.cell.shortest_side()
    }

    /// An estimate of the problem's size before anything is allocated: the Taylor–Hood
    /// unknowns of the initial mesh and the memory the run needs, from the fluid area and
    /// `h` (see the module doc; `tests` hold the estimate against real meshes).
    pub fn estimate(&self) -> Estimate {
        let area = self.cell.fluid_area();
        let h = self.mesh.h;
        // Triangles of side ~h cover the fluid (area √3/4 h² each), refined near the arcs;
        // the constant is fitted to the meshes of the paper's cells (within a factor 1.5).
        let triangles = 3.5 * area / (h * h);
        // Six-node triangles: about 2 vertices and 4 nodes per 2 triangles; 2 velocity
        // components per node, 1 pressure per vertex.
        let unknowns = 2.0 * 2.0 * triangles + 0.5 * triangles;
        Estimate {
            unknowns,
            bytes: BYTES_PER_UNKNOWN * unknowns,
        }
    }
}

/// The size of a hex problem, estimated before meshing ([`HexCase::estimate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Stokes unknowns of the initial mesh.
    pub unknowns: f64,
    /// Memory of the run (matrices, factorisations, fields), bytes.
    pub bytes: f64,
}

/// Largest `numerics.elements_across`: films resolved by more elements than this would
/// only make the remeshed problem large without changing the result.
pub const MAX_ELEMENTS_ACROSS: f64 = 32.0;

/// Memory per Stokes unknown of a run: the LDLᵀ factor of the Taylor–Hood system with
/// its fill, the diffusion factor, the assembled matrices and the fields on quadrature
/// points. Measured as peak resident memory over unknowns at h = 0.02 (docs/reliability.md).
pub const BYTES_PER_UNKNOWN: f64 = 4096.0;
