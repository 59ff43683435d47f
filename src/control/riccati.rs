//! The discrete algebraic Riccati equation and DLQR gains (thesis 3.2), and
//! one forward Riccati recursion step (the FPRB controller of thesis 4.1).
// OWNER: control-linalg helper.

use super::{ControlError, DiscreteModel, Gain, LqrCost};
use crate::model::linear::AugA;

/// A stabilising DARE solution and its gain.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// `P = Phi^T P Phi - Phi^T P Gamma (R + Gamma^T P Gamma)^-1 Gamma^T P Phi + Q`.
    pub p: AugA,
    /// `K = (R + Gamma^T P Gamma)^-1 Gamma^T P Phi`.
    pub k: Gain,
    /// Relative Riccati residual `||rhs(P) - P||_F / ||P||_F`.
    pub residual: f64,
    /// Spectral radius of `Phi - Gamma K` (< 1 for a stabilising solution).
    pub closed_loop_radius: f64,
}

/// Solve the DARE for the model; errors (with the period) when no stabilising
/// solution exists or the solver fails to converge.
pub fn solve_dare(model: &DiscreteModel, cost: &LqrCost) -> Result<DareSolution, ControlError> {
    let _ = (model, cost);
    todo!("control-linalg helper")
}

/// The DLQR gain for a given Riccati matrix `P`: `(R + G^T P G)^-1 G^T P Phi`.
pub fn gain_from_p(model: &DiscreteModel, cost: &LqrCost, p: &AugA) -> Gain {
    let _ = (model, cost, p);
    todo!("control-linalg helper")
}

/// One Riccati recursion step with the current model:
/// `P+ = Phi^T P Phi - Phi^T P G (R + G^T P G)^-1 G^T P Phi + Q`; returns `(P+, K)`
/// with `K` computed from the incoming `P`.
pub fn riccati_step(model: &DiscreteModel, cost: &LqrCost, p: &AugA) -> (AugA, Gain) {
    let _ = (model, cost, p);
    todo!("control-linalg helper")
}
