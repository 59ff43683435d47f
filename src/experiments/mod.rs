//! Reproductions of the thesis tables and figures, and the headless `fly`
//! command's driver. This is shell code: it reads files, writes CSV, JSON and
//! PNG under `out/`, and measures wall-clock time.

pub mod bench;
pub mod chapter3;
pub mod chapter4;
pub mod chapter5;
pub mod chapter5_runs;
pub mod figures;
pub mod flight;
pub mod fly_options;
pub mod output;
pub mod pareto;
pub mod pse_claim;
pub use crate::plot;
pub mod runner;
#[cfg(feature = "telemetry")]
pub mod telemetry;
pub mod tracking;
pub mod tune;

use runner::{Context, Report};

/// Names accepted by `coreg experiment`.
pub const EXPERIMENTS: [&str; 19] = [
    "roll",
    "fig-3.3",
    "sweep",
    "table-3.3",
    "utilization",
    "table-4.2",
    "fig-4.2",
    "fig-4.3",
    "stability",
    "table-5.1",
    "table-5.2",
    "fig-5.2",
    "fig-5.3",
    "fig-5.4",
    "fig-5.5",
    "tracking",
    "rate-plan",
    "pareto",
    "pse-claim",
];

/// Run one experiment by name.
pub fn run(name: &str, ctx: &Context) -> anyhow::Result<Report> {
    match name {
        "roll" => chapter3::roll(ctx),
        "fig-3.3" => chapter3::fig_3_3(ctx),
        "sweep" => chapter3::sweep(ctx),
        "table-3.3" => chapter3::table_3_3(ctx),
        "utilization" => chapter3::utilization(ctx),
        "table-4.2" => chapter4::table_4_2(ctx, ctx.gains),
        "fig-4.2" => chapter4::fig_4_2(ctx, ctx.gains),
        "fig-4.3" => chapter4::fig_4_3(ctx, ctx.gains),
        "stability" => chapter4::stability(ctx),
        "table-5.1" => chapter5_runs::table(ctx, false),
        "table-5.2" => chapter5_runs::table(ctx, true),
        "fig-5.2" | "fig-5.3" | "fig-5.4" | "fig-5.5" => chapter5_runs::figure(ctx, name),
        "tracking" => tracking::tracking(ctx),
        "rate-plan" => tracking::rate_plan(ctx),
        "pareto" => pareto::pareto(ctx),
        "pse-claim" => pse_claim::pse_claim(ctx),
        other => anyhow::bail!(
            "unknown experiment {other:?}; known: {}",
            EXPERIMENTS.join(", ")
        ),
    }
}
