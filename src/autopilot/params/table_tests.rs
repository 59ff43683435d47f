//! Tests of the parameter table against the struct it binds.

use super::*;
use std::collections::BTreeSet;

fn fields(p: &AutopilotParams) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(p) {
        Ok(serde_json::Value::Object(m)) => m,
        other => panic!("AutopilotParams serialises as {other:?}"),
    }
}

/// A valid value of `d` other than its default.
fn other_value(d: &ParamDef) -> f64 {
    if let Some(&(n, _)) = d.values.iter().find(|(n, _)| f64::from(*n) != d.default) {
        return f64::from(n);
    }
    let v = if d.default < d.max {
        (d.default + d.max) / 2.0
    } else {
        (d.min + d.default) / 2.0
    };
    if d.ty == ParamType::Int32 {
        v.round()
    } else {
        v
    }
}

#[test]
fn every_field_has_exactly_one_row_and_every_row_one_field() {
    let all: BTreeSet<String> = fields(&AutopilotParams::default())
        .keys()
        .cloned()
        .collect();
    let mut bound = BTreeSet::new();
    for d in PARAMS.iter() {
        if let Binding::Autopilot { field, .. } = d.bind {
            assert!(bound.insert(field.to_string()), "{field} bound twice");
            assert!(all.contains(field), "{}: no field {field}", d.name);
        }
    }
    assert_eq!(all, bound, "fields without a row");
}

#[test]
fn each_row_sets_its_own_field_and_reads_it_back() {
    let base = AutopilotParams::default();
    let before = fields(&base);
    for d in PARAMS.iter() {
        let Binding::Autopilot { field, get, set } = d.bind else {
            continue;
        };
        assert_eq!(get(&base), d.default, "{}: default", d.name);
        let v = other_value(d);
        assert!(d.check(v).is_ok(), "{} {v}", d.name);
        let mut p = base.clone();
        set(&mut p, v);
        assert!(
            (get(&p) - v).abs() < 1e-9,
            "{}: set {v}, got {}",
            d.name,
            get(&p)
        );
        let after = fields(&p);
        let changed: Vec<&String> = after
            .iter()
            .filter(|(k, val)| before.get(*k) != Some(*val))
            .map(|(k, _)| k)
            .collect();
        assert_eq!(changed, vec![field], "{}", d.name);
    }
}

#[test]
fn rows_are_valid() {
    let mut names = BTreeSet::new();
    for d in PARAMS.iter() {
        assert!(
            !d.name.is_empty()
                && d.name.len() <= 16
                && d.name.bytes().all(|b| b.is_ascii_graphic()),
            "{}",
            d.name
        );
        assert!(names.insert(d.name), "{} twice", d.name);
        assert!(d.min <= d.max, "{}", d.name);
        assert_eq!(d.check(d.default), Ok(()), "{}", d.name);
        assert!(!d.description.is_empty(), "{}", d.name);
        for &(n, _) in d.values {
            assert!(d.check(f64::from(n)).is_ok(), "{} value {n}", d.name);
        }
        if matches!(d.bind, Binding::Stored) {
            assert!(d.description.contains("Not simulated"), "{}", d.name);
        }
    }
    assert_eq!(find("MPC_XY_CRUISE").map(|(_, d)| d.default), Some(5.0));
    assert!(find("MPC_XY_CRUSE").is_none());
    assert!(find(MAV_SYS_ID).is_some());
}

#[test]
fn checks_name_the_reason() {
    let (_, d) = find("NAV_DLL_ACT").expect("NAV_DLL_ACT has a row");
    let not_one_of = d.check(4.0).unwrap_err();
    assert!(
        matches!(not_one_of, ParamValueError::NotEnumerated { name: "NAV_DLL_ACT", value, .. } if value == 4.0),
        "{not_one_of}"
    );
    assert!(
        not_one_of
            .to_string()
            .starts_with("NAV_DLL_ACT: 4 is not one of 0 "),
        "{not_one_of}"
    );
    assert!(matches!(
        d.check(1.5),
        Err(ParamValueError::NotWhole { value, .. }) if value == 1.5
    ));
    assert!(matches!(
        d.check(7.0),
        Err(ParamValueError::OutOfRange { value, min, max, .. }) if value == 7.0 && min == d.min && max == d.max
    ));
    let nan = d.check(f64::NAN).unwrap_err();
    assert_eq!(nan.to_string(), "NAV_DLL_ACT: NaN is not a finite number");
    assert_eq!(d.check(6.0), Ok(()));
}

#[test]
fn the_wind_rows_are_exactly_the_wind_names() {
    let rows: BTreeSet<&str> = PARAMS
        .iter()
        .filter(|d| matches!(d.bind, Binding::Wind))
        .map(|d| d.name)
        .collect();
    let names: BTreeSet<&str> = WIND_PARAMS.iter().copied().collect();
    assert_eq!(rows, names);
}
