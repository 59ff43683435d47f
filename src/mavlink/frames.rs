//! Frame conversions at the MAVLink boundary, and only here: the core flies in local ENU metres with FLU body axes and
//! ZYX Euler angles; MAVLink speaks NED/FRD and WGS84 latitude/longitude.
//!
//! - ENU -> NED: `x_ned = y_enu`, `y_ned = x_enu`, `z_ned = -z_enu`.
//! - Attitude (FLU -> FRD body, ENU -> NED world): roll unchanged, pitch
//!   negated, `yaw_ned = pi/2 - yaw_enu` (wrapped to (-pi, pi]).
//! - Local <-> global: a flat-earth (local tangent plane) approximation
//!   around the home position, `north = dlat * R`, `east = dlon * R cos(lat0)`
//!   with R = 6 378 137 m (WGS84 equatorial radius). Over the few hundred
//!   metres a SITL mission spans the error is below a millimetre per metre
//!   (it grows with the square of the distance); it is exact at home.

use crate::model::Vec3;

/// WGS84 equatorial radius, m: the radius of the flat-earth approximation.
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// The geodetic origin of the local frame: home on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoOrigin {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_m: f64,
}

/// A home position that cannot be used; the message says which part.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HomeError {
    /// Not three comma-separated parts.
    #[error("home {0:?}: expected LAT,LON,ALT (degrees, degrees, metres AMSL)")]
    Parts(String),
    /// A part that is not a number.
    #[error("home {text:?}: {name} {part:?} is not a number")]
    NotANumber {
        /// The text as given.
        text: String,
        /// `latitude`, `longitude` or `altitude`.
        name: &'static str,
        /// The offending part.
        part: String,
    },
    /// A part that parses but is infinite or NaN.
    #[error("home {text:?}: {name} must be finite")]
    NotFinite {
        /// The text as given.
        text: String,
        /// `latitude`, `longitude` or `altitude`.
        name: &'static str,
    },
    /// A latitude outside (-85, 85) degrees.
    #[error("home latitude {0} must lie in (-85, 85) degrees")]
    Latitude(f64),
    /// A longitude outside [-180, 180] degrees.
    #[error("home longitude {0} must lie in [-180, 180] degrees")]
    Longitude(f64),
    /// An altitude at or beyond 10 km.
    #[error("home altitude {0} m is out of range")]
    Altitude(f64),
}

impl GeoOrigin {
    /// PX4 SITL's default home (Zurich, Irchel park): 47.397742 N,
    /// 8.545594 E, 488 m AMSL, so that scripts written for PX4 SITL see
    /// familiar coordinates.
    pub const PX4_DEFAULT: GeoOrigin = GeoOrigin {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_m: 488.0,
    };

    /// Parse `lat,lon,alt` (degrees, degrees, metres AMSL); the error says
    /// which part is wrong.
    pub fn parse(text: &str) -> Result<Self, HomeError> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(HomeError::Parts(text.to_string()));
        }
        let mut v = [0.0; 3];
        for (i, (p, name)) in parts
            .iter()
            .zip(["latitude", "longitude", "altitude"])
            .enumerate()
        {
            v[i] = p.parse::<f64>().map_err(|_| HomeError::NotANumber {
                text: text.to_string(),
                name,
                part: p.to_string(),
            })?;
            if !v[i].is_finite() {
                return Err(HomeError::NotFinite {
                    text: text.to_string(),
                    name,
                });
            }
        }
        let o = GeoOrigin {
            lat_deg: v[0],
            lon_deg: v[1],
            alt_m: v[2],
        };
        o.validate()?;
        Ok(o)
    }

    /// Check the ranges: |lat| < 85 (the flat-earth scale 1/cos(lat) stays
    /// sane), |lon| <= 180, |alt| < 10 km.
    pub fn validate(&self) -> Result<(), HomeError> {
        if self.lat_deg.is_nan() || self.lat_deg.abs() >= 85.0 {
            return Err(HomeError::Latitude(self.lat_deg));
        }
        if self.lon_deg.is_nan() || self.lon_deg.abs() > 180.0 {
            return Err(HomeError::Longitude(self.lon_deg));
        }
        if self.alt_m.is_nan() || self.alt_m.abs() >= 10_000.0 {
            return Err(HomeError::Altitude(self.alt_m));
        }
        Ok(())
    }

    /// Local ENU position of a WGS84 point (altitude AMSL).
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64, alt_amsl_m: f64) -> Vec3 {
        let north = (lat_deg - self.lat_deg).to_radians() * EARTH_RADIUS_M;
        let mut dlon = lon_deg - self.lon_deg;
        if dlon > 180.0 {
            dlon -= 360.0;
        } else if dlon < -180.0 {
            dlon += 360.0;
        }
        let east = dlon.to_radians() * EARTH_RADIUS_M * self.lat_deg.to_radians().cos();
        Vec3::new(east, north, alt_amsl_m - self.alt_m)
    }

    /// WGS84 latitude, longitude (degrees) and altitude AMSL (m) of a local
    /// ENU position: the inverse of [`Self::to_local`].
    pub fn to_global(&self, p: &Vec3) -> (f64, f64, f64) {
        let lat = self.lat_deg + (p.y / EARTH_RADIUS_M).to_degrees();
        let mut lon =
            self.lon_deg + (p.x / (EARTH_RADIUS_M * self.lat_deg.to_radians().cos())).to_degrees();
        if lon > 180.0 {
            lon -= 360.0;
        } else if lon < -180.0 {
            lon += 360.0;
        }
        (lat, lon, self.alt_m + p.z)
    }
}

/// ENU vector -> NED vector.
pub fn enu_to_ned(v: &Vec3) -> Vec3 {
    Vec3::new(v.y, v.x, -v.z)
}

/// NED vector -> ENU vector (the same swap; it is its own inverse).
pub fn ned_to_enu(v: &Vec3) -> Vec3 {
    Vec3::new(v.y, v.x, -v.z)
}

/// `a` wrapped to `(-pi, pi]`, rad (the autopilot's, shared).
pub use crate::autopilot::yaw::wrap_pi;

/// ZYX Euler angles (roll, pitch, yaw) of the FLU body in ENU -> those of the
/// FRD body in NED: roll kept, pitch negated, yaw `pi/2 - yaw`.
pub fn euler_enu_to_ned(roll: f64, pitch: f64, yaw: f64) -> (f64, f64, f64) {
    (roll, -pitch, wrap_pi(std::f64::consts::FRAC_PI_2 - yaw))
}

/// Body rates (p, q, r) about FLU axes -> FRD axes: x kept, y and z negated.
pub fn body_rates_flu_to_frd(p: f64, q: f64, r: f64) -> (f64, f64, f64) {
    (p, -q, -r)
}

/// Quaternion (w, x, y, z) of ZYX Euler angles (NED/FRD convention).
pub fn quaternion_from_euler(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (roll * 0.5).sin_cos();
    let (sp, cp) = (pitch * 0.5).sin_cos();
    let (sy, cy) = (yaw * 0.5).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Heading over ground in NED degrees [0, 360) of an ENU velocity; `None`
/// when the vehicle is (nearly) still.
pub fn course_deg(v_enu: &Vec3) -> Option<f64> {
    let h = v_enu.xy().norm();
    (h > 0.05).then(|| v_enu.x.atan2(v_enu.y).to_degrees().rem_euclid(360.0))
}

/// Yaw in NED as a compass heading, degrees [0, 360).
pub fn heading_deg(yaw_ned: f64) -> f64 {
    yaw_ned.to_degrees().rem_euclid(360.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn enu_ned_swap_is_an_involution_and_right_handed() {
        let v = Vec3::new(1.0, 2.0, 3.0);
        assert_eq!(enu_to_ned(&v), Vec3::new(2.0, 1.0, -3.0));
        assert_eq!(ned_to_enu(&enu_to_ned(&v)), v);
        // The swap is a proper rotation (both frames are right-handed):
        // it commutes with the cross product, East x North = Up maps to
        // East x North = -Down in NED.
        let (e, n) = (Vec3::x(), Vec3::y());
        assert_eq!(
            enu_to_ned(&e.cross(&n)),
            enu_to_ned(&e).cross(&enu_to_ned(&n))
        );
        assert_eq!(enu_to_ned(&e.cross(&n)), Vec3::new(0.0, 0.0, -1.0));
    }

    #[test]
    fn yaw_conventions() {
        // Facing east in ENU (yaw 0) is heading 90 deg in NED.
        let (_, _, y) = euler_enu_to_ned(0.0, 0.0, 0.0);
        assert!((y - FRAC_PI_2).abs() < 1e-12);
        // Facing north in ENU (yaw pi/2) is heading 0.
        let (_, _, y) = euler_enu_to_ned(0.0, 0.0, FRAC_PI_2);
        assert!(y.abs() < 1e-12);
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert_eq!(course_deg(&Vec3::new(0.0, 1.0, 0.0)), Some(0.0));
        assert_eq!(course_deg(&Vec3::new(1.0, 0.0, 0.0)), Some(90.0));
        assert_eq!(course_deg(&Vec3::zeros()), None);
    }

    #[test]
    fn quaternion_matches_rotation_of_a_known_case() {
        // 90 deg yaw: q = (cos 45, 0, 0, sin 45).
        let q = quaternion_from_euler(0.0, 0.0, FRAC_PI_2);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[0] - s).abs() < 1e-12 && (q[3] - s).abs() < 1e-12);
        let q = quaternion_from_euler(0.3, -0.2, 1.1);
        let norm: f64 = q.iter().map(|c| c * c).sum();
        assert!((norm - 1.0).abs() < 1e-12);
    }

    #[test]
    fn geo_round_trip_and_scale() {
        let o = GeoOrigin::PX4_DEFAULT;
        let p = Vec3::new(120.0, -45.0, 7.5);
        let (lat, lon, alt) = o.to_global(&p);
        let back = o.to_local(lat, lon, alt);
        assert!((back - p).norm() < 1e-9, "{back:?}");
        // One arc-minute of latitude is one nautical mile on a sphere of R.
        let q = o.to_local(o.lat_deg + 1.0 / 60.0, o.lon_deg, o.alt_m);
        assert!((q.y - EARTH_RADIUS_M * (1.0f64 / 60.0).to_radians()).abs() < 1e-9);
        assert!(q.x.abs() < 1e-9);
        // East scale shrinks with cos(lat).
        let e = o.to_local(o.lat_deg, o.lon_deg + 0.001, o.alt_m);
        let expect = 0.001f64.to_radians() * EARTH_RADIUS_M * o.lat_deg.to_radians().cos();
        assert!((e.x - expect).abs() < 1e-9);
    }

    #[test]
    fn home_parsing_names_the_bad_part() {
        assert_eq!(
            GeoOrigin::parse("47.1, 8.2, 400").unwrap(),
            GeoOrigin {
                lat_deg: 47.1,
                lon_deg: 8.2,
                alt_m: 400.0
            }
        );
        assert!(GeoOrigin::parse("47,8")
            .unwrap_err()
            .to_string()
            .contains("LAT,LON,ALT"));
        assert!(GeoOrigin::parse("x,8,1")
            .unwrap_err()
            .to_string()
            .contains("latitude"));
        assert_eq!(
            GeoOrigin::parse("91,8,1").unwrap_err(),
            HomeError::Latitude(91.0)
        );
        assert!(GeoOrigin::parse("1,8,NaN")
            .unwrap_err()
            .to_string()
            .contains("altitude"));
    }
}
