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

mod config;
pub mod figure;
mod record;
pub mod stats;
mod text;
mod verdict;

pub use config::{GainSet, ParetoConfig, Scenario, GUST_AMPLITUDE, HOVER_TURBULENCE_DURATION};
pub use record::Record;
pub use text::format_study;
pub use verdict::{SettingVerdict, Tally, Verdict};

use super::flight::ControllerSpec;
use super::runner::{Context, Report};
use crate::sensors::SensorSpec;
use crate::sim::environment::EnvironmentSpec;
use record::group;
use serde::Serialize;
use serde_json::json;
use verdict::verdict;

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
