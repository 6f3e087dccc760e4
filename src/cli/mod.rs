//! The `fricjam` command line. Each subcommand lives in its own file; errors print one line
//! naming the argument and its allowed range, and exit with code 2 (1 for a sweep whose points failed).

use clap::{Parser, Subcommand};

pub mod analyze_cmd;
pub mod bench_cmd;
pub mod collide_cmd;
pub mod model_cmd;
pub mod plot_cmd;
pub mod run_cmd;
pub mod scene_cmd;
pub mod shear_cmd;
pub mod stress_cmd;
pub mod validate_cmd;

#[derive(Parser, Debug)]
#[command(name = "fricjam", version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("FRICJAM_GIT_REVISION"), ")"), about = "DEM engine and validation harness for sheared frictional disks")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Two-disk collision: contact time, restitution and outgoing state.
    Collide(collide_cmd::CollideArgs),
    /// One strain-controlled measurement at a single rate.
    Shear(shear_cmd::ShearArgs),
    /// Stress-controlled shear between rough walls: a resumable (phi, sigma, sample) sweep.
    Stress(stress_cmd::StressArgs),
    /// Run a protocol from a TOML configuration or an embedded preset.
    Run(run_cmd::RunArgs),
    /// List or print the embedded presets.
    #[command(subcommand)]
    Preset(run_cmd::PresetCommand),
    /// Figures of run files: flow curves and hysteresis loops (PNG and SVG).
    Plot(plot_cmd::PlotArgs),
    /// The phenomenological model, eq. (1).
    Model(model_cmd::ModelArgs),
    /// Extract phi_c, phi_sigma, phi_eta and fit the model to run files.
    Analyze(analyze_cmd::AnalyzeArgs),
    /// Scenes for the LAMMPS cross-checks (reference/SCENES.md).
    #[command(subcommand)]
    Scene(scene_cmd::SceneCommand),
    /// Compare the engine with the LAMMPS fixtures (exit 1 if a check fails).
    Validate(validate_cmd::ValidateArgs),
    /// Engine throughput, the race against LAMMPS, scaling with N, speed against error.
    Bench(bench_cmd::BenchArgs),
}

pub fn main() -> i32 {
    let cli = Cli::parse();
    // run the command on a rayon worker: the engine's parallel passes (rayon::broadcast) are
    // then started from inside the pool, without a hand-off to another thread three times a step
    rayon::scope(|_| dispatch(cli.command))
}

fn dispatch(command: Command) -> i32 {
    let result = match command {
        Command::Collide(a) => collide_cmd::run(a),
        Command::Shear(a) => shear_cmd::run(a),
        Command::Stress(a) => stress_cmd::run(a),
        Command::Run(a) => run_cmd::run(a),
        Command::Preset(c) => run_cmd::preset(c),
        Command::Plot(a) => plot_cmd::run(a),
        Command::Model(a) => model_cmd::run(a).map_err(crate::Error::Other),
        Command::Analyze(a) => analyze_cmd::run(a).map_err(crate::Error::Other),
        Command::Scene(c) => scene_cmd::run(c),
        Command::Validate(a) => return validate_cmd::main(a),
        Command::Bench(a) => bench_cmd::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            // 1: the input was fine, but points of a sweep failed (their files say why)
            if matches!(e, crate::Error::PointsFailed { .. }) { 1 } else { 2 }
        }
    }
}

/// Print a serialisable value as pretty JSON on stdout.
pub fn print_json<T: serde::Serialize>(v: &T) -> crate::Result<()> {
    println!(
        "{}",
        serde_json::to_string_pretty(v).map_err(|e| crate::Error::Other(e.to_string()))?
    );
    Ok(())
}
