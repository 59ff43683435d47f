//! The MAVLink parameter protocol, vehicle side, as a pure table plus message
//! handler (MAVLink devguide `services/parameter.md`; PX4
//! `mavlink_parameters.cpp` where the two differ). The parameters themselves
//! are the rows of [`crate::autopilot::params::PARAMS`].
//!
//! - Each parameter has PX4's type: INT32 parameters travel as the
//!   integer's bytes in the float field (MAV_PARAM_TYPE_INT32 byte-wise, as
//!   PX4, MAVSDK and QGC do), REAL32 ones as the float, echoed bit for bit
//!   (MAVSDK's `set_param_*` succeeds only when the PARAM_VALUE it gets back
//!   has the same type and bits).
//! - Indices are stable (the order of the table) and `param_count` is the
//!   table size.
//! - PARAM_REQUEST_LIST asks the caller to send [`ParamTable::list`]:
//!   `_HASH_CHECK` first (PX4's hash of the set, for QGC's cache), then every
//!   PARAM_VALUE in index order. PARAM_REQUEST_READ works by name (index -1,
//!   `_HASH_CHECK` included) and by index. PARAM_SET `_HASH_CHECK` is PX4's
//!   "stop the list" and gets no answer.
//! - PARAM_SET stores and broadcasts PARAM_VALUE. A value the vehicle
//!   cannot take (out of range, not finite, a fraction or an unlisted value
//!   for an INT32, breaking CPS_RATE_MIN <= CPS_RATE_REF <= CPS_RATE_MAX)
//!   broadcasts the *old* value, with a reason for a STATUSTEXT and a
//!   PARAM_ERROR VALUE_OUT_OF_RANGE to the sender. (PX4 stores any value;
//!   here the vehicle acts on them, so they are checked.)
//! - A PARAM_SET whose type differs from the parameter's is not applied and
//!   not echoed, as PX4 does; the sender gets PARAM_ERROR TYPE_MISMATCH (the
//!   answer PX4 marks as pending in its source) and a STATUSTEXT reason.
//! - An unknown name gets no PARAM_VALUE, only PARAM_ERROR DOES_NOT_EXIST
//!   and a reason, as PX4 sends.
//! - Values set over MAVLink survive a restart through a small TOML state
//!   file ([`ParamTable::to_state_string`], [`ParamTable::apply_state_str`];
//!   the daemon does the file I/O).

mod hash;
mod state;
mod table;
mod value;

pub use hash::{param_hash, HASH_CHECK};
pub use state::ParamStateError;
pub use table::{
    CrossCheckError, ParamChange, ParamSetError, ParamTable, ParamTableError, MAX_NAME_LEN,
};
pub use value::{wire_type, ParamValue};

use super::dialect::{MavMessage, MavParamError, PARAM_ERROR_DATA};
use super::{decode_char_array, Dest, MavId, Outgoing};

/// The answer to one received message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamOutput {
    /// Messages to send now (PARAM_VALUE broadcasts, PARAM_ERROR replies).
    pub send: Vec<Outgoing>,
    /// PARAM_REQUEST_LIST: send [`ParamTable::list`] in order, paced by the
    /// caller, to the requesting link.
    pub send_all: bool,
    /// A value that changed.
    pub changed: Option<ParamChange>,
    /// A reason for the ground (STATUSTEXT): refused or unknown parameter.
    pub notice: Option<String>,
}

impl ParamTable {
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

    /// The wire name: bytes up to the first NUL (or all 16).
    fn raw_name(raw: &[u8; 16]) -> &[u8] {
        let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
        &raw[..end]
    }

    /// Look a wire name up, compared byte for byte; non-UTF-8 never matches.
    fn lookup_raw(&self, raw: &[u8; 16]) -> Option<usize> {
        let name = Self::raw_name(raw);
        self.defs.iter().position(|d| d.name.as_bytes() == name)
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
                if d.param_index < 0 && Self::raw_name(&raw) == HASH_CHECK.as_bytes() {
                    out.send.push(Outgoing {
                        dest: Dest::Peer(from),
                        msg: self.hash_value(),
                    });
                    return out;
                }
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
                if Self::raw_name(&raw) == HASH_CHECK.as_bytes() {
                    // PX4: "stop sending the list"; the list is sent at once here.
                    return out;
                }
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
                let def = self.defs[i];
                if d.param_type != wire_type(def.ty) {
                    Self::param_error(
                        &mut out,
                        from,
                        raw,
                        i as i16,
                        MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH,
                    );
                    out.notice = Some(format!(
                        "PARAM_SET refused: {} is {:?}, sent as {:?}",
                        def.name,
                        wire_type(def.ty),
                        d.param_type
                    ));
                    return out;
                }
                let value = ParamValue::from_wire(def.ty, d.param_value);
                match self.set_index(i, value) {
                    Ok(change) => out.changed = Some(change),
                    Err(reason) => {
                        Self::param_error(
                            &mut out,
                            from,
                            raw,
                            i as i16,
                            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                        );
                        out.notice = Some(format!("PARAM_SET refused: {reason}"));
                    }
                }
                // Echo the value now held: the new one, or the old one when
                // refused (devguide "Write Parameters").
                self.broadcast_value(i, &mut out);
            }
            _ => {}
        }
        out
    }
}

#[cfg(test)]
mod tests;
