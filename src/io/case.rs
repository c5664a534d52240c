//! The TOML case file: one run of one model.
//!
//! The format — every table and key, with units, ranges and defaults — is described
//! in `docs/cases.md`, which is generated from the doc comments of the raw types
//! below (`foamgrowth schema --markdown`, [`crate::io::schema`]); the prose around
//! its tables is `src/io/case_format.md`.
//!
//! Reading goes in two steps. The document is first deserialized into the raw
//! types (`RawCase` and its tables: every key optional, numbers as `Num` so that
//! `"inf"` is accepted, unknown keys refused), which catches syntax, types and typos
//! with toml's line and column. `build` then turns the raw form into a validated
//! [`CaseFile`]: defaults filled in, radii converted to sizes, `[physical]` converted
//! to the groups of `[fluid]`, and every value checked, an error naming the dotted
//! field (`bubbles.reservoir`), the value and what would be allowed. Parsing never
//! panics.
//!
//! [`parse_case`] reads a file without `[sweep]`; files with one are read by
//! [`crate::io::parse_input`] (or [`crate::io::sweep::parse_sweep`]).

use crate::case::Case;
use crate::hex::case::MAX_FOAM_BUBBLES;
use crate::hex::run::{CellChoice, HexCase, HexMesh};
use crate::io::output::format_f64;
use crate::model::numerics::{Numerics, Sampling};
use crate::physics::constitutive::{Mode, Model, PhysicalSpectrum, Rheology};
use crate::physics::geometry::{Configuration, DOMAIN_WEIGHTS, HexCell};
use crate::physics::packing::{Packing, PackingSpec, SizeDistribution};
use crate::physics::params::{Dimensionless, ParamError, Physical, Scales, require};
use crate::radial::{CirclesCase, Dimension, ShellCase, SpheresCase};
use schemars::JsonSchema;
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
    /// The polymer: constitutive model and modes (the paper's one Oldroyd-B mode by default).
    pub rheology: Rheology,
    /// How the bubbles of a `foam` case were made (`None` for the other models).
    pub foam: Option<FoamOrigin>,
}

/// How the bubbles of a `foam` case were made: given, packed from a seed, or a patch of the
/// paper's lattice. `foamgrowth check` prints it and `summary.json` records it (`input.foam`),
/// so a packed foam can be made again from its record.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "way", rename_all = "snake_case")]
pub enum FoamOrigin {
    /// `lattice` vectors, `centres` and `radii` as given.
    Explicit,
    /// Random sequential addition ([`crate::physics::packing::PackingSpec::pack`]).
    Packed {
        /// Number of bubbles.
        count: usize,
        /// The size distribution as given (`lognormal, mean = 1, cv = 0.3`).
        sizes: String,
        /// The sizes file as given, for `sizes = "file"`.
        #[serde(skip_serializing_if = "Option::is_none")]
        file: Option<String>,
        /// Gas fraction asked for.
        gas_fraction: f64,
        /// Thinnest film allowed.
        min_film: f64,
        /// Angle between the lattice vectors, degrees.
        angle: f64,
        /// Aspect |L2|/|L1|.
        aspect: f64,
        /// Seed of the random stream.
        seed: u64,
        /// Trial centres per bubble.
        attempts: usize,
    },
    /// A patch of the paper's bidisperse hex lattice ([`crate::physics::packing::Packing::hex_lattice`]).
    Lattice {
        /// `2L1S` or `1L2S`.
        configuration: Configuration,
        /// Lattice spacing d.
        spacing: f64,
        /// Copies of the primitive cell along its two vectors.
        copies: [usize; 2],
    },
}

impl fmt::Display for FoamOrigin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FoamOrigin::Explicit => write!(f, "explicit (lattice, centres and radii as given)"),
            FoamOrigin::Packed {
                count,
                sizes,
                file,
                gas_fraction,
                min_film,
                angle,
                aspect,
                seed,
                attempts,
            } => {
                write!(f, "random sequential addition of {count} bubbles, sizes {sizes}")?;
                if let Some(file) = file {
                    write!(f, " (file \"{}\")", shorten(file, 80))?;
                }
                write!(
                    f,
                    ", gas fraction {gas_fraction}, min_film {min_film}, angle {angle} deg, aspect {aspect}, seed \
                     {seed}, attempts {attempts}"
                )
            }
            FoamOrigin::Lattice {
                configuration,
                spacing,
                copies,
            } => {
                let name = match configuration {
                    Configuration::TwoLargeOneSmall => "2L1S",
                    Configuration::OneLargeTwoSmall => "1L2S",
                };
                write!(
                    f,
                    "patch of the paper's {name} hex lattice, spacing d = {spacing}, copies [{}, {}] of its primitive cell",
                    copies[0], copies[1]
                )
            }
        }
    }
}

/// The fluid of a case alone, as `foamgrowth rheometry` reads it: the rheology and, for
/// `[physical]` input, the scales that make it dimensionless.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidInput {
    /// Constitutive model and modes, dimensionless.
    pub rheology: Rheology,
    /// The reference scales, when the fluid was given in SI units.
    pub reference: Option<ReferenceScales>,
}

/// The scales of a physical fluid: multiply dimensionless rheology by these.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceScales {
    /// Reference time τ_ref (s): the time unit, and the τ of De.
    pub time: f64,
    /// Zero-shear viscosity η₀ = μ + Σ G_i τ_i (Pa s).
    pub viscosity: f64,
}

impl ReferenceScales {
    /// Stress unit η₀/τ_ref (Pa).
    pub fn stress(&self) -> f64 {
        self.viscosity / self.time
    }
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
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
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
    /// A file named in the case that cannot be used (a spectrum file `fluid.spectrum`,
    /// `physical.spectrum`, or the sizes file `bubbles.file`): the key, the file as given
    /// and as found, the line (from 1) and what is wrong.
    #[error("`{field}` = \"{given}\" (`{}`){}: {why}", path.display(), line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Spectrum {
        /// Dotted name of the key.
        field: String,
        /// The path as written in the case.
        given: String,
        /// The path as resolved (against the case file's directory).
        path: PathBuf,
        /// The line of the file, when the error is on one.
        line: Option<usize>,
        /// What is wrong, and what is allowed.
        why: String,
    },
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

/// Read, parse and validate a case file without `[sweep]`; relative paths in it (a
/// spectrum file) are the case file's directory's.
pub fn load_case(path: impl AsRef<Path>) -> Result<CaseFile, CaseError> {
    let path = path.as_ref();
    let mut raw = parse_raw(&read_text(path)?)?;
    if raw.sweep.is_some() {
        return Err(CaseError::HasSweep);
    }
    raw.base_dir = Some(case_dir(path));
    build_single(raw)
}

/// The directory of the case file `path` (absolute when it can be made so), against which
/// the paths in it are resolved.
pub fn case_dir(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new(""));
    std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf())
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

impl JsonSchema for Num {
    fn inline_schema() -> bool {
        true
    }
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Number".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "anyOf": [
                { "type": "number" },
                { "type": "string", "pattern": "^\\s*[+-]?[Ii][Nn][Ff]([Ii][Nn][Ii][Tt][Yy])?\\s*$" }
            ]
        })
    }
}

/// The schema of `[sweep]` (read as a TOML table, expanded by `io::sweep`).
pub(crate) struct SweepSchema;

impl JsonSchema for SweepSchema {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Sweep".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "object",
            "description": "Each key is a dotted path into the case file (`fluid.beta`, `bubbles.volumes[1]`; quoted when it holds `[`, `]` or `,`), or several paths joined by commas, zipped. Each value is an array of values (of tuples, for zipped paths), or a range `{ from, to, n, spacing = \"linear\" | \"log\" }`. Several keys give the Cartesian product, the first varying slowest.",
            "additionalProperties": {
                "anyOf": [
                    { "type": "array", "minItems": 1 },
                    {
                        "type": "object",
                        "properties": {
                            "from": { "type": "number" },
                            "to": { "type": "number" },
                            "n": { "type": "integer", "minimum": 1 },
                            "spacing": { "enum": ["linear", "log"] }
                        },
                        "required": ["from", "to", "n"],
                        "additionalProperties": false
                    },
                    { "type": "object", "description": "an unquoted dotted key: nested tables of the same form" }
                ]
            }
        })
    }
}

/// Which model a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ModelKind {
    Spheres,
    Circles,
    Shell,
    Hex,
    Foam,
}

impl ModelKind {
    fn name(self) -> &'static str {
        match self {
            ModelKind::Spheres => "spheres",
            ModelKind::Circles => "circles",
            ModelKind::Shell => "shell",
            ModelKind::Hex => "hex",
            ModelKind::Foam => "foam",
        }
    }

    /// True for the 2-D models (`hex` and `foam`), whose `[numerics]` keys are the hex ones.
    fn is_2d(self) -> bool {
        matches!(self, ModelKind::Hex | ModelKind::Foam)
    }
}

/// A foamgrowth case file: one run of one model, or with `[sweep]` many.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "a case file (a TOML table)")]
#[schemars(title = "foamgrowth case file")]
pub(crate) struct RawCase {
    /// The model: `spheres` (N spherical bubbles in unbounded fluid sharing one gas
    /// reservoir), `circles` (N circular bubbles in annuli of fluid), `shell` (one bubble in a
    /// finite shell with gas diffusion), `hex` (the 2-D hexagonal array) or `foam` (the 2-D
    /// model in a doubly periodic cell of any bubbles: a disordered foam).
    model: Option<ModelKind>,
    /// Free text: the title of plots and reports.
    pub(crate) title: Option<String>,
    /// The fluid as dimensionless groups (Table 1 of the paper). Give `[fluid]` or
    /// `[physical]`, not both; without either the defaults of `[fluid]` apply.
    fluid: Option<RawFluid>,
    /// The fluid and process as physical parameters in SI units (Table 2), converted to
    /// the groups of `[fluid]`. With it, times may also be given in seconds and the
    /// outputs gain SI columns.
    physical: Option<RawPhysical>,
    /// The bubbles; which keys apply depends on `model`.
    bubbles: Option<RawBubbles>,
    /// Discretisation, tolerances, time span and sampling; every key is optional.
    numerics: Option<RawNumerics>,
    /// Several values of some keys: one run per combination (see the section on sweeps).
    #[schemars(with = "Option<SweepSchema>")]
    pub(crate) sweep: Option<toml::Table>,
    /// What the plot of the run (or of the sweep) shows.
    pub(crate) plot: Option<PlotSpec>,
    /// The directory against which relative paths in the case (`fluid.spectrum`) are
    /// resolved: the case file's, or none (the working directory) for a case given as text.
    #[serde(skip)]
    #[schemars(skip)]
    pub(crate) base_dir: Option<PathBuf>,
}

/// The dimensionless groups of Table 1.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "the [fluid] table")]
struct RawFluid {
    /// Deborah number De = (p_g0 − p_a)τ/(μ + Gτ): a finite number > 0. Default 9.
    #[serde(rename = "De")]
    de: Option<Num>,
    /// Polymer fraction of the zero-shear viscosity, β = Gτ/(μ + Gτ): 0 ≤ β < 1 (0 is
    /// Newtonian). Default 0.
    beta: Option<Num>,
    /// Dimensionless diffusivity N = 𝒟τ/R0²: a number > 0, or `"inf"` for instantaneous
    /// diffusion. Default inf. The `shell` model needs a finite N.
    #[serde(rename = "N")]
    n: Option<Num>,
    /// Capillary number Γ = R0(μ + Gτ)/(Sτ): a number > 0, or `"inf"` for no surface
    /// tension. Default inf.
    #[serde(rename = "Gamma")]
    gamma: Option<Num>,
    /// Dimensionless solubility Φ = RTH: a finite number ≥ 0. Default 0.32.
    #[serde(rename = "Phi")]
    phi: Option<Num>,
    /// Ambient over initial gas pressure, p_a/p_g0: 0 < p_a/p_g0 < 1. Default 0.1.
    pa_over_pg0: Option<Num>,
    /// Constitutive model of every polymer mode (docs/rheology.md): `oldroyd_b` (the
    /// paper's, default), `giesekus` (needs `alpha`), `ptt_linear`, `ptt_exponential` (need
    /// `epsilon`), `fene_p`, `fene_cr` (need `L2`). Every model (`spheres`, `circles`,
    /// `shell`, `hex`) and `foamgrowth rheometry` runs every model and spectrum.
    model: Option<ConstitutiveKind>,
    /// Giesekus mobility α: 0 ≤ α ≤ 1 (0 is Oldroyd-B). Only with `model = "giesekus"`.
    alpha: Option<Num>,
    /// PTT extensibility parameter ε: finite, ≥ 0 (0 is Oldroyd-B). Only with
    /// `model = "ptt_linear"` or `"ptt_exponential"`.
    epsilon: Option<Num>,
    /// FENE extensibility L², the largest trace of A: > 3, or `"inf"` (Oldroyd-B). Only
    /// with `model = "fene_p"` or `"fene_cr"`.
    #[serde(rename = "L2")]
    l2: Option<Num>,
    /// A file of relaxation modes, instead of `beta` and `modes`: CSV with the header line
    /// `beta,ratio` and one mode per line (β_i, λ_i/τ, as in `modes`); empty lines and
    /// lines starting with `#` are skipped. The path is relative to the directory of the
    /// case file (to the working directory for a case given as text).
    spectrum: Option<String>,
    /// Relaxation modes, instead of `beta`: `[{ beta = 0.3, ratio = 1 }, …]`, each with its
    /// fraction β_i = G_i λ_i/η₀ of the zero-shear viscosity (0 < β_i < 1, Σβ_i < 1, the
    /// rest is the solvent) and its relaxation time over the reference time τ of `De`
    /// (`ratio` = λ_i/τ, finite, > 0).
    modes: Option<Vec<RawMode>>,
}

/// One relaxation mode, dimensionless.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "a mode { beta, ratio }")]
struct RawMode {
    /// Fraction of the zero-shear viscosity β_i = G_i λ_i/η₀: 0 < β_i < 1.
    beta: Num,
    /// Relaxation time over the reference time, λ_i/τ: finite, > 0.
    ratio: Num,
}

/// One relaxation mode, SI units.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "a mode { G, tau }")]
struct RawPhysicalMode {
    /// Modulus G_i, Pa: finite, > 0.
    #[serde(rename = "G")]
    g: Num,
    /// Relaxation time τ_i, s: finite, > 0.
    tau: Num,
}

/// The constitutive models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
enum ConstitutiveKind {
    OldroydB,
    Giesekus,
    PttLinear,
    PttExponential,
    FeneP,
    FeneCr,
}

/// The physical parameters of Table 2, SI units.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "the [physical] table")]
struct RawPhysical {
    /// Elastic modulus G, Pa: finite, ≥ 0 (0 is Newtonian). Default 0.
    #[serde(rename = "G")]
    g: Option<Num>,
    /// Polymer relaxation time τ, s: finite, > 0; the unit of time of the model. Default 1.
    tau: Option<Num>,
    /// Solvent viscosity μ, Pa s: finite, > 0. Default 1e5.
    mu: Option<Num>,
    /// Gas diffusivity 𝒟, m²/s: > 0, or `"inf"`. Default inf.
    #[serde(rename = "D")]
    d: Option<Num>,
    /// Initial radius of the largest bubble R0, m: finite, > 0; the unit of length of the
    /// model. Default 1e-6.
    #[serde(rename = "R0")]
    r0: Option<Num>,
    /// Surface tension S, N/m: finite, ≥ 0 (0: no surface tension). Default 0.
    #[serde(rename = "S")]
    s: Option<Num>,
    /// Ambient pressure p_a, Pa: finite, > 0. Default 1e5.
    pa: Option<Num>,
    /// Initial gas pressure p_g0, Pa: finite, above `pa`. Default 1e6.
    pg0: Option<Num>,
    /// Henry's law constant H, mol/(N m): finite, ≥ 0. Default 10.5e-5.
    #[serde(rename = "H")]
    h: Option<Num>,
    /// Temperature T, K: finite, > 0. Default 370.
    #[serde(rename = "T")]
    t: Option<Num>,
    /// Gas constant R, J/(mol K): finite, > 0. Default 8.3 (the paper's value).
    #[serde(rename = "R")]
    r: Option<Num>,
    /// Constitutive model, as `fluid.model`. Default `oldroyd_b`.
    model: Option<ConstitutiveKind>,
    /// Giesekus mobility α, as `fluid.alpha`.
    alpha: Option<Num>,
    /// PTT ε, as `fluid.epsilon`.
    epsilon: Option<Num>,
    /// FENE L², as `fluid.L2`.
    #[serde(rename = "L2")]
    l2: Option<Num>,
    /// Relaxation modes in SI units, instead of `G`: `[{ G = 1e4, tau = 0.5 }, …]` (Pa, s).
    /// With them `tau` is the reference time (the unit of time, and the τ of De); without
    /// `tau` it is the viscosity-weighted mean relaxation time Σ G_i τ_i² / Σ G_i τ_i
    /// (`foamgrowth check` prints it). `mu` stays the solvent viscosity.
    modes: Option<Vec<RawPhysicalMode>>,
    /// A file of relaxation modes in SI units, instead of `G` and `modes`: CSV with the
    /// header line `G,tau` and one mode per line (Pa, s); empty lines and lines starting
    /// with `#` are skipped. The path is relative to the directory of the case file (to the
    /// working directory for a case given as text).
    spectrum: Option<String>,
}

/// How the fluid of a lattice is split between the bubbles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
enum Partition {
    Area,
    Circumference,
}

/// The lattice configurations (the case-file form of [`Configuration`]).
#[derive(JsonSchema)]
#[allow(dead_code)]
enum LatticeSchema {
    #[serde(rename = "2L1S")]
    TwoLargeOneSmall,
    #[serde(rename = "1L2S")]
    OneLargeTwoSmall,
}

/// `bubbles.lattice`: a configuration of the paper's cell (`"2L1S"`, `"1L2S"`), or (foam
/// only) the two lattice vectors of a periodic cell, `[[L1x, L1y], [L2x, L2y]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RawLattice {
    Paper(Configuration),
    Vectors([[Num; 2]; 2]),
}

impl<'de> Deserialize<'de> for RawLattice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawLattice;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"2L1S\" or \"1L2S\" (foam: or two lattice vectors [[L1x, L1y], [L2x, L2y]])")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawLattice, E> {
                Configuration::deserialize(de::value::StrDeserializer::<E>::new(v)).map(RawLattice::Paper)
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<RawLattice, A::Error> {
                let mut vectors = vec![];
                while let Some(v) = seq.next_element::<[Num; 2]>()? {
                    if vectors.len() == 2 {
                        return Err(de::Error::invalid_length(3, &"two lattice vectors"));
                    }
                    vectors.push(v);
                }
                match vectors[..] {
                    [a, b] => Ok(RawLattice::Vectors([a, b])),
                    _ => Err(de::Error::invalid_length(vectors.len(), &"two lattice vectors")),
                }
            }
        }
        d.deserialize_any(V)
    }
}

impl JsonSchema for RawLattice {
    fn inline_schema() -> bool {
        true
    }
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Lattice".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let paper = generator.subschema_for::<LatticeSchema>();
        let number = generator.subschema_for::<Num>();
        schemars::json_schema!({
            "anyOf": [
                paper,
                {
                    "type": "array",
                    "minItems": 2,
                    "maxItems": 2,
                    "items": { "type": "array", "minItems": 2, "maxItems": 2, "items": number }
                }
            ]
        })
    }
}

/// The size distributions of a packed foam (`bubbles.sizes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
enum SizesKind {
    // (No doc comments on the variants: the schema lists them as plain values.)
    Monodisperse,
    Fractions,
    Lognormal,
    File,
}

/// The radial geometries (the case-file form of [`Dimension`]).
#[derive(JsonSchema)]
#[serde(rename_all = "snake_case")]
#[allow(dead_code)]
enum GeometrySchema {
    Sphere,
    Circle,
}

/// The bubbles. Lengths are in units of R0, the initial radius of the largest bubble;
/// volumes in units of 4π R0³/3 (a sphere of radius R has volume R³), areas in R0².
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "the [bubbles] table")]
struct RawBubbles {
    /// spheres: the initial volumes v_k = R_k³, finite and > 0. Give `volumes` or `radii`.
    volumes: Option<Vec<Num>>,
    /// spheres, circles: the initial radii (R0), finite and > 0, instead of `volumes` or
    /// `areas`. hex: `[r1, r2]`, the radii of the bidisperse cell of Fig. 1 (r1 the less
    /// frequent bubble), instead of `lattice`. foam: the radius of each bubble (with
    /// `centres`), or the radii of `sizes = "fractions"`.
    radii: Option<Vec<Num>>,
    /// spheres, required: the fluid volume X of the gas reservoir (volume unit), finite, > 0.
    reservoir: Option<Num>,
    /// spheres: polymer stress only within this fluid volume around each bubble (volume
    /// unit), finite, > 0. Default: all of the unbounded fluid.
    elastic_extent: Option<Num>,
    /// circles: the initial areas a_k = π R_k² (R0²), finite and > 0. Give `areas`,
    /// `radii` or `lattice`.
    areas: Option<Vec<Num>>,
    /// circles (without `lattice`), required: the fluid area of each bubble's annulus (R0²),
    /// one per bubble, finite and > 0.
    fluid_areas: Option<Vec<Num>>,
    /// circles (without `lattice`): the weight of each bubble in the gas balance, one per
    /// bubble, finite and > 0. Default all 1.
    weights: Option<Vec<Num>>,
    /// circles, hex, foam: the paper's hexagonal cell with radii 1 and 1/2: `"2L1S"` (bubble
    /// 2, twice as frequent, is the larger) or `"1L2S"` (bubble 1 is the larger). For circles
    /// it sets the radii, the fluid areas and the weights; for foam, a patch of `copies` of
    /// the lattice's primitive cell. foam: or the lattice vectors of the periodic cell,
    /// `[[L1x, L1y], [L2x, L2y]]` (R0), with `centres` and `radii`.
    lattice: Option<RawLattice>,
    /// circles (with `lattice`), hex, foam (with `lattice = "2L1S"` or `"1L2S"`): the
    /// lattice spacing d (R0), large enough that the bubbles do not touch. Default 3.
    spacing: Option<Num>,
    /// circles (with `lattice`): how the cell's fluid is split between the bubbles, by
    /// `"area"` (default) or by `"circumference"`.
    partition: Option<Partition>,
    /// shell: `"sphere"` (default) or `"circle"`.
    #[schemars(with = "Option<GeometrySchema>")]
    geometry: Option<Dimension>,
    /// shell: the initial radius (R0), finite, > 0; default 1. hex: the radius of the
    /// monodisperse cell of ref. [5], instead of `lattice` or `radii`. foam: the radius of
    /// every bubble of `sizes = "monodisperse"`.
    radius: Option<Num>,
    /// shell, required: the fluid volume (sphere, volume unit) or area (circle, R0²) of the
    /// shell, finite, > 0.
    fluid_size: Option<Num>,
    /// foam, with `lattice = [[L1x, L1y], [L2x, L2y]]` and `radii`: the bubble centres
    /// `[[x, y], …]` (R0), one per radius. The bubbles must be whole (diameter below the
    /// cell's smaller height) and must not touch each other or their own images.
    centres: Option<Vec<[Num; 2]>>,
    /// foam, packed by random sequential addition: the number of bubbles, 1 to 4096 (not
    /// with `sizes = "file"`, whose number is that of its radii).
    count: Option<usize>,
    /// foam: pack the bubbles by random sequential addition (docs/foam.md, "The initial
    /// foam"), their radii `"monodisperse"` (`radius`), `"fractions"` (`radii` in the
    /// number `fractions`), `"lognormal"` (`mean`, `cv`) or from a `"file"` (`file`).
    sizes: Option<SizesKind>,
    /// foam, `sizes = "fractions"`: the number fraction of each of `radii`, in [0, 1],
    /// summing to 1 (the counts are rounded by largest remainder to add up to `count`).
    fractions: Option<Vec<Num>>,
    /// foam, `sizes = "lognormal"`, required: the mean radius (R0), finite, > 0.
    mean: Option<Num>,
    /// foam, `sizes = "lognormal"`, required: the coefficient of variation of the radius
    /// (standard deviation over mean), in [0, 2].
    cv: Option<Num>,
    /// foam, `sizes = "file"`, required: a CSV file of radii (R0), one per line, or a
    /// column named `radius` under a header line; empty lines and lines starting with `#`
    /// are skipped. The path is relative to the directory of the case file (to the working
    /// directory for a case given as text).
    file: Option<String>,
    /// foam, packed, required: the gas (area) fraction of the cell, in (0, 0.9); it sets
    /// the size of the cell.
    gas_fraction: Option<Num>,
    /// foam, packed, required: the thinnest film (R0) left between two bubbles, and between
    /// a bubble and its own images, finite, ≥ 0.
    min_film: Option<Num>,
    /// foam, packed: the angle between the lattice vectors, degrees, in [60, 120]. Default 90.
    angle: Option<Num>,
    /// foam, packed: the aspect |L2|/|L1| of the cell, in [0.5, 2]. Default 1.
    aspect: Option<Num>,
    /// foam, packed: the seed of the random stream; the same case and seed give the same
    /// foam, bit for bit. Default 0.
    seed: Option<u64>,
    /// foam, packed: trial centres per bubble before the packing is refused, 1 to 1e8
    /// (and 1.5e8 overlap tests in all). Default 100000.
    attempts: Option<usize>,
    /// foam, with `lattice = "2L1S"` or `"1L2S"`: the copies `[n1, n2]` of the lattice's
    /// primitive cell (each 1 to 64) along its two vectors. Default `[1, 1]`.
    copies: Option<[usize; 2]>,
}

/// Discretisation and integration. Times are in units of τ.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "the [numerics] table")]
struct RawNumerics {
    /// 1-D models: Lagrangian cells across the fluid around each bubble, 4 to 100000.
    /// Default 64.
    cells: Option<usize>,
    /// Relative tolerance of the integrator, in (1e-14, 1). Default 1e-6; hex: the error
    /// tolerance of a time step, default 1e-3.
    rtol: Option<Num>,
    /// 1-D models: absolute tolerance, in (0, 1). Default 1e-9.
    atol: Option<Num>,
    /// Final time (τ), finite, > 0. Default 200; hex: 10.
    t_end: Option<Num>,
    /// The final time in seconds, instead of `t_end` (needs `[physical]`: converted with
    /// its τ, `t_end = t_end_s/τ`).
    t_end_s: Option<Num>,
    /// Step budget, ≥ 1: a run that uses it up stops with a diagnostic. Default 200000.
    max_steps: Option<usize>,
    /// spheres (unbounded fluid): the grid reaches this multiple of the largest size a
    /// bubble can reach, and the tail beyond is closed analytically; finite, ≥ 10.
    /// Default 1e4.
    far_field: Option<Num>,
    /// 1-D models: grid clustering at the bubble surface, in (0, 1]: the first cell is about
    /// `cluster` times a uniform one (1 is uniform in the logarithmic coordinate). Default 1.
    cluster: Option<Num>,
    /// When the time series is sampled. Default `{ kind = "log", n = 200, t_first = 1e-3 }`.
    sampling: Option<RawSampling>,
    /// Times in [0, t_end] at which the radial fields (1-D models: profiles.csv and
    /// profiles/*.vtu) or the 2-D fields (hex: fields/*.vtu) are written, besides the end.
    /// Default none.
    profile_times: Option<Vec<Num>>,
    /// The same times in seconds, instead of `profile_times` (needs `[physical]`).
    profile_times_s: Option<Vec<Num>>,
    /// hex: element size of the initial mesh (R0), finite, > 0. Default 0.08.
    h: Option<Num>,
    /// hex: elements across the thinnest film when remeshing, finite, > 0. Default 4.
    elements_across: Option<Num>,
    /// hex: first time step (τ), finite, > 0. Default 1e-3.
    dt_init: Option<Num>,
    /// hex: largest time step (τ), finite, > 0. Default 1 (one relaxation time).
    dt_max: Option<Num>,
    /// hex: smallest time step (τ) before the run is declared failed, finite, > 0, at most
    /// `dt_init`. Default 1e-9.
    dt_min: Option<Num>,
    memory_limit_mb: Option<Num>,
}

impl RawNumerics {
    /// Refuse the keys of the other family of models (1-D, or the 2-D `hex` and `foam`).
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
        let (wrong, why) = if model.is_2d() {
            (
                &one_d[..],
                format!("a key of the 1-D models, not of model = \"{}\"", model.name()),
            )
        } else {
            (&hex[..], "a key of model = \"hex\" and \"foam\" only".to_string())
        };
        match wrong.iter().find(|(_, given)| *given) {
            Some((k, _)) => Err(CaseError::NotApplicable {
                field: format!("numerics.{k}"),
                why,
            }),
            None => Ok(()),
        }
    }
}

/// When the time series is sampled: always at t = 0 and at `t_end`, and in between by one
/// of three rules.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields,
    expecting = "a sampling table such as { kind = \"log\", n = 200 }"
)]
enum RawSampling {
    /// `n` logarithmically spaced times from `t_first` to `t_end`.
    Log {
        /// Number of samples after t = 0, 1 to 1000000. Default 200.
        n: Option<usize>,
        /// First sample time after 0 (τ), in (0, t_end). Default 1e-3.
        t_first: Option<Num>,
        /// The first sample time in seconds, instead of `t_first` (needs `[physical]`).
        t_first_s: Option<Num>,
    },
    /// `n` + 1 equally spaced times from 0 to `t_end`.
    Linear {
        /// Number of intervals, 1 to 1000000. Default 100.
        n: Option<usize>,
    },
    /// Exactly the given times.
    Times {
        /// The sample times (τ), ascending, in [0, t_end]. Give `times` or `times_s`.
        times: Option<Vec<Num>>,
        /// The sample times in seconds, instead of `times` (needs `[physical]`).
        times_s: Option<Vec<Num>>,
    },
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
    fn given(&self) -> [(&'static str, bool); 27] {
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
            ("centres", self.centres.is_some()),
            ("count", self.count.is_some()),
            ("sizes", self.sizes.is_some()),
            ("fractions", self.fractions.is_some()),
            ("mean", self.mean.is_some()),
            ("cv", self.cv.is_some()),
            ("file", self.file.is_some()),
            ("gas_fraction", self.gas_fraction.is_some()),
            ("min_film", self.min_film.is_some()),
            ("angle", self.angle.is_some()),
            ("aspect", self.aspect.is_some()),
            ("seed", self.seed.is_some()),
            ("attempts", self.attempts.is_some()),
            ("copies", self.copies.is_some()),
        ]
    }

    /// The paper's configuration of `bubbles.lattice`, refusing lattice vectors (a key of
    /// `model = "foam"` only) for `model`.
    fn configuration(&self, model: ModelKind) -> Result<Option<Configuration>, CaseError> {
        match self.lattice {
            None => Ok(None),
            Some(RawLattice::Paper(c)) => Ok(Some(c)),
            Some(RawLattice::Vectors(_)) => Err(CaseError::NotApplicable {
                field: "bubbles.lattice".into(),
                why: format!(
                    "lattice vectors [[L1x, L1y], [L2x, L2y]] are a key of model = \"foam\"; for model = \"{}\" \
                     give \"2L1S\" or \"1L2S\"",
                    model.name()
                ),
            }),
        }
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

/// A time given in units of τ under `key` or in seconds under `key_s`: at most one of
/// them, the second only with `[physical]`, whose τ converts it (`t = t_s/τ`).
fn time_in_tau<T: Clone>(
    key: &str,
    in_tau: &Option<T>,
    in_seconds: &Option<T>,
    tau: Option<f64>,
    convert: impl Fn(&T, f64) -> T,
) -> Result<Option<T>, CaseError> {
    match (in_tau, in_seconds) {
        (Some(_), Some(_)) => Err(CaseError::Conflict {
            first: key.into(),
            second: format!("{key}_s"),
            why: "give the time in units of tau or in seconds, not both".into(),
        }),
        (Some(v), None) => Ok(Some(v.clone())),
        (None, Some(v)) => match tau {
            Some(tau) => Ok(Some(convert(v, tau))),
            None => Err(CaseError::NotApplicable {
                field: format!("{key}_s"),
                why: format!(
                    "times in seconds need [physical], whose tau converts them; without it give `{key}` in units of tau"
                ),
            }),
        },
        (None, None) => Ok(None),
    }
}

fn seconds(v: &Num, tau: f64) -> Num {
    Num(v.0 / tau)
}

/// An error about a time that was given in seconds, renamed to the key that was given
/// (`numerics.t_end` → `numerics.t_end_s`) with its value in seconds.
fn in_seconds(e: CaseError, given: &[&str], tau: Option<f64>) -> CaseError {
    match (e, tau) {
        (CaseError::Param(mut p), Some(tau)) => {
            let (base, index) = p.field.split_at(p.field.find('[').unwrap_or(p.field.len()));
            if given.contains(&base) {
                let field = format!("{base}_s{index}");
                if let Ok(v) = p.value.parse::<f64>() {
                    p.value = format!("{} s", format_f64(v * tau));
                }
                p.field = field;
            }
            CaseError::Param(p)
        }
        (e, _) => e,
    }
}

/// The numerics of `[numerics]`; `tau` (seconds) when the case gave `[physical]`.
fn numerics(n: &RawNumerics, tau: Option<f64>) -> Result<Numerics, CaseError> {
    let mut given = vec![];
    for (key, is) in [
        ("numerics.t_end", n.t_end_s.is_some()),
        ("numerics.profile_times", n.profile_times_s.is_some()),
        (
            "numerics.sampling.t_first",
            matches!(n.sampling, Some(RawSampling::Log { t_first_s: Some(_), .. })),
        ),
        (
            "numerics.sampling.times",
            matches!(n.sampling, Some(RawSampling::Times { times_s: Some(_), .. })),
        ),
    ] {
        if is {
            given.push(key);
        }
    }
    numerics_in_tau(n, tau).map_err(|e| in_seconds(e, &given, tau))
}

fn numerics_in_tau(n: &RawNumerics, tau: Option<f64>) -> Result<Numerics, CaseError> {
    let d = Numerics::default();
    let sampling = match &n.sampling {
        None => d.sampling.clone(),
        Some(RawSampling::Log { n, t_first, t_first_s }) => Sampling::Log {
            n: n.unwrap_or(200),
            t_first: or(
                time_in_tau("numerics.sampling.t_first", t_first, t_first_s, tau, seconds)?,
                1e-3,
            ),
        },
        Some(RawSampling::Linear { n }) => Sampling::Linear { n: n.unwrap_or(100) },
        Some(RawSampling::Times { times, times_s }) => {
            let times = time_in_tau("numerics.sampling.times", times, times_s, tau, |v: &Vec<Num>, tau| {
                v.iter().map(|t| seconds(t, tau)).collect()
            })?
            .ok_or_else(|| CaseError::Missing {
                field: "numerics.sampling.times".into(),
                allowed: "the sample times of kind = \"times\" (or times_s, in seconds, with [physical])".into(),
            })?;
            Sampling::Times {
                times: times.iter().map(|t| t.0).collect(),
            }
        }
    };
    let t_end = time_in_tau("numerics.t_end", &n.t_end, &n.t_end_s, tau, seconds)?;
    let profile_times = time_in_tau(
        "numerics.profile_times",
        &n.profile_times,
        &n.profile_times_s,
        tau,
        |v: &Vec<Num>, tau| v.iter().map(|t| seconds(t, tau)).collect(),
    )?;
    let out = Numerics {
        cells: n.cells.unwrap_or(d.cells),
        rtol: or(n.rtol, d.rtol),
        atol: or(n.atol, d.atol),
        t_end: or(t_end, d.t_end),
        sampling,
        max_steps: n.max_steps.unwrap_or(d.max_steps),
        far_field: or(n.far_field, d.far_field),
        cluster: or(n.cluster, d.cluster),
        profile_times: profile_times.map_or(d.profile_times, |v| v.iter().map(|t| t.0).collect()),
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
        allowed: "one of \"spheres\", \"circles\", \"shell\", \"hex\", \"foam\"".into(),
    })?;
    let (groups, physical, fluid) = fluid_input(&raw)?;
    let rheology = fluid.rheology;
    let empty = RawBubbles::default();
    let b = raw.bubbles.as_ref().unwrap_or(&empty);
    let mut foam_origin = None;
    let (case, cell) = match model {
        ModelKind::Spheres => (Case::Spheres(spheres(b, groups)?), None),
        ModelKind::Circles => {
            let (c, cell) = circles(b, groups)?;
            (Case::Circles(c), cell)
        }
        ModelKind::Shell => (Case::Shell(shell(b, groups)?), None),
        ModelKind::Hex => (Case::Hex(hex(b, groups, raw.numerics.as_ref(), &rheology)?), None),
        ModelKind::Foam => {
            let (packing, origin) = foam(b, raw.base_dir.as_deref())?;
            foam_origin = Some(origin);
            let cell = CellChoice::Periodic { foam: packing };
            (
                Case::Hex(hex_case(cell, groups, raw.numerics.as_ref(), &rheology)?),
                None,
            )
        }
    };
    let mut case = case;
    match &mut case {
        Case::Spheres(c) => c.rheology = rheology.clone(),
        Case::Circles(c) => c.rheology = rheology.clone(),
        Case::Shell(c) => c.rheology = rheology.clone(),
        Case::Hex(_) => {}
    }
    let default_numerics = RawNumerics::default();
    let raw_numerics = raw.numerics.as_ref().unwrap_or(&default_numerics);
    raw_numerics.check_keys(model)?;
    let tau = physical.as_ref().map(|p| p.scales.time);
    let mut numerics = numerics(raw_numerics, tau)?;
    if model.is_2d() {
        if raw_numerics.rtol.is_none() {
            numerics.rtol = 1e-3;
        }
        if raw_numerics.t_end.is_none() && raw_numerics.t_end_s.is_none() {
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
        rheology,
        foam: foam_origin,
    })
}

/// Read only the fluid of a case file (`[fluid]` or `[physical]`; the rest of the file must
/// parse but is not validated): what `foamgrowth rheometry` needs.
pub fn parse_fluid(text: &str) -> Result<FluidInput, CaseError> {
    let raw = parse_raw(text)?;
    Ok(fluid_input(&raw)?.2)
}

/// [`parse_fluid`] of a file (a spectrum file relative to its directory).
pub fn load_fluid(path: impl AsRef<Path>) -> Result<FluidInput, CaseError> {
    let path = path.as_ref();
    let mut raw = parse_raw(&read_text(path)?)?;
    raw.base_dir = Some(case_dir(path));
    Ok(fluid_input(&raw)?.2)
}

/// The fluid of a raw case: the groups the models see, the physical input, the rheology.
fn fluid_input(raw: &RawCase) -> Result<(Dimensionless, Option<PhysicalInput>, FluidInput), CaseError> {
    match (&raw.fluid, &raw.physical) {
        (Some(_), Some(_)) => Err(CaseError::Conflict {
            first: "fluid".into(),
            second: "physical".into(),
            why: "give the fluid either as dimensionless groups [fluid] or as physical parameters [physical]".into(),
        }),
        (Some(f), None) => {
            let (g, rheology) = fluid_rheology(f, raw.base_dir.as_deref())?;
            Ok((
                g,
                None,
                FluidInput {
                    rheology,
                    reference: None,
                },
            ))
        }
        (None, Some(p)) => {
            let (p, rheology) = physical_rheology(p, raw.base_dir.as_deref())?;
            let g = p.to_dimensionless();
            g.validate("fluid").map_err(|mut e| {
                e.field = format!("{} (converted from [physical])", e.field);
                e
            })?;
            let reference = ReferenceScales {
                time: p.tau,
                viscosity: p.zero_shear_viscosity(),
            };
            Ok((
                g,
                Some(PhysicalInput {
                    input: p,
                    scales: p.scales(),
                }),
                FluidInput {
                    rheology,
                    reference: Some(reference),
                },
            ))
        }
        (None, None) => {
            let g = Dimensionless::default();
            g.validate("fluid")?;
            Ok((
                g,
                None,
                FluidInput {
                    rheology: Rheology::oldroyd_b(g.beta),
                    reference: None,
                },
            ))
        }
    }
}

/// The constitutive model of `prefix.model` and its parameter (`alpha`, `epsilon`, `L2`):
/// the parameter its model needs, no other.
fn constitutive_model(
    prefix: &str,
    kind: Option<ConstitutiveKind>,
    alpha: Option<Num>,
    epsilon: Option<Num>,
    l2: Option<Num>,
) -> Result<Model, CaseError> {
    use ConstitutiveKind as K;
    let kind = kind.unwrap_or(K::OldroydB);
    let name = |k: &str| format!("{prefix}.{k}");
    let params: [(&str, Option<Num>, &[K], &str); 3] = [
        ("alpha", alpha, &[K::Giesekus], "\"giesekus\""),
        (
            "epsilon",
            epsilon,
            &[K::PttLinear, K::PttExponential],
            "\"ptt_linear\" and \"ptt_exponential\"",
        ),
        ("L2", l2, &[K::FeneP, K::FeneCr], "\"fene_p\" and \"fene_cr\""),
    ];
    for (key, value, models, names) in params {
        if value.is_some() && !models.contains(&kind) {
            return Err(CaseError::NotApplicable {
                field: name(key),
                why: format!("it is the parameter of {prefix}.model = {names} only"),
            });
        }
    }
    let need = |key: &str, v: Option<Num>, allowed: &str| {
        v.map(|n| n.0).ok_or_else(|| CaseError::Missing {
            field: name(key),
            allowed: allowed.into(),
        })
    };
    let model = match kind {
        K::OldroydB => Model::OldroydB,
        K::Giesekus => Model::Giesekus {
            alpha: need("alpha", alpha, "the Giesekus mobility, 0 <= alpha <= 1")?,
        },
        K::PttLinear => Model::PttLinear {
            epsilon: need("epsilon", epsilon, "the PTT parameter, a finite number >= 0")?,
        },
        K::PttExponential => Model::PttExponential {
            epsilon: need("epsilon", epsilon, "the PTT parameter, a finite number >= 0")?,
        },
        K::FeneP => Model::FeneP {
            l2: need("L2", l2, "the FENE extensibility, a number > 3 or inf")?,
        },
        K::FeneCr => Model::FeneCr {
            l2: need("L2", l2, "the FENE extensibility, a number > 3 or inf")?,
        },
    };
    model.validate(prefix)?;
    Ok(model)
}

/// A column's range check and its description, for the errors.
type RangeCheck = (fn(f64) -> bool, &'static str);

/// The modes as pairs and the key that gave them (`modes` or `spectrum`).
type GivenModes = Option<(Vec<(f64, f64)>, &'static str)>;

/// The modes of `modes` or of the spectrum file `spectrum` (not both), as pairs; `table`
/// names the table, `header` the spectrum file's columns and `checks` their ranges.
fn given_modes<M>(
    table: &str,
    modes: &Option<Vec<M>>,
    spectrum: &Option<String>,
    base: Option<&Path>,
    pair: impl Fn(&M) -> (f64, f64),
    header: [&str; 2],
    checks: [RangeCheck; 2],
) -> Result<GivenModes, CaseError> {
    match (modes, spectrum) {
        (Some(_), Some(_)) => Err(CaseError::Conflict {
            first: format!("{table}.modes"),
            second: format!("{table}.spectrum"),
            why: "give the modes in the case or in a spectrum file, not both".into(),
        }),
        (Some(m), None) => Ok(Some((m.iter().map(pair).collect(), "modes"))),
        (None, Some(file)) => Ok(Some((
            read_spectrum(&format!("{table}.spectrum"), file, base, header, checks)?,
            "spectrum",
        ))),
        (None, None) => Ok(None),
    }
}

/// Largest number of modes of a spectrum file.
pub const MAX_SPECTRUM_MODES: usize = 1000;

/// The path of a file named in a case: `given` against `base` (the case file's directory)
/// when relative and a base is known, else as given (the working directory's).
pub(crate) fn resolve(given: &str, base: Option<&Path>) -> PathBuf {
    let p = Path::new(given);
    match base {
        Some(b) if p.is_relative() => b.join(p),
        _ => p.to_path_buf(),
    }
}

/// The error of a data file named by a case-file key (`field = given`, read at `path`), at a
/// line or of the whole file.
fn file_error<'a>(field: &'a str, given: &'a str, path: &'a Path) -> impl Fn(Option<usize>, String) -> CaseError + 'a {
    move |line, why| CaseError::Spectrum {
        field: field.into(),
        given: shorten(given, 200),
        path: path.to_path_buf(),
        line,
        why,
    }
}

/// The text of the data file at `path` (errors through `err`: unreadable, not UTF-8).
fn read_data_text(path: &Path, err: &dyn Fn(Option<usize>, String) -> CaseError) -> Result<String, CaseError> {
    let bytes = std::fs::read(path).map_err(|e| err(None, format!("cannot be read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        err(
            None,
            format!(
                "is not UTF-8 text (first invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Read the spectrum file `given` of the key `field`: the header line must be the two
/// column names `header`, then one mode per line, two numbers, each within its `checks`
/// range; `#` lines and empty lines are skipped. Errors name the key, the file, the line
/// and the value.
fn read_spectrum(
    field: &str,
    given: &str,
    base: Option<&Path>,
    header: [&str; 2],
    checks: [RangeCheck; 2],
) -> Result<Vec<(f64, f64)>, CaseError> {
    let path = resolve(given, base);
    let err = file_error(field, given, &path);
    let text = read_data_text(&path, &err)?;
    let mut modes = vec![];
    let mut seen_header = false;
    let want = header.join(",");
    for (n, line) in text.lines().enumerate() {
        let line_no = Some(n + 1);
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = t.split(',').map(str::trim).collect();
        if !seen_header {
            if cells != header {
                return Err(err(
                    line_no,
                    format!(
                        "the header line is \"{}\"; a spectrum file starts with the header line \"{want}\"",
                        shorten(t, 80)
                    ),
                ));
            }
            seen_header = true;
            continue;
        }
        if cells.len() != 2 {
            return Err(err(
                line_no,
                format!(
                    "\"{}\" has {} values; each line is one mode: {want}",
                    shorten(t, 80),
                    cells.len()
                ),
            ));
        }
        let mut pair = [0.0; 2];
        for (k, cell) in cells.iter().enumerate() {
            let (ok, allowed) = checks[k];
            let v: f64 = cell.parse().map_err(|_| {
                err(
                    line_no,
                    format!("{} = \"{}\" is not a number", header[k], shorten(cell, 40)),
                )
            })?;
            if !ok(v) {
                return Err(err(line_no, format!("{} = {v}: allowed is {allowed}", header[k])));
            }
            pair[k] = v;
        }
        if modes.len() == MAX_SPECTRUM_MODES {
            return Err(err(line_no, format!("more than {MAX_SPECTRUM_MODES} modes")));
        }
        modes.push((pair[0], pair[1]));
    }
    if !seen_header {
        return Err(err(
            None,
            format!("is empty; a spectrum file starts with the header line \"{want}\""),
        ));
    }
    if modes.is_empty() {
        return Err(err(None, "has a header but no mode".into()));
    }
    Ok(modes)
}

/// `[fluid]`: the groups (β from the modes when given) and the rheology.
fn fluid_rheology(f: &RawFluid, base: Option<&Path>) -> Result<(Dimensionless, Rheology), CaseError> {
    let model = constitutive_model("fluid", f.model, f.alpha, f.epsilon, f.l2)?;
    let mut g = fluid_groups(f);
    let given = given_modes(
        "fluid",
        &f.modes,
        &f.spectrum,
        base,
        |m: &RawMode| (m.beta.0, m.ratio.0),
        ["beta", "ratio"],
        [
            (
                |v| v > 0.0 && v < 1.0,
                "0 < beta < 1 (the mode's fraction of the zero-shear viscosity)",
            ),
            (
                |v| v > 0.0 && v.is_finite(),
                "a finite number > 0 (the mode's relaxation time over the reference time)",
            ),
        ],
    )?;
    let rheology = match given {
        Some((modes, key)) => {
            if f.beta.is_some() {
                return Err(CaseError::Conflict {
                    first: "fluid.beta".into(),
                    second: format!("fluid.{key}"),
                    why: "with modes, beta is the sum of their beta; give one or the other".into(),
                });
            }
            let r = Rheology {
                model,
                modes: modes.iter().map(|&(beta, ratio)| Mode { beta, ratio }).collect(),
            };
            r.validate("fluid").map_err(|e| match (&f.spectrum, key) {
                (Some(file), "spectrum") => CaseError::Spectrum {
                    field: "fluid.spectrum".into(),
                    given: shorten(file, 200),
                    path: resolve(file, base),
                    line: None,
                    why: format!("its modes give `{}` = {}: {}", e.field, e.value, e.allowed),
                },
                _ => e.into(),
            })?;
            g.beta = r.beta();
            r
        }
        None => Rheology {
            model,
            ..Rheology::oldroyd_b(g.beta)
        },
    };
    g.validate("fluid")?;
    Ok((g, rheology))
}

/// `[physical]`: the parameters (with modes: `G` = Σ G_i τ_i/τ_ref and `tau` = τ_ref, so that
/// η₀, β and De are those of the spectrum) and the dimensionless rheology.
fn physical_rheology(raw: &RawPhysical, base: Option<&Path>) -> Result<(Physical, Rheology), CaseError> {
    let model = constitutive_model("physical", raw.model, raw.alpha, raw.epsilon, raw.l2)?;
    let mut p = physical_params(raw);
    p.validate("physical")?;
    let given = given_modes(
        "physical",
        &raw.modes,
        &raw.spectrum,
        base,
        |m: &RawPhysicalMode| (m.g.0, m.tau.0),
        ["G", "tau"],
        [
            (|v| v > 0.0 && v.is_finite(), "a finite modulus > 0 (Pa)"),
            (|v| v > 0.0 && v.is_finite(), "a finite relaxation time > 0 (s)"),
        ],
    )?;
    let rheology = match given {
        Some((modes, key)) => {
            if raw.g.is_some() {
                return Err(CaseError::Conflict {
                    first: "physical.G".into(),
                    second: format!("physical.{key}"),
                    why: "with modes, the moduli are theirs; give one or the other".into(),
                });
            }
            let spectrum = PhysicalSpectrum { modes, mu: p.mu };
            spectrum.validate("physical")?;
            if raw.tau.is_none()
                && let Some(t) = spectrum.reference_time()
            {
                p.tau = t;
            }
            p.g = (spectrum.zero_shear_viscosity() - p.mu) / p.tau;
            p.validate("physical")?;
            Rheology {
                model,
                modes: spectrum.dimensionless(p.tau),
            }
        }
        None => Rheology {
            model,
            ..Rheology::oldroyd_b(p.to_dimensionless().beta)
        },
    };
    Ok((p, rheology))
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

fn hex(
    b: &RawBubbles,
    fluid: Dimensionless,
    n: Option<&RawNumerics>,
    rheology: &Rheology,
) -> Result<HexCase, CaseError> {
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
    let cell = if let Some(config) = b.configuration(ModelKind::Hex)? {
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
    hex_case(cell, fluid, n, rheology)
}

/// The hex case of `cell` (either model, `hex` or `foam`): the mesh and step settings of
/// `[numerics]` with their defaults, the polymer, and every check of [`HexCase::validate`].
fn hex_case(
    cell: CellChoice,
    fluid: Dimensionless,
    n: Option<&RawNumerics>,
    rheology: &Rheology,
) -> Result<HexCase, CaseError> {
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
            remesh: true,
        },
        // The paper's fluid stays `None` (its runs, checkpoints and records unchanged);
        // a model at its exact Oldroyd-B limit is Oldroyd-B.
        rheology: (!rheology.is_paper_fluid() && !rheology.modes.is_empty()).then(|| Rheology {
            model: rheology.model.effective(),
            modes: rheology.modes.clone(),
        }),
    };
    case.validate()?;
    Ok(case)
}

/// The `[bubbles]` keys of each way of giving a foam: explicit, packed, a lattice patch.
const FOAM_EXPLICIT: [&str; 3] = ["lattice", "centres", "radii"];
const FOAM_PACKED: [&str; 14] = [
    "count",
    "sizes",
    "radius",
    "radii",
    "fractions",
    "mean",
    "cv",
    "file",
    "gas_fraction",
    "min_film",
    "angle",
    "aspect",
    "seed",
    "attempts",
];
const FOAM_PATCH: [&str; 3] = ["lattice", "spacing", "copies"];

/// The bubbles of a `foam` case and how they were made, from one of three ways: the
/// lattice vectors with `centres` and `radii` (explicit), `sizes` (random sequential
/// addition), or `lattice = "2L1S" | "1L2S"` (a patch of the paper's lattice). `base` is the
/// directory against which a sizes `file` is resolved. The foam is checked by
/// [`HexCase::validate`] afterwards (whole bubbles, no contacts).
fn foam(b: &RawBubbles, base: Option<&Path>) -> Result<(Packing, FoamOrigin), CaseError> {
    let model = ModelKind::Foam;
    let mut all: Vec<&str> = FOAM_EXPLICIT.to_vec();
    all.extend(
        FOAM_PACKED
            .iter()
            .chain(&FOAM_PATCH)
            .filter(|k| !FOAM_EXPLICIT.contains(k)),
    );
    b.only(&all, model)?;
    // The key that marks each way (the first given), in the order explicit, packed, patch.
    let explicit = match b.lattice {
        Some(RawLattice::Vectors(_)) => Some("bubbles.lattice"),
        _ => b.centres.as_ref().map(|_| "bubbles.centres"),
    };
    let packed = b.sizes.map(|_| "bubbles.sizes").or(b.count.map(|_| "bubbles.count"));
    let patch = match b.lattice {
        Some(RawLattice::Paper(_)) => Some("bubbles.lattice"),
        _ => b.copies.map(|_| "bubbles.copies"),
    };
    let ways = "give the foam one way: lattice = [[L1x, L1y], [L2x, L2y]] with centres and radii (explicit), \
                sizes with count, gas_fraction and min_film (random sequential addition), or lattice = \"2L1S\" | \
                \"1L2S\" with spacing and copies (a patch of the paper's lattice)";
    let marks: Vec<&str> = [explicit, packed, patch].into_iter().flatten().collect();
    if marks.len() > 1 {
        return Err(CaseError::Conflict {
            first: marks[0].into(),
            second: marks[1].into(),
            why: ways.into(),
        });
    }
    // Only the keys of the way chosen.
    let (keys, way): (&[&str], &str) = if explicit.is_some() {
        (&FOAM_EXPLICIT, "explicit bubbles (lattice vectors, centres, radii)")
    } else if packed.is_some() {
        (&FOAM_PACKED, "a packed foam (sizes)")
    } else if patch.is_some() {
        (&FOAM_PATCH, "a lattice patch (lattice = \"2L1S\" | \"1L2S\")")
    } else {
        return Err(CaseError::Missing {
            field: "bubbles.lattice, bubbles.sizes or bubbles.centres".into(),
            allowed: ways.into(),
        });
    };
    if let Some((k, _)) = b.given().into_iter().find(|(k, given)| *given && !keys.contains(k)) {
        return Err(CaseError::NotApplicable {
            field: format!("bubbles.{k}"),
            why: format!("not a key of {way} (its keys are {})", keys.join(", ")),
        });
    }
    if explicit.is_some() {
        foam_explicit(b)
    } else if packed.is_some() {
        foam_packed(b, base)
    } else {
        foam_patch(b)
    }
}

/// A required key of the foam's `[bubbles]`.
fn need<T: Copy>(v: Option<T>, key: &str, allowed: &str) -> Result<T, CaseError> {
    v.ok_or_else(|| CaseError::Missing {
        field: format!("bubbles.{key}"),
        allowed: allowed.into(),
    })
}

fn foam_explicit(b: &RawBubbles) -> Result<(Packing, FoamOrigin), CaseError> {
    let Some(RawLattice::Vectors([l1, l2])) = b.lattice else {
        return Err(CaseError::Missing {
            field: "bubbles.lattice".into(),
            allowed: "the lattice vectors [[L1x, L1y], [L2x, L2y]] of the cell of the centres".into(),
        });
    };
    let centres = b.centres.as_ref().ok_or_else(|| CaseError::Missing {
        field: "bubbles.centres".into(),
        allowed: "the bubble centres [[x, y], ...], one per radius".into(),
    })?;
    let radii = b.radii.as_ref().ok_or_else(|| CaseError::Missing {
        field: "bubbles.radii".into(),
        allowed: "the bubble radii, one per centre".into(),
    })?;
    if centres.len() != radii.len() {
        return Err(ParamError::new(
            "bubbles.centres",
            format!("a list of {}", centres.len()),
            format!("one centre per bubble: {}, the length of bubbles.radii", radii.len()),
        )
        .into());
    }
    // The ranges (finite lattice, whole bubbles, no contacts) are `validate_foam`'s.
    let packing = Packing {
        lattice: [[l1[0].0, l1[1].0], [l2[0].0, l2[1].0]],
        centres: centres.iter().map(|c| [c[0].0, c[1].0]).collect(),
        radii: radii.iter().map(|r| r.0).collect(),
    };
    Ok((packing, FoamOrigin::Explicit))
}

fn foam_patch(b: &RawBubbles) -> Result<(Packing, FoamOrigin), CaseError> {
    let Some(RawLattice::Paper(configuration)) = b.lattice else {
        return Err(CaseError::Missing {
            field: "bubbles.lattice".into(),
            allowed: "\"2L1S\" or \"1L2S\", the configuration of the patch (with copies)".into(),
        });
    };
    let spacing = or(b.spacing, 3.0);
    let copies = b.copies.unwrap_or([1, 1]);
    // Three bubbles per primitive cell.
    let bubbles = copies.iter().fold(3usize, |n, &c| n.saturating_mul(c));
    if bubbles > MAX_FOAM_BUBBLES {
        return Err(ParamError::new(
            "bubbles.copies",
            format!("[{}, {}]", copies[0], copies[1]),
            format!("at most {MAX_FOAM_BUBBLES} bubbles, three per copy of the primitive cell"),
        )
        .into());
    }
    let packing = Packing::hex_lattice(&HexCell::paper(configuration, spacing), copies)?;
    Ok((
        packing,
        FoamOrigin::Lattice {
            configuration,
            spacing,
            copies,
        },
    ))
}

fn foam_packed(b: &RawBubbles, base: Option<&Path>) -> Result<(Packing, FoamOrigin), CaseError> {
    let kind = need(
        b.sizes,
        "sizes",
        "the size distribution: \"monodisperse\", \"fractions\", \"lognormal\" or \"file\"",
    )?;
    // The keys of each distribution; the others' are refused.
    let own: &[&str] = match kind {
        SizesKind::Monodisperse => &["radius"],
        SizesKind::Fractions => &["radii", "fractions"],
        SizesKind::Lognormal => &["mean", "cv"],
        SizesKind::File => &["file"],
    };
    let name = match kind {
        SizesKind::Monodisperse => "monodisperse",
        SizesKind::Fractions => "fractions",
        SizesKind::Lognormal => "lognormal",
        SizesKind::File => "file",
    };
    for (k, given) in b.given() {
        if given && ["radius", "radii", "fractions", "mean", "cv", "file"].contains(&k) && !own.contains(&k) {
            return Err(CaseError::NotApplicable {
                field: format!("bubbles.{k}"),
                why: format!("not a key of sizes = \"{name}\" (its keys are {})", own.join(", ")),
            });
        }
    }
    if kind == SizesKind::File && b.count.is_some() {
        return Err(CaseError::NotApplicable {
            field: "bubbles.count".into(),
            why: "with sizes = \"file\" the number of bubbles is the number of radii in the file".into(),
        });
    }
    let (sizes, description) = match kind {
        SizesKind::Monodisperse => {
            let radius = need(b.radius, "radius", "the radius of every bubble, a finite number > 0")?.0;
            (
                SizeDistribution::Monodisperse { radius },
                format!("monodisperse, radius = {radius}"),
            )
        }
        SizesKind::Fractions => {
            let radii = b.radii.as_ref().ok_or_else(|| CaseError::Missing {
                field: "bubbles.radii".into(),
                allowed: "the radii of sizes = \"fractions\", finite numbers > 0".into(),
            })?;
            let fractions = b.fractions.as_ref().ok_or_else(|| CaseError::Missing {
                field: "bubbles.fractions".into(),
                allowed: "the number fraction of each radius, in [0, 1], summing to 1".into(),
            })?;
            let radii: Vec<f64> = radii.iter().map(|r| r.0).collect();
            let fractions: Vec<f64> = fractions.iter().map(|x| x.0).collect();
            let description = format!("fractions, radii = {}, fractions = {}", list(&radii), list(&fractions));
            (SizeDistribution::Fractions { radii, fractions }, description)
        }
        SizesKind::Lognormal => {
            let mean = need(
                b.mean,
                "mean",
                "the mean radius of the log-normal sizes, a finite number > 0",
            )?
            .0;
            let cv = need(
                b.cv,
                "cv",
                "the coefficient of variation (std/mean) of the log-normal radii, in [0, 2]",
            )?
            .0;
            (
                SizeDistribution::LogNormal { mean, cv },
                format!("lognormal, mean = {mean}, cv = {cv}"),
            )
        }
        SizesKind::File => {
            let file = b.file.as_ref().ok_or_else(|| CaseError::Missing {
                field: "bubbles.file".into(),
                allowed: "the CSV file of radii of sizes = \"file\"".into(),
            })?;
            let radii = read_sizes(file, base)?;
            let description = format!("file, {} radii", radii.len());
            (SizeDistribution::Given(radii), description)
        }
    };
    let count = match &sizes {
        SizeDistribution::Given(radii) => radii.len(),
        _ => need(b.count, "count", "the number of bubbles, 1 to 4096")?,
    };
    if !(1..=MAX_FOAM_BUBBLES).contains(&count) {
        let field = if kind == SizesKind::File {
            "bubbles.file"
        } else {
            "bubbles.count"
        };
        let allowed = format!("from 1 to {MAX_FOAM_BUBBLES} bubbles");
        return Err(ParamError::new(field, count, allowed).into());
    }
    let gas_fraction = need(
        b.gas_fraction,
        "gas_fraction",
        "the gas (area) fraction of the cell, in (0, 0.9)",
    )?
    .0;
    let min_film = need(
        b.min_film,
        "min_film",
        "the thinnest film left between bubbles, a finite number >= 0",
    )?
    .0;
    let angle = or(b.angle, 90.0);
    require(
        "bubbles.angle",
        angle,
        (60.0..=120.0).contains(&angle),
        "an angle between the lattice vectors in [60, 120] degrees",
    )?;
    let spec = PackingSpec {
        bubbles: count,
        sizes,
        gas_fraction,
        min_film,
        angle: angle.to_radians(),
        aspect: or(b.aspect, 1.0),
        seed: b.seed.unwrap_or(0),
        attempts: b.attempts.unwrap_or(100_000),
    };
    // The spec's own name for the number of bubbles is `bubbles`; the case file's is `count`.
    let packing = spec.pack("bubbles").map_err(|mut e| {
        if e.field == "bubbles.bubbles" {
            e.field = "bubbles.count".into();
        }
        e
    })?;
    let origin = FoamOrigin::Packed {
        count,
        sizes: description,
        file: b.file.clone(),
        gas_fraction,
        min_film,
        angle,
        aspect: spec.aspect,
        seed: spec.seed,
        attempts: spec.attempts,
    };
    Ok((packing, origin))
}

/// Read the sizes file `given` of `bubbles.file`: radii (R0), one per line, or the column
/// `radius` under a header line; `#` lines and empty lines are skipped. Errors name the
/// key, the file, the line and the value.
fn read_sizes(given: &str, base: Option<&Path>) -> Result<Vec<f64>, CaseError> {
    let field = "bubbles.file";
    let path = resolve(given, base);
    let err = file_error(field, given, &path);
    let text = read_data_text(&path, &err)?;
    // The column of the radius and the number of columns, once the first line is seen:
    // (0, 1) for a file of bare numbers.
    let mut layout: Option<(usize, usize)> = None;
    let mut radii = vec![];
    for (n, line) in text.lines().enumerate() {
        let line_no = Some(n + 1);
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = t.split(',').map(str::trim).collect();
        let (column, width) = match layout {
            Some(l) => l,
            None if cells.len() == 1 && cells[0].parse::<f64>().is_ok() => {
                layout = Some((0, 1));
                (0, 1)
            }
            None => {
                let column = cells.iter().position(|c| *c == "radius").ok_or_else(|| {
                    err(
                        line_no,
                        format!(
                            "the first line is \"{}\"; a sizes file is one radius per line, or a header line with \
                             a column named `radius`",
                            shorten(t, 80)
                        ),
                    )
                })?;
                layout = Some((column, cells.len()));
                continue;
            }
        };
        if cells.len() != width {
            return Err(err(
                line_no,
                format!(
                    "\"{}\" has {} values; each line has {width}",
                    shorten(t, 80),
                    cells.len()
                ),
            ));
        }
        let cell = cells[column];
        let r: f64 = cell
            .parse()
            .map_err(|_| err(line_no, format!("radius = \"{}\" is not a number", shorten(cell, 40))))?;
        if !(r > 0.0 && r.is_finite()) {
            return Err(err(line_no, format!("radius = {r}: allowed is a finite number > 0")));
        }
        if radii.len() == MAX_FOAM_BUBBLES {
            return Err(err(line_no, format!("more than {MAX_FOAM_BUBBLES} radii")));
        }
        radii.push(r);
    }
    if radii.is_empty() {
        return Err(err(None, "holds no radius".into()));
    }
    Ok(radii)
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
        rheology: Default::default(),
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
    if let Some(config) = b.configuration(ModelKind::Circles)? {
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
            rheology: Default::default(),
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
            rheology: Default::default(),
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
        rheology: Default::default(),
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

/// The model's name in the case file ([`Case::name`]: `foam` for a hex case of the
/// periodic cell).
pub fn model_name(case: &Case) -> &'static str {
    case.name()
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", items.join(", "))
}

/// The rheology and its reference scales, as `foamgrowth check` and `rheometry` print them.
impl fmt::Display for FluidInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.rheology;
        writeln!(
            f,
            "rheology: {}, {} mode(s), solvent fraction 1 - sum(beta_i) = {}",
            r.model,
            r.modes.len(),
            format_f64(r.solvent())
        )?;
        for (i, m) in r.modes.iter().enumerate() {
            write!(
                f,
                "  mode {}: beta = {}, lambda/tau_ref = {}, modulus beta/ratio = {}",
                i + 1,
                format_f64(m.beta),
                format_f64(m.ratio),
                format_f64(m.modulus())
            )?;
            match &self.reference {
                Some(s) => writeln!(
                    f,
                    " (G = {} Pa, tau = {} s)",
                    format_f64(m.modulus() * s.stress()),
                    format_f64(m.ratio * s.time)
                )?,
                None => writeln!(f)?,
            }
        }
        match &self.reference {
            Some(s) => writeln!(
                f,
                "reference scales: time tau_ref = {} s, zero-shear viscosity eta0 = {} Pa s, stress eta0/tau_ref = {} Pa",
                format_f64(s.time),
                format_f64(s.viscosity),
                format_f64(s.stress())
            ),
            None => writeln!(
                f,
                "reference scales: time tau_ref (the tau of De; unit of t and of the mode ratios), viscosity eta0 = mu + sum(G_i lambda_i), stress eta0/tau_ref"
            ),
        }
    }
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
        let reference = self.physical.as_ref().map(|p| ReferenceScales {
            time: p.input.tau,
            viscosity: p.input.zero_shear_viscosity(),
        });
        write!(
            f,
            "{}",
            FluidInput {
                rheology: self.rheology.clone(),
                reference,
            }
        )?;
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
                    CellChoice::Periodic { foam } => {
                        let [l1, l2] = foam.lattice;
                        let stats = crate::physics::packing::SizeStatistics::of(&foam.radii);
                        writeln!(
                            f,
                            "cell: periodic foam, {} bubbles (whole), lattice L1 = {l1:?}, L2 = {l2:?}, gas fraction = {:.6}, thinnest film {:.6}",
                            foam.radii.len(),
                            foam.gas_fraction(),
                            foam.min_film()
                        )?;
                        if let Some(s) = stats {
                            writeln!(
                                f,
                                "  radii: mean {:.6}, polydispersity {:.4}, skewness {:.4}, largest/smallest {:.4}",
                                s.mean, s.polydispersity, s.skewness, s.max_over_min
                            )?;
                        }
                        if let Some(origin) = &self.foam {
                            writeln!(f, "  made by: {origin}")?;
                        }
                    }
                }
                writeln!(f, "  fluid area A_f = {}", c.cell.fluid_area())?;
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
        writeln!(f, " ({samples} samples including t = 0 and t_end)")?;
        if let Some(p) = &self.physical {
            // Every time also in seconds: t_s = t·τ.
            let both = |t: f64| format!("{} = {} s", format_f64(t), format_f64(t * p.scales.time));
            let times = n.sampling.times(n.t_end);
            let first = times.get(1).map_or("none".to_string(), |&t| both(t));
            writeln!(f, "times (tau = {} s):", format_f64(p.scales.time))?;
            writeln!(f, "  t_end = {}", both(n.t_end))?;
            writeln!(f, "  first sample after t = 0 at t = {first}")?;
            if let Sampling::Times { times } = &n.sampling {
                let all: Vec<String> = times.iter().map(|&t| both(t)).collect();
                writeln!(f, "  sample times: {}", all.join(", "))?;
            }
            let profiles: Vec<String> = n.profile_times.iter().map(|&t| both(t)).collect();
            writeln!(
                f,
                "  profile times: {}",
                if profiles.is_empty() {
                    "none (only the end)".to_string()
                } else {
                    profiles.join(", ")
                }
            )?;
        }
        Ok(())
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

    /// The periodic cell of a foam case.
    fn foam_of(text: &str) -> (Packing, Option<FoamOrigin>) {
        let c = parse_case(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(c.case.name(), "foam");
        let Case::Hex(h) = c.case else { panic!("not a 2-D case") };
        let CellChoice::Periodic { foam } = h.cell else {
            panic!("not a periodic cell")
        };
        (foam, c.foam)
    }

    const FOAM: &str = "model = \"foam\"\n[bubbles]\n";

    const LOGNORMAL: &str = "model = \"foam\"\n[bubbles]\nsizes = \"lognormal\"\ncount = 32\nmean = 1.0\ncv = 0.3\n\
                             gas_fraction = 0.3\nmin_film = 0.2\n";

    #[test]
    fn foam_explicit_is_exactly_the_given_numbers() {
        let text = format!(
            "{FOAM}lattice = [[6.0, 0.0], [1.5, 5.5]]\ncentres = [[1.0, 1.25], [4.0, 3.5]]\nradii = [1.0, 0.75]\n"
        );
        let (foam, origin) = foam_of(&text);
        assert_eq!(
            foam,
            Packing {
                lattice: [[6.0, 0.0], [1.5, 5.5]],
                centres: vec![[1.0, 1.25], [4.0, 3.5]],
                radii: vec![1.0, 0.75],
            }
        );
        assert_eq!(origin, Some(FoamOrigin::Explicit));
    }

    #[test]
    fn foam_patch_is_the_hex_lattice() {
        let (foam, origin) = foam_of(&format!("{FOAM}lattice = \"2L1S\"\n"));
        let cell = HexCell::paper(Configuration::TwoLargeOneSmall, 3.0);
        assert_eq!(foam, Packing::hex_lattice(&cell, [1, 1]).unwrap());
        assert_eq!(
            origin,
            Some(FoamOrigin::Lattice {
                configuration: Configuration::TwoLargeOneSmall,
                spacing: 3.0,
                copies: [1, 1]
            })
        );
        let (foam, _) = foam_of(&format!("{FOAM}lattice = \"1L2S\"\nspacing = 4\ncopies = [2, 3]\n"));
        let cell = HexCell::paper(Configuration::OneLargeTwoSmall, 4.0);
        assert_eq!(foam, Packing::hex_lattice(&cell, [2, 3]).unwrap());
        assert_eq!(foam.radii.len(), 18);
        let e = err(&format!("{FOAM}lattice = \"1L2S\"\ncopies = [0, 1]\n"));
        assert!(e.contains("bubbles.copies[0]") && e.contains("from 1 to 64"), "{e}");
        let e = err(&format!("{FOAM}lattice = \"1L2S\"\nspacing = 1.2\n"));
        assert!(e.contains("bubbles.spacing") && e.contains("1.2"), "{e}");
    }

    #[test]
    fn foam_packed_is_reproducible_and_has_the_gas_fraction_asked_for() {
        let (a, origin) = foam_of(&format!("{LOGNORMAL}seed = 7\n"));
        let (b, _) = foam_of(&format!("{LOGNORMAL}seed = 7\n"));
        let (c, _) = foam_of(&format!("{LOGNORMAL}seed = 8\n"));
        assert_eq!(a, b, "the same seed gives the same foam");
        assert_ne!(a.radii, c.radii, "another seed another foam");
        assert_ne!(a.centres, c.centres);
        assert_eq!(a.radii.len(), 32);
        for foam in [&a, &c] {
            assert!((foam.gas_fraction() - 0.3).abs() < 1e-12, "{}", foam.gas_fraction());
            assert!(foam.min_film() >= 0.2 - 1e-12, "{}", foam.min_film());
        }
        // Exactly the packing of the same specification.
        let spec = PackingSpec {
            bubbles: 32,
            sizes: SizeDistribution::LogNormal { mean: 1.0, cv: 0.3 },
            gas_fraction: 0.3,
            min_film: 0.2,
            angle: 90f64.to_radians(),
            aspect: 1.0,
            seed: 7,
            attempts: 100_000,
        };
        assert_eq!(a, spec.pack("bubbles").unwrap());
        let Some(FoamOrigin::Packed { seed, sizes, count, .. }) = origin else {
            panic!("{origin:?}")
        };
        assert_eq!((seed, count), (7, 32));
        assert!(sizes.contains("lognormal") && sizes.contains("0.3"), "{sizes}");
        // The other distributions, and the cell's shape.
        let (m, _) = foam_of(&format!(
            "{FOAM}sizes = \"monodisperse\"\nradius = 0.5\ncount = 5\ngas_fraction = 0.2\nmin_film = 0.1\nangle = 60\n\
             aspect = 1.5\n"
        ));
        assert_eq!(m.radii, vec![0.5; 5]);
        assert!((m.gas_fraction() - 0.2).abs() < 1e-12);
        let [l1, l2] = m.lattice;
        let angle = (l1[0] * l2[0] + l1[1] * l2[1]) / (l1[0].hypot(l1[1]) * l2[0].hypot(l2[1]));
        assert!((angle.acos().to_degrees() - 60.0).abs() < 1e-9, "{angle}");
        assert!((l2[0].hypot(l2[1]) / l1[0].hypot(l1[1]) - 1.5).abs() < 1e-12);
        let (f, _) = foam_of(&format!(
            "{FOAM}sizes = \"fractions\"\nradii = [1.0, 0.5]\nfractions = [0.25, 0.75]\ncount = 8\n\
             gas_fraction = 0.25\nmin_film = 0.1\n"
        ));
        assert_eq!(f.radii, vec![1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]);
    }

    #[test]
    fn foam_sizes_from_a_file_relative_to_the_case() {
        let dir = std::env::temp_dir().join(format!("foamgrowth-sizes-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(
            dir.join("sub/sizes.csv"),
            "# radii\nradius,label\n1.0,a\n0.8,b\n\n0.6,c\n",
        )
        .unwrap();
        std::fs::write(dir.join("sub/bare.csv"), "0.9\n0.7\n").unwrap();
        let case = |file: &str| {
            format!("{FOAM}sizes = \"file\"\nfile = \"{file}\"\ngas_fraction = 0.2\nmin_film = 0.1\nseed = 3\n")
        };
        std::fs::write(dir.join("a.toml"), case("sub/sizes.csv")).unwrap();
        std::fs::write(dir.join("b.toml"), case("sub/bare.csv")).unwrap();
        std::fs::write(dir.join("sub/bad.csv"), "radius\n1.0\n-0.5\n").unwrap();
        std::fs::write(dir.join("c.toml"), case("sub/bad.csv")).unwrap();
        let cell = |path: &str| {
            let c = load_case(dir.join(path)).unwrap_or_else(|e| panic!("{e}"));
            let Case::Hex(h) = c.case else { panic!() };
            let CellChoice::Periodic { foam } = h.cell else {
                panic!()
            };
            foam
        };
        assert_eq!(cell("a.toml").radii, vec![1.0, 0.8, 0.6]);
        assert_eq!(cell("b.toml").radii, vec![0.9, 0.7]);
        let e = load_case(dir.join("c.toml")).unwrap_err().to_string();
        assert!(
            e.contains("bubbles.file") && e.contains("line 3") && e.contains("-0.5"),
            "{e}"
        );
        // As text, the path is the working directory's: not found, named.
        let e = err(&case("sub/sizes.csv"));
        assert!(e.contains("bubbles.file") && e.contains("cannot be read"), "{e}");
        let e = err(&format!("{}count = 3\n", case("x.csv")));
        assert!(
            e.contains("bubbles.count") && e.contains("number of radii in the file"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn foam_errors_name_the_field() {
        // Ways mixed, or none.
        let e = err(&format!("{LOGNORMAL}lattice = \"2L1S\"\n"));
        assert!(
            e.contains("bubbles.sizes") && e.contains("bubbles.lattice") && e.contains("one way"),
            "{e}"
        );
        let e = err(&format!(
            "{FOAM}lattice = [[6, 0], [0, 6]]\ncentres = [[1, 1]]\nradii = [1]\ncount = 1\n"
        ));
        assert!(e.contains("bubbles.lattice") && e.contains("bubbles.count"), "{e}");
        let e = err(&format!("{FOAM}lattice = \"2L1S\"\ncentres = [[1, 1]]\n"));
        assert!(e.contains("bubbles.centres") && e.contains("bubbles.lattice"), "{e}");
        let e = err("model = \"foam\"\n");
        assert!(e.contains("missing") && e.contains("bubbles.sizes"), "{e}");
        // A key of another way or distribution.
        let e = err(&format!("{FOAM}lattice = \"2L1S\"\nseed = 3\n"));
        assert!(e.contains("bubbles.seed") && e.contains("lattice patch"), "{e}");
        let e = err(&format!("{LOGNORMAL}radius = 1\n"));
        assert!(e.contains("bubbles.radius") && e.contains("lognormal"), "{e}");
        let e = err(&format!("{LOGNORMAL}fluid_size = 1\n"));
        assert!(e.contains("bubbles.fluid_size") && e.contains("foam"), "{e}");
        // A missing cv, a bad sizes value, a bad angle, a jammed packing.
        let e = err(&LOGNORMAL.replace("cv = 0.3\n", ""));
        assert!(e.contains("missing `bubbles.cv`") && e.contains("[0, 2]"), "{e}");
        let e = err(&LOGNORMAL.replace("cv = 0.3", "cv = 3"));
        assert!(
            e.contains("bubbles.cv") && e.contains('3') && e.contains("[0, 2]"),
            "{e}"
        );
        let e = err(&LOGNORMAL.replace("\"lognormal\"", "\"gaussian\""));
        assert!(
            e.contains("sizes") && e.contains("gaussian") && e.contains("lognormal"),
            "{e}"
        );
        let e = err(&format!("{LOGNORMAL}angle = 30\n"));
        assert!(
            e.contains("bubbles.angle") && e.contains("30") && e.contains("[60, 120]"),
            "{e}"
        );
        let e = err(&LOGNORMAL.replace("count = 32", "count = 0"));
        assert!(e.contains("bubbles.count") && e.contains("= 0"), "{e}");
        let e = err(&LOGNORMAL.replace("gas_fraction = 0.3", "gas_fraction = 0.85"));
        assert!(e.contains("bubbles.gas_fraction") && e.contains("0.85"), "{e}");
        let e = err(&LOGNORMAL.replace("min_film = 0.2\n", ""));
        assert!(e.contains("missing `bubbles.min_film`"), "{e}");
        // Explicit bubbles that overlap, a negative radius, a centre short.
        let explicit = |centres: &str, radii: &str| {
            format!("{FOAM}lattice = [[6.0, 0.0], [0.0, 6.0]]\ncentres = {centres}\nradii = {radii}\n")
        };
        let e = err(&explicit("[[1.0, 1.0], [2.5, 1.0]]", "[1.0, 1.0]"));
        assert!(e.contains("bubbles.centres") && e.contains("touch"), "{e}");
        let e = err(&explicit("[[1.0, 1.0], [4.0, 4.0]]", "[1.0, -0.5]"));
        assert!(e.contains("bubbles.radii[1]") && e.contains("-0.5"), "{e}");
        let e = err(&explicit("[[1.0, 1.0]]", "[1.0, 0.5]"));
        assert!(
            e.contains("bubbles.centres") && e.contains("one centre per bubble"),
            "{e}"
        );
        let e = err(&explicit("[[1.0, 1.0], [4.0, 4.0]]", "[1.0, 3.5]"));
        assert!(
            e.contains("bubbles.radii[1]") && e.contains("half the smaller height"),
            "{e}"
        );
        let e = err(&format!(
            "{FOAM}lattice = [[6.0, 0.0], [12.0, 0.0]]\ncentres = [[1, 1]]\nradii = [1]\n"
        ));
        assert!(e.contains("bubbles.lattice"), "{e}");
        let e = err(&format!(
            "{FOAM}lattice = [[6.0, 0.0]]\ncentres = [[1, 1]]\nradii = [1]\n"
        ));
        assert!(e.contains("two lattice vectors"), "{e}");
        // Lattice vectors are foam's only; the 1-D keys are refused as for hex.
        let e = err("model = \"hex\"\n[bubbles]\nlattice = [[6.0, 0.0], [0.0, 6.0]]\n");
        assert!(e.contains("bubbles.lattice") && e.contains("foam"), "{e}");
        let e = err(&format!("{FOAM}lattice = \"2L1S\"\n[numerics]\ncells = 64\n"));
        assert!(e.contains("numerics.cells") && e.contains("model = \"foam\""), "{e}");
        let e = err(&format!("{SPHERES}[numerics]\nh = 0.1\n"));
        assert!(e.contains("numerics.h") && e.contains("foam"), "{e}");
    }

    #[test]
    fn foam_takes_the_hex_numerics_and_fluid() {
        let c = parse_case(&format!("{FOAM}lattice = \"2L1S\"\n")).unwrap();
        let h = parse_case("model = \"hex\"\n[bubbles]\nlattice = \"2L1S\"\n").unwrap();
        assert_eq!(c.numerics, h.numerics);
        assert_eq!(c.groups, h.groups);
        let (Case::Hex(f), Case::Hex(x)) = (&c.case, &h.case) else {
            panic!()
        };
        assert_eq!((f.mesh, f.fluid, &f.rheology), (x.mesh, x.fluid, &x.rheology));
        assert_eq!(c.numerics.rtol, 1e-3);
        assert_eq!(c.numerics.t_end, 10.0);
        let c = parse_case(&format!(
            "{FOAM}lattice = \"2L1S\"\n[numerics]\nh = 0.1\ndt_max = 0.5\nt_end = 2\n[fluid]\nbeta = 0.5\n"
        ))
        .unwrap();
        let Case::Hex(f) = &c.case else { panic!() };
        assert_eq!(
            (f.mesh.h, f.mesh.dt_max, c.numerics.t_end, f.fluid.beta),
            (0.1, 0.5, 2.0, 0.5)
        );
        let text = c.to_string();
        assert!(text.contains("model: foam") && text.contains("periodic foam"), "{text}");
        assert!(
            text.contains("made by: patch of the paper's 2L1S hex lattice"),
            "{text}"
        );
        let text = parse_case(&format!("{LOGNORMAL}seed = 5\n")).unwrap().to_string();
        assert!(
            text.contains("random sequential addition of 32 bubbles") && text.contains("seed 5"),
            "{text}"
        );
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
            "model = \"foam\"\n[bubbles]\nlattice = [[1e308, 0], [0, inf]]\ncentres = [[nan, 0]]\nradii = [1]",
            "model = \"foam\"\n[bubbles]\nlattice = []\n",
            "model = \"foam\"\n[bubbles]\nlattice = [[0, 0], [0, 0]]\ncentres = [[0, 0]]\nradii = [1]",
            "model = \"foam\"\n[bubbles]\nsizes = \"monodisperse\"\nradius = inf\ncount = 2\ngas_fraction = 0.1\nmin_film = 0",
            "model = \"foam\"\n[bubbles]\nsizes = \"lognormal\"\nmean = nan\ncv = 0\ncount = 2\ngas_fraction = 0.1\nmin_film = 0",
            "model = \"foam\"\n[bubbles]\nsizes = \"monodisperse\"\nradius = 1\ncount = 3\ngas_fraction = nan\nmin_film = 0",
            "model = \"foam\"\n[bubbles]\nseed = -1\n",
            "\u{0}",
        ] {
            assert!(parse_case(text).is_err(), "{text:?}");
        }
    }
}
