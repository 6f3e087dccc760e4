//! `fricjam stress CONFIG --out DIR`: a stress-controlled sweep from a TOML file holding the
//! system, the seed and a `[stress]` section (see presets/stress/*.toml, also available by
//! name with `--preset`), then its figures in DIR/figures. Resumable: rerun the same command
//! and finished points are skipped; `--point K` or `--points K/M` run one point or a shard.

use crate::contact::ContactLaw;
use crate::plot_stress::{self, FlowCurve, TimeSeries};
use crate::protocol::shear::DEFAULT_DT;
use crate::protocol::stress::{self, PointSelection, StressProtocol};
use crate::{Error, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Built-in presets (the files in presets/stress/).
pub const PRESETS: [(&str, &str); 3] = [
    ("paper-fig3", include_str!("../../presets/stress/paper-fig3.toml")),
    ("paper-fig4", include_str!("../../presets/stress/paper-fig4.toml")),
    ("quick-stress", include_str!("../../presets/stress/quick-stress.toml")),
];

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SystemSection {
    /// Number of disks (a multiple of 4), walls included.
    pub n: usize,
    /// Packing fractions (all N disks over L x L).
    pub phi: Vec<f64>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PlotSection {
    /// Strain-controlled (gamma_dot, sigma) points drawn with the flow curve.
    pub reference: Vec<[f64; 2]>,
}

fn default_seed() -> u64 {
    1
}
fn default_dt() -> f64 {
    DEFAULT_DT
}

/// A config file for `fricjam stress`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StressConfig {
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default = "default_dt")]
    pub dt: f64,
    pub system: SystemSection,
    #[serde(default)]
    pub contact: ContactLaw,
    pub stress: StressProtocol,
    #[serde(default)]
    pub plot: PlotSection,
}

impl StressConfig {
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| Error::data(origin, format!("not a valid stress config: {e}")))
    }
    /// The resolved configuration (defaults filled in), as written into every output.
    pub fn resolved_toml(&self) -> String {
        toml::to_string(self).expect("config serialises")
    }
}

#[derive(Args, Debug)]
pub struct StressArgs {
    /// TOML config (system, seed, [stress]); or use --preset.
    pub config: Option<PathBuf>,
    /// A built-in preset: paper-fig3, paper-fig4, quick-stress.
    #[arg(long)]
    pub preset: Option<String>,
    /// Output folder (points/, summary.*, figures/).
    #[arg(long)]
    pub out: PathBuf,
    /// Run only point K (0-based, phi-major, then sample, then sigma).
    #[arg(long, conflicts_with = "points")]
    pub point: Option<usize>,
    /// Run shard K of M (contiguous blocks), e.g. 0/4.
    #[arg(long)]
    pub points: Option<String>,
    /// Only rewrite the summary and figures from the finished points.
    #[arg(long)]
    pub summary_only: bool,
    /// Skip the figures.
    #[arg(long)]
    pub no_plots: bool,
    /// Print the point list and exit.
    #[arg(long)]
    pub list: bool,
}

fn selection(a: &StressArgs) -> Result<PointSelection> {
    if let Some(k) = a.point {
        return Ok(PointSelection::One(k));
    }
    match &a.points {
        None => Ok(PointSelection::All),
        Some(s) => {
            let bad = || Error::invalid("points", s, "must be K/M with integers 0 <= K < M");
            let (k, m) = s.split_once('/').ok_or_else(bad)?;
            Ok(PointSelection::Shard {
                k: k.trim().parse().map_err(|_| bad())?,
                m: m.trim().parse().map_err(|_| bad())?,
            })
        }
    }
}

pub fn load(a: &StressArgs) -> Result<StressConfig> {
    match (&a.config, &a.preset) {
        (Some(p), None) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::data(p.display(), format!("cannot read: {e}")))?;
            StressConfig::parse(&text, &p.display().to_string())
        }
        (None, Some(name)) => {
            let (_, text) = PRESETS.iter().find(|(n, _)| n == name).ok_or_else(|| {
                Error::invalid("preset", name, format!("must be one of {}", PRESETS.map(|p| p.0).join(", ")))
            })?;
            StressConfig::parse(text, name)
        }
        _ => Err(Error::invalid("config", "", "give either a CONFIG file or --preset NAME")),
    }
}

pub fn run(a: StressArgs) -> Result<()> {
    let cfg = load(&a)?;
    let p = &cfg.stress;
    p.validate_for(cfg.system.n, &cfg.system.phi)?;
    for w in p.warnings() {
        eprintln!("warning: {w}");
    }
    let toml_text = cfg.resolved_toml();
    if a.list {
        for s in stress::points(&cfg.system.phi, p, cfg.seed) {
            println!("{:4}  {}", s.index, s.file_name());
        }
        return Ok(());
    }
    std::fs::create_dir_all(&a.out).map_err(|e| Error::data(a.out.display(), format!("cannot create: {e}")))?;
    let (records, grid) = if a.summary_only {
        stress::write_summary(cfg.system.n, &cfg.system.phi, &cfg.contact, cfg.dt, cfg.seed, p, &a.out, &toml_text)?
    } else {
        let r = stress::run_sweep(
            cfg.system.n,
            &cfg.system.phi,
            &cfg.contact,
            cfg.dt,
            cfg.seed,
            p,
            &a.out,
            &toml_text,
            selection(&a)?,
        )?;
        eprintln!(
            "{} points: {} computed, {} already finished; {} in the output",
            r.total_points,
            r.computed.len(),
            r.skipped.len(),
            r.records.len()
        );
        (r.records, r.grid)
    };
    println!("phi,sigma,samples_done,jammed,tau_jam_mean,gamma_dot_flow_mean");
    for c in &grid {
        println!(
            "{},{:e},{},{},{:.1},{:.3e}",
            c.phi, c.sigma, c.samples_done, c.jammed, c.tau_jam_mean, c.gamma_dot_flow_mean
        );
    }
    if !a.no_plots && !records.is_empty() {
        figures(&cfg, &a.out, &records, &grid)?;
    }
    Ok(())
}

/// Fig. 3 per phi (sample 0, all sigma), Fig. 4 (if the grid allows), Fig. 6.
pub fn figures(cfg: &StressConfig, out: &Path, records: &[stress::PointRecord], grid: &[stress::GridCell]) -> Result<()> {
    let p = &cfg.stress;
    let dir = out.join("figures");
    let specs = stress::points(&cfg.system.phi, p, cfg.seed);
    for &phi in &cfg.system.phi {
        let mut series = Vec::new();
        for s in specs.iter().filter(|s| s.phi == phi && s.sample == 0) {
            let path = stress::points_dir(out).join(s.file_name());
            if records.iter().any(|r| r.index == s.index) {
                let (t, g) = stress::read_time_series(&path, s)?;
                series.push(TimeSeries {
                    label: format!("sigma = {:.2e}", s.sigma),
                    t,
                    gamma_dot: g,
                });
            }
        }
        if !series.is_empty() {
            let stem = dir.join(format!("fig3_timeseries_phi_{phi:.4}"));
            plot_stress::time_series(
                &stem,
                &format!("gamma_dot(t), phi = {phi}, N = {}", cfg.system.n),
                &series,
                p.jam_threshold,
                p.t_run,
            )?;
            eprintln!("wrote {}.png/.svg", stem.display());
        }
    }
    if cfg.system.phi.len() >= 2 && p.sigma.len() >= 2 {
        let mut phis = cfg.system.phi.clone();
        let mut sig = p.sigma.clone();
        phis.sort_by(f64::total_cmp);
        sig.sort_by(f64::total_cmp);
        let tau: Vec<f64> = phis
            .iter()
            .flat_map(|&ph| {
                sig.iter()
                    .map(move |&s| grid.iter().find(|c| c.phi == ph && c.sigma == s).map(|c| c.tau_jam_mean).unwrap_or(f64::NAN))
            })
            .collect();
        if sig.iter().all(|&s| s > 0.0) {
            let stem = dir.join("fig4_tau_jam");
            plot_stress::tau_map(&stem, &phis, &sig, &tau, p.t_run)?;
            eprintln!("wrote {}.png/.svg", stem.display());
        }
    }
    let curves: Vec<FlowCurve> = cfg
        .system
        .phi
        .iter()
        .map(|&phi| FlowCurve {
            label: format!("phi = {phi}"),
            points: records
                .iter()
                .filter(|r| r.phi == phi)
                .map(|r| (r.sigma, r.gamma_dot_flow, r.gamma_dot_flow_sem))
                .collect(),
        })
        .collect();
    let reference: Vec<(f64, f64)> = cfg.plot.reference.iter().map(|r| (r[0], r[1])).collect();
    let stem = dir.join("fig6_flow_curve");
    plot_stress::flow_curve(
        &stem,
        &curves,
        if reference.is_empty() { None } else { Some(("strain-controlled", &reference)) },
    )?;
    eprintln!("wrote {}.png/.svg", stem.display());
    Ok(())
}
