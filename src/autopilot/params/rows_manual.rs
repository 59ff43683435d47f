//! The rows of POSITION and ALTITUDE ([`crate::autopilot`]'s manual modes):
//! how stick input (MANUAL_CONTROL) is timed out and scaled, with PX4's
//! names and defaults (PX4 `mc_pos_control_params.c`, `commander_params.c`).
//! The last group of [`super::rows::PARAMS`]; rows added since (the hover
//! thrust of offboard attitude setpoints) follow them, so that earlier
//! indices stay.

use super::table::{ap, Binding, ParamDef, ParamType};

const REAL: ParamType = ParamType::Real32;
const NO_VALUES: &[(i32, &str)] = &[];

/// Rows appended after the base rows, in index order.
pub(super) static MANUAL_ROWS: &[ParamDef] = &[
    ParamDef {
        name: "COM_RC_LOSS_T",
        ty: REAL,
        default: 0.5,
        min: 0.0,
        max: 35.0,
        unit: "s",
        values: NO_VALUES,
        description: "Stick input (MANUAL_CONTROL) older than this is lost: POSITION and ALTITUDE cannot be entered, and in them NAV_RCL_ACT acts. PX4: 0.5.",
        bind: ap!(com_rc_loss_t),
    },
    ParamDef {
        name: "MPC_VEL_MANUAL",
        ty: REAL,
        default: 10.0,
        min: 3.0,
        max: 20.0,
        unit: "m/s",
        values: NO_VALUES,
        description: "Horizontal speed at full pitch or roll stick in POSITION (reached at MPC_ACC_HOR). PX4: 10.",
        bind: ap!(mpc_vel_manual),
    },
    ParamDef {
        name: "MPC_MAN_Y_MAX",
        ty: REAL,
        default: 150.0,
        min: 0.0,
        max: 400.0,
        unit: "deg/s",
        values: NO_VALUES,
        description: "Yaw rate at full yaw stick in POSITION and ALTITUDE. PX4: 150.",
        bind: ap!(mpc_man_y_max),
    },
    ParamDef {
        name: "MPC_HOLD_DZ",
        ty: REAL,
        default: 0.1,
        min: 0.0,
        max: 0.99,
        unit: "",
        values: NO_VALUES,
        description: "Stick deadzone (fraction of full deflection): inside it a stick counts as centred and the position, altitude or heading holds. PX4: 0.1 (range to 1; below 1 here, since the rest of the stick is rescaled by 1 / (1 - dz)).",
        bind: ap!(mpc_hold_dz),
    },
    ParamDef {
        name: "MPC_XY_MAN_EXPO",
        ty: REAL,
        default: 0.6,
        min: 0.0,
        max: 1.0,
        unit: "",
        values: NO_VALUES,
        description: "Pitch/roll stick curve in POSITION, (1 - e) x + e x^3: 0 linear, 1 cubic. PX4: 0.6.",
        bind: ap!(mpc_xy_man_expo),
    },
    ParamDef {
        name: "MPC_Z_MAN_EXPO",
        ty: REAL,
        default: 0.6,
        min: 0.0,
        max: 1.0,
        unit: "",
        values: NO_VALUES,
        description: "Throttle stick curve (climb rate). PX4: 0.6.",
        bind: ap!(mpc_z_man_expo),
    },
    ParamDef {
        name: "MPC_YAW_EXPO",
        ty: REAL,
        default: 0.6,
        min: 0.0,
        max: 1.0,
        unit: "",
        values: NO_VALUES,
        description: "Yaw stick curve. PX4: 0.6.",
        bind: ap!(mpc_yaw_expo),
    },
    ParamDef {
        name: "MPC_THR_HOVER",
        ty: REAL,
        default: 0.5,
        min: 0.1,
        max: 0.8,
        unit: "norm",
        values: NO_VALUES,
        description: "Collective thrust that hovers: an offboard SET_ATTITUDE_TARGET thrust over it, times g, is the specific thrust flown (attitude and body-rate setpoints). PX4: 0.5 (range 0.1-0.8). Nothing else uses it: the LQR finds the plant's hover thrust itself.",
        bind: ap!(mpc_thr_hover),
    },
];
