//! `coreg._native.fly`: one flight, its `coreg fly --json` object and its
//! samples on the uniform grid as raw little-endian `f64` buffers (the
//! Python side views them as numpy arrays without a copy per element).

use super::objects::{Mission, Params};
use super::options::fly_options;
use super::refused;
use crate::experiments::flight::{self, Flight, FlightSettings};
use crate::experiments::fly_options::PreparedFlight;
use crate::experiments::output;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// The settings of one flight of `mission` from JSON options, checked as
/// `coreg fly` checks its flags.
pub(crate) fn prepare(
    params: &Params,
    mission: &Mission,
    options: &str,
) -> anyhow::Result<FlightSettings> {
    let opts = fly_options(options, &params.path, mission.origin())?;
    let PreparedFlight { settings, .. } =
        opts.prepare_with(params.inner.clone(), mission.inner.clone(), &mission.text)?;
    Ok(settings)
}

/// A flight's `--json` object as text.
pub(crate) fn json_text(f: &Flight, params: &Params) -> String {
    output::flight_json(f, &params.inner).to_string()
}

fn bytes(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(f64::to_le_bytes).collect()
}

/// Fly `mission` with `options` (a JSON object of `coreg fly` flags).
/// Returns the `--json` object as text and the grid samples as buffers:
/// `t` (n), `state` (n x 12), `inputs` (n x 4), `rotor_thrusts` (n x 4),
/// `rate_hz` (n). `measure` times the control task on the wall clock (as
/// `coreg fly` without `--no-timing`; the metrics do not depend on it).
#[pyfunction]
#[pyo3(signature = (params, mission, options, measure=false))]
#[allow(clippy::type_complexity)]
pub fn fly<'py>(
    py: Python<'py>,
    params: &Bound<'py, Params>,
    mission: &Bound<'py, Mission>,
    options: &str,
    measure: bool,
) -> PyResult<(String, [Bound<'py, PyBytes>; 5])> {
    let (p, m) = (params.get(), mission.get());
    let (json, buffers) = py
        .detach(|| -> anyhow::Result<(String, [Vec<u8>; 5])> {
            let settings = prepare(p, m, options)?;
            let f = flight::fly(&p.inner, &m.inner, &settings, measure)?;
            let s = &f.record.samples;
            let buffers = [
                bytes(s.iter().map(|x| x.t)),
                bytes(s.iter().flat_map(|x| x.state.iter().copied())),
                bytes(s.iter().flat_map(|x| x.input.iter().copied())),
                bytes(s.iter().flat_map(|x| x.thrusts.iter().copied())),
                bytes(s.iter().map(|x| x.rate_hz)),
            ];
            Ok((json_text(&f, p), buffers))
        })
        .map_err(refused)?;
    Ok((json, buffers.map(|b| PyBytes::new(py, &b))))
}
