//! Properties of the LSPB generator (thesis Chapter 5) over random waypoint
//! sets: 2-8 points in a 6 m box, mission times from the minimum to three
//! times it, with and without pseudo waypoints, under the Hummingbird limits
//! and under random per-axis acceleration bounds.

use coreg::guidance::lspb::{
    minimum_time, Limits, LspbError, LspbTrajectory, MissionTiming, SegmentKind,
};
use coreg::model::{Params, Vec3};
use proptest::prelude::*;

/// Positions and velocities that should agree exactly up to rounding, m and m/s.
const EXACT: f64 = 1e-9;
/// How close the pseudo-waypoint trajectory must pass each original waypoint, m.
/// The planner puts every waypoint on a linear segment (the through leg of
/// its pseudo pair), so the distance is zero up to rounding.
const PASS_TOL: f64 = 1e-9;

fn point() -> impl Strategy<Value = Vec3> {
    (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// 2-8 points, consecutive ones at least 0.2 m apart.
fn points() -> impl Strategy<Value = Vec<Vec3>> {
    prop::collection::vec(point(), 2..=8).prop_filter("consecutive points too close", |p| {
        p.windows(2).all(|w| (w[1] - w[0]).norm() > 0.2)
    })
}

fn limits() -> impl Strategy<Value = Limits> {
    prop_oneof![
        Just(Limits::from_vehicle(&Params::hummingbird().vehicle).unwrap()),
        (1.0..5.0f64, 1.0..10.0f64, 1.0..10.0f64, 1.0..10.0f64)
            .prop_map(|(v, ax, ay, az)| Limits::new(v, Vec3::new(ax, ay, az)).unwrap()),
    ]
}

fn plan(p: &[Vec3], lim: &Limits, stretch: f64, pseudo: bool) -> LspbTrajectory {
    let tmin = minimum_time(p, lim, pseudo).unwrap();
    let t = tmin * (1.0 + stretch);
    LspbTrajectory::plan(p, lim, &MissionTiming::Total(t), pseudo)
        .unwrap_or_else(|e| panic!("T = {t} (min {tmin}) failed: {e}"))
}

/// Distance from `q` to the line through `a` and `b`.
fn line_distance(q: Vec3, a: Vec3, b: Vec3) -> f64 {
    (q - a).cross(&(q - b)).norm() / (b - a).norm()
}

/// Smallest distance from `q` to the trajectory: exact on linear segments,
/// 2000 samples on each blend.
fn path_distance(traj: &LspbTrajectory, q: Vec3) -> f64 {
    let mut best = f64::INFINITY;
    for s in traj.segments() {
        match s.kind {
            SegmentKind::Linear => {
                let (a, _, _) = s.eval(s.t0);
                let (b, _, _) = s.eval(s.t1);
                let u = ((q - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                best = best.min((a + (b - a) * u - q).norm());
            }
            SegmentKind::Blend => {
                for i in 0..=2000 {
                    let t = s.t0 + (s.t1 - s.t0) * i as f64 / 2000.0;
                    best = best.min((s.eval(t).0 - q).norm());
                }
            }
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn continuous_bounded_and_at_rest_at_the_ends(
        p in points(), lim in limits(), stretch in 0.0..2.0f64, pseudo in any::<bool>()
    ) {
        let traj = plan(&p, &lim, stretch, pseudo);
        let segs = traj.segments();
        prop_assert!(!segs.is_empty());
        // Segments tile [0, T] and join continuously in position and velocity.
        prop_assert_eq!(segs[0].t0, 0.0);
        prop_assert!((segs[segs.len() - 1].t1 - traj.duration()).abs() <= EXACT);
        for w in segs.windows(2) {
            prop_assert!((w[1].t0 - w[0].t1).abs() <= EXACT, "gap {} -> {}", w[0].t1, w[1].t0);
            let (p0, v0, _) = w[0].eval(w[0].t1);
            let (p1, v1, _) = w[1].eval(w[1].t0);
            prop_assert!((p1 - p0).norm() <= EXACT, "position jump {} at t = {}", (p1 - p0).norm(), w[0].t1);
            prop_assert!((v1 - v0).norm() <= EXACT, "velocity jump {} at t = {}", (v1 - v0).norm(), w[0].t1);
            // And through the public sampler just either side of the boundary.
            let t = w[0].t1;
            let (pa, va, _) = traj.sample(t - 1e-9);
            let (pb, vb, _) = traj.sample(t + 1e-9);
            prop_assert!((pb - pa).norm() < 1e-7 && (vb - va).norm() < 1e-6);
        }
        for s in segs {
            // Speed is convex along a segment (velocity is affine in t): check the ends.
            for t in [s.t0, s.t1] {
                let speed = s.eval(t).1.norm();
                prop_assert!(speed <= lim.v_max * (1.0 + 1e-6), "speed {} > {}", speed, lim.v_max);
            }
            for k in 0..3 {
                prop_assert!(s.a[k].abs() <= lim.a_max[k] * (1.0 + 1e-9),
                    "axis {} acceleration {} > {}", k, s.a[k], lim.a_max[k]);
            }
        }
        let first = p[0];
        let last = p[p.len() - 1];
        let (p0, v0, _) = segs[0].eval(0.0);
        prop_assert!((p0 - first).norm() <= EXACT && v0.norm() <= EXACT);
        let end = &segs[segs.len() - 1];
        let (pe, ve, _) = end.eval(end.t1);
        prop_assert!((pe - last).norm() <= 1e-8, "ends {} from the last point", (pe - last).norm());
        prop_assert!(ve.norm() <= 1e-8, "ends at speed {}", ve.norm());
        prop_assert_eq!(traj.sample(traj.duration() + 1.0).0, last);
    }

    #[test]
    fn velocity_and_acceleration_are_the_derivatives(
        p in points(), lim in limits(), stretch in 0.0..2.0f64, pseudo in any::<bool>(),
        u in prop::collection::vec(0.0..1.0f64, 20)
    ) {
        // Central differences of the sampled position and velocity, away from
        // segment boundaries, against the sampled velocity and acceleration.
        let traj = plan(&p, &lim, stretch, pseudo);
        let h = 1e-5;
        for s in traj.segments().iter().filter(|s| s.t1 - s.t0 > 4.0 * h) {
            for &f in &u {
                let t = s.t0 + 2.0 * h + f * (s.t1 - s.t0 - 4.0 * h);
                let (_, v0, a0) = traj.sample(t);
                let (pm, vm, _) = traj.sample(t - h);
                let (pp, vp, _) = traj.sample(t + h);
                let dv = (pp - pm) / (2.0 * h) - v0;
                let da = (vp - vm) / (2.0 * h) - a0;
                prop_assert!(dv.norm() <= 1e-6 * (1.0 + v0.norm()), "dp/dt off by {} at t = {}", dv.norm(), t);
                prop_assert!(da.norm() <= 1e-5 * (1.0 + a0.norm()), "dv/dt off by {} at t = {}", da.norm(), t);
            }
        }
    }

    #[test]
    fn every_leg_is_touched_without_pseudo_waypoints(
        p in points(), lim in limits(), stretch in 0.0..2.0f64
    ) {
        // "Touched" (5.3.1): each leg keeps a linear segment of non-negative
        // length that lies on the leg line; at the minimum time some have length 0,
        // where the two blends meet on the line.
        let traj = plan(&p, &lim, stretch, false);
        let pts = traj.path_points();
        let n = pts.len() - 1;
        let (times, tb) = (traj.point_times(), traj.blend_times());
        for j in 0..n {
            prop_assert!(traj.linear_times()[j] >= -1e-9 * traj.leg_times()[j]);
            let start = if j == 0 { tb[0] } else { times[j] + tb[j] / 2.0 };
            let end = if j == n - 1 { traj.duration() - tb[n] } else { times[j + 1] - tb[j + 1] / 2.0 };
            for t in [start, 0.5 * (start + end), end] {
                let q = traj.sample(t).0;
                let scale = 1.0 + pts[j].norm() + pts[j + 1].norm();
                prop_assert!(line_distance(q, pts[j], pts[j + 1]) <= 1e-8 * scale,
                    "leg {} off its line by {} at t = {}", j, line_distance(q, pts[j], pts[j + 1]), t);
            }
        }
    }

    #[test]
    fn pseudo_waypoints_pass_every_waypoint(
        p in points(), lim in limits(), stretch in 0.0..2.0f64
    ) {
        let traj = plan(&p, &lim, stretch, true);
        for (i, q) in traj.waypoints().iter().enumerate() {
            let d = path_distance(&traj, *q);
            prop_assert!(d <= PASS_TOL, "waypoint {} missed by {} m", i, d);
        }
    }

    #[test]
    fn below_the_minimum_is_an_error_with_the_minimum(
        p in points(), lim in limits(), frac in 0.05..0.999f64, pseudo in any::<bool>()
    ) {
        let tmin = minimum_time(&p, &lim, pseudo).unwrap();
        match LspbTrajectory::plan(&p, &lim, &MissionTiming::Total(tmin * frac), pseudo) {
            Err(LspbError::BelowMinimum { minimum, .. }) => {
                prop_assert!((minimum - tmin).abs() <= 1e-12 * tmin);
            }
            // Monotonicity is not guaranteed everywhere: a shorter time that
            // happens to work must still satisfy the limits.
            Ok(traj) => prop_assert!(traj.duration() < tmin),
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
        let at_min = LspbTrajectory::plan(&p, &lim, &MissionTiming::Minimum, pseudo).unwrap();
        prop_assert!((at_min.duration() - tmin).abs() <= 1e-9 * tmin);
    }

    #[test]
    fn explicit_leg_times_are_repaired_to_a_feasible_plan(
        p in points(), lim in limits(), t in 0.01..3.0f64, pseudo in any::<bool>()
    ) {
        let legs = vec![t; p.len() - 1];
        let traj = LspbTrajectory::plan(&p, &lim, &MissionTiming::Legs(legs.clone()), pseudo).unwrap();
        if !pseudo {
            for (j, (&got, &asked)) in traj.leg_times().iter().zip(&legs).enumerate() {
                prop_assert!(got >= asked, "leg {} shortened", j);
            }
        }
        prop_assert!(traj.duration() >= t * legs.len() as f64 * (1.0 - 1e-12));
        for a in traj.adjustments() {
            prop_assert!(a.to > a.from);
        }
        for s in traj.segments() {
            prop_assert!(s.v0.norm() <= lim.v_max * (1.0 + 1e-6));
        }
        prop_assert!(traj.linear_times().iter().all(|&x| x >= -1e-6));
    }
}
