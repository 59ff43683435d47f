//! What flows to the logging thread: the static description of a flight
//! ([`FlightInfo`]), its decimated snapshots and the messages of the channel.
//! The entity paths they become are listed in the module documentation of
//! [`crate::telemetry`].

use super::Rates;
use crate::daemon::observer::{Plan, VehicleStatus};
use crate::guidance::mission::Mission;
use crate::model::rotors::ChannelLimits;
use crate::model::{Params, VehicleParams};

/// The timeline every entity is logged on: simulated time, s.
pub const TIMELINE: &str = "sim_time";

/// Application id of every recording (Rerun matches blueprints by it).
pub const APP_ID: &str = "coreg";

/// Static description of one flight, logged once.
#[derive(Debug, Clone)]
pub struct FlightInfo {
    /// Controller label, e.g. "DLQR @ 50 Hz".
    pub label: String,
    pub mission: String,
    pub vehicle: VehicleParams,
    /// Start position and waypoints (ENU, m): the planned straight-line path.
    pub start: [f64; 3],
    pub waypoints: Vec<[f64; 3]>,
    /// Per-channel input limits, if the flight saturates per channel.
    pub input_limits: Option<ChannelLimits>,
    /// Free-form settings shown as JSON in `info` (controller, tolerances, ...).
    pub settings: serde_json::Value,
    /// The full parameter set, shown in `info`.
    pub params: serde_json::Value,
    /// `x_c,max` of the running CR metric, Hz (the params' `cyber.rate_max`,
    /// else 1000, as the offline metrics of a flight use).
    pub metric_rate_max: f64,
    /// The planned LSPB trajectory of a `trajectory`-mode flight (thesis
    /// ch. 5), as pieces in time order: `(is_blend, points)`. Drawn with the
    /// blends coloured apart (red) from the linear segments (blue).
    pub trajectory: Vec<(bool, Vec<[f64; 3]>)>,
}

impl FlightInfo {
    /// From a mission, the parameters and whatever settings the caller wants
    /// kept with the recording.
    pub fn new(
        label: &str,
        mission: &Mission,
        params: &Params,
        settings: serde_json::Value,
    ) -> Self {
        let p = |v: &crate::model::Vec3| [v[0], v[1], v[2]];
        FlightInfo {
            label: label.to_string(),
            mission: mission.name.clone(),
            vehicle: params.vehicle.clone(),
            start: p(&mission.start),
            waypoints: mission.waypoints.iter().map(|w| p(&w.position)).collect(),
            input_limits: None,
            settings,
            params: serde_json::to_value(params).unwrap_or(serde_json::Value::Null),
            metric_rate_max: params.cyber.as_ref().map(|c| c.rate_max).unwrap_or(1000.0),
            trajectory: Vec::new(),
        }
    }
}

/// Severity of a text event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

/// Which streams a snapshot feeds (bit set).
pub(crate) const PLOTS: u8 = 1;
pub(crate) const POSE: u8 = 2;
pub(crate) const PATH: u8 = 4;

/// One decimated instant of one flight, as the logging thread needs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Snapshot {
    pub flight: u32,
    pub streams: u8,
    pub t: f64,
    pub state: [f64; 12],
    pub ref_pos: [f64; 3],
    pub ref_vel: [f64; 3],
    /// Attitude reference of the control law (`phi_ref, theta_ref, psi_ref`).
    pub ref_att: [f64; 3],
    pub input: [f64; 4],
    pub thrusts: [f64; 4],
    pub rate_hz: f64,
    pub rate_ref_hz: f64,
    pub u_c: f64,
    pub exec_time_s: f64,
    pub period: f64,
    pub power_w: f64,
    /// Running CSE, TE, CR at `t` ([`RunningMetrics::values`]).
    pub metrics: [f64; 3],
}

/// Messages to the logging thread.
pub(crate) enum Msg {
    Begin {
        flight: u32,
        prefix: String,
        info: Box<FlightInfo>,
        rates: Rates,
    },
    /// Consecutive snapshots of one flight (batched on the flight side: one
    /// channel hand-over and one wake-up of the logging thread per batch).
    Snapshots(Vec<Snapshot>),
    Event {
        flight: Option<u32>,
        t: f64,
        level: Level,
        text: String,
    },
    End {
        flight: u32,
        t: f64,
    },
    /// Replace the viewer layout: the blueprint of these flight prefixes.
    Layout(Vec<String>),
    /// Status and plan of `coreg serve` ([`daemon`]).
    Daemon(DaemonMsg),
    Shutdown,
}

/// What the daemon adds to a flight's messages: its status and its plan.
#[derive(Debug, Clone)]
pub(crate) enum DaemonMsg {
    Status(VehicleStatus),
    Plan(Plan),
}

/// Reports a refused `log` call (counted by the writer).
pub(crate) type Check<'a> = &'a dyn Fn(Result<(), rerun::RecordingStreamError>);

/// Entities a face adds to the writer's scene, written on the logging
/// thread from its [`Msg::Daemon`] messages (`coreg serve`: the daemon's
/// status and plan). Without one those messages are counted and ignored.
pub(crate) trait SceneExtension: Send {
    fn write(&mut self, rec: &rerun::RecordingStream, msg: DaemonMsg, check: Check<'_>);
}
