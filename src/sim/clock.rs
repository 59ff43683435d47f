//! Exact control instants (thesis Algorithm 1: `t[k+1] = t[k] + T_d[k]`).
//!
//! Adding the held period to a running `f64` time rounds at every step, so
//! after `k` holds of `T_d = 1/f` the time is `k/f` minus a few ulps: a
//! waypoint whose switch time is exactly `k/f` (e.g. 2 s at 50 Hz) would
//! become the reference one period late. The clock keeps the instants exact
//! instead:
//!
//! - **Fixed rate.** While the controller holds the same period `P`, the
//!   instants are integer ticks from the start `t_0` of that run:
//!   `t_0 + k/f`. When `P` is, to 2 ulp, `1/f` for a rate `f` in whole mHz
//!   (`1/(1/P)` is 49.00000000000001 Hz for `P = 1/49`, so the rate is
//!   recovered as an integer `m = 1000 f` rather than by inversion), `k/f`
//!   is computed as the quotient of the integers `1000 k` and `m`, the
//!   double nearest the exact `k/f`; otherwise it is `k P` exactly. From
//!   `t_0 = 0` an instant that is exactly a round time (`k/f = 2 s`) is that
//!   time (the held interval then differs from `P` by at most 2 ulp).
//! - **Varying periods** (co-regulation). The time since the last run is kept
//!   as an unevaluated sum `hi + lo` of two doubles (Knuth's TwoSum), so the
//!   instant is the exact sum of the held periods rounded once: within
//!   `0.5 ulp(t) + k 2^-104 t` of it (tested against exact integer sums),
//!   where plain accumulation drifts by up to `k ulp(t) / 2`.

/// The time of the current control instant, s, kept exact as above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlClock {
    /// Exact time at the start of the current run of equal periods, `hi + lo`.
    origin: (f64, f64),
    /// The period of the current run, s (NaN before the first hold).
    period: f64,
    /// The rate of the current run in whole mHz (`1000/period` to 2 ulp of
    /// the period), else NaN.
    rate_mhz: f64,
    /// Holds of `period` since `origin`.
    ticks: u64,
}

impl Default for ControlClock {
    fn default() -> Self {
        ControlClock::new()
    }
}

impl ControlClock {
    /// Time 0.
    pub fn new() -> Self {
        ControlClock {
            origin: (0.0, 0.0),
            period: f64::NAN,
            rate_mhz: f64::NAN,
            ticks: 0,
        }
    }

    /// The current instant, s.
    pub fn now(&self) -> f64 {
        let (hi, lo) = self.exact();
        hi + lo
    }

    /// The instant after a hold of `period` seconds from the current one,
    /// without advancing.
    pub fn after(&self, period: f64) -> f64 {
        let mut c = *self;
        c.advance(period);
        c.now()
    }

    /// Advance by one hold of `period` seconds.
    pub fn advance(&mut self, period: f64) {
        if period == self.period {
            self.ticks += 1;
            return;
        }
        self.origin = self.exact();
        self.period = period;
        let m = (1000.0 / period).round();
        let close = (1000.0 / m - period).abs() <= 2.0 * f64::EPSILON * period;
        self.rate_mhz = if (1.0..1e12).contains(&m) && close {
            m
        } else {
            f64::NAN
        };
        self.ticks = 1;
    }

    /// The current instant as an unevaluated sum `hi + lo` (`|lo| <= ulp(hi)/2`).
    fn exact(&self) -> (f64, f64) {
        if self.ticks == 0 {
            return self.origin;
        }
        let k = self.ticks as f64; // exact below 2^53 holds
                                   // The run's span `k/f` (or `k P`) as `q + e`, exactly or to 2^-104.
        let n = 1000.0 * k; // exact below 2^43 holds (277 years at 1 kHz)
        let (q, e) = if self.rate_mhz.is_finite() && n < 2f64.powi(53) {
            let m = self.rate_mhz;
            let q = n / m;
            // n - q m is exact (fma), so e = (n - q m) / m to one rounding.
            (q, (-q).mul_add(m, n) / m)
        } else {
            let q = k * self.period;
            (q, k.mul_add(self.period, -q))
        };
        let (s, t) = two_sum(self.origin.0, q);
        let (hi, lo) = fast_two_sum(s, t + self.origin.1 + e);
        (hi, lo)
    }
}

/// `a + b = s + t` exactly (Knuth's TwoSum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let t = (a - (s - bb)) + (b - bb);
    (s, t)
}

/// `a + b = s + t` exactly for `|a| >= |b|` (Dekker's FastTwoSum); used
/// after [`two_sum`], where the tail is small against the head.
fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact sum of doubles in `[2^-20, 2^20)` as an integer count of
    /// `2^-80` s (every such double is an integer multiple of it), rounded
    /// once to the nearest double.
    fn exact_sum(periods: &[f64]) -> f64 {
        let unit = 2f64.powi(-80);
        let total: i128 = periods.iter().map(|p| (p / unit) as i128).sum();
        (total as f64) * unit
    }

    #[test]
    fn fixed_rates_hit_round_times_exactly() {
        // Every rate 1..=1000 Hz, every whole or half second up to 20 s that
        // is an instant: the clock lands on it; plain accumulation does not
        // (at 49 Hz it is below 1 s after 49 holds, for one).
        let mut misses_accumulated = 0;
        for f in 1..=1000u32 {
            let period = 1.0 / f as f64;
            let mut clock = ControlClock::new();
            let mut acc = 0.0;
            for k in 1..=(20 * f) {
                clock.advance(period);
                acc += period;
                if (2 * k) % f == 0 {
                    let want = (2 * k / f) as f64 * 0.5;
                    assert_eq!(clock.now(), want, "{f} Hz after {k} holds");
                    if acc < want {
                        misses_accumulated += 1;
                    }
                }
            }
        }
        assert!(misses_accumulated > 1000, "{misses_accumulated}");
    }

    #[test]
    fn varying_periods_are_the_exact_sum_rounded_once() {
        // Seeded co-regulation-like periods (1 ms .. 1 s, changing every
        // hold, with runs of equal periods mixed in).
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut clock = ControlClock::new();
        let mut acc = 0.0;
        let mut periods = Vec::new();
        let mut worst_acc: f64 = 0.0;
        for i in 0..20_000 {
            let p = if i % 7 < 3 && !periods.is_empty() {
                *periods.last().unwrap()
            } else {
                1e-3 + next() * 0.05
            };
            periods.push(p);
            clock.advance(p);
            acc += p;
            let want = exact_sum(&periods);
            let ulp = 2f64.powi(want.log2().floor() as i32 - 52);
            // Within the stated tolerance: 0.5 ulp + k 2^-104 t.
            let tol = 0.5 * ulp + (i as f64 + 1.0) * 2f64.powi(-104) * want;
            assert!(
                (clock.now() - want).abs() <= tol,
                "after {} holds: {} vs exact {want}",
                i + 1,
                clock.now()
            );
            worst_acc = worst_acc.max((acc - want).abs() / ulp);
        }
        // Plain accumulation drifts by many ulps over the same holds.
        assert!(worst_acc > 10.0, "{worst_acc}");
    }

    #[test]
    fn rates_in_millihertz_hit_round_times() {
        // 30.2 Hz (co-regulation's average on the step mission): 151 holds
        // are 5 s; 0.5 Hz: 3 holds are 6 s.
        for (rate, holds, want) in [(30.2, 151, 5.0), (0.5, 3, 6.0), (2.5, 25, 10.0)] {
            let mut c = ControlClock::new();
            for _ in 0..holds {
                c.advance(1.0 / rate);
            }
            assert_eq!(c.now(), want, "{rate} Hz");
        }
    }

    #[test]
    fn after_does_not_advance() {
        let mut c = ControlClock::new();
        c.advance(0.02);
        assert_eq!(c.after(0.02), 0.04);
        assert_eq!(c.now(), 0.02);
        assert_eq!(ControlClock::new().now(), 0.0);
    }
}
