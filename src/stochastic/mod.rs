//! Seeded random streams: every random source of a flight (each turbulence
//! axis, each sensor channel) draws from its own stream of the flight's one
//! seed, so adding a sensor or a turbulence axis leaves the others' numbers
//! unchanged.
//!
//! The generator is ChaCha8 (`rand_chacha`): its output is defined by the
//! ChaCha cipher, not by the crate, so a seed gives the same numbers across
//! versions and platforms; one key holds 2^64 independent streams, selected
//! with `set_stream` (the stream number is the cipher's nonce). Gaussian
//! numbers come from the Box-Muller transform of two uniforms (both outputs
//! used), written out here so that no sampling algorithm of a dependency can
//! change under us.

pub mod arma;

pub use arma::Arma21;

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The stream number of every random source. Fixed forever: changing one
/// changes the flights of that seed.
pub mod stream {
    /// Dryden turbulence, longitudinal (along the mean wind), lateral, vertical.
    pub const TURBULENCE: [u64; 3] = [1, 2, 3];
    /// Motion-capture noise on x, y, z, phi, theta, psi.
    pub const MOCAP: [u64; 6] = [10, 11, 12, 13, 14, 15];
    /// Gyro noise on the body rates p, q, r.
    pub const GYRO: [u64; 3] = [20, 21, 22];
    /// Accelerometer noise on the body specific force x, y, z.
    pub const ACCEL: [u64; 3] = [23, 24, 25];
}

/// One random stream: uniform and standard normal numbers.
#[derive(Debug, Clone)]
pub struct Stream {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Stream {
    /// Stream `stream` of `seed` (see [`stream`] for the numbers in use).
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Stream { rng, spare: None }
    }

    /// Uniform on (0, 1]: 53 random bits, never 0 (the logarithm of
    /// Box-Muller needs a positive argument).
    pub fn uniform(&mut self) -> f64 {
        ((self.rng.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1) (Box-Muller).
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_independent() {
        let draw = |seed, s| {
            let mut r = Stream::new(seed, s);
            (0..4).map(|_| r.gaussian()).collect::<Vec<_>>()
        };
        assert_eq!(draw(7, 1), draw(7, 1));
        assert_ne!(draw(7, 1), draw(7, 2));
        assert_ne!(draw(7, 1), draw(8, 1));
    }

    #[test]
    fn gaussian_has_unit_variance() {
        // 200 000 draws: the standard error of the variance is
        // sqrt(2 / n) = 0.3 %, of the mean 0.22 %; 5 sigma bounds.
        let mut r = Stream::new(1, 0);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.011, "{mean}");
        assert!((var - 1.0).abs() < 0.016, "{var}");
    }
}
