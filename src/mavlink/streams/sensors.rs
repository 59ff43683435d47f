//! The onboard link's sensor-level messages: motor outputs, odometry, a
//! perfect IMU and the system time.

use super::super::dialect::*;
use super::super::frames;
use super::Snapshot;
use crate::autopilot::LandedState;

/// Standard gravity, m/s^2.
const G: f64 = 9.80665;

/// Rotate a NED vector into the FRD body frame of NED/FRD ZYX Euler angles.
fn ned_to_frd(v: (f64, f64, f64), roll: f64, pitch: f64, yaw: f64) -> (f64, f64, f64) {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    // Rows of R^T, where R = Rz(yaw) Ry(pitch) Rx(roll) maps body to NED.
    let x = cp * cy * v.0 + cp * sy * v.1 - sp * v.2;
    let y = (sr * sp * cy - cr * sy) * v.0 + (sr * sp * sy + cr * cy) * v.1 + sr * cp * v.2;
    let z = (cr * sp * cy + sr * sy) * v.0 + (cr * sp * sy - sr * cy) * v.1 + cr * cp * v.2;
    (x, y, z)
}

/// SERVO_OUTPUT_RAW: the four motor outputs as PWM, 1000 us when disarmed,
/// 1000 + 1000 x throttle when armed (the collective: the mixer's per-rotor
/// split is not kept in the snapshot).
pub fn servo_output_raw(s: &Snapshot) -> MavMessage {
    let pwm = if s.armed {
        (1000.0 + 1000.0 * s.throttle.clamp(0.0, 1.0)).round() as u16
    } else {
        1000
    };
    MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
        time_usec: (s.t * 1e6).clamp(0.0, u32::MAX as f64) as u32,
        servo1_raw: pwm,
        servo2_raw: pwm,
        servo3_raw: pwm,
        servo4_raw: pwm,
        ..Default::default()
    })
}

/// ODOMETRY as PX4 sends it: pose in LOCAL_NED, velocity and rates in the
/// BODY_FRD child frame; covariances unknown (NaN first element).
pub fn odometry(s: &Snapshot) -> MavMessage {
    let p = frames::enu_to_ned(&s.position);
    let v = frames::enu_to_ned(&s.velocity);
    let (r, pi, y) = s.ned_euler();
    let q = frames::quaternion_from_euler(r, pi, y);
    let vb = ned_to_frd((v.x, v.y, v.z), r, pi, y);
    let (rr, pr, yr) = s.body_rates();
    let mut unknown = [0.0f32; 21];
    unknown[0] = f32::NAN;
    MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: s.us(),
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
        vx: vb.0 as f32,
        vy: vb.1 as f32,
        vz: vb.2 as f32,
        rollspeed: rr as f32,
        pitchspeed: pr as f32,
        yawspeed: yr as f32,
        pose_covariance: unknown,
        velocity_covariance: unknown,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter: 0,
        estimator_type: MavEstimatorType::MAV_ESTIMATOR_TYPE_NAIVE,
        quality: 100,
    })
}

/// HIGHRES_IMU of a perfect IMU: the specific force in FRD (thrust over
/// mass along the body axis while the rotors turn, taken as 2 g x throttle
/// since the throttle is the collective over twice the hover thrust; the
/// ground's reaction, g upwards, while standing), the body rates, the
/// Earth field at PX4's default home (0.21 G north, 0.43 G down) and ISA
/// pressure and temperature at the altitude.
pub fn highres_imu(s: &Snapshot) -> MavMessage {
    let (r, p, y) = s.ned_euler();
    let f = if s.throttle > 0.0 {
        (0.0, 0.0, -2.0 * G * s.throttle)
    } else if s.landed == LandedState::OnGround {
        ned_to_frd((0.0, 0.0, -G), r, p, y)
    } else {
        (0.0, 0.0, 0.0)
    };
    let (gx, gy, gz) = s.body_rates();
    let m = ned_to_frd((0.21, 0.0, 0.43), r, p, y);
    let amsl = s.origin.alt_m + s.position.z;
    let pressure_hpa = 1013.25 * (1.0 - 2.25577e-5 * amsl).max(0.0).powf(5.25588);
    MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
        time_usec: s.us(),
        xacc: f.0 as f32,
        yacc: f.1 as f32,
        zacc: f.2 as f32,
        xgyro: gx as f32,
        ygyro: gy as f32,
        zgyro: gz as f32,
        xmag: m.0 as f32,
        ymag: m.1 as f32,
        zmag: m.2 as f32,
        abs_pressure: pressure_hpa as f32,
        diff_pressure: 0.0,
        pressure_alt: amsl as f32,
        temperature: (15.0 - 0.0065 * amsl) as f32,
        fields_updated: HighresImuUpdatedFlags::all(),
        id: 0,
    })
}

/// SYSTEM_TIME: the host's Unix time (MAVSDK's `unix_epoch_time`) and the
/// sim time since boot.
pub fn system_time(s: &Snapshot) -> MavMessage {
    let unix_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0);
    MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: unix_us,
        time_boot_ms: s.ms(),
    })
}
