//! Missions over the wire from the test ground station, as MAVSDK moves
//! them: INT items, 0.5 s retries, MISSION_REQUEST or MISSION_REQUEST_INT.

// MISSION_REQUEST and the *_INT frames are deprecated in the XML but are what
// PX4 and MAVSDK still speak.
#![allow(deprecated)]

use super::gcs::{Gcs, EARTH_RADIUS_M};
use coreg::mavlink::dialect::*;
use std::time::{Duration, Instant};

/// PX4 SITL's default home, the daemon's boot home: latitude, longitude, deg.
pub const PX4_HOME: (f64, f64) = (47.397742, 8.545594);

/// A NAV_WAYPOINT at `lat`, `lon` (deg), `alt` m above home, accepted
/// within 0.5 m.
pub fn waypoint(seq: u16, lat: f64, lon: f64, alt: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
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
    }
}

/// A NAV_WAYPOINT `north`, `east` metres from PX4's home at `alt` m above
/// home.
pub fn wp_int(seq: u16, north: f64, east: f64, alt: f32) -> MavMessage {
    let (lat0, lon0) = PX4_HOME;
    let lat = lat0 + (north / EARTH_RADIUS_M).to_degrees();
    let lon = lon0 + (east / (EARTH_RADIUS_M * lat0.to_radians().cos())).to_degrees();
    MavMessage::MISSION_ITEM_INT(waypoint(seq, lat, lon, alt))
}

/// Upload `items` the way MAVSDK does (INT items, 0.5 s retries): the
/// result, or None after `secs` without one.
pub fn upload(g: &mut Gcs, items: &[MavMessage], secs: f64) -> Option<MavMissionResult> {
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
                MavMessage::MISSION_ACK(a)
                    if a.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION =>
                {
                    // As MAVSDK (`UploadWorkItem::process_mission_ack`): an
                    // error ends the upload at any point, but ACCEPTED counts
                    // only once the last item went out; before that it is a
                    // late duplicate of an earlier transfer's ACK (a lossy link
                    // makes the vehicle answer a re-sent last item twice), and
                    // MAVSDK reports a protocol error.
                    let done = last_sent.is_some_and(|s| s + 1 == items.len()) || items.is_empty();
                    return Some(
                        if a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED || done {
                            a.mavtype
                        } else {
                            MavMissionResult::MAV_MISSION_ERROR
                        },
                    );
                }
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

/// The stored mission, item by item, asked for like MAVSDK (0.5 s retries);
/// not acknowledged ([`ack_download`]).
pub fn download(g: &mut Gcs) -> Vec<MISSION_ITEM_INT_DATA> {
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
            Some(MavMessage::MISSION_ITEM_INT(i)) => out.push(i),
            other => panic!("no item {s}: {other:?}"),
        }
    }
    out
}

/// End a download as MAVSDK does, with MISSION_ACK ACCEPTED.
pub fn ack_download(g: &mut Gcs) {
    g.send(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
}

/// What identifies a waypoint item: x, y and the bits of z.
pub fn key(items: &[MavMessage]) -> Vec<(i32, i32, u32)> {
    items
        .iter()
        .map(|m| match m {
            MavMessage::MISSION_ITEM_INT(i) => (i.x, i.y, i.z.to_bits()),
            _ => unreachable!(),
        })
        .collect()
}

/// What [`key`] keeps of downloaded items.
pub fn key_of(items: &[MISSION_ITEM_INT_DATA]) -> Vec<(i32, i32, u32)> {
    items.iter().map(|i| (i.x, i.y, i.z.to_bits())).collect()
}
