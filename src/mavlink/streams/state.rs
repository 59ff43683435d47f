//! The vehicle-state messages of the SITL stream set: status, attitude,
//! position, GPS, altitude, HUD, home, battery and the co-regulation
//! values, each built from a [`Snapshot`] (local ENU, converted to NED /
//! WGS84 via [`frames`]).

use super::super::dialect::*;
use super::super::frames;
use super::{e7, Snapshot};
use crate::autopilot::LandedState;

/// The sensors reported present, enabled and healthy: what MAVSDK needs for
/// `health_all_ok` (MAVSDK `telemetry_impl.cpp`).
pub fn healthy_sensors() -> MavSysStatusSensor {
    MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
        | MavSysStatusSensor::MAV_SYS_STATUS_AHRS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY
        | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK
}

/// SYS_STATUS: healthy sensors, battery, control-task load.
pub fn sys_status(s: &Snapshot) -> MavMessage {
    let sensors = healthy_sensors();
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors,
        onboard_control_sensors_enabled: sensors,
        onboard_control_sensors_health: sensors,
        load: (s.utilisation * 1000.0).clamp(0.0, 1000.0) as u16,
        voltage_battery: (s.battery.voltage() * 1000.0) as u16,
        current_battery: (s.battery.current_a * 100.0).clamp(0.0, i16::MAX as f64) as i16,
        battery_remaining: (s.battery.remaining() * 100.0).round() as i8,
        ..Default::default()
    })
}

/// EXTENDED_SYS_STATE: landed state (VTOL state undefined for a quad).
pub fn extended_sys_state(s: &Snapshot) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: match s.landed {
            LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
        },
    })
}

/// ATTITUDE (NED/FRD).
pub fn attitude(s: &Snapshot) -> MavMessage {
    let (r, p, y) = s.ned_euler();
    let (rr, pr, yr) = s.body_rates();
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: s.ms(),
        roll: r as f32,
        pitch: p as f32,
        yaw: y as f32,
        rollspeed: rr as f32,
        pitchspeed: pr as f32,
        yawspeed: yr as f32,
    })
}

/// ATTITUDE_QUATERNION (NED/FRD, w x y z).
pub fn attitude_quaternion(s: &Snapshot) -> MavMessage {
    let (r, p, y) = s.ned_euler();
    let q = frames::quaternion_from_euler(r, p, y);
    let (rr, pr, yr) = s.body_rates();
    MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: s.ms(),
        q1: q[0] as f32,
        q2: q[1] as f32,
        q3: q[2] as f32,
        q4: q[3] as f32,
        rollspeed: rr as f32,
        pitchspeed: pr as f32,
        yawspeed: yr as f32,
        repr_offset_q: [0.0; 4],
    })
}

/// LOCAL_POSITION_NED from the local origin (home at boot).
pub fn local_position_ned(s: &Snapshot) -> MavMessage {
    let p = frames::enu_to_ned(&s.position);
    let v = frames::enu_to_ned(&s.velocity);
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: s.ms(),
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        vx: v.x as f32,
        vy: v.y as f32,
        vz: v.z as f32,
    })
}

/// GLOBAL_POSITION_INT: lat/lon 1e7 deg, altitude mm AMSL and above home,
/// velocity cm/s NED, heading cdeg.
pub fn global_position_int(s: &Snapshot) -> MavMessage {
    let (lat, lon, alt) = s.origin.to_global(&s.position);
    let v = frames::enu_to_ned(&s.velocity);
    let (_, _, yaw) = s.ned_euler();
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: s.ms(),
        lat: e7(lat),
        lon: e7(lon),
        alt: (alt * 1000.0).round() as i32,
        relative_alt: ((s.position.z - s.home.z) * 1000.0).round() as i32,
        vx: (v.x * 100.0).round().clamp(-32767.0, 32767.0) as i16,
        vy: (v.y * 100.0).round().clamp(-32767.0, 32767.0) as i16,
        vz: (v.z * 100.0).round().clamp(-32767.0, 32767.0) as i16,
        hdg: (frames::heading_deg(yaw) * 100.0).round() as u16 % 36000,
    })
}

/// GPS_RAW_INT: a 3D fix with 12 satellites and 0.5 m / 0.8 m accuracy
/// (a simulated receiver; the position is exact).
pub fn gps_raw_int(s: &Snapshot) -> MavMessage {
    let (lat, lon, alt) = s.origin.to_global(&s.position);
    let speed = s.velocity.xy().norm();
    MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: s.us(),
        lat: e7(lat),
        lon: e7(lon),
        alt: (alt * 1000.0).round() as i32,
        eph: 50,
        epv: 80,
        vel: (speed * 100.0).round().min(65534.0) as u16,
        cog: frames::course_deg(&s.velocity)
            .map(|c| (c * 100.0).round() as u16 % 36000)
            .unwrap_or(u16::MAX),
        fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
        satellites_visible: 12,
        alt_ellipsoid: (alt * 1000.0).round() as i32,
        h_acc: 500,
        v_acc: 800,
        vel_acc: 100,
        hdg_acc: 0,
        yaw: 0,
    })
}

/// ALTITUDE: AMSL, local (up) and above home.
pub fn altitude(s: &Snapshot) -> MavMessage {
    let amsl = s.origin.alt_m + s.position.z;
    MavMessage::ALTITUDE(ALTITUDE_DATA {
        time_usec: s.us(),
        altitude_monotonic: s.position.z as f32,
        altitude_amsl: amsl as f32,
        altitude_local: s.position.z as f32,
        altitude_relative: (s.position.z - s.home.z) as f32,
        altitude_terrain: f32::NAN,
        bottom_clearance: s.position.z as f32,
    })
}

/// VFR_HUD: speeds, heading, throttle, altitude AMSL.
pub fn vfr_hud(s: &Snapshot) -> MavMessage {
    let (_, _, yaw) = s.ned_euler();
    let gs = s.velocity.xy().norm();
    MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: gs as f32,
        groundspeed: gs as f32,
        alt: (s.origin.alt_m + s.position.z) as f32,
        climb: s.velocity.z as f32,
        heading: frames::heading_deg(yaw).round() as i16 % 360,
        throttle: (s.throttle * 100.0).clamp(0.0, 100.0) as u16,
    })
}

/// HOME_POSITION: WGS84 and local NED.
pub fn home_position(s: &Snapshot) -> MavMessage {
    let (lat, lon, alt) = s.origin.to_global(&s.home);
    let h = frames::enu_to_ned(&s.home);
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: e7(lat),
        longitude: e7(lon),
        altitude: (alt * 1000.0).round() as i32,
        x: h.x as f32,
        y: h.y as f32,
        z: h.z as f32,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: s.us(),
    })
}

/// BATTERY_STATUS: one pack voltage, current, consumption, remaining.
pub fn battery_status(s: &Snapshot) -> MavMessage {
    let mut voltages = [u16::MAX; 10];
    voltages[0] = (s.battery.voltage() * 1000.0) as u16;
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: s.battery.consumed_mah.round() as i32,
        energy_consumed: -1,
        temperature: i16::MAX,
        voltages,
        current_battery: (s.battery.current_a * 100.0).clamp(0.0, i16::MAX as f64) as i16,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: (s.battery.remaining() * 100.0).round() as i8,
        time_remaining: 0,
        charge_state: MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
        voltages_ext: [0; 4],
        mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask: MavBatteryFault::empty(),
    })
}

/// NAMED_VALUE_FLOAT with a name of at most 10 characters.
pub fn named_value_float(s: &Snapshot, name: &str, value: f64) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms: s.ms(),
        value: value as f32,
        name: super::super::encode_char_array(name),
    })
}

/// The co-regulation state: `CPS_RATE` (Hz), `CPS_RREF` (the rate
/// reference, Hz; the parameter is `CPS_RATE_REF`, but NAMED_VALUE_FLOAT
/// names hold at most 10 characters), `CPS_UTIL` (control-task execution
/// time / hold period).
pub fn coregulation(s: &Snapshot) -> Vec<MavMessage> {
    vec![
        named_value_float(s, "CPS_RATE", s.rate_hz),
        named_value_float(s, "CPS_RREF", s.rate_ref_hz),
        named_value_float(s, "CPS_UTIL", s.utilisation),
    ]
}
