"""MAVLink 2 signing with pymavlink's setup_signing: with
--signing-key, the GCS link signs its output and acts only on signed input;
an unsigned command gets no answer, a signed one is ACKed."""

import hashlib
import os
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402


def test_signed_commands_accepted_unsigned_refused(serve, tmp_path):
    key = hashlib.sha256(b"coreg signing test").digest()
    (tmp_path / "key").write_bytes(key)
    d = serve(15, speed=2.0, extra=["--signing-key", str(tmp_path / "key")])
    signed = mavutil.mavlink_connection(f"udpin:0.0.0.0:{d.gcs_port}", source_system=255)
    signed.setup_signing(key, sign_outgoing=True)
    assert signed.wait_heartbeat(timeout=10) is not None
    assert signed.mav.signing.goodsig_count > 0
    # An unsigned client writing to the vehicle's GCS port.
    unsigned = mavutil.mavlink_connection(f"udpout:127.0.0.1:{18570 + d.instance}",
                                          source_system=254)
    unsigned.mav.command_long_send(d.sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                   148, 0, 0, 0, 0, 0, 0)
    end = time.time() + 2
    while time.time() < end:
        a = signed.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        assert a is None or a.target_system != 254, "unsigned command was answered"
    signed.mav.command_long_send(d.sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                 148, 0, 0, 0, 0, 0, 0)
    a = signed.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
    assert a is not None and a.result == 0 and a.target_system == 255
