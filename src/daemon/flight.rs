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

use super::pacing::{spin_until, Pacer, Percentiles, Ring, SPIN};
use super::ServeConfig;
use crate::autopilot::{
    Autopilot, AutopilotParams, Command, Event, EventKind, FenceAction, LinkLossAction,
    MissionItem as ApItem, MissionMode as ApMissionMode, MissionState as ApMissionState,
    MotorCommand, NavItem, Reference, RefusalKind, Severity,
};
use crate::control::coregulated::CoRegulated;
use crate::control::cyber::CyberController;
use crate::control::gains::GainSourceKind;
use crate::control::physical::FixedRateDlqr;
use crate::guidance::ReferenceSource;
use crate::mavlink::commands::{self, Action, CommandArgs, Context};
use crate::mavlink::dialect::*;
use crate::mavlink::frames::GeoOrigin;
use crate::mavlink::link::{Inbound, Outbound};
use crate::mavlink::mission_protocol::{
    self as mp, ItemAction, ItemPosition, MissionEvent, MissionLink, MissionStore, SpeedChange,
    UndecodableField,
};
use crate::mavlink::params_protocol::{default_specs, ParamChange, ParamTable};
use crate::mavlink::streams::{self, Battery, LinkMode, Schedule, Snapshot};
use crate::mavlink::{statustext, Dest, MavId, Outgoing};
use crate::model::rotors::{propulsion_power, Actuation, SaturationMode};
use crate::model::{idx, Input, Params, PhysState, Vec3};
use crate::sim::{
    Command as CtlCommand, ControlCounters, Controller, EngineConfig, Ground, Simulation, Stopwatch,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Pacing and work figures of one daemon run (returned by `Daemon::stop`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FlightStats {
    /// Control instants flown.
    pub steps: u64,
    /// Sim time reached, s.
    pub sim_time: f64,
    /// Wake-up minus deadline per control instant, s.
    pub period_error: Percentiles,
    /// Control-step execution time (controller command + actuation), s.
    pub exec_time: Percentiles,
    /// Times the schedule fell more than 0.25 s behind and was rebased.
    pub rebases: u64,
    /// Commands answered.
    pub commands: u64,
    /// Frames that could not be decoded.
    pub undecodable: u64,
}

/// The controller in force, or zero thrust while the motors are off
/// (integrators reset, `applied` skipped), as `autopilot` asks of the
/// flight thread.
struct Gated {
    coreg: Box<CoRegulated>,
    dlqr: Option<(f64, Box<FixedRateDlqr>)>,
    fixed: bool,
    motors: MotorCommand,
    hover: f64,
}

impl Gated {
    fn active(&mut self) -> &mut dyn Controller {
        match (&mut self.dlqr, self.fixed) {
            (Some((_, d)), true) => d.as_mut(),
            _ => self.coreg.as_mut(),
        }
    }
    fn integrator(&self) -> Vec3 {
        match (&self.dlqr, self.fixed) {
            (Some((_, d)), true) => d.law.integrator,
            _ => self.coreg.law.integrator,
        }
    }
    fn reset_integrators(&mut self) {
        self.coreg.law.integrator = Vec3::zeros();
        if let Some((_, d)) = &mut self.dlqr {
            d.law.integrator = Vec3::zeros();
        }
    }
}

impl Controller for Gated {
    fn command(&mut self, t: f64, x: &PhysState, r: &Reference) -> CtlCommand {
        match self.motors {
            MotorCommand::Flying => self.active().command(t, x, r),
            MotorCommand::Off => {
                self.reset_integrators();
                let period = match (&self.dlqr, self.fixed) {
                    (Some((hz, _)), true) => 1.0 / hz,
                    // On the ground the co-regulated task idles at 50 Hz.
                    _ => 0.02,
                };
                CtlCommand {
                    input: Input::new(0.0, 0.0, 0.0, -self.hover),
                    period,
                    rate_input: 0.0,
                    rate_ref: 1.0 / period,
                }
            }
        }
    }
    fn applied(&mut self, a: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        if self.motors == MotorCommand::Flying {
            self.active().applied(a, x, r, period);
        }
    }
    fn counters(&self) -> ControlCounters {
        ControlCounters::default()
    }
    fn label(&self) -> String {
        "gated".into()
    }
}

struct Held(Reference);

impl ReferenceSource for Held {
    fn at(&mut self, _t: f64, _x: &PhysState) -> Reference {
        self.0
    }
}

struct Clock(Instant);

impl Stopwatch for Clock {
    fn start(&mut self) {
        self.0 = Instant::now();
    }
    fn stop(&mut self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

/// Per-link protocol state.
struct LinkState {
    mode: LinkMode,
    tx: Sender<Outbound>,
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
    sim: Simulation,
    ctl: Gated,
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
    // Figures of the last hold.
    rate_hz: f64,
    utilisation: f64,
    throttle: f64,
    rate_ref: (f64, bool),
    exec: Ring,
    stats: FlightStats,
}

/// The parameter table with the autopilot's defaults where the two differ
/// (the autopilot's are tuned for this vehicle; see autopilot/params.rs).
fn param_table(vehicle: MavId, ap: &AutopilotParams, cyber_k_c: f64) -> ParamTable {
    let mut specs = default_specs();
    for s in &mut specs {
        let d = match s.name.as_str() {
            "MIS_TAKEOFF_ALT" => Some(ap.mis_takeoff_alt),
            "RTL_RETURN_ALT" => Some(ap.rtl_return_alt),
            "NAV_ACC_RAD" => Some(ap.nav_acc_rad),
            "MPC_XY_CRUISE" => Some(ap.mpc_xy_cruise),
            "MPC_LAND_SPEED" => Some(ap.mpc_land_speed),
            "COM_DL_LOSS_T" => Some(ap.com_dl_loss_t),
            "NAV_DLL_ACT" => Some(match ap.nav_dll_act {
                LinkLossAction::Disabled => 0.0,
                LinkLossAction::Hold => 1.0,
                LinkLossAction::ReturnToLaunch => 2.0,
                LinkLossAction::Land => 3.0,
                LinkLossAction::Disarm => 6.0,
            }),
            "GF_MAX_HOR_DIST" => Some(ap.gf_max_hor_dist),
            "GF_MAX_VER_DIST" => Some(ap.gf_max_ver_dist),
            "GF_ACTION" => Some(match ap.gf_action {
                FenceAction::None => 0.0,
                FenceAction::Warning => 1.0,
                FenceAction::Hold => 2.0,
                FenceAction::ReturnToLaunch => 3.0,
                FenceAction::Terminate => 4.0,
                FenceAction::Land => 5.0,
            }),
            "COM_DISARM_LAND" => Some(ap.com_disarm_land),
            "CPS_RATE_REF" => Some(ap.cps_rate_ref),
            "CPS_RATE_MIN" => Some(ap.cps_rate_min),
            "CPS_RATE_MAX" => Some(ap.cps_rate_max),
            "CPS_MODE" => Some(if ap.cps_fixed_rate { 1.0 } else { 0.0 }),
            "CPS_K_C" => Some(cyber_k_c),
            _ => None,
        };
        if let Some(d) = d {
            let d = d as f32;
            if d.is_finite() {
                s.default = d;
                s.min = s.min.min(d);
                s.max = s.max.max(d);
            }
        }
    }
    ParamTable::new(vehicle, specs).unwrap_or_else(|_| ParamTable::with_defaults(vehicle))
}

/// Apply the table's PX4-named values to the autopilot parameters.
fn bind_params(table: &ParamTable, base: &AutopilotParams) -> AutopilotParams {
    let mut p = base.clone();
    let g = |n: &str, d: f64| table.get(n).map(f64::from).unwrap_or(d);
    p.mis_takeoff_alt = g("MIS_TAKEOFF_ALT", p.mis_takeoff_alt);
    p.rtl_return_alt = g("RTL_RETURN_ALT", p.rtl_return_alt);
    p.nav_acc_rad = g("NAV_ACC_RAD", p.nav_acc_rad);
    p.mpc_xy_cruise = g("MPC_XY_CRUISE", p.mpc_xy_cruise);
    p.mpc_xy_vel_max = p.mpc_xy_vel_max.max(p.mpc_xy_cruise);
    p.mpc_land_speed = g("MPC_LAND_SPEED", p.mpc_land_speed);
    p.com_dl_loss_t = g("COM_DL_LOSS_T", p.com_dl_loss_t);
    if let Some(a) = LinkLossAction::from_px4(g("NAV_DLL_ACT", -1.0) as i32) {
        p.nav_dll_act = a;
    }
    p.gf_max_hor_dist = g("GF_MAX_HOR_DIST", p.gf_max_hor_dist);
    p.gf_max_ver_dist = g("GF_MAX_VER_DIST", p.gf_max_ver_dist);
    if let Some(a) = FenceAction::from_px4(g("GF_ACTION", -1.0) as i32) {
        p.gf_action = a;
    }
    p.com_disarm_land = g("COM_DISARM_LAND", p.com_disarm_land);
    p.cps_rate_min = g("CPS_RATE_MIN", p.cps_rate_min);
    p.cps_rate_max = g("CPS_RATE_MAX", p.cps_rate_max);
    p.cps_rate_ref = g("CPS_RATE_REF", p.cps_rate_ref);
    p.cps_fixed_rate = g("CPS_MODE", 0.0) == 1.0;
    p
}

fn severity(s: Severity) -> MavSeverity {
    match s {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
    }
}

fn mission_state(s: ApMissionState) -> MissionState {
    match s {
        ApMissionState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
        ApMissionState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
        ApMissionState::Active => MissionState::MISSION_STATE_ACTIVE,
        ApMissionState::Paused => MissionState::MISSION_STATE_PAUSED,
        ApMissionState::Complete => MissionState::MISSION_STATE_COMPLETE,
    }
}

impl Vehicle {
    pub(super) fn new(cfg: &ServeConfig, senders: Vec<Sender<Outbound>>) -> anyhow::Result<Self> {
        let params = cfg.params.clone();
        let Some(cyber) = params.cyber.clone() else {
            anyhow::bail!("the parameter file has no [cyber] section: co-regulation needs one");
        };
        let vehicle_id = MavId::new(cfg.sysid, 1);
        let base = AutopilotParams::with_cyber(&cyber);
        let mut table = param_table(vehicle_id, &base, cyber.k_c);
        if let Some(dir) = &cfg.state_dir {
            match super::state::read(dir) {
                Ok(Some(text)) => match table.apply_state_str(&text) {
                    Ok(warnings) => {
                        for w in warnings {
                            eprintln!("coreg serve: parameter state: {w}");
                        }
                    }
                    Err(e) => eprintln!(
                        "coreg serve: ignoring parameter state {}: {e}",
                        super::state::params_path(dir).display()
                    ),
                },
                Ok(None) => {}
                Err(e) => eprintln!("coreg serve: {e}"),
            }
        }
        let mut ap_params = bind_params(&table, &base);
        if ap_params.validate().is_err() {
            ap_params = base.clone();
        }
        let ap = Autopilot::new(ap_params.clone(), Vec3::zeros()).map_err(anyhow::Error::msg)?;
        let rate_ref = ap.rate_reference();
        let coreg = CoRegulated::new(&params, &cyber, rate_ref.0, GainSourceKind::Schedule)?;
        let mut ctl = Gated {
            coreg: Box::new(coreg),
            dlqr: None,
            fixed: false,
            motors: MotorCommand::Off,
            hover: params.vehicle.mass * params.vehicle.gravity,
        };
        if rate_ref.1 {
            ctl.dlqr = Some((
                rate_ref.0,
                Box::new(FixedRateDlqr::design(&params, 1.0 / rate_ref.0)?),
            ));
            ctl.fixed = true;
        }
        let engine = EngineConfig {
            t_stop: f64::INFINITY,
            sample_dt: 0.01,
            ground: Ground::Plane {
                z: 0.0,
                crash_speed: 3.0,
            },
            saturation: SaturationMode::Rotor,
            ..Default::default()
        };
        let sim = Simulation::new(&params.vehicle, engine, PhysState::zeros(), false);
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
        Ok(Vehicle {
            params,
            sysid: cfg.sysid,
            origin: cfg.origin,
            speed: cfg.speed,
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
            rate_hz: 1.0 / 0.02,
            utilisation: 0.0,
            throttle: 0.0,
            rate_ref,
            exec: Ring::default(),
            stats: FlightStats::default(),
        })
    }

    fn wall(&self) -> f64 {
        self.wall0.elapsed().as_secs_f64()
    }

    // ------------------------------------------------------------ sending

    fn send_link(&self, link: usize, msg: MavMessage) {
        if let Some(l) = self.links.get(link) {
            let _ = l.tx.send(Outbound::Msg(msg));
        }
    }

    fn send_raw(&self, link: usize, msg_id: u32, payload: Vec<u8>) {
        if let Some(l) = self.links.get(link) {
            let _ = l.tx.send(Outbound::Raw { msg_id, payload });
        }
    }

    fn broadcast(&self, msg: MavMessage) {
        for l in &self.links {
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
            eprintln!("[{:9.3}] {text}", self.sim.time());
        }
        self.statustext_id = self.statustext_id.wrapping_add(1).max(1);
        for m in statustext(sev, text, self.statustext_id) {
            self.broadcast(m);
        }
    }

    // ----------------------------------------------------------- snapshot

    fn snapshot(&self) -> Snapshot {
        let x = self.sim.state();
        Snapshot {
            t: self.sim.time(),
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
            battery: self.battery,
            rate_hz: self.rate_hz,
            rate_ref_hz: self.rate_ref.0,
            utilisation: self.utilisation,
            throttle: self.throttle,
            sysid: self.sysid,
        }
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
                    let _ = self
                        .ap
                        .handle(t, &x, Command::GroundStationHeartbeat(i as u8));
                }
            }
        }
    }

    fn handle_mission_output(&mut self, link: usize, out: mp::MissionOutput) {
        self.send_out(link, out.send);
        for e in out.events {
            self.mission_event(e);
        }
    }

    fn mission_event(&mut self, e: MissionEvent) {
        match e {
            MissionEvent::MissionReplaced { items, .. } => {
                let converted = self.convert_mission(&items);
                if let Err(reason) = self.ap.replace_mission(converted) {
                    self.text(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &format!("Mission refused: {reason}"),
                    );
                }
                self.sync_mission_current(true);
            }
            MissionEvent::Cleared => {
                self.ap.clear_mission();
                self.sync_mission_current(true);
            }
            MissionEvent::SetCurrent { seq, .. } => {
                let x = *self.sim.state();
                if let Err(r) = self
                    .ap
                    .handle(self.sim.time(), &x, Command::SetCurrentItem(seq))
                {
                    self.text(MavSeverity::MAV_SEVERITY_WARNING, &r.reason);
                }
                self.sync_mission_current(true);
            }
            MissionEvent::UploadFailed { reason, .. } => {
                self.text(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("Mission upload failed: {reason}"),
                );
            }
            MissionEvent::Notice(n) => self.text(MavSeverity::MAV_SEVERITY_NOTICE, &n),
        }
    }

    /// Convert validated MAVLink items to the autopilot's local ENU items
    /// (flat-earth around home, [`GeoOrigin::to_local`]). Items that do
    /// nothing for this vehicle (a DO_CHANGE_SPEED that keeps the speed)
    /// are left out; the seqs of the others are kept.
    fn convert_mission(&self, items: &[mp::MissionItem]) -> Vec<ApItem> {
        let home = self.ap.home();
        let local = |p: &ItemPosition| -> Vec3 {
            match *p {
                ItemPosition::Global {
                    lat_deg,
                    lon_deg,
                    alt_m,
                    relative_to_home,
                } => {
                    let mut v = self.origin.to_local(lat_deg, lon_deg, self.origin.alt_m);
                    v.z = if relative_to_home {
                        home.z + alt_m
                    } else {
                        alt_m - self.origin.alt_m
                    };
                    v
                }
                ItemPosition::LocalNed {
                    north_m,
                    east_m,
                    down_m,
                } => Vec3::new(east_m, north_m, -down_m),
                ItemPosition::LocalEnu {
                    east_m,
                    north_m,
                    up_m,
                } => Vec3::new(east_m, north_m, up_m),
            }
        };
        let is_here = |p: &ItemPosition| match *p {
            ItemPosition::Global {
                lat_deg, lon_deg, ..
            } => (lat_deg == 0.0 && lon_deg == 0.0) || lat_deg.is_nan() || lon_deg.is_nan(),
            _ => false,
        };
        let mut out = Vec::new();
        for it in items {
            let Some(action) = it.action() else { continue };
            let item = match action {
                ItemAction::Waypoint {
                    target,
                    hold_s,
                    acceptance_radius_m,
                    yaw_deg,
                } => NavItem::Waypoint {
                    position: local(&target),
                    hold_s: hold_s.max(0.0) as f64,
                    acceptance_radius: acceptance_radius_m.map(f64::from).unwrap_or(f64::NAN),
                    yaw: yaw_deg.map(|y| std::f64::consts::FRAC_PI_2 - (y as f64).to_radians()),
                },
                ItemAction::Takeoff { target, .. } => {
                    let z = local(&target).z - home.z;
                    NavItem::Takeoff {
                        altitude: if z.is_finite() && z > 0.0 {
                            z
                        } else {
                            f64::NAN
                        },
                    }
                }
                ItemAction::Land { target, .. } => NavItem::Land {
                    position: (!is_here(&target)).then(|| local(&target)),
                },
                ItemAction::ReturnToLaunch => NavItem::ReturnToLaunch,
                ItemAction::Delay { seconds } => NavItem::Delay {
                    seconds: if seconds.is_finite() {
                        seconds.max(0.0) as f64
                    } else {
                        0.0
                    },
                },
                ItemAction::ChangeSpeed { speed, .. } => match speed {
                    SpeedChange::Keep => continue,
                    SpeedChange::Default => NavItem::ChangeSpeed { speed: f64::NAN },
                    SpeedChange::Set(v) => NavItem::ChangeSpeed { speed: v as f64 },
                },
                ItemAction::SetCurrent { seq, .. } => match seq {
                    Some(seq) => NavItem::SetCurrent { seq },
                    None => continue,
                },
                ItemAction::ControlRate(req) => NavItem::SetRateReference {
                    hz: req.rate_ref_hz.map(f64::from).unwrap_or(self.rate_ref.0),
                    fixed_rate: req
                        .mode
                        .map(|m| m == mp::ControlRateMode::FixedRate)
                        .unwrap_or(self.rate_ref.1),
                },
            };
            out.push(ApItem { seq: it.seq, item });
        }
        out
    }

    /// Copy the autopilot's mission progress into the store; send
    /// MISSION_CURRENT when it changed (or when `force`).
    fn sync_mission_current(&mut self, force: bool) {
        let st = self.ap.mission_status();
        if !self.store.is_empty() {
            let _ = self.store.set_current_seq(st.current_seq);
        }
        let mode = match st.mode {
            ApMissionMode::Unknown => 0,
            ApMissionMode::InMission => 1,
            ApMissionMode::Suspended => 2,
        };
        let state = if self.store.is_empty() {
            MissionState::MISSION_STATE_NO_MISSION
        } else {
            mission_state(st.state)
        };
        self.store.set_progress(state, mode);
        let key = (self.store.current_seq(), state, mode);
        if force || self.last_mission_current != Some(key) {
            self.last_mission_current = Some(key);
            self.broadcast(self.store.mission_current());
        }
    }

    fn autopilot_events(&mut self, events: Vec<Event>) {
        for e in events {
            match e.kind {
                EventKind::ItemReached(seq) => {
                    self.broadcast(MavMessage::MISSION_ITEM_REACHED(
                        MISSION_ITEM_REACHED_DATA { seq },
                    ));
                }
                EventKind::CurrentItemChanged(_) | EventKind::MissionFinished => {
                    self.sync_mission_current(false);
                }
                _ => {}
            }
            // Refusals are announced with the command's ACK.
            if e.kind != EventKind::Refused {
                self.text(severity(e.severity), &e.text);
            }
        }
    }

    // ----------------------------------------------------------- dispatch

    fn dispatch(&mut self, inbound: Inbound) {
        match inbound {
            Inbound::Undecodable {
                link,
                from,
                msg_id,
                payload,
            } => {
                self.stats.undecodable += 1;
                // COMMAND_INT (75) / COMMAND_LONG (76) with a MAV_CMD the
                // dialect does not know: still exactly one ACK, UNSUPPORTED.
                // Both put command (u16) at byte 28 and the targets at 30, 31.
                if msg_id == 75 || msg_id == 76 {
                    let mut p = payload.clone();
                    p.resize(32, 0);
                    let command = u16::from_le_bytes([p[28], p[29]]);
                    if self.for_us(p[30], p[31]) {
                        self.stats.commands += 1;
                        let [lo, hi] = command.to_le_bytes();
                        let result = MavResult::MAV_RESULT_UNSUPPORTED as u8;
                        self.send_raw(
                            link,
                            77,
                            vec![lo, hi, result, 0, 0, 0, 0, 0, from.system, from.component],
                        );
                    }
                }
                if msg_id == 39 || msg_id == 73 {
                    let out = self.links[link]
                        .mission
                        .on_undecodable_item(from, UndecodableField::Command);
                    self.handle_mission_output(link, out);
                }
            }
            Inbound::Msg { link, from, msg } => self.dispatch_msg(link, from, msg),
        }
    }

    fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.sysid || ts == 0) && (tc == 1 || tc == 0)
    }

    // PING is deprecated in the XML but MAVSDK still sends it (research note 1.1).
    #[allow(deprecated)]
    fn dispatch_msg(&mut self, link: usize, from: MavId, msg: MavMessage) {
        if from.system == self.sysid && from.component == 1 {
            return; // our own echo
        }
        let wall = self.wall();
        // Mission protocol (also MISSION_SET_CURRENT).
        let mut store = std::mem::take(&mut self.store);
        let out = self.links[link]
            .mission
            .handle(wall, from, &msg, &mut store);
        self.store = store;
        if !out.send.is_empty() || !out.events.is_empty() {
            self.handle_mission_output(link, out);
        }
        match &msg {
            // A ground station's heartbeat (MAVSDK: type GCS, autopilot INVALID).
            MavMessage::HEARTBEAT(h)
                if h.mavtype == MavType::MAV_TYPE_GCS
                    || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID =>
            {
                self.links[link].last_gcs_heartbeat = Some(Instant::now());
                let x = *self.sim.state();
                let _ = self.ap.handle(
                    self.sim.time(),
                    &x,
                    Command::GroundStationHeartbeat(link as u8),
                );
            }
            MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_SET(_) => {
                let out = self.table.handle(from, &msg);
                if out.send_all {
                    for i in 0..self.table.len() {
                        if let Some(m) = self.table.param_value(i) {
                            self.send_link(link, m);
                        }
                    }
                }
                self.send_out(link, out.send);
                if let Some(n) = out.notice {
                    self.text(MavSeverity::MAV_SEVERITY_WARNING, &n);
                }
                if let Some(c) = out.changed {
                    self.param_changed(c);
                }
            }
            MavMessage::COMMAND_LONG(d) if self.for_us(d.target_system, d.target_component) => {
                self.command(link, from, d.command, CommandArgs::from_long(d));
            }
            MavMessage::COMMAND_INT(d) if self.for_us(d.target_system, d.target_component) => {
                self.command(link, from, d.command, CommandArgs::from_int(d));
            }
            MavMessage::PING(p) if p.target_system == 0 && p.target_component == 0 => {
                self.send_link(
                    link,
                    MavMessage::PING(PING_DATA {
                        time_usec: p.time_usec,
                        seq: p.seq,
                        target_system: from.system,
                        target_component: from.component,
                    }),
                );
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                let ignore_pos = d.type_mask.bits() & 0b111 != 0;
                let ignore_vel = d.type_mask.bits() & 0b111000 != 0;
                let x = *self.sim.state();
                let cur = Vec3::new(x[idx::X], x[idx::Y], x[idx::Z]);
                let position = if ignore_pos {
                    cur
                } else {
                    Vec3::new(d.y as f64, d.x as f64, -(d.z as f64))
                };
                let velocity =
                    (!ignore_vel).then(|| Vec3::new(d.vy as f64, d.vx as f64, -(d.vz as f64)));
                if position.iter().all(|v| v.is_finite()) {
                    let _ = self.ap.handle(
                        self.sim.time(),
                        &x,
                        Command::OffboardSetpoint { position, velocity },
                    );
                }
            }
            _ => {}
        }
    }

    fn command(&mut self, link: usize, from: MavId, cmd: MavCmd, args: CommandArgs) {
        self.stats.commands += 1;
        let action = commands::decode(&args, &self.context());
        let (result, reason) = match action {
            Action::Unsupported => (MavResult::MAV_RESULT_UNSUPPORTED, None),
            Action::Denied(r) => (MavResult::MAV_RESULT_DENIED, Some(r)),
            Action::RequestMessage(id) => match self.requested_message(id) {
                Some(msgs) => {
                    // ACK first, then the message (MAVSDK accepts either order).
                    self.send_link(
                        link,
                        commands::ack(cmd, MavResult::MAV_RESULT_ACCEPTED, from),
                    );
                    for m in msgs {
                        self.send_link(link, m);
                    }
                    return;
                }
                None => (MavResult::MAV_RESULT_UNSUPPORTED, None),
            },
            Action::SetMessageInterval {
                msg_id,
                interval_us,
            } => {
                let mode = self.links[link].mode;
                if self.links[link]
                    .schedule
                    .set_interval(msg_id, interval_us, mode)
                {
                    (MavResult::MAV_RESULT_ACCEPTED, None)
                } else {
                    (MavResult::MAV_RESULT_UNSUPPORTED, None)
                }
            }
            Action::SetMissionCurrent { p1, p2 } => {
                let o = mp::do_set_mission_current(&mut self.store, p1, p2);
                let result = o.result;
                let reason = o.reason.clone();
                if result == MavResult::MAV_RESULT_ACCEPTED {
                    let seq = self.store.current_seq();
                    let x = *self.sim.state();
                    let _ = self
                        .ap
                        .handle(self.sim.time(), &x, Command::SetCurrentItem(seq));
                }
                self.send_out(link, o.send);
                (result, reason)
            }
            Action::Autopilot(c) => {
                let x = *self.sim.state();
                match self.ap.handle(self.sim.time(), &x, c) {
                    Ok(_) => {
                        if let Command::SetRateReference { hz, fixed_rate } = c {
                            self.mirror_rate_params(hz, fixed_rate);
                        }
                        (MavResult::MAV_RESULT_ACCEPTED, None)
                    }
                    Err(r) => (
                        match r.kind {
                            RefusalKind::Denied => MavResult::MAV_RESULT_DENIED,
                            RefusalKind::TemporarilyRejected => {
                                MavResult::MAV_RESULT_TEMPORARILY_REJECTED
                            }
                            RefusalKind::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
                            RefusalKind::Failed => MavResult::MAV_RESULT_FAILED,
                        },
                        Some(r.reason),
                    ),
                }
            }
        };
        self.send_link(link, commands::ack(cmd, result, from));
        if let Some(r) = reason {
            self.text(MavSeverity::MAV_SEVERITY_WARNING, &r);
        }
        // Mode changes show in the next HEARTBEAT; pymavlink scripts poll it.
        let snap = self.snapshot();
        self.send_link(link, streams::heartbeat(&snap));
    }

    /// The message(s) REQUEST_MESSAGE asks for, if this vehicle has them.
    fn requested_message(&self, id: u32) -> Option<Vec<MavMessage>> {
        if id == 148 {
            return Some(vec![streams::autopilot_version(self.sysid)]);
        }
        let stream = streams::stream_of(id)?;
        let snap = self.snapshot();
        Some(streams::messages(
            stream,
            &snap,
            &self.store.mission_current(),
        ))
    }

    /// Keep CPS_RATE_REF / CPS_MODE in step with a MAV_CMD_USER_1.
    fn mirror_rate_params(&mut self, hz: f64, fixed: bool) {
        for (name, v) in [
            ("CPS_RATE_REF", hz as f32),
            ("CPS_MODE", if fixed { 1.0 } else { 0.0 }),
        ] {
            if let Some(i) = self.table.index_of(name) {
                if self.table.get_index(i) != Some(v) && self.table.set_index(i, v).is_ok() {
                    if let Some(m) = self.table.param_value(i) {
                        self.broadcast(m);
                    }
                }
            }
        }
        self.save_params();
    }

    fn param_changed(&mut self, c: ParamChange) {
        let new = bind_params(&self.table, &self.ap_params);
        match self.ap.set_params(new.clone()) {
            Ok(()) => self.ap_params = new,
            Err(e) => {
                self.text(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("{}: {e}", c.name),
                );
            }
        }
        if c.name == "CPS_RATE_REF" || c.name == "CPS_MODE" {
            let x = *self.sim.state();
            let cmd = Command::SetRateReference {
                hz: self.ap_params.cps_rate_ref,
                fixed_rate: self.ap_params.cps_fixed_rate,
            };
            if let Err(r) = self.ap.handle(self.sim.time(), &x, cmd) {
                self.text(MavSeverity::MAV_SEVERITY_WARNING, &r.reason);
            }
        }
        self.save_params();
    }

    fn save_params(&self) {
        if let Some(dir) = &self.state_dir {
            if let Err(e) = super::state::write(dir, &self.table.to_state_string()) {
                eprintln!("coreg serve: cannot save parameters: {e}");
            }
        }
    }

    // ------------------------------------------------------------ control

    /// Switch controllers when the rate reference or mode changed.
    fn apply_rate_ref(&mut self, rr: (f64, bool)) {
        if rr == self.rate_ref {
            return;
        }
        let integ = self.ctl.integrator();
        let (hz, fixed) = rr;
        if fixed {
            let need = !matches!(&self.ctl.dlqr, Some((h, _)) if *h == hz);
            if need {
                match FixedRateDlqr::design(&self.params, 1.0 / hz) {
                    Ok(d) => self.ctl.dlqr = Some((hz, Box::new(d))),
                    Err(e) => {
                        self.text(
                            MavSeverity::MAV_SEVERITY_ERROR,
                            &format!("DLQR at {hz} Hz: {e}; staying co-regulated"),
                        );
                        return;
                    }
                }
            }
            if let Some((_, d)) = &mut self.ctl.dlqr {
                d.law.integrator = integ;
            }
            self.ctl.fixed = true;
        } else {
            if self.ctl.fixed {
                if let Some(c) = &self.params.cyber {
                    self.ctl.coreg.cyber =
                        CyberController::new(c, self.rate_hz.clamp(c.rate_min, c.rate_max));
                }
            }
            self.ctl.coreg.rate_ref = hz;
            self.ctl.coreg.law.integrator = integ;
            self.ctl.fixed = false;
        }
        self.rate_ref = rr;
        self.text(
            MavSeverity::MAV_SEVERITY_INFO,
            &format!(
                "Control rate: {} at {hz} Hz",
                if fixed {
                    "fixed-rate DLQR"
                } else {
                    "co-regulated, reference"
                }
            ),
        );
    }

    /// One control instant: autopilot, controller, one hold of the plant.
    /// Returns the sim time at the end of the hold.
    fn step(&mut self) -> f64 {
        let t = self.sim.time();
        let x = *self.sim.state();
        let out = self.ap.update(t, &x);
        self.autopilot_events(out.events);
        self.sync_mission_current(false);
        self.apply_rate_ref(out.rate_ref);
        self.ctl.motors = out.motors;
        let mut reference = out.reference;
        reference.rate_ref = Some(self.rate_ref.0);
        let mut clock = Clock(Instant::now());
        let report = self
            .sim
            .step(&mut self.ctl, &mut Held(reference), Some(&mut clock), None);
        self.stats.steps += 1;
        match report {
            Some(r) => {
                let period = r.hold.period;
                self.exec.push(r.hold.exec_time);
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
                    total / (2.0 * self.ctl.hover)
                } else {
                    0.0
                };
            }
            None => {
                // Lost control (ground impact, non-finite state): announce,
                // disarm, and put the vehicle back on the ground where it is.
                let reason = format!("{:?}", self.sim.outcome());
                let x = *self.sim.state();
                let mut rest = PhysState::zeros();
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
                let _ = self.ap.handle(t, &rest, Command::Disarm { force: true });
                self.sim.set_state(rest);
                self.ctl.reset_integrators();
                self.text(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    &format!("Crash: {reason}; disarmed and reset on the ground"),
                );
                // The sim does not advance on a failed step: advance the
                // clock by one idle hold so time keeps moving.
                self.ctl.motors = MotorCommand::Off;
                let _ = self.sim.step(
                    &mut self.ctl,
                    &mut Held(Reference::hold(Vec3::zeros())),
                    None,
                    None,
                );
            }
        }
        self.sim.time()
    }

    /// The flight thread's main loop.
    pub(super) fn run(mut self, inbound: Receiver<Inbound>, stop: Arc<AtomicBool>) -> FlightStats {
        let mut pacer = Pacer::new(self.speed, self.sim.time());
        // The vehicle speaks first.
        self.service();
        while !stop.load(Ordering::Relaxed) {
            let t_next = self.step();
            let deadline = pacer.deadline(t_next);
            // Serve messages and streams until just before the deadline.
            loop {
                let now = Instant::now();
                if now + SPIN >= deadline {
                    break;
                }
                let wait = (deadline - now - SPIN).min(Duration::from_millis(5));
                match inbound.recv_timeout(wait) {
                    Ok(m) => self.dispatch(m),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => {
                        std::thread::sleep(wait);
                    }
                }
                self.service();
            }
            // Behind schedule (or a short hold): still drain what arrived.
            while let Ok(m) = inbound.try_recv() {
                self.dispatch(m);
            }
            self.service();
            spin_until(deadline);
            pacer.woke(t_next);
        }
        self.stats.sim_time = self.sim.time();
        self.stats.period_error = Percentiles::of(pacer.period_error.samples());
        self.stats.exec_time = Percentiles::of(self.exec.samples());
        self.stats.rebases = pacer.rebases;
        self.stats
    }
}
