//! One recording and its logging thread: start, hand out flight feeds,
//! finish (flush, footer) within a bounded time.

use super::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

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
    /// Entities the writer adds from [`Msg::Daemon`] messages (`coreg serve`).
    pub(crate) scene: Option<Box<dyn super::protocol::SceneExtension>>,
}

/// How long finishing waits for the logging thread to flush and write the
/// footer before giving up (a stalled viewer connection must not hang the CLI).
pub const FINISH_TIMEOUT: Duration = Duration::from_secs(20);

/// One recording: its sinks and its logging thread. Flights log into it
/// through [`Recorder::flight`]; [`Recorder::finish`] (or drop, or Ctrl-C /
/// SIGTERM) flushes it and writes the file footer.
pub struct Recorder {
    pub(crate) shared: Arc<Shared>,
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
        let mut opts = opts;
        let scene = opts.scene.take();
        let (rec, endpoints) = stream::open(cfg, opts)?;
        let mut r = Recorder::with_stream(rec, cfg.queue, cfg.layout.clone(), scene);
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
        scene: Option<Box<dyn super::protocol::SceneExtension>>,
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
            .spawn(move || writer::run(rec, rx, s, scene))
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
            // The logging thread reports its errors through `first_error`
            // (taken above); a panic there has already been printed.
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
                tracing::warn!("telemetry: {e}");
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
                tracing::warn!("{e}");
            }
        }
    }
}
