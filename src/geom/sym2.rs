//! Symmetric 2 × 2 tensors packed as `[xx, xy, yy]`: the one copy of their storage,
//! determinant and eigenvalues.
//!
//! The eigenvalues of `[[a, b], [b, c]]` are `m ± r` with `m = (a + c)/2` and
//! `r = √(((a − c)/2)² + b²)`. Written that way the one of the same sign as `m` (`m + r`
//! when `m ≥ 0`) is a sum of terms of one sign and is accurate to a few ulps, and so is
//! `r`, even when the eigenvalues are nearly equal (`(a − c)` is then exact). The other
//! one, `m − r`, loses everything to cancellation when it is tiny against the first (a
//! strongly stretched configuration tensor has `λ_min/λ_max` far below 1e-16). It is
//! taken instead from the product of the eigenvalues, `λ_min = det/λ_max`, with the
//! determinant `ac − b²` evaluated by Kahan's fused-multiply-add scheme, which is
//! accurate to a few ulps of its own value whatever the cancellation. So both
//! eigenvalues carry a small *relative* error, and the sign of the smaller one (the
//! positive-definiteness test) is decided correctly.

/// A symmetric 2 × 2 tensor stored as (xx, xy, yy).
pub type Sym2 = [f64; 3];

/// The identity.
pub const IDENTITY: Sym2 = [1.0, 0.0, 1.0];

/// Full matrix of a packed symmetric tensor.
pub fn unpack(a: &Sym2) -> [[f64; 2]; 2] {
    [[a[0], a[1]], [a[1], a[2]]]
}

/// `xx·yy − xy²`, accurate to a few ulps of the result (Kahan's scheme: the rounding error
/// of `xy²` is recovered exactly by a fused multiply-add and added back).
pub fn det(a: &Sym2) -> f64 {
    let w = a[1] * a[1];
    let err = (-a[1]).mul_add(a[1], w); // w − xy², exactly
    a[0].mul_add(a[2], -w) + err
}

/// Eigenvalues (smaller, larger), each with a small relative error (see the module doc).
pub fn eigenvalues(a: &Sym2) -> (f64, f64) {
    let m = 0.5 * a[0] + 0.5 * a[2];
    let r = (0.5 * a[0] - 0.5 * a[2]).hypot(a[1]);
    if m >= 0.0 {
        let hi = m + r;
        if hi == 0.0 {
            return (0.0, 0.0);
        }
        let lo = det(a) / hi;
        (lo.min(hi), hi)
    } else {
        let lo = m - r;
        let hi = det(a) / lo;
        (lo, hi.max(lo))
    }
}

/// The smaller eigenvalue (the positive-definiteness margin).
pub fn min_eigenvalue(a: &Sym2) -> f64 {
    eigenvalues(a).0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `R diag(l1, l2) Rᵀ` for the rotation by `theta`.
    fn rotated(l1: f64, l2: f64, theta: f64) -> Sym2 {
        let (s, c) = theta.sin_cos();
        [c * c * l1 + s * s * l2, c * s * (l1 - l2), s * s * l1 + c * c * l2]
    }

    #[test]
    fn eigenvalues_of_diagonal_and_rotated_tensors() {
        assert_eq!(eigenvalues(&IDENTITY), (1.0, 1.0));
        assert_eq!(eigenvalues(&[3.0, 0.0, -2.0]), (-2.0, 3.0));
        assert_eq!(eigenvalues(&[0.0, 0.0, 0.0]), (0.0, 0.0));
        // Trace and determinant are reproduced.
        for &(l1, l2, th) in &[
            (0.3, 7.0, 0.4),
            (-1.0, 2.0, 1.1),
            (-5.0, -0.5, 2.0),
            (1.0, 1.0 + 1e-9, 0.7),
        ] {
            let a = rotated(l1, l2, th);
            let (lo, hi) = eigenvalues(&a);
            assert!(lo <= hi);
            assert!(
                (lo - l1.min(l2)).abs() < 1e-14 * l1.abs().max(l2.abs()),
                "{l1} {l2}: {lo}"
            );
            assert!(
                (hi - l1.max(l2)).abs() < 1e-14 * l1.abs().max(l2.abs()),
                "{l1} {l2}: {hi}"
            );
            assert!((lo + hi - a[0] - a[2]).abs() < 1e-14 * (a[0].abs() + a[2].abs()));
        }
    }

    #[test]
    fn the_smaller_eigenvalue_keeps_its_relative_accuracy() {
        // λ_min/λ_max = 1e-20 in the coordinate frame: m − r would give 0 or a negative number.
        let a = [1e10, 0.0, 1e-10];
        let (lo, hi) = eigenvalues(&a);
        assert_eq!((lo, hi), (1e-10, 1e10));
        // Rotated by 45°: eigenvalues 2e8 and 2 exactly, though xx·yy and xy² are not
        // representable.
        let a = [1e8 + 1.0, 1e8 - 1.0, 1e8 + 1.0];
        let (lo, hi) = eigenvalues(&a);
        assert_eq!(hi, 2e8);
        assert!((lo - 2.0).abs() < 1e-15, "{lo}");
        // λ_min/λ_max = 1e-18 with an off-diagonal entry: m − r rounds to 0.
        let a: Sym2 = [1.0, 1e-9, 2e-18];
        let m = 0.5 * (a[0] + a[2]);
        assert_eq!(m - (0.25 * (a[0] - a[2]).powi(2) + a[1] * a[1]).sqrt(), 0.0);
        let exact = a[2] - a[1] * a[1]; // det/λ_max, λ_max = 1 + O(1e-18)
        let (lo, _) = eigenvalues(&a);
        assert!((lo - exact).abs() <= 4e-16 * exact, "{lo} vs {exact}");
        // Kahan's determinant against exact integer arithmetic.
        let a = [94906267.0, 94906266.0, 94906265.0]; // xx·yy − xy² = −1
        assert_eq!(det(&a), -1.0);
        assert_eq!(a[0] * a[2] - a[1] * a[1], 0.0, "the naive form cancels to 0 here");
        let (lo, hi) = eigenvalues(&a);
        assert!(lo < 0.0 && (lo * hi + 1.0).abs() < 1e-15, "{lo} {hi}");
    }

    #[test]
    fn nearly_equal_eigenvalues_do_not_cancel() {
        let a = rotated(1.0, 1.0 + 1e-12, 0.3);
        let (lo, hi) = eigenvalues(&a);
        assert!(((hi - lo) - 1e-12).abs() < 1e-15, "{}", hi - lo);
    }

    #[test]
    fn unpack_is_symmetric() {
        assert_eq!(unpack(&[1.0, 2.0, 3.0]), [[1.0, 2.0], [2.0, 3.0]]);
        assert_eq!(min_eigenvalue(&[2.0, 0.0, 5.0]), 2.0);
    }
}
