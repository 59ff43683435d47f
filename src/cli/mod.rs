//! Command-line interface (clap). Each subcommand parses its flags, loads
//! files, and hands over to the library.

mod experiment;
mod fly;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "coreg", version, about = "Co-regulated quadrotor SITL autopilot and thesis reproductions")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly one mission headless, faster than real time, and report the metrics.
    Fly(fly::FlyArgs),
    /// Reproduce a thesis table or figure (writes JSON, CSV, PNG under --out).
    Experiment(experiment::ExperimentArgs),
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Fly(args) => fly::run(args),
        Command::Experiment(args) => experiment::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
