//! `fricjam model ...`: closed forms of eq. (1) and the model figures (paper Figs. 2 and 5).
//!
//! - `critical --a A --c C [--json]`: keys `b_c`, `sigma_c`, `gamma_dot_c`
//! - `yield --a0 A0 --c C --phi-eta PE --phi-c PC [--phi PHI] [--json]`: keys `phi_sigma`,
//!   `sigma_yield` (at phi_sigma), and `sigma_yield_at_phi` when `--phi` is given
//! - `flow-curves --out DIR`: fig2_model_flow_curves.{csv,png,svg}
//! - `phase-diagram --out DIR`: fig5_model_phase_diagram.{csv,png,svg}
//!
//! The paper gives no values of a0 and c; the figure defaults (a0 = 100, c = 100,
//! phi_c = 0.79375 = the middle of the paper's 0.7925-0.795, phi_eta = 0.819) are illustrative
//! round numbers that put gamma_dot_c near 1e-3, where the simulations show the loop. Replace
//! them by the `fricjam analyze` fit.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use serde_json::json;

use crate::model::{self, Branch, ModelError, ModelParams, Regime, PHI_RCP};
use crate::plot::{self, Chart, RGBColor, Series, Style};

#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    #[command(subcommand)]
    pub command: ModelCommand,
}

#[derive(Debug, Clone, Subcommand)]
pub enum ModelCommand {
    /// Critical point b_c, sigma_c, gamma_dot_c of eq. (1) for given a and c
    Critical(CriticalArgs),
    /// phi_sigma and the yield stress at phi_sigma for b = b_c(phi_c)
    Yield(YieldArgs),
    /// Model flow curves (paper Fig. 2): CSV + PNG + SVG
    FlowCurves(FigureArgs),
    /// Model phase diagram (paper Fig. 5): CSV + PNG + SVG
    PhaseDiagram(FigureArgs),
}

#[derive(Debug, Clone, Args)]
pub struct CriticalArgs {
    /// coefficient a of eq. (1), > 0
    #[arg(long, allow_negative_numbers = true)]
    pub a: f64,
    /// coefficient c of eq. (1), > 0
    #[arg(long, allow_negative_numbers = true)]
    pub c: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Args)]
pub struct YieldArgs {
    /// a0 in a(phi) = a0 |phi_eta - phi| (phi_eta - phi), > 0
    #[arg(long, allow_negative_numbers = true)]
    pub a0: f64,
    /// coefficient c, > 0
    #[arg(long, allow_negative_numbers = true)]
    pub c: f64,
    /// phi_eta in (0, 1)
    #[arg(long, allow_negative_numbers = true)]
    pub phi_eta: f64,
    /// phi_c in (0, phi_eta)
    #[arg(long, allow_negative_numbers = true)]
    pub phi_c: f64,
    /// also report the yield stress (larger root of gamma_dot = 0) at this phi
    #[arg(long, allow_negative_numbers = true)]
    pub phi: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Args)]
pub struct FigureArgs {
    /// a0 (frictional and frictionless panels)
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub a0: f64,
    /// c (frictional and frictionless panels)
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub c: f64,
    /// phi_eta of the frictional panel
    #[arg(long, default_value_t = 0.819, allow_negative_numbers = true)]
    pub phi_eta: f64,
    /// phi_c of the frictional panel (b = b_c(phi_c))
    #[arg(long, default_value_t = 0.79375, allow_negative_numbers = true)]
    pub phi_c: f64,
    /// phi_eta = phi_c = phi_sigma of the frictionless panel (b = 0)
    #[arg(long, default_value_t = PHI_RCP, allow_negative_numbers = true)]
    pub phi_rcp: f64,
    /// output directory
    #[arg(long)]
    pub out: PathBuf,
}

/// Turn a model error's parameter name into the flag the user typed.
fn flag_error(e: ModelError) -> String {
    format!("--{}", e.to_string().replace('_', "-"))
}

pub fn run(args: ModelArgs) -> Result<(), String> {
    execute(args, &mut std::io::stdout())
}

/// `run` with the output stream given (for tests).
pub fn execute(args: ModelArgs, out: &mut dyn Write) -> Result<(), String> {
    let io = |e: std::io::Error| format!("cannot write output: {e}");
    match args.command {
        ModelCommand::Critical(a) => {
            let cp = model::critical_point(a.a, a.c).map_err(flag_error)?;
            if a.json {
                let v =
                    json!({"b_c": cp.b_c, "sigma_c": cp.sigma_c, "gamma_dot_c": cp.gamma_dot_c});
                writeln!(out, "{v}").map_err(io)?;
            } else {
                writeln!(out, "critical point of gamma_dot = a sigma^1/2 - b sigma + c sigma^2 (a = {}, c = {})", a.a, a.c)
                    .map_err(io)?;
                writeln!(
                    out,
                    "  b_c         = {:.10e}   (3/2) a^(2/3) c^(1/3)",
                    cp.b_c
                )
                .map_err(io)?;
                writeln!(
                    out,
                    "  sigma_c     = {:.10e}   (1/4) (a/c)^(2/3)",
                    cp.sigma_c
                )
                .map_err(io)?;
                writeln!(
                    out,
                    "  gamma_dot_c = {:.10e}   (3/16) a^(4/3) / c^(1/3)",
                    cp.gamma_dot_c
                )
                .map_err(io)?;
            }
        }
        ModelCommand::Yield(a) => {
            let params =
                ModelParams::frictional(a.a0, a.c, a.phi_eta, a.phi_c).map_err(flag_error)?;
            let phi_sigma = params.phi_sigma();
            let sigma_yield = params.sigma_yield_at_onset();
            let at_phi = match a.phi {
                Some(phi) => {
                    model::check_phi("phi", phi).map_err(flag_error)?;
                    Some((phi, params.at(phi).yield_stress()))
                }
                None => None,
            };
            if a.json {
                let mut v = json!({"phi_sigma": phi_sigma, "sigma_yield": sigma_yield});
                if let Some((_, y)) = at_phi {
                    v["sigma_yield_at_phi"] = json!(y);
                }
                writeln!(out, "{v}").map_err(io)?;
            } else {
                writeln!(out, "b = b_c(phi_c) = {:.10e}", params.b).map_err(io)?;
                writeln!(
                    out,
                    "  phi_sigma   = {phi_sigma:.10}   phi_eta - (phi_eta - phi_c) / 2^(1/4)"
                )
                .map_err(io)?;
                writeln!(
                    out,
                    "  sigma_yield = {sigma_yield:.10e}   (a(phi_sigma) / 2c)^(2/3)"
                )
                .map_err(io)?;
                if let Some((phi, y)) = at_phi {
                    match y {
                        Some(y) => writeln!(out, "  yield stress at phi = {phi}: {y:.10e} (larger root of gamma_dot = 0)"),
                        None => writeln!(out, "  no yield stress at phi = {phi} (phi < phi_sigma)"),
                    }
                    .map_err(io)?;
                }
            }
        }
        ModelCommand::FlowCurves(a) => {
            let files = write_flow_curves(&a)?;
            for f in files {
                writeln!(out, "wrote {}", f.display()).map_err(io)?;
            }
        }
        ModelCommand::PhaseDiagram(a) => {
            let files = write_phase_diagram(&a)?;
            for f in files {
                writeln!(out, "wrote {}", f.display()).map_err(io)?;
            }
        }
    }
    Ok(())
}

fn figure_params(a: &FigureArgs) -> Result<(ModelParams, ModelParams), String> {
    let frictional = ModelParams::frictional(a.a0, a.c, a.phi_eta, a.phi_c).map_err(flag_error)?;
    let frictionless = ModelParams::frictionless(a.a0, a.c, a.phi_rcp).map_err(flag_error)?;
    Ok((frictional, frictionless))
}

fn write_csv(path: &Path, header: &str, rows: impl Iterator<Item = String>) -> Result<(), String> {
    let mut text = String::from(header);
    text.push('\n');
    for r in rows {
        text.push_str(&r);
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.12e}"))
}

/// The packing fractions of the paper's Fig. 1 (used for the frictional model curves, Fig. 2a).
pub const FIG1_PHIS: [f64; 7] = [0.78, 0.7925, 0.795, 0.7975, 0.79875, 0.80, 0.82];

/// One model flow curve: each stable branch sampled in rate (so it reaches low rates and its
/// ends), the unstable branch in stress; `None` separates the pieces. Points are
/// (sigma, gamma_dot, regime) with gamma_dot > 0.
fn sample_curve(params: &ModelParams, phi: f64) -> Vec<Option<(f64, f64, Regime)>> {
    let curve = params.at(phi).flow_curve();
    let rates = model::log_space(1e-8, 10.0, 700);
    let mut out = Vec::new();
    let point = |s: f64| {
        let g = curve.coefficients.gamma_dot(s);
        (g > 0.0).then(|| Some((s, g, curve.classify(s))))
    };
    for branch in curve.branches() {
        let (lo, hi) = curve.branch_interval(branch).unwrap_or((0.0, 0.0));
        if branch == Branch::Upper {
            // the unstable piece between the branches, dense near its ends
            if let Some((u_lo, u_hi)) = curve.unstable {
                let start = if u_lo > 0.0 { u_lo } else { u_hi * 1e-6 };
                out.extend(
                    model::log_space(start, u_hi, 300)
                        .into_iter()
                        .filter_map(point),
                );
                out.push(None);
            }
        }
        for &g in &rates {
            out.extend(curve.sigma_on_branch(g, branch).and_then(point));
        }
        if branch == Branch::Lower && hi > lo {
            out.extend(point(hi));
        }
        out.push(None);
    }
    out
}

fn regime_name(r: Regime) -> &'static str {
    match r {
        Regime::Stable(_) => "stable",
        Regime::Metastable(_) => "metastable",
        Regime::Unstable => "unstable",
        Regime::NoFlow => "no_flow",
    }
}

/// One sampled model curve of a figure.
struct ModelCurve {
    name: String,
    phi: f64,
    /// (sigma, gamma_dot, regime); `None` breaks the line
    points: Vec<Option<(f64, f64, Regime)>>,
    color: RGBColor,
    width: u32,
}

/// Flow-curve panel: sigma(gamma_dot), stable parts solid, the unstable branch dashed.
fn flow_curve_panel(title: &str, curves: &[ModelCurve]) -> Chart {
    let mut chart = Chart::new(title, "strain rate dγ/dt", "shear stress σ").log_log();
    chart.x_range = Some((1e-5, 1.0));
    chart.legend = plot::Legend::LowerRight;
    for ModelCurve {
        name,
        points,
        color,
        width,
        ..
    } in curves
    {
        let pick = |unstable: bool| -> Vec<(f64, f64)> {
            points
                .iter()
                .map(|p| match p {
                    Some((s, g, r)) if (*r == Regime::Unstable) == unstable => (*g, *s),
                    _ => (f64::NAN, f64::NAN),
                })
                .collect()
        };
        chart.push(Series::line(name.clone(), pick(false), *color).with_width(*width));
        chart.push(Series::new("", pick(true), Style::Dashed, *color).with_width(1));
    }
    let in_view = curves
        .iter()
        .flat_map(|c| c.points.iter().flatten())
        .filter(|p| p.1 >= 1e-5 && p.1 <= 1.0);
    let (lo, hi) = in_view.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    if lo.is_finite() && hi > lo {
        chart.y_range = Some((lo, hi * 1.5));
    }
    chart
}

/// Paper Fig. 2: model flow curves, frictional (Fig. 1's phi values plus phi_c, phi_sigma,
/// phi_eta highlighted in red, blue, green) and frictionless (b = 0, critical curve in red).
pub fn write_flow_curves(a: &FigureArgs) -> Result<Vec<PathBuf>, String> {
    let (fr, fl) = figure_params(a)?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("--out {}: {e}", a.out.display()))?;
    let red = RGBColor(0xd6, 0x27, 0x28);
    let blue = RGBColor(0x1f, 0x4e, 0xd8);
    let green = RGBColor(0x2c, 0xa0, 0x2c);
    // thin curves in colours distinct from the highlighted red, blue, green
    let thin = |i: usize| {
        [
            RGBColor(0xff, 0x7f, 0x0e),
            RGBColor(0x94, 0x67, 0xbd),
            RGBColor(0x8c, 0x56, 0x4b),
            RGBColor(0xe3, 0x77, 0xc2),
            RGBColor(0x7f, 0x7f, 0x7f),
            RGBColor(0xbc, 0xbd, 0x22),
            RGBColor(0x17, 0xbe, 0xcf),
        ][i % 7]
    };

    let mut fric = Vec::new();
    for (i, &phi) in FIG1_PHIS.iter().enumerate() {
        fric.push(ModelCurve {
            name: format!("φ = {phi}"),
            phi,
            points: sample_curve(&fr, phi),
            color: thin(i),
            width: 1,
        });
    }
    for (label, phi, color) in [
        ("φ_c", fr.phi_c(), red),
        ("φ_σ", fr.phi_sigma(), blue),
        ("φ_η", fr.phi_eta, green),
    ] {
        fric.push(ModelCurve {
            name: format!("{label} = {phi:.5}"),
            phi,
            points: sample_curve(&fr, phi),
            color,
            width: 3,
        });
    }
    let phis_fl = [
        fl.phi_eta - 0.04,
        fl.phi_eta - 0.02,
        fl.phi_eta - 0.01,
        fl.phi_eta,
        fl.phi_eta + 0.01,
        fl.phi_eta + 0.02,
    ];
    let mut fless = Vec::new();
    for (i, &phi) in phis_fl.iter().enumerate() {
        let critical = phi == fl.phi_eta;
        let (color, width) = if critical { (red, 3) } else { (thin(i), 1) };
        let name = if critical {
            format!("φ_rcp = {phi:.4} (critical)")
        } else {
            format!("φ = {phi:.4}")
        };
        fless.push(ModelCurve {
            name,
            phi,
            points: sample_curve(&fl, phi),
            color,
            width,
        });
    }
    let stem = a.out.join("fig2_model_flow_curves");
    let csv = stem.with_extension("csv");
    let rows = |panel: &'static str, curves: &[ModelCurve], params: ModelParams| {
        let mut rows = Vec::new();
        for curve in curves {
            for &(s, g, r) in curve.points.iter().flatten() {
                rows.push(format!(
                    "{panel},{},{},{},{},{s:.12e},{g:.12e},{}",
                    curve.phi,
                    params.a0,
                    params.b,
                    params.c,
                    regime_name(r)
                ));
            }
        }
        rows
    };
    let mut all = rows("frictional", &fric, fr);
    all.extend(rows("frictionless", &fless, fl));
    write_csv(
        &csv,
        "panel,phi,a0,b,c,sigma,gamma_dot,regime",
        all.into_iter(),
    )?;
    let panels = [
        flow_curve_panel(&format!("frictional, b = b_c(φ_c) = {:.4}", fr.b), &fric),
        flow_curve_panel("frictionless, b = 0", &fless),
    ];
    let (png, svg) = plot::write_figure(&stem, &panels, (760, 620)).map_err(|e| e.to_string())?;
    Ok(vec![csv, png, svg])
}

/// Phase-diagram rows on a grid plus the special packing fractions (so the kink is exact).
fn phase_rows(
    params: &ModelParams,
    lo: f64,
    hi: f64,
    n: usize,
    special: &[f64],
) -> Vec<model::PhaseDiagramRow> {
    let mut phis: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    phis.extend(special.iter().filter(|p| **p > lo && **p < hi));
    phis.sort_by(|a, b| a.total_cmp(b));
    phis.dedup();
    model::phase_diagram(params, &phis)
}

fn region(
    rows: &[model::PhaseDiagramRow],
    lower: fn(&model::PhaseDiagramRow) -> Option<f64>,
    upper: fn(&model::PhaseDiagramRow) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let have: Vec<_> = rows
        .iter()
        .filter(|r| lower(r).is_some() && upper(r).is_some())
        .collect();
    let mut poly: Vec<(f64, f64)> = have
        .iter()
        .map(|r| (r.phi, lower(r).unwrap_or(0.0)))
        .collect();
    poly.extend(have.iter().rev().map(|r| (r.phi, upper(r).unwrap_or(0.0))));
    poly
}

fn boundary(
    rows: &[model::PhaseDiagramRow],
    f: fn(&model::PhaseDiagramRow) -> Option<f64>,
) -> Vec<(f64, f64)> {
    rows.iter()
        .map(|r| (r.phi, f(r).unwrap_or(f64::NAN)))
        .collect()
}

fn phase_panel(
    title: &str,
    rows: &[model::PhaseDiagramRow],
    marks: &[(String, f64, RGBColor)],
    y_max: f64,
) -> Chart {
    let red = RGBColor(0xd6, 0x27, 0x28);
    let blue = RGBColor(0x1f, 0x4e, 0xd8);
    let mut chart = Chart::new(title, "packing fraction φ", "shear stress σ");
    chart.y_range = Some((0.0, y_max));
    chart.x_range = Some((rows[0].phi, rows[rows.len() - 1].phi));
    let has_meta = rows
        .iter()
        .any(|r| r.metastable_lower != r.jammed_lower || r.metastable_upper != r.jammed_upper);
    if has_meta {
        chart.push(Series::new(
            "metastable",
            region(rows, |r| r.metastable_lower, |r| r.metastable_upper),
            Style::Fill,
            blue,
        ));
    }
    chart.push(Series::new(
        "jammed",
        region(rows, |r| r.jammed_lower, |r| r.jammed_upper),
        Style::Fill,
        red,
    ));
    if has_meta {
        chart.push(Series::line("", boundary(rows, |r| r.metastable_lower), blue).with_width(1));
        chart.push(Series::line("", boundary(rows, |r| r.metastable_upper), blue).with_width(1));
    }
    chart.push(Series::line("", boundary(rows, |r| r.jammed_lower), red).with_width(3));
    chart.push(Series::line("", boundary(rows, |r| r.jammed_upper), red).with_width(3));
    for (name, phi, color) in marks {
        chart.push(
            Series::new(
                name.clone(),
                vec![(*phi, 0.0), (*phi, y_max)],
                Style::Dashed,
                *color,
            )
            .with_width(1),
        );
    }
    chart
}

/// Paper Fig. 5: the model phase diagram (jammed, metastable, flow), frictional panel and the
/// frictionless b = 0 panel (the paper's inset).
pub fn write_phase_diagram(a: &FigureArgs) -> Result<Vec<PathBuf>, String> {
    let (fr, fl) = figure_params(a)?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("--out {}: {e}", a.out.display()))?;
    let (pc, ps, pe) = (fr.phi_c(), fr.phi_sigma(), fr.phi_eta);
    let span = pe - pc;
    let rows_fr = phase_rows(&fr, pc - 0.4 * span, pe + 0.5 * span, 801, &[pc, ps, pe]);
    let rows_fl = phase_rows(
        &fl,
        fl.phi_eta - 0.02,
        fl.phi_eta + 0.03,
        401,
        &[fl.phi_eta],
    );
    let stem = a.out.join("fig5_model_phase_diagram");
    let csv = stem.with_extension("csv");
    let line = |panel: &str, r: &model::PhaseDiagramRow| {
        format!(
            "{panel},{:.10},{},{},{},{}",
            r.phi,
            opt(r.jammed_lower),
            opt(r.jammed_upper),
            opt(r.metastable_lower),
            opt(r.metastable_upper)
        )
    };
    let rows = rows_fr
        .iter()
        .map(|r| line("frictional", r))
        .chain(rows_fl.iter().map(|r| line("frictionless", r)));
    write_csv(
        &csv,
        "panel,phi,jammed_lower,jammed_upper,metastable_lower,metastable_upper",
        rows,
    )?;
    let top = |rows: &[model::PhaseDiagramRow]| {
        rows.iter()
            .filter_map(|r| r.metastable_upper)
            .fold(0.0f64, f64::max)
            * 1.15
    };
    let green = RGBColor(0x2c, 0xa0, 0x2c);
    let marks_fr = [
        (format!("φ_c = {pc:.5}"), pc, RGBColor(0xd6, 0x27, 0x28)),
        (format!("φ_σ = {ps:.5}"), ps, RGBColor(0x1f, 0x4e, 0xd8)),
        (format!("φ_η = {pe:.5}"), pe, green),
    ];
    let marks_fl = [(
        format!("φ_c = φ_σ = φ_η = {:.4}", fl.phi_eta),
        fl.phi_eta,
        green,
    )];
    let panels = [
        phase_panel(
            &format!("frictional, b = b_c(φ_c) = {:.4}", fr.b),
            &rows_fr,
            &marks_fr,
            top(&rows_fr),
        ),
        phase_panel(
            "frictionless, b = 0 (paper's inset)",
            &rows_fl,
            &marks_fl,
            top(&rows_fl),
        ),
    ];
    let (png, svg) = plot::write_figure(&stem, &panels, (760, 620)).map_err(|e| e.to_string())?;
    Ok(vec![csv, png, svg])
}
