//! The parameter table: one row per parameter the vehicle serves, from which
//! the parameter protocol (names, types, ranges, indices), the autopilot's
//! defaults ([`AutopilotParams::default`]) and the binding of a value to the
//! field it drives are all derived.
//!
//! A row is a plain struct in a static slice rather than the output of a
//! macro that also declares the fields: the slice keeps every value
//! greppable and documented in one place, the rows stay ordinary data the
//! protocol iterates, and the field binding is a pair of non-capturing
//! `fn` pointers (written with the `ap!` macro), so a misspelt field does not
//! compile. That each [`AutopilotParams`] field has exactly one row, and each
//! row's `set` changes its field only, is tested through the struct's serde
//! field list. Adding a parameter is one row (plus the field, if the vehicle
//! acts on it).
//!
//! Names, types, defaults and ranges are PX4's (its `module.yaml` /
//! `*_params.c` definitions) where PX4 has the parameter; a row says so when
//! the default differs and why. PX4 parameters the vehicle does not act on are
//! stored and served (so that ground software that reads or writes them
//! works) and say "Not simulated".

use super::{AutopilotParams, FenceAction, LinkLossAction, MissionExecution};
use crate::model::CyberParams;

/// PX4's two parameter types: the value is a 32-bit integer or a 32-bit float.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    /// `INT32`: enumerations, bitmasks, whole seconds, ids.
    Int32,
    /// `REAL32` (PX4's `FLOAT`).
    Real32,
}

/// What a parameter's value drives.
#[derive(Clone, Copy, Debug)]
pub enum Binding {
    /// One field of [`AutopilotParams`]. `field` is the field's name (as
    /// serde spells it); `get` reads it and `set` writes it in the
    /// parameter's unit (conversions such as degrees to radians live here).
    Autopilot {
        /// The field name.
        field: &'static str,
        /// Read the field, in the parameter's unit.
        get: fn(&AutopilotParams) -> f64,
        /// Write the field from a value in the parameter's unit (already
        /// checked against the row).
        set: fn(&mut AutopilotParams, f64),
    },
    /// A co-regulation gain of the `[cyber]` section (thesis 4.1.1), applied
    /// to the running controller; the default comes from the parameter file.
    Cyber {
        /// Read the gain.
        get: fn(&CyberParams) -> f64,
        /// Write the gain.
        set: fn(&mut CyberParams, f64),
    },
    /// The plant's wind (`CPS_WIND_*`, `CPS_GUST_*`): stored in the table
    /// and applied live to the simulated air by the flight thread, which
    /// reads these rows by name ([`WIND_PARAMS`]).
    Wind,
    /// Stored and served only: the simulation does not act on it.
    Stored,
}

/// One parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// Name, 1..=16 ASCII characters (PX4's name where PX4 has one).
    pub name: &'static str,
    /// INT32 or REAL32, as PX4 declares it.
    pub ty: ParamType,
    /// Value at boot, in `unit` (an INT32 default is a whole number).
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit ("" for enumerations and ids).
    pub unit: &'static str,
    /// For enumerations: the accepted values and their meaning (empty: any
    /// value in `[min, max]`).
    pub values: &'static [(i32, &'static str)],
    /// What it means.
    pub description: &'static str,
    /// What it drives.
    pub bind: Binding,
}

impl ParamDef {
    /// Why `v` is not acceptable for this parameter, if it is not: not
    /// finite, outside `[min, max]`, a fraction for an INT32, or not one of
    /// the enumerated values.
    pub fn check(&self, v: f64) -> Result<(), ParamValueError> {
        let name = self.name;
        if !v.is_finite() {
            return Err(ParamValueError::NotFinite { name, value: v });
        }
        if v < self.min || v > self.max {
            return Err(ParamValueError::OutOfRange {
                name,
                value: v,
                min: self.min,
                max: self.max,
            });
        }
        if self.ty == ParamType::Int32 && v.fract() != 0.0 {
            return Err(ParamValueError::NotWhole { name, value: v });
        }
        if !self.values.is_empty() && !self.values.iter().any(|&(n, _)| f64::from(n) == v) {
            return Err(ParamValueError::NotEnumerated {
                name,
                value: v,
                values: self.values,
            });
        }
        Ok(())
    }
}

/// A value one parameter's row refuses ([`ParamDef::check`]); the message
/// names the parameter, the value and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamValueError {
    /// NaN or infinite.
    #[error("{name}: {value} is not a finite number")]
    NotFinite {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// Outside the row's `[min, max]`.
    #[error("{name}: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The row's minimum.
        min: f64,
        /// The row's maximum.
        max: f64,
    },
    /// A fraction for an INT32 row.
    #[error("{name}: {value} is not a whole number")]
    NotWhole {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// Not one of an enumeration's values.
    #[error("{name}: {value} is not one of {}", enumeration(values))]
    NotEnumerated {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted values and their meaning.
        values: &'static [(i32, &'static str)],
    },
}

/// "0 Hold, 1 Land, ..." for an error message.
fn enumeration(values: &[(i32, &str)]) -> String {
    let known: Vec<String> = values
        .iter()
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
    known.join(", ")
}

/// `name` in the table, with its index.
pub fn find(name: &str) -> Option<(usize, &'static ParamDef)> {
    PARAMS.iter().enumerate().find(|(_, d)| d.name == name)
}

/// The rows of the plant's wind ([`Binding::Wind`]), in the order
/// north, east, down steady wind, turbulence level, gust north, east, down,
/// gust duration, seed.
pub const WIND_PARAMS: [&str; 9] = [
    "CPS_WIND_N",
    "CPS_WIND_E",
    "CPS_WIND_D",
    "CPS_WIND_TURB",
    "CPS_GUST_N",
    "CPS_GUST_E",
    "CPS_GUST_D",
    "CPS_GUST_DUR",
    "CPS_WIND_SEED",
];

/// `MAV_SYS_ID`: the daemon serves its own system id as the default.
pub const MAV_SYS_ID: &str = "MAV_SYS_ID";

/// A binding to the [`AutopilotParams`] field `$f`, either an `f64` field read
/// and written as is, or with explicit `get` / `set` conversions.
macro_rules! ap {
    ($f:ident) => {
        Binding::Autopilot {
            field: stringify!($f),
            get: |p| p.$f,
            set: |p, v| p.$f = v,
        }
    };
    ($f:ident, $get:expr, $set:expr) => {
        Binding::Autopilot {
            field: stringify!($f),
            get: $get,
            set: $set,
        }
    };
}
pub(super) use ap;

pub use super::rows::PARAMS;

impl AutopilotParams {
    /// Every field at a placeholder, for [`Default`] to overwrite from the
    /// table. The struct literal is exhaustive, so a new field does not
    /// compile until it is listed here, and the table test then asks for its
    /// row.
    fn unset() -> Self {
        AutopilotParams {
            mis_takeoff_alt: 0.0,
            nav_acc_rad: 0.0,
            nav_mc_alt_rad: 0.0,
            mpc_xy_cruise: 0.0,
            mpc_xy_vel_max: 0.0,
            mpc_z_vel_max_up: 0.0,
            mpc_z_vel_max_dn: 0.0,
            mpc_land_speed: 0.0,
            carrot_accel: 0.0,
            carrot_lead: 0.0,
            rtl_return_alt: 0.0,
            com_disarm_land: 0.0,
            com_disarm_prflt: 0.0,
            com_dl_loss_t: 0.0,
            nav_dll_act: LinkLossAction::Disabled,
            com_of_loss_t: 0.0,
            com_obl_rc_act: 0,
            com_rc_loss_t: 0.0,
            nav_rcl_act: LinkLossAction::Disabled,
            mpc_vel_manual: 0.0,
            mpc_man_y_max: 0.0,
            mpc_hold_dz: 0.0,
            mpc_xy_man_expo: 0.0,
            mpc_z_man_expo: 0.0,
            mpc_yaw_expo: 0.0,
            mpc_acc_hor: 0.0,
            mpc_acc_up_max: 0.0,
            mpc_acc_down_max: 0.0,
            mpc_jerk_max: 0.0,
            mpc_thr_hover: 0.0,
            mpc_yawrauto_max: 0.0,
            mc_yawrate_max: 0.0,
            mc_orbit_rad_max: 0.0,
            mc_orbit_yaw_mod: 0,
            gf_max_hor_dist: 0.0,
            gf_max_ver_dist: 0.0,
            gf_action: FenceAction::None,
            fd_fail_tilt: 0.0,
            fd_impact_decel: 0.0,
            cps_rate_ref: 0.0,
            cps_fixed_rate: false,
            cps_rate_min: 0.0,
            cps_rate_max: 0.0,
            cps_mis_mode: MissionExecution::Reach,
        }
    }
}

impl Default for AutopilotParams {
    /// Every field at its row's default.
    fn default() -> Self {
        let mut p = Self::unset();
        for d in PARAMS.iter() {
            if let Binding::Autopilot { set, .. } = d.bind {
                set(&mut p, d.default);
            }
        }
        p
    }
}

#[cfg(test)]
#[path = "table_tests.rs"]
mod tests;
