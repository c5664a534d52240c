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
use crate::hex::run::{CellChoice, HexCase, HexMesh};
use crate::io::output::format_f64;
use crate::model::numerics::{Numerics, Sampling};
use crate::physics::constitutive::{Mode, Model, PhysicalSpectrum, Rheology};
use crate::physics::geometry::{Configuration, DOMAIN_WEIGHTS, HexCell};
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
    /// A spectrum file (`fluid.spectrum`, `physical.spectrum`) that cannot be used: the
    /// key, the file as given and as found, the line (from 1) and what is wrong.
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

/// A foamgrowth case file: one run of one model, or with `[sweep]` many.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "a case file (a TOML table)")]
#[schemars(title = "foamgrowth case file")]
pub(crate) struct RawCase {
    /// The model: `spheres` (N spherical bubbles in unbounded fluid sharing one gas
    /// reservoir), `circles` (N circular bubbles in annuli of fluid), `shell` (one bubble in a
    /// finite shell with gas diffusion) or `hex` (the 2-D hexagonal array).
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
    /// frequent bubble), instead of `lattice`.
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
    /// circles, hex: the paper's hexagonal cell with radii 1 and 1/2: `"2L1S"` (bubble 2,
    /// twice as frequent, is the larger) or `"1L2S"` (bubble 1 is the larger). For circles
    /// it sets the radii, the fluid areas and the weights.
    #[schemars(with = "Option<LatticeSchema>")]
    lattice: Option<Configuration>,
    /// circles (with `lattice`), hex: the lattice spacing d (R0), large enough that the
    /// bubbles do not touch. Default 3.
    spacing: Option<Num>,
    /// circles (with `lattice`): how the cell's fluid is split between the bubbles, by
    /// `"area"` (default) or by `"circumference"`.
    partition: Option<Partition>,
    /// shell: `"sphere"` (default) or `"circle"`.
    #[schemars(with = "Option<GeometrySchema>")]
    geometry: Option<Dimension>,
    /// shell: the initial radius (R0), finite, > 0; default 1. hex: the radius of the
    /// monodisperse cell of ref. [5], instead of `lattice` or `radii`.
    radius: Option<Num>,
    /// shell, required: the fluid volume (sphere, volume unit) or area (circle, R0²) of the
    /// shell, finite, > 0.
    fluid_size: Option<Num>,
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
        allowed: "one of \"spheres\", \"circles\", \"shell\", \"hex\"".into(),
    })?;
    let (groups, physical, fluid) = fluid_input(&raw)?;
    let rheology = fluid.rheology;
    let empty = RawBubbles::default();
    let b = raw.bubbles.as_ref().unwrap_or(&empty);
    let (case, cell) = match model {
        ModelKind::Spheres => (Case::Spheres(spheres(b, groups)?), None),
        ModelKind::Circles => {
            let (c, cell) = circles(b, groups)?;
            (Case::Circles(c), cell)
        }
        ModelKind::Shell => (Case::Shell(shell(b, groups)?), None),
        ModelKind::Hex => (Case::Hex(hex(b, groups, raw.numerics.as_ref(), &rheology)?), None),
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
    if model == ModelKind::Hex {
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
    let err = |line: Option<usize>, why: String| CaseError::Spectrum {
        field: field.into(),
        given: shorten(given, 200),
        path: path.clone(),
        line,
        why,
    };
    let bytes = std::fs::read(&path).map_err(|e| err(None, format!("cannot be read: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        err(
            None,
            format!(
                "is not UTF-8 text (first invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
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
