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
    /// More diagnostics on stderr: -v debug (and `serve` prints autopilot
    /// events), -vv trace. RUST_LOG, when set, overrides -v and -q.
    #[arg(long, short, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Only warnings and errors on stderr.
    #[arg(long, short, global = true, conflicts_with = "verbose")]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// Send `tracing` diagnostics to stderr: RUST_LOG if set, else this
/// crate's messages at the level `-v` / `-q` ask for (other crates' only
/// from warnings up). Results and tables stay on stdout.
fn init_logging(verbose: u8, quiet: bool) {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let level = match (quiet, verbose) {
        (true, _) => "warn",
        (false, 0) => "info",
        (false, 1) => "debug",
        (false, _) => "trace",
    };
    let filter = match std::env::var("RUST_LOG") {
        Ok(s) if !s.trim().is_empty() => EnvFilter::new(s),
        _ => EnvFilter::new(format!("warn,coreg={level}")),
    };
    // A second initialisation (there is none) would only keep the first.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .without_time()
        .with_target(false)
        .try_init();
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
    init_logging(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Fly(args) => fly::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Trajgen(args) => trajgen::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Serve(args) => serve::run(args, cli.verbose > 0),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The command's result, not a diagnostic: printed whatever the
            // log filter says.
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
