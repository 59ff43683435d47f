//! Trajectory tracking and the rate planner (thesis 5.5.2).

use coreg::control::gains::GainSourceKind;
use coreg::control::physical::{FeedbackLaw, FixedRateDlqr, HoverFeedforward};
use coreg::experiments::flight::{fly, ControllerSpec, FlightSettings, ReferenceMode};
use coreg::experiments::runner::Context;
use coreg::experiments::tracking::{converged, settings_for, trajectory_timing};
use coreg::guidance::lspb::SegmentKind;
use coreg::guidance::mission::Mission;
use coreg::guidance::rate_plan::{RatePlan, RatePlanConfig};
use coreg::guidance::trajectory::{
    plan_mission, TrajectoryReference, TrajectoryTiming, FF_WINDOW_S,
};
use coreg::guidance::{Reference, ReferenceSource};
use coreg::model::{Params, PhysState, Vec3};
use nalgebra::SVector;
use std::path::Path;

const CH5: [&str; 4] = [
    "ch5_1_gentle_turn",
    "ch5_2_right_angles",
    "ch5_3_hairpin_climb",
    "ch5_4_climbing_zigzag",
];

fn params() -> Params {
    Params::load(Path::new("params/hummingbird.toml")).unwrap()
}

fn ctx() -> Context {
    Context::new(
        params(),
        Path::new("missions"),
        Path::new("/tmp/coreg-tracking-test"),
    )
}

fn mission(name: &str) -> Mission {
    Mission::load(&Path::new("missions").join(format!("{name}.toml"))).unwrap()
}

#[test]
fn reference_is_the_lspb_sample_and_holds_the_end() {
    let p = params();
    let m = mission("ch5_3_hairpin_climb");
    let mut r =
        TrajectoryReference::new(&m, &p.vehicle, TrajectoryTiming::Total(4.0), false).unwrap();
    let traj = r.trajectory().clone();
    let x = PhysState::zeros();
    let h = 0.5 * FF_WINDOW_S;
    let mut checked_acc = 0;
    // Irregular instants (as co-regulation's are), through the end.
    let mut t = 0.0;
    while t < traj.duration() + 1.0 {
        let (pos, vel, acc) = traj.sample(t);
        let rf = r.at(t, &x);
        assert_eq!(rf.position, pos, "t = {t}");
        assert_eq!(rf.velocity, vel, "t = {t}");
        // The feed-forward is the window mean; inside one segment it is a(t).
        let same = match (traj.segment_at(t - h), traj.segment_at(t + h)) {
            (Some(a), Some(b)) => a.t0 == b.t0,
            _ => false,
        };
        if same {
            assert!((rf.acceleration - acc).norm() < 1e-9, "t = {t}");
            checked_acc += 1;
        }
        // The metric line is parallel to the current leg through the reference.
        let (q0, q1) = r.leg_at(t);
        let l = rf.position - rf.leg_start;
        assert!((l - (q1 - q0)).norm() < 1e-12);
        t += 0.0137 + 0.011 * (t * 7.3).sin().abs();
    }
    assert!(checked_acc > 50, "{checked_acc}");
    let end = m.waypoints.last().unwrap().position;
    for dt in [0.0, 0.2, 5.0] {
        let rf = r.at(traj.duration() + dt, &x);
        assert!((rf.position - end).norm() < 1e-9);
        assert_eq!(rf.velocity, Vec3::zeros());
        // The window mean reaches zero half a window after the end.
        if dt > h {
            assert_eq!(rf.acceleration, Vec3::zeros());
        }
        assert_eq!(rf.waypoint, m.waypoints.len() - 1);
    }
}

/// The law as it was before the feed-forward: `u = -K e`, `e` the state
/// minus (position, velocity) reference, with the integrators.
fn old_law(k: &coreg::control::Gain, law: &FeedbackLaw, x: &PhysState, r: &Reference) -> [f64; 4] {
    let mut e = SVector::<f64, 15>::zeros();
    for i in 0..12 {
        e[i] = x[i];
    }
    for i in 0..3 {
        e[i] -= r.position[i];
        e[6 + i] -= r.velocity[i];
        e[12 + i] = law.integrator[i];
    }
    let u = -(k * e);
    [u[0], u[1], u[2], u[3]]
}

#[test]
fn zero_acceleration_law_is_bit_identical() {
    let p = params();
    let dlqr = FixedRateDlqr::design(&p, 0.02).unwrap();
    let mut law = FeedbackLaw::for_vehicle(&p);
    assert!(law.feedforward.is_some());
    law.integrator = Vec3::new(0.03, -0.2, 0.11);
    for s in 0..20 {
        let f = s as f64;
        let x = PhysState::from_fn(|i, _| ((i as f64 + 1.0) * (f + 0.7)).sin() * 0.3);
        let mut r = Reference::hold(Vec3::new(f.cos(), 0.5 * f.sin(), 1.0));
        r.leg_start = Vec3::new(0.1, 0.2, 0.3);
        if s % 2 == 1 {
            // A moving reference with zero acceleration (linear segment,
            // autopilot carrot): also unchanged.
            r.velocity = Vec3::new(0.4 * f.sin(), -0.3, 0.1 * f);
        }
        let u = law.input(&dlqr.gain, &x, &r);
        let old = old_law(&dlqr.gain, &law, &x, &r);
        for i in 0..4 {
            assert_eq!(u[i].to_bits(), old[i].to_bits(), "sample {s} input {i}");
        }
    }
    // With an acceleration the feed-forward acts, and to first order it is
    // the hover map theta = a_x / g, phi = -a_y / g, N = m a_z.
    let ff = HoverFeedforward::from_vehicle(&p.vehicle);
    let a = Vec3::new(0.01, -0.02, 0.015);
    let (phi, theta, n) = ff.of(&a, &PhysState::zeros());
    let g = p.vehicle.gravity;
    assert!((theta - a.x / g).abs() < 1e-5 && (phi + a.y / g).abs() < 1e-5);
    assert!((n - p.vehicle.mass * a.z).abs() < 1e-4);
    let mut r = Reference::hold(Vec3::zeros());
    r.acceleration = Vec3::new(2.0, 0.0, 0.0);
    let u = law.input(&dlqr.gain, &PhysState::zeros(), &r);
    let old = old_law(&dlqr.gain, &law, &PhysState::zeros(), &r);
    assert!(
        (u[1] - old[1]).abs() > 1e-3,
        "pitch torque must see theta_ref"
    );
}

#[test]
fn trajectory_tracking_flies_every_ch5_mission_to_the_end() {
    let ctx = ctx();
    let mut specs = vec![ControllerSpec::Dlqr { rate_hz: 50.0 }];
    for gains in [
        GainSourceKind::Dare,
        GainSourceKind::Fprb,
        GainSourceKind::Schedule,
    ] {
        specs.push(ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains,
        });
    }
    let mut report = Vec::new();
    for name in CH5 {
        let m = mission(name);
        for c in &specs {
            let mut s = settings_for(&ctx, &m, c.clone(), true).unwrap();
            // The experiment's 3 s hold leaves some flights 5-6.4 cm off
            // (integrators still settling); 5 s more to settle.
            s.duration += 5.0;
            let f = fly(&ctx.params, &m, &s, false).unwrap();
            let end = coreg::model::position(&f.record.final_state);
            let miss = (end - m.waypoints.last().unwrap().position).norm();
            eprintln!(
                "{name} {}: {:?}, final miss {miss:.4} m",
                c.label(),
                f.record.outcome
            );
            if !converged(&f, &m) {
                report.push(format!("{name} {}: miss {miss:.4} m", c.label()));
            }
        }
    }
    assert!(report.is_empty(), "{report:?}");
}

#[test]
fn tracking_lowers_te_on_five_waypoint() {
    // Measured (tracking experiment): trajectory / timed TE = 0.50 for DLQR
    // @ 50 Hz and 0.32 for co-regulation @ 30 Hz (schedule).
    let ctx = ctx();
    let m = mission("five_waypoint");
    for c in [
        ControllerSpec::Dlqr { rate_hz: 50.0 },
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains: GainSourceKind::Schedule,
        },
    ] {
        let timed = fly(
            &ctx.params,
            &m,
            &settings_for(&ctx, &m, c.clone(), false).unwrap(),
            false,
        )
        .unwrap();
        let traj = fly(
            &ctx.params,
            &m,
            &settings_for(&ctx, &m, c.clone(), true).unwrap(),
            false,
        )
        .unwrap();
        assert!(
            traj.metrics.te < 0.7 * timed.metrics.te,
            "{}: TE {} vs timed {}",
            c.label(),
            traj.metrics.te,
            timed.metrics.te
        );
    }
}

#[test]
fn infeasible_trajectory_time_names_the_minimum() {
    let p = params();
    let m = mission("ch5_2_right_angles");
    let mut s = FlightSettings::for_mission(&m, ControllerSpec::Dlqr { rate_hz: 50.0 });
    s.reference = ReferenceMode::Trajectory {
        timing: TrajectoryTiming::Total(0.5),
        pseudo: false,
    };
    let e = fly(&p, &m, &s, false).err().unwrap().to_string();
    assert!(e.contains("below the minimum feasible"), "{e}");
    // A vehicle away from the mission start is refused.
    s.reference = ReferenceMode::Trajectory {
        timing: TrajectoryTiming::Minimum,
        pseudo: false,
    };
    s.initial_state[0] = 0.5;
    let e = fly(&p, &m, &s, false).err().unwrap().to_string();
    assert!(e.contains("vehicle starts at"), "{e}");
}

fn plan_for(
    name: &str,
) -> (
    coreg::guidance::lspb::LspbTrajectory,
    RatePlan,
    RatePlanConfig,
) {
    let p = params();
    let m = mission(name);
    let (timing, _) = trajectory_timing(&p, &m).unwrap();
    let traj = plan_mission(&m, &p.vehicle, timing, false).unwrap();
    let c = p.cyber.as_ref().unwrap();
    let cfg = RatePlanConfig::new(30.0, c.rate_min, c.rate_max, c.k_c);
    let plan = RatePlan::plan(&traj, traj.duration() + 3.0, &cfg).unwrap();
    (traj, plan, cfg)
}

#[test]
fn rate_plan_meets_the_budget_and_favours_blends() {
    for name in [
        "five_waypoint",
        "square",
        "ch5_2_right_angles",
        "ch5_4_climbing_zigzag",
    ] {
        let (traj, plan, cfg) = plan_for(name);
        let avg = plan.average();
        assert!((avg - 30.0).abs() <= 0.3, "{name}: average {avg}");
        // An independent check of the average on a fine grid.
        let n = 200_000;
        let grid: f64 = (0..n)
            .map(|i| plan.rate_at((i as f64 + 0.5) * plan.horizon / n as f64))
            .sum::<f64>()
            / n as f64;
        assert!((grid - 30.0).abs() <= 0.3, "{name}: grid average {grid}");
        for piece in &plan.pieces {
            assert!(piece.rate_hz >= cfg.rate_min && piece.rate_hz <= cfg.rate_max);
        }
        let blend = plan.average_where(|t| traj.is_blend(t));
        let linear = plan.average_where(|t| {
            traj.segment_at(t)
                .is_some_and(|s| s.kind == SegmentKind::Linear)
        });
        assert!(
            blend > linear,
            "{name}: blends {blend} Hz, linear {linear} Hz"
        );
    }
    // Bad budgets are errors, not clamps.
    let (traj, _, mut cfg) = plan_for("step");
    cfg.budget_hz = 5000.0;
    assert!(RatePlan::plan(&traj, 10.0, &cfg).is_err());
}

#[test]
fn waypoint_rate_ref_overrides_the_plan() {
    let p = params();
    let mut m = mission("ch5_2_right_angles");
    m.waypoints[1].rate_ref = Some(200.0);
    let (timing, _) = trajectory_timing(&p, &m).unwrap();
    let traj = plan_mission(&m, &p.vehicle, timing, false).unwrap();
    let c = p.cyber.as_ref().unwrap();
    let cfg = RatePlanConfig::new(30.0, c.rate_min, c.rate_max, c.k_c);
    let plan = RatePlan::plan(&traj, traj.duration() + 3.0, &cfg).unwrap();
    let mut r = TrajectoryReference::from_trajectory(traj.clone(), &m).with_rate_plan(plan.clone());
    let x = PhysState::zeros();
    let arr = r.arrivals().to_vec();
    let (mut over, mut planned) = (0, 0);
    for i in 0..400 {
        let t = i as f64 * (traj.duration() + 1.0) / 400.0;
        let rf = r.at(t, &x);
        if t >= arr[0] && t < arr[1] {
            assert_eq!(rf.waypoint, 1);
            assert_eq!(rf.rate_ref, Some(200.0), "t = {t}");
            over += 1;
        } else {
            assert_eq!(rf.rate_ref, Some(plan.rate_at(t)), "t = {t}");
            planned += 1;
        }
    }
    assert!(over > 10 && planned > 10);
}

#[test]
fn pseudo_trajectory_reaches_each_waypoint_at_its_arrival_time() {
    let p = params();
    let m = mission("ch5_2_right_angles");
    let mut r =
        TrajectoryReference::new(&m, &p.vehicle, TrajectoryTiming::Total(5.0), true).unwrap();
    let arr = r.arrivals().to_vec();
    assert_eq!(arr.len(), m.waypoints.len());
    assert!(arr.windows(2).all(|w| w[0] < w[1]), "{arr:?}");
    let x = PhysState::zeros();
    for (k, w) in m.waypoints.iter().enumerate() {
        let rf = r.at(arr[k], &x);
        assert!(
            (rf.position - w.position).norm() < 1e-6,
            "waypoint {k} at {}: {:?}",
            arr[k],
            rf.position
        );
        // Just before its arrival the waypoint is the active one.
        assert_eq!(r.at(arr[k] - 1e-3, &x).waypoint, k);
    }
}
