//! `coreg serve` in-process on loopback at a high speed, driven by a ground
//! station written with the `mavlink` crate: parameters, commands and their
//! refusals, MAVLink 1 input, offboard setpoints, QGC's mode and take-off
//! sequences. Each test binds its own ground socket on a free port, so they
//! run in parallel.

// MISSION_REQUEST and the *_INT frames are deprecated in the XML but are what
// PX4 and MAVSDK still speak.
#![allow(deprecated)]

use super::common::gcs::Gcs;
use coreg::mavlink::dialect::*;
use mavlink::MavlinkVersion;
use std::time::{Duration, Instant};

pub(super) fn param_id(name: &str) -> mavlink::types::CharArray<16> {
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
