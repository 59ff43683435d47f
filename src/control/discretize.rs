//! Exact zero-order-hold discretisation (thesis 3.2): `Phi = e^{A T}`,
//! `Gamma = int_0^T e^{A s} B ds`, both read off `expm([[A, B], [0, 0]] T)`.
// OWNER: control-linalg helper.

use super::{ControlError, DiscreteModel};
use crate::model::linear::{AugA, AugB};

/// ZOH discretisation of the augmented model at `period` seconds.
/// Errors if the period is outside [`super::PERIOD_MIN`, `super::PERIOD_MAX`].
pub fn zoh(a: &AugA, b: &AugB, period: f64) -> Result<DiscreteModel, ControlError> {
    let _ = (a, b, period);
    todo!("control-linalg helper")
}
