//! Ctrl-C (SIGINT) and SIGTERM, handled in one place with `signal-hook`,
//! and SIGPIPE's default action restored for a command-line tool.
//!
//! Two uses: `coreg serve` polls a stop flag ([`stop_on_terminate`]) so that
//! it can stop the daemon and print its statistics; the telemetry recorder
//! waits on a thread ([`spawn_on_terminate`]) to finalise open recordings
//! before the process exits. `signal-hook` chains handlers, so both may be
//! installed at once and each sees the signal.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The signals that ask the process to stop.
pub const TERMINATE: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// Set `flag` when SIGINT or SIGTERM arrives (the handler only stores to the
/// atomic). Errors name the signal that could not be hooked.
pub fn stop_on_terminate(flag: Arc<AtomicBool>) -> std::io::Result<()> {
    for sig in TERMINATE {
        signal_hook::flag::register(sig, Arc::clone(&flag)).map_err(|e| {
            std::io::Error::new(
                e.kind(),
                format!("installing the signal {sig} handler: {e}"),
            )
        })?;
    }
    Ok(())
}

/// Run `on_signal(sig)` on a thread named `name` when SIGINT or SIGTERM
/// first arrives (ordinary code, not a signal handler: it may lock, log and
/// exit).
pub fn spawn_on_terminate(
    name: &str,
    on_signal: impl FnOnce(i32) + Send + 'static,
) -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new(TERMINATE)?;
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                on_signal(sig);
            }
        })?;
    Ok(())
}

/// Give SIGPIPE its default action (terminate quietly). Rust ignores
/// SIGPIPE, which turns `coreg ... | head` into a panic on the next print; a
/// command-line tool should just stop. `signal-hook` cannot do this: it
/// installs handlers and emulates defaults from inside one, but has no call
/// that resets a disposition to `SIG_DFL`, so this one call is `libc`.
///
/// Call once at start-up, before any thread exists.
pub fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: resets one signal's disposition; called before threads start.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
