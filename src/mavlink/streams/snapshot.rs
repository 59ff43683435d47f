//! What the streams report: a [`Snapshot`] of the vehicle copied out of the
//! flight state once per service pass, with the [`Setpoint`] its controller
//! tracks, and the [`Battery`] drained by the rotors' power.

use super::super::frames::{self, GeoOrigin};
use crate::autopilot::{FlightMode, LandedState};
use crate::model::Vec3;

/// The battery of thesis 2.3: a 3S lithium-polymer pack of 2200 mAh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    /// Capacity, mAh.
    pub capacity_mah: f64,
    /// Charge drawn so far, mAh.
    pub consumed_mah: f64,
    /// Present current, A.
    pub current_a: f64,
}

impl Battery {
    /// A full 3S 2200 mAh pack.
    pub fn full_3s_2200() -> Self {
        Battery {
            capacity_mah: 2200.0,
            consumed_mah: 0.0,
            current_a: 0.0,
        }
    }

    /// Remaining fraction, 0..1.
    pub fn remaining(&self) -> f64 {
        (1.0 - self.consumed_mah / self.capacity_mah).clamp(0.0, 1.0)
    }

    /// Pack voltage, V: a linear open-circuit curve per cell from 4.2 V
    /// (full) to 3.5 V (empty), a simple stand-in for a LiPo discharge curve.
    pub fn voltage(&self) -> f64 {
        3.0 * (3.5 + 0.7 * self.remaining())
    }

    /// Draw `power_w` (propulsion power, the sum of the momentum-theory
    /// rotor powers, thesis eq. 4.5) for `dt` seconds.
    pub fn drain(&mut self, power_w: f64, dt: f64) {
        if !(power_w.is_finite() && dt.is_finite() && dt > 0.0) {
            return;
        }
        let v = self.voltage().max(1.0);
        self.current_a = power_w.max(0.0) / v;
        self.consumed_mah += self.current_a * dt / 3.6;
    }
}

/// What the flight controller tracks over the current hold, in the core's
/// frames (local ENU, FLU body, ZYX Euler angles): the setpoint messages'
/// source (PX4's `vehicle_local_position_setpoint`, `vehicle_attitude_setpoint`
/// and `position_setpoint_triplet.current`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Reference position the controller regulates to, m (the moving
    /// reference point, thesis eq. 3.3's `p_ref`).
    pub position: Vec3,
    /// Reference velocity, m/s.
    pub velocity: Vec3,
    /// Acceleration feed-forward, m/s^2 (zero outside trajectory runs and
    /// offboard velocity setpoints).
    pub acceleration: Vec3,
    /// Start of the current leg, m: the cross-track error's line runs from
    /// here to [`Self::target`].
    pub leg_start: Vec3,
    /// Heading held, rad (ENU: counter-clockwise from east).
    pub yaw: f64,
    /// Yaw rate of the heading held, rad/s (counter-clockwise).
    pub yaw_rate: f64,
    /// Attitude of the controller's reference state: roll, pitch (the
    /// acceleration feed-forward's, level without one) and the heading
    /// held, rad (ENU/FLU ZYX).
    pub attitude: (f64, f64, f64),
    /// Commanded collective thrust over the rotors' largest, 0..1.
    pub thrust: f64,
    /// Where the autopilot is headed (its current target), m; `None`
    /// without one.
    pub target: Option<Vec3>,
}

/// Everything the streams report, in the core's frames (local ENU, FLU
/// body, ZYX Euler angles), copied out of the flight state once per tick.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Time since boot, s: the sim time since the autopilot last booted,
    /// which the messages' time_boot_ms and time_usec carry (a reboot
    /// restarts it at 0, as it restarts PX4's boot clock,
    /// `hrt_absolute_time`).
    pub t: f64,
    /// Position, m (ENU).
    pub position: Vec3,
    /// Velocity, m/s (ENU).
    pub velocity: Vec3,
    /// Roll, pitch, yaw (ENU/FLU), rad.
    pub euler: (f64, f64, f64),
    /// Euler-angle rates, rad/s (used as body rates: small-angle).
    pub euler_rates: (f64, f64, f64),
    /// The local frame's geodetic origin.
    pub origin: GeoOrigin,
    /// Home, local ENU.
    pub home: Vec3,
    pub armed: bool,
    pub mode: FlightMode,
    pub landed: LandedState,
    /// A failsafe is active (HEARTBEAT system_status CRITICAL).
    pub failsafe: bool,
    /// The flight was terminated (MAV_CMD_DO_FLIGHTTERMINATION): HEARTBEAT
    /// system_status FLIGHT_TERMINATION until a reboot.
    pub terminated: bool,
    pub battery: Battery,
    /// Control rate of the last hold, Hz.
    pub rate_hz: f64,
    /// Rate reference, Hz.
    pub rate_ref_hz: f64,
    /// Control-task utilisation: execution time over hold period.
    pub utilisation: f64,
    /// Collective thrust as a fraction of the maximum (VFR_HUD throttle).
    pub throttle: f64,
    /// The vehicle's system id.
    pub sysid: u8,
    /// What the controller tracks; `None` while the motors are off (the
    /// motor gate then applies zero thrust: nothing is tracked).
    pub setpoint: Option<Setpoint>,
}

impl Snapshot {
    pub(super) fn ms(&self) -> u32 {
        (self.t * 1000.0).clamp(0.0, u32::MAX as f64) as u32
    }
    pub(super) fn us(&self) -> u64 {
        (self.t * 1e6).max(0.0) as u64
    }
    pub(super) fn ned_euler(&self) -> (f64, f64, f64) {
        frames::euler_enu_to_ned(self.euler.0, self.euler.1, self.euler.2)
    }
    pub(super) fn body_rates(&self) -> (f64, f64, f64) {
        frames::body_rates_flu_to_frd(self.euler_rates.0, self.euler_rates.1, self.euler_rates.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn battery_drains_with_power() {
        let mut b = Battery::full_3s_2200();
        assert!((b.voltage() - 12.6).abs() < 1e-12);
        // 100 W for one hour from ~12 V draws about 8 Ah: empty.
        for _ in 0..3600 {
            b.drain(100.0, 1.0);
        }
        assert_eq!(b.remaining(), 0.0);
        assert!((b.voltage() - 10.5).abs() < 1e-12);
        b.drain(f64::NAN, 1.0);
    }
}
