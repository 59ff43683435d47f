//! Tests of the COMMAND_LONG / COMMAND_INT decoder.

#![allow(deprecated)]
use super::*;
use crate::autopilot::FlightMode;

fn ctx() -> Context {
    Context {
        origin: GeoOrigin::PX4_DEFAULT,
        home: Vec3::zeros(),
        position: Vec3::new(1.0, 2.0, 3.0),
        rate_ref: (30.0, false),
    }
}

fn long(command: u32, p: [f32; 7]) -> CommandArgs {
    CommandArgs {
        command,
        p: [p[0], p[1], p[2], p[3]],
        x: p[4] as f64,
        y: p[5] as f64,
        z: p[6],
        frame: None,
    }
}

#[test]
fn mavsdk_style_nan_params_mean_defaults() {
    let n = f32::NAN;
    assert_eq!(
        decode(&long(22, [n; 7]), &ctx()),
        Action::Autopilot(Command::Takeoff { altitude: None })
    );
    assert_eq!(
        decode(&long(400, [1.0, n, n, n, n, n, n]), &ctx()),
        Action::Autopilot(Command::Arm)
    );
    assert_eq!(
        decode(&long(400, [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::Disarm { force: true })
    );
    // Reposition with NaN everything: hold where the vehicle is, no mode
    // change (NaN flags), default speed, keep the heading.
    assert_eq!(
        decode(&long(192, [n; 7]), &ctx()),
        Action::Autopilot(Command::Reposition(Reposition {
            target: Vec3::new(1.0, 2.0, 3.0),
            speed: None,
            yaw: None,
            change_mode: false,
        }))
    );
}

#[test]
fn takeoff_altitude_amsl_or_relative() {
    let c = ctx();
    let amsl = (c.origin.alt_m + 10.0) as f32;
    assert_eq!(
        decode(&long(22, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, amsl]), &c),
        Action::Autopilot(Command::Takeoff {
            altitude: Some(10.0)
        })
    );
    assert_eq!(
        decode(&long(22, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]), &c),
        Action::Autopilot(Command::Takeoff {
            altitude: Some(5.0)
        })
    );
}

#[test]
fn set_mode_px4_and_refusals() {
    assert_eq!(
        decode(&long(176, [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Mission))
    );
    assert_eq!(
        decode(&long(176, [29.0, 4.0, 5.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Rtl))
    );
    assert!(matches!(
        decode(&long(176, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Denied(_)
    ));
    assert_eq!(decode(&long(12345, [0.0; 7]), &ctx()), Action::Unsupported);
}

#[test]
#[allow(deprecated)]
fn set_mode_message_is_do_set_mode_with_px4_main_and_sub_mode() {
    // QGC "Mission": base mode CUSTOM_MODE_ENABLED, main AUTO (4), sub MISSION (4).
    let d = SET_MODE_DATA {
        custom_mode: (4 << 16) | (4 << 24),
        target_system: 1,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    };
    let a = CommandArgs::from_set_mode(&d);
    assert_eq!(a.command, 176);
    assert_eq!(a.p[..3], [1.0, 4.0, 4.0]);
    assert_eq!(
        decode(&a, &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Mission))
    );
    // OFFBOARD is main mode 6 with no sub mode.
    let d = SET_MODE_DATA {
        custom_mode: 6 << 16,
        ..d
    };
    assert_eq!(
        decode(&CommandArgs::from_set_mode(&d), &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Offboard))
    );
}

#[test]
fn user_1_rate_reference() {
    assert_eq!(
        decode(&long(31010, [100.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::SetRateReference {
            hz: 100.0,
            fixed_rate: true
        })
    );
    // NaN mode keeps the current one.
    assert_eq!(
        decode(
            &long(31010, [50.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
            &ctx()
        ),
        Action::Autopilot(Command::SetRateReference {
            hz: 50.0,
            fixed_rate: false
        })
    );
    assert!(matches!(
        decode(&long(31010, [5000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Denied(r) if r.contains("outside")
    ));
}

#[test]
fn reposition_global_int() {
    let c = ctx();
    let (lat, lon, _) = c.origin.to_global(&Vec3::new(10.0, -5.0, 0.0));
    let a = CommandArgs {
        command: 192,
        p: [-1.0, 1.0, 0.0, f32::NAN],
        x: (lat * 1e7).round() * 1e-7,
        y: (lon * 1e7).round() * 1e-7,
        z: 4.0,
        frame: Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
    };
    match decode(&a, &c) {
        Action::Autopilot(Command::Reposition(r)) => {
            assert!(
                (r.target - Vec3::new(10.0, -5.0, 4.0)).norm() < 0.02,
                "{r:?}"
            );
            assert!(r.change_mode);
            assert_eq!((r.speed, r.yaw), (None, None));
        }
        other => panic!("{other:?}"),
    }
}

fn int(command: MavCmd, frame: MavFrame, p: [f32; 4], lat: f64, lon: f64, z: f32) -> CommandArgs {
    CommandArgs::from_int(&COMMAND_INT_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        current: 0,
        autocontinue: 0,
    })
}

#[test]
fn mavsdk_goto_location_is_a_mode_changing_reposition_with_a_radian_yaw() {
    // What MAVSDK 4.1.0's goto_location(47.3978, 8.5457, 495, 90 deg) sends
    // (recorded from the library): frame GLOBAL, param2 1, param4 pi/2.
    let c = ctx();
    let n = f32::NAN;
    let a = int(
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavFrame::MAV_FRAME_GLOBAL,
        [n, 1.0, n, std::f32::consts::FRAC_PI_2],
        47.3978,
        8.5457,
        495.0,
    );
    let Action::Autopilot(Command::Reposition(r)) = decode(&a, &c) else {
        panic!("{:?}", decode(&a, &c))
    };
    let expected = c.origin.to_local(47.3978, 8.5457, 495.0);
    assert!((r.target - expected).norm() < 0.02, "{r:?} vs {expected:?}");
    assert!(r.change_mode);
    assert_eq!(r.speed, None);
    // East in NED (pi/2) is ENU yaw 0.
    assert!(r.yaw.unwrap().abs() < 1e-6, "{r:?}");
}

#[test]
fn reposition_flags_speed_and_unsupported_bits() {
    let n = f32::NAN;
    let c = ctx();
    let with = |p1: f32, p2: f32| decode(&long(192, [p1, p2, n, n, n, n, n]), &c);
    let Action::Autopilot(Command::Reposition(r)) = with(3.5, 0.0) else {
        panic!()
    };
    assert_eq!((r.speed, r.change_mode), (Some(3.5), false));
    let Action::Autopilot(Command::Reposition(r)) = with(-1.0, 1.0) else {
        panic!()
    };
    assert_eq!((r.speed, r.change_mode), (None, true));
    // RELATIVE_YAW (2) and unknown bits: UNSUPPORTED, with the reason.
    for flags in [2.0, 3.0, 8.0] {
        assert!(
            matches!(with(n, flags), Action::Refused(MavResult::MAV_RESULT_UNSUPPORTED, ref r) if r.contains("flags")),
            "{flags}"
        );
    }
}

#[test]
fn set_home_altitude_is_amsl_in_every_global_frame() {
    let c = Context {
        home: Vec3::new(3.0, -2.0, 1.5),
        ..ctx()
    };
    let (lat, lon, amsl) = (47.3981234, 8.5461234, 492.25);
    let expected = c.origin.to_local(lat, lon, amsl as f64);
    assert!((expected.z - (amsl as f64 - c.origin.alt_m)).abs() < 1e-9);
    for frame in [
        MavFrame::MAV_FRAME_GLOBAL,
        MavFrame::MAV_FRAME_GLOBAL_INT,
        // What MAVSDK's set_home sends (the CommandInt default frame).
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ] {
        let a = int(
            MavCmd::MAV_CMD_DO_SET_HOME,
            frame,
            [0.0, f32::NAN, f32::NAN, f32::NAN],
            lat,
            lon,
            amsl,
        );
        match decode(&a, &c) {
            Action::Autopilot(Command::SetHome(h)) => {
                assert!(
                    (h - expected).norm() < 0.01,
                    "{frame:?}: {h:?} vs {expected:?}"
                )
            }
            other => panic!("{frame:?}: {other:?}"),
        }
    }
    // COMMAND_LONG (no frame): AMSL too.
    let a = long(179, [0.0, 0.0, 0.0, 0.0, lat as f32, lon as f32, amsl]);
    let Action::Autopilot(Command::SetHome(h)) = decode(&a, &c) else {
        panic!()
    };
    assert!((h.z - expected.z).abs() < 1e-3, "{h:?}");
}

#[test]
fn set_home_current_local_frames_and_bad_values() {
    let c = ctx();
    let n = f32::NAN;
    // param1 = 1: the vehicle's position, whatever else is sent.
    assert_eq!(
        decode(&long(179, [1.0, n, n, n, 0.0, 0.0, n]), &c),
        Action::Autopilot(Command::SetHome(c.position))
    );
    for frame in [MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_LOCAL_ENU] {
        let a = int(
            MavCmd::MAV_CMD_DO_SET_HOME,
            frame,
            [0.0; 4],
            0.001,
            0.001,
            2.0,
        );
        assert!(
            matches!(decode(&a, &c), Action::Refused(MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME, ref r) if r.contains("frame")),
            "{frame:?}"
        );
    }
    for (lat, lon, alt) in [(n, 8.5, 490.0), (47.4, 8.5, n), (95.0, 8.5, 490.0)] {
        assert!(
            matches!(
                decode(&long(179, [0.0, 0.0, 0.0, 0.0, lat, lon, alt]), &c),
                Action::Denied(_)
            ),
            "{lat} {lon} {alt}"
        );
    }
}

#[test]
fn termination_and_reboot_params_as_px4_reads_them() {
    let n = f32::NAN;
    let cmd = |c: u32, p1: f32| decode(&long(c, [p1, n, n, n, n, n, n]), &ctx());
    assert_eq!(cmd(185, 1.0), Action::Autopilot(Command::FlightTermination));
    for p1 in [0.0, 0.5, n, -1.0] {
        assert!(matches!(cmd(185, p1), Action::Denied(_)), "{p1}");
    }
    assert_eq!(
        cmd(246, 0.0),
        Action::RebootShutdown(RebootRequest::Nothing)
    );
    assert_eq!(cmd(246, 1.0), Action::RebootShutdown(RebootRequest::Reboot));
    // Truncated as PX4's `const int param1 = cmd.param1`.
    assert_eq!(cmd(246, 1.7), Action::RebootShutdown(RebootRequest::Reboot));
    assert_eq!(
        cmd(246, 2.0),
        Action::RebootShutdown(RebootRequest::Shutdown)
    );
    assert_eq!(
        cmd(246, 3.0),
        Action::RebootShutdown(RebootRequest::Bootloader)
    );
    for p1 in [n, 4.0, -1.0, f32::INFINITY] {
        assert!(matches!(cmd(246, p1), Action::Denied(_)), "{p1}");
    }
}

#[test]
fn orbit_altitude_is_amsl_in_any_frame_as_px4_reads_it() {
    // MAVSDK's do_orbit: COMMAND_INT, frame GLOBAL_RELATIVE_ALT (the
    // struct's default), z = AMSL altitude 10 m above the origin.
    let c = Context {
        home: Vec3::new(0.0, 0.0, 2.0),
        ..ctx()
    };
    let (lat, lon, _) = c.origin.to_global(&Vec3::new(-40.0, 30.0, 0.0));
    for frame in [
        None,
        Some(MavFrame::MAV_FRAME_GLOBAL),
        Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT),
        Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
    ] {
        let a = CommandArgs {
            command: 34,
            p: [10.0, 2.0, 0.0, f32::NAN],
            x: lat,
            y: lon,
            z: (c.origin.alt_m + 10.0) as f32,
            frame,
        };
        match decode(&a, &c) {
            Action::Autopilot(Command::Orbit(o)) => {
                assert!(
                    (o.center - Vec3::new(-40.0, 30.0, 10.0)).norm() < 0.05,
                    "{frame:?}: {:?}",
                    o.center
                );
                assert_eq!(o.radius, Some(10.0));
            }
            other => panic!("{frame:?}: {other:?}"),
        }
    }
}

#[test]
fn standard_mode_requests_and_the_modes_list() {
    // MAV_CMD_DO_SET_STANDARD_MODE: POSITION_HOLD (1) is POSCTL, SAFE_RECOVERY
    // (5) is RTL; CRUISE (3), a fixed-wing mode, is refused with the reason.
    assert_eq!(
        decode(&long(262, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Position))
    );
    assert_eq!(
        decode(&long(262, [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Autopilot(Command::SetMode(FlightMode::Rtl))
    );
    assert!(matches!(
        decode(&long(262, [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::Denied(r) if r.contains("not offered")
    ));
    // REQUEST_MESSAGE carries param2 (AVAILABLE_MODES' index).
    assert_eq!(
        decode(&long(512, [435.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]), &ctx()),
        Action::RequestMessage(435, 2.0)
    );
}

#[test]
fn location_commands_share_one_frame_rule() {
    // Home 2 m above the origin; the target 10 m east, 20 m north, and an
    // altitude of 5 m in the frame's reference. Expected local z, worked out
    // by hand from the rule in the module docs: AMSL 5 m is 483 m below the
    // origin (488 m AMSL), 5 m above home is z = 7 m.
    let c = Context {
        home: Vec3::new(0.0, 0.0, 2.0),
        ..ctx()
    };
    let (lat, lon, _) = c.origin.to_global(&Vec3::new(10.0, 20.0, 0.0));
    let amsl_z = 5.0 - 488.0;
    let above_home_z = 7.0;
    use MavFrame::*;
    let global = [
        (MAV_FRAME_GLOBAL, amsl_z, amsl_z),
        (MAV_FRAME_GLOBAL_INT, amsl_z, amsl_z),
        // (DO_REPOSITION / NAV_TAKEOFF, DO_ORBIT / DO_SET_HOME)
        (MAV_FRAME_GLOBAL_RELATIVE_ALT, above_home_z, amsl_z),
        (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, above_home_z, amsl_z),
    ];
    let z_of = |a: &CommandArgs| match decode(a, &c) {
        Action::Autopilot(Command::Reposition(r)) => r.target.z,
        Action::Autopilot(Command::Orbit(o)) => o.center.z,
        Action::Autopilot(Command::SetHome(h)) => h.z,
        // Takeoff altitudes are above home; as local z:
        Action::Autopilot(Command::Takeoff { altitude: Some(h) }) => c.home.z + h,
        other => panic!("{other:?}"),
    };
    for (frame, guided_z, amsl_only_z) in global {
        for (cmd, want) in [
            (MavCmd::MAV_CMD_DO_REPOSITION, guided_z),
            (MavCmd::MAV_CMD_DO_ORBIT, amsl_only_z),
            (MavCmd::MAV_CMD_DO_SET_HOME, amsl_only_z),
        ] {
            let a = int(cmd, frame, [0.0, 0.0, 0.0, f32::NAN], lat, lon, 5.0);
            let z = z_of(&a);
            assert!(
                (z - want).abs() < 1e-3,
                "{cmd:?} {frame:?}: z {z} want {want}"
            );
        }
    }
    // NAV_TAKEOFF: 5 m in a RELATIVE_ALT frame is 5 m above home; in an AMSL
    // frame 5 m is below home, so it is read as above home too (the
    // ArduPilot habit), while 500 m AMSL is 10 m above home.
    for (frame, z, above_home) in [
        (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 5.0, 5.0),
        (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 500.0, 500.0),
        (MAV_FRAME_GLOBAL, 5.0, 5.0),
        (MAV_FRAME_GLOBAL_INT, 500.0, 10.0),
    ] {
        let a = int(MavCmd::MAV_CMD_NAV_TAKEOFF, frame, [0.0; 4], 0.0, 0.0, z);
        assert_eq!(
            decode(&a, &c),
            Action::Autopilot(Command::Takeoff {
                altitude: Some(above_home)
            }),
            "{frame:?} {z}"
        );
    }
    // Every other frame: COMMAND_UNSUPPORTED_MAV_FRAME, naming the frame,
    // for all four commands (local x/y are never read as lat/lon).
    for frame in [
        MAV_FRAME_LOCAL_NED,
        MAV_FRAME_LOCAL_ENU,
        MAV_FRAME_MISSION,
        MAV_FRAME_GLOBAL_TERRAIN_ALT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        MAV_FRAME_BODY_FRD,
    ] {
        for cmd in [
            MavCmd::MAV_CMD_DO_REPOSITION,
            MavCmd::MAV_CMD_DO_ORBIT,
            MavCmd::MAV_CMD_DO_SET_HOME,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
        ] {
            let a = int(cmd, frame, [0.0; 4], lat, lon, 5.0);
            let name = format!("{frame:?}");
            assert!(
                matches!(decode(&a, &c), Action::Refused(MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME, ref r) if r.contains(&name)),
                "{cmd:?} {frame:?}: {:?}",
                decode(&a, &c)
            );
        }
    }
}
