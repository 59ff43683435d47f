//! How the leg times are chosen: the timing modes, and the search for the
//! smallest feasible scale of the full-speed leg times (the minimum mission
//! time) with the plan it gives.

use super::plan::{self, Adjustment, RepairRule, Violation};
use super::segment::build;
use super::{Limits, LspbError, LspbTrajectory};
use crate::model::Vec3;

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

/// The minimum feasible mission time for `points` under `limits` (see
/// [`MissionTiming::Minimum`]), s.
pub fn minimum_time(points: &[Vec3], limits: &Limits, pseudo: bool) -> Result<f64, LspbError> {
    let limits = Limits::new(limits.v_max, limits.a_max)?;
    let pts = clean_points(points)?;
    let tau: f64 = plan::speed_leg_times(&pts, &limits).iter().sum();
    Ok(min_scale(&pts, &limits, pseudo)? * tau)
}

pub(super) fn infeasible(lim: &Limits) -> impl Fn(Violation) -> LspbError + '_ {
    move |v| LspbError::Infeasible(v.describe(lim.v_max))
}

/// Validate and merge consecutive duplicates (closer than 1e-9 m relative).
pub(super) fn clean_points(points: &[Vec3]) -> Result<Vec<Vec3>, LspbError> {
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
pub(super) fn scaled(
    pts: &[Vec3],
    lim: &Limits,
    s: f64,
    pseudo: bool,
) -> Result<LspbTrajectory, Violation> {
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
pub(super) fn min_scale(pts: &[Vec3], lim: &Limits, pseudo: bool) -> Result<f64, LspbError> {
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

pub(super) fn plan_legs(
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
