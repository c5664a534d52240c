//! Figs 11–12: field maps of the snapshots of one hex run (drawn by [`super::fieldmap`]).

use super::figures::{Drawn, FigureError};
use super::plan::PlannedFigure;
use super::results::Results;
use std::path::Path;

/// Draw the field maps of `figure` into `dir`.
pub fn draw(_results: &Results<'_>, figure: &PlannedFigure, _dir: &Path) -> Result<Drawn, FigureError> {
    Err(FigureError::Missing(format!(
        "{}: field maps are not drawn yet",
        figure.figure.id
    )))
}
