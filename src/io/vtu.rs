//! VTK XML output for ParaView: unstructured grids (`.vtu`) and time
//! collections (`.pvd`), written by hand (the format is small; see
//! ARCHITECTURE.md for why not vtkio).
//!
//! [`UnstructuredGrid`] (`model::frame`, the frame every 2-D model hands its observer) is
//! independent of the models: points, cells of any VTK type, and named point and cell
//! fields; this module writes and reads it. [`profiles_grid`] lays the radial
//! profiles of the 1-D models out as a chain of segments per bubble along the x axis
//! (x = r), so that ParaView's *Plot Data* shows each field against radius.
//!
//! Arrays are written in one of three [`Encoding`]s: ASCII, VTK's inline base64 binary,
//! or the same zlib-compressed (the default of [`UnstructuredGrid::write`]: a default
//! run's cell frame is 2.2 times smaller than in ASCII, its foam frame 3 times,
//! docs/paraview.md; see [`Encoding`] for the byte layout).
//!
//! [`read_vtu`] and [`read_pvd`] read back what [`UnstructuredGrid::write`] and
//! [`write_pvd`] write (one piece; ASCII or inline binary arrays, UInt32 or UInt64
//! headers, zlib-compressed or not), so that figure scripts can draw the fields of a
//! finished run. They are not general VTK readers: appended data, other compressors,
//! and cell types other than [`CellType`]'s are reported as errors.

use crate::model::Profile;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use crate::model::frame::{CellType, UnstructuredGrid, mesh_grid};

/// How the arrays of a `.vtu` file are stored.
///
/// * `Ascii`: numbers as text (`{:e}`, NaN for non-finite values): easy to read and diff,
///   about twice the bytes of the binary forms and slower to read.
/// * `Binary`: VTK's inline binary, `format="binary"`: the little-endian bytes of the array
///   after a `UInt64` header holding their number, the whole base64-encoded as one stream.
/// * `BinaryZlib`: the same with `compressor="vtkZLibDataCompressor"`: the bytes are cut
///   into blocks of [`ZLIB_BLOCK`] bytes, each zlib-compressed; the header
///   `[blocks, block size, size of the last block, compressed size of each block]`
///   (`UInt64` each) is base64-encoded on its own, followed by the compressed blocks
///   base64-encoded together.
///
/// All three keep every `f64` to the bit except the ASCII form, which writes NaN payloads
/// and infinities as `NaN`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// Text.
    Ascii,
    /// Base64 of the raw bytes.
    Binary,
    /// Base64 of zlib-compressed blocks (the default).
    #[default]
    BinaryZlib,
}

/// Uncompressed bytes per zlib block (VTK's default).
pub const ZLIB_BLOCK: usize = 1 << 15;

/// The zlib level of [`Encoding::BinaryZlib`]: the fastest (level 1). Floating-point
/// fields compress little at any level (their low mantissa bits are noise): on the
/// frames of the default run level 1 wrote files 1–4 % larger than zlib's default
/// level 6 and compressed them 3–5 times faster (docs/benchmarks.md). Any level reads
/// back the same; the blocks are compressed in parallel.
pub const ZLIB_LEVEL: flate2::Compression = flate2::Compression::fast();

static DEFAULT_ENCODING: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Set the encoding of [`UnstructuredGrid::write`] for the whole process (the
/// `--vtu-format` option of the command line).
pub fn set_default_encoding(encoding: Encoding) {
    let code = match encoding {
        Encoding::Ascii => 0,
        Encoding::Binary => 1,
        Encoding::BinaryZlib => 2,
    };
    DEFAULT_ENCODING.store(code, std::sync::atomic::Ordering::Relaxed);
}

/// The encoding of [`UnstructuredGrid::write`]: [`Encoding::BinaryZlib`] unless
/// [`set_default_encoding`] said otherwise.
pub fn default_encoding() -> Encoding {
    match DEFAULT_ENCODING.load(std::sync::atomic::Ordering::Relaxed) {
        0 => Encoding::Ascii,
        1 => Encoding::Binary,
        _ => Encoding::BinaryZlib,
    }
}

/// The values of one array, in the VTK type they are written as.
enum Values<'a> {
    F64(&'a [f64]),
    I64(Vec<i64>),
    U8(Vec<u8>),
}

impl Values<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::U8(_) => "UInt8",
        }
    }

    fn le_bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }
}

/// The base64 text of `bytes` in `encoding` (module docs of [`Encoding`]).
fn binary_payload(bytes: &[u8], zlib: bool) -> String {
    use base64::Engine as _;
    let b64 = &base64::engine::general_purpose::STANDARD;
    if !zlib {
        let mut all = (bytes.len() as u64).to_le_bytes().to_vec();
        all.extend_from_slice(bytes);
        return b64.encode(all);
    }
    // The blocks are independent: compressed in parallel, kept in order.
    use rayon::prelude::*;
    let blocks: Vec<Vec<u8>> = bytes
        .par_chunks(ZLIB_BLOCK)
        .map(|chunk| {
            use std::io::Write as _;
            let mut z = flate2::write::ZlibEncoder::new(Vec::with_capacity(chunk.len() / 2), ZLIB_LEVEL);
            // Writing to a Vec cannot fail.
            let _ = z.write_all(chunk);
            z.finish().unwrap_or_default()
        })
        .collect();
    let last = bytes.len() - ZLIB_BLOCK * blocks.len().saturating_sub(1);
    let mut header: Vec<u64> = vec![blocks.len() as u64, ZLIB_BLOCK as u64, last as u64];
    header.extend(blocks.iter().map(|b| b.len() as u64));
    let header: Vec<u8> = header.iter().flat_map(|h| h.to_le_bytes()).collect();
    let mut text = b64.encode(header);
    text.push_str(&b64.encode(blocks.concat()));
    text
}

/// One `<DataArray>` element: `attrs` are the attributes before `format`.
fn data_array(out: &mut String, indent: &str, attrs: &str, values: Values<'_>, encoding: Encoding) {
    let kind = values.vtk_type();
    match encoding {
        Encoding::Ascii => {
            let _ = write!(out, "{indent}<DataArray type=\"{kind}\"{attrs} format=\"ascii\">");
            match &values {
                // VTK reads "nan"/"inf" poorly: non-finite values are written as NaN, which it accepts.
                Values::F64(v) => {
                    for x in *v {
                        if x.is_finite() {
                            let _ = write!(out, " {x:e}");
                        } else {
                            out.push_str(" NaN");
                        }
                    }
                }
                Values::I64(v) => {
                    for x in v {
                        let _ = write!(out, " {x}");
                    }
                }
                Values::U8(v) => {
                    for x in v {
                        let _ = write!(out, " {x}");
                    }
                }
            }
            out.push_str(" </DataArray>\n");
        }
        Encoding::Binary | Encoding::BinaryZlib => {
            let _ = write!(out, "{indent}<DataArray type=\"{kind}\"{attrs} format=\"binary\">");
            out.push_str(&binary_payload(&values.le_bytes(), encoding == Encoding::BinaryZlib));
            out.push_str("</DataArray>\n");
        }
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl UnstructuredGrid {
    /// The `.vtu` document with ASCII arrays (for tests and diffs; see [`Encoding`]).
    pub fn to_xml(&self) -> String {
        self.to_xml_with(Encoding::Ascii)
    }

    /// The `.vtu` document with its arrays in `encoding`.
    pub fn to_xml_with(&self, encoding: Encoding) -> String {
        let mut s = String::new();
        let compressor = if encoding == Encoding::BinaryZlib {
            " compressor=\"vtkZLibDataCompressor\""
        } else {
            ""
        };
        let _ = write!(
            s,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{compressor}>\n  <UnstructuredGrid>\n"
        );
        let name = |n: &str| format!(" Name=\"{}\"", xml_escape(n));
        if !self.field_data.is_empty() {
            s.push_str("    <FieldData>\n");
            for (n, v) in &self.field_data {
                let attrs = format!("{} NumberOfTuples=\"{}\"", name(n), v.len());
                data_array(&mut s, "      ", &attrs, Values::F64(v), encoding);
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
        data_array(
            &mut s,
            "        ",
            " NumberOfComponents=\"3\"",
            Values::F64(&flat),
            encoding,
        );
        s.push_str("      </Points>\n      <Cells>\n");
        let connectivity = self
            .cells
            .iter()
            .flat_map(|(_, c)| c.iter().map(|&p| p as i64))
            .collect();
        data_array(
            &mut s,
            "        ",
            &name("connectivity"),
            Values::I64(connectivity),
            encoding,
        );
        let offsets = self
            .cells
            .iter()
            .scan(0i64, |off, (_, c)| {
                *off += c.len() as i64;
                Some(*off)
            })
            .collect();
        data_array(&mut s, "        ", &name("offsets"), Values::I64(offsets), encoding);
        let types = self.cells.iter().map(|(t, _)| *t as u8).collect();
        data_array(&mut s, "        ", &name("types"), Values::U8(types), encoding);
        s.push_str("      </Cells>\n      <PointData>\n");
        for (n, v) in &self.point_data {
            data_array(&mut s, "        ", &name(n), Values::F64(v), encoding);
        }
        for (n, v) in &self.point_vectors {
            let flat: Vec<f64> = v.iter().flatten().copied().collect();
            let attrs = format!("{} NumberOfComponents=\"3\"", name(n));
            data_array(&mut s, "        ", &attrs, Values::F64(&flat), encoding);
        }
        s.push_str("      </PointData>\n      <CellData>\n");
        for (n, v) in &self.cell_data {
            data_array(&mut s, "        ", &name(n), Values::F64(v), encoding);
        }
        s.push_str("      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
        s
    }

    /// Write the `.vtu` file in the process's [`default_encoding`] (binary + zlib unless
    /// changed).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        self.write_with(path, default_encoding())
    }

    /// Write the `.vtu` file with its arrays in `encoding`.
    pub fn write_with(&self, path: &Path, encoding: Encoding) -> std::io::Result<()> {
        self.validate().map_err(std::io::Error::other)?;
        crate::model::write_atomically(path, self.to_xml_with(encoding).as_bytes())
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
    let mut layout = Layout::default();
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
                layout = Layout::of(&tag)?;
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
                let name = tag.attr("Name").map(str::to_string);
                let label = name.as_deref().unwrap_or(match section {
                    Section::Points => "Points",
                    _ => "DataArray",
                });
                let body = Payload::of(&tag, body, &layout, label)?;
                let components = match tag.attr("NumberOfComponents") {
                    None => 1,
                    Some(_) => tag.count("NumberOfComponents")?,
                };
                let named = || {
                    name.clone()
                        .ok_or_else(|| VtuProblem::Syntax(format!("DataArray without a Name at byte {}", tag.start)))
                };
                match section {
                    Section::Points => points = Some(floats("Points", &body)?),
                    Section::Cells => {
                        let name = named()?;
                        let v = indices(&name, &body)?;
                        match name.as_str() {
                            "connectivity" => connectivity = Some(v),
                            "offsets" => offsets = Some(v),
                            "types" => types = Some(v),
                            _ => {}
                        }
                    }
                    Section::FieldData => {
                        let name = named()?;
                        let v = floats(&name, &body)?;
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
                        let v = floats(&name, &body)?;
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

/// How the binary arrays of a file are laid out (attributes of `<VTKFile>`).
#[derive(Debug, Clone, Copy, Default)]
struct Layout {
    /// `header_type="UInt64"` (else UInt32, VTK's default).
    header64: bool,
    /// `compressor="vtkZLibDataCompressor"`.
    zlib: bool,
    /// `byte_order="BigEndian"`.
    big_endian: bool,
}

impl Layout {
    fn of(tag: &Tag<'_>) -> Result<Self, VtuProblem> {
        let header64 = match tag.attr("header_type").unwrap_or("UInt32") {
            "UInt32" => false,
            "UInt64" => true,
            other => {
                return Err(VtuProblem::Invalid(format!(
                    "header_type `{other}`: UInt32 or UInt64 are read"
                )));
            }
        };
        let zlib = match tag.attr("compressor") {
            None | Some("") => false,
            Some("vtkZLibDataCompressor") => true,
            Some(other) => {
                return Err(VtuProblem::Invalid(format!(
                    "compressor `{other}`: only vtkZLibDataCompressor is read"
                )));
            }
        };
        let big_endian = match tag.attr("byte_order").unwrap_or("LittleEndian") {
            "LittleEndian" => false,
            "BigEndian" => true,
            other => return Err(VtuProblem::Invalid(format!("byte_order `{other}`"))),
        };
        Ok(Self {
            header64,
            zlib,
            big_endian,
        })
    }

    fn header_size(&self) -> usize {
        if self.header64 { 8 } else { 4 }
    }

    /// The header integers at the start of `bytes`.
    fn header(&self, bytes: &[u8], n: usize) -> Option<Vec<u64>> {
        let w = self.header_size();
        (bytes.len() >= n * w).then(|| {
            bytes[..n * w]
                .chunks_exact(w)
                .map(|c| match (self.header64, self.big_endian) {
                    (true, false) => u64::from_le_bytes(c.try_into().unwrap_or_default()),
                    (true, true) => u64::from_be_bytes(c.try_into().unwrap_or_default()),
                    (false, false) => u64::from(u32::from_le_bytes(c.try_into().unwrap_or_default())),
                    (false, true) => u64::from(u32::from_be_bytes(c.try_into().unwrap_or_default())),
                })
                .collect()
        })
    }
}

/// The contents of one `<DataArray>`: its text, or its decoded bytes and their VTK type.
enum Payload<'a> {
    Text(&'a str),
    Bytes {
        bytes: Vec<u8>,
        kind: String,
        big_endian: bool,
    },
}

/// Base64 characters encoding `n` bytes (with padding).
fn b64_chars(n: usize) -> usize {
    n.div_ceil(3) * 4
}

impl<'a> Payload<'a> {
    /// Decode the body of a `<DataArray>` of `format` ascii or binary (module docs of
    /// [`Encoding`]); `array` names it in errors.
    fn of(tag: &Tag<'_>, body: &'a str, layout: &Layout, array: &str) -> Result<Self, VtuProblem> {
        use base64::Engine as _;
        let format = tag.attr("format").unwrap_or("ascii");
        match format {
            "ascii" => return Ok(Payload::Text(body)),
            "binary" => {}
            other => {
                return Err(VtuProblem::Invalid(format!(
                    "DataArray `{array}` in `{other}` format: ascii and binary are read"
                )));
            }
        }
        let bad = |what: String| VtuProblem::Invalid(format!("binary DataArray `{array}`: {what}"));
        let text: String = body.chars().filter(|c| !c.is_ascii_whitespace()).collect();
        let b64 = &base64::engine::general_purpose::STANDARD;
        let decode = |t: &str| b64.decode(t).map_err(|e| bad(format!("bad base64 ({e})")));
        let w = layout.header_size();
        let bytes = if !layout.zlib {
            let all = decode(&text)?;
            let n = layout.header(&all, 1).ok_or_else(|| bad("no header".into()))?[0];
            let data = &all[w..];
            if (data.len() as u64) < n {
                return Err(bad(format!("header says {n} bytes, {} follow", data.len())));
            }
            data[..n as usize].to_vec()
        } else {
            let first = text.get(..b64_chars(w)).ok_or_else(|| bad("no header".into()))?;
            let blocks = layout
                .header(&decode(first)?, 1)
                .ok_or_else(|| bad("no header".into()))?[0] as usize;
            if blocks > text.len() {
                return Err(bad(format!("header says {blocks} blocks")));
            }
            let head_chars = b64_chars((3 + blocks) * w);
            let head_text = text.get(..head_chars).ok_or_else(|| bad("short header".into()))?;
            let head = layout
                .header(&decode(head_text)?, 3 + blocks)
                .ok_or_else(|| bad("short header".into()))?;
            let (block, last) = (head[1] as usize, head[2] as usize);
            let compressed = decode(&text[head_chars..])?;
            let mut out = Vec::new();
            let mut at = 0usize;
            for (k, &size) in head[3..].iter().enumerate() {
                let size = size as usize;
                let chunk = compressed
                    .get(at..at.saturating_add(size))
                    .ok_or_else(|| bad(format!("block {k} of {size} bytes runs past the data")))?;
                at += size;
                let expect = if k + 1 == blocks { last } else { block };
                let mut plain = Vec::with_capacity(expect.min(1 << 20));
                use std::io::Read as _;
                flate2::read::ZlibDecoder::new(chunk)
                    .take(expect as u64 + 1)
                    .read_to_end(&mut plain)
                    .map_err(|e| bad(format!("block {k}: {e}")))?;
                if plain.len() != expect {
                    return Err(bad(format!(
                        "block {k} holds {} bytes, the header says {expect}",
                        plain.len()
                    )));
                }
                out.extend(plain);
            }
            out
        };
        Ok(Payload::Bytes {
            bytes,
            kind: tag.attr("type").unwrap_or("").to_string(),
            big_endian: layout.big_endian,
        })
    }
}

/// The numbers of a binary array of VTK type `kind`, as f64 (integers converted).
fn binary_numbers(array: &str, bytes: &[u8], kind: &str, big_endian: bool) -> Result<Vec<f64>, VtuProblem> {
    macro_rules! read {
        ($t:ty) => {{
            const W: usize = std::mem::size_of::<$t>();
            if !bytes.len().is_multiple_of(W) {
                return Err(VtuProblem::Invalid(format!(
                    "binary DataArray `{array}`: {} bytes are not a whole number of {kind} values",
                    bytes.len()
                )));
            }
            bytes
                .chunks_exact(W)
                .map(|c| {
                    let a: [u8; W] = c.try_into().unwrap_or([0; W]);
                    (if big_endian {
                        <$t>::from_be_bytes(a)
                    } else {
                        <$t>::from_le_bytes(a)
                    }) as f64
                })
                .collect()
        }};
    }
    Ok(match kind {
        "Float64" => read!(f64),
        "Float32" => read!(f32),
        "Int64" => read!(i64),
        "UInt64" => read!(u64),
        "Int32" => read!(i32),
        "UInt32" => read!(u32),
        "Int16" => read!(i16),
        "UInt16" => read!(u16),
        "Int8" => read!(i8),
        "UInt8" => read!(u8),
        other => {
            return Err(VtuProblem::Invalid(format!(
                "binary DataArray `{array}` of type `{other}`: not a VTK number type"
            )));
        }
    })
}

fn floats(array: &str, body: &Payload<'_>) -> Result<Vec<f64>, VtuProblem> {
    match body {
        Payload::Text(text) => text
            .split_ascii_whitespace()
            .map(|tok| {
                tok.parse::<f64>().map_err(|_| VtuProblem::BadNumber {
                    array: array.into(),
                    token: shorten(tok),
                })
            })
            .collect(),
        Payload::Bytes {
            bytes,
            kind,
            big_endian,
        } => binary_numbers(array, bytes, kind, *big_endian),
    }
}

fn indices(array: &str, body: &Payload<'_>) -> Result<Vec<usize>, VtuProblem> {
    match body {
        Payload::Text(text) => text
            .split_ascii_whitespace()
            .map(|tok| {
                tok.parse::<usize>().map_err(|_| VtuProblem::BadNumber {
                    array: array.into(),
                    token: shorten(tok),
                })
            })
            .collect(),
        Payload::Bytes {
            bytes,
            kind,
            big_endian,
        } => {
            if !kind.contains("Int") {
                return Err(VtuProblem::Invalid(format!(
                    "binary DataArray `{array}` of type `{kind}`: indices must be integers"
                )));
            }
            binary_numbers(array, bytes, kind, *big_endian)?
                .into_iter()
                .map(|v| {
                    if (0.0..9.007_199_254_740_992e15).contains(&v) {
                        Ok(v as usize)
                    } else {
                        Err(VtuProblem::BadNumber {
                            array: array.into(),
                            token: v.to_string(),
                        })
                    }
                })
                .collect()
        }
    }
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

    /// Equality to the bit, NaN payloads included.
    fn bitwise(a: &UnstructuredGrid, b: &UnstructuredGrid) -> bool {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let scalars = |u: &[(String, Vec<f64>)], v: &[(String, Vec<f64>)]| {
            u.len() == v.len() && u.iter().zip(v).all(|(p, q)| p.0 == q.0 && bits(&p.1) == bits(&q.1))
        };
        let flat = |u: &[[f64; 3]]| bits(&u.iter().flatten().copied().collect::<Vec<_>>());
        flat(&a.points) == flat(&b.points)
            && a.cells == b.cells
            && scalars(&a.point_data, &b.point_data)
            && scalars(&a.cell_data, &b.cell_data)
            && scalars(&a.field_data, &b.field_data)
            && a.point_vectors.len() == b.point_vectors.len()
            && a.point_vectors
                .iter()
                .zip(&b.point_vectors)
                .all(|(p, q)| p.0 == q.0 && flat(&p.1) == flat(&q.1))
    }

    /// [`everything`] with values only a binary form keeps (a NaN payload, infinities)
    /// and, with `big`, arrays of several zlib blocks.
    fn binary_everything(big: bool) -> UnstructuredGrid {
        let mut g = everything();
        g.point_data[1].1[0] = f64::from_bits(0x7ff8_0000_dead_beef);
        g.point_data[1].1[2] = f64::NEG_INFINITY;
        g.cell_data[0].1[3] = f64::INFINITY;
        if big {
            let n = 3 * ZLIB_BLOCK / 8 + 11;
            g.field_data
                .push(("long".into(), (0..n).map(|i| (i as f64).sin()).collect()));
            g.field_data
                .push(("exactly_one_block".into(), vec![0.25; ZLIB_BLOCK / 8]));
        }
        g
    }

    #[test]
    fn every_encoding_reads_back_to_the_bit() {
        for big in [false, true] {
            let g = binary_everything(big);
            for enc in [Encoding::Binary, Encoding::BinaryZlib] {
                let x = g.to_xml_with(enc);
                assert!(x.contains("format=\"binary\"") && !x.contains("format=\"ascii\""));
                assert_eq!(
                    x.contains("compressor=\"vtkZLibDataCompressor\""),
                    enc == Encoding::BinaryZlib
                );
                let back = parse_vtu(&x).unwrap();
                assert!(bitwise(&g, &back), "{enc:?}, big = {big}");
            }
            // ASCII keeps every finite value to the bit (and writes the others as NaN).
            let finite = everything();
            assert!(bitwise(
                &finite,
                &parse_vtu(&finite.to_xml_with(Encoding::Ascii)).unwrap()
            ));
        }
        // Through files, with the process default (binary + zlib) and explicitly.
        let dir = crate::io::output::tests::temp_dir("vtu-binary");
        let g = binary_everything(true);
        g.write(&dir.join("default.vtu")).unwrap();
        assert_eq!(default_encoding(), Encoding::BinaryZlib);
        assert!(
            std::fs::read_to_string(dir.join("default.vtu"))
                .unwrap()
                .contains("vtkZLibDataCompressor")
        );
        assert!(bitwise(&g, &read_vtu(&dir.join("default.vtu")).unwrap()));
        for (enc, file) in [(Encoding::Ascii, "a.vtu"), (Encoding::Binary, "b.vtu")] {
            g.write_with(&dir.join(file), enc).unwrap();
            let back = read_vtu(&dir.join(file)).unwrap();
            assert_eq!(back.cells, g.cells);
            assert_eq!(enc == Encoding::Binary, bitwise(&g, &back), "{enc:?}");
        }
        // Compression pays: a smooth field of 10⁵ values.
        let smooth = UnstructuredGrid {
            point_data: vec![],
            field_data: vec![("x".into(), (0..100_000).map(|i| (i / 7) as f64 * 0.5).collect())],
            ..UnstructuredGrid::default()
        };
        let (a, z) = (
            smooth.to_xml_with(Encoding::Ascii),
            smooth.to_xml_with(Encoding::BinaryZlib),
        );
        assert!(z.len() * 5 < a.len(), "{} vs {}", z.len(), a.len());
    }

    /// A binary payload as VTK writes it with a UInt32 header (and big-endian data when
    /// asked), built independently of the writer above.
    fn uint32_payload(bytes: &[u8], zlib: bool, block: usize) -> String {
        use base64::Engine as _;
        let b64 = &base64::engine::general_purpose::STANDARD;
        if !zlib {
            let mut all = (bytes.len() as u32).to_le_bytes().to_vec();
            all.extend_from_slice(bytes);
            return b64.encode(all);
        }
        let blocks: Vec<Vec<u8>> = bytes
            .chunks(block)
            .map(|c| {
                use std::io::Write as _;
                let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
                z.write_all(c).unwrap();
                z.finish().unwrap()
            })
            .collect();
        let last = bytes.len() - block * (blocks.len() - 1);
        let mut head: Vec<u32> = vec![blocks.len() as u32, block as u32, last as u32];
        head.extend(blocks.iter().map(|b| b.len() as u32));
        let head: Vec<u8> = head.iter().flat_map(|h| h.to_le_bytes()).collect();
        b64.encode(head) + &b64.encode(blocks.concat())
    }

    #[test]
    fn uint32_headers_other_types_and_bad_payloads() {
        let pts: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let conn: Vec<u8> = [0i32, 1, 2].iter().flat_map(|v| v.to_le_bytes()).collect();
        let offs: Vec<u8> = 3i32.to_le_bytes().to_vec();
        let c: Vec<u8> = [1.5f64, -2.0, 1e-300].iter().flat_map(|v| v.to_le_bytes()).collect();
        for zlib in [false, true] {
            let p = |b: &[u8]| uint32_payload(b, zlib, 8);
            let doc = format!(
                "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\"{}>\
                 <UnstructuredGrid><Piece NumberOfPoints=\"3\" NumberOfCells=\"1\"><Points>\
                 <DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"binary\">\n  {}\n</DataArray></Points><Cells>\
                 <DataArray type=\"Int32\" Name=\"connectivity\" format=\"binary\">{}</DataArray>\
                 <DataArray type=\"Int32\" Name=\"offsets\" format=\"binary\">{}</DataArray>\
                 <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">5</DataArray></Cells>\
                 <PointData><DataArray type=\"Float64\" Name=\"c\" format=\"binary\">{}</DataArray></PointData>\
                 </Piece></UnstructuredGrid></VTKFile>",
                if zlib {
                    " compressor=\"vtkZLibDataCompressor\""
                } else {
                    ""
                },
                p(&pts),
                p(&conn),
                p(&offs),
                p(&c)
            );
            let g = parse_vtu(&doc).unwrap_or_else(|e| panic!("zlib = {zlib}: {e}"));
            assert_eq!(g.points[2], [0.0, 1.0, 0.0]);
            assert_eq!(g.cells, vec![(CellType::Triangle, vec![0, 1, 2])]);
            assert_eq!(g.point_data[0].1, vec![1.5, -2.0, 1e-300]);
            // Every truncation of the payloads is an error, never a panic.
            for cut in (0..doc.len()).step_by(3) {
                if doc.is_char_boundary(cut) {
                    let _ = parse_vtu(&doc[..cut]);
                }
            }
            let e = |d: String| parse_vtu(&d).unwrap_err().to_string();
            assert!(e(doc.replace(&p(&c), &p(&c[..16]))).contains("`c` has 2 values, expected 3"));
            assert!(e(doc.replace(&p(&c), "@@@@")).contains("binary DataArray `c`"));
            assert!(e(doc.replace("type=\"Float64\"", "type=\"Float128\"")).contains("Float128"));
            assert!(
                e(doc.replace("type=\"Int32\" Name=\"offsets\"", "type=\"Float32\" Name=\"offsets\""))
                    .contains("integers")
            );
        }
        // A block whose size disagrees with the header, and unknown compressors.
        let good = binary_everything(false).to_xml_with(Encoding::BinaryZlib);
        assert!(
            parse_vtu(&good.replace("vtkZLibDataCompressor", "vtkLZ4DataCompressor"))
                .unwrap_err()
                .to_string()
                .contains("vtkLZ4")
        );
        assert!(parse_vtu(&good.replace("header_type=\"UInt64\"", "header_type=\"UInt32\"")).is_err());
        assert!(
            parse_vtu(&good.replace("format=\"binary\"", "format=\"appended\""))
                .unwrap_err()
                .to_string()
                .contains("appended")
        );
    }
}
