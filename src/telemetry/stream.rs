//! The recording stream and its sinks ([`open`]): `.rrd` file, in-process
//! gRPC server, a viewer to connect to, a spawned viewer; an absent viewer
//! or a busy port is an error here rather than a stalled logging thread.

use super::scene;
use super::{RecorderConfig, Sink, StartOptions, TelemetryError};
use rerun::external::re_uri;
use rerun::sink::{FileSink, GrpcSink, LogSink};
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::time::Duration;

/// Build the stream and its sinks. Returns the stream and one line per sink
/// saying where the data goes.
pub(crate) fn open(
    cfg: &RecorderConfig,
    opts: StartOptions,
) -> Result<(RecordingStream, Vec<String>), TelemetryError> {
    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    let mut endpoints = Vec::new();
    for sink in &cfg.sinks {
        match sink {
            Sink::File(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| TelemetryError::File {
                        path: path.clone(),
                        reason: format!("creating {}: {e}", dir.display()),
                    })?;
                }
                let f = FileSink::new(path).map_err(|e| TelemetryError::File {
                    path: path.clone(),
                    reason: e.to_string(),
                })?;
                sinks.push(Box::new(f));
                endpoints.push(format!("recording to {}", path.display()));
            }
            Sink::Serve {
                bind_ip,
                port,
                memory_limit_bytes,
            } => {
                let addr = format!("{bind_ip}:{port}");
                // The server binds on its own thread and only logs a failure;
                // probe the address first so that a busy port is an error here.
                let probe = std::net::TcpListener::bind(addr.as_str()).map_err(|e| {
                    TelemetryError::Serve {
                        addr: addr.clone(),
                        reason: e.to_string(),
                    }
                })?;
                drop(probe);
                let opts = rerun::ServerOptions {
                    memory_limit: rerun::MemoryLimit::from_bytes(*memory_limit_bytes),
                    ..Default::default()
                };
                let server = rerun::grpc_server::GrpcServerSink::new(bind_ip, *port, opts)
                    .map_err(|e| TelemetryError::Serve {
                        addr: addr.clone(),
                        reason: e.to_string(),
                    })?;
                let host = if bind_ip == "0.0.0.0" {
                    "127.0.0.1"
                } else {
                    bind_ip.as_str()
                };
                sinks.push(Box::new(server));
                endpoints.push(format!(
                    "serving gRPC on {addr}; watch with: rerun --connect rerun+http://{host}:{port}/proxy"
                ));
            }
            Sink::Connect(url) => {
                let uri = parse_proxy_url(url)?;
                if let Err(e) = probe_listener(url) {
                    if !opts.allow_absent_viewer {
                        return Err(e);
                    }
                    tracing::warn!("telemetry: {url}: no viewer listens yet; will keep trying");
                }
                sinks.push(Box::new(GrpcSink::new(uri)));
                endpoints.push(format!("streaming to {url}"));
            }
            Sink::Spawn { port } => {
                let opts = rerun::SpawnOptions {
                    port: *port,
                    ..Default::default()
                };
                let info = rerun::spawn(&opts).map_err(|e| TelemetryError::Spawn(e.to_string()))?;
                let url = format!("rerun+http://127.0.0.1:{}/proxy", info.port);
                sinks.push(Box::new(GrpcSink::new(parse_proxy_url(&url)?)));
                endpoints.push(format!("streaming to the spawned viewer at {url}"));
            }
        }
    }
    if sinks.is_empty() {
        return Err(TelemetryError::Other(
            "no sink given (file, serve, connect or spawn)".into(),
        ));
    }
    let mut builder =
        RecordingStreamBuilder::new(super::APP_ID).recording_name(cfg.recording_name.clone());
    // An experiment names its flights batch by batch and sends the layout
    // with `Msg::Layout`: no blueprint until then.
    if let Some(bp) = opts.blueprint {
        builder = builder.with_blueprint(bp);
    } else if !cfg.layout.is_empty() {
        builder = builder.with_blueprint(scene::blueprint(&cfg.layout));
    }
    if let Some(id) = opts.recording_id {
        builder = builder.recording_id(id);
    }
    if let Some(bytes) = opts.max_bytes_in_flight {
        builder = builder.batcher_config(rerun::log::ChunkBatcherConfig {
            max_bytes_in_flight: bytes,
            ..rerun::log::ChunkBatcherConfig::LOW_LATENCY
        });
    }
    let rec = builder
        .set_sinks(sinks)
        .map_err(|e| TelemetryError::Other(format!("opening the recording: {e}")))?;
    Ok((rec, endpoints))
}

/// Fail early when nothing listens at a viewer URL: a gRPC client sink
/// that never connects retries forever, its buffers fill, and from then on
/// the logging thread (and with it every teed file) stalls until the process
/// ends. A viewer that goes away mid-flight can still cause that; the
/// flight itself is never blocked (the feed drops instead).
fn probe_listener(url: &str) -> Result<(), TelemetryError> {
    use std::net::ToSocketAddrs;
    let rest = url.split_once("://").map(|(_, r)| r).unwrap_or(url);
    let authority = rest.split('/').next().unwrap_or(rest);
    let bad = |reason: String| TelemetryError::Url {
        url: url.into(),
        reason,
    };
    let addrs: Vec<_> = authority
        .to_socket_addrs()
        .map_err(|e| bad(format!("cannot resolve {authority}: {e}")))?
        .collect();
    for a in &addrs {
        if std::net::TcpStream::connect_timeout(a, Duration::from_secs(1)).is_ok() {
            return Ok(());
        }
    }
    Err(TelemetryError::Other(format!(
        "{url}: nothing listens at {authority}; start a viewer first (`rerun`, from pip install rerun-sdk==0.36.3) \
         or let viewers connect to us with --rerun-serve"
    )))
}

fn parse_proxy_url(url: &str) -> Result<re_uri::ProxyUri, TelemetryError> {
    match url.parse::<re_uri::RedapUri>() {
        Ok(re_uri::RedapUri::Proxy(uri)) => Ok(uri),
        Ok(_) => Err(TelemetryError::Url {
            url: url.into(),
            reason: "not a /proxy endpoint".into(),
        }),
        Err(e) => Err(TelemetryError::Url {
            url: url.into(),
            reason: e.to_string(),
        }),
    }
}
