//! Which MAV_CMDs a plan of each mission type may hold, as PX4 accepts them
//! (`MavlinkMissionManager::parse_mavlink_mission_item` in PX4's
//! `mavlink_mission.cpp`), and what this vehicle does with each.
//!
//! PX4 stores every command of its list and returns it on download, whether
//! or not the vehicle can act on it (a camera trigger on a vehicle without a
//! camera is kept, not refused), so that a plan made for a PX4 vehicle
//! uploads unchanged. One table serves validation, the encoder's
//! `MAV_CMD` and the README's list.

use super::super::dialect::{MavCmd, MavMissionType};

/// What a stored command does when the mission reaches it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Effect {
    /// Flown: the autopilot acts on it (waypoints, take-off, land, RTL,
    /// delays, speed, jumps, the control-rate command).
    Flown,
    /// Kept and returned on download, no effect in flight: payload commands
    /// (camera, gimbal, winch, gripper, actuators) and markers this vehicle
    /// does not use (VTOL transition, landing-sequence start, gates).
    Stored,
}

/// Where an item's x/y/z point to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// A position (global or local frame): x/y are latitude/longitude or
    /// local metres, z the altitude.
    Position,
    /// No position: x/y/z are plain params 5-7 (frame MISSION, or any frame
    /// with x/y ignored, as PX4 reads DO items).
    Params,
}

/// One command a plan may hold.
#[derive(Clone, Copy, Debug)]
pub struct CatalogEntry {
    /// The MAV_CMD number.
    pub id: u16,
    /// Its dialect enum, for the encoder.
    pub mav: MavCmd,
    /// The plan type that holds it.
    pub plan: MavMissionType,
    /// Position item or parameters only.
    pub placement: Placement,
    /// What the vehicle does with it.
    pub effect: Effect,
}

const fn entry(
    mav: MavCmd,
    plan: MavMissionType,
    placement: Placement,
    effect: Effect,
) -> CatalogEntry {
    CatalogEntry {
        id: mav as u16,
        mav,
        plan,
        placement,
        effect,
    }
}

use Effect::{Flown, Stored};
use MavCmd as C;
use Placement::{Params, Position};
const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

/// Every command accepted in a plan, with its plan type: PX4's list, plus
/// DO_SET_MISSION_CURRENT and the project's control-rate command
/// (MAV_CMD_USER_1, 31010).
pub const CATALOG: [CatalogEntry; 52] = [
    // Mission, position items.
    entry(C::MAV_CMD_NAV_WAYPOINT, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_LOITER_UNLIM, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_LOITER_TIME, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_LAND, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_TAKEOFF, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_LOITER_TO_ALT, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_VTOL_TAKEOFF, MISSION, Position, Flown),
    entry(C::MAV_CMD_NAV_VTOL_LAND, MISSION, Position, Flown),
    entry(C::MAV_CMD_DO_SET_ROI_LOCATION, MISSION, Position, Stored),
    entry(C::MAV_CMD_NAV_ROI, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_ROI, MISSION, Params, Stored),
    entry(C::MAV_CMD_CONDITION_GATE, MISSION, Position, Stored),
    // Mission, no position.
    entry(C::MAV_CMD_NAV_RETURN_TO_LAUNCH, MISSION, Params, Flown),
    entry(C::MAV_CMD_NAV_DELAY, MISSION, Params, Flown),
    entry(C::MAV_CMD_DO_CHANGE_SPEED, MISSION, Params, Flown),
    entry(C::MAV_CMD_DO_JUMP, MISSION, Params, Flown),
    entry(C::MAV_CMD_DO_SET_MISSION_CURRENT, MISSION, Params, Flown),
    entry(C::MAV_CMD_USER_1, MISSION, Params, Flown),
    entry(C::MAV_CMD_CONDITION_DELAY, MISSION, Params, Stored),
    entry(C::MAV_CMD_CONDITION_DISTANCE, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_HOME, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_LAND_START, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_ROI_NONE, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_WINCH, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_GRIPPER, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_TRIGGER_CONTROL, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_DIGICAM_CONTROL, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_MOUNT_CONFIGURE, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_MOUNT_CONTROL, MISSION, Params, Stored),
    entry(
        C::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        MISSION,
        Params,
        Stored,
    ),
    entry(
        C::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
        MISSION,
        Params,
        Stored,
    ),
    entry(C::MAV_CMD_SET_CAMERA_FOCUS, MISSION, Params, Stored),
    entry(C::MAV_CMD_SET_CAMERA_ZOOM, MISSION, Params, Stored),
    entry(C::MAV_CMD_SET_CAMERA_MODE, MISSION, Params, Stored),
    entry(C::MAV_CMD_SET_CAMERA_SOURCE, MISSION, Params, Stored),
    entry(C::MAV_CMD_IMAGE_START_CAPTURE, MISSION, Params, Stored),
    entry(C::MAV_CMD_IMAGE_STOP_CAPTURE, MISSION, Params, Stored),
    entry(C::MAV_CMD_VIDEO_START_CAPTURE, MISSION, Params, Stored),
    entry(C::MAV_CMD_VIDEO_STOP_CAPTURE, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_CONTROL_VIDEO, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_CAM_TRIGG_DIST, MISSION, Params, Stored),
    entry(
        C::MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL,
        MISSION,
        Params,
        Stored,
    ),
    entry(C::MAV_CMD_OBLIQUE_SURVEY, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_VTOL_TRANSITION, MISSION, Params, Stored),
    entry(C::MAV_CMD_DO_SET_ACTUATOR, MISSION, Params, Stored),
    // Geofence: polygons (param1 = vertex count) and circles (param1 = radius).
    entry(
        C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        FENCE,
        Position,
        Flown,
    ),
    entry(
        C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        FENCE,
        Position,
        Flown,
    ),
    entry(
        C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        FENCE,
        Position,
        Flown,
    ),
    entry(
        C::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
        FENCE,
        Position,
        Flown,
    ),
    entry(C::MAV_CMD_NAV_FENCE_RETURN_POINT, FENCE, Position, Stored),
    // Rally points: where RTL may go instead of home.
    entry(C::MAV_CMD_NAV_RALLY_POINT, RALLY, Position, Flown),
];

/// The catalogue entry of command `id`, if a plan may hold it.
pub fn lookup(id: u16) -> Option<&'static CatalogEntry> {
    CATALOG.iter().find(|e| e.id == id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_match_the_dialect() {
        for (i, a) in CATALOG.iter().enumerate() {
            assert_eq!(a.id as u32, a.mav as u32, "{:?}", a.mav);
            for b in &CATALOG[i + 1..] {
                assert_ne!(a.id, b.id, "{:?} listed twice", a.mav);
            }
        }
    }

    #[test]
    fn the_commands_mavsdk_and_qgc_plans_add_are_accepted() {
        // MAVSDK's Mission plugin adds gimbal configure/pitch-yaw (1001/1000),
        // camera start/stop capture (2000/2001), video (2500/2501) and
        // trigger distance (206); QGC adds DO_SET_ROI_* and DO_JUMP.
        for id in [
            16, 22, 21, 20, 1000, 1001, 2000, 2001, 2500, 2501, 206, 177, 195, 197, 112,
        ] {
            let e = lookup(id).unwrap_or_else(|| panic!("{id} refused"));
            assert_eq!(e.plan, MISSION, "{id}");
        }
        assert_eq!(lookup(5001).unwrap().plan, FENCE);
        assert_eq!(lookup(5100).unwrap().plan, RALLY);
        assert!(lookup(0).is_none());
        assert!(lookup(31011).is_none());
    }
}
