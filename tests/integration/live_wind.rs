//! An environment set mid-flight (the daemon's `CPS_WIND_*` parameters):
//! it starts at the current time instead of replaying every 1 ms tick from
//! 0, its turbulence has the Dryden intensity from there, the same seed gives
//! the same turbulence from that instant, and a sensed one estimates from
//! there.

use coreg::control::physical::FixedRateDlqr;
use coreg::guidance::{Reference, ReferenceSource};
use coreg::model::disturbance::DisturbanceSpec;
use coreg::model::wind::{Gust, TurbulenceLevel, TurbulenceSpec, WindSpec, WIND_DT};
use coreg::model::{Params, PhysState, Vec3};
use coreg::sensors::{NoiseKind, SensorSpec};
use coreg::sim::engine::{EngineConfig, Simulation};
use coreg::sim::environment::{Environment, EnvironmentError, EnvironmentSpec};

struct Hover;

impl ReferenceSource for Hover {
    fn at(&mut self, _t: f64, _x: &PhysState) -> Reference {
        Reference::hold(Vec3::zeros())
    }
}

const PERIOD: f64 = 0.02;

fn turbulent(seed: u64, steady: [f64; 3], altitude: f64) -> EnvironmentSpec {
    EnvironmentSpec {
        seed,
        disturbance: DisturbanceSpec {
            wind: WindSpec {
                steady,
                turbulence: Some(TurbulenceSpec {
                    level: TurbulenceLevel::Light,
                    altitude,
                }),
                gusts: vec![],
            },
            kicks: vec![],
        },
        sensors: SensorSpec::Ideal,
    }
}

/// A hover at the origin under the thesis DLQR at 50 Hz, flown in still air
/// to `t` (s).
fn hover_until(p: &Params, t: f64) -> (Simulation, FixedRateDlqr) {
    let config = EngineConfig {
        t_stop: f64::INFINITY,
        ..EngineConfig::default()
    };
    let mut sim = Simulation::new(&p.vehicle, config, PhysState::zeros(), false);
    let mut ctl = FixedRateDlqr::design(p, PERIOD).unwrap();
    while sim.time() < t - 1e-9 {
        sim.step(&mut ctl, &mut Hover, None, None).unwrap();
    }
    (sim, ctl)
}

#[test]
fn wind_set_at_500_s_costs_its_first_hold_what_any_hold_costs() {
    // A 20 ms hold spans 20 ticks of 1 ms: the turbulence steps at most 20
    // times in it, whether the wind was set at 0 or at 500 s (replaying the
    // history would take 500 000 steps in the first hold).
    let p = Params::hummingbird();
    let spec = turbulent(7, [3.0, 0.0, 0.0], 10.0);
    let per_hold = (PERIOD / WIND_DT).round() as u64;
    let mut first_hold = Vec::new();
    for start in [0.0, 500.0] {
        let (mut sim, mut ctl) = hover_until(&p, start);
        assert!((sim.time() - start).abs() < 1e-9, "{}", sim.time());
        let env = Environment::starting_at(&spec, &p.vehicle, sim.state(), sim.time()).unwrap();
        sim.set_environment(Some(env));
        let mut steps = Vec::new();
        let mut before = 0;
        for _ in 0..50 {
            sim.step(&mut ctl, &mut Hover, None, None).unwrap();
            let now = sim.environment().unwrap().wind().unwrap().steps();
            steps.push(now - before);
            before = now;
        }
        assert!(
            steps.iter().all(|&s| s <= per_hold),
            "from {start} s: {steps:?}"
        );
        assert!(
            steps[1..].iter().all(|&s| s == per_hold),
            "from {start} s: {steps:?}"
        );
        // The field stands where the flight is: 50 holds after `start`, at
        // the last tick before the next control instant.
        let wind = sim.environment().unwrap().wind().unwrap();
        let end_tick = ((start + 50.0 * PERIOD) / WIND_DT).round() as u64;
        assert_eq!(wind.tick(), end_tick - 1, "from {start} s");
        first_hold.push(steps[0]);
    }
    assert_eq!(first_hold[0], first_hold[1], "{first_hold:?}");
}

/// Light turbulence at 3.048 m (MIL-F-8785C's 10 ft floor) in a 40 m/s east
/// wind, computed by hand: h = 10 ft, 0.177 + 0.000823 h = 0.18523;
/// sigma_w = 0.1 * 15 kn = 0.77167 m/s, sigma_u = sigma_v =
/// sigma_w / 0.18523^0.4 = 1.51476 m/s; L_u = 10 ft / 0.18523^1.2 = 23.05 m.
const SIGMA_UVW: [f64; 3] = [1.514_765, 1.514_765, 0.771_667];
const STEADY: [f64; 3] = [40.0, 0.0, 0.0];
const FLOOR: f64 = 3.048;

#[test]
fn turbulence_set_at_500_s_has_the_dryden_intensity_over_the_next_60_s() {
    // 64 seeds x 60 s. The longitudinal correlation time is L_u / V = 0.576
    // s; the sample variance of a first-order Gauss-Markov process over T
    // has relative standard error sqrt(2 tau / T), pooled over 64
    // independent starts sqrt(2 * 0.576 / 3840) = 1.7 %, i.e. 0.87 % on
    // sigma (the lateral and vertical filters decorrelate faster): 5 % on
    // sigma is about 6 standard errors. The wind the plant would feel
    // (`external`) minus the steady part, along east (u), north (v), up (w).
    let p = Params::hummingbird();
    let x = PhysState::zeros();
    let (t0, seeds, ticks) = (500.0, 64u64, 60_000u64);
    let mut sum_sq = [0.0; 3];
    let mut n = 0u64;
    for seed in 0..seeds {
        let spec = turbulent(1000 + seed, STEADY, FLOOR);
        let mut env = Environment::starting_at(&spec, &p.vehicle, &x, t0).unwrap();
        assert_eq!(env.next_tick(), 500_000);
        for j in 0..ticks {
            let t = Environment::tick_time(500_000 + j);
            env.catch_up(t, &x);
            let gust = env.external(t).wind - Vec3::from(STEADY);
            for (i, s) in sum_sq.iter_mut().enumerate() {
                *s += gust[i] * gust[i];
            }
            n += 1;
        }
        assert_eq!(env.wind().unwrap().steps(), ticks - 1);
    }
    for i in 0..3 {
        let sigma = (sum_sq[i] / n as f64).sqrt();
        eprintln!("axis {i}: sigma {sigma} (MIL-F-8785C {})", SIGMA_UVW[i]);
        assert!(
            (sigma / SIGMA_UVW[i] - 1.0).abs() < 0.05,
            "axis {i}: {sigma} vs {}",
            SIGMA_UVW[i]
        );
    }
}

#[test]
fn turbulence_set_late_starts_stationary_not_calm() {
    // The first tick alone, over 4000 seeds: the sample variance of 4000
    // independent normals has relative standard error sqrt(2 / 4000) = 2.2
    // %, 1.1 % on sigma; 6 % is over 5 of them. A field started at rest
    // would give 0 here.
    let p = Params::hummingbird();
    let x = PhysState::zeros();
    let seeds = 4000u64;
    let mut sum_sq = [0.0; 3];
    for seed in 0..seeds {
        let spec = turbulent(seed, STEADY, FLOOR);
        let mut env = Environment::starting_at(&spec, &p.vehicle, &x, 500.0).unwrap();
        env.catch_up(500.0, &x);
        let gust = env.external(500.0).wind - Vec3::from(STEADY);
        for (i, s) in sum_sq.iter_mut().enumerate() {
            *s += gust[i] * gust[i];
        }
    }
    for i in 0..3 {
        let sigma = (sum_sq[i] / seeds as f64).sqrt();
        assert!(
            (sigma / SIGMA_UVW[i] - 1.0).abs() < 0.06,
            "axis {i}: {sigma} vs {}",
            SIGMA_UVW[i]
        );
    }
}

#[test]
fn same_seed_same_turbulence_from_the_instant_it_is_set() {
    // "Same" is bit for bit, shifted: j ticks after a late start the wind
    // equals the wind j ticks into a flight whose environment started at 0;
    // another seed gives another wind. Also when the instant falls between
    // ticks (500.0004 s starts at the tick of 500.001 s).
    let p = Params::hummingbird();
    let x = PhysState::zeros();
    let spec = turbulent(42, [3.0, 4.0, 0.0], 10.0);
    for (t0, first) in [(500.0, 500_000u64), (500.0004, 500_001)] {
        let mut late = Environment::starting_at(&spec, &p.vehicle, &x, t0).unwrap();
        let mut early = Environment::new(&spec, &p.vehicle, &x).unwrap();
        let mut other = Environment::starting_at(
            &EnvironmentSpec {
                seed: 43,
                ..spec.clone()
            },
            &p.vehicle,
            &x,
            t0,
        )
        .unwrap();
        assert_eq!(late.next_tick(), first);
        let mut differs = 0;
        for j in 0..5000 {
            let (tl, te) = (Environment::tick_time(first + j), Environment::tick_time(j));
            late.catch_up(tl, &x);
            early.catch_up(te, &x);
            other.catch_up(tl, &x);
            assert_eq!(late.external(tl).wind, early.external(te).wind, "tick {j}");
            differs += usize::from(other.external(tl).wind != late.external(tl).wind);
        }
        assert!(differs > 4900, "{differs}");
    }
}

#[test]
fn sensors_set_at_500_s_estimate_from_that_instant() {
    // A motion-capture environment (no wind) set at 500 s: the estimator
    // starts at the true state then, so over the next second of hover its
    // error stays at the sensor noise level (a filter predicting from time 0
    // would first coast 500 s on the held input and be metres off).
    let p = Params::hummingbird();
    let (mut sim, mut ctl) = hover_until(&p, 500.0);
    let spec = EnvironmentSpec {
        seed: 3,
        disturbance: DisturbanceSpec::default(),
        sensors: SensorSpec::Mocap {
            noise: NoiseKind::Gaussian,
            params: p.sensors.unwrap(),
        },
    };
    let env = Environment::starting_at(&spec, &p.vehicle, sim.state(), sim.time()).unwrap();
    sim.set_environment(Some(env));
    for _ in 0..50 {
        sim.step(&mut ctl, &mut Hover, None, None).unwrap();
        assert!(
            sim.state().fixed_rows::<3>(0).norm() < 0.05,
            "{}",
            sim.state()
        );
    }
    let report = sim.environment().unwrap().report().unwrap();
    assert_eq!(report.instants, 50);
    assert!(report.rms_position < 0.01, "{report:?}");
}

#[test]
fn an_environment_cannot_start_at_a_bad_time() {
    let p = Params::hummingbird();
    let spec = turbulent(1, STEADY, FLOOR);
    for t0 in [-1.0, f64::NAN, f64::INFINITY] {
        let err = Environment::starting_at(&spec, &p.vehicle, &PhysState::zeros(), t0)
            .err()
            .unwrap();
        assert!(
            matches!(err, EnvironmentError::StartTime(t) if t.to_bits() == t0.to_bits()),
            "{err}"
        );
        assert!(err.to_string().contains("start time"), "{err}");
    }
}

#[test]
fn a_sensed_environment_set_late_estimates_a_moving_vehicle_from_that_instant() {
    // The vehicle passes at 1 m/s east when the sensors are set at 500 s:
    // the estimator starts at its state then, so the first estimate is the
    // true state (a filter coasting from time 0 would be hundreds of metres
    // off, and would take 500 000 prediction steps to get there).
    let p = Params::hummingbird();
    let mut x = PhysState::zeros();
    x[6] = 1.0;
    let spec = EnvironmentSpec {
        seed: 5,
        disturbance: DisturbanceSpec::default(),
        sensors: SensorSpec::Mocap {
            noise: NoiseKind::Gaussian,
            params: p.sensors.unwrap(),
        },
    };
    let mut env = Environment::starting_at(&spec, &p.vehicle, &x, 500.0).unwrap();
    env.catch_up(500.0, &x);
    let estimate = env.observe(500.0, &x);
    assert!((estimate - x).norm() < 0.05, "{estimate} vs {x}");
}

#[test]
fn a_gust_set_in_turbulence_adds_to_it_without_redrawing_it() {
    // The daemon sets a CPS_GUST_* gust on the running environment: from
    // then on the wind is the same turbulence plus the gust, tick for tick,
    // not a freshly drawn turbulence (a jump of about one sigma).
    let p = Params::hummingbird();
    let x = PhysState::zeros();
    let spec = turbulent(7, [3.0, 0.0, 0.0], 10.0);
    let mut plain = Environment::starting_at(&spec, &p.vehicle, &x, 100.0).unwrap();
    let mut gusty = Environment::starting_at(&spec, &p.vehicle, &x, 100.0).unwrap();
    let first = plain.next_tick();
    for j in 0..2000 {
        let t = Environment::tick_time(first + j);
        plain.catch_up(t, &x);
        gusty.catch_up(t, &x);
    }
    let t_set = Environment::tick_time(first + 2000);
    let gust = Gust {
        t: t_set,
        amplitude: [0.0, 4.0, 0.0],
        duration: 2.0,
    };
    gusty.set_gusts(vec![gust]).unwrap();
    assert_eq!(gusty.spec().disturbance.wind.gusts, vec![gust]);
    let mut peak: f64 = 0.0;
    for j in 2000..5000 {
        let t = Environment::tick_time(first + j);
        plain.catch_up(t, &x);
        gusty.catch_up(t, &x);
        let extra = gusty.external(t).wind - plain.external(t).wind;
        let expected = gust.at(t + 0.5 * WIND_DT);
        assert!(
            (extra - expected).norm() < 1e-12,
            "tick {j}: {extra} vs {expected}"
        );
        peak = peak.max(extra.y);
    }
    assert!(peak > 3.9, "{peak}");
    // An invalid gust is refused and changes nothing.
    let bad = Gust {
        duration: -1.0,
        ..gust
    };
    assert!(gusty.set_gusts(vec![bad]).is_err());
    assert_eq!(gusty.spec().disturbance.wind.gusts, vec![gust]);
}
