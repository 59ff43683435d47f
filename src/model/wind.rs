//! The air the vehicle flies in: a steady wind, Dryden turbulence and
//! discrete 1-cosine gusts, as a velocity of the air mass in the ENU world
//! frame (m/s). The plant's drag acts on the velocity relative to it
//! ([`crate::model::dynamics::derivative_with`]).
//!
//! **Dryden turbulence** (Beard & McLain, *Small Unmanned Aircraft*, 2012,
//! sec. 4.4, eq. 4.10; MIL-F-8785C): three independent shaping filters driven
//! by white noise,
//! `H_u(s) = sigma_u sqrt(2 V / (pi L_u)) / (s + V / L_u)`,
//! `H_v(s) = sigma_v sqrt(3 V / (pi L_v)) (s + V / (sqrt(3) L_v)) / (s + V / L_v)^2`,
//! and `H_w` like `H_v` with `sigma_w`, `L_w`. With this normalisation the
//! outputs have variance `sigma^2` when the white noise has intensity pi
//! (shown in [`Dryden`]). Lengths and intensities are MIL-F-8785C's
//! low-altitude model (h in feet, 10 ft <= h <= 1000 ft):
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`,
//! `sigma_w = 0.1 W_20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`,
//! with the wind speed at 20 ft `W_20` = 15 kn (light), 30 kn (moderate),
//! 45 kn (severe). `u` is along the horizontal mean wind (east when there is
//! none), `v` horizontal across it, `w` up.
//!
//! `V` is the speed at which the frozen turbulence field is carried past the
//! vehicle (Taylor's hypothesis). A hovering quadrotor has no airspeed of its
//! own, so we take the mean wind speed, at least [`MIN_TURBULENCE_SPEED`].
//!
//! **Exact discretisation at a fixed step.** Each filter is a linear system
//! driven by white noise; over a step `dt` its state moves by the exact
//! transition `Phi = exp(A dt)` plus a Gaussian increment whose covariance is
//! `Q_d = P - Phi P Phi^T`, with `P` the stationary covariance (exact for a
//! stationary linear system, no approximation in `dt`). The field advances at
//! [`WIND_DT`] on the integer tick grid `k * WIND_DT`, independent of the
//! integrator's adaptive steps, and is held over each tick. The filters start
//! in their stationary distribution at the tick the field is made (tick 0 for
//! a flight's own wind, the current tick for a wind set mid-flight), so a
//! field made late costs no more than one made at the start: no history is
//! replayed.
//!
//! **Discrete gusts** (1-cosine, the shape of FAR/CS 25.341(a) and the
//! MIL-F-8785C discrete gust): `w_g(t) = A/2 (1 - cos(2 pi (t - t_0) / D))`
//! for `t_0 <= t <= t_0 + D`: the air speeds up smoothly to the amplitude `A`
//! at mid-gust and back to zero.

use super::Vec3;
use crate::stochastic::{stream, Stream};
use serde::{Deserialize, Serialize};

/// Step of the wind field, s: the turbulence advances and is held on the
/// grid `k * WIND_DT`, whatever steps the integrator takes.
pub const WIND_DT: f64 = 1e-3;

/// Lowest speed of the turbulence field past the vehicle, m/s. Below it the
/// correlation time `L_u / V` of light turbulence at 10 m (L_u = 67 m) would
/// exceed a minute: a slow drift of the mean wind rather than turbulence.
pub const MIN_TURBULENCE_SPEED: f64 = 1.0;

const FT: f64 = 0.3048;
const KNOT: f64 = 1852.0 / 3600.0;

/// Turbulence severity (MIL-F-8785C's W_20), or a horizontal intensity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurbulenceLevel {
    /// W_20 = 15 kn.
    Light,
    /// W_20 = 30 kn.
    Moderate,
    /// W_20 = 45 kn.
    Severe,
    /// sigma_u = sigma_v = this, m/s; sigma_w in the low-altitude ratio.
    Sigma(f64),
}

/// Dryden turbulence: severity and the height the lengths are taken at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TurbulenceSpec {
    pub level: TurbulenceLevel,
    /// Height above ground for MIL-F-8785C's lengths, m (3.048 to 304.8).
    pub altitude: f64,
}

/// Default height for the turbulence lengths, m: 10 m, a typical small-UAS
/// height and above the model's 10 ft floor (our missions fly within a few
/// metres of the origin, below the range of the model).
pub const DEFAULT_TURBULENCE_ALTITUDE: f64 = 10.0;

/// The Dryden parameters a [`TurbulenceSpec`] resolves to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrydenParams {
    /// sigma_u, sigma_v, sigma_w, m/s.
    pub sigma: [f64; 3],
    /// L_u, L_v, L_w, m.
    pub length: [f64; 3],
    /// V, m/s.
    pub speed: f64,
}

/// A wind specification that cannot be flown; the message names the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    /// The altitude lies outside MIL-F-8785C's low-altitude model.
    #[error(
        "turbulence altitude {0} m: the MIL-F-8785C low-altitude model holds from 3.048 to 304.8 m"
    )]
    TurbulenceAltitude(f64),
    /// An explicit turbulence intensity outside [0, 50] m/s.
    #[error("turbulence sigma {0} m/s: must lie in [0, 50]")]
    TurbulenceSigma(f64),
    /// A steady wind component that is not finite or above 100 m/s.
    #[error("wind {0:?} m/s: each component must be finite, at most 100")]
    Steady([f64; 3]),
    /// A gust with a negative start, a non-positive duration or a bad
    /// amplitude.
    #[error("gust {index}: start {t} s must be >= 0, duration {duration} s > 0, amplitude {amplitude:?} m/s finite (at most 100)")]
    Gust {
        /// Index of the gust in the list.
        index: usize,
        /// Start, s.
        t: f64,
        /// Duration, s.
        duration: f64,
        /// Amplitude, m/s.
        amplitude: [f64; 3],
    },
}

impl TurbulenceSpec {
    /// MIL-F-8785C low-altitude lengths and intensities at `altitude`, with
    /// the field carried past at `speed` (m/s).
    pub fn params(&self, speed: f64) -> Result<DrydenParams, WindError> {
        if !(self.altitude.is_finite() && (10.0 * FT..=1000.0 * FT).contains(&self.altitude)) {
            return Err(WindError::TurbulenceAltitude(self.altitude));
        }
        let h = self.altitude / FT;
        let base = 0.177 + 0.000823 * h;
        let l_w = h * FT;
        let l_uv = h / base.powf(1.2) * FT;
        let ratio = base.powf(0.4); // sigma_w / sigma_u
        let (s_uv, s_w) = match self.level {
            TurbulenceLevel::Sigma(s) => {
                if !(s.is_finite() && (0.0..=50.0).contains(&s)) {
                    return Err(WindError::TurbulenceSigma(s));
                }
                (s, s * ratio)
            }
            level => {
                let w20 = match level {
                    TurbulenceLevel::Light => 15.0,
                    TurbulenceLevel::Moderate => 30.0,
                    _ => 45.0,
                } * KNOT;
                let s_w = 0.1 * w20;
                (s_w / ratio, s_w)
            }
        };
        Ok(DrydenParams {
            sigma: [s_uv, s_uv, s_w],
            length: [l_uv, l_uv, l_w],
            speed: speed.max(MIN_TURBULENCE_SPEED),
        })
    }
}

/// A discrete 1-cosine gust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gust {
    /// Start, s.
    pub t: f64,
    /// Peak air velocity (east, north, up), m/s.
    pub amplitude: [f64; 3],
    /// Length, s.
    pub duration: f64,
}

impl Gust {
    /// The gust's air velocity at `t`.
    pub fn at(&self, t: f64) -> Vec3 {
        let s = (t - self.t) / self.duration;
        if !(0.0..=1.0).contains(&s) {
            return Vec3::zeros();
        }
        Vec3::from(self.amplitude) * (0.5 * (1.0 - (std::f64::consts::TAU * s).cos()))
    }
}

/// Everything about the air, as data.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WindSpec {
    /// Steady wind (east, north, up), m/s: the velocity of the air mass.
    pub steady: [f64; 3],
    pub turbulence: Option<TurbulenceSpec>,
    pub gusts: Vec<Gust>,
}

impl WindSpec {
    /// Whether the air moves at all (else the plant takes its still-air path).
    pub fn is_calm(&self) -> bool {
        self.steady == [0.0; 3] && self.turbulence.is_none() && self.gusts.is_empty()
    }

    /// The Dryden parameters in force, if there is turbulence.
    pub fn dryden(&self) -> Result<Option<DrydenParams>, WindError> {
        let speed = Vec3::new(self.steady[0], self.steady[1], 0.0).norm();
        self.turbulence.map(|t| t.params(speed)).transpose()
    }

    /// Check every value; the message names the bad one.
    pub fn validate(&self) -> Result<(), WindError> {
        if !self
            .steady
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 100.0)
        {
            return Err(WindError::Steady(self.steady));
        }
        for (i, g) in self.gusts.iter().enumerate() {
            let ok = g.t.is_finite()
                && g.t >= 0.0
                && g.duration.is_finite()
                && g.duration > 0.0
                && g.amplitude
                    .iter()
                    .all(|v| v.is_finite() && v.abs() <= 100.0);
            if !ok {
                return Err(WindError::Gust {
                    index: i,
                    t: g.t,
                    duration: g.duration,
                    amplitude: g.amplitude,
                });
            }
        }
        self.dryden().map(|_| ())
    }
}

/// One Dryden shaping filter, exactly discretised at [`WIND_DT`].
#[derive(Debug, Clone)]
pub struct Dryden {
    /// State transition over one step.
    phi: [[f64; 2]; 2],
    /// Lower Cholesky factor of the step's noise covariance.
    chol: [[f64; 2]; 2],
    /// Output row.
    c: [f64; 2],
    x: [f64; 2],
    rng: Stream,
}

impl Dryden {
    /// The first-order filter `H_u` (`second_order` false) or the
    /// second-order `H_v` / `H_w`, with its state drawn from the stationary
    /// distribution.
    ///
    /// First order: `x' = -a x + n`, `a = V / L`, output `K x`,
    /// `K = sigma sqrt(2 a / pi)`; with noise intensity pi the stationary
    /// variance of `x` is `pi / (2 a)`, so the output's is `sigma^2`.
    /// Second order (controllable form of `K (s + b) / (s + a)^2`,
    /// `b = a / sqrt(3)`, `K = sigma sqrt(3 a / pi)`):
    /// `x' = [[0, 1], [-a^2, -2a]] x + [0, 1]^T n`, output `K (b x_1 + x_2)`;
    /// the stationary covariance is `pi diag(1 / (4 a^3), 1 / (4 a))`, so the
    /// output variance is `K^2 pi (b^2 / (4 a^3) + 1 / (4 a)) = sigma^2`.
    pub fn new(sigma: f64, length: f64, speed: f64, second_order: bool, mut rng: Stream) -> Self {
        let a = speed / length;
        let pi = std::f64::consts::PI;
        let h = WIND_DT;
        let e = (-a * h).exp();
        let (phi, p, c) = if second_order {
            let phi = [
                [e * (1.0 + a * h), e * h],
                [-a * a * h * e, e * (1.0 - a * h)],
            ];
            let p = [[pi / (4.0 * a * a * a), 0.0], [0.0, pi / (4.0 * a)]];
            let k = sigma * (3.0 * a / pi).sqrt();
            (phi, p, [k * a / 3f64.sqrt(), k])
        } else {
            let phi = [[e, 0.0], [0.0, 0.0]];
            let p = [[pi / (2.0 * a), 0.0], [0.0, 0.0]];
            (phi, p, [sigma * (2.0 * a / pi).sqrt(), 0.0])
        };
        // Q_d = P - Phi P Phi^T (P diagonal).
        let mut q = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                q[i][j] =
                    p[i][j] - (phi[i][0] * p[0][0] * phi[j][0] + phi[i][1] * p[1][1] * phi[j][1]);
            }
        }
        let chol = cholesky2(&q);
        let chol_p = cholesky2(&p);
        let (z0, z1) = (rng.gaussian(), rng.gaussian());
        let x = [chol_p[0][0] * z0, chol_p[1][0] * z0 + chol_p[1][1] * z1];
        Dryden {
            phi,
            chol,
            c,
            x,
            rng,
        }
    }

    /// The current output, m/s.
    pub fn output(&self) -> f64 {
        self.c[0] * self.x[0] + self.c[1] * self.x[1]
    }

    /// Advance one [`WIND_DT`] step.
    pub fn step(&mut self) {
        let (z0, z1) = (self.rng.gaussian(), self.rng.gaussian());
        let x = self.x;
        self.x = [
            self.phi[0][0] * x[0] + self.phi[0][1] * x[1] + self.chol[0][0] * z0,
            self.phi[1][0] * x[0]
                + self.phi[1][1] * x[1]
                + self.chol[1][0] * z0
                + self.chol[1][1] * z1,
        ];
    }
}

/// Lower Cholesky factor of a symmetric positive semi-definite 2x2 matrix.
fn cholesky2(m: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let l00 = m[0][0].max(0.0).sqrt();
    let l10 = if l00 > 0.0 { m[1][0] / l00 } else { 0.0 };
    let l11 = (m[1][1] - l10 * l10).max(0.0).sqrt();
    [[l00, 0.0], [l10, l11]]
}

/// The wind field of one flight: steady + turbulence + gusts, advanced on
/// the [`WIND_DT`] tick grid.
#[derive(Debug, Clone)]
pub struct WindField {
    steady: Vec3,
    gusts: Vec<Gust>,
    /// u, v, w filters and the unit vectors they blow along.
    turbulence: Vec<(Dryden, Vec3)>,
    tick: u64,
    /// Dryden steps taken since the field was made (one steps every axis;
    /// none without turbulence).
    steps: u64,
}

impl WindField {
    /// The field of `spec` from tick 0, its turbulence drawn from `seed`'s
    /// turbulence streams. `spec` must be valid ([`WindSpec::validate`]).
    pub fn new(spec: &WindSpec, seed: u64) -> Result<Self, WindError> {
        Self::starting_at(spec, seed, 0)
    }

    /// The field of `spec` standing at `tick`, its filters drawn afresh
    /// from their stationary distribution there. Same seed, same field from
    /// that tick on: the turbulence at `tick + j` is, bit for bit, that of
    /// [`WindField::new`] with the same spec and seed at tick `j` (the
    /// streams restart at the field's first tick); gusts keep their
    /// absolute times.
    pub fn starting_at(spec: &WindSpec, seed: u64, tick: u64) -> Result<Self, WindError> {
        spec.validate()?;
        let steady = Vec3::from(spec.steady);
        let mut turbulence = Vec::new();
        if let Some(d) = spec.dryden()? {
            let horizontal = Vec3::new(steady.x, steady.y, 0.0);
            let along = if horizontal.norm() > 0.0 {
                horizontal.normalize()
            } else {
                Vec3::x()
            };
            let across = Vec3::z().cross(&along);
            for (i, axis) in [along, across, Vec3::z()].into_iter().enumerate() {
                let rng = Stream::new(seed, stream::TURBULENCE[i]);
                let f = Dryden::new(d.sigma[i], d.length[i], d.speed, i > 0, rng);
                turbulence.push((f, axis));
            }
        }
        Ok(WindField {
            steady,
            gusts: spec.gusts.clone(),
            turbulence,
            tick,
            steps: 0,
        })
    }

    /// Replace the gusts (a gust set mid-flight), keeping the turbulence
    /// filters where they stand. `gusts` must be valid
    /// ([`WindSpec::validate`]).
    pub fn set_gusts(&mut self, gusts: Vec<Gust>) {
        self.gusts = gusts;
    }

    /// Dryden steps taken since the field was made: the work the turbulence
    /// has cost so far (one step per tick advanced, whatever the start; 0
    /// without turbulence).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The tick the field stands at (its value holds on
    /// `[tick WIND_DT, (tick + 1) WIND_DT)`).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Advance the turbulence to `tick` (never backwards); without
    /// turbulence the field only moves its tick.
    pub fn advance_to(&mut self, tick: u64) {
        if self.turbulence.is_empty() {
            self.tick = self.tick.max(tick);
            return;
        }
        while self.tick < tick {
            for (f, _) in &mut self.turbulence {
                f.step();
            }
            self.tick += 1;
            self.steps += 1;
        }
    }

    /// The turbulence velocity alone at the current tick, m/s.
    pub fn turbulence(&self) -> Vec3 {
        self.turbulence
            .iter()
            .fold(Vec3::zeros(), |acc, (f, axis)| acc + axis * f.output())
    }

    /// The air velocity held over the current tick: steady + turbulence +
    /// the gusts at the middle of the tick, m/s.
    pub fn velocity(&self) -> Vec3 {
        let mid = (self.tick as f64 + 0.5) * WIND_DT;
        self.gusts
            .iter()
            .fold(self.steady + self.turbulence(), |acc, g| acc + g.at(mid))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mil_f_8785c_light_at_10_m() {
        // h = 32.8 ft: L_u = 32.8 / 0.204^1.2 ft = 67.4 m, L_w = 10 m,
        // sigma_w = 1.5 kn = 0.772 m/s, sigma_u = 0.772 / 0.204^0.4 = 1.46 m/s.
        let d = TurbulenceSpec {
            level: TurbulenceLevel::Light,
            altitude: 10.0,
        }
        .params(3.0)
        .unwrap();
        assert!((d.length[0] - 67.4).abs() < 0.2, "{d:?}");
        assert!((d.length[2] - 10.0).abs() < 1e-9, "{d:?}");
        assert!((d.sigma[2] - 0.7717).abs() < 1e-3, "{d:?}");
        assert!((d.sigma[0] - 1.457).abs() < 5e-3, "{d:?}");
        assert_eq!(d.speed, 3.0);
    }

    #[test]
    fn gust_is_one_minus_cosine() {
        let g = Gust {
            t: 1.0,
            amplitude: [0.0, 2.0, 0.0],
            duration: 2.0,
        };
        assert_eq!(g.at(0.5), Vec3::zeros());
        assert!((g.at(2.0).y - 2.0).abs() < 1e-12);
        assert!((g.at(1.5).y - 1.0).abs() < 1e-12);
        assert!(g.at(3.0).y.abs() < 1e-12);
        assert_eq!(g.at(3.5), Vec3::zeros());
    }
}
