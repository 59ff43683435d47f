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
    pub fn check(&self, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("{}: {v} is not a finite number", self.name));
        }
        if v < self.min || v > self.max {
            return Err(format!(
                "{}: {v} is outside [{}, {}]",
                self.name, self.min, self.max
            ));
        }
        if self.ty == ParamType::Int32 && v.fract() != 0.0 {
            return Err(format!("{}: {v} is not a whole number", self.name));
        }
        if !self.values.is_empty() && !self.values.iter().any(|&(n, _)| f64::from(n) == v) {
            let known: Vec<String> = self
                .values
                .iter()
                .map(|(n, what)| format!("{n} {what}"))
                .collect();
            return Err(format!(
                "{}: {v} is not one of {}",
                self.name,
                known.join(", ")
            ));
        }
        Ok(())
    }
}

/// `name` in the table, with its index.
pub fn find(name: &str) -> Option<(usize, &'static ParamDef)> {
    PARAMS.iter().enumerate().find(|(_, d)| d.name == name)
}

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

const REAL: ParamType = ParamType::Real32;
const INT: ParamType = ParamType::Int32;
const NO_VALUES: &[(i32, &str)] = &[];

/// PX4's `NAV_DLL_ACT` / `NAV_RCL_ACT` values.
const LOSS_ACTIONS: &[(i32, &str)] = &[
    (0, "disabled"),
    (1, "hold"),
    (2, "return"),
    (3, "land"),
    (5, "terminate"),
    (6, "disarm"),
];

/// Every parameter, in index order (the order is the protocol's stable
/// `param_index`; append new rows at the end).
pub static PARAMS: &[ParamDef] = &[
    ParamDef {
        name: "MIS_TAKEOFF_ALT",
        ty: REAL,
        default: 2.5,
        min: 0.0,
        max: 80.0,
        unit: "m",
        values: NO_VALUES,
        description: "Take-off altitude above home when none is given (NAV_TAKEOFF with NaN altitude, MAVSDK takeoff()). PX4: 2.5.",
        bind: ap!(mis_takeoff_alt),
    },
    ParamDef {
        name: "RTL_RETURN_ALT",
        ty: REAL,
        default: 60.0,
        min: 0.0,
        max: 150.0,
        unit: "m",
        values: NO_VALUES,
        description: "Return-to-launch altitude above home: RTL climbs to it first (or stays higher). PX4: 60.",
        bind: ap!(rtl_return_alt),
    },
    ParamDef {
        name: "NAV_ACC_RAD",
        ty: REAL,
        default: 1.0,
        min: 0.05,
        max: 200.0,
        unit: "m",
        values: NO_VALUES,
        description: "Horizontal acceptance radius of a waypoint that sets none (param2 0 or NaN). PX4: 10, sized for larger vehicles; 1 here, since this vehicle's missions have 1-10 m legs and QGC writes param2 = 0, so 10 m would reach every waypoint at once.",
        bind: ap!(nav_acc_rad),
    },
    ParamDef {
        name: "MPC_XY_CRUISE",
        ty: REAL,
        default: 5.0,
        min: 0.5,
        max: 20.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Horizontal cruise speed in missions, RTL and repositioning. PX4: 5 (PX4's minimum is 3; 0.5 here, for slow thesis flights).",
        bind: ap!(mpc_xy_cruise),
    },
    ParamDef {
        name: "MPC_LAND_SPEED",
        ty: REAL,
        default: 0.7,
        min: 0.2,
        max: 3.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Descent speed when landing. PX4: 0.7 (PX4's minimum is 0.6).",
        bind: ap!(mpc_land_speed),
    },
    ParamDef {
        name: "COM_DL_LOSS_T",
        ty: INT,
        default: 10.0,
        min: 5.0,
        max: 300.0,
        unit: "s",
        values: NO_VALUES,
        description: "Data-link loss timeout: the link counts as lost after this long without a ground-station heartbeat (armed, and only after the link has sent one). PX4: 10.",
        bind: ap!(com_dl_loss_t),
    },
    ParamDef {
        name: "NAV_DLL_ACT",
        ty: INT,
        default: 0.0,
        min: 0.0,
        max: 6.0,
        unit: "",
        values: LOSS_ACTIONS,
        description: "Data-link loss action (5 terminate acts as 6 disarm: motors off). PX4: 0.",
        bind: ap!(
            nav_dll_act,
            |p| f64::from(p.nav_dll_act.px4()),
            |p, v| {
                if let Some(a) = LinkLossAction::from_px4(v as i32) {
                    p.nav_dll_act = a;
                }
            }
        ),
    },
    ParamDef {
        name: "GF_MAX_HOR_DIST",
        ty: REAL,
        default: 0.0,
        min: 0.0,
        max: 10000.0,
        unit: "m",
        values: NO_VALUES,
        description: "Geofence: largest horizontal distance from home (0 disables). PX4: 0.",
        bind: ap!(gf_max_hor_dist),
    },
    ParamDef {
        name: "GF_MAX_VER_DIST",
        ty: REAL,
        default: 0.0,
        min: 0.0,
        max: 10000.0,
        unit: "m",
        values: NO_VALUES,
        description: "Geofence: largest height above home (0 disables). PX4: 0.",
        bind: ap!(gf_max_ver_dist),
    },
    ParamDef {
        name: "GF_ACTION",
        ty: INT,
        default: 2.0,
        min: 0.0,
        max: 5.0,
        unit: "",
        values: &[
            (0, "none"),
            (1, "warning"),
            (2, "hold"),
            (3, "return"),
            (4, "terminate"),
            (5, "land"),
        ],
        description: "Geofence breach action. PX4: 2.",
        bind: ap!(
            gf_action,
            |p| f64::from(p.gf_action.px4()),
            |p, v| {
                if let Some(a) = FenceAction::from_px4(v as i32) {
                    p.gf_action = a;
                }
            }
        ),
    },
    ParamDef {
        name: "COM_DISARM_LAND",
        ty: REAL,
        default: 2.0,
        min: -1.0,
        max: 20.0,
        unit: "s",
        values: NO_VALUES,
        description: "Disarm this long after touchdown (0 or negative: never). PX4: 2.",
        bind: ap!(com_disarm_land),
    },
    ParamDef {
        name: "CPS_RATE_REF",
        ty: REAL,
        default: 30.0,
        min: 1.0,
        max: 1000.0,
        unit: "Hz",
        values: NO_VALUES,
        description: "Control-rate reference x_c,ref (thesis 4.1.1; 30 Hz in 4.3.2; the daemon boots with the [cyber] value); MAV_CMD_USER_1 param1 sets it too. Within [CPS_RATE_MIN, CPS_RATE_MAX].",
        bind: ap!(cps_rate_ref),
    },
    ParamDef {
        name: "CPS_RATE_MIN",
        ty: REAL,
        default: 1.0,
        min: 1.0,
        max: 1000.0,
        unit: "Hz",
        values: NO_VALUES,
        description: "Lowest control rate x_c,min (thesis 4.1.1).",
        bind: ap!(cps_rate_min),
    },
    ParamDef {
        name: "CPS_RATE_MAX",
        ty: REAL,
        default: 1000.0,
        min: 1.0,
        max: 1000.0,
        unit: "Hz",
        values: NO_VALUES,
        description: "Highest control rate x_c,max (thesis 4.1.1; also the CR normaliser).",
        bind: ap!(cps_rate_max),
    },
    ParamDef {
        name: "CPS_MODE",
        ty: INT,
        default: 0.0,
        min: 0.0,
        max: 1.0,
        unit: "",
        values: &[(0, "co-regulated"), (1, "fixed-rate DLQR")],
        description: "Control-rate mode: 0 co-regulated (thesis 4.1.1), 1 fixed-rate DLQR at CPS_RATE_REF.",
        bind: ap!(
            cps_fixed_rate,
            |p| if p.cps_fixed_rate { 1.0 } else { 0.0 },
            |p, v| p.cps_fixed_rate = v == 1.0
        ),
    },
    ParamDef {
        name: "CPS_K_C",
        ty: REAL,
        default: 1.0,
        min: 0.0,
        max: 1.0e6,
        unit: "1/s",
        values: NO_VALUES,
        description: "Co-regulation gain k_c pulling x_c to x_c,ref (thesis 4.1.1); default from the [cyber] section of the parameter file; applies to the running controller.",
        bind: Binding::Cyber {
            get: |c| c.k_c,
            set: |c, v| c.k_c = v,
        },
    },
    ParamDef {
        name: "CPS_K_CP_POS",
        ty: REAL,
        default: 1.0,
        min: 0.0,
        max: 1.0e6,
        unit: "Hz/(m s)",
        values: NO_VALUES,
        description: "Co-regulation gain k_cp on each position-error component |x - x_ref|, |y - y_ref|, |z - z_ref| (thesis 4.1.1); default from the [cyber] section (its x component); applies to the running controller.",
        bind: Binding::Cyber {
            get: |c| c.k_cp[0],
            set: |c, v| c.k_cp[..3].fill(v),
        },
    },
    ParamDef {
        name: "CPS_MIS_MODE",
        ty: INT,
        default: 0.0,
        min: 0.0,
        max: 2.0,
        unit: "",
        values: &[(0, "reach"), (1, "timed"), (2, "trajectory")],
        description: "Mission waypoints: 0 reach (PX4: acceptance radius), 1 timed (thesis 3.6.2: fixed leg times), 2 trajectory (thesis Ch. 5 LSPB); latched at mission start.",
        bind: ap!(
            cps_mis_mode,
            |p| f64::from(p.cps_mis_mode.param()),
            |p, v| {
                if let Some(m) = MissionExecution::from_param(v as i32) {
                    p.cps_mis_mode = m;
                }
            }
        ),
    },
    ParamDef {
        name: "NAV_MC_ALT_RAD",
        ty: REAL,
        default: 0.8,
        min: 0.05,
        max: 5.0,
        unit: "m",
        values: NO_VALUES,
        description: "Vertical acceptance radius of waypoints and take-off. PX4: 0.8.",
        bind: ap!(nav_mc_alt_rad),
    },
    ParamDef {
        name: "MPC_XY_VEL_MAX",
        ty: REAL,
        default: 12.0,
        min: 0.0,
        max: 20.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Largest horizontal speed DO_CHANGE_SPEED accepts. PX4: 12.",
        bind: ap!(mpc_xy_vel_max),
    },
    ParamDef {
        name: "MPC_Z_VEL_MAX_UP",
        ty: REAL,
        default: 3.0,
        min: 0.5,
        max: 8.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Climb speed (take-off, RTL climb). PX4: 3.",
        bind: ap!(mpc_z_vel_max_up),
    },
    ParamDef {
        name: "MPC_Z_VEL_MAX_DN",
        ty: REAL,
        default: 1.5,
        min: 0.5,
        max: 4.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Descent speed outside landing. PX4: 1.5.",
        bind: ap!(mpc_z_vel_max_dn),
    },
    ParamDef {
        name: "CPS_REF_ACC",
        ty: REAL,
        default: 1.0,
        min: 0.1,
        max: 7.0,
        unit: "m/s^2",
        values: NO_VALUES,
        description: "Acceleration of the moving reference point, and the per-axis bound a_max of trajectory mode (thesis eq. 5.2), inside the Hummingbird's thrust-derived 7.85 m/s^2. PX4's MPC_ACC_HOR (3) plays this part; 1 keeps the thesis LQR's tilt moderate.",
        bind: ap!(carrot_accel),
    },
    ParamDef {
        name: "CPS_REF_LEAD",
        ty: REAL,
        default: 1.0,
        min: 0.1,
        max: 2.0,
        unit: "m",
        values: NO_VALUES,
        description: "Largest distance the moving reference may lead the vehicle (no PX4 equivalent): keeps every position error the LQR sees below the ~2 m step it still handles.",
        bind: ap!(carrot_lead),
    },
    ParamDef {
        name: "COM_DISARM_PRFLT",
        ty: REAL,
        default: 10.0,
        min: -1.0,
        max: 20.0,
        unit: "s",
        values: NO_VALUES,
        description: "Disarm this long after arming if the vehicle never takes off (0 or negative: never). PX4: 10.",
        bind: ap!(com_disarm_prflt),
    },
    ParamDef {
        name: "COM_OF_LOSS_T",
        ty: REAL,
        default: 1.0,
        min: 0.0,
        max: 60.0,
        unit: "s",
        values: NO_VALUES,
        description: "Offboard needs a setpoint younger than this to be entered, and counts setpoints as lost after it. PX4: 1.",
        bind: ap!(com_of_loss_t),
    },
    ParamDef {
        name: "FD_FAIL_R",
        ty: INT,
        default: 60.0,
        min: 60.0,
        max: 180.0,
        unit: "deg",
        values: NO_VALUES,
        description: "Tilt (roll or pitch: one limit here) beyond which an armed, airborne vehicle counts as crashed and the motors stop. PX4: 60.",
        bind: ap!(
            fd_fail_tilt,
            |p| p.fd_fail_tilt.to_degrees().round(),
            |p, v| p.fd_fail_tilt = v.to_radians()
        ),
    },
    ParamDef {
        name: "CPS_FD_IMPACT",
        ty: REAL,
        default: 4.0 * 9.80665,
        min: 9.80665,
        max: 1000.0,
        unit: "m/s^2",
        values: NO_VALUES,
        description: "Vertical deceleration between two control instants that counts as a ground impact, while descending faster than 1 m/s (no PX4 equivalent). 4 g: the rotors cannot produce it (at most about 2 g net upward), the ground can.",
        bind: ap!(fd_impact_decel),
    },
    ParamDef {
        name: "FD_FAIL_P",
        ty: INT,
        default: 60.0,
        min: 60.0,
        max: 180.0,
        unit: "deg",
        values: NO_VALUES,
        description: "Pitch failure-detection limit. PX4: 60. Not simulated: FD_FAIL_R is the one tilt limit here.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "NAV_RCL_ACT",
        ty: INT,
        default: 2.0,
        min: 0.0,
        max: 6.0,
        unit: "",
        values: LOSS_ACTIONS,
        description: "RC loss action. PX4: 2. Not simulated: the vehicle has no RC.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "COM_RCL_EXCEPT",
        ty: INT,
        default: 0.0,
        min: 0.0,
        max: 7.0,
        unit: "",
        values: NO_VALUES,
        description: "Modes without RC-loss failsafe, a bitmask: 1 mission, 2 hold, 4 offboard. PX4: 0. Not simulated: the vehicle has no RC.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "COM_OBL_RC_ACT",
        ty: INT,
        default: 0.0,
        min: 0.0,
        max: 7.0,
        unit: "",
        values: &[
            (0, "position"),
            (1, "altitude"),
            (2, "manual"),
            (3, "return"),
            (4, "land"),
            (5, "hold"),
            (6, "terminate"),
            (7, "disarm"),
        ],
        description: "Offboard loss action. PX4: 0. Not simulated: offboard loss holds.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "MPC_TKO_SPEED",
        ty: REAL,
        default: 1.5,
        min: 1.0,
        max: 5.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Take-off climb rate. PX4: 1.5. Not simulated: take-off climbs at MPC_Z_VEL_MAX_UP.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "RTL_DESCEND_ALT",
        ty: REAL,
        default: 30.0,
        min: 2.0,
        max: 100.0,
        unit: "m",
        values: NO_VALUES,
        description: "Altitude RTL descends to above home before landing. PX4: 30. Not simulated: RTL lands straight from RTL_RETURN_ALT.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: MAV_SYS_ID,
        ty: INT,
        default: 1.0,
        min: 1.0,
        max: 250.0,
        unit: "",
        values: NO_VALUES,
        description: "MAVLink system id (the daemon serves its own, 1 + --instance). PX4: 1. Not simulated: a new value does not change the running id; use --instance.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "MAV_TYPE",
        ty: INT,
        default: 2.0,
        min: 0.0,
        max: 43.0,
        unit: "",
        values: NO_VALUES,
        description: "MAVLink vehicle type: 2 quadrotor, as the HEARTBEAT says. PX4: 2 for multicopters. Not simulated: the vehicle stays a quadrotor.",
        bind: Binding::Stored,
    },
    ParamDef {
        name: "SYS_AUTOSTART",
        ty: INT,
        default: 4001.0,
        min: 0.0,
        max: 9_999_999.0,
        unit: "",
        values: NO_VALUES,
        description: "Airframe id: 4001, the generic quadcopter (x500) PX4 SITL boots by default, so ground software sees a configured multicopter. Not simulated: the airframe is the parameter file's.",
        bind: Binding::Stored,
    },
];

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
        for d in PARAMS {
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
