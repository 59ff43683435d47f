//! The enumerated parameters: PX4's failsafe actions and the project's
//! mission execution mode, each with the integer its parameter carries.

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

    /// The PX4 `NAV_DLL_ACT` integer (6 for [`Self::Disarm`]).
    pub fn px4(self) -> i32 {
        match self {
            Self::Disabled => 0,
            Self::Hold => 1,
            Self::ReturnToLaunch => 2,
            Self::Land => 3,
            Self::Disarm => 6,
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

    /// The PX4 `GF_ACTION` integer.
    pub fn px4(self) -> i32 {
        match self {
            Self::None => 0,
            Self::Warning => 1,
            Self::Hold => 2,
            Self::ReturnToLaunch => 3,
            Self::Terminate => 4,
            Self::Land => 5,
        }
    }
}

/// How MISSION mode flies the mission's waypoints (`CPS_MIS_MODE`: PX4's
/// reach, the thesis' timed waypoints of 3.6.2 and its Chapter 5 trajectory). Items other than NAV_WAYPOINT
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

/// What to do when offboard setpoints stop for `COM_OF_LOSS_T` (PX4
/// `COM_OBL_RC_ACT`). PX4's position, altitude and manual fallbacks need RC
/// sticks, which a SITL vehicle without RC does not have; each holds where
/// the vehicle is, as PX4's Position mode does with centred sticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum OffboardLossAction {
    /// 0 position, 1 altitude, 2 manual, 5 hold: hold position.
    Hold,
    /// 3: return to launch.
    ReturnToLaunch,
    /// 4: land where the vehicle is.
    Land,
    /// 6 terminate, 7 disarm: motors off.
    Disarm,
}

impl OffboardLossAction {
    /// From the PX4 `COM_OBL_RC_ACT` integer, with the integer it is kept
    /// as; `None` for values PX4 does not define.
    pub fn from_px4(v: i32) -> Option<(Self, i32)> {
        let a = match v {
            0 | 1 | 2 | 5 => Self::Hold,
            3 => Self::ReturnToLaunch,
            4 => Self::Land,
            6 | 7 => Self::Disarm,
            _ => return None,
        };
        Some((a, v))
    }
}
