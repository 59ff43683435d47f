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

pub mod plan;

pub use plan::{Adjustment, RepairRule};

use crate::guidance::mission::Mission;
use crate::model::{Vec3, VehicleParams};
use plan::{Solution, Violation};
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

/// How the leg times are chosen.
///
/// All three automatic choices use one family of leg times, `t_leg,j = s *
/// tau_j`, where `tau` are the leg times at the speed limit (intermediate legs
/// `L_j / v_max`, first and last legs plus half the time to reach `v_max` from
/// rest). A mission time `T` is distributed over the legs by `s = T / sum(tau)`:
/// every leg is flown at the same fraction of its full-speed time, so the
/// legs' linear speeds stay in proportion.
#[derive(Debug, Clone, PartialEq)]
pub enum MissionTiming {
    /// Leg times from the maximum speed (`s = 1`, the thesis's "maximum
    /// velocity and distances"). If the legs are too short to be touched at
    /// full speed, the times are lengthened to the minimum (visible as
    /// [`LspbTrajectory::scale`] > 1).
    Speed,
    /// A user mission time, s, distributed as above. Below the minimum it is
    /// an error ([`LspbError::BelowMinimum`]), never a silent clamp.
    Total(f64),
    /// The minimum feasible mission time within the family: the smallest `s`
    /// at which every leg is touched and every speed is within `v_max`. The
    /// thesis calls it "sub-optimal": leg times varied independently could do
    /// better.
    Minimum,
    /// Explicit leg times, s (one per leg), lengthened where infeasible by the
    /// thesis's rules (complex-root fallback, overlap correction, plus a speed
    /// rule; see [`RepairRule`]); every change is reported in
    /// [`LspbTrajectory::adjustments`]. With pseudo waypoints, if the repaired
    /// legs leave no room for them, all leg times grow by 5 % steps
    /// ([`RepairRule::PseudoRoom`]).
    Legs(Vec<f64>),
}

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

/// The minimum feasible mission time for `points` under `limits` (see
/// [`MissionTiming::Minimum`]), s.
pub fn minimum_time(points: &[Vec3], limits: &Limits, pseudo: bool) -> Result<f64, LspbError> {
    let limits = Limits::new(limits.v_max, limits.a_max)?;
    let pts = clean_points(points)?;
    let tau: f64 = plan::speed_leg_times(&pts, &limits).iter().sum();
    Ok(min_scale(&pts, &limits, pseudo)? * tau)
}

fn infeasible(lim: &Limits) -> impl Fn(Violation) -> LspbError + '_ {
    move |v| LspbError::Infeasible(v.describe(lim.v_max))
}

/// Validate and merge consecutive duplicates (closer than 1e-9 m relative).
fn clean_points(points: &[Vec3]) -> Result<Vec<Vec3>, LspbError> {
    let mut out: Vec<Vec3> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(LspbError::NonFinite {
                index: i,
                point: [p.x, p.y, p.z],
            });
        }
        match out.last() {
            Some(q) if (p - q).norm() <= 1e-9 * (1.0 + q.norm()) => {}
            _ => out.push(*p),
        }
    }
    if out.len() < 2 {
        return Err(LspbError::TooFewPoints {
            distinct: out.len(),
        });
    }
    Ok(out)
}

/// Plan with leg times `s * tau`; with pseudo waypoints, plan the original
/// points with them, then the pseudo points with the leg times derived from
/// that plan.
fn scaled(pts: &[Vec3], lim: &Limits, s: f64, pseudo: bool) -> Result<LspbTrajectory, Violation> {
    let tau = plan::speed_leg_times(pts, lim);
    let legs: Vec<f64> = tau.iter().map(|t| t * s).collect();
    let sol = plan::solve_feasible(pts, &legs, lim)?;
    if !pseudo {
        return Ok(build(
            pts,
            pts.to_vec(),
            false,
            lim,
            legs,
            sol,
            s,
            Vec::new(),
        ));
    }
    let (ppts, plegs, psol) = plan::pseudo_plan(pts, &legs, &sol, lim)?;
    Ok(build(pts, ppts, true, lim, plegs, psol, s, Vec::new()))
}

/// The smallest feasible scale `s`, found by doubling/halving to bracket it
/// and 80 bisection steps. Feasibility is assumed monotone in `s` (longer leg
/// times lower every speed and shorten every interior blend); the returned
/// scale is always one at which the plan was found feasible.
fn min_scale(pts: &[Vec3], lim: &Limits, pseudo: bool) -> Result<f64, LspbError> {
    let feasible = |s: f64| scaled(pts, lim, s, pseudo).is_ok();
    let mut hi = 1.0;
    while !feasible(hi) {
        hi *= 2.0;
        if hi > 1e9 {
            let why = scaled(pts, lim, hi, pseudo)
                .err()
                .map(|v| v.describe(lim.v_max))
                .unwrap_or_default();
            return Err(LspbError::Infeasible(format!(
                "no mission time up to 1e9 times the full-speed time works: {why}"
            )));
        }
    }
    let mut lo = hi / 2.0;
    while feasible(lo) {
        hi = lo;
        lo /= 2.0;
        if lo < 1e-12 {
            return Ok(hi);
        }
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    Ok(hi)
}

fn plan_legs(
    pts: &[Vec3],
    lim: &Limits,
    legs: &[f64],
    pseudo: bool,
) -> Result<LspbTrajectory, LspbError> {
    if legs.len() != pts.len() - 1 {
        return Err(LspbError::BadTiming(format!(
            "{} leg times given for {} legs (after merging repeated points)",
            legs.len(),
            pts.len() - 1
        )));
    }
    if let Some(i) = legs.iter().position(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(LspbError::BadTiming(format!(
            "leg time {i} must be a positive, finite number of seconds (got {})",
            legs[i]
        )));
    }
    let (mut legs, mut log) = plan::repair(pts, legs, lim).map_err(LspbError::Infeasible)?;
    let sol = plan::solve_feasible(pts, &legs, lim).map_err(infeasible(lim))?;
    if !pseudo {
        return Ok(build(pts, pts.to_vec(), false, lim, legs, sol, 0.0, log));
    }
    // The pseudo plan may need more room than the repaired legs leave: then
    // every leg time grows by 5 % until it fits (each step is logged).
    for _ in 0..200 {
        let sol = plan::solve_feasible(pts, &legs, lim).map_err(infeasible(lim))?;
        match plan::pseudo_plan(pts, &legs, &sol, lim) {
            Ok((ppts, plegs, psol)) => {
                return Ok(build(pts, ppts, true, lim, plegs, psol, 0.0, log));
            }
            Err(_) => {
                for (j, t) in legs.iter_mut().enumerate() {
                    log.push(Adjustment {
                        leg: j,
                        rule: RepairRule::PseudoRoom,
                        from: *t,
                        to: *t * 1.05,
                    });
                    *t *= 1.05;
                }
            }
        }
    }
    Err(LspbError::Infeasible(
        "no room for pseudo waypoints even with the leg times grown 1.05^200-fold".into(),
    ))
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
fn build(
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

#[cfg(test)]
mod tests;
