//! A flight one control instant at a time, driven from Python (the
//! Gymnasium environment `coreg.gym.RateControlEnv`): before each instant
//! the caller sets either the next sampling rate itself or co-regulation's
//! rate reference, then the engine flies the hold that follows
//! ([`crate::sim::Simulation::step`], the same step `Engine::run` loops).

use super::flight::prepare;
use super::objects::{Mission, Params};
use super::refused;
use crate::control::coregulated::CoRegulated;
use crate::control::gains::{GainSchedule, GainSource, GainSourceKind, SCHEDULE_POINTS};
use crate::control::physical::{fmt_rate, FeedbackLaw};
use crate::control::{ControlError, LqrCost};
use crate::experiments::flight::{reference_source, ControllerSpec};
use crate::guidance::{Reference, ReferenceSource};
use crate::model::linear::augmented_model;
use crate::model::rotors::Actuation;
use crate::model::{Input, PhysState};
use crate::sim::environment::Environment;
use crate::sim::{Command, ControlCounters, Controller, Simulation};
use pyo3::prelude::*;

/// The DLQR at a sampling rate chosen from outside at every instant (the
/// agent's action): the gain for the period comes from the same log-rate
/// schedule co-regulation uses, the feedback law is the thesis's (eq. 3.4
/// with integral action).
struct CommandedRate {
    law: FeedbackLaw,
    gains: GainSchedule,
    rate: f64,
    evaluations: u64,
}

impl Controller for CommandedRate {
    fn command(&mut self, _t: f64, x: &PhysState, r: &Reference) -> Command {
        self.evaluations += 1;
        let period = 1.0 / self.rate;
        let input = match self.gains.gain(period) {
            Ok(k) => self.law.input(&k, x, r),
            // The engine reports a non-finite input as lost control.
            Err(_) => Input::repeat(f64::NAN),
        };
        Command {
            input,
            period,
            rate_input: 0.0,
            rate_ref: self.rate,
        }
    }

    fn applied(&mut self, actuation: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        self.law.integrate(actuation, x, r, period);
    }

    fn counters(&self) -> ControlCounters {
        self.gains.work().counters(self.evaluations)
    }

    fn label(&self) -> String {
        format!("commanded@{}Hz", fmt_rate(self.rate))
    }
}

/// What the action sets.
enum Actuated {
    /// The next sampling rate, Hz.
    Rate(CommandedRate),
    /// Co-regulation's rate reference `x_c,ref`, Hz (thesis eq. 4.2); the
    /// cyber controller picks the rate.
    RateRef(CoRegulated),
}

impl Actuated {
    fn controller(&mut self) -> &mut dyn Controller {
        match self {
            Actuated::Rate(c) => c,
            Actuated::RateRef(c) => c,
        }
    }
}

/// One flight flown a control instant at a time.
#[pyclass(module = "coreg._native", name = "Stepper", unsendable)]
pub struct Stepper {
    sim: Simulation,
    actuated: Actuated,
    reference: Box<dyn ReferenceSource>,
    rate: f64,
    rate_min: f64,
    rate_max: f64,
    t_stop: f64,
    executions: u64,
}

/// Physical error (position and velocity against the reference, attitude
/// and body rates as they are) followed by the sampling rate, Hz.
fn observation(x: &PhysState, r: &Reference, rate: f64) -> Vec<f64> {
    let mut o: Vec<f64> = x.iter().copied().collect();
    for i in 0..3 {
        o[i] -= r.position[i];
        o[6 + i] -= r.velocity[i];
    }
    o.push(rate);
    o
}

#[pymethods]
impl Stepper {
    /// A flight of `mission` set up by `options` (JSON `coreg fly` flags, as
    /// for `fly`; the controller flag is ignored). `mode` is `"rate"` (the
    /// action is the next sampling rate) or `"rate_ref"` (the action is
    /// co-regulation's rate reference). Starts at the rate reference of the
    /// params' `[cyber]` section (or `rate_ref` in `options`).
    #[new]
    #[pyo3(signature = (params, mission, options, mode))]
    fn new(
        params: &Bound<'_, Params>,
        mission: &Bound<'_, Mission>,
        options: &str,
        mode: &str,
    ) -> PyResult<Self> {
        let (p, m) = (params.get(), mission.get());
        let mut settings = prepare(p, m, options).map_err(refused)?;
        let cyber = p
            .inner
            .cyber
            .clone()
            .ok_or_else(|| refused(ControlError::MissingCyberParams))?;
        let (rate_ref, gain_source) = match settings.controller {
            ControllerSpec::Coreg { rate_ref_hz, gains } => (rate_ref_hz, gains),
            ControllerSpec::Dlqr { .. } => (cyber.rate_ref, GainSourceKind::Schedule),
        };
        let rate_min = cyber.effective_rate_min().0;
        let rate_max = cyber.rate_max;
        let rate = rate_ref.clamp(rate_min, rate_max);
        let actuated = match mode {
            "rate" => {
                let (a, b) = augmented_model(&p.inner.vehicle);
                let cost = LqrCost::from_weights(&p.inner.lqr);
                let gains = GainSchedule::new(&a, &b, &cost, rate_min, rate_max, SCHEDULE_POINTS)
                    .map_err(refused)?;
                Actuated::Rate(CommandedRate {
                    law: FeedbackLaw::for_vehicle(&p.inner),
                    gains,
                    rate,
                    evaluations: 0,
                })
            }
            "rate_ref" => {
                let c = CoRegulated::new(&p.inner, &cyber, rate, gain_source).map_err(refused)?;
                Actuated::RateRef(c)
            }
            other => {
                return Err(refused(anyhow::anyhow!(
                    "mode {other:?}: expected \"rate\" or \"rate_ref\""
                )))
            }
        };
        let reference = reference_source(&p.inner, &m.inner, &settings).map_err(refused)?;
        let x0 = PhysState::from_column_slice(&settings.initial_state);
        let mut sim = Simulation::new(&p.inner.vehicle, settings.engine_config(), x0, false);
        if let Some(spec) = settings.environment.take() {
            let env = Environment::new(&spec, &p.inner.vehicle, &x0)
                .map_err(|e| refused(anyhow::anyhow!("environment: {e}")))?;
            sim = sim.with_environment(env);
        }
        Ok(Stepper {
            sim,
            actuated,
            reference,
            rate,
            rate_min,
            rate_max,
            t_stop: settings.duration,
            executions: 0,
        })
    }

    /// The observation now: 12 physical error states, then the rate, Hz.
    fn observe(&mut self) -> Vec<f64> {
        let x = *self.sim.state();
        let r = self.reference.at(self.sim.time(), &x);
        observation(&x, &r, self.rate)
    }

    /// Set the action (Hz, clamped to the co-regulation range) and fly one
    /// control instant and its hold. Returns `(observation, period,
    /// squared position error at the end of the hold, done, lost_control)`.
    fn step(&mut self, action: f64) -> PyResult<(Vec<f64>, f64, f64, bool, bool)> {
        if !action.is_finite() {
            return Err(refused(anyhow::anyhow!(
                "action {action}: not a finite rate"
            )));
        }
        let a = action.clamp(self.rate_min, self.rate_max);
        match &mut self.actuated {
            Actuated::Rate(c) => c.rate = a,
            Actuated::RateRef(c) => c.rate_ref = a,
        }
        let report = self.sim.step(
            self.actuated.controller(),
            self.reference.as_mut(),
            None,
            None,
        );
        let period = match report {
            Some(rep) => {
                self.executions += 1;
                self.rate = 1.0 / rep.hold.period;
                rep.hold.period
            }
            None => 0.0,
        };
        let x = *self.sim.state();
        let r = self.reference.at(self.sim.time(), &x);
        let err = (x.fixed_rows::<3>(0) - r.position).norm_squared();
        let lost = matches!(self.sim.outcome(), Some(o) if !o.completed());
        let done = self.sim.outcome().is_some() || self.sim.time() >= self.t_stop;
        Ok((observation(&x, &r, self.rate), period, err, done, lost))
    }

    /// Simulation time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Stop time of the flight, s.
    #[getter]
    fn t_stop(&self) -> f64 {
        self.t_stop
    }

    /// The action range, Hz: co-regulation's effective `[rate_min, rate_max]`.
    #[getter]
    fn rate_range(&self) -> (f64, f64) {
        (self.rate_min, self.rate_max)
    }

    /// Control-task executions so far.
    #[getter]
    fn executions(&self) -> u64 {
        self.executions
    }
}
