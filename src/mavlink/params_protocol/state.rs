//! The parameter state file: the values set over MAVLink, as typed TOML
//! (`NAME = 2` for an INT32, `NAME = 2.5` for a REAL32) under `[params]`.
//! Files written before the parameters were typed (every value a float)
//! still load: a whole float is taken for an INT32.

use std::fmt::Write as _;

use super::table::RATE_GROUP;
use super::{ParamTable, ParamValue};
use crate::autopilot::params::ParamType;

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

impl ParamTable {
    /// The state file: the values that differ from their defaults (as PX4
    /// saves only changed parameters). REAL32 values are written as the f64
    /// equal to the f32, so reading them back is bit-exact.
    pub fn to_state_string(&self) -> String {
        let mut s = String::from(
            "# coreg parameter state: values set over MAVLink (written by `coreg serve`).\n[params]\n",
        );
        for (i, (d, v)) in self.iter().enumerate() {
            if self.default_at(i).is_some_and(|dv| dv.same_bits(v)) {
                continue;
            }
            // f64 Debug prints the shortest round-tripping form with a '.'
            // or an exponent, a valid TOML float; an i32 is a TOML integer.
            // Writing to a String cannot fail.
            let _ = match v {
                ParamValue::Int(n) => writeln!(s, "{} = {n}", d.name),
                ParamValue::Real(x) => writeln!(s, "{} = {:?}", d.name, f64::from(x)),
            };
        }
        s
    }

    /// Apply a state file: every known parameter whose value passes its
    /// checks is set; unknown names and refused values are skipped with a
    /// warning each (returned). Only a file that is not TOML, or has no
    /// `[params]` table, is an error (and changes nothing).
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
            let Some(i) = self.index_of(name) else {
                warnings.push(format!("{name}: unknown parameter, ignored"));
                continue;
            };
            let d = &self.defs[i];
            let v = match (d.ty, value) {
                (_, toml::Value::Integer(n)) => *n as f64,
                (ParamType::Real32, toml::Value::Float(f)) => {
                    let v32 = *f as f32;
                    if f64::from(v32) != *f && f.is_finite() && v32.is_finite() {
                        // Not an f32 exactly (hand-edited): take the nearest.
                        warnings.push(format!("{name}: {f} rounded to {v32}"));
                    }
                    f64::from(v32)
                }
                // Files written before INT32 parameters were typed hold
                // them as whole floats; check() refuses a fraction.
                (ParamType::Int32, toml::Value::Float(f)) => *f,
                (_, other) => {
                    warnings.push(format!("{name}: expected a number, got {other}"));
                    continue;
                }
            };
            match d.check(v).map(|()| ParamValue::from_f64(d.ty, v)) {
                Ok(Some(pv)) => candidate[i] = pv,
                Ok(None) => warnings.push(format!("{name}: {v} does not fit {:?}", d.ty)),
                Err(e) => warnings.push(format!("{e}; keeping {}", self.values[i])),
            }
        }
        if let Err(e) = self.cross_check(&candidate) {
            // Keep the current CPS rates together rather than a mixed set.
            for n in RATE_GROUP {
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
