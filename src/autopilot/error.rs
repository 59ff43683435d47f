//! Why the autopilot refused parameters, a home or a mission.

use super::params::AutopilotParamsError;
use crate::model::Vec3;
use thiserror::Error;

/// An input the autopilot cannot take; the message names what was wrong and
/// where (a parameter, a mission item and its seq, the home position).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AutopilotError {
    /// A parameter set that fails [`super::AutopilotParams::validate`].
    #[error(transparent)]
    Params(#[from] AutopilotParamsError),
    /// A home position that is not finite.
    #[error("home {0:?} is not finite")]
    Home(Vec3),
    /// A mission upload with an invalid item (the active mission is kept).
    #[error("{0}")]
    Mission(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_the_bare_reason() {
        let p = AutopilotError::Params(AutopilotParamsError::NotPositive {
            name: "NAV_ACC_RAD",
            value: -1.0,
        });
        assert_eq!(
            p.to_string(),
            "NAV_ACC_RAD = -1: must be finite and positive"
        );
        let h = AutopilotError::Home(Vec3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(
            h.to_string(),
            format!("home {:?} is not finite", Vec3::new(f64::NAN, 0.0, 0.0))
        );
        let m = AutopilotError::Mission("mission item 1: seq 3 appears twice".into());
        assert_eq!(m.to_string(), "mission item 1: seq 3 appears twice");
    }
}
