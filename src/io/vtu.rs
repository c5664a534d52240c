//! VTK XML output for ParaView: unstructured grids (`.vtu`) and time
//! collections (`.pvd`), ASCII, written by hand (the format is small; see
//! ARCHITECTURE.md for why not vtkio).
//!
//! [`UnstructuredGrid`] is independent of the models: points, cells of any
//! VTK type, and named point and cell fields. [`profiles_grid`] lays the radial
//! profiles of the 1-D models out as a chain of segments per bubble along the x axis
//! (x = r), so that ParaView's *Plot Data* shows each field against radius.
//!
//! [`read_vtu`] and [`read_pvd`] read back what [`UnstructuredGrid::to_xml`] and
//! [`write_pvd`] write (ASCII arrays, one piece), so that figure scripts can draw the
//! fields of a finished run. They are not general VTK readers: binary or appended
//! arrays, and cell types other than [`CellType`]'s, are reported as errors.

use crate::model::Profile;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
        crate::model::write_atomically(path, self.to_xml().as_bytes())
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
    crate::model::write_atomically(path, s.as_bytes())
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

// ---------------------------------------------------------------------------
// Reading back.

/// What is wrong with a `.vtu` or `.pvd` document.
#[derive(Debug, thiserror::Error)]
pub enum VtuProblem {
    /// The file could not be read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not the XML these writers produce (an unclosed tag, a missing attribute, ...).
    #[error("{0}")]
    Syntax(String),
    /// A required array is absent.
    #[error("no `{0}` array")]
    MissingArray(String),
    /// An array has the wrong number of values.
    #[error("array `{array}` has {found} values, expected {expected}")]
    Count {
        /// Which array.
        array: String,
        /// The number its context requires.
        expected: usize,
        /// The number it holds.
        found: usize,
    },
    /// A value that is not a number (or not an index where one is needed).
    #[error("array `{array}`: `{token}` is not a valid value")]
    BadNumber {
        /// Which array.
        array: String,
        /// The offending text (shortened).
        token: String,
    },
    /// Well-formed, but not a grid this module can hold (an unknown cell type, an index out of range, ...).
    #[error("{0}")]
    Invalid(String),
}

/// A `.vtu` or `.pvd` file that could not be read: the file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("reading `{}`: {problem}", path.display())]
pub struct VtuReadError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    #[source]
    pub problem: VtuProblem,
}

/// Read a `.vtu` file written by [`UnstructuredGrid::write`] (see [`parse_vtu`]).
pub fn read_vtu(path: &Path) -> Result<UnstructuredGrid, VtuReadError> {
    let at = |problem| VtuReadError {
        path: path.to_path_buf(),
        problem,
    };
    let text = std::fs::read_to_string(path).map_err(|e| at(e.into()))?;
    parse_vtu(&text).map_err(at)
}

/// Parse a `.vtu` document as written by [`UnstructuredGrid::to_xml`]: the data-set
/// `FieldData`, one `Piece` with its points, cells (connectivity, offsets, types),
/// point data (arrays of three components become [`UnstructuredGrid::point_vectors`])
/// and cell data. Every count is checked against `NumberOfPoints`/`NumberOfCells`, and the
/// result against [`UnstructuredGrid::validate`].
pub fn parse_vtu(text: &str) -> Result<UnstructuredGrid, VtuProblem> {
    #[derive(Clone, Copy, PartialEq)]
    enum Section {
        Other,
        FieldData,
        Points,
        Cells,
        PointData,
        CellData,
    }
    let mut grid = UnstructuredGrid::default();
    let mut section = Section::Other;
    let mut piece: Option<(usize, usize)> = None;
    let mut root = false;
    let (mut points, mut connectivity, mut offsets, mut types) = (None, None, None, None);
    let mut pos = 0;
    while let Some(tag) = next_tag(text, pos)? {
        pos = tag.end;
        if tag.closing {
            if matches!(
                tag.name,
                "FieldData" | "Points" | "Cells" | "PointData" | "CellData" | "Piece"
            ) {
                section = Section::Other;
            }
            continue;
        }
        match tag.name {
            "VTKFile" => {
                let kind = tag.attr("type").unwrap_or("");
                if kind != "UnstructuredGrid" {
                    return Err(VtuProblem::Invalid(format!(
                        "a VTK file of type `{kind}`, not an UnstructuredGrid"
                    )));
                }
                root = true;
            }
            "Piece" => {
                if piece.is_some() {
                    return Err(VtuProblem::Invalid("more than one Piece".into()));
                }
                piece = Some((tag.count("NumberOfPoints")?, tag.count("NumberOfCells")?));
            }
            "FieldData" => section = Section::FieldData,
            "Points" => section = Section::Points,
            "Cells" => section = Section::Cells,
            "PointData" => section = Section::PointData,
            "CellData" => section = Section::CellData,
            "DataArray" => {
                let body = if tag.self_closing {
                    ""
                } else {
                    let close = text[pos..]
                        .find("</DataArray>")
                        .ok_or_else(|| VtuProblem::Syntax(format!("unclosed DataArray at byte {}", tag.start)))?;
                    let body = &text[pos..pos + close];
                    pos += close + "</DataArray>".len();
                    body
                };
                if let Some(format) = tag.attr("format")
                    && format != "ascii"
                {
                    return Err(VtuProblem::Invalid(format!(
                        "DataArray in `{format}` format: only ascii is read"
                    )));
                }
                let name = tag.attr("Name").map(str::to_string);
                let components = match tag.attr("NumberOfComponents") {
                    None => 1,
                    Some(_) => tag.count("NumberOfComponents")?,
                };
                let named = || {
                    name.clone()
                        .ok_or_else(|| VtuProblem::Syntax(format!("DataArray without a Name at byte {}", tag.start)))
                };
                match section {
                    Section::Points => points = Some(floats("Points", body)?),
                    Section::Cells => {
                        let name = named()?;
                        let v = indices(&name, body)?;
                        match name.as_str() {
                            "connectivity" => connectivity = Some(v),
                            "offsets" => offsets = Some(v),
                            "types" => types = Some(v),
                            _ => {}
                        }
                    }
                    Section::FieldData => {
                        let name = named()?;
                        let v = floats(&name, body)?;
                        if tag.attr("NumberOfTuples").is_some() {
                            let n = tag.count("NumberOfTuples")? * components;
                            if n != v.len() {
                                return Err(count(&name, n, v.len()));
                            }
                        }
                        grid.field_data.push((name, v));
                    }
                    Section::PointData | Section::CellData => {
                        let name = named()?;
                        let v = floats(&name, body)?;
                        let (n_points, n_cells) =
                            piece.ok_or_else(|| VtuProblem::Syntax(format!("data array `{name}` outside a Piece")))?;
                        let n = if section == Section::PointData {
                            n_points
                        } else {
                            n_cells
                        };
                        if v.len() != components * n {
                            return Err(count(&name, components * n, v.len()));
                        }
                        match (section, components) {
                            (Section::PointData, 3) => {
                                let vectors = v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
                                grid.point_vectors.push((name, vectors));
                            }
                            (Section::PointData, 1) => grid.point_data.push((name, v)),
                            (_, 1) => grid.cell_data.push((name, v)),
                            (_, k) => {
                                return Err(VtuProblem::Invalid(format!(
                                    "array `{name}` has {k} components: only scalars (and 3-vectors of points) are read"
                                )));
                            }
                        }
                    }
                    Section::Other => {}
                }
            }
            _ => {}
        }
    }
    if !root {
        return Err(VtuProblem::Syntax("no <VTKFile> element".into()));
    }
    let (n_points, n_cells) = piece.ok_or_else(|| VtuProblem::Syntax("no <Piece> element".into()))?;
    let points = points.ok_or_else(|| VtuProblem::MissingArray("Points".into()))?;
    if points.len() != 3 * n_points {
        return Err(count("Points", 3 * n_points, points.len()));
    }
    grid.points = points.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let connectivity = connectivity.ok_or_else(|| VtuProblem::MissingArray("connectivity".into()))?;
    let offsets = offsets.ok_or_else(|| VtuProblem::MissingArray("offsets".into()))?;
    let types = types.ok_or_else(|| VtuProblem::MissingArray("types".into()))?;
    if offsets.len() != n_cells {
        return Err(count("offsets", n_cells, offsets.len()));
    }
    if types.len() != n_cells {
        return Err(count("types", n_cells, types.len()));
    }
    let total = offsets.last().copied().unwrap_or(0);
    if connectivity.len() != total {
        return Err(count("connectivity", total, connectivity.len()));
    }
    let mut start = 0;
    for (i, (&end, &code)) in offsets.iter().zip(&types).enumerate() {
        let kind = u64::try_from(code)
            .ok()
            .and_then(CellType::from_vtk)
            .ok_or_else(|| VtuProblem::Invalid(format!("cell {i} has VTK type {code}, which is not read")))?;
        if end <= start || end > total {
            return Err(VtuProblem::Invalid(format!(
                "cell {i}: offset {end} does not follow offset {start}"
            )));
        }
        let n = end - start;
        if kind.n_points().is_some_and(|k| k != n) {
            return Err(VtuProblem::Invalid(format!("cell {i} of type {code} has {n} points")));
        }
        grid.cells.push((kind, connectivity[start..end].to_vec()));
        start = end;
    }
    grid.validate().map_err(VtuProblem::Invalid)?;
    Ok(grid)
}

/// Read a `.pvd` collection written by [`write_pvd`]: `(time, file)` pairs in the
/// order listed, each file resolved relative to the directory of the `.pvd`. The
/// files themselves are not opened.
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, PathBuf)>, VtuReadError> {
    let at = |problem| VtuReadError {
        path: path.to_path_buf(),
        problem,
    };
    let text = std::fs::read_to_string(path).map_err(|e| at(e.into()))?;
    let base = path.parent().unwrap_or(Path::new(""));
    parse_pvd(&text)
        .map(|v| v.into_iter().map(|(t, f)| (t, base.join(f))).collect())
        .map_err(at)
}

/// The `(timestep, file)` pairs of a `.pvd` document, files as written.
pub fn parse_pvd(text: &str) -> Result<Vec<(f64, String)>, VtuProblem> {
    let mut out = vec![];
    let mut root = false;
    let mut pos = 0;
    while let Some(tag) = next_tag(text, pos)? {
        pos = tag.end;
        if tag.closing {
            continue;
        }
        match tag.name {
            "VTKFile" => {
                let kind = tag.attr("type").unwrap_or("");
                if kind != "Collection" {
                    return Err(VtuProblem::Invalid(format!(
                        "a VTK file of type `{kind}`, not a Collection"
                    )));
                }
                root = true;
            }
            "DataSet" => {
                let get = |key: &str| {
                    tag.attr(key)
                        .ok_or_else(|| VtuProblem::Syntax(format!("DataSet without `{key}` at byte {}", tag.start)))
                };
                let step = get("timestep")?;
                let t: f64 = step.trim().parse().map_err(|_| VtuProblem::BadNumber {
                    array: "timestep".into(),
                    token: shorten(step),
                })?;
                out.push((t, get("file")?.to_string()));
            }
            _ => {}
        }
    }
    if !root {
        return Err(VtuProblem::Syntax("no <VTKFile> element".into()));
    }
    Ok(out)
}

fn count(array: &str, expected: usize, found: usize) -> VtuProblem {
    VtuProblem::Count {
        array: array.into(),
        expected,
        found,
    }
}

fn shorten(token: &str) -> String {
    match token.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &token[..i]),
        None => token.to_string(),
    }
}

fn floats(array: &str, body: &str) -> Result<Vec<f64>, VtuProblem> {
    body.split_ascii_whitespace()
        .map(|tok| {
            tok.parse::<f64>().map_err(|_| VtuProblem::BadNumber {
                array: array.into(),
                token: shorten(tok),
            })
        })
        .collect()
}

fn indices(array: &str, body: &str) -> Result<Vec<usize>, VtuProblem> {
    body.split_ascii_whitespace()
        .map(|tok| {
            tok.parse::<usize>().map_err(|_| VtuProblem::BadNumber {
                array: array.into(),
                token: shorten(tok),
            })
        })
        .collect()
}

/// One XML tag: `<name key="value" ...>`, `</name>` or `<name .../>`.
struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, String)>,
    closing: bool,
    self_closing: bool,
    /// Byte offsets of its `<` and just past its `>`.
    start: usize,
    end: usize,
}

impl Tag<'_> {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| *k == key).map(|(_, v)| v.as_str())
    }

    /// A non-negative integer attribute.
    fn count(&self, key: &str) -> Result<usize, VtuProblem> {
        let v = self
            .attr(key)
            .ok_or_else(|| VtuProblem::Syntax(format!("<{}> without `{key}` at byte {}", self.name, self.start)))?;
        v.trim().parse().map_err(|_| VtuProblem::BadNumber {
            array: key.into(),
            token: shorten(v),
        })
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// The next tag at or after byte `from`, skipping the XML declaration and comments.
fn next_tag(text: &str, mut from: usize) -> Result<Option<Tag<'_>>, VtuProblem> {
    loop {
        let Some(rel) = text.get(from..).and_then(|t| t.find('<')) else {
            return Ok(None);
        };
        let start = from + rel;
        let rest = &text[start..];
        let unclosed = |what: &str| VtuProblem::Syntax(format!("unclosed {what} at byte {start}"));
        if rest.starts_with("<?") {
            from = start + rest.find("?>").ok_or_else(|| unclosed("declaration"))? + 2;
            continue;
        }
        if rest.starts_with("<!--") {
            from = start + rest.find("-->").ok_or_else(|| unclosed("comment"))? + 3;
            continue;
        }
        let close = rest.find('>').ok_or_else(|| unclosed("tag"))?;
        let inner = &rest[1..close];
        let end = start + close + 1;
        let (closing, inner) = match inner.strip_prefix('/') {
            Some(i) => (true, i),
            None => (false, inner),
        };
        let (self_closing, inner) = match inner.strip_suffix('/') {
            Some(i) => (true, i),
            None => (false, inner),
        };
        let name_end = inner.find(|c: char| c.is_ascii_whitespace()).unwrap_or(inner.len());
        let name = &inner[..name_end];
        if name.is_empty() {
            return Err(VtuProblem::Syntax(format!("empty tag at byte {start}")));
        }
        let mut attrs = vec![];
        let mut a = inner[name_end..].trim_start();
        while !a.is_empty() {
            let bad = || VtuProblem::Syntax(format!("malformed attribute in <{name}> at byte {start}"));
            let eq = a.find('=').ok_or_else(bad)?;
            let key = a[..eq].trim();
            let after = a[eq + 1..].trim_start();
            let quote = after
                .chars()
                .next()
                .filter(|c| *c == '"' || *c == '\'')
                .ok_or_else(bad)?;
            let value_end = after[1..].find(quote).ok_or_else(bad)?;
            if key.is_empty() {
                return Err(bad());
            }
            attrs.push((key, unescape(&after[1..1 + value_end])));
            a = after[value_end + 2..].trim_start();
        }
        return Ok(Some(Tag {
            name,
            attrs,
            closing,
            self_closing,
            start,
            end,
        }));
    }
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

    /// A grid with every kind of cell and data, and values that test the number format.
    fn everything() -> UnstructuredGrid {
        let pts: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 / 3.0, (i as f64).sqrt() * 1e-300, -2.5e10 * i as f64])
            .collect();
        UnstructuredGrid {
            points: pts,
            cells: vec![
                (CellType::QuadraticTriangle, vec![0, 1, 2, 3, 4, 5]),
                (CellType::Triangle, vec![5, 6, 7]),
                (CellType::Line, vec![7, 0]),
                (CellType::PolyLine, vec![1, 2, 3, 4]),
            ],
            point_data: vec![
                ("c".into(), (0..8).map(|i| 0.1 * i as f64).collect()),
                (
                    "P & <q>".into(),
                    vec![f64::NAN, 1.0, -0.0, 5e-324, 1e308, 2.0, 3.0, 4.0],
                ),
            ],
            cell_data: vec![
                ("eigenvalue_difference_A".into(), vec![1.0 / 7.0, 2.0, 0.0, f64::NAN]),
                ("A_xx".into(), vec![1.0, 1.5, 2.0, 2.5]),
            ],
            point_vectors: vec![(
                "velocity".into(),
                (0..8).map(|i| [i as f64, -(i as f64), 0.5]).collect(),
            )],
            field_data: vec![
                ("TimeValue".into(), vec![0.3]),
                ("mirror_lines".into(), vec![0.0, -1.0, 0.0, 0.5, 0.75, 3.1]),
                ("empty".into(), vec![]),
            ],
        }
    }

    /// Equality with NaN equal to NaN.
    fn same(a: &UnstructuredGrid, b: &UnstructuredGrid) -> bool {
        let eq = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
        let scalars = |u: &[(String, Vec<f64>)], v: &[(String, Vec<f64>)]| {
            u.len() == v.len()
                && u.iter()
                    .zip(v)
                    .all(|(p, q)| p.0 == q.0 && p.1.len() == q.1.len() && p.1.iter().zip(&q.1).all(|(x, y)| eq(*x, *y)))
        };
        let flat = |u: &[[f64; 3]], v: &[[f64; 3]]| {
            u.len() == v.len() && u.iter().flatten().zip(v.iter().flatten()).all(|(x, y)| eq(*x, *y))
        };
        flat(&a.points, &b.points)
            && a.cells == b.cells
            && scalars(&a.point_data, &b.point_data)
            && scalars(&a.cell_data, &b.cell_data)
            && scalars(&a.field_data, &b.field_data)
            && a.point_vectors.len() == b.point_vectors.len()
            && a.point_vectors
                .iter()
                .zip(&b.point_vectors)
                .all(|(p, q)| p.0 == q.0 && flat(&p.1, &q.1))
    }

    #[test]
    fn a_grid_reads_back_as_written() {
        let g = everything();
        let back = parse_vtu(&g.to_xml()).unwrap();
        assert!(same(&g, &back), "{back:?}");
        // Through a file, and a collection of them.
        let dir = crate::io::output::tests::temp_dir("vtu-read");
        std::fs::create_dir_all(dir.join("fields")).unwrap();
        g.write(&dir.join("fields/a.vtu")).unwrap();
        assert!(same(&g, &read_vtu(&dir.join("fields/a.vtu")).unwrap()));
        let pvd = dir.join("x.pvd");
        write_pvd(&pvd, &[(0.1, "fields/a.vtu".into()), (3.0, "fields/b & c.vtu".into())]).unwrap();
        let e = read_pvd(&pvd).unwrap();
        assert_eq!(
            e,
            vec![(0.1, dir.join("fields/a.vtu")), (3.0, dir.join("fields/b & c.vtu"))]
        );
        let empty = UnstructuredGrid::default();
        assert!(same(&empty, &parse_vtu(&empty.to_xml()).unwrap()));
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let x = everything().to_xml();
        // Every truncation fails cleanly (most are errors; none panics).
        for cut in (0..x.len()).step_by(7) {
            if x.is_char_boundary(cut) {
                let _ = parse_vtu(&x[..cut]);
            }
        }
        assert!(parse_vtu(&x[..x.len() / 2]).is_err());
        let err = |s: String| parse_vtu(&s).unwrap_err().to_string();
        assert!(err(x.replace(" 3e-1 ", " 3e-1x ")).contains("array `TimeValue`: `3e-1x` is not a valid value"));
        assert!(err(x.replace("NumberOfPoints=\"8\"", "NumberOfPoints=\"9\"")).contains("has 8 values, expected 9"));
        assert!(err(x.replace("Name=\"offsets\"", "Name=\"offs\"")).contains("no `offsets` array"));
        assert!(err(x.replace("> 22 5 3 4 <", "> 22 5 3 9 <")).contains("type 9"));
        assert!(err(x.replace("> 0 1 2 3 4 5 5 6 7 7 0", "> 0 1 2 3 4 5 5 6 7 7 80")).contains("point 80"));
        assert!(err(x.replace("NumberOfTuples=\"1\"", "NumberOfTuples=\"2\"")).contains("TimeValue"));
        assert!(err(x.replace("format=\"ascii\"", "format=\"binary\"")).contains("binary"));
        assert!(
            err(x.replace("<Piece", "<Piece NumberOfPoints=\"0\" NumberOfCells=\"0\"/><Piece"))
                .contains("more than one")
        );
        assert!(err("garbage".into()).contains("VTKFile"));
        assert!(err("<VTKFile type=\"Collection\">".into()).contains("Collection"));
        assert!(err("<VTKFile type=\"UnstructuredGrid\"><Piece NumberOfPoints=\"-1\"".into()).contains("unclosed"));
        // A missing file names the file.
        let e = read_vtu(Path::new("/nonexistent/f.vtu")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/f.vtu"), "{e}");
        assert!(
            parse_pvd("<VTKFile type=\"Collection\"><DataSet file=\"a\"/>")
                .unwrap_err()
                .to_string()
                .contains("timestep")
        );
        assert!(parse_pvd("<VTKFile type=\"Collection\"><DataSet timestep=\"x\" file=\"a\"/>").is_err());
    }
}
