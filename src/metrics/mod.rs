//! CPS metrics of thesis sections 3.5 and 4.2: CSE (3.6), MSE (3.7), CE (3.8),
//! CR (4.2), PSE (4.3), TE (4.4), PWR (4.6), MXP (4.7), on the uniform grid.
// OWNER: metrics helper.

use crate::model::VehicleParams;
use crate::sim::FlightRecord;
use serde::Serialize;

/// Settings the metric definitions need.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricConfig {
    /// `x_c,max` of the CR metric, Hz (1000 in the thesis).
    pub rate_max: f64,
}

impl Default for MetricConfig {
    fn default() -> Self {
        MetricConfig { rate_max: 1000.0 }
    }
}

/// All metrics of one flight; JSON keys are the thesis abbreviations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    #[serde(rename = "CSE")]
    pub cse: f64,
    #[serde(rename = "MSE")]
    pub mse: f64,
    #[serde(rename = "CE")]
    pub ce: f64,
    #[serde(rename = "TE")]
    pub te: f64,
    #[serde(rename = "PSE")]
    pub pse: f64,
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "PWR")]
    pub pwr: f64,
    #[serde(rename = "MXP")]
    pub mxp: f64,
}

/// Compute every metric of a flight.
pub fn compute(record: &FlightRecord, vehicle: &VehicleParams, cfg: &MetricConfig) -> Metrics {
    let _ = (record, vehicle, cfg);
    todo!("metrics helper")
}
