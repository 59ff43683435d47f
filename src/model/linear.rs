//! The linear model about hover (thesis eq. 3.2) and its 15-state augmentation
//! with position-error integrators (eq. 3.3).

use super::VehicleParams;
use nalgebra::SMatrix;

/// Continuous-time system matrix of the physical model, 12 x 12.
pub type PlantA = SMatrix<f64, 12, 12>;
/// Continuous-time input matrix of the physical model, 12 x 4.
pub type PlantB = SMatrix<f64, 12, 4>;
/// Augmented system matrix (12 physical + 3 integrator states), 15 x 15.
pub type AugA = SMatrix<f64, 15, 15>;
/// Augmented input matrix, 15 x 4.
pub type AugB = SMatrix<f64, 15, 4>;

/// `A_p` and `B_p` of thesis eq. 3.2: kinematics, `xddot = g theta - Dx/m xdot`,
/// `yddot = -g phi - Dy/m ydot`, `zddot = N/m - Dz/m zdot`, `phiddot = tau_phi/Ixx`, ...
pub fn hover_model(p: &VehicleParams) -> (PlantA, PlantB) {
    let mut a = PlantA::zeros();
    for i in 0..6 {
        a[(i, i + 6)] = 1.0;
    }
    a[(6, 4)] = p.gravity;
    a[(7, 3)] = -p.gravity;
    a[(6, 6)] = -p.drag[0] / p.mass;
    a[(7, 7)] = -p.drag[1] / p.mass;
    a[(8, 8)] = -p.drag[2] / p.mass;
    let mut b = PlantB::zeros();
    b[(8, 3)] = 1.0 / p.mass;
    b[(9, 0)] = 1.0 / p.inertia[0];
    b[(10, 1)] = 1.0 / p.inertia[1];
    b[(11, 2)] = 1.0 / p.inertia[2];
    (a, b)
}

/// `A_p,aug`, `B_p,aug` of thesis eq. 3.3: the integrator states obey
/// `xdot_I = p - p_ref` (the reference enters through `B_p,r = [0; -I]`).
pub fn augmented_model(p: &VehicleParams) -> (AugA, AugB) {
    let (a, b) = hover_model(p);
    let mut aa = AugA::zeros();
    aa.fixed_view_mut::<12, 12>(0, 0).copy_from(&a);
    for i in 0..3 {
        aa[(12 + i, i)] = 1.0;
    }
    let mut bb = AugB::zeros();
    bb.fixed_view_mut::<12, 4>(0, 0).copy_from(&b);
    (aa, bb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{dynamics::derivative, Input, Params, PhysState};

    /// Central-difference Jacobian of the nonlinear dynamics at hover equals
    /// the thesis's linear model.
    #[test]
    fn numerical_jacobian_at_hover_equals_eq_3_2() {
        let p = Params::hummingbird().vehicle;
        let (a, b) = hover_model(&p);
        let h = 1e-6;
        let x0 = PhysState::zeros();
        let u0 = Input::zeros();
        for j in 0..12 {
            let mut xp = x0;
            let mut xm = x0;
            xp[j] += h;
            xm[j] -= h;
            let col = (derivative(&p, &xp, &u0) - derivative(&p, &xm, &u0)) / (2.0 * h);
            for i in 0..12 {
                assert!(
                    (col[i] - a[(i, j)]).abs() < 1e-7,
                    "A[{i},{j}]: {} vs {}",
                    col[i],
                    a[(i, j)]
                );
            }
        }
        for j in 0..4 {
            let mut up = u0;
            let mut um = u0;
            up[j] += h;
            um[j] -= h;
            let col = (derivative(&p, &x0, &up) - derivative(&p, &x0, &um)) / (2.0 * h);
            for i in 0..12 {
                assert!(
                    (col[i] - b[(i, j)]).abs() < 1e-5,
                    "B[{i},{j}]: {} vs {}",
                    col[i],
                    b[(i, j)]
                );
            }
        }
    }

    #[test]
    fn augmentation_integrates_position() {
        let p = Params::hummingbird().vehicle;
        let (aa, bb) = augmented_model(&p);
        assert_eq!(aa[(12, 0)], 1.0);
        assert_eq!(aa[(14, 2)], 1.0);
        assert_eq!(aa.fixed_view::<3, 15>(12, 0).sum(), 3.0);
        assert_eq!(bb.fixed_view::<3, 4>(12, 0).norm(), 0.0);
    }
}
