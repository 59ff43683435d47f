//! MAVLink FTP (FILE_TRANSFER_PROTOCOL), read-only, as PX4's `MavlinkFTP`
//! answers it (`src/modules/mavlink/mavlink_ftp.cpp`): directory listings,
//! reads and burst reads, CRC32, sessions, over an in-memory file tree
//! (the component metadata files of [`super::metadata`]). Writes are
//! refused as on PX4's read-only ROMFS.
//!
//! Each link owns one [`FtpServer`] (PX4 has one per MAVLink instance); the
//! link's reader task answers FTP requests itself, on the network runtime,
//! so downloads never reach the flight thread.

pub mod crc32;
pub mod files;
pub mod payload;
pub mod server;
#[cfg(test)]
mod server_tests;

pub use files::FileTree;
pub use payload::{err, op, Payload};
pub use server::FtpServer;

use super::dialect::*;
use super::MavId;

/// The replies to a FILE_TRANSFER_PROTOCOL message from `from` received at
/// `now`, if it is addressed to this vehicle (`sysid`, or broadcast) and
/// its autopilot component (1, or broadcast), each addressed back to the
/// sender.
pub fn reply(
    server: &mut FtpServer,
    d: &FILE_TRANSFER_PROTOCOL_DATA,
    from: MavId,
    sysid: u8,
    now: std::time::Instant,
) -> Vec<MavMessage> {
    let for_us = (d.target_system == 0 || d.target_system == sysid)
        && (d.target_component == 0 || d.target_component == MavId::VEHICLE.component);
    if !for_us || from == MavId::new(sysid, MavId::VEHICLE.component) {
        return Vec::new();
    }
    server
        .handle_at(&Payload::parse(&d.payload), from, now)
        .iter()
        .map(|p| {
            MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
                target_network: 0,
                target_system: from.system,
                target_component: from.component,
                payload: p.to_bytes(),
            })
        })
        .collect()
}
