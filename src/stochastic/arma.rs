//! The ARMA(2,1) noise profile of thesis App. C (eq. C.1):
//! `X_t - phi_1 X_{t-1} - phi_2 X_{t-2} = a_t - theta_1 a_{t-1}`,
//! `a_t ~ N(0, sigma_a^2)` white, one step per motion-capture sample (200 Hz,
//! 5 ms). Table C.1 gives, for roll: phi_1 = 1.1432, phi_2 = -0.1464,
//! theta_1 = 0.7946, sigma_a^2 = 3.644e-5 rad^2. Its characteristic roots
//! (eq. C.2) are 0.9962 and 0.1470: a slow, correlated error (time constant
//! about 1 / (1 - 0.9962) = 267 samples = 1.3 s) with the stationary variance
//! [`Arma21::stationary_variance`] = 3.11e-4 rad^2, close to the variance of
//! the data Table C.1 lists (gamma_0 = 2.98e-4).

use super::Stream;

/// Table C.1's autoregressive parameter phi_1.
pub const ROLL_PHI1: f64 = 1.1432;
/// Table C.1's autoregressive parameter phi_2.
pub const ROLL_PHI2: f64 = -0.1464;
/// Table C.1's moving-average parameter theta_1.
pub const ROLL_THETA1: f64 = 0.7946;
/// Table C.1's residual variance sigma_a^2, rad^2.
pub const ROLL_SIGMA_A2: f64 = 3.644e-5;

/// An ARMA(2,1) noise generator (eq. C.1) driven by its own stream.
#[derive(Debug, Clone)]
pub struct Arma21 {
    pub phi1: f64,
    pub phi2: f64,
    pub theta1: f64,
    /// Standard deviation of the white residual a_t.
    pub sigma_a: f64,
    x1: f64,
    x2: f64,
    a1: f64,
}

impl Arma21 {
    /// A generator at rest (X = a = 0).
    pub fn new(phi1: f64, phi2: f64, theta1: f64, sigma_a: f64) -> Self {
        Arma21 {
            phi1,
            phi2,
            theta1,
            sigma_a,
            x1: 0.0,
            x2: 0.0,
            a1: 0.0,
        }
    }

    /// Table C.1's roll profile with the residual scaled by `scale`
    /// (1 for the angles; see the sensor model for the positions).
    pub fn roll_profile(scale: f64) -> Self {
        Arma21::new(
            ROLL_PHI1,
            ROLL_PHI2,
            ROLL_THETA1,
            scale * ROLL_SIGMA_A2.sqrt(),
        )
    }

    /// The next value X_t.
    pub fn next(&mut self, rng: &mut Stream) -> f64 {
        let a = self.sigma_a * rng.gaussian();
        let x = self.phi1 * self.x1 + self.phi2 * self.x2 + a - self.theta1 * self.a1;
        self.x2 = self.x1;
        self.x1 = x;
        self.a1 = a;
        x
    }

    /// Run `n` steps and discard them, so that the flight starts inside the
    /// stationary distribution instead of at rest.
    pub fn warm_up(&mut self, rng: &mut Stream, n: usize) {
        for _ in 0..n {
            self.next(rng);
        }
    }

    /// Stationary variance `sigma_a^2 sum G_j^2` from the Green's function of
    /// eq. C.2 (`G_0 = 1`, `G_1 = phi_1 - theta_1`,
    /// `G_j = phi_1 G_{j-1} + phi_2 G_{j-2}`), summed until the terms vanish.
    /// Infinite for a non-stationary model.
    pub fn stationary_variance(&self) -> f64 {
        let (mut g2, mut g1) = (1.0_f64, self.phi1 - self.theta1);
        let mut sum = g2 * g2 + g1 * g1;
        for _ in 0..1_000_000 {
            let g = self.phi1 * g1 + self.phi2 * g2;
            sum += g * g;
            if g.abs() < 1e-12 && g1.abs() < 1e-12 {
                return sum * self.sigma_a * self.sigma_a;
            }
            (g2, g1) = (g1, g);
        }
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_c1_variance_matches_the_data() {
        // The model's stationary variance against the data variance gamma_0 =
        // 2.98e-4 of Table C.1 (the fit is not exact; within 10 %).
        let v = Arma21::roll_profile(1.0).stationary_variance();
        assert!((v / 2.98e-4 - 1.0).abs() < 0.1, "{v}");
    }

    #[test]
    fn simulated_variance_and_lag_one_correlation() {
        // 400 000 samples = 1500 correlation times: the sample variance is
        // within 10 % (about 3.5 standard errors), and the lag-1
        // autocorrelation is the model's, from the Green's function.
        let mut m = Arma21::roll_profile(1.0);
        let mut rng = Stream::new(3, 0);
        m.warm_up(&mut rng, 5000);
        let n = 400_000;
        let xs: Vec<f64> = (0..n).map(|_| m.next(&mut rng)).collect();
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let v = m.stationary_variance();
        assert!((var / v - 1.0).abs() < 0.1, "{var} vs {v}");
        let c1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64 / var;
        // rho_1 = sum G_j G_{j+1} / sum G_j^2 = 0.916 for Table C.1: the MA
        // term (theta_1 = 0.79) decorrelates neighbours well below the slow
        // root 0.9962.
        let mut g = vec![1.0, m.phi1 - m.theta1];
        while g.len() < 20_000 {
            let k = g.len();
            g.push(m.phi1 * g[k - 1] + m.phi2 * g[k - 2]);
        }
        let rho1 =
            g.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / g.iter().map(|x| x * x).sum::<f64>();
        assert!((rho1 - 0.9161).abs() < 1e-3, "model rho_1 {rho1}");
        assert!((c1 - rho1).abs() < 0.01, "lag-1 correlation {c1} vs {rho1}");
    }
}
