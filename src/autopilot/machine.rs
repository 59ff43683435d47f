//! The autopilot's core: its state (grouped by the file that owns each
//! part), the per-instant [`Autopilot::update`] and the mode switch
//! [`Autopilot::set_mode`]. See the module documentation in `mod.rs` for the
//! behaviour it implements.
//!
//! Where each part lives, along the data flow of one control instant:
//! - `commands.rs`: a ground [`Command`] -> [`Accepted`] or a [`Refusal`];
//! - `failsafe.rs`: data link, geofence, offboard loss (and the crash
//!   response) before anything moves;
//! - `detect.rs`: rest, touchdown and impact detection, disarm timers;
//! - `mission.rs`: mission progress (begin / reach / advance / finish);
//! - `trajectory_mode.rs`: timed legs and LSPB trajectory segments;
//! - `motion.rs`: the tasks that drive the moving reference point.

use super::carrot::Carrot;
use super::detect::Detectors;
use super::error::AutopilotError;
use super::failsafe::FailsafeState;
use super::mission::MissionProgress;
use super::motion::{Motion, Task};
use super::params::{AutopilotParams, MissionExecution};
use super::trajectory_mode::TrajectoryMode;
use super::types::*;
use super::yaw::YawDemand;
use crate::guidance::lspb::LspbTrajectory;
use crate::guidance::Reference;
use crate::model::{idx, position, PhysState, Vec3};

/// The autopilot: modes, arming, mission execution and failsafes, in sim time.
///
/// Driven by two calls: [`Autopilot::handle`] for each command from the
/// ground, and [`Autopilot::update`] once per control instant, which returns
/// the reference the controller tracks until the next instant.
#[derive(Debug, Clone)]
pub struct Autopilot {
    pub(super) p: AutopilotParams,
    pub(super) mode: FlightMode,
    pub(super) armed: bool,
    pub(super) landed: LandedState,
    pub(super) home: Vec3,
    /// Control-rate reference, Hz, and the fixed-rate flag.
    pub(super) rate_ref: (f64, bool),
    /// Sim time of the latest call, s (never decreases).
    pub(super) t: f64,
    /// Events since the last `update`.
    pub(super) events: Vec<Event>,
    pub(super) mission: MissionProgress,
    pub(super) traj: TrajectoryMode,
    pub(super) motion: Motion,
    pub(super) detect: Detectors,
    pub(super) failsafe: FailsafeState,
    /// Sim time of a flight termination, s ([`super::termination`]): the
    /// motors stay off until the autopilot is rebuilt (a reboot).
    pub(super) terminated_at: Option<f64>,
}

/// Whether every component of `v` is finite.
pub(super) fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

impl Autopilot {
    /// Boot: disarmed, on the ground, in HOLD, home at `home` (local ENU; the
    /// boot home is normally the origin). Fails on invalid parameters.
    pub fn new(params: AutopilotParams, home: Vec3) -> Result<Self, AutopilotError> {
        params.validate()?;
        if !finite3(&home) {
            return Err(AutopilotError::Home(home));
        }
        Ok(Autopilot {
            rate_ref: (params.cps_rate_ref, params.cps_fixed_rate),
            mission: MissionProgress::new(params.cps_mis_mode),
            p: params,
            mode: FlightMode::Hold,
            armed: false,
            landed: LandedState::OnGround,
            home,
            traj: TrajectoryMode::default(),
            motion: Motion::at(home),
            detect: Detectors::default(),
            failsafe: FailsafeState::default(),
            terminated_at: None,
            t: 0.0,
            events: Vec::new(),
        })
    }

    /// The LSPB trajectory flown in trajectory mode (`CPS_MIS_MODE` 2) and
    /// the sim time it started, s; `None` outside a planned segment.
    pub fn active_trajectory(&self) -> Option<(f64, &LspbTrajectory)> {
        self.traj
            .run
            .as_ref()
            .map(|r| (r.t0, r.reference.trajectory()))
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
        &self.mission.items
    }
    /// Control-rate reference, Hz, and fixed-rate flag.
    pub fn rate_reference(&self) -> (f64, bool) {
        self.rate_ref
    }
    /// Sim time of the last ground-station heartbeat on `link`, if any.
    pub fn last_heartbeat(&self, link: u8) -> Option<f64> {
        self.failsafe
            .links
            .iter()
            .find(|l| l.0 == link)
            .map(|l| l.1)
    }
    /// Whether the data-link-loss failsafe is in force.
    pub fn data_link_lost(&self) -> bool {
        self.failsafe.dl_lost
    }

    /// How the waypoints of the running (or last started) mission are flown.
    pub fn mission_execution(&self) -> MissionExecution {
        self.mission.exec
    }

    /// Replace the parameters (a PARAM_SET); refused, leaving the old ones,
    /// if invalid. The rate reference in force is kept unless it now lies
    /// outside the limits, in which case it is clamped into them. A new
    /// `CPS_MIS_MODE` applies at the next mission start; while a mission
    /// flies, a notice says so.
    pub fn set_params(&mut self, params: AutopilotParams) -> Result<(), AutopilotError> {
        params.validate()?;
        if params.cps_mis_mode != self.p.cps_mis_mode
            && self.mode == FlightMode::Mission
            && !self.mission.finished
        {
            let text = format!(
                "CPS_MIS_MODE {} ({}) applies at the next mission start; this mission continues in {} mode",
                params.cps_mis_mode.param(),
                params.cps_mis_mode.name(),
                self.mission.exec.name()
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

    /// Queue an event (a STATUSTEXT on the wire) stamped with the current time.
    pub(super) fn emit(&mut self, kind: EventKind, severity: Severity, text: String) {
        self.events.push(Event {
            t: self.t,
            kind,
            severity,
            text,
        });
    }

    /// Whether the vehicle is off the ground (taking off, flying, landing).
    pub(super) fn in_air(&self) -> bool {
        self.landed != LandedState::OnGround
    }

    /// Switch to mode `to` and choose the task it starts with. Leaving
    /// MISSION drops the item in progress; an interrupted take-off or landing
    /// counts as in the air; disarmed or on the ground nothing moves (except
    /// an armed TAKEOFF, whose climb the caller sets).
    pub(super) fn set_mode(&mut self, to: FlightMode) {
        let from = self.mode;
        // A reposition's speed and heading last until the next mode change.
        self.motion.leg_speed = None;
        self.motion.hold_yaw = None;
        if from == FlightMode::Mission && to != FlightMode::Mission {
            self.mission.begun = None;
            self.mission.takeoff = false;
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
                self.motion.task = Task::Idle;
            }
            return;
        }
        self.motion.task = match to {
            FlightMode::Hold => Task::Fly {
                target: self.stop_point(),
            },
            FlightMode::Mission => self.motion.task, // the mission step begins its item
            FlightMode::Takeoff => self.motion.task, // set by the caller
            FlightMode::Land => {
                self.set_landed(LandedState::Landing);
                Task::Land {
                    xy: None,
                    descending: true,
                }
            }
            FlightMode::Rtl => Task::RtlClimb {
                z: self
                    .motion
                    .carrot
                    .pos
                    .z
                    .max(self.home.z + self.p.rtl_return_alt),
            },
            FlightMode::Offboard => Task::Offboard,
            FlightMode::Orbit => Task::Orbit,
            FlightMode::Position | FlightMode::Altitude => Task::Manual,
        };
        self.motion.leg_start = self.motion.carrot.pos;
    }

    /// What the mode in force asks of the heading ([`super::yaw`]).
    fn yaw_demand(&self) -> YawDemand {
        match (self.mode, self.motion.task) {
            (FlightMode::Offboard, Task::Offboard) => self.offboard_yaw(),
            (FlightMode::Orbit, Task::Orbit) => self.orbit_yaw(),
            (FlightMode::Position | FlightMode::Altitude, Task::Manual) => self.manual_yaw(),
            (FlightMode::Hold, _) => self
                .motion
                .hold_yaw
                .map_or(YawDemand::Hold, YawDemand::Angle),
            _ => YawDemand::Hold,
        }
    }

    /// Set the landed state, announcing a change.
    pub(super) fn set_landed(&mut self, s: LandedState) {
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

    /// Motors off, saying why; the mode falls back to HOLD (so that a re-arm
    /// starts clean), except OFFBOARD.
    pub(super) fn disarm(&mut self, why: &str, severity: Severity) {
        if !self.armed {
            return;
        }
        self.armed = false;
        self.motion.task = Task::Idle;
        self.detect.touchdown_since = None;
        self.emit(EventKind::Disarmed, severity, format!("Disarmed: {why}"));
        if self.mode != FlightMode::Hold && self.mode != FlightMode::Offboard {
            self.set_mode(FlightMode::Hold);
        }
    }

    /// Advance the state machine to sim time `t` (non-decreasing) with the
    /// vehicle in state `x`, and say what to fly until the next control
    /// instant. Call once per control instant.
    pub fn update(&mut self, t: f64, x: &PhysState) -> AutopilotOutput {
        let t = if t.is_finite() { t.max(self.t) } else { self.t };
        self.t = t;
        let pos = position(x);
        let vel = Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]);
        let dt = self.detect.last.map_or(0.0, |(t0, _)| t - t0);
        let state_ok = x.iter().all(|v| v.is_finite());

        if state_ok {
            // The vehicle was displaced far from its reference (a state reset,
            // a disturbance): restart the reference where the vehicle is
            // rather than hand the LQR a large step.
            let gap = (self.motion.carrot.pos - pos).norm();
            if !(gap.is_finite() && gap <= 2.0 * self.p.carrot_lead) {
                self.motion.carrot = Carrot::at(pos);
            }
            self.failsafes(t, dt, x, &pos, &vel);
            self.detect_rest(t, &vel);
            self.step_tasks(t, dt, &pos);
            self.detect_touchdown(t, &pos, &vel);
            self.disarm_timers(t);
        }
        self.termination_disarm(t);
        self.detect.last = Some((t, vel.z));

        let motors = if self.armed && self.in_air() && !self.terminated() {
            MotorCommand::Flying
        } else {
            MotorCommand::Off
        };
        if state_ok {
            let demand = self.yaw_demand();
            self.step_yaw(dt, x, motors == MotorCommand::Flying, demand);
        }
        let mut reference = if motors == MotorCommand::Off && state_ok {
            Reference::hold(pos)
        } else {
            self.motion_reference(motors == MotorCommand::Flying)
        };
        reference.waypoint = self.mission.cur;
        reference.rate_ref = Some(self.rate_ref.0);
        AutopilotOutput {
            reference,
            motors,
            rate_ref: self.rate_ref,
            yaw: self.motion.yaw,
            events: std::mem::take(&mut self.events),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(z: f64) -> PhysState {
        let mut x = PhysState::zeros();
        x[idx::Z] = z;
        x
    }

    #[test]
    fn new_refuses_a_non_finite_home_and_bad_params_with_the_reason() {
        let e =
            Autopilot::new(AutopilotParams::default(), Vec3::new(0.0, f64::NAN, 0.0)).unwrap_err();
        assert!(matches!(e, AutopilotError::Home(_)), "{e}");
        let bad = AutopilotParams {
            nav_acc_rad: -1.0,
            ..Default::default()
        };
        let e = Autopilot::new(bad, Vec3::zeros()).unwrap_err();
        assert!(e.to_string().contains("NAV_ACC_RAD"), "{e}");
    }

    #[test]
    fn set_mode_announces_a_change_once_and_idles_on_the_ground() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.set_mode(FlightMode::Land);
        a.set_mode(FlightMode::Land);
        let changes = a
            .events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::ModeChanged { .. }))
            .count();
        assert_eq!(changes, 1);
        assert_eq!(a.motion.task, Task::Idle);
        // Disarmed: LAND does not start a landing.
        assert_eq!(a.landed, LandedState::OnGround);
    }

    #[test]
    fn update_with_motors_off_holds_where_the_vehicle_is() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        let mut x = at(0.3);
        x[idx::X] = 1.5;
        let out = a.update(0.0, &x);
        assert_eq!(out.motors, MotorCommand::Off);
        assert_eq!(out.reference.position, Vec3::new(1.5, 0.0, 0.3));
        assert_eq!(out.reference.rate_ref, Some(a.p.cps_rate_ref));
        // Time never runs backwards.
        a.update(5.0, &x);
        a.update(1.0, &x);
        assert_eq!(a.t, 5.0);
    }

    #[test]
    fn disarm_in_mission_falls_back_to_hold_but_not_in_offboard() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.armed = true;
        a.mode = FlightMode::Rtl;
        a.disarm("test", Severity::Info);
        assert_eq!(a.mode, FlightMode::Hold);
        a.armed = true;
        a.mode = FlightMode::Offboard;
        a.disarm("test", Severity::Info);
        assert_eq!(a.mode, FlightMode::Offboard);
        assert!(!a.armed);
    }
}
