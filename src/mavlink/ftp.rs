//! MAVLink FTP (FILE_TRANSFER_PROTOCOL), the refusing server: `coreg serve`
//! keeps no files, so every request is answered at once, as PX4's
//! `MavlinkFTP` answers a request it cannot serve. Clients that try FTP
//! first (MAVProxy's parameter fetch tries `@PARAM/param.pck`, QGC and
//! MAVSDK component metadata) then fall back immediately instead of
//! waiting for their timeouts.
//!
//! Payload layout (MAVLink FTP spec): seq u16, session u8, opcode u8, size
//! u8, req_opcode u8, burst_complete u8, padding u8, offset u32, data[239].

use super::dialect::*;
use super::MavId;

/// Opcodes (MAVLink FTP `Opcode`).
pub mod op {
    pub const TERMINATE_SESSION: u8 = 1;
    pub const RESET_SESSIONS: u8 = 2;
    pub const LIST_DIRECTORY: u8 = 3;
    pub const OPEN_FILE_RO: u8 = 4;
    pub const READ_FILE: u8 = 5;
    pub const CREATE_FILE: u8 = 6;
    pub const WRITE_FILE: u8 = 7;
    pub const REMOVE_FILE: u8 = 8;
    pub const CREATE_DIRECTORY: u8 = 9;
    pub const REMOVE_DIRECTORY: u8 = 10;
    pub const OPEN_FILE_WO: u8 = 11;
    pub const TRUNCATE_FILE: u8 = 12;
    pub const RENAME: u8 = 13;
    pub const CALC_FILE_CRC32: u8 = 14;
    pub const BURST_READ_FILE: u8 = 15;
    pub const ACK: u8 = 128;
    pub const NAK: u8 = 129;
}

/// NAK error codes (MAVLink FTP `ErrorCode`).
pub mod err {
    pub const FAIL: u8 = 1;
    pub const INVALID_SESSION: u8 = 4;
    pub const UNKNOWN_COMMAND: u8 = 9;
    pub const FILE_NOT_FOUND: u8 = 10;
}

/// What the refusing server answers to `opcode`: ACK for the session
/// resets (nothing is open, so there is nothing to end), NAK FileNotFound
/// for anything that names a path to read or list, NAK InvalidSession for
/// reads and writes of a session (none is ever opened), NAK Fail for
/// creating or changing files (read-only), NAK UnknownCommand otherwise.
pub fn answer(opcode: u8) -> (u8, Option<u8>) {
    match opcode {
        op::TERMINATE_SESSION | op::RESET_SESSIONS => (op::ACK, None),
        op::LIST_DIRECTORY | op::OPEN_FILE_RO | op::CALC_FILE_CRC32 => {
            (op::NAK, Some(err::FILE_NOT_FOUND))
        }
        op::READ_FILE | op::WRITE_FILE | op::BURST_READ_FILE => {
            (op::NAK, Some(err::INVALID_SESSION))
        }
        op::CREATE_FILE
        | op::REMOVE_FILE
        | op::CREATE_DIRECTORY
        | op::REMOVE_DIRECTORY
        | op::OPEN_FILE_WO
        | op::TRUNCATE_FILE
        | op::RENAME => (op::NAK, Some(err::FAIL)),
        _ => (op::NAK, Some(err::UNKNOWN_COMMAND)),
    }
}

/// The reply to a FILE_TRANSFER_PROTOCOL request addressed to `sysid`
/// (or broadcast), to the sender: sequence + 1, the session echoed,
/// req_opcode the request's opcode, and for a NAK the error code as its one
/// data byte. ACKs and NAKs from the other side get no reply.
pub fn reply(d: &FILE_TRANSFER_PROTOCOL_DATA, from: MavId, sysid: u8) -> Option<MavMessage> {
    if !(d.target_system == 0 || d.target_system == sysid) {
        return None;
    }
    let p = &d.payload;
    let opcode = p[3];
    if opcode == op::ACK || opcode == op::NAK {
        return None;
    }
    let seq = u16::from_le_bytes([p[0], p[1]]).wrapping_add(1);
    let (code, error) = answer(opcode);
    let mut out = [0u8; 251];
    out[0..2].copy_from_slice(&seq.to_le_bytes());
    out[2] = p[2];
    out[3] = code;
    out[5] = opcode;
    if let Some(e) = error {
        out[4] = 1;
        out[12] = e;
    }
    Some(MavMessage::FILE_TRANSFER_PROTOCOL(
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: from.system,
            target_component: from.component,
            payload: out,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(seq: u16, opcode: u8, target: u8) -> FILE_TRANSFER_PROTOCOL_DATA {
        let mut payload = [0u8; 251];
        payload[0..2].copy_from_slice(&seq.to_le_bytes());
        payload[2] = 3;
        payload[3] = opcode;
        let name = b"@PARAM/param.pck";
        payload[4] = name.len() as u8;
        payload[12..12 + name.len()].copy_from_slice(name);
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: target,
            target_component: 1,
            payload,
        }
    }

    fn reply_of(r: Option<MavMessage>) -> (u16, u8, u8, u8, u8, u8, u8) {
        match r {
            Some(MavMessage::FILE_TRANSFER_PROTOCOL(d)) => {
                let p = d.payload;
                (
                    u16::from_le_bytes([p[0], p[1]]),
                    p[2],
                    p[3],
                    p[4],
                    p[5],
                    p[12],
                    d.target_system,
                )
            }
            r => panic!("{r:?}"),
        }
    }

    #[test]
    fn open_of_the_parameter_file_is_refused_with_file_not_found() {
        let gcs = MavId::new(255, 190);
        let r = reply_of(reply(&request(7, op::OPEN_FILE_RO, 1), gcs, 1));
        assert_eq!(
            r,
            (8, 3, op::NAK, 1, op::OPEN_FILE_RO, err::FILE_NOT_FOUND, 255)
        );
        // Sequence numbers wrap.
        let r = reply_of(reply(&request(u16::MAX, op::LIST_DIRECTORY, 0), gcs, 1));
        assert_eq!((r.0, r.2, r.5), (0, op::NAK, err::FILE_NOT_FOUND));
        let r = reply_of(reply(&request(1, op::RESET_SESSIONS, 1), gcs, 1));
        assert_eq!((r.2, r.3), (op::ACK, 0));
        let r = reply_of(reply(&request(1, op::BURST_READ_FILE, 1), gcs, 1));
        assert_eq!(r.5, err::INVALID_SESSION);
        let r = reply_of(reply(&request(1, 77, 1), gcs, 1));
        assert_eq!(r.5, err::UNKNOWN_COMMAND);
    }

    #[test]
    fn other_targets_and_acks_get_no_reply() {
        let gcs = MavId::new(255, 190);
        assert!(reply(&request(1, op::OPEN_FILE_RO, 9), gcs, 1).is_none());
        assert!(reply(&request(1, op::ACK, 1), gcs, 1).is_none());
        assert!(reply(&request(1, op::NAK, 1), gcs, 1).is_none());
    }
}
