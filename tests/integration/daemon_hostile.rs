//! Hostile input against `coreg serve` in-process: garbage and truncated
//! frames, well-formed nonsense while a mission flies, items whose frame the
//! dialect cannot decode, and the hand-built ACK on a signed link.

// MISSION_REQUEST and the *_INT frames are deprecated in the XML but are what
// PX4 and MAVSDK still speak.
#![allow(deprecated)]

use super::common::gcs::Gcs;
use coreg::daemon::{self, ServeConfig};
use coreg::mavlink::dialect::*;
use coreg::mavlink::link::{Inbound, LinkCounters};
use coreg::model::Params;
use mavlink::MavlinkVersion;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

use super::common::mission::{download, key, key_of, upload, wp_int};
use super::daemon_scenarios::param_id;

#[test]
fn hostile_frames_do_not_stop_the_vehicle() {
    let mut g = Gcs::start(5.0);
    let mut x: u64 = 0x2545F4914F6CDD1D;
    for len in [0usize, 1, 7, 40, 280, 600] {
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if x % 5 == 0 {
                    0xfd
                } else {
                    (x >> 11) as u8
                }
            })
            .collect();
        g.send_raw(&bytes);
    }
    // NaN everywhere and a huge mission count.
    let n = f32::NAN;
    let _ = g.command(MavCmd::MAV_CMD_DO_REPOSITION, [n; 7]);
    g.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 60000,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    let ack = g
        .wait(3.0, |m| matches!(m, MavMessage::MISSION_ACK(_)))
        .unwrap();
    let MavMessage::MISSION_ACK(a) = ack else {
        unreachable!()
    };
    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_NO_SPACE);
    // Still alive and answering.
    assert!(g
        .wait(3.0, |m| matches!(m, MavMessage::HEARTBEAT(_)))
        .is_some());
    g.arm();
}

/// Hostile but well-formed traffic while a mission flies: commands for other
/// vehicles, NaN and infinite parameters, unknown MAV_CMDs, huge and
/// out-of-order mission transfers, unknown parameter names, NaN setpoints.
/// The vehicle must keep answering and the mission must still complete.
#[test]
fn hostile_messages_while_a_mission_flies() {
    let mut g = Gcs::start(8.0);
    let items: Vec<MavMessage> = (0..3)
        .map(|i| wp_int(i, 2.0 * i as f64, 1.0, 3.0))
        .collect();
    assert_eq!(
        upload(&mut g, &items, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    let n = f32::NAN;
    g.arm();
    g.accept(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
    let mut x: u64 = 0xDEADBEEFCAFEF00D;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let weird = [
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        f32::MAX,
        -1e30,
        0.0,
        -1.0,
        1e9,
    ];
    let cmds = [
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_DO_SET_HOME,
    ];
    let end = Instant::now() + Duration::from_secs(3);
    let mut sent = 0;
    while Instant::now() < end {
        let r = rnd();
        let w = |k: u64| weird[(k % weird.len() as u64) as usize];
        let msg = match r % 6 {
            // A flight command for another system: must be ignored.
            0 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: w(r >> 8),
                param2: w(r >> 12),
                param7: w(r >> 16),
                command: cmds[((r >> 20) % cmds.len() as u64) as usize],
                target_system: 2 + (r >> 24) as u8 % 200,
                target_component: 1,
                ..Default::default()
            }),
            // Harmless commands for us with hostile values.
            1 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: w(r >> 8),
                param2: w(r >> 12),
                command: [
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    MavCmd::MAV_CMD_REQUEST_MESSAGE,
                    MavCmd::MAV_CMD_DO_SET_SERVO,
                    MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                ][((r >> 20) % 4) as usize],
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            2 => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 2001 + (r >> 8) as u16 % 60000,
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id: 0,
            }),
            3 => MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq: (r >> 8) as u16,
                x: (r >> 16) as i32,
                z: w(r >> 40),
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            4 => MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: w(r >> 8),
                target_system: 1,
                target_component: 1,
                param_id: param_id(
                    ["NOPE", "MIS_TAKEOFF_ALT", "CPS_RATE_REF", ""][((r >> 16) % 4) as usize],
                ),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
            _ => MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                x: w(r >> 8),
                y: w(r >> 12),
                z: w(r >> 16),
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        };
        g.send(&msg);
        sent += 1;
        let _ = g.recv();
    }
    assert!(sent > 100);
    let done = g.wait(40.0, |m| {
        matches!(m, MavMessage::MISSION_CURRENT(c) if c.mission_state == MissionState::MISSION_STATE_COMPLETE)
    });
    assert!(
        done.is_some(),
        "the mission did not complete under hostile traffic"
    );
    g.accept(MavCmd::MAV_CMD_NAV_LAND, [n; 7]);
}

/// A MAVLink 2 frame from `sysid`/`compid` around a raw payload (the dialect
/// cannot build a MAV_CMD or MAV_FRAME it does not know), signed with
/// `signing` if given.
pub(super) fn raw_frame(
    (sysid, compid): (u8, u8),
    seq: u8,
    msg_id: u32,
    payload: &[u8],
    signing: Option<&mavlink::SigningData>,
) -> Vec<u8> {
    let mut p = payload.to_vec();
    while p.len() > 1 && p.last() == Some(&0) {
        p.pop();
    }
    let flags = u8::from(signing.is_some());
    let mut f = vec![0xfd, p.len() as u8, flags, 0, seq, sysid, compid];
    f.extend_from_slice(&msg_id.to_le_bytes()[..3]);
    f.extend_from_slice(&p);
    let crc = mavlink::calculate_crc(&f[1..], <MavMessage as mavlink::Message>::extra_crc(msg_id));
    f.extend_from_slice(&crc.to_le_bytes());
    let Some(sd) = signing else { return f };
    let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
    bytes[..f.len()].copy_from_slice(&f);
    let mut raw = mavlink::MAVLinkV2MessageRaw::from_bytes_unparsed(bytes);
    sd.sign_message(&mut raw);
    raw.raw_bytes().to_vec()
}

pub(super) fn payload_of(msg: &MavMessage) -> Vec<u8> {
    let mut buf = [0u8; 255];
    let n = mavlink::Message::ser(msg, MavlinkVersion::V2, &mut buf);
    let mut p = buf[..n].to_vec();
    p.resize(38, 0);
    p
}

/// An item whose frame is not a MAV_FRAME at all (rust-mavlink cannot decode
/// it) is answered MAV_MISSION_UNSUPPORTED_FRAME over the wire, in both
/// encodings, and the active mission stays.
#[test]
fn undecodable_frame_items_are_unsupported_frame_over_the_wire() {
    let mut g = Gcs::start(5.0);
    let old = [wp_int(0, 0.0, 0.0, 3.0)];
    assert_eq!(
        upload(&mut g, &old, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    for int in [true, false] {
        let good = wp_int(0, 1.0, 1.0, 3.0);
        let MavMessage::MISSION_ITEM_INT(d) = &wp_int(1, 2.0, 1.0, 3.0) else {
            unreachable!()
        };
        let (id, mut bad) = if int {
            (73, payload_of(&MavMessage::MISSION_ITEM_INT(d.clone())))
        } else {
            let f = MISSION_ITEM_DATA {
                x: d.x as f32 * 1e-7,
                y: d.y as f32 * 1e-7,
                z: d.z,
                seq: 1,
                command: d.command,
                target_system: 1,
                target_component: 1,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                autocontinue: 1,
                ..Default::default()
            };
            (39, payload_of(&MavMessage::MISSION_ITEM(f)))
        };
        bad[34] = 200;
        g.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 2,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }));
        let end = Instant::now() + Duration::from_secs(5);
        let mut result = None;
        let mut sent_bad = false;
        while result.is_none() && Instant::now() < end {
            for m in g.recv() {
                let seq = match &m {
                    MavMessage::MISSION_REQUEST(r) => Some(r.seq),
                    MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
                    _ => None,
                };
                match m {
                    _ if seq == Some(0) => g.send(&good),
                    _ if seq == Some(1) => {
                        let f = raw_frame((255, 190), 0, id, &bad, None);
                        g.send_raw(&f);
                        sent_bad = true;
                    }
                    MavMessage::MISSION_ACK(a) if sent_bad => result = Some(a.mavtype),
                    _ => {}
                }
            }
        }
        assert_eq!(
            result,
            Some(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME),
            "int {int}"
        );
        // Let any reply to a duplicate settle before the next round.
        let _ = g.wait(0.3, |_| false);
    }
    assert_eq!(
        key_of(&download(&mut g)),
        key(&old),
        "the active mission stays"
    );
}

/// With a signing key, the COMMAND_ACK the vehicle builds by hand for a
/// MAV_CMD the dialect does not know is signed like every other frame: a
/// strict ground station (pymavlink with `setup_signing`) accepts it.
#[test]
fn the_raw_unsupported_ack_is_signed_on_a_signed_link() {
    let key = [0x5au8; 32];
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let mut cfg =
        ServeConfig::loopback(Params::hummingbird(), sock.local_addr().unwrap().port(), 1);
    cfg.speed = 5.0;
    cfg.signing_key = Some(key);
    let d = daemon::spawn(cfg).unwrap();
    let vehicle = d.local_addrs[0];
    let ground =
        mavlink::SigningData::from_config(mavlink::SigningConfig::new(key, 5, true, false));
    // COMMAND_LONG (76) for MAV_CMD 50000, targeted to 1/1.
    let mut cmd = vec![0u8; 33];
    cmd[28..30].copy_from_slice(&50_000u16.to_le_bytes());
    cmd[30] = 1;
    cmd[31] = 1;
    let acks = |sock: &UdpSocket, secs: f64| -> Vec<Vec<u8>> {
        let counters = LinkCounters::default();
        let end = Instant::now() + Duration::from_secs_f64(secs);
        let mut out = Vec::new();
        let mut buf = [0u8; 65536];
        while Instant::now() < end {
            if let Ok((n, _)) = sock.recv_from(&mut buf) {
                for i in coreg::mavlink::link::decode_datagram_signed(
                    0,
                    &buf[..n],
                    &counters,
                    Some(&ground),
                ) {
                    if let Inbound::Undecodable {
                        msg_id: 77,
                        payload,
                        ..
                    } = i
                    {
                        out.push(payload);
                    }
                }
            }
        }
        assert_eq!(
            counters
                .rx_signature_rejected
                .load(std::sync::atomic::Ordering::Relaxed),
            0,
            "every frame from the vehicle is signed"
        );
        out
    };
    // Unsigned: the GCS link refuses it, no ACK.
    sock.send_to(&raw_frame((255, 190), 0, 76, &cmd, None), vehicle)
        .unwrap();
    assert!(
        acks(&sock, 0.6).is_empty(),
        "an unsigned command was answered"
    );
    // Signed: exactly one ACK, UNSUPPORTED, to 255/190, and it verifies.
    sock.send_to(&raw_frame((255, 190), 1, 76, &cmd, Some(&ground)), vehicle)
        .unwrap();
    let got = acks(&sock, 1.0);
    assert_eq!(got.len(), 1, "{got:?}");
    let mut p = got[0].clone();
    p.resize(10, 0);
    assert_eq!(u16::from_le_bytes([p[0], p[1]]), 50_000);
    assert_eq!(p[2], MavResult::MAV_RESULT_UNSUPPORTED as u8);
    assert_eq!((p[8], p[9]), (255, 190));
    drop(d);
}
