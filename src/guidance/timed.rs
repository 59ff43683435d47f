//! Time-switched waypoints (thesis 3.6.2): waypoint `i` is the reference from
//! the sum of the earlier leg times on, whether the vehicle reached the
//! previous one or not.
//!
//! Each switch time is the exact sum of the earlier legs rounded once, not a
//! running floating-point sum: adding 0.1 s legs one by one drifts by about
//! one ulp per leg (10 000 legs land 1.4e-10 s early, a thousand ulps), so a
//! control instant on the grid `k * 0.1` would meet its switch on the wrong
//! side. The sum is Neumaier's compensated summation (Neumaier 1974, the
//! improved Kahan-Babuska algorithm; Higham, *Accuracy and Stability of
//! Numerical Algorithms*, 2002, sec. 4.3), whose error is one rounding of
//! the total plus a term of order `n eps^2`. Sums that are exact in binary
//! (2.0 s legs) come out bit for bit as before.

use super::mission::Mission;
use super::{Reference, ReferenceSource};
use crate::model::{PhysState, Vec3};

/// The `timed` reference mode.
#[derive(Debug, Clone)]
pub struct TimedWaypoints {
    start: Vec3,
    waypoints: Vec<Vec3>,
    rate_refs: Vec<Option<f64>>,
    /// Time at which each waypoint becomes the reference, s.
    switch_times: Vec<f64>,
}

impl TimedWaypoints {
    /// Build from a mission; `leg_time_override` replaces every leg time.
    pub fn new(mission: &Mission, leg_time_override: Option<f64>) -> Self {
        let legs = mission
            .waypoints
            .iter()
            .map(|wp| leg_time_override.unwrap_or(wp.leg_time));
        let switch_times = switch_times(legs);
        TimedWaypoints {
            start: mission.start,
            waypoints: mission.waypoints.iter().map(|w| w.position).collect(),
            rate_refs: mission.waypoints.iter().map(|w| w.rate_ref).collect(),
            switch_times,
        }
    }

    /// Index of the waypoint active at `t`.
    pub fn active_index(&self, t: f64) -> usize {
        // switch_times is sorted and starts at 0.
        match self.switch_times.partition_point(|&s| s <= t) {
            0 => 0,
            n => n - 1,
        }
    }
}

/// The time each leg starts at: 0, then the sums of the legs before it,
/// each the compensated sum (Neumaier) of all of them rather than the
/// previous switch time plus one leg.
fn switch_times(legs: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(legs.size_hint().0);
    // `sum + compensation` is the running total; `compensation` holds what
    // the rounding of each addition to `sum` lost.
    let (mut sum, mut compensation) = (0.0f64, 0.0f64);
    for leg in legs {
        out.push(sum + compensation);
        let next = sum + leg;
        compensation += if sum.abs() >= leg.abs() {
            (sum - next) + leg
        } else {
            (leg - next) + sum
        };
        sum = next;
    }
    out
}

impl ReferenceSource for TimedWaypoints {
    fn at(&mut self, t: f64, _state: &PhysState) -> Reference {
        let i = self.active_index(t);
        let leg_start = if i == 0 {
            self.start
        } else {
            self.waypoints[i - 1]
        };
        Reference {
            position: self.waypoints[i],
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
            leg_start,
            waypoint: i,
            rate_ref: self.rate_refs[i],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::mission::{Mission, Waypoint};

    #[test]
    fn switches_at_leg_boundaries() {
        let m = Mission {
            name: "t".into(),
            description: String::new(),
            start: Vec3::zeros(),
            waypoints: vec![
                Waypoint::at(Vec3::new(1.0, 0.0, 0.0), 2.0),
                Waypoint::at(Vec3::new(1.0, 1.0, 0.0), 3.0),
            ],
        };
        let mut s = TimedWaypoints::new(&m, None);
        let x = PhysState::zeros();
        assert_eq!(s.at(0.0, &x).waypoint, 0);
        assert_eq!(s.at(1.999, &x).waypoint, 0);
        let r = s.at(2.0, &x);
        assert_eq!(r.waypoint, 1);
        assert_eq!(r.leg_start, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(s.at(100.0, &x).waypoint, 1);
        assert_eq!(m.duration(), 5.0);
    }

    /// `k` legs of `leg`: the switch times, and the active waypoint at each.
    fn uniform(leg: f64, k: usize) -> TimedWaypoints {
        let m = Mission {
            name: "t".into(),
            description: String::new(),
            start: Vec3::zeros(),
            waypoints: (0..k)
                .map(|i| Waypoint::at(Vec3::new(i as f64, 0.0, 0.0), leg))
                .collect(),
        };
        TimedWaypoints::new(&m, None)
    }

    /// Spacing of the doubles at `x`, s.
    fn ulp(x: f64) -> f64 {
        f64::from_bits(x.to_bits() + 1) - x
    }

    #[test]
    fn tenth_of_a_second_legs_switch_at_k_tenths_over_10_000_legs() {
        // The reference is the decimal k / 10, rounded once (an exact
        // integer divided by 10 is correctly rounded); the switch time must
        // be within one ulp of it. A running sum is 1.4e-10 s (about 1200
        // ulps) early by the last leg.
        let n = 10_000;
        let s = uniform(0.1, n + 1);
        let mut worst = 0.0f64;
        for k in 0..=n {
            let exact = k as f64 / 10.0;
            let off = (s.switch_times[k] - exact).abs();
            let tolerance = if k == 0 { 0.0 } else { ulp(exact) };
            assert!(
                off <= tolerance,
                "leg {k}: {} vs {exact}",
                s.switch_times[k]
            );
            worst = worst.max(off / ulp(exact.max(0.1)));
        }
        eprintln!("worst switch-time error: {worst} ulp");
        // The running sum this replaces fails the same check.
        let mut t = 0.0;
        let mut failed = 0;
        for k in 0..=n {
            if (t - k as f64 / 10.0).abs() > ulp(k as f64 / 10.0) {
                failed += 1;
            }
            t += 0.1;
        }
        assert!(failed > n / 2, "{failed}");
    }

    #[test]
    fn two_second_legs_switch_exactly_at_2k() {
        let s = uniform(2.0, 10_001);
        for (k, &t) in s.switch_times.iter().enumerate() {
            assert_eq!(t, 2.0 * k as f64, "leg {k}");
        }
        let x = PhysState::zeros();
        let mut s = s;
        assert_eq!(s.at(20_000.0, &x).waypoint, 10_000);
        assert_eq!(s.at(19_999.999, &x).waypoint, 9_999);
    }

    #[test]
    fn mixed_legs_switch_at_their_exact_sums() {
        // 0.1, 0.2, 0.3 repeating: after each group of three the exact sum
        // of the decimal legs is 0.6 g; within 2 ulp of it (the three f64
        // legs differ from their decimals by a few 1e-18 s each).
        let m = Mission {
            name: "t".into(),
            description: String::new(),
            start: Vec3::zeros(),
            waypoints: (0..30_001)
                .map(|i| Waypoint::at(Vec3::zeros(), [0.1, 0.2, 0.3][i % 3]))
                .collect(),
        };
        let s = TimedWaypoints::new(&m, None);
        for g in 1..=10_000 {
            let exact = 6.0 * g as f64 / 10.0;
            let t = s.switch_times[3 * g];
            assert!(
                (t - exact).abs() <= 2.0 * ulp(exact),
                "group {g}: {t} vs {exact}"
            );
        }
    }
}
