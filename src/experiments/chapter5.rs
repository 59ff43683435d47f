//! Thesis Chapter 5 reproductions: `trajgen`, Tables 5.1 and 5.2, and the data
//! of Figs. 5.2-5.5.
//!
//! The thesis's four test trajectories are not published; ours are in
//! `missions/ch5_*.toml` (see [`CH5_MISSIONS`]), designed after the text's
//! description (varying turn angles, motion in three dimensions). Our numbers
//! therefore differ from the thesis's; [`format_table`] prints both and the
//! differences, and nothing here is tuned to close them.

use crate::guidance::lspb::{Limits, LspbError, LspbTrajectory, MissionTiming, SegmentKind};
use crate::guidance::mission::{Mission, MissionError};
use crate::model::rotors::rotor_power;
use crate::model::{Vec3, VehicleParams};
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

/// Table 5.1 metrics of a trajectory sampled every `dt` seconds.
pub fn metrics(
    traj: &LspbTrajectory,
    vehicle: &VehicleParams,
    dt: f64,
) -> Result<TrajMetrics, Chapter5Error> {
    let samples = sample_grid(traj, dt)?;
    Ok(metrics_of(traj, vehicle, &samples))
}

fn metrics_of(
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
    let lspb = |error| Chapter5Error::Lspb {
        mission: mission.name.clone(),
        error,
    };
    let limits = Limits::from_vehicle(vehicle).map_err(lspb)?;
    let timing = match opts.time {
        TrajTime::Time(t) => MissionTiming::Total(t),
        TrajTime::Minimum => MissionTiming::Minimum,
    };
    let trajectory =
        LspbTrajectory::from_mission(mission, &limits, &timing, opts.pseudo).map_err(lspb)?;
    let samples = sample_grid(&trajectory, opts.dt)?;
    let metrics = metrics_of(&trajectory, vehicle, &samples);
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

/// A mission time of the thesis tables.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ThesisTime {
    /// A fixed mission time, s.
    Fixed(f64),
    /// The minimum; the thesis's minimum for its own trajectory, s.
    Minimum(f64),
}

/// One column of thesis Table 5.1 or 5.2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ThesisColumn {
    /// Trajectory number, 1-4.
    pub trajectory: u8,
    pub time: ThesisTime,
    /// "Cross-Track Error" (statistic not stated), m.
    pub cross_track: f64,
    /// "Avg. Power Est. (J/s)" and "Max Power Est. (J/s)".
    pub power_avg: f64,
    pub power_max: f64,
    /// "t_linear : t_blend", "%t_linear", "%t_blend".
    pub linear_to_blend: f64,
    pub pct_linear: f64,
    pub pct_blend: f64,
}

const fn col(trajectory: u8, time: ThesisTime, v: [f64; 6]) -> ThesisColumn {
    ThesisColumn {
        trajectory,
        time,
        cross_track: v[0],
        power_avg: v[1],
        power_max: v[2],
        linear_to_blend: v[3],
        pct_linear: v[4],
        pct_blend: v[5],
    }
}

use ThesisTime::{Fixed, Minimum};

/// Thesis Table 5.1 ("Evaluation metrics of test trajectories generated with
/// time-step resolution of 0.01 seconds", section 5.4.1), transcribed from the
/// thesis text column by column: cross-track error, avg. power, max power,
/// t_linear : t_blend, %t_linear, %t_blend.
pub const THESIS_TABLE_5_1: [ThesisColumn; 12] = [
    col(1, Fixed(5.0), [0.0064, 86.10, 224.59, 20.831, 95.4, 4.6]),
    col(1, Fixed(3.0), [0.0304, 94.13, 224.59, 6.730, 87.1, 12.9]),
    col(1, Minimum(1.7), [1.1370, 109.69, 128.37, 0.0, 0.0, 100.0]),
    col(2, Fixed(5.0), [0.0120, 90.03, 224.59, 11.015, 91.7, 8.3]),
    col(2, Fixed(3.0), [0.0699, 105.19, 224.59, 3.168, 76.0, 24.0]),
    col(2, Minimum(1.9), [0.9493, 137.10, 210.74, 0.060, 5.7, 94.3]),
    col(3, Fixed(5.0), [0.0857, 102.36, 376.35, 7.424, 88.1, 11.9]),
    col(3, Fixed(3.0), [0.3731, 135.41, 376.35, 1.967, 66.3, 33.7]),
    col(3, Minimum(2.2), [1.2050, 184.76, 376.35, 0.475, 32.2, 67.8]),
    col(4, Fixed(5.0), [0.0141, 91.39, 224.59, 13.283, 93.0, 7.0]),
    col(4, Fixed(3.0), [0.0644, 107.64, 224.59, 3.906, 79.6, 20.4]),
    col(4, Minimum(1.9), [1.3614, 138.64, 223.27, 0.0, 0.0, 100.0]),
];

/// Thesis Table 5.2 ("Evaluation metrics of test trajectories with pseudo
/// points generated with time-step resolution of 0.01 seconds", section
/// 5.5.1), transcribed the same way. The thesis's cross-track error here is
/// measured against the pseudo straight-line path.
pub const THESIS_TABLE_5_2: [ThesisColumn; 12] = [
    col(1, Fixed(5.0), [0.0084, 86.36, 217.73, 20.160, 95.3, 4.7]),
    col(1, Fixed(3.0), [0.0338, 95.80, 213.20, 6.308, 86.3, 13.7]),
    col(1, Minimum(1.8), [0.9020, 124.82, 172.55, 0.0, 0.0, 100.0]),
    col(2, Fixed(5.0), [0.0424, 89.47, 213.90, 10.167, 91.0, 9.0]),
    col(2, Fixed(3.0), [0.1593, 104.70, 206.68, 2.858, 74.1, 25.9]),
    col(2, Minimum(2.5), [1.0857, 118.17, 158.15, 0.188, 15.8, 84.2]),
    col(3, Fixed(5.0), [0.1833, 99.86, 370.51, 5.747, 85.2, 14.8]),
    col(3, Fixed(3.0), [0.4583, 133.28, 366.60, 1.339, 57.2, 42.8]),
    col(3, Minimum(2.6), [1.0532, 168.29, 362.74, 0.336, 25.1, 74.9]),
    col(4, Fixed(5.0), [0.0275, 88.98, 171.92, 10.209, 91.1, 8.9]),
    col(4, Fixed(3.0), [0.1318, 105.37, 176.90, 2.843, 74.0, 26.0]),
    col(4, Minimum(2.1), [1.0342, 140.27, 171.27, 0.028, 2.7, 97.3]),
];

/// One column of our Table 5.1/5.2 beside the thesis's.
#[derive(Debug, Clone, Serialize)]
pub struct TableColumn {
    /// Mission name and file.
    pub mission: String,
    pub file: String,
    /// Our metrics, or why there are none (e.g. the time is below our minimum).
    pub ours: Result<TrajMetrics, String>,
    pub thesis: ThesisColumn,
}

/// Table 5.1 or 5.2 beside the thesis.
#[derive(Debug, Clone, Serialize)]
pub struct Table {
    pub title: String,
    pub pseudo: bool,
    pub dt: f64,
    /// The limits planned with.
    pub limits: Limits,
    /// Descriptions of the four missions, in order.
    pub descriptions: Vec<String>,
    /// Twelve columns: trajectory 1 at 5 s, 3 s, minimum, then trajectory 2 ...
    pub columns: Vec<TableColumn>,
}

/// Table 5.1: the four `missions/ch5_*.toml` trajectories without pseudo
/// waypoints at 5 s, 3 s and the minimum time, sampled every 0.01 s.
pub fn table_5_1(vehicle: &VehicleParams, missions_dir: &Path) -> Result<Table, Chapter5Error> {
    build_table(vehicle, missions_dir, false)
}

/// Table 5.2: as [`table_5_1`] with pseudo waypoints (Algorithm 3).
pub fn table_5_2(vehicle: &VehicleParams, missions_dir: &Path) -> Result<Table, Chapter5Error> {
    build_table(vehicle, missions_dir, true)
}

fn build_table(
    vehicle: &VehicleParams,
    missions_dir: &Path,
    pseudo: bool,
) -> Result<Table, Chapter5Error> {
    let limits = Limits::from_vehicle(vehicle).map_err(|error| Chapter5Error::Lspb {
        mission: "vehicle limits".into(),
        error,
    })?;
    let thesis = if pseudo {
        &THESIS_TABLE_5_2
    } else {
        &THESIS_TABLE_5_1
    };
    let mut columns = Vec::with_capacity(12);
    let mut descriptions = Vec::with_capacity(4);
    for (i, file) in CH5_MISSIONS.iter().enumerate() {
        let mission = Mission::load(&missions_dir.join(file))?;
        descriptions.push(mission.description.clone());
        for th in &thesis[3 * i..3 * i + 3] {
            let time = match th.time {
                ThesisTime::Fixed(t) => TrajTime::Time(t),
                ThesisTime::Minimum(_) => TrajTime::Minimum,
            };
            let opts = TrajgenOptions {
                time,
                pseudo,
                dt: THESIS_DT,
            };
            let ours = match trajgen(&mission, vehicle, &opts, None) {
                Ok(out) => Ok(out.metrics),
                Err(Chapter5Error::Lspb { error, .. }) => Err(error.to_string()),
                Err(e) => return Err(e),
            };
            columns.push(TableColumn {
                mission: mission.name.clone(),
                file: file.to_string(),
                ours,
                thesis: *th,
            });
        }
    }
    Ok(Table {
        title: if pseudo {
            "Table 5.2: test trajectories with pseudo waypoints".into()
        } else {
            "Table 5.1: test trajectories".into()
        },
        pseudo,
        dt: THESIS_DT,
        limits,
        descriptions,
        columns,
    })
}

/// The table as text: per trajectory, one block with our value, the thesis's
/// and the difference (ours - thesis) for each mission time.
pub fn format_table(table: &Table) -> String {
    // Every `let _ = write!` below writes into a String, which cannot fail.
    let mut s = String::new();
    let _ = writeln!(s, "{}", table.title);
    let _ = writeln!(
        s,
        "dt = {} s; limits: v_max = {} m/s, a_max = ({:.3}, {:.3}, {:.3}) m/s^2 per axis",
        table.dt,
        table.limits.v_max,
        table.limits.a_max.x,
        table.limits.a_max.y,
        table.limits.a_max.z
    );
    let _ = writeln!(
        s,
        "The thesis's trajectories are not published; ours (missions/ch5_*.toml) differ, so the values differ."
    );
    let _ = writeln!(
        s,
        "The thesis prints one cross-track error without naming the statistic: it is shown beside our max and our mean.{}",
        if table.pseudo {
            " Cross-track is against the pseudo straight-line path, as in the thesis."
        } else {
            ""
        }
    );
    type Get = fn(&TrajMetrics) -> f64;
    type GetT = fn(&ThesisColumn) -> f64;
    let rows: [(&str, Get, Option<GetT>); 9] = [
        ("mission time (s)", |m| m.duration, None),
        (
            "cross-track max (m)",
            |m| m.cross_track_max,
            Some(|t| t.cross_track),
        ),
        (
            "cross-track mean (m)",
            |m| m.cross_track_mean,
            Some(|t| t.cross_track),
        ),
        ("waypoint miss (m)", |m| m.waypoint_miss_max, None),
        ("avg power (W)", |m| m.power_avg, Some(|t| t.power_avg)),
        ("max power (W)", |m| m.power_max, Some(|t| t.power_max)),
        (
            "t_lin : t_blend",
            |m| m.linear_to_blend,
            Some(|t| t.linear_to_blend),
        ),
        ("% t_linear", |m| m.pct_linear, Some(|t| t.pct_linear)),
        ("% t_blend", |m| m.pct_blend, Some(|t| t.pct_blend)),
    ];
    for (i, block) in table.columns.chunks(3).enumerate() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Trajectory {}: {} ({})",
            i + 1,
            block[0].mission,
            block[0].file
        );
        if let Some(d) = table.descriptions.get(i) {
            let _ = writeln!(s, "  {d}");
        }
        let _ = write!(s, "{:<22}", "");
        for c in block {
            let head = match c.thesis.time {
                ThesisTime::Fixed(t) => format!("{t} s"),
                ThesisTime::Minimum(t) => format!("min (thesis {t} s)"),
            };
            let _ = write!(s, " | {head:^29}");
        }
        let _ = writeln!(s);
        let _ = write!(s, "{:<22}", "");
        for _ in block {
            let _ = write!(s, " | {:>9} {:>9} {:>9}", "ours", "thesis", "diff");
        }
        let _ = writeln!(s);
        for (name, ours, theirs) in rows.iter() {
            let _ = write!(s, "{name:<22}");
            for c in block {
                let th = match (theirs, c.thesis.time) {
                    (Some(f), _) => Some(f(&c.thesis)),
                    (None, ThesisTime::Fixed(t) | ThesisTime::Minimum(t))
                        if *name == "mission time (s)" =>
                    {
                        Some(t)
                    }
                    _ => None,
                };
                match &c.ours {
                    Ok(m) => {
                        let v = ours(m);
                        let _ = write!(s, " | {}", num(v));
                        match th {
                            Some(t) => {
                                let _ = write!(s, " {} {}", num(t), num(v - t));
                            }
                            None => {
                                let _ = write!(s, " {:>9} {:>9}", "-", "-");
                            }
                        }
                    }
                    Err(_) => {
                        let t = th.map(num).unwrap_or_else(|| format!("{:>9}", "-"));
                        let _ = write!(s, " | {:>9} {t} {:>9}", "n/a", "-");
                    }
                }
            }
            let _ = writeln!(s);
        }
        for c in block {
            if let Err(e) = &c.ours {
                let _ = writeln!(s, "  n/a: {e}");
            }
        }
    }
    s
}

/// A number in 9 characters (4 decimals, or 3 significant digits below 0.01).
fn num(v: f64) -> String {
    if v.is_infinite() {
        format!("{:>9}", "inf")
    } else if v.abs() < 1e-12 {
        format!("{:>9}", "0")
    } else if v.abs() < 0.01 || v.abs() >= 1e5 {
        format!("{v:>9.2e}")
    } else if v.abs() >= 100.0 {
        format!("{v:>9.2}")
    } else {
        format!("{v:>9.4}")
    }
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
    use crate::model::Params;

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
