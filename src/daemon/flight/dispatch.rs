//! Inbound messages and commands: routing to the protocol state machines
//! and the autopilot.

use crate::autopilot::{Command, RefusalKind};
use crate::mavlink::commands::{self, Action, CommandArgs};
use crate::mavlink::dialect::*;
use crate::mavlink::link::Inbound;
use crate::mavlink::mission_protocol::{self as mp, UndecodableField};
use crate::mavlink::streams::{self};
use crate::mavlink::MavId;
use crate::model::{idx, Vec3};
use std::time::Instant;

use super::Vehicle;

impl Vehicle {
    pub(super) fn dispatch(&mut self, inbound: Inbound) {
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

    pub(super) fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.sysid || ts == 0) && (tc == 1 || tc == 0)
    }

    // PING is deprecated in the XML but MAVSDK still sends it (research note 1.1).
    #[allow(deprecated)]
    pub(super) fn dispatch_msg(&mut self, link: usize, from: MavId, msg: MavMessage) {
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

    pub(super) fn command(&mut self, link: usize, from: MavId, cmd: MavCmd, args: CommandArgs) {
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
    pub(super) fn requested_message(&self, id: u32) -> Option<Vec<MavMessage>> {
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
}
