//! POSITION and ALTITUDE as PX4 flies them from sticks: MANUAL_CONTROL from
//! the ground (MAVSDK's ManualControl plugin, QGC's virtual joystick), the
//! inputs scaled as PX4's `FlightTaskManualAltitude` / `ManualPosition` do.
//!
//! - Entry needs stick input younger than `COM_RC_LOSS_T` (PX4 refuses
//!   manual modes without manual control, TEMPORARILY_REJECTED); when it
//!   stops for that long in either mode, `NAV_RCL_ACT` acts.
//! - Throttle (zero-centred, -1..1) asks a climb rate: past the `MPC_HOLD_DZ`
//!   deadzone and through the `MPC_Z_MAN_EXPO` curve, scaled by
//!   `MPC_Z_VEL_MAX_UP` / `_DN`; centred, the altitude holds. On the ground a
//!   throttle above 65 % (0.3 zero-centred) lifts off (PX4's `_checkTakeoff`).
//! - Yaw stick: a yaw rate up to `MPC_MAN_Y_MAX` through `MPC_YAW_EXPO`,
//!   positive turning clockwise seen from above, as on a transmitter.
//! - POSITION: pitch and roll ask a horizontal velocity in the heading frame
//!   (forward, right) up to `MPC_VEL_MANUAL` through `MPC_XY_MAN_EXPO`,
//!   reached at the offboard acceleration and jerk limits; centred sticks
//!   brake and the position holds.
//! - ALTITUDE: pitch and roll ask a horizontal acceleration in the heading
//!   frame (PX4: `tan(MPC_MAN_TILT_MAX) g` at full stick), here capped at
//!   `MPC_ACC_HOR`, which this vehicle's LQR flies within its tilt limit;
//!   centred sticks level the vehicle, which drifts on at the speed it has
//!   (the Hummingbird's drag is tiny), as PX4's Altitude mode does.

use super::machine::Autopilot;
use super::motion::Task;
use super::params::LinkLossAction;
use super::types::*;
use super::yaw::YawDemand;
use crate::model::Vec3;

/// Throttle (zero-centred) that lifts off from the ground (PX4
/// `FlightTaskManualAltitude::_checkTakeoff`: above 65 % throttle).
const TAKEOFF_THROTTLE: f64 = 0.3;
/// Counts as in the air this far above the lift-off point, m.
const IN_AIR_HEIGHT: f64 = 0.5;

/// One MANUAL_CONTROL sample as PX4's `manual_control_setpoint` holds it:
/// each axis in [-1, 1].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ManualInput {
    /// Forward (+) / back, MAVLink `x / 1000`.
    pub pitch: f64,
    /// Right (+) / left, MAVLink `y / 1000`.
    pub roll: f64,
    /// Up (+) / down, zero-centred: MAVLink `z / 1000 * 2 - 1`.
    pub throttle: f64,
    /// Clockwise (+) / anticlockwise, MAVLink `r / 1000`.
    pub yaw: f64,
}

/// The last stick input and when it came (sim time, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Sticks {
    pub t: f64,
    pub input: ManualInput,
}

/// PX4's `math::expo_deadzone`: the part of `v` past the deadzone `dz`,
/// rescaled to [-1, 1], then `(1 - e) x + e x^3`.
pub fn expo_deadzone(v: f64, e: f64, dz: f64) -> f64 {
    let v = v.clamp(-1.0, 1.0);
    let x = if v.abs() > dz {
        (v - dz * v.signum()) / (1.0 - dz)
    } else {
        0.0
    };
    (1.0 - e) * x + e * x * x * x
}

impl Autopilot {
    /// Take a stick sample; refused (Denied) unless every axis is finite.
    /// Axes are clamped to [-1, 1].
    pub(super) fn take_manual(&mut self, t: f64, input: ManualInput) -> Result<Accepted, Refusal> {
        let axes = [input.pitch, input.roll, input.throttle, input.yaw];
        if !axes.iter().all(|v| v.is_finite()) {
            return Err(Refusal {
                kind: RefusalKind::Denied,
                reason: "Manual control input not finite".into(),
            });
        }
        let c = |v: f64| v.clamp(-1.0, 1.0);
        let input = ManualInput {
            pitch: c(input.pitch),
            roll: c(input.roll),
            throttle: c(input.throttle),
            yaw: c(input.yaw),
        };
        self.motion.sticks = Some(Sticks { t, input });
        Ok(Accepted { changed: true })
    }

    /// Whether stick input came within `COM_RC_LOSS_T` before `t`.
    pub(super) fn manual_fresh(&self, t: f64) -> bool {
        self.motion
            .sticks
            .is_some_and(|s| t - s.t <= self.p.com_rc_loss_t && t >= s.t - 1e-9)
    }

    /// Switch to POSITION or ALTITUDE: needs fresh stick input.
    pub(super) fn enter_manual(&mut self, t: f64, to: FlightMode) -> Result<Accepted, Refusal> {
        if self.mode == to {
            return Ok(Accepted { changed: false });
        }
        if !self.manual_fresh(t) {
            return self.refused(
                RefusalKind::TemporarilyRejected,
                format!(
                    "{} denied: no manual control input in the last {} s",
                    to.name(),
                    self.p.com_rc_loss_t
                ),
            );
        }
        self.set_mode(to);
        if self.armed && self.in_air() {
            self.motion.task = Task::Manual;
        }
        Ok(Accepted { changed: true })
    }

    /// Lift-off and the in-air transition in a manual mode, armed.
    pub(super) fn step_manual(&mut self, pos: &Vec3) {
        let Some(s) = self.motion.sticks else {
            return;
        };
        if self.landed == LandedState::OnGround && s.input.throttle > TAKEOFF_THROTTLE {
            self.motion.liftoff_z = pos.z;
            self.set_landed(LandedState::Takeoff);
            self.motion.carrot = super::carrot::Carrot::at(*pos);
            self.motion.offboard_accel = Vec3::zeros();
        }
        if self.landed == LandedState::Takeoff && pos.z > self.motion.liftoff_z + IN_AIR_HEIGHT {
            self.set_landed(LandedState::InAir);
        }
        if self.in_air() {
            self.motion.task = Task::Manual;
        }
    }

    /// The climb rate the throttle asks, m/s (module docs).
    fn stick_climb(&self, throttle: f64) -> f64 {
        let z = expo_deadzone(throttle, self.p.mpc_z_man_expo, self.p.mpc_hold_dz);
        if z >= 0.0 {
            z * self.p.mpc_z_vel_max_up
        } else {
            z * self.p.mpc_z_vel_max_dn
        }
    }

    /// Forward/right stick components turned into the local frame by the
    /// heading reference.
    fn heading_frame(&self, forward: f64, right: f64) -> Vec3 {
        let (s, c) = self.motion.yaw.psi.sin_cos();
        // ENU: forward = (cos psi, sin psi), right = (sin psi, -cos psi).
        Vec3::new(forward * c + right * s, forward * s - right * c, 0.0)
    }

    /// Move the reference for the sticks over `dt` (module docs).
    pub(super) fn move_manual(&mut self, dt: f64, pos: &Vec3) {
        let Some(Sticks { input, .. }) = self.motion.sticks else {
            self.follow_velocity(Vec3::zeros(), dt, pos);
            return;
        };
        let climb = self.stick_climb(input.throttle);
        if self.mode == FlightMode::Altitude {
            self.drift_manual(input, climb, dt, pos);
            return;
        }
        let (e, dz) = (self.p.mpc_xy_man_expo, self.p.mpc_hold_dz);
        let mut h = self.heading_frame(
            expo_deadzone(input.pitch, e, dz),
            expo_deadzone(input.roll, e, dz),
        );
        if h.norm() > 1.0 {
            h /= h.norm();
        }
        let mut want = h * self.p.mpc_vel_manual;
        want.z = climb;
        self.follow_velocity(want, dt, pos);
    }

    /// ALTITUDE: the sticks ask an acceleration, the vertical a climb rate.
    fn drift_manual(&mut self, input: ManualInput, climb: f64, dt: f64, pos: &Vec3) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let mut a = self.heading_frame(input.pitch, input.roll);
        if a.norm() > 1.0 {
            a /= a.norm();
        }
        a *= self.p.mpc_acc_hor;
        let p = &self.p;
        let c = &mut self.motion.carrot;
        let dz = climb - c.vel.z;
        let a_z = if dz > 0.0 {
            p.mpc_acc_up_max
        } else {
            p.mpc_acc_down_max
        };
        a.z = dz.clamp(-a_z * dt, a_z * dt) / dt;
        c.vel += a * dt;
        let h = c.vel.xy().norm();
        if h > p.mpc_vel_manual {
            c.vel.x *= p.mpc_vel_manual / h;
            c.vel.y *= p.mpc_vel_manual / h;
        }
        c.pos += c.vel * dt;
        let lead = c.pos - pos;
        if lead.norm() > p.carrot_lead {
            c.pos = pos + lead * (p.carrot_lead / lead.norm());
        }
        self.motion.offboard_accel = a;
    }

    /// What the yaw stick asks of the heading.
    pub(super) fn manual_yaw(&self) -> YawDemand {
        let Some(Sticks { input, .. }) = self.motion.sticks else {
            return YawDemand::Hold;
        };
        let r = expo_deadzone(input.yaw, self.p.mpc_yaw_expo, self.p.mpc_hold_dz);
        if r == 0.0 {
            YawDemand::Hold
        } else {
            // Clockwise stick, clockwise turn: negative in ENU.
            YawDemand::Rate(-r * self.p.mpc_man_y_max.to_radians())
        }
    }

    /// Sticks stopped for `COM_RC_LOSS_T` in a manual mode: `NAV_RCL_ACT`
    /// (PX4 has no "disabled" for manual modes: 0 holds, as 1).
    pub(super) fn manual_lost(&mut self) {
        let airborne = self.armed && self.in_air();
        let act = if airborne {
            self.p.nav_rcl_act
        } else {
            LinkLossAction::Hold
        };
        let what = match act {
            LinkLossAction::Disabled | LinkLossAction::Hold => "holding",
            LinkLossAction::ReturnToLaunch => "returning to launch",
            LinkLossAction::Land => "landing",
            LinkLossAction::Disarm => "disarming",
        };
        self.emit(
            EventKind::Failsafe(Failsafe::ManualControlLost),
            Severity::Critical,
            format!(
                "Manual control lost for {} s: {what} (NAV_RCL_ACT {})",
                self.p.com_rc_loss_t,
                self.p.nav_rcl_act.px4()
            ),
        );
        match act {
            LinkLossAction::Disabled | LinkLossAction::Hold => self.failsafe_mode(FlightMode::Hold),
            LinkLossAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
            LinkLossAction::Land => self.failsafe_mode(FlightMode::Land),
            LinkLossAction::Disarm => {
                self.disarm("manual control lost", Severity::Critical);
                self.set_mode(FlightMode::Hold);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sticks(pitch: f64, roll: f64, throttle: f64, yaw: f64) -> ManualInput {
        ManualInput {
            pitch,
            roll,
            throttle,
            yaw,
        }
    }

    fn flying_at(p: Vec3, mode: FlightMode) -> Autopilot {
        let mut a = crate::autopilot::motion::tests::flying_at(p);
        a.take_manual(0.0, sticks(0.0, 0.0, 0.0, 0.0)).unwrap();
        a.mode = mode;
        a.motion.task = Task::Manual;
        a
    }

    #[test]
    fn expo_deadzone_is_px4_s_curve() {
        // Hand values of (1 - e) x + e x^3 after the deadzone (e 0.6, dz 0.1).
        assert_eq!(expo_deadzone(0.05, 0.6, 0.1), 0.0);
        assert_eq!(expo_deadzone(-0.1, 0.6, 0.1), 0.0);
        assert!((expo_deadzone(1.0, 0.6, 0.1) - 1.0).abs() < 1e-15);
        assert!((expo_deadzone(-2.0, 0.6, 0.1) + 1.0).abs() < 1e-15);
        // v = 0.55: x = 0.5, 0.4 * 0.5 + 0.6 * 0.125 = 0.275.
        assert!((expo_deadzone(0.55, 0.6, 0.1) - 0.275).abs() < 1e-12);
        assert!((expo_deadzone(-0.55, 0.6, 0.1) + 0.275).abs() < 1e-12);
        // No expo, no deadzone: the identity.
        assert_eq!(expo_deadzone(0.3, 0.0, 0.0), 0.3);
    }

    #[test]
    fn entry_needs_fresh_sticks_and_loss_takes_nav_rcl_act() {
        let mut a = crate::autopilot::motion::tests::flying_at(Vec3::new(0.0, 0.0, 5.0));
        a.mode = FlightMode::Hold;
        let r = a.enter_manual(0.0, FlightMode::Position).unwrap_err();
        assert_eq!(r.kind, RefusalKind::TemporarilyRejected);
        assert!(r.reason.contains("manual control"), "{}", r.reason);
        a.take_manual(1.0, sticks(0.0, 0.0, 0.0, 0.0)).unwrap();
        a.enter_manual(1.2, FlightMode::Position).unwrap();
        assert_eq!(
            (a.mode, a.motion.task),
            (FlightMode::Position, Task::Manual)
        );
        assert!(a.manual_fresh(1.0 + a.p.com_rc_loss_t));
        assert!(!a.manual_fresh(1.01 + a.p.com_rc_loss_t));
        for (act, mode, armed) in [
            (LinkLossAction::ReturnToLaunch, FlightMode::Rtl, true),
            (LinkLossAction::Land, FlightMode::Land, true),
            (LinkLossAction::Hold, FlightMode::Hold, true),
            (LinkLossAction::Disarm, FlightMode::Hold, false),
        ] {
            let mut b = flying_at(Vec3::new(0.0, 0.0, 5.0), FlightMode::Altitude);
            b.p.nav_rcl_act = act;
            b.manual_lost();
            assert_eq!((b.mode, b.armed), (mode, armed), "{act:?}");
        }
        let bad = sticks(f64::NAN, 0.0, 0.0, 0.0);
        assert_eq!(
            a.take_manual(2.0, bad).unwrap_err().kind,
            RefusalKind::Denied
        );
    }

    #[test]
    fn position_sticks_ask_a_velocity_in_the_heading_frame_and_centred_holds() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0), FlightMode::Position);
        // Facing north (ENU yaw pi/2): full forward stick flies north.
        a.motion.yaw.psi = std::f64::consts::FRAC_PI_2;
        a.take_manual(0.0, sticks(1.0, 0.0, 0.0, 0.0)).unwrap();
        let mut pos = a.motion.carrot.pos;
        for _ in 0..2000 {
            a.move_manual(0.01, &pos);
            pos = a.motion.carrot.pos;
        }
        let v = a.motion.carrot.vel;
        assert!((v.y - a.p.mpc_vel_manual).abs() < 1e-6, "{v}");
        assert!(v.x.abs() < 1e-9 && v.z.abs() < 1e-9, "{v}");
        // Right stick while facing north: east.
        a.take_manual(0.0, sticks(0.0, 1.0, 0.0, 0.0)).unwrap();
        for _ in 0..2000 {
            a.move_manual(0.01, &pos);
            pos = a.motion.carrot.pos;
        }
        let v = a.motion.carrot.vel;
        assert!(
            (v.x - a.p.mpc_vel_manual).abs() < 1e-6 && v.y.abs() < 1e-6,
            "{v}"
        );
        // Centred: brakes to a stop, then the point stays.
        a.take_manual(0.0, sticks(0.05, -0.05, 0.02, 0.0)).unwrap();
        for _ in 0..2000 {
            a.move_manual(0.01, &pos);
            pos = a.motion.carrot.pos;
        }
        let held = a.motion.carrot.pos;
        for _ in 0..100 {
            a.move_manual(0.01, &pos);
        }
        assert!(a.motion.carrot.vel.norm() < 1e-9);
        assert!((a.motion.carrot.pos - held).norm() < 1e-9);
    }

    #[test]
    fn throttle_climbs_lifts_off_and_yaw_stick_turns_clockwise() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0), FlightMode::Position);
        a.take_manual(0.0, sticks(0.0, 0.0, 1.0, 1.0)).unwrap();
        assert_eq!(a.stick_climb(1.0), a.p.mpc_z_vel_max_up);
        assert_eq!(a.stick_climb(-1.0), -a.p.mpc_z_vel_max_dn);
        assert_eq!(a.stick_climb(0.08), 0.0);
        assert_eq!(
            a.manual_yaw(),
            YawDemand::Rate(-a.p.mpc_man_y_max.to_radians())
        );
        let mut g = crate::autopilot::motion::tests::flying_at(Vec3::zeros());
        g.landed = LandedState::OnGround;
        g.motion.task = Task::Idle;
        g.mode = FlightMode::Position;
        g.take_manual(0.0, sticks(0.0, 0.0, 0.2, 0.0)).unwrap();
        g.step_manual(&Vec3::zeros());
        assert_eq!(g.landed, LandedState::OnGround);
        g.take_manual(0.0, sticks(0.0, 0.0, 0.5, 0.0)).unwrap();
        g.step_manual(&Vec3::zeros());
        assert_eq!(
            (g.landed, g.motion.task),
            (LandedState::Takeoff, Task::Manual)
        );
    }

    #[test]
    fn altitude_sticks_accelerate_and_centred_drifts_on() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 5.0), FlightMode::Altitude);
        a.motion.yaw.psi = 0.0; // facing east
        a.take_manual(0.0, sticks(1.0, 0.0, 0.0, 0.0)).unwrap();
        let mut pos = a.motion.carrot.pos;
        for _ in 0..100 {
            a.move_manual(0.01, &pos);
            pos = a.motion.carrot.pos;
        }
        // One second at MPC_ACC_HOR eastward.
        let v = a.motion.carrot.vel;
        assert!(
            (v.x - a.p.mpc_acc_hor).abs() < 1e-9 && v.y.abs() < 1e-12,
            "{v}"
        );
        a.take_manual(0.0, sticks(0.0, 0.0, 0.0, 0.0)).unwrap();
        for _ in 0..100 {
            a.move_manual(0.01, &pos);
            pos = a.motion.carrot.pos;
        }
        assert!((a.motion.carrot.vel.x - v.x).abs() < 1e-12, "drifts on");
    }
}
