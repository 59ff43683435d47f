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
/// system_status as PX4's `streams/HEARTBEAT.hpp` sets it: ACTIVE armed,
/// CRITICAL armed in a failsafe, STANDBY disarmed, and FLIGHT_TERMINATION
/// over all of these once the flight was terminated (PX4: `lockdown` or
/// NAVIGATION_STATE_TERMINATION, which last until a reboot), armed or not.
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
    let status = match (s.terminated, s.armed, s.failsafe) {
        (true, _, _) => MavState::MAV_STATE_FLIGHT_TERMINATION,
        (false, true, true) => MavState::MAV_STATE_CRITICAL,
        (false, true, false) => MavState::MAV_STATE_ACTIVE,
        (false, false, _) => MavState::MAV_STATE_STANDBY,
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
    use super::super::Battery;
    use super::*;
    use crate::autopilot::LandedState;
    use crate::mavlink::frames::GeoOrigin;
    use crate::model::Vec3;

    fn at_rest(armed: bool, failsafe: bool, terminated: bool) -> Snapshot {
        Snapshot {
            t: 1.0,
            position: Vec3::zeros(),
            velocity: Vec3::zeros(),
            euler: (0.0, 0.0, 0.0),
            euler_rates: (0.0, 0.0, 0.0),
            origin: GeoOrigin::PX4_DEFAULT,
            home: Vec3::zeros(),
            armed,
            mode: FlightMode::Hold,
            landed: LandedState::OnGround,
            failsafe,
            terminated,
            battery: Battery::full_3s_2200(),
            rate_hz: 50.0,
            rate_ref_hz: 50.0,
            utilisation: 0.0,
            throttle: 0.0,
            sysid: 1,
            setpoint: None,
        }
    }

    #[test]
    fn system_status_follows_px4_heartbeat_stream() {
        // PX4 streams/HEARTBEAT.hpp: the arming state picks STANDBY /
        // ACTIVE / CRITICAL (failsafe), and a termination overrides it.
        let status =
            |armed, failsafe, terminated| match heartbeat(&at_rest(armed, failsafe, terminated)) {
                MavMessage::HEARTBEAT(h) => h.system_status,
                other => panic!("{other:?}"),
            };
        use MavState::*;
        assert_eq!(status(false, false, false), MAV_STATE_STANDBY);
        assert_eq!(status(false, true, false), MAV_STATE_STANDBY);
        assert_eq!(status(true, false, false), MAV_STATE_ACTIVE);
        assert_eq!(status(true, true, false), MAV_STATE_CRITICAL);
        // Terminated: while still armed (the lockdown before
        // COM_KILL_DISARM) and after the disarm, failsafe or not.
        for (armed, failsafe) in [(true, false), (true, true), (false, false), (false, true)] {
            assert_eq!(
                status(armed, failsafe, true),
                MAV_STATE_FLIGHT_TERMINATION,
                "armed {armed} failsafe {failsafe}"
            );
        }
    }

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
