//! Closed-loop flights of the offboard setpoints flown as accelerations:
//! an acceleration setpoint alone (lift-off, then integrated into the
//! velocity), and SET_ATTITUDE_TARGET as MAVSDK sends it (an attitude at
//! a thrust, body rates), decoded by the MAVLink layer. The vehicle is the
//! thesis Hummingbird behind the motor gate (LQR with the acceleration
//! feed-forward): the checks are what the plant did, against the
//! kinematics of the demand.

use crate::autopilot_scenarios::{scenario_params, Rig};
use coreg::autopilot::yaw::wrap_pi;
use coreg::autopilot::*;
use coreg::mavlink::dialect::{AttitudeTargetTypemask, SET_ATTITUDE_TARGET_DATA};
use coreg::mavlink::setpoints::attitude_target;
use coreg::model::{idx, Vec3};

fn velocity_of(rig: &Rig) -> Vec3 {
    let x = rig.sim.state();
    Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ])
}

/// Stream `c` at 20 Hz for `seconds`.
fn stream(rig: &mut Rig, c: Command, seconds: f64) {
    let end = rig.t() + seconds;
    while rig.t() < end {
        rig.cmd(c).unwrap();
        rig.run_for(0.05);
    }
}

fn acceleration(a: Vec3) -> Command {
    Command::Offboard(OffboardSetpoint {
        acceleration: Some(a),
        ..OffboardSetpoint::default()
    })
}

/// What MAVSDK's `set_attitude` sends (its `offboard_impl.cpp`): the
/// quaternion of roll, pitch, yaw (degrees, FRD / NED), rates ignored.
fn mavsdk_attitude(roll: f64, pitch: f64, yaw: f64, thrust: f32) -> Command {
    let (sr, cr) = (roll.to_radians() / 2.0).sin_cos();
    let (sp, cp) = (pitch.to_radians() / 2.0).sin_cos();
    let (sy, cy) = (yaw.to_radians() / 2.0).sin_cos();
    let d = SET_ATTITUDE_TARGET_DATA {
        q: [
            (cr * cp * cy + sr * sp * sy) as f32,
            (sr * cp * cy - cr * sp * sy) as f32,
            (cr * sp * cy + sr * cp * sy) as f32,
            (cr * cp * sy - sr * sp * cy) as f32,
        ],
        thrust,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(0b111),
        ..Default::default()
    };
    Command::Offboard(attitude_target(&d).expect("a valid attitude"))
}

/// What MAVSDK's `set_attitude_rate` sends: body rates (deg/s, FRD), the
/// attitude ignored.
fn mavsdk_attitude_rate(roll: f64, pitch: f64, yaw: f64, thrust: f32) -> Command {
    let d = SET_ATTITUDE_TARGET_DATA {
        body_roll_rate: roll.to_radians() as f32,
        body_pitch_rate: pitch.to_radians() as f32,
        body_yaw_rate: yaw.to_radians() as f32,
        thrust,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(0b1000_0000),
        ..Default::default()
    };
    Command::Offboard(attitude_target(&d).expect("valid rates"))
}

/// Armed, taken off to 3 m, holding.
fn hovering() -> Rig {
    let mut rig = Rig::new(scenario_params());
    rig.take_off_to(Some(3.0), 20.0);
    rig.run_for(3.0);
    rig
}

#[test]
fn an_upward_acceleration_lifts_off_and_the_velocity_integrates_it() {
    let mut rig = Rig::new(scenario_params());
    rig.cmd(Command::Arm).unwrap();
    let up = acceleration(Vec3::new(0.0, 0.0, 0.5));
    rig.cmd(up).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    stream(&mut rig, up, 3.0);
    assert_eq!(rig.ap.landed_state(), LandedState::InAir);
    // 0.5 m/s^2 up reaches the 1 m/s climb limit of these parameters in
    // 2 s, and climbs at it after.
    let v = velocity_of(&rig);
    assert!((v.z - 1.0).abs() < 0.15, "climbing at {v}");
    // Down at 0.5 m/s^2 for 2 s: the climb stops.
    stream(&mut rig, acceleration(Vec3::new(0.0, 0.0, -0.5)), 2.0);
    let v = velocity_of(&rig);
    assert!(v.z.abs() < 0.15, "vertical speed {v}");
    // East at 1 m/s^2 for 2 s: 2 m/s less the MPC_JERK_MAX ramp's 1/16 s
    // (0.0625 m/s), and the plant lags the reference a little.
    let z0 = rig.pos().z;
    stream(&mut rig, acceleration(Vec3::new(1.0, 0.0, 0.0)), 2.0);
    let v = velocity_of(&rig);
    assert!((v.x - 1.94).abs() < 0.3, "velocity {v}");
    assert!(v.y.abs() < 0.1 && v.z.abs() < 0.15, "velocity {v}");
    assert!(
        (rig.pos().z - z0).abs() < 0.3,
        "height moved {}",
        rig.pos().z - z0
    );
}

#[test]
fn a_tilted_attitude_flies_toward_the_tilt_and_the_plant_leans_as_asked() {
    let mut rig = hovering();
    // Facing east already (the plant boots at psi = 0, NED yaw 90 deg):
    // nose down 10 deg at hover thrust / cos(10 deg), which holds the
    // height and accelerates east at g tan(10 deg) = 1.729 m/s^2.
    let alpha = 10f64.to_radians();
    let thrust = (0.5 / alpha.cos()) as f32;
    let tilt = mavsdk_attitude(0.0, -10.0, 90.0, thrust);
    rig.cmd(tilt).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    let p0 = rig.pos();
    stream(&mut rig, tilt, 1.0);
    let v1 = velocity_of(&rig);
    stream(&mut rig, tilt, 1.0);
    let v2 = velocity_of(&rig);
    // The plant's own attitude: pitched 10 deg nose down (FLU theta > 0),
    // level in roll.
    let x = rig.sim.state();
    assert!(
        (x[idx::THETA] - alpha).abs() < 1.5f64.to_radians(),
        "pitch {:.2} deg",
        x[idx::THETA].to_degrees()
    );
    assert!(
        x[idx::PHI].abs() < 1f64.to_radians(),
        "roll {}",
        x[idx::PHI]
    );
    // Over the second second the speed grew by g tan(10 deg).
    let gain = v2.x - v1.x;
    assert!((gain - 1.729).abs() < 0.15, "gained {gain:.3} m/s in 1 s");
    assert!(v2.y.abs() < 0.1, "velocity {v2}");
    let d = rig.pos() - p0;
    assert!(d.x > 2.0 && d.z.abs() < 0.3, "moved {d}");
    // Turn to face north with the attitude's yaw (NED 0), level, hover
    // thrust: the heading follows at MPC_YAWRAUTO_MAX (45 deg/s).
    let north = mavsdk_attitude(0.0, 0.0, 0.0, 0.5);
    stream(&mut rig, north, 3.0);
    let psi = rig.sim.state()[idx::PSI];
    assert!(
        wrap_pi(psi - std::f64::consts::FRAC_PI_2).abs() < 0.05,
        "yaw {psi}"
    );
    assert!(
        rig.max_tilt().to_degrees() < 15.0,
        "tilted {}",
        rig.max_tilt()
    );
}

#[test]
fn body_rates_turn_the_heading_and_hold_the_attitude_they_began_with() {
    let mut rig = hovering();
    // MAVSDK's set_attitude_rate: 30 deg/s clockwise (NED) at hover thrust.
    let spin = mavsdk_attitude_rate(0.0, 0.0, 30.0, 0.5);
    rig.cmd(spin).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    let psi0 = rig.sim.state()[idx::PSI];
    let p0 = rig.pos();
    stream(&mut rig, spin, 3.0);
    let turned = wrap_pi(rig.sim.state()[idx::PSI] - psi0).to_degrees();
    // Clockwise is negative ENU: -90 deg in 3 s.
    assert!((turned + 90.0).abs() < 8.0, "turned {turned:.1} deg");
    // The held attitude is the near-level one the hover had: little drift.
    let d = rig.pos() - p0;
    assert!(d.norm() < 0.5, "drifted {d}");
    // A pitch rate of +10 deg/s (FRD: nose up) for 1 s holds 10 deg nose
    // up: the vehicle accelerates backward, away from where it faces, by
    // about g sin(5 deg) over the first second and g sin(10 deg) over the
    // next (2.5 m/s less the lag of the jerk ramp and the plant).
    let facing = rig.sim.state()[idx::PSI];
    let v0 = velocity_of(&rig);
    stream(&mut rig, mavsdk_attitude_rate(0.0, 10.0, 0.0, 0.5), 1.0);
    stream(&mut rig, mavsdk_attitude_rate(0.0, 0.0, 0.0, 0.5), 1.0);
    let dv = velocity_of(&rig) - v0;
    let forward = Vec3::new(facing.cos(), facing.sin(), 0.0);
    assert!(
        dv.dot(&forward) < -0.8,
        "velocity change {dv} facing {facing}"
    );
}

#[test]
fn autopilot_version_claims_set_attitude_target() {
    use coreg::mavlink::dialect::{MavMessage, MavProtocolCapability};
    let MavMessage::AUTOPILOT_VERSION(v) = coreg::mavlink::streams::autopilot_version(1) else {
        panic!("not an AUTOPILOT_VERSION")
    };
    assert!(v
        .capabilities
        .contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET));
}
