//! The autopilot state machine (modes, arming, mission execution, failsafes)
//! of the MAVLink daemon. Pure and clock-free: time is the
//! sim time the caller passes in; no I/O, threads or network.
//!
//! # Frame
//! Local ENU metres, z up, origin at the boot home on the ground. Heights
//! (take-off altitude, `RTL_RETURN_ALT`, geofence ceiling) are relative to
//! [`Autopilot::home`]. The MAVLink layer converts lat/lon/alt and NED.
//!
//! # Use
//! - [`Autopilot::handle`] for every command ([`Command`]); it returns
//!   `Ok(Accepted)` or a [`Refusal`] (kind for COMMAND_ACK, reason for STATUSTEXT).
//! - [`Autopilot::replace_mission`] / [`Autopilot::clear_mission`] when an
//!   upload completes or a clear arrives.
//! - [`Autopilot::update`] once per control instant: the [`Reference`] the
//!   controller tracks, whether the motors fly ([`MotorCommand`]), the
//!   control-rate reference, and the [`Event`]s since the last call.
//! - [`Autopilot::mission_status`] for MISSION_CURRENT.
//!
//! # Behaviour (PX4-like)
//! - Boot disarmed, HOLD, on the ground. Arming only on the ground and at
//!   rest; auto-disarm `COM_DISARM_LAND` after touchdown, `COM_DISARM_PRFLT`
//!   after arming without a take-off; disarming in the air needs `force`.
//! - Every motion goes through a moving reference point (see [`carrot`]):
//!   speed-, acceleration- and lead-limited, never a multi-metre step, since
//!   the thesis LQR tips over for position steps beyond about 2 m.
//! - TAKEOFF climbs vertically at `MPC_Z_VEL_MAX_UP` to the altitude, then HOLD.
//! - MISSION (`reach` mode, the default): each waypoint is flown along
//!   the straight leg at the cruise speed and reached inside its acceptance
//!   radius (horizontal) and `NAV_MC_ALT_RAD` (vertical) once its hold time has
//!   elapsed; NAV items emit `ItemReached(seq)`, DO items apply and advance at
//!   once; after the last item `MissionFinished`, state Complete, HOLD.
//!   Started while armed on the ground, it takes off to `MIS_TAKEOFF_ALT` first.
//!   A completed mission restarts from its first item.
//! - Mission execution modes (`CPS_MIS_MODE`, [`MissionExecution`], latched
//!   at each mission start): `reach` as above; `timed` (thesis 3.6.2): each
//!   waypoint is the target for a fixed leg time, the moving reference's own
//!   flight time over the leg at the limits (trapezoid `L / v + v / a`, or
//!   `2 sqrt(L / a)`) plus the hold time, reached when it ends, wherever the
//!   vehicle is; `trajectory` (thesis Chapter 5): from the reference point
//!   at rest, the LSPB trajectory with pseudo waypoints through a run of
//!   consecutive waypoints, speed the largest within the horizontal, climb and
//!   descent limits, acceleration `carrot_accel` per axis, reference
//!   position, velocity and (window-averaged) acceleration feed-forward. A
//!   run ends after a waypoint with a hold time and before any non-waypoint
//!   item except the rate reference (which applies as the trajectory passes
//!   the waypoint before it). Interior waypoints are reached at the time the
//!   trajectory passes them; the last one like a `reach` waypoint once the
//!   trajectory has ended. A run that cannot be planned, or whose tracking
//!   error exceeds `2 carrot_lead`, is flown in `reach` mode, announced with
//!   the reason (never a silent clamp).
//! - RTL climbs to `RTL_RETURN_ALT` above home (or stays higher), flies home at
//!   cruise speed, lands. LAND descends at `MPC_LAND_SPEED`; touchdown is the
//!   vehicle stopped (|vz| < 0.1 m/s, horizontal < 0.3 m/s) for 0.5 s while the
//!   reference is more than 0.3 m below it (commanded down, held up by the ground).
//! - OFFBOARD follows the last setpoint (`offboard.rs`): a position through
//!   the moving reference (with the setpoint's velocity and acceleration as
//!   feed-forward once close), a velocity, an acceleration, or an attitude
//!   flown as the acceleration it gives; entering it needs a setpoint
//!   younger than `COM_OF_LOSS_T`; when they stop: `COM_OBL_RC_ACT`.
//! - Failsafes: data-link loss (no ground-station heartbeat for
//!   `COM_DL_LOSS_T`, armed once any heartbeat was seen) -> `NAV_DLL_ACT`;
//!   geofence cylinder (`GF_MAX_HOR_DIST` around home, `GF_MAX_VER_DIST` above
//!   it) -> `GF_ACTION` on the breach and again on entering MISSION, OFFBOARD or
//!   TAKEOFF while still outside; crash (tilt beyond `FD_FAIL_TILT`, or
//!   a vertical deceleration only a ground impact produces) -> disarm. Failsafes
//!   act only while armed in the air.
//! - A disarm switches the mode to HOLD (so that a re-arm starts clean),
//!   except in OFFBOARD.
//! - Flight termination (`termination.rs`): motors off at once, disarm
//!   `COM_KILL_DISARM` later (or at the ground impact); arming and mode
//!   changes are refused until the autopilot is rebuilt (a reboot).
//!
//! # Commands
//! Duplicates are idempotent: a command already in effect (arm when armed,
//! the current mode again, a take-off while taking off, a mission start while
//! the mission runs) returns `Accepted { changed: false }`, so each MAVSDK
//! retransmission gets its ACCEPTED. Refusals: arming in the air
//! (Denied), while moving or with a non-finite state (TemporarilyRejected);
//! disarming in the air without force (Denied); take-off disarmed or to a
//! non-positive altitude (Denied); mission start/MISSION mode without a
//! mission or from a missing item (Denied); a rate reference outside
//! `[CPS_RATE_MIN, CPS_RATE_MAX]` (Denied); OFFBOARD without a fresh setpoint
//! (TemporarilyRejected); reposition outside the geofence or non-finite
//! (Denied), while landed or, without the CHANGE_MODE flag, outside HOLD
//! (TemporarilyRejected, `reposition.rs`); flight termination disarmed
//! (Denied); after a termination arming and mode changes
//! (TemporarilyRejected); speeds outside
//! `(0, MPC_XY_VEL_MAX]` and non-finite homes/setpoints (Denied).
//!
//! # For the flight thread
//! While `motors` is [`MotorCommand::Off`], apply zero thrust instead of the
//! controller's input, reset its position integrators and skip its
//! `applied` step (the vehicle rests on the ground; integrating the error
//! there would wind up): [`gate::MotorGate`] does this.
//! - The reference carries no yaw (the controller holds psi = 0); waypoint
//!   yaw is accepted and ignored.

pub mod carrot;
mod commands;
mod detect;
mod error;
mod failsafe;
pub mod gate;
pub mod geofence;
mod machine;
mod manual;
mod mission;
mod motion;
mod offboard;
mod orbit;
pub mod params;
mod reposition;
mod termination;
mod trajectory_mode;
pub mod types;
pub mod yaw;

pub use crate::guidance::Reference;
pub use error::AutopilotError;
pub use machine::Autopilot;
pub use manual::{expo_deadzone, ManualInput};
pub use params::{AutopilotParams, FenceAction, LinkLossAction, MissionExecution};
pub use types::*;
