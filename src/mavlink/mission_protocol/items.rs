//! Mission items: the protocol-neutral [`MissionItem`], its conversion from
//! and to MISSION_ITEM(_INT), the opaque mission id, validation with the
//! specific MAV_MISSION_RESULT, and the typed [`ItemAction`] the autopilot flies.

use super::super::dialect::{
    MavCmd, MavFrame, MavMissionResult, MavMissionType, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
};
use super::super::MavId;
use super::{cmd, frame, RATE_REF_MAX_HZ, RATE_REF_MIN_HZ};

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

pub(super) fn is_integer(v: f32) -> bool {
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

/// A MISSION_ITEM (39) or MISSION_ITEM_INT (73) read straight from its
/// payload, for items rust-mavlink refuses to decode because a field holds
/// an enum value it does not know (a MAV_FRAME or MAV_CMD from a newer
/// dialect, a mission type). The item keeps the raw numbers, so
/// [`validate_item`] answers it exactly as it answers a decoded one
/// (UNSUPPORTED_FRAME for the frame, UNSUPPORTED for the command).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawItem {
    /// The item, fields as on the wire.
    pub item: MissionItem,
    /// target_system.
    pub target_system: u8,
    /// target_component.
    pub target_component: u8,
    /// True for MISSION_ITEM_INT.
    pub is_int: bool,
}

/// MAVLink message ids of the two item messages.
pub const MSG_ID_MISSION_ITEM: u32 = 39;
/// See [`MSG_ID_MISSION_ITEM`].
pub const MSG_ID_MISSION_ITEM_INT: u32 = 73;

impl RawItem {
    /// Parse the payload of message `msg_id` (39 or 73; `None` for any other
    /// id). MAVLink 2 truncates trailing zero bytes, so a short payload is
    /// zero-extended, as the spec requires; bytes past the 38 of the message
    /// are ignored. Never panics.
    pub fn parse(msg_id: u32, payload: &[u8]) -> Option<RawItem> {
        let is_int = match msg_id {
            MSG_ID_MISSION_ITEM => false,
            MSG_ID_MISSION_ITEM_INT => true,
            _ => return None,
        };
        // Wire order (largest fields first): param1..4 f32, x, y (i32 or
        // f32), z f32, seq u16, command u16, target_system, target_component,
        // frame, current, autocontinue, mission_type (extension).
        let mut p = [0u8; 38];
        let n = payload.len().min(p.len());
        p[..n].copy_from_slice(&payload[..n]);
        let word = |i: usize| [p[i], p[i + 1], p[i + 2], p[i + 3]];
        let f = |i: usize| f32::from_le_bytes(word(i));
        let xy = if is_int {
            Coords::Int {
                x: i32::from_le_bytes(word(16)),
                y: i32::from_le_bytes(word(20)),
            }
        } else {
            Coords::Float { x: f(16), y: f(20) }
        };
        Some(RawItem {
            item: MissionItem {
                seq: u16::from_le_bytes([p[28], p[29]]),
                frame: p[34],
                command: u16::from_le_bytes([p[30], p[31]]),
                current: p[35],
                autocontinue: p[36],
                params: [f(0), f(4), f(8), f(12)],
                xy,
                z: f(24),
                mission_type: p[37],
            },
            target_system: p[32],
            target_component: p[33],
            is_int,
        })
    }
}
