//! `fricjam stress CONFIG --out DIR`: a stress-controlled sweep from a TOML file holding the
//! system, the seed and a `[stress]` section (see the stress presets in presets/, also available by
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

/// The stress-controlled presets among the embedded ones (crate::config::PRESETS).
pub const PRESET_NAMES: [&str; 3] = ["paper-fig3", "paper-fig4", "quick-stress"];

/// The stress config as a `fricjam run` configuration (what DIR/config.toml holds).
pub fn to_run_config(cfg: &StressConfig) -> crate::config::RunConfig {
    crate::config::RunConfig {
        version: crate::config::CONFIG_VERSION,
        kind: crate::config::RunKind::Stress,
        seed: cfg.seed,
        system: crate::config::SystemConfig { n: cfg.system.n, phi: cfg.system.phi.clone() },
        contact: cfg.contact,
        integration: crate::config::IntegrationConfig { dt: cfg.dt, ..Default::default() },
        strain: None,
        stress: Some(cfg.stress.clone()),
        output: Default::default(),
    }
}

/// A `fricjam run` configuration of kind "stress" as a stress config.
pub fn from_run_config(cfg: &crate::config::RunConfig) -> Result<StressConfig> {
    let stress = cfg
        .stress
        .clone()
        .ok_or_else(|| Error::invalid("stress", "missing", "kind = \"stress\" needs a [stress] section"))?;
    Ok(StressConfig {
        seed: cfg.seed,
        dt: cfg.integration.dt,
        system: SystemSection { n: cfg.system.n, phi: cfg.system.phi.clone() },
        contact: cfg.contact,
        stress,
        plot: PlotSection::default(),
    })
}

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
    /// The sweep this configuration describes.
    pub fn sweep(&self) -> stress::Sweep<'_> {
        stress::Sweep { n: self.system.n, phis: &self.system.phi, law: &self.contact, dt: self.dt, seed: self.seed, protocol: &self.stress }
    }
    /// The resolved configuration (defaults filled in), as written into every output.
    pub fn resolved_toml(&self) -> String {
        toml::to_string(self).expect("config serialises")
    }
}

#[derive(Args, Debug)]
pub struct StressArgs {
    /// TOML config (system, seed, [stress]), or a `fricjam run` configuration of kind "stress"
    /// (such as a run directory's config.toml); or use --preset.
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
    /// Print the point list, with what OUT holds for each (finished, failed, to-run,
    /// other-configuration), and exit.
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
            let text = std::fs::read_to_string(p).map_err(|e| {
                let name = p.to_string_lossy();
                // a preset's name where a file was meant: `run` takes both, `stress` asks for --preset
                let hint = if PRESET_NAMES.contains(&name.as_ref()) { format!(" (for the preset, `--preset {name}`)") } else { String::new() };
                Error::data(p.display(), format!("cannot read: {e}{hint}"))
            })?;
            let origin = p.display().to_string();
            // the `fricjam run` format (what every run directory's config.toml holds) is read too
            let run_format = text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("version") || t.contains_key("kind"));
            if !run_format {
                return StressConfig::parse(&text, &origin);
            }
            let cfg = crate::config::RunConfig::from_toml(&text, &origin)?;
            if cfg.kind != crate::config::RunKind::Stress {
                return Err(Error::data(origin, "is not a stress-controlled configuration (kind = \"stress\"): run it with `fricjam run`"));
            }
            from_run_config(&cfg)
        }
        (None, Some(name)) => {
            if !PRESET_NAMES.contains(&name.as_str()) {
                return Err(Error::invalid("preset", name, format!("must be one of {}", PRESET_NAMES.join(", "))));
            }
            from_run_config(&crate::config::RunConfig::load(name)?)
        }
        _ => Err(Error::invalid("config", "", "give either a CONFIG file or --preset NAME")),
    }
}

pub fn run(a: StressArgs) -> Result<()> {
    let cfg = load(&a)?;
    if a.list {
        // what OUT/points holds for each point, so shards can be followed from anywhere
        for (s, state) in cfg.sweep().point_states(&a.out)? {
            println!("{:4}  {}  {}", s.index, s.file_name(), state.word());
        }
        return Ok(());
    }
    execute(&cfg, &a.out, selection(&a)?, a.summary_only, a.no_plots)
}

/// Run (or continue) the sweep of `cfg` into `out`, print the grid summary, draw the figures.
pub fn execute(cfg: &StressConfig, out: &Path, selection: PointSelection, summary_only: bool, no_plots: bool) -> Result<()> {
    execute_with_model(cfg, out, selection, summary_only, no_plots, None)
}

/// [`execute`], drawing `model`'s phase diagram over Fig. 4 when given.
pub fn execute_with_model(
    cfg: &StressConfig,
    out: &Path,
    selection: PointSelection,
    summary_only: bool,
    no_plots: bool,
    model: Option<&crate::model::ModelParams>,
) -> Result<()> {
    let p = &cfg.stress;
    p.validate_for(cfg.system.n, &cfg.system.phi)?;
    for w in p.warnings() {
        eprintln!("warning: {w}");
    }
    let toml_text = cfg.resolved_toml();
    std::fs::create_dir_all(out).map_err(|e| Error::data(out.display(), format!("cannot create: {e}")))?;
    // the run directory names its configuration (for `fricjam run --resume` and `fricjam plot DIR`)
    // every shard of the sweep writes it, perhaps at once
    crate::io::write_atomically_by(&out.join("config.toml"), to_run_config(cfg).to_toml().as_bytes(), crate::io::Writers::Shards)?;
    let summary = if summary_only {
        stress::write_summary(&cfg.sweep(), out, &toml_text)?
    } else {
        let r = stress::run_sweep(&cfg.sweep(), out, &toml_text, selection)?;
        eprintln!(
            "{} points: {} computed, {} already done; {} finished and {} failed in the output",
            r.total_points,
            r.computed.len(),
            r.skipped.len(),
            r.summary.records.len(),
            r.summary.failed.len()
        );
        r.summary
    };
    let stress::Summary { records, failed, grid } = summary;
    println!("phi,sigma,samples_done,samples_failed,jammed,tau_jam_mean,gamma_dot_flow_mean");
    for c in &grid {
        println!(
            "{},{:e},{},{},{},{:.1},{:.3e}",
            c.phi, c.sigma, c.samples_done, c.samples_failed, c.jammed, c.tau_jam_mean, c.gamma_dot_flow_mean
        );
    }
    if !no_plots && !records.is_empty() {
        figures(cfg, out, &records, &grid, model)?;
    } else if !no_plots {
        eprintln!("note: no point in {} has finished yet, so no figures", out.display());
    }
    if failed.is_empty() {
        return Ok(());
    }
    for f in &failed {
        eprintln!("failed: point {} (phi {}, sigma {:e}, sample {}) at t = {:.2}: {}", f.index, f.phi, f.sigma, f.sample, f.t_end, f.message);
    }
    // the summary and figures are what --summary-only asks for; a shard answers for its own points
    let total = cfg.sweep().points().len();
    let mine = failed.iter().filter(|f| selection.contains(f.index, total)).count();
    if summary_only || mine == 0 {
        return Ok(());
    }
    Err(Error::PointsFailed { failed: mine, total, out: out.display().to_string() })
}

/// Fig. 3 per phi (sample 0, all sigma), Fig. 4 (if the grid allows), Fig. 6.
/// `model`: a fitted model whose phase diagram is drawn over Fig. 4.
pub fn figures(
    cfg: &StressConfig,
    out: &Path,
    records: &[stress::PointRecord],
    grid: &[stress::GridCell],
    model: Option<&crate::model::ModelParams>,
) -> Result<()> {
    let p = &cfg.stress;
    let dir = out.join("figures");
    let specs = cfg.sweep().points();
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
            let rows = model.map(|m| {
                let (a, b) = (phis[0], phis[phis.len() - 1]);
                let grid: Vec<f64> = (0..=200).map(|k| a + (b - a) * k as f64 / 200.0).collect();
                crate::model::phase_diagram::phase_diagram(m, &grid)
            });
            plot_stress::tau_map(&stem, &phis, &sig, &tau, p.t_run, rows.as_deref())?;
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
                // files of earlier versions did not record it: drawn as before
                .map(|r| (r.sigma, r.gamma_dot_flow, r.gamma_dot_flow_sem, r.gamma_dot_flow_steady.unwrap_or(true)))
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
