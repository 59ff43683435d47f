//! Metric tests on hand-built records with answers computed by hand.

use super::*;
use crate::model::rotors::{mix, RotorThrusts};
use crate::model::{Input, Params};
use crate::sim::ode::OdeStats;
use crate::sim::{ControlCounters, Hold, Outcome};

fn vehicle() -> VehicleParams {
    Params::hummingbird().vehicle
}

/// A sample at `t` with state `x`, holding still at `p_ref` (leg of zero
/// length), zero input and hover thrust.
fn sample(t: f64, x: PhysState, p_ref: Vec3) -> Sample {
    let v = vehicle();
    Sample {
        t,
        state: x,
        reference: Reference::hold(p_ref),
        input: Input::zeros(),
        thrusts: mix(&v, &Input::zeros()),
        rate_hz: 100.0,
    }
}

fn hold(t: f64, period: f64) -> Hold {
    Hold {
        t,
        period,
        commanded: Input::zeros(),
        applied: Input::zeros(),
        thrusts: RotorThrusts::zeros(),
        saturated: false,
        rate_input: 0.0,
        rate_ref: 0.0,
        exec_time: 0.0,
    }
}

/// A record on the grid `t_i = i dt`, `i = 0..=n` with `n = t_end / dt`,
/// samples from `f`, and holds every `period` seconds.
fn record(dt: f64, t_end: f64, period: f64, f: impl Fn(f64) -> Sample) -> FlightRecord {
    let n = (t_end / dt).round() as usize;
    let samples = (0..=n).map(|i| f(i as f64 * dt)).collect();
    let m = (t_end / period).round() as usize;
    let holds = (0..m).map(|k| hold(k as f64 * period, period)).collect();
    FlightRecord {
        dt,
        samples,
        holds,
        outcome: Outcome::Completed,
        final_state: PhysState::zeros(),
        t_end,
        counters: ControlCounters::default(),
        ode: OdeStats::default(),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn constant_position_error_gives_half_t_tot_times_squared_error() {
    // e = (0.3, 0, 0.4), ||e||^2 = 0.25; (1/T) ∫_0^T t 0.25 dt = 0.25 T / 2.
    let t_end = 2.0;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut x = PhysState::zeros();
        x[0] = 0.3;
        x[2] = 0.4;
        sample(t, x, Vec3::zeros())
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    assert!(close(m.cse, 0.25 * t_end / 2.0, 1e-12), "CSE {}", m.cse);
    // Zero-length leg: the cross-track distance is the distance to the point.
    assert!(close(m.mse, 0.5, 1e-12), "MSE {}", m.mse);
    assert!(close(m.te, 0.5 * t_end / 2.0, 1e-12), "TE {}", m.te);
    assert_eq!(m.ce, 0.0);
    // PSE: only x and z err; a_x = 0.09 T/2, a_z = 0.16 T/2 (X_max = 1 m).
    let expected = ((0.09f64 * t_end / 2.0).powi(2) + (0.16f64 * t_end / 2.0).powi(2)).sqrt();
    assert!(close(m.pse, expected, 1e-12), "PSE {} vs {expected}", m.pse);
}

#[test]
fn linear_error_matches_the_integral() {
    // e(t) = c t along y: CSE = (1/T) ∫ c^2 t^3 dt = c^2 T^3 / 4.
    let (c, t_end) = (0.5, 3.0);
    let rec = record(1e-3, t_end, 0.01, |t| {
        let mut x = PhysState::zeros();
        x[1] = c * t;
        sample(t, x, Vec3::zeros())
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    let exact = c * c * t_end.powi(3) / 4.0;
    // Trapezoid error: T h^2 / 12 * max|f''| / T, f = c^2 t^3: ~ 1e-6 relative.
    assert!(close(m.cse, exact, 1e-6), "CSE {} vs {exact}", m.cse);
    // TE = (1/T) ∫ c t^2 dt = c T^2 / 3; MSE = c T.
    assert!(close(m.te, c * t_end * t_end / 3.0, 1e-6), "TE {}", m.te);
    assert!(close(m.mse, c * t_end, 1e-12), "MSE {}", m.mse);
}

#[test]
fn cross_track_distance_to_a_leg() {
    let a = Vec3::new(0.0, 0.0, 0.0);
    let b = Vec3::new(2.0, 0.0, 0.0);
    // 3-4-5 off the middle of the leg.
    assert!(close(
        cross_track_distance(&Vec3::new(1.0, 3.0, 4.0), &a, &b),
        5.0,
        1e-12
    ));
    // Beyond the end of the segment: measured to the extended line.
    assert!(close(
        cross_track_distance(&Vec3::new(5.0, 0.0, 1.0), &a, &b),
        1.0,
        1e-12
    ));
    // On the line.
    assert!(cross_track_distance(&Vec3::new(-1.0, 0.0, 0.0), &a, &b) < 1e-15);
    // A diagonal leg (1,1,0) and the point (0,1,0): distance 1/sqrt(2).
    let d = cross_track_distance(&Vec3::new(0.0, 1.0, 0.0), &a, &Vec3::new(1.0, 1.0, 0.0));
    assert!(close(d, 0.5f64.sqrt(), 1e-12), "{d}");
    // Zero-length leg: distance to the point.
    assert!(close(
        cross_track_distance(&Vec3::new(3.0, 4.0, 0.0), &a, &a),
        5.0,
        1e-12
    ));
}

#[test]
fn mse_and_te_use_the_leg_of_each_sample() {
    // Flying the leg (0,0,1) -> (2,0,1) at 1 m/s, 0.3 m off it in y for the
    // first second and 0.1 m for the next: MSE 0.3, TE from the integral.
    let t_end = 2.0;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut x = PhysState::zeros();
        x[0] = t;
        x[1] = if t < 1.0 { 0.3 } else { 0.1 };
        x[2] = 1.0;
        let mut s = sample(t, x, Vec3::new(2.0, 0.0, 1.0));
        s.reference.leg_start = Vec3::new(0.0, 0.0, 1.0);
        s
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    assert!(close(m.mse, 0.3, 1e-12), "MSE {}", m.mse);
    // (1/2) (∫_0^1 0.3 t dt + ∫_1^2 0.1 t dt) = (0.15 + 0.15) / 2 = 0.15; the
    // jump at t = 1 costs one trapezoid of width 1 ms: error < 1e-3 relative.
    assert!(close(m.te, 0.15, 1e-3), "TE {}", m.te);
}

#[test]
fn constant_input_control_effort() {
    // U_p = (0.01, -0.02, 0.002, 0.5): CE = ||U||^2 T / 2.
    let u = Input::new(0.01, -0.02, 0.002, 0.5);
    let t_end = 4.0;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut s = sample(t, PhysState::zeros(), Vec3::zeros());
        s.input = u;
        s
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    let expected = (0.01f64.powi(2) + 0.02f64.powi(2) + 0.002f64.powi(2) + 0.25) * t_end / 2.0;
    assert!(close(m.ce, expected, 1e-12), "CE {} vs {expected}", m.ce);
    assert_eq!(m.cse, 0.0);
    assert_eq!(m.pse, 0.0);
}

#[test]
fn constant_thrust_power() {
    // Four rotors at 1.5 N each; P = 4 sqrt(1.5^3 / (2 rho pi r^2)), computed
    // here from the formula, not from rotor_power.
    let v = vehicle();
    let t_end = 2.5;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut s = sample(t, PhysState::zeros(), Vec3::zeros());
        s.thrusts = RotorThrusts::new(1.5, 1.5, 1.5, 1.5);
        s
    });
    let m = compute(&rec, &v, &MetricConfig::default());
    let area = PI * v.rotor_radius * v.rotor_radius;
    let p = 4.0 * (1.5f64.powi(3) / (2.0 * v.air_density * area)).sqrt();
    assert!(close(m.mxp, p, 1e-12), "MXP {} vs {p}", m.mxp);
    assert!(close(m.pwr, p * t_end / 2.0, 1e-12), "PWR {}", m.pwr);
}

#[test]
fn mxp_is_the_largest_sample_power() {
    let v = vehicle();
    let rec = record(1e-3, 1.0, 0.02, |t| {
        let mut s = sample(t, PhysState::zeros(), Vec3::zeros());
        let k = if (t - 0.5).abs() < 1e-9 { 2.0 } else { 1.0 };
        s.thrusts = RotorThrusts::new(k, 1.0, 1.0, 1.0);
        s
    });
    let m = compute(&rec, &v, &MetricConfig::default());
    let area = PI * v.rotor_radius * v.rotor_radius;
    let p1 = (1.0 / (2.0 * v.air_density * area)).sqrt();
    let expected = p1 * (3.0 + 8f64.sqrt());
    assert!(close(m.mxp, expected, 1e-12), "MXP {} vs {expected}", m.mxp);
}

#[test]
fn cr_is_average_rate_over_rate_max() {
    // DLQR at 50 Hz for 10 s: 500 executions, CR = 50 / 1000 = 0.05.
    let rec = record(1e-3, 10.0, 0.02, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    assert_eq!(rec.holds.len(), 500);
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    assert!(close(m.cr, 0.05, 1e-12), "CR {}", m.cr);
    // 1 kHz for 2 s: CR = 1.
    let rec = record(1e-3, 2.0, 1e-3, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    assert!(close(m.cr, 1.0, 1e-12), "CR {}", m.cr);
}

#[test]
fn pse_normalises_each_state_by_its_bound() {
    // Constant errors: velocity 0.6 m/s in x against a reference of 0.3 m/s
    // (error 0.3, bound 3), roll 0.1 rad (bound pi/2), yaw 2 pi - 0.1 (wraps
    // to -0.1, bound pi). PSE = T/2 * sqrt(sum (e_j / X_j)^4).
    let t_end = 2.0;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut x = PhysState::zeros();
        x[idx::VX] = 0.6;
        x[idx::PHI] = 0.1;
        x[idx::PSI] = 2.0 * PI - 0.1;
        let mut s = sample(t, x, Vec3::zeros());
        s.reference.velocity = Vec3::new(0.3, 0.0, 0.0);
        s
    });
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    let terms = [
        (0.3f64 / 3.0).powi(2),
        (0.1 / (PI / 2.0)).powi(2),
        (0.1 / PI).powi(2),
    ];
    let expected = t_end / 2.0 * terms.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(close(m.pse, expected, 1e-9), "PSE {} vs {expected}", m.pse);
    // Halving every bound multiplies each term, and PSE, by 4.
    let mut cfg = MetricConfig::default();
    for v in cfg.state_max.iter_mut() {
        *v /= 2.0;
    }
    let m2 = compute(&rec, &vehicle(), &cfg);
    assert!(close(m2.pse, 4.0 * expected, 1e-9), "PSE {}", m2.pse);
}

#[test]
fn state_error_references_and_yaw_wrap() {
    let mut x = PhysState::zeros();
    for (j, v) in x.iter_mut().enumerate() {
        *v = j as f64 * 0.1;
    }
    x[idx::PSI] = 3.0 * PI / 2.0; // wraps to -pi/2
    let mut r = Reference::hold(Vec3::new(1.0, 2.0, 3.0));
    r.velocity = Vec3::new(0.5, 0.5, 0.5);
    let e = state_error(&x, &r);
    assert!(close(e[0], -1.0, 1e-12) && close(e[1], -1.9, 1e-12) && close(e[2], -2.8, 1e-12));
    assert!(close(e[idx::PSI], -PI / 2.0, 1e-12), "{}", e[idx::PSI]);
    assert!(close(e[idx::VX], 0.1, 1e-9) && close(e[idx::VZ], 0.3, 1e-9));
    assert!(close(e[idx::PHI], 0.3, 1e-12) && close(e[idx::PSI_DOT], 1.1, 1e-12));
}

/// A smooth flight: errors and inputs that are sines of time.
fn smooth(dt: f64) -> FlightRecord {
    let v = vehicle();
    record(dt, 5.0, 0.02, move |t| {
        let mut x = PhysState::zeros();
        x[0] = 0.2 * (1.3 * t).sin();
        x[1] = 0.1 * (0.7 * t).cos();
        x[2] = 1.0 + 0.05 * t;
        x[idx::THETA] = 0.05 * (2.0 * t).sin();
        x[idx::VX] = 0.26 * (1.3 * t).cos();
        let mut s = sample(t, x, Vec3::new(0.0, 0.0, 1.0));
        s.reference.leg_start = Vec3::new(0.0, -1.0, 1.0);
        s.input = Input::new(0.01 * (3.0 * t).sin(), 0.0, 0.0, 0.3 * (0.5 * t).cos());
        s.thrusts = mix(&v, &s.input);
        s
    })
}

#[test]
fn halving_dt_hardly_changes_the_metrics() {
    let v = vehicle();
    let cfg = MetricConfig::default();
    let a = compute(&smooth(1e-2), &v, &cfg);
    let b = compute(&smooth(5e-3), &v, &cfg);
    let c = compute(&smooth(1e-3), &v, &cfg);
    let pairs = [
        ("CSE", a.cse, b.cse, c.cse),
        ("CE", a.ce, b.ce, c.ce),
        ("TE", a.te, b.te, c.te),
        ("PSE", a.pse, b.pse, c.pse),
        ("PWR", a.pwr, b.pwr, c.pwr),
        ("MSE", a.mse, b.mse, c.mse),
        ("MXP", a.mxp, b.mxp, c.mxp),
    ];
    for (name, x, y, z) in pairs {
        assert!(x > 0.0 && y > 0.0 && z > 0.0, "{name} {x} {y} {z}");
        // Trapezoid on a smooth integrand: O(dt^2); measured 5e-6 at 10 ms,
        // 2.5e-6 at 5 ms (MSE, a maximum, converges only as dt).
        assert!(close(x, z, 2e-5), "{name}: dt 10 ms {x} vs 1 ms {z}");
        assert!(close(y, z, 1e-5), "{name}: dt 5 ms {y} vs 1 ms {z}");
    }
    // The unweighted thesis sum would instead scale with the sample count.
    let sum_a: f64 = smooth(1e-2).samples.iter().map(|s| s.t).sum();
    let sum_c: f64 = smooth(1e-3).samples.iter().map(|s| s.t).sum();
    assert!(sum_c / sum_a > 9.0);
}

#[test]
fn smooth_flight_cse_matches_quadrature() {
    // CSE of `smooth`: (1/T) ∫ t (0.04 sin^2(1.3t) + (0.1 cos(0.7t) + 1)^2 ... ),
    // checked against a fine independent midpoint rule on the formula.
    let rec = smooth(1e-3);
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    let n = 200_000;
    let h = 5.0 / n as f64;
    let mut integral = 0.0;
    for k in 0..n {
        let t = (k as f64 + 0.5) * h;
        let e2 =
            (0.2 * (1.3 * t).sin()).powi(2) + (0.1 * (0.7 * t).cos()).powi(2) + (0.05 * t).powi(2);
        integral += t * e2 * h;
    }
    assert!(
        close(m.cse, integral / 5.0, 1e-6),
        "{} vs {}",
        m.cse,
        integral / 5.0
    );
}

#[test]
fn empty_and_degenerate_records_do_not_panic() {
    let v = vehicle();
    let cfg = MetricConfig::default();
    // No samples, no holds, t_end 0 (lost control at the start).
    let mut rec = record(1e-3, 0.0, 0.02, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    rec.samples.clear();
    let m = compute(&rec, &v, &cfg);
    for x in [m.cse, m.mse, m.ce, m.te, m.pse, m.cr, m.pwr, m.mxp] {
        assert!(x.is_nan());
    }
    // One sample at t = 0, t_end = 0: maxima defined, averages and CR NaN.
    let mut x = PhysState::zeros();
    x[0] = 2.0;
    rec.samples.push(sample(0.0, x, Vec3::zeros()));
    let m = compute(&rec, &v, &cfg);
    assert!(close(m.mse, 2.0, 1e-12));
    assert!(m.mxp > 0.0);
    assert!(m.cse.is_nan() && m.cr.is_nan() && m.pwr.is_nan());
    // Holds but no samples: CR defined, sample metrics NaN.
    let mut rec = record(1e-3, 1.0, 0.01, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    rec.samples.clear();
    let m = compute(&rec, &v, &cfg);
    assert!(close(m.cr, 0.1, 1e-12) && m.cse.is_nan() && m.mse.is_nan());
    // Non-finite t_end.
    rec.t_end = f64::NAN;
    assert!(compute(&rec, &v, &cfg).cr.is_nan());
}

#[test]
fn invalid_config_is_reported_and_gives_nan() {
    let v = vehicle();
    let rec = record(1e-3, 1.0, 0.02, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    let mut cfg = MetricConfig {
        rate_max: 0.0,
        ..MetricConfig::default()
    };
    assert_eq!(cfg.validate(), Err(MetricError::RateMax(0.0)));
    assert!(compute(&rec, &v, &cfg).cr.is_nan());
    cfg.rate_max = 1000.0;
    cfg.state_max[4] = -1.0;
    let err = cfg.validate().unwrap_err();
    assert!(err.to_string().contains("theta"), "{err}");
    let m = compute(&rec, &v, &cfg);
    assert!(m.pse.is_nan() && close(m.cr, 0.05, 1e-12));
    assert!(MetricConfig::default().validate().is_ok());
}

#[test]
fn window_is_a_flight_of_its_own() {
    let v = vehicle();
    let cfg = MetricConfig::default();
    // Error 0.2 m for t < 2, then 0.4 m; 50 Hz then 100 Hz.
    let mut rec = record(1e-3, 4.0, 0.02, |t| {
        let mut x = PhysState::zeros();
        x[2] = if t < 2.0 - 1e-9 { 0.2 } else { 0.4 };
        sample(t, x, Vec3::zeros())
    });
    rec.holds = (0..100)
        .map(|k| hold(k as f64 * 0.02, 0.02))
        .chain((0..200).map(|k| hold(2.0 + k as f64 * 0.01, 0.01)))
        .collect();
    let second = compute_window(&rec, &v, &cfg, 2.0, 4.0).unwrap();
    assert!(
        close(second.cse, 0.16 * 2.0 / 2.0, 1e-12),
        "CSE {}",
        second.cse
    );
    assert!(close(second.cr, 0.1, 1e-12), "CR {}", second.cr);
    assert!(close(second.mse, 0.4, 1e-12));
    let first = compute_window(&rec, &v, &cfg, 0.0, 2.0 - 1e-3).unwrap();
    assert!(close(first.mse, 0.2, 1e-12) && close(first.cr, 100.0 / 1.999 / 1000.0, 1e-12));
    // The whole flight as a window equals compute; t1 past the end is clipped.
    let all = compute_window(&rec, &v, &cfg, 0.0, 100.0).unwrap();
    assert_eq!(all, compute(&rec, &v, &cfg));
    // Bad windows are errors, not panics.
    assert!(compute_window(&rec, &v, &cfg, 3.0, 1.0).is_err());
    assert!(compute_window(&rec, &v, &cfg, f64::NAN, 1.0).is_err());
    assert!(compute_window(&rec, &v, &cfg, 5.0, 6.0).is_err());
}

#[test]
fn metrics_serialise_with_thesis_keys() {
    let m = Metrics::nan();
    let mut m = m;
    m.cse = 1.0;
    let json = serde_json::to_string(&m).unwrap();
    for key in [
        "\"CSE\"", "\"MSE\"", "\"CE\"", "\"TE\"", "\"PSE\"", "\"CR\"", "\"PWR\"", "\"MXP\"",
    ] {
        assert!(json.contains(key), "{json}");
    }
}

#[test]
fn cr_ignores_a_sliver_hold_at_the_end() {
    // The engine's accumulated time at 50 Hz reaches 9.9999999999998 s after
    // 500 holds and adds a 501st hold of ~2e-13 s; it controls no time.
    let mut rec = record(1e-3, 10.0, 0.02, |t| {
        sample(t, PhysState::zeros(), Vec3::zeros())
    });
    let mut t = 0.0;
    rec.holds.clear();
    while t < 10.0 {
        let t_next = f64::min(t + 1.0 / 50.0, 10.0);
        rec.holds.push(hold(t, t_next - t));
        t = t_next;
    }
    assert_eq!(
        rec.holds.len(),
        501,
        "the floating-point sum this test models"
    );
    let m = compute(&rec, &vehicle(), &MetricConfig::default());
    assert!(close(m.cr, 0.05, 1e-12), "CR {}", m.cr);
}

/// Zero input at a fixed rate: the vehicle hovers where it starts.
struct Idle {
    period: f64,
}

impl crate::sim::Controller for Idle {
    fn command(&mut self, _t: f64, _x: &PhysState, r: &Reference) -> crate::sim::Command {
        crate::sim::Command {
            input: Input::zeros(),
            period: self.period,
            rate_input: 0.0,
            rate_ref: r.rate_ref.unwrap_or(1.0 / self.period),
        }
    }
    fn applied(
        &mut self,
        _a: &crate::model::rotors::Actuation,
        _x: &PhysState,
        _r: &Reference,
        _p: f64,
    ) {
    }
    fn counters(&self) -> ControlCounters {
        ControlCounters::default()
    }
    fn label(&self) -> String {
        "idle".into()
    }
}

struct HoldAt(Vec3);

impl crate::guidance::ReferenceSource for HoldAt {
    fn at(&mut self, _t: f64, _x: &PhysState) -> Reference {
        Reference::hold(self.0)
    }
}

#[test]
fn engine_record_of_a_hover_gives_the_hand_computed_metrics() {
    // Hover 0.5 m below a held reference for 10 s at 50 Hz with zero input:
    // the state stays put, so CSE = 0.25 T/2, TE = 0.5 T/2, MSE = 0.5,
    // CE = 0, PWR = P_hover T/2, MXP = P_hover, CR = 0.05.
    let v = vehicle();
    let mut engine = crate::sim::Engine::new(&v, crate::sim::EngineConfig::default());
    let mut x0 = PhysState::zeros();
    x0[2] = 0.5;
    let rec = engine.run(
        &mut Idle { period: 0.02 },
        &mut HoldAt(Vec3::new(0.0, 0.0, 1.0)),
        x0,
    );
    assert!(rec.outcome.completed());
    assert_eq!(rec.samples.len(), 10_001);
    let m = compute(&rec, &v, &MetricConfig::default());
    let t = 10.0;
    let area = PI * v.rotor_radius * v.rotor_radius;
    let p_hover = 4.0 * ((v.mass * v.gravity / 4.0).powi(3) / (2.0 * v.air_density * area)).sqrt();
    assert!(close(m.cse, 0.25 * t / 2.0, 1e-9), "CSE {}", m.cse);
    assert!(close(m.te, 0.5 * t / 2.0, 1e-9), "TE {}", m.te);
    assert!(close(m.mse, 0.5, 1e-9), "MSE {}", m.mse);
    assert_eq!(m.ce, 0.0);
    assert!(close(m.pwr, p_hover * t / 2.0, 1e-9), "PWR {}", m.pwr);
    assert!(close(m.mxp, p_hover, 1e-12), "MXP {}", m.mxp);
    assert!(
        close(m.cr, 0.05, 1e-12),
        "CR {} from {} holds",
        m.cr,
        rec.holds.len()
    );
}

/// Feeds the running metrics from the engine, as a telemetry feed does.
struct Running(running::RunningMetrics, f64);

impl crate::sim::Observer for Running {
    fn on_hold(&mut self, hold: &Hold) {
        self.0.on_hold(hold.t);
    }
    fn on_sample(&mut self, sample: &Sample) {
        self.0.on_sample(sample);
        self.1 = sample.t;
    }
}

#[test]
fn running_metrics_at_the_last_sample_equal_the_offline_metrics() {
    // The hover of the test above, observed while it flies: CSE, TE and CR
    // of the flight so far, at its last sample, are `compute`'s (the same
    // trapezoidal sums in the same order; only the final division by the
    // last sample time instead of `t_end` may round differently).
    let v = vehicle();
    let cfg = MetricConfig::default();
    let mut obs = Running(running::RunningMetrics::new(cfg.rate_max), f64::NAN);
    let mut x0 = PhysState::zeros();
    x0[2] = 0.5;
    let rec = {
        let mut engine = crate::sim::Engine::new(&v, crate::sim::EngineConfig::default())
            .with_observer(&mut obs);
        engine.run(
            &mut Idle { period: 0.02 },
            &mut HoldAt(Vec3::new(0.0, 0.0, 1.0)),
            x0,
        )
    };
    let m = compute(&rec, &v, &cfg);
    let [cse, te, cr] = obs.0.values(obs.1);
    assert_eq!(obs.1, rec.t_end);
    for (name, got, want) in [("CSE", cse, m.cse), ("TE", te, m.te), ("CR", cr, m.cr)] {
        assert!(want > 0.0, "{name} {want}");
        assert!(
            close(got, want, 1e-12),
            "{name}: running {got}, offline {want}"
        );
    }
    // Before any time has passed every value is 0.
    let cut = running::RunningMetrics::new(cfg.rate_max).values(0.0);
    assert_eq!(cut, [0.0; 3]);
}

#[test]
fn pse_flight_maxima_divides_each_state_by_its_own_peak() {
    // x error 0.5 m constant, reference at the origin: the flight maximum of
    // x is 0.5, so the normalised average is (1/T) ∫ t (0.5/0.5)^2 dt = T/2,
    // while the 1 m envelope gives 0.25 T / 2. Every other state is zero and
    // (its excursion below 1e-9) counts as zero error.
    let t_end = 2.0;
    let rec = record(1e-3, t_end, 0.02, |t| {
        let mut x = PhysState::zeros();
        x[0] = 0.5;
        sample(t, x, Vec3::zeros())
    });
    let cfg = MetricConfig::default();
    let maxima = pse::flight_state_maxima(&rec);
    assert_eq!(maxima[0], 0.5);
    assert_eq!(maxima[3], 1.0);
    let own = pse::pse_flight_maxima(&rec, &vehicle(), &cfg);
    assert!(close(own, t_end / 2.0, 1e-12), "flight-maxima PSE {own}");
    let env = pse::pse(&rec, &vehicle(), &cfg, pse::PseNormalisation::Envelope);
    assert!(close(env, 0.25 * t_end / 2.0, 1e-12), "envelope PSE {env}");
}
