//! Lattices of the plane: a parallelogram cell, lattice coordinates, reduction into the
//! cell and nearest images.
//!
//! A lattice is spanned by two vectors L1, L2 with `L1 × L2 ≠ 0`. A point x has lattice
//! coordinates (s, t) with `x = s L1 + t L2`; the *fundamental cell* is the half-open
//! parallelogram `0 ≤ s, t < 1`. Every point has one image in it,
//! `x = reduce(x) + i L1 + j L2` with integers (i, j): the integer *shift* of the point.
//! The nearest image of a vector d is `d − i L1 − j L2` of smallest length; it is found by
//! rounding the lattice coordinates and looking at the 3 × 3 shifts around, which is exact
//! for reduced bases (angle between the vectors in [60°, 120°]) and a good guess otherwise.

use super::Point;

/// The shifts `[i, j]` of the 3 × 3 block of images of a cell, i, j ∈ {−1, 0, 1}: the cell
/// itself first, then the eight neighbours row by row.
pub const IMAGES_3X3: [[i32; 2]; 9] = [
    [0, 0],
    [-1, -1],
    [0, -1],
    [1, -1],
    [-1, 0],
    [1, 0],
    [-1, 1],
    [0, 1],
    [1, 1],
];

/// A lattice spanned by `l1` and `l2`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lattice {
    /// First lattice vector L1.
    pub l1: Point,
    /// Second lattice vector L2.
    pub l2: Point,
}

impl Lattice {
    /// The lattice of `l1`, `l2`; an error (naming the vector and its value) if a component is
    /// not finite or the vectors are (nearly) parallel: `|L1 × L2| ≤ 1e-12 |L1| |L2|`.
    pub fn new(l1: Point, l2: Point) -> Result<Self, String> {
        for (name, v) in [("L1", l1), ("L2", l2)] {
            if !(v[0].is_finite() && v[1].is_finite()) {
                return Err(format!("lattice vector {name} = {v:?}: allowed is a finite vector"));
            }
        }
        let cross = l1[0] * l2[1] - l1[1] * l2[0];
        let scale = l1[0].hypot(l1[1]) * l2[0].hypot(l2[1]);
        if cross.is_nan() || cross.abs() <= 1e-12 * scale {
            return Err(format!(
                "lattice L1 = {l1:?}, L2 = {l2:?} is degenerate (L1 × L2 = {cross:e}): allowed are two \
                 non-parallel, non-zero vectors"
            ));
        }
        Ok(Self { l1, l2 })
    }

    /// The components `[L1x, L1y, L2x, L2y]` (the periodic cell's frame in a 2-D run).
    pub fn components(&self) -> [f64; 4] {
        [self.l1[0], self.l1[1], self.l2[0], self.l2[1]]
    }

    /// `L1 × L2` (positive when L2 is counter-clockwise from L1).
    pub fn cross(&self) -> f64 {
        self.l1[0] * self.l2[1] - self.l1[1] * self.l2[0]
    }

    /// The area of the cell, `|L1 × L2|`.
    pub fn area(&self) -> f64 {
        self.cross().abs()
    }

    /// `s L1 + t L2`.
    pub fn at(&self, c: [f64; 2]) -> Point {
        [
            c[0] * self.l1[0] + c[1] * self.l2[0],
            c[0] * self.l1[1] + c[1] * self.l2[1],
        ]
    }

    /// The lattice vector `i L1 + j L2`.
    pub fn shift(&self, s: [i32; 2]) -> Point {
        self.at([f64::from(s[0]), f64::from(s[1])])
    }

    /// `p + i L1 + j L2`.
    pub fn shifted(&self, p: Point, s: [i32; 2]) -> Point {
        let v = self.shift(s);
        [p[0] + v[0], p[1] + v[1]]
    }

    /// Lattice coordinates (s, t) of `p`: `p = s L1 + t L2`.
    pub fn coordinates(&self, p: Point) -> [f64; 2] {
        let c = self.cross();
        [
            (p[0] * self.l2[1] - p[1] * self.l2[0]) / c,
            (self.l1[0] * p[1] - self.l1[1] * p[0]) / c,
        ]
    }

    /// The image of `p` in the fundamental cell and its shift: `p = image + i L1 + j L2`,
    /// with the lattice coordinates of the image in `[0, 1)` (to rounding).
    pub fn reduce(&self, p: Point) -> (Point, [i32; 2]) {
        let c = self.coordinates(p);
        let k = [c[0].floor() as i32, c[1].floor() as i32];
        let v = self.shift(k);
        ([p[0] - v[0], p[1] - v[1]], k)
    }

    /// The nearest image of the vector `d`: `(d − i L1 − j L2, [i, j])` of smallest length
    /// (ties broken by the first shift met in a fixed order).
    pub fn nearest_image(&self, d: Point) -> (Point, [i32; 2]) {
        let c = self.coordinates(d);
        let k0 = [c[0].round() as i32, c[1].round() as i32];
        let mut best = (d, k0, f64::INFINITY);
        for dj in -1..=1 {
            for di in -1..=1 {
                let k = [k0[0] + di, k0[1] + dj];
                let v = self.shift(k);
                let e = [d[0] - v[0], d[1] - v[1]];
                let n = e[0] * e[0] + e[1] * e[1];
                if n < best.2 {
                    best = (e, k, n);
                }
            }
        }
        (best.0, best.1)
    }

    /// Length of the shortest non-zero lattice vector.
    pub fn shortest(&self) -> f64 {
        let (mut best, z) = (f64::INFINITY, self.nearest_image([0.0; 2]).1);
        for j in -2..=2 {
            for i in -2..=2 {
                if [i, j] != [0, 0] {
                    let v = self.shift([z[0] + i, z[1] + j]);
                    best = best.min(v[0].hypot(v[1]));
                }
            }
        }
        best
    }

    /// The smaller of the cell's two heights, `|L1 × L2| / max(|L1|, |L2|)`.
    pub fn min_height(&self) -> f64 {
        self.area() / self.l1[0].hypot(self.l1[1]).max(self.l2[0].hypot(self.l2[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_and_nearest_images() {
        let l = Lattice::new([1.0, 0.0], [0.4, 0.9]).unwrap();
        assert!((l.area() - 0.9).abs() < 1e-15);
        let p = [3.3, -1.7];
        let (q, k) = l.reduce(p);
        let c = l.coordinates(q);
        assert!((0.0..1.0).contains(&c[0]) && (0.0..1.0).contains(&c[1]), "{c:?}");
        let back = l.shifted(q, k);
        assert!((back[0] - p[0]).abs() < 1e-14 && (back[1] - p[1]).abs() < 1e-14);
        // The nearest image of L1 + small is the small vector.
        let (e, k) = l.nearest_image([1.05, 0.02]);
        assert_eq!(k, [1, 0]);
        assert!((e[0] - 0.05).abs() < 1e-14 && (e[1] - 0.02).abs() < 1e-14);
        assert!((l.shortest() - 0.9f64.hypot(0.4).min(1.0)).abs() < 1e-14);
        assert!((l.min_height() - 0.9).abs() < 1e-15);
    }

    #[test]
    fn bad_lattices_are_errors_naming_the_vector() {
        assert!(Lattice::new([f64::NAN, 0.0], [0.0, 1.0]).unwrap_err().contains("L1"));
        assert!(
            Lattice::new([1.0, 0.0], [0.0, f64::INFINITY])
                .unwrap_err()
                .contains("L2")
        );
        assert!(Lattice::new([1.0, 0.0], [2.0, 0.0]).unwrap_err().contains("degenerate"));
        assert!(Lattice::new([0.0, 0.0], [0.0, 1.0]).unwrap_err().contains("degenerate"));
    }
}
