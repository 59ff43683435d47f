//! The physical controller: DLQR state feedback on the 15-state augmented
//! model (thesis eq. 3.3-3.4) with position-error integrators and anti-windup.
//!
//! Control law (thesis 3.2, with the integral states of 4.1):
//! `u[k] = -K (X_aug[k] - X_aug,ref[k])`, `X_aug = (X_p, x_I)`,
//! `X_aug,ref = (p_ref, 0, ..., 0)`, and the integrators
//! `x_I[k+1] = x_I[k] + T_d[k] (p[k] - p_ref[k])`.
//! Anti-windup by conditional integration: while the actuators saturate, the
//! integrators hold their value, so they cannot wind up against a limit.
//!
//! # Acceleration feed-forward (trajectory tracking, thesis 5.5.2)
//!
//! A moving reference (the Chapter 5 LSPB trajectory) has a velocity and an
//! acceleration. The thesis notes (5.5.2) that a position-only reference
//! fights such a trajectory. The linear hover model (thesis eq. 3.2) reads
//! `xddot = g theta - Dx/m xdot`, `yddot = -g phi - Dy/m ydot`,
//! `zddot = N/m - Dz/m zdot`, angle accelerations `tau / I`. A reference
//! `X_ref(t)` is a solution of the augmented model (eq. 3.3),
//! `Xdot_ref = A X_ref + B u_ff`, if (neglecting the drag terms)
//!
//! - `p_ref`, `v_ref = pdot_ref` from the trajectory, `a_ref = vdot_ref`;
//! - `theta_ref = a_x / g`, `phi_ref = -a_y / g` (rows 7, 8 of eq. 3.2),
//!   `psi_ref = 0`, angle rates zero (LSPB acceleration is piecewise constant,
//!   so the reference angles are constant on every segment);
//! - `u_ff = (0, 0, 0, N_ff)` with `N_ff = m a_z` (row 9), no torques;
//! - integrator reference 0.
//!
//! The Chapter 5 blends run at up to 0.8 g per axis, where these first-order
//! values are far off (two axes at 7.85 m/s^2 need 2.6 N more thrust to hold
//! altitude, which `N_ff = m a_z` does not give, and the tilt is 0.9 rad, not
//! the 1.1 rad the linear map adds up to). [`HoverFeedforward::of`] therefore
//! computes the reference attitude from the nonlinear translational dynamics
//! (eq. 3.1) and the thrust feed-forward as the projection of the needed
//! force on the body axis the vehicle has: the same structure, equal to the
//! values above to first order in `|a| / g` (exactly `m a_z` at hover
//! attitude). The gain stays the hover DLQR of eq. 3.4.
//!
//! Then the error `e = X_aug - X_aug,ref` obeys `edot = A e + B (u - u_ff)`
//! (eq. 3.3 minus the reference's own equation), and the DLQR designed for
//! eq. 3.3-3.4 stabilises it with `u = u_ff - K e`: the law used here. Under
//! a zero-order hold the same holds exactly between control instants on every
//! constant-acceleration segment, since `u_ff` is constant there.
//!
//! The drag terms `Dx/m v_x` (0.0146 1/s for the Hummingbird, 0.004 rad of
//! tilt at 3 m/s) are left to the integrators, so that with zero reference
//! acceleration the law is bit-identical to the position/velocity law of
//! the waypoint modes and of the autopilot's carrot (regression-tested).

use super::discretize::zoh;
use super::riccati::solve_dare;
use super::{ControlError, Gain, LqrCost};
use crate::guidance::Reference;
use crate::model::linear::augmented_model;
use crate::model::rotors::Actuation;
use crate::model::{Input, Params, PhysState, Vec3, VehicleParams};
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
    /// Feed the integrators back (`LqrWeights::integral_feedback`); when
    /// `false` their entries of the error are 0, so `K` acts on the
    /// physical error alone.
    pub integral_feedback: bool,
    /// Acceleration feed-forward of the module docs; `None` ignores the
    /// reference acceleration (the law before trajectory tracking). Boxed to
    /// keep the controllers small (they are moved by value in enums).
    pub feedforward: Option<Box<HoverFeedforward>>,
}

/// The vehicle constants of the acceleration feed-forward (module docs): a
/// desired acceleration `a` maps to a reference attitude and thrust. To first
/// order in `a` these are the hover values `theta_ref = a_x / g`,
/// `phi_ref = -a_y / g`, `N_ff = m a_z` (thesis eq. 3.2); [`Self::of`] uses
/// the exact inversion of the translational dynamics (eq. 3.1, drag aside).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverFeedforward {
    /// Vehicle mass, kg.
    pub mass: f64,
    /// Gravity, m/s^2.
    pub gravity: f64,
}

impl HoverFeedforward {
    pub fn from_vehicle(p: &VehicleParams) -> Self {
        HoverFeedforward {
            mass: p.mass,
            gravity: p.gravity,
        }
    }

    /// `(phi_ref, theta_ref, N_ff)` for a desired acceleration `a` at state
    /// `x`, rad, rad, N: the specific thrust `f = a + g e3` must point along
    /// the body z axis, which for `psi = 0` is `(sin(theta) cos(phi),
    /// -sin(phi), cos(theta) cos(phi))` (eq. 3.1 with `R = Rz Ry Rx`), so
    /// `phi_ref = asin(-f_y / |f|)` and `theta_ref = atan2(f_x, f_z)`. The
    /// rotors push along the body z axis `b3(x)` the vehicle HAS, not the one
    /// it should have, so the thrust feed-forward is the part of `m f` along
    /// it: `N_ff = m f . b3(x) - m g` (while the attitude lags a jump of the
    /// reference, the full `m |f|` would mostly lift the vehicle). At hover
    /// attitude `b3 = e3` and `N_ff = m a_z` exactly; for small `a` the angles
    /// are the hover values `-a_y / g`, `a_x / g` (errors of second order in
    /// `|a| / g`).
    pub fn of(&self, a: &Vec3, x: &PhysState) -> (f64, f64, f64) {
        let g = self.gravity;
        let f = Vec3::new(a[0], a[1], a[2] + g);
        let n = f.norm();
        let (phi, theta) = if n > 0.0 && n.is_finite() {
            ((-f[1] / n).clamp(-1.0, 1.0).asin(), f[0].atan2(f[2]))
        } else {
            // Free fall (or non-finite): no attitude helps; hover values.
            (-a[1] / g, a[0] / g)
        };
        let (sf, cf) = x[3].sin_cos();
        let (st, ct) = x[4].sin_cos();
        let (sp, cp) = x[5].sin_cos();
        let b3 = Vec3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf);
        (phi, theta, self.mass * (f.dot(&b3) - g))
    }

    /// The attitude reference `(phi_ref, theta_ref, psi_ref)` the law
    /// tracks for reference `r` at state `x`, rad: [`HoverFeedforward::of`]
    /// while the reference accelerates, zero otherwise (module docs), as in
    /// [`FeedbackLaw::input`]. For telemetry: the reference beside the
    /// attitude it asks for.
    pub fn attitude_reference(&self, r: &Reference, x: &PhysState) -> [f64; 3] {
        if r.acceleration == Vec3::zeros() {
            return [0.0; 3];
        }
        let (phi, theta, _) = self.of(&r.acceleration, x);
        [phi, theta, 0.0]
    }
}

impl Default for FeedbackLaw {
    /// No feed-forward (see [`FeedbackLaw::for_vehicle`]).
    fn default() -> Self {
        FeedbackLaw {
            integrator: Vec3::zeros(),
            anti_windup: true,
            integral_feedback: true,
            feedforward: None,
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
            if self.integral_feedback {
                e[12 + i] = self.integrator[i];
            }
        }
        e
    }

    /// The law with the acceleration feed-forward of a vehicle and its
    /// integral-feedback setting.
    pub fn for_vehicle(p: &Params) -> Self {
        FeedbackLaw {
            feedforward: Some(Box::new(HoverFeedforward::from_vehicle(&p.vehicle))),
            integral_feedback: p.lqr.integral_feedback,
            ..FeedbackLaw::default()
        }
    }

    /// `u = u_ff - K (X_aug - X_aug,ref)` (module docs). With zero reference
    /// acceleration, or without feed-forward, this is exactly `u = -K e` of
    /// [`FeedbackLaw::error`], bit for bit.
    pub fn input(&self, k: &Gain, x: &PhysState, r: &Reference) -> Input {
        match self.feedforward.as_deref() {
            Some(ff) if r.acceleration != Vec3::zeros() => {
                let (phi_ref, theta_ref, n_ff) = ff.of(&r.acceleration, x);
                let mut e = self.error(x, r);
                e[3] -= phi_ref;
                e[4] -= theta_ref;
                let mut u = -(k * e);
                u[3] += n_ff;
                u
            }
            _ => -(k * self.error(x, r)),
        }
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
            law: FeedbackLaw::for_vehicle(params),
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
