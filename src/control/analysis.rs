//! Closed-loop analysis for the sampling-period sweeps (thesis Fig. 3.4):
//! gain norm, spectral radius and H2 norm of the discretised closed loop.
// OWNER: control-linalg helper.

use super::{DiscreteModel, Gain};
use crate::model::linear::AugA;

/// Largest eigenvalue modulus of a square matrix.
pub fn spectral_radius(m: &AugA) -> f64 {
    let _ = m;
    todo!("control-linalg helper")
}

/// Spectral (2-) norm of the gain, the largest singular value (Fig. 3.4's ||K||).
pub fn gain_norm(k: &Gain) -> f64 {
    let _ = k;
    todo!("control-linalg helper")
}

/// H2 norm of the discrete closed loop `x+ = (Phi - Gamma K) x + B_r,d w`,
/// `y = x` (documented in the implementation); infinite when unstable.
pub fn closed_loop_h2(model: &DiscreteModel, k: &Gain) -> f64 {
    let _ = (model, k);
    todo!("control-linalg helper")
}
