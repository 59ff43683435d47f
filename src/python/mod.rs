//! The native half of the Python package `coreg` (module `coreg._native`,
//! built by maturin with the cargo feature `python`). It is a thin face on
//! the shell: flights are set up by [`crate::experiments::fly_options`] and
//! flown by [`crate::experiments::flight`], exactly as `coreg fly` does, so
//! that a flight from Python gives the command line's numbers. The Python
//! side (`python/coreg/`) turns what comes back into numpy arrays and
//! dictionaries; nothing here depends on numpy.
//!
//! Every flight runs with the interpreter's lock released, so Python
//! threads (and Ray's worker machinery) keep running meanwhile.

mod batch;
mod flight;
mod objects;
mod options;
mod stepping;
mod tune;

use pyo3::prelude::*;

pyo3::create_exception!(
    _native,
    CoregError,
    pyo3::exceptions::PyValueError,
    "A flight, mission or parameter file was refused; the message is the command line's."
);

/// An error as the command line prints it (after `error: `), the causes
/// joined with `: `.
pub(crate) fn refused(e: impl Into<anyhow::Error>) -> PyErr {
    CoregError::new_err(format!("{:#}", e.into()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CoregError", m.py().get_type::<CoregError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<objects::Params>()?;
    m.add_class::<objects::Mission>()?;
    m.add_class::<stepping::Stepper>()?;
    m.add_class::<tune::TuneObjective>()?;
    m.add_function(wrap_pyfunction!(flight::fly, m)?)?;
    m.add_function(wrap_pyfunction!(batch::fly_batch, m)?)?;
    Ok(())
}
