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

/// `λ_max − λ_min = 2 √(((xx − yy)/2)² + xy²)`, without cancellation.
pub fn eigenvalue_difference(a: &Sym2) -> f64 {
    2.0 * (0.5 * a[0] - 0.5 * a[2]).hypot(a[1])
}

/// The largest [`eigenvalue_difference`] over a set of tensors (0 for none): the height of
/// the stress peak of a configuration-tensor field.
pub fn peak_eigenvalue_difference(a: &[Sym2]) -> f64 {
    a.iter().map(eigenvalue_difference).fold(0.0, f64::max)
}

/// Matrix logarithm of a symmetric positive definite tensor, `None` if `a` is not SPD (or
/// not finite).
///
/// With `m` the mean and `±r` the deviations of the eigenvalues,
/// `log A = ℓ I + g (A − m I)` where `ℓ = ½ log(λ_min λ_max)` and
/// `g = (log λ_max − log λ_min)/(2r) = atanh(r/m)/r` (→ `1/m` as `r → 0`): no eigenvectors
/// and nothing singular at isotropy. `atanh` is used while `r/m < 1/2`, where the difference
/// of logarithms would cancel; beyond, the logarithms of the accurate eigenvalues.
pub fn log_spd(a: &Sym2) -> Option<Sym2> {
    let (lo, hi) = eigenvalues(a);
    if !(lo > 0.0 && hi.is_finite()) {
        return None;
    }
    let m = 0.5 * a[0] + 0.5 * a[2];
    let half = 0.5 * a[0] - 0.5 * a[2];
    let r = half.hypot(a[1]);
    let (ll, lh) = (lo.ln(), hi.ln());
    let x = r / m;
    let g = if x < 1e-8 {
        1.0 / m
    } else if x < 0.5 {
        x.atanh() / r
    } else {
        (lh - ll) / (2.0 * r)
    };
    let l = 0.5 * (ll + lh);
    Some([l + g * half, g * a[1], l - g * half])
}

/// Matrix exponential of a symmetric tensor: with `ℓ` the mean and `±r` the deviations of
/// the eigenvalues of `L`, `exp L = e^ℓ (cosh r I + (sinh r / r)(L − ℓ I))`, eigenvalues
/// `e^{ℓ ± r}`: SPD for every finite `L`. The inverse of [`log_spd`].
pub fn exp(l: &Sym2) -> Sym2 {
    let mean = 0.5 * l[0] + 0.5 * l[2];
    let half = 0.5 * l[0] - 0.5 * l[2];
    let r = half.hypot(l[1]);
    let s = if r < 1e-4 { 1.0 + r * r / 6.0 } else { r.sinh() / r };
    let (e, c) = (mean.exp(), r.cosh());
    [e * (c + s * half), e * s * l[1], e * (c - s * half)]
}

/// The congruence `G A Gᵀ` of a symmetric tensor by any 2 × 2 matrix `g`, packed: SPD
/// whenever `a` is and `g` is invertible.
pub fn congruence(g: &[[f64; 2]; 2], a: &Sym2) -> Sym2 {
    let t00 = g[0][0] * a[0] + g[0][1] * a[1];
    let t01 = g[0][0] * a[1] + g[0][1] * a[2];
    let t10 = g[1][0] * a[0] + g[1][1] * a[1];
    let t11 = g[1][0] * a[1] + g[1][1] * a[2];
    [
        t00 * g[0][0] + t01 * g[0][1],
        t00 * g[1][0] + t01 * g[1][1],
        t10 * g[1][0] + t11 * g[1][1],
    ]
}

/// The inverse of a 2 × 2 matrix (`None` when it is singular or not finite).
pub fn inverse(g: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    let inv = 1.0 / det;
    (det != 0.0 && inv.is_finite()).then(|| [[g[1][1] * inv, -g[0][1] * inv], [-g[1][0] * inv, g[0][0] * inv]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inverse of a 2 × 2 matrix times the matrix is the identity; a singular one has none.
    #[test]
    fn inverse_of_a_matrix_and_of_a_singular_one() {
        let g = [[1.3, -0.4], [2.1, 0.7]];
        let inv = inverse(&g).unwrap();
        for i in 0..2 {
            for j in 0..2 {
                let p: f64 = (0..2).map(|k| inv[i][k] * g[k][j]).sum();
                assert!((p - f64::from(u8::from(i == j))).abs() < 1e-15, "{i}{j}: {p}");
            }
        }
        assert!(inverse(&[[1.0, 2.0], [2.0, 4.0]]).is_none());
        assert!(inverse(&[[f64::NAN, 0.0], [0.0, 1.0]]).is_none());
    }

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

    #[test]
    fn log_and_exp_are_inverse_and_match_the_eigenvalues() {
        for &(l1, l2, th) in &[
            (1.0, 1.0, 0.0),
            (1.0, 1.0 + 1e-10, 0.4),
            (0.5, 2.0, 1.1),
            (1e-6, 40.0, 2.3),
            (3.0, 3.3, -0.7),
        ] {
            let a = rotated(l1, l2, th);
            let l = log_spd(&a).unwrap();
            // log A has the eigenvectors of A and eigenvalues log λ.
            // The rounding of the entries of `a` (relative 1e-16 of λ_max) moves log λ_min by
            // 1e-16 times the condition number.
            let want = rotated(f64::ln(l1), f64::ln(l2), th);
            let tol = 1e-13 + 1e-15 * l1.max(l2) / l1.min(l2);
            for c in 0..3 {
                assert!(
                    (l[c] - want[c]).abs() < tol * (1.0 + want[c].abs()),
                    "{a:?}: {l:?} vs {want:?}"
                );
            }
            let back = exp(&l);
            for c in 0..3 {
                assert!((back[c] - a[c]).abs() < 1e-13 * l1.max(l2), "{a:?}: {back:?}");
            }
        }
        assert_eq!(log_spd(&[1.0, 2.0, 1.0]), None, "indefinite");
        assert_eq!(log_spd(&[f64::NAN, 0.0, 1.0]), None);
        assert_eq!(exp(&[0.0, 0.0, 0.0]), IDENTITY);
        let a = rotated(0.2, 5.0, 0.9);
        assert!((eigenvalue_difference(&a) - 4.8).abs() < 1e-14);
        assert_eq!(peak_eigenvalue_difference(&[IDENTITY, a]), eigenvalue_difference(&a));
        assert_eq!(peak_eigenvalue_difference(&[]), 0.0);
    }
}
