//! The FTP session state machine of one link, as PX4's `MavlinkFTP`
//! answers (`src/modules/mavlink/mavlink_ftp.cpp`; PX4 runs one per
//! MAVLink instance), over a read-only [`FileTree`]. Pure: a request, its
//! sender and the time in, the reply payloads out.
//!
//! - ListDirectory: entries `F<name>\t<size>\0` / `D<name>\0` from entry
//!   `offset` on, as many as fit; NAK EOF when asked past the last entry,
//!   NAK FileNotFound for a path that is not a directory.
//! - OpenFileRO: ACK with the file size as a u32 (NAK FileNotFound for a
//!   missing file, e.g. `@PARAM/param.pck`, which this server does not
//!   pack, so MAVProxy falls back to the parameter protocol at once).
//! - ReadFile / BurstReadFile: `size` bytes (0 = a full packet) at `offset`;
//!   a burst is up to [`BURST_PACKETS`] ACKs, `burst_complete` on the last
//!   (at the end of the file too); NAK EOF at or past the end.
//! - CalcFileCRC32: ACK with the [`super::crc32`] of the file.
//! - TerminateSession, ResetSessions as PX4; every writing opcode NAKs
//!   FileProtected, as PX4 answers a write to a path it does not let
//!   clients change (its `_validatePath`; on its read-only ROMFS the older
//!   server gave FailErrno EROFS), which MAVSDK reports as FILE_PROTECTED.
//! - A request identical to the previous one from the same sender (the
//!   client resent it because the reply was lost) gets the same replies
//!   again, as PX4 keeps its last reply.
//!
//! Sessions: one per sender (system, component), id 0 (PX4 before its
//! multi-session rewrite gave every client session 0, and MAVSDK always
//! sends 0), at most [`MAX_SESSIONS`] senders at once. A sender that opens
//! again while its session is open gets a fresh one (it has evidently lost
//! the old), and a session without a request from its sender for
//! [`SESSION_IDLE_CLOSE`] is closed, as PX4's `MavlinkFTP::send` does.

use super::files::{Entry, FileTree};
use super::payload::{err, op, Payload, MAX_DATA};
use crate::mavlink::MavId;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Most packets of one burst before `burst_complete`: 64 x 239 bytes is
/// 15 KB, well inside a socket's receive buffer, so a burst to a local
/// client is not dropped, and a client asks for the next one after a
/// single round trip.
pub const BURST_PACKETS: usize = 64;

/// Most senders with an open session at once.
pub const MAX_SESSIONS: usize = 4;

/// The id of every session this server opens.
pub const SESSION_ID: u8 = 0;

/// A session whose sender has sent nothing for this long is closed (PX4:
/// "Session was closed without activity" after 10 s).
pub const SESSION_IDLE_CLOSE: Duration = Duration::from_secs(10);

struct Session {
    owner: MavId,
    file: Arc<[u8]>,
    /// The sender's last request ([`FtpServer::handle_at`]).
    active: Option<Instant>,
}

struct LastReply {
    owner: MavId,
    request: Payload,
    replies: Vec<Payload>,
}

/// The FTP server of one link.
pub struct FtpServer {
    files: Arc<FileTree>,
    sessions: Vec<Session>,
    last: Option<LastReply>,
}

/// The reply skeleton PX4 builds from a request: seq + 1, the session
/// echoed, `req_opcode` the request's opcode, the offset echoed, no data.
fn reply_to(req: &Payload, opcode: u8) -> Payload {
    Payload {
        seq: req.seq.wrapping_add(1),
        opcode,
        req_opcode: req.opcode,
        size: 0,
        burst_complete: 0,
        data: [0; MAX_DATA],
        ..*req
    }
}

fn ack(req: &Payload) -> Payload {
    reply_to(req, op::ACK)
}

fn nak(req: &Payload, code: u8) -> Payload {
    let mut p = reply_to(req, op::NAK);
    p.set_data(&[code]);
    p
}

fn ack_u32(req: &Payload, value: u32) -> Payload {
    let mut p = ack(req);
    p.set_data(&value.to_le_bytes());
    p
}

/// Whether two requests are the same retransmitted request.
fn same_request(a: &Payload, b: &Payload) -> bool {
    a.seq == b.seq
        && a.session == b.session
        && a.opcode == b.opcode
        && a.size == b.size
        && a.offset == b.offset
        && a.used() == b.used()
}

/// Bytes a read of `size` asks for: 0 means a full packet.
fn read_len(size: u8) -> usize {
    match usize::from(size) {
        0 => MAX_DATA,
        n => n.min(MAX_DATA),
    }
}

impl FtpServer {
    /// A server of `files` with no session open.
    pub fn new(files: Arc<FileTree>) -> Self {
        FtpServer {
            files,
            sessions: Vec::new(),
            last: None,
        }
    }

    /// Number of open sessions.
    pub fn open_sessions(&self) -> usize {
        self.sessions.len()
    }

    /// [`Self::handle`] at the instant `now`: sessions idle for
    /// [`SESSION_IDLE_CLOSE`] are closed first, and the sender's session
    /// counts as active now.
    pub fn handle_at(&mut self, req: &Payload, from: MavId, now: Instant) -> Vec<Payload> {
        self.sessions.retain(|s| {
            s.active
                .is_none_or(|t| now.saturating_duration_since(t) < SESSION_IDLE_CLOSE)
        });
        let replies = self.handle(req, from);
        if let Some(s) = self.sessions.iter_mut().find(|s| s.owner == from) {
            s.active = Some(now);
        }
        replies
    }

    /// The replies to `req` from `from`, in the order to send them. ACKs
    /// and NAKs (a client's, or our own echoed back) get none.
    pub fn handle(&mut self, req: &Payload, from: MavId) -> Vec<Payload> {
        if req.opcode == op::ACK || req.opcode == op::NAK {
            return Vec::new();
        }
        if let Some(last) = &self.last {
            if last.owner == from && same_request(&last.request, req) {
                return last.replies.clone();
            }
        }
        let replies = self.answer(req, from);
        // Not a no-sessions NAK: the client's retry may find a free slot
        // (PX4 `_reply` skips caching it for the same reason).
        let busy = replies
            .first()
            .is_some_and(|p| p.opcode == op::NAK && p.data[0] == err::NO_SESSIONS_AVAILABLE);
        self.last = (!busy).then(|| LastReply {
            owner: from,
            request: *req,
            replies: replies.clone(),
        });
        replies
    }

    fn answer(&mut self, req: &Payload, from: MavId) -> Vec<Payload> {
        if usize::from(req.size) > MAX_DATA {
            return vec![nak(req, err::INVALID_DATA_SIZE)];
        }
        let one = match req.opcode {
            op::NONE => ack(req),
            op::TERMINATE_SESSION => self.terminate(req, from),
            op::RESET_SESSIONS => {
                self.sessions.clear();
                ack(req)
            }
            op::LIST_DIRECTORY => self.list(req),
            op::OPEN_FILE_RO => self.open(req, from),
            op::READ_FILE => self.read(req, from),
            op::BURST_READ_FILE => return self.burst(req, from),
            op::CALC_FILE_CRC32 => match self.files.file(&req.path()) {
                Some(bytes) => ack_u32(req, super::crc32::crc32(&bytes)),
                None => nak(req, err::FILE_NOT_FOUND),
            },
            op::CREATE_FILE
            | op::WRITE_FILE
            | op::REMOVE_FILE
            | op::CREATE_DIRECTORY
            | op::REMOVE_DIRECTORY
            | op::OPEN_FILE_WO
            | op::TRUNCATE_FILE
            | op::RENAME => nak(req, err::FILE_PROTECTED),
            _ => nak(req, err::UNKNOWN_COMMAND),
        };
        vec![one]
    }

    fn session(&self, req: &Payload, from: MavId) -> Option<&Session> {
        (req.session == SESSION_ID)
            .then(|| self.sessions.iter().find(|s| s.owner == from))
            .flatten()
    }

    fn terminate(&mut self, req: &Payload, from: MavId) -> Payload {
        if self.session(req, from).is_none() {
            return nak(req, err::INVALID_SESSION);
        }
        self.sessions.retain(|s| s.owner != from);
        ack(req)
    }

    fn open(&mut self, req: &Payload, from: MavId) -> Payload {
        let Some(file) = self.files.file(&req.path()) else {
            return nak(req, err::FILE_NOT_FOUND);
        };
        self.sessions.retain(|s| s.owner != from);
        if self.sessions.len() >= MAX_SESSIONS {
            return nak(req, err::NO_SESSIONS_AVAILABLE);
        }
        let size = u32::try_from(file.len()).unwrap_or(u32::MAX);
        self.sessions.push(Session {
            owner: from,
            file,
            active: None,
        });
        let mut p = ack_u32(req, size);
        p.session = SESSION_ID;
        p
    }

    fn read(&self, req: &Payload, from: MavId) -> Payload {
        let Some(s) = self.session(req, from) else {
            return nak(req, err::INVALID_SESSION);
        };
        let start = req.offset as usize;
        if start >= s.file.len() {
            return nak(req, err::EOF);
        }
        let end = (start + read_len(req.size)).min(s.file.len());
        let mut p = ack(req);
        p.set_data(&s.file[start..end]);
        p
    }

    fn burst(&self, req: &Payload, from: MavId) -> Vec<Payload> {
        let Some(s) = self.session(req, from) else {
            return vec![nak(req, err::INVALID_SESSION)];
        };
        let file = &s.file;
        let start = req.offset as usize;
        if start >= file.len() {
            return vec![nak(req, err::EOF)];
        }
        let chunk = read_len(req.size);
        let mut out: Vec<Payload> = file[start..]
            .chunks(chunk)
            .take(BURST_PACKETS)
            .enumerate()
            .map(|(i, data)| {
                let mut p = ack(req);
                p.seq = req.seq.wrapping_add(1).wrapping_add(i as u16);
                p.offset = req.offset + (i * chunk) as u32;
                p.set_data(data);
                p
            })
            .collect();
        if let Some(last) = out.last_mut() {
            last.burst_complete = 1;
        }
        out
    }

    fn list(&self, req: &Payload) -> Payload {
        let Some(entries) = self.files.list(&req.path()) else {
            return nak(req, err::FILE_NOT_FOUND);
        };
        let skip = req.offset as usize;
        if skip > 0 && skip >= entries.len() {
            return nak(req, err::EOF);
        }
        let mut data = Vec::with_capacity(MAX_DATA);
        for e in entries.iter().skip(skip).map(Entry::encode) {
            if data.len() + e.len() > MAX_DATA {
                break;
            }
            data.extend_from_slice(&e);
        }
        let mut p = ack(req);
        p.set_data(&data);
        p
    }
}
