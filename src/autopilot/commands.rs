//! Commands from the ground: each [`Command`] is taken ([`Accepted`]) or
//! refused with the MAV_RESULT PX4 would give and the reason ([`Refusal`],
//! also queued as an event for STATUSTEXT).

use super::carrot::Carrot;
use super::machine::{finite3, Autopilot};
use super::motion::Task;
use super::types::*;
use crate::model::{idx, position, PhysState, Vec3};

/// Fastest a vehicle may move and still be armed, m/s.
const ARM_MAX_SPEED: f64 = 0.5;

impl Autopilot {
    /// Refuse a command: queue the reason as a warning and return it.
    pub(super) fn refused(
        &mut self,
        kind: RefusalKind,
        reason: impl Into<String>,
    ) -> Result<Accepted, Refusal> {
        let reason = reason.into();
        self.emit(EventKind::Refused, Severity::Warning, reason.clone());
        Err(Refusal { kind, reason })
    }

    /// Whether `hz` is a rate reference within `[CPS_RATE_MIN, CPS_RATE_MAX]`.
    pub(super) fn check_rate(&self, hz: f64) -> Result<(), String> {
        if !(hz.is_finite() && (self.p.cps_rate_min..=self.p.cps_rate_max).contains(&hz)) {
            return Err(format!(
                "rate reference {hz} Hz outside [{}, {}] Hz",
                self.p.cps_rate_min, self.p.cps_rate_max
            ));
        }
        Ok(())
    }

    /// Put a (checked) control-rate reference in force, announcing it.
    pub(super) fn set_rate(&mut self, hz: f64, fixed_rate: bool) {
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

    /// Take one command from the ground at sim time `t` with the vehicle in
    /// state `x`. A refusal says why (and is also queued as an event for
    /// STATUSTEXT). Commands already in effect are accepted again with
    /// `changed: false` (MAVSDK retransmits; each copy needs its ACK).
    pub fn handle(&mut self, t: f64, x: &PhysState, cmd: Command) -> Result<Accepted, Refusal> {
        let t = if t.is_finite() { t.max(self.t) } else { self.t };
        self.t = t;
        let finite_pos = finite3(&position(x));
        if self.landed == LandedState::OnGround && !self.armed && finite_pos {
            self.motion.carrot = Carrot::at(position(x));
        }
        let same = Ok(Accepted { changed: false });
        if let Some(r) = self.refused_after_termination(&cmd) {
            return Err(r);
        }
        match cmd {
            Command::Arm => self.arm(t, x),
            Command::Disarm { force } => {
                if !self.armed {
                    return same;
                }
                if self.in_air() && !force {
                    return self.refused(
                        RefusalKind::TemporarilyRejected,
                        "Disarming denied: vehicle in air",
                    );
                }
                let why = if force { "forced" } else { "by command" };
                self.disarm(why, Severity::Notice);
                Ok(Accepted { changed: true })
            }
            Command::Takeoff { altitude } => self.takeoff(altitude),
            Command::Land | Command::SetMode(FlightMode::Land) => self.switch_to(FlightMode::Land),
            Command::ReturnToLaunch | Command::SetMode(FlightMode::Rtl) => {
                self.switch_to(FlightMode::Rtl)
            }
            Command::SetMode(FlightMode::Hold) => self.switch_to(FlightMode::Hold),
            Command::SetMode(FlightMode::Takeoff) => {
                self.handle(t, x, Command::Takeoff { altitude: None })
            }
            Command::SetMode(FlightMode::Mission) => self.start_mission(None),
            Command::MissionStart { first_item } => self.start_mission(first_item),
            Command::SetMode(FlightMode::Offboard) => self.enter_offboard(t),
            Command::SetMode(m @ (FlightMode::Position | FlightMode::Altitude)) => {
                self.enter_manual(t, m)
            }
            Command::ManualControl(input) => self.take_manual(t, input),
            Command::SetCurrentItem(seq) => self.set_current_item(seq),
            Command::SetHome(h) => {
                if !finite3(&h) {
                    return self
                        .refused(RefusalKind::Denied, "Set home denied: position not finite");
                }
                self.home = h;
                self.emit(
                    EventKind::Info,
                    Severity::Info,
                    format!("Home set to ({:.2}, {:.2}, {:.2}) m", h.x, h.y, h.z),
                );
                Ok(Accepted { changed: true })
            }
            Command::ChangeSpeed(v) => self.change_speed(v),
            Command::Reposition(r) => self.reposition(r),
            Command::FlightTermination => self.terminate(t),
            Command::SetRateReference { hz, fixed_rate } => {
                if let Err(e) = self.check_rate(hz) {
                    return self
                        .refused(RefusalKind::Denied, format!("Rate reference denied: {e}"));
                }
                if self.rate_ref == (hz, fixed_rate) {
                    return same;
                }
                self.set_rate(hz, fixed_rate);
                Ok(Accepted { changed: true })
            }
            Command::OffboardSetpoint { position, velocity } => self.take_setpoint(
                t,
                x,
                OffboardSetpoint {
                    position: Some(position),
                    velocity,
                    ..OffboardSetpoint::default()
                },
            ),
            Command::Offboard(sp) => self.take_setpoint(t, x, sp),
            Command::Orbit(o) => self.start_orbit(o),
            // A switch to ORBIT circles the current position (PX4 starts
            // its orbit there too).
            Command::SetMode(FlightMode::Orbit) => {
                if self.mode == FlightMode::Orbit {
                    return same;
                }
                self.start_orbit(OrbitCommand {
                    center: self.motion.carrot.pos,
                    radius: None,
                    speed: None,
                    yaw: None,
                })
            }
            Command::GroundStationHeartbeat(link) => {
                self.heartbeat(t, link);
                same
            }
        }
    }

    /// Arm: only on the ground, at rest, with a finite state.
    fn arm(&mut self, t: f64, x: &PhysState) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        if self.armed {
            return Ok(Accepted { changed: false });
        }
        if self.in_air() {
            return self.refused(TemporarilyRejected, "Arming denied: vehicle not landed");
        }
        if !x.iter().all(|v| v.is_finite()) {
            return self.refused(
                TemporarilyRejected,
                "Arming denied: vehicle state not finite",
            );
        }
        let v = Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]).norm();
        if !v.is_finite() || v > ARM_MAX_SPEED {
            return self.refused(
                TemporarilyRejected,
                format!("Arming denied: vehicle moving at {v:.2} m/s"),
            );
        }
        self.armed = true;
        self.detect.armed_at = t;
        self.detect.flew = false;
        self.detect.on_ground_since = t;
        self.motion.carrot = Carrot::at(position(x));
        self.emit(EventKind::Armed, Severity::Info, "Armed".into());
        if self.mode == FlightMode::Takeoff {
            // Armed in TAKEOFF (selected while disarmed): climb now.
            let alt = self
                .motion
                .pending_takeoff
                .take()
                .unwrap_or(self.p.mis_takeoff_alt);
            let target = self.takeoff_target(alt);
            self.start_climb(target);
        }
        Ok(Accepted { changed: true })
    }

    /// Take off to `altitude` m above home (`MIS_TAKEOFF_ALT` if None or NaN).
    /// In the air, as PX4's `Takeoff::set_takeoff_position` for a
    /// multicopter: the default is `MIS_TAKEOFF_ALT` above the current
    /// altitude, and a target below it holds the current altitude ("Already
    /// higher than takeoff altitude"): a take-off never descends.
    fn takeoff(&mut self, altitude: Option<f64>) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        let explicit = altitude.filter(|a| !a.is_nan());
        let alt = explicit.unwrap_or(self.p.mis_takeoff_alt);
        if !(alt.is_finite() && alt > 0.0) {
            return self.refused(
                Denied,
                format!("Takeoff denied: altitude {alt} m must be positive"),
            );
        }
        if !self.armed {
            // PX4 takes TAKEOFF disarmed and climbs once armed; QGC sends
            // NAV_TAKEOFF first and arms only after its ACCEPTED.
            if self.mode == FlightMode::Takeoff && self.motion.pending_takeoff == Some(alt) {
                return Ok(Accepted { changed: false });
            }
            self.set_mode(FlightMode::Takeoff);
            self.motion.pending_takeoff = Some(alt);
            self.emit(
                EventKind::Info,
                Severity::Info,
                format!("Takeoff to {alt} m: climbing when armed"),
            );
            return Ok(Accepted { changed: true });
        }
        if self.mode == FlightMode::Takeoff {
            return Ok(Accepted { changed: false });
        }
        let mut target = self.takeoff_target(alt);
        if self.in_air() {
            let here = self.motion.carrot.pos.z;
            if explicit.is_none() {
                target.z = here + alt;
            }
            if target.z < here {
                target.z = here;
                self.emit(
                    EventKind::Info,
                    Severity::Warning,
                    "Already higher than takeoff altitude".into(),
                );
            }
        }
        self.set_mode(FlightMode::Takeoff);
        self.start_climb(target);
        Ok(Accepted { changed: true })
    }

    /// A plain mode switch (HOLD, LAND, RTL); the current mode again is a duplicate.
    fn switch_to(&mut self, to: FlightMode) -> Result<Accepted, Refusal> {
        if self.mode == to {
            return Ok(Accepted { changed: false });
        }
        self.set_mode(to);
        Ok(Accepted { changed: true })
    }

    /// OFFBOARD needs a setpoint younger than `COM_OF_LOSS_T`.
    fn enter_offboard(&mut self, t: f64) -> Result<Accepted, Refusal> {
        if self.mode == FlightMode::Offboard {
            return Ok(Accepted { changed: false });
        }
        if !self.offboard_fresh(t) {
            return self.refused(
                RefusalKind::TemporarilyRejected,
                format!(
                    "Offboard denied: no setpoint in the last {} s",
                    self.p.com_of_loss_t
                ),
            );
        }
        self.motion.offboard_accel = Vec3::zeros();
        self.set_mode(FlightMode::Offboard);
        if self.armed {
            self.motion.task = Task::Offboard;
        }
        Ok(Accepted { changed: true })
    }

    fn set_current_item(&mut self, seq: u16) -> Result<Accepted, Refusal> {
        let Some(i) = self.mission.index_of(seq) else {
            let n = self.mission.items.len();
            return self.refused(
                RefusalKind::Denied,
                format!("Set current denied: no mission item {seq} ({n} items)"),
            );
        };
        self.mission.cur = i;
        self.mission.begun = None;
        self.mission.finished = false;
        self.mission.in_radius_since = None;
        self.end_run();
        self.emit(
            EventKind::CurrentItemChanged(seq),
            Severity::Info,
            format!("Mission: current item {seq}"),
        );
        Ok(Accepted { changed: true })
    }

    fn change_speed(&mut self, v: f64) -> Result<Accepted, Refusal> {
        if !(v.is_finite() && v > 0.0 && v <= self.p.mpc_xy_vel_max) {
            return self.refused(
                RefusalKind::Denied,
                format!(
                    "Change speed denied: {v} m/s outside (0, {}] m/s",
                    self.p.mpc_xy_vel_max
                ),
            );
        }
        self.motion.speed = Some(v);
        let when = if self.traj.run.is_some() {
            " (from the next trajectory segment)"
        } else {
            ""
        };
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Speed set to {v} m/s{when}"),
        );
        Ok(Accepted { changed: true })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;

    fn ap() -> Autopilot {
        Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap()
    }

    #[test]
    fn arming_a_moving_vehicle_is_temporarily_rejected_and_a_duplicate_is_unchanged() {
        let mut a = ap();
        let mut x = PhysState::zeros();
        x[idx::VX] = 0.6;
        let e = a.handle(0.0, &x, Command::Arm).unwrap_err();
        assert_eq!(e.kind, RefusalKind::TemporarilyRejected);
        assert!(e.reason.contains("moving at 0.60 m/s"), "{}", e.reason);
        assert!(matches!(a.events.last().unwrap().kind, EventKind::Refused));
        x[idx::VX] = 0.0;
        assert_eq!(
            a.handle(0.0, &x, Command::Arm),
            Ok(Accepted { changed: true })
        );
        assert_eq!(
            a.handle(0.1, &x, Command::Arm),
            Ok(Accepted { changed: false })
        );
    }

    #[test]
    fn a_takeoff_in_the_air_climbs_from_where_it_is_and_never_descends() {
        // PX4 Takeoff::set_takeoff_position (multicopter): NaN altitude is
        // MIS_TAKEOFF_ALT above the current altitude; an altitude below the
        // current one holds it.
        use crate::autopilot::motion::tests::flying_at;
        let x = PhysState::zeros();
        let mut a = flying_at(Vec3::new(3.0, 4.0, 20.0));
        let default_alt = a.p.mis_takeoff_alt;
        a.handle(0.0, &x, Command::Takeoff { altitude: None })
            .unwrap();
        assert_eq!(a.mode, FlightMode::Takeoff);
        assert_eq!(
            a.motion.task,
            Task::Climb {
                target: Vec3::new(3.0, 4.0, 20.0 + default_alt)
            }
        );
        let mut a = flying_at(Vec3::new(3.0, 4.0, 20.0));
        a.handle(
            0.0,
            &x,
            Command::Takeoff {
                altitude: Some(5.0),
            },
        )
        .unwrap();
        assert_eq!(
            a.motion.task,
            Task::Climb {
                target: Vec3::new(3.0, 4.0, 20.0)
            }
        );
        assert!(a
            .events
            .iter()
            .any(|e| e.text.contains("Already higher than takeoff altitude")));
        // Above the current altitude: that altitude above home.
        let mut a = flying_at(Vec3::new(3.0, 4.0, 20.0));
        a.handle(
            0.0,
            &x,
            Command::Takeoff {
                altitude: Some(30.0),
            },
        )
        .unwrap();
        assert_eq!(
            a.motion.task,
            Task::Climb {
                target: Vec3::new(3.0, 4.0, 30.0)
            }
        );
    }

    #[test]
    fn change_speed_is_bounded_by_mpc_xy_vel_max() {
        let mut a = ap();
        let x = PhysState::zeros();
        let max = a.p.mpc_xy_vel_max;
        assert!(a.handle(0.0, &x, Command::ChangeSpeed(max)).is_ok());
        assert_eq!(a.motion.speed, Some(max));
        for v in [0.0, -1.0, max + 0.1, f64::NAN] {
            let e = a.handle(0.0, &x, Command::ChangeSpeed(v)).unwrap_err();
            assert_eq!(e.kind, RefusalKind::Denied, "{v}");
        }
        assert_eq!(a.motion.speed, Some(max));
    }

    #[test]
    fn a_rate_reference_outside_the_limits_is_denied_with_them() {
        let mut a = ap();
        let hz = a.p.cps_rate_max * 2.0;
        let cmd = Command::SetRateReference {
            hz,
            fixed_rate: false,
        };
        let e = a.handle(0.0, &PhysState::zeros(), cmd).unwrap_err();
        assert!(
            e.reason
                .starts_with("Rate reference denied: rate reference"),
            "{}",
            e.reason
        );
        assert_ne!(a.rate_ref.0, hz);
    }

    #[test]
    fn offboard_needs_a_fresh_setpoint() {
        let mut a = ap();
        let x = PhysState::zeros();
        let e = a
            .handle(0.0, &x, Command::SetMode(FlightMode::Offboard))
            .unwrap_err();
        assert_eq!(e.kind, RefusalKind::TemporarilyRejected);
        let sp = Command::OffboardSetpoint {
            position: Vec3::new(0.0, 0.0, 1.0),
            velocity: None,
        };
        a.handle(0.0, &x, sp).unwrap();
        let late = a.p.com_of_loss_t + 0.5;
        assert!(a
            .handle(late, &x, Command::SetMode(FlightMode::Offboard))
            .is_err());
        a.handle(late, &x, sp).unwrap();
        assert!(a
            .handle(late, &x, Command::SetMode(FlightMode::Offboard))
            .is_ok());
        assert_eq!(a.mode, FlightMode::Offboard);
    }
}
