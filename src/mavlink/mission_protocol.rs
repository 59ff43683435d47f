//! The vehicle side of the MAVLink mission protocol as a pure, per-link state
//! machine (research note `mavlink-vehicle.md` section 2; devguide
//! `services/mission.md`; PX4 `mavlink_mission.cpp` where the spec is silent).
//!
//! - [`MissionStore`] holds the vehicle's active mission (shared by all links):
//!   the items, their opaque id, the current item and the mission state the
//!   autopilot reports.
//! - [`MissionLink`] is the transfer state of one link (GCS or API): upload
//!   (`Idle -> Receiving -> Idle`), download (`Idle -> Sending -> Idle`),
//!   clear, set-current. Inputs are `(now_s, sender, message)` and
//!   [`MissionLink::poll`] for retries and timeouts; outputs are the messages
//!   to send and [`MissionEvent`]s for the autopilot.
//!
//! An upload is written to a scratch list and replaces the active mission only
//! when its last item arrived and every item was valid; any error is answered
//! with the specific `MAV_MISSION_RESULT` and leaves the active mission as it
//! was.
//!
//! Both encodings are spoken. Uploads start PX4-style with MISSION_REQUEST
//! (classic pymavlink loops wait only for that) unless the peer has already
//! shown it speaks the INT messages; MAVSDK answers a float request with
//! MISSION_ACK UNSUPPORTED, which switches the transfer to MISSION_REQUEST_INT
//! for the same seq and is never fatal. Downloads answer in the encoding that
//! was asked for.
//!
//! Limitation the caller must know: rust-mavlink rejects a MISSION_ITEM(_INT)
//! whose `command` or `frame` is not in its enums at decode time, so such an
//! item never reaches [`MissionLink::handle`]; the daemon can report it with
//! [`MissionLink::on_undecodable_item`] to get the right UNSUPPORTED answer.

// The float MISSION_ITEM / MISSION_REQUEST, MISSION_SET_CURRENT and the
// *_INT frames are deprecated in common.xml but are exactly what pymavlink
// scripts and MAVSDK send: speaking them is the point of this module.
#![allow(deprecated)]

use std::sync::Arc;

use super::dialect::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType, MavResult, MissionState,
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_CURRENT_DATA, MISSION_ITEM_DATA,
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};
use super::{Dest, MavId, Outgoing, COMP_ID_MISSIONPLANNER};

/// Re-send the outstanding MISSION_REQUEST(_INT) after this long without an
/// answer (PX4 `MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT`, devguide 250 ms).
pub const RETRY_INTERVAL_S: f64 = 0.25;
/// Abort a transfer after this long without any mission message from the
/// partner (PX4 `MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT`).
pub const TRANSFER_TIMEOUT_S: f64 = 5.0;
/// Default capacity of the mission list (PX4 keeps 2000 items); a
/// MISSION_COUNT above the capacity is answered NO_SPACE.
pub const DEFAULT_CAPACITY: usize = 2000;
/// Tolerance on the timer comparisons, s, so that a caller polling at a
/// period that divides 250 ms (with float round-off in its clock) keeps the
/// 250 ms cadence instead of slipping one poll period.
const TIMER_EPS_S: f64 = 1e-6;

/// Lower bound of the control-rate reference of `MAV_CMD_USER_1`, Hz
/// (DESIGN.md section 3: x_c,min = 1 Hz).
pub const RATE_REF_MIN_HZ: f32 = 1.0;
/// Upper bound of the control-rate reference of `MAV_CMD_USER_1`, Hz
/// (x_c,max = 1000 Hz, the thesis' fastest control task).
pub const RATE_REF_MAX_HZ: f32 = 1000.0;

/// MAV_CMD numbers of the mission items the vehicle flies.
pub mod cmd {
    /// Fly to a position; p1 hold time s, p2 acceptance radius m, p4 yaw deg.
    pub const NAV_WAYPOINT: u16 = 16;
    /// Return to the launch position and land.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// Land at the position (lat/lon), p4 yaw deg.
    pub const NAV_LAND: u16 = 21;
    /// Take off to the item's altitude (MAVSDK sends all params NaN).
    pub const NAV_TAKEOFF: u16 = 22;
    /// Wait; p1 delay in seconds (MAVSDK: delay, -1, -1, -1).
    pub const NAV_DELAY: u16 = 93;
    /// p1 speed type, p2 speed m/s (-1 no change, -2 default), p3 throttle.
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// p1 mission seq to continue at (-1 = keep), p2 reset (0/1).
    pub const DO_SET_MISSION_CURRENT: u16 = 224;
    /// The project's control-rate command (DESIGN.md section 4): p1 rate
    /// reference in Hz within [1, 1000] (NaN keeps the current one), p2 mode,
    /// 0 co-regulated (thesis 4.1.1) or 1 fixed-rate DLQR at p1.
    pub const USER_1_CONTROL_RATE: u16 = 31010;
}

/// MAV_FRAME numbers the vehicle accepts in mission items.
pub mod frame {
    /// WGS84, altitude above mean sea level.
    pub const GLOBAL: u8 = 0;
    /// Local north-east-down from the local origin, metres.
    pub const LOCAL_NED: u8 = 1;
    /// No coordinates (DO items); x/y/z are params 5-7.
    pub const MISSION: u8 = 2;
    /// WGS84, altitude relative to home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// Local east-north-up from the local origin, metres.
    pub const LOCAL_ENU: u8 = 4;
    /// Deprecated synonym of GLOBAL for the INT messages.
    pub const GLOBAL_INT: u8 = 5;
    /// Deprecated synonym of GLOBAL_RELATIVE_ALT (what MAVSDK sends).
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
}

/// The x/y fields of an item exactly as they arrived, so that a download in
/// the same encoding is bit-exact.
#[derive(Clone, Copy, Debug)]
pub enum Coords {
    /// From MISSION_ITEM_INT: global frames lat/lon in degrees * 1e7, local
    /// frames metres * 1e4, frame MISSION the raw param5/param6.
    Int {
        /// param5 / x.
        x: i32,
        /// param6 / y.
        y: i32,
    },
    /// From MISSION_ITEM: global frames degrees, local frames metres.
    Float {
        /// param5 / x.
        x: f32,
        /// param6 / y.
        y: f32,
    },
}

/// A mission item in a protocol-neutral form: every field as uploaded, so it
/// can be downloaded again in either encoding. Equality is bit equality of
/// the floats (NaN equals NaN), which is what "bit-exact round trip" means.
#[derive(Clone, Copy, Debug)]
pub struct MissionItem {
    /// Position in the mission, 0-based.
    pub seq: u16,
    /// MAV_FRAME as uploaded (see [`frame`]).
    pub frame: u8,
    /// MAV_CMD (see [`cmd`]).
    pub command: u16,
    /// The `current` flag as uploaded (1 = start here).
    pub current: u8,
    /// The `autocontinue` flag as uploaded.
    pub autocontinue: u8,
    /// param1..param4 (NaN = "keep current / default", as MAVSDK sends).
    pub params: [f32; 4],
    /// param5/param6 in the encoding they arrived in.
    pub xy: Coords,
    /// param7 / z: altitude in metres (frame-dependent reference).
    pub z: f32,
    /// MAV_MISSION_TYPE (0 = mission; fence and rally are not stored).
    pub mission_type: u8,
}

impl PartialEq for MissionItem {
    fn eq(&self, o: &Self) -> bool {
        let p =
            |a: &[f32; 4], b: &[f32; 4]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let xy = match (self.xy, o.xy) {
            (Coords::Int { x: a, y: b }, Coords::Int { x: c, y: d }) => a == c && b == d,
            (Coords::Float { x: a, y: b }, Coords::Float { x: c, y: d }) => {
                a.to_bits() == c.to_bits() && b.to_bits() == d.to_bits()
            }
            _ => false,
        };
        self.seq == o.seq
            && self.frame == o.frame
            && self.command == o.command
            && self.current == o.current
            && self.autocontinue == o.autocontinue
            && p(&self.params, &o.params)
            && xy
            && self.z.to_bits() == o.z.to_bits()
            && self.mission_type == o.mission_type
    }
}

impl Eq for MissionItem {}

/// Where a position item points, decoded from its frame and encoding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemPosition {
    /// WGS84 latitude/longitude in degrees; `alt_m` above mean sea level
    /// (`relative_to_home == false`) or above home.
    Global {
        /// Latitude, degrees north.
        lat_deg: f64,
        /// Longitude, degrees east.
        lon_deg: f64,
        /// Altitude, metres.
        alt_m: f64,
        /// Altitude relative to home (frames 3 and 6) rather than AMSL.
        relative_to_home: bool,
    },
    /// Local north-east-down coordinates from the local origin, metres.
    LocalNed {
        /// North, m.
        north_m: f64,
        /// East, m.
        east_m: f64,
        /// Down, m.
        down_m: f64,
    },
    /// Local east-north-up coordinates from the local origin, metres (the
    /// core's world frame, DESIGN.md section 3).
    LocalEnu {
        /// East, m.
        east_m: f64,
        /// North, m.
        north_m: f64,
        /// Up, m.
        up_m: f64,
    },
}

fn is_global(frame: u8) -> bool {
    matches!(
        frame,
        frame::GLOBAL
            | frame::GLOBAL_RELATIVE_ALT
            | frame::GLOBAL_INT
            | frame::GLOBAL_RELATIVE_ALT_INT
    )
}

fn is_local(frame: u8) -> bool {
    matches!(frame, frame::LOCAL_NED | frame::LOCAL_ENU)
}

/// The scale of the INT encoding of x/y: 1e7 for degrees, 1e4 for local
/// metres, 1 for frame MISSION (MISSION_ITEM_INT field docs).
fn int_scale(frame: u8) -> f64 {
    if is_global(frame) {
        1e7
    } else if is_local(frame) {
        1e4
    } else {
        1.0
    }
}

/// Round a float to the i32 INT encoding, saturating (never panics; values are
/// range-checked at upload so saturation only matters for hostile input).
fn to_i32_saturating(v: f64) -> i32 {
    if v.is_nan() {
        0
    } else {
        v.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
    }
}

impl MissionItem {
    /// Build from a MISSION_ITEM_INT as received.
    pub fn from_int(d: &MISSION_ITEM_INT_DATA) -> Self {
        MissionItem {
            seq: d.seq,
            frame: d.frame as u8,
            command: d.command as u16,
            current: d.current,
            autocontinue: d.autocontinue,
            params: [d.param1, d.param2, d.param3, d.param4],
            xy: Coords::Int { x: d.x, y: d.y },
            z: d.z,
            mission_type: d.mission_type as u8,
        }
    }

    /// Build from a (float) MISSION_ITEM as received.
    pub fn from_float(d: &MISSION_ITEM_DATA) -> Self {
        MissionItem {
            seq: d.seq,
            frame: d.frame as u8,
            command: d.command as u16,
            current: d.current,
            autocontinue: d.autocontinue,
            params: [d.param1, d.param2, d.param3, d.param4],
            xy: Coords::Float { x: d.x, y: d.y },
            z: d.z,
            mission_type: d.mission_type as u8,
        }
    }

    /// x/y as real numbers: degrees for global frames, metres for local ones,
    /// the raw value for frame MISSION.
    pub fn xy_f64(&self) -> (f64, f64) {
        match self.xy {
            Coords::Int { x, y } => {
                let s = int_scale(self.frame);
                (x as f64 / s, y as f64 / s)
            }
            Coords::Float { x, y } => (x as f64, y as f64),
        }
    }

    /// The position of a position item (frames GLOBAL*, LOCAL_NED, LOCAL_ENU);
    /// `None` for frame MISSION.
    pub fn position(&self) -> Option<ItemPosition> {
        let (x, y) = self.xy_f64();
        let z = self.z as f64;
        match self.frame {
            f if is_global(f) => Some(ItemPosition::Global {
                lat_deg: x,
                lon_deg: y,
                alt_m: z,
                relative_to_home: matches!(
                    f,
                    frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT
                ),
            }),
            frame::LOCAL_NED => Some(ItemPosition::LocalNed {
                north_m: x,
                east_m: y,
                down_m: z,
            }),
            frame::LOCAL_ENU => Some(ItemPosition::LocalEnu {
                east_m: x,
                north_m: y,
                up_m: z,
            }),
            _ => None,
        }
    }

    /// The frame to announce in a MISSION_ITEM_INT: float-era global frames
    /// are normalised 0 -> 5 and 3 -> 6, because MAVSDK rejects waypoints whose
    /// frame is not GLOBAL_RELATIVE_ALT_INT (research note 2.3).
    fn int_frame(&self) -> u8 {
        match self.frame {
            frame::GLOBAL => frame::GLOBAL_INT,
            frame::GLOBAL_RELATIVE_ALT => frame::GLOBAL_RELATIVE_ALT_INT,
            f => f,
        }
    }

    /// The frame to announce in a float MISSION_ITEM (INT frames are only
    /// meaningful with the INT encoding): 5 -> 0, 6 -> 3.
    fn float_frame(&self) -> u8 {
        match self.frame {
            frame::GLOBAL_INT => frame::GLOBAL,
            frame::GLOBAL_RELATIVE_ALT_INT => frame::GLOBAL_RELATIVE_ALT,
            f => f,
        }
    }

    /// Encode as MISSION_ITEM_INT for `target`; `current` is the vehicle's
    /// current seq (the flag is set on that item only). Bit-exact for items
    /// uploaded as INT in frames 1, 2, 4, 5, 6.
    pub fn to_int_msg(&self, target: MavId, current: u16) -> MISSION_ITEM_INT_DATA {
        let (x, y) = match self.xy {
            Coords::Int { x, y } => (x, y),
            Coords::Float { x, y } => {
                let s = int_scale(self.frame);
                (
                    to_i32_saturating(x as f64 * s),
                    to_i32_saturating(y as f64 * s),
                )
            }
        };
        MISSION_ITEM_INT_DATA {
            param1: self.params[0],
            param2: self.params[1],
            param3: self.params[2],
            param4: self.params[3],
            x,
            y,
            z: self.z,
            seq: self.seq,
            command: mav_cmd(self.command),
            target_system: target.system,
            target_component: target.component,
            frame: mav_frame(self.int_frame()),
            current: u8::from(self.seq == current),
            autocontinue: self.autocontinue,
            mission_type: mav_mission_type(self.mission_type),
        }
    }

    /// Encode as (float) MISSION_ITEM for `target`. Bit-exact for items
    /// uploaded as floats in frames 0..=4.
    pub fn to_float_msg(&self, target: MavId, current: u16) -> MISSION_ITEM_DATA {
        let (x, y) = match self.xy {
            Coords::Float { x, y } => (x, y),
            Coords::Int { .. } => {
                let (x, y) = self.xy_f64();
                (x as f32, y as f32)
            }
        };
        MISSION_ITEM_DATA {
            param1: self.params[0],
            param2: self.params[1],
            param3: self.params[2],
            param4: self.params[3],
            x,
            y,
            z: self.z,
            seq: self.seq,
            command: mav_cmd(self.command),
            target_system: target.system,
            target_component: target.component,
            frame: mav_frame(self.float_frame()),
            current: u8::from(self.seq == current),
            autocontinue: self.autocontinue,
            mission_type: mav_mission_type(self.mission_type),
        }
    }

    fn crc_update(&self, crc: &mut Crc32) {
        crc.update(&self.seq.to_le_bytes());
        crc.update(&[
            self.frame,
            self.current,
            self.autocontinue,
            self.mission_type,
        ]);
        crc.update(&self.command.to_le_bytes());
        for p in &self.params {
            crc.update(&p.to_bits().to_le_bytes());
        }
        match self.xy {
            Coords::Int { x, y } => {
                crc.update(&[0]);
                crc.update(&x.to_le_bytes());
                crc.update(&y.to_le_bytes());
            }
            Coords::Float { x, y } => {
                crc.update(&[1]);
                crc.update(&x.to_bits().to_le_bytes());
                crc.update(&y.to_bits().to_le_bytes());
            }
        }
        crc.update(&self.z.to_bits().to_le_bytes());
    }
}

/// MAV_CMD for a stored command. Only validated commands are stored, so the
/// fallback is never reached in practice; it keeps the encoder total.
fn mav_cmd(c: u16) -> MavCmd {
    match c {
        cmd::NAV_WAYPOINT => MavCmd::MAV_CMD_NAV_WAYPOINT,
        cmd::NAV_RETURN_TO_LAUNCH => MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        cmd::NAV_LAND => MavCmd::MAV_CMD_NAV_LAND,
        cmd::NAV_TAKEOFF => MavCmd::MAV_CMD_NAV_TAKEOFF,
        cmd::NAV_DELAY => MavCmd::MAV_CMD_NAV_DELAY,
        cmd::DO_CHANGE_SPEED => MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        cmd::DO_SET_MISSION_CURRENT => MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        cmd::USER_1_CONTROL_RATE => MavCmd::MAV_CMD_USER_1,
        _ => MavCmd::MAV_CMD_NAV_WAYPOINT,
    }
}

/// MAV_FRAME for a stored frame (validated items only use 0..=6).
fn mav_frame(f: u8) -> MavFrame {
    match f {
        frame::GLOBAL => MavFrame::MAV_FRAME_GLOBAL,
        frame::LOCAL_NED => MavFrame::MAV_FRAME_LOCAL_NED,
        frame::MISSION => MavFrame::MAV_FRAME_MISSION,
        frame::GLOBAL_RELATIVE_ALT => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        frame::LOCAL_ENU => MavFrame::MAV_FRAME_LOCAL_ENU,
        frame::GLOBAL_INT => MavFrame::MAV_FRAME_GLOBAL_INT,
        _ => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
}

fn mav_mission_type(t: u8) -> MavMissionType {
    match t {
        1 => MavMissionType::MAV_MISSION_TYPE_FENCE,
        2 => MavMissionType::MAV_MISSION_TYPE_RALLY,
        255 => MavMissionType::MAV_MISSION_TYPE_ALL,
        _ => MavMissionType::MAV_MISSION_TYPE_MISSION,
    }
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), bitwise: small and
/// fast enough for a 2000-item mission. Used for the opaque mission id.
#[derive(Clone, Copy, Debug)]
pub struct Crc32(u32);

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc32 {
    /// Start a checksum.
    pub fn new() -> Self {
        Crc32(0xFFFF_FFFF)
    }

    /// Feed bytes.
    pub fn update(&mut self, bytes: &[u8]) {
        let mut c = self.0;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                let mask = (c & 1).wrapping_neg();
                c = (c >> 1) ^ (0xEDB8_8320 & mask);
            }
        }
        self.0 = c;
    }

    /// The checksum of everything fed so far.
    pub fn finish(&self) -> u32 {
        !self.0
    }
}

/// The opaque id of a mission (MISSION_ACK / MISSION_COUNT / MISSION_CURRENT
/// `mission_id`): CRC-32 of the items, never 0 for a non-empty mission
/// because 0 means "unknown" on the wire; 0 for the empty mission.
pub fn mission_opaque_id(items: &[MissionItem]) -> u32 {
    if items.is_empty() {
        return 0;
    }
    let mut crc = Crc32::new();
    for it in items {
        it.crc_update(&mut crc);
    }
    match crc.finish() {
        0 => 1,
        v => v,
    }
}

fn nan_or(v: f32, ok: impl Fn(f32) -> bool) -> bool {
    v.is_nan() || (v.is_finite() && ok(v))
}

fn is_integer(v: f32) -> bool {
    v.is_finite() && v.fract() == 0.0
}

/// Largest |coordinate| accepted in a local frame, m (1000 km): anything
/// larger is a unit error, not a mission.
const MAX_LOCAL_M: f64 = 1.0e6;
/// Largest |altitude| accepted, m.
const MAX_ALT_M: f32 = 1.0e5;
/// Largest speed accepted in DO_CHANGE_SPEED, m/s.
const MAX_SPEED_M_S: f32 = 100.0;

/// Validate one item of a mission of `count` items; `Err` carries the
/// specific MAV_MISSION_RESULT and a human-readable reason (for STATUSTEXT).
///
/// Rules: supported commands are those in [`cmd`] (others: UNSUPPORTED);
/// position items (WAYPOINT, TAKEOFF, LAND) need a global or local frame,
/// the others accept any of frames 0..=6 and ignore x/y; NaN in a parameter
/// the command uses means "keep current / default"; infinities, negative
/// times or radii, out-of-range latitude/longitude (INVALID_PARAM5_X /
/// INVALID_PARAM6_Y) and non-finite altitudes (INVALID_PARAM7) are refused.
pub fn validate_item(it: &MissionItem, count: u16) -> Result<(), (MavMissionResult, String)> {
    use MavMissionResult as R;
    let c = it.command;
    let bad = |r: R, what: &str| Err((r, format!("item {} (cmd {}): {}", it.seq, c, what)));
    if it.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION as u8 {
        return bad(
            R::MAV_MISSION_UNSUPPORTED,
            "only mission_type MISSION is supported",
        );
    }
    if it.frame > frame::GLOBAL_RELATIVE_ALT_INT {
        return bad(R::MAV_MISSION_UNSUPPORTED_FRAME, "frame not supported");
    }
    let p = it.params;
    let positional = matches!(c, cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF | cmd::NAV_LAND);
    match c {
        cmd::NAV_WAYPOINT => {
            if !nan_or(p[0], |v| v >= 0.0) {
                return bad(R::MAV_MISSION_INVALID_PARAM1, "hold time must be >= 0 s");
            }
            if !nan_or(p[1], |v| v >= 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM2,
                    "acceptance radius must be >= 0 m",
                );
            }
            if !nan_or(p[3], |_| true) {
                return bad(R::MAV_MISSION_INVALID_PARAM4, "yaw must be finite or NaN");
            }
        }
        cmd::NAV_TAKEOFF | cmd::NAV_LAND => {
            if !nan_or(p[3], |_| true) {
                return bad(R::MAV_MISSION_INVALID_PARAM4, "yaw must be finite or NaN");
            }
        }
        cmd::NAV_RETURN_TO_LAUNCH => {}
        cmd::NAV_DELAY => {
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "delay must be a finite number of seconds >= 0 (time-of-day delays are not supported)",
                );
            }
        }
        cmd::DO_CHANGE_SPEED => {
            if !nan_or(p[0], |v| is_integer(v) && (0.0..=3.0).contains(&v)) {
                return bad(R::MAV_MISSION_INVALID_PARAM1, "speed type must be 0..3");
            }
            if !nan_or(p[1], |v| {
                v == -1.0 || v == -2.0 || (0.0..=MAX_SPEED_M_S).contains(&v)
            }) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM2,
                    "speed must be 0..100 m/s, -1 (no change) or -2 (default)",
                );
            }
        }
        cmd::DO_SET_MISSION_CURRENT => {
            if !nan_or(p[0], |v| {
                v == -1.0 || (is_integer(v) && v >= 0.0 && v < count as f32)
            }) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "target seq must be -1 or an item of this mission",
                );
            }
            if !nan_or(p[1], |v| v == 0.0 || v == 1.0) {
                return bad(R::MAV_MISSION_INVALID_PARAM2, "reset must be 0 or 1");
            }
        }
        cmd::USER_1_CONTROL_RATE => match parse_control_rate(p[0], p[1]) {
            Ok(_) => {}
            Err(e @ ControlRateError::RateOutOfRange(_)) => {
                return bad(R::MAV_MISSION_INVALID_PARAM1, &e.to_string())
            }
            Err(e @ ControlRateError::BadMode(_)) => {
                return bad(R::MAV_MISSION_INVALID_PARAM2, &e.to_string())
            }
        },
        _ => return bad(R::MAV_MISSION_UNSUPPORTED, "command not supported"),
    }
    if positional {
        if !(is_global(it.frame) || is_local(it.frame)) {
            return bad(
                R::MAV_MISSION_UNSUPPORTED_FRAME,
                "position items need a global or local frame",
            );
        }
        let (x, y) = it.xy_f64();
        if is_global(it.frame) {
            if !(x.is_finite() && (-90.0..=90.0).contains(&x)) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM5_X,
                    "latitude must lie in [-90, 90] deg",
                );
            }
            if !(y.is_finite() && (-180.0..=180.0).contains(&y)) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM6_Y,
                    "longitude must lie in [-180, 180] deg",
                );
            }
        } else {
            if !(x.is_finite() && x.abs() <= MAX_LOCAL_M) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM5_X,
                    "local x must be finite and within 1000 km",
                );
            }
            if !(y.is_finite() && y.abs() <= MAX_LOCAL_M) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM6_Y,
                    "local y must be finite and within 1000 km",
                );
            }
        }
        // A landing altitude is the ground: NaN ("here") is fine for LAND.
        let z_ok = if c == cmd::NAV_LAND {
            nan_or(it.z, |v| v.abs() <= MAX_ALT_M)
        } else {
            it.z.is_finite() && it.z.abs() <= MAX_ALT_M
        };
        if !z_ok {
            return bad(
                R::MAV_MISSION_INVALID_PARAM7,
                "altitude must be finite and within 100 km",
            );
        }
    }
    Ok(())
}

/// How the control rate is chosen (DESIGN.md section 4; `MAV_CMD_USER_1`
/// param2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlRateMode {
    /// 0: co-regulated, the rate is a state with its own control law
    /// (thesis 4.1.1) and the reference pulls it towards `rate_ref_hz`.
    CoRegulated,
    /// 1: fixed-rate DLQR at the reference rate.
    FixedRate,
}

/// A parsed `MAV_CMD_USER_1` (31010), as a COMMAND_LONG or a mission item;
/// `None` fields were NaN and keep the current setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlRateRequest {
    /// New rate reference x_c,ref in Hz, within [1, 1000].
    pub rate_ref_hz: Option<f32>,
    /// New mode.
    pub mode: Option<ControlRateMode>,
}

/// Why a `MAV_CMD_USER_1` was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ControlRateError {
    /// param1 outside [1, 1000] Hz or infinite.
    #[error("control-rate reference {0} Hz is outside [1, 1000] Hz")]
    RateOutOfRange(f32),
    /// param2 not 0 (co-regulated) or 1 (fixed rate).
    #[error("control-rate mode {0} is neither 0 (co-regulated) nor 1 (fixed rate)")]
    BadMode(f32),
}

/// Parse the parameters of `MAV_CMD_USER_1`: param1 the rate reference in
/// Hz (NaN keeps the current one), param2 the mode (NaN keeps it). Shared by
/// the mission validator and the command protocol so both refuse the same
/// values.
pub fn parse_control_rate(
    param1: f32,
    param2: f32,
) -> Result<ControlRateRequest, ControlRateError> {
    let rate_ref_hz = if param1.is_nan() {
        None
    } else if (RATE_REF_MIN_HZ..=RATE_REF_MAX_HZ).contains(&param1) {
        Some(param1)
    } else {
        return Err(ControlRateError::RateOutOfRange(param1));
    };
    let mode = match param2 {
        v if v.is_nan() => None,
        0.0 => Some(ControlRateMode::CoRegulated),
        1.0 => Some(ControlRateMode::FixedRate),
        v => return Err(ControlRateError::BadMode(v)),
    };
    Ok(ControlRateRequest { rate_ref_hz, mode })
}

/// DO_CHANGE_SPEED's speed (param2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedChange {
    /// NaN or -1: no change.
    Keep,
    /// -2: back to the default (MPC_XY_CRUISE).
    Default,
    /// A speed in m/s.
    Set(f32),
}

/// What a validated item asks the autopilot to do, NaNs already turned into
/// `None` ("keep current / use the default").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemAction {
    /// Fly to `target`, hold there `hold_s` seconds; `acceptance_radius_m`
    /// `None` (NaN or 0, as QGC writes) means "use NAV_ACC_RAD".
    Waypoint {
        /// Where.
        target: ItemPosition,
        /// Hold time, s (NaN -> 0).
        hold_s: f32,
        /// Acceptance radius, m.
        acceptance_radius_m: Option<f32>,
        /// Yaw, degrees (NaN -> keep heading).
        yaw_deg: Option<f32>,
    },
    /// Take off to `target`'s altitude. Latitude/longitude 0/0 is what many
    /// scripts send for "here"; the autopilot decides.
    Takeoff {
        /// Where (altitude is the take-off altitude).
        target: ItemPosition,
        /// Yaw, degrees.
        yaw_deg: Option<f32>,
    },
    /// Land at `target` (altitude NaN: the ground wherever it is).
    Land {
        /// Where.
        target: ItemPosition,
        /// Yaw, degrees.
        yaw_deg: Option<f32>,
    },
    /// Return to launch and land.
    ReturnToLaunch,
    /// Wait this long, s.
    Delay {
        /// Seconds.
        seconds: f32,
    },
    /// Change the speed.
    ChangeSpeed {
        /// 0 airspeed, 1 ground speed, 2 climb, 3 descent (NaN -> None).
        speed_type: Option<u8>,
        /// The speed.
        speed: SpeedChange,
    },
    /// Continue at another item.
    SetCurrent {
        /// The seq (None: -1/NaN, stay).
        seq: Option<u16>,
        /// Reset the mission's progress.
        reset: bool,
    },
    /// Set the control-rate reference and/or mode from here on.
    ControlRate(ControlRateRequest),
}

fn opt(v: f32) -> Option<f32> {
    (!v.is_nan()).then_some(v)
}

impl MissionItem {
    /// The typed action of a valid item (`None` if the item would not pass
    /// [`validate_item`], e.g. an unsupported command).
    pub fn action(&self) -> Option<ItemAction> {
        let p = self.params;
        Some(match self.command {
            cmd::NAV_WAYPOINT => ItemAction::Waypoint {
                target: self.position()?,
                hold_s: opt(p[0]).unwrap_or(0.0),
                acceptance_radius_m: opt(p[1]).filter(|r| *r > 0.0),
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_TAKEOFF => ItemAction::Takeoff {
                target: self.position()?,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_LAND => ItemAction::Land {
                target: self.position()?,
                yaw_deg: opt(p[3]),
            },
            cmd::NAV_RETURN_TO_LAUNCH => ItemAction::ReturnToLaunch,
            cmd::NAV_DELAY => ItemAction::Delay { seconds: p[0] },
            cmd::DO_CHANGE_SPEED => ItemAction::ChangeSpeed {
                speed_type: opt(p[0]).map(|t| t as u8),
                speed: match p[1] {
                    v if v.is_nan() || v == -1.0 => SpeedChange::Keep,
                    -2.0 => SpeedChange::Default,
                    v => SpeedChange::Set(v),
                },
            },
            cmd::DO_SET_MISSION_CURRENT => ItemAction::SetCurrent {
                seq: opt(p[0]).filter(|s| *s >= 0.0).map(|s| s as u16),
                reset: p[1] == 1.0,
            },
            cmd::USER_1_CONTROL_RATE => {
                ItemAction::ControlRate(parse_control_rate(p[0], p[1]).ok()?)
            }
            _ => return None,
        })
    }
}

/// The vehicle's active mission and its progress, shared by every link.
#[derive(Clone, Debug)]
pub struct MissionStore {
    items: Arc<Vec<MissionItem>>,
    opaque_id: u32,
    current: u16,
    state: MissionState,
    mission_mode: u8,
    capacity: usize,
}

impl Default for MissionStore {
    fn default() -> Self {
        Self::new(DEFAULT_CAPACITY)
    }
}

impl MissionStore {
    /// An empty store holding at most `capacity` items (clamped to the
    /// protocol's u16 count).
    pub fn new(capacity: usize) -> Self {
        MissionStore {
            items: Arc::new(Vec::new()),
            opaque_id: 0,
            current: 0,
            state: MissionState::MISSION_STATE_NO_MISSION,
            mission_mode: 0,
            capacity: capacity.min(u16::MAX as usize),
        }
    }

    /// The active mission (cheap to clone: shared).
    pub fn items(&self) -> &Arc<Vec<MissionItem>> {
        &self.items
    }

    /// Number of items in the active mission.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when there is no mission.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Largest mission accepted.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The opaque id of the active mission (0 when empty).
    pub fn opaque_id(&self) -> u32 {
        self.opaque_id
    }

    /// The seq the vehicle is executing / flying to.
    pub fn current_seq(&self) -> u16 {
        self.current
    }

    /// The mission state last reported by the autopilot.
    pub fn state(&self) -> MissionState {
        self.state
    }

    /// Set the current seq (autopilot progress, MISSION_SET_CURRENT); an
    /// out-of-range seq is refused with a reason and changes nothing.
    pub fn set_current_seq(&mut self, seq: u16) -> Result<(), String> {
        if (seq as usize) < self.items.len() {
            self.current = seq;
            Ok(())
        } else {
            Err(format!(
                "mission item {} does not exist (the mission has {} items)",
                seq,
                self.items.len()
            ))
        }
    }

    /// Record the autopilot's mission state and mode for MISSION_CURRENT
    /// (`mission_mode`: 0 unknown, 1 in MISSION mode, 2 suspended).
    pub fn set_progress(&mut self, state: MissionState, mission_mode: u8) {
        self.state = state;
        self.mission_mode = mission_mode;
    }

    /// Replace the active mission (a completed, validated upload); the
    /// current item becomes the first one flagged `current`, else 0, and the
    /// state NOT_STARTED (so no client sees the new mission as finished).
    pub fn replace(&mut self, items: Vec<MissionItem>) {
        self.opaque_id = mission_opaque_id(&items);
        self.current = items
            .iter()
            .position(|i| i.current != 0)
            .unwrap_or(0)
            .min(u16::MAX as usize) as u16;
        self.state = if items.is_empty() {
            MissionState::MISSION_STATE_NO_MISSION
        } else {
            MissionState::MISSION_STATE_NOT_STARTED
        };
        self.items = Arc::new(items);
    }

    /// Remove the mission.
    pub fn clear(&mut self) {
        self.replace(Vec::new());
    }

    /// MISSION_CURRENT as streamed at 1 Hz and sent on every change:
    /// `total` is UINT16_MAX without a mission (research note 2.6).
    pub fn mission_current(&self) -> MavMessage {
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: self.current,
            total: if self.items.is_empty() {
                u16::MAX
            } else {
                self.items.len() as u16
            },
            mission_state: self.state,
            mission_mode: self.mission_mode,
            mission_id: self.opaque_id,
            fence_id: 0,
            rally_points_id: 0,
        })
    }
}

/// What the autopilot (or the daemon's log) must know about.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionEvent {
    /// A complete, valid upload replaced the active mission.
    MissionReplaced {
        /// The new mission.
        items: Arc<Vec<MissionItem>>,
        /// Its opaque id.
        opaque_id: u32,
        /// The item to start with.
        current: u16,
    },
    /// The mission was cleared (MISSION_CLEAR_ALL or a MISSION_COUNT of 0).
    Cleared,
    /// The current item was changed by the ground (MISSION_SET_CURRENT or
    /// DO_SET_MISSION_CURRENT); `reset` asks to restart a completed mission.
    SetCurrent {
        /// The new current seq.
        seq: u16,
        /// Reset mission progress (DO_SET_MISSION_CURRENT param2 = 1).
        reset: bool,
    },
    /// An upload ended without replacing the mission (for the log and a
    /// STATUSTEXT); the active mission is untouched.
    UploadFailed {
        /// The result sent (or, for a partner's cancel, received).
        result: MavMissionResult,
        /// Why.
        reason: String,
    },
    /// Something the ground should be told in a STATUSTEXT.
    Notice(String),
}

/// The messages to send and the events produced by one input.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MissionOutput {
    /// Messages to send, in order.
    pub send: Vec<Outgoing>,
    /// Events, in order.
    pub events: Vec<MissionEvent>,
}

/// A field rust-mavlink could not decode in a MISSION_ITEM(_INT) (an enum
/// value it does not know), reported by the daemon's raw-frame path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UndecodableField {
    /// `command` is not a known MAV_CMD: answered UNSUPPORTED.
    Command,
    /// `frame` is not a known MAV_FRAME: answered UNSUPPORTED_FRAME.
    Frame,
    /// `mission_type` is unknown: answered ERROR.
    MissionType,
}

#[derive(Clone, Debug)]
struct Upload {
    partner: MavId,
    count: u16,
    next: u16,
    /// Encoding of the requests we send (true = MISSION_REQUEST_INT).
    int_mode: bool,
    /// Encoding of the items the partner has actually sent in this transfer.
    partner_int: Option<bool>,
    /// The INT start came from memory of an earlier transfer and is not yet
    /// confirmed: retries of seq 0 alternate encodings so a float-only
    /// client of the same ids still gets a MISSION_REQUEST.
    alternate_on_retry: bool,
    last_tx: f64,
    last_rx: f64,
    scratch: Vec<MissionItem>,
}

#[derive(Clone, Debug)]
struct Download {
    partner: MavId,
    items: Arc<Vec<MissionItem>>,
    last_rx: f64,
}

#[derive(Clone, Debug, Default)]
enum Transfer {
    #[default]
    Idle,
    Receiving(Upload),
    Sending(Download),
}

#[derive(Clone, Copy, Debug)]
struct LastUpload {
    partner: MavId,
    count: u16,
    opaque_id: u32,
}

/// The mission-protocol state of one link. Drive it with [`Self::handle`]
/// for every received message and [`Self::poll`] regularly (every 50 ms or
/// faster) for retries and timeouts.
#[derive(Clone, Debug)]
pub struct MissionLink {
    vehicle: MavId,
    transfer: Transfer,
    last_upload: Option<LastUpload>,
    int_peers: Vec<MavId>,
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

impl MissionLink {
    /// A link for the vehicle with ids `vehicle` (normally [`MavId::VEHICLE`]).
    pub fn new(vehicle: MavId) -> Self {
        MissionLink {
            vehicle,
            transfer: Transfer::Idle,
            last_upload: None,
            int_peers: Vec::new(),
        }
    }

    /// True while an upload or download is in progress on this link.
    pub fn is_busy(&self) -> bool {
        !matches!(self.transfer, Transfer::Idle)
    }

    /// True while an upload is in progress.
    pub fn is_receiving(&self) -> bool {
        matches!(self.transfer, Transfer::Receiving(_))
    }

    /// PX4's target rule for mission messages: our sysid or 0, and our
    /// compid, 0 or MAV_COMP_ID_MISSIONPLANNER.
    fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.vehicle.system || ts == 0)
            && (tc == self.vehicle.component || tc == 0 || tc == COMP_ID_MISSIONPLANNER)
    }

    fn remember_int_peer(&mut self, p: MavId) {
        if !self.int_peers.contains(&p) {
            // Bounded: a hostile stream of ids cannot grow it without limit.
            if self.int_peers.len() >= 16 {
                self.int_peers.remove(0);
            }
            self.int_peers.push(p);
        }
    }

    fn ack(
        out: &mut MissionOutput,
        to: MavId,
        result: MavMissionResult,
        mission_type: MavMissionType,
        opaque_id: u32,
    ) {
        out.send.push(Outgoing {
            dest: Dest::Peer(to),
            msg: MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: to.system,
                target_component: to.component,
                mavtype: result,
                mission_type,
                opaque_id,
            }),
        });
    }

    fn request(out: &mut MissionOutput, to: MavId, seq: u16, int_mode: bool) {
        let msg = if int_mode {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type: MISSION,
            })
        } else {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type: MISSION,
            })
        };
        out.send.push(Outgoing {
            dest: Dest::Peer(to),
            msg,
        });
    }

    fn fail(out: &mut MissionOutput, to: MavId, result: MavMissionResult, reason: String) {
        Self::ack(out, to, result, MISSION, 0);
        out.events
            .push(MissionEvent::UploadFailed { result, reason });
    }

    /// Process one received message from `from` at time `now_s` (monotonic
    /// seconds). Messages that are not mission messages, or not addressed to
    /// this vehicle, are ignored. Never panics.
    pub fn handle(
        &mut self,
        now_s: f64,
        from: MavId,
        msg: &MavMessage,
        store: &mut MissionStore,
    ) -> MissionOutput {
        let mut out = MissionOutput::default();
        match msg {
            MavMessage::MISSION_COUNT(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_count(now_s, from, d, store, &mut out)
            }
            MavMessage::MISSION_ITEM_INT(d) if self.for_us(d.target_system, d.target_component) => {
                self.remember_int_peer(from);
                self.on_item(now_s, from, MissionItem::from_int(d), true, store, &mut out)
            }
            MavMessage::MISSION_ITEM(d) if self.for_us(d.target_system, d.target_component) => self
                .on_item(
                    now_s,
                    from,
                    MissionItem::from_float(d),
                    false,
                    store,
                    &mut out,
                ),
            MavMessage::MISSION_REQUEST_INT(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.remember_int_peer(from);
                self.on_request(now_s, from, d.seq, d.mission_type, true, store, &mut out)
            }
            MavMessage::MISSION_REQUEST(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_request(now_s, from, d.seq, d.mission_type, false, store, &mut out)
            }
            MavMessage::MISSION_REQUEST_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.on_request_list(now_s, from, d.mission_type, store, &mut out)
            }
            MavMessage::MISSION_ACK(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_ack(now_s, from, d.mavtype, &mut out)
            }
            MavMessage::MISSION_CLEAR_ALL(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.on_clear(from, d.mission_type, store, &mut out)
            }
            MavMessage::MISSION_SET_CURRENT(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                match store.set_current_seq(d.seq) {
                    Ok(()) => out.events.push(MissionEvent::SetCurrent {
                        seq: d.seq,
                        reset: false,
                    }),
                    Err(reason) => out.events.push(MissionEvent::Notice(format!(
                        "MISSION_SET_CURRENT refused: {reason}"
                    ))),
                }
                // Answer immediately, also on refusal (MAVSDK waits for a
                // MISSION_CURRENT and compares the seq).
                out.send.push(Outgoing {
                    dest: Dest::Broadcast,
                    msg: store.mission_current(),
                });
            }
            MavMessage::MISSION_REQUEST_PARTIAL_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                Self::ack(
                    &mut out,
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    d.mission_type,
                    0,
                )
            }
            MavMessage::MISSION_WRITE_PARTIAL_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                Self::ack(
                    &mut out,
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    d.mission_type,
                    0,
                )
            }
            _ => {}
        }
        out
    }

    fn start_upload(
        &mut self,
        now_s: f64,
        from: MavId,
        count: u16,
        (int_mode, alternate): (bool, bool),
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        self.last_upload = None;
        self.transfer = Transfer::Idle;
        if count as usize > store.capacity() {
            Self::fail(
                out,
                from,
                MavMissionResult::MAV_MISSION_NO_SPACE,
                format!(
                    "mission of {} items exceeds the capacity of {}",
                    count,
                    store.capacity()
                ),
            );
            return;
        }
        if count == 0 {
            // PX4: an empty upload clears the mission.
            store.clear();
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                MISSION,
                0,
            );
            out.events.push(MissionEvent::Cleared);
            return;
        }
        let up = Upload {
            partner: from,
            count,
            next: 0,
            int_mode,
            partner_int: None,
            alternate_on_retry: alternate,
            last_tx: now_s,
            last_rx: now_s,
            scratch: Vec::with_capacity(count as usize),
        };
        Self::request(out, from, 0, int_mode);
        self.transfer = Transfer::Receiving(up);
    }

    fn on_count(
        &mut self,
        now_s: f64,
        from: MavId,
        d: &MISSION_COUNT_DATA,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        if d.mission_type != MISSION {
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                d.mission_type,
                0,
            );
            return;
        }
        let remembered_int = self.int_peers.contains(&from);
        match &mut self.transfer {
            Transfer::Receiving(u) if u.partner == from => {
                if u.next == 0 {
                    // Our first request was probably lost: start again,
                    // keeping what we learnt about the encoding.
                    let (im, alt) = (u.int_mode, u.alternate_on_retry && u.partner_int.is_none());
                    self.start_upload(now_s, from, d.count, (im, alt), store, out);
                } else {
                    let reason = format!(
                        "MISSION_COUNT in the middle of an upload (at item {} of {})",
                        u.next, u.count
                    );
                    self.transfer = Transfer::Idle;
                    Self::fail(out, from, MavMissionResult::MAV_MISSION_ERROR, reason);
                }
            }
            Transfer::Receiving(_) => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
                out.events.push(MissionEvent::Notice(format!(
                    "mission upload from {}/{} refused: another upload is in progress",
                    from.system, from.component
                )));
            }
            Transfer::Sending(dl) if dl.partner != from => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
            }
            // Idle, or our download partner moved on (its final ACK was lost).
            _ => self.start_upload(
                now_s,
                from,
                d.count,
                (remembered_int, remembered_int),
                store,
                out,
            ),
        }
    }

    fn on_item(
        &mut self,
        now_s: f64,
        from: MavId,
        item: MissionItem,
        is_int: bool,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        let Transfer::Receiving(u) = &mut self.transfer else {
            // Not receiving: a duplicate of the final item of the upload we
            // just committed is re-ACKed (its ACK was lost); late duplicates
            // of earlier items are dropped; anything else is told off.
            match self.last_upload {
                Some(l) if l.partner == from && item.seq < l.count => {
                    if item.seq + 1 == l.count {
                        Self::ack(
                            out,
                            from,
                            MavMissionResult::MAV_MISSION_ACCEPTED,
                            MISSION,
                            l.opaque_id,
                        );
                    }
                }
                _ => Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0),
            }
            return;
        };
        if u.partner != from {
            Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
            return;
        }
        u.last_rx = now_s;
        u.partner_int = Some(is_int);
        u.int_mode = is_int;
        u.alternate_on_retry = false;
        if item.mission_type != MISSION as u8 {
            let reason = format!(
                "item {} has mission_type {} in a MISSION upload",
                item.seq, item.mission_type
            );
            self.transfer = Transfer::Idle;
            Self::fail(out, from, MavMissionResult::MAV_MISSION_ERROR, reason);
            return;
        }
        if item.seq < u.next {
            return; // a duplicate answer to a retried request
        }
        if item.seq > u.next {
            Self::request(out, from, u.next, u.int_mode);
            u.last_tx = now_s;
            return;
        }
        if let Err((result, reason)) = validate_item(&item, u.count) {
            self.transfer = Transfer::Idle;
            Self::fail(out, from, result, reason);
            return;
        }
        u.scratch.push(item);
        if u.next + 1 < u.count {
            u.next += 1;
            Self::request(out, from, u.next, u.int_mode);
            u.last_tx = now_s;
            return;
        }
        // Complete and valid: commit.
        let count = u.count;
        let items = std::mem::take(&mut u.scratch);
        self.transfer = Transfer::Idle;
        store.replace(items);
        let opaque_id = store.opaque_id();
        Self::ack(
            out,
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            MISSION,
            opaque_id,
        );
        self.last_upload = Some(LastUpload {
            partner: from,
            count,
            opaque_id,
        });
        out.events.push(MissionEvent::MissionReplaced {
            items: store.items().clone(),
            opaque_id,
            current: store.current_seq(),
        });
    }

    #[allow(clippy::too_many_arguments)]
    fn on_request(
        &mut self,
        now_s: f64,
        from: MavId,
        seq: u16,
        mission_type: MavMissionType,
        is_int: bool,
        store: &MissionStore,
        out: &mut MissionOutput,
    ) {
        if mission_type != MISSION {
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                mission_type,
                0,
            );
            return;
        }
        let items = match &mut self.transfer {
            Transfer::Receiving(_) => return, // not meaningful during an upload
            Transfer::Sending(d) if d.partner == from => {
                d.last_rx = now_s;
                d.items.clone()
            }
            Transfer::Sending(_) => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
                return;
            }
            Transfer::Idle => store.items().clone(),
        };
        match items.get(seq as usize) {
            Some(it) => {
                let msg = if is_int {
                    MavMessage::MISSION_ITEM_INT(it.to_int_msg(from, store.current_seq()))
                } else {
                    MavMessage::MISSION_ITEM(it.to_float_msg(from, store.current_seq()))
                };
                out.send.push(Outgoing {
                    dest: Dest::Peer(from),
                    msg,
                });
                if matches!(self.transfer, Transfer::Idle) {
                    // PX4 lets a client start a download with a request.
                    self.transfer = Transfer::Sending(Download {
                        partner: from,
                        items,
                        last_rx: now_s,
                    });
                }
            }
            None => {
                self.transfer = Transfer::Idle;
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                    MISSION,
                    0,
                );
            }
        }
    }

    fn on_request_list(
        &mut self,
        now_s: f64,
        from: MavId,
        mission_type: MavMissionType,
        store: &MissionStore,
        out: &mut MissionOutput,
    ) {
        if mission_type != MISSION {
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                mission_type,
                0,
            );
            return;
        }
        match &self.transfer {
            Transfer::Receiving(_) => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
                return;
            }
            Transfer::Sending(d) if d.partner != from => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, MISSION, 0);
                return;
            }
            _ => {}
        }
        let items = store.items().clone();
        out.send.push(Outgoing {
            dest: Dest::Peer(from),
            msg: MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: items.len() as u16,
                target_system: from.system,
                target_component: from.component,
                mission_type: MISSION,
                opaque_id: store.opaque_id(),
            }),
        });
        self.transfer = if items.is_empty() {
            Transfer::Idle // MAVSDK ACKs an empty list at once
        } else {
            Transfer::Sending(Download {
                partner: from,
                items,
                last_rx: now_s,
            })
        };
    }

    fn on_ack(
        &mut self,
        now_s: f64,
        from: MavId,
        result: MavMissionResult,
        out: &mut MissionOutput,
    ) {
        match &mut self.transfer {
            Transfer::Receiving(u) if u.partner == from => match result {
                MavMissionResult::MAV_MISSION_ACCEPTED => u.last_rx = now_s,
                MavMissionResult::MAV_MISSION_UNSUPPORTED => {
                    // "I do not speak that encoding" (MAVSDK on a float
                    // request): switch and re-request the same seq. If the
                    // partner already sent items, their encoding wins (a
                    // stale second UNSUPPORTED must not toggle back).
                    u.last_rx = now_s;
                    u.int_mode = u.partner_int.unwrap_or(!u.int_mode);
                    u.alternate_on_retry = false;
                    Self::request(out, from, u.next, u.int_mode);
                    u.last_tx = now_s;
                }
                other => {
                    self.transfer = Transfer::Idle;
                    out.events.push(MissionEvent::UploadFailed {
                        result: other,
                        reason: format!("upload ended by the ground station ({other:?})"),
                    });
                }
            },
            Transfer::Sending(d) if d.partner == from => self.transfer = Transfer::Idle,
            _ => {}
        }
    }

    fn on_clear(
        &mut self,
        from: MavId,
        mission_type: MavMissionType,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        if !matches!(
            mission_type,
            MavMissionType::MAV_MISSION_TYPE_MISSION | MavMissionType::MAV_MISSION_TYPE_ALL
        ) {
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                mission_type,
                0,
            );
            return;
        }
        match &self.transfer {
            Transfer::Receiving(_) => {
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    mission_type,
                    0,
                );
                return;
            }
            Transfer::Sending(d) if d.partner != from => {
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    mission_type,
                    0,
                );
                return;
            }
            _ => {}
        }
        self.transfer = Transfer::Idle;
        self.last_upload = None;
        store.clear();
        Self::ack(
            out,
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type,
            0,
        );
        out.events.push(MissionEvent::Cleared);
    }

    /// Retries and timeouts at time `now_s`: re-send the outstanding request
    /// every [`RETRY_INTERVAL_S`]; abandon an upload (MISSION_ACK
    /// OPERATION_CANCELLED to the partner, active mission untouched) or a
    /// download after [`TRANSFER_TIMEOUT_S`] without a message from the
    /// partner.
    pub fn poll(&mut self, now_s: f64) -> MissionOutput {
        let mut out = MissionOutput::default();
        match &mut self.transfer {
            Transfer::Receiving(u) => {
                if now_s - u.last_rx >= TRANSFER_TIMEOUT_S - TIMER_EPS_S {
                    let (to, next, count) = (u.partner, u.next, u.count);
                    self.transfer = Transfer::Idle;
                    Self::fail(
                        &mut out,
                        to,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        format!("mission upload timed out waiting for item {next} of {count}"),
                    );
                } else if now_s - u.last_tx >= RETRY_INTERVAL_S - TIMER_EPS_S {
                    if u.alternate_on_retry && u.next == 0 {
                        u.int_mode = !u.int_mode;
                    }
                    Self::request(&mut out, u.partner, u.next, u.int_mode);
                    u.last_tx = now_s;
                }
            }
            Transfer::Sending(d) => {
                if now_s - d.last_rx >= TRANSFER_TIMEOUT_S - TIMER_EPS_S {
                    self.transfer = Transfer::Idle;
                }
            }
            Transfer::Idle => {}
        }
        out
    }

    /// Report a MISSION_ITEM(_INT) addressed to us that rust-mavlink could not
    /// decode (unknown command, frame or mission type). During an upload from
    /// `from` it is answered with the matching MAV_MISSION_RESULT and the
    /// upload ends; otherwise it is ignored.
    pub fn on_undecodable_item(&mut self, from: MavId, field: UndecodableField) -> MissionOutput {
        let mut out = MissionOutput::default();
        if let Transfer::Receiving(u) = &self.transfer {
            if u.partner == from {
                let next = u.next;
                let (result, what) = match field {
                    UndecodableField::Command => {
                        (MavMissionResult::MAV_MISSION_UNSUPPORTED, "unknown command")
                    }
                    UndecodableField::Frame => (
                        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                        "unknown frame",
                    ),
                    UndecodableField::MissionType => {
                        (MavMissionResult::MAV_MISSION_ERROR, "unknown mission type")
                    }
                };
                self.transfer = Transfer::Idle;
                Self::fail(&mut out, from, result, format!("item {next}: {what}"));
            }
        }
        out
    }
}

/// The outcome of a mission-related command, for the command protocol to
/// turn into exactly one COMMAND_ACK.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandOutcome {
    /// The COMMAND_ACK result.
    pub result: MavResult,
    /// Why it was refused (for a STATUSTEXT), if it was.
    pub reason: Option<String>,
    /// Messages to send besides the ACK (MISSION_CURRENT).
    pub send: Vec<Outgoing>,
    /// Events for the autopilot.
    pub events: Vec<MissionEvent>,
}

/// MAV_CMD_DO_SET_MISSION_CURRENT (224) as a command: `param1` the seq to
/// continue at (-1 or NaN: keep the current item), `param2` 1 to reset the
/// mission's progress (restart a completed mission). ACCEPTED changes the
/// current item and broadcasts MISSION_CURRENT; anything invalid is DENIED
/// with a reason and changes nothing.
pub fn do_set_mission_current(
    store: &mut MissionStore,
    param1: f32,
    param2: f32,
) -> CommandOutcome {
    let deny = |reason: String| CommandOutcome {
        result: MavResult::MAV_RESULT_DENIED,
        reason: Some(reason),
        send: Vec::new(),
        events: Vec::new(),
    };
    let reset = match param2 {
        v if v.is_nan() => false,
        0.0 => false,
        1.0 => true,
        v => {
            return deny(format!(
                "DO_SET_MISSION_CURRENT: reset (param2) must be 0 or 1, got {v}"
            ))
        }
    };
    if store.is_empty() {
        return deny("DO_SET_MISSION_CURRENT: no mission".to_string());
    }
    let seq = if param1.is_nan() || param1 == -1.0 {
        store.current_seq()
    } else if is_integer(param1) && param1 >= 0.0 && (param1 as usize) < store.len() {
        param1 as u16
    } else {
        return deny(format!(
            "DO_SET_MISSION_CURRENT: item {} does not exist (the mission has {} items)",
            param1,
            store.len()
        ));
    };
    // In range by construction.
    let _ = store.set_current_seq(seq);
    CommandOutcome {
        result: MavResult::MAV_RESULT_ACCEPTED,
        reason: None,
        send: vec![Outgoing {
            dest: Dest::Broadcast,
            msg: store.mission_current(),
        }],
        events: vec![MissionEvent::SetCurrent { seq, reset }],
    }
}

#[cfg(test)]
mod tests {
    use super::super::dialect::{
        MISSION_CLEAR_ALL_DATA, MISSION_REQUEST_LIST_DATA, MISSION_SET_CURRENT_DATA,
    };
    use super::*;

    const PYMAV: MavId = MavId::new(255, 0);
    const MAVSDK: MavId = MavId::new(245, 190);
    const V: MavId = MavId::VEHICLE;
    const ACCEPTED: MavMissionResult = MavMissionResult::MAV_MISSION_ACCEPTED;

    fn count(n: u16, ty: MavMissionType) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: ty,
            opaque_id: 0,
        })
    }

    fn ack_msg(r: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 1,
            target_component: 1,
            mavtype: r,
            mission_type: MISSION,
            opaque_id: 0,
        })
    }

    /// What MAVSDK uploads for a waypoint (research note 2.1).
    fn wp_int(seq: u16, lat: f64, lon: f64, alt: f32) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            param1: 0.0,
            param2: 3.0,
            param3: 0.0,
            param4: f32::NAN,
            x: (lat * 1e7).round() as i32,
            y: (lon * 1e7).round() as i32,
            z: alt,
            seq,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: u8::from(seq == 0),
            autocontinue: 1,
            mission_type: MISSION,
        }
    }

    /// The MAVSDK probe mission: WP, SPEED (z NaN), WP, SPEED, RTL (NaN x4).
    fn mavsdk_mission() -> Vec<MISSION_ITEM_INT_DATA> {
        let speed = |seq| MISSION_ITEM_INT_DATA {
            param1: 1.0,
            param2: 5.0,
            param3: -1.0,
            param4: 0.0,
            x: 0,
            y: 0,
            z: f32::NAN,
            seq,
            command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            frame: MavFrame::MAV_FRAME_MISSION,
            current: 0,
            autocontinue: 1,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        };
        let rtl = MISSION_ITEM_INT_DATA {
            param1: f32::NAN,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            seq: 4,
            command: MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
            frame: MavFrame::MAV_FRAME_MISSION,
            autocontinue: 1,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        };
        vec![
            wp_int(0, 47.397742, 8.545594, 10.0),
            speed(1),
            wp_int(2, 47.398, 8.5459, 10.0),
            speed(3),
            rtl,
        ]
    }

    /// What a classic pymavlink script uploads: float MISSION_ITEM, frame 3.
    fn wp_float(seq: u16, lat: f32, lon: f32, alt: f32) -> MISSION_ITEM_DATA {
        MISSION_ITEM_DATA {
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: lat,
            y: lon,
            z: alt,
            seq,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            current: 0,
            autocontinue: 1,
            mission_type: MISSION,
        }
    }

    /// A simulated ground station: answers requests from its item lists the
    /// way MAVSDK (INT only, ACK UNSUPPORTED to float requests) or a classic
    /// pymavlink loop (answers MISSION_REQUEST only) does.
    struct Client {
        id: MavId,
        int_items: Vec<MISSION_ITEM_INT_DATA>,
        float_items: Vec<MISSION_ITEM_DATA>,
        acks: Vec<MISSION_ACK_DATA>,
        requests: Vec<(u16, bool)>,
        unsupported_sent: usize,
    }

    impl Client {
        fn mavsdk(items: Vec<MISSION_ITEM_INT_DATA>) -> Self {
            Client {
                id: MAVSDK,
                int_items: items,
                float_items: vec![],
                acks: vec![],
                requests: vec![],
                unsupported_sent: 0,
            }
        }
        fn pymavlink(items: Vec<MISSION_ITEM_DATA>) -> Self {
            Client {
                id: PYMAV,
                int_items: vec![],
                float_items: items,
                acks: vec![],
                requests: vec![],
                unsupported_sent: 0,
            }
        }
        fn respond(&mut self, m: &MavMessage) -> Option<MavMessage> {
            match m {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    self.requests.push((r.seq, true));
                    self.int_items
                        .get(r.seq as usize)
                        .map(|i| MavMessage::MISSION_ITEM_INT(i.clone()))
                }
                MavMessage::MISSION_REQUEST(r) => {
                    self.requests.push((r.seq, false));
                    if self.float_items.is_empty() {
                        self.unsupported_sent += 1;
                        Some(ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED))
                    } else {
                        self.float_items
                            .get(r.seq as usize)
                            .map(|i| MavMessage::MISSION_ITEM(i.clone()))
                    }
                }
                MavMessage::MISSION_ACK(a) => {
                    self.acks.push(a.clone());
                    None
                }
                _ => None,
            }
        }
        fn n(&self) -> u16 {
            self.int_items.len().max(self.float_items.len()) as u16
        }
    }

    /// Run an upload to completion (no loss), returning the events.
    fn upload(
        link: &mut MissionLink,
        store: &mut MissionStore,
        c: &mut Client,
        t: f64,
    ) -> Vec<MissionEvent> {
        let mut events = vec![];
        let mut queue = vec![count(c.n(), MISSION)];
        let mut steps = 0;
        while let Some(m) = queue.pop() {
            steps += 1;
            assert!(steps < 100_000, "upload does not terminate");
            let out = link.handle(t, c.id, &m, store);
            events.extend(out.events);
            for o in out.send {
                assert_eq!(o.dest, Dest::Peer(c.id), "reply goes to the sender");
                if let Some(r) = c.respond(&o.msg) {
                    queue.push(r);
                }
            }
        }
        events
    }

    fn mission_a(store: &mut MissionStore, link: &mut MissionLink) -> Arc<Vec<MissionItem>> {
        let mut c = Client::mavsdk(mavsdk_mission());
        upload(link, store, &mut c, 0.0);
        assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
        store.items().clone()
    }

    fn only_ack(out: &MissionOutput) -> MISSION_ACK_DATA {
        assert_eq!(out.send.len(), 1, "{out:?}");
        match &out.send[0].msg {
            MavMessage::MISSION_ACK(a) => a.clone(),
            m => panic!("expected MISSION_ACK, got {m:?}"),
        }
    }

    fn only_request(out: &MissionOutput) -> (u16, bool) {
        assert_eq!(out.send.len(), 1, "{out:?}");
        match &out.send[0].msg {
            MavMessage::MISSION_REQUEST(r) => (r.seq, false),
            MavMessage::MISSION_REQUEST_INT(r) => (r.seq, true),
            m => panic!("expected a request, got {m:?}"),
        }
    }

    #[test]
    fn crc32_matches_the_ieee_check_value() {
        let mut c = Crc32::new();
        c.update(b"123456789");
        assert_eq!(c.finish(), 0xCBF4_3926);
        assert_eq!(Crc32::new().finish(), 0);
    }

    #[test]
    fn px4_style_float_upload_completes() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let items = vec![
            wp_float(0, 47.3977, 8.5456, 5.0),
            wp_float(1, 47.3978, 8.5457, 5.0),
            wp_float(2, 47.3979, 8.5458, 5.0),
        ];
        let mut c = Client::pymavlink(items.clone());
        let ev = upload(&mut link, &mut store, &mut c, 1.0);
        // Only float requests, in order, one per item.
        assert_eq!(c.requests, vec![(0, false), (1, false), (2, false)]);
        assert_eq!(c.acks.len(), 1);
        assert_eq!(c.acks[0].mavtype, ACCEPTED);
        assert_eq!(c.acks[0].opaque_id, store.opaque_id());
        assert_ne!(store.opaque_id(), 0);
        assert_eq!(store.len(), 3);
        assert_eq!(store.state(), MissionState::MISSION_STATE_NOT_STARTED);
        let stored: Vec<_> = items.iter().map(MissionItem::from_float).collect();
        assert_eq!(**store.items(), stored);
        assert!(
            matches!(&ev[..], [MissionEvent::MissionReplaced { opaque_id, current: 0, .. }] if *opaque_id == store.opaque_id())
        );
        assert!(!link.is_busy());
        let Some(ItemPosition::Global {
            lat_deg,
            relative_to_home: true,
            ..
        }) = store.items()[1].position()
        else {
            panic!("frame 3 is a relative-altitude global position")
        };
        assert_eq!(lat_deg, 47.3978f32 as f64);
    }

    #[test]
    fn mavsdk_int_upload_switches_on_unsupported_and_completes() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let mut c = Client::mavsdk(mavsdk_mission());
        upload(&mut link, &mut store, &mut c, 0.0);
        // PX4-style float request first, UNSUPPORTED, then INT for the same seq.
        assert_eq!(c.requests[0], (0, false));
        assert_eq!(c.requests[1], (0, true));
        assert_eq!(c.unsupported_sent, 1);
        assert!(c.requests[1..].iter().all(|r| r.1));
        assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
        assert_eq!(store.len(), 5);
        // The link now knows this peer speaks INT: the next upload starts INT.
        let mut c2 = Client::mavsdk(mavsdk_mission());
        upload(&mut link, &mut store, &mut c2, 10.0);
        assert_eq!(c2.requests[0], (0, true));
        assert_eq!(c2.unsupported_sent, 0);
        assert_eq!(c2.acks.last().unwrap().mavtype, ACCEPTED);
    }

    #[test]
    fn upload_of_2000_items_and_no_space_above() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let items: Vec<_> = (0..2000u16)
            .map(|s| wp_int(s, 47.0 + s as f64 * 1e-5, 8.0, 10.0 + (s % 7) as f32))
            .collect();
        let mut c = Client::mavsdk(items.clone());
        upload(&mut link, &mut store, &mut c, 0.0);
        assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
        assert_eq!(store.len(), 2000);
        let before = store.items().clone();
        let id = store.opaque_id();
        let out = link.handle(1.0, MAVSDK, &count(2001, MISSION), &mut store);
        assert_eq!(
            only_ack(&out).mavtype,
            MavMissionResult::MAV_MISSION_NO_SPACE
        );
        assert!(!link.is_busy());
        assert_eq!(store.items(), &before);
        assert_eq!(store.opaque_id(), id);
        let out = link.handle(1.0, MAVSDK, &count(u16::MAX, MISSION), &mut store);
        assert_eq!(
            only_ack(&out).mavtype,
            MavMissionResult::MAV_MISSION_NO_SPACE
        );
    }

    #[test]
    fn invalid_item_mid_upload_is_refused_and_old_mission_kept() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let a = mission_a(&mut store, &mut link);
        let id = store.opaque_id();
        let mut bad = mavsdk_mission();
        bad[2].x = 950_000_000; // 95 deg latitude
        let mut c = Client::mavsdk(bad);
        let ev = upload(&mut link, &mut store, &mut c, 5.0);
        assert_eq!(
            c.acks.last().unwrap().mavtype,
            MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
        );
        assert!(matches!(
            &ev[..],
            [MissionEvent::UploadFailed {
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
                ..
            }]
        ));
        assert_eq!(store.items(), &a);
        assert_eq!(store.opaque_id(), id);
        assert!(!link.is_busy());
        // The requests stopped at the bad item.
        assert_eq!(c.requests.last().unwrap().0, 2);
    }

    fn check_code(it: &MISSION_ITEM_INT_DATA, code: MavMissionResult) {
        let mut item = MissionItem::from_int(it);
        item.seq = 0;
        assert_eq!(
            validate_item(&item, 3).map_err(|e| e.0),
            Err(code),
            "{it:?}"
        );
    }

    #[test]
    fn every_validation_rule_has_its_code() {
        use MavMissionResult as R;
        let wp = wp_int(0, 47.0, 8.0, 10.0);
        assert!(validate_item(&MissionItem::from_int(&wp), 1).is_ok());
        let mut it = wp.clone();
        it.param1 = -1.0;
        check_code(&it, R::MAV_MISSION_INVALID_PARAM1);
        it = wp.clone();
        it.param2 = f32::INFINITY;
        check_code(&it, R::MAV_MISSION_INVALID_PARAM2);
        it = wp.clone();
        it.param4 = f32::NEG_INFINITY;
        check_code(&it, R::MAV_MISSION_INVALID_PARAM4);
        it = wp.clone();
        it.y = -1_800_000_001;
        check_code(&it, R::MAV_MISSION_INVALID_PARAM6_Y);
        it = wp.clone();
        it.z = f32::NAN;
        check_code(&it, R::MAV_MISSION_INVALID_PARAM7);
        it = wp.clone();
        it.frame = MavFrame::MAV_FRAME_MISSION;
        check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
        it = wp.clone();
        it.frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
        check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
        it = wp.clone();
        it.command = MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW;
        check_code(&it, R::MAV_MISSION_UNSUPPORTED);
        // NaN hold / radius / yaw are "default": accepted.
        it = wp.clone();
        it.param1 = f32::NAN;
        it.param2 = f32::NAN;
        assert!(validate_item(&MissionItem::from_int(&it), 1).is_ok());
        // Float encoding: non-finite latitude.
        let mut f = wp_float(0, f32::NAN, 8.0, 5.0);
        assert_eq!(
            validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
            Err(R::MAV_MISSION_INVALID_PARAM5_X)
        );
        f.x = 47.0;
        f.y = 180.5;
        assert_eq!(
            validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
            Err(R::MAV_MISSION_INVALID_PARAM6_Y)
        );
        // Local frames: finite metres.
        let mut l = wp_float(0, 3.0, 4.0, 5.0);
        l.frame = MavFrame::MAV_FRAME_LOCAL_ENU;
        assert!(validate_item(&MissionItem::from_float(&l), 1).is_ok());
        assert_eq!(
            MissionItem::from_float(&l).position(),
            Some(ItemPosition::LocalEnu {
                east_m: 3.0,
                north_m: 4.0,
                up_m: 5.0
            })
        );
        l.y = f32::INFINITY;
        assert_eq!(
            validate_item(&MissionItem::from_float(&l), 1).map_err(|e| e.0),
            Err(R::MAV_MISSION_INVALID_PARAM6_Y)
        );
        // Takeoff and land with all-NaN params (MAVSDK) are fine; land z NaN too.
        for c in [MavCmd::MAV_CMD_NAV_TAKEOFF, MavCmd::MAV_CMD_NAV_LAND] {
            let mut t = wp.clone();
            t.command = c;
            t.param1 = f32::NAN;
            t.param2 = f32::NAN;
            t.param3 = f32::NAN;
            t.param4 = f32::NAN;
            assert!(validate_item(&MissionItem::from_int(&t), 1).is_ok());
        }
        let mut land = wp.clone();
        land.command = MavCmd::MAV_CMD_NAV_LAND;
        land.z = f32::NAN;
        assert!(validate_item(&MissionItem::from_int(&land), 1).is_ok());
        // NAV_DELAY needs a real delay.
        let mut d = MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_NAV_DELAY,
            frame: MavFrame::MAV_FRAME_MISSION,
            param1: 2.0,
            param2: -1.0,
            param3: -1.0,
            param4: -1.0,
            ..Default::default()
        };
        assert!(validate_item(&MissionItem::from_int(&d), 1).is_ok());
        d.param1 = -1.0;
        check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
        d.param1 = f32::NAN;
        check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
        // DO_CHANGE_SPEED.
        let mut s = mavsdk_mission()[1].clone();
        s.param1 = 7.0;
        check_code(&s, R::MAV_MISSION_INVALID_PARAM1);
        s = mavsdk_mission()[1].clone();
        s.param2 = -3.0;
        check_code(&s, R::MAV_MISSION_INVALID_PARAM2);
        s.param2 = -1.0;
        assert!(validate_item(&MissionItem::from_int(&s), 1).is_ok());
        // DO_SET_MISSION_CURRENT as an item: target inside the mission.
        let mut j = MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
            frame: MavFrame::MAV_FRAME_MISSION,
            param1: 2.0,
            ..Default::default()
        };
        assert!(validate_item(&MissionItem::from_int(&j), 3).is_ok());
        j.param1 = 3.0;
        check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
        j.param1 = 1.5;
        check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
        j.param1 = 0.0;
        j.param2 = 2.0;
        check_code(&j, R::MAV_MISSION_INVALID_PARAM2);
    }

    #[test]
    fn control_rate_item_bounds() {
        use MavMissionResult as R;
        let rate = |p1: f32, p2: f32| MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_USER_1,
            frame: MavFrame::MAV_FRAME_MISSION,
            param1: p1,
            param2: p2,
            ..Default::default()
        };
        for (p1, p2) in [
            (1.0, 0.0),
            (30.0, 0.0),
            (1000.0, 1.0),
            (f32::NAN, 1.0),
            (50.0, f32::NAN),
        ] {
            assert!(
                validate_item(&MissionItem::from_int(&rate(p1, p2)), 1).is_ok(),
                "{p1} {p2}"
            );
        }
        for p1 in [0.999, 1000.01, 0.0, -30.0, f32::INFINITY] {
            check_code(&rate(p1, 0.0), R::MAV_MISSION_INVALID_PARAM1);
        }
        for p2 in [2.0, 0.5, -1.0, f32::INFINITY] {
            check_code(&rate(30.0, p2), R::MAV_MISSION_INVALID_PARAM2);
        }
    }

    #[test]
    fn timeout_after_5_s_cancels_and_keeps_the_old_mission() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let a = mission_a(&mut store, &mut link);
        let t0 = 100.0;
        let items = mavsdk_mission();
        let out = link.handle(t0, MAVSDK, &count(5, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, true));
        link.handle(
            t0 + 0.1,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[0].clone()),
            &mut store,
        );
        // Silence from here: retries until 5 s after the last message.
        let mut t = t0 + 0.1;
        let mut retries = 0;
        let mut cancelled = None;
        while t < t0 + 6.0 {
            t += 0.05;
            let out = link.poll(t);
            for o in &out.send {
                match &o.msg {
                    MavMessage::MISSION_REQUEST_INT(r) => {
                        assert_eq!(r.seq, 1);
                        retries += 1;
                    }
                    MavMessage::MISSION_ACK(a) => {
                        assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
                        cancelled.get_or_insert(t);
                    }
                    m => panic!("{m:?}"),
                }
            }
        }
        let tc = cancelled.expect("the upload must time out");
        assert!(
            (tc - (t0 + 0.1 + TRANSFER_TIMEOUT_S)).abs() < 0.051,
            "cancelled at {tc}"
        );
        // about 5 s / 0.25 s retries
        assert_eq!(retries, 19, "one retry every 250 ms for 5 s");
        assert!(!link.is_busy());
        assert_eq!(store.items(), &a);
        // A late item is not taken into any list.
        let out = link.handle(
            t,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[1].clone()),
            &mut store,
        );
        assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
        assert_eq!(store.items(), &a);
    }

    #[test]
    fn retry_after_250_ms_resends_the_outstanding_request() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let items = [wp_float(0, 47.0, 8.0, 5.0), wp_float(1, 47.0, 8.001, 5.0)];
        let out = link.handle(0.0, PYMAV, &count(2, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, false));
        assert!(link.poll(0.1).send.is_empty());
        assert!(link.poll(0.249).send.is_empty());
        assert_eq!(only_request(&link.poll(0.25)), (0, false));
        assert!(link.poll(0.3).send.is_empty());
        assert_eq!(only_request(&link.poll(0.5)), (0, false));
        // Answer, then the next request is retried in turn.
        let out = link.handle(
            0.6,
            PYMAV,
            &MavMessage::MISSION_ITEM(items[0].clone()),
            &mut store,
        );
        assert_eq!(only_request(&out), (1, false));
        assert!(link.poll(0.8).send.is_empty());
        assert_eq!(only_request(&link.poll(0.85)), (1, false));
        let out = link.handle(
            0.9,
            PYMAV,
            &MavMessage::MISSION_ITEM(items[1].clone()),
            &mut store,
        );
        assert_eq!(only_ack(&out).mavtype, ACCEPTED);
        assert!(link.poll(2.0).send.is_empty());
    }

    fn download(
        link: &mut MissionLink,
        store: &mut MissionStore,
        who: MavId,
        int: bool,
    ) -> Vec<MavMessage> {
        let req_list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        });
        let out = link.handle(0.0, who, &req_list, store);
        let MavMessage::MISSION_COUNT(c) = &out.send[0].msg else {
            panic!("{out:?}")
        };
        assert_eq!(c.opaque_id, store.opaque_id());
        assert_eq!(
            (c.target_system, c.target_component),
            (who.system, who.component)
        );
        let mut got = vec![];
        for seq in 0..c.count {
            let req = if int {
                MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq,
                    target_system: 1,
                    target_component: 1,
                    mission_type: MISSION,
                })
            } else {
                MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                    seq,
                    target_system: 1,
                    target_component: 0,
                    mission_type: MISSION,
                })
            };
            let out = link.handle(0.1, who, &req, store);
            assert_eq!(out.send.len(), 1);
            got.push(out.send[0].msg.clone());
        }
        assert!(link.is_busy() || c.count == 0);
        link.handle(0.2, who, &ack_msg(ACCEPTED), store);
        assert!(!link.is_busy());
        got
    }

    fn bits_int(a: &MISSION_ITEM_INT_DATA) -> (Vec<u32>, i32, i32, u32, u16, u8, u8, u8) {
        (
            vec![
                a.param1.to_bits(),
                a.param2.to_bits(),
                a.param3.to_bits(),
                a.param4.to_bits(),
            ],
            a.x,
            a.y,
            a.z.to_bits(),
            a.command as u16,
            a.frame as u8,
            a.current,
            a.autocontinue,
        )
    }

    #[test]
    fn int_download_round_trips_bit_exactly() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        mission_a(&mut store, &mut link);
        let sent = mavsdk_mission();
        let got = download(&mut link, &mut store, MAVSDK, true);
        assert_eq!(got.len(), sent.len());
        for (s, g) in sent.iter().zip(&got) {
            let MavMessage::MISSION_ITEM_INT(g) = g else {
                panic!("{g:?}")
            };
            assert_eq!(bits_int(s), bits_int(g));
            assert_eq!(g.seq, s.seq);
            assert_eq!((g.target_system, g.target_component), (245, 190));
        }
    }

    #[test]
    fn float_download_round_trips_bit_exactly_and_int_normalises_frames() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let mut items = vec![
            wp_float(0, 47.397742, 8.545594, 12.5),
            wp_float(1, -33.5, -70.25, 3.0),
        ];
        items[0].current = 1;
        items[1].frame = MavFrame::MAV_FRAME_GLOBAL;
        items[1].param4 = f32::NAN;
        let mut c = Client::pymavlink(items.clone());
        upload(&mut link, &mut store, &mut c, 0.0);
        let got = download(&mut link, &mut store, PYMAV, false);
        for (s, g) in items.iter().zip(&got) {
            let MavMessage::MISSION_ITEM(g) = g else {
                panic!("{g:?}")
            };
            assert_eq!(s.x.to_bits(), g.x.to_bits());
            assert_eq!(s.y.to_bits(), g.y.to_bits());
            assert_eq!(s.z.to_bits(), g.z.to_bits());
            assert_eq!(s.param4.to_bits(), g.param4.to_bits());
            assert_eq!(
                (s.frame, s.command, s.current, s.seq),
                (g.frame, g.command, g.current, g.seq)
            );
        }
        // The same mission asked for in INT: frames 3 -> 6 and 0 -> 5,
        // degrees * 1e7 rounded.
        let got = download(&mut link, &mut store, MAVSDK, true);
        let MavMessage::MISSION_ITEM_INT(g0) = &got[0] else {
            panic!()
        };
        let MavMessage::MISSION_ITEM_INT(g1) = &got[1] else {
            panic!()
        };
        assert_eq!(g0.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
        assert_eq!(g1.frame, MavFrame::MAV_FRAME_GLOBAL_INT);
        assert_eq!(g0.x, (47.397742f32 as f64 * 1e7).round() as i32);
        assert_eq!(g1.y, -702_500_000);
        // And an INT mission asked for in float: frame 6 -> 3, degrees.
        mission_a(&mut store, &mut link);
        let got = download(&mut link, &mut store, PYMAV, false);
        let MavMessage::MISSION_ITEM(f0) = &got[0] else {
            panic!()
        };
        assert_eq!(f0.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
        assert_eq!(f0.x, 47.397742f32);
    }

    #[test]
    fn download_edge_cases() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        // Empty mission: COUNT 0 and no transfer.
        assert!(download(&mut link, &mut store, MAVSDK, true).is_empty());
        // FENCE / RALLY lists are unsupported.
        let fence = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        });
        let a = only_ack(&link.handle(0.0, MAVSDK, &fence, &mut store));
        assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_UNSUPPORTED);
        assert_eq!(a.mission_type, MavMissionType::MAV_MISSION_TYPE_FENCE);
        mission_a(&mut store, &mut link);
        // A request beyond the list: INVALID_SEQUENCE, transfer ends.
        let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 9,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        });
        assert_eq!(
            only_ack(&link.handle(0.0, MAVSDK, &req, &mut store)).mavtype,
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
        );
        assert!(!link.is_busy());
        // A download is abandoned after 5 s of silence.
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        });
        link.handle(10.0, MAVSDK, &list, &mut store);
        assert!(link.is_busy());
        // Another peer is refused meanwhile.
        assert_eq!(
            only_ack(&link.handle(11.0, PYMAV, &list, &mut store)).mavtype,
            MavMissionResult::MAV_MISSION_ERROR
        );
        assert!(link.poll(14.9).send.is_empty());
        assert!(link.is_busy());
        assert!(link.poll(15.0).send.is_empty());
        assert!(!link.is_busy());
        // The download partner may start an upload without its final ACK.
        link.handle(20.0, MAVSDK, &list, &mut store);
        let out = link.handle(20.1, MAVSDK, &count(5, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, true));
        assert!(link.is_receiving());
    }

    #[test]
    fn clear_all() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        mission_a(&mut store, &mut link);
        let clear = |t| {
            MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 0,
                mission_type: t,
            })
        };
        let out = link.handle(
            0.0,
            PYMAV,
            &clear(MavMissionType::MAV_MISSION_TYPE_FENCE),
            &mut store,
        );
        assert_eq!(
            only_ack(&out).mavtype,
            MavMissionResult::MAV_MISSION_UNSUPPORTED
        );
        assert_eq!(store.len(), 5);
        // Busy with an upload: ERROR, nothing cleared.
        link.handle(0.0, MAVSDK, &count(3, MISSION), &mut store);
        let out = link.handle(0.0, PYMAV, &clear(MISSION), &mut store);
        assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
        assert_eq!(store.len(), 5);
        link.handle(
            0.1,
            MAVSDK,
            &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
            &mut store,
        );
        assert!(!link.is_busy());
        assert_eq!(store.len(), 5);
        let out = link.handle(0.2, PYMAV, &clear(MISSION), &mut store);
        let a = only_ack(&out);
        assert_eq!(
            (a.mavtype, a.target_system, a.target_component),
            (ACCEPTED, 255, 0)
        );
        assert_eq!(out.events, vec![MissionEvent::Cleared]);
        assert!(store.is_empty());
        assert_eq!(store.opaque_id(), 0);
        assert_eq!(store.state(), MissionState::MISSION_STATE_NO_MISSION);
        let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
            panic!()
        };
        assert_eq!(mc.total, u16::MAX);
        // ALL clears too; COUNT 0 clears.
        mission_a(&mut store, &mut link);
        let out = link.handle(
            0.3,
            PYMAV,
            &clear(MavMissionType::MAV_MISSION_TYPE_ALL),
            &mut store,
        );
        assert_eq!(
            only_ack(&out).mission_type,
            MavMissionType::MAV_MISSION_TYPE_ALL
        );
        assert!(store.is_empty());
        mission_a(&mut store, &mut link);
        let out = link.handle(0.4, PYMAV, &count(0, MISSION), &mut store);
        assert_eq!(only_ack(&out).mavtype, ACCEPTED);
        assert!(store.is_empty());
    }

    #[test]
    fn set_current_message_and_command() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let set = |seq| {
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
            })
        };
        // No mission: refused with a notice, MISSION_CURRENT still sent.
        let out = link.handle(0.0, MAVSDK, &set(0), &mut store);
        assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
        assert_eq!(out.send.len(), 1);
        mission_a(&mut store, &mut link);
        let out = link.handle(0.0, MAVSDK, &set(3), &mut store);
        assert_eq!(
            out.events,
            vec![MissionEvent::SetCurrent {
                seq: 3,
                reset: false
            }]
        );
        assert_eq!(out.send[0].dest, Dest::Broadcast);
        let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
            panic!()
        };
        assert_eq!((mc.seq, mc.total, mc.mission_id), (3, 5, store.opaque_id()));
        let out = link.handle(0.0, MAVSDK, &set(5), &mut store);
        assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
        let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
            panic!()
        };
        assert_eq!(mc.seq, 3, "unchanged");
        // The command form.
        let o = do_set_mission_current(&mut store, 1.0, 0.0);
        assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(
            o.events,
            vec![MissionEvent::SetCurrent {
                seq: 1,
                reset: false
            }]
        );
        assert_eq!(store.current_seq(), 1);
        let o = do_set_mission_current(&mut store, -1.0, 1.0);
        assert_eq!(
            o.events,
            vec![MissionEvent::SetCurrent {
                seq: 1,
                reset: true
            }]
        );
        let o = do_set_mission_current(&mut store, f32::NAN, f32::NAN);
        assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
        for (p1, p2) in [
            (5.0, 0.0),
            (1.5, 0.0),
            (-2.0, 0.0),
            (f32::INFINITY, 0.0),
            (0.0, 3.0),
        ] {
            let o = do_set_mission_current(&mut store, p1, p2);
            assert_eq!(o.result, MavResult::MAV_RESULT_DENIED, "{p1} {p2}");
            assert!(o.reason.is_some() && o.events.is_empty() && o.send.is_empty());
        }
        assert_eq!(store.current_seq(), 1);
        store.clear();
        assert_eq!(
            do_set_mission_current(&mut store, 0.0, 0.0).result,
            MavResult::MAV_RESULT_DENIED
        );
    }

    #[test]
    fn fence_and_rally_uploads_are_unsupported() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        for t in [
            MavMissionType::MAV_MISSION_TYPE_FENCE,
            MavMissionType::MAV_MISSION_TYPE_RALLY,
            MavMissionType::MAV_MISSION_TYPE_ALL,
        ] {
            let a = only_ack(&link.handle(0.0, MAVSDK, &count(3, t), &mut store));
            assert_eq!(
                (a.mavtype, a.mission_type),
                (MavMissionResult::MAV_MISSION_UNSUPPORTED, t)
            );
            assert!(!link.is_busy());
        }
    }

    #[test]
    fn duplicate_counts() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let items = mavsdk_mission();
        // COUNT repeated before any item: request 0 again.
        let out = link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, false));
        let out = link.handle(0.5, MAVSDK, &count(5, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, false));
        // A COUNT from someone else: ERROR to them, ours continues.
        let out = link.handle(0.6, PYMAV, &count(2, MISSION), &mut store);
        let a = only_ack(&out);
        assert_eq!(
            (a.mavtype, a.target_system),
            (MavMissionResult::MAV_MISSION_ERROR, 255)
        );
        assert!(link.is_receiving());
        link.handle(
            0.7,
            MAVSDK,
            &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
            &mut store,
        );
        let out = link.handle(
            0.8,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[0].clone()),
            &mut store,
        );
        assert_eq!(only_request(&out), (1, true));
        // COUNT in the middle: ERROR and the upload ends.
        let out = link.handle(0.9, MAVSDK, &count(5, MISSION), &mut store);
        assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
        assert!(!link.is_busy());
        assert!(store.is_empty());
    }

    #[test]
    fn duplicated_final_item_is_acked_again() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        mission_a(&mut store, &mut link);
        let id = store.opaque_id();
        let last = mavsdk_mission()[4].clone();
        let out = link.handle(1.0, MAVSDK, &MavMessage::MISSION_ITEM_INT(last), &mut store);
        let a = only_ack(&out);
        assert_eq!((a.mavtype, a.opaque_id), (ACCEPTED, id));
        assert!(out.events.is_empty(), "no second replace");
        // A late duplicate of an earlier item is dropped silently.
        let out = link.handle(
            1.0,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(mavsdk_mission()[2].clone()),
            &mut store,
        );
        assert!(out.send.is_empty() && out.events.is_empty());
    }

    #[test]
    fn out_of_order_items() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let items = mavsdk_mission();
        link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
        link.handle(
            0.0,
            MAVSDK,
            &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
            &mut store,
        );
        // Ahead of the expected seq: re-request the expected one.
        let out = link.handle(
            0.1,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[3].clone()),
            &mut store,
        );
        assert_eq!(only_request(&out), (0, true));
        link.handle(
            0.2,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[0].clone()),
            &mut store,
        );
        link.handle(
            0.3,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[1].clone()),
            &mut store,
        );
        // Behind: a duplicate, ignored.
        let out = link.handle(
            0.4,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(items[0].clone()),
            &mut store,
        );
        assert!(out.send.is_empty());
        // A stale second UNSUPPORTED does not switch back to float: the
        // partner has sent INT items.
        let out = link.handle(
            0.5,
            MAVSDK,
            &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
            &mut store,
        );
        assert_eq!(only_request(&out), (2, true));
        for it in &items[2..] {
            link.handle(
                0.6,
                MAVSDK,
                &MavMessage::MISSION_ITEM_INT(it.clone()),
                &mut store,
            );
        }
        assert_eq!(store.len(), 5);
        // An item of the wrong mission type ends an upload with ERROR.
        link.handle(1.0, MAVSDK, &count(5, MISSION), &mut store);
        let mut f = items[0].clone();
        f.mission_type = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let out = link.handle(1.1, MAVSDK, &MavMessage::MISSION_ITEM_INT(f), &mut store);
        assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
        assert_eq!(store.len(), 5);
    }

    #[test]
    fn cancel_from_the_partner_keeps_the_old_mission() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        let a = mission_a(&mut store, &mut link);
        link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
        link.handle(
            0.1,
            MAVSDK,
            &MavMessage::MISSION_ITEM_INT(mavsdk_mission()[0].clone()),
            &mut store,
        );
        // An ACK from someone else is not the partner's cancel.
        link.handle(
            0.2,
            PYMAV,
            &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
            &mut store,
        );
        assert!(link.is_receiving());
        let out = link.handle(
            0.3,
            MAVSDK,
            &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
            &mut store,
        );
        assert!(out.send.is_empty());
        assert!(matches!(
            out.events[..],
            [MissionEvent::UploadFailed {
                result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                ..
            }]
        ));
        assert!(!link.is_busy());
        assert_eq!(store.items(), &a);
    }

    #[test]
    fn messages_for_other_vehicles_are_ignored() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        for (ts, tc) in [(2, 1), (1, 2), (255, 0), (1, 191), (3, 190)] {
            let m = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 3,
                target_system: ts,
                target_component: tc,
                mission_type: MISSION,
                opaque_id: 0,
            });
            let out = link.handle(0.0, PYMAV, &m, &mut store);
            assert!(out.send.is_empty() && out.events.is_empty(), "{ts}/{tc}");
            assert!(!link.is_busy());
        }
        for (ts, tc) in [(0, 0), (1, 0), (1, 1), (0, 190)] {
            let m = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 3,
                target_system: ts,
                target_component: tc,
                mission_type: MISSION,
                opaque_id: 0,
            });
            let mut l = MissionLink::new(V);
            assert_eq!(
                only_request(&l.handle(0.0, PYMAV, &m, &mut store)).0,
                0,
                "{ts}/{tc}"
            );
        }
        // Not a mission message at all.
        let hb = MavMessage::HEARTBEAT(Default::default());
        assert_eq!(
            link.handle(0.0, PYMAV, &hb, &mut store),
            MissionOutput::default()
        );
    }

    #[test]
    fn remembered_int_peer_still_reaches_a_float_script() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        // pymavlink ids once uploaded with the INT loop...
        let int_items = vec![wp_int(0, 47.0, 8.0, 5.0)];
        let mut c = Client {
            id: PYMAV,
            ..Client::mavsdk(int_items)
        };
        upload(&mut link, &mut store, &mut c, 0.0);
        // ...then a classic float loop with the same ids: the INT request
        // goes unanswered, the first retry is a float MISSION_REQUEST.
        let out = link.handle(1.0, PYMAV, &count(1, MISSION), &mut store);
        assert_eq!(only_request(&out), (0, true));
        assert_eq!(only_request(&link.poll(1.25)), (0, false));
        let out = link.handle(
            1.3,
            PYMAV,
            &MavMessage::MISSION_ITEM(wp_float(0, 47.5, 8.5, 5.0)),
            &mut store,
        );
        assert_eq!(only_ack(&out).mavtype, ACCEPTED);
        assert_eq!(store.items()[0].xy_f64().0, 47.5);
    }

    #[test]
    fn undecodable_items_are_answered_during_an_upload() {
        let mut store = MissionStore::default();
        let mut link = MissionLink::new(V);
        assert!(link
            .on_undecodable_item(MAVSDK, UndecodableField::Command)
            .send
            .is_empty());
        link.handle(0.0, MAVSDK, &count(2, MISSION), &mut store);
        assert!(link
            .on_undecodable_item(PYMAV, UndecodableField::Frame)
            .send
            .is_empty());
        let out = link.on_undecodable_item(MAVSDK, UndecodableField::Frame);
        assert_eq!(
            only_ack(&out).mavtype,
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
        );
        assert!(!link.is_busy());
    }

    #[test]
    fn typed_actions_of_the_mavsdk_mission() {
        let items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
        let Some(ItemAction::Waypoint {
            target:
                ItemPosition::Global {
                    relative_to_home: true,
                    ..
                },
            hold_s,
            acceptance_radius_m,
            yaw_deg,
        }) = items[0].action()
        else {
            panic!("{:?}", items[0].action())
        };
        assert_eq!(
            (hold_s, acceptance_radius_m, yaw_deg),
            (0.0, Some(3.0), None)
        );
        assert_eq!(
            items[1].action(),
            Some(ItemAction::ChangeSpeed {
                speed_type: Some(1),
                speed: SpeedChange::Set(5.0)
            })
        );
        assert_eq!(items[4].action(), Some(ItemAction::ReturnToLaunch));
        let rate = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_USER_1,
            frame: MavFrame::MAV_FRAME_MISSION,
            param1: 50.0,
            param2: 1.0,
            ..Default::default()
        });
        assert_eq!(
            rate.action(),
            Some(ItemAction::ControlRate(ControlRateRequest {
                rate_ref_hz: Some(50.0),
                mode: Some(ControlRateMode::FixedRate)
            }))
        );
        assert_eq!(
            parse_control_rate(f32::NAN, 0.0),
            Ok(ControlRateRequest {
                rate_ref_hz: None,
                mode: Some(ControlRateMode::CoRegulated)
            })
        );
        assert_eq!(
            parse_control_rate(0.5, 0.0),
            Err(ControlRateError::RateOutOfRange(0.5))
        );
        assert_eq!(
            parse_control_rate(30.0, 3.0),
            Err(ControlRateError::BadMode(3.0))
        );
        let mut wp0 = items[0];
        wp0.params[1] = 0.0; // QGC: "use the default radius"
        assert!(matches!(
            wp0.action(),
            Some(ItemAction::Waypoint {
                acceptance_radius_m: None,
                ..
            })
        ));
        let mut unsupported = items[0];
        unsupported.command = 178 + 1000;
        assert_eq!(unsupported.action(), None);
    }

    #[test]
    fn mission_store_progress_and_positions() {
        let mut store = MissionStore::new(10);
        let mut items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
        items[0].current = 0;
        items[2].current = 1;
        store.replace(items);
        assert_eq!(store.current_seq(), 2, "starts at the item flagged current");
        store.set_progress(MissionState::MISSION_STATE_ACTIVE, 1);
        let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
            panic!()
        };
        assert_eq!(
            (mc.seq, mc.total, mc.mission_state, mc.mission_mode),
            (2, 5, MissionState::MISSION_STATE_ACTIVE, 1)
        );
        assert!(store.set_current_seq(5).is_err());
        let Some(ItemPosition::Global {
            lat_deg,
            lon_deg,
            alt_m,
            relative_to_home,
        }) = store.items()[0].position()
        else {
            panic!()
        };
        assert!((lat_deg - 47.397742).abs() < 1e-9 && (lon_deg - 8.545594).abs() < 1e-9);
        assert_eq!((alt_m, relative_to_home), (10.0, true));
        assert_eq!(store.items()[1].position(), None);
        // Local NED in INT: metres * 1e4.
        let l = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
            frame: MavFrame::MAV_FRAME_LOCAL_NED,
            x: 12_500,
            y: -30_000,
            z: -2.0,
            ..Default::default()
        });
        assert_eq!(
            l.position(),
            Some(ItemPosition::LocalNed {
                north_m: 1.25,
                east_m: -3.0,
                down_m: -2.0
            })
        );
        // The opaque id depends on the content.
        let a = mission_opaque_id(&store.items()[..]);
        let mut b = (**store.items()).clone();
        b[1].params[1] = 6.0;
        assert_ne!(a, mission_opaque_id(&b));
        assert_eq!(mission_opaque_id(&[]), 0);
    }
}
