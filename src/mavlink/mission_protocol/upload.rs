//! Upload (ground -> vehicle): MISSION_COUNT, the requests in either
//! encoding, the items into a scratch list, and the commit.

use super::super::dialect::MavMissionType;
use super::super::dialect::{MavMissionResult, MISSION_COUNT_DATA};
use super::super::MavId;
use super::{
    kept, plan_name, validate_item, validate_plan, LastUpload, MissionEvent, MissionItem,
    MissionLink, MissionOutput, MissionStore, Transfer, Upload, MISSION,
};

impl MissionLink {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn start_upload(
        &mut self,
        now_s: f64,
        from: MavId,
        mission_type: MavMissionType,
        count: u16,
        (int_mode, alternate): (bool, bool),
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        self.last_upload = None;
        self.transfer = Transfer::Idle;
        if count as usize > store.capacity() {
            Self::fail(
                out,
                from,
                MavMissionResult::MAV_MISSION_NO_SPACE,
                mission_type,
                format!(
                    "mission of {} items exceeds the capacity of {}",
                    count,
                    store.capacity()
                ),
            );
            return;
        }
        if count == 0 {
            // PX4: an empty upload clears the plan.
            if mission_type == MISSION {
                store.clear();
                out.events.push(MissionEvent::Cleared);
            } else {
                store.replace_plan(mission_type, Vec::new());
                out.events.push(MissionEvent::PlanReplaced {
                    mission_type,
                    items: store.plan_items(mission_type).clone(),
                });
            }
            Self::ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                mission_type,
                0,
            );
            return;
        }
        let up = Upload {
            partner: from,
            mission_type,
            count,
            next: 0,
            int_mode,
            partner_int: None,
            alternate_on_retry: alternate,
            last_tx: now_s,
            last_rx: now_s,
            scratch: Vec::with_capacity(count as usize),
        };
        Self::request(out, from, 0, int_mode, mission_type);
        self.transfer = Transfer::Receiving(up);
    }

    pub(super) fn on_count(
        &mut self,
        now_s: f64,
        from: MavId,
        d: &MISSION_COUNT_DATA,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        if !kept(d.mission_type) {
            Self::refuse_type(out, from, d.mission_type);
            return;
        }
        let t = d.mission_type;
        let remembered_int = self.int_peers.contains(&from);
        match &mut self.transfer {
            Transfer::Receiving(u) if u.partner == from => {
                if u.next == 0 || u.mission_type != t {
                    // Our first request was probably lost: start again,
                    // keeping what we learnt about the encoding.
                    let (im, alt) = (u.int_mode, u.alternate_on_retry && u.partner_int.is_none());
                    self.start_upload(now_s, from, t, d.count, (im, alt), store, out);
                } else {
                    let reason = format!(
                        "MISSION_COUNT in the middle of an upload (at item {} of {})",
                        u.next, u.count
                    );
                    let ut = u.mission_type;
                    self.transfer = Transfer::Idle;
                    Self::fail(out, from, MavMissionResult::MAV_MISSION_ERROR, ut, reason);
                }
            }
            Transfer::Receiving(_) => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, t, 0);
                out.events.push(MissionEvent::Notice(format!(
                    "mission upload from {}/{} refused: another upload is in progress",
                    from.system, from.component
                )));
            }
            Transfer::Sending(dl) if dl.partner != from => {
                Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, t, 0);
            }
            // Idle, or our download partner moved on (its final ACK was lost).
            _ => self.start_upload(
                now_s,
                from,
                t,
                d.count,
                (remembered_int, remembered_int),
                store,
                out,
            ),
        }
    }

    pub(super) fn on_item(
        &mut self,
        now_s: f64,
        from: MavId,
        item: MissionItem,
        is_int: bool,
        store: &mut MissionStore,
        out: &mut MissionOutput,
    ) {
        let Transfer::Receiving(u) = &mut self.transfer else {
            // Not receiving: a duplicate of the final item of the upload we
            // just committed is re-ACKed (its ACK was lost); late duplicates
            // of earlier items are dropped; anything else is told off.
            let t = super::plan_type(item.mission_type).unwrap_or(MISSION);
            match self.last_upload {
                Some(l) if l.partner == from && item.seq < l.count && l.mission_type == t => {
                    if item.seq + 1 == l.count {
                        Self::ack(
                            out,
                            from,
                            MavMissionResult::MAV_MISSION_ACCEPTED,
                            t,
                            l.opaque_id,
                        );
                    }
                }
                _ => Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, t, 0),
            }
            return;
        };
        let t = u.mission_type;
        if u.partner != from {
            Self::ack(out, from, MavMissionResult::MAV_MISSION_ERROR, t, 0);
            return;
        }
        u.last_rx = now_s;
        u.partner_int = Some(is_int);
        u.int_mode = is_int;
        u.alternate_on_retry = false;
        if item.mission_type != t as u8 {
            let reason = format!(
                "item {} has mission_type {} in a {} upload",
                item.seq,
                item.mission_type,
                plan_name(t)
            );
            self.transfer = Transfer::Idle;
            Self::fail(out, from, MavMissionResult::MAV_MISSION_ERROR, t, reason);
            return;
        }
        if item.seq < u.next {
            return; // a duplicate answer to a retried request
        }
        if item.seq > u.next {
            Self::request(out, from, u.next, u.int_mode, t);
            u.last_tx = now_s;
            return;
        }
        if let Err((result, reason)) = validate_item(&item, u.count) {
            self.transfer = Transfer::Idle;
            Self::fail(out, from, result, t, reason);
            return;
        }
        u.scratch.push(item);
        if u.next + 1 < u.count {
            u.next += 1;
            Self::request(out, from, u.next, u.int_mode, t);
            u.last_tx = now_s;
            return;
        }
        // Complete: check the plan as a whole, then commit.
        let count = u.count;
        let items = std::mem::take(&mut u.scratch);
        self.transfer = Transfer::Idle;
        if let Err((result, reason)) = validate_plan(&items, t) {
            Self::fail(out, from, result, t, reason);
            return;
        }
        store.replace_plan(t, items);
        let opaque_id = store.plan_opaque_id(t);
        Self::ack(
            out,
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            t,
            opaque_id,
        );
        self.last_upload = Some(LastUpload {
            partner: from,
            mission_type: t,
            count,
            opaque_id,
        });
        out.events.push(if t == MISSION {
            MissionEvent::MissionReplaced {
                items: store.items().clone(),
                opaque_id,
                current: store.current_seq(),
            }
        } else {
            MissionEvent::PlanReplaced {
                mission_type: t,
                items: store.plan_items(t).clone(),
            }
        });
    }

    pub(super) fn on_ack(
        &mut self,
        now_s: f64,
        from: MavId,
        result: MavMissionResult,
        out: &mut MissionOutput,
    ) {
        match &mut self.transfer {
            Transfer::Receiving(u) if u.partner == from => match result {
                MavMissionResult::MAV_MISSION_ACCEPTED => u.last_rx = now_s,
                MavMissionResult::MAV_MISSION_UNSUPPORTED => {
                    // "I do not speak that encoding" (MAVSDK on a float
                    // request): switch and re-request the same seq. If the
                    // partner already sent items, their encoding wins (a
                    // stale second UNSUPPORTED must not toggle back).
                    u.last_rx = now_s;
                    u.int_mode = u.partner_int.unwrap_or(!u.int_mode);
                    u.alternate_on_retry = false;
                    Self::request(out, from, u.next, u.int_mode, u.mission_type);
                    u.last_tx = now_s;
                }
                other => {
                    self.transfer = Transfer::Idle;
                    out.events.push(MissionEvent::UploadFailed {
                        result: other,
                        reason: format!("upload ended by the ground station ({other:?})"),
                    });
                }
            },
            Transfer::Sending(d) if d.partner == from => self.transfer = Transfer::Idle,
            _ => {}
        }
    }
}
