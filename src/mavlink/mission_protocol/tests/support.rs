//! What the mission-protocol tests share: the frames a ground station
//! sends, simulated MAVSDK and pymavlink clients, whole uploads and
//! downloads, and one-reply checks.

use super::super::*;
use crate::mavlink::dialect::*;

pub(super) const PYMAV: MavId = MavId::new(255, 0);

pub(super) const MAVSDK: MavId = MavId::new(245, 190);

pub(super) const V: MavId = MavId::VEHICLE;

pub(super) const ACCEPTED: MavMissionResult = MavMissionResult::MAV_MISSION_ACCEPTED;

pub(super) fn count(n: u16, ty: MavMissionType) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: ty,
        opaque_id: 0,
    })
}

pub(super) fn item_msg(item: &MISSION_ITEM_INT_DATA) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(item.clone())
}

pub(super) fn ack_msg(r: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: r,
        mission_type: MISSION,
        opaque_id: 0,
    })
}

/// What MAVSDK uploads for a waypoint (MAVSDK `mission_impl.cpp`: MISSION_ITEM_INT, GLOBAL_RELATIVE_ALT_INT).
pub(super) fn wp_int(seq: u16, lat: f64, lon: f64, alt: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: 3.0,
        param3: 0.0,
        param4: f32::NAN,
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: alt,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        current: u8::from(seq == 0),
        autocontinue: 1,
        mission_type: MISSION,
    }
}

/// The MAVSDK probe mission: WP, SPEED (z NaN), WP, SPEED, RTL (NaN x4).
pub(super) fn mavsdk_mission() -> Vec<MISSION_ITEM_INT_DATA> {
    let speed = |seq| MISSION_ITEM_INT_DATA {
        param1: 1.0,
        param2: 5.0,
        param3: -1.0,
        param4: 0.0,
        x: 0,
        y: 0,
        z: f32::NAN,
        seq,
        command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        frame: MavFrame::MAV_FRAME_MISSION,
        current: 0,
        autocontinue: 1,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    };
    let rtl = MISSION_ITEM_INT_DATA {
        param1: f32::NAN,
        param2: f32::NAN,
        param3: f32::NAN,
        param4: f32::NAN,
        seq: 4,
        command: MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        frame: MavFrame::MAV_FRAME_MISSION,
        autocontinue: 1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    };
    vec![
        wp_int(0, 47.397742, 8.545594, 10.0),
        speed(1),
        wp_int(2, 47.398, 8.5459, 10.0),
        speed(3),
        rtl,
    ]
}

/// What a classic pymavlink script uploads: float MISSION_ITEM, frame 3.
pub(super) fn wp_float(seq: u16, lat: f32, lon: f32, alt: f32) -> MISSION_ITEM_DATA {
    MISSION_ITEM_DATA {
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: lat,
        y: lon,
        z: alt,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 0,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        current: 0,
        autocontinue: 1,
        mission_type: MISSION,
    }
}

/// A simulated ground station: answers requests from its item lists the
/// way MAVSDK (INT only, ACK UNSUPPORTED to float requests) or a classic
/// pymavlink loop (answers MISSION_REQUEST only) does.
pub(super) struct Client {
    pub(super) id: MavId,
    pub(super) int_items: Vec<MISSION_ITEM_INT_DATA>,
    pub(super) float_items: Vec<MISSION_ITEM_DATA>,
    pub(super) acks: Vec<MISSION_ACK_DATA>,
    pub(super) requests: Vec<(u16, bool)>,
    pub(super) unsupported_sent: usize,
}

impl Client {
    pub(super) fn mavsdk(items: Vec<MISSION_ITEM_INT_DATA>) -> Self {
        Client {
            id: MAVSDK,
            int_items: items,
            float_items: vec![],
            acks: vec![],
            requests: vec![],
            unsupported_sent: 0,
        }
    }
    pub(super) fn pymavlink(items: Vec<MISSION_ITEM_DATA>) -> Self {
        Client {
            id: PYMAV,
            int_items: vec![],
            float_items: items,
            acks: vec![],
            requests: vec![],
            unsupported_sent: 0,
        }
    }
    pub(super) fn respond(&mut self, m: &MavMessage) -> Option<MavMessage> {
        match m {
            MavMessage::MISSION_REQUEST_INT(r) => {
                self.requests.push((r.seq, true));
                self.int_items
                    .get(r.seq as usize)
                    .map(|i| MavMessage::MISSION_ITEM_INT(i.clone()))
            }
            MavMessage::MISSION_REQUEST(r) => {
                self.requests.push((r.seq, false));
                if self.float_items.is_empty() {
                    self.unsupported_sent += 1;
                    Some(ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED))
                } else {
                    self.float_items
                        .get(r.seq as usize)
                        .map(|i| MavMessage::MISSION_ITEM(i.clone()))
                }
            }
            MavMessage::MISSION_ACK(a) => {
                self.acks.push(a.clone());
                None
            }
            _ => None,
        }
    }
    pub(super) fn n(&self) -> u16 {
        self.int_items.len().max(self.float_items.len()) as u16
    }
}

/// Run an upload to completion (no loss), returning the events.
pub(super) fn upload(
    link: &mut MissionLink,
    store: &mut MissionStore,
    c: &mut Client,
    t: f64,
) -> Vec<MissionEvent> {
    upload_plan(link, store, c, t, MISSION)
}

pub(super) fn upload_plan(
    link: &mut MissionLink,
    store: &mut MissionStore,
    c: &mut Client,
    t: f64,
    plan: MavMissionType,
) -> Vec<MissionEvent> {
    let mut events = vec![];
    let mut queue = vec![count(c.n(), plan)];
    let mut steps = 0;
    while let Some(m) = queue.pop() {
        steps += 1;
        assert!(steps < 100_000, "upload does not terminate");
        let out = link.handle(t, c.id, &m, store);
        events.extend(out.events);
        for o in out.send {
            assert_eq!(o.dest, Dest::Peer(c.id), "reply goes to the sender");
            if let Some(r) = c.respond(&o.msg) {
                queue.push(r);
            }
        }
    }
    events
}

pub(super) fn mission_a(store: &mut MissionStore, link: &mut MissionLink) -> Arc<Vec<MissionItem>> {
    let mut c = Client::mavsdk(mavsdk_mission());
    upload(link, store, &mut c, 0.0);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    store.items().clone()
}

pub(super) fn only_ack(out: &MissionOutput) -> MISSION_ACK_DATA {
    assert_eq!(out.send.len(), 1, "{out:?}");
    match &out.send[0].msg {
        MavMessage::MISSION_ACK(a) => a.clone(),
        m => panic!("expected MISSION_ACK, got {m:?}"),
    }
}

pub(super) fn only_request(out: &MissionOutput) -> (u16, bool) {
    assert_eq!(out.send.len(), 1, "{out:?}");
    match &out.send[0].msg {
        MavMessage::MISSION_REQUEST(r) => (r.seq, false),
        MavMessage::MISSION_REQUEST_INT(r) => (r.seq, true),
        m => panic!("expected a request, got {m:?}"),
    }
}

pub(super) fn check_code(it: &MISSION_ITEM_INT_DATA, code: MavMissionResult) {
    let mut item = MissionItem::from_int(it);
    item.seq = 0;
    assert_eq!(
        validate_item(&item, 3).map_err(|e| e.0),
        Err(code),
        "{it:?}"
    );
}
