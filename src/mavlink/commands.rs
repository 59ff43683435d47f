//! COMMAND_LONG / COMMAND_INT decoding: each
//! command becomes one [`Action`] that the daemon turns into exactly one
//! final COMMAND_ACK from the vehicle, targeted to the sender.
//!
//! NaN (what MAVSDK sends for unset parameters) and, where 0 is not a
//! meaningful value (altitudes, lat/lon of take-off and land), 0 mean
//! "keep current / default".

use super::dialect::*;
use super::frames::GeoOrigin;
use super::mission_protocol::{parse_control_rate, ControlRateMode};
use super::streams::mode_from_px4;
use crate::autopilot::{Command, OrbitCommand, OrbitYaw};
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
    RequestMessage(u32),
    /// SET_MESSAGE_INTERVAL on the link the command came from.
    SetMessageInterval { msg_id: u32, interval_us: f32 },
    /// DO_SET_MISSION_CURRENT (param1, param2 as received).
    SetMissionCurrent { p1: f32, p2: f32 },
    /// Refused before reaching the autopilot: DENIED with a reason.
    Denied(String),
    /// Not implemented: UNSUPPORTED.
    Unsupported,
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

/// Decode a global target: lat/lon (degrees, NaN/0 = keep current), altitude
/// (NaN = keep current; AMSL, or above home for the RELATIVE_ALT frames).
#[allow(deprecated)]
fn global_target(a: &CommandArgs, ctx: &Context) -> Result<Vec3, String> {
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
        match a.frame {
            Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT)
            | Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) => ctx.home.z + z,
            Some(MavFrame::MAV_FRAME_LOCAL_NED) => -z,
            Some(MavFrame::MAV_FRAME_LOCAL_ENU) => z,
            _ => z - ctx.origin.alt_m,
        }
    };
    if let Some(MavFrame::MAV_FRAME_LOCAL_NED) = a.frame {
        if !nan_or_zero(a.x) || !nan_or_zero(a.y) {
            p.x = a.y;
            p.y = a.x;
        }
    }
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
        // MAV_CMD_NAV_TAKEOFF: param7 altitude AMSL (PX4). Values at or below
        // home's AMSL altitude are read as "above home" (the ArduPilot habit
        // many pymavlink scripts follow); NaN or 0: MIS_TAKEOFF_ALT.
        22 => {
            let z = a.z as f64;
            let altitude = if nan_or_zero(z) {
                None
            } else if !z.is_finite() {
                return Action::Denied("NAV_TAKEOFF: altitude must be finite".into());
            } else if matches!(
                a.frame,
                Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT)
                    | Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            ) || z <= ctx.origin.alt_m + ctx.home.z
            {
                Some(z)
            } else {
                Some(z - ctx.origin.alt_m - ctx.home.z)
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
        // MAV_CMD_DO_SET_HOME: param1 = 1 use the current position.
        179 => {
            if p[0] == 1.0 {
                let mut h = ctx.position;
                h.z = h.z.min(ctx.position.z);
                Action::Autopilot(Command::SetHome(h))
            } else {
                match global_target(a, ctx) {
                    Ok(t) => Action::Autopilot(Command::SetHome(t)),
                    Err(e) => Action::Denied(format!("DO_SET_HOME: {e}")),
                }
            }
        }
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
        // it on multicopters), centre lat/lon/alt (NaN: the vehicle's).
        // The altitude is AMSL whatever the frame: PX4's
        // FlightTaskOrbit::applyCommandParameters takes `alt0 - param7`, and
        // MAVSDK's do_orbit sends COMMAND_INT's default frame,
        // GLOBAL_RELATIVE_ALT, with an AMSL altitude.
        34 => {
            let amsl = CommandArgs { frame: None, ..*a };
            let centre = match global_target(&amsl, ctx) {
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
        // MAV_CMD_DO_REPOSITION: x/y lat/lon, z altitude.
        192 => match global_target(a, ctx) {
            Ok(t) => Action::Autopilot(Command::Reposition(t)),
            Err(e) => Action::Denied(format!("DO_REPOSITION: {e}")),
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
            Action::RequestMessage(p[0] as u32)
        }
        // MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
        520 => Action::RequestMessage(148),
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
#[allow(deprecated)]
mod tests {
    use super::*;
    use crate::autopilot::FlightMode;

    fn ctx() -> Context {
        Context {
            origin: GeoOrigin::PX4_DEFAULT,
            home: Vec3::zeros(),
            position: Vec3::new(1.0, 2.0, 3.0),
            rate_ref: (30.0, false),
        }
    }

    fn long(command: u32, p: [f32; 7]) -> CommandArgs {
        CommandArgs {
            command,
            p: [p[0], p[1], p[2], p[3]],
            x: p[4] as f64,
            y: p[5] as f64,
            z: p[6],
            frame: None,
        }
    }

    #[test]
    fn mavsdk_style_nan_params_mean_defaults() {
        let n = f32::NAN;
        assert_eq!(
            decode(&long(22, [n; 7]), &ctx()),
            Action::Autopilot(Command::Takeoff { altitude: None })
        );
        assert_eq!(
            decode(&long(400, [1.0, n, n, n, n, n, n]), &ctx()),
            Action::Autopilot(Command::Arm)
        );
        assert_eq!(
            decode(&long(400, [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Autopilot(Command::Disarm { force: true })
        );
        // Reposition with NaN lat/lon keeps the horizontal position.
        assert_eq!(
            decode(&long(192, [n; 7]), &ctx()),
            Action::Autopilot(Command::Reposition(Vec3::new(1.0, 2.0, 3.0)))
        );
    }

    #[test]
    fn takeoff_altitude_amsl_or_relative() {
        let c = ctx();
        let amsl = (c.origin.alt_m + 10.0) as f32;
        assert_eq!(
            decode(&long(22, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, amsl]), &c),
            Action::Autopilot(Command::Takeoff {
                altitude: Some(10.0)
            })
        );
        assert_eq!(
            decode(&long(22, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]), &c),
            Action::Autopilot(Command::Takeoff {
                altitude: Some(5.0)
            })
        );
    }

    #[test]
    fn set_mode_px4_and_refusals() {
        assert_eq!(
            decode(&long(176, [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Autopilot(Command::SetMode(FlightMode::Mission))
        );
        assert_eq!(
            decode(&long(176, [29.0, 4.0, 5.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Autopilot(Command::SetMode(FlightMode::Rtl))
        );
        assert!(matches!(
            decode(&long(176, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Denied(_)
        ));
        assert_eq!(decode(&long(12345, [0.0; 7]), &ctx()), Action::Unsupported);
    }

    #[test]
    #[allow(deprecated)]
    fn set_mode_message_is_do_set_mode_with_px4_main_and_sub_mode() {
        // QGC "Mission": base mode CUSTOM_MODE_ENABLED, main AUTO (4), sub MISSION (4).
        let d = SET_MODE_DATA {
            custom_mode: (4 << 16) | (4 << 24),
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        };
        let a = CommandArgs::from_set_mode(&d);
        assert_eq!(a.command, 176);
        assert_eq!(a.p[..3], [1.0, 4.0, 4.0]);
        assert_eq!(
            decode(&a, &ctx()),
            Action::Autopilot(Command::SetMode(FlightMode::Mission))
        );
        // OFFBOARD is main mode 6 with no sub mode.
        let d = SET_MODE_DATA {
            custom_mode: 6 << 16,
            ..d
        };
        assert_eq!(
            decode(&CommandArgs::from_set_mode(&d), &ctx()),
            Action::Autopilot(Command::SetMode(FlightMode::Offboard))
        );
    }

    #[test]
    fn user_1_rate_reference() {
        assert_eq!(
            decode(&long(31010, [100.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Autopilot(Command::SetRateReference {
                hz: 100.0,
                fixed_rate: true
            })
        );
        // NaN mode keeps the current one.
        assert_eq!(
            decode(
                &long(31010, [50.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
                &ctx()
            ),
            Action::Autopilot(Command::SetRateReference {
                hz: 50.0,
                fixed_rate: false
            })
        );
        assert!(matches!(
            decode(&long(31010, [5000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
            Action::Denied(r) if r.contains("outside")
        ));
    }

    #[test]
    fn reposition_global_int() {
        let c = ctx();
        let (lat, lon, _) = c.origin.to_global(&Vec3::new(10.0, -5.0, 0.0));
        let a = CommandArgs {
            command: 192,
            p: [-1.0, 1.0, 0.0, f32::NAN],
            x: (lat * 1e7).round() * 1e-7,
            y: (lon * 1e7).round() * 1e-7,
            z: 4.0,
            frame: Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
        };
        match decode(&a, &c) {
            Action::Autopilot(Command::Reposition(p)) => {
                assert!((p - Vec3::new(10.0, -5.0, 4.0)).norm() < 0.02, "{p:?}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn orbit_altitude_is_amsl_in_any_frame_as_px4_reads_it() {
        // MAVSDK's do_orbit: COMMAND_INT, frame GLOBAL_RELATIVE_ALT (the
        // struct's default), z = AMSL altitude 10 m above the origin.
        let c = Context {
            home: Vec3::new(0.0, 0.0, 2.0),
            ..ctx()
        };
        let (lat, lon, _) = c.origin.to_global(&Vec3::new(-40.0, 30.0, 0.0));
        for frame in [
            None,
            Some(MavFrame::MAV_FRAME_GLOBAL),
            Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT),
            Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
        ] {
            let a = CommandArgs {
                command: 34,
                p: [10.0, 2.0, 0.0, f32::NAN],
                x: lat,
                y: lon,
                z: (c.origin.alt_m + 10.0) as f32,
                frame,
            };
            match decode(&a, &c) {
                Action::Autopilot(Command::Orbit(o)) => {
                    assert!(
                        (o.center - Vec3::new(-40.0, 30.0, 10.0)).norm() < 0.05,
                        "{frame:?}: {:?}",
                        o.center
                    );
                    assert_eq!(o.radius, Some(10.0));
                }
                other => panic!("{frame:?}: {other:?}"),
            }
        }
    }
}
