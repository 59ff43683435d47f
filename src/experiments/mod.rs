//! Reproductions of the thesis tables and figures, and the headless `fly`
//! command's driver. This is shell code: it reads files, writes CSV, JSON and
//! PNG under `out/`, and measures wall-clock time.

pub mod chapter3;
pub mod chapter5;
pub mod figures;
pub mod flight;
pub mod output;
pub mod plot;
pub mod runner;

use runner::{Context, Report};

/// Names accepted by `coreg experiment`.
pub const EXPERIMENTS: [&str; 5] = ["roll", "fig-3.3", "sweep", "table-3.3", "utilization"];

/// Run one experiment by name.
pub fn run(name: &str, ctx: &Context) -> anyhow::Result<Report> {
    match name {
        "roll" => chapter3::roll(ctx),
        "fig-3.3" => chapter3::fig_3_3(ctx),
        "sweep" => chapter3::sweep(ctx),
        "table-3.3" => chapter3::table_3_3(ctx),
        "utilization" => chapter3::utilization(ctx),
        other => anyhow::bail!(
            "unknown experiment {other:?}; known: {}",
            EXPERIMENTS.join(", ")
        ),
    }
}
