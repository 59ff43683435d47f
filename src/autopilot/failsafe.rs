//! Failsafes, checked first at every instant while armed in the air: crash
//! (disarm), data-link loss (`NAV_DLL_ACT`), the geofence cylinder
//! (`GF_ACTION`) and lost offboard setpoints.

use super::geofence::Geofence;
use super::machine::{finite3, Autopilot};
use super::params::{FenceAction, LinkLossAction};
use super::types::*;
use crate::model::{PhysState, Vec3};

/// Ground-station links and which failsafes are in force.
#[derive(Debug, Clone, Default)]
pub(super) struct FailsafeState {
    /// Each ground-station link and the sim time of its last heartbeat, s.
    pub links: Vec<(u8, f64)>,
    pub dl_lost: bool,
    pub fence_out: bool,
    /// The uploaded fence plan (polygons and circles), beside the cylinder
    /// of GF_MAX_HOR_DIST / GF_MAX_VER_DIST.
    pub zones: Geofence,
    /// The uploaded rally points: RTL goes to the closest of these and home.
    pub rally: Vec<Vec3>,
}

impl Autopilot {
    /// Where `p` is outside the geofence cylinder around home, if it is.
    pub(super) fn outside_fence(&self, p: &Vec3) -> Option<String> {
        let h = (p.xy() - self.home.xy()).norm();
        if self.p.gf_max_hor_dist > 0.0 && h > self.p.gf_max_hor_dist {
            return Some(format!(
                "{h:.1} m from home, beyond GF_MAX_HOR_DIST = {} m",
                self.p.gf_max_hor_dist
            ));
        }
        let v = p.z - self.home.z;
        if self.p.gf_max_ver_dist > 0.0 && v > self.p.gf_max_ver_dist {
            return Some(format!(
                "{v:.1} m above home, beyond GF_MAX_VER_DIST = {} m",
                self.p.gf_max_ver_dist
            ));
        }
        self.failsafe
            .zones
            .violation(p.x, p.y)
            .map(|why| format!("{why} of the uploaded geofence"))
    }

    /// Use `fence` (from a fence-plan upload; empty clears it). It is
    /// enforced like the cylinder, with `GF_ACTION`.
    pub fn set_geofence(&mut self, fence: Geofence) {
        self.failsafe.zones = fence;
        self.failsafe.fence_out = false;
    }

    /// The uploaded geofence.
    pub fn uploaded_geofence(&self) -> &Geofence {
        &self.failsafe.zones
    }

    /// Use `points` (local ENU, from a rally-plan upload; empty clears them)
    /// as RTL destinations besides home. Non-finite points are dropped.
    pub fn set_rally_points(&mut self, points: Vec<Vec3>) {
        self.failsafe.rally = points.into_iter().filter(finite3).collect();
    }

    /// Where RTL goes from `from`: the closest (horizontally) of home and the
    /// rally points, home on a tie, as PX4's RTL_TYPE 0 returns to the
    /// closest safe point. Index 0 is home, k the k-th rally point.
    pub(super) fn rtl_destination(&self, from: &Vec3) -> (usize, Vec3) {
        let d = |p: &Vec3| (p.xy() - from.xy()).norm();
        let mut best = (0, self.home);
        for (k, r) in self.failsafe.rally.iter().enumerate() {
            if d(r) < d(&best.1) {
                best = (k + 1, *r);
            }
        }
        best
    }

    /// A ground-station heartbeat on `link` at `t`; ends a data-link loss.
    pub(super) fn heartbeat(&mut self, t: f64, link: u8) {
        match self.failsafe.links.iter_mut().find(|(l, _)| *l == link) {
            Some(entry) => entry.1 = entry.1.max(t),
            None => self.failsafe.links.push((link, t)),
        }
        if self.failsafe.dl_lost {
            self.failsafe.dl_lost = false;
            self.emit(
                EventKind::Recovered(Failsafe::DataLinkLost),
                Severity::Info,
                "Data link regained".into(),
            );
        }
    }

    pub(super) fn failsafes(&mut self, t: f64, dt: f64, x: &PhysState, pos: &Vec3, vel: &Vec3) {
        let airborne = self.armed && self.in_air();
        if airborne {
            if let Some(what) = self.crash(dt, x, vel) {
                self.emit(
                    EventKind::Failsafe(Failsafe::Crash),
                    Severity::Emergency,
                    format!("Crash detected: {what}"),
                );
                self.disarm("crash", Severity::Emergency);
                // Disarm keeps OFFBOARD (setpoints may resume); a crash does not.
                self.set_mode(FlightMode::Hold);
                return;
            }
        }
        self.link_loss(t, airborne);
        self.geofence(pos, airborne);
        // Offboard setpoints stopped.
        if self.mode == FlightMode::Offboard && !self.offboard_fresh(t) {
            self.offboard_lost();
        }
        // Stick input stopped in a manual mode.
        if matches!(self.mode, FlightMode::Position | FlightMode::Altitude) && !self.manual_fresh(t)
        {
            self.manual_lost();
        }
    }

    /// Data link: armed once any ground station has sent a heartbeat.
    fn link_loss(&mut self, t: f64, airborne: bool) {
        let Some(last) = self.failsafe.links.iter().map(|l| l.1).reduce(f64::max) else {
            return;
        };
        if self.failsafe.dl_lost || t - last <= self.p.com_dl_loss_t {
            return;
        }
        self.failsafe.dl_lost = true;
        let act = self.p.nav_dll_act;
        let mut text = format!(
            "Data link lost: no ground-station heartbeat for {:.1} s",
            t - last
        );
        if airborne {
            text += match act {
                LinkLossAction::Disabled => ", no action",
                LinkLossAction::Hold => ", holding",
                LinkLossAction::ReturnToLaunch => ", returning to launch",
                LinkLossAction::Land => ", landing",
                LinkLossAction::Disarm => ", disarming",
            };
        }
        self.emit(
            EventKind::Failsafe(Failsafe::DataLinkLost),
            Severity::Critical,
            text,
        );
        if airborne {
            match act {
                LinkLossAction::Disabled => {}
                LinkLossAction::Hold => self.failsafe_mode(FlightMode::Hold),
                LinkLossAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
                LinkLossAction::Land => self.failsafe_mode(FlightMode::Land),
                LinkLossAction::Disarm => self.disarm("data link lost", Severity::Critical),
            }
        }
    }

    /// Geofence cylinder around home. The action fires on a breach, and
    /// again whenever a mode that could carry the vehicle further out
    /// (MISSION, OFFBOARD, TAKEOFF) is entered while still outside.
    fn geofence(&mut self, pos: &Vec3, airborne: bool) {
        let acting = !matches!(self.p.gf_action, FenceAction::None | FenceAction::Warning);
        let outward = matches!(
            self.mode,
            FlightMode::Mission | FlightMode::Offboard | FlightMode::Takeoff
        );
        match self.outside_fence(pos) {
            Some(why) if airborne && (!self.failsafe.fence_out || (acting && outward)) => {
                self.failsafe.fence_out = true;
                let act = self.p.gf_action;
                self.emit(
                    EventKind::Failsafe(Failsafe::Geofence),
                    Severity::Critical,
                    format!("Geofence breached: {why}"),
                );
                match act {
                    FenceAction::None | FenceAction::Warning => {}
                    FenceAction::Hold => self.failsafe_mode(FlightMode::Hold),
                    FenceAction::ReturnToLaunch => self.failsafe_mode(FlightMode::Rtl),
                    FenceAction::Land => self.failsafe_mode(FlightMode::Land),
                    FenceAction::Terminate => self.disarm("geofence terminate", Severity::Critical),
                }
            }
            None if self.failsafe.fence_out => {
                self.failsafe.fence_out = false;
                self.emit(
                    EventKind::Recovered(Failsafe::Geofence),
                    Severity::Info,
                    "Back inside the geofence".into(),
                );
            }
            _ => {}
        }
    }

    /// A failsafe mode change: Land and RTL are not re-entered (already the
    /// safe action), and a landing is never turned into a hold.
    pub(super) fn failsafe_mode(&mut self, to: FlightMode) {
        if self.mode == FlightMode::Land || (self.mode == FlightMode::Rtl && to != FlightMode::Land)
        {
            return;
        }
        if self.mode != to {
            self.set_mode(to);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;

    fn airborne(p: AutopilotParams) -> Autopilot {
        let mut a = Autopilot::new(p, Vec3::zeros()).unwrap();
        a.armed = true;
        a.landed = LandedState::InAir;
        a
    }

    #[test]
    fn the_fence_is_a_cylinder_around_home() {
        let p = AutopilotParams {
            gf_max_hor_dist: 10.0,
            gf_max_ver_dist: 5.0,
            ..Default::default()
        };
        let a = airborne(p);
        assert_eq!(a.outside_fence(&Vec3::new(9.9, 0.0, 4.9)), None);
        let why = a.outside_fence(&Vec3::new(0.0, 10.5, 1.0)).unwrap();
        assert!(why.contains("GF_MAX_HOR_DIST"), "{why}");
        let why = a.outside_fence(&Vec3::new(0.0, 0.0, 5.5)).unwrap();
        assert!(why.contains("GF_MAX_VER_DIST"), "{why}");
    }

    #[test]
    fn an_uploaded_fence_zone_is_enforced_beside_the_cylinder() {
        use crate::autopilot::geofence::Zone;
        let mut a = airborne(AutopilotParams::default());
        assert_eq!(a.outside_fence(&Vec3::new(500.0, 0.0, 2.0)), None);
        a.set_geofence(Geofence::new(vec![Zone::Circle {
            center: (0.0, 0.0),
            radius: 20.0,
            inclusion: true,
        }]));
        assert_eq!(a.outside_fence(&Vec3::new(10.0, 10.0, 2.0)), None);
        let why = a.outside_fence(&Vec3::new(20.0, 10.0, 2.0)).unwrap();
        assert!(why.contains("inclusion"), "{why}");
        a.set_geofence(Geofence::default());
        assert_eq!(a.outside_fence(&Vec3::new(20.0, 10.0, 2.0)), None);
    }

    #[test]
    fn rtl_goes_to_the_closest_of_home_and_the_rally_points() {
        let mut a = airborne(AutopilotParams::default());
        let far = Vec3::new(100.0, 0.0, 5.0);
        assert_eq!(a.rtl_destination(&far), (0, Vec3::zeros()));
        a.set_rally_points(vec![
            Vec3::new(80.0, 0.0, 0.0),
            Vec3::new(f64::NAN, 0.0, 0.0),
            Vec3::new(0.0, 90.0, 0.0),
        ]);
        assert_eq!(a.rtl_destination(&far), (1, Vec3::new(80.0, 0.0, 0.0)));
        assert_eq!(a.rtl_destination(&Vec3::new(0.0, 70.0, 5.0)).0, 2);
        assert_eq!(a.rtl_destination(&Vec3::new(1.0, 1.0, 5.0)).0, 0);
    }

    #[test]
    fn failsafes_never_turn_a_landing_into_a_hold() {
        let mut a = airborne(AutopilotParams::default());
        a.mode = FlightMode::Land;
        a.failsafe_mode(FlightMode::Hold);
        assert_eq!(a.mode, FlightMode::Land);
        a.mode = FlightMode::Rtl;
        a.failsafe_mode(FlightMode::Hold);
        assert_eq!(a.mode, FlightMode::Rtl);
        a.failsafe_mode(FlightMode::Land);
        assert_eq!(a.mode, FlightMode::Land);
    }

    #[test]
    fn link_loss_acts_once_and_a_heartbeat_ends_it() {
        let p = AutopilotParams {
            nav_dll_act: LinkLossAction::ReturnToLaunch,
            ..Default::default()
        };
        let mut a = airborne(p);
        a.heartbeat(0.0, 1);
        a.link_loss(a.p.com_dl_loss_t, true);
        assert!(!a.failsafe.dl_lost);
        a.link_loss(a.p.com_dl_loss_t + 0.1, true);
        assert!(a.failsafe.dl_lost);
        assert_eq!(a.mode, FlightMode::Rtl);
        let n = a.events.len();
        a.link_loss(a.p.com_dl_loss_t + 0.2, true);
        assert_eq!(a.events.len(), n);
        a.heartbeat(10.0, 1);
        assert!(!a.failsafe.dl_lost);
    }
}
