//! `coreg serve` in-process on loopback at a high speed, driven by a ground
//! station written with the `mavlink` crate: parameters, mission upload /
//! download / flight / landing, commands and their refusals, MAVLink 1 input.
//! Each test binds its own ground socket on a free port, so they run in
//! parallel.

// MISSION_REQUEST and the *_INT frames are deprecated in the XML but are what
// PX4 and MAVSDK still speak.
#![allow(deprecated)]

use coreg::daemon::{self, Daemon, ServeConfig};
use coreg::mavlink::dialect::*;
use coreg::mavlink::link::{decode_datagram, Inbound, LinkCounters};
use coreg::mavlink::MavId;
use coreg::model::Params;
use mavlink::{MavHeader, MavlinkVersion};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

struct Gcs {
    sock: UdpSocket,
    vehicle: std::net::SocketAddr,
    seq: u8,
    version: MavlinkVersion,
    _daemon: Option<Daemon>,
}

impl Gcs {
    fn start(speed: f64) -> Gcs {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let port = sock.local_addr().unwrap().port();
        let mut cfg = ServeConfig::loopback(Params::hummingbird(), port, 1);
        cfg.speed = speed;
        let d = daemon::spawn(cfg).unwrap();
        let vehicle = d.local_addrs[0];
        let mut g = Gcs {
            sock,
            vehicle,
            seq: 0,
            version: MavlinkVersion::V2,
            _daemon: Some(d),
        };
        // The vehicle speaks first.
        g.wait(5.0, |m| matches!(m, MavMessage::HEARTBEAT(_)))
            .expect("heartbeat");
        g
    }

    fn send(&mut self, msg: &MavMessage) {
        let mut buf = Vec::new();
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        mavlink::write_versioned_msg(&mut buf, self.version, h, msg).unwrap();
        self.sock.send_to(&buf, self.vehicle).unwrap();
    }

    fn recv(&mut self) -> Vec<MavMessage> {
        let mut buf = [0u8; 65536];
        match self.sock.recv_from(&mut buf) {
            Ok((n, _)) => decode_datagram(0, &buf[..n], &LinkCounters::default())
                .into_iter()
                .filter_map(|i| match i {
                    Inbound::Msg { from, msg, .. } => {
                        assert_eq!(from, MavId::VEHICLE, "vehicle sends as 1/1");
                        Some(msg)
                    }
                    _ => None,
                })
                .collect(),
            Err(_) => Vec::new(),
        }
    }

    /// Wait up to `secs` wall seconds for a message matching `f`.
    fn wait(&mut self, secs: f64, mut f: impl FnMut(&MavMessage) -> bool) -> Option<MavMessage> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            for m in self.recv() {
                if f(&m) {
                    return Some(m);
                }
            }
        }
        None
    }

    fn command(&mut self, cmd: MavCmd, p: [f32; 7]) -> MavResult {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        match self.wait(
            3.0,
            |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == cmd),
        ) {
            Some(MavMessage::COMMAND_ACK(a)) => {
                assert_eq!((a.target_system, a.target_component), (255, 190));
                a.result
            }
            _ => panic!("no COMMAND_ACK for {cmd:?}"),
        }
    }

    /// Send a command and require MAV_RESULT_ACCEPTED.
    fn accept(&mut self, cmd: MavCmd, p: [f32; 7]) {
        assert_eq!(
            self.command(cmd, p),
            MavResult::MAV_RESULT_ACCEPTED,
            "{cmd:?}"
        );
    }

    /// Arm (MAV_CMD_COMPONENT_ARM_DISARM 1, the rest NaN as MAVSDK sends it).
    fn arm(&mut self) {
        let n = f32::NAN;
        self.accept(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, n, n, n, n, n, n],
        );
    }
}

fn param_id(name: &str) -> mavlink::types::CharArray<16> {
    coreg::mavlink::encode_char_array(name)
}

#[test]
fn param_list_set_read() {
    let mut g = Gcs::start(5.0);
    g.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    let mut seen = std::collections::BTreeSet::new();
    let mut count = 0;
    let mut hash_first = None;
    g.wait(3.0, |m| {
        if let MavMessage::PARAM_VALUE(v) = m {
            let name = coreg::mavlink::decode_char_array(&*v.param_id);
            if name == "_HASH_CHECK" {
                assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_UINT32);
                hash_first.get_or_insert(seen.is_empty());
            } else {
                // Each parameter with its PX4 type.
                let (_, d) = coreg::autopilot::params::table::find(&name).expect("a row");
                assert_eq!(
                    v.param_type,
                    coreg::mavlink::params_protocol::wire_type(d.ty),
                    "{name}"
                );
                seen.insert(v.param_index);
            }
            count = v.param_count;
        }
        count > 0 && seen.len() == count as usize
    })
    .expect("every parameter");
    assert_eq!(hash_first, Some(true), "_HASH_CHECK comes first");
    g.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 4.5,
        target_system: 1,
        target_component: 1,
        param_id: param_id("MPC_XY_CRUISE"),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    let echo = g
        .wait(3.0, |m| matches!(m, MavMessage::PARAM_VALUE(v) if *v.param_id == *param_id("MPC_XY_CRUISE")))
        .unwrap();
    let MavMessage::PARAM_VALUE(v) = echo else {
        unreachable!()
    };
    assert_eq!(v.param_value.to_bits(), 4.5f32.to_bits());
    // Unknown name: PARAM_ERROR (or STATUSTEXT), no PARAM_VALUE.
    g.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: param_id("NO_SUCH_PARAM"),
    }));
    assert!(g
        .wait(3.0, |m| matches!(
            m,
            MavMessage::STATUSTEXT(_) | MavMessage::PARAM_ERROR(_)
        ))
        .is_some());
}

fn wp_int(seq: u16, north: f64, east: f64, alt: f32) -> MavMessage {
    let (lat0, lon0) = (47.397742f64, 8.545594f64);
    let lat = lat0 + (north / 6378137.0).to_degrees();
    let lon = lon0 + (east / (6378137.0 * lat0.to_radians().cos())).to_degrees();
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: 0.5,
        param3: 0.0,
        param4: f32::NAN,
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: alt,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        current: (seq == 0) as u8,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

#[test]
fn upload_download_fly_land_disarm() {
    let mut g = Gcs::start(10.0);
    let items = [
        wp_int(0, 0.0, 0.0, 3.0),
        wp_int(1, 3.0, 0.0, 3.0),
        wp_int(2, 3.0, 3.0, 3.0),
    ];
    g.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    // The vehicle asks PX4-style with MISSION_REQUEST; answering with the INT
    // item switches it to MISSION_REQUEST_INT.
    let mut acked = None;
    let end = Instant::now() + Duration::from_secs(5);
    while acked.is_none() && Instant::now() < end {
        for m in g.recv() {
            match m {
                MavMessage::MISSION_REQUEST(r) => g.send(&items[r.seq as usize]),
                MavMessage::MISSION_REQUEST_INT(r) => g.send(&items[r.seq as usize]),
                MavMessage::MISSION_ACK(a) => acked = Some(a.mavtype),
                _ => {}
            }
        }
    }
    assert_eq!(acked, Some(MavMissionResult::MAV_MISSION_ACCEPTED));
    // Download and compare.
    g.send(&MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        },
    ));
    let count = match g.wait(3.0, |m| matches!(m, MavMessage::MISSION_COUNT(_))) {
        Some(MavMessage::MISSION_COUNT(c)) => c.count,
        _ => panic!("no MISSION_COUNT"),
    };
    assert_eq!(count, 3);
    for s in 0..3u16 {
        g.send(&MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: s,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        let got = g
            .wait(
                3.0,
                |m| matches!(m, MavMessage::MISSION_ITEM_INT(i) if i.seq == s),
            )
            .unwrap();
        let (MavMessage::MISSION_ITEM_INT(a), MavMessage::MISSION_ITEM_INT(b)) =
            (&got, &items[s as usize])
        else {
            unreachable!()
        };
        assert_eq!(
            (a.x, a.y, a.z, a.command, a.frame),
            (b.x, b.y, b.z, b.command, b.frame)
        );
    }
    g.send(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    let n = f32::NAN;
    g.arm();
    // Arming again is idempotent: ACCEPTED again.
    g.arm();
    // MAVSDK's start_mission: DO_SET_MODE MISSION.
    g.accept(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 4.0, n, n, n, n]);
    let mut reached = Vec::new();
    let done = g.wait(40.0, |m| {
        if let MavMessage::MISSION_ITEM_REACHED(r) = m {
            if !reached.contains(&r.seq) {
                reached.push(r.seq);
            }
        }
        matches!(m, MavMessage::MISSION_CURRENT(c) if c.mission_state == MissionState::MISSION_STATE_COMPLETE)
    });
    assert!(
        done.is_some(),
        "mission did not complete; reached {reached:?}"
    );
    assert_eq!(reached, vec![0, 1, 2]);
    g.accept(MavCmd::MAV_CMD_NAV_LAND, [n; 7]);
    let landed = g.wait(40.0, |m| {
        matches!(m, MavMessage::EXTENDED_SYS_STATE(e) if e.landed_state == MavLandedState::MAV_LANDED_STATE_ON_GROUND)
    });
    assert!(landed.is_some());
    let disarmed = g.wait(20.0, |m| {
        matches!(m, MavMessage::HEARTBEAT(h) if !h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))
    });
    assert!(disarmed.is_some(), "auto-disarm after touchdown");
}

#[test]
fn refusals_get_one_ack_and_a_reason() {
    let mut g = Gcs::start(5.0);
    let z = [0.0f32; 7];
    // Mission start without a mission: a state the vehicle is in, so
    // TEMPORARILY_REJECTED (PX4's commander), with a STATUSTEXT.
    assert_eq!(
        g.command(MavCmd::MAV_CMD_MISSION_START, z),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert!(g
        .wait(2.0, |m| matches!(m, MavMessage::STATUSTEXT(_)))
        .is_some());
    // A rate reference out of range.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_USER_1,
            [2000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    // A rate reference in range, fixed-rate DLQR at 200 Hz; then back.
    g.accept(
        MavCmd::MAV_CMD_USER_1,
        [200.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    // Known to the dialect but not implemented here.
    assert_eq!(
        g.command(MavCmd::MAV_CMD_DO_SET_SERVO, z),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    // REQUEST_MESSAGE AUTOPILOT_VERSION: ACK and the message, with MISSION_INT.
    g.accept(
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let v = g
        .wait(2.0, |m| matches!(m, MavMessage::AUTOPILOT_VERSION(_)))
        .unwrap();
    let MavMessage::AUTOPILOT_VERSION(v) = v else {
        unreachable!()
    };
    assert!(v
        .capabilities
        .contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
    // Exactly one ACK per command: none arrives after the first.
    let extra = g.wait(0.5, |m| matches!(m, MavMessage::COMMAND_ACK(_)));
    assert!(extra.is_none(), "{extra:?}");
    // MAVLink 1 input is understood, replies are MAVLink 2.
    g.version = MavlinkVersion::V1;
    assert_eq!(
        g.command(MavCmd::MAV_CMD_MISSION_START, z),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
}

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
        g.sock.send_to(&bytes, g.vehicle).unwrap();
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

/// A ground station on an existing socket talking to `vehicle`.
fn gcs_on(sock: UdpSocket, vehicle: std::net::SocketAddr, daemon: Option<Daemon>) -> Gcs {
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    Gcs {
        sock,
        vehicle,
        seq: 0,
        version: MavlinkVersion::V2,
        _daemon: daemon,
    }
}

/// Upload `items` the way MAVSDK does (INT items, 0.5 s retries): the
/// result, or None after `secs` without one.
fn upload(g: &mut Gcs, items: &[MavMessage], secs: f64) -> Option<MavMissionResult> {
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    g.send(&count);
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut last_tx = Instant::now();
    let mut last_sent: Option<usize> = None;
    while Instant::now() < end {
        for m in g.recv() {
            let seq = match m {
                MavMessage::MISSION_REQUEST(r) => r.seq,
                MavMessage::MISSION_REQUEST_INT(r) => r.seq,
                MavMessage::MISSION_ACK(a) => return Some(a.mavtype),
                _ => continue,
            } as usize;
            if let Some(it) = items.get(seq) {
                g.send(it);
                last_sent = Some(seq);
                last_tx = Instant::now();
            }
        }
        if last_tx.elapsed() > Duration::from_millis(500) {
            match last_sent {
                None => g.send(&count),
                Some(s) => g.send(&items[s]),
            }
            last_tx = Instant::now();
        }
    }
    None
}

fn download(g: &mut Gcs) -> Vec<(i32, i32, u32)> {
    // Drain what queued up while this socket was not read (a full receive
    // buffer drops the answer), then ask, retrying like MAVSDK (0.5 s).
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(100) && !g.recv().is_empty() {}
    let mut n = None;
    for _ in 0..6 {
        g.send(&MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            },
        ));
        if let Some(MavMessage::MISSION_COUNT(c)) =
            g.wait(0.5, |m| matches!(m, MavMessage::MISSION_COUNT(_)))
        {
            n = Some(c.count);
            break;
        }
    }
    let n = n.expect("no MISSION_COUNT");
    let mut out = Vec::new();
    for s in 0..n {
        g.send(&MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: s,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        match g.wait(
            3.0,
            |m| matches!(m, MavMessage::MISSION_ITEM_INT(i) if i.seq == s),
        ) {
            Some(MavMessage::MISSION_ITEM_INT(i)) => out.push((i.x, i.y, i.z.to_bits())),
            other => panic!("no item {s}: {other:?}"),
        }
    }
    out
}

fn key(items: &[MavMessage]) -> Vec<(i32, i32, u32)> {
    items
        .iter()
        .map(|m| match m {
            MavMessage::MISSION_ITEM_INT(i) => (i.x, i.y, i.z.to_bits()),
            _ => unreachable!(),
        })
        .collect()
}

/// A UDP proxy between the ground and the vehicle's GCS link that drops 20 %
/// of the datagrams each way (deterministic xorshift). An upload through it
/// either completes with exactly the uploaded items or fails with a result
/// (or no answer), and then the previous mission is intact, checked over the
/// loss-free API link.
#[test]
fn lossy_link_upload_is_all_or_nothing() {
    let proxy = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api_sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let ground = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut cfg = ServeConfig::loopback(
        Params::hummingbird(),
        proxy.local_addr().unwrap().port(),
        api_sock.local_addr().unwrap().port(),
    );
    cfg.speed = 5.0;
    let d = daemon::spawn(cfg).unwrap();
    let vehicle_gcs = d.local_addrs[0];
    let vehicle_api = d.local_addrs[1];
    let ground_addr = ground.local_addr().unwrap();
    let proxy_addr = proxy.local_addr().unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let (mut dropped, mut passed) = (0u32, 0u32);
    let proxy_thread = std::thread::spawn(move || {
        proxy
            .set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        let mut x: u64 = 0x9E3779B97F4A7C15;
        let mut buf = [0u8; 65536];
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok((n, from)) = proxy.recv_from(&mut buf) {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if x % 5 == 0 {
                    dropped += 1;
                    continue;
                }
                passed += 1;
                let to = if from == vehicle_gcs {
                    ground_addr
                } else {
                    vehicle_gcs
                };
                let _ = proxy.send_to(&buf[..n], to);
            }
        }
        (dropped, passed)
    });
    let mut direct = gcs_on(api_sock, vehicle_api, Some(d));
    let mut lossy = gcs_on(ground, proxy_addr, None);
    let old: Vec<MavMessage> = (0..3).map(|i| wp_int(i, i as f64, 0.0, 3.0)).collect();
    assert_eq!(
        upload(&mut direct, &old, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    let mut current = key(&old);
    let mut outcomes = Vec::new();
    for round in 0..3u16 {
        let new: Vec<MavMessage> = (0..10)
            .map(|i| wp_int(i, i as f64 * 0.5, round as f64, 3.0 + round as f32))
            .collect();
        let r = upload(&mut lossy, &new, 8.0);
        // Let a transfer the vehicle still has open time out (5 s) so the
        // download below is not refused as busy on another link.
        std::thread::sleep(Duration::from_millis(200));
        let got = download(&mut direct);
        if r == Some(MavMissionResult::MAV_MISSION_ACCEPTED) {
            current = key(&new);
        }
        // Whatever the lossy side saw, the vehicle holds either the complete
        // new mission (its ACK may have been lost) or the previous one.
        assert!(
            got == key(&new) || got == current,
            "round {round}: {r:?}, {} items",
            got.len()
        );
        current = got;
        outcomes.push(r);
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (dropped, passed) = proxy_thread.join().unwrap();
    eprintln!("lossy uploads: {outcomes:?}; proxy dropped {dropped}, passed {passed}");
    assert!(dropped > 0);
    assert!(
        outcomes.contains(&Some(MavMissionResult::MAV_MISSION_ACCEPTED)),
        "no upload completed through a 20 % lossy link: {outcomes:?}"
    );
}

/// OFFBOARD follows SET_POSITION_TARGET_LOCAL_NED (NED in, ENU inside): take
/// off, stream a setpoint 2 m north, 1 m east, 3 m up, switch to OFFBOARD
/// (PX4 custom main mode 6), and see LOCAL_POSITION_NED arrive there.
#[test]
fn offboard_follows_local_ned_setpoints() {
    let mut g = Gcs::start(5.0);
    let n = f32::NAN;
    g.arm();
    g.accept(MavCmd::MAV_CMD_NAV_TAKEOFF, [n; 7]);
    assert!(g
        .wait(20.0, |m| matches!(m, MavMessage::EXTENDED_SYS_STATE(e) if e.landed_state == MavLandedState::MAV_LANDED_STATE_IN_AIR))
        .is_some());
    let sp = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: 0,
        x: 2.0,
        y: 1.0,
        z: -3.0,
        // Position only: ignore velocity, acceleration, yaw and yaw rate.
        type_mask: PositionTargetTypemask::from_bits_truncate(0b1101_1111_1000),
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    });
    g.send(&sp);
    g.accept(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let end = Instant::now() + Duration::from_secs(20);
    let mut last = None;
    let mut arrived = false;
    while Instant::now() < end && !arrived {
        g.send(&sp);
        for m in g.recv() {
            if let MavMessage::LOCAL_POSITION_NED(p) = m {
                last = Some((p.x, p.y, p.z));
                arrived =
                    (p.x - 2.0).abs() < 0.2 && (p.y - 1.0).abs() < 0.2 && (p.z + 3.0).abs() < 0.2;
            }
        }
    }
    assert!(arrived, "last LOCAL_POSITION_NED {last:?}");
    let hb = g
        .wait(2.0, |m| matches!(m, MavMessage::HEARTBEAT(_)))
        .unwrap();
    let MavMessage::HEARTBEAT(h) = hb else {
        unreachable!()
    };
    assert_eq!(h.custom_mode, 6 << 16, "OFFBOARD in the heartbeat");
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

/// CPS_MIS_MODE = 2 over PARAM_SET, then a MISSION_START on the ground: an
/// implicit take-off, the LSPB trajectory through the waypoints, every
/// MISSION_ITEM_REACHED in order and mission_state COMPLETE.
#[test]
fn trajectory_mode_mission_over_mavlink() {
    let mut g = Gcs::start(10.0);
    g.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        // INT32, as PX4 and MAVSDK send it: the integer's bytes.
        param_value: f32::from_bits(2),
        target_system: 1,
        target_component: 1,
        param_id: param_id("CPS_MIS_MODE"),
        param_type: MavParamType::MAV_PARAM_TYPE_INT32,
    }));
    let echo = g.wait(
        3.0,
        |m| matches!(m, MavMessage::PARAM_VALUE(v) if *v.param_id == *param_id("CPS_MIS_MODE")),
    );
    match echo {
        Some(MavMessage::PARAM_VALUE(v)) => {
            assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_INT32);
            assert_eq!(v.param_value.to_bits(), 2);
        }
        other => panic!("no CPS_MIS_MODE echo: {other:?}"),
    }
    let items = [
        wp_int(0, 0.0, 3.0, 2.5),
        wp_int(1, 3.0, 3.0, 3.0),
        wp_int(2, 3.0, 0.0, 3.0),
    ];
    assert_eq!(
        upload(&mut g, &items, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    g.arm();
    g.accept(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
    let mut reached = Vec::new();
    let mut planned = false;
    let done = g.wait(40.0, |m| {
        match m {
            MavMessage::MISSION_ITEM_REACHED(r) if !reached.contains(&r.seq) => {
                reached.push(r.seq)
            }
            MavMessage::STATUSTEXT(s) => {
                let text = String::from_utf8_lossy(&s.text[..]).into_owned();
                planned |= text.starts_with("Trajectory: items 0-2");
            }
            _ => {}
        }
        matches!(m, MavMessage::MISSION_CURRENT(c) if c.mission_state == MissionState::MISSION_STATE_COMPLETE)
    });
    assert!(
        done.is_some(),
        "mission did not complete; reached {reached:?}"
    );
    assert_eq!(reached, vec![0, 1, 2]);
    assert!(planned, "no trajectory STATUSTEXT");
}

/// A MAVLink 2 frame from `sysid`/`compid` around a raw payload (the dialect
/// cannot build a MAV_CMD or MAV_FRAME it does not know), signed with
/// `signing` if given.
fn raw_frame(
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

fn payload_of(msg: &MavMessage) -> Vec<u8> {
    let mut buf = [0u8; 255];
    let n = mavlink::Message::ser(msg, MavlinkVersion::V2, &mut buf);
    let mut p = buf[..n].to_vec();
    p.resize(38, 0);
    p
}

/// PX4 repeats the last MISSION_ITEM_REACHED (1 Hz, 10 times) so that a lost
/// datagram does not leave MAVSDK without it; a new upload stops the
/// repetitions so the new mission is not reported as progressed.
#[test]
fn reached_is_repeated_and_a_new_mission_stops_it() {
    let mut g = Gcs::start(10.0);
    let one = [wp_int(0, 0.0, 0.0, 2.5)];
    assert_eq!(
        upload(&mut g, &one, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    g.arm();
    g.accept(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
    assert!(
        g.wait(
            30.0,
            |m| matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 0)
        )
        .is_some(),
        "item 0 reached"
    );
    let t = Instant::now();
    let mut repeats = 0;
    let _ = g.wait(2.6, |m| {
        if matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 0) {
            repeats += 1;
        }
        false
    });
    assert!(repeats >= 2, "{repeats} repetitions in {:?}", t.elapsed());
    let two = [wp_int(0, 1.0, 0.0, 2.5), wp_int(1, 2.0, 0.0, 2.5)];
    assert_eq!(
        upload(&mut g, &two, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    let stale = g.wait(1.6, |m| matches!(m, MavMessage::MISSION_ITEM_REACHED(_)));
    assert!(
        stale.is_none(),
        "old REACHED repeated after a new upload: {stale:?}"
    );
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
                        g.sock.send_to(&f, g.vehicle).unwrap();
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
    assert_eq!(download(&mut g), key(&old), "the active mission stays");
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

/// PX4 custom_mode for (main, sub): bytes 2 and 3 (`px4_custom_mode.h`).
fn px4_custom(main: u32, sub: u32) -> u32 {
    (main << 16) | (sub << 24)
}

#[test]
fn set_mode_message_switches_px4_modes_as_qgc_sends_it() {
    let mut g = Gcs::start(5.0);
    let set_mode = |custom_mode| {
        MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode,
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        })
    };
    let ack = |g: &mut Gcs| match g.wait(
        3.0,
        |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_DO_SET_MODE),
    ) {
        Some(MavMessage::COMMAND_ACK(a)) => a.result,
        other => panic!("no ACK for SET_MODE: {other:?}"),
    };
    // AUTO.RTL (4/5), then AUTO.LOITER (4/3): accepted, shown in HEARTBEAT.
    for (main, sub) in [(4, 5), (4, 3)] {
        g.send(&set_mode(px4_custom(main, sub)));
        assert_eq!(ack(&mut g), MavResult::MAV_RESULT_ACCEPTED, "{main}/{sub}");
        let want = px4_custom(main, sub);
        assert!(
            g.wait(
                3.0,
                |m| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == want)
            )
            .is_some(),
            "heartbeat shows {main}/{sub}"
        );
    }
    // MANUAL (1/0) is not offered: refused with a reason.
    g.send(&set_mode(px4_custom(1, 0)));
    assert_ne!(ack(&mut g), MavResult::MAV_RESULT_ACCEPTED);
    assert!(g
        .wait(2.0, |m| matches!(m, MavMessage::STATUSTEXT(_)))
        .is_some());
    // A SET_MODE for another system is not ours: no ACK.
    g.send(&MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: px4_custom(4, 5),
        target_system: 7,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    }));
    assert!(g
        .wait(0.5, |m| matches!(m, MavMessage::COMMAND_ACK(_)))
        .is_none());
}

#[test]
fn qgc_takeoff_order_takeoff_before_arm_climbs() {
    let mut g = Gcs::start(5.0);
    let n = f32::NAN;
    // QGC: NAV_TAKEOFF disarmed (altitude AMSL as NaN: MIS_TAKEOFF_ALT), ARM after ACCEPTED.
    g.accept(MavCmd::MAV_CMD_NAV_TAKEOFF, [n, n, n, n, n, n, n]);
    g.arm();
    let climbing = g.wait(
        10.0,
        |m| matches!(m, MavMessage::GLOBAL_POSITION_INT(p) if p.relative_alt > 1500),
    );
    assert!(climbing.is_some(), "climbs after arming in TAKEOFF");
}
