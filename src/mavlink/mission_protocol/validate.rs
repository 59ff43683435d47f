//! Validation of uploaded items, one at a time as they arrive
//! ([`validate_item`]) and of a whole plan before it replaces the stored one
//! ([`validate_plan`]), each error with the specific MAV_MISSION_RESULT.

use super::super::dialect::{MavMissionResult, MavMissionType};
use super::action::{parse_control_rate, ControlRateError};
use super::catalog::{self, Placement};
use super::items::{is_global, is_local};
use super::{cmd, frame, MissionItem};

fn nan_or(v: f32, ok: impl Fn(f32) -> bool) -> bool {
    v.is_nan() || (v.is_finite() && ok(v))
}

pub(super) fn is_integer(v: f32) -> bool {
    v.is_finite() && v.fract() == 0.0
}

/// Largest |coordinate| accepted in a local frame, m (1000 km): anything
/// larger is a unit error, not a mission.
const MAX_LOCAL_M: f64 = 1.0e6;
/// Largest |altitude| accepted, m.
const MAX_ALT_M: f32 = 1.0e5;
/// Largest speed accepted in DO_CHANGE_SPEED, m/s.
const MAX_SPEED_M_S: f32 = 100.0;

/// Validate one item of a plan of `count` items; `Err` carries the specific
/// MAV_MISSION_RESULT and a human-readable reason (for STATUSTEXT).
///
/// Rules: a command must be in [`catalog::CATALOG`] for the item's mission
/// type (others: UNSUPPORTED, as PX4 answers); position items need a global
/// or local frame, the others accept any of frames 0..=6 and ignore x/y; NaN
/// in a parameter the command uses means "keep current / default";
/// infinities, negative times or radii, out-of-range latitude/longitude
/// (INVALID_PARAM5_X / INVALID_PARAM6_Y) and non-finite altitudes
/// (INVALID_PARAM7) are refused.
// One arm per command, each listing its checks in order: turning the
// single-check arms into match guards would make them read differently from
// the multi-check ones and send a failed guard to the catch-all arm.
#[allow(clippy::collapsible_match)]
pub fn validate_item(it: &MissionItem, count: u16) -> Result<(), (MavMissionResult, String)> {
    use MavMissionResult as R;
    let c = it.command;
    let bad = |r: R, what: &str| Err((r, format!("item {} (cmd {}): {}", it.seq, c, what)));
    let Some(plan) = plan_type(it.mission_type) else {
        return bad(
            R::MAV_MISSION_UNSUPPORTED,
            "mission_type must be MISSION, FENCE or RALLY",
        );
    };
    if it.frame > frame::GLOBAL_RELATIVE_ALT_INT {
        return bad(R::MAV_MISSION_UNSUPPORTED_FRAME, "frame not supported");
    }
    let Some(entry) = catalog::lookup(c) else {
        return bad(R::MAV_MISSION_UNSUPPORTED, "command not supported");
    };
    if entry.plan != plan {
        return bad(
            R::MAV_MISSION_UNSUPPORTED,
            &format!(
                "command belongs in a {} plan, not {}",
                plan_name(entry.plan),
                plan_name(plan)
            ),
        );
    }
    let p = it.params;
    let positional = entry.placement == Placement::Position;
    match c {
        cmd::NAV_WAYPOINT => {
            if !nan_or(p[0], |v| v >= 0.0) {
                return bad(R::MAV_MISSION_INVALID_PARAM1, "hold time must be >= 0 s");
            }
            if !nan_or(p[1], |v| v >= 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM2,
                    "acceptance radius must be >= 0 m",
                );
            }
            if !nan_or(p[3], |_| true) {
                return bad(R::MAV_MISSION_INVALID_PARAM4, "yaw must be finite or NaN");
            }
        }
        cmd::NAV_TAKEOFF
        | cmd::NAV_LAND
        | cmd::NAV_VTOL_TAKEOFF
        | cmd::NAV_VTOL_LAND
        | cmd::NAV_LOITER_UNLIM => {
            if !nan_or(p[3], |_| true) {
                return bad(R::MAV_MISSION_INVALID_PARAM4, "yaw must be finite or NaN");
            }
        }
        cmd::NAV_RETURN_TO_LAUNCH => {}
        cmd::NAV_DELAY => {
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "delay must be a finite number of seconds >= 0 (time-of-day delays are not supported)",
                );
            }
        }
        cmd::DO_CHANGE_SPEED => {
            if !nan_or(p[0], |v| is_integer(v) && (0.0..=3.0).contains(&v)) {
                return bad(R::MAV_MISSION_INVALID_PARAM1, "speed type must be 0..3");
            }
            if !nan_or(p[1], |v| {
                v == -1.0 || v == -2.0 || (0.0..=MAX_SPEED_M_S).contains(&v)
            }) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM2,
                    "speed must be 0..100 m/s, -1 (no change) or -2 (default)",
                );
            }
        }
        cmd::DO_SET_MISSION_CURRENT => {
            if !nan_or(p[0], |v| {
                v == -1.0 || (is_integer(v) && v >= 0.0 && v < count as f32)
            }) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "target seq must be -1 or an item of this mission",
                );
            }
            if !nan_or(p[1], |v| v == 0.0 || v == 1.0) {
                return bad(R::MAV_MISSION_INVALID_PARAM2, "reset must be 0 or 1");
            }
        }
        cmd::USER_1_CONTROL_RATE => match parse_control_rate(p[0], p[1]) {
            Ok(_) => {}
            Err(e @ ControlRateError::RateOutOfRange(_)) => {
                return bad(R::MAV_MISSION_INVALID_PARAM1, &e.to_string())
            }
            Err(e @ ControlRateError::BadMode(_)) => {
                return bad(R::MAV_MISSION_INVALID_PARAM2, &e.to_string())
            }
        },
        cmd::NAV_LOITER_TIME => {
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "loiter time must be a finite number of seconds >= 0",
                );
            }
        }
        cmd::DO_JUMP => {
            if !(is_integer(p[0]) && p[0] >= 0.0 && p[0] < count as f32) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "jump target must be an item of this mission",
                );
            }
            if !(is_integer(p[1]) && p[1] >= -1.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM2,
                    "repeat count must be an integer >= 0, or -1 (forever)",
                );
            }
        }
        cmd::FENCE_POLYGON_VERTEX_INCLUSION | cmd::FENCE_POLYGON_VERTEX_EXCLUSION => {
            if !(is_integer(p[0]) && p[0] >= 3.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "a polygon needs a vertex count of at least 3",
                );
            }
        }
        cmd::FENCE_CIRCLE_INCLUSION | cmd::FENCE_CIRCLE_EXCLUSION => {
            if !(p[0].is_finite() && p[0] > 0.0) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "circle radius must be a finite number of metres > 0",
                );
            }
        }
        // Stored commands, and the position items with nothing to check
        // beyond their position.
        _ => {}
    }
    if positional {
        if !(is_global(it.frame) || is_local(it.frame)) {
            return bad(
                R::MAV_MISSION_UNSUPPORTED_FRAME,
                "position items need a global or local frame",
            );
        }
        let (x, y) = it.xy_f64();
        if is_global(it.frame) {
            if !(x.is_finite() && (-90.0..=90.0).contains(&x)) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM5_X,
                    "latitude must lie in [-90, 90] deg",
                );
            }
            if !(y.is_finite() && (-180.0..=180.0).contains(&y)) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM6_Y,
                    "longitude must lie in [-180, 180] deg",
                );
            }
        } else {
            if !(x.is_finite() && x.abs() <= MAX_LOCAL_M) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM5_X,
                    "local x must be finite and within 1000 km",
                );
            }
            if !(y.is_finite() && y.abs() <= MAX_LOCAL_M) {
                return bad(
                    R::MAV_MISSION_INVALID_PARAM6_Y,
                    "local y must be finite and within 1000 km",
                );
            }
        }
        // A landing altitude is the ground: NaN ("here") is fine for LAND;
        // fence vertices and circles are 2-D (QGC sends z = 0 or NaN).
        let z_ok = if matches!(
            c,
            cmd::NAV_LAND
                | cmd::NAV_VTOL_LAND
                | cmd::FENCE_POLYGON_VERTEX_INCLUSION
                | cmd::FENCE_POLYGON_VERTEX_EXCLUSION
                | cmd::FENCE_CIRCLE_INCLUSION
                | cmd::FENCE_CIRCLE_EXCLUSION
        ) {
            nan_or(it.z, |v| v.abs() <= MAX_ALT_M)
        } else {
            it.z.is_finite() && it.z.abs() <= MAX_ALT_M
        };
        if !z_ok {
            return bad(
                R::MAV_MISSION_INVALID_PARAM7,
                "altitude must be finite and within 100 km",
            );
        }
    }
    Ok(())
}

/// The plan type of a `mission_type` byte, if one the vehicle keeps.
pub fn plan_type(mission_type: u8) -> Option<MavMissionType> {
    match mission_type {
        0 => Some(MavMissionType::MAV_MISSION_TYPE_MISSION),
        1 => Some(MavMissionType::MAV_MISSION_TYPE_FENCE),
        2 => Some(MavMissionType::MAV_MISSION_TYPE_RALLY),
        _ => None,
    }
}

/// Lower-case name of a plan type, for messages.
pub fn plan_name(t: MavMissionType) -> &'static str {
    match t {
        MavMissionType::MAV_MISSION_TYPE_MISSION => "mission",
        MavMissionType::MAV_MISSION_TYPE_FENCE => "fence",
        MavMissionType::MAV_MISSION_TYPE_RALLY => "rally",
        MavMissionType::MAV_MISSION_TYPE_ALL => "all",
    }
}

/// Checks of a complete plan that no single item can make: each geofence
/// polygon is a run of exactly `param1` consecutive vertices of one kind
/// (inclusion or exclusion), as the fence protocol defines it and PX4's
/// `Geofence::checkPolygons` requires.
pub fn validate_plan(
    items: &[MissionItem],
    plan: MavMissionType,
) -> Result<(), (MavMissionResult, String)> {
    if plan != MavMissionType::MAV_MISSION_TYPE_FENCE {
        return Ok(());
    }
    let mut i = 0;
    while i < items.len() {
        let first = &items[i];
        let is_vertex = matches!(
            first.command,
            cmd::FENCE_POLYGON_VERTEX_INCLUSION | cmd::FENCE_POLYGON_VERTEX_EXCLUSION
        );
        if !is_vertex {
            i += 1;
            continue;
        }
        let n = first.params[0] as usize;
        let run = items[i..]
            .iter()
            .take(n)
            .take_while(|v| v.command == first.command && v.params[0] == first.params[0])
            .count();
        if run < n {
            return Err((
                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                format!(
                    "fence polygon starting at item {} announces {} vertices but has {}",
                    first.seq, n, run
                ),
            ));
        }
        i += n;
    }
    Ok(())
}
