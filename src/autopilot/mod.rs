//! The autopilot state machine (modes, arming, mission execution, failsafes).
//! Pure and clock-free; driven in sim time by the flight thread. Arrives with
//! the daemon issue.
