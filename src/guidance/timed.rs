//! Time-switched waypoints (thesis 3.6.2): waypoint `i` is the reference from
//! the sum of the earlier leg times on, whether the vehicle reached the
//! previous one or not.

use super::mission::Mission;
use super::{Reference, ReferenceSource};
use crate::model::{PhysState, Vec3};

/// The `timed` reference mode.
#[derive(Debug, Clone)]
pub struct TimedWaypoints {
    start: Vec3,
    waypoints: Vec<Vec3>,
    rate_refs: Vec<Option<f64>>,
    /// Time at which each waypoint becomes the reference, s.
    switch_times: Vec<f64>,
}

impl TimedWaypoints {
    /// Build from a mission; `leg_time_override` replaces every leg time.
    pub fn new(mission: &Mission, leg_time_override: Option<f64>) -> Self {
        let mut switch_times = Vec::with_capacity(mission.waypoints.len());
        let mut t = 0.0;
        for wp in &mission.waypoints {
            switch_times.push(t);
            t += leg_time_override.unwrap_or(wp.leg_time);
        }
        TimedWaypoints {
            start: mission.start,
            waypoints: mission.waypoints.iter().map(|w| w.position).collect(),
            rate_refs: mission.waypoints.iter().map(|w| w.rate_ref).collect(),
            switch_times,
        }
    }

    /// Index of the waypoint active at `t`.
    pub fn active_index(&self, t: f64) -> usize {
        // switch_times is sorted and starts at 0.
        match self.switch_times.partition_point(|&s| s <= t) {
            0 => 0,
            n => n - 1,
        }
    }
}

impl ReferenceSource for TimedWaypoints {
    fn at(&mut self, t: f64, _state: &PhysState) -> Reference {
        let i = self.active_index(t);
        let leg_start = if i == 0 {
            self.start
        } else {
            self.waypoints[i - 1]
        };
        Reference {
            position: self.waypoints[i],
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
            leg_start,
            waypoint: i,
            rate_ref: self.rate_refs[i],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::mission::{Mission, Waypoint};

    #[test]
    fn switches_at_leg_boundaries() {
        let m = Mission {
            name: "t".into(),
            description: String::new(),
            start: Vec3::zeros(),
            waypoints: vec![
                Waypoint::at(Vec3::new(1.0, 0.0, 0.0), 2.0),
                Waypoint::at(Vec3::new(1.0, 1.0, 0.0), 3.0),
            ],
        };
        let mut s = TimedWaypoints::new(&m, None);
        let x = PhysState::zeros();
        assert_eq!(s.at(0.0, &x).waypoint, 0);
        assert_eq!(s.at(1.999, &x).waypoint, 0);
        let r = s.at(2.0, &x);
        assert_eq!(r.waypoint, 1);
        assert_eq!(r.leg_start, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(s.at(100.0, &x).waypoint, 1);
        assert_eq!(m.duration(), 5.0);
    }
}
