"""Fixtures for the interop tests: start `coreg serve` on loopback with a
per-test instance number (distinct ports and sysid, so tests can run in
parallel) and a throw-away parameter state directory."""

import os
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def coreg_binary() -> str:
    env = os.environ.get("COREG_BIN")
    if env:
        return env
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    return str(Path(target) / "release" / "coreg")


class Daemon:
    def __init__(self, instance: int, speed: float, state_dir: Path, extra=()):
        self.instance = instance
        self.sysid = 1 + instance
        self.gcs_port = 14550 + instance
        self.api_port = 14540 + instance
        self.state_dir = state_dir
        self.args = [
            coreg_binary(), "serve", "--instance", str(instance), "--speed", str(speed),
            "--state-dir", str(state_dir), "--verbose", *extra,
        ]
        self.proc = None
        self.log = state_dir / "serve.log"

    def start(self):
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self._logf = open(self.log, "ab")
        self.proc = subprocess.Popen(self.args, stdout=self._logf, stderr=subprocess.STDOUT)
        time.sleep(0.3)
        assert self.proc.poll() is None, self.log.read_text()
        return self

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._logf.close()


@pytest.fixture
def serve(tmp_path, request):
    """Factory: serve(instance, speed) -> started Daemon, stopped at teardown."""
    started = []

    def make(instance: int, speed: float = 5.0, extra=()):
        d = Daemon(instance, speed, tmp_path / f"state{instance}", extra).start()
        started.append(d)
        return d

    yield make
    for d in started:
        d.stop()
        if request.node.rep_call.failed if hasattr(request.node, "rep_call") else False:
            print(d.log.read_text()[-4000:])


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


# ---------------------------------------------------------------- telemetry
# Helpers of the `coreg serve` telemetry tests (test_serve_*.py): ports,
# the Rerun CLI of the venv, and a pymavlink ground script that flies.

HOME_LATLON = (47.397742, 8.545594)


def free_port() -> int:
    """A TCP port nothing listens on right now (loopback)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rerun_cli() -> str:
    """The `rerun` CLI of rerun-sdk 0.36.3 installed next to this Python."""
    import sys

    return str(Path(sys.executable).with_name("rerun"))


def latlon(north: float, east: float):
    """Latitude, longitude `north`, `east` metres from PX4 SITL's home."""
    import math

    lat = HOME_LATLON[0] + math.degrees(north / 6378137.0)
    lon = HOME_LATLON[1] + math.degrees(east / (6378137.0 * math.cos(math.radians(HOME_LATLON[0]))))
    return lat, lon


class Ground:
    """A pymavlink ground station on a daemon's GCS port."""

    def __init__(self, d):
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil

        self.mavutil = mavutil
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{d.gcs_port}", source_system=255)
        hb = self.m.wait_heartbeat(timeout=15)
        assert hb is not None, "no heartbeat from the daemon"
        self.reached = set()

    def wait(self, types, cond=lambda x: True, timeout=20.0):
        end = time.time() + timeout
        while time.time() < end:
            x = self.m.recv_match(type=types, blocking=True, timeout=0.5)
            if x is not None and cond(x):
                return x
        raise AssertionError(f"timed out waiting for {types}")

    def upload(self, wps, hold_s=0.0):
        """Upload waypoints [(north, east, alt above home)] with the INT loop."""
        ml = self.mavutil.mavlink
        m = self.m
        m.mav.mission_count_send(m.target_system, 0, len(wps))
        sent = set()
        while len(sent) < len(wps):
            req = self.wait(["MISSION_REQUEST", "MISSION_REQUEST_INT"], timeout=5)
            n, e, alt = wps[req.seq]
            lat, lon = latlon(n, e)
            m.mav.mission_item_int_send(
                m.target_system, 0, req.seq, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                ml.MAV_CMD_NAV_WAYPOINT, 0, 1, hold_s, 0.5, 0, float("nan"),
                int(lat * 1e7), int(lon * 1e7), alt)
            sent.add(req.seq)
        assert self.wait(["MISSION_ACK"], timeout=5).type == ml.MAV_MISSION_ACCEPTED

    def command(self, cmd, *params):
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(self.m.target_system, 0, cmd, 0, *p)
        return self.wait(["COMMAND_ACK"], lambda a: a.command == cmd, timeout=10).result

    def arm_and_start_mission(self):
        ml = self.mavutil.mavlink
        assert self.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert self.command(ml.MAV_CMD_MISSION_START) == 0

    def _note(self, x):
        if x is not None and x.get_type() == "MISSION_ITEM_REACHED":
            self.reached.add(x.seq)
        return x

    def sim_time(self, timeout=5.0) -> float:
        """The daemon's sim time now, s (the newest GLOBAL_POSITION_INT's
        time_boot_ms: older ones still queued are skipped; items reached
        on the way are noted in `reached`)."""
        last = None
        while True:
            x = self._note(self.m.recv_msg())
            if x is None:
                break
            if x.get_type() == "GLOBAL_POSITION_INT":
                last = x
        if last is None:
            last = self.wait(["GLOBAL_POSITION_INT"], timeout=timeout)
        return last.time_boot_ms / 1000.0

    def wait_reached(self, seqs, timeout):
        """Wait until every seq in `seqs` has been reached (MISSION_ITEM_REACHED)."""
        end = time.time() + timeout
        while time.time() < end and not set(seqs) <= self.reached:
            self._note(self.m.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=0.5))
        return set(seqs) <= self.reached


def read_rrd(path):
    """The ChunkStore of an .rrd (complete or still being written)."""
    from rerun.experimental import RrdReader

    return RrdReader(str(path)).stream().collect()


def rrd_column(store, entity, component):
    """(sim_time seconds, values) of one column, in time order."""
    tbl = store.reader(index="sim_time", contents=entity).to_arrow_table()
    name = f"{entity}:{component}"
    if name not in tbl.column_names:
        return [], []
    import pyarrow as pa

    # Nanoseconds as integers: timedelta cannot hold them all.
    times = [None if t is None else t * 1e-9
             for t in tbl.column("sim_time").cast(pa.int64()).to_pylist()]
    pairs = sorted((t, v) for t, v in zip(times, tbl.column(name).to_pylist())
                   if v is not None and t is not None)
    return [p[0] for p in pairs], [p[1] for p in pairs]


def rrd_events(store, entity="/events"):
    """[(sim_time seconds, text)] of a text log, every entry: indexed by
    log_time, since entries that share a sim_time collapse to one row on
    the sim_time index."""
    import pyarrow as pa

    tbl = store.reader(index="log_time", contents=entity).to_arrow_table()
    name = f"{entity}:TextLog:text"
    if name not in tbl.column_names:
        return []
    times = tbl.column("sim_time").cast(pa.int64()).to_pylist()
    out = [(t * 1e-9, v[0]) for t, v in zip(times, tbl.column(name).to_pylist())
           if t is not None and v]
    return sorted(out)


def rrd_clears(path, entity):
    """[(sim_time seconds, is_recursive)] of every Clear logged on `entity`
    itself, in time order. Read from the raw chunks of the file: the
    dataframe reader shows a Clear only as emptied children."""
    import pyarrow as pa
    from rerun.experimental import RrdReader

    out = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity:
            continue
        rb = chunk.to_record_batch()
        if "Clear:is_recursive" not in rb.schema.names or "sim_time" not in rb.schema.names:
            continue
        times = rb.column("sim_time").cast(pa.int64()).to_pylist()
        for t, v in zip(times, rb.column("Clear:is_recursive").to_pylist()):
            if t is not None and v:
                out.append((t * 1e-9, bool(v[0])))
    return sorted(out)


def rrd_verify(path):
    """`rerun rrd verify`: the file is complete (has its footer)."""
    res = subprocess.run([rerun_cli(), "rrd", "verify", str(path)], capture_output=True,
                         text=True, timeout=120, env={**os.environ, "CI": "1"})
    return res.returncode, res.stdout + res.stderr
