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
use crate::model::dynamics::derivative;
use crate::model::linear::augmented_model;
use crate::model::{Input, PhysState};
use crate::sim::ode::{Dopri5, Tolerances};
use serde_json::{json, Value};
use std::hint::black_box;
use std::time::Instant;

/// Time `f` over enough repetitions to take about `budget` seconds; returns
/// seconds per call (median of 5 batches).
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
    batches.sort_by(f64::total_cmp);
    batches[2]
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
    let hold_ns = per_call(
        || {
            let f = |y: &PhysState| derivative(v, y, &u);
            black_box(ode.integrate(f, 0.0, 1e-3, black_box(x), |_| {}).ok());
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

    // Lockstep real-time factors: 20 s of the five-waypoint mission.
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
        let t = Instant::now();
        let f = fly(p, &m, &s, false)?;
        let wall = t.elapsed().as_secs_f64();
        rtf.insert(
            name.into(),
            json!({"sim_s": f.record.t_end, "wall_s": wall, "real_time_factor": f.record.t_end / wall,
                   "holds": f.record.holds.len(), "ode_steps": f.record.ode.accepted}),
        );
    }

    let mut quiet = ctx.clone();
    quiet.figures = false;
    quiet.progress = false;
    quiet.out_dir = std::env::temp_dir().join(format!("coreg-bench-{}", std::process::id()));
    let t = Instant::now();
    super::chapter3::table_3_3(&quiet)?;
    let table_3_3_s = t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&quiet.out_dir);

    Ok(json!({
        "machine": {"cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)},
        "plant_derivative_ns": derivative_ns,
        "hold_interval_1khz_ns": hold_ns,
        "discretise_and_dare": gain_costs,
        "gain_source_per_step_us": {"dare": dare_step_us, "fprb": fprb_step_us, "schedule": schedule_step_us,
                                    "schedule_build_ms": sched_build_ms, "schedule_points": SCHEDULE_POINTS},
        "lockstep_20s_five_waypoint": rtf,
        "experiment_table_3_3_wall_s": table_3_3_s,
        "saturation": ctx.saturation,
    }))
}
