//! The stored mission's progress: clear, set-current, positions, the opaque
//! id and the repeated MISSION_ITEM_REACHED.

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;

#[test]
fn clear_all() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    let clear = |t| {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 0,
            mission_type: t,
        })
    };
    // Clearing the fence leaves the mission alone.
    let out = link.handle(
        0.0,
        PYMAV,
        &clear(MavMissionType::MAV_MISSION_TYPE_FENCE),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert_eq!(store.len(), 5);
    // Busy with an upload: ERROR, nothing cleared.
    link.handle(0.0, MAVSDK, &count(3, MISSION), &mut store);
    let out = link.handle(0.0, PYMAV, &clear(MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.len(), 5);
    link.handle(
        0.1,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(!link.is_busy());
    assert_eq!(store.len(), 5);
    let out = link.handle(0.2, PYMAV, &clear(MISSION), &mut store);
    let a = only_ack(&out);
    assert_eq!(
        (a.mavtype, a.target_system, a.target_component),
        (ACCEPTED, 255, 0)
    );
    assert_eq!(out.events, vec![MissionEvent::Cleared]);
    assert!(store.is_empty());
    assert_eq!(store.opaque_id(), 0);
    assert_eq!(store.state(), MissionState::MISSION_STATE_NO_MISSION);
    let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
        panic!()
    };
    assert_eq!(mc.total, u16::MAX);
    // ALL clears too; COUNT 0 clears.
    mission_a(&mut store, &mut link);
    let out = link.handle(
        0.3,
        PYMAV,
        &clear(MavMissionType::MAV_MISSION_TYPE_ALL),
        &mut store,
    );
    assert_eq!(
        only_ack(&out).mission_type,
        MavMissionType::MAV_MISSION_TYPE_ALL
    );
    assert!(store.is_empty());
    mission_a(&mut store, &mut link);
    let out = link.handle(0.4, PYMAV, &count(0, MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(store.is_empty());
}

#[test]
fn set_current_message_and_command() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let set = |seq| {
        MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        })
    };
    // No mission: refused with a notice, MISSION_CURRENT still sent.
    let out = link.handle(0.0, MAVSDK, &set(0), &mut store);
    assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
    assert_eq!(out.send.len(), 1);
    mission_a(&mut store, &mut link);
    let out = link.handle(0.0, MAVSDK, &set(3), &mut store);
    assert_eq!(
        out.events,
        vec![MissionEvent::SetCurrent {
            seq: 3,
            reset: false
        }]
    );
    assert_eq!(out.send[0].dest, Dest::Broadcast);
    let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
        panic!()
    };
    assert_eq!((mc.seq, mc.total, mc.mission_id), (3, 5, store.opaque_id()));
    let out = link.handle(0.0, MAVSDK, &set(5), &mut store);
    assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
    let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
        panic!()
    };
    assert_eq!(mc.seq, 3, "unchanged");
    // The command form.
    let o = do_set_mission_current(&mut store, 1.0, 0.0);
    assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(
        o.events,
        vec![MissionEvent::SetCurrent {
            seq: 1,
            reset: false
        }]
    );
    assert_eq!(store.current_seq(), 1);
    let o = do_set_mission_current(&mut store, -1.0, 1.0);
    assert_eq!(
        o.events,
        vec![MissionEvent::SetCurrent {
            seq: 1,
            reset: true
        }]
    );
    let o = do_set_mission_current(&mut store, f32::NAN, f32::NAN);
    assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
    for (p1, p2) in [
        (5.0, 0.0),
        (1.5, 0.0),
        (-2.0, 0.0),
        (f32::INFINITY, 0.0),
        (0.0, 3.0),
    ] {
        let o = do_set_mission_current(&mut store, p1, p2);
        assert_eq!(o.result, MavResult::MAV_RESULT_DENIED, "{p1} {p2}");
        assert!(o.reason.is_some() && o.events.is_empty() && o.send.is_empty());
    }
    assert_eq!(store.current_seq(), 1);
    store.clear();
    assert_eq!(
        do_set_mission_current(&mut store, 0.0, 0.0).result,
        MavResult::MAV_RESULT_DENIED
    );
}

#[test]
fn mission_store_progress_and_positions() {
    let mut store = MissionStore::new(10);
    let mut items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
    items[0].current = 0;
    items[2].current = 1;
    store.replace(items);
    assert_eq!(store.current_seq(), 2, "starts at the item flagged current");
    store.set_progress(MissionState::MISSION_STATE_ACTIVE, 1);
    let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
        panic!()
    };
    assert_eq!(
        (mc.seq, mc.total, mc.mission_state, mc.mission_mode),
        (2, 5, MissionState::MISSION_STATE_ACTIVE, 1)
    );
    assert!(store.set_current_seq(5).is_err());
    let Some(ItemPosition::Global {
        lat_deg,
        lon_deg,
        alt_m,
        relative_to_home,
    }) = store.items()[0].position()
    else {
        panic!()
    };
    assert!((lat_deg - 47.397742).abs() < 1e-9 && (lon_deg - 8.545594).abs() < 1e-9);
    assert_eq!((alt_m, relative_to_home), (10.0, true));
    assert_eq!(store.items()[1].position(), None);
    // Local NED in INT: metres * 1e4.
    let l = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: 12_500,
        y: -30_000,
        z: -2.0,
        ..Default::default()
    });
    assert_eq!(
        l.position(),
        Some(ItemPosition::LocalNed {
            north_m: 1.25,
            east_m: -3.0,
            down_m: -2.0
        })
    );
    // The opaque id depends on the content.
    let a = mission_opaque_id(&store.items()[..]);
    let mut b = (**store.items()).clone();
    b[1].params[1] = 6.0;
    assert_ne!(a, mission_opaque_id(&b));
    assert_eq!(mission_opaque_id(&[]), 0);
}

fn reached_seq(m: &MavMessage) -> u16 {
    match m {
        MavMessage::MISSION_ITEM_REACHED(r) => r.seq,
        m => panic!("{m:?}"),
    }
}

#[test]
fn reached_is_repeated_like_px4() {
    let mut r = ReachedRepeater::default();
    assert_eq!(r.poll(0.0), None, "nothing reached yet");
    assert_eq!(reached_seq(&r.reached(2, 10.0)), 2);
    assert_eq!(r.poll(10.5), None, "not before the interval");
    let mut times = Vec::new();
    let mut t = 10.0;
    while t < 30.0 {
        t += 0.05;
        if let Some(m) = r.poll(t) {
            assert_eq!(reached_seq(&m), 2);
            times.push(t);
        }
    }
    assert_eq!(times.len(), REACHED_REPEATS as usize, "{times:?}");
    for w in times.windows(2) {
        assert!(
            (w[1] - w[0] - REACHED_REPEAT_INTERVAL_S).abs() < 0.051,
            "{times:?}"
        );
    }
    assert_eq!(r.last_reached(), Some(2));
    // A new item restarts the count with the new seq.
    assert_eq!(reached_seq(&r.reached(3, 40.0)), 3);
    assert_eq!(r.poll(41.0).as_ref().map(reached_seq), Some(3));
    // A clock that jumps back (or NaN) re-arms, it does not fire.
    assert_eq!(r.poll(5.0), None);
    assert_eq!(r.poll(f64::NAN), None);
    assert_eq!(r.poll(5.5), None);
    assert_eq!(r.poll(6.0).as_ref().map(reached_seq), Some(3));
    r.reset();
    assert_eq!((r.poll(100.0), r.last_reached()), (None, None));
}

#[test]
fn a_new_or_cleared_mission_stops_the_repetitions() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    store.item_reached(4, 0.0);
    assert!(store.poll_reached(1.0).is_some());
    assert_eq!(store.last_reached(), Some(4));
    // MAVSDK would take a repeated "reached 4" as progress of the new mission.
    mission_a(&mut store, &mut link);
    assert_eq!(store.poll_reached(2.0), None);
    assert_eq!(store.last_reached(), None);
    store.item_reached(1, 3.0);
    store.clear();
    assert_eq!(store.poll_reached(5.0), None);
}
