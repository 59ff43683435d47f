//! Offboard setpoints off the wire: SET_POSITION_TARGET_LOCAL_NED,
//! SET_POSITION_TARGET_GLOBAL_INT and SET_ATTITUDE_TARGET read as PX4's
//! mavlink receiver (`mavlink_receiver.cpp`) reads them, into the
//! autopilot's local ENU [`OffboardSetpoint`].
//!
//! - Type mask (POSITION_TARGET_TYPEMASK): the position is used when none of
//!   its three ignore bits is set, likewise the velocity and the
//!   acceleration (bits 6-8); yaw and yaw rate each by their own bit. An
//!   acceleration used with bit 9 (FORCE) set is refused, as PX4 refuses it
//!   ("force not supported"). A setpoint that uses nothing holds.
//! - Local frames: `LOCAL_NED` as is; `LOCAL_OFFSET_NED` a position offset
//!   from the vehicle; `BODY_NED` and `BODY_OFFSET_NED` vectors in the
//!   vehicle's heading frame (x forward, y right, z down), a position being
//!   an offset from the vehicle. Yaw is the NED heading in every frame, yaw
//!   rate clockwise positive seen from above.
//! - Global frames: `GLOBAL(_INT)` altitude AMSL, `GLOBAL_RELATIVE_ALT(_INT)`
//!   and the terrain frames above home (the ground is flat); velocities and
//!   accelerations NED.
//! - Any other frame is refused with the reason (PX4 ignores them).
//! - SET_ATTITUDE_TARGET (ATTITUDE_TARGET_TYPEMASK), as PX4 picks its parts:
//!   an attitude unless bit 7 ignores it, else body rates if neither the
//!   roll nor the pitch rate is ignored (bits 0, 1), else nothing (refused
//!   with the reason; PX4 drops it silently). The attitude quaternion
//!   (NED to body FRD) must be within 1 % of unit length (it is
//!   normalised); its yaw is the yaw demand, and the thrust vector is its
//!   body up axis times the collective thrust (clamped to 0..1), or the
//!   rotated `thrust_body` (each part clamped to -1..1) when bit 5 asks for
//!   it. Body rates give the roll and pitch rates and, unless bit 2
//!   ignores it, the yaw rate. A thrust ignored by bit 6 is refused: PX4
//!   would fly zero thrust (its setpoint's default), a fall, not a demand.
//!   MAVSDK's `set_attitude` ignores the three rates, `set_attitude_rate`
//!   the attitude (its `offboard_impl.cpp`).

use super::commands::Context;
use super::dialect::*;
use crate::autopilot::{AttitudeDemand, ManualInput, OffboardSetpoint};
use crate::model::Vec3;

const POSITION_IGNORE: u16 = 0b111;
const VELOCITY_IGNORE: u16 = 0b111 << 3;
const ACCELERATION_IGNORE: u16 = 0b111 << 6;
const FORCE_SET: u16 = 1 << 9;
const YAW_IGNORE: u16 = 1 << 10;
const YAW_RATE_IGNORE: u16 = 1 << 11;

/// The vehicle as a setpoint's frame needs it.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    /// The frames' origins, home and the vehicle's position (local ENU).
    pub ctx: Context,
    /// The vehicle's yaw, rad, ENU (counter-clockwise from east).
    pub yaw_enu: f64,
}

/// NED heading (rad) -> ENU yaw (rad).
fn yaw_to_enu(yaw_ned: f64) -> f64 {
    crate::autopilot::yaw::wrap_pi(std::f64::consts::FRAC_PI_2 - yaw_ned)
}

/// A NED vector in the vehicle's heading frame (forward, right, down) -> ENU.
fn body_to_enu(v: &Vec3, yaw_enu: f64) -> Vec3 {
    let heading = std::f64::consts::FRAC_PI_2 - yaw_enu;
    let (s, c) = heading.sin_cos();
    let north = c * v.x - s * v.y;
    let east = s * v.x + c * v.y;
    Vec3::new(east, north, -v.z)
}

fn ned_to_enu(v: &Vec3) -> Vec3 {
    Vec3::new(v.y, v.x, -v.z)
}

/// The acceleration `a` (already in ENU) if the mask uses it; refused
/// when it is a force (`message` names the message in the reason).
fn acceleration_part(mask: u16, a: Vec3, message: &str) -> Result<Option<Vec3>, String> {
    if mask & ACCELERATION_IGNORE != 0 {
        return Ok(None);
    }
    if mask & FORCE_SET != 0 {
        return Err(format!(
            "{message}: force setpoints (type mask bit 9) are not supported, only accelerations"
        ));
    }
    Ok(Some(a))
}

/// Yaw and yaw rate by the mask, in ENU.
fn yaw_parts(mask: u16, yaw: f32, yaw_rate: f32) -> (Option<f64>, Option<f64>) {
    let yaw = (mask & YAW_IGNORE == 0).then(|| yaw_to_enu(f64::from(yaw)));
    let rate = (mask & YAW_RATE_IGNORE == 0).then_some(-f64::from(yaw_rate));
    (yaw, rate)
}

/// SET_POSITION_TARGET_LOCAL_NED in the local ENU frame (module docs).
// BODY_NED / BODY_OFFSET_NED are deprecated in the XML, but MAVSDK's
// set_velocity_body sends BODY_NED and PX4 still reads both.
#[allow(deprecated)]
pub fn local_ned(
    d: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    pose: &Pose,
) -> Result<OffboardSetpoint, String> {
    let mask = d.type_mask.bits();
    let p = Vec3::new(f64::from(d.x), f64::from(d.y), f64::from(d.z));
    let v = Vec3::new(f64::from(d.vx), f64::from(d.vy), f64::from(d.vz));
    let a = Vec3::new(f64::from(d.afx), f64::from(d.afy), f64::from(d.afz));
    let here = pose.ctx.position;
    let (position, velocity, acceleration) = match d.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => (ned_to_enu(&p), ned_to_enu(&v), ned_to_enu(&a)),
        MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
            (here + ned_to_enu(&p), ned_to_enu(&v), ned_to_enu(&a))
        }
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => (
            here + body_to_enu(&p, pose.yaw_enu),
            body_to_enu(&v, pose.yaw_enu),
            body_to_enu(&a, pose.yaw_enu),
        ),
        other => {
            return Err(format!(
                "SET_POSITION_TARGET_LOCAL_NED: frame {other:?} is not supported (LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED are)"
            ))
        }
    };
    let acceleration = acceleration_part(mask, acceleration, "SET_POSITION_TARGET_LOCAL_NED")?;
    let (yaw, yaw_rate) = yaw_parts(mask, d.yaw, d.yaw_rate);
    Ok(OffboardSetpoint {
        position: (mask & POSITION_IGNORE == 0).then_some(position),
        velocity: (mask & VELOCITY_IGNORE == 0).then_some(velocity),
        acceleration,
        yaw,
        yaw_rate,
        attitude: None,
    })
}

/// SET_POSITION_TARGET_GLOBAL_INT in the local ENU frame (module docs).
// The *_INT frames are deprecated synonyms that MAVSDK and QGC still send.
#[allow(deprecated)]
pub fn global_int(
    d: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    pose: &Pose,
) -> Result<OffboardSetpoint, String> {
    let mask = d.type_mask.bits();
    let ctx = &pose.ctx;
    let (lat, lon) = (f64::from(d.lat_int) * 1e-7, f64::from(d.lon_int) * 1e-7);
    let alt = f64::from(d.alt);
    let uses_position = mask & POSITION_IGNORE == 0;
    if uses_position && !(lat.abs() <= 90.0 && lon.abs() <= 180.0 && alt.is_finite()) {
        return Err(format!(
            "SET_POSITION_TARGET_GLOBAL_INT: position {lat} deg, {lon} deg, {alt} m is out of range"
        ));
    }
    let z = match d.coordinate_frame {
        MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => alt - ctx.origin.alt_m,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT => ctx.home.z + alt,
        other => {
            return Err(format!(
                "SET_POSITION_TARGET_GLOBAL_INT: frame {other:?} is not supported (the GLOBAL, GLOBAL_RELATIVE_ALT and GLOBAL_TERRAIN_ALT frames are)"
            ))
        }
    };
    let mut position = ctx.origin.to_local(lat, lon, ctx.origin.alt_m);
    position.z = z;
    let v = Vec3::new(f64::from(d.vx), f64::from(d.vy), f64::from(d.vz));
    let a = Vec3::new(f64::from(d.afx), f64::from(d.afy), f64::from(d.afz));
    let acceleration = acceleration_part(mask, ned_to_enu(&a), "SET_POSITION_TARGET_GLOBAL_INT")?;
    let (yaw, yaw_rate) = yaw_parts(mask, d.yaw, d.yaw_rate);
    Ok(OffboardSetpoint {
        position: uses_position.then_some(position),
        velocity: (mask & VELOCITY_IGNORE == 0).then_some(ned_to_enu(&v)),
        acceleration,
        yaw,
        yaw_rate,
        attitude: None,
    })
}

const ROLL_RATE_IGNORE: u8 = 1;
const PITCH_RATE_IGNORE: u8 = 1 << 1;
const BODY_YAW_RATE_IGNORE: u8 = 1 << 2;
const THRUST_BODY_SET: u8 = 1 << 5;
const THROTTLE_IGNORE: u8 = 1 << 6;
const ATTITUDE_IGNORE: u8 = 1 << 7;

/// How far from unit length an attitude quaternion may be, as a fraction.
const QUATERNION_TOLERANCE: f64 = 0.01;

/// `v` (body FRD) rotated by the unit quaternion `q` (w, x, y, z; NED to
/// body FRD, as MAVLink's attitude quaternions) into NED.
fn rotate(q: &[f64; 4], v: &Vec3) -> Vec3 {
    let [w, x, y, z] = *q;
    Vec3::new(
        (1.0 - 2.0 * (y * y + z * z)) * v.x
            + 2.0 * (x * y - w * z) * v.y
            + 2.0 * (x * z + w * y) * v.z,
        2.0 * (x * y + w * z) * v.x
            + (1.0 - 2.0 * (x * x + z * z)) * v.y
            + 2.0 * (y * z - w * x) * v.z,
        2.0 * (x * z - w * y) * v.x
            + 2.0 * (y * z + w * x) * v.y
            + (1.0 - 2.0 * (x * x + y * y)) * v.z,
    )
}

/// The NED heading of the unit quaternion `q`, rad (the Euler yaw of
/// PX4's `matrix::Eulerf`).
fn heading(q: &[f64; 4]) -> f64 {
    let [w, x, y, z] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// SET_ATTITUDE_TARGET as the autopilot's attitude demand (module docs).
pub fn attitude_target(d: &SET_ATTITUDE_TARGET_DATA) -> Result<OffboardSetpoint, String> {
    let mask = d.type_mask.bits();
    let uses_attitude = mask & ATTITUDE_IGNORE == 0;
    let uses_rates = mask & (ROLL_RATE_IGNORE | PITCH_RATE_IGNORE) == 0;
    let uses_thrust_body = mask & THRUST_BODY_SET != 0;
    let uses_throttle = mask & THROTTLE_IGNORE == 0;
    let thrust = f64::from(d.thrust);
    if uses_attitude {
        let q = d.q.map(f64::from);
        if !q.iter().all(|c| c.is_finite()) {
            return Err("SET_ATTITUDE_TARGET: attitude quaternion not finite".into());
        }
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
            return Err("SET_ATTITUDE_TARGET: attitude quaternion is not of unit length".into());
        }
        let q = q.map(|c| c / norm);
        let thrust_frd = if uses_thrust_body {
            let t = d.thrust_body.map(f64::from);
            if !t.iter().all(|c| c.is_finite()) {
                return Err("SET_ATTITUDE_TARGET: thrust_body not finite".into());
            }
            Vec3::from(t.map(|c| c.clamp(-1.0, 1.0)))
        } else if uses_throttle {
            if !thrust.is_finite() {
                return Err("SET_ATTITUDE_TARGET: thrust not finite".into());
            }
            Vec3::new(0.0, 0.0, -thrust.clamp(0.0, 1.0))
        } else {
            return Err(THRUST_IGNORED.into());
        };
        return Ok(OffboardSetpoint {
            attitude: Some(AttitudeDemand::Thrust(ned_to_enu(&rotate(&q, &thrust_frd)))),
            yaw: Some(yaw_to_enu(heading(&q))),
            ..OffboardSetpoint::default()
        });
    }
    if !uses_rates {
        return Err(format!(
            "SET_ATTITUDE_TARGET: type mask {mask:#04x} ignores the attitude and the roll or pitch rate: nothing to fly"
        ));
    }
    if !uses_throttle {
        return Err(THRUST_IGNORED.into());
    }
    let rates = [d.body_roll_rate, d.body_pitch_rate, d.body_yaw_rate].map(f64::from);
    if !(rates.iter().all(|r| r.is_finite()) && thrust.is_finite()) {
        return Err("SET_ATTITUDE_TARGET: body rates or thrust not finite".into());
    }
    let [roll, pitch, yaw_rate] = rates;
    Ok(OffboardSetpoint {
        // FRD to the autopilot's forward-left-up body axes: the pitch and
        // yaw rates change sign.
        attitude: Some(AttitudeDemand::Rates {
            roll,
            pitch: -pitch,
            thrust: thrust.clamp(0.0, 1.0),
        }),
        yaw_rate: (mask & BODY_YAW_RATE_IGNORE == 0).then_some(-yaw_rate),
        ..OffboardSetpoint::default()
    })
}

/// Why a SET_ATTITUDE_TARGET without thrust is refused (module docs).
const THRUST_IGNORED: &str =
    "SET_ATTITUDE_TARGET: thrust ignored (type mask bit 6) is not flown: PX4 would command zero thrust";

/// MANUAL_CONTROL as PX4's mavlink receiver reads it into
/// `manual_control_setpoint`: x (forward), y (right) and r (clockwise yaw)
/// over 1000; z, the throttle, 0..1000 mapped to -1..1 (`z / 1000 * 2 - 1`,
/// PX4's reading for compatibility with joysticks that send 0..1000). An
/// axis at INT16_MAX is unused (MAVLink: invalid) and reads as centred.
pub fn manual_control(d: &MANUAL_CONTROL_DATA) -> ManualInput {
    let axis = |v: i16| {
        if v == i16::MAX {
            0.0
        } else {
            f64::from(v) / 1000.0
        }
    };
    ManualInput {
        pitch: axis(d.x),
        roll: axis(d.y),
        throttle: if d.z == i16::MAX {
            0.0
        } else {
            f64::from(d.z) / 1000.0 * 2.0 - 1.0
        },
        yaw: axis(d.r),
    }
}

#[cfg(test)]
#[allow(deprecated)]
mod tests {
    use super::*;
    use crate::mavlink::frames::GeoOrigin;
    use std::f64::consts::FRAC_PI_2;

    fn pose(yaw_enu: f64) -> Pose {
        Pose {
            ctx: Context {
                origin: GeoOrigin::parse("47.397742,8.545594,488").unwrap(),
                home: Vec3::zeros(),
                position: Vec3::new(1.0, 2.0, 3.0),
                rate_ref: (30.0, false),
            },
            yaw_enu,
        }
    }

    fn local(frame: MavFrame, mask: u16) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            coordinate_frame: frame,
            type_mask: PositionTargetTypemask::from_bits_truncate(mask),
            x: 1.0,
            y: 2.0,
            z: -3.0,
            vx: 0.5,
            vy: 0.0,
            vz: -1.0,
            yaw: 0.0,
            yaw_rate: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn mavsdk_masks_pick_position_velocity_yaw_and_yaw_rate() {
        // MAVSDK set_position_ned: position + yaw (velocity, accel, yaw rate ignored).
        let sp = local_ned(
            &local(MavFrame::MAV_FRAME_LOCAL_NED, 0b1000_1111_1000),
            &pose(0.0),
        )
        .unwrap();
        assert_eq!(sp.position, Some(Vec3::new(2.0, 1.0, 3.0)));
        assert_eq!((sp.velocity, sp.yaw_rate), (None, None));
        // Yaw 0 (north) is ENU pi/2.
        assert!((sp.yaw.unwrap() - FRAC_PI_2).abs() < 1e-12);
        // set_velocity_ned: velocity + yaw.
        let sp = local_ned(
            &local(MavFrame::MAV_FRAME_LOCAL_NED, 0b1001_1100_0111),
            &pose(0.0),
        )
        .unwrap();
        assert_eq!(sp.position, None);
        assert_eq!(sp.velocity, Some(Vec3::new(0.0, 0.5, 1.0)));
        assert!(sp.yaw.is_some() && sp.yaw_rate.is_none());
        // set_velocity_body: velocity + yaw rate (clockwise NED = negative ENU).
        let sp = local_ned(
            &local(MavFrame::MAV_FRAME_BODY_NED, 0b0101_1100_0111),
            &pose(0.0),
        )
        .unwrap();
        assert_eq!((sp.yaw, sp.yaw_rate), (None, Some(-1.0)));
    }

    #[test]
    fn body_vectors_turn_with_the_heading() {
        // Facing east (ENU yaw 0): forward is east, right is south.
        let sp = local_ned(&local(MavFrame::MAV_FRAME_BODY_NED, 0), &pose(0.0)).unwrap();
        let v = sp.velocity.unwrap();
        assert!((v - Vec3::new(0.5, 0.0, 1.0)).norm() < 1e-12, "{v}");
        let p = sp.position.unwrap();
        assert!(
            (p - Vec3::new(1.0 + 1.0, 2.0 - 2.0, 3.0 + 3.0)).norm() < 1e-12,
            "{p}"
        );
        // Facing north: forward is north.
        let sp = local_ned(&local(MavFrame::MAV_FRAME_BODY_NED, 0), &pose(FRAC_PI_2)).unwrap();
        assert!((sp.velocity.unwrap() - Vec3::new(0.0, 0.5, 1.0)).norm() < 1e-12);
        // Offset NED: added to the position, not turned.
        let sp = local_ned(&local(MavFrame::MAV_FRAME_LOCAL_OFFSET_NED, 0), &pose(1.0)).unwrap();
        assert_eq!(sp.position, Some(Vec3::new(3.0, 3.0, 6.0)));
    }

    #[test]
    fn unsupported_frames_and_bad_coordinates_say_why() {
        let e = local_ned(&local(MavFrame::MAV_FRAME_GLOBAL, 0), &pose(0.0)).unwrap_err();
        assert!(e.contains("MAV_FRAME_GLOBAL"), "{e}");
        let d = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: 950_000_000,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::empty(),
            ..Default::default()
        };
        assert!(global_int(&d, &pose(0.0))
            .unwrap_err()
            .contains("out of range"));
    }

    #[test]
    fn global_relative_altitude_is_above_home() {
        let p = pose(0.0);
        let (lat, lon, _) = p.ctx.origin.to_global(&Vec3::new(10.0, -5.0, 0.0));
        let d = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: (lat * 1e7).round() as i32,
            lon_int: (lon * 1e7).round() as i32,
            alt: 7.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_truncate(0b1111_1111_1000),
            ..Default::default()
        };
        let sp = global_int(&d, &p).unwrap();
        let q = sp.position.unwrap();
        assert!((q - Vec3::new(10.0, -5.0, 7.0)).norm() < 0.02, "{q}");
        assert_eq!((sp.velocity, sp.yaw), (None, None));
    }

    #[test]
    fn acceleration_is_used_only_with_bits_6_to_8_clear() {
        let mut d = local(MavFrame::MAV_FRAME_LOCAL_NED, 0);
        (d.afx, d.afy, d.afz) = (1.0, 2.0, 3.0);
        // MAVSDK set_acceleration_ned: only the acceleration (NED in, ENU out).
        let sp = local_ned(
            &SET_POSITION_TARGET_LOCAL_NED_DATA {
                type_mask: PositionTargetTypemask::from_bits_truncate(0b1100_0011_1111),
                ..d
            },
            &pose(0.0),
        )
        .unwrap();
        assert_eq!(sp.acceleration, Some(Vec3::new(2.0, 1.0, -3.0)));
        assert_eq!(
            (sp.position, sp.velocity, sp.yaw, sp.yaw_rate),
            (None, None, None, None)
        );
        // set_position_velocity_acceleration_ned: everything but the yaw rate.
        let sp = local_ned(
            &SET_POSITION_TARGET_LOCAL_NED_DATA {
                type_mask: PositionTargetTypemask::from_bits_truncate(0b1000_0000_0000),
                ..d
            },
            &pose(0.0),
        )
        .unwrap();
        assert!(sp.position.is_some() && sp.velocity.is_some() && sp.yaw.is_some());
        assert_eq!(sp.acceleration, Some(Vec3::new(2.0, 1.0, -3.0)));
        // Any one of the three bits ignores it.
        for bit in 6..9 {
            let sp = local_ned(
                &SET_POSITION_TARGET_LOCAL_NED_DATA {
                    type_mask: PositionTargetTypemask::from_bits_truncate(1 << bit),
                    ..d
                },
                &pose(0.0),
            )
            .unwrap();
            assert_eq!(sp.acceleration, None, "bit {bit}");
        }
    }

    #[test]
    fn a_force_is_refused_only_when_the_acceleration_is_used() {
        let mut d = local(MavFrame::MAV_FRAME_LOCAL_NED, 1 << 9);
        d.afz = -1.0;
        let e = local_ned(&d, &pose(0.0)).unwrap_err();
        assert!(e.contains("force"), "{e}");
        d.type_mask = PositionTargetTypemask::from_bits_truncate(1 << 9 | 0b111 << 6);
        assert_eq!(local_ned(&d, &pose(0.0)).unwrap().acceleration, None);
        let g = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_truncate(1 << 9 | 0b111),
            ..Default::default()
        };
        assert!(global_int(&g, &pose(0.0)).unwrap_err().contains("force"));
    }

    #[test]
    fn body_and_global_accelerations_are_turned_like_velocities() {
        let mut d = local(MavFrame::MAV_FRAME_BODY_NED, 0);
        (d.afx, d.afy, d.afz) = (1.0, 0.0, -2.0);
        // Facing east: forward is east, up is up.
        let a = local_ned(&d, &pose(0.0)).unwrap().acceleration.unwrap();
        assert!((a - Vec3::new(1.0, 0.0, 2.0)).norm() < 1e-12, "{a}");
        // Facing north: forward is north.
        let a = local_ned(&d, &pose(FRAC_PI_2))
            .unwrap()
            .acceleration
            .unwrap();
        assert!((a - Vec3::new(0.0, 1.0, 2.0)).norm() < 1e-12, "{a}");
        let g = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            afx: 0.5,
            afy: -0.25,
            afz: 1.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_truncate(0b1100_0011_1111),
            ..Default::default()
        };
        let sp = global_int(&g, &pose(0.0)).unwrap();
        assert_eq!(sp.acceleration, Some(Vec3::new(-0.25, 0.5, -1.0)));
    }

    /// The quaternion MAVSDK's `send_attitude` builds from roll, pitch, yaw
    /// (degrees, FRD / NED), written out as its `offboard_impl.cpp` does.
    fn mavsdk_quaternion(roll: f64, pitch: f64, yaw: f64) -> [f32; 4] {
        let (sr, cr) = (roll.to_radians() / 2.0).sin_cos();
        let (sp, cp) = (pitch.to_radians() / 2.0).sin_cos();
        let (sy, cy) = (yaw.to_radians() / 2.0).sin_cos();
        [
            (cr * cp * cy + sr * sp * sy) as f32,
            (sr * cp * cy - cr * sp * sy) as f32,
            (cr * sp * cy + sr * cp * sy) as f32,
            (cr * cp * sy - sr * sp * cy) as f32,
        ]
    }

    /// MAVSDK set_attitude: the three rates ignored.
    fn set_attitude(roll: f64, pitch: f64, yaw: f64, thrust: f32) -> SET_ATTITUDE_TARGET_DATA {
        SET_ATTITUDE_TARGET_DATA {
            q: mavsdk_quaternion(roll, pitch, yaw),
            thrust,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0b111),
            ..Default::default()
        }
    }

    fn thrust_of(sp: &OffboardSetpoint) -> Vec3 {
        match sp.attitude {
            Some(AttitudeDemand::Thrust(t)) => t,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn an_attitude_is_its_thrust_vector_and_its_yaw() {
        let (s, c) = 10f64.to_radians().sin_cos();
        // Facing east (NED yaw 90), nose down 10 deg: the thrust leans east.
        let sp = attitude_target(&set_attitude(0.0, -10.0, 90.0, 0.5)).unwrap();
        let t = thrust_of(&sp);
        assert!((t - Vec3::new(0.5 * s, 0.0, 0.5 * c)).norm() < 1e-6, "{t}");
        assert!(sp.yaw.unwrap().abs() < 1e-6, "{:?}", sp.yaw);
        // Facing north, right side down 10 deg: the thrust leans east too.
        let sp = attitude_target(&set_attitude(10.0, 0.0, 0.0, 0.8)).unwrap();
        let t = thrust_of(&sp);
        assert!((t - Vec3::new(0.8 * s, 0.0, 0.8 * c)).norm() < 1e-6, "{t}");
        assert!((sp.yaw.unwrap() - FRAC_PI_2).abs() < 1e-6);
        // Facing south-west (NED 225 deg), level: ENU yaw -135 deg.
        let sp = attitude_target(&set_attitude(0.0, 0.0, 225.0, 0.5)).unwrap();
        assert!((sp.yaw.unwrap() + 135f64.to_radians()).abs() < 1e-6);
        assert!((thrust_of(&sp) - Vec3::new(0.0, 0.0, 0.5)).norm() < 1e-6);
        assert_eq!(
            (sp.position, sp.velocity, sp.acceleration, sp.yaw_rate),
            (None, None, None, None)
        );
    }

    #[test]
    fn thrust_is_clamped_and_thrust_body_replaces_it_with_bit_5() {
        let sp = attitude_target(&set_attitude(0.0, 0.0, 0.0, 1.5)).unwrap();
        assert!((thrust_of(&sp) - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-6);
        let sp = attitude_target(&set_attitude(0.0, 0.0, 0.0, -0.5)).unwrap();
        assert_eq!(thrust_of(&sp), Vec3::zeros());
        // Bit 5: the body thrust (FRD, up is negative z) instead; bit 6 then
        // does not matter.
        let d = SET_ATTITUDE_TARGET_DATA {
            thrust_body: [0.0, 0.0, -0.6],
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0b0110_0111),
            ..set_attitude(0.0, 0.0, 0.0, 0.1)
        };
        let t = thrust_of(&attitude_target(&d).unwrap());
        assert!((t - Vec3::new(0.0, 0.0, 0.6)).norm() < 1e-6, "{t}");
    }

    #[test]
    fn body_rates_are_read_with_their_mask_bits() {
        // MAVSDK set_attitude_rate: only the attitude ignored (bit 7).
        let d = SET_ATTITUDE_TARGET_DATA {
            body_roll_rate: 0.1,
            body_pitch_rate: 0.2,
            body_yaw_rate: 0.5,
            thrust: 0.6,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0b1000_0000),
            ..Default::default()
        };
        let sp = attitude_target(&d).unwrap();
        let Some(AttitudeDemand::Rates {
            roll,
            pitch,
            thrust,
        }) = sp.attitude
        else {
            panic!("{sp:?}")
        };
        // FRD pitch rate (nose up) is a negative pitch rate about the left axis.
        assert!(
            (roll - 0.1).abs() < 1e-7 && (pitch + 0.2).abs() < 1e-7,
            "{roll} {pitch}"
        );
        assert!((thrust - 0.6).abs() < 1e-7);
        // Clockwise (NED) yaw rate is negative ENU.
        assert!((sp.yaw_rate.unwrap() + 0.5).abs() < 1e-7);
        assert_eq!(sp.yaw, None);
        // Bit 2 ignores the yaw rate only.
        let sp = attitude_target(&SET_ATTITUDE_TARGET_DATA {
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0b1000_0100),
            ..d
        })
        .unwrap();
        assert!(sp.attitude.is_some() && sp.yaw_rate.is_none());
        // Bit 0 or 1 with the attitude ignored: nothing to fly.
        for bit in [0, 1] {
            let e = attitude_target(&SET_ATTITUDE_TARGET_DATA {
                type_mask: AttitudeTargetTypemask::from_bits_truncate(0b1000_0000 | 1 << bit),
                ..d
            })
            .unwrap_err();
            assert!(e.contains("nothing to fly"), "bit {bit}: {e}");
        }
        // Bit 6, thrust ignored, is refused for rates and for an attitude.
        for mask in [0b1100_0000, 0b0100_0111] {
            let e = attitude_target(&SET_ATTITUDE_TARGET_DATA {
                q: [1.0, 0.0, 0.0, 0.0],
                type_mask: AttitudeTargetTypemask::from_bits_truncate(mask),
                ..d
            })
            .unwrap_err();
            assert!(e.contains("thrust ignored"), "{mask:#b}: {e}");
        }
    }

    #[test]
    fn bad_quaternions_rates_and_thrusts_say_why() {
        let mut d = set_attitude(0.0, 0.0, 0.0, 0.5);
        d.q = [f32::NAN, 0.0, 0.0, 0.0];
        assert!(attitude_target(&d).unwrap_err().contains("not finite"));
        d.q = [0.0; 4];
        assert!(attitude_target(&d).unwrap_err().contains("unit length"));
        // Slightly off unit length is normalised.
        d.q = [1.005, 0.0, 0.0, 0.0];
        assert!((thrust_of(&attitude_target(&d).unwrap()).z - 0.5).abs() < 1e-6);
        d.q = [1.0, 0.0, 0.0, 0.0];
        d.thrust = f32::INFINITY;
        assert!(attitude_target(&d).unwrap_err().contains("not finite"));
        let r = SET_ATTITUDE_TARGET_DATA {
            body_roll_rate: f32::NAN,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(0b1000_0000),
            ..Default::default()
        };
        assert!(attitude_target(&r).unwrap_err().contains("not finite"));
    }

    #[test]
    fn manual_control_reads_as_px4_scales_it() {
        // MAVSDK's set_manual_control_input(0.5, -1, 0.75, 0.2) sends
        // x 500, y -1000, z 750, r 200.
        let d = MANUAL_CONTROL_DATA {
            target: 1,
            x: 500,
            y: -1000,
            z: 750,
            r: 200,
            ..Default::default()
        };
        let m = manual_control(&d);
        assert_eq!((m.pitch, m.roll, m.yaw), (0.5, -1.0, 0.2));
        assert!((m.throttle - 0.5).abs() < 1e-12, "{}", m.throttle);
        // Half throttle is hover (zero), unused axes centre.
        let d = MANUAL_CONTROL_DATA {
            x: i16::MAX,
            z: 500,
            ..d
        };
        let m = manual_control(&d);
        assert_eq!((m.pitch, m.throttle), (0.0, 0.0));
    }
}
