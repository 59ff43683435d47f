//! Co-regulation (thesis Chapter 4): the gain sources agree, the rate stays
//! in its band, and extreme rate changes never produce non-finite values.

use crate::common::ctx;

use coreg::control::discretize::zoh;
use coreg::control::gains::{
    DareEachStep, ForwardRiccati, GainSchedule, GainSource, GainSourceKind, RiccatiStart,
    SCHEDULE_POINTS,
};
use coreg::control::riccati::solve_dare;
use coreg::control::LqrCost;
use coreg::experiments::flight::{fly, ControllerSpec};
use coreg::model::linear::augmented_model;
use coreg::model::{position, Params};
use proptest::prelude::*;

/// Forward Riccati from a cold start: with `P_0 = 0` the first gain is 0;
/// with `P_0 = Q` it is `(R + G'QG)^-1 G'Q Phi` (solved here by a general LU,
/// not the recursion's Cholesky); from any start, steps at one rate
/// converge to the DARE gain of that rate.
#[test]
fn forward_riccati_cold_starts_begin_small_and_converge_to_the_dare_gain() {
    let p = Params::hummingbird();
    let (a, b) = augmented_model(&p.vehicle);
    let cost = LqrCost::from_weights(&p.lqr);
    let period = 1.0 / 30.0;
    let model = zoh(&a, &b, period).unwrap();
    let k_dare = solve_dare(&model, &cost).unwrap().k;
    let mut zero =
        ForwardRiccati::starting_from(&a, &b, &cost, period, RiccatiStart::Zero).unwrap();
    assert_eq!(zero.gain(period).unwrap().norm(), 0.0);
    let mut q = ForwardRiccati::starting_from(&a, &b, &cost, period, RiccatiStart::Q).unwrap();
    let k_q = q.gain(period).unwrap();
    let g = model.gamma;
    let s = cost.r + g.transpose() * cost.q * g;
    let expected = s.lu().solve(&(g.transpose() * cost.q * model.phi)).unwrap();
    assert!(
        (k_q - expected).norm() <= 1e-9 * expected.norm(),
        "{}",
        (k_q - expected).norm()
    );
    assert!(
        k_q.norm() < 0.9 * k_dare.norm(),
        "{} vs {}",
        k_q.norm(),
        k_dare.norm()
    );
    let mut warm = ForwardRiccati::new(&a, &b, &cost, period).unwrap();
    let k_warm = warm.gain(period).unwrap();
    assert!((k_warm - k_dare).norm() <= 1e-6 * k_dare.norm());
    let mut k = k_q;
    for _ in 0..3000 {
        zero.gain(period).unwrap();
        k = q.gain(period).unwrap();
    }
    let k_zero = zero.gain(period).unwrap();
    for (name, k) in [("P_0 = Q", k), ("P_0 = 0", k_zero)] {
        let rel = (k - k_dare).norm() / k_dare.norm();
        assert!(rel < 1e-6, "{name}: {rel}");
    }
    assert_eq!(zero.work().dare_solves, 0);
    assert_eq!(warm.work().dare_solves, 1);
}

/// With `integral_feedback = false` the law feeds no integrator back: the
/// augmented error's integral entries are 0 and a flight differs from the
/// default one; the default flight is unchanged by the setting existing.
#[test]
fn integral_feedback_off_removes_the_integral_action() {
    use coreg::control::physical::FeedbackLaw;
    let c = ctx();
    let mut p = c.params.clone();
    let mut law = FeedbackLaw::for_vehicle(&p);
    law.integrator = coreg::model::Vec3::new(0.5, -0.25, 0.125);
    let x = coreg::model::PhysState::zeros();
    let r = coreg::guidance::Reference::hold(coreg::model::Vec3::new(1.0, 0.0, 1.0));
    assert_eq!(law.error(&x, &r)[13], -0.25);
    p.lqr.integral_feedback = false;
    let law_off = FeedbackLaw {
        integrator: law.integrator,
        ..FeedbackLaw::for_vehicle(&p)
    };
    let e = law_off.error(&x, &r);
    assert_eq!([e[12], e[13], e[14]], [0.0; 3]);
    assert_eq!(e.rows(0, 12), law.error(&x, &r).rows(0, 12));

    let m = c.mission("step").unwrap();
    let s = c.settings(&m, ControllerSpec::Dlqr { rate_hz: 50.0 });
    let on = fly(&c.params, &m, &s, false).unwrap();
    let off = fly(&p, &m, &s, false).unwrap();
    assert_ne!(on.metrics.te, off.metrics.te);
}

/// The schedule (241 log-spaced rates, linear interpolation in log rate)
/// agrees with a fresh DARE solve to 0.5 % of ||K|| at every rate in
/// [1, 1000] Hz, sampled between the grid points where the error peaks.
#[test]
fn schedule_agrees_with_dare_over_the_whole_rate_range() {
    let p = Params::hummingbird();
    let (a, b) = augmented_model(&p.vehicle);
    let cost = LqrCost::from_weights(&p.lqr);
    let sched = GainSchedule::new(&a, &b, &cost, 1.0, 1000.0, SCHEDULE_POINTS).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..400 {
        let rate = 10f64.powf(3.0 * (i as f64 + 0.37) / 400.0);
        let k_dare = solve_dare(&zoh(&a, &b, 1.0 / rate).unwrap(), &cost)
            .unwrap()
            .k;
        let k_s = sched.lookup(rate);
        let rel = (k_s - k_dare).norm() / k_dare.norm();
        worst = worst.max(rel);
    }
    eprintln!("schedule vs dare: worst relative gain error {worst:.2e}");
    assert!(worst < 5e-3, "worst relative error {worst}");
}

fn end_position(name: &str, gains: GainSourceKind) -> (nalgebra::Vector3<f64>, f64) {
    let c = ctx();
    let m = c.mission(name).unwrap();
    let s = c.settings(
        &m,
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains,
        },
    );
    let f = fly(&c.params, &m, &s, false).unwrap();
    assert!(
        f.record.outcome.completed(),
        "{name} with {gains:?}: {:?}",
        f.record.outcome
    );
    (position(&f.record.final_state), f.metrics.cr)
}

/// All three gain sources fly the step and the five-waypoint mission to the
/// same end state (within 1 cm of each other; the gains differ slightly, so
/// the paths do too).
#[test]
fn all_gain_sources_reach_the_same_end_state() {
    for name in ["step", "five_waypoint"] {
        let (pd, _) = end_position(name, GainSourceKind::Dare);
        let (pf, _) = end_position(name, GainSourceKind::Fprb);
        let (ps, _) = end_position(name, GainSourceKind::Schedule);
        assert!(
            (pd - ps).norm() < 0.01,
            "{name}: dare {pd} vs schedule {ps}"
        );
        assert!((pd - pf).norm() < 0.01, "{name}: dare {pd} vs fprb {pf}");
    }
}

/// Issue 3: at a 30 Hz reference CR lies in 0.02-0.05 on the step and the
/// trajectory, and co-regulation converges on every Chapter 3-4 mission.
#[test]
fn thirty_hz_reference_keeps_cr_in_band_and_converges_everywhere() {
    let c = ctx();
    for name in ["step", "five_waypoint"] {
        let (_, cr) = end_position(name, GainSourceKind::Schedule);
        assert!((0.02..=0.05).contains(&cr), "{name}: CR {cr}");
    }
    // Every mission file, timed waypoints, the last waypoint held 7 s more
    // (the Chapter 5 missions' own leg times are LSPB-short).
    let mut names: Vec<String> = std::fs::read_dir(&c.missions_dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml")
                .then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    assert!(names.len() >= 10, "{names:?}");
    for name in &names {
        let m = c.mission(name).unwrap();
        let mut s = c.settings(
            &m,
            ControllerSpec::Coreg {
                rate_ref_hz: 30.0,
                gains: GainSourceKind::Schedule,
            },
        );
        s.duration = m.duration() + 7.0;
        let f = fly(&c.params, &m, &s, false).unwrap();
        assert!(
            f.record.outcome.completed(),
            "{name}: {:?}",
            f.record.outcome
        );
        let goal = m.waypoints.last().unwrap().position;
        let err = (position(&f.record.final_state) - goal).norm();
        assert!(err < 0.05, "{name}: ends {err} m from the last waypoint");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Rate jumps between 1 Hz and 1 kHz, in any order, never give a
    /// non-finite gain from any source.
    #[test]
    fn random_rate_sequences_give_finite_gains(seq in proptest::collection::vec(prop_oneof![Just(1.0f64), Just(1000.0f64), 1.0f64..1000.0], 2..24)) {
        let p = Params::hummingbird();
        let (a, b) = augmented_model(&p.vehicle);
        let cost = LqrCost::from_weights(&p.lqr);
        let mut dare = DareEachStep::new(&a, &b, &cost);
        let mut fprb = ForwardRiccati::new(&a, &b, &cost, 1.0 / seq[0]).unwrap();
        let mut sched = GainSchedule::new(&a, &b, &cost, 1.0, 1000.0, 31).unwrap();
        for &rate in &seq {
            for src in [&mut dare as &mut dyn GainSource, &mut fprb, &mut sched] {
                let k = src.gain(1.0 / rate).unwrap();
                prop_assert!(k.iter().all(|v| v.is_finite()), "non-finite gain at {} Hz", rate);
            }
        }
        prop_assert!(fprb.p().iter().all(|v| v.is_finite()));
    }
}

/// A controller whose period follows a given sequence (jumps between 1 Hz
/// and 1 kHz), with its gain from a real gain source.
struct JumpingRate {
    rates: Vec<f64>,
    k: usize,
    law: coreg::control::physical::FeedbackLaw,
    gains: Box<dyn GainSource>,
}

impl coreg::sim::Controller for JumpingRate {
    fn command(
        &mut self,
        _t: f64,
        x: &coreg::model::PhysState,
        r: &coreg::guidance::Reference,
    ) -> coreg::sim::Command {
        let rate = self.rates[self.k % self.rates.len()];
        self.k += 1;
        let period = 1.0 / rate;
        let gain = self.gains.gain(period).unwrap();
        coreg::sim::Command {
            input: self.law.input(&gain, x, r),
            period,
            rate_input: 0.0,
            rate_ref: rate,
        }
    }
    fn applied(
        &mut self,
        a: &coreg::model::rotors::Actuation,
        x: &coreg::model::PhysState,
        r: &coreg::guidance::Reference,
        period: f64,
    ) {
        self.law.integrate(a, x, r, period);
    }
    fn counters(&self) -> coreg::sim::ControlCounters {
        Default::default()
    }
    fn label(&self) -> String {
        "jumping".into()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    /// Flying with the rate jumping between 1 Hz and 1 kHz never yields a
    /// non-finite state: every sample is finite, and a flight that leaves the
    /// envelope ends as lost control with a time, not as NaN.
    #[test]
    fn rate_jumps_never_give_non_finite_states(seq in proptest::collection::vec(prop_oneof![Just(1.0f64), Just(1000.0f64)], 2..10), kind in 0usize..3) {
        let p = Params::hummingbird();
        let (a, b) = augmented_model(&p.vehicle);
        let cost = LqrCost::from_weights(&p.lqr);
        let gains: Box<dyn GainSource> = match kind {
            0 => Box::new(DareEachStep::new(&a, &b, &cost)),
            1 => Box::new(ForwardRiccati::new(&a, &b, &cost, 1.0 / seq[0]).unwrap()),
            _ => Box::new(GainSchedule::new(&a, &b, &cost, 1.0, 1000.0, 31).unwrap()),
        };
        let mut ctl = JumpingRate { rates: seq, k: 0, law: Default::default(), gains };
        let c = ctx();
        let m = c.mission("step").unwrap();
        let mut reference = coreg::guidance::timed::TimedWaypoints::new(&m, None);
        let cfg = coreg::sim::EngineConfig { t_stop: 4.0, ..Default::default() };
        let rec = coreg::sim::Engine::new(&p.vehicle, cfg).run(&mut ctl, &mut reference, coreg::model::PhysState::zeros());
        prop_assert!(rec.samples.iter().all(|s| s.state.iter().all(|v| v.is_finite())));
        match &rec.outcome {
            coreg::sim::Outcome::Completed => prop_assert!(rec.final_state.iter().all(|v| v.is_finite())),
            coreg::sim::Outcome::LostControl { time, .. } => prop_assert!(time.is_finite()),
        }
    }
}

/// `cyber.stable_rate_min` in the params file is what `coreg experiment
/// stability` measures (so the lower rate limit co-regulation enforces is not
/// a stale number).
#[test]
fn params_stable_rate_min_is_the_measured_one() {
    let c = ctx();
    let rows = coreg::experiments::chapter4::stability_rows(&c, 31).unwrap();
    let measured = coreg::experiments::chapter4::lowest_converging_rate(&rows).unwrap();
    let recorded = c.params.cyber.as_ref().unwrap().stable_rate_min.unwrap();
    assert!(
        (measured - recorded).abs() < 0.01,
        "measured {measured} Hz, params say {recorded} Hz"
    );
    // Every discretised closed loop on the grid is stable: the limit comes
    // from the nonlinear plant, not from the linear design.
    assert!(rows.iter().all(|r| r.closed_loop_radius < 1.0));
}
