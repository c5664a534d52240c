//! Figs 11–12: field maps of the snapshots of one hex run, drawn by [`super::fieldmap`],
//! with the measures of each snapshot ([`super::snapshots`]) as the figure's data.

use super::fieldmap::{self, FieldMapStyle};
use super::figures::{Drawn, FigureError};
use super::plan::PlannedFigure;
use super::results::Results;
use super::snapshots;
use crate::io::output::format_f64;
use std::path::Path;

/// Draw the field maps of `figure` (its first case file, a single hex run) into `dir`:
/// `<id>.png`, `<id>.svg` and `data/snapshots.csv`.
pub fn draw(results: &Results<'_>, figure: &PlannedFigure, dir: &Path) -> Result<Drawn, FigureError> {
    let case = &figure.cases[0];
    let member = case
        .members
        .first()
        .ok_or_else(|| format!("`{}` has no run", case.stem))?;
    results.run_series(member.run)?; // the run must have completed
    let run_dir = results.run_dir(&case.stem, &member.label)?;
    let frames = fieldmap::frames_from_run(&run_dir, fieldmap::DEFAULT_FIELD)?;
    let title = format!("Fig. {}: {}", figure.figure.number, super::figures::case_title(case));
    let images = fieldmap::write_field_maps(dir, figure.figure.id, &title, &frames, &FieldMapStyle::default())?;
    let path = dir.join("data").join("snapshots.csv");
    let io = |e: csv::Error| FigureError::Io {
        path: path.clone(),
        source: std::io::Error::other(e),
    };
    let mut w = csv::Writer::from_path(&path).map_err(io)?;
    w.write_record([
        "t",
        "max_eig_diff",
        "argmax_x",
        "argmax_y",
        "window",
        "eps6_bubble1",
        "eps3_bubble2",
        "film_12",
        "film_22",
        "film_11",
    ])
    .map_err(io)?;
    for f in &frames {
        let m = snapshots::measure(f)?;
        w.write_record([
            format_f64(m.time),
            format_f64(m.max_value),
            format_f64(m.argmax[0]),
            format_f64(m.argmax[1]),
            format!("{}–{}", m.window[0], m.window[1]),
            format_f64(m.eps6_bubble1),
            format_f64(m.eps3_bubble2),
            format_f64(m.film_12),
            format_f64(m.film_22),
            format_f64(m.film_11),
        ])
        .map_err(io)?;
    }
    w.flush().map_err(|source| FigureError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(Drawn {
        images,
        data: vec![path],
    })
}
