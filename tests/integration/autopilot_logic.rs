//! The autopilot's decisions on synthetic states (no plant): every refusal
//! path, idempotent duplicates, mission-status derivation, crash detection,
//! timers, and hostile input.

use crate::autopilot_scenarios::scenario_params;
use coreg::autopilot::*;
use coreg::model::{idx, PhysState, Vec3};

fn ap() -> Autopilot {
    Autopilot::new(scenario_params(), Vec3::zeros()).unwrap()
}

fn at(z: f64) -> PhysState {
    let mut x = PhysState::zeros();
    x[idx::Z] = z;
    x
}

fn wp(seq: u16, x: f64) -> MissionItem {
    MissionItem {
        seq,
        item: NavItem::Waypoint {
            position: Vec3::new(x, 0.0, 2.0),
            hold_s: 0.0,
            acceptance_radius: 0.0,
            yaw: None,
        },
    }
}

fn denied(r: Result<Accepted, Refusal>, kind: RefusalKind, text: &str) {
    let e = r.expect_err("refused");
    assert_eq!(e.kind, kind, "{}", e.reason);
    assert!(
        e.reason.contains(text),
        "reason {:?} lacks {text:?}",
        e.reason
    );
}

/// Armed and airborne at 2.5 m (take-off commanded, state in the air).
fn flying() -> Autopilot {
    let mut a = ap();
    a.handle(0.0, &at(0.0), Command::Arm).unwrap();
    a.handle(0.0, &at(0.0), Command::Takeoff { altitude: None })
        .unwrap();
    for k in 0..10 {
        a.update(0.02 * k as f64, &at(2.5));
    }
    assert_ne!(a.landed_state(), LandedState::OnGround);
    a
}

#[test]
fn boots_disarmed_in_hold_on_the_ground_with_motors_off() {
    let mut a = ap();
    assert_eq!(a.mode(), FlightMode::Hold);
    assert!(!a.armed());
    assert_eq!(a.landed_state(), LandedState::OnGround);
    assert_eq!(a.home(), Vec3::zeros());
    let out = a.update(0.0, &at(0.0));
    assert_eq!(out.motors, MotorCommand::Off);
    assert_eq!(out.rate_ref, (30.0, false));
    assert_eq!(out.reference.rate_ref, Some(30.0));
    assert_eq!(a.mission_status().state, MissionState::NoMission);
    // Armed on the ground: still idle until a take-off.
    a.handle(0.1, &at(0.0), Command::Arm).unwrap();
    assert_eq!(a.update(0.1, &at(0.0)).motors, MotorCommand::Off);
    a.handle(
        0.2,
        &at(0.0),
        Command::Takeoff {
            altitude: Some(3.0),
        },
    )
    .unwrap();
    let out = a.update(0.2, &at(0.0));
    assert_eq!(out.motors, MotorCommand::Flying);
    assert_eq!(a.landed_state(), LandedState::Takeoff);
}

#[test]
fn every_refusal_says_why() {
    let g = at(0.0);
    let mut a = ap();
    // State-dependent refusals are TEMPORARILY_REJECTED, as PX4's commander.
    denied(
        a.handle(0.0, &g, Command::MissionStart { first_item: None }),
        RefusalKind::TemporarilyRejected,
        "no mission",
    );
    denied(
        a.handle(0.0, &g, Command::SetMode(FlightMode::Mission)),
        RefusalKind::TemporarilyRejected,
        "no mission",
    );
    for hz in [0.5, 2000.0, f64::NAN, f64::INFINITY, -30.0] {
        denied(
            a.handle(
                0.0,
                &g,
                Command::SetRateReference {
                    hz,
                    fixed_rate: false,
                },
            ),
            RefusalKind::Denied,
            "outside [1, 1000] Hz",
        );
    }
    denied(
        a.handle(0.0, &g, Command::SetMode(FlightMode::Offboard)),
        RefusalKind::TemporarilyRejected,
        "no setpoint",
    );
    a.handle(
        0.0,
        &g,
        Command::OffboardSetpoint {
            position: Vec3::new(0.0, 0.0, 1.0),
            velocity: None,
        },
    )
    .unwrap();
    denied(
        a.handle(2.0, &g, Command::SetMode(FlightMode::Offboard)),
        RefusalKind::TemporarilyRejected,
        "no setpoint",
    );
    for v in [0.0, -1.0, f64::NAN, 100.0] {
        denied(
            a.handle(0.0, &g, Command::ChangeSpeed(v)),
            RefusalKind::Denied,
            "Change speed denied",
        );
    }
    denied(
        a.handle(
            0.0,
            &g,
            Command::Reposition(Reposition::to(Vec3::new(1.0, 0.0, 2.0))),
        ),
        RefusalKind::TemporarilyRejected,
        "not flying",
    );
    denied(
        a.handle(
            0.0,
            &g,
            Command::Reposition(Reposition::to(Vec3::new(f64::NAN, 0.0, 2.0))),
        ),
        RefusalKind::Denied,
        "not finite",
    );
    denied(
        a.handle(
            0.0,
            &g,
            Command::SetHome(Vec3::new(0.0, f64::INFINITY, 0.0)),
        ),
        RefusalKind::Denied,
        "not finite",
    );
    denied(
        a.handle(
            0.0,
            &g,
            Command::OffboardSetpoint {
                position: Vec3::zeros(),
                velocity: Some(Vec3::new(f64::NAN, 0.0, 0.0)),
            },
        ),
        RefusalKind::Denied,
        "not finite",
    );
    denied(
        a.handle(0.0, &g, Command::SetCurrentItem(3)),
        RefusalKind::Denied,
        "no mission item 3",
    );
    a.replace_mission(vec![wp(0, 1.0)]).unwrap();
    denied(
        a.handle(
            0.0,
            &g,
            Command::MissionStart {
                first_item: Some(7),
            },
        ),
        RefusalKind::Denied,
        "no mission item 7",
    );
    // Arming while the vehicle still moves.
    let mut moving = at(0.0);
    moving[idx::VX] = 1.0;
    denied(
        a.handle(0.0, &moving, Command::Arm),
        RefusalKind::TemporarilyRejected,
        "moving",
    );
    // Every refusal of a command is also an event for STATUSTEXT, with the
    // same text. The non-finite offboard setpoint is the one exception:
    // setpoints have no ACK and stream at 10-50 Hz, so the link announces
    // its reason once per run of bad setpoints (`setpoint_unusable`).
    let events = a.update(0.0, &g).events;
    let refused = events
        .iter()
        .filter(|e| e.kind == EventKind::Refused)
        .count();
    assert_eq!(refused, 19);
    assert!(!events
        .iter()
        .any(|e| e.text == "Offboard setpoint not finite"));
    assert!(a.setpoint_unusable("Offboard setpoint not finite"));
    assert!(!a.setpoint_unusable("Offboard setpoint not finite"));
    assert!(events.iter().all(|e| !e.text.is_empty()));
    // Nothing changed state.
    assert!(!a.armed());
    assert_eq!(a.mode(), FlightMode::Hold);
    assert_eq!(a.rate_reference(), (30.0, false));
}

#[test]
fn in_the_air_arming_and_unforced_disarming_are_temporarily_rejected() {
    let mut a = flying();
    let air = at(2.5);
    denied(
        a.handle(1.0, &air, Command::Disarm { force: false }),
        RefusalKind::TemporarilyRejected,
        "in air",
    );
    assert!(a.armed());
    assert_eq!(
        a.handle(1.0, &air, Command::Disarm { force: true }),
        Ok(Accepted { changed: true })
    );
    assert!(!a.armed());
    assert_eq!(a.update(1.0, &air).motors, MotorCommand::Off);
    denied(
        a.handle(1.02, &air, Command::Arm),
        RefusalKind::TemporarilyRejected,
        "not landed",
    );
}

#[test]
fn rate_reference_in_range_is_applied() {
    let mut a = ap();
    let g = at(0.0);
    let cmd = Command::SetRateReference {
        hz: 1000.0,
        fixed_rate: true,
    };
    assert_eq!(a.handle(0.0, &g, cmd), Ok(Accepted { changed: true }));
    assert_eq!(a.handle(0.0, &g, cmd), Ok(Accepted { changed: false }));
    let out = a.update(0.0, &g);
    assert_eq!(out.rate_ref, (1000.0, true));
    assert_eq!(out.reference.rate_ref, Some(1000.0));
    // Limits come from the [cyber] section of the params file.
    let cyber = coreg::model::Params::hummingbird().cyber.unwrap();
    let p = AutopilotParams::with_cyber(&cyber);
    assert_eq!(
        (p.cps_rate_min, p.cps_rate_max, p.cps_rate_ref),
        (1.0, 1000.0, 30.0)
    );
}

#[test]
fn duplicate_commands_are_idempotent() {
    let g = at(0.0);
    let same = Ok(Accepted { changed: false });
    let mut a = ap();
    assert_eq!(a.handle(0.0, &g, Command::Disarm { force: false }), same);
    a.handle(0.0, &g, Command::Arm).unwrap();
    assert_eq!(a.handle(0.0, &g, Command::Arm), same);
    a.handle(0.0, &g, Command::Takeoff { altitude: None })
        .unwrap();
    // A retransmitted take-off while taking off: accepted again, no change.
    assert_eq!(a.handle(0.1, &g, Command::Takeoff { altitude: None }), same);
    let mut events = a.update(0.2, &at(1.0)).events;
    a.handle(0.3, &at(1.0), Command::SetMode(FlightMode::Hold))
        .unwrap();
    assert_eq!(
        a.handle(0.3, &at(1.0), Command::SetMode(FlightMode::Hold)),
        same
    );
    a.handle(0.4, &at(1.0), Command::ReturnToLaunch).unwrap();
    assert_eq!(a.handle(0.4, &at(1.0), Command::ReturnToLaunch), same);
    assert_eq!(
        a.handle(0.4, &at(1.0), Command::SetMode(FlightMode::Rtl)),
        same
    );
    a.handle(0.5, &at(1.0), Command::Land).unwrap();
    assert_eq!(a.handle(0.5, &at(1.0), Command::Land), same);
    a.replace_mission(vec![wp(0, 1.0), wp(1, 2.0)]).unwrap();
    a.handle(0.6, &at(1.0), Command::MissionStart { first_item: None })
        .unwrap();
    assert_eq!(
        a.handle(0.6, &at(1.0), Command::SetMode(FlightMode::Mission)),
        same
    );
    events.extend(a.update(0.6, &at(1.0)).events);
    let count = |k: EventKind| events.iter().filter(|e| e.kind == k).count();
    assert_eq!(count(EventKind::Armed), 1);
    let modes: Vec<FlightMode> = events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::ModeChanged { to, .. } => Some(to),
            _ => None,
        })
        .collect();
    assert_eq!(
        modes,
        vec![
            FlightMode::Takeoff,
            FlightMode::Hold,
            FlightMode::Rtl,
            FlightMode::Land,
            FlightMode::Mission
        ]
    );
}

#[test]
fn mission_status_follows_px4s_derivation() {
    let mut a = ap();
    let g = at(0.0);
    let s = a.mission_status();
    assert_eq!(
        (s.state, s.mode, s.total),
        (MissionState::NoMission, MissionMode::Unknown, 0)
    );
    a.replace_mission(vec![wp(10, 1.0), wp(11, 2.0), wp(12, 3.0)])
        .unwrap();
    let s = a.mission_status();
    assert_eq!(
        (s.state, s.mode, s.total, s.current_seq),
        (MissionState::NotStarted, MissionMode::Suspended, 3, 10)
    );
    // MISSION mode while disarmed is allowed (arming then starts it).
    a.handle(0.0, &g, Command::SetMode(FlightMode::Mission))
        .unwrap();
    assert_eq!(a.mission_status().mode, MissionMode::InMission);
    assert_eq!(a.mission_status().state, MissionState::NotStarted);
    a.handle(0.0, &g, Command::Arm).unwrap();
    a.update(0.0, &g);
    assert_eq!(a.mission_status().state, MissionState::Active);
    assert_eq!(a.landed_state(), LandedState::Takeoff);
    a.update(0.02, &at(0.5));
    a.handle(0.04, &at(1.0), Command::SetMode(FlightMode::Hold))
        .unwrap();
    let s = a.mission_status();
    assert_eq!(
        (s.state, s.mode),
        (MissionState::Paused, MissionMode::Suspended)
    );
    a.handle(0.04, &at(1.0), Command::SetCurrentItem(12))
        .unwrap();
    assert_eq!(a.mission_status().current_seq, 12);
    a.clear_mission();
    assert_eq!(a.mission_status().state, MissionState::NoMission);
}

#[test]
fn bad_missions_are_refused_and_the_active_one_kept() {
    let mut a = ap();
    a.replace_mission(vec![wp(0, 1.0), wp(1, 2.0)]).unwrap();
    let bad: Vec<(Vec<MissionItem>, &str)> = vec![
        (
            vec![MissionItem {
                seq: 0,
                item: NavItem::Waypoint {
                    position: Vec3::new(f64::NAN, 0.0, 1.0),
                    hold_s: 0.0,
                    acceptance_radius: 0.0,
                    yaw: None,
                },
            }],
            "mission item 0 (seq 0): waypoint position",
        ),
        (
            vec![
                wp(0, 1.0),
                MissionItem {
                    seq: 1,
                    item: NavItem::SetRateReference {
                        hz: 5000.0,
                        fixed_rate: false,
                    },
                },
            ],
            "mission item 1 (seq 1): rate reference 5000 Hz outside",
        ),
        (vec![wp(0, 1.0), wp(0, 2.0)], "seq 0 appears twice"),
        (
            vec![MissionItem {
                seq: 0,
                item: NavItem::SetCurrent { seq: 9 },
            }],
            "jumps to seq 9",
        ),
        (
            vec![MissionItem {
                seq: 0,
                item: NavItem::Delay { seconds: -1.0 },
            }],
            "delay -1 s",
        ),
        (
            vec![MissionItem {
                seq: 0,
                item: NavItem::Takeoff { altitude: -2.0 },
            }],
            "take-off altitude",
        ),
    ];
    for (items, text) in bad {
        let e = a.replace_mission(items).unwrap_err().to_string();
        assert!(e.contains(text), "{e:?} lacks {text:?}");
        assert_eq!(a.mission().len(), 2);
        assert_eq!(a.mission_status().state, MissionState::NotStarted);
    }
}

#[test]
fn crash_by_tilt_or_ground_impact_disarms() {
    let mut a = flying();
    let mut x = at(2.0);
    x[idx::PHI] = 70f64.to_radians();
    let out = a.update(1.0, &x);
    assert_eq!(out.motors, MotorCommand::Off);
    assert!(!a.armed());
    assert!(out
        .events
        .iter()
        .any(|e| e.kind == EventKind::Failsafe(Failsafe::Crash) && e.text.contains("tilt 70")));

    let mut a = flying();
    let mut falling = at(0.5);
    falling[idx::VZ] = -4.0;
    a.update(1.0, &falling);
    assert!(a.armed());
    let out = a.update(1.02, &at(0.0));
    assert!(!a.armed());
    assert!(out.events.iter().any(
        |e| e.kind == EventKind::Failsafe(Failsafe::Crash) && e.text.contains("impact at 4.0")
    ));
    // A crashed, disarmed vehicle at rest counts as landed again and may re-arm.
    a.update(1.1, &at(0.0));
    a.update(1.7, &at(0.0));
    assert_eq!(a.landed_state(), LandedState::OnGround);
    a.handle(1.8, &at(0.0), Command::Arm).unwrap();
}

#[test]
fn armed_without_take_off_disarms_after_com_disarm_prflt() {
    let mut a = ap();
    let g = at(0.0);
    a.handle(0.0, &g, Command::Arm).unwrap();
    let mut t = 0.0;
    while t < 9.9 {
        a.update(t, &g);
        t += 0.1;
    }
    assert!(a.armed());
    let out = a.update(10.0, &g);
    assert!(!a.armed());
    assert!(out
        .events
        .iter()
        .any(|e| e.kind == EventKind::Disarmed && e.text.contains("no take-off")));
}

#[test]
fn hostile_input_never_panics() {
    let mut a = flying();
    let mut nan = at(2.0);
    nan[idx::X] = f64::NAN;
    for t in [f64::NAN, -5.0, 1.0, f64::INFINITY, 0.5, 2.0] {
        let out = a.update(t, &nan);
        assert!(out.reference.position.iter().all(|v| v.is_finite()));
        let out = a.update(t, &at(2.0));
        assert!(out.reference.position.iter().all(|v| v.is_finite()));
    }
    // Commands with a non-finite state or time are judged, never poison the reference.
    let mut a2 = ap();
    assert!(a2.handle(f64::NAN, &nan, Command::Arm).is_err());
    let out = a2.update(0.0, &at(0.0));
    assert!(out.reference.position.iter().all(|v| v.is_finite()));
    // A jump cycle does not hang the control step.
    a.replace_mission(vec![MissionItem {
        seq: 0,
        item: NavItem::SetCurrent { seq: 0 },
    }])
    .unwrap();
    a.handle(3.0, &at(2.0), Command::MissionStart { first_item: None })
        .unwrap();
    for k in 0..5 {
        a.update(3.0 + 0.02 * k as f64, &at(2.0));
    }
    assert_eq!(a.mode(), FlightMode::Mission);
    assert!(Autopilot::new(
        AutopilotParams {
            nav_acc_rad: -1.0,
            ..Default::default()
        },
        Vec3::zeros()
    )
    .unwrap_err()
    .to_string()
    .contains("NAV_ACC_RAD"));
    assert!(Autopilot::new(AutopilotParams::default(), Vec3::new(f64::NAN, 0.0, 0.0)).is_err());
}

#[test]
fn a_take_off_item_below_the_vehicle_is_reached_at_once() {
    let mut a = flying();
    a.replace_mission(vec![
        MissionItem {
            seq: 0,
            item: NavItem::Takeoff { altitude: 1.0 },
        },
        wp(1, 0.0),
    ])
    .unwrap();
    a.handle(1.0, &at(2.5), Command::MissionStart { first_item: None })
        .unwrap();
    let mut events = Vec::new();
    for t in [1.0, 1.02, 1.04] {
        events.extend(a.update(t, &at(2.5)).events);
    }
    assert!(events.iter().any(|e| e.kind == EventKind::ItemReached(0)));
    assert_eq!(a.mission_status().current_seq, 1);
    assert_eq!(a.last_heartbeat(0), None);
    a.handle(1.1, &at(2.5), Command::GroundStationHeartbeat(3))
        .unwrap();
    assert_eq!(a.last_heartbeat(3), Some(1.1));
}

#[test]
fn a_take_off_interrupted_by_hold_counts_as_in_air() {
    let mut a = ap();
    a.handle(0.0, &at(0.0), Command::Arm).unwrap();
    a.handle(0.0, &at(0.0), Command::Takeoff { altitude: None })
        .unwrap();
    a.update(0.0, &at(0.0));
    a.update(0.5, &at(0.3));
    assert_eq!(a.landed_state(), LandedState::Takeoff);
    a.handle(0.5, &at(0.3), Command::SetMode(FlightMode::Hold))
        .unwrap();
    assert_eq!(a.landed_state(), LandedState::InAir);
    assert_eq!(a.update(0.52, &at(0.3)).motors, MotorCommand::Flying);
}

// ------------------------------------------- timed and trajectory missions

fn wp3(seq: u16, x: f64, y: f64, z: f64, hold_s: f64) -> MissionItem {
    MissionItem {
        seq,
        item: NavItem::Waypoint {
            position: Vec3::new(x, y, z),
            hold_s,
            acceptance_radius: f64::NAN,
            yaw: None,
        },
    }
}

/// The state of a vehicle that flies its reference exactly.
fn on_reference(r: &Reference) -> PhysState {
    let mut x = PhysState::zeros();
    for k in 0..3 {
        x[idx::X + k] = r.position[k];
        x[idx::VX + k] = r.velocity[k];
    }
    x
}

/// Airborne in HOLD at (0, 0, 2.5) with `mode` for missions: the
/// autopilot, its reference and the sim time, s.
/// MISSION_START with the vehicle exactly on reference `r` at time `t`.
fn start_mission(a: &mut Autopilot, t: f64, r: &Reference) {
    a.handle(
        t,
        &on_reference(r),
        Command::MissionStart { first_item: None },
    )
    .unwrap();
}

fn hovering(mode: MissionExecution) -> (Autopilot, Reference, f64) {
    let p = AutopilotParams {
        cps_mis_mode: mode,
        ..scenario_params()
    };
    let mut a = Autopilot::new(p, Vec3::zeros()).unwrap();
    a.handle(0.0, &at(0.0), Command::Arm).unwrap();
    a.handle(0.0, &at(0.0), Command::Takeoff { altitude: None })
        .unwrap();
    let mut r = a.update(0.0, &at(0.0)).reference;
    let mut t = 0.0;
    while a.mode() != FlightMode::Hold {
        t += 0.02;
        r = a.update(t, &on_reference(&r)).reference;
        assert!(t < 20.0, "take-off did not finish");
    }
    (a, r, t)
}

/// Fly a perfect follower at 50 Hz from `t0` until the mission finishes;
/// returns the (time, reference, events) of every instant.
fn follow(
    a: &mut Autopilot,
    mut r: Reference,
    t0: f64,
    t_max: f64,
) -> Vec<(f64, Reference, Vec<Event>)> {
    let mut out = Vec::new();
    let mut t = t0;
    while t < t0 + t_max {
        t += 0.02;
        let o = a.update(t, &on_reference(&r));
        r = o.reference;
        let done = o
            .events
            .iter()
            .any(|e| e.kind == EventKind::MissionFinished);
        out.push((t, r, o.events));
        if done {
            break;
        }
    }
    out
}

fn reached(trace: &[(f64, Reference, Vec<Event>)]) -> Vec<(u16, f64)> {
    trace
        .iter()
        .flat_map(|(t, _, ev)| {
            ev.iter().filter_map(move |e| match e.kind {
                EventKind::ItemReached(s) => Some((s, *t)),
                _ => None,
            })
        })
        .collect()
}

#[test]
fn trajectory_mode_flies_a_smooth_lspb_and_passes_items_in_order() {
    let (mut a, r, t0) = hovering(MissionExecution::Trajectory);
    a.replace_mission(vec![
        wp3(0, 4.0, 0.0, 2.5, 0.0),
        wp3(1, 4.0, 4.0, 3.0, 0.0),
        MissionItem {
            seq: 2,
            item: NavItem::SetRateReference {
                hz: 60.0,
                fixed_rate: false,
            },
        },
        wp3(3, 0.0, 4.0, 3.0, 0.0),
        wp3(4, 0.0, 0.0, 2.5, 0.0),
    ])
    .unwrap();
    start_mission(&mut a, t0, &r);
    let trace = follow(&mut a, r, t0, 60.0);
    let got = reached(&trace);
    let seqs: Vec<u16> = got.iter().map(|g| g.0).collect();
    assert_eq!(seqs, vec![0, 1, 3, 4]);
    assert_eq!(a.mission_status().state, MissionState::Complete);
    let planned = trace
        .iter()
        .flat_map(|(_, _, ev)| ev.iter())
        .filter(|e| e.text.starts_with("Trajectory: items 0-4"))
        .count();
    assert_eq!(planned, 1, "one trajectory segment through every waypoint");
    // Smooth: speed within 2 m/s, climb within 1 m/s, accelerations within
    // 1 m/s^2 per axis, the position moving only as fast as the velocity.
    let (mut vmax, mut amax, mut jump, mut ff_seen) = (0.0f64, 0.0f64, 0.0f64, false);
    for w in trace.windows(2) {
        let (r0, r1) = (&w[0].1, &w[1].1);
        vmax = vmax.max(r1.velocity.xy().norm());
        assert!(r1.velocity.z.abs() <= 1.0 + 1e-9);
        amax = amax.max(r1.acceleration.amax());
        ff_seen |= r1.acceleration.norm() > 0.1;
        jump = jump.max((r1.position - r0.position).norm());
    }
    assert!(vmax <= 2.0 + 1e-9 && vmax > 1.9, "peak speed {vmax}");
    assert!(amax <= 1.0 + 1e-9, "feed-forward {amax}");
    assert!(ff_seen, "no acceleration feed-forward");
    assert!(jump <= 2.0 * 0.02 + 1e-9, "reference jumped {jump} m");
    // The rate item applies as the trajectory passes waypoint 1.
    let t1 = got[1].1;
    let rate_at = |t: f64| {
        trace
            .iter()
            .find(|(tt, _, _)| *tt >= t)
            .and_then(|(_, r, _)| r.rate_ref)
    };
    assert_eq!(rate_at(t1 - 0.02), Some(30.0));
    assert_eq!(rate_at(t1 + 0.02), Some(60.0));
    // Pseudo waypoints: the reference passes through every waypoint.
    for (k, p) in [
        Vec3::new(4.0, 0.0, 2.5),
        Vec3::new(4.0, 4.0, 3.0),
        Vec3::new(0.0, 4.0, 3.0),
    ]
    .iter()
    .enumerate()
    {
        let d = trace
            .iter()
            .map(|(_, r, _)| (r.position - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 0.05, "waypoint {k} passed {d:.3} m away");
    }
}

#[test]
fn trajectory_segments_end_at_stopping_items() {
    let (mut a, r, t0) = hovering(MissionExecution::Trajectory);
    a.replace_mission(vec![
        wp3(0, 3.0, 0.0, 2.5, 0.0),
        wp3(1, 3.0, 3.0, 2.5, 1.0), // hold: the vehicle stops here
        wp3(2, 0.0, 3.0, 2.5, 0.0),
        MissionItem {
            seq: 3,
            item: NavItem::ChangeSpeed { speed: 1.0 },
        },
        wp3(4, 0.0, 0.0, 2.5, 0.0),
        wp3(5, 1.0, 0.0, 2.5, 0.0),
        MissionItem {
            seq: 6,
            item: NavItem::Delay { seconds: 1.0 },
        },
        wp3(7, 2.0, 0.0, 2.5, 0.0),
    ])
    .unwrap();
    start_mission(&mut a, t0, &r);
    let trace = follow(&mut a, r, t0, 80.0);
    let seqs: Vec<u16> = reached(&trace).iter().map(|g| g.0).collect();
    assert_eq!(seqs, vec![0, 1, 2, 4, 5, 6, 7]);
    let segments: Vec<String> = trace
        .iter()
        .flat_map(|(_, _, ev)| ev.iter())
        .filter(|e| e.text.starts_with("Trajectory: items"))
        .map(|e| e.text.clone())
        .collect();
    assert_eq!(segments.len(), 4, "{segments:#?}");
    assert!(segments[0].starts_with("Trajectory: items 0-1"));
    assert!(segments[1].starts_with("Trajectory: items 2-2"));
    assert!(segments[2].starts_with("Trajectory: items 4-5") && segments[2].contains("1.00 m/s"));
    assert!(segments[3].starts_with("Trajectory: items 7-7"));
}

#[test]
fn mission_mode_change_in_flight_waits_for_the_next_start() {
    let (mut a, r, t0) = hovering(MissionExecution::Reach);
    a.replace_mission(vec![wp3(0, 3.0, 0.0, 2.5, 0.0), wp3(1, 0.0, 0.0, 2.5, 0.0)])
        .unwrap();
    start_mission(&mut a, t0, &r);
    let o = a.update(t0 + 0.02, &on_reference(&r));
    let p = AutopilotParams {
        cps_mis_mode: MissionExecution::Trajectory,
        ..a.params().clone()
    };
    a.set_params(p).unwrap();
    let o2 = a.update(t0 + 0.04, &on_reference(&o.reference));
    assert!(
        o2.events
            .iter()
            .any(|e| e.text.contains("applies at the next mission start")),
        "{:#?}",
        o2.events
    );
    assert_eq!(a.mission_execution(), MissionExecution::Reach);
    let trace = follow(&mut a, o2.reference, t0 + 0.04, 40.0);
    assert_eq!(a.mission_status().state, MissionState::Complete);
    let r = trace.last().unwrap().1;
    let t = trace.last().unwrap().0;
    start_mission(&mut a, t, &r);
    assert_eq!(a.mission_execution(), MissionExecution::Trajectory);
}

#[test]
fn trajectory_is_abandoned_for_reach_when_the_vehicle_cannot_follow() {
    let (mut a, r, t0) = hovering(MissionExecution::Trajectory);
    a.replace_mission(vec![wp3(0, 8.0, 0.0, 2.5, 0.0), wp3(1, 8.0, 8.0, 2.5, 0.0)])
        .unwrap();
    let stuck = on_reference(&r);
    a.handle(t0, &stuck, Command::MissionStart { first_item: None })
        .unwrap();
    let mut warned = None;
    let mut t = t0;
    let mut max_gap: f64 = 0.0;
    for _ in 0..1000 {
        t += 0.02;
        let o = a.update(t, &stuck);
        if let Some(e) = o
            .events
            .iter()
            .find(|e| e.text.starts_with("Trajectory abandoned"))
        {
            assert_eq!(e.severity, Severity::Warning);
            warned = Some(t);
        }
        if warned.is_some() {
            max_gap = max_gap.max((o.reference.position - r.position).norm());
        }
    }
    assert!(warned.is_some(), "no warning");
    // Reach mode from then on: the moving reference stays within its lead.
    assert!(
        max_gap <= 1.0 + 1e-9,
        "reference {max_gap} m from the vehicle"
    );
    assert_eq!(a.mode(), FlightMode::Mission);
}

#[test]
fn timed_mode_switches_waypoints_on_the_leg_times() {
    let (mut a, r, t0) = hovering(MissionExecution::Timed);
    a.replace_mission(vec![
        wp3(0, 4.0, 0.0, 2.5, 0.0),
        wp3(1, 4.0, 1.0, 2.5, 2.0),
        wp3(2, 4.0, 1.0, 2.5, 0.0),
    ])
    .unwrap();
    start_mission(&mut a, t0, &r);
    let trace = follow(&mut a, r, t0, 30.0);
    let got = reached(&trace);
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), vec![0, 1, 2]);
    // Leg times at 2 m/s and 1 m/s^2: 4 m is a trapezoid, 4/2 + 2/1 = 4 s;
    // 1 m a triangle, 2 sqrt(1/1) = 2 s, plus its 2 s hold; a leg of
    // length zero lasts 0 s. Each switch lands on the first 20 ms instant.
    let legs = [4.0, 4.0, 0.0];
    let mut t = t0;
    for (k, (leg, (_, at))) in legs.iter().zip(&got).enumerate() {
        t += leg;
        assert!(
            *at >= t - 1e-9 && *at < t + 0.05,
            "item {k} at {at}, leg ends {t}"
        );
        t = *at;
    }
}

#[test]
fn takeoff_while_disarmed_selects_takeoff_and_climbs_on_arming() {
    // QGroundControl's order: NAV_TAKEOFF first, ARM after its ACCEPTED.
    let g = at(0.0);
    let mut a = ap();
    let takeoff = Command::Takeoff {
        altitude: Some(4.0),
    };
    assert_eq!(a.handle(0.0, &g, takeoff), Ok(Accepted { changed: true }));
    assert_eq!(a.mode(), FlightMode::Takeoff);
    // A retransmission is the same command again.
    assert_eq!(a.handle(0.05, &g, takeoff), Ok(Accepted { changed: false }));
    // Disarmed: the motors stay off and nothing climbs yet.
    assert_eq!(a.update(0.1, &g).motors, MotorCommand::Off);
    assert_eq!(a.landed_state(), LandedState::OnGround);
    a.handle(0.2, &g, Command::Arm).unwrap();
    let out = a.update(0.2, &g);
    assert_eq!(out.motors, MotorCommand::Flying);
    assert_eq!(a.landed_state(), LandedState::Takeoff);
    assert_eq!(a.mode(), FlightMode::Takeoff);
    // A mode chosen after the take-off request wins: arming in HOLD idles.
    let mut b = ap();
    b.handle(0.0, &g, takeoff).unwrap();
    b.handle(0.1, &g, Command::SetMode(FlightMode::Hold))
        .unwrap();
    b.handle(0.2, &g, Command::Arm).unwrap();
    b.update(0.2, &g);
    assert_eq!(b.landed_state(), LandedState::OnGround);
}

#[test]
fn a_crash_in_offboard_disarms_and_leaves_offboard() {
    let mut a = flying();
    let air = at(2.5);
    let sp = Command::OffboardSetpoint {
        position: Vec3::new(0.0, 0.0, 2.5),
        velocity: None,
    };
    a.handle(0.3, &air, sp).unwrap();
    a.handle(0.3, &air, Command::SetMode(FlightMode::Offboard))
        .unwrap();
    a.update(0.32, &air);
    assert_eq!(a.mode(), FlightMode::Offboard);
    // Tilted beyond FD_FAIL_R while setpoints still stream.
    let mut tilted = air;
    tilted[idx::PHI] = 1.5;
    a.handle(0.34, &tilted, sp).unwrap();
    a.update(0.34, &tilted);
    assert!(!a.armed());
    assert_eq!(a.mode(), FlightMode::Hold);
}
