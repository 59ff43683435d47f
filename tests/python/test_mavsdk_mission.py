"""MAVSDK-Python (gRPC API, mavsdk-grpc 4.0.5 with its bundled mavsdk_server)
against `coreg serve`, written as a PX4 SITL mission script would be:
connect on udpin, wait for health, upload, arm, start, wait for the mission
to finish, set a parameter, land / return to launch."""

import asyncio
import os

import pytest

mavsdk = pytest.importorskip("mavsdk_grpc")
from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.mission import MissionItem, MissionPlan  # noqa: E402

HOME = (47.397742, 8.545594)


def item(lat, lon, alt):
    return MissionItem(lat, lon, alt, 2.0, True, float("nan"), float("nan"),
                       MissionItem.CameraAction.NONE, float("nan"), float("nan"),
                       1.0, float("nan"), float("nan"), MissionItem.VehicleAction.NONE)


async def fly(port: int, grpc_port: int):
    drone = System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{port}")
    async for state in drone.core.connection_state():
        if state.is_connected:
            break
    # "Health all OK" as MAVSDK computes it (`telemetry_impl.cpp`), plus armable.
    async for h in drone.telemetry.health():
        if all([h.is_gyrometer_calibration_ok, h.is_accelerometer_calibration_ok,
                h.is_magnetometer_calibration_ok, h.is_local_position_ok,
                h.is_global_position_ok, h.is_home_position_ok, h.is_armable]):
            break
    assert await drone.telemetry.health_all_ok().__anext__()
    await drone.param.set_param_float("MIS_TAKEOFF_ALT", 3.0)
    assert await drone.param.get_param_float("MIS_TAKEOFF_ALT") == 3.0
    # PX4's RTL altitude is 60 m; this flight returns at 5 m, and checks an
    # INT32 parameter the way MAVSDK types it.
    await drone.param.set_param_float("RTL_RETURN_ALT", 5.0)
    await drone.param.set_param_int("NAV_DLL_ACT", 0)
    assert await drone.param.get_param_int("NAV_DLL_ACT") == 0
    d = 4e-5
    plan = MissionPlan([
        item(HOME[0] + d, HOME[1], 3.0),
        item(HOME[0] + d, HOME[1] + d, 3.0),
        item(HOME[0], HOME[1] + d, 3.0),
    ])
    await drone.mission.set_return_to_launch_after_mission(False)
    await drone.mission.upload_mission(plan)
    await drone.action.arm()
    await drone.mission.start_mission()
    async for p in drone.mission.mission_progress():
        if p.current == p.total and p.total == 3:
            break
    assert await drone.mission.is_mission_finished()
    await drone.action.return_to_launch()
    async for in_air in drone.telemetry.in_air():
        if not in_air:
            break
    async for armed in drone.telemetry.armed():
        if not armed:
            break
    async for pos in drone.telemetry.position():
        assert pos.relative_altitude_m < 0.5
        break
    # Take off and land with the action plugin.
    await drone.action.arm()
    await drone.action.takeoff()
    async for pos in drone.telemetry.position():
        if pos.relative_altitude_m > 2.5:
            break
    await drone.action.land()
    async for in_air in drone.telemetry.in_air():
        if not in_air:
            break
    drone._stop_mavsdk_server()


@pytest.mark.parametrize("signed", [False, True])
def test_mavsdk_mission_rtl_takeoff_land(serve, tmp_path, signed):
    """With --signing-key the API link signs its output and accepts MAVSDK's
    unsigned input (MAVSDK cannot sign; it does not check signatures)."""
    extra = []
    if signed:
        (tmp_path / "key").write_bytes(bytes(range(32)))
        extra = ["--signing-key", str(tmp_path / "key")]
    instance = 22 if signed else 21
    speed = float(os.environ.get("COREG_MAVSDK_SPEED", "4.0"))
    d = serve(instance, speed=speed, extra=extra)
    asyncio.run(asyncio.wait_for(fly(d.api_port, 50071 + instance), timeout=150))
