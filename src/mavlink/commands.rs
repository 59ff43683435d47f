//! COMMAND_LONG / COMMAND_INT decoding: each
//! command becomes one [`Action`] that the daemon turns into exactly one
//! final COMMAND_ACK from the vehicle, targeted to the sender.
//!
//! NaN (what MAVSDK sends for unset parameters) and, where 0 is not a
//! meaningful value (altitudes, lat/lon of take-off and land), 0 mean
//! "keep current / default".
//!
//! # Frames of the location commands
//!
//! One rule, in `location_altitude`, for the commands that carry a
//! position (NAV_TAKEOFF, DO_ORBIT, DO_SET_HOME with a location,
//! DO_REPOSITION):
//! - COMMAND_LONG (no frame), MAV_FRAME_GLOBAL and GLOBAL_INT: latitude,
//!   longitude, altitude AMSL. This is how PX4 reads every one of them
//!   (v1.15/1.16 and main: `MavlinkReceiver::handle_message_command_int`
//!   copies `z` into param7 whatever the frame, and the navigator,
//!   `FlightTaskOrbit` and `HomePosition` take param7 as AMSL).
//! - GLOBAL_RELATIVE_ALT(_INT): DO_ORBIT and DO_SET_HOME read the altitude
//!   AMSL, as PX4 does, because MAVSDK depends on it: its `do_orbit` and
//!   `set_home` send an AMSL altitude in a COMMAND_INT left at
//!   `MavlinkCommandSender::CommandInt`'s default frame, GLOBAL_RELATIVE_ALT.
//!   DO_REPOSITION and NAV_TAKEOFF read it above home, as the frame says:
//!   no common client sends them an AMSL altitude in that frame (MAVSDK's
//!   `goto_location` and QGroundControl's "go to" send DO_REPOSITION in
//!   GLOBAL / GLOBAL_INT, their take-offs go as COMMAND_LONG), so this
//!   differs from PX4 only where PX4 would fly to an altitude hundreds of
//!   metres below the ground (PX4 issue 28257).
//! - Every other frame (local, terrain, mission, body) is refused with
//!   MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME and the reason, as PX4 main
//!   answers a COMMAND_INT frame it cannot honour (pull request 26408).

use super::dialect::*;
use super::frames::GeoOrigin;
use super::mission_protocol::{parse_control_rate, ControlRateMode};
use super::streams::{mode_from_px4, mode_of_standard};
use crate::autopilot::yaw::wrap_pi;
use crate::autopilot::{Command, OrbitCommand, OrbitYaw, Reposition};
use crate::model::Vec3;

/// MAV_CMD_USER_1 (31010): the project's control-rate reference command.
pub const CMD_USER_1_CONTROL_RATE: u32 = 31010;

/// The command parameters, the same for both encodings: `x`, `y` in
/// degrees (COMMAND_LONG param5/6; COMMAND_INT x/y * 1e-7 for global frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandArgs {
    /// MAV_CMD number.
    pub command: u32,
    /// param1..param4.
    pub p: [f32; 4],
    /// param5 / x, decoded.
    pub x: f64,
    /// param6 / y, decoded.
    pub y: f64,
    /// param7 / z.
    pub z: f32,
    /// The frame (COMMAND_INT), None for COMMAND_LONG (global, AMSL).
    pub frame: Option<MavFrame>,
}

impl CommandArgs {
    /// From a COMMAND_LONG.
    pub fn from_long(d: &COMMAND_LONG_DATA) -> Self {
        CommandArgs {
            command: d.command as u32,
            p: [d.param1, d.param2, d.param3, d.param4],
            x: d.param5 as f64,
            y: d.param6 as f64,
            z: d.param7,
            frame: None,
        }
    }

    /// From a SET_MODE message (id 11), as PX4's receiver turns it into
    /// DO_SET_MODE: param1 the base mode, param2 / param3 the PX4 main and
    /// sub mode from bytes 2 and 3 of `custom_mode` (`px4_custom_mode.h`,
    /// the union `{ u16 reserved; u8 main_mode; u8 sub_mode }`).
    // SET_MODE is deprecated in the XML but is what QGroundControl sends.
    #[allow(deprecated)]
    pub fn from_set_mode(d: &SET_MODE_DATA) -> Self {
        CommandArgs {
            command: 176,
            p: [
                d.base_mode.bits() as f32,
                ((d.custom_mode >> 16) & 0xff) as f32,
                ((d.custom_mode >> 24) & 0xff) as f32,
                0.0,
            ],
            x: 0.0,
            y: 0.0,
            z: 0.0,
            frame: None,
        }
    }

    /// From a COMMAND_INT (x/y scaled 1e-7 for global frames, 1e-4 m for
    /// local frames, as MISSION_ITEM_INT).
    pub fn from_int(d: &COMMAND_INT_DATA) -> Self {
        let scale = match d.frame {
            MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_LOCAL_ENU => 1e-4,
            _ => 1e-7,
        };
        CommandArgs {
            command: d.command as u32,
            p: [d.param1, d.param2, d.param3, d.param4],
            x: d.x as f64 * scale,
            y: d.y as f64 * scale,
            z: d.z,
            frame: Some(d.frame),
        }
    }
}

/// What a command asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Pass to the autopilot.
    Autopilot(Command),
    /// REQUEST_MESSAGE / REQUEST_AUTOPILOT_CAPABILITIES: send this message id.
    /// MAV_CMD_REQUEST_MESSAGE: the message id and param2 (AVAILABLE_MODES
    /// reads it as the mode index, 0 for all).
    RequestMessage(u32, f32),
    /// SET_MESSAGE_INTERVAL on the link the command came from.
    SetMessageInterval { msg_id: u32, interval_us: f32 },
    /// DO_SET_MISSION_CURRENT (param1, param2 as received).
    SetMissionCurrent { p1: f32, p2: f32 },
    /// Refused before reaching the autopilot: DENIED with a reason.
    Denied(String),
    /// Refused before reaching the autopilot with another result (an
    /// unsupported flag or frame), and why.
    Refused(MavResult, String),
    /// MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN for the autopilot (param1).
    RebootShutdown(RebootRequest),
    /// Not implemented: UNSUPPORTED.
    Unsupported,
}

/// MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1 as PX4's `Commander.cpp` reads
/// it (`const int param1 = cmd.param1`, truncated).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RebootRequest {
    /// 0: nothing for the autopilot (ACCEPTED).
    Nothing,
    /// 1: reboot (refused while armed).
    Reboot,
    /// 2: shut down.
    Shutdown,
    /// 3: reboot into the bootloader.
    Bootloader,
}

/// What the decoder needs to know about the vehicle.
#[derive(Clone, Copy, Debug)]
pub struct Context {
    /// The geodetic origin of the local frame.
    pub origin: GeoOrigin,
    /// Home, local ENU.
    pub home: Vec3,
    /// The vehicle's position, local ENU.
    pub position: Vec3,
    /// The rate reference in force (Hz, fixed-rate).
    pub rate_ref: (f64, bool),
}

fn nan_or_zero(v: f64) -> bool {
    v.is_nan() || v == 0.0
}

/// What a location command's altitude is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Altitude {
    /// Mean sea level.
    Amsl,
    /// Home.
    AboveHome,
}

/// The altitude reference of location command `a` in its frame, or the
/// refusal of a frame it cannot take: the frame rule of the module docs.
// The refusal is an `Action`, whose largest variant carries a `Command`
// (an offboard setpoint with its acceleration and attitude parts, 160
// bytes); it is returned once per command, so it is not boxed.
#[allow(deprecated, clippy::result_large_err)]
fn location_altitude(a: &CommandArgs, name: &str) -> Result<Altitude, Action> {
    use MavFrame::*;
    match a.frame {
        None | Some(MAV_FRAME_GLOBAL) | Some(MAV_FRAME_GLOBAL_INT) => Ok(Altitude::Amsl),
        Some(MAV_FRAME_GLOBAL_RELATIVE_ALT) | Some(MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) => {
            Ok(match a.command {
                // DO_ORBIT, DO_SET_HOME: AMSL (PX4, and what MAVSDK sends).
                34 | 179 => Altitude::Amsl,
                _ => Altitude::AboveHome,
            })
        }
        Some(f) => Err(Action::Refused(
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            format!("{name}: frame {f:?} not supported (global frames only)"),
        )),
    }
}

/// Decode a global target: lat/lon (degrees, NaN/0 = keep current), altitude
/// (NaN = keep current) from `altitude`'s reference.
fn global_target(a: &CommandArgs, ctx: &Context, altitude: Altitude) -> Result<Vec3, String> {
    let cur = ctx.position;
    let (lat, lon) = (a.x, a.y);
    let mut p = if nan_or_zero(lat) || nan_or_zero(lon) {
        cur
    } else {
        if !(lat.abs() <= 90.0 && lon.abs() <= 180.0) {
            return Err(format!("latitude/longitude {lat}, {lon} out of range"));
        }
        ctx.origin.to_local(lat, lon, ctx.origin.alt_m + cur.z)
    };
    let z = a.z as f64;
    p.z = if z.is_nan() {
        cur.z
    } else if !z.is_finite() {
        return Err("altitude must be finite".to_string());
    } else {
        match altitude {
            Altitude::AboveHome => ctx.home.z + z,
            Altitude::Amsl => z - ctx.origin.alt_m,
        }
    };
    Ok(p)
}

/// Decode one command. Never panics; every path yields an [`Action`].
#[allow(deprecated)]
pub fn decode(a: &CommandArgs, ctx: &Context) -> Action {
    let p = a.p;
    match a.command {
        // MAV_CMD_COMPONENT_ARM_DISARM
        400 => {
            if p[0] == 1.0 {
                Action::Autopilot(Command::Arm)
            } else if p[0] == 0.0 {
                Action::Autopilot(Command::Disarm {
                    force: p[1] == 21196.0,
                })
            } else {
                Action::Denied(format!("ARM_DISARM: param1 must be 0 or 1, got {}", p[0]))
            }
        }
        // MAV_CMD_NAV_TAKEOFF: param7 the altitude in its frame (module
        // docs). An AMSL value at or below home's AMSL altitude is read as
        // "above home" (the ArduPilot habit many pymavlink scripts follow;
        // as AMSL it would be a take-off into the ground); NaN or 0:
        // MIS_TAKEOFF_ALT.
        22 => {
            let reference = match location_altitude(a, "NAV_TAKEOFF") {
                Ok(r) => r,
                Err(refused) => return refused,
            };
            let z = a.z as f64;
            let home_amsl = ctx.origin.alt_m + ctx.home.z;
            let altitude = if nan_or_zero(z) {
                None
            } else if !z.is_finite() {
                return Action::Denied("NAV_TAKEOFF: altitude must be finite".into());
            } else if reference == Altitude::AboveHome || z <= home_amsl {
                Some(z)
            } else {
                Some(z - home_amsl)
            };
            Action::Autopilot(Command::Takeoff { altitude })
        }
        21 => Action::Autopilot(Command::Land),
        20 => Action::Autopilot(Command::ReturnToLaunch),
        // MAV_CMD_DO_SET_MODE: param1 bit 0 custom, param2 main, param3 sub.
        176 => {
            if (p[0] as u32) & 1 == 0 || !p[1].is_finite() {
                return Action::Denied(format!(
                    "DO_SET_MODE: only PX4 custom modes are supported (param1 {})",
                    p[0]
                ));
            }
            let main = p[1] as u32;
            let sub = if p[2].is_finite() { p[2] as u32 } else { 0 };
            match mode_from_px4(main, sub) {
                Some(m) => Action::Autopilot(Command::SetMode(m)),
                None => Action::Denied(format!(
                    "DO_SET_MODE: PX4 mode {main}/{sub} is not supported (HOLD, MISSION, RTL, LAND, TAKEOFF, OFFBOARD are)"
                )),
            }
        }
        // MAV_CMD_MISSION_START: param1 first item (0 = from the start).
        300 => {
            let first = p[0];
            let first_item = if first.is_nan() || first <= 0.0 {
                None
            } else if first.fract() == 0.0 && first < 65535.0 {
                Some(first as u16)
            } else {
                return Action::Denied(format!("MISSION_START: bad first item {first}"));
            };
            Action::Autopilot(Command::MissionStart { first_item })
        }
        // MAV_CMD_DO_SET_HOME ([`set_home`]).
        179 => set_home(a, ctx),
        // MAV_CMD_DO_CHANGE_SPEED: param2 speed m/s (-1 / NaN: no change).
        178 => {
            let v = p[1];
            if v.is_nan() || v == -1.0 {
                Action::Denied("DO_CHANGE_SPEED: no speed given".into())
            } else {
                Action::Autopilot(Command::ChangeSpeed(v as f64))
            }
        }
        // MAV_CMD_DO_ORBIT: radius (signed, NaN keep), tangential speed (NaN
        // keep), yaw behaviour (NaN: MC_ORBIT_YAW_MOD), orbits (PX4 ignores
        // it on multicopters), centre lat/lon/alt (NaN: the vehicle's). The
        // altitude is AMSL in every global frame (module docs): PX4's
        // FlightTaskOrbit::applyCommandParameters takes `alt0 - param7`.
        34 => {
            let reference = match location_altitude(a, "DO_ORBIT") {
                Ok(r) => r,
                Err(refused) => return refused,
            };
            let centre = match global_target(a, ctx, reference) {
                Ok(c) => c,
                Err(e) => return Action::Denied(format!("DO_ORBIT: {e}")),
            };
            let keep = |v: f32| (!v.is_nan()).then_some(f64::from(v));
            let yaw = match keep(p[2]).map(|v| v as i64) {
                None => None,
                Some(0) => Some(OrbitYaw::FrontToCenter),
                Some(1) => Some(OrbitYaw::HoldInitial),
                Some(2) => Some(OrbitYaw::Uncontrolled),
                Some(3) => Some(OrbitYaw::FrontTangent),
                Some(4) => Some(OrbitYaw::RcControlled),
                Some(v) => {
                    return Action::Denied(format!("DO_ORBIT: yaw behaviour {v} is not 0..=4"))
                }
            };
            Action::Autopilot(Command::Orbit(OrbitCommand {
                center: centre,
                radius: keep(p[0]).filter(|r| *r != 0.0),
                speed: keep(p[1]),
                yaw,
            }))
        }
        // MAV_CMD_DO_REPOSITION ([`reposition`]).
        192 => reposition(a, ctx),
        // MAV_CMD_DO_FLIGHTTERMINATION: param1 > 0.5 terminates; anything
        // else is DENIED (PX4 `Commander.cpp` starts from DENIED and never
        // undoes a termination).
        185 => {
            if p[0] > 0.5 {
                Action::Autopilot(Command::FlightTermination)
            } else {
                Action::Denied(format!(
                    "DO_FLIGHTTERMINATION: param1 {} does not terminate (> 0.5 does; a termination is never undone)",
                    p[0]
                ))
            }
        }
        // MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: param1 for the autopilot,
        // truncated to an integer as PX4 does; the companion and component
        // parameters are for other components.
        246 => match (p[0].is_finite(), p[0] as i64) {
            (true, 0) => Action::RebootShutdown(RebootRequest::Nothing),
            (true, 1) => Action::RebootShutdown(RebootRequest::Reboot),
            (true, 2) => Action::RebootShutdown(RebootRequest::Shutdown),
            (true, 3) => Action::RebootShutdown(RebootRequest::Bootloader),
            _ => Action::Denied(format!(
                "REBOOT_SHUTDOWN: param1 {} is not 0, 1, 2 or 3",
                p[0]
            )),
        },
        // MAV_CMD_DO_SET_MISSION_CURRENT
        224 => Action::SetMissionCurrent { p1: p[0], p2: p[1] },
        // MAV_CMD_SET_MESSAGE_INTERVAL
        511 => {
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return Action::Denied("SET_MESSAGE_INTERVAL: bad message id".into());
            }
            Action::SetMessageInterval {
                msg_id: p[0] as u32,
                interval_us: p[1],
            }
        }
        // MAV_CMD_REQUEST_MESSAGE
        512 => {
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return Action::Denied("REQUEST_MESSAGE: bad message id".into());
            }
            Action::RequestMessage(p[0] as u32, p[1])
        }
        // MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
        520 => Action::RequestMessage(148, 0.0),
        // MAV_CMD_DO_SET_STANDARD_MODE: param1 the MAV_STANDARD_MODE.
        262 => {
            let offered = (p[0].is_finite() && p[0] >= 0.0)
                .then(|| mode_of_standard(p[0] as u32))
                .flatten();
            match offered {
                Some(m) => Action::Autopilot(Command::SetMode(m)),
                None => Action::Denied(format!(
                    "DO_SET_STANDARD_MODE: standard mode {} is not offered",
                    p[0]
                )),
            }
        }
        CMD_USER_1_CONTROL_RATE => match parse_control_rate(p[0], p[1]) {
            Ok(req) => {
                let hz = req.rate_ref_hz.map(f64::from).unwrap_or(ctx.rate_ref.0);
                let fixed_rate = match req.mode {
                    Some(ControlRateMode::FixedRate) => true,
                    Some(ControlRateMode::CoRegulated) => false,
                    None => ctx.rate_ref.1,
                };
                Action::Autopilot(Command::SetRateReference { hz, fixed_rate })
            }
            Err(e) => Action::Denied(format!("MAV_CMD_USER_1: {e}")),
        },
        _ => Action::Unsupported,
    }
}

/// MAV_CMD_DO_SET_HOME. param1 > 0.5: the current position (PX4
/// `Commander.cpp`, `use_current = cmd.param1 > 0.5f`). Otherwise latitude,
/// longitude and altitude, all finite (else DENIED, as PX4), the altitude
/// AMSL in every global frame (module docs): PX4 v1.15/1.16 read param7 as
/// AMSL whatever the frame (`HomePosition::setManually`), and MAVSDK's
/// `Action::set_home` relies on it: it sends its `absolute_altitude_m` in a
/// COMMAND_INT left at `MavlinkCommandSender::CommandInt`'s default frame,
/// MAV_FRAME_GLOBAL_RELATIVE_ALT (`mavlink_command_sender.h`). Reading that
/// altitude as relative to home put home one origin altitude (some 488 m)
/// too high.
fn set_home(a: &CommandArgs, ctx: &Context) -> Action {
    if a.p[0] > 0.5 {
        return Action::Autopilot(Command::SetHome(ctx.position));
    }
    let reference = match location_altitude(a, "DO_SET_HOME") {
        Ok(r) => r,
        Err(refused) => return refused,
    };
    let (lat, lon, alt) = (a.x, a.y, a.z as f64);
    if !(lat.is_finite() && lon.is_finite() && alt.is_finite()) {
        return Action::Denied(format!(
            "DO_SET_HOME: latitude, longitude and altitude must be finite (got {lat}, {lon}, {alt})"
        ));
    }
    if !(lat.abs() <= 90.0 && lon.abs() <= 180.0) {
        return Action::Denied(format!(
            "DO_SET_HOME: latitude/longitude {lat}, {lon} out of range"
        ));
    }
    let amsl = match reference {
        Altitude::Amsl => alt,
        Altitude::AboveHome => ctx.origin.alt_m + ctx.home.z + alt,
    };
    Action::Autopilot(Command::SetHome(ctx.origin.to_local(lat, lon, amsl)))
}

/// MAV_CMD_DO_REPOSITION: param1 ground speed (<= 0 or NaN: default),
/// param2 MAV_DO_REPOSITION_FLAGS (bit 0 CHANGE_MODE; any other bit is
/// UNSUPPORTED, as PX4 `Commander.cpp` answers), param4 yaw in radians as
/// PX4's `navigator_main.cpp` reads it and MAVSDK's `goto_location` sends it
/// (NaN: keep), x/y/z the target in its frame (module docs; NaN: the
/// current position / altitude).
fn reposition(a: &CommandArgs, ctx: &Context) -> Action {
    let p = a.p;
    let reference = match location_altitude(a, "DO_REPOSITION") {
        Ok(r) => r,
        Err(refused) => return refused,
    };
    let flags = if p[1].is_finite() && p[1] >= 0.0 {
        p[1] as u32
    } else {
        0
    };
    if flags & !1 != 0 {
        return Action::Refused(
            MavResult::MAV_RESULT_UNSUPPORTED,
            format!("DO_REPOSITION: flags {flags:#x} not supported (only CHANGE_MODE, 1)"),
        );
    }
    let target = match global_target(a, ctx, reference) {
        Ok(t) => t,
        Err(e) => return Action::Denied(format!("DO_REPOSITION: {e}")),
    };
    let speed = (p[0].is_finite() && p[0] > 0.0).then_some(f64::from(p[0]));
    // NED heading (clockwise from north) to ENU yaw (counter-clockwise from east).
    let yaw = p[3]
        .is_finite()
        .then(|| wrap_pi(std::f64::consts::FRAC_PI_2 - f64::from(p[3])));
    Action::Autopilot(Command::Reposition(Reposition {
        target,
        speed,
        yaw,
        change_mode: flags & 1 == 1,
    }))
}

/// COMMAND_ACK from the vehicle for `command`, targeted to the sender.
pub fn ack(command: MavCmd, result: MavResult, to: super::MavId) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        progress: 0,
        result_param2: 0,
        target_system: to.system,
        target_component: to.component,
    })
}

#[cfg(test)]
#[path = "commands_tests.rs"]
mod tests;
