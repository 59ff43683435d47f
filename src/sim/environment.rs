//! The world around the plant in one flight: disturbances (wind, kicks) and
//! sensors with their estimator, advanced on one integer tick grid
//! (`k * WIND_DT`, 1 ms) that does not depend on the control instants or on
//! the integrator's steps. At each tick, in this order: the wind field steps,
//! the IMU samples (every tick at 1 kHz) and the estimate is predicted to
//! the tick and fused with the gyro, the motion capture samples (every 5th
//! tick at 200 Hz) and is fused. At a control instant the estimate is
//! predicted to that instant with the input held since the last one, and
//! the controller reads it.
//!
//! One seed per flight: turbulence and each sensor channel draw from their
//! own streams of it ([`crate::stochastic::stream`]).
//!
//! An environment made mid-flight (the daemon's live wind,
//! [`Environment::starting_at`]) starts its grid at the first tick at or
//! after that instant: its turbulence is drawn there from the stationary
//! distribution and nothing before it is replayed, so its first hold costs
//! what any other hold costs.

use crate::estimation::{Kalman, ProcessNoise};
use crate::model::disturbance::{DisturbanceError, DisturbanceSpec};
use crate::model::dynamics::External;
use crate::model::wind::{Gust, WindError, WindField, WIND_DT};
use crate::model::{Input, PhysState, Vec3, VehicleParams};
use crate::sensors::{SensorError, SensorParams, SensorSpec, Sensors};
use serde::{Deserialize, Serialize};

/// An environment that cannot be built; the message names the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvironmentError {
    /// A start time that is negative or not finite, s.
    #[error("environment start time {0} s: must be finite, >= 0")]
    StartTime(f64),
    /// The disturbances (wind, gusts, turbulence, kicks).
    #[error(transparent)]
    Disturbance(#[from] DisturbanceError),
    /// The sensor rates and noise.
    #[error(transparent)]
    Sensors(#[from] SensorError),
}

impl From<WindError> for EnvironmentError {
    fn from(e: WindError) -> Self {
        EnvironmentError::Disturbance(e.into())
    }
}

/// Ticks and kick boundaries within this much (s) of a control instant are
/// taken at the instant: a floating-point sum of periods lands a few ulps off
/// the tick grid, and an interval of a few ulps cannot be integrated.
pub const TICK_TOLERANCE: f64 = 1e-9;

/// Everything random or external about a flight, as data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvironmentSpec {
    /// The one seed every random stream of the flight derives from.
    pub seed: u64,
    pub disturbance: DisturbanceSpec,
    pub sensors: SensorSpec,
}

impl Default for EnvironmentSpec {
    fn default() -> Self {
        EnvironmentSpec {
            seed: 0,
            disturbance: DisturbanceSpec::default(),
            sensors: SensorSpec::Ideal,
        }
    }
}

impl EnvironmentSpec {
    /// Whether the flight differs from the undisturbed, ideally sensed one
    /// (else the engine takes its original path, bit for bit).
    pub fn is_active(&self) -> bool {
        !self.disturbance.is_none() || self.sensors != SensorSpec::Ideal
    }
}

/// How well the estimator did, over the control instants of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EstimationReport {
    /// Control instants counted.
    pub instants: u64,
    /// RMS estimate error of position (m, norm over x y z), attitude (rad,
    /// norm over phi theta psi), velocity (m/s) and Euler-angle rates
    /// (rad/s) at the control instants.
    pub rms_position: f64,
    pub rms_attitude: f64,
    pub rms_velocity: f64,
    pub rms_rates: f64,
    /// RMS error of the raw motion-capture samples, position and attitude.
    pub rms_mocap_position: f64,
    pub rms_mocap_attitude: f64,
}

#[derive(Debug, Clone, Default)]
struct Sums {
    n: u64,
    err: [f64; 4],
    mocap_n: u64,
    mocap: [f64; 2],
}

/// The live environment of one flight.
pub struct Environment {
    spec: EnvironmentSpec,
    vehicle: VehicleParams,
    wind: Option<WindField>,
    sensing: Option<(Sensors, Kalman)>,
    mocap_every: u64,
    imu_every: u64,
    /// The first tick of the grid (0 for a flight's own environment).
    first_tick: u64,
    /// The next tick to process.
    next_tick: u64,
    /// The input applied since the last control instant.
    input: Input,
    sums: Sums,
}

impl Environment {
    /// The environment of `spec` for a flight starting at `x0` at time 0.
    pub fn new(
        spec: &EnvironmentSpec,
        vehicle: &VehicleParams,
        x0: &PhysState,
    ) -> Result<Self, EnvironmentError> {
        Self::starting_at(spec, vehicle, x0, 0.0)
    }

    /// The environment of `spec` from time `t0` (s), the plant being at `x`
    /// then: its tick grid starts at the first tick at or after `t0`
    /// (within [`TICK_TOLERANCE`]), its turbulence drawn there from the
    /// stationary distribution, the estimator starting at `x` at `t0`.
    ///
    /// Same seed, same environment from that instant: the turbulence at
    /// `j` ticks after the first is, bit for bit, that of [`Environment::new`]
    /// with the same spec at tick `j`, and the sensor noise streams restart
    /// likewise; gusts and kicks keep their absolute times, and the sensors
    /// sample on the absolute grid (every `k` divisible by their period).
    pub fn starting_at(
        spec: &EnvironmentSpec,
        vehicle: &VehicleParams,
        x: &PhysState,
        t0: f64,
    ) -> Result<Self, EnvironmentError> {
        if !(t0.is_finite() && t0 >= 0.0) {
            return Err(EnvironmentError::StartTime(t0));
        }
        spec.disturbance.validate()?;
        let first_tick = Self::first_tick_from(t0);
        let wind = if spec.disturbance.wind.is_calm() {
            None
        } else {
            Some(WindField::starting_at(
                &spec.disturbance.wind,
                spec.seed,
                first_tick,
            )?)
        };
        let (mut mocap_every, mut imu_every) = (1, 1);
        let sensing = match spec.sensors {
            SensorSpec::Ideal => None,
            SensorSpec::Mocap { noise, params } => {
                params.validate(WIND_DT)?;
                mocap_every = SensorParams::every(params.mocap_rate, WIND_DT);
                imu_every = SensorParams::every(params.imu_rate, WIND_DT);
                let sensors = Sensors::new(params, noise, spec.seed);
                let kf = Kalman::new(
                    vehicle,
                    *x,
                    imu_every as f64 * WIND_DT,
                    sensors.mocap_sigma(),
                    sensors.gyro_sigma(),
                    ProcessNoise::default(),
                )
                .started_at(t0);
                Some((sensors, kf))
            }
        };
        Ok(Environment {
            spec: spec.clone(),
            vehicle: vehicle.clone(),
            wind,
            sensing,
            mocap_every,
            imu_every,
            first_tick,
            next_tick: first_tick,
            input: Input::zeros(),
            sums: Sums::default(),
        })
    }

    pub fn spec(&self) -> &EnvironmentSpec {
        &self.spec
    }

    /// Take a new gust list (a 1-cosine gust started mid-flight) without
    /// restarting anything else: the turbulence filters, the sensor noise
    /// and the estimator go on from where they stand, so setting a gust
    /// does not redraw the turbulence. Refused, changing nothing, if the
    /// gusts are invalid.
    pub fn set_gusts(&mut self, gusts: Vec<Gust>) -> Result<(), EnvironmentError> {
        let mut spec = self.spec.clone();
        spec.disturbance.wind.gusts = gusts;
        spec.disturbance.validate()?;
        let wind = &spec.disturbance.wind;
        match self.wind.as_mut() {
            Some(field) => field.set_gusts(wind.gusts.clone()),
            // Calm until now: a field without turbulence, on the same grid.
            None if !wind.is_calm() => {
                self.wind = Some(WindField::starting_at(wind, spec.seed, self.next_tick)?);
            }
            None => {}
        }
        self.spec = spec;
        Ok(())
    }

    /// The wind field, if the air moves.
    pub fn wind(&self) -> Option<&WindField> {
        self.wind.as_ref()
    }

    /// Whether the controller reads an estimate instead of the true state.
    pub fn senses(&self) -> bool {
        self.sensing.is_some()
    }

    /// The load on the plant at `t` (the wind of the current tick, the kicks
    /// active at `t`; the engine asks at the middle of each piece it
    /// integrates, so a kick boundary a few ulps off a control instant
    /// counts on the right side).
    pub fn external(&self, t: f64) -> External {
        let mut ext = External {
            wind: self
                .wind
                .as_ref()
                .map_or_else(Vec3::zeros, |w| w.velocity()),
            ..External::default()
        };
        self.spec.disturbance.add_kicks(t, &mut ext);
        ext
    }

    /// Time of tick `k`, s.
    pub fn tick_time(k: u64) -> f64 {
        k as f64 * WIND_DT
    }

    /// The first tick `k` with `tick_time(k) >= t - TICK_TOLERANCE` (the
    /// division's guess corrected on the grid's own times).
    fn first_tick_from(t: f64) -> u64 {
        let from = t - TICK_TOLERANCE;
        let mut k = (from / WIND_DT).ceil().max(0.0) as u64;
        while Self::tick_time(k) < from {
            k += 1;
        }
        while k > 0 && Self::tick_time(k - 1) >= from {
            k -= 1;
        }
        k
    }

    /// The next tick not yet processed.
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }

    /// Where the integration over `(a, b)` must stop: the ticks inside and
    /// the kick boundaries, sorted (those within [`TICK_TOLERANCE`] of `a`
    /// or `b` belong to the control instants).
    pub fn breakpoints(&self, a: f64, b: f64) -> Vec<f64> {
        let (a, b) = (a + TICK_TOLERANCE, b - TICK_TOLERANCE);
        let mut out = Vec::new();
        let mut k = self.next_tick;
        while Self::tick_time(k) < b {
            let s = Self::tick_time(k);
            if s > a {
                out.push(s);
            }
            k += 1;
        }
        self.spec.disturbance.breakpoints(a, b, &mut out);
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }

    /// Process every tick at or before `t` (within [`TICK_TOLERANCE`]), the
    /// plant being at `x` at `t`.
    pub fn catch_up(&mut self, t: f64, x: &PhysState) {
        while Self::tick_time(self.next_tick) <= t + TICK_TOLERANCE {
            let k = self.next_tick;
            self.process_tick(k, x);
            self.next_tick += 1;
        }
    }

    fn process_tick(&mut self, k: u64, x: &PhysState) {
        let tk = Self::tick_time(k);
        if let Some(w) = self.wind.as_mut() {
            w.advance_to(k);
        }
        let ext = self.external(tk);
        let u = self.input;
        if let Some((sensors, kf)) = self.sensing.as_mut() {
            if k % self.imu_every == 0 {
                kf.predict_to(tk, &u);
                if k > self.first_tick {
                    kf.propagate_covariance();
                }
                let imu = sensors.imu(&self.vehicle, x, &u, &ext);
                kf.update_gyro(&imu.gyro);
            }
            if k % self.mocap_every == 0 {
                kf.predict_to(tk, &u);
                let z = sensors.mocap(x);
                let s = &mut self.sums;
                s.mocap_n += 1;
                s.mocap[0] += (0..3).map(|i| (z[i] - x[i]).powi(2)).sum::<f64>();
                s.mocap[1] += (3..6).map(|i| (z[i] - x[i]).powi(2)).sum::<f64>();
                kf.update_mocap(&z);
            }
        }
    }

    /// The state the controller reads at a control instant `t`: the estimate
    /// predicted to `t` (sensors on) or the true state. Counts the error.
    pub fn observe(&mut self, t: f64, x_true: &PhysState) -> PhysState {
        match self.sensing.as_mut() {
            None => *x_true,
            Some((_, kf)) => {
                kf.predict_to(t, &self.input);
                let e = kf.estimate() - x_true;
                let s = &mut self.sums;
                s.n += 1;
                for (j, r) in [0, 3, 6, 9].into_iter().enumerate() {
                    s.err[j] += e.fixed_rows::<3>(r).norm_squared();
                }
                *kf.estimate()
            }
        }
    }

    /// The input applied from now to the next control instant.
    pub fn set_input(&mut self, u: Input) {
        self.input = u;
    }

    /// The estimator's report, if there are sensors.
    pub fn report(&self) -> Option<EstimationReport> {
        self.sensing.as_ref()?;
        let s = &self.sums;
        let rms = |v: f64, n: u64| if n == 0 { 0.0 } else { (v / n as f64).sqrt() };
        Some(EstimationReport {
            instants: s.n,
            rms_position: rms(s.err[0], s.n),
            rms_attitude: rms(s.err[1], s.n),
            rms_velocity: rms(s.err[2], s.n),
            rms_rates: rms(s.err[3], s.n),
            rms_mocap_position: rms(s.mocap[0], s.mocap_n),
            rms_mocap_attitude: rms(s.mocap[1], s.mocap_n),
        })
    }
}
