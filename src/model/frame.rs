//! A field frame: what a model hands its observer at a snapshot (`Observer::fields`), and
//! what `io::vtu` writes as a `.vtu` file. Points, cells of a few VTK cell types, and named
//! point, cell and data-set values; no file format and no model knowledge here, so the
//! models build frames without importing a writer (ARCHITECTURE.md, "Layers").

/// VTK cell types used here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum CellType {
    /// Straight segment between two points.
    Line = 3,
    /// A chain of segments through its points, in order.
    PolyLine = 4,
    /// Linear triangle.
    Triangle = 5,
    /// Six-node triangle: corners, then the midpoints of edges (0,1), (1,2), (2,0).
    QuadraticTriangle = 22,
}

impl CellType {
    /// The cell type of a VTK type number, if it is one of these.
    pub fn from_vtk(code: u64) -> Option<Self> {
        match code {
            3 => Some(CellType::Line),
            4 => Some(CellType::PolyLine),
            5 => Some(CellType::Triangle),
            22 => Some(CellType::QuadraticTriangle),
            _ => None,
        }
    }

    /// Number of points of a cell of this type (`None`: any number, at least one).
    pub fn n_points(self) -> Option<usize> {
        match self {
            CellType::Line => Some(2),
            CellType::PolyLine => None,
            CellType::Triangle => Some(3),
            CellType::QuadraticTriangle => Some(6),
        }
    }
}

/// An unstructured grid with point and cell data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UnstructuredGrid {
    /// Point coordinates.
    pub points: Vec<[f64; 3]>,
    /// Cells: type and point indices.
    pub cells: Vec<(CellType, Vec<usize>)>,
    /// Fields with one value per point.
    pub point_data: Vec<(String, Vec<f64>)>,
    /// Fields with one value per cell.
    pub cell_data: Vec<(String, Vec<f64>)>,
    /// Vector fields with one (x, y, z) value per point.
    pub point_vectors: Vec<(String, Vec<[f64; 3]>)>,
    /// Values of the whole data set (VTK `FieldData`), any number of tuples each:
    /// e.g. the time, or the mirror lines of a hex cell.
    pub field_data: Vec<(String, Vec<f64>)>,
}

impl UnstructuredGrid {
    /// Check that every index and field length is consistent.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.points.len();
        for (i, (_, c)) in self.cells.iter().enumerate() {
            if let Some(&p) = c.iter().find(|&&p| p >= n) {
                return Err(format!("cell {i} refers to point {p}, but there are {n} points"));
            }
        }
        for (name, v) in &self.point_data {
            if v.len() != n {
                return Err(format!("point field `{name}` has {} values for {n} points", v.len()));
            }
        }
        for (name, v) in &self.point_vectors {
            if v.len() != n {
                return Err(format!("point vector `{name}` has {} values for {n} points", v.len()));
            }
        }
        for (name, v) in &self.cell_data {
            if v.len() != self.cells.len() {
                return Err(format!(
                    "cell field `{name}` has {} values for {} cells",
                    v.len(),
                    self.cells.len()
                ));
            }
        }
        Ok(())
    }
}

/// A six-node triangle mesh as a grid of VTK quadratic triangles (ParaView draws the
/// curved edges). Fields are added by the caller.
pub fn mesh_grid(mesh: &crate::fem::mesh::Mesh) -> UnstructuredGrid {
    UnstructuredGrid {
        points: mesh.nodes.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        cells: mesh
            .triangles
            .iter()
            .map(|t| (CellType::QuadraticTriangle, t.to_vec()))
            .collect(),
        ..Default::default()
    }
}

/// A mesh of the torus (a periodic foam cell) laid out for ParaView: one point per pair
/// (mesh node, lattice shift) that some triangle uses, so every six-node triangle is drawn
/// whole in its unwrapped frame, across the sides of the cell too. `point_node[i]` is the
/// mesh node of point `i` (to lay out nodal fields; a node on a side of the cell appears
/// once per frame that uses it, with the same value).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicGrid {
    /// The grid (points and quadratic triangles; fields added with the methods below).
    pub grid: UnstructuredGrid,
    /// Mesh node of each point.
    pub point_node: Vec<usize>,
    /// The cell's lattice vectors (for [`PeriodicGrid::tiled`]).
    pub lattice: [[f64; 2]; 2],
}

/// The [`PeriodicGrid`] of `mesh`.
pub fn periodic_grid(mesh: &crate::fem::torus_mesh::PeriodicMesh) -> PeriodicGrid {
    let mut index: std::collections::HashMap<(usize, [i32; 2]), usize> = std::collections::HashMap::new();
    let mut points = Vec::new();
    let mut point_node = Vec::new();
    let mut cells = Vec::with_capacity(mesh.triangles.len());
    for (tri, sh) in mesh.triangles.iter().zip(&mesh.shifts) {
        let cell: Vec<usize> = (0..6)
            .map(|k| {
                *index.entry((tri[k], sh[k])).or_insert_with(|| {
                    let p = mesh.lattice.shifted(mesh.nodes[tri[k]], sh[k]);
                    points.push([p[0], p[1], 0.0]);
                    point_node.push(tri[k]);
                    points.len() - 1
                })
            })
            .collect();
        cells.push((CellType::QuadraticTriangle, cell));
    }
    PeriodicGrid {
        grid: UnstructuredGrid {
            points,
            cells,
            ..Default::default()
        },
        point_node,
        lattice: [mesh.lattice.l1, mesh.lattice.l2],
    }
}

impl PeriodicGrid {
    /// Add a nodal scalar field given per mesh node.
    pub fn add_nodal(&mut self, name: &str, values: &[f64]) {
        let v = self.point_node.iter().map(|&n| values[n]).collect();
        self.grid.point_data.push((name.to_string(), v));
    }

    /// Add a point vector field `f(node, position)` (a velocity `G x + ũ` needs the
    /// position of the point, not only its node).
    pub fn add_vector(&mut self, name: &str, f: impl Fn(usize, [f64; 2]) -> [f64; 2]) {
        let v = self
            .point_node
            .iter()
            .zip(&self.grid.points)
            .map(|(&n, p)| {
                let u = f(n, [p[0], p[1]]);
                [u[0], u[1], 0.0]
            })
            .collect();
        self.grid.point_vectors.push((name.to_string(), v));
    }

    /// `copies[0] × copies[1]` translates of the cell's grid by `i L1 + j L2` (`i` fastest,
    /// from 0), with cell data `image` numbering them (0: the cell itself): a patch of the
    /// foam ([`translates`], no vector field moved; a velocity with a macroscopic gradient is
    /// the caller's to name there).
    pub fn tiled(&self, copies: [usize; 2]) -> UnstructuredGrid {
        let shifts: Vec<[i32; 2]> = (0..copies[1])
            .flat_map(|j| (0..copies[0]).map(move |i| [i as i32, j as i32]))
            .collect();
        translates(&self.grid, self.lattice, &shifts, &[])
    }
}

/// Translates of a periodic cell's `grid`, image `k` moved by `t = i L1 + j L2` with
/// `[i, j] = shifts[k]` (`lattice = [L1, L2]`), with cell data `image` numbering them (k).
/// Cells, point and cell data and field data are copied; a point vector named in
/// `moving` with its gradient G is a velocity periodic up to that macroscopic gradient,
/// `u(x + t) = u(x) + G t`, and is `u + G t` on the image moved by t; other vectors are
/// copied. Points on the sides between images are not merged.
pub fn translates(
    grid: &UnstructuredGrid,
    lattice: [[f64; 2]; 2],
    shifts: &[[i32; 2]],
    moving: &[(&str, [[f64; 2]; 2])],
) -> UnstructuredGrid {
    let g = grid;
    let [l1, l2] = lattice;
    let n = shifts.len();
    let (np, nc) = (g.points.len(), g.cells.len());
    let mut out = UnstructuredGrid {
        field_data: g.field_data.clone(),
        points: Vec::with_capacity(np * n),
        cells: Vec::with_capacity(nc * n),
        ..Default::default()
    };
    let offsets: Vec<[f64; 2]> = shifts
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (f64::from(i), f64::from(j));
            [i * l1[0] + j * l2[0], i * l1[1] + j * l2[1]]
        })
        .collect();
    let mut image = Vec::with_capacity(nc * n);
    for (copy, t) in offsets.iter().enumerate() {
        let base = out.points.len();
        out.points
            .extend(g.points.iter().map(|p| [p[0] + t[0], p[1] + t[1], p[2]]));
        out.cells.extend(
            g.cells
                .iter()
                .map(|(ty, c)| (*ty, c.iter().map(|&k| k + base).collect::<Vec<_>>())),
        );
        image.extend(std::iter::repeat_n(copy as f64, nc));
    }
    out.point_data = g
        .point_data
        .iter()
        .map(|(name, v)| (name.clone(), v.repeat(n)))
        .collect();
    out.point_vectors = g
        .point_vectors
        .iter()
        .map(|(name, v)| {
            let values = match moving.iter().find(|(m, _)| m == name) {
                Some((_, gr)) => offsets
                    .iter()
                    .flat_map(|t| {
                        let du = [gr[0][0] * t[0] + gr[0][1] * t[1], gr[1][0] * t[0] + gr[1][1] * t[1]];
                        v.iter().map(move |u| [u[0] + du[0], u[1] + du[1], u[2]])
                    })
                    .collect(),
                None => v.repeat(n),
            };
            (name.clone(), values)
        })
        .collect();
    out.cell_data = g
        .cell_data
        .iter()
        .map(|(name, v)| (name.clone(), v.repeat(n)))
        .collect();
    out.cell_data.push(("image".to_string(), image));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesher::MeshOptions;
    use crate::fem::torus_mesh::{PeriodicBubble, mesh_torus};
    use crate::geom::lattice::Lattice;

    /// The area of the quadratic triangles of a grid (exact for the P2 map, 3-point rule).
    fn grid_area(g: &UnstructuredGrid) -> f64 {
        let rule = crate::fem::quadrature::triangle(2);
        let rv = crate::fem::basis::ReferenceValues::new(&rule);
        g.cells
            .iter()
            .map(|(_, c)| {
                let x: [[f64; 2]; 6] = std::array::from_fn(|k| [g.points[c[k]][0], g.points[c[k]][1]]);
                (0..rv.len()).map(|q| rv.point(&x, q).1).sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn a_periodic_grid_draws_every_element_whole_and_tiles_the_foam() {
        let l = Lattice::new([1.0, 0.0], [0.35, 0.95]).unwrap();
        let b = [
            PeriodicBubble {
                centre: [0.02, 0.5],
                radius: 0.18,
            },
            PeriodicBubble {
                centre: [0.97, 0.93],
                radius: 0.15,
            },
        ];
        let mesh = mesh_torus(&l, &b, &MeshOptions::with_h(0.08), None).unwrap();
        let mut pg = periodic_grid(&mesh);
        pg.grid.validate().unwrap();
        assert_eq!(pg.grid.cells.len(), mesh.triangles.len());
        // More points than nodes: the nodes on the sides appear in two or more frames.
        assert!(pg.grid.points.len() > mesh.n_nodes());
        assert!((grid_area(&pg.grid) - mesh.fluid_area()).abs() < 1e-12);
        // Every cell is the element in its frame.
        for (t, (_, c)) in pg.grid.cells.iter().enumerate() {
            let x = mesh.element_nodes(t);
            for k in 0..6 {
                let p = pg.grid.points[c[k]];
                assert!((p[0] - x[k][0]).abs() < 1e-15 && (p[1] - x[k][1]).abs() < 1e-15);
            }
        }
        let nodal: Vec<f64> = (0..mesh.n_nodes()).map(|n| n as f64).collect();
        pg.add_nodal("node", &nodal);
        let g = [[0.1, 0.02], [0.02, -0.05]];
        pg.add_vector("u", |_, x| {
            [g[0][0] * x[0] + g[0][1] * x[1], g[1][0] * x[0] + g[1][1] * x[1]]
        });
        pg.grid.validate().unwrap();
        let patch = pg.tiled([2, 3]);
        patch.validate().unwrap();
        assert_eq!(patch.cells.len(), 6 * mesh.triangles.len());
        assert!((grid_area(&patch) - 6.0 * mesh.fluid_area()).abs() < 1e-11);
        let image = &patch.cell_data.iter().find(|(n, _)| n == "image").unwrap().1;
        assert_eq!(image[0], 0.0);
        assert_eq!(image[image.len() - 1], 5.0);
    }
}
