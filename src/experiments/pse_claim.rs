//! `coreg experiment pse-claim`: the step mission of Table 4.2 held fixed,
//! varying only what could explain the thesis's step pattern (co-regulation
//! at 30 Hz relative to DLQR at 1 kHz: TE 1.74, MSE 1.84, PSE 0.24, CE 0.69,
//! MXP 0.90, and DLQR's PSE flat across 1 kHz, 50 Hz, 5 Hz): the gain source
//! of co-regulation (per-period DARE, forward Riccati from P_0 = the DARE
//! solution, Q or 0, schedule), integrator feedback on or off (for every
//! controller of the table), the input saturation (none, channel, rotor) and
//! the PSE normalisation (eq. 4.3: vehicle envelope or each flight's own
//! state maxima).

use super::chapter4::{pse_flight_maxima, table_4_2_mission_flights, THESIS_TABLE_4_2};
use super::runner::{Context, Report};
use crate::control::gains::GainSourceKind;
use crate::model::rotors::SaturationMode;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;

/// Names of the compared quantities, in [`Pattern::values`] order.
pub const QUANTITIES: [&str; 6] = ["TE", "MSE", "PSE", "CE", "MXP", "DLQR PSE max/min"];

/// The thesis's step pattern (Table 4.2): co-reg @ 30 Hz over DLQR @ 1 kHz
/// for TE, MSE, PSE, CE, MXP, and DLQR's PSE spread over its three rates.
pub fn thesis_pattern() -> [f64; 6] {
    let (d, c) = (THESIS_TABLE_4_2[0].1, THESIS_TABLE_4_2[2].1);
    let dl = [
        THESIS_TABLE_4_2[0].1[2],
        THESIS_TABLE_4_2[1].1[2],
        THESIS_TABLE_4_2[4].1[2],
    ];
    let spread = dl.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        / dl.iter().copied().fold(f64::INFINITY, f64::min);
    [
        c[0] / d[0],
        c[1] / d[1],
        c[2] / d[2],
        c[3] / d[3],
        c[6] / d[6],
        spread,
    ]
}

/// One setting and its pattern.
#[derive(Debug, Clone, Serialize)]
pub struct Pattern {
    pub gains: GainSourceKind,
    pub saturation: SaturationMode,
    /// Position-error integrators fed back (thesis 4.1) or not.
    pub integral_feedback: bool,
    /// `envelope` or `flight_maxima`.
    pub pse_normalisation: &'static str,
    pub values: [f64; 6],
    /// Mean `|ln(ours / thesis)|` over the six quantities (0: identical).
    pub log_error: f64,
    /// Every quantity within 25 % of the thesis's (`|ln| < 0.22`).
    pub reproduces: bool,
}

/// The gain sources compared, in table order.
pub const GAIN_SOURCES: [GainSourceKind; 5] = [
    GainSourceKind::Dare,
    GainSourceKind::Fprb,
    GainSourceKind::FprbQ,
    GainSourceKind::FprbZero,
    GainSourceKind::Schedule,
];

/// Every setting's pattern on the step (saturation, then integral feedback
/// on/off, then gain source, then PSE normalisation).
pub fn patterns(ctx: &Context) -> anyhow::Result<Vec<Pattern>> {
    let th = thesis_pattern();
    let mut out = Vec::new();
    for (saturation, integral_feedback, gains) in settings() {
        let mut c = ctx.clone();
        c.saturation = saturation;
        c.params.lqr.integral_feedback = integral_feedback;
        let step = table_4_2_mission_flights(&c, gains, "step")?;
        for norm in ["envelope", "flight_maxima"] {
            let pse = |i: usize| {
                if norm == "envelope" {
                    step[i].metrics.pse
                } else {
                    pse_flight_maxima(&step[i], &ctx.params)
                }
            };
            let (d, k) = (&step[0].metrics, &step[2].metrics);
            let dl = [pse(0), pse(1), pse(4)];
            let spread = dl.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                / dl.iter().copied().fold(f64::INFINITY, f64::min);
            let values = [
                k.te / d.te,
                k.mse / d.mse,
                pse(2) / pse(0),
                k.ce / d.ce,
                k.mxp / d.mxp,
                spread,
            ];
            let logs: Vec<f64> = values
                .iter()
                .zip(th)
                .map(|(o, t)| (o / t).ln().abs())
                .collect();
            let log_error = logs.iter().sum::<f64>() / logs.len() as f64;
            out.push(Pattern {
                gains,
                saturation,
                integral_feedback,
                pse_normalisation: norm,
                values,
                log_error,
                reproduces: logs.iter().all(|l| *l < 0.22),
            });
        }
    }
    Ok(out)
}

/// (saturation, integral feedback, gain source) in [`patterns`] order.
fn settings() -> Vec<(SaturationMode, bool, GainSourceKind)> {
    let mut out = Vec::new();
    for saturation in [
        SaturationMode::None,
        SaturationMode::Channel,
        SaturationMode::Rotor,
    ] {
        for integral in [true, false] {
            for gains in GAIN_SOURCES {
                out.push((saturation, integral, gains));
            }
        }
    }
    out
}

/// A pattern's setting as the table and figure name it.
fn setting_name(p: &Pattern) -> String {
    format!(
        "{}/{:?}/{}/{}",
        CoRegLabel(p.gains),
        p.saturation,
        if p.integral_feedback { "int" } else { "no-int" },
        p.pse_normalisation
    )
}

/// The gain source as `--gain-source` spells it.
struct CoRegLabel(GainSourceKind);

impl std::fmt::Display for CoRegLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = serde_json::to_value(self.0).map_err(|_| std::fmt::Error)?;
        f.write_str(v.as_str().unwrap_or("?"))
    }
}

pub fn pse_claim(ctx: &Context) -> anyhow::Result<Report> {
    let pats = patterns(ctx)?;
    let th = thesis_pattern();
    let mut t = String::new();
    writeln!(t, "pse-claim: the step of Table 4.2, co-reg @ 30 Hz / DLQR @ 1 kHz (and DLQR's PSE spread over 1 kHz, 50 Hz, 5 Hz)")?;
    writeln!(t, "settings: gain source (fprb = P_0 from the DARE, fprb-q: P_0 = Q, fprb-zero: P_0 = 0) / saturation / integrators fed back (int) or not / PSE normalisation")?;
    write!(t, "{:>3} {:<42}", "#", "setting")?;
    for q in QUANTITIES {
        write!(t, " {q:>10}")?;
    }
    writeln!(t, " {:>8}", "log err")?;
    write!(t, "{:>3} {:<42}", "", "thesis")?;
    for v in th {
        write!(t, " {v:>10.3}")?;
    }
    writeln!(t)?;
    for (i, p) in pats.iter().enumerate() {
        write!(t, "{i:>3} {:<42}", setting_name(p))?;
        for v in p.values {
            write!(t, " {v:>10.3}")?;
        }
        writeln!(
            t,
            " {:>8.3}{}",
            p.log_error,
            if p.reproduces { "  REPRODUCES" } else { "" }
        )?;
    }
    let best = pats
        .iter()
        .min_by(|a, b| a.log_error.total_cmp(&b.log_error));
    let n_rep = pats.iter().filter(|p| p.reproduces).count();
    if let Some(b) = best {
        writeln!(
            t,
            "closest: {} (mean |ln ratio| {:.3}); settings reproducing the pattern (every quantity within 25 %): {n_rep} of {}",
            setting_name(b), b.log_error, pats.len()
        )?;
    }
    let mut report = Report::new(t);
    report.write_json(
        ctx,
        "pse-claim.json",
        &json!({"experiment": "pse-claim", "quantities": QUANTITIES, "thesis": th, "patterns": pats}),
    )?;
    if ctx.figures {
        let path = ctx.out_path("pse-claim.png");
        figure(&path, &pats, &th)?;
        report.files.push(path);
    }
    Ok(report)
}

/// One panel per quantity: ours per setting (x: the table's setting number;
/// one colour per gain source) against the thesis's value (a line), on a log
/// axis.
fn figure(path: &std::path::Path, pats: &[Pattern], thesis: &[f64; 6]) -> anyhow::Result<()> {
    use crate::plot::{save_panels, Panel, Series, PALETTE};
    let n = pats.len() as f64;
    let panels: Vec<Panel> = QUANTITIES
        .iter()
        .enumerate()
        .map(|(q, name)| {
            let mut p = Panel::new(
                format!("{name}: co-reg @ 30 Hz / DLQR @ 1 kHz"),
                "setting (# of the table)",
                "ratio",
            );
            if q == 5 {
                p.title = "DLQR PSE max/min over 1 kHz, 50 Hz, 5 Hz".into();
            }
            p.log_y = true;
            p = p.with(
                Series::line("thesis", vec![(0.0, thesis[q]), (n - 1.0, thesis[q])])
                    .with_color(PALETTE[0]),
            );
            for (gi, g) in GAIN_SOURCES.iter().enumerate() {
                let pts: Vec<(f64, f64)> = pats
                    .iter()
                    .enumerate()
                    .filter(|(_, pat)| pat.gains == *g)
                    .map(|(i, pat)| (i as f64, pat.values[q]))
                    .collect();
                p = p.with(
                    Series::points(CoRegLabel(*g).to_string(), pts)
                        .with_color(PALETTE[(gi + 1) % PALETTE.len()]),
                );
            }
            p
        })
        .collect();
    save_panels(path, &panels, 3, (1500, 820))?;
    Ok(())
}
