//! Bad files and flags never panic the CLI: each is refused with a message
//! that names what was wrong and where.

use std::path::PathBuf;
use std::process::Command;

fn coreg(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_coreg"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run coreg");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(
        !text.contains("panicked"),
        "coreg {args:?} panicked:\n{text}"
    );
    (out.status.success(), text)
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coreg-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn bundled_params() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/params/hummingbird.toml"
    ))
    .unwrap()
}

fn refused(args: &[&str], must_contain: &[&str]) {
    let (ok, text) = coreg(args);
    assert!(!ok, "coreg {args:?} should fail:\n{text}");
    for m in must_contain {
        assert!(
            text.contains(m),
            "coreg {args:?}: message lacks {m:?}:\n{text}"
        );
    }
}

#[test]
fn malformed_params_are_refused_with_field_and_file() {
    let cases = [
        (
            "neg_mass.toml",
            bundled_params().replace("mass = 0.515", "mass = -1.0"),
            "vehicle.mass",
        ),
        (
            "zero_inertia.toml",
            bundled_params().replace(
                "inertia = [0.0040, 0.0040, 0.0044]",
                "inertia = [0.0, 0.0040, 0.0044]",
            ),
            "vehicle.inertia[0]",
        ),
        (
            "missing.toml",
            bundled_params().replace("rotor_radius = 0.1016", ""),
            "rotor_radius",
        ),
        (
            "unknown.toml",
            bundled_params().replace("[lqr]", "[lqr]\nqq = 1"),
            "qq",
        ),
        (
            "nan.toml",
            bundled_params().replace("q_scale = 10.0", "q_scale = nan"),
            "lqr.q_scale",
        ),
        (
            "garbage.toml",
            "this is = = not toml".to_string(),
            "garbage.toml",
        ),
        (
            "bad_rate.toml",
            bundled_params().replace("rate_ref = 30.0", "rate_ref = 5000.0"),
            "cyber.rate_ref",
        ),
    ];
    for (name, text, field) in cases {
        let path = temp_file(name, &text);
        let p = path.to_str().unwrap();
        refused(
            &["fly", "missions/step.toml", "--params", p],
            &[field, name],
        );
    }
    refused(
        &[
            "fly",
            "missions/step.toml",
            "--params",
            "/nonexistent/p.toml",
        ],
        &["/nonexistent/p.toml"],
    );
}

#[test]
fn malformed_missions_are_refused_with_field_and_file() {
    let cases = [
        ("empty.toml", "name = \"e\"\nleg_time = 1\n", "waypoint"),
        (
            "nan.toml",
            "name = \"n\"\nleg_time = 1\n[[waypoint]]\nposition = [0, nan, 1]\n",
            "waypoint[0].position",
        ),
        (
            "neg_leg.toml",
            "name = \"l\"\n[[waypoint]]\nposition = [0, 0, 1]\nleg_time = -3\n",
            "waypoint[0].leg_time",
        ),
        (
            "two_d.toml",
            "name = \"d\"\nleg_time = 1\n[[waypoint]]\nposition = [0, 0]\n",
            "two_d.toml",
        ),
        (
            "far.toml",
            "name = \"f\"\nleg_time = 1\n[[waypoint]]\nposition = [1e9, 0, 0]\n",
            "waypoint[0].position",
        ),
        (
            "bad_rate.toml",
            "name = \"r\"\nleg_time = 1\n[[waypoint]]\nposition = [0, 0, 1]\nrate_ref = -2\n",
            "waypoint[0].rate_ref",
        ),
    ];
    for (name, text, field) in cases {
        let path = temp_file(name, text);
        refused(&["fly", path.to_str().unwrap()], &[field, name]);
    }
    refused(&["fly", "/nonexistent/m.toml"], &["/nonexistent/m.toml"]);
}

#[test]
fn bad_flags_are_refused() {
    refused(&["fly", "missions/step.toml", "--rate", "0"], &["--rate"]);
    refused(
        &["fly", "missions/step.toml", "--rate", "5000"],
        &["--rate"],
    );
    refused(&["fly", "missions/step.toml", "--rate", "nan"], &["--rate"]);
    refused(
        &["fly", "missions/step.toml", "--init", "omega=1"],
        &["omega"],
    );
    refused(
        &["fly", "missions/step.toml", "--init", "phi=abc"],
        &["phi=abc"],
    );
    refused(
        &["fly", "missions/step.toml", "--init", "phi"],
        &["NAME=VALUE"],
    );
    refused(
        &["fly", "missions/step.toml", "--leg-time=-1"],
        &["--leg-time"],
    );
    refused(
        &["fly", "missions/step.toml", "--duration", "inf"],
        &["--duration"],
    );
    refused(&["fly", "missions/step.toml", "--rtol", "2"], &["--rtol"]);
    refused(
        &[
            "fly",
            "missions/step.toml",
            "--controller",
            "coreg",
            "--rate-ref",
            "0.1",
        ],
        &["--rate-ref"],
    );
    refused(&["experiment", "table-9.9"], &["table-9.9"]);
}

#[test]
fn a_good_flight_writes_json_with_the_metric_keys() {
    let dir = std::env::temp_dir().join(format!("coreg-good-{}", std::process::id()));
    let json = dir.join("f.json");
    let csv = dir.join("f.csv");
    let (ok, text) = coreg(&[
        "fly",
        "missions/step.toml",
        "--rate",
        "50",
        "--duration",
        "2",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in ["settings", "vehicle", "metrics", "outcome", "final_state"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in ["CSE", "MSE", "CE", "TE", "PSE", "CR", "PWR", "MXP"] {
        assert!(
            v["metrics"][key].is_number(),
            "metric {key} missing or not a number"
        );
    }
    assert_eq!(v["outcome"]["status"], "completed");
    assert!((v["metrics"]["CR"].as_f64().unwrap() - 0.05).abs() < 1e-9);
    let lines = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(lines, 1 + 2001, "header plus samples at 1 ms over 2 s");
}
