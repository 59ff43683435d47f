//! Thesis Chapter 4 reproductions: `table-4.2` (with measured savings),
//! `fig-4.2`, `fig-4.3` and the `stability` report.

use super::flight::{ControllerSpec, Flight};
use super::runner::{fly_all_observed, Context, Report};
use crate::control::analysis::{closed_loop_h2, spectral_radius};
use crate::control::discretize::zoh;
use crate::control::gains::GainSourceKind;
use crate::control::riccati::solve_dare;
use crate::control::LqrCost;
use crate::guidance::mission::Mission;
use crate::model::linear::augmented_model;
use crate::model::position;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;

/// Column order of Table 4.2.
pub const TABLE_4_2_COLUMNS: [&str; 7] = ["TE", "MSE", "PSE", "CE", "CR", "PWR", "MXP"];

/// Thesis Table 4.2 rows (label, step values, trajectory values), transcribed
/// from the thesis text. CR is absolute; the others are normalised by their
/// column minimum.
pub const THESIS_TABLE_4_2: [(&str, [f64; 7], [f64; 7]); 5] = [
    (
        "DLQR @ 1 kHz",
        [1.0000, 1.0000, 4.1315, 1.4468, 1.000, 1.0001, 1.1184],
        [1.0000, 1.0000, 1.6058, 1.0000, 1.0000, 1.0000, 1.0000],
    ),
    (
        "DLQR @ 50 Hz",
        [1.0288, 1.0282, 4.0527, 1.4468, 0.0500, 1.0002, 1.1216],
        [2.0346, 2.0276, 1.3732, 4.4964, 0.0500, 1.0233, 1.2035],
    ),
    (
        "Co-Reg @ 30 Hz",
        [1.7404, 1.8415, 1.0000, 1.0000, 0.0307, 1.0009, 1.0036],
        [3.1404, 1.4259, 1.0058, 5.4015, 0.0340, 1.0415, 1.0777],
    ),
    (
        "Co-Reg @ 15 Hz",
        [1.9038, 1.8863, 1.0238, 1.0213, 0.0157, 1.0012, 1.0000],
        [4.6199, 2.2813, 1.0000, 9.8102, 0.0194, 1.0638, 1.1762],
    ),
    (
        "DLQR @ 5 Hz",
        [1.2404, 1.2742, 4.0582, 1.6383, 0.0050, 1.0000, 1.1477],
        [2.3715, 2.3130, 1.4728, 5.6715, 0.0050, 1.2089, 1.2445],
    ),
];

/// Missions of Table 4.2: the unit step and the trajectory of Fig. 4.3 (the
/// thesis does not list it; we use our five-waypoint mission).
pub const TABLE_4_2_MISSIONS: [&str; 2] = ["step", "five_waypoint"];

fn table_controllers(gains: GainSourceKind) -> Vec<ControllerSpec> {
    vec![
        ControllerSpec::Dlqr { rate_hz: 1000.0 },
        ControllerSpec::Dlqr { rate_hz: 50.0 },
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains,
        },
        ControllerSpec::Coreg {
            rate_ref_hz: 15.0,
            gains,
        },
        ControllerSpec::Dlqr { rate_hz: 5.0 },
    ]
}

/// Raw (not normalised) Table 4.2 columns of a flight.
pub fn table_columns(f: &Flight) -> [f64; 7] {
    let m = &f.metrics;
    [m.te, m.mse, m.pse, m.ce, m.cr, m.pwr, m.mxp]
}

/// Normalise every column but CR by its minimum over the rows (as Table 4.2).
pub fn normalise_by_column_min(rows: &[[f64; 7]]) -> Vec<[f64; 7]> {
    let mut mins = [f64::INFINITY; 7];
    for r in rows {
        for (j, v) in r.iter().enumerate() {
            if v.is_finite() {
                mins[j] = mins[j].min(*v);
            }
        }
    }
    rows.iter()
        .map(|r| {
            let mut out = *r;
            for j in 0..7 {
                if j != 4 {
                    out[j] = r[j] / mins[j];
                }
            }
            out
        })
        .collect()
}

/// PSE (eq. 4.3) with `X_p,j,max` read as the largest `|X_p,j|` of the flight
/// itself ([`crate::metrics::pse`]: the second reading, reported beside the
/// primary envelope one).
pub fn pse_flight_maxima(f: &Flight, params: &crate::model::Params) -> f64 {
    crate::metrics::pse::pse_flight_maxima(
        &f.record,
        &params.vehicle,
        &crate::metrics::MetricConfig::default(),
    )
}

/// The MXP claim against both baselines of one mission's Table 4.2 flights
/// (`flights` in the order of [`table_4_2_flights`]): the saving of
/// co-regulation at 30 Hz, `1 - MXP(co-reg) / MXP(DLQR)`, against DLQR at
/// 1 kHz (the thesis's comparison) and against DLQR at co-regulation's own
/// measured average rate (the last row). A saving against the first that
/// vanishes against the second is an effect of the lower rate, not of
/// co-regulation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MxpClaim {
    pub saving_vs_1khz: f64,
    pub saving_vs_equal_rate: f64,
    pub equal_rate_hz: f64,
}

pub fn mxp_claim(flights: &[Flight]) -> Option<MxpClaim> {
    let (dlqr_1k, coreg, equal) = (flights.first()?, flights.get(2)?, flights.get(5)?);
    Some(MxpClaim {
        saving_vs_1khz: 1.0 - coreg.metrics.mxp / dlqr_1k.metrics.mxp,
        saving_vs_equal_rate: 1.0 - coreg.metrics.mxp / equal.metrics.mxp,
        equal_rate_hz: savings_of(equal).mean_rate_hz,
    })
}

/// Measured work of one flight (issue: "count what is saved").
#[derive(Debug, Clone, Serialize)]
pub struct Savings {
    pub label: String,
    pub mission: String,
    pub control_evaluations: u64,
    pub dare_solves: u64,
    pub riccati_steps: u64,
    pub schedule_lookups: u64,
    pub discretisations: u64,
    /// Monotonic-clock time inside the control step over the flight, s.
    pub control_cpu_time_s: f64,
    /// Average sampling rate over the flight, Hz.
    pub mean_rate_hz: f64,
}

pub fn savings_of(f: &Flight) -> Savings {
    let c = f.record.counters;
    Savings {
        label: f.label.clone(),
        mission: f.settings.mission.clone(),
        control_evaluations: c.evaluations,
        dare_solves: c.dare_solves,
        riccati_steps: c.riccati_steps,
        schedule_lookups: c.schedule_lookups,
        discretisations: c.discretisations,
        control_cpu_time_s: f.record.holds.iter().map(|h| h.exec_time).sum(),
        mean_rate_hz: f.record.holds.len() as f64 / f.record.t_end.max(1e-12),
    }
}

/// The Table 4.2 flights `[mission][row]`; the last row of each mission is
/// the fair second baseline: a fixed-rate DLQR at the average rate the
/// 30 Hz co-regulation actually ran at on that mission.
pub fn table_4_2_flights(ctx: &Context, gains: GainSourceKind) -> anyhow::Result<Vec<Vec<Flight>>> {
    TABLE_4_2_MISSIONS
        .iter()
        .map(|name| table_4_2_mission_flights(ctx, gains, name))
        .collect()
}

/// The rows of Table 4.2 for one mission: the five thesis controllers, then
/// DLQR at co-regulation's average rate.
pub fn table_4_2_mission_flights(
    ctx: &Context,
    gains: GainSourceKind,
    name: &str,
) -> anyhow::Result<Vec<Flight>> {
    let m = ctx.mission(name)?;
    let jobs: Vec<_> = table_controllers(gains)
        .into_iter()
        .map(|c| (m.clone(), ctx.settings(&m, c)))
        .collect();
    let mut flights = ctx.fly_all(&jobs)?;
    let avg = savings_of(&flights[2]).mean_rate_hz.clamp(1.0, 1000.0);
    let extra = vec![(
        m.clone(),
        ctx.settings(&m, ControllerSpec::Dlqr { rate_hz: avg }),
    )];
    flights.extend(fly_all_observed(
        &ctx.params,
        &extra,
        false,
        ctx.observer_factory(),
    )?);
    Ok(flights)
}

pub fn table_4_2(ctx: &Context, gains: GainSourceKind) -> anyhow::Result<Report> {
    let grid = table_4_2_flights(ctx, gains)?;
    let mut text = String::new();
    writeln!(
        text,
        "table-4.2: co-regulation vs DLQR (thesis Table 4.2), gain source {gains:?}, saturation {:?}",
        ctx.saturation
    )?;
    writeln!(text, "columns normalised by their minimum over the five thesis rows (CR absolute); 'th' = thesis, 'd%' = (ours - th) / th")?;
    let mut json_rows = Vec::new();
    let mut mxp_claims = Vec::new();
    for (mi, name) in TABLE_4_2_MISSIONS.iter().enumerate() {
        let flights = &grid[mi];
        let raw: Vec<[f64; 7]> = flights.iter().map(table_columns).collect();
        // Normalise over the five thesis rows only, then the extra row by the same minima.
        let norm5 = normalise_by_column_min(&raw[..5]);
        let mut mins = [0.0; 7];
        for j in 0..7 {
            mins[j] = raw[..5]
                .iter()
                .map(|r| r[j])
                .filter(|v| v.is_finite())
                .fold(f64::INFINITY, f64::min);
        }
        let mut extra = raw[5];
        for j in 0..7 {
            if j != 4 {
                extra[j] /= mins[j];
            }
        }
        // The second reading of X_p,j,max (eq. 4.3): each flight's own state
        // maxima, normalised by its minimum over the five thesis rows.
        let own: Vec<f64> = flights[..5]
            .iter()
            .map(|f| pse_flight_maxima(f, &ctx.params))
            .collect();
        let own_min = own
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        writeln!(
            text,
            "\n{} ({})",
            if mi == 0 { "Step" } else { "Trajectory" },
            name
        )?;
        write!(text, "{:<30}", "controller")?;
        for c in TABLE_4_2_COLUMNS {
            write!(text, " {c:>8} {:>8} {:>6}", "th", "d%")?;
        }
        writeln!(text)?;
        for (ri, f) in flights.iter().enumerate() {
            let ours = if ri < 5 { norm5[ri] } else { extra };
            let thesis = if ri < 5 {
                Some(if mi == 0 {
                    THESIS_TABLE_4_2[ri].1
                } else {
                    THESIS_TABLE_4_2[ri].2
                })
            } else {
                None
            };
            let label = if ri < 5 {
                f.label.clone()
            } else {
                format!("{} (avg of co-reg 30)", f.label)
            };
            write!(text, "{label:<30}")?;
            for j in 0..7 {
                match thesis {
                    Some(t) => write!(
                        text,
                        " {:>8.4} {:>8.4} {:>6.0}",
                        ours[j],
                        t[j],
                        super::runner::rel_diff_percent(ours[j], t[j])
                    )?,
                    None => write!(text, " {:>8.4} {:>8} {:>6}", ours[j], "-", "-")?,
                }
            }
            writeln!(text)?;
            if !f.record.outcome.completed() {
                writeln!(text, "    {}", super::output::outcome_text(f))?;
            }
            let pse_fm = pse_flight_maxima(f, &ctx.params);
            json_rows.push(json!({
                "mission": name, "controller": label, "metrics": f.metrics, "normalised": ours, "raw": raw[ri],
                "PSE_flight_maxima": pse_fm, "PSE_flight_maxima_normalised": pse_fm / own_min,
                "thesis": thesis, "outcome": f.record.outcome, "savings": savings_of(f),
            }));
        }
        write!(
            text,
            "\n  PSE with X_p,j,max = each flight's own max |X_p,j| (second reading of eq. 4.3, normalised by the minimum):"
        )?;
        for (f, v) in flights[..5].iter().zip(&own) {
            write!(text, "  {} {:.4}", f.label, v / own_min)?;
        }
        writeln!(text)?;
        if let Some(c) = mxp_claim(flights) {
            writeln!(
                text,
                "  MXP claim (thesis: co-reg @ 30 Hz about 12 % below DLQR @ 1 kHz): {:+.1} % vs DLQR @ 1 kHz, {:+.1} % vs DLQR @ {:.2} Hz (co-regulation's own average rate){}",
                100.0 * c.saving_vs_1khz,
                100.0 * c.saving_vs_equal_rate,
                c.equal_rate_hz,
                if c.saving_vs_1khz > 0.0 && c.saving_vs_equal_rate <= 0.0 {
                    ": the saving is an effect of the lower rate, not of co-regulation"
                } else {
                    ""
                }
            )?;
            mxp_claims.push(json!({"mission": name, "claim": c}));
        }
        // Measured savings: DLQR @ 1 kHz against co-regulation @ 30 Hz.
        writeln!(
            text,
            "\n  measured work on {name} (counted, and timed with a monotonic clock):"
        )?;
        writeln!(
            text,
            "  {:<30} {:>10} {:>8} {:>9} {:>9} {:>8} {:>12} {:>10}",
            "controller",
            "law evals",
            "DARE",
            "Riccati",
            "lookups",
            "expm",
            "ctrl CPU ms",
            "mean Hz"
        )?;
        for f in flights {
            let s = savings_of(f);
            writeln!(
                text,
                "  {:<30} {:>10} {:>8} {:>9} {:>9} {:>8} {:>12.3} {:>10.2}",
                s.label,
                s.control_evaluations,
                s.dare_solves,
                s.riccati_steps,
                s.schedule_lookups,
                s.discretisations,
                s.control_cpu_time_s * 1e3,
                s.mean_rate_hz
            )?;
        }
        let (a, b) = (savings_of(&flights[0]), savings_of(&flights[2]));
        writeln!(
            text,
            "  co-reg @ 30 Hz vs DLQR @ 1 kHz: {:.1}x fewer control-law evaluations, {:.1}x less control CPU time",
            a.control_evaluations as f64 / b.control_evaluations.max(1) as f64,
            a.control_cpu_time_s / b.control_cpu_time_s.max(1e-12)
        )?;
    }
    let mut report = Report::new(text);
    report.write_json(ctx, "table-4.2.json", &json!({"experiment": "table-4.2", "gain_source": gains, "saturation": ctx.saturation, "columns": TABLE_4_2_COLUMNS, "pse_normalisations": ["envelope (PSE, primary)", "flight_maxima (PSE_flight_maxima)"], "rows": json_rows, "mxp_claim": mxp_claims}))?;
    Ok(report)
}

/// Controllers of Figs. 4.2 and 4.3.
fn fig_controllers(gains: GainSourceKind) -> Vec<ControllerSpec> {
    vec![
        ControllerSpec::Dlqr { rate_hz: 50.0 },
        ControllerSpec::Dlqr { rate_hz: 5.0 },
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains,
        },
    ]
}

pub fn fig_4_2(ctx: &Context, gains: GainSourceKind) -> anyhow::Result<Report> {
    fig_4_x(ctx, gains, "step", "fig-4.2")
}

pub fn fig_4_3(ctx: &Context, gains: GainSourceKind) -> anyhow::Result<Report> {
    fig_4_x(ctx, gains, "five_waypoint", "fig-4.3")
}

fn fig_4_x(
    ctx: &Context,
    gains: GainSourceKind,
    mission: &str,
    name: &str,
) -> anyhow::Result<Report> {
    let m = ctx.mission(mission)?;
    let jobs: Vec<_> = fig_controllers(gains)
        .into_iter()
        .map(|c| (m.clone(), ctx.settings(&m, c)))
        .collect();
    let flights = ctx.fly_all(&jobs)?;
    let mut text = String::new();
    writeln!(
        text,
        "{name}: {mission} under DLQR 50 Hz, DLQR 5 Hz, co-regulation 30 Hz ({gains:?})"
    )?;
    super::chapter3::metrics_table(&mut text, &flights)?;
    let mut report = Report::new(text);
    if ctx.figures {
        let path = ctx.out_path(&format!("{name}.png"));
        super::figures::time_response_figure(&path, name, &flights, mission == "step")?;
        report.files.push(path);
    }
    Ok(report)
}

// ---------------------------------------------------------------- stability

/// One rate of the stability report.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityRow {
    pub rate_hz: f64,
    pub closed_loop_radius: f64,
    pub h2_norm: f64,
    pub step_converges: bool,
    pub trajectory_converges: bool,
}

/// Final position within this distance of the last waypoint counts as converged, m.
pub const CONVERGENCE_RADIUS: f64 = 0.05;

fn converged(f: &Flight, mission: &Mission) -> bool {
    let goal = mission
        .waypoints
        .last()
        .map(|w| w.position)
        .unwrap_or_default();
    f.record.outcome.completed()
        && (position(&f.record.final_state) - goal).norm() < CONVERGENCE_RADIUS
}

/// Stability over a log grid of `n` rates from 1 Hz to 1 kHz.
pub fn stability_rows(ctx: &Context, n: usize) -> anyhow::Result<Vec<StabilityRow>> {
    let rates: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(3.0 * i as f64 / (n - 1) as f64))
        .collect();
    let (a, b) = augmented_model(&ctx.params.vehicle);
    let cost = LqrCost::from_weights(&ctx.params.lqr);
    let step = ctx.mission("step")?;
    let traj = ctx.mission("five_waypoint")?;
    let mut jobs = Vec::new();
    for &r in &rates {
        jobs.push((
            step.clone(),
            ctx.settings(&step, ControllerSpec::Dlqr { rate_hz: r }),
        ));
        jobs.push((
            traj.clone(),
            ctx.settings(&traj, ControllerSpec::Dlqr { rate_hz: r }),
        ));
    }
    let flights = ctx.fly_all(&jobs)?;
    let mut rows = Vec::new();
    for (i, &r) in rates.iter().enumerate() {
        let model = zoh(&a, &b, 1.0 / r)?;
        let sol = solve_dare(&model, &cost)?;
        rows.push(StabilityRow {
            rate_hz: r,
            closed_loop_radius: spectral_radius(&(model.phi - model.gamma * sol.k)),
            h2_norm: closed_loop_h2(&model, &sol.k),
            step_converges: converged(&flights[2 * i], &step),
            trajectory_converges: converged(&flights[2 * i + 1], &traj),
        });
    }
    Ok(rows)
}

/// The lowest rate from which every faster grid rate converges on both missions.
pub fn lowest_converging_rate(rows: &[StabilityRow]) -> Option<f64> {
    let mut lowest = None;
    for r in rows.iter().rev() {
        if r.step_converges && r.trajectory_converges {
            lowest = Some(r.rate_hz);
        } else {
            break;
        }
    }
    lowest
}

pub fn stability(ctx: &Context) -> anyhow::Result<Report> {
    let rows = stability_rows(ctx, 31)?;
    let mut text = String::new();
    writeln!(
        text,
        "stability: discretised closed loop and nonlinear convergence (final position within {CONVERGENCE_RADIUS} m), saturation {:?}",
        ctx.saturation
    )?;
    writeln!(
        text,
        "{:>9} {:>10} {:>11} {:>6} {:>6}",
        "rate Hz", "rho(Acl)", "H2", "step", "traj"
    )?;
    for r in &rows {
        writeln!(
            text,
            "{:>9.3} {:>10.6} {:>11.4} {:>6} {:>6}",
            r.rate_hz,
            r.closed_loop_radius,
            r.h2_norm,
            if r.step_converges { "yes" } else { "no" },
            if r.trajectory_converges { "yes" } else { "no" }
        )?;
    }
    let lowest = lowest_converging_rate(&rows);
    match lowest {
        Some(r) => writeln!(
            text,
            "lowest rate from which every faster grid rate converges on both: {r:.3} Hz"
        )?,
        None => writeln!(text, "no grid rate converges on both missions")?,
    }
    let mut report = Report::new(text);
    report.write_json(ctx, "stability.json", &json!({"experiment": "stability", "saturation": ctx.saturation, "rows": rows, "lowest_converging_rate_hz": lowest}))?;
    Ok(report)
}
