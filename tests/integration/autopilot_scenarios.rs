//! The autopilot in closed loop with the real plant (nonlinear model, ground
//! plane, rotor saturation) and the thesis DLQR at 50 Hz: take-off, a mission
//! with an implicit take-off, landing and auto-disarm, RTL, data-link loss and
//! the geofence. The controller flies behind the flight thread's motor gate
//! (`coreg::autopilot::gate::MotorGate`).

use coreg::autopilot::gate::MotorGate;
use coreg::autopilot::*;
use coreg::control::coregulated::CoRegulated;
use coreg::control::gains::GainSourceKind;
use coreg::control::physical::FixedRateDlqr;
use coreg::guidance::lspb::{Limits, LspbTrajectory, MissionTiming};
use coreg::guidance::ReferenceSource;
use coreg::model::rotors::SaturationMode;
use coreg::model::{tilt, Params, PhysState, Vec3};
use coreg::sim::{EngineConfig, Ground, Simulation};

/// Hands the simulation the autopilot's reference of this control instant.
struct Held(Reference);

impl ReferenceSource for Held {
    fn at(&mut self, _t: f64, _x: &PhysState) -> Reference {
        self.0
    }
}

/// The thesis DLQR at 50 Hz behind the motor gate (the gate always carries a
/// co-regulated controller too; it is not in force).
pub fn dlqr_50hz(p: &Params) -> MotorGate {
    let cyber = p.cyber.clone().expect("[cyber] section");
    let coreg = CoRegulated::new(p, &cyber, 50.0, GainSourceKind::Fprb).expect("co-regulated");
    let mut gate = MotorGate::new(coreg, p.vehicle.mass * p.vehicle.gravity);
    gate.set_dlqr(50.0, FixedRateDlqr::design(p, 0.02).expect("DLQR at 50 Hz"));
    gate.use_fixed_rate(true);
    gate
}

pub(crate) struct Rig {
    pub(crate) sim: Simulation,
    ctl: MotorGate,
    pub(crate) ap: Autopilot,
    pub(crate) events: Vec<Event>,
    last_ref: Option<Vec3>,
    /// Largest jump of the reference position between control instants, m.
    max_ref_jump: f64,
    /// Largest tilt seen, rad.
    max_tilt: f64,
    /// Every flying control instant: time, vehicle position, reference.
    trace: Vec<(f64, Vec3, Reference)>,
}

/// The autopilot values these scenarios were written for, set explicitly
/// rather than taken from the defaults (PX4's): 2 m/s cruise and 5 m/s
/// limit, 1 m/s climb and descent, a 5 m RTL altitude, RTL on data-link loss.
pub(crate) fn scenario_params() -> AutopilotParams {
    AutopilotParams {
        mpc_xy_cruise: 2.0,
        mpc_xy_vel_max: 5.0,
        mpc_z_vel_max_up: 1.0,
        mpc_z_vel_max_dn: 1.0,
        rtl_return_alt: 5.0,
        nav_dll_act: LinkLossAction::ReturnToLaunch,
        ..Default::default()
    }
}

impl Rig {
    pub(crate) fn new(params: AutopilotParams) -> Self {
        let p = Params::hummingbird();
        let config = EngineConfig {
            t_stop: f64::INFINITY,
            sample_dt: 0.01,
            ground: Ground::Plane {
                z: 0.0,
                crash_speed: 3.0,
            },
            // The daemon's allocation order, so the rig flies as serve does.
            saturation: SaturationMode::Px4,
            ..Default::default()
        };
        Rig {
            sim: Simulation::new(&p.vehicle, config, PhysState::zeros(), false),
            ctl: dlqr_50hz(&p),
            ap: Autopilot::new(params, Vec3::zeros()).expect("valid params"),
            events: Vec::new(),
            last_ref: None,
            max_ref_jump: 0.0,
            max_tilt: 0.0,
            trace: Vec::new(),
        }
    }

    /// Fly co-regulation at the rate reference `hz` instead of the DLQR,
    /// with the gain schedule, as `coreg serve` does by default.
    pub(crate) fn coregulated(mut self, hz: f64) -> Self {
        let p = Params::hummingbird();
        let cyber = p.cyber.clone().expect("[cyber] section");
        let coreg =
            CoRegulated::new(&p, &cyber, hz, GainSourceKind::Schedule).expect("co-regulated");
        self.ctl = MotorGate::new(coreg, p.vehicle.mass * p.vehicle.gravity);
        self
    }

    pub(crate) fn t(&self) -> f64 {
        self.sim.time()
    }
    /// Largest tilt seen so far, rad.
    pub(crate) fn max_tilt(&self) -> f64 {
        self.max_tilt
    }
    pub(crate) fn pos(&self) -> Vec3 {
        coreg::model::position(self.sim.state())
    }

    pub(crate) fn cmd(&mut self, c: Command) -> Result<Accepted, Refusal> {
        let x = *self.sim.state();
        self.ap.handle(self.sim.time(), &x, c)
    }

    /// One control instant: autopilot, then the hold it commands.
    pub(crate) fn step(&mut self) {
        let x = *self.sim.state();
        let out = self.ap.update(self.sim.time(), &x);
        self.events.extend(out.events);
        if out.motors == MotorCommand::Flying {
            if let Some(r0) = self.last_ref {
                self.max_ref_jump = self.max_ref_jump.max((out.reference.position - r0).norm());
            }
            self.last_ref = Some(out.reference.position);
            self.trace
                .push((self.sim.time(), self.pos(), out.reference));
        } else {
            self.last_ref = None;
        }
        self.ctl.motors = out.motors;
        self.ctl.set_yaw(out.yaw);
        let r = self
            .sim
            .step(&mut self.ctl, &mut Held(out.reference), None, None);
        assert!(
            r.is_some(),
            "flight ended at t = {:.2} s: {:?}; events {:#?}",
            self.sim.time(),
            self.sim.outcome(),
            self.events
        );
        self.max_tilt = self.max_tilt.max(tilt(self.sim.state()));
    }

    /// Step until `done` holds (true) or `t_max` seconds pass (false).
    pub(crate) fn run_until(&mut self, t_max: f64, mut done: impl FnMut(&Rig) -> bool) -> bool {
        let end = self.t() + t_max;
        while self.t() < end {
            self.step();
            if done(self) {
                return true;
            }
        }
        false
    }

    /// Arm, take off to `altitude` (None: MIS_TAKEOFF_ALT) and require
    /// HOLD within `within` seconds of simulated time.
    pub(crate) fn take_off_to(&mut self, altitude: Option<f64>, within: f64) {
        self.cmd(Command::Arm).unwrap();
        self.cmd(Command::Takeoff { altitude }).unwrap();
        assert!(self.run_until(within, |r| r.ap.mode() == FlightMode::Hold));
    }

    pub(crate) fn run_for(&mut self, seconds: f64) {
        let end = self.t() + seconds;
        while self.t() < end - 1e-9 {
            self.step();
        }
    }

    fn saw(&self, f: impl Fn(&EventKind) -> bool) -> Option<&Event> {
        self.events.iter().find(|e| f(&e.kind))
    }
}

pub(crate) fn wp(seq: u16, x: f64, y: f64, z: f64) -> MissionItem {
    MissionItem {
        seq,
        item: NavItem::Waypoint {
            position: Vec3::new(x, y, z),
            hold_s: 0.0,
            acceptance_radius: f64::NAN,
            yaw: None,
        },
    }
}

#[test]
fn takeoff_climbs_smoothly_and_holds_altitude() {
    let mut rig = Rig::new(scenario_params());
    rig.run_for(0.5);
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    assert!(!rig.ap.armed());
    assert_eq!(rig.ap.landed_state(), LandedState::OnGround);
    assert_eq!(rig.cmd(Command::Arm), Ok(Accepted { changed: true }));
    assert_eq!(
        rig.cmd(Command::Takeoff { altitude: None }),
        Ok(Accepted { changed: true })
    );
    rig.step();
    assert_eq!(rig.ap.mode(), FlightMode::Takeoff);
    assert_eq!(rig.ap.landed_state(), LandedState::Takeoff);
    let t0 = rig.t();
    assert!(rig.run_until(15.0, |r| r.ap.mode() == FlightMode::Hold));
    let climb = rig.t() - t0;
    assert_eq!(rig.ap.landed_state(), LandedState::InAir);
    rig.run_for(5.0);
    let p = rig.pos();
    eprintln!(
        "take-off: HOLD after {climb:.2} s; 5 s later at {p:?}; max ref jump {:.4} m, max tilt {:.2} deg",
        rig.max_ref_jump,
        rig.max_tilt.to_degrees()
    );
    assert!((p.z - 2.5).abs() < 0.2, "altitude {}", p.z);
    assert!(p.xy().norm() < 0.2, "drifted to {p:?}");
    // A climb at 1 m/s with 1 m/s^2 ramps: 2.5 m takes at least 2.5 s.
    assert!(climb > 2.5 && climb < 6.0, "climb took {climb} s");
    // The reference moves at most 1 m/s * 20 ms per control instant.
    assert!(
        rig.max_ref_jump < 0.021,
        "reference jumped {} m",
        rig.max_ref_jump
    );
    assert!(rig.saw(|k| *k == EventKind::Armed).is_some());
    assert!(rig
        .saw(|k| matches!(
            k,
            EventKind::ModeChanged {
                to: FlightMode::Hold,
                from: FlightMode::Takeoff
            }
        ))
        .is_some());
}

#[test]
fn mission_with_implicit_takeoff_reaches_every_item_then_lands_and_disarms() {
    let mut rig = Rig::new(scenario_params());
    let items = vec![
        wp(0, 5.0, 0.0, 3.0),
        wp(1, 5.0, 7.0, 3.0),
        wp(2, -3.0, 7.0, 3.0),
        wp(3, 0.0, 0.0, 3.0),
    ];
    let targets: Vec<Vec3> = items
        .iter()
        .map(|m| match m.item {
            NavItem::Waypoint { position, .. } => position,
            _ => unreachable!(),
        })
        .collect();
    rig.ap.replace_mission(items).unwrap();
    assert_eq!(rig.ap.mission_status().state, MissionState::NotStarted);
    assert_eq!(rig.ap.mission_status().total, 4);
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    rig.step();
    assert_eq!(rig.ap.mission_status().state, MissionState::Active);
    assert_eq!(rig.ap.landed_state(), LandedState::Takeoff);

    // Fly, noting where the vehicle is at each ItemReached.
    let mut reached_at = Vec::new();
    let t0 = rig.t();
    while rig.t() - t0 < 60.0 && rig.saw(|k| *k == EventKind::MissionFinished).is_none() {
        let n = rig.events.len();
        rig.step();
        if std::env::var("AP_TRACE").is_ok() {
            let x = rig.sim.state();
            eprintln!(
                "{:.2} tilt {:.1} pos {:.2} {:.2} {:.2} v {:.2} {:.2} {:.2}",
                rig.t(),
                tilt(x).to_degrees(),
                x[0],
                x[1],
                x[2],
                x[6],
                x[7],
                x[8]
            );
        }
        for e in &rig.events[n..] {
            if let EventKind::ItemReached(seq) = e.kind {
                reached_at.push((seq, rig.pos()));
            }
        }
    }
    let mission_time = rig.t() - t0;
    let seqs: Vec<u16> = reached_at.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![0, 1, 2, 3], "events {:#?}", rig.events);
    for (seq, p) in &reached_at {
        let d = (p - targets[*seq as usize]).xy().norm();
        assert!(d < 1.0, "item {seq} reached {d:.2} m away");
    }
    let status = rig.ap.mission_status();
    assert_eq!(status.state, MissionState::Complete);
    assert_eq!(status.current_seq, 3);
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    eprintln!(
        "mission: finished after {mission_time:.1} s, max tilt {:.1} deg, max ref jump {:.4} m",
        rig.max_tilt.to_degrees(),
        rig.max_ref_jump
    );
    // Legs of 5-8 m at 2 m/s: gentle attitudes, no reference steps.
    assert!(rig.max_tilt.to_degrees() < 20.0);
    assert!(rig.max_ref_jump < 0.05);
    // The mission start reported the implicit take-off.
    assert!(rig
        .saw(|k| matches!(k, EventKind::LandedStateChanged(LandedState::InAir)))
        .is_some());

    rig.cmd(Command::Land).unwrap();
    assert!(rig.run_until(20.0, |r| r.ap.landed_state() == LandedState::OnGround));
    let touchdown = rig.t();
    let p = rig.pos();
    assert!(p.z.abs() < 0.05, "touchdown at z = {}", p.z);
    assert!(rig.ap.armed());
    assert!(rig.run_until(5.0, |r| !r.ap.armed()));
    let disarm_delay = rig.t() - touchdown;
    eprintln!("landing: touchdown at {p:?}, disarmed {disarm_delay:.2} s later");
    assert!(
        (disarm_delay - 2.0).abs() < 0.05,
        "disarmed after {disarm_delay} s"
    );
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    // The mission stays complete until a new upload.
    assert_eq!(rig.ap.mission_status().state, MissionState::Complete);
    rig.ap.replace_mission(vec![wp(0, 1.0, 0.0, 2.0)]).unwrap();
    assert_eq!(rig.ap.mission_status().state, MissionState::NotStarted);
    assert_eq!(rig.ap.mission_status().current_seq, 0);
}

fn take_off(rig: &mut Rig) {
    rig.take_off_to(None, 15.0);
}

#[test]
fn rtl_from_8_m_away_climbs_returns_and_lands_at_home() {
    let mut rig = Rig::new(scenario_params());
    take_off(&mut rig);
    rig.cmd(Command::Reposition(Reposition::to(Vec3::new(
        8.0, 0.0, 2.5,
    ))))
    .unwrap();
    assert!(rig.run_until(20.0, |r| (r.pos() - Vec3::new(8.0, 0.0, 2.5)).norm() < 0.2));
    rig.cmd(Command::ReturnToLaunch).unwrap();
    let mut z_max: f64 = 0.0;
    let landed = rig.run_until(40.0, |r| {
        z_max = z_max.max(r.pos().z);
        r.ap.landed_state() == LandedState::OnGround
    });
    assert!(landed, "events {:#?}", rig.events);
    let p = rig.pos();
    eprintln!("RTL: peak altitude {z_max:.2} m, landed at {p:?}");
    // Climbed to RTL_RETURN_ALT = 5 m (within NAV_MC_ALT_RAD) before returning.
    assert!(z_max > 4.5 && z_max < 5.5, "peak altitude {z_max}");
    assert!(
        p.xy().norm() < 0.3,
        "landed {:.2} m from home",
        p.xy().norm()
    );
    assert!(rig.run_until(3.0, |r| !r.ap.armed()));
    assert!(rig
        .saw(|k| matches!(
            k,
            EventKind::ModeChanged {
                to: FlightMode::Rtl,
                ..
            }
        ))
        .is_some());
}

/// Heartbeats every second until `until`, flying in between.
fn heartbeats_until(rig: &mut Rig, link: u8, until: f64) -> f64 {
    let mut last = rig.t();
    while rig.t() < until {
        rig.cmd(Command::GroundStationHeartbeat(link)).unwrap();
        last = rig.t();
        rig.run_for(1.0);
    }
    last
}

fn first_failsafe(rig: &Rig, which: Failsafe) -> Option<f64> {
    rig.saw(|k| *k == EventKind::Failsafe(which)).map(|e| e.t)
}

#[test]
fn no_link_failsafe_without_a_ground_station_heartbeat() {
    let mut rig = Rig::new(scenario_params());
    take_off(&mut rig);
    rig.run_for(15.0);
    assert_eq!(first_failsafe(&rig, Failsafe::DataLinkLost), None);
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    assert!(!rig.ap.data_link_lost());
}

#[test]
fn link_loss_after_a_heartbeat_returns_home_after_com_dl_loss_t() {
    let mut rig = Rig::new(scenario_params());
    let last = heartbeats_until(&mut rig, 1, 2.0);
    take_off(&mut rig);
    assert!(rig.run_until(15.0, |r| r.ap.data_link_lost()));
    let t = first_failsafe(&rig, Failsafe::DataLinkLost).unwrap();
    eprintln!("link loss: last heartbeat {last:.2} s, failsafe at {t:.2} s");
    // COM_DL_LOSS_T = 10 s, detected at the first control instant after it.
    assert!(
        t - last > 10.0 && t - last <= 10.02 + 1e-9,
        "after {} s",
        t - last
    );
    assert_eq!(rig.ap.mode(), FlightMode::Rtl);
    // The link comes back: announced, RTL continues (PX4 does not resume).
    rig.cmd(Command::GroundStationHeartbeat(1)).unwrap();
    rig.step();
    assert!(rig
        .saw(|k| *k == EventKind::Recovered(Failsafe::DataLinkLost))
        .is_some());
    assert_eq!(rig.ap.mode(), FlightMode::Rtl);
    // With the link back, RTL from above home lands at home.
    assert!(rig.run_until(30.0, |r| r.ap.landed_state() == LandedState::OnGround));
    assert!(rig.pos().xy().norm() < 0.3);
}

#[test]
fn link_loss_action_land_lands_in_place() {
    let params = AutopilotParams {
        nav_dll_act: LinkLossAction::Land,
        com_dl_loss_t: 3.0,
        ..scenario_params()
    };
    let mut rig = Rig::new(params);
    take_off(&mut rig);
    rig.cmd(Command::GroundStationHeartbeat(0)).unwrap();
    assert!(rig.run_until(5.0, |r| r.ap.data_link_lost()));
    assert_eq!(rig.ap.mode(), FlightMode::Land);
    assert!(rig.run_until(15.0, |r| r.ap.landed_state() == LandedState::OnGround));
}

#[test]
fn horizontal_fence_breach_holds_near_the_fence() {
    let params = AutopilotParams {
        gf_max_hor_dist: 4.0,
        ..scenario_params()
    };
    let mut rig = Rig::new(params);
    take_off(&mut rig);
    // A reposition outside the fence is refused up front.
    let r = rig.cmd(Command::Reposition(Reposition::to(Vec3::new(
        7.0, 0.0, 2.5,
    ))));
    assert_eq!(r.unwrap_err().kind, RefusalKind::Denied);
    // A mission leg through the fence trips it.
    rig.ap
        .replace_mission(vec![wp(0, 7.0, 0.0, 2.5), wp(1, 0.0, 0.0, 2.5)])
        .unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    assert!(rig.run_until(15.0, |r| first_failsafe(r, Failsafe::Geofence).is_some()));
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    assert_eq!(rig.ap.mission_status().state, MissionState::Paused);
    let breach = rig.pos();
    rig.run_for(5.0);
    let p = rig.pos();
    eprintln!("fence: breached at {breach:?}, held at {p:?}");
    assert!((breach.x - 4.0).abs() < 0.1);
    // Braking from at most 2 m/s at 1 m/s^2 takes 2 m; the vehicle stops inside that.
    assert!(p.x < 6.0 && p.x > 4.0, "held at {p:?}");
    assert!(rig
        .saw(|k| matches!(k, EventKind::ItemReached(_)))
        .is_none());
    // Resuming the mission outside the fence trips it again at once.
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    rig.step();
    assert_eq!(rig.ap.mode(), FlightMode::Hold);
    let breaches = rig
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Failsafe(Failsafe::Geofence))
        .count();
    assert_eq!(breaches, 2);
    // Holding inside the fence again clears it.
    rig.cmd(Command::Reposition(Reposition::to(Vec3::new(
        3.0, 0.0, 2.5,
    ))))
    .unwrap();
    assert!(rig.run_until(10.0, |r| r
        .saw(|k| *k == EventKind::Recovered(Failsafe::Geofence))
        .is_some()));
}

#[test]
fn ceiling_breach_with_action_land_lands() {
    let params = AutopilotParams {
        gf_max_ver_dist: 2.0,
        gf_action: FenceAction::Land,
        ..scenario_params()
    };
    let mut rig = Rig::new(params);
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::Takeoff {
        altitude: Some(4.0),
    })
    .unwrap();
    assert!(rig.run_until(10.0, |r| r.ap.mode() == FlightMode::Land));
    assert!(first_failsafe(&rig, Failsafe::Geofence).is_some());
    let mut z_max: f64 = 0.0;
    assert!(rig.run_until(20.0, |r| {
        z_max = z_max.max(r.pos().z);
        r.ap.landed_state() == LandedState::OnGround
    }));
    eprintln!("ceiling: peak {z_max:.2} m for a 2 m ceiling");
    // Detected at 2 m climbing at 1 m/s, then braking at 1 m/s^2: ~0.5 m more.
    assert!(z_max < 2.7, "climbed to {z_max}");
}

#[test]
fn offboard_follows_setpoints_and_holds_when_they_stop() {
    let mut rig = Rig::new(scenario_params());
    rig.cmd(Command::Arm).unwrap();
    let sp = |p: Vec3| Command::OffboardSetpoint {
        position: p,
        velocity: None,
    };
    // Offboard needs a setpoint first (PX4), then lifts off toward it.
    let r = rig.cmd(Command::SetMode(FlightMode::Offboard));
    assert_eq!(r.unwrap_err().kind, RefusalKind::TemporarilyRejected);
    let target = Vec3::new(0.0, 0.0, 2.0);
    rig.cmd(sp(target)).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    let stream = |rig: &mut Rig, p: Vec3, seconds: f64| {
        let end = rig.t() + seconds;
        while rig.t() < end {
            rig.cmd(sp(p)).unwrap();
            rig.run_for(0.1);
        }
    };
    stream(&mut rig, target, 6.0);
    assert_eq!(rig.ap.landed_state(), LandedState::InAir);
    assert!((rig.pos() - target).norm() < 0.2, "at {:?}", rig.pos());
    let target = Vec3::new(3.0, 1.0, 2.0);
    stream(&mut rig, target, 6.0);
    assert!((rig.pos() - target).norm() < 0.2, "at {:?}", rig.pos());
    assert_eq!(rig.ap.mode(), FlightMode::Offboard);
    // Setpoints stop: Hold after COM_OF_LOSS_T = 1 s.
    let stopped = rig.t();
    assert!(rig.run_until(2.0, |r| r.ap.mode() == FlightMode::Hold));
    let t = first_failsafe(&rig, Failsafe::OffboardLost).unwrap();
    assert!(
        t - stopped > 0.9 && t - stopped < 1.1,
        "after {} s",
        t - stopped
    );
    rig.run_for(3.0);
    assert!((rig.pos() - target).norm() < 0.2);
    eprintln!("offboard: max tilt {:.1} deg", rig.max_tilt.to_degrees());
}

#[test]
fn mission_items_apply_speed_rate_and_land_in_order() {
    let mut rig = Rig::new(scenario_params());
    let items = vec![
        MissionItem {
            seq: 0,
            item: NavItem::Takeoff { altitude: 2.0 },
        },
        MissionItem {
            seq: 1,
            item: NavItem::ChangeSpeed { speed: 1.0 },
        },
        MissionItem {
            seq: 2,
            item: NavItem::SetRateReference {
                hz: 100.0,
                fixed_rate: true,
            },
        },
        MissionItem {
            seq: 3,
            item: NavItem::Waypoint {
                position: Vec3::new(4.0, 0.0, 2.0),
                hold_s: 1.0,
                acceptance_radius: 0.3,
                yaw: None,
            },
        },
        MissionItem {
            seq: 4,
            item: NavItem::Delay { seconds: 1.0 },
        },
        MissionItem {
            seq: 5,
            item: NavItem::Land { position: None },
        },
    ];
    rig.ap.replace_mission(items).unwrap();
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Mission)).unwrap();
    let mut vmax: f64 = 0.0;
    let mut rate_seen = None;
    let ok = rig.run_until(40.0, |r| {
        let x = r.sim.state();
        vmax = vmax.max(x.fixed_rows::<2>(6).norm());
        if r.ap.rate_reference() == (100.0, true) && rate_seen.is_none() {
            rate_seen = Some(r.ap.mission_status().current_seq);
        }
        r.saw(|k| *k == EventKind::MissionFinished).is_some()
    });
    assert!(ok, "events {:#?}", rig.events);
    let reached: Vec<u16> = rig
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::ItemReached(s) => Some(s),
            _ => None,
        })
        .collect();
    // NAV items only; DO items advance without MISSION_ITEM_REACHED.
    assert_eq!(reached, vec![0, 3, 4, 5]);
    assert_eq!(rate_seen, Some(3));
    eprintln!("mission items: peak horizontal speed {vmax:.2} m/s at a 1 m/s speed item");
    // The reference moves at 1 m/s; the LQR overshoots a velocity ramp by
    // about a quarter. At the default 2 m/s cruise it would far exceed 1.5.
    assert!(vmax < 1.5, "flew at {vmax} m/s");
    assert_eq!(rig.ap.landed_state(), LandedState::OnGround);
    assert!((rig.pos().x - 4.0).abs() < 0.3);
    assert_eq!(rig.ap.mission_status().state, MissionState::Complete);
    assert!(rig.run_until(3.0, |r| !r.ap.armed()));
}

#[test]
fn co_regulated_controller_flies_a_mission_at_its_own_rates() {
    let mut rig = Rig::new(scenario_params());
    let p = Params::hummingbird();
    let cyber = p.cyber.clone().unwrap();
    rig.ctl = MotorGate::new(
        CoRegulated::new(&p, &cyber, 30.0, GainSourceKind::Fprb).expect("co-regulated"),
        p.vehicle.mass * p.vehicle.gravity,
    );
    rig.ap
        .replace_mission(vec![
            wp(0, 5.0, 0.0, 2.5),
            wp(1, 5.0, 5.0, 2.5),
            wp(2, 0.0, 0.0, 2.5),
        ])
        .unwrap();
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    let (mut holds, mut shortest, mut longest) = (0u32, f64::INFINITY, 0.0f64);
    let mut t_prev = rig.t();
    let ok = rig.run_until(40.0, |r| {
        let dt = r.t() - t_prev;
        t_prev = r.t();
        if r.ctl.motors == MotorCommand::Flying {
            holds += 1;
            shortest = shortest.min(dt);
            longest = longest.max(dt);
        }
        r.saw(|k| *k == EventKind::MissionFinished).is_some()
    });
    assert!(ok, "events {:#?}", rig.events);
    let reached = rig
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::ItemReached(_)))
        .count();
    assert_eq!(reached, 3);
    eprintln!(
        "co-regulated mission: {holds} holds, periods {:.1}-{:.1} ms, max tilt {:.1} deg",
        shortest * 1e3,
        longest * 1e3,
        rig.max_tilt.to_degrees()
    );
    // The moving reference keeps the tracking error small, so the cyber
    // controller (thesis eq. 4.1: rate driven by |X_p - X_p,ref|) stays
    // close to its 30 Hz reference; what matters here is that the variable
    // period flows through the autopilot's timers without harm.
    assert!(shortest > 1.0 / 1000.0 && longest < 1.0 / 20.0);
    assert!(rig.max_tilt.to_degrees() < 30.0);
}

// ------------------------------------------- timed and trajectory missions

fn with_mode(mode: MissionExecution) -> AutopilotParams {
    AutopilotParams {
        cps_mis_mode: mode,
        ..scenario_params()
    }
}

fn reached_seqs(rig: &Rig) -> Vec<u16> {
    rig.events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::ItemReached(s) => Some(s),
            _ => None,
        })
        .collect()
}

/// A square-ish loop with a climb: corners of 90 and 135 degrees.
fn loop_mission() -> Vec<MissionItem> {
    vec![
        wp(0, 5.0, 0.0, 2.5),
        wp(1, 5.0, 5.0, 3.0),
        wp(2, 0.0, 5.0, 3.0),
        wp(3, 0.0, 0.0, 2.5),
    ]
}

/// Fly `loop_mission` in trajectory mode from an implicit take-off and
/// return (max |vehicle - reference| while on the trajectory, max |reference
/// - independently planned LSPB|, trajectory duration).
fn fly_trajectory_loop(rig: &mut Rig) -> (f64, f64, f64) {
    rig.ap.replace_mission(loop_mission()).unwrap();
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    let ok = rig.run_until(60.0, |r| {
        r.saw(|k| *k == EventKind::MissionFinished).is_some()
    });
    assert!(ok, "events {:#?}", rig.events);
    assert_eq!(reached_seqs(rig), vec![0, 1, 2, 3]);
    assert_eq!(rig.ap.mission_status().state, MissionState::Complete);
    let start_event = rig
        .events
        .iter()
        .find(|e| e.text.starts_with("Trajectory: items 0-3"))
        .expect("one trajectory segment")
        .clone();
    // The same LSPB planned here from the documented limits: 2 m/s
    // (MPC_XY_CRUISE), 1 m/s^2 per axis, pseudo waypoints, from the point
    // where the take-off ended.
    let t0 = start_event.t;
    let (_, _, r0) = rig
        .trace
        .iter()
        .find(|(t, _, _)| *t >= t0 - 1e-9)
        .copied()
        .expect("trace at the start");
    let mut points = vec![r0.position];
    points.extend(loop_mission().iter().map(|m| match m.item {
        NavItem::Waypoint { position, .. } => position,
        _ => unreachable!(),
    }));
    let lim = Limits::new(2.0, Vec3::new(1.0, 1.0, 1.0)).unwrap();
    let traj = LspbTrajectory::plan(&points, &lim, &MissionTiming::Speed, true).unwrap();
    let (mut track, mut plan_gap) = (0.0f64, 0.0f64);
    for (t, pos, r) in &rig.trace {
        let tau = t - t0;
        if !(0.0..=traj.duration()).contains(&tau) {
            continue;
        }
        plan_gap = plan_gap.max((traj.sample(tau).0 - r.position).norm());
        track = track.max((pos - r.position).norm());
    }
    (track, plan_gap, traj.duration())
}

#[test]
fn trajectory_mission_tracks_the_lspb_with_dlqr() {
    let mut rig = Rig::new(with_mode(MissionExecution::Trajectory));
    let (track, plan_gap, duration) = fly_trajectory_loop(&mut rig);
    eprintln!(
        "trajectory (DLQR 50 Hz): {duration:.1} s, max tracking error {track:.3} m, reference vs LSPB {plan_gap:.1e} m, max tilt {:.1} deg",
        rig.max_tilt.to_degrees()
    );
    assert!(
        plan_gap < 1e-9,
        "the reference is not the LSPB: {plan_gap} m"
    );
    assert!(track < 0.06, "tracking error {track} m");
}

#[test]
fn trajectory_mission_tracks_the_lspb_co_regulated() {
    let mut rig = Rig::new(with_mode(MissionExecution::Trajectory));
    let p = Params::hummingbird();
    let cyber = p.cyber.clone().unwrap();
    rig.ctl = MotorGate::new(
        CoRegulated::new(&p, &cyber, 30.0, GainSourceKind::Schedule).expect("co-regulated"),
        p.vehicle.mass * p.vehicle.gravity,
    );
    let (track, plan_gap, duration) = fly_trajectory_loop(&mut rig);
    eprintln!(
        "trajectory (co-regulated, 30 Hz reference): {duration:.1} s, max tracking error {track:.3} m, reference vs LSPB {plan_gap:.1e} m",
    );
    assert!(
        plan_gap < 1e-9,
        "the reference is not the LSPB: {plan_gap} m"
    );
    assert!(track < 0.06, "tracking error {track} m");
}

#[test]
fn trajectory_mission_with_stops_rate_item_and_landing() {
    let mut rig = Rig::new(with_mode(MissionExecution::Trajectory));
    rig.ap
        .replace_mission(vec![
            MissionItem {
                seq: 0,
                item: NavItem::Takeoff { altitude: 2.0 },
            },
            wp(1, 3.0, 0.0, 2.0),
            MissionItem {
                seq: 2,
                item: NavItem::SetRateReference {
                    hz: 100.0,
                    fixed_rate: true,
                },
            },
            wp(3, 3.0, 3.0, 2.0),
            MissionItem {
                seq: 4,
                item: NavItem::Delay { seconds: 0.5 },
            },
            MissionItem {
                seq: 5,
                item: NavItem::ChangeSpeed { speed: 1.0 },
            },
            wp(6, 0.0, 3.0, 2.0),
            MissionItem {
                seq: 7,
                item: NavItem::Land { position: None },
            },
        ])
        .unwrap();
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    let mut rate_at_item3 = None;
    let ok = rig.run_until(60.0, |r| {
        if rate_at_item3.is_none() && r.ap.mission_status().current_seq == 3 {
            rate_at_item3 = Some(r.ap.rate_reference());
        }
        r.saw(|k| *k == EventKind::MissionFinished).is_some()
    });
    assert!(ok, "events {:#?}", rig.events);
    assert_eq!(reached_seqs(&rig), vec![0, 1, 3, 4, 6, 7]);
    // The rate item applied once the trajectory passed waypoint 1.
    assert_eq!(rate_at_item3, Some((100.0, true)));
    let segments = rig
        .events
        .iter()
        .filter(|e| e.text.starts_with("Trajectory: items"))
        .count();
    assert_eq!(segments, 2, "split at the delay and the speed change");
    assert_eq!(rig.ap.landed_state(), LandedState::OnGround);
    assert!(
        (rig.pos() - Vec3::new(0.0, 3.0, 0.0)).norm() < 0.3,
        "landed at {:?}",
        rig.pos()
    );
}

#[test]
fn timed_mission_reaches_items_on_time_and_completes() {
    let mut rig = Rig::new(with_mode(MissionExecution::Timed));
    rig.ap
        .replace_mission(vec![wp(0, 4.0, 0.0, 2.5), wp(1, 4.0, 4.0, 2.5)])
        .unwrap();
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::MissionStart { first_item: None }).unwrap();
    let ok = rig.run_until(40.0, |r| {
        r.saw(|k| *k == EventKind::MissionFinished).is_some()
    });
    assert!(ok, "events {:#?}", rig.events);
    assert_eq!(reached_seqs(&rig), vec![0, 1]);
    // Each 4 m leg is the target for 4 / 2 + 2 / 1 = 4 s (module docs).
    let switches: Vec<(u16, f64)> = rig
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::ItemReached(s) => Some((s, e.t)),
            _ => None,
        })
        .collect();
    let gap = switches[1].1 - switches[0].1;
    assert!((gap - 4.0).abs() < 0.05, "leg time {gap} s");
    let targets = [Vec3::new(4.0, 0.0, 2.5), Vec3::new(4.0, 4.0, 2.5)];
    for (s, t) in switches {
        let (_, p, _) = rig
            .trace
            .iter()
            .find(|(tt, _, _)| *tt >= t - 1e-9)
            .copied()
            .expect("flying at the switch");
        let d = (p - targets[s as usize]).norm();
        eprintln!("timed: item {s} switched at {t:.2} s with the vehicle {d:.2} m from it");
        assert!(d < 0.5, "item {s}: {d} m away at the switch");
    }
}
