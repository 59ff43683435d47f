"""Read missions for the ground scripts: QGroundControl `.plan` (JSON),
`.waypoints` (QGC WPL 110 text) and the project's local `missions/*.toml`
(ENU metres from home, converted here with the same flat-earth approximation
the daemon uses, R = 6378137 m). Each item is a dict with the MISSION_ITEM
fields: frame, command, params (p1..p4), lat, lon, alt.

Also writes `.plan` files (`python3 tools/mission_files.py --to-plan`)."""

import json
import math
import sys
from pathlib import Path

R = 6378137.0
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
FRAME_GLOBAL_RELATIVE_ALT = 3
NAV_WAYPOINT, NAV_TAKEOFF = 16, 22


def enu_to_global(home, east, north):
    lat = home[0] + math.degrees(north / R)
    lon = home[1] + math.degrees(east / (R * math.cos(math.radians(home[0]))))
    return lat, lon


def load_toml(path, home=DEFAULT_HOME, min_alt=2.0):
    """Local ENU waypoints -> global items relative to home. Missions that fly
    at or below the ground (the thesis flies them in free space) are lifted so
    the lowest waypoint is `min_alt` m above home; a take-off item goes first."""
    import tomllib

    doc = tomllib.loads(Path(path).read_text())
    wps = [w["position"] for w in doc.get("waypoint", [])]
    if not wps:
        raise ValueError(f"{path}: no [[waypoint]] entries")
    lift = max(0.0, min_alt - min(float(w[2]) for w in wps))
    items = [dict(frame=FRAME_GLOBAL_RELATIVE_ALT, command=NAV_TAKEOFF,
                  params=[0, 0, 0, float("nan")], lat=home[0], lon=home[1],
                  alt=float(wps[0][2]) + lift)]
    for w in wps:
        lat, lon = enu_to_global(home, float(w[0]), float(w[1]))
        items.append(dict(frame=FRAME_GLOBAL_RELATIVE_ALT, command=NAV_WAYPOINT,
                          params=[0, 0.3, 0, float("nan")], lat=lat, lon=lon,
                          alt=float(w[2]) + lift))
    return items


def load_plan(path):
    doc = json.loads(Path(path).read_text())
    items = []
    for it in doc["mission"]["items"]:
        if it.get("type") != "SimpleItem":
            raise ValueError(f"{path}: only SimpleItem entries are supported, got {it.get('type')}")
        p = [float("nan") if v is None else float(v) for v in it["params"]]
        items.append(dict(frame=int(it["frame"]), command=int(it["command"]),
                          params=p[:4], lat=p[4], lon=p[5], alt=p[6]))
    return items


def load_waypoints(path):
    lines = [l for l in Path(path).read_text().splitlines() if l.strip()]
    if not lines or not lines[0].startswith("QGC WPL"):
        raise ValueError(f"{path}: not a QGC WPL file")
    items = []
    for n, line in enumerate(lines[1:], start=2):
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) < 12:
            raise ValueError(f"{path}:{n}: expected 12 fields, got {len(f)}")
        seq = int(f[0])
        if seq == 0:
            continue  # line 0 is the home position (ArduPilot habit)
        items.append(dict(frame=int(f[2]), command=int(f[3]),
                          params=[float(x) for x in f[4:8]],
                          lat=float(f[8]), lon=float(f[9]), alt=float(f[10])))
    return items


def load(path, home=DEFAULT_HOME):
    s = str(path)
    if s.endswith(".plan"):
        return load_plan(path)
    if s.endswith(".waypoints") or s.endswith(".txt"):
        return load_waypoints(path)
    if s.endswith(".toml"):
        return load_toml(path, home)
    raise ValueError(f"{path}: unknown mission format (use .plan, .waypoints or .toml)")


def to_plan(items, home=DEFAULT_HOME, cruise=2.0):
    def j(v):
        return None if isinstance(v, float) and math.isnan(v) else v

    return {
        "fileType": "Plan", "version": 1, "groundStation": "coreg",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "version": 2, "firmwareType": 12, "vehicleType": 2,
            "cruiseSpeed": cruise, "hoverSpeed": cruise,
            "plannedHomePosition": list(home),
            "items": [
                {"type": "SimpleItem", "autoContinue": True, "command": it["command"],
                 "doJumpId": i + 1, "frame": it["frame"], "AltitudeMode": 1,
                 "Altitude": it["alt"], "AMSLAltAboveTerrain": None,
                 "params": [j(p) for p in it["params"]] + [it["lat"], it["lon"], it["alt"]]}
                for i, it in enumerate(items)
            ],
        },
    }


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "--to-plan":
        for src in sys.argv[2:]:
            dst = Path(src).with_suffix(".plan")
            dst.write_text(json.dumps(to_plan(load_toml(src)), indent=2) + "\n")
            print(f"wrote {dst}")
    else:
        print(__doc__)
