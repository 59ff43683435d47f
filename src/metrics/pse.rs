//! The two readings of `X_p,j,max` in PSE (eq. 4.3).
//!
//! The thesis defines PSE as "the norm of a dimensionless vector consisting
//! of the normalized, time-weighted average of each state error" and divides
//! state `j` by `X_p,j,max^2` without giving its values. Its notation puts
//! `X_p,j,max` beside `x_c,max`, "the maximum allowable sampling rate set for
//! the controller" (eq. 4.2), and `U_p,max`, "determined appropriately using
//! maximum rotor thrust from system specifications" (section 4.1.2): both are
//! design limits, not quantities measured on a flight. Read the same way,
//! `X_p,j,max` is the largest allowable value of state `j`, the vehicle's
//! envelope ([`MetricConfig::DEFAULT_STATE_MAX`]), and that is our primary
//! PSE ([`Metrics::pse`](super::Metrics::pse)). The values of the envelope
//! are ours, not the thesis's.
//!
//! The other reading a reader of eq. 4.3 may take is "the largest value the
//! state reached in this flight": each state error is then measured against
//! the state's own excursion, which makes PSE nearly independent of how large
//! the excursions were. [`flight_state_maxima`] and [`pse_flight_maxima`]
//! compute it; the experiments report both.

use super::{compute, MetricConfig};
use crate::model::VehicleParams;
use crate::sim::FlightRecord;

/// Which `X_p,j,max` a PSE uses (eq. 4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PseNormalisation {
    /// The vehicle envelope of [`MetricConfig::state_max`] (primary).
    Envelope,
    /// Each state's largest `|X_p,j|` over the flight's samples.
    FlightMaxima,
}

/// Below this a state never left zero (e.g. yaw on a pure step), and its
/// flight maximum is replaced by 1 in the state's unit so that a zero error
/// over a zero excursion counts as zero, not 0/0.
const ZERO_EXCURSION: f64 = 1e-9;

/// The largest `|X_p,j|` over the samples of a flight, per state; a state that
/// stayed within 1e-9 of zero gets 1 (see [`ZERO_EXCURSION`]).
pub fn flight_state_maxima(record: &FlightRecord) -> [f64; 12] {
    let mut out = [0.0_f64; 12];
    for s in &record.samples {
        for (j, m) in out.iter_mut().enumerate() {
            *m = m.max(s.state[j].abs());
        }
    }
    for m in &mut out {
        if m.is_nan() || *m <= ZERO_EXCURSION {
            *m = 1.0;
        }
    }
    out
}

/// PSE (eq. 4.3) with `X_p,j,max` the flight's own state maxima
/// ([`flight_state_maxima`]); `cfg.rate_max` is unused.
pub fn pse_flight_maxima(
    record: &FlightRecord,
    vehicle: &VehicleParams,
    cfg: &MetricConfig,
) -> f64 {
    let cfg = MetricConfig {
        state_max: flight_state_maxima(record),
        ..cfg.clone()
    };
    compute(record, vehicle, &cfg).pse
}

/// PSE of a flight under either normalisation.
pub fn pse(
    record: &FlightRecord,
    vehicle: &VehicleParams,
    cfg: &MetricConfig,
    norm: PseNormalisation,
) -> f64 {
    match norm {
        PseNormalisation::Envelope => compute(record, vehicle, cfg).pse,
        PseNormalisation::FlightMaxima => pse_flight_maxima(record, vehicle, cfg),
    }
}
