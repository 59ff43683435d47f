"""Read back the Rerun recording `coreg fly` writes, with the matching Python
SDK (rerun-sdk 0.36.3, see tests/python/requirements.txt), and check it
against the CSV of the same flight.

Run from the repository root after `cargo build --release`:
    python -m pytest tests/python/test_rerun_readback.py
The binary is taken from $COREG_BIN, else $CARGO_TARGET_DIR/release/coreg,
else target/release/coreg.
"""

import csv
import json
import math
import os
import subprocess
from pathlib import Path

import pytest

rr_reader = pytest.importorskip("rerun.experimental").RrdReader

ROOT = Path(__file__).resolve().parents[2]
DURATION = 2.0
# Decimation defaults of `coreg fly` (src/telemetry/mod.rs, `Rates`).
PLOT_HZ, POSE_HZ, PATH_HZ = 50.0, 30.0, 10.0


def coreg_bin() -> Path:
    if "COREG_BIN" in os.environ:
        return Path(os.environ["COREG_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "coreg"


def expected_count(rate: float, t_end: float) -> int:
    """Samples a `rate` stream logs on a 1 ms grid up to t_end: the first
    sample of each 1/rate bucket, plus the final sample if it does not start
    a bucket itself (the logger always logs the last sample)."""
    buckets = math.floor(t_end * rate + 1e-6) + 1
    on_edge = abs(round(t_end * rate) - t_end * rate) < 1e-6
    return buckets + (0 if on_edge else 1)


@pytest.fixture(scope="module", params=["dlqr", "coreg"])
def flight(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"rrd-{request.param}")
    rrd, csv_path, json_path = tmp / "f.rrd", tmp / "f.csv", tmp / "f.json"
    cmd = [
        str(coreg_bin()), "fly", "missions/step.toml",
        "--duration", str(DURATION), "--rrd", str(rrd), "--csv", str(csv_path),
        "--json", str(json_path),
    ]
    if request.param == "coreg":
        cmd += ["--controller", "coreg", "--rate-ref", "50"]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    with open(csv_path, newline="") as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    store = rr_reader(str(rrd)).stream().collect()
    metrics = json.loads(json_path.read_text())["metrics"]
    return request.param, rrd, rows, store, metrics


def column(store, entity, component):
    """(sim_time seconds, values) of one column, in time order."""
    tbl = store.reader(index="sim_time", contents=entity).to_arrow_table()
    name = f"{entity}:{component}"
    assert name in tbl.column_names, f"{name} not in {tbl.column_names}"
    times = [t.total_seconds() if hasattr(t, "total_seconds") else t * 1e-9
             for t in tbl.column("sim_time").to_pylist()]
    values = tbl.column(name).to_pylist()
    pairs = sorted((t, v) for t, v in zip(times, values) if v is not None)
    return [p[0] for p in pairs], [p[1] for p in pairs]


def by_ms(rows):
    return {round(r["t"] * 1000): r for r in rows}


def test_recording_identity(flight):
    _, rrd, _, _, _ = flight
    recs = rr_reader(str(rrd)).recordings()
    assert [r.application_id for r in recs] == ["coreg"]


def test_entities_exist(flight):
    _, _, _, store, _ = flight
    cols = " ".join(str(c) for c in store.schema())
    for e in ["/world/vehicle", "/world/vehicle/body/arms", "/world/vehicle/body/rotors",
              "/world/trail", "/world/path/0000", "/world/mission/waypoints",
              "/world/mission/plan", "/world/reference", "/state/position",
              "/state/velocity", "/state/attitude",
              "/control/input", "/control/thrust", "/control/thrust/limits",
              "/cyber/rate_hz", "/cyber/rate_ref_hz", "/cyber/u_c", "/cyber/exec_time_us",
              "/power/total_w", "/events"]:
        assert e + ":" in cols, f"missing {e}"


def test_path_points_match_decimation(flight):
    _, _, rows, store, _ = flight
    t_end = rows[-1]["t"]
    assert abs(t_end - DURATION) < 1e-9
    _, strips = column(store, "/world/path/0000", "LineStrips3D:strips")
    final = strips[-1][0]
    assert len(final) == expected_count(PATH_HZ, t_end)
    last = rows[-1]
    for got, want in zip(final[-1], (last["x"], last["y"], last["z"])):
        assert abs(got - want) < 1e-5


def test_last_position_is_final_sample(flight):
    _, _, rows, store, _ = flight
    times, tr = column(store, "/world/vehicle", "Transform3D:translation")
    assert len(tr) == expected_count(POSE_HZ, rows[-1]["t"])
    assert abs(times[-1] - rows[-1]["t"]) < 1e-9
    last = rows[-1]
    for got, want in zip(tr[-1][0], (last["x"], last["y"], last["z"])):
        assert abs(got - want) < 1e-5 * max(1.0, abs(want))


def test_rate_series_equals_csv(flight):
    kind, _, rows, store, _ = flight
    times, vals = column(store, "/cyber/rate_hz", "Scalars:scalars")
    assert len(vals) == expected_count(PLOT_HZ, rows[-1]["t"])
    table = by_ms(rows)
    want_ms = [k * 20 for k in range(int(DURATION * PLOT_HZ) + 1)]
    assert [round(t * 1000) for t in times] == want_ms
    for t, v in zip(times, vals):
        assert v[0] == table[round(t * 1000)]["rate_hz"], f"t = {t}"
    if kind == "coreg":
        assert len({v[0] for v in vals}) > 1, "co-regulation should vary the rate"
    # Position too: one row holds x, y, z and the reference's x, y, z.
    times, rows_xyz = column(store, "/state/position", "Scalars:scalars")
    assert len(rows_xyz) == len(vals)
    for t, v in zip(times, rows_xyz):
        row = table[round(t * 1000)]
        assert len(v) == 6, v
        assert v[:3] == [row["x"], row["y"], row["z"]], f"t = {t}"


def test_running_metrics_end_at_the_flight_metrics(flight):
    """The live feed's running CSE, TE, CR end at what `--json` reports:
    the feed sums every sample the same way, in the same order, as the
    offline metrics (src/telemetry/mod.rs `RunningMetrics`), so only the
    rounding of the final division by the end time separates them."""
    _, _, rows, store, metrics = flight
    for name, key in [("cse", "CSE"), ("te", "TE"), ("cr", "CR")]:
        times, vals = column(store, f"/metrics/{name}", "Scalars:scalars")
        assert len(vals) == expected_count(PLOT_HZ, rows[-1]["t"])
        assert abs(times[-1] - rows[-1]["t"]) < 1e-9
        want = metrics[key]
        assert want > 0
        assert abs(vals[-1][0] - want) <= 1e-12 * abs(want), (name, vals[-1][0], want)


HOVER = """name = "hover"
description = "short hover for the experiment recording test"
start = [0.0, 0.0, 0.0]
leg_time = 0.6

[[waypoint]]
position = [0.0, 0.0, 0.0]
"""


def test_experiment_recording_has_every_flight(tmp_path):
    """`coreg experiment roll --rrd` puts its five flights, one prefix each,
    into one recording with one layout (a short hover keeps it cheap)."""
    missions = tmp_path / "missions"
    missions.mkdir()
    (missions / "hover.toml").write_text(HOVER)
    rrd = tmp_path / "roll.rrd"
    res = subprocess.run(
        [str(coreg_bin()), "experiment", "roll", "--no-figures", "--missions", str(missions),
         "--out", str(tmp_path), "--rrd", str(rrd)],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    reader = rr_reader(str(rrd))
    assert [r.application_id for r in reader.recordings()] == ["coreg"]
    assert len(reader.blueprints()) >= 1
    store = reader.stream().collect()
    for rate in ["1000", "100", "10", "2", "1"]:
        prefix = f"/flights/hover_dlqr_{rate}_hz"
        times, tr = column(store, f"{prefix}/world/vehicle", "Transform3D:translation")
        assert len(tr) == expected_count(POSE_HZ, times[-1])
        _, cse = column(store, f"{prefix}/metrics/cse", "Scalars:scalars")
        assert len(cse) == expected_count(PLOT_HZ, times[-1])
