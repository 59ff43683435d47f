"""Rerun telemetry of `coreg serve`: a live client of the daemon's
gRPC server receives the flight while a pymavlink mission flies; when it
leaves the flight goes on undisturbed; with no client a long lockstep
flight does not stall; a teed file survives a viewer that never answers and
is finalised on SIGTERM; a mission flown in trajectory mode leaves its
planned LSPB trajectory in the file.

The client is the `rerun` CLI of rerun-sdk 0.36.3 (the SDK's minor version
must match the crate's): `rerun rerun+http://127.0.0.1:PORT/proxy --save F`
connects to the daemon and streams what it receives into F.
"""

import struct
import json
import math
import os
import signal
import socket
import subprocess
import threading
import time

import pytest
from conftest import (HOME_LATLON, Ground, free_port, read_rrd, rerun_cli, rrd_clears,
                      rrd_column, rrd_events, rrd_verify)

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
    client sink with no viewer would block (rerun-sdk buffers for a viewer that never comes)."""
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


# One trajectory segment (no hold times): from the take-off point above home
# north to item 0, east to item 1, then south-east to item 2; it turns at
# items 0 and 1. (north, east, altitude above home), m.
TRAJ_MISSION = [(5.0, 0.0, 3.0), (5.0, 4.0, 3.0), (1.0, 6.0, 3.0)]
# Points that are the same f64 value in the daemon (a piece's end and the
# next piece's start, the last waypoint and the trajectory's end, a waypoint
# on the linear segment through it) differ in the file only by f32 rounding
# (< 1e-6 m at these coordinates); 1 mm is far above that and far below a
# real mistake (a swapped frame or a corner cut is off by decimetres).
EPS = 1e-3
# MISSION_ITEM_INT carries degrees * 1e7 (Ground.upload truncates): a
# waypoint lands up to 1e-7 deg north and east of where it was meant.
DEG7 = math.radians(1e-7) * 6378137.0
QUANT = math.hypot(DEG7, DEG7 * math.cos(math.radians(HOME_LATLON[0]))) + EPS


def _dist_to_strip(p, strip):
    """Distance from `p` to the polyline `strip`."""
    best = math.inf
    for a, b in zip(strip, strip[1:]):
        ab = [bi - ai for ai, bi in zip(a, b)]
        ap = [pi - ai for ai, pi in zip(a, p)]
        length2 = sum(x * x for x in ab)
        s = sum(x * y for x, y in zip(ap, ab)) / length2 if length2 > 0 else 0.0
        s = min(1.0, max(0.0, s))
        best = min(best, math.dist(p, [ai + s * x for ai, x in zip(a, ab)]))
    return best


def test_trajectory_mode_mission_records_its_lspb_trajectory(serve, tmp_path):
    """A mission flown in trajectory mode (CPS_MIS_MODE 2) leaves the LSPB
    trajectory the autopilot planned in the recording: blends (red) and
    linear segments (blue) that join into one path from the take-off point
    through every waypoint (thesis Algorithm 3), blends at the turns, and a
    Clear once the segment is flown. The Rust tests log a made-up plan; this
    checks the real plan reaches the file, in the mission's ENU frame."""
    rrd = tmp_path / "traj.rrd"
    d = serve(36, speed=40.0, extra=["--no-rerun-serve", "--rrd", str(rrd)])
    g = Ground(d)
    ml = g.mavutil.mavlink
    # CPS_MIS_MODE is INT32 (as PX4's enumerations): the integer's bytes in the float.
    as_float = struct.unpack("<f", struct.pack("<i", 2))[0]
    g.m.mav.param_set_send(g.m.target_system, 0, b"CPS_MIS_MODE", as_float, ml.MAV_PARAM_TYPE_INT32)
    pv = g.wait(["PARAM_VALUE"], lambda x: x.param_id == "CPS_MIS_MODE", timeout=5)
    echoed = struct.unpack("<i", struct.pack("<f", pv.param_value))[0]
    assert (pv.param_type, echoed) == (ml.MAV_PARAM_TYPE_INT32, 2), f"CPS_MIS_MODE 2 not taken: the daemon echoed {echoed}"
    # The 2 m/s cruise this plan was drawn for (PX4's default is 5 m/s, at
    # which the short legs have no linear part: blends meet blends).
    g.m.mav.param_set_send(g.m.target_system, 0, b"MPC_XY_CRUISE", 2.0, ml.MAV_PARAM_TYPE_REAL32)
    pv = g.wait(["PARAM_VALUE"], lambda x: x.param_id == "MPC_XY_CRUISE", timeout=5)
    assert abs(pv.param_value - 2.0) < 1e-6, pv
    g.m.mav.param_request_read_send(g.m.target_system, 0, b"MIS_TAKEOFF_ALT", -1)
    takeoff_alt = g.wait(["PARAM_VALUE"], lambda x: x.param_id == "MIS_TAKEOFF_ALT",
                         timeout=5).param_value
    g.upload(TRAJ_MISSION)
    g.arm_and_start_mission()
    last = len(TRAJ_MISSION) - 1
    assert g.wait_reached(range(len(TRAJ_MISSION)), timeout=30), g.reached
    g.wait(["STATUSTEXT"], lambda x: "Mission finished" in x.text, timeout=10)
    rc, _ = stop(d.proc)
    assert rc == 0, d.log.read_text()[-2000:]
    store = read_rrd(rrd)

    # The trajectory was drawn, once per segment planned (one here).
    blends_e, linear_e = "/world/mission/trajectory/blends", "/world/mission/trajectory/linear"
    tb, blends_log = rrd_column(store, blends_e, "LineStrips3D:strips")
    tl, linear_log = rrd_column(store, linear_e, "LineStrips3D:strips")
    drawn_b = [(t, v) for t, v in zip(tb, blends_log) if v]
    drawn_l = [(t, v) for t, v in zip(tl, linear_log) if v]
    assert drawn_b and drawn_l, (
        f"no trajectory in the recording: blends {drawn_b}, linear {drawn_l}")
    texts = rrd_events(store)
    planned = [x for _, x in texts if x.startswith("Trajectory: ")]
    assert len(planned) == 1 and planned[0].startswith(f"Trajectory: items 0-{last},"), planned
    assert len(drawn_b) == len(drawn_l) == len(planned), (
        f"{len(planned)} segment(s) planned, drawn {[t for t, _ in drawn_b]} (blends),"
        f" {[t for t, _ in drawn_l]} (linear)")
    t_traj = drawn_b[0][0]
    assert drawn_l[0][0] == t_traj, (t_traj, drawn_l[0][0])
    B, L = drawn_b[0][1], drawn_l[0][1]
    assert all(len(s) >= 2 for s in B + L), [len(s) for s in B + L]
    for entity, rgba in [(blends_e, 0xDC2828FF), (linear_e, 0x285ADCFF)]:
        _, colours = rrd_column(store, entity, "LineStrips3D:colors")
        assert {c for v in colours for c in v} == {rgba}, (entity, colours)

    # The waypoints as the daemon placed them (ENU: x east, y north, z up,
    # home at the origin) are the uploaded ones.
    _, home = rrd_column(store, "/world/home", "Points3D:positions")
    home = home[-1][0]
    assert math.dist(home, [0.0, 0.0, 0.0]) < EPS, home
    _, placed = rrd_column(store, "/world/mission/waypoints", "Points3D:positions")
    corners = placed[-1]
    for k, ((n, e, alt), p) in enumerate(zip(TRAJ_MISSION, corners, strict=True)):
        assert math.dist(p, [e, n, alt]) < QUANT, (
            f"item {k} placed at {p}, uploaded at (E, N, U) {e, n, alt}")

    # Time order blend, linear, blend, ..., blend: each piece starts where
    # the one before it ends; linear pieces are straight. (Not on the
    # uploaded legs: Algorithm 3's pseudo waypoints sit beside the corners,
    # so the linear pieces run up to ~0.7 m off the legs here.)
    assert len(B) == len(L) + 1, f"{len(B)} blends, {len(L)} linear segments"
    for i, lin in enumerate(L):
        assert math.dist(B[i][-1], lin[0]) < EPS and math.dist(lin[-1], B[i + 1][0]) < EPS, (
            f"linear segment {i} {lin[0]}..{lin[-1]} does not join blends"
            f" ending {B[i][-1]} and starting {B[i + 1][0]}")
        bent = max(_dist_to_strip(q, [lin[0], lin[-1]]) for q in lin)
        assert bent < EPS, f"linear segment {i} is {bent:.4f} m off straight"
    # From the take-off point above home, at rest, to the last waypoint.
    start = [home[0], home[1], home[2] + takeoff_alt]
    assert math.dist(B[0][0], start) < EPS, f"starts at {B[0][0]}, not the take-off point {start}"
    assert math.dist(B[-1][-1], corners[-1]) < EPS, (
        f"ends at {B[-1][-1]}, not at item {last} {corners[-1]}")
    # Through every waypoint where the path turns, on a short linear piece
    # with blends either side: each blend comes nearer the waypoint than half
    # its shorter leg, i.e. it rounds this corner, not the next one.
    through = []
    for k, p in enumerate(corners[:-1]):
        prev = start if k == 0 else corners[k - 1]
        tol = 0.5 * min(math.dist(prev, p), math.dist(p, corners[k + 1]))
        near = [_dist_to_strip(p, lin) for lin in L]
        i = min(range(len(L)), key=near.__getitem__)
        assert near[i] < EPS, f"the trajectory misses item {k} {p}: {near[i]:.3f} m off"
        for side, blend in [("before", B[i]), ("after", B[i + 1])]:
            gap = min(math.dist(p, q) for q in blend)
            assert gap < tol, f"blend {side} item {k} is {gap:.2f} m from it (limit {tol:.2f} m)"
        through.append(i)
    assert through == sorted(set(through)), f"items passed out of order: {through}"

    # Cleared once the segment is flown: a recursive Clear of the trajectory
    # when the last item is reached, and the viewer's latest state is empty.
    t_done = max((t for t, x in texts if x == f"Mission item {last} reached"), default=math.inf)
    clears = [t for t, recursive in rrd_clears(rrd, "/world/mission/trajectory")
              if recursive and t > t_traj]
    assert clears and clears[0] >= t_done, (
        f"no Clear of the trajectory after it was drawn at {t_traj:.2f} s and item {last}"
        f" was reached at {t_done:.2f} s: {clears}")
    assert tb[-1] > t_traj and not blends_log[-1] and not linear_log[-1], (
        "the trajectory is still drawn after the mission")
    print(f"trajectory: {len(B)} blends, {len(L)} linear segments drawn at {t_traj:.2f} s,"
          f" cleared at {clears[0]:.2f} s (item {last} reached at {t_done:.2f} s);"
          f" {planned[0]}")
