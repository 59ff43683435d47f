"""QGroundControl's flows, reproduced with pymavlink 2.4.50 on the GCS link:
the AUTOPILOT_VERSION it checks (PX4 >= 1.4.1), its take-off order (NAV_TAKEOFF
while disarmed, arm after ACCEPTED), its mode changes with SET_MODE (msg 11),
and the stream services it relies on: MESSAGE_INTERVAL, TIMESYNC,
SYSTEM_TIME, MAVLink FTP (PX4's parameter file refused at once so
parameters load the classic way), and the standard modes protocol its mode menu is built from.

Each flow runs twice in a row against the same daemon, each time on a new
connection as a re-started ground station makes it: the second finds the
vehicle as the first left it."""

import time

from conftest import Ground


def twice(flow, d):
    """Run `flow(g)` twice, each on its own ground connection (closed after,
    so that the next one can listen on the port)."""
    for _ in range(2):
        g = Ground(d)
        try:
            flow(g)
        finally:
            g.m.close()


def version_tuple(v):
    return (v >> 24 & 0xff, v >> 16 & 0xff, v >> 8 & 0xff, v & 0xff)


def autopilot_version_as_qgc_reads_it(g):
    ml = g.mavutil.mavlink
    assert g.command(ml.MAV_CMD_REQUEST_MESSAGE, 148) == ml.MAV_RESULT_ACCEPTED
    v = g.wait(["AUTOPILOT_VERSION"], timeout=5)
    major, minor, patch, kind = version_tuple(v.flight_sw_version)
    assert (major, minor, patch) >= (1, 4, 1), (major, minor, patch)
    assert kind == 255, "FIRMWARE_VERSION_TYPE_OFFICIAL"
    caps = v.capabilities
    for bit in ("MISSION_INT", "COMMAND_INT", "PARAM_FLOAT", "MAVLINK2",
                "SET_POSITION_TARGET_LOCAL_NED", "PARAM_ENCODE_BYTEWISE",
                "MISSION_FENCE", "MISSION_RALLY"):
        flag = getattr(ml, f"MAV_PROTOCOL_CAPABILITY_{bit}")
        assert caps & flag, f"capability {bit} missing"
    # MAVLink FTP serves the component metadata (read-only): claimed.
    assert caps & ml.MAV_PROTOCOL_CAPABILITY_FTP
    assert v.vendor_id and v.product_id and v.uid
    assert bytes(v.flight_custom_version).startswith(b"coreg")


def test_autopilot_version_as_qgc_reads_it(serve):
    d = serve(55, speed=4.0)
    twice(autopilot_version_as_qgc_reads_it, d)


def message_interval_get_and_set_at_any_rate(g):
    ml = g.mavutil.mavlink
    # GET_MESSAGE_INTERVAL answers MESSAGE_INTERVAL with the current rate.
    assert g.command(ml.MAV_CMD_GET_MESSAGE_INTERVAL, 30) == ml.MAV_RESULT_ACCEPTED
    mi = g.wait(["MESSAGE_INTERVAL"], lambda m: m.message_id == 30, timeout=5)
    assert mi.interval_us > 0
    # 100 Hz ATTITUDE (PX4 SITL gives it; the flight loop runs faster).
    assert g.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 10_000) == ml.MAV_RESULT_ACCEPTED
    g.command(ml.MAV_CMD_GET_MESSAGE_INTERVAL, 30)
    mi = g.wait(["MESSAGE_INTERVAL"], lambda m: m.message_id == 30, timeout=5)
    assert mi.interval_us == 10_000
    t0, n = time.time(), 0
    while time.time() - t0 < 2.0:
        if g.m.recv_match(type="ATTITUDE", blocking=True, timeout=0.2) is not None:
            n += 1
    assert n > 150, f"{n / 2:.0f} Hz of ATTITUDE at 100 Hz asked"
    # A message that is not streamed: MESSAGE_INTERVAL says 0 (not available).
    g.command(ml.MAV_CMD_GET_MESSAGE_INTERVAL, 30000)
    mi = g.wait(["MESSAGE_INTERVAL"], lambda m: m.message_id == 30000, timeout=5)
    assert mi.interval_us == 0


def test_message_interval_get_and_set_at_any_rate(serve):
    d = serve(56, speed=1.0)
    twice(message_interval_get_and_set_at_any_rate, d)


def timesync_system_time_and_ftp_refusal(g):
    ml = g.mavutil.mavlink
    st = g.wait(["SYSTEM_TIME"], timeout=5)
    assert abs(st.time_unix_usec / 1e6 - time.time()) < 5.0
    g.m.mav.timesync_send(0, 123456789)
    ts = g.wait(["TIMESYNC"], lambda m: m.ts1 == 123456789 and m.tc1 != 0, timeout=5)
    assert ts.tc1 > 0
    # FTP OpenFileRO of PX4's parameter file: a NAK at once (FileNotFound or
    # Fail), so MAVProxy and QGC fall back to PARAM_REQUEST_LIST.
    payload = bytearray(251)
    payload[0:2] = (7).to_bytes(2, "little")  # seq
    payload[3] = 4                             # OpenFileRO
    name = b"@PARAM/param.pck"
    payload[4] = len(name)
    payload[12:12 + len(name)] = name
    t0 = time.time()
    g.m.mav.file_transfer_protocol_send(0, g.m.target_system, 1, payload)
    r = g.wait(["FILE_TRANSFER_PROTOCOL"], timeout=3)
    dt = time.time() - t0
    p = bytes(r.payload)
    assert p[3] == 129, f"opcode {p[3]}: NAK expected"   # Nak
    assert p[5] == 4, "req_opcode echoes OpenFileRO"
    assert int.from_bytes(p[0:2], "little") == 8, "seq is the request's + 1"
    assert p[12] in (1, 10), f"error {p[12]}"           # Fail / FileNotFound
    assert dt < 1.0


def test_timesync_system_time_and_ftp_refusal(serve):
    d = serve(57, speed=1.0)
    twice(timesync_system_time_and_ftp_refusal, d)


def qgc_takeoff_order(g):
    ml = g.mavutil.mavlink
    nan = float("nan")
    assert g.command(ml.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, nan, nan, nan, nan) == \
        ml.MAV_RESULT_ACCEPTED
    assert g.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ml.MAV_RESULT_ACCEPTED
    g.wait(["GLOBAL_POSITION_INT"], lambda p: p.relative_alt > 2000, timeout=30)


def test_qgc_takeoff_order(serve):
    d = serve(58, speed=4.0)
    twice(qgc_takeoff_order, d)


def qgc_set_mode_message(g):
    ml = g.mavutil.mavlink
    g.m.wait_heartbeat()
    assert g.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ml.MAV_RESULT_ACCEPTED
    # Takeoff: main 4 (AUTO), sub 2 (TAKEOFF), as QGC's PX4 plugin sends it.
    custom = 4 << 16 | 2 << 24
    g.m.mav.set_mode_send(g.m.target_system, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)
    g.wait(["HEARTBEAT"], lambda h: h.get_srcSystem() == g.m.target_system and
           h.custom_mode == custom, timeout=5)
    g.wait(["GLOBAL_POSITION_INT"], lambda p: p.relative_alt > 2000, timeout=30)
    # Hold (loiter): main 4, sub 3.
    custom = 4 << 16 | 3 << 24
    g.m.mav.set_mode_send(g.m.target_system, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)
    g.wait(["HEARTBEAT"], lambda h: h.get_srcSystem() == g.m.target_system and
           h.custom_mode == custom, timeout=5)


def test_qgc_set_mode_message(serve):
    d = serve(59, speed=4.0)
    twice(qgc_set_mode_message, d)


def qgc_available_modes_sequence(g, boot):
    """QGC's StandardModes.cc: REQUEST_MESSAGE AVAILABLE_MODES with param2 =
    1, then the next index until mode_index reaches number_modes; the menu
    lists the modes by custom_mode, named by standard mode or mode_name.
    CURRENT_MODE streams the mode in force; DO_SET_STANDARD_MODE switches.
    `boot`: the vehicle is as it booted (in Hold)."""
    ml = g.mavutil.mavlink
    modes, index = {}, 1
    while True:
        assert g.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AVAILABLE_MODES,
                         index) == ml.MAV_RESULT_ACCEPTED
        m = g.wait(["AVAILABLE_MODES"], lambda x: x.mode_index == index, timeout=5)
        name = m.mode_name.rstrip("\x00") if isinstance(m.mode_name, str) else \
            bytes(m.mode_name).rstrip(b"\x00").decode()
        modes[m.custom_mode] = (m.standard_mode, name)
        if m.mode_index >= m.number_modes:
            break
        index += 1
    assert len(modes) == 9, modes
    px4 = lambda main, sub=0: main << 16 | sub << 24
    assert modes[px4(3)] == (ml.MAV_STANDARD_MODE_POSITION_HOLD, "")
    assert modes[px4(2)] == (ml.MAV_STANDARD_MODE_ALTITUDE_HOLD, "")
    assert modes[px4(4, 5)] == (ml.MAV_STANDARD_MODE_SAFE_RECOVERY, "")
    assert modes[px4(4, 3)] == (ml.MAV_STANDARD_MODE_NON_STANDARD, "Hold")
    assert modes[px4(6)] == (ml.MAV_STANDARD_MODE_NON_STANDARD, "Offboard")
    # The HEARTBEAT's custom mode is one of the listed ones, and
    # CURRENT_MODE says the same (Hold at boot).
    hb = g.wait(["HEARTBEAT"], lambda h: h.get_srcSystem() == g.m.target_system)
    cur = g.wait(["CURRENT_MODE"], timeout=10)
    assert cur.custom_mode == hb.custom_mode and cur.custom_mode in modes
    if boot:
        assert cur.custom_mode == px4(4, 3)
    # DO_SET_STANDARD_MODE: SAFE_RECOVERY is RTL; CRUISE is not offered.
    assert g.command(ml.MAV_CMD_DO_SET_STANDARD_MODE,
                     ml.MAV_STANDARD_MODE_CRUISE) == ml.MAV_RESULT_DENIED
    assert g.command(ml.MAV_CMD_DO_SET_STANDARD_MODE,
                     ml.MAV_STANDARD_MODE_SAFE_RECOVERY) == ml.MAV_RESULT_ACCEPTED
    g.wait(["CURRENT_MODE"], lambda c: c.custom_mode == px4(4, 5), timeout=10)


def test_qgc_available_modes_sequence(serve):
    """pymavlink 2.4.50 has the standard modes messages in its development
    dialect only. Twice: the second run finds the vehicle in RTL."""
    from pymavlink import mavutil

    d = serve(60, speed=4.0)
    try:
        mavutil.set_dialect("development")
        for boot in (True, False):
            g = Ground(d)
            try:
                qgc_available_modes_sequence(g, boot)
            finally:
                g.m.close()
    finally:
        mavutil.set_dialect("ardupilotmega")
