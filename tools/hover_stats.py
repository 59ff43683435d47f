#!/usr/bin/env python3
"""Measure `coreg serve` hovering: start the daemon with --stats-json, set
the control-rate reference, arm, take off, hover, and print the daemon's
pacing figures (CPU fraction of one core over the whole run, lag of sim
time behind the wall clock, steps per wake-up).

    python3 tools/hover_stats.py --rate 1000 --fixed            # 1 kHz DLQR
    python3 tools/hover_stats.py --rate 30                      # 30 Hz co-regulation
    python3 tools/hover_stats.py --rate 1000 --fixed --pacing spin

The CPU figure is the whole daemon process (flight thread, network,
telemetry) from getrusage, so a shared machine inflates it a little and
its lag tail a lot.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=1000.0, help="rate reference, Hz")
    ap.add_argument("--fixed", action="store_true", help="fixed-rate DLQR instead of co-regulation")
    ap.add_argument("--pacing", default="sleep", choices=["sleep", "spin"])
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds the daemon runs")
    ap.add_argument("--instance", type=int, default=7)
    ap.add_argument("--telemetry", action="store_true", help="keep the default Rerun gRPC server on")
    ap.add_argument("--bin", default=os.environ.get("COREG_BIN", str(REPO / "target/release/coreg")))
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="coreg-hover-"))
    stats_path = tmp / "stats.json"
    d = subprocess.Popen([a.bin, "serve", "--instance", str(a.instance), "--speed", str(a.speed),
                          "--pacing", a.pacing, "--no-state", *([] if a.telemetry else ["--no-rerun-serve"]),
                          "--duration", str(a.seconds), "--stats-json", str(stats_path)],
                         stdout=subprocess.DEVNULL, stderr=open(tmp / "serve.log", "wb"))
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14550 + a.instance}", source_system=255)
    if m.wait_heartbeat(timeout=10) is None:
        sys.exit("no heartbeat from the vehicle")
    ml = mavutil.mavlink

    def command(cmd, *p):
        p = list(p) + [0.0] * (7 - len(p))
        m.mav.command_long_send(m.target_system, 0, cmd, 0, *p)
        ack = m.recv_match(type="COMMAND_ACK", condition=f"COMMAND_ACK.command=={cmd}",
                           blocking=True, timeout=5)
        if ack is None or ack.result != 0:
            sys.exit(f"command {cmd} refused or unanswered: {ack}")

    command(31010, a.rate, 1 if a.fixed else 0)
    command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    command(ml.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), 2.5)
    # Keep the link alive (1 Hz heartbeat) until the daemon exits.
    alt = 0.0
    while d.poll() is None:
        m.mav.heartbeat_send(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        end = time.time() + 1.0
        while time.time() < end:
            x = m.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.2)
            if x is not None:
                alt = x.relative_alt / 1000.0
    s = json.loads(stats_path.read_text())
    lag = s["lag"]
    print(json.dumps({
        "rate_hz": a.rate, "fixed": a.fixed, "pacing": a.pacing, "speed": a.speed,
        "alt_m_at_end": round(alt, 2), "steps": s["steps"], "wakes": s["wakes"], "service_wakes": s.get("service_wakes"),
        "sim_time_s": round(s["sim_time"], 2),
        "cpu_fraction_of_one_core": round(s["cpu"]["fraction_of_one_core"], 4),
        "lag_ms": {k: round(lag[k] * 1e3, 3) for k in ("p50", "p99", "max")},
        "period_error_p99_ms": round(s["period_error"]["p99"] * 1e3, 3),
        "exec_p50_us": round(s["exec_time"]["p50"] * 1e6, 2),
        "rebases": s["rebases"],
    }))


if __name__ == "__main__":
    main()
