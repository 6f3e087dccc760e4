//! The `fricjam` command line. This branch wires only `model` and `analyze`; the top-level
//! parser is merged with the engine's commands. Bad input returns exit code 2 with one line
//! naming the argument, field or file.

pub mod analyze_cmd;
pub mod model_cmd;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "fricjam",
    about = "2D DEM of sheared frictional disks (Grob, Heussinger, Zippelius 2014)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The phenomenological model, eq. (1)
    Model(model_cmd::ModelArgs),
    /// Extract phi_c, phi_sigma, phi_eta and fit the model to run files
    Analyze(analyze_cmd::AnalyzeArgs),
}

/// Parse the command line, run, and return the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return e.exit_code();
        }
    };
    let result = match cli.command {
        Command::Model(a) => model_cmd::run(a),
        Command::Analyze(a) => analyze_cmd::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("error: {msg}");
            2
        }
    }
}
