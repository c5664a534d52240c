//! Isometries of the plane `x ↦ m x + t`, built from reflections.
//!
//! The reflection in the line `n·x = h` is `R x = x − 2 (n·x − h) n / |n|²`: linear part
//! `I − 2 n nᵀ/|n|²` (orthogonal, determinant −1) and translation `2 h n / |n|²`. Products
//! of reflections ([`Affine::after`]) are the images of a cell under its mirror group.
//!
//! Fields carried to an image transform by the linear part `m` alone, whatever the
//! translation: a polar vector as `v ↦ m v` ([`Affine::apply_vector`]), a symmetric
//! tensor as `A ↦ m A mᵀ` ([`Affine::apply_sym_tensor`]), a scalar unchanged.

use super::Point;

/// An isometry of the plane `x ↦ m x + t` (here a product of reflections: `m` orthogonal,
/// determinant ±1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    /// The linear part, row-major.
    pub m: [[f64; 2]; 2],
    /// The translation.
    pub t: [f64; 2],
}

impl Affine {
    /// The identity.
    pub const IDENTITY: Affine = Affine {
        m: [[1.0, 0.0], [0.0, 1.0]],
        t: [0.0, 0.0],
    };

    /// The reflection in the line `n·x = h` (`line = [n_x, n_y, h]`, n ≠ 0):
    /// `x ↦ x − 2 (n·x − h) n / |n|²`.
    pub fn reflection(line: [f64; 3]) -> Self {
        let [a, b, h] = line;
        let s = 2.0 / (a * a + b * b);
        Affine {
            m: [[1.0 - s * a * a, -s * a * b], [-s * a * b, 1.0 - s * b * b]],
            t: [s * h * a, s * h * b],
        }
    }

    /// The reflection in the line through `p` and `q` (p ≠ q), from its unit direction
    /// `d`: linear part `2 d dᵀ − I`, translation `p − m p` (so `p` is fixed).
    pub fn reflection_through(p: Point, q: Point) -> Self {
        let l = (q[0] - p[0]).hypot(q[1] - p[1]);
        let d = [(q[0] - p[0]) / l, (q[1] - p[1]) / l];
        let m = [
            [2.0 * d[0] * d[0] - 1.0, 2.0 * d[0] * d[1]],
            [2.0 * d[0] * d[1], 2.0 * d[1] * d[1] - 1.0],
        ];
        let mp = [m[0][0] * p[0] + m[0][1] * p[1], m[1][0] * p[0] + m[1][1] * p[1]];
        Affine {
            m,
            t: [p[0] - mp[0], p[1] - mp[1]],
        }
    }

    /// The image of `p`.
    pub fn apply(&self, p: Point) -> Point {
        [
            self.m[0][0] * p[0] + self.m[0][1] * p[1] + self.t[0],
            self.m[1][0] * p[0] + self.m[1][1] * p[1] + self.t[1],
        ]
    }

    /// The image of a polar vector (a displacement, a velocity relative to the moving
    /// frame of the map): `m v`, without the translation.
    pub fn apply_vector(&self, v: Point) -> Point {
        [
            self.m[0][0] * v[0] + self.m[0][1] * v[1],
            self.m[1][0] * v[0] + self.m[1][1] * v[1],
        ]
    }

    /// The image `m A mᵀ` of the symmetric tensor `A = [[xx, xy], [xy, yy]]`, given and
    /// returned as `[xx, xy, yy]`.
    pub fn apply_sym_tensor(&self, a: [f64; 3]) -> [f64; 3] {
        let m = &self.m;
        let [xx, xy, yy] = a;
        // (m A) row by row, then (m A) mᵀ.
        let ma = [
            [m[0][0] * xx + m[0][1] * xy, m[0][0] * xy + m[0][1] * yy],
            [m[1][0] * xx + m[1][1] * xy, m[1][0] * xy + m[1][1] * yy],
        ];
        [
            ma[0][0] * m[0][0] + ma[0][1] * m[0][1],
            ma[0][0] * m[1][0] + ma[0][1] * m[1][1],
            ma[1][0] * m[1][0] + ma[1][1] * m[1][1],
        ]
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn after(&self, other: &Affine) -> Affine {
        let (a, b) = (&self.m, &other.m);
        Affine {
            m: [
                [
                    a[0][0] * b[0][0] + a[0][1] * b[1][0],
                    a[0][0] * b[0][1] + a[0][1] * b[1][1],
                ],
                [
                    a[1][0] * b[0][0] + a[1][1] * b[1][0],
                    a[1][0] * b[0][1] + a[1][1] * b[1][1],
                ],
            ],
            t: self.apply(other.t),
        }
    }

    /// The inverse of an isometry (`m` orthogonal): `x ↦ mᵀ (x − t)`.
    pub fn inverse_isometry(&self) -> Affine {
        let m = [[self.m[0][0], self.m[1][0]], [self.m[0][1], self.m[1][1]]];
        let t = [
            -(m[0][0] * self.t[0] + m[0][1] * self.t[1]),
            -(m[1][0] * self.t[0] + m[1][1] * self.t[1]),
        ];
        Affine { m, t }
    }

    /// Determinant of the linear part: +1 for rotations and translations, −1 for reflections.
    pub fn det(&self) -> f64 {
        self.m[0][0] * self.m[1][1] - self.m[0][1] * self.m[1][0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::dist;

    #[test]
    fn reflections_fix_their_line_and_are_involutions() {
        // The line 3x + 4y = 10 through p = (2, 1) and q = (−2, 4).
        let (p, q) = ([2.0, 1.0], [-2.0, 4.0]);
        for r in [Affine::reflection([3.0, 4.0, 10.0]), Affine::reflection_through(p, q)] {
            assert!(dist(r.apply(p), p) < 1e-14 && dist(r.apply(q), q) < 1e-14);
            let x = [0.3, -1.7];
            assert!(dist(r.after(&r).apply(x), x) < 1e-14);
            assert!((r.det() + 1.0).abs() < 1e-15);
            // The normal (3, 4)/5 flips, the direction (−4, 3)/5 stays.
            let n = r.apply_vector([0.6, 0.8]);
            assert!(dist(n, [-0.6, -0.8]) < 1e-15);
            assert!(dist(r.apply_vector([-0.8, 0.6]), [-0.8, 0.6]) < 1e-15);
            // The midpoint of x and its image lies on the line.
            let y = r.apply(x);
            assert!((3.0 * 0.5 * (x[0] + y[0]) + 4.0 * 0.5 * (x[1] + y[1]) - 10.0).abs() < 1e-13);
        }
    }

    #[test]
    fn a_tensor_transforms_as_m_a_mt() {
        // A rotation by θ (two reflections) turns the principal axes of A by θ, and any
        // isometry keeps the trace and the determinant.
        let th = 0.4f64;
        let r1 = Affine::reflection([0.0, 1.0, 0.0]);
        let r2 = Affine::reflection([-(0.5 * th).sin(), (0.5 * th).cos(), 0.0]);
        let rot = r2.after(&r1);
        assert!(dist(rot.apply([1.0, 0.0]), [th.cos(), th.sin()]) < 1e-15);
        let a = rot.apply_sym_tensor([3.0, 0.0, 1.0]);
        let (c, s) = (th.cos(), th.sin());
        let expect = [3.0 * c * c + s * s, 2.0 * c * s, 3.0 * s * s + c * c];
        for k in 0..3 {
            assert!((a[k] - expect[k]).abs() < 1e-14, "{a:?} vs {expect:?}");
        }
        let b = [2.0, 0.7, 0.5];
        for g in [r1, r2, rot, Affine::reflection([1.0, 2.0, 3.0])] {
            let bb = g.apply_sym_tensor(b);
            assert!((bb[0] + bb[2] - 2.5).abs() < 1e-14);
            assert!((bb[0] * bb[2] - bb[1] * bb[1] - (1.0 - 0.49)).abs() < 1e-14);
        }
    }
}
