//! What the flight thread hands the engine: the motor-gated controller
//! ([`MotorGate`]), a held reference and a wall-clock stopwatch.

use crate::autopilot::gate::MotorGate;
use crate::autopilot::Reference;
use crate::control::coregulated::CoRegulated;
use crate::control::gains::GainSourceKind;
use crate::control::physical::FixedRateDlqr;
use crate::guidance::ReferenceSource;
use crate::model::{idx, CyberParams, Params, PhysState};
use crate::sim::Stopwatch;
use std::time::Instant;

/// The flight controller behind the motor gate: co-regulation at the rate
/// reference `rate_ref` (Hz, fixed-rate flag), plus the fixed-rate DLQR at it
/// when the flag is set.
pub(super) fn gated_controller(
    params: &Params,
    cyber: &CyberParams,
    rate_ref: (f64, bool),
) -> anyhow::Result<MotorGate> {
    let coreg = CoRegulated::new(params, cyber, rate_ref.0, GainSourceKind::Schedule)?;
    let mut ctl = MotorGate::new(coreg, params.vehicle.mass * params.vehicle.gravity);
    if rate_ref.1 {
        ctl.set_dlqr(rate_ref.0, FixedRateDlqr::design(params, 1.0 / rate_ref.0)?);
        ctl.use_fixed_rate(true);
    }
    Ok(ctl)
}

/// The vehicle at rest on the ground at the origin, facing north (ENU yaw
/// pi/2), as a PX4 SITL vehicle boots: clients written for PX4 (MAVSDK's
/// body-frame examples) assume a northward start.
pub(super) fn boot_state() -> PhysState {
    let mut x = PhysState::zeros();
    x[idx::PSI] = std::f64::consts::FRAC_PI_2;
    x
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
