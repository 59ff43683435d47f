"""The plant's wind over MAVLink (pymavlink on the GCS link): the CPS_WIND_*
parameters act at once. A hovering vehicle in a steady wind leans into it:
drag pushes it downwind, so its thrust must point upwind to hold position;
in still air it stays level. A bad value is refused as the parameter
protocol refuses any: the old value echoed, PARAM_ERROR VALUE_OUT_OF_RANGE
to the sender, a STATUSTEXT with the reason."""

import math
import struct
import time

from conftest import Ground


def set_param(g, name, value, timeout=5.0):
    ml = g.mavutil.mavlink
    g.m.mav.param_set_send(g.m.target_system, 0, name.encode(), value,
                           ml.MAV_PARAM_TYPE_REAL32)
    return g.wait(["PARAM_VALUE"], lambda x: x.param_id == name, timeout=timeout)


def take_off(g, alt=5.0):
    ml = g.mavutil.mavlink
    assert g.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ml.MAV_RESULT_ACCEPTED
    nan = float("nan")
    assert g.command(ml.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, alt) \
        == ml.MAV_RESULT_ACCEPTED
    g.wait(["GLOBAL_POSITION_INT"], lambda p: p.relative_alt > (alt - 0.3) * 1000, timeout=30)


def mean_upwind_thrust(g, seconds):
    """Mean north component of the unit thrust direction over `seconds` of
    ATTITUDE (NED, thrust along -body z): negative leans south."""
    vals = []
    end = time.time() + seconds
    while time.time() < end:
        a = g.m.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
        if a is None:
            continue
        r, p, y = a.roll, a.pitch, a.yaw
        north = -(math.cos(y) * math.sin(p) * math.cos(r) + math.sin(y) * math.sin(r))
        vals.append(north)
    assert vals, "no ATTITUDE"
    return sum(vals) / len(vals)


def test_steady_wind_tilts_a_hovering_vehicle_into_it(serve):
    d = serve(64, speed=2.0)
    g = Ground(d)
    take_off(g)
    time.sleep(2.0)
    calm = mean_upwind_thrust(g, 2.0)
    # 10 m/s of air moving north (a wind from the south).
    v = set_param(g, "CPS_WIND_N", 10.0)
    assert v.param_value == 10.0
    g.wait(["STATUSTEXT"], lambda s: s.text.startswith("Wind"), timeout=5)
    time.sleep(3.0)
    windy = mean_upwind_thrust(g, 3.0)
    # The Hummingbird's drag (D/m = 0.0146 1/s) at 10 m/s asks for an
    # acceleration of 0.146 m/s^2: a tilt of 0.85 deg, thrust 0.0149 south.
    assert abs(calm) < 0.002, f"tilted {calm:.4f} in still air"
    assert windy < -0.008, f"thrust north component {windy:.4f}: not leaning into the wind"
    # Still holding position (the integrators take out the drag).
    p = g.wait(["LOCAL_POSITION_NED"], timeout=5)
    assert math.hypot(p.x, p.y) < 1.5, (p.x, p.y)
    # Back to still air: level again.
    set_param(g, "CPS_WIND_N", 0.0)
    time.sleep(4.0)
    assert abs(mean_upwind_thrust(g, 2.0)) < 0.003


def test_bad_wind_values_are_refused_with_the_reason(serve):
    d = serve(65, speed=2.0)
    g = Ground(d)
    ml = g.mavutil.mavlink
    set_param(g, "CPS_WIND_E", 3.0)
    for bad in (float("nan"), 500.0):
        g.m.mav.param_set_send(g.m.target_system, 0, b"CPS_WIND_E", bad,
                               ml.MAV_PARAM_TYPE_REAL32)
        err = g.wait(["PARAM_ERROR"], lambda e: e.param_id == "CPS_WIND_E", timeout=5)
        assert err.error == ml.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
        text = g.wait(["STATUSTEXT"], lambda s: "CPS_WIND_E" in s.text, timeout=5)
        assert "refused" in text.text
    g.m.mav.param_request_read_send(g.m.target_system, 0, b"CPS_WIND_E", -1)
    v = g.wait(["PARAM_VALUE"], lambda x: x.param_id == "CPS_WIND_E", timeout=5)
    assert struct.pack("<f", v.param_value) == struct.pack("<f", 3.0)
    # An unknown turbulence level is refused the same way.
    # INT32 values travel byte-wise in the float field (PX4's encoding).
    seven = struct.unpack("<f", struct.pack("<i", 7))[0]
    g.m.mav.param_set_send(g.m.target_system, 0, b"CPS_WIND_TURB", seven,
                           ml.MAV_PARAM_TYPE_INT32)
    err = g.wait(["PARAM_ERROR"], lambda e: e.param_id == "CPS_WIND_TURB", timeout=5)
    assert err.error == ml.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
