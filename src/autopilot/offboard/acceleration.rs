//! Offboard acceleration setpoints as PX4's `PositionControl` uses them: a
//! feed-forward added to what the position and velocity loops ask, and the
//! demand itself when the setpoint has neither.
//!
//! - Alone (MAVSDK `set_acceleration_ned`, or an attitude demand's
//!   acceleration, [`super::attitude`]): the reference velocity integrates
//!   the commanded acceleration, clamped to `MPC_ACC_HOR` (horizontal
//!   magnitude), `MPC_ACC_UP_MAX` and `MPC_ACC_DOWN_MAX`, and reached from
//!   the previous feed-forward at `MPC_JERK_MAX` (so that the attitude the
//!   feed-forward asks for never steps, as for velocity setpoints); the
//!   velocity stays within `MPC_XY_VEL_MAX`, `MPC_Z_VEL_MAX_UP` / `_DN` and
//!   the point within `CPS_REF_LEAD` of the vehicle. The feed-forward is the
//!   reference velocity's actual rate of change, so it is zero along an
//!   axis held at its speed limit.
//! - Beside a velocity: the reference follows the velocity as without it,
//!   and the setpoint's acceleration is added to that reference's
//!   acceleration (the sum clamped to the acceleration limits).
//! - Beside a position: the feed-forward once the reference is close to the
//!   position (as the velocity feed-forward), clamped to the limits.

use super::Setpoint;
use crate::autopilot::machine::Autopilot;
use crate::autopilot::motion::Task;
use crate::guidance::Reference;
use crate::model::Vec3;

impl Autopilot {
    /// `a` within `MPC_ACC_HOR` horizontally (magnitude, direction kept)
    /// and `[-MPC_ACC_DOWN_MAX, MPC_ACC_UP_MAX]` vertically.
    pub(super) fn clamp_acceleration(&self, a: Vec3) -> Vec3 {
        let p = &self.p;
        super::clamp_cylinder(a, p.mpc_acc_hor, p.mpc_acc_down_max, p.mpc_acc_up_max)
    }

    /// `v` within `MPC_XY_VEL_MAX` horizontally (magnitude, direction kept)
    /// and `[-MPC_Z_VEL_MAX_DN, MPC_Z_VEL_MAX_UP]` vertically.
    pub(super) fn clamp_velocity(&self, v: Vec3) -> Vec3 {
        let p = &self.p;
        let mut out = v;
        let h = out.xy().norm();
        if h > p.mpc_xy_vel_max {
            out.x *= p.mpc_xy_vel_max / h;
            out.y *= p.mpc_xy_vel_max / h;
        }
        out.z = out.z.clamp(-p.mpc_z_vel_max_dn, p.mpc_z_vel_max_up);
        out
    }

    /// An acceleration alone over `dt` (module docs): the feed-forward moves
    /// to `a` (clamped) at the jerk limit, the reference velocity
    /// integrates it within the speed limits, the point follows within the
    /// lead of the vehicle at `pos`.
    pub(super) fn follow_acceleration(&mut self, a: Vec3, dt: f64, pos: &Vec3) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let want = self.clamp_acceleration(a);
        let step = self.p.mpc_jerk_max * dt;
        let mut da = want - self.motion.offboard_accel;
        if da.norm() > step {
            da *= step / da.norm();
        }
        let accel = self.motion.offboard_accel + da;
        let before = self.motion.carrot.vel;
        let vel = self.clamp_velocity(before + accel * dt);
        self.motion.carrot.vel = vel;
        self.motion.carrot.pos += vel * dt;
        self.keep_within_lead(pos);
        // What the reference velocity did, within the limits even when it
        // started beyond a speed limit and was pulled back to it.
        self.motion.offboard_accel = self.clamp_acceleration((vel - before) / dt);
    }

    /// The offboard setpoint's feed-forward on the flying reference (module
    /// docs; the velocity feed-forward of a position setpoint is PX4's too).
    /// A setpoint without an acceleration leaves the reference as the
    /// velocity path made it, bit for bit.
    pub(in crate::autopilot) fn offboard_feedforward(&self, reference: &mut Reference) {
        let Some(Setpoint { sp, .. }) = self.motion.offboard else {
            return;
        };
        match sp.position {
            Some(p) if (self.motion.carrot.pos - p).norm() < 0.5 * self.p.carrot_lead => {
                if let Some(v) = sp.velocity {
                    reference.velocity = v;
                }
                if let Some(a) = sp.acceleration {
                    reference.acceleration = self.clamp_acceleration(a);
                }
            }
            None if self.motion.task == Task::Offboard => {
                reference.acceleration = match (sp.velocity, sp.acceleration) {
                    (Some(_), Some(a)) if a != Vec3::zeros() => {
                        self.clamp_acceleration(self.motion.offboard_accel + a)
                    }
                    _ => self.motion.offboard_accel,
                };
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::types::*;

    fn flying_at(p: Vec3) -> Autopilot {
        let mut a = crate::autopilot::motion::tests::flying_at(p);
        a.mode = FlightMode::Offboard;
        a.motion.task = Task::Offboard;
        a
    }

    fn accel(a: Vec3) -> OffboardSetpoint {
        OffboardSetpoint {
            acceleration: Some(a),
            ..OffboardSetpoint::default()
        }
    }

    fn take(a: &mut Autopilot, sp: OffboardSetpoint) {
        let x = crate::model::PhysState::zeros();
        a.take_setpoint(0.0, &x, sp).unwrap();
    }

    #[test]
    fn clamps_keep_the_direction_and_the_vertical_bounds() {
        let a = flying_at(Vec3::zeros());
        let p = &a.p;
        let c = a.clamp_acceleration(Vec3::new(30.0, 40.0, 100.0));
        assert!((c.xy().norm() - p.mpc_acc_hor).abs() < 1e-12, "{c}");
        assert!((c.x / c.y - 0.75).abs() < 1e-12);
        assert_eq!(c.z, p.mpc_acc_up_max);
        assert_eq!(
            a.clamp_acceleration(Vec3::new(0.0, 0.0, -100.0)).z,
            -p.mpc_acc_down_max
        );
        let small = Vec3::new(0.3, -0.2, 0.1);
        assert_eq!(a.clamp_acceleration(small), small);
    }

    #[test]
    fn an_acceleration_alone_is_integrated_into_the_reference_velocity() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        take(&mut a, accel(Vec3::new(1.0, 0.0, 0.0)));
        let dt = 0.01;
        // The feed-forward ramps at MPC_JERK_MAX (8 m/s^3): 1 m/s^2 after
        // 0.125 s; the velocity is then 0.5 * 8 * 0.125^2 = 0.0625 m/s and
        // grows by 1 m/s each second after.
        for _ in 0..100 {
            let pos = a.motion.carrot.pos;
            a.move_offboard(dt, &pos);
        }
        let ramp = 1.0 / a.p.mpc_jerk_max;
        let want = 0.5 * a.p.mpc_jerk_max * ramp * ramp + (1.0 - ramp);
        let v = a.motion.carrot.vel;
        assert!((v.x - want).abs() < 0.01, "{v} vs {want}");
        assert!(v.y.abs() < 1e-12 && v.z.abs() < 1e-12, "{v}");
        assert!((a.motion.offboard_accel.x - 1.0).abs() < 1e-9);
        // Flown: the reference carries it as the feed-forward.
        let r = a.motion_reference(true);
        assert!((r.acceleration.x - 1.0).abs() < 1e-9, "{}", r.acceleration);
    }

    #[test]
    fn the_speed_limit_stops_the_integration_and_the_feed_forward() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        take(&mut a, accel(Vec3::new(0.0, 50.0, 50.0)));
        let still = Vec3::new(0.0, 0.0, 5.0);
        for _ in 0..2000 {
            a.move_offboard(0.01, &still);
        }
        let c = a.motion.carrot;
        assert!((c.vel.y - a.p.mpc_xy_vel_max).abs() < 1e-9, "{}", c.vel);
        assert!((c.vel.z - a.p.mpc_z_vel_max_up).abs() < 1e-9, "{}", c.vel);
        assert!((c.pos - still).norm() <= a.p.carrot_lead + 1e-9);
        assert!(
            a.motion.offboard_accel.norm() < 1e-9,
            "{}",
            a.motion.offboard_accel
        );
    }

    #[test]
    fn beside_a_velocity_the_acceleration_is_added() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0));
        let v = Vec3::new(2.0, 0.0, 0.0);
        take(
            &mut a,
            OffboardSetpoint {
                velocity: Some(v),
                ..OffboardSetpoint::default()
            },
        );
        for _ in 0..20 {
            let pos = a.motion.carrot.pos;
            a.move_offboard(0.01, &pos);
        }
        let ramp = a.motion.offboard_accel;
        assert!(ramp.x > 0.0);
        let without = a.motion_reference(true).acceleration;
        assert_eq!(without, ramp);
        a.motion.offboard.as_mut().unwrap().sp.acceleration = Some(Vec3::new(0.0, 0.5, 0.25));
        let with = a.motion_reference(true).acceleration;
        assert!(
            (with - (ramp + Vec3::new(0.0, 0.5, 0.25))).norm() < 1e-12,
            "{with}"
        );
        // The sum is clamped.
        a.motion.offboard.as_mut().unwrap().sp.acceleration = Some(Vec3::new(0.0, 0.0, 50.0));
        assert_eq!(a.motion_reference(true).acceleration.z, a.p.mpc_acc_up_max);
    }

    #[test]
    fn beside_a_position_it_feeds_forward_only_near_the_setpoint() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 2.0));
        let acc = Vec3::new(0.5, 0.0, 0.0);
        take(
            &mut a,
            OffboardSetpoint {
                position: Some(Vec3::new(0.0, 0.0, 2.0)),
                acceleration: Some(acc),
                ..OffboardSetpoint::default()
            },
        );
        assert_eq!(a.motion_reference(true).acceleration, acc);
        a.motion.offboard.as_mut().unwrap().sp.position = Some(Vec3::new(10.0, 0.0, 2.0));
        assert_eq!(a.motion_reference(true).acceleration, Vec3::zeros());
    }

    #[test]
    fn an_upward_acceleration_lifts_off_a_downward_one_does_not() {
        let mut a = flying_at(Vec3::zeros());
        a.landed = LandedState::OnGround;
        a.motion.task = Task::Idle;
        take(&mut a, accel(Vec3::new(1.0, 0.0, -0.5)));
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::OnGround);
        take(&mut a, accel(Vec3::new(0.0, 0.0, 0.1)));
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::Takeoff);
        assert_eq!(a.motion.task, Task::Offboard);
    }
}
