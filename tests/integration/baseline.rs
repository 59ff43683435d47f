//! Behaviour baselines: a set of flights whose output must stay bit-identical
//! across refactors. Each is compared with a file under
//! `tests/fixtures/baseline/`, written before the change it guards.
//!
//! - `fly/*.json`: `coreg fly --json` of the headless engine (plant, DLQR,
//!   co-regulation, timed and trajectory references, metrics), minus the
//!   measured control-task CPU time, which is wall-clock.
//! - `autopilot/*.txt`: the autopilot in closed loop with the plant
//!   (take-off, reposition, land, missions in the three execution modes,
//!   RTL, offboard): the state every 0.2 s, with mode, arming and landed
//!   state, and every event. Floats are printed in Rust's shortest
//!   round-trip form, so equal text means equal bits.
//!
//! A baseline changes only with a fix that says so in its commit: re-bless
//! with `COREG_BLESS_BASELINE=1 cargo test --release baseline` and commit the
//! files with the reason.

use super::autopilot_scenarios::{wp, Rig};
use coreg::autopilot::*;
use coreg::model::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command as Process;

fn baseline_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/baseline")
}

fn blessing() -> bool {
    std::env::var_os("COREG_BLESS_BASELINE").is_some()
}

/// Compare `got` with the stored baseline `rel` (or store it when blessing).
/// On a mismatch the message names the first differing line.
fn check_against_baseline(rel: &str, got: &str) {
    let path = baseline_dir().join(rel);
    if blessing() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, got).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (bless with COREG_BLESS_BASELINE=1)",
            path.display()
        )
    });
    if want == got {
        return;
    }
    let (n, (w, g)) = want
        .lines()
        .zip(got.lines())
        .enumerate()
        .find(|(_, (w, g))| w != g)
        .unwrap_or((
            want.lines().count().min(got.lines().count()),
            ("<end>", "<end>"),
        ));
    panic!(
        "{} differs from the baseline at line {}:\n  baseline: {w}\n  now:      {g}\n({} vs {} lines)",
        path.display(),
        n + 1,
        want.lines().count(),
        got.lines().count()
    );
}

/// `coreg fly` settings of the headless baselines: (file name, arguments).
const FLY_CASES: [(&str, &[&str]); 7] = [
    ("five_waypoint_dlqr_1khz", &["missions/five_waypoint.toml"]),
    (
        "five_waypoint_coreg_schedule",
        &["missions/five_waypoint.toml", "--controller", "coreg"],
    ),
    (
        "step_coreg_fprb",
        &[
            "missions/step.toml",
            "--controller",
            "coreg",
            "--gain-source",
            "fprb",
        ],
    ),
    (
        "square_dlqr_50hz_channel",
        &[
            "missions/square.toml",
            "--rate",
            "50",
            "--saturation",
            "channel",
        ],
    ),
    (
        "right_angles_trajectory_rate_plan",
        &[
            "missions/ch5_2_right_angles.toml",
            "--reference",
            "trajectory",
            "--controller",
            "coreg",
            "--rate-plan",
            "40",
        ],
    ),
    (
        "hover_roll_dlqr_10hz_ground",
        &[
            "missions/hover.toml",
            "--rate",
            "10",
            "--init",
            "phi=0.3",
            "--ground",
            "--duration",
            "8",
        ],
    ),
    (
        "circle_coreg_dare",
        &[
            "missions/circle.toml",
            "--controller",
            "coreg",
            "--gain-source",
            "dare",
            "--duration",
            "10",
        ],
    ),
];

#[test]
fn headless_flights_match_their_baseline() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("coreg-baseline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, args) in FLY_CASES {
        let json = dir.join(format!("{name}.json"));
        let out = Process::new(env!("CARGO_BIN_EXE_coreg"))
            .current_dir(root)
            .arg("fly")
            .args(args)
            .arg("--json")
            .arg(&json)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "coreg fly {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let task = v["control_task"].as_object_mut().expect("control_task");
        assert!(task.remove("cpu_time_total_s").is_some());
        assert!(task.remove("cpu_time_mean_s").is_some());
        let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
        check_against_baseline(&format!("fly/{name}.json"), &text);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Steps a rig, writing the state every `every` control instants.
struct Trace {
    lines: Vec<String>,
    steps: u64,
}

impl Trace {
    const EVERY: u64 = 10;

    fn new() -> Self {
        Trace {
            lines: Vec::new(),
            steps: 0,
        }
    }

    fn step(&mut self, rig: &mut Rig) {
        rig.step();
        self.steps += 1;
        if self.steps % Self::EVERY == 0 {
            let x = rig.sim.state();
            let xs: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
            self.lines.push(format!(
                "{:?} {} {} {:?} | {}",
                rig.sim.time(),
                rig.ap.mode().name(),
                rig.ap.armed(),
                rig.ap.landed_state(),
                xs.join(" ")
            ));
        }
    }

    fn run_for(&mut self, rig: &mut Rig, seconds: f64) {
        let end = rig.sim.time() + seconds;
        while rig.sim.time() < end - 1e-9 {
            self.step(rig);
        }
    }

    /// Step until `done` or `t_max` seconds; the test fails on a timeout.
    fn run_until(&mut self, rig: &mut Rig, t_max: f64, done: impl Fn(&Rig) -> bool) {
        let end = rig.sim.time() + t_max;
        while !done(rig) {
            assert!(rig.sim.time() < end, "timed out at t = {}", rig.sim.time());
            self.step(rig);
        }
    }

    fn finish(self, rig: &Rig) -> String {
        let mut out = self.lines;
        out.extend(
            rig.events
                .iter()
                .map(|e| format!("event {:?} {:?} {:?} {}", e.t, e.kind, e.severity, e.text)),
        );
        out.join("\n") + "\n"
    }
}

/// The autopilot parameters the baselines fly with, every value they depend
/// on named, so that a change of a default does not move a baseline.
fn pinned_params(mode: MissionExecution) -> AutopilotParams {
    AutopilotParams {
        mis_takeoff_alt: 2.5,
        nav_acc_rad: 1.0,
        mpc_xy_cruise: 2.0,
        mpc_xy_vel_max: 5.0,
        mpc_z_vel_max_up: 1.0,
        mpc_z_vel_max_dn: 1.0,
        mpc_land_speed: 0.7,
        rtl_return_alt: 5.0,
        com_disarm_land: 2.0,
        cps_mis_mode: mode,
        ..Default::default()
    }
}

fn square_mission() -> Vec<MissionItem> {
    vec![
        wp(0, 5.0, 0.0, 3.0),
        wp(1, 5.0, 5.0, 3.0),
        wp(2, 0.0, 5.0, 4.0),
        wp(3, 0.0, 0.0, 3.0),
        MissionItem {
            seq: 4,
            item: NavItem::ReturnToLaunch,
        },
    ]
}

fn disarmed(r: &Rig) -> bool {
    !r.ap.armed()
}

#[test]
fn takeoff_reposition_land_matches_its_baseline() {
    let mut rig = Rig::new(pinned_params(MissionExecution::Reach));
    let mut tr = Trace::new();
    tr.run_for(&mut rig, 0.4);
    rig.cmd(Command::Arm).unwrap();
    rig.cmd(Command::Takeoff { altitude: None }).unwrap();
    tr.run_until(&mut rig, 15.0, |r| r.ap.mode() == FlightMode::Hold);
    tr.run_for(&mut rig, 2.0);
    rig.cmd(Command::Reposition(Reposition::to(Vec3::new(
        4.0, -3.0, 4.0,
    ))))
    .unwrap();
    tr.run_for(&mut rig, 10.0);
    rig.cmd(Command::Land).unwrap();
    tr.run_until(&mut rig, 20.0, disarmed);
    check_against_baseline("autopilot/takeoff_reposition_land.txt", &tr.finish(&rig));
}

#[test]
fn missions_in_each_execution_mode_match_their_baseline() {
    for (name, mode) in [
        ("reach", MissionExecution::Reach),
        ("timed", MissionExecution::Timed),
        ("trajectory", MissionExecution::Trajectory),
    ] {
        let mut rig = Rig::new(pinned_params(mode));
        let mut tr = Trace::new();
        rig.ap.replace_mission(square_mission()).unwrap();
        rig.cmd(Command::Arm).unwrap();
        rig.cmd(Command::MissionStart { first_item: None }).unwrap();
        tr.run_until(&mut rig, 120.0, disarmed);
        check_against_baseline(&format!("autopilot/mission_{name}.txt"), &tr.finish(&rig));
    }
}

#[test]
fn offboard_then_rtl_matches_its_baseline() {
    let mut rig = Rig::new(pinned_params(MissionExecution::Reach));
    let mut tr = Trace::new();
    rig.cmd(Command::Arm).unwrap();
    let sp = |p: Vec3| Command::OffboardSetpoint {
        position: p,
        velocity: None,
    };
    rig.cmd(sp(Vec3::new(0.0, 0.0, 2.0))).unwrap();
    rig.cmd(Command::SetMode(FlightMode::Offboard)).unwrap();
    for k in 0..100 {
        let s = k as f64 * 0.1;
        rig.cmd(sp(Vec3::new(0.3 * s, 0.1 * s, 2.0))).unwrap();
        tr.run_for(&mut rig, 0.1);
    }
    // Setpoints stop: the offboard-loss failsafe, then RTL from the hold.
    tr.run_for(&mut rig, 3.0);
    rig.cmd(Command::ReturnToLaunch).unwrap();
    tr.run_until(&mut rig, 60.0, disarmed);
    check_against_baseline("autopilot/offboard_rtl.txt", &tr.finish(&rig));
}
