//! The motor gate between the autopilot and the flight controller: while the
//! autopilot says [`MotorCommand::Off`] (disarmed, or armed and idle on the
//! ground) the vehicle gets zero thrust instead of the controller's input,
//! the controller's position integrators are reset and its `applied` step is
//! skipped (integrating the position error of a vehicle resting on the ground
//! would wind up). The flight thread and the closed-loop autopilot tests fly
//! through this one type.
//!
//! # Heading
//! The thesis controller regulates `psi` to zero (its hover model, eq. 3.2,
//! is taken at `psi = 0`). To hold another heading `psi_r` (with rate
//! `r_r`), the gate hands the controller the state and reference seen from
//! the world frame turned by `psi_r` about the vertical: positions,
//! velocities and the reference vectors rotated by `-psi_r`, the yaw
//! `psi - psi_r` (wrapped), its rate `psi_dot - r_r`; roll, pitch and their
//! rates are unchanged (the ZYX Euler angles in the turned frame are
//! `(phi, theta, psi - psi_r)` exactly, and gravity is vertical in both).
//! The controller's inputs (collective thrust, body torques) need no
//! change. Its position integrators live in the turned frame, so they are
//! turned with it when `psi_r` moves. At `psi_r = r_r = 0` the state passes
//! through untouched, bit for bit.

use super::types::{MotorCommand, YawReference};
use super::yaw::wrap_pi;
use crate::control::coregulated::CoRegulated;
use crate::control::physical::FixedRateDlqr;
use crate::guidance::Reference;
use crate::model::rotors::Actuation;
use crate::model::{idx, Input, PhysState, Vec3};
use crate::sim::{Command, ControlCounters, Controller};

/// Control rate of the idle task while the motors are off under
/// co-regulation, Hz (the fixed-rate DLQR idles at its own rate).
pub const IDLE_RATE_HZ: f64 = 50.0;

/// A motor-gated controller: co-regulation (thesis Chapter 4) and,
/// optionally, a fixed-rate DLQR (thesis Chapter 3), one of them in force,
/// behind the autopilot's motor command (module docs). Switching between
/// them hands the position integrators over, so a rate-mode change in flight
/// does not kick the vehicle.
pub struct MotorGate {
    coreg: Box<CoRegulated>,
    dlqr: Option<(f64, Box<FixedRateDlqr>)>,
    fixed_rate: bool,
    /// What the motors do over the next hold (set from each autopilot update).
    pub motors: MotorCommand,
    /// Hover thrust `m g`, N: the thrust deviation `N = -m g` is zero thrust.
    pub hover_thrust: f64,
    /// The heading to hold (module docs).
    yaw: YawReference,
    /// The heading of the frame the integrators are in, rad.
    integrator_psi: f64,
}

/// `v` seen from the frame turned by `psi` about the vertical.
fn turned(v: &Vec3, psi: f64) -> Vec3 {
    let (s, c) = psi.sin_cos();
    Vec3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

impl MotorGate {
    /// Gate a co-regulated controller; the motors start off.
    pub fn new(coreg: CoRegulated, hover_thrust: f64) -> Self {
        MotorGate {
            coreg: Box::new(coreg),
            dlqr: None,
            fixed_rate: false,
            motors: MotorCommand::Off,
            hover_thrust,
            yaw: YawReference::default(),
            integrator_psi: 0.0,
        }
    }

    /// Whether the fixed-rate DLQR is in force (else co-regulation).
    pub fn is_fixed_rate(&self) -> bool {
        self.fixed_rate && self.dlqr.is_some()
    }

    /// The co-regulated controller (in force or not).
    pub fn coregulated(&self) -> &CoRegulated {
        &self.coreg
    }

    /// The co-regulated controller, to change its rate reference or gains.
    pub fn coregulated_mut(&mut self) -> &mut CoRegulated {
        &mut self.coreg
    }

    /// The fixed-rate DLQR and its rate, Hz, if there is one.
    pub fn dlqr(&self) -> Option<(f64, &FixedRateDlqr)> {
        self.dlqr.as_ref().map(|(hz, d)| (*hz, d.as_ref()))
    }

    /// Replace (or add) the fixed-rate DLQR at `hz`, keeping the integrators.
    pub fn set_dlqr(&mut self, hz: f64, mut d: FixedRateDlqr) {
        d.law.integrator = self.integrator();
        self.dlqr = Some((hz, Box::new(d)));
    }

    /// Put the fixed-rate DLQR (true; only if one was set) or co-regulation
    /// (false) in force; the new controller takes over the integrators.
    pub fn use_fixed_rate(&mut self, fixed: bool) {
        let integ = self.integrator();
        self.fixed_rate = fixed;
        self.set_integrator(integ);
    }

    fn active(&mut self) -> &mut dyn Controller {
        match &mut self.dlqr {
            Some((_, d)) if self.fixed_rate => d.as_mut(),
            _ => self.coreg.as_mut(),
        }
    }

    /// The position integrators of the controller in force, m s.
    pub fn integrator(&self) -> Vec3 {
        match &self.dlqr {
            Some((_, d)) if self.fixed_rate => d.law.integrator,
            _ => self.coreg.law.integrator,
        }
    }

    fn set_integrator(&mut self, v: Vec3) {
        match &mut self.dlqr {
            Some((_, d)) if self.fixed_rate => d.law.integrator = v,
            _ => self.coreg.law.integrator = v,
        }
    }

    /// Hold heading `yaw` from the next command on (module docs).
    pub fn set_yaw(&mut self, yaw: YawReference) {
        if yaw.psi.is_finite() && yaw.rate.is_finite() {
            self.yaw = yaw;
        }
    }

    /// The heading held.
    pub fn yaw(&self) -> YawReference {
        self.yaw
    }

    /// Whether the controller must fly in a turned frame.
    fn turning(&self) -> bool {
        self.yaw.psi != 0.0 || self.yaw.rate != 0.0 || self.integrator_psi != 0.0
    }

    /// State and reference as the controller sees them (module docs); the
    /// integrators are turned to the heading first.
    fn in_heading_frame(&mut self, x: &PhysState, r: &Reference) -> (PhysState, Reference) {
        let psi = self.yaw.psi;
        if psi != self.integrator_psi {
            let i = self.integrator();
            self.set_integrator(turned(&i, psi - self.integrator_psi));
            self.integrator_psi = psi;
        }
        let mut xt = *x;
        let p = turned(&Vec3::new(x[idx::X], x[idx::Y], x[idx::Z]), psi);
        let v = turned(&Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]), psi);
        for i in 0..3 {
            xt[idx::X + i] = p[i];
            xt[idx::VX + i] = v[i];
        }
        xt[idx::PSI] = wrap_pi(x[idx::PSI] - psi);
        xt[idx::PSI_DOT] = x[idx::PSI_DOT] - self.yaw.rate;
        let rt = Reference {
            position: turned(&r.position, psi),
            velocity: turned(&r.velocity, psi),
            acceleration: turned(&r.acceleration, psi),
            leg_start: turned(&r.leg_start, psi),
            ..*r
        };
        (xt, rt)
    }

    /// Zero every controller's position integrators.
    pub fn reset_integrators(&mut self) {
        self.integrator_psi = self.yaw.psi;
        self.coreg.law.integrator = Vec3::zeros();
        if let Some((_, d)) = &mut self.dlqr {
            d.law.integrator = Vec3::zeros();
        }
    }

    /// The hold while the motors are off, s.
    fn idle_period(&self) -> f64 {
        match &self.dlqr {
            Some((hz, _)) if self.fixed_rate => 1.0 / hz,
            _ => 1.0 / IDLE_RATE_HZ,
        }
    }
}

impl Controller for MotorGate {
    fn command(&mut self, t: f64, x: &PhysState, r: &Reference) -> Command {
        match self.motors {
            MotorCommand::Flying if self.turning() => {
                let (xt, rt) = self.in_heading_frame(x, r);
                self.active().command(t, &xt, &rt)
            }
            MotorCommand::Flying => self.active().command(t, x, r),
            MotorCommand::Off => {
                self.reset_integrators();
                let period = self.idle_period();
                Command {
                    input: Input::new(0.0, 0.0, 0.0, -self.hover_thrust),
                    period,
                    rate_input: 0.0,
                    rate_ref: 1.0 / period,
                }
            }
        }
    }

    fn applied(&mut self, a: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        if self.motors == MotorCommand::Flying {
            if self.turning() {
                let (xt, rt) = self.in_heading_frame(x, r);
                self.active().applied(a, &xt, &rt, period);
            } else {
                self.active().applied(a, x, r, period);
            }
        }
    }

    fn counters(&self) -> ControlCounters {
        match &self.dlqr {
            Some((_, d)) if self.fixed_rate => d.counters(),
            _ => self.coreg.counters(),
        }
    }

    fn label(&self) -> String {
        match &self.dlqr {
            Some((_, d)) if self.fixed_rate => format!("gated {}", d.label()),
            _ => format!("gated {}", self.coreg.label()),
        }
    }
}
