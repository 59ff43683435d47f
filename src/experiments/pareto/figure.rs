//! The PNG of the Pareto study: per scenario, the fixed-rate DLQR front
//! (a line over the rate sweep) and the co-regulated settings (points, one
//! colour per gain set), metric against CR on log axes.

use super::Study;
use crate::plot::{save_panels, Panel, Series, PALETTE};
use std::path::Path;

/// Draw `metric` (`PSE` or `TE`) against CR for every scenario of the study.
pub fn fronts_figure(path: &Path, s: &Study, metric: &str) -> anyhow::Result<()> {
    let value = |r: &super::Record| if metric == "TE" { r.te } else { r.pse };
    let mut panels = Vec::new();
    for v in &s.verdicts {
        let mine: Vec<&super::Record> = s
            .records
            .iter()
            .filter(|r| r.mission == v.mission && r.disturbance == v.disturbance)
            .collect();
        let mut p = Panel::new(
            format!("{} / {}", v.mission, v.disturbance),
            "CR (average rate / 1 kHz)",
            metric,
        );
        p.log_x = true;
        p.log_y = true;
        let mut front: Vec<(f64, f64)> = mine
            .iter()
            .filter(|r| r.controller == "dlqr")
            .map(|r| (r.cr, value(r)))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        p = p.with(Series::line("DLQR (fixed rates)", front).with_color(PALETTE[0]));
        for (gi, gs) in s.config.gain_sets.iter().enumerate() {
            let pts: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| r.controller == "coreg" && r.settings["gains"] == gs.name.as_str())
                .map(|r| (r.cr, value(r)))
                .collect();
            p = p.with(
                Series::points(format!("co-reg {}", gs.name), pts)
                    .with_color(PALETTE[(gi + 1) % PALETTE.len()]),
            );
        }
        panels.push(p);
    }
    let cols = panels.len().clamp(1, 4);
    let rows = panels.len().div_ceil(cols).max(1);
    save_panels(path, &panels, cols, (450 * cols as u32, 380 * rows as u32))?;
    Ok(())
}
