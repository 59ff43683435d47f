//! Autopilot parameters. Where PX4 has the parameter, the field carries PX4's
//! name and meaning; the default is PX4's unless the doc comment says why it
//! differs (the Hummingbird is a 0.5 kg vehicle flying 2-10 m legs, and its
//! thesis LQR tips over for position steps beyond about 2 m).

use serde::Serialize;

/// What to do when the ground-station data link is lost (PX4 `NAV_DLL_ACT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LinkLossAction {
    /// 0: no action (PX4's default).
    Disabled,
    /// 1: hold position.
    Hold,
    /// 2: return to launch.
    ReturnToLaunch,
    /// 3: land where the vehicle is.
    Land,
    /// 6: disarm (PX4's "Terminate" 5 is treated the same: motors off).
    Disarm,
}

impl LinkLossAction {
    /// From the PX4 `NAV_DLL_ACT` integer; `None` for values PX4 does not define.
    pub fn from_px4(v: i32) -> Option<Self> {
        match v {
            0 => Some(Self::Disabled),
            1 => Some(Self::Hold),
            2 => Some(Self::ReturnToLaunch),
            3 => Some(Self::Land),
            5 | 6 => Some(Self::Disarm),
            _ => None,
        }
    }
}

/// What to do on a geofence breach (PX4 `GF_ACTION`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FenceAction {
    /// 0: none.
    None,
    /// 1: warning only (an event, no mode change).
    Warning,
    /// 2: hold position (PX4's default).
    Hold,
    /// 3: return to launch.
    ReturnToLaunch,
    /// 4: terminate (motors off).
    Terminate,
    /// 5: land.
    Land,
}

impl FenceAction {
    /// From the PX4 `GF_ACTION` integer; `None` for values PX4 does not define.
    pub fn from_px4(v: i32) -> Option<Self> {
        match v {
            0 => Some(Self::None),
            1 => Some(Self::Warning),
            2 => Some(Self::Hold),
            3 => Some(Self::ReturnToLaunch),
            4 => Some(Self::Terminate),
            5 => Some(Self::Land),
            _ => None,
        }
    }
}

/// How MISSION mode flies the mission's waypoints (`CPS_MIS_MODE`, the
/// reference modes of DESIGN.md section 3). Items other than NAV_WAYPOINT
/// (take-off, land, RTL, delay, DO items) behave the same in every mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MissionExecution {
    /// 0: PX4's behaviour: the moving reference flies to each waypoint, which
    /// is reached inside its acceptance radius once its hold time is over.
    Reach,
    /// 1: the thesis's time-switched waypoints (3.6.2): each waypoint is the
    /// target for a fixed leg time, reached or not; the moving reference
    /// carries the reference there (module docs of `machine`).
    Timed,
    /// 2: the Chapter 5 LSPB trajectory through consecutive waypoints,
    /// tracked with velocity and acceleration feed-forward.
    Trajectory,
}

impl MissionExecution {
    /// From the `CPS_MIS_MODE` value; `None` for an unknown one.
    pub fn from_param(v: i32) -> Option<Self> {
        match v {
            0 => Some(Self::Reach),
            1 => Some(Self::Timed),
            2 => Some(Self::Trajectory),
            _ => None,
        }
    }

    /// The `CPS_MIS_MODE` value.
    pub fn param(self) -> f32 {
        match self {
            Self::Reach => 0.0,
            Self::Timed => 1.0,
            Self::Trajectory => 2.0,
        }
    }

    /// Lower-case name, as STATUSTEXT and the README print it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reach => "reach",
            Self::Timed => "timed",
            Self::Trajectory => "trajectory",
        }
    }
}

/// Tunables of the autopilot state machine (SI units; heights relative to home).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutopilotParams {
    /// `MIS_TAKEOFF_ALT`, m above home: take-off height when none is given. PX4: 2.5.
    pub mis_takeoff_alt: f64,
    /// `NAV_ACC_RAD`, m: horizontal acceptance radius of a waypoint that sets
    /// none. PX4's default is 10 m (sized for larger vehicles); 1 m here,
    /// since the missions of this project have 2-10 m legs.
    pub nav_acc_rad: f64,
    /// `NAV_MC_ALT_RAD`, m: vertical acceptance of waypoints and take-off. PX4: 0.8.
    pub nav_mc_alt_rad: f64,
    /// `MPC_XY_CRUISE`, m/s: horizontal speed in missions, RTL and repositioning.
    /// PX4: 5; 2 here, which keeps the LQR's tilt moderate on this vehicle.
    pub mpc_xy_cruise: f64,
    /// `MPC_XY_VEL_MAX`, m/s: largest speed `ChangeSpeed` accepts. PX4: 12; 5 here.
    pub mpc_xy_vel_max: f64,
    /// `MPC_Z_VEL_MAX_UP`, m/s: climb speed (take-off, RTL climb). PX4: 3; 1 here.
    pub mpc_z_vel_max_up: f64,
    /// `MPC_Z_VEL_MAX_DN`, m/s: descent speed outside landing. PX4: 1.
    pub mpc_z_vel_max_dn: f64,
    /// `MPC_LAND_SPEED`, m/s: descent speed when landing. PX4: 0.7.
    pub mpc_land_speed: f64,
    /// Acceleration of the moving reference point ("carrot"), m/s^2. PX4's
    /// `MPC_ACC_HOR` is 3; 1 here, for the same reason as the cruise speed.
    /// Also the per-axis acceleration bound of trajectory mode (the `a_max`
    /// of thesis eq. 5.2), well inside the Hummingbird's thrust-derived
    /// bound of 7.85 m/s^2 (`lspb::cube_acceleration_bound`).
    pub carrot_accel: f64,
    /// Largest distance the moving reference may lead the vehicle, m (no PX4
    /// equivalent). Keeps every position error the LQR sees well below the
    /// ~2 m step it still handles, whatever the control rate.
    pub carrot_lead: f64,
    /// `RTL_RETURN_ALT`, m above home: RTL climbs to this height first (or stays
    /// higher). PX4: 60; 5 here.
    pub rtl_return_alt: f64,
    /// `COM_DISARM_LAND`, s: auto-disarm this long after touchdown (<= 0: never). PX4: 2.
    pub com_disarm_land: f64,
    /// `COM_DISARM_PRFLT`, s: auto-disarm this long after arming if the vehicle
    /// never takes off (<= 0: never). PX4: 10.
    pub com_disarm_prflt: f64,
    /// `COM_DL_LOSS_T`, s: the data link counts as lost after this long
    /// without a ground-station heartbeat. PX4: 10.
    pub com_dl_loss_t: f64,
    /// `NAV_DLL_ACT`: action on data-link loss. PX4's default is Disabled; RTL
    /// here, because the project's issue asks for the failsafe to act.
    pub nav_dll_act: LinkLossAction,
    /// `COM_OF_LOSS_T`, s: Offboard needs a setpoint younger than this to be
    /// entered, and falls back to Hold when setpoints stop. PX4: 1.
    pub com_of_loss_t: f64,
    /// `GF_MAX_HOR_DIST`, m: geofence radius around home (<= 0: off). PX4: 0.
    pub gf_max_hor_dist: f64,
    /// `GF_MAX_VER_DIST`, m: geofence ceiling above home (<= 0: off). PX4: 0.
    pub gf_max_ver_dist: f64,
    /// `GF_ACTION`: action on a fence breach. PX4: Hold.
    pub gf_action: FenceAction,
    /// `FD_FAIL_R` / `FD_FAIL_P` combined, rad: tilt beyond which an armed,
    /// airborne vehicle counts as crashed (motors off). PX4: 60 deg.
    pub fd_fail_tilt: f64,
    /// Vertical deceleration, m/s^2, between two control instants that counts
    /// as a ground impact (only while descending faster than 1 m/s). 4 g: the
    /// rotors cannot produce it (at most about 2 g net upward here), the ground can.
    pub fd_impact_decel: f64,
    /// `CPS_RATE_REF`, Hz: control-rate reference at boot (thesis 4.3.2: 30 Hz).
    pub cps_rate_ref: f64,
    /// `CPS_FIXED_RATE`: at boot, run the fixed-rate DLQR at `cps_rate_ref`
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

impl Default for AutopilotParams {
    fn default() -> Self {
        AutopilotParams {
            mis_takeoff_alt: 2.5,
            nav_acc_rad: 1.0,
            nav_mc_alt_rad: 0.8,
            mpc_xy_cruise: 2.0,
            mpc_xy_vel_max: 5.0,
            mpc_z_vel_max_up: 1.0,
            mpc_z_vel_max_dn: 1.0,
            mpc_land_speed: 0.7,
            carrot_accel: 1.0,
            carrot_lead: 1.0,
            rtl_return_alt: 5.0,
            com_disarm_land: 2.0,
            com_disarm_prflt: 10.0,
            com_dl_loss_t: 10.0,
            nav_dll_act: LinkLossAction::ReturnToLaunch,
            com_of_loss_t: 1.0,
            gf_max_hor_dist: 0.0,
            gf_max_ver_dist: 0.0,
            gf_action: FenceAction::Hold,
            fd_fail_tilt: 60f64.to_radians(),
            fd_impact_decel: 4.0 * 9.80665,
            cps_rate_ref: 30.0,
            cps_fixed_rate: false,
            cps_rate_min: 1.0,
            cps_rate_max: 1000.0,
            cps_mis_mode: MissionExecution::Reach,
        }
    }
}

impl AutopilotParams {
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
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("MIS_TAKEOFF_ALT", self.mis_takeoff_alt),
            ("NAV_ACC_RAD", self.nav_acc_rad),
            ("NAV_MC_ALT_RAD", self.nav_mc_alt_rad),
            ("MPC_XY_CRUISE", self.mpc_xy_cruise),
            ("MPC_XY_VEL_MAX", self.mpc_xy_vel_max),
            ("MPC_Z_VEL_MAX_UP", self.mpc_z_vel_max_up),
            ("MPC_Z_VEL_MAX_DN", self.mpc_z_vel_max_dn),
            ("MPC_LAND_SPEED", self.mpc_land_speed),
            ("carrot_accel", self.carrot_accel),
            ("carrot_lead", self.carrot_lead),
            ("COM_DL_LOSS_T", self.com_dl_loss_t),
            ("COM_OF_LOSS_T", self.com_of_loss_t),
            ("FD_FAIL_TILT", self.fd_fail_tilt),
            ("fd_impact_decel", self.fd_impact_decel),
            ("CPS_RATE_MIN", self.cps_rate_min),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v}: must be finite and positive"));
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
                return Err(format!("{name} = {v}: must be finite"));
            }
        }
        if self.cps_rate_max < self.cps_rate_min {
            return Err(format!(
                "CPS_RATE_MAX = {} is below CPS_RATE_MIN = {}",
                self.cps_rate_max, self.cps_rate_min
            ));
        }
        if !(self.cps_rate_min..=self.cps_rate_max).contains(&self.cps_rate_ref) {
            return Err(format!(
                "CPS_RATE_REF = {} Hz is outside [{}, {}] Hz",
                self.cps_rate_ref, self.cps_rate_min, self.cps_rate_max
            ));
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
        assert!(p.validate().unwrap_err().contains("MPC_XY_CRUISE"));
        let p = AutopilotParams {
            cps_rate_ref: 5000.0,
            ..Default::default()
        };
        assert!(p.validate().unwrap_err().contains("CPS_RATE_REF"));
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
