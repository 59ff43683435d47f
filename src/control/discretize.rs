//! Exact zero-order-hold discretisation (thesis 3.2): `Phi = e^{A T}`,
//! `Gamma = int_0^T e^{A s} B ds`, both read off `expm([[A, B], [0, 0]] T)`.
// OWNER: control-linalg helper.

use super::linalg::expm_blockwise;
use super::{ControlError, DiscreteModel, PERIOD_MAX, PERIOD_MIN};
use crate::model::linear::{AugA, AugB};
use nalgebra::SMatrix;

/// Reference input matrix of the augmented model, thesis eq. 3.3:
/// `B_p,r = [0_{12x3}; -I_3]` (`xdot_I = p - p_ref`).
pub type RefB = SMatrix<f64, 15, 3>;

/// `B_p,r = [0_{12x3}; -I_3]` of thesis eq. 3.3.
pub fn reference_input() -> RefB {
    let mut br = RefB::zeros();
    for i in 0..3 {
        br[(12 + i, i)] = -1.0;
    }
    br
}

fn check_period(period: f64) -> Result<(), ControlError> {
    if period.is_finite() && (PERIOD_MIN..=PERIOD_MAX).contains(&period) {
        Ok(())
    } else {
        Err(ControlError::PeriodOutOfRange { period })
    }
}

/// ZOH discretisation of the augmented model at `period` seconds.
/// Errors if the period is outside [`super::PERIOD_MIN`, `super::PERIOD_MAX`].
///
/// `expm([[A, B], [0, 0]] T) = [[Phi, Gamma], [0, I]]` (Van Loan 1978), with
/// the 19 x 19 exponential from [`expm_blockwise`] (the x, y, z and yaw
/// channels are exponentiated separately; exact). A non-finite `A` or `B` gives a
/// `Phi`/`Gamma` of NaN, which `solve_dare` rejects with a named error.
pub fn zoh(a: &AugA, b: &AugB, period: f64) -> Result<DiscreteModel, ControlError> {
    check_period(period)?;
    let mut m = SMatrix::<f64, 19, 19>::zeros();
    m.fixed_view_mut::<15, 15>(0, 0).copy_from(&(a * period));
    m.fixed_view_mut::<15, 4>(0, 15).copy_from(&(b * period));
    let e = expm_blockwise(&m);
    Ok(DiscreteModel {
        period,
        phi: e.fixed_view::<15, 15>(0, 0).into_owned(),
        gamma: e.fixed_view::<15, 4>(0, 15).into_owned(),
    })
}

/// ZOH discretisation of the reference input, `B_r,d = int_0^T e^{A s} ds B_p,r`,
/// read off `expm([[A, B_p,r], [0, 0]] T)` like `Gamma` in [`zoh`].
///
/// For the augmented model of eq. 3.3 nothing depends on the integrator states
/// (the last three columns of `A` are zero), so `A B_p,r = 0` and this equals
/// `T B_p,r` exactly; [`super::analysis::closed_loop_h2`] relies on that
/// identity, which a unit test here checks.
pub fn reference_input_zoh(a: &AugA, period: f64) -> Result<RefB, ControlError> {
    check_period(period)?;
    let mut m = SMatrix::<f64, 18, 18>::zeros();
    m.fixed_view_mut::<15, 15>(0, 0).copy_from(&(a * period));
    m.fixed_view_mut::<15, 3>(0, 15)
        .copy_from(&(reference_input() * period));
    let e = expm_blockwise(&m);
    Ok(e.fixed_view::<15, 3>(0, 15).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linear::augmented_model;
    use crate::model::Params;

    fn model() -> (AugA, AugB) {
        augmented_model(&Params::hummingbird().vehicle)
    }

    #[test]
    fn out_of_range_period_is_an_error_naming_it() {
        let (a, b) = model();
        for &t in &[0.0, 5e-4, 1.5, -0.01, f64::NAN, f64::INFINITY] {
            let err = zoh(&a, &b, t).unwrap_err();
            assert!(
                matches!(err, ControlError::PeriodOutOfRange { period } if period.to_bits() == t.to_bits()),
                "{err:?}"
            );
            assert!(err.to_string().contains(&format!("{t}")), "{err}");
            assert!(reference_input_zoh(&a, t).is_err());
        }
        assert!(zoh(&a, &b, PERIOD_MIN).is_ok());
        assert!(zoh(&a, &b, PERIOD_MAX).is_ok());
    }

    /// The z channel is a double integrator with drag: `zddot = N/m - c zdot`,
    /// `c = Dz/m`, plus `z_I`. Closed forms of the ZOH: `Phi[z, zdot] =
    /// (1 - e^{-cT})/c`, `Gamma[zdot, N] = (1 - e^{-cT})/(c m)`,
    /// `Gamma[z, N] = (T - (1 - e^{-cT})/c)/(c m)`.
    #[test]
    fn z_channel_matches_closed_form() {
        let p = Params::hummingbird().vehicle;
        let (a, b) = augmented_model(&p);
        let c = p.drag[2] / p.mass;
        // x - (1 - e^-x) without cancellation: the alternating series for small x.
        let f = |x: f64| -> f64 {
            if x > 0.1 {
                return x + (-x).exp_m1();
            }
            let (mut term, mut sum) = (x, 0.0);
            for n in 2..30 {
                term *= -x / n as f64;
                sum -= term;
            }
            sum
        };
        for &t in &[1e-3, 0.03, 1.0] {
            let d = zoh(&a, &b, t).unwrap();
            let one_minus_e = -(-c * t).exp_m1();
            let checks = [
                (d.phi[(8, 8)], (-c * t).exp()),
                (d.phi[(2, 8)], one_minus_e / c),
                (d.gamma[(8, 3)], one_minus_e / (c * p.mass)),
                (d.gamma[(2, 3)], f(c * t) / (c * c * p.mass)),
            ];
            for (k, (got, want)) in checks.iter().enumerate() {
                let rel = (got - want).abs() / want.abs();
                assert!(
                    rel < 1e-12,
                    "T {t} check {k}: {got} vs {want} (rel {rel:e})"
                );
            }
        }
    }

    /// Invariants: structural zeros of the decoupled channels survive exactly
    /// and `Phi` is invertible with `det Phi = e^{trace(A) T}` (Jacobi's formula).
    #[test]
    fn determinant_follows_jacobi() {
        let (a, b) = model();
        for &t in &[1e-3, 0.1, 1.0] {
            let d = zoh(&a, &b, t).unwrap();
            let want = (a.trace() * t).exp();
            let det = d.phi.determinant();
            assert!((det - want).abs() < 1e-10, "T {t}: det {det} vs {want}");
            // yaw (psi) does not feel thrust or roll torque
            assert_eq!(d.gamma[(5, 3)], 0.0);
            assert_eq!(d.gamma[(5, 0)], 0.0);
        }
    }

    #[test]
    fn reference_zoh_is_period_times_b_r_for_eq_3_3() {
        let (a, _) = model();
        for &t in &[1e-3, 0.02, 1.0] {
            let brd = reference_input_zoh(&a, t).unwrap();
            let err = (brd - reference_input() * t).norm();
            assert!(err < 1e-15, "T {t}: {err:e}");
        }
    }
}
