//! Download (vehicle -> ground): MISSION_REQUEST_LIST, MISSION_COUNT and
//! the items in the encoding asked for.

use super::super::dialect::{MavMessage, MavMissionResult, MavMissionType, MISSION_COUNT_DATA};
use super::super::{Dest, MavId, Outgoing};
use super::{kept, Download, MissionLink, MissionOutput, MissionStore, Transfer, MISSION};

impl MissionLink {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn on_request(
        &mut self,
        now_s: f64,
        from: MavId,
        seq: u16,
        mission_type: MavMissionType,
        is_int: bool,
        store: &MissionStore,
        out: &mut MissionOutput,
    ) {
        if !kept(mission_type) {
            Self::refuse_type(out, from, mission_type);
            return;
        }
        let items = match &mut self.transfer {
            Transfer::Receiving(_) => return, // not meaningful during an upload
            Transfer::Sending(d) if d.partner == from && d.mission_type == mission_type => {
                d.last_rx = now_s;
                d.items.clone()
            }
            Transfer::Sending(_) => {
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    mission_type,
                    0,
                );
                return;
            }
            Transfer::Idle => store.plan_items(mission_type).clone(),
        };
        // Only the mission has a current item.
        let current = if mission_type == MISSION {
            store.current_seq()
        } else {
            u16::MAX
        };
        match items.get(seq as usize) {
            Some(it) => {
                let msg = if is_int {
                    MavMessage::MISSION_ITEM_INT(it.to_int_msg(from, current))
                } else {
                    MavMessage::MISSION_ITEM(it.to_float_msg(from, current))
                };
                out.send.push(Outgoing {
                    dest: Dest::Peer(from),
                    msg,
                });
                if matches!(self.transfer, Transfer::Idle) {
                    // PX4 lets a client start a download with a request.
                    self.transfer = Transfer::Sending(Download {
                        partner: from,
                        mission_type,
                        items,
                        last_rx: now_s,
                    });
                }
            }
            None => {
                self.transfer = Transfer::Idle;
                Self::ack(
                    out,
                    from,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                    mission_type,
                    0,
                );
            }
        }
    }

    pub(super) fn on_request_list(
        &mut self,
        now_s: f64,
        from: MavId,
        mission_type: MavMissionType,
        store: &MissionStore,
        out: &mut MissionOutput,
    ) {
        if !kept(mission_type) {
            Self::refuse_type(out, from, mission_type);
            return;
        }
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
        let items = store.plan_items(mission_type).clone();
        out.send.push(Outgoing {
            dest: Dest::Peer(from),
            msg: MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: items.len() as u16,
                target_system: from.system,
                target_component: from.component,
                mission_type,
                opaque_id: store.plan_opaque_id(mission_type),
            }),
        });
        self.transfer = if items.is_empty() {
            Transfer::Idle // MAVSDK ACKs an empty list at once
        } else {
            Transfer::Sending(Download {
                partner: from,
                mission_type,
                items,
                last_rx: now_s,
            })
        };
    }
}
