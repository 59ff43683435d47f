//! The cyber controller: the control task's sampling rate as a state
//! (thesis 4.1.1).
//!
//! `xdot_c = u_c`, `u_c = k_cp . |X_p - X_p,ref| - k_c (x_c - x_c,ref)`,
//! discretised once per control step as `x_c[k+1] = x_c[k] + T_d[k] u_c[k]`
//! with `T_d[k] = 1 / x_c[k]`, clamped to `[x_c,min, x_c,max]`. A weighted
//! error magnitude pushes the rate up; the reference pulls it back.
//!
//! Timing (Algorithm 2, "after one period, a new sampling rate may be
//! calculated"): at control instant `k` the law reads the state `X_p[k]`,
//! the rate becomes `x_c[k+1]`, the physical controller is re-discretised at
//! `1 / x_c[k+1]`, and that is how long the new input is held.

use crate::guidance::Reference;
use crate::model::{CyberParams, PhysState};

/// A co-regulation gain refused by the setters (the old one is kept).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GainError {
    /// `k_c` negative or not finite.
    #[error("k_c = {0} 1/s must be finite and >= 0")]
    Reference(f64),
    /// The position coupling gain negative or not finite.
    #[error("k_cp (position) = {0} Hz/(m s) must be finite and >= 0")]
    Position(f64),
}

/// Rate state and gains.
#[derive(Debug, Clone, PartialEq)]
pub struct CyberController {
    /// Coupling gains on `|X_p - X_p,ref|`, Hz/s per state unit.
    pub k_cp: [f64; 12],
    /// Reference gain, 1/s.
    pub k_c: f64,
    pub rate_min: f64,
    pub rate_max: f64,
    /// Current sampling rate `x_c`, Hz.
    pub rate: f64,
}

/// One rate update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateUpdate {
    /// `u_c[k]`, Hz/s.
    pub u_c: f64,
    /// `x_c[k+1]`, Hz, after clamping.
    pub rate: f64,
}

impl CyberController {
    /// Start at `initial_rate` Hz (clamped to the limits).
    pub fn new(p: &CyberParams, initial_rate: f64) -> Self {
        CyberController {
            k_cp: p.k_cp,
            k_c: p.k_c,
            rate_min: p.rate_min,
            rate_max: p.rate_max,
            rate: clamp_rate(initial_rate, p.rate_min, p.rate_max),
        }
    }

    /// Set the reference gain `k_c`, 1/s (how hard the rate is pulled back
    /// to `x_c,ref`); refused, keeping the old one, unless finite and >= 0.
    pub fn set_reference_gain(&mut self, k_c: f64) -> Result<(), GainError> {
        if !(k_c.is_finite() && k_c >= 0.0) {
            return Err(GainError::Reference(k_c));
        }
        self.k_c = k_c;
        Ok(())
    }

    /// Set the coupling gains on the three position-error components (the
    /// first three entries of `k_cp`), Hz/(m s): how hard a position error
    /// pushes the rate up. Refused, keeping the old ones, unless finite and >= 0.
    pub fn set_position_gains(&mut self, k: f64) -> Result<(), GainError> {
        if !(k.is_finite() && k >= 0.0) {
            return Err(GainError::Position(k));
        }
        self.k_cp[..3].fill(k);
        Ok(())
    }

    /// `u_c = k_cp . |X_p - X_p,ref| - k_c (x_c - x_c,ref)`; the state reference
    /// is the reference position and velocity, zeros elsewhere.
    pub fn rate_input(&self, x: &PhysState, r: &Reference, rate_ref: f64) -> f64 {
        let mut push = 0.0;
        for j in 0..12 {
            let reference = match j {
                0..=2 => r.position[j],
                6..=8 => r.velocity[j - 6],
                _ => 0.0,
            };
            push += self.k_cp[j] * (x[j] - reference).abs();
        }
        push - self.k_c * (self.rate - rate_ref)
    }

    /// Advance the rate one control step and return the new rate.
    pub fn update(&mut self, x: &PhysState, r: &Reference, rate_ref: f64) -> RateUpdate {
        let u_c = self.rate_input(x, r, rate_ref);
        let next = self.rate + u_c / self.rate;
        self.rate = clamp_rate(next, self.rate_min, self.rate_max);
        RateUpdate {
            u_c,
            rate: self.rate,
        }
    }
}

/// Clamp to the limits; a non-finite rate goes to the lower limit's
/// opposite, the fastest rate, which is always the safe side.
fn clamp_rate(rate: f64, lo: f64, hi: f64) -> f64 {
    if rate.is_nan() {
        hi
    } else {
        rate.clamp(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Vec3;

    fn params() -> CyberParams {
        CyberParams {
            k_cp: [
                10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            ],
            k_c: 2.0,
            rate_min: 1.0,
            rate_max: 1000.0,
            rate_ref: 30.0,
            stable_rate_min: None,
        }
    }

    #[test]
    fn rate_relaxes_to_the_reference_without_error() {
        let mut c = CyberController::new(&params(), 100.0);
        let r = Reference::hold(Vec3::zeros());
        let x = PhysState::zeros();
        let mut t = 0.0;
        while t < 5.0 {
            t += 1.0 / c.rate;
            c.update(&x, &r, 30.0);
        }
        // Continuous-time picture: x_c - ref decays like exp(-k_c t).
        assert!(
            (c.rate - 30.0).abs() < 70.0 * (-2.0f64 * 4.0).exp(),
            "{}",
            c.rate
        );
    }

    #[test]
    fn error_pushes_the_rate_up_to_its_equilibrium() {
        let mut c = CyberController::new(&params(), 30.0);
        let r = Reference::hold(Vec3::new(1.0, 0.0, 0.0));
        let x = PhysState::zeros();
        for _ in 0..2000 {
            c.update(&x, &r, 30.0);
        }
        // Equilibrium: k_cp |e| = k_c (x_c - ref) -> x_c = 30 + 10 * 1 / 2 = 35.
        assert!((c.rate - 35.0).abs() < 1e-6, "{}", c.rate);
    }

    /// Equilibrium `x_c = x_c,ref + k_cp |e| / k_c` (thesis 4.1.1): new gains
    /// move it, bad ones are refused.
    #[test]
    fn gain_setters_move_the_equilibrium_rate() {
        let settle = |c: &mut CyberController| {
            let r = Reference::hold(Vec3::new(1.0, 0.0, 0.0));
            for _ in 0..5000 {
                c.update(&PhysState::zeros(), &r, 30.0);
            }
            c.rate
        };
        let mut c = CyberController::new(&params(), 30.0);
        assert!((settle(&mut c) - 35.0).abs() < 1e-6);
        c.set_position_gains(40.0).unwrap();
        assert!((settle(&mut c) - 50.0).abs() < 1e-6, "{}", c.rate);
        c.set_reference_gain(8.0).unwrap();
        assert!((settle(&mut c) - 35.0).abs() < 1e-6, "{}", c.rate);
        assert!(c.set_reference_gain(f64::NAN).is_err());
        assert!(c.set_position_gains(-1.0).is_err());
        assert_eq!((c.k_c, c.k_cp[2]), (8.0, 40.0));
    }

    #[test]
    fn clamps_to_limits_and_survives_nan() {
        let mut c = CyberController::new(&params(), 30.0);
        let r = Reference::hold(Vec3::new(1e9, 0.0, 0.0));
        c.update(&PhysState::zeros(), &r, 30.0);
        assert_eq!(c.rate, 1000.0);
        let mut x = PhysState::zeros();
        x[0] = f64::NAN;
        c.update(&x, &r, 30.0);
        assert_eq!(c.rate, 1000.0);
        let mut c = CyberController::new(&params(), 30.0);
        c.k_c = 1e6;
        c.update(&PhysState::zeros(), &Reference::hold(Vec3::zeros()), 1.0);
        assert_eq!(c.rate, 1.0);
    }
}
