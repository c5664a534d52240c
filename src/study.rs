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

use crate::model::{Collect, RunStatus};
use crate::radial::{Case, Numerics};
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
pub fn run_levels(case: &Case, base: &Numerics, levels: &[Level], quantities: &[String]) -> Result<Vec<LevelResult>, String> {
    levels
        .par_iter()
        .map(|&level| {
            let num = Numerics { cells: level.cells, rtol: level.rtol, atol: base.atol * level.rtol / base.rtol, ..base.clone() };
            let mut sink = Collect::default();
            let out = case.run(&num, &mut sink).map_err(|e| e.to_string())?;
            let ok = matches!(out.status, RunStatus::Completed);
            let values = quantities
                .iter()
                .map(|q| out.final_value(q).ok_or_else(|| format!("no column `{q}`; columns are {:?}", out.columns)))
                .map(|v| v.map(|v| if ok { v } else { f64::NAN }))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(LevelResult { level, values, steps: out.solver.steps })
        })
        .collect()
}

/// Observed order from three successive values with refinement ratio `ratio`;
/// `None` when the differences vanish to round-off or do not shrink.
pub fn observed_order(q1: f64, q2: f64, q3: f64, ratio: f64) -> Option<f64> {
    let (d1, d2) = ((q1 - q2).abs(), (q2 - q3).abs());
    let scale = q3.abs().max(1e-300);
    if d1 <= 1e-14 * scale || d2 <= 1e-14 * scale {
        return None;
    }
    Some((d1 / d2).ln() / ratio.ln())
}

/// Richardson extrapolation of the two finest values for order `p`.
pub fn richardson(q2: f64, q3: f64, p: f64, ratio: f64) -> f64 {
    q3 + (q3 - q2) / (ratio.powf(p) - 1.0)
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
