//! The parameter table (defaults, binding to the autopilot) and the
//! control-rate reference as the flight thread applies it.

use crate::autopilot::params::table::MAV_SYS_ID;
use crate::autopilot::params::{Binding, PARAMS};
use crate::autopilot::{AutopilotParams, Command};
use crate::control::cyber::{CyberController, GainError};
use crate::control::physical::FixedRateDlqr;
use crate::mavlink::dialect::*;
use crate::mavlink::params_protocol::{ParamChange, ParamTable, ParamValue};
use crate::mavlink::MavId;
use crate::model::disturbance::DisturbanceSpec;
use crate::model::wind::{
    Gust, TurbulenceLevel, TurbulenceSpec, WindSpec, DEFAULT_TURBULENCE_ALTITUDE,
};
use crate::model::CyberParams;
use crate::sensors::SensorSpec;
use crate::sim::environment::{Environment, EnvironmentSpec};

use super::Vehicle;

/// The parameter table with this vehicle's boot values as defaults: each
/// autopilot row from `ap` (the `[cyber]` rates included), each
/// co-regulation gain from the parameter file's `cyber` (`CPS_K_CP_POS`: the
/// x component of `k_cp`; params/ gives x, y and z the same gain), and
/// `MAV_SYS_ID` from the vehicle's id. A boot value outside its row's range
/// widens the range, so that the file's value is served as it is.
pub(super) fn param_table(vehicle: MavId, ap: &AutopilotParams, cyber: &CyberParams) -> ParamTable {
    let defs = PARAMS
        .iter()
        .map(|d| {
            let boot = match d.bind {
                Binding::Autopilot { get, .. } => get(ap),
                Binding::Cyber { get, .. } => get(cyber),
                Binding::Stored if d.name == MAV_SYS_ID => f64::from(vehicle.system),
                Binding::Wind | Binding::Stored => d.default,
            };
            let mut d = *d;
            if let Some(v) = ParamValue::from_f64(d.ty, boot).filter(|_| boot.is_finite()) {
                d.default = v.as_f64();
                d.min = d.min.min(d.default);
                d.max = d.max.max(d.default);
            }
            d
        })
        .collect();
    ParamTable::new(vehicle, defs).unwrap_or_else(|_| ParamTable::with_defaults(vehicle))
}

/// True when the table holds `field`'s value at the table's precision (so
/// the field keeps its exact f64 until a different value is set).
fn holds(table_value: ParamValue, field: f64) -> bool {
    ParamValue::from_f64(table_value.ty(), field).is_some_and(|v| v.same_bits(table_value))
}

/// The autopilot parameters with the table's values: `base` with every
/// autopilot row whose value differs from the field set from the table.
pub(super) fn bind_params(table: &ParamTable, base: &AutopilotParams) -> AutopilotParams {
    let mut p = base.clone();
    for (d, v) in table.iter() {
        if let Binding::Autopilot { get, set, .. } = d.bind {
            if !holds(v, get(&p)) {
                set(&mut p, v.as_f64());
            }
        }
    }
    p
}

/// Give the co-regulated controller's cyber law the table's gains (the
/// `Cyber` rows, thesis 4.1.1) where they differ from the gains it runs
/// with; `file` holds the parameter file's gains, kept bit for bit until a
/// different value is set. Returns what changed.
pub(super) fn sync_cyber_gains(
    table: &ParamTable,
    file: &CyberParams,
    cyber: &mut CyberController,
) -> Result<Vec<String>, GainError> {
    let mut gains = file.clone();
    gains.k_c = cyber.k_c;
    gains.k_cp = cyber.k_cp;
    for (d, v) in table.iter() {
        if let Binding::Cyber { get, set } = d.bind {
            if !holds(v, get(&gains)) {
                set(&mut gains, v.as_f64());
            }
        }
    }
    let mut changed = Vec::new();
    if gains.k_c != cyber.k_c {
        cyber.set_reference_gain(gains.k_c)?;
        changed.push(format!("k_c = {} 1/s", gains.k_c));
    }
    if gains.k_cp[..3] != cyber.k_cp[..3] {
        cyber.set_position_gains(gains.k_cp[0])?;
        changed.push(format!("k_cp (position) = {} Hz/(m s)", gains.k_cp[0]));
    }
    Ok(changed)
}

impl Vehicle {
    /// Keep the table (CPS_RATE_REF, CPS_MODE) in step with a MAV_CMD_USER_1
    /// that set the rate reference: every autopilot row whose field the
    /// command moved is set and broadcast.
    pub(super) fn mirror_rate_params(&mut self, hz: f64, fixed: bool) {
        let p = AutopilotParams {
            cps_rate_ref: hz,
            cps_fixed_rate: fixed,
            ..self.ap_params.clone()
        };
        for i in 0..self.table.len() {
            let (Some(d), Some(v)) = (self.table.spec(i), self.table.get_index(i)) else {
                continue;
            };
            if let Binding::Autopilot { get, .. } = d.bind {
                let want = get(&p);
                if !holds(v, want) {
                    let set = ParamValue::from_f64(d.ty, want)
                        .map(|nv| self.table.set_index(i, nv).is_ok());
                    if set == Some(true) {
                        if let Some(m) = self.table.param_value(i) {
                            self.broadcast(m);
                        }
                    }
                }
            }
        }
        self.save_params();
    }

    pub(super) fn param_changed(&mut self, c: ParamChange) {
        let before = (self.ap_params.cps_rate_ref, self.ap_params.cps_fixed_rate);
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
        let cyber_row = self
            .table
            .spec(usize::from(c.index))
            .is_some_and(|d| matches!(d.bind, Binding::Cyber { .. }));
        if cyber_row {
            self.apply_cyber_gains();
        }
        let wind_row = self
            .table
            .spec(usize::from(c.index))
            .is_some_and(|d| matches!(d.bind, Binding::Wind));
        if wind_row {
            self.apply_wind(Some(&c.name));
        }
        let rate_ref = (self.ap_params.cps_rate_ref, self.ap_params.cps_fixed_rate);
        if rate_ref != before {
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
                tracing::warn!("coreg serve: cannot save parameters: {e}");
            }
        }
    }

    // ------------------------------------------------------------ control

    /// Keep the running co-regulated controller on the table's gains (a
    /// PARAM_SET, a state file read at boot, or a cyber law rebuilt from the
    /// parameter file when leaving fixed-rate mode); announced when changed.
    pub(super) fn apply_cyber_gains(&mut self) {
        let Some(file) = self.params.cyber.clone() else {
            return;
        };
        match sync_cyber_gains(&self.table, &file, &mut self.ctl.coregulated_mut().cyber) {
            Ok(changed) if !changed.is_empty() => {
                let text = format!("Co-regulation gains: {}", changed.join(", "));
                self.text(MavSeverity::MAV_SEVERITY_INFO, &text);
            }
            Ok(_) => {}
            Err(e) => self.text(MavSeverity::MAV_SEVERITY_WARNING, &e.to_string()),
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

/// The air the table's wind rows describe ([`Binding::Wind`]) at sim time
/// `t`: steady wind and turbulence from the rows, the gusts of `running`
/// that have not ended, and, when `new_gust` (a `CPS_GUST_*` row was set)
/// and its peak is not zero, one more gust starting at `t`. NED rows, ENU
/// model.
pub(super) fn wind_spec(
    table: &ParamTable,
    t: f64,
    running: &[Gust],
    new_gust: bool,
) -> EnvironmentSpec {
    let v = |name: &str| table.get(name).map_or(0.0, |v| v.as_f64());
    let turbulence = match v("CPS_WIND_TURB") as i32 {
        1 => Some(TurbulenceLevel::Light),
        2 => Some(TurbulenceLevel::Moderate),
        3 => Some(TurbulenceLevel::Severe),
        _ => None,
    }
    .map(|level| TurbulenceSpec {
        level,
        altitude: DEFAULT_TURBULENCE_ALTITUDE,
    });
    let mut gusts: Vec<Gust> = running
        .iter()
        .filter(|g| g.t + g.duration > t)
        .copied()
        .collect();
    let peak = [v("CPS_GUST_E"), v("CPS_GUST_N"), -v("CPS_GUST_D")];
    if new_gust && peak != [0.0; 3] {
        gusts.push(Gust {
            t,
            amplitude: peak,
            duration: v("CPS_GUST_DUR"),
        });
    }
    EnvironmentSpec {
        seed: v("CPS_WIND_SEED") as u64,
        disturbance: DisturbanceSpec {
            wind: WindSpec {
                steady: [v("CPS_WIND_E"), v("CPS_WIND_N"), -v("CPS_WIND_D")],
                turbulence,
                gusts,
            },
            kicks: Vec::new(),
        },
        sensors: SensorSpec::Ideal,
    }
}

impl Vehicle {
    /// Put the table's wind on the plant (at boot, and when the wind row
    /// `changed` was set), announcing it.
    pub(super) fn apply_wind(&mut self, changed: Option<&str>) {
        let t = self.sim.time();
        let running = self
            .sim
            .environment()
            .map(|e| e.spec().disturbance.wind.gusts.clone())
            .unwrap_or_default();
        let new_gust = changed.is_some_and(|n| n.starts_with("CPS_GUST_"));
        let spec = wind_spec(&self.table, t, &running, new_gust);
        if changed.is_none() && !spec.is_active() {
            return;
        }
        let w = &spec.disturbance.wind;
        let text = format!(
            "Wind {:.1} m/s north, {:.1} east, {:.1} down{}{}",
            w.steady[1],
            w.steady[0],
            -w.steady[2],
            if w.turbulence.is_some() {
                ", turbulence"
            } else {
                ""
            },
            if new_gust && w.gusts.last().is_some_and(|g| g.t == t) {
                ", gust"
            } else {
                ""
            },
        );
        // Only the gusts changed: the running environment takes them, and
        // its turbulence, sensor noise and estimator go on undisturbed.
        let gusts_only = self.sim.environment_mut().and_then(|env| {
            let mut same = env.spec().clone();
            same.disturbance.wind.gusts = spec.disturbance.wind.gusts.clone();
            (same == spec).then(|| env.set_gusts(spec.disturbance.wind.gusts.clone()))
        });
        match gusts_only {
            Some(Ok(())) => return self.text(MavSeverity::MAV_SEVERITY_INFO, &text),
            Some(Err(e)) => {
                return self.text(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("Wind not applied: {e}"),
                )
            }
            None => {}
        }
        match Environment::starting_at(&spec, &self.params.vehicle, self.sim.state(), t) {
            Ok(env) => {
                self.sim.set_environment(Some(env));
                self.text(MavSeverity::MAV_SEVERITY_INFO, &text);
            }
            Err(e) => self.text(
                MavSeverity::MAV_SEVERITY_WARNING,
                &format!("Wind not applied: {e}"),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::MissionExecution;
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
        assert_eq!(t.get("CPS_K_C"), Some(ParamValue::Real(cyber.k_c as f32)));
        assert_eq!(
            t.get("CPS_K_CP_POS"),
            Some(ParamValue::Real(cyber.k_cp[0] as f32))
        );
        let mut c = CyberController::new(&cyber, 30.0);
        assert_eq!(sync_cyber_gains(&t, &cyber, &mut c), Ok(vec![]));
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
        let changed = sync_cyber_gains(&t, &cyber, &mut c).unwrap();
        assert_eq!(changed.len(), 2, "{changed:?}");
        let after = settled_rate(&mut c);
        // 30 + 300 * 0.5 / 5 = 60 Hz.
        assert!((after - 60.0).abs() < 0.01, "{after}");
        assert_eq!(
            sync_cyber_gains(&t, &cyber, &mut c),
            Ok(vec![]),
            "idempotent"
        );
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

    #[test]
    fn boot_defaults_come_from_the_vehicle_and_px4() {
        let (t, cyber) = table();
        assert_eq!(
            t.get("CPS_RATE_REF"),
            Some(ParamValue::Real(cyber.rate_ref as f32))
        );
        assert_eq!(t.get("MAV_SYS_ID"), Some(ParamValue::Int(1)));
        assert_eq!(t.get("RTL_RETURN_ALT"), Some(ParamValue::Real(60.0)));
        assert_eq!(t.get("NAV_DLL_ACT"), Some(ParamValue::Int(0)));
        assert_eq!(t.get("MPC_XY_CRUISE"), Some(ParamValue::Real(5.0)));
        let base = AutopilotParams::with_cyber(&cyber);
        assert_eq!(
            bind_params(&t, &base),
            base,
            "the boot table changes nothing"
        );
        let t2 = param_table(MavId::new(7, 1), &base, &cyber);
        assert_eq!(t2.get("MAV_SYS_ID"), Some(ParamValue::Int(7)));
    }
}
