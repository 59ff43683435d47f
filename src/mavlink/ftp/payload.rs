//! The FILE_TRANSFER_PROTOCOL payload (MAVLink FTP spec, PX4
//! `mavlink_ftp.h` `PayloadHeader`): seq u16, session u8, opcode u8, size
//! u8, req_opcode u8, burst_complete u8, padding u8, offset u32 (all little
//! endian), then up to [`MAX_DATA`] bytes of data.

/// Length of the payload array of FILE_TRANSFER_PROTOCOL.
pub const PAYLOAD_LEN: usize = 251;
/// Bytes before the data.
pub const HEADER_LEN: usize = 12;
/// Most data bytes one message carries (PX4 `kMaxDataLength`).
pub const MAX_DATA: usize = PAYLOAD_LEN - HEADER_LEN;

/// Opcodes (MAVLink `MAV_FTP_OPCODE`).
pub mod op {
    /// Ignored by the server (PX4 ACKs it).
    pub const NONE: u8 = 0;
    /// End the session named in the header.
    pub const TERMINATE_SESSION: u8 = 1;
    /// End every session.
    pub const RESET_SESSIONS: u8 = 2;
    /// List a directory from entry `offset` on.
    pub const LIST_DIRECTORY: u8 = 3;
    /// Open a file for reading; the ACK carries its size.
    pub const OPEN_FILE_RO: u8 = 4;
    /// Read `size` bytes at `offset` of the session's file.
    pub const READ_FILE: u8 = 5;
    /// Create a file for writing.
    pub const CREATE_FILE: u8 = 6;
    /// Write to the session's file.
    pub const WRITE_FILE: u8 = 7;
    /// Remove a file.
    pub const REMOVE_FILE: u8 = 8;
    /// Create a directory.
    pub const CREATE_DIRECTORY: u8 = 9;
    /// Remove a directory.
    pub const REMOVE_DIRECTORY: u8 = 10;
    /// Open a file for writing.
    pub const OPEN_FILE_WO: u8 = 11;
    /// Truncate a file.
    pub const TRUNCATE_FILE: u8 = 12;
    /// Rename a file or directory.
    pub const RENAME: u8 = 13;
    /// CRC32 of a file.
    pub const CALC_FILE_CRC32: u8 = 14;
    /// Stream the session's file from `offset` as a burst of ACKs.
    pub const BURST_READ_FILE: u8 = 15;
    /// Positive answer.
    pub const ACK: u8 = 128;
    /// Negative answer: data[0] is the error code.
    pub const NAK: u8 = 129;
}

/// NAK error codes (MAVLink `MAV_FTP_ERR`).
pub mod err {
    /// Unspecified failure.
    pub const FAIL: u8 = 1;
    /// Failure with an errno in data[1].
    pub const FAIL_ERRNO: u8 = 2;
    /// The header's `size` is larger than [`super::MAX_DATA`].
    pub const INVALID_DATA_SIZE: u8 = 3;
    /// No such open session.
    pub const INVALID_SESSION: u8 = 4;
    /// Every session is in use.
    pub const NO_SESSIONS_AVAILABLE: u8 = 5;
    /// Read or list past the end.
    pub const EOF: u8 = 6;
    /// Not an opcode this server knows.
    pub const UNKNOWN_COMMAND: u8 = 7;
    /// The path exists already.
    pub const FILE_EXISTS: u8 = 8;
    /// The path may not be written.
    pub const FILE_PROTECTED: u8 = 9;
    /// No such file or directory.
    pub const FILE_NOT_FOUND: u8 = 10;
}

/// One payload, decoded. Every byte pattern decodes (a `size` beyond
/// [`MAX_DATA`] is kept as sent, for the server to refuse).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Payload {
    /// Sequence number: a reply carries the request's + 1.
    pub seq: u16,
    /// Session id.
    pub session: u8,
    /// Opcode ([`op`]).
    pub opcode: u8,
    /// Number of data bytes used.
    pub size: u8,
    /// In a reply: the opcode of the request.
    pub req_opcode: u8,
    /// In a burst: 1 on the last packet.
    pub burst_complete: u8,
    /// File offset, or directory entry index for a listing.
    pub offset: u32,
    /// Data bytes (only the first `size` mean anything).
    pub data: [u8; MAX_DATA],
}

impl Payload {
    /// An empty payload with `opcode`.
    pub fn new(opcode: u8) -> Self {
        Payload {
            seq: 0,
            session: 0,
            opcode,
            size: 0,
            req_opcode: 0,
            burst_complete: 0,
            offset: 0,
            data: [0; MAX_DATA],
        }
    }

    /// Decode the wire bytes.
    pub fn parse(bytes: &[u8; PAYLOAD_LEN]) -> Self {
        let mut data = [0u8; MAX_DATA];
        data.copy_from_slice(&bytes[HEADER_LEN..]);
        Payload {
            seq: u16::from_le_bytes([bytes[0], bytes[1]]),
            session: bytes[2],
            opcode: bytes[3],
            size: bytes[4],
            req_opcode: bytes[5],
            burst_complete: bytes[6],
            offset: u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
            data,
        }
    }

    /// Encode to wire bytes (data beyond `size` zeroed, so MAVLink 2 can
    /// trim the trailing zeros).
    pub fn to_bytes(&self) -> [u8; PAYLOAD_LEN] {
        let mut out = [0u8; PAYLOAD_LEN];
        out[0..2].copy_from_slice(&self.seq.to_le_bytes());
        out[2] = self.session;
        out[3] = self.opcode;
        out[4] = self.size;
        out[5] = self.req_opcode;
        out[6] = self.burst_complete;
        out[8..12].copy_from_slice(&self.offset.to_le_bytes());
        let n = self.used().len();
        out[HEADER_LEN..HEADER_LEN + n].copy_from_slice(self.used());
        out
    }

    /// The data bytes in use (at most [`MAX_DATA`]).
    pub fn used(&self) -> &[u8] {
        &self.data[..usize::from(self.size).min(MAX_DATA)]
    }

    /// Set the data to `bytes` (truncated to [`MAX_DATA`]).
    pub fn set_data(&mut self, bytes: &[u8]) {
        let n = bytes.len().min(MAX_DATA);
        self.data = [0; MAX_DATA];
        self.data[..n].copy_from_slice(&bytes[..n]);
        self.size = n as u8;
    }

    /// The data as a path: up to the first NUL within `size` (clients
    /// differ on whether `size` counts the NUL), invalid UTF-8 replaced.
    pub fn path(&self) -> String {
        super::super::decode_char_array(self.used())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_layout() {
        let mut p = Payload::new(op::READ_FILE);
        p.seq = 0x1234;
        p.session = 2;
        p.offset = 0xA0B0C0D0;
        p.req_opcode = 9;
        p.burst_complete = 1;
        p.set_data(b"abc");
        let b = p.to_bytes();
        // Byte positions of the spec's header table.
        assert_eq!(
            &b[..12],
            &[0x34, 0x12, 2, 5, 3, 9, 1, 0, 0xD0, 0xC0, 0xB0, 0xA0]
        );
        assert_eq!(&b[12..16], b"abc\0");
        assert_eq!(Payload::parse(&b), p);
    }

    #[test]
    fn paths_stop_at_nul_and_size() {
        let mut p = Payload::new(op::OPEN_FILE_RO);
        p.set_data(b"/etc/x\0garbage");
        assert_eq!(p.path(), "/etc/x");
        // A size that leaves the NUL out (pymavlink) reads the same.
        p.size = 6;
        assert_eq!(p.path(), "/etc/x");
        // A size larger than the data area is clamped, never a panic.
        p.size = 255;
        assert_eq!(p.used().len(), MAX_DATA);
    }
}
