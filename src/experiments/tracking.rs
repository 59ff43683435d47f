//! `coreg experiment tracking` and `coreg experiment rate-plan` (thesis
//! 5.5.2 and the end of 4.3.2).
//!
//! # Timing of the comparison (`tracking`)
//!
//! Each mission is flown twice per controller: `timed` waypoints (thesis
//! 3.6.2) and `trajectory` tracking of its LSPB trajectory without pseudo
//! waypoints. The trajectory gets the mission's total leg time `T =
//! sum(leg_time)` (the time the `timed` mode's schedule spans), distributed
//! over the legs by the generator's own rule (proportional to the legs'
//! full-speed times, [`crate::guidance::lspb::MissionTiming`]). Where `T` is
//! below the minimum feasible time under the vehicle's limits, the minimum is
//! flown instead and the table marks it (`min`). Both modes fly the same
//! length, `max(T_traj, sum(leg_time)) + HOLD_S`, so that the time-weighted
//! metrics (thesis eqs. 4.3, 4.4) are over the same span and the vehicle has
//! time to settle on the last waypoint.
//!
//! # Columns
//!
//! TE, MSE, PSE, CR, PWR as [`crate::metrics::compute`] defines them; each
//! mode's TE/MSE are against its reference's leg line (for `trajectory`: the
//! line through the trajectory point parallel to the current leg, which is
//! the leg itself except inside blends, see [`crate::guidance::trajectory`]),
//! and PSE is against each mode's own reference (the waypoint, or the
//! trajectory point), so PSE compares how well each controller follows what
//! it is told, not the same thing across modes. `TEp` / `MSEp` are the same
//! time-weighted average / maximum (eq. 4.4 / 3.7) of the distance to the
//! nearest point of the mission's straight-line polyline (start, waypoints),
//! identical for both modes: the mode-independent straight-line error.
//! `arrive` is the first time after which the vehicle stays within
//! [`ARRIVAL_RADIUS`] of the last waypoint to the end of the flight.

use super::chapter4::CONVERGENCE_RADIUS;
use super::flight::{ControllerSpec, Flight, FlightSettings, ReferenceMode};
use super::output::write_json;
use super::plot::{save_panels, Panel, Series};
use super::runner::{Context, Report};
use crate::control::gains::GainSourceKind;
use crate::guidance::lspb::{minimum_time, Limits, SegmentKind};
use crate::guidance::mission::Mission;
use crate::guidance::rate_plan::{RatePlan, RatePlanConfig};
use crate::guidance::trajectory::{plan_mission, TrajectoryTiming};
use crate::model::{position, Params, Vec3};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;

/// Missions of both experiments: the thesis's five-waypoint and step, the
/// Table 3.3 circle and square, and the four Chapter 5 test trajectories.
pub const TRACKING_MISSIONS: [&str; 8] = [
    "five_waypoint",
    "step",
    "circle",
    "square",
    "ch5_1_gentle_turn",
    "ch5_2_right_angles",
    "ch5_3_hairpin_climb",
    "ch5_4_climbing_zigzag",
];

/// Hold after the schedule, s (module docs).
pub const HOLD_S: f64 = 3.0;
/// Arrival radius around the last waypoint, m.
pub const ARRIVAL_RADIUS: f64 = 0.1;
/// Rate budget of the `rate-plan` experiment, Hz (thesis 4.3.2's 30 Hz).
pub const RATE_BUDGET_HZ: f64 = 30.0;

/// The trajectory mission time of a mission (module docs): the total leg
/// time, or the minimum feasible time if that is longer. Returns the
/// timing and whether the minimum was used.
pub fn trajectory_timing(
    params: &Params,
    mission: &Mission,
) -> anyhow::Result<(TrajectoryTiming, bool)> {
    let limits = Limits::from_vehicle(&params.vehicle)?;
    let mut pts = vec![mission.start];
    pts.extend(mission.waypoints.iter().map(|w| w.position));
    let t_min = minimum_time(&pts, &limits, false)?;
    let t = mission.duration();
    if t >= t_min {
        // The bisection's minimum is feasible; a total just above it is too.
        Ok((TrajectoryTiming::Total(t), false))
    } else {
        Ok((TrajectoryTiming::Minimum, true))
    }
}

/// Settings of one flight of the experiments: the mode, and the common length.
pub fn settings_for(
    ctx: &Context,
    mission: &Mission,
    controller: ControllerSpec,
    trajectory: bool,
) -> anyhow::Result<FlightSettings> {
    let (timing, _) = trajectory_timing(&ctx.params, mission)?;
    let traj = plan_mission(mission, &ctx.params.vehicle, timing, false)?;
    let mut s = ctx.settings(mission, controller);
    s.duration = traj.duration().max(mission.duration()) + HOLD_S;
    if trajectory {
        s.reference = ReferenceMode::Trajectory {
            timing,
            pseudo: false,
        };
    }
    Ok(s)
}

/// Distance from `p` to the nearest point of the polyline through `pts`.
pub fn polyline_distance(p: &Vec3, pts: &[Vec3]) -> f64 {
    if pts.len() == 1 {
        return (p - pts[0]).norm();
    }
    pts.windows(2)
        .map(|w| {
            let l = w[1] - w[0];
            let ll = l.norm_squared();
            if ll <= 0.0 {
                return (p - w[0]).norm();
            }
            let s = ((p - w[0]).dot(&l) / ll).clamp(0.0, 1.0);
            (p - (w[0] + l * s)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// `(TEp, MSEp)`: time-weighted average (trapezoidal, as the metrics module
/// weighs eq. 4.4) and maximum of the distance to the mission polyline.
pub fn path_errors(f: &Flight, mission: &Mission) -> (f64, f64) {
    let mut pts = vec![mission.start];
    pts.extend(mission.waypoints.iter().map(|w| w.position));
    let s = &f.record.samples;
    let d: Vec<f64> = s
        .iter()
        .map(|x| polyline_distance(&position(&x.state), &pts))
        .collect();
    let t_tot = f.record.t_end;
    let mut acc = 0.0;
    for i in 1..s.len() {
        acc += (s[i].t - s[i - 1].t) * (s[i].t * d[i] + s[i - 1].t * d[i - 1]) / 2.0;
    }
    let max = d.iter().copied().fold(f64::NAN, f64::max);
    (if t_tot > 0.0 { acc / t_tot } else { f64::NAN }, max)
}

/// First time after which the vehicle stays within [`ARRIVAL_RADIUS`] of the
/// last waypoint until the end; NaN if it is not there at the end.
pub fn arrival_time(f: &Flight, mission: &Mission) -> f64 {
    let goal = mission
        .waypoints
        .last()
        .map(|w| w.position)
        .unwrap_or(mission.start);
    let mut t = f64::NAN;
    for s in f.record.samples.iter().rev() {
        if (position(&s.state) - goal).norm() <= ARRIVAL_RADIUS {
            t = s.t;
        } else {
            break;
        }
    }
    t
}

/// Whether a flight completed and ended within [`CONVERGENCE_RADIUS`] of the
/// last waypoint.
pub fn converged(f: &Flight, mission: &Mission) -> bool {
    let goal = mission
        .waypoints
        .last()
        .map(|w| w.position)
        .unwrap_or(mission.start);
    f.record.outcome.completed()
        && (position(&f.record.final_state) - goal).norm() < CONVERGENCE_RADIUS
}

/// One row of the tracking table.
#[derive(Debug, Clone, Serialize)]
pub struct TrackingRow {
    pub mission: String,
    pub mode: String,
    pub controller: String,
    pub trajectory_time_s: f64,
    pub minimum_used: bool,
    pub flight_s: f64,
    #[serde(rename = "TE")]
    pub te: f64,
    #[serde(rename = "MSE")]
    pub mse: f64,
    #[serde(rename = "TEp")]
    pub te_path: f64,
    #[serde(rename = "MSEp")]
    pub mse_path: f64,
    #[serde(rename = "PSE")]
    pub pse: f64,
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "PWR")]
    pub pwr: f64,
    #[serde(rename = "MXP")]
    pub mxp: f64,
    pub arrival_s: f64,
    pub converged: bool,
    pub outcome: String,
}

fn row(f: &Flight, mission: &Mission, mode: &str, t_traj: f64, min_used: bool) -> TrackingRow {
    let (te_path, mse_path) = path_errors(f, mission);
    let m = &f.metrics;
    TrackingRow {
        mission: mission.name.clone(),
        mode: mode.into(),
        controller: f.settings.controller.label(),
        trajectory_time_s: t_traj,
        minimum_used: min_used,
        flight_s: f.settings.duration,
        te: m.te,
        mse: m.mse,
        te_path,
        mse_path,
        pse: m.pse,
        cr: m.cr,
        pwr: m.pwr,
        mxp: m.mxp,
        arrival_s: arrival_time(f, mission),
        converged: converged(f, mission),
        outcome: super::output::outcome_text(f),
    }
}

fn tracking_controllers(gains: GainSourceKind) -> Vec<ControllerSpec> {
    vec![
        ControllerSpec::Dlqr { rate_hz: 50.0 },
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains,
        },
    ]
}

/// The flights of one mission with the mission.
pub type MissionFlights = (Mission, Vec<Flight>);

/// The tracking flights of `missions`: per mission, for each controller,
/// timed then trajectory. Returns the rows and the flights in that order.
pub fn tracking_flights(
    ctx: &Context,
    missions: &[&str],
) -> anyhow::Result<(Vec<TrackingRow>, Vec<MissionFlights>)> {
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for name in missions {
        let m = ctx.mission(name)?;
        let (timing, min_used) = trajectory_timing(&ctx.params, &m)?;
        let t_traj = plan_mission(&m, &ctx.params.vehicle, timing, false)?.duration();
        let mut jobs = Vec::new();
        for c in tracking_controllers(ctx.gains) {
            for traj in [false, true] {
                jobs.push((m.clone(), settings_for(ctx, &m, c.clone(), traj)?));
            }
        }
        let flights = ctx.fly_all(&jobs)?;
        for (i, f) in flights.iter().enumerate() {
            let mode = if i % 2 == 0 { "timed" } else { "trajectory" };
            rows.push(row(f, &m, mode, t_traj, min_used));
        }
        all.push((m, flights));
    }
    Ok((rows, all))
}

fn fmt_table(text: &mut String, rows: &[TrackingRow]) -> std::fmt::Result {
    writeln!(
        text,
        "{:<22} {:<10} {:<24} {:>7} {:>8} {:>7} {:>8} {:>7} {:>8} {:>7} {:>8} {:>8} {:>7}",
        "mission",
        "mode",
        "controller",
        "T_traj",
        "TE",
        "MSE",
        "TEp",
        "MSEp",
        "PSE",
        "CR",
        "PWR",
        "MXP",
        "arrive"
    )?;
    for r in rows {
        let t = format!(
            "{:.2}{}",
            r.trajectory_time_s,
            if r.minimum_used { "min" } else { "" }
        );
        writeln!(
            text,
            "{:<22} {:<10} {:<24} {:>7} {:>8.4} {:>7.4} {:>8.4} {:>7.4} {:>8.4} {:>7.4} {:>8.2} {:>8.2} {:>7}{}",
            r.mission,
            r.mode,
            r.controller,
            t,
            r.te,
            r.mse,
            r.te_path,
            r.mse_path,
            r.pse,
            r.cr,
            r.pwr,
            r.mxp,
            if r.arrival_s.is_finite() {
                format!("{:.2}", r.arrival_s)
            } else {
                "never".into()
            },
            if r.outcome.starts_with("completed") {
                String::new()
            } else {
                format!("  {}", r.outcome)
            }
        )?;
    }
    Ok(())
}

/// `coreg experiment tracking`.
pub fn tracking(ctx: &Context) -> anyhow::Result<Report> {
    let (rows, all) = tracking_flights(ctx, &TRACKING_MISSIONS)?;
    let mut text = String::new();
    writeln!(
        text,
        "tracking: timed waypoints vs LSPB trajectory tracking (acceleration feed-forward), gain source {:?}, saturation {:?}",
        ctx.gains, ctx.saturation
    )?;
    writeln!(
        text,
        "trajectory time T_traj = the mission's total leg time ('min': below the minimum feasible time, the minimum is flown); both modes fly T + {HOLD_S} s"
    )?;
    writeln!(
        text,
        "TE/MSE against each mode's leg line, TEp/MSEp against the mission polyline (same for both), PSE against each mode's own reference; arrive: stays within {ARRIVAL_RADIUS} m of the last waypoint from then on (s)"
    )?;
    fmt_table(&mut text, &rows)?;
    // Summary: trajectory vs timed per controller and mission.
    writeln!(
        text,
        "\ntrajectory / timed ratios (below 1: tracking is better):"
    )?;
    writeln!(
        text,
        "{:<22} {:<24} {:>7} {:>7} {:>7} {:>7} {:>9}",
        "mission", "controller", "TE", "TEp", "MSEp", "PWR", "d arrive"
    )?;
    for pair in rows.chunks(2) {
        let (a, b) = (&pair[0], &pair[1]);
        writeln!(
            text,
            "{:<22} {:<24} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>+9.2}",
            a.mission,
            a.controller,
            b.te / a.te,
            b.te_path / a.te_path,
            b.mse_path / a.mse_path,
            b.pwr / a.pwr,
            b.arrival_s - a.arrival_s
        )?;
    }
    let mut report = Report {
        text,
        files: vec![],
    };
    let path = ctx.out_path("tracking.json");
    write_json(
        &path,
        &json!({"experiment": "tracking", "gain_source": ctx.gains, "saturation": ctx.saturation,
            "hold_s": HOLD_S, "arrival_radius_m": ARRIVAL_RADIUS, "rows": rows}),
    )?;
    report.files.push(path);
    if ctx.figures {
        for (m, flights) in &all {
            let path = ctx.out_path(&format!("tracking-{}.png", m.name));
            let labelled: Vec<Flight> = flights
                .iter()
                .enumerate()
                .map(|(i, f)| relabel(f, if i % 2 == 0 { "timed" } else { "trajectory" }))
                .collect();
            super::figures::paths_figure(
                &path,
                &format!("{}: timed vs trajectory", m.name),
                &labelled,
                m,
            )?;
            report.files.push(path);
        }
    }
    Ok(report)
}

/// A copy of a flight with the mode in its label (for figure legends).
fn relabel(f: &Flight, mode: &str) -> Flight {
    Flight {
        settings: f.settings.clone(),
        record: f.record.clone(),
        metrics: f.metrics,
        label: format!("{} {mode}", f.label),
        estimation: f.estimation,
    }
}

// ---------------------------------------------------------------- rate-plan

/// One row of the rate-plan table.
#[derive(Debug, Clone, Serialize)]
pub struct RatePlanRow {
    pub mission: String,
    pub controller: String,
    #[serde(rename = "TE")]
    pub te: f64,
    #[serde(rename = "MSE")]
    pub mse: f64,
    #[serde(rename = "PSE")]
    pub pse: f64,
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "MXP")]
    pub mxp: f64,
    /// Measured mean control rate, Hz.
    pub mean_rate_hz: f64,
    pub converged: bool,
    pub outcome: String,
}

/// How the plan splits the time (for the report).
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    pub mission: String,
    pub average_hz: f64,
    pub blend_hz: f64,
    pub linear_hz: f64,
    pub hover_hz: f64,
    pub min_hz: f64,
    pub max_hz: f64,
}

/// The plan a flight in `rate-plan` follows, for the summary and figures.
pub fn plan_of(ctx: &Context, mission: &Mission, duration: f64) -> anyhow::Result<RatePlan> {
    let (timing, _) = trajectory_timing(&ctx.params, mission)?;
    let traj = plan_mission(mission, &ctx.params.vehicle, timing, false)?;
    let cyber = ctx
        .params
        .cyber
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("rate-plan needs a [cyber] section in the params"))?;
    let cfg = RatePlanConfig::new(RATE_BUDGET_HZ, cyber.rate_min, cyber.rate_max, cyber.k_c);
    let plan = RatePlan::plan(&traj, duration, &cfg)?;
    Ok(plan)
}

/// `coreg experiment rate-plan`.
pub fn rate_plan(ctx: &Context) -> anyhow::Result<Report> {
    let mut rows = Vec::new();
    let mut summaries = Vec::new();
    let mut panels = Vec::new();
    for name in TRACKING_MISSIONS {
        let m = ctx.mission(name)?;
        let specs = [
            ControllerSpec::Dlqr { rate_hz: 1000.0 },
            ControllerSpec::Dlqr { rate_hz: 50.0 },
            ControllerSpec::Coreg {
                rate_ref_hz: RATE_BUDGET_HZ,
                gains: ctx.gains,
            },
            ControllerSpec::Coreg {
                rate_ref_hz: RATE_BUDGET_HZ,
                gains: ctx.gains,
            },
        ];
        let mut jobs = Vec::new();
        for (i, c) in specs.iter().enumerate() {
            let mut s = settings_for(ctx, &m, c.clone(), true)?;
            if i == 3 {
                s.rate_plan = Some(RATE_BUDGET_HZ);
            }
            jobs.push((m.clone(), s));
        }
        let flights = ctx.fly_all(&jobs)?;
        let duration = jobs[0].1.duration;
        let plan = plan_of(ctx, &m, duration)?;
        let (timing, _) = trajectory_timing(&ctx.params, &m)?;
        let traj = plan_mission(&m, &ctx.params.vehicle, timing, false)?;
        let t_end = traj.duration();
        summaries.push(PlanSummary {
            mission: m.name.clone(),
            average_hz: plan.average(),
            blend_hz: plan.average_where(|t| traj.is_blend(t)),
            linear_hz: plan.average_where(|t| {
                traj.segment_at(t)
                    .is_some_and(|s| s.kind == SegmentKind::Linear)
            }),
            hover_hz: plan.average_where(|t| t >= t_end),
            min_hz: plan
                .pieces
                .iter()
                .map(|p| p.rate_hz)
                .fold(f64::INFINITY, f64::min),
            max_hz: plan.pieces.iter().map(|p| p.rate_hz).fold(0.0, f64::max),
        });
        for (i, f) in flights.iter().enumerate() {
            let label = match i {
                2 => format!("{} const", f.settings.controller.label()),
                3 => format!("{} planned", f.settings.controller.label()),
                _ => f.settings.controller.label(),
            };
            let mean_rate_hz = f.record.holds.len() as f64 / f.record.t_end.max(1e-12);
            rows.push(RatePlanRow {
                mission: m.name.clone(),
                controller: label,
                te: f.metrics.te,
                mse: f.metrics.mse,
                pse: f.metrics.pse,
                cr: f.metrics.cr,
                mxp: f.metrics.mxp,
                mean_rate_hz,
                converged: converged(f, &m),
                outcome: super::output::outcome_text(f),
            });
        }
        if ctx.figures {
            let mut p = Panel::new(&m.name, "time [s]", "rate [Hz]");
            p.log_y = true;
            let planned: Vec<(f64, f64)> = plan
                .pieces
                .iter()
                .flat_map(|q| [(q.t0, q.rate_hz), (q.t1, q.rate_hz)])
                .collect();
            p = p.with(Series::line("planned x_c,ref", planned));
            for (i, name) in [(2, "co-reg const: x_c"), (3, "co-reg planned: x_c")] {
                let pts = flights[i]
                    .record
                    .holds
                    .iter()
                    .map(|h| (h.t, 1.0 / h.period))
                    .collect();
                p = p.with(Series::line(name, pts));
            }
            panels.push(p);
        }
    }
    let mut text = String::new();
    writeln!(
        text,
        "rate-plan: trajectory tracking under DLQR and co-regulation, constant vs planned rate reference (budget {RATE_BUDGET_HZ} Hz), gain source {:?}, saturation {:?}",
        ctx.gains, ctx.saturation
    )?;
    writeln!(
        text,
        "trajectory timing and flight length as in `tracking`; CR is measured (mean rate / 1000 Hz), so compare the two co-reg rows at their measured CR"
    )?;
    writeln!(
        text,
        "{:<22} {:<34} {:>8} {:>7} {:>8} {:>7} {:>8} {:>8}",
        "mission", "controller", "TE", "MSE", "PSE", "CR", "MXP", "mean Hz"
    )?;
    for r in &rows {
        writeln!(
            text,
            "{:<22} {:<34} {:>8.4} {:>7.4} {:>8.4} {:>7.4} {:>8.2} {:>8.2}{}",
            r.mission,
            r.controller,
            r.te,
            r.mse,
            r.pse,
            r.cr,
            r.mxp,
            r.mean_rate_hz,
            if r.outcome.starts_with("completed") {
                String::new()
            } else {
                format!("  {}", r.outcome)
            }
        )?;
    }
    writeln!(text, "\nthe plans (time-average rate reference, Hz):")?;
    writeln!(
        text,
        "{:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "mission", "average", "blends", "linear", "hover", "min", "max"
    )?;
    for s in &summaries {
        writeln!(
            text,
            "{:<22} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2}",
            s.mission, s.average_hz, s.blend_hz, s.linear_hz, s.hover_hz, s.min_hz, s.max_hz
        )?;
    }
    writeln!(
        text,
        "\nplanned vs constant reference (planned / constant; below 1: the plan is better):"
    )?;
    writeln!(
        text,
        "{:<22} {:>7} {:>7} {:>7} {:>8} {:>8}  verdict",
        "mission", "TE", "MSE", "PSE", "CR const", "CR plan"
    )?;
    let (mut helps, mut hurts, mut pse_lower) = (0, 0, 0);
    for chunk in rows.chunks(4) {
        let (c, p) = (&chunk[2], &chunk[3]);
        let (te, mse, pse) = (p.te / c.te, p.mse / c.mse, p.pse / c.pse);
        if pse < 1.0 {
            pse_lower += 1;
        }
        // Equal CR within 5 % counts as the same budget.
        let same_cr = (p.cr - c.cr).abs() <= 0.05 * c.cr;
        let verdict = match (te < 1.0, mse < 1.0, same_cr) {
            (true, true, true) => {
                helps += 1;
                "plan helps (TE and MSE lower at equal CR)"
            }
            (false, false, true) => {
                hurts += 1;
                "plan does not help (TE and MSE higher at equal CR)"
            }
            (_, _, true) => "mixed (one of TE, MSE lower) at equal CR",
            (_, _, false) => "CR differs by more than 5 %: not a like-for-like comparison",
        };
        writeln!(
            text,
            "{:<22} {:>7.3} {:>7.3} {:>7.3} {:>8.4} {:>8.4}  {verdict}",
            c.mission, te, mse, pse, c.cr, p.cr
        )?;
    }
    writeln!(
        text,
        "plan helps (TE and MSE) on {helps} of {n} missions, does not on {hurts}; the rest mixed or at unequal CR; PSE is lower with the plan on {pse_lower} of {n}",
        n = rows.len() / 4
    )?;
    let mut report = Report {
        text,
        files: vec![],
    };
    let path = ctx.out_path("rate-plan.json");
    write_json(
        &path,
        &json!({"experiment": "rate-plan", "gain_source": ctx.gains, "saturation": ctx.saturation,
            "budget_hz": RATE_BUDGET_HZ, "rows": rows, "plans": summaries}),
    )?;
    report.files.push(path);
    if ctx.figures && !panels.is_empty() {
        let path = ctx.out_path("rate-plan.png");
        save_panels(&path, &panels, 2, (1500, 1600))?;
        report.files.push(path);
    }
    Ok(report)
}
