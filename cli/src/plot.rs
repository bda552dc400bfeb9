//! SVG plots (plotters). (Owned by the demo/gnss/plot work; `run --plot` calls it too.)

use std::path::Path;

use crate::CliError;

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in order.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (e.g. a ±3σ bound).
    pub dashed: bool,
}

/// One chart: a title, axis labels and its lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Equal scales on both axes (for a trajectory in metres).
    pub equal_axes: bool,
}

/// Writes `panels`, stacked top to bottom, as one SVG file at `path`.
pub fn write_svg(_path: &Path, _panels: &[Panel]) -> Result<(), CliError> {
    Err(CliError::Run("plot: not implemented yet".into()))
}
