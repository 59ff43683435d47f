//! Thesis Tables 5.1 and 5.2 as published, transcribed column by column.

use serde::Serialize;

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
