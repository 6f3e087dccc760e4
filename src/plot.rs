//! Small reusable figure helpers on `plotters`: XY charts (linear or log axes) with several
//! named series (lines, dashed lines, markers, optional vertical error bars, filled regions),
//! one or more panels side by side, written as BOTH PNG and SVG by one call.
//!
//! Generic on purpose (flow curves, hysteresis loops, model curves all use it); what a figure
//! shows is decided by its caller. Points that a log axis cannot show (<= 0) and non-finite
//! points are dropped; a non-finite point also breaks a line into segments, so gaps in data
//! show as gaps.

use std::path::{Path, PathBuf};

use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

pub use plotters::style::RGBColor;

/// A figure that could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot write figure {path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Line,
    Dashed,
    Markers,
    LineMarkers,
    /// a closed, translucent polygon through the points (a region of a diagram)
    Fill,
}

/// One named data series; an empty name keeps it out of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// symmetric vertical error bars, one per point
    pub y_err: Option<Vec<f64>>,
    pub style: Style,
    pub color: RGBColor,
    pub width: u32,
}

impl Series {
    pub fn new(
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: RGBColor,
    ) -> Self {
        Self {
            name: name.into(),
            points,
            y_err: None,
            style,
            color,
            width: 2,
        }
    }
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self::new(name, points, Style::Line, color)
    }
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self::new(name, points, Style::Markers, color)
    }
    pub fn with_errors(mut self, y_err: Vec<f64>) -> Self {
        self.y_err = Some(y_err);
        self
    }
    pub fn with_width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

/// One panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    /// axis ranges; `None`: from the data
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub legend: Legend,
}

/// Where the legend box goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Chart {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            legend: Legend::UpperLeft,
        }
    }
    pub fn log_log(mut self) -> Self {
        self.x_scale = Scale::Log;
        self.y_scale = Scale::Log;
        self
    }
    pub fn push(&mut self, s: Series) -> &mut Self {
        self.series.push(s);
        self
    }
}

/// Legend and small-label font. 14 px because plotters' ttf rasteriser drops the upper half
/// of a 'j' at 11-13, 18 and 20 px (DejaVu Sans), which turned "jam threshold" into ",am".
pub const LABEL_FONT: (&str, f64) = ("sans-serif", 14.0);

/// A colour from a fixed qualitative palette (matplotlib's tab10), cycling: ten, so that the
/// ten stresses of `paper-fig4` in one Fig. 3 each get their own.
pub fn palette(i: usize) -> RGBColor {
    const COLORS: [RGBColor; 10] = [
        RGBColor(0x1f, 0x77, 0xb4),
        RGBColor(0xff, 0x7f, 0x0e),
        RGBColor(0x2c, 0xa0, 0x2c),
        RGBColor(0xd6, 0x27, 0x28),
        RGBColor(0x94, 0x67, 0xbd),
        RGBColor(0x8c, 0x56, 0x4b),
        RGBColor(0xe3, 0x77, 0xc2),
        RGBColor(0x7f, 0x7f, 0x7f),
        RGBColor(0xbc, 0xbd, 0x22),
        RGBColor(0x17, 0xbe, 0xcf),
    ];
    COLORS[i % COLORS.len()]
}

fn visible(scale: Scale, v: f64) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

/// Data range of a chart along one axis, padded a little (5 % linear, factor 1.2 log).
fn auto_range(values: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| visible(scale, *v))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return if scale == Scale::Log {
            (0.1, 10.0)
        } else {
            (0.0, 1.0)
        };
    }
    match scale {
        Scale::Linear => {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            let (lo, hi) = if hi > lo {
                (lo, hi)
            } else {
                (lo / 2.0, hi * 2.0)
            };
            (lo / 1.2, hi * 1.2)
        }
    }
}

fn ranges(chart: &Chart) -> ((f64, f64), (f64, f64)) {
    let all = || chart.series.iter().flat_map(|s| s.points.iter());
    let x = chart
        .x_range
        .unwrap_or_else(|| auto_range(all().map(|p| p.0), chart.x_scale));
    let y = chart.y_range.unwrap_or_else(|| {
        let with_err = chart.series.iter().flat_map(|s| {
            s.points.iter().enumerate().flat_map(move |(i, p)| {
                let e = s
                    .y_err
                    .as_ref()
                    .and_then(|e| e.get(i))
                    .copied()
                    .unwrap_or(0.0);
                [p.1 - e, p.1 + e, p.1]
            })
        });
        auto_range(with_err.filter(|v| v.is_finite()), chart.y_scale)
    });
    (x, y)
}

/// Tick labels without float noise: "1e-5" on log axes, "0.785" on linear ones.
pub(crate) fn tick_label(scale: Scale, v: f64) -> String {
    match scale {
        Scale::Log => format!("{v:.0e}"),
        Scale::Linear => {
            let rounded = (v * 1e9).round() / 1e9;
            format!("{rounded}")
        }
    }
}

/// The ticks of a log axis over [lo, hi]: labelled ones (each decade from three decades on, 1, 2
/// and 5 a decade from one, every 1..9 below one) and the light grid (1..9 a decade). Plotters'
/// own log ticks label some values twice ("1e-4" at 1e-4 and at 1e-5 x 10) and crowd the light
/// lines on ranges under two decades.
pub(crate) fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    const EVERY: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let decades = (hi / lo).log10();
    let labelled: &[f64] = if decades >= 3.0 {
        &[1.0]
    } else if decades >= 1.0 {
        &[1.0, 2.0, 5.0]
    } else {
        &EVERY
    };
    // a relative slack keeps a tick that falls on an end of the range (10^e against a literal)
    let (from, to) = (lo * (1.0 - 1e-9), hi * (1.0 + 1e-9));
    let points = |mantissas: &[f64]| {
        let mut v = Vec::new();
        let mut e = lo.log10().floor() as i32;
        while 10f64.powi(e) <= to {
            v.extend(mantissas.iter().map(|m| m * 10f64.powi(e)).filter(|x| (from..=to).contains(x)));
            e += 1;
        }
        v
    };
    (points(labelled), points(&EVERY))
}

/// A log axis over [lo, hi] with the ticks of [`log_ticks`].
pub(crate) fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let (labelled, light) = log_ticks(lo, hi);
    (lo..hi).log_scale().with_key_points(labelled).with_light_points(light)
}

/// Split at points the axes cannot show or that lie outside the ranges `xr`, `yr` (plotters
/// would pin those to the border).
fn segments(
    points: &[(f64, f64)],
    xs: Scale,
    ys: Scale,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let inside = |v: f64, r: (f64, f64)| v >= r.0.min(r.1) && v <= r.0.max(r.1);
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        if visible(xs, x) && visible(ys, y) && inside(x, xr) && inside(y, yr) {
            if let Some(seg) = out.last_mut() {
                seg.push((x, y));
            }
        } else if out.last().is_some_and(|s| !s.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn draw_panel<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
    xr: X,
    yr: Y,
    bounds: ((f64, f64), (f64, f64)),
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    let mut ctx = ChartBuilder::on(area)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(xr, yr)
        .map_err(e)?;
    let (fx, fy) = (
        |v: &f64| tick_label(chart.x_scale, *v),
        |v: &f64| tick_label(chart.y_scale, *v),
    );
    ctx.configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    let (xs, ys) = (chart.x_scale, chart.y_scale);
    let mut any_label = false;
    for s in &chart.series {
        let color = s.color;
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: s.width,
        };
        let mut labelled = false;
        // a filled region is kept whole (plotters clips polygons itself)
        let segs = if s.style == Style::Fill {
            segments(
                &s.points,
                xs,
                ys,
                (f64::NEG_INFINITY, f64::INFINITY),
                (f64::NEG_INFINITY, f64::INFINITY),
            )
        } else {
            segments(&s.points, xs, ys, bounds.0, bounds.1)
        };
        for seg in segs {
            let anno = match s.style {
                Style::Line => ctx
                    .draw_series(LineSeries::new(seg.clone(), style))
                    .map_err(e)?,
                Style::Dashed => ctx
                    .draw_series(DashedLineSeries::new(seg.clone(), 8, 5, style))
                    .map_err(e)?,
                Style::Markers => ctx
                    .draw_series(
                        seg.iter()
                            .map(|p| Circle::new(*p, 3 + s.width / 2, color.filled())),
                    )
                    .map_err(e)?,
                Style::LineMarkers => {
                    ctx.draw_series(
                        seg.iter()
                            .map(|p| Circle::new(*p, 3 + s.width / 2, color.filled())),
                    )
                    .map_err(e)?;
                    ctx.draw_series(LineSeries::new(seg.clone(), style))
                        .map_err(e)?
                }
                Style::Fill => ctx
                    .draw_series(std::iter::once(Polygon::new(
                        seg.clone(),
                        color.mix(0.25).filled(),
                    )))
                    .map_err(e)?,
            };
            if !labelled && !s.name.is_empty() {
                labelled = true;
                any_label = true;
                let legend_style = style;
                let fill = s.style == Style::Fill;
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    if fill {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.mix(0.4).filled())
                            .into_dyn()
                    } else {
                        PathElement::new(vec![(x, y), (x + 18, y)], legend_style).into_dyn()
                    }
                });
            }
        }
        if let Some(errs) = &s.y_err {
            // drawn as paths (plotters' ErrorBar needs a feature this crate does not enable);
            // on a log axis a bar reaching <= 0 is cut at y / 10
            let bars = s.points.iter().zip(errs).filter_map(|(&(x, y), &err)| {
                let lo = if ys == Scale::Log && y - err <= 0.0 {
                    y / 10.0
                } else {
                    y - err
                };
                (visible(xs, x) && visible(ys, y) && err.is_finite())
                    .then(|| PathElement::new(vec![(x, lo), (x, y + err)], color.stroke_width(1)))
            });
            ctx.draw_series(bars).map_err(e)?;
        }
    }
    if any_label {
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(LABEL_FONT)
            .position(match chart.legend {
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
            })
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

fn draw_all<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Chart],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, chart) in areas.iter().zip(panels) {
        let b = ranges(chart);
        let ((x0, x1), (y0, y1)) = b;
        match (chart.x_scale, chart.y_scale) {
            (Scale::Linear, Scale::Linear) => draw_panel(area, chart, x0..x1, y0..y1, b)?,
            (Scale::Log, Scale::Linear) => {
                draw_panel(area, chart, log_axis(x0, x1), y0..y1, b)?
            }
            (Scale::Linear, Scale::Log) => {
                draw_panel(area, chart, x0..x1, log_axis(y0, y1), b)?
            }
            (Scale::Log, Scale::Log) => {
                draw_panel(area, chart, log_axis(x0, x1), log_axis(y0, y1), b)?
            }
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// Write `panels` side by side to `<stem>.png` and `<stem>.svg`; `size` is per panel, in pixels.
/// Returns the two paths.
pub fn write_figure(
    stem: &Path,
    panels: &[Chart],
    size: (u32, u32),
) -> Result<(PathBuf, PathBuf), PlotError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let total = (size.0 * panels.len().max(1) as u32, size.1);
    let fail = |p: &Path, m: String| PlotError {
        path: p.display().to_string(),
        message: m,
    };
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    }
    draw_all(BitMapBackend::new(&png, total).into_drawing_area(), panels)
        .map_err(|m| fail(&png, m))?;
    draw_all(SVGBackend::new(&svg, total).into_drawing_area(), panels)
        .map_err(|m| fail(&svg, m))?;
    Ok((png, svg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_label_each_value_once_and_stay_in_range() {
        // Fig. 6 of a one-phi run: 6.7e-6..3.3e-4 (1.7 decades) and 6.1e-5..6.1e-4 (one)
        for (lo, hi, want) in [
            (6.7e-6, 3.3e-4, vec!["1e-5", "2e-5", "5e-5", "1e-4", "2e-4"]),
            (6.1e-5, 6.1e-4, vec!["1e-4", "2e-4", "5e-4"]),
            (2e-4, 9e-4, vec!["2e-4", "3e-4", "4e-4", "5e-4", "6e-4", "7e-4", "8e-4", "9e-4"]),
            (1e-9, 1e-1, vec!["1e-9", "1e-8", "1e-7", "1e-6", "1e-5", "1e-4", "1e-3", "1e-2", "1e-1"]),
        ] {
            let (labelled, light) = log_ticks(lo, hi);
            let labels: Vec<String> = labelled.iter().map(|&v| tick_label(Scale::Log, v)).collect();
            assert_eq!(labels, want, "range {lo}..{hi}");
            assert!(light.iter().all(|&v| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9)));
            assert!(light.windows(2).all(|w| w[0] < w[1]));
            // every labelled tick is also a grid line
            assert!(labelled.iter().all(|v| light.contains(v)));
        }
        // no range a log axis can show: no ticks (and no endless loop)
        assert_eq!(log_ticks(0.0, 1.0), (vec![], vec![]));
        assert_eq!(log_ticks(1e-3, f64::INFINITY), (vec![], vec![]));
    }

    #[test]
    fn segments_break_at_invisible_points() {
        let pts = [
            (1.0, 1.0),
            (2.0, f64::NAN),
            (3.0, 1.0),
            (4.0, 2.0),
            (5.0, -1.0),
        ];
        let all = (f64::NEG_INFINITY, f64::INFINITY);
        let lin = segments(&pts, Scale::Linear, Scale::Linear, all, all);
        assert_eq!(lin.len(), 2);
        let log = segments(&pts, Scale::Linear, Scale::Log, all, all);
        assert_eq!(log.iter().map(|s| s.len()).collect::<Vec<_>>(), vec![1, 2]);
        let clipped = segments(&pts, Scale::Linear, Scale::Linear, (0.0, 3.5), all);
        assert_eq!(
            clipped.iter().map(|s| s.len()).collect::<Vec<_>>(),
            vec![1, 1]
        );
    }

    #[test]
    fn writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let mut chart = Chart::new("test", "x", "y").log_log();
        chart.push(
            Series::markers("data", vec![(1.0, 1.0), (10.0, 100.0)], palette(0))
                .with_errors(vec![0.5, 20.0]),
        );
        chart.push(Series::line(
            "fit",
            vec![(1.0, 1.0), (10.0, 100.0)],
            palette(1),
        ));
        let (png, svg) =
            write_figure(&dir.path().join("fig"), &[chart.clone(), chart], (400, 300)).unwrap();
        assert!(std::fs::metadata(png).unwrap().len() > 1000);
        let svg_text = std::fs::read_to_string(svg).unwrap();
        assert!(svg_text.contains("<svg") && svg_text.contains("fit"));
    }
}
