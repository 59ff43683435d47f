//! The study as text: per scenario, the front, the settings against it and
//! the verdict.

use super::stats::{Comparison, Finding};
use super::verdict::Tally;
use super::Study;
use std::fmt::Write as _;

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
    // Every `let _ = writeln!` below writes into a String, which cannot fail.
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
        let sample = match (v.seeds, v.random) {
            (_, false) => "deterministic, 1 flight per point".to_string(),
            (1, true) => "1 seed".to_string(),
            (n, true) => format!("{n} seeds"),
        };
        for (metric, all, tuned, mean) in [
            ("PSE", &v.pse_all, &v.pse_tuned, v.pse_tuned_mean_percent),
            ("TE", &v.te_all, &v.te_tuned, v.te_tuned_mean_percent),
        ] {
            let _ = writeln!(
                t,
                "  VERDICT {} / {} ({sample}): at equal CR co-regulation's {metric} is {} over all settings; tuned gains: {}, mean {mean:+.1} %",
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
