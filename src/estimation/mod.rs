//! The state estimate the controller reads when sensors are on: a Kalman
//! filter on the linear hover model of thesis eq. 3.2, run at the sensor
//! rates (predict and gyro update at the IMU rate, motion-capture update at
//! its own rate).
//!
//! Why a Kalman filter, not a complementary filter: the controller needs all
//! twelve states, and half of them (the velocities and the Euler-angle
//! rates of the translational part) are measured by nothing; the filter
//! derives them from the model and the known input with gains set by the
//! noise levels, where a complementary filter would need a hand-tuned
//! crossover per state. The model is the one the controller is designed on
//! (eq. 3.2), so the estimator adds no model of its own.
//!
//! - Mean: propagated with the nonlinear plant (eq. 3.1, still air, the
//!   applied input held; RK4 over each interval up to one IMU period), so
//!   the prediction stays right at the large tilts of the square mission.
//! - Covariance: `P <- Phi P Phi^T + Q_d` once per IMU period `h`, with
//!   `Phi = exp(A_p h)` of the hover model and `Q_d = Q_c h` (first order in
//!   `h`; `h` = 1 ms is far below the model's time constants). `Q_c` holds
//!   the unmodelled accelerations: wind and kicks (translational, `q_v`) and
//!   torque errors (angular, `q_w`), values in [`ProcessNoise`].
//! - Motion capture: `z = (x, y, z, phi, theta, psi) + v`, `H = [I_6 0]`,
//!   `R = diag(sigma^2)` of the sensor model (its stationary variance: the
//!   filter treats the ARMA profile as white, the standard simplification;
//!   its low-frequency part therefore passes into the estimate).
//! - Gyro: `z = W(phi, theta) etadot + v` (the body rates), linearised in
//!   the rates at the estimate.
//! - The accelerometer is not fused: a quadrotor's specific force lies along
//!   its thrust axis whatever its tilt (drag aside), so it does not observe
//!   attitude, and along the thrust axis it only repeats the known input.

use crate::control::linalg::expm;
use crate::model::dynamics::derivative;
use crate::model::linear::hover_model;
use crate::model::{Input, PhysState, VehicleParams};
use crate::sensors::{euler_to_body, MocapReading};
use nalgebra::{SMatrix, SVector};

type M12 = SMatrix<f64, 12, 12>;

/// Process-noise intensities of the filter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ProcessNoise {
    /// Translational acceleration, (m/s^2)^2 / Hz. 1: about 1 m/s^2 of
    /// unmodelled acceleration over a second (moderate turbulence pushes
    /// the Hummingbird's 0.0075 kg/s drag by far less; kicks by more).
    pub q_v: f64,
    /// Angular acceleration, (rad/s^2)^2 / Hz. 10: torque errors of about
    /// 0.013 N m (3 rad/s^2 on I = 0.004 kg m^2) within a second.
    pub q_w: f64,
}

impl Default for ProcessNoise {
    fn default() -> Self {
        ProcessNoise {
            q_v: 1.0,
            q_w: 10.0,
        }
    }
}

/// The Kalman filter.
#[derive(Debug, Clone)]
pub struct Kalman {
    vehicle: VehicleParams,
    x: PhysState,
    p: M12,
    phi: M12,
    q: M12,
    r_mocap: SVector<f64, 6>,
    r_gyro: f64,
    h: f64,
    t: f64,
}

impl Kalman {
    /// A filter that starts at the known initial state `x0` at time 0 with
    /// a small uncertainty (1 mm, 1 mrad, 1 mm/s, 1 mrad/s standard
    /// deviations), predicting at the IMU period `h` (s).
    pub fn new(
        vehicle: &VehicleParams,
        x0: PhysState,
        h: f64,
        mocap_sigma: [f64; 6],
        gyro_sigma: f64,
        noise: ProcessNoise,
    ) -> Self {
        let (a, _) = hover_model(vehicle);
        let phi = expm(&(a * h));
        let mut q = M12::zeros();
        for i in 6..9 {
            q[(i, i)] = noise.q_v * h;
        }
        for i in 9..12 {
            q[(i, i)] = noise.q_w * h;
        }
        Kalman {
            vehicle: vehicle.clone(),
            x: x0,
            p: M12::identity() * 1e-6,
            phi,
            q,
            r_mocap: SVector::<f64, 6>::from_iterator(mocap_sigma.iter().map(|s| s * s)),
            r_gyro: gyro_sigma * gyro_sigma,
            h,
            t: 0.0,
        }
    }

    /// The same filter starting at time `t0` instead of 0 (an estimator
    /// made mid-flight, whose first prediction is from `t0`).
    pub fn started_at(mut self, t0: f64) -> Self {
        self.t = t0;
        self
    }

    /// The current estimate.
    pub fn estimate(&self) -> &PhysState {
        &self.x
    }

    /// Time of the estimate, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Propagate the mean to `t` with the input `u` held (no covariance
    /// step: that happens once per IMU period in [`Kalman::propagate_covariance`]).
    pub fn predict_to(&mut self, t: f64, u: &Input) {
        let p = &self.vehicle;
        while self.t < t {
            let dt = (t - self.t).min(self.h);
            let f = |x: &PhysState| derivative(p, x, u);
            let k1 = f(&self.x);
            let k2 = f(&(self.x + k1 * (dt / 2.0)));
            let k3 = f(&(self.x + k2 * (dt / 2.0)));
            let k4 = f(&(self.x + k3 * dt));
            self.x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            self.t = if dt < self.h { t } else { self.t + dt };
        }
    }

    /// One IMU period of covariance growth.
    pub fn propagate_covariance(&mut self) {
        self.p = self.phi * self.p * self.phi.transpose() + self.q;
    }

    /// Fuse a motion-capture sample.
    pub fn update_mocap(&mut self, z: &MocapReading) {
        let mut innov = SVector::<f64, 6>::zeros();
        for i in 0..6 {
            innov[i] = z[i] - self.x[i];
        }
        innov[5] = wrap_pi(innov[5]);
        let p_hh: SMatrix<f64, 6, 6> = self.p.fixed_view::<6, 6>(0, 0).into_owned();
        let s = p_hh + SMatrix::<f64, 6, 6>::from_diagonal(&self.r_mocap);
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let p_xh: SMatrix<f64, 12, 6> = self.p.fixed_view::<12, 6>(0, 0).into_owned();
        let k = p_xh * s_inv;
        self.x += k * innov;
        // Joseph-free form, symmetrised: P - K H P.
        let kh_p = k * self.p.fixed_view::<6, 12>(0, 0);
        self.p -= kh_p;
        self.p = (self.p + self.p.transpose()) * 0.5;
    }

    /// Fuse a gyro sample (body rates, rad/s).
    pub fn update_gyro(&mut self, w: &nalgebra::Vector3<f64>) {
        let wm = euler_to_body(self.x[3], self.x[4]);
        let mut hm = SMatrix::<f64, 3, 12>::zeros();
        hm.fixed_view_mut::<3, 3>(0, 9).copy_from(&wm);
        let rates = nalgebra::Vector3::new(self.x[9], self.x[10], self.x[11]);
        let innov = w - wm * rates;
        let s = hm * self.p * hm.transpose() + nalgebra::Matrix3::identity() * self.r_gyro;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k = self.p * hm.transpose() * s_inv;
        self.x += k * innov;
        self.p -= k * hm * self.p;
        self.p = (self.p + self.p.transpose()) * 0.5;
    }
}

/// An angle difference in (-pi, pi].
fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a.rem_euclid(tau);
    if r > std::f64::consts::PI {
        r - tau
    } else {
        r
    }
}
