//! PX4's custom modes on the wire (PX4 `px4_custom_mode.h`) and the
//! HEARTBEAT that carries them.

use super::super::dialect::*;
use super::Snapshot;
use crate::autopilot::FlightMode;

/// PX4 custom mode (`main << 16 | sub << 24`, PX4 `px4_custom_mode.h`).
pub fn px4_custom_mode(mode: FlightMode) -> u32 {
    let (main, sub): (u32, u32) = match mode {
        FlightMode::Takeoff => (4, 2),
        FlightMode::Hold => (4, 3),
        FlightMode::Mission => (4, 4),
        FlightMode::Rtl => (4, 5),
        FlightMode::Land => (4, 6),
        FlightMode::Offboard => (6, 0),
        FlightMode::Orbit => (3, 1),
        FlightMode::Position => (3, 0),
        FlightMode::Altitude => (2, 0),
    };
    main << 16 | sub << 24
}

/// The flight mode of a PX4 (main, sub) custom mode pair, if supported.
pub fn mode_from_px4(main: u32, sub: u32) -> Option<FlightMode> {
    match (main, sub) {
        (4, 2) => Some(FlightMode::Takeoff),
        (4, 3) => Some(FlightMode::Hold),
        (4, 4) => Some(FlightMode::Mission),
        (4, 5) => Some(FlightMode::Rtl),
        (4, 6) => Some(FlightMode::Land),
        (6, _) => Some(FlightMode::Offboard),
        (3, 1) => Some(FlightMode::Orbit),
        (3, 0) => Some(FlightMode::Position),
        (2, _) => Some(FlightMode::Altitude),
        _ => None,
    }
}

/// HEARTBEAT: quadrotor, PX4, base_mode per PX4's recipe (CUSTOM_MODE_ENABLED
/// always, AUTO|GUIDED|STABILIZE in auto modes, SAFETY_ARMED when armed).
pub fn heartbeat(s: &Snapshot) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if s.mode != FlightMode::Offboard {
        base |= MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    } else {
        base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    }
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = match (s.armed, s.failsafe) {
        (true, true) => MavState::MAV_STATE_CRITICAL,
        (true, false) => MavState::MAV_STATE_ACTIVE,
        _ => MavState::MAV_STATE_STANDBY,
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: px4_custom_mode(s.mode),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_modes_match_px4_table() {
        assert_eq!(px4_custom_mode(FlightMode::Hold), 50593792);
        assert_eq!(px4_custom_mode(FlightMode::Mission), 67371008);
        assert_eq!(px4_custom_mode(FlightMode::Rtl), 84148224);
        assert_eq!(px4_custom_mode(FlightMode::Land), 100925440);
        assert_eq!(px4_custom_mode(FlightMode::Takeoff), 33816576);
        assert_eq!(px4_custom_mode(FlightMode::Offboard), 393216);
        for m in [
            FlightMode::Hold,
            FlightMode::Mission,
            FlightMode::Rtl,
            FlightMode::Land,
            FlightMode::Takeoff,
            FlightMode::Offboard,
            FlightMode::Orbit,
            FlightMode::Position,
            FlightMode::Altitude,
        ] {
            let c = px4_custom_mode(m);
            assert_eq!(mode_from_px4((c >> 16) & 0xff, c >> 24), Some(m));
        }
    }
}
