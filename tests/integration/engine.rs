//! The simulation engine (thesis Algorithm 1): deterministic, grid-sampled,
//! and the same whether run whole or one hold at a time.

use crate::common::ctx;

use coreg::control::gains::GainSourceKind;
use coreg::control::physical::FixedRateDlqr;
use coreg::experiments::flight::{fly, ControllerSpec};
use coreg::guidance::timed::TimedWaypoints;
use coreg::model::{Params, PhysState};
use coreg::sim::{Engine, EngineConfig, Simulation};

fn bits(x: &PhysState) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn same_inputs_give_bit_identical_flights() {
    let c = ctx();
    let m = c.mission("five_waypoint").unwrap();
    for spec in [
        ControllerSpec::Dlqr { rate_hz: 50.0 },
        ControllerSpec::Coreg {
            rate_ref_hz: 30.0,
            gains: GainSourceKind::Fprb,
        },
    ] {
        let s = c.settings(&m, spec);
        let a = fly(&c.params, &m, &s, false).unwrap();
        let b = fly(&c.params, &m, &s, false).unwrap();
        assert_eq!(a.record.samples.len(), b.record.samples.len());
        for (x, y) in a.record.samples.iter().zip(&b.record.samples) {
            assert_eq!(x.t.to_bits(), y.t.to_bits());
            assert_eq!(bits(&x.state), bits(&y.state));
        }
        assert_eq!(a.record.holds.len(), b.record.holds.len());
        assert_eq!(a.metrics.cse.to_bits(), b.metrics.cse.to_bits());
    }
}

#[test]
fn samples_lie_on_the_uniform_grid_and_cover_the_flight() {
    let c = ctx();
    let m = c.mission("step").unwrap();
    let s = c.settings(&m, ControllerSpec::Dlqr { rate_hz: 7.0 });
    let f = fly(&c.params, &m, &s, false).unwrap();
    assert!(f.record.outcome.completed());
    assert_eq!(f.record.samples.len(), 10_001);
    for (i, smp) in f.record.samples.iter().enumerate() {
        assert_eq!(smp.t, i as f64 * 1e-3);
    }
    // 7 Hz does not divide 10 s: the last hold is cut at the stop time.
    assert_eq!(f.record.holds.len(), 70);
    let last = f.record.holds.last().unwrap();
    assert!(last.t < 10.0 && last.t + last.period >= 10.0 - 1e-9);
}

#[test]
fn stepping_one_hold_at_a_time_equals_running_whole() {
    let p = Params::hummingbird();
    let c = ctx();
    let m = c.mission("step").unwrap();
    let cfg = EngineConfig {
        t_stop: 3.0,
        ..Default::default()
    };
    let mut ctl = FixedRateDlqr::design(&p, 0.02).unwrap();
    let mut r = TimedWaypoints::new(&m, None);
    let whole = Engine::new(&p.vehicle, cfg.clone()).run(&mut ctl, &mut r, PhysState::zeros());
    let mut ctl = FixedRateDlqr::design(&p, 0.02).unwrap();
    let mut r = TimedWaypoints::new(&m, None);
    let mut sim = Simulation::new(&p.vehicle, cfg, PhysState::zeros(), false);
    let mut n = 0;
    while sim.step(&mut ctl, &mut r, None, None).is_some() {
        n += 1;
    }
    assert_eq!(n, whole.holds.len());
    assert_eq!(bits(sim.state()), bits(&whole.final_state));
}
