//! Fence and rally plans, stored apart from the mission; broken polygons.

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;

/// A fence item as QGC uploads it: global frame, param1 the vertex count
/// or the radius.
fn fence_item(seq: u16, cmd: MavCmd, p1: f32, lat: f64, lon: f64) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: p1,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        command: cmd,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        z: 0.0,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        current: 0,
        ..wp_int(seq, lat, lon, 0.0)
    }
}

fn square_fence_and_hole() -> Vec<MISSION_ITEM_INT_DATA> {
    let v = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    vec![
        fence_item(0, v, 4.0, 47.39, 8.54),
        fence_item(1, v, 4.0, 47.39, 8.56),
        fence_item(2, v, 4.0, 47.41, 8.56),
        fence_item(3, v, 4.0, 47.41, 8.54),
        fence_item(
            4,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            30.0,
            47.40,
            8.55,
        ),
    ]
}

#[test]
fn fence_and_rally_plans_are_stored_apart_from_the_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let mission = mission_a(&mut store, &mut link);
    let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let mut c = Client::mavsdk(square_fence_and_hole());
    let events = upload_plan(&mut link, &mut store, &mut c, 1.0, fence_t);
    let ack = c.acks.last().unwrap().clone();
    assert_eq!((ack.mavtype, ack.mission_type), (ACCEPTED, fence_t));
    assert_eq!(ack.opaque_id, store.plan_opaque_id(fence_t));
    assert_ne!(ack.opaque_id, 0);
    assert!(matches!(
        &events[..],
        [MissionEvent::PlanReplaced { mission_type, items }] if *mission_type == fence_t && items.len() == 5
    ));
    // The mission is untouched; MISSION_CURRENT carries the fence id.
    assert_eq!(store.items(), &mission);
    let MavMessage::MISSION_CURRENT(cur) = store.mission_current() else {
        unreachable!()
    };
    assert_eq!(cur.fence_id, store.plan_opaque_id(fence_t));
    // A rally point beside it.
    let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
    let rally = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_RALLY_POINT,
        mission_type: rally_t,
        ..wp_int(0, 47.395, 8.545, 20.0)
    };
    let mut c = Client::mavsdk(vec![rally]);
    upload_plan(&mut link, &mut store, &mut c, 2.0, rally_t);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.plan_items(rally_t).len(), 1);
    assert_eq!(store.plan_items(fence_t).len(), 5);
    // CLEAR_ALL of type ALL clears the three.
    let out = link.handle(
        3.0,
        PYMAV,
        &MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_ALL,
        }),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(store.is_empty() && store.plan_items(fence_t).is_empty());
    assert!(store.plan_items(rally_t).is_empty());
    assert_eq!(out.events.len(), 3, "{:?}", out.events);
}

#[test]
fn a_broken_fence_polygon_is_refused_and_the_old_fence_kept() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let mut c = Client::mavsdk(square_fence_and_hole());
    upload_plan(&mut link, &mut store, &mut c, 0.0, fence_t);
    let kept = store.plan_items(fence_t).clone();
    // Announces 4 vertices, sends 3 then a circle.
    let mut broken = square_fence_and_hole();
    broken.remove(3);
    for (i, it) in broken.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    let mut c = Client::mavsdk(broken);
    upload_plan(&mut link, &mut store, &mut c, 1.0, fence_t);
    let ack = c.acks.last().unwrap();
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    assert_eq!(store.plan_items(fence_t), &kept);
    // A polygon of two vertices is refused as the item arrives.
    let mut two = fence_item(
        0,
        MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        2.0,
        47.0,
        8.0,
    );
    check_code(&two, MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    two.param1 = 3.0;
    assert!(validate_item(&MissionItem::from_int(&two), 3).is_ok());
    // Only MISSION, FENCE and RALLY are kept.
    let a = only_ack(&link.handle(
        2.0,
        MAVSDK,
        &count(3, MavMissionType::MAV_MISSION_TYPE_ALL),
        &mut store,
    ));
    assert_eq!(
        (a.mavtype, a.mission_type),
        (
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            MavMissionType::MAV_MISSION_TYPE_ALL
        )
    );
    assert!(!link.is_busy());
}
