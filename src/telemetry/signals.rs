//! Ctrl-C and SIGTERM finalise every open recording before the process
//! exits: an `.rrd` gets its footer only when its stream is dropped, and a
//! default signal would kill the process before that.
//!
//! The first [`register`] installs handlers for SIGINT and SIGTERM (through
//! [`crate::os::signals`]) and starts a thread that waits for
//! them. On a signal the thread asks every registered recorder's logging
//! thread to flush and finalise, waits for each (bounded), and exits with
//! `128 + signal`, as a shell would report the default action.

use super::Shared;
use std::sync::{Arc, Mutex, Once};
use std::time::Duration;

static INSTALL: Once = Once::new();
static REGISTRY: Mutex<Vec<(u64, Arc<Shared>)>> = Mutex::new(Vec::new());
static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How long the handler waits for one recording to finalise.
const FINALISE_TIMEOUT: Duration = Duration::from_secs(10);

/// Finalise this recorder on SIGINT/SIGTERM. Returns the id for [`unregister`].
pub(crate) fn register(shared: Arc<Shared>) -> u64 {
    INSTALL.call_once(install);
    let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    REGISTRY
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push((id, shared));
    id
}

/// The recorder finished normally; forget it.
pub(crate) fn unregister(id: u64) {
    REGISTRY
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .retain(|(i, _)| *i != id);
}

fn install() {
    let spawned = crate::os::signals::spawn_on_terminate("coreg-signals", |sig| {
        let open: Vec<Arc<Shared>> = REGISTRY
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .drain(..)
            .map(|(_, s)| s)
            .collect();
        if !open.is_empty() {
            tracing::warn!(
                "coreg: signal {sig}: finalising {} recording(s)",
                open.len()
            );
        }
        for s in open {
            if !s.shutdown_and_wait(FINALISE_TIMEOUT) {
                tracing::warn!(
                    "coreg: a recording did not finalise within {} s",
                    FINALISE_TIMEOUT.as_secs()
                );
            }
        }
        std::process::exit(128 + sig);
    });
    if let Err(e) = spawned {
        tracing::warn!("telemetry: cannot install the Ctrl-C/SIGTERM handler ({e}); an interrupted recording will lack its footer");
    }
}
