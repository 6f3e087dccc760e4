//! `fricjam scene generate`: write a many-body scene (reference/SCENES.md format) from an
//! engine state, for the LAMMPS cross-checks of `fricjam validate`.

use crate::scene::{self, SceneRequest};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum SceneCommand {
    /// A relaxed random packing, pre-sheared by the engine, written as a scene.
    Generate(GenerateArgs),
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    #[arg(long)]
    pub name: String,
    #[arg(long, default_value_t = 64)]
    pub n: usize,
    #[arg(long, allow_negative_numbers = true)]
    pub phi: f64,
    /// Strain rate gamma_dot (0: no shear).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub rate: f64,
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub mu: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub dt: f64,
    /// Strain at the start of the scene (Lees-Edwards offset / ly).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub initial_strain: f64,
    /// Engine steps run before the state is written.
    #[arg(long, default_value_t = 0)]
    pub preshear_steps: u64,
    /// Steps of the scene itself (run by LAMMPS and by `fricjam validate`).
    #[arg(long)]
    pub steps: u64,
    #[arg(long)]
    pub output_every: u64,
    /// Output file (default fixtures/scenes/NAME.json).
    #[arg(long)]
    pub output: Option<PathBuf>,
}

pub fn run(c: SceneCommand) -> crate::Result<()> {
    match c {
        SceneCommand::Generate(a) => {
            let req = SceneRequest {
                name: a.name.clone(),
                n: a.n,
                phi: a.phi,
                rate: a.rate,
                mu: a.mu,
                seed: a.seed,
                dt: a.dt,
                initial_strain: a.initial_strain,
                preshear_steps: a.preshear_steps,
                steps: a.steps,
                output_every: a.output_every,
            };
            let s = scene::generate(&req)?;
            let out = a.output.unwrap_or_else(|| PathBuf::from(format!("fixtures/scenes/{}.json", a.name)));
            s.save(&out)?;
            println!("{}: {} disks, box {:.6} x {:.6}, initial strain {}, {} steps", out.display(), s.particles.id.len(), s.box_.lx, s.box_.ly, s.initial_strain, s.steps);
            Ok(())
        }
    }
}
