//! VTK XML output for ParaView: unstructured grids (`.vtu`) and time
//! collections (`.pvd`), ASCII, written by hand (the format is small; see
//! ARCHITECTURE.md for why not vtkio).
//!
//! [`UnstructuredGrid`] is independent of the models: points, cells of any
//! VTK type, and named point and cell fields. [`profiles_grid`] lays the radial
//! profiles of the 1-D models out as a chain of segments per bubble along the x axis
//! (x = r), so that ParaView's *Plot Data* shows each field against radius.

use crate::model::Profile;
use std::fmt::Write as _;
use std::path::Path;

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

fn data_array(out: &mut String, name: &str, values: &[f64]) {
    let _ = write!(
        out,
        "        <DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
        xml_escape(name)
    );
    for v in values {
        // VTK reads "nan"/"inf" poorly: non-finite values are written as NaN, which it accepts.
        if v.is_finite() {
            let _ = write!(out, " {v:e}");
        } else {
            out.push_str(" NaN");
        }
    }
    out.push_str(" </DataArray>\n");
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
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

    /// The `.vtu` document.
    pub fn to_xml(&self) -> String {
        let mut s = String::new();
        s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n");
        if !self.field_data.is_empty() {
            s.push_str("    <FieldData>\n");
            for (name, v) in &self.field_data {
                let _ = write!(
                    s,
                    "      <DataArray type=\"Float64\" Name=\"{}\" NumberOfTuples=\"{}\" format=\"ascii\">",
                    xml_escape(name),
                    v.len()
                );
                for x in v {
                    let _ = write!(s, " {}", if x.is_finite() { format!("{x:e}") } else { "NaN".into() });
                }
                s.push_str(" </DataArray>\n");
            }
            s.push_str("    </FieldData>\n");
        }
        let _ = writeln!(
            s,
            "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
            self.points.len(),
            self.cells.len()
        );
        s.push_str("      <Points>\n");
        let flat: Vec<f64> = self.points.iter().flatten().copied().collect();
        s.push_str("        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">");
        for v in &flat {
            let _ = write!(s, " {v:e}");
        }
        s.push_str(" </DataArray>\n      </Points>\n      <Cells>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
        for (_, c) in &self.cells {
            for p in c {
                let _ = write!(s, " {p}");
            }
        }
        s.push_str(" </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
        let mut off = 0;
        for (_, c) in &self.cells {
            off += c.len();
            let _ = write!(s, " {off}");
        }
        s.push_str(" </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
        for (t, _) in &self.cells {
            let _ = write!(s, " {}", *t as u8);
        }
        s.push_str(" </DataArray>\n      </Cells>\n      <PointData>\n");
        for (name, v) in &self.point_data {
            data_array(&mut s, name, v);
        }
        for (name, v) in &self.point_vectors {
            let _ = write!(
                s,
                "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"3\" format=\"ascii\">",
                xml_escape(name)
            );
            for c in v.iter().flatten() {
                let _ = write!(s, " {}", if c.is_finite() { format!("{c:e}") } else { "NaN".into() });
            }
            s.push_str(" </DataArray>\n");
        }
        s.push_str("      </PointData>\n      <CellData>\n");
        for (name, v) in &self.cell_data {
            data_array(&mut s, name, v);
        }
        s.push_str("      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
        s
    }

    /// Write the `.vtu` file.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        self.validate().map_err(std::io::Error::other)?;
        std::fs::write(path, self.to_xml())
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

/// Write a `.pvd` collection: `(time, file relative to the .pvd)` pairs.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{t:e}\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    std::fs::write(path, s)
}

/// The radial profiles as a chain of line segments per bubble along the x axis (x = r),
/// with the profile fields and the Lagrangian coordinate as point data and the
/// bubble number as cell data.
pub fn profiles_grid(profiles: &[Profile]) -> UnstructuredGrid {
    let mut g = UnstructuredGrid::default();
    let names: Vec<String> = profiles
        .first()
        .map_or(vec![], |p| p.fields.iter().map(|f| f.0.clone()).collect());
    let mut data: Vec<Vec<f64>> = vec![vec![]; names.len()];
    let mut x_lagrange = vec![];
    let mut bubble = vec![];
    for p in profiles {
        let start = g.points.len();
        g.points.extend(p.r.iter().map(|&r| [r, 0.0, 0.0]));
        for j in start + 1..g.points.len() {
            g.cells.push((CellType::Line, vec![j - 1, j]));
            bubble.push(p.bubble as f64);
        }
        x_lagrange.extend(&p.x);
        for (k, name) in names.iter().enumerate() {
            let field = p
                .fields
                .iter()
                .find(|f| &f.0 == name)
                .map_or(vec![f64::NAN; p.r.len()], |f| f.1.clone());
            data[k].extend(field);
        }
    }
    g.point_data = names.into_iter().zip(data).collect();
    g.point_data.push(("x_lagrangian".into(), x_lagrange));
    g.cell_data.push(("bubble".into(), bubble));
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_grid_round_trips_structure() {
        let g = UnstructuredGrid {
            points: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            cells: vec![(CellType::Triangle, vec![0, 1, 2])],
            point_data: vec![("u".into(), vec![1.0, 2.0, f64::NAN])],
            cell_data: vec![("area".into(), vec![0.5])],
            point_vectors: vec![("velocity".into(), vec![[1.0, 0.0, 0.0]; 3])],
            field_data: vec![("TimeValue".into(), vec![2.5])],
        };
        assert!(g.validate().is_ok());
        let x = g.to_xml();
        assert!(x.contains("NumberOfPoints=\"3\" NumberOfCells=\"1\""));
        assert!(x.contains("Name=\"offsets\" format=\"ascii\"> 3 </DataArray>"));
        assert!(x.contains("Name=\"types\" format=\"ascii\"> 5 </DataArray>"));
        assert!(x.contains(" NaN"));
        assert!(x.contains("Name=\"velocity\" NumberOfComponents=\"3\""));
        assert!(x.contains("<FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\"> 2.5e0 </DataArray>"));
        let short = UnstructuredGrid {
            point_vectors: vec![("velocity".into(), vec![[1.0, 0.0, 0.0]; 2])],
            ..g.clone()
        };
        assert!(short.validate().unwrap_err().contains("velocity"));
        let bad = UnstructuredGrid {
            cells: vec![(CellType::Line, vec![0, 7])],
            ..g.clone()
        };
        assert!(bad.validate().unwrap_err().contains("point 7"));
    }

    #[test]
    fn profiles_become_one_chain_of_segments_per_bubble() {
        let p = |b, n: usize| Profile {
            bubble: b,
            x: (0..n).map(|i| i as f64).collect(),
            r: (0..n).map(|i| 1.0 + i as f64).collect(),
            fields: vec![("A_rr".into(), vec![1.0; n])],
        };
        let g = profiles_grid(&[p(1, 4), p(2, 4)]);
        assert_eq!(g.points.len(), 8);
        assert_eq!(g.cells.len(), 6);
        assert_eq!(g.cells[3], (CellType::Line, vec![4, 5]));
        assert_eq!(g.cell_data[0].1, vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
        assert!(g.validate().is_ok());
    }
}
