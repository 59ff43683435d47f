//! The parameter table (defaults, binding to the autopilot) and the
//! control-rate reference as the flight thread applies it.

use crate::autopilot::{AutopilotParams, Command, FenceAction, LinkLossAction, MissionExecution};
use crate::control::cyber::CyberController;
use crate::control::physical::FixedRateDlqr;
use crate::mavlink::dialect::*;
use crate::mavlink::params_protocol::{default_specs, ParamChange, ParamTable};
use crate::mavlink::MavId;
use crate::model::CyberParams;

use super::Vehicle;

/// The parameter table with the autopilot's defaults where the two differ
/// (the autopilot's are tuned for this vehicle; see autopilot/params.rs) and
/// the co-regulation gains of the parameter file (`CPS_K_CP_POS`: the x
/// component of `k_cp`; params/ gives x, y and z the same gain).
pub(super) fn param_table(vehicle: MavId, ap: &AutopilotParams, cyber: &CyberParams) -> ParamTable {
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
            "CPS_K_C" => Some(cyber.k_c),
            "CPS_K_CP_POS" => Some(cyber.k_cp[0]),
            "CPS_MIS_MODE" => Some(f64::from(ap.cps_mis_mode.param())),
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
pub(super) fn bind_params(table: &ParamTable, base: &AutopilotParams) -> AutopilotParams {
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
    if let Some(m) = MissionExecution::from_param(g("CPS_MIS_MODE", -1.0) as i32) {
        p.cps_mis_mode = m;
    }
    p
}

/// Give the co-regulated controller's cyber law the table's `CPS_K_C` and
/// `CPS_K_CP_POS` (thesis 4.1.1) where they differ from the gains it runs
/// with (compared in f32, the table's precision, so that the file's gains
/// are kept bit for bit until a value is set). Returns what changed.
pub(super) fn sync_cyber_gains(
    table: &ParamTable,
    cyber: &mut CyberController,
) -> Result<Vec<String>, String> {
    let mut changed = Vec::new();
    if let Some(k_c) = table.get("CPS_K_C") {
        if cyber.k_c as f32 != k_c {
            cyber.set_reference_gain(f64::from(k_c))?;
            changed.push(format!("k_c = {k_c} 1/s"));
        }
    }
    if let Some(k) = table.get("CPS_K_CP_POS") {
        if cyber.k_cp[..3].iter().any(|g| *g as f32 != k) {
            cyber.set_position_gains(f64::from(k))?;
            changed.push(format!("k_cp (position) = {k} Hz/(m s)"));
        }
    }
    Ok(changed)
}

impl Vehicle {
    /// Keep CPS_RATE_REF / CPS_MODE in step with a MAV_CMD_USER_1.
    pub(super) fn mirror_rate_params(&mut self, hz: f64, fixed: bool) {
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

    pub(super) fn param_changed(&mut self, c: ParamChange) {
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
        if c.name == "CPS_K_C" || c.name == "CPS_K_CP_POS" {
            self.apply_cyber_gains();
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

    pub(super) fn save_params(&self) {
        if let Some(dir) = &self.state_dir {
            if let Err(e) = crate::daemon::state::write(dir, &self.table.to_state_string()) {
                eprintln!("coreg serve: cannot save parameters: {e}");
            }
        }
    }

    // ------------------------------------------------------------ control

    /// Keep the running co-regulated controller on the table's gains (a
    /// PARAM_SET, a state file read at boot, or a cyber law rebuilt from the
    /// parameter file when leaving fixed-rate mode); announced when changed.
    pub(super) fn apply_cyber_gains(&mut self) {
        match sync_cyber_gains(&self.table, &mut self.ctl.coregulated_mut().cyber) {
            Ok(changed) if !changed.is_empty() => {
                let text = format!("Co-regulation gains: {}", changed.join(", "));
                self.text(MavSeverity::MAV_SEVERITY_INFO, &text);
            }
            Ok(_) => {}
            Err(e) => self.text(MavSeverity::MAV_SEVERITY_WARNING, &e),
        }
    }

    /// Switch controllers when the rate reference or mode changed.
    pub(super) fn apply_rate_ref(&mut self, rr: (f64, bool)) {
        if rr == self.rate_ref {
            return;
        }
        let (hz, fixed) = rr;
        if fixed {
            let need = !matches!(self.ctl.dlqr(), Some((h, _)) if h == hz);
            if need {
                match FixedRateDlqr::design(&self.params, 1.0 / hz) {
                    Ok(d) => self.ctl.set_dlqr(hz, d),
                    Err(e) => {
                        self.text(
                            MavSeverity::MAV_SEVERITY_ERROR,
                            &format!("DLQR at {hz} Hz: {e}; staying co-regulated"),
                        );
                        return;
                    }
                }
            }
            self.ctl.use_fixed_rate(true);
        } else {
            if self.ctl.is_fixed_rate() {
                if let Some(c) = &self.params.cyber {
                    let rate = self.rate_hz.clamp(c.rate_min, c.rate_max);
                    self.ctl.coregulated_mut().cyber = CyberController::new(c, rate);
                }
            }
            self.ctl.coregulated_mut().rate_ref = hz;
            self.ctl.use_fixed_rate(false);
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Reference;
    use crate::model::{Params, PhysState, Vec3};

    fn table() -> (ParamTable, CyberParams) {
        let p = Params::hummingbird();
        let cyber = p.cyber.expect("[cyber] section");
        let ap = AutopilotParams::with_cyber(&cyber);
        (param_table(MavId::new(1, 1), &ap, &cyber), cyber)
    }

    /// The rate the cyber law settles at with a 0.5 m error in x (thesis 4.1.1:
    /// `x_c = x_c,ref + k_cp |e| / k_c`).
    fn settled_rate(c: &mut CyberController) -> f64 {
        let r = Reference::hold(Vec3::new(0.5, 0.0, 0.0));
        for _ in 0..20_000 {
            c.update(&PhysState::zeros(), &r, 30.0);
        }
        c.rate
    }

    #[test]
    fn table_carries_the_file_gains_and_leaves_them_untouched() {
        let (t, cyber) = table();
        assert_eq!(t.get("CPS_K_C"), Some(cyber.k_c as f32));
        assert_eq!(t.get("CPS_K_CP_POS"), Some(cyber.k_cp[0] as f32));
        let mut c = CyberController::new(&cyber, 30.0);
        assert_eq!(sync_cyber_gains(&t, &mut c), Ok(vec![]));
        assert_eq!(c.k_c, cyber.k_c, "file gain kept bit for bit");
    }

    #[test]
    fn param_set_gains_change_the_running_rate_law() {
        let (mut t, cyber) = table();
        let mut c = CyberController::new(&cyber, 30.0);
        let before = settled_rate(&mut c);
        // 30 + 7.6969 * 0.5 / 15.3335 = 30.25 Hz.
        assert!((before - 30.251).abs() < 0.01, "{before}");
        t.set("CPS_K_CP_POS", 300.0).unwrap();
        t.set("CPS_K_C", 5.0).unwrap();
        let changed = sync_cyber_gains(&t, &mut c).unwrap();
        assert_eq!(changed.len(), 2, "{changed:?}");
        let after = settled_rate(&mut c);
        // 30 + 300 * 0.5 / 5 = 60 Hz.
        assert!((after - 60.0).abs() < 0.01, "{after}");
        assert_eq!(sync_cyber_gains(&t, &mut c), Ok(vec![]), "idempotent");
    }

    #[test]
    fn mission_mode_binds_and_unknown_values_keep_the_base() {
        let (mut t, cyber) = table();
        let base = AutopilotParams::with_cyber(&cyber);
        assert_eq!(bind_params(&t, &base).cps_mis_mode, MissionExecution::Reach);
        t.set("CPS_MIS_MODE", 2.0).unwrap();
        assert_eq!(
            bind_params(&t, &base).cps_mis_mode,
            MissionExecution::Trajectory
        );
        assert!(t.set("CPS_MIS_MODE", 3.0).is_err(), "out of range");
        assert!(t.set("CPS_MIS_MODE", 1.5).is_err(), "not an integer");
    }
}
