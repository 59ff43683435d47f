//! Unit tests of the mission protocol: uploads in both encodings, downloads,
//! clear, set-current, validation codes, retries and timeouts.

use super::super::dialect::*;
use super::*;
use ::mavlink::Message;

const PYMAV: MavId = MavId::new(255, 0);
const MAVSDK: MavId = MavId::new(245, 190);
const V: MavId = MavId::VEHICLE;
const ACCEPTED: MavMissionResult = MavMissionResult::MAV_MISSION_ACCEPTED;

fn count(n: u16, ty: MavMissionType) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: ty,
        opaque_id: 0,
    })
}

fn item_msg(item: &MISSION_ITEM_INT_DATA) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(item.clone())
}

fn ack_msg(r: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: r,
        mission_type: MISSION,
        opaque_id: 0,
    })
}

/// What MAVSDK uploads for a waypoint (MAVSDK `mission_impl.cpp`: MISSION_ITEM_INT, GLOBAL_RELATIVE_ALT_INT).
fn wp_int(seq: u16, lat: f64, lon: f64, alt: f32) -> MISSION_ITEM_INT_DATA {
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
fn mavsdk_mission() -> Vec<MISSION_ITEM_INT_DATA> {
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
fn wp_float(seq: u16, lat: f32, lon: f32, alt: f32) -> MISSION_ITEM_DATA {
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
struct Client {
    id: MavId,
    int_items: Vec<MISSION_ITEM_INT_DATA>,
    float_items: Vec<MISSION_ITEM_DATA>,
    acks: Vec<MISSION_ACK_DATA>,
    requests: Vec<(u16, bool)>,
    unsupported_sent: usize,
}

impl Client {
    fn mavsdk(items: Vec<MISSION_ITEM_INT_DATA>) -> Self {
        Client {
            id: MAVSDK,
            int_items: items,
            float_items: vec![],
            acks: vec![],
            requests: vec![],
            unsupported_sent: 0,
        }
    }
    fn pymavlink(items: Vec<MISSION_ITEM_DATA>) -> Self {
        Client {
            id: PYMAV,
            int_items: vec![],
            float_items: items,
            acks: vec![],
            requests: vec![],
            unsupported_sent: 0,
        }
    }
    fn respond(&mut self, m: &MavMessage) -> Option<MavMessage> {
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
    fn n(&self) -> u16 {
        self.int_items.len().max(self.float_items.len()) as u16
    }
}

/// Run an upload to completion (no loss), returning the events.
fn upload(
    link: &mut MissionLink,
    store: &mut MissionStore,
    c: &mut Client,
    t: f64,
) -> Vec<MissionEvent> {
    upload_plan(link, store, c, t, MISSION)
}

fn upload_plan(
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

fn mission_a(store: &mut MissionStore, link: &mut MissionLink) -> Arc<Vec<MissionItem>> {
    let mut c = Client::mavsdk(mavsdk_mission());
    upload(link, store, &mut c, 0.0);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    store.items().clone()
}

fn only_ack(out: &MissionOutput) -> MISSION_ACK_DATA {
    assert_eq!(out.send.len(), 1, "{out:?}");
    match &out.send[0].msg {
        MavMessage::MISSION_ACK(a) => a.clone(),
        m => panic!("expected MISSION_ACK, got {m:?}"),
    }
}

fn only_request(out: &MissionOutput) -> (u16, bool) {
    assert_eq!(out.send.len(), 1, "{out:?}");
    match &out.send[0].msg {
        MavMessage::MISSION_REQUEST(r) => (r.seq, false),
        MavMessage::MISSION_REQUEST_INT(r) => (r.seq, true),
        m => panic!("expected a request, got {m:?}"),
    }
}

#[test]
fn crc32_matches_the_ieee_check_value() {
    let mut c = Crc32::new();
    c.update(b"123456789");
    assert_eq!(c.finish(), 0xCBF4_3926);
    assert_eq!(Crc32::new().finish(), 0);
}

#[test]
fn px4_style_float_upload_completes() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = vec![
        wp_float(0, 47.3977, 8.5456, 5.0),
        wp_float(1, 47.3978, 8.5457, 5.0),
        wp_float(2, 47.3979, 8.5458, 5.0),
    ];
    let mut c = Client::pymavlink(items.clone());
    let ev = upload(&mut link, &mut store, &mut c, 1.0);
    // Only float requests, in order, one per item.
    assert_eq!(c.requests, vec![(0, false), (1, false), (2, false)]);
    assert_eq!(c.acks.len(), 1);
    assert_eq!(c.acks[0].mavtype, ACCEPTED);
    assert_eq!(c.acks[0].opaque_id, store.opaque_id());
    assert_ne!(store.opaque_id(), 0);
    assert_eq!(store.len(), 3);
    assert_eq!(store.state(), MissionState::MISSION_STATE_NOT_STARTED);
    let stored: Vec<_> = items.iter().map(MissionItem::from_float).collect();
    assert_eq!(**store.items(), stored);
    assert!(
        matches!(&ev[..], [MissionEvent::MissionReplaced { opaque_id, current: 0, .. }] if *opaque_id == store.opaque_id())
    );
    assert!(!link.is_busy());
    let Some(ItemPosition::Global {
        lat_deg,
        relative_to_home: true,
        ..
    }) = store.items()[1].position()
    else {
        panic!("frame 3 is a relative-altitude global position")
    };
    assert_eq!(lat_deg, 47.3978f32 as f64);
}

#[test]
fn mavsdk_int_upload_switches_on_unsupported_and_completes() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let mut c = Client::mavsdk(mavsdk_mission());
    upload(&mut link, &mut store, &mut c, 0.0);
    // PX4-style float request first, UNSUPPORTED, then INT for the same seq.
    assert_eq!(c.requests[0], (0, false));
    assert_eq!(c.requests[1], (0, true));
    assert_eq!(c.unsupported_sent, 1);
    assert!(c.requests[1..].iter().all(|r| r.1));
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.len(), 5);
    // The link now knows this peer speaks INT: the next upload starts INT.
    let mut c2 = Client::mavsdk(mavsdk_mission());
    upload(&mut link, &mut store, &mut c2, 10.0);
    assert_eq!(c2.requests[0], (0, true));
    assert_eq!(c2.unsupported_sent, 0);
    assert_eq!(c2.acks.last().unwrap().mavtype, ACCEPTED);
}

#[test]
fn upload_of_2000_items_and_no_space_above() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items: Vec<_> = (0..2000u16)
        .map(|s| wp_int(s, 47.0 + s as f64 * 1e-5, 8.0, 10.0 + (s % 7) as f32))
        .collect();
    let mut c = Client::mavsdk(items.clone());
    upload(&mut link, &mut store, &mut c, 0.0);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.len(), 2000);
    let before = store.items().clone();
    let id = store.opaque_id();
    let out = link.handle(1.0, MAVSDK, &count(2001, MISSION), &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_NO_SPACE
    );
    assert!(!link.is_busy());
    assert_eq!(store.items(), &before);
    assert_eq!(store.opaque_id(), id);
    let out = link.handle(1.0, MAVSDK, &count(u16::MAX, MISSION), &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_NO_SPACE
    );
}

#[test]
fn invalid_item_mid_upload_is_refused_and_old_mission_kept() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    let id = store.opaque_id();
    let mut bad = mavsdk_mission();
    bad[2].x = 950_000_000; // 95 deg latitude
    let mut c = Client::mavsdk(bad);
    let ev = upload(&mut link, &mut store, &mut c, 5.0);
    assert_eq!(
        c.acks.last().unwrap().mavtype,
        MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
    );
    assert!(matches!(
        &ev[..],
        [MissionEvent::UploadFailed {
            result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ..
        }]
    ));
    assert_eq!(store.items(), &a);
    assert_eq!(store.opaque_id(), id);
    assert!(!link.is_busy());
    // The requests stopped at the bad item.
    assert_eq!(c.requests.last().unwrap().0, 2);
}

fn check_code(it: &MISSION_ITEM_INT_DATA, code: MavMissionResult) {
    let mut item = MissionItem::from_int(it);
    item.seq = 0;
    assert_eq!(
        validate_item(&item, 3).map_err(|e| e.0),
        Err(code),
        "{it:?}"
    );
}

#[test]
fn every_validation_rule_has_its_code() {
    use MavMissionResult as R;
    let wp = wp_int(0, 47.0, 8.0, 10.0);
    assert!(validate_item(&MissionItem::from_int(&wp), 1).is_ok());
    let mut it = wp.clone();
    it.param1 = -1.0;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM1);
    it = wp.clone();
    it.param2 = f32::INFINITY;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM2);
    it = wp.clone();
    it.param4 = f32::NEG_INFINITY;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM4);
    it = wp.clone();
    it.y = -1_800_000_001;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM6_Y);
    it = wp.clone();
    it.z = f32::NAN;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM7);
    it = wp.clone();
    it.frame = MavFrame::MAV_FRAME_MISSION;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
    it = wp.clone();
    it.frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED_FRAME);
    // PX4 refuses LOITER_TURNS in a mission, and fence items in a mission.
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_NAV_LOITER_TURNS;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED);
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION;
    check_code(&it, R::MAV_MISSION_UNSUPPORTED);
    // PX4 stores gimbal and camera items (MAVSDK adds them to every plan).
    for c in [
        MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
        MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
        MavCmd::MAV_CMD_VIDEO_START_CAPTURE,
        MavCmd::MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    ] {
        it = wp.clone();
        it.command = c;
        it.frame = MavFrame::MAV_FRAME_MISSION;
        assert!(
            validate_item(&MissionItem::from_int(&it), 1).is_ok(),
            "{c:?}"
        );
    }
    // DO_JUMP: target inside the mission, integer repeat count >= -1.
    it = wp.clone();
    it.command = MavCmd::MAV_CMD_DO_JUMP;
    it.frame = MavFrame::MAV_FRAME_MISSION;
    it.param1 = 0.0;
    it.param2 = 2.0;
    assert!(validate_item(&MissionItem::from_int(&it), 1).is_ok());
    it.param1 = 3.0;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM1);
    it.param1 = 0.0;
    it.param2 = 0.5;
    check_code(&it, R::MAV_MISSION_INVALID_PARAM2);
    // NaN hold / radius / yaw are "default": accepted.
    it = wp.clone();
    it.param1 = f32::NAN;
    it.param2 = f32::NAN;
    assert!(validate_item(&MissionItem::from_int(&it), 1).is_ok());
    // Float encoding: non-finite latitude.
    let mut f = wp_float(0, f32::NAN, 8.0, 5.0);
    assert_eq!(
        validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM5_X)
    );
    f.x = 47.0;
    f.y = 180.5;
    assert_eq!(
        validate_item(&MissionItem::from_float(&f), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM6_Y)
    );
    // Local frames: finite metres.
    let mut l = wp_float(0, 3.0, 4.0, 5.0);
    l.frame = MavFrame::MAV_FRAME_LOCAL_ENU;
    assert!(validate_item(&MissionItem::from_float(&l), 1).is_ok());
    assert_eq!(
        MissionItem::from_float(&l).position(),
        Some(ItemPosition::LocalEnu {
            east_m: 3.0,
            north_m: 4.0,
            up_m: 5.0
        })
    );
    l.y = f32::INFINITY;
    assert_eq!(
        validate_item(&MissionItem::from_float(&l), 1).map_err(|e| e.0),
        Err(R::MAV_MISSION_INVALID_PARAM6_Y)
    );
    // Takeoff and land with all-NaN params (MAVSDK) are fine; land z NaN too.
    for c in [MavCmd::MAV_CMD_NAV_TAKEOFF, MavCmd::MAV_CMD_NAV_LAND] {
        let mut t = wp.clone();
        t.command = c;
        t.param1 = f32::NAN;
        t.param2 = f32::NAN;
        t.param3 = f32::NAN;
        t.param4 = f32::NAN;
        assert!(validate_item(&MissionItem::from_int(&t), 1).is_ok());
    }
    let mut land = wp.clone();
    land.command = MavCmd::MAV_CMD_NAV_LAND;
    land.z = f32::NAN;
    assert!(validate_item(&MissionItem::from_int(&land), 1).is_ok());
    // NAV_DELAY needs a real delay.
    let mut d = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_DELAY,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 2.0,
        param2: -1.0,
        param3: -1.0,
        param4: -1.0,
        ..Default::default()
    };
    assert!(validate_item(&MissionItem::from_int(&d), 1).is_ok());
    d.param1 = -1.0;
    check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
    d.param1 = f32::NAN;
    check_code(&d, R::MAV_MISSION_INVALID_PARAM1);
    // DO_CHANGE_SPEED.
    let mut s = mavsdk_mission()[1].clone();
    s.param1 = 7.0;
    check_code(&s, R::MAV_MISSION_INVALID_PARAM1);
    s = mavsdk_mission()[1].clone();
    s.param2 = -3.0;
    check_code(&s, R::MAV_MISSION_INVALID_PARAM2);
    s.param2 = -1.0;
    assert!(validate_item(&MissionItem::from_int(&s), 1).is_ok());
    // DO_SET_MISSION_CURRENT as an item: target inside the mission.
    let mut j = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 2.0,
        ..Default::default()
    };
    assert!(validate_item(&MissionItem::from_int(&j), 3).is_ok());
    j.param1 = 3.0;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
    j.param1 = 1.5;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM1);
    j.param1 = 0.0;
    j.param2 = 2.0;
    check_code(&j, R::MAV_MISSION_INVALID_PARAM2);
}

#[test]
fn control_rate_item_bounds() {
    use MavMissionResult as R;
    let rate = |p1: f32, p2: f32| MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_USER_1,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: p1,
        param2: p2,
        ..Default::default()
    };
    for (p1, p2) in [
        (1.0, 0.0),
        (30.0, 0.0),
        (1000.0, 1.0),
        (f32::NAN, 1.0),
        (50.0, f32::NAN),
    ] {
        assert!(
            validate_item(&MissionItem::from_int(&rate(p1, p2)), 1).is_ok(),
            "{p1} {p2}"
        );
    }
    for p1 in [0.999, 1000.01, 0.0, -30.0, f32::INFINITY] {
        check_code(&rate(p1, 0.0), R::MAV_MISSION_INVALID_PARAM1);
    }
    for p2 in [2.0, 0.5, -1.0, f32::INFINITY] {
        check_code(&rate(30.0, p2), R::MAV_MISSION_INVALID_PARAM2);
    }
}

#[test]
fn timeout_after_5_s_cancels_and_keeps_the_old_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    let t0 = 100.0;
    let items = mavsdk_mission();
    let out = link.handle(t0, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, true));
    link.handle(t0 + 0.1, MAVSDK, &item_msg(&items[0]), &mut store);
    // Silence from here: retries until 5 s after the last message.
    let mut t = t0 + 0.1;
    let mut retries = 0;
    let mut cancelled = None;
    while t < t0 + 6.0 {
        t += 0.05;
        let out = link.poll(t);
        for o in &out.send {
            match &o.msg {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    assert_eq!(r.seq, 1);
                    retries += 1;
                }
                MavMessage::MISSION_ACK(a) => {
                    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
                    cancelled.get_or_insert(t);
                }
                m => panic!("{m:?}"),
            }
        }
    }
    let tc = cancelled.expect("the upload must time out");
    assert!(
        (tc - (t0 + 0.1 + TRANSFER_TIMEOUT_S)).abs() < 0.051,
        "cancelled at {tc}"
    );
    // about 5 s / 0.25 s retries
    assert_eq!(retries, 19, "one retry every 250 ms for 5 s");
    assert!(!link.is_busy());
    assert_eq!(store.items(), &a);
    // A late item is not taken into any list.
    let out = link.handle(t, MAVSDK, &item_msg(&items[1]), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.items(), &a);
}

#[test]
fn retry_after_250_ms_resends_the_outstanding_request() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = [wp_float(0, 47.0, 8.0, 5.0), wp_float(1, 47.0, 8.001, 5.0)];
    let out = link.handle(0.0, PYMAV, &count(2, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    assert!(link.poll(0.1).send.is_empty());
    assert!(link.poll(0.249).send.is_empty());
    assert_eq!(only_request(&link.poll(0.25)), (0, false));
    assert!(link.poll(0.3).send.is_empty());
    assert_eq!(only_request(&link.poll(0.5)), (0, false));
    // Answer, then the next request is retried in turn.
    let out = link.handle(
        0.6,
        PYMAV,
        &MavMessage::MISSION_ITEM(items[0].clone()),
        &mut store,
    );
    assert_eq!(only_request(&out), (1, false));
    assert!(link.poll(0.8).send.is_empty());
    assert_eq!(only_request(&link.poll(0.85)), (1, false));
    let out = link.handle(
        0.9,
        PYMAV,
        &MavMessage::MISSION_ITEM(items[1].clone()),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(link.poll(2.0).send.is_empty());
}

fn download(
    link: &mut MissionLink,
    store: &mut MissionStore,
    who: MavId,
    int: bool,
) -> Vec<MavMessage> {
    let req_list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    let out = link.handle(0.0, who, &req_list, store);
    let MavMessage::MISSION_COUNT(c) = &out.send[0].msg else {
        panic!("{out:?}")
    };
    assert_eq!(c.opaque_id, store.opaque_id());
    assert_eq!(
        (c.target_system, c.target_component),
        (who.system, who.component)
    );
    let mut got = vec![];
    for seq in 0..c.count {
        let req = if int {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
                mission_type: MISSION,
            })
        } else {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: 1,
                target_component: 0,
                mission_type: MISSION,
            })
        };
        let out = link.handle(0.1, who, &req, store);
        assert_eq!(out.send.len(), 1);
        got.push(out.send[0].msg.clone());
    }
    assert!(link.is_busy() || c.count == 0);
    link.handle(0.2, who, &ack_msg(ACCEPTED), store);
    assert!(!link.is_busy());
    got
}

fn bits_int(a: &MISSION_ITEM_INT_DATA) -> (Vec<u32>, i32, i32, u32, u16, u8, u8, u8) {
    (
        vec![
            a.param1.to_bits(),
            a.param2.to_bits(),
            a.param3.to_bits(),
            a.param4.to_bits(),
        ],
        a.x,
        a.y,
        a.z.to_bits(),
        a.command as u16,
        a.frame as u8,
        a.current,
        a.autocontinue,
    )
}

#[test]
fn int_download_round_trips_bit_exactly() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    let sent = mavsdk_mission();
    let got = download(&mut link, &mut store, MAVSDK, true);
    assert_eq!(got.len(), sent.len());
    for (s, g) in sent.iter().zip(&got) {
        let MavMessage::MISSION_ITEM_INT(g) = g else {
            panic!("{g:?}")
        };
        assert_eq!(bits_int(s), bits_int(g));
        assert_eq!(g.seq, s.seq);
        assert_eq!((g.target_system, g.target_component), (245, 190));
    }
}

#[test]
fn float_download_round_trips_bit_exactly_and_int_normalises_frames() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let mut items = vec![
        wp_float(0, 47.397742, 8.545594, 12.5),
        wp_float(1, -33.5, -70.25, 3.0),
    ];
    items[0].current = 1;
    items[1].frame = MavFrame::MAV_FRAME_GLOBAL;
    items[1].param4 = f32::NAN;
    let mut c = Client::pymavlink(items.clone());
    upload(&mut link, &mut store, &mut c, 0.0);
    let got = download(&mut link, &mut store, PYMAV, false);
    for (s, g) in items.iter().zip(&got) {
        let MavMessage::MISSION_ITEM(g) = g else {
            panic!("{g:?}")
        };
        assert_eq!(s.x.to_bits(), g.x.to_bits());
        assert_eq!(s.y.to_bits(), g.y.to_bits());
        assert_eq!(s.z.to_bits(), g.z.to_bits());
        assert_eq!(s.param4.to_bits(), g.param4.to_bits());
        assert_eq!(
            (s.frame, s.command, s.current, s.seq),
            (g.frame, g.command, g.current, g.seq)
        );
    }
    // The same mission asked for in INT: frames 3 -> 6 and 0 -> 5,
    // degrees * 1e7 rounded.
    let got = download(&mut link, &mut store, MAVSDK, true);
    let MavMessage::MISSION_ITEM_INT(g0) = &got[0] else {
        panic!()
    };
    let MavMessage::MISSION_ITEM_INT(g1) = &got[1] else {
        panic!()
    };
    assert_eq!(g0.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
    assert_eq!(g1.frame, MavFrame::MAV_FRAME_GLOBAL_INT);
    assert_eq!(g0.x, (47.397742f32 as f64 * 1e7).round() as i32);
    assert_eq!(g1.y, -702_500_000);
    // And an INT mission asked for in float: frame 6 -> 3, degrees.
    mission_a(&mut store, &mut link);
    let got = download(&mut link, &mut store, PYMAV, false);
    let MavMessage::MISSION_ITEM(f0) = &got[0] else {
        panic!()
    };
    assert_eq!(f0.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
    assert_eq!(f0.x, 47.397742f32);
}

#[test]
fn download_edge_cases() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    // Empty mission: COUNT 0 and no transfer.
    assert!(download(&mut link, &mut store, MAVSDK, true).is_empty());
    // An empty FENCE list: COUNT 0 of that type; a list of ALL is refused.
    let list = |t| {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        })
    };
    let out = link.handle(
        0.0,
        MAVSDK,
        &list(MavMissionType::MAV_MISSION_TYPE_FENCE),
        &mut store,
    );
    match &out.send[..] {
        [o] => match &o.msg {
            MavMessage::MISSION_COUNT(c) => assert_eq!(
                (c.count, c.mission_type),
                (0, MavMissionType::MAV_MISSION_TYPE_FENCE)
            ),
            m => panic!("{m:?}"),
        },
        o => panic!("{o:?}"),
    }
    let a = only_ack(&link.handle(
        0.0,
        MAVSDK,
        &list(MavMissionType::MAV_MISSION_TYPE_ALL),
        &mut store,
    ));
    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_UNSUPPORTED);
    assert_eq!(a.mission_type, MavMissionType::MAV_MISSION_TYPE_ALL);
    mission_a(&mut store, &mut link);
    // A request beyond the list: INVALID_SEQUENCE, transfer ends.
    let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 9,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    assert_eq!(
        only_ack(&link.handle(0.0, MAVSDK, &req, &mut store)).mavtype,
        MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
    );
    assert!(!link.is_busy());
    // A download is abandoned after 5 s of silence.
    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    link.handle(10.0, MAVSDK, &list, &mut store);
    assert!(link.is_busy());
    // Another peer is refused meanwhile.
    assert_eq!(
        only_ack(&link.handle(11.0, PYMAV, &list, &mut store)).mavtype,
        MavMissionResult::MAV_MISSION_ERROR
    );
    assert!(link.poll(14.9).send.is_empty());
    assert!(link.is_busy());
    assert!(link.poll(15.0).send.is_empty());
    assert!(!link.is_busy());
    // The download partner may start an upload without its final ACK.
    link.handle(20.0, MAVSDK, &list, &mut store);
    let out = link.handle(20.1, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, true));
    assert!(link.is_receiving());
}

#[test]
fn clear_all() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    let clear = |t| {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 0,
            mission_type: t,
        })
    };
    // Clearing the fence leaves the mission alone.
    let out = link.handle(
        0.0,
        PYMAV,
        &clear(MavMissionType::MAV_MISSION_TYPE_FENCE),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert_eq!(store.len(), 5);
    // Busy with an upload: ERROR, nothing cleared.
    link.handle(0.0, MAVSDK, &count(3, MISSION), &mut store);
    let out = link.handle(0.0, PYMAV, &clear(MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.len(), 5);
    link.handle(
        0.1,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(!link.is_busy());
    assert_eq!(store.len(), 5);
    let out = link.handle(0.2, PYMAV, &clear(MISSION), &mut store);
    let a = only_ack(&out);
    assert_eq!(
        (a.mavtype, a.target_system, a.target_component),
        (ACCEPTED, 255, 0)
    );
    assert_eq!(out.events, vec![MissionEvent::Cleared]);
    assert!(store.is_empty());
    assert_eq!(store.opaque_id(), 0);
    assert_eq!(store.state(), MissionState::MISSION_STATE_NO_MISSION);
    let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
        panic!()
    };
    assert_eq!(mc.total, u16::MAX);
    // ALL clears too; COUNT 0 clears.
    mission_a(&mut store, &mut link);
    let out = link.handle(
        0.3,
        PYMAV,
        &clear(MavMissionType::MAV_MISSION_TYPE_ALL),
        &mut store,
    );
    assert_eq!(
        only_ack(&out).mission_type,
        MavMissionType::MAV_MISSION_TYPE_ALL
    );
    assert!(store.is_empty());
    mission_a(&mut store, &mut link);
    let out = link.handle(0.4, PYMAV, &count(0, MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(store.is_empty());
}

#[test]
fn set_current_message_and_command() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let set = |seq| {
        MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        })
    };
    // No mission: refused with a notice, MISSION_CURRENT still sent.
    let out = link.handle(0.0, MAVSDK, &set(0), &mut store);
    assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
    assert_eq!(out.send.len(), 1);
    mission_a(&mut store, &mut link);
    let out = link.handle(0.0, MAVSDK, &set(3), &mut store);
    assert_eq!(
        out.events,
        vec![MissionEvent::SetCurrent {
            seq: 3,
            reset: false
        }]
    );
    assert_eq!(out.send[0].dest, Dest::Broadcast);
    let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
        panic!()
    };
    assert_eq!((mc.seq, mc.total, mc.mission_id), (3, 5, store.opaque_id()));
    let out = link.handle(0.0, MAVSDK, &set(5), &mut store);
    assert!(matches!(out.events[..], [MissionEvent::Notice(_)]));
    let MavMessage::MISSION_CURRENT(mc) = &out.send[0].msg else {
        panic!()
    };
    assert_eq!(mc.seq, 3, "unchanged");
    // The command form.
    let o = do_set_mission_current(&mut store, 1.0, 0.0);
    assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(
        o.events,
        vec![MissionEvent::SetCurrent {
            seq: 1,
            reset: false
        }]
    );
    assert_eq!(store.current_seq(), 1);
    let o = do_set_mission_current(&mut store, -1.0, 1.0);
    assert_eq!(
        o.events,
        vec![MissionEvent::SetCurrent {
            seq: 1,
            reset: true
        }]
    );
    let o = do_set_mission_current(&mut store, f32::NAN, f32::NAN);
    assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
    for (p1, p2) in [
        (5.0, 0.0),
        (1.5, 0.0),
        (-2.0, 0.0),
        (f32::INFINITY, 0.0),
        (0.0, 3.0),
    ] {
        let o = do_set_mission_current(&mut store, p1, p2);
        assert_eq!(o.result, MavResult::MAV_RESULT_DENIED, "{p1} {p2}");
        assert!(o.reason.is_some() && o.events.is_empty() && o.send.is_empty());
    }
    assert_eq!(store.current_seq(), 1);
    store.clear();
    assert_eq!(
        do_set_mission_current(&mut store, 0.0, 0.0).result,
        MavResult::MAV_RESULT_DENIED
    );
}

/// A fence item as QGC uploads it: global frame, param1 the vertex count
/// or the radius.
fn fence_item(seq: u16, cmd: MavCmd, p1: f32, lat: f64, lon: f64) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: p1,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        command: cmd,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        z: 0.0,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        current: 0,
        ..wp_int(seq, lat, lon, 0.0)
    }
}

fn square_fence_and_hole() -> Vec<MISSION_ITEM_INT_DATA> {
    let v = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    vec![
        fence_item(0, v, 4.0, 47.39, 8.54),
        fence_item(1, v, 4.0, 47.39, 8.56),
        fence_item(2, v, 4.0, 47.41, 8.56),
        fence_item(3, v, 4.0, 47.41, 8.54),
        fence_item(
            4,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            30.0,
            47.40,
            8.55,
        ),
    ]
}

#[test]
fn fence_and_rally_plans_are_stored_apart_from_the_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let mission = mission_a(&mut store, &mut link);
    let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let mut c = Client::mavsdk(square_fence_and_hole());
    let events = upload_plan(&mut link, &mut store, &mut c, 1.0, fence_t);
    let ack = c.acks.last().unwrap().clone();
    assert_eq!((ack.mavtype, ack.mission_type), (ACCEPTED, fence_t));
    assert_eq!(ack.opaque_id, store.plan_opaque_id(fence_t));
    assert_ne!(ack.opaque_id, 0);
    assert!(matches!(
        &events[..],
        [MissionEvent::PlanReplaced { mission_type, items }] if *mission_type == fence_t && items.len() == 5
    ));
    // The mission is untouched; MISSION_CURRENT carries the fence id.
    assert_eq!(store.items(), &mission);
    let MavMessage::MISSION_CURRENT(cur) = store.mission_current() else {
        unreachable!()
    };
    assert_eq!(cur.fence_id, store.plan_opaque_id(fence_t));
    // A rally point beside it.
    let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
    let rally = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_RALLY_POINT,
        mission_type: rally_t,
        ..wp_int(0, 47.395, 8.545, 20.0)
    };
    let mut c = Client::mavsdk(vec![rally]);
    upload_plan(&mut link, &mut store, &mut c, 2.0, rally_t);
    assert_eq!(c.acks.last().unwrap().mavtype, ACCEPTED);
    assert_eq!(store.plan_items(rally_t).len(), 1);
    assert_eq!(store.plan_items(fence_t).len(), 5);
    // CLEAR_ALL of type ALL clears the three.
    let out = link.handle(
        3.0,
        PYMAV,
        &MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_ALL,
        }),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert!(store.is_empty() && store.plan_items(fence_t).is_empty());
    assert!(store.plan_items(rally_t).is_empty());
    assert_eq!(out.events.len(), 3, "{:?}", out.events);
}

#[test]
fn a_broken_fence_polygon_is_refused_and_the_old_fence_kept() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let mut c = Client::mavsdk(square_fence_and_hole());
    upload_plan(&mut link, &mut store, &mut c, 0.0, fence_t);
    let kept = store.plan_items(fence_t).clone();
    // Announces 4 vertices, sends 3 then a circle.
    let mut broken = square_fence_and_hole();
    broken.remove(3);
    for (i, it) in broken.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    let mut c = Client::mavsdk(broken);
    upload_plan(&mut link, &mut store, &mut c, 1.0, fence_t);
    let ack = c.acks.last().unwrap();
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    assert_eq!(store.plan_items(fence_t), &kept);
    // A polygon of two vertices is refused as the item arrives.
    let mut two = fence_item(
        0,
        MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        2.0,
        47.0,
        8.0,
    );
    check_code(&two, MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    two.param1 = 3.0;
    assert!(validate_item(&MissionItem::from_int(&two), 3).is_ok());
    // Only MISSION, FENCE and RALLY are kept.
    let a = only_ack(&link.handle(
        2.0,
        MAVSDK,
        &count(3, MavMissionType::MAV_MISSION_TYPE_ALL),
        &mut store,
    ));
    assert_eq!(
        (a.mavtype, a.mission_type),
        (
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            MavMissionType::MAV_MISSION_TYPE_ALL
        )
    );
    assert!(!link.is_busy());
}

#[test]
fn duplicate_counts() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = mavsdk_mission();
    // COUNT repeated before any item: request 0 again.
    let out = link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    let out = link.handle(0.5, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, false));
    // A COUNT from someone else: ERROR to them, ours continues.
    let out = link.handle(0.6, PYMAV, &count(2, MISSION), &mut store);
    let a = only_ack(&out);
    assert_eq!(
        (a.mavtype, a.target_system),
        (MavMissionResult::MAV_MISSION_ERROR, 255)
    );
    assert!(link.is_receiving());
    link.handle(
        0.7,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    let out = link.handle(0.8, MAVSDK, &item_msg(&items[0]), &mut store);
    assert_eq!(only_request(&out), (1, true));
    // COUNT in the middle: ERROR and the upload ends.
    let out = link.handle(0.9, MAVSDK, &count(5, MISSION), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert!(!link.is_busy());
    assert!(store.is_empty());
}

#[test]
fn duplicated_final_item_is_acked_again() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    let id = store.opaque_id();
    let last = mavsdk_mission()[4].clone();
    let out = link.handle(1.0, MAVSDK, &item_msg(&last), &mut store);
    let a = only_ack(&out);
    assert_eq!((a.mavtype, a.opaque_id), (ACCEPTED, id));
    assert!(out.events.is_empty(), "no second replace");
    // A late duplicate of an earlier item is dropped silently.
    let out = link.handle(1.0, MAVSDK, &item_msg(&mavsdk_mission()[2]), &mut store);
    assert!(out.send.is_empty() && out.events.is_empty());
}

#[test]
fn out_of_order_items() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let items = mavsdk_mission();
    link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    link.handle(
        0.0,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    // Ahead of the expected seq: re-request the expected one.
    let out = link.handle(0.1, MAVSDK, &item_msg(&items[3]), &mut store);
    assert_eq!(only_request(&out), (0, true));
    link.handle(0.2, MAVSDK, &item_msg(&items[0]), &mut store);
    link.handle(0.3, MAVSDK, &item_msg(&items[1]), &mut store);
    // Behind: a duplicate, ignored.
    let out = link.handle(0.4, MAVSDK, &item_msg(&items[0]), &mut store);
    assert!(out.send.is_empty());
    // A stale second UNSUPPORTED does not switch back to float: the
    // partner has sent INT items.
    let out = link.handle(
        0.5,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        &mut store,
    );
    assert_eq!(only_request(&out), (2, true));
    for it in &items[2..] {
        link.handle(0.6, MAVSDK, &item_msg(it), &mut store);
    }
    assert_eq!(store.len(), 5);
    // An item of the wrong mission type ends an upload with ERROR.
    link.handle(1.0, MAVSDK, &count(5, MISSION), &mut store);
    let mut f = items[0].clone();
    f.mission_type = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let out = link.handle(1.1, MAVSDK, &item_msg(&f), &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert_eq!(store.len(), 5);
}

#[test]
fn cancel_from_the_partner_keeps_the_old_mission() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let a = mission_a(&mut store, &mut link);
    link.handle(0.0, MAVSDK, &count(5, MISSION), &mut store);
    link.handle(0.1, MAVSDK, &item_msg(&mavsdk_mission()[0]), &mut store);
    // An ACK from someone else is not the partner's cancel.
    link.handle(
        0.2,
        PYMAV,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(link.is_receiving());
    let out = link.handle(
        0.3,
        MAVSDK,
        &ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        &mut store,
    );
    assert!(out.send.is_empty());
    assert!(matches!(
        out.events[..],
        [MissionEvent::UploadFailed {
            result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ..
        }]
    ));
    assert!(!link.is_busy());
    assert_eq!(store.items(), &a);
}

#[test]
fn messages_for_other_vehicles_are_ignored() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    for (ts, tc) in [(2, 1), (1, 2), (255, 0), (1, 191), (3, 190)] {
        let m = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: ts,
            target_component: tc,
            mission_type: MISSION,
            opaque_id: 0,
        });
        let out = link.handle(0.0, PYMAV, &m, &mut store);
        assert!(out.send.is_empty() && out.events.is_empty(), "{ts}/{tc}");
        assert!(!link.is_busy());
    }
    for (ts, tc) in [(0, 0), (1, 0), (1, 1), (0, 190)] {
        let m = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: ts,
            target_component: tc,
            mission_type: MISSION,
            opaque_id: 0,
        });
        let mut l = MissionLink::new(V);
        assert_eq!(
            only_request(&l.handle(0.0, PYMAV, &m, &mut store)).0,
            0,
            "{ts}/{tc}"
        );
    }
    // Not a mission message at all.
    let hb = MavMessage::HEARTBEAT(Default::default());
    assert_eq!(
        link.handle(0.0, PYMAV, &hb, &mut store),
        MissionOutput::default()
    );
}

#[test]
fn remembered_int_peer_still_reaches_a_float_script() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    // pymavlink ids once uploaded with the INT loop...
    let int_items = vec![wp_int(0, 47.0, 8.0, 5.0)];
    let mut c = Client {
        id: PYMAV,
        ..Client::mavsdk(int_items)
    };
    upload(&mut link, &mut store, &mut c, 0.0);
    // ...then a classic float loop with the same ids: the INT request
    // goes unanswered, the first retry is a float MISSION_REQUEST.
    let out = link.handle(1.0, PYMAV, &count(1, MISSION), &mut store);
    assert_eq!(only_request(&out), (0, true));
    assert_eq!(only_request(&link.poll(1.25)), (0, false));
    let out = link.handle(
        1.3,
        PYMAV,
        &MavMessage::MISSION_ITEM(wp_float(0, 47.5, 8.5, 5.0)),
        &mut store,
    );
    assert_eq!(only_ack(&out).mavtype, ACCEPTED);
    assert_eq!(store.items()[0].xy_f64().0, 47.5);
}

#[test]
fn typed_actions_of_the_mavsdk_mission() {
    let items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
    let Some(ItemAction::Waypoint {
        target: ItemPosition::Global {
            relative_to_home: true,
            ..
        },
        hold_s,
        acceptance_radius_m,
        yaw_deg,
    }) = items[0].action()
    else {
        panic!("{:?}", items[0].action())
    };
    assert_eq!(
        (hold_s, acceptance_radius_m, yaw_deg),
        (0.0, Some(3.0), None)
    );
    assert_eq!(
        items[1].action(),
        Some(ItemAction::ChangeSpeed {
            speed_type: Some(1),
            speed: SpeedChange::Set(5.0)
        })
    );
    assert_eq!(items[4].action(), Some(ItemAction::ReturnToLaunch));
    let rate = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_USER_1,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 50.0,
        param2: 1.0,
        ..Default::default()
    });
    assert_eq!(
        rate.action(),
        Some(ItemAction::ControlRate(ControlRateRequest {
            rate_ref_hz: Some(50.0),
            mode: Some(ControlRateMode::FixedRate)
        }))
    );
    assert_eq!(
        parse_control_rate(f32::NAN, 0.0),
        Ok(ControlRateRequest {
            rate_ref_hz: None,
            mode: Some(ControlRateMode::CoRegulated)
        })
    );
    assert_eq!(
        parse_control_rate(0.5, 0.0),
        Err(ControlRateError::RateOutOfRange(0.5))
    );
    assert_eq!(
        parse_control_rate(30.0, 3.0),
        Err(ControlRateError::BadMode(3.0))
    );
    let mut wp0 = items[0];
    wp0.params[1] = 0.0; // QGC: "use the default radius"
    assert!(matches!(
        wp0.action(),
        Some(ItemAction::Waypoint {
            acceptance_radius_m: None,
            ..
        })
    ));
    let mut unsupported = items[0];
    unsupported.command = 178 + 1000;
    assert_eq!(unsupported.action(), None);
}

#[test]
fn mission_store_progress_and_positions() {
    let mut store = MissionStore::new(10);
    let mut items: Vec<_> = mavsdk_mission().iter().map(MissionItem::from_int).collect();
    items[0].current = 0;
    items[2].current = 1;
    store.replace(items);
    assert_eq!(store.current_seq(), 2, "starts at the item flagged current");
    store.set_progress(MissionState::MISSION_STATE_ACTIVE, 1);
    let MavMessage::MISSION_CURRENT(mc) = store.mission_current() else {
        panic!()
    };
    assert_eq!(
        (mc.seq, mc.total, mc.mission_state, mc.mission_mode),
        (2, 5, MissionState::MISSION_STATE_ACTIVE, 1)
    );
    assert!(store.set_current_seq(5).is_err());
    let Some(ItemPosition::Global {
        lat_deg,
        lon_deg,
        alt_m,
        relative_to_home,
    }) = store.items()[0].position()
    else {
        panic!()
    };
    assert!((lat_deg - 47.397742).abs() < 1e-9 && (lon_deg - 8.545594).abs() < 1e-9);
    assert_eq!((alt_m, relative_to_home), (10.0, true));
    assert_eq!(store.items()[1].position(), None);
    // Local NED in INT: metres * 1e4.
    let l = MissionItem::from_int(&MISSION_ITEM_INT_DATA {
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: 12_500,
        y: -30_000,
        z: -2.0,
        ..Default::default()
    });
    assert_eq!(
        l.position(),
        Some(ItemPosition::LocalNed {
            north_m: 1.25,
            east_m: -3.0,
            down_m: -2.0
        })
    );
    // The opaque id depends on the content.
    let a = mission_opaque_id(&store.items()[..]);
    let mut b = (**store.items()).clone();
    b[1].params[1] = 6.0;
    assert_ne!(a, mission_opaque_id(&b));
    assert_eq!(mission_opaque_id(&[]), 0);
}

/// The payload of `msg` as it travels (MAVLink 2, trailing zeros cut).
fn wire_payload(msg: &MavMessage) -> (u32, Vec<u8>) {
    let mut buf = [0u8; 255];
    let n = msg.ser(::mavlink::MavlinkVersion::V2, &mut buf);
    (msg.message_id(), buf[..n].to_vec())
}

/// Feed an item given as raw payload bytes the way the daemon does: decoded
/// by rust-mavlink if it can, else through `handle_undecodable`.
fn feed_raw(
    link: &mut MissionLink,
    store: &mut MissionStore,
    from: MavId,
    msg_id: u32,
    payload: &[u8],
) -> (MissionOutput, bool) {
    match MavMessage::parse(::mavlink::MavlinkVersion::V2, msg_id, payload) {
        Ok(msg) => (link.handle(0.1, from, &msg, store), true),
        Err(_) => (
            link.handle_undecodable(0.1, from, msg_id, payload, store),
            false,
        ),
    }
}

/// Item `seq` of a two-item upload in the INT or float encoding.
fn item_payload(seq: u16, int: bool) -> (u32, Vec<u8>) {
    let d = wp_int(seq, 47.3977, 8.5456, 10.0);
    if int {
        wire_payload(&item_msg(&d))
    } else {
        wire_payload(&MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            param1: d.param1,
            param2: d.param2,
            param3: d.param3,
            param4: d.param4,
            x: 47.3977,
            y: 8.5456,
            z: d.z,
            seq,
            command: d.command,
            target_system: 1,
            target_component: 0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            current: d.current,
            autocontinue: 1,
            mission_type: MISSION,
        }))
    }
}

/// Zero-extend a MAVLink 2 payload to the item's 38 bytes for patching.
fn full(mut p: Vec<u8>) -> Vec<u8> {
    p.resize(38, 0);
    p
}

#[test]
fn raw_items_parse_like_decoded_ones() {
    for int in [true, false] {
        let (id, p) = item_payload(1, int);
        let msg = MavMessage::parse(::mavlink::MavlinkVersion::V2, id, &p).unwrap();
        let want = match &msg {
            MavMessage::MISSION_ITEM_INT(d) => MissionItem::from_int(d),
            MavMessage::MISSION_ITEM(d) => MissionItem::from_float(d),
            m => panic!("{m:?}"),
        };
        let raw = RawItem::parse(id, &p).unwrap();
        assert_eq!(raw.item, want);
        assert_eq!(raw.is_int, int);
        assert_eq!(
            (raw.target_system, raw.target_component),
            (1, u8::from(int))
        );
        // Truncated (MAVLink 2 drops trailing zeros) and over-long payloads.
        assert_eq!(RawItem::parse(id, &full(p.clone())).unwrap().item, want);
        let mut long = full(p);
        long.extend([0xff; 40]);
        assert_eq!(RawItem::parse(id, &long).unwrap().item, want);
    }
    assert!(RawItem::parse(76, &[1, 2, 3]).is_none());
    let empty = RawItem::parse(MSG_ID_MISSION_ITEM_INT, &[]).unwrap();
    assert_eq!(
        (empty.item.seq, empty.item.frame, empty.item.command),
        (0, 0, 0)
    );
}

/// Every frame value that is not a supported MAV_FRAME (7..=255: frames of
/// the dialect the vehicle does not fly, and values rust-mavlink cannot
/// decode at all), in both encodings, on a position item and on a DO item,
/// is answered UNSUPPORTED_FRAME and leaves the active mission as it was.
#[test]
fn unknown_frames_are_unsupported_frame_in_both_encodings() {
    let mut decodable = 0;
    let mut undecodable = 0;
    for int in [true, false] {
        for do_item in [false, true] {
            for frame in 7u8..=255 {
                let mut store = MissionStore::default();
                let mut link = MissionLink::new(V);
                let old = mission_a(&mut store, &mut link);
                link.handle(0.0, PYMAV, &count(2, MISSION), &mut store);
                let (id, p0) = item_payload(0, int);
                let (out, _) = feed_raw(&mut link, &mut store, PYMAV, id, &p0);
                assert_eq!(only_request(&out).0, 1);
                let (id, p1) = item_payload(1, int);
                let mut p1 = full(p1);
                p1[34] = frame;
                if do_item {
                    p1[30..32].copy_from_slice(&cmd::DO_CHANGE_SPEED.to_le_bytes());
                }
                let (out, decoded) = feed_raw(&mut link, &mut store, PYMAV, id, &p1);
                if decoded {
                    decodable += 1;
                } else {
                    undecodable += 1;
                }
                let ack = only_ack(&out);
                assert_eq!(
                    ack.mavtype,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                    "frame {frame}, int {int}, do {do_item}, decoded {decoded}"
                );
                assert_eq!((ack.target_system, ack.target_component), (255, 0));
                assert!(out.events.iter().any(|e| matches!(
                    e,
                    MissionEvent::UploadFailed {
                        result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                        ..
                    }
                )));
                assert!(!link.is_busy());
                assert_eq!(store.items(), &old);
            }
        }
    }
    // Both paths were exercised: frames of the dialect and raw values.
    assert!(
        decodable >= 4 * 10 && undecodable >= 4 * 200,
        "{decodable} / {undecodable}"
    );
}

#[test]
fn undecodable_commands_and_mission_types_get_their_codes() {
    type Patch = fn(&mut Vec<u8>);
    let cases: [(&str, Patch, MavMissionResult); 4] = [
        (
            "unknown command",
            |p| p[30..32].copy_from_slice(&50_000u16.to_le_bytes()),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
        // Frame first, as PX4 checks it first.
        (
            "unknown frame and command",
            |p| {
                p[30..32].copy_from_slice(&50_000u16.to_le_bytes());
                p[34] = 200;
            },
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        (
            "unknown mission type",
            |p| p[37] = 9,
            MavMissionResult::MAV_MISSION_ERROR,
        ),
        (
            "a dialect command PX4 refuses in a mission (LOITER_TURNS)",
            |p| p[30..32].copy_from_slice(&18u16.to_le_bytes()),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
    ];
    for int in [true, false] {
        for (what, patch, code) in cases {
            let mut store = MissionStore::default();
            let mut link = MissionLink::new(V);
            let old = mission_a(&mut store, &mut link);
            link.handle(0.0, MAVSDK, &count(2, MISSION), &mut store);
            let (id, p) = item_payload(0, int);
            let mut p = full(p);
            patch(&mut p);
            let (out, _) = feed_raw(&mut link, &mut store, MAVSDK, id, &p);
            assert_eq!(only_ack(&out).mavtype, code, "{what}, int {int}");
            assert_eq!(store.items(), &old);
            assert!(!link.is_busy());
        }
    }
}

#[test]
fn undecodable_items_follow_the_target_and_transfer_rules() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    let (id, p) = item_payload(0, true);
    let mut bad = full(p);
    bad[34] = 200;
    // Outside an upload: ERROR, as for a decoded stray item.
    let out = link.handle_undecodable(0.0, MAVSDK, id, &bad, &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    link.handle(0.0, MAVSDK, &count(2, MISSION), &mut store);
    // For another vehicle: ignored, the upload goes on.
    let mut other = bad.clone();
    other[32] = 7;
    assert_eq!(
        link.handle_undecodable(0.0, MAVSDK, id, &other, &mut store),
        MissionOutput::default()
    );
    // From another partner: ERROR to it, the upload goes on.
    let out = link.handle_undecodable(0.0, PYMAV, id, &bad, &mut store);
    assert_eq!(only_ack(&out).mavtype, MavMissionResult::MAV_MISSION_ERROR);
    assert!(link.is_receiving());
    // Other message ids produce nothing.
    assert_eq!(
        link.handle_undecodable(0.0, MAVSDK, 76, &bad, &mut store),
        MissionOutput::default()
    );
    let out = link.handle_undecodable(0.0, MAVSDK, id, &bad, &mut store);
    assert_eq!(
        only_ack(&out).mavtype,
        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
    );
    assert!(store.is_empty());
}

fn reached_seq(m: &MavMessage) -> u16 {
    match m {
        MavMessage::MISSION_ITEM_REACHED(r) => r.seq,
        m => panic!("{m:?}"),
    }
}

#[test]
fn reached_is_repeated_like_px4() {
    let mut r = ReachedRepeater::default();
    assert_eq!(r.poll(0.0), None, "nothing reached yet");
    assert_eq!(reached_seq(&r.reached(2, 10.0)), 2);
    assert_eq!(r.poll(10.5), None, "not before the interval");
    let mut times = Vec::new();
    let mut t = 10.0;
    while t < 30.0 {
        t += 0.05;
        if let Some(m) = r.poll(t) {
            assert_eq!(reached_seq(&m), 2);
            times.push(t);
        }
    }
    assert_eq!(times.len(), REACHED_REPEATS as usize, "{times:?}");
    for w in times.windows(2) {
        assert!(
            (w[1] - w[0] - REACHED_REPEAT_INTERVAL_S).abs() < 0.051,
            "{times:?}"
        );
    }
    assert_eq!(r.last_reached(), Some(2));
    // A new item restarts the count with the new seq.
    assert_eq!(reached_seq(&r.reached(3, 40.0)), 3);
    assert_eq!(r.poll(41.0).as_ref().map(reached_seq), Some(3));
    // A clock that jumps back (or NaN) re-arms, it does not fire.
    assert_eq!(r.poll(5.0), None);
    assert_eq!(r.poll(f64::NAN), None);
    assert_eq!(r.poll(5.5), None);
    assert_eq!(r.poll(6.0).as_ref().map(reached_seq), Some(3));
    r.reset();
    assert_eq!((r.poll(100.0), r.last_reached()), (None, None));
}

#[test]
fn a_new_or_cleared_mission_stops_the_repetitions() {
    let mut store = MissionStore::default();
    let mut link = MissionLink::new(V);
    mission_a(&mut store, &mut link);
    store.item_reached(4, 0.0);
    assert!(store.poll_reached(1.0).is_some());
    assert_eq!(store.last_reached(), Some(4));
    // MAVSDK would take a repeated "reached 4" as progress of the new mission.
    mission_a(&mut store, &mut link);
    assert_eq!(store.poll_reached(2.0), None);
    assert_eq!(store.last_reached(), None);
    store.item_reached(1, 3.0);
    store.clear();
    assert_eq!(store.poll_reached(5.0), None);
}
