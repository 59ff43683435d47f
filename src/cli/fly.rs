//! `coreg fly MISSION`: one headless flight.

use anyhow::{Context, Result};
use clap::Args;
use coreg::control::gains::GainSourceKind;
use coreg::experiments::flight::fly_observed;
use coreg::experiments::fly_options::{
    ControllerChoice, FlyOptions, PreparedFlight, ReferenceChoice, SensorsChoice,
};
use coreg::experiments::output;
use coreg::model::rotors::SaturationMode;
use coreg::sensors::NoiseKind;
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

impl FlyArgs {
    /// The flight's options, for [`FlyOptions::prepare`].
    pub fn options(&self) -> FlyOptions {
        FlyOptions {
            params: self.params.clone(),
            mission: self.mission.clone(),
            controller: match self.controller {
                ControllerKind::Dlqr => ControllerChoice::Dlqr,
                ControllerKind::Coreg => ControllerChoice::Coreg,
            },
            rate: self.rate,
            rate_ref: self.rate_ref,
            gain_source: self.gain_source,
            reference: match self.reference {
                ReferenceKind::Timed => ReferenceChoice::Timed,
                ReferenceKind::Trajectory => ReferenceChoice::Trajectory,
            },
            traj_time: self.traj_time,
            traj_min_time: self.traj_min_time,
            pseudo: self.pseudo,
            rate_plan: self.rate_plan,
            leg_time: self.leg_time,
            duration: self.duration,
            saturation: self.saturation,
            rtol: self.rtol,
            atol: self.atol,
            init: self.init.clone(),
            ground: self.ground,
            seed: self.seed,
            wind: self.wind.clone(),
            turbulence: self.turbulence.clone(),
            turbulence_altitude: self.turbulence_altitude,
            gust: self.gust.clone(),
            kick: self.kick.clone(),
            sensors: self.sensors.map(|s| match s {
                SensorsKind::Ideal => SensorsChoice::Ideal,
                SensorsKind::Mocap => SensorsChoice::Mocap,
            }),
            noise: self.noise.map(|n| match n {
                NoiseArg::Gaussian => NoiseKind::Gaussian,
                NoiseArg::Arma => NoiseKind::Arma,
            }),
        }
    }
}

pub fn run(args: FlyArgs) -> Result<()> {
    let PreparedFlight {
        params,
        mission,
        settings,
        notes,
    } = args.options().prepare()?;
    for note in notes {
        tracing::info!("note: {note}");
    }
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
