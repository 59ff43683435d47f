//! Missions over the wire against `coreg serve` in-process: upload, download,
//! flight and landing; all-or-nothing uploads through a lossy link; the
//! trajectory mode; repeated MISSION_ITEM_REACHED.

// MISSION_REQUEST and the *_INT frames are deprecated in the XML but are what
// PX4 and MAVSDK still speak.
#![allow(deprecated)]

use super::common::gcs::Gcs;
use super::common::mission::{ack_download, download, key, key_of, upload, wp_int};
use coreg::daemon::{self, ServeConfig};
use coreg::mavlink::dialect::*;
use coreg::model::Params;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

use super::daemon_scenarios::param_id;

#[test]
fn upload_download_fly_land_disarm() {
    let mut g = Gcs::start(10.0);
    let items = [
        wp_int(0, 0.0, 0.0, 3.0),
        wp_int(1, 3.0, 0.0, 3.0),
        wp_int(2, 3.0, 3.0, 3.0),
    ];
    // The vehicle asks PX4-style with MISSION_REQUEST; answering with the INT
    // item switches it to MISSION_REQUEST_INT.
    assert_eq!(
        upload(&mut g, &items, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    // Download and compare.
    let stored = download(&mut g);
    ack_download(&mut g);
    assert_eq!(stored.len(), 3);
    for (a, b) in stored.iter().zip(&items) {
        let MavMessage::MISSION_ITEM_INT(b) = b else {
            unreachable!()
        };
        assert_eq!(
            (a.x, a.y, a.z, a.command, a.frame),
            (b.x, b.y, b.z, b.command, b.frame)
        );
    }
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

/// A ground station on an existing socket talking to `vehicle`.
fn gcs_on(sock: UdpSocket, vehicle: std::net::SocketAddr) -> Gcs {
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    Gcs::on(sock, vehicle)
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
    let mut direct = gcs_on(api_sock, vehicle_api).owning(d);
    let mut lossy = gcs_on(ground, proxy_addr);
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
        let got = key_of(&download(&mut direct));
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
