//! Failsafes, checked first at every instant while armed in the air: crash
//! (disarm), data-link loss (`NAV_DLL_ACT`), the geofence cylinder
//! (`GF_ACTION`) and lost offboard setpoints.

use super::machine::Autopilot;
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
        None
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
            self.emit(
                EventKind::Failsafe(Failsafe::OffboardLost),
                Severity::Critical,
                format!(
                    "Offboard setpoints lost for {} s: holding",
                    self.p.com_of_loss_t
                ),
            );
            self.failsafe_mode(FlightMode::Hold);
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
    fn failsafe_mode(&mut self, to: FlightMode) {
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
