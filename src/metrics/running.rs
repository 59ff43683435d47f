//! Metrics of a flight while it flies: CSE, TE and CR of the flight so far,
//! equal at the last sample to the offline [`super::compute`].

use crate::sim::Sample;

/// Tolerance on hold times against a sample time, s (as in the metrics).
const METRIC_TIME_TOL: f64 = 1e-9;

/// CSE (thesis eq. 3.6), TE (eq. 4.4) and CR (eq. 4.2) of the flight so
/// far, updated from every grid sample and hold (not only the logged ones),
/// with the same trapezoidal sums in the same order as
/// [`crate::metrics::compute`], so that at the flight's last sample they
/// equal the offline metrics of the flight.
///
/// At time `t > 0` the value is the offline metric of the flight cut at `t`:
/// `A[f](t) = (1/t) ∫_0^t tau f(tau) dtau`; at `t = 0` every value is 0 (the
/// limit of `A` as `t -> 0`, and no control task has run before `t`).
#[derive(Debug, Clone, Copy)]
pub struct RunningMetrics {
    rate_max: f64,
    /// Trapezoidal sums of `t ||p - p_ref||^2` and `t d` (cross-track).
    sum_cse: f64,
    sum_te: f64,
    /// Time and integrands `t f` of the previous sample.
    prev: Option<(f64, f64, f64)>,
    /// Holds seen, and the start time of the latest.
    holds: u64,
    last_hold_t: f64,
}

impl RunningMetrics {
    /// `rate_max` is `x_c,max` of CR, Hz.
    pub fn new(rate_max: f64) -> Self {
        RunningMetrics {
            rate_max,
            sum_cse: 0.0,
            sum_te: 0.0,
            prev: None,
            holds: 0,
            last_hold_t: f64::NEG_INFINITY,
        }
    }

    /// A control task execution starting at `t`.
    pub fn on_hold(&mut self, t: f64) {
        self.holds += 1;
        self.last_hold_t = t;
    }

    /// One grid sample (every one, in time order).
    pub fn on_sample(&mut self, s: &Sample) {
        let p = crate::model::Vec3::new(s.state[0], s.state[1], s.state[2]);
        let tau = s.t;
        let g_cse = tau * (p - s.reference.position).norm_squared();
        let g_te = tau * crate::metrics::sample_cross_track(s);
        if let Some((tp, gp_cse, gp_te)) = self.prev {
            self.sum_cse += 0.5 * (tau - tp) * (gp_cse + g_cse);
            self.sum_te += 0.5 * (tau - tp) * (gp_te + g_te);
        }
        self.prev = Some((tau, g_cse, g_te));
    }

    /// `[CSE, TE, CR]` of the flight up to the last sample, cut at `t` (its time).
    pub fn values(&self, t: f64) -> [f64; 3] {
        if t.is_nan() || t <= 0.0 {
            return [0.0; 3];
        }
        // CR counts the holds that start before t (a hold starting at t
        // controls no time of [0, t]); holds arrive in time order, 1 ms apart
        // or more, so only the latest can start at t.
        let starting_now = u64::from(self.last_hold_t >= t - METRIC_TIME_TOL);
        let executions = self.holds.saturating_sub(starting_now) as f64;
        let cr = if self.rate_max.is_finite() && self.rate_max > 0.0 {
            (executions / t) / self.rate_max
        } else {
            f64::NAN
        };
        [self.sum_cse / t, self.sum_te / t, cr]
    }
}
