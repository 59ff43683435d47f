//! Statistics of the Pareto study: means with 95 % confidence intervals over
//! seeds, the fixed-rate front interpolated at a given CR, and the paired
//! comparison of a co-regulated setting against that front.

use serde::Serialize;

/// Two-sided 95 % quantiles of Student's t for 1..=30 degrees of freedom
/// (standard tables); beyond 30 the normal 1.96 is used.
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// t quantile for a 95 % two-sided interval with `df` degrees of freedom.
pub fn t95(df: usize) -> f64 {
    match df {
        0 => f64::NAN,
        d if d <= 30 => T95[d - 1],
        _ => 1.96,
    }
}

/// Mean and half-width of its 95 % confidence interval (Student's t over
/// the values). One value: half-width 0 when the flight is deterministic
/// (`exact`), else NaN (one random draw says nothing of the spread). No
/// finite values: NaN, NaN.
pub fn mean_ci(values: &[f64], exact: bool) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, if exact { 0.0 } else { f64::NAN });
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, t95(n - 1) * (var / n as f64).sqrt())
}

/// The fixed-rate front of one seed, `(CR, metric)` points, interpolated at
/// `cr` linearly in `ln CR` between the two neighbouring points (rates are
/// swept on a log grid). `None` outside the front's CR range or when a
/// neighbour is not finite (a flight that lost control has no front value).
pub fn interpolate_front(front: &[(f64, f64)], cr: f64) -> Option<f64> {
    if !(cr.is_finite() && cr > 0.0) {
        return None;
    }
    let mut pts: Vec<(f64, f64)> = front.iter().copied().filter(|p| p.0 > 0.0).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    for w in pts.windows(2) {
        let ((c0, m0), (c1, m1)) = (w[0], w[1]);
        if cr >= c0 && cr <= c1 {
            if !(m0.is_finite() && m1.is_finite()) {
                return None;
            }
            if c1 == c0 {
                return Some(m0);
            }
            let s = (cr.ln() - c0.ln()) / (c1.ln() - c0.ln());
            return Some(m0 + s * (m1 - m0));
        }
    }
    None
}

/// How a co-regulated setting compares with the fixed-rate front at equal CR.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Finding {
    /// Lower than the front, the whole 95 % interval below zero (or, for a
    /// deterministic flight, simply lower).
    Lower,
    /// Higher than the front, the whole interval above zero.
    Higher,
    /// The whole interval (or, deterministic, the difference) lies within
    /// ±[`EQUIVALENCE_PERCENT`]: equal for any practical purpose, and within
    /// the error of interpolating the front linearly between its rates.
    Equivalent,
    /// The interval contains zero but is wider than the equivalence band.
    Inconclusive,
    /// Not comparable: co-regulation's CR lies outside the fixed-rate front,
    /// or a flight lost control.
    OutOfRange,
}

/// Relative differences within ±1 % count as [`Finding::Equivalent`]: the
/// front between two swept rates is a straight line in `ln CR`, and its
/// curvature alone makes errors of this order (e.g. 0.5 % between 8 and
/// 10 Hz on the gusted hover).
pub const EQUIVALENCE_PERCENT: f64 = 1.0;

/// A paired comparison: per seed, `(ours - front) / front` at our CR.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Comparison {
    /// Mean relative difference over the seeds, percent (negative: lower).
    pub rel_diff_percent: f64,
    /// Half-width of its 95 % interval, percent.
    pub ci_percent: f64,
    /// Seeds that entered the comparison.
    pub n: usize,
    pub finding: Finding,
}

/// Compare per-seed values `ours[s]` at CR `cr[s]` against per-seed fronts
/// `fronts[s]` (common random numbers: seed `s` is the same wind and noise
/// for every controller, so the difference is paired). `exact`: the flights
/// are deterministic (one seed, no interval needed).
pub fn compare(ours: &[f64], cr: &[f64], fronts: &[Vec<(f64, f64)>], exact: bool) -> Comparison {
    let mut d = Vec::new();
    for ((&m, &c), front) in ours.iter().zip(cr).zip(fronts) {
        match interpolate_front(front, c) {
            Some(f) if m.is_finite() && f > 0.0 => d.push((m - f) / f),
            _ => {
                return Comparison {
                    rel_diff_percent: f64::NAN,
                    ci_percent: f64::NAN,
                    n: 0,
                    finding: Finding::OutOfRange,
                }
            }
        }
    }
    let (mean, ci) = mean_ci(&d, exact);
    let finding = if !mean.is_finite() {
        Finding::OutOfRange
    } else if ci.is_nan() {
        Finding::Inconclusive
    } else if (mean.abs() + ci) * 100.0 < EQUIVALENCE_PERCENT {
        Finding::Equivalent
    } else if mean + ci < 0.0 {
        Finding::Lower
    } else if mean - ci > 0.0 {
        Finding::Higher
    } else {
        Finding::Inconclusive
    };
    Comparison {
        rel_diff_percent: 100.0 * mean,
        ci_percent: 100.0 * ci,
        n: d.len(),
        finding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_ci_matches_a_hand_computed_interval() {
        // 1, 2, 3: mean 2, s = 1, half-width t95(2) / sqrt(3).
        let (m, h) = mean_ci(&[1.0, 2.0, 3.0], false);
        assert_eq!(m, 2.0);
        assert!((h - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(mean_ci(&[5.0], true), (5.0, 0.0));
        assert!(mean_ci(&[5.0], false).1.is_nan());
    }

    #[test]
    fn front_is_interpolated_in_log_cr_and_not_extrapolated() {
        let front = [(0.01, 4.0), (0.1, 2.0), (0.04, f64::NAN)];
        // 0.01 -> 0.04 -> 0.1: 0.02 lies between 0.01 and 0.04, whose right end is NaN.
        assert_eq!(interpolate_front(&front, 0.02), None);
        let front = [(0.01, 4.0), (0.1, 2.0)];
        let mid = interpolate_front(&front, 10f64.powf(-1.5)).unwrap();
        assert!((mid - 3.0).abs() < 1e-12);
        assert_eq!(interpolate_front(&front, 0.2), None);
        assert_eq!(interpolate_front(&front, 0.005), None);
    }

    #[test]
    fn paired_comparison_finds_a_consistent_reduction() {
        let fronts = vec![vec![(0.01, 2.0), (0.1, 2.0)]; 3];
        let c = compare(&[1.0, 1.1, 0.9], &[0.03; 3], &fronts, false);
        assert_eq!(c.finding, Finding::Lower);
        assert!((c.rel_diff_percent + 50.0).abs() < 1e-9);
        let c = compare(&[1.0, 3.0, 2.0], &[0.03; 3], &fronts, false);
        assert_eq!(c.finding, Finding::Inconclusive);
        let c = compare(&[2.01], &[0.03], &fronts[..1], true);
        assert_eq!(c.finding, Finding::Equivalent);
        let c = compare(&[1.0], &[0.5], &fronts[..1], true);
        assert_eq!(c.finding, Finding::OutOfRange);
    }
}
