"""`coreg tune`'s gain search on Ray Tune (`coreg.tune`): a point scores the
same as in the command line's search, the search keeps every trial's score,
and a second run into the same directory resumes instead of re-scoring."""

import json
import math
import os
import subprocess

import pytest

import coreg
from coreg import _native

from .coreg_cli import REPO, coreg_bin

pytest.importorskip("ray.tune")
import coreg.tune  # noqa: E402  (needs ray[tune])


def cli_tune(*flags: str) -> dict:
    """`coreg tune FLAGS`: the JSON it prints before the params lines."""
    out = subprocess.run(
        [coreg_bin(), "tune", *flags], cwd=REPO, check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out.split("\n\n# params")[0])


def test_objective_scores_the_clis_best_point_as_the_cli_did():
    cli = cli_tune("--max-evals", "6", "--rate-ref", "40", "--cr-weight", "0.5")
    obj = _native.TuneObjective(coreg.Params.load(), rate_ref=40, cr_weight=0.5)
    assert list(obj.baseline) == cli["baseline_terms"]
    cost, terms = obj.cost(cli["k_cp_position"], cli["k_cp_attitude"], cli["k_c"])
    assert cost == cli["cost"]
    assert list(terms) == cli["best_terms"]
    assert cli["evaluations"] == 6


def test_objective_refuses_what_the_cli_refuses():
    p = coreg.Params.load()
    with pytest.raises(coreg.CoregError, match=r"--rate-ref 5000: must lie in \[1, 1000\] Hz"):
        _native.TuneObjective(p, rate_ref=5000)
    with pytest.raises(coreg.CoregError, match=r"--cr-weight -1: must be a non-negative"):
        _native.TuneObjective(p, cr_weight=-1)
    with pytest.raises(coreg.CoregError, match=r"--saturation \"bogus\": unknown variant"):
        _native.TuneObjective(p, saturation="bogus")
    with pytest.raises(coreg.CoregError, match=r"--samples 0: must be at least 1"):
        coreg.tune.search(samples=0)


def trial_dirs(path: str) -> list:
    return sorted(d for d in os.listdir(path) if d.startswith("_trial"))


def test_ray_tune_search_scores_each_point_as_the_objective_and_resumes(tmp_path, ray_local):
    storage = str(tmp_path / "tune")
    r = coreg.tune.search(rate_ref=30, cr_weight=1, samples=5, seed=3, storage_path=storage)
    assert r["evaluations"] == 5 and len(r["trials"]) == 5
    obj = _native.TuneObjective(coreg.Params.load(), rate_ref=30, cr_weight=1)
    assert r["baseline_terms"] == list(obj.baseline)
    for t in r["trials"]:
        cost, terms = obj.cost(t["k_cp_position"], t["k_cp_attitude"], t["k_c"])
        assert t["cost"] == cost
        assert [x for x in t["terms"] if not math.isnan(x)] == [x for x in terms if not math.isnan(x)]
    # The first trial is `coreg tune`'s starting point; the rest are spread
    # over the box (seeded), and the best is the least cost of them all.
    starts = [t for t in r["trials"] if t["k_cp_position"] == coreg.tune.START["k_cp_position"]]
    assert len(starts) == 1 and starts[0]["k_c"] == coreg.tune.START["k_c"]
    assert len({t["k_c"] for t in r["trials"]}) == 5
    assert r["cost"] == min(t["cost"] for t in r["trials"])
    before = trial_dirs(r["path"])
    assert len(before) == 5

    again = coreg.tune.search(rate_ref=30, cr_weight=1, samples=5, seed=3, storage_path=storage)
    assert trial_dirs(again["path"]) == before, "a re-run must resume, not score again"
    assert sorted(t["cost"] for t in again["trials"]) == sorted(t["cost"] for t in r["trials"])

    with pytest.raises(coreg.CoregError, match="holds a search with other settings"):
        coreg.tune.search(rate_ref=50, cr_weight=1, samples=5, seed=3, storage_path=storage)
