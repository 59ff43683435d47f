//! The planning equations of thesis 5.3.1 for fixed leg times: leg velocities,
//! blend times and linear times (eqs. 5.1-5.12), the feasibility test, the
//! thesis's repair of infeasible leg times (the fallback for complex roots of
//! 5.6/5.10 and the correction of overlapping blends), the time scaling used
//! by [`super::MissionTiming`], and the pseudo waypoints of Algorithm 3.

use super::Limits;
use crate::model::Vec3;

/// Relative slack of the feasibility tests (speed, linear times): values this
/// close to a bound count as on it, so the planned minimum time is itself
/// feasible after rounding.
pub(crate) const FEAS_REL: f64 = 1e-9;

/// Leg velocities, blend times and linear times for one set of leg times.
#[derive(Debug, Clone)]
pub(crate) struct Solution {
    /// Linear-segment velocity of each leg, m/s (`n` entries).
    pub v: Vec<Vec3>,
    /// Blend duration at each path point, s (`n + 1` entries; the first and
    /// last are the start and stop blends that lie wholly inside their legs).
    pub tb: Vec<f64>,
    /// Linear-segment duration of each leg, s (`n`; negative = overlapping blends).
    pub tl: Vec<f64>,
}

/// Why a set of leg times does not give a trajectory within the limits.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Violation {
    /// Eq. 5.6 (first leg), 5.10 (last leg) or the single-leg trapezoid has a
    /// complex root: the leg is too short in time to reach its end at the
    /// acceleration bound. `needed` is the shortest leg time with a real root.
    Complex { leg: usize, needed: f64 },
    /// The linear segment of `leg` is lost (adjacent blends overlap).
    Overlap { leg: usize, t_linear: f64 },
    /// The linear speed of `leg` exceeds the speed limit.
    Speed { leg: usize, speed: f64 },
    /// The original blends leave no room for the pseudo waypoints (a pseudo
    /// leg of zero length or time), or a waypoint could not be put on a
    /// linear segment of the pseudo plan.
    NoRoom,
}

impl Violation {
    pub fn describe(&self, v_max: f64) -> String {
        match self {
            Violation::Complex { leg, needed } => format!(
                "leg {leg} is too short in time for the acceleration bound (eq. 5.6/5.10 complex; it needs at least {needed:.4} s)"
            ),
            Violation::Overlap { leg, t_linear } => format!(
                "the blends around leg {leg} overlap (its linear time would be {t_linear:.4} s)"
            ),
            Violation::Speed { leg, speed } => {
                format!("leg {leg} needs {speed:.4} m/s, above the {v_max} m/s limit")
            }
            Violation::NoRoom => {
                "the blends leave no room to put every waypoint on a linear segment with pseudo waypoints".to_string()
            }
        }
    }
}

/// Largest per-axis ratio `|x_k| / a_k`, the quantity that sets a common
/// blend time when every axis must stay within its own bound (eq. 5.3: each
/// component is divided by its own component of `a_max`, then the max).
fn axis_ratio(x: &Vec3, a: &Vec3) -> f64 {
    (0..3).map(|k| x[k].abs() / a[k]).fold(0.0, f64::max)
}

/// Smaller root of `t^2 / 2 - T t + D = 0`, i.e. `T - sqrt(T^2 - 2 D)` (eqs.
/// 5.6, 5.10 with `D = |p_{j+1} - p_j| / a_max` on the limiting axis), in the
/// cancellation-free form `2 D / (T + sqrt(T^2 - 2 D))`. `None` when complex.
fn end_leg_blend(t_leg: f64, d: f64) -> Option<f64> {
    let disc = t_leg * t_leg - 2.0 * d;
    if disc < 0.0 {
        None
    } else if d == 0.0 {
        Some(0.0)
    } else {
        Some(2.0 * d / (t_leg + disc.sqrt()))
    }
}

/// Eqs. 5.1-5.12 for `points` (`n + 1`, consecutive points distinct) and
/// `legs` (`n` leg times). A single leg (first and last at once) is the
/// trapezoidal profile `d = v (T - t_b)`, `v = a t_b`, so
/// `t_b = T/2 - sqrt(T^2/4 - D)`.
///
/// Timing convention (as in the LSPB of the thesis ref. 44): interior blend `j` is centred
/// on the time at which the straight-line path reaches waypoint `j` (the sum
/// of the earlier leg times); the start and stop blends lie inside the first
/// and last legs. The mission therefore lasts exactly the sum of the leg times.
pub(crate) fn solve(points: &[Vec3], legs: &[f64], lim: &Limits) -> Result<Solution, Violation> {
    let n = legs.len();
    debug_assert_eq!(points.len(), n + 1);
    let a = &lim.a_max;
    let d: Vec<Vec3> = (0..n).map(|j| points[j + 1] - points[j]).collect();
    let mut v = vec![Vec3::zeros(); n];
    let mut tb = vec![0.0; n + 1];
    let mut tl = vec![0.0; n];
    if n == 1 {
        let t = legs[0];
        let dd = axis_ratio(&d[0], a);
        let disc = t * t / 4.0 - dd;
        if disc < 0.0 {
            return Err(Violation::Complex {
                leg: 0,
                needed: 2.0 * dd.sqrt(),
            });
        }
        let b = if dd == 0.0 {
            0.0
        } else {
            dd / (t / 2.0 + disc.sqrt())
        };
        v[0] = d[0] / (t - b);
        tb[0] = b;
        tb[1] = b;
        tl[0] = t - 2.0 * b;
        return Ok(Solution { v, tb, tl });
    }
    // First leg, eqs. 5.5-5.7.
    let d1 = axis_ratio(&d[0], a);
    tb[0] = end_leg_blend(legs[0], d1).ok_or(Violation::Complex {
        leg: 0,
        needed: (2.0 * d1).sqrt(),
    })?;
    v[0] = d[0] / (legs[0] - tb[0] / 2.0);
    // Last leg, eqs. 5.9-5.11.
    let dn = axis_ratio(&d[n - 1], a);
    tb[n] = end_leg_blend(legs[n - 1], dn).ok_or(Violation::Complex {
        leg: n - 1,
        needed: (2.0 * dn).sqrt(),
    })?;
    v[n - 1] = d[n - 1] / (legs[n - 1] - tb[n] / 2.0);
    // Intermediate legs, eq. 5.1.
    for j in 1..n - 1 {
        v[j] = d[j] / legs[j];
    }
    // Interior blends, eqs. 5.2-5.3.
    for j in 1..n {
        tb[j] = axis_ratio(&(v[j] - v[j - 1]), a);
    }
    // Linear times, eqs. 5.4, 5.8, 5.12.
    for j in 0..n {
        let start = if j == 0 { tb[0] } else { tb[j] / 2.0 };
        let end = if j == n - 1 { tb[n] } else { tb[j + 1] / 2.0 };
        tl[j] = legs[j] - start - end;
    }
    Ok(Solution { v, tb, tl })
}

/// The first limit a solution breaks, if any: overlapping blends (the leg is
/// not "touched") or a linear speed above `v_max`. Accelerations are within
/// their per-axis bounds by construction of the blend times.
pub(crate) fn check(sol: &Solution, legs: &[f64], lim: &Limits) -> Option<Violation> {
    for (j, (&tl, &t)) in sol.tl.iter().zip(legs).enumerate() {
        if tl < -FEAS_REL * t {
            return Some(Violation::Overlap {
                leg: j,
                t_linear: tl,
            });
        }
    }
    for (j, v) in sol.v.iter().enumerate() {
        if v.norm() > lim.v_max * (1.0 + FEAS_REL) {
            return Some(Violation::Speed {
                leg: j,
                speed: v.norm(),
            });
        }
    }
    None
}

/// [`solve`] then [`check`].
pub(crate) fn solve_feasible(
    points: &[Vec3],
    legs: &[f64],
    lim: &Limits,
) -> Result<Solution, Violation> {
    let sol = solve(points, legs, lim)?;
    match check(&sol, legs, lim) {
        Some(v) => Err(v),
        None => Ok(sol),
    }
}

/// One change the thesis repair made to a leg time.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Adjustment {
    /// Leg index (0 = from the first point).
    pub leg: usize,
    /// Which rule fired.
    pub rule: RepairRule,
    /// Leg time before and after, s.
    pub from: f64,
    pub to: f64,
}

/// The rules of the leg-time repair (`plan::repair`, used by [`super::MissionTiming::Legs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum RepairRule {
    /// Eq. 5.6/5.10 was complex: the leg got the time for a real root (5.3.1).
    ComplexRoot,
    /// Blends overlapped: `t_leg* = t_leg - t_linear`, `t_linear* = 0` (5.3.2).
    Overlap,
    /// The linear speed was above `v_max`: the leg time grew by the speed ratio
    /// (not in the thesis, needed so the speed limit of 5.3 holds).
    Speed,
    /// Pseudo waypoints did not fit: every leg time grew by 5 %.
    PseudoRoom,
}

/// The thesis's repair of user leg times (5.3.1 and the end of 5.3.2): while
/// a leg breaks a limit, lengthen it. A complex root of 5.6/5.10 sets the leg
/// to the shortest time with a real root; a lost linear segment adds the
/// missing time (`t_leg* = t_leg - t_linear`, so that `v_j* = (p_{j+1} -
/// p_j) / t_leg*` and `t_linear* = 0` for the blends as they were); a speed
/// above the limit scales the leg time by `|v| / v_max`. Changing one leg
/// changes the blends of its neighbours, so the rules are applied until none
/// fires (each step only lengthens legs, so this terminates; a cap of 10 000
/// rounds guards against slow convergence). Returns the new leg times and
/// every change made.
pub(crate) fn repair(
    points: &[Vec3],
    legs: &[f64],
    lim: &Limits,
) -> Result<(Vec<f64>, Vec<Adjustment>), String> {
    let mut legs = legs.to_vec();
    let mut log = Vec::new();
    for _ in 0..10_000 {
        let step = match solve_feasible(points, &legs, lim) {
            Ok(_) => return Ok((legs, log)),
            Err(v) => v,
        };
        // A little more than the exact repair, so that the fixed point is
        // reached in finitely many rounds despite rounding.
        let grow = 1.0 + 16.0 * FEAS_REL;
        let (leg, rule, to) = match step {
            Violation::Complex { leg, needed } => (leg, RepairRule::ComplexRoot, needed * grow),
            Violation::Overlap { leg, t_linear } => {
                (leg, RepairRule::Overlap, (legs[leg] - t_linear) * grow)
            }
            Violation::Speed { leg, speed } => {
                (leg, RepairRule::Speed, legs[leg] * speed / lim.v_max * grow)
            }
            Violation::NoRoom => return Err(Violation::NoRoom.describe(lim.v_max)),
        };
        log.push(Adjustment {
            leg,
            rule,
            from: legs[leg],
            to,
        });
        legs[leg] = to;
    }
    Err(format!(
        "the leg-time repair did not converge in 10000 rounds (last leg times {legs:?})"
    ))
}

/// Leg times at the speed limit, the `s = 1` member of the time-scaled family
/// `t_leg = s * tau` of [`super::MissionTiming`]: intermediate legs `L / v_max`
/// (eq. 5.1 then gives `|v_j| = v_max`), first and last legs `L / v_max +
/// t_a / 2` and a single leg `L / v_max + t_a`, where `t_a = v_max
/// max_k(|u_k| / a_k)` is the time to reach `v_max` along the leg's unit
/// direction `u` from rest (with it eqs. 5.6-5.7 give `|v_1| = v_max` when the
/// leg is long enough to reach that speed).
pub(crate) fn speed_leg_times(points: &[Vec3], lim: &Limits) -> Vec<f64> {
    let n = points.len() - 1;
    (0..n)
        .map(|j| {
            let d = points[j + 1] - points[j];
            let len = d.norm();
            let t_cruise = len / lim.v_max;
            let t_acc = lim.v_max * axis_ratio(&(d / len), &lim.a_max);
            let ends = usize::from(j == 0) + usize::from(j == n - 1);
            t_cruise + 0.5 * t_acc * ends as f64
        })
        .collect()
}

/// The pseudo waypoints of Algorithm 3, and their leg times, for a plan
/// through `points` with leg times `legs` and solution `sol`.
///
/// Points: each interior waypoint `p` is replaced by the pair `p -/+ w l`,
/// where `w = (v_{j-1} + v_j) / |v_{j-1} + v_j|` is the mean direction of the
/// two legs at `p` and `l = (t_blend,j / 2) (|v_{j-1}| + |v_j|) / 2` is the
/// distance covered in half the original blend at the mean speed. The short
/// "through" leg between the pair runs through `p` along `w`, so `p` lies on
/// (or, with unequal neighbouring blends, next to) a linear segment of the new
/// plan instead of being cut by a blend. Algorithm 3 prints the offset as
/// `w t_blend,j / 2`, a time used as a length; multiplying by the mean speed
/// is our reading (it puts the pseudo points as far from `p` as the original
/// blend's start and end points, the `p_blend` of 5.3.1). An exact reversal
/// (`v_{j-1} + v_j = 0`) uses the incoming direction for `w`. A waypoint
/// without a blend (`t_blend,j = 0`: collinear legs at equal velocity) is
/// already passed and is kept as one point.
///
/// Leg times ("new leg times", 5.3.1; the thesis does not say how): the plan
/// keeps the original timing. The through leg at `p` gets the original blend
/// time `t_blend,j` (so it is flown at the mean speed and `p` is passed near
/// the original waypoint time), and the rest of original leg `j` gets what
/// is left of that leg's time. The mission time is unchanged. Where the two
/// new blends at the pair (from `v_{j-1}` to the through velocity `w |v|_mean`
/// and on to `v_j`, eq. 5.3) would each need more than the through leg's
/// time (possible with unequal per-axis bounds or unequal speeds), the
/// through time is raised to 1.1 times the longer of them, taken in equal
/// parts from the neighbouring legs, and `l` grows with it; this keeps `p` on
/// the through leg's linear segment. With equal speeds each new blend turns
/// by about half the original angle, so with equal axis bounds it usually
/// does not fire. `None` when a
/// pseudo leg has no length or no time (the original blends leave no room).
pub(crate) fn pseudo_points(
    points: &[Vec3],
    legs: &[f64],
    sol: &Solution,
    lim: &Limits,
    floor: &[f64],
) -> Option<PseudoLayout> {
    let n = points.len() - 1;
    let mut pts = Vec::with_capacity(2 * n);
    let mut times = Vec::with_capacity(2 * n);
    let mut through = Vec::new();
    // Time still owed to the original leg being built.
    let mut leg_left = legs[0];
    pts.push(points[0]);
    for j in 1..n {
        let (vp, vn) = (sol.v[j - 1], sol.v[j]);
        let mean_speed = 0.5 * (vp.norm() + vn.norm());
        let scale = points[j].norm().max(1.0);
        if 0.5 * sol.tb[j] * mean_speed <= 1e-12 * scale {
            times.push(leg_left);
            pts.push(points[j]);
            leg_left = legs[j];
            continue;
        }
        let sum = vp + vn;
        let w = if sum.norm() > 1e-9 * (vp.norm() + vn.norm()) {
            sum / sum.norm()
        } else {
            vp / vp.norm()
        };
        // Through-leg time: the original blend time, or more if the two new
        // blends (into and out of the through velocity) would need more, so
        // that each fits in its half of the through leg with 10 % to spare.
        let u = w * mean_speed;
        let need = axis_ratio(&(u - vp), &lim.a_max).max(axis_ratio(&(vn - u), &lim.a_max));
        let t_w = sol.tb[j].max(1.1 * need).max(floor[j]);
        let l = 0.5 * t_w * mean_speed;
        times.push(leg_left - 0.5 * t_w);
        pts.push(points[j] - w * l);
        through.push((j, times.len()));
        times.push(t_w);
        pts.push(points[j] + w * l);
        leg_left = legs[j] - 0.5 * t_w;
    }
    times.push(leg_left);
    pts.push(points[n]);
    let ok = pts.windows(2).zip(&times).all(|(p, &t)| {
        (p[1] - p[0]).norm() > 1e-9 * (1.0 + p[0].norm()) && t > 0.0 && t.is_finite()
    });
    ok.then_some(PseudoLayout {
        points: pts,
        legs: times,
        through,
    })
}

/// Pseudo points, their leg times, and which leg runs through which waypoint.
pub(crate) struct PseudoLayout {
    pub points: Vec<Vec3>,
    pub legs: Vec<f64>,
    /// `(waypoint index, through-leg index)` for every split waypoint.
    pub through: Vec<(usize, usize)>,
}

/// Plan through the pseudo points of a feasible original plan ([`pseudo_points`])
/// and make sure each split waypoint lies on its through leg's linear segment:
/// the blends at both ends of a through leg must each take at most half of it
/// (`max(t_blend,k, t_blend,k+1) <= t_leg,k`). The blends of the new plan differ
/// from the predicted ones (the neighbouring legs' velocities change), so a
/// through leg that breaks this gets 1.1 times the longer blend as its time and
/// the layout is redone, at most 8 times. Fails if the pseudo plan breaks a
/// limit or a waypoint still is not on a linear segment.
pub(crate) fn pseudo_plan(
    points: &[Vec3],
    legs: &[f64],
    sol: &Solution,
    lim: &Limits,
) -> Result<(Vec<Vec3>, Vec<f64>, Solution), Violation> {
    let mut floor = vec![0.0; points.len()];
    for _ in 0..8 {
        let lay = pseudo_points(points, legs, sol, lim, &floor).ok_or(Violation::NoRoom)?;
        let psol = solve_feasible(&lay.points, &lay.legs, lim)?;
        let mut off = None;
        for &(j, k) in &lay.through {
            let need = psol.tb[k].max(psol.tb[k + 1]);
            if need > lay.legs[k] * (1.0 + FEAS_REL) {
                floor[j] = 1.1 * need;
                off = Some(j);
            }
        }
        if off.is_none() {
            return Ok((lay.points, lay.legs, psol));
        }
    }
    Err(Violation::NoRoom)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> Limits {
        Limits::new(3.0, Vec3::new(2.0, 2.0, 2.0)).unwrap()
    }

    #[test]
    fn end_leg_root_solves_the_quadratic() {
        let (t, d) = (2.0, 0.7);
        let b = end_leg_blend(t, d).unwrap();
        assert!((b * b / 2.0 - t * b + d).abs() < 1e-14);
        assert!(b <= t);
        assert!(end_leg_blend(1.0, 0.6).is_none());
    }

    #[test]
    fn complex_root_reports_the_needed_time() {
        // One leg of 2 m at 2 m/s^2: the triangle profile needs 2 sqrt(1) = 2 s.
        let p = [Vec3::zeros(), Vec3::new(2.0, 0.0, 0.0)];
        match solve(&p, &[1.5], &lim()) {
            Err(Violation::Complex { leg: 0, needed }) => assert!((needed - 2.0).abs() < 1e-12),
            other => panic!("expected a complex root, got {other:?}"),
        }
    }

    #[test]
    fn repair_extends_until_feasible() {
        // A sharp turn with short legs and too little time everywhere.
        let p = [
            Vec3::zeros(),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.2, 0.5, 0.0),
            Vec3::new(1.0, 1.0, 0.5),
        ];
        let (legs, log) = repair(&p, &[0.1, 0.1, 0.1], &lim()).unwrap();
        assert!(!log.is_empty());
        assert!(log.iter().any(|a| a.rule == RepairRule::ComplexRoot));
        assert!(log.iter().all(|a| a.to > a.from));
        assert!(solve_feasible(&p, &legs, &lim()).is_ok());
    }
}
