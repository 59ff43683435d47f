//! `coreg fly MISSION`: one headless flight.

use anyhow::{bail, Context, Result};
use clap::Args;
use coreg::control::gains::GainSourceKind;
use coreg::experiments::flight::{fly_observed, ControllerSpec, FlightSettings, ReferenceMode};
use coreg::experiments::output;
use coreg::guidance::mission::Mission;
use coreg::guidance::trajectory::{plan_mission, TrajectoryTiming};
use coreg::model::rotors::SaturationMode;
use coreg::model::Params;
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
                eprintln!("note: {note}");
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
    #[cfg(feature = "telemetry")]
    let mut logger =
        coreg::telemetry::start_for_fly(&args.telemetry, &params, &mission, &settings)?;
    #[cfg(feature = "telemetry")]
    let observer = logger.as_mut().map(|l| l as &mut dyn coreg::sim::Observer);
    #[cfg(not(feature = "telemetry"))]
    let observer = None;
    let flight = fly_observed(&params, &mission, &settings, true, observer)?;
    output::print_flight(&flight);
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
