//! The daemon's entities on the logging thread: vehicle status series,
//! mode and landed state, the ground, the mission plan and geofence. The
//! writer runs it as its [`SceneExtension`] (`coreg serve` plugs it in), so
//! that the writer knows nothing of the daemon.

use super::protocol::{Check, DaemonMsg, SceneExtension, TIMELINE};
use super::scene;
use crate::autopilot::{FlightMode, LandedState};
use crate::daemon::observer::{Plan, VehicleStatus};
use rerun::RecordingStream;

/// Half the side of the static ground square around home, m.
const GROUND_HALF_SIZE: f32 = 2.0;

/// Writer-side state of the daemon's entities (on the logging thread).
#[derive(Default)]
pub(crate) struct DaemonScene {
    styled: bool,
}

/// Every mode, in the order of the plotted mode code (new ones at the end,
/// so older recordings keep their codes).
const MODES: [FlightMode; 9] = [
    FlightMode::Hold,
    FlightMode::Mission,
    FlightMode::Takeoff,
    FlightMode::Land,
    FlightMode::Rtl,
    FlightMode::Offboard,
    FlightMode::Orbit,
    FlightMode::Position,
    FlightMode::Altitude,
];

fn mode_code(m: FlightMode) -> f64 {
    MODES.iter().position(|x| *x == m).unwrap_or(0) as f64
}

fn landed_code(l: LandedState) -> f64 {
    match l {
        LandedState::OnGround => 0.0,
        LandedState::Takeoff => 1.0,
        LandedState::InAir => 2.0,
        LandedState::Landing => 3.0,
    }
}

fn f32x3(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

impl SceneExtension for DaemonScene {
    fn write(&mut self, rec: &RecordingStream, msg: DaemonMsg, check: Check<'_>) {
        match msg {
            DaemonMsg::Status(s) => self.status(rec, &s, check),
            DaemonMsg::Plan(p) => plan(rec, &p, check),
        }
    }
}

impl DaemonScene {
    fn status(&mut self, rec: &RecordingStream, s: &VehicleStatus, check: Check<'_>) {
        if !self.styled {
            self.styled = true;
            // A ground square around home: the 3D view frames the scene it
            // first sees, so this keeps a take-off in the picture.
            let h = GROUND_HALF_SIZE;
            check(
                rec.log_static(
                    "world/ground",
                    &rerun::LineStrips3D::new([[
                        [-h, -h, 0.0],
                        [h, -h, 0.0],
                        [h, h, 0.0],
                        [-h, h, 0.0],
                        [-h, -h, 0.0],
                    ]])
                    .with_colors([[150_u8, 150, 150]])
                    .with_radii([0.005]),
                ),
            );
            let modes: Vec<String> = MODES
                .iter()
                .enumerate()
                .map(|(i, m)| format!("{i} {}", m.name()))
                .collect();
            let styles: [(&str, String, [u8; 3]); 7] = [
                ("status/armed", "armed".to_string(), [220, 50, 50]),
                (
                    "status/mode",
                    format!("mode ({})", modes.join(", ")),
                    [40, 80, 220],
                ),
                (
                    "status/landed",
                    "landed (0 ground, 1 takeoff, 2 air, 3 landing)".to_string(),
                    [40, 160, 40],
                ),
                ("status/link_lost", "link lost".to_string(), [200, 140, 0]),
                (
                    "battery/remaining_pct",
                    "remaining %".to_string(),
                    [40, 160, 40],
                ),
                ("battery/voltage_v", "voltage V".to_string(), [40, 80, 220]),
                ("battery/current_a", "current A".to_string(), [220, 50, 50]),
            ];
            for (path, name, color) in styles {
                check(
                    rec.log_static(
                        path,
                        &rerun::SeriesLines::new()
                            .with_names([name])
                            .with_colors([color]),
                    ),
                );
            }
        }
        rec.set_duration_secs(TIMELINE, s.t);
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        for (path, v) in [
            ("status/armed", flag(s.armed)),
            ("status/mode", mode_code(s.mode)),
            ("status/landed", landed_code(s.landed)),
            ("status/link_lost", flag(s.link_lost)),
            ("battery/remaining_pct", 100.0 * s.battery_remaining),
            ("battery/voltage_v", s.battery_voltage),
            ("battery/current_a", s.battery_current),
        ] {
            check(rec.log(path, &rerun::Scalars::single(v)));
        }
    }
}

/// Points of a circle of `radius` around `c` at height `z`.
fn circle(c: &[f64; 3], radius: f64, z: f64) -> Vec<[f32; 3]> {
    (0..=64)
        .map(|i| {
            let a = i as f64 / 64.0 * std::f64::consts::TAU;
            [
                (c[0] + radius * a.cos()) as f32,
                (c[1] + radius * a.sin()) as f32,
                z as f32,
            ]
        })
        .collect()
}

/// The geofence as line strips: the cylinder's rims and eight walls'
/// edges (radius only: walls `VISUAL_HEIGHT` high; ceiling only: a square
/// at the ceiling around home and the plan).
pub(crate) fn fence_strips(p: &Plan) -> Vec<Vec<[f32; 3]>> {
    const VISUAL_HEIGHT: f64 = 10.0;
    let Some(f) = p.geofence else {
        return Vec::new();
    };
    let h = p.home;
    let mut strips = Vec::new();
    if f.max_horizontal > 0.0 {
        let top = h[2]
            + if f.max_vertical > 0.0 {
                f.max_vertical
            } else {
                VISUAL_HEIGHT
            };
        strips.push(circle(&h, f.max_horizontal, h[2]));
        strips.push(circle(&h, f.max_horizontal, top));
        for i in 0..8 {
            let a = i as f64 / 8.0 * std::f64::consts::TAU;
            let (x, y) = (
                h[0] + f.max_horizontal * a.cos(),
                h[1] + f.max_horizontal * a.sin(),
            );
            strips.push(vec![
                [x as f32, y as f32, h[2] as f32],
                [x as f32, y as f32, top as f32],
            ]);
        }
    } else if f.max_vertical > 0.0 {
        let reach = p
            .points
            .iter()
            .map(|q| (q.position[0] - h[0]).hypot(q.position[1] - h[1]))
            .fold(VISUAL_HEIGHT, f64::max);
        let z = (h[2] + f.max_vertical) as f32;
        let (x0, x1) = ((h[0] - reach) as f32, (h[0] + reach) as f32);
        let (y0, y1) = ((h[1] - reach) as f32, (h[1] + reach) as f32);
        strips.push(vec![
            [x0, y0, z],
            [x1, y0, z],
            [x1, y1, z],
            [x0, y1, z],
            [x0, y0, z],
        ]);
    }
    strips
}

/// Log home, the mission and the geofence at the plan's time (temporal,
/// not static: each change replaces the previous one from then on).
fn plan(rec: &RecordingStream, p: &Plan, check: Check<'_>) {
    rec.set_duration_secs(TIMELINE, p.t);
    check(
        rec.log(
            "world/home",
            &rerun::Points3D::new([f32x3(&p.home)])
                .with_radii([0.05])
                .with_colors([[30, 160, 60]])
                .with_labels(["home"]),
        ),
    );
    if p.points.is_empty() {
        check(rec.log("world/mission", &rerun::Clear::recursive()));
    } else {
        let pts: Vec<[f32; 3]> = p.points.iter().map(|q| f32x3(&q.position)).collect();
        check(
            rec.log(
                "world/mission/waypoints",
                &rerun::Points3D::new(pts.clone())
                    .with_radii([0.06])
                    .with_colors([[250, 170, 30]])
                    .with_labels(p.points.iter().map(|q| format!("{} {}", q.seq, q.kind))),
            ),
        );
        let mut path = vec![f32x3(&p.home)];
        path.extend(pts);
        check(
            rec.log(
                "world/mission/plan",
                &rerun::LineStrips3D::new([path])
                    .with_colors([[250, 170, 30]])
                    .with_radii([0.01]),
            ),
        );
    }
    // Trajectory mode: the segment being flown, blends red, linear blue
    // (Figs. 5.2-5.5).
    if p.trajectory.is_empty() {
        check(rec.log("world/mission/trajectory", &rerun::Clear::recursive()));
    }
    for (path, strips) in scene::trajectory_strips(&p.trajectory) {
        check(rec.log(path, &strips));
    }
    let fence = fence_strips(p);
    if fence.is_empty() {
        check(rec.log("world/geofence", &rerun::Clear::flat()));
    } else {
        let n = fence.len();
        check(
            rec.log(
                "world/geofence",
                &rerun::LineStrips3D::new(fence)
                    .with_colors(vec![[230_u8, 60, 50]; n])
                    .with_radii([0.01]),
            ),
        );
    }
    let text = format!(
        "plan: {} mission items ({} placed), home ({:.2}, {:.2}, {:.2}){}",
        p.items,
        p.points.len(),
        p.home[0],
        p.home[1],
        p.home[2],
        match p.geofence {
            Some(f) => format!(
                ", geofence radius {} m, ceiling {} m",
                f.max_horizontal, f.max_vertical
            ),
            None => String::new(),
        }
    );
    check(rec.log(
        "events",
        &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::INFO),
    ));
}
