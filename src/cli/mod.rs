//! Command-line interface (clap). Each subcommand parses its flags, loads
//! files, and hands over to the library.

mod bench;
mod experiment;
mod fly;
mod serve;
mod trajgen;
mod tune;
mod values;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "coreg",
    version,
    about = "Co-regulated quadrotor SITL autopilot and thesis reproductions"
)]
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
    /// Generate a thesis Chapter 5 LSPB trajectory and print its Table 5.1 metrics.
    Trajgen(trajgen::TrajgenArgs),
    /// Search the co-regulation gains k_cp, k_c (writes nothing; prints the [cyber] lines).
    Tune(tune::TuneArgs),
    /// Speed figures of this machine, as JSON.
    Bench(bench::BenchArgs),
    /// Run the MAVLink SITL daemon (PX4 SITL ports; pymavlink / MAVSDK fly it).
    Serve(serve::ServeArgs),
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Fly(args) => fly::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Trajgen(args) => trajgen::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Serve(args) => serve::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
