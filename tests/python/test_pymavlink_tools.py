"""The ground scripts in tools/ against `coreg serve`: upload and fly a .plan
with pymavlink, set the rate reference, fly a .toml mission with MAVSDK."""

import subprocess
import sys

import pytest

from conftest import REPO


def run(args, timeout=120):
    r = subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_upload_and_fly_plan_then_set_rate(serve):
    d = serve(31, speed=8.0)
    out = run(["tools/upload_mission.py", "missions/five_waypoint.plan", "--start",
               "--connect", f"udpin:0.0.0.0:{d.gcs_port}"])
    assert "upload accepted" in out and "mission complete" in out
    out = run(["tools/set_rate_ref.py", "60", "--connect", f"udpin:0.0.0.0:{d.gcs_port}"])
    assert "60.0 Hz" in out
    r = subprocess.run([sys.executable, "tools/set_rate_ref.py", "5000", "--connect",
                        f"udpin:0.0.0.0:{d.gcs_port}"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "refused" in r.stderr


def test_fly_toml_with_mavsdk(serve):
    pytest.importorskip("mavsdk_grpc")
    d = serve(32, speed=8.0)
    out = run(["tools/fly_mission_mavsdk.py", "missions/square.toml", "--connect",
               f"udpin://0.0.0.0:{d.api_port}"], timeout=170)
    assert "landed" in out
