"""Sweeps on a local Ray: every flight once, the command line's numbers,
and a re-run that flies nothing twice."""

import os
import random
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("ray")
pytest.importorskip("pyarrow")

import coreg.sweep as sweep  # noqa: E402
from .coreg_cli import REPO, cli_fly, flags  # noqa: E402

SPEC_200 = """
[sweep]
batch = 25

[fixed]
duration = 5.0

[[grid]]
mission = ["square", "circle"]
controller = "dlqr"
rate = [25, 50, 100, 200, 400]
seed = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
turbulence = "light"

[[grid]]
mission = ["square", "circle"]
controller = "coreg"
rate_ref = [50, 100, 200, 300, 500]
seed = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sensors = "mocap"
noise = "gaussian"
"""


def test_spec_grid_and_random(tmp_path):
    s = sweep.Spec.load(_write(tmp_path, SPEC_200))
    assert len(s.jobs) == 200
    assert len({j.flight_id for j in s.jobs}) == 200
    # Ids are stable: the same spec parsed again gives the same ids.
    assert [j.flight_id for j in sweep.Spec.load(_write(tmp_path, SPEC_200)).jobs] == [
        j.flight_id for j in s.jobs
    ]
    r = sweep.Spec.from_dict(
        {
            "sweep": {"mode": "random", "samples": 30, "sample_seed": 4},
            "random": {"mission": ["square"], "rate": {"min": 20, "max": 500, "log": True},
                       "seed": {"int": [0, 1000]}},
        }
    )
    assert len(r.jobs) == 30
    assert all(20 <= j.options["rate"] <= 500 for j in r.jobs)
    with pytest.raises(ValueError, match="unknown flight option 'rat'"):
        sweep.Spec.from_dict({"grid": {"mission": ["square"], "rat": [1]}})


def _write(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_local_sweep_of_200_flights_equals_the_cli(tmp_path, ray_local):
    spec = sweep.Spec.load(_write(tmp_path, SPEC_200))
    out = str(tmp_path / "out")
    counts = sweep.run(spec, out, progress=False)
    assert counts == {"total": 200, "skipped": 0, "flown": 200}
    table = sweep.load(out)
    rows = table.to_pylist()
    ids = [r["flight_id"] for r in rows]
    assert sorted(ids) == sorted(j.flight_id for j in spec.jobs)
    assert all(r["error"] is None for r in rows), [r["error"] for r in rows if r["error"]]
    by_id = {r["flight_id"]: r for r in rows}
    # Spot-check flights of both grids against `coreg fly --json`.
    for job in random.Random(1).sample(spec.jobs, 5):
        cli = cli_fly(tmp_path, job.mission, *flags(job.options))
        row = by_id[job.flight_id]
        for k, v in cli["metrics"].items():
            assert row[k] == v, (job, k)
        assert row["status"] == cli["outcome"]["status"]
        assert row["executions"] == cli["control_task"]["executions"]
    # A re-run has nothing left to fly.
    again = sweep.run(spec, out, progress=False)
    assert again == {"total": 200, "skipped": 200, "flown": 0}
    assert sweep.load(out).num_rows == 200
    text = sweep.summary(table)
    assert "square" in text and "coreg" in text and "CSE" in text


KILL_SPEC = """
[sweep]
batch = 10

[[grid]]
mission = ["square"]
controller = "dlqr"
rate = [100, 250, 500, 1000]
seed = [%s]
turbulence = "moderate"
"""


def _sweep_proc(spec, out):
    return subprocess.Popen(
        [sys.executable, "-m", "coreg.sweep", spec, "--out", out, "--num-cpus", "2",
         "--no-progress"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _parts(out):
    d = os.path.join(out, "parts")
    return [p for p in os.listdir(d) if p.endswith(".parquet")] if os.path.isdir(d) else []


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_a_killed_sweep_resumes_with_nothing_lost_or_twice(tmp_path, sig):
    spec_path = _write(tmp_path, KILL_SPEC % ", ".join(str(i) for i in range(60)))
    spec = sweep.Spec.load(spec_path)
    assert len(spec.jobs) == 240
    out = str(tmp_path / "out")
    p = _sweep_proc(spec_path, out)
    deadline = time.time() + 240
    while len(_parts(out)) < 3 and p.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert p.poll() is None, p.stdout.read().decode()
    os.killpg(p.pid, sig) if sig == signal.SIGKILL else p.send_signal(sig)
    p.wait(timeout=120)
    done = sweep.store.done_ids(out)
    killed_log = p.stdout.read().decode()
    assert 0 < len(done) < 240, (p.returncode, len(done), killed_log[-3000:])
    leftovers = [f for f in os.listdir(os.path.join(out, "parts")) if f.endswith(".tmp")]
    # A temporary file of a batch cut short may stay; it is never read.
    assert all(f.startswith(".part-") for f in leftovers)
    p = _sweep_proc(spec_path, out)
    log = p.communicate(timeout=600)[0].decode()
    assert p.returncode == 0, log
    assert f"240 flights: {len(done)} already done, {240 - len(done)} flown" in log
    ids = sweep.load(out, columns=["flight_id"]).column(0).to_pylist()
    assert len(ids) == 240
    assert set(ids) == {j.flight_id for j in spec.jobs}
