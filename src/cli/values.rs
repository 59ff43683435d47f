//! Command-line spellings of the core's enums and bounded counts. The core
//! stays free of `clap`; each flag parses its text here into the core type,
//! with the same lower-case names the enums' serde form uses.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use coreg::control::gains::GainSourceKind;
use coreg::model::rotors::SaturationMode;

/// A parser accepting exactly `values`' names (shown in `--help` with their
/// help text) and yielding the matching core value.
fn one_of<T: Copy + Send + Sync + 'static>(
    values: &'static [(&'static str, &'static str, T)],
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        values
            .iter()
            .map(|(n, h, _)| PossibleValue::new(*n).help(*h)),
    )
    .try_map(move |s: String| {
        values
            .iter()
            .find(|(n, _, _)| *n == s)
            .map(|(_, _, v)| *v)
            .ok_or_else(|| format!("unknown value {s:?}"))
    })
}

/// `--saturation`: how the commanded input is limited before the plant.
pub fn saturation() -> impl TypedValueParser<Value = SaturationMode> {
    one_of(&[
        (
            "none",
            "No limits: the plant receives whatever the controller asks for",
            SaturationMode::None,
        ),
        (
            "channel",
            "Each input channel clipped to its own bound",
            SaturationMode::Channel,
        ),
        (
            "rotor",
            "Rotor thrusts brought into [T_min, T_max], roll/pitch first (physical)",
            SaturationMode::Rotor,
        ),
        (
            "px4",
            "As rotor, with yaw mixed last as PX4 does: yaw never raises the thrust (serve's)",
            SaturationMode::Px4,
        ),
    ])
}

/// `--gain-source`: where a co-regulated controller's gains come from.
pub fn gain_source() -> impl TypedValueParser<Value = GainSourceKind> {
    one_of(&[
        (
            "dare",
            "Discretise and solve the DARE at every step",
            GainSourceKind::Dare,
        ),
        (
            "fprb",
            "One forward Riccati recursion step per control step (FPRB)",
            GainSourceKind::Fprb,
        ),
        (
            "fprb-q",
            "FPRB from P_0 = Q instead of the DARE solution (a cold start)",
            GainSourceKind::FprbQ,
        ),
        (
            "fprb-zero",
            "FPRB from P_0 = 0 (a cold start: the first gain is zero)",
            GainSourceKind::FprbZero,
        ),
        (
            "schedule",
            "Gains precomputed on a grid of rates, interpolated in log(rate)",
            GainSourceKind::Schedule,
        ),
    ])
}

/// Most seeds `--seeds` takes: each seed is one more flight of every point
/// of a random scenario, and 1000 already puts the intervals' width at
/// 1 / sqrt(1000) = 3 % of one seed's spread.
pub const MAX_SEEDS: u64 = 1000;

/// `--seeds N`: a number of seeds, 1 to [`MAX_SEEDS`] (clap's refusal names
/// the flag, the value and the range).
pub fn seed_count() -> impl TypedValueParser<Value = u64> {
    clap::value_parser!(u64).range(1..=MAX_SEEDS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct T {
        #[arg(long, value_parser = saturation(), default_value = "rotor")]
        saturation: SaturationMode,
        #[arg(long, value_parser = gain_source(), default_value = "schedule")]
        gain_source: GainSourceKind,
        #[arg(long, value_name = "N", value_parser = seed_count())]
        seeds: Option<u64>,
    }

    #[test]
    fn seed_counts_from_1_to_the_most_parse_and_others_are_refused_by_name() {
        assert_eq!(T::try_parse_from(["t"]).unwrap().seeds, None);
        for n in ["1", "12", "1000"] {
            let t = T::try_parse_from(["t", "--seeds", n]).unwrap();
            assert_eq!(t.seeds, Some(n.parse().unwrap()));
        }
        for bad in ["0", "1001", "-3", "abc", "2.5"] {
            let flag = format!("--seeds={bad}");
            let err = T::try_parse_from(["t", flag.as_str()]).err().unwrap();
            let text = err.to_string();
            assert!(text.contains("--seeds"), "{bad:?}: {text}");
            assert!(text.contains(&format!("'{bad}'")), "{bad:?}: {text}");
        }
    }

    #[test]
    fn names_parse_to_the_core_values_and_others_are_refused() {
        let t = T::try_parse_from(["t"]).unwrap();
        assert_eq!(
            (t.saturation, t.gain_source),
            (SaturationMode::Rotor, GainSourceKind::Schedule)
        );
        let t = T::try_parse_from(["t", "--saturation", "none", "--gain-source", "fprb"]).unwrap();
        assert_eq!(
            (t.saturation, t.gain_source),
            (SaturationMode::None, GainSourceKind::Fprb)
        );
        let t =
            T::try_parse_from(["t", "--saturation", "channel", "--gain-source", "dare"]).unwrap();
        assert_eq!(
            (t.saturation, t.gain_source),
            (SaturationMode::Channel, GainSourceKind::Dare)
        );
        assert!(T::try_parse_from(["t", "--saturation", "Rotor"]).is_err());
        assert!(T::try_parse_from(["t", "--gain-source", "lqr"]).is_err());
    }
}
