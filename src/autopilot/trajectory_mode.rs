//! How the waypoints of a mission are flown in the `timed` (thesis 3.6.2)
//! and `trajectory` (thesis Chapter 5) execution modes: the timed leg time,
//! and LSPB trajectory segments through runs of consecutive waypoints, with
//! the fallback to `reach` mode when a segment cannot be planned or tracked.

use super::carrot::Carrot;
use super::machine::Autopilot;
use super::motion::Task;
use super::params::MissionExecution;
use super::types::*;
use crate::guidance::lspb::{self, LspbTrajectory, MissionTiming};
use crate::guidance::mission::{Mission, Waypoint};
use crate::guidance::trajectory::TrajectoryReference;
use crate::guidance::ReferenceSource;
use crate::model::{PhysState, Vec3};

/// Trajectory mode gives up (and flies the rest in reach mode) when the
/// vehicle is further than this many `carrot_lead`s from the trajectory point.
const TRAJECTORY_MAX_ERROR_LEADS: f64 = 2.0;
/// Trajectory mode starts a segment only from a reference at rest, m/s.
const TRAJECTORY_START_SPEED: f64 = 1e-3;

/// One trajectory segment of a mission flown in trajectory mode: the LSPB
/// trajectory through a run of consecutive waypoints (see `plan_run`).
#[derive(Debug, Clone)]
pub(super) struct TrajectoryRun {
    pub reference: TrajectoryReference,
    /// Sim time at which the trajectory starts, s.
    pub t0: f64,
    /// Mission index of each waypoint it flies through, in order, and the
    /// trajectory time at which it passes it, s.
    pub items: Vec<(usize, f64)>,
}

impl TrajectoryRun {
    /// Whether mission index `i` is one of the segment's waypoints.
    pub fn covers(&self, i: usize) -> bool {
        self.items.iter().any(|&(k, _)| k == i)
    }
    /// Whether mission index `i` is the segment's last waypoint.
    pub fn is_last(&self, i: usize) -> bool {
        self.items.last().is_some_and(|&(k, _)| k == i)
    }
    /// Trajectory time at which the segment passes mission index `i`, s.
    pub fn pass_time(&self, i: usize) -> Option<f64> {
        self.items.iter().find(|&&(k, _)| k == i).map(|&(_, t)| t)
    }
    fn end(&self) -> Vec3 {
        self.reference.trajectory().sample(f64::INFINITY).0
    }
}

/// State of the timed and trajectory execution modes.
#[derive(Debug, Clone, Default)]
pub(super) struct TrajectoryMode {
    /// Timed mode: when the current waypoint's leg time ends (sim time, s).
    pub timed_until: f64,
    /// Trajectory mode: the segment being flown.
    pub run: Option<TrajectoryRun>,
    /// Trajectory mode: waypoints up to this mission index fly in reach mode
    /// (a segment that could not be planned, or tracking was lost).
    pub reach_until: Option<usize>,
    /// Feed-forward acceleration of the reference, m/s^2 (trajectory mode).
    pub ff_accel: Vec3,
}

/// Timed mode's leg time over `len` m at speed `v` and acceleration `a`:
/// the trapezoid `L / v + v / a`, or the triangle `2 sqrt(L / a)` on a leg
/// too short to reach `v`, s.
fn leg_time(len: f64, v: f64, a: f64) -> f64 {
    if len >= v * v / a {
        len / v + v / a
    } else {
        2.0 * (len / a).sqrt()
    }
}

/// The waypoints of the trajectory segment that starts at index `first` of
/// `mission` (a waypoint): it and the waypoints after it, across
/// control-rate items (which apply as the trajectory passes them), up to
/// and including the first waypoint with a hold time (the vehicle stops
/// there), and before any other item: take-off, land, RTL, delay, speed
/// change and jump items end a segment.
fn run_items(mission: &[MissionItem], first: usize) -> Vec<(usize, Vec3)> {
    let mut out = Vec::new();
    for (i, m) in mission.iter().enumerate().skip(first) {
        match m.item {
            NavItem::Waypoint {
                position, hold_s, ..
            } => {
                out.push((i, position));
                if hold_s > 0.0 {
                    break;
                }
            }
            NavItem::SetRateReference { .. } => {}
            _ => break,
        }
    }
    out
}

impl Autopilot {
    /// Stop following a trajectory segment (the reference stays where it is,
    /// with its velocity, so that whatever follows brakes smoothly).
    pub(super) fn end_run(&mut self) {
        self.traj.run = None;
        self.traj.ff_accel = Vec3::zeros();
        if self.motion.task == Task::Trajectory {
            self.motion.task = Task::Fly {
                target: self.stop_point(),
            };
        }
    }

    /// How the current waypoint is flown: the mission's mode, except reach
    /// for a trajectory segment that could not be planned or tracked.
    pub(super) fn waypoint_mode(&self) -> MissionExecution {
        match (self.mission.exec, self.traj.reach_until) {
            (MissionExecution::Trajectory, Some(k)) if self.mission.cur <= k => {
                MissionExecution::Reach
            }
            (e, _) => e,
        }
    }

    /// Timed mode's leg time to `target` from `from`, s: the moving
    /// reference's own flight time at the speed and acceleration limits
    /// (see `leg_time`). The item's hold time is added by the caller.
    pub(super) fn timed_leg_time(&self, from: &Vec3, target: &Vec3) -> f64 {
        let d = target - from;
        let len = d.norm();
        if len < 1e-9 {
            return 0.0;
        }
        let v = Carrot::speed_limit(&d, &self.limits(self.p.mpc_z_vel_max_dn));
        leg_time(len, v, self.p.carrot_accel)
    }

    /// Plan and start the trajectory segment beginning at the current item,
    /// from the reference point once it is at rest (after a take-off it is;
    /// otherwise it brakes first). A segment that cannot be planned is flown
    /// in reach mode, announced with the reason.
    pub(super) fn begin_run(&mut self, t: f64) {
        self.end_run();
        if self.motion.carrot.vel.norm() > TRAJECTORY_START_SPEED {
            self.motion.task = Task::Fly {
                target: self.stop_point(),
            };
            self.mission.begun = None; // try again next instant
            return;
        }
        let items = run_items(&self.mission.items, self.mission.cur);
        let Some(&(last, _)) = items.last() else {
            return;
        };
        let first_seq = self.mission.items[self.mission.cur].seq;
        let last_seq = self.mission.items[last].seq;
        match self.plan_run(&items) {
            Ok(Some((reference, passes))) => {
                let traj = reference.trajectory();
                let text = format!(
                    "Trajectory: items {first_seq}-{last_seq}, {} waypoint(s), {:.1} s at up to {:.2} m/s",
                    items.len(),
                    traj.duration(),
                    traj.limits().v_max
                );
                self.emit(EventKind::Info, Severity::Info, text);
                self.traj.run = Some(TrajectoryRun {
                    reference,
                    t0: t,
                    items: items.iter().map(|&(i, _)| i).zip(passes).collect(),
                });
                self.motion.task = Task::Trajectory;
            }
            Ok(None) => {
                // Every waypoint is where the vehicle already is: reach mode
                // reaches them at once.
                self.traj.reach_until = Some(last);
                self.begin_item(t);
            }
            Err(why) => {
                let text = format!(
                    "Trajectory refused for items {first_seq}-{last_seq}: {why}; flying them in reach mode"
                );
                self.emit(EventKind::Info, Severity::Warning, text);
                self.traj.reach_until = Some(last);
                self.begin_item(t);
            }
        }
    }

    /// The LSPB trajectory (thesis eqs. 5.1-5.14, leg times from the speed
    /// limit, pseudo waypoints of Algorithm 3 so that it passes through
    /// every interior waypoint) from the reference point through `items`,
    /// and the time it passes each. Limits: the speed is the largest that
    /// keeps every leg within the horizontal (`MPC_XY_CRUISE` or the
    /// DO_CHANGE_SPEED in force), climb and descent limits; the acceleration
    /// bound is `carrot_accel` on every axis. A plan whose legs still break
    /// a limit is an error naming the leg, never clamped. `Ok(None)`: nothing
    /// to fly (every waypoint at the start).
    #[allow(clippy::type_complexity)]
    fn plan_run(
        &self,
        items: &[(usize, Vec3)],
    ) -> Result<Option<(TrajectoryReference, Vec<f64>)>, String> {
        let start = self.motion.carrot.pos;
        let lim = self.limits(self.p.mpc_z_vel_max_dn);
        let mut points = vec![start];
        points.extend(items.iter().map(|&(_, p)| p));
        let mut v_max = f64::INFINITY;
        for w in points.windows(2) {
            let d = w[1] - w[0];
            if d.norm() > 1e-9 {
                v_max = v_max.min(Carrot::speed_limit(&d, &lim));
            }
        }
        if !v_max.is_finite() {
            return Ok(None);
        }
        let a = self.p.carrot_accel;
        let limits = lspb::Limits::new(v_max, Vec3::new(a, a, a)).map_err(|e| e.to_string())?;
        let distinct = points
            .windows(2)
            .filter(|w| (w[1] - w[0]).norm() > 1e-9 * (1.0 + w[0].norm()))
            .count();
        let pseudo = distinct >= 2;
        let traj = LspbTrajectory::plan(&points, &limits, &MissionTiming::Speed, pseudo)
            .map_err(|e| e.to_string())?;
        for (j, v) in traj.leg_velocities().iter().enumerate() {
            let slack = 1.0 + 1e-6;
            if v.xy().norm() > lim.horizontal * slack
                || v.z > lim.up * slack
                || -v.z > lim.down * slack
            {
                return Err(format!(
                    "leg {j} needs ({:.2}, {:.2}, {:.2}) m/s, beyond the speed limits ({} m/s horizontal, {} up, {} down)",
                    v.x, v.y, v.z, lim.horizontal, lim.up, lim.down
                ));
            }
        }
        let mission = Mission {
            name: "trajectory segment".into(),
            description: String::new(),
            start,
            waypoints: items.iter().map(|&(_, p)| Waypoint::at(p, 0.0)).collect(),
        };
        let reference = TrajectoryReference::from_trajectory(traj, &mission);
        let passes = reference.arrivals().to_vec();
        Ok(Some((reference, passes)))
    }

    /// Trajectory task: the reference is the trajectory point at this
    /// instant (position, velocity, feed-forward acceleration); the moving
    /// reference point follows it, so that a mode change brakes from the
    /// trajectory's velocity. At the end: hold the last point. A vehicle
    /// too far from the trajectory point abandons it for reach mode.
    pub(super) fn follow_trajectory(&mut self, pos: &Vec3) {
        let Some(run) = self.traj.run.as_mut() else {
            self.motion.task = Task::Fly {
                target: self.stop_point(),
            };
            return;
        };
        let tau = self.t - run.t0;
        let r = run.reference.at(tau, &PhysState::zeros());
        let duration = run.reference.trajectory().duration();
        let end = run.end();
        let last = run.items.last().map_or(self.mission.cur, |&(i, _)| i);
        let error = (r.position - pos).norm();
        let max_error = TRAJECTORY_MAX_ERROR_LEADS * self.p.carrot_lead;
        if error > max_error {
            let text = format!(
                "Trajectory abandoned: vehicle {error:.2} m from it (limit {max_error:.2} m); reach mode up to the segment's end"
            );
            self.emit(EventKind::Info, Severity::Warning, text);
            self.traj.reach_until = Some(last);
            self.traj.run = None;
            self.traj.ff_accel = Vec3::zeros();
            self.motion.carrot = Carrot::at(*pos);
            self.motion.task = Task::Fly {
                target: self.stop_point(),
            };
            self.mission.begun = None;
            return;
        }
        if tau >= duration {
            self.motion.carrot = Carrot::at(end);
            self.traj.ff_accel = Vec3::zeros();
            self.motion.task = Task::Fly { target: end };
            return;
        }
        self.motion.carrot = Carrot {
            pos: r.position,
            vel: r.velocity,
        };
        self.traj.ff_accel = r.acceleration;
        self.motion.leg_start = r.leg_start;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;

    use super::super::mission::tests::wp;

    #[test]
    fn leg_time_is_a_trapezoid_or_a_triangle() {
        // 10 m at 2 m/s, 1 m/s^2: cruise reached (4 m to accelerate and brake).
        assert!((leg_time(10.0, 2.0, 1.0) - 7.0).abs() < 1e-12);
        // 1 m: never reaches 2 m/s, accelerates half way and brakes.
        assert!((leg_time(1.0, 2.0, 1.0) - 2.0).abs() < 1e-12);
        // Continuous where the two meet (L = v^2 / a).
        assert!((leg_time(4.0, 2.0, 1.0) - 2.0 * 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_run_crosses_rate_items_and_stops_at_a_hold_or_another_item() {
        let rate = MissionItem {
            seq: 1,
            item: NavItem::SetRateReference {
                hz: 100.0,
                fixed_rate: false,
            },
        };
        let items = vec![wp(0, 1.0, 0.0), rate, wp(2, 2.0, 3.0), wp(3, 3.0, 0.0)];
        let run: Vec<usize> = run_items(&items, 0).iter().map(|r| r.0).collect();
        assert_eq!(run, vec![0, 2]);
        let speed = MissionItem {
            seq: 4,
            item: NavItem::ChangeSpeed { speed: 1.0 },
        };
        let items = vec![wp(0, 1.0, 0.0), speed, wp(2, 2.0, 0.0)];
        assert_eq!(run_items(&items, 0).len(), 1);
    }

    #[test]
    fn a_planned_segment_passes_its_waypoints_in_order_within_the_limits() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.motion = super::super::motion::Motion::at(Vec3::new(0.0, 0.0, 2.0));
        let items = [(0, Vec3::new(3.0, 0.0, 2.0)), (1, Vec3::new(3.0, 3.0, 2.0))];
        let (reference, passes) = a.plan_run(&items).unwrap().unwrap();
        assert_eq!(passes.len(), 2);
        assert!(passes[0] > 0.0 && passes[1] > passes[0], "{passes:?}");
        let v = reference.trajectory().limits().v_max;
        assert!(v <= a.p.mpc_xy_cruise + 1e-9, "{v}");
        // Nothing to fly: every waypoint where the reference already is.
        assert!(a
            .plan_run(&[(0, Vec3::new(0.0, 0.0, 2.0))])
            .unwrap()
            .is_none());
    }

    #[test]
    fn run_bookkeeping_finds_pass_times_and_the_last_waypoint() {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.motion = super::super::motion::Motion::at(Vec3::new(0.0, 0.0, 2.0));
        let (reference, _) = a
            .plan_run(&[(0, Vec3::new(3.0, 0.0, 2.0))])
            .unwrap()
            .unwrap();
        let run = TrajectoryRun {
            reference,
            t0: 1.0,
            items: vec![(2, 0.5), (4, 1.5)],
        };
        assert!(run.covers(4) && !run.covers(3));
        assert!(run.is_last(4) && !run.is_last(2));
        assert_eq!(run.pass_time(2), Some(0.5));
        assert_eq!(run.pass_time(3), None);
        assert!((run.end() - Vec3::new(3.0, 0.0, 2.0)).norm() < 1e-9);
    }
}
