//! Hand-computable LSPB cases. Random-waypoint properties are in
//! `tests/lspb_properties.rs`.

use super::*;
use crate::model::Params;

fn lim2() -> Limits {
    Limits::new(3.0, Vec3::new(2.0, 2.0, 2.0)).unwrap()
}

fn x(v: f64) -> Vec3 {
    Vec3::new(v, 0.0, 0.0)
}

fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
    (a - b).norm() <= tol
}

#[test]
fn one_leg_is_the_trapezoid_by_hand() {
    // 4 m in 3 s at 2 m/s^2: t_b (3 - t_b) = 4 / 2 gives t_b = 1 s, v = 2 m/s.
    let traj = LspbTrajectory::plan(
        &[x(0.0), x(4.0)],
        &lim2(),
        &MissionTiming::Legs(vec![3.0]),
        false,
    )
    .unwrap();
    assert!(traj.adjustments().is_empty());
    assert!((traj.blend_times()[0] - 1.0).abs() < 1e-12);
    assert!((traj.blend_times()[1] - 1.0).abs() < 1e-12);
    assert!((traj.linear_times()[0] - 1.0).abs() < 1e-12);
    assert!(close(traj.leg_velocities()[0], x(2.0), 1e-12));
    let kinds: Vec<_> = traj
        .segments()
        .iter()
        .map(|s| (s.kind, s.t0, s.t1))
        .collect();
    assert_eq!(
        kinds,
        vec![
            (SegmentKind::Blend, 0.0, 1.0),
            (SegmentKind::Linear, 1.0, 2.0),
            (SegmentKind::Blend, 2.0, 3.0)
        ]
    );
    // p = a t^2 / 2 while accelerating, then 1 + 2 (t - 1), then symmetric.
    let (p, v, a) = traj.sample(0.5);
    assert!(close(p, x(0.25), 1e-12) && close(v, x(1.0), 1e-12) && close(a, x(2.0), 1e-12));
    let (p, v, a) = traj.sample(1.5);
    assert!(close(p, x(2.0), 1e-12) && close(v, x(2.0), 1e-12) && a.norm() == 0.0);
    let (p, v, a) = traj.sample(2.5);
    assert!(close(p, x(3.75), 1e-12) && close(v, x(1.0), 1e-12) && close(a, x(-2.0), 1e-12));
    assert_eq!(traj.sample(3.0), (x(4.0), Vec3::zeros(), Vec3::zeros()));
    assert_eq!(traj.sample(-1.0), (x(0.0), Vec3::zeros(), Vec3::zeros()));
    assert_eq!(traj.sample(0.0), (x(0.0), Vec3::zeros(), x(2.0)));
    assert!(traj.is_blend(0.2) && !traj.is_blend(1.5) && traj.is_blend(2.9));
    assert!(!traj.is_blend(3.5));
    assert_eq!(traj.time_split(), (2.0, 1.0));
}

#[test]
fn one_leg_speed_timing_cruises_at_the_limit() {
    // 9 m at 3 m/s and 2 m/s^2: t_a = 1.5 s, T = 9/3 + 1.5 = 4.5 s, v = 3 m/s.
    let pts = [x(0.0), x(9.0)];
    let traj = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Speed, false).unwrap();
    assert!((traj.duration() - 4.5).abs() < 1e-12);
    assert!((traj.blend_times()[0] - 1.5).abs() < 1e-12);
    assert!((traj.leg_velocities()[0].norm() - 3.0).abs() < 1e-12);
    // The speed limit is what sets the minimum here.
    let tmin = minimum_time(&pts, &lim2(), false).unwrap();
    assert!((tmin - 4.5).abs() < 1e-8, "{tmin}");
    match LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Total(4.0), false) {
        Err(LspbError::BelowMinimum {
            requested,
            minimum,
            pseudo: false,
        }) => {
            assert_eq!(requested, 4.0);
            assert!((minimum - tmin).abs() < 1e-12);
        }
        other => panic!("expected BelowMinimum, got {other:?}"),
    }
}

#[test]
fn short_leg_minimum_is_the_triangle_profile() {
    // 4 m cannot reach 3 m/s at 2 m/s^2 (needs 4.5 m): the minimum is the
    // bang-bang triangle, T = 2 sqrt(d / a) = 2 sqrt(2) s.
    let pts = [x(0.0), x(4.0)];
    let tmin = minimum_time(&pts, &lim2(), false).unwrap();
    assert!((tmin - 2.0 * 2f64.sqrt()).abs() < 1e-9, "{tmin}");
    let traj = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Minimum, false).unwrap();
    assert!(traj.linear_times()[0].abs() < 1e-6);
    assert!((traj.duration() - tmin).abs() < 1e-12);
}

#[test]
fn two_collinear_legs_equal_one_leg() {
    // 0 -> 3 -> 6 m at full speed: first and last legs 3/3 + 1.5/2 = 1.75 s,
    // no blend at the middle point (same velocity), identical to one 6 m leg.
    let two = LspbTrajectory::plan(
        &[x(0.0), x(3.0), x(6.0)],
        &lim2(),
        &MissionTiming::Speed,
        false,
    )
    .unwrap();
    let one =
        LspbTrajectory::plan(&[x(0.0), x(6.0)], &lim2(), &MissionTiming::Speed, false).unwrap();
    assert!((two.duration() - 3.5).abs() < 1e-12 && (one.duration() - 3.5).abs() < 1e-12);
    assert_eq!(two.blend_times()[1], 0.0);
    assert!((two.linear_times()[0] - 0.25).abs() < 1e-12);
    for i in 0..=350 {
        let t = i as f64 * 0.01;
        let (p1, v1, a1) = one.sample(t);
        let (p2, v2, a2) = two.sample(t);
        assert!(
            close(p1, p2, 1e-12) && close(v1, v2, 1e-12) && close(a1, a2, 1e-12),
            "t = {t}"
        );
    }
    // Zero-length blends are not segments: blend, linear, linear, blend.
    assert_eq!(two.segments().len(), 4);
}

#[test]
fn right_angle_corner_by_hand() {
    // 0 -> (3,0,0) -> (3,3,0) with 2 s legs: first/last legs by eqs. 5.6-5.7:
    // t_b (2 - t_b/2) = 3/2 -> t_b = 1 s, v = 3/1.5 = 2 m/s. Corner: dv = (-2, 2, 0),
    // t_b = 2/2 = 1 s, a = (-2, 2, 0). At the corner time T_1 = 2 s the blend is
    // (v_1 - v_0) t_b / 8 = (-0.25, 0.25, 0) from the corner.
    let pts = [x(0.0), x(3.0), Vec3::new(3.0, 3.0, 0.0)];
    let traj =
        LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Legs(vec![2.0, 2.0]), false).unwrap();
    assert!(traj.adjustments().is_empty());
    let tb = traj.blend_times();
    assert!(
        (tb[0] - 1.0).abs() < 1e-12 && (tb[1] - 1.0).abs() < 1e-12 && (tb[2] - 1.0).abs() < 1e-12
    );
    let (p, v, a) = traj.sample(2.0);
    assert!(close(p, Vec3::new(2.75, 0.25, 0.0), 1e-12), "{p:?}");
    assert!(close(v, Vec3::new(1.0, 1.0, 0.0), 1e-12));
    assert!(close(a, Vec3::new(-2.0, 2.0, 0.0), 1e-12));
    // Linear segments lie on the legs.
    let (p, _, _) = traj.sample(1.25);
    assert!(p.y.abs() < 1e-12 && (p.x - 1.5).abs() < 1e-12);
    let (p, _, _) = traj.sample(2.75);
    assert!((p.x - 3.0).abs() < 1e-12);
}

#[test]
fn pseudo_waypoints_pass_the_corner() {
    let pts = [x(0.0), x(3.0), Vec3::new(3.0, 3.0, 0.0)];
    let plain = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Total(5.0), false).unwrap();
    let pseudo = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Total(5.0), true).unwrap();
    assert_eq!(pseudo.path_points().len(), 4);
    assert!((pseudo.duration() - 5.0).abs() < 1e-12);
    let miss = |traj: &LspbTrajectory| {
        (0..=50_000)
            .map(|i| (traj.sample(i as f64 * 1e-4).0 - pts[1]).norm())
            .fold(f64::INFINITY, f64::min)
    };
    assert!(miss(&plain) > 0.05, "plain LSPB cuts the corner");
    assert!(
        miss(&pseudo) < 1e-3,
        "pseudo LSPB passes it: {}",
        miss(&pseudo)
    );
}

#[test]
fn repair_reports_its_changes() {
    // A 1 m leg in 0.2 s: eq. 5.6 is complex, the repair extends it.
    let pts = [x(0.0), x(1.0), Vec3::new(1.0, 1.0, 0.0)];
    let traj =
        LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Legs(vec![0.2, 0.2]), false).unwrap();
    assert!(!traj.adjustments().is_empty());
    assert!(traj.adjustments().iter().all(|a| a.to > a.from));
    assert!(traj.linear_times().iter().all(|&t| t >= -1e-9));
    assert!(traj.duration() > 0.4);
}

#[test]
fn hummingbird_acceleration_bound() {
    let p = Params::hummingbird().vehicle;
    let a = cube_acceleration_bound(&p).unwrap();
    // Every corner of the cube is within thrust and tilt limits, one is on a limit.
    let (g, m) = (p.gravity, p.mass);
    let mut active = false;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let f = Vec3::new(sx * a, sy * a, sz * a + g) * m;
                let tilt = (f.xy().norm() / f.z).atan();
                assert!(f.norm() <= 4.0 * p.rotor_thrust_max + 1e-9);
                assert!(f.z >= 4.0 * p.rotor_thrust_min - 1e-9);
                assert!(tilt <= p.planning_tilt + 1e-9);
                active |= (tilt - p.planning_tilt).abs() < 1e-9;
            }
        }
    }
    assert!(active);
    assert!((a - 7.85).abs() < 0.01, "{a}");
    let lim = Limits::from_vehicle(&p).unwrap();
    assert_eq!(lim.v_max, 3.0);
}

#[test]
fn bad_input_is_an_error() {
    let l = lim2();
    let nan = Vec3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        LspbTrajectory::plan(&[x(0.0), nan], &l, &MissionTiming::Speed, false),
        Err(LspbError::NonFinite { index: 1, .. })
    ));
    assert!(matches!(
        LspbTrajectory::plan(&[x(1.0), x(1.0)], &l, &MissionTiming::Speed, false),
        Err(LspbError::TooFewPoints { distinct: 1 })
    ));
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            LspbTrajectory::plan(&[x(0.0), x(1.0)], &l, &MissionTiming::Total(t), false),
            Err(LspbError::BadTiming(_))
        ));
    }
    assert!(matches!(
        LspbTrajectory::plan(
            &[x(0.0), x(1.0)],
            &l,
            &MissionTiming::Legs(vec![1.0, 1.0]),
            false
        ),
        Err(LspbError::BadTiming(_))
    ));
    assert!(matches!(
        Limits::new(3.0, Vec3::new(1.0, 0.0, 1.0)),
        Err(LspbError::BadLimits(_))
    ));
    let msg = LspbTrajectory::plan(&[x(0.0), x(9.0)], &l, &MissionTiming::Total(1.0), true)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("below the minimum") && msg.contains("4.5"),
        "{msg}"
    );
}

#[test]
fn repeated_points_are_merged() {
    let traj = LspbTrajectory::plan(
        &[x(0.0), x(0.0), x(2.0), x(2.0)],
        &lim2(),
        &MissionTiming::Minimum,
        false,
    )
    .unwrap();
    assert_eq!(traj.path_points().len(), 2);
}

#[test]
fn overlap_correction_is_the_thesis_rule() {
    // 0 -> (3,0,0) -> (3,0.3,0) -> (6,0.3,0), legs 2, 0.1, 2 s at 2 m/s^2:
    // end legs t_b = 2 - sqrt(4 - 3) = 1 s, v = 2 m/s; middle v = 3 m/s along y;
    // corner blends |dv_y| / a = 1.5 s, so t_linear,1 = 0.1 - 0.75 - 0.75 = -1.4 s
    // and the correction sets t_leg* = t_leg - t_linear = 1.5 s. Then the middle
    // speed is 0.2 m/s, the corner blends 1 s, and every linear time 0.5 s.
    let pts = [
        x(0.0),
        x(3.0),
        Vec3::new(3.0, 0.3, 0.0),
        Vec3::new(6.0, 0.3, 0.0),
    ];
    let traj = LspbTrajectory::plan(
        &pts,
        &lim2(),
        &MissionTiming::Legs(vec![2.0, 0.1, 2.0]),
        false,
    )
    .unwrap();
    let adj = traj.adjustments();
    assert_eq!(adj.len(), 1, "{adj:?}");
    assert_eq!(
        (adj[0].leg, adj[0].rule, adj[0].from),
        (1, RepairRule::Overlap, 0.1)
    );
    assert!((adj[0].to - 1.5).abs() < 1e-6);
    for &t in traj.linear_times() {
        assert!((t - 0.5).abs() < 1e-6, "{:?}", traj.linear_times());
    }
}

#[test]
fn speed_timing_lengthens_legs_too_short_to_touch() {
    // 0.3 m legs around a right angle cannot be touched at 3 m/s with 2 m/s^2.
    let pts = [
        x(0.0),
        x(0.3),
        Vec3::new(0.3, 0.3, 0.0),
        Vec3::new(0.0, 0.3, 0.0),
    ];
    let traj = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Speed, false).unwrap();
    assert!(traj.scale() > 1.0);
    let tmin = minimum_time(&pts, &lim2(), false).unwrap();
    assert!((traj.duration() - tmin).abs() < 1e-9 * tmin);
    // On a long straight-ish path full speed is feasible and kept.
    let long = LspbTrajectory::plan(
        &[x(0.0), x(9.0), Vec3::new(18.0, 1.0, 0.0)],
        &lim2(),
        &MissionTiming::Speed,
        false,
    )
    .unwrap();
    assert_eq!(long.scale(), 1.0);
}

/// The drawable pieces cover the trajectory in time order: one per segment,
/// each starting where the previous ended, from the first
/// point to the last, and every sample on the trajectory itself.
#[test]
fn sampled_pieces_cover_the_trajectory() {
    let pts = [
        x(0.0),
        x(2.0),
        Vec3::new(2.0, 2.0, 0.0),
        Vec3::new(2.0, 2.0, 1.0),
    ];
    let traj = LspbTrajectory::plan(&pts, &lim2(), &MissionTiming::Speed, false).expect("plans");
    let pieces = traj.sampled_pieces(0.05);
    assert_eq!(pieces.len(), traj.segments().len());
    assert_eq!(
        pieces[0].0,
        SegmentKind::Blend,
        "starts with the start blend"
    );
    assert!(pieces.iter().any(|p| p.0 == SegmentKind::Linear));
    for w in pieces.windows(2) {
        let end = *w[0].1.last().expect("non-empty piece");
        let gap = (end - w[1].1[0]).norm();
        assert!(gap < 1e-6, "pieces join: gap {gap:e} m");
    }
    assert!(close(pieces[0].1[0], pts[0], 1e-9));
    let last = *pieces
        .last()
        .and_then(|p| p.1.last())
        .expect("a last point");
    assert!(close(last, pts[3], 1e-9), "ends at the last point: {last}");
    for (seg, (_, points)) in traj.segments().iter().zip(&pieces) {
        let steps = (points.len() - 1) as f64;
        assert!(
            (seg.t1 - seg.t0) / steps <= 0.05 + 1e-12,
            "spacing within max_dt"
        );
        let mid = points.len() / 2;
        let t = seg.t0 + (seg.t1 - seg.t0) * mid as f64 / steps;
        assert!(close(points[mid], traj.sample(t).0, 1e-9));
    }
}
