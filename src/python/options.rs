//! The keyword arguments of `coreg.fly`, as JSON from the Python side, into
//! the command line's [`FlyOptions`]: each key is the flag of the same name
//! (underscores for dashes), each value the flag's value, so the checks and
//! their messages are the command line's.

use crate::control::gains::GainSourceKind;
use crate::experiments::fly_options::{
    ControllerChoice, FlyOptions, ReferenceChoice, SensorsChoice,
};
use crate::model::rotors::SaturationMode;
use crate::sensors::NoiseKind;
use anyhow::{bail, Context, Result};
use serde::Deserialize;
use std::path::Path;

/// The options as the Python side sends them; a missing key is the flag's default.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Options {
    controller: Option<String>,
    rate: Option<f64>,
    rate_ref: Option<f64>,
    gain_source: Option<GainSourceKind>,
    reference: Option<String>,
    traj_time: Option<f64>,
    traj_min_time: Option<bool>,
    pseudo: Option<bool>,
    rate_plan: Option<f64>,
    leg_time: Option<f64>,
    duration: Option<f64>,
    saturation: Option<SaturationMode>,
    rtol: Option<f64>,
    atol: Option<f64>,
    init: Option<Vec<String>>,
    ground: Option<bool>,
    seed: Option<u64>,
    wind: Option<String>,
    turbulence: Option<String>,
    turbulence_altitude: Option<f64>,
    gust: Option<Vec<String>>,
    kick: Option<Vec<String>>,
    sensors: Option<String>,
    noise: Option<NoiseKind>,
}

/// Parse the options of one flight of `mission` with `params`.
pub(crate) fn fly_options(json: &str, params: &Path, mission: &Path) -> Result<FlyOptions> {
    let o: Options = serde_json::from_str(json).context("flight options")?;
    let mut f = FlyOptions::new(mission.to_path_buf());
    f.params = params.to_path_buf();
    if let Some(c) = o.controller.as_deref() {
        f.controller = match c {
            "dlqr" => ControllerChoice::Dlqr,
            "coreg" => ControllerChoice::Coreg,
            other => bail!("controller {other:?}: expected \"dlqr\" or \"coreg\""),
        };
    }
    if let Some(r) = o.reference.as_deref() {
        f.reference = match r {
            "timed" => ReferenceChoice::Timed,
            "trajectory" => ReferenceChoice::Trajectory,
            other => bail!("reference {other:?}: expected \"timed\" or \"trajectory\""),
        };
    }
    if let Some(s) = o.sensors.as_deref() {
        f.sensors = Some(match s {
            "ideal" => SensorsChoice::Ideal,
            "mocap" => SensorsChoice::Mocap,
            other => bail!("sensors {other:?}: expected \"ideal\" or \"mocap\""),
        });
    }
    let set = |slot: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *slot = v;
        }
    };
    set(&mut f.rate, o.rate);
    set(&mut f.rtol, o.rtol);
    set(&mut f.atol, o.atol);
    f.rate_ref = o.rate_ref;
    f.gain_source = o.gain_source.unwrap_or(f.gain_source);
    f.saturation = o.saturation.unwrap_or(f.saturation);
    f.traj_time = o.traj_time;
    f.traj_min_time = o.traj_min_time.unwrap_or(false);
    f.pseudo = o.pseudo.unwrap_or(false);
    f.rate_plan = o.rate_plan;
    f.leg_time = o.leg_time;
    f.duration = o.duration;
    f.init = o.init.unwrap_or_default();
    f.ground = o.ground.unwrap_or(false);
    f.seed = o.seed;
    f.wind = o.wind;
    f.turbulence = o.turbulence;
    f.turbulence_altitude = o.turbulence_altitude;
    f.gust = o.gust.unwrap_or_default();
    f.kick = o.kick.unwrap_or_default();
    f.noise = o.noise;
    Ok(f)
}
