"""pymavlink over `coreg serve --tcp PORT`, as QGC or MAVProxy connect
with tcp:HOST:PORT: heartbeat, a parameter read, a command and its ACK on
the TCP connection, while the UDP links keep running."""

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from conftest import free_port  # noqa: E402


def test_tcp_link_answers_like_the_gcs_link(serve):
    port = free_port()
    d = serve(63, speed=4.0, extra=["--tcp", str(port)])
    m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255,
                                   retries=20)
    hb = m.wait_heartbeat(timeout=10)
    assert hb is not None and hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert m.target_system == d.sysid
    m.mav.param_request_read_send(m.target_system, 1, b"MPC_XY_CRUISE", -1)
    pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
    assert pv is not None and pv.param_id == "MPC_XY_CRUISE"
    m.mav.command_long_send(m.target_system, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                            0, 148, 0, 0, 0, 0, 0, 0)
    ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
    assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert m.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=5) is not None
    # The UDP GCS link still speaks.
    u = mavutil.mavlink_connection(f"udpin:127.0.0.1:{d.gcs_port}", source_system=254)
    assert u.wait_heartbeat(timeout=10) is not None
    m.close()
    u.close()
