//! Inbound messages: routing each to the protocol state machine that owns
//! it (mission, parameters), commands to `command`, offboard setpoints to
//! the autopilot.

mod command;
#[cfg(test)]
mod hostile_traffic;

use crate::autopilot::{Command, OffboardSetpoint};
use crate::mavlink::commands::CommandArgs;
use crate::mavlink::dialect::*;
use crate::mavlink::link::Inbound;
use crate::mavlink::mission_protocol::{self as mp};
use crate::mavlink::{setpoints, MavId};
use crate::model::idx;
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
                // MISSION_ITEM / MISSION_ITEM_INT with an unknown frame,
                // command or mission type: answered like a decoded item.
                if msg_id == mp::MSG_ID_MISSION_ITEM || msg_id == mp::MSG_ID_MISSION_ITEM_INT {
                    let wall = self.wall();
                    let mut store = std::mem::take(&mut self.store);
                    let out = self.links[link]
                        .mission
                        .handle_undecodable(wall, from, msg_id, &payload, &mut store);
                    self.store = store;
                    self.handle_mission_output(link, out);
                }
            }
            Inbound::Msg { link, from, msg } => self.dispatch_msg(link, from, msg),
        }
    }

    /// The vehicle as a setpoint's frame needs it.
    fn pose(&self) -> setpoints::Pose {
        setpoints::Pose {
            ctx: self.context(),
            yaw_enu: self.sim.state()[idx::PSI],
        }
    }

    /// Hand a decoded setpoint (or why it cannot be used) to the autopilot,
    /// which announces each refusal reason once in a row (setpoints have no
    /// ACK and stream at 10-50 Hz).
    fn offboard_setpoint(&mut self, sp: Result<OffboardSetpoint, String>) {
        let x = *self.sim.state();
        let why = match sp {
            Ok(sp) => self
                .ap
                .handle(self.sim.time(), &x, Command::Offboard(sp))
                .err()
                .map(|r| r.reason),
            Err(why) => Some(why),
        };
        if let Some(why) = why {
            if self.ap.setpoint_unusable(&why) {
                self.text(MavSeverity::MAV_SEVERITY_WARNING, &why);
            }
        }
    }

    pub(super) fn for_us(&self, ts: u8, tc: u8) -> bool {
        (ts == self.sysid || ts == 0) && (tc == 1 || tc == 0)
    }

    // PING is deprecated in the XML but MAVSDK still sends it, and expects the reply.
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
        // TIMESYNC answers at once (services::reply); MAVLink FTP is
        // answered by the link reader (mavlink::ftp).
        let now_ns = (self.wall() * 1e9) as i64;
        if let Some(m) = crate::mavlink::services::reply(&msg, from, self.sysid, now_ns) {
            self.send_link(link, m);
        }
        match &msg {
            // A ground station's heartbeat (MAVSDK: type GCS, autopilot INVALID).
            MavMessage::HEARTBEAT(h)
                if h.mavtype == MavType::MAV_TYPE_GCS
                    || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID =>
            {
                self.links[link].last_gcs_heartbeat = Some(Instant::now());
                let x = *self.sim.state();
                // Only refreshes the link-loss timer: never refused.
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
                    for m in self.table.list() {
                        self.send_link(link, m);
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
            // QGroundControl changes PX4 modes with SET_MODE; answered as the
            // DO_SET_MODE it stands for (ACK, STATUSTEXT on refusal).
            MavMessage::SET_MODE(d) if d.target_system == self.sysid => {
                self.command(
                    link,
                    from,
                    MavCmd::MAV_CMD_DO_SET_MODE,
                    CommandArgs::from_set_mode(d),
                );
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
                let sp = setpoints::local_ned(d, &self.pose());
                self.offboard_setpoint(sp);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                let sp = setpoints::global_int(d, &self.pose());
                self.offboard_setpoint(sp);
            }
            MavMessage::SET_ATTITUDE_TARGET(d)
                if self.for_us(d.target_system, d.target_component) =>
            {
                self.offboard_setpoint(setpoints::attitude_target(d));
            }
            // Sticks for POSITION / ALTITUDE; streamed, so no ACK: a bad
            // one is announced once in a row, as offboard setpoints are.
            MavMessage::MANUAL_CONTROL(d) if self.for_us(d.target, 1) => {
                let x = *self.sim.state();
                let input = setpoints::manual_control(d);
                if let Err(r) = self
                    .ap
                    .handle(self.sim.time(), &x, Command::ManualControl(input))
                {
                    if self.ap.setpoint_unusable(&r.reason) {
                        self.text(MavSeverity::MAV_SEVERITY_WARNING, &r.reason);
                    }
                }
            }
            _ => {}
        }
    }
}
