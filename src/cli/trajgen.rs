//! `coreg trajgen MISSION --time T | --min-time [--pseudo] [--dt 0.01]`:
//! generate the thesis Chapter 5 LSPB trajectory and print its metrics.

use anyhow::{bail, Result};
use clap::Args;
use coreg::experiments::chapter5::{format_metrics, trajgen, TrajTime, TrajgenOptions};
use coreg::guidance::mission::Mission;
use coreg::model::Params;
use std::path::PathBuf;

#[derive(Args)]
pub struct TrajgenArgs {
    /// Mission file (`missions/*.toml`).
    pub mission: PathBuf,
    /// Mission time, s (refused below the minimum feasible time, which the error gives).
    #[arg(
        long,
        conflicts_with = "min_time",
        required_unless_present = "min_time"
    )]
    pub time: Option<f64>,
    /// Use the minimum feasible mission time.
    #[arg(long)]
    pub min_time: bool,
    /// Pass through the waypoints with pseudo waypoints (thesis Algorithm 3).
    #[arg(long)]
    pub pseudo: bool,
    /// Sampling step, s.
    #[arg(long, default_value_t = 0.01)]
    pub dt: f64,
    /// Where the sampled trajectory goes (CSV).
    #[arg(long, default_value = "out/trajectory.csv")]
    pub csv: PathBuf,
    #[arg(long, default_value = "params/hummingbird.toml")]
    pub params: PathBuf,
}

pub fn run(args: TrajgenArgs) -> Result<()> {
    let params = Params::load(&args.params)?;
    let mission = Mission::load(&args.mission)?;
    let time = match args.time {
        Some(t) if !(t.is_finite() && t > 0.0) => {
            bail!("--time {t}: must be a positive number of seconds")
        }
        Some(t) => TrajTime::Time(t),
        None => TrajTime::Minimum,
    };
    if !(args.dt.is_finite() && args.dt > 0.0 && args.dt <= 1.0) {
        bail!("--dt {}: must lie in (0, 1] s", args.dt);
    }
    let opts = TrajgenOptions {
        time,
        pseudo: args.pseudo,
        dt: args.dt,
    };
    let out = trajgen(&mission, &params.vehicle, &opts, Some(&args.csv))?;
    println!(
        "{}: LSPB trajectory, {} pseudo waypoints, duration {:.3} s",
        mission.name,
        if args.pseudo { "with" } else { "without" },
        out.trajectory.duration()
    );
    print!("{}", format_metrics(&out.metrics));
    println!(
        "wrote {} ({} samples)",
        args.csv.display(),
        out.samples.len()
    );
    Ok(())
}
