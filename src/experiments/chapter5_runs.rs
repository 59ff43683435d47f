//! `coreg experiment table-5.1 | table-5.2 | fig-5.2 ... fig-5.5`: the
//! Chapter 5 reproductions as reports with files (see [`super::chapter5`]).

use super::chapter5::{
    build_table, figure_pieces, format_table, power_log_error, trajgen, Ch5Constants, TrajTime,
    TrajgenOptions, CH5_MISSIONS, THESIS_DT,
};
use super::output::write_json;
use super::plot::{save_paths_3d, Path3, RGBColor};
use super::runner::{Context, Report};
use crate::guidance::lspb::SegmentKind;
use crate::guidance::mission::Mission;
use serde_json::json;

/// Table 5.1 or 5.2 under our constants and under those the thesis's powers
/// imply ([`Ch5Constants`]), and which of the two matches the thesis's
/// powers better ([`power_log_error`]).
pub fn table(ctx: &Context, pseudo: bool) -> anyhow::Result<Report> {
    let v = &ctx.params.vehicle;
    let ours = build_table(&Ch5Constants::ours(v)?, &ctx.missions_dir, pseudo)?;
    let implied = build_table(&Ch5Constants::thesis_implied(v)?, &ctx.missions_dir, pseudo)?;
    let (e_ours, e_implied) = (power_log_error(&ours), power_log_error(&implied));
    let name = if pseudo { "table-5.2" } else { "table-5.1" };
    let verdict = format!(
        "{name}: mean |ln(ours / thesis)| of the powers: {e_ours:.3} with our constants (hover {:.1} W, a_max {:.2} g), {e_implied:.3} with the thesis-implied ones (hover {:.1} W, a_max {:.2} g): the thesis's powers {}",
        ours.hover_power,
        ours.limits.a_max.x / v.gravity,
        implied.hover_power,
        implied.limits.a_max.x / v.gravity,
        if e_implied < e_ours {
            "match the thesis-implied constants better: it must have used a hover power near 80 W and blends near 1.2 g, not ours"
        } else {
            "match our constants at least as well"
        }
    );
    let path = ctx.out_path(&format!("{name}.json"));
    write_json(
        &path,
        &json!({"experiment": name, "table": ours, "table_thesis_implied": implied,
                "power_log_error": {"ours": e_ours, "thesis_implied": e_implied}, "verdict": verdict}),
    )?;
    Ok(Report {
        text: format!(
            "{}\n{}\n{verdict}\n",
            format_table(&ours),
            format_table(&implied)
        ),
        files: vec![path],
    })
}

/// Thesis figure numbers: (mission time, pseudo waypoints).
pub fn figure_setup(name: &str) -> Option<(TrajTime, bool)> {
    match name {
        "fig-5.2" => Some((TrajTime::Time(3.0), false)),
        "fig-5.3" => Some((TrajTime::Minimum, false)),
        "fig-5.4" => Some((TrajTime::Time(3.0), true)),
        "fig-5.5" => Some((TrajTime::Minimum, true)),
        _ => None,
    }
}

/// One PNG per test trajectory: blends in red, linear segments in blue (as
/// the thesis draws them), the waypoints as black dots.
pub fn figure(ctx: &Context, name: &str) -> anyhow::Result<Report> {
    let (time, pseudo) =
        figure_setup(name).ok_or_else(|| anyhow::anyhow!("unknown figure {name}"))?;
    let mut report = Report {
        text: String::new(),
        files: Vec::new(),
    };
    report.text += &format!(
        "{name}: the four test trajectories, mission time {}, {} pseudo waypoints, dt {THESIS_DT} s\n",
        match time {
            TrajTime::Time(t) => format!("{t} s"),
            TrajTime::Minimum => "minimum".into(),
        },
        if pseudo { "with" } else { "without" }
    );
    for file in CH5_MISSIONS {
        let mission = Mission::load(&ctx.missions_dir.join(file))?;
        let out = trajgen(
            &mission,
            &ctx.params.vehicle,
            &TrajgenOptions {
                time,
                pseudo,
                dt: THESIS_DT,
            },
            None,
        )?;
        report.text += &format!(
            "  {:<24} duration {:.3} s\n",
            mission.name,
            out.trajectory.duration()
        );
        if !ctx.figures {
            continue;
        }
        let pieces = figure_pieces(&out.trajectory, THESIS_DT)?;
        let mut points = Vec::new();
        let mut cats = Vec::new();
        for piece in &pieces {
            let c = match piece.kind {
                SegmentKind::Blend => 0,
                SegmentKind::Linear => 1,
            };
            for p in &piece.points {
                points.push(*p);
                cats.push(c);
            }
        }
        let mut path3 = Path3::categorised(
            mission.name.clone(),
            points,
            cats,
            vec!["blend".into(), "linear".into()],
        );
        path3.category_colors = vec![RGBColor(214, 39, 40), RGBColor(31, 119, 180)];
        let mut markers = vec![[mission.start.x, mission.start.y, mission.start.z]];
        markers.extend(
            mission
                .waypoints
                .iter()
                .map(|w| [w.position.x, w.position.y, w.position.z]),
        );
        let png = ctx.out_path(&format!("{name}-{}.png", mission.name));
        save_paths_3d(
            &png,
            &format!("{name}: {}", mission.name),
            &[path3],
            &markers,
            (900, 800),
        )?;
        report.files.push(png);
    }
    Ok(report)
}
