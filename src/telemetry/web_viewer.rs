//! `coreg serve --web`: the Rerun web viewer served on a local port,
//! pointed at the daemon's gRPC server (cargo feature `web_viewer`).

use super::TelemetryError;

#[cfg(feature = "web_viewer")]
pub(super) fn serve_web_viewer(
    bind_ip: &str,
    port: u16,
    proxy_url: &str,
) -> Result<(Box<dyn std::any::Any + Send>, String), TelemetryError> {
    let addr = format!("{bind_ip}:{port}");
    // The server reports a busy port only in its log; probe it here.
    drop(
        std::net::TcpListener::bind(addr.as_str()).map_err(|e| TelemetryError::Serve {
            addr: addr.clone(),
            reason: format!("web viewer: {e}"),
        })?,
    );
    let server = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        bind_ip: bind_ip.to_string(),
        web_port: port.into(),
        connect_to: vec![proxy_url.to_string()],
        open_browser: false,
        ..Default::default()
    })
    .map_err(|e| TelemetryError::Serve {
        addr,
        reason: format!("web viewer: {e}"),
    })?;
    let host = if bind_ip == "0.0.0.0" {
        "127.0.0.1"
    } else {
        bind_ip
    };
    let url = format!("http://{host}:{port}/?url={}", percent_encode(proxy_url));
    Ok((Box::new(server), url))
}

#[cfg(not(feature = "web_viewer"))]
pub(super) fn serve_web_viewer(
    _bind_ip: &str,
    _port: u16,
    _proxy_url: &str,
) -> Result<(Box<dyn std::any::Any + Send>, String), TelemetryError> {
    Err(TelemetryError::Other(
        "--web: this build has no web viewer (cargo feature `web_viewer`); \
         use `rerun --connect` or `rerun --serve-web` from pip install rerun-sdk==0.36.3"
            .into(),
    ))
}

/// Percent-encode everything but ASCII letters and digits (as Rerun does
/// for the `url=` parameter of the web viewer).
fn percent_encode(s: &str) -> String {
    s.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn web_url_parameter_is_percent_encoded() {
        assert_eq!(
            percent_encode("rerun+http://127.0.0.1:9876/proxy"),
            "rerun%2Bhttp%3A%2F%2F127%2E0%2E0%2E1%3A9876%2Fproxy"
        );
    }
}
