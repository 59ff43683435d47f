//! CPS metrics of thesis sections 3.5 and 4.2: CSE (3.6), MSE (3.7), CE (3.8),
//! CR (4.2), PSE (4.3), TE (4.4), PWR (4.6), MXP (4.7), on the uniform grid.
//!
//! # Discretisation
//!
//! The thesis sums over ode45's internal steps `t_i` without a step weight, so
//! its numbers change with the solver's step choice. Here every metric reads
//! the record's uniform sample grid `t_i = i dt` (not the solver steps), and
//! every time-weighted average is the time integral it approximates,
//!
//! ```text
//! A[f] = (1 / t_tot) ∫_0^{t_tot} t f(t) dt
//!      ≈ (1 / t_tot) Σ_{i=0}^{n-1} (t_{i+1} - t_i) (t_i f_i + t_{i+1} f_{i+1}) / 2
//! ```
//!
//! (the trapezoidal rule on the samples). On the uniform grid this is the
//! thesis sum `Σ_{i=0}^{n} t_i f_i` weighted by `dt`, with half weight on the
//! last sample (the first has `t_0 = 0` and does not count):
//! `A[f] = (dt / t_tot) (Σ_{i=0}^{n} t_i f_i - t_n f_n / 2)`. It is exact for a
//! constant `f` (the integrand `t f` is then linear) and converges as `dt^2`
//! for a smooth one, so halving the grid spacing hardly moves a metric.
//! Without the `dt` factor the thesis sums would grow with the number of
//! samples; with it they have the units of `f` times seconds.
//!
//! `t_tot` is `record.t_end`: the stop time, or the time control was lost.
//! A flight that lost control has no samples after `t_end`; its averages are
//! still divided by `t_end`.
//!
//! # Edge cases
//!
//! No metric panics. A record without samples gives NaN for every sample
//! metric (no data is not zero error); `t_tot <= 0` or non-finite gives NaN
//! for the time averages and CR (MSE and MXP, maxima over samples, stay
//! defined). An invalid [`MetricConfig`] field makes the metrics that use it
//! NaN; [`MetricConfig::validate`] says which field and why. Non-finite sample
//! values propagate as NaN.

use crate::guidance::Reference;
use crate::model::rotors::propulsion_power;
use crate::model::{idx, PhysState, Vec3, VehicleParams};
use crate::sim::{FlightRecord, Sample};
use serde::Serialize;
use std::f64::consts::PI;

/// Tolerance on sample and hold times at window edges, s (grid times are
/// `i * dt` and may differ from a window bound by rounding).
const TIME_TOL: f64 = 1e-9;

/// Names of the twelve physical states, in [`PhysState`] order (for messages).
pub const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "phi", "theta", "psi", "xdot", "ydot", "zdot", "phidot", "thetadot", "psidot",
];

/// Settings the metric definitions need.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricConfig {
    /// `x_c,max` of the CR metric, Hz (1000 in the thesis, section 4.2.1).
    pub rate_max: f64,
    /// `X_p,j,max` of the PSE metric (eq. 4.3), one per physical state, in the
    /// state's units: a design limit, as [`pse`] argues from the thesis's
    /// notation (the other reading, each flight's own state maxima, is
    /// [`pse::pse_flight_maxima`]). The thesis does not give these values. They only set
    /// the relative weight of the twelve state errors inside PSE (and its
    /// absolute scale); thesis Table 4.2 normalises PSE by its column
    /// minimum, so the published comparison does not depend on the scale,
    /// only on the ratios. Defaults ([`MetricConfig::DEFAULT_STATE_MAX`]) are
    /// the physical envelope of the vehicle.
    pub state_max: [f64; 12],
}

impl MetricConfig {
    /// Default `X_p,j,max`:
    /// - positions x, y, z: 1 m (the size of the thesis's waypoint steps);
    /// - roll, pitch: pi/2 rad (at a quarter turn the rotors give no lift);
    /// - yaw: pi rad (the largest yaw error once it is wrapped, see
    ///   [`state_error`]);
    /// - velocities: 3 m/s, the vehicle's maximum speed (thesis 5.3);
    /// - roll and pitch rates: 220 deg/s, yaw rate 200 deg/s (PX4's default
    ///   multicopter rate limits `MC_ROLLRATE_MAX`, `MC_PITCHRATE_MAX`,
    ///   `MC_YAWRATE_MAX`: the envelope a PX4 flight controller allows).
    pub const DEFAULT_STATE_MAX: [f64; 12] = [
        1.0,
        1.0,
        1.0,
        PI / 2.0,
        PI / 2.0,
        PI,
        3.0,
        3.0,
        3.0,
        220.0 * PI / 180.0,
        220.0 * PI / 180.0,
        200.0 * PI / 180.0,
    ];

    /// Check every field: `rate_max` and each `state_max` must be finite and
    /// positive.
    pub fn validate(&self) -> Result<(), MetricError> {
        if !(self.rate_max.is_finite() && self.rate_max > 0.0) {
            return Err(MetricError::RateMax(self.rate_max));
        }
        for (j, &v) in self.state_max.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(MetricError::StateMax {
                    state: STATE_NAMES[j],
                    value: v,
                });
            }
        }
        Ok(())
    }

    fn rate_max_ok(&self) -> bool {
        self.rate_max.is_finite() && self.rate_max > 0.0
    }

    fn state_max_ok(&self) -> bool {
        self.state_max.iter().all(|v| v.is_finite() && *v > 0.0)
    }
}

impl Default for MetricConfig {
    fn default() -> Self {
        MetricConfig {
            rate_max: 1000.0,
            state_max: Self::DEFAULT_STATE_MAX,
        }
    }
}

/// A metric setting or a metric window was invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricError {
    #[error("metrics: rate_max (x_c,max of CR) must be finite and positive, got {0}")]
    RateMax(f64),
    #[error("metrics: state_max for state {state} (X_p,j,max of PSE) must be finite and positive, got {value}")]
    StateMax { state: &'static str, value: f64 },
    #[error("metrics: window [{t0}, {t1}] s must be finite with t0 < t1")]
    Window { t0: f64, t1: f64 },
}

/// All metrics of one flight; JSON keys are the thesis abbreviations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Cumulative state error, eq. 3.6, m^2 s.
    #[serde(rename = "CSE")]
    pub cse: f64,
    /// Maximum state error, eq. 3.7, m.
    #[serde(rename = "MSE")]
    pub mse: f64,
    /// Control effort, eq. 3.8, (mixed input units)^2 s.
    #[serde(rename = "CE")]
    pub ce: f64,
    /// Tracking error, eq. 4.4, m s.
    #[serde(rename = "TE")]
    pub te: f64,
    /// Physical state error, eq. 4.3, s (the state errors are dimensionless).
    #[serde(rename = "PSE")]
    pub pse: f64,
    /// Computational rate, eq. 4.2 normalised by `x_c,max`, dimensionless.
    #[serde(rename = "CR")]
    pub cr: f64,
    /// Time-weighted average propulsion power, eq. 4.6, W s.
    #[serde(rename = "PWR")]
    pub pwr: f64,
    /// Maximum propulsion power, eq. 4.7, W.
    #[serde(rename = "MXP")]
    pub mxp: f64,
}

impl Metrics {
    /// Every metric NaN.
    pub fn nan() -> Self {
        Metrics {
            cse: f64::NAN,
            mse: f64::NAN,
            ce: f64::NAN,
            te: f64::NAN,
            pse: f64::NAN,
            cr: f64::NAN,
            pwr: f64::NAN,
            mxp: f64::NAN,
        }
    }
}

/// Compute every metric of a flight over `[0, record.t_end]`:
///
/// - CSE, eq. 3.6: `A[||p - p_ref||^2]`, `p` the position states and `p_ref`
///   `reference.position`, with `A` the time-weighted average of the module
///   docs (trapezoidal, `dt`-weighted).
/// - MSE, eq. 3.7: `max_i d(t_i)`, `d` the [`cross_track_distance`] from the
///   position to the line through `reference.leg_start` and
///   `reference.position` (`l = p_ref,next - p_ref,prev`).
/// - CE, eq. 3.8: `A[||U_p||^2]`, `U_p` the input applied (held) at `t_i`.
/// - TE, eq. 4.4: `A[d]`, the same cross-track distance as MSE.
/// - PSE, eq. 4.3: `|| (A[e_j^2] / X_p,j,max^2)_{j=1..12} ||_2`, `e_j` the
///   [`state_error`] of physical state `j`, `X_p,j,max` from
///   [`MetricConfig::state_max`].
/// - CR, eq. 4.2 normalised by the rate limit: `(N_exec / t_tot) / x_c,max`, with
///   `N_exec` control task executions (the holds of `record.holds` that
///   start before `t_tot - 1 ns`: a hold starting at the end of the flight
///   controls no time, and the engine's accumulated floating-point time can
///   leave such a sliver, e.g. a 501st hold of 1e-13 s at 50 Hz for 10 s) and
///   `x_c,max = cfg.rate_max`: the average sampling rate as a fraction of the
///   maximum (DLQR at 50 Hz gives 0.05). The thesis's printed closed form
///   `n(n+1) / (2 t_tot x_c,max)` is not dimensionless and does not give the
///   0.05 of its own Table 4.2; the average-rate reading does.
/// - PWR, eq. 4.6: `A[P]`, `P_i` the momentum-theory power of the four rotor
///   thrusts at `t_i` (eq. 4.5, [`propulsion_power`]).
/// - MXP, eq. 4.7: `max_i P_i`.
pub fn compute(record: &FlightRecord, vehicle: &VehicleParams, cfg: &MetricConfig) -> Metrics {
    let executions = record
        .holds
        .iter()
        .filter(|h| h.t < record.t_end - TIME_TOL)
        .count();
    over(&record.samples, executions, 0.0, record.t_end, vehicle, cfg)
}

/// The metrics of a part `[t0, t1]` of a flight, as if it were a flight of
/// its own that started at `t0`: the samples with `t0 <= t_i <= t1` (1 ns
/// tolerance), time weights `t_i - t0`, `t_tot = t1 - t0`, and the control
/// executions of CR the holds that start in `[t0, t1)`. `t1` beyond
/// `record.t_end` is clipped to it. Errors if the window is not finite or
/// empty (`t0 >= t1` after clipping).
pub fn compute_window(
    record: &FlightRecord,
    vehicle: &VehicleParams,
    cfg: &MetricConfig,
    t0: f64,
    t1: f64,
) -> Result<Metrics, MetricError> {
    let t1c = if record.t_end.is_finite() {
        t1.min(record.t_end)
    } else {
        t1
    };
    if !(t0.is_finite() && t1c.is_finite() && t0 < t1c) {
        return Err(MetricError::Window { t0, t1 });
    }
    let lo = record.samples.partition_point(|s| s.t < t0 - TIME_TOL);
    let hi = record.samples.partition_point(|s| s.t <= t1c + TIME_TOL);
    let samples = &record.samples[lo..hi.max(lo)];
    let execs = record
        .holds
        .iter()
        .filter(|h| h.t >= t0 - TIME_TOL && h.t < t1c - TIME_TOL)
        .count();
    Ok(over(samples, execs, t0, t1c - t0, vehicle, cfg))
}

/// Error of each physical state against its reference (eq. 4.3): position
/// against `reference.position`, velocity against `reference.velocity`,
/// every other state against 0. The yaw error is wrapped to `[-pi, pi)`, since
/// a yaw of `2 pi - 0.1` is a yaw error of `-0.1` rad.
pub fn state_error(state: &PhysState, reference: &Reference) -> [f64; 12] {
    let mut e = [0.0; 12];
    for (j, v) in e.iter_mut().enumerate() {
        *v = state[j];
    }
    for k in 0..3 {
        e[idx::X + k] -= reference.position[k];
        e[idx::VX + k] -= reference.velocity[k];
    }
    e[idx::PSI] = wrap_angle(e[idx::PSI]);
    e
}

/// Angle wrapped to `[-pi, pi)`; non-finite input stays non-finite.
fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Distance from `p` to the line through `leg_start` and `leg_end`
/// (eqs. 3.7 and 4.4): `||l x (leg_start - p)|| / ||l||` with
/// `l = leg_end - leg_start`. The line, not the segment: a point beyond the
/// leg's end is measured to the extended line, as in the thesis. A leg
/// shorter than 1 nm (hover, or the first leg starting at its waypoint) has
/// no direction; the distance is then to the point `leg_end`.
pub fn cross_track_distance(p: &Vec3, leg_start: &Vec3, leg_end: &Vec3) -> f64 {
    let l = leg_end - leg_start;
    let len = l.norm();
    if len < 1e-9 {
        return (p - leg_end).norm();
    }
    l.cross(&(leg_start - p)).norm() / len
}

/// [`cross_track_distance`] of one sample against its reference's leg.
pub fn sample_cross_track(s: &Sample) -> f64 {
    let p = Vec3::new(s.state[idx::X], s.state[idx::Y], s.state[idx::Z]);
    cross_track_distance(&p, &s.reference.leg_start, &s.reference.position)
}

/// Per-sample quantities, in this order, that the metrics average.
const N_AVG: usize = 16;
const I_POS: usize = 0;
const I_CE: usize = 1;
const I_CROSS: usize = 2;
const I_POWER: usize = 3;
const I_STATE: usize = 4;

/// All per-sample quantities at once (one pass: the state error, the cross
/// track and the rotor power are each computed once per sample).
fn per_sample(s: &Sample, vehicle: &VehicleParams) -> [f64; N_AVG] {
    let mut v = [0.0; N_AVG];
    let p = Vec3::new(s.state[idx::X], s.state[idx::Y], s.state[idx::Z]);
    v[I_POS] = (p - s.reference.position).norm_squared();
    v[I_CE] = s.input.norm_squared();
    v[I_CROSS] = sample_cross_track(s);
    v[I_POWER] = propulsion_power(vehicle, &s.thrusts);
    let e = state_error(&s.state, &s.reference);
    for j in 0..12 {
        v[I_STATE + j] = e[j] * e[j];
    }
    v
}

fn over(
    samples: &[Sample],
    executions: usize,
    t0: f64,
    t_tot: f64,
    vehicle: &VehicleParams,
    cfg: &MetricConfig,
) -> Metrics {
    // Trapezoidal time averages (module docs) and maxima, fused in one pass.
    let mut sum = [0.0; N_AVG];
    let mut max_cross = f64::NEG_INFINITY;
    let mut max_power = f64::NEG_INFINITY;
    let mut nan_cross = false;
    let mut nan_power = false;
    let mut prev: Option<(f64, [f64; N_AVG])> = None;
    for s in samples {
        let tau = s.t - t0;
        let v = per_sample(s, vehicle);
        nan_cross |= v[I_CROSS].is_nan();
        nan_power |= v[I_POWER].is_nan();
        max_cross = max_cross.max(v[I_CROSS]);
        max_power = max_power.max(v[I_POWER]);
        let mut g = [0.0; N_AVG];
        for k in 0..N_AVG {
            g[k] = tau * v[k];
        }
        if let Some((tp, gp)) = prev {
            for k in 0..N_AVG {
                sum[k] += 0.5 * (tau - tp) * (gp[k] + g[k]);
            }
        }
        prev = Some((tau, g));
    }
    let averages_ok = !samples.is_empty() && t_tot.is_finite() && t_tot > 0.0;
    let avg = |k: usize| {
        if averages_ok {
            sum[k] / t_tot
        } else {
            f64::NAN
        }
    };
    let max_of = |m: f64, nan: bool| {
        if samples.is_empty() || nan {
            f64::NAN
        } else {
            m
        }
    };

    let pse = if cfg.state_max_ok() {
        let mut acc = 0.0;
        for j in 0..12 {
            let xmax = cfg.state_max[j];
            let a = avg(I_STATE + j) / (xmax * xmax);
            acc += a * a;
        }
        acc.sqrt()
    } else {
        f64::NAN
    };

    let cr = if cfg.rate_max_ok() && t_tot.is_finite() && t_tot > 0.0 {
        (executions as f64 / t_tot) / cfg.rate_max
    } else {
        f64::NAN
    };

    Metrics {
        cse: avg(I_POS),
        mse: max_of(max_cross, nan_cross),
        ce: avg(I_CE),
        te: avg(I_CROSS),
        pse,
        cr,
        pwr: avg(I_POWER),
        mxp: max_of(max_power, nan_power),
    }
}

pub mod pse;
pub mod running;
pub mod trajectory;

#[cfg(test)]
mod tests;
