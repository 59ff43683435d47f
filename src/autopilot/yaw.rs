//! The heading reference: what yaw the vehicle holds, and how it turns to a
//! commanded one. The thesis controller regulates `psi` to zero (its linear
//! model is taken at hover with `psi = 0`, thesis eq. 3.2); the motor gate
//! flies it in the frame turned by the reference heading
//! ([`super::gate::MotorGate::set_yaw`]), so any heading is "zero" there.
//!
//! - On the ground with the motors off the reference follows the vehicle's
//!   heading, so that a take-off starts from the heading it has.
//! - In the air it holds, unless a mode commands a heading: an angle is
//!   approached at `MPC_YAWRAUTO_MAX` (PX4's limit for auto yaw), a rate is
//!   flown at most at `MC_YAWRATE_MAX`.

use super::machine::Autopilot;
use super::types::YawReference;
use crate::model::{idx, PhysState};

/// `a` wrapped to `(-pi, pi]`, rad.
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut w = a.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

/// What a mode asks of the heading over the next instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum YawDemand {
    /// Keep the heading.
    Hold,
    /// Turn to this yaw, rad (ENU).
    Angle(f64),
    /// Turn at this rate, rad/s (counter-clockwise positive).
    Rate(f64),
}

/// Headings within this of the reference count as the same, rad: on the
/// ground the reference follows the vehicle only beyond it, so that the
/// controller's `psi_ref = 0` stays exactly zero for a vehicle that never
/// turned.
const FOLLOW_TOLERANCE: f64 = 1e-6;

impl Autopilot {
    /// Advance the heading reference over `dt` seconds (module docs):
    /// `flying` says whether the motors fly; `demand` is the mode's.
    pub(super) fn step_yaw(&mut self, dt: f64, x: &PhysState, flying: bool, demand: YawDemand) {
        let y = &mut self.motion.yaw;
        if !flying {
            let psi = x[idx::PSI];
            if psi.is_finite() && wrap_pi(psi - y.psi).abs() > FOLLOW_TOLERANCE {
                y.psi = wrap_pi(psi);
            }
            y.rate = 0.0;
            return;
        }
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        match demand {
            YawDemand::Hold => y.rate = 0.0,
            YawDemand::Angle(target) => {
                let max = self.p.mpc_yawrauto_max.to_radians() * dt;
                let step = wrap_pi(target - y.psi).clamp(-max, max);
                y.rate = if dt > 0.0 { step / dt } else { 0.0 };
                y.psi = wrap_pi(y.psi + step);
            }
            YawDemand::Rate(r) => {
                let max = self.p.mc_yawrate_max.to_radians();
                let r = r.clamp(-max, max);
                y.rate = r;
                y.psi = wrap_pi(y.psi + r * dt);
            }
        }
    }

    /// The heading reference in force.
    pub fn yaw_reference(&self) -> YawReference {
        self.motion.yaw
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;
    use crate::model::Vec3;

    fn ap() -> Autopilot {
        Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap()
    }

    #[test]
    fn wrap_pi_maps_into_the_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap_pi(0.25), 0.25);
    }

    #[test]
    fn an_angle_is_approached_at_the_auto_yaw_rate_the_short_way() {
        let mut a = ap();
        let x = PhysState::zeros();
        let rate = a.p.mpc_yawrauto_max.to_radians();
        // From 0 to -100 deg (the short way is clockwise).
        let target = (-100f64).to_radians();
        a.step_yaw(0.5, &x, true, YawDemand::Angle(target));
        assert!((a.motion.yaw.psi + 0.5 * rate).abs() < 1e-12);
        assert!((a.motion.yaw.rate + rate).abs() < 1e-12);
        for _ in 0..100 {
            a.step_yaw(0.1, &x, true, YawDemand::Angle(target));
        }
        assert!((a.motion.yaw.psi - target).abs() < 1e-12);
        assert_eq!(a.motion.yaw.rate, 0.0);
    }

    #[test]
    fn a_rate_is_flown_up_to_its_limit_and_the_ground_follows_the_vehicle() {
        let mut a = ap();
        let mut x = PhysState::zeros();
        a.step_yaw(1.0, &x, true, YawDemand::Rate(100.0));
        let max = a.p.mc_yawrate_max.to_radians();
        assert!((a.motion.yaw.rate - max).abs() < 1e-12);
        // Motors off: the reference takes the vehicle's heading.
        x[idx::PSI] = 0.3;
        a.step_yaw(0.1, &x, false, YawDemand::Rate(1.0));
        assert_eq!(
            a.motion.yaw,
            YawReference {
                psi: 0.3,
                rate: 0.0
            }
        );
        // A vehicle that never turned keeps an exactly zero reference.
        let mut b = ap();
        x[idx::PSI] = 1e-9;
        b.step_yaw(0.1, &x, false, YawDemand::Hold);
        assert_eq!(b.motion.yaw.psi, 0.0);
    }
}
