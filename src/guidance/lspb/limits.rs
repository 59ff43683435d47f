//! The kinematic limits of an LSPB trajectory (eq. 5.2) and the per-axis
//! acceleration bound derived from the vehicle's thrust limits (thesis 5.3).

use super::LspbError;
use crate::model::{Vec3, VehicleParams};
use serde::Serialize;

/// The maximum speed of thesis 5.3 ("set to 3 m/s as specified in
/// documentation"), m/s.
pub const THESIS_MAX_SPEED: f64 = 3.0;

/// Kinematic limits of the trajectory: a speed bound and one acceleration
/// bound per world axis (the `a_max` vector of eq. 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Largest speed of any linear segment, m/s (blends only interpolate
    /// between two linear velocities, so they stay below it as well).
    pub v_max: f64,
    /// Largest |acceleration| along x, y and z, m/s^2.
    pub a_max: Vec3,
}

impl Limits {
    /// Limits from explicit values; all must be positive and finite.
    pub fn new(v_max: f64, a_max: Vec3) -> Result<Self, LspbError> {
        if !(v_max.is_finite() && v_max > 0.0) {
            return Err(LspbError::BadLimits(format!(
                "v_max must be a positive, finite speed (got {v_max})"
            )));
        }
        if let Some(k) = (0..3).find(|&k| !(a_max[k].is_finite() && a_max[k] > 0.0)) {
            return Err(LspbError::BadLimits(format!(
                "a_max[{k}] must be a positive, finite acceleration (got {})",
                a_max[k]
            )));
        }
        Ok(Limits { v_max, a_max })
    }

    /// The thesis's limits for a vehicle: `v_max` = 3 m/s (5.3) and one
    /// acceleration bound `a` on every axis from the thrust limits
    /// ([`cube_acceleration_bound`]).
    pub fn from_vehicle(p: &VehicleParams) -> Result<Self, LspbError> {
        let a = cube_acceleration_bound(p)?;
        Limits::new(THESIS_MAX_SPEED, Vec3::new(a, a, a))
    }
}

/// The per-axis acceleration bound derived from the vehicle's thrust limits
/// (thesis 5.3: "maximum accelerations set based on maximum thrust
/// limitations"). The thesis gives no formula; ours:
///
/// LSPB bounds each axis separately (eqs. 5.2-5.3), and a blend may put every
/// axis at its bound at once. So we take the largest `a` such that EVERY
/// acceleration in the cube `[-a, a]^3` can be produced by a point mass with
/// total thrust vector `F = m (acc + g e3)`, within the collective limits
/// `4 T_min <= |F| <= 4 T_max` and tilt `atan(|F_xy| / F_z) <= planning_tilt`:
///
/// - thrust ceiling at the corner `(a, a, a)`: `2 a^2 + (g + a)^2 <= F_max^2`
///   with `F_max = 4 T_max / m`, so `a <= (sqrt(3 F_max^2 - 2 g^2) - g) / 3`;
/// - thrust floor at `(0, 0, -a)`: `g - a >= F_min = 4 T_min / m`;
/// - tilt at the corner `(a, a, -a)`: `sqrt(2) a <= tan(planning_tilt) (g - a)`,
///   so `a <= g tan(planning_tilt) / (sqrt(2) + tan(planning_tilt))`.
///
/// For `params/hummingbird.toml` these are 13.78, 8.00 and 7.85 m/s^2: the
/// tilt limit binds and `a` = 7.85 m/s^2 (0.80 g) on every axis. (The simpler
/// `g sqrt((F_max/g)^2 - 1)` = 29.0 m/s^2, the horizontal acceleration at full
/// thrust holding altitude, is reachable on one axis only: two horizontal
/// axes at that bound together would need 41 m/s^2.) Attitude dynamics are
/// ignored, as the thesis does after its ref. 56.
pub fn cube_acceleration_bound(p: &VehicleParams) -> Result<f64, LspbError> {
    let g = p.gravity;
    let f_max = 4.0 * p.rotor_thrust_max / p.mass;
    let f_min = 4.0 * p.rotor_thrust_min / p.mass;
    if !(f_max > g && f_min < g && g > 0.0) {
        return Err(LspbError::BadLimits(format!(
            "the rotors cannot hover: collective thrust {:.3}..{:.3} N against a weight of {:.3} N",
            4.0 * p.rotor_thrust_min,
            4.0 * p.rotor_thrust_max,
            p.mass * g
        )));
    }
    let ceiling = ((3.0 * f_max * f_max - 2.0 * g * g).sqrt() - g) / 3.0;
    let floor = g - f_min;
    let tilt = if p.planning_tilt > 0.0 && p.planning_tilt < std::f64::consts::FRAC_PI_2 {
        let t = p.planning_tilt.tan();
        g * t / (std::f64::consts::SQRT_2 + t)
    } else {
        f64::INFINITY
    };
    Ok(ceiling.min(floor).min(tilt))
}
