//! Reusing a finished run instead of running it again: `--resume` of a single run and
//! of each sweep member. A run is reused only if its directory proves it: the summary of
//! a finished run of exactly this input, and the time series it describes, unchanged
//! since it was written. Anything else ([`NotReusable`], which names the file and the
//! reason) is run again.

use crate::io::case::CaseFile;
use crate::io::output::{Origin, RunRecord, SUMMARY_FILE, TIMESERIES_FILE, de_f64, format_f64};
use crate::model::{Collect, RunOutcome};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a directory holds no run that [`load_completed`] may reuse.
/// Every variant names the file concerned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotReusable {
    /// No `summary.json`: the member never ran, or was stopped before the end.
    #[error("`{}` does not exist", path.display())]
    Missing {
        /// The summary file.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    #[error("reading `{}`: {why}", path.display())]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        why: String,
    },
    /// `summary.json` is not JSON, or not a summary as written by `foamgrowth run`.
    #[error("`{}` is not a valid run summary: {why}", path.display())]
    Corrupt {
        /// The summary file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The recorded run did not complete (`failed`, `error` or `panic`): it is run again.
    #[error("`{}` records a run that did not complete (status `{status}`)", path.display())]
    NotCompleted {
        /// The summary file.
        path: PathBuf,
        /// The recorded status.
        status: String,
    },
    /// The recorded run was made by other numerical methods
    /// ([`crate::model::NUMERICS_REVISION`]).
    #[error("`{}` records results of other numerics (`numerics_revision` {found:?}, this program's is {:?})", path.display(), crate::model::NUMERICS_REVISION)]
    OtherNumerics {
        /// The summary file.
        path: PathBuf,
        /// The recorded revision (empty when there is none).
        found: String,
    },
    /// The recorded run is of a different input (the case file changed).
    #[error("`{}` records a different input: `input.{field}` is not the member's", path.display())]
    InputDiffers {
        /// The summary file.
        path: PathBuf,
        /// `case` or `numerics`.
        field: &'static str,
    },
    /// The time series was needed but `timeseries.csv` is missing, unreadable
    /// or does not end at the recorded final state.
    #[error("`{}`: {why}", path.display())]
    Series {
        /// The time-series file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

impl NotReusable {
    /// A short description of the kind of reason, for counts (`no summary.json`, `input changed`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            NotReusable::Missing { .. } => "no summary.json",
            NotReusable::Unreadable { .. } => "unreadable files",
            NotReusable::Corrupt { .. } => "invalid summary.json",
            NotReusable::NotCompleted { .. } => "not completed",
            NotReusable::OtherNumerics { .. } => "other numerics",
            NotReusable::InputDiffers { .. } => "input changed",
            NotReusable::Series { .. } => "unusable timeseries.csv",
        }
    }
}

/// The run of `case` already in `dir`, if it may be reused instead of run again:
/// `dir/summary.json` records a finished run (completed, or ended by a stated physical
/// event such as every bubble dissolving) of this program's numerical methods
/// ([`crate::model::NUMERICS_REVISION`]) whose `input.case` and `input.numerics` are
/// exactly those of `case` (compared as JSON, numbers exactly), and `dir/timeseries.csv`
/// is intact: its SHA-256 is the one the summary recorded, and it reads back as numbers
/// ending at the recorded final state. With `with_series` the time series is returned
/// too (otherwise it is left empty). Never panics, whatever the files hold.
pub fn load_completed(case: &CaseFile, dir: &Path, with_series: bool) -> Result<RunRecord, NotReusable> {
    let path = dir.join(SUMMARY_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(NotReusable::Missing { path }),
        Err(e) => {
            return Err(NotReusable::Unreadable {
                path,
                why: e.to_string(),
            });
        }
    };
    let corrupt = |why: String| NotReusable::Corrupt {
        path: path.clone(),
        why,
    };
    let summary: serde_json::Value = serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
    let status = summary
        .get("status")
        .and_then(serde_json::Value::as_str)
        .ok_or_else(|| corrupt("no `status` string".into()))?;
    if !matches!(status, "completed" | "dissolved") {
        return Err(NotReusable::NotCompleted {
            path,
            status: status.to_string(),
        });
    }
    let input = summary
        .get("input")
        .filter(|i| i.is_object())
        .ok_or_else(|| corrupt("no `input` object".into()))?;
    if !same_json(input.get("case"), &crate::case::NamedCase(&case.case)) {
        return Err(NotReusable::InputDiffers { path, field: "case" });
    }
    if !same_json(input.get("numerics"), &case.numerics) {
        return Err(NotReusable::InputDiffers {
            path,
            field: "numerics",
        });
    }
    let outcome = summary
        .get("outcome")
        .ok_or_else(|| corrupt("no `outcome`".into()))
        .and_then(|o| RunOutcome::deserialize(o).map_err(|e| corrupt(format!("`outcome`: {e}"))))?;
    if outcome.status.name() != status {
        return Err(corrupt(format!(
            "`status` is {status} but `outcome.status` is {}",
            outcome.status.name()
        )));
    }
    if outcome.final_values.len() != outcome.columns.len() {
        return Err(corrupt(format!(
            "`outcome` has {} final values for {} columns",
            outcome.final_values.len(),
            outcome.columns.len()
        )));
    }
    let wall_time_s = summary
        .get("wall_time_s")
        .ok_or_else(|| corrupt("no `wall_time_s`".into()))
        .and_then(|w| de_f64(w).map_err(|e| corrupt(format!("`wall_time_s`: {e}"))))?;
    let csv_path = dir.join(TIMESERIES_FILE);
    let series_err = |why: String| NotReusable::Series {
        path: csv_path.clone(),
        why,
    };
    let bytes = std::fs::read(&csv_path).map_err(|e| series_err(e.to_string()))?;
    if let Some(recorded) = summary.pointer("/files/timeseries.csv/sha256").and_then(|v| v.as_str())
        && crate::io::output::sha256_hex(&bytes) != recorded
    {
        return Err(series_err(
            "its SHA-256 differs from the one summary.json recorded: the file changed after the run wrote it".into(),
        ));
    }
    let si: Vec<String> = crate::io::units::si_columns(case, &outcome.columns)
        .into_iter()
        .map(|c| c.name)
        .collect();
    let series = read_series(&bytes, &outcome, &si).map_err(series_err)?;
    // Last: a sound record of other numerics is not reused (a broken one is reported as
    // broken first).
    let numerics = summary.get("numerics_revision").and_then(serde_json::Value::as_str);
    if numerics != Some(crate::model::NUMERICS_REVISION) {
        return Err(NotReusable::OtherNumerics {
            path,
            found: numerics.unwrap_or_default().to_string(),
        });
    }
    Ok(RunRecord {
        outcome: Ok(outcome),
        series: if with_series { series } else { Collect::default() },
        wall_time_s,
        dir: dir.to_path_buf(),
        origin: Origin::Reused,
    })
}

/// True when `stored` is `value` serialized as `summary.json` serializes it
/// (the text is parsed back, so both sides go through the same JSON reading).
fn same_json<T: serde::Serialize>(stored: Option<&serde_json::Value>, value: &T) -> bool {
    let current = crate::io::output::to_json_pretty(value)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    matches!((stored, current), (Some(s), Some(c)) if *s == c)
}

/// Read a `timeseries.csv` written by [`crate::io::output::CsvObserver`] for a run whose
/// outcome is `outcome`: the header must be `t` and its columns, every cell a
/// number (or empty: a value that is undefined, read as NaN), and the last row the final
/// time and values.
fn read_series(bytes: &[u8], outcome: &RunOutcome, si: &[String]) -> Result<Collect, String> {
    let mut reader = csv::Reader::from_reader(bytes);
    let header = reader.headers().map_err(|e| e.to_string())?.clone();
    let expected: Vec<&str> = std::iter::once("t")
        .chain(outcome.columns.iter().map(String::as_str))
        .chain(si.iter().map(String::as_str))
        .collect();
    if !header.iter().eq(expected.iter().copied()) {
        return Err(format!(
            "the header `{}` is not `{}`",
            header.iter().collect::<Vec<_>>().join(","),
            expected.join(",")
        ));
    }
    let mut series = Collect {
        columns: expected[1..].iter().map(|c| c.to_string()).collect(),
        ..Collect::default()
    };
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| e.to_string())?;
        let mut row = Vec::with_capacity(record.len());
        for cell in &record {
            let x =
                match cell.trim() {
                    "" => f64::NAN,
                    c => c.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        format!("line {}: `{}` is not a number", i + 2, crate::io::case::shorten(c, 40))
                    })?,
                };
            row.push(x);
        }
        if row.len() != expected.len() {
            return Err(format!(
                "line {}: {} cells for {} columns",
                i + 2,
                row.len(),
                expected.len()
            ));
        }
        series.t.push(row[0]);
        row.remove(0);
        series.rows.push(row);
    }
    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
    let ends_at_final = series.t.last().is_some_and(|&t| same(t, outcome.t_final))
        && series.rows.last().is_some_and(|r| {
            r.len() >= outcome.final_values.len() && r.iter().zip(&outcome.final_values).all(|(&a, &b)| same(a, b))
        });
    if !ends_at_final {
        return Err(format!(
            "it does not end at the final state of the summary (t = {}); the run was probably interrupted",
            format_f64(outcome.t_final)
        ));
    }
    Ok(series)
}
