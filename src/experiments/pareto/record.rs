//! One point of the study: the flights of one controller setting on one
//! scenario, over seeds, reduced to means with 95 % intervals.

use super::config::{ParetoConfig, Scenario};
use super::stats::mean_ci;
use crate::experiments::flight::Flight;
use crate::metrics::pse::pse_flight_maxima;
use crate::metrics::MetricConfig;
use serde::Serialize;

/// One point of the study: a controller setting on a scenario, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    pub mission: String,
    pub disturbance: String,
    /// `dlqr` or `coreg`.
    pub controller: String,
    pub settings: serde_json::Value,
    pub seeds: Vec<u64>,
    /// Means over the seeds that kept control, and the half-widths of their
    /// 95 % intervals (Student's t; 0 for a deterministic one-seed point).
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "PSE")]
    pub pse: f64,
    /// PSE with `X_p,j,max` the flight's own state maxima (eq. 4.3, second
    /// reading, [`crate::metrics::pse`]).
    #[serde(rename = "PSE_flight_maxima")]
    pub pse_fm: f64,
    #[serde(rename = "TE")]
    pub te: f64,
    #[serde(rename = "MXP")]
    pub mxp: f64,
    #[serde(rename = "CR_ci")]
    pub cr_ci: f64,
    #[serde(rename = "PSE_ci")]
    pub pse_ci: f64,
    #[serde(rename = "PSE_flight_maxima_ci")]
    pub pse_fm_ci: f64,
    #[serde(rename = "TE_ci")]
    pub te_ci: f64,
    #[serde(rename = "MXP_ci")]
    pub mxp_ci: f64,
    /// Mean control CPU time per flight (monotonic clock, sum over the
    /// control steps), s: noisy on a shared machine, reported beside CR.
    pub control_cpu_s: f64,
    /// Seeds on which the flight lost control (left out of the means).
    pub lost_control: usize,
    /// Per seed, for the paired comparison: CR, PSE, TE (NaN if lost).
    #[serde(skip)]
    pub(super) per_seed: Vec<[f64; 3]>,
}

fn record(
    sc: &Scenario,
    controller: &str,
    settings: serde_json::Value,
    seeds: &[u64],
    flights: &[&Flight],
    params: &crate::model::Params,
) -> Record {
    let exact = !sc.is_random();
    let ok: Vec<&&Flight> = flights
        .iter()
        .filter(|f| f.record.outcome.completed())
        .collect();
    let col = |g: &dyn Fn(&Flight) -> f64| -> (f64, f64) {
        let v: Vec<f64> = ok.iter().map(|f| g(f)).collect();
        mean_ci(&v, exact)
    };
    let cfg = MetricConfig::default();
    let (cr, cr_ci) = col(&|f| f.metrics.cr);
    let (pse, pse_ci) = col(&|f| f.metrics.pse);
    let (pse_fm, pse_fm_ci) = col(&|f| pse_flight_maxima(&f.record, &params.vehicle, &cfg));
    let (te, te_ci) = col(&|f| f.metrics.te);
    let (mxp, mxp_ci) = col(&|f| f.metrics.mxp);
    let cpu = flights
        .iter()
        .map(|f| f.record.holds.iter().map(|h| h.exec_time).sum::<f64>())
        .sum::<f64>()
        / flights.len().max(1) as f64;
    let per_seed = flights
        .iter()
        .map(|f| {
            if f.record.outcome.completed() {
                [f.metrics.cr, f.metrics.pse, f.metrics.te]
            } else {
                [f64::NAN; 3]
            }
        })
        .collect();
    Record {
        mission: sc.mission.clone(),
        disturbance: sc.disturbance.clone(),
        controller: controller.into(),
        settings,
        seeds: seeds.to_vec(),
        cr,
        pse,
        pse_fm,
        te,
        mxp,
        cr_ci,
        pse_ci,
        pse_fm_ci,
        te_ci,
        mxp_ci,
        control_cpu_s: cpu,
        lost_control: flights.len() - ok.len(),
        per_seed,
    }
}

/// Consecutive flights with the same scenario and settings form one record.
pub(super) fn group(
    cfg: &ParetoConfig,
    index: &[(usize, serde_json::Value)],
    flights: &[Flight],
    controller: &str,
    params: &crate::model::Params,
) -> Vec<Record> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flights.len() {
        let (si, settings) = &index[i];
        let mut j = i;
        while j < flights.len() && index[j].0 == *si && index[j].1 == *settings {
            j += 1;
        }
        let sc = &cfg.scenarios[*si];
        let seeds: Vec<u64> = flights[i..j]
            .iter()
            .map(|f| f.settings.environment.as_ref().map(|e| e.seed).unwrap_or(0))
            .collect();
        let fl: Vec<&Flight> = flights[i..j].iter().collect();
        out.push(record(
            sc,
            controller,
            settings.clone(),
            &seeds,
            &fl,
            params,
        ));
        i = j;
    }
    out
}
