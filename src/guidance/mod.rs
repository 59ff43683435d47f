//! Guidance: turns a mission into the reference the controller tracks.
//!
//! Reference modes: `timed` (thesis Chapters 3-4: the
//! next waypoint becomes the reference at a fixed time, reached or not),
//! `reach` (advance inside an acceptance radius) and `trajectory` (the thesis
//! Chapter 5 LSPB trajectory sampled at the control instants).

pub mod lspb;
pub mod mission;
pub mod rate_plan;
pub mod timed;
pub mod trajectory;

use crate::model::{PhysState, Vec3};
use serde::Serialize;

/// What the controller should track at one instant (ENU, SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reference {
    /// Reference position, m.
    pub position: Vec3,
    /// Reference velocity, m/s (zero for waypoint modes).
    pub velocity: Vec3,
    /// Feed-forward acceleration, m/s^2 (zero for waypoint modes).
    pub acceleration: Vec3,
    /// Start of the current straight leg (the previous waypoint, or the start
    /// position): the line `leg_start -> position` is the ideal path of the
    /// TE and MSE metrics (thesis eqs. 3.7, 4.4).
    pub leg_start: Vec3,
    /// Index of the active waypoint.
    pub waypoint: usize,
    /// Control-rate reference for this part of the mission, Hz, if it sets one.
    pub rate_ref: Option<f64>,
}

impl Reference {
    /// Hold still at a point.
    pub fn hold(position: Vec3) -> Self {
        Reference {
            position,
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
            leg_start: position,
            waypoint: 0,
            rate_ref: None,
        }
    }
}

/// A source of references, queried with non-decreasing times.
pub trait ReferenceSource {
    /// The reference at time `t` (s) given the current state.
    fn at(&mut self, t: f64, state: &PhysState) -> Reference;
}
