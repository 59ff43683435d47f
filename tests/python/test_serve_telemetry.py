"""Rerun telemetry of `coreg serve` (issue 6): a live client of the daemon's
gRPC server receives the flight while a pymavlink mission flies; when it
leaves the flight goes on undisturbed; with no client a long lockstep
flight does not stall; a teed file survives a viewer that never answers and
is finalised on SIGTERM.

The client is the `rerun` CLI of rerun-sdk 0.36.3 (the SDK's minor version
must match the crate's): `rerun rerun+http://127.0.0.1:PORT/proxy --save F`
connects to the daemon and streams what it receives into F.
"""

import json
import os
import signal
import socket
import subprocess
import threading
import time

import pytest
from conftest import (Ground, free_port, read_rrd, rerun_cli, rrd_column, rrd_events,
                      rrd_verify)

pytest.importorskip("rerun.experimental")

SQUARE = [(0.0, 0.0, 2.0), (2.0, 0.0, 2.0), (2.0, 2.0, 2.0), (0.0, 2.0, 2.0), (0.0, 0.0, 2.0),
          (1.0, 1.0, 2.5)]


def start_client(url, path):
    """A Rerun CLI that saves everything it receives from `url`."""
    env = {**os.environ, "CI": "1"}
    return subprocess.Popen(
        [rerun_cli(), url, "--save", str(path), "--port", str(free_port())],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


def stop(proc, sig=signal.SIGTERM, timeout=30.0):
    """Signal a process; return (exit code, seconds it took to exit)."""
    t0 = time.time()
    proc.send_signal(sig)
    try:
        rc = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(f"process did not exit within {timeout} s of signal {sig}")
    return rc, time.time() - t0


def wait_for_file(path, min_bytes, timeout=30.0):
    end = time.time() + timeout
    while time.time() < end:
        if path.exists() and path.stat().st_size >= min_bytes:
            return
        time.sleep(0.2)
    raise AssertionError(f"{path} did not reach {min_bytes} bytes in {timeout} s")


def events(store):
    """[(sim time, text)] of the daemon's event log."""
    return rrd_events(store)


def test_live_client_receives_and_leaves_flight_undisturbed(serve, tmp_path):
    port = free_port()
    rrd = tmp_path / "serve.rrd"
    speed = 4.0
    d = serve(31, speed=speed, extra=["--rerun-port", str(port), "--rrd", str(rrd),
                                      "--stats-json", str(tmp_path / "stats.json")])
    log = d.log.read_text()
    cmd = f"rerun --connect rerun+http://127.0.0.1:{port}/proxy"
    assert cmd in log, log
    g = Ground(d)
    client_rrd = tmp_path / "client.rrd"
    client = start_client(f"rerun+http://127.0.0.1:{port}/proxy", client_rrd)
    wait_for_file(client_rrd, 20_000)
    # A geofence (logged as a cylinder) and a refused command (an event).
    for name, value in [(b"GF_MAX_HOR_DIST", 30.0), (b"GF_MAX_VER_DIST", 12.0)]:
        g.m.mav.param_set_send(g.m.target_system, 0, name, value,
                               g.mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        g.wait(["PARAM_VALUE"], lambda x, n=name: x.param_id == n.decode(), timeout=5)
    assert g.command(42424) == g.mavutil.mavlink.MAV_RESULT_UNSUPPORTED
    g.upload(SQUARE, hold_s=0.5)
    g.arm_and_start_mission()
    assert g.wait_reached([0, 1, 2], timeout=60), g.reached
    time.sleep(0.5)
    client.send_signal(signal.SIGINT)  # waited for below: keep reading the link now
    left_at, wall0 = g.sim_time(), time.time()
    reached_before = set(g.reached)

    # After the client left, the flight goes on: the remaining items are
    # reached and sim time keeps to the wall clock at `speed`.
    assert g.wait_reached(range(len(SQUARE)), timeout=60), g.reached
    assert len(SQUARE) - 1 not in reached_before, "the mission ended before the client left"
    while time.time() - wall0 < 3.0:
        g.sim_time()
        time.sleep(0.2)
    sim1, wall1 = g.sim_time(), time.time()
    sim0 = left_at
    ratio = (sim1 - sim0) / (wall1 - wall0)
    assert 0.8 * speed < ratio < 1.2 * speed, f"sim/wall {ratio:.2f} at speed {speed}"

    # (Read after the flight: reading while it flies would overflow the
    # ground's UDP buffer and lose MISSION_ITEM_REACHED.)
    # The client saw the flight live: armed, the mission, the vehicle in the air.
    client.wait(timeout=30)
    live = read_rrd(client_rrd)
    _, armed = rrd_column(live, "/status/armed", "Scalars:scalars")
    assert [1.0] in armed, "the client never saw the vehicle armed"
    _, wps = rrd_column(live, "/world/mission/waypoints", "Points3D:positions")
    assert wps and len(wps[-1]) == len(SQUARE), wps[-1:] if wps else wps
    _, pos = rrd_column(live, "/world/vehicle", "Transform3D:translation")
    assert max(p[0][2] for p in pos) > 1.5, "the client saw no vehicle in the air"
    texts = [t for _, t in events(live)]
    assert "Mission item 1 reached" in texts, texts[-20:]

    rc, took = stop(d.proc)
    log = d.log.read_text()
    assert rc == 0 and took < 25, (rc, took, log[-2000:])
    # The teed file has the whole flight, the part after the client left too.
    code, out = rrd_verify(rrd)
    assert code == 0, out
    store = read_rrd(rrd)
    after = [t for s, t in events(store) if s > left_at]
    assert f"Mission item {len(SQUARE) - 1} reached" in after, after[-10:]
    texts = [t for _, t in events(store)]
    assert any("42424 refused" in t for t in texts), texts[:30]
    _, fence = rrd_column(store, "/world/geofence", "LineStrips3D:strips")
    assert fence and len(fence[-1]) == 10, fence[-1:] if fence else fence
    rim = fence[-1][1]
    assert all(abs((p[0] ** 2 + p[1] ** 2) ** 0.5 - 30.0) < 1e-3 and abs(p[2] - 12.0) < 1e-3
               for p in rim), rim[:3]
    stats = json.loads((tmp_path / "stats.json").read_text())
    t, _ = rrd_column(store, "/status/armed", "Scalars:scalars")
    assert abs(t[-1] - stats["sim_time"]) < 0.2, (t[-1], stats["sim_time"])
    print(f"serve telemetry: client left at sim {left_at:.1f} s; after it sim/wall {ratio:.2f}"
          f" (speed {speed}); period error p99 {stats['period_error']['p99'] * 1e6:.0f} us,"
          f" {stats['rebases']} rebases")


def test_no_client_long_lockstep_flight_does_not_stall(serve, tmp_path):
    """The gRPC server with nobody connected never blocks the flight: a
    lockstep flight runs past the ~70k control steps after which a gRPC
    client sink with no viewer would block (research note, pitfall 2)."""
    port = free_port()
    d = serve(32, speed=0.0, extra=["--rerun-port", str(port),
                                    "--stats-json", str(tmp_path / "stats.json")])
    g = Ground(d)
    g.upload(SQUARE)
    g.arm_and_start_mission()
    # Sim time must keep moving every wall second until it passes 1500 s
    # (75k steps at the 50 Hz idle rate; a co-regulated flight steps faster).
    last, t_wall0 = g.sim_time(), time.time()
    while last < 1500.0:
        assert time.time() - t_wall0 < 90, f"lockstep reached only {last:.0f} s of sim time"
        time.sleep(1.0)
        now = g.sim_time()
        assert now > last, f"sim time stalled at {last:.1f} s"
        last = now
    rc, took = stop(d.proc)
    assert rc == 0 and took < 25, (rc, took, d.log.read_text()[-2000:])
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["steps"] >= 70_000, stats["steps"]
    print(f"lockstep: {stats['steps']} steps, {stats['sim_time']:.0f} s sim in"
          f" {time.time() - t_wall0:.1f} s wall")


class SilentViewer:
    """A TCP server that accepts connections and never reads: a viewer
    that hung. The client's writes pile up until its buffers are full."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.conns = []
        self.stopped = False
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while not self.stopped:
            try:
                c, _ = self.sock.accept()
                self.conns.append(c)
            except OSError:
                return

    def close(self):
        self.stopped = True
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.parametrize("viewer", ["nobody", "silent"])
def test_teed_file_survives_a_viewer_that_never_answers(serve, tmp_path, viewer):
    silent = SilentViewer() if viewer == "silent" else None
    dead = silent.port if silent else free_port()
    rrd = tmp_path / "tee.rrd"
    try:
        d = serve(33 if silent else 34, speed=40.0,
                  extra=["--no-rerun-serve", "--rrd", str(rrd),
                         "--connect", f"rerun+http://127.0.0.1:{dead}/proxy",
                         "--stats-json", str(tmp_path / "stats.json")])
        g = Ground(d)
        g.upload(SQUARE)
        g.arm_and_start_mission()
        # Fly long enough for a dead client's buffers to fill.
        t0 = time.time()
        while time.time() - t0 < 12:
            g.sim_time()
        rc, took = stop(d.proc)
    finally:
        if silent:
            silent.close()
    log = d.log.read_text()
    assert rc == 0 and took < 25, (rc, took, log[-3000:])
    file_lines = [ln for ln in log.splitlines() if "recording to" in ln and "finished" in ln]
    assert file_lines and " 0 dropped" in file_lines[0], log[-3000:]
    code, out = rrd_verify(rrd)
    assert code == 0, out
    store = read_rrd(rrd)
    stats = json.loads((tmp_path / "stats.json").read_text())
    t, _ = rrd_column(store, "/state/position", "Scalars:scalars")
    assert abs(t[-1] - stats["sim_time"]) < 0.2, (t[-1], stats["sim_time"])
    # Every 50 Hz plot sample of the flight is in the file.
    assert len(t) >= 0.98 * 50 * stats["sim_time"], (len(t), stats["sim_time"])
    live = [ln for ln in log.splitlines() if "streaming to" in ln and "dropped" in ln]
    print(f"{viewer} viewer: {live}")
    # The scenario did stall the live stream (so the file was tested against it).
    dropped = int(live[0].split(" dropped")[0].split()[-1]) if live else 0
    assert dropped > 0, f"the dead viewer's stream never fell behind: {live}"
