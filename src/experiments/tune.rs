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

/// Run the search.
pub fn tune(ctx: &Context, s: &TuneSettings) -> anyhow::Result<TuneResult> {
    let base =
        ctx.params.cyber.clone().ok_or_else(|| {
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

    let evaluate = |x: &[f64; 3]| -> (f64, [f64; 4]) {
        let mut p = ctx.params.clone();
        p.cyber = Some(cyber_for(
            &base,
            10f64.powf(x[0]),
            10f64.powf(x[1]),
            10f64.powf(x[2]),
        ));
        match terms(&p, &missions, &settings) {
            Some(t) => {
                let j = t[0] / baseline[0]
                    + t[1] / baseline[1]
                    + s.cr_weight * (t[2] / baseline[2] + t[3] / baseline[3]);
                (j, t)
            }
            None => (1e6, [f64::NAN; 4]),
        }
    };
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
        baseline_terms: baseline,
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
