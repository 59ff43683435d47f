//! `coreg experiment pareto`: the compute-vs-error front of fixed-rate DLQR
//! (a sweep of rates) against co-regulation (a sweep of rate references and
//! of the gains k_cp, k_c around the tuned ones), per mission and
//! disturbance/noise level, with several seeds per point.
//!
//! The question is the thesis's premise (section 4.1): the rate rises when
//! the vehicle needs it and falls when it does not, so at equal average
//! computation (CR, eq. 4.2) co-regulation should leave less error than a
//! fixed rate. For each co-regulated setting the fixed-rate front is
//! interpolated at the setting's measured CR, per seed (the same seed is the
//! same wind and noise for every controller, so the comparison is paired),
//! and the relative difference in PSE and TE is reported with a 95 %
//! interval over the seeds. Nothing here is tuned on the outcome: the gain
//! grid is fixed before the flights, and every setting is reported.

pub mod figure;
pub mod stats;

use super::flight::{ControllerSpec, Flight};
use super::runner::{Context, Report};
use crate::metrics::pse::pse_flight_maxima;
use crate::metrics::MetricConfig;
use crate::model::disturbance::DisturbanceSpec;
use crate::model::wind::{
    Gust, TurbulenceLevel, TurbulenceSpec, WindSpec, DEFAULT_TURBULENCE_ALTITUDE,
};
use crate::sensors::{NoiseKind, SensorSpec};
use crate::sim::environment::EnvironmentSpec;
use serde::Serialize;
use serde_json::json;
use stats::{compare, mean_ci, Comparison, Finding};
use std::fmt::Write as _;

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

/// One point of the study: a controller setting on a scenario, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    pub mission: String,
    pub disturbance: String,
    /// `dlqr` or `coreg`.
    pub controller: String,
    pub settings: serde_json::Value,
    pub seeds: Vec<u64>,
    /// Means over the seeds that kept control, and the half-widths of their
    /// 95 % intervals (Student's t; 0 for a deterministic one-seed point).
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "PSE")]
    pub pse: f64,
    /// PSE with `X_p,j,max` the flight's own state maxima (eq. 4.3, second
    /// reading, [`crate::metrics::pse`]).
    #[serde(rename = "PSE_flight_maxima")]
    pub pse_fm: f64,
    #[serde(rename = "TE")]
    pub te: f64,
    #[serde(rename = "MXP")]
    pub mxp: f64,
    #[serde(rename = "CR_ci")]
    pub cr_ci: f64,
    #[serde(rename = "PSE_ci")]
    pub pse_ci: f64,
    #[serde(rename = "PSE_flight_maxima_ci")]
    pub pse_fm_ci: f64,
    #[serde(rename = "TE_ci")]
    pub te_ci: f64,
    #[serde(rename = "MXP_ci")]
    pub mxp_ci: f64,
    /// Mean control CPU time per flight (monotonic clock, sum over the
    /// control steps), s: noisy on a shared machine, reported beside CR.
    pub control_cpu_s: f64,
    /// Seeds on which the flight lost control (left out of the means).
    pub lost_control: usize,
    /// Per seed, for the paired comparison: CR, PSE, TE (NaN if lost).
    #[serde(skip)]
    per_seed: Vec<[f64; 3]>,
}

fn record(
    sc: &Scenario,
    controller: &str,
    settings: serde_json::Value,
    seeds: &[u64],
    flights: &[&Flight],
    params: &crate::model::Params,
) -> Record {
    let exact = !sc.is_random();
    let ok: Vec<&&Flight> = flights
        .iter()
        .filter(|f| f.record.outcome.completed())
        .collect();
    let col = |g: &dyn Fn(&Flight) -> f64| -> (f64, f64) {
        let v: Vec<f64> = ok.iter().map(|f| g(f)).collect();
        mean_ci(&v, exact)
    };
    let cfg = MetricConfig::default();
    let (cr, cr_ci) = col(&|f| f.metrics.cr);
    let (pse, pse_ci) = col(&|f| f.metrics.pse);
    let (pse_fm, pse_fm_ci) = col(&|f| pse_flight_maxima(&f.record, &params.vehicle, &cfg));
    let (te, te_ci) = col(&|f| f.metrics.te);
    let (mxp, mxp_ci) = col(&|f| f.metrics.mxp);
    let cpu = flights
        .iter()
        .map(|f| f.record.holds.iter().map(|h| h.exec_time).sum::<f64>())
        .sum::<f64>()
        / flights.len().max(1) as f64;
    let per_seed = flights
        .iter()
        .map(|f| {
            if f.record.outcome.completed() {
                [f.metrics.cr, f.metrics.pse, f.metrics.te]
            } else {
                [f64::NAN; 3]
            }
        })
        .collect();
    Record {
        mission: sc.mission.clone(),
        disturbance: sc.disturbance.clone(),
        controller: controller.into(),
        settings,
        seeds: seeds.to_vec(),
        cr,
        pse,
        pse_fm,
        te,
        mxp,
        cr_ci,
        pse_ci,
        pse_fm_ci,
        te_ci,
        mxp_ci,
        control_cpu_s: cpu,
        lost_control: flights.len() - ok.len(),
        per_seed,
    }
}

/// One co-regulated setting against the fixed-rate front of its scenario.
#[derive(Debug, Clone, Serialize)]
pub struct SettingVerdict {
    pub settings: serde_json::Value,
    #[serde(rename = "CR")]
    pub cr: f64,
    #[serde(rename = "PSE")]
    pub pse: Comparison,
    #[serde(rename = "TE")]
    pub te: Comparison,
}

/// Counts of findings over a scenario's co-regulated settings.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Tally {
    pub lower: usize,
    pub higher: usize,
    pub equivalent: usize,
    pub inconclusive: usize,
    pub out_of_range: usize,
}

impl Tally {
    fn add(&mut self, f: Finding) {
        match f {
            Finding::Lower => self.lower += 1,
            Finding::Higher => self.higher += 1,
            Finding::Equivalent => self.equivalent += 1,
            Finding::Inconclusive => self.inconclusive += 1,
            Finding::OutOfRange => self.out_of_range += 1,
        }
    }

    /// One word: `lower` / `higher` / `equivalent` if every comparable
    /// setting agrees, `none comparable`, else `mixed`.
    pub fn word(&self) -> &'static str {
        let comparable = self.lower + self.higher + self.equivalent + self.inconclusive;
        if comparable == 0 {
            "none comparable"
        } else if self.lower == comparable {
            "lower"
        } else if self.higher == comparable {
            "higher"
        } else if self.equivalent == comparable {
            "equivalent"
        } else {
            "mixed"
        }
    }
}

/// The verdict of one mission/disturbance.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub mission: String,
    pub disturbance: String,
    pub settings: Vec<SettingVerdict>,
    /// Over every co-regulated setting.
    pub pse_all: Tally,
    pub te_all: Tally,
    /// Over the tuned gains only (one setting per rate reference).
    pub pse_tuned: Tally,
    pub te_tuned: Tally,
    /// Mean relative difference of the tuned settings that are comparable,
    /// percent (negative: co-regulation lower).
    pub pse_tuned_mean_percent: f64,
    pub te_tuned_mean_percent: f64,
    /// Largest `|average rate - rate reference| / rate reference` over the
    /// co-regulated settings, percent: how far the rate moved at all.
    pub max_rate_offset_percent: f64,
}

/// Everything the study produced.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    pub config: ParetoConfig,
    pub records: Vec<Record>,
    pub verdicts: Vec<Verdict>,
}

fn seeds_of(sc: &Scenario, n: u64) -> Vec<u64> {
    if sc.is_random() {
        (1..=n.max(1)).collect()
    } else {
        vec![0]
    }
}

/// Fly the study. Every flight goes through the context's parallel runner.
pub fn study(ctx: &Context, cfg: &ParetoConfig) -> anyhow::Result<Study> {
    let base_cyber = ctx
        .params
        .cyber
        .clone()
        .ok_or_else(|| anyhow::anyhow!("pareto: the params file has no [cyber] table"))?;
    let sensor_params = ctx.params.sensors.unwrap_or_default();
    let missions = cfg
        .scenarios
        .iter()
        .map(|sc| ctx.mission(&sc.mission))
        .collect::<Result<Vec<_>, _>>()?;
    let job = |si: usize, seed: u64, c: ControllerSpec| {
        let sc = &cfg.scenarios[si];
        let m = &missions[si];
        let mut s = ctx.settings(m, c);
        if let Some(d) = sc.duration {
            s.duration = d;
        }
        s.environment = Some(EnvironmentSpec {
            seed,
            disturbance: sc.spec.clone(),
            sensors: match sc.noise {
                None => SensorSpec::Ideal,
                Some(noise) => SensorSpec::Mocap {
                    noise,
                    params: sensor_params,
                },
            },
        });
        (m.clone(), s)
    };
    // Fixed-rate flights: every scenario x rate x seed in one batch.
    let mut jobs = Vec::new();
    let mut index = Vec::new();
    for (si, sc) in cfg.scenarios.iter().enumerate() {
        for &r in &cfg.dlqr_rates {
            for &seed in &seeds_of(sc, cfg.seeds) {
                jobs.push(job(si, seed, ControllerSpec::Dlqr { rate_hz: r }));
                index.push((si, json!({"rate_hz": r})));
            }
        }
    }
    let dlqr = ctx.fly_all(&jobs)?;
    let mut records = group(cfg, &index, &dlqr, "dlqr", &ctx.params);
    // Co-regulated flights: one batch per gain set (the gains are params).
    let mut coreg_records = Vec::new();
    for gs in &cfg.gain_sets {
        let mut c = ctx.clone();
        let mut cyber = base_cyber.clone();
        for k in &mut cyber.k_cp {
            *k *= gs.k_cp_scale;
        }
        cyber.k_c *= gs.k_c_scale;
        c.params.cyber = Some(cyber);
        let mut jobs = Vec::new();
        let mut index = Vec::new();
        for (si, sc) in cfg.scenarios.iter().enumerate() {
            for &r in &cfg.coreg_rate_refs {
                for &seed in &seeds_of(sc, cfg.seeds) {
                    let spec = ControllerSpec::Coreg {
                        rate_ref_hz: r,
                        gains: ctx.gains,
                    };
                    jobs.push(job(si, seed, spec));
                    index.push((
                        si,
                        json!({"rate_ref_hz": r, "gains": gs.name, "k_cp_scale": gs.k_cp_scale,
                               "k_c_scale": gs.k_c_scale, "gain_source": ctx.gains}),
                    ));
                }
            }
        }
        let flights = c.fly_all(&jobs)?;
        coreg_records.extend(group(cfg, &index, &flights, "coreg", &c.params));
    }
    let verdicts = cfg
        .scenarios
        .iter()
        .map(|sc| verdict(sc, &records, &coreg_records, base_cyber.rate_max))
        .collect();
    records.extend(coreg_records);
    Ok(Study {
        config: cfg.clone(),
        records,
        verdicts,
    })
}

/// Consecutive flights with the same scenario and settings form one record.
fn group(
    cfg: &ParetoConfig,
    index: &[(usize, serde_json::Value)],
    flights: &[Flight],
    controller: &str,
    params: &crate::model::Params,
) -> Vec<Record> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flights.len() {
        let (si, settings) = &index[i];
        let mut j = i;
        while j < flights.len() && index[j].0 == *si && index[j].1 == *settings {
            j += 1;
        }
        let sc = &cfg.scenarios[*si];
        let seeds: Vec<u64> = flights[i..j]
            .iter()
            .map(|f| f.settings.environment.as_ref().map(|e| e.seed).unwrap_or(0))
            .collect();
        let fl: Vec<&Flight> = flights[i..j].iter().collect();
        out.push(record(
            sc,
            controller,
            settings.clone(),
            &seeds,
            &fl,
            params,
        ));
        i = j;
    }
    out
}

fn verdict(sc: &Scenario, dlqr: &[Record], coreg: &[Record], rate_max: f64) -> Verdict {
    let mine = |r: &&Record| r.mission == sc.mission && r.disturbance == sc.disturbance;
    let front: Vec<&Record> = dlqr.iter().filter(mine).collect();
    let n_seeds = front.first().map(|r| r.per_seed.len()).unwrap_or(0);
    let fronts = |k: usize| -> Vec<Vec<(f64, f64)>> {
        (0..n_seeds)
            .map(|s| {
                front
                    .iter()
                    .map(|r| (r.per_seed[s][0], r.per_seed[s][k]))
                    .collect()
            })
            .collect()
    };
    let (pse_fronts, te_fronts) = (fronts(1), fronts(2));
    let exact = !sc.is_random();
    let mut v = Verdict {
        mission: sc.mission.clone(),
        disturbance: sc.disturbance.clone(),
        settings: Vec::new(),
        pse_all: Tally::default(),
        te_all: Tally::default(),
        pse_tuned: Tally::default(),
        te_tuned: Tally::default(),
        pse_tuned_mean_percent: f64::NAN,
        te_tuned_mean_percent: f64::NAN,
        max_rate_offset_percent: 0.0,
    };
    let (mut pse_t, mut te_t) = (Vec::new(), Vec::new());
    for r in coreg.iter().filter(mine) {
        let cr: Vec<f64> = r.per_seed.iter().map(|p| p[0]).collect();
        let pick = |k: usize| -> Vec<f64> { r.per_seed.iter().map(|p| p[k]).collect() };
        let pse = compare(&pick(1), &cr, &pse_fronts, exact);
        let te = compare(&pick(2), &cr, &te_fronts, exact);
        if let Some(r_ref) = r.settings["rate_ref_hz"].as_f64() {
            let off = 100.0 * (r.cr * rate_max - r_ref).abs() / r_ref;
            v.max_rate_offset_percent = v.max_rate_offset_percent.max(off);
        }
        v.pse_all.add(pse.finding);
        v.te_all.add(te.finding);
        if r.settings["gains"] == "tuned" {
            v.pse_tuned.add(pse.finding);
            v.te_tuned.add(te.finding);
            pse_t.push(pse.rel_diff_percent);
            te_t.push(te.rel_diff_percent);
        }
        v.settings.push(SettingVerdict {
            settings: r.settings.clone(),
            cr: r.cr,
            pse,
            te,
        });
    }
    let mean = |v: &[f64]| {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if f.is_empty() {
            f64::NAN
        } else {
            f.iter().sum::<f64>() / f.len() as f64
        }
    };
    v.pse_tuned_mean_percent = mean(&pse_t);
    v.te_tuned_mean_percent = mean(&te_t);
    v
}

fn tally_text(t: &Tally) -> String {
    format!(
        "{} (lower {}, higher {}, within ±1 % {}, inconclusive {}, not comparable {})",
        t.word(),
        t.lower,
        t.higher,
        t.equivalent,
        t.inconclusive,
        t.out_of_range
    )
}

fn cmp_text(c: &Comparison) -> String {
    if c.finding == Finding::OutOfRange {
        return format!("{:>24}", "not comparable");
    }
    let tag = match c.finding {
        Finding::Lower => "lower",
        Finding::Higher => "higher",
        Finding::Equivalent => "equal",
        _ => "~",
    };
    format!(
        "{:>+7.1} % ± {:>5.1} {:<6}",
        c.rel_diff_percent, c.ci_percent, tag
    )
}

/// The study as text: per scenario, the front, the settings against it, and
/// the verdict.
pub fn format_study(s: &Study) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "pareto: co-regulation vs fixed-rate DLQR at equal CR (eq. 4.2); per seed, the DLQR front interpolated in ln CR at co-regulation's measured CR;\n  differences (co-reg - front) / front with 95 % intervals over seeds (Student's t; deterministic scenarios: one flight, no interval)"
    );
    for v in &s.verdicts {
        let _ = writeln!(t, "\n{} / {}", v.mission, v.disturbance);
        for r in s
            .records
            .iter()
            .filter(|r| r.mission == v.mission && r.disturbance == v.disturbance)
            .filter(|r| r.controller == "dlqr")
        {
            let _ = writeln!(
                t,
                "  DLQR {:>6} Hz  CR {:.4}  PSE {:.4e} ± {:.1e}  PSE_fm {:.4}  TE {:.4} ± {:.4}  MXP {:.1}{}",
                r.settings["rate_hz"],
                r.cr,
                r.pse,
                r.pse_ci,
                r.pse_fm,
                r.te,
                r.te_ci,
                r.mxp,
                if r.lost_control > 0 {
                    format!("  lost control on {} of {} seeds", r.lost_control, r.seeds.len())
                } else {
                    String::new()
                }
            );
        }
        let _ = writeln!(
            t,
            "  {:<28} {:>7} {:>24} {:>24}",
            "co-regulation (ref, gains)", "CR", "PSE vs front", "TE vs front"
        );
        for sv in &v.settings {
            let _ = writeln!(
                t,
                "  {:<28} {:>7.4} {} {}",
                format!(
                    "{} Hz {}",
                    sv.settings["rate_ref_hz"],
                    sv.settings["gains"].as_str().unwrap_or("")
                ),
                sv.cr,
                cmp_text(&sv.pse),
                cmp_text(&sv.te)
            );
        }
        for (metric, all, tuned, mean) in [
            ("PSE", &v.pse_all, &v.pse_tuned, v.pse_tuned_mean_percent),
            ("TE", &v.te_all, &v.te_tuned, v.te_tuned_mean_percent),
        ] {
            let _ = writeln!(
                t,
                "  VERDICT {} / {}: at equal CR co-regulation's {metric} is {} over all settings; tuned gains: {}, mean {mean:+.1} %",
                v.mission,
                v.disturbance,
                tally_text(all),
                tally_text(tuned),
            );
        }
        let _ = writeln!(
            t,
            "  (co-regulation's average rate stayed within {:.1} % of its reference in every setting)",
            v.max_rate_offset_percent
        );
    }
    t
}

/// `coreg experiment pareto` at the default size.
pub fn pareto(ctx: &Context) -> anyhow::Result<Report> {
    run(ctx, &ParetoConfig::default())
}

/// The study at a given size, with its text, `pareto.json` and the PNGs.
pub fn run(ctx: &Context, cfg: &ParetoConfig) -> anyhow::Result<Report> {
    let s = study(ctx, cfg)?;
    let mut report = Report::new(format_study(&s));
    report.write_json(
        ctx,
        "pareto.json",
        &json!({"experiment": "pareto", "saturation": ctx.saturation, "gain_source": ctx.gains,
                "config": s.config, "records": s.records, "verdicts": s.verdicts}),
    )?;
    if ctx.figures {
        for (metric, file) in [("PSE", "pareto-pse.png"), ("TE", "pareto-te.png")] {
            let path = ctx.out_path(file);
            figure::fronts_figure(&path, &s, metric)?;
            report.files.push(path);
        }
    }
    Ok(report)
}
