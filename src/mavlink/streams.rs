//! Telemetry streams: one small function per message, built from a
//! [`Snapshot`] of the vehicle (local ENU, converted to NED / WGS84 here via
//! [`super::frames`]), and ONE rate table ([`RATES`]) with PX4 SITL's rates
//! per link mode (PX4 `mavlink_main.cpp configure_streams`: normal mode for
//! the GCS link, with the 50 Hz attitude / position boosts of PX4 SITL's
//! `px4-rc.mavlink`; onboard mode for the API link).
//!
//! Rates are in sim time (the daemon's `--speed` scales them). The default
//! rates are capped at [`MAX_WALL_RATE_HZ`] of wall time so that a fast run
//! does not flood Python clients; a rate a client asked for with
//! SET_MESSAGE_INTERVAL is given as asked (up to one message per service
//! pass of the flight loop). HEARTBEAT leaves at least once per wall second
//! whatever the speed (MAVSDK drops a system after 3 s of silence).

use super::dialect::*;
use super::frames::{self, GeoOrigin};
use crate::autopilot::{FlightMode, LandedState};
use crate::model::Vec3;

/// Highest wall-clock rate of a stream at its default rate, Hz.
pub const MAX_WALL_RATE_HZ: f64 = 50.0;

/// Shortest interval SET_MESSAGE_INTERVAL can ask for, s (1 kHz, the
/// fastest control rate the flight loop runs).
pub const MIN_INTERVAL_S: f64 = 1e-3;

/// The two stream sets PX4 SITL uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkMode {
    /// PX4 `MAVLINK_MODE_NORMAL` (the GCS link, QGC / pymavlink).
    Normal,
    /// PX4 `MAVLINK_MODE_ONBOARD` (the API link, MAVSDK / MAVROS).
    Onboard,
}

/// The streams the vehicle can send periodically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    Heartbeat,
    SysStatus,
    ExtendedSysState,
    Attitude,
    AttitudeQuaternion,
    LocalPositionNed,
    GlobalPositionInt,
    GpsRawInt,
    Altitude,
    VfrHud,
    HomePosition,
    BatteryStatus,
    MissionCurrent,
    /// NAMED_VALUE_FLOAT CPS_RATE, CPS_RREF, CPS_UTIL (three messages).
    CoRegulation,
    ServoOutputRaw,
    Odometry,
    HighresImu,
    SystemTime,
}

/// The rate table: stream, message id, default rate in normal mode and in
/// onboard mode, Hz (0 = off by default).
pub const RATES: [(Stream, u32, f64, f64); 18] = [
    (Stream::Heartbeat, 0, 1.0, 1.0),
    (Stream::SysStatus, 1, 1.0, 5.0),
    (Stream::ExtendedSysState, 245, 1.0, 5.0),
    // PX4 SITL boosts these four to 50 Hz on the GCS link.
    (Stream::Attitude, 30, 50.0, 50.0),
    (Stream::AttitudeQuaternion, 31, 50.0, 50.0),
    (Stream::LocalPositionNed, 32, 50.0, 30.0),
    (Stream::GlobalPositionInt, 33, 50.0, 50.0),
    (Stream::GpsRawInt, 24, 1.0, 5.0),
    (Stream::Altitude, 141, 1.0, 10.0),
    (Stream::VfrHud, 74, 4.0, 10.0),
    (Stream::HomePosition, 242, 0.5, 0.5),
    (Stream::BatteryStatus, 147, 0.5, 0.5),
    (Stream::MissionCurrent, 42, 1.0, 1.0),
    (Stream::CoRegulation, 251, 2.0, 5.0),
    (Stream::ServoOutputRaw, 36, 1.0, 10.0),
    (Stream::Odometry, 331, 0.0, 30.0),
    (Stream::HighresImu, 105, 0.0, 50.0),
    (Stream::SystemTime, 2, 1.0, 1.0),
];

/// Default rate of `stream` in `mode`, Hz.
pub fn default_rate(stream: Stream, mode: LinkMode) -> f64 {
    RATES
        .iter()
        .find(|r| r.0 == stream)
        .map(|r| match mode {
            LinkMode::Normal => r.2,
            LinkMode::Onboard => r.3,
        })
        .unwrap_or(0.0)
}

/// The stream that sends message `msg_id`, if any.
pub fn stream_of(msg_id: u32) -> Option<Stream> {
    RATES.iter().find(|r| r.1 == msg_id).map(|r| r.0)
}

/// The battery of thesis 2.3: a 3S lithium-polymer pack of 2200 mAh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    /// Capacity, mAh.
    pub capacity_mah: f64,
    /// Charge drawn so far, mAh.
    pub consumed_mah: f64,
    /// Present current, A.
    pub current_a: f64,
}

impl Battery {
    /// A full 3S 2200 mAh pack.
    pub fn full_3s_2200() -> Self {
        Battery {
            capacity_mah: 2200.0,
            consumed_mah: 0.0,
            current_a: 0.0,
        }
    }

    /// Remaining fraction, 0..1.
    pub fn remaining(&self) -> f64 {
        (1.0 - self.consumed_mah / self.capacity_mah).clamp(0.0, 1.0)
    }

    /// Pack voltage, V: a linear open-circuit curve per cell from 4.2 V
    /// (full) to 3.5 V (empty), a simple stand-in for a LiPo discharge curve.
    pub fn voltage(&self) -> f64 {
        3.0 * (3.5 + 0.7 * self.remaining())
    }

    /// Draw `power_w` (propulsion power, the sum of the momentum-theory
    /// rotor powers, thesis eq. 4.5) for `dt` seconds.
    pub fn drain(&mut self, power_w: f64, dt: f64) {
        if !(power_w.is_finite() && dt.is_finite() && dt > 0.0) {
            return;
        }
        let v = self.voltage().max(1.0);
        self.current_a = power_w.max(0.0) / v;
        self.consumed_mah += self.current_a * dt / 3.6;
    }
}

/// Everything the streams report, in the core's frames (local ENU, FLU
/// body, ZYX Euler angles), copied out of the flight state once per tick.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Sim time, s.
    pub t: f64,
    /// Position, m (ENU).
    pub position: Vec3,
    /// Velocity, m/s (ENU).
    pub velocity: Vec3,
    /// Roll, pitch, yaw (ENU/FLU), rad.
    pub euler: (f64, f64, f64),
    /// Euler-angle rates, rad/s (used as body rates: small-angle).
    pub euler_rates: (f64, f64, f64),
    /// The local frame's geodetic origin.
    pub origin: GeoOrigin,
    /// Home, local ENU.
    pub home: Vec3,
    pub armed: bool,
    pub mode: FlightMode,
    pub landed: LandedState,
    /// A failsafe is active (HEARTBEAT system_status CRITICAL).
    pub failsafe: bool,
    pub battery: Battery,
    /// Control rate of the last hold, Hz.
    pub rate_hz: f64,
    /// Rate reference, Hz.
    pub rate_ref_hz: f64,
    /// Control-task utilisation: execution time over hold period.
    pub utilisation: f64,
    /// Collective thrust as a fraction of the maximum (VFR_HUD throttle).
    pub throttle: f64,
    /// The vehicle's system id.
    pub sysid: u8,
}

impl Snapshot {
    fn ms(&self) -> u32 {
        (self.t * 1000.0).clamp(0.0, u32::MAX as f64) as u32
    }
    fn us(&self) -> u64 {
        (self.t * 1e6).max(0.0) as u64
    }
    fn ned_euler(&self) -> (f64, f64, f64) {
        frames::euler_enu_to_ned(self.euler.0, self.euler.1, self.euler.2)
    }
    fn body_rates(&self) -> (f64, f64, f64) {
        frames::body_rates_flu_to_frd(self.euler_rates.0, self.euler_rates.1, self.euler_rates.2)
    }
}

/// PX4 custom mode (`main << 16 | sub << 24`, PX4 `px4_custom_mode.h`).
pub fn px4_custom_mode(mode: FlightMode) -> u32 {
    let (main, sub): (u32, u32) = match mode {
        FlightMode::Takeoff => (4, 2),
        FlightMode::Hold => (4, 3),
        FlightMode::Mission => (4, 4),
        FlightMode::Rtl => (4, 5),
        FlightMode::Land => (4, 6),
        FlightMode::Offboard => (6, 0),
        FlightMode::Orbit => (3, 1),
    };
    main << 16 | sub << 24
}

/// The flight mode of a PX4 (main, sub) custom mode pair, if supported.
pub fn mode_from_px4(main: u32, sub: u32) -> Option<FlightMode> {
    match (main, sub) {
        (4, 2) => Some(FlightMode::Takeoff),
        (4, 3) => Some(FlightMode::Hold),
        (4, 4) => Some(FlightMode::Mission),
        (4, 5) => Some(FlightMode::Rtl),
        (4, 6) => Some(FlightMode::Land),
        (6, _) => Some(FlightMode::Offboard),
        (3, 1) => Some(FlightMode::Orbit),
        _ => None,
    }
}

/// HEARTBEAT: quadrotor, PX4, base_mode per PX4's recipe (CUSTOM_MODE_ENABLED
/// always, AUTO|GUIDED|STABILIZE in auto modes, SAFETY_ARMED when armed).
pub fn heartbeat(s: &Snapshot) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if s.mode != FlightMode::Offboard {
        base |= MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    } else {
        base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    }
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = match (s.armed, s.failsafe) {
        (true, true) => MavState::MAV_STATE_CRITICAL,
        (true, false) => MavState::MAV_STATE_ACTIVE,
        _ => MavState::MAV_STATE_STANDBY,
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: px4_custom_mode(s.mode),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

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

fn e7(deg: f64) -> i32 {
    (deg * 1e7).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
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
        name: super::encode_char_array(name),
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

/// The PX4 release `coreg serve` answers as: flight stacks and clients
/// gate features on it (QGC needs at least 1.4.1; MAVSDK reads it for
/// `Info.get_version`). Encoded as PX4 does: `major << 24 | minor << 16 |
/// patch << 8 | type`, type 255 = FIRMWARE_VERSION_TYPE_OFFICIAL.
pub const PX4_VERSION: (u32, u32, u32) = (1, 15, 0);

/// `pid.codes`' vendor id for open-source projects, and a product id of its
/// test range: AUTOPILOT_VERSION must not report zero (QGC shows "unknown
/// board").
pub const VENDOR_ID: u16 = 0x1209;
/// See [`VENDOR_ID`].
pub const PRODUCT_ID: u16 = 0x0001;

/// The encoded [`PX4_VERSION`].
pub fn px4_version_word() -> u32 {
    let (major, minor, patch) = PX4_VERSION;
    major << 24 | minor << 16 | patch << 8 | 255
}

/// AUTOPILOT_VERSION with the capabilities implemented: MISSION_FLOAT,
/// PARAM_FLOAT, PARAM_ENCODE_BYTEWISE (INT32 parameters travel as the
/// int's bytes, as PX4 sends them), MISSION_INT, COMMAND_INT,
/// SET_POSITION_TARGET_LOCAL_NED, MAVLINK2 and the fence and rally mission
/// types (no MAVLink FTP service: it is refused, so it is not claimed). `flight_custom_version` names
/// coreg (PX4 puts its git hash there); `uid` and `uid2` are derived from
/// the system id.
#[allow(deprecated)]
pub fn autopilot_version(sysid: u8) -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY;
    let uid = 0xC0_4E_60_00 + sysid as u64;
    let mut uid2 = [0u8; 18];
    uid2[..8].copy_from_slice(&uid.to_be_bytes());
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: caps,
        uid,
        flight_sw_version: px4_version_word(),
        middleware_sw_version: px4_version_word(),
        vendor_id: VENDOR_ID,
        product_id: PRODUCT_ID,
        flight_custom_version: *b"coreg\0\0\0",
        middleware_custom_version: *b"coreg\0\0\0",
        uid2,
        ..Default::default()
    })
}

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

/// The messages of one stream.
pub fn messages(stream: Stream, s: &Snapshot, mission_current: &MavMessage) -> Vec<MavMessage> {
    match stream {
        Stream::Heartbeat => vec![heartbeat(s)],
        Stream::SysStatus => vec![sys_status(s)],
        Stream::ExtendedSysState => vec![extended_sys_state(s)],
        Stream::Attitude => vec![attitude(s)],
        Stream::AttitudeQuaternion => vec![attitude_quaternion(s)],
        Stream::LocalPositionNed => vec![local_position_ned(s)],
        Stream::GlobalPositionInt => vec![global_position_int(s)],
        Stream::GpsRawInt => vec![gps_raw_int(s)],
        Stream::Altitude => vec![altitude(s)],
        Stream::VfrHud => vec![vfr_hud(s)],
        Stream::HomePosition => vec![home_position(s)],
        Stream::BatteryStatus => vec![battery_status(s)],
        Stream::MissionCurrent => vec![mission_current.clone()],
        Stream::CoRegulation => coregulation(s),
        Stream::ServoOutputRaw => vec![servo_output_raw(s)],
        Stream::Odometry => vec![odometry(s)],
        Stream::HighresImu => vec![highres_imu(s)],
        Stream::SystemTime => vec![system_time(s)],
    }
}

/// The stream schedule of one link: per stream an interval in sim seconds
/// (None = off), the sim time it is next due and when it last left (wall).
#[derive(Clone, Debug)]
pub struct Schedule {
    entries: Vec<Entry>,
}

#[derive(Clone, Debug)]
struct Entry {
    stream: Stream,
    interval: Option<f64>,
    /// Set by SET_MESSAGE_INTERVAL: the wall cap is the asked rate itself.
    requested: bool,
    next_sim: f64,
    last_wall: f64,
}

impl Schedule {
    /// PX4's default rates for `mode`.
    pub fn new(mode: LinkMode) -> Self {
        Schedule {
            entries: RATES
                .iter()
                .map(|r| {
                    let hz = default_rate(r.0, mode);
                    Entry {
                        stream: r.0,
                        interval: (hz > 0.0).then(|| 1.0 / hz),
                        requested: false,
                        next_sim: 0.0,
                        last_wall: f64::NEG_INFINITY,
                    }
                })
                .collect(),
        }
    }

    /// SET_MESSAGE_INTERVAL: `interval_us` 0 = default rate, -1 = off, else
    /// the interval. Returns false for a message this vehicle does not stream.
    pub fn set_interval(&mut self, msg_id: u32, interval_us: f32, mode: LinkMode) -> bool {
        let Some(stream) = stream_of(msg_id) else {
            return false;
        };
        if !interval_us.is_finite() {
            return false;
        }
        let Some(e) = self.entries.iter_mut().find(|e| e.stream == stream) else {
            return false;
        };
        e.requested = interval_us > 0.0;
        e.interval = if interval_us == 0.0 {
            let hz = default_rate(stream, mode);
            (hz > 0.0).then(|| 1.0 / hz)
        } else if interval_us < 0.0 {
            // HEARTBEAT cannot be switched off: clients depend on it.
            (stream == Stream::Heartbeat).then_some(1.0)
        } else {
            Some((interval_us as f64 * 1e-6).max(MIN_INTERVAL_S))
        };
        e.next_sim = 0.0;
        true
    }

    /// Current interval of a message, µs (-1 off, 0 not streamed), as
    /// MESSAGE_INTERVAL reports it.
    pub fn interval_us(&self, msg_id: u32) -> i32 {
        match stream_of(msg_id).and_then(|s| self.entries.iter().find(|e| e.stream == s)) {
            Some(Entry {
                interval: Some(i), ..
            }) => (i * 1e6) as i32,
            Some(_) => -1,
            None => 0,
        }
    }

    /// The streams due at sim time `t_sim` and wall time `t_wall` (seconds):
    /// due in sim time and not faster than [`MAX_WALL_RATE_HZ`] in wall time;
    /// HEARTBEAT also whenever a wall second has passed.
    pub fn due(&mut self, t_sim: f64, t_wall: f64) -> Vec<Stream> {
        let mut out = Vec::new();
        for e in &mut self.entries {
            let Some(interval) = e.interval else {
                continue;
            };
            // 10 % slack so a stream at exactly the cap does not slip a tick.
            let cap_hz = if e.requested {
                1.0 / interval
            } else {
                MAX_WALL_RATE_HZ
            };
            let wall_ok = t_wall - e.last_wall >= 0.9 / cap_hz;
            let sim_due = t_sim >= e.next_sim;
            let heartbeat_overdue = e.stream == Stream::Heartbeat && t_wall - e.last_wall >= 1.0;
            if (sim_due && wall_ok) || heartbeat_overdue {
                out.push(e.stream);
                e.last_wall = t_wall;
                // Keep the cadence, but never schedule into the past (after a
                // pause or when capped by the wall rate).
                e.next_sim = if sim_due {
                    (e.next_sim + interval).max(t_sim)
                } else {
                    t_sim + interval
                };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_modes_match_px4_table() {
        assert_eq!(px4_custom_mode(FlightMode::Hold), 50593792);
        assert_eq!(px4_custom_mode(FlightMode::Mission), 67371008);
        assert_eq!(px4_custom_mode(FlightMode::Rtl), 84148224);
        assert_eq!(px4_custom_mode(FlightMode::Land), 100925440);
        assert_eq!(px4_custom_mode(FlightMode::Takeoff), 33816576);
        assert_eq!(px4_custom_mode(FlightMode::Offboard), 393216);
        for m in [
            FlightMode::Hold,
            FlightMode::Mission,
            FlightMode::Rtl,
            FlightMode::Land,
            FlightMode::Takeoff,
            FlightMode::Offboard,
            FlightMode::Orbit,
        ] {
            let c = px4_custom_mode(m);
            assert_eq!(mode_from_px4((c >> 16) & 0xff, c >> 24), Some(m));
        }
    }

    #[test]
    fn schedule_rates_and_intervals() {
        let mut s = Schedule::new(LinkMode::Onboard);
        // 10 s of sim time at 1 kHz ticks, wall time 10x faster than sim
        // would be needed to see the wall cap; here wall = sim.
        let mut counts = std::collections::HashMap::new();
        for i in 0..10_000 {
            let t = i as f64 * 1e-3;
            for st in s.due(t, t) {
                *counts.entry(format!("{st:?}")).or_insert(0) += 1;
            }
        }
        assert_eq!(counts["Heartbeat"], 10);
        assert_eq!(counts["SysStatus"], 50);
        // 50 Hz GLOBAL_POSITION_INT is exactly at the wall cap.
        assert!((495..=500).contains(&counts["GlobalPositionInt"]));
        assert!(s.set_interval(33, 1e6, LinkMode::Onboard));
        assert_eq!(s.interval_us(33), 1_000_000);
        assert!(s.set_interval(33, -1.0, LinkMode::Onboard));
        assert_eq!(s.interval_us(33), -1);
        assert!(!s.set_interval(9999, 1e6, LinkMode::Onboard));
        // Heartbeat cannot be stopped.
        assert!(s.set_interval(0, -1.0, LinkMode::Onboard));
        assert_eq!(s.interval_us(0), 1_000_000);
    }

    #[test]
    fn heartbeat_leaves_every_wall_second_even_when_sim_stalls() {
        let mut s = Schedule::new(LinkMode::Normal);
        let mut n = 0;
        for i in 0..300 {
            let wall = i as f64 * 0.01;
            n += s
                .due(0.0, wall)
                .iter()
                .filter(|x| **x == Stream::Heartbeat)
                .count();
        }
        assert!((3..=4).contains(&n), "{n}");
    }

    #[test]
    fn battery_drains_with_power() {
        let mut b = Battery::full_3s_2200();
        assert!((b.voltage() - 12.6).abs() < 1e-12);
        // 100 W for one hour from ~12 V draws about 8 Ah: empty.
        for _ in 0..3600 {
            b.drain(100.0, 1.0);
        }
        assert_eq!(b.remaining(), 0.0);
        assert!((b.voltage() - 10.5).abs() < 1e-12);
        b.drain(f64::NAN, 1.0);
    }
}
