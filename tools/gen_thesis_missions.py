#!/usr/bin/env python3
"""Write the thesis Chapter 3-4 missions into missions/*.toml.

Run from the repository root: python3 tools/gen_thesis_missions.py
Each file states how it follows the thesis text and what had to be chosen.
"""
import math
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "missions"


def fmt(v):
    r = round(v, 12)
    return repr(0.0 if r == 0 else r)


def write(name, header, leg_time, points, leg_times=None):
    lines = [f"# {l}" if l else "#" for l in header.strip().splitlines()]
    short = header.strip().splitlines()[0].split(":")[0].split(";")[0].rstrip(". ")
    lines += [f'name = "{name}"', f'description = "{short}"',
              "start = [0.0, 0.0, 0.0]", f"leg_time = {fmt(leg_time)}", ""]
    for i, p in enumerate(points):
        lines.append("[[waypoint]]")
        lines.append("position = [" + ", ".join(fmt(c) for c in p) + "]")
        if leg_times and leg_times[i] is not None:
            lines.append(f"leg_time = {fmt(leg_times[i])}")
        lines.append("")
    (OUT / f"{name}.toml").write_text("\n".join(lines))


write("step", """
Step: from a hover at the origin to one point, held (thesis 3.6.2).
The thesis does not give the point p = (x1, y1, z1); we use (1, 1, 1) m, a
unit move on every axis. Held for 10 s, long enough for 1 Hz DLQR to settle.
""", 10.0, [(1.0, 1.0, 1.0)])

write("five_waypoint", """
Five waypoints in space for Fig. 3.3 (thesis 3.6.2); the text does not list them.
Chosen to mix acute and obtuse turns, climbs and descents, legs of 0.7-1.7 m:
(1,1,1) -> (1.5,0,1.5) -> (0.5,-1,1) -> (-0.5,0,1.5) -> (0,0,1).
Legs stay under 2 m: with the thesis's LQR weights a lateral step of more than
about 2 m tilts the vehicle past 90 degrees even without input limits (a first
version with a 2.3 m leg lost control at every rate).
Leg time 5 s per waypoint, so that even 2 Hz DLQR can fly each leg.
""", 5.0, [(1, 1, 1), (1.5, 0, 1.5), (0.5, -1, 1), (-0.5, 0, 1.5), (0, 0, 1)])

circle = [(math.cos(math.pi / 2 + k * math.pi / 4), math.sin(math.pi / 2 + k * math.pi / 4), 0.5)
          for k in range(8)]
write("circle", """
Circle (thesis 3.7, Table 3.3): eight reference points equally spaced about the
origin at radius 1 m and height 0.5 m, counter-clockwise from (0, 1).
The text says both "height of 0.5" and "first waypoint p1 = (0, 1, 0)"; we keep
the height 0.5 m for every point, so p1 = (0, 1, 0.5).
"Equally spaced in time": 1 s per waypoint; the last one is held 3 s more (4 s).
""", 1.0, circle, [None] * 7 + [4.0])

spiral = [(math.cos(math.pi / 2 + k * math.pi / 4), math.sin(math.pi / 2 + k * math.pi / 4), 0.5 * k)
          for k in range(21)]
write("spiral", """
Spiral (thesis 3.7, Table 3.3): 21 equally spaced waypoints about the origin at
radius 1 m, starting at p1 = (0, 1, 0), height rising 0.5 m every second.
Chosen: 1 s per waypoint (so 0.5 m per waypoint), 45 degrees per waypoint as for
the circle (2.5 turns), counter-clockwise; the last waypoint is held 3 s more.
""", 1.0, spiral, [None] * 20 + [4.0])

write("square", """
Square (thesis 3.7, Table 3.3): four sides of length 2 m at height 2 m, in the
first quadrant, first side along the x axis, last along the y axis, first
waypoint p1 = (0, 0, 2): (0,0,2) -> (2,0,2) -> (2,2,2) -> (0,2,2) -> (0,0,2).
The text gives no timing; chosen 4 s per waypoint, the last held 6 s.
""", 4.0, [(0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2), (0, 0, 2)], [None] * 4 + [6.0])

write("hover", """
Hover at the origin: disturbance-rejection runs, e.g. the roll experiment of
thesis 3.6.1 starts from phi = 0.2 rad at the origin). Held 10 s.
""", 10.0, [(0.0, 0.0, 0.0)])
