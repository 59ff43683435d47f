//! The closed-form pieces of a planned trajectory: blends and linear
//! segments in time order (eqs. 5.13, 5.14), built from a plan's solution.

use super::plan::{Adjustment, Solution};
use super::{Limits, LspbTrajectory};
use crate::model::Vec3;
use serde::Serialize;

/// Blend or linear segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentKind {
    /// Constant acceleration (eq. 5.14).
    Blend,
    /// Constant velocity (eq. 5.13).
    Linear,
}

/// One piece of the trajectory: `p(t) = p0 + v0 (t - t0) + a (t - t0)^2 / 2`
/// for `t0 <= t <= t1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    pub kind: SegmentKind,
    /// Start and end time, s.
    pub t0: f64,
    pub t1: f64,
    /// Position and velocity at `t0`.
    pub p0: Vec3,
    pub v0: Vec3,
    /// Constant acceleration (zero on linear segments).
    pub a: Vec3,
    /// For a linear segment the leg index; for a blend the index of the path
    /// point it rounds (0 = start, `n` = end).
    pub index: usize,
}

impl Segment {
    /// Position, velocity and acceleration at `t` (not clamped to the segment).
    pub fn eval(&self, t: f64) -> (Vec3, Vec3, Vec3) {
        let s = t - self.t0;
        (
            self.p0 + self.v0 * s + self.a * (0.5 * s * s),
            self.v0 + self.a * s,
            self.a,
        )
    }
}

/// Turn a solution into time-ordered closed-form segments (eqs. 5.13, 5.14).
///
/// Leg `j`'s linear segment lies on the line through path points `j` and
/// `j + 1` and is at point `j + 1` at the time `T_{j+1}` (sum of leg times up to
/// it). Interior blend `j` spans `T_j -/+ t_blend,j / 2`, from `p_j - v_{j-1}
/// t_blend,j / 2` to `p_j + v_j t_blend,j / 2` (the blend points of 5.3.1); the
/// start blend spans `[0, t_blend,0]` from rest at `p_0`, the stop blend
/// `[T - t_blend,n, T]` to rest at `p_n`.
#[allow(clippy::too_many_arguments)]
pub(super) fn build(
    waypoints: &[Vec3],
    path: Vec<Vec3>,
    pseudo: bool,
    lim: &Limits,
    legs: Vec<f64>,
    sol: Solution,
    scale: f64,
    adjustments: Vec<Adjustment>,
) -> LspbTrajectory {
    let n = legs.len();
    let mut times = Vec::with_capacity(n + 1);
    let mut acc = 0.0;
    times.push(0.0);
    for t in &legs {
        acc += t;
        times.push(acc);
    }
    let duration = acc;
    let tb = &sol.tb;
    let v = &sol.v;
    // Line of leg j through an anchor point at a known time: the first leg is
    // at p_1 at T_1 (eq. 5.7), the last at p_{n-1} at T_{n-1} (eq. 5.11; it
    // reaches p_n at T - t_blend,n / 2), intermediate legs at both ends (5.1),
    // and a single leg leaves p_0 at t_blend,0 / 2.
    let line = |j: usize, t: f64| {
        let (p, at) = if n == 1 {
            (path[0], tb[0] / 2.0)
        } else if j == n - 1 {
            (path[j], times[j])
        } else {
            (path[j + 1], times[j + 1])
        };
        p + v[j] * (t - at)
    };
    let mut segs = Vec::with_capacity(2 * n + 1);
    let mut push = |s: Segment| {
        if s.t1 > s.t0 {
            segs.push(s);
        }
    };
    for j in 0..=n {
        // Blend at point j.
        let (t0, t1, p0, v0, a) = if j == 0 {
            (
                0.0,
                tb[0],
                path[0],
                Vec3::zeros(),
                v[0] / tb[0].max(f64::MIN_POSITIVE),
            )
        } else if j == n {
            let t0 = duration - tb[n];
            (
                t0,
                duration,
                line(n - 1, t0),
                v[n - 1],
                -v[n - 1] / tb[n].max(f64::MIN_POSITIVE),
            )
        } else {
            let t0 = times[j] - tb[j] / 2.0;
            let a = (v[j] - v[j - 1]) / tb[j].max(f64::MIN_POSITIVE);
            (
                t0,
                times[j] + tb[j] / 2.0,
                path[j] - v[j - 1] * (tb[j] / 2.0),
                v[j - 1],
                a,
            )
        };
        push(Segment {
            kind: SegmentKind::Blend,
            t0,
            t1,
            p0,
            v0,
            a,
            index: j,
        });
        if j < n {
            // Linear segment of leg j, between blend j and blend j+1.
            let t0 = if j == 0 {
                tb[0]
            } else {
                times[j] + tb[j] / 2.0
            };
            let t1 = if j == n - 1 {
                duration - tb[n]
            } else {
                times[j + 1] - tb[j + 1] / 2.0
            };
            push(Segment {
                kind: SegmentKind::Linear,
                t0,
                t1,
                p0: line(j, t0),
                v0: v[j],
                a: Vec3::zeros(),
                index: j,
            });
        }
    }
    LspbTrajectory {
        limits: *lim,
        waypoints: waypoints.to_vec(),
        path,
        pseudo,
        leg_times: legs,
        point_times: times,
        velocities: sol.v,
        blend_times: sol.tb,
        linear_times: sol.tl,
        segments: segs,
        duration,
        scale,
        adjustments,
    }
}
