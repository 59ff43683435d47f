//! The catalogue of commands PX4 keeps and the validation code of every rule;
//! the typed actions the autopilot gets from a mission.

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;

#[test]
fn every_validation_rule_has_its_code() {
    use MavMissionResult as R;
    let wp = wp_int(0, 47.0, 8.0, 10.0);
    assert!(validate_item(&MissionItem::from_int(&wp), 1).is_ok());
    let mut it = wp.clone();
    it.param1 = -1.0;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM1);
    it = wp.clone();
    it.param2 = f32::INFINITY;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM2);
    it = wp.clone();
    it.param4 = f32::NEG_INFINITY;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM4);
    it = wp.clone();
    it.y = -1_800_000_001;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM6_Y);
    it = wp.clone();
    it.z = f32::NAN;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM7);
    it = wp.clone();
    it.frame = MavFrame::MAV_FRAME_MISSION;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
    it = wp.clone();
    it.frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
    // PX4 refuses LOITER_TURNS in a mission, and fence items in a mission.
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_NAV_LOITER_TURNS;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED);
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED);
    // PX4 stores gimbal and camera items (MAVSDK adds them to every plan).
    for c in [
        MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
        MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
        MavCmd::MAV_CMD_VIDEO_START_CAPTURE,
        MavCmd::MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    ] {
        it = wp.clone();
        it.command = c;
        it.frame = MavFrame::MAV_FRAME_MISSION;
        assert!(
            validate_item(&MissionItem::from_int(&it), 1).is_ok(),
            "{c:?}"
        );
    }
    // DO_JUMP: target inside the mission, integer repeat count >= -1.
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_DO_JUMP;
    it.frame = MavFrame::MAV_FRAME_MISSION;
    it.param1 = 0.0;
    it.param2 = 2.0;
    assert!(validate_item(&MissionItem::from_int(&it), 1).is_ok());
    it.param1 = 3.0;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM1);
    it.param1 = 0.0;
    it.param2 = 0.5;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM2);
    // NaN hold / radius / yaw are "default": accepted.
    it = wp.clone();
    it.param1 = f32::NAN;
    it.param2 = f32::NAN;
    assert!(validate_item(&MissionItem::from_int(&it), 1).is_ok());
    // Float encoding: non-finite latitude.
    let mut f = wp_float(0, f32::NAN, 8.0, 5.0);
    assert_eq!(
        validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM5_X)
    );
    f.x = 47.0;
    f.y = 180.5;
    assert_eq!(
        validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM6_Y)
    );
    // Local frames: finite metres.
    let mut l = wp_float(0, 3.0, 4.0, 5.0);
    l.frame = MavFrame::MAV_FRAME_LOCAL_ENU;
    assert!(validate_item(&MissionItem::from_float(&l), 1).is_ok());
    assert_eq!(
        MissionItem::from_float(&l).position(),
        Some(ItemPosition::LocalEnu {
            east_m: 3.0,
            north_m: 4.0,
            up_m: 5.0
        })
    );
    l.y = f32::INFINITY;
    assert_eq!(
        validate_item(&MissionItem::from_float(&l), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM6_Y)
    );
    // Takeoff and land with all-NaN params (MAVSDK) are fine; land z NaN too.
    for c in [MavCmd::MAV_CMD_NAV_TAKEOFF, MavCmd::MAV_CMD_NAV_LAND] {
        let mut t = wp.clone();
        t.command = c;
        t.param1 = f32::NAN;
        t.param2 = f32::NAN;
        t.param3 = f32::NAN;
        t.param4 = f32::NAN;
        assert!(validate_item(&MissionItem::from_int(&t), 1).is_ok());
    }
    let mut land = wp.clone();
    land.command = MavCmd::MAV_CMD_NAV_LAND;
    land.z = f32::NAN;
    assert!(validate_item(&MissionItem::from_int(&land), 1).is_ok());
    // NAV_DELAY needs a real delay.
    let mut d = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_DELAY,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 2.0,
        param2: -1.0,
        param3: -1.0,
        param4: -1.0,
        ..Default::default()
    };
    assert!(validate_item(&MissionItem::from_int(&d), 1).is_ok());
    d.param1 = -1.0;
    check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
    d.param1 = f32::NAN;
    check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
    // DO_CHANGE_SPEED.
    let mut s = mavsdk_mission()[1].clone();
    s.param1 = 7.0;
    check_code(&s, R::MAV_MISSION_INVALID_PARAM1);
    s = mavsdk_mission()[1].clone();
    s.param2 = -3.0;
    check_code(&s, R::MAV_MISSION_INVALID_PARAM2);
    s.param2 = -1.0;
    assert!(validate_item(&MissionItem::from_int(&s), 1).is_ok());
    // DO_SET_MISSION_CURRENT as an item: target inside the mission.
    let mut j = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 2.0,
        ..Default::default()
    };
    assert!(validate_item(&MissionItem::from_int(&j), 3).is_ok());
    j.param1 = 3.0;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
    j.param1 = 1.5;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
    j.param1 = 0.0;
    j.param2 = 2.0;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM2);
}

#[test]
fn control_rate_item_bounds() {
    use MavMissionResult as R;
    let rate = |p1: f32, p2: f32| MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_USER_1,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: p1,
        param2: p2,
        ..Default::default()
    };
    for (p1, p2) in [
        (1.0, 0.0),
        (30.0, 0.0),
        (1000.0, 1.0),
        (f32::NAN, 1.0),
        (50.0, f32::NAN),
    ] {
        assert!(
            validate_item(&MissionItem::from_int(&rate(p1, p2)), 1).is_ok(),
            "{p1} {p2}"
        );
    }
    for p1 in [0.999, 1000.01, 0.0, -30.0, f32::INFINITY] {
        check_code(&rate(p1, 0.0), R::MAV_MISSION_INVALID_PARAM1);
    }
    for p2 in [2.0, 0.5, -1.0, f32::INFINITY] {
        check_code(&rate(30.0, p2), R::MAV_MISSION_INVALID_PARAM2);
    }
}

#[test]
fn typed_actions_of_the_mavsdk_mission() {
    let items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
    let Some(ItemAction::Waypoint {
        target: ItemPosition::Global {
            relative_to_home: true,
            ..
        },
        hold_s,
        acceptance_radius_m,
        yaw_deg,
    }) = items[0].action()
    else {
        panic!("{:?}", items[0].action())
    };
    assert_eq!(
        (hold_s, acceptance_radius_m, yaw_deg),
        (0.0, Some(3.0), None)
    );
    assert_eq!(
        items[1].action(),
        Some(ItemAction::ChangeSpeed {
            speed_type: Some(1),
            speed: SpeedChange::Set(5.0)
        })
    );
    assert_eq!(items[4].action(), Some(ItemAction::ReturnToLaunch));
    let rate = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_USER_1,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 50.0,
        param2: 1.0,
        ..Default::default()
    });
    assert_eq!(
        rate.action(),
        Some(ItemAction::ControlRate(ControlRateRequest {
            rate_ref_hz: Some(50.0),
            mode: Some(ControlRateMode::FixedRate)
        }))
    );
    assert_eq!(
        parse_control_rate(f32::NAN, 0.0),
        Ok(ControlRateRequest {
            rate_ref_hz: None,
            mode: Some(ControlRateMode::CoRegulated)
        })
    );
    assert_eq!(
        parse_control_rate(0.5, 0.0),
        Err(ControlRateError::RateOutOfRange(0.5))
    );
    assert_eq!(
        parse_control_rate(30.0, 3.0),
        Err(ControlRateError::BadMode(3.0))
    );
    let mut wp0 = items[0];
    wp0.params[1] = 0.0; // QGC: "use the default radius"
    assert!(matches!(
        wp0.action(),
        Some(ItemAction::Waypoint {
            acceptance_radius_m: None,
            ..
        })
    ));
    let mut unsupported = items[0];
    unsupported.command = 178 + 1000;
    assert_eq!(unsupported.action(), None);
}
