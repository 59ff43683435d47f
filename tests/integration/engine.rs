//! The simulation engine (thesis Algorithm 1): deterministic, grid-sampled,
//! and the same whether run whole or one hold at a time.

use crate::common::ctx;

use coreg::control::gains::GainSourceKind;
use coreg::control::physical::FixedRateDlqr;
use coreg::experiments::flight::{fly, ControllerSpec};
use coreg::guidance::mission::{Mission, Waypoint};
use coreg::guidance::timed::TimedWaypoints;
use coreg::guidance::Reference;
use coreg::model::rotors::Actuation;
use coreg::model::{Params, PhysState, Vec3};
use coreg::sim::{Command, ControlCounters, Controller, Engine, EngineConfig, Simulation};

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

/// Records the instant and the active waypoint of every control step.
struct Recording<C> {
    inner: C,
    seen: Vec<(f64, usize)>,
}

impl<C: Controller> Controller for Recording<C> {
    fn command(&mut self, t: f64, x: &PhysState, r: &Reference) -> Command {
        self.seen.push((t, r.waypoint));
        self.inner.command(t, x, r)
    }
    fn applied(&mut self, a: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        self.inner.applied(a, x, r, period)
    }
    fn counters(&self) -> ControlCounters {
        self.inner.counters()
    }
    fn label(&self) -> String {
        self.inner.label()
    }
}

#[test]
fn a_leg_boundary_on_a_control_instant_switches_at_that_instant() {
    // Timed waypoints switch at 2 s and 5 s (thesis 3.6.2). At f Hz the
    // control instants are k/f (Algorithm 1 from t = 0), so, computed by
    // hand, the switch to waypoint 1 happens at instant 2f, at exactly 2 s,
    // and to waypoint 2 at instant 5f. 49 Hz is a rate where adding the
    // period up lands below 2 s (one period late); 50 and 1000 Hz are the
    // thesis's rates.
    let p = Params::hummingbird();
    let m = Mission {
        name: "boundaries".into(),
        description: String::new(),
        start: Vec3::zeros(),
        waypoints: vec![
            Waypoint::at(Vec3::new(0.5, 0.0, 0.0), 2.0),
            Waypoint::at(Vec3::new(0.5, 0.5, 0.0), 3.0),
            Waypoint::at(Vec3::new(0.0, 0.5, 0.0), 1.0),
        ],
    };
    for rate in [49u32, 50, 1000] {
        let cfg = EngineConfig {
            t_stop: 6.0,
            ..Default::default()
        };
        let mut ctl = Recording {
            inner: FixedRateDlqr::design(&p, 1.0 / rate as f64).unwrap(),
            seen: Vec::new(),
        };
        let mut r = TimedWaypoints::new(&m, None);
        let f = Engine::new(&p.vehicle, cfg).run(&mut ctl, &mut r, PhysState::zeros());
        assert!(f.outcome.completed());
        let seen = &ctl.seen;
        assert_eq!(seen.len(), 6 * rate as usize, "{rate} Hz");
        for (k, &(t, wp)) in seen.iter().enumerate() {
            assert_eq!(t, k as f64 / rate as f64, "{rate} Hz, instant {k}");
            let want = match k as u32 {
                k if k < 2 * rate => 0,
                k if k < 5 * rate => 1,
                _ => 2,
            };
            assert_eq!(wp, want, "{rate} Hz, instant {k} at {t} s");
        }
        assert_eq!(seen[2 * rate as usize], (2.0, 1));
        assert_eq!(seen[5 * rate as usize], (5.0, 2));
    }
}
