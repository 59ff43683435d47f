//! Property test of the dispatcher while a mission flies: a vehicle is
//! built as `coreg serve` builds it (no sockets: the links are channels),
//! flies an uploaded three-waypoint mission, and between its control steps
//! receives random datagrams (noise, valid-CRC frames of real message ids
//! with random payloads, unknown message ids) and well-formed hostile
//! messages (NaN and infinite parameters, huge counts, wrong targets,
//! out-of-order and invalid items, unknown parameter names). Properties: no
//! panic, the active mission is never replaced or cleared, and the mission
//! still completes with every item reached.
#![allow(deprecated)] // MISSION_ITEM / MISSION_REQUEST: what pymavlink sends

use super::super::Vehicle;
use crate::daemon::ServeConfig;
use crate::mavlink::dialect::*;
use crate::mavlink::link::{
    decode_datagram, encode_raw, Inbound, LinkCounters, LinkRx, LinkTx, Outbound,
};
use crate::mavlink::{encode_char_array, MavId};
use crate::model::{Params, Vec3};
use proptest::prelude::*;
use std::sync::Arc;

const GCS: MavId = MavId::new(255, 190);
const SENDERS: [MavId; 4] = [
    GCS,
    MavId::new(245, 190),
    MavId::new(1, 1),
    MavId::new(0, 0),
];
/// Sim time the mission may take after the hostile traffic, s.
const FINISH_WITHIN_S: f64 = 90.0;

struct Bench {
    v: Vehicle,
    rx: Vec<LinkRx>,
    reached: Vec<u16>,
}

impl Bench {
    fn new() -> Bench {
        let cfg = ServeConfig::loopback(Params::hummingbird(), 9, 9);
        let (tx, rx) = (0..cfg.links.len())
            .map(|_| LinkTx::channel(1 << 16))
            .unzip();
        let v = Vehicle::new(&cfg, tx).expect("vehicle");
        Bench {
            v,
            rx,
            reached: Vec::new(),
        }
    }

    fn msg(&mut self, from: MavId, msg: MavMessage) {
        self.v.dispatch(Inbound::Msg { link: 0, from, msg });
    }

    fn command(&mut self, command: MavCmd, p1: f32) {
        self.msg(
            GCS,
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: p1,
                command,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        );
    }

    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.v.step();
            self.v.service();
        }
        self.drain();
    }

    /// Empty the link channels, noting every MISSION_ITEM_REACHED.
    fn drain(&mut self) {
        for rx in &mut self.rx {
            for o in rx.try_iter() {
                if let Outbound::Msg(MavMessage::MISSION_ITEM_REACHED(r)) = o {
                    if !self.reached.contains(&r.seq) {
                        self.reached.push(r.seq);
                    }
                }
            }
        }
    }

    fn state(&self) -> MissionState {
        self.v.store.state()
    }
}

fn waypoint(b: &Bench, seq: u16, east: f64, north: f64) -> MavMessage {
    let (lat, lon, _) = b.v.origin.to_global(&Vec3::new(east, north, 0.0));
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: 0.5,
        param3: 0.0,
        param4: f32::NAN,
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: 3.0,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        current: u8::from(seq == 0),
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// Upload three waypoints, arm, start the mission and fly until it is
/// active; returns the active mission.
fn flying() -> (
    Bench,
    Arc<Vec<crate::mavlink::mission_protocol::MissionItem>>,
) {
    let mut b = Bench::new();
    b.msg(
        GCS,
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    );
    for (s, (e, n)) in [(0.0, 0.0), (0.0, 3.0), (3.0, 3.0)].into_iter().enumerate() {
        let wp = waypoint(&b, s as u16, e, n);
        b.msg(GCS, wp);
    }
    assert_eq!(b.v.store.len(), 3, "the mission was uploaded");
    b.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0);
    b.command(MavCmd::MAV_CMD_MISSION_START, 0.0);
    b.steps(5);
    assert_eq!(b.state(), MissionState::MISSION_STATE_ACTIVE);
    let items = b.v.store.items().clone();
    (b, items)
}

/// Messages that may legitimately change the flight (commands, mission
/// and parameter writes for this vehicle, a ground-station heartbeat
/// that arms the data-link failsafe): random frames that happen to
/// decode into one are not fed to the dispatcher.
fn alters_flight(m: &MavMessage) -> bool {
    let us = |ts: u8, tc: u8| ts <= 1 && (tc <= 1 || tc == 190);
    match m {
        MavMessage::COMMAND_LONG(d) => us(d.target_system, d.target_component),
        MavMessage::COMMAND_INT(d) => us(d.target_system, d.target_component),
        MavMessage::MISSION_COUNT(d) => us(d.target_system, d.target_component),
        MavMessage::MISSION_ITEM(d) => us(d.target_system, d.target_component),
        MavMessage::MISSION_ITEM_INT(d) => us(d.target_system, d.target_component),
        MavMessage::MISSION_CLEAR_ALL(d) => us(d.target_system, d.target_component),
        MavMessage::MISSION_SET_CURRENT(d) => us(d.target_system, d.target_component),
        MavMessage::PARAM_SET(d) => us(d.target_system, d.target_component),
        // SET_MODE has no target component; a mode switch alters the flight.
        MavMessage::SET_MODE(d) => d.target_system <= 1,
        MavMessage::HEARTBEAT(h) => {
            h.mavtype == MavType::MAV_TYPE_GCS || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
        }
        _ => false,
    }
}

#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // test data
enum Hostile {
    /// Random bytes, biased towards the MAVLink magic bytes.
    Noise(Vec<u8>),
    /// A frame with a valid CRC: message id, payload, sender sysid.
    Frame(u32, Vec<u8>, u8),
    /// A payload the dialect cannot decode, as the link reports it.
    Undecodable(u32, Vec<u8>),
    /// A well-formed hostile message from one of [`SENDERS`].
    Msg(usize, MavMessage),
}

fn hostile_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(-1e30f32),
        Just(0.0f32),
        Just(-1.0f32),
        any::<f32>(),
    ]
}

/// A target that is not this vehicle (sysid 1, compid 0 or 1).
fn other_target() -> impl Strategy<Value = (u8, u8)> {
    // Component 190 (MAV_COMP_ID_MISSIONPLANNER) is the vehicle's mission
    // component, so 1/190 is this vehicle, not another one.
    prop_oneof![
        (2u8..=255, any::<u8>()),
        (Just(1u8), 2u8..=189),
        (Just(1u8), 191u8..=255),
    ]
}

fn flight_command() -> impl Strategy<Value = MavCmd> {
    prop::sample::select(vec![
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_DO_SET_HOME,
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        MavCmd::MAV_CMD_MISSION_START,
        MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        MavCmd::MAV_CMD_USER_1,
    ])
}

fn params7() -> impl Strategy<Value = [f32; 7]> {
    prop::array::uniform7(hostile_f32())
}

fn long(cmd: MavCmd, p: [f32; 7], (ts, tc): (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command: cmd,
        target_system: ts,
        target_component: tc,
        confirmation: 0,
    })
}

fn item_int(seq: u16, x: i32, z: f32, frame: MavFrame, cmd: MavCmd) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        x,
        y: 85_455_940,
        z,
        seq,
        command: cmd,
        target_system: 1,
        target_component: 1,
        frame,
        autocontinue: 1,
        ..Default::default()
    })
}

/// Well-formed messages that must not disturb the mission.
fn hostile_message() -> impl Strategy<Value = MavMessage> {
    let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
    prop_oneof![
        // Flight commands for another vehicle or component.
        (flight_command(), params7(), other_target()).prop_map(|(c, p, t)| long(c, p, t)),
        (flight_command(), params7(), other_target()).prop_map(|(c, p, (ts, tc))| {
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: p[0],
                param2: p[1],
                param3: p[2],
                param4: p[3],
                x: p[4] as i32,
                y: p[5] as i32,
                z: p[6],
                command: c,
                target_system: ts,
                target_component: tc,
                frame: MavFrame::MAV_FRAME_GLOBAL_INT,
                ..Default::default()
            })
        }),
        // Commands for us that are harmless or refused, hostile values.
        (
            prop::sample::select(vec![
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                MavCmd::MAV_CMD_DO_SET_SERVO,
                MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
            ]),
            params7()
        )
            .prop_map(|(c, p)| long(c, p, (1, 1))),
        // A rate reference out of range (refused), any mode.
        (
            prop::sample::select(vec![
                f32::INFINITY,
                f32::NEG_INFINITY,
                0.0,
                -5.0,
                5000.0,
                1e9
            ]),
            hostile_f32()
        )
            .prop_map(|(r, m)| long(
                MavCmd::MAV_CMD_USER_1,
                [r, m, 0.0, 0.0, 0.0, 0.0, 0.0],
                (1, 0)
            )),
        // DO_CHANGE_SPEED without a speed (refused); ARM while armed.
        prop::sample::select(vec![f32::NAN, -1.0]).prop_map(|s| long(
            MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            [1.0, s, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1)
        )),
        Just(long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1)
        )),
        // Huge counts (NO_SPACE) and counts that start an upload that can
        // never complete (every seq-0 item below is invalid).
        prop_oneof![2001u16..=u16::MAX, 1u16..=2000].prop_map(move |n| {
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: n,
                target_system: 1,
                target_component: 1,
                mission_type: mission,
                opaque_id: 0,
            })
        }),
        // Out-of-order items with hostile fields.
        (1u16..=u16::MAX, any::<i32>(), hostile_f32()).prop_map(|(s, x, z)| item_int(
            s,
            x,
            z,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            MavCmd::MAV_CMD_NAV_WAYPOINT
        )),
        // Invalid first items: latitude out of range, unsupported frame or command, NaN altitude.
        prop_oneof![
            Just(item_int(
                0,
                i32::MAX,
                3.0,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MavCmd::MAV_CMD_NAV_WAYPOINT
            )),
            Just(item_int(
                0,
                473_977_420,
                3.0,
                MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT,
                MavCmd::MAV_CMD_NAV_WAYPOINT
            )),
            Just(item_int(
                0,
                473_977_420,
                3.0,
                MavFrame::MAV_FRAME_BODY_FRD,
                MavCmd::MAV_CMD_NAV_WAYPOINT
            )),
            Just(item_int(
                0,
                473_977_420,
                3.0,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MavCmd::MAV_CMD_NAV_LOITER_UNLIM
            )),
            Just(item_int(
                0,
                473_977_420,
                f32::NAN,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MavCmd::MAV_CMD_NAV_WAYPOINT
            )),
        ],
        (any::<u16>(), hostile_f32(), hostile_f32()).prop_map(|(s, x, z)| {
            MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                x: if s == 0 { f32::NAN } else { x },
                y: 8.5,
                z,
                seq: s,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                target_system: 1,
                target_component: 0,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                autocontinue: 1,
                ..Default::default()
            })
        }),
        // Mission messages for other vehicles (a clear, a set-current, a count).
        (other_target(), any::<u16>()).prop_map(move |((ts, tc), s)| {
            match s % 3 {
                0 => MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                    target_system: ts,
                    target_component: tc,
                    mission_type: mission,
                }),
                1 => MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                    seq: s % 3,
                    target_system: ts,
                    target_component: tc,
                }),
                _ => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: 0,
                    target_system: ts,
                    target_component: tc,
                    mission_type: mission,
                    opaque_id: 0,
                }),
            }
        }),
        // MISSION_SET_CURRENT to an item that does not exist (refused).
        (3u16..=u16::MAX).prop_map(
            |s| MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq: s,
                target_system: 1,
                target_component: 1
            })
        ),
        // Requests, ACKs and downloads at random seqs.
        (any::<u16>(), any::<bool>()).prop_map(move |(s, int)| if int {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: s,
                target_system: 1,
                target_component: 1,
                mission_type: mission,
            })
        } else {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq: s,
                target_system: 1,
                target_component: 1,
                mission_type: mission,
            })
        }),
        prop::sample::select(vec![
            MavMissionResult::MAV_MISSION_ACCEPTED,
            MavMissionResult::MAV_MISSION_ERROR,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
        ])
        .prop_map(move |r| MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 1,
            target_component: 1,
            mavtype: r,
            mission_type: mission,
            opaque_id: 0
        })),
        Just(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: mission
            }
        )),
        // Parameters: unknown names with any value, real names with non-finite values.
        (
            prop::sample::select(vec![
                "NOPE",
                "",
                "MIS_TAKEOFF_ALT",
                "CPS_RATE_REF",
                "NAV_ACC_RAD",
                "NAME_LONGER_THAN_16_CHARS"
            ]),
            hostile_f32()
        )
            .prop_filter_map(
                "finite values of real parameters are legitimate",
                |(name, v)| {
                    let known = matches!(name, "MIS_TAKEOFF_ALT" | "CPS_RATE_REF" | "NAV_ACC_RAD");
                    (!known || !v.is_finite()).then(|| {
                        MavMessage::PARAM_SET(PARAM_SET_DATA {
                            param_value: v,
                            target_system: 1,
                            target_component: 1,
                            param_id: encode_char_array(name),
                            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                        })
                    })
                }
            ),
        (
            any::<i16>(),
            prop::sample::select(vec!["NOPE", "MPC_XY_CRUISE", ""])
        )
            .prop_map(|(i, name)| {
                MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                    param_index: i,
                    target_system: 1,
                    target_component: 1,
                    param_id: encode_char_array(name),
                })
            }),
        // Setpoints outside OFFBOARD, with hostile values.
        (hostile_f32(), hostile_f32(), hostile_f32()).prop_map(|(x, y, z)| {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                x,
                y,
                z,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            })
        }),
        (any::<u64>(), any::<u32>(), any::<u8>(), any::<u8>()).prop_map(|(t, s, ts, tc)| {
            MavMessage::PING(PING_DATA {
                time_usec: t,
                seq: s,
                target_system: ts % 2,
                target_component: tc % 2,
            })
        }),
    ]
}

/// Message ids the dispatcher handles, for random-payload frames.
const HANDLED_IDS: [u32; 20] = [
    0, 4, 20, 21, 23, 39, 40, 41, 43, 44, 45, 47, 51, 73, 75, 76, 84, 37, 38, 66,
];

fn hostile() -> impl Strategy<Value = Hostile> {
    let bytes = |max: usize| {
        prop::collection::vec(
            prop_oneof![1 => Just(0xfdu8), 1 => Just(0xfeu8), 6 => any::<u8>()],
            0..max,
        )
    };
    prop_oneof![
        2 => bytes(300).prop_map(Hostile::Noise),
        4 => (
            prop_oneof![4 => prop::sample::select(HANDLED_IDS.to_vec()), 1 => 0u32..(1 << 24)],
            prop::collection::vec(any::<u8>(), 0..64),
            any::<u8>(),
        )
            .prop_map(|(id, p, s)| Hostile::Frame(id, p, s)),
        1 => (prop_oneof![Just(39u32), Just(73), Just(75), Just(76), 0u32..(1 << 24)], bytes(64))
            .prop_map(|(id, p)| Hostile::Undecodable(id, p)),
        6 => (0..SENDERS.len(), hostile_message()).prop_map(|(s, m)| Hostile::Msg(s, m)),
    ]
}

fn feed(b: &mut Bench, h: Hostile) {
    let counters = LinkCounters::default();
    let decoded = match h {
        Hostile::Noise(bytes) => decode_datagram(0, &bytes, &counters),
        Hostile::Frame(id, payload, sysid) => {
            decode_datagram(0, &encode_raw(sysid, 0, id, &payload), &counters)
        }
        Hostile::Undecodable(msg_id, payload) => {
            return b.v.dispatch(Inbound::Undecodable {
                link: 0,
                from: GCS,
                msg_id,
                payload,
            })
        }
        Hostile::Msg(s, msg) => return b.msg(SENDERS[s], msg),
    };
    for f in decoded {
        match &f {
            Inbound::Msg { msg, .. } if alters_flight(msg) => {}
            _ => b.v.dispatch(f),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn hostile_traffic_while_a_mission_flies(
        ops in prop::collection::vec((0usize..12, hostile()), 1..40)
    ) {
        let (mut b, items) = flying();
        let id = b.v.store.opaque_id();
        for (steps, h) in ops {
            b.steps(steps);
            feed(&mut b, h);
            prop_assert!(Arc::ptr_eq(b.v.store.items(), &items), "the active mission was replaced");
            prop_assert_eq!(b.v.store.opaque_id(), id);
        }
        let t_end = b.v.sim.time() + FINISH_WITHIN_S;
        while b.state() != MissionState::MISSION_STATE_COMPLETE && b.v.sim.time() < t_end {
            b.steps(50);
        }
        prop_assert_eq!(b.state(), MissionState::MISSION_STATE_COMPLETE, "t = {}", b.v.sim.time());
        b.reached.sort_unstable();
        prop_assert_eq!(&b.reached, &vec![0u16, 1, 2]);
        prop_assert!(Arc::ptr_eq(b.v.store.items(), &items));
    }
}

/// Without hostile traffic the bench flies the mission (the property
/// above is not vacuous).
#[test]
fn the_bench_mission_completes() {
    let (mut b, _) = flying();
    let t_end = b.v.sim.time() + FINISH_WITHIN_S;
    while b.state() != MissionState::MISSION_STATE_COMPLETE && b.v.sim.time() < t_end {
        b.steps(50);
    }
    assert_eq!(b.state(), MissionState::MISSION_STATE_COMPLETE);
    b.reached.sort_unstable();
    assert_eq!(b.reached, vec![0, 1, 2]);
}
