//! The setpoint messages of PX4's stream set, built from the [`Setpoint`] of
//! a [`Snapshot`] (local ENU, converted to NED / FRD / WGS84 via [`frames`]
//! as LOCAL_POSITION_NED is):
//!
//! - POSITION_TARGET_LOCAL_NED: the trajectory setpoint the controller
//!   tracks now (the moving reference point, its velocity and acceleration
//!   feed-forward, the heading held and its rate), PX4
//!   `mavlink/streams/POSITION_TARGET_LOCAL_NED.hpp`: a field that is not
//!   part of the setpoint is NaN and its `*_IGNORE` bit is set. While the
//!   motors are off nothing is tracked (the motor gate applies zero thrust):
//!   every field is NaN and ignored, as PX4 publishes its empty setpoint on
//!   the ground.
//! - POSITION_TARGET_GLOBAL_INT: where the autopilot is headed (PX4 sends
//!   the navigator's `position_setpoint_triplet.current`, the waypoint, not
//!   the moving point), AMSL, with the local setpoint's velocity,
//!   acceleration and yaw (PX4 `POSITION_TARGET_GLOBAL_INT.hpp`); only while
//!   there is a target.
//! - ATTITUDE_TARGET: the attitude and thrust the controller asks for (PX4
//!   `ATTITUDE_TARGET.hpp`). The thesis LQR (eq. 3.4) has no inner attitude
//!   loop whose setpoint could be sent; what it regulates the attitude to is
//!   the attitude of its reference state (the acceleration feed-forward's
//!   roll and pitch, level without one, at the heading held), with the
//!   reference's body rates (the heading's yaw rate) and the commanded
//!   collective thrust over the rotors' largest. With the motors off:
//!   level at the present heading, zero thrust, attitude and rates ignored.
//! - NAV_CONTROLLER_OUTPUT: attitude setpoint, heading held, bearing and
//!   horizontal distance to the target, the controller's altitude and speed
//!   errors (PX4 `NAV_CONTROLLER_OUTPUT.hpp`: `alt_error` is altitude minus
//!   setpoint, `aspd_error` speed minus setpoint, ground speed here as in
//!   VFR_HUD) and the cross-track error to the leg; only while there is a
//!   target.

use super::super::dialect::*;
use super::super::frames;
use super::{e7, Setpoint, Snapshot};
use crate::model::Vec3;

/// A setpoint on the wire: NED position, velocity, acceleration, yaw and yaw
/// rate (about down); NaN where it is not part of the setpoint.
struct NedSetpoint {
    position: Vec3,
    velocity: Vec3,
    acceleration: Vec3,
    yaw: f64,
    yaw_rate: f64,
}

impl NedSetpoint {
    /// Nothing tracked: every field NaN.
    fn none() -> Self {
        let nan = Vec3::repeat(f64::NAN);
        NedSetpoint {
            position: nan,
            velocity: nan,
            acceleration: nan,
            yaw: f64::NAN,
            yaw_rate: f64::NAN,
        }
    }

    /// `sp` in NED: vectors swapped as in LOCAL_POSITION_NED, the ENU yaw
    /// turned into a NED heading, the counter-clockwise rate negated (it
    /// turns about down).
    fn of(sp: &Setpoint) -> Self {
        NedSetpoint {
            position: frames::enu_to_ned(&sp.position),
            velocity: frames::enu_to_ned(&sp.velocity),
            acceleration: frames::enu_to_ned(&sp.acceleration),
            yaw: frames::euler_enu_to_ned(0.0, 0.0, sp.yaw).2,
            yaw_rate: -sp.yaw_rate,
        }
    }

    /// PX4's type mask: the ignore bit of every field that is not finite.
    fn type_mask(&self) -> PositionTargetTypemask {
        use PositionTargetTypemask as M;
        let fields = [
            (self.position.x, M::POSITION_TARGET_TYPEMASK_X_IGNORE),
            (self.position.y, M::POSITION_TARGET_TYPEMASK_Y_IGNORE),
            (self.position.z, M::POSITION_TARGET_TYPEMASK_Z_IGNORE),
            (self.velocity.x, M::POSITION_TARGET_TYPEMASK_VX_IGNORE),
            (self.velocity.y, M::POSITION_TARGET_TYPEMASK_VY_IGNORE),
            (self.velocity.z, M::POSITION_TARGET_TYPEMASK_VZ_IGNORE),
            (self.acceleration.x, M::POSITION_TARGET_TYPEMASK_AX_IGNORE),
            (self.acceleration.y, M::POSITION_TARGET_TYPEMASK_AY_IGNORE),
            (self.acceleration.z, M::POSITION_TARGET_TYPEMASK_AZ_IGNORE),
            (self.yaw, M::POSITION_TARGET_TYPEMASK_YAW_IGNORE),
            (self.yaw_rate, M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE),
        ];
        fields
            .iter()
            .filter(|(v, _)| !v.is_finite())
            .fold(M::empty(), |m, (_, bit)| m | *bit)
    }
}

/// The snapshot's setpoint in NED, all NaN while the motors are off.
fn ned_setpoint(s: &Snapshot) -> NedSetpoint {
    s.setpoint
        .as_ref()
        .map_or_else(NedSetpoint::none, NedSetpoint::of)
}

/// POSITION_TARGET_LOCAL_NED from the local origin (home at boot), as
/// LOCAL_POSITION_NED (module docs).
pub fn position_target_local_ned(s: &Snapshot) -> MavMessage {
    let n = ned_setpoint(s);
    MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: s.ms(),
        type_mask: n.type_mask(),
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: n.position.x as f32,
        y: n.position.y as f32,
        z: n.position.z as f32,
        vx: n.velocity.x as f32,
        vy: n.velocity.y as f32,
        vz: n.velocity.z as f32,
        afx: n.acceleration.x as f32,
        afy: n.acceleration.y as f32,
        afz: n.acceleration.z as f32,
        yaw: n.yaw as f32,
        yaw_rate: n.yaw_rate as f32,
    })
}

/// POSITION_TARGET_GLOBAL_INT: the target, lat/lon 1e7 deg and altitude
/// AMSL (MAV_FRAME_GLOBAL, as PX4), with the local setpoint's velocity,
/// acceleration and yaw (module docs); `None` without a target.
pub fn position_target_global_int(s: &Snapshot) -> Option<MavMessage> {
    let sp = s.setpoint.as_ref()?;
    let target = sp.target?;
    let (lat, lon, alt) = s.origin.to_global(&target);
    let mut n = NedSetpoint::of(sp);
    n.position = frames::enu_to_ned(&target);
    Some(MavMessage::POSITION_TARGET_GLOBAL_INT(
        POSITION_TARGET_GLOBAL_INT_DATA {
            time_boot_ms: s.ms(),
            type_mask: n.type_mask(),
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL,
            lat_int: e7(lat),
            lon_int: e7(lon),
            alt: alt as f32,
            vx: n.velocity.x as f32,
            vy: n.velocity.y as f32,
            vz: n.velocity.z as f32,
            afx: n.acceleration.x as f32,
            afy: n.acceleration.y as f32,
            afz: n.acceleration.z as f32,
            yaw: n.yaw as f32,
            yaw_rate: n.yaw_rate as f32,
        },
    ))
}

/// ATTITUDE_TARGET (NED/FRD, w x y z; module docs).
pub fn attitude_target(s: &Snapshot) -> MavMessage {
    use AttitudeTargetTypemask as M;
    let (euler, rates, thrust, type_mask) = match &s.setpoint {
        Some(sp) => {
            let (r, p, y) = sp.attitude;
            (
                frames::euler_enu_to_ned(r, p, y),
                frames::body_rates_flu_to_frd(0.0, 0.0, sp.yaw_rate),
                sp.thrust.clamp(0.0, 1.0),
                M::empty(),
            )
        }
        None => (
            (0.0, 0.0, s.ned_euler().2),
            (0.0, 0.0, 0.0),
            0.0,
            M::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE,
        ),
    };
    let q = frames::quaternion_from_euler(euler.0, euler.1, euler.2);
    MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
        time_boot_ms: s.ms(),
        type_mask,
        q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
        body_roll_rate: rates.0 as f32,
        body_pitch_rate: rates.1 as f32,
        body_yaw_rate: rates.2 as f32,
        thrust: thrust as f32,
    })
}

/// Horizontal distance of `p` from the line through `from` and `to`, m; from
/// the vertical through `to` when the leg has no horizontal length.
fn cross_track(from: &Vec3, to: &Vec3, p: &Vec3) -> f64 {
    let leg = (to - from).xy();
    let len = leg.norm();
    if len < 1e-6 {
        return (p - to).xy().norm();
    }
    let rel = (p - from).xy();
    (leg.x * rel.y - leg.y * rel.x).abs() / len
}

/// An angle in degrees, rounded, in [-180, 180] (PX4 rounds the radians'
/// degrees into the int16 fields).
fn deg_i16(rad: f64) -> i16 {
    frames::wrap_pi(rad).to_degrees().round() as i16
}

/// NAV_CONTROLLER_OUTPUT (module docs); `None` without a target.
pub fn nav_controller_output(s: &Snapshot) -> Option<MavMessage> {
    let sp = s.setpoint.as_ref()?;
    let target = sp.target?;
    let (roll, pitch, _) = frames::euler_enu_to_ned(sp.attitude.0, sp.attitude.1, sp.attitude.2);
    let heading_yaw = frames::euler_enu_to_ned(0.0, 0.0, sp.yaw).2;
    let to_target = target - s.position;
    // NED bearing: clockwise from north, atan2(east, north).
    let bearing = to_target.x.atan2(to_target.y);
    Some(MavMessage::NAV_CONTROLLER_OUTPUT(
        NAV_CONTROLLER_OUTPUT_DATA {
            nav_roll: roll.to_degrees() as f32,
            nav_pitch: pitch.to_degrees() as f32,
            nav_bearing: deg_i16(heading_yaw),
            target_bearing: deg_i16(bearing),
            wp_dist: to_target.xy().norm().round().clamp(0.0, u16::MAX as f64) as u16,
            alt_error: (s.position.z - sp.position.z) as f32,
            aspd_error: (s.velocity.xy().norm() - sp.velocity.xy().norm()) as f32,
            xtrack_error: cross_track(&sp.leg_start, &target, &s.position) as f32,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::super::Battery;
    use super::*;
    use crate::autopilot::{FlightMode, LandedState};
    use crate::mavlink::frames::GeoOrigin;
    use std::f64::consts::FRAC_PI_2;

    fn snapshot(setpoint: Option<Setpoint>) -> Snapshot {
        Snapshot {
            t: 12.5,
            position: Vec3::new(0.0, 0.0, 2.0),
            velocity: Vec3::zeros(),
            euler: (0.0, 0.0, FRAC_PI_2),
            euler_rates: (0.0, 0.0, 0.0),
            origin: GeoOrigin::PX4_DEFAULT,
            home: Vec3::zeros(),
            armed: setpoint.is_some(),
            mode: FlightMode::Hold,
            landed: LandedState::InAir,
            failsafe: false,
            terminated: false,
            battery: Battery::full_3s_2200(),
            rate_hz: 50.0,
            rate_ref_hz: 50.0,
            utilisation: 0.0,
            throttle: 0.5,
            sysid: 1,
            setpoint,
        }
    }

    /// A setpoint with distinct values in every axis (ENU).
    fn setpoint() -> Setpoint {
        Setpoint {
            position: Vec3::new(1.0, 2.0, 3.0),
            velocity: Vec3::new(0.4, 0.5, 0.6),
            acceleration: Vec3::new(-0.1, 0.2, -0.3),
            leg_start: Vec3::new(0.0, 0.0, 3.0),
            yaw: 0.0,
            yaw_rate: 0.25,
            attitude: (0.0, 0.0, 0.0),
            thrust: 0.32,
            target: Some(Vec3::new(0.0, 100.0, 5.0)),
        }
    }

    #[test]
    fn local_target_is_in_ned_with_every_field_valid_in_flight() {
        let MavMessage::POSITION_TARGET_LOCAL_NED(m) =
            position_target_local_ned(&snapshot(Some(setpoint())))
        else {
            panic!("wrong message")
        };
        assert_eq!(m.time_boot_ms, 12_500);
        assert_eq!(m.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!(m.type_mask.bits(), 0);
        // x north = ENU y, y east = ENU x, z down = -ENU z.
        assert_eq!((m.x, m.y, m.z), (2.0, 1.0, -3.0));
        assert_eq!((m.vx, m.vy, m.vz), (0.5, 0.4, -0.6));
        assert_eq!((m.afx, m.afy, m.afz), (0.2, -0.1, 0.3));
        // Facing east (ENU yaw 0) is a NED heading of +90 deg; a
        // counter-clockwise turn is a negative rate about down.
        assert!(
            (m.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6,
            "{}",
            m.yaw
        );
        assert_eq!(m.yaw_rate, -0.25);
        // Facing north is heading 0.
        let mut sp = setpoint();
        sp.yaw = FRAC_PI_2;
        let MavMessage::POSITION_TARGET_LOCAL_NED(m) =
            position_target_local_ned(&snapshot(Some(sp)))
        else {
            panic!("wrong message")
        };
        assert!(m.yaw.abs() < 1e-6, "{}", m.yaw);
    }

    #[test]
    fn nothing_is_tracked_with_the_motors_off() {
        let s = snapshot(None);
        let MavMessage::POSITION_TARGET_LOCAL_NED(m) = position_target_local_ned(&s) else {
            panic!("wrong message")
        };
        // X..AZ (bits 0-8), YAW (10) and YAW_RATE (11); not FORCE_SET (9).
        assert_eq!(m.type_mask.bits(), 0b1101_1111_1111);
        assert!(
            [m.x, m.y, m.z, m.vx, m.vy, m.vz, m.afx, m.afy, m.afz, m.yaw, m.yaw_rate]
                .iter()
                .all(|v| v.is_nan())
        );
        assert!(position_target_global_int(&s).is_none());
        assert!(nav_controller_output(&s).is_none());
        let MavMessage::ATTITUDE_TARGET(a) = attitude_target(&s) else {
            panic!("wrong message")
        };
        // Rates (bits 0-2) and attitude (bit 7) ignored; zero thrust.
        assert_eq!(a.type_mask.bits(), 0b1000_0111);
        assert_eq!(a.thrust, 0.0);
        // Level at the present heading (north: NED yaw 0).
        assert!((a.q[0] - 1.0).abs() < 1e-6 && a.q[1..].iter().all(|c| c.abs() < 1e-6));
    }

    #[test]
    fn global_target_is_the_target_in_wgs84_amsl() {
        let MavMessage::POSITION_TARGET_GLOBAL_INT(m) =
            position_target_global_int(&snapshot(Some(setpoint()))).unwrap()
        else {
            panic!("wrong message")
        };
        // 100 m north of PX4's default home: 100 / 6378137 rad of latitude.
        let lat = 47.397742 + (100.0f64 / 6_378_137.0).to_degrees();
        assert_eq!(m.lat_int, (lat * 1e7).round() as i32);
        assert_eq!(m.lon_int, 85_455_940);
        assert_eq!(m.alt, 493.0);
        assert_eq!(m.coordinate_frame, MavFrame::MAV_FRAME_GLOBAL);
        assert_eq!(m.type_mask.bits(), 0);
        assert_eq!((m.vx, m.vy, m.vz), (0.5, 0.4, -0.6));
        assert_eq!(m.yaw_rate, -0.25);
    }

    #[test]
    fn attitude_target_is_the_reference_attitude_in_ned() {
        let mut sp = setpoint();
        // Facing east, level: NED yaw +90 deg, q = (cos 45, 0, 0, sin 45).
        let MavMessage::ATTITUDE_TARGET(a) = attitude_target(&snapshot(Some(sp))) else {
            panic!("wrong message")
        };
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let want = [h, 0.0, 0.0, h];
        assert!(
            a.q.iter().zip(want).all(|(q, w)| (q - w).abs() < 1e-6),
            "{:?}",
            a.q
        );
        assert_eq!(a.type_mask.bits(), 0);
        assert_eq!(a.thrust, 0.32);
        assert_eq!(
            (a.body_roll_rate, a.body_pitch_rate, a.body_yaw_rate),
            (0.0, 0.0, -0.25)
        );
        // Facing north, rolled right 0.2 rad (FLU roll +0.2 is right wing
        // down, FRD roll +0.2 too): q = (cos 0.1, sin 0.1, 0, 0).
        sp.attitude = (0.2, 0.0, FRAC_PI_2);
        let MavMessage::ATTITUDE_TARGET(a) = attitude_target(&snapshot(Some(sp))) else {
            panic!("wrong message")
        };
        let want = [0.1f32.cos(), 0.1f32.sin(), 0.0, 0.0];
        assert!(
            a.q.iter().zip(want).all(|(q, w)| (q - w).abs() < 1e-6),
            "{:?}",
            a.q
        );
        // Nose up 0.2 rad is FLU pitch -0.2 (y left: a positive turn about
        // it lowers the nose) and FRD pitch +0.2.
        sp.attitude = (0.0, -0.2, FRAC_PI_2);
        let MavMessage::ATTITUDE_TARGET(a) = attitude_target(&snapshot(Some(sp))) else {
            panic!("wrong message")
        };
        let want = [0.1f32.cos(), 0.0, 0.1f32.sin(), 0.0];
        assert!(
            a.q.iter().zip(want).all(|(q, w)| (q - w).abs() < 1e-6),
            "{:?}",
            a.q
        );
        let norm: f32 = a.q.iter().map(|c| c * c).sum();
        assert!((norm - 1.0).abs() < 1e-6);
    }

    #[test]
    fn nav_controller_output_measures_to_the_target_and_the_leg() {
        let mut sp = setpoint();
        // Vehicle at (2, 5, 2) ENU, reference 1 m higher and slower; the leg
        // runs north from the origin to (0, 10).
        sp.position = Vec3::new(2.0, 5.0, 3.0);
        sp.velocity = Vec3::new(0.0, 1.0, 0.0);
        sp.leg_start = Vec3::new(0.0, 0.0, 2.0);
        sp.target = Some(Vec3::new(5.0, 9.0, 2.0));
        sp.yaw = 0.0;
        sp.attitude = (0.1, -0.05, 0.0);
        let mut s = snapshot(Some(sp));
        s.position = Vec3::new(2.0, 5.0, 2.0);
        s.velocity = Vec3::new(0.0, 1.5, 0.0);
        let MavMessage::NAV_CONTROLLER_OUTPUT(m) = nav_controller_output(&s).unwrap() else {
            panic!("wrong message")
        };
        // Target 3 m east and 4 m north: 5 m away, bearing atan(3/4).
        assert_eq!(m.wp_dist, 5);
        assert_eq!(m.target_bearing, 37);
        // Heading east.
        assert_eq!(m.nav_bearing, 90);
        assert!((m.nav_roll - 0.1f32.to_degrees()).abs() < 1e-4);
        assert!((m.nav_pitch - 0.05f32.to_degrees()).abs() < 1e-4);
        assert_eq!(m.alt_error, -1.0);
        assert_eq!(m.aspd_error, 0.5);
        // The leg from (0, 0) to (5, 9); the vehicle's distance from it.
        let want = (5.0f64 * 5.0 - 9.0 * 2.0).abs() / (25.0f64 + 81.0).sqrt();
        assert!(
            (m.xtrack_error as f64 - want).abs() < 1e-6,
            "{}",
            m.xtrack_error
        );
        // A bearing south-west wraps into [-180, 180].
        let mut sp2 = sp;
        sp2.target = Some(Vec3::new(-1.0, 2.0, 2.0));
        let mut s2 = snapshot(Some(sp2));
        s2.position = s.position;
        let MavMessage::NAV_CONTROLLER_OUTPUT(m) = nav_controller_output(&s2).unwrap() else {
            panic!("wrong message")
        };
        assert_eq!(m.target_bearing, -135);
    }

    #[test]
    fn cross_track_of_a_vertical_leg_is_the_distance_from_its_vertical() {
        let a = Vec3::new(1.0, 1.0, 0.0);
        let b = Vec3::new(1.0, 1.0, 5.0);
        assert_eq!(cross_track(&a, &b, &Vec3::new(4.0, 5.0, 2.0)), 5.0);
        // On the line, off its end: zero.
        assert_eq!(
            cross_track(
                &Vec3::zeros(),
                &Vec3::new(2.0, 0.0, 0.0),
                &Vec3::new(7.0, 0.0, 1.0)
            ),
            0.0
        );
    }
}
