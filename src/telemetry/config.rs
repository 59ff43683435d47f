//! Settings of a recording: where it goes ([`Sink`]), how densely each
//! stream is decimated ([`Rates`]) and its name and layout ([`RecorderConfig`]).

use super::TelemetryError;
use std::path::PathBuf;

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
