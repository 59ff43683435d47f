//! What the flight controller measures instead of the true state: a
//! motion-capture system (position and attitude, 200 Hz as in thesis App. C)
//! and an IMU (gyro and accelerometer, 1 kHz), each channel corrupted by
//! seeded noise from its own stream ([`crate::stochastic::stream`]).
//!
//! **Motion-capture noise.** `arma`: the ARMA(2,1) profile of thesis App. C
//! (eq. C.1, Table C.1), one step per motion-capture sample. Table C.1 gives
//! it for roll; we extend it to the other states as follows. Pitch and yaw:
//! the same profile (the same cameras see the same marker constellation, and
//! App. C says the other angles "may be analyzed in a similar fashion"; the
//! thesis gives no fit for them). Positions: the same correlation structure
//! with the residual scaled by [`SensorParams::position_per_angle`] (m per
//! rad): a marker displaced by `e` on an arm of length `r` tilts the fitted
//! body by `e / r`, so an angle error `delta` comes with position errors of
//! about `r delta`. (App. C's x-axis fit gives a noise of ~1e-12 m, which is
//! no error model at all, so we do not use it.) The profile is zero-mean:
//! Table C.1's mean 0.0148 rad is the vehicle's roll during that flight.
//! `gaussian`: white noise with the same stationary variance per channel, so
//! the two profiles differ only in their correlation.
//!
//! **IMU noise.** White Gaussian with the ADIS16448 noise densities that PX4's
//! and RotorS's Gazebo IMU plugins use by default (gyro 0.0003394 rad/s/sqrt(Hz),
//! accelerometer 0.004 m/s^2/sqrt(Hz)); the standard deviation per sample is
//! the density times sqrt(sample rate). Biases are not modelled.

use crate::model::dynamics::{derivative_with, External};
use crate::model::{idx, Input, PhysState, Vec3, VehicleParams};
use crate::stochastic::{stream, Arma21, Stream};
use serde::{Deserialize, Serialize};

/// Sensor constants (the `[sensors]` table of the params file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Motion-capture rate, Hz.
    pub mocap_rate: f64,
    /// IMU rate, Hz.
    pub imu_rate: f64,
    /// Position noise per unit of angle noise, m/rad (see the module docs).
    pub position_per_angle: f64,
    /// Gyro white-noise density, rad/s/sqrt(Hz).
    pub gyro_noise_density: f64,
    /// Accelerometer white-noise density, m/s^2/sqrt(Hz).
    pub accel_noise_density: f64,
}

impl Default for SensorParams {
    /// The values of `params/hummingbird.toml`.
    fn default() -> Self {
        SensorParams {
            mocap_rate: 200.0,
            imu_rate: 1000.0,
            position_per_angle: 0.17,
            gyro_noise_density: 0.0003394,
            accel_noise_density: 0.004,
        }
    }
}

/// Which motion-capture noise profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    Gaussian,
    Arma,
}

/// Ideal full-state feedback (thesis 3.2), or sensors and an estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorSpec {
    Ideal,
    Mocap {
        noise: NoiseKind,
        params: SensorParams,
    },
}

/// Sensor parameters that cannot be simulated; the message names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    /// A sample rate that is not a whole division of the tick rate.
    #[error("sensors.{name} = {rate} Hz: must divide {tick_rate} Hz (the sensor tick grid)")]
    Rate {
        /// Field name.
        name: &'static str,
        /// The rate given, Hz.
        rate: f64,
        /// The sensor tick rate, Hz.
        tick_rate: f64,
    },
    /// A noise parameter that is negative or not finite.
    #[error("sensors.{name} = {value}: must be finite and >= 0")]
    Negative {
        /// Field name.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

impl SensorParams {
    /// Check every value against the tick grid `dt` (s): each rate must be a
    /// whole division of `1 / dt`.
    pub fn validate(&self, dt: f64) -> Result<(), SensorError> {
        for (name, rate) in [("mocap_rate", self.mocap_rate), ("imu_rate", self.imu_rate)] {
            let n = 1.0 / (rate * dt);
            if !(rate.is_finite() && rate > 0.0 && n >= 1.0 && (n - n.round()).abs() < 1e-9) {
                return Err(SensorError::Rate {
                    name,
                    rate,
                    tick_rate: 1.0 / dt,
                });
            }
        }
        for (name, v) in [
            ("position_per_angle", self.position_per_angle),
            ("gyro_noise_density", self.gyro_noise_density),
            ("accel_noise_density", self.accel_noise_density),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SensorError::Negative { name, value: v });
            }
        }
        Ok(())
    }

    /// Ticks of `dt` between two samples of a sensor at `rate`.
    pub fn every(rate: f64, dt: f64) -> u64 {
        (1.0 / (rate * dt)).round() as u64
    }
}

/// The noise of one channel.
#[derive(Debug, Clone)]
enum Channel {
    White { sigma: f64, rng: Stream },
    Arma { model: Arma21, rng: Stream },
}

impl Channel {
    fn next(&mut self) -> f64 {
        match self {
            Channel::White { sigma, rng } => *sigma * rng.gaussian(),
            Channel::Arma { model, rng } => model.next(rng),
        }
    }
}

/// One motion-capture sample: position (m) and ZYX Euler angles (rad).
pub type MocapReading = [f64; 6];

/// One IMU sample: body rates p, q, r (rad/s) and body specific force (m/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuReading {
    pub gyro: Vec3,
    pub accel: Vec3,
}

/// Samples of the ARMA profile run before the flight so that it starts in
/// its stationary distribution: 2000 = 10 s = 7.5 time constants.
const ARMA_WARM_UP: usize = 2000;

/// The sensors of one flight.
#[derive(Debug, Clone)]
pub struct Sensors {
    pub params: SensorParams,
    pub noise: NoiseKind,
    mocap: Vec<Channel>,
    gyro: Vec<Channel>,
    accel: Vec<Channel>,
}

impl Sensors {
    /// Sensors with noise drawn from `seed`'s sensor streams.
    pub fn new(params: SensorParams, noise: NoiseKind, seed: u64) -> Self {
        let mocap = (0..6)
            .map(|i| {
                let scale = if i < 3 {
                    params.position_per_angle
                } else {
                    1.0
                };
                let mut model = Arma21::roll_profile(scale);
                let mut rng = Stream::new(seed, stream::MOCAP[i]);
                match noise {
                    NoiseKind::Arma => {
                        model.warm_up(&mut rng, ARMA_WARM_UP);
                        Channel::Arma { model, rng }
                    }
                    NoiseKind::Gaussian => Channel::White {
                        sigma: model.stationary_variance().sqrt(),
                        rng,
                    },
                }
            })
            .collect();
        let white = |density: f64, streams: [u64; 3]| {
            streams
                .iter()
                .map(|&s| Channel::White {
                    sigma: density * params.imu_rate.sqrt(),
                    rng: Stream::new(seed, s),
                })
                .collect::<Vec<_>>()
        };
        Sensors {
            params,
            noise,
            mocap,
            gyro: white(params.gyro_noise_density, stream::GYRO),
            accel: white(params.accel_noise_density, stream::ACCEL),
        }
    }

    /// Standard deviation of each motion-capture channel's noise (stationary).
    pub fn mocap_sigma(&self) -> [f64; 6] {
        let mut s = [0.0; 6];
        for (i, c) in self.mocap.iter().enumerate() {
            s[i] = match c {
                Channel::White { sigma, .. } => *sigma,
                Channel::Arma { model, .. } => model.stationary_variance().sqrt(),
            };
        }
        s
    }

    /// Standard deviation of the gyro noise per sample, rad/s.
    pub fn gyro_sigma(&self) -> f64 {
        self.params.gyro_noise_density * self.params.imu_rate.sqrt()
    }

    /// A motion-capture sample of the true state `x`.
    pub fn mocap(&mut self, x: &PhysState) -> MocapReading {
        let mut z = [0.0; 6];
        for i in 0..6 {
            z[i] = x[i] + self.mocap[i].next();
        }
        z
    }

    /// An IMU sample of the true state `x` under input `u` and load `ext`:
    /// body rates (ZYX kinematics, as in the plant) and the specific force
    /// `R^T (a + g e_3)` in the body frame.
    pub fn imu(
        &mut self,
        p: &VehicleParams,
        x: &PhysState,
        u: &Input,
        ext: &External,
    ) -> ImuReading {
        let w = body_rates(x);
        let d = derivative_with(p, x, u, ext);
        let f_world = Vec3::new(d[idx::VX], d[idx::VY], d[idx::VZ] + p.gravity);
        let f_body = rotation(x).transpose() * f_world;
        let mut gyro = w;
        let mut accel = f_body;
        for i in 0..3 {
            gyro[i] += self.gyro[i].next();
            accel[i] += self.accel[i].next();
        }
        ImuReading { gyro, accel }
    }
}

/// Body rates `(p, q, r)` from the Euler-angle rates (ZYX, as in
/// [`crate::model::dynamics`]).
pub fn body_rates(x: &PhysState) -> Vec3 {
    euler_to_body(x[idx::PHI], x[idx::THETA]) * Vec3::new(x[9], x[10], x[11])
}

/// The matrix `W(phi, theta)` with `w = W etadot` (ZYX).
pub fn euler_to_body(phi: f64, theta: f64) -> nalgebra::Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    nalgebra::Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
}

/// Body-to-world rotation `Rz(psi) Ry(theta) Rx(phi)`.
pub fn rotation(x: &PhysState) -> nalgebra::Matrix3<f64> {
    nalgebra::Rotation3::from_euler_angles(x[idx::PHI], x[idx::THETA], x[idx::PSI]).into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn hovering_imu_reads_gravity_and_no_rotation() {
        // 4000 samples: the mean of each channel is within 5 standard errors.
        let p = Params::hummingbird().vehicle;
        let mut s = Sensors::new(SensorParams::default(), NoiseKind::Gaussian, 4);
        let n = 4000;
        let mut sum = ImuReading {
            gyro: Vec3::zeros(),
            accel: Vec3::zeros(),
        };
        for _ in 0..n {
            let r = s.imu(
                &p,
                &PhysState::zeros(),
                &Input::zeros(),
                &External::default(),
            );
            sum.gyro += r.gyro;
            sum.accel += r.accel;
        }
        let se_g = 5.0 * s.gyro_sigma() / (n as f64).sqrt();
        let se_a = 5.0 * 0.004 * 1000f64.sqrt() / (n as f64).sqrt();
        assert!((sum.gyro / n as f64).norm() < se_g * 2.0, "{}", sum.gyro);
        let a = sum.accel / n as f64;
        assert!(
            (a - Vec3::new(0.0, 0.0, p.gravity)).norm() < se_a * 2.0,
            "{a}"
        );
    }

    #[test]
    fn rotation_matches_the_plant_thrust_direction() {
        // The plant's thrust direction (dynamics.rs) is R e3.
        let mut x = PhysState::zeros();
        x[3] = 0.3;
        x[4] = -0.2;
        x[5] = 0.7;
        let (sf, cf) = x[3].sin_cos();
        let (st, ct) = x[4].sin_cos();
        let (sp, cp) = x[5].sin_cos();
        let want = Vec3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf);
        assert!((rotation(&x) * Vec3::z() - want).norm() < 1e-14);
    }

    #[test]
    fn sensor_rates_must_divide_the_tick() {
        let mut p = SensorParams::default();
        assert!(p.validate(1e-3).is_ok());
        p.mocap_rate = 300.0;
        assert!(p
            .validate(1e-3)
            .unwrap_err()
            .to_string()
            .contains("mocap_rate"));
    }
}
