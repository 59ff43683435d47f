//! Adaptive Dormand-Prince 5(4) integration with dense output (what MATLAB's
//! `ode45` uses; Hairer, Norsett and Wanner, *Solving ODEs I*, II.4-II.6).
//!
//! Written here rather than taken from a crate because the engine integrates
//! one zero-order-hold interval at a time (thousands of very short calls), on
//! stack-allocated `SVector`s, and needs the dense interpolant between steps
//! to sample the uniform metric grid. `benches/integrator.rs` compares this
//! against the `ode_solvers` crate's `Dopri5` on the same hold interval.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Error tolerances and step limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Relative tolerance (1e-6 by default: ode45, thesis Algorithm 1).
    pub rtol: f64,
    /// Absolute tolerance (1e-9 by default).
    pub atol: f64,
    /// Largest step, s.
    pub h_max: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-6,
            atol: 1e-9,
            h_max: 0.1,
        }
    }
}

/// Counters of one or many integrations.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct OdeStats {
    pub accepted: u64,
    pub rejected: u64,
    pub evaluations: u64,
}

/// Integration could not proceed (step size underflow or a non-finite state).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    #[error("step size underflow at t = {t} s (h = {h:e} s)")]
    StepUnderflow { t: f64, h: f64 },
    #[error("non-finite state at t = {t} s")]
    NonFinite { t: f64 },
}

/// The 4th-order continuous extension of one accepted step on `[t, t + h]`.
#[derive(Debug, Clone)]
pub struct DenseStep<const N: usize> {
    pub t: f64,
    pub h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> DenseStep<N> {
    /// State at time `s` in `[t, t + h]`.
    pub fn eval(&self, s: f64) -> SVector<f64, N> {
        let theta = (s - self.t) / self.h;
        let theta1 = 1.0 - theta;
        let [r1, r2, r3, r4, r5] = &self.r;
        r1 + (r2 + (r3 + (r4 + r5 * theta1) * theta) * theta1) * theta
    }
}

// Dormand-Prince tableau.
// The nodes c2..c5 are not needed: over one hold the system is autonomous.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's dopri5 `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Scaled errors at or below this grow the step by the largest factor, 5:
/// `0.9 err^-0.2 >= 5` for `err <= (0.9 / 5)^5 = 1.8896e-4`, so with a 5 %
/// margin over the rounding of `powf` the clamp is known without it (and
/// `err = 0`, which `powf` would make infinite, is included). Bit-identical
/// to computing the clamp; at 1 kHz nearly every step takes this path.
const GROW_MAX_BELOW: f64 = 1.8e-4;

/// Stages 2-7 of one DP5(4) step from `y` (first stage `k1`), the 5th-order
/// solution and the RMS error scaled by the tolerances (Hairer's dopri5).
struct Stages<const N: usize> {
    k3: SVector<f64, N>,
    k4: SVector<f64, N>,
    k5: SVector<f64, N>,
    k6: SVector<f64, N>,
    k7: SVector<f64, N>,
    y_new: SVector<f64, N>,
    err: f64,
}

#[inline(always)]
fn stages<const N: usize, F>(
    f: &F,
    y: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
    tol: &Tolerances,
) -> Stages<N>
where
    F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    let (y, k1) = (*y, *k1);
    let k2 = f(&(y + k1 * (h * A21)));
    let k3 = f(&(y + (k1 * A31 + k2 * A32) * h));
    let k4 = f(&(y + (k1 * A41 + k2 * A42 + k3 * A43) * h));
    let k5 = f(&(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h));
    let k6 = f(&(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h));
    let y_new = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
    let k7 = f(&y_new);
    let err_vec = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
    let mut err = 0.0;
    for i in 0..N {
        let sc = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
        let e = err_vec[i] / sc;
        err += e * e;
    }
    let err = (err / N as f64).sqrt();
    Stages {
        k3,
        k4,
        k5,
        k6,
        k7,
        y_new,
        err,
    }
}

/// An adaptive DP5(4) integrator that remembers its last step size, so that
/// consecutive hold intervals start with a good guess.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    pub tol: Tolerances,
    h_next: Option<f64>,
    pub stats: OdeStats,
}

impl Dopri5 {
    pub fn new(tol: Tolerances) -> Self {
        Dopri5 {
            tol,
            h_next: None,
            stats: OdeStats::default(),
        }
    }

    /// Integrate `y' = f(y)` (autonomous over the interval: the held input is
    /// captured by `f`) from `t0` to `t1`, calling `on_step` with the dense
    /// output of every accepted step. Returns `y(t1)`.
    pub fn integrate<const N: usize, F, S>(
        &mut self,
        f: F,
        t0: f64,
        t1: f64,
        y0: SVector<f64, N>,
        mut on_step: S,
    ) -> Result<SVector<f64, N>, OdeError>
    where
        F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
        S: FnMut(&DenseStep<N>),
    {
        let span = t1 - t0;
        if span <= 0.0 {
            return Ok(y0);
        }
        let tol = self.tol;
        let mut t = t0;
        let mut y = y0;
        let mut k1 = f(&y);
        self.stats.evaluations += 1;
        let mut h = match self.h_next {
            Some(h) => h,
            None => self.initial_step(&f, &y, &k1),
        }
        .min(tol.h_max)
        .min(span);
        let mut last_rejected = false;
        loop {
            let remaining = t1 - t;
            // Finish the interval in one step when close (avoids a sliver step).
            let last = h >= remaining * (1.0 - 1e-12);
            if last {
                h = remaining;
            }
            if h <= (t.abs().max(1.0)) * 1e-14 {
                return Err(OdeError::StepUnderflow { t, h });
            }
            let st = stages(&f, &y, &k1, h, &tol);
            let (y_new, err, k7) = (st.y_new, st.err, st.k7);
            self.stats.evaluations += 6;
            if !err.is_finite() {
                if h < 1e-12 {
                    return Err(OdeError::NonFinite { t });
                }
                self.stats.rejected += 1;
                h *= 0.1;
                last_rejected = true;
                continue;
            }
            if err <= 1.0 {
                self.stats.accepted += 1;
                let ydiff = y_new - y;
                let bspl = k1 * h - ydiff;
                let dense = DenseStep {
                    t,
                    h,
                    r: [
                        y,
                        ydiff,
                        bspl,
                        ydiff - k7 * h - bspl,
                        (k1 * D1 + st.k3 * D3 + st.k4 * D4 + st.k5 * D5 + st.k6 * D6 + k7 * D7) * h,
                    ],
                };
                on_step(&dense);
                let factor = if err <= GROW_MAX_BELOW {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                let factor = if last_rejected {
                    factor.min(1.0)
                } else {
                    factor
                };
                let h_new = (h * factor).min(tol.h_max);
                t = if last { t1 } else { t + h };
                y = y_new;
                k1 = k7;
                last_rejected = false;
                if last {
                    // Keep the unclipped proposal for the next interval.
                    self.h_next = Some(h_new.max(h));
                    return Ok(y);
                }
                h = h_new;
            } else {
                self.stats.rejected += 1;
                h *= (0.9 * err.powf(-0.2)).clamp(0.2, 1.0);
                last_rejected = true;
            }
        }
    }

    /// One bare DP5(4) step of size `h` from `y` (the first stage evaluated
    /// here, as at the start of every hold): the new state and the scaled
    /// error norm, without step control, dense output or counters. The cost
    /// floor of one hold that the integrator can finish in one step (`coreg
    /// bench`'s `plant_limit`). Never inlined, so that a profiler counts
    /// it as a function of its own.
    #[inline(never)]
    pub fn single_step<const N: usize, F>(
        &self,
        f: F,
        y: &SVector<f64, N>,
        h: f64,
    ) -> (SVector<f64, N>, f64)
    where
        F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
    {
        let k1 = f(y);
        let s = stages(&f, y, &k1, h, &self.tol);
        (s.y_new, s.err)
    }

    /// Hairer's starting step heuristic (II.4).
    fn initial_step<const N: usize, F>(
        &mut self,
        f: &F,
        y: &SVector<f64, N>,
        f0: &SVector<f64, N>,
    ) -> f64
    where
        F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
    {
        let tol = self.tol;
        let scale = |v: &SVector<f64, N>| {
            let mut s = 0.0;
            for i in 0..N {
                let sc = tol.atol + tol.rtol * y[i].abs();
                s += (v[i] / sc).powi(2);
            }
            (s / N as f64).sqrt()
        };
        let d0 = scale(y);
        let d1 = scale(f0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let y1 = y + f0 * h0;
        let f1 = f(&y1);
        self.stats.evaluations += 1;
        let d2 = scale(&(f1 - f0)) / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        (100.0 * h0).min(h1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn harmonic_oscillator_matches_analytic_solution() {
        // y'' = -y, y(0) = 1, y'(0) = 0 -> y = cos t.
        let mut ode = Dopri5::new(Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
            h_max: 1.0,
        });
        let f = |y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let mut max_dense_err: f64 = 0.0;
        let y = ode
            .integrate(f, 0.0, 10.0, Vector2::new(1.0, 0.0), |d| {
                for j in 0..=4 {
                    let s = d.t + d.h * j as f64 / 4.0;
                    let e = (d.eval(s)[0] - s.cos()).abs();
                    max_dense_err = max_dense_err.max(e);
                }
            })
            .unwrap();
        assert!((y[0] - 10f64.cos()).abs() < 1e-8, "{}", y[0]);
        assert!(max_dense_err < 1e-7, "{max_dense_err}");
    }

    #[test]
    fn exponential_decay_over_many_short_intervals() {
        // Integrating in 1 ms pieces equals one long integration.
        let f = |y: &nalgebra::Vector1<f64>| -y * 2.0;
        let mut ode = Dopri5::new(Tolerances::default());
        let mut y = nalgebra::Vector1::new(1.0);
        for k in 0..1000 {
            let t0 = k as f64 * 1e-3;
            y = ode.integrate(f, t0, t0 + 1e-3, y, |_| {}).unwrap();
        }
        assert!((y[0] - (-2.0f64).exp()).abs() < 1e-8, "{}", y[0]);
    }

    #[test]
    fn largest_growth_below_the_threshold_is_the_clamp() {
        // The shortcut gives what the clamp of the formula gives.
        let mut err = GROW_MAX_BELOW;
        while err > 1e-300 {
            assert_eq!((0.9 * err.powf(-0.2)).clamp(0.2, 5.0), 5.0, "{err:e}");
            err *= 0.37;
        }
        // And the threshold is not far below where the clamp starts.
        assert!((0.9 * (GROW_MAX_BELOW * 1.1).powf(-0.2)) < 5.0);
    }

    #[test]
    fn dense_output_is_continuous_at_step_ends() {
        let f = |y: &Vector2<f64>| Vector2::new(y[1], -4.0 * y[0]);
        let mut ode = Dopri5::new(Tolerances::default());
        let mut prev_end: Option<(f64, Vector2<f64>)> = None;
        ode.integrate(f, 0.0, 3.0, Vector2::new(0.0, 1.0), |d| {
            if let Some((t, y)) = prev_end {
                assert!((t - d.t).abs() < 1e-15);
                assert!((d.eval(d.t) - y).norm() < 1e-14);
            }
            prev_end = Some((d.t + d.h, d.eval(d.t + d.h)));
        })
        .unwrap();
    }
}
