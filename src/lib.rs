//! coreg: a software-in-the-loop quadrotor autopilot whose discrete LQR
//! co-regulates its own sampling rate (Doebbeling 2017, see `ARCHITECTURE.md`).
//!
//! Core (no I/O, no clocks, deterministic): [`model`], [`control`], [`sim`],
//! [`guidance`], [`metrics`], [`autopilot`], [`stochastic`], [`sensors`],
//! [`estimation`].
//! Shell: [`files`] (loading from disk), [`plot`] (PNG figures),
//! [`experiments`] (the reproductions: tables, progress), [`mavlink`] (the MAVLink face), and the CLI in `main.rs`.

// Index loops in the numerical code mirror the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod autopilot;
pub mod control;
pub mod daemon;
pub mod estimation;
pub mod experiments;
pub mod files;
pub mod guidance;
pub mod mavlink;
pub mod metrics;
pub mod model;
pub mod os;
pub mod plot;
#[cfg(feature = "python")]
pub mod python;
pub mod sensors;
pub mod sim;
pub mod stochastic;
#[cfg(feature = "telemetry")]
pub mod telemetry;
