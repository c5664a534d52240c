//! PNG and SVG line plots (plotters, with the embedded DejaVu Sans font).
//!
//! The building blocks take plain data, so figure scripts can reuse them:
//! a [`Panel`] is one chart (title, axis labels, linear or log axes, a list of
//! [`Series`]), and [`write_png`], [`write_svg`] and [`write_plots`] draw a
//! stack of panels. Non-finite points, and non-positive ones on a log axis,
//! are skipped (a line is broken there), never a panic.
//!
//! Three standard plots are built on them:
//! * a run ([`run_panels`]): the `size_i` columns against `t`, and below them
//!   the `pg_i` columns, log-x when the sampling is logarithmic
//!   (`plot.png`, `plot.svg`);
//! * a sweep ([`sweep_panel`]): `y` = a column of `sweep.csv` against
//!   `x` = a swept parameter, one line per value of the `series` parameter
//!   (by default, per combination of the parameters not zipped with `x`);
//!   defaults x = first swept key, y = first final column (`sweep.png`,
//!   `sweep.svg`). With `x = "t"`, [`sweep_time_panel`] overlays the time
//!   series of column `y` of every member;
//! * the bubble sizes of a periodic run ([`histogram_panel`]): one histogram of the
//!   equivalent radii per snapshot (`histogram.png`, `histogram.svg`).

use crate::io::case::{CaseFile, PlotSpec};
use crate::io::sweep::{Sweep, SweepTable, label_value};
use crate::model::Collect;
use crate::model::numerics::Sampling;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font used for all text (registered as `sans-serif`).
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Width of a plot in pixels.
pub const WIDTH: u32 = 1000;
/// Height of one panel in pixels.
pub const PANEL_HEIGHT: u32 = 480;
/// At most this many series get a legend entry.
pub const MAX_LEGEND: usize = 16;

static REGISTER: Once = Once::new();

/// Register the embedded font with plotters (once per process).
pub fn register_font() {
    REGISTER.call_once(|| {
        // The font is embedded and known good; a failure would show as a drawing error.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// A plot that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plot asked for does not fit the data (e.g. an unknown column).
    #[error("plot: {0}")]
    Spec(String),
    /// The backend failed.
    #[error("drawing `{}`: {message}", path.display())]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// One line of a chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text (no legend entry when empty).
    pub label: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Solid, dashed or dotted (the paper tells its curves apart this way).
    pub dash: Dash,
    /// Index into the palette; `None`: the series' position in the panel.
    pub colour: Option<usize>,
    /// Line width in pixels; 0 means the default (2).
    pub width: u32,
}

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// A continuous line.
    #[default]
    Solid,
    /// Dashes.
    Dashed,
    /// Dots.
    Dotted,
}

/// One chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Logarithmic horizontal axis.
    pub logx: bool,
    /// Logarithmic vertical axis.
    pub logy: bool,
    /// The lines.
    pub series: Vec<Series>,
    /// Fixed vertical range (`[plot] ymin`, `ymax`); `None` ends are taken from the data.
    pub y_range: (Option<f64>, Option<f64>),
}

/// Colours of successive series (Tableau 10).
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Draw `panels`, stacked, into a PNG file.
pub fn write_png(path: &Path, panels: &[Panel]) -> Result<(), PlotError> {
    register_font();
    let h = PANEL_HEIGHT * panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (WIDTH, h)).into_drawing_area();
    draw_panels(&root, panels, path)
}

/// Draw `panels`, stacked, into an SVG file.
pub fn write_svg(path: &Path, panels: &[Panel]) -> Result<(), PlotError> {
    register_font();
    let h = PANEL_HEIGHT * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (WIDTH, h)).into_drawing_area();
    draw_panels(&root, panels, path)
}

/// Write `dir/<stem>.png` and `dir/<stem>.svg`; returns their paths.
pub fn write_plots(dir: &Path, stem: &str, panels: &[Panel]) -> Result<Vec<PathBuf>, PlotError> {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    write_png(&png, panels)?;
    write_svg(&svg, panels)?;
    Ok(vec![png, svg])
}

fn draw_err(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    path: &Path,
) -> Result<(), PlotError> {
    let err = draw_err(path);
    root.fill(&WHITE).map_err(|e| err(&e))?;
    if !panels.is_empty() {
        let areas = root.split_evenly((panels.len(), 1));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel, path)?;
        }
    }
    root.present().map_err(|e| err(&e))
}

/// Largest magnitude drawn (beyond it plotters' tick arithmetic overflows).
const HUGE: f64 = 1e300;

/// Split a series into drawable runs: finite points of magnitude at most
/// [`HUGE`] (at least 1/[`HUGE`] on log axes).
fn segments(points: &[(f64, f64)], logx: bool, logy: bool) -> Vec<Vec<(f64, f64)>> {
    let fits = |v: f64, log: bool| v.abs() <= HUGE && (!log || v >= 1.0 / HUGE);
    let ok = |&(x, y): &(f64, f64)| fits(x, logx) && fits(y, logy);
    let mut out = vec![];
    let mut cur = vec![];
    for p in points {
        if ok(p) {
            cur.push(*p);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Axis range covering `values` (non-empty, finite, positive on a log axis).
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // plotters labels only powers of ten on log axes: keep the data range
        // when it holds one, else widen to whole decades.
        if hi.log10().floor() >= lo.log10().ceil() && hi > lo {
            return (lo, hi);
        }
        let (a, b) = (lo.log10().floor(), hi.log10().ceil());
        let b = if b <= a { a + 1.0 } else { b };
        (10f64.powf(a), 10f64.powf(b))
    } else {
        if hi == lo {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            lo -= d;
            hi += d;
        }
        let m = (hi - lo) * 0.05;
        if m.is_finite() && (lo - m).is_finite() && (hi + m).is_finite() {
            (lo - m, hi + m)
        } else {
            (lo, hi)
        }
    }
}

/// How tick labels of one axis are written: enough significant digits to tell
/// neighbouring ticks apart, and values negligible against the tick spacing as 0.
#[derive(Debug, Clone, Copy)]
struct TickFormat {
    digits: usize,
    zero: f64,
}

impl TickFormat {
    fn new((lo, hi): (f64, f64), log: bool) -> Self {
        if log {
            return TickFormat { digits: 3, zero: 0.0 };
        }
        let step = (hi - lo) / 10.0;
        let big = lo.abs().max(hi.abs());
        let digits = ((big / step).log10().ceil() + 1.0).clamp(3.0, 16.0);
        TickFormat {
            digits: digits as usize,
            zero: step * 1e-6,
        }
    }

    fn format(&self, v: f64) -> String {
        if v == 0.0 || v.abs() < self.zero {
            return "0".into();
        }
        let r: f64 = format!("{v:.*e}", self.digits - 1).parse().unwrap_or(v);
        if (1e-3..1e5).contains(&r.abs()) {
            format!("{r}")
        } else {
            format!("{r:e}")
        }
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, path: &Path) -> Result<(), PlotError> {
    let segs: Vec<Vec<Vec<(f64, f64)>>> = panel
        .series
        .iter()
        .map(|s| segments(&s.points, panel.logx, panel.logy))
        .collect();
    let all = || segs.iter().flatten().flatten();
    if all().next().is_none() {
        let err = draw_err(path);
        let (w, h) = area.dim_in_pixel();
        let style = ("sans-serif", 20).into_font().color(&BLACK);
        let text = format!("{}: no data to plot", panel.title);
        area.draw(&Text::new(text, (w as i32 / 10, h as i32 / 2), style))
            .map_err(|e| err(&e))?;
        return Ok(());
    }
    let (x0, x1) = axis_range(all().map(|p| p.0), panel.logx);
    let (mut y0, mut y1) = axis_range(all().map(|p| p.1), panel.logy);
    if let Some(v) = panel.y_range.0.filter(|v| v.is_finite() && (!panel.logy || *v > 0.0)) {
        y0 = v;
    }
    if let Some(v) = panel.y_range.1.filter(|v| v.is_finite() && *v > y0) {
        y1 = v;
    }
    if y1 <= y0 {
        y1 = y0 + if panel.logy { y0 * 9.0 } else { 1.0 };
    }
    let ticks = (
        TickFormat::new((x0, x1), panel.logx),
        TickFormat::new((y0, y1), panel.logy),
    );
    match (panel.logx, panel.logy) {
        (false, false) => draw_chart(area, panel, &segs, ticks, x0..x1, y0..y1, path),
        (true, false) => draw_chart(area, panel, &segs, ticks, (x0..x1).log_scale(), y0..y1, path),
        (false, true) => draw_chart(area, panel, &segs, ticks, x0..x1, (y0..y1).log_scale(), path),
        (true, true) => draw_chart(
            area,
            panel,
            &segs,
            ticks,
            (x0..x1).log_scale(),
            (y0..y1).log_scale(),
            path,
        ),
    }
}

/// The corner of the plot with the fewest data points (in axis fractions,
/// log-aware), where the legend hides the least.
fn legend_corner(panel: &Panel, segs: &[Vec<Vec<(f64, f64)>>]) -> SeriesLabelPosition {
    let pts: Vec<(f64, f64)> = segs.iter().flatten().flatten().copied().collect();
    let tf = |v: f64, log: bool| if log { v.log10() } else { v };
    let range = |f: &dyn Fn(&(f64, f64)) -> f64| {
        pts.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
    };
    let (x0, x1) = range(&|p| tf(p.0, panel.logx));
    let (y0, y1) = match panel.y_range {
        (Some(a), Some(b)) => (tf(a, panel.logy), tf(b, panel.logy)),
        _ => range(&|p| tf(p.1, panel.logy)),
    };
    let frac = |v: f64, a: f64, b: f64| if b > a { (v - a) / (b - a) } else { 0.5 };
    // (position, right half?, vertical band of the legend in axis fractions)
    let places = [
        (SeriesLabelPosition::UpperLeft, false, (0.6, 1.01)),
        (SeriesLabelPosition::UpperRight, true, (0.6, 1.01)),
        (SeriesLabelPosition::LowerRight, true, (-0.01, 0.4)),
        (SeriesLabelPosition::LowerLeft, false, (-0.01, 0.4)),
        (SeriesLabelPosition::MiddleRight, true, (0.3, 0.7)),
        (SeriesLabelPosition::MiddleLeft, false, (0.3, 0.7)),
    ];
    let count = |right: bool, (lo, hi): (f64, f64)| {
        pts.iter()
            .filter(|p| {
                let (fx, fy) = (frac(tf(p.0, panel.logx), x0, x1), frac(tf(p.1, panel.logy), y0, y1));
                (if right { fx > 0.55 } else { fx < 0.45 }) && fy > lo && fy < hi
            })
            .count()
    };
    places
        .into_iter()
        .min_by_key(|&(_, r, band)| count(r, band))
        .map_or(SeriesLabelPosition::UpperLeft, |c| c.0)
}

fn draw_chart<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    segs: &[Vec<Vec<(f64, f64)>>],
    (xt, yt): (TickFormat, TickFormat),
    xs: X,
    ys: Y,
    path: &Path,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = draw_err(path);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size((40 + 9 * (yt.digits as u32 + 4)).min(200))
        .build_cartesian_2d(xs, ys)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&|v| xt.format(*v))
        .y_label_formatter(&|v| yt.format(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    let mut legend = false;
    for (i, (series, parts)) in panel.series.iter().zip(segs).enumerate() {
        let colour = COLOURS[series.colour.unwrap_or(i) % COLOURS.len()];
        let width = if series.width == 0 { 2 } else { series.width };
        let style = ShapeStyle::from(&colour).stroke_width(width);
        let dash = series.dash;
        for (j, part) in parts.iter().enumerate() {
            if part.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(part[0], 3, style.filled())))
                    .map_err(|e| err(&e))?;
            } else {
                let points = part.iter().copied();
                let ann = match dash {
                    Dash::Solid => chart.draw_series(LineSeries::new(points, style)),
                    Dash::Dashed => chart.draw_series(DashedLineSeries::new(points, 10, 6, style)),
                    Dash::Dotted => chart.draw_series(DashedLineSeries::new(points, width.max(2), 5, style)),
                }
                .map_err(|e| err(&e))?;
                if j == 0 && !series.label.is_empty() && i < MAX_LEGEND {
                    legend = true;
                    ann.label(series.label.as_str()).legend(move |(x, y)| {
                        let end = (x + 24, y);
                        match dash {
                            Dash::Solid => PathElement::new(vec![(x, y), end], style).into_dyn(),
                            Dash::Dashed => {
                                plotters::element::DashedPathElement::new(vec![(x, y), end], 7, 4, style).into_dyn()
                            }
                            Dash::Dotted => {
                                plotters::element::DashedPathElement::new(vec![(x, y), end], width.max(2), 4, style)
                                    .into_dyn()
                            }
                        }
                    });
                }
            }
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .position(legend_corner(panel, segs))
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// The plot of a run.

/// What the plot of one run shows.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlot {
    /// Title of the top panel.
    pub title: String,
    /// Vertical label of the size panel (e.g. the outcome's `size_label`).
    pub size_label: String,
    /// Logarithmic time axis.
    pub logx: bool,
    /// Logarithmic vertical axes.
    pub logy: bool,
    /// Plot only this column (instead of the `size_i` and `pg_i` panels).
    pub y: Option<String>,
}

impl RunPlot {
    /// The plot of `case` from its `[plot]` table: log-x when the sampling is
    /// logarithmic unless `plot.logx` says otherwise.
    pub fn for_case(case: &CaseFile, size_label: &str) -> Self {
        let log_sampling = matches!(case.numerics.sampling, Sampling::Log { .. });
        let title = case.plot.title.clone().or_else(|| case.title.clone());
        RunPlot {
            title: title.unwrap_or_else(|| crate::io::case::model_name(&case.case).to_string()),
            size_label: if size_label.is_empty() {
                "size".into()
            } else {
                size_label.into()
            },
            logx: case.plot.logx.unwrap_or(log_sampling),
            logy: case.plot.logy.unwrap_or(false),
            y: case.plot.y.clone(),
        }
    }
}

fn column_series(t: &[f64], columns: &[String], rows: &[Vec<f64>], pick: impl Fn(&str) -> bool) -> Vec<Series> {
    columns
        .iter()
        .enumerate()
        .filter(|(_, c)| pick(c))
        .map(|(i, c)| Series {
            label: c.clone(),
            points: t
                .iter()
                .zip(rows)
                .map(|(&t, r)| (t, r.get(i).copied().unwrap_or(f64::NAN)))
                .collect(),
            ..Default::default()
        })
        .collect()
}

/// The panels of a run's plot from its time series: sizes, then gas pressures
/// (or the one column `plot.y`; or every column if there are no `size_i`). A case
/// given with `[physical]` has SI columns (`t [s]`, `pg_1 [Pa]`, …, `io::units`):
/// then those are drawn, against `t [s]`.
pub fn run_panels(plot: &RunPlot, t: &[f64], columns: &[String], rows: &[Vec<f64>]) -> Result<Vec<Panel>, PlotError> {
    let si_time = columns.iter().position(|c| c == "t [s]");
    let seconds: Vec<f64>;
    let (t, x_label) = match si_time {
        Some(i) => {
            seconds = rows.iter().map(|r| r.get(i).copied().unwrap_or(f64::NAN)).collect();
            (&seconds[..], "t [s]")
        }
        None => (t, "t (units of tau)"),
    };
    let si = si_time.is_some();
    // An SI column names its unit in brackets; draw the SI ones or the others.
    let kind = |c: &str| c.ends_with(']') == si;
    let panel = |title: &str, y_label: &str, series| Panel {
        title: title.to_string(),
        x_label: x_label.into(),
        y_label: y_label.to_string(),
        logx: plot.logx,
        logy: plot.logy,
        series,
        y_range: (None, None),
    };
    if let Some(y) = &plot.y {
        if !columns.contains(y) {
            return Err(PlotError::Spec(format!(
                "plot.y = \"{y}\" is not a column; the columns are {}",
                columns.join(", ")
            )));
        }
        return Ok(vec![panel(&plot.title, y, column_series(t, columns, rows, |c| c == y))]);
    }
    let pressures = column_series(t, columns, rows, |c| c.starts_with("pg_") && kind(c));
    let pressure_label = if si { "p_g − p_a [Pa]" } else { "P_g" };
    let one_d = columns.iter().any(|c| c.starts_with("size_"));
    let areas = column_series(t, columns, rows, |c| {
        c.starts_with("area_") && c != "area_ratio" && kind(c)
    });
    if !one_d && !areas.is_empty() {
        // The hex model: areas, their ratio (Figs 2, 3, 5, 8, 10), gas pressures (Fig. 7).
        let label = if si { "bubble area [m^2]" } else { "bubble area a_i" };
        let mut panels = vec![panel(&plot.title, label, areas)];
        let ratio = column_series(t, columns, rows, |c| c == "area_ratio");
        if !ratio.is_empty() {
            panels.push(panel("area ratio (initially larger / smaller)", "ratio", ratio));
        }
        panels.push(panel("bubble gas pressure", pressure_label, pressures));
        return Ok(panels);
    }
    let (sizes, size_label) = if si {
        let volumes = column_series(t, columns, rows, |c| c.starts_with("volume_") && kind(c));
        if volumes.is_empty() {
            (areas, "bubble area [m^2]".to_string())
        } else {
            (volumes, "bubble volume [m^3]".to_string())
        }
    } else {
        (
            column_series(t, columns, rows, |c| c.starts_with("size_")),
            plot.size_label.clone(),
        )
    };
    if sizes.is_empty() {
        return Ok(vec![panel(
            &plot.title,
            "value",
            column_series(t, columns, rows, |_| true),
        )]);
    }
    let mut panels = vec![panel(&plot.title, &size_label, sizes)];
    if !pressures.is_empty() {
        panels.push(panel("bubble gas pressure", pressure_label, pressures));
    }
    Ok(panels)
}

// ---------------------------------------------------------------------------
// The plot of a sweep.

fn sweep_title(sweep: &Sweep) -> String {
    sweep
        .plot
        .title
        .clone()
        .or_else(|| sweep.title.clone())
        .unwrap_or_else(|| "sweep".into())
}

/// The sweep plot: column `y` of the table against parameter `x`, one line per
/// value of `series` (see the module docs for the defaults).
pub fn sweep_panel(sweep: &Sweep, table: &SweepTable) -> Result<Panel, PlotError> {
    let spec: &PlotSpec = &sweep.plot;
    let x = spec
        .x
        .clone()
        .or_else(|| table.params.first().cloned())
        .ok_or_else(|| PlotError::Spec("no swept key".into()))?;
    let xi = table
        .param_index(&x)
        .ok_or_else(|| PlotError::Spec(format!("plot.x = \"{x}\" is not a swept key")))?;
    let y = match &spec.y {
        Some(y) => y.clone(),
        None => table
            .columns
            .first()
            .cloned()
            .ok_or_else(|| PlotError::Spec("no member has results to plot".into()))?,
    };
    let ys = table.column(&y).ok_or_else(|| {
        PlotError::Spec(format!(
            "plot.y = \"{y}\" is not a column of sweep.csv; the columns are {}",
            table.numeric_columns().join(", ")
        ))
    })?;
    let xs = table.column(&x).unwrap_or_default();
    if table
        .rows
        .iter()
        .any(|r| r.params.get(xi).is_none_or(|v| !(v.is_float() || v.is_integer())))
    {
        return Err(PlotError::Spec(format!(
            "plot.x = \"{x}\" does not have numeric values"
        )));
    }
    // The parameters that tell lines apart.
    let by: Vec<usize> = match &spec.series {
        Some(s) => table.param_index(s).into_iter().collect(),
        None => {
            let zipped: Vec<usize> = table
                .groups
                .iter()
                .find(|g| g.contains(&xi))
                .cloned()
                .unwrap_or_else(|| vec![xi]);
            (0..table.params.len()).filter(|i| !zipped.contains(i)).collect()
        }
    };
    let mut series: Vec<Series> = vec![];
    for (r, row) in table.rows.iter().enumerate() {
        let label = by
            .iter()
            .map(|&i| {
                format!(
                    "{}={}",
                    short(&table.params[i]),
                    row.params.get(i).map(label_value).unwrap_or_default()
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        let at = match series.iter().position(|s| s.label == label) {
            Some(at) => at,
            None => {
                series.push(Series {
                    label: label.clone(),
                    points: vec![],
                    ..Default::default()
                });
                series.len() - 1
            }
        };
        series[at].points.push((xs[r], ys[r]));
    }
    for s in &mut series {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let log_spaced = sweep.keys.iter().any(|k| k.log_spaced && k.paths.contains(&x));
    Ok(Panel {
        title: sweep_title(sweep),
        x_label: x,
        y_label: y,
        y_range: (spec.ymin, spec.ymax),
        logx: spec.logx.unwrap_or(log_spaced),
        logy: spec.logy.unwrap_or(false),
        series,
    })
}

fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// The sweep plot for `plot.x = "t"`: column `y` (default: the first `size_i`,
/// else the first column) of each member against time, one line per member.
/// `y` may list several columns separated by commas (`"size_1,size_2"`): then
/// each member contributes one line per column.
pub fn sweep_time_panel(sweep: &Sweep, members: &[(&str, &Collect)]) -> Result<Panel, PlotError> {
    let spec = &sweep.plot;
    let y = match &spec.y {
        Some(y) => y.clone(),
        None => members
            .iter()
            .find_map(|(_, c)| {
                c.columns
                    .iter()
                    .find(|c| c.starts_with("size_"))
                    .or(c.columns.first())
                    .cloned()
            })
            .ok_or_else(|| PlotError::Spec("no member has results to plot".into()))?,
    };
    let names: Vec<&str> = y.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    // Members of a case with [physical] carry `t [s]` (`io::units`): time in seconds then.
    let si = !members.is_empty() && members.iter().all(|(_, c)| c.columns.iter().any(|n| n == "t [s]"));
    let mut series = vec![];
    for (label, c) in members {
        let t = if si {
            c.column("t [s]").unwrap_or_default()
        } else {
            c.t.clone()
        };
        for name in &names {
            if let Some(v) = c.column(name) {
                let label = if names.len() > 1 {
                    format!("{label} {name}")
                } else {
                    label.to_string()
                };
                series.push(Series {
                    label,
                    points: t.iter().copied().zip(v).collect(),
                    ..Default::default()
                });
            }
        }
    }
    if series.is_empty() {
        return Err(PlotError::Spec(format!(
            "plot.y = \"{y}\" is not a column of any member's time series"
        )));
    }
    let log_sampling = sweep
        .members
        .first()
        .is_some_and(|m| matches!(m.case.numerics.sampling, Sampling::Log { .. }));
    Ok(Panel {
        title: sweep_title(sweep),
        x_label: if si { "t [s]" } else { "t (units of tau)" }.into(),
        y_label: y,
        y_range: (spec.ymin, spec.ymax),
        logx: spec.logx.unwrap_or(log_sampling),
        logy: spec.logy.unwrap_or(false),
        series,
    })
}

/// Panels of the radial fields: `N1 = A_rr − A_θθ` against r (one line per
/// snapshot and bubble), and the concentration c when present.
pub fn profile_panels(title: &str, snapshots: &[(f64, Vec<crate::model::Profile>)]) -> Vec<Panel> {
    let mut panels = vec![];
    for (field, label) in [("N1", "N1 = A_rr - A_tt"), ("c", "dissolved gas c")] {
        let mut series = vec![];
        for (t, profiles) in snapshots {
            for p in profiles {
                if let Some((_, v)) = p.fields.iter().find(|f| f.0 == field) {
                    series.push(Series {
                        label: format!("t = {} bubble {}", crate::io::output::format_f64(*t), p.bubble),
                        points: p.r.iter().copied().zip(v.iter().copied()).collect(),
                        ..Default::default()
                    });
                }
            }
        }
        if !series.is_empty() {
            panels.push(Panel {
                title: if panels.is_empty() {
                    title.to_string()
                } else {
                    label.to_string()
                },
                x_label: "r (units of R0)".into(),
                y_label: label.into(),
                logx: true,
                logy: false,
                series,
                y_range: (None, None),
            });
        }
    }
    panels
}

/// The size histograms of a periodic run (`histogram.csv`, [`crate::io::histogram`]): one
/// line per snapshot time, the count of each bin drawn as a step over its range
/// `[lo, hi)` against the equivalent radius.
pub fn histogram_panel(title: &str, snapshots: &[crate::io::histogram::Snapshot]) -> Panel {
    let series = snapshots
        .iter()
        .map(|(t, bins)| Series {
            label: format!("t = {}", crate::io::output::format_f64(*t)),
            points: bins
                .iter()
                .flat_map(|&(lo, hi, n)| [(lo, n as f64), (hi, n as f64)])
                .collect(),
            ..Default::default()
        })
        .collect();
    Panel {
        title: title.to_string(),
        x_label: "equivalent radius sqrt(a/pi) (units of R0)".into(),
        y_label: "bubbles".into(),
        logx: false,
        logy: false,
        series,
        y_range: (Some(0.0), None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::tests::temp_dir;

    fn check_files(files: &[PathBuf]) {
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"));
    }

    #[test]
    fn run_plot_with_log_time_and_bad_values() {
        let dir = temp_dir("plot-run");
        let t: Vec<f64> = std::iter::once(0.0)
            .chain((0..50).map(|i| 1e-3 * 1.2f64.powi(i)))
            .collect();
        let columns: Vec<String> = ["size_1", "size_2", "pg_1", "pg_2"].map(String::from).to_vec();
        let rows: Vec<Vec<f64>> = t
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let gap = if i == 20 { f64::NAN } else { 1.0 };
                vec![
                    1.0 + t,
                    gap * (1.0 - t / 100.0),
                    1.0 / (1.0 + t),
                    if i > 40 { f64::INFINITY } else { 0.5 },
                ]
            })
            .collect();
        let plot = RunPlot {
            title: "test".into(),
            size_label: "v".into(),
            logx: true,
            logy: true,
            y: None,
        };
        let panels = run_panels(&plot, &t, &columns, &rows).unwrap();
        assert_eq!(panels.len(), 2);
        assert_eq!(panels[0].series.len(), 2);
        assert_eq!(panels[1].series[0].label, "pg_1");
        check_files(&write_plots(&dir, "plot", &panels).unwrap());
        assert!(dir.join("plot.png").exists());
        let only = RunPlot {
            y: Some("pg_2".into()),
            ..plot.clone()
        };
        assert_eq!(run_panels(&only, &t, &columns, &rows).unwrap()[0].series.len(), 1);
        let missing = RunPlot {
            y: Some("zz".into()),
            ..plot
        };
        assert!(run_panels(&missing, &t, &columns, &rows).is_err());
    }

    #[test]
    fn tick_labels_tell_ticks_apart() {
        let t = TickFormat::new((0.0, 60.0), false);
        assert_eq!(
            (t.format(20.0), t.format(0.5), t.format(1e-15)),
            ("20".into(), "0.5".into(), "0".into())
        );
        let t = TickFormat::new((1.0 - 1e-12, 1.0 + 1e-12), false);
        assert_eq!(t.format(1.0 + 4e-13), "1.0000000000004");
        let t = TickFormat::new((1e-3, 1e3), true);
        assert_eq!(
            (t.format(1e-3), t.format(100.0), t.format(1e6)),
            ("0.001".into(), "100".into(), "1e6".into())
        );
    }

    #[test]
    fn degenerate_data_does_not_panic() {
        let dir = temp_dir("plot-degenerate");
        let cases = [
            vec![],
            vec![Series {
                label: "nan".into(),
                points: vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
                ..Default::default()
            }],
            vec![Series {
                label: "one".into(),
                points: vec![(1.0, 1.0)],
                ..Default::default()
            }],
            vec![Series {
                label: "flat".into(),
                points: vec![(0.0, 0.0), (1.0, 0.0)],
                ..Default::default()
            }],
            vec![Series {
                label: "huge".into(),
                points: vec![(-1e308, -1e308), (1e308, 1e308)],
                ..Default::default()
            }],
            vec![Series {
                label: "big".into(),
                points: vec![(-1e300, -1e300), (1e300, 1e300), (5e-324, 5e-324)],
                ..Default::default()
            }],
            vec![
                Series {
                    label: "dashed".into(),
                    points: vec![(0.0, 0.0), (1.0, 1.0)],
                    dash: Dash::Dashed,
                    ..Default::default()
                },
                Series {
                    label: "dotted".into(),
                    points: vec![(0.0, 1.0), (1.0, 0.0)],
                    dash: Dash::Dotted,
                    colour: Some(3),
                    width: 3,
                },
            ],
            vec![Series {
                label: "tiny".into(),
                points: vec![(1e-300, 1e-300), (2e-300, 3e-300)],
                ..Default::default()
            }],
        ];
        for (i, series) in cases.into_iter().enumerate() {
            for (logx, logy) in [(false, false), (true, true), (true, false)] {
                let p = Panel {
                    title: format!("case {i}"),
                    logx,
                    logy,
                    series: series.clone(),
                    ..Panel::default()
                };
                check_files(&write_plots(&dir, &format!("p{i}{logx}{logy}"), &[p]).unwrap());
            }
        }
        check_files(&write_plots(&dir, "empty", &[]).unwrap());
    }

    #[test]
    fn sweep_panel_groups_series() {
        use crate::io::output::tests::fake_runner;
        let text = "model = \"spheres\"\n[bubbles]\nvolumes = [1.0, 0.5]\nreservoir = 10\n[numerics]\nt_end = 2\n\
                    [sweep]\n\"fluid.beta\" = [0.0, 0.5, 0.75]\n\"bubbles.reservoir\" = { from = 1, to = 100, n = 3, spacing = \"log\" }\n\
                    [plot]\nx = \"bubbles.reservoir\"\n";
        let sweep = crate::io::sweep::parse_sweep(text).unwrap();
        let dir = temp_dir("plot-sweep");
        let run = crate::io::sweep::run_sweep(&sweep, &dir, &[], &fake_runner, &|_| {}).unwrap();
        let p = sweep_panel(&sweep, &run.table).unwrap();
        assert_eq!(p.x_label, "bubbles.reservoir");
        assert_eq!(p.y_label, "size_1");
        assert!(p.logx);
        assert_eq!(p.series.len(), 3);
        assert_eq!(p.series[1].label, "beta=0.5");
        assert_eq!(
            p.series[1].points.iter().map(|p| p.0).collect::<Vec<_>>(),
            vec![1.0, 10.0, 100.0]
        );
        check_files(&write_plots(&dir, "sweep", &[p]).unwrap());

        let mut s2 = sweep.clone();
        s2.plot.y = Some("nope".into());
        assert!(sweep_panel(&s2, &run.table).unwrap_err().to_string().contains("nope"));
        s2.plot.y = Some("gas_defect_max_abs".into());
        s2.plot.series = Some("fluid.beta".into());
        assert_eq!(sweep_panel(&s2, &run.table).unwrap().series.len(), 3);
        s2.plot.x = Some("t".into());
        let members: Vec<(&str, &Collect)> = run
            .members
            .iter()
            .filter_map(|m| m.record.as_ref().ok().map(|r| (m.info.label.as_str(), &r.series)))
            .collect();
        s2.plot.y = None;
        let p = sweep_time_panel(&s2, &members).unwrap();
        assert_eq!(p.series.len(), 9);
        assert_eq!(p.y_label, "size_1");
        check_files(&write_plots(&dir, "time", &[p]).unwrap());
    }
}
