//! The study's size: the scenarios (mission x disturbance/noise level), the
//! fixed rates of the front, the rate references and the gain grid of
//! co-regulation. Fixed before any flight, so nothing is tuned on the outcome.

use crate::model::disturbance::DisturbanceSpec;
use crate::model::wind::{
    Gust, TurbulenceLevel, TurbulenceSpec, WindSpec, DEFAULT_TURBULENCE_ALTITUDE,
};
use crate::sensors::NoiseKind;
use serde::Serialize;

/// One mission under one disturbance/noise level.
#[derive(Debug, Clone, Serialize)]
pub struct Scenario {
    /// Mission file name under `missions/`.
    pub mission: String,
    /// Short name of the disturbance/noise level.
    pub disturbance: String,
    pub spec: DisturbanceSpec,
    /// Motion-capture noise (sensors and a Kalman estimator), or ideal
    /// full-state feedback.
    pub noise: Option<NoiseKind>,
    /// Stop time, s (None: the mission's duration).
    pub duration: Option<f64>,
}

impl Scenario {
    /// Whether the flights draw random numbers (turbulence or noise); a
    /// deterministic scenario is flown with one seed.
    pub fn is_random(&self) -> bool {
        self.spec.wind.turbulence.is_some() || self.noise.is_some()
    }
}

/// Scaling of the tuned co-regulation gains (`[cyber]` of the params file,
/// found by `coreg tune`).
#[derive(Debug, Clone, Serialize)]
pub struct GainSet {
    pub name: String,
    pub k_cp_scale: f64,
    pub k_c_scale: f64,
}

impl GainSet {
    fn new(name: &str, k_cp_scale: f64, k_c_scale: f64) -> Self {
        GainSet {
            name: name.into(),
            k_cp_scale,
            k_c_scale,
        }
    }
}

/// Size of the study.
#[derive(Debug, Clone, Serialize)]
pub struct ParetoConfig {
    pub scenarios: Vec<Scenario>,
    /// Fixed DLQR rates, Hz (the front).
    pub dlqr_rates: Vec<f64>,
    /// Co-regulation rate references, Hz.
    pub coreg_rate_refs: Vec<f64>,
    pub gain_sets: Vec<GainSet>,
    /// Seeds per point of a random scenario (seeds 1..=n).
    pub seeds: u64,
}

fn gust_spec(amplitude: f64) -> DisturbanceSpec {
    DisturbanceSpec {
        wind: WindSpec {
            gusts: vec![Gust {
                t: 3.0,
                amplitude: [amplitude, 0.0, 0.0],
                duration: 1.0,
            }],
            ..WindSpec::default()
        },
        kicks: Vec::new(),
    }
}

fn dryden_spec(level: TurbulenceLevel) -> DisturbanceSpec {
    DisturbanceSpec {
        wind: WindSpec {
            turbulence: Some(TurbulenceSpec {
                level,
                altitude: DEFAULT_TURBULENCE_ALTITUDE,
            }),
            ..WindSpec::default()
        },
        kicks: Vec::new(),
    }
}

fn scenario(
    mission: &str,
    disturbance: &str,
    spec: DisturbanceSpec,
    noise: Option<NoiseKind>,
    duration: Option<f64>,
) -> Scenario {
    Scenario {
        mission: mission.into(),
        disturbance: disturbance.into(),
        spec,
        noise,
        duration,
    }
}

/// The gust of the hover scenario: a 1-cosine of 4 m/s peak from the west,
/// 1 s long, at 3 s (a gust a small multirotor meets outdoors, well inside
/// what the vehicle can lean into).
pub const GUST_AMPLITUDE: f64 = 4.0;

/// Hover flights of the turbulence scenarios last this long, s: 20 s gives
/// the Dryden filters (correlation times of a few seconds at 1 m/s) time for
/// several independent gusts.
pub const HOVER_TURBULENCE_DURATION: f64 = 20.0;

impl Default for ParetoConfig {
    /// The default study: seven scenarios, eight fixed rates, five rate
    /// references times five gain sets, five seeds per random point.
    fn default() -> Self {
        let hd = Some(HOVER_TURBULENCE_DURATION);
        let gauss = Some(NoiseKind::Gaussian);
        ParetoConfig {
            scenarios: vec![
                scenario("hover", "gust", gust_spec(GUST_AMPLITUDE), None, None),
                scenario("hold_dash", "calm", DisturbanceSpec::default(), None, None),
                scenario(
                    "hover",
                    "dryden_light",
                    dryden_spec(TurbulenceLevel::Light),
                    None,
                    hd,
                ),
                scenario(
                    "hover",
                    "dryden_moderate",
                    dryden_spec(TurbulenceLevel::Moderate),
                    None,
                    hd,
                ),
                scenario("hover", "noise", DisturbanceSpec::default(), gauss, hd),
                scenario(
                    "hover",
                    "dryden_light+noise",
                    dryden_spec(TurbulenceLevel::Light),
                    gauss,
                    hd,
                ),
                scenario(
                    "hold_dash",
                    "dryden_light",
                    dryden_spec(TurbulenceLevel::Light),
                    None,
                    None,
                ),
            ],
            dlqr_rates: vec![8.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0, 200.0],
            coreg_rate_refs: vec![10.0, 15.0, 20.0, 30.0, 50.0],
            gain_sets: vec![
                GainSet::new("tuned", 1.0, 1.0),
                GainSet::new("k_cp/2", 0.5, 1.0),
                GainSet::new("k_cp*2", 2.0, 1.0),
                GainSet::new("k_c/2", 1.0, 0.5),
                GainSet::new("k_c*2", 1.0, 2.0),
            ],
            seeds: 5,
        }
    }
}

impl ParetoConfig {
    /// The same study with `seeds` seeds per point of a random scenario
    /// (seeds 1..=`seeds`; a deterministic scenario is still flown once).
    /// More seeds narrow the 95 % intervals of the verdicts, roughly as
    /// 1 / sqrt(seeds), and multiply the random scenarios' flights.
    pub fn with_seeds(self, seeds: u64) -> Self {
        ParetoConfig { seeds, ..self }
    }
}
