//! The `fricjam` command line. Each subcommand lives in its own file; errors print one line
//! naming the argument and its allowed range, and exit with code 2.

use clap::{Parser, Subcommand};

pub mod bench_cmd;
pub mod collide_cmd;
pub mod shear_cmd;

#[derive(Parser, Debug)]
#[command(name = "fricjam", version, about = "DEM engine and validation harness for sheared frictional disks")]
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
    /// Engine throughput, the race against LAMMPS, scaling with N, speed against error.
    Bench(bench_cmd::BenchArgs),
}

pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Collide(a) => collide_cmd::run(a),
        Command::Shear(a) => shear_cmd::run(a),
        Command::Bench(a) => bench_cmd::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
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
