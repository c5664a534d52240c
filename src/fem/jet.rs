//! Second-order jets in two variables: automatic first and second derivatives.
//!
//! Manufactured solutions need the body force `−∇·σ(u, P, A)`, i.e. second derivatives
//! of the chosen fields. Writing them by hand is where manufactured-solution tests go
//! wrong; a [`Jet`] carries value, gradient and Hessian through `+ − × ÷`, `sin`, `cos`,
//! `exp` exactly (forward-mode, second order), so the source terms are exact to
//! round-off for any formula.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Value, gradient and Hessian of a function of (x, y) at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// f.
    pub v: f64,
    /// ∇f.
    pub g: [f64; 2],
    /// ∇∇f (symmetric).
    pub h: [[f64; 2]; 2],
}

impl Jet {
    /// A constant.
    pub fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; 2],
            h: [[0.0; 2]; 2],
        }
    }

    /// The coordinate functions x and y at point `p`.
    pub fn variables(p: [f64; 2]) -> (Self, Self) {
        let mut x = Self::constant(p[0]);
        x.g[0] = 1.0;
        let mut y = Self::constant(p[1]);
        y.g[1] = 1.0;
        (x, y)
    }

    /// Apply a scalar function with derivatives `f0, f1, f2` at `self.v` (chain rule).
    fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut r = Self::constant(f0);
        for a in 0..2 {
            r.g[a] = f1 * self.g[a];
            for b in 0..2 {
                r.h[a][b] = f1 * self.h[a][b] + f2 * self.g[a] * self.g[b];
            }
        }
        r
    }

    /// sin.
    pub fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }

    /// cos.
    pub fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }

    /// exp.
    pub fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e, e)
    }

    /// Laplacian.
    pub fn laplacian(&self) -> f64 {
        self.h[0][0] + self.h[1][1]
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        let mut r = self;
        r.v += o.v;
        for a in 0..2 {
            r.g[a] += o.g[a];
            for b in 0..2 {
                r.h[a][b] += o.h[a][b];
            }
        }
        r
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        self * -1.0
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        self + (-o)
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        let mut r = Jet::constant(self.v * o.v);
        for a in 0..2 {
            r.g[a] = self.g[a] * o.v + self.v * o.g[a];
            for b in 0..2 {
                r.h[a][b] = self.h[a][b] * o.v + self.g[a] * o.g[b] + self.g[b] * o.g[a] + self.v * o.h[a][b];
            }
        }
        r
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        let inv = o.chain(1.0 / o.v, -1.0 / (o.v * o.v), 2.0 / (o.v * o.v * o.v));
        self * inv
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    fn add(self, c: f64) -> Jet {
        let mut r = self;
        r.v += c;
        r
    }
}

impl Sub<f64> for Jet {
    type Output = Jet;
    fn sub(self, c: f64) -> Jet {
        self + (-c)
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, c: f64) -> Jet {
        let mut r = self;
        r.v *= c;
        for a in 0..2 {
            r.g[a] *= c;
            for b in 0..2 {
                r.h[a][b] *= c;
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let f = |p: [f64; 2]| {
            let (x, y) = Jet::variables(p);
            (x * y).sin() * (y * 0.5).exp() / (x * x + 2.0) + x.cos() * 3.0
        };
        let p = [0.7, -0.4];
        let j = f(p);
        let h = 1e-4;
        for a in 0..2 {
            let mut pp = p;
            let mut pm = p;
            pp[a] += h;
            pm[a] -= h;
            let fd = (f(pp).v - f(pm).v) / (2.0 * h);
            assert!((fd - j.g[a]).abs() < 1e-7, "grad {a}: {fd} vs {}", j.g[a]);
            for b in 0..2 {
                let fdh = (f(pp).g[b] - f(pm).g[b]) / (2.0 * h);
                assert!((fdh - j.h[a][b]).abs() < 1e-7, "hess {a}{b}");
            }
        }
        assert!((j.h[0][1] - j.h[1][0]).abs() < 1e-13);
    }
}
