//! Convergence studies: run a case at a sequence of resolutions and measure
//! how a result converges — the evidence behind every number in `docs/`.
//!
//! For a quantity `q_h` computed at grid spacings `h, h/ρ, h/ρ², …` the
//! observed order from three successive levels is
//!
//! ```text
//! p = ln(|q₁ − q₂| / |q₂ − q₃|) / ln ρ,
//! ```
//!
//! and Richardson extrapolation `q₃ + (q₃ − q₂)/(ρᵖ − 1)` estimates the limit.
//! Tolerance studies use the same formulas with ρ the ratio of successive
//! tolerances (the "order" is then the exponent of the error in rtol, ≈ 1
//! for a well-behaved error control).

use crate::case::Case;
use crate::model::numerics::Numerics;
use crate::model::{Collect, RunStatus};
use rayon::prelude::*;
use serde::Serialize;

/// One resolution of a study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Level {
    /// Cells per bubble.
    pub cells: usize,
    /// Relative tolerance.
    pub rtol: f64,
}

/// The result of one level: the final values of the requested columns.
#[derive(Debug, Clone, Serialize)]
pub struct LevelResult {
    /// Resolution.
    pub level: Level,
    /// Final value of each requested quantity (NaN if the run failed).
    pub values: Vec<f64>,
    /// Accepted steps.
    pub steps: usize,
}

/// Run `case` at each level (in parallel) and collect the final values of `quantities`.
pub fn run_levels(
    case: &Case,
    base: &Numerics,
    levels: &[Level],
    quantities: &[String],
) -> Result<Vec<LevelResult>, String> {
    levels
        .par_iter()
        .map(|&level| {
            let num = Numerics {
                cells: level.cells,
                rtol: level.rtol,
                atol: base.atol * level.rtol / base.rtol,
                ..base.clone()
            };
            let mut sink = Collect::default();
            let out = case.run(&num, &mut sink).map_err(|e| e.to_string())?;
            let ok = matches!(out.status, RunStatus::Completed);
            let values = quantities
                .iter()
                .map(|q| {
                    out.final_value(q)
                        .ok_or_else(|| format!("no column `{q}`; columns are {:?}", out.columns))
                })
                .map(|v| v.map(|v| if ok { v } else { f64::NAN }))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(LevelResult {
                level,
                values,
                steps: out.solver.steps,
            })
        })
        .collect()
}

/// Changes smaller than this, relative to the value, are round-off: no order is measured.
pub const ROUND_OFF: f64 = 1e-12;

/// Observed order from three successive values with refinement ratio `ratio`;
/// `None` when the differences are at round-off level ([`ROUND_OFF`]).
pub fn observed_order(q1: f64, q2: f64, q3: f64, ratio: f64) -> Option<f64> {
    let (d1, d2) = ((q1 - q2).abs(), (q2 - q3).abs());
    let scale = q3.abs().max(1e-300);
    if d1 <= ROUND_OFF * scale || d2 <= ROUND_OFF * scale {
        return None;
    }
    Some((d1 / d2).ln() / ratio.ln())
}

/// Richardson extrapolation of the two finest values for order `p`.
pub fn richardson(q2: f64, q3: f64, p: f64, ratio: f64) -> f64 {
    q3 + (q3 - q2) / (ratio.powf(p) - 1.0)
}

/// One Markdown table for the studies of many sweep members: per member the
/// finest grid value, the last change and observed order, the Richardson
/// limit, and the tolerance errors against the tightest tolerance. All
/// reports must come from the same levels.
pub fn sweep_markdown(labels: &[&str], reports: &[Result<ConvergenceReport, String>]) -> String {
    let Some(first) = reports.iter().find_map(|r| r.as_ref().ok()) else {
        return "every member failed\n".into();
    };
    let cells: Vec<String> = first.grid.iter().map(|l| l.level.cells.to_string()).collect();
    let rtols: Vec<f64> = first.tolerance.iter().map(|l| l.level.rtol).collect();
    let n = cells.len();
    let loose: Vec<String> = rtols[..rtols.len() - 1].iter().map(|r| format!("{r:e}")).collect();
    let mut text = format!(
        "Grid study at rtol = {:e} ({} cells); tolerance study with the case's cells, reference rtol = {:e}.\n\n\
         | member | quantity | value ({} cells) | change {}→{} cells | observed order | Richardson limit | difference from reference at rtol = {} |\n\
         |---|---|---:|---:|---:|---:|---:|\n",
        first.grid[0].level.rtol,
        cells.join(", "),
        rtols[rtols.len() - 1],
        cells[n - 1],
        cells[n - 2],
        cells[n - 1],
        loose.join(" / "),
    );
    for (label, r) in labels.iter().zip(reports) {
        match r {
            Ok(r) => {
                let g = ConvergenceReport::values(&r.grid);
                let t = ConvergenceReport::values(&r.tolerance);
                let reference = t[t.len() - 1];
                let order = r
                    .grid_orders()
                    .last()
                    .copied()
                    .flatten()
                    .map_or("round-off".into(), |p| format!("{p:.2}"));
                let limit = r.grid_limit().map_or("–".into(), |v| format!("{v:.10}"));
                let tol: Vec<String> = t[..t.len() - 1]
                    .iter()
                    .map(|v| format!("{:.1e}", (v - reference).abs()))
                    .collect();
                text += &format!(
                    "| {label} | `{}` | {:.10} | {:.2e} | {order} | {limit} | {} |\n",
                    r.quantity,
                    g[n - 1],
                    (g[n - 1] - g[n - 2]).abs(),
                    tol.join(" / ")
                );
            }
            Err(e) => text += &format!("| {label} | | failed: {e} | | | | |\n"),
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_extrapolation_of_a_known_sequence() {
        // q_h = 2 + 3 h², h = 1, 1/2, 1/4.
        let q = [5.0, 2.75, 2.1875];
        let p = observed_order(q[0], q[1], q[2], 2.0).unwrap();
        assert!((p - 2.0).abs() < 1e-12);
        assert!((richardson(q[1], q[2], p, 2.0) - 2.0).abs() < 1e-12);
        assert!(observed_order(1.0, 1.0, 1.0, 2.0).is_none());
    }
}

/// A grid study (fixed rtol, cells doubling) and a tolerance study (fixed
/// cells, rtol decreasing) of one quantity of one case.
#[derive(Debug, Clone, Serialize)]
pub struct ConvergenceReport {
    /// Name of the studied column (final value).
    pub quantity: String,
    /// Grid levels, coarse to fine.
    pub grid: Vec<LevelResult>,
    /// Tolerance levels, loose to tight.
    pub tolerance: Vec<LevelResult>,
}

impl ConvergenceReport {
    /// Run both studies. `cells` should double from level to level.
    pub fn run(
        case: &Case,
        base: &Numerics,
        quantity: &str,
        cells: &[usize],
        grid_rtol: f64,
        rtols: &[f64],
        tol_cells: usize,
    ) -> Result<Self, String> {
        let q = [quantity.to_string()];
        let grid_levels: Vec<Level> = cells
            .iter()
            .map(|&c| Level {
                cells: c,
                rtol: grid_rtol,
            })
            .collect();
        let tol_levels: Vec<Level> = rtols
            .iter()
            .map(|&r| Level {
                cells: tol_cells,
                rtol: r,
            })
            .collect();
        Ok(Self {
            quantity: quantity.to_string(),
            grid: run_levels(case, base, &grid_levels, &q)?,
            tolerance: run_levels(case, base, &tol_levels, &q)?,
        })
    }

    fn values(levels: &[LevelResult]) -> Vec<f64> {
        levels.iter().map(|l| l.values[0]).collect()
    }

    /// Observed grid orders (one per triple of successive levels).
    pub fn grid_orders(&self) -> Vec<Option<f64>> {
        let v = Self::values(&self.grid);
        v.windows(3).map(|w| observed_order(w[0], w[1], w[2], 2.0)).collect()
    }

    /// Richardson estimate of the grid limit from the three finest levels
    /// (`None` if their order cannot be measured).
    pub fn grid_limit(&self) -> Option<f64> {
        let v = Self::values(&self.grid);
        if v.len() < 3 {
            return None;
        }
        let n = v.len();
        let p = observed_order(v[n - 3], v[n - 2], v[n - 1], 2.0)?;
        Some(richardson(v[n - 2], v[n - 1], p, 2.0))
    }

    /// Markdown tables of both studies.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let g = Self::values(&self.grid);
        let orders = self.grid_orders();
        s += &format!(
            "Grid study of `{}` at rtol = {:e}:\n\n| cells | value | change from previous | observed order | steps |\n|---:|---:|---:|---:|---:|\n",
            self.quantity,
            self.grid.first().map_or(f64::NAN, |l| l.level.rtol)
        );
        for (i, l) in self.grid.iter().enumerate() {
            let change = if i > 0 {
                format!("{:.3e}", (g[i] - g[i - 1]).abs())
            } else {
                "".into()
            };
            let order = if i >= 2 {
                orders[i - 2].map_or("–".into(), |p| format!("{p:.2}"))
            } else {
                "".into()
            };
            s += &format!(
                "| {} | {:.12} | {} | {} | {} |\n",
                l.level.cells, g[i], change, order, l.steps
            );
        }
        if let Some(lim) = self.grid_limit() {
            s += &format!("\nRichardson limit: {lim:.12}\n");
        }
        let t = Self::values(&self.tolerance);
        let reference = t.last().copied().unwrap_or(f64::NAN);
        s += &format!(
            "\nTolerance study of `{}` with {} cells (reference: the tightest rtol):\n\n| rtol | value | difference from reference | steps |\n|---:|---:|---:|---:|\n",
            self.quantity,
            self.tolerance.first().map_or(0, |l| l.level.cells)
        );
        for (i, l) in self.tolerance.iter().enumerate() {
            s += &format!(
                "| {:e} | {:.12} | {:.3e} | {} |\n",
                l.level.rtol,
                t[i],
                (t[i] - reference).abs(),
                l.steps
            );
        }
        s
    }
}
