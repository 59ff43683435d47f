//! Closed-loop analysis for the sampling-period sweeps (thesis Fig. 3.4):
//! gain norm, spectral radius and H2 norm of the discretised closed loop.
// OWNER: control-linalg helper.

use super::discretize::reference_input;
use super::linalg::coupled_blocks;
use super::{DiscreteModel, Gain};
use crate::model::linear::AugA;
use nalgebra::{DMatrix, Schur};

/// Largest number of Francis QR sweeps in the Schur decomposition before the
/// power-of-norms fallback is used.
const SCHUR_MAX_ITER: usize = 2000;

/// Largest eigenvalue modulus of a square matrix.
///
/// Block by block over the groups of states the matrix couples
/// ([`coupled_blocks`]: for a closed loop of the hover model, the four
/// channels), each from its real Schur form (nalgebra's Francis double-shift
/// QR). Should that
/// not converge, the fallback is Gelfand's formula `rho = lim ||M^(2^j)||^(1/2^j)`
/// over 60 normalised squarings, an upper bound that converges to `rho`.
/// NaN for a non-finite matrix.
pub fn spectral_radius(m: &AugA) -> f64 {
    if !m.iter().all(|x| x.is_finite()) {
        return f64::NAN;
    }
    // The eigenvalues of a block-diagonal matrix (after a symmetric
    // permutation) are those of its blocks: cheaper, and exact.
    let mut radius = 0.0_f64;
    for idx in coupled_blocks(&[m]) {
        let n = idx.len();
        if n == 1 {
            radius = radius.max(m[(idx[0], idx[0])].abs());
            continue;
        }
        let block = DMatrix::from_fn(n, n, |i, j| m[(idx[i], idx[j])]);
        match Schur::try_new(block, f64::EPSILON, SCHUR_MAX_ITER) {
            Some(schur) => {
                for z in schur.complex_eigenvalues().iter() {
                    radius = radius.max(z.norm());
                }
            }
            None => return gelfand_radius(m),
        }
    }
    radius
}

/// `||M^(2^j)||_F^(1/2^j)` for large `j`, with the scale carried in logs so
/// that nothing over- or underflows.
fn gelfand_radius(m: &AugA) -> f64 {
    let n0 = m.norm();
    if n0 == 0.0 {
        return 0.0;
    }
    let mut b = m / n0;
    let mut log_scale = n0.ln(); // M^(2^j) = b * e^(log_scale)
    let mut pow = 1.0_f64; // 2^j
    for _ in 0..60 {
        let sq = b * b;
        let n = sq.norm();
        if n == 0.0 {
            return 0.0; // nilpotent
        }
        b = sq / n;
        log_scale = 2.0 * log_scale + n.ln();
        pow *= 2.0;
    }
    (log_scale / pow).exp()
}

/// Spectral (2-) norm of the gain, the largest singular value (Fig. 3.4's ||K||).
///
/// `sigma_max(K) = sqrt(lambda_max(K K^T))` with `K K^T` only 4 x 4;
/// squaring costs relative accuracy only in the small singular values.
pub fn gain_norm(k: &Gain) -> f64 {
    let kkt = k * k.transpose();
    kkt.symmetric_eigenvalues().max().max(0.0).sqrt()
}

/// Largest number of Smith doubling steps for the Lyapunov equation.
const LYAP_MAX_ITER: usize = 64;

/// H2 norm of the discrete closed loop `x+ = (Phi - Gamma K) x + B_r,d w`,
/// `y = x` (documented in the implementation); infinite when unstable.
///
/// Definition (MATLAB `norm(sys, 2)` for a discrete system, no `1/T` factor):
/// `H2 = sqrt(trace(C W C^T))` with `C = I_15` (all augmented states are
/// outputs) and `W` the controllability Gramian, the solution of the discrete
/// Lyapunov equation `W = A_cl W A_cl^T + B_r,d B_r,d^T`,
/// `A_cl = Phi - Gamma K`. The input `w` is the position reference entering
/// through the ZOH of `B_p,r = [0_{12x3}; -I_3]` (thesis eq. 3.3); for the
/// augmented model nothing depends on the integrator states, so
/// `B_r,d = T B_p,r` exactly (see [`super::discretize::reference_input_zoh`]).
/// Equivalently `H2^2 = sum_k ||A_cl^k B_r,d||_F^2`, the energy of the
/// impulse response.
///
/// `W` comes from Smith's doubling, `W_{j+1} = W_j + A_j W_j A_j^T`,
/// `A_{j+1} = A_j^2`, which converges like `rho^(2^j)`. Returns
/// `f64::INFINITY` when the spectral radius of `A_cl` is `>= 1` and NaN for
/// non-finite input.
pub fn closed_loop_h2(model: &DiscreteModel, k: &Gain) -> f64 {
    let acl = model.phi - model.gamma * k;
    let radius = spectral_radius(&acl);
    if radius.is_nan() || !model.period.is_finite() {
        return f64::NAN;
    }
    if radius >= 1.0 {
        return f64::INFINITY;
    }
    let bd = reference_input() * model.period;
    let mut w: AugA = bd * bd.transpose();
    let mut a = acl;
    for _ in 0..LYAP_MAX_ITER {
        let inc = a * w * a.transpose();
        w += inc;
        let t = w.trace();
        if inc.trace() <= f64::EPSILON * t * 0.25 {
            break;
        }
        a = a * a;
    }
    let w = (w + w.transpose()) * 0.5;
    w.trace().max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SMatrix;

    #[test]
    fn radius_of_rotation_and_diagonal() {
        let mut m = AugA::zeros();
        // a rotation scaled by 0.9 (complex pair) and a diagonal entry -0.95
        let (c, s) = (0.9 * 0.3_f64.cos(), 0.9 * 0.3_f64.sin());
        m[(0, 0)] = c;
        m[(0, 1)] = -s;
        m[(1, 0)] = s;
        m[(1, 1)] = c;
        m[(2, 2)] = -0.95;
        m[(3, 3)] = 0.5;
        m[(3, 4)] = 100.0; // non-normal coupling does not change the radius
        assert!((spectral_radius(&m) - 0.95).abs() < 1e-14);
        assert!((gelfand_radius(&m) - 0.95).abs() < 1e-3);
        m[(2, 2)] = 0.0;
        assert!((spectral_radius(&m) - 0.9).abs() < 1e-14);
        assert_eq!(spectral_radius(&AugA::zeros()), 0.0);
        let mut bad = m;
        bad[(7, 7)] = f64::NAN;
        assert!(spectral_radius(&bad).is_nan());
    }

    #[test]
    fn gain_norm_is_largest_singular_value() {
        let mut k = Gain::zeros();
        k[(0, 0)] = 3.0;
        k[(1, 1)] = -7.0;
        k[(2, 14)] = 2.0;
        assert!((gain_norm(&k) - 7.0).abs() < 1e-13);
        // rank one: sigma = ||u|| ||v||
        let u = SMatrix::<f64, 4, 1>::new(1.0, 2.0, 0.0, -2.0);
        let v = SMatrix::<f64, 15, 1>::from_fn(|i, _| i as f64 - 7.0);
        let k = u * v.transpose();
        let want = u.norm() * v.norm();
        assert!((gain_norm(&k) - want).abs() < 1e-12 * want);
    }

    /// Diagonal closed loop with one driven state per reference channel:
    /// `H2^2 = sum_i T^2 / (1 - a_i^2)` (geometric series).
    #[test]
    fn h2_of_diagonal_loop_is_geometric_series() {
        let mut phi = AugA::zeros();
        let a = [0.5, -0.9, 0.99];
        for i in 0..3 {
            phi[(12 + i, 12 + i)] = a[i];
        }
        let model = DiscreteModel {
            period: 0.1,
            phi,
            gamma: nalgebra::SMatrix::<f64, 15, 4>::zeros(),
        };
        let h2 = closed_loop_h2(&model, &Gain::zeros());
        let want: f64 = a
            .iter()
            .map(|ai| 0.01 / (1.0 - ai * ai))
            .sum::<f64>()
            .sqrt();
        assert!((h2 - want).abs() < 1e-13 * want, "{h2} vs {want}");
        let mut unstable = model.clone();
        unstable.phi[(13, 13)] = 1.0;
        assert_eq!(closed_loop_h2(&unstable, &Gain::zeros()), f64::INFINITY);
    }
}
