//! Autopilot parameters: the struct the state machine reads, and the table
//! ([`table::PARAMS`]) that gives every field its parameter name, type,
//! default, range and unit. Where PX4 has the parameter, the field carries
//! PX4's name and meaning, and the default is PX4's unless its row says why
//! it differs (the Hummingbird is a 0.5 kg vehicle flying 1-10 m legs, and
//! its thesis LQR tips over for position steps beyond about 2 m).

mod actions;
mod rows;
mod rows_manual;
pub mod table;

pub use actions::{FenceAction, LinkLossAction, MissionExecution, OffboardLossAction};
pub use table::{Binding, ParamDef, ParamType, ParamValueError, PARAMS};

use serde::Serialize;

/// A set of autopilot parameters that cannot be flown; the message names
/// the parameter and the bad value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AutopilotParamsError {
    /// A speed, distance, time or limit that must be finite and positive.
    #[error("{name} = {value}: must be finite and positive")]
    NotPositive {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value that must be finite.
    #[error("{name} = {value}: must be finite")]
    NotFinite {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A stick exponential outside [0, 1].
    #[error("{name} = {value}: must lie in [0, 1]")]
    NotFraction {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// `MPC_HOLD_DZ` outside [0, 1): the deadzone divides by `1 - dz`.
    #[error("MPC_HOLD_DZ = {0}: must lie in [0, 1)")]
    HoldDeadzone(f64),
    /// `COM_OBL_RC_ACT` that names no PX4 offboard-loss action.
    #[error("COM_OBL_RC_ACT = {0}: not a PX4 offboard-loss action (0..=7)")]
    OffboardLossAction(i32),
    /// `CPS_RATE_MAX` below `CPS_RATE_MIN`.
    #[error("CPS_RATE_MAX = {max} is below CPS_RATE_MIN = {min}")]
    RateLimits {
        /// `CPS_RATE_MIN`, Hz.
        min: f64,
        /// `CPS_RATE_MAX`, Hz.
        max: f64,
    },
    /// `CPS_RATE_REF` outside the rate limits (thesis 4.1.1 clamps the rate
    /// to them, so the reference must lie between).
    #[error("CPS_RATE_REF = {reference} Hz is outside [{min}, {max}] Hz")]
    RateReference {
        /// `CPS_RATE_REF`, Hz.
        reference: f64,
        /// `CPS_RATE_MIN`, Hz.
        min: f64,
        /// `CPS_RATE_MAX`, Hz.
        max: f64,
    },
}

/// Tunables of the autopilot state machine (SI units; heights relative to
/// home). Each field is bound to one row of [`PARAMS`], which holds its
/// parameter name, default, range and meaning; [`Default`] takes every
/// field from there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutopilotParams {
    /// `MIS_TAKEOFF_ALT`, m: take-off height when none is given.
    pub mis_takeoff_alt: f64,
    /// `NAV_ACC_RAD`, m: horizontal acceptance radius of a waypoint that sets none.
    pub nav_acc_rad: f64,
    /// `NAV_MC_ALT_RAD`, m: vertical acceptance of waypoints and take-off.
    pub nav_mc_alt_rad: f64,
    /// `MPC_XY_CRUISE`, m/s: horizontal speed in missions, RTL and repositioning.
    pub mpc_xy_cruise: f64,
    /// `MPC_XY_VEL_MAX`, m/s: largest speed `ChangeSpeed` accepts.
    pub mpc_xy_vel_max: f64,
    /// `MPC_Z_VEL_MAX_UP`, m/s: climb speed (take-off, RTL climb).
    pub mpc_z_vel_max_up: f64,
    /// `MPC_Z_VEL_MAX_DN`, m/s: descent speed outside landing.
    pub mpc_z_vel_max_dn: f64,
    /// `MPC_LAND_SPEED`, m/s: descent speed when landing.
    pub mpc_land_speed: f64,
    /// `CPS_REF_ACC`, m/s^2: acceleration of the moving reference point
    /// ("carrot"), and the per-axis acceleration bound of trajectory mode
    /// (the `a_max` of thesis eq. 5.2).
    pub carrot_accel: f64,
    /// `CPS_REF_LEAD`, m: largest distance the moving reference may lead the vehicle.
    pub carrot_lead: f64,
    /// `RTL_RETURN_ALT`, m: RTL climbs to this height first (or stays higher).
    pub rtl_return_alt: f64,
    /// `COM_DISARM_LAND`, s: auto-disarm this long after touchdown (<= 0: never).
    pub com_disarm_land: f64,
    /// `COM_DISARM_PRFLT`, s: auto-disarm this long after arming if the
    /// vehicle never takes off (<= 0: never).
    pub com_disarm_prflt: f64,
    /// `COM_DL_LOSS_T`, s: the data link counts as lost after this long
    /// without a ground-station heartbeat.
    pub com_dl_loss_t: f64,
    /// `NAV_DLL_ACT`: action on data-link loss.
    pub nav_dll_act: LinkLossAction,
    /// `COM_OF_LOSS_T`, s: Offboard needs a setpoint younger than this to be
    /// entered, and falls back to Hold when setpoints stop.
    pub com_of_loss_t: f64,
    /// `COM_OBL_RC_ACT` as PX4 numbers it (0..=7), and the action it stands
    /// for ([`OffboardLossAction::from_px4`]).
    pub com_obl_rc_act: i32,
    /// `COM_RC_LOSS_T`, s: POSITION and ALTITUDE need stick input
    /// (MANUAL_CONTROL) younger than this, and take `NAV_RCL_ACT` when it
    /// stops.
    pub com_rc_loss_t: f64,
    /// `NAV_RCL_ACT`: what the loss of stick input does in a manual mode.
    pub nav_rcl_act: LinkLossAction,
    /// `MPC_VEL_MANUAL`, m/s: horizontal speed at full stick in POSITION.
    pub mpc_vel_manual: f64,
    /// `MPC_MAN_Y_MAX`, deg/s: yaw rate at full yaw stick.
    pub mpc_man_y_max: f64,
    /// `MPC_HOLD_DZ`, fraction of full stick: the sticks' deadzone.
    pub mpc_hold_dz: f64,
    /// `MPC_XY_MAN_EXPO`: the pitch/roll curve (0 linear, 1 cubic).
    pub mpc_xy_man_expo: f64,
    /// `MPC_Z_MAN_EXPO`: the throttle curve.
    pub mpc_z_man_expo: f64,
    /// `MPC_YAW_EXPO`: the yaw stick curve.
    pub mpc_yaw_expo: f64,
    /// `MPC_ACC_HOR`, m/s^2: horizontal acceleration toward an offboard
    /// velocity setpoint.
    pub mpc_acc_hor: f64,
    /// `MPC_ACC_UP_MAX`, m/s^2: upward acceleration toward an offboard
    /// velocity setpoint.
    pub mpc_acc_up_max: f64,
    /// `MPC_ACC_DOWN_MAX`, m/s^2: downward acceleration toward an offboard
    /// velocity setpoint.
    pub mpc_acc_down_max: f64,
    /// `MPC_JERK_MAX`, m/s^3: how fast the acceleration toward an offboard
    /// velocity setpoint may change.
    pub mpc_jerk_max: f64,
    /// `MPC_THR_HOVER`, normalised thrust 0..1: the collective thrust that
    /// hovers, by which SET_ATTITUDE_TARGET's thrust is scaled to a specific
    /// thrust (`thrust / MPC_THR_HOVER * g`).
    pub mpc_thr_hover: f64,
    /// `MPC_YAWRAUTO_MAX`, deg/s: how fast the heading turns to a commanded yaw.
    pub mpc_yawrauto_max: f64,
    /// `MC_YAWRATE_MAX`, deg/s: largest commanded yaw rate flown.
    pub mc_yawrate_max: f64,
    /// `MC_ORBIT_RAD_MAX`, m: largest orbit radius accepted.
    pub mc_orbit_rad_max: f64,
    /// `MC_ORBIT_YAW_MOD`: the orbit's yaw behaviour when DO_ORBIT leaves
    /// it unset (0 front to centre, 1 hold initial heading, 2 uncontrolled,
    /// 3 front tangent, 4 RC).
    pub mc_orbit_yaw_mod: i32,
    /// `GF_MAX_HOR_DIST`, m: geofence radius around home (<= 0: off).
    pub gf_max_hor_dist: f64,
    /// `GF_MAX_VER_DIST`, m: geofence ceiling above home (<= 0: off).
    pub gf_max_ver_dist: f64,
    /// `GF_ACTION`: action on a fence breach.
    pub gf_action: FenceAction,
    /// `FD_FAIL_R` (in degrees there), rad: tilt beyond which an armed,
    /// airborne vehicle counts as crashed (motors off).
    pub fd_fail_tilt: f64,
    /// `CPS_FD_IMPACT`, m/s^2: vertical deceleration between two control
    /// instants that counts as a ground impact (only while descending faster
    /// than 1 m/s).
    pub fd_impact_decel: f64,
    /// `CPS_RATE_REF`, Hz: control-rate reference at boot (thesis 4.3.2: 30 Hz).
    pub cps_rate_ref: f64,
    /// `CPS_MODE` = 1: at boot, run the fixed-rate DLQR at `cps_rate_ref`
    /// instead of co-regulation.
    pub cps_fixed_rate: bool,
    /// `CPS_RATE_MIN`, Hz: lowest rate reference accepted.
    pub cps_rate_min: f64,
    /// `CPS_RATE_MAX`, Hz: highest rate reference accepted.
    pub cps_rate_max: f64,
    /// `CPS_MIS_MODE`: how missions fly their waypoints. Latched when a
    /// mission starts (MISSION_START, MISSION mode, a restart or a resume);
    /// a change while one flies applies at its next start.
    pub cps_mis_mode: MissionExecution,
}

impl AutopilotParams {
    /// The orbit yaw behaviour of `MC_ORBIT_YAW_MOD`.
    pub fn orbit_yaw_default(&self) -> crate::autopilot::OrbitYaw {
        use crate::autopilot::OrbitYaw::*;
        match self.mc_orbit_yaw_mod {
            1 => HoldInitial,
            2 => Uncontrolled,
            3 => FrontTangent,
            4 => RcControlled,
            _ => FrontToCenter,
        }
    }

    /// Defaults, with the rate limits and reference of a `[cyber]` section.
    pub fn with_cyber(cyber: &crate::model::CyberParams) -> Self {
        AutopilotParams {
            cps_rate_ref: cyber.rate_ref,
            cps_rate_min: cyber.rate_min,
            cps_rate_max: cyber.rate_max,
            ..Default::default()
        }
    }

    /// Check every value; the error names the parameter and the bad value.
    pub fn validate(&self) -> Result<(), AutopilotParamsError> {
        let positive = [
            ("MIS_TAKEOFF_ALT", self.mis_takeoff_alt),
            ("NAV_ACC_RAD", self.nav_acc_rad),
            ("NAV_MC_ALT_RAD", self.nav_mc_alt_rad),
            ("MPC_XY_CRUISE", self.mpc_xy_cruise),
            ("MPC_XY_VEL_MAX", self.mpc_xy_vel_max),
            ("MPC_Z_VEL_MAX_UP", self.mpc_z_vel_max_up),
            ("MPC_Z_VEL_MAX_DN", self.mpc_z_vel_max_dn),
            ("MPC_LAND_SPEED", self.mpc_land_speed),
            ("CPS_REF_ACC", self.carrot_accel),
            ("CPS_REF_LEAD", self.carrot_lead),
            ("COM_DL_LOSS_T", self.com_dl_loss_t),
            ("COM_OF_LOSS_T", self.com_of_loss_t),
            ("FD_FAIL_R", self.fd_fail_tilt),
            ("CPS_FD_IMPACT", self.fd_impact_decel),
            ("CPS_RATE_MIN", self.cps_rate_min),
            ("MPC_ACC_HOR", self.mpc_acc_hor),
            ("MPC_ACC_UP_MAX", self.mpc_acc_up_max),
            ("MPC_ACC_DOWN_MAX", self.mpc_acc_down_max),
            ("MPC_JERK_MAX", self.mpc_jerk_max),
            ("MPC_THR_HOVER", self.mpc_thr_hover),
            ("MPC_YAWRAUTO_MAX", self.mpc_yawrauto_max),
            ("MC_YAWRATE_MAX", self.mc_yawrate_max),
            ("MC_ORBIT_RAD_MAX", self.mc_orbit_rad_max),
            ("COM_RC_LOSS_T", self.com_rc_loss_t),
            ("MPC_VEL_MANUAL", self.mpc_vel_manual),
            ("MPC_MAN_Y_MAX", self.mpc_man_y_max),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(AutopilotParamsError::NotPositive { name, value: v });
            }
        }
        let finite = [
            ("RTL_RETURN_ALT", self.rtl_return_alt),
            ("COM_DISARM_LAND", self.com_disarm_land),
            ("COM_DISARM_PRFLT", self.com_disarm_prflt),
            ("GF_MAX_HOR_DIST", self.gf_max_hor_dist),
            ("GF_MAX_VER_DIST", self.gf_max_ver_dist),
            ("CPS_RATE_MAX", self.cps_rate_max),
            ("CPS_RATE_REF", self.cps_rate_ref),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return Err(AutopilotParamsError::NotFinite { name, value: v });
            }
        }
        let fractions = [
            ("MPC_XY_MAN_EXPO", self.mpc_xy_man_expo),
            ("MPC_Z_MAN_EXPO", self.mpc_z_man_expo),
            ("MPC_YAW_EXPO", self.mpc_yaw_expo),
        ];
        for (name, v) in fractions {
            if !(0.0..=1.0).contains(&v) {
                return Err(AutopilotParamsError::NotFraction { name, value: v });
            }
        }
        // The deadzone divides by `1 - dz` (`expo_deadzone`).
        if !(0.0..1.0).contains(&self.mpc_hold_dz) {
            return Err(AutopilotParamsError::HoldDeadzone(self.mpc_hold_dz));
        }
        if OffboardLossAction::from_px4(self.com_obl_rc_act).is_none() {
            return Err(AutopilotParamsError::OffboardLossAction(
                self.com_obl_rc_act,
            ));
        }
        if self.cps_rate_max < self.cps_rate_min {
            return Err(AutopilotParamsError::RateLimits {
                min: self.cps_rate_min,
                max: self.cps_rate_max,
            });
        }
        if !(self.cps_rate_min..=self.cps_rate_max).contains(&self.cps_rate_ref) {
            return Err(AutopilotParamsError::RateReference {
                reference: self.cps_rate_ref,
                min: self.cps_rate_min,
                max: self.cps_rate_max,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(AutopilotParams::default().validate(), Ok(()));
        let p = AutopilotParams {
            mpc_xy_cruise: f64::NAN,
            ..Default::default()
        };
        let err = p.validate().unwrap_err();
        assert!(
            matches!(err, AutopilotParamsError::NotPositive { name: "MPC_XY_CRUISE", value } if value.is_nan()),
            "{err}"
        );
        assert!(err.to_string().starts_with("MPC_XY_CRUISE = NaN"), "{err}");
        let p = AutopilotParams {
            cps_rate_ref: 5000.0,
            ..Default::default()
        };
        let err = p.validate().unwrap_err();
        assert!(
            matches!(err, AutopilotParamsError::RateReference { reference, .. } if reference == 5000.0),
            "{err}"
        );
        assert!(err.to_string().contains("CPS_RATE_REF = 5000 Hz"), "{err}");
    }

    #[test]
    fn px4_enums_decode() {
        assert_eq!(
            LinkLossAction::from_px4(2),
            Some(LinkLossAction::ReturnToLaunch)
        );
        assert_eq!(LinkLossAction::from_px4(4), None);
        assert_eq!(FenceAction::from_px4(5), Some(FenceAction::Land));
        assert_eq!(FenceAction::from_px4(9), None);
        for m in [
            MissionExecution::Reach,
            MissionExecution::Timed,
            MissionExecution::Trajectory,
        ] {
            assert_eq!(MissionExecution::from_param(m.param() as i32), Some(m));
        }
        assert_eq!(MissionExecution::from_param(3), None);
    }
}
