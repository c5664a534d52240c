//! Linear algebra for `(I − γh J) z = b` with `J = T + U Vᵀ`, T tridiagonal.
//!
//! `B = I − γhT` is factored by the Thomas algorithm (no pivoting: in these
//! models B is diagonally dominant — relaxation and diffusion give T a
//! non-positive diagonal that dominates). The rank-r correction is handled by
//! the Woodbury identity
//!
//! ```text
//! (B − U′Vᵀ)⁻¹ b = B⁻¹b + Z S⁻¹ Vᵀ B⁻¹ b,   U′ = γhU,  Z = B⁻¹U′,  S = I − Vᵀ Z,
//! ```
//!
//! with S (r × r, r ≤ a few dozen) factored by Gaussian elimination with
//! partial pivoting. faer is not used here: its dense LU is built for large
//! matrices and its sparse LU would see an arrowhead; both cost more than this
//! O(n r) solve, and the crate stays light for the 1-D models.

/// A tridiagonal matrix: `lower[i]` = `A[i][i−1]`, `diag[i]`, `upper[i]` = `A[i][i+1]`.
#[derive(Debug, Clone, Default)]
pub struct Tridiagonal {
    /// Sub-diagonal (`lower[0]` unused).
    pub lower: Vec<f64>,
    /// Diagonal.
    pub diag: Vec<f64>,
    /// Super-diagonal (`upper[n−1]` unused).
    pub upper: Vec<f64>,
}

impl Tridiagonal {
    /// Zero matrix of size n.
    pub fn zeros(n: usize) -> Self {
        Self {
            lower: vec![0.0; n],
            diag: vec![0.0; n],
            upper: vec![0.0; n],
        }
    }

    /// Size.
    pub fn len(&self) -> usize {
        self.diag.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.diag.is_empty()
    }

    /// `out = self · x`.
    pub fn mul(&self, x: &[f64], out: &mut [f64]) {
        let n = self.len();
        for i in 0..n {
            let mut v = self.diag[i] * x[i];
            if i > 0 {
                v += self.lower[i] * x[i - 1];
            }
            if i + 1 < n {
                v += self.upper[i] * x[i + 1];
            }
            out[i] = v;
        }
    }
}

/// LU factors of a tridiagonal matrix (Thomas algorithm).
#[derive(Debug, Clone, Default)]
pub struct TridiagonalLu {
    lower: Vec<f64>,
    /// Reciprocal pivots.
    inv_pivot: Vec<f64>,
    upper: Vec<f64>,
}

impl TridiagonalLu {
    /// Factor; `None` if a pivot vanishes or is not finite.
    pub fn factor(a: &Tridiagonal) -> Option<Self> {
        let n = a.len();
        let mut inv_pivot = vec![0.0; n];
        let mut lower = vec![0.0; n];
        for i in 0..n {
            let mut p = a.diag[i];
            if i > 0 {
                lower[i] = a.lower[i] * inv_pivot[i - 1];
                p -= lower[i] * a.upper[i - 1];
            }
            if p == 0.0 || !p.is_finite() {
                return None;
            }
            inv_pivot[i] = 1.0 / p;
        }
        Some(Self {
            lower,
            inv_pivot,
            upper: a.upper.clone(),
        })
    }

    /// Solve in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.inv_pivot.len();
        for i in 1..n {
            b[i] -= self.lower[i] * b[i - 1];
        }
        for i in (0..n).rev() {
            let mut v = b[i];
            if i + 1 < n {
                v -= self.upper[i] * b[i + 1];
            }
            b[i] = v * self.inv_pivot[i];
        }
    }
}

/// Dense LU with partial pivoting of a small square matrix (row-major).
#[derive(Debug, Clone, Default)]
pub struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    perm: Vec<usize>,
}

impl DenseLu {
    /// Factor an `n × n` matrix; `None` if singular to working precision.
    pub fn factor(mut a: Vec<f64>, n: usize) -> Option<Self> {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            let (p, pv) = (k..n)
                .map(|i| (i, a[i * n + k].abs()))
                .fold((k, -1.0), |b, c| if c.1 > b.1 { c } else { b });
            if pv <= 1e-300 * scale || !pv.is_finite() {
                return None;
            }
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
                perm.swap(k, p);
            }
            let inv = 1.0 / a[k * n + k];
            for i in k + 1..n {
                let m = a[i * n + k] * inv;
                a[i * n + k] = m;
                for j in k + 1..n {
                    a[i * n + j] -= m * a[k * n + j];
                }
            }
        }
        Some(Self { n, lu: a, perm })
    }

    /// Solve in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let mut x: Vec<f64> = self.perm.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            for j in 0..i {
                x[i] -= self.lu[i * n + j] * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in i + 1..n {
                x[i] -= self.lu[i * n + j] * x[j];
            }
            x[i] /= self.lu[i * n + i];
        }
        b[..n].copy_from_slice(&x);
    }
}

/// The Jacobian `J = T + U Vᵀ` (U is n × r column-major: column k contiguous;
/// Vᵀ is r × n row-major).
#[derive(Debug, Clone, Default)]
pub struct StructuredJacobian {
    /// Tridiagonal part `∂φ/∂y|_g`.
    pub t: Tridiagonal,
    /// `∂φ/∂g`, column k at `u[k n .. (k+1) n]`.
    pub u: Vec<f64>,
    /// `∂g/∂y`, row k at `vt[k n .. (k+1) n]`.
    pub vt: Vec<f64>,
    /// r.
    pub rank: usize,
}

impl StructuredJacobian {
    /// `out = J x`.
    pub fn mul(&self, x: &[f64], out: &mut [f64]) {
        let n = self.t.len();
        self.t.mul(x, out);
        for k in 0..self.rank {
            let vx: f64 = self.vt[k * n..(k + 1) * n].iter().zip(x).map(|(a, b)| a * b).sum();
            if vx != 0.0 {
                for (o, u) in out.iter_mut().zip(&self.u[k * n..(k + 1) * n]) {
                    *o += u * vx;
                }
            }
        }
    }

    /// Factor `I − c J` for the stage solves.
    pub fn factor_shifted(&self, c: f64) -> Option<ShiftedSolver> {
        let n = self.t.len();
        let r = self.rank;
        let mut b = Tridiagonal::zeros(n);
        for i in 0..n {
            b.lower[i] = -c * self.t.lower[i];
            b.diag[i] = 1.0 - c * self.t.diag[i];
            b.upper[i] = -c * self.t.upper[i];
        }
        let lu = TridiagonalLu::factor(&b)?;
        let mut z = vec![0.0; n * r];
        for k in 0..r {
            let col = &mut z[k * n..(k + 1) * n];
            for (zi, ui) in col.iter_mut().zip(&self.u[k * n..(k + 1) * n]) {
                *zi = c * ui;
            }
            lu.solve(col);
        }
        let mut s = vec![0.0; r * r];
        for i in 0..r {
            for k in 0..r {
                let d: f64 = self.vt[i * n..(i + 1) * n]
                    .iter()
                    .zip(&z[k * n..(k + 1) * n])
                    .map(|(a, b)| a * b)
                    .sum();
                s[i * r + k] = if i == k { 1.0 } else { 0.0 } - d;
            }
        }
        let s_lu = if r > 0 { Some(DenseLu::factor(s, r)?) } else { None };
        Some(ShiftedSolver { lu, z, s_lu, n, r })
    }
}

/// Factored `I − cJ`.
#[derive(Debug, Clone)]
pub struct ShiftedSolver {
    lu: TridiagonalLu,
    z: Vec<f64>,
    s_lu: Option<DenseLu>,
    n: usize,
    r: usize,
}

impl ShiftedSolver {
    /// Solve `(I − cJ) x = b` in place; `vt` must be the Jacobian's Vᵀ.
    pub fn solve(&self, vt: &[f64], b: &mut [f64]) {
        let (n, r) = (self.n, self.r);
        self.lu.solve(b);
        if let Some(s) = &self.s_lu {
            let mut w: Vec<f64> = (0..r)
                .map(|k| vt[k * n..(k + 1) * n].iter().zip(b.iter()).map(|(a, c)| a * c).sum())
                .collect();
            s.solve(&mut w);
            for k in 0..r {
                if w[k] != 0.0 {
                    for (bi, zi) in b.iter_mut().zip(&self.z[k * n..(k + 1) * n]) {
                        *bi += zi * w[k];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense reference: (I − cJ) as a full matrix.
    fn dense(j: &StructuredJacobian, c: f64) -> Vec<f64> {
        let n = j.t.len();
        let mut m = vec![0.0; n * n];
        let mut e = vec![0.0; n];
        let mut col = vec![0.0; n];
        for k in 0..n {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[k] = 1.0;
            j.mul(&e, &mut col);
            for i in 0..n {
                m[i * n + k] = if i == k { 1.0 } else { 0.0 } - c * col[i];
            }
        }
        m
    }

    #[test]
    fn woodbury_solve_matches_dense_lu() {
        let n = 9;
        let r = 3;
        let mut t = Tridiagonal::zeros(n);
        for i in 0..n {
            t.diag[i] = -2.0 - i as f64 * 0.3;
            t.lower[i] = if i > 0 { 0.7 } else { 0.0 };
            t.upper[i] = if i + 1 < n { 0.4 + 0.1 * i as f64 } else { 0.0 };
        }
        let u: Vec<f64> = (0..n * r).map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.3).collect();
        let vt: Vec<f64> = (0..n * r).map(|i| ((i * 5 % 13) as f64 - 6.0) * 0.2).collect();
        let j = StructuredJacobian {
            t,
            u,
            vt: vt.clone(),
            rank: r,
        };
        let c = 0.37;
        let solver = j.factor_shifted(c).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let mut x = b.clone();
        solver.solve(&vt, &mut x);
        let m = dense(&j, c);
        let lu = DenseLu::factor(m.clone(), n).unwrap();
        let mut x_ref = b.clone();
        lu.solve(&mut x_ref);
        for i in 0..n {
            assert!((x[i] - x_ref[i]).abs() < 1e-12, "{i}: {} vs {}", x[i], x_ref[i]);
        }
        // Residual check against the dense matrix.
        for i in 0..n {
            let ax: f64 = (0..n).map(|k| m[i * n + k] * x[k]).sum();
            assert!((ax - b[i]).abs() < 1e-12);
        }
    }
}
