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

use crate::model::Vec3;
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
