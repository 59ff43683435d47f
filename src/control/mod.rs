//! Controllers: exact ZOH discretisation, the discrete algebraic Riccati
//! equation and DLQR gains (thesis 3.2), closed-loop analysis, and the
//! physical controller that the simulation engine calls at every control instant.

pub mod analysis;
pub mod coregulated;
pub mod cyber;
pub mod discretize;
pub mod gains;
pub mod linalg;
pub mod physical;
pub mod riccati;

use crate::model::linear::{AugA, AugB};
use crate::model::LqrWeights;
use nalgebra::SMatrix;

/// DLQR state-feedback gain, `u = -K (X_aug - X_aug,ref)`: 4 x 15.
pub type Gain = SMatrix<f64, 4, 15>;
/// Input weight matrix, 4 x 4.
pub type InputWeight = SMatrix<f64, 4, 4>;

/// Shortest and longest sampling period the controllers accept, s.
pub const PERIOD_MIN: f64 = 1e-3;
/// See [`PERIOD_MIN`].
pub const PERIOD_MAX: f64 = 1.0;

/// The LQR cost `sum x^T Q x + u^T R u` as matrices (thesis Table 3.1).
#[derive(Debug, Clone, PartialEq)]
pub struct LqrCost {
    pub q: AugA,
    pub r: InputWeight,
}

impl LqrCost {
    /// `Q = q_scale diag(q)`, `R = diag(r)`.
    pub fn from_weights(w: &LqrWeights) -> Self {
        let mut q = AugA::zeros();
        for i in 0..15 {
            q[(i, i)] = w.q_scale * w.q[i];
        }
        let mut r = InputWeight::zeros();
        for i in 0..4 {
            r[(i, i)] = w.r[i];
        }
        LqrCost { q, r }
    }
}

/// A discrete-time model `x[k+1] = Phi x[k] + Gamma u[k]` at one period.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteModel {
    pub period: f64,
    pub phi: AugA,
    pub gamma: AugB,
}

/// Why a controller could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("sampling period {period} s is outside [{PERIOD_MIN}, {PERIOD_MAX}] s")]
    PeriodOutOfRange { period: f64 },
    #[error("no stabilising DARE solution at sampling period {period} s: {reason}")]
    NoStabilisingSolution { period: f64, reason: String },
    #[error("co-regulation needs a [cyber] section in the params file")]
    MissingCyberParams,
    /// The reference (e.g. a trajectory or its rate plan) could not be built.
    #[error("{0}")]
    Reference(String),
}
