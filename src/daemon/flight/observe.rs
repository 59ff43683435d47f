//! What the flight thread reports to its [`DaemonObserver`] besides the
//! engine's holds and samples: the status after each step, the plan (home,
//! mission, geofence) whenever it changes, and events.

use super::Vehicle;
use crate::autopilot::NavItem;
use crate::daemon::observer::{EventLevel, Geofence, Plan, PlanPoint, VehicleStatus};
use crate::guidance::lspb::SegmentKind;
use crate::mavlink::dialect::*;

/// What a change of the plan is detected by (cheap to compare every step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PlanKey {
    mission_id: u32,
    items: usize,
    home: [u64; 3],
    fence: [u64; 2],
    /// Start time of the trajectory segment flown, if any.
    trajectory: Option<u64>,
}

/// STATUSTEXT severity to event level.
pub(super) fn level(sev: MavSeverity) -> EventLevel {
    match sev {
        MavSeverity::MAV_SEVERITY_EMERGENCY
        | MavSeverity::MAV_SEVERITY_ALERT
        | MavSeverity::MAV_SEVERITY_CRITICAL
        | MavSeverity::MAV_SEVERITY_ERROR => EventLevel::Error,
        MavSeverity::MAV_SEVERITY_WARNING => EventLevel::Warning,
        _ => EventLevel::Info,
    }
}

impl Vehicle {
    fn plan_key(&self) -> PlanKey {
        let h = self.ap.home();
        let p = self.ap.params();
        PlanKey {
            mission_id: self.store.opaque_id(),
            items: self.ap.mission().len(),
            home: [h.x.to_bits(), h.y.to_bits(), h.z.to_bits()],
            fence: [p.gf_max_hor_dist.to_bits(), p.gf_max_ver_dist.to_bits()],
            trajectory: self.ap.active_trajectory().map(|(t0, _)| t0.to_bits()),
        }
    }

    /// The plan as the autopilot flies it: positioned items in mission
    /// order, each placed where the autopilot will put the vehicle
    /// (take-off straight up from the previous point, land straight down
    /// to home's height, RTL to home).
    fn plan(&self) -> Plan {
        let home = self.ap.home();
        let p = self.ap.params();
        let mut prev = [home.x, home.y, home.z];
        let mut points = Vec::new();
        for it in self.ap.mission() {
            let placed = match it.item {
                NavItem::Waypoint { position, .. } => {
                    Some(("WAYPOINT", [position.x, position.y, position.z]))
                }
                NavItem::Takeoff { altitude } => {
                    let alt = if altitude.is_finite() {
                        altitude
                    } else {
                        p.mis_takeoff_alt
                    };
                    Some(("TAKEOFF", [prev[0], prev[1], home.z + alt]))
                }
                NavItem::Land { position } => {
                    let (x, y) = position.map(|v| (v.x, v.y)).unwrap_or((prev[0], prev[1]));
                    Some(("LAND", [x, y, home.z]))
                }
                NavItem::ReturnToLaunch => Some(("RTL", [home.x, home.y, home.z])),
                _ => None,
            };
            if let Some((kind, position)) = placed {
                if position.iter().all(|v| v.is_finite()) {
                    prev = position;
                    points.push(PlanPoint {
                        seq: it.seq,
                        kind,
                        position,
                    });
                }
            }
        }
        let fence = (p.gf_max_hor_dist > 0.0 || p.gf_max_ver_dist > 0.0).then_some(Geofence {
            max_horizontal: p.gf_max_hor_dist,
            max_vertical: p.gf_max_ver_dist,
        });
        Plan {
            t: self.sim.time(),
            home: [home.x, home.y, home.z],
            points,
            items: self.ap.mission().len(),
            geofence: fence,
            trajectory: self
                .ap
                .active_trajectory()
                .map(|(_, traj)| {
                    traj.sampled_pieces(0.02)
                        .into_iter()
                        .map(|(kind, pts)| {
                            let blend = kind == SegmentKind::Blend;
                            (blend, pts.iter().map(|v| [v[0], v[1], v[2]]).collect())
                        })
                        .collect()
                })
                .unwrap_or_default(),
        }
    }

    /// After each control step: the status, and the plan if it changed.
    pub(super) fn observe_step(&mut self) {
        if self.observer.is_none() {
            return;
        }
        let key = self.plan_key();
        let plan = (self.plan_key != Some(key)).then(|| self.plan());
        self.plan_key = Some(key);
        let status = VehicleStatus {
            t: self.sim.time(),
            armed: self.ap.armed(),
            mode: self.ap.mode(),
            landed: self.ap.landed_state(),
            link_lost: self.ap.data_link_lost(),
            battery_remaining: self.battery.remaining(),
            battery_voltage: self.battery.voltage(),
            battery_current: self.battery.current_a,
        };
        if let Some(mut o) = self.observer.as_ref().map(|o| o.borrow_mut()) {
            if let Some(plan) = &plan {
                o.on_plan(plan);
            }
            o.on_status(&status);
        }
    }

    /// A STATUSTEXT the vehicle sends, as an event.
    pub(super) fn observe_text(&self, sev: MavSeverity, text: &str) {
        if let Some(o) = &self.observer {
            o.borrow_mut().on_event(self.sim.time(), level(sev), text);
        }
    }

    /// An outgoing message: refused commands become events (their reason,
    /// if any, follows as a STATUSTEXT).
    pub(super) fn observe_sent(&self, msg: &MavMessage) {
        if let (Some(o), MavMessage::COMMAND_ACK(a)) = (&self.observer, msg) {
            if a.result != MavResult::MAV_RESULT_ACCEPTED
                && a.result != MavResult::MAV_RESULT_IN_PROGRESS
            {
                let text = format!("command {:?} refused: {:?}", a.command, a.result);
                o.borrow_mut()
                    .on_event(self.sim.time(), EventLevel::Warning, &text);
            }
        }
    }

    /// A hand-encoded outgoing message: a COMMAND_ACK (id 77) for a command
    /// the dialect does not know is a refusal too.
    pub(super) fn observe_sent_raw(&self, msg_id: u32, payload: &[u8]) {
        if let (Some(o), 77, [lo, hi, result, ..]) = (&self.observer, msg_id, payload) {
            let text = format!(
                "command {} refused: result {result}",
                u16::from_le_bytes([*lo, *hi])
            );
            o.borrow_mut()
                .on_event(self.sim.time(), EventLevel::Warning, &text);
        }
    }
}
