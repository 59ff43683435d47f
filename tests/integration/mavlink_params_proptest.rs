//! Property test of the parameter protocol: random PARAM_SET /
//! PARAM_REQUEST_READ / PARAM_REQUEST_LIST with hostile names (non-UTF-8, no
//! NUL, near-miss names), values (NaN, inf, out of range) and targets never
//! panic; every value held stays inside its row's checks; every PARAM_SET
//! for us with a known name and the parameter's type is answered with
//! exactly one PARAM_VALUE carrying the value now held (bit for bit, with the
//! parameter's type), one with the wrong type with none and a
//! TYPE_MISMATCH PARAM_ERROR; the state file always round-trips.

use coreg::mavlink::dialect::MavParamError;
use coreg::mavlink::dialect::{
    MavMessage, MavParamType, PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
};
use coreg::mavlink::params_protocol::{wire_type, ParamTable, ParamValue};
use coreg::mavlink::{encode_char_array, MavId};
use proptest::prelude::*;

fn name_bytes(names: Vec<String>) -> impl Strategy<Value = [u8; 16]> {
    let known = proptest::sample::select(names).prop_map(|n| *encode_char_array::<16>(&n));
    prop_oneof![
        6 => known.clone(),
        1 => known.prop_map(|mut b| { b[15] = 0xff; b }),
        1 => any::<[u8; 16]>(),
        1 => Just([0u8; 16]),
    ]
}

fn value() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -100.0f32..2000.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => any::<f32>(),
        1 => (0u8..3).prop_map(f32::from),
    ]
}

fn target() -> impl Strategy<Value = (u8, u8)> {
    prop_oneof![6 => Just((1u8, 1u8)), 1 => Just((0, 0)), 1 => (any::<u8>(), any::<u8>())]
}

fn message(names: Vec<String>) -> impl Strategy<Value = MavMessage> {
    prop_oneof![
        6 => (name_bytes(names.clone()), value(), target(), prop_oneof![9 => Just(MavParamType::MAV_PARAM_TYPE_REAL32), 1 => Just(MavParamType::MAV_PARAM_TYPE_INT32)])
            .prop_map(|(id, v, (ts, tc), ty)| MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: v, target_system: ts, target_component: tc, param_id: id.into(), param_type: ty,
            })),
        2 => (name_bytes(names), prop_oneof![-2i16..40, any::<i16>()], target())
            .prop_map(|(id, idx, (ts, tc))| MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: idx, target_system: ts, target_component: tc, param_id: id.into(),
            })),
        1 => target().prop_map(|(ts, tc)| MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA { target_system: ts, target_component: tc })),
    ]
}

fn names() -> Vec<String> {
    let t = ParamTable::with_defaults(MavId::VEHICLE);
    (0..t.len())
        .filter_map(|i| t.spec(i).map(|s| s.name.to_string()))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn hostile_param_traffic(msgs in proptest::collection::vec(
        message(names()), 1..60)) {
        let mut t = ParamTable::with_defaults(MavId::VEHICLE);
        let from = MavId::new(245, 190);
        for m in &msgs {
            let out = t.handle(from, m);
            for i in 0..t.len() {
                let v = t.get_index(i).unwrap();
                let d = t.spec(i).unwrap();
                prop_assert!(d.check(v.as_f64()).is_ok(), "{} holds {}", d.name, v);
                prop_assert_eq!(v.ty(), d.ty);
            }
            if let MavMessage::PARAM_SET(d) = m {
                let for_us = (d.target_system == 1 || d.target_system == 0) && (d.target_component == 1 || d.target_component == 0);
                let end = d.param_id.iter().position(|&b| b == 0).unwrap_or(16);
                let known = std::str::from_utf8(&d.param_id[..end]).ok().and_then(|n| t.index_of(n));
                let pv: Vec<_> = out.send.iter().filter_map(|o| match &o.msg {
                    MavMessage::PARAM_VALUE(v) => Some(v.clone()), _ => None }).collect();
                match (for_us, known) {
                    (true, Some(i)) if d.param_type != wire_type(t.spec(i).unwrap().ty) => {
                        prop_assert!(pv.is_empty() && out.notice.is_some() && out.changed.is_none());
                        let e: Vec<_> = out.send.iter().filter_map(|o| match &o.msg {
                            MavMessage::PARAM_ERROR(e) => Some(e.error), _ => None }).collect();
                        prop_assert_eq!(e, vec![MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH]);
                    }
                    (true, Some(i)) => {
                        prop_assert_eq!(pv.len(), 1);
                        prop_assert_eq!(pv[0].param_index as usize, i);
                        let held: ParamValue = t.get_index(i).unwrap();
                        prop_assert_eq!(pv[0].param_value.to_bits(), held.to_wire().0.to_bits());
                        prop_assert_eq!(pv[0].param_type, held.to_wire().1);
                        // Accepted iff the value now held is the value sent.
                        prop_assert_eq!(out.changed.is_some(), pv[0].param_value.to_bits() == d.param_value.to_bits() && out.notice.is_none());
                    }
                    (true, None) => prop_assert!(pv.is_empty() && out.notice.is_some()),
                    (false, _) => prop_assert!(out.send.is_empty() && out.changed.is_none()),
                }
            }
        }
        let mut u = ParamTable::with_defaults(MavId::VEHICLE);
        let w = u.apply_state_str(&t.to_state_string()).unwrap();
        prop_assert!(w.is_empty(), "{:?}", w);
        for i in 0..t.len() {
            prop_assert!(t.get_index(i).unwrap().same_bits(u.get_index(i).unwrap()));
        }
    }
}
