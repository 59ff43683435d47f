//! All integration tests in one binary: one link of the (large) crate
//! instead of one per file. Each module is one area; `common` is shared set-up.

mod common;

mod architecture;
mod autopilot_heading;
mod autopilot_logic;
mod autopilot_manual;
mod autopilot_scenarios;
mod baseline;
mod chapter5_constants;
mod cli_bad_input;
mod control_fixtures;
mod coregulation;
mod coregulation_claims;
mod daemon_commands;
mod daemon_hostile;
mod daemon_missions;
mod daemon_scenarios;
mod disturbances;
mod engine;
#[cfg(feature = "telemetry")]
mod experiment_rrd;
mod live_wind;
mod lspb_properties;
mod mavlink_mission_proptest;
mod mavlink_params_proptest;
mod offboard_attitude;
mod pareto;
mod pareto_seeds;
mod runs_anywhere;
mod serve_pacing;
mod serve_targets;
mod thesis_claims;
mod tracking;
