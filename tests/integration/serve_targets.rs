//! The setpoint streams of `coreg serve` as PX4 SITL sends them
//! (POSITION_TARGET_LOCAL_NED, POSITION_TARGET_GLOBAL_INT, ATTITUDE_TARGET,
//! NAV_CONTROLLER_OUTPUT), heard on loopback by a ground station written
//! with the `mavlink` crate: their rates on the GCS and the API link, a
//! SET_MESSAGE_INTERVAL, and what they say while the vehicle takes off and
//! flies to a DO_REPOSITION point. The references are PX4's numbers
//! (`mavlink_main.cpp` stream tables, `px4-rc.mavlink` boosts), the point
//! sent, the flat-earth conversion written out here and the vehicle's own
//! ATTITUDE, not the code under test.

use super::common::gcs::{Gcs, EARTH_RADIUS_M};
use coreg::daemon::{self, Daemon, ServeConfig};
use coreg::mavlink::dialect::*;
use coreg::model::Params;
use mavlink::Message;
use std::collections::HashMap;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// PX4 SITL's home (47.397742 N, 8.545594 E, 488 m AMSL).
const HOME: (f64, f64, f64) = (47.397742, 8.545594, 488.0);

/// A daemon at `speed` with a ground socket on each link: (GCS, API).
fn start(speed: f64) -> (Gcs, Gcs, Daemon) {
    let (gcs, api) = (Gcs::bind(), Gcs::bind());
    let port = |s: &UdpSocket| s.local_addr().expect("addr").port();
    let mut cfg = ServeConfig::loopback(Params::hummingbird(), port(&gcs), port(&api));
    cfg.speed = speed;
    let d = daemon::spawn(cfg).expect("daemon starts");
    let mut gcs = Gcs::on(gcs, d.local_addrs[0]);
    let api = Gcs::on(api, d.local_addrs[1]);
    assert!(gcs
        .wait(5.0, |m| matches!(m, MavMessage::HEARTBEAT(_)))
        .is_some());
    (gcs, api, d)
}

/// Sim time of a message that carries one, s.
fn sim_time(m: &MavMessage) -> Option<f64> {
    match m {
        MavMessage::ATTITUDE(a) => Some(a.time_boot_ms as f64 * 1e-3),
        _ => None,
    }
}

/// Messages per sim second, by message id, heard on each ground socket
/// over `wall` seconds (sim time from the ATTITUDE stamps between the
/// first and last heard).
fn rates(links: &mut [&mut Gcs], wall: f64) -> Vec<HashMap<u32, f64>> {
    let mut counts = vec![HashMap::new(); links.len()];
    let mut spans = vec![(f64::INFINITY, f64::NEG_INFINITY); links.len()];
    for g in links.iter_mut() {
        g.drain();
    }
    let end = Instant::now() + Duration::from_secs_f64(wall);
    while Instant::now() < end {
        for (i, g) in links.iter_mut().enumerate() {
            for m in g.drain() {
                if let Some(t) = sim_time(&m) {
                    spans[i].0 = spans[i].0.min(t);
                    spans[i].1 = spans[i].1.max(t);
                }
                *counts[i].entry(m.message_id()).or_insert(0u32) += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    counts
        .into_iter()
        .zip(spans)
        .map(|(c, (t0, t1))| {
            let span = t1 - t0;
            assert!(span > 0.5 * wall, "sim time barely moved: {span} s");
            c.into_iter().map(|(id, n)| (id, n as f64 / span)).collect()
        })
        .collect()
}

fn assert_rate(heard: &HashMap<u32, f64>, id: u32, want: f64, link: &str) {
    let got = heard.get(&id).copied().unwrap_or(0.0);
    eprintln!("{link}: message {id} at {got:.2} Hz (PX4 SITL {want} Hz)");
    // 20 % or one message over the window, whichever is larger.
    let tol = (0.2 * want).max(0.25);
    assert!(
        (got - want).abs() <= tol,
        "{link}: message {id} at {got:.2} Hz, PX4 SITL sends {want} Hz"
    );
}

#[test]
fn setpoint_streams_leave_at_px4_sitl_rates_on_both_links() {
    let (mut gcs, mut api, _d) = start(1.0);
    gcs.take_off();
    let heard = rates(&mut [&mut gcs, &mut api], 5.0);
    // GCS link: PX4 normal mode (mavlink_main.cpp) with px4-rc.mavlink's
    // 50 Hz for POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET. Over holds
    // longer than 20 ms the schedule sends a 50 Hz stream somewhat less
    // often (about 45 Hz here); these two keep ATTITUDE's pace, which is
    // 50 Hz on the same link.
    // SERVO_OUTPUT_RAW (36) is boosted to 50 Hz there too.
    for (id, hz) in [(85, 50.0), (83, 50.0), (36, 50.0), (87, 1.0), (62, 1.0)] {
        assert_rate(&heard[0], id, hz, "GCS");
    }
    let attitude = heard[0].get(&30).copied().unwrap_or(0.0);
    eprintln!("GCS: ATTITUDE at {attitude:.2} Hz");
    for id in [85, 83, 36] {
        let got = heard[0].get(&id).copied().unwrap_or(0.0);
        assert!(
            (got - attitude).abs() <= 0.05 * attitude,
            "message {id} at {got:.2} Hz, ATTITUDE at {attitude:.2} Hz"
        );
    }
    // API link: PX4 onboard mode, 10 Hz each.
    for id in [85, 83, 87, 62, 36] {
        assert_rate(&heard[1], id, 10.0, "API");
    }
    // SET_MESSAGE_INTERVAL works for them: POSITION_TARGET_GLOBAL_INT at
    // 5 Hz on the GCS link, NAV_CONTROLLER_OUTPUT off on the API link.
    gcs.accept(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [87.0, 200_000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    api.accept(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [62.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let heard = rates(&mut [&mut gcs, &mut api], 3.0);
    assert_rate(&heard[0], 87, 5.0, "GCS after SET_MESSAGE_INTERVAL");
    assert_rate(&heard[1], 62, 0.0, "API after SET_MESSAGE_INTERVAL");
    assert_rate(&heard[1], 85, 10.0, "API");
}

/// WGS84 of a point `north`, `east` m from home (the flat-earth tangent
/// plane), degrees.
fn lat_lon(north: f64, east: f64) -> (f64, f64) {
    let lat = HOME.0 + (north / EARTH_RADIUS_M).to_degrees();
    let lon = HOME.1 + (east / (EARTH_RADIUS_M * HOME.0.to_radians().cos())).to_degrees();
    (lat, lon)
}

/// Roll, pitch, yaw of a unit quaternion (w, x, y, z), ZYX, rad.
fn euler(q: [f32; 4]) -> (f64, f64, f64) {
    let [w, x, y, z] = q.map(f64::from);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    (roll, pitch, yaw)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[test]
fn setpoint_streams_follow_a_reposition() {
    let (mut gcs, _api, _d) = start(4.0);
    // On the ground, disarmed: nothing is tracked. Every field of the local
    // target is ignored (bits 0-8, 10, 11) and there is no global target.
    let idle = gcs.wait(5.0, |m| {
        matches!(m, MavMessage::POSITION_TARGET_LOCAL_NED(_))
    });
    let Some(MavMessage::POSITION_TARGET_LOCAL_NED(p)) = idle else {
        panic!("no POSITION_TARGET_LOCAL_NED on the ground")
    };
    assert_eq!(p.type_mask.bits(), 0b1101_1111_1111, "{p:?}");
    assert!(p.x.is_nan() && p.z.is_nan());
    assert!(gcs
        .wait(2.0, |m| matches!(
            m,
            MavMessage::POSITION_TARGET_GLOBAL_INT(_) | MavMessage::NAV_CONTROLLER_OUTPUT(_)
        ))
        .is_none());

    gcs.take_off();
    // Fly to 6 m north, 4 m east, 4 m above home (PX4's DO_REPOSITION as a
    // COMMAND_INT, lat/lon 1e7 deg, altitude above home).
    let (north, east, up) = (6.0, 4.0, 4.0);
    let (lat, lon) = lat_lon(north, east);
    let (lat_e7, lon_e7) = ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32);
    gcs.send(&MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: -1.0,
        param2: 1.0,
        param3: 0.0,
        param4: f32::NAN,
        x: lat_e7,
        y: lon_e7,
        z: up as f32,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        current: 0,
        autocontinue: 0,
    }));
    assert_eq!(
        gcs.ack(MavCmd::MAV_CMD_DO_REPOSITION),
        MavResult::MAV_RESULT_ACCEPTED
    );

    // On the way: the global target is the point from the start, the local
    // one the moving reference point, and the distance to go shrinks.
    let mut wp_dist = Vec::new();
    let mut global = 0;
    let mut local_off_target = 0.0f64;
    let end = Instant::now() + Duration::from_secs(20);
    let mut arrived = false;
    let mut last_local = None;
    while Instant::now() < end && !arrived {
        for m in gcs.drain() {
            match m {
                MavMessage::NAV_CONTROLLER_OUTPUT(n) => wp_dist.push(n.wp_dist),
                MavMessage::POSITION_TARGET_GLOBAL_INT(g) => {
                    global += 1;
                    assert_eq!(g.coordinate_frame, MavFrame::MAV_FRAME_GLOBAL);
                    assert!((g.lat_int - lat_e7).abs() <= 1, "{} vs {lat_e7}", g.lat_int);
                    assert!((g.lon_int - lon_e7).abs() <= 1, "{} vs {lon_e7}", g.lon_int);
                    assert!((g.alt as f64 - (HOME.2 + up)).abs() < 0.01, "alt {}", g.alt);
                    assert_eq!(g.type_mask.bits(), 0);
                }
                MavMessage::POSITION_TARGET_LOCAL_NED(p) => {
                    assert_eq!(p.type_mask.bits(), 0, "every field valid in flight");
                    assert_eq!(p.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
                    let off = ((p.x as f64 - north).powi(2)
                        + (p.y as f64 - east).powi(2)
                        + (p.z as f64 + up).powi(2))
                    .sqrt();
                    local_off_target = local_off_target.max(off);
                    // At rest on the point (which went through lat/lon
                    // 1e7 deg, 1.1 cm, and f32) with the vehicle there.
                    let still = p.vx == 0.0 && p.vy == 0.0 && p.vz == 0.0;
                    arrived = still && off < 0.02 && wp_dist.last() == Some(&0);
                    last_local = Some(p);
                }
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        arrived,
        "the reference did not reach the point: {last_local:?}"
    );
    assert!(
        global >= 3,
        "{global} POSITION_TARGET_GLOBAL_INT on the way"
    );
    assert!(
        local_off_target > 1.0,
        "the local target is the moving point, not the goal: {local_off_target}"
    );
    // The horizontal distance, 7.2 m when the command arrives, falls to 0.
    let first = *wp_dist.first().expect("NAV_CONTROLLER_OUTPUT on the way");
    assert!((6..=8).contains(&first), "{wp_dist:?}");
    assert!(
        wp_dist.windows(2).all(|w| w[1] <= w[0]),
        "wp_dist must not grow: {wp_dist:?}"
    );

    // Hovering at the point: the local target is it, at rest, facing north
    // as the vehicle boots; ATTITUDE_TARGET is level at that heading near
    // the vehicle's own ATTITUDE, with the hover thrust.
    std::thread::sleep(Duration::from_secs(2));
    gcs.drain();
    let Some(MavMessage::POSITION_TARGET_LOCAL_NED(p)) = gcs.wait(2.0, |m| {
        matches!(m, MavMessage::POSITION_TARGET_LOCAL_NED(_))
    }) else {
        panic!("no local target")
    };
    assert!((p.x as f64 - north).abs() < 0.02, "{p:?}");
    assert!((p.y as f64 - east).abs() < 0.02, "{p:?}");
    assert!((p.z as f64 + up).abs() < 1e-3, "{p:?}");
    assert!(p.vx.abs() < 1e-6 && p.vy.abs() < 1e-6 && p.vz.abs() < 1e-6);
    assert!(p.afx == 0.0 && p.afy == 0.0 && p.afz == 0.0);
    assert!(p.yaw.abs() < 1e-3, "heading north: {}", p.yaw);
    let Some(MavMessage::ATTITUDE(att)) = gcs.wait(2.0, |m| matches!(m, MavMessage::ATTITUDE(_)))
    else {
        panic!("no ATTITUDE")
    };
    let Some(MavMessage::ATTITUDE_TARGET(t)) =
        gcs.wait(2.0, |m| matches!(m, MavMessage::ATTITUDE_TARGET(_)))
    else {
        panic!("no ATTITUDE_TARGET")
    };
    let norm: f32 = t.q.iter().map(|c| c * c).sum::<f32>().sqrt();
    assert!((norm - 1.0).abs() < 1e-5, "|q| = {norm}");
    assert_eq!(t.type_mask.bits(), 0);
    let (r, pi, y) = euler(t.q);
    let near = 3f64.to_radians();
    assert!(
        angle_diff(r, att.roll as f64) < near
            && angle_diff(pi, att.pitch as f64) < near
            && angle_diff(y, att.yaw as f64) < near,
        "target {:?} vs attitude {:?}",
        (r, pi, y),
        (att.roll, att.pitch, att.yaw)
    );
    // Hover thrust m g over the four rotors' largest.
    let v = Params::hummingbird().vehicle;
    let hover = v.mass * v.gravity / (4.0 * v.rotor_thrust_max);
    assert!(
        (t.thrust as f64 - hover).abs() < 0.03,
        "{} vs {hover}",
        t.thrust
    );
    let Some(MavMessage::NAV_CONTROLLER_OUTPUT(n)) =
        gcs.wait(3.0, |m| matches!(m, MavMessage::NAV_CONTROLLER_OUTPUT(_)))
    else {
        panic!("no NAV_CONTROLLER_OUTPUT")
    };
    assert_eq!(n.wp_dist, 0);
    assert!(n.alt_error.abs() < 0.1 && n.xtrack_error < 0.2, "{n:?}");
    assert_eq!(n.nav_bearing, 0, "heading north");
}
