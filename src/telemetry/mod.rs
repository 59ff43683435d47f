//! Telemetry to Rerun: watch a flight live, keep it as an `.rrd` recording.
//! The only module that imports `rerun`
//! (cargo feature `telemetry`, on by default).
//!
//! # Threads
//!
//! `RecordingStream::log` can block (a gRPC client sink with no viewer
//! listening stalls once its buffers fill), so it never
//! runs on the flight thread. A [`FlightFeed`] (the engine's
//! [`Observer`](crate::sim::Observer)) decimates the flight per stream and
//! hands snapshots, in batches of at most 256 or 50 ms of wall time, to
//! one logging thread per [`Recorder`] through a bounded channel with
//! `try_send`: when the channel is full the batch is dropped and counted,
//! the flight goes on (an experiment's feeds wait instead, bounded, see
//! [`FlightFeed::with_backpressure`]). The logging thread buffers rows per
//! flight and sends them as column chunks (`send_columns`), which is what
//! keeps its cost low next to a lockstep flight. Rerun's time is
//! thread-local, so the logging thread sets `sim_time` itself from each message.
//!
//! # Entity paths (one flight; with several flights each sits under `flights/<name>/`)
//!
//! | path | what |
//! |---|---|
//! | `world/vehicle` | `Transform3D` world_from_body: position and `R = Rz(psi) Ry(theta) Rx(phi)` |
//! | `world/vehicle/body/{arms,rotors}` | static arms and rotor discs (rotor 1, front, red) |
//! | `world/trail` | bounded trail: the last `trail_points` poses |
//! | `world/path/NNNN` | the decimated full path in bounded pieces of `path_piece_points` (consecutive pieces share their end point) |
//! | `world/mission/{waypoints,plan}`, `world/home` | static mission: waypoints and the planned straight-line path |
//! | `world/mission/trajectory/{blends,linear}` | static, `trajectory`-mode flights: the planned LSPB trajectory, blends red, linear segments blue (Figs. 5.2-5.5) |
//! | `world/reference` | current reference point |
//! | `state/position` (series x, y, z, x_ref, y_ref, z_ref), `state/velocity` (vx ... vz_ref), `state/attitude` (phi, theta, psi and the law's references: nonzero while a trajectory accelerates, thesis 5.5.2) | m, m/s, rad |
//! | `control/input` (tau_phi, tau_theta, tau_psi, thrust_dev); `control/input/limits` (`_min`/`_max` of each, with channel saturation) | `U_p`, thesis eq. 3.2 |
//! | `control/thrust` (T1 ... T4); `control/thrust/limits` (T_min, T_max) | rotor thrusts and their limits, N |
//! | `cyber/{rate_hz,rate_ref_hz,u_c,exec_time_us,utilization}` | `x_c`, its reference, `u_c` (thesis ch. 4), control-step time and `exec_time / T_d` |
//! | `power/total_w` | propulsion power, thesis eq. 4.5 |
//! | `metrics/{cse,te,cr}` | running CSE (eq. 3.6), TE (eq. 4.4), CR (eq. 4.2) so far ([`RunningMetrics`]) |
//! | `events` | text log: waypoint changes, rate-reference changes, flight end |
//! | `info` | static text: vehicle parameters and controller settings |
//!
//! Related series share one entity, one instance per series (named by its
//! `SeriesLines`): a row then costs one time and one row-id column per
//! entity, not per value, which roughly halves the bytes and the encoding
//! work of the plots (`coreg bench`).
//!
//! Streams and their default rates ([`Rates`]): plots (`state`, `control`,
//! `cyber`, `power`, `metrics`) 50 Hz, pose (`world/vehicle`, `world/reference`,
//! `world/trail`) 30 Hz, path 10 Hz. A stream logs the first sample of each
//! `1 / rate` bucket of simulated time; the flight's last sample is always
//! logged on every stream when the feed finishes.

pub mod channel;
pub mod cli;
pub mod config;
pub mod daemon;
mod daemon_scene;
pub mod error;
pub mod feed;
pub mod protocol;
pub mod recorder;
pub mod scene;
mod series;
pub mod serve_args;
mod signals;
mod stream;
mod web_viewer;
mod writer;

#[cfg(test)]
pub(crate) mod tests;

pub use crate::metrics::running::RunningMetrics;
pub(crate) use channel::Shared;
pub use channel::Stats;
pub use cli::{
    start_for_experiment, start_for_flight, start_for_fly, DecimationArgs, DescribeFlight,
    ExperimentLogger, FlightLogger, TelemetryArgs,
};
pub use config::{Rates, RecorderConfig, Sink};
pub use daemon::{start_for_serve, DaemonTelemetry};
pub use error::TelemetryError;
pub(crate) use feed::Decimator;
pub use feed::{FeedStats, FlightFeed};
pub(crate) use protocol::{DaemonMsg, Msg, Snapshot, PATH, PLOTS, POSE};
pub use protocol::{FlightInfo, Level, APP_ID};
pub use recorder::{Recorder, StartOptions, FINISH_TIMEOUT, RELEASE_TIMEOUT};
pub use serve_args::ServeTelemetryArgs;
