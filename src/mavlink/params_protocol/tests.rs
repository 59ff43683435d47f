//! Unit tests of the parameter protocol.

use super::super::dialect::{
    MavParamType, PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
    PARAM_VALUE_DATA,
};
use super::super::encode_char_array;
use super::*;
use crate::autopilot::params::{Binding, ParamDef, ParamType, PARAMS};

const GCS: MavId = MavId::new(245, 190);

fn table() -> ParamTable {
    ParamTable::with_defaults(MavId::VEHICLE)
}

/// A REAL32-only row for hand-built tables.
fn spec(name: &'static str, default: f64, min: f64, max: f64) -> ParamDef {
    ParamDef {
        name,
        ty: ParamType::Real32,
        default,
        min,
        max,
        unit: "",
        values: &[],
        description: "test",
        bind: Binding::Stored,
    }
}

/// The current value of `name` as f64.
fn num(t: &ParamTable, name: &str) -> Option<f64> {
    t.get(name).map(ParamValue::as_f64)
}

/// PARAM_SET of `v` with its type, as MAVSDK sends it (an INT32 as the
/// integer's bytes in the float).
fn set_value(name: &str, v: ParamValue) -> MavMessage {
    let (param_value, param_type) = v.to_wire();
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value,
        target_system: 1,
        target_component: 1,
        param_id: encode_char_array(name),
        param_type,
    })
}

fn set_int(name: &str, v: i32) -> MavMessage {
    set_value(name, ParamValue::Int(v))
}

fn set_msg(name: &str, v: f32) -> MavMessage {
    set_value(name, ParamValue::Real(v))
}

fn read_msg(raw: [u8; 16], index: i16) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: index,
        target_system: 1,
        target_component: 0,
        param_id: raw.into(),
    })
}

fn values(out: &ParamOutput) -> Vec<PARAM_VALUE_DATA> {
    out.send
        .iter()
        .filter_map(|o| match &o.msg {
            MavMessage::PARAM_VALUE(v) => {
                assert_eq!(o.dest, Dest::Broadcast);
                Some(v.clone())
            }
            _ => None,
        })
        .collect()
}

fn errors(out: &ParamOutput) -> Vec<PARAM_ERROR_DATA> {
    out.send
        .iter()
        .filter_map(|o| match &o.msg {
            MavMessage::PARAM_ERROR(e) => Some(e.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn default_table_is_valid_and_has_the_issue_names() {
    let t = ParamTable::new(MavId::VEHICLE, PARAMS.to_vec()).expect("valid");
    for n in [
        "MIS_TAKEOFF_ALT",
        "RTL_RETURN_ALT",
        "NAV_ACC_RAD",
        "MPC_XY_CRUISE",
        "MPC_LAND_SPEED",
        "COM_DL_LOSS_T",
        "NAV_DLL_ACT",
        "GF_MAX_HOR_DIST",
        "GF_MAX_VER_DIST",
        "GF_ACTION",
        "COM_DISARM_LAND",
        "CPS_RATE_REF",
        "CPS_RATE_MIN",
        "CPS_RATE_MAX",
        "CPS_MODE",
        "CPS_K_C",
        "CPS_K_CP_POS",
    ] {
        assert!(t.get(n).is_some(), "{n}");
    }
    assert_eq!(num(&t, "MIS_TAKEOFF_ALT"), Some(2.5));
    assert_eq!(num(&t, "CPS_RATE_REF"), Some(30.0));
    assert_eq!(num(&t, "CPS_RATE_MIN"), Some(1.0));
    assert_eq!(num(&t, "CPS_RATE_MAX"), Some(1000.0));
    assert_eq!(num(&t, "CPS_MODE"), Some(0.0));
}

#[test]
fn bad_tables_are_refused_with_reasons() {
    let ok = |n: &'static str| spec(n, 1.0, 0.0, 2.0);
    let v = MavId::VEHICLE;
    assert!(matches!(
        ParamTable::new(v, vec![ok("")]),
        Err(ParamTableError::BadName(_))
    ));
    assert!(matches!(
        ParamTable::new(v, vec![ok("ABCDEFGHIJKLMNOPQ")]),
        Err(ParamTableError::BadName(_))
    ));
    assert!(matches!(
        ParamTable::new(v, vec![ok("A B")]),
        Err(ParamTableError::BadName(_))
    ));
    assert!(
        ParamTable::new(v, vec![ok("ABCDEFGHIJKLMNOP")]).is_ok(),
        "16 chars is fine"
    );
    assert!(matches!(
        ParamTable::new(v, vec![ok("A"), ok("A")]),
        Err(ParamTableError::Duplicate(_))
    ));
    let bad_default = spec("A", 3.0, 0.0, 2.0);
    assert!(matches!(
        ParamTable::new(v, vec![bad_default]),
        Err(ParamTableError::BadRange { .. })
    ));
    let nan = spec("A", 1.0, f64::NAN, 2.0);
    assert!(matches!(
        ParamTable::new(v, vec![nan]),
        Err(ParamTableError::BadRange { .. })
    ));
}

#[test]
fn request_list_asks_for_every_value_in_index_order() {
    let mut t = table();
    let out = t.handle(
        GCS,
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
    );
    assert!(out.send_all && out.send.is_empty());
    for i in 0..t.len() {
        let Some(MavMessage::PARAM_VALUE(v)) = t.param_value(i) else {
            panic!()
        };
        assert_eq!(
            (v.param_index as usize, v.param_count as usize),
            (i, t.len())
        );
        assert_eq!(v.param_type, wire_type(t.spec(i).unwrap().ty));
        assert_eq!(decode_char_array(&*v.param_id), t.spec(i).unwrap().name);
    }
    assert!(t.param_value(t.len()).is_none());
    // Not for us.
    let out = t.handle(
        GCS,
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 2,
            target_component: 1,
        }),
    );
    assert_eq!(out, ParamOutput::default());
    let out = t.handle(
        GCS,
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 190,
        }),
    );
    assert_eq!(out, ParamOutput::default());
}

#[test]
fn read_by_name_and_by_index() {
    let mut t = table();
    let name: [u8; 16] = *encode_char_array::<16>("MIS_TAKEOFF_ALT");
    let v = values(&t.handle(GCS, &read_msg(name, -1)));
    assert_eq!(v.len(), 1);
    assert_eq!(
        (v[0].param_value, v[0].param_index as usize),
        (2.5, t.index_of("MIS_TAKEOFF_ALT").unwrap())
    );
    // By index: the name is ignored.
    let v = values(&t.handle(GCS, &read_msg(*b"garbage\xff\xfe\0\0\0\0\0\0\0", 11)));
    assert_eq!(decode_char_array(&*v[0].param_id), "CPS_RATE_REF");
    // Unknown name / index: no PARAM_VALUE, PARAM_ERROR + reason.
    for (raw, idx) in [
        (*b"NOPE\0\0\0\0\0\0\0\0\0\0\0\0", -1),
        (name, 999),
        (
            *b"\xff\xfe\xfd\xfc\xfb\xfa\xf9\xf8\xf7\xf6\xf5\xf4\xf3\xf2\xf1\xf0",
            -1,
        ),
    ] {
        let out = t.handle(GCS, &read_msg(raw, idx));
        assert!(values(&out).is_empty());
        let e = errors(&out);
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].error, MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST);
        assert_eq!(
            (e[0].target_system, e[0].target_component, e[0].param_index),
            (245, 190, idx)
        );
        assert_eq!(*e[0].param_id, raw, "the id is echoed as sent");
        assert!(out.notice.is_some());
    }
}

#[test]
fn set_is_echoed_bit_exactly() {
    let mut t = table();
    for v in [0.1f32, 3.3, 7.000001, 1.0e-3] {
        let out = t.handle(GCS, &set_msg("MIS_TAKEOFF_ALT", v));
        let pv = values(&out);
        assert_eq!(pv.len(), 1);
        assert_eq!(pv[0].param_value.to_bits(), v.to_bits());
        assert_eq!(pv[0].param_type, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert_eq!(decode_char_array(&*pv[0].param_id), "MIS_TAKEOFF_ALT");
        assert!(errors(&out).is_empty() && out.notice.is_none());
        assert_eq!(out.changed.as_ref().unwrap().new, ParamValue::Real(v));
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), Some(ParamValue::Real(v)));
    }
    // Setting the same value again is idempotent and echoed again.
    let out = t.handle(GCS, &set_msg("MIS_TAKEOFF_ALT", 1.0e-3));
    assert_eq!(values(&out).len(), 1);
}

#[test]
fn refused_sets_echo_the_old_value_with_a_reason() {
    let mut t = table();
    let cases: &[(&str, f32, MavParamError)] = &[
        (
            "MIS_TAKEOFF_ALT",
            81.0,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
        (
            "MIS_TAKEOFF_ALT",
            f32::NAN,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
        (
            "MIS_TAKEOFF_ALT",
            f32::INFINITY,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
        (
            "CPS_RATE_REF",
            0.5,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
        (
            "CPS_RATE_REF",
            1000.5,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
        // Cross constraint: the reference must stay within [min, max].
        (
            "CPS_RATE_MIN",
            50.0,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ),
    ];
    let mut msgs: Vec<(&str, MavMessage, MavParamError)> = cases
        .iter()
        .map(|&(name, v, code)| (name, set_msg(name, v), code))
        .collect();
    // INT32: out of range, and a value PX4 does not define (NAV_DLL_ACT 4).
    for (name, v) in [
        ("CPS_MODE", 2),
        ("CPS_MODE", -1),
        ("NAV_DLL_ACT", 4),
        ("GF_ACTION", 6),
    ] {
        msgs.push((
            name,
            set_int(name, v),
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
        ));
    }
    for (name, m, code) in msgs {
        let old = t.get(name).unwrap();
        let out = t.handle(GCS, &m);
        let pv = values(&out);
        assert_eq!(pv.len(), 1, "{name} {m:?}");
        assert_eq!(
            pv[0].param_value.to_bits(),
            old.to_wire().0.to_bits(),
            "old value echoed"
        );
        assert_eq!(pv[0].param_type, old.to_wire().1);
        assert_eq!(errors(&out)[0].error, code);
        assert!(
            out.notice.as_ref().unwrap().contains(name),
            "{:?}",
            out.notice
        );
        assert!(out.changed.is_none());
        assert!(t.get(name).unwrap().same_bits(old));
    }
    // Wrong type, either way: not applied, not echoed (as PX4), a
    // TYPE_MISMATCH PARAM_ERROR and a reason.
    for m in [set_msg("CPS_MODE", 1.0), {
        let mut m = set_int("MIS_TAKEOFF_ALT", 3);
        if let MavMessage::PARAM_SET(d) = &mut m {
            d.param_type = MavParamType::MAV_PARAM_TYPE_INT32;
        }
        m
    }] {
        let out = t.handle(GCS, &m);
        assert!(values(&out).is_empty(), "{m:?}");
        assert_eq!(
            errors(&out)[0].error,
            MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH
        );
        assert!(
            out.notice.as_ref().unwrap().contains("INT32"),
            "{:?}",
            out.notice
        );
        assert!(out.changed.is_none());
    }
    assert_eq!(t.get("CPS_MODE"), Some(ParamValue::Int(0)));
    assert_eq!(t.get("MIS_TAKEOFF_ALT"), Some(ParamValue::Real(2.5)));
    // The rate triple can move in a consistent order.
    assert!(t.set("CPS_RATE_REF", 100.0).is_ok());
    assert!(t.set("CPS_RATE_MIN", 50.0).is_ok());
    assert!(t.set("CPS_RATE_MAX", 99.0).is_err());
}

#[test]
fn unknown_and_hostile_names_never_panic() {
    let mut t = table();
    let hostile: [[u8; 16]; 4] = [
        [0xff; 16],
        *b"MIS_TAKEOFF_ALTX", // 16 bytes, no NUL, not a name
        [0; 16],
        *b"MIS_TAKEOFF_ALT\xff",
    ];
    for raw in hostile {
        let m = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 1.0,
            target_system: 0,
            target_component: 0,
            param_id: raw.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        let out = t.handle(GCS, &m);
        assert!(
            values(&out).is_empty(),
            "no PARAM_VALUE for an unknown name"
        );
        assert_eq!(
            errors(&out)[0].error,
            MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST
        );
        assert!(out.notice.is_some());
    }
    // A name of exactly 16 bytes without NUL matches.
    let mut t16 = ParamTable::new(
        MavId::VEHICLE,
        vec![spec("ABCDEFGHIJKLMNOP", 1.0, 0.0, 2.0)],
    )
    .unwrap();
    let out = t16.handle(GCS, &set_msg("ABCDEFGHIJKLMNOP", 1.5));
    assert_eq!(values(&out)[0].param_value, 1.5);
    assert_eq!(*values(&out)[0].param_id, *b"ABCDEFGHIJKLMNOP");
    // Messages for someone else: nothing.
    let mut m = set_msg("MIS_TAKEOFF_ALT", 3.0);
    if let MavMessage::PARAM_SET(d) = &mut m {
        d.target_system = 7;
    }
    assert_eq!(t.handle(GCS, &m), ParamOutput::default());
    assert_eq!(num(&t, "MIS_TAKEOFF_ALT"), Some(2.5));
}

#[test]
fn state_file_round_trips_bit_exactly() {
    let mut t = table();
    assert!(
        !t.to_state_string().contains('='),
        "defaults are not written"
    );
    t.set("MIS_TAKEOFF_ALT", 0.1).unwrap();
    t.set("CPS_RATE_REF", 123.456).unwrap();
    t.set("CPS_K_C", 1.0e-7).unwrap();
    t.set("NAV_DLL_ACT", 2.0).unwrap();
    let s = t.to_state_string();
    let mut u = table();
    let w = u.apply_state_str(&s).unwrap();
    assert!(w.is_empty(), "{w:?}");
    for i in 0..t.len() {
        assert!(
            t.get_index(i).unwrap().same_bits(u.get_index(i).unwrap()),
            "{}",
            t.spec(i).unwrap().name
        );
    }
}

#[test]
fn state_file_bad_entries_are_skipped_with_warnings() {
    let mut t = table();
    let text = "[params]\nMIS_TAKEOFF_ALT = 5\nNOPE = 1.0\nCPS_MODE = 0.5\nRTL_RETURN_ALT = \"high\"\nGF_ACTION = 3\n";
    let w = t.apply_state_str(text).unwrap();
    assert_eq!(w.len(), 3, "{w:?}");
    assert_eq!(num(&t, "MIS_TAKEOFF_ALT"), Some(5.0));
    assert_eq!(num(&t, "GF_ACTION"), Some(3.0));
    assert_eq!(num(&t, "CPS_MODE"), Some(0.0));
    // An inconsistent rate triple keeps the current rates.
    let w = t
        .apply_state_str("[params]\nCPS_RATE_MIN = 100.0\nCPS_RATE_REF = 50.0\n")
        .unwrap();
    assert_eq!(w.len(), 1);
    assert_eq!(
        (num(&t, "CPS_RATE_MIN"), num(&t, "CPS_RATE_REF")),
        (Some(1.0), Some(30.0))
    );
    // The order inside a file does not matter for a consistent triple.
    t.set("CPS_RATE_MAX", 40.0).unwrap();
    let w = t
        .apply_state_str("[params]\nCPS_RATE_REF = 900.0\nCPS_RATE_MAX = 1000.0\n")
        .unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(num(&t, "CPS_RATE_REF"), Some(900.0));
    // Not TOML / wrong shape: an error, nothing changed.
    assert!(matches!(
        t.apply_state_str("[params"),
        Err(ParamStateError::Toml(_))
    ));
    assert!(matches!(
        t.apply_state_str("params = 3"),
        Err(ParamStateError::Shape(_))
    ));
    assert_eq!(t.apply_state_str("").unwrap().len(), 1);
    assert_eq!(num(&t, "CPS_RATE_REF"), Some(900.0));
}

#[test]
fn every_parameter_travels_with_its_px4_type() {
    let t = table();
    for (i, (d, v)) in t.iter().enumerate() {
        let Some(MavMessage::PARAM_VALUE(pv)) = t.param_value(i) else {
            panic!("{}", d.name)
        };
        assert_eq!(pv.param_type, wire_type(d.ty), "{}", d.name);
        assert_eq!(ParamValue::from_wire(d.ty, pv.param_value), v, "{}", d.name);
    }
    let ty = |n: &str| t.spec(t.index_of(n).unwrap()).unwrap().ty;
    for n in [
        "NAV_DLL_ACT",
        "GF_ACTION",
        "COM_DL_LOSS_T",
        "COM_OBL_RC_ACT",
        "NAV_RCL_ACT",
        "COM_RCL_EXCEPT",
        "CPS_MODE",
        "CPS_MIS_MODE",
        "MAV_SYS_ID",
        "MAV_TYPE",
        "SYS_AUTOSTART",
    ] {
        assert_eq!(ty(n), ParamType::Int32, "{n}");
    }
    for n in [
        "MPC_XY_VEL_MAX",
        "MPC_TKO_SPEED",
        "RTL_DESCEND_ALT",
        "COM_DISARM_PRFLT",
        "COM_OF_LOSS_T",
        "MIS_TAKEOFF_ALT",
    ] {
        assert_eq!(ty(n), ParamType::Real32, "{n}");
    }
    // PX4's defaults.
    assert_eq!(num(&t, "RTL_RETURN_ALT"), Some(60.0));
    assert_eq!(num(&t, "NAV_DLL_ACT"), Some(0.0));
    assert_eq!(num(&t, "MPC_XY_CRUISE"), Some(5.0));
    assert_eq!(num(&t, "MPC_XY_VEL_MAX"), Some(12.0));
}

#[test]
fn int_set_and_get_are_bytewise() {
    let mut t = table();
    let out = t.handle(GCS, &set_int("NAV_DLL_ACT", 2));
    let pv = values(&out);
    assert_eq!(pv.len(), 1);
    assert_eq!(pv[0].param_type, MavParamType::MAV_PARAM_TYPE_INT32);
    assert_eq!(pv[0].param_value.to_bits(), 2, "the int32's bytes");
    assert!(errors(&out).is_empty() && out.notice.is_none());
    assert_eq!(
        out.changed.map(|c| (c.old, c.new)),
        Some((ParamValue::Int(0), ParamValue::Int(2)))
    );
    assert_eq!(t.get("NAV_DLL_ACT"), Some(ParamValue::Int(2)));
    let name: [u8; 16] = *encode_char_array::<16>("NAV_DLL_ACT");
    let pv = values(&t.handle(GCS, &read_msg(name, -1)));
    assert_eq!(pv[0].param_value.to_bits(), 2);
    assert_eq!(pv[0].param_type, MavParamType::MAV_PARAM_TYPE_INT32);
    // A large id survives the float field (2 as a float would be 0x40000000).
    t.set("SYS_AUTOSTART", 1_000_001.0).unwrap();
    let i = t.index_of("SYS_AUTOSTART").unwrap();
    let Some(MavMessage::PARAM_VALUE(pv)) = t.param_value(i) else {
        panic!()
    };
    assert_eq!(pv.param_value.to_bits(), 1_000_001);
}

fn hash_of(out: &ParamOutput) -> u32 {
    match out.send.as_slice() {
        [Outgoing {
            dest: Dest::Peer(p),
            msg: MavMessage::PARAM_VALUE(v),
        }] => {
            assert_eq!(*p, GCS);
            assert_eq!(decode_char_array(&*v.param_id), HASH_CHECK);
            assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_UINT32);
            assert_eq!(v.param_index, u16::MAX, "index -1");
            v.param_value.to_bits()
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn hash_check_is_served_first_on_request_and_follows_the_values() {
    let mut t = table();
    let list = t.list();
    assert_eq!(list.len(), t.len() + 1);
    let MavMessage::PARAM_VALUE(first) = &list[0] else {
        panic!()
    };
    assert_eq!(decode_char_array(&*first.param_id), HASH_CHECK);
    assert_eq!(first.param_value.to_bits(), t.hash());
    assert_eq!(first.param_count as usize, t.len());
    let hash_name: [u8; 16] = *encode_char_array::<16>(HASH_CHECK);
    let h0 = hash_of(&t.handle(GCS, &read_msg(hash_name, -1)));
    assert_eq!(h0, t.hash());
    // The same values give the same hash; any changed value another.
    assert_eq!(table().hash(), h0);
    t.set("MIS_TAKEOFF_ALT", 3.0).unwrap();
    let h1 = hash_of(&t.handle(GCS, &read_msg(hash_name, -1)));
    assert_ne!(h1, h0);
    t.set("NAV_DLL_ACT", 1.0).unwrap();
    assert_ne!(t.hash(), h1);
    t.set("NAV_DLL_ACT", 0.0).unwrap();
    assert_eq!(t.hash(), h1, "back to the same set");
    // PARAM_SET _HASH_CHECK (QGC's "cache hit, stop") gets no answer and
    // no error.
    let out = t.handle(GCS, &set_msg(HASH_CHECK, 0.0));
    assert_eq!(out, ParamOutput::default());
    // Not a parameter: not in the count, not settable, not a row name.
    assert!(t.index_of(HASH_CHECK).is_none());
    assert!(matches!(
        ParamTable::new(MavId::VEHICLE, vec![spec("_HASH_CHECK", 1.0, 0.0, 2.0)]),
        Err(ParamTableError::BadName(_))
    ));
}

#[test]
fn typed_state_file_and_files_from_before_the_types_load() {
    let mut t = table();
    t.set("NAV_DLL_ACT", 2.0).unwrap();
    t.set("MIS_TAKEOFF_ALT", 4.0).unwrap();
    let s = t.to_state_string();
    assert!(s.contains("NAV_DLL_ACT = 2\n"), "{s}");
    assert!(s.contains("MIS_TAKEOFF_ALT = 4.0\n"), "{s}");
    // Written when every parameter was REAL32: whole floats for the INT32s.
    let old = "[params]\nNAV_DLL_ACT = 3.0\nCOM_DL_LOSS_T = 20.0\nCPS_MIS_MODE = 2.0\nCPS_MODE = 1\nMIS_TAKEOFF_ALT = 3.5\n";
    let mut u = table();
    let w = u.apply_state_str(old).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(u.get("NAV_DLL_ACT"), Some(ParamValue::Int(3)));
    assert_eq!(u.get("COM_DL_LOSS_T"), Some(ParamValue::Int(20)));
    assert_eq!(u.get("CPS_MIS_MODE"), Some(ParamValue::Int(2)));
    assert_eq!(u.get("CPS_MODE"), Some(ParamValue::Int(1)));
    assert_eq!(u.get("MIS_TAKEOFF_ALT"), Some(ParamValue::Real(3.5)));
    // A fraction for an INT32 is refused with a warning naming it.
    let w = u.apply_state_str("[params]\nNAV_DLL_ACT = 1.5\n").unwrap();
    assert!(w.len() == 1 && w[0].contains("NAV_DLL_ACT"), "{w:?}");
    assert_eq!(u.get("NAV_DLL_ACT"), Some(ParamValue::Int(3)));
}
