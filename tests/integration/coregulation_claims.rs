//! The thesis's headline Chapter 4 claims for a unit step (section 4.3.2,
//! Table 4.2), checked on our own numbers: co-regulation at a 30 Hz reference
//! against DLQR at 1 kHz.

use coreg::control::gains::GainSourceKind;
use coreg::experiments::chapter4::{
    mxp_claim, pse_flight_maxima, table_4_2_flights, table_columns,
};
use coreg::experiments::flight::Flight;
use coreg::experiments::runner::Context;
use coreg::model::Params;
use std::path::Path;

fn step_flights() -> Vec<Flight> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut c = Context::new(
        Params::hummingbird(),
        &root.join("missions"),
        &std::env::temp_dir(),
    );
    c.figures = false;
    table_4_2_flights(&c, GainSourceKind::Schedule)
        .unwrap()
        .swap_remove(0)
}

fn step_rows() -> (Vec<[f64; 7]>, Vec<bool>) {
    let step = step_flights();
    (
        step.iter().map(table_columns).collect(),
        step.iter().map(|f| f.record.outcome.completed()).collect(),
    )
}

const PSE: usize = 2;
const CR: usize = 4;
const MXP: usize = 6;

/// Thesis: about 12 % less peak propulsion power (MXP) than DLQR @ 1 kHz.
/// Measured here (rotor saturation, tuned gains): 12 % less. The claim holds
/// as stated, against 1 kHz; against DLQR at the same rate it does not
/// ([`peak_power_saving_is_a_rate_effect`]).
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

/// The same claim under the second reading of `X_p,j,max` (each flight's own
/// state maxima, eq. 4.3): co-regulation is 5 % below DLQR @ 1 kHz, not the
/// thesis's 76 %; and DLQR @ 5 Hz is six times co-regulation, where the
/// thesis has DLQR flat across rates (4.13, 4.05, 4.06). Neither reading
/// reproduces Table 4.2's PSE column.
#[test]
fn coregulation_state_error_under_flight_maxima_normalisation() {
    let step = step_flights();
    assert!(step[0].record.outcome.completed() && step[2].record.outcome.completed());
    let p = coreg::model::Params::hummingbird();
    let pse: Vec<f64> = step.iter().map(|f| pse_flight_maxima(f, &p)).collect();
    let ratio = pse[2] / pse[0];
    let slow = pse[4] / pse[2];
    eprintln!("flight-maxima PSE: co-reg 30 / DLQR 1 kHz = {ratio:.3} (thesis 0.242); DLQR 5 Hz / co-reg 30 = {slow:.2} (thesis 4.06)");
    assert!((0.85..1.0).contains(&ratio), "ratio {ratio}");
    assert!(slow > 4.0, "DLQR @ 5 Hz / co-reg = {slow}");
    // The two readings are different numbers (the second is not the envelope).
    assert!((pse[0] - step[0].metrics.pse).abs() > 1e-3 * pse[0]);
}

/// The MXP claim against DLQR at co-regulation's own average rate (the
/// last row of the step flights, 30.2 Hz): co-regulation's peak power is
/// about 34 % ABOVE it. The 12 % saving against 1 kHz is an effect of the
/// lower rate (a slower DARE gain asks for smaller inputs, Fig. 3.4), not of
/// co-regulation.
#[test]
fn peak_power_saving_is_a_rate_effect() {
    let step = step_flights();
    assert!(step.iter().all(|f| f.record.outcome.completed()));
    let c = mxp_claim(&step).unwrap();
    eprintln!(
        "MXP saving: {:.1} % vs 1 kHz, {:.1} % vs DLQR @ {:.2} Hz",
        100.0 * c.saving_vs_1khz,
        100.0 * c.saving_vs_equal_rate,
        c.equal_rate_hz
    );
    assert!(
        (29.0..32.0).contains(&c.equal_rate_hz),
        "equal rate {}",
        c.equal_rate_hz
    );
    assert!(c.saving_vs_1khz > 0.05);
    assert!(
        c.saving_vs_equal_rate < -0.2,
        "saving vs equal rate {}",
        c.saving_vs_equal_rate
    );
}

/// `pse-claim`: no combination of gain source (dare, fprb from P_0 = DARE,
/// Q or 0, schedule), integrator feedback on/off, saturation (none,
/// channel, rotor) and PSE normalisation (envelope, flight maxima)
/// reproduces the thesis's step pattern (every ratio within 25 %).
/// Measured: the closest is fprb/channel/no-int/flight maxima, mean |ln
/// ratio| 0.57. With a warm Riccati start (DARE, schedule, fprb from the
/// DARE) co-regulation's PSE stays within 0.9-1.25 of DLQR @ 1 kHz's in
/// every setting (thesis: 0.24): its rate stays near 30 Hz where the DARE
/// gain is close to the 1 kHz one. A cold start (P_0 = Q or 0) makes the
/// first inputs small, as the thesis describes, but PSE then rises (2.5-8.7
/// times DLQR's), the opposite of the thesis's 0.24.
#[test]
fn no_setting_reproduces_the_thesis_step_pattern() {
    use coreg::control::gains::GainSourceKind;
    let c = crate::common::ctx();
    let pats = coreg::experiments::pse_claim::patterns(&c).unwrap();
    assert_eq!(pats.len(), 60);
    assert!(pats.iter().all(|p| !p.reproduces));
    for p in &pats {
        let cold = matches!(p.gains, GainSourceKind::FprbQ | GainSourceKind::FprbZero);
        let pse = p.values[2];
        let expected = if cold { 2.0..10.0 } else { 0.9..1.25 };
        assert!(
            expected.contains(&pse),
            "{:?}/{:?}/int {}/{}: PSE ratio {pse}",
            p.gains,
            p.saturation,
            p.integral_feedback,
            p.pse_normalisation,
        );
    }
    let best = pats
        .iter()
        .map(|p| p.log_error)
        .fold(f64::INFINITY, f64::min);
    assert!(best > 0.4, "closest setting log error {best}");
    // Integrator feedback is a real variation: switching it off changes
    // the flights (TE of the same gain source and saturation differs).
    let te = |integral: bool| {
        pats.iter()
            .find(|p| {
                p.gains == GainSourceKind::Schedule
                    && p.saturation == coreg::model::rotors::SaturationMode::Rotor
                    && p.integral_feedback == integral
            })
            .map(|p| p.values[0])
            .unwrap()
    };
    assert!(
        (te(true) - te(false)).abs() > 0.01,
        "{} vs {}",
        te(true),
        te(false)
    );
}
