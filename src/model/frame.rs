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
