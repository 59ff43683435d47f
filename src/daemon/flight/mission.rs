//! Mission transfers and execution as the flight thread sees them: protocol
//! events, conversion to autopilot items, MISSION_CURRENT and autopilot events.

use crate::autopilot::geofence::{Geofence, Zone};
use crate::autopilot::{
    Command, Event, EventKind, MissionItem as ApItem, MissionMode as ApMissionMode,
    MissionState as ApMissionState, NavItem, Severity,
};
use crate::mavlink::dialect::*;
use crate::mavlink::mission_protocol::{
    self as mp, ItemAction, ItemPosition, MissionEvent, SpeedChange,
};
use crate::model::Vec3;

use super::Vehicle;

pub(super) fn severity(s: Severity) -> MavSeverity {
    match s {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
    }
}

pub(super) fn mission_state(s: ApMissionState) -> MissionState {
    match s {
        ApMissionState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
        ApMissionState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
        ApMissionState::Active => MissionState::MISSION_STATE_ACTIVE,
        ApMissionState::Paused => MissionState::MISSION_STATE_PAUSED,
        ApMissionState::Complete => MissionState::MISSION_STATE_COMPLETE,
    }
}

impl Vehicle {
    pub(super) fn handle_mission_output(&mut self, link: usize, out: mp::MissionOutput) {
        self.send_out(link, out.send);
        for e in out.events {
            self.mission_event(e);
        }
    }

    pub(super) fn mission_event(&mut self, e: MissionEvent) {
        match e {
            MissionEvent::MissionReplaced { items, .. } => {
                let converted = self.convert_mission(&items);
                if let Err(reason) = self.ap.replace_mission(converted) {
                    self.text(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &format!("Mission refused: {reason}"),
                    );
                }
                self.sync_mission_current(true);
            }
            MissionEvent::Cleared => {
                self.ap.clear_mission();
                self.sync_mission_current(true);
            }
            MissionEvent::SetCurrent { seq, .. } => {
                let x = *self.sim.state();
                if let Err(r) = self
                    .ap
                    .handle(self.sim.time(), &x, Command::SetCurrentItem(seq))
                {
                    self.text(MavSeverity::MAV_SEVERITY_WARNING, &r.reason);
                }
                self.sync_mission_current(true);
            }
            MissionEvent::UploadFailed { reason, .. } => {
                self.text(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("Mission upload failed: {reason}"),
                );
            }
            MissionEvent::PlanReplaced {
                mission_type,
                items,
            } => self.plan_replaced(mission_type, &items),
            MissionEvent::Notice(n) => self.text(MavSeverity::MAV_SEVERITY_NOTICE, &n),
        }
    }

    /// A plan position in the local ENU frame (flat earth around home,
    /// [`GeoOrigin::to_local`]); relative altitudes are above home.
    fn local_of(&self, p: &ItemPosition) -> Vec3 {
        let home = self.ap.home();
        match *p {
            ItemPosition::Global {
                lat_deg,
                lon_deg,
                alt_m,
                relative_to_home,
            } => {
                let mut v = self.origin.to_local(lat_deg, lon_deg, self.origin.alt_m);
                v.z = if relative_to_home {
                    home.z + alt_m
                } else {
                    alt_m - self.origin.alt_m
                };
                v
            }
            ItemPosition::LocalNed {
                north_m,
                east_m,
                down_m,
            } => Vec3::new(east_m, north_m, -down_m),
            ItemPosition::LocalEnu {
                east_m,
                north_m,
                up_m,
            } => Vec3::new(east_m, north_m, up_m),
        }
    }

    /// Convert validated MAVLink items to the autopilot's local ENU items
    /// (flat-earth around home, [`GeoOrigin::to_local`]). Items that do
    /// nothing for this vehicle (a DO_CHANGE_SPEED that keeps the speed)
    /// are left out; the seqs of the others are kept.
    pub(super) fn convert_mission(&self, items: &[mp::MissionItem]) -> Vec<ApItem> {
        let home = self.ap.home();
        let local = |p: &ItemPosition| self.local_of(p);
        let is_here = |p: &ItemPosition| match *p {
            ItemPosition::Global {
                lat_deg, lon_deg, ..
            } => (lat_deg == 0.0 && lon_deg == 0.0) || lat_deg.is_nan() || lon_deg.is_nan(),
            _ => false,
        };
        let mut out = Vec::new();
        for it in items {
            let Some(action) = it.action() else { continue };
            let item = match action {
                ItemAction::Waypoint {
                    target,
                    hold_s,
                    acceptance_radius_m,
                    yaw_deg,
                } => NavItem::Waypoint {
                    position: local(&target),
                    // NaN -> 0; +inf (NAV_LOITER_UNLIM) holds until moved on.
                    hold_s: if hold_s.is_nan() {
                        0.0
                    } else {
                        hold_s.max(0.0) as f64
                    },
                    acceptance_radius: acceptance_radius_m.map(f64::from).unwrap_or(f64::NAN),
                    yaw: yaw_deg.map(|y| std::f64::consts::FRAC_PI_2 - (y as f64).to_radians()),
                },
                ItemAction::Takeoff { target, .. } => {
                    let z = local(&target).z - home.z;
                    NavItem::Takeoff {
                        altitude: if z.is_finite() && z > 0.0 {
                            z
                        } else {
                            f64::NAN
                        },
                    }
                }
                ItemAction::Land { target, .. } => NavItem::Land {
                    position: (!is_here(&target)).then(|| local(&target)),
                },
                ItemAction::ReturnToLaunch => NavItem::ReturnToLaunch,
                ItemAction::Delay { seconds } => NavItem::Delay {
                    seconds: if seconds.is_finite() {
                        seconds.max(0.0) as f64
                    } else {
                        0.0
                    },
                },
                ItemAction::ChangeSpeed { speed, .. } => match speed {
                    SpeedChange::Keep => continue,
                    SpeedChange::Default => NavItem::ChangeSpeed { speed: f64::NAN },
                    SpeedChange::Set(v) => NavItem::ChangeSpeed { speed: v as f64 },
                },
                ItemAction::SetCurrent { seq, .. } => match seq {
                    Some(seq) => NavItem::SetCurrent { seq },
                    None => continue,
                },
                ItemAction::Jump { target, repeat } => NavItem::Jump {
                    seq: target,
                    repeat,
                },
                ItemAction::ControlRate(req) => NavItem::SetRateReference {
                    hz: req.rate_ref_hz.map(f64::from).unwrap_or(self.rate_ref.0),
                    fixed_rate: req
                        .mode
                        .map(|m| m == mp::ControlRateMode::FixedRate)
                        .unwrap_or(self.rate_ref.1),
                },
            };
            out.push(ApItem { seq: it.seq, item });
        }
        out
    }

    /// The zones of a fence plan in the local frame: each polygon is a run
    /// of `param1` vertices (checked by `mp::validate_plan`), each circle
    /// one item with its radius in param1.
    pub(super) fn fence_zones(&self, items: &[mp::MissionItem]) -> Vec<Zone> {
        let east_north = |it: &mp::MissionItem| {
            let p = self.local_position(it);
            (p.x, p.y)
        };
        let mut zones = Vec::new();
        let mut i = 0;
        while i < items.len() {
            let it = &items[i];
            match it.command {
                mp::cmd::FENCE_POLYGON_VERTEX_INCLUSION
                | mp::cmd::FENCE_POLYGON_VERTEX_EXCLUSION => {
                    let n = (it.params[0] as usize).max(1).min(items.len() - i);
                    zones.push(Zone::Polygon {
                        vertices: items[i..i + n].iter().map(east_north).collect(),
                        inclusion: it.command == mp::cmd::FENCE_POLYGON_VERTEX_INCLUSION,
                    });
                    i += n;
                }
                mp::cmd::FENCE_CIRCLE_INCLUSION | mp::cmd::FENCE_CIRCLE_EXCLUSION => {
                    zones.push(Zone::Circle {
                        center: east_north(it),
                        radius: it.params[0] as f64,
                        inclusion: it.command == mp::cmd::FENCE_CIRCLE_INCLUSION,
                    });
                    i += 1;
                }
                // The fence return point: PX4 flies there on a breach with
                // GF_ACTION = RTL only in fixed-wing; kept, not used.
                _ => i += 1,
            }
        }
        zones
    }

    /// The local position of a position item (altitudes relative to home).
    fn local_position(&self, it: &mp::MissionItem) -> Vec3 {
        match it.position() {
            Some(p) => self.local_of(&p),
            None => Vec3::new(f64::NAN, f64::NAN, f64::NAN),
        }
    }

    /// A new geofence or rally plan (empty: cleared): handed to the
    /// autopilot, which enforces the fence with GF_ACTION and returns to the
    /// closest rally point on RTL; said in a STATUSTEXT.
    pub(super) fn plan_replaced(&mut self, t: MavMissionType, items: &[mp::MissionItem]) {
        let what = mp::plan_name(t);
        let detail = if t == MavMissionType::MAV_MISSION_TYPE_FENCE {
            let zones = self.fence_zones(items);
            let n = zones.len();
            self.ap.set_geofence(Geofence::new(zones));
            format!("{n} zones")
        } else {
            let points: Vec<Vec3> = items
                .iter()
                .filter(|it| it.command == mp::cmd::NAV_RALLY_POINT)
                .map(|it| self.local_position(it))
                .collect();
            let n = points.len();
            self.ap.set_rally_points(points);
            format!("{n} points")
        };
        let text = if items.is_empty() {
            format!("{what} cleared")
        } else {
            format!("{what} stored: {} items, {detail}", items.len())
        };
        self.text(MavSeverity::MAV_SEVERITY_INFO, &text);
    }

    /// Copy the autopilot's mission progress into the store; send
    /// MISSION_CURRENT when it changed (or when `force`).
    pub(super) fn sync_mission_current(&mut self, force: bool) {
        let st = self.ap.mission_status();
        if !self.store.is_empty() {
            // The autopilot may still fly a longer plan than a new upload
            // holds; its seq is then refused and the store keeps its own.
            let _ = self.store.set_current_seq(st.current_seq);
        }
        let mode = match st.mode {
            ApMissionMode::Unknown => 0,
            ApMissionMode::InMission => 1,
            ApMissionMode::Suspended => 2,
        };
        let state = if self.store.is_empty() {
            MissionState::MISSION_STATE_NO_MISSION
        } else {
            mission_state(st.state)
        };
        self.store.set_progress(state, mode);
        let key = (self.store.current_seq(), state, mode);
        if force || self.last_mission_current != Some(key) {
            self.last_mission_current = Some(key);
            self.broadcast(self.store.mission_current());
        }
        if let Some(reached) = self.store.poll_reached(self.wall()) {
            self.broadcast(reached);
        }
    }

    pub(super) fn autopilot_events(&mut self, events: Vec<Event>) {
        for e in events {
            match e.kind {
                EventKind::ItemReached(seq) => {
                    let reached = self.store.item_reached(seq, self.wall());
                    self.broadcast(reached);
                }
                EventKind::CurrentItemChanged(_) | EventKind::MissionFinished => {
                    self.sync_mission_current(false);
                }
                _ => {}
            }
            // Refusals are announced with the command's ACK.
            if e.kind != EventKind::Refused {
                self.text(severity(e.severity), &e.text);
            }
        }
    }
}
