//! What the flight thread hands the engine: the motor-gated controller, a
//! held reference and a wall-clock stopwatch.

use crate::autopilot::{MotorCommand, Reference};
use crate::control::coregulated::CoRegulated;
use crate::control::physical::FixedRateDlqr;
use crate::guidance::ReferenceSource;
use crate::model::rotors::Actuation;
use crate::model::{Input, PhysState, Vec3};
use crate::sim::{Command as CtlCommand, ControlCounters, Controller, Stopwatch};
use std::time::Instant;

/// The controller in force, or zero thrust while the motors are off
/// (integrators reset, `applied` skipped), as `autopilot` asks of the
/// flight thread.
pub(super) struct Gated {
    pub(super) coreg: Box<CoRegulated>,
    pub(super) dlqr: Option<(f64, Box<FixedRateDlqr>)>,
    pub(super) fixed: bool,
    pub(super) motors: MotorCommand,
    pub(super) hover: f64,
}

impl Gated {
    pub(super) fn active(&mut self) -> &mut dyn Controller {
        match (&mut self.dlqr, self.fixed) {
            (Some((_, d)), true) => d.as_mut(),
            _ => self.coreg.as_mut(),
        }
    }
    pub(super) fn integrator(&self) -> Vec3 {
        match (&self.dlqr, self.fixed) {
            (Some((_, d)), true) => d.law.integrator,
            _ => self.coreg.law.integrator,
        }
    }
    pub(super) fn reset_integrators(&mut self) {
        self.coreg.law.integrator = Vec3::zeros();
        if let Some((_, d)) = &mut self.dlqr {
            d.law.integrator = Vec3::zeros();
        }
    }
}

impl Controller for Gated {
    fn command(&mut self, t: f64, x: &PhysState, r: &Reference) -> CtlCommand {
        match self.motors {
            MotorCommand::Flying => self.active().command(t, x, r),
            MotorCommand::Off => {
                self.reset_integrators();
                let period = match (&self.dlqr, self.fixed) {
                    (Some((hz, _)), true) => 1.0 / hz,
                    // On the ground the co-regulated task idles at 50 Hz.
                    _ => 0.02,
                };
                CtlCommand {
                    input: Input::new(0.0, 0.0, 0.0, -self.hover),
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
        ControlCounters::default()
    }
    fn label(&self) -> String {
        "gated".into()
    }
}

pub(super) struct Held(pub(super) Reference);

impl ReferenceSource for Held {
    fn at(&mut self, _t: f64, _x: &PhysState) -> Reference {
        self.0
    }
}

pub(super) struct Clock(pub(super) Instant);

impl Stopwatch for Clock {
    fn start(&mut self) {
        self.0 = Instant::now();
    }
    fn stop(&mut self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}
