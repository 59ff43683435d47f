//! The counted bounded channel to the logging thread: the flight side never
//! blocks on it (a full channel drops and counts), finishing waits bounded.

use super::Msg;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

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
    pub(crate) fn stats(&self) -> Stats {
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

    pub(crate) fn is_done(&self) -> bool {
        *self.done.lock().unwrap_or_else(|e| e.into_inner())
    }
}
