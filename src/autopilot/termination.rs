//! Flight termination (MAV_CMD_DO_FLIGHTTERMINATION), as PX4 v1.15/1.16's
//! `Commander.cpp` does it:
//! - `handle_command`, `VEHICLE_CMD_DO_FLIGHTTERMINATION`: param1 > 0.5
//!   while armed switches to NAVIGATION_STATE_TERMINATION (ACCEPTED);
//!   disarmed it is DENIED, and so is param1 <= 0.5 (a termination is never
//!   undone by command).
//! - `run`: in TERMINATION `actuator_armed.lockdown` and `force_failsafe`
//!   are set, so a multicopter's motors stop and it falls.
//! - `handleAutoDisarm`: a lockdown disarms after `COM_KILL_DISARM`.
//! - The mode is kept through the disarm and no mode change is taken
//!   (PX4 pull request 23432, in v1.15), and arming checks fail in it: the
//!   vehicle stays down until the autopilot reboots.

use super::machine::Autopilot;
use super::motion::Task;
use super::types::*;

/// PX4's `COM_KILL_DISARM` default, s: a locked-down vehicle (kill switch or
/// termination) is disarmed this long after (`Commander::handleAutoDisarm`).
pub(super) const KILL_DISARM_S: f64 = 5.0;

impl Autopilot {
    /// Whether the flight was terminated (motors off until a reboot).
    pub fn terminated(&self) -> bool {
        self.terminated_at.is_some()
    }

    /// MAV_CMD_DO_FLIGHTTERMINATION (param1 > 0.5, checked by the MAVLink
    /// layer) at sim time `t`: DENIED while disarmed, otherwise the motors
    /// stop at once; a repeat is a duplicate.
    pub(super) fn terminate(&mut self, t: f64) -> Result<Accepted, Refusal> {
        if self.terminated() {
            return Ok(Accepted { changed: false });
        }
        if !self.armed {
            return self.refused(
                RefusalKind::Denied,
                "Flight termination denied: vehicle not armed",
            );
        }
        self.terminated_at = Some(t);
        if self.mode == FlightMode::Mission {
            self.mission.begun = None;
            self.end_run();
        }
        self.motion.task = Task::Idle;
        self.emit(
            EventKind::Failsafe(Failsafe::Termination),
            Severity::Emergency,
            "Flight termination: motors off".into(),
        );
        Ok(Accepted { changed: true })
    }

    /// Why `cmd` is refused after a termination, if it is: arming and every
    /// mode change (PX4 refuses them in NAVIGATION_STATE_TERMINATION,
    /// TEMPORARILY_REJECTED as for any refused mode switch). Disarming,
    /// setting home, speeds, rates and setpoints are still taken.
    pub(super) fn refused_after_termination(&mut self, cmd: &Command) -> Option<Refusal> {
        if !self.terminated() {
            return None;
        }
        let what = match cmd {
            Command::Arm => "Arming",
            Command::Takeoff { .. } => "Takeoff",
            Command::Land
            | Command::ReturnToLaunch
            | Command::SetMode(_)
            | Command::MissionStart { .. }
            | Command::Orbit(_) => "Mode change",
            Command::Reposition(_) => "Reposition",
            _ => return None,
        };
        let reason = format!("{what} denied: flight terminated, reboot to fly again");
        self.emit(EventKind::Refused, Severity::Warning, reason.clone());
        Some(Refusal {
            kind: RefusalKind::TemporarilyRejected,
            reason,
        })
    }

    /// The lockdown's automatic disarm, `KILL_DISARM_S` after the termination.
    pub(super) fn termination_disarm(&mut self, t: f64) {
        if let Some(at) = self.terminated_at {
            if self.armed && t - at >= KILL_DISARM_S {
                self.disarm("flight termination (lockdown)", Severity::Critical);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::motion::tests::flying_at;
    use crate::autopilot::AutopilotParams;
    use crate::model::{idx, PhysState, Vec3};

    fn at(z: f64) -> PhysState {
        let mut x = PhysState::zeros();
        x[idx::Z] = z;
        x
    }

    #[test]
    fn termination_cuts_the_motors_and_disarms_after_com_kill_disarm() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        let x = at(5.0);
        assert_eq!(a.update(0.0, &x).motors, MotorCommand::Flying);
        assert_eq!(
            a.handle(1.0, &x, Command::FlightTermination),
            Ok(Accepted { changed: true })
        );
        // A retransmission is a duplicate.
        assert_eq!(
            a.handle(1.1, &x, Command::FlightTermination),
            Ok(Accepted { changed: false })
        );
        let out = a.update(1.2, &x);
        assert_eq!(out.motors, MotorCommand::Off);
        assert!(out
            .events
            .iter()
            .any(|e| e.kind == EventKind::Failsafe(Failsafe::Termination)));
        // Still armed just before COM_KILL_DISARM, disarmed at it.
        a.update(1.0 + KILL_DISARM_S - 0.01, &x);
        assert!(a.armed());
        a.update(1.0 + KILL_DISARM_S, &x);
        assert!(!a.armed());
    }

    #[test]
    fn termination_is_denied_disarmed_and_blocks_arming_and_mode_changes() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        let g = PhysState::zeros();
        let e = a.handle(0.0, &g, Command::FlightTermination).unwrap_err();
        assert_eq!(e.kind, RefusalKind::Denied);
        assert!(!a.terminated());
        a.handle(0.0, &g, Command::Arm).unwrap();
        a.handle(0.1, &g, Command::FlightTermination).unwrap();
        a.handle(0.2, &g, Command::Disarm { force: false }).unwrap();
        for cmd in [
            Command::Arm,
            Command::Takeoff { altitude: None },
            Command::SetMode(FlightMode::Rtl),
            Command::MissionStart { first_item: None },
            Command::Reposition(Reposition::to(Vec3::new(1.0, 0.0, 2.0))),
        ] {
            let e = a.handle(0.3, &g, cmd).unwrap_err();
            assert_eq!(e.kind, RefusalKind::TemporarilyRejected, "{cmd:?}");
            assert!(e.reason.contains("flight terminated"), "{}", e.reason);
        }
        assert!(!a.armed());
        // Other commands still work.
        assert!(a.handle(0.3, &g, Command::ChangeSpeed(2.0)).is_ok());
        // A new autopilot (a reboot) flies again.
        let mut b = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        assert!(b.handle(0.0, &g, Command::Arm).is_ok());
    }

    #[test]
    fn a_terminated_mission_stops_driving_the_reference() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 3.0));
        a.mode = FlightMode::Mission;
        a.motion.task = Task::Fly {
            target: Vec3::new(10.0, 0.0, 3.0),
        };
        let x = at(3.0);
        a.handle(0.0, &x, Command::FlightTermination).unwrap();
        let mut low = x;
        low[idx::Z] = 1.0;
        let out = a.update(0.1, &low);
        assert_eq!(a.motion.task, Task::Idle);
        // Motors off: the reference is where the vehicle is.
        assert_eq!(out.reference.position, Vec3::new(0.0, 0.0, 1.0));
    }
}
