//! The simulation engine: thesis Algorithms 1 and 2. A controller picks an
//! input and a hold period at each control instant; the nonlinear plant is
//! integrated over that zero-order-hold interval on its own (adaptive DP5(4));
//! the flight is sampled on a uniform grid for the metrics.

pub mod clock;
pub mod engine;
pub mod environment;
pub mod ode;
pub mod record;

pub use engine::{Engine, EngineConfig, Ground, Observer, Simulation, StepReport, Stopwatch};
pub use record::{FlightRecord, Hold, Outcome, Sample};

use crate::model::Params;

use crate::guidance::Reference;
use crate::model::rotors::Actuation;
use crate::model::{Input, PhysState};
use serde::Serialize;

/// What a controller decides at one control instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Commanded input `U_p`, before saturation.
    pub input: Input,
    /// How long the input is held, s (the next control instant is `t + period`).
    pub period: f64,
    /// Cyber-controller input `u_c` (Hz/s) that chose the period; 0 for fixed rate.
    pub rate_input: f64,
    /// The rate reference in force, Hz.
    pub rate_ref: f64,
}

/// Work a controller has done, counted (not modelled): thesis Chapter 4's savings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ControlCounters {
    /// Control-law evaluations (control task executions).
    pub evaluations: u64,
    /// Full DARE solves.
    pub dare_solves: u64,
    /// Single Riccati recursion steps (FPRB).
    pub riccati_steps: u64,
    /// Gain-schedule look-ups.
    pub schedule_lookups: u64,
    /// ZOH discretisations (matrix exponentials).
    pub discretisations: u64,
}

/// A discrete controller run by the engine.
pub trait Controller {
    /// Compute the input held from `t` and the length of the hold.
    fn command(&mut self, t: f64, state: &PhysState, reference: &Reference) -> Command;
    /// Learn what the actuators applied for the last command (anti-windup),
    /// and advance internal states (integrators) over the hold.
    fn applied(
        &mut self,
        actuation: &Actuation,
        state: &PhysState,
        reference: &Reference,
        period: f64,
    );
    /// Work counters so far.
    fn counters(&self) -> ControlCounters;
    /// Short description for reports, e.g. `dlqr@50Hz`.
    fn label(&self) -> String;
}

/// The observer of one whole flight run off the caller's thread (e.g. one
/// Rerun feed of an experiment): moved to the worker thread that flies it,
/// finished after the flight.
pub trait FlightObserver: Observer + Send {
    /// The flight is over (ended or lost control); flush what is pending.
    fn finish(self: Box<Self>);
}

/// Gives every flight of a batch its own [`FlightObserver`] (`coreg
/// experiment --rrd`: one Rerun feed per flight, all in one recording).
/// `Job` is what the caller knows of each flight (for the experiments: the
/// mission and the flight settings). Without one the flights run unobserved,
/// exactly as fast as without telemetry.
pub trait FlightObservers<Job>: Send + Sync {
    /// Called once per batch before any of its flights starts, with every
    /// flight of the batch (so a viewer layout can name them all up front).
    /// Returns one observer per job, in job order (`None`: that flight is not
    /// observed).
    fn observers(&self, params: &Params, jobs: &[Job]) -> Vec<Option<Box<dyn FlightObserver>>>;
}
