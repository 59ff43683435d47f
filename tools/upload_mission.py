#!/usr/bin/env python3
"""Upload a mission (.plan, .waypoints or local .toml) to `coreg serve` (or
any PX4-flavoured vehicle) with pymavlink, answering MISSION_REQUEST with
MISSION_ITEM (the classic loop) and MISSION_REQUEST_INT with MISSION_ITEM_INT;
optionally arm and start it.

    python3 tools/upload_mission.py missions/square.plan --start
"""

import argparse
import os
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pymavlink import mavutil  # noqa: E402

import mission_files  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mission")
    ap.add_argument("--connect", default="udpin:0.0.0.0:14550")
    ap.add_argument("--start", action="store_true", help="arm and start the mission, wait until it completes")
    ap.add_argument("--timeout", type=float, default=300.0)
    a = ap.parse_args()
    items = mission_files.load(a.mission)
    m = mavutil.mavlink_connection(a.connect, source_system=255)
    if m.wait_heartbeat(timeout=10) is None:
        sys.exit("no heartbeat from the vehicle")
    print(f"vehicle {m.target_system}, mode {m.flightmode}; uploading {len(items)} items")
    m.mav.mission_count_send(m.target_system, 0, len(items))
    end = time.time() + 30
    while time.time() < end:
        msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type != 0:
                sys.exit(f"upload failed: MAV_MISSION_RESULT {msg.type}")
            print("upload accepted")
            break
        it = items[msg.seq]
        if msg.get_type() == "MISSION_REQUEST":
            m.mav.mission_item_send(m.target_system, 0, msg.seq, it["frame"], it["command"], 0, 1,
                                    *it["params"], it["lat"], it["lon"], it["alt"])
        else:
            frame = {0: 5, 3: 6}.get(it["frame"], it["frame"])
            m.mav.mission_item_int_send(m.target_system, 0, msg.seq, frame, it["command"], 0, 1,
                                        *it["params"], int(round(it["lat"] * 1e7)),
                                        int(round(it["lon"] * 1e7)), it["alt"])
    else:
        sys.exit("upload timed out")
    if not a.start:
        return
    m.arducopter_arm()
    m.motors_armed_wait()
    m.mav.command_long_send(m.target_system, 0, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    end = time.time() + a.timeout
    reported = set()  # the vehicle repeats the last reached item at 1 Hz, as PX4 does
    while time.time() < end:
        msg = m.recv_match(type=["MISSION_ITEM_REACHED", "MISSION_CURRENT", "STATUSTEXT"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ITEM_REACHED":
            if msg.seq not in reported:
                reported.add(msg.seq)
                print(f"reached item {msg.seq}")
        elif msg.get_type() == "STATUSTEXT":
            print(f"vehicle: {msg.text}")
        elif msg.mission_state == 5:
            print("mission complete")
            return
    sys.exit("mission did not complete in time")


if __name__ == "__main__":
    main()
