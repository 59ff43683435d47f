//! `coreg bench`: speed figures of this machine, as JSON.

use anyhow::Result;
use clap::Args;
use coreg::experiments::{bench, runner::Context};
use coreg::model::Params;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Print JSON only.
    #[arg(long)]
    pub json: bool,
    /// Shorter timing budgets (less precise).
    #[arg(long)]
    pub quick: bool,
    #[arg(long, default_value = "params/hummingbird.toml")]
    pub params: PathBuf,
    #[arg(long, default_value = "missions")]
    pub missions: PathBuf,
}

pub fn run(args: BenchArgs) -> Result<()> {
    let params = Params::load(&args.params)?;
    let ctx = Context::new(params, &args.missions, std::path::Path::new("out"));
    let v = bench::run(&ctx, args.quick)?;
    if args.json {
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    Ok(())
}
