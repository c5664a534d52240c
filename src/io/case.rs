//! The TOML case file: one run of one model.
//!
//! ```toml
//! model = "spheres"            # required: "spheres" | "circles" | "shell"
//! title = "free text"          # optional
//!
//! [fluid]                      # dimensionless groups (Table 1); each defaults to
//! De = 1.5                     # physics::params::Dimensionless::default()
//! beta = 0.8333333333333334
//! N = "inf"                    # "inf" (string) or inf (TOML float) for N and Gamma
//! Gamma = inf
//! Phi = 0.32
//! pa_over_pg0 = 0.1
//!
//! # ... or, instead of [fluid], the physical parameters in SI units (Table 2),
//! # converted with Physical::to_dimensionless():
//! # [physical]  G, tau, mu, D, R0, S, pa, pg0, H, T, R
//!
//! [bubbles]                    # depends on the model:
//! # spheres: volumes = [..] OR radii = [..] (v = r³); reservoir = X (required, > 0);
//! #          elastic_extent = x (optional: polymer stress only within fluid volume x)
//! # circles: areas = [..] OR radii = [..] (a = π r²), and either
//! #            fluid_areas = [..] with optional weights = [..] (default all 1), or
//! #            lattice = "2L1S" | "1L2S", spacing = 3.0, partition = "area" | "circumference"
//! #            (the paper's hexagonal cell; radii, fluid areas and weights come from it)
//! # shell:   geometry = "sphere" | "circle" (default sphere), radius = 1.0, fluid_size = X (required)
//! # hex:     lattice = "2L1S" | "1L2S" (the paper's radii 1 and 1/2) OR radii = [r1, r2] (bidisperse
//! #          cell of Fig. 1, r1 the less frequent bubble) OR radius = r (monodisperse cell of ref. [5]);
//! #          spacing = d (default 3)
//! radii = [1.0, 0.6]
//! reservoir = 20.0
//!
//! [numerics]                   # radial::Numerics; each key defaults to Numerics::default()
//! cells = 64
//! rtol = 1e-6
//! atol = 1e-9
//! t_end = 200.0
//! max_steps = 200000
//! far_field = 1e4
//! cluster = 1.0
//! sampling = { kind = "log", n = 200, t_first = 1e-3 }
//! # or { kind = "linear", n = 100 } or { kind = "times", times = [1.0, 10.0] };
//! # n defaults to 200 (log) / 100 (linear), t_first to 1e-3
//! # hex only: h (element size, default 0.08), elements_across (4), dt_init (1e-3), dt_max (0.1),
//! #   dt_min (1e-9); rtol is the step error tolerance (default 1e-3 for hex), t_end defaults to 10;
//! #   profile_times are the VTU snapshot times. cells, atol, far_field, cluster are 1-D only.
//!
//! [sweep]                      # optional: several values of some keys, see io::sweep
//! [plot]                       # optional: x, y, series, logx, logy, title, see io::plot
//! ```
//!
//! Unknown keys are errors, so typos are caught. Every invalid value gives an
//! error that names the dotted field (`bubbles.reservoir`), the value and what
//! would be allowed; errors of TOML syntax or type keep toml's line and column.
//! Parsing never panics.
//!
//! [`parse_case`] reads a file without `[sweep]`; files with one are read by
//! [`crate::io::parse_input`] (or [`crate::io::sweep::parse_sweep`]).

use crate::hex::run::{CellChoice, HexCase, HexMesh};
use crate::io::output::format_f64;
use crate::physics::geometry::{Configuration, DOMAIN_WEIGHTS, HexCell};
use crate::physics::params::{Dimensionless, ParamError, Physical, Scales, require};
use crate::radial::{Case, CirclesCase, Dimension, Numerics, Sampling, ShellCase, SpheresCase};
use serde::de::{self, Deserializer, Unexpected, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The case run by `foamgrowth run` without a case file (`cases/default.toml`).
pub const DEFAULT_CASE: &str = include_str!("../../cases/default.toml");

/// A small two-sphere case (`cases/examples/two_spheres.toml`), used by tests and examples.
pub const SPHERES_EXAMPLE: &str = include_str!("../../cases/examples/two_spheres.toml");

/// Largest number of samples of a time series.
pub const MAX_SAMPLES: usize = 1_000_000;

/// `text` cut to at most `max` characters (with `…` when cut), so that an error message
/// never echoes a megabyte of input.
pub fn shorten(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// A case file as understood: the model input, the numerics and the metadata
/// needed to report how the input was read.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseFile {
    /// The `title`, if given.
    pub title: Option<String>,
    /// The model and its inputs (validated).
    pub case: Case,
    /// Discretisation and integration settings (validated).
    pub numerics: Numerics,
    /// The dimensionless groups the model sees (from `[fluid]` or converted from `[physical]`).
    pub groups: Dimensionless,
    /// The physical input and its conversion scales, when `[physical]` was given.
    pub physical: Option<PhysicalInput>,
    /// The hexagonal cell, when a `circles` case used `bubbles.lattice`.
    pub cell: Option<HexCell>,
    /// The `[plot]` table (defaults when absent).
    pub plot: PlotSpec,
}

/// Physical parameters as given in `[physical]`, with the scales of the conversion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhysicalInput {
    /// The parameters, SI units.
    pub input: Physical,
    /// τ, R0, p_g0 − p_a and p_a: multiply dimensionless results by these.
    pub scales: Scales,
}

/// The `[plot]` table: what the plot of a run or a sweep shows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, expecting = "the [plot] table")]
pub struct PlotSpec {
    /// Horizontal axis: a swept key (a dotted path) or `"t"` (time series of every member).
    pub x: Option<String>,
    /// Vertical axis: a column name (for a sweep, a column of `sweep.csv`).
    pub y: Option<String>,
    /// A swept key: one line per value of it.
    pub series: Option<String>,
    /// Logarithmic horizontal axis.
    pub logx: Option<bool>,
    /// Logarithmic vertical axis.
    pub logy: Option<bool>,
    /// Plot title (defaults to the case title).
    pub title: Option<String>,
    /// Lower end of the vertical axis (default: from the data).
    pub ymin: Option<f64>,
    /// Upper end of the vertical axis (default: from the data).
    pub ymax: Option<f64>,
}

/// Why a case file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("reading `{}`: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax, a wrong type or an unknown key (toml's message, with line and column;
    /// each line of it cut to a readable length, so a megabyte line is not echoed).
    #[error("{}", toml_message(.0))]
    Toml(#[from] toml::de::Error),
    /// The file is not UTF-8 text.
    #[error("`{}` is not UTF-8 text (the first invalid byte is at offset {offset}); save it as UTF-8", path.display())]
    Encoding {
        /// The file.
        path: PathBuf,
        /// Byte offset of the first invalid byte.
        offset: usize,
    },
    /// A value outside its allowed range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A required key is absent.
    #[error("missing `{field}`: {allowed}")]
    Missing {
        /// Dotted name of the key.
        field: String,
        /// What is expected there.
        allowed: String,
    },
    /// Two keys that exclude each other were both given.
    #[error("`{first}` and `{second}` cannot both be given: {why}")]
    Conflict {
        /// One key.
        first: String,
        /// The other.
        second: String,
        /// What to do instead.
        why: String,
    },
    /// A key that has no meaning in this context (e.g. for this model).
    #[error("`{field}` does not apply here: {why}")]
    NotApplicable {
        /// Dotted name of the key.
        field: String,
        /// Why, and what is allowed.
        why: String,
    },
    /// A `[sweep]` table that cannot be expanded.
    #[error("invalid `sweep.{key}`: {why}")]
    Sweep {
        /// The sweep key (as written).
        key: String,
        /// What is wrong and what is allowed.
        why: String,
    },
    /// [`parse_case`] was given a file with a `[sweep]` table.
    #[error("this case has a [sweep] table: read it with io::parse_input or io::sweep::parse_sweep")]
    HasSweep,
    /// Some members of a sweep are invalid.
    #[error("{}", members_message(*.total, .errors))]
    Members {
        /// Number of members of the sweep.
        total: usize,
        /// One entry per invalid member.
        errors: Vec<MemberError>,
    },
}

/// An invalid member of a sweep.
#[derive(Debug)]
pub struct MemberError {
    /// Index of the member (from 0).
    pub index: usize,
    /// Its label, e.g. `beta=0.8333_De=1.5`.
    pub label: String,
    /// What is wrong with it.
    pub error: Box<CaseError>,
}

/// Longest line of an error message that echoes the input.
const MESSAGE_LINE: usize = 160;

fn toml_message(e: &toml::de::Error) -> String {
    let text = e.to_string();
    let lines: Vec<String> = text.trim_end().lines().map(|l| shorten(l, MESSAGE_LINE)).collect();
    lines.join("\n")
}

fn members_message(total: usize, errors: &[MemberError]) -> String {
    let mut s = format!("{} of {total} sweep members are invalid:", errors.len());
    for e in errors {
        let msg = e.error.to_string().replace('\n', "\n    ");
        s.push_str(&format!("\n  member {} ({}): {msg}", e.index, e.label));
    }
    s
}

impl CaseError {
    /// True for errors in the input (exit code 2), false for I/O errors.
    pub fn is_invalid_input(&self) -> bool {
        !matches!(self, CaseError::Read { .. })
    }
}

/// Parse and validate a case file without `[sweep]`.
pub fn parse_case(text: &str) -> Result<CaseFile, CaseError> {
    let raw = parse_raw(text)?;
    if raw.sweep.is_some() {
        return Err(CaseError::HasSweep);
    }
    build_single(raw)
}

/// [`build`] for a case without `[sweep]`: its plot can only be against time.
pub(crate) fn build_single(raw: RawCase) -> Result<CaseFile, CaseError> {
    let case = build(raw)?;
    if let Some(x) = &case.plot.x
        && x != "t"
    {
        let allowed = "\"t\": a case without [sweep] is plotted against time";
        return Err(ParamError::new("plot.x", format!("\"{x}\""), allowed).into());
    }
    if case.plot.series.is_some() {
        return Err(CaseError::NotApplicable {
            field: "plot.series".into(),
            why: "only a case with [sweep] has series".into(),
        });
    }
    if let Some(y) = &case.plot.y {
        let columns = case.case.columns();
        if !columns.contains(y) {
            let allowed = format!("a column of the time series: {}", columns.join(", "));
            return Err(ParamError::new("plot.y", format!("\"{}\"", shorten(y, 40)), allowed).into());
        }
    }
    Ok(case)
}

/// Read, parse and validate a case file without `[sweep]`.
pub fn load_case(path: impl AsRef<Path>) -> Result<CaseFile, CaseError> {
    parse_case(&read_text(path.as_ref())?)
}

/// Read a case file's text (UTF-8, or an error naming the offset of the first bad byte).
pub(crate) fn read_text(path: &Path) -> Result<String, CaseError> {
    let bytes = std::fs::read(path).map_err(|source| CaseError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| CaseError::Encoding {
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

// ---------------------------------------------------------------------------
// The raw (untyped-range) form, as deserialized.

/// A number: a TOML float or integer, or the strings `"inf"`, `"+inf"`, `"-inf"`, `"infinity"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Num(pub f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (or \"inf\")")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
                Ok(Num(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Num, E> {
                match v.trim().to_ascii_lowercase().as_str() {
                    "inf" | "+inf" | "infinity" | "+infinity" => Ok(Num(f64::INFINITY)),
                    "-inf" | "-infinity" => Ok(Num(f64::NEG_INFINITY)),
                    _ => Err(E::invalid_value(Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Which model a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ModelKind {
    Spheres,
    Circles,
    Shell,
    Hex,
}

impl ModelKind {
    fn name(self) -> &'static str {
        match self {
            ModelKind::Spheres => "spheres",
            ModelKind::Circles => "circles",
            ModelKind::Shell => "shell",
            ModelKind::Hex => "hex",
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a case file (a TOML table)")]
pub(crate) struct RawCase {
    model: Option<ModelKind>,
    pub(crate) title: Option<String>,
    fluid: Option<RawFluid>,
    physical: Option<RawPhysical>,
    bubbles: Option<RawBubbles>,
    numerics: Option<RawNumerics>,
    pub(crate) sweep: Option<toml::Table>,
    pub(crate) plot: Option<PlotSpec>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "the [fluid] table")]
struct RawFluid {
    #[serde(rename = "De")]
    de: Option<Num>,
    beta: Option<Num>,
    #[serde(rename = "N")]
    n: Option<Num>,
    #[serde(rename = "Gamma")]
    gamma: Option<Num>,
    #[serde(rename = "Phi")]
    phi: Option<Num>,
    pa_over_pg0: Option<Num>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "the [physical] table")]
struct RawPhysical {
    #[serde(rename = "G")]
    g: Option<Num>,
    tau: Option<Num>,
    mu: Option<Num>,
    #[serde(rename = "D")]
    d: Option<Num>,
    #[serde(rename = "R0")]
    r0: Option<Num>,
    #[serde(rename = "S")]
    s: Option<Num>,
    pa: Option<Num>,
    pg0: Option<Num>,
    #[serde(rename = "H")]
    h: Option<Num>,
    #[serde(rename = "T")]
    t: Option<Num>,
    #[serde(rename = "R")]
    r: Option<Num>,
}

/// How the fluid of a lattice is split between the bubbles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Partition {
    Area,
    Circumference,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "the [bubbles] table")]
struct RawBubbles {
    volumes: Option<Vec<Num>>,
    radii: Option<Vec<Num>>,
    reservoir: Option<Num>,
    elastic_extent: Option<Num>,
    areas: Option<Vec<Num>>,
    fluid_areas: Option<Vec<Num>>,
    weights: Option<Vec<Num>>,
    lattice: Option<Configuration>,
    spacing: Option<Num>,
    partition: Option<Partition>,
    geometry: Option<Dimension>,
    radius: Option<Num>,
    fluid_size: Option<Num>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "the [numerics] table")]
struct RawNumerics {
    cells: Option<usize>,
    rtol: Option<Num>,
    atol: Option<Num>,
    t_end: Option<Num>,
    max_steps: Option<usize>,
    far_field: Option<Num>,
    cluster: Option<Num>,
    sampling: Option<RawSampling>,
    profile_times: Option<Vec<Num>>,
    h: Option<Num>,
    elements_across: Option<Num>,
    dt_init: Option<Num>,
    dt_max: Option<Num>,
    dt_min: Option<Num>,
    memory_limit_mb: Option<Num>,
}

impl RawNumerics {
    /// Refuse the keys of the other family of models (1-D or hex).
    fn check_keys(&self, model: ModelKind) -> Result<(), CaseError> {
        let one_d = [
            ("cells", self.cells.is_some()),
            ("atol", self.atol.is_some()),
            ("far_field", self.far_field.is_some()),
            ("cluster", self.cluster.is_some()),
        ];
        let hex = [
            ("h", self.h.is_some()),
            ("elements_across", self.elements_across.is_some()),
            ("dt_init", self.dt_init.is_some()),
            ("dt_max", self.dt_max.is_some()),
            ("dt_min", self.dt_min.is_some()),
        ];
        let (wrong, why) = if model == ModelKind::Hex {
            (&one_d[..], "a key of the 1-D models, not of model = \"hex\"")
        } else {
            (&hex[..], "a key of model = \"hex\" only")
        };
        match wrong.iter().find(|(_, given)| *given) {
            Some((k, _)) => Err(CaseError::NotApplicable {
                field: format!("numerics.{k}"),
                why: why.into(),
            }),
            None => Ok(()),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields,
    expecting = "a sampling table such as { kind = \"log\", n = 200 }"
)]
enum RawSampling {
    Log { n: Option<usize>, t_first: Option<Num> },
    Linear { n: Option<usize> },
    Times { times: Vec<Num> },
}

/// Deserialize the whole document (syntax, types and unknown keys).
pub(crate) fn parse_raw(text: &str) -> Result<RawCase, CaseError> {
    Ok(toml::from_str(text)?)
}

/// Deserialize a document tree (a sweep member).
pub(crate) fn raw_from_table(table: toml::Table) -> Result<RawCase, CaseError> {
    Ok(toml::Value::Table(table).try_into()?)
}

// ---------------------------------------------------------------------------
// From raw to typed, with range checks.

fn or(v: Option<Num>, default: f64) -> f64 {
    v.map_or(default, |n| n.0)
}

impl RawBubbles {
    /// Every `[bubbles]` key, with whether the file gives it.
    fn given(&self) -> [(&'static str, bool); 13] {
        [
            ("volumes", self.volumes.is_some()),
            ("radii", self.radii.is_some()),
            ("reservoir", self.reservoir.is_some()),
            ("elastic_extent", self.elastic_extent.is_some()),
            ("areas", self.areas.is_some()),
            ("fluid_areas", self.fluid_areas.is_some()),
            ("weights", self.weights.is_some()),
            ("lattice", self.lattice.is_some()),
            ("spacing", self.spacing.is_some()),
            ("partition", self.partition.is_some()),
            ("geometry", self.geometry.is_some()),
            ("radius", self.radius.is_some()),
            ("fluid_size", self.fluid_size.is_some()),
        ]
    }

    /// Refuse any given key outside `keys`, the `[bubbles]` keys of `model`.
    fn only(&self, keys: &[&str], model: ModelKind) -> Result<(), CaseError> {
        match self.given().into_iter().find(|(k, given)| *given && !keys.contains(k)) {
            None => Ok(()),
            Some((k, _)) => Err(CaseError::NotApplicable {
                field: format!("bubbles.{k}"),
                why: format!(
                    "not a key of model = \"{}\" (its [bubbles] keys are {})",
                    model.name(),
                    keys.join(", ")
                ),
            }),
        }
    }
}

/// A non-empty list of finite positive numbers.
fn positive_list(field: &str, v: &[Num], what: &str) -> Result<Vec<f64>, CaseError> {
    if v.is_empty() {
        return Err(ParamError::new(field, "[]", format!("a non-empty list of {what}")).into());
    }
    v.iter()
        .enumerate()
        .map(|(i, x)| {
            require(
                &format!("{field}[{i}]"),
                x.0,
                x.0 > 0.0 && x.0.is_finite(),
                &format!("{what}: finite numbers > 0"),
            )?;
            Ok(x.0)
        })
        .collect()
}

fn positive(field: &str, v: f64) -> Result<f64, CaseError> {
    require(field, v, v > 0.0 && v.is_finite(), "a finite number > 0")?;
    Ok(v)
}

/// Exactly one of two alternative keys.
/// Initial bubble sizes, given as sizes under `key` (`bubbles.volumes` or
/// `bubbles.areas`) or as `bubbles.radii` converted with `dimension`.
fn initial_sizes(
    key: &str,
    sizes: &Option<Vec<Num>>,
    radii: &Option<Vec<Num>>,
    dimension: Dimension,
) -> Result<Vec<f64>, CaseError> {
    let (by_size, list) = one_of((key, sizes), ("bubbles.radii", radii), "the initial bubble sizes")?;
    if by_size {
        positive_list(key, list, key.trim_start_matches("bubbles."))
    } else {
        Ok(positive_list("bubbles.radii", list, "radii")?
            .iter()
            .map(|&r| dimension.size(r))
            .collect())
    }
}

fn one_of<'a, T>(a: (&str, &'a Option<T>), b: (&str, &'a Option<T>), what: &str) -> Result<(bool, &'a T), CaseError> {
    match (a.1, b.1) {
        (Some(_), Some(_)) => Err(CaseError::Conflict {
            first: a.0.to_string(),
            second: b.0.to_string(),
            why: format!("give {what} by one of them"),
        }),
        (Some(x), None) => Ok((true, x)),
        (None, Some(x)) => Ok((false, x)),
        (None, None) => Err(CaseError::Missing {
            field: format!("{} or {}", a.0, b.0),
            allowed: format!("{what} are required"),
        }),
    }
}

fn fluid_groups(f: &RawFluid) -> Dimensionless {
    let d = Dimensionless::default();
    Dimensionless {
        de: or(f.de, d.de),
        beta: or(f.beta, d.beta),
        n: or(f.n, d.n),
        gamma: or(f.gamma, d.gamma),
        phi: or(f.phi, d.phi),
        pa_over_pg0: or(f.pa_over_pg0, d.pa_over_pg0),
    }
}

fn physical_params(p: &RawPhysical) -> Physical {
    let d = Physical::default();
    Physical {
        g: or(p.g, d.g),
        tau: or(p.tau, d.tau),
        mu: or(p.mu, d.mu),
        diffusivity: or(p.d, d.diffusivity),
        r0: or(p.r0, d.r0),
        surface_tension: or(p.s, d.surface_tension),
        pa: or(p.pa, d.pa),
        pg0: or(p.pg0, d.pg0),
        henry: or(p.h, d.henry),
        temperature: or(p.t, d.temperature),
        gas_constant: or(p.r, d.gas_constant),
    }
}

fn numerics(n: &RawNumerics) -> Result<Numerics, CaseError> {
    let d = Numerics::default();
    let sampling = match &n.sampling {
        None => d.sampling.clone(),
        Some(RawSampling::Log { n, t_first }) => Sampling::Log {
            n: n.unwrap_or(200),
            t_first: or(*t_first, 1e-3),
        },
        Some(RawSampling::Linear { n }) => Sampling::Linear { n: n.unwrap_or(100) },
        Some(RawSampling::Times { times }) => Sampling::Times {
            times: times.iter().map(|t| t.0).collect(),
        },
    };
    let out = Numerics {
        cells: n.cells.unwrap_or(d.cells),
        rtol: or(n.rtol, d.rtol),
        atol: or(n.atol, d.atol),
        t_end: or(n.t_end, d.t_end),
        sampling,
        max_steps: n.max_steps.unwrap_or(d.max_steps),
        far_field: or(n.far_field, d.far_field),
        cluster: or(n.cluster, d.cluster),
        profile_times: n
            .profile_times
            .as_ref()
            .map_or(d.profile_times, |v| v.iter().map(|t| t.0).collect()),
        memory_limit_mb: or(n.memory_limit_mb, d.memory_limit_mb),
    };
    out.validate("numerics")?;
    match &out.sampling {
        Sampling::Linear { n } | Sampling::Log { n, .. } if *n > MAX_SAMPLES => {
            let allowed = format!("an integer from 1 to {MAX_SAMPLES}");
            return Err(ParamError::new("numerics.sampling.n", n, allowed).into());
        }
        Sampling::Times { times } if times.len() > MAX_SAMPLES => {
            let allowed = format!("at most {MAX_SAMPLES} times");
            return Err(
                ParamError::new("numerics.sampling.times", format!("a list of {}", times.len()), allowed).into(),
            );
        }
        _ => {}
    }
    if let Sampling::Times { times } = &out.sampling {
        for (i, w) in times.windows(2).enumerate() {
            if w[1] <= w[0] {
                return Err(ParamError::new(
                    format!("numerics.sampling.times[{}]", i + 1),
                    w[1],
                    "times in ascending order",
                )
                .into());
            }
        }
    }
    Ok(out)
}

/// Typed case from the raw form: every check, in the order of the file.
pub(crate) fn build(raw: RawCase) -> Result<CaseFile, CaseError> {
    let model = raw.model.ok_or_else(|| CaseError::Missing {
        field: "model".into(),
        allowed: "one of \"spheres\", \"circles\", \"shell\", \"hex\"".into(),
    })?;
    let (groups, physical) = match (&raw.fluid, &raw.physical) {
        (Some(_), Some(_)) => {
            return Err(CaseError::Conflict {
                first: "fluid".into(),
                second: "physical".into(),
                why: "give the fluid either as dimensionless groups [fluid] or as physical parameters [physical]"
                    .into(),
            });
        }
        (Some(f), None) => {
            let g = fluid_groups(f);
            g.validate("fluid")?;
            (g, None)
        }
        (None, Some(p)) => {
            let p = physical_params(p);
            p.validate("physical")?;
            let g = p.to_dimensionless();
            g.validate("fluid").map_err(|mut e| {
                e.field = format!("{} (converted from [physical])", e.field);
                e
            })?;
            (
                g,
                Some(PhysicalInput {
                    input: p,
                    scales: p.scales(),
                }),
            )
        }
        (None, None) => {
            let g = Dimensionless::default();
            g.validate("fluid")?;
            (g, None)
        }
    };
    let empty = RawBubbles::default();
    let b = raw.bubbles.as_ref().unwrap_or(&empty);
    let (case, cell) = match model {
        ModelKind::Spheres => (Case::Spheres(spheres(b, groups)?), None),
        ModelKind::Circles => {
            let (c, cell) = circles(b, groups)?;
            (Case::Circles(c), cell)
        }
        ModelKind::Shell => (Case::Shell(shell(b, groups)?), None),
        ModelKind::Hex => (Case::Hex(hex(b, groups, raw.numerics.as_ref())?), None),
    };
    let default_numerics = RawNumerics::default();
    let raw_numerics = raw.numerics.as_ref().unwrap_or(&default_numerics);
    raw_numerics.check_keys(model)?;
    let mut numerics = numerics(raw_numerics)?;
    if model == ModelKind::Hex {
        if raw_numerics.rtol.is_none() {
            numerics.rtol = 1e-3;
        }
        if raw_numerics.t_end.is_none() {
            numerics.t_end = 10.0;
        }
    }
    // Everything a run checks before it allocates, the size estimate included: a case
    // that is accepted here is one that runs.
    case.preflight(&numerics)?;
    let plot = raw.plot.unwrap_or_default();
    check_texts(raw.title.as_deref(), &plot)?;
    Ok(CaseFile {
        title: raw.title,
        case,
        numerics,
        groups,
        physical,
        cell,
        plot,
    })
}

/// Longest title, in characters: a title is a label on a plot, not a document.
pub const MAX_TITLE: usize = 200;

/// The title and the plot settings: lengths bounded, the vertical range in order.
fn check_texts(title: Option<&str>, plot: &PlotSpec) -> Result<(), CaseError> {
    for (field, text) in [("title", title), ("plot.title", plot.title.as_deref())] {
        if let Some(t) = text
            && t.chars().count() > MAX_TITLE
        {
            return Err(ParamError::new(
                field,
                format!("\"{}\" ({} characters)", shorten(t, 40), t.chars().count()),
                format!("at most {MAX_TITLE} characters"),
            )
            .into());
        }
    }
    for (field, v) in [("plot.ymin", plot.ymin), ("plot.ymax", plot.ymax)] {
        if let Some(v) = v {
            require(field, v, v.is_finite(), "a finite number")?;
        }
    }
    if let (Some(lo), Some(hi)) = (plot.ymin, plot.ymax) {
        require("plot.ymax", hi, hi > lo, &format!("a number above plot.ymin = {lo}"))?;
    }
    Ok(())
}

fn hex(b: &RawBubbles, fluid: Dimensionless, n: Option<&RawNumerics>) -> Result<HexCase, CaseError> {
    b.only(&["lattice", "radii", "radius", "spacing"], ModelKind::Hex)?;
    let spacing = or(b.spacing, 3.0);
    let given = [
        ("bubbles.lattice", b.lattice.is_some()),
        ("bubbles.radii", b.radii.is_some()),
        ("bubbles.radius", b.radius.is_some()),
    ];
    let present: Vec<&str> = given.iter().filter(|(_, g)| *g).map(|(k, _)| *k).collect();
    if present.len() > 1 {
        return Err(CaseError::Conflict {
            first: present[0].into(),
            second: present[1].into(),
            why: "give the cell as lattice (paper radii), radii = [r1, r2] or radius (monodisperse)".into(),
        });
    }
    let cell = if let Some(config) = b.lattice {
        CellChoice::paper(config, spacing)
    } else if let Some(r) = &b.radii {
        let r = positive_list("bubbles.radii", r, "radii")?;
        if r.len() != 2 {
            return Err(ParamError::new(
                "bubbles.radii",
                list(&r),
                "two radii [r1, r2] (bubble 1 is the less frequent)",
            )
            .into());
        }
        CellChoice::Bidisperse {
            cell: HexCell {
                spacing,
                r1: r[0],
                r2: r[1],
            },
        }
    } else if let Some(r) = b.radius {
        CellChoice::Monodisperse { spacing, radius: r.0 }
    } else {
        return Err(CaseError::Missing {
            field: "bubbles.lattice".into(),
            allowed: "lattice = \"2L1S\" | \"1L2S\", or radii = [r1, r2], or radius = r".into(),
        });
    };
    let d = HexMesh::default();
    let e = RawNumerics::default();
    let n = n.unwrap_or(&e);
    let case = HexCase {
        fluid,
        cell,
        mesh: HexMesh {
            h: or(n.h, d.h),
            elements_across: or(n.elements_across, d.elements_across),
            dt_init: or(n.dt_init, d.dt_init),
            dt_max: or(n.dt_max, d.dt_max),
            dt_min: or(n.dt_min, d.dt_min),
        },
    };
    case.validate()?;
    Ok(case)
}

fn spheres(b: &RawBubbles, fluid: Dimensionless) -> Result<SpheresCase, CaseError> {
    b.only(&["volumes", "radii", "reservoir", "elastic_extent"], ModelKind::Spheres)?;
    let volumes = initial_sizes("bubbles.volumes", &b.volumes, &b.radii, Dimension::Sphere)?;
    let reservoir = b.reservoir.ok_or_else(|| CaseError::Missing {
        field: "bubbles.reservoir".into(),
        allowed: "the fluid volume X of the gas reservoir, a finite number > 0".into(),
    })?;
    let reservoir = positive("bubbles.reservoir", reservoir.0)?;
    let elastic_extent = b
        .elastic_extent
        .map(|x| positive("bubbles.elastic_extent", x.0))
        .transpose()?;
    Ok(SpheresCase {
        fluid,
        volumes,
        reservoir,
        elastic_extent,
    })
}

fn circles(b: &RawBubbles, fluid: Dimensionless) -> Result<(CirclesCase, Option<HexCell>), CaseError> {
    b.only(
        &[
            "areas",
            "radii",
            "fluid_areas",
            "weights",
            "lattice",
            "spacing",
            "partition",
        ],
        ModelKind::Circles,
    )?;
    if let Some(config) = b.lattice {
        for (key, present) in [
            ("bubbles.areas", b.areas.is_some()),
            ("bubbles.radii", b.radii.is_some()),
            ("bubbles.fluid_areas", b.fluid_areas.is_some()),
            ("bubbles.weights", b.weights.is_some()),
        ] {
            if present {
                return Err(CaseError::Conflict {
                    first: "bubbles.lattice".into(),
                    second: key.into(),
                    why: "the lattice sets the radii (1 and 0.5), the fluid areas and the weights".into(),
                });
            }
        }
        let spacing = or(b.spacing, 3.0);
        let cell = HexCell::paper(config, spacing);
        cell.validate("bubbles")?;
        let fluid_areas = match b.partition.unwrap_or(Partition::Area) {
            Partition::Area => cell.partition_by_area(),
            Partition::Circumference => cell.partition_by_circumference(),
        };
        let case = CirclesCase {
            fluid,
            areas: cell.bubble_areas().to_vec(),
            fluid_areas: fluid_areas.to_vec(),
            weights: DOMAIN_WEIGHTS.to_vec(),
        };
        return Ok((case, Some(cell)));
    }
    for (key, present) in [
        ("bubbles.spacing", b.spacing.is_some()),
        ("bubbles.partition", b.partition.is_some()),
    ] {
        if present {
            return Err(CaseError::NotApplicable {
                field: key.into(),
                why: "only used with bubbles.lattice".into(),
            });
        }
    }
    let areas = initial_sizes("bubbles.areas", &b.areas, &b.radii, Dimension::Circle)?;
    let by_area = b.areas.is_some();
    let fluid_areas = b.fluid_areas.as_ref().ok_or_else(|| CaseError::Missing {
        field: "bubbles.fluid_areas".into(),
        allowed: "one fluid area per bubble (or use bubbles.lattice)".into(),
    })?;
    let fluid_areas = positive_list("bubbles.fluid_areas", fluid_areas, "fluid areas")?;
    same_len("bubbles.fluid_areas", fluid_areas.len(), areas.len(), by_area)?;
    let weights = match &b.weights {
        None => vec![1.0; areas.len()],
        Some(w) => {
            let w = positive_list("bubbles.weights", w, "weights")?;
            same_len("bubbles.weights", w.len(), areas.len(), by_area)?;
            w
        }
    };
    Ok((
        CirclesCase {
            fluid,
            areas,
            fluid_areas,
            weights,
        },
        None,
    ))
}

fn same_len(field: &str, len: usize, bubbles: usize, by_area: bool) -> Result<(), CaseError> {
    if len == bubbles {
        return Ok(());
    }
    let sizes = if by_area { "bubbles.areas" } else { "bubbles.radii" };
    Err(ParamError::new(
        field,
        format!("a list of {len}"),
        format!("one entry per bubble: {bubbles}, the length of {sizes}"),
    )
    .into())
}

fn shell(b: &RawBubbles, fluid: Dimensionless) -> Result<ShellCase, CaseError> {
    b.only(&["geometry", "radius", "fluid_size"], ModelKind::Shell)?;
    let radius = positive("bubbles.radius", or(b.radius, 1.0))?;
    let fluid_size = b.fluid_size.ok_or_else(|| CaseError::Missing {
        field: "bubbles.fluid_size".into(),
        allowed: "the fluid volume (sphere) or area (circle) of the shell, a finite number > 0".into(),
    })?;
    let fluid_size = positive("bubbles.fluid_size", fluid_size.0)?;
    Ok(ShellCase {
        fluid,
        dimension: b.geometry.unwrap_or(Dimension::Sphere),
        radius,
        fluid_size,
    })
}

// ---------------------------------------------------------------------------
// Reporting.

/// The dimensionless groups under their case-file names, in the order of `[fluid]`.
pub fn group_entries(d: &Dimensionless) -> Vec<(&'static str, f64)> {
    vec![
        ("De", d.de),
        ("beta", d.beta),
        ("N", d.n),
        ("Gamma", d.gamma),
        ("Phi", d.phi),
        ("pa_over_pg0", d.pa_over_pg0),
    ]
}

/// The physical parameters under their case-file names, in the order of `[physical]`.
pub fn physical_entries(p: &Physical) -> Vec<(&'static str, f64)> {
    vec![
        ("G", p.g),
        ("tau", p.tau),
        ("mu", p.mu),
        ("D", p.diffusivity),
        ("R0", p.r0),
        ("S", p.surface_tension),
        ("pa", p.pa),
        ("pg0", p.pg0),
        ("H", p.henry),
        ("T", p.temperature),
        ("R", p.gas_constant),
    ]
}

/// Units of the `[physical]` keys, by name.
fn unit(name: &str) -> &'static str {
    match name {
        "G" | "pa" | "pg0" => "Pa",
        "tau" => "s",
        "mu" => "Pa s",
        "D" => "m^2/s",
        "R0" => "m",
        "S" => "N/m",
        "H" => "mol/(N m)",
        "T" => "K",
        "R" => "J/(mol K)",
        _ => "",
    }
}

/// The model's name in the case file.
pub fn model_name(case: &Case) -> &'static str {
    match case {
        Case::Spheres(_) => "spheres",
        Case::Circles(_) => "circles",
        Case::Shell(_) => "shell",
        Case::Hex(_) => "hex",
    }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", items.join(", "))
}

/// A multi-line description of the case as understood (used by `foamgrowth check`).
impl fmt::Display for CaseFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(t) = &self.title {
            writeln!(f, "title: {t}")?;
        }
        writeln!(f, "model: {}", model_name(&self.case))?;
        if let Some(p) = &self.physical {
            writeln!(f, "physical input (SI):")?;
            for (k, v) in physical_entries(&p.input) {
                writeln!(f, "  {k:<4} = {} {}", format_f64(v), unit(k))?;
            }
            let s = &p.scales;
            writeln!(
                f,
                "scales: time tau = {} s, length R0 = {} m, pressure pg0 - pa = {} Pa, ambient pa = {} Pa",
                format_f64(s.time),
                format_f64(s.length),
                format_f64(s.pressure),
                format_f64(s.ambient)
            )?;
            writeln!(f, "dimensionless groups (converted from [physical]):")?;
        } else {
            writeln!(f, "dimensionless groups ([fluid]):")?;
        }
        for (k, v) in group_entries(&self.groups) {
            writeln!(f, "  {k:<11} = {v}")?;
        }
        writeln!(f, "  (Pe = De/N = {})", self.groups.peclet())?;
        match &self.case {
            Case::Spheres(c) => {
                writeln!(
                    f,
                    "bubbles: {} spheres, volumes v = R^3 = {}",
                    c.volumes.len(),
                    list(&c.volumes)
                )?;
                let radii: Vec<f64> = c.volumes.iter().map(|v| v.cbrt()).collect();
                writeln!(f, "  radii = {}", list(&radii))?;
                writeln!(f, "  gas reservoir fluid volume X = {}", c.reservoir)?;
            }
            Case::Circles(c) => {
                writeln!(
                    f,
                    "bubbles: {} circles, areas a = pi R^2 = {}",
                    c.areas.len(),
                    list(&c.areas)
                )?;
                writeln!(f, "  fluid areas X = {}", list(&c.fluid_areas))?;
                writeln!(f, "  weights = {}", list(&c.weights))?;
                if let Some(cell) = &self.cell {
                    writeln!(
                        f,
                        "  hexagonal cell: spacing d = {}, r1 = {}, r2 = {}, gas fraction = {}",
                        cell.spacing,
                        cell.r1,
                        cell.r2,
                        cell.gas_fraction()
                    )?;
                }
            }
            Case::Shell(c) => {
                let g = match c.dimension {
                    Dimension::Sphere => "sphere",
                    Dimension::Circle => "circle",
                };
                writeln!(
                    f,
                    "bubble: one {g}, radius {}, fluid size X = {}",
                    c.radius, c.fluid_size
                )?;
            }
            Case::Hex(c) => {
                let dom = c.cell.domain();
                match &c.cell {
                    CellChoice::Bidisperse { cell } => writeln!(
                        f,
                        "cell: bidisperse hexagonal array, spacing d = {}, r1 = {} (1/12 in the domain), r2 = {} (1/6), gas fraction = {}",
                        cell.spacing,
                        cell.r1,
                        cell.r2,
                        cell.gas_fraction()
                    )?,
                    CellChoice::Monodisperse { spacing, radius } => writeln!(
                        f,
                        "cell: monodisperse hexagonal array, spacing d = {spacing}, radius {radius} (1/12 in the domain)"
                    )?,
                }
                writeln!(f, "  fluid area A_f = {}", dom.fluid_area())?;
                let m = &c.mesh;
                writeln!(
                    f,
                    "mesh: h = {}, elements across films = {}; steps: dt_init = {:e}, dt_max = {}, dt_min = {:e}",
                    m.h, m.elements_across, m.dt_init, m.dt_max, m.dt_min
                )?;
            }
        }
        let n = &self.numerics;
        writeln!(
            f,
            "numerics: cells = {}, rtol = {:e}, atol = {:e}, t_end = {}, max_steps = {}, far_field = {}, cluster = {}",
            n.cells, n.rtol, n.atol, n.t_end, n.max_steps, n.far_field, n.cluster
        )?;
        let samples = n.sampling.times(n.t_end).len();
        match &n.sampling {
            Sampling::Log { n, t_first } => write!(f, "sampling: log, n = {n} from t = {t_first}")?,
            Sampling::Linear { n } => write!(f, "sampling: linear, n = {n}")?,
            Sampling::Times { times } => write!(f, "sampling: {} given times", times.len())?,
        }
        writeln!(f, " ({samples} samples including t = 0 and t_end)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn err(text: &str) -> String {
        match parse_case(text) {
            Ok(c) => panic!("expected an error, got {c:?}"),
            Err(e) => e.to_string(),
        }
    }

    const SPHERES: &str = "model = \"spheres\"\n[bubbles]\nvolumes = [1.0, 0.5]\nreservoir = 10\n";

    #[test]
    fn default_case_parses() {
        let c = parse_case(SPHERES_EXAMPLE).expect("spheres example");
        let Case::Spheres(s) = &c.case else {
            panic!("not spheres")
        };
        assert_eq!(s.volumes.len(), 2);
        assert!((s.volumes[1] - 0.216).abs() < 1e-15);
        assert_eq!(s.reservoir, 20.0);
        assert_eq!(s.fluid.de, 1.5);
        assert_eq!(s.fluid.beta, 5.0 / 6.0);
        assert_eq!(c.numerics.t_end, 200.0);
        assert_eq!(c.numerics.sampling, Sampling::Log { n: 200, t_first: 1e-3 });
        assert!(c.physical.is_none());
        assert!(c.to_string().contains("beta"));
    }

    #[test]
    fn minimal_spheres_uses_defaults() {
        let c = parse_case(SPHERES).unwrap();
        assert_eq!(c.groups, Dimensionless::default());
        assert_eq!(c.numerics, Numerics::default());
        assert_eq!(c.plot, PlotSpec::default());
    }

    #[test]
    fn inf_as_string_or_float() {
        let c = parse_case(&format!("{SPHERES}[fluid]\nN = \"inf\"\nGamma = inf\nDe = 2\n")).unwrap();
        assert!(c.groups.n.is_infinite() && c.groups.gamma.is_infinite());
        assert_eq!(c.groups.de, 2.0);
        let c = parse_case(&format!("{SPHERES}[fluid]\nN = 3.5\nGamma = \"+Inf\"\n")).unwrap();
        assert_eq!(c.groups.n, 3.5);
        let e = err(&format!("{SPHERES}[fluid]\nN = \"lots\"\n"));
        assert!(e.contains("line") && e.contains("inf"), "{e}");
    }

    #[test]
    fn bad_beta_names_field_and_value() {
        let e = err(&format!("{SPHERES}[fluid]\nbeta = 1.5\n"));
        assert!(
            e.contains("fluid.beta") && e.contains("1.5") && e.contains("0 <= beta < 1"),
            "{e}"
        );
        let e = err(&format!("{SPHERES}[fluid]\nDe = inf\n"));
        assert!(e.contains("fluid.De") && e.contains("inf"), "{e}");
        let e = err(&format!("{SPHERES}[fluid]\nDe = nan\n"));
        assert!(e.contains("fluid.De") && e.contains("NaN"), "{e}");
    }

    #[test]
    fn unknown_keys_and_syntax_errors_keep_position() {
        let e = err(&format!("{SPHERES}[fluid]\nbta = 0.5\n"));
        assert!(e.contains("bta") && e.contains("line 6"), "{e}");
        let e = err("model = \"spheres\"\ncolour = 3\n");
        assert!(e.contains("colour") && e.contains("line 2"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles\n");
        assert!(e.contains("line 2"), "{e}");
        let e = err("model = \"sphere\"\n");
        assert!(e.contains("sphere") && e.contains("spheres"), "{e}");
        let e = err(&format!("{SPHERES}[numerics]\ncells = -3\n"));
        assert!(e.contains("cells") || e.contains("line 6"), "{e}");
        let e = err(&format!(
            "{SPHERES}[numerics]\nsampling = {{ kind = \"log\", m = 3 }}\n"
        ));
        assert!(e.contains('m') && e.contains("line 6"), "{e}");
        let e = err(&format!("{SPHERES}[numerics]\nsampling = {{ kind = \"cubic\" }}\n"));
        assert!(e.contains("cubic"), "{e}");
    }

    #[test]
    fn missing_and_conflicting() {
        assert!(err("title = \"x\"\n").contains("missing `model`"));
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = [1.0]\n");
        assert!(e.contains("bubbles.reservoir"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = [1.0]\nradii = [1.0]\nreservoir = 1\n");
        assert!(e.contains("bubbles.volumes") && e.contains("bubbles.radii"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles]\nreservoir = 1\n");
        assert!(e.contains("missing") && e.contains("bubbles.volumes"), "{e}");
        let e = err(&format!("{SPHERES}[fluid]\nDe = 1\n[physical]\nG = 1\n"));
        assert!(e.contains("`fluid`") && e.contains("`physical`"), "{e}");
        let e = err(&format!("{SPHERES}fluid_size = 3\n"));
        assert!(e.contains("bubbles.fluid_size") && e.contains("spheres"), "{e}");
    }

    #[test]
    fn bubble_values_checked() {
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = []\nreservoir = 1\n");
        assert!(e.contains("bubbles.volumes") && e.contains("non-empty"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = [1.0, -2]\nreservoir = 1\n");
        assert!(e.contains("bubbles.volumes[1]") && e.contains("-2"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = [1.0]\nreservoir = 0\n");
        assert!(e.contains("bubbles.reservoir") && e.contains("= 0"), "{e}");
        let e = err("model = \"spheres\"\n[bubbles]\nvolumes = [1.0, \"big\"]\nreservoir = 1\n");
        assert!(e.contains("big"), "{e}");
    }

    #[test]
    fn radii_become_volumes_and_areas() {
        let c = parse_case("model = \"spheres\"\n[bubbles]\nradii = [2.0]\nreservoir = 1\n").unwrap();
        let Case::Spheres(s) = c.case else { panic!() };
        assert_eq!(s.volumes, vec![8.0]);
        let c = parse_case("model = \"circles\"\n[bubbles]\nradii = [1.0, 0.5]\nfluid_areas = [2, 3]\n").unwrap();
        let Case::Circles(s) = c.case else { panic!() };
        assert!((s.areas[1] - PI / 4.0).abs() < 1e-15);
        assert_eq!(s.weights, vec![1.0, 1.0]);
        assert_eq!(s.fluid_areas, vec![2.0, 3.0]);
    }

    #[test]
    fn circles_lengths_must_match() {
        let e = err("model = \"circles\"\n[bubbles]\nareas = [1.0, 0.5]\nfluid_areas = [2]\n");
        assert!(e.contains("bubbles.fluid_areas") && e.contains("bubbles.areas"), "{e}");
        let e = err("model = \"circles\"\n[bubbles]\nareas = [1.0]\nfluid_areas = [2]\nweights = [1, 2]\n");
        assert!(e.contains("bubbles.weights"), "{e}");
        let e = err("model = \"circles\"\n[bubbles]\nareas = [1.0]\n");
        assert!(e.contains("bubbles.fluid_areas"), "{e}");
        let e = err("model = \"circles\"\n[bubbles]\nareas = [1.0]\nfluid_areas = [2]\nspacing = 3\n");
        assert!(e.contains("bubbles.spacing") && e.contains("lattice"), "{e}");
    }

    #[test]
    fn circles_lattice() {
        let c = parse_case("model = \"circles\"\n[bubbles]\nlattice = \"1L2S\"\n").unwrap();
        let cell = HexCell::paper(Configuration::OneLargeTwoSmall, 3.0);
        assert_eq!(c.cell, Some(cell));
        let Case::Circles(s) = &c.case else { panic!() };
        assert_eq!(s.weights, DOMAIN_WEIGHTS.to_vec());
        assert_eq!(s.fluid_areas, cell.partition_by_area().to_vec());
        assert_eq!(s.areas, cell.bubble_areas().to_vec());
        let c = parse_case(
            "model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = 4\npartition = \"circumference\"\n",
        )
        .unwrap();
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 4.0);
        let Case::Circles(s) = &c.case else { panic!() };
        assert_eq!(s.fluid_areas, cell.partition_by_circumference().to_vec());
        let e = err("model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = 1.2\n");
        assert!(e.contains("bubbles.spacing") && e.contains("1.2"), "{e}");
        let e = err("model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nradii = [1]\n");
        assert!(e.contains("bubbles.lattice") && e.contains("bubbles.radii"), "{e}");
        let e = err("model = \"circles\"\n[bubbles]\nlattice = \"3L\"\n");
        assert!(e.contains("3L") && e.contains("2L1S"), "{e}");
    }

    #[test]
    fn shell_case() {
        let c = parse_case("model = \"shell\"\n[bubbles]\nfluid_size = 8\n[fluid]\nN = 2\n").unwrap();
        let Case::Shell(s) = &c.case else { panic!() };
        assert_eq!((s.dimension, s.radius, s.fluid_size), (Dimension::Sphere, 1.0, 8.0));
        let c = parse_case(
            "model = \"shell\"\n[bubbles]\nfluid_size = 8\ngeometry = \"circle\"\nradius = 0.5\n[fluid]\nN = 2\n",
        )
        .unwrap();
        let Case::Shell(s) = &c.case else { panic!() };
        assert_eq!((s.dimension, s.radius), (Dimension::Circle, 0.5));
        assert!(err("model = \"shell\"\n").contains("bubbles.fluid_size"));
        let e = err("model = \"shell\"\n[bubbles]\nfluid_size = 8\nradius = -1\n");
        assert!(err("model = \"shell\"\n[bubbles]\nfluid_size = 8\n").contains("fluid.N"));
        assert!(e.contains("bubbles.radius") && e.contains("-1"), "{e}");
    }

    #[test]
    fn physical_is_converted() {
        let c = parse_case(&format!("{SPHERES}[physical]\nG = 1e5\nD = 10e-12\n")).unwrap();
        let p = c.physical.expect("physical");
        assert_eq!(p.input.g, 1e5);
        assert_eq!(p.scales, p.input.scales());
        assert!((c.groups.beta - 0.5).abs() < 1e-15 && (c.groups.de - 4.5).abs() < 1e-12);
        let Case::Spheres(s) = &c.case else { panic!() };
        assert_eq!(s.fluid, c.groups);
        let text = c.to_string();
        assert!(text.contains("physical") && text.contains("scales"), "{text}");
        let e = err(&format!("{SPHERES}[physical]\npg0 = 1e4\n"));
        assert!(e.contains("physical.pg0") && e.contains("10000"), "{e}");
    }

    #[test]
    fn numerics_checked() {
        let c = parse_case(&format!(
            "{SPHERES}[numerics]\ncells = 128\nsampling = {{ kind = \"linear\" }}\n"
        ))
        .unwrap();
        assert_eq!(c.numerics.cells, 128);
        assert_eq!(c.numerics.sampling, Sampling::Linear { n: 100 });
        let e = err(&format!(
            "{SPHERES}[numerics]\nsampling = {{ kind = \"log\", n = 1000000000000 }}\n"
        ));
        assert!(e.contains("numerics.sampling.n"), "{e}");
        let e = err(&format!("{SPHERES}[numerics]\ncells = 2\n"));
        assert!(e.contains("numerics.cells") && e.contains('2'), "{e}");
        let e = err(&format!(
            "{SPHERES}[numerics]\nt_end = 5\nsampling = {{ kind = \"log\", t_first = 10 }}\n"
        ));
        assert!(e.contains("numerics.sampling.t_first"), "{e}");
        let e = err(&format!(
            "{SPHERES}[numerics]\nsampling = {{ kind = \"times\", times = [1, 3, 2] }}\n"
        ));
        assert!(e.contains("numerics.sampling.times[2]"), "{e}");
    }

    #[test]
    fn plot_table() {
        let c = parse_case(&format!("{SPHERES}[plot]\nlogy = true\ntitle = \"T\"\n")).unwrap();
        assert_eq!(c.plot.logy, Some(true));
        assert!(err(&format!("{SPHERES}[plot]\nlogz = true\n")).contains("logz"));
        assert!(parse_case(&format!("{SPHERES}[plot]\nx = \"t\"\ny = \"pg_1\"\n")).is_ok());
        assert!(err(&format!("{SPHERES}[plot]\nx = \"fluid.beta\"\n")).contains("plot.x"));
        assert!(err(&format!("{SPHERES}[plot]\nseries = \"fluid.beta\"\n")).contains("plot.series"));
    }

    #[test]
    fn sweep_is_not_a_single_case() {
        assert!(matches!(
            parse_case(&format!("[sweep]\n\"fluid.beta\" = [0.1]\n{SPHERES}")),
            Err(CaseError::HasSweep)
        ));
    }

    #[test]
    fn never_panics_on_odd_input() {
        for text in [
            "",
            "model = 3",
            "model = \"spheres\"\nbubbles = 3",
            "model = \"spheres\"\n[bubbles]\nvolumes = 1\nreservoir = 1",
            "model = \"spheres\"\n[bubbles]\nvolumes = [[1]]\nreservoir = 1",
            "model = \"spheres\"\n[numerics]\nsampling = 3",
            "model = \"spheres\"\n[numerics]\nsampling = {}",
            "model = \"spheres\"\n[numerics]\ncells = 1e3",
            "model = \"spheres\"\n[bubbles]\nvolumes = [1e400]\nreservoir = 1",
            "model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = inf",
            "model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = -inf",
            "model = \"circles\"\n[bubbles]\nlattice = \"2L1S\"\nspacing = nan",
            "\u{0}",
        ] {
            assert!(parse_case(text).is_err(), "{text:?}");
        }
    }
}
