//! `fricjam plot RUN.h5 ... [--out DIR]`: figures of strain-controlled runs with plotters
//! (PNG and SVG): the flow curves sigma(gamma_dot) on log-log axes, one curve per packing
//! fraction (paper Fig. 1), and each run's hysteresis loop, both branches with error bars
//! (Fig. 1 inset). Given a stress-controlled run directory instead, it redraws that run's
//! figures (Figs. 3, 4, 6) from the finished points, with a fitted model's phase diagram over
//! Fig. 4 when `--model-a0 --model-c --model-phi-eta --model-phi-c` are given.

use crate::plot::{palette, write_figure, Chart, Legend, Series, Style};
use crate::protocol::strain::{read_flow_curves, RatePoint};
use crate::{Error, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Result files of `fricjam run` (phi_*.h5).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output folder for the figures (default: the first file's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Model fit (b = b_c(phi_c)) drawn over the tau_jam map of a stress-controlled run.
    #[arg(long, requires_all = ["model_c", "model_phi_eta", "model_phi_c"])]
    pub model_a0: Option<f64>,
    #[arg(long)]
    pub model_c: Option<f64>,
    #[arg(long)]
    pub model_phi_eta: Option<f64>,
    #[arg(long)]
    pub model_phi_c: Option<f64>,
}

/// A stress-controlled run directory: redraw its figures from the finished points.
fn plot_stress_run(a: &PlotArgs, dir: &std::path::Path, cfg: &crate::config::RunConfig) -> Result<()> {
    let stress_cfg = super::stress_cmd::from_run_config(cfg)?;
    let model = match (a.model_a0, a.model_c, a.model_phi_eta, a.model_phi_c) {
        (Some(a0), Some(c), Some(pe), Some(pc)) => {
            Some(crate::model::ModelParams::frictional(a0, c, pe, pc).map_err(|e| Error::Other(e.to_string()))?)
        }
        _ => None,
    };
    super::stress_cmd::execute_with_model(&stress_cfg, dir, crate::protocol::stress::PointSelection::All, true, false, model.as_ref())
}

fn points(pts: &[RatePoint]) -> (Vec<(f64, f64)>, Vec<f64>) {
    let ok: Vec<&RatePoint> = pts.iter().filter(|p| p.sigma > 0.0 && p.gamma_dot > 0.0).collect();
    (ok.iter().map(|p| (p.gamma_dot, p.sigma)).collect(), ok.iter().map(|p| p.sigma_sem).collect())
}

pub fn run(a: PlotArgs) -> Result<()> {
    if a.files.len() == 1 && a.files[0].is_dir() {
        let dir = a.files[0].clone();
        if !dir.join("config.toml").exists() {
            return Err(Error::invalid("FILES", dir.display(), "a directory must be a run directory holding config.toml"));
        }
        let cfg = crate::config::RunConfig::load(&dir.join("config.toml").display().to_string())?;
        if cfg.kind == crate::config::RunKind::Stress {
            return plot_stress_run(&a, &dir, &cfg);
        }
        let files: Vec<PathBuf> = cfg.system.phi.iter().map(|&phi| crate::protocol::strain::result_path(&dir, phi)).filter(|p| p.exists()).collect();
        if files.is_empty() {
            return Err(Error::data(dir.display(), format!("no packing fraction has finished yet (no phi_*.h5 of the {} in config.toml): nothing to plot; finish the run with `fricjam run --resume {}`", cfg.system.phi.len(), dir.display())));
        }
        return run(PlotArgs { files, out: a.out.clone().or(Some(dir)), ..a });
    }
    let out = a.out.clone().unwrap_or_else(|| a.files[0].parent().map(|p| p.to_path_buf()).unwrap_or_default());
    let mut runs = Vec::new();
    for f in &a.files {
        let file = hdf5::File::open(f).map_err(|e| Error::data(f.display(), format!("cannot open: {e}")))?;
        let phi = crate::io::read_attr_f64(&file, "phi", f)?;
        let curves = read_flow_curves(f)?;
        if curves.is_empty() {
            return Err(Error::data(f.display(), "no /flow_curve/down or /flow_curve/up: not a strain-controlled result file"));
        }
        runs.push((phi, curves));
    }
    runs.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
    let mut flow = Chart::new("flow curves (decreasing rates)", "shear rate", "shear stress").log_log();
    flow.legend = Legend::LowerRight;
    for (k, (phi, curves)) in runs.iter().enumerate() {
        if let Some((_, down)) = curves.iter().find(|(b, _)| b == "down") {
            let (pts, err) = points(down);
            flow.push(Series::new(format!("phi = {phi}"), pts, Style::LineMarkers, palette(k)).with_errors(err));
        }
    }
    let (png, _) = write_figure(&out.join("flow_curves"), &[flow], (800, 600)).map_err(|e| Error::data(e.path, e.message))?;
    println!("{}", png.display());
    for (phi, curves) in &runs {
        if curves.len() < 2 {
            continue;
        }
        let mut loop_chart = Chart::new(format!("hysteresis, phi = {phi}"), "shear rate", "shear stress").log_log();
        loop_chart.legend = Legend::LowerRight;
        for (k, (branch, pts)) in curves.iter().enumerate() {
            let (p, e) = points(pts);
            let name = if branch == "down" { "decreasing rate" } else { "increasing rate" };
            loop_chart.push(Series::new(name, p, Style::LineMarkers, palette(k)).with_errors(e));
        }
        let (png, _) = write_figure(&out.join(format!("hysteresis_phi_{}", format!("{phi:.5}").replace('.', "p"))), &[loop_chart], (800, 600))
            .map_err(|e| Error::data(e.path, e.message))?;
        println!("{}", png.display());
    }
    Ok(())
}
