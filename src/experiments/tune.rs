//! `coreg tune`: a reproducible search for the co-regulation gains k_cp, k_c
//! (the thesis tuned them by hand and did not print them, section 4.3.1).
//!
//! Search space: `k_cp` on the three position errors (one shared value,
//! Hz/s per m), `k_cp` on the three attitude errors (Hz/s per rad), and
//! `k_c` (1/s), all searched in log10 space by Nelder-Mead from a fixed
//! starting simplex (deterministic: same inputs, same result).
//!
//! Cost, for a rate reference `x_c,ref` and weight `w`, over the step and the
//! five-waypoint mission (`m`):
//! `J = sum_m PSE_m / PSE_m(DLQR @ x_c,ref) + w * sum_m CR_m / CR_m(DLQR @ x_c,ref)`
//! i.e. state error and computation, each relative to a fixed-rate DLQR at the
//! reference rate. A flight that loses control costs 1e6.

use super::flight::{fly, ControllerSpec, FlightSettings};
use super::runner::Context;
use crate::control::gains::GainSourceKind;
use crate::guidance::mission::Mission;
use crate::model::{CyberParams, Params};
use serde::Serialize;

/// Settings of a tuning run.
#[derive(Debug, Clone, Serialize)]
pub struct TuneSettings {
    pub rate_ref: f64,
    /// Weight of the CR term.
    pub cr_weight: f64,
    pub max_evaluations: usize,
    pub gains: GainSourceKind,
}

impl TuneSettings {
    /// Refuse a rate reference outside the plant's [1, 1000] Hz or a negative
    /// or non-finite CR weight, naming the flag (messages shared by `coreg
    /// tune` and the Python package).
    pub fn check(&self) -> anyhow::Result<()> {
        if !(self.rate_ref.is_finite() && (1.0..=1000.0).contains(&self.rate_ref)) {
            anyhow::bail!("--rate-ref {}: must lie in [1, 1000] Hz", self.rate_ref);
        }
        if !(self.cr_weight.is_finite() && self.cr_weight >= 0.0) {
            anyhow::bail!(
                "--cr-weight {}: must be a non-negative number",
                self.cr_weight
            );
        }
        Ok(())
    }
}

/// The outcome of a tuning run.
#[derive(Debug, Clone, Serialize)]
pub struct TuneResult {
    pub k_cp_position: f64,
    pub k_cp_attitude: f64,
    pub k_c: f64,
    pub cost: f64,
    pub evaluations: usize,
    /// `(pse_step, pse_traj, cr_step, cr_traj)` of the best gains.
    pub best_terms: [f64; 4],
    /// Same terms for the DLQR baseline at the reference rate.
    pub baseline_terms: [f64; 4],
}

/// The cyber parameters for a point of the search space.
pub fn cyber_for(base: &CyberParams, k_pos: f64, k_att: f64, k_c: f64) -> CyberParams {
    let mut c = base.clone();
    c.k_cp = [0.0; 12];
    for i in 0..3 {
        c.k_cp[i] = k_pos;
        c.k_cp[3 + i] = k_att;
    }
    c.k_c = k_c;
    c
}

fn terms(
    params: &Params,
    missions: &[Mission; 2],
    settings: &[FlightSettings; 2],
) -> Option<[f64; 4]> {
    let mut out = [0.0; 4];
    for i in 0..2 {
        let f = fly(params, &missions[i], &settings[i], false).ok()?;
        if !f.record.outcome.completed() {
            return None;
        }
        out[i] = f.metrics.pse;
        out[2 + i] = f.metrics.cr;
    }
    Some(out)
}

/// The cost `J` of the module documentation as a function of the gains,
/// with the DLQR baseline flown once. `coreg tune` minimises it by
/// Nelder-Mead; the Python package's `coreg.tune` hands the same function to
/// Ray Tune, so both searches score a point identically.
pub struct TuneObjective {
    params: Params,
    base: CyberParams,
    missions: [Mission; 2],
    settings: [FlightSettings; 2],
    baseline: [f64; 4],
    cr_weight: f64,
}

impl TuneObjective {
    /// Load the step and five-waypoint missions from `ctx`, fly the DLQR
    /// baseline at `s.rate_ref`, and set up the co-regulated flights.
    pub fn new(ctx: &Context, s: &TuneSettings) -> anyhow::Result<Self> {
        s.check()?;
        let base = ctx.params.cyber.clone().ok_or_else(|| {
            anyhow::anyhow!("the params file has no [cyber] section to start from")
        })?;
        let missions = [ctx.mission("step")?, ctx.mission("five_waypoint")?];
        let dlqr = ControllerSpec::Dlqr {
            rate_hz: s.rate_ref,
        };
        let base_settings = [
            ctx.settings(&missions[0], dlqr.clone()),
            ctx.settings(&missions[1], dlqr),
        ];
        let baseline = terms(&ctx.params, &missions, &base_settings).ok_or_else(|| {
            anyhow::anyhow!(
                "DLQR at the reference rate {} Hz does not fly both missions",
                s.rate_ref
            )
        })?;
        let coreg = ControllerSpec::Coreg {
            rate_ref_hz: s.rate_ref,
            gains: s.gains,
        };
        let settings = [
            ctx.settings(&missions[0], coreg.clone()),
            ctx.settings(&missions[1], coreg),
        ];
        Ok(TuneObjective {
            params: ctx.params.clone(),
            base,
            missions,
            settings,
            baseline,
            cr_weight: s.cr_weight,
        })
    }

    /// `(pse_step, pse_traj, cr_step, cr_traj)` of DLQR at the reference rate.
    pub fn baseline(&self) -> [f64; 4] {
        self.baseline
    }

    /// `J` and its four terms for the gains `k_cp` on the position errors
    /// (Hz/s per m), on the attitude errors (Hz/s per rad) and `k_c` (1/s).
    /// A flight that loses control costs 1e6, with NaN terms.
    pub fn cost(&self, k_pos: f64, k_att: f64, k_c: f64) -> (f64, [f64; 4]) {
        let mut p = self.params.clone();
        p.cyber = Some(cyber_for(&self.base, k_pos, k_att, k_c));
        match terms(&p, &self.missions, &self.settings) {
            Some(t) => {
                let b = &self.baseline;
                let j = t[0] / b[0] + t[1] / b[1] + self.cr_weight * (t[2] / b[2] + t[3] / b[3]);
                (j, t)
            }
            None => (LOST_CONTROL_COST, [f64::NAN; 4]),
        }
    }
}

/// The cost of gains whose flight loses control.
pub const LOST_CONTROL_COST: f64 = 1e6;

/// Run the search.
pub fn tune(ctx: &Context, s: &TuneSettings) -> anyhow::Result<TuneResult> {
    let objective = TuneObjective::new(ctx, s)?;
    let evaluate =
        |x: &[f64; 3]| objective.cost(10f64.powf(x[0]), 10f64.powf(x[1]), 10f64.powf(x[2]));
    // Start: k_pos 10, k_att 10, k_c 2, steps of one decade.
    let start = [1.0, 1.0, 0.3];
    let (best, cost, evals, best_terms) = nelder_mead(evaluate, start, 1.0, s.max_evaluations);
    Ok(TuneResult {
        k_cp_position: 10f64.powf(best[0]),
        k_cp_attitude: 10f64.powf(best[1]),
        k_c: 10f64.powf(best[2]),
        cost,
        evaluations: evals,
        best_terms,
        baseline_terms: objective.baseline(),
    })
}

/// Plain Nelder-Mead (standard coefficients 1, 2, 0.5, 0.5) over 3 variables.
/// Returns the best point, its cost, the number of evaluations and the
/// evaluation's extra data.
pub fn nelder_mead<F, T: Copy>(
    f: F,
    start: [f64; 3],
    step: f64,
    max_evals: usize,
) -> ([f64; 3], f64, usize, T)
where
    F: Fn(&[f64; 3]) -> (f64, T),
{
    let mut simplex: Vec<([f64; 3], f64, T)> = Vec::with_capacity(4);
    let mut evals = 0;
    let eval = |x: [f64; 3], evals: &mut usize| {
        *evals += 1;
        let (c, t) = f(&x);
        (x, c, t)
    };
    simplex.push(eval(start, &mut evals));
    for i in 0..3 {
        let mut x = start;
        x[i] += step;
        simplex.push(eval(x, &mut evals));
    }
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[3].1 - simplex[0].1).abs() < 1e-4 * simplex[0].1.abs().max(1e-12) {
            break;
        }
        let mut centroid = [0.0; 3];
        for p in &simplex[..3] {
            for i in 0..3 {
                centroid[i] += p.0[i] / 3.0;
            }
        }
        let along = |coef: f64| {
            let mut x = [0.0; 3];
            for i in 0..3 {
                x[i] = centroid[i] + coef * (simplex[3].0[i] - centroid[i]);
            }
            x
        };
        let r = eval(along(-1.0), &mut evals);
        if r.1 < simplex[0].1 {
            let e = eval(along(-2.0), &mut evals);
            simplex[3] = if e.1 < r.1 { e } else { r };
        } else if r.1 < simplex[2].1 {
            simplex[3] = r;
        } else {
            let c = if r.1 < simplex[3].1 {
                eval(along(-0.5), &mut evals)
            } else {
                eval(along(0.5), &mut evals)
            };
            if c.1 < simplex[3].1.min(r.1) {
                simplex[3] = c;
            } else {
                let best = simplex[0].0;
                for p in simplex.iter_mut().skip(1) {
                    let mut x = [0.0; 3];
                    for i in 0..3 {
                        x[i] = best[i] + 0.5 * (p.0[i] - best[i]);
                    }
                    *p = eval(x, &mut evals);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    (simplex[0].0, simplex[0].1, evals, simplex[0].2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let f = |x: &[f64; 3]| {
            (
                (x[0] - 1.0).powi(2) + 2.0 * (x[1] + 0.5).powi(2) + 3.0 * (x[2] - 2.0).powi(2),
                (),
            )
        };
        let (x, c, _, _) = nelder_mead(f, [0.0, 0.0, 0.0], 1.0, 2000);
        assert!(c < 1e-6, "{c}");
        assert!(
            (x[0] - 1.0).abs() < 1e-2 && (x[1] + 0.5).abs() < 1e-2 && (x[2] - 2.0).abs() < 1e-2,
            "{x:?}"
        );
    }
}
