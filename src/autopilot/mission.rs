//! Mission progress: the active items, which one is current, and how an
//! item begins, is reached, advances and finishes the mission (PX4's
//! navigator mission block). How waypoints are flown in timed and
//! trajectory mode is in `trajectory_mode.rs`.

use super::error::AutopilotError;
use super::machine::{finite3, Autopilot};
use super::motion::Task;
use super::params::MissionExecution;
use super::types::*;
use crate::model::Vec3;

/// The active mission and how far it has got.
#[derive(Debug, Clone)]
pub(super) struct MissionProgress {
    pub items: Vec<MissionItem>,
    /// Index (not seq) of the current item.
    pub cur: usize,
    /// The item whose motion has been chosen (`begin_item`), if any.
    pub begun: Option<usize>,
    pub reached_any: bool,
    pub finished: bool,
    pub started: bool,
    /// When the vehicle entered the current waypoint's acceptance volume, s.
    pub in_radius_since: Option<f64>,
    /// When the current item began, s.
    pub item_t0: f64,
    /// An implicit take-off before the first item is climbing.
    pub takeoff: bool,
    /// How the waypoints of the running mission are flown (latched at start).
    pub exec: MissionExecution,
    /// How often each DO_JUMP (by item index) has been taken.
    pub jumps_taken: Vec<u32>,
}

impl MissionProgress {
    /// No mission; waypoints will fly in `exec` mode.
    pub fn new(exec: MissionExecution) -> Self {
        MissionProgress {
            items: Vec::new(),
            cur: 0,
            begun: None,
            reached_any: false,
            finished: false,
            started: false,
            in_radius_since: None,
            item_t0: 0.0,
            takeoff: false,
            exec,
            jumps_taken: Vec::new(),
        }
    }

    /// The index of the item with sequence number `seq`.
    pub fn index_of(&self, seq: u16) -> Option<usize> {
        self.items.iter().position(|m| m.seq == seq)
    }

    /// The last waypoint before item `i`, the start of its leg.
    pub fn waypoint_before(&self, i: usize) -> Option<Vec3> {
        self.items[..i].iter().rev().find_map(|m| match m.item {
            NavItem::Waypoint { position, .. } => Some(position),
            _ => None,
        })
    }
}

impl Autopilot {
    /// MISSION_CURRENT contents (PX4's derivation):
    /// NoMission without items; Complete once every item is done; Active
    /// while MISSION mode executes it (armed); Paused when another mode took
    /// over after it had started; NotStarted before that.
    pub fn mission_status(&self) -> MissionStatus {
        let m = &self.mission;
        let total = m.items.len().min(u16::MAX as usize - 1) as u16;
        if m.items.is_empty() {
            return MissionStatus {
                current_seq: 0,
                total: 0,
                state: MissionState::NoMission,
                mode: MissionMode::Unknown,
            };
        }
        let idx = m.cur.min(m.items.len() - 1);
        let state = if m.finished {
            MissionState::Complete
        } else if self.mode == FlightMode::Mission && self.armed {
            MissionState::Active
        } else if m.started || m.reached_any {
            MissionState::Paused
        } else {
            MissionState::NotStarted
        };
        MissionStatus {
            current_seq: m.items[idx].seq,
            total,
            state,
            mode: if self.mode == FlightMode::Mission {
                MissionMode::InMission
            } else {
                MissionMode::Suspended
            },
        }
    }

    fn check_item(&self, i: usize, m: &MissionItem, items: &[MissionItem]) -> Result<(), String> {
        let at = format!("mission item {i} (seq {})", m.seq);
        match m.item {
            NavItem::Waypoint {
                position,
                hold_s,
                acceptance_radius,
                yaw,
            } => {
                if !finite3(&position) {
                    return Err(format!(
                        "{at}: waypoint position {position:?} is not finite"
                    ));
                }
                if hold_s.is_nan() || hold_s < 0.0 {
                    return Err(format!("{at}: hold time {hold_s} s must be >= 0"));
                }
                if acceptance_radius.is_infinite() {
                    return Err(format!("{at}: acceptance radius is infinite"));
                }
                if yaw.is_some_and(|y| !y.is_finite()) {
                    return Err(format!("{at}: yaw is not finite (use None)"));
                }
            }
            NavItem::Takeoff { altitude } => {
                if altitude.is_infinite() || altitude <= 0.0 {
                    return Err(format!(
                        "{at}: take-off altitude {altitude} m must be positive"
                    ));
                }
            }
            NavItem::Land { position } => {
                if position.is_some_and(|p| !p.x.is_finite() || !p.y.is_finite()) {
                    return Err(format!("{at}: land position is not finite"));
                }
            }
            NavItem::ReturnToLaunch => {}
            NavItem::Delay { seconds } => {
                if !(seconds.is_finite() && seconds >= 0.0) {
                    return Err(format!("{at}: delay {seconds} s must be finite and >= 0"));
                }
            }
            NavItem::ChangeSpeed { speed } => {
                if speed > self.p.mpc_xy_vel_max {
                    return Err(format!(
                        "{at}: speed {speed} m/s exceeds MPC_XY_VEL_MAX = {} m/s",
                        self.p.mpc_xy_vel_max
                    ));
                }
            }
            NavItem::SetRateReference { hz, .. } => {
                self.check_rate(hz).map_err(|e| format!("{at}: {e}"))?;
            }
            NavItem::SetCurrent { seq } | NavItem::Jump { seq, .. } => {
                if !items.iter().any(|o| o.seq == seq) {
                    return Err(format!(
                        "{at}: jumps to seq {seq}, which is not in the mission"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Make `items` the active mission (a completed, valid upload). Progress
    /// restarts: current = first item, nothing reached, state NotStarted, so
    /// that MAVSDK cannot count the old mission's progress toward the new
    /// one. Invalid items are refused with the reason and the active mission
    /// is left untouched.
    pub fn replace_mission(&mut self, items: Vec<MissionItem>) -> Result<(), AutopilotError> {
        if items.len() >= u16::MAX as usize {
            return Err(AutopilotError::Mission(format!(
                "{} items: more than a mission can hold",
                items.len()
            )));
        }
        for (i, m) in items.iter().enumerate() {
            self.check_item(i, m, &items)
                .map_err(AutopilotError::Mission)?;
            if items[..i].iter().any(|o| o.seq == m.seq) {
                return Err(AutopilotError::Mission(format!(
                    "mission item {i}: seq {} appears twice",
                    m.seq
                )));
            }
        }
        let n = items.len();
        self.mission.items = items;
        self.reset_progress();
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Mission with {n} items accepted"),
        );
        if n == 0 && self.mode == FlightMode::Mission {
            self.set_mode(FlightMode::Hold);
        }
        Ok(())
    }

    /// Clear the mission (MISSION_CLEAR_ALL): state NoMission; MISSION mode
    /// falls back to HOLD.
    pub fn clear_mission(&mut self) {
        self.mission.items.clear();
        self.reset_progress();
        self.emit(EventKind::Info, Severity::Info, "Mission cleared".into());
        if self.mode == FlightMode::Mission {
            self.set_mode(FlightMode::Hold);
        }
    }

    pub(super) fn reset_progress(&mut self) {
        let m = &mut self.mission;
        m.cur = 0;
        m.begun = None;
        m.reached_any = false;
        m.finished = false;
        m.started = false;
        m.in_radius_since = None;
        m.takeoff = false;
        m.jumps_taken = vec![0; m.items.len()];
        self.end_run();
        self.traj.reach_until = None;
    }

    /// Start (or resume) the mission, from item `first` (a seq) if given.
    pub(super) fn start_mission(&mut self, first: Option<u16>) -> Result<Accepted, Refusal> {
        use RefusalKind::*;
        if self.mission.items.is_empty() {
            return self.refused(
                TemporarilyRejected,
                "Mission start rejected: no mission uploaded",
            );
        }
        if let Some(seq) = first {
            let Some(i) = self.mission.index_of(seq) else {
                return self.refused(
                    Denied,
                    format!("Mission start denied: no mission item {seq}"),
                );
            };
            self.mission.cur = i;
            self.mission.begun = None;
            self.mission.finished = false;
            self.end_run();
        } else if self.mode == FlightMode::Mission && !self.mission.finished {
            return Ok(Accepted { changed: false });
        }
        if self.mission.finished {
            // A completed mission restarts from the beginning (PX4).
            self.reset_progress();
        }
        self.set_mode(FlightMode::Mission);
        self.mission.begun = None;
        self.end_run();
        self.traj.reach_until = None;
        self.mission.exec = self.p.cps_mis_mode;
        self.emit(
            EventKind::Info,
            Severity::Info,
            format!("Mission: waypoints in {} mode", self.mission.exec.name()),
        );
        Ok(Accepted { changed: true })
    }

    pub(super) fn item_reached(&mut self) {
        let seq = self.mission.items[self.mission.cur].seq;
        self.mission.reached_any = true;
        self.emit(
            EventKind::ItemReached(seq),
            Severity::Info,
            format!("Mission item {seq} reached"),
        );
        self.advance_item();
    }

    fn advance_item(&mut self) {
        self.mission.cur += 1;
        self.mission.begun = None;
        self.mission.in_radius_since = None;
        if let Some(m) = self.mission.items.get(self.mission.cur) {
            let seq = m.seq;
            self.emit(
                EventKind::CurrentItemChanged(seq),
                Severity::Info,
                format!("Mission: current item {seq}"),
            );
        }
    }

    fn finish_mission(&mut self) {
        self.mission.finished = true;
        self.mission.cur = self.mission.items.len().saturating_sub(1);
        self.mission.begun = None;
        self.emit(
            EventKind::MissionFinished,
            Severity::Info,
            "Mission finished, holding".into(),
        );
        self.set_mode(FlightMode::Hold);
    }

    /// Begin the current item: choose the motion for it.
    pub(super) fn begin_item(&mut self, t: f64) {
        let cur = self.mission.cur;
        let item = self.mission.items[cur].item;
        self.mission.begun = Some(cur);
        self.mission.item_t0 = t;
        self.mission.in_radius_since = None;
        let c = self.motion.carrot.pos;
        match item {
            NavItem::Waypoint {
                position, hold_s, ..
            } => match self.waypoint_mode() {
                MissionExecution::Reach => {
                    self.motion.leg_start = self.mission.waypoint_before(cur).unwrap_or(c);
                    self.motion.task = Task::Fly { target: position };
                }
                MissionExecution::Timed => {
                    self.motion.leg_start = self.mission.waypoint_before(cur).unwrap_or(c);
                    self.motion.task = Task::Fly { target: position };
                    self.traj.timed_until = t + self.timed_leg_time(&c, &position) + hold_s;
                }
                MissionExecution::Trajectory => {
                    if !self.traj.run.as_ref().is_some_and(|r| r.covers(cur)) {
                        self.begin_run(t);
                    }
                }
            },
            NavItem::Takeoff { altitude } => {
                let alt = if altitude.is_nan() {
                    self.p.mis_takeoff_alt
                } else {
                    altitude
                };
                let target = self.takeoff_target(alt);
                if self.in_air() && c.z >= target.z - self.p.nav_mc_alt_rad {
                    // Already that high: reached at once (no descent).
                    self.motion.task = Task::Fly {
                        target: self.stop_point(),
                    };
                } else {
                    self.start_climb(target);
                }
            }
            NavItem::Land { position } => {
                let xy = position.map(|p| (p.x, p.y));
                self.motion.leg_start = c;
                self.motion.task = Task::Land {
                    xy,
                    descending: xy.is_none(),
                };
                if xy.is_none() {
                    self.set_landed(LandedState::Landing);
                }
            }
            NavItem::ReturnToLaunch => {
                self.motion.leg_start = c;
                self.motion.task = Task::RtlClimb {
                    z: c.z.max(self.home.z + self.p.rtl_return_alt),
                };
            }
            NavItem::Delay { .. } => {
                self.motion.task = Task::Fly {
                    target: self.stop_point(),
                };
            }
            _ => {}
        }
    }

    /// Apply DO items at once (a bounded loop, so that a jump cycle cannot
    /// hang the control step); false when the current item is not a NAV
    /// item afterwards (finished, or a jump cycle to retry next instant).
    fn apply_do_items(&mut self) -> bool {
        for _ in 0..=self.mission.items.len() {
            let Some(m) = self.mission.items.get(self.mission.cur) else {
                break;
            };
            match m.item {
                NavItem::ChangeSpeed { speed } => {
                    self.motion.speed = (speed.is_finite() && speed > 0.0).then_some(speed);
                    self.advance_item();
                }
                NavItem::SetRateReference { hz, fixed_rate } => {
                    self.set_rate(hz, fixed_rate);
                    self.advance_item();
                }
                NavItem::SetCurrent { seq } => self.jump_to(seq),
                NavItem::Jump { seq, repeat } => {
                    let cur = self.mission.cur;
                    self.mission.jumps_taken.resize(self.mission.items.len(), 0);
                    let taken = self.mission.jumps_taken[cur];
                    if repeat < 0 || (taken as i64) < repeat as i64 {
                        self.mission.jumps_taken[cur] = taken.saturating_add(1);
                        self.jump_to(seq);
                    } else {
                        self.advance_item();
                    }
                }
                _ => break,
            }
        }
        if self.mission.cur >= self.mission.items.len() {
            self.finish_mission();
            return false;
        }
        self.mission.items[self.mission.cur].item.is_nav()
    }

    /// Continue the mission at item `seq` (DO_SET_MISSION_CURRENT, DO_JUMP).
    fn jump_to(&mut self, seq: u16) {
        let m = &mut self.mission;
        m.cur = m.index_of(seq).unwrap_or(m.items.len());
        m.begun = None;
        m.in_radius_since = None;
        if let Some(item) = m.items.get(m.cur) {
            let seq = item.seq;
            self.emit(
                EventKind::CurrentItemChanged(seq),
                Severity::Info,
                format!("Mission: jump to item {seq}"),
            );
        }
    }

    /// One instant of MISSION mode: DO items, the implicit take-off, begin
    /// the current item, and advance when it is reached.
    pub(super) fn step_mission(&mut self, t: f64, pos: &Vec3) {
        if self.mission.items.is_empty() || self.mission.finished {
            return;
        }
        self.mission.started = true;
        if !self.apply_do_items() {
            return;
        }
        // Armed on the ground: an implicit take-off first (MAVSDK's mission
        // example arms and starts without a take-off), unless the item is a
        // take-off itself, or a landing (reached at once on the ground).
        let cur = self.mission.cur;
        let item = self.mission.items[cur].item;
        let needs_air = matches!(item, NavItem::Waypoint { .. } | NavItem::Delay { .. });
        if self.landed == LandedState::OnGround && needs_air && !self.mission.takeoff {
            self.mission.takeoff = true;
            let target = self.takeoff_target(self.p.mis_takeoff_alt);
            self.start_climb(target);
            self.emit(
                EventKind::Info,
                Severity::Info,
                "Mission: taking off first".into(),
            );
            return;
        }
        if self.mission.takeoff {
            if matches!(self.motion.task, Task::Climb { .. }) {
                return;
            }
            self.mission.takeoff = false;
        }
        if self.mission.begun != Some(cur) {
            self.begin_item(t);
        }
        if self.mission.begun != Some(cur) {
            return; // a trajectory segment waits for the reference to stop
        }
        if self.item_done(t, pos) {
            let last_of_run = self.traj.run.as_ref().is_some_and(|r| r.is_last(cur));
            self.item_reached();
            if last_of_run {
                self.end_run();
            }
        }
    }

    /// Whether the current (begun) item is reached at `t` with the vehicle at `pos`.
    fn item_done(&mut self, t: f64, pos: &Vec3) -> bool {
        let cur = self.mission.cur;
        let waypoint_mode = self.waypoint_mode();
        match self.mission.items[cur].item {
            NavItem::Waypoint { .. } if waypoint_mode == MissionExecution::Timed => {
                t >= self.traj.timed_until
            }
            NavItem::Waypoint { .. }
                if self
                    .traj
                    .run
                    .as_ref()
                    .is_some_and(|r| r.covers(cur) && !r.is_last(cur)) =>
            {
                // Passed by the trajectory (the last waypoint of a segment is
                // reached as in reach mode once the trajectory has ended).
                self.traj
                    .run
                    .as_ref()
                    .and_then(|r| r.pass_time(cur).map(|p| t - r.t0 >= p))
                    .unwrap_or(false)
            }
            NavItem::Waypoint { .. } if self.motion.task == Task::Trajectory => false,
            NavItem::Waypoint {
                position,
                hold_s,
                acceptance_radius,
                ..
            } => {
                let r = if acceptance_radius.is_nan() || acceptance_radius <= 0.0 {
                    self.p.nav_acc_rad
                } else {
                    acceptance_radius
                };
                let inside = (pos.xy() - position.xy()).norm() < r
                    && (pos.z - position.z).abs() < self.p.nav_mc_alt_rad;
                if inside && self.mission.in_radius_since.is_none() {
                    self.mission.in_radius_since = Some(t);
                }
                self.mission
                    .in_radius_since
                    .is_some_and(|s| t - s >= hold_s)
            }
            NavItem::Takeoff { .. } => !matches!(self.motion.task, Task::Climb { .. }),
            NavItem::Delay { seconds } => t - self.mission.item_t0 >= seconds,
            // Reached on touchdown (detect_touchdown), or at once when
            // already on the ground.
            NavItem::Land { .. } | NavItem::ReturnToLaunch => self.landed == LandedState::OnGround,
            _ => false,
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::autopilot::AutopilotParams;

    /// A waypoint `x` m east at 2 m, with a hold (shared by the autopilot's
    /// unit tests).
    pub(in crate::autopilot) fn wp(seq: u16, x: f64, hold_s: f64) -> MissionItem {
        MissionItem {
            seq,
            item: NavItem::Waypoint {
                position: Vec3::new(x, 0.0, 2.0),
                hold_s,
                acceptance_radius: 0.0,
                yaw: None,
            },
        }
    }

    fn flying() -> Autopilot {
        let mut a = Autopilot::new(AutopilotParams::default(), Vec3::zeros()).unwrap();
        a.armed = true;
        a.landed = LandedState::InAir;
        a.motion = super::super::motion::Motion::at(Vec3::new(0.0, 0.0, 2.0));
        a
    }

    #[test]
    fn waypoint_before_skips_non_waypoints() {
        let mut m = MissionProgress::new(MissionExecution::Reach);
        m.items = vec![
            wp(0, 1.0, 0.0),
            MissionItem {
                seq: 1,
                item: NavItem::ChangeSpeed { speed: 1.0 },
            },
            wp(2, 3.0, 0.0),
        ];
        assert_eq!(m.waypoint_before(0), None);
        assert_eq!(m.waypoint_before(2), Some(Vec3::new(1.0, 0.0, 2.0)));
        assert_eq!(m.index_of(2), Some(2));
        assert_eq!(m.index_of(7), None);
    }

    #[test]
    fn a_refused_upload_keeps_the_active_mission_and_names_the_item() {
        let mut a = flying();
        a.replace_mission(vec![wp(0, 1.0, 0.0)]).unwrap();
        let e = a
            .replace_mission(vec![wp(0, 1.0, 0.0), wp(0, 2.0, 0.0)])
            .unwrap_err();
        assert_eq!(e.to_string(), "mission item 1: seq 0 appears twice");
        let e = a.replace_mission(vec![wp(4, 1.0, -1.0)]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("mission item 0 (seq 4): hold time"),
            "{e}"
        );
        assert_eq!(a.mission.items.len(), 1);
    }

    #[test]
    fn do_items_apply_at_once_and_a_jump_cycle_does_not_hang() {
        let mut a = flying();
        a.mission.items = vec![
            MissionItem {
                seq: 0,
                item: NavItem::ChangeSpeed { speed: 1.5 },
            },
            wp(1, 1.0, 0.0),
        ];
        assert!(a.apply_do_items());
        assert_eq!((a.mission.cur, a.motion.speed), (1, Some(1.5)));
        a.mission.items = vec![
            MissionItem {
                seq: 0,
                item: NavItem::SetCurrent { seq: 1 },
            },
            MissionItem {
                seq: 1,
                item: NavItem::SetCurrent { seq: 0 },
            },
        ];
        a.mission.cur = 0;
        assert!(!a.apply_do_items());
        assert!(!a.mission.finished);
    }

    #[test]
    fn do_jump_repeats_its_count_then_goes_on() {
        // 0: waypoint, 1: jump to 0 twice, 2: waypoint.
        let mut a = flying();
        a.replace_mission(vec![
            wp(0, 1.0, 0.0),
            MissionItem {
                seq: 1,
                item: NavItem::Jump { seq: 0, repeat: 2 },
            },
            wp(2, 3.0, 0.0),
        ])
        .unwrap();
        a.reset_progress();
        let mut visits = Vec::new();
        for _ in 0..4 {
            a.mission.cur = 1; // the jump, as after reaching item 0
            assert!(a.apply_do_items());
            visits.push(a.mission.items[a.mission.cur].seq);
        }
        assert_eq!(visits, vec![0, 0, 2, 2]);
        // A jump to a seq that is not in the mission is refused.
        let e = a
            .replace_mission(vec![MissionItem {
                seq: 0,
                item: NavItem::Jump { seq: 9, repeat: 1 },
            }])
            .unwrap_err();
        assert!(e.to_string().contains("seq 9"), "{e}");
    }

    #[test]
    fn an_infinite_hold_is_accepted_and_never_ends_by_itself() {
        let mut a = flying();
        a.mode = FlightMode::Mission;
        a.replace_mission(vec![wp(0, 0.0, f64::INFINITY), wp(1, 5.0, 0.0)])
            .unwrap();
        a.reset_progress();
        a.mission.begun = Some(0);
        let here = Vec3::new(0.0, 0.0, 2.0);
        for k in 0..100 {
            assert!(!a.item_done(k as f64 * 100.0, &here));
        }
        assert!(a.replace_mission(vec![wp(0, 0.0, f64::NAN)]).is_err());
    }

    #[test]
    fn a_waypoint_is_reached_after_its_hold_time_inside_the_radius() {
        let mut a = flying();
        a.mode = FlightMode::Mission;
        a.replace_mission(vec![wp(0, 0.0, 1.0), wp(1, 5.0, 0.0)])
            .unwrap();
        let here = Vec3::new(0.0, 0.0, 2.0);
        a.step_mission(0.0, &here);
        assert_eq!(a.mission.cur, 0);
        a.step_mission(0.9, &here);
        assert_eq!(a.mission.cur, 0);
        a.step_mission(1.0, &here);
        assert_eq!(a.mission.cur, 1);
        assert!(a.mission.reached_any);
        assert_eq!(a.mission_status().state, MissionState::Active);
    }

    #[test]
    fn status_is_paused_after_another_mode_took_over() {
        let mut a = flying();
        a.replace_mission(vec![wp(0, 0.0, 0.0), wp(1, 5.0, 0.0)])
            .unwrap();
        assert_eq!(a.mission_status().state, MissionState::NotStarted);
        a.mode = FlightMode::Mission;
        a.step_mission(0.0, &Vec3::new(0.0, 0.0, 2.0));
        a.set_mode(FlightMode::Hold);
        let s = a.mission_status();
        assert_eq!(
            (s.state, s.mode, s.current_seq),
            (MissionState::Paused, MissionMode::Suspended, 1)
        );
    }
}
