//! The MAVLink parameter protocol, vehicle side, as a pure table plus message
//! handler (research note `mavlink-vehicle.md` section 4; devguide
//! `services/parameter.md`).
//!
//! - Every parameter is `MAV_PARAM_TYPE_REAL32` and echoed bit for bit:
//!   MAVSDK's `set_param_float` succeeds only when the PARAM_VALUE it gets back
//!   has the same type and the same bits (research note pitfall 12).
//! - Indices are stable (the order of the table) and `param_count` is the
//!   table size.
//! - PARAM_REQUEST_LIST asks the caller to send every PARAM_VALUE in index
//!   order ([`ParamOutput::send_all`], paced by the caller);
//!   PARAM_REQUEST_READ works by name (index -1) and by index; PARAM_SET
//!   stores and broadcasts PARAM_VALUE, and a refused set (out of range,
//!   non-finite, wrong type) broadcasts the *old* value plus a reason for a
//!   STATUSTEXT and a PARAM_ERROR to the sender; an unknown name gets no
//!   PARAM_VALUE, only PARAM_ERROR DOES_NOT_EXIST and a reason.
//! - Values set over MAVLink survive a restart through a small TOML state
//!   file ([`ParamTable::to_state_string`], [`ParamTable::apply_state_str`];
//!   the daemon does the file I/O).

use std::collections::BTreeSet;
use std::fmt::Write as _;

use super::dialect::{MavMessage, MavParamError, MavParamType, PARAM_ERROR_DATA, PARAM_VALUE_DATA};
use super::{decode_char_array, encode_char_array, Dest, MavId, Outgoing};

/// Longest parameter name on the wire (16 bytes, no NUL when exactly 16).
pub const MAX_NAME_LEN: usize = 16;

/// One parameter: its name, default, accepted range and meaning.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    /// Name, 1..=16 ASCII characters (PX4 name where PX4 has one).
    pub name: String,
    /// Value at boot when no state file overrides it.
    pub default: f32,
    /// Smallest accepted value.
    pub min: f32,
    /// Largest accepted value.
    pub max: f32,
    /// Only whole numbers are accepted (enumerations, modes).
    pub integer: bool,
    /// What it means, with its unit.
    pub description: String,
}

impl ParamSpec {
    /// Build a spec from static strings.
    pub fn new(
        name: &str,
        default: f32,
        min: f32,
        max: f32,
        integer: bool,
        description: &str,
    ) -> Self {
        ParamSpec {
            name: name.to_string(),
            default,
            min,
            max,
            integer,
            description: description.to_string(),
        }
    }

    /// Why `v` is not acceptable for this parameter, if it is not.
    pub fn check(&self, v: f32) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("{}: {} is not a finite number", self.name, v));
        }
        if v < self.min || v > self.max {
            return Err(format!(
                "{}: {} is outside [{}, {}]",
                self.name, v, self.min, self.max
            ));
        }
        if self.integer && v.fract() != 0.0 {
            return Err(format!("{}: {} is not a whole number", self.name, v));
        }
        Ok(())
    }
}

/// The vehicle's parameters as PX4 names them where PX4 has the parameter
/// (defaults and ranges from PX4's parameter reference unless noted), and
/// the project's `CPS_*` co-regulation parameters (DESIGN.md section 4).
///
/// PX4 declares `NAV_DLL_ACT`, `GF_ACTION` and `COM_DL_LOSS_T` as INT32;
/// here every parameter is REAL32 (bit-exact echo, one type for pymavlink
/// scripts), with `integer: true` to refuse fractions.
pub fn default_specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::new("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, false,
            "Take-off altitude above home, m (NAV_TAKEOFF with NaN altitude, MAVSDK takeoff())"),
        ParamSpec::new("RTL_RETURN_ALT", 60.0, 0.0, 150.0, false,
            "Return-to-launch altitude above home, m"),
        // PX4's default is 10 m (a fixed-wing-sized radius); the thesis'
        // waypoints are 1-2 m apart, so items without their own radius
        // (QGC writes param2 = 0) would be "reached" at once with 10 m.
        ParamSpec::new("NAV_ACC_RAD", 1.0, 0.05, 200.0, false,
            "Default waypoint acceptance radius, m (used when an item's param2 is 0 or NaN; PX4 default 10 m)"),
        ParamSpec::new("MPC_XY_CRUISE", 5.0, 0.5, 20.0, false,
            "Horizontal cruise speed in missions, m/s"),
        ParamSpec::new("MPC_LAND_SPEED", 0.7, 0.2, 3.0, false,
            "Landing descent speed, m/s"),
        ParamSpec::new("COM_DL_LOSS_T", 10.0, 5.0, 300.0, true,
            "Data-link loss timeout, s (armed only after the link has sent heartbeats)"),
        ParamSpec::new("NAV_DLL_ACT", 0.0, 0.0, 6.0, true,
            "Data-link loss action: 0 disabled, 1 hold, 2 RTL, 3 land, 5 terminate, 6 lockdown"),
        ParamSpec::new("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, false,
            "Geofence: maximum horizontal distance from home, m (0 disables)"),
        ParamSpec::new("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, false,
            "Geofence: maximum height above home, m (0 disables)"),
        ParamSpec::new("GF_ACTION", 2.0, 0.0, 5.0, true,
            "Geofence breach action: 0 none, 1 warning, 2 hold, 3 RTL, 4 terminate, 5 land"),
        ParamSpec::new("COM_DISARM_LAND", 2.0, -1.0, 20.0, false,
            "Disarm this long after touchdown, s (negative or 0 disables)"),
        ParamSpec::new("CPS_RATE_REF", 30.0, 1.0, 1000.0, false,
            "Control-rate reference x_c,ref, Hz (thesis 4.1.1); MAV_CMD_USER_1 param1 sets it too"),
        ParamSpec::new("CPS_RATE_MIN", 1.0, 1.0, 1000.0, false,
            "Lowest control rate x_c,min, Hz (thesis 4.1.1)"),
        ParamSpec::new("CPS_RATE_MAX", 1000.0, 1.0, 1000.0, false,
            "Highest control rate x_c,max, Hz (thesis 4.1.1; also the CR normaliser)"),
        ParamSpec::new("CPS_MODE", 0.0, 0.0, 1.0, true,
            "Control-rate mode: 0 co-regulated (thesis 4.1.1), 1 fixed-rate DLQR at CPS_RATE_REF"),
        // Defaults replaced by the tuned gains of params/ (DESIGN.md
        // section 3: the thesis does not print k_c, k_cp); bound to the live
        // co-regulated controller.
        ParamSpec::new("CPS_K_C", 1.0, 0.0, 1.0e6, false,
            "Co-regulation gain k_c pulling x_c to x_c,ref, 1/s (thesis 4.1.1); applies to the running controller"),
        ParamSpec::new("CPS_K_CP_POS", 1.0, 0.0, 1.0e6, false,
            "Co-regulation gain k_cp on each position-error component |x - x_ref|, |y - y_ref|, |z - z_ref|, Hz/(m s) (thesis 4.1.1); applies to the running controller"),
        ParamSpec::new("CPS_MIS_MODE", 0.0, 0.0, 2.0, true,
            "Mission waypoints: 0 reach (PX4: acceptance radius), 1 timed (thesis 3.6.2: fixed leg times), 2 trajectory (thesis Ch. 5 LSPB); latched at mission start"),
    ]
}

/// A parameter table that cannot be built, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamTableError {
    /// A name is empty, longer than 16 bytes, or not printable ASCII.
    #[error("parameter name {0:?} must be 1..=16 printable ASCII characters")]
    BadName(String),
    /// Two entries share a name.
    #[error("parameter {0} is defined twice")]
    Duplicate(String),
    /// min/max/default are not finite or not ordered.
    #[error("parameter {name}: {reason}")]
    BadRange {
        /// The parameter.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// More than 65535 parameters (param_count is a u16).
    #[error("{0} parameters do not fit the protocol's u16 count")]
    TooMany(usize),
}

/// A parameter state file that cannot be read at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamStateError {
    /// Not TOML.
    #[error("parameter state file is not valid TOML: {0}")]
    Toml(String),
    /// TOML, but not `[params]` with numbers.
    #[error("parameter state file: {0}")]
    Shape(String),
}

/// A parameter value that changed (for the autopilot).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamChange {
    /// Stable index.
    pub index: u16,
    /// Name.
    pub name: String,
    /// Value before.
    pub old: f32,
    /// Value now.
    pub new: f32,
}

/// The answer to one received message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamOutput {
    /// Messages to send now (PARAM_VALUE broadcasts, PARAM_ERROR replies).
    pub send: Vec<Outgoing>,
    /// PARAM_REQUEST_LIST: send [`ParamTable::param_value`] for every index
    /// 0..len in order, paced by the caller, to the requesting link.
    pub send_all: bool,
    /// A value that changed.
    pub changed: Option<ParamChange>,
    /// A reason for the ground (STATUSTEXT): refused or unknown parameter.
    pub notice: Option<String>,
}

/// The parameter table: specs with stable indices and their current values.
#[derive(Clone, Debug)]
pub struct ParamTable {
    vehicle: MavId,
    specs: Vec<ParamSpec>,
    values: Vec<f32>,
}

impl ParamTable {
    /// Build a table for the vehicle `vehicle`, every value at its default.
    pub fn new(vehicle: MavId, specs: Vec<ParamSpec>) -> Result<Self, ParamTableError> {
        if specs.len() > u16::MAX as usize {
            return Err(ParamTableError::TooMany(specs.len()));
        }
        let mut seen = BTreeSet::new();
        for s in &specs {
            let ok_name = !s.name.is_empty()
                && s.name.len() <= MAX_NAME_LEN
                && s.name.bytes().all(|b| b.is_ascii_graphic());
            if !ok_name {
                return Err(ParamTableError::BadName(s.name.clone()));
            }
            if !seen.insert(s.name.clone()) {
                return Err(ParamTableError::Duplicate(s.name.clone()));
            }
            let bad = |reason: &str| ParamTableError::BadRange {
                name: s.name.clone(),
                reason: reason.to_string(),
            };
            if !(s.min.is_finite() && s.max.is_finite() && s.min <= s.max) {
                return Err(bad("min and max must be finite with min <= max"));
            }
            if let Err(e) = s.check(s.default) {
                return Err(bad(&format!("default refused: {e}")));
            }
        }
        let values = specs.iter().map(|s| s.default).collect();
        let t = ParamTable {
            vehicle,
            specs,
            values,
        };
        if let Err(e) = t.cross_check(&t.values) {
            return Err(ParamTableError::BadRange {
                name: "CPS_RATE_*".to_string(),
                reason: e,
            });
        }
        Ok(t)
    }

    /// The project's table ([`default_specs`]) for `vehicle`.
    pub fn with_defaults(vehicle: MavId) -> Self {
        // The built-in specs are valid (tested), so this cannot fail.
        Self::new(vehicle, default_specs()).unwrap_or_else(|_| ParamTable {
            vehicle,
            specs: Vec::new(),
            values: Vec::new(),
        })
    }

    /// Number of parameters (PARAM_VALUE `param_count`).
    pub fn len(&self) -> usize {
        self.specs.len()
    }

    /// True for an empty table.
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The spec at `index`.
    pub fn spec(&self, index: usize) -> Option<&ParamSpec> {
        self.specs.get(index)
    }

    /// The stable index of `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.specs.iter().position(|s| s.name == name)
    }

    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<f32> {
        self.index_of(name).map(|i| self.values[i])
    }

    /// The current value at `index`.
    pub fn get_index(&self, index: usize) -> Option<f32> {
        self.values.get(index).copied()
    }

    /// Constraints between parameters: CPS_RATE_MIN <= CPS_RATE_REF <=
    /// CPS_RATE_MAX (thesis 4.1.1 clamps x_c to [x_c,min, x_c,max]).
    fn cross_check(&self, values: &[f32]) -> Result<(), String> {
        let v = |n: &str| self.index_of(n).map(|i| values[i]);
        if let (Some(lo), Some(r), Some(hi)) =
            (v("CPS_RATE_MIN"), v("CPS_RATE_REF"), v("CPS_RATE_MAX"))
        {
            if !(lo <= r && r <= hi) {
                return Err(format!(
                    "need CPS_RATE_MIN <= CPS_RATE_REF <= CPS_RATE_MAX, got {lo} <= {r} <= {hi}"
                ));
            }
        }
        Ok(())
    }

    /// Set `index` to `value` if the spec and the cross-parameter
    /// constraints allow it; the error says why not.
    pub fn set_index(&mut self, index: usize, value: f32) -> Result<ParamChange, String> {
        let spec = self
            .specs
            .get(index)
            .ok_or_else(|| format!("no parameter with index {index}"))?;
        spec.check(value)?;
        let mut candidate = self.values.clone();
        candidate[index] = value;
        self.cross_check(&candidate)
            .map_err(|e| format!("{}: {} refused: {}", spec.name, value, e))?;
        let old = self.values[index];
        self.values[index] = value;
        Ok(ParamChange {
            index: index as u16,
            name: spec.name.clone(),
            old,
            new: value,
        })
    }

    /// Set `name` to `value` (see [`Self::set_index`]).
    pub fn set(&mut self, name: &str, value: f32) -> Result<ParamChange, String> {
        let i = self
            .index_of(name)
            .ok_or_else(|| format!("unknown parameter {name:?}"))?;
        self.set_index(i, value)
    }

    /// PARAM_VALUE for `index` (REAL32, the stored bits).
    pub fn param_value(&self, index: usize) -> Option<MavMessage> {
        let spec = self.specs.get(index)?;
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.values[index],
            param_count: self.specs.len() as u16,
            param_index: index as u16,
            param_id: encode_char_array(&spec.name),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }))
    }

    fn broadcast_value(&self, index: usize, out: &mut ParamOutput) {
        if let Some(msg) = self.param_value(index) {
            out.send.push(Outgoing {
                dest: Dest::Broadcast,
                msg,
            });
        }
    }

    fn param_error(
        out: &mut ParamOutput,
        to: MavId,
        raw_id: [u8; 16],
        index: i16,
        error: MavParamError,
    ) {
        out.send.push(Outgoing {
            dest: Dest::Peer(to),
            msg: MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
                param_index: index,
                target_system: to.system,
                target_component: to.component,
                param_id: raw_id.into(),
                error,
            }),
        });
    }

    /// Look a wire name up: bytes up to the first NUL (or all 16), compared
    /// byte for byte; non-UTF-8 never matches.
    fn lookup_raw(&self, raw: &[u8; 16]) -> Option<usize> {
        let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
        let name = &raw[..end];
        self.specs.iter().position(|s| s.name.as_bytes() == name)
    }

    fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.vehicle.system || ts == 0) && (tc == self.vehicle.component || tc == 0)
    }

    /// Process one received message from `from`. Non-parameter messages and
    /// messages for other vehicles are ignored. Never panics.
    pub fn handle(&mut self, from: MavId, msg: &MavMessage) -> ParamOutput {
        let mut out = ParamOutput::default();
        match msg {
            MavMessage::PARAM_REQUEST_LIST(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                out.send_all = true;
            }
            MavMessage::PARAM_REQUEST_READ(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                let raw: [u8; 16] = *d.param_id;
                let found = if d.param_index < 0 {
                    self.lookup_raw(&raw)
                } else {
                    Some(d.param_index as usize).filter(|&i| i < self.len())
                };
                match found {
                    Some(i) => self.broadcast_value(i, &mut out),
                    None => {
                        let what = if d.param_index < 0 {
                            format!("unknown parameter {:?}", decode_char_array(&raw))
                        } else {
                            format!("no parameter with index {}", d.param_index)
                        };
                        Self::param_error(
                            &mut out,
                            from,
                            raw,
                            d.param_index,
                            MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                        );
                        out.notice = Some(format!("PARAM_REQUEST_READ: {what}"));
                    }
                }
            }
            MavMessage::PARAM_SET(d) if self.for_us(d.target_system, d.target_component) => {
                let raw: [u8; 16] = *d.param_id;
                let Some(i) = self.lookup_raw(&raw) else {
                    Self::param_error(
                        &mut out,
                        from,
                        raw,
                        -1,
                        MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    );
                    out.notice = Some(format!(
                        "PARAM_SET: unknown parameter {:?}",
                        decode_char_array(&raw)
                    ));
                    return out;
                };
                let result = if d.param_type != MavParamType::MAV_PARAM_TYPE_REAL32 {
                    Err((
                        format!(
                            "{} is REAL32; PARAM_SET with type {:?} refused",
                            self.specs[i].name, d.param_type
                        ),
                        MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH,
                    ))
                } else {
                    self.set_index(i, d.param_value)
                        .map_err(|e| (e, MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE))
                };
                match result {
                    Ok(change) => out.changed = Some(change),
                    Err((reason, code)) => {
                        Self::param_error(&mut out, from, raw, i as i16, code);
                        out.notice = Some(format!("PARAM_SET refused: {reason}"));
                    }
                }
                // Always echo the value now held: the new one, or the old one
                // when refused (devguide "Write Parameters").
                self.broadcast_value(i, &mut out);
            }
            _ => {}
        }
        out
    }

    /// The state file: the values that differ from their defaults (as PX4
    /// saves only changed parameters), as TOML under `[params]`. Values are
    /// written as the f64 equal to the f32, so reading them back is
    /// bit-exact.
    pub fn to_state_string(&self) -> String {
        let mut s = String::from(
            "# coreg parameter state: values set over MAVLink (written by `coreg serve`).\n[params]\n",
        );
        for (spec, v) in self.specs.iter().zip(&self.values) {
            if v.to_bits() != spec.default.to_bits() {
                // f64 Debug prints the shortest round-tripping form with a
                // '.' or an exponent, both valid TOML floats.
                let _ = writeln!(s, "{} = {:?}", spec.name, *v as f64);
            }
        }
        s
    }

    /// Apply a state file: every known parameter whose value passes its
    /// checks is set; unknown names and refused values are skipped with a
    /// warning each (returned). Only a file that is not TOML, or has no
    /// `[params]` table of numbers, is an error (and changes nothing).
    pub fn apply_state_str(&mut self, text: &str) -> Result<Vec<String>, ParamStateError> {
        let doc: toml::Table =
            toml::from_str(text).map_err(|e| ParamStateError::Toml(e.to_string()))?;
        let Some(params) = doc.get("params") else {
            return Ok(vec![
                "parameter state file has no [params] table".to_string()
            ]);
        };
        let params = params
            .as_table()
            .ok_or_else(|| ParamStateError::Shape("`params` must be a table".to_string()))?;
        let mut warnings = Vec::new();
        let mut candidate = self.values.clone();
        for (name, value) in params {
            let v = match value {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    warnings.push(format!("{name}: expected a number, got {other}"));
                    continue;
                }
            };
            let Some(i) = self.index_of(name) else {
                warnings.push(format!("{name}: unknown parameter, ignored"));
                continue;
            };
            let v32 = v as f32;
            if v32 as f64 != v && v.is_finite() && v32.is_finite() {
                // Not an f32 exactly (hand-edited): take the nearest f32.
                warnings.push(format!("{name}: {v} rounded to {v32}"));
            }
            match self.specs[i].check(v32) {
                Ok(()) => candidate[i] = v32,
                Err(e) => warnings.push(format!("{e}; keeping {}", self.values[i])),
            }
        }
        if let Err(e) = self.cross_check(&candidate) {
            // Keep the current CPS rates together rather than a mixed set.
            for n in ["CPS_RATE_MIN", "CPS_RATE_REF", "CPS_RATE_MAX"] {
                if let Some(i) = self.index_of(n) {
                    candidate[i] = self.values[i];
                }
            }
            warnings.push(format!("{e}; keeping the current CPS_RATE_* values"));
        }
        self.values = candidate;
        Ok(warnings)
    }
}

#[cfg(test)]
mod tests {
    use super::super::dialect::{PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA};
    use super::*;

    const GCS: MavId = MavId::new(245, 190);

    fn table() -> ParamTable {
        ParamTable::with_defaults(MavId::VEHICLE)
    }

    fn set_msg(name: &str, v: f32) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: encode_char_array(name),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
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
        let t = ParamTable::new(MavId::VEHICLE, default_specs()).expect("valid");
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
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), Some(2.5));
        assert_eq!(t.get("CPS_RATE_REF"), Some(30.0));
        assert_eq!(t.get("CPS_RATE_MIN"), Some(1.0));
        assert_eq!(t.get("CPS_RATE_MAX"), Some(1000.0));
        assert_eq!(t.get("CPS_MODE"), Some(0.0));
    }

    #[test]
    fn bad_tables_are_refused_with_reasons() {
        let ok = |n: &str| ParamSpec::new(n, 1.0, 0.0, 2.0, false, "");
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
        let bad_default = ParamSpec::new("A", 3.0, 0.0, 2.0, false, "");
        assert!(matches!(
            ParamTable::new(v, vec![bad_default]),
            Err(ParamTableError::BadRange { .. })
        ));
        let nan = ParamSpec::new("A", 1.0, f32::NAN, 2.0, false, "");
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
            assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_REAL32);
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
            assert_eq!(out.changed.as_ref().unwrap().new.to_bits(), v.to_bits());
            assert_eq!(t.get("MIS_TAKEOFF_ALT").unwrap().to_bits(), v.to_bits());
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
            (
                "CPS_MODE",
                0.5,
                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
            ),
            (
                "CPS_MODE",
                2.0,
                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
            ),
            // Cross constraint: the reference must stay within [min, max].
            (
                "CPS_RATE_MIN",
                50.0,
                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
            ),
        ];
        for &(name, v, code) in cases {
            let old = t.get(name).unwrap();
            let out = t.handle(GCS, &set_msg(name, v));
            let pv = values(&out);
            assert_eq!(pv.len(), 1, "{name} {v}");
            assert_eq!(
                pv[0].param_value.to_bits(),
                old.to_bits(),
                "old value echoed"
            );
            assert_eq!(errors(&out)[0].error, code);
            assert!(
                out.notice.as_ref().unwrap().contains(name),
                "{:?}",
                out.notice
            );
            assert!(out.changed.is_none());
            assert_eq!(t.get(name).unwrap().to_bits(), old.to_bits());
        }
        // Wrong type: refused, old value echoed.
        let mut m = set_msg("CPS_MODE", 1.0);
        if let MavMessage::PARAM_SET(d) = &mut m {
            d.param_type = MavParamType::MAV_PARAM_TYPE_INT32;
        }
        let out = t.handle(GCS, &m);
        assert_eq!(values(&out)[0].param_value, 0.0);
        assert_eq!(
            errors(&out)[0].error,
            MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH
        );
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
            vec![ParamSpec::new("ABCDEFGHIJKLMNOP", 1.0, 0.0, 2.0, false, "")],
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
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), Some(2.5));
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
            assert_eq!(
                t.get_index(i).unwrap().to_bits(),
                u.get_index(i).unwrap().to_bits(),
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
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), Some(5.0));
        assert_eq!(t.get("GF_ACTION"), Some(3.0));
        assert_eq!(t.get("CPS_MODE"), Some(0.0));
        // An inconsistent rate triple keeps the current rates.
        let w = t
            .apply_state_str("[params]\nCPS_RATE_MIN = 100.0\nCPS_RATE_REF = 50.0\n")
            .unwrap();
        assert_eq!(w.len(), 1);
        assert_eq!(
            (t.get("CPS_RATE_MIN"), t.get("CPS_RATE_REF")),
            (Some(1.0), Some(30.0))
        );
        // The order inside a file does not matter for a consistent triple.
        t.set("CPS_RATE_MAX", 40.0).unwrap();
        let w = t
            .apply_state_str("[params]\nCPS_RATE_REF = 900.0\nCPS_RATE_MAX = 1000.0\n")
            .unwrap();
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(t.get("CPS_RATE_REF"), Some(900.0));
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
        assert_eq!(t.get("CPS_RATE_REF"), Some(900.0));
    }
}
