//! Telemetry to Rerun: watch a flight live, keep it as an `.rrd` recording
//! (issue 6, DESIGN.md section 5). The only module that imports `rerun`
//! (cargo feature `telemetry`, on by default).
//!
//! # Threads
//!
//! `RecordingStream::log` can block (a gRPC client sink with no viewer
//! listening stalls once its buffers fill, see the research note), so it never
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

pub mod cli;
pub mod daemon;
pub mod scene;
mod signals;
mod writer;

#[cfg(test)]
pub(crate) mod tests;

use crate::control::physical::HoverFeedforward;
use crate::guidance::mission::Mission;
use crate::model::rotors::{propulsion_power, ChannelLimits};
use crate::model::{Params, VehicleParams};
use crate::sim::{Hold, Observer, Sample};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

pub use cli::{
    start_for_experiment, start_for_flight, start_for_fly, DecimationArgs, DescribeFlight,
    ExperimentLogger, FlightLogger, TelemetryArgs,
};
pub use daemon::{start_for_serve, DaemonTelemetry, ServeTelemetryArgs};

/// Application id of every recording (Rerun matches blueprints by it).
pub const APP_ID: &str = "coreg";

/// What went wrong while opening a recording.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    #[error("telemetry: cannot create the recording file {path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("telemetry: cannot serve gRPC on {addr}: {reason}")]
    Serve { addr: String, reason: String },
    #[error("telemetry: bad viewer URL {url:?}: {reason} (expected rerun+http://HOST:PORT/proxy)")]
    Url { url: String, reason: String },
    #[error(
        "telemetry: cannot spawn a viewer: {0} (install one with `pip install rerun-sdk==0.36.3`)"
    )]
    Spawn(String),
    #[error("telemetry: {0}")]
    Other(String),
    /// A sink failed while flushing or shutting down (files are complete).
    #[error("telemetry: {0}")]
    Sink(String),
}

/// Per-stream decimation (Hz of simulated time; 0 turns a stream off) and
/// the sizes of the bounded 3D pieces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// Time series under `state/`, `control/`, `cyber/`, `power/`.
    pub plots_hz: f64,
    /// Vehicle pose, reference point and trail.
    pub pose_hz: f64,
    /// Points of the full flown path.
    pub path_hz: f64,
    /// Length of the trail, in pose samples.
    pub trail_points: usize,
    /// Points per piece of the full path (each log of a piece is at most this long).
    pub path_piece_points: usize,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            plots_hz: 50.0,
            pose_hz: 30.0,
            path_hz: 10.0,
            trail_points: 90,
            path_piece_points: 200,
        }
    }
}

impl Rates {
    /// Check that every rate is finite and non-negative and the sizes are usable.
    pub fn validate(&self) -> Result<(), TelemetryError> {
        for (name, v) in [
            ("plots", self.plots_hz),
            ("pose", self.pose_hz),
            ("path", self.path_hz),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(TelemetryError::Other(format!(
                    "{name} rate {v}: must be a finite number of Hz >= 0 (0 turns the stream off)"
                )));
            }
        }
        if self.trail_points < 2 || self.path_piece_points < 2 {
            return Err(TelemetryError::Other(format!(
                "trail_points {} and path_piece_points {} must both be at least 2",
                self.trail_points, self.path_piece_points
            )));
        }
        Ok(())
    }
}

/// Where a recording goes. Several at once are teed.
#[derive(Debug, Clone, PartialEq)]
pub enum Sink {
    /// An `.rrd` file (parent folders are created).
    File(PathBuf),
    /// An in-process gRPC server viewers connect to
    /// (`rerun --connect rerun+http://IP:PORT/proxy`). It keeps at most
    /// `memory_limit_bytes` of history and drops the oldest beyond that.
    Serve {
        bind_ip: String,
        port: u16,
        memory_limit_bytes: u64,
    },
    /// A running viewer or server at a `rerun+http://HOST:PORT/proxy` URL.
    Connect(String),
    /// Start the `rerun` viewer found on PATH and connect to it on `port`.
    Spawn { port: u16 },
}

/// Settings of one recording.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// Shown in the viewer's recording list.
    pub recording_name: String,
    pub sinks: Vec<Sink>,
    /// Capacity of the channel to the logging thread, in messages.
    pub queue: usize,
    /// Entity prefixes of the flights the blueprint lays out (`[""]` for one
    /// flight at the root, `flights/<name>` from [`scene::flight_prefix`] for
    /// several).
    pub layout: Vec<String>,
}

impl RecorderConfig {
    /// One flight at the root of the entity tree.
    pub fn single(recording_name: &str, sinks: Vec<Sink>) -> Self {
        RecorderConfig {
            recording_name: recording_name.to_string(),
            sinks,
            queue: 8192,
            layout: vec![String::new()],
        }
    }
}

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
    Daemon(daemon::DaemonMsg),
    Shutdown,
}

/// Counters of a recording.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Messages handed to the logging thread.
    pub sent: u64,
    /// Messages dropped because the channel was full (or closed).
    pub dropped: u64,
    /// Messages the logging thread has processed.
    pub logged: u64,
    /// `log` calls Rerun refused.
    pub log_errors: u64,
}

/// State shared by a recorder, its feeds, its logging thread and the signal handler.
pub(crate) struct Shared {
    pub tx: SyncSender<Msg>,
    pub sent: AtomicU64,
    pub dropped: AtomicU64,
    pub logged: AtomicU64,
    pub log_errors: AtomicU64,
    pub first_error: Mutex<Option<String>>,
    pub done: Mutex<bool>,
    pub done_cv: Condvar,
    /// The logging thread has dropped its stream (live sinks shut down).
    pub released: std::sync::atomic::AtomicBool,
    pub next_flight: AtomicU32,
}

impl Shared {
    fn stats(&self) -> Stats {
        Stats {
            sent: self.sent.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
            logged: self.logged.load(Ordering::Relaxed),
            log_errors: self.log_errors.load(Ordering::Relaxed),
        }
    }

    /// Never blocks: a full channel drops the message and counts it.
    pub fn try_send(&self, msg: Msg) -> bool {
        match self.tx.try_send(msg) {
            Ok(()) => {
                self.sent.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(_) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// For messages that must arrive (static data, the end of a flight,
    /// shutdown) and are sent off the flight loop: retry until `timeout`.
    pub fn send_within(&self, mut msg: Msg, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            match self.tx.try_send(msg) {
                Ok(()) => {
                    self.sent.fetch_add(1, Ordering::Relaxed);
                    return true;
                }
                Err(TrySendError::Full(m)) if Instant::now() < deadline => {
                    msg = m;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(_) => {
                    self.dropped.fetch_add(1, Ordering::Relaxed);
                    return false;
                }
            }
        }
    }

    /// Ask the logging thread to flush and finalise, then wait for it.
    pub fn shutdown_and_wait(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        if !self.is_done() {
            self.send_within(Msg::Shutdown, timeout);
        }
        let mut done = self.done.lock().unwrap_or_else(|e| e.into_inner());
        while !*done {
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            done = match self.done_cv.wait_timeout(done, deadline - now) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
        true
    }

    fn is_done(&self) -> bool {
        *self.done.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// How [`Recorder::start_with`] opens a recording beyond its
/// [`RecorderConfig`]. The defaults are those of [`Recorder::start`].
#[derive(Default)]
pub struct StartOptions {
    /// Recording id (default: a random one). Streams with the same id are
    /// one recording to a viewer.
    pub recording_id: Option<String>,
    /// Do not finalise on Ctrl-C / SIGTERM by ourselves: the caller catches
    /// the signals and finishes the recorder (`coreg serve`).
    pub caller_handles_signals: bool,
    /// Open a [`Sink::Connect`] even when nothing listens yet (the client
    /// keeps retrying; a viewer started later receives the data).
    pub allow_absent_viewer: bool,
    /// Layout sent with the recording (default: [`scene::blueprint`] of
    /// the config's layout).
    pub blueprint: Option<rerun::blueprint::Blueprint>,
    /// Bytes the stream's batcher may hold before `log` blocks (default
    /// Rerun's 100 MiB).
    pub max_bytes_in_flight: Option<u64>,
}

/// How long finishing waits for the logging thread to flush and write the
/// footer before giving up (a stalled viewer connection must not hang the CLI).
pub const FINISH_TIMEOUT: Duration = Duration::from_secs(20);

/// One recording: its sinks and its logging thread. Flights log into it
/// through [`Recorder::flight`]; [`Recorder::finish`] (or drop, or Ctrl-C /
/// SIGTERM) flushes it and writes the file footer.
pub struct Recorder {
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
    endpoints: Vec<String>,
    /// The `.rrd` files among the sinks.
    files: Vec<PathBuf>,
    signal_id: Option<u64>,
    layout: Vec<String>,
}

impl Recorder {
    /// Open the sinks and start the logging thread.
    pub fn start(cfg: &RecorderConfig) -> Result<Recorder, TelemetryError> {
        Self::start_with(cfg, StartOptions::default())
    }

    /// [`Recorder::start`] with [`StartOptions`].
    pub fn start_with(
        cfg: &RecorderConfig,
        opts: StartOptions,
    ) -> Result<Recorder, TelemetryError> {
        if cfg.queue == 0 {
            return Err(TelemetryError::Other(
                "queue: the channel needs room for at least one message".into(),
            ));
        }
        let handles_signals = !opts.caller_handles_signals;
        let (rec, endpoints) = writer::open(cfg, opts)?;
        let mut r = Recorder::with_stream(rec, cfg.queue, cfg.layout.clone());
        r.endpoints = endpoints;
        r.files = cfg
            .sinks
            .iter()
            .filter_map(|s| match s {
                Sink::File(p) => Some(p.clone()),
                _ => None,
            })
            .collect();
        if handles_signals {
            r.signal_id = Some(signals::register(r.shared.clone()));
        }
        Ok(r)
    }

    /// Start the logging thread on an already built stream (tests: a memory sink).
    pub(crate) fn with_stream(
        rec: rerun::RecordingStream,
        queue: usize,
        layout: Vec<String>,
    ) -> Recorder {
        let (tx, rx): (SyncSender<Msg>, Receiver<Msg>) = sync_channel(queue.max(1));
        let shared = Arc::new(Shared {
            tx,
            sent: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            logged: AtomicU64::new(0),
            log_errors: AtomicU64::new(0),
            first_error: Mutex::new(None),
            done: Mutex::new(false),
            done_cv: Condvar::new(),
            released: std::sync::atomic::AtomicBool::new(false),
            next_flight: AtomicU32::new(0),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("coreg-telemetry".into())
            .spawn(move || writer::run(rec, rx, s))
            .ok();
        if thread.is_none() {
            // No thread: nothing will ever drain the channel; mark done so
            // that finishing does not wait.
            *shared.done.lock().unwrap_or_else(|e| e.into_inner()) = true;
        }
        Recorder {
            shared,
            thread,
            endpoints: Vec::new(),
            files: Vec::new(),
            signal_id: None,
            layout,
        }
    }

    /// The `.rrd` files this recording writes.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Human-readable list of where the recording goes (file paths, the
    /// `rerun --connect ...` command of a served stream, ...).
    pub fn endpoints(&self) -> &[String] {
        &self.endpoints
    }

    /// The flight prefixes the blueprint was built for.
    pub fn layout(&self) -> &[String] {
        &self.layout
    }

    /// Start logging one flight under the entity `prefix` ("" for the root,
    /// [`scene::flight_prefix`] for one of several). Logs the static data now
    /// (waiting up to a second for room in the channel: this runs before the
    /// flight, not in it).
    pub fn flight(&self, prefix: &str, info: &FlightInfo, rates: &Rates) -> FlightFeed {
        let id = self.shared.next_flight.fetch_add(1, Ordering::Relaxed);
        self.shared.send_within(
            Msg::Begin {
                flight: id,
                prefix: prefix.to_string(),
                info: Box::new(info.clone()),
                rates: *rates,
            },
            Duration::from_secs(1),
        );
        let mut feed = FlightFeed::new(self.shared.clone(), id, info.vehicle.clone(), rates);
        feed.metrics = RunningMetrics::new(info.metric_rate_max);
        feed
    }

    /// Send a new viewer layout for these flight prefixes (a recording whose
    /// flights become known batch by batch, e.g. an experiment). Waits up to
    /// a second for room in the channel; call it between flights.
    pub fn send_layout(&self, prefixes: &[String]) -> bool {
        self.shared
            .send_within(Msg::Layout(prefixes.to_vec()), Duration::from_secs(1))
    }

    /// A text event not tied to a flight (e.g. a daemon's mode change), at
    /// simulated time `t`. Never blocks.
    pub fn event(&self, t: f64, level: Level, text: &str) -> bool {
        self.shared.try_send(Msg::Event {
            flight: None,
            t,
            level,
            text: text.to_string(),
        })
    }

    pub fn stats(&self) -> Stats {
        self.shared.stats()
    }

    /// Flush every sink, write the file footer and stop the logging thread.
    /// Returns the counters; fails if the thread did not finish within
    /// [`FINISH_TIMEOUT`] or a sink reported an error (a file is complete
    /// even when a live sink failed).
    pub fn finish(mut self) -> Result<Stats, TelemetryError> {
        self.finish_inner(FINISH_TIMEOUT)
    }

    /// [`Recorder::finish`] with its own bound on the wait for the logging
    /// thread (a live-only stream whose viewer vanished never finishes).
    pub fn finish_within(mut self, timeout: Duration) -> Result<Stats, TelemetryError> {
        self.finish_inner(timeout)
    }

    /// Ask the logging thread to flush and finalise without waiting, so
    /// that several recorders finish in parallel; then call a finish.
    pub fn request_shutdown(&self) {
        self.shared.try_send(Msg::Shutdown);
    }

    fn finish_inner(&mut self, timeout: Duration) -> Result<Stats, TelemetryError> {
        if let Some(id) = self.signal_id.take() {
            signals::unregister(id);
        }
        let Some(thread) = self.thread.take() else {
            return Ok(self.shared.stats());
        };
        if !self.shared.shutdown_and_wait(timeout) {
            return Err(TelemetryError::Other(format!(
                "the logging thread did not finish within {} s (a viewer connection stalled?); \
                 the recording may lack its footer",
                timeout.as_secs()
            )));
        }
        // Files are finalised; give the live sinks a moment to shut down.
        let deadline = Instant::now() + RELEASE_TIMEOUT;
        while !self.shared.released.load(Ordering::Acquire) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
        let released = self.shared.released.load(Ordering::Acquire);
        let mut err = self
            .shared
            .first_error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if released {
            let _ = thread.join();
        } else {
            // Leave the thread behind (the process exit ends it).
            drop(thread);
            err = Some(format!(
                "{}a live sink did not shut down within {} s (a viewer that never connected?); files are complete",
                err.map(|e| format!("{e}; ")).unwrap_or_default(),
                RELEASE_TIMEOUT.as_secs()
            ));
        }
        match err {
            Some(e) => Err(TelemetryError::Sink(e)),
            None => Ok(self.shared.stats()),
        }
    }

    /// [`Recorder::finish`] for commands whose flight already succeeded: a
    /// sink error (a live viewer that never connected, say; files are
    /// complete by then) is printed as a warning instead of returned. Fails
    /// only if the logging thread did not finish its files in time.
    pub fn finish_lenient(mut self) -> Result<Stats, TelemetryError> {
        match self.finish_inner(FINISH_TIMEOUT) {
            Err(TelemetryError::Sink(e)) => {
                eprintln!("warning: telemetry: {e}");
                Ok(self.shared.stats())
            }
            other => other,
        }
    }
}

/// How long finishing waits for live sinks to shut down after the files are complete.
pub const RELEASE_TIMEOUT: Duration = Duration::from_secs(2);

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            if let Err(e) = self.finish_inner(FINISH_TIMEOUT) {
                eprintln!("warning: {e}");
            }
        }
    }
}

/// Picks the first sample of every `1 / rate` bucket of simulated time.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Decimator {
    rate: f64,
    next: i64,
}

impl Decimator {
    pub fn new(rate_hz: f64) -> Self {
        Decimator {
            rate: rate_hz,
            next: 0,
        }
    }

    /// Whether the sample at `t` is the first of a new bucket. The small
    /// offset puts grid times such as `0.1 = 100 * 1e-3` that round just
    /// below a bucket edge into the bucket they name.
    pub fn due(&mut self, t: f64) -> bool {
        if self.rate.is_nan() || self.rate <= 0.0 {
            return false;
        }
        if self.rate.is_infinite() {
            return true;
        }
        let k = (t * self.rate + 1e-6).floor() as i64;
        if k >= self.next {
            self.next = k + 1;
            true
        } else {
            false
        }
    }
}

/// Tolerance on hold times against a sample time, s (as in the metrics).
const METRIC_TIME_TOL: f64 = 1e-9;

/// CSE (thesis eq. 3.6), TE (eq. 4.4) and CR (eq. 4.2) of the flight so
/// far, updated from every grid sample and hold (not only the logged ones),
/// with the same trapezoidal sums in the same order as
/// [`crate::metrics::compute`], so that at the flight's last sample they
/// equal the offline metrics of the flight (DESIGN.md section 3).
///
/// At time `t > 0` the value is the offline metric of the flight cut at `t`:
/// `A[f](t) = (1/t) ∫_0^t tau f(tau) dtau`; at `t = 0` every value is 0 (the
/// limit of `A` as `t -> 0`, and no control task has run before `t`).
#[derive(Debug, Clone, Copy)]
pub struct RunningMetrics {
    rate_max: f64,
    /// Trapezoidal sums of `t ||p - p_ref||^2` and `t d` (cross-track).
    sum_cse: f64,
    sum_te: f64,
    /// Time and integrands `t f` of the previous sample.
    prev: Option<(f64, f64, f64)>,
    /// Holds seen, and the start time of the latest.
    holds: u64,
    last_hold_t: f64,
}

impl RunningMetrics {
    /// `rate_max` is `x_c,max` of CR, Hz.
    pub fn new(rate_max: f64) -> Self {
        RunningMetrics {
            rate_max,
            sum_cse: 0.0,
            sum_te: 0.0,
            prev: None,
            holds: 0,
            last_hold_t: f64::NEG_INFINITY,
        }
    }

    /// A control task execution starting at `t`.
    pub fn on_hold(&mut self, t: f64) {
        self.holds += 1;
        self.last_hold_t = t;
    }

    /// One grid sample (every one, in time order).
    pub fn on_sample(&mut self, s: &Sample) {
        let p = crate::model::Vec3::new(s.state[0], s.state[1], s.state[2]);
        let tau = s.t;
        let g_cse = tau * (p - s.reference.position).norm_squared();
        let g_te = tau * crate::metrics::sample_cross_track(s);
        if let Some((tp, gp_cse, gp_te)) = self.prev {
            self.sum_cse += 0.5 * (tau - tp) * (gp_cse + g_cse);
            self.sum_te += 0.5 * (tau - tp) * (gp_te + g_te);
        }
        self.prev = Some((tau, g_cse, g_te));
    }

    /// `[CSE, TE, CR]` of the flight up to the last sample, cut at `t` (its time).
    pub fn values(&self, t: f64) -> [f64; 3] {
        if t.is_nan() || t <= 0.0 {
            return [0.0; 3];
        }
        // CR counts the holds that start before t (a hold starting at t
        // controls no time of [0, t]); holds arrive in time order, 1 ms apart
        // or more, so only the latest can start at t.
        let starting_now = u64::from(self.last_hold_t >= t - METRIC_TIME_TOL);
        let executions = self.holds.saturating_sub(starting_now) as f64;
        let cr = if self.rate_max.is_finite() && self.rate_max > 0.0 {
            (executions / t) / self.rate_max
        } else {
            f64::NAN
        };
        [self.sum_cse / t, self.sum_te / t, cr]
    }
}

/// Most snapshots a feed hands over in one message.
const SNAPSHOT_BATCH: usize = 256;
/// Longest a snapshot waits for its batch to fill (wall clock): how far a
/// live viewer lags behind the flight at most, at any speed.
const SNAPSHOT_BATCH_AGE: Duration = Duration::from_millis(50);

/// Counters of one flight's feed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FeedStats {
    /// Snapshots and events handed to the logging thread.
    pub sent: u64,
    /// Snapshots and events dropped because the channel was full (a
    /// dropped batch counts each of its snapshots).
    pub dropped: u64,
}

/// The flight-side producer of one flight: an [`Observer`] that decimates
/// and never blocks. Send it to the flight's thread; call
/// [`FlightFeed::finish`] after the flight.
pub struct FlightFeed {
    shared: Arc<Shared>,
    flight: u32,
    vehicle: VehicleParams,
    plots: Decimator,
    pose: Decimator,
    path: Decimator,
    enabled: u8,
    hold: Option<Hold>,
    last: Option<Sample>,
    /// Time and streams of the last snapshot sent.
    last_sent: Option<(f64, u8)>,
    waypoint: Option<usize>,
    rate_ref: Option<f64>,
    stats: FeedStats,
    metrics: RunningMetrics,
    /// Wait this long for room in a full channel before dropping (offline
    /// flights, e.g. experiments); `None`: drop at once (live flights).
    backpressure: Option<Duration>,
    /// Snapshots not yet handed over ([`SNAPSHOT_BATCH`], [`SNAPSHOT_BATCH_AGE`]).
    pending: Vec<Snapshot>,
    /// When the first of `pending` was taken.
    pending_since: Option<Instant>,
}

impl FlightFeed {
    fn new(shared: Arc<Shared>, flight: u32, vehicle: VehicleParams, rates: &Rates) -> Self {
        FlightFeed {
            shared,
            flight,
            vehicle,
            plots: Decimator::new(rates.plots_hz),
            pose: Decimator::new(rates.pose_hz),
            path: Decimator::new(rates.path_hz),
            enabled: [
                (rates.plots_hz, PLOTS),
                (rates.pose_hz, POSE),
                (rates.path_hz, PATH),
            ]
            .iter()
            .filter(|(r, _)| *r > 0.0)
            .fold(0, |m, (_, bit)| m | bit),
            hold: None,
            last: None,
            last_sent: None,
            waypoint: None,
            rate_ref: None,
            stats: FeedStats::default(),
            metrics: RunningMetrics::new(1000.0),
            backpressure: None,
            pending: Vec::new(),
            pending_since: None,
        }
    }

    /// For flights that need not keep real time (experiments): when the
    /// channel is full, wait up to `timeout` for room instead of dropping, so
    /// that the recording is complete. After one timeout (a stalled sink) the
    /// feed drops like a live one.
    pub fn with_backpressure(mut self, timeout: Duration) -> Self {
        self.backpressure = Some(timeout);
        self
    }

    /// The running metrics so far.
    pub fn metrics(&self) -> &RunningMetrics {
        &self.metrics
    }

    /// Hand `msg` (`count` snapshots or one event) to the logging thread
    /// (never blocks without backpressure).
    fn send(&mut self, msg: Msg, count: u64) -> bool {
        let ok = match self.backpressure {
            None => self.shared.try_send(msg),
            Some(d) => {
                let ok = self.shared.send_within(msg, d);
                if !ok {
                    self.backpressure = None;
                }
                ok
            }
        };
        if ok {
            self.stats.sent += count;
        } else {
            self.stats.dropped += count;
        }
        ok
    }

    /// Hand the pending snapshots over as one message.
    fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        self.pending_since = None;
        // The next batch likely holds as many (a few at real time, a full
        // batch in lockstep): reserve that much, not SNAPSHOT_BATCH always.
        let next = Vec::with_capacity(self.pending.len());
        let batch = std::mem::replace(&mut self.pending, next);
        let n = batch.len() as u64;
        self.send(Msg::Snapshots(batch), n);
    }

    fn snapshot(&self, s: &Sample, streams: u8) -> Snapshot {
        let arr3 = |v: &crate::model::Vec3| [v[0], v[1], v[2]];
        let mut state = [0.0; 12];
        state.copy_from_slice(s.state.as_slice());
        let (rate_ref_hz, u_c, exec_time_s, period) = match &self.hold {
            Some(h) => (h.rate_ref, h.rate_input, h.exec_time, h.period),
            None => (0.0, 0.0, 0.0, 1.0 / s.rate_hz),
        };
        Snapshot {
            flight: self.flight,
            streams,
            t: s.t,
            state,
            ref_pos: arr3(&s.reference.position),
            ref_vel: arr3(&s.reference.velocity),
            ref_att: HoverFeedforward::from_vehicle(&self.vehicle)
                .attitude_reference(&s.reference, &s.state),
            input: [s.input[0], s.input[1], s.input[2], s.input[3]],
            thrusts: [s.thrusts[0], s.thrusts[1], s.thrusts[2], s.thrusts[3]],
            rate_hz: s.rate_hz,
            rate_ref_hz,
            u_c,
            exec_time_s,
            period,
            power_w: propulsion_power(&self.vehicle, &s.thrusts),
            metrics: self.metrics.values(s.t),
        }
    }

    /// A text event of this flight at simulated time `t`. Never blocks.
    pub fn event(&mut self, t: f64, level: Level, text: impl Into<String>) {
        self.send(
            Msg::Event {
                flight: Some(self.flight),
                t,
                level,
                text: text.into(),
            },
            1,
        );
    }

    pub fn stats(&self) -> FeedStats {
        self.stats
    }

    /// End the flight: log its last sample on every enabled stream that has
    /// not logged it yet, then the end marker. Waits up to a second for room
    /// in the channel; call it after the flight.
    pub fn finish(mut self) -> FeedStats {
        let wait = Duration::from_secs(1);
        let mut t_end = 0.0;
        if let Some(s) = self.last {
            t_end = s.t;
            let done = match self.last_sent {
                Some((t, streams)) if t == s.t => streams,
                _ => 0,
            };
            let missing = self.enabled & !done;
            if missing != 0 {
                let snap = self.snapshot(&s, missing);
                self.pending.push(snap);
            }
        }
        if !self.pending.is_empty() {
            let batch = std::mem::take(&mut self.pending);
            let n = batch.len() as u64;
            if self.shared.send_within(Msg::Snapshots(batch), wait) {
                self.stats.sent += n;
            } else {
                self.stats.dropped += n;
            }
        }
        self.shared.send_within(
            Msg::End {
                flight: self.flight,
                t: t_end,
            },
            wait,
        );
        self.stats
    }
}

impl Observer for FlightFeed {
    fn on_hold(&mut self, hold: &Hold) {
        if let Some(prev) = self.rate_ref {
            if (hold.rate_ref - prev).abs() > 1e-9 * prev.abs().max(1.0) {
                self.event(
                    hold.t,
                    Level::Info,
                    format!("rate reference {prev} Hz -> {} Hz", hold.rate_ref),
                );
            }
        }
        self.rate_ref = Some(hold.rate_ref);
        self.hold = Some(*hold);
        self.metrics.on_hold(hold.t);
    }

    fn on_sample(&mut self, sample: &Sample) {
        let wp = sample.reference.waypoint;
        if self.waypoint != Some(wp) {
            let p = sample.reference.position;
            self.event(
                sample.t,
                Level::Info,
                format!(
                    "waypoint {} active: ({:.3}, {:.3}, {:.3})",
                    wp + 1,
                    p[0],
                    p[1],
                    p[2]
                ),
            );
            self.waypoint = Some(wp);
        }
        let t = sample.t;
        let mut streams = 0;
        if self.plots.due(t) {
            streams |= PLOTS;
        }
        if self.pose.due(t) {
            streams |= POSE;
        }
        if self.path.due(t) {
            streams |= PATH;
        }
        self.metrics.on_sample(sample);
        self.last = Some(*sample);
        if streams != 0 {
            let snap = self.snapshot(sample, streams);
            self.pending.push(snap);
            self.last_sent = Some((t, streams));
            let since = *self.pending_since.get_or_insert_with(Instant::now);
            if self.pending.len() >= SNAPSHOT_BATCH || since.elapsed() >= SNAPSHOT_BATCH_AGE {
                self.flush();
            }
        }
    }
}
