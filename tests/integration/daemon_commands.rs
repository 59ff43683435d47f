//! The commands PX4 answers with a change of state, over real UDP to `coreg
//! serve`: DO_REPOSITION with and without the CHANGE_MODE flag,
//! DO_SET_HOME in each frame, DO_FLIGHTTERMINATION and
//! PREFLIGHT_REBOOT_SHUTDOWN. Positions are checked in the ground station's
//! own flat-earth conversion from the boot HOME_POSITION, not the daemon's.

// The *_INT frames are deprecated in the XML but are what PX4 and MAVSDK speak.
#![allow(deprecated)]

use super::common::gcs::{Gcs, Geo, HOLD, RTL};
use super::common::mission::{ack_download, download, upload, waypoint};
use coreg::mavlink::dialect::*;
use std::time::{Duration, Instant};

const N: f32 = f32::NAN;

fn armed(h: &HEARTBEAT_DATA) -> bool {
    h.base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
}

/// DO_REPOSITION as COMMAND_INT in MAV_FRAME_GLOBAL (AMSL), the way MAVSDK's
/// goto_location sends it: param1 speed, param2 flags, param4 yaw (rad).
fn reposition(g: &mut Gcs, flags: f32, yaw: f32, to: Geo) -> MavResult {
    g.command_int(
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavFrame::MAV_FRAME_GLOBAL,
        [-1.0, flags, N, yaw],
        to,
    )
}

#[test]
fn reposition_switches_to_hold_only_with_the_change_mode_flag() {
    let mut g = Gcs::start(8.0);
    let boot = g.home();
    g.take_off();
    // Leave HOLD: RTL (climbs first, the vehicle is above home).
    g.accept(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 5.0, N, N, N, N]);
    let a = boot.offset(4.0, 3.0, 3.0);
    // Flag clear outside HOLD: refused with the reason, still in RTL.
    assert_eq!(
        reposition(&mut g, 0.0, N, a),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert!(g.says(2.0, "CHANGE_MODE"));
    assert_eq!(g.heartbeat().custom_mode, RTL);
    // Unsupported flag bits (RELATIVE_YAW): UNSUPPORTED.
    assert_eq!(
        reposition(&mut g, 3.0, N, a),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert!(g.says(2.0, "flags"));
    // CHANGE_MODE: HOLD, fly there, turn to face east (NED yaw pi/2).
    let east = std::f32::consts::FRAC_PI_2;
    assert_eq!(
        reposition(&mut g, 1.0, east, a),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(g.heartbeat().custom_mode, HOLD);
    let (hit, last) = g.reaches(20.0, [4.0, 3.0, -3.0], 0.3);
    assert!(hit, "not at the first target: {last:?}");
    let yaw = g.wait(2.0, |m| matches!(m, MavMessage::ATTITUDE(_)));
    let Some(MavMessage::ATTITUDE(att)) = yaw else {
        panic!("no ATTITUDE")
    };
    assert!((att.yaw - east).abs() < 0.1, "yaw {} rad", att.yaw);
    // Flag clear while holding: taken, the vehicle moves.
    let b = boot.offset(0.0, -2.0, 3.0);
    assert_eq!(
        reposition(&mut g, 0.0, N, b),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let (hit, last) = g.reaches(20.0, [0.0, -2.0, -3.0], 0.3);
    assert!(hit, "not at the second target: {last:?}");
}

/// HOME_POSITION equals `want` to 1e-6 degrees and 0.01 m.
fn home_is(g: &mut Gcs, want: Geo, what: &str) {
    let h = g.home();
    assert!(
        (h.lat - want.lat).abs() < 1e-6
            && (h.lon - want.lon).abs() < 1e-6
            && (h.alt - want.alt).abs() < 0.01,
        "{what}: home {h:?}, want {want:?}"
    );
}

#[test]
fn set_home_in_each_frame_reads_back_in_home_position() {
    let mut g = Gcs::start(4.0);
    let boot = g.home();
    let cases = [
        (MavFrame::MAV_FRAME_GLOBAL, boot.offset(12.0, -7.0, 1.25)),
        (
            MavFrame::MAV_FRAME_GLOBAL_INT,
            boot.offset(-30.0, 4.5, -2.5),
        ),
        // MAVSDK's Action::set_home: its absolute altitude, in the
        // CommandInt default frame (GLOBAL_RELATIVE_ALT). PX4 reads it AMSL.
        (
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            boot.offset(3.0, 3.0, 2.0),
        ),
        (
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            boot.offset(-8.0, 20.0, 0.5),
        ),
    ];
    for (frame, at) in cases {
        assert_eq!(
            g.command_int(MavCmd::MAV_CMD_DO_SET_HOME, frame, [0.0, N, N, N], at),
            MavResult::MAV_RESULT_ACCEPTED,
            "{frame:?}"
        );
        // What was sent, to the wire's resolution.
        let sent = Geo {
            lat: (at.lat * 1e7).round() * 1e-7,
            lon: (at.lon * 1e7).round() * 1e-7,
            alt: at.alt as f32 as f64,
        };
        home_is(&mut g, sent, &format!("{frame:?}"));
    }
    // COMMAND_LONG: no frame, AMSL; lat/lon as the floats sent.
    let at = boot.offset(5.0, 6.0, 0.75);
    let (lat, lon, alt) = (at.lat as f32, at.lon as f32, at.alt as f32);
    g.accept(MavCmd::MAV_CMD_DO_SET_HOME, [0.0, N, N, N, lat, lon, alt]);
    let sent = Geo {
        lat: lat as f64,
        lon: lon as f64,
        alt: alt as f64,
    };
    home_is(&mut g, sent, "COMMAND_LONG");
    // A local frame: refused with the frame result and a reason; home stays.
    let local = Geo {
        lat: 1e-3,
        lon: 2e-3,
        alt: 2.0,
    };
    assert_eq!(
        g.command_int(
            MavCmd::MAV_CMD_DO_SET_HOME,
            MavFrame::MAV_FRAME_LOCAL_NED,
            [0.0, N, N, N],
            local
        ),
        MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME
    );
    assert!(g.says(2.0, "frame"));
    home_is(&mut g, sent, "after the refused local frame");
    // Non-finite position: DENIED, home stays.
    assert_eq!(
        g.command(MavCmd::MAV_CMD_DO_SET_HOME, [0.0, N, N, N, N, lon, alt]),
        MavResult::MAV_RESULT_DENIED
    );
    home_is(&mut g, sent, "after the refused NaN latitude");
    // param1 = 1: where the vehicle is (at rest at the boot position).
    g.accept(MavCmd::MAV_CMD_DO_SET_HOME, [1.0, N, N, N, N, N, N]);
    home_is(&mut g, boot, "use current");
}

#[test]
fn flight_termination_drops_the_vehicle_and_keeps_it_down() {
    let mut g = Gcs::start(5.0);
    // Disarmed: DENIED.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_DO_FLIGHTTERMINATION,
            [1.0, N, N, N, N, N, N]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert!(g.says(2.0, "not armed"));
    let up = g.take_off();
    // param1 <= 0.5 does not terminate.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_DO_FLIGHTTERMINATION,
            [0.0, N, N, N, N, N, N]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert!(armed(&g.heartbeat()));
    g.accept(
        MavCmd::MAV_CMD_DO_FLIGHTTERMINATION,
        [1.0, N, N, N, N, N, N],
    );
    // It falls: much faster than any landing (MPC_LAND_SPEED 0.7 m/s),
    // down to the ground, and is disarmed.
    let mut vz_max: f32 = 0.0;
    let mut z = f32::NAN;
    let mut disarmed = false;
    let end = Instant::now() + Duration::from_secs(10);
    while Instant::now() < end && !(disarmed && z > -0.1) {
        for m in g.recv() {
            match m {
                MavMessage::LOCAL_POSITION_NED(p) => {
                    vz_max = vz_max.max(p.vz);
                    z = p.z;
                }
                MavMessage::HEARTBEAT(h) => disarmed = !armed(&h),
                _ => {}
            }
        }
    }
    assert!(disarmed, "still armed after the termination");
    // PX4's HEARTBEAT says so, disarmed too (streams/HEARTBEAT.hpp).
    assert_eq!(
        g.heartbeat().system_status,
        MavState::MAV_STATE_FLIGHT_TERMINATION
    );
    assert!(z > -0.1, "not on the ground: z {z} m (NED)");
    let free_fall = (2.0 * 9.80665 * (up - 0.5)).sqrt() as f32;
    assert!(
        vz_max > 0.8 * free_fall.min(3.0),
        "fell at most at {vz_max} m/s"
    );
    // Stays down: arming and take-off are refused, with the reason.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, N, N, N, N, N, N]
        ),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert!(g.says(2.0, "flight terminated"));
    assert_eq!(
        g.command(MavCmd::MAV_CMD_NAV_TAKEOFF, [N; 7]),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert!(!armed(&g.heartbeat()));
    // A reboot clears it.
    g.accept(
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        [1.0, N, N, N, N, N, N],
    );
    assert_eq!(g.heartbeat().system_status, MavState::MAV_STATE_STANDBY);
    g.accept(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, N, N, N, N, N, N],
    );
}

fn mission_item(seq: u16, at: Geo, boot: Geo) -> MISSION_ITEM_INT_DATA {
    waypoint(seq, at.lat, at.lon, (at.alt - boot.alt) as f32)
}

/// The stored mission: (x, y, z, command, frame) of each item.
fn stored(g: &mut Gcs) -> Vec<(i32, i32, f32, MavCmd, MavFrame)> {
    let items = download(g);
    ack_download(g);
    items
        .into_iter()
        .map(|i| (i.x, i.y, i.z, i.command, i.frame))
        .collect()
}

fn cruise(g: &mut Gcs) -> f32 {
    let id = coreg::mavlink::encode_char_array("MPC_XY_CRUISE");
    g.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: id,
    }));
    match g.wait(
        3.0,
        |m| matches!(m, MavMessage::PARAM_VALUE(v) if *v.param_id == *id),
    ) {
        Some(MavMessage::PARAM_VALUE(v)) => v.param_value,
        _ => panic!("no PARAM_VALUE"),
    }
}

/// time_boot_ms of the next ATTITUDE.
fn boot_ms(g: &mut Gcs) -> u32 {
    match g.wait(2.0, |m| matches!(m, MavMessage::ATTITUDE(_))) {
        Some(MavMessage::ATTITUDE(a)) => a.time_boot_ms,
        _ => panic!("no ATTITUDE"),
    }
}

#[test]
fn reboot_restarts_on_the_ground_at_home_keeping_mission_and_parameters() {
    let mut g = Gcs::start(8.0);
    let boot = g.home();
    let items = [
        mission_item(0, boot.offset(2.0, 0.0, 3.0), boot),
        mission_item(1, boot.offset(2.0, 2.0, 3.0), boot),
    ];
    let messages: Vec<MavMessage> = items
        .iter()
        .cloned()
        .map(MavMessage::MISSION_ITEM_INT)
        .collect();
    assert_eq!(
        upload(&mut g, &messages, 5.0),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    let id = coreg::mavlink::encode_char_array("MPC_XY_CRUISE");
    g.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 3.25,
        target_system: 1,
        target_component: 1,
        param_id: id,
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    assert_eq!(cruise(&mut g), 3.25);
    // Fly away, land there, make that home.
    g.take_off();
    let away = boot.offset(-3.0, 4.0, 2.5);
    assert_eq!(
        reposition(&mut g, 1.0, N, away),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let (hit, last) = g.reaches(20.0, [-3.0, 4.0, -2.5], 0.3);
    assert!(hit, "not away: {last:?}");
    // Armed: DENIED, with the reason.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
            [1.0, N, N, N, N, N, N]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert!(g.says(2.0, "armed"));
    g.accept(MavCmd::MAV_CMD_NAV_LAND, [N; 7]);
    assert!(
        g.wait(40.0, |m| matches!(m, MavMessage::HEARTBEAT(h) if !armed(h)))
            .is_some(),
        "no auto-disarm after the landing"
    );
    g.accept(MavCmd::MAV_CMD_DO_SET_HOME, [1.0, N, N, N, N, N, N]);
    assert!((g.home().lat - boot.lat).abs() > 1e-5, "home did not move");
    // Shutdown: the simulator has no power control.
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
            [2.0, N, N, N, N, N, N]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert!(g.says(2.0, "Shutdown denied"));
    // Reboot: ACCEPTED; disarmed, HOLD, on the ground at the boot home.
    let before = boot_ms(&mut g);
    g.accept(
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        [1.0, N, N, N, N, N, N],
    );
    // The boot time restarts at 0 (a rebooted PX4's time_boot_ms) and
    // counts on. Before, the flight and landing took well over 10 s.
    let after = boot_ms(&mut g);
    assert!(before > 10_000, "time_boot_ms {before} before the reboot");
    assert!(after < 2_000, "time_boot_ms {after} just after the reboot");
    assert!(boot_ms(&mut g) > after);
    let h = g.heartbeat();
    assert!(!armed(&h));
    assert_eq!(h.custom_mode, HOLD);
    let (hit, last) = g.reaches(3.0, [0.0, 0.0, 0.0], 0.05);
    assert!(hit, "not back at home: {last:?}");
    let landed = g.wait(3.0, |m| {
        matches!(m, MavMessage::EXTENDED_SYS_STATE(e) if e.landed_state == MavLandedState::MAV_LANDED_STATE_ON_GROUND)
    });
    assert!(landed.is_some(), "not on the ground");
    let home = g.home();
    assert!(
        (home.lat - boot.lat).abs() < 1e-6 && (home.lon - boot.lon).abs() < 1e-6,
        "home {home:?} is not the boot home {boot:?}"
    );
    // Kept: the mission and the parameter.
    let stored = stored(&mut g);
    let sent: Vec<_> = items
        .iter()
        .map(|i| (i.x, i.y, i.z, i.command, i.frame))
        .collect();
    assert_eq!(stored, sent);
    assert_eq!(cruise(&mut g), 3.25);
}

#[test]
fn request_message_without_an_answer_is_denied_with_the_reason() {
    let mut g = Gcs::start(8.0);
    let ask = |g: &mut Gcs, id: f32, p2: f32| {
        g.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, [id, p2, N, N, N, N, 0.0])
    };
    // PX4 MavlinkReceiver::handle_request_message_command: DENIED when no
    // stream has the id, or when the stream has nothing to send.
    // An id nothing here sends (DEBUG_VECT, 250):
    assert_eq!(ask(&mut g, 250.0, N), MavResult::MAV_RESULT_DENIED);
    assert!(g.says(2.0, "message 250 is not available"));
    // POSITION_TARGET_GLOBAL_INT on the ground, disarmed: no target.
    assert_eq!(ask(&mut g, 87.0, N), MavResult::MAV_RESULT_DENIED);
    assert!(g.says(2.0, "message 87 is not available"));
    // AVAILABLE_MODES past the last index.
    assert_eq!(ask(&mut g, 435.0, 200.0), MavResult::MAV_RESULT_DENIED);
    assert!(g.says(2.0, "message 435 is not available"));
    // What is there is still answered: ACCEPTED and the message.
    assert_eq!(ask(&mut g, 242.0, N), MavResult::MAV_RESULT_ACCEPTED);
    assert!(g
        .wait(2.0, |m| matches!(m, MavMessage::HOME_POSITION(_)))
        .is_some());
}
