//! The computed results of a plan, looked up the way the figures and claims ask:
//! by case file and sweep member (`fig5`, `beta=0.5`), by column, at a time.

use super::execute::Executed;
use super::plan::{CaseMember, CaseRuns, Plan, PlannedFigure};
use crate::model::{Collect, RunOutcome};
use std::path::PathBuf;

/// A plan and what its runs computed.
#[derive(Debug, Clone, Copy)]
pub struct Results<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// Its runs.
    pub executed: &'a Executed,
}

/// A lookup that failed: names what was asked for.
pub type Lookup<T> = Result<T, String>;

/// One time series of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Sample times.
    pub t: Vec<f64>,
    /// Values.
    pub v: Vec<f64>,
}

impl Curve {
    /// Linear interpolation at `t` (clamped to the ends).
    pub fn at(&self, t: f64) -> f64 {
        let n = self.t.len();
        if n == 0 {
            return f64::NAN;
        }
        if t <= self.t[0] {
            return self.v[0];
        }
        if t >= self.t[n - 1] {
            return self.v[n - 1];
        }
        let k = self.t.partition_point(|&s| s <= t);
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        self.v[k - 1] + w * (self.v[k] - self.v[k - 1])
    }

    /// The last value.
    pub fn last(&self) -> f64 {
        self.v.last().copied().unwrap_or(f64::NAN)
    }

    /// The first value.
    pub fn first(&self) -> f64 {
        self.v.first().copied().unwrap_or(f64::NAN)
    }

    /// Largest value and its time.
    pub fn max(&self) -> (f64, f64) {
        self.extreme(|a, b| a > b)
    }

    /// Smallest value and its time.
    pub fn min(&self) -> (f64, f64) {
        self.extreme(|a, b| a < b)
    }

    fn extreme(&self, better: impl Fn(f64, f64) -> bool) -> (f64, f64) {
        let mut best = (f64::NAN, f64::NAN);
        for (&t, &v) in self.t.iter().zip(&self.v) {
            if best.1.is_nan() || better(v, best.1) {
                best = (t, v);
            }
        }
        best
    }

    /// The part with `t0 <= t <= t1`.
    pub fn window(&self, t0: f64, t1: f64) -> Curve {
        let (t, v) = self
            .t
            .iter()
            .zip(&self.v)
            .filter(|(t, _)| (t0..=t1).contains(*t))
            .map(|(&t, &v)| (t, v))
            .unzip();
        Curve { t, v }
    }

    /// Pointwise combination with `other` (sampled at this curve's times).
    pub fn zip_with(&self, other: &Curve, f: impl Fn(f64, f64) -> f64) -> Curve {
        Curve {
            t: self.t.clone(),
            v: self.t.iter().zip(&self.v).map(|(&t, &v)| f(v, other.at(t))).collect(),
        }
    }
}

impl<'a> Results<'a> {
    /// The figure `id`.
    pub fn figure(&self, id: &str) -> Lookup<&'a PlannedFigure> {
        self.plan
            .figures
            .iter()
            .find(|f| f.figure.id == id)
            .ok_or_else(|| format!("figure `{id}` is not part of this run"))
    }

    /// The case file `stem` (of any figure).
    pub fn case(&self, stem: &str) -> Lookup<&'a CaseRuns> {
        self.plan
            .figures
            .iter()
            .flat_map(|f| &f.cases)
            .find(|c| c.stem == stem)
            .ok_or_else(|| format!("case `{stem}` is not part of this run"))
    }

    /// The member `label` of case `stem` (`""` for a single case).
    pub fn member(&self, stem: &str, label: &str) -> Lookup<&'a CaseMember> {
        self.case(stem)?
            .members
            .iter()
            .find(|m| m.label == label)
            .ok_or_else(|| format!("`{stem}` has no member `{label}`"))
    }

    /// The time series of run `run`, if it completed.
    pub fn run_series(&self, run: usize) -> Lookup<&'a Collect> {
        let r = &self.executed.runs[run];
        match &r.record {
            Ok(rec) if rec.completed() => Ok(&rec.series),
            _ => Err(format!(
                "run `{}` did not complete: {}",
                self.plan.runs[run].name,
                r.message()
            )),
        }
    }

    /// The outcome of run `run`, if it completed.
    pub fn run_outcome(&self, run: usize) -> Lookup<&'a RunOutcome> {
        let r = &self.executed.runs[run];
        match &r.record {
            Ok(rec) if rec.completed() => rec.outcome.as_ref().map_err(|e| e.to_string()),
            _ => Err(format!(
                "run `{}` did not complete: {}",
                self.plan.runs[run].name,
                r.message()
            )),
        }
    }

    /// The directory of the run behind member `label` of `stem`.
    pub fn run_dir(&self, stem: &str, label: &str) -> Lookup<PathBuf> {
        let m = self.member(stem, label)?;
        Ok(self.executed.runs[m.run].dir.clone())
    }

    /// Column `column` of member `label` of case `stem` against t.
    pub fn curve(&self, stem: &str, label: &str, column: &str) -> Lookup<Curve> {
        let m = self.member(stem, label)?;
        let s = self.run_series(m.run)?;
        let v = s
            .column(column)
            .ok_or_else(|| format!("`{stem}/{label}` has no column `{column}`"))?;
        Ok(Curve { t: s.t.clone(), v })
    }

    /// The final value of `column` of member `label` of `stem`.
    pub fn final_value(&self, stem: &str, label: &str, column: &str) -> Lookup<f64> {
        let m = self.member(stem, label)?;
        self.run_outcome(m.run)?
            .final_value(column)
            .ok_or_else(|| format!("`{stem}/{label}` has no final `{column}`"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_interpolate_and_find_extremes() {
        let c = Curve {
            t: vec![0.0, 1.0, 2.0, 4.0],
            v: vec![1.0, 3.0, 2.0, 0.0],
        };
        assert_eq!(c.at(0.5), 2.0);
        assert_eq!(c.at(3.0), 1.0);
        assert_eq!(c.at(-1.0), 1.0);
        assert_eq!(c.at(9.0), 0.0);
        assert_eq!(c.max(), (1.0, 3.0));
        assert_eq!(c.min(), (4.0, 0.0));
        assert_eq!(c.window(0.5, 2.0).t, vec![1.0, 2.0]);
        let d = c.zip_with(&c, |a, b| a - b);
        assert!(d.v.iter().all(|&x| x == 0.0));
    }
}
