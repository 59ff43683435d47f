//! The physical controller: DLQR state feedback on the 15-state augmented
//! model (thesis eq. 3.3-3.4) with position-error integrators and anti-windup.
//!
//! Control law (DESIGN.md section 3):
//! `u[k] = -K (X_aug[k] - X_aug,ref[k])`, `X_aug = (X_p, x_I)`,
//! `X_aug,ref = (p_ref, 0, ..., 0)`, and the integrators
//! `x_I[k+1] = x_I[k] + T_d[k] (p[k] - p_ref[k])`.
//! Anti-windup by conditional integration: while the actuators saturate, the
//! integrators hold their value, so they cannot wind up against a limit.

use super::discretize::zoh;
use super::riccati::solve_dare;
use super::{ControlError, Gain, LqrCost};
use crate::guidance::Reference;
use crate::model::linear::augmented_model;
use crate::model::rotors::Actuation;
use crate::model::{Input, Params, PhysState, Vec3};
use crate::sim::{Command, ControlCounters, Controller};
use nalgebra::SVector;

/// The state-feedback law with its integrators: shared by the fixed-rate and
/// the co-regulated controllers.
#[derive(Debug, Clone)]
pub struct FeedbackLaw {
    /// Position-error integrators, m s.
    pub integrator: Vec3,
    /// Hold the integrators while saturated.
    pub anti_windup: bool,
}

impl Default for FeedbackLaw {
    fn default() -> Self {
        FeedbackLaw {
            integrator: Vec3::zeros(),
            anti_windup: true,
        }
    }
}

impl FeedbackLaw {
    /// Augmented error `X_aug - X_aug,ref`. The reference velocity enters the
    /// velocity error (zero in waypoint modes).
    pub fn error(&self, x: &PhysState, r: &Reference) -> SVector<f64, 15> {
        let mut e = SVector::<f64, 15>::zeros();
        for i in 0..12 {
            e[i] = x[i];
        }
        for i in 0..3 {
            e[i] -= r.position[i];
            e[6 + i] -= r.velocity[i];
            e[12 + i] = self.integrator[i];
        }
        e
    }

    /// `u = -K e`.
    pub fn input(&self, k: &Gain, x: &PhysState, r: &Reference) -> Input {
        -(k * self.error(x, r))
    }

    /// Advance the integrators over a hold of `period` seconds.
    pub fn integrate(&mut self, actuation: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        if self.anti_windup && actuation.saturated {
            return;
        }
        for i in 0..3 {
            self.integrator[i] += period * (x[i] - r.position[i]);
        }
    }
}

/// Fixed-rate DLQR: one gain, designed once at the period it runs at.
#[derive(Debug, Clone)]
pub struct FixedRateDlqr {
    pub period: f64,
    pub gain: Gain,
    /// Relative residual of the DARE solution behind `gain`.
    pub riccati_residual: f64,
    pub law: FeedbackLaw,
    counters: ControlCounters,
}

impl FixedRateDlqr {
    /// Design the DLQR at `period` seconds for the vehicle in `params`.
    pub fn design(params: &Params, period: f64) -> Result<Self, ControlError> {
        let (a, b) = augmented_model(&params.vehicle);
        let model = zoh(&a, &b, period)?;
        let cost = LqrCost::from_weights(&params.lqr);
        let sol = solve_dare(&model, &cost)?;
        Ok(FixedRateDlqr {
            period,
            gain: sol.k,
            riccati_residual: sol.residual,
            law: FeedbackLaw::default(),
            counters: ControlCounters {
                dare_solves: 1,
                discretisations: 1,
                ..Default::default()
            },
        })
    }
}

impl Controller for FixedRateDlqr {
    fn command(&mut self, _t: f64, x: &PhysState, r: &Reference) -> Command {
        self.counters.evaluations += 1;
        Command {
            input: self.law.input(&self.gain, x, r),
            period: self.period,
            rate_input: 0.0,
            rate_ref: 1.0 / self.period,
        }
    }

    fn applied(&mut self, actuation: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        self.law.integrate(actuation, x, r, period);
    }

    fn counters(&self) -> ControlCounters {
        self.counters
    }

    fn label(&self) -> String {
        format!("dlqr@{}Hz", fmt_rate(1.0 / self.period))
    }
}

/// A rate in Hz without trailing zeros (`50`, `0.5`, `1000`).
pub fn fmt_rate(hz: f64) -> String {
    let s = format!("{hz:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
