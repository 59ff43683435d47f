//! POSITION from the sticks in closed loop with the plant, as MAVSDK's
//! ManualControl example flies it: random stick inputs every 0.1 s, then full
//! forward stick. A fast yaw turn must not lift the vehicle (the allocation
//! mixes yaw last, as PX4's does), and nothing the sticks ask may tilt it
//! beyond what the acceleration limits need.

use crate::autopilot_scenarios::Rig;
use coreg::autopilot::*;
use coreg::model::{idx, tilt};

/// A stick sample as MAVSDK's `set_manual_control_input(x, y, z, r)` takes
/// it: forward, right, throttle 0..1 (0.5 centred), clockwise yaw.
fn sticks(forward: f64, right: f64, throttle: f64, yaw: f64) -> Command {
    Command::ManualControl(ManualInput {
        pitch: forward,
        roll: right,
        throttle: throttle * 2.0 - 1.0,
        yaw,
    })
}

/// The inputs of the MAVSDK manual-control test (`MANUAL_INPUTS` in
/// `tests/python/test_mavsdk_native.py`).
const INPUTS: [[f64; 4]; 9] = [
    [0.0, 0.0, 0.5, 0.0],
    [-1.0, 0.0, 0.5, 0.0],
    [1.0, 0.0, 0.5, 0.0],
    [0.0, -1.0, 0.5, 0.0],
    [0.0, 1.0, 0.5, 0.0],
    [0.0, 0.0, 0.5, -1.0],
    [0.0, 0.0, 0.5, 1.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
];

/// The first 100 choices of `random.choice(MANUAL_INPUTS)` after
/// `random.seed(7)` (CPython 3.11), as that test draws them.
const SEQUENCE: [usize; 100] = [
    5, 2, 6, 0, 1, 8, 1, 5, 0, 8, 3, 0, 1, 6, 6, 1, 3, 1, 8, 6, 0, 1, 3, 0, 6, 0, 3, 0, 8, 2, 4, 6,
    2, 8, 1, 4, 8, 2, 1, 3, 5, 1, 8, 1, 0, 3, 7, 8, 6, 5, 7, 7, 5, 4, 3, 2, 3, 1, 4, 8, 7, 5, 7, 4,
    1, 1, 8, 6, 2, 5, 2, 7, 6, 0, 1, 8, 5, 5, 5, 7, 7, 1, 1, 4, 7, 1, 0, 4, 7, 4, 6, 5, 0, 7, 5, 2,
    1, 7, 0, 3,
];

/// Hovering at the take-off altitude in POSITION.
fn in_position(rig: Rig) -> Rig {
    let mut rig = rig;
    rig.cmd(sticks(0.0, 0.0, 0.5, 0.0)).unwrap();
    rig.take_off_to(None, 20.0);
    rig.run_for(2.0);
    rig.cmd(sticks(0.0, 0.0, 0.5, 0.0)).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Position)).unwrap();
    assert_eq!(rig.ap.mode(), FlightMode::Position);
    rig
}

/// Send `input` and fly 0.1 s; the largest tilt (deg) and climb rate (m/s)
/// seen meanwhile.
fn hold_for_a_tenth(rig: &mut Rig, input: [f64; 4]) -> (f64, f64) {
    rig.cmd(sticks(input[0], input[1], input[2], input[3]))
        .unwrap();
    let end = rig.t() + 0.1;
    let (mut tilt_max, mut climb_max) = (0.0f64, 0.0f64);
    while rig.t() < end - 1e-9 {
        rig.step();
        let x = rig.sim.state();
        tilt_max = tilt_max.max(tilt(x).to_degrees());
        climb_max = climb_max.max(x[idx::VZ]);
    }
    (tilt_max, climb_max)
}

#[test]
fn a_fast_stick_turn_holds_the_altitude() {
    // Full yaw stick (150 deg/s) in 0.1 s bursts, alternating, throttle
    // centred: the altitude holds.
    let mut rig = in_position(Rig::new(Default::default()));
    let z0 = rig.pos().z;
    let mut climb: f64 = 0.0;
    for k in 0..30 {
        let yaw = if k % 2 == 0 { 1.0 } else { -1.0 };
        climb = climb.max(hold_for_a_tenth(&mut rig, [0.0, 0.0, 0.5, yaw]).1);
    }
    let dz = rig.pos().z - z0;
    assert!(climb < 0.3, "climbed at {climb:.2} m/s while turning");
    assert!(dz.abs() < 0.2, "altitude moved {dz:.2} m");
}

#[test]
fn the_mavsdk_example_sticks_never_tilt_past_the_acceleration_limit() {
    // The random phase of every length the example's 10 s can give (95 to
    // 100 inputs, by how long each round trip takes), then 3 s of full
    // forward stick: with MPC_ACC_HOR 2 m/s^2 (12 deg) and the vertical
    // limits the tilt stays near 15 deg. Mixing yaw before the collective
    // (the rotor mode) climbs during the turns, and the thrust cut that
    // stops the climb takes the attitude torque: 45-56 deg.
    for coregulated in [false, true] {
        for n in 94..=100 {
            let rig = Rig::new(Default::default());
            let mut rig = in_position(if coregulated {
                rig.coregulated(30.0)
            } else {
                rig
            });
            let mut worst: f64 = 0.0;
            for &i in &SEQUENCE[..n] {
                worst = worst.max(hold_for_a_tenth(&mut rig, INPUTS[i]).0);
            }
            let p0 = rig.pos();
            for _ in 0..30 {
                worst = worst.max(hold_for_a_tenth(&mut rig, [1.0, 0.0, 0.5, 0.0]).0);
            }
            let moved = (rig.pos() - p0).xy().norm();
            assert!(
                worst < 20.0,
                "co-regulated {coregulated}, {n} inputs: tilted {worst:.1} deg"
            );
            assert!(moved > 5.0, "full forward stick for 3 s moved {moved:.1} m");
        }
    }
}
