//! Foam-patch frames for ParaView: the cell of a snapshot repeated over a patch of the
//! periodic foam, `foam/foam_NNNN.vtu` collected in `foam.pvd`, one frame for every
//! `fields/field_NNNN.vtu` ([`write_frame`], called by [`super::fields::FieldWriter`] as
//! each snapshot arrives). A hex snapshot (data-set values `mirror_lines`) is reflected
//! through its mirror lines ([`foam_patch`], below); a snapshot of the periodic cell (data-set
//! values `lattice`) is translated by its lattice vectors ([`lattice_patch`], "The patch of
//! the periodic cell").
//!
//! # The patch of the hex cell
//!
//! A snapshot holds the mesh of the fundamental triangle F of the foam and, as data-set
//! values, its three `mirror_lines` `n·x = h`, the `bubble_centres` and the
//! `expansion_rate` ε. The foam is the union of the images g(F) under the reflection
//! group the mirrors generate (p6mm, [`crate::geom::symmetry`]). The patch is every image
//! whose centroid lies within [`PATCH_RADIUS`] lattice spacings L (the distance between
//! neighbouring bubble centres, [`crate::geom::symmetry::lattice_length`]) of the centre
//! of the largest bubble — a disc of about 4π L² / (√3 L²/8) ≈ 58 triangles, a few whole
//! bubbles of each size. The largest bubble is the one whose centre is farthest from the
//! mesh (the nearest node of the fluid lies on its surface).
//!
//! # The fields on the images
//!
//! With `g(x) = m x + t` (m orthogonal):
//!
//! * scalars (c, P, λ_max − λ_min of A) are copied: `s'(g x) = s(x)`;
//! * the configuration tensor transforms as `A'(g x) = m A(x) mᵀ` (cell data `A_xx`,
//!   `A_xy`, `A_yy`);
//! * a polar vector transforms as `v' = m v`. The velocity is one relative to the moving
//!   mirrors: the foam expands about the origin, `u = ε x + u′` with `u′` tangent to every
//!   mirror (`fem::dofs`), and each mirror moves with normal speed `ḣ = ε h`. Every
//!   translation t of the group is linear in the offsets h, so `ṫ = ε t`, and the image of
//!   a material point `g x` moves with `m u + ε t`:
//!
//!   ```text
//!   u'(g x) = m u(x) + ε t  =  m u′(x) + ε g(x).
//!   ```
//!
//!   Across a mirror through the origin (h = 0) the normal velocity `u·n` flips sign;
//!   across one with h ≠ 0 the normal velocity relative to the mirror, `u·n − ε h`, does.
//!   On a mirror line itself both sides give the same velocity, as they must.
//!
//! Cells keep their node order on rotations; on reflections (det m = −1) the order is
//! reversed (corners 0, 2, 1 and midpoints 20, 12, 01), so that every image cell is
//! counter-clockwise like the original. Points that two images share (on mirror lines)
//! are merged: each image's point within 10⁻⁹ L of a point already placed is that point
//! (the values of the first image placing it are kept; the rules above make them agree).
//! Cell data `image` numbers the images (0: the cell itself) and `orientation` is det m.
//!
//! # The patch of the periodic cell
//!
//! A periodic snapshot holds the cell of a doubly periodic foam, every element drawn whole
//! in its unwrapped frame (`model::frame::periodic_grid`), and as data-set values its
//! `lattice` `[L1x, L1y, L2x, L2y]` and, with a flow, the macroscopic `velocity_gradient`
//! G `[G11, G12, G21, G22]`. The patch is the 3 × 3 block of translates by `t = i L1 + j L2`,
//! i, j ∈ {−1, 0, 1} ([`LATTICE_SHIFTS`]: image 0 the cell itself, then the other eight
//! row by row from (−1, −1)), built by `model::frame::translates` (the one translation loop,
//! shared with `PeriodicGrid::tiled`). Translations keep every field but the velocity: the
//! flow is periodic up to G, so the image moved by t carries `u'(x + t) = u(x) + G t`.
//! Scalars, A and the cell data are copied, cells keep their node order, and points on the
//! sides between images are not merged. Cell data `image` numbers the images; the data-set
//! values are the cell's, with `patch_images` (9) and `patch_shifts` (`i, j` of each image,
//! in image order).

use super::vtu::{CellType, UnstructuredGrid, parse_pvd, write_pvd};
use crate::geom::symmetry::{fundamental_triangle, images, lattice_length};
use crate::geom::{Affine, Point, bbox, dist};
use std::collections::HashMap;
use std::path::Path;

/// Name of the ParaView collection of foam-patch frames.
pub const FOAM_PVD: &str = "foam.pvd";
/// Sub-directory of the foam-patch `.vtu` files.
pub const FOAM_DIR: &str = "foam";
/// Radius of the patch, in lattice spacings L, about the centre of the largest bubble.
pub const PATCH_RADIUS: f64 = 2.0;

/// A foam patch built from one cell snapshot.
#[derive(Debug, Clone)]
pub struct Patch {
    /// The patch: points, cells and fields of every image.
    pub grid: UnstructuredGrid,
    /// The images of the cell in the patch, the identity first.
    pub images: Vec<Affine>,
    /// The centre of the patch (the centre of the largest bubble).
    pub centre: Point,
    /// The lattice length L.
    pub lattice_length: f64,
}

fn field<'a>(grid: &'a UnstructuredGrid, name: &str) -> Option<&'a [f64]> {
    grid.field_data
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_slice())
}

/// The expansion rate ε of a snapshot: its `expansion_rate`, or else (older snapshots)
/// the mean of `u·n / h` over the nodes on the mirrors with h ≠ 0, where `u·n = ε h`.
fn expansion_rate(grid: &UnstructuredGrid, mirrors: &[[f64; 3]], tol: f64) -> f64 {
    if let Some(&[e]) = field(grid, "expansion_rate") {
        return e;
    }
    let Some((_, u)) = grid.point_vectors.iter().find(|(n, _)| n == "velocity") else {
        return 0.0;
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for &[a, b, h] in mirrors {
        let len = a.hypot(b);
        if (h / len).abs() <= tol {
            continue;
        }
        for (p, v) in grid.points.iter().zip(u) {
            if ((a * p[0] + b * p[1]) / len - h / len).abs() <= tol {
                sum += (a * v[0] + b * v[1]) / h;
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The foam patch of a hex cell snapshot (module docs), with `radius` lattice spacings.
/// An error if the snapshot does not place a cell in a foam (no three `mirror_lines`
/// bounding a kaleidoscopic triangle) or `radius` is not positive.
pub fn foam_patch(cell: &UnstructuredGrid, radius: f64) -> Result<Patch, String> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(format!(
            "patch radius {radius}: must be a positive number of lattice spacings"
        ));
    }
    cell.validate()?;
    let lines = field(cell, "mirror_lines").ok_or("no `mirror_lines` in the data set: not a snapshot of a hex cell")?;
    if lines.len() % 3 != 0 {
        return Err(format!("`mirror_lines` has {} values, not 3 per line", lines.len()));
    }
    let mirrors: Vec<[f64; 3]> = lines.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let tri = fundamental_triangle(&mirrors)?;
    let centres: Vec<Point> = field(cell, "bubble_centres")
        .unwrap_or(&[])
        .chunks_exact(2)
        .map(|c| [c[0], c[1]])
        .collect();
    let l = lattice_length(&mirrors, &centres);
    let tol = 1e-9 * l;
    // The largest bubble: its centre is the farthest from the fluid.
    let clearance = |c: Point| {
        cell.points
            .iter()
            .map(|p| dist([p[0], p[1]], c))
            .fold(f64::INFINITY, f64::min)
    };
    let centroid = [
        (tri[0][0] + tri[1][0] + tri[2][0]) / 3.0,
        (tri[0][1] + tri[1][1] + tri[2][1]) / 3.0,
    ];
    let centre = centres
        .iter()
        .map(|&c| (c, clearance(c)))
        .fold(None, |best: Option<(Point, f64)>, (c, r)| match best {
            Some((_, rb)) if rb >= r => best,
            _ => Some((c, r)),
        })
        .map_or(centroid, |(c, _)| c);
    let reach = radius * l;
    let (lo, hi) = bbox(tri.iter().copied());
    let half = reach + dist(lo, hi);
    let window = (
        [centre[0] - half, centre[1] - half],
        [centre[0] + half, centre[1] + half],
    );
    let mut maps: Vec<Affine> = images(&mirrors, window)
        .into_iter()
        .filter(|g| dist(g.apply(centroid), centre) <= reach)
        .collect();
    // The cell itself first (it is in the patch: its centroid is within L of any bubble centre).
    if let Some(k) = maps.iter().position(|g| dist(g.apply(centroid), centroid) <= tol) {
        let g = maps.remove(k);
        maps.insert(0, g);
    }
    let epsilon = expansion_rate(cell, &mirrors, tol);

    let mut out = UnstructuredGrid::default();
    let mut first_image: Vec<usize> = vec![]; // per patch point: the image that placed it
    let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let key = |p: Point| ((p[0] / tol).floor() as i64, (p[1] / tol).floor() as i64);
    // Two images of F meet only on their mirror lines, so only the cell's points on a
    // mirror can coincide with a point of another image; the others are new in every
    // image and skip the search (most of the cost of a patch, otherwise).
    let band = 1e3 * tol;
    let on_mirror: Vec<bool> = cell
        .points
        .iter()
        .map(|p| {
            mirrors
                .iter()
                .any(|m| (m[0] * p[0] + m[1] * p[1] - m[2]).abs() <= band * m[0].hypot(m[1]))
        })
        .collect();
    let mut point_maps: Vec<Vec<usize>> = Vec::with_capacity(maps.len());
    for (i, g) in maps.iter().enumerate() {
        let mut index = Vec::with_capacity(cell.points.len());
        for (p, &shared) in cell.points.iter().zip(&on_mirror) {
            let q = g.apply([p[0], p[1]]);
            if !shared {
                out.points.push([q[0], q[1], p[2]]);
                first_image.push(i);
                index.push(out.points.len() - 1);
                continue;
            }
            let (kx, ky) = key(q);
            let found = (-1..=1)
                .flat_map(|dx| (-1..=1).map(move |dy| (kx + dx, ky + dy)))
                .filter_map(|k| buckets.get(&k))
                .flatten()
                .copied()
                .find(|&j| dist([out.points[j][0], out.points[j][1]], q) <= tol);
            let j = found.unwrap_or_else(|| {
                out.points.push([q[0], q[1], p[2]]);
                first_image.push(i);
                buckets.entry((kx, ky)).or_default().push(out.points.len() - 1);
                out.points.len() - 1
            });
            index.push(j);
        }
        point_maps.push(index);
    }
    // Which cell point each patch point came from (in its first image).
    let mut source = vec![0usize; out.points.len()];
    let mut placed = vec![false; out.points.len()];
    for (i, index) in point_maps.iter().enumerate() {
        for (k, &j) in index.iter().enumerate() {
            if !placed[j] && first_image[j] == i {
                source[j] = k;
                placed[j] = true;
            }
        }
    }

    let mut image_of_cell = vec![];
    let mut orientation = vec![];
    for (i, g) in maps.iter().enumerate() {
        let flip = g.det() < 0.0;
        for (kind, nodes) in &cell.cells {
            let mut c: Vec<usize> = nodes.iter().map(|&k| point_maps[i][k]).collect();
            if flip {
                match kind {
                    CellType::Triangle => c.swap(1, 2),
                    CellType::QuadraticTriangle => c = vec![c[0], c[2], c[1], c[5], c[4], c[3]],
                    CellType::Line | CellType::PolyLine => {}
                }
            }
            out.cells.push((*kind, c));
            image_of_cell.push(i as f64);
            orientation.push(g.det().round());
        }
    }

    for (name, v) in &cell.point_data {
        out.point_data
            .push((name.clone(), source.iter().map(|&k| v[k]).collect()));
    }
    for (name, v) in &cell.point_vectors {
        let moving = name == "velocity";
        let mapped = source
            .iter()
            .zip(&first_image)
            .map(|(&k, &i)| {
                let g = &maps[i];
                let w = g.apply_vector([v[k][0], v[k][1]]);
                let e = if moving {
                    [epsilon * g.t[0], epsilon * g.t[1]]
                } else {
                    [0.0; 2]
                };
                [w[0] + e[0], w[1] + e[1], v[k][2]]
            })
            .collect();
        out.point_vectors.push((name.clone(), mapped));
    }
    let n_cells = cell.cells.len();
    let tensor = ["A_xx", "A_xy", "A_yy"].map(|n| cell.cell_data.iter().find(|(m, _)| m == n).map(|(_, v)| v));
    if let [Some(xx), Some(xy), Some(yy)] = tensor {
        let mut comps = [vec![], vec![], vec![]];
        for g in &maps {
            for e in 0..n_cells {
                let a = g.apply_sym_tensor([xx[e], xy[e], yy[e]]);
                for k in 0..3 {
                    comps[k].push(a[k]);
                }
            }
        }
        for (name, v) in &cell.cell_data {
            match ["A_xx", "A_xy", "A_yy"].iter().position(|n| n == name) {
                Some(k) => out.cell_data.push((name.clone(), std::mem::take(&mut comps[k]))),
                None => out.cell_data.push((name.clone(), v.repeat(maps.len()))),
            }
        }
    } else {
        for (name, v) in &cell.cell_data {
            out.cell_data.push((name.clone(), v.repeat(maps.len())));
        }
    }
    out.cell_data.push(("image".into(), image_of_cell));
    out.cell_data.push(("orientation".into(), orientation));

    for name in ["TimeValue", "lattice_scale", "expansion_rate", "length_scale_m"] {
        if let Some(v) = field(cell, name) {
            out.field_data.push((name.into(), v.to_vec()));
        }
    }
    out.field_data.push(("patch_centre".into(), centre.to_vec()));
    out.field_data.push(("patch_radius".into(), vec![reach]));
    out.field_data.push(("patch_images".into(), vec![maps.len() as f64]));
    Ok(Patch {
        grid: out,
        images: maps,
        centre,
        lattice_length: l,
    })
}

/// The lattice shifts `[i, j]` of the images of a periodic cell's patch, in image order:
/// the cell itself, then the eight neighbours row by row.
pub const LATTICE_SHIFTS: [[i32; 2]; 9] = crate::geom::lattice::IMAGES_3X3;

/// `name` of the data set as `N` finite values, or why not (`None`: absent).
fn finite_field<const N: usize>(cell: &UnstructuredGrid, name: &str) -> Result<Option<[f64; N]>, String> {
    let Some(v) = field(cell, name) else {
        return Ok(None);
    };
    match <[f64; N]>::try_from(v) {
        Ok(a) if a.iter().all(|x| x.is_finite()) => Ok(Some(a)),
        _ => Err(format!("`{name}` is {v:?}, not {N} finite numbers")),
    }
}

/// The 3 × 3 patch of lattice translates of a periodic cell's snapshot (module docs, "The
/// patch of the periodic cell"). An error if the snapshot has no `lattice` of four finite
/// numbers, or a `velocity` without a `velocity_gradient` to carry it to the images.
pub fn lattice_patch(cell: &UnstructuredGrid) -> Result<UnstructuredGrid, String> {
    cell.validate()?;
    let [l1x, l1y, l2x, l2y] = finite_field::<4>(cell, "lattice")?
        .ok_or("no `lattice` in the data set: not a snapshot of the periodic cell")?;
    let gradient = finite_field::<4>(cell, "velocity_gradient")?;
    let has_velocity = cell.point_vectors.iter().any(|(n, _)| n == "velocity");
    let moving = match gradient {
        Some([g11, g12, g21, g22]) => vec![("velocity", [[g11, g12], [g21, g22]])],
        None if has_velocity => {
            return Err("a `velocity` without a `velocity_gradient`: the images' velocities are unknown".into());
        }
        None => vec![],
    };
    let mut patch = crate::model::frame::translates(cell, [[l1x, l1y], [l2x, l2y]], &LATTICE_SHIFTS, &moving);
    patch
        .field_data
        .push(("patch_images".into(), vec![LATTICE_SHIFTS.len() as f64]));
    patch.field_data.push((
        "patch_shifts".into(),
        LATTICE_SHIFTS.iter().flatten().map(|&k| f64::from(k)).collect(),
    ));
    Ok(patch)
}

/// Write the foam patch of snapshot `index` (time `t`) of a run in `dir`:
/// `foam/foam_NNNN.vtu`, and `foam.pvd` listing the frames `0..index` already there and
/// this one (a resumed run continues the collection; a new run starts it at index 0).
/// A snapshot of the periodic cell (a `lattice` in its data set) gets its
/// [`lattice_patch`] (an error, `InvalidData`, if that cannot be made); any other gets its
/// [`foam_patch`], and one that is not of a hex cell (no mirror lines) writes nothing.
pub fn write_frame(dir: &Path, index: usize, t: f64, cell: &UnstructuredGrid) -> std::io::Result<()> {
    let grid = if field(cell, "lattice").is_some() {
        lattice_patch(cell).map_err(|e| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("the foam patch of snapshot {index} (t = {t}): {e}"),
            )
        })?
    } else {
        let Ok(patch) = foam_patch(cell, PATCH_RADIUS) else {
            return Ok(());
        };
        patch.grid
    };
    std::fs::create_dir_all(dir.join(FOAM_DIR))?;
    let name = format!("{FOAM_DIR}/foam_{index:04}.vtu");
    grid.write(&dir.join(&name))?;
    let pvd = dir.join(FOAM_PVD);
    let mut entries = if index == 0 {
        vec![]
    } else {
        std::fs::read_to_string(&pvd)
            .ok()
            .and_then(|text| parse_pvd(&text).ok())
            .unwrap_or_default()
    };
    entries.truncate(index);
    entries.push((t, name.clone()));
    // A frame the collection cannot list is not kept (a full disk leaves no orphan).
    write_pvd(&pvd, &entries).inspect_err(|_| {
        let _ = std::fs::remove_file(dir.join(&name));
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::{domain::Domain, mesher};
    use crate::geom::cross3;
    use crate::io::vtu::mesh_grid;
    use crate::physics::geometry::{Configuration, HexCell};

    const EPS: f64 = 0.3;

    /// The reciprocal vectors of the translations of the foam of spacing `l` (bubble 1's
    /// sublattice, spacing √3 l): length 4π/(3l), at 0°, 60°, 120°.
    fn reciprocal(l: f64) -> [Point; 3] {
        let k = 4.0 * std::f64::consts::PI / (3.0 * l);
        [0.0f64, 60.0, 120.0].map(|a| [k * a.to_radians().cos(), k * a.to_radians().sin()])
    }

    /// φ = Σ cos(G·x), invariant under the whole group: value, gradient, Hessian.
    fn phi(l: f64, x: Point) -> (f64, Point, [f64; 3]) {
        let (mut v, mut g, mut h) = (0.0, [0.0; 2], [0.0; 3]);
        for k in reciprocal(l) {
            let a = k[0] * x[0] + k[1] * x[1];
            v += a.cos();
            g = [g[0] - k[0] * a.sin(), g[1] - k[1] * a.sin()];
            h = [
                h[0] - k[0] * k[0] * a.cos(),
                h[1] - k[0] * k[1] * a.cos(),
                h[2] - k[1] * k[1] * a.cos(),
            ];
        }
        (v, g, h)
    }

    /// The expanding foam's velocity `ε x + ∇φ` (∇φ is tangent to every mirror).
    fn velocity(l: f64, x: Point) -> Point {
        let g = phi(l, x).1;
        [EPS * x[0] + 0.2 * g[0], EPS * x[1] + 0.2 * g[1]]
    }

    /// A = I + 0.1 ∇∇φ, symmetric positive definite.
    fn tensor(l: f64, x: Point) -> [f64; 3] {
        let h = phi(l, x).2;
        [1.0 + 0.1 * h[0], 0.1 * h[1], 1.0 + 0.1 * h[2]]
    }

    /// A snapshot-like grid of the paper's cell at spacing 3 with fields of the foam.
    fn cell(conf: Configuration) -> (UnstructuredGrid, crate::fem::mesh::Mesh) {
        let l = 3.0;
        let hex = HexCell::paper(conf, l);
        let domain = Domain::hex_cell(&hex);
        let mesh = mesher::mesh_domain(&domain, &mesher::MeshOptions::with_h(0.35), None).unwrap();
        let mut g = mesh_grid(&mesh);
        let xy = |p: &[f64; 3]| [p[0], p[1]];
        g.point_data
            .push(("c".into(), g.points.iter().map(|p| phi(l, xy(p)).0).collect()));
        g.point_vectors.push((
            "velocity".into(),
            g.points
                .iter()
                .map(|p| {
                    let u = velocity(l, xy(p));
                    [u[0], u[1], 0.0]
                })
                .collect(),
        ));
        let centroids: Vec<Point> = (0..mesh.triangles.len())
            .map(|t| {
                let c = mesh.corner_points(t);
                [(c[0][0] + c[1][0] + c[2][0]) / 3.0, (c[0][1] + c[1][1] + c[2][1]) / 3.0]
            })
            .collect();
        for (k, name) in ["A_xx", "A_xy", "A_yy"].iter().enumerate() {
            g.cell_data
                .push(((*name).into(), centroids.iter().map(|&c| tensor(l, c)[k]).collect()));
        }
        g.cell_data
            .push(("eigenvalue_difference_A".into(), vec![0.25; centroids.len()]));
        let mirrors = mesh.sides.iter().filter_map(|s| match s {
            crate::fem::domain::SideKind::Mirror { normal, offset } => Some([normal[0], normal[1], *offset]),
            _ => None,
        });
        g.field_data = vec![
            ("TimeValue".into(), vec![0.5]),
            ("mirror_lines".into(), mirrors.flatten().collect()),
            (
                "bubble_centres".into(),
                domain.bubbles.iter().flat_map(|b| b.centre).collect(),
            ),
            ("lattice_scale".into(), vec![1.0]),
            ("expansion_rate".into(), vec![EPS]),
        ];
        (g, mesh)
    }

    /// The exact area of a six-node triangle: ½∮(x dy − y dx) over its three parabolic
    /// sides, by Simpson's rule (exact: the integrand is a cubic in the side parameter).
    fn p2_area(p: &[[f64; 3]], c: &[usize]) -> f64 {
        let side = |a: [f64; 3], m: [f64; 3], b: [f64; 3]| {
            let f = |s: f64| {
                let x = |k: usize| {
                    a[k] * (1.0 - s) * (1.0 - 2.0 * s) + 4.0 * m[k] * s * (1.0 - s) + b[k] * s * (2.0 * s - 1.0)
                };
                let dx = |k: usize| a[k] * (4.0 * s - 3.0) + 4.0 * m[k] * (1.0 - 2.0 * s) + b[k] * (4.0 * s - 1.0);
                x(0) * dx(1) - x(1) * dx(0)
            };
            (f(0.0) + 4.0 * f(0.5) + f(1.0)) / 6.0
        };
        0.5 * (side(p[c[0]], p[c[3]], p[c[1]]) + side(p[c[1]], p[c[4]], p[c[2]]) + side(p[c[2]], p[c[5]], p[c[0]]))
    }

    fn area(g: &UnstructuredGrid) -> f64 {
        g.cells.iter().map(|(_, c)| p2_area(&g.points, c)).sum()
    }

    /// The group's images with centroid within `reach` of `centre`, found independently
    /// of `geom::symmetry::images`: words in the three reflections, breadth first, until
    /// no new image within reach + the cell's size appears.
    fn brute_force_count(mirrors: &[[f64; 3]], centre: Point, reach: f64) -> usize {
        let tri = fundamental_triangle(mirrors).unwrap();
        let c = [
            (tri[0][0] + tri[1][0] + tri[2][0]) / 3.0,
            (tri[0][1] + tri[1][1] + tri[2][1]) / 3.0,
        ];
        let gens: Vec<Affine> = mirrors.iter().map(|&m| Affine::reflection(m)).collect();
        let mut seen: Vec<Point> = vec![c];
        let mut frontier = vec![Affine::IDENTITY];
        while !frontier.is_empty() {
            let mut next = vec![];
            for g in &frontier {
                for r in &gens {
                    let h = g.after(r);
                    let p = h.apply(c);
                    if dist(p, centre) <= reach + 4.0 && !seen.iter().any(|q| dist(*q, p) < 1e-6) {
                        seen.push(p);
                        next.push(h);
                    }
                }
            }
            frontier = next;
        }
        seen.iter().filter(|p| dist(**p, centre) <= reach).count()
    }

    #[test]
    fn the_patch_tiles_a_disc_of_the_foam_with_its_fields() {
        for (conf, big) in [
            (Configuration::TwoLargeOneSmall, [3.0, 0.0]),
            (Configuration::OneLargeTwoSmall, [0.0, 0.0]),
        ] {
            let (g, mesh) = cell(conf);
            let p = foam_patch(&g, PATCH_RADIUS).unwrap();
            let l = 3.0;
            assert!((p.lattice_length - l).abs() < 1e-12);
            assert!(dist(p.centre, big) < 1e-12, "{conf:?}: centred on {:?}", p.centre);
            let mirrors: Vec<[f64; 3]> = field(&g, "mirror_lines")
                .unwrap()
                .chunks(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            let n = p.images.len();
            assert_eq!(n, brute_force_count(&mirrors, big, 2.0 * l), "{conf:?}");
            // About π (2L)² / (√3 L²/8) ≈ 58 triangles.
            assert!((40..=80).contains(&n), "{n}");
            assert_eq!(p.images[0], Affine::IDENTITY);
            let pg = &p.grid;
            pg.validate().unwrap();
            assert_eq!(pg.cells.len(), n * g.cells.len());
            // Every image cell counter-clockwise, and the areas add up.
            assert!(pg.cells.iter().all(|(_, c)| cross3(
                [pg.points[c[0]][0], pg.points[c[0]][1]],
                [pg.points[c[1]][0], pg.points[c[1]][1]],
                [pg.points[c[2]][0], pg.points[c[2]][1]]
            ) > 0.0));
            let a_cell = area(&g);
            assert!((a_cell - crate::fem::measures::fluid_area(&mesh)).abs() < 1e-12 * a_cell);
            assert!((area(pg) - n as f64 * a_cell).abs() < 1e-10 * n as f64 * a_cell);
            // Points on mirror lines are merged: no two points closer than the mesh allows,
            // and the count is that of the distinct mapped points.
            let mut all: Vec<Point> = vec![];
            for im in &p.images {
                for q in &g.points {
                    let x = im.apply([q[0], q[1]]);
                    if !all.iter().any(|y| dist(*y, x) < 1e-7) {
                        all.push(x);
                    }
                }
            }
            assert_eq!(pg.points.len(), all.len());
            assert!(pg.points.len() < n * g.points.len());
            // The fields are those of the foam at the image points.
            let (u, c) = (&pg.point_vectors[0].1, &pg.point_data[0].1);
            for (k, x) in pg.points.iter().enumerate() {
                let x = [x[0], x[1]];
                let v = velocity(l, x);
                assert!(
                    dist([u[k][0], u[k][1]], v) < 1e-12,
                    "velocity at {x:?}: {:?} vs {v:?}",
                    u[k]
                );
                assert!((c[k] - phi(l, x).0).abs() < 1e-12);
            }
            let find = |name: &str| &pg.cell_data.iter().find(|(n, _)| n == name).unwrap().1;
            let (xx, xy, yy) = (find("A_xx"), find("A_xy"), find("A_yy"));
            for (e, (_, cn)) in pg.cells.iter().enumerate() {
                let cent = [0, 1, 2].map(|i| pg.points[cn[i]]);
                let x = [
                    (cent[0][0] + cent[1][0] + cent[2][0]) / 3.0,
                    (cent[0][1] + cent[1][1] + cent[2][1]) / 3.0,
                ];
                let a = tensor(l, x);
                assert!((xx[e] - a[0]).abs() < 1e-12 && (xy[e] - a[1]).abs() < 1e-12 && (yy[e] - a[2]).abs() < 1e-12);
            }
            assert!(find("eigenvalue_difference_A").iter().all(|&v| v == 0.25));
            assert_eq!(find("image").last().copied(), Some((n - 1) as f64));
            let fd = |name: &str| field(pg, name).unwrap().to_vec();
            assert_eq!(fd("TimeValue"), vec![0.5]);
            assert_eq!(fd("patch_images"), vec![n as f64]);
        }
    }

    #[test]
    fn the_normal_velocity_flips_across_a_mirror() {
        let (g, _) = cell(Configuration::TwoLargeOneSmall);
        let p = foam_patch(&g, PATCH_RADIUS).unwrap();
        let mirrors: Vec<[f64; 3]> = field(&g, "mirror_lines")
            .unwrap()
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let u = &p.grid.point_vectors[0].1;
        let at = |x: Point| p.grid.points.iter().position(|q| dist([q[0], q[1]], x) < 1e-9);
        let mut checked = [0; 3];
        for (k, &[a, b, h]) in mirrors.iter().enumerate() {
            let r = Affine::reflection([a, b, h]);
            for (q, v) in g.points.iter().zip(&g.point_vectors[0].1) {
                let x = [q[0], q[1]];
                let Some(j) = at(r.apply(x)) else { continue };
                // The normal velocity relative to the mirror (ε h its own normal speed) flips.
                let rel = |w: [f64; 3]| a * w[0] + b * w[1] - EPS * h;
                assert!((rel(u[j]) + rel(*v)).abs() < 1e-12, "mirror {k} at {x:?}");
                // Tangential components agree.
                let tan = |w: [f64; 3]| -b * w[0] + a * w[1];
                assert!((tan(u[j]) - tan(*v)).abs() < 1e-12);
                checked[k] += 1;
            }
        }
        assert!(checked.iter().all(|&c| c > 20), "{checked:?}");
        // Without the expansion rate in the data set it is recovered from the mirror nodes.
        let mut old = g.clone();
        old.field_data.retain(|(n, _)| n != "expansion_rate");
        let q = foam_patch(&old, PATCH_RADIUS).unwrap();
        for (a, b) in q.grid.point_vectors[0].1.iter().zip(u) {
            assert!(dist([a[0], a[1]], [b[0], b[1]]) < 1e-12);
        }
    }

    #[test]
    fn frames_are_collected_and_bad_snapshots_refused() {
        let (g, _) = cell(Configuration::TwoLargeOneSmall);
        let dir = crate::io::output::tests::temp_dir("foam");
        for (i, t) in [0.1, 0.5, 2.0].into_iter().enumerate() {
            write_frame(&dir, i, t, &g).unwrap();
        }
        // Resumed after the second frame: the third is written again.
        write_frame(&dir, 2, 2.5, &g).unwrap();
        let entries = crate::io::vtu::read_pvd(&dir.join(FOAM_PVD)).unwrap();
        assert_eq!(entries.len(), 3);
        assert_eq!(entries[2], (2.5, dir.join("foam/foam_0002.vtu")));
        let back = crate::io::vtu::read_vtu(&entries[1].1).unwrap();
        assert_eq!(back.cells.len(), foam_patch(&g, PATCH_RADIUS).unwrap().grid.cells.len());
        // A new run starts the collection again.
        write_frame(&dir, 0, 0.0, &g).unwrap();
        assert_eq!(crate::io::vtu::read_pvd(&dir.join(FOAM_PVD)).unwrap().len(), 1);
        // A snapshot of no hex cell writes nothing; bad input is an error naming it.
        let other = crate::io::output::tests::temp_dir("foam-none");
        let mut plain = g.clone();
        plain.field_data.clear();
        write_frame(&other, 0, 0.0, &plain).unwrap();
        assert!(!other.join(FOAM_PVD).exists());
        assert!(foam_patch(&plain, 2.0).unwrap_err().contains("mirror_lines"));
        assert!(foam_patch(&g, 0.0).unwrap_err().contains("patch radius 0"));
        let mut skew = g.clone();
        skew.field_data[1].1.truncate(6);
        assert!(foam_patch(&skew, 2.0).unwrap_err().contains("2 mirror lines"));
    }
}
