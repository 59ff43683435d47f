//! Nonlinear 6-DOF quadrotor dynamics, thesis eq. 3.1 / App. A.
//!
//! Translational (world frame, ENU): `m a = R(phi,theta,psi) e3 (m g + N) - D v - m g e3`
//! with linear drag `D = diag(Dx, Dy, Dz)` on the world-frame velocity (eq. A.7).
//! Rotational (body frame, FLU): `I w' = tau - w x I w` (eq. A.3, A.6).
//!
//! Attitude is ZYX Tait-Bryan, `R = Rz(psi) Ry(theta) Rx(phi)` (body to world).
//! The thesis's eq. A.4 for the body rates is not consistent with A.1; we use
//! the standard ZYX kinematics:
//! `p = phidot - sin(theta) psidot`,
//! `q = cos(phi) thetadot + sin(phi) cos(theta) psidot`,
//! `r = -sin(phi) thetadot + cos(phi) cos(theta) psidot`,
//! and obtain the Euler-angle accelerations by differentiating that map.
//! At hover this reduces exactly to the linear model of eq. 3.2.
//!
//! In moving air ([`derivative_with`]) the drag acts on the velocity relative
//! to the air, `-D (v - v_wind)`, and external forces (world frame) and
//! torques (body frame) are added: `m a = ... - D (v - v_wind) + F_ext`,
//! `I w' = tau + tau_ext - w x I w`. In still air with no external load the
//! plant takes [`derivative`], the path of the thesis experiments.

use super::{Input, PhysState, Vec3, VehicleParams};

/// What the environment adds to the plant over an interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct External {
    /// Velocity of the air mass, world frame (ENU), m/s.
    pub wind: Vec3,
    /// External force, world frame (ENU), N.
    pub force: Vec3,
    /// External torque, body frame (FLU: roll, pitch, yaw axes), N m.
    pub torque: Vec3,
}

/// Time derivative of the physical state for a held input `u` (thesis eq. 3.1).
pub fn derivative(p: &VehicleParams, x: &PhysState, u: &Input) -> PhysState {
    HeldPlant::new(p, u).derivative(x)
}

/// [`derivative`] in moving air with external loads.
pub fn derivative_with(p: &VehicleParams, x: &PhysState, u: &Input, ext: &External) -> PhysState {
    HeldPlant::with(p, u, ext).derivative(x)
}

/// The plant over one zero-order hold: the vehicle with its input (and in
/// moving air its load) held, with every term of eq. 3.1 that does not
/// depend on the state computed once, not at each of the integrator's
/// evaluations. [`HeldPlant::derivative`] is bit-identical to
/// [`derivative`] / [`derivative_with`]: each constant is the very
/// subexpression they evaluate, in the same order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldPlant {
    /// Total thrust `m g + N`, N.
    thrust: f64,
    /// `1 / m`, 1/kg.
    inv_m: f64,
    /// `D_i / m` per world axis, 1/s.
    drag_m: [f64; 3],
    /// Gravity, m/s^2.
    gravity: f64,
    /// `(I_xx, I_yy, I_zz)`, kg m^2.
    inertia: [f64; 3],
    /// `(I_zz - I_yy, I_xx - I_zz, I_yy - I_xx)`, kg m^2.
    inertia_diff: [f64; 3],
    /// Body torque, input plus external, N m.
    tau: [f64; 3],
    /// In moving air: the air velocity (m/s) and `F_ext / m` (m/s^2).
    air: Option<(Vec3, Vec3)>,
}

impl HeldPlant {
    /// Still air, no external load.
    pub fn new(p: &VehicleParams, u: &Input) -> Self {
        let inv_m = 1.0 / p.mass;
        let [ixx, iyy, izz] = p.inertia;
        HeldPlant {
            thrust: p.mass * p.gravity + u[3],
            inv_m,
            drag_m: [p.drag[0] * inv_m, p.drag[1] * inv_m, p.drag[2] * inv_m],
            gravity: p.gravity,
            inertia: p.inertia,
            inertia_diff: [izz - iyy, ixx - izz, iyy - ixx],
            tau: [u[0], u[1], u[2]],
            air: None,
        }
    }

    /// In moving air with external loads.
    pub fn with(p: &VehicleParams, u: &Input, ext: &External) -> Self {
        let mut h = HeldPlant::new(p, u);
        for i in 0..3 {
            h.tau[i] += ext.torque[i];
        }
        h.air = Some((ext.wind, ext.force * h.inv_m));
        h
    }

    /// Time derivative of the physical state (thesis eq. 3.1).
    #[inline(always)]
    pub fn derivative(&self, x: &PhysState) -> PhysState {
        let (phi, theta, psi) = (x[3], x[4], x[5]);
        let (dphi, dtheta, dpsi) = (x[9], x[10], x[11]);
        let (sf, cf) = sin_cos(phi);
        let (st, ct) = sin_cos(theta);
        let (sp, cp) = sin_cos(psi);

        // Translational: thrust along body z, rotated to world.
        let (thrust, inv_m, dm) = (self.thrust, self.inv_m, self.drag_m);
        let (mut ax, mut ay, mut az);
        match &self.air {
            None => {
                ax = (cp * st * cf + sp * sf) * thrust * inv_m - dm[0] * x[6];
                ay = (sp * st * cf - cp * sf) * thrust * inv_m - dm[1] * x[7];
                az = (ct * cf) * thrust * inv_m - dm[2] * x[8] - self.gravity;
            }
            Some((wind, force_m)) => {
                let (wx, wy, wz) = (x[6] - wind.x, x[7] - wind.y, x[8] - wind.z);
                ax = (cp * st * cf + sp * sf) * thrust * inv_m - dm[0] * wx;
                ay = (sp * st * cf - cp * sf) * thrust * inv_m - dm[1] * wy;
                az = (ct * cf) * thrust * inv_m - dm[2] * wz - self.gravity;
                ax += force_m.x;
                ay += force_m.y;
                az += force_m.z;
            }
        }

        // Body rates from Euler-angle rates (ZYX).
        let wp = dphi - st * dpsi;
        let wq = cf * dtheta + sf * ct * dpsi;
        let wr = -sf * dtheta + cf * ct * dpsi;

        // Euler's equation in the body frame.
        let ([ixx, iyy, izz], d, tau) = (self.inertia, self.inertia_diff, self.tau);
        let dwp = (tau[0] - d[0] * wq * wr) / ixx;
        let dwq = (tau[1] - d[1] * wp * wr) / iyy;
        let dwr = (tau[2] - d[2] * wp * wq) / izz;

        // Differentiate w = W(phi, theta) etadot and solve for etaddot:
        // dw = W etaddot + Wdot etadot.
        // W = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]].
        let wdot_eta = [
            -ct * dtheta * dpsi,
            -sf * dphi * dtheta + (cf * ct * dphi - sf * st * dtheta) * dpsi,
            -cf * dphi * dtheta + (-sf * ct * dphi - cf * st * dtheta) * dpsi,
        ];
        let b = [dwp - wdot_eta[0], dwq - wdot_eta[1], dwr - wdot_eta[2]];
        // W^-1 = [[1, sf tt, cf tt], [0, cf, -sf], [0, sf/ct, cf/ct]].
        let inv_ct = 1.0 / ct;
        let tt = st * inv_ct;
        let ddphi = b[0] + sf * tt * b[1] + cf * tt * b[2];
        let ddtheta = cf * b[1] - sf * b[2];
        let ddpsi = (sf * b[1] + cf * b[2]) * inv_ct;

        PhysState::from([
            x[6], x[7], x[8], dphi, dtheta, dpsi, ax, ay, az, ddphi, ddtheta, ddpsi,
        ])
    }
}

/// Below this magnitude (2^-27) `sin x` rounds to `x` and `cos x` to 1:
/// `x - sin x < x^3 / 6` is under half an ulp of `x`, and `1 - cos x <
/// x^2 / 2 <= 2^-55` under half an ulp of 1 below it.
const SIN_COS_TINY: f64 = 7.450580596923828e-9;

/// `x.sin_cos()`, without the library call for tiny angles (yaw stays
/// below 2^-27 for long stretches of a flight; each derivative evaluation
/// takes three of these). Bit-identical to `x.sin_cos()` for every `x`
/// (tested), since a correctly rounded or faithful `sin`/`cos` returns
/// exactly `(x, 1)` there, and glibc's `sincos` takes this very branch.
#[inline(always)]
fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < SIN_COS_TINY {
        (x, 1.0)
    } else {
        x.sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    /// The formula as it was before the held constants were factored out.
    fn reference(p: &VehicleParams, x: &PhysState, u: &Input, ext: Option<&External>) -> PhysState {
        let (phi, theta, psi) = (x[3], x[4], x[5]);
        let (dphi, dtheta, dpsi) = (x[9], x[10], x[11]);
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();

        // Translational: thrust along body z, rotated to world.
        let thrust = p.mass * p.gravity + u[3];
        let inv_m = 1.0 / p.mass;
        let (mut ax, mut ay, mut az);
        let mut tau = [u[0], u[1], u[2]];
        match ext {
            None => {
                ax = (cp * st * cf + sp * sf) * thrust * inv_m - p.drag[0] * inv_m * x[6];
                ay = (sp * st * cf - cp * sf) * thrust * inv_m - p.drag[1] * inv_m * x[7];
                az = (ct * cf) * thrust * inv_m - p.drag[2] * inv_m * x[8] - p.gravity;
            }
            Some(e) => {
                let (wx, wy, wz) = (x[6] - e.wind.x, x[7] - e.wind.y, x[8] - e.wind.z);
                ax = (cp * st * cf + sp * sf) * thrust * inv_m - p.drag[0] * inv_m * wx;
                ay = (sp * st * cf - cp * sf) * thrust * inv_m - p.drag[1] * inv_m * wy;
                az = (ct * cf) * thrust * inv_m - p.drag[2] * inv_m * wz - p.gravity;
                ax += e.force.x * inv_m;
                ay += e.force.y * inv_m;
                az += e.force.z * inv_m;
                for i in 0..3 {
                    tau[i] += e.torque[i];
                }
            }
        }

        // Body rates from Euler-angle rates (ZYX).
        let wp = dphi - st * dpsi;
        let wq = cf * dtheta + sf * ct * dpsi;
        let wr = -sf * dtheta + cf * ct * dpsi;

        // Euler's equation in the body frame.
        let [ixx, iyy, izz] = p.inertia;
        let dwp = (tau[0] - (izz - iyy) * wq * wr) / ixx;
        let dwq = (tau[1] - (ixx - izz) * wp * wr) / iyy;
        let dwr = (tau[2] - (iyy - ixx) * wp * wq) / izz;

        // Differentiate w = W(phi, theta) etadot and solve for etaddot:
        // dw = W etaddot + Wdot etadot.
        // W = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]].
        let wdot_eta = [
            -ct * dtheta * dpsi,
            -sf * dphi * dtheta + (cf * ct * dphi - sf * st * dtheta) * dpsi,
            -cf * dphi * dtheta + (-sf * ct * dphi - cf * st * dtheta) * dpsi,
        ];
        let b = [dwp - wdot_eta[0], dwq - wdot_eta[1], dwr - wdot_eta[2]];
        // W^-1 = [[1, sf tt, cf tt], [0, cf, -sf], [0, sf/ct, cf/ct]].
        let inv_ct = 1.0 / ct;
        let tt = st * inv_ct;
        let ddphi = b[0] + sf * tt * b[1] + cf * tt * b[2];
        let ddtheta = cf * b[1] - sf * b[2];
        let ddpsi = (sf * b[1] + cf * b[2]) * inv_ct;

        PhysState::from_column_slice(&[
            x[6], x[7], x[8], dphi, dtheta, dpsi, ax, ay, az, ddphi, ddtheta, ddpsi,
        ])
    }

    #[test]
    fn held_plant_is_bit_identical_to_the_plain_formula() {
        let p = Params::hummingbird().vehicle;
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move |scale: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            scale * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let bits = |d: &PhysState| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for i in 0..20_000 {
            let mut x = PhysState::zeros();
            for j in 0..12 {
                // Some angles tiny or exactly zero, as in flight.
                x[j] = match (i % 5, j) {
                    (0, 5) => 0.0,
                    (1, 3..=5) => next(1e-8),
                    _ => next(if (3..6).contains(&j) { 2.5 } else { 8.0 }),
                };
            }
            let u = Input::new(next(0.2), next(0.2), next(0.05), next(6.0));
            let ext = External {
                wind: Vec3::new(next(10.0), next(10.0), next(2.0)),
                force: Vec3::new(next(3.0), next(3.0), next(3.0)),
                torque: Vec3::new(next(0.1), next(0.1), next(0.1)),
            };
            assert_eq!(
                bits(&derivative(&p, &x, &u)),
                bits(&reference(&p, &x, &u, None)),
                "{x}"
            );
            assert_eq!(
                bits(&derivative_with(&p, &x, &u, &ext)),
                bits(&reference(&p, &x, &u, Some(&ext))),
                "{x}"
            );
        }
    }

    #[test]
    fn tiny_angle_sin_cos_is_the_library_s() {
        assert_eq!(SIN_COS_TINY, 2f64.powi(-27));
        let same = |x: f64| {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            s.to_bits() == ls.to_bits()
                && c.to_bits() == lc.to_bits()
                && ls.to_bits() == x.sin().to_bits()
                && lc.to_bits() == x.cos().to_bits()
        };
        let mut x = 2.0 * SIN_COS_TINY;
        while x > 1e-320 {
            let (below, above) = (
                f64::from_bits(x.to_bits() - 1),
                f64::from_bits(x.to_bits() + 1),
            );
            for v in [x, -x, below, -below, above, -above] {
                assert!(same(v), "{v:e}");
            }
            x *= 0.93;
        }
        for v in [0.0, -0.0, 0.1, -0.6, 1.0, 3.0, f64::NAN, f64::INFINITY] {
            let (s, c) = sin_cos(v);
            let (ls, lc) = v.sin_cos();
            assert!(
                s.to_bits() == ls.to_bits() || (s.is_nan() && ls.is_nan()),
                "{v}"
            );
            assert!(
                c.to_bits() == lc.to_bits() || (c.is_nan() && lc.is_nan()),
                "{v}"
            );
        }
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let p = Params::hummingbird().vehicle;
        let d = derivative(&p, &PhysState::zeros(), &Input::zeros());
        assert!(d.norm() < 1e-15, "{d}");
    }

    #[test]
    fn drag_acts_on_the_air_relative_velocity() {
        // Still vehicle in a 3 m/s north wind: pushed north by D_y w / m.
        let p = Params::hummingbird().vehicle;
        let ext = External {
            wind: Vec3::new(0.0, 3.0, 0.0),
            ..External::default()
        };
        let d = derivative_with(&p, &PhysState::zeros(), &Input::zeros(), &ext);
        assert!((d[7] - p.drag[1] * 3.0 / p.mass).abs() < 1e-15, "{d}");
        // Moving with the air: no drag; calm air equals the still-air path.
        let mut x = PhysState::zeros();
        x[7] = 3.0;
        assert!(derivative_with(&p, &x, &Input::zeros(), &ext)[7].abs() < 1e-15);
        let calm = derivative_with(&p, &x, &Input::zeros(), &External::default());
        assert_eq!(calm, derivative(&p, &x, &Input::zeros()));
    }

    #[test]
    fn free_fall_without_thrust() {
        let p = Params::hummingbird().vehicle;
        let u = Input::new(0.0, 0.0, 0.0, -p.mass * p.gravity);
        let d = derivative(&p, &PhysState::zeros(), &u);
        assert!((d[8] + p.gravity).abs() < 1e-12);
    }

    #[test]
    fn pure_yaw_spin_has_constant_rate() {
        // With only psidot non-zero and no torque, w = (0, 0, psidot) is a
        // principal-axis spin: nothing accelerates.
        let p = Params::hummingbird().vehicle;
        let mut x = PhysState::zeros();
        x[11] = 2.0;
        let d = derivative(&p, &x, &Input::zeros());
        assert!(d.fixed_rows::<3>(9).norm() < 1e-12, "{d}");
    }

    #[test]
    fn rotational_kinetic_energy_is_conserved_without_torque() {
        // Torque-free rigid body: 0.5 w^T I w is constant (checked by
        // integrating the Euler-angle form with small RK4 steps).
        let p = Params::hummingbird().vehicle;
        let mut x = PhysState::zeros();
        x[3] = 0.3;
        x[4] = -0.2;
        x[9] = 1.0;
        x[10] = -2.0;
        x[11] = 3.0;
        let energy = |x: &PhysState| {
            let (sf, cf) = x[3].sin_cos();
            let (st, ct) = x[4].sin_cos();
            let w = [
                x[9] - st * x[11],
                cf * x[10] + sf * ct * x[11],
                -sf * x[10] + cf * ct * x[11],
            ];
            0.5 * (p.inertia[0] * w[0] * w[0]
                + p.inertia[1] * w[1] * w[1]
                + p.inertia[2] * w[2] * w[2])
        };
        // Thrust exactly cancels gravity only at hover, so zero the thrust-related
        // translational part by examining rotation only.
        let u = Input::zeros();
        let e0 = energy(&x);
        let h = 1e-4;
        for _ in 0..5000 {
            let k1 = derivative(&p, &x, &u);
            let k2 = derivative(&p, &(x + k1 * (h / 2.0)), &u);
            let k3 = derivative(&p, &(x + k2 * (h / 2.0)), &u);
            let k4 = derivative(&p, &(x + k3 * h), &u);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let e1 = energy(&x);
        assert!(((e1 - e0) / e0).abs() < 1e-8, "{e0} -> {e1}");
    }
}
