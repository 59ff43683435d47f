//! The '+' rotor layout, the mixer between `U_p` and four rotor thrusts, the
//! input saturation modes, and momentum-theory rotor power (thesis eq. 4.5).
//!
//! Rotors in the body frame (FLU): 1 at +x (front), 2 at +y (left),
//! 3 at -x (back), 4 at -y (right). Rotors 1 and 3 turn one way, 2 and 4 the
//! other, so the yaw reaction is `kappa (T1 - T2 + T3 - T4)`.
//! `tau_phi = l (T2 - T4)`, `tau_theta = l (T3 - T1)` (a front rotor pushes the
//! nose up, a negative pitch about FLU y), `m g + N = T1 + T2 + T3 + T4`.

use super::{Input, VehicleParams};
use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

/// Four rotor thrusts (T1..T4), N.
pub type RotorThrusts = Vector4<f64>;

/// How the commanded input is limited before it reaches the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SaturationMode {
    /// No limits: the plant receives whatever the controller asks for.
    None,
    /// Each input channel clipped to its own bound (thesis 3.1.2's reading:
    /// the inputs are independent), see [`ChannelLimits`].
    Channel,
    /// Mix to rotor thrusts, bring them into `[T_min, T_max]` with roll/pitch
    /// priority ([`desaturate`]), mix back (physical; the reproductions'
    /// default, and the mode their measured constants come from).
    Rotor,
    /// As `Rotor`, but yaw mixed last the way PX4's allocator does it
    /// ([`desaturate_yaw_last`]): a yaw torque never raises the collective
    /// thrust (the daemon's, which imitates PX4).
    Px4,
}

/// Rotor thrusts for an input `U_p` (the inverse mixer).
pub fn mix(p: &VehicleParams, u: &Input) -> RotorThrusts {
    let total = p.mass * p.gravity + u[3];
    let l = p.arm_length;
    let k = p.yaw_moment_coefficient;
    let base = total / 4.0;
    let yaw = u[2] / (4.0 * k);
    RotorThrusts::new(
        base - u[1] / (2.0 * l) + yaw,
        base + u[0] / (2.0 * l) - yaw,
        base + u[1] / (2.0 * l) + yaw,
        base - u[0] / (2.0 * l) - yaw,
    )
}

/// Input `U_p` produced by four rotor thrusts (the forward mixer).
pub fn unmix(p: &VehicleParams, t: &RotorThrusts) -> Input {
    let l = p.arm_length;
    let k = p.yaw_moment_coefficient;
    Input::new(
        l * (t[1] - t[3]),
        l * (t[2] - t[0]),
        k * (t[0] - t[1] + t[2] - t[3]),
        t.sum() - p.mass * p.gravity,
    )
}

/// Per-channel bounds for [`SaturationMode::Channel`]: the range each input
/// can take on its own while the others stay at hover, derived from the rotor
/// thrust limits. With `d = min(T_max - T_h, T_h - T_min)` and hover thrust
/// `T_h = m g / 4`: `|tau_phi|, |tau_theta| <= 2 l d`, `|tau_psi| <= 4 kappa d`,
/// `4 T_min - m g <= N <= 4 T_max - m g`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelLimits {
    pub lower: [f64; 4],
    pub upper: [f64; 4],
}

impl ChannelLimits {
    pub fn from_vehicle(p: &VehicleParams) -> Self {
        let weight = p.mass * p.gravity;
        let hover = weight / 4.0;
        let d = (p.rotor_thrust_max - hover).min(hover - p.rotor_thrust_min);
        let tau = 2.0 * p.arm_length * d;
        let yaw = 4.0 * p.yaw_moment_coefficient * d;
        ChannelLimits {
            lower: [-tau, -tau, -yaw, 4.0 * p.rotor_thrust_min - weight],
            upper: [tau, tau, yaw, 4.0 * p.rotor_thrust_max - weight],
        }
    }
}

/// What the actuators did with a commanded input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Input reaching the plant.
    pub applied: Input,
    /// Rotor thrusts producing it, N.
    pub thrusts: RotorThrusts,
    /// Whether any limit was active.
    pub saturated: bool,
}

/// The actuator model: the mixer plus one saturation mode.
#[derive(Debug, Clone)]
pub struct Actuators {
    params: VehicleParams,
    mode: SaturationMode,
    channel: ChannelLimits,
}

impl Actuators {
    pub fn new(params: &VehicleParams, mode: SaturationMode) -> Self {
        Actuators {
            params: params.clone(),
            mode,
            channel: ChannelLimits::from_vehicle(params),
        }
    }

    pub fn mode(&self) -> SaturationMode {
        self.mode
    }

    pub fn channel_limits(&self) -> &ChannelLimits {
        &self.channel
    }

    /// Apply the saturation mode to a commanded input. A non-finite command is
    /// passed through unchanged in mode `none` (the engine reports it as lost
    /// control) and clipped to the limits otherwise.
    pub fn actuate(&self, cmd: &Input) -> Actuation {
        let p = &self.params;
        match self.mode {
            SaturationMode::None => Actuation {
                applied: *cmd,
                thrusts: mix(p, cmd),
                saturated: false,
            },
            SaturationMode::Channel => {
                let mut applied = *cmd;
                let mut saturated = false;
                for i in 0..4 {
                    let v = clip(cmd[i], self.channel.lower[i], self.channel.upper[i]);
                    saturated |= v != cmd[i];
                    applied[i] = v;
                }
                Actuation {
                    applied,
                    thrusts: mix(p, &applied),
                    saturated,
                }
            }
            SaturationMode::Rotor | SaturationMode::Px4 => {
                let thrusts = if self.mode == SaturationMode::Rotor {
                    desaturate(p, cmd)
                } else {
                    desaturate_yaw_last(p, cmd)
                };
                let raw = mix(p, cmd);
                let saturated =
                    (0..4).any(|i| (thrusts[i] - raw[i]).abs() > 1e-12 * (1.0 + raw[i].abs()));
                Actuation {
                    applied: unmix(p, &thrusts),
                    thrusts,
                    saturated,
                }
            }
        }
    }
}

/// What every rotor mode does before desaturating: hover thrust for a
/// non-finite command, the plain mix when it fits the rotor limits, else
/// None.
fn unsaturated(p: &VehicleParams, cmd: &Input) -> Option<RotorThrusts> {
    if !cmd.iter().all(|v| v.is_finite()) {
        return Some(RotorThrusts::repeat(p.mass * p.gravity / 4.0));
    }
    let raw = mix(p, cmd);
    raw.iter()
        .all(|&t| t >= p.rotor_thrust_min && t <= p.rotor_thrust_max)
        .then_some(raw)
}

/// Rotor thrusts inside `[T_min, T_max]` that keep as much of the command as
/// possible, in priority order roll/pitch, then yaw, then collective thrust
/// (as PX4's allocator with full airmode, `MC_AIRMODE` 2, which may raise the
/// collective for yaw too; [`desaturate_yaw_last`] follows `MC_AIRMODE` 1): a
/// naive per-rotor clip would remove the torque differential whenever the
/// collective saturates, and the vehicle would tumble.
///
/// 1. Differential thrusts `d_i = T_i - mean(T)`. If the roll/pitch part alone
///    spans more than `T_max - T_min`, it is scaled down to fit and yaw is
///    dropped; otherwise yaw is scaled down as far as needed to fit.
/// 2. The collective (mean) thrust is moved as little as possible so that every
///    `mean + d_i` lies in the range.
///
/// Non-finite commands give hover thrust on every rotor.
pub fn desaturate(p: &VehicleParams, cmd: &Input) -> RotorThrusts {
    if let Some(t) = unsaturated(p, cmd) {
        return t;
    }
    let (lo, hi) = (p.rotor_thrust_min, p.rotor_thrust_max);
    let collective = (p.mass * p.gravity + cmd[3]) / 4.0;
    let rp = mix(p, &Input::new(cmd[0], cmd[1], 0.0, 0.0)).add_scalar(-p.mass * p.gravity / 4.0);
    let yaw = mix(p, &Input::new(0.0, 0.0, cmd[2], 0.0)).add_scalar(-p.mass * p.gravity / 4.0);
    let span = |d: &RotorThrusts| d.max() - d.min();
    let range = hi - lo;
    let diff = if span(&rp) > range {
        rp * (range / span(&rp))
    } else if span(&(rp + yaw)) > range {
        // Largest yaw share that fits, by bisection on the scale factor.
        let (mut a, mut b) = (0.0, 1.0);
        for _ in 0..50 {
            let m = 0.5 * (a + b);
            if span(&(rp + yaw * m)) <= range {
                a = m;
            } else {
                b = m;
            }
        }
        rp + yaw * a
    } else {
        rp + yaw
    };
    let c_lo = lo - diff.min();
    let c_hi = hi - diff.max();
    let c = collective.clamp(c_lo, c_hi.max(c_lo));
    let mut t = diff.add_scalar(c);
    for v in t.iter_mut() {
        *v = v.clamp(lo, hi);
    }
    t
}

/// Headroom above `T_max` the yaw share may use before the collective is
/// lowered to make room for it, as a fraction of `T_max - T_min` (PX4's
/// `mixYaw`: 15 %, "allow some yaw response at maximum thrust").
const YAW_HEADROOM: f64 = 0.15;

/// Rotor thrusts inside `[T_min, T_max]` in the order of PX4's allocator with
/// roll/pitch airmode (`ControlAllocationSequentialDesaturation::mixAirmodeRP`,
/// `MC_AIRMODE` 1; roll/pitch airmode because the thesis LQR needs its whole
/// attitude torque to stay upright):
///
/// 1. Roll/pitch and the collective as [`desaturate`] brings them in with no
///    yaw: roll/pitch scaled down only if they alone span more than
///    `T_max - T_min`, the collective moved as little as keeps them inside.
/// 2. Yaw added at the largest share of the command (at most all of it) that
///    keeps every rotor above `T_min` and at most [`YAW_HEADROOM`] above
///    `T_max`; then the collective lowered (never raised) until no rotor is
///    above `T_max`.
///
/// A yaw demand thus never lifts the vehicle. [`desaturate`] raises the
/// collective to make room for yaw, and near hover the Hummingbird has only
/// 1.0 N per rotor below it (2.7 N above): the random sticks of MAVSDK's
/// manual-control example climbed at 2 m/s in the turns, and when the
/// controller cut thrust to stop the climb it lost the attitude torque and
/// tilted past 45 deg.
///
/// Non-finite commands give hover thrust on every rotor.
pub fn desaturate_yaw_last(p: &VehicleParams, cmd: &Input) -> RotorThrusts {
    if let Some(t) = unsaturated(p, cmd) {
        return t;
    }
    let (lo, hi) = (p.rotor_thrust_min, p.rotor_thrust_max);
    let hover = p.mass * p.gravity / 4.0;
    let base = desaturate(p, &Input::new(cmd[0], cmd[1], 0.0, cmd[3]));
    let yaw = mix(p, &Input::new(0.0, 0.0, cmd[2], 0.0)).add_scalar(-hover);
    let yaw_hi = hi + YAW_HEADROOM * (hi - lo);
    let mut share: f64 = 1.0;
    for i in 0..4 {
        let room = if yaw[i] > 0.0 {
            yaw_hi - base[i]
        } else {
            lo - base[i]
        };
        if yaw[i] != 0.0 {
            share = share.min((room / yaw[i]).max(0.0));
        }
    }
    let mut t = base + yaw * share;
    let over = t.max() - hi;
    if over > 0.0 {
        t = t.add_scalar(-over);
    }
    for v in t.iter_mut() {
        *v = v.clamp(lo, hi);
    }
    t
}

/// Clip to `[lo, hi]`; NaN goes to the midpoint so that a broken command cannot
/// reach the plant under a limiting mode.
fn clip(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        0.5 * (lo + hi)
    } else {
        v.clamp(lo, hi)
    }
}

/// Momentum-theory power of one rotor, `P = sqrt(T^3 / (2 rho A))`, thesis
/// eq. 4.5, with `A = pi r^2`. Negative thrust (possible only without
/// saturation) is counted by its magnitude.
pub fn rotor_power(p: &VehicleParams, thrust: f64) -> f64 {
    let area = std::f64::consts::PI * p.rotor_radius * p.rotor_radius;
    let t = thrust.abs();
    (t * t * t / (2.0 * p.air_density * area)).sqrt()
}

/// Total propulsion power of four rotors, W.
pub fn propulsion_power(p: &VehicleParams, thrusts: &RotorThrusts) -> f64 {
    thrusts.iter().map(|&t| rotor_power(p, t)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn mixer_round_trip() {
        let p = Params::hummingbird().vehicle;
        let u = Input::new(0.01, -0.02, 0.003, 0.4);
        let back = unmix(&p, &mix(&p, &u));
        assert!((back - u).norm() < 1e-12);
    }

    #[test]
    fn hover_thrust_is_shared_equally() {
        let p = Params::hummingbird().vehicle;
        let t = mix(&p, &Input::zeros());
        for i in 0..4 {
            assert!((t[i] - p.mass * p.gravity / 4.0).abs() < 1e-12);
        }
    }

    #[test]
    fn rotor_mode_respects_rotor_limits() {
        let p = Params::hummingbird().vehicle;
        let a = Actuators::new(&p, SaturationMode::Rotor);
        let out = a.actuate(&Input::new(5.0, -3.0, 1.0, 40.0));
        assert!(out.saturated);
        assert!(out.applied.iter().all(|v| v.is_finite()));
        for i in 0..4 {
            assert!(out.thrusts[i] >= p.rotor_thrust_min - 1e-12);
            assert!(out.thrusts[i] <= p.rotor_thrust_max + 1e-12);
        }
        // Small commands pass untouched.
        let small = Input::new(0.001, 0.001, 0.0001, 0.01);
        let out = a.actuate(&small);
        assert!(!out.saturated && (out.applied - small).norm() < 1e-12);
    }

    #[test]
    fn desaturation_keeps_the_torque_when_the_collective_saturates() {
        let p = Params::hummingbird().vehicle;
        let a = Actuators::new(&p, SaturationMode::Rotor);
        // Full collective plus a modest roll torque: a plain clip would lose
        // the torque; desaturation lowers the collective instead.
        let cmd = Input::new(0.1, 0.0, 0.0, 30.0);
        let out = a.actuate(&cmd);
        assert!(out.saturated);
        assert!((out.applied[0] - 0.1).abs() < 1e-9, "{}", out.applied);
        assert!(out.applied[3] < 30.0);
        // A torque beyond reach is scaled, keeping its sign and direction.
        let cmd = Input::new(5.0, 2.5, 0.0, 0.0);
        let out = a.actuate(&cmd);
        assert!(out.applied[0] > 0.0 && out.applied[1] > 0.0);
        assert!((out.applied[0] / out.applied[1] - 2.0).abs() < 1e-9);
        for i in 0..4 {
            assert!(
                out.thrusts[i] >= p.rotor_thrust_min - 1e-12
                    && out.thrusts[i] <= p.rotor_thrust_max + 1e-12
            );
        }
    }

    #[test]
    fn px4_mode_never_lifts_the_vehicle_for_yaw() {
        let p = Params::hummingbird().vehicle;
        let a = Actuators::new(&p, SaturationMode::Px4);
        let (lo, hi) = (p.rotor_thrust_min, p.rotor_thrust_max);
        let hover = p.mass * p.gravity / 4.0;
        // Hover plus a yaw torque that would need rotors 2 and 4 below T_min:
        // the yaw share stops where they reach it, the collective stays.
        let cmd = Input::new(0.0, 0.0, 0.1, 0.0);
        let out = a.actuate(&cmd);
        assert!(out.saturated);
        assert!(
            out.applied[3].abs() < 1e-12,
            "collective {}",
            out.applied[3]
        );
        let room = hover - lo;
        let want_yaw = 4.0 * p.yaw_moment_coefficient * room;
        assert!((out.applied[2] - want_yaw).abs() < 1e-12, "{}", out.applied);
        assert!((out.thrusts[1] - lo).abs() < 1e-12 && (out.thrusts[3] - lo).abs() < 1e-12);
        // The reproductions' rotor mode buys the yaw with extra thrust.
        let old = Actuators::new(&p, SaturationMode::Rotor).actuate(&cmd);
        assert!(old.applied[3] > 0.1, "{}", old.applied);
        // With a roll torque as well, roll is kept whole and yaw gives way.
        let cmd = Input::new(0.05, 0.0, 0.1, 0.0);
        let out = a.actuate(&cmd);
        assert!((out.applied[0] - 0.05).abs() < 1e-12, "{}", out.applied);
        assert!(out.applied[2] > 0.0 && out.applied[2] < want_yaw);
        assert!(out.applied[3].abs() < 1e-12);
        // At full collective yaw still gets a response, bought by lowering
        // the collective by at most the 15 % headroom.
        let cmd = Input::new(0.0, 0.0, 0.02, 4.0 * (hi - hover));
        let out = a.actuate(&cmd);
        assert!(out.applied[2] > 0.0 && out.applied[3] < cmd[3]);
        assert!(out.thrusts.sum() >= 4.0 * (hi - YAW_HEADROOM * (hi - lo)) - 1e-9);
        // Unsaturated commands pass untouched, like every mode.
        let small = Input::new(0.001, 0.001, 0.0001, 0.01);
        let out = a.actuate(&small);
        assert!(!out.saturated && (out.applied - small).norm() < 1e-12);
        for cmd in [
            Input::new(5.0, -3.0, 1.0, 40.0),
            Input::new(0.0, 0.0, -1.0, -9.0),
        ] {
            let out = a.actuate(&cmd);
            for i in 0..4 {
                assert!(out.thrusts[i] >= lo - 1e-12 && out.thrusts[i] <= hi + 1e-12);
            }
        }
    }

    #[test]
    fn channel_limits_are_reachable_by_the_rotors() {
        let p = Params::hummingbird().vehicle;
        let lim = ChannelLimits::from_vehicle(&p);
        for i in 0..4 {
            for bound in [lim.lower[i], lim.upper[i]] {
                let mut u = Input::zeros();
                u[i] = bound;
                let t = mix(&p, &u);
                for j in 0..4 {
                    assert!(t[j] >= p.rotor_thrust_min - 1e-9 && t[j] <= p.rotor_thrust_max + 1e-9);
                }
            }
        }
    }

    #[test]
    fn hover_power_matches_momentum_theory() {
        let p = Params::hummingbird().vehicle;
        let t = p.mass * p.gravity / 4.0;
        let area = std::f64::consts::PI * p.rotor_radius.powi(2);
        let expected = 4.0 * (t.powi(3) / (2.0 * p.air_density * area)).sqrt();
        let got = propulsion_power(&p, &mix(&p, &Input::zeros()));
        assert!((got - expected).abs() < 1e-12);
    }
}
