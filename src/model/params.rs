//! Vehicle and LQR parameters, loaded from `params/*.toml`.
//!
//! Loading validates every field: a missing, unknown, non-finite or physically
//! impossible value fails with an error that names the field and the file.

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Physical constants of the quadrotor (thesis Table 3.1 plus documented assumptions).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Gravitational acceleration, m/s^2.
    pub gravity: f64,
    /// Total mass, kg.
    pub mass: f64,
    /// Linear drag coefficients (Dx, Dy, Dz) in the world frame, kg/s.
    pub drag: [f64; 3],
    /// Principal moments of inertia (Ixx, Iyy, Izz), kg m^2.
    pub inertia: [f64; 3],
    /// Distance from the centre of mass to each rotor axis, m.
    pub arm_length: f64,
    /// Rotor radius, m (disc area for momentum-theory power, eq. 4.5).
    pub rotor_radius: f64,
    /// Yaw reaction torque per newton of rotor thrust, m.
    pub yaw_moment_coefficient: f64,
    /// Air density, kg/m^3.
    pub air_density: f64,
    /// Largest thrust of one rotor, N.
    pub rotor_thrust_max: f64,
    /// Smallest thrust of one rotor, N.
    pub rotor_thrust_min: f64,
    /// Tilt beyond which the flight counts as lost control, rad.
    pub max_tilt: f64,
    /// Largest tilt the trajectory generator plans for, rad (bounds the LSPB
    /// blend acceleration; below `max_tilt`).
    pub planning_tilt: f64,
}

/// LQR weights: `Q = q_scale * diag(q)` (15 entries), `R = diag(r)` (4 entries).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    /// Common factor of the state weights (10 in Table 3.1).
    pub q_scale: f64,
    /// State weights in augmented-state order.
    pub q: [f64; 15],
    /// Input weights for (tau_phi, tau_theta, tau_psi, N).
    pub r: [f64; 4],
    /// Feed the position-error integrators back (thesis 4.1's augmented
    /// state; default). `false` zeroes their share of `u = -K e`, keeping
    /// the gains, to ask what the integral action changes (pse-claim).
    /// Written only when `false`, so files and JSON read as before.
    #[serde(default = "integral_feedback_default", skip_serializing_if = "is_true")]
    pub integral_feedback: bool,
}

fn integral_feedback_default() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// Co-regulation (cyber controller) parameters, thesis section 4.1.1.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CyberParams {
    /// Coupling gains k_cp on |X_p - X_p,ref| (12 physical states), Hz/s per state unit.
    pub k_cp: [f64; 12],
    /// Rate-reference gain k_c, 1/s.
    pub k_c: f64,
    /// Lowest sampling rate, Hz.
    pub rate_min: f64,
    /// Highest sampling rate, Hz (also x_c,max of the CR metric).
    pub rate_max: f64,
    /// Default rate reference x_c,ref, Hz.
    pub rate_ref: f64,
    /// Lowest rate from which fixed-rate DLQR still converges on the step and
    /// the five-waypoint mission in the nonlinear plant, Hz, as measured by
    /// `coreg experiment stability`. A `rate_min` below it is raised to it
    /// (with a note) when co-regulation is built. Optional: no check without it.
    #[serde(default)]
    pub stable_rate_min: Option<f64>,
}

impl CyberParams {
    /// The lower rate limit actually used: `rate_min`, raised to
    /// `stable_rate_min` when it lies below; the note says so.
    pub fn effective_rate_min(&self) -> (f64, Option<String>) {
        match self.stable_rate_min {
            Some(stable) if self.rate_min < stable => (
                stable.min(self.rate_max),
                Some(format!(
                    "cyber.rate_min {} Hz is below the stable range (DLQR converges from {} Hz up, \
                     `coreg experiment stability`); co-regulation uses {} Hz as its lower limit",
                    self.rate_min,
                    stable,
                    stable.min(self.rate_max)
                )),
            ),
            _ => (self.rate_min, None),
        }
    }
}

/// Everything in one params file.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub vehicle: VehicleParams,
    pub lqr: LqrWeights,
    /// Optional until the co-regulation tuning has written it.
    #[serde(default)]
    pub cyber: Option<CyberParams>,
    /// Sensor constants for flights with sensors (`--sensors mocap`).
    #[serde(default)]
    pub sensors: Option<crate::sensors::SensorParams>,
}

/// A params file could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: field `{field}` = {value}: {reason}")]
    Invalid {
        file: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
}

impl Params {
    /// Parse and validate TOML text; `origin` names the file in error messages.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ParamsError> {
        let params: Params = toml::from_str(text).map_err(|e| ParamsError::Parse {
            file: origin.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        params.validate(origin)?;
        Ok(params)
    }

    /// The parameters compiled into the binary (`params/hummingbird.toml`).
    pub fn hummingbird() -> Self {
        Self::from_toml_str(
            include_str!("../../params/hummingbird.toml"),
            Path::new("params/hummingbird.toml"),
        )
        .expect("the bundled params/hummingbird.toml is valid (checked by tests)")
    }

    /// Check every field for finiteness and physical sense.
    pub fn validate(&self, file: &Path) -> Result<(), ParamsError> {
        let v = &self.vehicle;
        let mut c = Checker { file };
        c.positive("vehicle.gravity", v.gravity)?;
        c.positive("vehicle.mass", v.mass)?;
        for (i, d) in v.drag.iter().enumerate() {
            c.non_negative(&format!("vehicle.drag[{i}]"), *d)?;
        }
        for (i, j) in v.inertia.iter().enumerate() {
            c.positive(&format!("vehicle.inertia[{i}]"), *j)?;
        }
        c.positive("vehicle.arm_length", v.arm_length)?;
        c.positive("vehicle.rotor_radius", v.rotor_radius)?;
        c.positive("vehicle.yaw_moment_coefficient", v.yaw_moment_coefficient)?;
        c.positive("vehicle.air_density", v.air_density)?;
        c.non_negative("vehicle.rotor_thrust_min", v.rotor_thrust_min)?;
        c.positive("vehicle.rotor_thrust_max", v.rotor_thrust_max)?;
        if v.rotor_thrust_max <= v.rotor_thrust_min {
            return Err(c.invalid(
                "vehicle.rotor_thrust_max",
                v.rotor_thrust_max,
                "must exceed vehicle.rotor_thrust_min",
            ));
        }
        let hover = v.mass * v.gravity / 4.0;
        if v.rotor_thrust_max <= hover || v.rotor_thrust_min >= hover {
            return Err(c.invalid(
                "vehicle.rotor_thrust_max",
                v.rotor_thrust_max,
                &format!(
                    "the rotors cannot hover: hover needs {hover:.3} N per rotor, inside [rotor_thrust_min, rotor_thrust_max]"
                ),
            ));
        }
        c.positive("vehicle.max_tilt", v.max_tilt)?;
        if v.max_tilt > std::f64::consts::PI {
            return Err(c.invalid("vehicle.max_tilt", v.max_tilt, "must be at most pi rad"));
        }
        c.positive("vehicle.planning_tilt", v.planning_tilt)?;
        if v.planning_tilt >= std::f64::consts::FRAC_PI_2 || v.planning_tilt > v.max_tilt {
            return Err(c.invalid(
                "vehicle.planning_tilt",
                v.planning_tilt,
                "must be below pi/2 rad and not above vehicle.max_tilt",
            ));
        }
        let l = &self.lqr;
        c.positive("lqr.q_scale", l.q_scale)?;
        for (i, q) in l.q.iter().enumerate() {
            c.non_negative(&format!("lqr.q[{i}]"), *q)?;
        }
        for (i, r) in l.r.iter().enumerate() {
            c.positive(&format!("lqr.r[{i}]"), *r)?;
        }
        if let Some(sp) = &self.sensors {
            sp.validate(super::wind::WIND_DT)
                .map_err(|reason| ParamsError::Parse {
                    file: file.to_path_buf(),
                    message: reason.to_string(),
                })?;
        }
        if let Some(cy) = &self.cyber {
            for (i, k) in cy.k_cp.iter().enumerate() {
                c.non_negative(&format!("cyber.k_cp[{i}]"), *k)?;
            }
            c.non_negative("cyber.k_c", cy.k_c)?;
            c.positive("cyber.rate_min", cy.rate_min)?;
            c.positive("cyber.rate_max", cy.rate_max)?;
            if cy.rate_max <= cy.rate_min {
                return Err(c.invalid("cyber.rate_max", cy.rate_max, "must exceed cyber.rate_min"));
            }
            c.positive("cyber.rate_ref", cy.rate_ref)?;
            if let Some(s) = cy.stable_rate_min {
                c.positive("cyber.stable_rate_min", s)?;
            }
            if cy.rate_ref < cy.rate_min || cy.rate_ref > cy.rate_max {
                return Err(c.invalid(
                    "cyber.rate_ref",
                    cy.rate_ref,
                    "must lie in [cyber.rate_min, cyber.rate_max]",
                ));
            }
        }
        Ok(())
    }
}

struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    fn invalid(&self, field: &str, value: f64, reason: &str) -> ParamsError {
        ParamsError::Invalid {
            file: self.file.to_path_buf(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
    fn finite(&mut self, field: &str, value: f64) -> Result<(), ParamsError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.invalid(field, value, "must be a finite number"))
        }
    }
    fn positive(&mut self, field: &str, value: f64) -> Result<(), ParamsError> {
        self.finite(field, value)?;
        if value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, value, "must be greater than zero"))
        }
    }
    fn non_negative(&mut self, field: &str, value: f64) -> Result<(), ParamsError> {
        self.finite(field, value)?;
        if value >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, value, "must not be negative"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled() -> String {
        include_str!("../../params/hummingbird.toml").to_string()
    }

    fn err_of(text: &str) -> String {
        Params::from_toml_str(text, Path::new("p.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bundled_file_is_valid() {
        let p = Params::hummingbird();
        assert_eq!(p.vehicle.mass, 0.515);
        assert_eq!(p.lqr.q[12], 50.0);
    }

    #[test]
    fn negative_mass_is_named() {
        let e = err_of(&bundled().replace("mass = 0.515", "mass = -0.5"));
        assert!(e.contains("p.toml") && e.contains("vehicle.mass"), "{e}");
    }

    #[test]
    fn zero_inertia_is_named() {
        let e = err_of(&bundled().replace(
            "inertia = [0.0040, 0.0040, 0.0044]",
            "inertia = [0.0040, 0.0, 0.0044]",
        ));
        assert!(e.contains("vehicle.inertia[1]"), "{e}");
    }

    #[test]
    fn missing_field_is_named() {
        let e = err_of(&bundled().replace("air_density = 1.225", ""));
        assert!(e.contains("air_density"), "{e}");
    }

    #[test]
    fn unknown_field_is_named() {
        let e = err_of(&bundled().replace(
            "air_density = 1.225",
            "air_density = 1.225\nairdensity = 1.0",
        ));
        assert!(e.contains("airdensity"), "{e}");
    }

    #[test]
    fn non_finite_is_named() {
        let e = err_of(&bundled().replace("gravity = 9.80665", "gravity = nan"));
        assert!(e.contains("vehicle.gravity") && e.contains("finite"), "{e}");
        let e = err_of(&bundled().replace("arm_length = 0.17", "arm_length = inf"));
        assert!(e.contains("vehicle.arm_length"), "{e}");
    }

    #[test]
    fn rotors_that_cannot_hover_are_refused() {
        let e = err_of(&bundled().replace("rotor_thrust_max = 3.94", "rotor_thrust_max = 1.0"));
        assert!(e.contains("rotor_thrust_max") && e.contains("hover"), "{e}");
    }
}
