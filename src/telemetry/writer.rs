//! The logging thread: turns messages into Rerun archetypes on the
//! `sim_time` timeline, buffers rows into column chunks, and finalises the
//! recording (the stream and its sinks come from [`super::stream`], the
//! plotted series from [`super::series`]).

use super::protocol::SceneExtension;
use super::scene::{self, join};
use super::series::{Paths, GREY, INPUT_NAMES, N_SCALARS, PLOT_ENTITIES};
use super::{FlightInfo, Level, Msg, Rates, Shared, Snapshot, PATH, PLOTS, POSE};
use rerun::{EntityPath, RecordingStream};
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The timeline every message is placed on, seconds of simulated time.
pub use super::protocol::TIMELINE;

/// How long the final flush may take per sink before the stream is dropped anyway.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(5);

/// What the logging thread keeps per flight.
struct FlightState {
    paths: Paths,
    info: Box<FlightInfo>,
    rates: Rates,
    trail: VecDeque<[f32; 3]>,
    piece: Vec<[f32; 3]>,
    piece_index: usize,
    limits_logged: bool,
    /// Plot rows not yet sent: times and one row of [`N_SCALARS`] values
    /// each, and when the oldest was buffered.
    times: Vec<f64>,
    rows: Vec<[f64; N_SCALARS]>,
    rows_since: Option<Instant>,
    /// Pose rows not yet sent (vehicle transform, reference point, trail).
    pose_times: Vec<f64>,
    pose_pos: Vec<[f32; 3]>,
    pose_quat: Vec<rerun::Quaternion>,
    pose_ref: Vec<[f32; 3]>,
    pose_trail: Vec<Vec<[f32; 3]>>,
    /// Path rows not yet sent, all of piece `piece_index`.
    path_times: Vec<f64>,
    path_strips: Vec<Vec<[f32; 3]>>,
}

/// Plot rows buffered per flight before they go out as one column chunk per
/// entity (`send_columns`): one call per entity instead of one `log` per
/// value, which is what makes logging cheap next to a lockstep flight.
/// Each chunk carries fixed costs that outweigh its data here (the Arrow
/// IPC schema with Rerun's column metadata, the batcher's and the file
/// footer's per-chunk bookkeeping), so bigger is cheaper: in a 1000 s
/// lockstep flight at 30 Hz co-regulation, logging took 0.45 s of CPU with
/// 1024 plot / 256 pose rows per chunk, 0.36 s with 4x that and 0.32 s with
/// 16x (this); larger gained nothing more (`coreg bench` measures it). The
/// buffer is also sent once its oldest row is [`BATCH_MAX_AGE`] old (wall
/// clock), so a live flight, which fills none of these in 100 ms, still
/// reaches its viewer with that lag at most.
const BATCH_ROWS: usize = 16384;
/// Longest a row waits in the buffer (wall clock): the live viewer's lag.
const BATCH_MAX_AGE: Duration = Duration::from_millis(100);
/// Pose and path rows buffered per flight (each holds a strip of up to
/// `trail_points` or `path_piece_points` points, so fewer than plot rows:
/// at the default 90-point trail, 4096 pose rows hold about 4.4 MB).
const BATCH_POSE_ROWS: usize = 4096;

struct Writer {
    rec: RecordingStream,
    shared: Arc<Shared>,
    flights: HashMap<u32, FlightState>,
    global_events: EntityPath,
}

impl Writer {
    fn check<T, E: std::fmt::Display>(&self, r: Result<T, E>) {
        if let Err(e) = r {
            self.shared.log_errors.fetch_add(1, Ordering::Relaxed);
            let mut first = self
                .shared
                .first_error
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            if first.is_none() {
                *first = Some(format!("logging: {e}"));
            }
        }
    }

    fn style(&self, path: &EntityPath, names: &[&str], colors: &[[u8; 3]]) {
        self.check(
            self.rec.log_static(
                path.clone(),
                &rerun::SeriesLines::new()
                    .with_names(names.iter().copied())
                    .with_colors(colors.iter().copied()),
            ),
        );
    }

    fn begin(&mut self, flight: u32, prefix: String, info: Box<FlightInfo>, rates: Rates) {
        let paths = Paths::new(&prefix);
        let rec = &self.rec;
        let f32x3 = |p: &[f64; 3]| [p[0] as f32, p[1] as f32, p[2] as f32];
        self.check(rec.log_static(
            join(&prefix, "world"),
            &rerun::ViewCoordinates::RIGHT_HAND_Z_UP(),
        ));
        if !prefix.is_empty() {
            // The 3D view of several flights has its origin at `flights`.
            self.check(rec.log_static("flights", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()));
        }
        self.check(rec.log_static(
            join(&prefix, "world/vehicle/body/arms"),
            &scene::body_arms(&info.vehicle),
        ));
        self.check(rec.log_static(
            join(&prefix, "world/vehicle/body/rotors"),
            &scene::rotor_discs(&info.vehicle),
        ));
        let wps: Vec<[f32; 3]> = info.waypoints.iter().map(f32x3).collect();
        // A flight without a fixed mission (`coreg serve`) logs its mission
        // and home over time instead: static data would hide those.
        let fixed_mission = !wps.is_empty();
        if fixed_mission {
            self.check(
                rec.log_static(
                    join(&prefix, "world/mission/waypoints"),
                    &rerun::Points3D::new(wps.clone())
                        .with_radii([0.04])
                        .with_colors([[250, 170, 30]])
                        .with_labels((1..=wps.len()).map(|i| format!("{i}"))),
                ),
            );
            let mut plan = vec![f32x3(&info.start)];
            plan.extend(wps.iter().copied());
            self.check(
                rec.log_static(
                    join(&prefix, "world/mission/plan"),
                    &rerun::LineStrips3D::new([plan])
                        .with_colors([[250, 170, 30]])
                        .with_radii([0.006]),
                ),
            );
            self.check(
                rec.log_static(
                    join(&prefix, "world/home"),
                    &rerun::Points3D::new([f32x3(&info.start)])
                        .with_radii([0.05])
                        .with_colors([[30, 160, 60]]),
                ),
            );
        }
        // The planned LSPB trajectory (trajectory mode): blends red, linear
        // segments blue, as in Figs. 5.2-5.5.
        for (path, strips) in scene::trajectory_strips(&info.trajectory) {
            self.check(rec.log_static(join(&prefix, path), &strips));
        }
        // Styling of the time-varying 3D entities, once: their rows then
        // carry only positions (sent as columns, see `send_rows`).
        self.check(
            rec.log_static(
                paths.reference.clone(),
                &rerun::Points3D::update_fields()
                    .with_radii([0.03])
                    .with_colors([[200, 40, 200]]),
            ),
        );
        self.check(
            rec.log_static(
                paths.trail.clone(),
                &rerun::LineStrips3D::update_fields()
                    .with_colors([[30, 120, 230]])
                    .with_radii([0.008]),
            ),
        );
        self.path_style(&paths.path_prefix, 0);
        let settings = serde_json::to_string_pretty(&info.settings).unwrap_or_default();
        let params = serde_json::to_string_pretty(&info.params).unwrap_or_default();
        let doc = format!(
            "# {} on {}\n\n## Settings\n\n```json\n{settings}\n```\n\n## Parameters\n\n```json\n{params}\n```\n",
            info.label, info.mission
        );
        self.check(rec.log_static(
            join(&prefix, "info"),
            &rerun::TextDocument::from_markdown(doc),
        ));

        for (entity, (path, _)) in PLOT_ENTITIES.iter().zip(&paths.plots) {
            self.style(path, entity.names, entity.colors);
        }
        self.style(&paths.thrust_limits, &["T_min", "T_max"], &[GREY; 2]);
        if info.input_limits.is_some() {
            let names: Vec<String> = INPUT_NAMES
                .iter()
                .flat_map(|n| [format!("{n}_min"), format!("{n}_max")])
                .collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            self.style(&paths.input_limits, &names, &[GREY; 8]);
        }
        self.flights.insert(
            flight,
            FlightState {
                paths,
                info,
                rates,
                trail: VecDeque::new(),
                piece: Vec::new(),
                piece_index: 0,
                limits_logged: false,
                pose_times: Vec::new(),
                pose_pos: Vec::new(),
                pose_quat: Vec::new(),
                pose_ref: Vec::new(),
                pose_trail: Vec::new(),
                path_times: Vec::new(),
                path_strips: Vec::new(),
                times: Vec::with_capacity(BATCH_ROWS),
                rows: Vec::with_capacity(BATCH_ROWS),
                rows_since: None,
            },
        );
    }

    fn limits(&self, f: &FlightState) {
        let v = &f.info.vehicle;
        self.check(self.rec.log(
            f.paths.thrust_limits.clone(),
            &rerun::Scalars::new([v.rotor_thrust_min, v.rotor_thrust_max]),
        ));
        if let Some(l) = &f.info.input_limits {
            let values = (0..4).flat_map(|i| [l.lower[i], l.upper[i]]);
            self.check(
                self.rec
                    .log(f.paths.input_limits.clone(), &rerun::Scalars::new(values)),
            );
        }
    }

    fn snapshot(&mut self, s: &Snapshot) {
        let Some(mut f) = self.flights.remove(&s.flight) else {
            return;
        };
        self.rec.set_duration_secs(TIMELINE, s.t);
        let x = &s.state;
        let pos = [x[0] as f32, x[1] as f32, x[2] as f32];
        if s.streams & POSE != 0 {
            let [qx, qy, qz, qw] = scene::body_to_world_quaternion(x[3], x[4], x[5]);
            if f.trail.len() >= f.rates.trail_points {
                f.trail.pop_front();
            }
            f.trail.push_back(pos);
            f.pose_times.push(s.t);
            f.pose_pos.push(pos);
            f.pose_quat.push(rerun::Quaternion::from_xyzw([
                qx as f32, qy as f32, qz as f32, qw as f32,
            ]));
            f.pose_ref.push([
                s.ref_pos[0] as f32,
                s.ref_pos[1] as f32,
                s.ref_pos[2] as f32,
            ]);
            f.pose_trail.push(f.trail.iter().copied().collect());
            f.rows_since.get_or_insert_with(Instant::now);
        }
        if s.streams & PATH != 0 {
            if f.piece.len() >= f.rates.path_piece_points {
                // Close this piece (it keeps its last value) and start the
                // next at its end point, so that the pieces join up.
                self.send_path_rows(&mut f);
                let last = f.piece[f.piece.len() - 1];
                f.piece.clear();
                f.piece.push(last);
                f.piece_index += 1;
                self.path_style(&f.paths.path_prefix, f.piece_index);
            }
            f.piece.push(pos);
            f.path_times.push(s.t);
            f.path_strips.push(f.piece.clone());
            f.rows_since.get_or_insert_with(Instant::now);
        }
        if s.streams & PLOTS != 0 {
            if !f.limits_logged {
                self.limits(&f);
                f.limits_logged = true;
            }
            let util = if s.period > 0.0 {
                s.exec_time_s / s.period
            } else {
                0.0
            };
            let (r, v, a) = (&s.ref_pos, &s.ref_vel, &s.ref_att);
            let (i, th) = (&s.input, &s.thrusts);
            #[rustfmt::skip]
            let row = [
                x[0], x[1], x[2], r[0], r[1], r[2],
                x[6], x[7], x[8], v[0], v[1], v[2],
                x[3], x[4], x[5], a[0], a[1], a[2],
                i[0], i[1], i[2], i[3],
                th[0], th[1], th[2], th[3],
                s.rate_hz, s.rate_ref_hz, s.u_c, s.exec_time_s * 1e6, util, s.power_w,
                s.metrics[0], s.metrics[1], s.metrics[2],
            ];
            f.times.push(s.t);
            f.rows.push(row);
            f.rows_since.get_or_insert_with(Instant::now);
        }
        let full = f.times.len() >= BATCH_ROWS
            || f.pose_times.len() >= BATCH_POSE_ROWS
            || f.path_times.len() >= BATCH_POSE_ROWS;
        if full || f.rows_since.is_some_and(|t| t.elapsed() >= BATCH_MAX_AGE) {
            self.send_rows(&mut f);
        }
        self.flights.insert(s.flight, f);
    }

    /// Styling of one piece of the full path, once per piece.
    fn path_style(&self, path_prefix: &str, piece: usize) {
        self.check(
            self.rec.log_static(
                format!("{path_prefix}/{piece:04}"),
                &rerun::LineStrips3D::update_fields()
                    .with_colors([[20, 20, 20]])
                    .with_radii([0.005]),
            ),
        );
    }

    fn send_columns<I>(&self, path: impl Into<EntityPath>, times: &[f64], columns: I)
    where
        I: IntoIterator<Item = rerun::SerializedComponentColumn>,
    {
        let time = rerun::TimeColumn::new_duration_secs(TIMELINE, times.iter().copied());
        self.check(self.rec.send_columns(path, [time], columns));
    }

    /// Send a flight's buffered path rows (one piece) as one column chunk.
    fn send_path_rows(&self, f: &mut FlightState) {
        if f.path_times.is_empty() {
            return;
        }
        let entity = format!("{}/{:04}", f.paths.path_prefix, f.piece_index);
        match rerun::LineStrips3D::update_fields()
            .with_strips(f.path_strips.drain(..))
            .columns_of_unit_batches()
        {
            Ok(cols) => self.send_columns(entity, &f.path_times, cols),
            Err(e) => self.check::<(), _>(Err(e)),
        }
        f.path_times.clear();
    }

    /// Send a flight's buffered pose rows as one column chunk per entity.
    fn send_pose_rows(&self, f: &mut FlightState) {
        if f.pose_times.is_empty() {
            return;
        }
        type Columns = Result<Vec<rerun::SerializedComponentColumn>, rerun::SerializationError>;
        let transforms: Columns = rerun::Transform3D::update_fields()
            .with_many_translation(f.pose_pos.iter().copied())
            .with_many_quaternion(f.pose_quat.iter().copied())
            .columns_of_unit_batches()
            .map(Iterator::collect);
        let refs: Columns = rerun::Points3D::update_fields()
            .with_positions(f.pose_ref.iter().copied())
            .columns_of_unit_batches()
            .map(Iterator::collect);
        let trails: Columns = rerun::LineStrips3D::update_fields()
            .with_strips(f.pose_trail.drain(..))
            .columns_of_unit_batches()
            .map(Iterator::collect);
        for (path, cols) in [
            (&f.paths.vehicle, transforms),
            (&f.paths.reference, refs),
            (&f.paths.trail, trails),
        ] {
            match cols {
                Ok(cols) => self.send_columns(path.clone(), &f.pose_times, cols),
                Err(e) => self.check::<(), _>(Err(e)),
            }
        }
        f.pose_times.clear();
        f.pose_pos.clear();
        f.pose_quat.clear();
        f.pose_ref.clear();
    }

    /// Send a flight's buffered rows: plots as one column chunk per entity,
    /// poses and path likewise.
    fn send_rows(&self, f: &mut FlightState) {
        self.send_pose_rows(f);
        self.send_path_rows(f);
        f.rows_since = None;
        if f.times.is_empty() {
            return;
        }
        for (path, range) in &f.paths.plots {
            let time = rerun::TimeColumn::new_duration_secs(TIMELINE, f.times.iter().copied());
            let values = rerun::Scalars::new(
                f.rows
                    .iter()
                    .flat_map(|row| row[range.clone()].iter().copied()),
            )
            .columns(std::iter::repeat_n(range.len(), f.times.len()));
            match values {
                Ok(cols) => self.check(self.rec.send_columns(path.clone(), [time], cols)),
                Err(e) => self.check::<(), _>(Err(e)),
            }
        }
        f.times.clear();
        f.rows.clear();
        f.rows_since = None;
    }

    /// When the oldest row still buffered (any flight) was buffered.
    fn oldest_row(&self) -> Option<Instant> {
        self.flights.values().filter_map(|f| f.rows_since).min()
    }

    /// Send every flight's buffered plot rows.
    fn send_all_rows(&mut self) {
        let mut flights = std::mem::take(&mut self.flights);
        for f in flights.values_mut() {
            self.send_rows(f);
        }
        self.flights = flights;
    }

    fn event(&self, flight: Option<u32>, t: f64, level: Level, text: &str) {
        let path = match flight.and_then(|id| self.flights.get(&id)) {
            Some(f) => f.paths.events.clone(),
            None => self.global_events.clone(),
        };
        let level = match level {
            Level::Info => rerun::TextLogLevel::INFO,
            Level::Warn => rerun::TextLogLevel::WARN,
            Level::Error => rerun::TextLogLevel::ERROR,
        };
        self.rec.set_duration_secs(TIMELINE, t);
        self.check(
            self.rec
                .log(path, &rerun::TextLog::new(text).with_level(level)),
        );
    }

    /// Send the blueprint of these flights and make it the active one.
    fn layout(&self, prefixes: &[String]) {
        let opts = rerun::blueprint::BlueprintOpts {
            blueprint: scene::blueprint(prefixes),
            activation: rerun::blueprint::BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        };
        self.check(self.rec.send_blueprint_opts(&opts));
    }

    fn end(&mut self, flight: u32, t: f64) {
        if let Some(mut f) = self.flights.remove(&flight) {
            self.send_rows(&mut f);
            self.rec.set_duration_secs(TIMELINE, t);
            // A second point of each limit series, so it draws as a line
            // over the whole flight.
            self.limits(&f);
            let text = format!("{}: flight ended at t = {t:.3} s", f.info.label);
            self.check(self.rec.log(
                f.paths.events.clone(),
                &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::INFO),
            ));
        }
    }
}

/// Body of the logging thread: log every message until `Shutdown` (or
/// until every sender is gone), then flush, drop the stream (this writes the
/// file footer) and tell whoever waits.
pub(crate) fn run(
    rec: RecordingStream,
    rx: Receiver<Msg>,
    shared: Arc<Shared>,
    mut scene: Option<Box<dyn SceneExtension>>,
) {
    let mut w = Writer {
        rec,
        shared: shared.clone(),
        flights: HashMap::new(),
        global_events: EntityPath::from("events"),
    };
    loop {
        // Idle: wait for the next message, but no longer than until the
        // oldest buffered row is due (so a live viewer lags at most
        // BATCH_MAX_AGE, and a fast producer still gets big chunks).
        let msg = match w.oldest_row() {
            None => match rx.recv() {
                Ok(m) => m,
                Err(_) => break,
            },
            Some(since) => match rx.recv_timeout(BATCH_MAX_AGE.saturating_sub(since.elapsed())) {
                Ok(m) => m,
                Err(RecvTimeoutError::Timeout) => {
                    w.send_all_rows();
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => break,
            },
        };
        match msg {
            Msg::Begin {
                flight,
                prefix,
                info,
                rates,
            } => w.begin(flight, prefix, info, rates),
            Msg::Snapshots(batch) => {
                for s in &batch {
                    w.snapshot(s);
                }
            }
            Msg::Event {
                flight,
                t,
                level,
                text,
            } => w.event(flight, t, level, &text),
            Msg::End { flight, t } => w.end(flight, t),
            Msg::Layout(prefixes) => w.layout(&prefixes),
            Msg::Daemon(m) => {
                if let Some(scene) = scene.as_mut() {
                    let check = |r: Result<(), rerun::RecordingStreamError>| w.check(r);
                    scene.write(&w.rec, m, &check);
                }
            }
            Msg::Shutdown => {
                shared.logged.fetch_add(1, Ordering::Relaxed);
                break;
            }
        }
        shared.logged.fetch_add(1, Ordering::Relaxed);
    }
    w.send_all_rows();
    // Files first: this writes their footers and leaves live sinks running,
    // so a file is complete even if a live sink below never lets go.
    w.rec.finalize_deferred_sinks();
    let flushed = w.rec.flush_with_timeout(FLUSH_TIMEOUT);
    w.check(flushed);
    {
        let mut done = shared.done.lock().unwrap_or_else(|e| e.into_inner());
        *done = true;
        shared.done_cv.notify_all();
    }
    // Dropping the last handle shuts the live sinks down. A gRPC client that
    // never connected waits here forever (its Drop flushes without a
    // timeout); the recorder then detaches this thread.
    drop(w);
    shared.released.store(true, Ordering::Release);
}
