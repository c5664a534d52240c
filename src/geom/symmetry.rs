//! The reflection group of a kaleidoscopic cell: for the hex unit cell, the wallpaper
//! group p6mm of the periodic foam.
//!
//! The cell is the 30°–60°–90° triangle F = O1 O2 A (O1 the origin, centre of bubble 1;
//! O2 = (L, 0), centre of bubble 2; A the right angle), and its three straight sides lie on
//! mirror lines of the periodic foam. Let `R_k x = x − 2 (n_k·x − h_k) n_k / |n_k|²` be the
//! reflection in mirror k (`n_k·x = h_k`). The R_k generate the wallpaper group p6mm, and
//! since the angles of F are π/6, π/3 and π/2 — each π over an integer — F is a fundamental
//! domain of it (a kaleidoscope): the images g(F), g ∈ G, tile the plane without
//! overlapping, and each image triangle belongs to exactly one g. The image across side k
//! of g(F) is g R_k(F), because side k of g(F) is g of side k of F and the reflection in
//! it is g R_k g⁻¹. [`images`] therefore finds the images meeting a window in two steps:
//!
//! * a walk from F to the chamber of the window centre p: while `q = g⁻¹ p` lies outside F,
//!   beyond its side k, step `g ← g R_k`. Each step crosses one of the finitely many mirror
//!   lines that separate the current chamber from p and never crosses back, so the walk
//!   ends in the chamber containing p;
//! * a breadth-first search from there: the neighbours `g R_k` of every image found that
//!   meet the window are added, each once (an image is known by its centroid). The images
//!   meeting a convex window are connected through sides, or through vertices inside the
//!   window, around which all the images meeting there are met, so none is missed.
//!
//! At O1 twelve images meet (angle π/6: the six-fold axis, six mirrors), at O2 six (π/3:
//! three-fold), at A four (π/2: two-fold). The images of O1 and O2 together are the
//! triangular lattice of spacing L: O1's form its sublattice of spacing √3 L (bubble 1),
//! O2's the honeycomb around them (bubble 2, twice as frequent).
//!
//! [`near_images`] is the small set a local computation needs instead: the identity, the
//! reflection in each mirror and the products of two different ones (the neighbourhood of
//! the cell across each side and around each corner, as `fem::remesh` uses for the film
//! thickness across mirrors).

use super::{Affine, Point, bbox, cross3, dist};
use std::collections::VecDeque;

/// The first three lines (callers check there are three).
fn lines_of(mirrors: &[[f64; 3]]) -> [[f64; 3]; 3] {
    std::array::from_fn(|k| mirrors.get(k).copied().unwrap_or([f64::NAN; 3]))
}

/// The triangle bounded by three mirror lines `[n_x, n_y, h]`: vertex k is where lines
/// k+1 and k+2 meet (so it lies opposite side k). An error unless there are exactly three
/// finite lines with non-zero normals meeting in a triangle whose angles are each π over
/// an integer (30°–60°–90°, 45°–45°–90° or 60°–60°–60°), the condition for its reflections
/// to tile the plane.
pub fn fundamental_triangle(mirrors: &[[f64; 3]]) -> Result<[[f64; 2]; 3], String> {
    if mirrors.len() != 3 {
        return Err(format!("{} mirror lines, not the 3 sides of a cell", mirrors.len()));
    }
    let lines = lines_of(mirrors);
    if lines.iter().flatten().any(|v| !v.is_finite()) || lines.iter().any(|l| l[0] == 0.0 && l[1] == 0.0) {
        return Err(format!("mirror lines {lines:?} are not finite lines"));
    }
    let meet = |a: [f64; 3], b: [f64; 3]| {
        let d = a[0] * b[1] - a[1] * b[0];
        let scale = a[0].hypot(a[1]) * b[0].hypot(b[1]);
        (d.abs() > 1e-9 * scale).then(|| [(a[2] * b[1] - a[1] * b[2]) / d, (a[0] * b[2] - a[2] * b[0]) / d])
    };
    let mut tri = [[0.0; 2]; 3];
    for k in 0..3 {
        tri[k] = meet(lines[(k + 1) % 3], lines[(k + 2) % 3])
            .ok_or_else(|| format!("mirror lines {} and {} are parallel", (k + 1) % 3, (k + 2) % 3))?;
    }
    let area2 = cross3(tri[0], tri[1], tri[2]);
    let diam = (0..3).map(|k| dist(tri[k], tri[(k + 1) % 3])).fold(0.0, f64::max);
    if area2.is_nan() || area2.abs() <= 1e-12 * diam * diam {
        return Err("the mirror lines meet in a point, not a triangle".into());
    }
    for k in 0..3 {
        let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
        let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
        let angle = (u[0] * v[1] - u[1] * v[0]).abs().atan2(u[0] * v[0] + u[1] * v[1]);
        let n = std::f64::consts::PI / angle;
        if (n - n.round()).abs() > 1e-6 * n {
            return Err(format!(
                "the cell's angle at ({:.4}, {:.4}) is {:.4}°, not 180° over an integer: its mirror images do not tile the plane",
                a[0],
                a[1],
                angle.to_degrees()
            ));
        }
    }
    Ok(tri)
}

/// Whether the closed triangle `t` meets the closed box `(lo, hi)` (to `eps`): no
/// separating axis among the box's axes and the triangle's edge normals.
fn triangle_meets_box(t: &[[f64; 2]; 3], (lo, hi): ([f64; 2], [f64; 2]), eps: f64) -> bool {
    let (tlo, thi) = bbox(t.iter().copied());
    if (0..2).any(|d| thi[d] < lo[d] - eps || tlo[d] > hi[d] + eps) {
        return false;
    }
    let orient = cross3(t[0], t[1], t[2]).signum();
    let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let len = dist(a, b);
        // Positive on the inner side of edge (a, b).
        let side = |p: [f64; 2]| orient * cross3(a, b, p) / len;
        if corners.iter().all(|&c| side(c) < -eps) {
            return false;
        }
    }
    true
}

/// Every image g(F) of the cell triangle F (bounded by `mirrors`) under the reflection
/// group the mirrors generate that meets the closed axis-aligned window `(min, max)`,
/// each once, as the map g (module docs: a walk to the window centre, then a
/// breadth-first search). The first is the image containing the window centre.
///
/// If `mirrors` do not bound a kaleidoscopic triangle ([`fundamental_triangle`]) there
/// is no foam to draw and only the identity is returned; a window with a non-finite or
/// reversed corner gives none. The number of images is capped at four times the number of
/// triangles the window's area holds plus 64.
pub fn images(mirrors: &[[f64; 3]], window: ([f64; 2], [f64; 2])) -> Vec<Affine> {
    let Ok(tri) = fundamental_triangle(mirrors) else {
        return vec![Affine::IDENTITY];
    };
    let (lo, hi) = window;
    if !(lo.iter().chain(&hi).all(|v| v.is_finite()) && lo[0] <= hi[0] && lo[1] <= hi[1]) {
        return vec![];
    }
    let gens: Vec<Affine> = mirrors.iter().map(|&l| Affine::reflection(l)).collect();
    let centroid = [
        (tri[0][0] + tri[1][0] + tri[2][0]) / 3.0,
        (tri[0][1] + tri[1][1] + tri[2][1]) / 3.0,
    ];
    // Side k as [a, b, h, s]: s (a x + b y − h) is the distance to it, positive inside F.
    let sides = lines_of(mirrors).map(|[a, b, h]| {
        let s = (a * centroid[0] + b * centroid[1] - h).signum() / a.hypot(b);
        [a, b, h, s]
    });
    let inside = |k: usize, p: [f64; 2]| {
        let [a, b, h, s] = sides[k];
        s * (a * p[0] + b * p[1] - h)
    };
    let diam = (0..3).map(|k| dist(tri[k], tri[(k + 1) % 3])).fold(0.0, f64::max);
    let eps = 1e-9 * diam;
    // Walk to the chamber of the window centre.
    let target = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let mut g = Affine::IDENTITY;
    let far = dist(target, centroid) / diam;
    for _ in 0..(100.0 + 20.0 * far.min(1e7)) as usize {
        let q = g.inverse_isometry().apply(target);
        let (k, d) = (0..3)
            .map(|k| (k, inside(k, q)))
            .fold((0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
        if d >= -eps {
            break;
        }
        g = g.after(&gens[k]);
    }
    let tri_area = 0.5 * cross3(tri[0], tri[1], tri[2]).abs();
    let cap = (4.0 * (hi[0] - lo[0]) * (hi[1] - lo[1]) / tri_area).min(4e6) as usize + 64;
    // Breadth-first search, images known by their centroids on a grid of spacing q.
    let q = 1e-6 * diam;
    let key = |p: [f64; 2]| ((p[0] / q).round() as i64, (p[1] / q).round() as i64);
    let mut seen: std::collections::HashSet<(i64, i64)> = std::collections::HashSet::new();
    let mut known = |p: [f64; 2]| {
        let (i, j) = key(p);
        let old = (-1..=1).any(|di| (-1..=1).any(|dj| seen.contains(&(i + di, j + dj))));
        seen.insert((i, j));
        old
    };
    known(g.apply(centroid));
    let mut out = vec![];
    let mut queue = VecDeque::from([g]);
    while let Some(g) = queue.pop_front() {
        out.push(g);
        if out.len() >= cap {
            break;
        }
        for r in &gens {
            let h = g.after(r);
            if !known(h.apply(centroid)) && triangle_meets_box(&tri.map(|p| h.apply(p)), window, eps) {
                queue.push_back(h);
            }
        }
    }
    out
}

/// The identity, then each of `mirrors`, then every product `mirrors[i] ∘ mirrors[j]`
/// with `i ≠ j` (i outer, j inner): the images of a cell across each of its sides and
/// around each of its corners, in that order.
pub fn near_images(mirrors: &[Affine]) -> Vec<Affine> {
    let mut images = vec![Affine::IDENTITY];
    for m in mirrors {
        images.push(*m);
    }
    for (i, mi) in mirrors.iter().enumerate() {
        for (j, mj) in mirrors.iter().enumerate() {
            if i != j {
                images.push(mi.after(mj));
            }
        }
    }
    images
}

/// The lattice length L of the foam: the shortest distance between two bubble centres of
/// the foam (the images of `centres` under the group of `mirrors`, [`images`]), which is
/// |O1O2| for the bidisperse cell and the spacing for the monodisperse one. Without
/// bubble centres, the longest side of the cell triangle; NaN if `mirrors` bound no
/// kaleidoscopic triangle.
pub fn lattice_length(mirrors: &[[f64; 3]], centres: &[Point]) -> f64 {
    let Ok(tri) = fundamental_triangle(mirrors) else {
        return f64::NAN;
    };
    let diam = (0..3).map(|k| dist(tri[k], tri[(k + 1) % 3])).fold(0.0, f64::max);
    let (lo, hi) = bbox(tri.iter().copied());
    let window = ([lo[0] - diam, lo[1] - diam], [hi[0] + diam, hi[1] + diam]);
    let mut sites: Vec<Point> = vec![];
    for g in images(mirrors, window) {
        for &c in centres {
            let p = g.apply(c);
            if !sites.iter().any(|s| dist(*s, p) < 1e-9 * diam) {
                sites.push(p);
            }
        }
    }
    let mut best = f64::INFINITY;
    for (i, a) in sites.iter().enumerate() {
        for b in &sites[i + 1..] {
            best = best.min(dist(*a, *b));
        }
    }
    if best.is_finite() { best } else { diam }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mirror lines of the paper's cell at spacing `l`: the x axis, O2A, O1A.
    fn hex_mirrors(l: f64) -> Vec<[f64; 3]> {
        let s3 = 3f64.sqrt();
        vec![[0.0, -1.0, 0.0], [0.5 * s3, 0.5, 0.5 * s3 * l], [-0.5, 0.5 * s3, 0.0]]
    }

    #[test]
    fn the_cell_and_its_lattice() {
        let l = 3.0;
        let s3 = 3f64.sqrt();
        let tri = fundamental_triangle(&hex_mirrors(l)).unwrap();
        let expect = [[0.75 * l, 0.25 * s3 * l], [0.0, 0.0], [l, 0.0]];
        for k in 0..3 {
            assert!(dist(tri[k], expect[k]) < 1e-12, "{tri:?}");
        }
        assert!(fundamental_triangle(&hex_mirrors(l)[..2]).is_err());
        let mut skew = hex_mirrors(l);
        skew[2] = [-0.6, 0.8, 0.0];
        assert!(
            fundamental_triangle(&skew)
                .unwrap_err()
                .contains("not 180° over an integer")
        );
        assert_eq!(images(&skew, ([0.0; 2], [1.0; 2])), vec![Affine::IDENTITY]);
        assert!(images(&hex_mirrors(l), ([1.0; 2], [0.0; 2])).is_empty());
    }

    /// Area of the triangle `t` inside the box (Sutherland–Hodgman clipping).
    fn clipped_area(t: [[f64; 2]; 3], (lo, hi): ([f64; 2], [f64; 2])) -> f64 {
        let mut poly = t.to_vec();
        for (d, bound, keep_below) in [(0, lo[0], false), (0, hi[0], true), (1, lo[1], false), (1, hi[1], true)] {
            let inside = |p: &[f64; 2]| if keep_below { p[d] <= bound } else { p[d] >= bound };
            let mut out = vec![];
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                if inside(&a) {
                    out.push(a);
                }
                if inside(&a) != inside(&b) {
                    let s = (bound - a[d]) / (b[d] - a[d]);
                    out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
                }
            }
            poly = out;
            if poly.is_empty() {
                return 0.0;
            }
        }
        (0..poly.len())
            .map(|i| cross3([0.0; 2], poly[i], poly[(i + 1) % poly.len()]))
            .sum::<f64>()
            / 2.0
    }

    #[test]
    fn the_images_tile_any_window_once() {
        let m = hex_mirrors(3.0);
        let tri = fundamental_triangle(&m).unwrap();
        for window in [
            ([-4.0, -3.0], [5.0, 6.5]),
            ([37.0, 21.0], [45.0, 26.0]),
            ([-0.5, 0.1], [0.2, 0.3]),
        ] {
            let maps = images(&m, window);
            let area = (window.1[0] - window.0[0]) * (window.1[1] - window.0[1]);
            let covered: f64 = maps
                .iter()
                .map(|g| clipped_area(tri.map(|p| g.apply(p)), window).abs())
                .sum();
            assert!((covered - area).abs() < 1e-9 * area, "{covered} of {area}");
            let centroids: Vec<[f64; 2]> = maps
                .iter()
                .map(|g| {
                    let t = tri.map(|p| g.apply(p));
                    [(t[0][0] + t[1][0] + t[2][0]) / 3.0, (t[0][1] + t[1][1] + t[2][1]) / 3.0]
                })
                .collect();
            for (i, a) in centroids.iter().enumerate() {
                assert!(centroids[i + 1..].iter().all(|b| dist(*a, *b) > 0.1), "an image twice");
            }
            for g in &maps {
                assert!((g.det().abs() - 1.0).abs() < 1e-12);
                let mt = g.after(&g.inverse_isometry());
                assert!(dist(mt.apply([1.0, 2.0]), [1.0, 2.0]) < 1e-9);
                assert!(triangle_meets_box(&tri.map(|p| g.apply(p)), window, 1e-9));
            }
        }
    }

    #[test]
    fn the_images_of_the_centres_are_lattice_sites() {
        let l = 3.0;
        let s3 = 3f64.sqrt();
        let m = hex_mirrors(l);
        let maps = images(&m, ([-10.0, -10.0], [10.0, 10.0]));
        // Lattice coordinates (i, j) of p = i (l, 0) + j (l/2, l √3/2), which must be integers.
        let site = |p: [f64; 2]| {
            let j = p[1] / (0.5 * s3 * l);
            let i = p[0] / l - 0.5 * j;
            assert!((i - i.round()).abs() < 1e-9 && (j - j.round()).abs() < 1e-9, "{p:?}");
            (i.round() as i64, j.round() as i64)
        };
        let mut sites = std::collections::BTreeMap::new();
        for g in &maps {
            for (bubble, c) in [[0.0, 0.0], [l, 0.0]].into_iter().enumerate() {
                let (i, j) = site(g.apply(c));
                // Bubble 1 on the sublattice i ≡ j (mod 3) of spacing √3 l, bubble 2 off it.
                assert_eq!((i - j).rem_euclid(3) == 0, bubble == 0, "({i}, {j})");
                sites.insert((i, j), bubble);
            }
        }
        // Every lattice site well inside the window is an image.
        for j in -2i64..=2 {
            for i in -3i64..=3 {
                let p = [l * (i as f64 + 0.5 * j as f64), 0.5 * s3 * l * j as f64];
                if p[0].abs() < 6.0 && p[1].abs() < 6.0 {
                    assert!(sites.contains_key(&(i, j)), "site ({i}, {j}) missing");
                }
            }
        }
        // 12 images meet at O1 and at its images, 6 at O2, 4 at A.
        let at = |p: [f64; 2]| images(&m, ([p[0] - 1e-6, p[1] - 1e-6], [p[0] + 1e-6, p[1] + 1e-6])).len();
        assert_eq!(at([0.0, 0.0]), 12);
        assert_eq!(at([1.5 * l, 0.5 * s3 * l]), 12);
        assert_eq!(at([l, 0.0]), 6);
        assert_eq!(at([0.5 * l, 0.5 * s3 * l]), 6);
        assert_eq!(at([0.75 * l, 0.25 * s3 * l]), 4);
        // Inside a triangle: one; on a side: two.
        assert_eq!(at([1.5, 0.3]), 1);
        assert_eq!(at([1.5, 0.0]), 2);
    }

    #[test]
    fn near_images_are_the_neighbours_across_sides_and_corners() {
        let m = hex_mirrors(3.0);
        let gens: Vec<Affine> = m.iter().map(|&l| Affine::reflection(l)).collect();
        let near = near_images(&gens);
        assert_eq!(near.len(), 1 + 3 + 6);
        assert_eq!(near[0], Affine::IDENTITY);
        assert_eq!(near[1..4], gens[..]);
        assert_eq!(near[4], gens[0].after(&gens[1]));
        // Every one is an image of the group (found by `images` around the cell).
        let all = images(&m, ([-4.0, -4.0], [7.0, 6.0]));
        let tri = fundamental_triangle(&m).unwrap();
        let c = [
            (tri[0][0] + tri[1][0] + tri[2][0]) / 3.0,
            (tri[0][1] + tri[1][1] + tri[2][1]) / 3.0,
        ];
        for g in &near {
            assert!(all.iter().any(|h| dist(h.apply(c), g.apply(c)) < 1e-9));
        }
        assert!((lattice_length(&m, &[[0.0, 0.0], [3.0, 0.0]]) - 3.0).abs() < 1e-12);
        // Bubble 1 alone: its sublattice of spacing √3 L.
        assert!((lattice_length(&m, &[[0.0, 0.0]]) - 3.0 * 3f64.sqrt()).abs() < 1e-12);
        assert!(lattice_length(&m[..2], &[]).is_nan());
    }
}
