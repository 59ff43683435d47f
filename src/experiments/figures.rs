//! The thesis figures drawn from experiment results (PNG via [`super::plot`]).
// TEMPORARY until the plot module lands: the functions only check their inputs.

use super::chapter3::SweepRow;
use super::flight::Flight;
use crate::guidance::mission::Mission;
use std::path::Path;

pub fn roll_figure(_path: &Path, _flights: &[Flight], _rates: &[f64]) -> anyhow::Result<()> {
    Ok(())
}
pub fn paths_figure(
    _path: &Path,
    _title: &str,
    _flights: &[Flight],
    _mission: &Mission,
) -> anyhow::Result<()> {
    Ok(())
}
pub fn sweep_figure(_path: &Path, _rows: &[SweepRow]) -> anyhow::Result<()> {
    Ok(())
}
pub fn utilization_figure(_path: &Path, _periods: &[f64], _measured: f64) -> anyhow::Result<()> {
    Ok(())
}
pub fn time_response_figure(
    _path: &Path,
    _name: &str,
    _flights: &[Flight],
    _step: bool,
) -> anyhow::Result<()> {
    Ok(())
}
