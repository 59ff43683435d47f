//! What the flight thread tells an observer (Rerun telemetry)
//! about a running daemon, without the daemon depending on the observer:
//! `telemetry` implements [`DaemonObserver`], the core only calls it.
//!
//! Every call runs on the flight thread, between or inside control steps,
//! so an implementation must never block: hand the data to another thread
//! with a non-blocking send and drop (and count) what does not fit.

use crate::autopilot::{FlightMode, LandedState};
use crate::sim::{Hold, Sample};

/// Severity of a daemon event (the STATUSTEXT severities folded to three).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventLevel {
    Info,
    Warning,
    Error,
}

/// The vehicle's state as the ground sees it, at one control instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleStatus {
    /// Sim time, s.
    pub t: f64,
    pub armed: bool,
    pub mode: FlightMode,
    pub landed: LandedState,
    /// The data-link-loss failsafe is in force.
    pub link_lost: bool,
    /// Battery charge left, fraction 0..1.
    pub battery_remaining: f64,
    /// Battery voltage, V.
    pub battery_voltage: f64,
    /// Battery current, A.
    pub battery_current: f64,
}

/// One mission item that has a place in the 3D view.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanPoint {
    /// MAVLink mission seq.
    pub seq: u16,
    /// What the item does, e.g. "WAYPOINT", "TAKEOFF", "LAND", "RTL".
    pub kind: &'static str,
    /// Local ENU position, m.
    pub position: [f64; 3],
}

/// The geofence cylinder around home (PX4 `GF_MAX_HOR_DIST`,
/// `GF_MAX_VER_DIST`; a limit `<= 0` is off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geofence {
    /// Radius around home, m (`<= 0`: no horizontal limit).
    pub max_horizontal: f64,
    /// Ceiling above home, m (`<= 0`: no vertical limit).
    pub max_vertical: f64,
}

/// Home, the mission and the geofence as they stand. Reported at start and
/// again whenever any of them changes (upload, replacement, clear, new
/// home, a geofence parameter set).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Sim time of the change, s.
    pub t: f64,
    /// Home, local ENU, m.
    pub home: [f64; 3],
    /// The active mission's positioned items in mission order (empty when
    /// there is no mission).
    pub points: Vec<PlanPoint>,
    /// Number of items in the mission, positioned or not.
    pub items: usize,
    /// `None` when both limits are off.
    pub geofence: Option<Geofence>,
    /// The LSPB trajectory segment being flown in trajectory mode, as
    /// pieces in time order `(is_blend, points)` (local ENU, m); empty
    /// otherwise.
    pub trajectory: Vec<(bool, Vec<[f64; 3]>)>,
}

/// Receives what a running daemon does. All methods are called on the
/// flight thread and must return at once (see the module doc).
pub trait DaemonObserver: Send {
    /// A control instant and the hold it starts (the engine's
    /// [`Observer::on_hold`](crate::sim::Observer::on_hold)).
    fn on_hold(&mut self, hold: &Hold);
    /// A sample on the engine's uniform grid.
    fn on_sample(&mut self, sample: &Sample);
    /// The vehicle's status after every control step (decimate as needed).
    fn on_status(&mut self, status: &VehicleStatus);
    /// Home, mission or geofence changed (and once at start).
    fn on_plan(&mut self, plan: &Plan);
    /// A text event at sim time `t`: every STATUSTEXT the vehicle sends
    /// (mode changes, arming, items reached, failsafes, refusals with their
    /// reason) and every refused COMMAND_ACK.
    fn on_event(&mut self, t: f64, level: EventLevel, text: &str);
    /// The flight thread is ending at sim time `t`: flush and finalise.
    /// Called once; may wait (bounded), the flight is over.
    fn finish(&mut self, t: f64);
}

/// Adapts a [`DaemonObserver`] to the engine's observer interface.
pub(crate) struct EngineTap<'a>(pub(crate) &'a mut dyn DaemonObserver);

impl crate::sim::Observer for EngineTap<'_> {
    fn on_hold(&mut self, hold: &Hold) {
        self.0.on_hold(hold);
    }
    fn on_sample(&mut self, sample: &Sample) {
        self.0.on_sample(sample);
    }
}
