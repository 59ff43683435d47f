//! Property test of the mission-protocol state machine: random sequences of
//! well-formed but hostile mission messages (random targets, senders, seqs,
//! counts, NaN/inf fields, unsupported frames and commands, stray ACKs,
//! time jumps) never panic, replies only go to the sender, and the active
//! mission is only ever replaced by a complete, valid upload: exactly the
//! items one sender sent after its last MISSION_COUNT, seq 0..n-1, each
//! passing `validate_item`. Items also arrive as raw payloads with random
//! frame, command and mission-type bytes, fed as the daemon feeds them:
//! decoded by rust-mavlink when it can, else through
//! `MissionLink::handle_undecodable`.

#![allow(deprecated)] // the float MISSION_ITEM / MISSION_REQUEST are what pymavlink sends

use std::collections::HashMap;

use coreg::mavlink::dialect::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA,
    MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
    MISSION_SET_CURRENT_DATA,
};
use coreg::mavlink::mission_protocol::{
    validate_item, MissionEvent, MissionItem, MissionLink, MissionStore, RawItem,
};
use coreg::mavlink::{Dest, MavId};
use mavlink::Message;
use proptest::prelude::*;

const SENDERS: [MavId; 3] = [MavId::new(245, 190), MavId::new(255, 0), MavId::new(1, 1)];

fn hostile_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -200.0f32..200.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => any::<f32>(),
        2 => Just(0.0f32),
    ]
}

fn target() -> impl Strategy<Value = (u8, u8)> {
    prop_oneof![
        6 => Just((1u8, 1u8)),
        1 => Just((0, 0)),
        1 => Just((1, 0)),
        1 => Just((1, 190)),
        1 => (any::<u8>(), any::<u8>()),
    ]
}

fn mission_type() -> impl Strategy<Value = MavMissionType> {
    prop_oneof![
        8 => Just(MavMissionType::MAV_MISSION_TYPE_MISSION),
        1 => Just(MavMissionType::MAV_MISSION_TYPE_FENCE),
        1 => Just(MavMissionType::MAV_MISSION_TYPE_RALLY),
        1 => Just(MavMissionType::MAV_MISSION_TYPE_ALL),
    ]
}

fn seq() -> impl Strategy<Value = u16> {
    prop_oneof![8 => 0u16..4, 1 => any::<u16>()]
}

fn count() -> impl Strategy<Value = u16> {
    prop_oneof![6 => 0u16..4, 1 => Just(2000u16), 1 => Just(2001u16), 1 => any::<u16>()]
}

fn command() -> impl Strategy<Value = MavCmd> {
    prop_oneof![
        6 => Just(MavCmd::MAV_CMD_NAV_WAYPOINT),
        1 => Just(MavCmd::MAV_CMD_NAV_TAKEOFF),
        1 => Just(MavCmd::MAV_CMD_NAV_LAND),
        1 => Just(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH),
        1 => Just(MavCmd::MAV_CMD_NAV_DELAY),
        1 => Just(MavCmd::MAV_CMD_DO_CHANGE_SPEED),
        1 => Just(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT),
        1 => Just(MavCmd::MAV_CMD_USER_1),
        1 => Just(MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW),
        1 => Just(MavCmd::MAV_CMD_NAV_LOITER_UNLIM),
    ]
}

fn frame() -> impl Strategy<Value = MavFrame> {
    prop_oneof![
        6 => Just(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
        2 => Just(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT),
        1 => Just(MavFrame::MAV_FRAME_GLOBAL),
        1 => Just(MavFrame::MAV_FRAME_MISSION),
        1 => Just(MavFrame::MAV_FRAME_LOCAL_ENU),
        1 => Just(MavFrame::MAV_FRAME_LOCAL_NED),
        1 => Just(MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT),
        1 => Just(MavFrame::MAV_FRAME_BODY_FRD),
    ]
}

/// A plausible item: valid more often than not, so complete uploads happen.
fn item_fields() -> impl Strategy<Value = ([f32; 4], i32, i32, f32, MavCmd, MavFrame, u8)> {
    let p = prop_oneof![6 => Just(0.0f32), 2 => hostile_f32()];
    let xy = prop_oneof![
        6 => -900_000_000i32..900_000_000,
        1 => any::<i32>(),
    ];
    let z = prop_oneof![6 => 0.0f32..50.0, 1 => hostile_f32()];
    (
        [p.clone(), p.clone(), p.clone(), p],
        xy.clone(),
        xy,
        z,
        command(),
        frame(),
        0u8..2,
    )
}

fn message() -> impl Strategy<Value = MavMessage> {
    prop_oneof![
        3 => (count(), target(), mission_type()).prop_map(|(n, (ts, tc), mt)| {
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA { count: n, target_system: ts, target_component: tc, mission_type: mt, opaque_id: 0 })
        }),
        8 => (seq(), target(), item_fields(), prop_oneof![9 => Just(MavMissionType::MAV_MISSION_TYPE_MISSION), 1 => mission_type()])
            .prop_map(|(s, (ts, tc), (p, x, y, z, c, f, cur), mt)| {
                MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    param1: p[0], param2: p[1], param3: p[2], param4: p[3], x, y, z, seq: s, command: c,
                    target_system: ts, target_component: tc, frame: f, current: cur, autocontinue: 1, mission_type: mt,
                })
            }),
        4 => (seq(), target(), item_fields()).prop_map(|(s, (ts, tc), (p, x, y, z, c, f, cur))| {
            MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                param1: p[0], param2: p[1], param3: p[2], param4: p[3],
                x: x as f32 * 1e-7, y: y as f32 * 1e-7, z, seq: s, command: c,
                target_system: ts, target_component: tc, frame: f, current: cur, autocontinue: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            })
        }),
        2 => (any::<u8>(), target(), mission_type()).prop_map(|(r, (ts, tc), mt)| {
            let mavtype = match r % 16 {
                0 => MavMissionResult::MAV_MISSION_ACCEPTED,
                3 => MavMissionResult::MAV_MISSION_UNSUPPORTED,
                15 => MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                1 => MavMissionResult::MAV_MISSION_ERROR,
                _ => MavMissionResult::MAV_MISSION_UNSUPPORTED,
            };
            MavMessage::MISSION_ACK(MISSION_ACK_DATA { target_system: ts, target_component: tc, mavtype, mission_type: mt, opaque_id: 0 })
        }),
        1 => (seq(), target(), mission_type(), any::<bool>()).prop_map(|(s, (ts, tc), mt, int)| {
            if int {
                MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA { seq: s, target_system: ts, target_component: tc, mission_type: mt })
            } else {
                MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA { seq: s, target_system: ts, target_component: tc, mission_type: mt })
            }
        }),
        1 => (target(), mission_type()).prop_map(|((ts, tc), mt)| {
            MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA { target_system: ts, target_component: tc, mission_type: mt })
        }),
        1 => (target(), mission_type()).prop_map(|((ts, tc), mt)| {
            MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA { target_system: ts, target_component: tc, mission_type: mt })
        }),
        1 => (seq(), target()).prop_map(|(s, (ts, tc))| {
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA { seq: s, target_system: ts, target_component: tc })
        }),
        1 => Just(MavMessage::HEARTBEAT(Default::default())),
    ]
}

#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // test data, built once per case
enum Op {
    Msg(usize, MavMessage),
    /// An item as a raw payload (message id 39 or 73).
    Raw(usize, u32, Vec<u8>),
    Poll,
}

/// A plausible item as raw payload bytes with one of the enum bytes
/// (command, frame, mission type) replaced by a random value, often one
/// rust-mavlink cannot decode.
fn raw_item() -> impl Strategy<Value = Op> {
    (
        0usize..SENDERS.len(),
        any::<bool>(),
        seq(),
        item_fields(),
        prop_oneof![Just(30usize), Just(31), Just(34), Just(37)],
        any::<u8>(),
    )
        .prop_map(|(s, int, sq, (p, x, y, z, c, f, cur), at, byte)| {
            let msg = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                param1: p[0],
                param2: p[1],
                param3: p[2],
                param4: p[3],
                x,
                y,
                z,
                seq: sq,
                command: c,
                target_system: 1,
                target_component: 1,
                frame: f,
                current: cur,
                autocontinue: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
            let mut buf = [0u8; 255];
            let n = msg.ser(mavlink::MavlinkVersion::V2, &mut buf);
            let mut payload = buf[..n].to_vec();
            payload.resize(38, 0);
            if !int {
                // Same layout; x/y as float degrees.
                payload[16..20].copy_from_slice(&(x as f32 * 1e-7).to_le_bytes());
                payload[20..24].copy_from_slice(&(y as f32 * 1e-7).to_le_bytes());
            }
            payload[at] = byte;
            Op::Raw(s, if int { 73 } else { 39 }, payload)
        })
}

/// A well-formed upload (COUNT then items 0..n-1, valid waypoints in one
/// encoding), sent without waiting for requests, to be interleaved with the
/// random traffic so that complete uploads actually happen.
fn burst() -> impl Strategy<Value = Vec<Op>> {
    (
        0usize..SENDERS.len(),
        any::<bool>(),
        proptest::collection::vec(
            (
                -900_000_000i32..900_000_000,
                -1_800_000_000i32..1_800_000_000,
                0.0f32..100.0,
            ),
            1..6,
        ),
    )
        .prop_map(|(s, int, wps)| {
            let n = wps.len() as u16;
            let mut ops = vec![Op::Msg(
                s,
                MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: n,
                    target_system: 1,
                    target_component: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                    opaque_id: 0,
                }),
            )];
            for (i, (x, y, z)) in wps.into_iter().enumerate() {
                let m = if int {
                    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                        x,
                        y,
                        z,
                        seq: i as u16,
                        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                        target_system: 1,
                        target_component: 1,
                        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                        autocontinue: 1,
                        ..Default::default()
                    })
                } else {
                    MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                        x: x as f32 * 1e-7,
                        y: y as f32 * 1e-7,
                        z,
                        seq: i as u16,
                        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                        target_system: 1,
                        target_component: 0,
                        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                        autocontinue: 1,
                        ..Default::default()
                    })
                };
                ops.push(Op::Msg(s, m));
            }
            ops
        })
}

fn op() -> impl Strategy<Value = Vec<(Op, f64)>> {
    let dt = prop_oneof![8 => 0.0f64..0.3, 1 => 0.3f64..6.0, 1 => Just(0.0)];
    prop_oneof![
        12 => (
            prop_oneof![6 => (0usize..SENDERS.len(), message()).prop_map(|(s, m)| Op::Msg(s, m)), 1 => Just(Op::Poll)],
            dt,
        )
            .prop_map(|o| vec![o]),
        1 => burst().prop_map(|ops| ops.into_iter().map(|o| (o, 0.01)).collect()),
        2 => (raw_item(), 0.0f64..0.3).prop_map(|o| vec![o]),
    ]
}

fn for_us(ts: u8, tc: u8) -> bool {
    (ts == 1 || ts == 0) && (tc == 1 || tc == 0 || tc == 190)
}

fn target_of(m: &MavMessage) -> Option<(u8, u8)> {
    use coreg::mavlink::dialect::MavMessage as M;
    match m {
        M::MISSION_COUNT(d) => Some((d.target_system, d.target_component)),
        M::MISSION_ITEM_INT(d) => Some((d.target_system, d.target_component)),
        M::MISSION_ITEM(d) => Some((d.target_system, d.target_component)),
        M::MISSION_ACK(d) => Some((d.target_system, d.target_component)),
        M::MISSION_REQUEST(d) => Some((d.target_system, d.target_component)),
        M::MISSION_REQUEST_INT(d) => Some((d.target_system, d.target_component)),
        M::MISSION_REQUEST_LIST(d) => Some((d.target_system, d.target_component)),
        M::MISSION_CLEAR_ALL(d) => Some((d.target_system, d.target_component)),
        M::MISSION_SET_CURRENT(d) => Some((d.target_system, d.target_component)),
        _ => None,
    }
}

/// What each sender sent since its last MISSION_COUNT: (count, items by seq).
#[derive(Default, Clone)]
struct Sent {
    count: Option<u16>,
    items: HashMap<u16, Vec<MissionItem>>,
}

/// Run one random sequence; returns how many times the mission was replaced.
fn check(ops: Vec<Vec<(Op, f64)>>) -> Result<usize, TestCaseError> {
    let mut replacements = 0;
    let mut store = MissionStore::new(2000);
    let mut link = MissionLink::new(MavId::VEHICLE);
    let mut sent: Vec<Sent> = vec![Sent::default(); SENDERS.len()];
    let mut now = 0.0f64;
    for (op, dt) in ops.into_iter().flatten() {
        now += dt;
        let before = store.items().clone();
        let (out, from, msg) = match &op {
            Op::Poll => (link.poll(now), None, None),
            Op::Raw(s, id, payload) => {
                let raw = RawItem::parse(*id, payload).expect("an item id");
                let for_vehicle = for_us(raw.target_system, raw.target_component);
                if for_vehicle {
                    sent[*s]
                        .items
                        .entry(raw.item.seq)
                        .or_default()
                        .push(raw.item);
                }
                let out = match MavMessage::parse(mavlink::MavlinkVersion::V2, *id, payload) {
                    Ok(m) => {
                        // Decoded: the same item as the raw reading.
                        let decoded = match &m {
                            MavMessage::MISSION_ITEM_INT(d) => MissionItem::from_int(d),
                            MavMessage::MISSION_ITEM(d) => MissionItem::from_float(d),
                            other => return Err(TestCaseError::fail(format!("{other:?}"))),
                        };
                        prop_assert_eq!(decoded, raw.item);
                        link.handle(now, SENDERS[*s], &m, &mut store)
                    }
                    Err(_) => {
                        let out =
                            link.handle_undecodable(now, SENDERS[*s], *id, payload, &mut store);
                        prop_assert!(
                            !out.events
                                .iter()
                                .any(|e| matches!(e, MissionEvent::MissionReplaced { .. })),
                            "an undecodable item completed an upload"
                        );
                        if !for_vehicle {
                            prop_assert!(out.send.is_empty() && out.events.is_empty());
                        }
                        out
                    }
                };
                (out, Some(SENDERS[*s]), None)
            }
            Op::Msg(s, m) => {
                if let Some((ts, tc)) = target_of(m) {
                    if for_us(ts, tc) {
                        let rec = &mut sent[*s];
                        match m {
                            MavMessage::MISSION_COUNT(d)
                                if d.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION =>
                            {
                                *rec = Sent {
                                    count: Some(d.count),
                                    items: HashMap::new(),
                                };
                            }
                            MavMessage::MISSION_ITEM_INT(d) => rec
                                .items
                                .entry(d.seq)
                                .or_default()
                                .push(MissionItem::from_int(d)),
                            MavMessage::MISSION_ITEM(d) => rec
                                .items
                                .entry(d.seq)
                                .or_default()
                                .push(MissionItem::from_float(d)),
                            _ => {}
                        }
                    }
                }
                (
                    link.handle(now, SENDERS[*s], m, &mut store),
                    Some(SENDERS[*s]),
                    Some(m),
                )
            }
        };
        // Messages not for us produce nothing and change nothing.
        if let Some(m) = msg {
            let ignored = target_of(m).is_none_or(|(ts, tc)| !for_us(ts, tc));
            if ignored {
                prop_assert!(
                    out.send.is_empty() && out.events.is_empty(),
                    "{m:?} -> {out:?}"
                );
            }
        }
        // Replies from handle() go to the sender only; MISSION_CURRENT is a broadcast.
        for o in &out.send {
            match (&o.msg, o.dest, from) {
                (MavMessage::MISSION_CURRENT(_), Dest::Broadcast, _) => {}
                (_, Dest::Peer(p), Some(f)) => prop_assert_eq!(p, f),
                (_, Dest::Peer(_), None) => {} // poll(): to the transfer partner
                (m, d, _) => prop_assert!(false, "unexpected {:?} to {:?}", m, d),
            }
        }
        let replaced = out
            .events
            .iter()
            .any(|e| matches!(e, MissionEvent::MissionReplaced { .. }));
        let cleared = out
            .events
            .iter()
            .any(|e| matches!(e, MissionEvent::Cleared));
        if !replaced && !cleared {
            prop_assert_eq!(store.items(), &before, "mission changed without an event");
        }
        if cleared {
            prop_assert!(store.is_empty());
        }
        if replaced {
            replacements += 1;
            let from_idx = SENDERS
                .iter()
                .position(|s| Some(*s) == from)
                .expect("replaced by a message");
            let rec = &sent[from_idx];
            let n = rec.count.expect("an upload starts with MISSION_COUNT");
            prop_assert_eq!(store.len(), n as usize);
            prop_assert!(store.len() <= store.capacity());
            for (i, it) in store.items().iter().enumerate() {
                prop_assert_eq!(it.seq as usize, i);
                prop_assert!(
                    validate_item(it, n).is_ok(),
                    "invalid item committed: {:?}",
                    it
                );
                // Flown commands have a typed action; stored ones (camera,
                // gimbal, markers) are kept without one.
                let effect =
                    coreg::mavlink::mission_protocol::catalog::lookup(it.command).map(|e| e.effect);
                prop_assert!(
                    it.action().is_some()
                        || effect
                            == Some(coreg::mavlink::mission_protocol::catalog::Effect::Stored),
                    "a committed flown item has a typed action: {:?}",
                    it
                );
                let copies = rec.items.get(&it.seq).cloned().unwrap_or_default();
                prop_assert!(
                    copies.contains(it),
                    "item {} was not sent by the partner after its COUNT",
                    i
                );
            }
            prop_assert_eq!(
                store.opaque_id(),
                coreg::mavlink::mission_protocol::mission_opaque_id(store.items())
            );
        }
    }
    // However the traffic went, 6 s of silence leaves the link idle.
    let _ = link.poll(now + 6.0);
    prop_assert!(!link.is_busy());
    Ok(replacements)
}

#[test]
fn hostile_mission_traffic() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 400,
        ..ProptestConfig::default()
    });
    let replaced = AtomicUsize::new(0);
    let result = runner.run(&proptest::collection::vec(op(), 1..80), |ops| {
        replaced.fetch_add(check(ops)?, Ordering::Relaxed);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // The generator must reach the interesting path: complete, valid
    // uploads that replace the mission (not only rejections).
    let n = replaced.load(Ordering::Relaxed);
    assert!(n >= 100, "only {n} replacements in 400 random sequences");
}

/// A lossy link as a deterministic scenario: every third message from the
/// vehicle is dropped; the client re-sends its last message after 0.5 s of
/// silence, as MAVSDK does. The upload either
/// completes with exactly the sent items or fails, and the old mission stays.
#[test]
fn lossy_upload_completes_or_keeps_the_old_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(MavId::VEHICLE);
    let gcs = MavId::new(245, 190);
    let items: Vec<MISSION_ITEM_INT_DATA> = (0..50u16)
        .map(|s| MISSION_ITEM_INT_DATA {
            param2: 1.0,
            param4: f32::NAN,
            x: 473_977_420 + s as i32 * 100,
            y: 85_455_940,
            z: 10.0,
            seq: s,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: u8::from(s == 0),
            autocontinue: 1,
            ..Default::default()
        })
        .collect();
    let mut now = 0.0;
    let mut inbox = vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })];
    let mut n_out = 0usize;
    let mut accepted = false;
    // MAVSDK re-sends its last message after 0.5 s without an answer.
    let mut last_sent = inbox[0].clone();
    let mut last_heard = 0.0;
    while now < 30.0 && !accepted {
        if inbox.is_empty() && now - last_heard > 0.5 {
            inbox.push(last_sent.clone());
            last_heard = now;
        }
        let mut outs = Vec::new();
        for m in inbox.drain(..) {
            last_sent = m.clone();
            outs.extend(link.handle(now, gcs, &m, &mut store).send);
        }
        now += 0.05;
        outs.extend(link.poll(now).send);
        for o in outs {
            n_out += 1;
            if n_out % 3 == 0 {
                continue; // lost
            }
            last_heard = now;
            match o.msg {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    inbox.push(MavMessage::MISSION_ITEM_INT(items[r.seq as usize].clone()))
                }
                MavMessage::MISSION_REQUEST(_) => {
                    inbox.push(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                        target_system: 1,
                        target_component: 1,
                        mavtype: MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                        opaque_id: 0,
                    }))
                }
                MavMessage::MISSION_ACK(a) => {
                    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
                    accepted = true;
                }
                m => panic!("unexpected {m:?}"),
            }
        }
    }
    assert!(
        accepted,
        "the upload completes through 33 % loss with retries"
    );
    let want: Vec<MissionItem> = items.iter().map(MissionItem::from_int).collect();
    assert_eq!(**store.items(), want);
}
