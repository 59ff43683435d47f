//! Telemetry streams: one small function per message, built from a
//! [`Snapshot`] of the vehicle (local ENU, converted to NED / WGS84 here via
//! [`super::frames`]), and ONE rate table ([`RATES`]) with PX4 SITL's rates
//! per link mode (PX4 `mavlink_main.cpp configure_streams`: normal mode for
//! the GCS link, with the 50 Hz attitude / position / position-target /
//! attitude-target / servo-output boosts of PX4 SITL's
//! `ROMFS/px4fmu_common/init.d-posix/px4-rc.mavlink`; onboard mode for the
//! API link).
//!
//! Rates are in sim time (the daemon's `--speed` scales them). The default
//! rates are capped at [`MAX_WALL_RATE_HZ`] of wall time so that a fast run
//! does not flood Python clients; a rate a client asked for with
//! SET_MESSAGE_INTERVAL is given as asked (up to one message per service
//! pass of the flight loop). HEARTBEAT leaves at least once per wall second
//! whatever the speed (MAVSDK drops a system after 3 s of silence).
//!
//! The data flow: [`Snapshot`] (what the flight state is) -> the message
//! builders ([`state`], [`sensors`], [`targets`], [`modes`], [`version`]) -> [`messages`]
//! per [`Stream`] -> [`Schedule`] (which streams are due, per link).

mod available_modes;
mod modes;
mod schedule;
mod sensors;
mod snapshot;
mod state;
mod targets;
mod version;

pub use available_modes::*;
pub use modes::*;
pub use schedule::Schedule;
pub use sensors::*;
pub use snapshot::{Battery, Setpoint, Snapshot};
pub use state::*;
pub use targets::*;
pub use version::*;

use super::dialect::*;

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
    /// The trajectory setpoint, local NED.
    PositionTargetLocalNed,
    /// The target, WGS84.
    PositionTargetGlobalInt,
    AttitudeTarget,
    /// CURRENT_MODE (the standard modes protocol).
    CurrentMode,
    NavControllerOutput,
}

/// The rate table: stream, message id, default rate in normal mode and in
/// onboard mode, Hz (0 = off by default).
pub const RATES: [(Stream, u32, f64, f64); 23] = [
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
    // PX4 normal mode 1 Hz, boosted to 50 Hz on the GCS link by PX4 SITL's
    // px4-rc.mavlink (`SERVO_OUTPUT_RAW_0`); onboard mode 10 Hz.
    (Stream::ServoOutputRaw, 36, 50.0, 10.0),
    (Stream::Odometry, 331, 0.0, 30.0),
    (Stream::HighresImu, 105, 0.0, 50.0),
    (Stream::SystemTime, 2, 1.0, 1.0),
    // PX4 normal mode: 1.5 Hz and 2 Hz, boosted to 50 Hz on the GCS link by
    // PX4 SITL's px4-rc.mavlink; onboard mode 10 Hz.
    (Stream::PositionTargetLocalNed, 85, 50.0, 10.0),
    (Stream::AttitudeTarget, 83, 50.0, 10.0),
    (Stream::PositionTargetGlobalInt, 87, 1.0, 10.0),
    (Stream::NavControllerOutput, 62, 1.0, 10.0),
    // PX4 configure_streams_to_default: CURRENT_MODE at 0.5 Hz on both.
    (Stream::CurrentMode, 436, 0.5, 0.5),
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

fn e7(deg: f64) -> i32 {
    (deg * 1e7).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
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
        Stream::PositionTargetLocalNed => vec![position_target_local_ned(s)],
        Stream::PositionTargetGlobalInt => position_target_global_int(s).into_iter().collect(),
        Stream::AttitudeTarget => vec![attitude_target(s)],
        Stream::NavControllerOutput => nav_controller_output(s).into_iter().collect(),
        Stream::CurrentMode => vec![current_mode(s)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gcs_link_has_px4_sitl_boosts() {
        // PX4 SITL's px4-rc.mavlink, GCS link (`mavlink stream -r 50 -s ...
        // -u $udp_gcs_port_local`): these seven streams at 50 Hz. RC_CHANNELS
        // (20 Hz) and OPTICAL_FLOW_RAD (10 Hz) are boosted there too, but a
        // vehicle without RC or flow sensor sends neither.
        let boosted = [
            ("POSITION_TARGET_LOCAL_NED", 85),
            ("LOCAL_POSITION_NED", 32),
            ("GLOBAL_POSITION_INT", 33),
            ("ATTITUDE", 30),
            ("ATTITUDE_QUATERNION", 31),
            ("ATTITUDE_TARGET", 83),
            ("SERVO_OUTPUT_RAW", 36),
        ];
        for (name, id) in boosted {
            let stream = stream_of(id).unwrap_or_else(|| panic!("{name} not streamed"));
            assert_eq!(default_rate(stream, LinkMode::Normal), 50.0, "{name}");
        }
        // The API link keeps PX4's onboard-mode rate (mavlink_main.cpp,
        // MAVLINK_MODE_ONBOARD: SERVO_OUTPUT_RAW_0 at 10 Hz).
        assert_eq!(
            default_rate(Stream::ServoOutputRaw, LinkMode::Onboard),
            10.0
        );
    }
}
