"""MAVSDK 4.x, the native binding (`pip install mavsdk`), against `coreg
serve`: the official examples (takeoff_and_land, goto, orbit, offboard
velocity NED / position NED / velocity body, mission, geofence, params,
telemetry) written as a user writes them with the 4.x asyncio API, each
followed by a check that the vehicle did what the example asked.

Every script runs on the API link (udpin on 14540 + instance) at real time
(`--speed 1`) unless it only waits on events, since the examples sleep in
wall time. Each script runs twice in a row against the same daemon, as a
user re-runs an example: the second run finds the vehicle as the first
left it (in the air, in the mode it ended in, with the mission, fence and
parameters it set). Tests of features that `coreg serve` does not have yet
are marked xfail(strict): they flip to a failure (and must be unmarked) as
soon as the feature lands."""

import asyncio
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync, OrbitYawBehavior  # noqa: E402
from mavsdk.asyncio.plugins.geofence import (  # noqa: E402
    FenceType, GeofenceAsync, GeofenceData, Point, Polygon)
from mavsdk.asyncio.plugins.info import InfoAsync  # noqa: E402
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import (  # noqa: E402
    MissionAsync, MissionItem, MissionPlan)
from mavsdk.asyncio.plugins.offboard import (  # noqa: E402
    OffboardAsync, PositionNedYaw, VelocityBodyYawspeed, VelocityNedYaw)
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402


async def connect(port: int):
    """Connect and wait for a global position estimate, as every official
    example does."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    mavsdk = Mavsdk(config)
    await mavsdk.add_any_connection(f"udpin://0.0.0.0:{port}")
    drone = await mavsdk.first_autopilot(15.0)
    assert drone is not None, "no autopilot discovered"
    telemetry = TelemetryAsync(drone)
    print("Waiting for drone to have a global position estimate...")
    async for health in telemetry.subscribe_health():
        if health.is_global_position_ok and health.is_home_position_ok:
            print("-- Global position estimate OK")
            break
    return mavsdk, drone, telemetry


class Track:
    """Samples position, attitude and flight state in the background so the
    checks can look at what happened while the example ran."""

    def __init__(self, telemetry):
        self.t = telemetry
        self.ned = []      # (wall, north, east, down)
        self.att = []      # (wall, roll, pitch, yaw) deg
        self.armed = []    # (wall, bool)
        self.tasks = []

    async def _ned(self):
        async for pv in self.t.subscribe_position_velocity_ned():
            p = pv.position
            self.ned.append((time.time(), p.north_m, p.east_m, p.down_m))

    async def _att(self):
        async for a in self.t.subscribe_attitude_euler():
            self.att.append((time.time(), a.roll_deg, a.pitch_deg, a.yaw_deg))

    async def _armed(self):
        async for a in self.t.subscribe_armed():
            self.armed.append((time.time(), a))

    def start(self):
        self.tasks = [asyncio.ensure_future(f()) for f in (self._ned, self._att, self._armed)]
        return self

    def stop(self):
        for t in self.tasks:
            t.cancel()

    def max_tilt(self):
        return max((max(abs(r), abs(p)) for _, r, p, _ in self.att), default=0.0)

    def last_ned(self):
        return self.ned[-1][1:]

    def last_yaw(self):
        return self.att[-1][3]

    async def yaw(self):
        """The latest yaw, deg, once the first attitude has arrived."""
        while not self.att:
            await asyncio.sleep(0.05)
        return self.last_yaw()

    def max_up(self):
        return max((-d for _, _, _, d in self.ned), default=0.0)


def yaw_error(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


def run(script, timeout, *args):
    """Run the example `script(*args)` in its own Python process, as a user
    runs an example: libmavsdk aborts the process if its Mavsdk instance is
    collected before a System it handed out, which a failing test's
    traceback can cause, so one example cannot take the test session down."""
    here = str(Path(__file__).resolve().parent)
    code = (f"import sys; sys.path.insert(0, {here!r}); import test_mavsdk_native as t; "
            f"t._child({script.__name__!r}, {args!r}, {timeout!r})")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=timeout + 30)
    assert r.returncode == 0, f"{script.__name__} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def run_twice(script, timeout, *args):
    """Run the example twice in a row against the same daemon."""
    for _ in range(2):
        run(script, timeout, *args)


def _child(name, args, timeout):
    """The example process: run, print any failure, and leave without
    running libmavsdk's destructors (os._exit)."""
    import traceback

    try:
        asyncio.run(asyncio.wait_for(globals()[name](*args), timeout=timeout))
        code = 0
    except BaseException:
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


# ------------------------------------------------------------ takeoff_and_land

async def takeoff_and_land(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    track = Track(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(10)
    up = track.max_up()
    print("-- Landing")
    await action.land()
    async for in_air in telemetry.subscribe_in_air():
        if not in_air:
            break
    async for armed in telemetry.subscribe_armed():
        if not armed:
            break
    track.stop()
    assert up > 2.0, f"climbed only {up:.1f} m"
    assert -track.last_ned()[2] < 0.5


def test_takeoff_and_land(serve):
    d = serve(41, speed=2.0)
    run_twice(takeoff_and_land, 120, d.api_port)


# ------------------------------------------------------------------------ goto

async def goto(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(1)
    print("Fetching amsl altitude at home location....")
    async for terrain_info in telemetry.subscribe_home():
        absolute_altitude = terrain_info.absolute_altitude_m
        break
    # To fly drone 20m above the ground plane
    flying_alt = absolute_altitude + 20.0
    # goto_location() takes Absolute MSL altitude
    await action.goto_location(47.397606, 8.543060, flying_alt, 0)
    end = time.time() + 60
    async for p in telemetry.subscribe_position():
        dn = (p.latitude_deg - 47.397606) * 111_195.0
        de = (p.longitude_deg - 8.543060) * 111_195.0 * math.cos(math.radians(47.3976))
        if math.hypot(dn, de) < 2.0 and abs(p.absolute_altitude_m - flying_alt) < 1.5:
            break
        assert time.time() < end, f"not at the goto target: {dn:.1f} m N, {de:.1f} m E"


def test_goto(serve):
    d = serve(42, speed=4.0)
    run_twice(goto, 120, d.api_port)


# ----------------------------------------------------------------------- orbit

async def orbit(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    track = Track(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(10)
    position = await telemetry.position()
    orbit_height = position.absolute_altitude_m + 10
    yaw_behavior = OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER
    print("Do orbit at 10m height from the ground")
    await action.do_orbit(radius_m=10, velocity_ms=2, yaw_behavior=yaw_behavior,
                          latitude_deg=47.398036222362471, longitude_deg=8.5450146439425509,
                          absolute_altitude_m=orbit_height)
    await asyncio.sleep(30)
    track.stop()
    # The centre is ~33 m north and ~43 m west of home: the vehicle circles it at 10 m.
    cn, ce = (47.398036222362471 - 47.397742) * 111_195.0, \
        (8.5450146439425509 - 8.545594) * 111_195.0 * math.cos(math.radians(47.3977))
    late = [(n, e) for w, n, e, _ in track.ned if w > track.ned[-1][0] - 10]
    radii = [math.hypot(n - cn, e - ce) for n, e in late]
    assert radii and all(7.0 < r < 13.0 for r in radii), radii[:5]


def test_orbit(serve):
    d = serve(43, speed=2.0)
    run_twice(orbit, 120, d.api_port)


# -------------------------------------------------------------------- offboard

async def offboard_velocity_ned(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = Track(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Setting initial setpoint")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    print("-- Go up 2 m/s")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -2.0, 0.0))
    await asyncio.sleep(4)
    up = track.max_up()
    print("-- Go North 2 m/s, turn to face East")
    await offboard.set_velocity_ned(VelocityNedYaw(2.0, 0.0, 0.0, 90.0))
    await asyncio.sleep(4)
    yaw_east = track.last_yaw()
    print("-- Go South 2 m/s, turn to face West")
    await offboard.set_velocity_ned(VelocityNedYaw(-2.0, 0.0, 0.0, 270.0))
    await asyncio.sleep(4)
    print("-- Go West 2 m/s, turn to face East")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, -2.0, 0.0, 90.0))
    await asyncio.sleep(4)
    print("-- Go East 2 m/s")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 2.0, 0.0, 90.0))
    await asyncio.sleep(4)
    print("-- Turn to face South")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 180.0))
    await asyncio.sleep(2)
    yaw_south = track.last_yaw()
    print("-- Go down 1 m/s, turn to face North")
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 1.0, 0.0))
    await asyncio.sleep(4)
    print("-- Stopping offboard")
    await offboard.stop()
    track.stop()
    assert up > 5.0, f"climbed only {up:.1f} m in 4 s at 2 m/s"
    assert track.max_tilt() < 35.0, f"tilted {track.max_tilt():.0f} deg"
    assert yaw_error(yaw_east, 90.0) < 10.0, yaw_east
    assert yaw_error(yaw_south, 180.0) < 10.0, yaw_south
    assert all(a for w, a in track.armed if w > track.armed[0][0] + 1.0), "disarmed in flight"


def test_offboard_velocity_ned_from_the_ground(serve):
    d = serve(44, speed=1.0)
    run_twice(offboard_velocity_ned, 120, d.api_port)


async def offboard_position_ned(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = Track(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Setting initial setpoint")
    await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    print("-- Go 0m North, 0m East, -5m Down within local coordinate system")
    await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
    await asyncio.sleep(10)
    p1 = track.last_ned()
    print("-- Go 5m North, 0m East, -5m Down within local coordinate system, turn to face East")
    await offboard.set_position_ned(PositionNedYaw(5.0, 0.0, -5.0, 90.0))
    await asyncio.sleep(10)
    p2, yaw2 = track.last_ned(), track.last_yaw()
    print("-- Go 5m North, 10m East, -5m Down within local coordinate system")
    await offboard.set_position_ned(PositionNedYaw(5.0, 10.0, -5.0, 90.0))
    await asyncio.sleep(15)
    p3 = track.last_ned()
    print("-- Go 0m North, 10m East, 0m Down within local coordinate system, turn to face South")
    await offboard.set_position_ned(PositionNedYaw(0.0, 10.0, 0.0, 180.0))
    await asyncio.sleep(10)
    yaw4 = track.last_yaw()
    print("-- Stopping offboard")
    await offboard.stop()
    track.stop()

    def near(p, q):
        return math.dist(p, q) < 1.0

    assert near(p1, (0, 0, -5)), p1
    assert near(p2, (5, 0, -5)), p2
    assert near(p3, (5, 10, -5)), p3
    assert yaw_error(yaw2, 90.0) < 5.0, yaw2
    assert yaw_error(yaw4, 180.0) < 5.0, yaw4


def test_offboard_position_ned_with_yaw(serve):
    d = serve(45, speed=1.0)
    run_twice(offboard_position_ned, 120, d.api_port)


async def offboard_velocity_body(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = Track(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Setting initial setpoint")
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    yaw0 = await track.yaw()
    print("-- Turn clock-wise and climb")
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, -1.0, 60.0))
    await asyncio.sleep(5)
    yaw1 = track.last_yaw()
    print("-- Turn back anti-clockwise")
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, -60.0))
    await asyncio.sleep(5)
    print("-- Wait for a bit")
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(2)
    print("-- Fly a circle")
    start = track.last_ned()
    await offboard.set_velocity_body(VelocityBodyYawspeed(5.0, 0.0, 0.0, 30.0))
    await asyncio.sleep(15)
    spread = max(math.dist(start[:2], (n, e)) for _, n, e, _ in track.ned[-300:])
    print("-- Wait for a bit")
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(5)
    print("-- Stopping offboard")
    await offboard.stop()
    track.stop()
    # The climb is read at the end: nothing after it asks a vertical speed,
    # and samples still queued in a loaded client (it handles 50 Hz
    # telemetry in Python) have arrived by then.
    up = track.max_up()
    assert up > 3.0, f"climbed only {up:.1f} m in 5 s at 1 m/s"
    # 60 deg/s for 5 s is 300 deg clockwise, i.e. -60 deg, from the heading
    # it started with (north at boot; a second run starts where the first
    # left it).
    assert yaw_error(yaw1, yaw0 + 300.0) < 30.0, (yaw0, yaw1)
    # A 5 m/s circle at 30 deg/s has a radius of ~9.5 m: it leaves the start by ~19 m.
    assert spread > 10.0, f"circle spread only {spread:.1f} m"
    assert track.max_tilt() < 35.0


def test_offboard_velocity_body(serve):
    d = serve(46, speed=1.0)
    run_twice(offboard_velocity_body, 120, d.api_port)


# --------------------------------------------------------------------- mission

def nan():
    return float("nan")


async def mission_example(port):
    """The official mission.py: three waypoints at 25 m, 10 m/s, RTL after."""
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    mission = MissionAsync(drone)
    mission_items = []
    for lat, lon in [(47.398039859999997, 8.5455725400000002),
                     (47.398036222362471, 8.5450146439425509),
                     (47.397825620791885, 8.5450092830163271)]:
        mission_items.append(MissionItem(lat, lon, 25, 10, True, nan(), nan(),
                                         MissionItem.CameraAction.NONE, nan(), nan(),
                                         nan(), nan(), nan(), MissionItem.VehicleAction.NONE))
    mission_plan = MissionPlan(mission_items)
    await mission.set_return_to_launch_after_mission(True)
    print("-- Uploading mission")
    await mission.upload_mission(mission_plan)
    print("-- Arming")
    await action.arm()
    print("-- Starting mission")
    await mission.start_mission()
    was_in_air = False
    async for is_in_air in telemetry.subscribe_in_air():
        if is_in_air:
            was_in_air = True
        if was_in_air and not is_in_air:
            break
    progress = await mission.mission_progress()
    assert progress.current == progress.total == 3, (progress.current, progress.total)


def test_official_mission_example(serve):
    d = serve(47, speed=4.0)
    run_twice(mission_example, 180, d.api_port)


async def mission_camera_gimbal(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    mission = MissionAsync(drone)
    C = MissionItem.CameraAction
    items = [
        MissionItem(47.397942, 8.545594, 10, 5, True, -45.0, 0.0, C.TAKE_PHOTO,
                    nan(), nan(), 1.0, nan(), nan(), MissionItem.VehicleAction.NONE),
        MissionItem(47.397942, 8.545894, 10, 5, False, -90.0, 30.0, C.START_VIDEO,
                    2.0, nan(), 1.0, nan(), nan(), MissionItem.VehicleAction.NONE),
        MissionItem(47.397742, 8.545894, 10, 5, True, 0.0, 0.0, C.STOP_VIDEO,
                    nan(), nan(), 1.0, nan(), nan(), MissionItem.VehicleAction.NONE),
    ]
    await mission.set_return_to_launch_after_mission(False)
    await mission.upload_mission(MissionPlan(items))
    back = await mission.download_mission()
    got = [(i.camera_action, round(i.gimbal_pitch_deg)) for i in back.mission_items]
    assert got == [(C.TAKE_PHOTO, -45), (C.START_VIDEO, -90), (C.STOP_VIDEO, 0)], got
    await action.arm()
    await mission.start_mission()
    end = time.time() + 60
    while not await mission.is_mission_finished():
        assert time.time() < end, "mission not finished"
        await asyncio.sleep(0.5)


def test_mission_with_camera_and_gimbal(serve):
    d = serve(48, speed=4.0)
    run_twice(mission_camera_gimbal, 150, d.api_port)


# -------------------------------------------------------------------- geofence

async def geofence(port):
    """The official geofence.py: an inclusion square around home."""
    mavsdk, drone, telemetry = await connect(port)
    fence = GeofenceAsync(drone)
    print("Fetching home location coordinates...")
    async for terrain_info in telemetry.subscribe_home():
        latitude = terrain_info.latitude_deg
        longitude = terrain_info.longitude_deg
        break
    await asyncio.sleep(1)
    p1 = Point(latitude - 0.0001, longitude - 0.0001)
    p2 = Point(latitude + 0.0001, longitude - 0.0001)
    p3 = Point(latitude + 0.0001, longitude + 0.0001)
    p4 = Point(latitude - 0.0001, longitude + 0.0001)
    polygon = Polygon([p1, p2, p3, p4], FenceType.INCLUSION)
    geofence_data = GeofenceData(polygons=[polygon], circles=[])
    print("Uploading geofence...")
    await fence.upload_geofence(geofence_data)
    print("Geofence uploaded!")
    back = await fence.download_geofence()
    assert len(back.polygons) == 1 and len(back.polygons[0].points) == 4


def test_geofence_upload(serve):
    d = serve(49, speed=4.0)
    run_twice(geofence, 60, d.api_port)


# ------------------------------------------------------------------ parameters

async def params_int(port, sysid, nav_dll_act):
    mavsdk, drone, telemetry = await connect(port)
    param = ParamAsync(drone)
    assert await param.get_param_int("MAV_SYS_ID") == sysid
    assert await param.get_param_int("NAV_DLL_ACT") == nav_dll_act
    await param.set_param_int("NAV_DLL_ACT", 2)
    assert await param.get_param_int("NAV_DLL_ACT") == 2
    all_params = await param.get_all_params()
    assert any(p.name == "NAV_RCL_ACT" for p in all_params.int_params)


def test_params_int(serve):
    d = serve(50, speed=4.0)
    # PX4's default first; the second run finds the value the first set.
    run(params_int, 60, d.api_port, d.sysid, 0)
    run(params_int, 60, d.api_port, d.sysid, 2)


async def params_float(port):
    mavsdk, drone, telemetry = await connect(port)
    param = ParamAsync(drone)
    assert 0.0 < await param.get_param_float("MPC_XY_CRUISE") <= 20.0
    await param.set_param_float("MPC_XY_CRUISE", 7.5)
    assert abs(await param.get_param_float("MPC_XY_CRUISE") - 7.5) < 1e-6
    all_params = await param.get_all_params()
    assert any(p.name == "CPS_RATE_REF" for p in all_params.float_params)


def test_params_float(serve):
    d = serve(51, speed=4.0)
    run_twice(params_float, 60, d.api_port)


# ------------------------------------------------------------------- telemetry

async def first_of(gen, timeout=5.0):
    async def one():
        async for x in gen:
            return x
    return await asyncio.wait_for(one(), timeout)


async def telemetry_streams(port):
    mavsdk, drone, telemetry = await connect(port)
    await telemetry.set_rate_odometry(20.0)
    odom = await first_of(telemetry.subscribe_odometry())
    assert odom.time_usec > 0
    assert all(math.isfinite(v) for v in (odom.position_body.x_m, odom.q.w))
    imu = await first_of(telemetry.subscribe_imu())
    # At rest the accelerometer reads -g on the body z axis (FRD).
    assert abs(imu.acceleration_frd.down_m_s2 + 9.81) < 0.2, imu.acceleration_frd.down_m_s2
    epoch_us = await first_of(telemetry.subscribe_unix_epoch_time())
    assert abs(epoch_us / 1e6 - time.time()) < 5.0, epoch_us


def test_telemetry_odometry_imu_unix_epoch_time(serve):
    d = serve(52, speed=1.0)
    run_twice(telemetry_streams, 60, d.api_port)


async def autopilot_version(port):
    mavsdk, drone, telemetry = await connect(port)
    info = InfoAsync(drone)
    v = await info.get_version()
    # QGC refuses PX4 older than 1.4.1; MAVSDK reads the same field.
    assert (v.flight_sw_major, v.flight_sw_minor) >= (1, 14), (v.flight_sw_major,
                                                               v.flight_sw_minor)
    ident = await info.get_identification()
    assert ident.legacy_uid != 0 or ident.hardware_uid.strip("0"), (ident.legacy_uid,
                                                                    ident.hardware_uid)


def test_info_version_and_identification(serve):
    d = serve(53, speed=4.0)
    run_twice(autopilot_version, 60, d.api_port)


# -------------------------------------------------------------- manual_control

# The official example's test set: [roll, pitch, throttle, yaw].
MANUAL_INPUTS = [
    [0, 0, 0.5, 0], [-1, 0, 0.5, 0], [1, 0, 0.5, 0], [0, -1, 0.5, 0], [0, 1, 0.5, 0],
    [0, 0, 0.5, -1], [0, 0, 0.5, 1], [0, 0, 1, 0], [0, 0, 0, 0],
]


async def manual_control(port):
    import random

    random.seed(7)
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    manual = ManualControlAsync(drone)
    track = Track(telemetry).start()
    modes = []

    async def _modes():
        async for m in telemetry.subscribe_flight_mode():
            modes.append(m)
    mode_task = asyncio.ensure_future(_modes())
    await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(5)
    await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    print("-- Starting manual control")
    await manual.start_position_control()
    # The example's loop, for 10 s: a random input of the set every 0.1 s.
    end = time.time() + 10
    while time.time() < end:
        roll, pitch, throttle, yaw = (float(v) for v in random.choice(MANUAL_INPUTS))
        await manual.set_manual_control_input(roll, pitch, throttle, yaw)
        await asyncio.sleep(0.1)
    in_position = modes[-1]
    # Then full forward stick for 3 s and centred for 3 s. Forward is the
    # heading it has then (north at boot; a second run starts with the
    # heading the first left).
    p0, heading = track.last_ned(), math.radians(track.last_yaw())
    for _ in range(30):
        await manual.set_manual_control_input(1.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    p1 = track.last_ned()
    moved_forward = (p1[0] - p0[0]) * math.cos(heading) + (p1[1] - p0[1]) * math.sin(heading)
    # Centred: it brakes at MPC_ACC_HOR (from about 5 m/s), then holds.
    for _ in range(50):
        await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    held = track.last_ned()
    for _ in range(10):
        await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    drift = math.dist(held[:2], track.last_ned()[:2])
    print("-- Altitude control")
    await manual.start_altitude_control()
    for _ in range(10):
        await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    in_altitude = modes[-1]
    # Sticks stop: NAV_RCL_ACT 2 (PX4's default) returns to launch.
    await asyncio.sleep(2)
    after_loss = modes[-1]
    mode_task.cancel()
    track.stop()
    assert in_position == FlightMode.POSCTL, in_position
    assert in_altitude == FlightMode.ALTCTL, in_altitude
    assert after_loss == FlightMode.RETURN_TO_LAUNCH, after_loss
    assert moved_forward > 3.0, f"full forward stick for 3 s moved {moved_forward:.1f} m forward"
    assert drift < 0.5, f"centred sticks drifted {drift:.2f} m in 1 s"
    assert track.max_tilt() < 35.0, f"tilted {track.max_tilt():.0f} deg"
    assert all(a for w, a in track.armed if w > track.armed[0][0] + 1.0), "disarmed in flight"


def test_manual_control_position_and_altitude(serve):
    d = serve(54, speed=1.0)
    run_twice(manual_control, 90, d.api_port)
