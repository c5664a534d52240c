//! Bucket grids: which items lie near a point, in time independent of their number.
//!
//! A uniform grid of square cells of side `cell` covers a box from `origin`; each cell
//! lists (by index, in CSR form) the items whose bounding boxes meet it. An item whose box
//! spans several cells is listed in each. A query looks at the cell of a point first, then
//! at the rings of cells around it at Chebyshev distance r = 1, 2, …: every item not seen
//! after ring r is at least `r · cell` away, which is what lets a nearest-item search stop
//! ([`BucketGrid::ring`]).
//!
//! Two searches use it: the film thickness of remeshing (the two nearest walls of a point,
//! `fem::remesh`) and point location in a mesh (the element holding a point, or the
//! nearest one, `hex::transfer`). They choose their own cell sizes (a fraction of the film
//! cap; about one element per cell) and keep their own distance tests; the grid, its
//! construction and its rings are this one copy.

use super::Point;

/// A uniform grid of cells over a box, each listing the items whose boxes meet it.
#[derive(Debug, Clone)]
pub struct BucketGrid {
    origin: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: the items of cell `i + nx j` are `items[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl BucketGrid {
    /// The grid of `nx × ny` cells of side `cell` from `origin` (the lower left corner),
    /// listing item `k` in every cell its box `boxes[k] = [x_min, y_min, x_max, y_max]`
    /// meets. Boxes reaching past the grid are clamped to its border cells.
    ///
    /// A grid of no cells (`nx` or `ny` zero) has one; a cell side that is not a positive
    /// number (from non-finite coordinates) is taken as 1, so a search still ends (and
    /// finds nothing near a NaN point) rather than panicking.
    ///
    /// # Panics
    /// If there are more than `u32::MAX` items or listings (more than the memory holds).
    pub fn new(origin: Point, cell: f64, nx: usize, ny: usize, boxes: &[[f64; 4]]) -> Self {
        let cell = if cell > 0.0 && cell.is_finite() { cell } else { 1.0 };
        let (nx, ny) = (nx.max(1), ny.max(1));
        let mut grid = Self {
            origin,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        let range = |g: &Self, b: &[f64; 4]| {
            let (i0, j0) = g.cell_of([b[0], b[1]]);
            let (i1, j1) = g.cell_of([b[2], b[3]]);
            (i0..=i1, j0..=j1)
        };
        for b in boxes {
            let (is, js) = range(&grid, b);
            for j in js {
                for i in is.clone() {
                    grid.start[i + nx * j + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        grid.items = vec![0; grid.start[nx * ny] as usize];
        for (k, b) in boxes.iter().enumerate() {
            let (is, js) = range(&grid, b);
            for j in js {
                for i in is.clone() {
                    let c = i + nx * j;
                    grid.items[fill[c] as usize] = u32::try_from(k).expect("fewer than 2³² items");
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    /// The side of a cell.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Cells along x and y.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// `p` in cell units from the origin (not clamped: a point outside the grid has
    /// coordinates outside `[0, nx] × [0, ny]`).
    pub fn position(&self, p: Point) -> [f64; 2] {
        [(p[0] - self.origin[0]) / self.cell, (p[1] - self.origin[1]) / self.cell]
    }

    /// The cell holding `p`, clamped to the grid.
    pub fn cell_of(&self, p: Point) -> (usize, usize) {
        let f = |v: f64, o: f64, n: usize| (((v - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        (f(p[0], self.origin[0], self.nx), f(p[1], self.origin[1], self.ny))
    }

    /// The items listed in cell `(i, j)`.
    pub fn items(&self, i: usize, j: usize) -> &[u32] {
        let c = i + self.nx * j;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The distances along x and y from the point at cell coordinates `f`
    /// ([`position`](Self::position)) to cell `(i, j)` (zero along an axis where the point
    /// lies within the cell's extent).
    pub fn gap(&self, f: [f64; 2], i: usize, j: usize) -> [f64; 2] {
        let g = |c: usize, f: f64| (c as f64 - f).max(f - (c + 1) as f64).max(0.0) * self.cell;
        [g(i, f[0]), g(j, f[1])]
    }

    /// Visit the cells of the grid at Chebyshev distance `r` from cell `(ci, cj)` (which
    /// may lie outside the grid), row by row (j ascending; in the first and last row every
    /// cell, i ascending, in the others the two ends). For r = 0 that is the cell itself.
    /// Cells outside the grid are skipped.
    pub fn ring(&self, ci: i64, cj: i64, r: i64, mut visit: impl FnMut(usize, usize)) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        for j in (cj - r).max(0)..=(cj + r).min(ny - 1) {
            let edge_row = j == cj - r || j == cj + r;
            let mut i = ci - r;
            while i <= ci + r {
                if i >= 0 && i < nx {
                    visit(i as usize, j as usize);
                }
                i = if edge_row || i == ci + r { i + 1 } else { ci + r };
            }
        }
    }

    /// True when the rings `0..=r` around cell `(ci, cj)` hold every cell of the grid.
    pub fn covered(&self, ci: i64, cj: i64, r: i64) -> bool {
        ci - r <= 0 && cj - r <= 0 && ci + r >= self.nx as i64 - 1 && cj + r >= self.ny as i64 - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Boxes of a few segments: each is listed exactly in the cells its box meets, and a
    /// ring search finds every item within the radius it claims.
    #[test]
    fn items_are_listed_in_the_cells_their_boxes_meet_and_rings_partition_the_grid() {
        let boxes = [
            [0.1, 0.1, 0.2, 0.2],
            [0.15, 0.9, 2.7, 1.1],
            [2.99, 2.99, 5.0, 5.0],
            [-1.0, -1.0, -0.5, 0.5],
        ];
        let g = BucketGrid::new([0.0, 0.0], 1.0, 3, 3, &boxes);
        assert_eq!(g.dims(), (3, 3));
        let listed = |i, j| g.items(i, j).to_vec();
        assert_eq!(listed(0, 0), vec![0, 1, 3]);
        assert_eq!(listed(1, 0), vec![1]);
        assert_eq!(listed(2, 1), vec![1]);
        assert_eq!(listed(2, 2), vec![2]);
        assert!(listed(1, 2).is_empty());
        // Every cell is visited exactly once by the rings around any start, inside or out.
        for (ci, cj) in [(0, 0), (1, 2), (-2, 4), (5, 5)] {
            let mut seen = vec![0; 9];
            let mut r = 0;
            loop {
                g.ring(ci, cj, r, |i, j| seen[i + 3 * j] += 1);
                if g.covered(ci, cj, r) {
                    break;
                }
                r += 1;
            }
            assert_eq!(seen, vec![1; 9], "rings around ({ci}, {cj})");
        }
        // A degenerate grid (NaN coordinates upstream) is one cell, not a panic.
        let bad = BucketGrid::new([f64::NAN; 2], f64::NAN, 0, 0, &[[f64::NAN; 4]]);
        assert_eq!(bad.dims(), (1, 1));
        assert_eq!(bad.cell_of([f64::NAN, 1.0]), (0, 0));
        assert_eq!(bad.items(0, 0), &[0]);
        // Clamping and gaps.
        assert_eq!(g.cell_of([-4.0, 7.0]), (0, 2));
        assert_eq!(g.position([1.5, -0.5]), [1.5, -0.5]);
        assert_eq!(g.gap([1.5, -0.5], 1, 0), [0.0, 0.5]);
        assert_eq!(g.gap([1.5, -0.5], 2, 2), [0.5, 2.5]);
    }
}
