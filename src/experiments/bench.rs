//! `coreg bench`: speed figures measured in one run on this machine (not
//! asserted anywhere: machines are shared and noisy). Ratios between
//! figures of the same run are the meaningful part.

use super::flight::{fly, ControllerSpec};
use super::runner::Context;
use crate::control::discretize::zoh;
use crate::control::gains::GainSourceKind;
use crate::control::gains::{
    DareEachStep, ForwardRiccati, GainSchedule, GainSource, SCHEDULE_POINTS,
};
use crate::control::riccati::solve_dare;
use crate::control::LqrCost;
use crate::model::dynamics::{derivative, HeldPlant};
use crate::model::linear::augmented_model;
use crate::model::{Input, PhysState};
use crate::sim::ode::{Dopri5, Tolerances};
use serde_json::{json, Value};
use std::hint::black_box;
use std::time::Instant;

/// Time `f` over enough repetitions to take about `budget` seconds; returns
/// seconds per call (best of 5 batches: on a shared machine the other loads
/// only ever add time, so the fastest batch is the closest to the code's own
/// cost, and comparable with the best-of-N flight times beside it).
fn per_call<F: FnMut()>(mut f: F, budget: f64) -> f64 {
    let t0 = Instant::now();
    f();
    let once = t0.elapsed().as_secs_f64().max(1e-9);
    let reps = ((budget / 5.0 / once) as usize).clamp(1, 10_000_000);
    let mut batches = Vec::with_capacity(5);
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        batches.push(t.elapsed().as_secs_f64() / reps as f64);
    }
    batches.into_iter().fold(f64::INFINITY, f64::min)
}

/// Run every benchmark; `quick` shortens the timing budgets.
pub fn run(ctx: &Context, quick: bool) -> anyhow::Result<Value> {
    let budget = if quick { 0.05 } else { 0.5 };
    let p = &ctx.params;
    let v = &p.vehicle;
    let mut x = PhysState::zeros();
    x[3] = 0.1;
    x[4] = -0.05;
    x[9] = 0.3;
    let u = Input::new(0.01, -0.01, 0.001, 0.2);

    let derivative_ns = per_call(
        || {
            black_box(derivative(v, black_box(&x), black_box(&u)));
        },
        budget,
    ) * 1e9;

    let mut ode = Dopri5::new(Tolerances::default());
    let plant = HeldPlant::new(v, &u);
    let hold_ns = per_call(
        || {
            let f = |y: &PhysState| plant.derivative(y);
            black_box(ode.integrate(f, 0.0, 1e-3, black_box(x), |_| {}).ok());
        },
        budget,
    ) * 1e9;

    // The plant limit: one bare DP5(4) step of the plant per 1 ms hold (7
    // derivative evaluations, no step control, sampling or controller).
    let plant_limit_ns = per_call(
        || {
            let f = |y: &PhysState| plant.derivative(y);
            black_box(ode.single_step(f, black_box(&x), 1e-3));
        },
        budget,
    ) * 1e9;

    let (a, b) = augmented_model(v);
    let cost = LqrCost::from_weights(&p.lqr);
    let mut gain_costs = serde_json::Map::new();
    for period in [1e-3, 1.0 / 30.0, 1.0] {
        let model = zoh(&a, &b, period)?;
        let zoh_us = per_call(
            || {
                black_box(zoh(&a, &b, black_box(period)).ok());
            },
            budget,
        ) * 1e6;
        let dare_us = per_call(
            || {
                black_box(solve_dare(black_box(&model), &cost).ok());
            },
            budget,
        ) * 1e6;
        gain_costs.insert(
            format!("T_d={period:.4}s"),
            json!({"zoh_us": zoh_us, "dare_us": dare_us}),
        );
    }

    // Per control step cost of each gain source, at a rate that wanders over
    // the co-regulation range (as the cyber controller makes it do).
    let rates: Vec<f64> = (0..64)
        .map(|i| 10f64.powf(3.0 * ((i * 37) % 64) as f64 / 63.0))
        .collect();
    let mut dare_src = DareEachStep::new(&a, &b, &cost);
    let mut fprb_src = ForwardRiccati::new(&a, &b, &cost, 1.0 / 30.0)?;
    let sched_build = Instant::now();
    let mut sched_src = GainSchedule::new(&a, &b, &cost, 1.0, 1000.0, SCHEDULE_POINTS)?;
    let sched_build_ms = sched_build.elapsed().as_secs_f64() * 1e3;
    let mut i = 0;
    let mut step_cost = |src: &mut dyn GainSource| {
        per_call(
            || {
                i = (i + 1) % rates.len();
                black_box(src.gain(1.0 / rates[i]).ok());
            },
            budget,
        ) * 1e6
    };
    let dare_step_us = step_cost(&mut dare_src);
    let fprb_step_us = step_cost(&mut fprb_src);
    let schedule_step_us = step_cost(&mut sched_src);

    // Lockstep real-time factors: 20 s of the five-waypoint mission, best of
    // `rounds` in this run.
    let rounds = if quick { 1 } else { 5 };
    let m = ctx.mission("five_waypoint")?;
    let mut rtf = serde_json::Map::new();
    let specs = [
        ("dlqr_1000hz", ControllerSpec::Dlqr { rate_hz: 1000.0 }),
        ("dlqr_50hz", ControllerSpec::Dlqr { rate_hz: 50.0 }),
        (
            "coreg_30hz_schedule",
            ControllerSpec::Coreg {
                rate_ref_hz: 30.0,
                gains: GainSourceKind::Schedule,
            },
        ),
        (
            "coreg_30hz_fprb",
            ControllerSpec::Coreg {
                rate_ref_hz: 30.0,
                gains: GainSourceKind::Fprb,
            },
        ),
        (
            "coreg_30hz_dare",
            ControllerSpec::Coreg {
                rate_ref_hz: 30.0,
                gains: GainSourceKind::Dare,
            },
        ),
    ];
    for (name, spec) in specs {
        if matches!(spec, ControllerSpec::Coreg { .. }) && p.cyber.is_none() {
            continue;
        }
        let mut s = ctx.settings(&m, spec);
        s.duration = 20.0;
        let mut best = None;
        for _ in 0..rounds {
            let t = Instant::now();
            let f = fly(p, &m, &s, false)?;
            let wall = t.elapsed().as_secs_f64();
            if best.as_ref().is_none_or(|(w, _)| wall < *w) {
                best = Some((wall, f));
            }
        }
        let Some((wall, f)) = best else { continue };
        rtf.insert(
            name.into(),
            json!({"sim_s": f.record.t_end, "wall_s": wall, "real_time_factor": f.record.t_end / wall,
                   "holds": f.record.holds.len(), "ode_steps": f.record.ode.accepted}),
        );
    }

    #[cfg(feature = "telemetry")]
    let logging = logging_cost(ctx, &m, if quick { 1 } else { 5 })?;
    #[cfg(not(feature = "telemetry"))]
    let logging = Value::Null;

    // The whole 1 kHz flight per simulated second against 1000 bare steps.
    let lockstep_vs_limit = rtf
        .get("dlqr_1000hz")
        .and_then(|r| Some(r["wall_s"].as_f64()? / r["sim_s"].as_f64()?))
        .map_or(f64::NAN, |wall_per_sim_s| {
            wall_per_sim_s / (1000.0 * plant_limit_ns * 1e-9)
        });

    let batched = batched_flights(ctx, if quick { 1 } else { 3 })?;

    let mut quiet = ctx.clone();
    quiet.figures = false;
    quiet.progress = false;
    quiet.out_dir = std::env::temp_dir().join(format!("coreg-bench-{}", std::process::id()));
    let t = Instant::now();
    super::chapter3::table_3_3(&quiet)?;
    let table_3_3_s = t.elapsed().as_secs_f64();
    // Best-effort cleanup of a scratch path (absent is fine).
    let _ = std::fs::remove_dir_all(&quiet.out_dir);

    Ok(json!({
        "machine": {"cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)},
        "plant_derivative_ns": derivative_ns,
        "hold_interval_1khz_ns": hold_ns,
        "plant_limit": {"dp5_step_ns": plant_limit_ns, "real_time_factor_1khz": 1e6 / plant_limit_ns},
        "lockstep_1khz_vs_limit": lockstep_vs_limit,
        "discretise_and_dare": gain_costs,
        "gain_source_per_step_us": {"dare": dare_step_us, "fprb": fprb_step_us, "schedule": schedule_step_us,
                                    "schedule_build_ms": sched_build_ms, "schedule_points": SCHEDULE_POINTS},
        "lockstep_20s_five_waypoint": rtf,
        "logging_cost_lockstep": logging,
        "experiment_table_3_3_wall_s": table_3_3_s,
        "batched_flights": batched,
        "saturation": ctx.saturation,
    }))
}

/// Batched flights: the table-3.3 flights (3 missions x 6 rates) twice
/// over, flown by the experiment runner on one worker and on every core,
/// best of `rounds` each. `speedup` is flights/s on all cores over one;
/// `core_utilisation` is the process CPU time over wall time x workers.
fn batched_flights(ctx: &Context, rounds: usize) -> anyhow::Result<Value> {
    use super::chapter3::{TABLE_3_3_MISSIONS, TABLE_3_3_RATES};
    let mut jobs = Vec::new();
    for _ in 0..2 {
        for name in TABLE_3_3_MISSIONS {
            let m = ctx.mission(name)?;
            for &r in &TABLE_3_3_RATES {
                let s = ctx.settings(&m, ControllerSpec::Dlqr { rate_hz: r });
                jobs.push((m.clone(), s));
            }
        }
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut out = serde_json::Map::new();
    let mut first: Option<Vec<u64>> = None;
    let mut flights_per_s = Vec::new();
    for workers in [1, cores] {
        let (mut wall, mut cpu) = (f64::INFINITY, f64::NAN);
        for _ in 0..rounds.max(1) {
            let (t, c) = (Instant::now(), process_cpu_s());
            let flights =
                super::runner::fly_all_on(&ctx.params, &jobs, false, None, Some(workers))?;
            let (w, c) = (t.elapsed().as_secs_f64(), process_cpu_s() - c);
            // Same flights, same order, whatever the number of workers.
            let bits: Vec<u64> = flights.iter().map(|f| f.metrics.cse.to_bits()).collect();
            anyhow::ensure!(
                first.get_or_insert_with(|| bits.clone()) == &bits,
                "bench: batched flights differ between worker counts"
            );
            if w < wall {
                (wall, cpu) = (w, c);
            }
        }
        let fps = jobs.len() as f64 / wall;
        flights_per_s.push(fps);
        out.insert(
            format!("workers_{workers}"),
            json!({"workers": workers, "wall_s": wall, "flights_per_s": fps,
                   "core_utilisation": cpu / (wall * workers as f64)}),
        );
    }
    out.insert("flights".into(), json!(jobs.len()));
    out.insert("rounds".into(), json!(rounds));
    out.insert("speedup".into(), json!(flights_per_s[1] / flights_per_s[0]));
    Ok(Value::Object(out))
}

/// CPU time of the whole process so far (every thread), s.
fn process_cpu_s() -> f64 {
    crate::os::cpu::process_times().map_or(f64::NAN, |(u, s)| u + s)
}

/// Logging cost: the lockstep wall time of the five-waypoint
/// mission flown with telemetry to an `.rrd` file (default decimation)
/// against the same flight without, alternated `rounds` times in this run
/// (best of each), for a 20 s and a 200 s flight.
///
/// `ratio_on_off` is the lockstep slowdown, opening and finishing the file
/// included. Opening and finishing cost the same however long the flight,
/// so the two lengths separate that fixed cost from the marginal one:
/// `marginal_ratio` is the extra wall time per simulated second (200 s
/// minus 20 s flight) over the flight's own. `logging_cpu_per_sim_s` is the
/// extra CPU time (all threads) per simulated second, i.e. the share of one
/// core logging takes at real time.
#[cfg(feature = "telemetry")]
pub fn logging_cost(
    ctx: &Context,
    m: &crate::guidance::mission::Mission,
    rounds: usize,
) -> anyhow::Result<Value> {
    let p = &ctx.params;
    let dir = std::env::temp_dir().join(format!("coreg-bench-rrd-{}", std::process::id()));
    let mut specs = vec![("dlqr_1000hz", ControllerSpec::Dlqr { rate_hz: 1000.0 })];
    if p.cyber.is_some() {
        specs.push((
            "coreg_30hz_schedule",
            ControllerSpec::Coreg {
                rate_ref_hz: 30.0,
                gains: GainSourceKind::Schedule,
            },
        ));
    }
    let mut out = serde_json::Map::new();
    for (name, spec) in specs {
        let short = logging_cost_of(ctx, m, &spec, 20.0, rounds, &dir)?;
        let long = logging_cost_of(ctx, m, &spec, 200.0, rounds, &dir)?;
        let extra = |v: &Value| {
            v["on_wall_s"].as_f64().unwrap_or(f64::NAN)
                - v["off_wall_s"].as_f64().unwrap_or(f64::NAN)
        };
        let off = |v: &Value| v["off_wall_s"].as_f64().unwrap_or(f64::NAN);
        let marginal = (extra(&long) - extra(&short)) / (off(&long) - off(&short));
        let fixed = extra(&short) - marginal * off(&short);
        out.insert(
            name.into(),
            json!({"flight_20s": short, "flight_200s": long,
                   "marginal_ratio": marginal, "fixed_cost_s": fixed}),
        );
    }
    // Best-effort cleanup of a scratch path (absent is fine).
    let _ = std::fs::remove_dir_all(&dir);
    let rates = crate::telemetry::Rates::default();
    Ok(json!({"rounds": rounds,
              "decimation": {"plots_hz": rates.plots_hz, "pose_hz": rates.pose_hz, "path_hz": rates.path_hz},
              "flights": out}))
}

/// One flight length of [`logging_cost`].
#[cfg(feature = "telemetry")]
fn logging_cost_of(
    ctx: &Context,
    m: &crate::guidance::mission::Mission,
    spec: &ControllerSpec,
    duration: f64,
    rounds: usize,
    dir: &std::path::Path,
) -> anyhow::Result<Value> {
    use crate::telemetry::{cli::flight_info, start_for_flight, TelemetryArgs};
    let p = &ctx.params;
    let rrd = dir.join("bench.rrd");
    let mut s = ctx.settings(m, spec.clone());
    s.duration = duration;
    let info = flight_info(p, m, &s);
    let args = TelemetryArgs {
        rrd: Some(rrd.clone()),
        ..TelemetryArgs::default()
    };
    let (mut off, mut on) = ((f64::INFINITY, 0.0), (f64::INFINITY, 0.0));
    let mut phases = json!(null);
    let (mut dropped, mut sim_s) = (0, 0.0);
    for _ in 0..rounds.max(1) {
        let (t, c) = (Instant::now(), process_cpu_s());
        let f = fly(p, m, &s, false)?;
        let (wall, cpu) = (t.elapsed().as_secs_f64(), process_cpu_s() - c);
        sim_s = f.record.t_end;
        if wall < off.0 {
            off = (wall, cpu);
        }

        let (t, c) = (Instant::now(), process_cpu_s());
        let mut logger = start_for_flight(&args, "bench", None, &info)?
            .ok_or_else(|| anyhow::anyhow!("bench: the file sink did not start"))?;
        let opened = t.elapsed().as_secs_f64();
        let flight = super::flight::fly_observed(p, m, &s, false, Some(&mut logger))?;
        let flown = t.elapsed().as_secs_f64();
        let (feed, _) = logger.finish()?;
        let (wall, cpu) = (t.elapsed().as_secs_f64(), process_cpu_s() - c);
        anyhow::ensure!(
            flight.record.t_end == sim_s,
            "bench: the logged flight differs"
        );
        if wall < on.0 {
            on = (wall, cpu);
            dropped = feed.dropped;
            phases =
                json!({"open_s": opened, "flight_s": flown - opened, "finish_s": wall - flown});
        }
    }
    let rrd_bytes = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
    Ok(json!({
        "sim_s": sim_s,
        "off_wall_s": off.0, "on_wall_s": on.0,
        "off_real_time_factor": sim_s / off.0, "on_real_time_factor": sim_s / on.0,
        "ratio_on_off": on.0 / off.0,
        "on_phases": phases,
        "off_cpu_s": off.1, "on_cpu_s": on.1,
        "logging_cpu_per_sim_s": (on.1 - off.1) / sim_s,
        "dropped": dropped, "rrd_bytes": rrd_bytes,
    }))
}
