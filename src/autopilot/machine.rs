//! The autopilot state machine itself: see the module documentation in
//! `mod.rs` for the behaviour it implements.

use super::carrot::{Carrot, Limits};
use super::params::{AutopilotParams, FenceAction, LinkLossAction, MissionExecution};
use super::types::*;
use crate::guidance::lspb::{self, LspbTrajectory, MissionTiming};
use crate::guidance::mission::{Mission, Waypoint};
use crate::guidance::trajectory::TrajectoryReference;
use crate::guidance::{Reference, ReferenceSource};
use crate::model::{idx, position, tilt, PhysState, Vec3};

/// A touchdown needs the vehicle stopped this long while commanded lower, s.
const TOUCHDOWN_TIME: f64 = 0.5;
/// The commanded point must be this far below the vehicle for a touchdown, m.
const TOUCHDOWN_BLOCKED: f64 = 0.3;
/// Largest vertical speed of a touchdown, m/s.
const TOUCHDOWN_VZ: f64 = 0.1;
/// Largest horizontal speed of a touchdown, m/s.
const TOUCHDOWN_VXY: f64 = 0.3;
/// Offboard lifts off once the setpoint is this far above the vehicle, m;
/// counts as in the air this far above its lift-off point, m.
const OFFBOARD_LIFTOFF: f64 = 0.2;
const OFFBOARD_IN_AIR: f64 = 0.5;
/// An impact is only looked for while descending faster than this, m/s.
const IMPACT_MIN_SPEED: f64 = 1.0;
/// Trajectory mode gives up (and flies the rest in reach mode) when the
/// vehicle is further than this many `carrot_lead`s from the trajectory point.
const TRAJECTORY_MAX_ERROR_LEADS: f64 = 2.0;
/// Trajectory mode starts a segment only from a reference at rest, m/s.
const TRAJECTORY_START_SPEED: f64 = 1e-3;

/// One motion primitive; every mode is a sequence of these.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Task {
    /// Landed: motors off, the reference follows the vehicle.
    Idle,
    /// Vertical climb (or descent) to `target` (take-off).
    Climb {
        target: Vec3,
    },
    /// Fly to `target` and stay there (Hold, waypoints, repositioning).
    Fly {
        target: Vec3,
    },
    /// Land: first fly to `xy` at the current height (if given), then descend.
    Land {
        xy: Option<(f64, f64)>,
        descending: bool,
    },
    /// RTL: climb to `z`, fly home at `z`, then land at home.
    RtlClimb {
        z: f64,
    },
    RtlReturn {
        z: f64,
    },
    /// Follow the offboard setpoint.
    Offboard,
    /// Follow the planned trajectory segment (`Autopilot::run`).
    Trajectory,
}

/// One trajectory segment of a mission flown in trajectory mode: the LSPB
/// trajectory through a run of consecutive waypoints (see `plan_run`).
#[derive(Debug, Clone)]
struct TrajectoryRun {
    reference: TrajectoryReference,
    /// Sim time at which the trajectory starts, s.
    t0: f64,
    /// Mission index of each waypoint it flies through, in order, and the
    /// trajectory time at which it passes it, s.
    items: Vec<(usize, f64)>,
}

impl TrajectoryRun {
    fn covers(&self, i: usize) -> bool {
        self.items.iter().any(|&(k, _)| k == i)
    }
    fn is_last(&self, i: usize) -> bool {
        self.items.last().is_some_and(|&(k, _)| k == i)
    }
    fn pass_time(&self, i: usize) -> Option<f64> {
        self.items.iter().find(|&&(k, _)| k == i).map(|&(_, t)| t)
    }
    fn end(&self) -> Vec3 {
        self.reference.trajectory().sample(f64::INFINITY).0
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Setpoint {
    t: f64,
    position: Vec3,
    velocity: Option<Vec3>,
}

/// The autopilot: modes, arming, mission execution and failsafes, in sim time.
///
/// Driven by two calls: [`Autopilot::handle`] for each command from the
/// ground, and [`Autopilot::update`] once per control instant, which returns
/// the reference the controller tracks until the next instant.
#[derive(Debug, Clone)]
pub struct Autopilot {
    p: AutopilotParams,
    mode: FlightMode,
    armed: bool,
    landed: LandedState,
    home: Vec3,
    // Mission and progress.
    mission: Vec<MissionItem>,
    cur: usize,
    begun: Option<usize>,
    reached_any: bool,
    finished: bool,
    started: bool,
    in_radius_since: Option<f64>,
    item_t0: f64,
    mission_takeoff: bool,
    /// How the waypoints of the running mission are flown (latched at start).
    exec: MissionExecution,
    /// Timed mode: when the current waypoint's leg time ends (sim time, s).
    timed_until: f64,
    /// Trajectory mode: the segment being flown.
    run: Option<TrajectoryRun>,
    /// Trajectory mode: waypoints up to this mission index fly in reach mode
    /// (a segment that could not be planned, or tracking was lost).
    reach_until: Option<usize>,
    /// Feed-forward acceleration of the reference, m/s^2 (trajectory mode).
    ff_accel: Vec3,
    // Motion.
    task: Task,
    carrot: Carrot,
    leg_start: Vec3,
    speed: Option<f64>,
    rate_ref: (f64, bool),
    offboard: Option<Setpoint>,
    liftoff_z: f64,
    // Timers and detectors.
    armed_at: f64,
    flew: bool,
    on_ground_since: f64,
    touchdown_since: Option<f64>,
    rest_since: Option<f64>,
    links: Vec<(u8, f64)>,
    dl_lost: bool,
    fence_out: bool,
    last: Option<(f64, f64)>,
    t: f64,
    events: Vec<Event>,
}

fn refuse(kind: RefusalKind, reason: impl Into<String>) -> Refusal {
    Refusal {
        kind,
        reason: reason.into(),
    }
}

fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

impl Autopilot {
    /// Boot: disarmed, on the ground, in HOLD, home at `home` (local ENU; the
    /// boot home is normally the origin). Fails on invalid parameters.
    pub fn new(params: AutopilotParams, home: Vec3) -> Result<Self, String> {
        params.validate()?;
        if !finite3(&home) {
            return Err(format!("home {home:?} is not finite"));
        }
        Ok(Autopilot {
            rate_ref: (params.cps_rate_ref, params.cps_fixed_rate),
            exec: params.cps_mis_mode,
            p: params,
            mode: FlightMode::Hold,
            armed: false,
            landed: LandedState::OnGround,
            home,
            mission: Vec::new(),
            cur: 0,
            begun: None,
            reached_any: false,
            finished: false,
            started: false,
            in_radius_since: None,
            item_t0: 0.0,
            mission_takeoff: false,
            timed_until: 0.0,
            run: None,
            reach_until: None,
            ff_accel: Vec3::zeros(),
            task: Task::Idle,
            carrot: Carrot::at(home),
            leg_start: home,
            speed: None,
            offboard: None,
            liftoff_z: home.z,
            armed_at: 0.0,
            flew: false,
            on_ground_since: 0.0,
            touchdown_since: None,
            rest_since: None,
            links: Vec::new(),
            dl_lost: false,
            fence_out: false,
            last: None,
            t: 0.0,
            events: Vec::new(),
        })
    }

    /// The LSPB trajectory flown in trajectory mode (`CPS_MIS_MODE` 2) and
    /// the sim time it started, s; `None` outside a planned segment.
    pub fn active_trajectory(&self) -> Option<(f64, &LspbTrajectory)> {
        self.run.as_ref().map(|r| (r.t0, r.reference.trajectory()))
    }

    /// Current flight mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }
    /// Whether the motors are armed.
    pub fn armed(&self) -> bool {
        self.armed
    }
    /// EXTENDED_SYS_STATE landed state.
    pub fn landed_state(&self) -> LandedState {
        self.landed
    }
    /// Home (local ENU), the RTL target.
    pub fn home(&self) -> Vec3 {
        self.home
    }
    /// The parameters in force.
    pub fn params(&self) -> &AutopilotParams {
        &self.p
    }
    /// The active mission.
    pub fn mission(&self) -> &[MissionItem] {
        &self.mission
    }
    /// Control-rate reference, Hz, and fixed-rate flag.
    pub fn rate_reference(&self) -> (f64, bool) {
        self.rate_ref
    }
    /// Sim time of the last ground-station heartbeat on `link`, if any.
    pub fn last_heartbeat(&self, link: u8) -> Option<f64> {
        self.links.iter().find(|l| l.0 == link).map(|l| l.1)
    }
    /// Whether the data-link-loss failsafe is in force.
    pub fn data_link_lost(&self) -> bool {
        self.dl_lost
    }

    /// How the waypoints of the running (or last started) mission are flown.
    pub fn mission_execution(&self) -> MissionExecution {
        self.exec
    }

    /// Replace the parameters (a PARAM_SET); refused, leaving the old ones,
    /// if invalid. The rate reference in force is kept unless it now lies
    /// outside the limits, in which case it is clamped into them. A new
    /// `CPS_MIS_MODE` applies at the next mission start; while a mission
    /// flies, a notice says so.
    pub fn set_params(&mut self, params: AutopilotParams) -> Result<(), String> {
        params.validate()?;
        if params.cps_mis_mode != self.p.cps_mis_mode
            && self.mode == FlightMode::Mission
            && !self.finished
        {
            let text = format!(
                "CPS_MIS_MODE {} ({}) applies at the next mission start; this mission continues in {} mode",
                params.cps_mis_mode.param(),
                params.cps_mis_mode.name(),
                self.exec.name()
            );
            self.emit(EventKind::Info, Severity::Notice, text);
        }
        self.rate_ref.0 = self
            .rate_ref
            .0
            .clamp(params.cps_rate_min, params.cps_rate_max);
        self.p = params;
        Ok(())
    }

    fn emit(&mut self, kind: EventKind, severity: Severity, text: String) {
        self.events.push(Event {
            t: self.t,
            kind,
            severity,
            text,
        });
    }

    fn refused(&mut self, r: Refusal) -> Result<Accepted, Refusal> {
        self.emit(EventKind::Refused, Severity::Warning, r.reason.clone());
        Err(r)
    }

    // ---------------------------------------------------------------- mission

    /// MISSION_CURRENT contents (research note 2.6, PX4's derivation):
    /// NoMission without items; Complete once every item is done; Active
    /// while MISSION mode executes it (armed); Paused when another mode took
    /// over after it had started; NotStarted before that.
    pub fn mission_status(&self) -> MissionStatus {
        let total = self.mission.len().min(u16::MAX as usize - 1) as u16;
        if self.mission.is_empty() {
            return MissionStatus {
                current_seq: 0,
                total: 0,
                state: MissionState::NoMission,
                mode: MissionMode::Unknown,
            };
        }
        let idx = self.cur.min(self.mission.len() - 1);
        let state = if self.finished {
            MissionState::Complete
        } else if self.mode == FlightMode::Mission && self.armed {
            MissionState::Active
        } else if self.started || self.reached_any {
            MissionState::Paused
        } else {
            MissionState::NotStarted
        };
        MissionStatus {
            current_seq: self.mission[idx].seq,
            total,
            state,
            mode: if self.mode == FlightMode::Mission {
                MissionMode::InMission
            } else {
                MissionMode::Suspended
            },
        }
    }

    fn check_item(&self, i: usize, m: &MissionItem, items: &[MissionItem]) -> Result<(), String> {
        let at = format!("mission item {i} (seq {})", m.seq);
        match m.item {
            NavItem::Waypoint {
                position,
                hold_s,
                acceptance_radius,
                yaw,
            } => {
                if !finite3(&position) {
                    return Err(format!(
                        "{at}: waypoint position {position:?} is not finite"
                    ));
                }
                if !(hold_s.is_finite() && hold_s >= 0.0) {
                    return Err(format!(
                        "{at}: hold time {hold_s} s must be finite and >= 0"
                    ));
                }
                if acceptance_radius.is_infinite() {
                    return Err(format!("{at}: acceptance radius is infinite"));
                }
                if yaw.is_some_and(|y| !y.is_finite()) {
                    return Err(format!("{at}: yaw is not finite (use None)"));
                }
            }
            NavItem::Takeoff { altitude } => {
                if altitude.is_infinite() || altitude <= 0.0 {
                    return Err(format!(
                        "{at}: take-off altitude {altitude} m must be positive"
                    ));
                }
            }
            NavItem::Land { position } => {
                if position.is_some_and(|p| !p.x.is_finite() || !p.y.is_finite()) {
                    return Err(format!("{at}: land position is not finite"));
                }
            }
            NavItem::ReturnToLaunch => {}
            NavItem::Delay { seconds } => {
                if !(seconds.is_finite() && seconds >= 0.0) {
                    return Err(format!("{at}: delay {seconds} s must be finite and >= 0"));
                }
            }
            NavItem::ChangeSpeed { speed } => {
                if speed > self.p.mpc_xy_vel_max {
                    return Err(format!(
                        "{at}: speed {speed} m/s exceeds MPC_XY_VEL_MAX = {} m/s",
                        self.p.mpc_xy_vel_max
                    ));
                }
            }
            NavItem::SetRateReference { hz, .. } => {
                self.check_rate(hz).map_err(|e| format!("{at}: {e}"))?;
            }
            NavItem::SetCurrent { seq } => {
                if !items.iter().any(|o| o.seq == seq) {
                    return Err(format!(
                        "{at}: jumps to seq {seq}, which is not in the mission"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Make `items` the active mission (a completed, valid upload). Progress
    /// restarts: current = first item, nothing reached, state NotStarted, so
    /// that MAVSDK cannot count the old mission's progress toward the new one
    /// (research note 2.6). Invalid items are refused with the reason and the
    /// active mission is left untouched.
    pub fn replace_mission(&mut self, items: Vec<MissionItem>) -> Result<(), String> {
        if items.len() >= u16::MAX as usize {
            return Err(format!(
                "{} items: more than a mission can hold",
                items.len()
            ));
        }
        for (i, m) in items.iter().enumerate() {
            self.check_item(i, m, &items)?;
            if items[..i].iter().any(|o| o.seq == m.seq) {
                return Err(format!("mission item {i}: seq {} appears twice", m.seq));
            }
        }
        let n = items.len();
        self.mission = items;
        self.reset_progress();
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Mission with {n} items accepted"),
        );
        if n == 0 && self.mode == FlightMode::Mission {
            self.set_mode(FlightMode::Hold);
        }
        Ok(())
    }

    /// Clear the mission (MISSION_CLEAR_ALL): state NoMission; MISSION mode
    /// falls back to HOLD.
    pub fn clear_mission(&mut self) {
        self.mission.clear();
        self.reset_progress();
        self.emit(EventKind::Info, Severity::Info, "Mission cleared".into());
        if self.mode == FlightMode::Mission {
            self.set_mode(FlightMode::Hold);
        }
    }

    fn reset_progress(&mut self) {
        self.cur = 0;
        self.begun = None;
        self.reached_any = false;
        self.finished = false;
        self.started = false;
        self.in_radius_since = None;
        self.mission_takeoff = false;
        self.end_run();
        self.reach_until = None;
    }

    /// Stop following a trajectory segment (the reference stays where it is,
    /// with its velocity, so that whatever follows brakes smoothly).
    fn end_run(&mut self) {
        self.run = None;
        self.ff_accel = Vec3::zeros();
        if self.task == Task::Trajectory {
            self.task = Task::Fly {
                target: self.stop_point(),
            };
        }
    }

    fn index_of(&self, seq: u16) -> Option<usize> {
        self.mission.iter().position(|m| m.seq == seq)
    }

    fn check_rate(&self, hz: f64) -> Result<(), String> {
        if !(hz.is_finite() && (self.p.cps_rate_min..=self.p.cps_rate_max).contains(&hz)) {
            return Err(format!(
                "rate reference {hz} Hz outside [{}, {}] Hz",
                self.p.cps_rate_min, self.p.cps_rate_max
            ));
        }
        Ok(())
    }

    // -------------------------------------------------------------- commands

    fn in_air(&self) -> bool {
        self.landed != LandedState::OnGround
    }

    /// Braking point: where the reference stops if it decelerates now.
    fn stop_point(&self) -> Vec3 {
        let v = self.carrot.vel.norm();
        self.carrot.pos + self.carrot.vel * (v / (2.0 * self.p.carrot_accel))
    }

    fn set_mode(&mut self, to: FlightMode) {
        let from = self.mode;
        if from == FlightMode::Mission && to != FlightMode::Mission {
            self.begun = None;
            self.mission_takeoff = false;
            self.end_run();
        }
        self.mode = to;
        if from != to {
            self.emit(
                EventKind::ModeChanged { from, to },
                Severity::Info,
                format!("Mode {} -> {}", from.name(), to.name()),
            );
        }
        // A landing or take-off interrupted by another mode: in the air.
        if (self.landed == LandedState::Landing && to != FlightMode::Land)
            || (self.landed == LandedState::Takeoff && to != FlightMode::Takeoff)
        {
            self.set_landed(LandedState::InAir);
        }
        if !self.armed || !self.in_air() {
            if !(to == FlightMode::Takeoff && self.armed) {
                self.task = Task::Idle;
            }
            return;
        }
        self.task = match to {
            FlightMode::Hold => Task::Fly {
                target: self.stop_point(),
            },
            FlightMode::Mission => self.task, // the mission step begins its item
            FlightMode::Takeoff => self.task, // set by the caller
            FlightMode::Land => {
                self.set_landed(LandedState::Landing);
                Task::Land {
                    xy: None,
                    descending: true,
                }
            }
            FlightMode::Rtl => Task::RtlClimb {
                z: self.carrot.pos.z.max(self.home.z + self.p.rtl_return_alt),
            },
            FlightMode::Offboard => Task::Offboard,
        };
        self.leg_start = self.carrot.pos;
    }

    fn set_landed(&mut self, s: LandedState) {
        if self.landed != s {
            self.landed = s;
            let name = match s {
                LandedState::OnGround => "Landed",
                LandedState::Takeoff => "Taking off",
                LandedState::InAir => "In air",
                LandedState::Landing => "Landing",
            };
            self.emit(
                EventKind::LandedStateChanged(s),
                Severity::Info,
                name.to_string(),
            );
        }
    }

    fn disarm(&mut self, why: &str, severity: Severity) {
        if !self.armed {
            return;
        }
        self.armed = false;
        self.task = Task::Idle;
        self.touchdown_since = None;
        self.emit(EventKind::Disarmed, severity, format!("Disarmed: {why}"));
        if self.mode != FlightMode::Hold && self.mode != FlightMode::Offboard {
            self.set_mode(FlightMode::Hold);
        }
    }

    fn start_climb(&mut self, target: Vec3) {
        if self.landed == LandedState::OnGround {
            self.liftoff_z = self.carrot.pos.z;
            self.set_landed(LandedState::Takeoff);
        }
        self.leg_start = self.carrot.pos;
        self.task = Task::Climb { target };
    }

    fn takeoff_target(&self, altitude: f64) -> Vec3 {
        Vec3::new(self.carrot.pos.x, self.carrot.pos.y, self.home.z + altitude)
    }

    fn offboard_fresh(&self, t: f64) -> bool {
        self.offboard
            .is_some_and(|s| t - s.t <= self.p.com_of_loss_t && t >= s.t - 1e-9)
    }

    /// Take one command from the ground at sim time `t` with the vehicle in
    /// state `x`. A refusal says why (and is also queued as an event for
    /// STATUSTEXT). Commands already in effect are accepted again with
    /// `changed: false` (MAVSDK retransmits; each copy needs its ACK).
    pub fn handle(&mut self, t: f64, x: &PhysState, cmd: Command) -> Result<Accepted, Refusal> {
        let t = if t.is_finite() { t.max(self.t) } else { self.t };
        self.t = t;
        let finite_pos = finite3(&position(x));
        if self.landed == LandedState::OnGround && !self.armed && finite_pos {
            self.carrot = Carrot::at(position(x));
        }
        let done = Ok(Accepted { changed: true });
        let same = Ok(Accepted { changed: false });
        use RefusalKind::*;
        match cmd {
            Command::Arm => {
                if self.armed {
                    return same;
                }
                if self.in_air() {
                    return self.refused(refuse(Denied, "Arming denied: vehicle not landed"));
                }
                if !x.iter().all(|v| v.is_finite()) {
                    return self.refused(refuse(
                        TemporarilyRejected,
                        "Arming denied: vehicle state not finite",
                    ));
                }
                let v = Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]).norm();
                if !v.is_finite() || v > 0.5 {
                    return self.refused(refuse(
                        TemporarilyRejected,
                        format!("Arming denied: vehicle moving at {v:.2} m/s"),
                    ));
                }
                self.armed = true;
                self.armed_at = t;
                self.flew = false;
                self.on_ground_since = t;
                self.carrot = Carrot::at(position(x));
                self.emit(EventKind::Armed, Severity::Info, "Armed".into());
                done
            }
            Command::Disarm { force } => {
                if !self.armed {
                    return same;
                }
                if self.in_air() && !force {
                    return self.refused(refuse(Denied, "Disarming denied: vehicle in air"));
                }
                let why = if force { "forced" } else { "by command" };
                self.disarm(why, Severity::Notice);
                done
            }
            Command::Takeoff { altitude } => {
                let alt = altitude
                    .filter(|a| !a.is_nan())
                    .unwrap_or(self.p.mis_takeoff_alt);
                if !(alt.is_finite() && alt > 0.0) {
                    return self.refused(refuse(
                        Denied,
                        format!("Takeoff denied: altitude {alt} m must be positive"),
                    ));
                }
                if !self.armed {
                    return self.refused(refuse(Denied, "Takeoff denied: vehicle not armed"));
                }
                if self.mode == FlightMode::Takeoff {
                    return same;
                }
                let target = self.takeoff_target(alt);
                self.set_mode(FlightMode::Takeoff);
                self.start_climb(target);
                done
            }
            Command::Land | Command::SetMode(FlightMode::Land) => {
                if self.mode == FlightMode::Land {
                    return same;
                }
                self.set_mode(FlightMode::Land);
                done
            }
            Command::ReturnToLaunch | Command::SetMode(FlightMode::Rtl) => {
                if self.mode == FlightMode::Rtl {
                    return same;
                }
                self.set_mode(FlightMode::Rtl);
                done
            }
            Command::SetMode(FlightMode::Hold) => {
                if self.mode == FlightMode::Hold {
                    return same;
                }
                self.set_mode(FlightMode::Hold);
                done
            }
            Command::SetMode(FlightMode::Takeoff) => {
                self.handle(t, x, Command::Takeoff { altitude: None })
            }
            Command::SetMode(FlightMode::Mission) => self.start_mission(None),
            Command::MissionStart { first_item } => self.start_mission(first_item),
            Command::SetMode(FlightMode::Offboard) => {
                if self.mode == FlightMode::Offboard {
                    return same;
                }
                if !self.offboard_fresh(t) {
                    return self.refused(refuse(
                        TemporarilyRejected,
                        format!(
                            "Offboard denied: no setpoint in the last {} s",
                            self.p.com_of_loss_t
                        ),
                    ));
                }
                self.set_mode(FlightMode::Offboard);
                if self.armed {
                    self.task = Task::Offboard;
                }
                done
            }
            Command::SetCurrentItem(seq) => {
                let Some(i) = self.index_of(seq) else {
                    return self.refused(refuse(
                        Denied,
                        format!(
                            "Set current denied: no mission item {seq} ({} items)",
                            self.mission.len()
                        ),
                    ));
                };
                self.cur = i;
                self.begun = None;
                self.finished = false;
                self.in_radius_since = None;
                self.end_run();
                self.emit(
                    EventKind::CurrentItemChanged(seq),
                    Severity::Info,
                    format!("Mission: current item {seq}"),
                );
                done
            }
            Command::SetHome(h) => {
                if !finite3(&h) {
                    return self.refused(refuse(Denied, "Set home denied: position not finite"));
                }
                self.home = h;
                self.emit(
                    EventKind::Info,
                    Severity::Info,
                    format!("Home set to ({:.2}, {:.2}, {:.2}) m", h.x, h.y, h.z),
                );
                done
            }
            Command::ChangeSpeed(v) => {
                if !(v.is_finite() && v > 0.0 && v <= self.p.mpc_xy_vel_max) {
                    return self.refused(refuse(
                        Denied,
                        format!(
                            "Change speed denied: {v} m/s outside (0, {}] m/s",
                            self.p.mpc_xy_vel_max
                        ),
                    ));
                }
                self.speed = Some(v);
                let when = if self.run.is_some() {
                    " (from the next trajectory segment)"
                } else {
                    ""
                };
                self.emit(
                    EventKind::Info,
                    Severity::Info,
                    format!("Speed set to {v} m/s{when}"),
                );
                done
            }
            Command::Reposition(target) => {
                if !finite3(&target) {
                    return self.refused(refuse(Denied, "Reposition denied: target not finite"));
                }
                if let Some(why) = self.outside_fence(&target) {
                    return self
                        .refused(refuse(Denied, format!("Reposition denied: target {why}")));
                }
                if !self.armed || !self.in_air() {
                    return self.refused(refuse(
                        TemporarilyRejected,
                        "Reposition rejected: vehicle not flying",
                    ));
                }
                self.set_mode(FlightMode::Hold);
                self.leg_start = self.carrot.pos;
                self.task = Task::Fly { target };
                done
            }
            Command::SetRateReference { hz, fixed_rate } => {
                if let Err(e) = self.check_rate(hz) {
                    return self.refused(refuse(Denied, format!("Rate reference denied: {e}")));
                }
                if self.rate_ref == (hz, fixed_rate) {
                    return same;
                }
                self.set_rate(hz, fixed_rate);
                done
            }
            Command::OffboardSetpoint { position, velocity } => {
                if !finite3(&position) || velocity.is_some_and(|v| !finite3(&v)) {
                    return self.refused(refuse(Denied, "Offboard setpoint not finite"));
                }
                self.offboard = Some(Setpoint {
                    t,
                    position,
                    velocity,
                });
                done
            }
            Command::GroundStationHeartbeat(link) => {
                match self.links.iter_mut().find(|(l, _)| *l == link) {
                    Some(entry) => entry.1 = entry.1.max(t),
                    None => self.links.push((link, t)),
                }
                if self.dl_lost {
                    self.dl_lost = false;
                    self.emit(
                        EventKind::Recovered(Failsafe::DataLinkLost),
                        Severity::Info,
                        "Data link regained".into(),
                    );
                }
                same
            }
        }
    }

    fn set_rate(&mut self, hz: f64, fixed_rate: bool) {
        self.rate_ref = (hz, fixed_rate);
        let how = if fixed_rate {
            "fixed-rate DLQR"
        } else {
            "co-regulated"
        };
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Control rate reference {hz} Hz ({how})"),
        );
    }

    fn start_mission(&mut self, first: Option<u16>) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        if self.mission.is_empty() {
            return self.refused(refuse(Denied, "Mission start denied: no mission uploaded"));
        }
        if let Some(seq) = first {
            let Some(i) = self.index_of(seq) else {
                return self.refused(refuse(
                    Denied,
                    format!("Mission start denied: no mission item {seq}"),
                ));
            };
            self.cur = i;
            self.begun = None;
            self.finished = false;
            self.end_run();
        } else if self.mode == FlightMode::Mission && !self.finished {
            return Ok(Accepted { changed: false });
        }
        if self.finished {
            // A completed mission restarts from the beginning (PX4).
            self.reset_progress();
        }
        self.set_mode(FlightMode::Mission);
        self.begun = None;
        self.end_run();
        self.reach_until = None;
        self.exec = self.p.cps_mis_mode;
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Mission: waypoints in {} mode", self.exec.name()),
        );
        Ok(Accepted { changed: true })
    }

    // ---------------------------------------------------------------- update

    fn limits(&self, down: f64) -> Limits {
        Limits {
            horizontal: self.speed.unwrap_or(self.p.mpc_xy_cruise),
            up: self.p.mpc_z_vel_max_up,
            down,
            accel: self.p.carrot_accel,
            lead: self.p.carrot_lead,
        }
    }

    fn outside_fence(&self, p: &Vec3) -> Option<String> {
        let h = (p.xy() - self.home.xy()).norm();
        if self.p.gf_max_hor_dist > 0.0 && h > self.p.gf_max_hor_dist {
            return Some(format!(
                "{h:.1} m from home, beyond GF_MAX_HOR_DIST = {} m",
                self.p.gf_max_hor_dist
            ));
        }
        let v = p.z - self.home.z;
        if self.p.gf_max_ver_dist > 0.0 && v > self.p.gf_max_ver_dist {
            return Some(format!(
                "{v:.1} m above home, beyond GF_MAX_VER_DIST = {} m",
                self.p.gf_max_ver_dist
            ));
        }
        None
    }

    /// Advance the state machine to sim time `t` (non-decreasing) with the
    /// vehicle in state `x`, and say what to fly until the next control
    /// instant. Call once per control instant.
    pub fn update(&mut self, t: f64, x: &PhysState) -> AutopilotOutput {
        let t = if t.is_finite() { t.max(self.t) } else { self.t };
        self.t = t;
        let pos = position(x);
        let vel = Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]);
        let dt = self.last.map_or(0.0, |(t0, _)| t - t0);
        let state_ok = x.iter().all(|v| v.is_finite());

        if state_ok {
            // The vehicle was displaced far from its reference (a state reset,
            // a disturbance): restart the reference where the vehicle is
            // rather than hand the LQR a large step.
            let gap = (self.carrot.pos - pos).norm();
            if !(gap.is_finite() && gap <= 2.0 * self.p.carrot_lead) {
                self.carrot = Carrot::at(pos);
            }
            self.failsafes(t, dt, x, &pos, &vel);
            self.detect_rest(t, &vel);
            self.step_tasks(t, dt, &pos);
            self.detect_touchdown(t, &pos, &vel);
            self.disarm_timers(t);
        }
        self.last = Some((t, vel.z));

        let motors = if self.armed && self.in_air() {
            MotorCommand::Flying
        } else {
            MotorCommand::Off
        };
        let mut reference = if motors == MotorCommand::Off && state_ok {
            Reference::hold(pos)
        } else {
            Reference {
                position: self.carrot.pos,
                velocity: self.carrot.vel,
                acceleration: if self.task == Task::Trajectory {
                    self.ff_accel
                } else {
                    Vec3::zeros()
                },
                leg_start: self.leg_start,
                waypoint: self.cur,
                rate_ref: None,
            }
        };
        if self.mode == FlightMode::Offboard && motors == MotorCommand::Flying {
            if let Some(sp) = self.offboard {
                if let Some(v) = sp.velocity {
                    if (self.carrot.pos - sp.position).norm() < 0.5 * self.p.carrot_lead {
                        reference.velocity = v;
                    }
                }
            }
        }
        reference.waypoint = self.cur;
        reference.rate_ref = Some(self.rate_ref.0);
        AutopilotOutput {
            reference,
            motors,
            rate_ref: self.rate_ref,
            events: std::mem::take(&mut self.events),
        }
    }

    fn failsafes(&mut self, t: f64, dt: f64, x: &PhysState, pos: &Vec3, vel: &Vec3) {
        let airborne = self.armed && self.in_air();
        // Crash: excessive tilt, or a deceleration only the ground produces.
        if airborne {
            let tilt = tilt(x);
            let impact = self.last.and_then(|(_, vz0)| {
                let decel = (vel.z - vz0) / dt;
                (dt > 0.0 && vz0 < -IMPACT_MIN_SPEED && decel > self.p.fd_impact_decel)
                    .then_some(-vz0)
            });
            if tilt > self.p.fd_fail_tilt || impact.is_some() {
                let what = match impact {
                    Some(s) => format!("ground impact at {s:.1} m/s"),
                    None => format!(
                        "tilt {:.0} deg beyond {:.0} deg",
                        tilt.to_degrees(),
                        self.p.fd_fail_tilt.to_degrees()
                    ),
                };
                self.emit(
                    EventKind::Failsafe(Failsafe::Crash),
                    Severity::Emergency,
                    format!("Crash detected: {what}"),
                );
                self.disarm("crash", Severity::Emergency);
                return;
            }
        }
        // Data link: armed once any ground station has sent a heartbeat.
        if let Some(last) = self.links.iter().map(|l| l.1).reduce(f64::max) {
            if !self.dl_lost && t - last > self.p.com_dl_loss_t {
                self.dl_lost = true;
                let act = self.p.nav_dll_act;
                let mut text = format!(
                    "Data link lost: no ground-station heartbeat for {:.1} s",
                    t - last
                );
                if airborne {
                    text += match act {
                        LinkLossAction::Disabled => ", no action",
                        LinkLossAction::Hold => ", holding",
                        LinkLossAction::ReturnToLaunch => ", returning to launch",
                        LinkLossAction::Land => ", landing",
                        LinkLossAction::Disarm => ", disarming",
                    };
                }
                self.emit(
                    EventKind::Failsafe(Failsafe::DataLinkLost),
                    Severity::Critical,
                    text,
                );
                if airborne {
                    match act {
                        LinkLossAction::Disabled => {}
                        LinkLossAction::Hold => self.failsafe_mode(FlightMode::Hold),
                        LinkLossAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
                        LinkLossAction::Land => self.failsafe_mode(FlightMode::Land),
                        LinkLossAction::Disarm => self.disarm("data link lost", Severity::Critical),
                    }
                }
            }
        }
        // Geofence cylinder around home. The action fires on a breach, and
        // again whenever a mode that could carry the vehicle further out
        // (MISSION, OFFBOARD, TAKEOFF) is entered while still outside.
        let acting = !matches!(self.p.gf_action, FenceAction::None | FenceAction::Warning);
        let outward = matches!(
            self.mode,
            FlightMode::Mission | FlightMode::Offboard | FlightMode::Takeoff
        );
        match self.outside_fence(pos) {
            Some(why) if airborne && (!self.fence_out || (acting && outward)) => {
                self.fence_out = true;
                let act = self.p.gf_action;
                self.emit(
                    EventKind::Failsafe(Failsafe::Geofence),
                    Severity::Critical,
                    format!("Geofence breached: {why}"),
                );
                match act {
                    FenceAction::None | FenceAction::Warning => {}
                    FenceAction::Hold => self.failsafe_mode(FlightMode::Hold),
                    FenceAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
                    FenceAction::Land => self.failsafe_mode(FlightMode::Land),
                    FenceAction::Terminate => self.disarm("geofence terminate", Severity::Critical),
                }
            }
            None if self.fence_out => {
                self.fence_out = false;
                self.emit(
                    EventKind::Recovered(Failsafe::Geofence),
                    Severity::Info,
                    "Back inside the geofence".into(),
                );
            }
            _ => {}
        }
        // Offboard setpoints stopped.
        if self.mode == FlightMode::Offboard && !self.offboard_fresh(t) {
            self.emit(
                EventKind::Failsafe(Failsafe::OffboardLost),
                Severity::Critical,
                format!(
                    "Offboard setpoints lost for {} s: holding",
                    self.p.com_of_loss_t
                ),
            );
            self.failsafe_mode(FlightMode::Hold);
        }
    }

    /// A failsafe mode change: Land and RTL are not re-entered (already the
    /// safe action), and a landing is never turned into a hold.
    fn failsafe_mode(&mut self, to: FlightMode) {
        if self.mode == FlightMode::Land || (self.mode == FlightMode::Rtl && to != FlightMode::Land)
        {
            return;
        }
        if self.mode != to {
            self.set_mode(to);
        }
    }

    fn detect_rest(&mut self, t: f64, vel: &Vec3) {
        // A disarmed vehicle that has come to rest is on the ground.
        if self.armed || self.landed == LandedState::OnGround {
            self.rest_since = None;
            return;
        }
        if vel.norm() < TOUCHDOWN_VZ {
            let since = *self.rest_since.get_or_insert(t);
            if t - since >= TOUCHDOWN_TIME {
                self.rest_since = None;
                self.set_landed(LandedState::OnGround);
            }
        } else {
            self.rest_since = None;
        }
    }

    fn detect_touchdown(&mut self, t: f64, pos: &Vec3, vel: &Vec3) {
        // Only while commanded down: a descending landing, or Offboard.
        let descending = matches!(
            self.task,
            Task::Land {
                descending: true,
                ..
            } | Task::Offboard
        );
        let blocked = descending && self.carrot.pos.z < pos.z - TOUCHDOWN_BLOCKED;
        let still = vel.z.abs() < TOUCHDOWN_VZ && vel.xy().norm() < TOUCHDOWN_VXY;
        if !(self.armed && self.in_air() && blocked && still) {
            self.touchdown_since = None;
            return;
        }
        let since = *self.touchdown_since.get_or_insert(t);
        if t - since < TOUCHDOWN_TIME {
            return;
        }
        self.touchdown_since = None;
        self.set_landed(LandedState::OnGround);
        self.flew = true;
        self.on_ground_since = t;
        self.task = Task::Idle;
        self.carrot = Carrot::at(*pos);
        if self.mode == FlightMode::Mission {
            if let Some(m) = self.mission.get(self.cur) {
                if matches!(m.item, NavItem::Land { .. } | NavItem::ReturnToLaunch) {
                    self.item_reached();
                    self.step_mission(t, pos);
                }
            }
        }
    }

    fn disarm_timers(&mut self, t: f64) {
        if !self.armed || self.in_air() {
            return;
        }
        if self.flew {
            if self.p.com_disarm_land > 0.0 && t - self.on_ground_since >= self.p.com_disarm_land {
                self.disarm("landed", Severity::Info);
            }
        } else if self.p.com_disarm_prflt > 0.0 && t - self.armed_at >= self.p.com_disarm_prflt {
            self.disarm("no take-off after arming", Severity::Notice);
        }
    }

    fn step_tasks(&mut self, t: f64, dt: f64, pos: &Vec3) {
        if !self.armed {
            self.task = Task::Idle;
        }
        if self.mode == FlightMode::Mission && self.armed {
            self.step_mission(t, pos);
        }
        if self.mode == FlightMode::Offboard && self.armed {
            if let Some(sp) = self.offboard {
                if self.landed == LandedState::OnGround && sp.position.z > pos.z + OFFBOARD_LIFTOFF
                {
                    self.liftoff_z = pos.z;
                    self.set_landed(LandedState::Takeoff);
                    self.carrot = Carrot::at(*pos);
                }
                if self.landed == LandedState::Takeoff && pos.z > self.liftoff_z + OFFBOARD_IN_AIR {
                    self.set_landed(LandedState::InAir);
                }
                if self.in_air() {
                    self.task = Task::Offboard;
                }
            }
        }
        if self.move_carrot(dt, pos) {
            // The primitive finished.
            match (self.task, self.mode) {
                (Task::Climb { target }, FlightMode::Takeoff) => {
                    self.set_landed(LandedState::InAir);
                    self.set_mode(FlightMode::Hold);
                    self.task = Task::Fly { target };
                }
                (Task::Climb { target }, _) => {
                    self.set_landed(LandedState::InAir);
                    self.task = Task::Fly { target };
                }
                _ => {}
            }
        }
    }

    /// Move the reference for the current task; true when a climb, RTL
    /// stage or approach finished.
    fn move_carrot(&mut self, dt: f64, pos: &Vec3) -> bool {
        let down = self.p.mpc_z_vel_max_dn;
        let land = self.p.mpc_land_speed;
        match self.task {
            Task::Idle => {
                self.carrot = Carrot::at(*pos);
                false
            }
            Task::Climb { target } => {
                self.carrot.advance(&target, dt, &self.limits(down), pos);
                self.carrot.arrived(&target) && (pos.z - target.z).abs() < self.p.nav_mc_alt_rad
            }
            Task::Fly { target } => {
                self.carrot.advance(&target, dt, &self.limits(down), pos);
                false
            }
            Task::Offboard => {
                if let Some(sp) = self.offboard {
                    self.carrot
                        .advance(&sp.position, dt, &self.limits(down), pos);
                }
                false
            }
            Task::Trajectory => {
                self.follow_trajectory(pos);
                false
            }
            Task::Land { xy, descending } => {
                let c = self.carrot.pos;
                if !descending {
                    let (x, y) = xy.unwrap_or((c.x, c.y));
                    let target = Vec3::new(x, y, c.z);
                    self.carrot.advance(&target, dt, &self.limits(down), pos);
                    if self.carrot.arrived(&target)
                        && (pos.xy() - target.xy()).norm() < self.p.nav_acc_rad
                    {
                        self.task = Task::Land {
                            xy,
                            descending: true,
                        };
                        self.set_landed(LandedState::Landing);
                    }
                } else {
                    let (x, y) = xy.unwrap_or((c.x, c.y));
                    // A target far below: the lead limit keeps the carrot
                    // within reach once the ground stops the vehicle.
                    let target = Vec3::new(x, y, c.z - 1e3);
                    self.carrot.advance(&target, dt, &self.limits(land), pos);
                }
                false
            }
            Task::RtlClimb { z } => {
                let c = self.carrot.pos;
                let target = Vec3::new(c.x, c.y, z);
                self.carrot.advance(&target, dt, &self.limits(down), pos);
                if self.carrot.arrived(&target) && (pos.z - z).abs() < self.p.nav_mc_alt_rad {
                    self.leg_start = self.carrot.pos;
                    self.task = Task::RtlReturn { z };
                    self.emit(
                        EventKind::Info,
                        Severity::Info,
                        "RTL: returning home".into(),
                    );
                }
                false
            }
            Task::RtlReturn { z } => {
                let target = Vec3::new(self.home.x, self.home.y, z);
                self.carrot.advance(&target, dt, &self.limits(down), pos);
                if self.carrot.arrived(&target)
                    && (pos.xy() - target.xy()).norm() < self.p.nav_acc_rad
                {
                    self.task = Task::Land {
                        xy: Some((self.home.x, self.home.y)),
                        descending: true,
                    };
                    self.set_landed(LandedState::Landing);
                    self.emit(EventKind::Info, Severity::Info, "RTL: landing".into());
                }
                false
            }
        }
    }

    // ------------------------------------------------------ mission execution

    fn item_reached(&mut self) {
        let seq = self.mission[self.cur].seq;
        self.reached_any = true;
        self.emit(
            EventKind::ItemReached(seq),
            Severity::Info,
            format!("Mission item {seq} reached"),
        );
        self.advance_item();
    }

    fn advance_item(&mut self) {
        self.cur += 1;
        self.begun = None;
        self.in_radius_since = None;
        if let Some(m) = self.mission.get(self.cur) {
            let seq = m.seq;
            self.emit(
                EventKind::CurrentItemChanged(seq),
                Severity::Info,
                format!("Mission: current item {seq}"),
            );
        }
    }

    fn finish_mission(&mut self) {
        self.finished = true;
        self.cur = self.mission.len().saturating_sub(1);
        self.begun = None;
        self.emit(
            EventKind::MissionFinished,
            Severity::Info,
            "Mission finished, holding".into(),
        );
        self.set_mode(FlightMode::Hold);
    }

    /// Begin item `self.cur`: choose the motion for it.
    fn begin_item(&mut self, t: f64) {
        let item = self.mission[self.cur].item;
        self.begun = Some(self.cur);
        self.item_t0 = t;
        self.in_radius_since = None;
        let c = self.carrot.pos;
        match item {
            NavItem::Waypoint {
                position, hold_s, ..
            } => match self.waypoint_mode() {
                MissionExecution::Reach => {
                    self.leg_start = self.waypoint_before(self.cur).unwrap_or(c);
                    self.task = Task::Fly { target: position };
                }
                MissionExecution::Timed => {
                    self.leg_start = self.waypoint_before(self.cur).unwrap_or(c);
                    self.task = Task::Fly { target: position };
                    self.timed_until = t + self.timed_leg_time(&c, &position) + hold_s;
                }
                MissionExecution::Trajectory => {
                    if !self.run.as_ref().is_some_and(|r| r.covers(self.cur)) {
                        self.begin_run(t);
                    }
                }
            },
            NavItem::Takeoff { altitude } => {
                let alt = if altitude.is_nan() {
                    self.p.mis_takeoff_alt
                } else {
                    altitude
                };
                let target = self.takeoff_target(alt);
                if self.in_air() && c.z >= target.z - self.p.nav_mc_alt_rad {
                    // Already that high: reached at once (no descent).
                    self.task = Task::Fly {
                        target: self.stop_point(),
                    };
                } else {
                    self.start_climb(target);
                }
            }
            NavItem::Land { position } => {
                let xy = position.map(|p| (p.x, p.y));
                self.leg_start = c;
                self.task = Task::Land {
                    xy,
                    descending: xy.is_none(),
                };
                if xy.is_none() {
                    self.set_landed(LandedState::Landing);
                }
            }
            NavItem::ReturnToLaunch => {
                self.leg_start = c;
                self.task = Task::RtlClimb {
                    z: c.z.max(self.home.z + self.p.rtl_return_alt),
                };
            }
            NavItem::Delay { .. } => {
                self.task = Task::Fly {
                    target: self.stop_point(),
                };
            }
            _ => {}
        }
    }

    /// The last waypoint before item `i`, the start of its leg.
    fn waypoint_before(&self, i: usize) -> Option<Vec3> {
        self.mission[..i].iter().rev().find_map(|m| match m.item {
            NavItem::Waypoint { position, .. } => Some(position),
            _ => None,
        })
    }

    fn step_mission(&mut self, t: f64, pos: &Vec3) {
        if self.mission.is_empty() || self.finished {
            return;
        }
        self.started = true;
        // DO items take effect at once; a bounded loop so that a jump cycle
        // cannot hang the control step.
        for _ in 0..=self.mission.len() {
            let Some(m) = self.mission.get(self.cur) else {
                break;
            };
            match m.item {
                NavItem::ChangeSpeed { speed } => {
                    self.speed = (speed.is_finite() && speed > 0.0).then_some(speed);
                    self.advance_item();
                }
                NavItem::SetRateReference { hz, fixed_rate } => {
                    self.set_rate(hz, fixed_rate);
                    self.advance_item();
                }
                NavItem::SetCurrent { seq } => {
                    self.cur = self.index_of(seq).unwrap_or(self.mission.len());
                    self.begun = None;
                    self.in_radius_since = None;
                    if let Some(m) = self.mission.get(self.cur) {
                        let seq = m.seq;
                        self.emit(
                            EventKind::CurrentItemChanged(seq),
                            Severity::Info,
                            format!("Mission: jump to item {seq}"),
                        );
                    }
                }
                _ => break,
            }
        }
        if self.cur >= self.mission.len() {
            self.finish_mission();
            return;
        }
        if !self.mission[self.cur].item.is_nav() {
            return; // a jump cycle: try again next instant
        }
        // Armed on the ground: an implicit take-off first (MAVSDK's mission
        // example arms and starts without a take-off), unless the item is a
        // take-off itself, or a landing (reached at once on the ground).
        let item = self.mission[self.cur].item;
        let needs_air = matches!(item, NavItem::Waypoint { .. } | NavItem::Delay { .. });
        if self.landed == LandedState::OnGround && needs_air && !self.mission_takeoff {
            self.mission_takeoff = true;
            let target = self.takeoff_target(self.p.mis_takeoff_alt);
            self.start_climb(target);
            self.emit(
                EventKind::Info,
                Severity::Info,
                "Mission: taking off first".into(),
            );
            return;
        }
        if self.mission_takeoff {
            if matches!(self.task, Task::Climb { .. }) {
                return;
            }
            self.mission_takeoff = false;
        }
        if self.begun != Some(self.cur) {
            self.begin_item(t);
        }
        if self.begun != Some(self.cur) {
            return; // a trajectory segment waits for the reference to stop
        }
        let waypoint_mode = self.waypoint_mode();
        let reached = match self.mission[self.cur].item {
            NavItem::Waypoint { .. } if waypoint_mode == MissionExecution::Timed => {
                t >= self.timed_until
            }
            NavItem::Waypoint { .. }
                if self
                    .run
                    .as_ref()
                    .is_some_and(|r| r.covers(self.cur) && !r.is_last(self.cur)) =>
            {
                // Passed by the trajectory (the last waypoint of a segment is
                // reached as in reach mode once the trajectory has ended).
                self.run
                    .as_ref()
                    .and_then(|r| r.pass_time(self.cur).map(|p| t - r.t0 >= p))
                    .unwrap_or(false)
            }
            NavItem::Waypoint { .. } if self.task == Task::Trajectory => false,
            NavItem::Waypoint {
                position,
                hold_s,
                acceptance_radius,
                ..
            } => {
                let r = if acceptance_radius.is_nan() || acceptance_radius <= 0.0 {
                    self.p.nav_acc_rad
                } else {
                    acceptance_radius
                };
                let inside = (pos.xy() - position.xy()).norm() < r
                    && (pos.z - position.z).abs() < self.p.nav_mc_alt_rad;
                if inside && self.in_radius_since.is_none() {
                    self.in_radius_since = Some(t);
                }
                self.in_radius_since.is_some_and(|s| t - s >= hold_s)
            }
            NavItem::Takeoff { .. } => !matches!(self.task, Task::Climb { .. }),
            NavItem::Delay { seconds } => t - self.item_t0 >= seconds,
            // Reached on touchdown (detect_touchdown), or at once when
            // already on the ground.
            NavItem::Land { .. } | NavItem::ReturnToLaunch => self.landed == LandedState::OnGround,
            _ => false,
        };
        if reached {
            let last_of_run = self.run.as_ref().is_some_and(|r| r.is_last(self.cur));
            self.item_reached();
            if last_of_run {
                self.end_run();
            }
        }
    }

    // ------------------------------------------- timed and trajectory modes

    /// How the current waypoint is flown: the mission's mode, except reach
    /// for a trajectory segment that could not be planned or tracked.
    fn waypoint_mode(&self) -> MissionExecution {
        match (self.exec, self.reach_until) {
            (MissionExecution::Trajectory, Some(k)) if self.cur <= k => MissionExecution::Reach,
            (e, _) => e,
        }
    }

    /// Timed mode's leg time to `target` from `from`, s: the moving
    /// reference's own flight time at the speed and acceleration limits
    /// (the trapezoid `L / v + v / a`, or the triangle `2 sqrt(L / a)` on a
    /// leg too short to reach `v`). The item's hold time is added by the caller.
    fn timed_leg_time(&self, from: &Vec3, target: &Vec3) -> f64 {
        let d = target - from;
        let len = d.norm();
        if len < 1e-9 {
            return 0.0;
        }
        let v = Carrot::speed_limit(&d, &self.limits(self.p.mpc_z_vel_max_dn));
        let a = self.p.carrot_accel;
        if len >= v * v / a {
            len / v + v / a
        } else {
            2.0 * (len / a).sqrt()
        }
    }

    /// The waypoints of the trajectory segment that starts at mission index
    /// `first` (a waypoint): it and the waypoints after it, across
    /// control-rate items (which apply as the trajectory passes them), up to
    /// and including the first waypoint with a hold time (the vehicle stops
    /// there), and before any other item: take-off, land, RTL, delay, speed
    /// change and jump items end a segment.
    fn run_items(&self, first: usize) -> Vec<(usize, Vec3)> {
        let mut out = Vec::new();
        for (i, m) in self.mission.iter().enumerate().skip(first) {
            match m.item {
                NavItem::Waypoint {
                    position, hold_s, ..
                } => {
                    out.push((i, position));
                    if hold_s > 0.0 {
                        break;
                    }
                }
                NavItem::SetRateReference { .. } => {}
                _ => break,
            }
        }
        out
    }

    /// Plan and start the trajectory segment beginning at the current item,
    /// from the reference point once it is at rest (after a take-off it is;
    /// otherwise it brakes first). A segment that cannot be planned is flown
    /// in reach mode, announced with the reason.
    fn begin_run(&mut self, t: f64) {
        self.end_run();
        if self.carrot.vel.norm() > TRAJECTORY_START_SPEED {
            self.task = Task::Fly {
                target: self.stop_point(),
            };
            self.begun = None; // try again next instant
            return;
        }
        let items = self.run_items(self.cur);
        let Some(&(last, _)) = items.last() else {
            return;
        };
        let first_seq = self.mission[self.cur].seq;
        let last_seq = self.mission[last].seq;
        match self.plan_run(&items) {
            Ok(Some((reference, passes))) => {
                let traj = reference.trajectory();
                let text = format!(
                    "Trajectory: items {first_seq}-{last_seq}, {} waypoint(s), {:.1} s at up to {:.2} m/s",
                    items.len(),
                    traj.duration(),
                    traj.limits().v_max
                );
                self.emit(EventKind::Info, Severity::Info, text);
                self.run = Some(TrajectoryRun {
                    reference,
                    t0: t,
                    items: items.iter().map(|&(i, _)| i).zip(passes).collect(),
                });
                self.task = Task::Trajectory;
            }
            Ok(None) => {
                // Every waypoint is where the vehicle already is: reach mode
                // reaches them at once.
                self.reach_until = Some(last);
                self.begin_item(t);
            }
            Err(why) => {
                let text = format!(
                    "Trajectory refused for items {first_seq}-{last_seq}: {why}; flying them in reach mode"
                );
                self.emit(EventKind::Info, Severity::Warning, text);
                self.reach_until = Some(last);
                self.begin_item(t);
            }
        }
    }

    /// The LSPB trajectory (thesis eqs. 5.1-5.14, leg times from the speed
    /// limit, pseudo waypoints of Algorithm 3 so that it passes through
    /// every interior waypoint) from the reference point through `items`,
    /// and the time it passes each. Limits: the speed is the largest that
    /// keeps every leg within the horizontal (`MPC_XY_CRUISE` or the
    /// DO_CHANGE_SPEED in force), climb and descent limits; the acceleration
    /// bound is `carrot_accel` on every axis. A plan whose legs still break
    /// a limit is an error naming the leg, never clamped. `Ok(None)`: nothing
    /// to fly (every waypoint at the start).
    #[allow(clippy::type_complexity)]
    fn plan_run(
        &self,
        items: &[(usize, Vec3)],
    ) -> Result<Option<(TrajectoryReference, Vec<f64>)>, String> {
        let start = self.carrot.pos;
        let lim = self.limits(self.p.mpc_z_vel_max_dn);
        let mut points = vec![start];
        points.extend(items.iter().map(|&(_, p)| p));
        let mut v_max = f64::INFINITY;
        for w in points.windows(2) {
            let d = w[1] - w[0];
            if d.norm() > 1e-9 {
                v_max = v_max.min(Carrot::speed_limit(&d, &lim));
            }
        }
        if !v_max.is_finite() {
            return Ok(None);
        }
        let a = self.p.carrot_accel;
        let limits = lspb::Limits::new(v_max, Vec3::new(a, a, a)).map_err(|e| e.to_string())?;
        let distinct = points
            .windows(2)
            .filter(|w| (w[1] - w[0]).norm() > 1e-9 * (1.0 + w[0].norm()))
            .count();
        let pseudo = distinct >= 2;
        let traj = LspbTrajectory::plan(&points, &limits, &MissionTiming::Speed, pseudo)
            .map_err(|e| e.to_string())?;
        for (j, v) in traj.leg_velocities().iter().enumerate() {
            let slack = 1.0 + 1e-6;
            if v.xy().norm() > lim.horizontal * slack
                || v.z > lim.up * slack
                || -v.z > lim.down * slack
            {
                return Err(format!(
                    "leg {j} needs ({:.2}, {:.2}, {:.2}) m/s, beyond the speed limits ({} m/s horizontal, {} up, {} down)",
                    v.x, v.y, v.z, lim.horizontal, lim.up, lim.down
                ));
            }
        }
        let mission = Mission {
            name: "trajectory segment".into(),
            description: String::new(),
            start,
            waypoints: items.iter().map(|&(_, p)| Waypoint::at(p, 0.0)).collect(),
        };
        let reference = TrajectoryReference::from_trajectory(traj, &mission);
        let passes = reference.arrivals().to_vec();
        Ok(Some((reference, passes)))
    }

    /// Trajectory task: the reference is the trajectory point at this
    /// instant (position, velocity, feed-forward acceleration); the moving
    /// reference point follows it, so that a mode change brakes from the
    /// trajectory's velocity. At the end: hold the last point. A vehicle
    /// too far from the trajectory point abandons it for reach mode.
    fn follow_trajectory(&mut self, pos: &Vec3) {
        let Some(run) = self.run.as_mut() else {
            self.task = Task::Fly {
                target: self.stop_point(),
            };
            return;
        };
        let tau = self.t - run.t0;
        let r = run.reference.at(tau, &PhysState::zeros());
        let duration = run.reference.trajectory().duration();
        let end = run.end();
        let last = run.items.last().map_or(self.cur, |&(i, _)| i);
        let error = (r.position - pos).norm();
        let max_error = TRAJECTORY_MAX_ERROR_LEADS * self.p.carrot_lead;
        if error > max_error {
            let text = format!(
                "Trajectory abandoned: vehicle {error:.2} m from it (limit {max_error:.2} m); reach mode up to the segment's end"
            );
            self.emit(EventKind::Info, Severity::Warning, text);
            self.reach_until = Some(last);
            self.run = None;
            self.ff_accel = Vec3::zeros();
            self.carrot = Carrot::at(*pos);
            self.task = Task::Fly {
                target: self.stop_point(),
            };
            self.begun = None;
            return;
        }
        if tau >= duration {
            self.carrot = Carrot::at(end);
            self.ff_accel = Vec3::zeros();
            self.task = Task::Fly { target: end };
            return;
        }
        self.carrot = Carrot {
            pos: r.position,
            vel: r.velocity,
        };
        self.ff_accel = r.acceleration;
        self.leg_start = r.leg_start;
    }
}
