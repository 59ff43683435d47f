//! The zero-order-hold simulation loop of thesis Algorithms 1 and 2.
//!
//! ```text
//! t = 0, x = x0
//! while t < t_stop:
//!     r   = reference(t, x)
//!     cmd = controller.command(t, x, r)        // u[k] and T_d[k]
//!     act = actuators.actuate(cmd.input)       // mixer + saturation
//!     x   = integrate f(x, act.applied) over [t, t + T_d[k]]   (DP5(4))
//!     sample the dense output on the uniform grid inside the hold
//!     t  += T_d[k]                             // exact: ControlClock
//! ```
//! Deterministic: no clocks, no hashing, randomness only from the seeded
//! streams of an [`Environment`]; the same inputs give bit-identical records.
//! Execution time is measured only if the shell passes a [`Stopwatch`].
//!
//! With an active [`Environment`] (wind, kicks, sensors) the hold is
//! integrated piecewise, stopping at every environment tick and kick
//! boundary inside it (the load is held between them), and the controller
//! reads the environment's estimate. Without one, the hold is one
//! integration in still air, as in the thesis.

use super::clock::ControlClock;
use super::environment::{Environment, EstimationReport};
use super::ode::{DenseStep, Dopri5, OdeError, Tolerances};
use super::record::{FlightRecord, Hold, Outcome, Sample};
use super::Controller;
use crate::guidance::ReferenceSource;
use crate::model::dynamics::HeldPlant;
use crate::model::rotors::{Actuation, Actuators, RotorThrusts, SaturationMode};
use crate::model::{tilt, Input, PhysState, VehicleParams};
use serde::{Deserialize, Serialize};

/// A ground plane, or none (the thesis experiments fly without ground).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Ground {
    /// Free flight.
    None,
    /// A plane at height `z` (m, ENU). The vehicle rests on it: below the
    /// plane, position is clamped and the velocity and attitude rates zeroed;
    /// an impact faster than `crash_speed` (m/s) is lost control.
    Plane { z: f64, crash_speed: f64 },
}

/// Settings of one simulated flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineConfig {
    /// Stop time, s.
    pub t_stop: f64,
    /// Spacing of the uniform metric grid, s (1 ms by default).
    pub sample_dt: f64,
    pub tolerances: Tolerances,
    pub saturation: SaturationMode,
    pub ground: Ground,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            t_stop: 10.0,
            sample_dt: 1e-3,
            tolerances: Tolerances::default(),
            saturation: SaturationMode::Rotor,
            ground: Ground::None,
        }
    }
}

/// Measures the execution time of one control step; supplied by the shell
/// (the core never reads a clock).
pub trait Stopwatch {
    fn start(&mut self);
    /// Seconds since `start`.
    fn stop(&mut self) -> f64;
}

/// Sees the flight as it happens (e.g. a telemetry logger in the shell).
/// Called on the simulation thread: implementations must not block.
pub trait Observer {
    /// A control instant and the hold it starts.
    fn on_hold(&mut self, hold: &Hold);
    /// A sample on the uniform grid.
    fn on_sample(&mut self, sample: &Sample);
}

/// The simulation engine: one vehicle, one controller, one reference source.
pub struct Engine<'a> {
    pub vehicle: VehicleParams,
    pub config: EngineConfig,
    pub stopwatch: Option<&'a mut dyn Stopwatch>,
    pub observer: Option<&'a mut dyn Observer>,
    /// Disturbances and sensors of the next [`Engine::run`] (consumed by it).
    pub environment: Option<Environment>,
    /// The estimator's report of the last run with sensors.
    pub estimation: Option<EstimationReport>,
}

impl<'a> Engine<'a> {
    pub fn new(vehicle: &VehicleParams, config: EngineConfig) -> Self {
        Engine {
            vehicle: vehicle.clone(),
            config,
            stopwatch: None,
            observer: None,
            environment: None,
            estimation: None,
        }
    }

    /// Fly the next run in `env` (wind, kicks, sensors).
    pub fn with_environment(mut self, env: Environment) -> Self {
        self.environment = Some(env);
        self
    }

    /// Report every hold and sample to `obs` while flying.
    pub fn with_observer(mut self, obs: &'a mut dyn Observer) -> Self {
        self.observer = Some(obs);
        self
    }

    /// Measure each control step with `sw`.
    pub fn with_stopwatch(mut self, sw: &'a mut dyn Stopwatch) -> Self {
        self.stopwatch = Some(sw);
        self
    }

    /// Fly from `x0` until the stop time or loss of control.
    pub fn run(
        &mut self,
        controller: &mut dyn Controller,
        reference: &mut dyn ReferenceSource,
        x0: PhysState,
    ) -> FlightRecord {
        let mut sim = Simulation::new(&self.vehicle, self.config.clone(), x0, true);
        if let Some(env) = self.environment.take() {
            sim = sim.with_environment(env);
        }
        while sim.outcome().is_none() {
            sim.step(
                controller,
                reference,
                self.stopwatch.as_deref_mut(),
                self.observer.as_deref_mut(),
            );
        }
        self.estimation = sim.environment().and_then(|e| e.report());
        sim.into_record(controller)
    }
}

/// The engine one hold at a time: what the daemon's flight thread drives.
/// `Engine::run` is this in a loop.
pub struct Simulation {
    vehicle: VehicleParams,
    config: EngineConfig,
    actuators: Actuators,
    envelope: Envelope,
    ode: Dopri5,
    x: PhysState,
    t: f64,
    /// The control instants, exact (`t` is its value, or the stop time).
    clock: ControlClock,
    next_sample: u64,
    keep: bool,
    samples: Vec<Sample>,
    holds: Vec<Hold>,
    outcome: Option<Outcome>,
    env: Option<Environment>,
}

/// What one [`Simulation::step`] did.
#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    /// The hold that was flown.
    pub hold: Hold,
    /// State at the end of the hold.
    pub state: PhysState,
    /// Time at the end of the hold, s.
    pub t: f64,
}

impl Simulation {
    /// Start at `x0`, time 0. With `keep_record`, every hold and grid sample
    /// is kept for [`Simulation::into_record`]; without it (the daemon, which
    /// may fly for hours) they only go to the observer. `config.t_stop` may
    /// be infinite.
    pub fn new(
        vehicle: &VehicleParams,
        config: EngineConfig,
        x0: PhysState,
        keep_record: bool,
    ) -> Self {
        let cap = if keep_record && config.t_stop.is_finite() {
            ((config.t_stop / config.sample_dt).floor() as usize)
                .saturating_add(1)
                .min(1 << 24)
        } else {
            0
        };
        let outcome = Envelope::of(vehicle)
            .check(&x0)
            .map(|reason| Outcome::LostControl { time: 0.0, reason });
        Simulation {
            actuators: Actuators::new(vehicle, config.saturation),
            envelope: Envelope::of(vehicle),
            ode: Dopri5::new(config.tolerances),
            vehicle: vehicle.clone(),
            config,
            x: x0,
            t: 0.0,
            clock: ControlClock::new(),
            next_sample: 0,
            keep: keep_record,
            samples: Vec::with_capacity(cap),
            holds: Vec::new(),
            outcome,
            env: None,
        }
    }

    /// Fly in `env`: wind and kicks on the plant, and, with sensors, the
    /// controller reading the estimate. An inactive environment
    /// ([`super::environment::EnvironmentSpec::is_active`]) is dropped, so
    /// that the flight takes the undisturbed path bit for bit.
    pub fn with_environment(mut self, env: Environment) -> Self {
        self.env = env.spec().is_active().then_some(env);
        self
    }

    /// Replace the environment mid-flight (the daemon's live wind); an
    /// inactive one, or `None`, returns the plant to still air. Make it
    /// with [`Environment::starting_at`] the current time, so that its tick
    /// grid starts now rather than replaying every tick from 0 at the next
    /// step.
    pub fn set_environment(&mut self, env: Option<Environment>) {
        self.env = env.filter(|e| e.spec().is_active());
    }

    /// The environment flown in, if any.
    pub fn environment(&self) -> Option<&Environment> {
        self.env.as_ref()
    }

    /// The environment flown in, to change in flight (a gust set live).
    pub fn environment_mut(&mut self) -> Option<&mut Environment> {
        self.env.as_mut()
    }

    /// Current state.
    pub fn state(&self) -> &PhysState {
        &self.x
    }

    /// Current simulation time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// `Some` once the flight has ended (stop time or lost control).
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Replace the state (the daemon uses it for a reset); clears the outcome.
    pub fn set_state(&mut self, x: PhysState) {
        self.x = x;
        self.outcome = self.envelope.check(&x).map(|reason| Outcome::LostControl {
            time: self.t,
            reason,
        });
    }

    /// Integrator counters.
    pub fn ode_stats(&self) -> super::ode::OdeStats {
        self.ode.stats
    }

    /// One control instant and the hold that follows it. Does nothing once
    /// the flight has ended.
    pub fn step<'s, 'o>(
        &mut self,
        controller: &mut dyn Controller,
        reference: &mut dyn ReferenceSource,
        stopwatch: Option<&'s mut (dyn Stopwatch + 'o)>,
        mut observer: Option<&'s mut (dyn Observer + 'o)>,
    ) -> Option<StepReport> {
        if self.outcome.is_some() {
            return None;
        }
        let cfg = &self.config;
        let t = self.t;
        if t >= cfg.t_stop {
            self.outcome = Some(Outcome::Completed);
            return None;
        }
        // What the controller knows: the true state, or with sensors the
        // estimate at this instant.
        let observed = match self.env.as_mut() {
            None => self.x,
            Some(env) => {
                env.catch_up(t, &self.x);
                env.observe(t, &self.x)
            }
        };
        let r = reference.at(t, &observed);
        let mut stopwatch = stopwatch;
        if let Some(sw) = stopwatch.as_mut() {
            sw.start();
        }
        let cmd = controller.command(t, &observed, &r);
        let act: Actuation = self.actuators.actuate(&cmd.input);
        controller.applied(&act, &observed, &r, cmd.period);
        if let Some(env) = self.env.as_mut() {
            env.set_input(act.applied);
        }
        let exec_time = match stopwatch {
            Some(sw) => sw.stop(),
            None => 0.0,
        };
        if !(cmd.period.is_finite() && cmd.period > 0.0) {
            self.outcome = Some(Outcome::LostControl {
                time: t,
                reason: format!("controller chose an invalid period {}", cmd.period),
            });
            return None;
        }
        if !cmd.input.iter().all(|v| v.is_finite()) || !act.applied.iter().all(|v| v.is_finite()) {
            self.outcome = Some(Outcome::LostControl {
                time: t,
                reason: "non-finite control input".into(),
            });
            return None;
        }
        // Snap to the stop time when a hold would end within rounding of
        // it, so that no sliver interval of a few ulps is left over.
        let mut t_end = self.clock.after(cmd.period).min(cfg.t_stop);
        if cfg.t_stop.is_finite() && cfg.t_stop - t_end <= 1e-9 * cfg.t_stop.max(1.0) {
            t_end = cfg.t_stop;
        }
        let rate_hz = 1.0 / cmd.period;
        let hold = Hold {
            t,
            period: cmd.period,
            commanded: cmd.input,
            applied: act.applied,
            thrusts: act.thrusts,
            saturated: act.saturated,
            rate_input: cmd.rate_input,
            rate_ref: cmd.rate_ref,
            exec_time,
        };
        if let Some(obs) = observer.as_deref_mut() {
            obs.on_hold(&hold);
        }
        if self.keep {
            self.holds.push(hold);
        }

        let p = &self.vehicle;
        let u = act.applied;
        let mut sampler = GridSampler {
            envelope: &self.envelope,
            dt: cfg.sample_dt,
            t_end,
            is_last_hold: t_end >= cfg.t_stop,
            next_sample: &mut self.next_sample,
            samples: &mut self.samples,
            keep: self.keep,
            lost: None,
            reference,
            observer,
            input: act.applied,
            thrusts: act.thrusts,
            rate_hz,
        };
        let result = match self.env.as_mut() {
            None => {
                let plant = HeldPlant::new(p, &u);
                let f = |y: &PhysState| plant.derivative(y);
                self.ode
                    .integrate(f, t, t_end, self.x, |step| sampler.on_step(step))
            }
            Some(env) => {
                // Piecewise: the load is held between the environment's
                // ticks and kick boundaries, which are processed as the
                // integration reaches them.
                let mut x = self.x;
                let mut a = t;
                let mut bounds = env.breakpoints(t, t_end);
                bounds.push(t_end);
                let mut result = Ok(x);
                for b in bounds {
                    let ext = env.external(0.5 * (a + b));
                    let plant = HeldPlant::with(p, &u, &ext);
                    let f = |y: &PhysState| plant.derivative(y);
                    match self.ode.integrate(f, a, b, x, |step| sampler.on_step(step)) {
                        Ok(xb) => x = xb,
                        Err(e) => {
                            result = Err(e);
                            break;
                        }
                    }
                    if sampler.lost.is_some() {
                        break;
                    }
                    if b < t_end {
                        env.catch_up(b, &x);
                    }
                    a = b;
                }
                result.map(|_| x)
            }
        };
        let lost = sampler.lost;
        if let Some((time, reason)) = lost {
            self.outcome = Some(Outcome::LostControl { time, reason });
            return None;
        }
        match result {
            Ok(x_new) => self.x = x_new,
            Err(e) => {
                let time = match e {
                    OdeError::StepUnderflow { t, .. } | OdeError::NonFinite { t } => t,
                };
                self.outcome = Some(Outcome::LostControl {
                    time,
                    reason: format!("integration failed: {e}"),
                });
                return None;
            }
        }
        let cfg = &self.config;
        if let Ground::Plane { z, crash_speed } = cfg.ground {
            if self.x[2] < z {
                if -self.x[8] > crash_speed {
                    self.outcome = Some(Outcome::LostControl {
                        time: t_end,
                        reason: format!("ground impact at {:.2} m/s", -self.x[8]),
                    });
                    self.t = t_end;
                    return None;
                }
                rest_on_ground(&mut self.x, z);
            }
        }
        self.t = t_end;
        self.clock.advance(cmd.period);
        if let Some(reason) = self.envelope.check(&self.x) {
            self.outcome = Some(Outcome::LostControl {
                time: t_end,
                reason,
            });
            return None;
        }
        if self.t >= cfg.t_stop {
            self.outcome = Some(Outcome::Completed);
        }
        Some(StepReport {
            hold,
            state: self.x,
            t: self.t,
        })
    }

    /// The record of a flight kept with `keep_record`.
    pub fn into_record(self, controller: &dyn Controller) -> FlightRecord {
        let outcome = self.outcome.unwrap_or(Outcome::Completed);
        let t_end = match &outcome {
            Outcome::Completed => self.t,
            Outcome::LostControl { time, .. } => *time,
        };
        FlightRecord {
            dt: self.config.sample_dt,
            samples: self.samples,
            holds: self.holds,
            outcome,
            final_state: self.x,
            t_end,
            counters: controller.counters(),
            ode: self.ode.stats,
        }
    }
}

/// Takes the uniform-grid samples inside one hold from the integrator's
/// dense output (the samples in `[t, t_end)`, and the final one at `t_stop`
/// in the last hold).
struct GridSampler<'a, 'o> {
    envelope: &'a Envelope,
    dt: f64,
    t_end: f64,
    is_last_hold: bool,
    next_sample: &'a mut u64,
    samples: &'a mut Vec<Sample>,
    keep: bool,
    lost: Option<(f64, String)>,
    reference: &'a mut dyn ReferenceSource,
    observer: Option<&'a mut (dyn Observer + 'o)>,
    input: Input,
    thrusts: RotorThrusts,
    rate_hz: f64,
}

impl GridSampler<'_, '_> {
    fn on_step(&mut self, step: &DenseStep<12>) {
        let step_end = step.t + step.h;
        while self.lost.is_none() {
            let ts = *self.next_sample as f64 * self.dt;
            let in_hold = ts < self.t_end || (self.is_last_hold && ts <= self.t_end);
            if !in_hold || ts > step_end {
                break;
            }
            let xs = step.eval(ts);
            if let Some(reason) = self.envelope.check(&xs) {
                self.lost = Some((ts, reason));
                break;
            }
            let sample = Sample {
                t: ts,
                state: xs,
                reference: self.reference.at(ts, &xs),
                input: self.input,
                thrusts: self.thrusts,
                rate_hz: self.rate_hz,
            };
            if let Some(obs) = self.observer.as_deref_mut() {
                obs.on_sample(&sample);
            }
            if self.keep {
                self.samples.push(sample);
            }
            *self.next_sample += 1;
        }
    }
}

/// The controllable envelope: finite states tilted at most `max_tilt`.
#[derive(Debug, Clone, Copy)]
struct Envelope {
    max_tilt: f64,
    /// `cos(max_tilt)` plus a margin far above the rounding of `acos`:
    /// `cos(phi) cos(theta)` above it is inside the envelope without
    /// evaluating `acos` (checked at every grid sample, so it counts).
    /// Infinite (always the full check) for limits near 0 or pi.
    cos_inside: f64,
    /// `phi^2 + theta^2` below this is inside without any cosine: for
    /// `phi^2, theta^2 <= 2`, `cos(phi) cos(theta) >= (1 - phi^2 / 2)
    /// (1 - theta^2 / 2) >= 1 - (phi^2 + theta^2) / 2`, so a sum below
    /// `2 (1 - cos_inside)` (less a margin far above the rounding of the
    /// sum and of the cosines) already clears `cos_inside`. At most 2;
    /// negative (never taken) when `cos_inside` is infinite. The decision
    /// is the full check's, bit for bit, at a fraction of its cost.
    sq_inside: f64,
}

impl Envelope {
    fn of(p: &VehicleParams) -> Self {
        let m = p.max_tilt;
        let cos_inside = if m > 1e-3 && m < std::f64::consts::PI - 1e-3 {
            m.cos() + 1e-9
        } else {
            f64::INFINITY
        };
        let sq_inside = (2.0 * (1.0 - cos_inside - 1e-12) * (1.0 - 1e-12)).min(2.0);
        Envelope {
            max_tilt: m,
            cos_inside,
            sq_inside,
        }
    }

    /// Why `x` is outside the envelope, if it is.
    #[inline]
    fn check(&self, x: &PhysState) -> Option<String> {
        let all_finite = x.as_slice().iter().all(|v| v.is_finite());
        if all_finite && x[3] * x[3] + x[4] * x[4] < self.sq_inside {
            return None;
        }
        self.check_full(all_finite, x)
    }

    /// [`Envelope::check`] past the cheap test.
    #[cold]
    fn check_full(&self, all_finite: bool, x: &PhysState) -> Option<String> {
        if !all_finite {
            return Some("non-finite state".into());
        }
        // tilt = acos(cos(phi) cos(theta)) (model::tilt), decreasing in it.
        if x[3].cos() * x[4].cos() > self.cos_inside {
            return None;
        }
        lost_control(self.max_tilt, x)
    }
}

/// Why a finite state is tilted beyond `max_tilt`, if it is.
fn lost_control(max_tilt: f64, x: &PhysState) -> Option<String> {
    let tilt = tilt(x);
    if tilt > max_tilt {
        return Some(format!(
            "tilt {:.1} deg beyond the {:.1} deg limit",
            tilt.to_degrees(),
            max_tilt.to_degrees()
        ));
    }
    None
}

/// The vehicle sits on the ground plane: no penetration, no sliding, level.
fn rest_on_ground(x: &mut PhysState, z: f64) {
    x[2] = z;
    for i in [3, 4, 6, 7, 8, 9, 10, 11] {
        x[i] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn cheap_envelope_test_decides_as_the_full_check() {
        // Over limits from tiny to past pi and tilts around each limit and
        // around the cheap test's own bound, `check` says what the cosine
        // check alone says.
        let mut v = Params::hummingbird().vehicle;
        let mut x = PhysState::zeros();
        let mut taken = 0;
        for max_tilt in [
            1e-4,
            0.1,
            0.5,
            0.8,
            1.0,
            1.2,
            1.4,
            std::f64::consts::FRAC_PI_2,
            2.0,
            3.1,
            3.2,
        ] {
            v.max_tilt = max_tilt;
            let env = Envelope::of(&v);
            let bound = env.sq_inside.max(0.0).sqrt();
            for centre in [max_tilt, bound] {
                for i in 0..=400 {
                    let r = centre * (0.9 + 0.2 * i as f64 / 400.0);
                    for k in 0..16 {
                        let a = k as f64 * std::f64::consts::PI / 8.0;
                        (x[3], x[4]) = (r * a.cos(), r * a.sin());
                        let full = env.check_full(true, &x);
                        assert_eq!(env.check(&x), full, "limit {max_tilt} at {x}");
                        if x[3] * x[3] + x[4] * x[4] < env.sq_inside {
                            assert!(full.is_none());
                            taken += 1;
                        }
                    }
                }
            }
        }
        assert!(taken > 1000, "{taken}");
        x[7] = f64::NAN;
        assert_eq!(
            Envelope::of(&v).check(&x).as_deref(),
            Some("non-finite state")
        );
    }
}
