//! The parameter table (defaults, binding to the autopilot) and the
//! control-rate reference as the flight thread applies it.

use crate::autopilot::{AutopilotParams, Command, FenceAction, LinkLossAction};
use crate::control::cyber::CyberController;
use crate::control::physical::FixedRateDlqr;
use crate::mavlink::dialect::*;
use crate::mavlink::params_protocol::{default_specs, ParamChange, ParamTable};
use crate::mavlink::MavId;

use super::Vehicle;

/// The parameter table with the autopilot's defaults where the two differ
/// (the autopilot's are tuned for this vehicle; see autopilot/params.rs).
pub(super) fn param_table(vehicle: MavId, ap: &AutopilotParams, cyber_k_c: f64) -> ParamTable {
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
    p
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

    /// Switch controllers when the rate reference or mode changed.
    pub(super) fn apply_rate_ref(&mut self, rr: (f64, bool)) {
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
}
