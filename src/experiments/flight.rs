//! One headless flight from settings: build the controller and reference,
//! run the engine, compute the metrics. Used by `coreg fly` and every
//! experiment.

use crate::control::coregulated::CoRegulated;
use crate::control::gains::GainSourceKind;
use crate::control::physical::FixedRateDlqr;
use crate::control::ControlError;
use crate::guidance::mission::Mission;
use crate::guidance::rate_plan::{RatePlan, RatePlanConfig};
use crate::guidance::timed::TimedWaypoints;
use crate::guidance::trajectory::{TrajectoryError, TrajectoryReference, TrajectoryTiming};
use crate::guidance::ReferenceSource;
use crate::metrics::{self, MetricConfig, Metrics};
use crate::model::rotors::SaturationMode;
use crate::model::{Params, PhysState, Vec3};
use crate::sim::engine::Stopwatch;
use crate::sim::environment::{Environment, EnvironmentSpec, EstimationReport};
use crate::sim::ode::Tolerances;
use crate::sim::{Controller, Engine, EngineConfig, FlightRecord, Ground, Observer};
use serde::Serialize;
use std::time::Instant;

/// Which controller flies.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerSpec {
    /// Fixed-rate DLQR at `rate_hz`.
    Dlqr { rate_hz: f64 },
    /// Co-regulation with a rate reference and a gain source.
    Coreg {
        rate_ref_hz: f64,
        gains: GainSourceKind,
    },
}

impl ControllerSpec {
    /// Build the controller for a vehicle.
    pub fn build(&self, params: &Params) -> Result<Box<dyn Controller>, ControlError> {
        match self {
            ControllerSpec::Dlqr { rate_hz } => {
                Ok(Box::new(FixedRateDlqr::design(params, 1.0 / rate_hz)?))
            }
            ControllerSpec::Coreg { rate_ref_hz, gains } => {
                let cyber = params
                    .cyber
                    .as_ref()
                    .ok_or(ControlError::MissingCyberParams)?;
                Ok(Box::new(CoRegulated::new(
                    params,
                    cyber,
                    *rate_ref_hz,
                    *gains,
                )?))
            }
        }
    }

    pub fn label(&self) -> String {
        match self {
            ControllerSpec::Dlqr { rate_hz } => {
                format!("DLQR @ {} Hz", crate::control::physical::fmt_rate(*rate_hz))
            }
            ControllerSpec::Coreg { rate_ref_hz, gains } => format!(
                "Co-Reg @ {} Hz ({})",
                crate::control::physical::fmt_rate(*rate_ref_hz),
                serde_json::to_value(gains)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            ),
        }
    }
}

/// How the mission becomes a reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceMode {
    /// Next waypoint at fixed times (thesis Chapters 3-4).
    Timed,
    /// The Chapter 5 LSPB trajectory through the mission's start and
    /// waypoints, tracked with acceleration feed-forward
    /// ([`crate::guidance::trajectory`]).
    Trajectory {
        timing: TrajectoryTiming,
        /// Pass through the waypoints (pseudo waypoints, Algorithm 3).
        pseudo: bool,
    },
}

/// Everything that defines one flight.
#[derive(Debug, Clone, Serialize)]
pub struct FlightSettings {
    pub mission: String,
    pub controller: ControllerSpec,
    pub reference: ReferenceMode,
    /// Replaces every leg time of the mission, s.
    pub leg_time: Option<f64>,
    /// Trajectory mode only: plan the control-rate reference with this
    /// time-average budget, Hz ([`crate::guidance::rate_plan`]).
    pub rate_plan: Option<f64>,
    /// Stop time, s (default: the mission's duration).
    pub duration: f64,
    pub saturation: SaturationMode,
    pub tolerances: Tolerances,
    pub sample_dt: f64,
    pub ground: Ground,
    /// Initial physical state (thesis order).
    pub initial_state: Vec<f64>,
    /// Seed, disturbances and sensors; `None` is still air and ideal
    /// full-state feedback (thesis 3.2), and is left out of the JSON so that
    /// such flights read as they always have.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment: Option<EnvironmentSpec>,
}

impl FlightSettings {
    /// Defaults for a mission: DLQR at 1 kHz, timed, rotor saturation, free flight.
    pub fn for_mission(mission: &Mission, controller: ControllerSpec) -> Self {
        let mut x0 = vec![0.0; 12];
        x0[..3].copy_from_slice(mission.start.as_slice());
        FlightSettings {
            mission: mission.name.clone(),
            controller,
            reference: ReferenceMode::Timed,
            leg_time: None,
            rate_plan: None,
            duration: mission.duration(),
            saturation: SaturationMode::Rotor,
            tolerances: Tolerances::default(),
            sample_dt: 1e-3,
            ground: Ground::None,
            initial_state: x0,
            environment: None,
        }
    }
}

impl FlightSettings {
    /// What the engine needs of these settings.
    pub fn engine_config(&self) -> EngineConfig {
        EngineConfig {
            t_stop: self.duration,
            sample_dt: self.sample_dt,
            tolerances: self.tolerances,
            saturation: self.saturation,
            ground: self.ground,
        }
    }
}

/// Build the trajectory reference of a flight: the vehicle must start at the
/// mission's start, and a rate budget plans the rate reference over the
/// flight's duration with the params' co-regulation limits.
pub fn trajectory_reference(
    params: &Params,
    mission: &Mission,
    settings: &FlightSettings,
    timing: TrajectoryTiming,
    pseudo: bool,
) -> Result<TrajectoryReference, ControlError> {
    let err = |e: &dyn std::fmt::Display| ControlError::Reference(e.to_string());
    let x0 = &settings.initial_state;
    let initial = Vec3::new(
        x0.first().copied().unwrap_or(f64::NAN),
        x0.get(1).copied().unwrap_or(f64::NAN),
        x0.get(2).copied().unwrap_or(f64::NAN),
    );
    let offset = (initial - mission.start).norm();
    if offset.is_nan() || offset > 1e-6 {
        return Err(err(&TrajectoryError::StartMismatch {
            mission: mission.name.clone(),
            start: mission.start.into(),
            initial: initial.into(),
        }));
    }
    let r =
        TrajectoryReference::new(mission, &params.vehicle, timing, pseudo).map_err(|e| err(&e))?;
    match settings.rate_plan {
        None => Ok(r),
        Some(budget) => {
            let cyber = params
                .cyber
                .as_ref()
                .ok_or(ControlError::MissingCyberParams)?;
            let cfg = RatePlanConfig::new(budget, cyber.rate_min, cyber.rate_max, cyber.k_c);
            let plan =
                RatePlan::plan(r.trajectory(), settings.duration, &cfg).map_err(|e| err(&e))?;
            Ok(r.with_rate_plan(plan))
        }
    }
}

/// The reference a flight follows: timed waypoints or the trajectory.
pub fn reference_source(
    params: &Params,
    mission: &Mission,
    settings: &FlightSettings,
) -> Result<Box<dyn ReferenceSource>, ControlError> {
    Ok(match settings.reference {
        ReferenceMode::Timed => Box::new(TimedWaypoints::new(mission, settings.leg_time)),
        ReferenceMode::Trajectory { timing, pseudo } => Box::new(trajectory_reference(
            params, mission, settings, timing, pseudo,
        )?),
    })
}

/// The result of one flight.
pub struct Flight {
    pub settings: FlightSettings,
    pub record: FlightRecord,
    pub metrics: Metrics,
    pub label: String,
    /// How well the estimator did (flights with sensors only).
    pub estimation: Option<EstimationReport>,
}

/// A [`Stopwatch`] on the monotonic clock.
#[derive(Default)]
pub struct MonotonicStopwatch {
    started: Option<Instant>,
}

impl Stopwatch for MonotonicStopwatch {
    fn start(&mut self) {
        self.started = Some(Instant::now());
    }
    fn stop(&mut self) -> f64 {
        self.started
            .map(|s| s.elapsed().as_secs_f64())
            .unwrap_or(0.0)
    }
}

/// Fly one mission. `measure` times every control step on the monotonic clock.
pub fn fly(
    params: &Params,
    mission: &Mission,
    settings: &FlightSettings,
    measure: bool,
) -> Result<Flight, ControlError> {
    fly_observed(params, mission, settings, measure, None)
}

/// [`fly`], reporting every hold and sample to `observer` as it flies
/// (e.g. the Rerun logger).
pub fn fly_observed(
    params: &Params,
    mission: &Mission,
    settings: &FlightSettings,
    measure: bool,
    observer: Option<&mut dyn Observer>,
) -> Result<Flight, ControlError> {
    let mut controller = settings.controller.build(params)?;
    let mut reference = reference_source(params, mission, settings)?;
    let config = settings.engine_config();
    let x0 = PhysState::from_column_slice(&settings.initial_state);
    let mut sw = MonotonicStopwatch::default();
    let mut engine = Engine::new(&params.vehicle, config);
    if measure {
        engine = engine.with_stopwatch(&mut sw);
    }
    if let Some(obs) = observer {
        engine = engine.with_observer(obs);
    }
    if let Some(spec) = &settings.environment {
        let env = Environment::new(spec, &params.vehicle, &x0)
            .map_err(|e| ControlError::Reference(format!("environment: {e}")))?;
        engine = engine.with_environment(env);
    }
    let record = engine.run(controller.as_mut(), reference.as_mut(), x0);
    let estimation = engine.estimation;
    let metric_cfg = MetricConfig {
        rate_max: params.cyber.as_ref().map(|c| c.rate_max).unwrap_or(1000.0),
        ..MetricConfig::default()
    };
    let metrics = metrics::compute(&record, &params.vehicle, &metric_cfg);
    Ok(Flight {
        settings: settings.clone(),
        record,
        metrics,
        label: controller.label(),
        estimation,
    })
}
