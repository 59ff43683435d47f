//! What can go wrong while opening a recording.

use std::path::PathBuf;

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
