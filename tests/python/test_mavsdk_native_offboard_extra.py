"""MAVSDK 4.x native scripts for the offboard setpoints `coreg serve` flies
as accelerations: `set_acceleration_ned`, `set_position_velocity_acceleration_ned`,
`set_attitude` (the official offboard_attitude example) and
`set_attitude_rate`, each written as the official examples are and followed
by a check that the vehicle did what the script asked.

The house pattern of test_mavsdk_native.py: each script runs in its own
process (`run`), twice in a row against the same daemon (`run_twice`),
connects as the examples do (`connect`) and records the flight in the
background (`Track`), at real time since the scripts sleep in wall time. The attitude setpoints are flown as the acceleration their thrust
gives (thrust / MPC_THR_HOVER x g along the body up axis, less gravity;
MPC_THR_HOVER is PX4's 0.5), within MPC_ACC_HOR (2 m/s^2 here)."""

import asyncio
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import (  # noqa: E402
    AccelerationNed, Attitude, AttitudeRate, OffboardAsync, PositionNedYaw, VelocityNedYaw)

from test_mavsdk_native import Track, connect, yaw_error  # noqa: E402


def run(script, timeout, *args):
    """test_mavsdk_native.run for this file's scripts: the example process
    is test_mavsdk_native's `_child`, which finds the script among that
    module's names, so it is handed over from this module first."""
    here = str(Path(__file__).resolve().parent)
    name, me = script.__name__, Path(__file__).stem
    code = (f"import sys; sys.path.insert(0, {here!r}); import test_mavsdk_native as t; "
            f"import {me} as m; setattr(t, {name!r}, getattr(m, {name!r})); "
            f"t._child({name!r}, {args!r}, {timeout!r})")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=timeout + 30)
    assert r.returncode == 0, f"{name} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def run_twice(script, timeout, *args):
    """Run the script twice in a row against the same daemon (the second
    run starts from where the first left the vehicle), as
    test_mavsdk_native.run_twice does."""
    for _ in range(2):
        run(script, timeout, *args)


class TrackVelocity(Track):
    """Track, with the NED velocity beside the position."""

    def __init__(self, telemetry):
        super().__init__(telemetry)
        self.vel = []      # (wall, north, east, down) m/s

    async def _ned(self):
        async for pv in self.t.subscribe_position_velocity_ned():
            p, v, now = pv.position, pv.velocity, time.time()
            self.ned.append((now, p.north_m, p.east_m, p.down_m))
            self.vel.append((now, v.north_m_s, v.east_m_s, v.down_m_s))

    def last_vel(self):
        return self.vel[-1][1:]


def never_disarmed(track):
    return all(a for w, a in track.armed if w > track.armed[0][0] + 1.0)


# --------------------------------------------------------- acceleration NED

async def offboard_acceleration_ned(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = TrackVelocity(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(8)
    print("-- Setting initial setpoint")
    await offboard.set_acceleration_ned(AccelerationNed(0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    start = track.last_ned()
    print("-- Accelerate North at 1 m/s^2")
    await offboard.set_acceleration_ned(AccelerationNed(1.0, 0.0, 0.0))
    await asyncio.sleep(3)
    v_north = track.last_vel()
    print("-- Brake at 1 m/s^2")
    await offboard.set_acceleration_ned(AccelerationNed(-1.0, 0.0, 0.0))
    await asyncio.sleep(3)
    v_stopped = track.last_vel()
    moved = [b - a for a, b in zip(start, track.last_ned())]
    print("-- Stopping offboard")
    await offboard.stop()
    await asyncio.sleep(1)
    track.stop()
    # 1 m/s^2 for 3 s: 3 m/s north (less the jerk ramp and the plant's lag),
    # and 4.5 m, then as far again while braking to a stop.
    # Measured: 3.00 m/s, 9.3 m (the bounds leave room for a loaded machine,
    # where the simulation falls a little behind the script's wall clock).
    assert 2.2 < v_north[0] < 3.3, f"north at {v_north[0]:.2f} m/s after 3 s"
    assert abs(v_stopped[0]) < 0.5, f"still at {v_stopped[0]:.2f} m/s after braking"
    assert 6.0 < moved[0] < 10.5, f"moved {moved[0]:.1f} m north"
    assert abs(moved[1]) < 0.5 and abs(moved[2]) < 0.5, f"moved {moved}"
    assert track.max_tilt() < 20.0, f"tilted {track.max_tilt():.0f} deg"
    assert never_disarmed(track), "disarmed in flight"


def test_offboard_acceleration_ned(serve):
    d = serve(81, speed=1.0)
    run_twice(offboard_acceleration_ned, 90, d.api_port)


# ------------------------------------- position, velocity and acceleration NED

async def offboard_position_velocity_acceleration_ned(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = TrackVelocity(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(8)
    here = track.last_ned()
    print("-- Setting initial setpoint")
    await offboard.set_position_velocity_acceleration_ned(
        PositionNedYaw(here[0], here[1], -5.0, 0.0), VelocityNedYaw(0.0, 0.0, 0.0, 0.0),
        AccelerationNed(0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    await asyncio.sleep(4)
    # A swing north and back, 3 m each way at 0.5 rad/s: the setpoint is
    # the trajectory's position, velocity and acceleration at each instant.
    amplitude, omega = 3.0, 0.5
    errors = []
    t0 = time.time()
    while time.time() - t0 < 2 * math.pi / omega:
        t = time.time() - t0
        s, c = math.sin(omega * t), math.cos(omega * t)
        north = here[0] + amplitude * s
        await offboard.set_position_velocity_acceleration_ned(
            PositionNedYaw(north, here[1], -5.0, 0.0),
            VelocityNedYaw(amplitude * omega * c, 0.0, 0.0, 0.0),
            AccelerationNed(-amplitude * omega * omega * s, 0.0, 0.0))
        await asyncio.sleep(0.05)
        n, e, d = track.last_ned()
        if t > 2.0:
            errors.append(math.dist((n, e, d), (north, here[1], -5.0)))
    reach = max(n for w, n, _, _ in track.ned if w > t0) - here[0]
    print("-- Stopping offboard")
    await offboard.stop()
    track.stop()
    worst = max(errors)
    rms = math.sqrt(sum(x * x for x in errors) / len(errors))
    print(f"tracking error: rms {rms:.2f} m, worst {worst:.2f} m")
    # Measured: rms 0.05 m, worst 0.10 m; 0.09 / 0.16 m with the acceleration
    # left out, 0.13 / 0.22 m with its sign turned, 0.5 / 0.9 m when the
    # reference point trails the setpoint instead of moving with it.
    assert rms < 0.1 and worst < 0.2, f"tracking error rms {rms:.2f} m, worst {worst:.2f} m"
    assert reach > 2.5, f"reached only {reach:.1f} m north"
    assert never_disarmed(track), "disarmed in flight"


def test_offboard_position_velocity_acceleration_ned(serve):
    d = serve(82, speed=1.0)
    run_twice(offboard_position_velocity_acceleration_ned, 90, d.api_port)


# -------------------------------------------------------------------- attitude

async def offboard_attitude(port):
    """The official offboard_attitude.py, then a turn to face east."""
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = TrackVelocity(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Setting initial setpoint")
    await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
    print("-- Starting offboard")
    await offboard.start()
    print("-- Go up at 70% thrust")
    await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.7))
    await asyncio.sleep(2)
    up = track.max_up()
    e0 = track.last_vel()[1]
    print("-- Roll 30 at 60% thrust")
    await offboard.set_attitude(Attitude(30.0, 0.0, 0.0, 0.6))
    await asyncio.sleep(2)
    e_right = track.last_vel()[1]
    print("-- Roll -30 at 60% thrust")
    await offboard.set_attitude(Attitude(-30.0, 0.0, 0.0, 0.6))
    await asyncio.sleep(2)
    e_left = track.last_vel()[1]
    print("-- Hover at 60% thrust")
    await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.6))
    await asyncio.sleep(2)
    print("-- Turn to face East at hover thrust")
    await offboard.set_attitude(Attitude(0.0, 0.0, 90.0, 0.5))
    await asyncio.sleep(3)
    yaw_east = track.last_yaw()
    print("-- Stopping offboard")
    await offboard.stop()
    await asyncio.sleep(1)
    track.stop()
    # 70 % thrust is 1.4 g of specific thrust: it lifts off and climbs.
    assert up > 1.5, f"climbed only {up:.1f} m in 2 s at 70 % thrust"
    # Facing north, a right roll accelerates east (up to MPC_ACC_HOR, 2 m/s^2
    # here), a left roll west.
    assert e_right - e0 > 2.0, f"east speed {e0:.2f} -> {e_right:.2f} m/s rolled right"
    assert e_left - e_right < -2.0, f"east speed {e_right:.2f} -> {e_left:.2f} m/s rolled left"
    assert yaw_error(yaw_east, 90.0) < 10.0, yaw_east
    assert track.max_tilt() < 35.0, f"tilted {track.max_tilt():.0f} deg"
    assert never_disarmed(track), "disarmed in flight"


def test_offboard_attitude(serve):
    d = serve(83, speed=1.0)
    run_twice(offboard_attitude, 90, d.api_port)


# --------------------------------------------------------------- attitude rate

async def offboard_attitude_rate(port):
    mavsdk, drone, telemetry = await connect(port)
    action = ActionAsync(drone)
    offboard = OffboardAsync(drone)
    track = TrackVelocity(telemetry).start()
    print("-- Arming")
    await action.arm()
    print("-- Taking off")
    await action.takeoff()
    await asyncio.sleep(8)
    print("-- Setting initial setpoint")
    await offboard.set_attitude_rate(AttitudeRate(0.0, 0.0, 0.0, 0.5))
    print("-- Starting offboard")
    await offboard.start()
    yaw0, down0 = track.last_yaw(), track.last_ned()[2]
    print("-- Turn clock-wise at 30 deg/s, hover thrust")
    await offboard.set_attitude_rate(AttitudeRate(0.0, 0.0, 30.0, 0.5))
    await asyncio.sleep(3)
    yaw1 = track.last_yaw()
    print("-- Hold the attitude")
    await offboard.set_attitude_rate(AttitudeRate(0.0, 0.0, 0.0, 0.5))
    await asyncio.sleep(1)
    sank = track.last_ned()[2] - down0
    print("-- Stopping offboard")
    await offboard.stop()
    await asyncio.sleep(1)
    track.stop()
    # 30 deg/s clockwise for 3 s: 90 deg more.
    assert yaw_error(yaw1, yaw0 + 90.0) < 15.0, (yaw0, yaw1)
    assert abs(sank) < 1.0, f"height changed {-sank:.2f} m at hover thrust"
    assert track.max_tilt() < 20.0, f"tilted {track.max_tilt():.0f} deg"
    assert never_disarmed(track), "disarmed in flight"


def test_offboard_attitude_rate(serve):
    d = serve(84, speed=1.0)
    run_twice(offboard_attitude_rate, 60, d.api_port)
