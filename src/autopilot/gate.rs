//! The motor gate between the autopilot and the flight controller: while the
//! autopilot says [`MotorCommand::Off`] (disarmed, or armed and idle on the
//! ground) the vehicle gets zero thrust instead of the controller's input,
//! the controller's position integrators are reset and its `applied` step is
//! skipped (integrating the position error of a vehicle resting on the ground
//! would wind up). The flight thread and the closed-loop autopilot tests fly
//! through this one type.

use super::types::MotorCommand;
use crate::control::coregulated::CoRegulated;
use crate::control::physical::FixedRateDlqr;
use crate::guidance::Reference;
use crate::model::rotors::Actuation;
use crate::model::{Input, PhysState, Vec3};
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

    /// Zero every controller's position integrators.
    pub fn reset_integrators(&mut self) {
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
            self.active().applied(a, x, r, period);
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
