#!/usr/bin/env python3
"""Fly a mission (.plan, .waypoints or local .toml) with MAVSDK-Python (the
gRPC API: `mavsdk-grpc` 4.0.5, imported as `mavsdk_grpc`; with `mavsdk<4`
change the import) the way a PX4 SITL script does: connect, wait for
health, upload, arm, start, wait until finished, return to launch.

    python3 tools/fly_mission_mavsdk.py missions/square.plan
"""

import argparse
import asyncio
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.mission import MissionItem, MissionPlan  # noqa: E402

import mission_files  # noqa: E402


def to_items(items):
    out = []
    for it in items:
        if it["command"] != mission_files.NAV_WAYPOINT:
            continue  # MAVSDK's Mission plugin plans take-off itself
        out.append(MissionItem(it["lat"], it["lon"], it["alt"], float("nan"), False,
                               float("nan"), float("nan"), MissionItem.CameraAction.NONE,
                               float("nan"), float("nan"), it["params"][1] or float("nan"),
                               float("nan"), float("nan"), MissionItem.VehicleAction.NONE))
    return out


async def run(path, address):
    drone = System()
    await drone.connect(system_address=address)
    async for s in drone.core.connection_state():
        if s.is_connected:
            break
    print("connected; waiting for health")
    async for h in drone.telemetry.health():
        if h.is_global_position_ok and h.is_home_position_ok:
            break
    await drone.mission.set_return_to_launch_after_mission(False)
    await drone.mission.upload_mission(MissionPlan(to_items(mission_files.load(path))))
    print("uploaded; arming")
    await drone.action.arm()
    await drone.mission.start_mission()
    async for p in drone.mission.mission_progress():
        print(f"mission progress {p.current}/{p.total}")
        if p.current == p.total:
            break
    print("finished; returning to launch")
    await drone.action.return_to_launch()
    async for in_air in drone.telemetry.in_air():
        if not in_air:
            break
    print("landed")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mission")
    ap.add_argument("--connect", default="udpin://0.0.0.0:14540")
    a = ap.parse_args()
    asyncio.run(run(a.mission, a.connect))


if __name__ == "__main__":
    main()
