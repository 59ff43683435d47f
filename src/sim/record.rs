//! What a flight leaves behind: the uniform-grid samples the metrics read,
//! the control holds, and the outcome.

use super::ControlCounters;
use crate::guidance::Reference;
use crate::model::rotors::RotorThrusts;
use crate::model::{Input, PhysState};
use serde::Serialize;

/// One sample on the uniform metric grid (`t = i * dt`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Physical state at `t` (from the integrator's dense output).
    pub state: PhysState,
    /// Reference at `t`.
    pub reference: Reference,
    /// Input applied at `t` (held since the last control instant).
    pub input: Input,
    /// Rotor thrusts at `t`, N.
    pub thrusts: RotorThrusts,
    /// Sampling rate of the hold containing `t`, Hz (`1 / T_d`).
    pub rate_hz: f64,
}

/// One zero-order-hold interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    /// Control instant, s.
    pub t: f64,
    /// Hold length, s.
    pub period: f64,
    /// Commanded input, before saturation.
    pub commanded: Input,
    /// Applied input.
    pub applied: Input,
    /// Rotor thrusts, N.
    pub thrusts: RotorThrusts,
    /// Whether a limit was active.
    pub saturated: bool,
    /// Cyber-controller input `u_c`, Hz/s.
    pub rate_input: f64,
    /// Rate reference, Hz.
    pub rate_ref: f64,
    /// Wall-clock time spent computing this command, s (monotonic clock in
    /// the shell; 0 when the engine runs without a clock).
    pub exec_time: f64,
}

/// How a flight ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Outcome {
    /// Flew to the stop time.
    Completed,
    /// Left the controllable envelope at `time`.
    LostControl { time: f64, reason: String },
}

impl Outcome {
    pub fn completed(&self) -> bool {
        matches!(self, Outcome::Completed)
    }
}

/// The whole record of one flight.
#[derive(Debug, Clone)]
pub struct FlightRecord {
    /// Grid spacing of `samples`, s.
    pub dt: f64,
    pub samples: Vec<Sample>,
    pub holds: Vec<Hold>,
    pub outcome: Outcome,
    /// State at the end of the flight.
    pub final_state: PhysState,
    /// Time the flight ended, s (the stop time, or the time control was lost).
    pub t_end: f64,
    /// Controller work counters.
    pub counters: ControlCounters,
    /// ODE integrator counters.
    pub ode: super::ode::OdeStats,
}
