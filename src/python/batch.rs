//! `coreg._native.fly_batch`: many flights in one call (one Ray task of a
//! sweep), with the interpreter's lock released for the whole batch.

use super::flight::{json_text, prepare};
use super::objects::{Mission, Params};
use crate::experiments::{flight, runner};
use pyo3::prelude::*;

/// Fly every `(mission index, options JSON)` job. Returns, in job order,
/// each flight's `coreg fly --json` object as text, or for a job that was
/// refused `{"error": MESSAGE}` (one bad job does not lose the batch).
/// `threads = False` flies them one after another on this thread (a Ray
/// worker owns one core); `True` on all cores with the experiment runner's
/// pool (the same flights, for comparison).
#[pyfunction]
#[pyo3(signature = (params, missions, jobs, threads=false))]
pub fn fly_batch(
    py: Python<'_>,
    params: &Bound<'_, Params>,
    missions: Vec<Bound<'_, Mission>>,
    jobs: Vec<(usize, String)>,
    threads: bool,
) -> PyResult<Vec<String>> {
    let p = params.get();
    let ms: Vec<&Mission> = missions.iter().map(|m| m.get()).collect();
    py.detach(|| {
        let error = |e: anyhow::Error| serde_json::json!({ "error": format!("{e:#}") }).to_string();
        let prepared: Vec<anyhow::Result<(&Mission, _)>> = jobs
            .iter()
            .map(|(i, o)| {
                let m = *ms
                    .get(*i)
                    .ok_or_else(|| anyhow::anyhow!("mission index {i} out of range"))?;
                Ok((m, prepare(p, m, o)?))
            })
            .collect();
        if !threads {
            return Ok(prepared
                .into_iter()
                .map(|j| {
                    j.and_then(|(m, s)| Ok(flight::fly(&p.inner, &m.inner, &s, false)?))
                        .map_or_else(error, |f| json_text(&f, p))
                })
                .collect());
        }
        let ok: Vec<_> = prepared
            .iter()
            .filter_map(|j| j.as_ref().ok())
            .map(|(m, s)| (m.inner.clone(), s.clone()))
            .collect();
        let mut flown = runner::fly_all(&p.inner, &ok, false)
            .map_err(super::refused)?
            .into_iter();
        Ok(prepared
            .into_iter()
            .map(|j| match j {
                Ok(_) => flown.next().map_or_else(
                    || error(anyhow::anyhow!("flight missing")),
                    |f| json_text(&f, p),
                ),
                Err(e) => error(e),
            })
            .collect())
    })
}
