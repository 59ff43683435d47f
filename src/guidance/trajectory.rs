//! The `trajectory` reference mode: the thesis Chapter 5 LSPB trajectory
//! ([`crate::guidance::lspb`]) as a [`ReferenceSource`], sampled in closed
//! form at every control instant and at every grid sample time.
//!
//! At time `t` the reference is the trajectory's position, velocity and
//! acceleration `(p, v, a)(t)`; the controller tracks position and velocity
//! and feeds the acceleration forward (see [`crate::control::physical`]).
//! After the trajectory ends the last point is held at rest.
//!
//! # The feed-forward acceleration is a window average
//!
//! LSPB accelerations are steps, and every blend runs at the acceleration
//! bound (eq. 5.3), so a blend on a slow leg is short: 13 ms on the 10 s step
//! mission, shorter than a 30 Hz hold. Sampled at one control instant and held
//! for the period, such a pulse would be applied several times too long, or
//! missed. `Reference::acceleration` is therefore the mean acceleration over a
//! window of [`FF_WINDOW_S`] centred at `t`, `(v(t + w/2) - v(t - w/2)) / w`
//! (exact: `v` is piecewise linear), which equals `a(t)` wherever the window
//! lies inside one segment and spreads a short pulse over the window with the
//! same velocity change. Position and velocity are the exact samples.
//!
//! # The straight leg for the metrics
//!
//! TE and MSE (thesis eqs. 4.4, 3.7) measure the distance to the line through
//! `Reference::leg_start` and `Reference::position`. Here `position` is the
//! trajectory point (the controller must track it), so `leg_start` is set to
//! `position - (q_{j+1} - q_j)`, `q_j -> q_{j+1}` the straight leg `j` of the
//! planned path that the trajectory is on at `t` ([`LspbTrajectory::leg_at`]).
//! The metric line is then parallel to leg `j` through the trajectory point:
//! on every linear segment and in the final hold it IS the leg line (the
//! linear segments lie on their legs, eq. 5.13), so TE/MSE are the thesis's
//! straight-line metrics there; in a blend the line is offset from the leg by
//! the trajectory's own rounding of the corner (its Table 5.1 cross-track
//! error). The `tracking` experiment therefore also reports a mode-independent
//! distance to the mission polyline. With pseudo waypoints the
//! legs are those of the pseudo path (as in the thesis's Table 5.2).
//!
//! # Active waypoint and per-waypoint rate references
//!
//! Mission waypoint `k` is the active one from the time the straight-line
//! path is at waypoint `k - 1` (the start for `k = 0`) until it is at waypoint
//! `k` (with pseudo waypoints: the time the trajectory passes through them),
//! and the last one from then on. This is the `timed` mode's meaning (thesis
//! 3.6.2: waypoint `k` is the reference on the leg that leads to it). A
//! waypoint's `rate_ref` from the mission file is the rate reference while it
//! is active, in both modes, and overrides a [`RatePlan`] there.

use super::lspb::{Limits, LspbError, LspbTrajectory, MissionTiming, SegmentKind};
use super::mission::Mission;
use super::rate_plan::RatePlan;
use super::{Reference, ReferenceSource};
use crate::model::{PhysState, Vec3, VehicleParams};
use serde::Serialize;

/// Width of the window the feed-forward acceleration is averaged over, s
/// (module docs): one hold at 10 Hz.
pub const FF_WINDOW_S: f64 = 0.1;

/// Mission time of a trajectory reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryTiming {
    /// The minimum feasible mission time ([`MissionTiming::Minimum`]).
    Minimum,
    /// A mission time, s; below the minimum it is an error that carries the
    /// minimum ([`LspbError::BelowMinimum`]), never a silent clamp.
    Total(f64),
}

impl TrajectoryTiming {
    pub fn mission_timing(&self) -> MissionTiming {
        match self {
            TrajectoryTiming::Minimum => MissionTiming::Minimum,
            TrajectoryTiming::Total(t) => MissionTiming::Total(*t),
        }
    }
}

/// Why a trajectory reference could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("trajectory for mission {mission:?}: {error}")]
    Plan { mission: String, error: LspbError },
    #[error(
        "trajectory for mission {mission:?} starts at the mission start {start:?}, but the vehicle starts at {initial:?}"
    )]
    StartMismatch {
        mission: String,
        start: [f64; 3],
        initial: [f64; 3],
    },
}

/// Plan the LSPB trajectory of a mission with the thesis's limits for the
/// vehicle ([`Limits::from_vehicle`]).
pub fn plan_mission(
    mission: &Mission,
    vehicle: &VehicleParams,
    timing: TrajectoryTiming,
    pseudo: bool,
) -> Result<LspbTrajectory, TrajectoryError> {
    let err = |error| TrajectoryError::Plan {
        mission: mission.name.clone(),
        error,
    };
    let limits = Limits::from_vehicle(vehicle).map_err(err)?;
    LspbTrajectory::from_mission(mission, &limits, &timing.mission_timing(), pseudo).map_err(err)
}

/// The `trajectory` reference mode (module docs).
#[derive(Debug, Clone)]
pub struct TrajectoryReference {
    traj: LspbTrajectory,
    /// Time at which each mission waypoint is reached (module docs), s.
    arrivals: Vec<f64>,
    rate_refs: Vec<Option<f64>>,
    plan: Option<RatePlan>,
}

impl TrajectoryReference {
    /// Plan a mission's trajectory (see [`plan_mission`]) and wrap it.
    pub fn new(
        mission: &Mission,
        vehicle: &VehicleParams,
        timing: TrajectoryTiming,
        pseudo: bool,
    ) -> Result<Self, TrajectoryError> {
        let traj = plan_mission(mission, vehicle, timing, pseudo)?;
        Ok(Self::from_trajectory(traj, mission))
    }

    /// Wrap a trajectory planned from `mission` (its start and waypoints, in
    /// order, as [`LspbTrajectory::from_mission`] does).
    pub fn from_trajectory(traj: LspbTrajectory, mission: &Mission) -> Self {
        let arrivals = arrival_times(&traj, mission);
        TrajectoryReference {
            traj,
            arrivals,
            rate_refs: mission.waypoints.iter().map(|w| w.rate_ref).collect(),
            plan: None,
        }
    }

    /// Follow a control-rate plan (overridden by per-waypoint `rate_ref`s).
    pub fn with_rate_plan(mut self, plan: RatePlan) -> Self {
        self.plan = Some(plan);
        self
    }

    pub fn trajectory(&self) -> &LspbTrajectory {
        &self.traj
    }

    pub fn rate_plan(&self) -> Option<&RatePlan> {
        self.plan.as_ref()
    }

    /// Time each mission waypoint is reached (module docs), s.
    pub fn arrivals(&self) -> &[f64] {
        &self.arrivals
    }

    /// Index of the mission waypoint active at `t` (module docs).
    pub fn waypoint_at(&self, t: f64) -> usize {
        let n = self.arrivals.len();
        self.arrivals.partition_point(|&a| a <= t).min(n - 1)
    }

    /// The straight leg `(q_j, q_{j+1})` of the planned path the trajectory
    /// is on at `t` (the last leg after the end).
    pub fn leg_at(&self, t: f64) -> (Vec3, Vec3) {
        let path = self.traj.path_points();
        let j = self.traj.leg_at(t).min(path.len() - 2);
        (path[j], path[j + 1])
    }

    /// The mean trajectory acceleration over the window of [`FF_WINDOW_S`]
    /// centred at `t` (module docs), m/s^2.
    pub fn feedforward_acceleration(&self, t: f64) -> Vec3 {
        let h = 0.5 * FF_WINDOW_S;
        (self.traj.sample(t + h).1 - self.traj.sample(t - h).1) / FF_WINDOW_S
    }

    /// The rate reference at `t`: the active waypoint's `rate_ref`, else the
    /// plan's, else none.
    pub fn rate_ref_at(&self, t: f64) -> Option<f64> {
        self.rate_refs[self.waypoint_at(t)].or_else(|| self.plan.as_ref().map(|p| p.rate_at(t)))
    }
}

impl ReferenceSource for TrajectoryReference {
    fn at(&mut self, t: f64, _state: &PhysState) -> Reference {
        let (position, velocity, _) = self.traj.sample(t);
        let acceleration = self.feedforward_acceleration(t);
        let (q0, q1) = self.leg_at(t);
        Reference {
            position,
            velocity,
            acceleration,
            leg_start: position - (q1 - q0),
            waypoint: self.waypoint_at(t),
            rate_ref: self.rate_ref_at(t),
        }
    }
}

/// Arrival time of each mission waypoint. Without pseudo waypoints: the
/// time the straight-line path is at it ([`LspbTrajectory::point_times`]).
/// With them: the time the trajectory passes through it on a linear segment
/// (Algorithm 3 puts each interior waypoint on one), else its closest
/// approach after the previous arrival. The last waypoint: the end.
fn arrival_times(traj: &LspbTrajectory, mission: &Mission) -> Vec<f64> {
    let cleaned = traj.waypoints();
    let times = traj.point_times();
    let last = cleaned.len() - 1;
    let mut out = Vec::with_capacity(mission.waypoints.len());
    let mut ci = 0usize;
    let mut prev = 0.0f64;
    for w in &mission.waypoints {
        let p = w.position;
        // Consecutive duplicates were merged by the planner with this rule.
        let dup = (p - cleaned[ci]).norm() <= 1e-9 * (1.0 + cleaned[ci].norm());
        if !dup && ci < last {
            ci += 1;
        }
        let t = if dup {
            prev
        } else if ci == last {
            traj.duration()
        } else if !traj.pseudo() {
            times[ci]
        } else {
            pass_time(traj, &p, prev)
        };
        prev = t.max(prev);
        out.push(prev);
    }
    out
}

/// When a pseudo trajectory passes through `p` after `after`.
fn pass_time(traj: &LspbTrajectory, p: &Vec3, after: f64) -> f64 {
    let scale = 1.0 + p.norm();
    for s in traj.segments() {
        if s.kind != SegmentKind::Linear || s.t1 < after {
            continue;
        }
        let vv = s.v0.norm_squared();
        if vv <= 0.0 {
            continue;
        }
        let t = s.t0 + (p - s.p0).dot(&s.v0) / vv;
        if t >= s.t0 - 1e-9 && t <= s.t1 + 1e-9 && t >= after {
            let (q, _, _) = s.eval(t);
            if (q - p).norm() <= 1e-6 * scale {
                return t;
            }
        }
    }
    // Closest approach on a 1 ms grid.
    let (mut best_t, mut best_d) = (after, f64::INFINITY);
    let n = ((traj.duration() - after) / 1e-3).ceil().max(0.0) as usize;
    for i in 0..=n {
        let t = (after + i as f64 * 1e-3).min(traj.duration());
        let d = (traj.sample(t).0 - p).norm();
        if d < best_d {
            best_d = d;
            best_t = t;
        }
    }
    best_t
}
