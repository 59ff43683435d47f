//! `coreg experiment pareto` at a small size: the verdicts measured at the
//! default size, asserted with their reasons, and the mechanisms (gust,
//! noise) shown to be what the comparison rests on.

use crate::common::ctx;
use coreg::experiments::pareto::stats::Finding;
use coreg::experiments::pareto::{run, study, GainSet, ParetoConfig, Scenario};
use coreg::model::disturbance::DisturbanceSpec;
use coreg::sensors::NoiseKind;

fn small(scenarios: Vec<Scenario>, seeds: u64) -> ParetoConfig {
    ParetoConfig {
        scenarios,
        dlqr_rates: vec![10.0, 15.0, 20.0, 30.0],
        coreg_rate_refs: vec![15.0, 20.0],
        gain_sets: vec![GainSet {
            name: "tuned".into(),
            k_cp_scale: 1.0,
            k_c_scale: 1.0,
        }],
        seeds,
    }
}

fn hover(disturbance: &str, spec: DisturbanceSpec, noise: Option<NoiseKind>) -> Scenario {
    let d = ParetoConfig::default();
    let mut s = d.scenarios[0].clone();
    s.disturbance = disturbance.into();
    s.spec = spec;
    s.noise = noise;
    s.duration = Some(10.0);
    s
}

/// Hover with a 1-cosine gust: co-regulation's PSE and TE at equal CR are
/// within 1 % of the fixed-rate front (measured at the default size: +0.0 to
/// +0.5 %, never lower). The reason: the gust moves the vehicle by
/// millimetres, the rate law's k_cp |X_p - X_p,ref| term is then tiny, and
/// the rate stays within about 1 % of its reference, so co-regulation flies
/// as fixed-rate DLQR at that rate. Zeroing the gust removes the error
/// altogether (PSE 0 for every controller): the gust is the whole mechanism.
#[test]
fn gusted_hover_coregulation_equals_the_fixed_rate_front() {
    let d = ParetoConfig::default();
    let gust = d.scenarios[0].clone();
    assert_eq!(gust.disturbance, "gust");
    let calm = hover("calm", DisturbanceSpec::default(), None);
    let s = study(&ctx(), &small(vec![gust, calm], 1)).unwrap();
    let v = &s.verdicts[0];
    eprintln!("{}", coreg::experiments::pareto::format_study(&s));
    for sv in &v.settings {
        assert_eq!(sv.pse.finding, Finding::Equivalent, "PSE {:?}", sv.pse);
        assert_eq!(sv.te.finding, Finding::Equivalent, "TE {:?}", sv.te);
    }
    assert!(
        v.max_rate_offset_percent < 2.0,
        "rate moved {} %",
        v.max_rate_offset_percent
    );
    // The gust makes the error, and a faster fixed rate rejects it better.
    let dlqr = |dist: &str, hz: f64| {
        s.records
            .iter()
            .find(|r| {
                r.disturbance == dist && r.controller == "dlqr" && r.settings["rate_hz"] == hz
            })
            .unwrap()
            .pse
    };
    assert!(dlqr("gust", 10.0) > 1.2 * dlqr("gust", 30.0));
    for r in s.records.iter().filter(|r| r.disturbance == "calm") {
        assert_eq!(r.pse, 0.0, "calm hover {} {}", r.controller, r.settings);
    }
}

/// Sensor noise on a hover: the seeds give different flights, so the
/// intervals are wider than zero, and co-regulation is not lower than the
/// front with confidence (measured at the default size: 21 of 25 settings
/// inconclusive, tuned gains -0.9 % on average). Without noise (ideal
/// sensors, calm) the same flights are deterministic: one seed, zero width.
#[test]
fn noisy_hover_has_seed_spread_and_no_confident_gain() {
    let noisy = hover(
        "noise",
        DisturbanceSpec::default(),
        Some(NoiseKind::Gaussian),
    );
    let s = study(&ctx(), &small(vec![noisy], 3)).unwrap();
    let v = &s.verdicts[0];
    for r in &s.records {
        assert_eq!(r.seeds, vec![1, 2, 3]);
        assert!(
            r.pse_ci > 0.0,
            "{} {}: no spread over seeds",
            r.controller,
            r.settings
        );
    }
    assert_eq!(v.pse_tuned.lower, 0, "{:?}", v.pse_tuned);
    let quiet = hover("calm", DisturbanceSpec::default(), None);
    let s = study(&ctx(), &small(vec![quiet], 3)).unwrap();
    assert!(s
        .records
        .iter()
        .all(|r| r.seeds == vec![0] && r.pse_ci == 0.0));
}

/// `pareto.json` has one record per (mission, disturbance, controller,
/// setting) with the fields of the study, both PSE normalisations, and a
/// verdict per scenario.
#[test]
fn pareto_json_has_the_record_fields() {
    let mut c = ctx();
    let dir = std::env::temp_dir().join(format!("coreg-pareto-{}", std::process::id()));
    c.out_dir = dir.clone();
    let cfg = small(vec![ParetoConfig::default().scenarios[0].clone()], 1);
    let report = run(&c, &cfg).unwrap();
    assert!(report.text.contains("VERDICT hover / gust"));
    let text = std::fs::read_to_string(dir.join("pareto.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let records = j["records"].as_array().unwrap();
    assert_eq!(records.len(), 4 + 2);
    for key in [
        "mission",
        "disturbance",
        "controller",
        "settings",
        "seeds",
        "CR",
        "PSE",
        "TE",
        "MXP",
        "CR_ci",
        "PSE_ci",
        "TE_ci",
        "MXP_ci",
        "PSE_flight_maxima",
    ] {
        assert!(records[0].get(key).is_some(), "record lacks {key}");
    }
    assert_eq!(j["verdicts"].as_array().unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}
