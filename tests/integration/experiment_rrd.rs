//! `coreg experiment NAME --rrd FILE` records the whole comparison into one
//! recording, each flight under its own `flights/<name>` prefix:
//! every flight has its path, pose and plots, as many points as the
//! decimation implies, ending where the flight ended.

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Held hover of the roll experiment, shortened so that five flights take
/// well under a second.
const HOVER: &str = r#"
name = "hover"
description = "short hover for the experiment recording test"
start = [0.0, 0.0, 0.0]
leg_time = 0.6

[[waypoint]]
position = [0.0, 0.0, 0.0]
"#;
/// The roll experiment flies its mission's duration times ROLL_HORIZON_FACTOR.
const DURATION: f64 = 0.6 * coreg::experiments::chapter3::ROLL_HORIZON_FACTOR;

/// Same rule as the telemetry feed (src/telemetry/mod.rs `Decimator`): the
/// first sample of each `1/rate` bucket of a 1 ms grid up to `t_end`, plus
/// the final sample when it does not start a bucket itself.
fn expected_count(rate: f64, t_end: f64) -> usize {
    let buckets = (t_end * rate + 1e-6).floor() as usize + 1;
    let on_edge = ((t_end * rate).round() - t_end * rate).abs() < 1e-6;
    buckets + usize::from(!on_edge)
}

/// Per entity: the number of time-stamped rows, the last `sim_time` (s) and,
/// for line strips, the length of the last strip.
#[derive(Default, Debug)]
struct EntityRows {
    rows: usize,
    last_t: f64,
    last_strip_len: usize,
}

fn read_rows(path: &Path) -> (BTreeMap<String, EntityRows>, usize) {
    let file = std::fs::File::open(path).expect("recording exists");
    let timeline = rerun::TimelineName::from("sim_time");
    let strips = rerun::LineStrips3D::descriptor_strips().component;
    let mut out: BTreeMap<String, EntityRows> = BTreeMap::new();
    let mut blueprints = BTreeSet::new();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.expect("message decodes");
        if msg.store_id().kind() == rerun::StoreKind::Blueprint {
            blueprints.insert(format!("{:?}", msg.store_id()));
            continue;
        }
        let LogMsg::ArrowMsg(_, arrow) = &msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).expect("chunk decodes");
        if chunk.is_static() {
            continue;
        }
        let e = out.entry(chunk.entity_path().to_string()).or_default();
        let Some(times) = chunk.timelines().get(&timeline) else {
            continue;
        };
        let mut pairs: Vec<(i64, usize)> = times
            .times_raw()
            .iter()
            .copied()
            .zip(
                chunk
                    .iter_component::<rerun::components::LineStrip3D>(strips)
                    .map(|b| b.first().map(|s| s.0.len()).unwrap_or(0))
                    .chain(std::iter::repeat(0)),
            )
            .collect();
        pairs.sort();
        e.rows += pairs.len();
        if let Some(&(t, len)) = pairs.last() {
            let t = t as f64 * 1e-9;
            if t >= e.last_t {
                e.last_t = t;
                e.last_strip_len = len;
            }
        }
    }
    (out, blueprints.len())
}

#[test]
fn experiment_records_every_flight_under_its_prefix() {
    let dir = std::env::temp_dir().join(format!("coreg-experiment-rrd-{}", std::process::id()));
    let missions = dir.join("missions");
    std::fs::create_dir_all(&missions).expect("temp dir");
    std::fs::write(missions.join("hover.toml"), HOVER).expect("mission written");
    let rrd = dir.join("roll.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_coreg"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["experiment", "roll", "--no-figures", "--missions"])
        .arg(&missions)
        .arg("--out")
        .arg(&dir)
        .arg("--rrd")
        .arg(&rrd)
        .output()
        .expect("coreg runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("telemetry: 5 flights recorded") && text.contains(", 0 dropped)"),
        "{text}"
    );

    // The experiment's own account of each flight: how it ended.
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("roll.json")).expect("roll.json written"),
    )
    .expect("roll.json parses");
    let flights = json["flights"].as_array().expect("flights");
    assert_eq!(flights.len(), 5);

    let (rows, blueprints) = read_rows(&rrd);
    assert!(blueprints >= 1, "the recording carries a viewer layout");
    for (flight, rate) in flights.iter().zip(["1000", "100", "10", "2", "1"]) {
        let prefix = format!("/flights/hover_dlqr_{rate}_hz");
        let get = |e: &str| {
            rows.get(&format!("{prefix}/{e}"))
                .unwrap_or_else(|| panic!("missing {prefix}/{e}; have {:?}", rows.keys()))
        };
        let plots = get("cyber/rate_hz");
        let t_end = plots.last_t;
        // The last logged instant is the flight's last sample: the stop time,
        // or the sample before control was lost.
        match flight["outcome"]["status"].as_str() {
            Some("completed") => assert!((t_end - DURATION).abs() < 1e-9, "{prefix}: {t_end}"),
            _ => {
                let lost = flight["outcome"]["time"].as_f64().expect("loss time");
                assert!(
                    t_end < lost && lost - t_end < 2e-3,
                    "{prefix}: {t_end} vs {lost}"
                );
            }
        }
        assert_eq!(plots.rows, expected_count(50.0, t_end), "{prefix} plots");
        assert_eq!(get("metrics/cse").rows, plots.rows, "{prefix} metrics");
        assert_eq!(
            get("world/vehicle").rows,
            expected_count(30.0, t_end),
            "{prefix} pose"
        );
        // 0.6 s at 10 Hz fits in one piece of the path.
        assert_eq!(
            get("world/path/0000").last_strip_len,
            expected_count(10.0, t_end),
            "{prefix} path"
        );
    }
    let flight_prefixes: BTreeSet<&str> = rows
        .keys()
        .filter_map(|k| k.strip_prefix("/flights/"))
        .filter_map(|k| k.split('/').next())
        .collect();
    assert_eq!(flight_prefixes.len(), 5, "{flight_prefixes:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
