//! What a validated item asks the autopilot to do ([`ItemAction`]), and the
//! control-rate command shared by missions and COMMAND_LONG.

use super::{cmd, ItemPosition, MissionItem, RATE_REF_MAX_HZ, RATE_REF_MIN_HZ};

/// How the control rate is chosen (`MAV_CMD_USER_1` param2: 0 co-regulated,
/// thesis 4.1.1; 1 fixed-rate DLQR).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlRateMode {
    /// 0: co-regulated, the rate is a state with its own control law
    /// (thesis 4.1.1) and the reference pulls it towards `rate_ref_hz`.
    CoRegulated,
    /// 1: fixed-rate DLQR at the reference rate.
    FixedRate,
}

/// A parsed `MAV_CMD_USER_1` (31010), as a COMMAND_LONG or a mission item;
/// `None` fields were NaN and keep the current setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlRateRequest {
    /// New rate reference x_c,ref in Hz, within [1, 1000].
    pub rate_ref_hz: Option<f32>,
    /// New mode.
    pub mode: Option<ControlRateMode>,
}

/// Why a `MAV_CMD_USER_1` was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ControlRateError {
    /// param1 outside [1, 1000] Hz or infinite.
    #[error("control-rate reference {0} Hz is outside [1, 1000] Hz")]
    RateOutOfRange(f32),
    /// param2 not 0 (co-regulated) or 1 (fixed rate).
    #[error("control-rate mode {0} is neither 0 (co-regulated) nor 1 (fixed rate)")]
    BadMode(f32),
}

/// Parse the parameters of `MAV_CMD_USER_1`: param1 the rate reference in
/// Hz (NaN keeps the current one), param2 the mode (NaN keeps it). Shared by
/// the mission validator and the command protocol so both refuse the same
/// values.
pub fn parse_control_rate(
    param1: f32,
    param2: f32,
) -> Result<ControlRateRequest, ControlRateError> {
    let rate_ref_hz = if param1.is_nan() {
        None
    } else if (RATE_REF_MIN_HZ..=RATE_REF_MAX_HZ).contains(&param1) {
        Some(param1)
    } else {
        return Err(ControlRateError::RateOutOfRange(param1));
    };
    let mode = match param2 {
        v if v.is_nan() => None,
        0.0 => Some(ControlRateMode::CoRegulated),
        1.0 => Some(ControlRateMode::FixedRate),
        v => return Err(ControlRateError::BadMode(v)),
    };
    Ok(ControlRateRequest { rate_ref_hz, mode })
}

/// DO_CHANGE_SPEED's speed (param2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedChange {
    /// NaN or -1: no change.
    Keep,
    /// -2: back to the default (MPC_XY_CRUISE).
    Default,
    /// A speed in m/s.
    Set(f32),
}

/// What a validated item asks the autopilot to do, NaNs already turned into
/// `None` ("keep current / use the default").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemAction {
    /// Fly to `target`, hold there `hold_s` seconds; `acceptance_radius_m`
    /// `None` (NaN or 0, as QGC writes) means "use NAV_ACC_RAD".
    Waypoint {
        /// Where.
        target: ItemPosition,
        /// Hold time, s (NaN -> 0).
        hold_s: f32,
        /// Acceptance radius, m.
        acceptance_radius_m: Option<f32>,
        /// Yaw, degrees (NaN -> keep heading).
        yaw_deg: Option<f32>,
    },
    /// Take off to `target`'s altitude. Latitude/longitude 0/0 is what many
    /// scripts send for "here"; the autopilot decides.
    Takeoff {
        /// Where (altitude is the take-off altitude).
        target: ItemPosition,
        /// Yaw, degrees.
        yaw_deg: Option<f32>,
    },
    /// Land at `target` (altitude NaN: the ground wherever it is).
    Land {
        /// Where.
        target: ItemPosition,
        /// Yaw, degrees.
        yaw_deg: Option<f32>,
    },
    /// Return to launch and land.
    ReturnToLaunch,
    /// Wait this long, s.
    Delay {
        /// Seconds.
        seconds: f32,
    },
    /// Change the speed.
    ChangeSpeed {
        /// 0 airspeed, 1 ground speed, 2 climb, 3 descent (NaN -> None).
        speed_type: Option<u8>,
        /// The speed.
        speed: SpeedChange,
    },
    /// Continue at another item.
    SetCurrent {
        /// The seq (None: -1/NaN, stay).
        seq: Option<u16>,
        /// Reset the mission's progress.
        reset: bool,
    },
    /// Set the control-rate reference and/or mode from here on.
    ControlRate(ControlRateRequest),
    /// DO_JUMP: continue at `target`, `repeat` more times (-1: forever),
    /// then go on past the jump.
    Jump {
        /// The seq to continue at.
        target: u16,
        /// How many times the jump is taken (-1: always).
        repeat: i32,
    },
}

fn opt(v: f32) -> Option<f32> {
    (!v.is_nan()).then_some(v)
}

impl MissionItem {
    /// The typed action of a valid item; `None` for an item that does
    /// nothing in flight (a stored payload command, [`super::catalog::Effect::Stored`],
    /// or a fence or rally item) or that would not pass
    /// [`super::validate_item`]. PX4 flies the loiter items of a multicopter
    /// as a hold at the position, and the VTOL take-off and landing as the
    /// plain ones.
    pub fn action(&self) -> Option<ItemAction> {
        let p = self.params;
        Some(match self.command {
            cmd::NAV_WAYPOINT => ItemAction::Waypoint {
                target: self.position()?,
                hold_s: opt(p[0]).unwrap_or(0.0),
                acceptance_radius_m: opt(p[1]).filter(|r| *r > 0.0),
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_LOITER_TIME => ItemAction::Waypoint {
                target: self.position()?,
                hold_s: p[0],
                acceptance_radius_m: None,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_LOITER_UNLIM => ItemAction::Waypoint {
                target: self.position()?,
                hold_s: f32::INFINITY,
                acceptance_radius_m: None,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_LOITER_TO_ALT => ItemAction::Waypoint {
                target: self.position()?,
                hold_s: 0.0,
                acceptance_radius_m: None,
                yaw_deg: None,
            },
            cmd::DO_JUMP => ItemAction::Jump {
                target: p[0] as u16,
                repeat: p[1] as i32,
            },
            cmd::NAV_TAKEOFF | cmd::NAV_VTOL_TAKEOFF => ItemAction::Takeoff {
                target: self.position()?,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_LAND | cmd::NAV_VTOL_LAND => ItemAction::Land {
                target: self.position()?,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_RETURN_TO_LAUNCH => ItemAction::ReturnToLaunch,
            cmd::NAV_DELAY => ItemAction::Delay { seconds: p[0] },
            cmd::DO_CHANGE_SPEED => ItemAction::ChangeSpeed {
                speed_type: opt(p[0]).map(|t| t as u8),
                speed: match p[1] {
                    v if v.is_nan() || v == -1.0 => SpeedChange::Keep,
                    -2.0 => SpeedChange::Default,
                    v => SpeedChange::Set(v),
                },
            },
            cmd::DO_SET_MISSION_CURRENT => ItemAction::SetCurrent {
                seq: opt(p[0]).filter(|s| *s >= 0.0).map(|s| s as u16),
                reset: p[1] == 1.0,
            },
            cmd::USER_1_CONTROL_RATE => {
                ItemAction::ControlRate(parse_control_rate(p[0], p[1]).ok()?)
            }
            _ => return None,
        })
    }
}
