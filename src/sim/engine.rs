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
//!     t  += T_d[k]
//! ```
//! Deterministic: no clocks, no randomness, no hashing; the same inputs give
//! bit-identical records. Execution time is measured only if the shell passes
//! a [`Stopwatch`].

use super::ode::{Dopri5, OdeError, Tolerances};
use super::record::{FlightRecord, Hold, Outcome, Sample};
use super::Controller;
use crate::guidance::ReferenceSource;
use crate::model::dynamics::derivative;
use crate::model::rotors::{Actuation, Actuators, SaturationMode};
use crate::model::{tilt, PhysState, VehicleParams};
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
}

impl<'a> Engine<'a> {
    pub fn new(vehicle: &VehicleParams, config: EngineConfig) -> Self {
        Engine {
            vehicle: vehicle.clone(),
            config,
            stopwatch: None,
            observer: None,
        }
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
        let cfg = self.config.clone();
        let p = self.vehicle.clone();
        let actuators = Actuators::new(&p, cfg.saturation);
        let dt = cfg.sample_dt;
        let n_samples_total = (cfg.t_stop / dt).floor() as usize + 1;
        let mut samples = Vec::with_capacity(n_samples_total);
        let mut holds = Vec::new();
        let mut ode = Dopri5::new(cfg.tolerances);
        let mut x = x0;
        let mut t = 0.0_f64;
        let mut next_sample = 0_usize;
        let mut outcome = Outcome::Completed;

        if let Some(reason) = lost_control(&p, &x) {
            return FlightRecord {
                dt,
                samples,
                holds,
                outcome: Outcome::LostControl { time: 0.0, reason },
                final_state: x,
                t_end: 0.0,
                counters: controller.counters(),
                ode: ode.stats,
            };
        }

        while t < cfg.t_stop {
            let r = reference.at(t, &x);
            if let Some(sw) = self.stopwatch.as_deref_mut() {
                sw.start();
            }
            let cmd = controller.command(t, &x, &r);
            let act: Actuation = actuators.actuate(&cmd.input);
            controller.applied(&act, &x, &r, cmd.period);
            let exec_time = match self.stopwatch.as_deref_mut() {
                Some(sw) => sw.stop(),
                None => 0.0,
            };
            if !(cmd.period.is_finite() && cmd.period > 0.0) {
                outcome = Outcome::LostControl {
                    time: t,
                    reason: format!("controller chose an invalid period {}", cmd.period),
                };
                break;
            }
            if !cmd.input.iter().all(|v| v.is_finite())
                || !act.applied.iter().all(|v| v.is_finite())
            {
                outcome = Outcome::LostControl {
                    time: t,
                    reason: "non-finite control input".into(),
                };
                break;
            }
            // Snap to the stop time when a hold would end within rounding of
            // it, so that no sliver interval of a few ulps is left over.
            let mut t_end = (t + cmd.period).min(cfg.t_stop);
            if cfg.t_stop - t_end <= 1e-9 * cfg.t_stop.max(1.0) {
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
            if let Some(obs) = self.observer.as_deref_mut() {
                obs.on_hold(&hold);
            }
            holds.push(hold);
            let observer = &mut self.observer;

            let u = act.applied;
            let f = |y: &PhysState| derivative(&p, y, &u);
            let is_last_hold = t_end >= cfg.t_stop;
            let mut lost: Option<(f64, String)> = None;
            let result = ode.integrate(f, t, t_end, x, |step| {
                let step_end = step.t + step.h;
                loop {
                    if lost.is_some() || next_sample >= n_samples_total {
                        break;
                    }
                    let ts = next_sample as f64 * dt;
                    // Samples in [t, t_end) belong to this hold; the final
                    // sample at t_stop is taken by the last hold.
                    let in_hold = ts < t_end || (is_last_hold && ts <= t_end);
                    if !in_hold || ts > step_end {
                        break;
                    }
                    let xs = step.eval(ts);
                    if let Some(reason) = lost_control(&p, &xs) {
                        lost = Some((ts, reason));
                        break;
                    }
                    let rs = reference.at(ts, &xs);
                    let sample = Sample {
                        t: ts,
                        state: xs,
                        reference: rs,
                        input: act.applied,
                        thrusts: act.thrusts,
                        rate_hz,
                    };
                    if let Some(obs) = observer.as_deref_mut() {
                        obs.on_sample(&sample);
                    }
                    samples.push(sample);
                    next_sample += 1;
                }
            });
            if let Some((time, reason)) = lost {
                outcome = Outcome::LostControl { time, reason };
                break;
            }
            match result {
                Ok(x_new) => x = x_new,
                Err(e) => {
                    let time = match e {
                        OdeError::StepUnderflow { t, .. } | OdeError::NonFinite { t } => t,
                    };
                    outcome = Outcome::LostControl {
                        time,
                        reason: format!("integration failed: {e}"),
                    };
                    break;
                }
            }
            if let Ground::Plane { z, crash_speed } = cfg.ground {
                if x[2] < z {
                    if -x[8] > crash_speed {
                        outcome = Outcome::LostControl {
                            time: t_end,
                            reason: format!("ground impact at {:.2} m/s", -x[8]),
                        };
                        t = t_end;
                        break;
                    }
                    rest_on_ground(&mut x, z);
                }
            }
            if let Some(reason) = lost_control(&p, &x) {
                outcome = Outcome::LostControl {
                    time: t_end,
                    reason,
                };
                t = t_end;
                break;
            }
            t = t_end;
        }
        let t_end = match &outcome {
            Outcome::Completed => cfg.t_stop,
            Outcome::LostControl { time, .. } => *time,
        };
        let _ = t;
        FlightRecord {
            dt,
            samples,
            holds,
            outcome,
            final_state: x,
            t_end,
            counters: controller.counters(),
            ode: ode.stats,
        }
    }
}

/// Why a state is outside the controllable envelope, if it is.
fn lost_control(p: &VehicleParams, x: &PhysState) -> Option<String> {
    if !x.iter().all(|v| v.is_finite()) {
        return Some("non-finite state".into());
    }
    let tilt = tilt(x);
    if tilt > p.max_tilt {
        return Some(format!(
            "tilt {:.1} deg beyond the {:.1} deg limit",
            tilt.to_degrees(),
            p.max_tilt.to_degrees()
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
