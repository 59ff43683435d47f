//! Telemetry tests: fly through the logger, decode the recording back and
//! compare with the flight record; the producer never blocks.

use super::feed::SNAPSHOT_BATCH;
use super::*;
use crate::guidance::mission::Mission;
use crate::model::Params;
use crate::sim::{Observer, Sample};
use std::sync::atomic::{AtomicU32, AtomicU64};
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::control::coregulated::CoRegulated;
use crate::control::gains::GainSourceKind;
use crate::guidance::timed::TimedWaypoints;
use crate::model::PhysState;
use crate::sim::{Engine, EngineConfig, FlightRecord};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeMap;
use std::path::Path;

const MISSION: &str = r#"
name = "two_legs"
description = "test"
start = [0.0, 0.0, 0.0]
leg_time = 0.6

[[waypoint]]
position = [0.5, 0.2, 0.4]

[[waypoint]]
position = [0.3, -0.2, 0.6]
"#;

pub(crate) fn mission() -> Mission {
    Mission::from_toml_str(MISSION, Path::new("test.toml")).expect("test mission parses")
}

/// Fly `t_stop` seconds of the test mission with co-regulation (so the
/// sampling rate varies), reporting to `obs`.
fn fly(obs: &mut dyn Observer, t_stop: f64) -> FlightRecord {
    let params = Params::hummingbird();
    let m = mission();
    let cyber = params
        .cyber
        .as_ref()
        .expect("hummingbird has cyber parameters");
    let mut controller = CoRegulated::new(&params, cyber, 50.0, GainSourceKind::Dare)
        .expect("coreg controller builds");
    let mut reference = TimedWaypoints::new(&m, None);
    let cfg = EngineConfig {
        t_stop,
        ..EngineConfig::default()
    };
    let mut engine = Engine::new(&params.vehicle, cfg).with_observer(obs);
    let x0 = PhysState::zeros();
    engine.run(&mut controller, &mut reference, x0)
}

fn info() -> FlightInfo {
    let params = Params::hummingbird();
    FlightInfo::new(
        "Co-Reg @ 50 Hz",
        &mission(),
        &params,
        serde_json::json!({"controller": "coreg"}),
    )
}

/// Every time-stamped row of a `Scalars` entity, by `sim_time` (seconds).
pub(crate) fn scalar_rows(msgs: &[LogMsg], entity: &str) -> Vec<(f64, Vec<f64>)> {
    series::<rerun::components::Scalar>(
        msgs,
        entity,
        rerun::Scalars::descriptor_scalars().component,
    )
    .into_iter()
    .map(|(t, v)| (t, v.iter().map(|s| s.0 .0).collect()))
    .collect()
}

/// Every time-stamped value of one component of one entity, by `sim_time`
/// (seconds), decoded from the chunks.
pub(crate) fn series<C: rerun::Component + Clone>(
    msgs: &[LogMsg],
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Vec<(f64, Vec<C>)> {
    let timeline = rerun::TimelineName::from("sim_time");
    let mut out = Vec::new();
    for msg in msgs {
        let LogMsg::ArrowMsg(_, arrow) = msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).expect("chunk decodes");
        if chunk.entity_path().to_string() != entity || chunk.is_static() {
            continue;
        }
        let times = chunk
            .iter_component_indices(timeline, component)
            .map(|(t, _)| t.as_i64() as f64 * 1e-9);
        let values = chunk.iter_component::<C>(component);
        for (t, batch) in times.zip(values) {
            out.push((t, batch.to_vec()));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

pub(crate) fn entities(msgs: &[LogMsg]) -> std::collections::BTreeSet<String> {
    msgs.iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(_, a) => Chunk::from_arrow_msg(a)
                .ok()
                .map(|c| c.entity_path().to_string()),
            _ => None,
        })
        .collect()
}

pub(crate) fn decode_file(path: &Path) -> Vec<LogMsg> {
    let r = std::io::BufReader::new(std::fs::File::open(path).expect("rrd exists"));
    DecoderApp::decode_lazy(r)
        .map(|m| m.expect("message decodes"))
        .collect()
}

/// Samples by time in whole milliseconds (the engine's 1 ms grid).
pub(crate) fn by_ms(samples: &[Sample]) -> BTreeMap<i64, &Sample> {
    samples
        .iter()
        .map(|s| ((s.t * 1e3).round() as i64, s))
        .collect()
}

/// Number of samples a `rate` stream logs over a flight ending at `t_end`
/// on a 1 ms grid: the first sample of each `1/rate` bucket, plus the final
/// sample when it is not itself the first of a bucket.
fn expected_count(rate: f64, t_end: f64) -> usize {
    let buckets = (t_end * rate + 1e-6).floor() as usize + 1;
    let on_edge = ((t_end * rate).round() - t_end * rate).abs() < 1e-6;
    buckets + usize::from(!on_edge)
}

#[test]
fn expected_count_cases() {
    assert_eq!(expected_count(10.0, 1.0), 11);
    assert_eq!(expected_count(10.0, 1.05), 12);
    assert_eq!(expected_count(50.0, 1.05), 54);
}

#[test]
fn decimator_keeps_the_first_sample_of_each_bucket() {
    let mut d = Decimator::new(50.0);
    let kept: Vec<usize> = (0..=1000).filter(|&i| d.due(i as f64 * 1e-3)).collect();
    assert_eq!(kept, (0..=50).map(|k| k * 20).collect::<Vec<_>>());
    let mut off = Decimator::new(0.0);
    assert!(!(0..100).any(|i| off.due(i as f64 * 1e-3)));
    let mut all = Decimator::new(f64::INFINITY);
    assert!((0..100).all(|i| all.due(i as f64 * 1e-3)));
}

/// Flies a short co-regulated mission through `start_for_flight` into a
/// temporary `.rrd`, decodes it and checks it against the flight record.
#[test]
fn flight_recording_reads_back() {
    let dir = std::env::temp_dir().join(format!("coreg-telemetry-{}", std::process::id()));
    let path = dir.join("flight.rrd");
    let args = TelemetryArgs {
        rrd: Some(path.clone()),
        ..TelemetryArgs::default()
    };
    let mut logger = start_for_flight(&args, "test flight", None, &info())
        .expect("telemetry starts")
        .expect("a file sink is on");
    let t_stop = 1.05;
    let record = fly(&mut logger, t_stop);
    assert!(record.outcome.completed(), "{:?}", record.outcome);
    let (feed, stats) = logger.finish().expect("telemetry finishes");
    assert_eq!(feed.dropped, 0);
    assert_eq!(stats.dropped, 0);
    assert_eq!(stats.log_errors, 0);

    let msgs = decode_file(&path);
    let names = entities(&msgs);
    for e in [
        "/world/vehicle",
        "/world/vehicle/body/arms",
        "/world/vehicle/body/rotors",
        "/world/trail",
        "/world/path/0000",
        "/world/mission/waypoints",
        "/world/mission/plan",
        "/world/reference",
        "/state/position",
        "/state/velocity",
        "/state/attitude",
        "/control/input",
        "/control/thrust",
        "/control/thrust/limits",
        "/cyber/rate_hz",
        "/cyber/rate_ref_hz",
        "/cyber/u_c",
        "/cyber/exec_time_us",
        "/power/total_w",
        "/events",
        "/info",
    ] {
        assert!(names.contains(e), "missing entity {e}; have {names:?}");
    }

    let last = record.samples.last().expect("samples");
    assert!((last.t - t_stop).abs() < 1e-12);
    let by_time = by_ms(&record.samples);

    // The path: one piece (200 points > 12), as many points as the 10 Hz
    // decimation implies, ending at the final position.
    let strips = series::<rerun::components::LineStrip3D>(
        &msgs,
        "/world/path/0000",
        rerun::LineStrips3D::descriptor_strips().component,
    );
    let final_strip = &strips.last().expect("path logged").1[0].0;
    assert_eq!(final_strip.len(), expected_count(10.0, t_stop));
    let p = final_strip.last().expect("points");
    for i in 0..3 {
        assert!(
            (p.0[i] as f64 - last.state[i]).abs() < 1e-6,
            "path end {p:?} vs {:?}",
            last.state
        );
    }

    // The last logged vehicle translation equals the final sample position.
    let tr = series::<rerun::components::Translation3D>(
        &msgs,
        "/world/vehicle",
        rerun::Transform3D::descriptor_translation().component,
    );
    assert_eq!(tr.len(), expected_count(30.0, t_stop));
    let (t_last, v) = tr.last().expect("pose logged");
    assert!((t_last - t_stop).abs() < 1e-9);
    for i in 0..3 {
        assert!((v[0].0 .0[i] as f64 - last.state[i]).abs() < 1e-6);
    }

    // The sampling-rate series equals the samples' rate at the decimated times.
    let rate = series::<rerun::components::Scalar>(
        &msgs,
        "/cyber/rate_hz",
        rerun::Scalars::descriptor_scalars().component,
    );
    assert_eq!(rate.len(), expected_count(50.0, t_stop));
    let mut distinct = std::collections::BTreeSet::new();
    for (t, v) in &rate {
        let s = by_time[&((t * 1e3).round() as i64)];
        assert!((s.t - t).abs() < 1e-9);
        assert_eq!(v[0].0 .0, s.rate_hz, "rate at t = {t}");
        distinct.insert(s.rate_hz.to_bits());
    }
    assert!(distinct.len() > 1, "co-regulation should vary the rate");

    // Grouped series: one row of `state/position` holds x, y, z and the
    // reference's x, y, z of the same sample, in that order.
    let position = series::<rerun::components::Scalar>(
        &msgs,
        "/state/position",
        rerun::Scalars::descriptor_scalars().component,
    );
    assert_eq!(position.len(), expected_count(50.0, t_stop));
    for (t, v) in &position {
        let s = by_time[&((t * 1e3).round() as i64)];
        let r = s.reference.position;
        let want = [s.state[0], s.state[1], s.state[2], r[0], r[1], r[2]];
        let got: Vec<f64> = v.iter().map(|x| x.0 .0).collect();
        assert_eq!(got, want, "position row at t = {t}");
    }

    // The running metrics logged last equal the offline metrics of the
    // flight: the same trapezoidal sums over every sample, in the same
    // order, divided by the last grid time instead of `t_end` (equal here:
    // the engine snaps the end to the stop time, 1050 * 1e-3 rounds to it),
    // so only rounding of that division separates them: 1e-12 relative.
    let params = Params::hummingbird();
    let cfg = crate::metrics::MetricConfig {
        rate_max: params.cyber.as_ref().map(|c| c.rate_max).unwrap_or(1000.0),
        ..Default::default()
    };
    let offline = crate::metrics::compute(&record, &params.vehicle, &cfg);
    let comp = rerun::Scalars::descriptor_scalars().component;
    for (name, want) in [("cse", offline.cse), ("te", offline.te), ("cr", offline.cr)] {
        let got = series::<rerun::components::Scalar>(&msgs, &format!("/metrics/{name}"), comp);
        assert_eq!(got.len(), expected_count(50.0, t_stop), "metrics/{name}");
        let (t, v) = got.last().expect("metric logged");
        assert!((t - t_stop).abs() < 1e-9);
        let v = v[0].0 .0;
        assert!(want > 0.0 && want.is_finite(), "{name} = {want}");
        assert!(
            (v - want).abs() <= 1e-12 * want.abs(),
            "running {name} {v} vs offline {want}"
        );
        // Running values start at 0 and stay finite.
        assert_eq!(got[0].1[0].0 .0, 0.0);
        assert!(got.iter().all(|(_, v)| v[0].0 .0.is_finite()));
    }
    // Plot times: every 20 ms and the end.
    let times: Vec<i64> = rate.iter().map(|(t, _)| (t * 1e3).round() as i64).collect();
    let mut want: Vec<i64> = (0..=52).map(|k| k * 20).collect();
    want.push(1050);
    assert_eq!(times, want);
    // Best-effort cleanup of a scratch path (absent is fine).
    let _ = std::fs::remove_dir_all(&dir);
}

/// With nothing draining the channel, `on_sample` never blocks: the first
/// `queue` messages (batches of snapshots, events) go in and every later one
/// is dropped and counted.
#[test]
fn full_channel_drops_instead_of_blocking() {
    let queue = 16;
    let (tx, rx) = sync_channel(queue);
    let shared = Arc::new(Shared {
        tx,
        sent: AtomicU64::new(0),
        dropped: AtomicU64::new(0),
        logged: AtomicU64::new(0),
        log_errors: AtomicU64::new(0),
        first_error: Mutex::new(None),
        done: Mutex::new(false),
        done_cv: Condvar::new(),
        released: std::sync::atomic::AtomicBool::new(false),
        next_flight: AtomicU32::new(0),
    });
    let rates = Rates {
        plots_hz: f64::INFINITY,
        ..Rates::default()
    };
    let mut feed = FlightFeed::new(shared.clone(), 0, Params::hummingbird().vehicle, &rates);
    let m = mission();
    let mut reference = TimedWaypoints::new(&m, None);
    use crate::guidance::ReferenceSource;
    let n = 20_000;
    let mut waypoint_changes = 0;
    let mut last_wp = None;
    let started = Instant::now();
    for i in 0..n {
        let t = i as f64 * 1e-3;
        let x = PhysState::zeros();
        let r = reference.at(t, &x);
        if last_wp != Some(r.waypoint) {
            waypoint_changes += 1;
            last_wp = Some(r.waypoint);
        }
        let s = Sample {
            t,
            state: x,
            reference: r,
            input: Default::default(),
            thrusts: Default::default(),
            rate_hz: 1000.0,
        };
        feed.on_sample(&s);
    }
    let elapsed = started.elapsed();
    // Each waypoint change is a text event through the same channel; the
    // snapshots (one per sample at an infinite plot rate) travel in batches
    // of SNAPSHOT_BATCH, or fewer when a batch waited SNAPSHOT_BATCH_AGE (a
    // slow machine); the last, partial batch is still pending.
    let pending = feed.pending.len() as u64;
    let total = n as u64 + waypoint_changes;
    assert_eq!(waypoint_changes, 2);
    let fewest = (n / SNAPSHOT_BATCH) as u64 + waypoint_changes;
    let stats = shared.stats();
    assert_eq!(stats.sent, queue as u64);
    let messages = stats.sent + stats.dropped;
    assert!(
        (fewest..=total).contains(&messages),
        "{messages} messages for {n} snapshots"
    );
    let feed_stats = feed.stats();
    assert_eq!(feed_stats.sent + feed_stats.dropped + pending, total);
    assert!(feed_stats.dropped > 0);
    // 20k non-blocking calls take microseconds each, far below a second.
    assert!(
        elapsed < Duration::from_secs(2),
        "producer took {elapsed:?}"
    );
    assert_eq!(rx.try_iter().count(), queue);
}

/// Two flights in one in-memory recording, each under its own prefix.
#[test]
fn flights_share_one_recording_under_prefixes() {
    let (rec, storage) = rerun::RecordingStreamBuilder::new(APP_ID)
        .memory()
        .expect("memory sink");
    let names = ["DLQR @ 50 Hz".to_string(), "Co-Reg @ 50 Hz".to_string()];
    let prefixes: Vec<String> = names.iter().map(|n| scene::flight_prefix(n)).collect();
    let recorder = Recorder::with_stream(rec, 1024, prefixes.clone(), None);
    let rates = Rates {
        path_piece_points: 4,
        ..Rates::default()
    };
    for p in &prefixes {
        let mut feed = recorder.flight(p, &info(), &rates);
        let record = fly(&mut feed, 0.5);
        assert!(record.outcome.completed());
        let s = feed.finish();
        assert_eq!(s.dropped, 0);
    }
    recorder.finish().expect("finishes");
    let msgs = storage.take();
    let names = entities(&msgs);
    for p in &prefixes {
        for e in [
            "world/vehicle",
            "state/position",
            "cyber/rate_hz",
            "events",
            "world/path/0000",
            "world/path/0001",
        ] {
            let full = format!("/{p}/{e}");
            assert!(names.contains(&full), "missing {full}; have {names:?}");
        }
        // Pieces of 4 points joined at their ends: 0.5 s at 10 Hz gives 6
        // points, so pieces [0..4) and [3..6) -> lengths 4 and 3.
        let comp = rerun::LineStrips3D::descriptor_strips().component;
        let a =
            series::<rerun::components::LineStrip3D>(&msgs, &format!("/{p}/world/path/0000"), comp);
        let b =
            series::<rerun::components::LineStrip3D>(&msgs, &format!("/{p}/world/path/0001"), comp);
        let a = &a.last().expect("piece 0").1[0].0;
        let b = &b.last().expect("piece 1").1[0].0;
        assert_eq!((a.len(), b.len()), (4, 3));
        assert_eq!(a[3], b[0]);
    }
    assert!(names.contains("/flights/dlqr_50_hz/world/vehicle"));
}

/// The in-process gRPC server listens while the recording is open, a busy
/// port is refused up front, and bad flags name what was wrong.
#[test]
fn serve_sink_listens_and_bad_input_is_refused() {
    let free = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = free.local_addr().expect("addr").port();
    drop(free);
    let sink = Sink::Serve {
        bind_ip: "127.0.0.1".into(),
        port,
        memory_limit_bytes: 16 << 20,
    };
    let recorder =
        Recorder::start(&RecorderConfig::single("serve test", vec![sink])).expect("serves");
    assert!(recorder.endpoints()[0].contains(&format!(
        "rerun --connect rerun+http://127.0.0.1:{port}/proxy"
    )));
    let deadline = Instant::now() + Duration::from_secs(5);
    let addr: std::net::SocketAddr = format!("127.0.0.1:{port}").parse().expect("addr");
    while std::net::TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_err() {
        assert!(
            Instant::now() < deadline,
            "the gRPC server never listened on {port}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // A second server on the same port is refused with the address in the message.
    let busy = Sink::Serve {
        bind_ip: "127.0.0.1".into(),
        port,
        memory_limit_bytes: 16 << 20,
    };
    match Recorder::start(&RecorderConfig::single("busy", vec![busy])) {
        Err(TelemetryError::Serve { addr, .. }) => assert_eq!(addr, format!("127.0.0.1:{port}")),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a busy port was accepted"),
    }
    let mut feed = recorder.flight("", &info(), &Rates::default());
    assert!(fly(&mut feed, 0.2).outcome.completed());
    assert_eq!(feed.finish().dropped, 0);
    recorder.finish().expect("finishes");

    let url = Recorder::start(&RecorderConfig::single(
        "u",
        vec![Sink::Connect("http://example/x".into())],
    ));
    assert!(
        matches!(url, Err(TelemetryError::Url { .. })),
        "{:?}",
        url.err()
    );
    let bad = TelemetryArgs {
        decimation: DecimationArgs {
            rerun_plot_hz: -1.0,
            ..DecimationArgs::default()
        },
        ..TelemetryArgs::default()
    };
    let e = start_for_flight(&bad, "x", None, &info())
        .err()
        .expect("negative rate refused");
    assert!(e.to_string().contains("plots rate -1"), "{e}");
    let none = TelemetryArgs {
        no_rrd: true,
        ..TelemetryArgs::default()
    };
    assert!(
        start_for_flight(&none, "x", Some("out/x.rrd".into()), &info())
            .expect("ok")
            .is_none()
    );
}
