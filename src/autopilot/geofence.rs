//! The uploaded geofence (MAVLink fence plan) in the local frame: inclusion
//! and exclusion polygons and circles, with PX4's rule
//! (`Geofence::isInsidePolygonOrCircle`): where there is at least one
//! inclusion zone the vehicle must be inside one of them, and it must be
//! outside every exclusion zone. Zones are 2-D (east, north), as in PX4; the
//! altitude limit is `GF_MAX_VER_DIST`.

/// One zone of the fence, in local east/north metres.
#[derive(Clone, Debug, PartialEq)]
pub enum Zone {
    /// A simple polygon given by its vertices in order (either winding).
    Polygon {
        /// (east, north) of each vertex, m.
        vertices: Vec<(f64, f64)>,
        /// True: allowed inside; false: forbidden inside.
        inclusion: bool,
    },
    /// A circle.
    Circle {
        /// (east, north) of the centre, m.
        center: (f64, f64),
        /// Radius, m.
        radius: f64,
        /// True: allowed inside; false: forbidden inside.
        inclusion: bool,
    },
}

impl Zone {
    /// True when the zone allows the inside.
    pub fn is_inclusion(&self) -> bool {
        match self {
            Zone::Polygon { inclusion, .. } | Zone::Circle { inclusion, .. } => *inclusion,
        }
    }

    /// True when (east, north) lies inside the zone (the boundary counts as
    /// inside for circles; for polygons, the even-odd rule decides points
    /// exactly on an edge either way).
    pub fn contains(&self, east: f64, north: f64) -> bool {
        match self {
            Zone::Circle { center, radius, .. } => {
                let (de, dn) = (east - center.0, north - center.1);
                de * de + dn * dn <= radius * radius
            }
            Zone::Polygon { vertices, .. } => {
                // Even-odd ray casting towards +east.
                let mut inside = false;
                let n = vertices.len();
                for i in 0..n {
                    let (ei, ni) = vertices[i];
                    let (ej, nj) = vertices[(i + n - 1) % n];
                    if (ni > north) != (nj > north) {
                        let cross_east = ei + (north - ni) * (ej - ei) / (nj - ni);
                        if east < cross_east {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }
}

/// The vehicle's geofence: the zones of the last fence upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Geofence {
    zones: Vec<Zone>,
}

impl Geofence {
    /// A fence made of `zones` (empty: no fence).
    pub fn new(zones: Vec<Zone>) -> Self {
        Geofence { zones }
    }

    /// The zones.
    pub fn zones(&self) -> &[Zone] {
        &self.zones
    }

    /// True without any zone.
    pub fn is_empty(&self) -> bool {
        self.zones.is_empty()
    }

    /// Why (east, north) breaks the fence, or `None` when it is allowed.
    pub fn violation(&self, east: f64, north: f64) -> Option<String> {
        if let Some(k) = self
            .zones
            .iter()
            .position(|z| !z.is_inclusion() && z.contains(east, north))
        {
            return Some(format!("inside exclusion zone {}", k + 1));
        }
        let mut inclusions = self.zones.iter().filter(|z| z.is_inclusion()).peekable();
        if inclusions.peek().is_some() && !inclusions.any(|z| z.contains(east, north)) {
            return Some("outside every inclusion zone".into());
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(half: f64, inclusion: bool) -> Zone {
        Zone::Polygon {
            vertices: vec![(-half, -half), (half, -half), (half, half), (-half, half)],
            inclusion,
        }
    }

    #[test]
    fn polygon_contains_its_inside_only() {
        let z = square(10.0, true);
        assert!(z.contains(0.0, 0.0));
        assert!(z.contains(9.9, -9.9));
        assert!(!z.contains(10.1, 0.0));
        assert!(!z.contains(0.0, -10.1));
    }

    #[test]
    fn concave_polygon_excludes_its_notch() {
        // A "U": the notch between the arms is outside.
        let u = Zone::Polygon {
            vertices: vec![
                (0.0, 0.0),
                (30.0, 0.0),
                (30.0, 30.0),
                (20.0, 30.0),
                (20.0, 10.0),
                (10.0, 10.0),
                (10.0, 30.0),
                (0.0, 30.0),
            ],
            inclusion: true,
        };
        assert!(u.contains(5.0, 25.0));
        assert!(u.contains(25.0, 25.0));
        assert!(u.contains(15.0, 5.0));
        assert!(!u.contains(15.0, 20.0));
    }

    #[test]
    fn px4_rule_inside_an_inclusion_and_outside_every_exclusion() {
        let fence = Geofence::new(vec![
            square(50.0, true),
            Zone::Circle {
                center: (20.0, 20.0),
                radius: 5.0,
                inclusion: false,
            },
        ]);
        assert_eq!(fence.violation(0.0, 0.0), None);
        assert!(fence.violation(20.0, 22.0).unwrap().contains("exclusion"));
        assert!(fence.violation(60.0, 0.0).unwrap().contains("inclusion"));
        // Only exclusions: everywhere else is allowed.
        let holes = Geofence::new(vec![square(5.0, false)]);
        assert_eq!(holes.violation(100.0, 100.0), None);
        assert!(holes.violation(0.0, 0.0).is_some());
        assert_eq!(Geofence::default().violation(1e6, 1e6), None);
    }
}
