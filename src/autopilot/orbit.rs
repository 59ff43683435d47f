//! ORBIT as PX4 flies it (its FlightTaskOrbit, MAV_CMD_DO_ORBIT): circle a
//! centre at a radius and tangential speed, the heading per the yaw
//! behaviour.
//!
//! - Entry needs the vehicle armed in the air (TemporarilyRejected
//!   otherwise, as PX4's mode switch is); the radius must lie in
//!   `[1, MC_ORBIT_RAD_MAX]` m and the speed in `[0, MPC_XY_VEL_MAX]`
//!   (Denied otherwise). The speed is further held to `sqrt(r a)` with `a`
//!   the reference acceleration `CPS_REF_ACC`, so that the centripetal
//!   acceleration stays within what the moving reference is allowed (PX4
//!   limits it likewise by its acceleration); the cap is announced.
//! - First the moving reference flies to the nearest point of the circle at
//!   the orbit's height (at the cruise and climb limits), then it runs round
//!   the circle, its tangential speed moving to the commanded one at the
//!   reference acceleration, never more than `CPS_REF_LEAD` ahead of the
//!   vehicle. Positive radius (and speed): clockwise seen from above.

use super::machine::{finite3, Autopilot};
use super::types::*;
use super::yaw::YawDemand;
use crate::model::Vec3;

/// Defaults for a DO_ORBIT that leaves radius or speed unset: PX4's
/// FlightTaskOrbit starts at 1 m/s; the radius is the project's (PX4 takes
/// its minimum, 1 m, which the thesis vehicle would fly as a hover).
const DEFAULT_RADIUS: f64 = 10.0;
const DEFAULT_SPEED: f64 = 1.0;
/// Smallest radius accepted, m (PX4's `_radius_min`).
const MIN_RADIUS: f64 = 1.0;

/// The orbit being flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Orbit {
    pub center: Vec3,
    /// Radius, m (positive).
    pub radius: f64,
    /// Tangential speed, m/s (positive), and the direction.
    pub speed: f64,
    pub clockwise: bool,
    pub yaw: OrbitYaw,
    /// On the circle (else still flying to it).
    pub on_circle: bool,
    /// The reference's tangential speed now, m/s.
    pub s: f64,
}

impl Autopilot {
    /// Start (or change) an orbit.
    pub(super) fn start_orbit(&mut self, cmd: OrbitCommand) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        if !(self.armed && self.in_air()) {
            return self.refused(TemporarilyRejected, "Orbit denied: vehicle not flying");
        }
        if !finite3(&cmd.center) {
            return self.refused(Denied, "Orbit denied: centre not finite");
        }
        let prev = self.motion.orbit;
        let signed_r = cmd
            .radius
            .or(prev.map(|o| if o.clockwise { o.radius } else { -o.radius }))
            .unwrap_or(DEFAULT_RADIUS);
        let signed_v = cmd.speed.or(prev.map(|o| o.speed)).unwrap_or(DEFAULT_SPEED);
        let r = signed_r.abs();
        if !(r.is_finite() && (MIN_RADIUS..=self.p.mc_orbit_rad_max).contains(&r)) {
            return self.refused(
                Denied,
                format!(
                    "Orbit denied: radius {r} m outside [{MIN_RADIUS}, {}] m",
                    self.p.mc_orbit_rad_max
                ),
            );
        }
        if !(signed_v.is_finite() && signed_v.abs() <= self.p.mpc_xy_vel_max) {
            return self.refused(
                Denied,
                format!(
                    "Orbit denied: speed {signed_v} m/s beyond MPC_XY_VEL_MAX = {} m/s",
                    self.p.mpc_xy_vel_max
                ),
            );
        }
        let cap = (r * self.p.carrot_accel).sqrt();
        let mut speed = signed_v.abs();
        if speed > cap {
            self.emit(
                EventKind::Info,
                Severity::Notice,
                format!(
                    "Orbit: {speed} m/s capped to {cap:.2} m/s (centripetal acceleration within CPS_REF_ACC)"
                ),
            );
            speed = cap;
        }
        let yaw = cmd
            .yaw
            .or(prev.map(|o| o.yaw))
            .unwrap_or_else(|| self.p.orbit_yaw_default());
        let same_circle = prev.is_some_and(|o| o.center == cmd.center && o.radius == r);
        self.motion.orbit = Some(Orbit {
            center: cmd.center,
            radius: r,
            speed,
            clockwise: (signed_r > 0.0) == (signed_v >= 0.0),
            yaw,
            on_circle: same_circle && prev.is_some_and(|o| o.on_circle),
            s: if same_circle {
                prev.map_or(0.0, |o| o.s)
            } else {
                0.0
            },
        });
        self.set_mode(FlightMode::Orbit);
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Orbit: radius {r} m at {speed} m/s"),
        );
        Ok(Accepted { changed: true })
    }

    /// Move the reference for the orbit over `dt` (module docs).
    pub(super) fn move_orbit(&mut self, dt: f64, pos: &Vec3) {
        let Some(mut o) = self.motion.orbit else {
            return;
        };
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let c = self.motion.carrot.pos;
        let rel = Vec3::new(c.x - o.center.x, c.y - o.center.y, 0.0);
        let dir = if rel.norm() > 1e-6 {
            rel / rel.norm()
        } else {
            Vec3::x()
        };
        if !o.on_circle {
            let target = Vec3::new(
                o.center.x + o.radius * dir.x,
                o.center.y + o.radius * dir.y,
                o.center.z,
            );
            let lim = self.limits(self.p.mpc_z_vel_max_dn);
            self.motion.carrot.advance(&target, dt, &lim, pos);
            if self.motion.carrot.arrived(&target) {
                o.on_circle = true;
                o.s = 0.0;
            }
        } else {
            let lagging = (c - pos).norm() > self.p.carrot_lead;
            let dv = self.p.carrot_accel * dt;
            let want = if lagging { 0.0 } else { o.speed };
            o.s += (want - o.s).clamp(-dv, dv);
            let omega = if o.clockwise { -o.s } else { o.s } / o.radius;
            let theta = dir.y.atan2(dir.x) + omega * dt;
            let (sn, cs) = theta.sin_cos();
            self.motion.carrot.pos = Vec3::new(
                o.center.x + o.radius * cs,
                o.center.y + o.radius * sn,
                o.center.z,
            );
            self.motion.carrot.vel = Vec3::new(-sn, cs, 0.0) * (omega * o.radius);
        }
        self.motion.orbit = Some(o);
    }

    /// What the orbit asks of the heading.
    pub(super) fn orbit_yaw(&self) -> YawDemand {
        let Some(o) = self.motion.orbit else {
            return YawDemand::Hold;
        };
        let c = self.motion.carrot;
        match o.yaw {
            OrbitYaw::FrontToCenter => {
                let d = o.center - c.pos;
                if d.xy().norm() > 0.5 {
                    YawDemand::Angle(d.y.atan2(d.x))
                } else {
                    YawDemand::Hold
                }
            }
            OrbitYaw::FrontTangent if o.on_circle && c.vel.xy().norm() > 0.1 => {
                YawDemand::Angle(c.vel.y.atan2(c.vel.x))
            }
            _ => YawDemand::Hold,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::motion::tests::flying_at;
    use crate::autopilot::motion::Task;
    use crate::autopilot::AutopilotParams;

    fn orbit(center: Vec3, r: f64, v: f64) -> OrbitCommand {
        OrbitCommand {
            center,
            radius: Some(r),
            speed: Some(v),
            yaw: Some(OrbitYaw::FrontToCenter),
        }
    }

    #[test]
    fn the_reference_reaches_the_circle_then_runs_round_it_clockwise() {
        let start = Vec3::new(0.0, 0.0, 5.0);
        let mut a = flying_at(start);
        let center = Vec3::new(20.0, 0.0, 8.0);
        a.handle(
            0.0,
            &crate::model::PhysState::zeros(),
            Command::Orbit(orbit(center, 5.0, 2.0)),
        )
        .unwrap();
        assert_eq!((a.mode, a.motion.task), (FlightMode::Orbit, Task::Orbit));
        let dt = 0.02;
        let mut angles = Vec::new();
        for _ in 0..3000 {
            let pos = a.motion.carrot.pos;
            a.move_orbit(dt, &pos);
            let o = a.motion.orbit.unwrap();
            if o.on_circle {
                let d = a.motion.carrot.pos - center;
                assert!((d.xy().norm() - 5.0).abs() < 1e-9);
                assert!((a.motion.carrot.pos.z - 8.0).abs() < 1e-9);
                angles.push(d.y.atan2(d.x));
            }
        }
        let o = a.motion.orbit.unwrap();
        assert!(o.on_circle && (o.s - 2.0).abs() < 1e-9, "{o:?}");
        // Clockwise seen from above: the ENU angle decreases.
        let turned: f64 = angles
            .windows(2)
            .map(|w| crate::autopilot::yaw::wrap_pi(w[1] - w[0]))
            .sum();
        assert!(turned < -2.0 * std::f64::consts::PI, "turned {turned} rad");
        // The nose points at the centre.
        let YawDemand::Angle(y) = a.orbit_yaw() else {
            panic!("front-to-centre gives an angle");
        };
        let d = center - a.motion.carrot.pos;
        assert!((y - d.y.atan2(d.x)).abs() < 1e-9);
    }

    #[test]
    fn orbit_refusals_say_why_with_px4_codes() {
        let x = crate::model::PhysState::zeros();
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        let cmd = orbit(Vec3::new(5.0, 0.0, 3.0), 5.0, 1.0);
        let r = a.handle(0.0, &x, Command::Orbit(cmd)).unwrap_err();
        assert_eq!(r.kind, RefusalKind::TemporarilyRejected, "{}", r.reason);
        let mut a = flying_at(Vec3::new(0.0, 0.0, 3.0));
        let r = a
            .handle(0.0, &x, Command::Orbit(orbit(Vec3::zeros(), 0.2, 1.0)))
            .unwrap_err();
        assert!(r.reason.contains("radius"), "{}", r.reason);
        let r = a
            .handle(0.0, &x, Command::Orbit(orbit(Vec3::zeros(), 5.0, 99.0)))
            .unwrap_err();
        assert!(r.reason.contains("MPC_XY_VEL_MAX"), "{}", r.reason);
        assert_eq!(a.mode, FlightMode::Hold);
        // A fast orbit on a small circle is capped, and says so.
        a.handle(0.0, &x, Command::Orbit(orbit(Vec3::zeros(), 4.0, 5.0)))
            .unwrap();
        let o = a.motion.orbit.unwrap();
        assert!((o.speed - (4.0 * a.p.carrot_accel).sqrt()).abs() < 1e-12);
        assert!(a.events.iter().any(|e| e.text.contains("capped")));
    }
}
