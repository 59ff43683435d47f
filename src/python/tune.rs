//! `coreg._native.TuneObjective`: the cost `coreg tune` minimises (see
//! [`crate::experiments::tune`]), for the Python package's search on Ray
//! Tune. Built once per process (it flies the DLQR baseline), then scored
//! per point with the interpreter's lock released.

use super::objects::Params;
use super::refused;
use crate::control::gains::GainSourceKind;
use crate::experiments::runner::Context;
use crate::experiments::tune::{TuneObjective as Objective, TuneSettings};
use crate::model::rotors::SaturationMode;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// The gain-search cost of `coreg tune --rate-ref R --cr-weight W
/// --saturation S --gain-source G`.
#[pyclass(module = "coreg._native", name = "TuneObjective", frozen)]
pub struct TuneObjective {
    inner: Objective,
}

/// A flag's value read as the command line reads it (serde's lowercase names).
fn choice<T: serde::de::DeserializeOwned>(flag: &str, value: &str) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(value.to_string()))
        .map_err(|e| refused(anyhow::anyhow!("--{flag} {value:?}: {e}")))
}

#[pymethods]
impl TuneObjective {
    #[new]
    #[pyo3(signature = (params, rate_ref=30.0, cr_weight=1.0, saturation="rotor", gain_source="schedule", missions=None))]
    fn new(
        py: Python<'_>,
        params: &Bound<'_, Params>,
        rate_ref: f64,
        cr_weight: f64,
        saturation: &str,
        gain_source: &str,
        missions: Option<PathBuf>,
    ) -> PyResult<Self> {
        let saturation: SaturationMode = choice("saturation", saturation)?;
        let gains: GainSourceKind = choice("gain-source", gain_source)?;
        let missions = missions.unwrap_or_else(|| PathBuf::from("missions"));
        let mut ctx = Context::new(params.get().inner.clone(), &missions, Path::new("out"));
        ctx.saturation = saturation;
        let settings = TuneSettings {
            rate_ref,
            cr_weight,
            max_evaluations: 0,
            gains,
        };
        let inner = py
            .detach(|| Objective::new(&ctx, &settings))
            .map_err(refused)?;
        Ok(TuneObjective { inner })
    }

    /// `(cost, (pse_step, pse_traj, cr_step, cr_traj))` for the gains: `k_cp`
    /// on the position errors (Hz/s per m), on the attitude errors (Hz/s per
    /// rad), and `k_c` (1/s). Lost control costs 1e6 with NaN terms.
    fn cost(
        &self,
        py: Python<'_>,
        k_cp_position: f64,
        k_cp_attitude: f64,
        k_c: f64,
    ) -> (f64, [f64; 4]) {
        py.detach(|| self.inner.cost(k_cp_position, k_cp_attitude, k_c))
    }

    /// `(pse_step, pse_traj, cr_step, cr_traj)` of DLQR at the rate reference.
    #[getter]
    fn baseline(&self) -> [f64; 4] {
        self.inner.baseline()
    }
}
