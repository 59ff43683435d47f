//! The motion primitives ([`Task`]) every mode is made of, and how each one
//! drives the moving reference point ([`super::carrot`]) once per instant.

use super::carrot::{Carrot, Limits};
use super::machine::Autopilot;
use super::offboard::Setpoint;
use super::types::*;
use crate::guidance::Reference;
use crate::model::Vec3;

/// One motion primitive; every mode is a sequence of these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Task {
    /// Landed: motors off, the reference follows the vehicle.
    Idle,
    /// Vertical climb (or descent) to `target` (take-off).
    Climb {
        target: Vec3,
    },
    /// Fly to `target` and stay there (Hold, waypoints, repositioning).
    Fly {
        target: Vec3,
    },
    /// Land: first fly to `xy` at the current height (if given), then descend.
    Land {
        xy: Option<(f64, f64)>,
        descending: bool,
    },
    /// RTL: climb to `z`, fly home at `z`, then land at home.
    RtlClimb {
        z: f64,
    },
    RtlReturn {
        z: f64,
    },
    /// Follow the offboard setpoint.
    Offboard,
    /// Follow the sticks (POSITION, ALTITUDE: [`super::manual`]).
    Manual,
    /// Circle the orbit's centre ([`super::orbit`]).
    Orbit,
    /// Follow the planned trajectory segment (`TrajectoryMode::run`).
    Trajectory,
}

/// What the vehicle is doing and where its reference point is.
#[derive(Debug, Clone)]
pub(super) struct Motion {
    pub task: Task,
    pub carrot: Carrot,
    /// Start of the current leg (the controller's cross-track reference).
    pub leg_start: Vec3,
    /// Horizontal speed set by DO_CHANGE_SPEED, m/s (None: `MPC_XY_CRUISE`).
    pub speed: Option<f64>,
    /// Horizontal speed of the HOLD leg a DO_REPOSITION started, m/s: it
    /// overrides `speed` until the next mode change (PX4's reposition
    /// setpoint carries its own cruising speed, `navigator_main.cpp`).
    pub leg_speed: Option<f64>,
    /// Heading a DO_REPOSITION asked HOLD to turn to, rad ENU (None: keep).
    pub hold_yaw: Option<f64>,
    pub offboard: Option<Setpoint>,
    /// The last stick input (MANUAL_CONTROL).
    pub sticks: Option<super::manual::Sticks>,
    /// The reference's acceleration toward an offboard velocity setpoint or
    /// the sticks' demand, m/s^2 (the feed-forward; zero otherwise).
    pub offboard_accel: Vec3,
    /// The heading reference ([`super::yaw`]).
    pub yaw: YawReference,
    /// The orbit flown in ORBIT.
    pub orbit: Option<super::orbit::Orbit>,
    /// Why the last offboard setpoint was refused, if it was.
    pub setpoint_refusal: Option<String>,
    /// Height the last take-off started from, m.
    pub liftoff_z: f64,
    /// Take-off altitude above home chosen while disarmed, m: the climb
    /// starts on arming.
    pub pending_takeoff: Option<f64>,
}

impl Motion {
    /// At rest at `p`, idle.
    pub fn at(p: Vec3) -> Self {
        Motion {
            task: Task::Idle,
            carrot: Carrot::at(p),
            leg_start: p,
            speed: None,
            leg_speed: None,
            hold_yaw: None,
            offboard: None,
            sticks: None,
            offboard_accel: Vec3::zeros(),
            yaw: YawReference::default(),
            orbit: None,
            setpoint_refusal: None,
            liftoff_z: p.z,
            pending_takeoff: None,
        }
    }
}

impl Autopilot {
    /// Braking point: where the reference stops if it decelerates now.
    pub(super) fn stop_point(&self) -> Vec3 {
        let v = self.motion.carrot.vel.norm();
        self.motion.carrot.pos + self.motion.carrot.vel * (v / (2.0 * self.p.carrot_accel))
    }

    /// Where the active motion primitive is headed, local ENU: what PX4's
    /// navigator publishes as `position_setpoint_triplet.current` and
    /// POSITION_TARGET_GLOBAL_INT / NAV_CONTROLLER_OUTPUT report (PX4
    /// `mavlink/streams/POSITION_TARGET_GLOBAL_INT.hpp`), while the moving
    /// reference point approaches it. The climb's or flight's target; the
    /// landing point on the ground at home's height; the top of RTL's climb,
    /// then the return point (chosen from the reference point); the offboard
    /// position setpoint (the reference point without one); the orbit's and
    /// the sticks' reference point; the current waypoint of a trajectory
    /// run. `None` while idle.
    pub fn target(&self) -> Option<Vec3> {
        let c = self.motion.carrot.pos;
        match self.motion.task {
            Task::Idle => None,
            Task::Climb { target } | Task::Fly { target } => Some(target),
            Task::Land { xy, .. } => {
                let (x, y) = xy.unwrap_or((c.x, c.y));
                Some(Vec3::new(x, y, self.home.z))
            }
            Task::RtlClimb { z } => Some(Vec3::new(c.x, c.y, z)),
            Task::RtlReturn { z } => {
                let (_, to) = self.rtl_destination(&c);
                Some(Vec3::new(to.x, to.y, z))
            }
            Task::Offboard => Some(
                self.motion
                    .offboard
                    .and_then(|s| s.sp.position)
                    .unwrap_or(c),
            ),
            Task::Trajectory => match self.mission.items.get(self.mission.cur) {
                Some(MissionItem {
                    item: NavItem::Waypoint { position, .. },
                    ..
                }) => Some(*position),
                _ => Some(c),
            },
            Task::Orbit | Task::Manual => Some(c),
        }
    }

    /// The moving reference's limits with descent speed `down`, m/s.
    pub(super) fn limits(&self, down: f64) -> Limits {
        Limits {
            horizontal: self
                .motion
                .leg_speed
                .or(self.motion.speed)
                .unwrap_or(self.p.mpc_xy_cruise),
            up: self.p.mpc_z_vel_max_up,
            down,
            accel: self.p.carrot_accel,
            lead: self.p.carrot_lead,
        }
    }

    /// Climb vertically to `target`; from the ground this is a take-off.
    pub(super) fn start_climb(&mut self, target: Vec3) {
        if self.landed == LandedState::OnGround {
            self.motion.liftoff_z = self.motion.carrot.pos.z;
            self.set_landed(LandedState::Takeoff);
        }
        self.motion.leg_start = self.motion.carrot.pos;
        self.motion.task = Task::Climb { target };
    }

    /// Straight above the reference point, `altitude` m above home.
    pub(super) fn takeoff_target(&self, altitude: f64) -> Vec3 {
        Vec3::new(
            self.motion.carrot.pos.x,
            self.motion.carrot.pos.y,
            self.home.z + altitude,
        )
    }

    /// The reference while flying: the moving point, the trajectory's
    /// feed-forward acceleration in trajectory mode, and in OFFBOARD
    /// (`flying`) the setpoint's feed-forward (`offboard_feedforward`: its
    /// velocity and acceleration once close to a position setpoint, else
    /// the reference's acceleration and the setpoint's).
    pub(super) fn motion_reference(&self, flying: bool) -> Reference {
        let mut reference = Reference {
            position: self.motion.carrot.pos,
            velocity: self.motion.carrot.vel,
            acceleration: if self.motion.task == Task::Trajectory {
                self.traj.ff_accel
            } else {
                Vec3::zeros()
            },
            leg_start: self.motion.leg_start,
            waypoint: self.mission.cur,
            rate_ref: None,
        };
        if self.motion.task == Task::Manual && flying {
            reference.acceleration = self.motion.offboard_accel;
        }
        if self.mode == FlightMode::Offboard && flying {
            self.offboard_feedforward(&mut reference);
        }
        reference
    }

    /// One instant of motion: the mission step, offboard lift-off, then the
    /// task's move of the reference point and what follows when it ends.
    /// Disarmed or terminated nothing moves: the reference follows the vehicle.
    pub(super) fn step_tasks(&mut self, t: f64, dt: f64, pos: &Vec3) {
        if !self.armed || self.terminated() {
            self.motion.task = Task::Idle;
            self.move_carrot(dt, pos);
            return;
        }
        if self.mode == FlightMode::Mission && self.armed {
            self.step_mission(t, pos);
        }
        if self.mode == FlightMode::Offboard && self.armed {
            self.step_offboard(pos);
        }
        if matches!(self.mode, FlightMode::Position | FlightMode::Altitude) && self.armed {
            self.step_manual(pos);
        }
        if self.move_carrot(dt, pos) {
            // The primitive finished.
            match (self.motion.task, self.mode) {
                (Task::Climb { target }, FlightMode::Takeoff) => {
                    self.set_landed(LandedState::InAir);
                    self.set_mode(FlightMode::Hold);
                    self.motion.task = Task::Fly { target };
                }
                (Task::Climb { target }, _) => {
                    self.set_landed(LandedState::InAir);
                    self.motion.task = Task::Fly { target };
                }
                _ => {}
            }
        }
    }

    /// Move the reference for the current task; true when a climb, RTL
    /// stage or approach finished.
    fn move_carrot(&mut self, dt: f64, pos: &Vec3) -> bool {
        let down = self.p.mpc_z_vel_max_dn;
        let land = self.p.mpc_land_speed;
        match self.motion.task {
            Task::Idle => {
                self.motion.carrot = Carrot::at(*pos);
                false
            }
            Task::Climb { target } => {
                let lim = self.limits(down);
                self.motion.carrot.advance(&target, dt, &lim, pos);
                self.motion.carrot.arrived(&target)
                    && (pos.z - target.z).abs() < self.p.nav_mc_alt_rad
            }
            Task::Fly { target } => {
                let lim = self.limits(down);
                self.motion.carrot.advance(&target, dt, &lim, pos);
                false
            }
            Task::Offboard => {
                self.move_offboard(dt, pos);
                false
            }
            Task::Orbit => {
                self.move_orbit(dt, pos);
                false
            }
            Task::Manual => {
                self.move_manual(dt, pos);
                false
            }
            Task::Trajectory => {
                self.follow_trajectory(pos);
                false
            }
            Task::Land { xy, descending } => {
                let c = self.motion.carrot.pos;
                if !descending {
                    let (x, y) = xy.unwrap_or((c.x, c.y));
                    let target = Vec3::new(x, y, c.z);
                    let lim = self.limits(down);
                    self.motion.carrot.advance(&target, dt, &lim, pos);
                    if self.motion.carrot.arrived(&target)
                        && (pos.xy() - target.xy()).norm() < self.p.nav_acc_rad
                    {
                        self.motion.task = Task::Land {
                            xy,
                            descending: true,
                        };
                        self.set_landed(LandedState::Landing);
                    }
                } else {
                    let (x, y) = xy.unwrap_or((c.x, c.y));
                    // A target far below: the lead limit keeps the carrot
                    // within reach once the ground stops the vehicle.
                    let target = Vec3::new(x, y, c.z - 1e3);
                    let lim = self.limits(land);
                    self.motion.carrot.advance(&target, dt, &lim, pos);
                }
                false
            }
            Task::RtlClimb { z } => {
                let c = self.motion.carrot.pos;
                let target = Vec3::new(c.x, c.y, z);
                let lim = self.limits(down);
                self.motion.carrot.advance(&target, dt, &lim, pos);
                if self.motion.carrot.arrived(&target) && (pos.z - z).abs() < self.p.nav_mc_alt_rad
                {
                    self.motion.leg_start = self.motion.carrot.pos;
                    self.motion.task = Task::RtlReturn { z };
                    let text = match self.rtl_destination(pos).0 {
                        0 => "RTL: returning home".to_string(),
                        k => format!("RTL: returning to rally point {k}"),
                    };
                    self.emit(EventKind::Info, Severity::Info, text);
                }
                false
            }
            Task::RtlReturn { z } => {
                let (_, to) = self.rtl_destination(pos);
                let target = Vec3::new(to.x, to.y, z);
                let lim = self.limits(down);
                self.motion.carrot.advance(&target, dt, &lim, pos);
                if self.motion.carrot.arrived(&target)
                    && (pos.xy() - target.xy()).norm() < self.p.nav_acc_rad
                {
                    self.motion.task = Task::Land {
                        xy: Some((to.x, to.y)),
                        descending: true,
                    };
                    self.set_landed(LandedState::Landing);
                    self.emit(EventKind::Info, Severity::Info, "RTL: landing".into());
                }
                false
            }
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;

    /// Armed in the air with the reference at rest at `p` (default
    /// parameters): the start of the autopilot's motion unit tests.
    pub(crate) fn flying_at(p: Vec3) -> Autopilot {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.armed = true;
        a.landed = LandedState::InAir;
        a.motion = Motion::at(p);
        a
    }

    #[test]
    fn stop_point_is_the_braking_distance_ahead() {
        let mut a = flying_at(Vec3::new(1.0, 0.0, 2.0));
        a.motion.carrot.vel = Vec3::new(2.0, 0.0, 0.0);
        let d = 2.0 * 2.0 / (2.0 * a.p.carrot_accel);
        assert!((a.stop_point() - Vec3::new(1.0 + d, 0.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn the_target_is_where_the_task_ends_not_the_moving_point() {
        let mut a = flying_at(Vec3::new(1.0, 2.0, 3.0));
        a.motion.task = Task::Idle;
        assert_eq!(a.target(), None);
        let goal = Vec3::new(8.0, -4.0, 5.0);
        a.motion.task = Task::Fly { target: goal };
        assert_eq!(a.target(), Some(goal));
        // Landing where it is: straight down to home's height.
        a.motion.task = Task::Land {
            xy: None,
            descending: true,
        };
        assert_eq!(a.target(), Some(Vec3::new(1.0, 2.0, 0.0)));
        // RTL's return leg: home at the return height.
        a.motion.task = Task::RtlReturn { z: 30.0 };
        assert_eq!(a.target(), Some(Vec3::new(0.0, 0.0, 30.0)));
    }

    #[test]
    fn limits_take_the_commanded_speed_over_cruise() {
        let mut a = flying_at(Vec3::zeros());
        assert_eq!(a.limits(1.0).horizontal, a.p.mpc_xy_cruise);
        a.motion.speed = Some(3.5);
        let l = a.limits(0.7);
        assert_eq!((l.horizontal, l.down), (3.5, 0.7));
    }

    #[test]
    fn a_descending_landing_moves_the_reference_down_at_most_the_land_speed() {
        let p = Vec3::new(0.0, 0.0, 3.0);
        let mut a = flying_at(p);
        a.motion.task = Task::Land {
            xy: None,
            descending: true,
        };
        for _ in 0..100 {
            a.move_carrot(0.02, &p);
        }
        let c = a.motion.carrot;
        assert!(c.pos.z < p.z, "{:?}", c.pos);
        assert!(-c.vel.z <= a.p.mpc_land_speed + 1e-9, "{:?}", c.vel);
        assert_eq!(c.pos.xy(), p.xy());
    }

    #[test]
    fn a_finished_take_off_climb_switches_to_hold_there() {
        let target = Vec3::new(0.0, 0.0, 2.0);
        let mut a = flying_at(target);
        a.mode = FlightMode::Takeoff;
        a.landed = LandedState::Takeoff;
        a.motion.task = Task::Climb { target };
        a.step_tasks(0.0, 0.02, &target);
        assert_eq!(a.mode, FlightMode::Hold);
        assert_eq!(a.landed, LandedState::InAir);
        assert_eq!(a.motion.task, Task::Fly { target });
    }

    #[test]
    fn offboard_velocity_feeds_forward_only_near_the_setpoint() {
        let mut a = flying_at(Vec3::new(0.0, 0.0, 2.0));
        a.mode = FlightMode::Offboard;
        let v = Vec3::new(1.0, 0.0, 0.0);
        a.motion.offboard = Some(Setpoint {
            t: 0.0,
            sp: OffboardSetpoint {
                position: Some(Vec3::new(0.0, 0.0, 2.0)),
                velocity: Some(v),
                ..OffboardSetpoint::default()
            },
            held: None,
        });
        assert_eq!(a.motion_reference(true).velocity, v);
        assert_eq!(a.motion_reference(false).velocity, Vec3::zeros());
        a.motion.offboard.as_mut().unwrap().sp.position = Some(Vec3::new(10.0, 0.0, 2.0));
        assert_eq!(a.motion_reference(true).velocity, Vec3::zeros());
    }
}
