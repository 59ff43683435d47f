//! OFFBOARD as PX4 flies it (its FlightTaskOffboard, the multicopter
//! position controller `PositionControl` and `MulticopterPositionControl`):
//! the ground streams setpoints, the vehicle follows the latest one.
//!
//! - A position setpoint is flown through the moving reference (speed- and
//!   lead-limited, as every motion here), with the setpoint's velocity and
//!   acceleration as feed-forward once close to it. A setpoint with a
//!   velocity is a moving one (a streamed trajectory, MAVSDK's
//!   `set_position_velocity_acceleration_ned`): the reference point moves
//!   with that velocity and chases the rest, so that it keeps up with the
//!   setpoint, as PX4's position loop with the velocity feed-forward does,
//!   instead of trailing it by its braking distance.
//! - A velocity setpoint without a position: the reference velocity moves
//!   to it at PX4's acceleration limits (`MPC_ACC_HOR`, `MPC_ACC_UP_MAX`,
//!   `MPC_ACC_DOWN_MAX`), within the speed limits (`MPC_XY_VEL_MAX`,
//!   `MPC_Z_VEL_MAX_UP` / `_DN`), its acceleration changing at most at
//!   `MPC_JERK_MAX`, and the reference point moves with it, never further
//!   than `CPS_REF_LEAD` from the vehicle. The reference's acceleration is
//!   the feed-forward, plus the setpoint's acceleration if it has one
//!   (PX4's `PositionControl` adds the acceleration setpoint to the
//!   velocity loop's output).
//! - An acceleration alone is the demand ([`acceleration`]): the reference
//!   velocity integrates it, within the same limits.
//! - SET_ATTITUDE_TARGET's attitude or body rates are flown as the
//!   acceleration their thrust gives ([`attitude`]).
//! - Neither: hold (a zero velocity).
//! - Lift-off from the ground, as PX4's `FlightTask::_checkTakeoff`: a
//!   position setpoint more than 0.2 m above the vehicle, or a velocity
//!   setpoint climbing faster than 0.3 m/s; and, as PX4's offboard take-off
//!   in `MulticopterPositionControl.cpp`, any upward acceleration setpoint
//!   (`acceleration[2] < 0` in NED), here also the one an attitude demand
//!   gives.
//! - Yaw: an angle, else a rate, else the heading holds ([`super::yaw`]).
//! - Entry needs a setpoint younger than `COM_OF_LOSS_T`; when setpoints
//!   stop for that long, `COM_OBL_RC_ACT` acts. Both hold for every kind
//!   of setpoint above.

mod acceleration;
mod attitude;

use super::carrot::Carrot;
use super::machine::{finite3, Autopilot};
use super::motion::Task;
use super::params::OffboardLossAction;
use super::types::*;
use super::yaw::YawDemand;
use crate::model::{PhysState, Vec3};
use attitude::Tilt;

/// Lift-off once a position setpoint is this far above the vehicle, m
/// (PX4's `_checkTakeoff` minimum altitude).
const LIFTOFF_HEIGHT: f64 = 0.2;
/// Lift-off once a velocity setpoint climbs faster than this, m/s (PX4's
/// `_checkTakeoff`).
const LIFTOFF_SPEED: f64 = 0.3;
/// Counts as in the air this far above the lift-off point, m.
const IN_AIR_HEIGHT: f64 = 0.5;

/// The last offboard setpoint and when it came (sim time, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Setpoint {
    pub t: f64,
    pub sp: OffboardSetpoint,
    /// The attitude a body-rate setpoint holds, integrated from its rates
    /// ([`attitude`]); `None` for every other setpoint.
    pub held: Option<Tilt>,
}

/// `v` within `horizontal` (magnitude, direction kept) and
/// `[-down, up]` vertically: PX4's split of horizontal and vertical
/// speed and acceleration limits.
pub(super) fn clamp_cylinder(v: Vec3, horizontal: f64, down: f64, up: f64) -> Vec3 {
    let mut out = v;
    let h = out.xy().norm();
    if h > horizontal {
        out.x *= horizontal / h;
        out.y *= horizontal / h;
    }
    out.z = out.z.clamp(-down, up);
    out
}

impl Autopilot {
    /// Take an offboard setpoint, the vehicle in state `x`; refused
    /// (Denied) if a part it uses is not finite.
    pub(super) fn take_setpoint(
        &mut self,
        t: f64,
        x: &PhysState,
        sp: OffboardSetpoint,
    ) -> Result<Accepted, Refusal> {
        let finite = sp.position.is_none_or(|p| finite3(&p))
            && sp.velocity.is_none_or(|v| finite3(&v))
            && sp.acceleration.is_none_or(|a| finite3(&a))
            && sp.attitude.is_none_or(|a| attitude::finite(&a))
            && sp.yaw.is_none_or(f64::is_finite)
            && sp.yaw_rate.is_none_or(f64::is_finite);
        if !finite {
            // No event: setpoints have no ACK, the caller announces the
            // reason once in a row (`setpoint_unusable`).
            return Err(Refusal {
                kind: RefusalKind::Denied,
                reason: "Offboard setpoint not finite".into(),
            });
        }
        let held = match sp.attitude {
            Some(AttitudeDemand::Rates { .. }) => Some(self.held_tilt_from(x)),
            _ => None,
        };
        self.motion.setpoint_refusal = None;
        self.motion.offboard = Some(Setpoint { t, sp, held });
        Ok(Accepted { changed: true })
    }

    /// Note that a setpoint could not be flown (`reason`: a non-finite part,
    /// an unsupported frame). True when the reason is new, i.e. not the
    /// previous setpoint's too: clients stream setpoints at 10-50 Hz, and
    /// the reason is worth one STATUSTEXT, not one per setpoint.
    pub fn setpoint_unusable(&mut self, reason: &str) -> bool {
        if self.motion.setpoint_refusal.as_deref() == Some(reason) {
            return false;
        }
        self.motion.setpoint_refusal = Some(reason.to_string());
        true
    }

    /// Whether an offboard setpoint came within `COM_OF_LOSS_T` before `t`.
    pub(super) fn offboard_fresh(&self, t: f64) -> bool {
        self.motion
            .offboard
            .is_some_and(|s| t - s.t <= self.p.com_of_loss_t && t >= s.t - 1e-9)
    }

    /// Lift-off and the in-air transition in OFFBOARD, armed (module docs).
    pub(super) fn step_offboard(&mut self, pos: &Vec3) {
        let Some(setpoint) = self.motion.offboard else {
            return;
        };
        let sp = setpoint.sp;
        let wants_up = match (sp.position, sp.velocity) {
            (Some(p), _) => p.z > pos.z + LIFTOFF_HEIGHT,
            (None, Some(v)) => v.z > LIFTOFF_SPEED,
            (None, None) => false,
        } || self
            .demanded_acceleration(&setpoint)
            .is_some_and(|a| a.z > 0.0);
        if self.landed == LandedState::OnGround && wants_up {
            self.motion.liftoff_z = pos.z;
            self.set_landed(LandedState::Takeoff);
            self.motion.carrot = Carrot::at(*pos);
        }
        if self.landed == LandedState::Takeoff && pos.z > self.motion.liftoff_z + IN_AIR_HEIGHT {
            self.set_landed(LandedState::InAir);
        }
        if self.in_air() {
            self.motion.task = Task::Offboard;
        }
    }

    /// Move the reference toward the setpoint over `dt` (module docs).
    pub(super) fn move_offboard(&mut self, dt: f64, pos: &Vec3) {
        self.advance_held_tilt(dt);
        let Some(setpoint) = self.motion.offboard else {
            self.motion.offboard_accel = Vec3::zeros();
            return;
        };
        let sp = setpoint.sp;
        match (sp.position, sp.velocity) {
            (Some(target), velocity) => {
                self.motion.offboard_accel = Vec3::zeros();
                if let Some(v) = velocity.filter(|v| *v != Vec3::zeros() && dt > 0.0) {
                    // A moving setpoint (a streamed trajectory): the point
                    // moves with its velocity, so that it keeps up with the
                    // setpoint instead of trailing it by its braking
                    // distance, and chases the rest.
                    let step = self.clamp_velocity(v) * dt;
                    self.motion.carrot.pos += step;
                    self.keep_within_lead(pos);
                }
                let lim = self.limits(self.p.mpc_z_vel_max_dn);
                self.motion.carrot.advance(&target, dt, &lim, pos);
            }
            (None, Some(v)) => self.follow_velocity(v, dt, pos),
            (None, None) => match self.demanded_acceleration(&setpoint) {
                Some(a) => self.follow_acceleration(a, dt, pos),
                None => self.follow_velocity(Vec3::zeros(), dt, pos),
            },
        }
    }

    /// The acceleration a setpoint asks for, m/s^2 (ENU): its acceleration
    /// part, or the one its attitude demand gives ([`attitude`]).
    fn demanded_acceleration(&self, s: &Setpoint) -> Option<Vec3> {
        s.sp.acceleration.or_else(|| {
            s.sp.attitude
                .map(|demand| self.attitude_acceleration(&demand, s.held))
        })
    }

    /// The reference velocity moves to `v` (clamped to the speed limits) at
    /// the acceleration limits; the point moves with it within the lead.
    pub(super) fn follow_velocity(&mut self, v: Vec3, dt: f64, pos: &Vec3) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let p = &self.p;
        let want = clamp_cylinder(v, p.mpc_xy_vel_max, p.mpc_z_vel_max_dn, p.mpc_z_vel_max_up);
        // The acceleration heads for what brings the velocity to `want`
        // without overshoot under the jerk limit (`a <= sqrt(2 j |dv|)`),
        // within the acceleration limits, and moves there at the jerk
        // limit: an S-shaped velocity change, so the attitude the
        // feed-forward asks for never steps.
        let jerk = p.mpc_jerk_max;
        let c = &mut self.motion.carrot;
        let dv = want - c.vel;
        let mut a_des = Vec3::zeros();
        let dh = dv.xy().norm();
        if dh > 1e-9 {
            let a = p.mpc_acc_hor.min((2.0 * jerk * dh).sqrt());
            a_des.x = dv.x / dh * a;
            a_des.y = dv.y / dh * a;
        }
        let a_z = if dv.z > 0.0 {
            p.mpc_acc_up_max
        } else {
            p.mpc_acc_down_max
        };
        a_des.z = dv.z.signum() * a_z.min((2.0 * jerk * dv.z.abs()).sqrt());
        let mut da = a_des - self.motion.offboard_accel;
        if da.norm() > jerk * dt {
            da *= jerk * dt / da.norm();
        }
        let mut a = self.motion.offboard_accel + da;
        // Never step past the wanted velocity (per axis).
        let mut dv_step = a * dt;
        for i in 0..3 {
            if dv_step[i].abs() > dv[i].abs() {
                dv_step[i] = dv[i];
                a[i] = dv[i] / dt;
            }
        }
        c.vel += dv_step;
        c.pos += c.vel * dt;
        self.keep_within_lead(pos);
        self.motion.offboard_accel = a;
    }

    /// Pull the reference point back to within `CPS_REF_LEAD` of the
    /// vehicle at `pos`.
    fn keep_within_lead(&mut self, pos: &Vec3) {
        let lead_max = self.p.carrot_lead;
        let c = &mut self.motion.carrot;
        let lead = c.pos - pos;
        if lead.norm() > lead_max {
            c.pos = pos + lead * (lead_max / lead.norm());
        }
    }

    /// What the setpoint asks of the heading.
    pub(super) fn offboard_yaw(&self) -> YawDemand {
        match self.motion.offboard {
            Some(Setpoint {
                sp: OffboardSetpoint { yaw: Some(y), .. },
                ..
            }) => YawDemand::Angle(y),
            Some(Setpoint {
                sp: OffboardSetpoint {
                    yaw_rate: Some(r), ..
                },
                ..
            }) => YawDemand::Rate(r),
            _ => YawDemand::Hold,
        }
    }

    /// Setpoints stopped for `COM_OF_LOSS_T`: `COM_OBL_RC_ACT`.
    pub(super) fn offboard_lost(&mut self) {
        let (mut act, n) = OffboardLossAction::from_px4(self.p.com_obl_rc_act)
            .unwrap_or((OffboardLossAction::Hold, 0));
        if !(self.armed && self.in_air()) {
            // On the ground only the mode changes.
            act = OffboardLossAction::Hold;
        }
        let what = match act {
            OffboardLossAction::Hold => "holding",
            OffboardLossAction::ReturnToLaunch => "returning to launch",
            OffboardLossAction::Land => "landing",
            OffboardLossAction::Disarm => "disarming",
        };
        let text = if n == 0 {
            format!(
                "Offboard setpoints lost for {} s: {what}",
                self.p.com_of_loss_t
            )
        } else {
            format!(
                "Offboard setpoints lost for {} s: {what} (COM_OBL_RC_ACT {n})",
                self.p.com_of_loss_t
            )
        };
        self.emit(
            EventKind::Failsafe(Failsafe::OffboardLost),
            Severity::Critical,
            text,
        );
        match act {
            OffboardLossAction::Hold => self.failsafe_mode(FlightMode::Hold),
            OffboardLossAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
            OffboardLossAction::Land => self.failsafe_mode(FlightMode::Land),
            OffboardLossAction::Disarm => {
                self.disarm("offboard setpoints lost", Severity::Critical);
                self.set_mode(FlightMode::Hold);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flying_at(p: Vec3) -> Autopilot {
        let mut a = crate::autopilot::motion::tests::flying_at(p);
        a.mode = FlightMode::Offboard;
        a
    }

    fn velocity(v: Vec3) -> OffboardSetpoint {
        OffboardSetpoint {
            velocity: Some(v),
            ..OffboardSetpoint::default()
        }
    }

    /// The vehicle level at rest at the origin.
    fn level() -> PhysState {
        PhysState::zeros()
    }

    #[test]
    fn a_velocity_setpoint_is_reached_at_the_acceleration_limit() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        a.take_setpoint(0.0, &level(), velocity(Vec3::new(2.0, 0.0, 0.0)))
            .unwrap();
        let dt = 0.01;
        let mut pos = a.motion.carrot.pos;
        for _ in 0..50 {
            a.move_offboard(dt, &pos);
            pos = a.motion.carrot.pos;
        }
        // The acceleration ramps at MPC_JERK_MAX, never beyond MPC_ACC_HOR.
        let (j, amax) = (a.p.mpc_jerk_max, a.p.mpc_acc_hor);
        let acc = a.motion.offboard_accel.x;
        assert!(acc > 0.0 && acc <= amax.min(0.5 * j) + 1e-9, "{acc}");
        let mut peak: f64 = 0.0;
        for _ in 0..300 {
            let before = a.motion.offboard_accel;
            a.move_offboard(dt, &pos);
            pos = a.motion.carrot.pos;
            peak = peak.max(a.motion.offboard_accel.x);
            let jump = (a.motion.offboard_accel - before).norm();
            assert!(
                jump <= j * dt + 1e-9 || a.motion.carrot.vel.x == 2.0,
                "jerk {jump}"
            );
            assert!(a.motion.carrot.vel.x <= 2.0 + 1e-12);
        }
        assert!(peak <= amax + 1e-9);
        assert!((a.motion.carrot.vel.x - 2.0).abs() < 1e-9);
    }

    #[test]
    fn velocity_is_clamped_to_the_speed_limits_and_the_point_to_the_lead() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        a.take_setpoint(0.0, &level(), velocity(Vec3::new(0.0, 50.0, -50.0)))
            .unwrap();
        let still = Vec3::new(0.0, 0.0, 5.0);
        for _ in 0..1000 {
            a.move_offboard(0.01, &still);
        }
        let c = a.motion.carrot;
        assert!((c.vel.y - a.p.mpc_xy_vel_max).abs() < 1e-9, "{}", c.vel);
        assert!((c.vel.z + a.p.mpc_z_vel_max_dn).abs() < 1e-9, "{}", c.vel);
        assert!((c.pos - still).norm() <= a.p.carrot_lead + 1e-9);
    }

    #[test]
    fn a_climbing_velocity_lifts_off_a_slow_one_does_not() {
        let mut a = flying_at(Vec3::zeros());
        a.landed = LandedState::OnGround;
        a.take_setpoint(0.0, &level(), velocity(Vec3::new(0.0, 0.0, 0.2)))
            .unwrap();
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::OnGround);
        a.take_setpoint(0.0, &level(), velocity(Vec3::new(0.0, 0.0, 2.0)))
            .unwrap();
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::Takeoff);
        assert_eq!(a.motion.task, Task::Offboard);
        a.step_offboard(&Vec3::new(0.0, 0.0, 0.6));
        assert_eq!(a.landed, LandedState::InAir);
    }

    #[test]
    fn yaw_angle_comes_before_yaw_rate_and_non_finite_parts_are_refused() {
        let mut a = flying_at(Vec3::zeros());
        let mut sp = velocity(Vec3::zeros());
        sp.yaw_rate = Some(0.5);
        a.take_setpoint(0.0, &level(), sp).unwrap();
        assert_eq!(a.offboard_yaw(), YawDemand::Rate(0.5));
        sp.yaw = Some(1.0);
        a.take_setpoint(0.0, &level(), sp).unwrap();
        assert_eq!(a.offboard_yaw(), YawDemand::Angle(1.0));
        sp.yaw = Some(f64::NAN);
        let r = a.take_setpoint(0.1, &level(), sp).unwrap_err();
        assert_eq!(r.kind, RefusalKind::Denied);
        // The last good setpoint stays; the reason is new once in a row.
        assert_eq!(a.motion.offboard.unwrap().t, 0.0);
        assert!(a.setpoint_unusable(&r.reason));
        assert!(!a.setpoint_unusable(&r.reason));
        a.take_setpoint(0.3, &level(), velocity(Vec3::zeros()))
            .unwrap();
        assert!(a.setpoint_unusable(&r.reason));
    }

    #[test]
    fn a_moving_position_setpoint_is_kept_up_with_not_trailed() {
        // A setpoint moving east at 1 m/s, streamed with its velocity: the
        // reference point stays on it (and then the velocity feeds
        // forward); without the velocity it trails by its braking distance
        // v^2 / (2 CPS_REF_ACC).
        let run = |with_velocity: bool| {
            let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
            let dt = 0.02;
            let mut t: f64 = 0.0;
            while t < 10.0 {
                let sp = OffboardSetpoint {
                    position: Some(Vec3::new(t, 0.0, 5.0)),
                    velocity: with_velocity.then_some(Vec3::new(1.0, 0.0, 0.0)),
                    ..OffboardSetpoint::default()
                };
                a.take_setpoint(t, &level(), sp).unwrap();
                let pos = a.motion.carrot.pos;
                a.move_offboard(dt, &pos);
                t += dt;
            }
            let gap = t - dt - a.motion.carrot.pos.x;
            (gap, a.motion_reference(true).velocity.x)
        };
        let (gap, v) = run(true);
        assert!(gap.abs() < 0.05, "trailing by {gap} m");
        assert_eq!(v, 1.0);
        let (gap, _) = run(false);
        let braking = 1.0 / (2.0 * crate::autopilot::AutopilotParams::default().carrot_accel);
        assert!((gap - braking).abs() < 0.1, "trailing by {gap} m");
    }

    #[test]
    fn non_finite_accelerations_and_attitudes_are_refused() {
        let mut a = flying_at(Vec3::zeros());
        let nan = Vec3::new(0.0, f64::NAN, 0.0);
        for sp in [
            OffboardSetpoint {
                acceleration: Some(nan),
                ..OffboardSetpoint::default()
            },
            OffboardSetpoint {
                attitude: Some(AttitudeDemand::Thrust(nan)),
                ..OffboardSetpoint::default()
            },
            OffboardSetpoint {
                attitude: Some(AttitudeDemand::Rates {
                    roll: 0.0,
                    pitch: f64::INFINITY,
                    thrust: 0.5,
                }),
                ..OffboardSetpoint::default()
            },
        ] {
            let r = a.take_setpoint(0.0, &level(), sp).unwrap_err();
            assert_eq!(r.kind, RefusalKind::Denied, "{sp:?}");
        }
        assert_eq!(a.motion.offboard, None);
    }

    #[test]
    fn setpoint_loss_takes_the_com_obl_rc_act_action() {
        for (n, mode, armed) in [
            (0, FlightMode::Hold, true),
            (3, FlightMode::Rtl, true),
            (4, FlightMode::Land, true),
            (7, FlightMode::Hold, false),
        ] {
            let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
            a.p.com_obl_rc_act = n;
            a.offboard_lost();
            assert_eq!((a.mode, a.armed), (mode, armed), "COM_OBL_RC_ACT {n}");
        }
    }
}
