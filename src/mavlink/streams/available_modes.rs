//! The standard modes protocol as PX4 serves it (PX4 `AVAILABLE_MODES.hpp`,
//! `CURRENT_MODE.hpp`, `lib/modes/standard_modes.hpp`): AVAILABLE_MODES on
//! request (MAV_CMD_REQUEST_MESSAGE 435, param2 = the 1-based index, 0 for
//! all), CURRENT_MODE as a stream, and MAV_CMD_DO_SET_STANDARD_MODE, so that
//! a ground station lists exactly the modes this vehicle offers.

use super::super::dialect::*;
use super::modes::px4_custom_mode;
use super::Snapshot;
use crate::autopilot::FlightMode;
use crate::mavlink::encode_char_array;

/// The modes offered, in PX4's navigation-state order (ALTCTL 1, POSCTL 2,
/// AUTO_MISSION 3, AUTO_LOITER 4, AUTO_RTL 5, OFFBOARD 14, AUTO_TAKEOFF 17,
/// AUTO_LAND 18, ORBIT 21), which is the order PX4 numbers them in.
pub const OFFERED_MODES: [FlightMode; 9] = [
    FlightMode::Altitude,
    FlightMode::Position,
    FlightMode::Mission,
    FlightMode::Hold,
    FlightMode::Rtl,
    FlightMode::Offboard,
    FlightMode::Takeoff,
    FlightMode::Land,
    FlightMode::Orbit,
];

/// The MAVLink standard mode of `mode` (PX4 `getStandardModeFromNavState`
/// for a multicopter); HOLD and OFFBOARD have none and go by name.
pub fn standard_mode(mode: FlightMode) -> MavStandardMode {
    match mode {
        FlightMode::Position => MavStandardMode::MAV_STANDARD_MODE_POSITION_HOLD,
        FlightMode::Altitude => MavStandardMode::MAV_STANDARD_MODE_ALTITUDE_HOLD,
        FlightMode::Orbit => MavStandardMode::MAV_STANDARD_MODE_ORBIT,
        FlightMode::Rtl => MavStandardMode::MAV_STANDARD_MODE_SAFE_RECOVERY,
        FlightMode::Mission => MavStandardMode::MAV_STANDARD_MODE_MISSION,
        FlightMode::Land => MavStandardMode::MAV_STANDARD_MODE_LAND,
        FlightMode::Takeoff => MavStandardMode::MAV_STANDARD_MODE_TAKEOFF,
        FlightMode::Hold | FlightMode::Offboard => MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD,
    }
}

/// The mode MAV_CMD_DO_SET_STANDARD_MODE asks for, if offered.
pub fn mode_of_standard(standard: u32) -> Option<FlightMode> {
    OFFERED_MODES
        .into_iter()
        .find(|m| standard != 0 && standard_mode(*m) as u32 == standard)
}

/// PX4's name of a mode without a standard mode (`mode_util::nav_state_names`).
fn custom_name(mode: FlightMode) -> &'static str {
    match mode {
        FlightMode::Hold => "Hold",
        FlightMode::Offboard => "Offboard",
        _ => "",
    }
}

/// AVAILABLE_MODES for the 1-based `index`, or every mode for 0; empty for
/// an index past the last (PX4 answers nothing then).
pub fn available_modes(index: u8) -> Vec<MavMessage> {
    let n = OFFERED_MODES.len() as u8;
    let one = |i: u8, m: FlightMode| {
        MavMessage::AVAILABLE_MODES(AVAILABLE_MODES_DATA {
            custom_mode: px4_custom_mode(m),
            properties: MavModeProperty::empty(),
            number_modes: n,
            mode_index: i,
            standard_mode: standard_mode(m),
            mode_name: encode_char_array(custom_name(m)),
        })
    };
    match index {
        0 => (1..=n).zip(OFFERED_MODES).map(|(i, m)| one(i, m)).collect(),
        i if i <= n => vec![one(i, OFFERED_MODES[usize::from(i) - 1])],
        _ => Vec::new(),
    }
}

/// CURRENT_MODE: the mode in force; the intended mode is the same (a
/// failsafe's mode change is not told apart here).
pub fn current_mode(s: &Snapshot) -> MavMessage {
    let custom = px4_custom_mode(s.mode);
    MavMessage::CURRENT_MODE(CURRENT_MODE_DATA {
        custom_mode: custom,
        intended_custom_mode: custom,
        standard_mode: standard_mode(s.mode),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::decode_char_array;

    #[test]
    fn every_offered_mode_is_listed_once_with_px4_s_numbering() {
        let all = available_modes(0);
        assert_eq!(all.len(), OFFERED_MODES.len());
        let mut customs = Vec::new();
        for (k, m) in all.iter().enumerate() {
            let MavMessage::AVAILABLE_MODES(d) = m else {
                panic!("{m:?}")
            };
            assert_eq!(usize::from(d.mode_index), k + 1);
            assert_eq!(usize::from(d.number_modes), OFFERED_MODES.len());
            customs.push(d.custom_mode);
            // A standard mode carries no name; the others carry PX4's.
            let name = decode_char_array(&d.mode_name[..]);
            if d.standard_mode == MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD {
                assert!(name == "Hold" || name == "Offboard", "{name}");
            } else {
                assert!(name.is_empty(), "{name}");
            }
        }
        customs.sort_unstable();
        customs.dedup();
        assert_eq!(customs.len(), OFFERED_MODES.len());
        // POSCTL is PX4 main mode 3, RTL is AUTO (4) sub 5.
        assert_eq!(available_modes(2).len(), 1);
        assert!(matches!(&available_modes(2)[0],
            MavMessage::AVAILABLE_MODES(d) if d.custom_mode == 3 << 16));
        assert!(available_modes(10).is_empty());
    }

    #[test]
    fn standard_modes_map_both_ways() {
        for m in OFFERED_MODES {
            let s = standard_mode(m) as u32;
            if s != 0 {
                assert_eq!(mode_of_standard(s), Some(m));
            }
        }
        assert_eq!(mode_of_standard(0), None);
        // CRUISE (3) is a fixed-wing mode: not offered.
        assert_eq!(mode_of_standard(3), None);
    }
}
