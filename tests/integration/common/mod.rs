//! Shared set-up of the integration tests.

pub mod gcs;
pub mod mission;

use coreg::experiments::runner::Context;
use coreg::model::Params;
use std::path::Path;

/// An experiment context on the repository's params and missions, without
/// figures, writing (if at all) to the temp folder.
pub fn ctx() -> Context {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut c = Context::new(
        Params::hummingbird(),
        &root.join("missions"),
        &std::env::temp_dir(),
    );
    c.figures = false;
    c
}
