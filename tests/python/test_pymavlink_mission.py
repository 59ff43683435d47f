"""pymavlink 2.4.50 against `coreg serve`, the way classic ground scripts use
it: udpin on the GCS port, param list/set/read, mission upload with the float
MISSION_ITEM loop and with the INT loop, download, arm, MISSION_START,
waypoints reached, land (auto-disarm)."""

import math
import os
import struct
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

HOME = (47.397742, 8.545594)


def connect(d):
    m = mavutil.mavlink_connection(f"udpin:0.0.0.0:{d.gcs_port}", source_system=255)
    hb = m.wait_heartbeat(timeout=10)
    assert hb is not None, "no heartbeat"
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    assert m.target_system == d.sysid
    return m


def offset(north, east):
    lat = HOME[0] + math.degrees(north / 6378137.0)
    lon = HOME[1] + math.degrees(east / (6378137.0 * math.cos(math.radians(HOME[0]))))
    return lat, lon


def wait(m, types, cond=lambda x: True, timeout=20.0):
    end = time.time() + timeout
    while time.time() < end:
        x = m.recv_match(type=types, blocking=True, timeout=0.5)
        if x is not None and cond(x):
            return x
    raise AssertionError(f"timed out waiting for {types}")


def upload_float(m, wps):
    m.mav.mission_count_send(m.target_system, 0, len(wps))
    for _ in wps:
        req = wait(m, ["MISSION_REQUEST"], timeout=5)
        lat, lon, alt = wps[req.seq]
        m.mav.mission_item_send(m.target_system, 0, req.seq,
                                mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                0, 0.5, 0, float("nan"), lat, lon, alt)
    ack = wait(m, ["MISSION_ACK"], timeout=5)
    return ack.type


def upload_int(m, wps):
    m.mav.mission_count_send(m.target_system, 0, len(wps))
    sent = set()
    while len(sent) < len(wps):
        req = wait(m, ["MISSION_REQUEST", "MISSION_REQUEST_INT"], timeout=5)
        lat, lon, alt = wps[req.seq]
        m.mav.mission_item_int_send(m.target_system, 0, req.seq,
                                    mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                    mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                    0, 0.5, 0, float("nan"), int(lat * 1e7), int(lon * 1e7), alt)
        sent.add(req.seq)
    return wait(m, ["MISSION_ACK"], timeout=5).type


def download(m):
    m.mav.mission_request_list_send(m.target_system, 0)
    n = wait(m, ["MISSION_COUNT"], timeout=5).count
    items = []
    for s in range(n):
        m.mav.mission_request_int_send(m.target_system, 0, s)
        items.append(wait(m, ["MISSION_ITEM_INT"], lambda x: x.seq == s, timeout=5))
    m.mav.mission_ack_send(m.target_system, 0, 0)
    return items


def test_params_round_trip(serve):
    d = serve(11, speed=5.0)
    m = connect(d)
    m.mav.param_request_list_send(m.target_system, 0)
    seen = {}
    end = time.time() + 10
    count = None
    while time.time() < end and (count is None or len(seen) < count):
        x = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if x:
            seen[x.param_index] = x.param_id
            count = x.param_count
    assert count and len(seen) == count
    assert "MIS_TAKEOFF_ALT" in seen.values() and "CPS_RATE_REF" in seen.values()
    m.mav.param_set_send(m.target_system, 0, b"MIS_TAKEOFF_ALT", 3.25, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    v = wait(m, ["PARAM_VALUE"], lambda x: x.param_id == "MIS_TAKEOFF_ALT", timeout=5)
    assert struct.pack("<f", v.param_value) == struct.pack("<f", 3.25)
    m.mav.param_request_read_send(m.target_system, 0, b"MIS_TAKEOFF_ALT", -1)
    v = wait(m, ["PARAM_VALUE"], lambda x: x.param_id == "MIS_TAKEOFF_ALT", timeout=5)
    assert v.param_value == 3.25
    # Out of range: refused, old value echoed.
    m.mav.param_set_send(m.target_system, 0, b"MIS_TAKEOFF_ALT", 1e6, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    v = wait(m, ["PARAM_VALUE"], lambda x: x.param_id == "MIS_TAKEOFF_ALT", timeout=5)
    assert v.param_value == 3.25
    # The value survives a restart of the same instance.
    d.stop()
    d.start()
    m2 = connect(d)
    m2.mav.param_request_read_send(m2.target_system, 0, b"MIS_TAKEOFF_ALT", -1)
    v = wait(m2, ["PARAM_VALUE"], lambda x: x.param_id == "MIS_TAKEOFF_ALT", timeout=5)
    assert v.param_value == 3.25


def test_upload_both_loops_download_and_fly(serve):
    d = serve(12, speed=8.0)
    m = connect(d)
    wps = [(*offset(0.0, 0.0), 3.0), (*offset(3.0, 0.0), 3.0), (*offset(3.0, 3.0), 3.0)]
    assert upload_float(m, wps) == mavutil.mavlink.MAV_MISSION_ACCEPTED
    assert upload_int(m, wps) == mavutil.mavlink.MAV_MISSION_ACCEPTED
    items = download(m)
    assert len(items) == 3
    for it, (lat, lon, alt) in zip(items, wps):
        assert it.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT
        assert it.x == int(lat * 1e7) and it.y == int(lon * 1e7) and it.z == alt
    # Refusal: mission start while disarmed is fine in PX4 terms only when armed.
    m.mav.command_long_send(m.target_system, 0, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 400).result == 0
    m.mav.command_long_send(m.target_system, 0, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 300).result == 0
    reached = set()
    end = time.time() + 40
    while time.time() < end and len(reached) < 3:
        x = m.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=0.5)
        if x:
            reached.add(x.seq)
    assert reached == {0, 1, 2}
    cur = wait(m, ["MISSION_CURRENT"], lambda x: x.mission_state == 5, timeout=10)
    assert cur.total == 3
    m.mav.command_long_send(m.target_system, 0, mavutil.mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, 0, float("nan"), 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 21).result == 0
    wait(m, ["HEARTBEAT"], lambda h: h.get_srcSystem() == d.sysid and not (h.base_mode & 128), timeout=40)
    g = wait(m, ["GLOBAL_POSITION_INT"], timeout=5)
    assert g.relative_alt < 300


def test_refusals_and_rate_reference(serve):
    d = serve(13, speed=5.0)
    m = connect(d)
    # Mission start without a mission: TEMPORARILY_REJECTED (PX4) plus a STATUSTEXT saying why.
    m.mav.command_long_send(m.target_system, 0, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 300).result == \
        mavutil.mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    wait(m, ["STATUSTEXT"], timeout=5)
    # Unknown command: UNSUPPORTED.
    m.mav.command_long_send(m.target_system, 0, 42424, 0, 0, 0, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 42424).result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED
    # MAV_CMD_USER_1: fixed-rate DLQR at 100 Hz, then an out-of-range value.
    m.mav.command_long_send(m.target_system, 0, 31010, 0, 100, 1, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 31010).result == 0
    # The command is mirrored in the parameter CPS_RATE_REF.
    m.mav.param_request_read_send(m.target_system, 0, b"CPS_RATE_REF", -1)
    v = wait(m, ["PARAM_VALUE"], lambda x: x.param_id == "CPS_RATE_REF", timeout=5)
    assert v.param_value == 100.0
    m.mav.command_long_send(m.target_system, 0, 31010, 0, 5000, 0, 0, 0, 0, 0, 0)
    assert wait(m, ["COMMAND_ACK"], lambda a: a.command == 31010).result == mavutil.mavlink.MAV_RESULT_DENIED
    x = wait(m, ["NAMED_VALUE_FLOAT"], lambda x: x.name == "CPS_RREF", timeout=5)
    assert x.value == 100.0
