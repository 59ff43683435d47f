//! Hostile and odd input: messages for other vehicles, raw payloads the
//! dialect cannot decode (unknown frames, commands, mission types).

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;
use ::mavlink::Message;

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

/// The payload of `msg` as it travels (MAVLink 2, trailing zeros cut).
fn wire_payload(msg: &MavMessage) -> (u32, Vec<u8>) {
    let mut buf = [0u8; 255];
    let n = msg.ser(::mavlink::MavlinkVersion::V2, &mut buf);
    (msg.message_id(), buf[..n].to_vec())
}

/// Feed an item given as raw payload bytes the way the daemon does: decoded
/// by rust-mavlink if it can, else through `handle_undecodable`.
fn feed_raw(
    link: &mut MissionLink,
    store: &mut MissionStore,
    from: MavId,
    msg_id: u32,
    payload: &[u8],
) -> (MissionOutput, bool) {
    match MavMessage::parse(::mavlink::MavlinkVersion::V2, msg_id, payload) {
        Ok(msg) => (link.handle(0.1, from, &msg, store), true),
        Err(_) => (
            link.handle_undecodable(0.1, from, msg_id, payload, store),
            false,
        ),
    }
}

/// Item `seq` of a two-item upload in the INT or float encoding.
fn item_payload(seq: u16, int: bool) -> (u32, Vec<u8>) {
    let d = wp_int(seq, 47.3977, 8.5456, 10.0);
    if int {
        wire_payload(&item_msg(&d))
    } else {
        wire_payload(&MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            param1: d.param1,
            param2: d.param2,
            param3: d.param3,
            param4: d.param4,
            x: 47.3977,
            y: 8.5456,
            z: d.z,
            seq,
            command: d.command,
            target_system: 1,
            target_component: 0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            current: d.current,
            autocontinue: 1,
            mission_type: MISSION,
        }))
    }
}

/// Zero-extend a MAVLink 2 payload to the item's 38 bytes for patching.
fn full(mut p: Vec<u8>) -> Vec<u8> {
    p.resize(38, 0);
    p
}

#[test]
fn raw_items_parse_like_decoded_ones() {
    for int in [true, false] {
        let (id, p) = item_payload(1, int);
        let msg = MavMessage::parse(::mavlink::MavlinkVersion::V2, id, &p).unwrap();
        let want = match &msg {
            MavMessage::MISSION_ITEM_INT(d) => MissionItem::from_int(d),
            MavMessage::MISSION_ITEM(d) => MissionItem::from_float(d),
            m => panic!("{m:?}"),
        };
        let raw = RawItem::parse(id, &p).unwrap();
        assert_eq!(raw.item, want);
        assert_eq!(raw.is_int, int);
        assert_eq!(
            (raw.target_system, raw.target_component),
            (1, u8::from(int))
        );
        // Truncated (MAVLink 2 drops trailing zeros) and over-long payloads.
        assert_eq!(RawItem::parse(id, &full(p.clone())).unwrap().item, want);
        let mut long = full(p);
        long.extend([0xff; 40]);
        assert_eq!(RawItem::parse(id, &long).unwrap().item, want);
    }
    assert!(RawItem::parse(76, &[1, 2, 3]).is_none());
    let empty = RawItem::parse(MSG_ID_MISSION_ITEM_INT, &[]).unwrap();
    assert_eq!(
        (empty.item.seq, empty.item.frame, empty.item.command),
        (0, 0, 0)
    );
}

/// Every frame value that is not a supported MAV_FRAME (7..=255: frames of
/// the dialect the vehicle does not fly, and values rust-mavlink cannot
/// decode at all), in both encodings, on a position item and on a DO item,
/// is answered UNSUPPORTED_FRAME and leaves the active mission as it was.
#[test]
fn unknown_frames_are_unsupported_frame_in_both_encodings() {
    let mut decodable = 0;
    let mut undecodable = 0;
    for int in [true, false] {
        for do_item in [false, true] {
            for frame in 7u8..=255 {
                let mut store = MissionStore::default();
                let mut link = MissionLink::new(V);
                let old = mission_a(&mut store, &mut link);
                link.handle(0.0, PYMAV, &count(2, MISSION), &mut store);
                let (id, p0) = item_payload(0, int);
                let (out, _) = feed_raw(&mut link, &mut store, PYMAV, id, &p0);
                assert_eq!(only_request(&out).0, 1);
                let (id, p1) = item_payload(1, int);
                let mut p1 = full(p1);
                p1[34] = frame;
                if do_item {
                    p1[30..32].copy_from_slice(&cmd::DO_CHANGE_SPEED.to_le_bytes());
                }
                let (out, decoded) = feed_raw(&mut link, &mut store, PYMAV, id, &p1);
                if decoded {
                    decodable += 1;
                } else {
                    undecodable += 1;
                }
                let ack = only_ack(&out);
                assert_eq!(
                    ack.mavtype,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                    "frame {frame}, int {int}, do {do_item}, decoded {decoded}"
                );
                assert_eq!((ack.target_system, ack.target_component), (255, 0));
                assert!(out.events.iter().any(|e| matches!(
                    e,
                    MissionEvent::UploadFailed {
                        result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                        ..
                    }
                )));
                assert!(!link.is_busy());
                assert_eq!(store.items(), &old);
            }
        }
    }
    // Both paths were exercised: frames of the dialect and raw values.
    assert!(
        decodable >= 4 * 10 && undecodable >= 4 * 200,
        "{decodable} / {undecodable}"
    );
}

#[test]
fn undecodable_commands_and_mission_types_get_their_codes() {
    type Patch = fn(&mut Vec<u8>);
    let cases: [(&str, Patch, MavMissionResult); 4] = [
        (
            "unknown command",
            |p| p[30..32].copy_from_slice(&50_000u16.to_le_bytes()),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
        // Frame first, as PX4 checks it first.
        (
            "unknown frame and command",
            |p| {
                p[30..32].copy_from_slice(&50_000u16.to_le_bytes());
                p[34] = 200;
            },
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        (
            "unknown mission type",
            |p| p[37] = 9,
            MavMissionResult::MAV_MISSION_ERROR,
        ),
        (
            "a dialect command PX4 refuses in a mission (LOITER_TURNS)",
            |p| p[30..32].copy_from_slice(&18u16.to_le_bytes()),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
    ];
    for int in [true, false] {
        for (what, patch, code) in cases {
            let mut store = MissionStore::default();
            let mut link = MissionLink::new(V);
            let old = mission_a(&mut store, &mut link);
            link.handle(0.0, MAVSDK, &count(2, MISSION), &mut store);
            let (id, p) = item_payload(0, int);
            let mut p = full(p);
            patch(&mut p);
            let (out, _) = feed_raw(&mut link, &mut store, MAVSDK, id, &p);
            assert_eq!(only_ack(&out).mavtype, code, "{what}, int {int}");
            assert_eq!(store.items(), &old);
            assert!(!link.is_busy());
        }
    }
}

#[test]
fn undecodable_items_follow_the_target_and_transfer_rules() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let (id, p) = item_payload(0, true);
    let mut bad = full(p);
    bad[34] = 200;
    // Outside an upload: ERROR, as for a decoded stray item.
    let out = link.handle_undecodable(0.0, MAVSDK, id, &bad, &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    link.handle(0.0, MAVSDK, &count(2, MISSION), &mut store);
    // For another vehicle: ignored, the upload goes on.
    let mut other = bad.clone();
    other[32] = 7;
    assert_eq!(
        link.handle_undecodable(0.0, MAVSDK, id, &other, &mut store),
        MissionOutput::default()
    );
    // From another partner: ERROR to it, the upload goes on.
    let out = link.handle_undecodable(0.0, PYMAV, id, &bad, &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert!(link.is_receiving());
    // Other message ids produce nothing.
    assert_eq!(
        link.handle_undecodable(0.0, MAVSDK, 76, &bad, &mut store),
        MissionOutput::default()
    );
    let out = link.handle_undecodable(0.0, MAVSDK, id, &bad, &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
    );
    assert!(store.is_empty());
}
