//! The vehicle's active mission and its progress ([`MissionStore`], shared by
//! every link) and DO_SET_MISSION_CURRENT as a command.

use std::sync::Arc;

use super::super::dialect::{
    MavMessage, MavMissionType, MavResult, MissionState, MISSION_CURRENT_DATA,
    MISSION_ITEM_REACHED_DATA,
};
use super::super::{Dest, Outgoing};
use super::validate::is_integer;
use super::{mission_opaque_id, MissionEvent, MissionItem, DEFAULT_CAPACITY};

/// A stored geofence or rally plan: the items as uploaded and their opaque id.
#[derive(Clone, Debug, Default)]
struct Plan {
    items: Arc<Vec<MissionItem>>,
    opaque_id: u32,
}

/// A seq beyond the stored mission (MISSION_SET_CURRENT, progress).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("mission item {seq} does not exist (the mission has {len} items)")]
pub struct NoSuchItem {
    /// The seq asked for.
    pub seq: u16,
    /// Items in the mission.
    pub len: usize,
}

/// The vehicle's active mission and its progress, and its geofence and
/// rally points, shared by every link.
#[derive(Clone, Debug)]
pub struct MissionStore {
    fence: Plan,
    rally: Plan,
    items: Arc<Vec<MissionItem>>,
    opaque_id: u32,
    current: u16,
    state: MissionState,
    mission_mode: u8,
    capacity: usize,
    reached: ReachedRepeater,
}

impl Default for MissionStore {
    fn default() -> Self {
        Self::new(DEFAULT_CAPACITY)
    }
}

impl MissionStore {
    /// An empty store holding at most `capacity` items (clamped to the
    /// protocol's u16 count).
    pub fn new(capacity: usize) -> Self {
        MissionStore {
            fence: Plan::default(),
            rally: Plan::default(),
            items: Arc::new(Vec::new()),
            opaque_id: 0,
            current: 0,
            state: MissionState::MISSION_STATE_NO_MISSION,
            mission_mode: 0,
            capacity: capacity.min(u16::MAX as usize),
            reached: ReachedRepeater::default(),
        }
    }

    /// The active mission (cheap to clone: shared).
    pub fn items(&self) -> &Arc<Vec<MissionItem>> {
        &self.items
    }

    /// Number of items in the active mission.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when there is no mission.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Largest mission accepted.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The opaque id of the active mission (0 when empty).
    pub fn opaque_id(&self) -> u32 {
        self.opaque_id
    }

    /// The seq the vehicle is executing / flying to.
    pub fn current_seq(&self) -> u16 {
        self.current
    }

    /// The mission state last reported by the autopilot.
    pub fn state(&self) -> MissionState {
        self.state
    }

    /// Set the current seq (autopilot progress, MISSION_SET_CURRENT); an
    /// out-of-range seq is refused with a reason and changes nothing.
    pub fn set_current_seq(&mut self, seq: u16) -> Result<(), NoSuchItem> {
        if (seq as usize) < self.items.len() {
            self.current = seq;
            Ok(())
        } else {
            Err(NoSuchItem {
                seq,
                len: self.items.len(),
            })
        }
    }

    /// Record the autopilot's mission state and mode for MISSION_CURRENT
    /// (`mission_mode`: 0 unknown, 1 in MISSION mode, 2 suspended).
    pub fn set_progress(&mut self, state: MissionState, mission_mode: u8) {
        self.state = state;
        self.mission_mode = mission_mode;
    }

    /// Replace the active mission (a completed, validated upload); the
    /// current item becomes the first one flagged `current`, else 0, and the
    /// state NOT_STARTED (so no client sees the new mission as finished).
    pub fn replace(&mut self, items: Vec<MissionItem>) {
        self.opaque_id = mission_opaque_id(&items);
        self.current = items
            .iter()
            .position(|i| i.current != 0)
            .unwrap_or(0)
            .min(u16::MAX as usize) as u16;
        self.state = if items.is_empty() {
            MissionState::MISSION_STATE_NO_MISSION
        } else {
            MissionState::MISSION_STATE_NOT_STARTED
        };
        self.items = Arc::new(items);
        self.reached.reset();
    }

    /// Item `seq` was reached at `now_s` (wall seconds, the clock of the
    /// clients' own timeouts): the MISSION_ITEM_REACHED to broadcast now;
    /// [`Self::poll_reached`] repeats it as PX4 does ([`ReachedRepeater`]).
    pub fn item_reached(&mut self, seq: u16, now_s: f64) -> MavMessage {
        self.reached.reached(seq, now_s)
    }

    /// The repetition of the last MISSION_ITEM_REACHED due at `now_s`, if
    /// any. A new or cleared mission stops the repetitions.
    pub fn poll_reached(&mut self, now_s: f64) -> Option<MavMessage> {
        self.reached.poll(now_s)
    }

    /// The last item reached in the active mission, if any.
    pub fn last_reached(&self) -> Option<u16> {
        self.reached.last_reached()
    }

    /// Remove the mission.
    pub fn clear(&mut self) {
        self.replace(Vec::new());
    }

    /// The stored plan of type `t` (mission, fence or rally; ALL reads as
    /// the mission).
    pub fn plan_items(&self, t: MavMissionType) -> &Arc<Vec<MissionItem>> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_FENCE => &self.fence.items,
            MavMissionType::MAV_MISSION_TYPE_RALLY => &self.rally.items,
            _ => &self.items,
        }
    }

    /// The opaque id of the stored plan of type `t` (0 when empty).
    pub fn plan_opaque_id(&self, t: MavMissionType) -> u32 {
        match t {
            MavMissionType::MAV_MISSION_TYPE_FENCE => self.fence.opaque_id,
            MavMissionType::MAV_MISSION_TYPE_RALLY => self.rally.opaque_id,
            _ => self.opaque_id,
        }
    }

    /// Replace the stored plan of type `t` (a completed, validated upload;
    /// empty clears it). The mission goes through [`Self::replace`].
    pub fn replace_plan(&mut self, t: MavMissionType, items: Vec<MissionItem>) {
        let plan = match t {
            MavMissionType::MAV_MISSION_TYPE_FENCE => &mut self.fence,
            MavMissionType::MAV_MISSION_TYPE_RALLY => &mut self.rally,
            _ => return self.replace(items),
        };
        plan.opaque_id = mission_opaque_id(&items);
        plan.items = Arc::new(items);
    }

    /// MISSION_CURRENT as streamed at 1 Hz and sent on every change:
    /// `total` is UINT16_MAX without a mission (as PX4 sends it).
    pub fn mission_current(&self) -> MavMessage {
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: self.current,
            total: if self.items.is_empty() {
                u16::MAX
            } else {
                self.items.len() as u16
            },
            mission_state: self.state,
            mission_mode: self.mission_mode,
            mission_id: self.opaque_id,
            fence_id: self.fence.opaque_id,
            rally_points_id: self.rally.opaque_id,
        })
    }
}

/// The outcome of a mission-related command, for the command protocol to
/// turn into exactly one COMMAND_ACK.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandOutcome {
    /// The COMMAND_ACK result.
    pub result: MavResult,
    /// Why it was refused (for a STATUSTEXT), if it was.
    pub reason: Option<String>,
    /// Messages to send besides the ACK (MISSION_CURRENT).
    pub send: Vec<Outgoing>,
    /// Events for the autopilot.
    pub events: Vec<MissionEvent>,
}

/// MAV_CMD_DO_SET_MISSION_CURRENT (224) as a command: `param1` the seq to
/// continue at (-1 or NaN: keep the current item), `param2` 1 to reset the
/// mission's progress (restart a completed mission). ACCEPTED changes the
/// current item and broadcasts MISSION_CURRENT; anything invalid is DENIED
/// with a reason and changes nothing.
pub fn do_set_mission_current(
    store: &mut MissionStore,
    param1: f32,
    param2: f32,
) -> CommandOutcome {
    let deny = |reason: String| CommandOutcome {
        result: MavResult::MAV_RESULT_DENIED,
        reason: Some(reason),
        send: Vec::new(),
        events: Vec::new(),
    };
    let reset = match param2 {
        v if v.is_nan() => false,
        0.0 => false,
        1.0 => true,
        v => {
            return deny(format!(
                "DO_SET_MISSION_CURRENT: reset (param2) must be 0 or 1, got {v}"
            ))
        }
    };
    if store.is_empty() {
        return deny("DO_SET_MISSION_CURRENT: no mission".to_string());
    }
    let seq = if param1.is_nan() || param1 == -1.0 {
        store.current_seq()
    } else if is_integer(param1) && param1 >= 0.0 && (param1 as usize) < store.len() {
        param1 as u16
    } else {
        return deny(format!(
            "DO_SET_MISSION_CURRENT: item {} does not exist (the mission has {} items)",
            param1,
            store.len()
        ));
    };
    // In range by construction.
    let _ = store.set_current_seq(seq);
    CommandOutcome {
        result: MavResult::MAV_RESULT_ACCEPTED,
        reason: None,
        send: vec![Outgoing {
            dest: Dest::Broadcast,
            msg: store.mission_current(),
        }],
        events: vec![MissionEvent::SetCurrent { seq, reset }],
    }
}

/// Interval between repetitions of the last MISSION_ITEM_REACHED, s (PX4
/// `MavlinkMissionManager::send`: its 1 Hz slow rate limiter).
pub const REACHED_REPEAT_INTERVAL_S: f64 = 1.0;
/// How many times the last MISSION_ITEM_REACHED is repeated after the first
/// send (PX4: 10).
pub const REACHED_REPEATS: u8 = 10;

/// Repeats the last MISSION_ITEM_REACHED as PX4 does: sent once when the item
/// is reached, then again every [`REACHED_REPEAT_INTERVAL_S`] up to
/// [`REACHED_REPEATS`] times, so a lost datagram does not leave a client
/// without it. MAVSDK needs a reached seq >= 0 before it reports a mission
/// finished (`mission_impl.cpp`) and only stores the latest seq, so the
/// repetitions are harmless. Pure: the caller passes the time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReachedRepeater {
    last: Option<ReachedState>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct ReachedState {
    seq: u16,
    last_sent_s: f64,
    repeats_left: u8,
}

impl ReachedRepeater {
    /// Item `seq` was reached at `now_s`: the message to send now; the
    /// repetitions of any earlier item stop.
    pub fn reached(&mut self, seq: u16, now_s: f64) -> MavMessage {
        self.last = Some(ReachedState {
            seq,
            last_sent_s: now_s,
            repeats_left: REACHED_REPEATS,
        });
        Self::message(seq)
    }

    /// The repetition due at `now_s`, if any.
    pub fn poll(&mut self, now_s: f64) -> Option<MavMessage> {
        let s = self.last.as_mut()?;
        // A non-finite clock is ignored; one that jumped back re-arms the
        // interval, it does not fire early.
        if !now_s.is_finite() {
            return None;
        }
        if s.last_sent_s.is_nan() || now_s < s.last_sent_s {
            s.last_sent_s = now_s;
            return None;
        }
        if s.repeats_left == 0 || now_s - s.last_sent_s < REACHED_REPEAT_INTERVAL_S - 1e-9 {
            return None;
        }
        s.repeats_left -= 1;
        s.last_sent_s = now_s;
        Some(Self::message(s.seq))
    }

    /// Forget the last reached item (new mission, mission cleared): nothing
    /// of the old mission is repeated, or MAVSDK could see the new one
    /// finished at once.
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The last reached seq while repetitions are pending or done.
    pub fn last_reached(&self) -> Option<u16> {
        self.last.map(|s| s.seq)
    }

    fn message(seq: u16) -> MavMessage {
        MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq })
    }
}
