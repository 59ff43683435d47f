//! Thesis Chapter 3 reproductions: `roll` (Fig. 3.2), `fig-3.3`, `sweep`
//! (Figs. 3.4-3.7), `table-3.3` and `utilization` (Fig. 3.8).
//!
//! Every flight uses the context's saturation mode (default `channel`, the
//! thesis's reading of 3.1.2) and the timed reference mode.

use super::flight::{ControllerSpec, Flight};
use super::output::{metric_pairs, write_json};
use super::runner::{rel_diff_percent, Context, Report};
use crate::control::analysis::{closed_loop_h2, gain_norm, spectral_radius};
use crate::control::discretize::zoh;
use crate::control::riccati::solve_dare;
use crate::control::LqrCost;
use crate::model::linear::augmented_model;
use crate::sim::Outcome;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;

/// Rates of the roll experiment (Fig. 3.2), Hz.
pub const ROLL_RATES: [f64; 5] = [1000.0, 100.0, 10.0, 2.0, 1.0];
/// Initial roll disturbance, rad (thesis 3.6.1).
pub const ROLL_PHI0: f64 = 0.2;

/// Horizon of the roll experiment as a multiple of the mission's duration.
/// The thesis's Fig. 3.2 shows 10 s (our `hover.toml`), but a 1 Hz
/// controller has made only ten decisions by then: four times that, 40 s
/// (forty periods at 1 Hz), is long enough to tell a slow recovery from
/// none, and the settling time is reported on it.
pub const ROLL_HORIZON_FACTOR: f64 = 4.0;
/// Rates of Table 3.3, Hz.
pub const TABLE_3_3_RATES: [f64; 6] = [1000.0, 500.0, 100.0, 50.0, 10.0, 2.0];
/// Missions of Table 3.3.
pub const TABLE_3_3_MISSIONS: [&str; 3] = ["circle", "square", "spiral"];
/// Rates of our Fig. 3.3, Hz.
pub const FIG_3_3_RATES: [f64; 5] = [1000.0, 100.0, 10.0, 5.0, 2.0];

/// Thesis Table 3.3, `[mission][metric CSE, MSE, CE][rate]` in
/// [`TABLE_3_3_RATES`] order, transcribed from the thesis text.
pub const THESIS_TABLE_3_3: [[[f64; 6]; 3]; 3] = [
    [
        [0.681, 0.682, 0.686, 0.691, 0.734, 1.057],
        [0.375, 0.375, 0.374, 0.374, 0.373, 0.390],
        [0.0021, 0.0021, 0.0021, 0.0022, 0.0027, 0.0203],
    ],
    [
        [0.517, 0.517, 0.520, 0.523, 0.554, 0.827],
        [0.310, 0.310, 0.310, 0.309, 0.303, 0.296],
        [0.0247, 0.0247, 0.0251, 0.0255, 0.0309, 0.2368],
    ],
    [
        [3.582, 3.590, 3.608, 3.632, 3.850, 5.433],
        [0.985, 0.985, 0.985, 0.985, 0.985, 0.985],
        [0.1200, 0.1201, 0.1204, 0.1216, 0.1548, 0.1570],
    ],
];

fn flight_entry(f: &Flight) -> serde_json::Value {
    let metrics: serde_json::Map<String, serde_json::Value> = metric_pairs(f)
        .iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    json!({
        "label": f.label,
        "mission": f.settings.mission,
        "saturation": f.settings.saturation,
        "metrics": metrics,
        "outcome": f.record.outcome,
        "final_state": f.record.final_state.as_slice(),
    })
}

// ---------------------------------------------------------------- roll

/// One row of the roll experiment.
#[derive(Debug, Clone, Serialize)]
pub struct RollRow {
    pub rate_hz: f64,
    /// Time after which |phi| stays within 2 % of phi0, s (None: never).
    pub settling_time: Option<f64>,
    /// Largest excursion past zero, percent of phi0.
    pub overshoot_percent: f64,
    /// Largest |tau_phi| applied, N m.
    pub peak_tau_phi: f64,
    /// Largest |tau_phi| commanded (before saturation), N m.
    pub peak_tau_phi_commanded: f64,
    /// Flew the whole time and ended level near the origin.
    pub recovered: bool,
    pub outcome: Outcome,
}

/// Roll disturbance rejection (Fig. 3.2): the flights and their rows.
pub fn roll_flights(ctx: &Context) -> anyhow::Result<(Vec<Flight>, Vec<RollRow>)> {
    let mission = ctx.mission("hover")?;
    let jobs: Vec<_> = ROLL_RATES
        .iter()
        .map(|&r| {
            let mut s = ctx.settings(&mission, ControllerSpec::Dlqr { rate_hz: r });
            s.initial_state[3] = ROLL_PHI0;
            s.duration = ROLL_HORIZON_FACTOR * mission.duration();
            (mission.clone(), s)
        })
        .collect();
    let flights = ctx.fly_all(&jobs)?;
    let rows = flights
        .iter()
        .zip(ROLL_RATES)
        .map(|(f, rate_hz)| roll_row(f, rate_hz))
        .collect();
    Ok((flights, rows))
}

fn roll_row(f: &Flight, rate_hz: f64) -> RollRow {
    let band = 0.02 * ROLL_PHI0;
    let s = &f.record.samples;
    let mut settling_time = None;
    if f.record.outcome.completed() {
        for (i, smp) in s.iter().enumerate().rev() {
            if smp.state[3].abs() > band {
                settling_time = s.get(i + 1).map(|n| n.t);
                break;
            }
            if i == 0 {
                settling_time = Some(0.0);
            }
        }
    }
    let overshoot = s.iter().map(|x| -x.state[3]).fold(0.0_f64, f64::max) / ROLL_PHI0 * 100.0;
    let peak = f
        .record
        .holds
        .iter()
        .map(|h| h.applied[0].abs())
        .fold(0.0, f64::max);
    let peak_cmd = f
        .record
        .holds
        .iter()
        .map(|h| h.commanded[0].abs())
        .fold(0.0, f64::max);
    let xf = &f.record.final_state;
    let recovered = f.record.outcome.completed()
        && xf[3].abs() < band
        && (xf[0].powi(2) + xf[1].powi(2) + xf[2].powi(2)).sqrt() < 0.05;
    RollRow {
        rate_hz,
        settling_time,
        overshoot_percent: overshoot,
        peak_tau_phi: peak,
        peak_tau_phi_commanded: peak_cmd,
        recovered,
        outcome: f.record.outcome.clone(),
    }
}

pub fn roll(ctx: &Context) -> anyhow::Result<Report> {
    let (flights, rows) = roll_flights(ctx)?;
    let mut text = String::new();
    writeln!(
        text,
        "roll: rejecting phi0 = {ROLL_PHI0} rad at the origin (thesis 3.6.1, Fig. 3.2) over {ROLL_HORIZON_FACTOR} x the mission's duration, saturation {:?}",
        ctx.saturation
    )?;
    writeln!(
        text,
        "{:>8} {:>12} {:>11} {:>13} {:>13} {:>10}  thesis",
        "rate Hz", "settle s", "overshoot%", "peak|tau| Nm", "cmd|tau| Nm", "recovers"
    )?;
    for r in &rows {
        let thesis = if r.rate_hz <= 1.0 {
            "does not recover (10 s shown)"
        } else {
            "recovers"
        };
        writeln!(
            text,
            "{:>8} {:>12} {:>11.2} {:>13.5} {:>13.5} {:>10}  {}",
            r.rate_hz,
            r.settling_time
                .map(|t| format!("{t:.3}"))
                .unwrap_or_else(|| "never".into()),
            r.overshoot_percent,
            r.peak_tau_phi,
            r.peak_tau_phi_commanded,
            if r.recovered { "yes" } else { "no" },
            thesis
        )?;
        if let Outcome::LostControl { time, reason } = &r.outcome {
            writeln!(text, "{:>8} lost control at {time:.3} s: {reason}", "")?;
        }
    }
    let mut report = Report::new(text);
    report.write_json(ctx, "roll.json", &json!({"experiment": "roll", "rows": rows, "flights": flights.iter().map(flight_entry).collect::<Vec<_>>()}))?;
    if ctx.figures {
        let path = ctx.out_path("fig-3.2.png");
        super::figures::roll_figure(&path, &flights, &ROLL_RATES)?;
        report.files.push(path);
    }
    Ok(report)
}

// ---------------------------------------------------------------- fig-3.3

pub fn fig_3_3(ctx: &Context) -> anyhow::Result<Report> {
    let mission = ctx.mission("five_waypoint")?;
    let jobs: Vec<_> = FIG_3_3_RATES
        .iter()
        .map(|&r| {
            (
                mission.clone(),
                ctx.settings(&mission, ControllerSpec::Dlqr { rate_hz: r }),
            )
        })
        .collect();
    let flights = ctx.fly_all(&jobs)?;
    let mut text = String::new();
    writeln!(
        text,
        "fig-3.3: five-waypoint paths at {:?} Hz, saturation {:?}",
        FIG_3_3_RATES, ctx.saturation
    )?;
    metrics_table(&mut text, &flights)?;
    let mut report = Report::new(text);
    report.write_json(ctx, "fig-3.3.json", &json!({"experiment": "fig-3.3", "flights": flights.iter().map(flight_entry).collect::<Vec<_>>()}))?;
    if ctx.figures {
        let path = ctx.out_path("fig-3.3.png");
        super::figures::paths_figure(&path, "Fig. 3.3: five-waypoint paths", &flights, &mission)?;
        report.files.push(path);
    }
    Ok(report)
}

/// A metrics table, one row per flight.
pub fn metrics_table(text: &mut String, flights: &[Flight]) -> std::fmt::Result {
    write!(text, "{:<26}", "flight")?;
    for (k, _) in metric_pairs(&flights[0]) {
        write!(text, " {k:>10}")?;
    }
    writeln!(text, "  outcome")?;
    for f in flights {
        write!(
            text,
            "{:<26}",
            format!("{} {}", f.label, f.settings.mission)
        )?;
        for (_, v) in metric_pairs(f) {
            write!(text, " {v:>10.4}")?;
        }
        writeln!(text, "  {}", super::output::outcome_text(f))?;
    }
    Ok(())
}

// ---------------------------------------------------------------- sweep

// The sweep row lives with the figure that draws it, so that figures
// never imports this file.
pub use super::figures::SweepRow;

/// Log-spaced periods from 1 ms to 1 s.
pub fn sweep_periods(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 10f64.powf(-3.0 + 3.0 * i as f64 / (n - 1) as f64))
        .collect()
}

/// The sweep's rows over `n` log-spaced periods.
pub fn sweep_rows(ctx: &Context, n: usize) -> anyhow::Result<Vec<SweepRow>> {
    let periods = sweep_periods(n);
    let (a, b) = augmented_model(&ctx.params.vehicle);
    let cost = LqrCost::from_weights(&ctx.params.lqr);
    let step = ctx.mission("step")?;
    let traj = ctx.mission("five_waypoint")?;
    let mut jobs = Vec::new();
    for &t in &periods {
        let c = ControllerSpec::Dlqr { rate_hz: 1.0 / t };
        jobs.push((step.clone(), ctx.settings(&step, c.clone())));
        jobs.push((traj.clone(), ctx.settings(&traj, c)));
    }
    let flights = ctx.fly_all(&jobs)?;
    let mut rows = Vec::new();
    for (i, &t) in periods.iter().enumerate() {
        let model = zoh(&a, &b, t)?;
        let sol = solve_dare(&model, &cost)?;
        let acl = model.phi - model.gamma * sol.k;
        let (fs, ft) = (&flights[2 * i], &flights[2 * i + 1]);
        rows.push(SweepRow {
            period: t,
            gain_norm: gain_norm(&sol.k),
            h2_norm: closed_loop_h2(&model, &sol.k),
            closed_loop_radius: spectral_radius(&acl),
            riccati_residual: sol.residual,
            step_cse: fs.metrics.cse,
            step_mse: fs.metrics.mse,
            step_ce: fs.metrics.ce,
            step_completed: fs.record.outcome.completed(),
            traj_cse: ft.metrics.cse,
            traj_mse: ft.metrics.mse,
            traj_ce: ft.metrics.ce,
            traj_completed: ft.record.outcome.completed(),
        });
    }
    Ok(rows)
}

/// Number of periods in the `sweep` experiment.
pub const SWEEP_POINTS: usize = 31;

pub fn sweep(ctx: &Context) -> anyhow::Result<Report> {
    let rows = sweep_rows(ctx, SWEEP_POINTS)?;
    let mut text = String::new();
    writeln!(
        text,
        "sweep: DLQR over T_d in [1 ms, 1 s] (Figs. 3.4-3.7), step and five-waypoint, saturation {:?}",
        ctx.saturation
    )?;
    writeln!(
        text,
        "{:>9} {:>9} {:>10} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "T_d s",
        "||K||2",
        "H2",
        "rho",
        "resid",
        "stepCSE",
        "stepMSE",
        "stepCE",
        "trajCSE",
        "trajMSE",
        "trajCE"
    )?;
    for r in &rows {
        let mark = |ok: bool| if ok { ' ' } else { '!' };
        writeln!(
            text,
            "{:>9.4} {:>9.3} {:>10.4} {:>8.5} {:>9.1e} {:>9.4}{} {:>8.4} {:>9.4} {:>9.4}{} {:>8.4} {:>9.4}",
            r.period,
            r.gain_norm,
            r.h2_norm,
            r.closed_loop_radius,
            r.riccati_residual,
            r.step_cse,
            mark(r.step_completed),
            r.step_mse,
            r.step_ce,
            r.traj_cse,
            mark(r.traj_completed),
            r.traj_mse,
            r.traj_ce
        )?;
    }
    writeln!(
        text,
        "('!' marks a flight that lost control; its metrics cover the time flown.)"
    )?;
    let mut report = Report::new(text);
    report.write_json(
        ctx,
        "sweep.json",
        &json!({"experiment": "sweep", "saturation": ctx.saturation, "rows": rows}),
    )?;
    let csv_path = ctx.out_path("sweep.csv");
    let mut csv = String::from(
        "period,gain_norm,h2_norm,closed_loop_radius,riccati_residual,step_cse,step_mse,step_ce,step_completed,traj_cse,traj_mse,traj_ce,traj_completed\n",
    );
    for r in &rows {
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.period,
            r.gain_norm,
            r.h2_norm,
            r.closed_loop_radius,
            r.riccati_residual,
            r.step_cse,
            r.step_mse,
            r.step_ce,
            r.step_completed,
            r.traj_cse,
            r.traj_mse,
            r.traj_ce,
            r.traj_completed
        )?;
    }
    std::fs::write(&csv_path, csv)?;
    report.files.push(csv_path);
    if ctx.figures {
        let path = ctx.out_path("fig-3.4-3.7.png");
        super::figures::sweep_figure(&path, &rows)?;
        report.files.push(path);
    }
    Ok(report)
}

// ---------------------------------------------------------------- table-3.3

/// Table 3.3 flights: `[mission][rate]`.
pub fn table_3_3_flights(ctx: &Context) -> anyhow::Result<Vec<Vec<Flight>>> {
    let mut jobs = Vec::new();
    for name in TABLE_3_3_MISSIONS {
        let m = ctx.mission(name)?;
        for &r in &TABLE_3_3_RATES {
            jobs.push((
                m.clone(),
                ctx.settings(&m, ControllerSpec::Dlqr { rate_hz: r }),
            ));
        }
    }
    let flights = ctx.fly_all(&jobs)?;
    let mut out = Vec::new();
    let mut it = flights.into_iter();
    for _ in TABLE_3_3_MISSIONS {
        out.push(it.by_ref().take(TABLE_3_3_RATES.len()).collect());
    }
    Ok(out)
}

pub fn table_3_3(ctx: &Context) -> anyhow::Result<Report> {
    let grid = table_3_3_flights(ctx)?;
    let mut text = String::new();
    writeln!(
        text,
        "table-3.3: CSE, MSE, CE for circle, square, spiral (thesis Table 3.3), saturation {:?}",
        ctx.saturation
    )?;
    writeln!(
        text,
        "ratio = value / value at 1 kHz; diff = (ours - thesis) / thesis"
    )?;
    let mut rows_json = Vec::new();
    for (mi, name) in TABLE_3_3_MISSIONS.iter().enumerate() {
        writeln!(text, "\n{name}")?;
        write!(text, "{:<14}", "rate Hz")?;
        for r in TABLE_3_3_RATES {
            write!(text, " {r:>9}")?;
        }
        writeln!(text)?;
        for (ki, key) in ["CSE", "MSE", "CE"].iter().enumerate() {
            let ours: Vec<f64> = grid[mi]
                .iter()
                .map(|f| match ki {
                    0 => f.metrics.cse,
                    1 => f.metrics.mse,
                    _ => f.metrics.ce,
                })
                .collect();
            let thesis = THESIS_TABLE_3_3[mi][ki];
            let line = |label: &str, vals: &[f64], prec: usize| {
                let mut s = format!("{label:<14}");
                for v in vals {
                    s += &format!(" {v:>9.prec$}");
                }
                s
            };
            writeln!(text, "{}", line(&format!("{key} ours"), &ours, 4))?;
            writeln!(text, "{}", line(&format!("{key} thesis"), &thesis, 4))?;
            let ours_ratio: Vec<f64> = ours.iter().map(|v| v / ours[0]).collect();
            let thesis_ratio: Vec<f64> = thesis.iter().map(|v| v / thesis[0]).collect();
            writeln!(text, "{}", line(&format!("{key} ratio"), &ours_ratio, 3))?;
            writeln!(
                text,
                "{}",
                line(&format!("{key} th.ratio"), &thesis_ratio, 3)
            )?;
            let diffs: Vec<f64> = ours
                .iter()
                .zip(&thesis)
                .map(|(o, t)| rel_diff_percent(*o, *t))
                .collect();
            writeln!(text, "{}", line(&format!("{key} diff %"), &diffs, 1))?;
            rows_json.push(json!({
                "mission": name, "metric": key, "rates_hz": TABLE_3_3_RATES,
                "ours": ours, "thesis": thesis, "ours_ratio_to_1khz": ours_ratio,
                "thesis_ratio_to_1khz": thesis_ratio, "diff_percent": diffs,
            }));
        }
        for f in &grid[mi] {
            if !f.record.outcome.completed() {
                writeln!(text, "  {}: {}", f.label, super::output::outcome_text(f))?;
            }
        }
    }
    let mut report = Report::new(text);
    let json_path = ctx.out_path("table-3.3.json");
    let flights: Vec<_> = grid.iter().flatten().map(flight_entry).collect();
    write_json(
        &json_path,
        &json!({"experiment": "table-3.3", "saturation": ctx.saturation, "rows": rows_json, "flights": flights}),
    )?;
    report.files.push(json_path);
    if ctx.figures {
        for (mi, name) in TABLE_3_3_MISSIONS.iter().enumerate() {
            let path = ctx.out_path(&format!("table-3.3-{name}.png"));
            let mission = ctx.mission(name)?;
            super::figures::paths_figure(
                &path,
                &format!("Table 3.3: {name}"),
                &grid[mi],
                &mission,
            )?;
            report.files.push(path);
        }
    }
    Ok(report)
}

// ---------------------------------------------------------------- utilization

/// Worst-case execution time of the attitude controller in thesis Fig. 3.8, s.
pub const FIG_3_8_WCET: f64 = 0.5e-3;

/// Measured execution time of our control step.
#[derive(Debug, Clone, Serialize)]
pub struct MeasuredExec {
    pub rate_hz: f64,
    pub steps: usize,
    pub mean_s: f64,
    pub p99_s: f64,
    pub max_s: f64,
}

/// Time our control step in a 1 kHz flight of the five-waypoint mission.
pub fn measure_control_step(ctx: &Context) -> anyhow::Result<MeasuredExec> {
    let m = ctx.mission("five_waypoint")?;
    let s = ctx.settings(&m, ControllerSpec::Dlqr { rate_hz: 1000.0 });
    let f = super::flight::fly(&ctx.params, &m, &s, true)?;
    let mut e: Vec<f64> = f.record.holds.iter().map(|h| h.exec_time).collect();
    e.sort_by(f64::total_cmp);
    let n = e.len().max(1);
    Ok(MeasuredExec {
        rate_hz: 1000.0,
        steps: e.len(),
        mean_s: e.iter().sum::<f64>() / n as f64,
        p99_s: e.get((n * 99) / 100).copied().unwrap_or(0.0),
        max_s: e.last().copied().unwrap_or(0.0),
    })
}

pub fn utilization(ctx: &Context) -> anyhow::Result<Report> {
    let periods = sweep_periods(31);
    let measured = measure_control_step(ctx)?;
    let mut text = String::new();
    writeln!(
        text,
        "utilization: control-task CPU utilisation e/p (thesis Fig. 3.8, WCET 0.5 ms)"
    )?;
    writeln!(
        text,
        "our control step (DLQR law + saturation + anti-windup), measured over {} steps at 1 kHz: mean {:.3} us, p99 {:.3} us, max {:.3} us",
        measured.steps,
        measured.mean_s * 1e6,
        measured.p99_s * 1e6,
        measured.max_s * 1e6
    )?;
    writeln!(
        text,
        "{:>10} {:>14} {:>16}",
        "period s", "util (0.5 ms)", "util (ours,mean)"
    )?;
    let mut rows = Vec::new();
    for &p in &periods {
        let u_thesis = (FIG_3_8_WCET / p).min(1.0);
        let u_ours = measured.mean_s / p;
        writeln!(text, "{p:>10.4} {u_thesis:>14.4} {u_ours:>16.2e}")?;
        rows.push(json!({"period": p, "utilization_wcet_0_5ms": u_thesis, "utilization_measured_mean": u_ours}));
    }
    let mut report = Report::new(text);
    report.write_json(
        ctx,
        "utilization.json",
        &json!({"experiment": "utilization", "measured": measured, "rows": rows}),
    )?;
    if ctx.figures {
        let path = ctx.out_path("fig-3.8.png");
        super::figures::utilization_figure(&path, &periods, measured.mean_s)?;
        report.files.push(path);
    }
    Ok(report)
}
