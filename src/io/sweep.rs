//! Sweeps: one case file, many runs.
//!
//! A case file with a `[sweep]` table lists several values of some of its keys:
//!
//! ```toml
//! [sweep]
//! "fluid.beta" = [0.0, 0.5, 0.8333333333333334]           # a list of values
//! "bubbles.volumes[1]" = { from = 0.025, to = 1.0, n = 40, spacing = "log" }
//! "fluid.beta,fluid.De" = [[0.0, 9.0], [0.8333333333333334, 1.5]]  # zipped
//! ```
//!
//! * A key is a dotted path into the case file, with `[i]` indexing into an
//!   array (`bubbles.volumes[1]`); paths must be quoted in TOML when they
//!   contain `[`, `]` or `,`. An unquoted dotted key (`fluid.beta = [..]`, which
//!   TOML reads as nested tables) means the same path.
//! * A value is an array of values, or a range `{ from, to, n, spacing }` of `n`
//!   values with `"linear"` (default) or `"log"` spacing; when `from` and `to`
//!   are both integers and so are all the values (to rounding), they are
//!   integers (so integer keys like `numerics.cells` can be swept by a range).
//! * A key joining several paths with commas zips them: each element of its
//!   array is a tuple with one value per path.
//! * Several keys give the Cartesian product, the first key varying slowest.
//!
//! Expansion works on the TOML tree: `[sweep]` is removed, each path is set,
//! and each member is then parsed and validated exactly like a single case,
//! so an error names the member and the field. The case without `[sweep]`
//! need not be valid on its own.
//!
//! Running ([`run_sweep`]) runs the members in parallel, each in
//! `DIR/members/<index>_<label>/` (`timeseries.csv`, `summary.json`), and writes
//! one table `DIR/sweep.csv` ([`SweepTable`]): one row per member with its
//! index, label, swept parameters, status, message, final time, every final
//! column value, each invariant's largest residual (`<name>_max_abs`) and the
//! wall time. A member that fails, errs or panics is recorded in its row and
//! does not stop the others; `sweep.csv` is written once all members are done,
//! whether they completed or not.
//!
//! Resuming ([`run_sweep_with`] with [`SweepOptions::mode`], `foamgrowth run
//! --resume`): a member whose directory already holds a `summary.json` of a
//! completed run of the same input — its `input.case` and `input.numerics`
//! equal, as JSON with exact numbers, to the member's — is not run again
//! ([`load_finished`]). Its row is rebuilt from that summary (final values,
//! invariant maxima, status, wall time) and, when asked for (plots against
//! `t`), its time series from `timeseries.csv`, read back with the csv crate.
//! Any other member (no summary, a run that did not complete, a changed input,
//! files that cannot be read or make no sense: [`NotReusable`]) runs as usual.
//! As [`output::run_to_dir`] removes a member's old summary before it starts and
//! writes the new one last, a member interrupted mid-run never looks finished.

use crate::io::case::{self, CaseError, CaseFile, MemberError, PlotSpec, RawCase};
use crate::io::output::{self, MemberInfo, OutputError, RunContext, RunRecord, Runner, format_f64};
use crate::io::rundir::{self, WriteMode};
use rayon::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::Instant;
use toml::Value;

/// Name of the sweep table in the output directory.
pub const TABLE_FILE: &str = "sweep.csv";
/// Sub-directory of the output directory holding one directory per member.
pub const MEMBERS_DIR: &str = "members";
/// Largest number of members a sweep may have.
pub const MAX_MEMBERS: usize = 100_000;

/// One key of `[sweep]`: one path, or several zipped paths, and their values.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepKey {
    /// The key as written (paths joined by commas).
    pub key: String,
    /// The dotted paths.
    pub paths: Vec<String>,
    /// The values: `values[j][k]` is the j-th value of path `k`.
    pub values: Vec<Vec<Value>>,
    /// True when the values are a range with `spacing = "log"` (plots default to a log axis).
    pub log_spaced: bool,
}

/// One member of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// Index, label and parameter values.
    pub info: MemberInfo,
    /// The case as understood.
    pub case: CaseFile,
}

/// An expanded sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The `title` of the file, if any.
    pub title: Option<String>,
    /// The keys, in file order.
    pub keys: Vec<SweepKey>,
    /// The members, in Cartesian-product order (first key slowest).
    pub members: Vec<Member>,
    /// The `[plot]` table.
    pub plot: PlotSpec,
}

impl Sweep {
    /// Every swept path, in key order.
    pub fn params(&self) -> Vec<String> {
        self.keys.iter().flat_map(|k| k.paths.iter().cloned()).collect()
    }

    /// For each key, the indices into [`Sweep::params`] of its (zipped) paths.
    pub fn groups(&self) -> Vec<Vec<usize>> {
        let mut i = 0;
        self.keys
            .iter()
            .map(|k| {
                let g = (i..i + k.paths.len()).collect();
                i += k.paths.len();
                g
            })
            .collect()
    }

    /// The output directory of member `index` under `dir`.
    pub fn member_dir(&self, dir: &Path, index: usize) -> PathBuf {
        let width = digits(self.members.len().saturating_sub(1));
        let label = self.members.get(index).map_or("", |m| m.info.label.as_str());
        dir.join(MEMBERS_DIR)
            .join(format!("{index:0width$}_{}", dir_safe(label)))
    }
}

fn digits(n: usize) -> usize {
    n.to_string().len()
}

/// A label made safe as a directory name (at most 100 bytes).
pub fn dir_safe(label: &str) -> String {
    let mut s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=+-[],".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.truncate(100);
    s
}

/// Parse a case file with `[sweep]` and validate every member.
pub fn parse_sweep(text: &str) -> Result<Sweep, CaseError> {
    parse_sweep_at(text, None)
}

/// [`parse_sweep`] with relative paths (a spectrum file) resolved against `base`, the
/// directory of the sweep's case file (`None`: the working directory).
pub fn parse_sweep_at(text: &str, base: Option<&Path>) -> Result<Sweep, CaseError> {
    let mut raw = case::parse_raw(text)?;
    raw.base_dir = base.map(Path::to_path_buf);
    if raw.sweep.is_none() {
        return Err(CaseError::Missing {
            field: "sweep".into(),
            allowed: "a [sweep] table".into(),
        });
    }
    expand(text, raw)
}

// ---------------------------------------------------------------------------
// Paths.

/// One step of a path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Result<Vec<Seg>, String> {
    let bad = |why: &str| format!("`{path}` is not a path: {why} (write e.g. fluid.beta or bubbles.volumes[1])");
    if path.is_empty() {
        return Err(bad("empty"));
    }
    let mut segs = vec![];
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(bad("each part must be a key of letters, digits, _ or -"));
        }
        segs.push(Seg::Key(name.to_string()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(|| bad("unclosed ["))?;
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| bad("an index must be a non-negative integer"))?;
            segs.push(Seg::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(bad("text after ]"));
            }
        }
    }
    if segs.first() == Some(&Seg::Key("sweep".into())) {
        return Err(bad("a sweep cannot set [sweep]"));
    }
    Ok(segs)
}

fn type_name(v: &Value) -> &'static str {
    v.type_str()
}

/// Set `path` in `root` to `value`, creating missing tables on the way.
fn set_path(root: &mut toml::Table, path: &str, segs: &[Seg], value: Value) -> Result<(), String> {
    let Some((Seg::Key(first), rest)) = segs.split_first() else {
        return Err(format!("`{path}` must start with a key"));
    };
    if rest.is_empty() {
        root.insert(first.clone(), value);
        return Ok(());
    }
    let mut cur = root.entry(first.clone()).or_insert_with(|| match rest[0] {
        Seg::Key(_) => Value::Table(toml::Table::new()),
        Seg::Index(_) => Value::Array(vec![]),
    });
    let mut at = first.clone();
    for (i, seg) in rest.iter().enumerate() {
        let last = i + 1 == rest.len();
        match seg {
            Seg::Key(k) => {
                let ty = type_name(cur);
                let t = cur
                    .as_table_mut()
                    .ok_or_else(|| format!("`{at}` is a {ty}, not a table with key `{k}`"))?;
                if last {
                    t.insert(k.clone(), value);
                    return Ok(());
                }
                let next = match rest[i + 1] {
                    Seg::Key(_) => Value::Table(toml::Table::new()),
                    Seg::Index(_) => Value::Array(vec![]),
                };
                cur = t.entry(k.clone()).or_insert(next);
                at = format!("{at}.{k}");
            }
            Seg::Index(j) => {
                let ty = type_name(cur);
                let a = cur
                    .as_array_mut()
                    .ok_or_else(|| format!("`{at}` is a {ty}, not an array"))?;
                let len = a.len();
                let slot = a.get_mut(*j).ok_or_else(|| {
                    format!("index {j} is out of range: `{at}` has {len} elements, so the index must be below {len}")
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                cur = slot;
                at = format!("{at}[{j}]");
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Values.

fn sweep_err(key: &str, why: impl Into<String>) -> CaseError {
    CaseError::Sweep {
        key: key.to_string(),
        why: why.into(),
    }
}

fn as_number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The values of a range table `{ from, to, n, spacing }`.
fn range_values(key: &str, t: &toml::Table) -> Result<Vec<Value>, CaseError> {
    for k in t.keys() {
        if !["from", "to", "n", "spacing"].contains(&k.as_str()) {
            return Err(sweep_err(
                key,
                format!("unknown range key `{k}`: a range is {{ from, to, n, spacing = \"linear\" | \"log\" }}"),
            ));
        }
    }
    let num = |name: &str| -> Result<f64, CaseError> {
        let v = t
            .get(name)
            .ok_or_else(|| sweep_err(key, format!("a range needs `{name}`")))?;
        as_number(v)
            .filter(|x| x.is_finite())
            .ok_or_else(|| sweep_err(key, format!("range `{name}` = {v} must be a finite number")))
    };
    let (from, to) = (num("from")?, num("to")?);
    let n = match t.get("n") {
        None => return Err(sweep_err(key, "a range needs `n`, the number of values")),
        Some(Value::Integer(n)) if *n >= 1 && (*n as usize) <= MAX_MEMBERS => *n as usize,
        Some(v) => {
            return Err(sweep_err(
                key,
                format!("range `n` = {v} must be an integer from 1 to {MAX_MEMBERS}"),
            ));
        }
    };
    let log = match t.get("spacing") {
        None => false,
        Some(Value::String(s)) if s == "linear" => false,
        Some(Value::String(s)) if s == "log" => true,
        Some(v) => {
            return Err(sweep_err(
                key,
                format!("range `spacing` = {v} must be \"linear\" or \"log\""),
            ));
        }
    };
    if log && (from <= 0.0 || to <= 0.0) {
        return Err(sweep_err(
            key,
            format!("a log range needs from > 0 and to > 0 (got from = {from}, to = {to})"),
        ));
    }
    let values: Vec<f64> = (0..n)
        .map(|i| {
            let s = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
            if i + 1 == n && n > 1 {
                to
            } else if log {
                (from.ln() + (to.ln() - from.ln()) * s).exp()
            } else {
                from + (to - from) * s
            }
        })
        .collect();
    // Integer ends and (to rounding) integer values give integers, so that integer
    // keys such as numerics.cells can be swept by a range.
    let integral = |x: f64| (x - x.round()).abs() <= 1e-9 * x.abs().max(1.0) && x.abs() < 9e15;
    let integers = matches!(t.get("from"), Some(Value::Integer(_)))
        && matches!(t.get("to"), Some(Value::Integer(_)))
        && values.iter().all(|&x| integral(x));
    Ok(values
        .into_iter()
        .map(|x| {
            if integers {
                Value::Integer(x.round() as i64)
            } else {
                Value::Float(x)
            }
        })
        .collect())
}

/// The values of one sweep key: one tuple (of `width` values) per member value.
fn key_values(key: &str, width: usize, v: &Value) -> Result<Vec<Vec<Value>>, CaseError> {
    let values = match v {
        Value::Array(a) => a.clone(),
        Value::Table(t) if width == 1 => range_values(key, t)?,
        Value::Table(_) => {
            return Err(sweep_err(key, "zipped paths take an array of tuples, not a range"));
        }
        other => {
            return Err(sweep_err(
                key,
                format!(
                    "{other} is a {}: give an array of values or a range table {{ from, to, n }}",
                    other.type_str()
                ),
            ));
        }
    };
    if values.is_empty() {
        return Err(sweep_err(key, "an empty list: give at least one value"));
    }
    if width == 1 {
        return Ok(values.into_iter().map(|v| vec![v]).collect());
    }
    values
        .into_iter()
        .enumerate()
        .map(|(j, v)| match v {
            Value::Array(t) if t.len() == width => Ok(t),
            other => Err(sweep_err(
                key,
                format!("element {j} = {other} must be an array of {width} values, one per zipped path"),
            )),
        })
        .collect()
}

/// Flatten nested sweep tables (`fluid.beta = [..]` unquoted) into dotted keys;
/// a table with `from` is a range, not a nesting.
fn flatten(prefix: &[String], t: &toml::Table, out: &mut Vec<(Vec<String>, Value)>) {
    for (k, v) in t {
        let mut keys = prefix.to_vec();
        keys.push(k.clone());
        match v {
            Value::Table(inner) if !inner.contains_key("from") && !inner.is_empty() => flatten(&keys, inner, out),
            _ => out.push((keys, v.clone())),
        }
    }
}

/// Position in the file of the nested key `keys` under `[sweep]` (for file order).
fn key_position(text: &str, keys: &[String]) -> usize {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return usize::MAX;
    };
    let mut table = doc.get_ref();
    let mut pos = usize::MAX;
    for (i, k) in std::iter::once("sweep")
        .chain(keys.iter().map(String::as_str))
        .enumerate()
    {
        let Some((key, value)) = table.get_key_value(k) else {
            return usize::MAX;
        };
        pos = key.span().start;
        if i == keys.len() {
            break;
        }
        match value.get_ref().as_table() {
            Some(t) => table = t,
            None => return usize::MAX,
        }
    }
    pos
}

/// Short form of a value for labels: 4 significant digits.
pub fn label_value(v: &Value) -> String {
    match v {
        Value::Float(f) if f.is_finite() => {
            let rounded: f64 = format!("{f:.3e}").parse().unwrap_or(*f);
            format_f64(rounded)
        }
        Value::Float(f) => format_f64(*f),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(label_value).collect::<Vec<_>>().join(",")),
        other => other.to_string(),
    }
}

/// Full form of a value for the table: numbers in full precision, strings bare.
pub fn cell_value(v: &Value) -> String {
    match v {
        Value::Float(f) => format_f64(*f),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The short name of each path in labels: its last part, or the whole path when
/// two paths share a last part.
fn short_names(paths: &[String]) -> Vec<String> {
    let last = |p: &String| p.rsplit('.').next().unwrap_or(p).to_string();
    paths
        .iter()
        .map(|p| {
            let l = last(p);
            if paths.iter().filter(|q| last(q) == l).count() > 1 {
                p.clone()
            } else {
                l
            }
        })
        .collect()
}

/// Expand the sweep of `text` (already deserialized as `raw`).
pub(crate) fn expand(text: &str, raw: RawCase) -> Result<Sweep, CaseError> {
    let mut base: toml::Table = text.parse()?;
    let sweep = match base.remove("sweep") {
        Some(Value::Table(t)) => t,
        _ => {
            return Err(CaseError::Missing {
                field: "sweep".into(),
                allowed: "a [sweep] table".into(),
            });
        }
    };
    let mut flat = vec![];
    flatten(&[], &sweep, &mut flat);
    if flat.is_empty() {
        return Err(sweep_err("", "an empty [sweep]: give at least one key"));
    }
    let mut ordered: Vec<(usize, String, Value)> = flat
        .into_iter()
        .map(|(keys, v)| (key_position(text, &keys), keys.join("."), v))
        .collect();
    ordered.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));

    let mut keys = vec![];
    let mut segs = vec![];
    let mut all_paths: Vec<String> = vec![];
    for (_, key, value) in ordered {
        let paths: Vec<String> = key.split(',').map(|p| p.trim().to_string()).collect();
        for p in &paths {
            segs.push(parse_path(p).map_err(|why| sweep_err(&key, why))?);
            if all_paths.contains(p) {
                return Err(sweep_err(&key, format!("`{p}` is swept twice")));
            }
            all_paths.push(p.clone());
        }
        let values = key_values(&key, paths.len(), &value)?;
        let log_spaced = value.get("spacing").and_then(Value::as_str) == Some("log");
        keys.push(SweepKey {
            key,
            paths,
            values,
            log_spaced,
        });
    }
    let total = keys.iter().try_fold(1usize, |acc, k| {
        acc.checked_mul(k.values.len()).filter(|&n| n <= MAX_MEMBERS)
    });
    let Some(total) = total else {
        return Err(sweep_err(
            &keys[0].key,
            format!("the sweep has more than {MAX_MEMBERS} members"),
        ));
    };
    let plot = raw.plot.unwrap_or_default();
    check_plot(&plot, &all_paths)?;

    let shorts = short_names(&all_paths);
    let mut members = vec![];
    let mut errors = vec![];
    for index in 0..total {
        let mut table = base.clone();
        let mut params = vec![];
        let mut stride = total;
        let mut p = 0;
        let mut failed = None;
        for k in &keys {
            stride /= k.values.len();
            let tuple = &k.values[(index / stride) % k.values.len()];
            for v in tuple {
                let path = &all_paths[p];
                if let Err(why) = set_path(&mut table, path, &segs[p], v.clone()) {
                    failed.get_or_insert(sweep_err(&k.key, why));
                }
                params.push((path.clone(), v.clone()));
                p += 1;
            }
        }
        let label = params
            .iter()
            .zip(&shorts)
            .map(|((_, v), s)| format!("{s}={}", label_value(v)))
            .collect::<Vec<_>>()
            .join("_");
        let parsed = match failed {
            Some(e) => Err(e),
            None => case::raw_from_table(table).and_then(|mut member| {
                member.base_dir = raw.base_dir.clone();
                case::build(member)
            }),
        };
        match parsed {
            Ok(case) => members.push(Member {
                info: MemberInfo { index, label, params },
                case,
            }),
            Err(e) => errors.push(MemberError {
                index,
                label,
                error: Box::new(e),
            }),
        }
    }
    if !errors.is_empty() {
        return Err(CaseError::Members { total, errors });
    }
    Ok(Sweep {
        title: raw.title,
        keys,
        members,
        plot,
    })
}

/// `plot.x` must be `t` or a swept path, `plot.series` a swept path.
fn check_plot(plot: &PlotSpec, paths: &[String]) -> Result<(), CaseError> {
    let allowed = || {
        format!(
            "one of the swept keys {}",
            paths.iter().map(|p| format!("\"{p}\"")).collect::<Vec<_>>().join(", ")
        )
    };
    if let Some(x) = &plot.x
        && x != "t"
        && !paths.contains(x)
    {
        return Err(crate::physics::params::ParamError::new(
            "plot.x",
            format!("\"{x}\""),
            format!("\"t\" or {}", allowed()),
        )
        .into());
    }
    if let Some(s) = &plot.series
        && !paths.contains(s)
    {
        return Err(crate::physics::params::ParamError::new("plot.series", format!("\"{s}\""), allowed()).into());
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Running and tabulating.

/// One member's run.
#[derive(Debug, Clone)]
pub struct MemberRun {
    /// Index, label, parameters.
    pub info: MemberInfo,
    /// The member's output directory.
    pub dir: PathBuf,
    /// The run, or why it could not be made (output not writable, or a panic outside the model).
    pub record: Result<RunRecord, String>,
    /// True when the run was not made now but read back from its directory
    /// ([`load_finished`], with [`SweepOptions::mode`]).
    pub reused: bool,
}

impl MemberRun {
    /// `completed`, `failed`, `error` or `panic` (see [`RunRecord::status`]).
    pub fn status(&self) -> &'static str {
        match &self.record {
            Ok(r) => r.status(),
            Err(_) => "error",
        }
    }

    /// The diagnostic of a member that did not complete.
    pub fn message(&self) -> String {
        match &self.record {
            Ok(r) => r.message(),
            Err(e) => e.clone(),
        }
    }
}

/// A finished sweep.
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// The members' runs, in index order.
    pub members: Vec<MemberRun>,
    /// The table written to `sweep.csv`.
    pub table: SweepTable,
    /// Wall-clock time of the whole sweep, seconds.
    pub wall_time_s: f64,
    /// With [`SweepOptions::mode`], each member that was run because its
    /// directory held nothing reusable, with the reason (index order).
    pub not_reused: Vec<(usize, NotReusable)>,
}

impl SweepRun {
    /// Number of members read back from their directories instead of run.
    pub fn reused(&self) -> usize {
        self.members.iter().filter(|m| m.reused).count()
    }
}

/// How [`run_sweep_with`] treats what is already in the output directory.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SweepOptions {
    /// What the sweep may do with results already in its directory: a fresh sweep refuses
    /// a directory that holds results, `Replace` removes them first, and `Resume` reuses
    /// each member whose directory holds a finished run of the same input
    /// ([`load_finished`]), continues a hex member from its checkpoint, and runs the others.
    pub mode: WriteMode,
    /// With `Resume`, also read the time series of reused members back from
    /// their `timeseries.csv` (otherwise their `series` is left empty).
    pub reused_series: bool,
    /// Seconds of wall time between checkpoints of long members.
    pub checkpoint_every: f64,
}

/// Run every member of `sweep` in parallel under `dir` and write `dir/sweep.csv`.
/// `on_done` is called as each member finishes (from worker threads).
pub fn run_sweep(
    sweep: &Sweep,
    dir: &Path,
    command_line: &[String],
    runner: Runner<'_>,
    on_done: &(dyn Fn(&MemberRun) + Sync),
) -> Result<SweepRun, OutputError> {
    let options = SweepOptions {
        checkpoint_every: crate::model::DEFAULT_CHECKPOINT_SECONDS,
        ..SweepOptions::default()
    };
    run_sweep_with(sweep, dir, command_line, runner, on_done, options)
}

/// [`run_sweep`] with options ([`SweepOptions`]). The directory is locked for the
/// whole sweep, and what it holds is checked against `options.mode` before any member
/// starts ([`crate::io::rundir`]).
pub fn run_sweep_with(
    sweep: &Sweep,
    dir: &Path,
    command_line: &[String],
    runner: Runner<'_>,
    on_done: &(dyn Fn(&MemberRun) + Sync),
    options: SweepOptions,
) -> Result<SweepRun, OutputError> {
    let _lock = rundir::lock(dir, command_line)?;
    let resume = matches!(options.mode, WriteMode::Resume { .. });
    match options.mode {
        WriteMode::Fresh => rundir::require_empty(dir, "")?,
        WriteMode::Replace => rundir::clear(dir)?,
        WriteMode::Resume { .. } => {}
    }
    let members_dir = dir.join(MEMBERS_DIR);
    std::fs::create_dir_all(&members_dir).map_err(OutputError::at(&members_dir))?;
    let start = Instant::now();
    let done: Vec<(MemberRun, Option<NotReusable>)> = sweep
        .members
        .par_iter()
        .map(|m| {
            let mdir = sweep.member_dir(dir, m.info.index);
            let mut why = None;
            if resume {
                match load_finished(m, &mdir, options.reused_series) {
                    Ok(run) => {
                        on_done(&run);
                        return (run, None);
                    }
                    Err(e) => why = Some(e),
                }
            }
            if crate::model::interrupt::requested() {
                let run = MemberRun {
                    info: m.info.clone(),
                    dir: mdir,
                    record: Err("not started: the sweep was interrupted".into()),
                    reused: false,
                };
                return (run, why);
            }
            // The sweep owns its members' directories: a member resumes from its own
            // checkpoint if it has a valid one, and otherwise starts again.
            let mode = if resume {
                WriteMode::Resume { or_replace: true }
            } else {
                WriteMode::Replace
            };
            let run = run_member(m, &mdir, command_line, runner, mode, options.checkpoint_every, None);
            on_done(&run);
            (run, why)
        })
        .collect();
    let mut members = Vec::with_capacity(done.len());
    let mut not_reused = vec![];
    for (run, why) in done {
        if let Some(why) = why {
            not_reused.push((run.info.index, why));
        }
        members.push(run);
    }
    let table = write_table(sweep, dir, &members)?;
    Ok(SweepRun {
        members,
        table,
        wall_time_s: start.elapsed().as_secs_f64(),
        not_reused,
    })
}

/// Run one member of a sweep into its directory `mdir` with `mode` ([`output::run_to_dir`],
/// the member recorded in its summary); `extra` also receives the samples. A refusal,
/// a failure to write or a panic outside the model is recorded in the returned run, not
/// raised. The one copy used by [`run_sweep_with`] and by a planned member
/// ([`crate::io::plan`]).
pub fn run_member(
    member: &Member,
    mdir: &Path,
    command_line: &[String],
    runner: Runner<'_>,
    mode: WriteMode,
    checkpoint_every: f64,
    extra: Option<&mut dyn crate::model::Observer>,
) -> MemberRun {
    let ctx = RunContext {
        command_line,
        member: Some(&member.info),
        mode,
        checkpoint_every,
    };
    let record = match catch_unwind(AssertUnwindSafe(|| {
        output::run_to_dir(&member.case, mdir, &ctx, runner, extra)
    })) {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => Err(format!("panic: {}", output::panic_message(p.as_ref()))),
    };
    MemberRun {
        info: member.info.clone(),
        dir: mdir.to_path_buf(),
        record,
        reused: false,
    }
}

/// Tabulate `members` (the runs of `sweep`, in index order) and write `dir/sweep.csv`.
pub fn write_table(sweep: &Sweep, dir: &Path, members: &[MemberRun]) -> Result<SweepTable, OutputError> {
    let table = SweepTable::new(sweep, members);
    let path = dir.join(TABLE_FILE);
    table.write_csv(&path).map_err(OutputError::at(&path))?;
    Ok(table)
}

/// What the member directories of `sweep` under `dir` hold, without running anything:
/// each member's finished run read back ([`load_finished`]; with its time series when
/// `with_series`), or, for a member without one, a run recorded as `error` whose
/// message says why (no summary, a run that did not complete, another input, damaged
/// files), with that reason. Rows of read-back members are those a sweep that ran
/// them writes, wall time included, so [`write_table`] of the result is the sweep's
/// own `sweep.csv` once every member has finished.
pub fn collect(sweep: &Sweep, dir: &Path, with_series: bool) -> Vec<(MemberRun, Option<NotReusable>)> {
    sweep
        .members
        .par_iter()
        .map(|m| {
            let mdir = sweep.member_dir(dir, m.info.index);
            match load_finished(m, &mdir, with_series) {
                Ok(run) => (run, None),
                Err(why) => (
                    MemberRun {
                        info: m.info.clone(),
                        dir: mdir,
                        record: Err(format!("not finished: {why}")),
                        reused: false,
                    },
                    Some(why),
                ),
            }
        })
        .collect()
}

/// The case table of one member as a case file would hold it: the sweep's file `text`
/// without `[sweep]`, each swept path set to the member's value (`params`, as in
/// [`MemberInfo::params`]). Parsing it ([`case::parse_case`]) gives the member's case.
pub fn member_table(text: &str, params: &[(String, Value)]) -> Result<toml::Table, CaseError> {
    let mut table: toml::Table = text.parse()?;
    table.remove("sweep");
    for (path, value) in params {
        let segs = parse_path(path).map_err(|why| sweep_err(path, why))?;
        set_path(&mut table, path, &segs, value.clone()).map_err(|why| sweep_err(path, why))?;
    }
    Ok(table)
}

/// The keys of a case that name files (table, key): the spectrum files of `[fluid]` and
/// `[physical]`, and a foam's sizes file.
const FILE_KEYS: [(&str, &str); 3] = [("fluid", "spectrum"), ("physical", "spectrum"), ("bubbles", "file")];

/// The files a member's case text names besides itself (the spectrum files of `[fluid]`
/// and `[physical]`, a foam's `bubbles.file`), as written (resolved, in a planned member's
/// `case.toml`). A text that does not parse names none (it is refused elsewhere).
pub fn referenced_files(text: &str) -> Vec<String> {
    let Ok(table) = text.parse::<toml::Table>() else {
        return vec![];
    };
    FILE_KEYS
        .iter()
        .filter_map(|(t, k)| match table.get(*t) {
            Some(Value::Table(inner)) => match inner.get(*k) {
                Some(Value::String(file)) => Some(file.clone()),
                _ => None,
            },
            _ => None,
        })
        .collect()
}

/// Resolve the relative file paths of a case table (`fluid.spectrum`, `physical.spectrum`,
/// `bubbles.file`) against `base`, so that the table, written elsewhere, names the same files.
pub fn resolve_paths(table: &mut toml::Table, base: Option<&Path>) {
    for (t, k) in FILE_KEYS {
        if let Some(Value::Table(inner)) = table.get_mut(t)
            && let Some(Value::String(file)) = inner.get_mut(k)
        {
            *file = case::resolve(file, base).to_string_lossy().into_owned();
        }
    }
}

// ---------------------------------------------------------------------------
// Resuming.

pub use super::reuse::NotReusable;

/// The run of `member` already in its directory `dir`, if it may be reused
/// ([`super::reuse::load_completed`]): a finished run of exactly the member's input
/// whose files are intact. Never panics, whatever the files hold.
pub fn load_finished(member: &Member, dir: &Path, with_series: bool) -> Result<MemberRun, NotReusable> {
    let record = super::reuse::load_completed(&member.case, dir, with_series)?;
    Ok(MemberRun {
        info: member.info.clone(),
        dir: dir.to_path_buf(),
        record: Ok(record),
        reused: true,
    })
}

/// One row of [`SweepTable`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Member index.
    pub index: usize,
    /// Member label.
    pub label: String,
    /// Values of the swept parameters, in the order of [`SweepTable::params`].
    pub params: Vec<Value>,
    /// `completed`, `failed`, `error` or `panic`.
    pub status: String,
    /// Diagnostic (empty when completed).
    pub message: String,
    /// Time of the last sample (NaN without an outcome).
    pub t_final: f64,
    /// Final values, in the order of [`SweepTable::columns`] (NaN when missing).
    pub finals: Vec<f64>,
    /// Largest residual of each invariant, in the order of [`SweepTable::invariants`] (NaN when missing).
    pub invariants: Vec<f64>,
    /// Wall time of the member, seconds (NaN when unknown).
    pub wall_time_s: f64,
}

/// The table of a sweep, one row per member (`sweep.csv`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SweepTable {
    /// Swept paths.
    pub params: Vec<String>,
    /// For each sweep key, the indices into `params` of its zipped paths.
    pub groups: Vec<Vec<usize>>,
    /// Final-value columns (the union over members, in order of appearance).
    pub columns: Vec<String>,
    /// Invariant names (the union over members).
    pub invariants: Vec<String>,
    /// The rows, in member order.
    pub rows: Vec<SweepRow>,
}

impl SweepTable {
    /// Tabulate the runs of `sweep`.
    pub fn new(sweep: &Sweep, runs: &[MemberRun]) -> Self {
        let mut columns: Vec<String> = vec![];
        let mut invariants: Vec<String> = vec![];
        for r in runs {
            if let Ok(RunRecord { outcome: Ok(o), .. }) = &r.record {
                for c in &o.columns {
                    if !columns.contains(c) {
                        columns.push(c.clone());
                    }
                }
                for i in &o.invariants {
                    if !invariants.contains(&i.name) {
                        invariants.push(i.name.clone());
                    }
                }
            }
        }
        let rows = runs
            .iter()
            .map(|r| {
                let outcome = match &r.record {
                    Ok(RunRecord { outcome: Ok(o), .. }) => Some(o),
                    _ => None,
                };
                SweepRow {
                    index: r.info.index,
                    label: r.info.label.clone(),
                    params: r.info.params.iter().map(|(_, v)| v.clone()).collect(),
                    status: r.status().to_string(),
                    message: r.message(),
                    t_final: outcome.map_or(f64::NAN, |o| o.t_final),
                    finals: columns
                        .iter()
                        .map(|c| outcome.and_then(|o| o.final_value(c)).unwrap_or(f64::NAN))
                        .collect(),
                    invariants: invariants
                        .iter()
                        .map(|n| outcome.and_then(|o| o.invariant(n)).unwrap_or(f64::NAN))
                        .collect(),
                    wall_time_s: r.record.as_ref().map_or(f64::NAN, |rec| rec.wall_time_s),
                }
            })
            .collect();
        SweepTable {
            params: sweep.params(),
            groups: sweep.groups(),
            columns,
            invariants,
            rows,
        }
    }

    /// The header of `sweep.csv`.
    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = vec!["index".into(), "label".into()];
        h.extend(self.params.iter().cloned());
        h.extend(["status", "message", "t_final"].map(String::from));
        h.extend(self.columns.iter().cloned());
        h.extend(self.invariants.iter().map(|n| format!("{n}_max_abs")));
        h.push("wall_time_s".into());
        h
    }

    /// The cells of `r`, one of the rows (missing numbers are empty).
    pub fn cells(&self, r: &SweepRow) -> Vec<String> {
        let num = |x: f64| {
            if x.is_nan() { String::new() } else { format_f64(x) }
        };
        let mut c = vec![r.index.to_string(), r.label.clone()];
        c.extend(r.params.iter().map(cell_value));
        c.extend([r.status.clone(), r.message.clone(), num(r.t_final)]);
        c.extend(r.finals.iter().map(|&x| num(x)));
        c.extend(r.invariants.iter().map(|&x| num(x)));
        c.push(num(r.wall_time_s));
        c
    }

    /// Write the table as CSV.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut w = csv::Writer::from_writer(vec![]);
        w.write_record(self.header()).map_err(std::io::Error::other)?;
        for r in &self.rows {
            w.write_record(self.cells(r)).map_err(std::io::Error::other)?;
        }
        let bytes = w.into_inner().map_err(|e| std::io::Error::other(e.to_string()))?;
        crate::model::write_atomically(path, &bytes)
    }

    /// Index of swept path `name` in [`SweepTable::params`].
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p == name)
    }

    /// The numeric column `name` (a swept path, `t_final`, a final column, an
    /// invariant `<name>_max_abs` or `wall_time_s`), one value per row, NaN
    /// where missing or not a number.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let get: Box<dyn Fn(&SweepRow) -> f64> = if let Some(i) = self.param_index(name) {
            Box::new(move |r| r.params.get(i).and_then(as_number).unwrap_or(f64::NAN))
        } else if name == "t_final" {
            Box::new(|r| r.t_final)
        } else if name == "wall_time_s" {
            Box::new(|r| r.wall_time_s)
        } else if let Some(i) = self.columns.iter().position(|c| c == name) {
            Box::new(move |r| r.finals.get(i).copied().unwrap_or(f64::NAN))
        } else if let Some(i) = self
            .invariants
            .iter()
            .position(|n| format!("{n}_max_abs") == name || n == name)
        {
            Box::new(move |r| r.invariants.get(i).copied().unwrap_or(f64::NAN))
        } else {
            return None;
        };
        Some(self.rows.iter().map(get).collect())
    }

    /// Names accepted by [`SweepTable::column`].
    pub fn numeric_columns(&self) -> Vec<String> {
        let mut v = self.params.clone();
        v.push("t_final".into());
        v.extend(self.columns.iter().cloned());
        v.extend(self.invariants.iter().map(|n| format!("{n}_max_abs")));
        v.push("wall_time_s".into());
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Case;
    use crate::io::output::tests::{fake_runner, temp_dir};
    use crate::io::output::{SUMMARY_FILE, TIMESERIES_FILE};
    use crate::model::ModelError;
    use crate::model::RunStatus;
    use crate::model::{Observer, RunOutcome};

    const BASE: &str = "model = \"spheres\"\n[fluid]\nDe = 1.5\n[bubbles]\nvolumes = [1.0, 0.5]\nreservoir = 10\n";

    fn sweep(s: &str) -> Sweep {
        parse_sweep(&format!("{BASE}[sweep]\n{s}")).unwrap_or_else(|e| panic!("{e}"))
    }

    fn sweep_err(s: &str) -> String {
        match parse_sweep(&format!("{BASE}[sweep]\n{s}")) {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    fn spheres(m: &Member) -> &crate::radial::SpheresCase {
        match &m.case.case {
            Case::Spheres(s) => s,
            _ => panic!("not spheres"),
        }
    }

    #[test]
    fn cartesian_product() {
        let s = sweep("\"fluid.beta\" = [0.0, 0.5, 0.75]\n\"bubbles.reservoir\" = [5, 20]\n");
        assert_eq!(s.members.len(), 6);
        assert_eq!(s.params(), vec!["fluid.beta", "bubbles.reservoir"]);
        // First key slowest.
        let v: Vec<(f64, f64)> = s
            .members
            .iter()
            .map(|m| (spheres(m).fluid.beta, spheres(m).reservoir))
            .collect();
        assert_eq!(
            v,
            vec![
                (0.0, 5.0),
                (0.0, 20.0),
                (0.5, 5.0),
                (0.5, 20.0),
                (0.75, 5.0),
                (0.75, 20.0)
            ]
        );
        assert_eq!(s.members[3].info.label, "beta=0.5_reservoir=20");
        assert_eq!(s.members[3].info.index, 3);
        assert_eq!(spheres(&s.members[3]).fluid.de, 1.5);
    }

    #[test]
    fn file_order_not_alphabetical() {
        let s = sweep("\"fluid.beta\" = [0.0]\n\"bubbles.reservoir\" = [5]\n\"fluid.Phi\" = [0.1]\n");
        assert_eq!(s.params(), vec!["fluid.beta", "bubbles.reservoir", "fluid.Phi"]);
        // Unquoted dotted keys are nested tables: the same paths.
        let s = sweep("fluid.beta = [0.0, 0.1]\nbubbles.reservoir = [5]\n");
        assert_eq!(s.params(), vec!["fluid.beta", "bubbles.reservoir"]);
        assert_eq!(s.members.len(), 2);
    }

    #[test]
    fn zipped_keys() {
        let s = sweep(
            "\"fluid.beta,fluid.De\" = [[0.0, 9.0], [0.8333333333333334, 1.5]]\n\"bubbles.volumes[1]\" = [0.025, 0.5]\n",
        );
        assert_eq!(s.members.len(), 4);
        assert_eq!(s.groups(), vec![vec![0, 1], vec![2]]);
        let m = &s.members[2];
        assert_eq!(m.info.label, "beta=0.8333_De=1.5_volumes[1]=0.025");
        assert_eq!((spheres(m).fluid.beta, spheres(m).fluid.de), (5.0 / 6.0, 1.5));
        assert_eq!(spheres(m).volumes, vec![1.0, 0.025]);
        assert_eq!(
            m.info.params[0],
            ("fluid.beta".to_string(), Value::Float(0.8333333333333334))
        );
        assert!(sweep_err("\"fluid.beta,fluid.De\" = [[0.0, 9.0], [0.5]]\n").contains("element 1"));
        assert!(sweep_err("\"fluid.beta,fluid.De\" = { from = 0, to = 1, n = 3 }\n").contains("zipped"));
    }

    #[test]
    fn index_paths() {
        let s = sweep("\"bubbles.volumes[0]\" = [2.0, 3.0]\n");
        assert_eq!(spheres(&s.members[1]).volumes, vec![3.0, 0.5]);
        let e = sweep_err("\"bubbles.volumes[2]\" = [2.0]\n");
        assert!(e.contains("sweep.bubbles.volumes[2]") && e.contains("below 2"), "{e}");
        let e = sweep_err("\"bubbles.reservoir[0]\" = [2.0]\n");
        assert!(e.contains("not an array"), "{e}");
        let e = sweep_err("\"bubbles.volumes[x]\" = [2.0]\n");
        assert!(e.contains("not a path"), "{e}");
        let e = sweep_err("\"fluid..beta\" = [2.0]\n");
        assert!(e.contains("not a path"), "{e}");
    }

    #[test]
    fn ranges() {
        let s = sweep("\"bubbles.volumes[1]\" = { from = 0.025, to = 1.0, n = 40 }\n");
        assert_eq!(s.members.len(), 40);
        assert_eq!(spheres(&s.members[0]).volumes[1], 0.025);
        assert_eq!(spheres(&s.members[39]).volumes[1], 1.0);
        let d = spheres(&s.members[2]).volumes[1] - spheres(&s.members[1]).volumes[1];
        assert!((d - 0.975 / 39.0).abs() < 1e-15);
        let s = sweep("\"bubbles.reservoir\" = { from = 1, to = 100, n = 3, spacing = \"log\" }\n");
        let x: Vec<f64> = s.members.iter().map(|m| spheres(m).reservoir).collect();
        assert_eq!(x, vec![1.0, 10.0, 100.0]);
        // Integer ends give integers (numerics.cells is an integer).
        let s = sweep("\"numerics.cells\" = { from = 16, to = 64, n = 3, spacing = \"log\" }\n");
        let c: Vec<usize> = s.members.iter().map(|m| m.case.numerics.cells).collect();
        assert_eq!(c, vec![16, 32, 64]);
        // Integer ends with fractional values stay floats.
        let s =
            sweep("\"fluid.Phi\" = { from = 0, to = 1, n = 3 }\n\"bubbles.reservoir\" = { from = 1, to = 3, n = 3 }\n");
        assert_eq!(s.keys[0].values[1], vec![Value::Float(0.5)]);
        assert_eq!(s.keys[1].values[1], vec![Value::Integer(2)]);
        let s = sweep("\"fluid.beta\" = { from = 0.5, to = 0.9, n = 1 }\n");
        assert_eq!(spheres(&s.members[0]).fluid.beta, 0.5);
        assert!(sweep_err("\"fluid.beta\" = { from = 0, to = 0.9, n = 3, spacing = \"log\" }\n").contains("from > 0"));
        assert!(sweep_err("\"fluid.beta\" = { from = 0, to = 0.9, n = 0 }\n").contains("`n`"));
        assert!(sweep_err("\"fluid.beta\" = { from = 0, to = 0.9 }\n").contains("`n`"));
        assert!(sweep_err("\"fluid.beta\" = { from = 0, to = 0.9, n = 2, step = 1 }\n").contains("step"));
        assert!(sweep_err("\"fluid.beta\" = { from = 0, to = 0.9, n = 2, spacing = \"cubic\" }\n").contains("cubic"));
        assert!(sweep_err("\"fluid.beta\" = 0.5\n").contains("array of values"));
        assert!(sweep_err("\"fluid.beta\" = []\n").contains("empty"));
    }

    #[test]
    fn member_errors_name_member_and_field() {
        let e = sweep_err("\"fluid.beta\" = [0.5, 1.5]\n");
        assert!(
            e.contains("member 1") && e.contains("beta=1.5") && e.contains("fluid.beta") && e.contains("1.5"),
            "{e}"
        );
        assert!(e.starts_with("1 of 2"), "{e}");
        let e = sweep_err("\"fluid.bta\" = [0.5]\n");
        assert!(e.contains("member 0") && e.contains("bta"), "{e}");
        let e = sweep_err("\"fluid.beta\" = [\"high\"]\n");
        assert!(e.contains("member 0") && e.contains("high"), "{e}");
    }

    #[test]
    fn base_need_not_be_valid_alone() {
        let text = "model = \"spheres\"\n[bubbles]\nvolumes = [1.0]\n[sweep]\n\"bubbles.reservoir\" = [1, 2]\n";
        assert_eq!(parse_sweep(text).unwrap().members.len(), 2);
        // The base is still checked for syntax and unknown keys (with positions).
        let text = "model = \"spheres\"\n[bubbles]\nvolumez = [1.0]\n[sweep]\n\"bubbles.reservoir\" = [1, 2]\n";
        let e = parse_sweep(text).unwrap_err().to_string();
        assert!(e.contains("volumez") && e.contains("line 3"), "{e}");
    }

    #[test]
    fn duplicates_and_plot_keys() {
        assert!(sweep_err("\"fluid.beta\" = [0.1]\n\"fluid.beta,fluid.De\" = [[0.1, 1]]\n").contains("twice"));
        let e = sweep_err("\"fluid.beta\" = [0.1]\n[plot]\nx = \"fluid.De\"\n");
        assert!(
            e.contains("plot.x") && e.contains("fluid.De") && e.contains("\"fluid.beta\""),
            "{e}"
        );
        let e = sweep_err("\"fluid.beta\" = [0.1]\n[plot]\nseries = \"fluid.De\"\n");
        assert!(e.contains("plot.series"), "{e}");
        let s = sweep("\"fluid.beta\" = [0.1]\n[plot]\nx = \"t\"\ny = \"size_1\"\n");
        assert_eq!(s.plot.x.as_deref(), Some("t"));
    }

    #[test]
    fn labels() {
        assert_eq!(label_value(&Value::Float(0.8333333333333334)), "0.8333");
        assert_eq!(label_value(&Value::Float(1.5)), "1.5");
        assert_eq!(label_value(&Value::Float(1e-7)), "1e-7");
        assert_eq!(label_value(&Value::Float(123456.0)), "123500");
        assert_eq!(label_value(&Value::Float(f64::INFINITY)), "inf");
        assert_eq!(label_value(&Value::String("2L1S".into())), "2L1S");
        assert_eq!(
            short_names(&["fluid.N".into(), "physical.N".into(), "bubbles.radius".into()]),
            vec!["fluid.N", "physical.N", "radius"]
        );
        assert_eq!(dir_safe("a b/c=1"), "a_b_c=1");
        let s = sweep("\"fluid.beta\" = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99]\n");
        assert_eq!(s.member_dir(Path::new("o"), 3), Path::new("o/members/03_beta=0.4"));
    }

    #[test]
    fn run_sweep_tabulates_and_survives_failures() {
        let s = sweep("\"fluid.beta\" = [0.0, 0.5, 0.75]\n[numerics]\nsampling = { kind = \"linear\", n = 4 }\n");
        let runner =
            |c: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| -> Result<RunOutcome, ModelError> {
                let beta = c.groups.beta;
                if beta == 0.5 {
                    panic!("boom at beta {beta}");
                }
                if beta == 0.75 {
                    return Err(crate::physics::params::ParamError::new("fluid.beta", beta, "not 0.75").into());
                }
                fake_runner(c, o, None)
            };
        let dir = temp_dir("sweep");
        let count = std::sync::atomic::AtomicUsize::new(0);
        let on_done = |_: &MemberRun| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let run = run_sweep(&s, &dir, &[], &runner, &on_done).unwrap();
        assert_eq!(count.into_inner(), 3);
        let status: Vec<&str> = run.members.iter().map(|m| m.status()).collect();
        assert_eq!(
            status,
            vec!["completed", "panic", "error"],
            "{}",
            run.members[0].message()
        );
        assert!(run.members[1].message().contains("boom"));
        let t = &run.table;
        assert_eq!(t.columns, vec!["size_1", "size_2", "pg_1", "pg_2"]);
        assert_eq!(t.invariants, vec!["gas_defect"]);
        let text = std::fs::read_to_string(dir.join(TABLE_FILE)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "index,label,fluid.beta,status,message,t_final,size_1,size_2,pg_1,pg_2,gas_defect_max_abs,wall_time_s"
        );
        assert_eq!(lines.len(), 4);
        assert!(
            lines[1].starts_with("0,beta=0,0,completed,,200,201,101,"),
            "{}",
            lines[1]
        );
        assert!(
            lines[2].starts_with("1,beta=0.5,0.5,panic,panic: boom at beta 0.5,,,"),
            "{}",
            lines[2]
        );
        assert!(lines[3].contains(",error,"), "{}", lines[3]);
        for i in 0..3 {
            let d = s.member_dir(&dir, i);
            assert!(
                d.join("summary.json").exists() && d.join("timeseries.csv").exists(),
                "{d:?}"
            );
        }
        assert_eq!(t.column("fluid.beta").unwrap(), vec![0.0, 0.5, 0.75]);
        assert_eq!(t.column("size_1").unwrap()[0], 201.0);
        assert!(t.column("size_1").unwrap()[1].is_nan());
        assert!(t.column("gas_defect_max_abs").is_some());
        assert!(t.column("nope").is_none());
    }

    // -----------------------------------------------------------------------
    // Resuming.

    const RESUMABLE: &str = "\"fluid.beta\" = [0.0, 0.5, 0.75]\n[numerics]\nsampling = { kind = \"linear\", n = 4 }\n";

    /// A fake runner that counts its calls and fails (a model error) at beta = 0.75.
    fn counting(
        calls: &std::sync::atomic::AtomicUsize,
    ) -> impl Fn(&CaseFile, &mut dyn Observer, Option<crate::case::Resume>) -> Result<RunOutcome, ModelError> + Sync + '_
    {
        move |c, o, _| {
            calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if c.groups.beta == 0.75 {
                return Err(crate::physics::params::ParamError::new("fluid.beta", 0.75, "not 0.75").into());
            }
            fake_runner(c, o, None)
        }
    }

    fn replace() -> SweepOptions {
        SweepOptions {
            mode: WriteMode::Replace,
            reused_series: false,
            checkpoint_every: 5.0,
        }
    }

    fn resume(series: bool) -> SweepOptions {
        SweepOptions {
            mode: WriteMode::Resume { or_replace: false },
            reused_series: series,
            checkpoint_every: 5.0,
        }
    }

    /// A sweep run once with the fake runner, and its directory.
    fn ran(name: &str) -> (Sweep, PathBuf, SweepRun) {
        let s = sweep(RESUMABLE);
        let dir = temp_dir(name);
        let run = run_sweep(&s, &dir, &[], &fake_runner, &|_| {}).unwrap();
        (s, dir, run)
    }

    #[test]
    fn load_finished_reads_back_a_completed_run() {
        let (s, dir, run) = ran("load-ok");
        let mdir = s.member_dir(&dir, 0);
        let loaded = load_finished(&s.members[0], &mdir, true).unwrap();
        assert!(loaded.reused && !run.members[0].reused);
        assert_eq!(loaded.info, s.members[0].info);
        assert_eq!(loaded.dir, mdir);
        let (Ok(a), Ok(b)) = (&loaded.record, &run.members[0].record) else {
            panic!("no records");
        };
        let (Ok(oa), Ok(ob)) = (&a.outcome, &b.outcome) else {
            panic!("no outcomes");
        };
        assert_eq!(oa.final_values, ob.final_values);
        assert_eq!(oa.final_values[3], 2.0 / 202.0);
        assert_eq!(
            (oa.t_final, &oa.columns, &oa.size_label),
            (ob.t_final, &ob.columns, &ob.size_label)
        );
        assert_eq!(oa.invariant("gas_defect"), Some(1e-12));
        assert_eq!(oa.solver.rhs_evaluations, 40);
        assert_eq!(a.wall_time_s, b.wall_time_s);
        assert_eq!(
            (&a.series.columns, &a.series.t, &a.series.rows),
            (&b.series.columns, &b.series.t, &b.series.rows)
        );
        assert_eq!(a.series.t.len(), 5);
        // Without the series, only the summary is read.
        let loaded = load_finished(&s.members[0], &mdir, false).unwrap();
        assert!(loaded.record.unwrap().series.t.is_empty());
    }

    #[test]
    fn load_finished_missing_summary() {
        let s = sweep(RESUMABLE);
        let dir = temp_dir("load-missing");
        let e = load_finished(&s.members[0], &dir.join("nowhere"), false).unwrap_err();
        assert_eq!(
            e,
            NotReusable::Missing {
                path: dir.join("nowhere").join(SUMMARY_FILE)
            }
        );
        assert!(e.to_string().contains("summary.json"), "{e}");
        // A directory where the summary should be is unreadable, not a panic.
        std::fs::create_dir_all(dir.join("d").join(SUMMARY_FILE)).unwrap();
        let e = load_finished(&s.members[0], &dir.join("d"), false).unwrap_err();
        assert!(matches!(e, NotReusable::Unreadable { .. }), "{e:?}");
        assert!(e.to_string().contains("summary.json"), "{e}");
    }

    #[test]
    fn load_finished_refuses_runs_that_did_not_complete() {
        let s = sweep(RESUMABLE);
        let dir = temp_dir("load-failed");
        let stopping =
            |c: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| -> Result<RunOutcome, ModelError> {
                let mut out = fake_runner(c, o, None)?;
                if c.groups.beta == 0.5 {
                    out.status = RunStatus::Failed {
                        t: f64::NAN,
                        message: "step size too small".into(),
                    };
                }
                Ok(out)
            };
        let calls = std::sync::atomic::AtomicUsize::new(0);
        run_sweep(&s, &dir, &[], &stopping, &|_| {}).unwrap();
        let e = load_finished(&s.members[1], &s.member_dir(&dir, 1), false).unwrap_err();
        assert!(
            matches!(&e, NotReusable::NotCompleted { status, .. } if status == "failed"),
            "{e:?}"
        );
        run_sweep_with(&s, &dir, &[], &counting(&calls), &|_| {}, replace()).unwrap();
        let e = load_finished(&s.members[2], &s.member_dir(&dir, 2), false).unwrap_err();
        assert!(
            matches!(&e, NotReusable::NotCompleted { status, .. } if status == "error"),
            "{e:?}"
        );
        assert!(
            e.to_string().contains("2_beta=0.75") && e.to_string().contains("error"),
            "{e}"
        );
        assert!(load_finished(&s.members[0], &s.member_dir(&dir, 0), true).is_ok());
    }

    #[test]
    fn load_finished_refuses_a_different_input() {
        let (s, dir, _) = ran("load-input");
        // Another member's directory: a different case.
        let e = load_finished(&s.members[1], &s.member_dir(&dir, 0), false).unwrap_err();
        assert!(matches!(e, NotReusable::InputDiffers { field: "case", .. }), "{e:?}");
        // The same case with different numerics.
        let mut m = s.members[0].clone();
        m.case.numerics.t_end *= 1.0 + f64::EPSILON;
        let e = load_finished(&m, &s.member_dir(&dir, 0), false).unwrap_err();
        assert!(
            matches!(e, NotReusable::InputDiffers { field: "numerics", .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("input.numerics"), "{e}");
        // A change of the case by one ulp is a change.
        let mut m = s.members[1].clone();
        match &mut m.case.case {
            Case::Spheres(c) => c.reservoir = f64::from_bits(c.reservoir.to_bits() + 1),
            _ => unreachable!(),
        }
        let e = load_finished(&m, &s.member_dir(&dir, 1), false).unwrap_err();
        assert!(matches!(e, NotReusable::InputDiffers { field: "case", .. }), "{e:?}");
        // The input as run is found again.
        assert!(load_finished(&s.members[1], &s.member_dir(&dir, 1), false).is_ok());
    }

    #[test]
    fn load_finished_never_panics_on_bad_files() {
        let (s, dir, _) = ran("load-corrupt");
        let m = &s.members[0];
        let mdir = s.member_dir(&dir, 0);
        let path = mdir.join(SUMMARY_FILE);
        let good = std::fs::read_to_string(&path).unwrap();
        let check = |text: &[u8], what: &str| {
            std::fs::write(&path, text).unwrap();
            match load_finished(m, &mdir, true) {
                Ok(_) => panic!("{what}: reused"),
                Err(e) => {
                    assert!(e.to_string().contains("summary.json"), "{what}: {e}");
                    e
                }
            }
        };
        let corrupt = |e: NotReusable, what: &str| assert!(matches!(e, NotReusable::Corrupt { .. }), "{what}: {e:?}");
        corrupt(check(b"", "empty"), "empty");
        corrupt(check(b"garbage", "garbage"), "garbage");
        corrupt(check(b"[]", "array"), "array");
        corrupt(check(b"{}", "empty object"), "empty object");
        corrupt(check(b"{\"status\": 3}", "numeric status"), "numeric status");
        corrupt(check(b"{\"status\": \"completed\"}", "no input"), "no input");
        let e = check(b"\xff\xfe{", "not UTF-8");
        assert!(
            matches!(e, NotReusable::Unreadable { .. } | NotReusable::Corrupt { .. }),
            "{e:?}"
        );
        // Every truncation (a write interrupted without the atomic rename).
        for cut in (0..good.len() - 2).step_by(13) {
            if good.is_char_boundary(cut) {
                check(&good.as_bytes()[..cut], &format!("cut at {cut}"));
            }
        }
        // Valid JSON of the wrong shape.
        let edits = [
            ("\"outcome\": {", "\"outcome\": 5, \"x\": {"),
            ("\"final_values\": [", "\"final_values\": [\"many\", "),
            ("\"final_values\": [", "\"final_values\": [1, "),
            ("\"t_final\": ", "\"t_final\": \"soon\", \"u\": "),
            ("\"wall_time_s\": ", "\"wall_time_s\": [], \"w\": "),
            (
                "\"status\": \"completed\"\n",
                "\"status\": \"failed\", \"t\": 1, \"message\": \"x\"\n",
            ),
            ("\"steps\": ", "\"steps\": -1, \"s\": "),
        ];
        for (from, to) in edits {
            assert!(good.contains(from), "{from}");
            let text = good.replacen(from, to, 1);
            corrupt(check(text.as_bytes(), from), from);
        }
        let e = check(
            good.replace("\"status\": \"completed\",", "\"status\": \"panic\",")
                .as_bytes(),
            "status",
        );
        assert!(matches!(e, NotReusable::NotCompleted { .. }), "{e:?}");
        // The summary itself is fine again; now the time series is bad.
        std::fs::write(&path, &good).unwrap();
        let csv_path = mdir.join(TIMESERIES_FILE);
        let csv = std::fs::read_to_string(&csv_path).unwrap();
        let bad_csv = [
            String::new(),
            "t,size_1\n0,1\n".to_string(),
            csv.replacen("\n0,", "\n0x,", 1),
            csv[..csv.len() - 3].to_string(),
            csv.lines().take(3).collect::<Vec<_>>().join("\n"),
            format!("{csv}1,2\n"),
        ];
        for text in &bad_csv {
            std::fs::write(&csv_path, text).unwrap();
            let e = load_finished(m, &mdir, true).unwrap_err();
            assert!(matches!(e, NotReusable::Series { .. }), "{text}: {e:?}");
            assert!(e.to_string().contains("timeseries.csv"), "{e}");
            // Not needed, but still checked: a damaged series is never reused.
            assert!(matches!(
                load_finished(m, &mdir, false),
                Err(NotReusable::Series { .. })
            ));
        }
        std::fs::remove_file(&csv_path).unwrap();
        assert!(matches!(load_finished(m, &mdir, true), Err(NotReusable::Series { .. })));
    }

    #[test]
    fn run_sweep_resume_reuses_completed_members_only() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let s = sweep(RESUMABLE);
        let dir = temp_dir("resume");
        let calls = AtomicUsize::new(0);
        let runner = counting(&calls);
        let first = run_sweep(&s, &dir, &[], &runner, &|_| {}).unwrap();
        assert_eq!(calls.swap(0, Ordering::Relaxed), 3);
        assert_eq!(first.reused(), 0);
        assert!(first.not_reused.is_empty());
        let table = std::fs::read_to_string(dir.join(TABLE_FILE)).unwrap();
        // Resume: the two completed members are read back, the one in error runs again.
        let done = AtomicUsize::new(0);
        let on_done = |_: &MemberRun| {
            done.fetch_add(1, Ordering::Relaxed);
        };
        let again = run_sweep_with(&s, &dir, &[], &runner, &on_done, resume(true)).unwrap();
        assert_eq!(calls.swap(0, Ordering::Relaxed), 1);
        assert_eq!(done.load(Ordering::Relaxed), 3);
        assert_eq!(again.reused(), 2);
        let reused: Vec<bool> = again.members.iter().map(|m| m.reused).collect();
        assert_eq!(reused, vec![true, true, false]);
        assert_eq!(again.not_reused.len(), 1);
        assert_eq!(again.not_reused[0].0, 2);
        assert_eq!(again.not_reused[0].1.kind(), "not completed");
        // The rows of the reused members are those of the first run, wall time included.
        assert_eq!(again.table.rows[..2], first.table.rows[..2]);
        assert_eq!(again.table.columns, first.table.columns);
        assert_eq!(again.table.invariants, first.table.invariants);
        let new_table = std::fs::read_to_string(dir.join(TABLE_FILE)).unwrap();
        assert_eq!(
            new_table.lines().take(3).collect::<Vec<_>>(),
            table.lines().take(3).collect::<Vec<_>>()
        );
        // A deleted summary: that member alone runs again.
        std::fs::remove_file(s.member_dir(&dir, 1).join(SUMMARY_FILE)).unwrap();
        let third = run_sweep_with(&s, &dir, &[], &runner, &|_| {}, resume(false)).unwrap();
        assert_eq!(calls.swap(0, Ordering::Relaxed), 2);
        let why: Vec<(usize, &str)> = third.not_reused.iter().map(|(i, w)| (*i, w.kind())).collect();
        assert_eq!(why, vec![(1, "no summary.json"), (2, "not completed")]);
        assert!(third.members[0].reused && !third.members[1].reused);
        // A fresh sweep refuses the directory, leaving sweep.csv as it was; with Replace
        // (--force) everything runs.
        let before = std::fs::read(dir.join(TABLE_FILE)).unwrap();
        let e = run_sweep(&s, &dir, &[], &runner, &|_| {}).unwrap_err();
        assert!(e.is_refusal() && e.to_string().contains("--force"), "{e}");
        assert_eq!(std::fs::read(dir.join(TABLE_FILE)).unwrap(), before);
        let all = run_sweep_with(&s, &dir, &[], &runner, &|_| {}, replace()).unwrap();
        assert_eq!(calls.swap(0, Ordering::Relaxed), 3);
        assert_eq!(all.reused(), 0);
    }
}
