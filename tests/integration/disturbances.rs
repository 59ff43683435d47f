//! Wind, gusts, kicks, sensors and the estimator, end to end: each test
//! fails when its mechanism is removed (zero the wind, the gust, the kick or
//! the noise and the asserted effect is gone).

use coreg::experiments::flight::{fly, ControllerSpec, Flight, FlightSettings};
use coreg::guidance::mission::Mission;
use coreg::model::disturbance::{DisturbanceSpec, Kick};
use coreg::model::wind::{Gust, TurbulenceLevel, TurbulenceSpec, WindField, WindSpec, WIND_DT};
use coreg::model::Params;
use coreg::sensors::{NoiseKind, SensorSpec};
use coreg::sim::environment::EnvironmentSpec;
use std::path::Path;
use std::process::Command as Process;

fn hover() -> Mission {
    Mission::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/hover.toml")).unwrap()
}

fn fly_hover(env: Option<EnvironmentSpec>, duration: f64, rate: f64) -> Flight {
    let p = Params::hummingbird();
    let m = hover();
    let mut s = FlightSettings::for_mission(&m, ControllerSpec::Dlqr { rate_hz: rate });
    s.duration = duration;
    s.environment = env;
    let f = fly(&p, &m, &s, false).unwrap();
    assert!(f.record.outcome.completed(), "{:?}", f.record.outcome);
    f
}

fn with_disturbance(d: DisturbanceSpec) -> Option<EnvironmentSpec> {
    Some(EnvironmentSpec {
        seed: 1,
        disturbance: d,
        sensors: SensorSpec::Ideal,
    })
}

fn wind(steady: [f64; 3]) -> DisturbanceSpec {
    DisturbanceSpec {
        wind: WindSpec {
            steady,
            ..WindSpec::default()
        },
        kicks: vec![],
    }
}

/// Mean of state `i` over the samples with `t >= from`.
fn mean_after(f: &Flight, i: usize, from: f64) -> f64 {
    let v: Vec<f64> = f
        .record
        .samples
        .iter()
        .filter(|s| s.t >= from)
        .map(|s| s.state[i])
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

fn max_abs(f: &Flight, i: usize, from: f64, to: f64) -> f64 {
    f.record
        .samples
        .iter()
        .filter(|s| s.t >= from && s.t <= to)
        .map(|s| s.state[i].abs())
        .fold(0.0, f64::max)
}

#[test]
fn hover_in_a_north_wind_tilts_into_it() {
    // Air moving north (+y, ENU) at 3 m/s pushes the vehicle north with
    // D_y w = 0.0225 N. Holding position needs a thrust component to the
    // south: R e3 = (.., -sin phi, ..) at psi = 0, so phi > 0, the top
    // leaning south, into the wind, by D_y w / (m g) = 4.455 mrad.
    let p = Params::hummingbird().vehicle;
    let f = fly_hover(with_disturbance(wind([0.0, 3.0, 0.0])), 20.0, 100.0);
    let phi = mean_after(&f, 3, 15.0);
    let want = p.drag[1] * 3.0 / (p.mass * p.gravity);
    assert!((phi / want - 1.0).abs() < 0.02, "phi {phi} vs {want}");
    assert!(
        mean_after(&f, 4, 15.0).abs() < 1e-6,
        "no pitch in a north wind"
    );
    // The integrators hold the position.
    assert!(mean_after(&f, 1, 15.0).abs() < 1e-3);
    // An east wind (+x) pitches instead: x'' = g theta, so theta < 0.
    let f = fly_hover(with_disturbance(wind([3.0, 0.0, 0.0])), 20.0, 100.0);
    let theta = mean_after(&f, 4, 15.0);
    assert!((theta / -want - 1.0).abs() < 0.02, "theta {theta}");
    // Still air: level.
    let f = fly_hover(None, 20.0, 100.0);
    assert!(mean_after(&f, 3, 15.0).abs() < 1e-9);
}

#[test]
fn calm_environment_is_bit_identical_to_none() {
    // Zero wind, no kicks, ideal sensors (a seed alone) take the original
    // path: the same floats.
    let a = fly_hover(None, 3.0, 50.0);
    let b = fly_hover(with_disturbance(DisturbanceSpec::default()), 3.0, 50.0);
    assert_eq!(a.record.samples, b.record.samples);
    assert_eq!(a.record.final_state, b.record.final_state);
}

#[test]
fn a_one_minus_cosine_gust_displaces_the_vehicle_and_it_recovers() {
    let gust = |north: f64| {
        let mut d = wind([0.0; 3]);
        d.wind.gusts.push(Gust {
            t: 2.0,
            amplitude: [0.0, north, 0.0],
            duration: 2.0,
        });
        d
    };
    let f = fly_hover(with_disturbance(gust(10.0)), 30.0, 100.0);
    let peak = max_abs(&f, 1, 2.0, 10.0);
    let before = max_abs(&f, 1, 0.0, 2.0);
    let end = max_abs(&f, 1, 25.0, 30.0);
    eprintln!("gust 10 m/s north: peak |y| {peak} m, before {before}, after 25 s {end}");
    assert!(before == 0.0, "nothing moves before the gust: {before}");
    assert!(peak > 5e-3, "the gust displaces: {peak} m");
    assert!(end < 0.05 * peak, "and the vehicle recovers: {end} m");
    // Pushed north, with the wind.
    let y_at_peak = f
        .record
        .samples
        .iter()
        .filter(|s| s.t <= 10.0)
        .map(|s| s.state[1])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((y_at_peak - peak).abs() < 1e-12);
}

#[test]
fn a_torque_kick_rolls_the_vehicle_and_it_recovers() {
    let mut d = wind([0.0; 3]);
    d.kicks.push(Kick {
        t: 1.0005,
        duration: 0.1,
        force: [0.0; 3],
        torque: [0.02, 0.0, 0.0],
    });
    let f = fly_hover(with_disturbance(d), 10.0, 200.0);
    let peak = max_abs(&f, 3, 1.0, 3.0);
    eprintln!("torque kick 0.02 N m for 0.1 s: peak roll {peak} rad");
    assert_eq!(max_abs(&f, 3, 0.0, 1.0), 0.0);
    // Uncontrolled, 0.02 N m on I_xx = 0.004 kg m^2 would roll the vehicle
    // by 0.025 rad in 0.1 s; the LQR's roll stiffness answers within a few
    // ms and holds it near 1.3 mrad (measured 1.29 mrad at 200 Hz). Without
    // the kick the roll stays exactly 0.
    assert!(peak > 5e-4, "{peak}");
    assert!(max_abs(&f, 3, 8.0, 10.0) < 0.02 * peak);
}

#[test]
fn dryden_variance_and_correlation_time_match_the_model() {
    // 20 m/s mean wind north, moderate turbulence at 10 m: sigma_u = 2.91
    // m/s, L_u = 67.4 m, so the longitudinal correlation time is L_u / V =
    // 3.37 s. Over T = 10 000 s the sample variance of a first-order
    // Gauss-Markov process has relative standard error sqrt(2 tau / T) =
    // 2.6 %, so 10 % is about 4 standard errors; the autocorrelation at lag
    // tau must be e^-1 within 0.06. Vertical (second order, L_w = 10 m): the
    // variance within 10 %.
    let spec = WindSpec {
        steady: [0.0, 20.0, 0.0],
        turbulence: Some(TurbulenceSpec {
            level: TurbulenceLevel::Moderate,
            altitude: 10.0,
        }),
        gusts: vec![],
    };
    let d = spec.dryden().unwrap().unwrap();
    let mut w = WindField::new(&spec, 11).unwrap();
    let n = (10_000.0 / WIND_DT) as u64;
    let tau = d.length[0] / d.speed;
    let lag = (tau / WIND_DT).round() as usize;
    let mut u = Vec::with_capacity(n as usize);
    let (mut sw, mut se) = (0.0, 0.0);
    for k in 0..n {
        w.advance_to(k);
        let t = w.turbulence();
        u.push(t.y); // along the mean wind (north)
        sw += t.z * t.z;
        se += t.x * t.x;
    }
    let var_u = u.iter().map(|x| x * x).sum::<f64>() / n as f64;
    let var_w = sw / n as f64;
    let var_v = se / n as f64;
    let rho =
        u.iter().zip(&u[lag..]).map(|(a, b)| a * b).sum::<f64>() / (u.len() - lag) as f64 / var_u;
    eprintln!(
        "Dryden: sigma_u {} (model {}), sigma_v {} ({}), sigma_w {} ({}), rho_u(L/V) {rho}",
        var_u.sqrt(),
        d.sigma[0],
        var_v.sqrt(),
        d.sigma[1],
        var_w.sqrt(),
        d.sigma[2]
    );
    assert!((var_u / d.sigma[0].powi(2) - 1.0).abs() < 0.1);
    assert!((var_v / d.sigma[1].powi(2) - 1.0).abs() < 0.1);
    assert!((var_w / d.sigma[2].powi(2) - 1.0).abs() < 0.1);
    assert!((rho - (-1f64).exp()).abs() < 0.06, "{rho}");
}

fn sensed(noise: NoiseKind, seed: u64) -> Option<EnvironmentSpec> {
    Some(EnvironmentSpec {
        seed,
        disturbance: DisturbanceSpec::default(),
        sensors: SensorSpec::Mocap {
            noise,
            params: Params::hummingbird().sensors.unwrap(),
        },
    })
}

#[test]
fn the_kalman_filter_beats_the_raw_measurements_and_noise_costs_cse() {
    let ideal = fly_hover(None, 10.0, 100.0);
    let g = fly_hover(sensed(NoiseKind::Gaussian, 3), 10.0, 100.0);
    let a = fly_hover(sensed(NoiseKind::Arma, 3), 10.0, 100.0);
    for (name, f) in [("gaussian", &g), ("arma", &a)] {
        let e = f.estimation.unwrap();
        eprintln!(
            "{name}: {e:?}; CSE {} (ideal {})",
            f.metrics.cse, ideal.metrics.cse
        );
        assert!(
            f.metrics.cse > ideal.metrics.cse + 1e-6,
            "{name}: noise raises CSE"
        );
        assert!(e.instants > 900);
    }
    // White noise: the filter averages it down (the ARMA profile's slow part
    // passes through). Position gains less than attitude (measured: 0.55 of
    // the raw error, attitude 0.04): the filter also corrects position
    // through the attitude it fuses with the gyro.
    let e = g.estimation.unwrap();
    assert!(e.rms_position < 0.7 * e.rms_mocap_position, "{e:?}");
    assert!(e.rms_attitude < 0.5 * e.rms_mocap_attitude, "{e:?}");
}

fn fly_json(seed: &str, out: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Process::new(env!("CARGO_BIN_EXE_coreg"))
        .current_dir(root)
        .args([
            "fly",
            "missions/hover.toml",
            "--rate",
            "100",
            "--duration",
            "3",
            "--wind",
            "3,1",
            "--turbulence",
            "light",
            "--gust",
            "1,2,0,0,1",
            "--sensors",
            "mocap",
            "--noise",
            "arma",
            "--no-timing",
            "--no-rrd",
            "--seed",
            seed,
            "--json",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out).unwrap()
}

#[test]
fn same_seed_same_json_other_seed_other_json() {
    let dir = std::env::temp_dir().join(format!("coreg-seed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = fly_json("7", &dir.join("a.json"));
    let b = fly_json("7", &dir.join("b.json"));
    let c = fly_json("8", &dir.join("c.json"));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(a, b, "same seed, same bytes");
    assert_ne!(a, c, "another seed, another flight");
    let v: serde_json::Value = serde_json::from_str(&a).unwrap();
    let env = &v["settings"]["environment"];
    assert_eq!(env["seed"], 7);
    assert_eq!(env["sensors"]["noise"], "arma");
    assert_eq!(env["disturbance"]["wind"]["turbulence"]["level"], "light");
    assert!(v["environment"]["dryden"]["sigma"][0].as_f64().unwrap() > 1.0);
}
