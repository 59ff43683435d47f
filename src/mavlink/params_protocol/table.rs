//! The parameter store: the rows of the table with stable indices and their
//! current values, with the per-row checks and the cross-parameter
//! constraints (the bound [`AutopilotParams`] must validate).

use std::collections::BTreeSet;

use super::hash::{param_hash, HASH_CHECK};
use super::value::{wire_type, ParamValue};
use crate::autopilot::params::{
    AutopilotParams, AutopilotParamsError, Binding, ParamDef, ParamType, ParamValueError, PARAMS,
};
use crate::mavlink::dialect::{MavMessage, MavParamType, PARAM_VALUE_DATA};
use crate::mavlink::{encode_char_array, MavId};

/// Longest parameter name on the wire (16 bytes, no NUL when exactly 16).
pub const MAX_NAME_LEN: usize = 16;

/// Parameters kept together when a state file sets them inconsistently
/// (thesis 4.1.1 clamps x_c to [x_c,min, x_c,max], so the reference must lie
/// between the limits).
pub(super) const RATE_GROUP: [&str; 3] = ["CPS_RATE_MIN", "CPS_RATE_REF", "CPS_RATE_MAX"];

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

/// A value the table refused, and why (the text goes into PARAM_SET's
/// STATUSTEXT and the CLI's error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamSetError {
    /// No row at this index.
    #[error("no parameter with index {0}")]
    NoIndex(usize),
    /// No row of this name.
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    /// The value's type is not the row's.
    #[error("{name} is {row:?}, not {given:?}")]
    WrongType {
        /// The parameter.
        name: &'static str,
        /// The row's type.
        row: ParamType,
        /// The type of the value given.
        given: ParamType,
    },
    /// The row's own check (range, integer, enum value) refused it.
    #[error(transparent)]
    Row(#[from] ParamValueError),
    /// The value cannot be represented in the row's type.
    #[error("{name}: {value} does not fit {ty:?}")]
    DoesNotFit {
        /// The parameter.
        name: &'static str,
        /// The value given, in the row's unit.
        value: f64,
        /// The row's type.
        ty: ParamType,
    },
    /// A cross-parameter constraint refused it.
    #[error("{name}: {value} refused: {reason}")]
    Constraint {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: ParamValue,
        /// The constraint that failed.
        reason: CrossCheckError,
    },
}

/// The bound autopilot parameters do not validate (the autopilot's reason).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(transparent)]
pub struct CrossCheckError(#[from] pub AutopilotParamsError);

/// A parameter value that changed (for the autopilot).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamChange {
    /// Stable index.
    pub index: u16,
    /// Name.
    pub name: String,
    /// Value before.
    pub old: ParamValue,
    /// Value now.
    pub new: ParamValue,
}

/// The parameter table: rows with stable indices and their current values.
#[derive(Clone, Debug)]
pub struct ParamTable {
    pub(super) vehicle: MavId,
    pub(super) defs: Vec<ParamDef>,
    pub(super) values: Vec<ParamValue>,
}

impl ParamTable {
    /// Build a table for the vehicle `vehicle` from `defs`, every value at
    /// its row's default.
    pub fn new(vehicle: MavId, defs: Vec<ParamDef>) -> Result<Self, ParamTableError> {
        if defs.len() > u16::MAX as usize {
            return Err(ParamTableError::TooMany(defs.len()));
        }
        let mut seen = BTreeSet::new();
        let mut values = Vec::with_capacity(defs.len());
        for d in &defs {
            let ok_name = !d.name.is_empty()
                && d.name.len() <= MAX_NAME_LEN
                && d.name.bytes().all(|b| b.is_ascii_graphic())
                && d.name != HASH_CHECK;
            if !ok_name {
                return Err(ParamTableError::BadName(d.name.to_string()));
            }
            if !seen.insert(d.name) {
                return Err(ParamTableError::Duplicate(d.name.to_string()));
            }
            let bad = |reason: String| ParamTableError::BadRange {
                name: d.name.to_string(),
                reason,
            };
            if !(d.min.is_finite() && d.max.is_finite() && d.min <= d.max) {
                return Err(bad("min and max must be finite with min <= max".into()));
            }
            d.check(d.default)
                .map_err(|e| bad(format!("default refused: {e}")))?;
            let v = ParamValue::from_f64(d.ty, d.default)
                .ok_or_else(|| bad("default does not fit its type".into()))?;
            values.push(v);
        }
        let t = ParamTable {
            vehicle,
            defs,
            values,
        };
        t.cross_check(&t.values)
            .map_err(|e| ParamTableError::BadRange {
                name: "defaults".to_string(),
                reason: e.to_string(),
            })?;
        Ok(t)
    }

    /// The project's table ([`PARAMS`]) for `vehicle`.
    pub fn with_defaults(vehicle: MavId) -> Self {
        // The built-in rows are valid (tested), so this cannot fail.
        Self::new(vehicle, PARAMS.to_vec()).unwrap_or_else(|_| ParamTable {
            vehicle,
            defs: Vec::new(),
            values: Vec::new(),
        })
    }

    /// Number of parameters (PARAM_VALUE `param_count`; `_HASH_CHECK` is not counted).
    pub fn len(&self) -> usize {
        self.defs.len()
    }

    /// True for an empty table.
    pub fn is_empty(&self) -> bool {
        self.defs.is_empty()
    }

    /// The row at `index`.
    pub fn spec(&self, index: usize) -> Option<&ParamDef> {
        self.defs.get(index)
    }

    /// The stable index of `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.defs.iter().position(|d| d.name == name)
    }

    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        self.index_of(name).map(|i| self.values[i])
    }

    /// The current value at `index`.
    pub fn get_index(&self, index: usize) -> Option<ParamValue> {
        self.values.get(index).copied()
    }

    /// The row's default value at `index` (as built).
    pub fn default_at(&self, index: usize) -> Option<ParamValue> {
        let d = self.defs.get(index)?;
        ParamValue::from_f64(d.ty, d.default)
    }

    /// Rows and values, in index order.
    pub fn iter(&self) -> impl Iterator<Item = (&ParamDef, ParamValue)> {
        self.defs.iter().zip(self.values.iter().copied())
    }

    /// The cross-parameter constraints: the autopilot parameters bound to
    /// `values` must validate (e.g. CPS_RATE_MIN <= CPS_RATE_REF <= CPS_RATE_MAX).
    pub(super) fn cross_check(&self, values: &[ParamValue]) -> Result<(), CrossCheckError> {
        let mut p = AutopilotParams::default();
        let mut any = false;
        for (d, v) in self.defs.iter().zip(values) {
            if let Binding::Autopilot { set, .. } = d.bind {
                set(&mut p, v.as_f64());
                any = true;
            }
        }
        if any {
            p.validate().map_err(CrossCheckError)
        } else {
            Ok(())
        }
    }

    /// Set `index` to `value` if its row and the cross-parameter constraints
    /// allow it; the error says why not.
    pub fn set_index(
        &mut self,
        index: usize,
        value: ParamValue,
    ) -> Result<ParamChange, ParamSetError> {
        let d = self.defs.get(index).ok_or(ParamSetError::NoIndex(index))?;
        if value.ty() != d.ty {
            return Err(ParamSetError::WrongType {
                name: d.name,
                row: d.ty,
                given: value.ty(),
            });
        }
        d.check(value.as_f64()).map_err(ParamSetError::Row)?;
        let mut candidate = self.values.clone();
        candidate[index] = value;
        self.cross_check(&candidate)
            .map_err(|reason| ParamSetError::Constraint {
                name: d.name,
                value,
                reason,
            })?;
        let old = self.values[index];
        self.values[index] = value;
        Ok(ParamChange {
            index: index as u16,
            name: d.name.to_string(),
            old,
            new: value,
        })
    }

    /// Set `name` to `value`, given in the row's unit and converted to its
    /// type (see [`Self::set_index`]).
    pub fn set(&mut self, name: &str, value: f64) -> Result<ParamChange, ParamSetError> {
        let i = self
            .index_of(name)
            .ok_or_else(|| ParamSetError::Unknown(name.to_string()))?;
        let d = &self.defs[i];
        d.check(value).map_err(ParamSetError::Row)?;
        let v = ParamValue::from_f64(d.ty, value).ok_or(ParamSetError::DoesNotFit {
            name: d.name,
            value,
            ty: d.ty,
        })?;
        self.set_index(i, v)
    }

    /// PX4's parameter hash over every current value ([`super::hash`]).
    pub fn hash(&self) -> u32 {
        param_hash(self.iter().map(|(d, v)| (d.name, v)))
    }

    /// PARAM_VALUE for `index`, with its type and the value's bytes.
    pub fn param_value(&self, index: usize) -> Option<MavMessage> {
        let d = self.defs.get(index)?;
        let (param_value, param_type) = self.values[index].to_wire();
        debug_assert_eq!(param_type, wire_type(d.ty));
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value,
            param_count: self.defs.len() as u16,
            param_index: index as u16,
            param_id: encode_char_array(d.name),
            param_type,
        }))
    }

    /// The `_HASH_CHECK` PARAM_VALUE as PX4 sends it: UINT32 carrying the
    /// hash's bytes, index -1 (65535 on the wire).
    pub fn hash_value(&self) -> MavMessage {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: f32::from_le_bytes(self.hash().to_le_bytes()),
            param_count: self.defs.len() as u16,
            param_index: u16::MAX,
            param_id: encode_char_array(HASH_CHECK),
            param_type: MavParamType::MAV_PARAM_TYPE_UINT32,
        })
    }

    /// The answer to PARAM_REQUEST_LIST, in order: `_HASH_CHECK` first (PX4
    /// sends it first so that QGC can stop the list with a cache hit), then
    /// every parameter by index.
    pub fn list(&self) -> Vec<MavMessage> {
        std::iter::once(self.hash_value())
            .chain((0..self.len()).filter_map(|i| self.param_value(i)))
            .collect()
    }
}
