//! SET_ATTITUDE_TARGET read as PX4's mavlink receiver reads it
//! (`mavlink_receiver.cpp`, `handle_message_set_attitude_target`), into the
//! autopilot's attitude demand ([`AttitudeDemand`]; how it is flown is the
//! autopilot's `offboard::attitude`).
//!
//! Type mask (ATTITUDE_TARGET_TYPEMASK), as PX4 picks its parts:
//! an attitude unless bit 7 ignores it, else body rates if neither the
//! roll nor the pitch rate is ignored (bits 0, 1), else nothing (refused
//! with the reason; PX4 drops it silently). The attitude quaternion
//! (NED to body FRD) must be within 1 % of unit length (it is
//! normalised); its yaw is the yaw demand, and the thrust vector is its
//! body up axis times the collective thrust (clamped to 0..1), or the
//! rotated `thrust_body` (each part clamped to -1..1) when bit 5 asks for
//! it. Body rates give the roll and pitch rates and, unless bit 2
//! ignores it, the yaw rate. A thrust ignored by bit 6 is refused: PX4
//! would fly zero thrust (its setpoint's default), a fall, not a demand.
//! MAVSDK's `set_attitude` ignores the three rates, `set_attitude_rate`
//! the attitude (its `offboard_impl.cpp`).

use super::{ned_to_enu, yaw_to_enu};
use crate::autopilot::{AttitudeDemand, OffboardSetpoint};
use crate::mavlink::dialect::*;
use crate::model::Vec3;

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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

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
}
