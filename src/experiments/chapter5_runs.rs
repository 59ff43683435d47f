//! `coreg experiment table-5.1 | table-5.2 | fig-5.2 ... fig-5.5`: the
//! Chapter 5 reproductions as reports with files (see [`super::chapter5`]).

use super::chapter5::{
    figure_pieces, format_table, table_5_1, table_5_2, trajgen, TrajTime, TrajgenOptions,
    CH5_MISSIONS, THESIS_DT,
};
use super::output::write_json;
use super::plot::{save_paths_3d, Path3, RGBColor};
use super::runner::{Context, Report};
use crate::guidance::lspb::SegmentKind;
use crate::guidance::mission::Mission;
use serde_json::json;

pub fn table(ctx: &Context, pseudo: bool) -> anyhow::Result<Report> {
    let table = if pseudo {
        table_5_2(&ctx.params.vehicle, &ctx.missions_dir)?
    } else {
        table_5_1(&ctx.params.vehicle, &ctx.missions_dir)?
    };
    let name = if pseudo { "table-5.2" } else { "table-5.1" };
    let path = ctx.out_path(&format!("{name}.json"));
    write_json(&path, &json!({"experiment": name, "table": table}))?;
    Ok(Report {
        text: format_table(&table),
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
