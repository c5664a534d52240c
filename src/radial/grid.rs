//! Lagrangian grids in the volume coordinate `x` (fluid volume or area between
//! the bubble surface and a material point).
//!
//! Faces sit at `x_i = ℓ (e^{η_i} − 1)` with `η` uniform: cells grow
//! geometrically away from the bubble, from width ≈ ℓΔη at the surface. The
//! natural scale of the stretch field is the bubble size itself (a material
//! point at `x` is stretched by `λ^d = (s + x)/(s₀ + x)`), so ℓ = s₀ makes the
//! grid uniform in `ln(s₀ + x)`; a smaller ℓ clusters cells at the surface for
//! the concentration boundary layer of the shell model. For unbounded fluid the
//! grid ends at `x_max` and the tail `x > x_max` is closed analytically.

/// A 1-D Lagrangian grid of finite-volume cells.
#[derive(Debug, Clone, PartialEq)]
pub struct LagrangianGrid {
    /// Cell faces, `faces[0] = 0`, ascending; `len = cells + 1`.
    pub faces: Vec<f64>,
    /// Cell centres (midpoints in η).
    pub centres: Vec<f64>,
    /// True when the fluid extends beyond the last face to infinity.
    pub unbounded: bool,
}

impl LagrangianGrid {
    /// `cells` cells on `[0, extent]` with clustering length `scale`; for
    /// `unbounded`, `extent` is where the resolved grid ends.
    pub fn new(cells: usize, scale: f64, extent: f64, unbounded: bool) -> Self {
        let eta_max = (extent / scale).ln_1p();
        let d = eta_max / cells as f64;
        let faces: Vec<f64> = (0..=cells)
            .map(|i| {
                if i == cells {
                    extent
                } else {
                    scale * (d * i as f64).exp_m1()
                }
            })
            .collect();
        let centres = (0..cells).map(|i| scale * (d * (i as f64 + 0.5)).exp_m1()).collect();
        Self {
            faces,
            centres,
            unbounded,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// Cell widths Δx_j.
    pub fn widths(&self) -> Vec<f64> {
        self.faces.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// Weights `w_j(s)` with `∫₀^X f(x)/(x + s) dx ≈ Σ_j w_j f_j` for `f_j` the
    /// cell values: `w_j = ln((x_{j+½} + s)/(x_{j−½} + s))`, exact for piecewise
    /// constant f. For unbounded fluid the last weight also carries the tail,
    /// closed with the far-field decay `f ∝ 1/(x + s)` of a small stretch:
    /// `∫_{x_max}^∞ f_M (x_M + s)/(x + s)² dx = f_M (x_M + s)/(x_max + s)`.
    pub fn inverse_distance_weights(&self, s: f64, w: &mut [f64]) {
        let mut lo = s.ln();
        for j in 0..self.len() {
            let hi = (self.faces[j + 1] + s).ln();
            w[j] = hi - lo;
            lo = hi;
        }
        if self.unbounded {
            let m = self.len() - 1;
            w[m] += (self.centres[m] + s) / (self.faces[m + 1] + s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_span_the_fluid_and_centres_lie_inside() {
        let g = LagrangianGrid::new(32, 0.5, 40.0, false);
        assert_eq!(g.faces[0], 0.0);
        assert!((g.faces[32] - 40.0).abs() < 1e-12);
        assert!((g.widths().iter().sum::<f64>() - 40.0).abs() < 1e-12);
        for j in 0..32 {
            assert!(g.faces[j] < g.centres[j] && g.centres[j] < g.faces[j + 1]);
        }
    }

    #[test]
    fn weights_integrate_smooth_functions_at_second_order() {
        // ∫₀^∞ x/(x+s)^3 dx = 1/(2s), i.e. f = x/(x+s)² with far-field decay ∝ 1/x.
        let s = 2.0;
        let exact = 1.0 / (2.0 * s);
        let mut errs = vec![];
        for &m in &[32, 64, 128] {
            let g = LagrangianGrid::new(m, s, 1e4 * s, true);
            let mut w = vec![0.0; m];
            g.inverse_distance_weights(s, &mut w);
            let q: f64 = (0..m).map(|j| w[j] * g.centres[j] / (g.centres[j] + s).powi(2)).sum();
            errs.push((q - exact).abs() / exact);
        }
        let p = (errs[1] / errs[2]).log2();
        assert!(errs[2] < 1e-3 && p > 1.8, "errors {errs:?}, order {p}");
    }
}
