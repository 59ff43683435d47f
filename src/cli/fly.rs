//! `coreg fly MISSION`: one headless flight.

use anyhow::{bail, Context, Result};
use clap::Args;
use coreg::control::gains::GainSourceKind;
use coreg::experiments::flight::{fly_observed, ControllerSpec, FlightSettings, ReferenceMode};
use coreg::experiments::output;
use coreg::guidance::mission::{parse_turbulence, Mission, MissionEnvironment, SensorChoice};
use coreg::guidance::trajectory::{plan_mission, TrajectoryTiming};
use coreg::model::disturbance::Kick;
use coreg::model::rotors::SaturationMode;
use coreg::model::wind::{Gust, TurbulenceSpec, DEFAULT_TURBULENCE_ALTITUDE};
use coreg::model::Params;
use coreg::sensors::{NoiseKind, SensorSpec};
use coreg::sim::environment::EnvironmentSpec;
use coreg::sim::Ground;
use std::path::PathBuf;

#[derive(Args)]
pub struct FlyArgs {
    /// Mission file (`missions/*.toml`).
    pub mission: PathBuf,
    /// Parameter file.
    #[arg(long, default_value = "params/hummingbird.toml")]
    pub params: PathBuf,
    /// Controller.
    #[arg(long, value_enum, default_value_t = ControllerKind::Dlqr)]
    pub controller: ControllerKind,
    /// Sampling rate of the fixed-rate DLQR, Hz (1 to 1000).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Rate reference x_c,ref of co-regulation, Hz (default: the params file's).
    #[arg(long)]
    pub rate_ref: Option<f64>,
    /// Where co-regulation gets its gain for each new period.
    #[arg(long, value_parser = super::values::gain_source(), default_value = "schedule")]
    pub gain_source: GainSourceKind,
    /// Reference mode: `timed` waypoints (thesis Chapters 3-4) or the
    /// Chapter 5 LSPB `trajectory` tracked with acceleration feed-forward.
    #[arg(long, value_enum, default_value_t = ReferenceKind::Timed)]
    pub reference: ReferenceKind,
    /// Trajectory mission time, s (below the minimum feasible time: an error
    /// that names the minimum). Default: the mission's duration.
    #[arg(long, conflicts_with = "traj_min_time")]
    pub traj_time: Option<f64>,
    /// Fly the trajectory in its minimum feasible mission time.
    #[arg(long)]
    pub traj_min_time: bool,
    /// Trajectory through the waypoints (pseudo waypoints, thesis Algorithm 3).
    #[arg(long)]
    pub pseudo: bool,
    /// Plan co-regulation's rate reference along the trajectory with this
    /// time-average budget, Hz (per-waypoint `rate_ref`s override it).
    #[arg(long, value_name = "BUDGET_HZ")]
    pub rate_plan: Option<f64>,
    /// Replace every leg time of the mission, s.
    #[arg(long)]
    pub leg_time: Option<f64>,
    /// Stop time, s (default: the mission's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Input saturation mode.
    #[arg(long, value_parser = super::values::saturation(), default_value = "rotor")]
    pub saturation: SaturationMode,
    /// Relative tolerance of the DP5(4) integrator.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Absolute tolerance of the DP5(4) integrator.
    #[arg(long, default_value_t = 1e-9)]
    pub atol: f64,
    /// Initial state overrides, e.g. `--init phi=0.2 --init z=1` (names:
    /// x y z phi theta psi vx vy vz p q r, the last three the Euler-angle rates).
    #[arg(long = "init", value_name = "NAME=VALUE")]
    pub init: Vec<String>,
    /// Fly with a ground plane at z = 0 (default: free flight, as in the thesis).
    #[arg(long)]
    pub ground: bool,
    /// Seed of every random stream of the flight (turbulence, sensor noise);
    /// default: the mission's `[disturbance] seed`, else 0.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Steady wind, the velocity of the air in m/s: north, east[, up]
    /// (e.g. `--wind 3,0`: air moving north at 3 m/s). Replaces the mission's.
    #[arg(long, value_name = "N,E[,U]", allow_hyphen_values = true)]
    pub wind: Option<String>,
    /// Dryden turbulence (MIL-F-8785C low altitude): light, moderate, severe,
    /// or the horizontal intensity sigma in m/s.
    #[arg(long, value_name = "LEVEL|SIGMA")]
    pub turbulence: Option<String>,
    /// Height for the Dryden lengths, m (3.048 to 304.8, default 10).
    #[arg(long)]
    pub turbulence_altitude: Option<f64>,
    /// A 1-cosine gust: start s, peak air velocity north, east, up m/s,
    /// length s. Repeatable; added to the mission's.
    #[arg(long, value_name = "T,N,E,U,DURATION", allow_hyphen_values = true)]
    pub gust: Vec<String>,
    /// An impulsive load held for a while: `force,T,DURATION,N,E,U` (N,
    /// world frame) or `torque,T,DURATION,ROLL,PITCH,YAW` (N m, body axes).
    /// Repeatable; added to the mission's.
    #[arg(
        long,
        value_name = "force|torque,T,DURATION,X,Y,Z",
        allow_hyphen_values = true
    )]
    pub kick: Vec<String>,
    /// What the controller reads: the true state (`ideal`, thesis 3.2) or
    /// motion capture (200 Hz) + IMU (1 kHz) through a Kalman filter
    /// (`mocap`). Default: the mission's `[sensors]`, else ideal.
    #[arg(long, value_enum)]
    pub sensors: Option<SensorsKind>,
    /// Motion-capture noise with `--sensors mocap`: white `gaussian` or the
    /// ARMA(2,1) profile of thesis App. C (`arma`), of equal variance.
    #[arg(long, value_enum)]
    pub noise: Option<NoiseArg>,
    /// Do not time the control task on the wall clock (its CPU times read 0),
    /// so that two runs of the same flight write the same bytes.
    #[arg(long)]
    pub no_timing: bool,
    /// Write one JSON object with settings, vehicle, metrics, outcome, final_state.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the sampled trajectory as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    #[cfg(feature = "telemetry")]
    #[command(flatten)]
    pub telemetry: Box<coreg::telemetry::TelemetryArgs>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceKind {
    /// Next waypoint at fixed times.
    Timed,
    /// LSPB trajectory (position, velocity, acceleration feed-forward).
    Trajectory,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorsKind {
    /// Full-state feedback.
    Ideal,
    /// Motion capture + IMU + Kalman filter.
    Mocap,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseArg {
    /// White Gaussian.
    Gaussian,
    /// ARMA(2,1), thesis App. C.
    Arma,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerKind {
    /// Fixed-rate discrete LQR.
    Dlqr,
    /// Co-regulated DLQR: the sampling rate is a controlled state.
    Coreg,
}

/// State names accepted by `--init`, in thesis order.
pub const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
];

pub fn parse_init(overrides: &[String], x0: &mut [f64]) -> Result<()> {
    for o in overrides {
        let Some((name, value)) = o.split_once('=') else {
            bail!("--init {o:?}: expected NAME=VALUE, e.g. phi=0.2");
        };
        let name = name.trim();
        let Some(i) = STATE_NAMES.iter().position(|n| *n == name) else {
            bail!(
                "--init {o:?}: unknown state {name:?}; known: {}",
                STATE_NAMES.join(" ")
            );
        };
        let v: f64 = value
            .trim()
            .parse()
            .with_context(|| format!("--init {o:?}: {value:?} is not a number"))?;
        if !v.is_finite() {
            bail!("--init {o:?}: value must be finite");
        }
        x0[i] = v;
    }
    Ok(())
}

/// Comma-separated finite numbers, `min..=max` of them.
fn numbers(flag: &str, text: &str, min: usize, max: usize) -> Result<Vec<f64>> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{flag} {text:?}: expected comma-separated numbers"))?;
    if v.len() < min || v.len() > max || !v.iter().all(|x| x.is_finite()) {
        bail!(
            "{flag} {text:?}: expected {} finite numbers",
            if min == max {
                min.to_string()
            } else {
                format!("{min} to {max}")
            }
        );
    }
    Ok(v)
}

/// The flight's environment from the mission's tables and the flags; `None`
/// when neither asks for anything (the JSON then reads as before).
pub fn environment(args: &FlyArgs, params: &Params) -> Result<Option<EnvironmentSpec>> {
    // The same file `Mission::load` read: the bundled copy when the path is not here.
    let text = match coreg::files::bundled_mission(&args.mission) {
        Some(t) => t.to_string(),
        None => std::fs::read_to_string(&args.mission)
            .with_context(|| format!("reading {}", args.mission.display()))?,
    };
    let m = MissionEnvironment::from_toml_str(&text, &args.mission)?;
    let mut d = m.disturbance;
    if let Some(w) = &args.wind {
        let v = numbers("--wind", w, 2, 3)?;
        d.wind.steady = [v[1], v[0], v.get(2).copied().unwrap_or(0.0)];
    }
    if let Some(t) = &args.turbulence {
        let level = parse_turbulence(t).map_err(|e| anyhow::anyhow!("--turbulence {e}"))?;
        let altitude = d
            .wind
            .turbulence
            .map(|t| t.altitude)
            .unwrap_or(DEFAULT_TURBULENCE_ALTITUDE);
        d.wind.turbulence = Some(TurbulenceSpec { level, altitude });
    }
    if let Some(h) = args.turbulence_altitude {
        let Some(t) = d.wind.turbulence.as_mut() else {
            bail!("--turbulence-altitude {h}: needs --turbulence (or one in the mission)");
        };
        t.altitude = h;
    }
    for g in &args.gust {
        let v = numbers("--gust", g, 5, 5)?;
        d.wind.gusts.push(Gust {
            t: v[0],
            amplitude: [v[2], v[1], v[3]],
            duration: v[4],
        });
    }
    for k in &args.kick {
        let (kind, rest) = k.split_once(',').unwrap_or((k, ""));
        let v = numbers("--kick", rest, 5, 5)?;
        let mut kick = Kick {
            t: v[0],
            duration: v[1],
            force: [0.0; 3],
            torque: [0.0; 3],
        };
        match kind.trim() {
            "force" => kick.force = [v[3], v[2], v[4]],
            "torque" => kick.torque = [v[2], v[3], v[4]],
            other => bail!("--kick {k:?}: {other:?} is not force or torque"),
        }
        d.kicks.push(kick);
    }
    d.validate()
        .map_err(|e| anyhow::anyhow!("disturbance: {e}"))?;
    let choice = match (args.sensors, m.sensors) {
        (Some(SensorsKind::Ideal), _) => SensorChoice::Ideal,
        (Some(SensorsKind::Mocap), Some(SensorChoice::Mocap(n))) => SensorChoice::Mocap(n),
        (Some(SensorsKind::Mocap), _) => SensorChoice::Mocap(NoiseKind::Gaussian),
        (None, c) => c.unwrap_or(SensorChoice::Ideal),
    };
    let sensors = match (choice, args.noise) {
        (SensorChoice::Ideal, Some(_)) => bail!("--noise needs --sensors mocap"),
        (SensorChoice::Ideal, None) => SensorSpec::Ideal,
        (SensorChoice::Mocap(n), noise) => {
            let Some(sp) = params.sensors else {
                bail!(
                    "{}: --sensors mocap needs a [sensors] section",
                    args.params.display()
                );
            };
            let noise = match noise {
                Some(NoiseArg::Gaussian) => NoiseKind::Gaussian,
                Some(NoiseArg::Arma) => NoiseKind::Arma,
                None => n,
            };
            SensorSpec::Mocap { noise, params: sp }
        }
    };
    let seed = args.seed.or(m.seed);
    let spec = EnvironmentSpec {
        seed: seed.unwrap_or(0),
        disturbance: d,
        sensors,
    };
    Ok((spec.is_active() || seed.is_some()).then_some(spec))
}

pub fn check_rate(rate: f64) -> Result<()> {
    if !(rate.is_finite() && (1.0..=1000.0).contains(&rate)) {
        bail!("--rate {rate}: the sampling rate must lie in [1, 1000] Hz");
    }
    Ok(())
}

pub fn run(args: FlyArgs) -> Result<()> {
    let params = Params::load(&args.params)?;
    let mission = Mission::load(&args.mission)?;
    check_rate(args.rate)?;
    let controller = match args.controller {
        ControllerKind::Dlqr => ControllerSpec::Dlqr { rate_hz: args.rate },
        ControllerKind::Coreg => {
            let Some(cyber) = &params.cyber else {
                bail!(
                    "{}: --controller coreg needs a [cyber] section",
                    args.params.display()
                );
            };
            if let (_, Some(note)) = cyber.effective_rate_min() {
                tracing::info!("note: {note}");
            }
            let rate_ref = args.rate_ref.unwrap_or(cyber.rate_ref);
            if !(rate_ref.is_finite() && rate_ref >= cyber.rate_min && rate_ref <= cyber.rate_max) {
                bail!(
                    "--rate-ref {rate_ref}: must lie in [{}, {}] Hz (cyber.rate_min, cyber.rate_max)",
                    cyber.rate_min,
                    cyber.rate_max
                );
            }
            ControllerSpec::Coreg {
                rate_ref_hz: rate_ref,
                gains: args.gain_source,
            }
        }
    };
    let mut settings = FlightSettings::for_mission(&mission, controller);
    let trajectory_only = [
        ("--traj-time", args.traj_time.is_some()),
        ("--traj-min-time", args.traj_min_time),
        ("--pseudo", args.pseudo),
        ("--rate-plan", args.rate_plan.is_some()),
    ];
    if args.reference == ReferenceKind::Timed {
        if let Some((flag, _)) = trajectory_only.iter().find(|(_, set)| *set) {
            bail!("{flag} needs --reference trajectory");
        }
    }
    if args.reference == ReferenceKind::Trajectory {
        if args.leg_time.is_some() {
            bail!("--leg-time applies to --reference timed; use --traj-time for a trajectory");
        }
        let timing = if args.traj_min_time {
            TrajectoryTiming::Minimum
        } else {
            let t = args.traj_time.unwrap_or_else(|| mission.duration());
            if !(t.is_finite() && t > 0.0 && t <= 1e5) {
                bail!("--traj-time {t}: must be a positive number of seconds (at most 1e5)");
            }
            TrajectoryTiming::Total(t)
        };
        let traj = plan_mission(&mission, &params.vehicle, timing, args.pseudo)?;
        // Default stop time: the trajectory, then the last waypoint held for
        // its leg time (as the timed mode holds it).
        settings.duration =
            traj.duration() + mission.waypoints.last().map(|w| w.leg_time).unwrap_or(0.0);
        settings.reference = ReferenceMode::Trajectory {
            timing,
            pseudo: args.pseudo,
        };
        if let Some(b) = args.rate_plan {
            if args.controller != ControllerKind::Coreg {
                bail!("--rate-plan {b}: only co-regulation follows a rate reference (use --controller coreg)");
            }
            settings.rate_plan = Some(b);
        }
    }
    if let Some(t) = args.leg_time {
        if !(t.is_finite() && t > 0.0) {
            bail!("--leg-time {t}: must be a positive number of seconds");
        }
        settings.leg_time = Some(t);
        settings.duration = t * mission.waypoints.len() as f64;
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0 && d <= 1e5) {
            bail!("--duration {d}: must be a positive number of seconds (at most 1e5)");
        }
        settings.duration = d;
    }
    settings.saturation = args.saturation;
    for (flag, v) in [("--rtol", args.rtol), ("--atol", args.atol)] {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            bail!("{flag} {v}: must lie in (0, 1)");
        }
    }
    settings.tolerances.rtol = args.rtol;
    settings.tolerances.atol = args.atol;
    parse_init(&args.init, &mut settings.initial_state)?;
    if args.ground {
        settings.ground = Ground::Plane {
            z: 0.0,
            crash_speed: 3.0,
        };
    }
    settings.environment = environment(&args, &params)?;
    #[cfg(feature = "telemetry")]
    let mut logger =
        coreg::telemetry::start_for_fly(&args.telemetry, &params, &mission, &settings)?;
    #[cfg(feature = "telemetry")]
    let observer = logger.as_mut().map(|l| l as &mut dyn coreg::sim::Observer);
    #[cfg(not(feature = "telemetry"))]
    let observer = None;
    let flight = fly_observed(&params, &mission, &settings, !args.no_timing, observer)?;
    output::print_flight(&flight);
    if let Some(e) = &flight.estimation {
        println!(
            "  estimate RMS error: position {:.4} m (motion capture {:.4}), attitude {:.5} rad ({:.5}), velocity {:.4} m/s",
            e.rms_position, e.rms_mocap_position, e.rms_attitude, e.rms_mocap_attitude, e.rms_velocity
        );
    }
    if let Some(path) = &args.json {
        output::write_json(path, &output::flight_json(&flight, &params))
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.csv {
        output::write_flight_csv(path, &flight)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    #[cfg(feature = "telemetry")]
    if let Some(l) = logger {
        l.finish()?;
    }
    Ok(())
}
