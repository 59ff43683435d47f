//! Uploads: PX4's float loop and MAVSDK's INT loop, size limits, an invalid item
//! mid-upload, retries and the 5 s timeout, duplicate and out-of-order
//! messages, a cancel from the partner.

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;

#[test]
fn crc32_matches_the_ieee_check_value() {
    let mut c = Crc32::new();
    c.update(b"123456789");
    assert_eq!(c.finish(), 0xCBF4_3926);
    assert_eq!(Crc32::new().finish(), 0);
}

#[test]
fn px4_style_float_upload_completes() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = vec![
        wp_float(0, 47.3977, 8.5456, 5.0),
        wp_float(1, 47.3978, 8.5457, 5.0),
        wp_float(2, 47.3979, 8.5458, 5.0),
    ];
    let mut c = Client::pymavlink(items.clone());
    let ev = upload(&mut link, &mut store, &mut c, 1.0);
    // Only float requests, in order, one per item.
    assert_eq!(c.requests, vec![(0, false), (1, false), (2, false)]);
    assert_eq!(c.acks.len(), 1);
    assert_eq!(c.acks[0].mavtype, ACCEPTED);
    assert_eq!(c.acks[0].opaque_id, store.opaque_id());
    assert_ne!(store.opaque_id(), 0);
    assert_eq!(store.len(), 3);
    assert_eq!(store.state(), MissionState::MISSION_STATE_NOT_STARTED);
    let stored: Vec<_> = items.iter().map(MissionItem::from_float).collect();
    assert_eq!(**store.items(), stored);
    assert!(
        matches!(&ev[..], [MissionEvent::MissionReplaced { opaque_id, current: 0, .. }] if *opaque_id == store.opaque_id())
    );
    assert!(!link.is_busy());
    let Some(ItemPosition::Global {
        lat_deg,
        relative_to_home: true,
        ..
    }) = store.items()[1].position()
    else {
        panic!("frame 3 is a relative-altitude global position")
    };
    assert_eq!(lat_deg, 47.3978f32 as f64);
}

#[test]
fn mavsdk_int_upload_switches_on_unsupported_and_completes() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let mut c = Client::mavsdk(mavsdk_mission());
    upload(&mut link, &mut store, &mut c, 0.0);
    // PX4-style float request first, UNSUPPORTED, then INT for the same seq.
    assert_eq!(c.requests[0], (0, false));
    assert_eq!(c.requests[1], (0, true));
    assert_eq!(c.unsupported_sent, 1);
    assert!(c.requests[1..].iter().all(|r| r.1));
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.len(), 5);
    // The link now knows this peer speaks INT: the next upload starts INT.
    let mut c2 = Client::mavsdk(mavsdk_mission());
    upload(&mut link, &mut store, &mut c2, 10.0);
    assert_eq!(c2.requests[0], (0, true));
    assert_eq!(c2.unsupported_sent, 0);
    assert_eq!(c2.acks.last().unwrap().mavtype, ACCEPTED);
}

#[test]
fn upload_of_2000_items_and_no_space_above() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items: Vec<_> = (0..2000u16)
        .map(|s| wp_int(s, 47.0 + s as f64 * 1e-5, 8.0, 10.0 + (s % 7) as f32))
        .collect();
    let mut c = Client::mavsdk(items.clone());
    upload(&mut link, &mut store, &mut c, 0.0);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.len(), 2000);
    let before = store.items().clone();
    let id = store.opaque_id();
    let out = link.handle(1.0, MAVSDK, &count(2001, MISSION), &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_NO_SPACE
    );
    assert!(!link.is_busy());
    assert_eq!(store.items(), &before);
    assert_eq!(store.opaque_id(), id);
    let out = link.handle(1.0, MAVSDK, &count(u16::MAX, MISSION), &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_NO_SPACE
    );
}

#[test]
fn invalid_item_mid_upload_is_refused_and_old_mission_kept() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    let id = store.opaque_id();
    let mut bad = mavsdk_mission();
    bad[2].x = 950_000_000; // 95 deg latitude
    let mut c = Client::mavsdk(bad);
    let ev = upload(&mut link, &mut store, &mut c, 5.0);
    assert_eq!(
        c.acks.last().unwrap().mavtype,
        MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
    );
    assert!(matches!(
        &ev[..],
        [MissionEvent::UploadFailed {
            result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ..
        }]
    ));
    assert_eq!(store.items(), &a);
    assert_eq!(store.opaque_id(), id);
    assert!(!link.is_busy());
    // The requests stopped at the bad item.
    assert_eq!(c.requests.last().unwrap().0, 2);
}

#[test]
fn timeout_after_5_s_cancels_and_keeps_the_old_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    let t0 = 100.0;
    let items = mavsdk_mission();
    let out = link.handle(t0, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, true));
    link.handle(t0 + 0.1, MAVSDK, &item_msg(&items[0]), &mut store);
    // Silence from here: retries until 5 s after the last message.
    let mut t = t0 + 0.1;
    let mut retries = 0;
    let mut cancelled = None;
    while t < t0 + 6.0 {
        t += 0.05;
        let out = link.poll(t);
        for o in &out.send {
            match &o.msg {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    assert_eq!(r.seq, 1);
                    retries += 1;
                }
                MavMessage::MISSION_ACK(a) => {
                    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
                    cancelled.get_or_insert(t);
                }
                m => panic!("{m:?}"),
            }
        }
    }
    let tc = cancelled.expect("the upload must time out");
    assert!(
        (tc - (t0 + 0.1 + TRANSFER_TIMEOUT_S)).abs() < 0.051,
        "cancelled at {tc}"
    );
    // about 5 s / 0.25 s retries
    assert_eq!(retries, 19, "one retry every 250 ms for 5 s");
    assert!(!link.is_busy());
    assert_eq!(store.items(), &a);
    // A late item is not taken into any list.
    let out = link.handle(t, MAVSDK, &item_msg(&items[1]), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.items(), &a);
}

#[test]
fn retry_after_250_ms_resends_the_outstanding_request() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = [wp_float(0, 47.0, 8.0, 5.0), wp_float(1, 47.0, 8.001, 5.0)];
    let out = link.handle(0.0, PYMAV, &count(2, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    assert!(link.poll(0.1).send.is_empty());
    assert!(link.poll(0.249).send.is_empty());
    assert_eq!(only_request(&link.poll(0.25)), (0, false));
    assert!(link.poll(0.3).send.is_empty());
    assert_eq!(only_request(&link.poll(0.5)), (0, false));
    // Answer, then the next request is retried in turn.
    let out = link.handle(
        0.6,
        PYMAV,
        &MavMessage::MISSION_ITEM(items[0].clone()),
        &mut store,
    );
    assert_eq!(only_request(&out), (1, false));
    assert!(link.poll(0.8).send.is_empty());
    assert_eq!(only_request(&link.poll(0.85)), (1, false));
    let out = link.handle(
        0.9,
        PYMAV,
        &MavMessage::MISSION_ITEM(items[1].clone()),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(link.poll(2.0).send.is_empty());
}

#[test]
fn duplicate_counts() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = mavsdk_mission();
    // COUNT repeated before any item: request 0 again.
    let out = link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    let out = link.handle(0.5, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    // A COUNT from someone else: ERROR to them, ours continues.
    let out = link.handle(0.6, PYMAV, &count(2, MISSION), &mut store);
    let a = only_ack(&out);
    assert_eq!(
        (a.mavtype, a.target_system),
        (MavMissionResult::MAV_MISSION_ERROR, 255)
    );
    assert!(link.is_receiving());
    link.handle(
        0.7,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    let out = link.handle(0.8, MAVSDK, &item_msg(&items[0]), &mut store);
    assert_eq!(only_request(&out), (1, true));
    // COUNT in the middle: ERROR and the upload ends.
    let out = link.handle(0.9, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert!(!link.is_busy());
    assert!(store.is_empty());
}

#[test]
fn duplicated_final_item_is_acked_again() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    let id = store.opaque_id();
    let last = mavsdk_mission()[4].clone();
    let out = link.handle(1.0, MAVSDK, &item_msg(&last), &mut store);
    let a = only_ack(&out);
    assert_eq!((a.mavtype, a.opaque_id), (ACCEPTED, id));
    assert!(out.events.is_empty(), "no second replace");
    // A late duplicate of an earlier item is dropped silently.
    let out = link.handle(1.0, MAVSDK, &item_msg(&mavsdk_mission()[2]), &mut store);
    assert!(out.send.is_empty() && out.events.is_empty());
}

#[test]
fn out_of_order_items() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = mavsdk_mission();
    link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    link.handle(
        0.0,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    // Ahead of the expected seq: re-request the expected one.
    let out = link.handle(0.1, MAVSDK, &item_msg(&items[3]), &mut store);
    assert_eq!(only_request(&out), (0, true));
    link.handle(0.2, MAVSDK, &item_msg(&items[0]), &mut store);
    link.handle(0.3, MAVSDK, &item_msg(&items[1]), &mut store);
    // Behind: a duplicate, ignored.
    let out = link.handle(0.4, MAVSDK, &item_msg(&items[0]), &mut store);
    assert!(out.send.is_empty());
    // A stale second UNSUPPORTED does not switch back to float: the
    // partner has sent INT items.
    let out = link.handle(
        0.5,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    assert_eq!(only_request(&out), (2, true));
    for it in &items[2..] {
        link.handle(0.6, MAVSDK, &item_msg(it), &mut store);
    }
    assert_eq!(store.len(), 5);
    // An item of the wrong mission type ends an upload with ERROR.
    link.handle(1.0, MAVSDK, &count(5, MISSION), &mut store);
    let mut f = items[0].clone();
    f.mission_type = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let out = link.handle(1.1, MAVSDK, &item_msg(&f), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.len(), 5);
}

#[test]
fn cancel_from_the_partner_keeps_the_old_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    link.handle(0.1, MAVSDK, &item_msg(&mavsdk_mission()[0]), &mut store);
    // An ACK from someone else is not the partner's cancel.
    link.handle(
        0.2,
        PYMAV,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(link.is_receiving());
    let out = link.handle(
        0.3,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(out.send.is_empty());
    assert!(matches!(
        out.events[..],
        [MissionEvent::UploadFailed {
            result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ..
        }]
    ));
    assert!(!link.is_busy());
    assert_eq!(store.items(), &a);
}

#[test]
fn remembered_int_peer_still_reaches_a_float_script() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    // pymavlink ids once uploaded with the INT loop...
    let int_items = vec![wp_int(0, 47.0, 8.0, 5.0)];
    let mut c = Client {
        id: PYMAV,
        ..Client::mavsdk(int_items)
    };
    upload(&mut link, &mut store, &mut c, 0.0);
    // ...then a classic float loop with the same ids: the INT request
    // goes unanswered, the first retry is a float MISSION_REQUEST.
    let out = link.handle(1.0, PYMAV, &count(1, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, true));
    assert_eq!(only_request(&link.poll(1.25)), (0, false));
    let out = link.handle(
        1.3,
        PYMAV,
        &MavMessage::MISSION_ITEM(wp_float(0, 47.5, 8.5, 5.0)),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert_eq!(store.items()[0].xy_f64().0, 47.5);
}
