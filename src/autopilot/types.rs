//! The autopilot's vocabulary: modes, landed states, mission items, commands,
//! results, events and outputs. All positions are local ENU metres with the
//! origin at the boot home on the ground (z up); the MAVLink layer converts
//! lat/lon/alt and NED to these before calling in.

use crate::guidance::Reference;
use crate::model::Vec3;
use serde::Serialize;

/// Flight mode (PX4 names; the MAVLink layer maps them to PX4 custom modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FlightMode {
    /// PX4 AUTO_LOITER: hold a point (on the ground: stay there).
    Hold,
    /// PX4 AUTO_MISSION: fly the uploaded mission.
    Mission,
    /// PX4 AUTO_TAKEOFF: climb vertically, then Hold.
    Takeoff,
    /// PX4 AUTO_LAND: descend where the vehicle is, touch down, disarm.
    Land,
    /// PX4 AUTO_RTL: climb, fly home, land.
    Rtl,
    /// PX4 OFFBOARD: follow the ground's position setpoints.
    Offboard,
    /// PX4 ORBIT (MAV_CMD_DO_ORBIT): circle a point.
    Orbit,
    /// PX4 POSCTL: sticks (MANUAL_CONTROL) ask velocities; centred, hold.
    Position,
    /// PX4 ALTCTL: sticks ask accelerations, throttle a climb rate; centred,
    /// the altitude holds and the vehicle drifts.
    Altitude,
}

impl FlightMode {
    /// Short upper-case name, as PX4 prints it.
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Hold => "HOLD",
            FlightMode::Mission => "MISSION",
            FlightMode::Takeoff => "TAKEOFF",
            FlightMode::Land => "LAND",
            FlightMode::Rtl => "RTL",
            FlightMode::Offboard => "OFFBOARD",
            FlightMode::Orbit => "ORBIT",
            FlightMode::Position => "POSCTL",
            FlightMode::Altitude => "ALTCTL",
        }
    }
}

/// Landed state with MAVLink `EXTENDED_SYS_STATE.landed_state` semantics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LandedState {
    /// MAV_LANDED_STATE_ON_GROUND (1).
    OnGround,
    /// MAV_LANDED_STATE_TAKEOFF (3).
    Takeoff,
    /// MAV_LANDED_STATE_IN_AIR (2).
    InAir,
    /// MAV_LANDED_STATE_LANDING (4).
    Landing,
}

/// What the motors should do over the next hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MotorCommand {
    /// Zero thrust: disarmed, or armed and idle on the ground. The flight
    /// thread replaces the controller's input (and resets its integrators).
    Off,
    /// The controller tracks the reference.
    Flying,
}

/// One mission item, already converted to the local frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum NavItem {
    /// MAV_CMD_NAV_WAYPOINT: fly to `position`; reached inside
    /// `acceptance_radius` (horizontal; NaN or <= 0: `NAV_ACC_RAD`) and
    /// `NAV_MC_ALT_RAD` (vertical), then wait `hold_s` (infinite: hold until
    /// the ground moves the mission on, PX4's NAV_LOITER_UNLIM). `yaw` (rad, ENU) is
    /// kept for the record: the reference has no yaw, the controller holds psi = 0.
    Waypoint {
        position: Vec3,
        hold_s: f64,
        acceptance_radius: f64,
        yaw: Option<f64>,
    },
    /// MAV_CMD_NAV_TAKEOFF: climb vertically to `altitude` m above home
    /// (NaN: `MIS_TAKEOFF_ALT`).
    Takeoff { altitude: f64 },
    /// MAV_CMD_NAV_LAND: fly to `position`'s x, y at the current height (None:
    /// land where the vehicle is), descend, touch down. Only x, y are used.
    Land { position: Option<Vec3> },
    /// MAV_CMD_NAV_RETURN_TO_LAUNCH: the RTL behaviour, reached on touchdown.
    ReturnToLaunch,
    /// MAV_CMD_NAV_DELAY: hold for `seconds`.
    Delay { seconds: f64 },
    /// MAV_CMD_DO_CHANGE_SPEED: cruise speed from here on, m/s (NaN or <= 0:
    /// back to `MPC_XY_CRUISE`).
    ChangeSpeed { speed: f64 },
    /// The project's MAV_CMD_USER_1 (31010): control-rate reference from here on.
    SetRateReference { hz: f64, fixed_rate: bool },
    /// MAV_CMD_DO_SET_MISSION_CURRENT as an item: continue at item `seq`.
    SetCurrent { seq: u16 },
    /// MAV_CMD_DO_JUMP: continue at item `seq`, `repeat` times (-1: every
    /// time), then go on past the jump (PX4's `do_jump_repeat_count`).
    Jump { seq: u16, repeat: i32 },
}

impl NavItem {
    /// NAV items are flown and reported with ItemReached; DO items take
    /// effect and advance at once.
    pub fn is_nav(&self) -> bool {
        matches!(
            self,
            NavItem::Waypoint { .. }
                | NavItem::Takeoff { .. }
                | NavItem::Land { .. }
                | NavItem::ReturnToLaunch
                | NavItem::Delay { .. }
        )
    }
}

/// A mission item and its MAVLink sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MissionItem {
    pub seq: u16,
    pub item: NavItem,
}

/// A command from the ground (already decoded by the MAVLink layer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Command {
    /// MAV_CMD_COMPONENT_ARM_DISARM, param1 = 1.
    Arm,
    /// MAV_CMD_COMPONENT_ARM_DISARM, param1 = 0; `force` for param2 = 21196.
    Disarm { force: bool },
    /// MAV_CMD_NAV_TAKEOFF: `altitude` m above home, None for `MIS_TAKEOFF_ALT`.
    Takeoff { altitude: Option<f64> },
    /// MAV_CMD_NAV_LAND at the current position.
    Land,
    /// MAV_CMD_NAV_RETURN_TO_LAUNCH.
    ReturnToLaunch,
    /// MAV_CMD_DO_SET_MODE with a PX4 custom mode.
    SetMode(FlightMode),
    /// MAV_CMD_MISSION_START, optionally from item `first_item` (a seq).
    MissionStart { first_item: Option<u16> },
    /// MISSION_SET_CURRENT / MAV_CMD_DO_SET_MISSION_CURRENT.
    SetCurrentItem(u16),
    /// MAV_CMD_DO_SET_HOME with a local position.
    SetHome(Vec3),
    /// MAV_CMD_DO_CHANGE_SPEED, m/s (ground speed).
    ChangeSpeed(f64),
    /// MAV_CMD_DO_REPOSITION to a local target: hold there ([`Reposition`]).
    Reposition(Reposition),
    /// MAV_CMD_DO_FLIGHTTERMINATION with param1 > 0.5: motors off until a
    /// reboot (PX4 `Commander.cpp`, `VEHICLE_CMD_DO_FLIGHTTERMINATION`).
    FlightTermination,
    /// MAV_CMD_USER_1 (31010): control-rate reference, Hz, and whether to run
    /// the fixed-rate DLQR at it instead of co-regulation.
    SetRateReference { hz: f64, fixed_rate: bool },
    /// An offboard position setpoint (ENU), with the velocity to fly once
    /// there: [`Command::Offboard`] with that position and velocity and no
    /// yaw (the yaw reference holds).
    OffboardSetpoint {
        position: Vec3,
        velocity: Option<Vec3>,
    },
    /// MAV_CMD_DO_ORBIT, converted to the local frame.
    Orbit(OrbitCommand),
    /// SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT as PX4 reads its type
    /// mask, converted to ENU (see [`OffboardSetpoint`]).
    Offboard(OffboardSetpoint),
    /// A HEARTBEAT from a ground station on link `0`.
    GroundStationHeartbeat(u8),
    /// MANUAL_CONTROL: the sticks of POSITION and ALTITUDE.
    ManualControl(crate::autopilot::ManualInput),
}

/// A MAV_CMD_DO_REPOSITION in the local frame. PX4 splits it in two:
/// `Commander.cpp` (`VEHICLE_CMD_DO_REPOSITION`) switches to AUTO_LOITER
/// (HOLD) when `change_mode` is set, `navigator_main.cpp` turns the
/// parameters into the HOLD setpoint while armed and either the flag is set
/// or the vehicle already holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reposition {
    /// Where to hold, m (ENU); the MAVLink layer has already put the
    /// current position in for NaN latitude / longitude / altitude.
    pub target: Vec3,
    /// Ground speed for the leg, m/s (param1; None for -1, NaN or <= 0:
    /// PX4's default, `MPC_XY_CRUISE` on entering HOLD, the speed in force
    /// when already holding).
    pub speed: Option<f64>,
    /// Heading to turn to, rad ENU (param4; None for NaN: keep the heading).
    pub yaw: Option<f64>,
    /// param2 bit 0, MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: switch to HOLD.
    /// Clear, the command only moves a vehicle that already holds.
    pub change_mode: bool,
}

impl Reposition {
    /// To `target` as MAVSDK's `goto_location` asks for it: switch to HOLD,
    /// default speed, keep the heading.
    pub fn to(target: Vec3) -> Self {
        Reposition {
            target,
            speed: None,
            yaw: None,
            change_mode: true,
        }
    }
}

/// One offboard setpoint, already in the local ENU frame (the MAVLink
/// layer resolves the frame: body-relative vectors rotated by the current
/// heading, offsets added to the current position). Each part is `None`
/// when the type mask says to ignore it. What is flown (PX4's
/// FlightTaskOffboard and `PositionControl`, details in the autopilot's
/// `offboard` module): a position, through the moving reference (moving
/// with the setpoint's velocity, if it has one), with the velocity and
/// acceleration as feed-forward once close; without a
/// position, the velocity, reached at the `MPC_ACC_*` limits, with the
/// acceleration added as feed-forward; with only an acceleration (or an
/// [`AttitudeDemand`], flown as the acceleration it produces), the
/// reference velocity integrates it within the speed limits; with none,
/// hold. The yaw angle is approached at `MPC_YAWRAUTO_MAX`; without it the
/// yaw rate is flown (at most `MC_YAWRATE_MAX`); with neither the heading
/// holds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct OffboardSetpoint {
    /// Where to be, m (ENU).
    pub position: Option<Vec3>,
    /// Velocity, m/s (ENU).
    pub velocity: Option<Vec3>,
    /// Acceleration, m/s^2 (ENU): a feed-forward beside a position or a
    /// velocity, the demand on its own (SET_POSITION_TARGET_* `afx..afz`).
    pub acceleration: Option<Vec3>,
    /// Yaw, rad, ENU convention (counter-clockwise from east; the MAVLink
    /// layer converts PX4's NED heading).
    pub yaw: Option<f64>,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub yaw_rate: Option<f64>,
    /// SET_ATTITUDE_TARGET's attitude or body rates with their thrust; the
    /// position, velocity and acceleration are then `None` (the heading
    /// part is in `yaw` / `yaw_rate`).
    pub attitude: Option<AttitudeDemand>,
}

/// What SET_ATTITUDE_TARGET asks (PX4 `mavlink_receiver.cpp`,
/// `handle_message_set_attitude_target`), in the autopilot's frames. The
/// vehicle's controller is a full-state LQR, not an attitude loop: the
/// autopilot flies the acceleration this thrust vector produces (module
/// `offboard::attitude`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum AttitudeDemand {
    /// An attitude and its thrust: the thrust vector in ENU, in normalised
    /// thrust units (the attitude's body up axis times the collective
    /// thrust 0..1; `MPC_THR_HOVER` of it hovers).
    Thrust(Vec3),
    /// Body rates, rad/s, about the body's forward (roll) and left (pitch)
    /// axes (x forward, y left, z up: MAVLink's FRD pitch rate negated),
    /// with the collective thrust 0..1. The yaw rate is the setpoint's
    /// `yaw_rate`.
    Rates { roll: f64, pitch: f64, thrust: f64 },
}

/// How the heading turns while orbiting (MAV_CMD_DO_ORBIT param3,
/// ORBIT_YAW_BEHAVIOUR).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum OrbitYaw {
    /// 0: the nose points at the centre.
    FrontToCenter,
    /// 1: the heading at the start is held.
    HoldInitial,
    /// 2: the heading is not controlled (held here).
    Uncontrolled,
    /// 3: the nose points along the circle.
    FrontTangent,
    /// 4: RC controlled (no RC here: held).
    RcControlled,
}

/// A MAV_CMD_DO_ORBIT in the local frame. `None` parts keep the running
/// orbit's value (or the default: 10 m, 1 m/s, `MC_ORBIT_YAW_MOD`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrbitCommand {
    /// Centre, m (ENU); its z is the orbit's height.
    pub center: Vec3,
    /// Radius, m; positive clockwise seen from above, negative
    /// counter-clockwise (PX4's convention).
    pub radius: Option<f64>,
    /// Tangential speed, m/s; a negative speed reverses the direction.
    pub speed: Option<f64>,
    pub yaw: Option<OrbitYaw>,
}

/// The heading the controller holds: the yaw angle (ENU, rad) and its rate
/// (rad/s). The flight controller flies in the frame turned by `psi` about
/// the vertical ([`super::gate::MotorGate::set_yaw`]); zero is the thesis
/// controller's `psi_ref = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct YawReference {
    pub psi: f64,
    pub rate: f64,
}

/// A command was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Accepted {
    /// False when the vehicle already was in the commanded state (a
    /// duplicate): still ACCEPTED on the wire, so that retransmissions re-ACK.
    pub changed: bool,
}

/// Why a command was refused, in MAV_RESULT terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum RefusalKind {
    /// MAV_RESULT_DENIED (2): not allowed in this state or with these values.
    Denied,
    /// MAV_RESULT_TEMPORARILY_REJECTED (1): may succeed later.
    TemporarilyRejected,
    /// MAV_RESULT_UNSUPPORTED (3).
    Unsupported,
    /// MAV_RESULT_FAILED (4).
    Failed,
}

/// A refused command: the kind for COMMAND_ACK, the reason for STATUSTEXT.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Refusal {
    pub kind: RefusalKind,
    pub reason: String,
}

/// STATUSTEXT severity (MAV_SEVERITY numbering in the comments).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Severity {
    /// MAV_SEVERITY_EMERGENCY (0).
    Emergency,
    /// MAV_SEVERITY_CRITICAL (2).
    Critical,
    /// MAV_SEVERITY_WARNING (4).
    Warning,
    /// MAV_SEVERITY_NOTICE (5).
    Notice,
    /// MAV_SEVERITY_INFO (6).
    Info,
}

/// Which failsafe fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Failsafe {
    DataLinkLost,
    Geofence,
    Crash,
    OffboardLost,
    ManualControlLost,
    /// MAV_CMD_DO_FLIGHTTERMINATION: motors off until a reboot.
    Termination,
}

/// Something the daemon should announce (STATUSTEXT, Rerun text log) or act
/// on (MISSION_ITEM_REACHED, MISSION_CURRENT).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum EventKind {
    ModeChanged {
        from: FlightMode,
        to: FlightMode,
    },
    Armed,
    Disarmed,
    LandedStateChanged(LandedState),
    /// MISSION_ITEM_REACHED(seq).
    ItemReached(u16),
    /// The item being executed changed (send MISSION_CURRENT now).
    CurrentItemChanged(u16),
    MissionFinished,
    Failsafe(Failsafe),
    /// A failsafe condition cleared (link back, back inside the fence).
    Recovered(Failsafe),
    /// A command was refused (the same text as the Refusal's reason).
    Refused,
    /// Anything else worth a line of text.
    Info,
}

/// An event with its text and severity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Sim time, s.
    pub t: f64,
    pub kind: EventKind,
    pub severity: Severity,
    pub text: String,
}

/// What the flight thread applies until the next control instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutopilotOutput {
    /// What the controller tracks (its `rate_ref` is also set).
    pub reference: Reference,
    pub motors: MotorCommand,
    /// Control-rate reference, Hz, and fixed-rate (true) or co-regulated.
    pub rate_ref: (f64, bool),
    /// The heading to hold.
    pub yaw: YawReference,
    /// Events since the last update, oldest first.
    pub events: Vec<Event>,
}

/// MISSION_CURRENT.mission_state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MissionState {
    /// 1: no mission uploaded.
    NoMission,
    /// 2: uploaded, no item reached yet and not executing.
    NotStarted,
    /// 3: executing (MISSION mode, armed).
    Active,
    /// 4: left MISSION mode part-way.
    Paused,
    /// 5: every item done.
    Complete,
}

/// MISSION_CURRENT.mission_mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MissionMode {
    /// 0.
    Unknown,
    /// 1: in MISSION mode.
    InMission,
    /// 2: mission suspended (another mode).
    Suspended,
}

/// What MISSION_CURRENT reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MissionStatus {
    /// Seq of the item being executed (0 without a mission; the last item's
    /// seq once complete).
    pub current_seq: u16,
    /// Number of items (the MAVLink layer sends UINT16_MAX for NoMission).
    pub total: u16,
    pub state: MissionState,
    pub mode: MissionMode,
}
