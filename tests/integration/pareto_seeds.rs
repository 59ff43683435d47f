//! `coreg experiment pareto --seeds N`: the number of seeds per random point
//! is the user's; it changes the flights flown, the verdict says how many it
//! used, and bad counts are refused with the flag and the value named.

use crate::common::ctx;
use coreg::experiments::pareto::{format_study, study, GainSet, ParetoConfig, Scenario};
use coreg::model::disturbance::DisturbanceSpec;
use coreg::sensors::NoiseKind;
use std::process::Command;

/// Two fixed rates, one co-regulated setting, on a 2 s hover: the smallest
/// study that still has a front to compare against.
fn tiny(scenarios: Vec<Scenario>) -> ParetoConfig {
    ParetoConfig {
        scenarios,
        dlqr_rates: vec![15.0, 30.0],
        coreg_rate_refs: vec![20.0],
        gain_sets: vec![GainSet {
            name: "tuned".into(),
            k_cp_scale: 1.0,
            k_c_scale: 1.0,
        }],
        ..ParetoConfig::default()
    }
}

fn hover(disturbance: &str, noise: Option<NoiseKind>) -> Scenario {
    let mut s = ParetoConfig::default().scenarios[0].clone();
    s.disturbance = disturbance.into();
    s.spec = DisturbanceSpec::default();
    s.noise = noise;
    s.duration = Some(2.0);
    s
}

#[test]
fn seeds_set_the_flights_of_random_points_and_the_verdict_names_them() {
    let noisy = hover("noise", Some(NoiseKind::Gaussian));
    let calm = hover("calm", None);
    for n in [2u64, 4] {
        let cfg = tiny(vec![noisy.clone(), calm.clone()]).with_seeds(n);
        let s = study(&ctx(), &cfg).unwrap();
        let expected: Vec<u64> = (1..=n).collect();
        let (mut random, mut fixed) = (0, 0);
        for r in &s.records {
            if r.disturbance == "noise" {
                assert_eq!(r.seeds, expected, "{} {}", r.controller, r.settings);
                random += 1;
            } else {
                assert_eq!(r.seeds, vec![0], "{} {}", r.controller, r.settings);
                fixed += 1;
            }
        }
        // Two fixed rates and one co-regulated setting per scenario.
        assert_eq!((random, fixed), (3, 3));
        assert_eq!(s.verdicts[0].seeds, n as usize);
        assert_eq!(s.verdicts[1].seeds, 1);
        let text = format_study(&s);
        assert!(
            text.contains(&format!("VERDICT hover / noise ({n} seeds)")),
            "{text}"
        );
        assert!(
            text.contains("VERDICT hover / calm (deterministic, 1 flight per point)"),
            "{text}"
        );
    }
}

fn coreg(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_coreg"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run coreg");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(!text.contains("panicked"), "coreg {args:?}:\n{text}");
    (out.status.success(), text)
}

#[test]
fn bad_seed_counts_are_refused_naming_the_flag_and_value() {
    for bad in ["0", "abc", "1001", "-2", "1.5"] {
        let flag = format!("--seeds={bad}");
        let (ok, text) = coreg(&["experiment", "pareto", flag.as_str()]);
        assert!(!ok, "{flag}: {text}");
        assert!(
            text.contains("--seeds") && text.contains(&format!("'{bad}'")),
            "{flag}: {text}"
        );
    }
    // An experiment without seeds refuses the flag rather than ignore it.
    let (ok, text) = coreg(&["experiment", "table-3.3", "--seeds", "3"]);
    assert!(!ok, "{text}");
    assert!(
        text.contains("--seeds 3") && text.contains("table-3.3"),
        "{text}"
    );
}
