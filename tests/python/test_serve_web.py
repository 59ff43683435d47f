"""`coreg serve --web`: the daemon serves the Rerun web viewer; a
headless Chromium (Debian's package, installed by tools/test-python.sh)
loads it from localhost while the vehicle hovers, and the screenshot must
show the 3D view with the vehicle: its red front rotor disc
in the 3D view's part of the page, which stay absent while the viewer is
still loading or shows no data. The screenshot is kept under out/.

Chromium and the pixel figures: webview.py (shared with test_fly_web.py).
"""

import urllib.request

from conftest import REPO, Ground, free_port
from webview import CHROMIUM, MISSING_CHROMIUM, analyse, load_until, rendered

# The daemon's blueprint collapses the side panels and gives the 3D view the
# left 55 % of the width and 75 % of the rows between the top bar and the
# time panel; this box (fractions of the page) stays inside it, clear of the
# plots' red legend dots.
VIEW = (0.01, 0.09, 0.54, 0.56)
# Front-rotor pixels that count as the vehicle at scale 2 (6 at scale 1, x4);
# runs see 100 or more, and 0 without the vehicle.
ROTOR_PX = 24


def test_web_viewer_renders_the_vehicle(serve, tmp_path):
    assert CHROMIUM, MISSING_CHROMIUM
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
    # The wasm compiles in ~45 s on two cores; look every 5 s from 20 s on.
    # At 2 device pixels per CSS pixel the small vehicle covers 4x the pixels.
    def done(fig):
        return rendered(fig, min_rotor=ROTOR_PX)

    fig, secs, title = load_until(url, shot, lambda png: analyse(png, VIEW), done, scale=2)
    print(f"web viewer screenshot: {shot} after {secs:.0f} s: {fig}, title {title!r}")
    assert fig is not None
    assert done(fig), f"the 3D view shows no vehicle: {fig}; see {shot}"
    assert title and "Rerun" in title, title
