//! The flight thread: owns the simulation, the controllers, the autopilot
//! and the MAVLink protocol state (mission store and per-link transfers,
//! parameter table, stream schedules). It receives decoded messages from the
//! links' reader threads and hands messages to their writer threads, both
//! through channels; nothing else is shared.
//!
//! Clocks: the autopilot, the failsafes and the stream rates run in sim
//! time; the mission protocol's retries and timeouts run in wall time
//! (they talk to clients whose own timeouts are in wall time, e.g. MAVSDK's
//! 0.5 s), and so does link liveness: a link whose ground station sent a
//! heartbeat within the last 1.5 wall seconds is refreshed to the autopilot
//! every 0.5 s of sim time, so `COM_DL_LOSS_T` measures sim time without a
//! fast `--speed` turning a 1 Hz ground heartbeat into a "lost link".

mod controller;
mod dispatch;
mod mission;
mod observe;
mod params;
mod reboot;

use super::observer::{DaemonObserver, EngineTap};
use super::pacing::{spin_until, CpuClock, CpuUse, Pacer, Pacing, Percentiles, Ring, SPIN};
use super::ServeConfig;
use crate::autopilot::gate::MotorGate;
use crate::autopilot::{Autopilot, AutopilotParams, Command, MotorCommand, Reference};
use crate::control::physical::HoverFeedforward;
use crate::mavlink::commands::Context;
use crate::mavlink::dialect::*;
use crate::mavlink::frames::GeoOrigin;
use crate::mavlink::link::{Inbound, LinkTx, Outbound};
use crate::mavlink::mission_protocol::{MissionLink, MissionStore};
use crate::mavlink::params_protocol::ParamTable;
use crate::mavlink::streams::{self, Battery, LinkMode, Schedule, Snapshot};
use crate::mavlink::{statustext, Dest, MavId, Outgoing};
use crate::model::rotors::{propulsion_power, SaturationMode};
use crate::model::{idx, Params, Vec3};
use crate::sim::{EngineConfig, Ground, Outcome, Simulation};
use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use controller::{boot_state, gated_controller, Clock, Held};
use params::{bind_params, param_table};

/// Pacing and work figures of one daemon run (returned by `Daemon::stop`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FlightStats {
    /// Control instants flown.
    pub steps: u64,
    /// Sim time reached, s.
    pub sim_time: f64,
    /// How the thread kept to the wall clock (absent in lockstep).
    pub pacing: Option<Pacing>,
    /// Sim time behind wall time x speed each time the thread set out to
    /// step, sim s (at 1x the same in wall seconds); empty in lockstep.
    pub lag: Percentiles,
    /// Times the thread woke and stepped (sleep pacing: once per catch-up,
    /// which may fly several control steps).
    pub wakes: u64,
    /// Times the thread woke between control steps for the streams or
    /// protocol timers alone (no step due, no message): the streams wake it
    /// when one is due, so a hover at 50 Hz holds wakes for HEARTBEAT only.
    pub service_wakes: u64,
    /// Wake-up minus deadline per control instant, s (spin pacing only:
    /// sleep pacing has no per-step deadlines).
    pub period_error: Percentiles,
    /// Control-step execution time (controller command + actuation), s.
    pub exec_time: Percentiles,
    /// Times the schedule fell more than 0.25 wall s behind and was rebased.
    pub rebases: u64,
    /// Commands answered.
    pub commands: u64,
    /// Frames that could not be decoded.
    pub undecodable: u64,
    /// CPU time of the whole daemon process over the run (user, system,
    /// fraction of one core).
    pub cpu: CpuUse,
}

/// Per-link protocol state.
struct LinkState {
    mode: LinkMode,
    tx: LinkTx,
    mission: MissionLink,
    schedule: Schedule,
    /// Wall time of the last ground-station heartbeat on this link.
    last_gcs_heartbeat: Option<Instant>,
}

/// The vehicle: everything the flight thread owns.
pub(super) struct Vehicle {
    params: Params,
    sysid: u8,
    origin: GeoOrigin,
    speed: f64,
    pacing: Pacing,
    sim: Simulation,
    ctl: MotorGate,
    ap: Autopilot,
    ap_params: AutopilotParams,
    store: MissionStore,
    table: ParamTable,
    links: Vec<LinkState>,
    battery: Battery,
    state_dir: Option<PathBuf>,
    verbose: bool,
    wall0: Instant,
    statustext_id: u16,
    last_mission_current: Option<(u16, MissionState, u8)>,
    last_link_refresh: f64,
    /// Sim time of the last (re)boot, s: the MAVLink time stamps
    /// (time_boot_ms, time_usec) count from it, as a rebooted PX4's do.
    booted_at: f64,
    // Figures of the last hold.
    rate_hz: f64,
    utilisation: f64,
    throttle: f64,
    rate_ref: (f64, bool),
    /// The reference handed to the controller at the last control instant.
    reference: Reference,
    /// Collective thrust the controller commanded then, N.
    commanded_thrust: f64,
    exec: Ring,
    stats: FlightStats,
    /// Telemetry, if any. A RefCell so that the `&self` senders
    /// can report refusals; only the flight thread touches it.
    observer: Option<RefCell<Box<dyn DaemonObserver>>>,
    /// What the observer last saw of home, mission and geofence.
    plan_key: Option<observe::PlanKey>,
}

impl Vehicle {
    pub(super) fn new(cfg: &ServeConfig, senders: Vec<LinkTx>) -> anyhow::Result<Self> {
        let params = cfg.params.clone();
        let Some(cyber) = params.cyber.clone() else {
            anyhow::bail!("the parameter file has no [cyber] section: co-regulation needs one");
        };
        let vehicle_id = MavId::new(cfg.sysid, 1);
        let base = AutopilotParams::with_cyber(&cyber);
        let mut table = param_table(vehicle_id, &base, &cyber);
        if let Some(dir) = &cfg.state_dir {
            match crate::daemon::state::read(dir) {
                Ok(Some(text)) => match table.apply_state_str(&text) {
                    Ok(warnings) => {
                        for w in warnings {
                            tracing::warn!("coreg serve: parameter state: {w}");
                        }
                    }
                    Err(e) => tracing::warn!(
                        "coreg serve: ignoring parameter state {}: {e}",
                        crate::daemon::state::params_path(dir).display()
                    ),
                },
                Ok(None) => {}
                Err(e) => tracing::warn!("coreg serve: {e}"),
            }
        }
        let mut ap_params = bind_params(&table, &base);
        if ap_params.validate().is_err() {
            ap_params = base.clone();
        }
        let ap = Autopilot::new(ap_params.clone(), Vec3::zeros()).map_err(anyhow::Error::msg)?;
        let rate_ref = ap.rate_reference();
        let ctl = gated_controller(&params, &cyber, rate_ref)?;
        let engine = EngineConfig {
            t_stop: f64::INFINITY,
            sample_dt: 0.01,
            ground: Ground::Plane {
                z: 0.0,
                crash_speed: 3.0,
            },
            // PX4's allocation order: the daemon flies as PX4 would.
            saturation: SaturationMode::Px4,
            ..Default::default()
        };
        let sim = Simulation::new(&params.vehicle, engine, boot_state(), false);
        let links = cfg
            .links
            .iter()
            .zip(senders)
            .map(|((_, mode), tx)| LinkState {
                mode: *mode,
                tx,
                mission: MissionLink::new(vehicle_id),
                schedule: Schedule::new(*mode),
                last_gcs_heartbeat: None,
            })
            .collect();
        let mut vehicle = Vehicle {
            params,
            sysid: cfg.sysid,
            origin: cfg.origin,
            speed: cfg.speed,
            pacing: cfg.pacing,
            sim,
            ctl,
            ap,
            ap_params,
            store: MissionStore::default(),
            table,
            links,
            battery: Battery::full_3s_2200(),
            state_dir: cfg.state_dir.clone(),
            verbose: cfg.verbose,
            wall0: Instant::now(),
            statustext_id: 0,
            last_mission_current: None,
            last_link_refresh: 0.0,
            booted_at: 0.0,
            rate_hz: 1.0 / 0.02,
            utilisation: 0.0,
            throttle: 0.0,
            rate_ref,
            reference: Reference::hold(Vec3::zeros()),
            commanded_thrust: 0.0,
            exec: Ring::default(),
            stats: FlightStats::default(),
            observer: None,
            plan_key: None,
        };
        vehicle.apply_wind(None);
        Ok(vehicle)
    }

    /// Report the flight to `observer` (telemetry).
    pub(super) fn with_observer(mut self, observer: Option<Box<dyn DaemonObserver>>) -> Self {
        self.observer = observer.map(RefCell::new);
        self
    }

    fn wall(&self) -> f64 {
        self.wall0.elapsed().as_secs_f64()
    }

    // ------------------------------------------------------------ sending

    fn send_link(&self, link: usize, msg: MavMessage) {
        self.observe_sent(&msg);
        if let Some(l) = self.links.get(link) {
            // A full or closed link drops the message and counts it in
            // tx_dropped (LinkTx::send); the flight loop never waits.
            let _ = l.tx.send(Outbound::Msg(msg));
        }
    }

    fn send_raw(&self, link: usize, msg_id: u32, payload: Vec<u8>) {
        self.observe_sent_raw(msg_id, &payload);
        if let Some(l) = self.links.get(link) {
            // Dropped and counted by LinkTx::send, as above.
            let _ = l.tx.send(Outbound::Raw { msg_id, payload });
        }
    }

    fn broadcast(&self, msg: MavMessage) {
        for l in &self.links {
            // Dropped and counted by LinkTx::send, as above.
            let _ = l.tx.send(Outbound::Msg(msg.clone()));
        }
    }

    fn send_out(&self, link: usize, out: Vec<Outgoing>) {
        for o in out {
            match o.dest {
                Dest::Peer(_) => self.send_link(link, o.msg),
                Dest::Broadcast => self.broadcast(o.msg),
            }
        }
    }

    fn text(&mut self, sev: MavSeverity, text: &str) {
        if self.verbose {
            tracing::info!("[{:9.3}] {text}", self.sim.time());
        }
        self.observe_text(sev, text);
        self.statustext_id = self.statustext_id.wrapping_add(1).max(1);
        for m in statustext(sev, text, self.statustext_id) {
            self.broadcast(m);
        }
    }

    // ----------------------------------------------------------- snapshot

    fn snapshot(&self) -> Snapshot {
        let x = self.sim.state();
        Snapshot {
            t: self.sim.time() - self.booted_at,
            position: Vec3::new(x[idx::X], x[idx::Y], x[idx::Z]),
            velocity: Vec3::new(x[idx::VX], x[idx::VY], x[idx::VZ]),
            euler: (x[idx::PHI], x[idx::THETA], x[idx::PSI]),
            euler_rates: (x[idx::PHI_DOT], x[idx::THETA_DOT], x[idx::PSI_DOT]),
            origin: self.origin,
            home: self.ap.home(),
            armed: self.ap.armed(),
            mode: self.ap.mode(),
            landed: self.ap.landed_state(),
            failsafe: self.ap.data_link_lost(),
            terminated: self.ap.terminated(),
            battery: self.battery,
            rate_hz: self.rate_hz,
            rate_ref_hz: self.rate_ref.0,
            utilisation: self.utilisation,
            throttle: self.throttle,
            sysid: self.sysid,
            setpoint: self.setpoint(),
        }
    }

    /// What the controller tracks over this hold, `None` while the motors
    /// are off: the last reference and heading it was handed, the attitude
    /// of its reference state (the acceleration feed-forward's roll and
    /// pitch as the law computes them in the heading frame of
    /// [`MotorGate`], where the acceleration is turned by `-psi`; the angles
    /// depend on the acceleration alone), the commanded collective thrust
    /// over the four rotors' largest, and the autopilot's target.
    fn setpoint(&self) -> Option<streams::Setpoint> {
        if self.ctl.motors != MotorCommand::Flying {
            return None;
        }
        let r = &self.reference;
        let yaw = self.ctl.yaw();
        let (s, c) = yaw.psi.sin_cos();
        let a = r.acceleration;
        let in_heading_frame = Reference {
            acceleration: Vec3::new(c * a.x + s * a.y, -s * a.x + c * a.y, a.z),
            ..*r
        };
        let [roll, pitch, _] = HoverFeedforward::from_vehicle(&self.params.vehicle)
            .attitude_reference(&in_heading_frame, self.sim.state());
        let max_thrust = 4.0 * self.params.vehicle.rotor_thrust_max;
        Some(streams::Setpoint {
            position: r.position,
            velocity: r.velocity,
            acceleration: r.acceleration,
            leg_start: r.leg_start,
            yaw: yaw.psi,
            yaw_rate: yaw.rate,
            attitude: (roll, pitch, yaw.psi),
            thrust: (self.commanded_thrust / max_thrust).clamp(0.0, 1.0),
            target: self.ap.target(),
        })
    }

    fn context(&self) -> Context {
        let x = self.sim.state();
        Context {
            origin: self.origin,
            home: self.ap.home(),
            position: Vec3::new(x[idx::X], x[idx::Y], x[idx::Z]),
            rate_ref: self.ap.rate_reference(),
        }
    }

    // ------------------------------------------------------------ service

    /// When [`Self::service`] next has something to do while sim time stands
    /// still between control steps: the first stream due on any link (a
    /// stream held back by its wall cap, HEARTBEAT's wall second), or a
    /// poll soon while a mission transfer runs its wall-time timers. The
    /// link-liveness refresh and the streams not yet due in sim time wait
    /// for the next control step, after which the loop serves anyway.
    fn next_service(&self) -> Option<Instant> {
        let t = self.sim.time();
        let mut next = self
            .links
            .iter()
            .filter_map(|l| l.schedule.next_due(t))
            .min_by(f64::total_cmp)
            .map(|w| self.wall0 + Duration::from_secs_f64(w.max(0.0)));
        if self.links.iter().any(|l| l.mission.is_busy()) {
            let poll = Instant::now() + TRANSFER_POLL;
            next = Some(next.map_or(poll, |n| n.min(poll)));
        }
        next
    }

    /// Streams, mission retries, link liveness: called between and during holds.
    fn service(&mut self) {
        let wall = self.wall();
        let t = self.sim.time();
        let snap = self.snapshot();
        let mc = self.store.mission_current();
        for i in 0..self.links.len() {
            let due = self.links[i].schedule.due(t, wall);
            for s in due {
                for m in streams::messages(s, &snap, &mc) {
                    self.send_link(i, m);
                }
            }
            let out = self.links[i].mission.poll(wall);
            self.handle_mission_output(i, out);
        }
        if t - self.last_link_refresh >= 0.5 {
            self.last_link_refresh = t;
            for i in 0..self.links.len() {
                let alive = self.links[i]
                    .last_gcs_heartbeat
                    .is_some_and(|h| h.elapsed().as_secs_f64() < 1.5);
                if alive {
                    let x = *self.sim.state();
                    // A heartbeat only refreshes the link-loss timer; there
                    // is no sender to acknowledge, so the result is moot.
                    let _ = self
                        .ap
                        .handle(t, &x, Command::GroundStationHeartbeat(i as u8));
                }
            }
        }
    }
}

impl Vehicle {
    /// One control instant: autopilot, controller, one hold of the plant.
    /// Returns the sim time at the end of the hold.
    fn step(&mut self) -> f64 {
        let t = self.sim.time();
        let x = *self.sim.state();
        let out = self.ap.update(t, &x);
        self.autopilot_events(out.events);
        self.sync_mission_current(false);
        self.apply_rate_ref(out.rate_ref);
        self.apply_cyber_gains();
        self.ctl.motors = out.motors;
        self.ctl.set_yaw(out.yaw);
        let mut reference = out.reference;
        reference.rate_ref = Some(self.rate_ref.0);
        self.reference = reference;
        let mut clock = Clock(Instant::now());
        let report = {
            let mut observer = self.observer.as_ref().map(|o| o.borrow_mut());
            let mut tap = observer.as_deref_mut().map(|o| EngineTap(o.as_mut()));
            self.sim.step(
                &mut self.ctl,
                &mut Held(reference),
                Some(&mut clock),
                tap.as_mut().map(|t| t as &mut dyn crate::sim::Observer),
            )
        };
        self.stats.steps += 1;
        match report {
            Some(r) => {
                let period = r.hold.period;
                self.exec.push(r.hold.exec_time);
                self.commanded_thrust = self.ctl.hover_thrust + r.hold.commanded[3];
                self.rate_hz = 1.0 / period;
                self.utilisation = r.hold.exec_time / period;
                let flying = out.motors == MotorCommand::Flying;
                let power = if flying {
                    propulsion_power(&self.params.vehicle, &r.hold.thrusts)
                } else {
                    0.0
                };
                self.battery.drain(power, period);
                let total: f64 = r.hold.thrusts.iter().sum();
                self.throttle = if flying {
                    total / (2.0 * self.ctl.hover_thrust)
                } else {
                    0.0
                };
            }
            None => {
                // Lost control (ground impact, non-finite state): announce,
                // disarm, and put the vehicle back on the ground where it is.
                let reason = crash_text(self.sim.outcome());
                let x = *self.sim.state();
                let mut rest = boot_state();
                rest[idx::X] = if x[idx::X].is_finite() {
                    x[idx::X]
                } else {
                    0.0
                };
                rest[idx::Y] = if x[idx::Y].is_finite() {
                    x[idx::Y]
                } else {
                    0.0
                };
                // A forced disarm after a crash; the STATUSTEXT below tells
                // the operator, so the command's own result is not needed.
                let _ = self.ap.handle(t, &rest, Command::Disarm { force: true });
                // Disarmed on the ground, the vehicle leaves OFFBOARD (or any
                // mode) for HOLD, as after a crash failsafe.
                let _ = self.ap.handle(
                    t,
                    &rest,
                    Command::SetMode(crate::autopilot::FlightMode::Hold),
                );
                self.sim.set_state(rest);
                self.ctl.reset_integrators();
                self.text(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    &format!("Crash: {reason}; disarmed and reset on the ground"),
                );
                // The sim does not advance on a failed step: advance the
                // clock by one idle hold so time keeps moving.
                self.ctl.motors = MotorCommand::Off;
                // An idle hold on the ground after the reset; if it fails too
                // the next loop iteration reports the crash again.
                let _ = self.sim.step(
                    &mut self.ctl,
                    &mut Held(Reference::hold(Vec3::zeros())),
                    None,
                    None,
                );
            }
        }
        self.observe_step();
        self.sim.time()
    }

    /// The flight thread's main loop: lockstep, sleep or spin pacing.
    pub(super) fn run(mut self, inbound: Receiver<Inbound>, stop: Arc<AtomicBool>) -> FlightStats {
        let mut pacer = Pacer::new(self.speed.max(f64::MIN_POSITIVE), self.sim.time());
        let cpu = CpuClock::start();
        // The vehicle speaks first.
        self.service();
        if self.speed == 0.0 {
            self.run_lockstep(&inbound, &stop);
        } else {
            self.stats.pacing = Some(self.pacing);
            match self.pacing {
                Pacing::Sleep => self.run_sleep(&inbound, &stop, &mut pacer),
                Pacing::Spin => self.run_spin(&inbound, &stop, &mut pacer),
            }
        }
        if let Some(o) = self.observer.take() {
            let mut o = o.into_inner();
            o.finish(self.sim.time());
        }
        self.stats.sim_time = self.sim.time();
        self.stats.lag = Percentiles::of(pacer.lag.samples());
        self.stats.wakes = pacer.wakes;
        self.stats.period_error = Percentiles::of(pacer.period_error.samples());
        self.stats.exec_time = Percentiles::of(self.exec.samples());
        self.stats.rebases = pacer.rebases;
        self.stats.cpu = cpu.elapsed();
        self.stats
    }

    /// Everything that arrived, then the streams and retries due.
    fn drain_and_service(&mut self, inbound: &Receiver<Inbound>) {
        while let Ok(m) = inbound.try_recv() {
            self.dispatch(m);
        }
        self.service();
    }

    /// Speed 0: step as fast as the thread can, serving messages and
    /// streams between steps.
    fn run_lockstep(&mut self, inbound: &Receiver<Inbound>, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            self.step();
            self.drain_and_service(inbound);
        }
    }

    /// Sleep pacing: wait (serving messages as they arrive) until the wall
    /// instant at which the current sim time is due, then step until sim
    /// time is ahead of the wall clock again. Messages and streams are
    /// served after every step, so their sim times are those of the holds
    /// as in spin pacing.
    fn run_sleep(&mut self, inbound: &Receiver<Inbound>, stop: &AtomicBool, pacer: &mut Pacer) {
        while !stop.load(Ordering::Relaxed) {
            if pacer.due(self.sim.time()) {
                loop {
                    let t = self.step();
                    self.drain_and_service(inbound);
                    if pacer.caught_up(t) || stop.load(Ordering::Relaxed) {
                        break;
                    }
                }
            }
            let deadline = pacer.deadline(self.sim.time());
            // Absolute deadline: a message wakes the thread early, it is
            // served, and the wait resumes towards the same instant. A
            // stream or protocol timer due before it ends the wait early.
            loop {
                let now = Instant::now();
                if now >= deadline || stop.load(Ordering::Relaxed) {
                    break;
                }
                let (until, serve) = match self.next_service() {
                    Some(at) if at < deadline => (at, true),
                    _ => (deadline, false),
                };
                let wait = until.saturating_duration_since(now).min(MAX_WAIT);
                match inbound.recv_timeout(wait) {
                    Ok(m) => {
                        self.dispatch(m);
                        self.drain_and_service(inbound);
                    }
                    // The streams or timers are due (or a stop check).
                    Err(RecvTimeoutError::Timeout) if serve || wait == MAX_WAIT => {
                        self.stats.service_wakes += 1;
                        self.service();
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => std::thread::sleep(wait),
                }
            }
        }
    }

    /// Spin pacing: every control step has a wall deadline, met by
    /// sleeping (while serving messages) until [`SPIN`] before it and
    /// busy-waiting the rest.
    fn run_spin(&mut self, inbound: &Receiver<Inbound>, stop: &AtomicBool, pacer: &mut Pacer) {
        while !stop.load(Ordering::Relaxed) {
            let t_next = self.step();
            let deadline = pacer.deadline(t_next);
            // Serve messages and streams until just before the deadline.
            loop {
                let now = Instant::now();
                if now + SPIN >= deadline {
                    break;
                }
                let spin_at = deadline - SPIN;
                let until = self.next_service().map_or(spin_at, |at| at.min(spin_at));
                let wait = until.saturating_duration_since(now).min(MAX_WAIT);
                match inbound.recv_timeout(wait) {
                    Ok(m) => self.dispatch(m),
                    Err(RecvTimeoutError::Timeout) => self.stats.service_wakes += 1,
                    Err(RecvTimeoutError::Disconnected) => {
                        std::thread::sleep(wait);
                    }
                }
                self.service();
            }
            // Behind schedule (or a short hold): still drain what arrived.
            self.drain_and_service(inbound);
            spin_until(deadline);
            pacer.woke(t_next);
        }
    }
}

/// Longest single wait between control steps: the stop flag is seen at
/// least this often. The streams wake the thread when they are due
/// ([`Vehicle::next_service`]), not by polling.
const MAX_WAIT: Duration = Duration::from_millis(100);

/// Wait while a mission transfer is in progress: its retries (0.25 s) and
/// timeouts (5 s) run in wall time and are polled at this interval.
const TRANSFER_POLL: Duration = Duration::from_millis(5);

/// A lost-control outcome in plain words for STATUSTEXT (sim time and the
/// engine's reason), not Rust debug text.
fn crash_text(outcome: Option<&Outcome>) -> String {
    match outcome {
        Some(Outcome::LostControl { time, reason }) => {
            format!("lost control at t = {time:.2} s ({reason})")
        }
        Some(Outcome::Completed) | None => "lost control".to_string(),
    }
}

#[cfg(test)]
mod crash_text_tests {
    use super::*;

    #[test]
    fn crash_text_is_plain_words() {
        let o = Outcome::LostControl {
            time: 12.345,
            reason: "ground impact at 3.20 m/s".into(),
        };
        assert_eq!(
            crash_text(Some(&o)),
            "lost control at t = 12.35 s (ground impact at 3.20 m/s)"
        );
        assert_eq!(crash_text(None), "lost control");
    }
}
