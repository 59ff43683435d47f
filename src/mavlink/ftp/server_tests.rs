//! Tests of the FTP server against hand-built requests, checked against
//! the spec's byte layout and the bytes the tests put in the tree.

use super::payload::{err, op, Payload, MAX_DATA, PAYLOAD_LEN};
use super::server::{FtpServer, BURST_PACKETS, MAX_SESSIONS, SESSION_IDLE_CLOSE};
use super::{reply, FileTree};
use crate::mavlink::dialect::*;
use crate::mavlink::MavId;
use proptest::prelude::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

const GCS: MavId = MavId::new(255, 190);

/// A file whose every byte differs from its neighbours' (a misplaced chunk
/// shows).
fn pattern(len: usize) -> Vec<u8> {
    (0..len).map(|i| (i * 31 % 251) as u8).collect()
}

fn server(files: FileTree) -> FtpServer {
    FtpServer::new(Arc::new(files))
}

fn request(seq: u16, opcode: u8, offset: u32, data: &[u8]) -> Payload {
    let mut p = Payload::new(opcode);
    p.seq = seq;
    p.offset = offset;
    p.set_data(data);
    p
}

fn one(replies: Vec<Payload>) -> Payload {
    assert_eq!(replies.len(), 1, "{replies:?}");
    replies[0]
}

fn nak_code(p: &Payload) -> u8 {
    assert_eq!(p.opcode, op::NAK, "{p:?}");
    p.data[0]
}

fn open(s: &mut FtpServer, seq: u16, path: &str) -> u32 {
    let r = one(s.handle(&request(seq, op::OPEN_FILE_RO, 0, path.as_bytes()), GCS));
    assert_eq!(
        (r.opcode, r.req_opcode, r.size),
        (op::ACK, op::OPEN_FILE_RO, 4)
    );
    u32::from_le_bytes([r.data[0], r.data[1], r.data[2], r.data[3]])
}

#[test]
fn directory_listing_pages_through_every_entry_then_eof() {
    // 40 files with 20-character names: about ten entries fit a packet.
    let names: Vec<String> = (0..40).map(|i| format!("parameter_file_{i:05}")).collect();
    let mut tree = FileTree::new().with_file("d/sub/x", vec![1]);
    for (i, n) in names.iter().enumerate() {
        tree = tree.with_file(&format!("d/{n}"), vec![0; i]);
    }
    let mut s = server(tree);
    let mut got: Vec<String> = Vec::new();
    let mut seq = 0;
    let mut pages = 0;
    loop {
        let r = one(s.handle(
            &request(seq, op::LIST_DIRECTORY, got.len() as u32, b"/d\0"),
            GCS,
        ));
        assert_eq!(r.seq, seq + 1);
        seq += 2;
        if r.opcode == op::NAK {
            assert_eq!(r.data[0], err::EOF);
            break;
        }
        pages += 1;
        assert!(usize::from(r.size) <= MAX_DATA);
        let text = &r.data[..usize::from(r.size)];
        assert_eq!(text.last(), Some(&0), "every entry ends with a NUL");
        for e in text[..text.len() - 1].split(|&b| b == 0) {
            got.push(String::from_utf8(e.to_vec()).expect("ASCII entries"));
        }
        assert!(pages < 20, "the listing never ends");
    }
    let mut want = vec!["Dsub".to_string()];
    want.extend(names.iter().enumerate().map(|(i, n)| format!("F{n}\t{i}")));
    assert_eq!(got, want);
    assert!(pages >= 4, "{pages} pages: 41 entries do not fit fewer");
    // A missing directory, and a file named as one.
    let r = one(s.handle(&request(90, op::LIST_DIRECTORY, 0, b"/nope"), GCS));
    assert_eq!(nak_code(&r), err::FILE_NOT_FOUND);
    let r = one(s.handle(&request(91, op::LIST_DIRECTORY, 0, b"d/sub/x"), GCS));
    assert_eq!(nak_code(&r), err::FILE_NOT_FOUND);
    // An empty root lists as an empty ACK (PX4: EOF only past entry 0).
    let r = one(server(FileTree::new()).handle(&request(1, op::LIST_DIRECTORY, 0, b"/"), GCS));
    assert_eq!((r.opcode, r.size), (op::ACK, 0));
}

#[test]
fn reads_cross_chunk_boundaries_and_end_with_eof() {
    let bytes = pattern(1000);
    let mut s = server(FileTree::new().with_file("f.bin", bytes.clone()));
    assert_eq!(open(&mut s, 1, "/f.bin"), 1000);
    // Full packets (size 0 = as much as fits) until the end.
    let mut got = Vec::new();
    let mut seq = 2;
    while got.len() < bytes.len() {
        let r = one(s.handle(&request(seq, op::READ_FILE, got.len() as u32, &[]), GCS));
        assert_eq!(
            (r.opcode, r.req_opcode, r.offset),
            (op::ACK, op::READ_FILE, got.len() as u32)
        );
        got.extend_from_slice(r.used());
        seq += 1;
    }
    assert_eq!(got, bytes);
    // A read that straddles the 239-byte packet boundary gets exactly
    // the bytes asked for.
    let mut req = request(50, op::READ_FILE, 230, &[]);
    req.size = 20;
    let r = one(s.handle(&req, GCS));
    assert_eq!(r.used(), &bytes[230..250]);
    // The last partial packet, then EOF at and past the end.
    let r = one(s.handle(&request(51, op::READ_FILE, 956, &[]), GCS));
    assert_eq!(r.used(), &bytes[956..]);
    for offset in [1000, 5000, u32::MAX] {
        let r = one(s.handle(&request(52, op::READ_FILE, offset, &[]), GCS));
        assert_eq!(nak_code(&r), err::EOF);
    }
}

#[test]
fn burst_sends_consecutive_acks_with_burst_complete_on_the_last() {
    let len = BURST_PACKETS * MAX_DATA + 100;
    let bytes = pattern(len);
    let mut s = server(FileTree::new().with_file("big", bytes.clone()));
    open(&mut s, 1, "big");
    let first = s.handle(&request(10, op::BURST_READ_FILE, 0, &[]), GCS);
    assert_eq!(first.len(), BURST_PACKETS);
    for (i, p) in first.iter().enumerate() {
        assert_eq!(p.seq, 11 + i as u16, "consecutive sequence numbers");
        assert_eq!((p.opcode, p.req_opcode), (op::ACK, op::BURST_READ_FILE));
        assert_eq!(p.offset as usize, i * MAX_DATA);
        assert_eq!(p.burst_complete, u8::from(i == BURST_PACKETS - 1));
    }
    let next = (BURST_PACKETS * MAX_DATA) as u32;
    let second = s.handle(&request(80, op::BURST_READ_FILE, next, &[]), GCS);
    assert_eq!(second.len(), 1);
    assert_eq!((second[0].size, second[0].burst_complete), (100, 1));
    let got: Vec<u8> = first
        .iter()
        .chain(&second)
        .flat_map(|p| p.used().to_vec())
        .collect();
    assert_eq!(got, bytes);
    let r = one(s.handle(&request(90, op::BURST_READ_FILE, len as u32, &[]), GCS));
    assert_eq!(
        (nak_code(&r), r.req_opcode),
        (err::EOF, op::BURST_READ_FILE)
    );
}

#[test]
fn crc32_of_a_file_is_the_mavlink_ftp_crc() {
    let mut s = server(FileTree::new().with_file("check", b"123456789".to_vec()));
    let r = one(s.handle(&request(3, op::CALC_FILE_CRC32, 0, b"/check\0"), GCS));
    assert_eq!((r.opcode, r.size), (op::ACK, 4));
    // The zero-start, non-inverted CRC32 check value (see crc32.rs).
    assert_eq!(r.used(), &0x2DFD_2D88u32.to_le_bytes());
    let r = one(s.handle(&request(4, op::CALC_FILE_CRC32, 0, b"/nothing"), GCS));
    assert_eq!(nak_code(&r), err::FILE_NOT_FOUND);
}

#[test]
fn sessions_belong_to_their_sender() {
    let mut s = server(FileTree::new().with_file("a", pattern(10)));
    let r = one(s.handle(&request(1, op::READ_FILE, 0, &[]), GCS));
    assert_eq!(nak_code(&r), err::INVALID_SESSION, "nothing is open");
    let r = one(s.handle(&request(1, op::OPEN_FILE_RO, 0, b"@PARAM/param.pck"), GCS));
    assert_eq!(
        nak_code(&r),
        err::FILE_NOT_FOUND,
        "PX4's parameter file is not packed"
    );
    // MAVProxy's `param fetch` asks for it with defaults.
    let mavproxy = request(1, op::OPEN_FILE_RO, 0, b"@PARAM/param.pck?withdefaults=1\0");
    assert_eq!(
        nak_code(&one(s.handle(&mavproxy, GCS))),
        err::FILE_NOT_FOUND
    );
    open(&mut s, 2, "a");
    let other = MavId::new(245, 1);
    let r = one(s.handle(&request(3, op::READ_FILE, 0, &[]), other));
    assert_eq!(
        nak_code(&r),
        err::INVALID_SESSION,
        "another sender's session"
    );
    let mut wrong_id = request(4, op::READ_FILE, 0, &[]);
    wrong_id.session = 3;
    assert_eq!(
        nak_code(&one(s.handle(&wrong_id, GCS))),
        err::INVALID_SESSION
    );
    let r = one(s.handle(&request(5, op::TERMINATE_SESSION, 0, &[]), GCS));
    assert_eq!((r.opcode, r.req_opcode), (op::ACK, op::TERMINATE_SESSION));
    let r = one(s.handle(&request(6, op::TERMINATE_SESSION, 0, &[]), GCS));
    assert_eq!(nak_code(&r), err::INVALID_SESSION);
    // Every slot taken: the next sender is told, and its retry is answered
    // afresh (not from the cache) once a slot frees.
    for sys in 0..MAX_SESSIONS as u8 {
        let r = one(s.handle(
            &request(7, op::OPEN_FILE_RO, 0, b"a"),
            MavId::new(100 + sys, 1),
        ));
        assert_eq!(r.opcode, op::ACK);
    }
    let late = MavId::new(200, 1);
    let busy = request(8, op::OPEN_FILE_RO, 0, b"a");
    assert_eq!(
        nak_code(&one(s.handle(&busy, late))),
        err::NO_SESSIONS_AVAILABLE
    );
    one(s.handle(&request(9, op::RESET_SESSIONS, 0, &[]), GCS));
    assert_eq!(s.open_sessions(), 0);
    assert_eq!(one(s.handle(&busy, late)).opcode, op::ACK);
}

#[test]
fn idle_sessions_are_closed_after_ten_seconds() {
    let mut s = server(FileTree::new().with_file("a", pattern(10)));
    let t0 = Instant::now();
    let other = MavId::new(245, 1);
    let at = |secs: u64| t0 + Duration::from_secs(secs);
    let r = one(s.handle_at(&request(1, op::OPEN_FILE_RO, 0, b"a"), GCS, t0));
    assert_eq!(r.opcode, op::ACK);
    one(s.handle_at(&request(1, op::OPEN_FILE_RO, 0, b"a"), other, t0));
    // Activity keeps GCS's session: a read at 9 s, another at 18 s.
    let read = |seq| request(seq, op::READ_FILE, 0, &[]);
    assert_eq!(one(s.handle_at(&read(2), GCS, at(9))).opcode, op::ACK);
    assert_eq!(one(s.handle_at(&read(3), GCS, at(18))).opcode, op::ACK);
    assert_eq!(
        s.open_sessions(),
        1,
        "the other sender's session, idle 18 s, is closed"
    );
    assert_eq!(SESSION_IDLE_CLOSE, Duration::from_secs(10));
    let r = one(s.handle_at(&read(4), GCS, at(28)));
    assert_eq!(nak_code(&r), err::INVALID_SESSION, "idle for exactly 10 s");
}

#[test]
fn a_retransmitted_request_gets_the_same_answer() {
    let mut s = server(FileTree::new().with_file("a", pattern(600)));
    open(&mut s, 1, "a");
    let burst = request(2, op::BURST_READ_FILE, 0, &[]);
    let first = s.handle(&burst, GCS);
    assert_eq!(s.handle(&burst, GCS), first);
    // A terminate whose ACK was lost: the resent one is ACKed again (not
    // NAKed InvalidSession, which a fresh answer would give).
    let term = request(3, op::TERMINATE_SESSION, 0, &[]);
    let ack = s.handle(&term, GCS);
    assert_eq!(ack[0].opcode, op::ACK);
    assert_eq!(s.handle(&term, GCS), ack);
    // MAVSDK restarts its sequence at 0 for every transfer: the same Open
    // after other requests opens a new session.
    open(&mut s, 0, "a");
    one(s.handle(&request(5, op::TERMINATE_SESSION, 0, &[]), GCS));
    open(&mut s, 0, "a");
    assert_eq!(
        one(s.handle(&request(1, op::READ_FILE, 0, &[]), GCS)).opcode,
        op::ACK
    );
}

#[test]
fn writes_are_refused_as_protected() {
    let mut s = server(FileTree::new().with_file("a", pattern(5)));
    for opcode in [
        op::CREATE_FILE,
        op::WRITE_FILE,
        op::REMOVE_FILE,
        op::CREATE_DIRECTORY,
        op::REMOVE_DIRECTORY,
        op::OPEN_FILE_WO,
        op::TRUNCATE_FILE,
        op::RENAME,
    ] {
        let r = one(s.handle(&request(u16::from(opcode), opcode, 0, b"a"), GCS));
        // MAV_FTP_ERR_FILEPROTECTED.
        assert_eq!(
            (r.opcode, r.req_opcode, r.used()),
            (op::NAK, opcode, &[9u8][..])
        );
    }
    let r = one(s.handle(&request(40, 77, 0, &[]), GCS));
    assert_eq!(nak_code(&r), 7, "MAV_FTP_ERR_UNKNOWNCOMMAND");
    assert!(s.handle(&request(41, op::ACK, 0, &[]), GCS).is_empty());
    assert!(s.handle(&request(42, op::NAK, 0, &[]), GCS).is_empty());
    let mut oversized = request(43, op::OPEN_FILE_RO, 0, b"a");
    oversized.size = 240;
    assert_eq!(
        nak_code(&one(s.handle(&oversized, GCS))),
        err::INVALID_DATA_SIZE
    );
    // Sequence numbers wrap.
    assert_eq!(
        one(s.handle(&request(u16::MAX, op::NONE, 0, &[]), GCS)).seq,
        0
    );
}

#[test]
fn messages_addressed_elsewhere_get_no_reply() {
    let mut s = server(FileTree::new().with_file("a", pattern(5)));
    let msg = |system, component| FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: system,
        target_component: component,
        payload: request(1, op::OPEN_FILE_RO, 0, b"a").to_bytes(),
    };
    assert!(reply(&mut s, &msg(9, 1), GCS, 1, Instant::now()).is_empty());
    assert!(reply(&mut s, &msg(1, 100), GCS, 1, Instant::now()).is_empty());
    assert!(
        reply(&mut s, &msg(1, 1), MavId::new(1, 1), 1, Instant::now()).is_empty(),
        "our own echo"
    );
    match reply(&mut s, &msg(0, 0), GCS, 1, Instant::now()).as_slice() {
        [MavMessage::FILE_TRANSFER_PROTOCOL(r)] => {
            assert_eq!((r.target_system, r.target_component), (255, 190));
            assert_eq!(r.payload[3], op::ACK);
        }
        r => panic!("{r:?}"),
    }
}

proptest! {
    /// Any 251 bytes, in any order of requests: never a panic, at most one
    /// burst of replies, every reply's size within the data area.
    #[test]
    fn arbitrary_payloads_never_panic(
        frames in proptest::collection::vec(proptest::collection::vec(any::<u8>(), PAYLOAD_LEN), 1..20)
    ) {
        let mut s = server(FileTree::new().with_file("a", pattern(3000)).with_file("d/b", pattern(7)));
        for f in frames {
            let mut bytes = [0u8; PAYLOAD_LEN];
            bytes.copy_from_slice(&f);
            let replies = s.handle(&Payload::parse(&bytes), GCS);
            prop_assert!(replies.len() <= BURST_PACKETS);
            for r in &replies {
                prop_assert!(usize::from(r.size) <= MAX_DATA);
            }
        }
    }
}
