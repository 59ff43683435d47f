//! `coreg experiment NAME`: reproduce a thesis table or figure.

use anyhow::Result;
use clap::Args;
use coreg::control::gains::GainSourceKind;
use coreg::experiments::pareto::ParetoConfig;
use coreg::experiments::{self, runner::Context};
use coreg::model::rotors::SaturationMode;
use coreg::model::Params;
use std::path::PathBuf;

#[derive(Args)]
pub struct ExperimentArgs {
    /// Experiment name (e.g. table-3.3, table-4.2, table-5.1, tracking; an
    /// unknown name lists them all), or `all`.
    pub name: String,
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Parameter file.
    #[arg(long, default_value = "params/hummingbird.toml")]
    pub params: PathBuf,
    /// Folder of mission files.
    #[arg(long, default_value = "missions")]
    pub missions: PathBuf,
    /// Input saturation mode of every flight.
    #[arg(long, value_parser = super::values::saturation(), default_value = "rotor")]
    pub saturation: SaturationMode,
    /// Gain source of the co-regulated flights.
    #[arg(long, value_parser = super::values::gain_source(), default_value = "schedule")]
    pub gain_source: GainSourceKind,
    /// Skip the PNG figures.
    #[arg(long)]
    pub no_figures: bool,
    /// `pareto` only (also under `all`): fly each point of a random
    /// scenario (turbulence, sensor noise) with seeds 1..=N instead of the
    /// study's 5, to narrow its intervals; N from 1 to 1000.
    #[arg(long, value_name = "N", value_parser = super::values::seed_count())]
    pub seeds: Option<u64>,
    /// Telemetry: `--rrd FILE` records every flight of the comparison into
    /// one recording, each under `flights/<mission>_<controller>`, so that
    /// their paths overlay in one 3D view (no telemetry unless a sink is given).
    #[cfg(feature = "telemetry")]
    #[command(flatten)]
    pub telemetry: Box<coreg::telemetry::TelemetryArgs>,
}

pub fn run(args: ExperimentArgs) -> Result<()> {
    let names: Vec<&str> = if args.name == "all" {
        experiments::EXPERIMENTS.to_vec()
    } else {
        vec![args.name.as_str()]
    };
    if let Some(n) = args.seeds {
        if !names.contains(&"pareto") {
            anyhow::bail!(
                "--seeds {n}: only `coreg experiment pareto` (or `all`) takes a number of seeds, not {}",
                args.name
            );
        }
    }
    let params = Params::load(&args.params)?;
    let mut ctx = Context::new(params, &args.missions, &args.out);
    ctx.saturation = args.saturation;
    ctx.figures = !args.no_figures;
    ctx.gains = args.gain_source;
    ctx.progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    #[cfg(feature = "telemetry")]
    let logger = coreg::telemetry::start_for_experiment(
        &args.telemetry,
        &format!("experiment {}", args.name),
    )?
    .map(std::sync::Arc::new);
    #[cfg(feature = "telemetry")]
    if let Some(l) = &logger {
        ctx.observers = Some(experiments::runner::ObserverHook(l.clone()));
    }
    for name in &names {
        #[cfg(feature = "telemetry")]
        if let Some(l) = &logger {
            // Several experiments in one recording: tell their flights apart.
            l.set_tag((names.len() > 1).then_some(*name));
        }
        let started = std::time::Instant::now();
        let report = match args.seeds {
            Some(n) if *name == "pareto" => {
                experiments::pareto::run(&ctx, &ParetoConfig::default().with_seeds(n))?
            }
            _ => experiments::run(name, &ctx)?,
        };
        print!("{}", report.text);
        for f in &report.files {
            println!("wrote {}", f.display());
        }
        println!("{name}: {:.2} s wall\n", started.elapsed().as_secs_f64());
    }
    #[cfg(feature = "telemetry")]
    if let Some(l) = logger {
        drop(ctx);
        let l = std::sync::Arc::into_inner(l)
            .ok_or_else(|| anyhow::anyhow!("telemetry: the recording is still in use"))?;
        let n = l.prefixes().len();
        let stats = l.finish()?;
        println!(
            "telemetry: {n} flights recorded ({} messages, {} dropped)",
            stats.sent, stats.dropped
        );
    }
    Ok(())
}
