//! COMMAND_LONG / COMMAND_INT: decode to an action, carry it out (the
//! autopilot, the mission store or the link's stream schedule), ACK it with
//! the MAV_RESULT, say why in a STATUSTEXT when refused, and send a fresh
//! HEARTBEAT so the mode change shows at once.

use crate::autopilot::{Command, RefusalKind};
use crate::mavlink::commands::{self, Action, CommandArgs, RebootRequest};
use crate::mavlink::dialect::*;
use crate::mavlink::mission_protocol::{self as mp};
use crate::mavlink::streams::{self};
use crate::mavlink::MavId;

use super::super::Vehicle;

impl Vehicle {
    pub(super) fn command(&mut self, link: usize, from: MavId, cmd: MavCmd, args: CommandArgs) {
        self.stats.commands += 1;
        if args.command == crate::mavlink::services::CMD_GET_MESSAGE_INTERVAL {
            let schedule = &self.links[link].schedule;
            let (result, reply) =
                crate::mavlink::services::get_message_interval(args.p[0], schedule);
            self.send_link(link, commands::ack(cmd, result, from));
            if let Some(m) = reply {
                self.send_link(link, m);
            }
            return;
        }
        let action = commands::decode(&args, &self.context());
        let (result, reason) = match action {
            Action::Unsupported => (MavResult::MAV_RESULT_UNSUPPORTED, None),
            Action::Denied(r) => (MavResult::MAV_RESULT_DENIED, Some(r)),
            Action::Refused(result, r) => (result, Some(r)),
            Action::RebootShutdown(req) => self.reboot_shutdown(req),
            Action::RequestMessage(id, p2) => match self.requested_message(id, p2) {
                Some(msgs) if !msgs.is_empty() => {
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
                // Nothing to send (no such message here, or none now: no
                // target for POSITION_TARGET_GLOBAL_INT, an AVAILABLE_MODES
                // index past the last): DENIED, as PX4's
                // `MavlinkReceiver::handle_request_message_command` answers
                // when no stream has the id or the stream sends nothing.
                _ => (
                    MavResult::MAV_RESULT_DENIED,
                    Some(format!("REQUEST_MESSAGE: message {id} is not available")),
                ),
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
                    // The store and the autopilot hold the same plan, so a
                    // seq the store took exists there; the ACK is the store's.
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

    /// MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN for the autopilot, answered as PX4
    /// v1.15/1.16 SITL's `Commander.cpp` does: 0 ACCEPTED (nothing to do);
    /// 1 reboot, refused (DENIED) while armed, else ACCEPTED and the
    /// simulation restarts ([`Vehicle::reboot`]); 2 shutdown and 3
    /// bootloader DENIED (SITL has no `BOARD_HAS_POWER_CONTROL` and no
    /// bootloader). The ACK follows the restart on the same link, so the
    /// HEARTBEAT after it already shows the rebooted vehicle.
    fn reboot_shutdown(&mut self, req: RebootRequest) -> (MavResult, Option<String>) {
        let denied = |why: &str| (MavResult::MAV_RESULT_DENIED, Some(why.to_string()));
        match req {
            RebootRequest::Nothing => (MavResult::MAV_RESULT_ACCEPTED, None),
            RebootRequest::Reboot if self.ap.armed() => {
                denied("Reboot denied: vehicle armed, disarm first")
            }
            RebootRequest::Reboot => match self.reboot() {
                Ok(()) => (MavResult::MAV_RESULT_ACCEPTED, None),
                Err(e) => (
                    MavResult::MAV_RESULT_FAILED,
                    Some(format!("Reboot failed: {e}")),
                ),
            },
            RebootRequest::Shutdown => denied(
                "Shutdown denied: the simulated autopilot has no power control; reboot instead",
            ),
            RebootRequest::Bootloader => {
                denied("Reboot to bootloader denied: the simulated autopilot has no bootloader")
            }
        }
    }

    /// The message(s) REQUEST_MESSAGE asks for, if this vehicle has them.
    pub(super) fn requested_message(&self, id: u32, param2: f32) -> Option<Vec<MavMessage>> {
        if id == 148 {
            return Some(vec![streams::autopilot_version(self.sysid)]);
        }
        // COMPONENT_METADATA / COMPONENT_INFORMATION: the general metadata
        // file's mftp:// URI and CRC (PX4 streams/COMPONENT_METADATA.hpp).
        let time_boot_ms = (self.wall() * 1e3) as u32;
        if let Some(m) = crate::mavlink::metadata::requested(id, time_boot_ms) {
            return Some(vec![m]);
        }
        // AVAILABLE_MODES: param2 the 1-based index, 0 all (PX4
        // AVAILABLE_MODES.hpp); an index past the last is not answered.
        if id == 435 {
            let index = param2.round();
            let modes = (0.0..=255.0)
                .contains(&index)
                .then(|| streams::available_modes(index as u8))
                .filter(|m| !m.is_empty());
            return modes;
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
