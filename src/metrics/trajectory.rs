//! The metrics of thesis Tables 5.1-5.2 on a generated LSPB trajectory
//! (section 5.4): cross-track error against the straight-line legs, the
//! propulsion power of an ideal point mass (eqs. 4.5-4.7), and the time split
//! between linear segments and blends.

use crate::guidance::lspb::{LspbTrajectory, SegmentKind};
use crate::model::rotors::rotor_power;
use crate::model::{Vec3, VehicleParams};
use serde::Serialize;

/// One sample of a generated trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajSample {
    /// Time, s.
    pub t: f64,
    /// Position m, velocity m/s, acceleration m/s^2 (ENU).
    pub p: Vec3,
    pub v: Vec3,
    pub a: Vec3,
    /// Whether `t` is in a blend region (red in Figs. 5.2-5.5).
    pub blend: bool,
}

/// The metrics of thesis Table 5.1 for one generated trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajMetrics {
    /// Mission time, s.
    pub duration: f64,
    /// Cross-track error (thesis 5.4: `|(p - p_j) x (p - p_{j+1})| / |p_{j+1} -
    /// p_j|`, the distance from the sample to the line of its leg), largest
    /// over the samples, m. The thesis prints one number without saying which
    /// statistic; we report the maximum and the mean.
    pub cross_track_max: f64,
    /// Mean of the same over the samples (the time average on the uniform
    /// grid, as TE of eq. 4.4), m.
    pub cross_track_mean: f64,
    /// Largest distance between an original waypoint and the trajectory, m
    /// (the corner cut without pseudo waypoints, about zero with them).
    pub waypoint_miss_max: f64,
    /// Average and largest propulsion power of an ideal point mass, W
    /// ([`point_mass_power`], eqs. 4.5-4.7).
    pub power_avg: f64,
    pub power_max: f64,
    /// Time in linear segments and in blends, s (exact, from the segments).
    pub t_linear: f64,
    pub t_blend: f64,
    /// `t_linear / t_blend` (infinite without blends).
    pub linear_to_blend: f64,
    /// Percent of the mission in linear segments and in blends.
    pub pct_linear: f64,
    pub pct_blend: f64,
    /// Number of samples the sampled statistics use.
    pub samples: usize,
}

/// Propulsion power of an ideal point-mass vehicle with acceleration `a`
/// (thesis 5.4: "an ideal vehicle which could execute the generated
/// trajectory"): the total thrust vector is `m (a + g e3)` (no drag, no
/// attitude dynamics), shared equally by the four rotors, each drawing the
/// momentum-theory power of eq. 4.5. Returns `4 P(|m (a + g e3)| / 4)`, W.
pub fn point_mass_power(p: &VehicleParams, a: &Vec3) -> f64 {
    let thrust = (a + Vec3::new(0.0, 0.0, p.gravity)).norm() * p.mass;
    4.0 * rotor_power(p, thrust / 4.0)
}

/// The thesis's cross-track error of one sample: distance to the line of the
/// leg that is active at its time ([`LspbTrajectory::leg_at`]: between the
/// times the straight-line path is at the leg's two ends). With pseudo
/// waypoints the legs are those of the pseudo path, as in Table 5.2.
pub fn cross_track(traj: &LspbTrajectory, s: &TrajSample) -> f64 {
    let pts = traj.path_points();
    let j = traj.leg_at(s.t);
    let (a, b) = (pts[j], pts[j + 1]);
    (s.p - a).cross(&(s.p - b)).norm() / (b - a).norm()
}

/// Distance from each original waypoint to the trajectory, m: exact on
/// linear segments, 1000 samples on each blend.
pub fn waypoint_misses(traj: &LspbTrajectory) -> Vec<f64> {
    traj.waypoints()
        .iter()
        .map(|q| {
            let mut best = f64::INFINITY;
            for s in traj.segments() {
                match s.kind {
                    SegmentKind::Linear => {
                        let a = s.eval(s.t0).0;
                        let b = s.eval(s.t1).0;
                        let u = ((q - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                        best = best.min((a + (b - a) * u - q).norm());
                    }
                    SegmentKind::Blend => {
                        for i in 0..=1000 {
                            let t = s.t0 + (s.t1 - s.t0) * i as f64 / 1000.0;
                            best = best.min((s.eval(t).0 - q).norm());
                        }
                    }
                }
            }
            best
        })
        .collect()
}

/// The Table 5.1 metrics of `samples` of `traj` (plain averages and maxima
/// over the samples of the uniform grid, as the thesis's tables).
pub fn trajectory_metrics(
    traj: &LspbTrajectory,
    vehicle: &VehicleParams,
    samples: &[TrajSample],
) -> TrajMetrics {
    let n = samples.len().max(1) as f64;
    let mut cte_max: f64 = 0.0;
    let mut cte_sum = 0.0;
    let mut p_max: f64 = 0.0;
    let mut p_sum = 0.0;
    for s in samples {
        let e = cross_track(traj, s);
        cte_max = cte_max.max(e);
        cte_sum += e;
        let p = point_mass_power(vehicle, &s.a);
        p_max = p_max.max(p);
        p_sum += p;
    }
    let (t_blend, t_linear) = traj.time_split();
    let total = traj.duration();
    TrajMetrics {
        duration: total,
        cross_track_max: cte_max,
        cross_track_mean: cte_sum / n,
        waypoint_miss_max: waypoint_misses(traj).into_iter().fold(0.0, f64::max),
        power_avg: p_sum / n,
        power_max: p_max,
        t_linear,
        t_blend,
        linear_to_blend: if t_blend > 0.0 {
            t_linear / t_blend
        } else {
            f64::INFINITY
        },
        pct_linear: 100.0 * t_linear / total,
        pct_blend: 100.0 * t_blend / total,
        samples: samples.len(),
    }
}
