//! MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1 = 1: restart the simulated
//! autopilot as a PX4 SITL reboot leaves it.

use crate::autopilot::geofence::Geofence;
use crate::autopilot::Autopilot;
use crate::mavlink::dialect::*;
use crate::model::Vec3;

use super::controller::{boot_state, gated_controller};
use super::Vehicle;

impl Vehicle {
    /// Reboot: a fresh autopilot (disarmed, HOLD, home at the boot origin, no
    /// termination or failsafe in force), a fresh controller, and the
    /// vehicle at rest on the ground at home, as PX4 boots. What PX4 keeps
    /// across a reboot is kept: the parameters (the table and the values
    /// bound from it, saved in the state directory as PX4 saves its
    /// parameters) and the mission, geofence and rally plans (PX4 keeps them
    /// in dataman storage); the mission starts again from its first item.
    /// The boot time restarts at 0 (the MAVLink time stamps count from the
    /// reboot, as a rebooted PX4's `time_boot_ms` does); sim time, the
    /// pacing, the links and their stream rates go on (the process is the
    /// same), and so does the wind. Fails, changing nothing, only if the
    /// stored parameters cannot build an autopilot or a controller.
    pub(super) fn reboot(&mut self) -> Result<(), String> {
        let ap =
            Autopilot::new(self.ap_params.clone(), Vec3::zeros()).map_err(|e| e.to_string())?;
        let cyber = self
            .params
            .cyber
            .clone()
            .ok_or("the parameter file has no [cyber] section")?;
        let rate_ref = ap.rate_reference();
        let ctl = gated_controller(&self.params, &cyber, rate_ref).map_err(|e| e.to_string())?;
        self.ap = ap;
        self.ctl = ctl;
        self.rate_ref = rate_ref;
        self.apply_cyber_gains();
        self.sim.set_state(boot_state());
        self.booted_at = self.sim.time();
        let items = self.store.items().clone();
        if !items.is_empty() {
            let converted = self.convert_mission(&items);
            if let Err(reason) = self.ap.replace_mission(converted) {
                self.text(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("Stored mission not restored: {reason}"),
                );
            }
        }
        let fence = self
            .store
            .plan_items(MavMissionType::MAV_MISSION_TYPE_FENCE)
            .clone();
        self.ap
            .set_geofence(Geofence::new(self.fence_zones(&fence)));
        let rally = self
            .store
            .plan_items(MavMissionType::MAV_MISSION_TYPE_RALLY)
            .clone();
        if !rally.is_empty() {
            self.plan_replaced(MavMissionType::MAV_MISSION_TYPE_RALLY, &rally);
        }
        self.last_mission_current = None;
        self.sync_mission_current(true);
        self.text(
            MavSeverity::MAV_SEVERITY_INFO,
            "Rebooted: disarmed on the ground at home",
        );
        Ok(())
    }
}
