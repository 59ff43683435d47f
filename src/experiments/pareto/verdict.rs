//! The verdict of a scenario: every co-regulated setting against the
//! fixed-rate front interpolated at its measured CR, per seed (paired), and
//! the tallies of those findings.

use super::config::Scenario;
use super::record::Record;
use super::stats::{compare, Comparison, Finding};
use serde::Serialize;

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
    /// Whether the scenario draws random numbers (turbulence, noise), so
    /// that its points are flown over several seeds.
    pub random: bool,
    /// Seeds flown per point (1 for a deterministic scenario): the sample
    /// the intervals are taken over.
    pub seeds: usize,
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

pub(super) fn verdict(sc: &Scenario, dlqr: &[Record], coreg: &[Record], rate_max: f64) -> Verdict {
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
        random: sc.is_random(),
        seeds: n_seeds,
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
