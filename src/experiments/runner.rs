//! Shared plumbing of the experiments: the context (params, folders,
//! saturation mode), a deterministic parallel map over flights (rayon work
//! stealing), and the report
//! each experiment returns.

use super::flight::{fly, fly_observed, ControllerSpec, Flight, FlightSettings};
use crate::control::gains::GainSourceKind;
use crate::guidance::mission::Mission;
use crate::model::rotors::SaturationMode;
use crate::model::Params;
use crate::sim::Observer;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

pub use crate::sim::FlightObserver;

/// What an experiment's observer factory sees of each flight of a batch.
pub type FlightJob = (Mission, FlightSettings);

/// The observer factory of the experiments: one observer per flight
/// ([`crate::sim::FlightObservers`] over the experiments' jobs).
pub trait FlightObservers: crate::sim::FlightObservers<FlightJob> {}

impl<T: crate::sim::FlightObservers<FlightJob>> FlightObservers for T {}

/// The observer factory a [`Context`] carries (a named wrapper, so that the
/// context stays `Debug` and cheap to clone).
#[derive(Clone)]
pub struct ObserverHook(pub Arc<dyn FlightObservers>);

impl std::fmt::Debug for ObserverHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ObserverHook")
    }
}

/// What every experiment needs.
#[derive(Debug, Clone)]
pub struct Context {
    pub params: Params,
    /// Folder holding the mission files.
    pub missions_dir: PathBuf,
    /// Folder the outputs go to (`out/` by default).
    pub out_dir: PathBuf,
    /// Saturation mode of every flight (stated in each output).
    pub saturation: SaturationMode,
    /// Show progress bars.
    pub progress: bool,
    /// Write PNG figures.
    pub figures: bool,
    /// Gain source of every co-regulated flight.
    pub gains: GainSourceKind,
    /// Observers of the flights [`Context::fly_all`] runs (telemetry).
    pub observers: Option<ObserverHook>,
}

impl Context {
    pub fn new(params: Params, missions_dir: &Path, out_dir: &Path) -> Self {
        Context {
            params,
            missions_dir: missions_dir.to_path_buf(),
            out_dir: out_dir.to_path_buf(),
            saturation: SaturationMode::Rotor,
            progress: false,
            figures: true,
            gains: GainSourceKind::Schedule,
            observers: None,
        }
    }

    /// [`fly_all`] with this context's parameters, progress bar and flight
    /// observers: every flight of an experiment's comparison goes through here.
    pub fn fly_all(&self, jobs: &[(Mission, FlightSettings)]) -> anyhow::Result<Vec<Flight>> {
        fly_all_observed(&self.params, jobs, self.progress, self.observer_factory())
    }

    /// The flight observers, if any (for [`fly_all_observed`]).
    pub fn observer_factory(&self) -> Option<&dyn FlightObservers> {
        self.observers.as_ref().map(|h| h.0.as_ref())
    }

    /// Load `missions_dir/<name>.toml`.
    pub fn mission(&self, name: &str) -> anyhow::Result<Mission> {
        let path = self.missions_dir.join(format!("{name}.toml"));
        Ok(Mission::load(&path)?)
    }

    /// Default settings for a mission under this context.
    pub fn settings(&self, mission: &Mission, controller: ControllerSpec) -> FlightSettings {
        let mut s = FlightSettings::for_mission(mission, controller);
        s.saturation = self.saturation;
        s
    }

    pub fn out_path(&self, file: &str) -> PathBuf {
        self.out_dir.join(file)
    }
}

/// What an experiment produced.
#[derive(Debug, Default)]
pub struct Report {
    /// Tables and notes for the terminal.
    pub text: String,
    /// Files written.
    pub files: Vec<PathBuf>,
}

impl Report {
    /// A report with its text and no files yet.
    pub fn new(text: String) -> Self {
        Report {
            text,
            files: Vec::new(),
        }
    }

    /// Write `value` as `ctx.out_dir/file` and list the file.
    pub fn write_json(
        &mut self,
        ctx: &Context,
        file: &str,
        value: &serde_json::Value,
    ) -> anyhow::Result<()> {
        let path = ctx.out_path(file);
        super::output::write_json(&path, value)?;
        self.files.push(path);
        Ok(())
    }
}

/// Fly every `(mission, settings)` pair on all cores. Results come back in
/// input order, each flight independent and deterministic.
pub fn fly_all(
    params: &Params,
    jobs: &[(Mission, FlightSettings)],
    progress: bool,
) -> anyhow::Result<Vec<Flight>> {
    fly_all_observed(params, jobs, progress, None)
}

/// [`fly_all`], each flight reporting to its own observer from `observers`
/// (on the worker thread that flies it). The flights and their results do
/// not depend on the observers.
pub fn fly_all_observed(
    params: &Params,
    jobs: &[(Mission, FlightSettings)],
    progress: bool,
    observers: Option<&dyn FlightObservers>,
) -> anyhow::Result<Vec<Flight>> {
    fly_all_on(params, jobs, progress, observers, None)
}

/// [`fly_all_observed`] on `threads` worker threads (`None`: every core).
/// The flights and their order do not depend on the number of threads.
pub fn fly_all_on(
    params: &Params,
    jobs: &[(Mission, FlightSettings)],
    progress: bool,
    observers: Option<&dyn FlightObservers>,
    threads: Option<usize>,
) -> anyhow::Result<Vec<Flight>> {
    let bar = if progress {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} flights {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let feeds: Vec<Mutex<Option<Box<dyn FlightObserver>>>> = match observers {
        Some(o) => o
            .observers(params, jobs)
            .into_iter()
            .chain(std::iter::repeat_with(|| None))
            .take(jobs.len())
            .map(Mutex::new)
            .collect(),
        None => Vec::new(),
    };
    let fly_one = |i: usize| -> anyhow::Result<Flight> {
        let (mission, settings) = &jobs[i];
        let feed = feeds
            .get(i)
            .and_then(|m| m.lock().ok().and_then(|mut g| g.take()));
        let r = match feed {
            None => fly(params, mission, settings, true),
            Some(mut obs) => {
                let o: &mut dyn Observer = &mut *obs;
                let r = fly_observed(params, mission, settings, true, Some(o));
                obs.finish();
                r
            }
        }
        .map_err(anyhow::Error::from);
        if let Some(b) = &bar {
            b.inc(1);
        }
        r
    };
    // Work stealing: an idle core takes a waiting flight from a busy one, so
    // a batch of unequal flights (1 kHz beside 2 Hz) keeps every core busy
    // until the last flight. An indexed `collect` keeps input order.
    let fly_every = || -> Vec<anyhow::Result<Flight>> {
        (0..jobs.len()).into_par_iter().map(fly_one).collect()
    };
    let results = match threads {
        None => fly_every(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| anyhow::anyhow!("cannot start {n} flight workers: {e}"))?
            .install(fly_every),
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    results.into_iter().collect()
}

/// Relative difference `(ours - thesis) / |thesis|` in percent.
pub fn rel_diff_percent(ours: f64, thesis: f64) -> f64 {
    if thesis == 0.0 {
        f64::NAN
    } else {
        100.0 * (ours - thesis) / thesis.abs()
    }
}
