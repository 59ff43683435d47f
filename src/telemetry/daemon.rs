//! Telemetry of `coreg serve`: the daemon's flight, its status,
//! mission and events, live in Rerun and optionally in an `.rrd` file.
//!
//! [`DaemonTelemetry`] implements the core's
//! [`DaemonObserver`](crate::daemon::DaemonObserver): the flight thread calls
//! it and it only ever `try_send`s to logging threads (drops are counted).
//!
//! # Logging threads
//!
//! The sinks are split by how they can fail, one [`Recorder`] (stream,
//! channel, logging thread) per group, all under one recording id so that
//! a viewer sees one recording:
//!
//! - the file and the in-process gRPC server together: neither blocks (the
//!   server drops its oldest history beyond `--rerun-server-memory`);
//! - each `--connect` viewer, and a `--spawn`ed one, alone: a gRPC client
//!   whose viewer vanished retries forever and its buffers fill until
//!   `log` blocks. With its own thread only its own channel then fills and
//!   drops; the file and the server keep everything. Its in-flight budget is
//!   small ([`LIVE_BUFFER_BYTES`]) so it gives up early, not after 100 MiB.
//!
//! # Entities (besides those of a [`FlightFeed`](super::FlightFeed))
//!
//! | path | what |
//! |---|---|
//! | `world/mission/waypoints`, `world/mission/plan` | the mission's positioned items (labels `seq KIND`) and the planned path from home; re-logged on every upload, replacement or clear |
//! | `world/home` | home |
//! | `world/ground` | static 4 m square around the origin (keeps a take-off inside the first 3D framing) |
//! | `world/geofence` | the `GF_MAX_HOR_DIST` / `GF_MAX_VER_DIST` cylinder around home, if set |
//! | `status/{armed,mode,landed,link_lost}` | 0/1 flags and mode / landed-state codes (names in the series legend) |
//! | `battery/{remaining_pct,voltage_v,current_a}` | the simulated pack |
//! | `events` | every STATUSTEXT (mode changes, arming, items reached, failsafes, refusals with reason), refused COMMAND_ACKs, rate-reference changes |

use super::daemon_scene::DaemonScene;
use super::scene;
pub use super::serve_args::{ServeTelemetryArgs, DEFAULT_WEB_PORT};
use super::web_viewer::serve_web_viewer;
use super::{
    DaemonMsg, Decimator, FlightFeed, FlightInfo, Level, Msg, Recorder, RecorderConfig,
    StartOptions, TelemetryError, FINISH_TIMEOUT,
};
use crate::autopilot::{FlightMode, LandedState};
use crate::daemon::observer::{DaemonObserver, EventLevel, Plan, VehicleStatus};
use crate::sim::{Hold, Observer, Sample};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial3DView, TextLogView, Vertical,
};
use std::time::Duration;

/// In-flight budget of a live-only stream (`--connect`, `--spawn`): beyond
/// it `log` blocks (on that stream's own thread), and its channel drops.
pub const LIVE_BUFFER_BYTES: u64 = 16 << 20;

/// How long finishing waits for a live-only stream (a viewer that vanished
/// never lets go; the file and the server do not wait for it).
pub const LIVE_FINISH_TIMEOUT: Duration = Duration::from_secs(3);

/// One logging thread and the flight feed into it.
struct Group {
    label: String,
    live_only: bool,
    recorder: Option<Recorder>,
    feed: Option<FlightFeed>,
}

/// Telemetry of a running daemon; hand it to
/// [`daemon::spawn_observed`](crate::daemon::spawn_observed).
pub struct DaemonTelemetry {
    groups: Vec<Group>,
    status: Decimator,
    last_flags: Option<(bool, FlightMode, LandedState, bool)>,
    /// Keeps the web viewer's HTTP server up.
    web: Option<Box<dyn std::any::Any + Send>>,
    web_url: Option<String>,
    finished: bool,
}

/// The viewer layout of `coreg serve`: the 3D view and events on the left;
/// position, inputs, sampling rate, battery, status and the running metrics
/// on the right; the blueprint and selection panels collapsed.
pub fn daemon_blueprint() -> Blueprint {
    let root = [String::new()];
    let plot = |title: &str, contents: &[&str]| scene::plot(title, &root, contents).into();
    let right = Vertical::new([
        plot("position", &["state/position/**"]),
        plot("inputs", &["control/input/**"]),
        plot("sampling rate", &["cyber/rate_hz", "cyber/rate_ref_hz"]),
        plot("battery", &["battery/**"]),
        plot("status", &["status/**"]),
        scene::metrics_row(&root).into(),
    ]);
    let left = Vertical::new([
        Spatial3DView::new("3D").with_origin("/world").into(),
        TextLogView::new("events")
            .with_contents(["+ /events"])
            .into(),
    ])
    .with_row_shares([0.75, 0.25]);
    // The side panels start collapsed: the views get the room.
    let collapsed = rerun::blueprint::components::PanelState::Collapsed;
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.55, 0.45]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(collapsed))
}

/// Open the daemon's telemetry as `args` ask (None with `--no-telemetry`
/// or when every sink is off) and print where it goes, including the
/// `rerun --connect ...` command and, with `--web`, the browser URL.
/// `info` is the static description of the vehicle (its mission fields
/// are ignored: the daemon logs its mission as it changes).
pub fn start_for_serve(
    args: &ServeTelemetryArgs,
    name: &str,
    info: &FlightInfo,
) -> Result<Option<DaemonTelemetry>, TelemetryError> {
    if args.no_telemetry {
        return Ok(None);
    }
    let rates = args.rates()?;
    if args.web.is_some() && args.no_rerun_serve {
        return Err(TelemetryError::Other(
            "--web shows the gRPC server's data: drop --no-rerun-serve".into(),
        ));
    }
    if let Some(url) = &args.connect {
        let own = format!(":{}/", args.grpc_port());
        let local = [
            "127.0.0.1",
            "localhost",
            "0.0.0.0",
            args.rerun_bind.as_str(),
        ]
        .iter()
        .any(|h| url.contains(&format!("//{h}{own}")));
        if !args.no_rerun_serve && local {
            return Err(TelemetryError::Url {
                url: url.clone(),
                reason: format!(
                    "that is this daemon's own gRPC server (port {}); pass --rerun-port or --no-rerun-serve",
                    args.grpc_port()
                ),
            });
        }
    }
    let mut info = info.clone();
    info.waypoints.clear();
    let recording_id = format!(
        "serve-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis())
            .unwrap_or(0)
    );
    let mut groups = Vec::new();
    for (sinks, live_only) in args.groups() {
        let cfg = RecorderConfig {
            recording_name: name.to_string(),
            sinks,
            queue: args.decimation.rerun_queue,
            layout: vec![String::new()],
        };
        let opts = StartOptions {
            recording_id: Some(recording_id.clone()),
            caller_handles_signals: true,
            allow_absent_viewer: true,
            blueprint: Some(daemon_blueprint()),
            max_bytes_in_flight: live_only.then_some(LIVE_BUFFER_BYTES),
            scene: Some(Box::new(DaemonScene::default())),
        };
        let recorder = Recorder::start_with(&cfg, opts)?;
        let label = recorder.endpoints().join("; ");
        for e in recorder.endpoints() {
            tracing::info!("telemetry: {e}");
        }
        let feed = recorder.flight("", &info, &rates);
        groups.push(Group {
            label,
            live_only,
            recorder: Some(recorder),
            feed: Some(feed),
        });
    }
    if groups.is_empty() {
        return Ok(None);
    }
    let (web, web_url) = match args.web_port() {
        Some(port) => {
            let (guard, url) = serve_web_viewer(&args.rerun_bind, port, &args.proxy_url())?;
            tracing::info!("telemetry: web viewer: open {url}");
            (Some(guard), Some(url))
        }
        None => (None, None),
    };
    Ok(Some(DaemonTelemetry {
        groups,
        status: Decimator::new(rates.plots_hz),
        last_flags: None,
        web,
        web_url,
        finished: false,
    }))
}

impl DaemonTelemetry {
    /// The web viewer's URL, with `--web`.
    pub fn web_url(&self) -> Option<&str> {
        self.web_url.as_deref()
    }

    fn send_all(&mut self, msg: DaemonMsg) {
        for g in &mut self.groups {
            if let Some(r) = &g.recorder {
                r.shared.try_send(Msg::Daemon(msg.clone()));
            }
        }
    }
}

fn event_level(level: EventLevel) -> Level {
    match level {
        EventLevel::Info => Level::Info,
        EventLevel::Warning => Level::Warn,
        EventLevel::Error => Level::Error,
    }
}

impl DaemonObserver for DaemonTelemetry {
    fn on_hold(&mut self, hold: &Hold) {
        for f in self.groups.iter_mut().filter_map(|g| g.feed.as_mut()) {
            f.on_hold(hold);
        }
    }

    fn on_sample(&mut self, sample: &Sample) {
        for f in self.groups.iter_mut().filter_map(|g| g.feed.as_mut()) {
            f.on_sample(sample);
        }
    }

    fn on_status(&mut self, s: &VehicleStatus) {
        // Changes of the flags go out at once (the series shows the exact
        // instant); the rest at the plot rate.
        let flags = (s.armed, s.mode, s.landed, s.link_lost);
        let changed = self.last_flags != Some(flags);
        let due = self.status.due(s.t);
        if changed || due {
            self.last_flags = Some(flags);
            self.send_all(DaemonMsg::Status(*s));
        }
    }

    fn on_plan(&mut self, plan: &Plan) {
        self.send_all(DaemonMsg::Plan(plan.clone()));
    }

    fn on_event(&mut self, t: f64, level: EventLevel, text: &str) {
        for f in self.groups.iter_mut().filter_map(|g| g.feed.as_mut()) {
            f.event(t, event_level(level), text);
        }
    }

    fn finish(&mut self, _t: f64) {
        if self.finished {
            return;
        }
        self.finished = true;
        for g in &mut self.groups {
            if let Some(f) = g.feed.take() {
                f.finish();
            }
        }
        // All threads flush at once; a stalled live stream is waited for
        // briefly and left behind.
        for g in &self.groups {
            if let Some(r) = &g.recorder {
                r.request_shutdown();
            }
        }
        for g in &mut self.groups {
            let Some(r) = g.recorder.take() else { continue };
            let timeout = if g.live_only {
                LIVE_FINISH_TIMEOUT
            } else {
                FINISH_TIMEOUT
            };
            let before = r.stats();
            match r.finish_within(timeout) {
                Ok(s) => tracing::info!(
                    "telemetry: {}: {} messages logged, {} dropped; finished",
                    g.label,
                    s.logged,
                    s.dropped
                ),
                Err(e) => tracing::warn!(
                    "telemetry: {}: {} messages logged, {} dropped: {e}",
                    g.label,
                    before.logged,
                    before.dropped
                ),
            }
        }
        self.web = None;
    }
}

impl Drop for DaemonTelemetry {
    fn drop(&mut self) {
        self.finish(f64::NAN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::observer::{Geofence, PlanPoint};
    use crate::telemetry::daemon_scene::fence_strips;
    use crate::telemetry::tests::{entities, series};
    use crate::telemetry::APP_ID;

    fn status(t: f64, armed: bool, mode: FlightMode) -> VehicleStatus {
        VehicleStatus {
            t,
            armed,
            mode,
            landed: LandedState::OnGround,
            link_lost: false,
            battery_remaining: 1.0 - 0.01 * t,
            battery_voltage: 12.6,
            battery_current: 3.0,
        }
    }

    fn plan(t: f64, n: usize) -> Plan {
        Plan {
            t,
            home: [0.0; 3],
            points: (0..n)
                .map(|i| PlanPoint {
                    seq: i as u16,
                    kind: "WAYPOINT",
                    position: [i as f64, 0.0, 2.0],
                })
                .collect(),
            items: n,
            geofence: None,
            trajectory: Vec::new(),
        }
    }

    /// What the flight thread reports ends up in the recording at the sim
    /// times it happened: the mission on each change, the flags the
    /// instant they change (between plot-rate samples), events.
    #[test]
    fn daemon_status_plan_and_events_are_logged_when_they_happen() {
        let (rec, storage) = rerun::RecordingStreamBuilder::new(APP_ID)
            .memory()
            .expect("memory sink");
        let recorder = Recorder::with_stream(
            rec,
            4096,
            vec![String::new()],
            Some(Box::new(DaemonScene::default())),
        );
        let info = FlightInfo {
            label: "serve".into(),
            mission: "live".into(),
            vehicle: crate::model::Params::hummingbird().vehicle,
            start: [0.0; 3],
            waypoints: Vec::new(),
            input_limits: None,
            settings: serde_json::Value::Null,
            params: serde_json::Value::Null,
            metric_rate_max: 1000.0,
            trajectory: Vec::new(),
        };
        let feed = recorder.flight("", &info, &crate::telemetry::Rates::default());
        let mut tel = DaemonTelemetry {
            groups: vec![Group {
                label: "memory".into(),
                live_only: false,
                recorder: Some(recorder),
                feed: Some(feed),
            }],
            status: Decimator::new(50.0),
            last_flags: None,
            web: None,
            web_url: None,
            finished: false,
        };
        tel.on_plan(&plan(0.0, 0));
        for k in 0..=300 {
            let t = k as f64 * 0.001;
            // Armed from 0.124 s: not on the 50 Hz grid.
            let armed = t >= 0.1235;
            let mode = if t >= 0.2 {
                FlightMode::Mission
            } else {
                FlightMode::Hold
            };
            tel.on_status(&status(t, armed, mode));
        }
        tel.on_plan(&plan(0.15, 3));
        // A trajectory segment in flight: two blends and the linear part.
        let mut flying = plan(0.2, 3);
        flying.trajectory = vec![
            (true, vec![[0.0, 0.0, 2.0], [0.2, 0.0, 2.0]]),
            (false, vec![[0.2, 0.0, 2.0], [1.8, 0.0, 2.0]]),
            (true, vec![[1.8, 0.0, 2.0], [2.0, 0.0, 2.0]]),
        ];
        tel.on_plan(&flying);
        tel.on_plan(&plan(0.25, 2));
        tel.on_event(0.26, EventLevel::Warning, "command 400 refused: DENIED");
        tel.on_plan(&plan(0.28, 0));
        tel.finish(0.3);
        let msgs = storage.take();
        let names = entities(&msgs);
        for e in [
            "/status/armed",
            "/status/mode",
            "/battery/remaining_pct",
            "/world/home",
        ] {
            assert!(names.contains(e), "missing {e}: {names:?}");
        }
        let armed: Vec<(f64, Vec<rerun::components::Scalar>)> = series(
            &msgs,
            "/status/armed",
            rerun::Scalars::descriptor_scalars().component,
        );
        // 50 Hz samples (0, 0.02, ..., 0.3) plus the change at 0.124 and
        // the mode change at 0.2 (on the grid already): 16 + 1.
        assert_eq!(armed.len(), 17, "{armed:?}");
        let first_armed = armed.iter().find(|(_, v)| v[0].0 .0 == 1.0).expect("armed");
        assert!((first_armed.0 - 0.124).abs() < 1e-9, "{}", first_armed.0);
        let wps: Vec<(f64, Vec<rerun::components::Position3D>)> = series(
            &msgs,
            "/world/mission/waypoints",
            rerun::Points3D::descriptor_positions().component,
        );
        let blends: Vec<(f64, Vec<rerun::components::LineStrip3D>)> = series(
            &msgs,
            "/world/mission/trajectory/blends",
            rerun::LineStrips3D::descriptor_strips().component,
        );
        assert_eq!(blends.len(), 1, "{blends:?}");
        assert_eq!((blends[0].0, blends[0].1.len()), (0.2, 2));
        let linear: Vec<(f64, Vec<rerun::components::LineStrip3D>)> = series(
            &msgs,
            "/world/mission/trajectory/linear",
            rerun::LineStrips3D::descriptor_strips().component,
        );
        assert_eq!(linear.len(), 1, "{linear:?}");
        let counts: Vec<(f64, usize)> = wps.iter().map(|(t, v)| (*t, v.len())).collect();
        assert_eq!(counts.len(), 3, "{counts:?}");
        assert!((counts[0].0 - 0.15).abs() < 1e-9 && counts[0].1 == 3);
        assert!((counts[1].0 - 0.2).abs() < 1e-9 && counts[1].1 == 3);
        assert!((counts[2].0 - 0.25).abs() < 1e-9 && counts[2].1 == 2);
        let texts: Vec<(f64, Vec<rerun::components::Text>)> = series(
            &msgs,
            "/events",
            rerun::TextLog::descriptor_text().component,
        );
        assert!(
            texts
                .iter()
                .any(|(t, v)| (*t - 0.26).abs() < 1e-9 && v[0].as_str().contains("refused")),
            "{texts:?}"
        );
        // The clear at 0.28 s reaches the mission's entities.
        let cleared = msgs.iter().any(|m| match m {
            rerun::log::LogMsg::ArrowMsg(_, a) => rerun::log::Chunk::from_arrow_msg(a)
                .map(|c| c.entity_path().to_string() == "/world/mission")
                .unwrap_or(false),
            _ => false,
        });
        assert!(cleared, "no Clear on /world/mission");
    }

    #[test]
    fn geofence_strips_follow_the_limits() {
        let mut p = Plan {
            t: 0.0,
            home: [1.0, 2.0, 0.0],
            points: vec![PlanPoint {
                seq: 0,
                kind: "WAYPOINT",
                position: [30.0, 2.0, 3.0],
            }],
            items: 1,
            geofence: None,
            trajectory: Vec::new(),
        };
        assert!(fence_strips(&p).is_empty());
        p.geofence = Some(Geofence {
            max_horizontal: 5.0,
            max_vertical: 4.0,
        });
        let s = fence_strips(&p);
        assert_eq!(s.len(), 2 + 8);
        // Every rim point lies 5 m from home; the top rim at the ceiling.
        for q in &s[1] {
            let d = ((q[0] - 1.0) as f64).hypot((q[1] - 2.0) as f64);
            assert!((d - 5.0).abs() < 1e-4 && (q[2] - 4.0).abs() < 1e-6);
        }
        p.geofence = Some(Geofence {
            max_horizontal: 0.0,
            max_vertical: 4.0,
        });
        let s = fence_strips(&p);
        assert_eq!(s.len(), 1);
        // The square reaches past the farthest waypoint (29 m from home).
        assert!(s[0].iter().any(|q| q[0] >= 30.0));
    }
}
