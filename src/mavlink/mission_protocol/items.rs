//! Mission items: the protocol-neutral [`MissionItem`], its conversion from
//! and to MISSION_ITEM(_INT), the opaque mission id, and the raw parse of an
//! item rust-mavlink cannot decode. Validation is in `validate`, the typed
//! action the autopilot flies in `action`.

use super::super::dialect::{
    MavCmd, MavFrame, MavMissionType, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
};
use super::super::MavId;
use super::frame;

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
    /// core's world frame: x east, y north, z up).
    LocalEnu {
        /// East, m.
        east_m: f64,
        /// North, m.
        north_m: f64,
        /// Up, m.
        up_m: f64,
    },
}

pub(super) fn is_global(frame: u8) -> bool {
    matches!(
        frame,
        frame::GLOBAL
            | frame::GLOBAL_RELATIVE_ALT
            | frame::GLOBAL_INT
            | frame::GLOBAL_RELATIVE_ALT_INT
    )
}

pub(super) fn is_local(frame: u8) -> bool {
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
    /// frame is not GLOBAL_RELATIVE_ALT_INT (MAVSDK `mission_impl.cpp`).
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

/// MAV_CMD for a stored command. Only catalogued commands are stored, so the
/// fallback is never reached in practice; it keeps the encoder total.
fn mav_cmd(c: u16) -> MavCmd {
    super::catalog::lookup(c)
        .map(|e| e.mav)
        .unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT)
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
