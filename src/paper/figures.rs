//! Drawing the figures: PNG and SVG of each, with the data of every curve as CSV.
//!
//! Each figure goes to `<out>/<id>/`: `<id>.png`, `<id>.svg` and `data/<curve>.csv`
//! (one file per curve, the columns named after the plotted quantities). The curves
//! follow the paper's conventions where its captions state them: solid, dashed and
//! dotted lines for the first, second and third fluid or diffusivity; in Fig. 7
//! solid for the small bubble and dashed for the large; in Fig. 14 solid for the
//! full simulation, dashed for the circles with the fluid split by area and dotted
//! for the split by circumference. Time-series figures get a second panel against
//! log t, where the early stage that the text discusses can be seen (for the gas
//! pressures of Fig. 7, log P_g in the late stage the paper's figure shows).

use super::plan::{CaseMember, FigureKind, PlannedFigure};
use super::results::{Curve, Lookup, Results};
use crate::io::output::format_f64;
use crate::io::plot::{self, Dash, Panel, PlotError, Series};
use std::path::{Path, PathBuf};

/// The files of one drawn figure.
#[derive(Debug, Clone, Default)]
pub struct Drawn {
    /// The images (PNG, SVG).
    pub images: Vec<PathBuf>,
    /// The curve data (CSV).
    pub data: Vec<PathBuf>,
}

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A run it needs did not complete, or lacks a column.
    #[error("{0}")]
    Missing(String),
    /// Writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Drawing failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

impl From<String> for FigureError {
    fn from(s: String) -> Self {
        FigureError::Missing(s)
    }
}

const DASHES: [Dash; 3] = [Dash::Solid, Dash::Dashed, Dash::Dotted];

/// Draw `figure` from `results` into `out/<id>/`.
pub fn draw(results: &Results<'_>, figure: &PlannedFigure, out: &Path) -> Result<Drawn, FigureError> {
    let dir = out.join(figure.figure.id);
    let data_dir = dir.join("data");
    std::fs::create_dir_all(&data_dir).map_err(|source| FigureError::Io {
        path: data_dir.clone(),
        source,
    })?;
    let title = format!("Fig. {}", figure.figure.number);
    let panels = match figure.figure.kind {
        FigureKind::TimeSeries {
            columns,
            y_label,
            dash_by_column,
        } => time_series(results, figure, columns, y_label, dash_by_column, &title)?,
        FigureKind::FinalValues => final_values(results, figure, &title)?,
        FigureKind::Comparison => comparison(results, &title)?,
        FigureKind::FieldMaps => return super::maps::draw(results, figure, &dir),
    };
    let mut drawn = Drawn::default();
    let labelled: Vec<&Panel> = panels
        .iter()
        .filter(|p| p.series.iter().any(|s| !s.label.is_empty()))
        .collect();
    for (k, p) in labelled.iter().enumerate() {
        let prefix = if labelled.len() > 1 {
            format!("panel{}_", k + 1)
        } else {
            String::new()
        };
        for s in p.series.iter().filter(|s| !s.label.is_empty()) {
            drawn
                .data
                .push(write_curve(&data_dir, &prefix, &p.x_label, &p.y_label, s)?);
        }
    }
    drawn.images = plot::write_plots(&dir, figure.figure.id, &panels)?;
    Ok(drawn)
}

/// A legend entry for a sweep member: its swept parameters in the paper's symbols.
pub fn member_legend(results: &Results<'_>, member: &CaseMember) -> String {
    let case = &results.plan.runs[member.run].member.case;
    let mut parts = vec![];
    for (path, value) in &member.params {
        let v = crate::io::sweep::label_value(value);
        let part = match path.as_str() {
            "fluid.beta" => format!("β = {}", beta_fraction(value.as_float().unwrap_or(f64::NAN))),
            "fluid.De" => format!("De = {v}"),
            "fluid.N" => format!("Pe = De/N = {} (N = {v})", format_f64(case.groups.de / case.groups.n)),
            "bubbles.lattice" => v.replace("2L1S", "2L:1S").replace("1L2S", "1L:2S"),
            "bubbles.spacing" => format!("d = {v}"),
            "bubbles.partition" => format!("split by {v}"),
            _ => format!("{path} = {v}"),
        };
        parts.push(part);
    }
    parts.join(", ")
}

/// β as the paper writes it (1/2, 4/5, 5/6, 10/11).
fn beta_fraction(b: f64) -> String {
    for (num, den) in [(1, 2), (4, 5), (5, 6), (10, 11)] {
        if (b - num as f64 / den as f64).abs() < 1e-9 {
            return format!("{num}/{den}");
        }
    }
    format_f64(b)
}

/// A case file's title without its leading `Fig. N:` (the figure title carries it).
pub fn case_title(case: &super::plan::CaseRuns) -> String {
    let t = case.title.as_deref().unwrap_or(&case.stem);
    match t.strip_prefix("Fig. ").and_then(|r| r.split_once(": ")) {
        Some((n, rest)) if n.chars().all(|c| c.is_ascii_digit()) => rest.to_string(),
        _ => t.to_string(),
    }
}

/// The bubble a column is about, as the paper names it: `small bubble (1)`.
fn bubble_name(results: &Results<'_>, stem: &str, label: &str, column: &str) -> Lookup<String> {
    let Some(k) = column.rsplit('_').next().filter(|k| *k == "1" || *k == "2") else {
        return Ok(column.to_string());
    };
    let a1 = results
        .curve(stem, label, &size_column(results, stem, label, "1")?)?
        .first();
    let a2 = results
        .curve(stem, label, &size_column(results, stem, label, "2")?)?
        .first();
    let large = if a1 > a2 { "1" } else { "2" };
    Ok(format!("{} bubble ({k})", if k == large { "large" } else { "small" }))
}

/// `area_k` for hex runs, `size_k` for the 1-D models.
fn size_column(results: &Results<'_>, stem: &str, label: &str, k: &str) -> Lookup<String> {
    let m = results.member(stem, label)?;
    let s = results.run_series(m.run)?;
    let area = format!("area_{k}");
    Ok(if s.columns.contains(&area) {
        area
    } else {
        format!("size_{k}")
    })
}

fn points(c: &Curve) -> Vec<(f64, f64)> {
    c.t.iter().copied().zip(c.v.iter().copied()).collect()
}

fn time_series(
    results: &Results<'_>,
    figure: &PlannedFigure,
    columns: &[&str],
    y_label: &str,
    dash_by_column: bool,
    title: &str,
) -> Result<Vec<Panel>, FigureError> {
    let case = &figure.cases[0];
    let mut series = vec![];
    for (i, m) in case.members.iter().enumerate() {
        for (j, col) in columns.iter().enumerate() {
            let c = results.curve(&case.stem, &m.label, col)?;
            let mut label = member_legend(results, m);
            if columns.len() > 1 {
                label = format!("{}, {label}", bubble_name(results, &case.stem, &m.label, col)?);
            }
            let (dash, colour) = if dash_by_column {
                (DASHES[j % 3], i)
            } else if columns.len() > 1 {
                (DASHES[i % 3], j)
            } else {
                (DASHES[i % 3], i)
            };
            series.push(Series {
                label,
                points: points(&c),
                dash,
                colour: Some(colour),
                width: 2,
            });
        }
    }
    let linear = Panel {
        title: format!("{title}: {}", case_title(case)),
        x_label: "t / τ".into(),
        y_label: y_label.into(),
        series: series.clone(),
        ..Default::default()
    };
    // Pressures: the paper shows the late stage, where they differ by orders of
    // magnitude (log P_g from t = 0.3); everything else: the early stage (log t).
    let late = columns.iter().all(|c| c.starts_with("pg_"));
    let second = Panel {
        title: if late {
            format!("{title}, late stage (log P_g, t ≥ 0.3)")
        } else {
            format!("{title}, early times (log t)")
        },
        logx: !late,
        logy: late,
        series: series
            .into_iter()
            .map(|mut s| {
                s.points
                    .retain(|p| if late { p.0 >= 0.3 && p.1 > 0.0 } else { p.0 > 0.0 });
                s.label = String::new();
                s
            })
            .collect(),
        ..linear.clone()
    };
    Ok(vec![linear, second])
}

fn final_values(results: &Results<'_>, figure: &PlannedFigure, title: &str) -> Result<Vec<Panel>, FigureError> {
    let mut panels = vec![];
    for case in &figure.cases {
        // Group members by the fluid (every swept parameter but the volume).
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = vec![];
        for m in &case.members {
            let x = m.number("bubbles.volumes[1]");
            if x.is_nan() {
                return Err(format!("`{}/{}` does not sweep bubbles.volumes[1]", case.stem, m.label).into());
            }
            let fluid = CaseMember {
                params: m
                    .params
                    .iter()
                    .filter(|(p, _)| p != "bubbles.volumes[1]")
                    .cloned()
                    .collect(),
                ..m.clone()
            };
            let key = member_legend(results, &fluid);
            let y = results.final_value(&case.stem, &m.label, "rel_ratio_2")?;
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push((x, y)),
                None => groups.push((key, vec![(x, y)])),
            }
        }
        let series = groups
            .into_iter()
            .enumerate()
            .map(|(i, (label, mut pts))| {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series {
                    label,
                    points: pts,
                    dash: DASHES[i % 3],
                    colour: Some(i),
                    width: 2,
                }
            })
            .collect();
        panels.push(Panel {
            title: format!("{title}: {}", case_title(case)),
            x_label: "v2⁰ / v1⁰".into(),
            y_label: "(v2/v1) / (v2⁰/v1⁰) at t_end".into(),
            series,
            y_range: (Some(0.0), Some(1.1)),
            ..Default::default()
        });
    }
    Ok(panels)
}

/// Fig. 14: the hex runs and the circles approximations, one panel per spacing of the
/// 2L:1S configuration (√13.5, which keeps the gas fraction, and the caption's √15).
fn comparison(results: &Results<'_>, title: &str) -> Result<Vec<Panel>, FigureError> {
    let hex = results.case("fig14_hex")?;
    let mut panels = vec![];
    for (circles, spacing_2l1s, name) in [
        (
            "fig14_circles",
            13.5f64.sqrt(),
            "2L:1S at d = √13.5 (gas fraction kept)",
        ),
        (
            "fig14_circles_sqrt15",
            15f64.sqrt(),
            "2L:1S at d = √15 (the caption's spacing)",
        ),
    ] {
        let mut series = vec![];
        let spacing_of = |m: &CaseMember| m.number("bubbles.spacing");
        let lattice_of = |m: &CaseMember| m.text("bubbles.lattice");
        let wanted = |m: &CaseMember| {
            let d = spacing_of(m);
            (d - 3.0).abs() < 1e-9 || (d - spacing_2l1s).abs() < 1e-9
        };
        for m in hex.members.iter().filter(|m| wanted(m)) {
            let lattice = lattice_of(m);
            for k in ["1", "2"] {
                let c = results.curve(&hex.stem, &m.label, &format!("area_{k}"))?;
                let who = bubble_name(results, &hex.stem, &m.label, &format!("area_{k}"))?;
                series.push(Series {
                    label: format!(
                        "hex {}, {who}",
                        lattice.replace("2L1S", "2L:1S").replace("1L2S", "1L:2S")
                    ),
                    points: points(&c),
                    dash: Dash::Solid,
                    colour: Some(if lattice == "1L2S" { 0 } else { 1 }),
                    width: if lattice == "1L2S" { 3 } else { 1 },
                });
            }
        }
        let circ = results.case(circles)?;
        for m in circ.members.iter().filter(|m| wanted(m)) {
            let lattice = lattice_of(m);
            let partition = m.text("bubbles.partition");
            // Split by area, configurations of the same gas fraction give the same curves
            // (self-similar): at √13.5 draw one pair.
            let same_fraction = (spacing_2l1s - 13.5f64.sqrt()).abs() < 1e-9;
            if partition == "area" && lattice != "1L2S" && same_fraction {
                continue;
            }
            for k in ["1", "2"] {
                let c = results.curve(&circ.stem, &m.label, &format!("size_{k}"))?;
                let who = bubble_name(results, &circ.stem, &m.label, &format!("size_{k}"))?;
                let (dash, colour, label) = if partition == "area" && same_fraction {
                    (Dash::Dashed, 2, format!("circles, split by area, {who}"))
                } else if partition == "area" {
                    (
                        Dash::Dashed,
                        if lattice == "1L2S" { 0 } else { 1 },
                        format!(
                            "circles {}, split by area, {who}",
                            lattice.replace("2L1S", "2L:1S").replace("1L2S", "1L:2S")
                        ),
                    )
                } else {
                    (
                        Dash::Dotted,
                        if lattice == "1L2S" { 0 } else { 1 },
                        format!(
                            "circles {}, split by circumference, {who}",
                            lattice.replace("2L1S", "2L:1S").replace("1L2S", "1L:2S")
                        ),
                    )
                };
                series.push(Series {
                    label,
                    points: points(&c),
                    dash,
                    colour: Some(colour),
                    width: 2,
                });
            }
        }
        panels.push(Panel {
            title: format!("{title}: bubble areas, β = 0, Pe = 0.018; {name}"),
            x_label: "t / τ".into(),
            y_label: "bubble area / R0²".into(),
            series,
            ..Default::default()
        });
    }
    Ok(panels)
}

/// Write one curve as `data/<slug>.csv` with a header of the axis names.
fn write_curve(dir: &Path, prefix: &str, x: &str, y: &str, s: &Series) -> Result<PathBuf, FigureError> {
    let mut slug: String = s
        .label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '.' { c } else { '_' })
        .collect();
    while slug.contains("__") {
        slug = slug.replace("__", "_");
    }
    let slug = slug.trim_matches('_').to_string();
    let slug = if slug.is_empty() { "curve".to_string() } else { slug };
    let path = dir.join(format!("{prefix}{slug}.csv"));
    let io = |source| FigureError::Io {
        path: path.clone(),
        source,
    };
    let mut w = csv::Writer::from_path(&path).map_err(|e| io(std::io::Error::other(e)))?;
    let header = |s: &str| s.split(" (").next().unwrap_or(s).trim().to_string();
    w.write_record([header(x), header(y)])
        .map_err(|e| io(std::io::Error::other(e)))?;
    for (a, b) in &s.points {
        w.write_record([format_f64(*a), format_f64(*b)])
            .map_err(|e| io(std::io::Error::other(e)))?;
    }
    w.flush().map_err(io)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_titles_lose_their_figure_prefix_and_betas_are_fractions() {
        let case = |t: &str| super::super::plan::CaseRuns {
            stem: "fig5".into(),
            path: PathBuf::new(),
            title: Some(t.into()),
            members: vec![],
        };
        assert_eq!(case_title(&case("Fig. 5: area ratio")), "area ratio");
        assert_eq!(case_title(&case("Fig. 14 study: x")), "Fig. 14 study: x");
        assert_eq!(case_title(&case("no prefix")), "no prefix");
        assert_eq!(beta_fraction(0.8), "4/5");
        assert_eq!(beta_fraction(0.9090909090909091), "10/11");
        assert_eq!(beta_fraction(0.3), "0.3");
    }
}
