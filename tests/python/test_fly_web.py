"""`coreg fly` leaves an .rrd that opens to the same layout: the
recording of a short flight, served by the venv's `rerun --serve-web`
(rerun-sdk 0.36.3: its gRPC server replays the file to the web viewer it
hosts; it opens no browser itself), is loaded in the headless Chromium of
test_serve_web.py. The screenshot must show the blueprint of
src/telemetry/scene.rs: the 3D view (top left) with the vehicle's red front
rotor disc where it flew to (above home on the page), and the plotted lines
in their colours in the right column (position x/y/z, inputs, the CSE, TE,
CR row; not the sampling-rate plot, whose grey x_c,ref covers x_c). The
screenshot is kept as out/fly-web-viewer.png.

The fly blueprint keeps the viewer's side panels open (the daemon's
collapses them), so at 1280 x 800 the 3D view spans about 16-49 % of the
width and 8-60 % of the page's height (657 CSS px); the right column about 50-77 % of
the width. Chromium renders at 2 device pixels per CSS pixel: same layout,
four times the pixels, so that the thin plot lines and the small vehicle
keep their colours (at 1 the lines are antialiased to pale tints and the
rotor is a few pixels).
"""

import contextlib
import json
import os
import signal
import subprocess
import time
import urllib.parse
import urllib.request

from conftest import REPO, coreg_binary, free_port, rerun_cli
from webview import (CHROMIUM, FRONT_ROTOR, MISSING_CHROMIUM, analyse, box, count_near,
                     image, load_until, mean_row_near, rendered)

# Settled at waypoint 1, (1, 1, 1), of the five-waypoint mission (leg time
# 5 s): airborne and level, so the view sees the rotor discs from above.
DURATION = 4.0
SCALE = 2
# Boxes, fractions (l, t, r, b) of the page, inside the 3D view and inside
# the plot areas right of the legends (the legend dots have the series'
# colours even before a line is drawn: keep them out).
VIEW = (0.165, 0.09, 0.485, 0.59)
X, Y, Z = (220, 50, 50), (40, 160, 40), (40, 80, 220)
PLOTS = {
    "position": ((0.59, 0.08, 0.755, 0.21), {"x": X, "y": Y, "z": Z}),
    "inputs": ((0.59, 0.27, 0.755, 0.40), {"tau_phi": X, "tau_theta": Y, "tau_psi": Z}),
    "CSE": ((0.545, 0.65, 0.578, 0.73), {"CSE": X}),
    "TE": ((0.635, 0.65, 0.670, 0.73), {"TE": Y}),
    "CR": ((0.725, 0.65, 0.760, 0.73), {"CR": Z}),
}
# Device pixels (SCALE 2) of a line's colour for a plot to count as drawn.
# Measured with lines: 60-314 per plot; without (--rerun-plot-hz 0): 0.
MIN_LINE_PX = 30
# Front rotor pixels in VIEW, measured: 121 (53-126 for end times 1-10 s);
# without the vehicle (its entities dropped by `rerun rrd filter`) 0.
MIN_ROTOR_PX = 20
# The rotor's mean row, fraction of the page's height: 0.28 at waypoint 1;
# 0.47 for the vehicle at home (its first pose: with --rerun-pose-hz 0 the
# recording still draws it there). Above this line it has flown.
ABOVE_HOME = 0.40


def figures(png):
    fig = analyse(png, VIEW)
    img = image(png)
    fig["rotor_y"] = mean_row_near(img, FRONT_ROTOR, box(img, *VIEW))
    for name, (frac, series) in PLOTS.items():
        b = box(img, *frac)
        fig[name] = {s: count_near(img, c, b) for s, c in series.items()}
    return fig


def plots_drawn(fig):
    """Position shows each of x, y, z; the inputs at least one series (near
    hover they overlap, tau_psi on top); CSE, TE, CR their one line each.
    The sampling-rate plot is not checked: its x_c,ref (grey) covers x_c."""
    pos = fig["position"].values()
    others = [sum(fig[n].values()) for n in ("inputs", "CSE", "TE", "CR")]
    return min(pos) >= MIN_LINE_PX and min(others) >= MIN_LINE_PX


def flown(fig):
    """The vehicle is drawn where it flew to, not at home."""
    return fig["rotor_y"] is not None and fig["rotor_y"] < ABOVE_HOME


def done(fig):
    return rendered(fig, MIN_ROTOR_PX) and flown(fig) and plots_drawn(fig)


@contextlib.contextmanager
def rerun_serve_web(rrd, log):
    """`rerun --serve-web rrd` on loopback ports; yields the viewer's URL
    that connects it to the gRPC server replaying the file."""
    grpc, web = free_port(), free_port()
    with open(log, "wb") as logf:
        server = subprocess.Popen(
            [rerun_cli(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
             "--web-viewer-port", str(web), str(rrd)],
            stdout=logf, stderr=subprocess.STDOUT, start_new_session=True,
            env={**os.environ, "CI": "1"})
    try:
        # Up once its gRPC server listens and its web server answers.
        end = time.time() + 30
        while True:
            assert server.poll() is None, log.read_text()
            try:
                assert f"gRPC connections on 127.0.0.1:{grpc}" in log.read_text()
                with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=2) as r:
                    assert r.status == 200 and b"<html" in r.read().lower()
                break
            except (OSError, AssertionError):
                assert time.time() < end, f"rerun --serve-web did not come up: {log.read_text()}"
                time.sleep(0.3)
        proxy = f"rerun+http://127.0.0.1:{grpc}/proxy"
        yield f"http://127.0.0.1:{web}/?url={urllib.parse.quote(proxy, safe='')}"
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()


def test_fly_recording_opens_to_the_layout_in_the_web_viewer(tmp_path):
    assert CHROMIUM, MISSING_CHROMIUM
    t_start = time.time()
    rrd, js = tmp_path / "f.rrd", tmp_path / "f.json"
    res = subprocess.run(
        [coreg_binary(), "fly", "missions/five_waypoint.toml", "--duration", str(DURATION),
         "--rrd", str(rrd), "--json", str(js)],
        cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    flight = json.loads(js.read_text())
    assert flight["outcome"]["status"] == "completed", flight["outcome"]
    x, y, z = flight["final_state"][:3]
    assert abs(x - 1) < 0.1 and abs(y - 1) < 0.1 and abs(z - 1) < 0.1, flight["final_state"]

    out = REPO / "out"
    out.mkdir(exist_ok=True)
    shot = out / "fly-web-viewer.png"
    with rerun_serve_web(rrd, tmp_path / "rerun.log") as url:
        fig, secs, title = load_until(url, shot, figures, done, scale=SCALE)
    print(f"fly web viewer screenshot: {shot} after {secs:.0f} s "
          f"({time.time() - t_start:.0f} s in all): {fig}, title {title!r}")
    assert fig is not None
    assert rendered(fig, MIN_ROTOR_PX), f"the 3D view shows no vehicle: {fig}; see {shot}"
    assert flown(fig), f"the vehicle is drawn at home, not at waypoint 1: {fig}; see {shot}"
    assert plots_drawn(fig), f"the right column shows no plotted lines: {fig}; see {shot}"
    assert title and "Rerun" in title, title
