//! Reproductions of the thesis tables and figures, and the headless `fly`
//! command's driver. This is shell code: it reads files, writes CSV, JSON and
//! PNG under `out/`, and measures wall-clock time.

pub mod bench;
pub mod chapter3;
pub mod chapter4;
pub mod chapter5;
pub mod figures;
pub mod flight;
pub mod output;
pub mod plot;
pub mod runner;
pub mod tune;

use runner::{Context, Report};

/// Names accepted by `coreg experiment`.
pub const EXPERIMENTS: [&str; 9] = [
    "roll",
    "fig-3.3",
    "sweep",
    "table-3.3",
    "utilization",
    "table-4.2",
    "fig-4.2",
    "fig-4.3",
    "stability",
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
        other => anyhow::bail!(
            "unknown experiment {other:?}; known: {}",
            EXPERIMENTS.join(", ")
        ),
    }
}
