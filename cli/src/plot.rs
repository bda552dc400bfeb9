//! SVG plots (plotters): the demo's and `run --plot`'s figures, and the book's.
//!
//! The SVG is drawn into memory and written in one go, so a path that cannot be written is a
//! [`CliError::Io`] naming it and no half-written file is left behind. Text (titles, axis
//! labels, legends) goes into the SVG as `<text>` elements laid out by plotters' built-in
//! estimate of the glyph widths: no font file and no system font is needed.
//!
//! The look is made to be read where the figures are shown, the book's 900 px column and a
//! browser window: text of about 17 px and more (the tick labels were 9.7 px before), tick
//! labels without `-0` or floating-point noise, a ± bound in one colour under one legend entry
//! ([`Series::band`]), spans of time such as GNSS outages shaded ([`Panel::with_shading`]), and
//! no background of its own (the page's shows through, so the book can give the figures of its
//! dark themes their own treatment).

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::CliError;

/// One line of a panel.
///
/// A point with a non-finite coordinate breaks the line: the points before and after it are
/// drawn as separate pieces under one legend entry (a gap, or the two sides of a ±3σ bound).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in order.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (e.g. a ±3σ bound).
    pub dashed: bool,
}

impl Series {
    /// A solid line through `points`.
    pub fn line(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.to_string(),
            points,
            dashed: false,
        }
    }

    /// A dashed line through `points`.
    pub fn dashed(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.to_string(),
            points,
            dashed: true,
        }
    }

    /// A bound on both sides, `upper` and `lower`, drawn dashed in one colour under one legend
    /// entry (the two sides are one series, joined by a break).
    pub fn band(name: &str, upper: Vec<(f64, f64)>, lower: Vec<(f64, f64)>) -> Series {
        let mut points = upper;
        points.push((f64::NAN, f64::NAN));
        points.extend(lower);
        Series::dashed(name, points)
    }

    /// The band ±y about zero for the `(x, y)` points (y ≥ 0, e.g. 3σ).
    pub fn plus_minus(name: &str, points: Vec<(f64, f64)>) -> Series {
        let lower = points.iter().map(|&(x, y)| (x, -y)).collect();
        Series::band(name, points, lower)
    }
}

/// Spans of the x axis shaded over the panel's whole height, such as the GNSS outages of a run,
/// under one legend entry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Shading {
    /// Legend text.
    pub name: String,
    /// The spans (start, end); a span with a non-finite end, or end before start, is not drawn.
    pub spans: Vec<(f64, f64)>,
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
    /// Spans of the x axis to shade (none: empty).
    pub shaded: Shading,
}

impl Panel {
    /// A panel with a title, axis labels and lines, unequal axes and nothing shaded.
    pub fn new(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
        Panel {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series,
            equal_axes: false,
            shaded: Shading::default(),
        }
    }

    /// The same panel with `spans` of the x axis shaded under the legend entry `name`.
    pub fn with_shading(mut self, name: &str, spans: Vec<(f64, f64)>) -> Panel {
        self.shaded = Shading {
            name: name.to_string(),
            spans,
        };
        self
    }
}

/// Width of the picture (px).
const WIDTH: u32 = 900;
/// Height of one panel (px).
const PANEL_HEIGHT: u32 = 480;
/// Font size of a panel's title, in plotters' units (its SVG text comes out at 0.806 of them:
/// 21.8 px).
const TITLE_SIZE: u32 = 27;
/// Font size of the axis descriptions (18.5 px).
const AXIS_SIZE: u32 = 23;
/// Font size of the tick labels and the legend (16.9 px).
const LABEL_SIZE: u32 = 21;
/// The colour of the text, axes and frame: a dark grey that reads on the light themes and,
/// inverted by the book's stylesheet, on the dark ones.
const INK: RGBColor = RGBColor(34, 34, 34);
/// The fill of a shaded span: light grey, translucent so the grid shows through.
const SHADE: RGBColor = RGBColor(120, 120, 120);
/// Its opacity.
const SHADE_ALPHA: f64 = 0.16;
/// Colours of the series, in order (then repeated).
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Writes `panels`, stacked top to bottom, as one SVG file at `path`.
///
/// Each panel has its title, axis labels, a light grid and a legend of its named series; a
/// dashed series is drawn dashed in the plot and in the legend. With
/// [`Panel::equal_axes`] a metre on the x axis is as long as a metre on the y axis (the
/// shorter range is widened about its centre). The axis ranges cover the finite points with a
/// 5 % margin. Fails with [`CliError::Io`] if the file cannot be written, and with
/// [`CliError::Run`] if there is no panel.
pub fn write_svg(path: &Path, panels: &[Panel]) -> Result<(), CliError> {
    let svg = render(panels)?;
    std::fs::write(path, svg).map_err(|e| CliError::io(path, e))
}

/// The SVG text of `panels` (what [`write_svg`] writes; the book's figures use it too).
pub fn render(panels: &[Panel]) -> Result<String, CliError> {
    if panels.is_empty() {
        return Err(CliError::Run("plot: nothing to draw (no panel)".into()));
    }
    let rows =
        u32::try_from(panels.len()).map_err(|_| CliError::Run("plot: too many panels".into()))?;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH, PANEL_HEIGHT * rows)).into_drawing_area();
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

fn draw_error<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> CliError {
    CliError::Run(format!("plot: {e}"))
}

/// The chart's frame (caption, margins, label areas) on `area` for the given ranges.
fn frame<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &Panel,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, CliError> {
    ChartBuilder::on(area)
        .caption(
            &panel.title,
            ("sans-serif", TITLE_SIZE).into_font().color(&INK),
        )
        .margin(12)
        .x_label_area_size(60)
        .y_label_area_size(95)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(draw_error)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    let (mut x, mut y) = ranges(panel);
    if panel.equal_axes {
        // Measure the plotting area of the same frame on a scratch picture of the same size.
        let (w, h) = area.dim_in_pixel();
        let mut scratch = String::new();
        let probe = SVGBackend::with_string(&mut scratch, (w, h)).into_drawing_area();
        let (pw, ph) = frame(&probe, panel, x, y)?.plotting_area().dim_in_pixel();
        (x, y) = equalise(x, y, f64::from(pw.max(1)), f64::from(ph.max(1)));
    }
    let mut chart = frame(area, panel, x, y)?;
    let (x_decimals, y_decimals) = (tick_decimals(x.0, x.1), tick_decimals(y.0, y.1));
    let x_tick = move |v: &f64| tick_label(*v, x_decimals);
    let y_tick = move |v: &f64| tick_label(*v, y_decimals);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(TICKS)
        .y_labels(TICKS)
        .x_label_formatter(&x_tick)
        .y_label_formatter(&y_tick)
        .label_style(("sans-serif", LABEL_SIZE).into_font().color(&INK))
        .axis_desc_style(("sans-serif", AXIS_SIZE).into_font().color(&INK))
        .axis_style(INK)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(draw_error)?;
    let mut named = false;
    let spans: Vec<(f64, f64)> = panel
        .shaded
        .spans
        .iter()
        .filter(|(a, b)| a.is_finite() && b.is_finite() && b > a)
        .map(|&(a, b)| (a.max(x.0), b.min(x.1)))
        .filter(|(a, b)| b > a)
        .collect();
    if !spans.is_empty() {
        let fill = SHADE.mix(SHADE_ALPHA).filled();
        let drawn = chart
            .draw_series(
                spans
                    .into_iter()
                    .map(|(a, b)| Rectangle::new([(a, y.0), (b, y.1)], fill)),
            )
            .map_err(draw_error)?;
        if !panel.shaded.name.is_empty() {
            named = true;
            drawn
                .label(panel.shaded.name.as_str())
                .legend(move |(lx, ly)| Rectangle::new([(lx, ly - 7), (lx + 20, ly + 7)], fill));
        }
    }
    for (i, s) in panel.series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let style = colour.stroke_width(if s.dashed { 1 } else { 2 });
        let pieces = pieces(&s.points);
        let drawn = if s.dashed {
            chart
                .draw_series(
                    pieces
                        .into_iter()
                        .map(|p| DashedPathElement::new(p, 6, 4, style)),
                )
                .map_err(draw_error)?
        } else {
            // A lone point (between two gaps) is a dot; the rest are lines.
            chart
                .draw_series(
                    pieces
                        .iter()
                        .filter(|p| p.len() == 1)
                        .map(|p| Circle::new(p[0], 2, style.filled())),
                )
                .map_err(draw_error)?;
            chart
                .draw_series(
                    pieces
                        .into_iter()
                        .filter(|p| p.len() >= 2)
                        .map(|p| PathElement::new(p, style)),
                )
                .map_err(draw_error)?
        };
        if !s.name.is_empty() {
            named = true;
            let entry = drawn.label(s.name.as_str());
            if s.dashed {
                entry.legend(move |(lx, ly)| {
                    DashedPathElement::new(vec![(lx, ly), (lx + 20, ly)], 6, 4, style)
                });
            } else {
                entry
                    .legend(move |(lx, ly)| PathElement::new(vec![(lx, ly), (lx + 20, ly)], style));
            }
        }
    }
    if named {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", LABEL_SIZE).into_font().color(&INK))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(draw_error)?;
    }
    Ok(())
}

/// The number of tick labels plotters puts on an axis at most (its mesh's default).
const TICKS: usize = 11;

/// The decimals the tick labels of the axis range `lo..hi` need: plotters puts its ticks
/// [`TICKS`] at most, at a step of 1, 2 or 5 × 10ᵏ, so k below zero gives −k decimals.
fn tick_decimals(lo: f64, hi: f64) -> usize {
    let ticks = RangedCoordf64::from(lo..hi).key_points(TICKS);
    let step = ticks
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    // 1 % above the step, so a step of 0.1 that came out as 0.0999… still gives one decimal.
    (-(1.01 * step).log10().floor()).clamp(0.0, 15.0) as usize
}

/// A tick label for the value `v` with `decimals` decimals, never `-0` (a tick at zero that
/// came out as −1e-17) and no floating-point noise (0.30000000000000004 is `0.3`).
fn tick_label(v: f64, decimals: usize) -> String {
    let mut s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s.remove(0);
    }
    s
}

/// The runs of finite points of `points` (a non-finite point ends a run).
fn pieces(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut run = Vec::new();
    for &(a, b) in points {
        if a.is_finite() && b.is_finite() {
            run.push((a, b));
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out
}

/// The x and y ranges of the panel's finite points with a 5 % margin; (0, 1) for an axis with
/// no finite point, and ±1 (or ±1 % of the value) about a single value.
fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let finite = || {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(a, b)| a.is_finite() && b.is_finite())
    };
    let span = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if lo > hi {
            (0.0, 1.0)
        } else if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()).max(1.0) {
            let d = (0.01 * lo.abs()).max(1.0);
            (lo - d, hi + d)
        } else {
            let m = 0.05 * (hi - lo);
            (lo - m, hi + m)
        }
    };
    (
        span(&mut finite().map(|p| p.0)),
        span(&mut finite().map(|p| p.1)),
    )
}

/// Widens the shorter of the ranges `x`, `y` about its centre so that one unit is as many
/// pixels on both axes of a plotting area `pw` × `ph` pixels.
fn equalise(x: (f64, f64), y: (f64, f64), pw: f64, ph: f64) -> ((f64, f64), (f64, f64)) {
    let scale = ((x.1 - x.0) / pw).max((y.1 - y.0) / ph); // units per pixel
    let widen = |r: (f64, f64), pixels: f64| {
        let c = 0.5 * (r.0 + r.1);
        let half = 0.5 * scale * pixels;
        (c - half, c + half)
    };
    (widen(x, pw), widen(y, ph))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(title: &str, equal_axes: bool) -> Panel {
        Panel {
            title: title.into(),
            x_label: "east (m)".into(),
            y_label: "north (m)".into(),
            series: vec![
                Series {
                    name: "truth".into(),
                    points: (0..50)
                        .map(|i| (f64::from(i), 0.1 * f64::from(i)))
                        .collect(),
                    dashed: false,
                },
                Series {
                    name: "±3σ bound".into(),
                    points: vec![(0.0, 1.0), (49.0, 1.0), (f64::NAN, 0.0), (0.0, -1.0)],
                    dashed: true,
                },
            ],
            equal_axes,
            shaded: Shading::default(),
        }
    }

    /// The `stroke="…"` colours of the `<polyline>`s of `svg` that draw series (in the
    /// palette, not the axes or the grid), in order.
    fn polyline_colours(svg: &str) -> Vec<String> {
        let palette: Vec<String> = COLOURS
            .iter()
            .map(|c| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2))
            .collect();
        svg.split("<polyline")
            .skip(1)
            .filter_map(|p| {
                let at = p.find("stroke=\"")? + 8;
                Some(p[at..at + p[at..].find('"')?].to_string())
            })
            .filter(|c| palette.contains(c))
            .collect()
    }

    /// The texts of the `<text>` elements of `svg`, trimmed.
    fn texts(svg: &str) -> Vec<&str> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| Some(t[t.find('>')? + 1..t.find("</text>")?].trim()))
            .collect()
    }

    #[test]
    fn text_is_large_enough_to_read_at_the_figures_width() {
        let svg = render(&[panel("p", false)]).unwrap();
        let sizes: Vec<f64> = svg
            .split("font-size=\"")
            .skip(1)
            .map(|t| t[..t.find('"').unwrap()].parse().unwrap())
            .collect();
        assert!(sizes.len() > 10);
        // Every text, tick labels included, at least 16 px in a 900 px wide picture.
        assert!(sizes.iter().all(|&s| s >= 16.0), "{sizes:?}");
    }

    #[test]
    fn tick_labels_have_the_decimals_of_their_step_and_no_negative_zero() {
        // plotters' ticks for these ranges step by 0.5, 0.02, 20 and 0.0005.
        assert_eq!(tick_decimals(-2.3, 2.3), 1);
        assert_eq!(tick_decimals(-0.1, 0.1), 2);
        assert_eq!(tick_decimals(0.0, 200.0), 0);
        assert_eq!(tick_decimals(1.0, 1.004), 4);
        assert_eq!(tick_label(-1e-17, 1), "0.0");
        assert_eq!(tick_label(-0.0, 0), "0");
        assert_eq!(tick_label(0.30000000000000004, 1), "0.3");
        assert_eq!(tick_label(-0.5, 1), "-0.5");
        // A range about zero whose ticks land on ±1e-17 rather than 0 labels none "-0.0".
        let p = Panel::new(
            "about zero",
            "t (s)",
            "e (m)",
            vec![Series::line("e", vec![(0.0, -0.3), (1.0, 0.1), (2.0, 0.3)])],
        );
        let svg = render(&[p]).unwrap();
        let labels = texts(&svg);
        assert!(
            !labels.iter().any(|t| ["-0", "-0.0", "-0.00"].contains(t)),
            "{labels:?}"
        );
        assert!(
            labels.contains(&"0.0"),
            "the zero tick is labelled: {labels:?}"
        );
        assert!(
            labels.contains(&"-0.3") && labels.contains(&"0.3"),
            "{labels:?}"
        );
    }

    #[test]
    fn a_band_is_one_colour_and_one_legend_entry() {
        let up: Vec<(f64, f64)> = (0..20).map(|i| (f64::from(i), 1.0)).collect();
        let p = Panel::new(
            "band",
            "t (s)",
            "e (m)",
            vec![
                Series::line("error", vec![(0.0, 0.0), (19.0, 0.5)]),
                Series::plus_minus("±3σ", up.clone()),
            ],
        );
        let s = &p.series[1];
        assert_eq!(s.points.len(), 41);
        assert!(s.points[20].0.is_nan() && s.points[40] == (19.0, -1.0));
        let svg = render(&[p]).unwrap();
        let colours = polyline_colours(&svg);
        // The error line and its legend sample in one colour; every dash of both sides and
        // the legend's dashes in another.
        assert!(colours.len() > 10, "{colours:?}");
        let first = &colours[0];
        assert_eq!(
            colours.iter().filter(|c| *c == first).count(),
            2,
            "{colours:?}"
        );
        let second = &colours[1];
        assert_ne!(first, second);
        assert!(
            colours.iter().all(|c| c == first || c == second),
            "{colours:?}"
        );
        assert_eq!(
            texts(&svg).iter().filter(|t| **t == "±3σ").count(),
            1,
            "one legend entry"
        );
    }

    #[test]
    fn spans_are_shaded_under_one_legend_entry_and_clipped_to_the_axis() {
        let p = Panel::new(
            "outages",
            "t (s)",
            "e (m)",
            vec![Series::line("e", vec![(0.0, 0.0), (100.0, 1.0)])],
        )
        .with_shading(
            "GNSS outage",
            vec![(10.0, 20.0), (50.0, 65.0), (f64::NAN, 3.0), (90.0, 80.0)],
        );
        let svg = render(&[p]).unwrap();
        let fill = "opacity=\"0.16\" fill=\"#787878\"";
        // Two spans (the NaN and the reversed one are not drawn) and the legend's swatch.
        assert_eq!(svg.matches(fill).count(), 3, "{svg}");
        assert_eq!(
            texts(&svg).iter().filter(|t| **t == "GNSS outage").count(),
            1
        );
        // A span beyond the axis is clipped to it.
        let q = Panel::new(
            "clip",
            "t",
            "e",
            vec![Series::line("e", vec![(0.0, 0.0), (1.0, 1.0)])],
        )
        .with_shading("", vec![(-5.0, 0.5)]);
        let svg = render(&[q]).unwrap();
        assert_eq!(svg.matches(fill).count(), 1);
    }

    #[test]
    fn the_picture_has_no_background_of_its_own() {
        let svg = render(&[panel("p", false)]).unwrap();
        // No rectangle covers the picture: the page's background shows through.
        let covering = svg
            .split("<rect")
            .skip(1)
            .filter(|r| r.contains("width=\"900\"") && r.contains("height=\"480\""))
            .count();
        assert_eq!(covering, 0, "{svg}");
        // The same check sees the white background plotters draws when asked to.
        let mut white = String::new();
        {
            let root =
                SVGBackend::with_string(&mut white, (WIDTH, PANEL_HEIGHT)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.present().unwrap();
        }
        assert!(white.contains("width=\"900\" height=\"480\""), "{white}");
    }

    #[test]
    fn text_and_series_names_are_in_the_svg() {
        let svg = render(&[panel("A & <B>", false), panel("Trajectory", true)]).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // Escaped for XML.
        assert!(svg.contains("A &amp; &lt;B&gt;"), "title missing");
        for text in ["Trajectory", "east (m)", "north (m)", "truth", "±3σ bound"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // The dashed bound is drawn as many short pieces, the truth as one polyline.
        assert!(svg.matches("<polyline").count() > 10);
    }

    #[test]
    fn pieces_split_at_non_finite_points() {
        let p = pieces(&[
            (0.0, 0.0),
            (1.0, 1.0),
            (f64::NAN, 0.0),
            (2.0, f64::INFINITY),
            (3.0, 3.0),
        ]);
        assert_eq!(p, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)]]);
    }

    #[test]
    fn equal_axes_give_the_same_units_per_pixel() {
        let (x, y) = equalise((0.0, 100.0), (0.0, 10.0), 800.0, 400.0);
        let sx = (x.1 - x.0) / 800.0;
        let sy = (y.1 - y.0) / 400.0;
        assert!((sx - sy).abs() < 1e-12 && (x.1 - x.0 - 100.0).abs() < 1e-9);
        assert!((0.5 * (y.0 + y.1) - 5.0).abs() < 1e-12 && y.1 - y.0 > 10.0);
    }

    #[test]
    fn ranges_cover_the_points_and_survive_degenerate_data() {
        let empty = Panel {
            series: vec![],
            ..panel("empty", true)
        };
        assert_eq!(ranges(&empty), ((0.0, 1.0), (0.0, 1.0)));
        let p = panel("p", false);
        let ((x0, x1), (y0, y1)) = ranges(&p);
        assert!(x0 < 0.0 && x1 > 49.0 && y0 < -1.0 && y1 > 4.9);
        assert!(render(&[empty]).is_ok());
        assert!(render(&[]).is_err());
    }

    #[test]
    fn a_file_is_written_and_an_unwritable_path_is_an_io_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.svg");
        write_svg(&path, &[panel("Written", false)]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("Written") && text.contains("truth"));
        let bad = dir.path().join("no such directory").join("plot.svg");
        match write_svg(&bad, &[panel("x", false)]) {
            Err(e @ CliError::Io { .. }) => {
                assert!(e.to_string().contains("no such directory"), "{e}");
                assert_eq!(e.exit_code(), 1);
            }
            other => panic!("expected an I/O error, got {other:?}"),
        }
        assert!(!bad.exists());
    }
}
