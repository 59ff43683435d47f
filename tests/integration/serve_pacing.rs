//! `coreg serve`'s pacing at 1x on loopback: with sleep pacing (the
//! default) sim time keeps to the wall clock, the streams still go out at
//! their sim-time rates, and the run's figures report the lag; with spin
//! pacing each step has a deadline and its error is reported. Timing
//! bounds are loose: the suite runs tests in parallel on a shared machine.

use coreg::daemon::pacing::Pacing;
use coreg::daemon::{self, ServeConfig};
use coreg::mavlink::dialect::MavMessage;
use coreg::mavlink::link::{decode_datagram, Inbound, LinkCounters};
use coreg::model::Params;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// (wall s since start, message) of everything the ground socket hears for
/// `wall` seconds from a 1x daemon with `pacing`; and the run's figures.
fn listen(pacing: Pacing, wall: f64) -> (Vec<(f64, MavMessage)>, daemon::FlightStats, f64) {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("udp");
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .expect("timeout");
    let port = sock.local_addr().expect("addr").port();
    let mut cfg = ServeConfig::loopback(Params::hummingbird(), port, 1);
    cfg.speed = 1.0;
    cfg.pacing = pacing;
    let start = Instant::now();
    let d = daemon::spawn(cfg).expect("daemon starts");
    let counters = LinkCounters::default();
    let mut heard = Vec::new();
    let mut buf = [0u8; 65536];
    while start.elapsed().as_secs_f64() < wall {
        if let Ok((n, _)) = sock.recv_from(&mut buf) {
            let at = start.elapsed().as_secs_f64();
            for m in decode_datagram(0, &buf[..n], &counters) {
                if let Inbound::Msg { msg, .. } = m {
                    heard.push((at, msg));
                }
            }
        }
    }
    let stats = d.stop();
    (heard, stats, start.elapsed().as_secs_f64())
}

#[test]
fn sleep_pacing_keeps_sim_time_to_the_wall_clock_and_streams_to_sim_time() {
    let (heard, stats, wall) = listen(Pacing::Sleep, 3.0);
    // GLOBAL_POSITION_INT carries sim time (time_boot_ms).
    let pos: Vec<(f64, f64)> = heard
        .iter()
        .filter_map(|(at, m)| match m {
            MavMessage::GLOBAL_POSITION_INT(p) => Some((*at, p.time_boot_ms as f64 * 1e-3)),
            _ => None,
        })
        .collect();
    assert!(
        pos.len() > 50,
        "only {} GLOBAL_POSITION_INT in 3 s",
        pos.len()
    );
    let (w0, s0) = pos[0];
    let (w1, s1) = pos[pos.len() - 1];
    if stats.rebases == 0 {
        // Sim time advanced with the wall clock (1x) between the first and
        // the last message: neither ahead nor behind by more than a bound.
        let (dw, ds) = (w1 - w0, s1 - s0);
        assert!(
            (ds - dw).abs() < 0.15 + 0.05 * dw,
            "sim advanced {ds:.3} s in {dw:.3} wall s"
        );
    }
    // 50 Hz in sim time: consecutive messages 20 ms of sim time apart (the
    // idle controller's 20 ms holds), not bunched by the pacing.
    let mut gaps: Vec<f64> = pos.windows(2).map(|w| w[1].1 - w[0].1).collect();
    gaps.sort_by(f64::total_cmp);
    let median = gaps[gaps.len() / 2];
    assert!((median - 0.02).abs() < 1e-3, "median sim gap {median} s");
    // HEARTBEAT at 1 Hz.
    let beats = heard
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)))
        .count();
    assert!((2..=5).contains(&beats), "{beats} heartbeats in 3 s");

    // The run's figures: lag measured, no per-step deadlines.
    assert_eq!(stats.pacing, Some(Pacing::Sleep));
    assert_eq!(
        stats.period_error.n, 0,
        "sleep pacing has no per-step deadlines"
    );
    let lag = stats.lag;
    assert!(lag.n > 0 && stats.wakes as usize >= lag.n.min(20_000));
    assert!(stats.steps >= stats.wakes, "{stats:?}");
    assert!(
        0.0 <= lag.p50 && lag.p50 <= lag.p99 && lag.p99 <= lag.max,
        "{lag:?}"
    );
    assert!(lag.p50 < 0.05, "median lag {} s", lag.p50);
    if stats.rebases == 0 {
        assert!(
            stats.sim_time > 0.8 * wall - 0.3 && stats.sim_time < wall + 0.05,
            "sim {} s after {wall} wall s",
            stats.sim_time
        );
    }
    assert!(stats.cpu.wall_s > 0.0 && stats.cpu.fraction_of_one_core >= 0.0);
    // Between the idle 20 ms holds little is due: HEARTBEAT's wall second,
    // and a 50 Hz stream whose sim-time slot rounds to just before the hold
    // is sent again once its wall cap has passed (about 35 such wake-ups in
    // 3 s here). The thread does not poll: a 5 ms poll wakes about 450 times.
    assert!(
        stats.service_wakes <= 90,
        "{} wake-ups for the streams alone in {wall:.1} s",
        stats.service_wakes
    );
}

#[test]
fn spin_pacing_reports_a_period_error_per_step() {
    let (_, stats, wall) = listen(Pacing::Spin, 0.6);
    assert_eq!(stats.pacing, Some(Pacing::Spin));
    assert!(stats.period_error.n > 0);
    assert_eq!(stats.period_error.n as u64, stats.steps.min(20_000));
    // Never early: a deadline is waited for to the end.
    assert!(stats.period_error.p50 >= 0.0, "{:?}", stats.period_error);
    assert_eq!(stats.lag.n, stats.period_error.n);
    if stats.rebases == 0 {
        assert!(
            stats.sim_time < wall + 0.05,
            "{} s in {wall} s",
            stats.sim_time
        );
    }
}
