//! `fricjam run CONFIG|PRESET [--out DIR]`, `fricjam run --resume DIR`, and `fricjam preset`.

use crate::config::{Branch, RunConfig, RunKind, PRESETS};
use crate::protocol::strain::{self, Progress, RatePoint};
use crate::{Error, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// A TOML configuration file or the name of a preset (`fricjam preset list`).
    #[arg(required_unless_present = "resume")]
    pub config: Option<String>,
    /// Output directory (default: runs/PRESET, or runs/STEM for a configuration file STEM.toml).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in DIR from its checkpoints (uses DIR/config.toml).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "out"])]
    pub resume: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum PresetCommand {
    /// List the embedded presets.
    List,
    /// Print a preset's TOML (copy it to a file and edit it).
    Show { name: String },
}

pub fn preset(cmd: PresetCommand) -> Result<()> {
    match cmd {
        PresetCommand::List => {
            for (name, text) in PRESETS {
                let first = text.lines().next().unwrap_or("").trim_start_matches('#').trim();
                println!("{name:<18} {first}");
            }
            Ok(())
        }
        PresetCommand::Show { name } => match PRESETS.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => {
                print!("{text}");
                Ok(())
            }
            None => Err(Error::invalid(
                "NAME",
                name,
                format!("must be one of: {}", PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")),
            )),
        },
    }
}

/// A bar on a terminal, plain lines otherwise.
struct Reporter {
    bar: Option<ProgressBar>,
}

impl Reporter {
    fn new(total: u64) -> Self {
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} [{elapsed_precise} < {eta_precise}]")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            Reporter { bar: Some(bar) }
        } else {
            Reporter { bar: None }
        }
    }
}

impl Progress for Reporter {
    fn advance(&self, steps: u64) {
        if let Some(b) = &self.bar {
            b.inc(steps);
        }
    }
    fn rate_started(&self, phi: f64, branch: Branch, rate: f64) {
        match &self.bar {
            Some(b) => b.set_message(format!("phi {phi} rate {rate:.3e} ({})", branch.name())),
            None => eprintln!("phi {phi} rate {rate:.3e} ({}) ...", branch.name()),
        }
    }
    fn rate_finished(&self, phi: f64, p: &RatePoint, wall_s: f64) {
        let line = format!(
            "phi {phi} rate {:.3e} ({}) sigma {:.4e} +- {:.1e} p {:.4e} z {:.3} ({:.1} s)",
            p.gamma_dot, p.branch, p.sigma, p.sigma_sem, p.pressure, p.z, wall_s
        );
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

pub fn run(a: RunArgs) -> Result<()> {
    let (cfg, dir, resume) = match (&a.resume, &a.config) {
        (Some(dir), _) => {
            let path = dir.join("config.toml");
            if !path.exists() {
                return Err(Error::invalid("--resume", dir.display(), "must be a run directory holding config.toml"));
            }
            (RunConfig::load(&path.display().to_string())?, dir.clone(), true)
        }
        (None, Some(name)) => {
            let cfg = RunConfig::load(name)?;
            let stem = std::path::Path::new(name).file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| name.clone());
            let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(stem));
            (cfg, dir, false)
        }
        (None, None) => unreachable!("clap requires CONFIG or --resume"),
    };
    match cfg.kind {
        RunKind::Strain => {
            let s = cfg.strain.as_ref().expect("validated");
            let total = strain::total_steps(s, cfg.integration.dt) * cfg.system.phi.len() as u64;
            let reporter = Reporter::new(total);
            eprintln!("fricjam run: {} packing fraction(s), N = {}, output in {}", cfg.system.phi.len(), cfg.system.n, dir.display());
            strain::run_all(&cfg, &dir, resume, &reporter)?;
            if let Some(b) = &reporter.bar {
                b.finish_and_clear();
            }
            println!("{}", std::fs::read_to_string(dir.join("summary.csv")).unwrap_or_default());
            println!("results: {}", dir.display());
            Ok(())
        }
        RunKind::Stress => {
            // finished points are skipped, so a rerun (or --resume) continues the sweep
            let stress_cfg = super::stress_cmd::from_run_config(&cfg)?;
            eprintln!("fricjam run: stress-controlled, N = {}, output in {}", cfg.system.n, dir.display());
            super::stress_cmd::execute(&stress_cfg, &dir, crate::protocol::stress::PointSelection::All, false, false)?;
            println!("results: {}", dir.display());
            Ok(())
        }
    }
}
