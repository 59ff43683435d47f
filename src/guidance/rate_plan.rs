//! A control-rate plan for a trajectory: the "cyber-physical trajectory
//! planner" the thesis leaves open (end of 4.3.2: "associating target
//! sampling rates for different mission segments"; end of 5.5.2: a planner
//! that assigns target sampling rates to the generated trajectory).
//!
//! # The rule (chosen from the physics before any flight was run)
//!
//! With the acceleration feed-forward of [`crate::control::physical`], a
//! reference of constant acceleration is an exact solution of the linear
//! hover model (thesis eq. 3.2), and the discrete error dynamics under a
//! zero-order hold are exact on every LSPB segment: in the linear model,
//! tracking error is only created where the reference acceleration JUMPS
//! (the start and end of every blend, where the reference attitude
//! `theta_ref = a_x / g`, `phi_ref = -a_y / g` and thrust `N_ff = m a_z` step
//! and the attitude loop must catch up), and, beyond the linear model, where
//! the vehicle flies far from hover (the tilt grows with `|a|`, and with it
//! the error of the linearisation behind both the gain and the feed-forward).
//! A hold of period `T` delays the reaction to such an event by `T / 2` on
//! average, so the error it adds grows with `|Delta a| T`: to keep it level,
//! the rate must grow with the size of the event. The demand, in m/s^2, is
//!
//! ```text
//! d(t) = a_floor + |a(t)| + sum_k |Delta a_k| * 1[t_k - lead <= t < t_k + settle]
//! ```
//!
//! - `a_floor = floor_fraction * max_k a_max,k` (the limits' per-axis bound):
//!   the demand of hover and of constant-velocity flight (disturbances,
//!   initial errors, the drag the feed-forward leaves to the integrators);
//!   default half the acceleration bound.
//! - `|a(t)|`: the reference acceleration (zero on linear segments and in hover).
//! - `t_k`, `Delta a_k`: every jump of the reference acceleration (segment
//!   boundaries, including the start at `t = 0` and the stop), held from
//!   `lead` before it (default `1 / k_c`, the time constant of the cyber
//!   controller's pull toward its reference: the rate has risen when the
//!   jump comes) to `settle` after it (default 0.25 s, an ASSUMED settling
//!   time of the attitude loop).
//!
//! The planned rate is `x_c,ref(t) = clamp(c d(t), rate_min, rate_max)`, with
//! the one scale `c` chosen (bisection; the clamped average is monotone in
//! `c`) so that the time average over `[0, horizon]` equals the user's budget.
//! `d` is piecewise constant, so the plan is stored as pieces and its average
//! is exact. Per-waypoint `rate_ref`s of the mission override the plan where
//! they apply ([`crate::guidance::trajectory`]); the plan's average is taken
//! without them.

use super::lspb::LspbTrajectory;
use serde::Serialize;

/// Settings of the planner (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatePlanConfig {
    /// Time-average rate over the horizon, Hz.
    pub budget_hz: f64,
    /// Lowest and highest rate the plan may use, Hz (co-regulation's limits).
    pub rate_min: f64,
    pub rate_max: f64,
    /// `a_floor` as a fraction of the largest per-axis acceleration bound.
    pub floor_fraction: f64,
    /// How long before an acceleration jump the rate is raised, s.
    pub lead_s: f64,
    /// How long after an acceleration jump the rate stays raised, s.
    pub settle_s: f64,
}

impl RatePlanConfig {
    /// Default rule constants for a budget, rate limits and the cyber
    /// controller's `k_c` (1/s).
    pub fn new(budget_hz: f64, rate_min: f64, rate_max: f64, k_c: f64) -> Self {
        RatePlanConfig {
            budget_hz,
            rate_min,
            rate_max,
            floor_fraction: 0.5,
            lead_s: if k_c.is_finite() && k_c > 0.0 {
                1.0 / k_c
            } else {
                0.0
            },
            settle_s: 0.25,
        }
    }
}

/// Why no plan could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RatePlanError {
    #[error("rate plan: {field} must be {what} (got {value})")]
    Bad {
        field: &'static str,
        what: &'static str,
        value: f64,
    },
    #[error("rate plan: budget {budget} Hz lies outside [rate_min, rate_max] = [{lo}, {hi}] Hz")]
    BudgetOutOfRange { budget: f64, lo: f64, hi: f64 },
}

/// One piece of the plan: rate `rate_hz` on `[t0, t1)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatePiece {
    pub t0: f64,
    pub t1: f64,
    /// Demand `d`, m/s^2.
    pub demand: f64,
    /// Planned rate reference, Hz.
    pub rate_hz: f64,
}

/// A piecewise-constant control-rate plan over `[0, horizon]`.
#[derive(Debug, Clone, Serialize)]
pub struct RatePlan {
    pub config: RatePlanConfig,
    pub horizon: f64,
    /// The scale `c`, Hz per m/s^2.
    pub scale: f64,
    pub pieces: Vec<RatePiece>,
}

impl RatePlan {
    /// Plan rates for `traj` over `[0, horizon]` (the flight's length; the
    /// time after the trajectory ends is hover at the last point).
    pub fn plan(
        traj: &LspbTrajectory,
        horizon: f64,
        cfg: &RatePlanConfig,
    ) -> Result<Self, RatePlanError> {
        let bad = |field, what, value| Err(RatePlanError::Bad { field, what, value });
        for (field, v) in [
            ("rate_min", cfg.rate_min),
            ("rate_max", cfg.rate_max),
            ("budget_hz", cfg.budget_hz),
            ("horizon", horizon),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "positive and finite", v);
            }
        }
        for (field, v) in [
            ("floor_fraction", cfg.floor_fraction),
            ("lead_s", cfg.lead_s),
            ("settle_s", cfg.settle_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "non-negative and finite", v);
            }
        }
        if cfg.rate_min > cfg.rate_max {
            return bad("rate_max", "at least rate_min", cfg.rate_max);
        }
        if !(cfg.rate_min..=cfg.rate_max).contains(&cfg.budget_hz) {
            return Err(RatePlanError::BudgetOutOfRange {
                budget: cfg.budget_hz,
                lo: cfg.rate_min,
                hi: cfg.rate_max,
            });
        }
        let a_bound = traj.limits().a_max.max();
        let floor = (cfg.floor_fraction * a_bound).max(1e-9);
        // Acceleration jumps: at every segment boundary, and at the start
        // (from hover) and at the end (to hover).
        let segs = traj.segments();
        let mut jumps: Vec<(f64, f64)> = Vec::new();
        let mut prev_a = crate::model::Vec3::zeros();
        for s in segs {
            let d = (s.a - prev_a).norm();
            if d > 0.0 {
                jumps.push((s.t0, d));
            }
            prev_a = s.a;
        }
        if prev_a.norm() > 0.0 {
            jumps.push((traj.duration(), prev_a.norm()));
        }
        // Breakpoints: segment ends, window ends, horizon.
        let mut br = vec![0.0, horizon];
        for s in segs {
            br.push(s.t0);
            br.push(s.t1);
        }
        for &(t, _) in &jumps {
            br.push(t - cfg.lead_s);
            br.push(t + cfg.settle_s);
        }
        br.retain(|t| t.is_finite() && *t >= 0.0 && *t <= horizon);
        br.sort_by(f64::total_cmp);
        br.dedup_by(|a, b| (*a - *b).abs() <= 1e-12);
        let mut pieces = Vec::with_capacity(br.len());
        for w in br.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            if t1 <= t0 {
                continue;
            }
            let tm = 0.5 * (t0 + t1);
            let (_, _, a) = traj.sample(tm);
            let mut d = floor + a.norm();
            for &(tj, dj) in &jumps {
                if tm >= tj - cfg.lead_s && tm < tj + cfg.settle_s {
                    d += dj;
                }
            }
            pieces.push(RatePiece {
                t0,
                t1,
                demand: d,
                rate_hz: 0.0,
            });
        }
        let avg = |c: f64, pieces: &[RatePiece]| {
            pieces
                .iter()
                .map(|p| (p.t1 - p.t0) * (c * p.demand).clamp(cfg.rate_min, cfg.rate_max))
                .sum::<f64>()
                / horizon
        };
        // avg(c) is continuous and non-decreasing from rate_min (c = 0) to
        // rate_max (c large): bisect for the budget.
        let (mut lo, mut hi) = (0.0, cfg.rate_max / floor);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if avg(mid, &pieces) < cfg.budget_hz {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-14 * hi {
                break;
            }
        }
        let scale = 0.5 * (lo + hi);
        for p in &mut pieces {
            p.rate_hz = (scale * p.demand).clamp(cfg.rate_min, cfg.rate_max);
        }
        Ok(RatePlan {
            config: *cfg,
            horizon,
            scale,
            pieces,
        })
    }

    /// The planned rate at `t`, Hz (the first piece before 0, the last after
    /// the horizon).
    pub fn rate_at(&self, t: f64) -> f64 {
        let i = self.pieces.partition_point(|p| p.t1 <= t);
        self.pieces
            .get(i.min(self.pieces.len().saturating_sub(1)))
            .map(|p| p.rate_hz)
            .unwrap_or(self.config.budget_hz)
    }

    /// Time average of the plan over `[0, horizon]`, Hz.
    pub fn average(&self) -> f64 {
        self.pieces
            .iter()
            .map(|p| (p.t1 - p.t0) * p.rate_hz)
            .sum::<f64>()
            / self.horizon
    }

    /// Time-average planned rate over the part of `[0, horizon]` where
    /// `pred(t)` holds (tested at piece midpoints), Hz; NaN if nowhere.
    pub fn average_where(&self, pred: impl Fn(f64) -> bool) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for p in &self.pieces {
            if pred(0.5 * (p.t0 + p.t1)) {
                num += (p.t1 - p.t0) * p.rate_hz;
                den += p.t1 - p.t0;
            }
        }
        if den > 0.0 {
            num / den
        } else {
            f64::NAN
        }
    }
}
