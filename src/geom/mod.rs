//! Plane geometry without model knowledge: isometries of the plane ([`affine`]), the
//! reflection group of a kaleidoscopic cell, the p6mm images of the hex unit cell
//! ([`symmetry`]), symmetric 2 × 2 tensors with their eigenvalues ([`sym2`]), bucket
//! grids for nearest-item searches ([`buckets`]), translation lattices with their
//! reduction into a periodic cell ([`lattice`]), and the Laguerre tessellation of a
//! periodic foam of discs, its cells and neighbours ([`laguerre`]).
//!
//! This layer sits below `fem` and `paper`: the film-thickness size field of remeshing
//! (`fem::remesh`), the field maps of Figs 11–12 (`paper::fieldmap`) and the foam-patch
//! frames for ParaView (`io::foam`) all reflect the cell through its mirror lines with
//! the same [`affine::Affine`] maps. `physics` uses [`sym2`] for the configuration tensor
//! of the 2-D model (`physics::oldroyd_b::advance_sym2`), as do `hex` and its field
//! transfer.

pub mod affine;
pub mod buckets;
pub mod laguerre;
pub mod lattice;
pub mod sym2;
pub mod symmetry;

pub use affine::Affine;

/// A point (or vector) of the plane.
pub type Point = [f64; 2];

/// Twice the signed area of the triangle (a, b, c): positive when counter-clockwise.
pub fn cross3(a: Point, b: Point, c: Point) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
}

/// Euclidean distance.
pub fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The axis-aligned bounding box `(min, max)` of `points` (`(+∞, −∞)` when empty).
pub fn bbox(points: impl Iterator<Item = Point>) -> (Point, Point) {
    points.fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
    })
}
