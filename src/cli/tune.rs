//! `coreg tune`: search the co-regulation gains (see `coreg::experiments::tune`).

use anyhow::Result;
use clap::Args;
use coreg::control::gains::GainSourceKind;
use coreg::experiments::runner::Context;
use coreg::experiments::tune::{tune, TuneSettings};
use coreg::model::rotors::SaturationMode;
use coreg::model::Params;
use std::path::PathBuf;

#[derive(Args)]
pub struct TuneArgs {
    /// Rate reference the gains are tuned for, Hz.
    #[arg(long, default_value_t = 30.0)]
    pub rate_ref: f64,
    /// Weight of the computation (CR) term of the cost.
    #[arg(long, default_value_t = 1.0)]
    pub cr_weight: f64,
    /// Largest number of cost evaluations (two flights each).
    #[arg(long, default_value_t = 120)]
    pub max_evals: usize,
    #[arg(long, value_parser = super::values::saturation(), default_value = "rotor")]
    pub saturation: SaturationMode,
    #[arg(long, value_parser = super::values::gain_source(), default_value = "schedule")]
    pub gain_source: GainSourceKind,
    #[arg(long, default_value = "params/hummingbird.toml")]
    pub params: PathBuf,
    #[arg(long, default_value = "missions")]
    pub missions: PathBuf,
}

pub fn run(args: TuneArgs) -> Result<()> {
    let params = Params::load(&args.params)?;
    let mut ctx = Context::new(params, &args.missions, std::path::Path::new("out"));
    ctx.saturation = args.saturation;
    let s = TuneSettings {
        rate_ref: args.rate_ref,
        cr_weight: args.cr_weight,
        max_evaluations: args.max_evals.max(4),
        gains: args.gain_source,
    };
    let r = tune(&ctx, &s)?;
    println!("{}", serde_json::to_string_pretty(&r)?);
    println!(
        "\n# params [cyber] from: coreg tune --rate-ref {} --cr-weight {} --max-evals {} --saturation {:?} --gain-source {:?}",
        args.rate_ref, args.cr_weight, args.max_evals, args.saturation, args.gain_source
    );
    println!(
        "k_cp = [{p}, {p}, {p}, {a}, {a}, {a}, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nk_c = {c}",
        p = fmt(r.k_cp_position),
        a = fmt(r.k_cp_attitude),
        c = fmt(r.k_c)
    );
    Ok(())
}

fn fmt(v: f64) -> String {
    format!("{v:.4}")
}
