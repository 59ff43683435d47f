//! Everything that pushes the vehicle besides its rotors, as data: the wind
//! ([`super::wind`]) and impulsive kicks (a force or torque held for a while,
//! for disturbance-rejection tests).

use super::dynamics::External;
use super::wind::{WindError, WindSpec};
use super::Vec3;
use serde::{Deserialize, Serialize};

/// A disturbance specification that cannot be flown; the message names the
/// value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DisturbanceError {
    /// The wind (steady, gusts, turbulence).
    #[error(transparent)]
    Wind(#[from] WindError),
    /// A kick with a negative start, a non-positive duration, or a force or
    /// torque that is not finite or too large.
    #[error("kick {index}: start {} s must be >= 0, duration {} s > 0, force {:?} N (at most 1000) and torque {:?} N m (at most 100) finite", kick.t, kick.duration, kick.force, kick.torque)]
    Kick {
        /// Index of the kick in the list.
        index: usize,
        /// The kick as given.
        kick: Kick,
    },
}

/// A force and/or torque held on `[t, t + duration)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kick {
    /// Start, s.
    pub t: f64,
    /// How long it is held, s.
    pub duration: f64,
    /// Force (east, north, up), world frame, N.
    #[serde(default)]
    pub force: [f64; 3],
    /// Torque about the body roll, pitch, yaw axes, N m.
    #[serde(default)]
    pub torque: [f64; 3],
}

impl Kick {
    /// Whether the kick acts at `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.t && t < self.t + self.duration
    }
}

/// The disturbances of one flight.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DisturbanceSpec {
    #[serde(default)]
    pub wind: WindSpec,
    #[serde(default)]
    pub kicks: Vec<Kick>,
}

impl DisturbanceSpec {
    /// No wind and no kicks: the plant takes its undisturbed path.
    pub fn is_none(&self) -> bool {
        self.wind.is_calm() && self.kicks.is_empty()
    }

    /// Check every value; the message names the bad one.
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        self.wind.validate()?;
        for (i, k) in self.kicks.iter().enumerate() {
            let finite = |v: &[f64; 3], lim: f64| v.iter().all(|c| c.is_finite() && c.abs() <= lim);
            let ok = k.t.is_finite()
                && k.t >= 0.0
                && k.duration.is_finite()
                && k.duration > 0.0
                && finite(&k.force, 1e3)
                && finite(&k.torque, 1e2);
            if !ok {
                return Err(DisturbanceError::Kick { index: i, kick: *k });
            }
        }
        Ok(())
    }

    /// The kick forces and torques in force at `t`, added to `ext`.
    pub fn add_kicks(&self, t: f64, ext: &mut External) {
        for k in self.kicks.iter().filter(|k| k.active(t)) {
            ext.force += Vec3::from(k.force);
            ext.torque += Vec3::from(k.torque);
        }
    }

    /// Times inside `(a, b)` where a kick starts or ends: the integrator must
    /// stop there, since the load jumps.
    pub fn breakpoints(&self, a: f64, b: f64, out: &mut Vec<f64>) {
        for k in &self.kicks {
            for s in [k.t, k.t + k.duration] {
                if s > a && s < b {
                    out.push(s);
                }
            }
        }
    }
}
