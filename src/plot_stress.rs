//! Figures of the stress-controlled runs, each written as PNG and SVG (`STEM.png`,
//! `STEM.svg`): the gamma_dot(t) time series (paper Fig. 3, log y), the tau_jam map over
//! (phi, sigma) with contour lines and a colour bar (Fig. 4), and the stress-controlled flow
//! curve (Fig. 6). Self-contained on `plotters` on purpose (no shared plot helpers yet).
//! Values a log axis cannot show (<= 0, non-finite) are dropped.

use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

const SIZE: (u32, u32) = (900, 650);

fn perr<E: std::fmt::Debug>(stem: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Other(format!("cannot draw figure {}: {e:?}", stem.display()))
}

/// Run the drawing `$body` (which uses `$root`) once on a PNG and once on an SVG backend,
/// writing STEM.png and STEM.svg (the body is type-checked for each backend).
macro_rules! render {
    ($stem:expr, |$root:ident| $body:block) => {{
        let stem: &Path = $stem;
        if let Some(dir) = stem.parent() {
            std::fs::create_dir_all(dir)?;
        }
        {
            let png = std::path::PathBuf::from(format!("{}.png", stem.display()));
            let $root = BitMapBackend::new(&png, SIZE).into_drawing_area();
            $root.fill(&WHITE).map_err(perr(stem))?;
            (|| -> Result<()> { $body })()?;
            $root.present().map_err(perr(stem))?;
        }
        {
            let svg = std::path::PathBuf::from(format!("{}.svg", stem.display()));
            let $root = SVGBackend::new(&svg, SIZE).into_drawing_area();
            $root.fill(&WHITE).map_err(perr(stem))?;
            (|| -> Result<()> { $body })()?;
            $root.present().map_err(perr(stem))?;
        }
        Ok(())
    }};
}

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (1e-6, 1.0);
    }
    if hi / lo < 10.0 {
        let m = (hi * lo).sqrt();
        return (m / 10f64.sqrt(), m * 10f64.sqrt());
    }
    (lo / 1.5, hi * 1.5)
}

/// One gamma_dot(t) series of Fig. 3.
pub struct TimeSeries {
    pub label: String,
    pub t: Vec<f64>,
    pub gamma_dot: Vec<f64>,
}

/// Fig. 3: |gamma_dot|(t) on a log axis, with the jam threshold as a dashed line.
pub fn time_series(stem: &Path, title: &str, series: &[TimeSeries], threshold: f64, t_run: f64) -> Result<()> {
    let floor = threshold / 100.0;
    let (lo, hi) = log_range(series.iter().flat_map(|s| s.gamma_dot.iter().map(|g| g.abs().max(floor))).chain([threshold]));
    render!(stem, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            // room for half of the last time label, centred on the right edge
            .margin_right(35)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(0.0..t_run, crate::plot::log_axis(lo, hi))
            .map_err(perr(stem))?;
        chart
            .configure_mesh()
            .x_desc("t")
            .y_desc("|gamma_dot|")
            .x_label_formatter(&|v| crate::plot::tick_label(crate::plot::Scale::Linear, *v))
            .y_label_formatter(&|v| crate::plot::tick_label(crate::plot::Scale::Log, *v))
            .draw()
            .map_err(perr(stem))?;
        for (k, s) in series.iter().enumerate() {
            let c = crate::plot::palette(k);
            chart
                .draw_series(LineSeries::new(
                    s.t.iter().zip(&s.gamma_dot).map(|(&t, &g)| (t, g.abs().max(floor))),
                    c.stroke_width(2),
                ))
                .map_err(perr(stem))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .draw_series(DashedLineSeries::new([(0.0, threshold), (t_run, threshold)], 8, 5, BLACK.stroke_width(1)))
            .map_err(perr(stem))?
            .label("jam threshold")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .label_font(crate::plot::LABEL_FONT)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(perr(stem))?;
        Ok(())
    })
}

/// Colour of u in [0, 1]: dark blue (jammed) - red (transient) - bright yellow (flow), as
/// the paper's Fig. 4; grey where there is no value (a point not run yet).
pub fn colour(u: f64) -> RGBColor {
    if !u.is_finite() {
        return RGBColor(200, 200, 200);
    }
    let u = u.clamp(0.0, 1.0);
    let stops = [(0.0, (20.0, 20.0, 110.0)), (0.5, (200.0, 30.0, 40.0)), (1.0, (255.0, 235.0, 60.0))];
    let k = if u <= 0.5 { 0 } else { 1 };
    let (u0, a) = stops[k];
    let (u1, b) = stops[k + 1];
    let w = (u - u0) / (u1 - u0);
    let mix = |p: f64, q: f64| (p + w * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Bilinear interpolation of a grid z[i][j] (i over x, j over y) at fractional indices.
fn bilinear(z: &[f64], nx: usize, ny: usize, fx: f64, fy: f64) -> f64 {
    let i = (fx.floor() as usize).min(nx - 2);
    let j = (fy.floor() as usize).min(ny - 2);
    let (u, v) = (fx - i as f64, fy - j as f64);
    let at = |a: usize, b: usize| z[a * ny + b];
    (1.0 - u) * (1.0 - v) * at(i, j) + u * (1.0 - v) * at(i + 1, j) + (1.0 - u) * v * at(i, j + 1) + u * v * at(i + 1, j + 1)
}

/// Marching squares on the grid (x_i, y_j, `z[i][j]`): line segments of the level set z = c.
pub fn contour_segments(x: &[f64], y: &[f64], z: &[f64], c: f64) -> Vec<[(f64, f64); 2]> {
    let (nx, ny) = (x.len(), y.len());
    let mut out = Vec::new();
    if nx < 2 || ny < 2 {
        return out;
    }
    let at = |i: usize, j: usize| z[i * ny + j];
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            // corners counter-clockwise: (i,j), (i+1,j), (i+1,j+1), (i,j+1)
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let vals: Vec<f64> = corners.iter().map(|&(a, b)| at(a, b)).collect();
            if vals.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let mut pts = Vec::new();
            for e in 0..4 {
                let (a, b) = (e, (e + 1) % 4);
                let (va, vb) = (vals[a], vals[b]);
                if (va < c) != (vb < c) {
                    let w = (c - va) / (vb - va);
                    let (pa, pb) = (corners[a], corners[b]);
                    let px = x[pa.0] + w * (x[pb.0] - x[pa.0]);
                    let py = y[pa.1] + w * (y[pb.1] - y[pa.1]);
                    pts.push((px, py));
                }
            }
            if pts.len() == 2 {
                out.push([pts[0], pts[1]]);
            } else if pts.len() == 4 {
                // saddle: pair by the cell-centre value
                let centre = vals.iter().sum::<f64>() / 4.0;
                if (centre < c) == (vals[0] < c) {
                    out.push([pts[0], pts[3]]);
                    out.push([pts[1], pts[2]]);
                } else {
                    out.push([pts[0], pts[1]]);
                    out.push([pts[2], pts[3]]);
                }
            }
        }
    }
    out
}

/// Fig. 4: tau_jam / t_run over (phi, log10 sigma), bilinear between grid points, with
/// contour lines at 0.1, 0.3, 0.5, 0.7, 0.9 t_run, the grid points marked, and a colour bar.
/// `tau` is row-major `[phi][sigma]`; needs at least 2 phi and 2 sigma.
/// With `model`, the model's phase boundaries are drawn over the map: the jammed region
/// (red) and the metastable region (blue) of [`crate::model::phase_diagram()`].
pub fn tau_map(
    stem: &Path,
    phis: &[f64],
    sigmas: &[f64],
    tau: &[f64],
    t_run: f64,
    model: Option<&[crate::model::phase_diagram::PhaseDiagramRow]>,
) -> Result<()> {
    let (np, ns) = (phis.len(), sigmas.len());
    if np < 2 || ns < 2 || tau.len() != np * ns {
        return Err(Error::invalid("tau map", format!("{np} phi x {ns} sigma"), "needs at least 2 packing fractions and 2 stresses"));
    }
    let ls: Vec<f64> = sigmas.iter().map(|s| s.log10()).collect();
    let u: Vec<f64> = tau.iter().map(|t| t / t_run).collect();
    let (x0, x1) = (phis[0], phis[np - 1]);
    let (y0, y1) = (ls[0], ls[ns - 1]);
    let levels = [0.1, 0.3, 0.5, 0.7, 0.9];
    render!(stem, |root| {
        let (main, bar) = root.split_horizontally(SIZE.0 - 140);
        let mut chart = ChartBuilder::on(&main)
            .caption("tau_jam / T_run", ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(perr(stem))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("phi")
            .y_desc("sigma")
            .x_label_formatter(&|v| format!("{v:.4}"))
            .y_label_formatter(&|v| format!("{:.0e}", 10f64.powf(*v)))
            .draw()
            .map_err(perr(stem))?;
        let (mx, my) = (120usize, 120usize);
        let fidx = |v: f64, grid: &[f64]| -> f64 {
            // fractional index of v in a monotone grid
            let k = grid.partition_point(|g| *g <= v).clamp(1, grid.len() - 1);
            (k - 1) as f64 + (v - grid[k - 1]) / (grid[k] - grid[k - 1])
        };
        let mut cells = Vec::with_capacity(mx * my);
        for a in 0..mx {
            for b in 0..my {
                let (xa, xb) = (x0 + (x1 - x0) * a as f64 / mx as f64, x0 + (x1 - x0) * (a + 1) as f64 / mx as f64);
                let (ya, yb) = (y0 + (y1 - y0) * b as f64 / my as f64, y0 + (y1 - y0) * (b + 1) as f64 / my as f64);
                let v = bilinear(&u, np, ns, fidx(0.5 * (xa + xb), phis), fidx(0.5 * (ya + yb), &ls));
                cells.push(Rectangle::new([(xa, ya), (xb, yb)], colour(v).filled()));
            }
        }
        chart.draw_series(cells).map_err(perr(stem))?;
        for &c in &levels {
            let segs = contour_segments(phis, &ls, &u, c);
            chart
                .draw_series(segs.into_iter().map(|s| PathElement::new(vec![s[0], s[1]], WHITE.stroke_width(2))))
                .map_err(perr(stem))?;
        }
        chart
            .draw_series(phis.iter().flat_map(|&p| ls.iter().map(move |&s| Circle::new((p, s), 3, BLACK.filled()))))
            .map_err(perr(stem))?;
        if let Some(rows) = model {
            type Edge = fn(&crate::model::phase_diagram::PhaseDiagramRow) -> Option<f64>;
            let edges: [(Edge, RGBColor, &str); 4] = [
                (|r| r.jammed_lower, RED, "model: jammed"),
                (|r| r.jammed_upper, RED, ""),
                (|r| r.metastable_lower, BLUE, "model: metastable"),
                (|r| r.metastable_upper, BLUE, ""),
            ];
            for (edge, col, label) in edges {
                // one polyline per run of rows where the edge exists and lies in the map
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for r in rows {
                    match edge(r).filter(|s| *s > 0.0).map(|s| s.log10()).filter(|l| *l >= y0 && *l <= y1) {
                        Some(l) => runs.last_mut().unwrap().push((r.phi, l)),
                        None => runs.push(Vec::new()),
                    }
                }
                for (k, run) in runs.into_iter().filter(|r| r.len() >= 2).enumerate() {
                    let series = chart.draw_series(std::iter::once(PathElement::new(run, col.stroke_width(3)))).map_err(perr(stem))?;
                    if k == 0 && !label.is_empty() {
                        series.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
                    }
                }
            }
            chart
                .configure_series_labels()
                .label_font(crate::plot::LABEL_FONT)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(perr(stem))?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(55)
            .margin_bottom(60)
            .margin_right(10)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(perr(stem))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("tau_jam / T_run")
            .axis_desc_style(crate::plot::LABEL_FONT)
            .y_labels(6)
            .draw()
            .map_err(perr(stem))?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], colour(0.5 * (a + b)).filled())
        }))
        .map_err(perr(stem))?;
        cb.draw_series(levels.iter().map(|&c| PathElement::new(vec![(0.0, c), (1.0, c)], WHITE.stroke_width(2))))
            .map_err(perr(stem))?;
        Ok(())
    })
}

/// One flow curve of Fig. 6: per point (sigma, time-averaged gamma_dot, its standard error,
/// whether the flow was steady; `protocol::stress::flow_drift`).
pub struct FlowCurve {
    pub label: String,
    pub points: Vec<(f64, f64, f64, bool)>,
}

/// Fig. 6: sigma against the time-averaged gamma_dot of the flowing part (log-log), with
/// horizontal error bars, open circles where the flow was not steady; `reference` adds
/// strain-controlled (gamma_dot, sigma) points.
pub fn flow_curve(stem: &Path, curves: &[FlowCurve], reference: Option<(&str, &[(f64, f64)])>) -> Result<()> {
    let gd = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).chain(reference.iter().flat_map(|r| r.1.iter().map(|p| p.0)));
    let sg = curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)).chain(reference.iter().flat_map(|r| r.1.iter().map(|p| p.1)));
    let (gx0, gx1) = log_range(gd);
    let (sy0, sy1) = log_range(sg);
    let ok = |v: f64| v.is_finite() && v > 0.0;
    render!(stem, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption("stress-controlled flow curve", ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(crate::plot::log_axis(gx0, gx1), crate::plot::log_axis(sy0, sy1))
            .map_err(perr(stem))?;
        chart
            .configure_mesh()
            .x_desc("<gamma_dot> (flowing part)")
            .y_desc("sigma")
            .x_label_formatter(&|v| crate::plot::tick_label(crate::plot::Scale::Log, *v))
            .y_label_formatter(&|v| crate::plot::tick_label(crate::plot::Scale::Log, *v))
            .draw()
            .map_err(perr(stem))?;
        if let Some((label, pts)) = reference {
            chart
                .draw_series(LineSeries::new(pts.iter().filter(|p| ok(p.0) && ok(p.1)).cloned(), BLACK.stroke_width(1)))
                .map_err(perr(stem))?;
            chart
                .draw_series(pts.iter().filter(|p| ok(p.0) && ok(p.1)).map(|&p| Cross::new(p, 5, BLACK.stroke_width(2))))
                .map_err(perr(stem))?
                .label(label.to_string())
                .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
        }
        for (k, c) in curves.iter().enumerate() {
            let col = crate::plot::palette(k);
            let pts: Vec<(f64, f64, f64, bool)> = c.points.iter().filter(|p| ok(p.0) && ok(p.1)).cloned().collect();
            chart
                .draw_series(pts.iter().map(|&(s, g, e, _)| {
                    let e = if e.is_finite() { e.min(0.9 * g) } else { 0.0 };
                    PathElement::new(vec![(g - e, s), (g + e, s)], col.stroke_width(2))
                }))
                .map_err(perr(stem))?;
            chart
                .draw_series(pts.iter().map(|&(s, g, _, steady)| {
                    Circle::new((g, s), 5, if steady { col.filled() } else { col.stroke_width(2) })
                }))
                .map_err(perr(stem))?
                .label(c.label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, col.filled()));
        }
        if curves.iter().any(|c| c.points.iter().any(|p| !p.3)) {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(perr(stem))?
                .label("open: gamma_dot not steady")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .label_font(crate::plot::LABEL_FONT)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(perr(stem))?;
        Ok(())
    })
}
