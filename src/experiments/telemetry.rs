//! How the reproductions' flights describe themselves to the Rerun face:
//! [`DescribeFlight`] for [`FlightSettings`], so that `telemetry` records a
//! headless flight (`coreg fly`, `coreg experiment --rrd`) without knowing
//! the experiments' types.

use super::flight::{trajectory_reference, FlightSettings, ReferenceMode};
use crate::guidance::lspb::SegmentKind;
use crate::guidance::mission::Mission;
use crate::model::rotors::{ChannelLimits, SaturationMode};
use crate::model::Params;
use crate::telemetry::{DescribeFlight, FlightInfo};

impl DescribeFlight for FlightSettings {
    fn label(&self) -> String {
        self.controller.label()
    }

    /// The controller label, the settings as JSON, the parameters, (with
    /// channel saturation) the input limits and (with a trajectory reference)
    /// the planned LSPB pieces, blends apart from linear segments.
    fn info(&self, params: &Params, mission: &Mission) -> FlightInfo {
        let label = self.controller.label();
        let settings_json = serde_json::to_value(self).unwrap_or(serde_json::Value::Null);
        let mut info = FlightInfo::new(&label, mission, params, settings_json);
        if self.saturation == SaturationMode::Channel {
            info.input_limits = Some(ChannelLimits::from_vehicle(&params.vehicle));
        }
        if let ReferenceMode::Trajectory { timing, pseudo } = &self.reference {
            // The flight itself reports a trajectory that cannot be planned.
            if let Ok(r) = trajectory_reference(params, mission, self, *timing, *pseudo) {
                info.trajectory = r
                    .trajectory()
                    .sampled_pieces(0.02)
                    .into_iter()
                    .map(|(kind, pts)| {
                        let blend = kind == SegmentKind::Blend;
                        (blend, pts.iter().map(|v| [v[0], v[1], v[2]]).collect())
                    })
                    .collect();
            }
        }
        info
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::flight::{fly_observed, ControllerSpec};
    use crate::experiments::runner::Context;
    use crate::guidance::trajectory::TrajectoryTiming;
    use crate::telemetry::tests::{by_ms, decode_file, entities, mission, scalar_rows};
    use crate::telemetry::{start_for_flight, TelemetryArgs};
    use std::path::Path;

    /// Benchmark figure for the resolution report (not part of the test run):
    /// the logging-cost part of `coreg bench` alone
    /// ([`crate::experiments::bench::logging_cost`]: 20 s and 200 s lockstep
    /// flights with and without an `.rrd`, five rounds), printed as JSON.
    /// `cargo test --release experiments::telemetry::tests::logging_cost -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn logging_cost_ratio() {
        let ctx = Context::new(
            Params::hummingbird(),
            Path::new("missions"),
            &std::env::temp_dir(),
        );
        let m = ctx.mission("five_waypoint").expect("mission loads");
        let v = crate::experiments::bench::logging_cost(&ctx, &m, 5).expect("bench runs");
        println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        for f in v["flights"].as_object().expect("flights").values() {
            for length in ["flight_20s", "flight_200s"] {
                assert_eq!(f[length]["dropped"], 0);
                assert!(f[length]["ratio_on_off"].as_f64().expect("ratio") > 0.0);
            }
        }
    }

    /// A `trajectory`-mode flight's recording carries its LSPB trajectory with
    /// blends and linear segments as separate entities (coloured apart); a
    /// `timed` one has neither.
    #[test]
    fn trajectory_flights_draw_blends_apart_from_linear_segments() {
        let params = Params::hummingbird();
        let m = mission();
        let dir = std::env::temp_dir().join(format!("coreg-telemetry-traj-{}", std::process::id()));
        for trajectory in [true, false] {
            let mut settings =
                FlightSettings::for_mission(&m, ControllerSpec::Dlqr { rate_hz: 100.0 });
            if trajectory {
                settings.reference = ReferenceMode::Trajectory {
                    timing: TrajectoryTiming::Minimum,
                    pseudo: false,
                };
            }
            let info = settings.info(&params, &m);
            assert_eq!(!info.trajectory.is_empty(), trajectory);
            let blends = info.trajectory.iter().filter(|(b, _)| *b).count();
            let linear = info.trajectory.len() - blends;
            if trajectory {
                // Two legs: start, corner and end blends; the short second leg
                // never reaches cruise speed, so at least one linear segment.
                assert_eq!(blends, 3, "{:?}", info.trajectory);
                assert!(linear >= 1, "{:?}", info.trajectory);
            }
            let path = dir.join(format!("traj-{trajectory}.rrd"));
            let args = TelemetryArgs {
                rrd: Some(path.clone()),
                ..TelemetryArgs::default()
            };
            let logger = start_for_flight(&args, "trajectory", None, &info)
                .expect("telemetry starts")
                .expect("a file sink is on");
            logger.finish().expect("telemetry finishes");
            let names = entities(&decode_file(&path));
            for e in [
                "/world/mission/trajectory/blends",
                "/world/mission/trajectory/linear",
            ] {
                assert_eq!(names.contains(e), trajectory, "{e} in {names:?}");
            }
        }
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// `state/attitude` carries the control law's attitude reference beside the
    /// attitude: in a `trajectory` flight it is the feed-forward tilt of the
    /// sample's reference acceleration (thesis 5.5.2), tilting towards it
    /// (theta_ref with a_x, phi_ref against a_y) and zero between blends; the
    /// vehicle follows it.
    #[test]
    fn trajectory_flights_log_the_attitude_reference() {
        let params = Params::hummingbird();
        let m = mission();
        let mut settings = FlightSettings::for_mission(&m, ControllerSpec::Dlqr { rate_hz: 200.0 });
        settings.reference = ReferenceMode::Trajectory {
            timing: TrajectoryTiming::Total(3.0),
            pseudo: false,
        };
        settings.duration = 4.0;
        let info = settings.info(&params, &m);
        let path = std::env::temp_dir().join(format!("coreg-att-ref-{}.rrd", std::process::id()));
        let args = TelemetryArgs {
            rrd: Some(path.clone()),
            ..TelemetryArgs::default()
        };
        let mut logger = start_for_flight(&args, "att-ref", None, &info)
            .expect("telemetry starts")
            .expect("a file sink is on");
        let flight = fly_observed(&params, &m, &settings, false, Some(&mut logger)).expect("flies");
        logger.finish().expect("telemetry finishes");
        let msgs = decode_file(&path);
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_file(&path);
        let by_time = by_ms(&flight.record.samples);
        let rows = scalar_rows(&msgs, "/state/attitude");
        assert!(
            rows.len() > 100,
            "{} rows; {:?} at {}",
            rows.len(),
            flight.record.outcome,
            flight.record.t_end
        );
        let (mut tilted, mut level, mut err_sum) = (0, 0, 0.0);
        for (t, v) in &rows {
            assert_eq!(v.len(), 6, "t = {t}");
            let s = by_time[&((t * 1e3).round() as i64)];
            let a = s.reference.acceleration;
            assert_eq!(&v[..3], &[s.state[3], s.state[4], s.state[5]], "t = {t}");
            assert_eq!(v[5], 0.0, "psi_ref at t = {t}");
            if a.norm() == 0.0 {
                assert_eq!((v[3], v[4]), (0.0, 0.0), "level between blends, t = {t}");
                level += 1;
            } else {
                for (angle, push) in [(v[4], a[0]), (-v[3], a[1])] {
                    if push.abs() > 0.1 {
                        assert_eq!(angle.signum(), push.signum(), "tilt towards a at t = {t}");
                    }
                }
                tilted += 1;
            }
            err_sum += (v[3] - v[0]).abs() + (v[4] - v[1]).abs();
        }
        assert!(
            tilted > 10 && level > 10,
            "{tilted} tilted, {level} level rows"
        );
        // The law tracks it: on average within a few hundredths of a radian.
        let mean_err = err_sum / (2 * rows.len()) as f64;
        assert!(
            mean_err < 0.05,
            "mean |attitude - reference| {mean_err} rad"
        );
    }
}
