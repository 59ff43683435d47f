//! Tables 5.1 and 5.2: our four trajectories planned, sampled and measured
//! beside the thesis's columns.

use super::thesis::{ThesisColumn, ThesisTime, THESIS_TABLE_5_1, THESIS_TABLE_5_2};
use super::{trajgen_with, Chapter5Error, TrajTime, TrajgenOptions, CH5_MISSIONS, THESIS_DT};
use crate::guidance::lspb::Limits;
use crate::guidance::mission::Mission;
use crate::metrics::trajectory::TrajMetrics;
use crate::model::VehicleParams;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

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
    /// Which constants (`ours`, `thesis_implied`) and their hover power, W.
    pub constants: String,
    pub hover_power: f64,
    pub pseudo: bool,
    pub dt: f64,
    /// The limits planned with.
    pub limits: Limits,
    /// Descriptions of the four missions, in order.
    pub descriptions: Vec<String>,
    /// Twelve columns: trajectory 1 at 5 s, 3 s, minimum, then trajectory 2 ...
    pub columns: Vec<TableColumn>,
}

/// The constants a Chapter 5 table is computed with: the vehicle the
/// point-mass power uses (eq. 4.5) and the planning limits.
#[derive(Debug, Clone, Serialize)]
pub struct Ch5Constants {
    /// `ours` or `thesis_implied`.
    pub name: String,
    pub vehicle: VehicleParams,
    pub limits: Limits,
    /// Hover power of the point mass, W.
    pub hover_power: f64,
}

/// Hover power the thesis's Table 5.1 implies, W: its lowest average power is
/// 86.1 W (trajectory 1 at 5 s), on a trajectory 95.4 % of whose time is
/// unaccelerated linear flight, where the point mass draws its hover power.
pub const THESIS_HOVER_POWER: f64 = 80.0;

/// Blend acceleration per axis the thesis's Table 5.1 implies, in g: with
/// an 80 W hover, its maximum powers (172-376 W) need a thrust of 1.6-2.7
/// times the weight in the blends, about 1.2 g on each axis of a corner.
pub const THESIS_BLEND_ACCEL_G: f64 = 1.2;

impl Ch5Constants {
    /// Our constants: `params/hummingbird.toml` and the limits derived from
    /// it ([`Limits::from_vehicle`]: 0.80 g per axis; hover about 20 W).
    pub fn ours(vehicle: &VehicleParams) -> Result<Self, Chapter5Error> {
        let limits = Limits::from_vehicle(vehicle).map_err(|error| Chapter5Error::Lspb {
            mission: "vehicle limits".into(),
            error,
        })?;
        Ok(Ch5Constants {
            name: "ours".into(),
            vehicle: vehicle.clone(),
            limits,
            hover_power: super::point_mass_power(vehicle, &crate::model::Vec3::zeros()),
        })
    }

    /// The constants the thesis's powers imply: a blend acceleration of
    /// [`THESIS_BLEND_ACCEL_G`] per axis, and a hover power of
    /// [`THESIS_HOVER_POWER`]. Momentum-theory power at a given thrust goes as
    /// `1 / (rotor radius)` (eq. 4.5, `P = T^1.5 / sqrt(2 rho pi r^2)`), so the
    /// power is matched by an effective rotor radius of `r P_ours / 80 W`
    /// (any mix of radius, air density or a figure of merit would do the same).
    pub fn thesis_implied(vehicle: &VehicleParams) -> Result<Self, Chapter5Error> {
        let ours = Self::ours(vehicle)?;
        let mut v = vehicle.clone();
        v.rotor_radius *= ours.hover_power / THESIS_HOVER_POWER;
        let a = THESIS_BLEND_ACCEL_G * vehicle.gravity;
        let limits =
            Limits::new(ours.limits.v_max, crate::model::Vec3::new(a, a, a)).map_err(|error| {
                Chapter5Error::Lspb {
                    mission: "thesis-implied limits".into(),
                    error,
                }
            })?;
        let hover_power = super::point_mass_power(&v, &crate::model::Vec3::zeros());
        Ok(Ch5Constants {
            name: "thesis_implied".into(),
            vehicle: v,
            limits,
            hover_power,
        })
    }
}

/// Table 5.1: the four `missions/ch5_*.toml` trajectories without pseudo
/// waypoints at 5 s, 3 s and the minimum time, sampled every 0.01 s, with
/// our constants.
pub fn table_5_1(vehicle: &VehicleParams, missions_dir: &Path) -> Result<Table, Chapter5Error> {
    build_table(&Ch5Constants::ours(vehicle)?, missions_dir, false)
}

/// Table 5.2: as [`table_5_1`] with pseudo waypoints (Algorithm 3).
pub fn table_5_2(vehicle: &VehicleParams, missions_dir: &Path) -> Result<Table, Chapter5Error> {
    build_table(&Ch5Constants::ours(vehicle)?, missions_dir, true)
}

/// Table 5.1 (`pseudo` false) or 5.2 under the given constants.
pub fn build_table(
    constants: &Ch5Constants,
    missions_dir: &Path,
    pseudo: bool,
) -> Result<Table, Chapter5Error> {
    let vehicle = &constants.vehicle;
    let limits = constants.limits;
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
            let ours = match trajgen_with(&mission, vehicle, &limits, &opts, None) {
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
        constants: constants.name.clone(),
        hover_power: constants.hover_power,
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
    let _ = writeln!(
        s,
        "{} (constants: {}, point-mass hover power {:.1} W)",
        table.title, table.constants, table.hover_power
    );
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

/// How far a table's powers are from the thesis's: the mean of
/// `|ln(ours / thesis)|` over the average and maximum power of every column
/// we could plan (0 is a perfect match; 0.1 is about 10 % off).
pub fn power_log_error(table: &Table) -> f64 {
    let mut acc = 0.0;
    let mut n = 0;
    for c in &table.columns {
        if let Ok(m) = &c.ours {
            for (o, t) in [
                (m.power_avg, c.thesis.power_avg),
                (m.power_max, c.thesis.power_max),
            ] {
                if o > 0.0 && t > 0.0 {
                    acc += (o / t).ln().abs();
                    n += 1;
                }
            }
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        acc / n as f64
    }
}
