//! The local mission file format (`missions/*.toml`): ENU waypoints in metres
//! with a leg time per waypoint.
//!
//! ```toml
//! name = "step"
//! description = "origin to (1, 1, 1), held"
//! start = [0.0, 0.0, 0.0]   # m, initial position (optional, default origin)
//! leg_time = 10.0           # s, default time each waypoint stays the reference
//!
//! [[waypoint]]
//! position = [1.0, 1.0, 1.0]  # m, ENU
//! leg_time = 10.0             # s, optional, overrides the default
//! rate_ref = 30.0             # Hz, optional control-rate reference from here on
//! ```
//!
//! The mission lasts the sum of the leg times: the last waypoint's leg time is
//! how long it is held.
//!
//! Optional tables describe the flight's environment
//! ([`MissionEnvironment::from_toml_str`]); vectors name their axes, since
//! the command line gives winds as north, east, up:
//!
//! ```toml
//! [disturbance]
//! seed = 7                                   # optional, `--seed` overrides
//! wind = { north = 3.0, east = 0.0, up = 0.0 }   # m/s, velocity of the air
//! turbulence = "light"                       # light | moderate | severe | sigma in m/s
//! turbulence_altitude = 10.0                 # m, for the Dryden lengths (default 10)
//! [[disturbance.gust]]                       # 1-cosine, peak at mid-gust
//! t = 2.0                                    # s, start
//! duration = 1.0                             # s
//! north = 2.0                                # m/s peak (east, up too)
//! [[disturbance.kick]]
//! t = 5.0                                    # s
//! duration = 0.1                             # s
//! force = { north = 1.0 }                    # N, world frame (east, up too)
//! torque = { roll = 0.01 }                   # N m, body axes (pitch, yaw too)
//!
//! [sensors]
//! kind = "mocap"                             # ideal | mocap
//! noise = "arma"                             # gaussian | arma
//! ```

use crate::model::disturbance::{DisturbanceSpec, Kick};
use crate::model::wind::{Gust, TurbulenceLevel, TurbulenceSpec, DEFAULT_TURBULENCE_ALTITUDE};
use crate::model::Vec3;
use crate::sensors::NoiseKind;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// One waypoint of a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    /// Position, m, ENU.
    pub position: Vec3,
    /// Time this waypoint stays the reference before the next one, s.
    pub leg_time: f64,
    /// Control-rate reference from this waypoint on, Hz.
    pub rate_ref: Option<f64>,
}

impl Waypoint {
    /// A waypoint with a leg time and no rate reference.
    pub fn at(position: Vec3, leg_time: f64) -> Self {
        Waypoint {
            position,
            leg_time,
            rate_ref: None,
        }
    }
}

/// A validated mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub name: String,
    pub description: String,
    /// Initial position of the vehicle, m.
    pub start: Vec3,
    pub waypoints: Vec<Waypoint>,
}

impl Mission {
    /// Total mission time, the sum of the leg times, s.
    pub fn duration(&self) -> f64 {
        self.waypoints.iter().map(|w| w.leg_time).sum()
    }

    /// Parse and validate TOML text; `origin` names the file in messages.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, MissionError> {
        let raw: RawMission = toml::from_str(text).map_err(|e| MissionError::Parse {
            file: origin.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let bad = |field: String, reason: &str| MissionError::Invalid {
            file: origin.to_path_buf(),
            field,
            reason: reason.to_string(),
        };
        if raw.waypoint.is_empty() {
            return Err(bad(
                "waypoint".into(),
                "a mission needs at least one [[waypoint]]",
            ));
        }
        if raw.waypoint.len() > MAX_WAYPOINTS {
            return Err(bad(
                "waypoint".into(),
                &format!(
                    "{} waypoints exceed the limit of {MAX_WAYPOINTS}",
                    raw.waypoint.len()
                ),
            ));
        }
        let start = raw.start.unwrap_or([0.0; 3]);
        check_point(&start).map_err(|r| bad("start".into(), r))?;
        if let Some(t) = raw.leg_time {
            check_leg_time(t).map_err(|r| bad("leg_time".into(), r))?;
        }
        let mut waypoints = Vec::with_capacity(raw.waypoint.len());
        for (i, w) in raw.waypoint.iter().enumerate() {
            check_point(&w.position).map_err(|r| bad(format!("waypoint[{i}].position"), r))?;
            let leg_time = match (w.leg_time, raw.leg_time) {
                (Some(t), _) | (None, Some(t)) => t,
                (None, None) => {
                    return Err(bad(
                        format!("waypoint[{i}].leg_time"),
                        "missing, and the mission has no default leg_time",
                    ))
                }
            };
            check_leg_time(leg_time).map_err(|r| bad(format!("waypoint[{i}].leg_time"), r))?;
            if let Some(r) = w.rate_ref {
                if !(r.is_finite() && r > 0.0) {
                    return Err(bad(
                        format!("waypoint[{i}].rate_ref"),
                        "must be a positive number of Hz",
                    ));
                }
            }
            waypoints.push(Waypoint {
                position: Vec3::from(w.position),
                leg_time,
                rate_ref: w.rate_ref,
            });
        }
        Ok(Mission {
            name: raw.name,
            description: raw.description.unwrap_or_default(),
            start: Vec3::from(start),
            waypoints,
        })
    }
}

/// Largest mission accepted from a file.
pub const MAX_WAYPOINTS: usize = 10_000;
/// Largest coordinate magnitude accepted, m.
pub const MAX_COORDINATE: f64 = 1.0e5;

fn check_point(p: &[f64; 3]) -> Result<(), &'static str> {
    if p.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE) {
        Ok(())
    } else {
        Err("coordinates must be finite and within 100 km of the origin")
    }
}

fn check_leg_time(t: f64) -> Result<(), &'static str> {
    if t.is_finite() && t > 0.0 && t <= 1.0e5 {
        Ok(())
    } else {
        Err("must be a positive, finite number of seconds (at most 1e5)")
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMission {
    name: String,
    description: Option<String>,
    start: Option<[f64; 3]>,
    leg_time: Option<f64>,
    #[serde(default)]
    waypoint: Vec<RawWaypoint>,
    /// Read by [`MissionEnvironment::from_toml_str`].
    #[allow(dead_code)]
    disturbance: Option<toml::Value>,
    #[allow(dead_code)]
    sensors: Option<toml::Value>,
}

/// Which sensors a flight uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorChoice {
    /// Full-state feedback (thesis 3.2).
    Ideal,
    /// Motion capture and IMU with this noise, and the estimator.
    Mocap(NoiseKind),
}

/// The `[disturbance]` and `[sensors]` tables of a mission file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MissionEnvironment {
    pub seed: Option<u64>,
    pub disturbance: DisturbanceSpec,
    pub sensors: Option<SensorChoice>,
}

impl MissionEnvironment {
    /// Parse the environment tables of a mission file (absent tables give
    /// the default: no disturbance, sensors not chosen). Values are
    /// validated; `origin` names the file in messages.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, MissionError> {
        let parse = |message: String| MissionError::Parse {
            file: origin.to_path_buf(),
            message,
        };
        let raw: RawEnvironment =
            toml::from_str(text).map_err(|e| parse(e.to_string().trim_end().to_string()))?;
        let mut env = MissionEnvironment::default();
        if let Some(d) = raw.disturbance {
            env.seed = d.seed;
            let w = &mut env.disturbance.wind;
            w.steady = d.wind.unwrap_or_default().enu();
            w.turbulence = match d.turbulence {
                None => None,
                Some(t) => Some(TurbulenceSpec {
                    level: t
                        .level()
                        .map_err(|r| invalid(origin, "disturbance.turbulence", &r))?,
                    altitude: d.turbulence_altitude.unwrap_or(DEFAULT_TURBULENCE_ALTITUDE),
                }),
            };
            w.gusts = d
                .gust
                .iter()
                .map(|g| Gust {
                    t: g.t,
                    duration: g.duration,
                    amplitude: [g.east, g.north, g.up],
                })
                .collect();
            env.disturbance.kicks = d
                .kick
                .iter()
                .map(|k| Kick {
                    t: k.t,
                    duration: k.duration,
                    force: k.force.unwrap_or_default().enu(),
                    torque: k
                        .torque
                        .map(|q| [q.roll, q.pitch, q.yaw])
                        .unwrap_or_default(),
                })
                .collect();
            env.disturbance
                .validate()
                .map_err(|r| invalid(origin, "disturbance", &r))?;
        }
        if let Some(s) = raw.sensors {
            env.sensors = Some(match (s.kind.as_str(), s.noise.as_deref()) {
                ("ideal", None) => SensorChoice::Ideal,
                ("mocap", None | Some("gaussian")) => SensorChoice::Mocap(NoiseKind::Gaussian),
                ("mocap", Some("arma")) => SensorChoice::Mocap(NoiseKind::Arma),
                ("ideal", Some(_)) => {
                    return Err(invalid(
                        origin,
                        "sensors.noise",
                        "ideal sensors have no noise",
                    ))
                }
                ("mocap", Some(n)) => {
                    return Err(invalid(
                        origin,
                        "sensors.noise",
                        format!("{n:?}: expected \"gaussian\" or \"arma\""),
                    ))
                }
                (k, _) => {
                    return Err(invalid(
                        origin,
                        "sensors.kind",
                        format!("{k:?}: expected \"ideal\" or \"mocap\""),
                    ))
                }
            });
        }
        Ok(env)
    }
}

fn invalid(origin: &Path, field: &str, reason: impl std::fmt::Display) -> MissionError {
    MissionError::Invalid {
        file: origin.to_path_buf(),
        field: field.to_string(),
        reason: reason.to_string(),
    }
}

#[derive(Deserialize)]
struct RawEnvironment {
    disturbance: Option<RawDisturbance>,
    sensors: Option<RawSensors>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisturbance {
    seed: Option<u64>,
    wind: Option<Neu>,
    turbulence: Option<RawTurbulence>,
    turbulence_altitude: Option<f64>,
    #[serde(default)]
    gust: Vec<RawGust>,
    #[serde(default)]
    kick: Vec<RawKick>,
}

#[derive(Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct Neu {
    #[serde(default)]
    north: f64,
    #[serde(default)]
    east: f64,
    #[serde(default)]
    up: f64,
}

impl Neu {
    fn enu(self) -> [f64; 3] {
        [self.east, self.north, self.up]
    }
}

#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct Rpy {
    #[serde(default)]
    roll: f64,
    #[serde(default)]
    pitch: f64,
    #[serde(default)]
    yaw: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawTurbulence {
    Name(String),
    Sigma(f64),
}

impl RawTurbulence {
    fn level(&self) -> Result<TurbulenceLevel, TurbulenceParseError> {
        match self {
            RawTurbulence::Sigma(s) => Ok(TurbulenceLevel::Sigma(*s)),
            RawTurbulence::Name(n) => parse_turbulence(n),
        }
    }
}

/// A turbulence level that is neither a name nor a usable intensity (the
/// text as given).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?}: expected light, moderate, severe or a sigma in m/s (>= 0)")]
pub struct TurbulenceParseError(pub String);

/// `light`, `moderate`, `severe`, or a horizontal intensity in m/s.
pub fn parse_turbulence(text: &str) -> Result<TurbulenceLevel, TurbulenceParseError> {
    match text.trim() {
        "light" => Ok(TurbulenceLevel::Light),
        "moderate" => Ok(TurbulenceLevel::Moderate),
        "severe" => Ok(TurbulenceLevel::Severe),
        other => other
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(TurbulenceLevel::Sigma)
            .ok_or_else(|| TurbulenceParseError(other.to_string())),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGust {
    t: f64,
    duration: f64,
    #[serde(default)]
    north: f64,
    #[serde(default)]
    east: f64,
    #[serde(default)]
    up: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKick {
    t: f64,
    duration: f64,
    force: Option<Neu>,
    torque: Option<Rpy>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensors {
    kind: String,
    noise: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWaypoint {
    position: [f64; 3],
    leg_time: Option<f64>,
    rate_ref: Option<f64>,
}

/// A mission file could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: `{field}`: {reason}")]
    Invalid {
        file: PathBuf,
        field: String,
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Mission, String> {
        Mission::from_toml_str(text, Path::new("m.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn defaults_and_overrides() {
        let m = parse(
            "name = \"a\"\nleg_time = 2.0\n[[waypoint]]\nposition = [1,2,3]\n[[waypoint]]\nposition = [0,0,1]\nleg_time = 5\nrate_ref = 30\n",
        )
        .unwrap();
        assert_eq!(m.waypoints[0].leg_time, 2.0);
        assert_eq!(m.waypoints[1].leg_time, 5.0);
        assert_eq!(m.waypoints[1].rate_ref, Some(30.0));
        assert_eq!(m.duration(), 7.0);
    }

    #[test]
    fn environment_tables() {
        let text = "name = \"a\"\nleg_time = 1\n[[waypoint]]\nposition = [0,0,0]\n\
            [disturbance]\nseed = 3\nwind = { north = 3.0 }\nturbulence = \"light\"\n\
            [[disturbance.gust]]\nt = 1\nduration = 2\neast = 1.5\n\
            [[disturbance.kick]]\nt = 4\nduration = 0.1\ntorque = { roll = 0.01 }\n\
            [sensors]\nkind = \"mocap\"\nnoise = \"arma\"\n";
        let p = Path::new("m.toml");
        assert!(Mission::from_toml_str(text, p).is_ok());
        let e = MissionEnvironment::from_toml_str(text, p).unwrap();
        assert_eq!(e.seed, Some(3));
        assert_eq!(e.disturbance.wind.steady, [0.0, 3.0, 0.0]);
        assert_eq!(e.disturbance.wind.gusts[0].amplitude, [1.5, 0.0, 0.0]);
        assert_eq!(e.disturbance.kicks[0].torque, [0.01, 0.0, 0.0]);
        assert_eq!(e.sensors, Some(SensorChoice::Mocap(NoiseKind::Arma)));
        let bad = text.replace("duration = 2", "duration = -2");
        let err = MissionEnvironment::from_toml_str(&bad, p)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("disturbance") && err.contains("gust 0"),
            "{err}"
        );
        let bad = text.replace("\"arma\"", "\"pink\"");
        let err = MissionEnvironment::from_toml_str(&bad, p)
            .unwrap_err()
            .to_string();
        assert!(err.contains("sensors.noise"), "{err}");
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse("name = \"a\"\n[[waypoint]]\nposition = [1,2,3]\n").unwrap_err();
        assert!(
            e.contains("m.toml") && e.contains("waypoint[0].leg_time"),
            "{e}"
        );
        let e =
            parse("name = \"a\"\nleg_time = 1\n[[waypoint]]\nposition = [1,nan,3]\n").unwrap_err();
        assert!(e.contains("waypoint[0].position"), "{e}");
        let e =
            parse("name = \"a\"\nleg_time = -1\n[[waypoint]]\nposition = [1,2,3]\n").unwrap_err();
        assert!(e.contains("leg_time"), "{e}");
        let e = parse("name = \"a\"\nleg_time = 1\n").unwrap_err();
        assert!(e.contains("at least one"), "{e}");
        let e = parse("name = \"a\"\nleg_time = 1\n[[waypoint]]\nposition = [1,2]\n").unwrap_err();
        assert!(e.contains("m.toml"), "{e}");
        let e = parse("name = \"a\"\nleg_time = 1\nspeed = 3\n[[waypoint]]\nposition = [1,2,3]\n")
            .unwrap_err();
        assert!(e.contains("speed"), "{e}");
    }
}
