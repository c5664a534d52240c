//! A discrete relaxation spectrum from oscillatory data: moduli `g_i ≥ 0` on fixed,
//! log-spaced relaxation times, fitted to G′(ω), G″(ω) by non-negative least squares
//! (Lawson & Hanson 1974, ch. 23).
//!
//! ```text
//! G′(ω) = Σ g_i (ωτ_i)²/(1 + (ωτ_i)²),     G″(ω) = Σ g_i ωτ_i/(1 + (ωτ_i)²)
//! ```
//!
//! The residual is relative (each row divided by its datum), so every decade of the
//! data weighs the same. The times are `per_decade` per decade from `1/ω_max` to
//! `1/ω_min` (the window the data can resolve); the number of modes is the user's choice
//! through `per_decade` — about one or two per decade is what the data of a window
//! determine (more make the problem ill-conditioned, and NNLS then zeroes some);
//! modes fitted to zero are dropped.

/// One oscillatory measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillatory {
    /// Angular frequency ω (rad/s), > 0.
    pub omega: f64,
    /// Storage modulus G′ (Pa), > 0.
    pub storage: f64,
    /// Loss modulus G″ (Pa), > 0.
    pub loss: f64,
}

/// A fitted spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// `(g_i, τ_i)`, every g_i > 0, τ increasing.
    pub modes: Vec<(f64, f64)>,
    /// Root-mean-square relative residual over the 2n data.
    pub rms_relative_error: f64,
}

/// `(G′, G″)` of the modes `(g_i, τ_i)` at ω.
pub fn moduli(modes: &[(f64, f64)], omega: f64) -> (f64, f64) {
    modes.iter().fold((0.0, 0.0), |(s, l), &(g, t)| {
        let x = omega * t;
        let d = 1.0 + x * x;
        (s + g * x * x / d, l + g * x / d)
    })
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Too few data, or a datum that is not positive and finite.
    #[error("invalid oscillatory data: {0}")]
    Data(String),
}

/// Fit `per_decade` (≥ 1) modes per decade to `data` (at least two frequencies).
pub fn fit(data: &[Oscillatory], per_decade: usize) -> Result<Fit, FitError> {
    if data.len() < 2 {
        return Err(FitError::Data(format!(
            "{} frequencies; at least 2 are needed",
            data.len()
        )));
    }
    for (i, d) in data.iter().enumerate() {
        for (name, v) in [("omega", d.omega), ("G'", d.storage), ("G''", d.loss)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(FitError::Data(format!(
                    "row {}: {name} = {v}, expected a finite number > 0",
                    i + 1
                )));
            }
        }
    }
    let (lo, hi) = data
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(d.omega), b.max(d.omega)));
    if hi <= lo {
        return Err(FitError::Data("every frequency is the same".into()));
    }
    let per = per_decade.max(1) as f64;
    let decades = (hi / lo).log10();
    let n = (decades * per).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|i| 10f64.powf(-hi.log10() + i as f64 / per)).collect();
    let m = 2 * data.len();
    let mut a = vec![0.0; m * n];
    let mut b = vec![1.0; m];
    for (r, d) in data.iter().enumerate() {
        for (c, &t) in times.iter().enumerate() {
            let (s, l) = moduli(&[(1.0, t)], d.omega);
            a[(2 * r) * n + c] = s / d.storage;
            a[(2 * r + 1) * n + c] = l / d.loss;
        }
        b[2 * r] = 1.0;
        b[2 * r + 1] = 1.0;
    }
    let g = nnls(&a, &b, m, n);
    let modes: Vec<(f64, f64)> = g
        .iter()
        .zip(&times)
        .filter(|(g, _)| **g > 0.0)
        .map(|(g, t)| (*g, *t))
        .collect();
    let sq: f64 = data
        .iter()
        .map(|d| {
            let (s, l) = moduli(&modes, d.omega);
            (s / d.storage - 1.0).powi(2) + (l / d.loss - 1.0).powi(2)
        })
        .sum();
    Ok(Fit {
        modes,
        rms_relative_error: (sq / m as f64).sqrt(),
    })
}

/// Least squares `min |A_P x_P − b|` over the columns `p` of the row-major `m × n` matrix
/// `a`, by Householder QR (columns scaled to unit norm first).
fn least_squares(a: &[f64], b: &[f64], m: usize, n: usize, p: &[usize]) -> Vec<f64> {
    let k = p.len();
    let mut q = vec![0.0; m * k];
    let mut scale = vec![1.0; k];
    for (j, &c) in p.iter().enumerate() {
        let norm = (0..m).map(|i| a[i * n + c].powi(2)).sum::<f64>().sqrt();
        scale[j] = if norm > 0.0 { 1.0 / norm } else { 1.0 };
        for i in 0..m {
            q[i * k + j] = a[i * n + c] * scale[j];
        }
    }
    let mut y = b.to_vec();
    for j in 0..k.min(m) {
        let norm = (j..m).map(|i| q[i * k + j].powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let alpha = if q[j * k + j] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (j..m).map(|i| q[i * k + j]).collect();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        if vv == 0.0 {
            continue;
        }
        for c in j..k {
            let dot: f64 = (j..m).map(|i| v[i - j] * q[i * k + c]).sum();
            let f = 2.0 * dot / vv;
            for i in j..m {
                q[i * k + c] -= f * v[i - j];
            }
        }
        let dot: f64 = (j..m).map(|i| v[i - j] * y[i]).sum();
        let f = 2.0 * dot / vv;
        for i in j..m {
            y[i] -= f * v[i - j];
        }
    }
    let mut x = vec![0.0; k];
    for j in (0..k.min(m)).rev() {
        let mut s = y[j];
        for c in j + 1..k {
            s -= q[j * k + c] * x[c];
        }
        let d = q[j * k + j];
        x[j] = if d.abs() > 1e-14 { s / d } else { 0.0 };
    }
    x.iter().zip(&scale).map(|(x, s)| x * s).collect()
}

/// Lawson–Hanson NNLS: `min |A x − b|` subject to `x ≥ 0` (row-major `m × n`).
pub fn nnls(a: &[f64], b: &[f64], m: usize, n: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let tol = 1e-12;
    for _outer in 0..3 * n + 10 {
        // Gradient w = Aᵀ(b − A x).
        let r: Vec<f64> = (0..m)
            .map(|i| b[i] - (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>())
            .collect();
        let w: Vec<f64> = (0..n).map(|j| (0..m).map(|i| a[i * n + j] * r[i]).sum()).collect();
        let candidate = (0..n).filter(|&j| !passive[j]).max_by(|&p, &q| w[p].total_cmp(&w[q]));
        let Some(t) = candidate.filter(|&j| w[j] > tol) else {
            break;
        };
        passive[t] = true;
        loop {
            let p: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
            let z = least_squares(a, b, m, n, &p);
            if z.iter().all(|v| *v > 0.0) {
                for (j, &c) in p.iter().enumerate() {
                    x[c] = z[j];
                }
                break;
            }
            // Step back to the boundary and release the columns that reach zero.
            let mut step = 1.0f64;
            for (j, &c) in p.iter().enumerate() {
                if z[j] <= 0.0 {
                    step = step.min(x[c] / (x[c] - z[j]));
                }
            }
            for (j, &c) in p.iter().enumerate() {
                x[c] += step * (z[j] - x[c]);
                if x[c] <= tol * x.iter().fold(0.0f64, |m, v| m.max(v.abs())) {
                    x[c] = 0.0;
                    passive[c] = false;
                }
            }
            if !passive.iter().any(|p| *p) {
                break;
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_the_modes_of_synthetic_data() {
        // Four modes on the decade grid of the data window: recovered to round-off.
        let truth = [(1e5, 1e-3), (3e4, 1e-2), (1e4, 1e-1), (2e3, 1.0), (5e2, 10.0)];
        let data: Vec<Oscillatory> = (0..=40)
            .map(|i| {
                let omega = 10f64.powf(-1.0 + i as f64 * 0.1);
                let (s, l) = moduli(&truth, omega);
                Oscillatory {
                    omega,
                    storage: s,
                    loss: l,
                }
            })
            .collect();
        // Data from ω = 0.1 to 1000: times from 1e-3 to 10, one per decade.
        let f = fit(&data, 1).unwrap();
        assert_eq!(f.modes.len(), truth.len(), "{:?}", f.modes);
        for ((g, t), (g0, t0)) in f.modes.iter().zip(&truth) {
            assert!((t / t0 - 1.0).abs() < 1e-12, "{t} vs {t0}");
            assert!((g / g0 - 1.0).abs() < 1e-6, "{g} vs {g0}");
        }
        assert!(f.rms_relative_error < 1e-8, "{}", f.rms_relative_error);
        // Two per decade: every fitted modulus non-negative, the data still fitted.
        let f2 = fit(&data, 2).unwrap();
        assert!(f2.modes.iter().all(|(g, _)| *g > 0.0));
        assert!(f2.rms_relative_error < 1e-6, "{}", f2.rms_relative_error);
    }

    #[test]
    fn nnls_is_non_negative_and_optimal() {
        // min |x − (1, −2)|, x ≥ 0 is (1, 0).
        let x = nnls(&[1.0, 0.0, 0.0, 1.0], &[1.0, -2.0], 2, 2);
        assert_eq!(x, vec![1.0, 0.0]);
        assert!(fit(&[], 1).is_err());
        let bad = [
            Oscillatory {
                omega: 1.0,
                storage: 1.0,
                loss: -1.0,
            },
            Oscillatory {
                omega: 2.0,
                storage: 1.0,
                loss: 1.0,
            },
        ];
        assert!(fit(&bad, 1).unwrap_err().to_string().contains("G''"));
    }
}
