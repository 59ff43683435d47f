"""Shared helpers of the web-viewer tests (test_serve_web.py, test_fly_web.py):
a headless Chromium (Debian's package, installed by tools/test-python.sh)
driven over the DevTools protocol (websocket-client), and pixel figures of
its PNG screenshots (pillow).

The Rerun web viewer's wasm (42 MB) takes about 45 s to compile on two
cores, which Chromium's `--screenshot` does not wait for: `load_until`
opens the page and screenshots it every few seconds until a predicate on
the figures holds.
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

import numpy as np
import pytest
from conftest import free_port

websocket = pytest.importorskip("websocket")
Image = pytest.importorskip("PIL.Image")

CHROMIUM = next((p for p in ("/usr/lib/chromium/chromium", shutil.which("chromium") or "")
                 if p and os.path.exists(p)), None)
MISSING_CHROMIUM = "Debian's chromium is missing: apt-get install chromium (tools/test-python.sh does)"
WIDTH, HEIGHT = 1280, 800
# Colours of src/telemetry/scene.rs: rotor 1 and the arms.
FRONT_ROTOR = (230, 60, 50)
ARMS = (40, 40, 40)


class Browser:
    """Headless Chromium with a DevTools connection to its one page."""

    def __init__(self, scale=1):
        """`scale`: device pixels per CSS pixel; the page keeps its layout
        (WIDTH x HEIGHT CSS pixels) and the screenshot has scale^2 as many
        pixels, small things in the 3D view among them."""
        self.profile = tempfile.mkdtemp(prefix="coreg-chromium-")
        port = free_port()
        self.proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--disable-quic", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync",
             f"--user-data-dir={self.profile}", f"--remote-debugging-port={port}",
             f"--window-size={WIDTH},{HEIGHT}", f"--force-device-scale-factor={scale}",
             "about:blank"],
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

    def title(self):
        return self.call("Runtime.evaluate", expression="document.title")["result"].get("value")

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


def load_until(url, shot, analyse, done, timeout=100, first=20, every=5, scale=1):
    """Open `url` in a fresh headless Chromium and screenshot it every
    `every` s from `first` s on (the wasm compiles in ~45 s on two cores),
    writing each to `shot`, until `done(analyse(png))` or `timeout` s.
    Returns (figures of the last screenshot or None, seconds, page title)."""
    b = Browser(scale)
    try:
        b.call("Page.enable")
        b.call("Page.navigate", url=url)
        t0 = time.time()
        fig = None
        while time.time() - t0 < timeout:
            time.sleep(every)
            if time.time() - t0 < first:
                continue
            png = b.screenshot()
            fig = analyse(png)
            shot.write_bytes(png)
            if done(fig):
                break
        return fig, time.time() - t0, b.title()
    finally:
        b.close()


def image(png):
    return Image.open(io.BytesIO(png)).convert("RGB")


def box(img, left, top, right, bottom):
    """Pixel box (l, t, r, b) of fractions of the image's width and height."""
    w, h = img.size
    return (int(left * w), int(top * h), int(right * w), int(bottom * h))


def count_near(img, colour, box, tol=40):
    """Pixels within `tol` (per channel) of `colour` inside box (l, t, r, b)."""
    region = np.asarray(img.convert("RGB").crop(box), dtype=np.int16)
    near = np.abs(region - np.array(colour, dtype=np.int16)) <= tol
    return int(near.all(axis=-1).sum())


def mean_row_near(img, colour, box, tol=40):
    """Mean row of the pixels near `colour` inside box, as a fraction of the
    image's height (None if there are none)."""
    region = np.asarray(img.convert("RGB").crop(box), dtype=np.int16)
    rows = np.nonzero((np.abs(region - np.array(colour, dtype=np.int16)) <= tol).all(axis=-1))[0]
    return None if rows.size == 0 else float((rows.mean() + box[1]) / img.size[1])


def grey_std(img, box):
    """Standard deviation of the grey levels inside box: ~0 for a blank area."""
    return float(np.asarray(img.convert("L").crop(box), dtype=np.float64).std())


def analyse(png, view):
    """Pixel figures of the 3D view, inside `view` (fractions l, t, r, b of
    the page: keep it inside the view, clear of the plots' red legend dots)."""
    img = image(png)
    b = box(img, *view)
    return {
        "size": img.size,
        "view_std": grey_std(img, b),
        "rotor_px": count_near(img, FRONT_ROTOR, b),
        "arms_px": count_near(img, ARMS, b, tol=25),
    }


def rendered(fig, min_rotor=6):
    """The view is not blank and shows the red front rotor disc (no red is
    in the viewer's own UI inside the 3D view: without the vehicle it
    counts 0). The vehicle is small: the view frames the whole scene."""
    return fig["view_std"] > 3 and fig["rotor_px"] >= min_rotor
