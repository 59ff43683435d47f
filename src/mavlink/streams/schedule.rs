//! The stream schedule of one link: which streams are due at a sim time,
//! capped in wall time, and when the next one will be.

use super::{default_rate, stream_of, LinkMode, Stream, MAX_WALL_RATE_HZ, MIN_INTERVAL_S, RATES};

/// The stream schedule of one link: per stream an interval in sim seconds
/// (None = off), the sim time it is next due and when it last left (wall).
#[derive(Clone, Debug)]
pub struct Schedule {
    entries: Vec<Entry>,
}

#[derive(Clone, Debug)]
struct Entry {
    stream: Stream,
    interval: Option<f64>,
    /// Set by SET_MESSAGE_INTERVAL: the wall cap is the asked rate itself.
    requested: bool,
    next_sim: f64,
    last_wall: f64,
}

impl Entry {
    /// Shortest wall time between two sends, s: the asked rate for a
    /// SET_MESSAGE_INTERVAL stream, else [`MAX_WALL_RATE_HZ`], with 10 %
    /// slack so that a stream at exactly the cap does not slip a tick.
    fn wall_gap(&self, interval: f64) -> f64 {
        let cap_hz = if self.requested {
            1.0 / interval
        } else {
            MAX_WALL_RATE_HZ
        };
        0.9 / cap_hz
    }
}

impl Schedule {
    /// PX4's default rates for `mode`.
    pub fn new(mode: LinkMode) -> Self {
        Schedule {
            entries: RATES
                .iter()
                .map(|r| {
                    let hz = default_rate(r.0, mode);
                    Entry {
                        stream: r.0,
                        interval: (hz > 0.0).then(|| 1.0 / hz),
                        requested: false,
                        next_sim: 0.0,
                        last_wall: f64::NEG_INFINITY,
                    }
                })
                .collect(),
        }
    }

    /// SET_MESSAGE_INTERVAL: `interval_us` 0 = default rate, -1 = off, else
    /// the interval. Returns false for a message this vehicle does not stream.
    pub fn set_interval(&mut self, msg_id: u32, interval_us: f32, mode: LinkMode) -> bool {
        let Some(stream) = stream_of(msg_id) else {
            return false;
        };
        if !interval_us.is_finite() {
            return false;
        }
        let Some(e) = self.entries.iter_mut().find(|e| e.stream == stream) else {
            return false;
        };
        e.requested = interval_us > 0.0;
        e.interval = if interval_us == 0.0 {
            let hz = default_rate(stream, mode);
            (hz > 0.0).then(|| 1.0 / hz)
        } else if interval_us < 0.0 {
            // HEARTBEAT cannot be switched off: clients depend on it.
            (stream == Stream::Heartbeat).then_some(1.0)
        } else {
            Some((interval_us as f64 * 1e-6).max(MIN_INTERVAL_S))
        };
        e.next_sim = 0.0;
        true
    }

    /// Current interval of a message, µs (-1 off, 0 not streamed), as
    /// MESSAGE_INTERVAL reports it.
    pub fn interval_us(&self, msg_id: u32) -> i32 {
        match stream_of(msg_id).and_then(|s| self.entries.iter().find(|e| e.stream == s)) {
            Some(Entry {
                interval: Some(i), ..
            }) => (i * 1e6).round() as i32,
            Some(_) => -1,
            None => 0,
        }
    }

    /// The earliest wall time (seconds, the clock of [`Self::due`]) at which
    /// a stream becomes due while sim time stays at `t_sim`: a stream due in
    /// sim time but held back by its wall cap, or HEARTBEAT's wall second.
    /// Streams not yet due in sim time only become due when sim time moves,
    /// that is after the next control step, so they do not count here. The
    /// flight loop sleeps until this instant (or the next control step, or
    /// a message) instead of polling.
    pub fn next_due(&self, t_sim: f64) -> Option<f64> {
        self.entries
            .iter()
            .filter_map(|e| {
                let interval = e.interval?;
                let capped = (t_sim >= e.next_sim).then_some(e.last_wall + e.wall_gap(interval));
                let heartbeat = (e.stream == Stream::Heartbeat).then_some(e.last_wall + 1.0);
                match (capped, heartbeat) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            })
            .min_by(f64::total_cmp)
    }

    /// The streams due at sim time `t_sim` and wall time `t_wall` (seconds):
    /// due in sim time and not faster than [`MAX_WALL_RATE_HZ`] in wall time;
    /// HEARTBEAT also whenever a wall second has passed.
    pub fn due(&mut self, t_sim: f64, t_wall: f64) -> Vec<Stream> {
        let mut out = Vec::new();
        for e in &mut self.entries {
            let Some(interval) = e.interval else {
                continue;
            };
            let wall_ok = t_wall - e.last_wall >= e.wall_gap(interval);
            let sim_due = t_sim >= e.next_sim;
            let heartbeat_overdue = e.stream == Stream::Heartbeat && t_wall - e.last_wall >= 1.0;
            if (sim_due && wall_ok) || heartbeat_overdue {
                out.push(e.stream);
                e.last_wall = t_wall;
                // Keep the cadence, but never schedule into the past (after a
                // pause or when capped by the wall rate).
                e.next_sim = if sim_due {
                    (e.next_sim + interval).max(t_sim)
                } else {
                    t_sim + interval
                };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_rates_and_intervals() {
        let mut s = Schedule::new(LinkMode::Onboard);
        // 10 s of sim time at 1 kHz ticks, wall time 10x faster than sim
        // would be needed to see the wall cap; here wall = sim.
        let mut counts = std::collections::HashMap::new();
        for i in 0..10_000 {
            let t = i as f64 * 1e-3;
            for st in s.due(t, t) {
                *counts.entry(format!("{st:?}")).or_insert(0) += 1;
            }
        }
        assert_eq!(counts["Heartbeat"], 10);
        assert_eq!(counts["SysStatus"], 50);
        // 50 Hz GLOBAL_POSITION_INT is exactly at the wall cap.
        assert!((495..=500).contains(&counts["GlobalPositionInt"]));
        assert!(s.set_interval(33, 1e6, LinkMode::Onboard));
        assert_eq!(s.interval_us(33), 1_000_000);
        assert!(s.set_interval(33, -1.0, LinkMode::Onboard));
        assert_eq!(s.interval_us(33), -1);
        assert!(!s.set_interval(9999, 1e6, LinkMode::Onboard));
        // Heartbeat cannot be stopped.
        assert!(s.set_interval(0, -1.0, LinkMode::Onboard));
        assert_eq!(s.interval_us(0), 1_000_000);
    }

    #[test]
    fn next_due_is_the_first_wall_instant_a_stream_is_sent_again() {
        let mut s = Schedule::new(LinkMode::Normal);
        // Everything leaves at the first pass.
        assert!(s.due(0.0, 0.0).len() > 5);
        // Sim time has not moved: only the heartbeat's wall second remains.
        assert_eq!(s.next_due(0.0), Some(1.0));
        // A 50 ms hold later the 50 Hz streams are due twice over in sim
        // time; after one send each, the wall cap holds the second back.
        let t = 0.05;
        assert!(s.due(t, t).contains(&Stream::Attitude));
        let next = s.next_due(t).unwrap();
        assert!(
            (next - (t + 0.9 / MAX_WALL_RATE_HZ)).abs() < 1e-12,
            "{next}"
        );
        // Nothing is due before that instant, and ATTITUDE is at it.
        assert!(s.due(t, next - 1e-6).is_empty());
        assert!(s.due(t, next).contains(&Stream::Attitude));
        // A stream asked faster than the holds keeps its own wall gap.
        let mut s = Schedule::new(LinkMode::Normal);
        assert!(s.set_interval(30, 5000.0, LinkMode::Normal));
        s.due(0.1, 0.1);
        let next = s.next_due(0.1).unwrap();
        assert!((next - (0.1 + 0.9 * 0.005)).abs() < 1e-12, "{next}");
    }

    #[test]
    fn setpoint_streams_have_px4_sitl_intervals_and_take_set_message_interval() {
        // PX4 mavlink_main.cpp: normal mode POSITION_TARGET_GLOBAL_INT and
        // NAV_CONTROLLER_OUTPUT 1 Hz; px4-rc.mavlink raises
        // POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET to 50 Hz on the GCS
        // link; onboard mode 10 Hz for all four.
        let normal = Schedule::new(LinkMode::Normal);
        let onboard = Schedule::new(LinkMode::Onboard);
        for (id, us) in [(85, 20_000), (83, 20_000), (87, 1_000_000), (62, 1_000_000)] {
            assert_eq!(normal.interval_us(id), us, "normal {id}");
            assert_eq!(onboard.interval_us(id), 100_000, "onboard {id}");
        }
        let mut s = normal;
        assert!(s.set_interval(87, 200_000.0, LinkMode::Normal));
        assert_eq!(s.interval_us(87), 200_000);
        assert!(s.set_interval(62, -1.0, LinkMode::Normal));
        assert_eq!(s.interval_us(62), -1);
        assert!(s.set_interval(62, 0.0, LinkMode::Normal));
        assert_eq!(s.interval_us(62), 1_000_000);
    }

    #[test]
    fn heartbeat_leaves_every_wall_second_even_when_sim_stalls() {
        let mut s = Schedule::new(LinkMode::Normal);
        let mut n = 0;
        for i in 0..300 {
            let wall = i as f64 * 0.01;
            n += s
                .due(0.0, wall)
                .iter()
                .filter(|x| **x == Stream::Heartbeat)
                .count();
        }
        assert!((3..=4).contains(&n), "{n}");
    }
}
