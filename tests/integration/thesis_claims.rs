//! The thesis's qualitative Chapter 3 claims, checked on our own numbers.
//! Where our model disagrees, the test asserts what we measured and says why.

use crate::common::ctx;

use coreg::experiments::chapter3::{
    roll_flights, sweep_rows, table_3_3_flights, ROLL_HORIZON_FACTOR, ROLL_RATES,
    TABLE_3_3_MISSIONS, TABLE_3_3_RATES,
};

/// Thesis 3.6.3.1 / Fig. 3.4: the gain falls as the period grows.
#[test]
fn gain_norm_falls_with_the_period() {
    let rows = sweep_rows(&ctx(), 13).unwrap();
    for w in rows.windows(2) {
        assert!(
            w[1].gain_norm < w[0].gain_norm,
            "||K|| rises from {} at {} s to {} at {} s",
            w[0].gain_norm,
            w[0].period,
            w[1].gain_norm,
            w[1].period
        );
    }
    for r in &rows {
        assert!(
            r.closed_loop_radius < 1.0,
            "unstable design at {} s",
            r.period
        );
    }
}

/// Thesis 3.6.3.3 / Fig. 3.7: CE grows as the period grows. Over decades it
/// does in our model; on a fine grid it is not monotone (neither is the
/// thesis's trajectory curve, which it attributes to path geometry).
#[test]
fn control_effort_grows_with_the_period_over_decades() {
    let rows = sweep_rows(&ctx(), 13).unwrap();
    // Periods of the 13-point grid: 1 ms, ..., 10 ms (index 4), ..., 100 ms (index 8).
    let at = |i: usize| &rows[i];
    assert!((at(4).period - 0.01).abs() < 1e-12 && (at(8).period - 0.1).abs() < 1e-12);
    let step: Vec<f64> = [0, 4, 8].iter().map(|&i| at(i).step_ce).collect();
    let traj: Vec<f64> = [0, 4, 8].iter().map(|&i| at(i).traj_ce).collect();
    for (name, ce) in [("step", step), ("trajectory", traj)] {
        assert!(
            ce[1] > ce[0],
            "{name}: CE(10 ms) {} <= CE(1 ms) {}",
            ce[1],
            ce[0]
        );
        assert!(
            ce[2] > ce[1],
            "{name}: CE(100 ms) {} <= CE(10 ms) {}",
            ce[2],
            ce[1]
        );
    }
}

/// Thesis 3.7 / Table 3.3: CSE at 50 Hz stays within a few percent of 1 kHz
/// on circle, square and spiral, while 2 Hz is clearly worse. In our model
/// (rotor saturation) the 2 Hz flights go further than "worse": each loses
/// control (tilt past 90 deg) on the 1 s legs of these missions.
#[test]
fn cse_at_50hz_is_close_to_1khz_and_2hz_is_clearly_worse() {
    let grid = table_3_3_flights(&ctx()).unwrap();
    let i50 = TABLE_3_3_RATES.iter().position(|&r| r == 50.0).unwrap();
    let i2 = TABLE_3_3_RATES.iter().position(|&r| r == 2.0).unwrap();
    for (mi, name) in TABLE_3_3_MISSIONS.iter().enumerate() {
        let fast = &grid[mi][0];
        let mid = &grid[mi][i50];
        let slow = &grid[mi][i2];
        assert!(
            fast.record.outcome.completed() && mid.record.outcome.completed(),
            "{name}: 1 kHz or 50 Hz lost control"
        );
        let ratio = mid.metrics.cse / fast.metrics.cse;
        assert!(
            (ratio - 1.0).abs() < 0.07,
            "{name}: CSE(50 Hz) / CSE(1 kHz) = {ratio}"
        );
        assert!(
            !slow.record.outcome.completed() || slow.metrics.cse > 1.3 * fast.metrics.cse,
            "{name}: 2 Hz is not clearly worse: CSE ratio {}",
            slow.metrics.cse / fast.metrics.cse
        );
    }
}

/// Thesis 3.6.1: the 1 s (1 Hz) controller does not recover from phi = 0.2 rad;
/// the faster ones do. Judged on a 40 s horizon (forty 1 Hz periods), every
/// rate recovers, 1 Hz included: it settles (|phi| within 2 % of phi0) after
/// about 15 s, beyond the 10 s the thesis's Fig. 3.2 shows. The thesis's
/// "does not recover" is a slow recovery cut off by its window.
#[test]
fn roll_disturbance_is_rejected_at_every_rate_on_a_40_s_horizon() {
    let (_, rows) = roll_flights(&ctx()).unwrap();
    for r in &rows {
        assert!(
            r.recovered,
            "rate {} Hz: recovered = {}",
            r.rate_hz, r.recovered
        );
    }
    let slowest = rows.iter().find(|r| r.rate_hz == 1.0).unwrap();
    let t = slowest.settling_time.unwrap();
    eprintln!("1 Hz roll settling time {t:.3} s (thesis window 10 s)");
    assert!(
        (10.0..ROLL_HORIZON_FACTOR * 10.0).contains(&t),
        "1 Hz settles at {t} s: the thesis's 10 s window would not show it"
    );
    assert_eq!(rows.len(), ROLL_RATES.len());
    // Faster rates settle no later than slower ones (Fig. 3.2a).
    let settle: Vec<f64> = rows.iter().filter_map(|r| r.settling_time).collect();
    for w in settle.windows(2) {
        assert!(
            w[0] <= w[1] + 1e-9,
            "settling times not ordered: {settle:?}"
        );
    }
}
