#!/usr/bin/env python3
"""Set the control-rate reference of `coreg serve` with the project's
MAVLink extension MAV_CMD_USER_1 (31010): param1 the rate reference in Hz
(1..1000), param2 0 co-regulated / 1 fixed-rate DLQR at param1.

    python3 tools/set_rate_ref.py 100 --fixed
"""

import argparse
import os
import sys

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("hz", type=float)
    ap.add_argument("--fixed", action="store_true", help="fixed-rate DLQR instead of co-regulation")
    ap.add_argument("--connect", default="udpin:0.0.0.0:14550")
    a = ap.parse_args()
    m = mavutil.mavlink_connection(a.connect, source_system=255)
    if m.wait_heartbeat(timeout=10) is None:
        sys.exit("no heartbeat from the vehicle")
    m.mav.command_long_send(m.target_system, 0, 31010, 0, a.hz, 1 if a.fixed else 0, 0, 0, 0, 0, 0)
    ack = m.recv_match(type="COMMAND_ACK", condition="COMMAND_ACK.command==31010", blocking=True, timeout=5)
    if ack is None:
        sys.exit("no COMMAND_ACK")
    if ack.result != 0:
        txt = m.recv_match(type="STATUSTEXT", blocking=True, timeout=1)
        sys.exit(f"refused (MAV_RESULT {ack.result}){': ' + txt.text if txt else ''}")
    print(f"rate reference {a.hz} Hz, {'fixed-rate DLQR' if a.fixed else 'co-regulated'}")


if __name__ == "__main__":
    main()
