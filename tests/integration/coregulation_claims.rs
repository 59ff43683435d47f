//! The thesis's headline Chapter 4 claims for a unit step (section 4.3.2,
//! Table 4.2), checked on our own numbers: co-regulation at a 30 Hz reference
//! against DLQR at 1 kHz.

use coreg::control::gains::GainSourceKind;
use coreg::experiments::chapter4::{table_4_2_flights, table_columns};
use coreg::experiments::runner::Context;
use coreg::model::Params;
use std::path::Path;

fn step_rows() -> (Vec<[f64; 7]>, Vec<bool>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut c = Context::new(
        Params::hummingbird(),
        &root.join("missions"),
        &std::env::temp_dir(),
    );
    c.figures = false;
    let grid = table_4_2_flights(&c, GainSourceKind::Schedule).unwrap();
    let step = &grid[0];
    (
        step.iter().map(table_columns).collect(),
        step.iter().map(|f| f.record.outcome.completed()).collect(),
    )
}

const PSE: usize = 2;
const CR: usize = 4;
const MXP: usize = 6;

/// Thesis: about 12 % less peak propulsion power (MXP) than DLQR @ 1 kHz.
/// Measured here (rotor saturation, tuned gains): 12 % less. The claim holds.
#[test]
fn coregulation_lowers_peak_power_on_a_step() {
    let (rows, ok) = step_rows();
    assert!(ok[0] && ok[2]);
    let saving = 1.0 - rows[2][MXP] / rows[0][MXP];
    eprintln!(
        "MXP saving of co-reg @ 30 Hz vs DLQR @ 1 kHz: {:.1} %",
        saving * 100.0
    );
    assert!(saving > 0.05, "MXP saving only {:.1} %", saving * 100.0);
    // And it does so at about 3 % of the computation (CR).
    assert!((0.02..=0.05).contains(&rows[2][CR]), "CR {}", rows[2][CR]);
}

/// Thesis: about 75 % less normalised state error (PSE) than DLQR @ 1 kHz.
/// Measured here: the two PSE values are within 10 % of each other; the claim
/// does NOT hold in our model. Both controllers are designed from the same
/// Q, R; under co-regulation the rate stays near 30 Hz, where the DARE gain
/// is close to the 1 kHz gain (||K|| 26 vs 40, Fig. 3.4), and the step is
/// dominated by the same position transient. The thesis's fourfold PSE gap
/// between DLQR at every rate and co-regulation suggests a difference in its
/// implementation or in the unpublished normalisation X_p,j,max of eq. 4.3
/// (see the resolution report); we do not tune anything to reproduce it.
#[test]
fn coregulation_state_error_matches_dlqr_on_a_step() {
    let (rows, ok) = step_rows();
    assert!(ok[0] && ok[2]);
    let ratio = rows[2][PSE] / rows[0][PSE];
    eprintln!("PSE co-reg @ 30 Hz / DLQR @ 1 kHz = {ratio:.3} (thesis: 1.0000 / 4.1315 = 0.242)");
    assert!((ratio - 1.0).abs() < 0.10, "PSE ratio {ratio}");
}
