"""MAVProxy 1.8.75 against `coreg serve`, driven non-interactively through
its command prompt on a pipe, as a user types: connect on the GCS port,
`param fetch` (under 3 s: MAVProxy asks MAVLink FTP first and must be
refused at once), `wp load` / `wp list`, `mode` with PX4's names, `arm
throttle`, `takeoff`. Each session runs twice in a row against the same
daemon, a new MAVProxy each time, as a user starts it again: the second finds
the vehicle as the first left it."""

import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import latlon


class MavProxy:
    def __init__(self, d, workdir: Path):
        exe = Path(sys.executable).with_name("mavproxy.py")
        if not exe.exists():
            pytest.skip("MAVProxy is not installed")
        workdir.mkdir(parents=True, exist_ok=True)
        self.lines = queue.Queue()
        self.log = []
        self.p = subprocess.Popen(
            [sys.executable, str(exe), f"--master=udpin:127.0.0.1:{d.gcs_port}",
             "--source-system=255", f"--state-basedir={workdir}", "--nowait"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            cwd=workdir, text=True, bufsize=1, env={**os.environ, "MAVLINK20": "1"})
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.put(line.rstrip("\n"))

    def send(self, cmd: str):
        self.p.stdin.write(cmd + "\n")
        self.p.stdin.flush()

    def expect(self, text: str, timeout: float = 10.0, exact: bool = False) -> str:
        end = time.time() + timeout
        while time.time() < end:
            try:
                line = self.lines.get(timeout=max(0.01, end - time.time()))
            except queue.Empty:
                break
            self.log.append(line)
            # The prompt ("LOITER> ") may prefix a line.
            body = line.rsplit("> ", 1)[-1].strip()
            if (body == text) if exact else (text in line):
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; last output:\n"
                             + "\n".join(self.log[-30:]))

    def close(self):
        """`exit`, and a kill if MAVProxy's threads keep the process up
        after a second (MAVProxy 1.8.75 often does not end on `exit` with
        its input on a pipe)."""
        if self.p.poll() is not None:
            return
        try:
            self.send("exit")
            self.p.wait(timeout=1)
        except Exception:
            self.p.kill()
            self.p.wait()


@pytest.fixture
def mavproxy(tmp_path):
    started = []

    def make(d):
        m = MavProxy(d, tmp_path / "mavproxy")
        started.append(m)
        return m

    yield make
    for m in started:
        m.close()


def waypoint_file(path: Path):
    """A QGC WPL 110 file: home, take-off to 5 m, two waypoints, land."""
    rows = [(0, 1, 0, 16, 0, 0, 0, 0, *latlon(0, 0), 0)]
    rows.append((1, 0, 3, 22, 0, 0, 0, 0, *latlon(0, 0), 5))
    rows.append((2, 0, 3, 16, 0, 0.5, 0, 0, *latlon(10, 0), 5))
    rows.append((3, 0, 3, 16, 0, 0.5, 0, 0, *latlon(10, 10), 5))
    rows.append((4, 0, 3, 21, 0, 0, 0, 0, *latlon(10, 10), 0))
    text = "QGC WPL 110\n" + "".join(
        "\t".join(str(v) for v in r[:8]) + f"\t{r[8]:.7f}\t{r[9]:.7f}\t{r[10]}\t1\n"
        for r in rows)
    path.write_text(text)


def twice(session, d, mavproxy, *args):
    """Run `session(m, *args)` twice, each with its own MAVProxy (closed
    after, so that the next one can listen on the port)."""
    for _ in range(2):
        m = mavproxy(d)
        try:
            session(m, *args)
        finally:
            m.close()


def connect_params_waypoints(m, tmp_path):
    m.expect("online system", timeout=15)
    t0 = time.time()
    m.send("param fetch")
    m.expect("Received", timeout=20)
    fetch_s = time.time() - t0
    print(f"param fetch: {fetch_s:.2f} s")
    m.send("param show MPC_XY_CRUISE")
    m.expect("MPC_XY_CRUISE")
    wp = tmp_path / "square.txt"
    waypoint_file(wp)
    m.send(f"wp load {wp}")
    m.expect("Sent all", timeout=15)
    m.send("wp list")
    m.expect("Saved", timeout=15)
    assert fetch_s < 3.0, f"param fetch took {fetch_s:.1f} s"


def test_mavproxy_connect_params_waypoints(serve, mavproxy, tmp_path):
    d = serve(61, speed=4.0)
    twice(connect_params_waypoints, d, mavproxy, tmp_path)


@pytest.mark.xfail(strict=True, reason="client bug, PX4 SITL fails the same way: MAVProxy "
                   "1.8.75 passes pymavlink's PX4 mode tuple to set_mode, which packs it as "
                   "a float ('required argument is not a float'); nothing is sent")
def test_mavproxy_mode_with_px4_names(serve, mavproxy):
    d = serve(62, speed=4.0)
    m = mavproxy(d)
    m.expect("online system", timeout=15)
    m.expect("LOITER> ", timeout=10)
    m.send("mode MISSION")
    m.expect("MISSION> ", timeout=10)


def arm_takeoff_land(m):
    m.expect("online system", timeout=15)
    # MAVProxy's prompt names the mode: PX4's Hold is its LOITER.
    m.expect("LOITER> ", timeout=10)
    m.send("arm throttle")
    m.expect("ARMED", timeout=10, exact=True)
    m.send("takeoff 5")
    m.expect("Got COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", timeout=10)
    m.expect("TAKEOFF> ", timeout=10)
    m.expect("LOITER> ", timeout=60)  # take-off done: PX4 holds
    # PX4 modes by number, the workaround MAVProxy users of PX4 type:
    # DO_SET_MODE base CUSTOM (1), main AUTO (4), sub LAND (6).
    m.send("long DO_SET_MODE 1 4 6")
    m.expect("LAND> ", timeout=10)
    m.expect("DISARMED", timeout=60, exact=True)


def test_mavproxy_arm_takeoff_land(serve, mavproxy):
    d = serve(60, speed=4.0)
    twice(arm_takeoff_land, d, mavproxy)
