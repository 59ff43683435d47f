//! The engine-side observer of one flight: per-stream decimation and the
//! batching of snapshots into the channel.

use super::*;
use crate::control::physical::HoverFeedforward;
use crate::model::rotors::propulsion_power;
use crate::model::VehicleParams;
use crate::sim::{Hold, Observer, Sample};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
        let x = t * self.rate + 1e-6;
        // `floor(x) >= next` exactly when `x >= next` (an integer): most
        // samples (every 1 ms grid point, on the flight thread) stop here.
        if x < self.next as f64 {
            return false;
        }
        let k = x.floor() as i64;
        if k >= self.next {
            self.next = k + 1;
            true
        } else {
            false
        }
    }
}

pub(crate) const SNAPSHOT_BATCH: usize = 256;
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
    pub(crate) metrics: RunningMetrics,
    /// Wait this long for room in a full channel before dropping (offline
    /// flights, e.g. experiments); `None`: drop at once (live flights).
    backpressure: Option<Duration>,
    /// Snapshots not yet handed over ([`SNAPSHOT_BATCH`], [`SNAPSHOT_BATCH_AGE`]).
    pub(crate) pending: Vec<Snapshot>,
    /// When the first of `pending` was taken.
    pending_since: Option<Instant>,
}

impl FlightFeed {
    pub(crate) fn new(
        shared: Arc<Shared>,
        flight: u32,
        vehicle: VehicleParams,
        rates: &Rates,
    ) -> Self {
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
