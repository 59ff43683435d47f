"""`coreg serve --web` (issue 6): the daemon serves the Rerun web viewer; a
headless Chromium (Debian's package, installed by tools/test-python.sh)
loads it from localhost while the vehicle hovers, and the screenshot must
show the 3D view with the vehicle: its red front rotor disc
in the 3D view's part of the page, which stay absent while the viewer is
still loading or shows no data. The screenshot is kept under out/.

Chromium is driven over the DevTools protocol (websocket-client): the wasm
(42 MB) takes about 45 s to compile on two cores, which `--screenshot`
does not wait for.
"""

import base64
import io
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import REPO, Ground, free_port

websocket = pytest.importorskip("websocket")
Image = pytest.importorskip("PIL.Image")

CHROMIUM = next((p for p in ("/usr/lib/chromium/chromium", shutil.which("chromium") or "")
                 if p and os.path.exists(p)), None)
WIDTH, HEIGHT = 1280, 800
# Colours of src/telemetry/scene.rs: rotor 1 and the arms.
FRONT_ROTOR = (230, 60, 50)
ARMS = (40, 40, 40)


class Browser:
    """Headless Chromium with a DevTools connection to its one page."""

    def __init__(self):
        self.profile = tempfile.mkdtemp(prefix="coreg-chromium-")
        port = free_port()
        self.proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--disable-quic", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync",
             f"--user-data-dir={self.profile}", f"--remote-debugging-port={port}",
             f"--window-size={WIDTH},{HEIGHT}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        end = time.time() + 30
        targets = None
        while time.time() < end:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                    targets = [t for t in json.load(r) if t.get("type") == "page"]
                if targets:
                    break
            except OSError:
                pass
            time.sleep(0.3)
        assert targets, "Chromium's DevTools endpoint did not come up"
        self.ws = websocket.create_connection(targets[0]["webSocketDebuggerUrl"], timeout=30)
        self.next_id = 0

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                assert "error" not in msg, msg
                return msg.get("result", {})

    def screenshot(self):
        data = self.call("Page.captureScreenshot", format="png")["data"]
        return base64.b64decode(data)

    def close(self):
        try:
            self.ws.close()
        except Exception:
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)
            self.proc.wait(timeout=10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(self.proc.pid, signal.SIGKILL)
        shutil.rmtree(self.profile, ignore_errors=True)


def count_near(img, colour, box, tol=40):
    """Pixels within `tol` (per channel) of `colour` inside box (l, t, r, b)."""
    region = img.convert("RGB").crop(box)
    r0, g0, b0 = colour
    n = 0
    for r, g, b in region.getdata():
        if abs(r - r0) <= tol and abs(g - g0) <= tol and abs(b - b0) <= tol:
            n += 1
    return n


def analyse(png):
    """Pixel figures of the 3D view in a screenshot. The daemon's blueprint
    collapses the side panels and gives the 3D view the left 55 % of the
    width and 75 % of the rows between the top bar and the time panel; the
    box below stays inside it, clear of the plots' red legend dots."""
    img = Image.open(io.BytesIO(png))
    w, h = img.size
    view = (int(0.01 * w), int(0.09 * h), int(0.54 * w), int(0.56 * h))
    grey = img.convert("L").crop(view)
    hist = grey.histogram()
    total = sum(hist)
    mean = sum(i * c for i, c in enumerate(hist)) / total
    var = sum(c * (i - mean) ** 2 for i, c in enumerate(hist)) / total
    return {
        "size": (w, h),
        "view_std": var ** 0.5,
        "rotor_px": count_near(img, FRONT_ROTOR, view),
        "arms_px": count_near(img, ARMS, view, tol=25),
    }


def rendered(fig):
    """The view is not blank and shows the red front rotor disc (no red is
    in the viewer's own UI in that box: without the vehicle it counts 0).
    The vehicle is small: the view frames the 4 m ground square."""
    return fig["view_std"] > 3 and fig["rotor_px"] >= 6


def test_web_viewer_renders_the_vehicle(serve, tmp_path):
    assert CHROMIUM, "Debian's chromium is missing: apt-get install chromium (tools/test-python.sh does)"
    grpc, web = free_port(), free_port()
    d = serve(35, speed=1.0, extra=["--rerun-port", str(grpc), "--web", str(web)])
    log = d.log.read_text()
    url = next((w for ln in log.splitlines() if "web viewer: open" in ln
                for w in ln.split() if w.startswith("http://")), None)
    assert url and url.startswith(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp"), log
    with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read().lower()
    g = Ground(d)
    ml = g.mavutil.mavlink
    assert g.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(ml.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, 1.5) == 0
    # Open the page once the vehicle hovers: the 3D view frames the scene
    # it first sees (home, the climb, the vehicle) and keeps that camera.
    g.wait(["GLOBAL_POSITION_INT"], lambda x: x.relative_alt > 1300, timeout=30)

    out = REPO / "out"
    out.mkdir(exist_ok=True)
    shot = out / "serve-web-viewer.png"
    b = Browser()
    try:
        b.call("Page.enable")
        b.call("Page.navigate", url=url)
        t0 = time.time()
        fig = None
        # The wasm compiles in ~45 s on two cores; look every 5 s from 20 s on.
        while time.time() - t0 < 100:
            time.sleep(5)
            if time.time() - t0 < 20:
                continue
            png = b.screenshot()
            fig = analyse(png)
            shot.write_bytes(png)
            if rendered(fig):
                break
        title = b.call("Runtime.evaluate", expression="document.title")["result"].get("value")
    finally:
        b.close()
    print(f"web viewer screenshot: {shot} after {time.time() - t0:.0f} s: {fig}, title {title!r}")
    assert fig is not None
    assert rendered(fig), f"the 3D view shows no vehicle: {fig}; see {shot}"
    assert title and "Rerun" in title, title
