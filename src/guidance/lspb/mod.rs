//! LSPB (linear segments with parabolic blends) trajectory generator in R^3,
//! thesis Chapter 5, eqs. 5.1-5.14 and Algorithm 3.
//!
//! A mission's points (its start, then its waypoints) are joined by straight
//! legs. Each leg has a constant-velocity linear segment lying on the leg
//! (eq. 5.13); consecutive linear segments are joined by constant-acceleration
//! blends (eq. 5.14) that round the corner, and the trajectory starts and ends
//! at rest with blends inside the first and last legs (eqs. 5.5-5.12). The
//! blend time of a corner is set by the axis that needs the longest time at
//! its acceleration bound (eq. 5.3), so every axis stays within its own bound.
//!
//! Planning ([`LspbTrajectory::plan`]):
//! 1. leg times from a [`MissionTiming`];
//! 2. velocities, blend and linear times (eqs. 5.1-5.12, [`plan`] module);
//! 3. the plan must touch every leg (no linear time below zero) and keep the
//!    linear speeds within `v_max`; a requested mission time that cannot is an
//!    error carrying the minimum feasible time ([`LspbError::BelowMinimum`]);
//!    explicit leg times ([`MissionTiming::Legs`]) are instead repaired by the
//!    thesis's rules (complex-root fallback, overlap correction) and every
//!    change is reported;
//! 4. optionally, pseudo waypoints (Algorithm 3) so that the trajectory passes
//!    through the interior waypoints, then steps 2-3 again on the new points.
//!
//! The result is closed form per segment: [`LspbTrajectory::sample`] gives
//! position, velocity and acceleration at any time, so the trajectory can be
//! sampled at co-regulated control instants, not only on a grid.

pub mod limits;
pub mod plan;
pub mod segment;
pub mod timing;

pub use limits::{cube_acceleration_bound, Limits, THESIS_MAX_SPEED};
pub use plan::{Adjustment, RepairRule};
pub use segment::{Segment, SegmentKind};
pub use timing::{minimum_time, MissionTiming};

use crate::guidance::mission::Mission;
use crate::model::Vec3;
use serde::Serialize;
use timing::{clean_points, infeasible, min_scale, plan_legs, scaled};

/// Why no trajectory could be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LspbError {
    /// Fewer than two distinct points after merging repeats.
    #[error("a trajectory needs at least two distinct points (got {distinct})")]
    TooFewPoints { distinct: usize },
    /// A coordinate is NaN or infinite (`index` counts the start as 0).
    #[error("point {index} is not finite: {point:?}")]
    NonFinite { index: usize, point: [f64; 3] },
    /// A speed or acceleration bound is not positive and finite, or the
    /// vehicle cannot hover.
    #[error("bad limits: {0}")]
    BadLimits(String),
    /// A mission or leg time is not positive and finite, or the number of
    /// leg times does not match the legs.
    #[error("bad timing: {0}")]
    BadTiming(String),
    /// The requested mission time cannot touch every leg within the limits;
    /// `minimum` is the shortest time that can ([`MissionTiming::Minimum`]).
    #[error(
        "mission time {requested:.4} s is below the minimum feasible {minimum:.4} s{}",
        if *pseudo { " (with pseudo waypoints)" } else { "" }
    )]
    BelowMinimum {
        requested: f64,
        minimum: f64,
        pseudo: bool,
    },
    /// No plan satisfies the limits (the reason names the leg and the limit).
    #[error("no feasible trajectory: {0}")]
    Infeasible(String),
}
/// A planned LSPB trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct LspbTrajectory {
    limits: Limits,
    /// The given points (mission start then waypoints, consecutive duplicates merged).
    waypoints: Vec<Vec3>,
    /// The points planned through: `waypoints`, or the pseudo points.
    path: Vec<Vec3>,
    pseudo: bool,
    leg_times: Vec<f64>,
    /// Time at which the straight-line path reaches each path point.
    point_times: Vec<f64>,
    velocities: Vec<Vec3>,
    blend_times: Vec<f64>,
    linear_times: Vec<f64>,
    segments: Vec<Segment>,
    duration: f64,
    scale: f64,
    adjustments: Vec<Adjustment>,
}

impl LspbTrajectory {
    /// Plan through a mission's start and waypoints (in that order).
    pub fn from_mission(
        mission: &Mission,
        limits: &Limits,
        timing: &MissionTiming,
        pseudo: bool,
    ) -> Result<Self, LspbError> {
        let mut points = Vec::with_capacity(mission.waypoints.len() + 1);
        points.push(mission.start);
        points.extend(mission.waypoints.iter().map(|w| w.position));
        Self::plan(&points, limits, timing, pseudo)
    }

    /// Plan through `points` (at least two distinct; consecutive duplicates are
    /// merged) with the given timing, optionally with pseudo waypoints so that
    /// the trajectory passes through the interior points (Algorithm 3).
    ///
    /// With pseudo waypoints the leg times are first used to plan through the
    /// original points, whose blends place the pseudo points and give their
    /// leg times (see `plan::pseudo_points`); both plans must be feasible.
    pub fn plan(
        points: &[Vec3],
        limits: &Limits,
        timing: &MissionTiming,
        pseudo: bool,
    ) -> Result<Self, LspbError> {
        let limits = Limits::new(limits.v_max, limits.a_max)?;
        let pts = clean_points(points)?;
        match timing {
            MissionTiming::Legs(legs) => plan_legs(&pts, &limits, legs, pseudo),
            MissionTiming::Speed => {
                let s = match scaled(&pts, &limits, 1.0, pseudo) {
                    Ok(_) => 1.0,
                    Err(_) => min_scale(&pts, &limits, pseudo)?,
                };
                scaled(&pts, &limits, s, pseudo).map_err(infeasible(&limits))
            }
            MissionTiming::Minimum => {
                let s = min_scale(&pts, &limits, pseudo)?;
                scaled(&pts, &limits, s, pseudo).map_err(infeasible(&limits))
            }
            MissionTiming::Total(t) => {
                if !(t.is_finite() && *t > 0.0) {
                    return Err(LspbError::BadTiming(format!(
                        "mission time must be a positive, finite number of seconds (got {t})"
                    )));
                }
                let tau: f64 = plan::speed_leg_times(&pts, &limits).iter().sum();
                match scaled(&pts, &limits, t / tau, pseudo) {
                    Ok(traj) => Ok(traj),
                    Err(v) => {
                        let minimum = min_scale(&pts, &limits, pseudo)? * tau;
                        if *t < minimum {
                            Err(LspbError::BelowMinimum {
                                requested: *t,
                                minimum,
                                pseudo,
                            })
                        } else {
                            Err(infeasible(&limits)(v))
                        }
                    }
                }
            }
        }
    }

    /// Position, velocity and acceleration at time `t`, s. Segments are taken
    /// as `[t0, t1)`, so at a boundary the acceleration is that of the later
    /// segment (at `t = 0` the start blend's). Before 0 and from
    /// [`Self::duration`] on, the vehicle is at rest at the first or last point.
    pub fn sample(&self, t: f64) -> (Vec3, Vec3, Vec3) {
        let first = self.path[0];
        let last = *self.path.last().unwrap_or(&first);
        if t.is_nan() || t < 0.0 {
            return (first, Vec3::zeros(), Vec3::zeros());
        }
        if t >= self.duration {
            return (last, Vec3::zeros(), Vec3::zeros());
        }
        match self.segment_at(t) {
            Some(seg) => seg.eval(t),
            None => (last, Vec3::zeros(), Vec3::zeros()),
        }
    }

    /// The segment containing `t` (`t0 <= t < t1`), if `0 <= t < duration`.
    pub fn segment_at(&self, t: f64) -> Option<&Segment> {
        if !(t >= 0.0 && t < self.duration) {
            return None;
        }
        let i = self.segments.partition_point(|s| s.t1 <= t);
        self.segments.get(i)
    }

    /// Whether `t` falls in a blend region (false outside `[0, duration)`).
    pub fn is_blend(&self, t: f64) -> bool {
        self.segment_at(t)
            .is_some_and(|s| s.kind == SegmentKind::Blend)
    }

    /// Index of the path leg active at `t`: leg `j` runs from the time the
    /// straight-line path is at point `j` to the time it is at point `j + 1`.
    pub fn leg_at(&self, t: f64) -> usize {
        let n = self.leg_times.len();
        match self.point_times.partition_point(|&s| s <= t) {
            0 => 0,
            k => (k - 1).min(n - 1),
        }
    }

    /// Mission time, s (the sum of the leg times).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The segments in time order (zero-length blends and linear segments omitted).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The trajectory as drawable pieces, one per segment in time order:
    /// its kind and positions sampled at most `max_dt` apart, both ends
    /// included (consecutive pieces share their end point). For viewers that
    /// colour blends apart from linear segments, as Figs. 5.2-5.5 do.
    pub fn sampled_pieces(&self, max_dt: f64) -> Vec<(SegmentKind, Vec<Vec3>)> {
        let max_dt = if max_dt.is_finite() && max_dt > 0.0 {
            max_dt
        } else {
            0.01
        };
        self.segments
            .iter()
            .map(|seg| {
                let span = seg.t1 - seg.t0;
                let n = ((span / max_dt).ceil() as usize).clamp(1, 10_000);
                let points = (0..=n)
                    .map(|k| seg.eval(seg.t0 + span * k as f64 / n as f64).0)
                    .collect();
                (seg.kind, points)
            })
            .collect()
    }

    /// The given points (start, then waypoints; consecutive duplicates merged).
    pub fn waypoints(&self) -> &[Vec3] {
        &self.waypoints
    }

    /// The points the trajectory is planned through: the waypoints, or with
    /// pseudo waypoints the pseudo path (its straight legs are the reference of
    /// the Table 5.2 cross-track error).
    pub fn path_points(&self) -> &[Vec3] {
        &self.path
    }

    /// Whether pseudo waypoints were used.
    pub fn pseudo(&self) -> bool {
        self.pseudo
    }

    /// Leg times of the path, s.
    pub fn leg_times(&self) -> &[f64] {
        &self.leg_times
    }

    /// Time at which the straight-line path is at each path point, s.
    pub fn point_times(&self) -> &[f64] {
        &self.point_times
    }

    /// Linear-segment velocity of each leg, m/s.
    pub fn leg_velocities(&self) -> &[Vec3] {
        &self.velocities
    }

    /// Blend duration at each path point (start and end included), s.
    pub fn blend_times(&self) -> &[f64] {
        &self.blend_times
    }

    /// Linear-segment duration of each leg, s.
    pub fn linear_times(&self) -> &[f64] {
        &self.linear_times
    }

    /// Total time in blends and in linear segments, s.
    pub fn time_split(&self) -> (f64, f64) {
        let blend: f64 = self
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Blend)
            .map(|s| s.t1 - s.t0)
            .sum();
        (blend, self.duration - blend)
    }

    /// The limits planned with.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The time scale `s` of the leg times relative to full speed (see
    /// [`MissionTiming`]); 0 for explicit leg times.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Changes the repair made to explicit leg times ([`MissionTiming::Legs`]).
    pub fn adjustments(&self) -> &[Adjustment] {
        &self.adjustments
    }
}

#[cfg(test)]
mod tests;
