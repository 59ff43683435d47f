//! Real-time pacing of the flight thread: sim time runs at `speed` times
//! wall time. Two ways to keep that schedule ([`Pacing`]):
//!
//! - [`Pacing::Sleep`] (the default) paces by sim-time debt: the thread
//!   sleeps until the wall instant at which the next control step is due
//!   (an absolute deadline, waking early only to serve a message), then
//!   steps the simulation until sim time has caught up with wall time x
//!   speed. A 1 kHz controller then costs what its steps cost; the price is
//!   the OS's wake-up latency (Linux: tens of microseconds of timer slack,
//!   more on a loaded machine), recorded as the lag of sim time behind the
//!   wall clock.
//! - [`Pacing::Spin`] gives every control step its own deadline: the thread
//!   sleeps until shortly before it and busy-waits the rest ([`SPIN`]), so
//!   steps start within microseconds of their deadlines, at the cost of
//!   about one core at 1 kHz (the spin is longer than the period).
//!
//! Recorded: the lag (both), the period error (wake-up minus deadline,
//! spin only) and the control-step execution time.

use std::time::{Duration, Instant};

/// Spin (busy-wait) this long before each deadline instead of sleeping.
pub const SPIN: Duration = Duration::from_micros(1200);
/// Falling further behind than this rebases the schedule (a stall, a
/// debugger, a slow machine) instead of racing to catch up.
pub const MAX_LAG_S: f64 = 0.25;
/// Samples kept for the percentiles (a ring).
pub const KEEP: usize = 20_000;

/// How the flight thread keeps to the wall clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Pacing {
    /// Sleep until the next step is due, then step until sim time has
    /// caught up with the wall clock (idle-cheap).
    #[default]
    Sleep,
    /// A deadline per control step, met by busy-waiting the last [`SPIN`]
    /// before it (about one core at 1 kHz).
    Spin,
}

/// Percentiles of a set of samples, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Percentiles {
    pub n: usize,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    /// From raw samples (any order).
    pub fn of(samples: &[f64]) -> Self {
        let mut s: Vec<f64> = samples.iter().copied().filter(|v| v.is_finite()).collect();
        if s.is_empty() {
            return Percentiles::default();
        }
        s.sort_by(|a, b| a.total_cmp(b));
        let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            n: s.len(),
            p50: at(0.5),
            p99: at(0.99),
            max: *s.last().unwrap_or(&0.0),
        }
    }
}

/// CPU time the whole process used over a span of wall time (the daemon's
/// CPU use for the benchmark figures): user and system time from
/// `getrusage(RUSAGE_SELF)`, which counts every thread (flight, link
/// readers and writers), and their sum as a fraction of one core.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct CpuUse {
    /// Wall time of the span, s.
    pub wall_s: f64,
    /// User CPU time, s.
    pub user_s: f64,
    /// System CPU time, s.
    pub sys_s: f64,
    /// (user + sys) / wall: 1.0 is one core fully busy.
    pub fraction_of_one_core: f64,
}

/// Process user and system CPU time so far, s (`None` if `getrusage`
/// fails, which it does not for `RUSAGE_SELF` on Linux).
pub fn process_cpu_times() -> Option<(f64, f64)> {
    crate::os::cpu::process_times()
}

/// The start of a span whose [`CpuUse`] is wanted.
#[derive(Clone, Copy, Debug)]
pub struct CpuClock {
    wall: Instant,
    user_s: f64,
    sys_s: f64,
}

impl CpuClock {
    /// Start now.
    pub fn start() -> Self {
        let (user_s, sys_s) = process_cpu_times().unwrap_or((0.0, 0.0));
        CpuClock {
            wall: Instant::now(),
            user_s,
            sys_s,
        }
    }

    /// CPU use from the start until now.
    pub fn elapsed(&self) -> CpuUse {
        let wall_s = self.wall.elapsed().as_secs_f64();
        let (user, sys) = process_cpu_times().unwrap_or((self.user_s, self.sys_s));
        let user_s = (user - self.user_s).max(0.0);
        let sys_s = (sys - self.sys_s).max(0.0);
        CpuUse {
            wall_s,
            user_s,
            sys_s,
            fraction_of_one_core: if wall_s > 0.0 {
                (user_s + sys_s) / wall_s
            } else {
                0.0
            },
        }
    }
}

/// A ring of the last [`KEEP`] samples.
#[derive(Clone, Debug, Default)]
pub struct Ring {
    v: Vec<f64>,
    next: usize,
}

impl Ring {
    /// Add one sample.
    pub fn push(&mut self, x: f64) {
        if self.v.len() < KEEP {
            self.v.push(x);
        } else {
            self.v[self.next] = x;
            self.next = (self.next + 1) % KEEP;
        }
    }
    /// The samples kept.
    pub fn samples(&self) -> &[f64] {
        &self.v
    }
}

/// The wall schedule of sim time.
#[derive(Clone, Debug)]
pub struct Pacer {
    speed: f64,
    wall0: Instant,
    sim0: f64,
    /// Wake-up minus deadline, s, per control instant (spin pacing).
    pub period_error: Ring,
    /// Sim time behind wall time x speed when the thread set out to step,
    /// sim s, per wake-up.
    pub lag: Ring,
    /// Times the thread woke up and stepped.
    pub wakes: u64,
    /// Times the schedule was rebased because the thread fell behind.
    pub rebases: u64,
}

impl Pacer {
    /// Sim time `sim0` is now.
    pub fn new(speed: f64, sim0: f64) -> Self {
        Pacer {
            speed,
            wall0: Instant::now(),
            sim0,
            period_error: Ring::default(),
            lag: Ring::default(),
            wakes: 0,
            rebases: 0,
        }
    }

    /// The speed factor.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The wall instant at which sim time `t` is due.
    pub fn deadline(&self, t: f64) -> Instant {
        let dt = ((t - self.sim0) / self.speed).max(0.0);
        self.wall0 + Duration::from_secs_f64(dt.min(1e9))
    }

    /// The sim time the wall clock says it is now.
    pub fn sim_now(&self) -> f64 {
        self.sim0 + self.wall0.elapsed().as_secs_f64() * self.speed
    }

    /// Sleep pacing: the simulation stands at sim time `t`; if the wall
    /// clock says `t` is due, record the lag (rebase when further behind
    /// than [`MAX_LAG_S`] of wall time) and return true: step until
    /// [`Pacer::caught_up`].
    pub fn due(&mut self, t: f64) -> bool {
        let lag = self.sim_now() - t;
        if lag < 0.0 {
            return false;
        }
        self.wakes += 1;
        self.lag.push(lag);
        if lag > MAX_LAG_S * self.speed {
            self.wall0 = Instant::now();
            self.sim0 = t;
            self.rebases += 1;
        }
        true
    }

    /// Sleep pacing: sim time `t` is ahead of the wall clock (the next step
    /// is not due yet).
    pub fn caught_up(&self, t: f64) -> bool {
        t > self.sim_now()
    }

    /// Spin pacing: record the wake-up for the instant due at sim time `t`;
    /// rebase when too far behind.
    pub fn woke(&mut self, t: f64) {
        let now = Instant::now();
        let d = self.deadline(t);
        let err = if now >= d {
            (now - d).as_secs_f64()
        } else {
            -(d - now).as_secs_f64()
        };
        self.period_error.push(err);
        self.lag.push(err * self.speed);
        self.wakes += 1;
        if err > MAX_LAG_S {
            self.wall0 = now;
            self.sim0 = t;
            self.rebases += 1;
        }
    }
}

/// Busy-wait until `deadline` (the last [`SPIN`] before it).
pub fn spin_until(deadline: Instant) {
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_samples() {
        let v: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        let p = Percentiles::of(&v);
        assert_eq!((p.n, p.p50, p.p99, p.max), (101, 50.0, 99.0, 100.0));
        assert_eq!(Percentiles::of(&[]), Percentiles::default());
        // Only non-finite samples: empty, not a panic.
        assert_eq!(Percentiles::of(&[f64::NAN]), Percentiles::default());
    }

    #[test]
    fn cpu_use_counts_a_busy_loop() {
        let clock = CpuClock::start();
        let t = Instant::now();
        let mut x = 0u64;
        while t.elapsed() < Duration::from_millis(50) {
            x = std::hint::black_box(x.wrapping_add(1));
        }
        let c = clock.elapsed();
        // getrusage has a tick granularity; the suite runs tests in
        // parallel, so only the sums are checked, not the fraction.
        assert!(c.wall_s >= 0.05, "{c:?}");
        assert!(c.user_s + c.sys_s > 0.0, "{c:?}");
        assert!(c.user_s >= 0.0 && c.sys_s >= 0.0);
        assert!(
            (c.fraction_of_one_core - (c.user_s + c.sys_s) / c.wall_s).abs() < 1e-12,
            "{c:?}"
        );
    }

    #[test]
    fn pacer_deadlines_scale_with_speed() {
        let p = Pacer::new(10.0, 5.0);
        let d = p.deadline(6.0) - p.deadline(5.0);
        assert!((d.as_secs_f64() - 0.1).abs() < 1e-9);
    }

    #[test]
    fn sleep_pacing_is_due_once_the_wall_clock_reaches_sim_time() {
        let mut p = Pacer::new(1.0, 0.0);
        // Sim time a second ahead of the wall clock: not due, nothing recorded.
        assert!(!p.due(1.0));
        assert!(p.caught_up(1.0));
        assert_eq!((p.wakes, p.lag.samples().len()), (0, 0));
        // Sim time behind the wall clock: due, lag recorded (non-negative).
        std::thread::sleep(Duration::from_millis(2));
        assert!(p.due(0.0));
        assert!(!p.caught_up(0.0));
        assert_eq!(p.wakes, 1);
        assert!(p.lag.samples()[0] >= 0.002, "{:?}", p.lag.samples());
        assert_eq!(p.rebases, 0);
    }

    #[test]
    fn sleep_pacing_rebases_after_a_stall() {
        let mut p = Pacer::new(2.0, 0.0);
        std::thread::sleep(Duration::from_millis(300));
        // 0.6 s of sim time behind at speed 2 is 0.3 s of wall: rebase.
        assert!(p.due(0.0));
        assert_eq!(p.rebases, 1);
        // The schedule now starts at sim 0 from now: not behind any more.
        assert!(p.sim_now() < 0.1);
    }

    #[test]
    fn spinning_keeps_a_1khz_schedule_without_drift() {
        // Timing figures depend on the machine's load (the suite runs tests
        // in parallel), so assert what must hold regardless: never early,
        // and deadlines are absolute, so lateness does not accumulate.
        let start = Instant::now();
        let mut p = Pacer::new(1.0, 0.0);
        for k in 1..=200 {
            let t = k as f64 * 1e-3;
            let d = p.deadline(t);
            if let Some(sleep) = d.checked_duration_since(Instant::now() + SPIN) {
                std::thread::sleep(sleep);
            }
            spin_until(d);
            p.woke(t);
        }
        let total = start.elapsed().as_secs_f64();
        let e = Percentiles::of(p.period_error.samples());
        assert!(
            p.period_error.samples().iter().all(|&x| x >= 0.0),
            "woke early"
        );
        if p.rebases == 0 {
            assert!(
                total < 0.2 + e.max + 0.01,
                "drift: {total} s for 0.2 s, {e:?}"
            );
        }
    }
}
