//! The MAVLink face: links, the mission / parameter / command protocols as
//! pure state machines, and the telemetry streams. ENU/FLU from the core is
//! converted to NED/FRD here and nowhere else.
