//! The book's SVG figures, drawn with the command-line program's plots
//! ([`estimator_cli::plot`]): the same look as `estimator run --plot`, and text laid out without
//! any font file, so a figure is the same on every machine and its staleness check is exact.

pub use estimator_cli::plot::{Panel, Series};

/// The SVG text of `panels`, stacked top to bottom.
///
/// # Panics
///
/// If `panels` is empty or plotters fails to draw (a bug in the chapter's code, found by its
/// test).
pub fn svg(panels: &[Panel]) -> String {
    estimator_cli::plot::render(panels)
        .unwrap_or_else(|e| panic!("the figure cannot be drawn: {e}"))
}

/// A line from `(x, y)` points.
pub fn series(name: &str, points: Vec<(f64, f64)>) -> Series {
    Series::line(name, points)
}

/// A dashed line from `(x, y)` points.
pub fn dashed(name: &str, points: Vec<(f64, f64)>) -> Series {
    Series::dashed(name, points)
}

/// A bound on both sides (`upper`, `lower`), dashed, in one colour under one legend entry.
pub fn band(name: &str, upper: Vec<(f64, f64)>, lower: Vec<(f64, f64)>) -> Series {
    Series::band(name, upper, lower)
}

/// The band ±y about zero (such as ±3σ about an error) for `(x, y)` points with y ≥ 0.
pub fn plus_minus(name: &str, points: Vec<(f64, f64)>) -> Series {
    Series::plus_minus(name, points)
}

/// The spans of x where a flag is set, from `(x, flag)` pairs in order of x: each from the
/// first x with the flag to the first x after it without (or the last x with it), for
/// [`Panel::with_shading`] (such as the GNSS outages of a run).
pub fn spans(points: impl IntoIterator<Item = (f64, bool)>) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for (x, flag) in points {
        match (open, flag) {
            (None, true) => open = Some((x, x)),
            (Some((a, _)), true) => open = Some((a, x)),
            (Some((a, _)), false) => {
                out.push((a, x));
                open = None;
            }
            (None, false) => {}
        }
    }
    out.extend(open);
    out
}

/// A panel with a title, axis labels and lines.
pub fn panel(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel::new(title, x_label, y_label, series)
}

/// `p` with room above its lines for the legend, which the plots draw in the upper right: an
/// unnamed, invisible one-point series `frac` of the data's height above the highest point.
pub fn with_headroom(mut p: Panel, frac: f64) -> Panel {
    let pts = p
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|q| q.1.is_finite());
    let (x0, lo, hi) = pts.fold((f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY), |a, q| {
        (a.0.min(q.0), a.1.min(q.1), a.2.max(q.1))
    });
    if x0.is_finite() && hi > lo {
        p.series.push(dashed("", vec![(x0, hi + frac * (hi - lo))]));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_run_from_the_first_flagged_x_to_the_first_unflagged_one() {
        let flags = [
            (0.0, false),
            (1.0, true),
            (2.0, true),
            (3.0, false),
            (4.0, true),
            (5.0, true),
        ];
        // The second span is still open at the end: it ends at the last flagged x.
        assert_eq!(spans(flags), vec![(1.0, 3.0), (4.0, 5.0)]);
        assert!(spans([(0.0, false), (1.0, false)]).is_empty());
        assert_eq!(spans([(7.0, true)]), vec![(7.0, 7.0)]);
    }
}
