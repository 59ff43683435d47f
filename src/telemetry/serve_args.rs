//! The telemetry flags of `coreg serve` ([`ServeTelemetryArgs`]) and what
//! they resolve to: ports per PX4 SITL instance, the decimation, and the
//! sink groups, one logging thread each, split by how the sinks fail.

use super::cli::DecimationArgs;
use super::{Rates, Sink, TelemetryError};
use std::path::PathBuf;

/// Telemetry flags of `coreg serve`. Default: serve gRPC on 127.0.0.1:9876
/// for `rerun --connect`; the others add sinks.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeTelemetryArgs {
    /// No Rerun telemetry at all.
    #[arg(long)]
    pub no_telemetry: bool,
    /// Port of the in-process gRPC server viewers connect to
    /// (`rerun --connect rerun+http://127.0.0.1:PORT/proxy`); default
    /// 9876 + the PX4 instance.
    #[arg(long, value_name = "PORT")]
    pub rerun_port: Option<u16>,
    /// Address the gRPC server (and the web viewer) bind to.
    #[arg(long, value_name = "IP", default_value = "127.0.0.1")]
    pub rerun_bind: String,
    /// History the gRPC server keeps for late viewers, MiB (oldest dropped first).
    #[arg(long, value_name = "MIB", default_value_t = 512)]
    pub rerun_server_memory: u64,
    /// Do not serve gRPC (record with --rrd or stream with --connect only).
    #[arg(long)]
    pub no_rerun_serve: bool,
    /// Also record to this `.rrd` file; it is finalised when the daemon
    /// ends, on Ctrl-C and SIGTERM too.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    /// Also stream to a running viewer at URL (default
    /// rerun+http://127.0.0.1:9876/proxy). It may start later; if it goes
    /// away only its own stream falls behind.
    #[arg(long, visible_alias = "rerun-connect", value_name = "URL", num_args = 0..=1,
          default_missing_value = rerun::DEFAULT_CONNECT_URL)]
    pub connect: Option<String>,
    /// Also start the `rerun` viewer on PATH (pip install rerun-sdk==0.36.3) and stream to it.
    #[arg(long, visible_alias = "rerun-spawn")]
    pub spawn: bool,
    /// Also serve the Rerun web viewer on this port (default 9090 + the PX4
    /// instance): open the printed URL in a browser. Needs the gRPC server
    /// and the cargo feature `web_viewer` (on by default).
    #[arg(long, value_name = "PORT", num_args = 0..=1)]
    pub web: Option<Option<u16>>,
    #[command(flatten)]
    pub decimation: DecimationArgs,
}

impl Default for ServeTelemetryArgs {
    fn default() -> Self {
        ServeTelemetryArgs {
            no_telemetry: false,
            rerun_port: None,
            rerun_bind: "127.0.0.1".into(),
            rerun_server_memory: 512,
            no_rerun_serve: false,
            rrd: None,
            connect: None,
            spawn: false,
            web: None,
            decimation: DecimationArgs::default(),
        }
    }
}

/// Default port of the web viewer (Rerun's), before the instance offset.
pub const DEFAULT_WEB_PORT: u16 = 9090;

impl ServeTelemetryArgs {
    /// Fill in the default ports of PX4 SITL instance `instance` (gRPC
    /// 9876 + i, web 9090 + i) so that instances side by side do not clash.
    pub fn resolve_ports(&mut self, instance: u16) {
        if self.rerun_port.is_none() {
            self.rerun_port = Some(rerun::DEFAULT_SERVER_PORT.saturating_add(instance));
        }
        if let Some(None) = self.web {
            self.web = Some(Some(DEFAULT_WEB_PORT.saturating_add(instance)));
        }
    }

    pub(super) fn grpc_port(&self) -> u16 {
        self.rerun_port.unwrap_or(rerun::DEFAULT_SERVER_PORT)
    }

    pub(super) fn web_port(&self) -> Option<u16> {
        self.web.map(|p| p.unwrap_or(DEFAULT_WEB_PORT))
    }

    pub(super) fn rates(&self) -> Result<Rates, TelemetryError> {
        self.decimation.rates()
    }

    /// The sink groups, one logging thread each: `(sinks, live_only)`.
    pub(super) fn groups(&self) -> Vec<(Vec<Sink>, bool)> {
        let mut main = Vec::new();
        if let Some(p) = &self.rrd {
            main.push(Sink::File(p.clone()));
        }
        if !self.no_rerun_serve {
            main.push(Sink::Serve {
                bind_ip: self.rerun_bind.clone(),
                port: self.grpc_port(),
                memory_limit_bytes: self.rerun_server_memory.saturating_mul(1 << 20),
            });
        }
        let mut groups = Vec::new();
        if !main.is_empty() {
            groups.push((main, false));
        }
        if let Some(url) = &self.connect {
            groups.push((vec![Sink::Connect(url.clone())], true));
        }
        if self.spawn {
            groups.push((
                vec![Sink::Spawn {
                    port: rerun::DEFAULT_SERVER_PORT,
                }],
                true,
            ));
        }
        groups
    }

    /// The `rerun+http://HOST:PORT/proxy` URL of our gRPC server.
    pub fn proxy_url(&self) -> String {
        let host = if self.rerun_bind == "0.0.0.0" {
            "127.0.0.1"
        } else {
            self.rerun_bind.as_str()
        };
        format!("rerun+http://{host}:{}/proxy", self.grpc_port())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinks_split_by_how_they_fail() {
        let mut a = ServeTelemetryArgs {
            rrd: Some("x.rrd".into()),
            connect: Some("rerun+http://127.0.0.1:1/proxy".into()),
            ..Default::default()
        };
        let g = a.groups();
        assert_eq!(g.len(), 2);
        assert_eq!(
            g[0].0.len(),
            2,
            "file and server share the non-blocking thread"
        );
        assert!(!g[0].1 && g[1].1);
        a.no_rerun_serve = true;
        a.rrd = None;
        assert_eq!(a.groups().len(), 1);
        a.connect = None;
        assert!(a.groups().is_empty());
    }
}
