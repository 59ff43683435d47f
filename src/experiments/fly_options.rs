//! The settings of one `coreg fly` flight from its options, checked: shared
//! by the command line and the Python package, so that both fly the same
//! flight from the same options and refuse bad ones with the same messages
//! (which name the command-line flag at fault).

use crate::control::gains::GainSourceKind;
use crate::experiments::flight::{ControllerSpec, FlightSettings, ReferenceMode};
use crate::guidance::mission::{parse_turbulence, Mission, MissionEnvironment, SensorChoice};
use crate::guidance::trajectory::{plan_mission, TrajectoryTiming};
use crate::model::disturbance::Kick;
use crate::model::rotors::SaturationMode;
use crate::model::wind::{Gust, TurbulenceSpec, DEFAULT_TURBULENCE_ALTITUDE};
use crate::model::Params;
use crate::sensors::{NoiseKind, SensorSpec};
use crate::sim::environment::EnvironmentSpec;
use crate::sim::Ground;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

/// Which controller flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerChoice {
    /// Fixed-rate discrete LQR at `rate`.
    Dlqr,
    /// Co-regulated DLQR: the sampling rate is a controlled state.
    Coreg,
}

/// How the mission becomes a reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceChoice {
    /// Next waypoint at fixed times (thesis Chapters 3-4).
    Timed,
    /// The Chapter 5 LSPB trajectory with acceleration feed-forward.
    Trajectory,
}

/// What the controller reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorsChoice {
    /// The true state (thesis 3.2).
    Ideal,
    /// Motion capture + IMU through a Kalman filter.
    Mocap,
}

/// The options of one flight, as `coreg fly` takes them (see its `--help`
/// for each; the defaults here are the flags' defaults). Disturbance options
/// are the flags' text (e.g. `wind = "3,0"`), parsed by [`FlyOptions::settings`].
#[derive(Debug, Clone)]
pub struct FlyOptions {
    pub params: PathBuf,
    pub mission: PathBuf,
    pub controller: ControllerChoice,
    pub rate: f64,
    pub rate_ref: Option<f64>,
    pub gain_source: GainSourceKind,
    pub reference: ReferenceChoice,
    pub traj_time: Option<f64>,
    pub traj_min_time: bool,
    pub pseudo: bool,
    pub rate_plan: Option<f64>,
    pub leg_time: Option<f64>,
    pub duration: Option<f64>,
    pub saturation: SaturationMode,
    pub rtol: f64,
    pub atol: f64,
    pub init: Vec<String>,
    pub ground: bool,
    pub seed: Option<u64>,
    pub wind: Option<String>,
    pub turbulence: Option<String>,
    pub turbulence_altitude: Option<f64>,
    pub gust: Vec<String>,
    pub kick: Vec<String>,
    pub sensors: Option<SensorsChoice>,
    pub noise: Option<NoiseKind>,
}

impl FlyOptions {
    /// The defaults of `coreg fly MISSION`.
    pub fn new(mission: PathBuf) -> Self {
        FlyOptions {
            params: PathBuf::from("params/hummingbird.toml"),
            mission,
            controller: ControllerChoice::Dlqr,
            rate: 1000.0,
            rate_ref: None,
            gain_source: GainSourceKind::Schedule,
            reference: ReferenceChoice::Timed,
            traj_time: None,
            traj_min_time: false,
            pseudo: false,
            rate_plan: None,
            leg_time: None,
            duration: None,
            saturation: SaturationMode::Rotor,
            rtol: 1e-6,
            atol: 1e-9,
            init: Vec::new(),
            ground: false,
            seed: None,
            wind: None,
            turbulence: None,
            turbulence_altitude: None,
            gust: Vec::new(),
            kick: Vec::new(),
            sensors: None,
            noise: None,
        }
    }
}

/// A flight ready to fly: what [`FlyOptions::settings`] made of the options.
pub struct PreparedFlight {
    pub params: Params,
    pub mission: Mission,
    pub settings: FlightSettings,
    /// Remarks for the user (e.g. a rate floor raised to what the vehicle
    /// can hold), printed by the command line as `note: ...`.
    pub notes: Vec<String>,
}

/// State names accepted by `--init`, in thesis order.
pub const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
];

/// Apply `--init NAME=VALUE` overrides to an initial state.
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

/// `--rate`: a fixed sampling rate the engine can fly.
pub fn check_rate(rate: f64) -> Result<()> {
    if !(rate.is_finite() && (1.0..=1000.0).contains(&rate)) {
        bail!("--rate {rate}: the sampling rate must lie in [1, 1000] Hz");
    }
    Ok(())
}

impl FlyOptions {
    /// Load the parameters and the mission and build the flight's settings,
    /// refusing options that contradict each other or lie out of range.
    pub fn prepare(&self) -> Result<PreparedFlight> {
        let params = Params::load(&self.params)?;
        let mission = Mission::load(&self.mission)?;
        // The same file `Mission::load` read: the bundled copy when the path is not here.
        let text = match crate::files::bundled_mission(&self.mission) {
            Some(t) => t.to_string(),
            None => std::fs::read_to_string(&self.mission)
                .with_context(|| format!("reading {}", self.mission.display()))?,
        };
        self.prepare_with(params, mission, &text)
    }

    /// [`FlyOptions::prepare`] for parameters and a mission already loaded;
    /// `mission_text` is the mission's TOML (its `[disturbance]` and
    /// `[sensors]` tables are read from it).
    pub fn prepare_with(
        &self,
        params: Params,
        mission: Mission,
        mission_text: &str,
    ) -> Result<PreparedFlight> {
        let mut notes = Vec::new();
        check_rate(self.rate)?;
        let controller = match self.controller {
            ControllerChoice::Dlqr => ControllerSpec::Dlqr { rate_hz: self.rate },
            ControllerChoice::Coreg => {
                let Some(cyber) = &params.cyber else {
                    bail!(
                        "{}: --controller coreg needs a [cyber] section",
                        self.params.display()
                    );
                };
                if let (_, Some(note)) = cyber.effective_rate_min() {
                    notes.push(note);
                }
                let rate_ref = self.rate_ref.unwrap_or(cyber.rate_ref);
                if !(rate_ref.is_finite()
                    && rate_ref >= cyber.rate_min
                    && rate_ref <= cyber.rate_max)
                {
                    bail!(
                        "--rate-ref {rate_ref}: must lie in [{}, {}] Hz (cyber.rate_min, cyber.rate_max)",
                        cyber.rate_min,
                        cyber.rate_max
                    );
                }
                ControllerSpec::Coreg {
                    rate_ref_hz: rate_ref,
                    gains: self.gain_source,
                }
            }
        };
        let mut settings = FlightSettings::for_mission(&mission, controller);
        self.reference_into(&params, &mission, &mut settings)?;
        if let Some(t) = self.leg_time {
            if !(t.is_finite() && t > 0.0) {
                bail!("--leg-time {t}: must be a positive number of seconds");
            }
            settings.leg_time = Some(t);
            settings.duration = t * mission.waypoints.len() as f64;
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0 && d <= 1e5) {
                bail!("--duration {d}: must be a positive number of seconds (at most 1e5)");
            }
            settings.duration = d;
        }
        settings.saturation = self.saturation;
        for (flag, v) in [("--rtol", self.rtol), ("--atol", self.atol)] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                bail!("{flag} {v}: must lie in (0, 1)");
            }
        }
        settings.tolerances.rtol = self.rtol;
        settings.tolerances.atol = self.atol;
        parse_init(&self.init, &mut settings.initial_state)?;
        if self.ground {
            settings.ground = Ground::Plane {
                z: 0.0,
                crash_speed: 3.0,
            };
        }
        settings.environment = self.environment(&params, mission_text)?;
        Ok(PreparedFlight {
            params,
            mission,
            settings,
            notes,
        })
    }

    /// The reference mode and the stop time it implies.
    fn reference_into(
        &self,
        params: &Params,
        mission: &Mission,
        settings: &mut FlightSettings,
    ) -> Result<()> {
        let trajectory_only = [
            ("--traj-time", self.traj_time.is_some()),
            ("--traj-min-time", self.traj_min_time),
            ("--pseudo", self.pseudo),
            ("--rate-plan", self.rate_plan.is_some()),
        ];
        if self.reference == ReferenceChoice::Timed {
            if let Some((flag, _)) = trajectory_only.iter().find(|(_, set)| *set) {
                bail!("{flag} needs --reference trajectory");
            }
            return Ok(());
        }
        if self.leg_time.is_some() {
            bail!("--leg-time applies to --reference timed; use --traj-time for a trajectory");
        }
        if self.traj_time.is_some() && self.traj_min_time {
            bail!("--traj-time and --traj-min-time exclude each other");
        }
        let timing = if self.traj_min_time {
            TrajectoryTiming::Minimum
        } else {
            let t = self.traj_time.unwrap_or_else(|| mission.duration());
            if !(t.is_finite() && t > 0.0 && t <= 1e5) {
                bail!("--traj-time {t}: must be a positive number of seconds (at most 1e5)");
            }
            TrajectoryTiming::Total(t)
        };
        let traj = plan_mission(mission, &params.vehicle, timing, self.pseudo)?;
        // Default stop time: the trajectory, then the last waypoint held for
        // its leg time (as the timed mode holds it).
        settings.duration =
            traj.duration() + mission.waypoints.last().map(|w| w.leg_time).unwrap_or(0.0);
        settings.reference = ReferenceMode::Trajectory {
            timing,
            pseudo: self.pseudo,
        };
        if let Some(b) = self.rate_plan {
            if self.controller != ControllerChoice::Coreg {
                bail!("--rate-plan {b}: only co-regulation follows a rate reference (use --controller coreg)");
            }
            settings.rate_plan = Some(b);
        }
        Ok(())
    }

    /// The flight's environment from the mission's tables and the options;
    /// `None` when neither asks for anything (the JSON then reads as before).
    fn environment(&self, params: &Params, mission_text: &str) -> Result<Option<EnvironmentSpec>> {
        let m = MissionEnvironment::from_toml_str(mission_text, &self.mission)?;
        let mut d = m.disturbance;
        if let Some(w) = &self.wind {
            let v = numbers("--wind", w, 2, 3)?;
            d.wind.steady = [v[1], v[0], v.get(2).copied().unwrap_or(0.0)];
        }
        if let Some(t) = &self.turbulence {
            let level = parse_turbulence(t).map_err(|e| anyhow::anyhow!("--turbulence {e}"))?;
            let altitude = d
                .wind
                .turbulence
                .map(|t| t.altitude)
                .unwrap_or(DEFAULT_TURBULENCE_ALTITUDE);
            d.wind.turbulence = Some(TurbulenceSpec { level, altitude });
        }
        if let Some(h) = self.turbulence_altitude {
            let Some(t) = d.wind.turbulence.as_mut() else {
                bail!("--turbulence-altitude {h}: needs --turbulence (or one in the mission)");
            };
            t.altitude = h;
        }
        for g in &self.gust {
            let v = numbers("--gust", g, 5, 5)?;
            d.wind.gusts.push(Gust {
                t: v[0],
                amplitude: [v[2], v[1], v[3]],
                duration: v[4],
            });
        }
        for k in &self.kick {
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
        let choice = match (self.sensors, m.sensors) {
            (Some(SensorsChoice::Ideal), _) => SensorChoice::Ideal,
            (Some(SensorsChoice::Mocap), Some(SensorChoice::Mocap(n))) => SensorChoice::Mocap(n),
            (Some(SensorsChoice::Mocap), _) => SensorChoice::Mocap(NoiseKind::Gaussian),
            (None, c) => c.unwrap_or(SensorChoice::Ideal),
        };
        let sensors = match (choice, self.noise) {
            (SensorChoice::Ideal, Some(_)) => bail!("--noise needs --sensors mocap"),
            (SensorChoice::Ideal, None) => SensorSpec::Ideal,
            (SensorChoice::Mocap(n), noise) => {
                let Some(sp) = params.sensors else {
                    bail!(
                        "{}: --sensors mocap needs a [sensors] section",
                        self.params.display()
                    );
                };
                SensorSpec::Mocap {
                    noise: noise.unwrap_or(n),
                    params: sp,
                }
            }
        };
        let seed = self.seed.or(m.seed);
        let spec = EnvironmentSpec {
            seed: seed.unwrap_or(0),
            disturbance: d,
            sensors,
        };
        Ok((spec.is_active() || seed.is_some()).then_some(spec))
    }
}
