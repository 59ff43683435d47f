//! MAV_CMD_DO_REPOSITION ("Go to"), as PX4 splits it:
//! - `Commander.cpp` (`VEHICLE_CMD_DO_REPOSITION`): with
//!   MAV_DO_REPOSITION_FLAGS_CHANGE_MODE set it switches to AUTO_LOITER
//!   (HOLD); any other flag bit is UNSUPPORTED (the MAVLink layer answers
//!   that).
//! - `navigator_main.cpp`: the parameters become HOLD's setpoint only while
//!   armed and either the flag is set or the vehicle already holds; ground
//!   speed param1 (<= 0 or NaN: the default, `MPC_XY_CRUISE` on entering
//!   HOLD, the speed in force when already holding), yaw param4 (NaN:
//!   keep the heading).
//!
//! With the flag clear outside HOLD, PX4 v1.15/1.16 answer UNSUPPORTED yet
//! still apply the setpoint at the next switch to HOLD (PX4 issue 27556);
//! PX4 since pull request 27563 acknowledges by mode and drops it. This
//! follows the fixed behaviour: TEMPORARILY_REJECTED, nothing stored.
//! On the ground the command is TEMPORARILY_REJECTED (PX4 switches to HOLD
//! there and ignores the target).

use super::machine::{finite3, Autopilot};
use super::motion::Task;
use super::types::*;

impl Autopilot {
    /// Take a reposition (module docs).
    pub(super) fn reposition(&mut self, r: Reposition) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        let target = r.target;
        if !finite3(&target) {
            return self.refused(Denied, "Reposition denied: target not finite");
        }
        if let Some(why) = self.outside_fence(&target) {
            return self.refused(Denied, format!("Reposition denied: target {why}"));
        }
        if !r.change_mode && self.mode != FlightMode::Hold {
            return self.refused(
                TemporarilyRejected,
                format!(
                    "Reposition rejected: in {} and the CHANGE_MODE flag is clear",
                    self.mode.name()
                ),
            );
        }
        if !self.armed || !self.in_air() {
            return self.refused(
                TemporarilyRejected,
                "Reposition rejected: vehicle not flying",
            );
        }
        let entering = self.mode != FlightMode::Hold;
        if entering {
            self.set_mode(FlightMode::Hold);
        }
        let speed = r
            .speed
            .filter(|v| v.is_finite() && *v > 0.0)
            .map(|v| v.min(self.p.mpc_xy_vel_max));
        self.motion.leg_speed = match speed {
            Some(v) => Some(v),
            None if entering => Some(self.p.mpc_xy_cruise),
            None => self.motion.leg_speed,
        };
        self.motion.hold_yaw = r.yaw.filter(|y| y.is_finite());
        self.motion.leg_start = self.motion.carrot.pos;
        self.motion.task = Task::Fly { target };
        Ok(Accepted { changed: true })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::motion::tests::flying_at;
    use crate::model::{idx, PhysState, Vec3};

    fn at(p: Vec3) -> PhysState {
        let mut x = PhysState::zeros();
        x[idx::X] = p.x;
        x[idx::Y] = p.y;
        x[idx::Z] = p.z;
        x
    }

    #[test]
    fn the_change_mode_flag_switches_to_hold_and_flies_there() {
        let p = Vec3::new(0.0, 0.0, 3.0);
        let mut a = flying_at(p);
        a.mode = FlightMode::Mission;
        a.motion.speed = Some(3.0);
        let target = Vec3::new(6.0, 2.0, 4.0);
        a.handle(0.0, &at(p), Command::Reposition(Reposition::to(target)))
            .unwrap();
        assert_eq!(a.mode, FlightMode::Hold);
        assert_eq!(a.motion.task, Task::Fly { target });
        // Entering HOLD without a speed: PX4's default, MPC_XY_CRUISE, even
        // after a DO_CHANGE_SPEED.
        assert_eq!(a.limits(1.0).horizontal, a.p.mpc_xy_cruise);
    }

    #[test]
    fn without_the_flag_only_a_holding_vehicle_moves() {
        let p = Vec3::new(0.0, 0.0, 3.0);
        let target = Vec3::new(-4.0, 1.0, 3.0);
        let plain = Reposition {
            change_mode: false,
            ..Reposition::to(target)
        };
        let mut a = flying_at(p);
        a.mode = FlightMode::Rtl;
        a.motion.task = Task::RtlClimb { z: 5.0 };
        let e = a
            .handle(0.0, &at(p), Command::Reposition(plain))
            .unwrap_err();
        assert_eq!(e.kind, RefusalKind::TemporarilyRejected);
        assert!(e.reason.contains("CHANGE_MODE"), "{}", e.reason);
        assert_eq!(a.mode, FlightMode::Rtl);
        assert_eq!(a.motion.task, Task::RtlClimb { z: 5.0 });
        a.mode = FlightMode::Hold;
        a.handle(0.0, &at(p), Command::Reposition(plain)).unwrap();
        assert_eq!(a.motion.task, Task::Fly { target });
    }

    #[test]
    fn speed_is_bounded_and_kept_and_yaw_is_held_until_the_next_mode() {
        let p = Vec3::new(0.0, 0.0, 3.0);
        let mut a = flying_at(p);
        a.mode = FlightMode::Hold;
        let fast = Reposition {
            speed: Some(100.0),
            yaw: Some(1.0),
            ..Reposition::to(Vec3::new(10.0, 0.0, 3.0))
        };
        a.handle(0.0, &at(p), Command::Reposition(fast)).unwrap();
        assert_eq!(a.limits(1.0).horizontal, a.p.mpc_xy_vel_max);
        let slow = Reposition {
            speed: Some(1.5),
            ..fast
        };
        a.handle(0.0, &at(p), Command::Reposition(slow)).unwrap();
        assert_eq!(a.limits(1.0).horizontal, 1.5);
        // Already holding, no speed (-1 / NaN became None): the leg keeps 1.5.
        let keep = Reposition {
            speed: None,
            ..fast
        };
        a.handle(0.0, &at(p), Command::Reposition(keep)).unwrap();
        assert_eq!(a.limits(1.0).horizontal, 1.5);
        assert_eq!(a.motion.hold_yaw, Some(1.0));
        a.set_mode(FlightMode::Land);
        assert_eq!(a.motion.hold_yaw, None);
        assert_eq!(a.limits(1.0).horizontal, a.p.mpc_xy_cruise);
    }

    #[test]
    fn a_yaw_turns_the_heading_reference_in_hold() {
        let p = Vec3::new(0.0, 0.0, 3.0);
        let mut a = flying_at(p);
        a.mode = FlightMode::Hold;
        let r = Reposition {
            yaw: Some(0.5),
            ..Reposition::to(p)
        };
        a.handle(0.0, &at(p), Command::Reposition(r)).unwrap();
        let x = at(p);
        for k in 1..=200 {
            a.update(0.02 * k as f64, &x);
        }
        assert!(
            (a.yaw_reference().psi - 0.5).abs() < 1e-9,
            "{:?}",
            a.yaw_reference()
        );
    }

    #[test]
    fn refusals_on_the_ground_or_outside_the_fence_change_nothing() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 3.0));
        a.p.gf_max_hor_dist = 5.0;
        let e = a
            .handle(
                0.0,
                &PhysState::zeros(),
                Command::Reposition(Reposition::to(Vec3::new(9.0, 0.0, 3.0))),
            )
            .unwrap_err();
        assert_eq!(e.kind, RefusalKind::Denied);
        a.landed = LandedState::OnGround;
        let e = a
            .handle(
                0.0,
                &PhysState::zeros(),
                Command::Reposition(Reposition::to(Vec3::new(1.0, 0.0, 3.0))),
            )
            .unwrap_err();
        assert_eq!(e.kind, RefusalKind::TemporarilyRejected);
        assert_eq!(a.mode, FlightMode::Hold);
    }
}
