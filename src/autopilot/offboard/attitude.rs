//! SET_ATTITUDE_TARGET flown by a full-state LQR.
//!
//! PX4 hands an offboard attitude (MAVSDK `set_attitude`) to its attitude
//! controller and body rates (`set_attitude_rate`) to its rate controller,
//! with the collective thrust beside them (`mavlink_receiver.cpp`,
//! `handle_message_set_attitude_target`). The vehicle here has neither
//! loop: its controller is the thesis LQR on the full state, which tracks a
//! position, a velocity and an acceleration feed-forward, and turns the
//! acceleration into the attitude and thrust that give it
//! (`control::physical::HoverFeedforward`, the inversion of thesis
//! eq. 3.1). So an attitude demand is flown as the acceleration it would
//! produce, and that acceleration as an acceleration setpoint
//! ([`super::acceleration`]):
//!
//! - The specific thrust is the demand's thrust vector (the attitude's
//!   body up axis times the collective thrust, in ENU) times
//!   `g / MPC_THR_HOVER`: `MPC_THR_HOVER` of thrust holds the vehicle up,
//!   as PX4's hover-thrust scaling assumes. The acceleration is that minus
//!   gravity, `a = T g / MPC_THR_HOVER - g e3`. Level at hover thrust is
//!   `a = 0`; tilted by `alpha` at hover thrust the horizontal part is
//!   `g sin(alpha)` and the vehicle sinks at `g (1 - cos(alpha))`, as a real
//!   one does; at `MPC_THR_HOVER / cos(alpha)` it keeps its height and
//!   accelerates at `g tan(alpha)`.
//! - The attitude's yaw is a yaw-angle demand (set by the MAVLink layer).
//! - Body rates: the roll and pitch rates turn an attitude the autopilot
//!   holds ([`Tilt`]), which starts from the vehicle's attitude when the
//!   rate stream begins (the first rate setpoint while the offboard motion
//!   is not already flying one); the thrust vector is that attitude's up
//!   axis, at the heading reference, times the thrust. The yaw rate is a
//!   yaw-rate demand. The rates are integrated as Euler-angle rates, exact
//!   about level; the coupling of the Euler kinematics at large tilt is
//!   left out.
//!
//! The limit of the mapping: the plant's attitude follows through the LQR
//! (the feed-forward attitude plus its own corrections), not a dedicated
//! attitude loop, so it reaches the demanded tilt with the LQR's dynamics,
//! and the acceleration is bounded by `MPC_ACC_HOR` / `MPC_ACC_UP_MAX` /
//! `MPC_ACC_DOWN_MAX`, its changes by `MPC_JERK_MAX`, and the speed it
//! builds by `MPC_XY_VEL_MAX` / `MPC_Z_VEL_MAX_UP` / `_DN`: beyond those the
//! vehicle flies the limit, not the attitude (a real vehicle would keep
//! accelerating). Thrust below hover on the ground does not lift off.

use crate::autopilot::machine::Autopilot;
use crate::autopilot::motion::Task;
use crate::autopilot::types::{AttitudeDemand, FlightMode};
use crate::autopilot::yaw::wrap_pi;
use crate::model::{idx, PhysState, Vec3};

/// Standard gravity, m/s^2 (PX4 `CONSTANTS_ONE_G`, and the Hummingbird's
/// `gravity`): what `MPC_THR_HOVER` of thrust holds up.
const ONE_G: f64 = 9.80665;

/// An attitude's roll and pitch about the heading, rad, in the plant's
/// convention (`x[PHI]`, `x[THETA]`: `R = Rz(psi) Ry(theta) Rx(phi)`, body
/// x forward, y left, z up; a positive pitch lowers the nose).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Tilt {
    pub roll: f64,
    pub pitch: f64,
}

impl Tilt {
    /// The vehicle's roll and pitch (level if they are not finite).
    pub fn of_vehicle(x: &PhysState) -> Tilt {
        let (roll, pitch) = (x[idx::PHI], x[idx::THETA]);
        if roll.is_finite() && pitch.is_finite() {
            Tilt { roll, pitch }
        } else {
            Tilt::default()
        }
    }

    /// The body up axis in ENU at heading `psi` (rad, ENU): the third
    /// column of `Rz(psi) Ry(pitch) Rx(roll)`.
    pub fn up_axis(&self, psi: f64) -> Vec3 {
        let (sf, cf) = self.roll.sin_cos();
        let (st, ct) = self.pitch.sin_cos();
        let (sp, cp) = psi.sin_cos();
        Vec3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    }

    /// This attitude after `dt` seconds at body roll and pitch rates
    /// `roll_rate`, `pitch_rate` (rad/s, about the body's forward and left
    /// axes), integrated as Euler-angle rates (module docs).
    pub fn advanced(self, roll_rate: f64, pitch_rate: f64, dt: f64) -> Tilt {
        Tilt {
            roll: wrap_pi(self.roll + roll_rate * dt),
            pitch: wrap_pi(self.pitch + pitch_rate * dt),
        }
    }
}

/// Whether every part of an attitude demand is finite.
pub(super) fn finite(demand: &AttitudeDemand) -> bool {
    match *demand {
        AttitudeDemand::Thrust(t) => t.iter().all(|c| c.is_finite()),
        AttitudeDemand::Rates {
            roll,
            pitch,
            thrust,
        } => roll.is_finite() && pitch.is_finite() && thrust.is_finite(),
    }
}

/// The acceleration (ENU, m/s^2) of the normalised thrust vector `thrust`
/// with `hover` of thrust holding the vehicle up: `T g / hover - g e3`
/// (module docs).
pub(super) fn thrust_acceleration(thrust: &Vec3, hover: f64) -> Vec3 {
    thrust * (ONE_G / hover) - Vec3::new(0.0, 0.0, ONE_G)
}

impl Autopilot {
    /// The acceleration an attitude demand asks for (module docs); `held`
    /// is the attitude a body-rate demand holds.
    pub(super) fn attitude_acceleration(
        &self,
        demand: &AttitudeDemand,
        held: Option<Tilt>,
    ) -> Vec3 {
        let thrust = match *demand {
            AttitudeDemand::Thrust(t) => t,
            AttitudeDemand::Rates { thrust, .. } => {
                held.unwrap_or_default().up_axis(self.motion.yaw.psi) * thrust
            }
        };
        thrust_acceleration(&thrust, self.p.mpc_thr_hover)
    }

    /// The attitude a new body-rate setpoint holds: the one the previous
    /// rate setpoint held while the offboard motion flies, else the
    /// vehicle's (the stream begins).
    pub(super) fn held_tilt_from(&self, x: &PhysState) -> Tilt {
        let flying = self.mode == FlightMode::Offboard && self.motion.task == Task::Offboard;
        match self.motion.offboard {
            Some(previous) if flying => previous.held.unwrap_or_else(|| Tilt::of_vehicle(x)),
            _ => Tilt::of_vehicle(x),
        }
    }

    /// Turn the held attitude of a body-rate setpoint over `dt` seconds.
    pub(super) fn advance_held_tilt(&mut self, dt: f64) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        if let Some(s) = self.motion.offboard.as_mut() {
            if let (Some(AttitudeDemand::Rates { roll, pitch, .. }), Some(tilt)) =
                (s.sp.attitude, s.held)
            {
                s.held = Some(tilt.advanced(roll, pitch, dt));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::types::{LandedState, OffboardSetpoint};
    use crate::autopilot::yaw::YawDemand;
    use crate::control::physical::HoverFeedforward;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: &Vec3, b: &Vec3) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn level_hover_thrust_is_no_acceleration_and_full_thrust_twice_g() {
        let up = Vec3::new(0.0, 0.0, 1.0);
        assert!(close(
            &thrust_acceleration(&(up * 0.5), 0.5),
            &Vec3::zeros()
        ));
        // Full thrust at PX4's default hover thrust: 2 g of specific thrust.
        let a = thrust_acceleration(&up, 0.5);
        assert!(close(&a, &Vec3::new(0.0, 0.0, ONE_G)), "{a}");
        // No thrust: free fall.
        let a = thrust_acceleration(&Vec3::zeros(), 0.5);
        assert!(close(&a, &Vec3::new(0.0, 0.0, -ONE_G)), "{a}");
    }

    #[test]
    fn a_ten_degree_tilt_at_hover_thrust_accelerates_at_g_sin_and_sinks() {
        let alpha = 10f64.to_radians();
        // Tilted toward the east by 10 deg (the up axis leans east).
        let axis = Vec3::new(alpha.sin(), 0.0, alpha.cos());
        let a = thrust_acceleration(&(axis * 0.5), 0.5);
        // 9.80665 sin(10 deg) = 1.702907 m/s^2 east, and a sink of
        // 9.80665 (1 - cos(10 deg)) = 0.148985 m/s^2.
        assert!((a.x - 1.702_907).abs() < 1e-6, "{a}");
        assert!((a.z + 0.148_985).abs() < 1e-6, "{a}");
        assert_eq!(a.y, 0.0);
        // At hover thrust / cos(10 deg) the height holds and the vehicle
        // accelerates at g tan(10 deg) = 1.729177 m/s^2.
        let a = thrust_acceleration(&(axis * (0.5 / alpha.cos())), 0.5);
        assert!((a.x - 1.729_177).abs() < 1e-6 && a.z.abs() < 1e-12, "{a}");
    }

    #[test]
    fn the_lqr_inversion_recovers_the_held_attitude() {
        // The controller's own inversion (HoverFeedforward::of, at heading
        // zero) of the acceleration an attitude gives is that attitude.
        let ff = HoverFeedforward {
            mass: 0.5,
            gravity: ONE_G,
        };
        let tilt = Tilt {
            roll: 0.2,
            pitch: -0.15,
        };
        for thrust in [0.4, 0.5, 0.7] {
            let a = thrust_acceleration(&(tilt.up_axis(0.0) * thrust), 0.5);
            let (phi, theta, _) = ff.of(&a, &PhysState::zeros());
            assert!((phi - tilt.roll).abs() < 1e-12, "{phi}");
            assert!((theta - tilt.pitch).abs() < 1e-12, "{theta}");
        }
    }

    #[test]
    fn the_up_axis_leans_the_way_roll_and_pitch_say() {
        let s = 10f64.to_radians().sin();
        // Facing east (psi 0): a positive pitch (nose down) leans forward,
        // a positive roll (right side down) leans right, i.e. south.
        let p = Tilt {
            roll: 0.0,
            pitch: 10f64.to_radians(),
        };
        assert!((p.up_axis(0.0) - Vec3::new(s, 0.0, p.pitch.cos())).norm() < 1e-12);
        let r = Tilt {
            roll: 10f64.to_radians(),
            pitch: 0.0,
        };
        assert!((r.up_axis(0.0) - Vec3::new(0.0, -s, r.roll.cos())).norm() < 1e-12);
        // Facing north (psi pi/2): nose down leans north.
        assert!((p.up_axis(FRAC_PI_2) - Vec3::new(0.0, s, p.pitch.cos())).norm() < 1e-12);
    }

    fn offboard_flying(p: Vec3) -> Autopilot {
        let mut a = crate::autopilot::motion::tests::flying_at(p);
        a.mode = FlightMode::Offboard;
        a.motion.task = Task::Offboard;
        a
    }

    fn demand(d: AttitudeDemand) -> OffboardSetpoint {
        OffboardSetpoint {
            attitude: Some(d),
            ..OffboardSetpoint::default()
        }
    }

    #[test]
    fn a_tilted_attitude_is_flown_as_its_acceleration_and_its_yaw() {
        let mut a = offboard_flying(Vec3::new(0.0, 0.0, 5.0));
        let alpha = 10f64.to_radians();
        // Nose down 10 deg facing north, at hover thrust.
        let sp = OffboardSetpoint {
            yaw: Some(FRAC_PI_2),
            ..demand(AttitudeDemand::Thrust(
                Vec3::new(0.0, alpha.sin(), alpha.cos()) * a.p.mpc_thr_hover,
            ))
        };
        a.take_setpoint(0.0, &PhysState::zeros(), sp).unwrap();
        for _ in 0..100 {
            let pos = a.motion.carrot.pos;
            a.move_offboard(0.01, &pos);
        }
        // After the MPC_JERK_MAX ramp the feed-forward is g sin(10 deg)
        // north and g (1 - cos(10 deg)) down.
        let want = Vec3::new(0.0, ONE_G * alpha.sin(), -ONE_G * (1.0 - alpha.cos()));
        let got = a.motion_reference(true).acceleration;
        assert!((got - want).norm() < 1e-9, "{got} vs {want}");
        assert!(a.motion.carrot.vel.y > 1.0, "{}", a.motion.carrot.vel);
        assert_eq!(a.offboard_yaw(), YawDemand::Angle(FRAC_PI_2));
    }

    #[test]
    fn a_rate_stream_starts_from_the_vehicle_and_keeps_its_attitude() {
        let mut a = offboard_flying(Vec3::new(0.0, 0.0, 5.0));
        let mut tilted = PhysState::zeros();
        tilted[idx::PHI] = 0.1;
        tilted[idx::THETA] = -0.05;
        let rates = demand(AttitudeDemand::Rates {
            roll: 0.2,
            pitch: 0.0,
            thrust: 0.5,
        });
        a.take_setpoint(0.0, &tilted, rates).unwrap();
        let held = |a: &Autopilot| a.motion.offboard.and_then(|s| s.held).unwrap();
        assert_eq!(
            held(&a),
            Tilt {
                roll: 0.1,
                pitch: -0.05
            }
        );
        for _ in 0..50 {
            let pos = a.motion.carrot.pos;
            a.move_offboard(0.01, &pos);
        }
        assert!((held(&a).roll - 0.2).abs() < 1e-12, "{:?}", held(&a));
        // The next rate setpoint keeps the held attitude, whatever the vehicle's.
        a.take_setpoint(0.5, &PhysState::zeros(), rates).unwrap();
        assert!((held(&a).roll - 0.2).abs() < 1e-12);
        // Another kind of setpoint ends the stream: the next one starts over.
        a.take_setpoint(0.6, &tilted, OffboardSetpoint::default())
            .unwrap();
        assert_eq!(a.motion.offboard.unwrap().held, None);
        a.take_setpoint(0.7, &PhysState::zeros(), rates).unwrap();
        assert_eq!(held(&a), Tilt::default());
        // So does a mode that does not fly it.
        a.take_setpoint(0.8, &tilted, rates).unwrap();
        a.mode = FlightMode::Hold;
        a.take_setpoint(0.9, &tilted, rates).unwrap();
        assert_eq!(
            held(&a),
            Tilt {
                roll: 0.1,
                pitch: -0.05
            }
        );
    }

    #[test]
    fn thrust_above_hover_lifts_off_and_hover_thrust_does_not() {
        let mut a = offboard_flying(Vec3::zeros());
        a.landed = LandedState::OnGround;
        a.motion.task = Task::Idle;
        let up = Vec3::new(0.0, 0.0, 1.0);
        let x = PhysState::zeros();
        a.take_setpoint(0.0, &x, demand(AttitudeDemand::Thrust(up * 0.5)))
            .unwrap();
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::OnGround);
        a.take_setpoint(0.0, &x, demand(AttitudeDemand::Thrust(up * 0.6)))
            .unwrap();
        a.step_offboard(&Vec3::zeros());
        assert_eq!(a.landed, LandedState::Takeoff);
    }

    #[test]
    fn rates_integrate_the_held_attitude() {
        let t = Tilt::default().advanced(0.5, -0.25, 0.1);
        assert!((t.roll - 0.05).abs() < 1e-15 && (t.pitch + 0.025).abs() < 1e-15);
        // Wrapped: a full turn comes back.
        let t = Tilt::default().advanced(std::f64::consts::TAU, 0.0, 1.0);
        assert!(t.roll.abs() < 1e-12, "{}", t.roll);
    }
}
