//! Component metadata (MAVLink's component information service,
//! <https://mavlink.io/en/services/component_information.html>): the files a
//! ground station downloads over MAVLink FTP to document the vehicle's
//! parameters, as PX4 serves them.
//!
//! - `component_general.json` (COMP_METADATA_TYPE_GENERAL, MAVLink's
//!   `component_metadata/general.schema.json`; PX4 writes it with
//!   `src/lib/component_information/generate_component_general.py`):
//!   `version` 1 and one `metadataTypes` entry, the parameter file's `mftp://`
//!   URI and its CRC32.
//! - `parameters.json` (COMP_METADATA_TYPE_PARAMETER, PX4's
//!   `parameters.json` layout, which QGC's `CompInfoParam` and MAVSDK's
//!   ComponentMetadata read): every row of the one parameter table
//!   ([`PARAMS`]) with its type, default, range, units, description and
//!   enumerated values, so QGC shows the `CPS_*` parameters' docs.
//!
//! COMPONENT_METADATA (397), answered on MAV_CMD_REQUEST_MESSAGE, names the
//! general file and its CRC (PX4 `streams/COMPONENT_METADATA.hpp`); so does
//! the deprecated COMPONENT_INFORMATION (395) that older ground stations
//! ask for, which PX4 answers too (`streams/COMPONENT_INFORMATION.hpp`). The
//! files are served uncompressed (the spec's `.xz` is optional: clients
//! decompress by file extension).

use super::dialect::*;
use super::ftp::crc32::crc32;
use super::ftp::FileTree;
use crate::autopilot::params::{ParamDef, ParamType, PARAMS};
use serde_json::{json, Map, Value};
use std::sync::{Arc, LazyLock};

/// Message id of COMPONENT_METADATA.
pub const MSG_ID_COMPONENT_METADATA: u32 = 397;
/// Message id of COMPONENT_INFORMATION (deprecated for COMPONENT_METADATA).
pub const MSG_ID_COMPONENT_INFORMATION: u32 = 395;
/// Where the general metadata file is served (PX4's directory).
pub const GENERAL_PATH: &str = "etc/extras/component_general.json";
/// Where the parameter metadata file is served.
pub const PARAMETERS_PATH: &str = "etc/extras/parameters.json";
/// `COMP_METADATA_TYPE_PARAMETER`.
pub const COMP_METADATA_TYPE_PARAMETER: u32 = 1;

/// The `mftp://` URI of a served path (PX4's form: no slash after `//`).
pub fn mftp_uri(path: &str) -> String {
    format!("mftp://{path}")
}

/// The parameter group QGC files a parameter under, from its name's prefix
/// (PX4's group names where the prefix is PX4's).
fn group(name: &str) -> &'static str {
    match name.split('_').next().unwrap_or("") {
        "CPS" => "Co-regulation (coreg)",
        "COM" => "Commander",
        "MPC" => "Multicopter Position Control",
        "MC" => "Multicopter Attitude Control",
        "NAV" | "MIS" => "Mission",
        "RTL" => "Return Mode",
        "GF" => "Geofence",
        "FD" => "Failure Detector",
        "MAV" => "MAVLink",
        "SYS" => "System",
        _ => "Miscellaneous",
    }
}

/// A number as JSON: a whole number for an INT32 parameter, None when not
/// finite (the schema's "no limit" is leaving the key out).
fn number(ty: ParamType, v: f64) -> Option<Value> {
    if !v.is_finite() {
        return None;
    }
    Some(match ty {
        ParamType::Int32 => Value::from(v.round() as i64),
        ParamType::Real32 => Value::from(v),
    })
}

/// The first sentence of a description: QGC shows it as the short text.
fn first_sentence(text: &str) -> &str {
    let short = text.split(". ").next().unwrap_or(text);
    short.strip_suffix('.').unwrap_or(short)
}

/// One parameter's entry of `parameters.json`.
fn parameter_entry(def: &ParamDef) -> Value {
    let mut e = Map::new();
    e.insert("name".into(), def.name.into());
    let ty = match def.ty {
        ParamType::Int32 => "Int32",
        ParamType::Real32 => "Float",
    };
    e.insert("type".into(), ty.into());
    for (key, v) in [("default", def.default), ("min", def.min), ("max", def.max)] {
        if let Some(n) = number(def.ty, v) {
            e.insert(key.into(), n);
        }
    }
    if !def.unit.is_empty() {
        e.insert("units".into(), def.unit.into());
    }
    e.insert("shortDesc".into(), first_sentence(def.description).into());
    e.insert("longDesc".into(), def.description.into());
    e.insert("group".into(), group(def.name).into());
    e.insert("category".into(), "Standard".into());
    if !def.values.is_empty() {
        let values: Vec<Value> = def
            .values
            .iter()
            .map(|&(value, what)| json!({"value": value, "description": what}))
            .collect();
        e.insert("values".into(), values.into());
    }
    Value::Object(e)
}

/// `parameters.json` for `defs`.
pub fn parameters_json(defs: &[ParamDef]) -> String {
    let parameters: Vec<Value> = defs.iter().map(parameter_entry).collect();
    json!({"version": 1, "scope": "Firmware", "parameters": parameters}).to_string()
}

/// `component_general.json` pointing at the parameter file whose CRC32 is
/// `parameters_crc`.
pub fn general_json(parameters_crc: u32) -> String {
    json!({
        "version": 1,
        "vendorName": "coreg",
        "modelName": "coreg SITL quadrotor",
        "metadataTypes": [{
            "type": COMP_METADATA_TYPE_PARAMETER,
            "uri": mftp_uri(PARAMETERS_PATH),
            "fileCrc": parameters_crc,
        }],
    })
    .to_string()
}

/// The metadata files and the general file's CRC32.
pub struct Metadata {
    /// The files, as the FTP server serves them.
    pub files: Arc<FileTree>,
    /// CRC32 of the general file (COMPONENT_METADATA `file_crc`).
    pub general_crc: u32,
}

impl Metadata {
    /// The files for the parameter rows `defs`.
    pub fn build(defs: &[ParamDef]) -> Self {
        let parameters = parameters_json(defs).into_bytes();
        let general = general_json(crc32(&parameters)).into_bytes();
        let general_crc = crc32(&general);
        let files = FileTree::new()
            .with_file(PARAMETERS_PATH, parameters)
            .with_file(GENERAL_PATH, general);
        Metadata {
            files: Arc::new(files),
            general_crc,
        }
    }
}

/// The vehicle's metadata, built once from [`PARAMS`] (static from boot,
/// as the spec requires).
pub fn metadata() -> &'static Metadata {
    static METADATA: LazyLock<Metadata> = LazyLock::new(|| Metadata::build(&PARAMS));
    &METADATA
}

/// COMPONENT_METADATA as PX4 answers REQUEST_MESSAGE 397: the general
/// file's URI and CRC.
pub fn component_metadata(time_boot_ms: u32) -> MavMessage {
    MavMessage::COMPONENT_METADATA(COMPONENT_METADATA_DATA {
        time_boot_ms,
        file_crc: metadata().general_crc,
        uri: super::encode_char_array(&mftp_uri(GENERAL_PATH)),
    })
}

/// COMPONENT_INFORMATION as PX4 answers REQUEST_MESSAGE 395: the same
/// general file, no peripherals file.
#[allow(deprecated)]
pub fn component_information(time_boot_ms: u32) -> MavMessage {
    MavMessage::COMPONENT_INFORMATION(COMPONENT_INFORMATION_DATA {
        time_boot_ms,
        general_metadata_file_crc: metadata().general_crc,
        general_metadata_uri: super::encode_char_array(&mftp_uri(GENERAL_PATH)),
        ..Default::default()
    })
}

/// The reply to REQUEST_MESSAGE for message `id`, if it is one of this
/// module's.
pub fn requested(id: u32, time_boot_ms: u32) -> Option<MavMessage> {
    match id {
        MSG_ID_COMPONENT_METADATA => Some(component_metadata(time_boot_ms)),
        MSG_ID_COMPONENT_INFORMATION => Some(component_information(time_boot_ms)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(path: &str) -> Value {
        let bytes = metadata().files.file(path).expect("served");
        serde_json::from_slice(&bytes).expect("JSON")
    }

    #[test]
    fn general_file_points_at_the_parameter_file_with_its_crc() {
        let g = parsed(GENERAL_PATH);
        assert_eq!(g["version"], 1);
        let types = g["metadataTypes"].as_array().expect("an array");
        assert_eq!(types.len(), 1);
        assert_eq!(types[0]["type"], 1);
        let uri = types[0]["uri"].as_str().expect("a string");
        let path = uri.strip_prefix("mftp://").expect("an mftp URI");
        let params = metadata()
            .files
            .file(path)
            .expect("the URI names a served file");
        assert_eq!(types[0]["fileCrc"], u64::from(crc32(&params)));
        match component_metadata(5) {
            MavMessage::COMPONENT_METADATA(m) => {
                let general = metadata().files.file(GENERAL_PATH).expect("served");
                assert_eq!(m.file_crc, crc32(&general));
                let uri = crate::mavlink::decode_char_array(&*m.uri);
                assert_eq!(uri, "mftp://etc/extras/component_general.json");
            }
            m => panic!("{m:?}"),
        }
        #[allow(deprecated)]
        match requested(MSG_ID_COMPONENT_INFORMATION, 5) {
            Some(MavMessage::COMPONENT_INFORMATION(m)) => {
                let uri = crate::mavlink::decode_char_array(&*m.general_metadata_uri);
                assert_eq!(uri, "mftp://etc/extras/component_general.json");
                assert_eq!(m.general_metadata_file_crc, metadata().general_crc);
                assert_eq!(
                    crate::mavlink::decode_char_array(&*m.peripherals_metadata_uri),
                    ""
                );
            }
            m => panic!("{m:?}"),
        }
        assert!(requested(396, 5).is_none());
    }

    #[test]
    fn every_parameter_row_is_documented() {
        let p = parsed(PARAMETERS_PATH);
        let entries = p["parameters"].as_array().expect("an array");
        assert_eq!(entries.len(), PARAMS.len());
        for (e, def) in entries.iter().zip(PARAMS.iter()) {
            assert_eq!(e["name"], def.name);
            assert_eq!(e["longDesc"], def.description);
            let short = e["shortDesc"].as_str().expect("a string");
            assert!(!short.is_empty() && def.description.starts_with(short));
            match def.ty {
                ParamType::Int32 => {
                    assert_eq!(e["type"], "Int32");
                    assert_eq!(e["default"].as_i64(), Some(def.default as i64));
                }
                ParamType::Real32 => {
                    assert_eq!(e["type"], "Float");
                    assert_eq!(e["default"].as_f64(), Some(def.default));
                }
            }
            assert_eq!(e["min"].as_f64(), Some(def.min), "{}", def.name);
            assert_eq!(e["max"].as_f64(), Some(def.max), "{}", def.name);
            if !def.unit.is_empty() {
                assert_eq!(e["units"], def.unit);
            }
            let values = e["values"].as_array().map_or(0, Vec::len);
            assert_eq!(values, def.values.len(), "{}", def.name);
        }
    }

    #[test]
    fn coreg_parameters_carry_their_units_and_values() {
        let p = parsed(PARAMETERS_PATH);
        let by_name = |n: &str| {
            p["parameters"]
                .as_array()
                .and_then(|a| a.iter().find(|e| e["name"] == n))
                .cloned()
                .unwrap_or_else(|| panic!("{n} missing"))
        };
        let rate = by_name("CPS_RATE_REF");
        assert_eq!(
            (rate["units"].as_str(), rate["type"].as_str()),
            (Some("Hz"), Some("Float"))
        );
        assert_eq!(rate["group"], "Co-regulation (coreg)");
        let turb = by_name("CPS_WIND_TURB");
        assert_eq!(
            turb["values"][3],
            json!({"value": 3, "description": "severe"})
        );
        assert!(by_name("CPS_MODE")["longDesc"]
            .as_str()
            .is_some_and(|d| d.contains("co-regulated")));
    }

    #[test]
    fn numbers_are_typed_and_limits_optional() {
        assert_eq!(number(ParamType::Int32, 2.0), Some(json!(2)));
        assert_eq!(number(ParamType::Real32, 2.5), Some(json!(2.5)));
        assert_eq!(number(ParamType::Real32, f64::INFINITY), None);
        assert_eq!(first_sentence("One. Two. Three."), "One");
        assert_eq!(first_sentence("Only one."), "Only one");
    }
}
