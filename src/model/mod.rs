//! The physical plant: parameters, nonlinear dynamics (thesis eq. 3.1, App. A),
//! the '+' rotor mixer with saturation, rotor power (eq. 4.5) and the linear
//! model about hover (eq. 3.2).

pub mod disturbance;
pub mod dynamics;
pub mod linear;
pub mod params;
pub mod rotors;
pub mod wind;

pub use params::{CyberParams, LqrWeights, Params, ParamsError, VehicleParams};

/// Physical state in thesis order, ENU world frame:
/// `(x, y, z, phi, theta, psi, xdot, ydot, zdot, phidot, thetadot, psidot)`.
/// Positions m, angles rad (ZYX Euler), velocities m/s, Euler-angle rates rad/s.
pub type PhysState = nalgebra::SVector<f64, 12>;

/// Physical input `U_p = (tau_phi, tau_theta, tau_psi, N)`: body torques in N m
/// and the thrust deviation from hover `N` in newtons (total thrust `m g + N`).
pub type Input = nalgebra::SVector<f64, 4>;

/// A point or vector in the ENU world frame, m.
pub type Vec3 = nalgebra::Vector3<f64>;

/// Index of each physical state in [`PhysState`].
pub mod idx {
    pub const X: usize = 0;
    pub const Y: usize = 1;
    pub const Z: usize = 2;
    pub const PHI: usize = 3;
    pub const THETA: usize = 4;
    pub const PSI: usize = 5;
    pub const VX: usize = 6;
    pub const VY: usize = 7;
    pub const VZ: usize = 8;
    pub const PHI_DOT: usize = 9;
    pub const THETA_DOT: usize = 10;
    pub const PSI_DOT: usize = 11;
}

/// The position part of a state.
pub fn position(x: &PhysState) -> Vec3 {
    Vec3::new(x[0], x[1], x[2])
}

/// Angle between the body z axis and the world z axis, rad.
pub fn tilt(x: &PhysState) -> f64 {
    (x[idx::PHI].cos() * x[idx::THETA].cos())
        .clamp(-1.0, 1.0)
        .acos()
}
