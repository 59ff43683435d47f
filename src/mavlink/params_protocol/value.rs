//! A parameter value as PX4 stores it (INT32 or REAL32) and as MAVLink
//! carries it: one `float` field, which for an INT32 holds the integer's four
//! bytes (`MAV_PARAM_TYPE_INT32` byte-wise, as PX4, MAVSDK's parameter
//! client and QGC encode it; not the integer converted to a float).

use crate::autopilot::params::ParamType;
use crate::mavlink::dialect::MavParamType;

/// One stored value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    /// An INT32 parameter's value.
    Int(i32),
    /// A REAL32 parameter's value (never NaN or infinite once stored).
    Real(f32),
}

impl ParamValue {
    /// `v` as a value of type `ty`, if it is representable (a whole number
    /// within i32 for INT32; REAL32 takes the nearest f32).
    pub fn from_f64(ty: ParamType, v: f64) -> Option<Self> {
        match ty {
            ParamType::Int32 => {
                (v.fract() == 0.0 && v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX))
                    .then_some(ParamValue::Int(v as i32))
            }
            ParamType::Real32 => Some(ParamValue::Real(v as f32)),
        }
    }

    /// The value as f64 (exact for both types).
    pub fn as_f64(self) -> f64 {
        match self {
            ParamValue::Int(i) => f64::from(i),
            ParamValue::Real(f) => f64::from(f),
        }
    }

    /// The type.
    pub fn ty(self) -> ParamType {
        match self {
            ParamValue::Int(_) => ParamType::Int32,
            ParamValue::Real(_) => ParamType::Real32,
        }
    }

    /// The four bytes of the value, little endian: what travels in
    /// `param_value` and what PX4's parameter hash covers.
    pub fn to_le_bytes(self) -> [u8; 4] {
        match self {
            ParamValue::Int(i) => i.to_le_bytes(),
            ParamValue::Real(f) => f.to_le_bytes(),
        }
    }

    /// The `param_value` float and `param_type` of PARAM_VALUE.
    pub fn to_wire(self) -> (f32, MavParamType) {
        let f = f32::from_le_bytes(self.to_le_bytes());
        (f, wire_type(self.ty()))
    }

    /// Read a PARAM_SET's `param_value` as a value of type `ty` (the bytes
    /// reinterpreted for INT32).
    pub fn from_wire(ty: ParamType, raw: f32) -> Self {
        match ty {
            ParamType::Int32 => ParamValue::Int(i32::from_le_bytes(raw.to_le_bytes())),
            ParamType::Real32 => ParamValue::Real(raw),
        }
    }

    /// Same type and same bits.
    pub fn same_bits(self, other: ParamValue) -> bool {
        self.ty() == other.ty() && self.to_le_bytes() == other.to_le_bytes()
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Int(i) => write!(f, "{i}"),
            ParamValue::Real(x) => write!(f, "{x}"),
        }
    }
}

/// The MAVLink type of a parameter type.
pub fn wire_type(ty: ParamType) -> MavParamType {
    match ty {
        ParamType::Int32 => MavParamType::MAV_PARAM_TYPE_INT32,
        ParamType::Real32 => MavParamType::MAV_PARAM_TYPE_REAL32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int32_travels_bytewise() {
        let (f, t) = ParamValue::Int(2).to_wire();
        assert_eq!(t, MavParamType::MAV_PARAM_TYPE_INT32);
        assert_eq!(f.to_bits(), 2, "the int's bytes, not 2.0");
        assert_eq!(
            ParamValue::from_wire(ParamType::Int32, f),
            ParamValue::Int(2)
        );
        let (f, _) = ParamValue::Int(-1).to_wire();
        assert_eq!(
            ParamValue::from_wire(ParamType::Int32, f),
            ParamValue::Int(-1)
        );
        let (f, t) = ParamValue::Real(2.5).to_wire();
        assert_eq!((f, t), (2.5, MavParamType::MAV_PARAM_TYPE_REAL32));
        assert_eq!(ParamValue::from_f64(ParamType::Int32, 1.5), None);
        assert_eq!(
            ParamValue::from_f64(ParamType::Int32, 3.0),
            Some(ParamValue::Int(3))
        );
        assert!(!ParamValue::Int(0).same_bits(ParamValue::Real(0.0)));
    }
}
