//! AUTOPILOT_VERSION: the PX4 release and capabilities `coreg serve`
//! answers with.

use super::super::dialect::*;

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
/// SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET, MAVLINK2, the fence
/// and rally mission types and FTP (read-only: listings, reads and the
/// component metadata files, [`crate::mavlink::ftp`]). `flight_custom_version` names
/// coreg (PX4 puts its git hash there); `uid` and `uid2` are derived from
/// the system id.
#[allow(deprecated)]
pub fn autopilot_version(sysid: u8) -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FTP;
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
