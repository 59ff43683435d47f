//! The moving reference point ("carrot") every autopilot motion goes through.
//!
//! The thesis LQR (Table 3.1 weights) answers a 2 m position step with tilts
//! near 80 deg, so the autopilot never hands the controller a far target.
//! Instead a point moves from where it is toward the target along the
//! straight line, with a speed limited per axis (horizontal cruise, climb,
//! descent), an acceleration limit (trapezoidal speed profile: it speeds up
//! at `accel` and slows so as to stop on the target, `v <= sqrt(2 a d)`), and
//! a lead limit: it never gets further than `lead` from the vehicle, so the
//! position error stays small at any control rate. Its velocity is the
//! reference velocity (feed-forward for the LQR's velocity states).

use crate::model::Vec3;

/// Speed limits of one motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Horizontal speed, m/s.
    pub horizontal: f64,
    /// Climb speed, m/s.
    pub up: f64,
    /// Descent speed, m/s.
    pub down: f64,
    /// Acceleration along the line, m/s^2.
    pub accel: f64,
    /// Largest distance from the vehicle, m.
    pub lead: f64,
}

/// The reference point and its velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Carrot {
    pub pos: Vec3,
    pub vel: Vec3,
}

impl Carrot {
    /// At rest at `p`.
    pub fn at(p: Vec3) -> Self {
        Carrot {
            pos: p,
            vel: Vec3::zeros(),
        }
    }

    /// Largest speed along `d` (a non-zero vector) that respects the per-axis limits.
    pub fn speed_limit(d: &Vec3, lim: &Limits) -> f64 {
        let n = d.norm();
        let h = d.xy().norm();
        let mut v = f64::INFINITY;
        if h > 1e-9 {
            v = v.min(lim.horizontal * n / h);
        }
        if d.z > 1e-9 {
            v = v.min(lim.up * n / d.z);
        } else if d.z < -1e-9 {
            v = v.min(lim.down * n / -d.z);
        }
        v
    }

    /// Move toward `target` over `dt` seconds, the vehicle being at `vehicle`.
    ///
    /// The velocity heads for `dir * v_des` (`v_des` the per-axis speed
    /// limit, and `sqrt(2 a d)` so as to stop on the target) but changes by
    /// at most `accel * dt` per step as a vector: on a straight leg this is
    /// the trapezoidal profile; at a corner (a new target while moving) the
    /// velocity turns at the acceleration limit instead of jumping.
    pub fn advance(&mut self, target: &Vec3, dt: f64, lim: &Limits, vehicle: &Vec3) {
        let d = target - self.pos;
        let dist = d.norm();
        if dist < 1e-6 {
            self.pos = *target;
            self.vel = Vec3::zeros();
            return;
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let dir = d / dist;
        let lead = (self.pos - vehicle).norm();
        let room = (lim.lead - lead).max(0.0);
        // Slow down as the lead limit nears (its last quarter).
        let v_des = Self::speed_limit(&d, lim).min((2.0 * lim.accel * dist).sqrt())
            * (room / (0.25 * lim.lead)).clamp(0.0, 1.0);
        let mut dv = dir * v_des - self.vel;
        let dv_max = lim.accel * dt;
        if dv.norm() > dv_max {
            dv *= dv_max / dv.norm();
        }
        self.vel += dv;
        let mut step = self.vel * dt;
        // Arrive rather than overshoot.
        if step.dot(&dir) >= dist && (step - d).norm() <= 2.0 * dv_max * dt + 1e-9 {
            self.pos = *target;
            self.vel = Vec3::zeros();
            return;
        }
        // Never step past the lead limit.
        let s = step.norm();
        if s > room {
            step *= room / s;
            self.vel *= room / s;
        }
        self.pos += step;
    }

    /// Whether the point has arrived at `target`.
    pub fn arrived(&self, target: &Vec3) -> bool {
        (self.pos - target).norm() < 1e-6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: Limits = Limits {
        horizontal: 2.0,
        up: 1.0,
        down: 0.7,
        accel: 1.0,
        lead: 1.0,
    };

    /// A vehicle that tracks the carrot perfectly: the profile is then the
    /// trapezoid of the limits, analytically: accelerate 2 s to 2 m/s (2 m),
    /// cruise, decelerate 2 s (2 m). A 10 m leg takes 2 + 3 + 2 = 7 s.
    #[test]
    fn horizontal_leg_follows_the_trapezoid() {
        let mut c = Carrot::at(Vec3::zeros());
        let target = Vec3::new(10.0, 0.0, 0.0);
        let dt = 0.001;
        let mut t = 0.0;
        let mut vmax: f64 = 0.0;
        while !c.arrived(&target) && t < 20.0 {
            let vehicle = c.pos;
            c.advance(&target, dt, &LIM, &vehicle);
            vmax = vmax.max(c.vel.norm());
            t += dt;
        }
        // The discrete deceleration tracks sqrt(2 a d) one step late: a few
        // tens of ms over the continuous 7 s.
        assert!((7.0..7.1).contains(&t), "leg took {t} s");
        assert!((vmax - 2.0).abs() < 1e-9, "peak speed {vmax}");
        assert!(c.pos.y.abs() < 1e-12 && c.pos.z.abs() < 1e-12);
    }

    #[test]
    fn diagonal_climb_respects_each_axis_limit() {
        let mut c = Carrot::at(Vec3::zeros());
        let target = Vec3::new(6.0, 8.0, 10.0);
        for _ in 0..20_000 {
            let vehicle = c.pos;
            c.advance(&target, 0.001, &LIM, &vehicle);
            assert!(c.vel.xy().norm() <= 2.0 + 1e-9);
            assert!(c.vel.z <= 1.0 + 1e-9);
            // Stays on the straight line.
            let along = c.pos.dot(&target) / target.norm_squared();
            assert!((c.pos - target * along).norm() < 1e-9);
        }
        assert!(c.pos.z > 5.0);
    }

    /// With a vehicle that does not move, the carrot stops at the lead limit;
    /// even with a 1 s step (a 1 Hz control rate) it never leads further.
    #[test]
    fn lead_limit_holds_at_any_step() {
        for dt in [0.001, 0.02, 1.0] {
            let mut c = Carrot::at(Vec3::zeros());
            let target = Vec3::new(0.0, 0.0, -50.0);
            for _ in 0..((30.0 / dt) as usize) {
                c.advance(&target, dt, &LIM, &Vec3::zeros());
                assert!(c.pos.norm() <= LIM.lead + 1e-12, "dt {dt}: {}", c.pos);
            }
            assert!(c.pos.norm() > 0.5 * LIM.lead, "dt {dt}: stuck at {}", c.pos);
        }
    }

    #[test]
    fn bad_dt_does_not_move() {
        let mut c = Carrot::at(Vec3::zeros());
        for dt in [0.0, -1.0, f64::NAN] {
            c.advance(&Vec3::new(1.0, 0.0, 0.0), dt, &LIM, &Vec3::zeros());
            assert_eq!(c.pos, Vec3::zeros());
        }
    }
}
