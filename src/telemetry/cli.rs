//! Telemetry flags shared by `coreg fly` and `coreg experiment` (flatten
//! [`TelemetryArgs`] into a command), and the two entry points the commands
//! call: [`start_for_flight`] and [`start_for_experiment`].

use super::{
    scene, FeedStats, FlightFeed, FlightInfo, Rates, Recorder, RecorderConfig, Sink, Stats,
    TelemetryError,
};
use crate::guidance::mission::Mission;
use crate::model::Params;
use crate::sim::{FlightObserver, FlightObservers, Hold, Observer, Sample};
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

/// Where telemetry goes and how densely. Sinks combine: `--rrd` with
/// `--rerun-serve` records and serves at once.
#[derive(Debug, Clone, clap::Args)]
pub struct TelemetryArgs {
    /// Record to this `.rrd` file (fly: default out/<mission>-<controller>.rrd;
    /// experiment: no file unless given).
    #[arg(long, value_name = "PATH", conflicts_with = "no_rrd")]
    pub rrd: Option<PathBuf>,
    /// Do not record to a file.
    #[arg(long)]
    pub no_rrd: bool,
    /// Serve the recording over gRPC in-process; a viewer connects with the
    /// printed `rerun --connect ...` command.
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "9876")]
    pub rerun_serve: Option<u16>,
    /// Address the gRPC server binds to.
    #[arg(long, value_name = "IP", default_value = "127.0.0.1")]
    pub rerun_bind: String,
    /// History the gRPC server keeps for late viewers, MiB (oldest dropped first).
    #[arg(long, value_name = "MIB", default_value_t = 512)]
    pub rerun_server_memory: u64,
    /// After the flight, keep serving this many seconds (default with
    /// --rerun-serve: until Ctrl-C).
    #[arg(long, value_name = "SECS")]
    pub rerun_linger: Option<f64>,
    /// Stream to a running viewer or server (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = rerun::DEFAULT_CONNECT_URL)]
    pub rerun_connect: Option<String>,
    /// Start the `rerun` viewer on PATH (pip install rerun-sdk==0.36.3) and stream to it.
    #[arg(long)]
    pub rerun_spawn: bool,
    #[command(flatten)]
    pub decimation: DecimationArgs,
}

impl Default for TelemetryArgs {
    fn default() -> Self {
        TelemetryArgs {
            rrd: None,
            no_rrd: false,
            rerun_serve: None,
            rerun_bind: "127.0.0.1".into(),
            rerun_server_memory: 512,
            rerun_linger: None,
            rerun_connect: None,
            rerun_spawn: false,
            decimation: DecimationArgs::default(),
        }
    }
}

/// Per-stream decimation and the logging queue, shared by the telemetry
/// flags of `fly`, `experiment` and `serve`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct DecimationArgs {
    /// Rate of the time-series plots, Hz of simulated time (0: off).
    #[arg(long, value_name = "HZ", default_value_t = Rates::default().plots_hz)]
    pub rerun_plot_hz: f64,
    /// Rate of the 3D pose, reference and trail, Hz (0: off).
    #[arg(long, value_name = "HZ", default_value_t = Rates::default().pose_hz)]
    pub rerun_pose_hz: f64,
    /// Rate of the points of the full flown path, Hz (0: off).
    #[arg(long, value_name = "HZ", default_value_t = Rates::default().path_hz)]
    pub rerun_path_hz: f64,
    /// Capacity of the channel to the logging thread; beyond it snapshots are dropped.
    #[arg(long, value_name = "N", default_value_t = 8192)]
    pub rerun_queue: usize,
}

impl Default for DecimationArgs {
    fn default() -> Self {
        let r = Rates::default();
        DecimationArgs {
            rerun_plot_hz: r.plots_hz,
            rerun_pose_hz: r.pose_hz,
            rerun_path_hz: r.path_hz,
            rerun_queue: 8192,
        }
    }
}

impl DecimationArgs {
    /// The decimation rates these flags ask for (validated).
    pub fn rates(&self) -> Result<Rates, TelemetryError> {
        let r = Rates {
            plots_hz: self.rerun_plot_hz,
            pose_hz: self.rerun_pose_hz,
            path_hz: self.rerun_path_hz,
            ..Rates::default()
        };
        r.validate()?;
        Ok(r)
    }
}

impl TelemetryArgs {
    /// The decimation rates these flags ask for.
    pub fn rates(&self) -> Result<Rates, TelemetryError> {
        self.decimation.rates()
    }

    /// The sinks these flags ask for; `default_file` is used unless `--rrd`
    /// or `--no-rrd` is given.
    pub fn sinks(&self, default_file: Option<PathBuf>) -> Vec<Sink> {
        let mut sinks = Vec::new();
        if !self.no_rrd {
            if let Some(p) = self.rrd.clone().or(default_file) {
                sinks.push(Sink::File(p));
            }
        }
        if let Some(port) = self.rerun_serve {
            sinks.push(Sink::Serve {
                bind_ip: self.rerun_bind.clone(),
                port,
                memory_limit_bytes: self.rerun_server_memory.saturating_mul(1 << 20),
            });
        }
        if let Some(url) = &self.rerun_connect {
            sinks.push(Sink::Connect(url.clone()));
        }
        if self.rerun_spawn {
            sinks.push(Sink::Spawn {
                port: rerun::DEFAULT_SERVER_PORT,
            });
        }
        sinks
    }

    /// How long to keep serving after the flight: `None` for no wait,
    /// `Some(None)` until Ctrl-C.
    fn linger(&self) -> Result<Option<Option<Duration>>, TelemetryError> {
        if self.rerun_serve.is_none() {
            return Ok(None);
        }
        match self.rerun_linger {
            None => Ok(Some(None)),
            Some(s) if (0.0..=1e6).contains(&s) => Ok(Some(Some(Duration::from_secs_f64(s)))),
            Some(s) => Err(TelemetryError::Other(format!(
                "--rerun-linger {s}: must be seconds in [0, 1e6]"
            ))),
        }
    }
}

/// The default recording of `coreg fly`: `out/<mission>-<controller>.rrd`,
/// e.g. `out/step-dlqr_1000_hz.rrd`.
pub fn default_rrd_path(mission: &str, controller_label: &str) -> PathBuf {
    PathBuf::from("out").join(format!(
        "{}-{}.rrd",
        scene::slug(mission),
        scene::slug(controller_label)
    ))
}

/// Telemetry of one flight: a [`Recorder`] with one [`FlightFeed`] at the
/// root of the entity tree. Pass it to the engine as its observer, then call
/// [`FlightLogger::finish`].
pub struct FlightLogger {
    recorder: Recorder,
    feed: Option<FlightFeed>,
    linger: Option<Option<Duration>>,
}

impl FlightLogger {
    /// Where the recording goes (print these for the user).
    pub fn endpoints(&self) -> &[String] {
        self.recorder.endpoints()
    }

    /// End the flight, keep serving if asked (`--rerun-linger`, Ctrl-C ends
    /// it and still finalises), then flush and finalise the recording.
    pub fn finish(mut self) -> Result<(FeedStats, Stats), TelemetryError> {
        let feed = self.feed.take().map(|f| f.finish()).unwrap_or_default();
        let stats = linger_and_finish(self.recorder, self.linger, "flight")?;
        Ok((feed, stats))
    }
}

/// Keep serving as `--rerun-linger` asks (Ctrl-C ends it and still
/// finalises), then flush and finalise; warn about dropped messages.
fn linger_and_finish(
    recorder: Recorder,
    linger: Option<Option<Duration>>,
    what: &str,
) -> Result<Stats, TelemetryError> {
    match linger {
        Some(None) => {
            tracing::info!("telemetry: {what} done; still serving, press Ctrl-C to stop");
            loop {
                std::thread::sleep(Duration::from_secs(3600));
            }
        }
        Some(Some(d)) if !d.is_zero() => {
            tracing::info!(
                "telemetry: {what} done; serving {:.1} s more",
                d.as_secs_f64()
            );
            std::thread::sleep(d);
        }
        _ => {}
    }
    let files = recorder.files().to_vec();
    let stats = recorder.finish_lenient()?;
    for f in files {
        let mb = std::fs::metadata(&f).map_or(0.0, |m| m.len() as f64 / 1e6);
        tracing::info!(
            "telemetry: {} complete ({mb:.1} MB); view it with: rerun {}",
            f.display(),
            f.display()
        );
    }
    if stats.dropped > 0 {
        tracing::warn!(
            "telemetry: {} of {} messages dropped (logging fell behind; lower --rerun-*-hz or raise --rerun-queue)",
            stats.dropped,
            stats.sent + stats.dropped
        );
    }
    Ok(stats)
}

impl Observer for FlightLogger {
    fn on_hold(&mut self, hold: &Hold) {
        if let Some(f) = self.feed.as_mut() {
            f.on_hold(hold);
        }
    }
    fn on_sample(&mut self, sample: &Sample) {
        if let Some(f) = self.feed.as_mut() {
            f.on_sample(sample);
        }
    }
}

/// Start telemetry for one flight (`coreg fly`). `name` names the recording
/// (e.g. "step / DLQR @ 1000 Hz"); `default_file` is the recording used when
/// neither `--rrd` nor `--no-rrd` is given ([`default_rrd_path`]). Returns
/// `None` when every sink is off. Prints where the data goes.
pub fn start_for_flight(
    args: &TelemetryArgs,
    name: &str,
    default_file: Option<PathBuf>,
    info: &FlightInfo,
) -> Result<Option<FlightLogger>, TelemetryError> {
    let rates = args.rates()?;
    let linger = args.linger()?;
    let sinks = args.sinks(default_file);
    if sinks.is_empty() {
        return Ok(None);
    }
    let mut cfg = RecorderConfig::single(name, sinks);
    cfg.queue = args.decimation.rerun_queue;
    let recorder = Recorder::start(&cfg)?;
    for e in recorder.endpoints() {
        tracing::info!("telemetry: {e}");
    }
    let feed = recorder.flight("", info, &rates);
    Ok(Some(FlightLogger {
        recorder,
        feed: Some(feed),
        linger,
    }))
}

/// What telemetry needs to know of a headless flight's settings. The
/// caller's settings type implements it (the reproductions' flight settings
/// do), so that the Rerun face names no type of theirs.
pub trait DescribeFlight {
    /// The controller's label, e.g. "DLQR @ 50 Hz".
    fn label(&self) -> String;
    /// What a recording keeps about this flight of `mission`: the controller
    /// label, the settings, the parameters, the input limits (with channel
    /// saturation) and the planned trajectory (trajectory references).
    fn info(&self, params: &Params, mission: &Mission) -> FlightInfo;
}

/// [`start_for_flight`] for `coreg fly`: names the recording
/// "<mission> / <controller>", records to [`default_rrd_path`] unless told
/// otherwise, and keeps what [`DescribeFlight::info`] gives with the recording.
pub fn start_for_fly(
    args: &TelemetryArgs,
    params: &Params,
    mission: &Mission,
    settings: &impl DescribeFlight,
) -> Result<Option<FlightLogger>, TelemetryError> {
    let label = settings.label();
    let info = settings.info(params, mission);
    let name = format!("{} / {label}", mission.name);
    start_for_flight(
        args,
        &name,
        Some(default_rrd_path(&mission.name, &label)),
        &info,
    )
}

/// What a recording keeps about a headless flight ([`DescribeFlight::info`]).
pub fn flight_info(
    params: &Params,
    mission: &Mission,
    settings: &impl DescribeFlight,
) -> FlightInfo {
    settings.info(params, mission)
}

/// How long an experiment's flight waits for room in a full channel before
/// it drops a snapshot (experiments need not keep real time; a complete
/// recording is worth the wait, a stalled sink is not).
pub const EXPERIMENT_BACKPRESSURE: Duration = Duration::from_secs(10);

/// Telemetry of an experiment (`coreg experiment NAME --rrd FILE`): one
/// recording holding every flight of the comparison, each under its own
/// prefix `flights/<name>` ([`scene::flight_prefix`]) so that their paths
/// overlay in one 3D view (thesis Fig. 3.3). Put it in the experiment's
/// context (the reproductions keep it as their observer factory); every
/// batch of flights extends the viewer layout before it flies.
pub struct ExperimentLogger {
    recorder: Recorder,
    rates: Rates,
    linger: Option<Option<Duration>>,
    state: Mutex<ExperimentLayout>,
}

#[derive(Default)]
struct ExperimentLayout {
    /// Tag in front of every flight name (the experiment, when several share a recording).
    tag: Option<String>,
    prefixes: Vec<String>,
    used: HashSet<String>,
}

impl ExperimentLogger {
    /// Where the recording goes.
    pub fn endpoints(&self) -> &[String] {
        self.recorder.endpoints()
    }

    /// Put `tag` (e.g. the experiment's name) in front of the names of the
    /// flights that follow (`coreg experiment all` records every experiment
    /// into one recording).
    pub fn set_tag(&self, tag: Option<&str>) {
        if let Ok(mut s) = self.state.lock() {
            s.tag = tag.map(String::from);
        }
    }

    /// The entity prefixes of every flight so far, in the order they flew.
    pub fn prefixes(&self) -> Vec<String> {
        self.state
            .lock()
            .map(|s| s.prefixes.clone())
            .unwrap_or_default()
    }

    /// Keep serving if asked, then flush and finalise the recording.
    pub fn finish(self) -> Result<Stats, TelemetryError> {
        linger_and_finish(self.recorder, self.linger, "experiment")
    }
}

/// The name of a flight in an experiment recording: mission and controller
/// (e.g. "circle DLQR @ 50 Hz"), made unique with `_2`, `_3`, ... when an
/// experiment flies the same pair twice (other leg times, reference modes).
fn unique_flight_prefix(
    used: &mut HashSet<String>,
    tag: Option<&str>,
    mission: &str,
    label: &str,
) -> String {
    let name = match tag {
        Some(t) => format!("{t} {mission} {label}"),
        None => format!("{mission} {label}"),
    };
    let base = scene::flight_prefix(&name);
    let mut prefix = base.clone();
    let mut n = 1;
    while !used.insert(prefix.clone()) {
        n += 1;
        prefix = format!("{base}_{n}");
    }
    prefix
}

impl FlightObserver for FlightFeed {
    fn finish(self: Box<Self>) {
        FlightFeed::finish(*self);
    }
}

impl<S: DescribeFlight> FlightObservers<(Mission, S)> for ExperimentLogger {
    fn observers(
        &self,
        params: &Params,
        jobs: &[(Mission, S)],
    ) -> Vec<Option<Box<dyn FlightObserver>>> {
        let Ok(mut state) = self.state.lock() else {
            return Vec::new();
        };
        let state = &mut *state;
        let prefixes: Vec<String> = jobs
            .iter()
            .map(|(m, s)| {
                unique_flight_prefix(&mut state.used, state.tag.as_deref(), &m.name, &s.label())
            })
            .collect();
        state.prefixes.extend(prefixes.iter().cloned());
        self.recorder.send_layout(&state.prefixes);
        jobs.iter()
            .zip(&prefixes)
            .map(|((m, s), prefix)| {
                let info = s.info(params, m);
                let feed = self
                    .recorder
                    .flight(prefix, &info, &self.rates)
                    .with_backpressure(EXPERIMENT_BACKPRESSURE);
                Some(Box::new(feed) as Box<dyn FlightObserver>)
            })
            .collect()
    }
}

/// Start one recording for the flights of an experiment (`coreg experiment
/// NAME --rrd FILE`, or any other sink): see [`ExperimentLogger`]. `name`
/// names the recording. Returns `None` when every sink is off (no file
/// unless `--rrd` is given), so that the experiment runs without telemetry
/// at all. Prints where the data goes.
pub fn start_for_experiment(
    args: &TelemetryArgs,
    name: &str,
) -> Result<Option<ExperimentLogger>, TelemetryError> {
    let rates = args.rates()?;
    let linger = args.linger()?;
    let sinks = args.sinks(None);
    if sinks.is_empty() {
        return Ok(None);
    }
    // The layout follows batch by batch (`Msg::Layout`): no flights yet.
    let cfg = RecorderConfig {
        recording_name: name.to_string(),
        sinks,
        queue: args.decimation.rerun_queue,
        layout: Vec::new(),
    };
    let recorder = Recorder::start(&cfg)?;
    for e in recorder.endpoints() {
        tracing::info!("telemetry: {e}");
    }
    Ok(Some(ExperimentLogger {
        recorder,
        rates,
        linger,
        state: Mutex::new(ExperimentLayout::default()),
    }))
}
