//! The vehicle side of the MAVLink mission protocol as a pure, per-link state
//! machine (MAVLink devguide
//! `services/mission.md`; PX4 `mavlink_mission.cpp` where the spec is silent).
//!
//! - [`MissionStore`] holds the vehicle's active mission (shared by all links):
//!   the items, their opaque id, the current item and the mission state the
//!   autopilot reports.
//! - [`MissionLink`] is the transfer state of one link (GCS or API): upload
//!   (`Idle -> Receiving -> Idle`), download (`Idle -> Sending -> Idle`),
//!   clear, set-current. Inputs are `(now_s, sender, message)` and
//!   [`MissionLink::poll`] for retries and timeouts; outputs are the messages
//!   to send and [`MissionEvent`]s for the autopilot.
//!
//! An upload is written to a scratch list and replaces the active mission only
//! when its last item arrived and every item was valid; any error is answered
//! with the specific `MAV_MISSION_RESULT` and leaves the active mission as it
//! was.
//!
//! Both encodings are spoken. Uploads start PX4-style with MISSION_REQUEST
//! (classic pymavlink loops wait only for that) unless the peer has already
//! shown it speaks the INT messages; MAVSDK answers a float request with
//! MISSION_ACK UNSUPPORTED, which switches the transfer to MISSION_REQUEST_INT
//! for the same seq and is never fatal. Downloads answer in the encoding that
//! was asked for.
//!
//! rust-mavlink refuses a MISSION_ITEM(_INT) whose `command`, `frame` or
//! `mission_type` is not in its enums, so such an item never reaches
//! [`MissionLink::handle`]; the daemon passes its raw payload to
//! [`MissionLink::handle_undecodable`], which reads the fields itself and
//! answers exactly as for a decoded item (UNSUPPORTED_FRAME for an unknown
//! frame, UNSUPPORTED for an unknown command).

// The float MISSION_ITEM / MISSION_REQUEST, MISSION_SET_CURRENT and the
// *_INT frames are deprecated in common.xml but are exactly what pymavlink
// scripts and MAVSDK send: speaking them is the point of this module.
#![allow(deprecated)]

mod action;
pub mod catalog;
mod download;
mod items;
mod store;
#[cfg(test)]
mod tests;
mod upload;
mod validate;

pub use action::*;
pub use items::*;
pub use store::*;
pub use validate::*;

use std::sync::Arc;

use super::dialect::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA,
};
use super::{Dest, MavId, Outgoing, COMP_ID_MISSIONPLANNER};

/// Re-send the outstanding MISSION_REQUEST(_INT) after this long without an
/// answer (PX4 `MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT`, devguide 250 ms).
pub const RETRY_INTERVAL_S: f64 = 0.25;
/// Abort a transfer after this long without any mission message from the
/// partner (PX4 `MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT`).
pub const TRANSFER_TIMEOUT_S: f64 = 5.0;
/// Default capacity of the mission list (PX4 keeps 2000 items); a
/// MISSION_COUNT above the capacity is answered NO_SPACE.
pub const DEFAULT_CAPACITY: usize = 2000;
/// Tolerance on the timer comparisons, s, so that a caller polling at a
/// period that divides 250 ms (with float round-off in its clock) keeps the
/// 250 ms cadence instead of slipping one poll period.
const TIMER_EPS_S: f64 = 1e-6;

/// Lower bound of the control-rate reference of `MAV_CMD_USER_1`, Hz
/// (x_c,min = 1 Hz: the thesis's rates span 1 Hz to 1000 Hz).
pub const RATE_REF_MIN_HZ: f32 = 1.0;
/// Upper bound of the control-rate reference of `MAV_CMD_USER_1`, Hz
/// (x_c,max = 1000 Hz, the thesis' fastest control task).
pub const RATE_REF_MAX_HZ: f32 = 1000.0;

/// MAV_CMD numbers of the plan items the vehicle acts on (the whole list of
/// accepted commands is [`catalog::CATALOG`]).
pub mod cmd {
    /// Fly to a position; p1 hold time s, p2 acceptance radius m, p4 yaw deg.
    pub const NAV_WAYPOINT: u16 = 16;
    /// Return to the launch position and land.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// Land at the position (lat/lon), p4 yaw deg.
    pub const NAV_LAND: u16 = 21;
    /// Take off to the item's altitude (MAVSDK sends all params NaN).
    pub const NAV_TAKEOFF: u16 = 22;
    /// Wait; p1 delay in seconds (MAVSDK: delay, -1, -1, -1).
    pub const NAV_DELAY: u16 = 93;
    /// p1 speed type, p2 speed m/s (-1 no change, -2 default), p3 throttle.
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// p1 mission seq to continue at (-1 = keep), p2 reset (0/1).
    pub const DO_SET_MISSION_CURRENT: u16 = 224;
    /// The project's control-rate command: p1 rate
    /// reference in Hz within [1, 1000] (NaN keeps the current one), p2 mode,
    /// 0 co-regulated (thesis 4.1.1) or 1 fixed-rate DLQR at p1.
    pub const USER_1_CONTROL_RATE: u16 = 31010;
    /// Hold at the position until the mission is moved on; p4 yaw deg.
    pub const NAV_LOITER_UNLIM: u16 = 17;
    /// Hold at the position p1 seconds (PX4: a waypoint with a hold time).
    pub const NAV_LOITER_TIME: u16 = 19;
    /// Reach the position's altitude, then continue.
    pub const NAV_LOITER_TO_ALT: u16 = 31;
    /// VTOL take-off: a multicopter takes off as with NAV_TAKEOFF.
    pub const NAV_VTOL_TAKEOFF: u16 = 84;
    /// VTOL land: a multicopter lands as with NAV_LAND.
    pub const NAV_VTOL_LAND: u16 = 85;
    /// p1 target seq, p2 repeat count (-1: forever).
    pub const DO_JUMP: u16 = 177;
    /// Fence polygon vertex, allowed inside; p1 vertex count.
    pub const FENCE_POLYGON_VERTEX_INCLUSION: u16 = 5001;
    /// Fence polygon vertex, forbidden inside; p1 vertex count.
    pub const FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
    /// Fence circle, allowed inside; p1 radius m.
    pub const FENCE_CIRCLE_INCLUSION: u16 = 5003;
    /// Fence circle, forbidden inside; p1 radius m.
    pub const FENCE_CIRCLE_EXCLUSION: u16 = 5004;
    /// A rally point (safe landing place for RTL).
    pub const NAV_RALLY_POINT: u16 = 5100;
}

/// MAV_FRAME numbers the vehicle accepts in mission items.
pub mod frame {
    /// WGS84, altitude above mean sea level.
    pub const GLOBAL: u8 = 0;
    /// Local north-east-down from the local origin, metres.
    pub const LOCAL_NED: u8 = 1;
    /// No coordinates (DO items); x/y/z are params 5-7.
    pub const MISSION: u8 = 2;
    /// WGS84, altitude relative to home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// Local east-north-up from the local origin, metres.
    pub const LOCAL_ENU: u8 = 4;
    /// Deprecated synonym of GLOBAL for the INT messages.
    pub const GLOBAL_INT: u8 = 5;
    /// Deprecated synonym of GLOBAL_RELATIVE_ALT (what MAVSDK sends).
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
}

/// What the autopilot (or the daemon's log) must know about.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionEvent {
    /// A complete, valid upload replaced the active mission.
    MissionReplaced {
        /// The new mission.
        items: Arc<Vec<MissionItem>>,
        /// Its opaque id.
        opaque_id: u32,
        /// The item to start with.
        current: u16,
    },
    /// The mission was cleared (MISSION_CLEAR_ALL or a MISSION_COUNT of 0).
    Cleared,
    /// The geofence or the rally points were replaced by a complete, valid
    /// upload, or cleared (`items` empty).
    PlanReplaced {
        /// MAV_MISSION_TYPE_FENCE or MAV_MISSION_TYPE_RALLY.
        mission_type: MavMissionType,
        /// The new plan.
        items: Arc<Vec<MissionItem>>,
    },
    /// The current item was changed by the ground (MISSION_SET_CURRENT or
    /// DO_SET_MISSION_CURRENT); `reset` asks to restart a completed mission.
    SetCurrent {
        /// The new current seq.
        seq: u16,
        /// Reset mission progress (DO_SET_MISSION_CURRENT param2 = 1).
        reset: bool,
    },
    /// An upload ended without replacing the mission (for the log and a
    /// STATUSTEXT); the active mission is untouched.
    UploadFailed {
        /// The result sent (or, for a partner's cancel, received).
        result: MavMissionResult,
        /// Why.
        reason: String,
    },
    /// Something the ground should be told in a STATUSTEXT.
    Notice(String),
}

/// The messages to send and the events produced by one input.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MissionOutput {
    /// Messages to send, in order.
    pub send: Vec<Outgoing>,
    /// Events, in order.
    pub events: Vec<MissionEvent>,
}

#[derive(Clone, Debug)]
struct Upload {
    partner: MavId,
    /// The plan being uploaded (mission, fence or rally).
    mission_type: MavMissionType,
    count: u16,
    next: u16,
    /// Encoding of the requests we send (true = MISSION_REQUEST_INT).
    int_mode: bool,
    /// Encoding of the items the partner has actually sent in this transfer.
    partner_int: Option<bool>,
    /// The INT start came from memory of an earlier transfer and is not yet
    /// confirmed: retries of seq 0 alternate encodings so a float-only
    /// client of the same ids still gets a MISSION_REQUEST.
    alternate_on_retry: bool,
    last_tx: f64,
    last_rx: f64,
    scratch: Vec<MissionItem>,
}

#[derive(Clone, Debug)]
struct Download {
    partner: MavId,
    mission_type: MavMissionType,
    items: Arc<Vec<MissionItem>>,
    last_rx: f64,
}

#[derive(Clone, Debug, Default)]
enum Transfer {
    #[default]
    Idle,
    Receiving(Upload),
    Sending(Download),
}

#[derive(Clone, Copy, Debug)]
struct LastUpload {
    partner: MavId,
    mission_type: MavMissionType,
    count: u16,
    opaque_id: u32,
}

/// The mission-protocol state of one link. Drive it with [`Self::handle`]
/// for every received message and [`Self::poll`] regularly (every 50 ms or
/// faster) for retries and timeouts.
#[derive(Clone, Debug)]
pub struct MissionLink {
    vehicle: MavId,
    transfer: Transfer,
    last_upload: Option<LastUpload>,
    int_peers: Vec<MavId>,
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

/// True for the plan types the vehicle keeps (mission, fence, rally).
fn kept(t: MavMissionType) -> bool {
    matches!(t, MISSION | FENCE | RALLY)
}

impl MissionLink {
    /// A link for the vehicle with ids `vehicle` (normally [`MavId::VEHICLE`]).
    pub fn new(vehicle: MavId) -> Self {
        MissionLink {
            vehicle,
            transfer: Transfer::Idle,
            last_upload: None,
            int_peers: Vec::new(),
        }
    }

    /// True while an upload or download is in progress on this link.
    pub fn is_busy(&self) -> bool {
        !matches!(self.transfer, Transfer::Idle)
    }

    /// True while an upload is in progress.
    pub fn is_receiving(&self) -> bool {
        matches!(self.transfer, Transfer::Receiving(_))
    }

    /// PX4's target rule for mission messages: our sysid or 0, and our
    /// compid, 0 or MAV_COMP_ID_MISSIONPLANNER.
    fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.vehicle.system || ts == 0)
            && (tc == self.vehicle.component || tc == 0 || tc == COMP_ID_MISSIONPLANNER)
    }

    fn remember_int_peer(&mut self, p: MavId) {
        if !self.int_peers.contains(&p) {
            // Bounded: a hostile stream of ids cannot grow it without limit.
            if self.int_peers.len() >= 16 {
                self.int_peers.remove(0);
            }
            self.int_peers.push(p);
        }
    }

    fn ack(
        out: &mut MissionOutput,
        to: MavId,
        result: MavMissionResult,
        mission_type: MavMissionType,
        opaque_id: u32,
    ) {
        out.send.push(Outgoing {
            dest: Dest::Peer(to),
            msg: MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: to.system,
                target_component: to.component,
                mavtype: result,
                mission_type,
                opaque_id,
            }),
        });
    }

    /// MISSION_ACK UNSUPPORTED: a mission type this vehicle does not keep
    /// (anything but mission, fence and rally).
    fn refuse_type(out: &mut MissionOutput, to: MavId, mission_type: MavMissionType) {
        Self::ack(
            out,
            to,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            mission_type,
            0,
        );
    }

    fn request(
        out: &mut MissionOutput,
        to: MavId,
        seq: u16,
        int_mode: bool,
        mission_type: MavMissionType,
    ) {
        let msg = if int_mode {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type,
            })
        } else {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type,
            })
        };
        out.send.push(Outgoing {
            dest: Dest::Peer(to),
            msg,
        });
    }

    fn fail(
        out: &mut MissionOutput,
        to: MavId,
        result: MavMissionResult,
        mission_type: MavMissionType,
        reason: String,
    ) {
        Self::ack(out, to, result, mission_type, 0);
        out.events
            .push(MissionEvent::UploadFailed { result, reason });
    }

    /// Process one received message from `from` at time `now_s` (monotonic
    /// seconds). Messages that are not mission messages, or not addressed to
    /// this vehicle, are ignored. Never panics.
    pub fn handle(
        &mut self,
        now_s: f64,
        from: MavId,
        msg: &MavMessage,
        store: &mut MissionStore,
    ) -> MissionOutput {
        let mut out = MissionOutput::default();
        match msg {
            MavMessage::MISSION_COUNT(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_count(now_s, from, d, store, &mut out)
            }
            MavMessage::MISSION_ITEM_INT(d) if self.for_us(d.target_system, d.target_component) => {
                self.remember_int_peer(from);
                self.on_item(now_s, from, MissionItem::from_int(d), true, store, &mut out)
            }
            MavMessage::MISSION_ITEM(d) if self.for_us(d.target_system, d.target_component) => self
                .on_item(
                    now_s,
                    from,
                    MissionItem::from_float(d),
                    false,
                    store,
                    &mut out,
                ),
            MavMessage::MISSION_REQUEST_INT(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.remember_int_peer(from);
                self.on_request(now_s, from, d.seq, d.mission_type, true, store, &mut out)
            }
            MavMessage::MISSION_REQUEST(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_request(now_s, from, d.seq, d.mission_type, false, store, &mut out)
            }
            MavMessage::MISSION_REQUEST_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.on_request_list(now_s, from, d.mission_type, store, &mut out)
            }
            MavMessage::MISSION_ACK(d) if self.for_us(d.target_system, d.target_component) => {
                self.on_ack(now_s, from, d.mavtype, &mut out)
            }
            MavMessage::MISSION_CLEAR_ALL(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.on_clear(from, d.mission_type, store, &mut out)
            }
            MavMessage::MISSION_SET_CURRENT(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                match store.set_current_seq(d.seq) {
                    Ok(()) => out.events.push(MissionEvent::SetCurrent {
                        seq: d.seq,
                        reset: false,
                    }),
                    Err(reason) => out.events.push(MissionEvent::Notice(format!(
                        "MISSION_SET_CURRENT refused: {reason}"
                    ))),
                }
                // Answer immediately, also on refusal (MAVSDK waits for a
                // MISSION_CURRENT and compares the seq).
                out.send.push(Outgoing {
                    dest: Dest::Broadcast,
                    msg: store.mission_current(),
                });
            }
            MavMessage::MISSION_REQUEST_PARTIAL_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                Self::ack(
                    &mut out,
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    d.mission_type,
                    0,
                )
            }
            MavMessage::MISSION_WRITE_PARTIAL_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                Self::ack(
                    &mut out,
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    d.mission_type,
                    0,
                )
            }
            _ => {}
        }
        out
    }

    fn on_clear(
        &mut self,
        from: MavId,
        mission_type: MavMissionType,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        // Every kept type can be cleared; ALL clears the three at once.
        match &self.transfer {
            Transfer::Receiving(_) => {
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    mission_type,
                    0,
                );
                return;
            }
            Transfer::Sending(d) if d.partner != from => {
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    mission_type,
                    0,
                );
                return;
            }
            _ => {}
        }
        self.transfer = Transfer::Idle;
        self.last_upload = None;
        let all = mission_type == MavMissionType::MAV_MISSION_TYPE_ALL;
        if all || mission_type == MISSION {
            store.clear();
            out.events.push(MissionEvent::Cleared);
        }
        for plan in [FENCE, RALLY] {
            if all || mission_type == plan {
                store.replace_plan(plan, Vec::new());
                out.events.push(MissionEvent::PlanReplaced {
                    mission_type: plan,
                    items: store.plan_items(plan).clone(),
                });
            }
        }
        Self::ack(
            out,
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type,
            0,
        );
    }

    /// Retries and timeouts at time `now_s`: re-send the outstanding request
    /// every [`RETRY_INTERVAL_S`]; abandon an upload (MISSION_ACK
    /// OPERATION_CANCELLED to the partner, active mission untouched) or a
    /// download after [`TRANSFER_TIMEOUT_S`] without a message from the
    /// partner.
    pub fn poll(&mut self, now_s: f64) -> MissionOutput {
        let mut out = MissionOutput::default();
        match &mut self.transfer {
            Transfer::Receiving(u) => {
                if now_s - u.last_rx >= TRANSFER_TIMEOUT_S - TIMER_EPS_S {
                    let (to, next, count, t) = (u.partner, u.next, u.count, u.mission_type);
                    self.transfer = Transfer::Idle;
                    Self::fail(
                        &mut out,
                        to,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        t,
                        format!("mission upload timed out waiting for item {next} of {count}"),
                    );
                } else if now_s - u.last_tx >= RETRY_INTERVAL_S - TIMER_EPS_S {
                    if u.alternate_on_retry && u.next == 0 {
                        u.int_mode = !u.int_mode;
                    }
                    Self::request(&mut out, u.partner, u.next, u.int_mode, u.mission_type);
                    u.last_tx = now_s;
                }
            }
            Transfer::Sending(d) => {
                if now_s - d.last_rx >= TRANSFER_TIMEOUT_S - TIMER_EPS_S {
                    self.transfer = Transfer::Idle;
                }
            }
            Transfer::Idle => {}
        }
        out
    }

    /// A MISSION_ITEM (39) or MISSION_ITEM_INT (73) from `from` that
    /// rust-mavlink could not decode (a frame, command or mission type it
    /// does not know), as its raw `payload`. The fields are read from the
    /// payload ([`RawItem::parse`]) and the item takes the same path as a
    /// decoded one: target check, transfer state, [`validate_item`], so an
    /// unknown frame is answered UNSUPPORTED_FRAME and an unknown command
    /// UNSUPPORTED during an upload, and the active mission is untouched.
    /// Other message ids produce nothing.
    pub fn handle_undecodable(
        &mut self,
        now_s: f64,
        from: MavId,
        msg_id: u32,
        payload: &[u8],
        store: &mut MissionStore,
    ) -> MissionOutput {
        let mut out = MissionOutput::default();
        let Some(raw) = RawItem::parse(msg_id, payload) else {
            return out;
        };
        if !self.for_us(raw.target_system, raw.target_component) {
            return out;
        }
        if raw.is_int {
            self.remember_int_peer(from);
        }
        self.on_item(now_s, from, raw.item, raw.is_int, store, &mut out);
        out
    }
}
