//! Thesis Chapter 5 reproductions: `trajgen`, Tables 5.1 and 5.2, and the data
//! of Figs. 5.2-5.5.
//!
//! The thesis's four test trajectories are not published; ours are in
//! `missions/ch5_*.toml` (see [`CH5_MISSIONS`]), designed after the text's
//! description (varying turn angles, motion in three dimensions). Our numbers
//! therefore differ from the thesis's; [`format_table`] prints both and the
//! differences, and nothing here is tuned to close them.

pub mod table;
pub mod thesis;

pub use crate::metrics::trajectory::{
    cross_track, point_mass_power, trajectory_metrics, waypoint_misses, TrajMetrics, TrajSample,
};
pub use table::*;
pub use thesis::*;

use crate::guidance::lspb::{Limits, LspbError, LspbTrajectory, MissionTiming, SegmentKind};
use crate::guidance::mission::{Mission, MissionError};
use crate::model::VehicleParams;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Sampling step of the thesis's Tables 5.1-5.2 and Figs. 5.2-5.5, s.
pub const THESIS_DT: f64 = 0.01;

/// The four test trajectories, in the order of the thesis's "Trajectory 1-4"
/// columns (file names under `missions/`).
pub const CH5_MISSIONS: [&str; 4] = [
    "ch5_1_gentle_turn.toml",
    "ch5_2_right_angles.toml",
    "ch5_3_hairpin_climb.toml",
    "ch5_4_climbing_zigzag.toml",
];

/// Errors of the Chapter 5 functions.
#[derive(Debug, thiserror::Error)]
pub enum Chapter5Error {
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error("{mission}: {error}")]
    Lspb { mission: String, error: LspbError },
    #[error("{path}: cannot write: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("bad sampling step {0} s: must be positive, finite and at most 1 s")]
    BadStep(f64),
}

/// Samples at `t = 0, dt, 2 dt, ...` up to the mission time, plus the
/// mission time itself if it is not on the grid.
pub fn sample_grid(traj: &LspbTrajectory, dt: f64) -> Result<Vec<TrajSample>, Chapter5Error> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
        return Err(Chapter5Error::BadStep(dt));
    }
    let total = traj.duration();
    let steps = (total / dt + 1e-9).floor() as usize;
    let mut times: Vec<f64> = (0..=steps).map(|i| i as f64 * dt).collect();
    if total - steps as f64 * dt > 1e-9 {
        times.push(total);
    }
    Ok(times
        .into_iter()
        .map(|t| {
            let (p, v, a) = traj.sample(t);
            TrajSample {
                t,
                p,
                v,
                a,
                blend: traj.is_blend(t),
            }
        })
        .collect())
}

/// Table 5.1 metrics of a trajectory sampled every `dt` seconds.
pub fn metrics(
    traj: &LspbTrajectory,
    vehicle: &VehicleParams,
    dt: f64,
) -> Result<TrajMetrics, Chapter5Error> {
    let samples = sample_grid(traj, dt)?;
    Ok(trajectory_metrics(traj, vehicle, &samples))
}

/// The mission time of `coreg trajgen`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum TrajTime {
    /// A mission time, s (an error below the minimum, carrying it).
    Time(f64),
    /// The minimum feasible mission time.
    Minimum,
}

/// Options of [`trajgen`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajgenOptions {
    pub time: TrajTime,
    /// Pass through the waypoints with pseudo waypoints (Algorithm 3).
    pub pseudo: bool,
    /// Sampling step, s (the thesis uses 0.01).
    pub dt: f64,
}

impl Default for TrajgenOptions {
    fn default() -> Self {
        TrajgenOptions {
            time: TrajTime::Minimum,
            pseudo: false,
            dt: THESIS_DT,
        }
    }
}

/// What [`trajgen`] produced.
#[derive(Debug, Clone)]
pub struct TrajgenOutput {
    pub trajectory: LspbTrajectory,
    pub samples: Vec<TrajSample>,
    pub metrics: TrajMetrics,
}

/// `coreg trajgen`: plan the mission's LSPB trajectory with the vehicle's
/// limits ([`Limits::from_vehicle`]), sample it every `dt`, compute the
/// Table 5.1 metrics, and write the samples as CSV to `csv` if given
/// ([`write_trajectory_csv`]).
pub fn trajgen(
    mission: &Mission,
    vehicle: &VehicleParams,
    opts: &TrajgenOptions,
    csv: Option<&Path>,
) -> Result<TrajgenOutput, Chapter5Error> {
    let limits = Limits::from_vehicle(vehicle).map_err(|error| Chapter5Error::Lspb {
        mission: mission.name.clone(),
        error,
    })?;
    trajgen_with(mission, vehicle, &limits, opts, csv)
}

/// [`trajgen`] with given planning limits (e.g. the thesis-implied ones of
/// [`Ch5Constants::thesis_implied`]); `vehicle` sets the point-mass power.
pub fn trajgen_with(
    mission: &Mission,
    vehicle: &VehicleParams,
    limits: &Limits,
    opts: &TrajgenOptions,
    csv: Option<&Path>,
) -> Result<TrajgenOutput, Chapter5Error> {
    let lspb = |error| Chapter5Error::Lspb {
        mission: mission.name.clone(),
        error,
    };
    let timing = match opts.time {
        TrajTime::Time(t) => MissionTiming::Total(t),
        TrajTime::Minimum => MissionTiming::Minimum,
    };
    let trajectory =
        LspbTrajectory::from_mission(mission, limits, &timing, opts.pseudo).map_err(lspb)?;
    let samples = sample_grid(&trajectory, opts.dt)?;
    let metrics = trajectory_metrics(&trajectory, vehicle, &samples);
    if let Some(path) = csv {
        write_trajectory_csv(path, &samples).map_err(|source| Chapter5Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
    }
    Ok(TrajgenOutput {
        trajectory,
        samples,
        metrics,
    })
}

/// Write samples as CSV: `t,x,y,z,vx,vy,vz,ax,ay,az,blend` (blend 1 or 0),
/// creating parent directories.
pub fn write_trajectory_csv(path: &Path, samples: &[TrajSample]) -> std::io::Result<()> {
    super::output::create_parent(path)?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "t,x,y,z,vx,vy,vz,ax,ay,az,blend")?;
    for s in samples {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{}",
            s.t,
            s.p.x,
            s.p.y,
            s.p.z,
            s.v.x,
            s.v.y,
            s.v.z,
            s.a.x,
            s.a.y,
            s.a.z,
            u8::from(s.blend)
        )?;
    }
    w.flush()
}

/// The metrics as text lines, for `coreg trajgen`.
pub fn format_metrics(m: &TrajMetrics) -> String {
    // Every `let _ = write!` below writes into a String, which cannot fail.
    let mut s = String::new();
    let _ = writeln!(s, "mission time        {:>10.4} s", m.duration);
    let _ = writeln!(s, "cross-track max     {:>10.4} m", m.cross_track_max);
    let _ = writeln!(s, "cross-track mean    {:>10.4} m", m.cross_track_mean);
    let _ = writeln!(s, "waypoint miss max   {:>10.4} m", m.waypoint_miss_max);
    let _ = writeln!(s, "avg power           {:>10.3} W", m.power_avg);
    let _ = writeln!(s, "max power           {:>10.3} W", m.power_max);
    let _ = writeln!(s, "t_linear : t_blend  {:>10.3}", m.linear_to_blend);
    let _ = writeln!(s, "% t_linear          {:>10.1}", m.pct_linear);
    let _ = writeln!(s, "% t_blend           {:>10.1}", m.pct_blend);
    s
}

/// One run of same-kind samples for the figures: blend regions (red in the
/// thesis) and linear segments (blue), as polylines.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigurePiece {
    pub kind: SegmentKind,
    /// Positions `[x, y, z]`, m; consecutive pieces share their end point.
    pub points: Vec<[f64; 3]>,
}

/// The data of Figs. 5.2-5.5 for one trajectory: each segment sampled every
/// `dt` (and at its ends), in time order.
pub fn figure_pieces(traj: &LspbTrajectory, dt: f64) -> Result<Vec<FigurePiece>, Chapter5Error> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
        return Err(Chapter5Error::BadStep(dt));
    }
    Ok(traj
        .segments()
        .iter()
        .map(|seg| {
            let steps = ((seg.t1 - seg.t0) / dt).ceil().max(1.0) as usize;
            let points = (0..=steps)
                .map(|i| {
                    let t = seg.t0 + (seg.t1 - seg.t0) * i as f64 / steps as f64;
                    let p = seg.eval(t).0;
                    [p.x, p.y, p.z]
                })
                .collect();
            FigurePiece {
                kind: seg.kind,
                points,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Params, Vec3};

    fn missions_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("missions")
    }

    #[test]
    fn hover_power_is_momentum_theory() {
        let p = Params::hummingbird().vehicle;
        let t = p.mass * p.gravity / 4.0;
        let area = std::f64::consts::PI * p.rotor_radius.powi(2);
        let expected = 4.0 * (t.powi(3) / (2.0 * p.air_density * area)).sqrt();
        assert!((point_mass_power(&p, &Vec3::zeros()) - expected).abs() < 1e-12);
        // Thrust grows as |a + g e3|: power as its 3/2 power.
        let a = Vec3::new(3.0, 0.0, 4.0);
        let ratio = (a + Vec3::new(0.0, 0.0, p.gravity)).norm() / p.gravity;
        assert!((point_mass_power(&p, &a) / expected - ratio.powf(1.5)).abs() < 1e-12);
    }

    #[test]
    fn one_leg_metrics_by_hand() {
        // A straight leg: no cross-track error; 1 s blend, 1 s linear, 1 s blend.
        let p = Params::hummingbird().vehicle;
        let lim = Limits::new(3.0, Vec3::new(2.0, 2.0, 2.0)).unwrap();
        let pts = [Vec3::zeros(), Vec3::new(4.0, 0.0, 0.0)];
        let traj =
            LspbTrajectory::plan(&pts, &lim, &MissionTiming::Legs(vec![3.0]), false).unwrap();
        let m = metrics(&traj, &p, 0.01).unwrap();
        assert_eq!(m.samples, 301);
        assert!(m.cross_track_max < 1e-12 && m.waypoint_miss_max < 1e-12);
        assert!((m.linear_to_blend - 0.5).abs() < 1e-12);
        assert!((m.pct_blend - 200.0 / 3.0).abs() < 1e-9);
        let hover = point_mass_power(&p, &Vec3::zeros());
        let accel = point_mass_power(&p, &Vec3::new(2.0, 0.0, 0.0));
        assert!((m.power_max - accel).abs() < 1e-12);
        // 200 of 301 samples accelerate (the sample at a boundary takes the later segment).
        let blend_samples = (0..=300)
            .filter(|&i| traj.is_blend(i as f64 * 0.01))
            .count();
        let expect = (blend_samples as f64 * accel + (301 - blend_samples) as f64 * hover) / 301.0;
        assert!(
            (m.power_avg - expect).abs() < 1e-9,
            "{} vs {expect}",
            m.power_avg
        );
    }

    #[test]
    fn cross_track_of_a_right_angle_corner() {
        // Blend of the hand case in guidance::lspb::tests: at the corner time the
        // sample is (2.75, 0.25, 0), 0.25 m from both legs.
        let p = Params::hummingbird().vehicle;
        let lim = Limits::new(3.0, Vec3::new(2.0, 2.0, 2.0)).unwrap();
        let pts = [
            Vec3::zeros(),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(3.0, 3.0, 0.0),
        ];
        let traj =
            LspbTrajectory::plan(&pts, &lim, &MissionTiming::Legs(vec![2.0, 2.0]), false).unwrap();
        let m = metrics(&traj, &p, 0.01).unwrap();
        assert!(
            (m.cross_track_max - 0.25).abs() < 1e-9,
            "{}",
            m.cross_track_max
        );
        // The corner's closest approach: the blend midpoint, sqrt(2) * 0.25 away.
        assert!((m.waypoint_miss_max - 0.25 * 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn trajgen_writes_csv_and_reports_the_minimum() {
        let p = Params::hummingbird().vehicle;
        let mission = Mission::load(&missions_dir().join(CH5_MISSIONS[1])).unwrap();
        let dir = std::env::temp_dir().join(format!("coreg-ch5-{}", std::process::id()));
        let csv = dir.join("traj.csv");
        let out = trajgen(&mission, &p, &TrajgenOptions::default(), Some(&csv)).unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,x,y,z,vx,vy,vz,ax,ay,az,blend"));
        assert_eq!(lines.count(), out.samples.len());
        std::fs::remove_dir_all(&dir).unwrap();
        let tmin = out.metrics.duration;
        let opts = TrajgenOptions {
            time: TrajTime::Time(0.9 * tmin),
            ..TrajgenOptions::default()
        };
        match trajgen(&mission, &p, &opts, None) {
            Err(Chapter5Error::Lspb {
                error: LspbError::BelowMinimum { minimum, .. },
                ..
            }) => assert!((minimum - tmin).abs() < 1e-9),
            other => panic!("expected BelowMinimum, got {:?}", other.map(|o| o.metrics)),
        }
        let bad = TrajgenOptions {
            dt: 0.0,
            ..TrajgenOptions::default()
        };
        assert!(matches!(
            trajgen(&mission, &p, &bad, None),
            Err(Chapter5Error::BadStep(_))
        ));
    }

    #[test]
    fn tables_have_twelve_columns_beside_the_thesis() {
        let p = Params::hummingbird().vehicle;
        for pseudo in [false, true] {
            let t = if pseudo {
                table_5_2(&p, &missions_dir())
            } else {
                table_5_1(&p, &missions_dir())
            }
            .unwrap();
            assert_eq!(t.columns.len(), 12);
            for (i, c) in t.columns.iter().enumerate() {
                assert_eq!(c.thesis.trajectory as usize, i / 3 + 1);
                if let (Ok(m), ThesisTime::Fixed(time)) = (&c.ours, c.thesis.time) {
                    assert!((m.duration - time).abs() < 1e-9);
                }
            }
            let text = format_table(&t);
            assert!(
                text.contains("Trajectory 4") && text.contains("thesis"),
                "{text}"
            );
        }
        // Transcription check: each thesis column's percentages add to 100 and
        // agree with its ratio (to the rounding of the printed values).
        for c in THESIS_TABLE_5_1.iter().chain(&THESIS_TABLE_5_2) {
            assert!((c.pct_linear + c.pct_blend - 100.0).abs() < 0.11, "{c:?}");
            if c.pct_blend > 0.0 {
                let r = c.pct_linear / c.pct_blend;
                assert!(
                    (r - c.linear_to_blend).abs() / c.linear_to_blend.max(0.05) < 0.1,
                    "{c:?}"
                );
            }
        }
    }

    #[test]
    fn figure_pieces_join_up() {
        let p = Params::hummingbird().vehicle;
        let mission = Mission::load(&missions_dir().join(CH5_MISSIONS[2])).unwrap();
        let opts = TrajgenOptions {
            time: TrajTime::Time(5.0),
            ..TrajgenOptions::default()
        };
        let out = trajgen(&mission, &p, &opts, None).unwrap();
        let pieces = figure_pieces(&out.trajectory, 0.01).unwrap();
        assert_eq!(pieces.len(), out.trajectory.segments().len());
        for w in pieces.windows(2) {
            let a = w[0].points.last().unwrap();
            let b = w[1].points[0];
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-9));
            assert_ne!(w[0].kind, w[1].kind);
        }
    }
}
