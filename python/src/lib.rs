//! `foamgrowth._foamgrowth`: the Python bindings of foamgrowth (pyo3).
//!
//! Thin: every function parses the case text with the crate's own reader
//! ([`foamgrowth::io::parse_input`], so the schema and the validation are the case
//! file's), and runs through the code the command line uses ([`output::run_to_dir`],
//! [`sweep::run_sweep_with`], [`plan`]), writing the same files. The Python package
//! (`python/foamgrowth/__init__.py`) reads them back into DataFrames.
//!
//! While a run goes on the GIL is released; each sample re-takes it to call the
//! progress callback and `Python::check_signals`. A callback that raises (or a
//! KeyboardInterrupt) asks the run to stop through the crate's interrupt flag
//! ([`foamgrowth::model::interrupt`]): the run ends as `interrupted` with what it wrote
//! (and its checkpoint), then the flag is withdrawn and the exception re-raised.

use foamgrowth::io::case::CaseError as InputError;
use foamgrowth::io::output::{self, Origin, RunContext};
use foamgrowth::io::plan::{self, Batch, Plan, PlanError};
use foamgrowth::io::rundir::WriteMode;
use foamgrowth::io::sweep::{self, SweepOptions};
use foamgrowth::io::{Input, parse_input};
use foamgrowth::model::{Observer, interrupt};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

create_exception!(
    _foamgrowth,
    CaseError,
    PyValueError,
    "Invalid case input: the message names the field, the value and what is allowed."
);
create_exception!(
    _foamgrowth,
    OutputError,
    PyRuntimeError,
    "The output directory could not be used (locked by another process, holds results a new run \
     would overwrite) or written."
);

fn case_error(e: &InputError) -> PyErr {
    if e.is_invalid_input() {
        CaseError::new_err(e.to_string())
    } else {
        OutputError::new_err(e.to_string())
    }
}

fn plan_error(e: PlanError) -> PyErr {
    match e {
        PlanError::Case(c) => case_error(&c),
        PlanError::NoMember { .. } | PlanError::BadMember { .. } | PlanError::Batch { .. } => {
            CaseError::new_err(e.to_string())
        }
        e => OutputError::new_err(e.to_string()),
    }
}

/// A Python value as a TOML value; `at` names it in an error.
fn to_toml(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    let bad = |what: String| CaseError::new_err(format!("invalid `{at}`: {what}"));
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| bad(format!("{v} does not fit a 64-bit integer")));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return dict_to_table(d, at).map(toml::Value::Table);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = vec![];
        for (i, x) in v.try_iter()?.enumerate() {
            a.push(to_toml(&x?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    // numpy scalars and other numbers: through float() / int().
    if let Ok(x) = v.call_method0("item") {
        return to_toml(&x, at);
    }
    let ty = v.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    Err(bad(format!(
        "a {ty} is not a case value: use numbers, strings, booleans, lists and dicts"
    )))
}

fn dict_to_table(d: &Bound<'_, PyDict>, at: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            CaseError::new_err(format!(
                "invalid key {k} in `{}`: keys are strings",
                if at.is_empty() { "the case" } else { at }
            ))
        })?;
        let path = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        t.insert(key, to_toml(&v, &path)?);
    }
    Ok(t)
}

/// The TOML text of a case given as a dict (the same schema as a case file).
#[pyfunction]
fn toml_from_dict(case: &Bound<'_, PyDict>) -> PyResult<String> {
    let table = dict_to_table(case, "")?;
    toml::to_string(&table).map_err(|e| CaseError::new_err(e.to_string()))
}

/// Parse and validate a case text; returns `"single"` or `"sweep"` and the number of runs.
#[pyfunction]
fn check(text: &str) -> PyResult<(String, usize)> {
    match parse_input(text).map_err(|e| case_error(&e))? {
        Input::Single(_) => Ok(("single".into(), 1)),
        Input::Sweep(s) => Ok(("sweep".into(), s.members.len())),
    }
}

/// Streams samples to the Python callback and polls Python's signals.
struct PyObserver {
    callback: Option<Py<PyAny>>,
    columns: Vec<String>,
    error: Option<PyErr>,
}

impl Observer for PyObserver {
    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.columns = columns.to_vec();
        Ok(())
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        if self.error.is_some() {
            return Ok(());
        }
        let result = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(cb) = &self.callback {
                let d = PyDict::new(py);
                for (c, v) in self.columns.iter().zip(values) {
                    d.set_item(c, *v)?;
                }
                cb.call1(py, (t, d))?;
            }
            Ok(())
        });
        if let Err(e) = result {
            self.error = Some(e);
            interrupt::request();
        }
        Ok(())
    }
}

fn mode(resume: bool, force: bool) -> PyResult<WriteMode> {
    match (resume, force) {
        (true, true) => Err(CaseError::new_err("resume and force cannot both be given")),
        (true, false) => Ok(WriteMode::Resume { or_replace: false }),
        (false, true) => Ok(WriteMode::Replace),
        (false, false) => Ok(WriteMode::Fresh),
    }
}

/// Run the case `text` (without `[sweep]`) into `out`; returns a dict with `status`,
/// `message`, `dir`, `origin`, `wall_time_s`. `progress(t, values)` is called with each
/// sample. Raises what the callback raised (or KeyboardInterrupt) after the run has
/// stopped and written its files.
#[pyfunction]
#[pyo3(signature = (text, out, resume=false, force=false, progress=None, checkpoint_every=5.0))]
fn run(
    py: Python<'_>,
    text: &str,
    out: PathBuf,
    resume: bool,
    force: bool,
    progress: Option<Py<PyAny>>,
    checkpoint_every: f64,
) -> PyResult<Py<PyDict>> {
    let case = match parse_input(text).map_err(|e| case_error(&e))? {
        Input::Single(c) => c,
        Input::Sweep(_) => {
            return Err(CaseError::new_err(
                "this case has a [sweep] table: run it with foamgrowth.sweep()",
            ));
        }
    };
    if !(checkpoint_every.is_finite() && checkpoint_every > 0.0) {
        return Err(CaseError::new_err(format!(
            "invalid `checkpoint_every` = {checkpoint_every}: a finite number of seconds > 0"
        )));
    }
    let mode = mode(resume, force)?;
    let mut observer = PyObserver {
        callback: progress,
        columns: vec![],
        error: None,
    };
    let command_line = vec!["python".to_string(), "foamgrowth.run".to_string()];
    let result = py.detach(|| {
        let ctx = RunContext {
            command_line: &command_line,
            member: None,
            mode,
            checkpoint_every,
        };
        output::run_to_dir(&case, &out, &ctx, &output::model_runner, Some(&mut observer))
    });
    if observer.error.is_some() {
        interrupt::clear();
    }
    let record = result.map_err(|e| OutputError::new_err(e.to_string()))?;
    if let Some(e) = observer.error {
        return Err(e);
    }
    let d = PyDict::new(py);
    d.set_item("status", record.status())?;
    d.set_item("message", record.message())?;
    d.set_item("dir", record.dir.clone())?;
    d.set_item(
        "origin",
        match record.origin {
            Origin::Ran => "ran",
            Origin::Resumed { .. } => "resumed",
            Origin::Reused => "reused",
        },
    )?;
    d.set_item("wall_time_s", record.wall_time_s)?;
    Ok(d.unbind())
}

/// Run every member of the sweep `text` in this process (in parallel, as
/// `foamgrowth run CASE --out DIR` does) and write `out/sweep.csv`; returns
/// `(members, completed)`.
#[pyfunction]
#[pyo3(signature = (text, out, resume=false, force=false))]
fn run_sweep(py: Python<'_>, text: &str, out: PathBuf, resume: bool, force: bool) -> PyResult<(usize, usize)> {
    let s = sweep::parse_sweep(text).map_err(|e| case_error(&e))?;
    let options = SweepOptions {
        mode: mode(resume, force)?,
        reused_series: false,
        checkpoint_every: foamgrowth::model::DEFAULT_CHECKPOINT_SECONDS,
    };
    let command_line = vec!["python".to_string(), "foamgrowth.sweep".to_string()];
    let run = py
        .detach(|| sweep::run_sweep_with(&s, &out, &command_line, &output::model_runner, &|_| {}, options))
        .map_err(|e| OutputError::new_err(e.to_string()))?;
    let done = run
        .members
        .iter()
        .filter(|m| m.record.as_ref().is_ok_and(|r| r.finished()))
        .count();
    Ok((run.members.len(), done))
}

/// Write the plan of the sweep `text` into `out` (`foamgrowth sweep plan`); returns the
/// number of members. With `force`, what `out` holds is replaced.
#[pyfunction]
#[pyo3(signature = (text, out, force=false))]
fn plan_sweep(text: &str, out: PathBuf, force: bool) -> PyResult<usize> {
    let batch = Batch {
        program: PathBuf::from("foamgrowth"),
        cpus_per_task: 1,
        time: None,
        partition: None,
        max_parallel: None,
        options: vec![],
    };
    let mode = if force { WriteMode::Replace } else { WriteMode::Fresh };
    let command_line = vec!["python".to_string(), "foamgrowth.sweep".to_string()];
    let (s, _) = plan::write(text, &out, mode, &command_line, &batch).map_err(plan_error)?;
    Ok(s.members.len())
}

/// The number of members of the plan in `dir`, and its sweep file's text.
#[pyfunction]
fn open_plan(dir: PathBuf) -> PyResult<(usize, String)> {
    let p = Plan::open(&dir).map_err(plan_error)?;
    let text =
        std::fs::read_to_string(dir.join(&p.manifest.sweep_file)).map_err(|e| OutputError::new_err(e.to_string()))?;
    Ok((p.len(), text))
}

/// Run member `k` of the plan in `dir` into its directory, resuming
/// (`foamgrowth run DIR --member K`); returns `(status, message, origin)`.
#[pyfunction]
fn run_member(py: Python<'_>, dir: PathBuf, k: usize) -> PyResult<(String, String, String)> {
    let p = Plan::open(&dir).map_err(plan_error)?;
    let k = p.task_index(Some(k), None).map_err(plan_error)?;
    let (m, mdir) = p.member(k).map_err(plan_error)?;
    let command_line = vec!["python".to_string(), "foamgrowth.run_member".to_string(), k.to_string()];
    let run = py.detach(|| {
        sweep::run_member(
            m,
            &mdir,
            &command_line,
            &output::model_runner,
            WriteMode::Resume { or_replace: true },
            foamgrowth::model::DEFAULT_CHECKPOINT_SECONDS,
            None,
        )
    });
    let origin = match &run.record {
        Ok(r) => match r.origin {
            Origin::Ran => "ran",
            Origin::Resumed { .. } => "resumed",
            Origin::Reused => "reused",
        },
        Err(_) => "none",
    };
    Ok((run.status().to_string(), run.message(), origin.to_string()))
}

/// Write `dir/sweep.csv` from the finished members of the plan in `dir`
/// (`foamgrowth sweep collect`); returns `[(index, label, why)]` for each member
/// without a finished run (empty when all finished).
#[pyfunction]
fn collect(py: Python<'_>, dir: PathBuf) -> PyResult<Vec<(usize, String, String)>> {
    let p = Plan::open(&dir).map_err(plan_error)?;
    py.detach(|| {
        let got = sweep::collect(&p.sweep, &dir, false);
        let members: Vec<sweep::MemberRun> = got.iter().map(|(r, _)| r.clone()).collect();
        sweep::write_table(&p.sweep, &dir, &members).map_err(|e| e.to_string())?;
        Ok(got
            .into_iter()
            .filter_map(|(r, why)| why.map(|w| (r.info.index, r.info.label, w.to_string())))
            .collect())
    })
    .map_err(|e: String| OutputError::new_err(e))
}

/// The module.
#[pymodule]
fn _foamgrowth(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CaseError", m.py().get_type::<CaseError>())?;
    m.add("OutputError", m.py().get_type::<OutputError>())?;
    m.add_function(wrap_pyfunction!(toml_from_dict, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(plan_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(open_plan, m)?)?;
    m.add_function(wrap_pyfunction!(run_member, m)?)?;
    m.add_function(wrap_pyfunction!(collect, m)?)?;
    Ok(())
}
