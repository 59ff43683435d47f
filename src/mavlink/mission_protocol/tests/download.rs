//! Downloads in both encodings, bit-exact round trips, and their edge cases.

use super::super::*;
use super::support::*;
use crate::mavlink::dialect::*;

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
