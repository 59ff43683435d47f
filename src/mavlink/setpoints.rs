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
//! - SET_ATTITUDE_TARGET: [`attitude_target`] (its own module).

use super::commands::Context;
use super::dialect::*;
use crate::autopilot::{ManualInput, OffboardSetpoint};
use crate::model::Vec3;

mod attitude_target;
pub use attitude_target::attitude_target;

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
