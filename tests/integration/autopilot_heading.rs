//! Closed-loop flights of the headings the autopilot commands: offboard
//! velocity setpoints from the ground with a yaw, a yaw-rate setpoint, and
//! an orbit with the nose on the centre. The vehicle is the thesis
//! Hummingbird behind the motor gate, which flies the controller in the
//! frame turned by the heading reference.

use crate::autopilot_scenarios::{scenario_params, Rig};
use coreg::autopilot::yaw::wrap_pi;
use coreg::autopilot::*;
use coreg::model::{idx, Vec3};
use std::f64::consts::FRAC_PI_2;

fn psi(rig: &Rig) -> f64 {
    rig.sim.state()[idx::PSI]
}

fn velocity(v: Vec3, yaw: Option<f64>, yaw_rate: Option<f64>) -> Command {
    Command::Offboard(OffboardSetpoint {
        position: None,
        velocity: Some(v),
        yaw,
        yaw_rate,
        ..OffboardSetpoint::default()
    })
}

/// Stream `c` at 10 Hz for `seconds`.
fn stream(rig: &mut Rig, c: Command, seconds: f64) {
    let end = rig.t() + seconds;
    while rig.t() < end {
        rig.cmd(c).unwrap();
        rig.run_for(0.1);
    }
}

#[test]
fn offboard_velocity_lifts_off_turns_and_flies_the_turned_frame() {
    let mut rig = Rig::new(scenario_params());
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(velocity(Vec3::zeros(), None, None)).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    // A zero velocity does not lift off; a climb does.
    stream(&mut rig, velocity(Vec3::zeros(), None, None), 1.0);
    assert_eq!(rig.ap.landed_state(), LandedState::OnGround);
    stream(
        &mut rig,
        velocity(Vec3::new(0.0, 0.0, 1.0), Some(FRAC_PI_2), None),
        4.0,
    );
    assert_eq!(rig.ap.landed_state(), LandedState::InAir);
    assert!(rig.pos().z > 2.5, "climbed to {:.2} m", rig.pos().z);
    // Turned to face north (ENU pi/2) at MPC_YAWRAUTO_MAX = 45 deg/s: 2 s.
    assert!(
        wrap_pi(psi(&rig) - FRAC_PI_2).abs() < 0.05,
        "yaw {}",
        psi(&rig)
    );
    // North at 2 m/s facing north: the velocity is flown in the world frame.
    let p0 = rig.pos();
    stream(
        &mut rig,
        velocity(Vec3::new(0.0, 2.0, 0.0), Some(FRAC_PI_2), None),
        5.0,
    );
    let d = rig.pos() - p0;
    assert!(d.y > 7.0 && d.x.abs() < 0.5 && d.z.abs() < 0.5, "moved {d}");
    assert!(
        rig.max_tilt().to_degrees() < 25.0,
        "tilt {:.1} deg",
        rig.max_tilt().to_degrees()
    );
    // A yaw rate: 30 deg/s counter-clockwise for 3 s turns 90 deg more.
    let y0 = psi(&rig);
    stream(
        &mut rig,
        velocity(Vec3::zeros(), None, Some(30f64.to_radians())),
        3.0,
    );
    let turned = wrap_pi(psi(&rig) - y0).to_degrees();
    assert!((turned - 90.0).abs() < 10.0, "turned {turned:.1} deg");
}

#[test]
fn orbit_circles_the_centre_facing_it() {
    let mut rig = Rig::new(scenario_params());
    rig.take_off_to(Some(3.0), 20.0);
    let center = Vec3::new(8.0, 0.0, 4.0);
    rig.cmd(Command::Orbit(OrbitCommand {
        center,
        radius: Some(5.0),
        speed: Some(1.5),
        yaw: Some(OrbitYaw::FrontToCenter),
    }))
    .unwrap();
    assert_eq!(rig.ap.mode(), FlightMode::Orbit);
    rig.run_for(15.0);
    let mut angle = 0.0;
    let mut last = None;
    let end = rig.t() + 20.0;
    while rig.t() < end {
        rig.run_for(0.1);
        let d = rig.pos() - center;
        let r = d.xy().norm();
        assert!((r - 5.0).abs() < 0.5, "radius {r:.2} m");
        assert!(d.z.abs() < 0.3, "height {:.2} m off", d.z);
        let a = d.y.atan2(d.x);
        if let Some(l) = last {
            angle += wrap_pi(a - l);
        }
        last = Some(a);
        // The nose on the centre (the heading reference turns at 45 deg/s,
        // the circle at 17 deg/s).
        let to_center = (-d.y).atan2(-d.x);
        assert!(
            wrap_pi(psi(&rig) - to_center).abs() < 0.2,
            "heading off the centre"
        );
    }
    // 1.5 m/s on a 5 m circle for 20 s: 6 rad clockwise.
    assert!(angle < -5.0, "turned {angle:.2} rad");
}
