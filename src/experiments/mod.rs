//! Reproductions of the thesis tables and figures, and the headless `fly`
//! command's driver. This is shell code: it reads files, writes CSV, JSON and
//! PNG under `out/`, and measures wall-clock time.

pub mod chapter5;
pub mod flight;
pub mod output;
pub mod plot;
