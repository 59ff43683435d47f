//! What the vehicle's state says happened: a crash (tilt or ground
//! impact), coming to rest on the ground disarmed, a touchdown while
//! commanded down, and the automatic disarm timers that follow.

use super::carrot::Carrot;
use super::machine::Autopilot;
use super::motion::Task;
use super::types::*;
use crate::model::{tilt, PhysState, Vec3};

/// A touchdown needs the vehicle stopped this long while commanded lower, s.
const TOUCHDOWN_TIME: f64 = 0.5;
/// The commanded point must be this far below the vehicle for a touchdown, m.
const TOUCHDOWN_BLOCKED: f64 = 0.3;
/// Largest vertical speed of a touchdown, m/s.
const TOUCHDOWN_VZ: f64 = 0.1;
/// Largest horizontal speed of a touchdown, m/s.
const TOUCHDOWN_VXY: f64 = 0.3;
/// An impact is only looked for while descending faster than this, m/s.
const IMPACT_MIN_SPEED: f64 = 1.0;

/// Timers and the previous instant, for the detectors.
#[derive(Debug, Clone, Default)]
pub(super) struct Detectors {
    /// When the vehicle was last armed, s.
    pub armed_at: f64,
    /// Whether it has flown since arming (auto-disarm after landing).
    pub flew: bool,
    /// When it last touched down (or was armed), s.
    pub on_ground_since: f64,
    pub touchdown_since: Option<f64>,
    pub rest_since: Option<f64>,
    /// The previous update: sim time, s, and vertical speed, m/s.
    pub last: Option<(f64, f64)>,
}

/// A ground impact: descending faster than `IMPACT_MIN_SPEED` at the last
/// instant (`vz0`, m/s) and decelerated since by more than `max_decel`
/// (m/s^2) over `dt` s; the impact speed, m/s.
fn impact(dt: f64, vz0: f64, vz: f64, max_decel: f64) -> Option<f64> {
    let decel = (vz - vz0) / dt;
    (dt > 0.0 && vz0 < -IMPACT_MIN_SPEED && decel > max_decel).then_some(-vz0)
}

impl Autopilot {
    /// A crash while flying: tilt beyond `FD_FAIL_TILT`, or a deceleration
    /// only a ground impact produces (`FD_IMPACT_DECEL`); what was seen.
    pub(super) fn crash(&self, dt: f64, x: &PhysState, vel: &Vec3) -> Option<String> {
        let tilt = tilt(x);
        let impact = self
            .detect
            .last
            .and_then(|(_, vz0)| impact(dt, vz0, vel.z, self.p.fd_impact_decel));
        if tilt > self.p.fd_fail_tilt || impact.is_some() {
            Some(match impact {
                Some(s) => format!("ground impact at {s:.1} m/s"),
                None => format!(
                    "tilt {:.0} deg beyond {:.0} deg",
                    tilt.to_degrees(),
                    self.p.fd_fail_tilt.to_degrees()
                ),
            })
        } else {
            None
        }
    }

    /// A disarmed vehicle that has come to rest is on the ground.
    pub(super) fn detect_rest(&mut self, t: f64, vel: &Vec3) {
        if self.armed || self.landed == LandedState::OnGround {
            self.detect.rest_since = None;
            return;
        }
        if vel.norm() < TOUCHDOWN_VZ {
            let since = *self.detect.rest_since.get_or_insert(t);
            if t - since >= TOUCHDOWN_TIME {
                self.detect.rest_since = None;
                self.set_landed(LandedState::OnGround);
            }
        } else {
            self.detect.rest_since = None;
        }
    }

    /// Touchdown: stopped for `TOUCHDOWN_TIME` while commanded well below
    /// (the ground holds the vehicle up). Reaches a mission's land or RTL item.
    pub(super) fn detect_touchdown(&mut self, t: f64, pos: &Vec3, vel: &Vec3) {
        // Only while commanded down: a descending landing, or Offboard.
        let descending = matches!(
            self.motion.task,
            Task::Land {
                descending: true,
                ..
            } | Task::Offboard
                | Task::Manual
        );
        let blocked = descending && self.motion.carrot.pos.z < pos.z - TOUCHDOWN_BLOCKED;
        let still = vel.z.abs() < TOUCHDOWN_VZ && vel.xy().norm() < TOUCHDOWN_VXY;
        if !(self.armed && self.in_air() && blocked && still) {
            self.detect.touchdown_since = None;
            return;
        }
        let since = *self.detect.touchdown_since.get_or_insert(t);
        if t - since < TOUCHDOWN_TIME {
            return;
        }
        self.detect.touchdown_since = None;
        self.set_landed(LandedState::OnGround);
        self.detect.flew = true;
        self.detect.on_ground_since = t;
        self.motion.task = Task::Idle;
        self.motion.carrot = Carrot::at(*pos);
        if self.mode == FlightMode::Mission {
            if let Some(m) = self.mission.items.get(self.mission.cur) {
                if matches!(m.item, NavItem::Land { .. } | NavItem::ReturnToLaunch) {
                    self.item_reached();
                    self.step_mission(t, pos);
                }
            }
        }
    }

    /// Armed on the ground: disarm `COM_DISARM_LAND` after a landing, or
    /// `COM_DISARM_PRFLT` after arming without a take-off (0 disables).
    pub(super) fn disarm_timers(&mut self, t: f64) {
        if !self.armed || self.in_air() {
            return;
        }
        let d = &self.detect;
        if d.flew {
            if self.p.com_disarm_land > 0.0 && t - d.on_ground_since >= self.p.com_disarm_land {
                self.disarm("landed", Severity::Info);
            }
        } else if self.p.com_disarm_prflt > 0.0 && t - d.armed_at >= self.p.com_disarm_prflt {
            self.disarm("no take-off after arming", Severity::Notice);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;
    use crate::model::idx;

    fn ap() -> Autopilot {
        Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap()
    }

    #[test]
    fn impact_needs_a_fast_descent_and_a_hard_stop() {
        assert_eq!(impact(0.01, -3.0, 0.0, 100.0), Some(3.0));
        // Too slow a descent, however hard the stop.
        assert_eq!(impact(0.01, -0.5, 0.0, 10.0), None);
        // A gentle flare.
        assert_eq!(impact(0.01, -3.0, -2.5, 100.0), None);
        // No time elapsed.
        assert_eq!(impact(0.0, -3.0, 0.0, 100.0), None);
    }

    #[test]
    fn crash_names_the_tilt() {
        let a = ap();
        let mut x = PhysState::zeros();
        assert_eq!(a.crash(0.01, &x, &Vec3::zeros()), None);
        x[idx::PHI] = a.p.fd_fail_tilt + 0.1;
        let what = a.crash(0.01, &x, &Vec3::zeros()).unwrap();
        assert!(what.starts_with("tilt "), "{what}");
    }

    #[test]
    fn a_disarmed_vehicle_at_rest_for_half_a_second_is_on_the_ground() {
        let mut a = ap();
        a.landed = LandedState::InAir;
        a.detect_rest(0.0, &Vec3::zeros());
        a.detect_rest(0.4, &Vec3::zeros());
        assert_eq!(a.landed, LandedState::InAir);
        a.detect_rest(0.5, &Vec3::zeros());
        assert_eq!(a.landed, LandedState::OnGround);
    }

    #[test]
    fn touchdown_needs_the_reference_blocked_below() {
        let mut a = ap();
        a.armed = true;
        a.landed = LandedState::Landing;
        a.motion.task = Task::Land {
            xy: None,
            descending: true,
        };
        let pos = Vec3::new(0.0, 0.0, 0.05);
        // Reference at the vehicle: not blocked, no touchdown.
        a.motion.carrot = Carrot::at(pos);
        a.detect_touchdown(0.0, &pos, &Vec3::zeros());
        a.detect_touchdown(1.0, &pos, &Vec3::zeros());
        assert_eq!(a.landed, LandedState::Landing);
        a.motion.carrot = Carrot::at(Vec3::new(0.0, 0.0, -0.5));
        a.detect_touchdown(2.0, &pos, &Vec3::zeros());
        a.detect_touchdown(2.5, &pos, &Vec3::zeros());
        assert_eq!(a.landed, LandedState::OnGround);
        assert!(a.detect.flew);
        assert_eq!(a.motion.task, Task::Idle);
    }

    #[test]
    fn prefight_disarm_after_arming_without_take_off() {
        let mut a = ap();
        a.armed = true;
        a.detect.armed_at = 1.0;
        a.disarm_timers(1.0 + a.p.com_disarm_prflt - 0.01);
        assert!(a.armed);
        a.disarm_timers(1.0 + a.p.com_disarm_prflt);
        assert!(!a.armed);
    }
}
