//! The parameter set and the mission a Python flight is flown with, loaded
//! and validated once by the same code as the command line's.

use super::refused;
use crate::guidance::mission;
use crate::model;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// Where `coreg fly` looks for parameters by default (the bundled
/// Hummingbird copy when the file is not there).
pub(crate) const DEFAULT_PARAMS: &str = "params/hummingbird.toml";

/// A vehicle's parameter set (`params/*.toml`).
#[pyclass(module = "coreg._native", name = "Params", frozen)]
pub struct Params {
    pub(crate) inner: model::Params,
    pub(crate) path: PathBuf,
}

#[pymethods]
impl Params {
    /// Read and validate a parameter file; `None` is the bundled Hummingbird set.
    #[staticmethod]
    #[pyo3(signature = (path=None))]
    fn load(path: Option<PathBuf>) -> PyResult<Self> {
        let path = path.unwrap_or_else(|| PathBuf::from(DEFAULT_PARAMS));
        let inner = model::Params::load(&path).map_err(refused)?;
        Ok(Params { inner, path })
    }

    /// Parameters from TOML text; `origin` names them in messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin="<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        let path = PathBuf::from(origin);
        let inner = model::Params::from_toml_str(text, &path).map_err(refused)?;
        Ok(Params { inner, path })
    }

    /// The parameters as TOML (every value exactly; [`Params::from_toml`]
    /// reads it back, e.g. on another machine of a Ray cluster).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner).map_err(refused)
    }

    /// The file the parameters came from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The parameters as JSON (the form of `coreg fly --json`'s `vehicle`, `lqr`).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner).map_err(refused)
    }

    fn __repr__(&self) -> String {
        format!("Params.load({:?})", self.path.display().to_string())
    }
}

/// A validated mission and the TOML it came from (its `[disturbance]` and
/// `[sensors]` tables are read from the text at flight time, as the
/// command line reads them).
#[pyclass(module = "coreg._native", name = "Mission", frozen)]
pub struct Mission {
    pub(crate) inner: mission::Mission,
    pub(crate) text: String,
    pub(crate) path: PathBuf,
}

impl Mission {
    fn parse(text: String, path: PathBuf) -> PyResult<Self> {
        let inner = mission::Mission::from_toml_str(&text, &path).map_err(refused)?;
        Ok(Mission { inner, text, path })
    }
}

#[pymethods]
impl Mission {
    /// Read a mission file; a bundled mission's name (e.g. `square`) or
    /// `missions/NAME.toml` is the bundled copy when the file is not here.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let inner = mission::Mission::load(&path).map_err(refused)?;
        let text = match crate::files::bundled_mission(&path) {
            Some(t) => t.to_string(),
            None => std::fs::read_to_string(&path)
                .map_err(|e| refused(anyhow::anyhow!("reading {}: {e}", path.display())))?,
        };
        Ok(Mission { inner, text, path })
    }

    /// A mission from TOML text; `origin` names it in messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin="<string>"))]
    fn from_toml(text: String, origin: &str) -> PyResult<Self> {
        Self::parse(text, PathBuf::from(origin))
    }

    /// A mission from JSON text with the file's keys (`name`, `start`,
    /// `leg_time`, `waypoint = [{position, leg_time?, rate_ref?}]`, ...).
    #[staticmethod]
    #[pyo3(signature = (json, origin="<dict>"))]
    fn from_json(json: &str, origin: &str) -> PyResult<Self> {
        let table: toml::Table = serde_json::from_str(json).map_err(|e| {
            refused(anyhow::anyhow!(
                "{origin}: not a mission table ({e}); a key may not be None"
            ))
        })?;
        let text = toml::to_string(&table).map_err(refused)?;
        Self::parse(text, PathBuf::from(origin))
    }

    /// A mission from a dict with a mission file's keys (`name`, `start`
    /// [x, y, z] m, `leg_time` s, `waypoint`: a list of `{position,
    /// leg_time?, rate_ref?}`, optional `description`, `disturbance`,
    /// `sensors`), checked as a file is.
    #[staticmethod]
    #[pyo3(signature = (d, origin="<dict>"))]
    fn from_dict(d: &Bound<'_, PyAny>, origin: &str) -> PyResult<Self> {
        let json: String = d
            .py()
            .import("json")?
            .call_method1("dumps", (d,))?
            .extract()?;
        Self::from_json(&json, origin)
    }

    /// The mission's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Where the mission came from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The mission's TOML text.
    #[getter]
    fn text(&self) -> String {
        self.text.clone()
    }

    /// Start position, m (ENU).
    #[getter]
    fn start(&self) -> [f64; 3] {
        self.inner.start.into()
    }

    /// `(position, leg_time)` of every waypoint, m and s.
    #[getter]
    fn waypoints(&self) -> Vec<([f64; 3], f64)> {
        self.inner
            .waypoints
            .iter()
            .map(|w| (w.position.into(), w.leg_time))
            .collect()
    }

    /// The sum of the leg times, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    fn __repr__(&self) -> String {
        format!(
            "Mission({:?}, {} waypoints, {} s)",
            self.inner.name,
            self.inner.waypoints.len(),
            self.inner.duration()
        )
    }
}

impl Mission {
    pub(crate) fn origin(&self) -> &Path {
        &self.path
    }
}
